"""The JSON form of a result, schema ``hardpoints.result/2``: written, read and checked here.

A :class:`~hardpoints.result.Result` (an identification, or a simulator's truth) is written as
one JSON document, and, for a long sweep, a ``.npz`` *sidecar* beside it holding the
per-load-case arrays. All lengths are millimetres, in the global frame of the reference load case.

Layout (``src/hardpoints/schema/result-2.json``, the JSON Schema of it, is the one description of
what a file may contain: the reader walks it, and the tests check this writer against it)::

    {"schema": "hardpoints.result/2", "kind": "identification" | "truth", "units": "mm",
     "frame": "...", "hardpoints_version": "0.1.0", "mechanism": "...", "source": "marks.csv" | null,
     "reference_load_case": "0", "n_load_cases": L, "load_cases": ["0", ...],
     "noise_mm": 0.0191, "noise_source": "...", "uncertainty_method": "first_order" | "none",
     "sidecar": null | "result.cases.npz",
     "parts": [{"name", "marks": [M labels], "n_marks": M, "n_load_cases", "rms_fit_residual_mm",
                "max_fit_residual_mm", "reference_marks_mm": [M x ([x, y, z] or null)],
                "mark_residuals_mm": [M x [L numbers or null]]}],
     "joints": [{"name", "type", "parts": [S1, S2], "location", "axis", "axis2" ([x, y, z] or null),
                 "rms_residual_mm", "max_residual_mm", "singular_values", "well_determined", "notes",
                 "n_load_cases", "residuals_mm": [L], "trajectory_mm": [L x ([x, y, z] or null)],
                 "uncertainty": null | {...}, "monte_carlo": null | {...},
                 "systematic_mm", "axis_systematic_deg", "error_95_mm", "axis_error_95_deg",
                 "extra": {...}}],
     "outliers": [{"part", "mark", "load_case", "offset_mm"}], "warnings": ["..."],
     "simulation": {...},                                    (a truth's simulation details, optional)
     "noise_model": {...},                 (the noise model used, optional: form, scale, its numbers,
                                            rms_mm; docs/noise.md)
     "suspension": {...}}                  (the wheel corner's characteristics, optional: a mechanism
                                            with a [suspension] table; docs/suspension.md)

An uncertainty is ``{"method", "noise_mm", "covariance_mm2", "sigma_mm", "sigma_directions",
"ellipsoid_95", "axis_sigma_deg", "axis_cone_95_deg", "axis2_sigma_deg", "axis2_cone_95_deg",
"draws"}``, every key present, null where not applicable or not computable; ``method`` is
``"first_order"`` in ``uncertainty`` and ``"monte_carlo"`` in ``monte_carlo``. ``sigma_mm``,
``sigma_directions`` and ``ellipsoid_95`` are derived from ``covariance_mm2`` for the reader of
the file; hardpoints recomputes them from it (as it recomputes a joint's ``n_load_cases`` from its
trajectory).

``systematic_mm`` and ``axis_systematic_deg`` bound the model error of an elastic joint (null for
an ideal one); ``error_95_mm`` and ``axis_error_95_deg`` (the 95% sphere and cone, noise and
systematic error together) are derived for the reader of the file. The four are optional: a
file written before them reads as one without bounds.

Numbers are JSON numbers; NaN and infinity are written as null and read back as NaN. In ``extra``
and ``simulation`` (free-form tables, nested at most 32 deep) null is read as NaN too (a figure
that could not be computed), and in ``extra`` a list of exactly ``n_load_cases`` numbers or nulls
is read as an (L,) float array: that is how an (L,) array of ``extra`` (``travel_mm``, ``slide_mm``)
is written. The JSON is compact (``indent=2`` on request) and streamed to the file.

**Sidecar.** Above :data:`SIDECAR_LOAD_CASES` load cases (or when asked), every per-load-case
array (parts' ``mark_residuals_mm``, joints' ``residuals_mm``, ``trajectory_mm`` and (L,) arrays
of ``extra``) goes to ``<name>.cases.npz`` beside ``<name>.json`` (:func:`sidecar_path`), float64,
with the shape the JSON field would have (``mark_residuals_mm``: (M, L)), under a key made of
indices (``part3.mark_residuals_mm``, ``joint0.trajectory_mm``, ``joint0.extra.travel_mm``); the
field holds ``{"sidecar": "<key>"}`` and ``$.sidecar`` the file name, resolved relative to the
JSON file's folder when read. A result written inline removes an older sidecar beside it, in the
same all-or-nothing write (:func:`result_contents`).

**Reading** (:func:`read_result`) checks every field before it is used and refuses, with one
message naming the file and the JSON path (``$.joints[2].location: expected a list of 3 numbers
or null, found a list of 2``): a value of the wrong type or shape, an unknown field, a missing
one, a key given twice in one table, ``NaN`` or ``Infinity`` tokens (not JSON), numbers beyond
the float range, deep nesting. The JSON Schema is walked by :mod:`hardpoints.io._schema`; what a
JSON Schema cannot say is checked by :func:`_consistency` (the schema's ``description`` lists
it): ``n_load_cases`` is the length of ``load_cases``; a part's ``n_marks`` is the length of its
``marks``, which ``reference_marks_mm`` and ``mark_residuals_mm`` follow; every per-load-case
list has ``n_load_cases`` entries; joint names and part names are not given twice; every
sidecar array exists with its shape and dtype. A ``hardpoints.result/1`` file (an older
hardpoints) is checked against ``schema/result-1.json`` and converted to these objects, with a
warning saying so.
"""

from __future__ import annotations

import io
import json
import math
import os
from collections.abc import Callable, Iterator
from functools import cache
from pathlib import Path
from typing import TYPE_CHECKING, Any, BinaryIO

import numpy as np

from ..errors import InputError
from ..joints import JOINT_TYPES
from ..result import (
    SCHEMA,
    UNCERTAINTY_METHODS,
    JointInPart,
    JointModelTest,
    JointResult,
    JointUncertainty,
    PartFit,
    Result,
    TypeCandidate,
    TypeSelection,
)
from ._json import PLAIN_KEY, as_array, as_float, bracket, extra_value, floats, free_value, load_json
from ._outputs import REMOVE, Content, _Remove
from ._result_1 import SCHEMA_1, from_schema_1
from ._schema import SCHEMAS, Problem, Validator, shipped_schema

if TYPE_CHECKING:
    from ..suspension import SuspensionCharacteristics

__all__ = [
    "SCHEMA",
    "SCHEMA_1",
    "SCHEMA_PATH",
    "SIDECAR_LOAD_CASES",
    "check_document",
    "needs_sidecar",
    "read_result",
    "result_contents",
    "result_from_dict",
    "result_json",
    "result_to_dict",
    "schema_document",
    "sidecar_arrays",
    "sidecar_path",
    "write_result_json",
]

#: The JSON Schema (draft 2020-12) of ``hardpoints.result/2``, shipped with the package: the one
#: description of what a result file may contain (the reader walks it, :func:`check_document`).
SCHEMA_PATH = SCHEMAS / "result-2.json"
#: Free-form tables (``extra``, ``simulation``) nest at most this deep (the schema's ``free_<k>``).
MAX_DEPTH = 32
#: Above this many load cases the per-load-case arrays go to the sidecar by default.
SIDECAR_LOAD_CASES = 5000
#: What replaces ``.json`` in the sidecar's file name.
SIDECAR_SUFFIX = ".cases.npz"
FRAME = "global frame of the reference load case (= frame of S1 of every joint)"
KINDS = ("identification", "truth")


def schema_document() -> dict[str, Any]:
    """The JSON Schema of ``hardpoints.result/2`` (:data:`SCHEMA_PATH`), as a dict (a copy of its own)."""
    document: dict[str, Any] = json.loads(SCHEMA_PATH.read_text(encoding="utf-8"))
    return document


# ================================================================================== writing
def sidecar_path(json_path: str | os.PathLike[str]) -> Path:
    """The sidecar beside a result file: ``result.json`` -> ``result.cases.npz`` (any other name:
    ``.cases.npz`` appended)."""
    path = Path(json_path)
    stem = path.name[: -len(path.suffix)] if path.suffix.lower() == ".json" else path.name
    return path.with_name(stem + SIDECAR_SUFFIX)


def needs_sidecar(result: Result) -> bool:
    """True when the result has more than :data:`SIDECAR_LOAD_CASES` load cases."""
    return len(result.load_cases) > SIDECAR_LOAD_CASES


def result_to_dict(result: Result, *, sidecar_name: str | None = None) -> dict[str, Any]:
    """The JSON document of a result (schema ``hardpoints.result/2``), ready for ``json.dump``.

    Parameters
    ----------
    result : Result
    sidecar_name : str, optional
        The sidecar's file name: every per-load-case array is then a ``{"sidecar": key}``
        reference (the arrays themselves: :func:`sidecar_arrays`); inline if None.

    Returns
    -------
    dict
        Plain JSON values only (no NaN: null).

    Raises
    ------
    ValueError
        A per-load-case array not aligned with ``result.load_cases`` (a programming error: the
        file would not read back), an unknown ``kind`` or ``uncertainty_method``.
    """
    return _Encoder(result, sidecar_name).document


def sidecar_arrays(result: Result) -> dict[str, np.ndarray]:
    """The per-load-case arrays of a result by sidecar key, float64, NaN for NaN and infinity.

    Keys and shapes: ``part<k>.mark_residuals_mm`` (M, L), ``joint<k>.residuals_mm`` (L,),
    ``joint<k>.trajectory_mm`` (L, 3), ``joint<k>.extra.<name>`` (L,) (``<name>`` is the index of
    the entry in ``extra`` when the name is not a plain identifier).
    """
    return {key: _finite_or_nan(value) for key, value in _Encoder(result, "-").arrays.items()}


def result_contents(
    result: Result,
    json_name: str | os.PathLike[str],
    *,
    sidecar: bool | None = None,
    indent: int | None = None,
) -> tuple[Callable[[BinaryIO], None], Callable[[BinaryIO], None] | _Remove | None]:
    """The content of a result file and of its sidecar, as writers for :func:`~hardpoints.io.write_outputs`.

    Parameters
    ----------
    result : Result
    json_name : path
        The JSON file to be written (its name gives the sidecar's, :func:`sidecar_path`);
        ``"-"`` (standard output) is always written inline.
    sidecar : bool, optional
        True: write the sidecar; False: every array inline; None (default): the sidecar above
        :data:`SIDECAR_LOAD_CASES` load cases.
    indent : int, optional
        Indentation of the JSON; compact (no spaces) by default.

    Returns
    -------
    (callable, callable, REMOVE or None)
        ``write(handle)`` of the JSON (streamed), and the content of the sidecar's path
        (:func:`sidecar_path`) for :func:`~hardpoints.io.write_outputs`: ``write(handle)`` of the
        ``.npz``; :data:`~hardpoints.io._outputs.REMOVE` when the arrays are inline (an older
        sidecar there belongs to an earlier result and goes, in the same all-or-nothing write);
        None for standard output.

    Raises
    ------
    ValueError
        ``sidecar=True`` with ``json_name`` ``"-"``, or an array not aligned with the load cases.
    """
    stdout = os.fspath(json_name) == "-"
    if sidecar and stdout:
        raise ValueError("standard output cannot have a sidecar beside it: give the result a file name")
    if sidecar is None:
        sidecar = needs_sidecar(result) and not stdout
    encoder = _Encoder(result, sidecar_path(json_name).name if sidecar else None)
    document = encoder.document
    separators = (",", ":") if indent is None else (",", ": ")

    def write_json(handle: BinaryIO) -> None:
        text = io.TextIOWrapper(handle, encoding="utf-8", newline="\n", write_through=False)
        try:
            json.dump(document, text, indent=indent, separators=separators, allow_nan=False)
            text.write("\n")
            text.flush()
        finally:
            text.detach()  # the caller owns the handle

    if not sidecar:
        return write_json, None if stdout else REMOVE
    arrays = encoder.arrays

    def write_npz(handle: BinaryIO) -> None:
        finite: dict[str, Any] = {key: _finite_or_nan(value) for key, value in arrays.items()}
        np.savez(handle, **finite)

    return write_json, write_npz


def result_json(result: Result, *, indent: int | None = None) -> Callable[[BinaryIO], None]:
    """The JSON of a result with every array inline, as a streamed writer for ``write_outputs``."""
    return result_contents(result, "-", sidecar=False, indent=indent)[0]


def write_result_json(
    result: Result,
    path: str | os.PathLike[str],
    *,
    sidecar: bool | None = None,
    indent: int | None = None,
) -> list[Path]:
    """Write a result as JSON (and its sidecar, see :func:`result_contents`), all or nothing.

    Both paths are checked before anything is written (:func:`~hardpoints.io.check_outputs`),
    and written in one :func:`~hardpoints.io.write_outputs` call; a result written inline removes
    an older sidecar beside it in that call (it belongs to an earlier result).

    Returns
    -------
    list of Path
        The files written: the JSON, then the sidecar if there is one.

    Raises
    ------
    OutputError
        A path cannot be written; nothing is written then.
    """
    from ._outputs import check_outputs, write_outputs

    write_json, write_npz = result_contents(result, path, sidecar=sidecar, indent=indent)
    sidecar_file = None if write_npz is None else sidecar_path(path)
    outputs = check_outputs({"the result file": path, "the result's sidecar": sidecar_file})
    contents: list[tuple[Any, Content]] = [(outputs["the result file"], write_json)]
    if write_npz is not None:
        contents.append((outputs["the result's sidecar"], write_npz))
    write_outputs(contents)
    return [output.path for output, content in contents if content is not REMOVE]


class _Encoder:
    """The JSON document of a result and, with a sidecar, the arrays it refers to."""

    def __init__(self, result: Result, sidecar_name: str | None) -> None:
        self.result = result
        self.n = len(result.load_cases)
        self.sidecar = sidecar_name
        self.arrays: dict[str, np.ndarray] = {}
        if result.kind not in KINDS:
            raise ValueError(f"result kind {result.kind!r}: expected one of {KINDS}")
        if result.uncertainty_method not in UNCERTAINTY_METHODS:
            raise ValueError(
                f"uncertainty_method {result.uncertainty_method!r}: expected one of {UNCERTAINTY_METHODS}"
            )
        from .. import __version__

        document: dict[str, Any] = {
            "schema": SCHEMA,
            "kind": result.kind,
            "units": "mm",
            "frame": FRAME,
            "hardpoints_version": __version__,
            "mechanism": str(result.mechanism),
            "source": None if result.source is None else str(result.source),
            "reference_load_case": str(result.reference_load_case),
            "n_load_cases": self.n,
            "load_cases": [str(c) for c in result.load_cases],
            "noise_mm": _number(result.noise_mm),
            "noise_source": str(result.noise_source),
            "uncertainty_method": result.uncertainty_method,
            "sidecar": sidecar_name,
            "parts": [self._part(k, part) for k, part in enumerate(result.parts)],
            "joints": [self._joint(k, joint) for k, joint in enumerate(result.joints)],
            "outliers": [_outlier(o) for o in result.outliers],
            "outlier_runs": [_outlier_run(r) for r in getattr(result, "outlier_runs", [])],
            "warnings": [str(w) for w in result.warnings],
        }
        if result.simulation is not None:
            document["simulation"] = _clean(result.simulation, "simulation")
        if result.suspension is not None:
            document["suspension"] = _clean(_suspension(result.suspension), "suspension")
        if getattr(result, "noise_model", None) is not None:
            document["noise_model"] = _clean(result.noise_model, "noise_model")
        self.document = document

    def _aligned(self, values: Any, shape: tuple[int, ...], what: str) -> np.ndarray:
        array = np.asarray(values, dtype=float)
        if array.shape != shape:
            raise ValueError(
                f"{what}: shape {array.shape}, expected {shape} (aligned with the {self.n} load cases)"
            )
        return array

    def _per_case(self, key: str, array: np.ndarray, inline: Callable[[np.ndarray], Any]) -> Any:
        if self.sidecar is None:
            return inline(array)
        self.arrays[key] = array
        return {"sidecar": key}

    def _part(self, k: int, part: PartFit) -> dict[str, Any]:
        marks = [str(m) for m in part.marks]
        what = f"part {part.name!r}"
        residuals = self._aligned(part.mark_residuals_mm, (self.n, len(marks)), f"{what}: mark_residuals_mm")
        reference = np.asarray(part.reference_marks_mm, dtype=float)
        if reference.shape != (len(marks), 3):
            raise ValueError(
                f"{what}: reference_marks_mm has shape {reference.shape}, expected ({len(marks)}, 3)"
            )
        return {
            "name": str(part.name),
            "marks": marks,
            "n_marks": len(marks),
            "n_load_cases": int(part.n_load_cases),
            "rms_fit_residual_mm": _number(part.rms_fit_residual_mm),
            "max_fit_residual_mm": _number(part.max_fit_residual_mm),
            "reference_marks_mm": _rows(reference),
            "mark_residuals_mm": self._per_case(f"part{k}.mark_residuals_mm", residuals.T, _nullable),
        }

    def _joint(self, k: int, joint: JointResult) -> dict[str, Any]:
        what = f"joint {joint.name!r}"
        residuals = self._aligned(joint.residuals_mm, (self.n,), f"{what}: residuals_mm")
        trajectory = self._aligned(joint.trajectory_mm, (self.n, 3), f"{what}: trajectory_mm")
        if self.result.uncertainty_method == "none" and joint.uncertainty is not None:
            raise ValueError(f"{what}: has an uncertainty, but the result's uncertainty_method is 'none'")
        parts = [str(p) for p in joint.parts]
        if len(parts) != 2:
            raise ValueError(f"{what}: parts {joint.parts!r}: expected (S1, S2)")
        extra: dict[str, Any] = {}
        for index, (name, value) in enumerate(joint.extra.items()):
            name = str(name)
            if _is_per_case(value, self.n):
                label = name if PLAIN_KEY.fullmatch(name) else str(index)
                extra[name] = self._per_case(
                    f"joint{k}.extra.{label}", np.asarray(value, dtype=float), _nullable
                )
            else:
                extra[name] = _clean(value, f"{what}: extra[{name!r}]")
        return {
            "name": str(joint.name),
            "type": str(joint.type),
            "parts": parts,
            "location": _vector(joint.location),
            "axis": _vector(joint.axis),
            "axis2": _vector(joint.axis2),
            "rms_residual_mm": _number(joint.rms_residual_mm),
            "max_residual_mm": _number(joint.max_residual_mm),
            "singular_values": _nullable(np.asarray(joint.singular_values, dtype=float).reshape(-1)),
            "well_determined": bool(joint.well_determined),
            "notes": [str(n) for n in joint.notes],
            "n_load_cases": int(np.isfinite(trajectory).all(axis=-1).sum()),
            "residuals_mm": self._per_case(f"joint{k}.residuals_mm", residuals, _nullable),
            "trajectory_mm": self._per_case(f"joint{k}.trajectory_mm", trajectory, _rows),
            "uncertainty": _uncertainty(joint.uncertainty, "first_order", what),
            "monte_carlo": _uncertainty(joint.monte_carlo, "monte_carlo", what),
            "systematic_mm": _number(joint.systematic_mm),
            "axis_systematic_deg": _number(joint.axis_systematic_deg),
            "error_95_mm": _number(joint.error_95_mm),
            "axis_error_95_deg": _number(joint.axis_error_95_deg),
            "estimator": None if joint.estimator is None else str(joint.estimator),
            "in_part_frames": None
            if joint.in_part_frames is None
            else [
                {
                    "part": str(p.part),
                    "location": _vector(p.location),
                    "axis": _vector(p.axis),
                    "axis2": _vector(p.axis2),
                    "sigma_mm": _vector(p.sigma_mm),
                }
                for p in joint.in_part_frames
            ],
            "model_test": None if joint.model_test is None else _model_test(joint.model_test),
            "type_selection": None if joint.type_selection is None else _type_selection(joint.type_selection),
            "extra": extra,
        }


def _model_test(test: JointModelTest) -> dict[str, Any]:
    return {
        "distribution": str(test.distribution),
        "statistic": _number(test.statistic),
        "dof": int(test.dof),
        "dof_free": int(test.dof_free),
        "p_value": _number(test.p_value),
        "false_alarm": _number(test.false_alarm),
        "rejected": bool(test.rejected),
    }


def _type_selection(selection: TypeSelection) -> dict[str, Any]:
    return {
        "chosen": str(selection.chosen),
        "candidates": [
            {
                "type": str(c.type),
                "cost": _number(c.cost),
                "log_likelihood": _number(c.log_likelihood),
                "rms_residual_mm": _number(c.rms_residual_mm),
                "dof": int(c.dof),
                "p_value": _number(c.p_value),
                "rejected": bool(c.rejected),
                "decision": str(c.decision),
            }
            for c in selection.candidates
        ],
        "false_alarm": _number(selection.false_alarm),
        "rotation_directions": int(selection.rotation_directions),
        "cannot_tell": None if selection.cannot_tell is None else str(selection.cannot_tell),
    }


def _type_selection_from(value: dict[str, Any] | None) -> TypeSelection | None:
    if value is None:
        return None
    candidates = tuple(
        TypeCandidate(
            **{**c, **{k: float(c[k]) for k in ("cost", "log_likelihood", "rms_residual_mm", "p_value")}}
        )
        for c in value["candidates"]
    )
    return TypeSelection(
        value["chosen"], candidates, float(value["false_alarm"]), int(value["rotation_directions"]),
        value["cannot_tell"],
    )  # fmt: skip


def _is_per_case(value: Any, n: int) -> bool:
    """An (L,) numeric array of ``extra``: written like the other per-load-case arrays."""
    return isinstance(value, np.ndarray) and value.shape == (n,) and value.dtype.kind in "biuf"


def _uncertainty(u: JointUncertainty | None, method: str, what: str) -> dict[str, Any] | None:
    if u is None:
        return None
    if u.method != method:
        raise ValueError(f"{what}: an uncertainty of method {u.method!r} where {method!r} belongs")
    cov = None if u.covariance_mm2 is None else np.asarray(u.covariance_mm2, dtype=float)
    if cov is not None and cov.shape != (3, 3):
        raise ValueError(f"{what}: covariance_mm2 has shape {cov.shape}, expected (3, 3)")
    finite = cov is not None and bool(np.isfinite(cov).all())
    ellipsoid = u.ellipsoid_95 if finite else None
    return {
        "method": method,
        "noise_mm": _number(u.noise_mm),
        "covariance_mm2": None if cov is None else _nullable(cov),
        "sigma_mm": _nullable(u.sigma_mm) if finite else None,
        "sigma_directions": _nullable(u.sigma_directions) if finite else None,
        "ellipsoid_95": None
        if ellipsoid is None
        else {
            "semi_axes_mm": _nullable(np.asarray(ellipsoid["semi_axes_mm"], dtype=float)),
            "directions": _nullable(np.asarray(ellipsoid["directions"], dtype=float)),
        },
        "axis_sigma_deg": _number(u.axis_sigma_deg),
        "axis_cone_95_deg": _number(u.axis_cone_95_deg),
        "axis2_sigma_deg": _number(u.axis2_sigma_deg),
        "axis2_cone_95_deg": _number(u.axis2_cone_95_deg),
        "draws": None if u.draws is None else int(u.draws),
    }


def _outlier(outlier: Any) -> dict[str, Any]:
    get = outlier.get if isinstance(outlier, dict) else lambda key: getattr(outlier, key)
    try:
        return {
            "part": str(get("part")),
            "mark": str(get("mark")),
            "load_case": str(get("load_case")),
            "offset_mm": _number(get("offset_mm")),
        }
    except (AttributeError, KeyError) as error:
        raise ValueError(
            f"outlier {outlier!r}: expected part, mark, load_case and offset_mm ({error})"
        ) from None


def _outlier_run(run: Any) -> dict[str, Any]:
    """A run of a bad mark over consecutive load cases (:class:`hardpoints.screening.OutlierRun`)."""
    run = run if isinstance(run, dict) else run.to_dict()
    try:
        partner = run["swapped_with"]
        return {
            "part": str(run["part"]),
            "mark": str(run["mark"]),
            "first_load_case": str(run["first_load_case"]),
            "last_load_case": str(run["last_load_case"]),
            "load_cases": int(run["load_cases"]),
            "max_offset_mm": _number(run["max_offset_mm"]),
            "swapped_with": None if partner is None else [str(partner[0]), str(partner[1])],
        }
    except (KeyError, IndexError, TypeError, ValueError) as error:
        raise ValueError(f"outlier run {run!r}: expected the keys of OutlierRun.to_dict ({error})") from None


def _suspension(corner: SuspensionCharacteristics) -> dict[str, Any]:
    """The ``"suspension"`` table of a wheel corner's characteristics (arrays and NaN as they are:
    :func:`_clean` writes them)."""
    rolling, geometry = corner.roll_centre, corner.bump_geometry
    return {
        "side": corner.side,
        "axle": corner.axle,
        "upright": corner.upright,
        "chassis": corner.chassis,
        "frame": corner.frame,
        "wheel_centre_mm": corner.wheel_centre_mm,
        "spin_axis": corner.spin_axis,
        "contact_patch_mm": corner.contact_patch_mm,
        "steer_axis_source": corner.steer_axis_source,
        "steer_axis_point_mm": corner.steer_axis_point_mm,
        "steer_axis_direction": corner.steer_axis_direction,
        "reference": {k: float(v) for k, v in corner.reference.items()},
        "reference_sigma": {k: float(v) for k, v in corner.reference_sigma.items()},
        "reference_truncation": {k: float(v) for k, v in corner.reference_truncation.items()},
        "sigma_source": corner.sigma_source,
        "camber_deg": corner.camber_deg,
        "toe_deg": corner.toe_deg,
        "steer_angle_deg": corner.steer_angle_deg,
        "wheel_centre_per_load_case_mm": corner.wheel_centre_per_load_case_mm,
        "wheel_travel_mm": corner.wheel_travel_mm,
        "half_track_change_mm": corner.half_track_change_mm,
        "curves": {
            key: None
            if curve is None
            else {
                "slope": float(curve.slope),
                "sigma": float(curve.sigma),
                "degree": int(curve.degree),
                "n_points": len(curve.load_cases),
                "load_cases": list(curve.load_cases),
                "coefficients": curve.coefficients,
                "tangent": float(curve.tangent),
                "tangent_sigma": float(curve.tangent_sigma),
            }
            for key, curve in corner.curves.items()
        },
        "roll_centre": None
        if rolling is None
        else {
            "height_mm": float(rolling.height_mm),
            "sigma_mm": float(rolling.sigma_mm),
            "instant_centre_mm": rolling.instant_centre_mm,
            "source": rolling.source,
            "truncation_mm": float(rolling.truncation_mm),
        },
        "bump_geometry": None
        if geometry is None
        else {
            "figures": {k: float(v) for k, v in geometry.figures.items()},
            "sigma": {k: float(v) for k, v in geometry.sigma.items()},
            "load_cases": list(geometry.load_cases),
            "source": geometry.source,
            "truncation": {k: float(geometry.truncation.get(k, np.nan)) for k in geometry.figures},
            "notes": {k: str(v) for k, v in geometry.notes.items()},
        },
    }


def _systematic(joint: dict[str, Any], key: str, present: bool) -> float | None:
    """A systematic bound read back: None for an ideal joint, a joint without a first-order
    uncertainty (the bound is computed with it) or a file from before the bounds; NaN for an
    elastic joint's bound that could not be computed (written as null)."""
    value = joint.get(key)
    if value is not None:
        return float(value)
    kind = JOINT_TYPES.get(joint["type"])
    computed = key in joint and present and joint["uncertainty"] is not None
    return float("nan") if computed and kind is not None and kind.elastic else None


def _number(x: Any) -> float | None:
    """A float for JSON: None for None, NaN or infinity (JSON has neither)."""
    if x is None:
        return None
    x = float(x)
    return x if math.isfinite(x) else None


def _vector(v: Any) -> list[float | None] | None:
    return None if v is None else _nullable(np.asarray(v, dtype=float).reshape(-1))


def _nullable(array: np.ndarray) -> Any:
    """Nested lists of floats, None where not finite (vectorised: long sweeps)."""
    array = np.asarray(array, dtype=float)
    finite = np.isfinite(array)
    if finite.all():
        return array.tolist()
    values = array.astype(object)
    values[~finite] = None
    return values.tolist()


def _rows(array: np.ndarray) -> list[Any]:
    """(N, 3) -> one [x, y, z] per row, a row with no finite value as None."""
    rows = _nullable(array)
    for k in np.flatnonzero(~np.isfinite(array).any(axis=-1)):
        rows[k] = None
    return rows


def _finite_or_nan(array: np.ndarray) -> np.ndarray:
    array = np.asarray(array, dtype=np.float64)
    return np.where(np.isfinite(array), array, np.nan)


def _clean(value: Any, what: str, depth: int = 0) -> Any:
    """A free-form value (``extra``, ``simulation``) as JSON: arrays to lists, NaN to null."""
    if depth > MAX_DEPTH:
        raise ValueError(f"{what}: nested more than {MAX_DEPTH} deep")
    if isinstance(value, dict):
        return {str(k): _clean(v, what, depth + 1) for k, v in value.items()}
    if isinstance(value, np.ndarray) and value.dtype.kind in "biuf":
        return _nullable(value) if value.dtype.kind == "f" else value.tolist()
    if isinstance(value, list | tuple | np.ndarray):
        return [_clean(v, what, depth + 1) for v in value]
    if value is None or isinstance(value, str | bool):
        return value
    if isinstance(value, np.bool_):
        return bool(value)
    if isinstance(value, int | np.integer):
        return int(value)
    if isinstance(value, float | np.floating):
        return _number(value)
    raise TypeError(f"{what}: cannot write a {type(value).__name__} as JSON")


# ================================================================================== reading
def read_result(path: str | os.PathLike[str]) -> Result:
    """Read a ``result.json`` (or a simulator's ``truth.json``): schema ``hardpoints.result/2``, or
    the older ``hardpoints.result/1`` (converted, with a warning in the result's warnings).

    The file is checked field by field before it is used (see the module docstring): a hand-edited
    file with a string where a number belongs, a location of two numbers, an unknown field,
    ``NaN`` or ``Infinity`` (not JSON) or deep nesting is refused with one message naming the file
    and the JSON path of the field (``$.joints[2].location``). A sidecar named in ``$.sidecar`` is
    read from the JSON file's folder.

    Returns
    -------
    Result

    Raises
    ------
    InputError
        The file (or its sidecar) is missing, not JSON, or not a valid result.
    """
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8-sig")
    except FileNotFoundError:
        raise InputError(f"{path}: result file not found") from None
    except IsADirectoryError:
        raise InputError(f"{path}: is a folder, not a result file") from None
    except (OSError, UnicodeDecodeError) as error:
        raise InputError(f"{path}: cannot read the result file ({error})") from None
    data = load_json(text, str(path), "result file")
    del text
    return result_from_dict(data, str(path), path.parent)


def result_from_dict(
    data: Any, source: str | None = None, folder: str | os.PathLike[str] | None = None
) -> Result:
    """A result from its JSON document (``json.loads`` of a result file), checked first.

    Parameters
    ----------
    data : dict
        Schema ``hardpoints.result/2`` or ``hardpoints.result/1``.
    source : str, optional
        How messages name the document (the file).
    folder : path, optional
        Where the sidecar named in ``$.sidecar`` is; without it a document with sidecar
        references is refused.

    Raises
    ------
    InputError
        ``"<source>: <JSON path>: <what is wrong>"``.
    """
    where = source or "the result"
    if not isinstance(data, dict) or data.get("schema") not in (SCHEMA, SCHEMA_1):
        found = data.get("schema") if isinstance(data, dict) else f"a JSON {_json_type(data)}"
        raise InputError(
            f"{where}: expected a result of schema {SCHEMA!r} (or the older {SCHEMA_1!r}), "
            f"found {_short(found)!r}"
        )
    if data["schema"] == SCHEMA_1:
        return from_schema_1(data, where)
    problem = check_document(data)
    if problem is not None:
        raise InputError(f"{where}: {problem[0]}: {problem[1]}")
    arrays = _Sidecar(data, where, folder).arrays()
    return _decode(data, arrays)


def check_document(data: Any) -> Problem | None:
    """The first field of a ``hardpoints.result/2`` document that is wrong: (JSON path, problem), or None.

    Everything but the sidecar's content (which needs the file): the JSON Schema
    (:data:`SCHEMA_PATH`, walked by :mod:`hardpoints.io._schema`), then what a JSON Schema cannot
    say (:func:`_consistency`).
    """
    problem = _validator().check(data)
    return problem if problem is not None else _consistency(data)


@cache
def _validator() -> Validator:
    return Validator([shipped_schema("result-2.json")], "a result")


def _short(value: Any) -> Any:
    return value[:80] if isinstance(value, str) else value if not isinstance(value, int) else str(value)[:80]


def _json_type(value: Any) -> str:
    return {list: "list", str: "text", bool: "boolean", type(None): "null"}.get(type(value), "number")


def _is_reference(value: Any) -> bool:
    """``{"sidecar": "<key>"}``: an array kept in the sidecar (of a checked document)."""
    return type(value) is dict and len(value) == 1 and isinstance(value.get("sidecar"), str)


def _references(data: dict[str, Any]) -> Iterator[tuple[str, Any, tuple[int, ...]]]:
    """Every field of a checked document that may be kept in the sidecar: (JSON path, value, the
    shape of its array); the entries of ``extra`` only when they are sidecar references."""
    n = len(data["load_cases"])
    for p, part in enumerate(data["parts"]):
        yield f"$.parts[{p}].mark_residuals_mm", part["mark_residuals_mm"], (len(part["marks"]), n)
    for j, joint in enumerate(data["joints"]):
        yield f"$.joints[{j}].residuals_mm", joint["residuals_mm"], (n,)
        yield f"$.joints[{j}].trajectory_mm", joint["trajectory_mm"], (n, 3)
        for key, value in joint["extra"].items():
            if _is_reference(value):
                yield _extra_path(j, key), value, (n,)


def _extra_path(j: int, key: str) -> str:
    """The JSON path of an ``extra`` entry of joint ``j``, as the sidecar's references name it."""
    return f"$.joints[{j}].extra{bracket(key)}"


def _consistency(data: dict[str, Any]) -> Problem | None:
    """What the JSON Schema cannot say (its ``description`` lists it): lengths that follow other
    fields, names given twice; the sidecar's arrays are checked when it is read (:class:`_Sidecar`)."""
    n = len(data["load_cases"])
    if int(data["n_load_cases"]) != n:
        return "$.n_load_cases", f"{int(data['n_load_cases'])}, but $.load_cases lists {n}"
    per_case = f"one value per load case ({n})"
    names: set[str] = set()
    for p, part in enumerate(data["parts"]):
        at = f"$.parts[{p}]"
        if part["name"] in names:
            return f"{at}.name", f"the part name {part['name'][:40]!r} is given twice"
        names.add(part["name"])
        m = len(part["marks"])
        if int(part["n_marks"]) != m:
            return f"{at}.n_marks", f"{int(part['n_marks'])}, but {at}.marks lists {m}"
        if len(part["reference_marks_mm"]) != m:
            return (
                f"{at}.reference_marks_mm",
                f"expected one entry per mark ({m}), found {len(part['reference_marks_mm'])}",
            )
        residuals = part["mark_residuals_mm"]
        if not _is_reference(residuals):
            if len(residuals) != m:
                return f"{at}.mark_residuals_mm", f"expected one list per mark ({m}), found {len(residuals)}"
            for k, row in enumerate(residuals):
                if len(row) != n:
                    return f"{at}.mark_residuals_mm[{k}]", f"expected {per_case}, found {len(row)}"
    names = set()
    for j, joint in enumerate(data["joints"]):
        at = f"$.joints[{j}]"
        if joint["name"] in names:
            return f"{at}.name", f"the joint name {joint['name'][:40]!r} is given twice"
        names.add(joint["name"])
        for key in ("residuals_mm", "trajectory_mm"):
            value = joint[key]
            if not _is_reference(value) and len(value) != n:
                return f"{at}.{key}", f"expected {per_case}, found {len(value)}"
    corner = data.get("suspension")
    return None if corner is None else _suspension_consistency(corner, n)


def _suspension_consistency(corner: dict[str, Any], n: int) -> Problem | None:
    """The suspension's per-load-case lists follow the load cases, a curve's ``n_points`` its load cases."""
    for key in ("camber_deg", "toe_deg", "steer_angle_deg", "wheel_centre_per_load_case_mm") + (
        "wheel_travel_mm",
        "half_track_change_mm",
    ):
        if corner.get(key) is not None and len(corner[key]) != n:
            return f"$.suspension.{key}", f"expected one value per load case ({n}), found {len(corner[key])}"
    for key, curve in corner["curves"].items():
        if curve is not None and int(curve["n_points"]) != len(curve["load_cases"]):
            at = f"$.suspension.curves.{key}"
            return (
                f"{at}.n_points",
                f"{int(curve['n_points'])}, but {at}.load_cases lists {len(curve['load_cases'])}",
            )
    return None


# ---------------------------------------------------------------------------------- sidecar
class _Sidecar:
    """The arrays a checked document keeps in its sidecar, each checked against its field."""

    def __init__(self, data: dict[str, Any], where: str, folder: str | os.PathLike[str] | None) -> None:
        self.data = data
        self.where = where
        self.folder = folder

    def arrays(self) -> dict[str, np.ndarray]:
        """JSON path of the field -> its array (only the fields kept in the sidecar)."""
        wanted = [(at, v["sidecar"], shape) for at, v, shape in _references(self.data) if _is_reference(v)]
        if not wanted:
            return {}
        name = self.data["sidecar"]
        if self.folder is None:
            raise InputError(
                f"{self.where}: $.sidecar: the result keeps arrays in {name!r}, but no folder to find it in"
            )
        path = Path(self.folder) / name
        if not path.exists():
            raise InputError(
                f"{self.where}: $.sidecar: the sidecar {path} is missing (it holds the per-load-case "
                "arrays; keep it beside the JSON file)"
            )
        if not path.is_file():
            raise InputError(f"{self.where}: $.sidecar: the sidecar {path} is not a regular file")
        unreadable = f"{self.where}: $.sidecar: cannot read the sidecar {path}"
        import zipfile  # here, for the commands that read a result only

        try:
            if not zipfile.is_zipfile(path):
                raise InputError(f"{unreadable}: not a .npz file")
            with np.load(path, allow_pickle=False) as npz:
                return {at: self._array(npz, path, at, key, shape) for at, key, shape in wanted}
        except InputError:
            raise
        except (OSError, ValueError, zipfile.BadZipFile, EOFError) as error:
            raise InputError(f"{unreadable}: not a .npz file ({error})") from None

    def _array(self, npz: Any, path: Path, at: str, key: str, shape: tuple[int, ...]) -> np.ndarray:
        prefix = f"{self.where}: {at}: the sidecar {path}"
        if key not in npz.files:
            raise InputError(f"{prefix} has no array {key[:80]!r}")
        member = key + ".npy" if key + ".npy" in npz.zip.namelist() else key
        with npz.zip.open(member) as handle:
            try:
                version = np.lib.format.read_magic(handle)
                if version == (1, 0):
                    found, _, dtype = np.lib.format.read_array_header_1_0(handle)
                elif version == (2, 0):
                    found, _, dtype = np.lib.format.read_array_header_2_0(handle)
                else:
                    raise InputError(
                        f"{prefix}: array {key[:80]!r} is in .npy format {version}, expected 1.0 or 2.0"
                    )
            except ValueError as error:
                raise InputError(f"{prefix}: {key[:80]!r} is not a .npy array ({error})") from None
        if dtype.hasobject or dtype.kind != "f" or dtype.itemsize != 8:
            raise InputError(f"{prefix}: array {key[:80]!r} has dtype {dtype}, expected float64")
        if tuple(found) != shape:
            raise InputError(f"{prefix}: array {key[:80]!r} has shape {tuple(found)}, expected {shape}")
        array = np.asarray(npz[key], dtype=np.float64)
        if np.isinf(array).any():
            raise InputError(f"{prefix}: array {key[:80]!r} holds infinity; a missing number is NaN")
        return array


# ---------------------------------------------------------------------------------- objects
def _decode(data: dict[str, Any], arrays: dict[str, np.ndarray]) -> Result:
    n = len(data["load_cases"])

    def field(at: str, value: Any, convert: Callable[[Any], np.ndarray]) -> np.ndarray:
        return arrays[at] if at in arrays else convert(value)

    parts = []
    for p, part in enumerate(data["parts"]):
        m = len(part["marks"])
        at = f"$.parts[{p}].mark_residuals_mm"
        residuals = (
            arrays[at] if at in arrays else np.array(part["mark_residuals_mm"], dtype=float).reshape(m, n)
        )
        parts.append(
            PartFit(
                name=part["name"],
                marks=tuple(part["marks"]),
                n_load_cases=int(part["n_load_cases"]),
                rms_fit_residual_mm=as_float(part["rms_fit_residual_mm"]),
                max_fit_residual_mm=as_float(part["max_fit_residual_mm"]),
                mark_residuals_mm=np.ascontiguousarray(residuals.T),
                reference_marks_mm=_points(part["reference_marks_mm"], m),
            )
        )
    joints = []
    for j, joint in enumerate(data["joints"]):
        at = f"$.joints[{j}]"
        location = as_array(joint["location"])
        axis, axis2 = as_array(joint["axis"]), as_array(joint["axis2"])
        extra = {}
        for key, value in joint["extra"].items():
            path = _extra_path(j, key)
            extra[key] = arrays[path] if path in arrays else extra_value(value, n)
        joints.append(
            JointResult(
                name=joint["name"],
                type=joint["type"],
                parts=(joint["parts"][0], joint["parts"][1]),
                location=location,
                axis=axis,
                axis2=axis2,
                rms_residual_mm=as_float(joint["rms_residual_mm"]),
                max_residual_mm=as_float(joint["max_residual_mm"]),
                singular_values=np.array(joint["singular_values"], dtype=float).reshape(-1),
                well_determined=joint["well_determined"],
                notes=list(joint["notes"]),
                residuals_mm=field(
                    f"{at}.residuals_mm", joint["residuals_mm"], lambda v: np.array(v, dtype=float).reshape(n)
                ),
                trajectory_mm=field(f"{at}.trajectory_mm", joint["trajectory_mm"], lambda v: _points(v, n)),
                extra=extra,
                uncertainty=_joint_uncertainty(joint["uncertainty"], axis, axis2),
                monte_carlo=_joint_uncertainty(joint["monte_carlo"], axis, axis2),
                systematic_mm=_systematic(joint, "systematic_mm", location is not None),
                axis_systematic_deg=_systematic(joint, "axis_systematic_deg", axis is not None),
                estimator=joint.get("estimator", None if data["kind"] == "truth" else "closed_form"),
                in_part_frames=_in_part_frames(joint.get("in_part_frames")),
                model_test=_model_test_from(joint.get("model_test")),
                type_selection=_type_selection_from(joint.get("type_selection")),
            )
        )
    simulation = data.get("simulation")
    suspension = data.get("suspension")
    return Result(
        mechanism=data["mechanism"],
        source=data["source"],
        reference_load_case=data["reference_load_case"],
        load_cases=tuple(data["load_cases"]),
        noise_mm=as_float(data["noise_mm"]),
        noise_source=data["noise_source"],
        parts=parts,
        joints=joints,
        warnings=list(data["warnings"]),
        outliers=[{**o, "offset_mm": as_float(o["offset_mm"])} for o in data["outliers"]],
        outlier_runs=[
            {**r, "max_offset_mm": as_float(r["max_offset_mm"]), "swapped_with": _pair(r["swapped_with"])}
            for r in data.get("outlier_runs", [])
        ],
        uncertainty_method=data["uncertainty_method"],
        kind=data["kind"],
        simulation=None if simulation is None else free_value(simulation),
        suspension=None if suspension is None else _suspension_from(suspension),
        noise_model=data.get("noise_model"),  # plain JSON values (a null stays None)
    )


def _suspension_from(table: dict[str, Any]) -> SuspensionCharacteristics:
    """A checked ``"suspension"`` table as the characteristics (null numbers as NaN)."""
    from ..suspension import BumpGeometry, Curve, RollCentre, SuspensionCharacteristics

    def figures(values: dict[str, Any]) -> dict[str, float]:
        return {k: as_float(v) for k, v in values.items()}

    def curve(value: dict[str, Any] | None) -> Curve | None:
        if value is None:
            return None
        return Curve(
            slope=as_float(value["slope"]),
            sigma=as_float(value["sigma"]),
            degree=int(value["degree"]),
            load_cases=tuple(value["load_cases"]),
            coefficients=floats(value["coefficients"]),
            tangent=as_float(value.get("tangent")),  # optional: NaN in files written before it
            tangent_sigma=as_float(value.get("tangent_sigma")),
        )

    rolling, geometry = table["roll_centre"], table.get("bump_geometry")
    n = len(table["camber_deg"])

    def per_load_case(key: str) -> np.ndarray:  # optional: NaN in files written before it
        return floats(table[key]) if table.get(key) is not None else np.full(n, np.nan)

    return SuspensionCharacteristics(
        side=table["side"],
        axle=table["axle"],
        upright=table["upright"],
        chassis=table["chassis"],
        frame=table["frame"],
        wheel_centre_mm=np.array(table["wheel_centre_mm"], dtype=float),
        spin_axis=np.array(table["spin_axis"], dtype=float),
        contact_patch_mm=np.array(table["contact_patch_mm"], dtype=float),
        steer_axis_source=table["steer_axis_source"],
        steer_axis_point_mm=np.array(table["steer_axis_point_mm"], dtype=float),
        steer_axis_direction=np.array(table["steer_axis_direction"], dtype=float),
        reference=figures(table["reference"]),
        reference_sigma=figures(table["reference_sigma"]),
        reference_truncation=figures(  # optional: files written before it do not say
            table.get("reference_truncation") or dict.fromkeys(table["reference_sigma"], None)
        ),
        sigma_source=table["sigma_source"],
        camber_deg=floats(table["camber_deg"]),
        toe_deg=floats(table["toe_deg"]),
        steer_angle_deg=floats(table["steer_angle_deg"]),
        wheel_centre_per_load_case_mm=_points(
            table["wheel_centre_per_load_case_mm"], len(table["wheel_centre_per_load_case_mm"])
        ),
        wheel_travel_mm=per_load_case("wheel_travel_mm"),
        half_track_change_mm=per_load_case("half_track_change_mm"),
        curves={key: curve(value) for key, value in table["curves"].items()},
        roll_centre=None
        if rolling is None
        else RollCentre(
            height_mm=as_float(rolling["height_mm"]),
            sigma_mm=as_float(rolling["sigma_mm"]),
            instant_centre_mm=np.array(rolling["instant_centre_mm"], dtype=float),
            source=rolling["source"],
            truncation_mm=as_float(rolling.get("truncation_mm")),  # optional: NaN in older files
        ),
        bump_geometry=None
        if geometry is None
        else BumpGeometry(
            figures=figures(geometry["figures"]),
            sigma=figures(geometry["sigma"]),
            load_cases=tuple(geometry["load_cases"]),
            source=geometry["source"],
            truncation=figures(  # optional: files written before it do not say
                geometry.get("truncation") or dict.fromkeys(geometry["figures"], None)
            ),
            notes=dict(geometry.get("notes") or {}),
        ),
    )


def _in_part_frames(value: list[dict[str, Any]] | None) -> tuple[JointInPart, JointInPart] | None:
    if value is None:
        return None
    first, second = (
        JointInPart(
            part=p["part"],
            location=_vector_or_none(p["location"]),
            axis=_vector_or_none(p["axis"]),
            axis2=_vector_or_none(p["axis2"]),
            sigma_mm=_vector_or_none(p["sigma_mm"]),
        )
        for p in value
    )
    return first, second


def _model_test_from(value: dict[str, Any] | None) -> JointModelTest | None:
    if value is None:
        return None
    statistic = np.inf if value["statistic"] is None else float(value["statistic"])
    return JointModelTest(**{**value, "statistic": statistic, "p_value": float(value["p_value"])})


def _vector_or_none(value: list[float | None] | None) -> np.ndarray | None:
    return None if value is None else np.array([np.nan if v is None else v for v in value], dtype=float)


def _pair(value: list[str] | None) -> tuple[str, str] | None:
    return None if value is None else (value[0], value[1])


def _joint_uncertainty(value: dict[str, Any] | None, axis: Any, axis2: Any) -> JointUncertainty | None:
    """A checked uncertainty table; its null axis figures are None without that axis, else NaN."""
    if value is None:
        return None

    def angle(key: str, has_axis: bool) -> float | None:
        return as_float(value[key]) if value[key] is not None or has_axis else None

    cov = value["covariance_mm2"]
    return JointUncertainty(
        method=value["method"],
        noise_mm=as_float(value["noise_mm"]),
        covariance_mm2=None if cov is None else np.array(cov, dtype=float),
        axis_sigma_deg=angle("axis_sigma_deg", axis is not None),
        axis_cone_95_deg=angle("axis_cone_95_deg", axis is not None),
        axis2_sigma_deg=angle("axis2_sigma_deg", axis2 is not None),
        axis2_cone_95_deg=angle("axis2_cone_95_deg", axis2 is not None),
        draws=None if value["draws"] is None else int(value["draws"]),
    )


def _points(rows: list[Any], n: int) -> np.ndarray:
    """[[x, y, z] or null] -> (n, 3), NaN for null (checked rows: one numpy call without a null row)."""
    if None not in rows:
        return np.array(rows, dtype=float).reshape(n, 3)
    out = np.full((n, 3), np.nan)
    present = [k for k, row in enumerate(rows) if row is not None]
    if present:
        out[present] = np.array([rows[k] for k in present], dtype=float)
    return out
