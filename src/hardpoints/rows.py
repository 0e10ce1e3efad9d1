"""A joint's row: the ordered fields a joint of a :class:`~hardpoints.result.Result` has for display
and export, as plain values.

One function reads a :class:`~hardpoints.result.JointResult` for every table of joints: the joint
table CSV and the terminal table (:mod:`hardpoints.io.table`), the batch's ``summary.csv``
(:mod:`hardpoints.io.summary`) and the report's joint table (:mod:`hardpoints.report`). Each of
them formats :func:`joint_row` its own way and shows the fields it needs; none reads the joint.

Values are Python floats (NaN where a value could not be computed), None (a value that does not
exist: no location, no axis, an uncertainty not computed), ``str``, ``bool`` and, for ``notes``,
a list of ``str``. Lengths in mm in the frame of the reference load case, angles in degrees.
:data:`JOINT_FIELDS` describes each field (name, unit, meaning), in the row's order.
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np

__all__ = ["JOINT_FIELDS", "JointField", "joint_row", "joint_rows", "type_selection_text"]


class JointField(NamedTuple):
    """One field of a joint's row: its key, its unit (``""`` for none) and what it means."""

    name: str
    unit: str
    meaning: str


#: The fields of :func:`joint_row`, in order.
JOINT_FIELDS: tuple[JointField, ...] = (
    JointField("joint", "", "the joint's name, as in the mechanism file"),
    JointField("type", "", "its joint type"),
    JointField("S1", "", "the first part it joins (None where the joint names none)"),
    JointField("S2", "", "the second part it joins (None where the joint names none)"),
    *(JointField(f"{c}_mm", "mm", f"{c} of its location (None without one)") for c in "xyz"),
    *(JointField(f"axis_{c}", "", f"{c} of its unit axis (None without one)") for c in "xyz"),
    *(
        JointField(f"axis2_{c}", "", f"{c} of its second axis, fixed in S2 (a universal joint)")
        for c in "xyz"
    ),
    JointField("rms_residual_mm", "mm", "rms residual of the joint's equations over the load cases"),
    JointField("max_residual_mm", "mm", "largest residual of the joint's equations"),
    JointField("weakest_sigma_mm", "mm", "first-order 1-sigma of the location along its weakest direction"),
    *(
        JointField(f"ellipsoid_95_{k}_mm", "mm", f"semi-axis {k} of the 95% ellipsoid, largest first")
        for k in "abc"
    ),
    JointField("axis_sigma_deg", "deg", "angular standard deviation of the axis (first order)"),
    JointField("axis_cone_95_deg", "deg", "half-angle of the axis's 95% cone (mark noise alone)"),
    JointField("systematic_mm", "mm", "bound on the model error of an elastic joint's location"),
    JointField("error_95_mm", "mm", "radius about the location holding the true centre with 95% confidence"),
    JointField("axis_systematic_deg", "deg", "bound on the model error of an elastic joint's axis"),
    JointField("axis_error_95_deg", "deg", "half-angle of the cone holding the true axis at 95%"),
    JointField("well_determined", "", "True when the data determine the joint"),
    JointField("notes", "", "what the identification noted about the joint (a list of str)"),
    JointField("estimator", "", "how it was estimated: closed_form or maximum_likelihood"),
    JointField("type_selection", "", "how the data chose its type, by candidate (empty: a type given)"),
)  # fmt: skip


def joint_rows(result: Any) -> list[dict[str, Any]]:
    """:func:`joint_row` of every joint of ``result``, in the mechanism's order."""
    return [joint_row(joint) for joint in result.joints]


def joint_row(joint: Any) -> dict[str, Any]:
    """The row of one joint: the keys of :data:`JOINT_FIELDS`, in that order.

    Parameters
    ----------
    joint : hardpoints.result.JointResult
        Or an object with its attributes (a result built by hand): an attribute it lacks, a part
        it does not name, a vector that is not 3 numbers, is None in the row.

    Returns
    -------
    dict
        Lengths in mm and angles in degrees as floats (NaN where not computed) or None (where
        there is none), names as ``str``, ``well_determined`` a bool, ``notes`` a list of ``str``.
    """
    uncertainty = getattr(joint, "uncertainty", None)
    parts = [str(p) for p in (getattr(joint, "parts", None) or ())][:2]
    s1, s2 = parts + [None] * (2 - len(parts))
    sigma = np.asarray(getattr(joint, "sigma_mm", None), dtype=float).reshape(-1)
    ellipsoid = getattr(joint, "ellipsoid_95", None)
    semi_axes = _vector(None if ellipsoid is None else ellipsoid["semi_axes_mm"])
    values = [
        str(joint.name), str(joint.type), s1, s2,
        *_vector(joint.location), *_vector(joint.axis), *_vector(getattr(joint, "axis2", None)),
        _optional(joint.rms_residual_mm), _optional(getattr(joint, "max_residual_mm", None)),
        float(sigma[0]) if sigma.size else float("nan"),
        *semi_axes,
        None if uncertainty is None else _optional(uncertainty.axis_sigma_deg),
        None if uncertainty is None else _optional(uncertainty.axis_cone_95_deg),
        _optional(getattr(joint, "systematic_mm", None)), _optional(getattr(joint, "error_95_mm", None)),
        _optional(getattr(joint, "axis_systematic_deg", None)),
        _optional(getattr(joint, "axis_error_95_deg", None)),
        bool(joint.well_determined), [str(note) for note in getattr(joint, "notes", ())],
        "" if joint.estimator is None else str(joint.estimator),
        type_selection_text(getattr(joint, "type_selection", None)),
    ]  # fmt: skip
    return dict(zip((f.name for f in JOINT_FIELDS), values, strict=True))


def type_selection_text(selection: Any) -> str:
    """A joint's type choice in one line: each candidate's log-likelihood, residual and decision
    (:class:`~hardpoints.result.TypeSelection`); ``""`` for None (a type given)."""
    if selection is None:
        return ""
    candidates = "; ".join(
        f"{c.type}: log-likelihood {c.log_likelihood:.1f}, rms residual {c.rms_residual_mm:.3g} mm, "
        f"{c.decision}"
        for c in selection.candidates
    )
    return (
        f"type {selection.chosen} chosen from the data (each test at {selection.false_alarm:g}): {candidates}"
    )


def _vector(value: Any) -> list[float | None]:
    """A 3-vector as 3 floats (NaN for a missing component), or 3 Nones where there is none (or it
    is not 3 numbers long)."""
    if value is None:
        return [None] * 3
    v = np.asarray(value, dtype=float).reshape(-1)
    return [float(x) for x in v] if v.size == 3 else [None] * 3


def _optional(value: Any) -> float | None:
    return None if value is None else float(value)
