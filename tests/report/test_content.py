"""What the report says, before any drawing: summary order, table cells, ellipsoids, trajectories."""

import copy
import math
from types import SimpleNamespace

import numpy as np
import pytest

from hardpoints.report._content import (
    DASH,
    DRAWN_MM,
    NOT_COMPUTED,
    _uncertainty_source,
    drawable,
    ellipsoid_of,
    expected_mark_residual_mm,
    fmt_count,
    fmt_mm,
    fmt_number,
    fmt_vector,
    joint_parts,
    joint_rows,
    mark_residuals,
    monte_carlo_ellipsoid_of,
    outliers_of,
    part_outlines,
    summary_of,
    trajectory_of,
    worst_mark,
)
from hardpoints.result import CHI2_95, JointResult, JointUncertainty, PartFit
from hardpoints.testing import random_rotations

import result_examples as examples


def test_fmt_number_never_prints_nan_or_inf_as_a_number():
    assert fmt_number(float("nan")) == DASH
    assert fmt_number(None) == DASH
    assert fmt_number(float("inf")) == "undetermined"
    assert fmt_number(np.float64(1.23456)) == "1.235"
    assert fmt_mm(float("nan")) == DASH
    assert fmt_mm(0.1) == "0.100 mm"


def test_fmt_vector_is_a_dash_when_any_component_is_not_finite():
    assert fmt_vector(None) == DASH
    assert fmt_vector([1.0, np.nan, 0.0]) == DASH
    assert fmt_vector([0.0, 1.0, 0.0], signed=True) == "[+0.000, +1.000, +0.000]"


def test_summary_puts_flagged_joints_first_then_warnings(troubled_result):
    summary = summary_of(troubled_result)
    heads = [head for head, _ in summary.attention]
    assert heads == ["joint strut is NOT well determined", "warning"]
    assert "tilt" in summary.attention[0][1]
    assert "dropped from load case '7'" in summary.attention[1][1]


def test_summary_of_a_clean_result_needs_no_attention(example_result):
    clean = copy.deepcopy(example_result)
    clean.warnings = []
    for joint in clean.joints:
        joint.well_determined = True
    summary = summary_of(clean)
    assert summary.attention == []
    facts = dict(summary.facts)
    assert facts["load cases"].startswith("9: 0, 1, 2")
    assert facts["parts"].startswith("5: spindle (4 marks")
    assert "mm" in facts["mark noise (1-sigma per coordinate)"]
    assert facts["result"] == "identification"
    assert facts["uncertainty"] == "first order, propagated from the mark noise"


def test_joint_rows_have_every_joint_in_the_mechanisms_order(example_result):
    rows = joint_rows(example_result)
    assert [r.name for r in rows] == [j.name for j in example_result.joints]
    strut = rows[-1]
    assert strut.axis.startswith("[") and strut.uncertainty.startswith("95%: ")
    semi_axes = example_result.joint("strut").ellipsoid_95["semi_axes_mm"]
    assert strut.uncertainty == "95%: " + " / ".join(f"{a:.3f}" for a in semi_axes)
    assert rows[0].axis == DASH


def test_joint_rows_show_undetermined_missing_and_not_computed_values_in_words(troubled_result):
    rows = {r.name: r for r in joint_rows(troubled_result)}
    assert rows["strut"].uncertainty == "undetermined"  # an infinite variance
    assert rows["strut"].determined is False
    assert rows["ball_rear"].uncertainty == DASH  # NaN: could not be computed
    assert rows["ball_rear"].rms_residual == DASH
    assert rows["tie_rod_outer"].uncertainty == NOT_COMPUTED == "not computed"
    assert rows["tie_rod_outer"].axis_uncertainty == DASH


def test_the_summary_says_how_the_uncertainty_was_obtained(example_result, troubled_result):
    assert "(not computed for 1 of the 7 joints)" in _uncertainty_source(troubled_result)
    none = examples.identified(uncertainty="none")
    assert _uncertainty_source(none) == "not computed (uncertainty 'none')"
    assert all(row.uncertainty == NOT_COMPUTED for row in joint_rows(none))
    with_draws = examples.identified(monte_carlo=True)
    assert _uncertainty_source(with_draws).endswith("; Monte Carlo with 200 draws")
    truth = SimpleNamespace(**{**vars(example_result), "kind": "truth", "uncertainty_method": "none"})
    assert _uncertainty_source(truth) == "none: the true joints of a simulation"
    assert dict(summary_of(truth).facts)["result"] == "the true joints of a simulation"


def _joint(**kwargs):
    return JointResult(
        name="j", type="spherical", parts=("a", "b"), location=np.array([1.0, 2.0, 3.0]), **kwargs
    )


def _first_order(covariance, **kwargs):
    return JointUncertainty("first_order", 0.02, np.asarray(covariance, dtype=float), **kwargs)


def test_ellipsoid_prefers_the_95_percent_one_when_given():
    # any object with the attributes: a given ellipsoid is drawn as given
    ellipsoid = {"semi_axes_mm": [3.0, 2.0, 1.0], "directions": np.eye(3)[::-1].tolist()}
    joint = SimpleNamespace(
        location=[1.0, 2.0, 3.0], ellipsoid_95=ellipsoid, covariance_mm2=np.eye(3), sigma_mm=[1.0] * 3
    )
    shape = ellipsoid_of(joint)
    assert (shape.level, shape.source) == ("95%", "first order")
    np.testing.assert_allclose(shape.semi_axes_mm, [3.0, 2.0, 1.0])
    np.testing.assert_allclose(shape.directions[0], [0.0, 0.0, 1.0])


def test_ellipsoid_from_a_covariance_has_the_chi_square_95_percent_semi_axes():
    joint = _joint(uncertainty=_first_order(np.diag([4.0, 1.0, 0.25])))
    shape = ellipsoid_of(joint)
    # 95% of a 3D Gaussian lies within sqrt(7.81) sigma (chi-square, 3 degrees of freedom)
    np.testing.assert_allclose(sorted(shape.semi_axes_mm), np.sqrt(CHI2_95[3]) * np.array([0.5, 1.0, 2.0]))
    rng = np.random.default_rng(0)
    draws = rng.normal(size=(20000, 3)) * [2.0, 1.0, 0.5]
    inside = (((draws @ shape.directions.T) / shape.semi_axes_mm) ** 2).sum(axis=1) <= 1
    assert inside.mean() == pytest.approx(0.95, abs=0.01)


def test_monte_carlo_ellipsoid_and_table_cell_come_from_the_monte_carlo_figures():
    sigma = np.array([0.5, 0.2, 0.1]) / np.sqrt(CHI2_95[3])
    sampled = JointUncertainty("monte_carlo", 0.02, np.diag(sigma**2), axis_sigma_deg=0.05, draws=1000)
    joint = _joint(monte_carlo=sampled)
    shape = monte_carlo_ellipsoid_of(joint)
    assert shape.source == "Monte Carlo, 1000 draws"
    np.testing.assert_allclose(shape.semi_axes_mm, [0.5, 0.2, 0.1])
    assert monte_carlo_ellipsoid_of(_joint()) is None
    result = type("R", (), {"joints": [joint]})()
    assert joint_rows(result)[0].monte_carlo == "95%: 0.500 / 0.200 / 0.100; axis 1\u03c3 0.050\u00b0"


def test_ellipsoid_falls_back_to_two_sigma_and_skips_infinite_ones():
    def joint(sigma):  # an object with 1-sigma figures only
        return SimpleNamespace(location=[1.0, 2.0, 3.0], sigma_mm=np.array(sigma), sigma_directions=np.eye(3))

    shape = ellipsoid_of(joint([0.3, 0.2, 0.1]))
    assert shape.level == "2-sigma"
    np.testing.assert_allclose(shape.semi_axes_mm, [0.6, 0.4, 0.2])
    assert ellipsoid_of(joint([np.inf, 0.2, 0.1])) is None
    assert ellipsoid_of(joint([np.nan, 0.2, 0.1])) is None
    # a JointUncertainty whose covariance is not finite has no ellipsoid
    assert ellipsoid_of(_joint(uncertainty=_first_order(np.diag([np.inf, 1.0, 1.0])))) is None
    assert ellipsoid_of(_joint(uncertainty=_first_order(np.full((3, 3), np.nan)))) is None
    assert ellipsoid_of(_joint(uncertainty=None)) is None


def test_ellipsoid_surface_lies_on_the_ellipsoid():
    directions = random_rotations(np.random.default_rng(1), 1, 90.0)[0]
    covariance = directions.T @ np.diag([9.0, 4.0, 1.0]) @ directions
    shape = ellipsoid_of(_joint(uncertainty=_first_order(covariance)))
    local = (shape.surface(12) - shape.centre) @ shape.directions.T
    np.testing.assert_allclose(((local / shape.semi_axes_mm) ** 2).sum(axis=-1), 1.0, atol=1e-12)


def test_expected_mark_residual_matches_a_monte_carlo_of_the_pose_fit():
    rng = np.random.default_rng(2)
    sigma, n = 0.05, 4
    marks = rng.uniform(-100, 100, size=(n, 3))
    R = random_rotations(rng, 4000, 20.0)
    measured = np.einsum("lij,mj->lmi", R, marks) + rng.normal(scale=sigma, size=(4000, n, 3))
    reference = marks + rng.normal(scale=sigma, size=(4000, n, 3))
    R_fit, t_fit = examples.kabsch(reference, measured)  # the least-squares rigid fit
    fitted = np.einsum("lij,lmj->lmi", R_fit, reference) + t_fit[:, None]
    observed = float(np.sqrt(np.mean(np.sum((fitted - measured) ** 2, axis=-1))))
    assert observed == pytest.approx(expected_mark_residual_mm(sigma, n), rel=0.03)
    assert math.isnan(expected_mark_residual_mm(float("nan"), n))


def _part(residuals):
    """A part from ``{mark: [residual per load case]}`` (None: NaN)."""
    table = np.array([[np.nan if v is None else v for v in values] for values in residuals.values()]).T
    return PartFit(
        name="arm",
        marks=tuple(residuals),
        n_load_cases=3,
        rms_fit_residual_mm=0.0,
        max_fit_residual_mm=0.0,
        mark_residuals_mm=table,
        reference_marks_mm=np.full((len(residuals), 3), np.nan),
    )


def test_mark_residuals_are_the_columns_of_the_table_over_the_load_cases():
    part = _part({"1": [None, 0.02, 0.03], "2": [None, 0.04, 0.05]})
    (m1, r1), (m2, r2) = mark_residuals(part, ["0", "1", "2"])
    assert (m1, m2) == ("1", "2")
    np.testing.assert_array_equal(r2, [np.nan, 0.04, 0.05])
    # a table shorter than the load cases (a result built by hand) is padded with NaN
    np.testing.assert_array_equal(
        mark_residuals(part, ["0", "1", "2", "3"])[0][1], [np.nan, 0.02, 0.03, np.nan]
    )


def test_worst_mark_finds_the_largest_residual_and_compares_it_with_the_noise():
    part = _part(
        {"1": [None, 0.02, 0.03], "2": [None, 0.02, 0.41], "3": [None, 0.01, 0.02], "4": [None, 0.03, 0.02]}
    )
    worst = worst_mark(part, ["0", "1", "2"], noise_mm=0.02)
    assert (worst.mark, worst.load_case, worst.residual_mm) == ("2", "2", 0.41)
    assert worst.ratio == pytest.approx(0.41 / (0.02 * math.sqrt(3.0)))
    assert not worst.left_out


def test_worst_mark_counts_a_screened_out_mark_by_its_offset():
    part = _part({"1": [None, 0.02, None], "2": [None, 0.02, 0.03], "3": [None, 0.01, 0.02]})
    worst = worst_mark(part, ["0", "1", "2"], noise_mm=0.02, outliers=[("1", "2", 0.7)])
    assert (worst.mark, worst.load_case, worst.residual_mm, worst.left_out) == ("1", "2", 0.7, True)


def test_outliers_of_reads_the_results_outliers_of_one_part(example_result):
    result = copy.deepcopy(example_result)
    result.outliers = [
        {"part": "spindle", "mark": "3", "load_case": "5", "offset_mm": 0.5},
        {"part": "chassis", "mark": "1", "load_case": "2", "offset_mm": 0.9},
    ]
    assert outliers_of(result, "spindle") == [("3", "5", 0.5)]
    assert outliers_of(result, "front_arm") == []


def test_part_outlines_close_each_polygon(example_result, example_measurement):
    outlines = part_outlines(example_result)
    labels, points = outlines["spindle"]
    assert labels == ["1", "2", "3", "4", "1"]
    np.testing.assert_array_equal(points[0], points[-1])
    k = example_measurement.part_index("spindle")
    np.testing.assert_array_equal(
        points[:-1], example_measurement.points[example_measurement.reference_index, k]
    )


def test_part_outlines_come_from_the_measurement_for_an_older_result(example_result, example_measurement):
    old = copy.deepcopy(example_result)
    for part in old.parts:
        part.reference_marks_mm = np.full((len(part.marks), 3), np.nan)  # as read from an old file
    assert part_outlines(old) == {}
    labels, points = part_outlines(old, example_measurement)["chassis"]
    np.testing.assert_allclose(
        points[:-1], example_measurement.points[0, example_measurement.part_index("chassis")]
    )


def test_trajectory_of_a_sliding_joint_has_its_line_covering_the_travel(example_result):
    joint = example_result.joint("tie_rod_inner")
    trajectory = trajectory_of(joint, example_result.load_cases)
    assert trajectory.load_cases == list(example_result.load_cases)
    travel = trajectory.offsets_mm @ joint.axis
    ends = trajectory.line_mm @ joint.axis
    assert ends.min() < travel.min() and ends.max() > travel.max()
    np.testing.assert_allclose(np.cross(trajectory.line_mm, joint.axis), 0.0, atol=1e-12)
    assert trajectory.offsets_mm[trajectory.load_cases.index("0")] == pytest.approx([0, 0, 0], abs=1e-9)


def test_trajectory_of_a_ball_joint_has_no_line_and_a_prismatic_joint_none(example_result):
    assert trajectory_of(example_result.joint("ball_front"), example_result.load_cases).line_mm is None
    prismatic = JointResult(
        name="p", type="prismatic", parts=("a", "b"), location=None, axis=np.array([1.0, 0, 0])
    )
    assert trajectory_of(prismatic) is None


def test_fmt_count_is_an_integer_or_a_dash():
    assert [fmt_count(x) for x in (4, 4.0, np.int64(7), float("nan"), None, float("inf"))] == [
        "4",
        "4",
        "7",
        DASH,
        DASH,
        DASH,
    ]


def test_the_summary_quotes_the_reference_load_case_as_written(example_result):
    result = copy.deepcopy(example_result)
    result.reference_load_case = 'it\'s \\ "0"'
    assert dict(summary_of(result).facts)["reference load case"] == "'it's \\ \"0\"'"


def test_joint_parts_names_a_missing_part_with_a_dash():
    assert joint_parts(_joint()) == ("a", "b")
    assert joint_parts(JointResult(name="j", type="spherical", parts=(), location=None)) == (DASH, DASH)


def test_drawable_keeps_finite_points_within_reach_of_the_views():
    assert drawable([1.0, -2.0, DRAWN_MM]).tolist() == [1.0, -2.0, DRAWN_MM]
    assert drawable(np.zeros((4, 4, 3))).shape == (4, 4, 3)
    for value in (None, [1.0, np.nan, 0.0], [2 * DRAWN_MM, 0.0, 0.0], [1.0, 2.0], [], ["a", "b", "c"]):
        assert drawable(value) is None, value


def test_monte_carlo_draws_that_are_not_a_number_are_not_printed():
    for draws in (None, float("nan")):
        joint = _joint(monte_carlo=JointUncertainty("monte_carlo", 0.02, np.eye(3), draws=draws))
        assert monte_carlo_ellipsoid_of(joint).source == "Monte Carlo, several draws"
        result = type("R", (), {"joints": [joint]})()
        assert "Monte Carlo" not in _uncertainty_source(result)


def test_a_trajectory_leaves_out_missing_and_unreachable_points():
    rows = [[1.0, 2.0, 3.0], [np.nan, 0.0, 0.0], [np.nan] * 3, [1e300, 0.0, 0.0], [1.0, 2.0, 4.0]]
    joint = _joint(trajectory_mm=np.array(rows))
    trajectory = trajectory_of(joint, ["0", "1", "2", "3"])  # a row beyond the load cases: by number
    assert trajectory.load_cases == ["0", "#5"]
    np.testing.assert_array_equal(trajectory.offsets_mm, [[0.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    assert trajectory_of(_joint(trajectory_mm=np.zeros((0, 3))), []) is None
