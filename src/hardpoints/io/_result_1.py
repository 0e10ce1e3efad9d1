"""Reading the older result files, schema ``hardpoints.result/1``, as the objects of schema 2.

The files of an older hardpoints (``result.json``, a simulator's ``truth.json``) are checked as
that hardpoints checked them, by walking ``schema/result-1.json`` (unknown fields ignored), then
converted: per-load-case tables keyed
by label become arrays aligned with ``load_cases`` (values of other labels are left out), the flat
uncertainty keys a first-order :class:`~hardpoints.result.JointUncertainty` (its covariance
given, else rebuilt from the 95% ellipsoid or from ``sigma_mm`` and ``sigma_directions``), a
joint's ``model_element`` keys its ``extra``; a warning says the file was converted.
"""

from __future__ import annotations

import math
from functools import cache
from typing import Any

import numpy as np

from ..errors import InputError
from ..result import CHI2_95, SCHEMA, JointResult, JointUncertainty, PartFit, Result
from ._json import as_array, as_float, extra_value, floats, free_value
from ._schema import Validator, shipped_schema

__all__ = ["SCHEMA_1", "from_schema_1"]

#: The schema of the files an older hardpoints wrote; read (converted), never written.
SCHEMA_1 = "hardpoints.result/1"


_UNCERTAINTY_1 = (
    "covariance_mm2",
    "ellipsoid_95",
    "axis_sigma_deg",
    "axis_cone_95_deg",
    "axis2_sigma_deg",
    "axis2_cone_95_deg",
)


@cache
def _validator() -> Validator:
    """``schema/result-1.json``, which takes its value types from ``result-2.json``."""
    return Validator([shipped_schema("result-1.json"), shipped_schema("result-2.json")], "a result")


def from_schema_1(data: dict[str, Any], where: str) -> Result:
    """A ``hardpoints.result/1`` document as /2 objects: its per-load-case tables aligned with
    ``load_cases``, its flat uncertainty keys as a first-order :class:`JointUncertainty`."""
    problem = _validator().check(data)
    if problem is None:
        names = [joint["name"] for joint in data["joints"]]
        for k, name in enumerate(names):
            if name in names[:k]:
                problem = f"$.joints[{k}].name", f"the joint name {name[:40]!r} is given twice"
                break
    if problem is not None:
        raise InputError(f"{where}: {problem[0]}: {problem[1]}")
    load_cases = tuple(dict.fromkeys(data.get("load_cases", [])))
    n = len(load_cases)
    index = {label: k for k, label in enumerate(load_cases)}
    noise = as_float(data.get("noise_mm"))
    parts = []
    for part in data.get("parts", []):
        residuals = part.get("mark_residuals_mm", {})
        reference = part.get("reference_marks_mm", {})
        marks = tuple(dict.fromkeys([*residuals, *reference]))
        table = np.full((n, len(marks)), np.nan)
        points = np.full((len(marks), 3), np.nan)
        for m, mark in enumerate(marks):
            values = [as_float(v) for v in residuals.get(mark, [])][:n]
            table[: len(values), m] = values
            if mark in reference:
                points[m] = [as_float(x) for x in reference[mark]]
        parts.append(
            PartFit(
                name=part["name"],
                marks=marks,
                n_load_cases=int(part.get("load_cases", 0)),
                rms_fit_residual_mm=as_float(part.get("rms_fit_residual_mm")),
                max_fit_residual_mm=as_float(part.get("max_fit_residual_mm")),
                mark_residuals_mm=table,
                reference_marks_mm=points,
            )
        )
    joints = []
    for joint in data["joints"]:
        residuals = np.full(n, np.nan)
        for label, value in joint.get("residuals_mm", {}).items():
            if label in index:
                residuals[index[label]] = as_float(value)
        trajectory = np.full((n, 3), np.nan)
        for label, point in joint.get("trajectory_mm", {}).items():
            if label in index:
                trajectory[index[label]] = [as_float(x) for x in point]
        location, axis, axis2 = (as_array(joint.get(key)) for key in ("location", "axis", "axis2"))
        extra = {key: extra_value(value, n) for key, value in joint.get("extra", {}).items()}
        for key in ("model_element", "model_element_type"):
            if key in joint:
                extra[key] = joint[key]
        monte_carlo = joint.get("monte_carlo")
        joints.append(
            JointResult(
                name=joint["name"],
                type=joint["type"],
                parts=(joint["parts"][0], joint["parts"][1]),
                location=location,
                axis=axis,
                axis2=axis2,
                rms_residual_mm=as_float(joint.get("rms_residual_mm")),
                max_residual_mm=as_float(joint.get("max_residual_mm")),
                singular_values=np.array([as_float(s) for s in joint.get("singular_values", [])]),
                well_determined=bool(joint.get("well_determined", True)),
                notes=list(joint.get("notes", [])),
                residuals_mm=residuals,
                trajectory_mm=trajectory,
                extra=extra,
                uncertainty=_uncertainty_1(joint, "first_order", noise, location, axis, axis2),
                monte_carlo=None
                if monte_carlo is None
                else _uncertainty_1(monte_carlo, "monte_carlo", noise, location, axis, axis2),
                estimator=None if data.get("simulation") is not None else "closed_form",
            )
        )
    uncertain = any(joint.uncertainty is not None for joint in joints)
    warnings = [
        *data.get("warnings", []),
        f"read from a file of the older schema {SCHEMA_1!r} and converted to {SCHEMA!r}: its uncertainties "
        "are taken as first order; values of load cases it does not list are left out",
    ]
    simulation = data.get("simulation")
    return Result(
        mechanism=data.get("mechanism", ""),
        source=data.get("source"),
        reference_load_case=str(data.get("reference_load_case", "")),
        load_cases=load_cases,
        noise_mm=noise,
        noise_source=str(data.get("noise_source", "")),
        parts=parts,
        joints=joints,
        warnings=warnings,
        outliers=[{**o, "offset_mm": as_float(o["offset_mm"])} for o in data.get("outliers", [])],
        uncertainty_method="first_order" if uncertain else "none",
        kind="truth" if simulation is not None else "identification",
        simulation=None if simulation is None else free_value(simulation),
    )


def _uncertainty_1(
    table: dict[str, Any], method: str, noise: float, location: Any, axis: Any, axis2: Any
) -> JointUncertainty | None:
    """The flat uncertainty keys of schema 1 (a joint's, or its ``monte_carlo`` table's)."""
    covariance = _covariance_1(table, location)
    angles = {key: table.get(key) for key in _UNCERTAINTY_1[2:]}
    if covariance is None and all(v is None for v in angles.values()) and method == "first_order":
        # no figure at all: not propagated (beyond the old limit of load cases), unless a sigma says
        # the joint was looked at and found undetermined
        if location is None or not (floats(table.get("sigma_mm")) > 0).any():
            return None
    if covariance is None and location is not None:
        covariance = np.full((3, 3), np.nan)  # not computable (an undetermined joint)

    def angle(key: str, has_axis: bool) -> float | None:
        return as_float(angles[key]) if angles[key] is not None or has_axis else None

    draws = table.get("draws")
    return JointUncertainty(
        method=method,
        noise_mm=noise,
        covariance_mm2=covariance,
        axis_sigma_deg=angle("axis_sigma_deg", axis is not None),
        axis_cone_95_deg=angle("axis_cone_95_deg", axis is not None),
        axis2_sigma_deg=angle("axis2_sigma_deg", axis2 is not None),
        axis2_cone_95_deg=angle("axis2_cone_95_deg", axis2 is not None),
        draws=None if draws is None else int(draws),
    )


def _covariance_1(table: dict[str, Any], location: Any) -> np.ndarray | None:
    """The covariance of schema 1: given, else from the 95% ellipsoid, else from ``sigma_mm``."""
    if location is None:
        return None
    if table.get("covariance_mm2") is not None:
        return np.array(table["covariance_mm2"], dtype=float)
    ellipsoid = table.get("ellipsoid_95")
    if ellipsoid is not None:
        axes = floats(ellipsoid["semi_axes_mm"]) / math.sqrt(CHI2_95[3])
        directions = np.array(ellipsoid["directions"], dtype=float)
        return directions.T @ np.diag(axes**2) @ directions
    sigma = floats(table.get("sigma_mm"))
    rows = table.get("sigma_directions")
    if sigma.shape == (3,) and np.isfinite(sigma).all() and rows is not None:
        d = np.array([[math.nan] * 3 if row is None else row for row in rows], dtype=float)
        if d.shape == (3, 3) and np.isfinite(d).all():
            return d.T @ np.diag(sigma**2) @ d
    return None
