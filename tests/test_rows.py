"""A joint's row (:mod:`hardpoints.rows`) and the three tables made from it: the joint table CSV,
the batch's ``summary.csv`` and the report's joint table agree on every field they share, each
checked against the JointResult it shows (not against the row)."""

from __future__ import annotations

import csv
import dataclasses
import io
import math

import numpy as np

from hardpoints.io.summary import summary_csv_text, summary_rows
from hardpoints.io.table import TABLE_COLUMNS, joint_table_csv
from hardpoints.joints import JOINT_TYPES
from hardpoints.report._content import DASH
from hardpoints.report._content import joint_rows as report_rows
from hardpoints.result import JointUncertainty
from hardpoints.rows import JOINT_FIELDS, joint_row

import result_examples as examples


def every_type():
    """The example corner's joints and every oddity's, and a cylindrical joint: every joint type."""
    result = examples.identified()
    oddity = examples.every_oddity()
    hinge = oddity.joint("hinge")
    cylinder = dataclasses.replace(
        hinge,
        name="=cylinder",  # a formula to a spreadsheet
        type="cylindrical",
        axis=np.array([0.0, 0.6, -0.8]),
        uncertainty=JointUncertainty(
            "first_order", 0.02, np.diag([0.04, 0.01, 0.0025]), axis_sigma_deg=0.2, axis_cone_95_deg=0.49
        ),
        well_determined=False,
    )
    result.joints = [*result.joints, *oddity.joints, cylinder]
    return result


def _csv(text: str) -> list[dict[str, str]]:
    return list(csv.DictReader(io.StringIO(text, newline="")))


def _as_csv(value) -> str:
    """What a CSV cell must hold for ``value``, spelled out here: empty for None and NaN, the
    float's repr, a formula-starting text prefixed by a quote."""
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return ""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value) if math.isfinite(value) else ("inf" if value > 0 else "-inf")
    text = str(value)
    return "'" + text if text[:1] in ("=", "+", "-", "@", "\t", "\r") else text


def _as_report(value) -> str:
    """What the report shows for a number: 3 decimals, a dash for none, "undetermined" for inf."""
    if value is None or math.isnan(value):
        return DASH
    return "undetermined" if math.isinf(value) else f"{value:.3f}"


def _components(vector):
    return [None] * 3 if vector is None else [float(x) for x in vector]


def test_the_joint_table_the_summary_and_the_report_agree_on_every_shared_field():
    result = every_type()
    assert {joint.type for joint in result.joints} == set(JOINT_TYPES)
    table = _csv(joint_table_csv(result))
    rows = summary_rows(result, input="in.csv", status="done", result_path="r.json")
    summary = _csv(summary_csv_text(rows))
    report = report_rows(result)
    assert len(table) == len(summary) == len(report) == len(result.joints)
    for joint, t, s, r in zip(result.joints, table, summary, report, strict=True):
        assert t["joint"] == s["joint"] == _as_csv(joint.name) and r.name == joint.name
        assert t["type"] == s["type"] == r.type == joint.type
        assert (t["S1"], t["S2"]) == tuple(_as_csv(p) for p in joint.parts) and (r.s1, r.s2) == joint.parts
        location = _components(joint.location)
        for k, c in enumerate("xyz"):
            assert t[f"{c}_mm"] == s[f"{c}_mm"] == _as_csv(location[k])
            assert r.location[k] == _as_report(location[k])
        axis = _components(joint.axis)
        for k, c in enumerate("xyz"):
            assert t[f"axis_{c}"] == s[f"axis_{c}"] == _as_csv(axis[k])
        finite_axis = joint.axis is not None and np.isfinite(joint.axis).all()
        assert r.axis == ("[" + ", ".join(f"{a:+.3f}" for a in axis) + "]" if finite_axis else DASH)
        assert t["rms_residual_mm"] == _as_csv(joint.rms_residual_mm)
        assert r.rms_residual == _as_report(joint.rms_residual_mm)
        assert t["error_95_mm"] == s["error_95_mm"] == _as_csv(joint.error_95_mm)
        assert t["axis_error_95_deg"] == s["axis_error_95_deg"] == _as_csv(joint.axis_error_95_deg)
        for shown, error, model in (
            (r.error_95, joint.error_95_mm, joint.systematic_mm),
            (r.axis_error_95, joint.axis_error_95_deg, joint.axis_systematic_deg),
        ):
            finite = error is not None and math.isfinite(error)
            expected = f"{error:.3f}" + ("" if model is None else f" (model {model:.3f})") if finite else DASH
            assert shown == expected
        assert t["well_determined"] == s["determined"] == _as_csv(bool(joint.well_determined))
        assert r.determined is bool(joint.well_determined)
        assert t["notes"] == _as_csv(" | ".join(joint.notes)) and r.notes == list(joint.notes)


def test_a_joints_row_is_described_field_by_field_in_order():
    joint = every_type().joint("=cylinder")
    row = joint_row(joint)
    assert list(row) == [field.name for field in JOINT_FIELDS]
    assert set(TABLE_COLUMNS) <= set(row) and row["estimator"] == joint.estimator
    units = {field.name: field.unit for field in JOINT_FIELDS}
    assert all(units[name] == "mm" for name in row if name.endswith("_mm"))
    assert all(units[name] == "deg" for name in row if name.endswith("_deg"))
    # the 95% ellipsoid of diag(0.04, 0.01, 0.0025) mm^2: sqrt(chi-square 95%, 3 dof = 7.8147) sigma
    semi_axes = [row[f"ellipsoid_95_{k}_mm"] for k in "abc"]
    np.testing.assert_allclose(semi_axes, np.sqrt(7.814727903251178) * np.array([0.2, 0.1, 0.05]), rtol=1e-9)
    assert (row["axis_sigma_deg"], row["axis_cone_95_deg"]) == (0.2, 0.49)
    assert row["S1"] == "a" and row["well_determined"] is False


def test_a_joint_built_by_hand_without_parts_or_a_3_vector_has_none_there():
    hinge = examples.every_oddity().joint("hinge")
    row = joint_row(dataclasses.replace(hinge, parts=(), axis=np.array([1.0, 0.0])))
    assert (row["S1"], row["S2"]) == (None, None)
    assert [row[f"axis_{c}"] for c in "xyz"] == [None] * 3
    shown = report_rows(type("R", (), {"joints": [dataclasses.replace(hinge, parts=("a",))]})())[0]
    assert (shown.s1, shown.s2) == ("a", DASH)
