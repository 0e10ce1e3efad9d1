"""Bad marks: found, named, measured and left out, on simulated noisy data."""

import numpy as np
import pytest

import hardpoints as hp
from hardpoints import sim
from hardpoints.io.model import read_model
from hardpoints.screening import screen_marks
from hardpoints.testing import pseudo_mcpherson

NOISE = 0.025


@pytest.fixture(scope="module")
def noisy():
    simulation = sim.simulate(
        read_model("mcpherson"),
        fz=[1000, 4000, 7000],
        rack=[-40, 0, 40],
        noise_mm=NOISE,
        seed=3,
        body_motion=True,
    )
    return simulation.measurement, simulation.mechanism


def _displaced(m, case, part, mark, offset):
    points = m.points.copy()
    points[m.load_cases.index(case), m.part_index(part), m.marks[m.part_index(part)].index(mark)] += offset
    return hp.Measurement(points, m.load_cases, m.parts, m.marks, m.reference)


@pytest.mark.parametrize(("part", "size"), [("spindle", 1.0), ("steering_rod", 1.5), ("chassis", 2.0)])
def test_one_bad_mark_is_named_and_the_joints_come_out_as_without_it(noisy, part, size):
    m, mechanism = noisy
    clean = hp.identify(m, mechanism)
    assert clean.outliers == []
    mark = m.marks[m.part_index(part)][2]
    case = [c for c in m.load_cases if c != m.reference][4]
    offset = size * np.array([0.6, -0.48, 0.64])
    result = hp.identify(_displaced(m, case, part, mark, offset), mechanism)
    (outlier,) = result.outliers
    assert (outlier["part"], outlier["mark"], outlier["load_case"]) == (part, mark, case)
    assert outlier["offset_mm"] == pytest.approx(size, abs=0.15)
    assert any(f"mark {mark!r} of part {part!r} in load case {case!r}" in w for w in result.warnings)
    for before, after in zip(clean.joints, result.joints):
        # Leaving one mark out of one load case moves a joint by less than its own 1-sigma.
        sigma = np.sqrt(np.nansum(np.where(np.isfinite(before.sigma_mm), before.sigma_mm, 0) ** 2))
        assert np.linalg.norm(after.location - before.location) < sigma, before.name


def test_keep_outliers_reports_but_keeps_the_mark(noisy):
    m, mechanism = noisy
    case = m.load_cases[2]
    bad = _displaced(m, case, "spindle", m.marks[m.part_index("spindle")][0], [1.5, 0.0, 0.0])
    kept = hp.identify(bad, mechanism, keep_outliers=True)
    left_out = hp.identify(bad, mechanism)
    assert len(kept.outliers) == 1 and "kept (--keep-outliers)" in kept.warnings[0]
    clean = hp.identify(m, mechanism)
    moved_kept = np.linalg.norm(kept.joint("front_ball").location - clean.joint("front_ball").location)
    moved_left = np.linalg.norm(left_out.joint("front_ball").location - clean.joint("front_ball").location)
    assert moved_kept > 5 * moved_left


def test_a_bad_reference_mark_is_named_with_the_reference_case_and_dropped_everywhere(noisy):
    m, mechanism = noisy
    mark = m.marks[m.part_index("front_arm")][1]
    result = hp.identify(_displaced(m, m.reference, "front_arm", mark, [0.0, 1.2, 0.0]), mechanism)
    (outlier,) = result.outliers
    assert (outlier["part"], outlier["mark"], outlier["load_case"]) == ("front_arm", mark, m.reference)
    arm = next(p for p in result.parts if p.name == "front_arm")
    assert np.isnan(arm.mark_residuals_mm[:, arm.marks.index(mark)]).all()  # used in no load case


def test_two_bad_marks_drop_the_part_from_that_load_case(noisy):
    m, mechanism = noisy
    case = m.load_cases[1]
    part = "rear_arm"
    a, b = m.marks[m.part_index(part)][:2]
    bad = _displaced(_displaced(m, case, part, a, [1.5, 0, 0]), case, part, b, [0, -1.5, 0])
    result = hp.identify(bad, mechanism)
    assert any(f"the marks of part {part!r} in load case {case!r} do not fit" in w for w in result.warnings)
    assert case not in result.joint("rear_ball").residuals_mm


def test_clean_data_raise_no_alarm():
    alarms = 0
    for seed in range(30):
        m = pseudo_mcpherson(np.random.default_rng(seed), noise_mm=NOISE, body_motion=True).measurement
        screening = screen_marks(m.points, m.reference_index, m.parts, m.marks, m.load_cases)
        alarms += len(screening.outliers) + len(screening.inconsistent)
    assert alarms == 0


def test_the_robust_noise_estimate_ignores_a_bad_mark(noisy):
    m, _ = noisy
    bad = _displaced(m, m.load_cases[3], "spindle", m.marks[m.part_index("spindle")][1], [3.0, 3.0, 0.0])
    screening = screen_marks(bad.points, bad.reference_index, bad.parts, bad.marks, bad.load_cases)
    assert screening.noise_mm == pytest.approx(NOISE, rel=0.2)


# ---------------------------------------------------------------- sweeps: jumps and swaps over frames
@pytest.fixture(scope="module")
def sweep():
    from hardpoints.testing import sweep_positions

    travel, rack = sweep_positions(300)
    scene = pseudo_mcpherson(np.random.default_rng(5), noise_mm=0.05, travel=travel, rack_travel=rack)
    return scene.measurement, scene.mechanism


def _with(m, points):
    return hp.Measurement(points, m.load_cases, m.parts, m.marks, m.reference)


def _left_out(m, frames, *marks):
    """The same measurement with ``marks`` (part, mark index) missing in ``frames``: the truth a
    screening that leaves them out must equal."""
    points = m.points.copy()
    for part, k in marks:
        points[frames, m.part_index(part), k] = np.nan
    return _with(m, points)


def _same_joints(a, b, tol=1e-9):
    for ja, jb in zip(a.joints, b.joints):
        assert np.allclose(ja.location, jb.location, atol=tol, rtol=0), ja.name
        if ja.axis is not None:
            assert np.allclose(ja.axis, jb.axis, atol=tol, rtol=0), ja.name


def test_a_swap_between_two_parts_is_named_with_its_range_and_left_out_there(sweep):
    m, mechanism = sweep
    frames = slice(100, 160)
    s, a = m.part_index("spindle"), m.part_index("front_arm")
    points = m.points.copy()
    points[frames, [s, a], [0, 1]] = m.points[frames, [a, s], [1, 0]]
    result = hp.identify(_with(m, points), mechanism)
    said = [w for w in result.warnings if "swapped" in w]
    assert said == [
        "mark '1' of part 'spindle' and mark '2' of part 'front_arm' are swapped (each lies where the other "
        "should) in load cases '100' to '159' (60 load cases): left out of them"
    ]
    assert len([w for w in result.warnings if "mark" in w and "wrong" in w]) == 0
    # Left out there, and nothing else: the same as the marks missing in those frames.
    truth = hp.identify(_left_out(m, frames, ("spindle", 0), ("front_arm", 1)), mechanism)
    _same_joints(result, truth)


def test_a_swap_within_one_part_is_named_and_the_part_dropped_where_it_is_wrong(sweep):
    m, mechanism = sweep
    frames = slice(200, 230)
    r = m.part_index("steering_rod")
    points = m.points.copy()
    points[frames, r, [0, 2]] = m.points[frames, r, [2, 0]]
    result = hp.identify(_with(m, points), mechanism)
    assert (
        "mark '1' of part 'steering_rod' and mark '3' of part 'steering_rod' are swapped (each lies where"
        " the other should) in load cases '200' to '229' (30 load cases): left out of them"
    ) in result.warnings
    assert (
        "part 'steering_rod' dropped from load cases '200' to '229' (30 load cases): 2 usable marks, at"
        " least 3 non-collinear are needed"
    ) in result.warnings
    assert not [w for w in result.warnings if "do not fit a rigid motion" in w]
    truth = hp.identify(_left_out(m, frames, ("steering_rod", 0), ("steering_rod", 2)), mechanism)
    _same_joints(result, truth)


def test_a_jump_over_frames_is_one_warning_with_its_range_and_size(sweep):
    m, mechanism = sweep
    s = m.part_index("spindle")
    points = m.points.copy()
    points[40:52, s, 3] += [0.0, 0.0, 4.0]
    points[45, s, 3] = np.nan  # a gap inside the run does not end it
    result = hp.identify(_with(m, points), mechanism)
    said = [w for w in result.warnings if "mark '4' of part 'spindle'" in w]
    assert len(said) == 1
    assert said[0].startswith(
        "mark '4' of part 'spindle' is wrong in load cases '40' to '51' (11 of 12 load cases), up to 4."
    )
    (run,) = [r for r in screen_runs(m, points, mechanism) if r.mark == "4"]
    assert (run.first, run.last, run.count, run.swapped_with) == ("40", "51", 11, None)
    assert run.max_offset_mm == pytest.approx(4.0, abs=0.5)  # 0.05 mm noise on 4 marks


def test_a_good_frame_ends_a_run():
    from hardpoints.screening import case_ranges

    cases = tuple(str(k) for k in range(1, 11))
    assert case_ranges(np.array([2]), cases) == "load case '3'"
    assert case_ranges(np.array([2, 3, 4, 7]), cases) == "load cases '3' to '5', '8' (4 load cases)"
    breaks = np.zeros(10, dtype=bool)  # nothing between them was measured good: one range
    assert case_ranges(np.array([2, 3, 4, 7]), cases, breaks) == "load cases '3' to '8' (4 load cases)"
    many = np.arange(0, 10, 2)
    assert case_ranges(many, cases) == "load cases '1', '3', '5', '7', '9' (5 load cases)"


def screen_runs(m, points, mechanism):
    parts = mechanism.parts
    columns = [m.part_index(p) for p in parts]
    screening = screen_marks(
        points[:, columns], m.reference_index, parts, tuple(m.marks[k] for k in columns), m.load_cases
    )
    return screening.runs
