"""The whole pipeline on a pseudo-McPherson-like corner built exactly (hardpoints.testing)."""

import numpy as np
import pytest

import hardpoints as hp
from hardpoints.testing import pseudo_mcpherson

IDEAL = ["ball_front", "ball_rear", "tie_rod_outer", "tie_rod_inner", "strut"]


def _angle_deg(a, b):
    return np.degrees(np.arccos(np.clip(abs(a @ b), 0, 1)))


def test_noise_free_pseudo_mcpherson_every_joint_is_exact():
    scene = pseudo_mcpherson(np.random.default_rng(0), body_motion=True)
    result = hp.identify(scene.measurement, scene.mechanism)
    for joint in result.joints:  # the bushings of this construction are ideal too
        truth = scene.truth[joint.name]
        assert np.linalg.norm(joint.location - truth["location"]) < 1e-6, joint.name
        if truth["axis"] is not None:
            assert _angle_deg(joint.axis, truth["axis"]) < 1e-6, joint.name
    assert result.all_determined


def test_paper_solver_from_a_guess_matches_the_default():
    scene = pseudo_mcpherson(np.random.default_rng(0), noise_mm=0.02)
    default = hp.identify(scene.measurement, scene.mechanism)
    guessed = hp.Mechanism(
        "with guesses",
        tuple(
            hp.JointSpec(j.name, j.type, j.parts, scene.truth[j.name]["location"] + [5.0, -5.0, 5.0])
            for j in scene.mechanism.joints
        ),
    )
    paper = hp.identify(scene.measurement, guessed, solver="paper")
    for name in ("tie_rod_inner", "strut"):
        assert np.linalg.norm(paper.joint(name).location - default.joint(name).location) < 1e-3, name


def test_paper_solver_from_the_fixed_point_can_fall_into_a_false_minimum():
    # The reason for the default solver: on this corner, Nelder-Mead started from the
    # least-squares fixed point of the tie rod ends hundreds of mm from the joint.
    scene = pseudo_mcpherson(np.random.default_rng(0))
    paper = hp.identify(scene.measurement, scene.mechanism, solver="paper").joint("tie_rod_inner")
    default = hp.identify(scene.measurement, scene.mechanism).joint("tie_rod_inner")
    truth = scene.truth["tie_rod_inner"]["location"]
    assert np.linalg.norm(paper.location - truth) > 100.0
    assert np.linalg.norm(default.location - truth) < 1e-6


def test_body_motion_changes_nothing():
    still = hp.identify(*_scene(body_motion=False))
    moved = hp.identify(*_scene(body_motion=True))
    for a, b in zip(still.joints, moved.joints):
        assert np.linalg.norm(a.location - b.location) < 1e-6, a.name


def _scene(**kwargs):
    scene = pseudo_mcpherson(np.random.default_rng(1), **kwargs)
    return scene.measurement, scene.mechanism


def test_noise_is_estimated_from_each_parts_mean_shape_whatever_the_reference():
    scene = pseudo_mcpherson(np.random.default_rng(3), noise_mm=0.02, body_motion=True)
    result = hp.identify(scene.measurement, scene.mechanism, uncertainty="none")
    # 5 parts x (9 load cases x (3*4-6) - (3*4-6) of the shape) = 240 degrees of freedom: the
    # estimate's relative sigma is 1 / sqrt(2 x 240) = 4.6%: within 15% (3.3 sigma)
    assert result.noise_mm == pytest.approx(0.02, rel=0.15)
    assert result.noise_source == (
        "estimated from each part's rigid fits to its mean shape (240 degrees of freedom)"
    )
    # no load case is privileged: every reference gives the same estimate, to the rounding (the one
    # before, against the reference marks, moved by 6% on this corner: validation/noise_estimate.py)
    for label in scene.measurement.load_cases[1:]:
        other = hp.identify(scene.measurement, scene.mechanism, uncertainty="none", reference=label)
        assert other.noise_mm == pytest.approx(result.noise_mm, rel=1e-9), label


def test_the_noise_estimate_is_unbiased_with_the_scatter_of_its_degrees_of_freedom():
    """Over 40 draws of the corner (0.02 mm, 240 degrees of freedom each), the estimate is the
    chi-square's: its mean square within 3 standard errors of 0.02^2 (relative standard error
    sqrt(2 / 240) / sqrt(40) = 1.4%), and its relative scatter that of sqrt(chi2(240) / 240), 4.6%,
    within the sample's own +-30% (3 of its standard errors, 11%)."""
    from hardpoints.kinematics import fit_poses
    from hardpoints.pipeline import estimate_noise

    estimates = []
    for seed in range(40):
        points = pseudo_mcpherson(np.random.default_rng(seed), noise_mm=0.02).measurement.points
        points = points[:, np.isfinite(points).all(axis=(0, 2, 3))]
        used = np.ones(points.shape[:3], dtype=bool)
        sigma, how = estimate_noise(fit_poses(points[0][None], points), points, used)
        assert how == "240 degrees of freedom"
        estimates.append(sigma / 0.02)
    estimates = np.asarray(estimates)
    assert abs(np.mean(estimates**2) - 1.0) < 3 * np.sqrt(2 / 240) / np.sqrt(40)
    assert 0.7 < np.std(estimates, ddof=1) / np.sqrt(1 / (2 * 240)) < 1.3


def test_the_noise_estimate_leaves_out_what_is_not_used_and_counts_it():
    # a mark left out in one load case: 3 fewer observations; a mark never used: its 3 shape
    # coordinates and its observations gone. A gross error in a left-out mark changes nothing.
    from hardpoints.kinematics import fit_poses
    from hardpoints.pipeline import estimate_noise

    points = pseudo_mcpherson(np.random.default_rng(8), noise_mm=0.02).measurement.points.copy()
    points = points[:, np.isfinite(points).all(axis=(0, 2, 3))]
    used = np.ones(points.shape[:3], dtype=bool)
    used[4, 1, 2] = False
    used[:, 3, 0] = False
    points[4, 1, 2] += 50.0
    fit = fit_poses(np.where(used[0][..., None], points[0], np.nan)[None], points, used)
    sigma, how = estimate_noise(fit, points, used)
    # 240 - 3 (one mark in one load case) - (9 x 3 - 3) (a mark of a part of 4 in every load case)
    assert how == f"{240 - 3 - 24} degrees of freedom"
    assert sigma == pytest.approx(0.02, rel=0.2)


def test_an_estimated_noise_scale_needs_no_load_case_with_every_part():
    # two parts never fitted in the same load case (two of four marks left out: part 0 in the first
    # four load cases, part 1 in the others): with a noise shape of one 1-sigma everywhere the
    # scale is the unweighted estimate (the minimum of the same sum, reached by one refit), each
    # part's free fit gauged in a load case of its own (it took one load case with every part)
    from hardpoints.kinematics import fit_poses
    from hardpoints.noise import NoiseShape
    from hardpoints.pipeline import estimate_noise

    points = pseudo_mcpherson(np.random.default_rng(3), noise_mm=0.02).measurement.points
    points = points[:, np.isfinite(points).all(axis=(0, 2, 3))]
    used = np.ones(points.shape[:3], dtype=bool)
    used[:4, 0, :2] = False
    used[4:, 1, :2] = False
    fit = fit_poses(points[0][None], points, used)
    assert not fit.fitted.all(axis=1).any()
    ones = np.ones(points.shape)
    shape = NoiseShape(1.0, ones, ones[..., None] * np.eye(3), np.eye(3))
    plain, how = estimate_noise(fit, points, used)
    weighted, how_weighted = estimate_noise(fit, points, used, shape=shape)
    assert how_weighted == how
    assert weighted == pytest.approx(plain, rel=1e-6)  # (1.5e-7 here: the free fits stop within 0.01 sigma)
    assert plain == pytest.approx(0.02, rel=0.25)


def test_every_part_reports_its_fit_residuals():
    scene = pseudo_mcpherson(np.random.default_rng(4))
    points = scene.measurement.points.copy()
    points[5, scene.measurement.part_index("spindle"), 2] += [0.0, 0.0, 1.0]
    bad = hp.Measurement(points, *_labels(scene.measurement))
    result = hp.identify(bad, scene.mechanism, keep_outliers=True)
    spindle = next(p for p in result.parts if p.name == "spindle")
    worst_mark = spindle.marks[int(np.nanargmax(spindle.mark_residuals_mm[5]))]
    assert worst_mark == "3"
    assert spindle.max_fit_residual_mm > 0.5


def _labels(m):
    return m.load_cases, m.parts, m.marks


def test_a_part_missing_from_the_measurement_is_named():
    scene = pseudo_mcpherson()
    mechanism = hp.Mechanism("x", (hp.JointSpec("j", "spherical", ("spindle", "wheel")),))
    with pytest.raises(hp.MeasurementError, match="part 'wheel' of joint 'j' is not in"):
        hp.identify(scene.measurement, mechanism)


def test_a_part_used_by_no_joint_is_a_warning():
    scene = pseudo_mcpherson()
    mechanism = hp.Mechanism("x", (scene.mechanism.joints[0],))
    result = hp.identify(scene.measurement, mechanism)
    assert "measured parts used by no joint" in result.warnings[0]


def test_one_load_case_is_an_error():
    scene = pseudo_mcpherson()
    m = scene.measurement
    one = hp.Measurement(m.points[:1], m.load_cases[:1], m.parts, m.marks)
    with pytest.raises(hp.MeasurementError, match="one load case only"):
        hp.identify(one, scene.mechanism)


def test_too_few_marks_in_the_reference_is_an_error():
    scene = pseudo_mcpherson()
    points = scene.measurement.points.copy()
    points[0, scene.measurement.part_index("rear_arm"), :2] = np.nan
    with pytest.raises(hp.MeasurementError, match="part 'rear_arm' has only 2 usable marks in the reference"):
        hp.identify(hp.Measurement(points, *_labels(scene.measurement)), scene.mechanism)


def test_a_part_without_pose_in_a_case_is_dropped_with_a_warning():
    scene = pseudo_mcpherson()
    points = scene.measurement.points.copy()
    points[4, scene.measurement.part_index("rear_arm"), :2] = np.nan
    result = hp.identify(hp.Measurement(points, *_labels(scene.measurement)), scene.mechanism)
    assert any("part 'rear_arm' dropped from load case '4'" in w for w in result.warnings)
    ball = result.joint("ball_rear")
    assert ball.n_load_cases == 8 and np.isnan(ball.trajectory_mm[4]).all() and np.isnan(ball.residuals_mm[4])
    assert np.linalg.norm(result.joint("ball_rear").location - scene.truth["ball_rear"]["location"]) < 1e-6


def test_unknown_solver_is_an_error():
    scene = pseudo_mcpherson()
    with pytest.raises(hp.IdentificationError, match="unknown solver 'fast'"):
        hp.identify(scene.measurement, scene.mechanism, solver="fast")


def test_trajectories_still_for_a_ball_joint_and_along_the_rack_for_the_tie_rod():
    scene = pseudo_mcpherson(np.random.default_rng(5))
    result = hp.identify(scene.measurement, scene.mechanism)
    ball = result.joint("ball_front").trajectory_mm
    assert np.abs(ball - scene.truth["ball_front"]["location"]).max() < 1e-6
    inner = result.joint("tie_rod_inner")
    path = inner.trajectory_mm - scene.truth["tie_rod_inner"]["location"]
    # The rack of the construction slides by -40, 0, +40 mm along Y; nothing else moves the point.
    assert np.abs(path[:, [0, 2]]).max() < 1e-6
    assert sorted(set(np.round(path[:, 1], 6))) == [-40.0, 0.0, 40.0]


def test_parts_report_their_reference_marks():
    scene = pseudo_mcpherson()
    result = hp.identify(scene.measurement, scene.mechanism)
    spindle = next(p for p in result.parts if p.name == "spindle")
    k = scene.measurement.part_index("spindle")
    assert spindle.marks[1] == "2"
    assert np.array_equal(spindle.reference_marks_mm[1], scene.measurement.points[0, k, 1])


def test_coordinates_in_metres_get_a_warning():
    scene = pseudo_mcpherson()
    m = scene.measurement
    metres = hp.Measurement(m.points / 1000.0, *_labels(m))
    result = hp.identify(metres, scene.mechanism, noise_mm=1e-5)
    assert any("are the coordinates in metres?" in w for w in result.warnings)


def test_collinear_reference_marks_are_an_error():
    scene = pseudo_mcpherson()
    points = scene.measurement.points.copy()
    k = scene.measurement.part_index("front_arm")
    a, b = points[0, k, 0], points[0, k, 1]
    points[:, k, 2:] = np.nan
    points[0, k, 2] = a + 0.5 * (b - a)  # three marks on one line
    with pytest.raises(hp.MeasurementError, match="part 'front_arm' .* 3 usable marks .* collinear"):
        hp.identify(hp.Measurement(points, *_labels(scene.measurement)), scene.mechanism)


# ------------------------------------------------- the Monte Carlo copies show the errors-in-variables bias
def test_a_long_sweep_at_tracking_noise_is_flagged_as_biased_where_it_is():
    # 2000 frames at 0.2 mm: the inner tie-rod joint's estimate is biased by more than its 1-sigma
    # (examples/tracking_sweep.py: within its 95% error in 2 of 10 seeds). The copies' mean shift
    # must say so, and point the way the estimate is actually off from the true joint.
    from hardpoints.testing import pseudo_mcpherson, sweep_positions

    travel, rack = sweep_positions(2000)
    scene = pseudo_mcpherson(np.random.default_rng(0), noise_mm=0.2, travel=travel, rack_travel=rack)
    # the closed form's bias (the Monte Carlo check re-runs the closed form: it is named)
    result = hp.identify(scene.measurement, scene.mechanism, estimator="closed_form", monte_carlo=20, seed=1)
    joint = result.joint("tie_rod_inner")
    (note,) = [n for n in joint.notes if "biases the estimate" in n]
    assert any(w.startswith("joint 'tie_rod_inner': the Monte Carlo copies move it") for w in result.warnings)
    shift = float(note.split("move it by ")[1].split(" mm")[0])
    error = joint.location - scene.truth["tie_rod_inner"]["location"]
    assert 0.3 * np.linalg.norm(error) < shift < 3 * np.linalg.norm(error)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_the_paper_protocol_raises_no_bias_alarm(seed):
    from hardpoints.testing import pseudo_mcpherson

    scene = pseudo_mcpherson(np.random.default_rng(seed), noise_mm=0.02)
    result = hp.identify(
        scene.measurement, scene.mechanism, estimator="closed_form", monte_carlo=200, seed=seed
    )
    assert not [w for w in result.warnings if "biases the estimate" in w]


def _measurement_parts_as(measurement, parts):
    """``measurement`` with its parts in the order ``parts`` (the same marks)."""
    columns = [measurement.part_index(p) for p in parts]
    return hp.Measurement(
        measurement.points[:, columns],
        measurement.load_cases,
        parts,
        tuple(measurement.marks[k] for k in columns),
        measurement.reference,
        measurement.source,
    )


@pytest.mark.parametrize("mechanism_order", [False, True])
def test_identify_handed_is_identify_and_frees_the_handed_measurement(mechanism_order):
    """identify_handed gives identify's result to the bit, and the measurement handed over is freed
    while it runs: at its first step when the mechanism takes its parts in another order (they are
    copied first), else once the canonical copy is made (after the screening and the poses: from the
    first joint's step on)."""
    import gc
    import weakref
    from pathlib import Path

    from hardpoints.pipeline import _CaseOrder, identify_handed

    example = Path(__file__).resolve().parents[1] / "examples" / "pseudo_mcpherson"
    mechanism = hp.read_mechanism(example / "mechanism.toml")
    parts = tuple(dict.fromkeys(p for joint in mechanism.joints for p in joint.parts))
    measurement = hp.read_measurement(example / "marks.csv")
    if mechanism_order:
        measurement = _measurement_parts_as(measurement, parts)
    assert (measurement.parts == parts) is mechanism_order
    assert _CaseOrder.of(measurement.points, measurement.reference_index).order is not None  # a copy
    expected = hp.identify(measurement, mechanism, estimator="closed_form")
    alive = []

    def progress(done, total):
        gc.collect()
        alive.append(held() is not None)

    held = weakref.ref(measurement)
    handed = [measurement]
    del measurement
    result = identify_handed(
        handed, mechanism, options=hp.IdentifyOptions(estimator="closed_form"), progress=progress
    )
    assert handed == []
    assert alive == [True, True] + [False] * (len(alive) - 2) if mechanism_order else not any(alive)
    for a, b in zip(result.joints, expected.joints, strict=True):
        assert a.location.tobytes() == b.location.tobytes(), a.name
        assert a.uncertainty.covariance_mm2.tobytes() == b.uncertainty.covariance_mm2.tobytes(), a.name
        assert a.residuals_mm.tobytes() == b.residuals_mm.tobytes(), a.name
    for a, b in zip(result.parts, expected.parts, strict=True):
        assert a.mark_residuals_mm.tobytes() == b.mark_residuals_mm.tobytes(), a.name
