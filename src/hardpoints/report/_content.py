"""What a report says, independent of how it is drawn: summary items, table rows, shapes.

Nothing here imports a plotting library. Numbers are formatted by :func:`fmt_mm` and friends,
which never print NaN or infinity as a number: a value that does not exist is a dash, an
undetermined one is the word "undetermined", an uncertainty that was not computed says so.

The results read are :class:`~hardpoints.result.Result` objects: per-load-case arrays aligned
with ``result.load_cases`` (NaN where absent), ``PartFit.marks`` with ``mark_residuals_mm``
(L, M) and ``reference_marks_mm`` (M, 3), ``JointResult.uncertainty`` a
:class:`~hardpoints.result.JointUncertainty` or None. Arrays of another shape (a result built by
hand) are drawn as far as they go, never trusted to be aligned.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .._stats import CHI2_95
from ..rows import joint_row

__all__ = [
    "DASH",
    "DRAWN_MM",
    "slides_on_a_line",
    "Ellipsoid",
    "JointRow",
    "Summary",
    "Trajectory",
    "ellipsoid_of",
    "monte_carlo_ellipsoid_of",
    "expected_mark_residual_mm",
    "fmt_count",
    "fmt_mm",
    "fmt_number",
    "fmt_vector",
    "joint_parts",
    "draws_of",
    "drawable",
    "error_text",
    "joint_rows",
    "mark_residuals",
    "NOT_COMPUTED",
    "point_of",
    "quoted",
    "part_outlines",
    "summary_of",
    "trajectory_of",
    "WorstMark",
    "outliers_of",
    "worst_mark",
]

#: Shown where a value does not exist (no axis, not defined).
DASH = "\u2014"
#: Shown where the uncertainty of a joint was not computed (``JointResult.uncertainty`` None).
NOT_COMPUTED = "not computed"


#: Joint types whose point slides along ``axis``: their trajectory is drawn with the line.
def slides_on_a_line(joint_type: str) -> bool:
    """True for a joint whose point slides along its axis (a line to draw with its trajectory).

    Read from the joint type's description (:data:`hardpoints.joints.JOINT_TYPES`); a type this
    version does not know (a result file of a later one) slides on no line.
    """
    from ..joints import JOINT_TYPES

    kind = JOINT_TYPES.get(joint_type)
    return bool(kind is not None and kind.slides and kind.has_location)


#: The 3D views draw points within this distance of the origin along each axis, mm (1000 km):
#: beyond, WebGL's 32-bit floats and matplotlib's 3D projection overflow. Tables show all values.
DRAWN_MM = 1e9


# ---------------------------------------------------------------------------------- formatting
def _finite(x: Any) -> bool:
    return x is not None and isinstance(x, int | float | np.number) and math.isfinite(float(x))


def fmt_number(x: Any, digits: int = 3, *, undetermined: str = "undetermined") -> str:
    """``x`` with ``digits`` decimals; a dash for None or NaN; ``undetermined`` for infinity."""
    if x is None or (isinstance(x, float | np.floating) and math.isnan(x)):
        return DASH
    x = float(x)
    if math.isinf(x):
        return undetermined
    return f"{x:.{digits}f}"


def fmt_mm(x: Any, digits: int = 3) -> str:
    """A length in mm with its unit (``"0.104 mm"``), or a dash / "undetermined"."""
    text = fmt_number(x, digits)
    return f"{text} mm" if _finite(x) else text


def fmt_vector(v: Any, digits: int = 3, signed: bool = False) -> str:
    """A 3-vector as ``"[x, y, z]"``; a dash when None or when any component is not finite."""
    if v is None:
        return DASH
    v = np.asarray(v, dtype=float)
    if v.shape != (3,) or not np.isfinite(v).all():
        return DASH
    spec = f"+.{digits}f" if signed else f".{digits}f"
    return "[" + ", ".join(format(float(x), spec) for x in v) + "]"


def fmt_count(x: Any) -> str:
    """A count as an integer (``"4"``), or a dash when it is None or not finite."""
    return str(int(x)) if _finite(x) else DASH


def quoted(label: Any) -> str:
    """A load case label (or another name) in quotes, as written: ``'0'``."""
    return f"'{label}'"


def joint_parts(joint: Any) -> tuple[str, str]:
    """``(S1, S2)`` of a joint, a dash for a part it does not name."""
    parts = [str(p) for p in (getattr(joint, "parts", None) or ())][:2]
    first, second = parts + [DASH] * (2 - len(parts))
    return first, second


def draws_of(monte_carlo: Any) -> int | None:
    """The number of Monte Carlo draws, or None when not given as a finite number."""
    draws = _get(monte_carlo, "draws") if monte_carlo else None
    return int(draws) if draws is not None and _finite(draws) else None


def expected_mark_residual_mm(noise_mm: float, n_marks: int) -> float:
    """RMS pose-fit residual of one mark expected from the mark noise alone (mm), or NaN.

    With the noise model of ``docs/design.md`` (each residual carries the noise of the
    reference mark and of the measured mark, and a fit of ``n`` marks keeps ``3 n - 6``
    degrees of freedom), ``E |r|^2 = 2 sigma^2 (3 n - 6) / n`` per mark.
    """
    if not _finite(noise_mm) or n_marks < 3:
        return math.nan
    return float(noise_mm) * math.sqrt(2.0 * (3 * n_marks - 6) / n_marks)


# ---------------------------------------------------------------------------------- summary
@dataclass
class Summary:
    """The first thing a reader sees.

    Attributes
    ----------
    attention : list of (str, str)
        ``(heading, text)`` for every flagged joint (first, in mechanism order) then every
        warning; empty when all is well.
    facts : list of (str, str)
        ``(label, value)``: data set, reference load case, load cases, parts, noise, joints.
    """

    attention: list[tuple[str, str]] = field(default_factory=list)
    facts: list[tuple[str, str]] = field(default_factory=list)


def summary_of(result: Any) -> Summary:
    """The summary of a :class:`~hardpoints.result.Result`: flagged joints and warnings first."""
    summary = Summary()
    for joint in result.joints:
        if not joint.well_determined:
            reasons = "; ".join(joint.notes) or "flagged as not determined by the data"
            summary.attention.append((f"joint {joint.name} is NOT well determined", reasons))
    for warning in result.warnings:
        summary.attention.append(("warning", warning))
    flagged = sum(not j.well_determined for j in result.joints)
    load_cases = list(result.load_cases)
    shown = ", ".join(load_cases[:12]) + (
        f", ... ({len(load_cases) - 12} more)" if len(load_cases) > 12 else ""
    )
    parts = ", ".join(
        f"{p.name} ({fmt_count(len(p.marks))} marks, rms fit {fmt_mm(p.rms_fit_residual_mm)})"
        for p in result.parts
    )
    kind = getattr(result, "kind", "identification")
    summary.facts = [
        ("result", "the true joints of a simulation" if kind == "truth" else "identification"),
        ("mechanism", result.mechanism or DASH),
        ("measurement", result.source or DASH),
        ("reference load case", quoted(result.reference_load_case)),
        ("load cases", f"{len(load_cases)}: {shown}" if load_cases else DASH),
        ("parts", f"{len(result.parts)}: {parts}" if result.parts else DASH),
        ("mark noise (1-sigma per coordinate)", f"{fmt_mm(result.noise_mm, 4)} ({result.noise_source})"),
        ("joints", f"{len(result.joints)}, {flagged} flagged as not well determined"),
        ("uncertainty", _uncertainty_source(result)),
        ("units, frame", "mm, global frame of the reference load case (= frame of S1 of every joint)"),
    ]
    return summary


def _uncertainty_source(result: Any) -> str:
    """How the joints' uncertainty was obtained: ``result.uncertainty_method``, and Monte Carlo."""
    method = getattr(result, "uncertainty_method", "first_order")
    if getattr(result, "kind", "identification") == "truth":
        text = "none: the true joints of a simulation"
    elif method == "none":
        text = f"{NOT_COMPUTED} (uncertainty 'none')"
    else:
        text = "first order, propagated from the mark noise"
        missing = sum(getattr(j, "uncertainty", None) is None for j in result.joints)
        if missing:
            text += f" ({NOT_COMPUTED} for {missing} of the {len(result.joints)} joints)"
    draws = [draws_of(getattr(j, "monte_carlo", None)) for j in result.joints]
    if any(d is not None for d in draws):
        text += f"; Monte Carlo with {next(d for d in draws if d is not None)} draws"
    return text


# ---------------------------------------------------------------------------------- the table
@dataclass
class JointRow:
    """One row of the joint table, every cell already formatted (mm, degrees)."""

    name: str
    type: str
    s1: str
    s2: str
    location: tuple[str, str, str]
    axis: str
    axis2: str
    rms_residual: str
    max_residual: str
    uncertainty: str
    axis_uncertainty: str
    monte_carlo: str
    determined: bool
    notes: list[str]
    error_95: str = DASH
    axis_error_95: str = DASH


def joint_rows(result: Any) -> list[JointRow]:
    """One :class:`JointRow` per joint, in the mechanism's order."""
    return [_joint_row(joint) for joint in result.joints]


def _joint_row(joint: Any) -> JointRow:
    """The cells of a joint's row (:func:`hardpoints.rows.joint_row`), and of its uncertainty."""
    row = joint_row(joint)
    return JointRow(
        name=row["joint"],
        type=row["type"],
        s1=DASH if row["S1"] is None else row["S1"],
        s2=DASH if row["S2"] is None else row["S2"],
        location=(fmt_number(row["x_mm"]), fmt_number(row["y_mm"]), fmt_number(row["z_mm"])),
        axis=_vector_text(row, "axis"),
        axis2=_vector_text(row, "axis2"),
        rms_residual=fmt_number(row["rms_residual_mm"]),
        max_residual=fmt_number(row["max_residual_mm"]),
        uncertainty=_uncertainty_text(joint),
        axis_uncertainty=_axis_sigma_text(row["axis_sigma_deg"]),
        monte_carlo=_monte_carlo_text(joint),
        determined=row["well_determined"],
        notes=row["notes"],
        error_95=error_text(row["error_95_mm"], row["systematic_mm"]),
        axis_error_95=error_text(row["axis_error_95_deg"], row["axis_systematic_deg"]),
    )


def _vector_text(row: dict[str, Any], name: str) -> str:
    """The row's vector ``name`` (``axis``, ``axis2``) signed as ``"[+x, +y, +z]"``, or a dash."""
    values = [row[f"{name}_{c}"] for c in "xyz"]
    return DASH if None in values else fmt_vector(values, signed=True)


def error_text(error: Any, systematic: Any, unit: str = "") -> str:
    """A 95% error radius (or cone), with the model error it includes for an elastic joint:
    ``"20.0 (model 19.9)"``; a dash when there is none."""
    value = _float_or_none(error)
    if value is None:
        return DASH
    text = fmt_number(value) + unit
    model = _float_or_none(systematic)
    return text if model is None else f"{text} (model {fmt_number(model)}{unit})"


def _float_or_none(value: Any) -> float | None:
    try:
        value = float(value)
    except (TypeError, ValueError):
        return None
    return value if np.isfinite(value) else None


def _uncertainty_text(joint: Any) -> str:
    """The 95% semi-axes when known, else the 1-sigma along the principal directions (mm);
    "not computed" without an uncertainty, "undetermined" for an infinite covariance."""
    if getattr(joint, "uncertainty", None) is None:
        return NOT_COMPUTED
    shape = ellipsoid_of(joint)
    if shape is not None and shape.level == "95%":
        return "95%: " + " / ".join(fmt_number(a) for a in shape.semi_axes_mm)
    if _infinite(getattr(joint, "covariance_mm2", None)):
        return "undetermined"
    sigma = _floats(joint.sigma_mm)
    if sigma.size == 0 or np.isnan(sigma).all():
        return DASH
    return "1\u03c3: " + " / ".join(fmt_number(s) for s in sigma)


def _infinite(values: Any) -> bool:
    """True when ``values`` (a covariance) holds an infinite number: a direction not determined."""
    if values is None:
        return False
    try:
        return bool(np.isinf(np.asarray(values, dtype=float)).any())
    except (TypeError, ValueError):
        return False


def _axis_sigma_text(value: Any) -> str:
    if value is None:
        return DASH
    return f"{fmt_number(value, 3)}\u00b0" if _finite(value) else fmt_number(value)


def _monte_carlo_text(joint: Any) -> str:
    """The Monte Carlo 95% semi-axes (and axis 1-sigma), or a dash when no Monte Carlo was run."""
    shape = monte_carlo_ellipsoid_of(joint)
    if shape is None:
        return DASH
    text = "95%: " + " / ".join(fmt_number(a) for a in shape.semi_axes_mm)
    axis = _get(joint.monte_carlo, "axis_sigma_deg")  # a JointUncertainty (or a table)
    if _finite(axis):
        text += f"; axis 1\u03c3 {_axis_sigma_text(axis)}"
    return text


# ---------------------------------------------------------------------------------- shapes
@dataclass
class Ellipsoid:
    """A confidence ellipsoid of a joint centre (mm).

    Attributes
    ----------
    centre : ndarray, shape (3,), mm
    semi_axes_mm : ndarray, shape (3,), mm
    directions : ndarray, shape (3, 3)
        Row ``k`` is the unit direction of semi-axis ``k``.
    level : str
        ``"95%"`` or ``"2-sigma"`` (first-order fallback).
    source : str
        ``"first order"`` (propagated from the mark noise) or ``"Monte Carlo, N draws"``.
    """

    centre: np.ndarray
    semi_axes_mm: np.ndarray
    directions: np.ndarray
    level: str
    source: str = "first order"

    def surface(self, n: int = 16) -> np.ndarray:
        """Points of the surface on an ``n`` x ``n`` latitude-longitude grid, shape (n, n, 3), mm."""
        theta = np.linspace(0.0, np.pi, n)
        phi = np.linspace(0.0, 2.0 * np.pi, n)
        unit = np.stack(
            [
                np.outer(np.sin(theta), np.cos(phi)),
                np.outer(np.sin(theta), np.sin(phi)),
                np.outer(np.cos(theta), 1 + 0 * phi),
            ],
            axis=-1,
        )
        return self.centre + (unit * self.semi_axes_mm) @ self.directions


def ellipsoid_of(joint: Any) -> Ellipsoid | None:
    """The joint's first-order confidence ellipsoid, or None when none is known or finite.

    In order of preference: ``joint.ellipsoid_95`` (``{"semi_axes_mm": [3], "directions":
    [[3] x 3]}``, rows as directions), a 95% ellipsoid from ``joint.covariance_mm2``, and the
    first-order 2-sigma ellipsoid from ``sigma_mm`` / ``sigma_directions`` when all are finite.
    """
    centre = _centre(joint)
    if centre is None:
        return None
    given = getattr(joint, "ellipsoid_95", None)
    if given is not None:
        axes = _get(given, "semi_axes_mm")
        directions = _get(given, "directions")
        shape = _checked(centre, axes, directions, "95%")
        if shape is not None:
            return shape
    try:
        covariance = getattr(joint, "covariance_mm2", None)
    except (TypeError, ValueError):  # not a matrix of numbers
        covariance = None
    if covariance is not None:
        shape = _from_covariance(centre, covariance)
        if shape is not None:
            return shape
    sigma = getattr(joint, "sigma_mm", None)
    if sigma is None:
        return None
    return _checked(
        centre, 2.0 * np.asarray(sigma, dtype=float), getattr(joint, "sigma_directions", None), "2-sigma"
    )


def monte_carlo_ellipsoid_of(joint: Any) -> Ellipsoid | None:
    """The 95% ellipsoid of the Monte Carlo scatter (``joint.monte_carlo["ellipsoid_95"]``), or None."""
    centre = _centre(joint)
    monte_carlo = getattr(joint, "monte_carlo", None)
    if centre is None or not monte_carlo:
        return None
    given = _get(monte_carlo, "ellipsoid_95")
    if given is None:
        return None
    shape = _checked(centre, _get(given, "semi_axes_mm"), _get(given, "directions"), "95%")
    if shape is not None:
        shape.source = f"Monte Carlo, {draws_of(monte_carlo) or 'several'} draws"
    return shape


def _centre(joint: Any) -> np.ndarray | None:
    centre = point_of(joint.location)
    return centre if centre is not None and np.isfinite(centre).all() else None


def point_of(value: Any) -> np.ndarray | None:
    """``value`` as a 3-vector of floats (None read as NaN), or None when it is not one."""
    if value is None:
        return None
    point = _floats(value)
    return point if point.shape == (3,) else None


def drawable(value: Any) -> np.ndarray | None:
    """``value`` as a 3-vector (or an array of them) when finite and within :data:`DRAWN_MM`, else None."""
    if value is None:
        return None
    try:
        points = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        return None
    if points.size == 0 or points.shape[-1] != 3 or not np.isfinite(points).all():
        return None
    return points if np.abs(points).max() <= DRAWN_MM else None


def _floats(values: Any) -> np.ndarray:
    """A 1-D array of floats, None read as NaN; empty when ``values`` is None or not numbers."""
    if values is None:
        return np.zeros(0)
    try:
        return np.array([math.nan if x is None else x for x in values], dtype=float).reshape(-1)
    except (TypeError, ValueError):
        return np.zeros(0)


def _get(obj: Any, key: str) -> Any:
    return obj.get(key) if isinstance(obj, dict) else getattr(obj, key, None)


def _checked(centre: np.ndarray, axes: Any, directions: Any, level: str) -> Ellipsoid | None:
    if axes is None or directions is None:
        return None
    try:
        axes = np.array([math.nan if a is None else a for a in axes], dtype=float)
        directions = np.array(
            [
                [math.nan if x is None else x for x in (row if row is not None else [None] * 3)]
                for row in directions
            ],
            dtype=float,
        )
    except (TypeError, ValueError):
        return None
    if axes.shape != (3,) or directions.shape != (3, 3):
        return None
    if not (np.isfinite(axes).all() and np.isfinite(directions).all()) or (axes < 0).any():
        return None
    return Ellipsoid(centre, axes, directions, level)


def _from_covariance(centre: np.ndarray, covariance: Any) -> Ellipsoid | None:
    try:
        C = np.array([[math.nan if x is None else x for x in row] for row in covariance], dtype=float)
    except (TypeError, ValueError):
        return None
    if C.shape != (3, 3) or not np.isfinite(C).all():
        return None
    values, vectors = np.linalg.eigh(0.5 * (C + C.T))
    if (values < 0).any():
        return None
    # a 95% ellipsoid of a 3D Gaussian: semi-axes sqrt(chi-square 95% quantile, 3 dof * eigenvalue)
    return Ellipsoid(centre, np.sqrt(CHI2_95[3] * values), vectors.T, "95%")


def part_outlines(result: Any, measurement: Any = None) -> dict[str, tuple[list[str], np.ndarray]]:
    """Each part's reference marks in order, closed into a polygon: name -> (mark labels, (M + 1, 3) mm).

    From ``reference_marks_mm`` ((M, 3), aligned with ``marks``) of the result; where a part has
    no finite one (an older result), from the reference load case of ``measurement`` when one is
    given. The first mark is repeated at the end.
    """
    outlines: dict[str, tuple[list[str], np.ndarray]] = {}
    for part in result.parts:
        labels, rows = [], []
        for mark, point in zip(_labels(part), _table_of(part.reference_marks_mm, 3)):
            if drawable(point) is not None:
                labels.append(mark)
                rows.append(point)
        if not rows and measurement is not None and part.name in measurement.parts:
            k = measurement.part_index(part.name)
            ref = measurement.points[measurement.reference_index, k]
            for mark, point in zip(measurement.marks[k], ref):
                if drawable(point) is not None:
                    labels.append(str(mark))
                    rows.append(point)
        if rows:
            outlines[part.name] = (labels + labels[:1], np.vstack([rows, rows[:1]]))
    return outlines


@dataclass
class WorstMark:
    """The mark of a part whose pose-fit residual is largest, and how it compares with the noise.

    ``left_out`` is True when the mark was screened out as an outlier in that load case:
    ``residual_mm`` is then its offset from where the part's other marks put it.
    """

    mark: str
    load_case: str
    residual_mm: float
    expected_mm: float
    left_out: bool = False

    @property
    def ratio(self) -> float:
        """Residual over the rms expected from the mark noise (NaN when not known)."""
        return self.residual_mm / self.expected_mm if self.expected_mm > 0 else math.nan


def outliers_of(result: Any, part: str) -> list[tuple[str, str, float]]:
    """``(mark, load case, offset mm)`` of the marks of ``part`` screened out as outliers.

    From ``result.outliers`` (``{"part", "mark", "load_case", "offset_mm"}``) when the result has it.
    """
    found = []
    for outlier in getattr(result, "outliers", None) or []:
        if str(_get(outlier, "part")) == part and _finite(_get(outlier, "offset_mm")):
            found.append(
                (
                    str(_get(outlier, "mark")),
                    str(_get(outlier, "load_case")),
                    float(_get(outlier, "offset_mm")),
                )
            )
    return found


def _labels(part: Any) -> list[str]:
    return [str(mark) for mark in (getattr(part, "marks", None) or ())]


def _table_of(values: Any, columns: int | None = None) -> np.ndarray:
    """``values`` as a 2-D float array (``columns`` wide if given); empty when it is not one."""
    try:
        table = np.asarray(values, dtype=float)
    except (TypeError, ValueError):
        table = np.zeros((0, 0))
    if table.ndim != 2 or (columns is not None and table.shape[1] != columns):
        return np.zeros((0, columns or 0))
    return table


def mark_residuals(part: Any, load_cases: Any) -> list[tuple[str, np.ndarray]]:
    """Per mark of ``part``: (label, its residual in each of ``load_cases``, shape (L,), mm, NaN where none).

    From ``part.mark_residuals_mm`` (L, M); rows or columns beyond the table are NaN.
    """
    n = len(load_cases)
    table = _table_of(part.mark_residuals_mm)
    rows = min(n, table.shape[0])
    out = []
    for m, label in enumerate(_labels(part)):
        values = np.full(n, np.nan)
        if m < table.shape[1]:
            values[:rows] = table[:rows, m]
        out.append((label, values))
    return out


def worst_mark(
    part: Any, load_cases: list[str], noise_mm: float, outliers: Sequence[tuple[str, str, float]] = ()
) -> WorstMark | None:
    """The largest residual of ``part`` over its marks and load cases (outliers included), or None."""
    best: WorstMark | None = None
    expected = expected_mark_residual_mm(noise_mm, len(_labels(part)))
    for mark, values in mark_residuals(part, load_cases):
        for label, value in zip(load_cases, values):
            if _finite(value) and (best is None or value > best.residual_mm):
                best = WorstMark(mark, str(label), float(value), expected)
    for mark, label, offset in outliers:
        if best is None or offset > best.residual_mm:
            best = WorstMark(mark, label, offset, expected, left_out=True)
    return best


# ---------------------------------------------------------------------------------- trajectories
@dataclass
class Trajectory:
    """Where S1 sees a joint's point in each load case, relative to the identified location.

    Attributes
    ----------
    load_cases : list of str
    offsets_mm : ndarray, shape (L, 3), mm
        ``trajectory - location`` per load case, in the frame of S1 (= the global frame of the
        reference load case).
    line_mm : ndarray, shape (2, 3), mm, or None
        Ends of the fitted line through ``location`` along ``axis`` (a sliding joint), covering
        the points' travel, relative to ``location``.
    """

    load_cases: list[str]
    offsets_mm: np.ndarray
    line_mm: np.ndarray | None


def trajectory_of(joint: Any, load_cases: Any = ()) -> Trajectory | None:
    """The trajectory of a joint point, or None when the joint has no point or no trajectory.

    ``joint.trajectory_mm`` is (L, 3), aligned with ``load_cases`` (the result's); a row beyond
    them is labelled by its number (``#12``). Points that are not finite or not :func:`drawable`
    are left out.
    """
    centre = drawable(point_of(joint.location))
    trajectory = _table_of(joint.trajectory_mm, 3)
    if centre is None or not len(trajectory):
        return None
    labels, rows = [], []
    for k, point in enumerate(trajectory):
        if drawable(point) is not None:
            labels.append(str(load_cases[k]) if k < len(load_cases) else f"#{k + 1}")
            rows.append(point - centre)
    if not rows:
        return None
    offsets = np.array(rows)
    line = None
    axis = point_of(joint.axis)
    if slides_on_a_line(joint.type) and axis is not None:
        if np.isfinite(axis).all() and np.linalg.norm(axis) > 0:
            axis = axis / np.linalg.norm(axis)
            travel = offsets @ axis
            margin = 0.1 * max(float(np.ptp(travel)), 1e-3)
            line = np.outer([travel.min() - margin, travel.max() + margin], axis)
    return Trajectory(labels, offsets, line)
