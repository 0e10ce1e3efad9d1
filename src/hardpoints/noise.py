"""The mark noise: one object, :class:`NoiseModel`, giving each measured coordinate its 1-sigma.

One scalar 1-sigma for every coordinate (``noise_mm``) is the default, not the only case. Four
forms (``docs/noise.md``):

- **isotropic**: one 1-sigma ``sigma_mm`` for every coordinate of every mark (today's
  ``noise_mm``).
- **per_axis**: an instrument worse along some of its own axes (an optical tracker is several times
  worse along its depth): ``axes_mm = (sigma_x, sigma_y, sigma_z)`` along the instrument's axes,
  and ``rotation``, the 3x3 matrix whose columns are the instrument's x, y, z axes in the
  measurement frame (``R_measurement_instrument``). :meth:`NoiseModel.per_axis` builds it from the
  depth axis alone (the instrument's z) when ``sigma_x == sigma_y``.
- **per_mark**: one isotropic 1-sigma per mark (a mark probed with another stylus, one hard to
  reach), from a table ``(part, mark) -> sigma_mm``, with ``default_mm`` for the marks not listed.
- **cmm**: a CMM's length-dependent error from its maximum permissible error of length measurement
  (ISO 10360-2), ``MPE_E = A + L / K`` in micrometres, ``A`` in um, ``L`` in mm, ``K``
  dimensionless. A coordinate is a length measured from the machine's origin, so ``L`` is the
  distance of the mark from ``origin_mm`` (the CMM's origin given in the measurement frame; default
  the measurement frame's origin). The MPE is taken as a bound at coverage factor 2 (about 95%,
  ISO 14253-1 and the GUM, JCGM 100:2008, 6.3) of a length between two points, each point's
  coordinates independent with the same 1-sigma: a length error is the difference of two point
  errors along it, so ``sigma per coordinate = MPE_E(L) / (2 sqrt 2)``, isotropic.

The model's one job: the per-coordinate 1-sigma in the instrument frame of every mark of a
measurement (:meth:`NoiseModel.sigma_instrument`, (L, P, M, 3)), and from it the covariance in the
measurement frame (:meth:`NoiseModel.factors`: ``C`` with ``C C^T`` the covariance, (L, P, M, 3, 3)).

``scale``: ``"given"``, the numbers are the noise; ``"estimated"``, they give its shape only (the
ratios between axes, marks or lengths), and the identification estimates one scalar factor on it
from the residuals of each part's rigid fits to its mean shape, as it estimates a scalar noise
(:func:`hardpoints.pipeline.estimate_noise`).
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .errors import InputError, OptionError

__all__ = [
    "NoiseModel",
    "NOISE_FORMS",
    "NOISE_SCALES",
    "MPE_COVERAGE",
    "read_noise_marks",
    "noise_from_flags",
]

#: The forms of a noise model.
NOISE_FORMS = ("isotropic", "per_axis", "per_mark", "cmm")

#: Whether the numbers of a model are the noise, or its shape with a scale estimated from the data.
NOISE_SCALES = ("given", "estimated")

#: The coverage factor of a CMM's maximum permissible error (a 95% bound: ISO 14253-1, the GUM 6.3).
MPE_COVERAGE = 2.0

#: The largest 1-sigma accepted (mm), as for ``noise_mm`` (:data:`hardpoints.measurement.MAX_NOISE_MM`).
_MAX_SIGMA_MM = 100.0


def _positive(value: Any, name: str, unit: str = "mm", maximum: float | None = _MAX_SIGMA_MM) -> float:
    """``value`` as a positive finite float (at most ``maximum``), else an OptionError naming ``name``."""
    if isinstance(value, bool) or not isinstance(value, int | float | np.integer | np.floating):
        raise TypeError(f"{name} must be a number of {unit}, got {type(value).__name__} {value!r}")
    number = float(value)
    if not math.isfinite(number) or number <= 0:
        raise OptionError(f"{name} = {value!r}: must be a finite number of {unit} greater than 0", name)
    if maximum is not None and number > maximum:
        raise OptionError(f"{name} = {value!r}: must be at most {maximum:g} {unit}", name)
    return number


def _rotation(value: Any, name: str) -> np.ndarray:
    """A proper rotation (3, 3), checked to 1e-6, then made exactly orthonormal."""
    R = np.asarray(value, dtype=float)
    if R.shape != (3, 3) or not np.isfinite(R).all():
        raise OptionError(f"{name}: must be a 3x3 rotation matrix (finite), got shape {R.shape}", name)
    if np.abs(R.T @ R - np.eye(3)).max() > 1e-6 or np.linalg.det(R) < 0:
        raise OptionError(
            f"{name}: not a rotation (its columns, the instrument's x, y, z axes in the measurement "
            "frame, must be orthonormal and right-handed)",
            name,
        )
    U, _, Vt = np.linalg.svd(R)
    return U @ Vt


def frame_from_depth_axis(depth: Any, name: str = "depth_axis") -> np.ndarray:
    """A rotation (3, 3) whose third column is the unit ``depth`` direction (measurement frame).

    The first two columns complete it (any pair: they only matter when ``sigma_x != sigma_y``,
    and then the whole rotation must be given).
    """
    d = np.asarray(depth, dtype=float)
    if d.shape != (3,) or not np.isfinite(d).all() or np.linalg.norm(d) == 0:
        raise OptionError(f"{name} = {np.asarray(depth).tolist()}: must be a nonzero direction x,y,z", name)
    z = d / np.linalg.norm(d)
    helper = np.eye(3)[int(np.argmin(np.abs(z)))]
    x = np.cross(helper, z)
    x /= np.linalg.norm(x)
    return np.column_stack([x, np.cross(z, x), z])


@dataclass(frozen=True, eq=False)
class NoiseModel:
    """The 1-sigma of every measured coordinate (see the module docstring): build it with
    :meth:`isotropic`, :meth:`per_axis`, :meth:`per_mark` or :meth:`cmm`.

    Attributes
    ----------
    form : {"isotropic", "per_axis", "per_mark", "cmm"}
    scale : {"given", "estimated"}
        ``"estimated"``: the numbers give the noise's shape only; one scalar factor on it is
        estimated from the residuals of each part's rigid fits to its mean shape.
    sigma_mm : float or None
        isotropic: the 1-sigma of every coordinate, mm.
    axes_mm : (float, float, float) or None
        per_axis: the 1-sigma along the instrument's x, y, z, mm.
    rotation : ndarray, shape (3, 3)
        ``R_measurement_instrument``: its columns are the instrument's axes in the measurement frame
        (the identity but for per_axis).
    marks_mm : tuple of ((str, str), float)
        per_mark: ``((part, mark), sigma_mm)``, isotropic per mark.
    default_mm : float or None
        per_mark: the 1-sigma of a mark not listed (None: every used mark must be listed).
    mpe_a_um, mpe_k : float or None
        cmm: ``MPE_E = A + L / K`` (um, L in mm).
    origin_mm : ndarray, shape (3,)
        cmm: the machine's origin in the measurement frame, mm (L is a mark's distance from it).
    """

    form: str
    scale: str = "given"
    sigma_mm: float | None = None
    axes_mm: tuple[float, float, float] | None = None
    rotation: np.ndarray = field(default_factory=lambda: np.eye(3))
    marks_mm: tuple[tuple[tuple[str, str], float], ...] = ()
    default_mm: float | None = None
    mpe_a_um: float | None = None
    mpe_k: float | None = None
    origin_mm: np.ndarray = field(default_factory=lambda: np.zeros(3))

    def __post_init__(self) -> None:
        if self.form not in NOISE_FORMS:
            raise OptionError(
                f"unknown noise form {self.form!r}: expected one of {', '.join(NOISE_FORMS)}", "noise"
            )
        if self.scale not in NOISE_SCALES:
            raise OptionError(f"unknown noise scale {self.scale!r}: expected given or estimated", "noise")
        needs = {
            "isotropic": self.sigma_mm is not None,
            "per_axis": self.axes_mm is not None,
            "per_mark": bool(self.marks_mm) or self.default_mm is not None,
            "cmm": self.mpe_a_um is not None and self.mpe_k is not None,
        }
        if not needs[self.form]:
            raise OptionError(
                f"a {self.form} noise model needs its numbers: use NoiseModel.{self.form}(...)", "noise"
            )

    # ------------------------------------------------------------------ constructors
    @classmethod
    def isotropic(cls, sigma_mm: float, *, scale: str = "given") -> NoiseModel:
        """One 1-sigma ``sigma_mm`` (mm) for every coordinate: today's ``noise_mm``."""
        return cls("isotropic", scale, sigma_mm=_positive(sigma_mm, "noise_mm"))

    @classmethod
    def per_axis(
        cls,
        axes_mm: Any,
        *,
        depth_axis: Any = None,
        rotation: Any = None,
        scale: str = "given",
    ) -> NoiseModel:
        """1-sigma ``(sigma_x, sigma_y, sigma_z)`` (mm) along the instrument's axes.

        Parameters
        ----------
        axes_mm : array_like, shape (3,), mm
        depth_axis : array_like, shape (3,), optional
            The instrument's z (its depth: an optical tracker's line of sight) in the measurement
            frame; enough when ``sigma_x == sigma_y``.
        rotation : array_like, shape (3, 3), optional
            ``R_measurement_instrument`` (columns: the instrument's axes in the measurement frame).
            Neither given: the instrument's axes are the measurement frame's.
        """
        values = np.asarray(axes_mm, dtype=float).ravel() if not isinstance(axes_mm, str) else None
        if values is None or values.shape != (3,):
            raise OptionError(
                f"noise_axes_mm = {axes_mm!r}: give three 1-sigma, sigma_x,sigma_y,sigma_z (mm)",
                "noise_axes_mm",
            )
        axes = tuple(_positive(v, "noise_axes_mm") for v in values)
        if depth_axis is not None and rotation is not None:
            raise OptionError(
                "instrument_depth_axis given with a rotation: give one", "instrument_depth_axis"
            )
        if rotation is not None:
            R = _rotation(rotation, "instrument_rotation")
        elif depth_axis is not None:
            if axes[0] != axes[1]:
                raise OptionError(
                    f"instrument_depth_axis alone does not orient the instrument's x and y, and the noise "
                    f"differs along them ({axes[0]:g} and {axes[1]:g} mm): give the whole rotation, or equal "
                    "sigma_x and sigma_y",
                    "instrument_depth_axis",
                )
            R = frame_from_depth_axis(depth_axis, "instrument_depth_axis")
        else:
            R = np.eye(3)
        return cls("per_axis", scale, axes_mm=(axes[0], axes[1], axes[2]), rotation=R)

    @classmethod
    def per_mark(cls, marks_mm: Any, *, default_mm: float | None = None, scale: str = "given") -> NoiseModel:
        """One isotropic 1-sigma per mark: ``marks_mm`` maps ``(part, mark)`` to mm; ``default_mm``
        for the marks not listed (None: every used mark must be listed)."""
        items = marks_mm.items() if isinstance(marks_mm, dict) else marks_mm
        table = []
        for key, sigma in items:
            part, mark = key
            table.append(
                ((str(part), str(mark)), _positive(sigma, f"noise of mark {mark!r} of part {part!r}"))
            )
        default = None if default_mm is None else _positive(default_mm, "noise_mm")
        return cls("per_mark", scale, marks_mm=tuple(table), default_mm=default)

    @classmethod
    def cmm(cls, a_um: float, k: float, *, origin_mm: Any = None, scale: str = "given") -> NoiseModel:
        """A CMM's maximum permissible error ``MPE_E = A + L / K`` (um; L mm): see the module docstring."""
        a = _positive(a_um, "cmm_mpe (A, um)", unit="um", maximum=None)
        kk = _positive(k, "cmm_mpe (K)", unit="(dimensionless)", maximum=None)
        origin = np.zeros(3) if origin_mm is None else np.asarray(origin_mm, dtype=float)
        if origin.shape != (3,) or not np.isfinite(origin).all():
            raise OptionError(
                f"cmm_origin_mm = {np.asarray(origin_mm).tolist()}: must be x,y,z in mm", "cmm_origin_mm"
            )
        return cls("cmm", scale, mpe_a_um=a, mpe_k=kk, origin_mm=origin)

    # ------------------------------------------------------------------ what it gives
    @property
    def is_isotropic(self) -> bool:
        """True for the one-scalar form (today's ``noise_mm``)."""
        return self.form == "isotropic"

    def sigma_instrument(
        self, points: np.ndarray, parts: tuple[str, ...], marks: tuple[tuple[str, ...], ...]
    ) -> np.ndarray:
        """The 1-sigma of every coordinate along the instrument's axes, as the model gives it.

        Parameters
        ----------
        points : ndarray, shape (L, P, M, 3), mm
            The marks (measurement frame; NaN where not measured): the CMM form takes each mark's
            distance from the origin from them.
        parts : tuple of str, length P
        marks : tuple of tuple of str
            Each part's mark names (padded slots beyond a part's marks are not measured).

        Returns
        -------
        ndarray, shape (L, P, M, 3), mm
            1 where a mark is not measured (it is used nowhere).

        Raises
        ------
        IdentificationError
            per_mark: a measured mark not in the table, and no default.
        """
        points = np.asarray(points, dtype=float)
        shape = points.shape
        if self.form == "isotropic":
            assert self.sigma_mm is not None
            sigma = np.full(shape, self.sigma_mm)
        elif self.form == "per_axis":
            sigma = np.broadcast_to(np.asarray(self.axes_mm, dtype=float), shape).copy()
        elif self.form == "per_mark":
            sigma = np.broadcast_to(self._mark_table(points, parts, marks)[None, :, :, None], shape).copy()
        else:
            assert self.mpe_a_um is not None and self.mpe_k is not None
            L = np.linalg.norm(points - self.origin_mm, axis=-1)  # mm
            mpe_mm = (self.mpe_a_um + L / self.mpe_k) * 1e-3
            sigma = np.repeat((mpe_mm / (MPE_COVERAGE * np.sqrt(2.0)))[..., None], 3, axis=-1)
        measured = np.isfinite(points).all(axis=-1)
        return np.where(measured[..., None], sigma, 1.0)

    def _mark_table(self, points, parts, marks) -> np.ndarray:
        """(P, M) 1-sigma per mark slot from the table (1 for a slot never measured)."""
        table = dict(self.marks_mm)
        measured = np.isfinite(points).all(axis=-1).any(axis=0)  # (P, M)
        out = np.ones(points.shape[1:3])
        for p, part in enumerate(parts):
            for m, mark in enumerate(marks[p]):
                sigma = table.get((part, mark), self.default_mm)
                if sigma is None:
                    if measured[p, m]:
                        from .errors import IdentificationError

                        raise IdentificationError(
                            f"mark {mark!r} of part {part!r} has no noise in the per-mark table: add a row "
                            f"{part},{mark},SIGMA_MM, or a default row *,*,SIGMA_MM"
                        )
                    continue
                out[p, m] = sigma
        return out

    def factors(
        self, points: np.ndarray, parts: tuple[str, ...], marks: tuple[tuple[str, ...], ...]
    ) -> np.ndarray:
        """``C`` (L, P, M, 3, 3), mm: each mark's covariance in the measurement frame is ``C C^T``
        (``C = rotation diag(sigma_instrument)``); the identity where a mark is not measured."""
        sigma = self.sigma_instrument(points, parts, marks)
        return self.rotation * sigma[..., None, :]

    # ------------------------------------------------------------------ recorded in the result
    def to_dict(self) -> dict[str, Any]:
        """The model as the result file records it (JSON-ready; the keys of its form only)."""
        out: dict[str, Any] = {"form": self.form, "scale": self.scale}
        if self.form == "isotropic":
            out["sigma_mm"] = self.sigma_mm
        elif self.form == "per_axis":
            out["axes_mm"] = list(self.axes_mm or ())
            out["rotation"] = self.rotation.tolist()
        elif self.form == "per_mark":
            out["marks_mm"] = [{"part": p, "mark": m, "sigma_mm": s} for (p, m), s in self.marks_mm]
            out["default_mm"] = self.default_mm
        else:
            out["mpe_a_um"], out["mpe_k"] = self.mpe_a_um, self.mpe_k
            out["origin_mm"] = self.origin_mm.tolist()
            out["mpe_coverage"] = MPE_COVERAGE
        return out

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> NoiseModel:
        """The model :meth:`to_dict` wrote."""
        form, scale = data["form"], data["scale"]
        if form == "isotropic":
            return cls.isotropic(data["sigma_mm"], scale=scale)
        if form == "per_axis":
            return cls.per_axis(data["axes_mm"], rotation=data["rotation"], scale=scale)
        if form == "per_mark":
            table = {(row["part"], row["mark"]): row["sigma_mm"] for row in data["marks_mm"]}
            return cls.per_mark(table, default_mm=data["default_mm"], scale=scale)
        return cls.cmm(data["mpe_a_um"], data["mpe_k"], origin_mm=data["origin_mm"], scale=scale)

    def describe(self) -> str:
        """The model in a few words, for the result's ``noise_source``."""
        if self.form == "isotropic":
            what = f"isotropic {self.sigma_mm:g} mm"
        elif self.form == "per_axis":
            axes = ", ".join(f"{s:g}" for s in self.axes_mm or ())
            depth = ", ".join(f"{v:.3g}" for v in self.rotation[:, 2])
            what = f"per instrument axis ({axes}) mm, the instrument's z along ({depth})"
        elif self.form == "per_mark":
            what = f"per mark ({len(self.marks_mm)} listed" + (
                f", {self.default_mm:g} mm for the others)" if self.default_mm is not None else ")"
            )
        else:
            what = f"CMM MPE {self.mpe_a_um:g} + L/{self.mpe_k:g} um (1-sigma per coordinate MPE/(2 sqrt 2))"
        return what + (
            ", its scale estimated from the rigid fits' residuals" if self.scale == "estimated" else ""
        )


# ---------------------------------------------------------------------------------- inputs
def read_noise_marks(path: str | Path) -> dict[tuple[str, str], float]:
    """A per-mark noise table: a CSV ``part,mark,sigma_mm`` (a header line, then one mark a line;
    a row ``*,*,SIGMA`` gives the marks not listed, under the key ``("*", "*")``).

    Raises
    ------
    InputError
        A missing file, a bad header, a row without three fields, a sigma that is not a positive
        number, a mark listed twice; the message names the file and the line.
    """
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8-sig")
    except OSError as error:
        raise InputError(f"{path}: cannot read the per-mark noise table ({error.strerror})") from None
    rows = list(csv.reader(text.splitlines()))
    if not rows or [c.strip().lower() for c in rows[0]] != ["part", "mark", "sigma_mm"]:
        raise InputError(f"{path}, line 1: the header must be part,mark,sigma_mm")
    table: dict[tuple[str, str], float] = {}
    for line, row in enumerate(rows[1:], start=2):
        if not row or all(not c.strip() for c in row):
            continue
        if len(row) != 3:
            raise InputError(f"{path}, line {line}: expected part,mark,sigma_mm, got {len(row)} fields")
        part, mark, value = (c.strip() for c in row)
        try:
            sigma = float(value)
        except ValueError:
            sigma = float("nan")
        if not math.isfinite(sigma) or sigma <= 0 or sigma > _MAX_SIGMA_MM:
            raise InputError(
                f"{path}, line {line}: sigma_mm {value!r} of mark {mark!r} of part {part!r} must be a number "
                f"of mm, greater than 0 and at most {_MAX_SIGMA_MM:g}"
            )
        if (part, mark) in table:
            raise InputError(f"{path}, line {line}: mark {mark!r} of part {part!r} is listed twice")
        table[part, mark] = sigma
    if not table:
        raise InputError(f"{path}: the per-mark noise table lists no mark")
    return table


def _numbers(text: str, count: int, name: str, what: str) -> tuple[float, ...]:
    try:
        values = tuple(float(v) for v in text.split(","))
    except ValueError:
        values = ()
    if len(values) != count or not all(math.isfinite(v) for v in values):
        raise OptionError(f"{name} = {text!r}: expected {what}", name)
    return values


def noise_from_flags(
    *,
    noise_axes_mm: str | None = None,
    instrument_depth_axis: str | None = None,
    noise_marks: str | Path | None = None,
    cmm_mpe: str | None = None,
    cmm_origin_mm: str | None = None,
    estimate_noise_scale: bool = False,
) -> NoiseModel | None:
    """The noise model the command line's flags give (``hardpoints identify`` and ``batch``), or None.

    Raises
    ------
    OptionError
        Two forms given, a flag of one form given without it, a malformed list; named by its flag.
    """
    given = [
        name
        for name, value in (
            ("noise_axes_mm", noise_axes_mm),
            ("noise_marks", noise_marks),
            ("cmm_mpe", cmm_mpe),
        )
        if value is not None
    ]
    if len(given) > 1:
        flags = " and ".join("--" + g.replace("_", "-") for g in given)
        raise OptionError(
            f"{given[1]} given with {flags.split(' and ')[0]}: two noise models; give one", given[1]
        )
    if instrument_depth_axis is not None and noise_axes_mm is None:
        raise OptionError(
            "instrument_depth_axis orients the per-axis noise: give --noise-axes-mm too",
            "instrument_depth_axis",
        )
    if cmm_origin_mm is not None and cmm_mpe is None:
        raise OptionError("cmm_origin_mm places the CMM of --cmm-mpe: give --cmm-mpe too", "cmm_origin_mm")
    if not given:
        if estimate_noise_scale:
            raise OptionError(
                "estimate_noise_scale estimates the scale of a noise model: give --noise-axes-mm, "
                "--noise-marks or --cmm-mpe (a scalar noise left out is estimated already)",
                "estimate_noise_scale",
            )
        return None
    scale = "estimated" if estimate_noise_scale else "given"
    if noise_axes_mm is not None:
        axes = _numbers(noise_axes_mm, 3, "noise_axes_mm", "three 1-sigma in mm, sigma_x,sigma_y,sigma_z")
        depth = (
            None
            if instrument_depth_axis is None
            else _numbers(instrument_depth_axis, 3, "instrument_depth_axis", "a direction x,y,z")
        )
        return NoiseModel.per_axis(axes, depth_axis=depth, scale=scale)
    if noise_marks is not None:
        try:
            table = read_noise_marks(noise_marks)
        except InputError as error:
            raise OptionError(f"noise_marks {error}", "noise_marks") from None
        default = table.pop(("*", "*"), None)
        return NoiseModel.per_mark(table, default_mm=default, scale=scale)
    assert cmm_mpe is not None
    a, k = _numbers(cmm_mpe, 2, "cmm_mpe", "A,K of MPE = A + L/K (A in um, K dimensionless), e.g. 1.5,333")
    origin = None if cmm_origin_mm is None else _numbers(cmm_origin_mm, 3, "cmm_origin_mm", "x,y,z in mm")
    return NoiseModel.cmm(a, k, origin_mm=origin, scale=scale)


# ---------------------------------------------------------------------------------- for the pipeline
@dataclass(frozen=True, eq=False)
class NoiseShape:
    """A noise model evaluated on a measurement, split into a scalar and a shape.

    Attributes
    ----------
    rms_mm : float
        The root-mean-square 1-sigma per coordinate over the measured marks (mm): the scalar the
        result reports as ``noise_mm`` (a model's numbers scaled by the estimated factor when its
        scale is estimated).
    sigma : ndarray, shape (L, P, M, 3)
        The 1-sigma along the instrument's axes divided by ``rms_mm`` (its mean square over the
        measured coordinates is 1).
    factors : ndarray, shape (L, P, M, 3, 3)
        ``rotation diag(sigma)``: each mark's covariance in the measurement frame, divided by
        ``rms_mm ** 2``, is ``factors factors^T``.
    rotation : ndarray, shape (3, 3)
        ``R_measurement_instrument``.
    """

    rms_mm: float
    sigma: np.ndarray
    factors: np.ndarray
    rotation: np.ndarray

    @property
    def aligned(self) -> bool:
        """True when every mark's covariance is diagonal in the measurement frame (the instrument's
        axes are the measurement frame's, or each mark's noise is isotropic)."""
        if np.abs(self.rotation - np.eye(3)).max() < 1e-15:
            return True
        return bool((self.sigma == self.sigma[..., :1]).all())

    def whitening(self) -> np.ndarray:
        """``factors^-1`` (L, P, M, 3, 3): a residual 3-vector times it has unit covariance (scaled)."""
        return np.swapaxes(self.rotation, -1, -2) / self.sigma[..., :, None]


def noise_shape(
    model: NoiseModel,
    points: np.ndarray,
    parts: tuple[str, ...],
    marks: tuple[tuple[str, ...], ...],
) -> NoiseShape:
    """The model on the marks ``points`` (L, P, M, 3), mm: its RMS 1-sigma and its shape."""
    sigma = model.sigma_instrument(points, parts, marks)
    measured = np.isfinite(points).all(axis=-1)
    rms = float(np.sqrt(np.mean(sigma[measured] ** 2))) if measured.any() else 1.0
    relative = sigma / rms
    return NoiseShape(rms, relative, model.rotation * relative[..., None, :], model.rotation)
