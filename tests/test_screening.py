"""Bad marks: found, named, measured and left out, on simulated noisy data."""

import functools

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


def _as_without(clean, result, estimator):
    """Leaving one mark out of one load case moves a joint by less than its own 1-sigma, and leaves
    it determined or not as it was. (In closed form every joint of the fixture is determined; the
    maximum likelihood does not determine the inner tie-rod joint of these 9 load cases at 0.025 mm:
    the information across the rack is mostly the noise of the rod's unexcited spin.)"""
    for before, after in zip(clean.joints, result.joints, strict=True):
        assert after.well_determined == before.well_determined, before.name
        assert before.well_determined or (estimator == ML and before.type == "spherical_translational")
        if before.well_determined:
            sigma = np.sqrt(np.sum(before.sigma_mm**2))
            assert np.linalg.norm(after.location - before.location) < sigma, before.name


ML = "maximum_likelihood"
ESTIMATORS = ["closed_form", ML]


@pytest.mark.parametrize("estimator", ESTIMATORS)
@pytest.mark.parametrize(("part", "size"), [("spindle", 1.0), ("steering_rod", 1.5), ("chassis", 2.0)])
def test_one_bad_mark_is_named_and_the_joints_come_out_as_without_it(noisy, part, size, estimator):
    m, mechanism = noisy
    clean = hp.identify(m, mechanism, estimator=estimator)
    assert clean.outliers == []
    mark = m.marks[m.part_index(part)][2]
    case = [c for c in m.load_cases if c != m.reference][4]
    offset = size * np.array([0.6, -0.48, 0.64])
    result = hp.identify(_displaced(m, case, part, mark, offset), mechanism, estimator=estimator)
    (outlier,) = result.outliers
    assert (outlier["part"], outlier["mark"], outlier["load_case"]) == (part, mark, case)
    assert outlier["offset_mm"] == pytest.approx(size, abs=0.15)
    assert any(f"mark {mark!r} of part {part!r} in load case {case!r}" in w for w in result.warnings)
    _as_without(clean, result, estimator)


def test_keep_outliers_reports_but_keeps_the_mark(noisy):
    m, mechanism = noisy
    case = m.load_cases[2]
    bad = _displaced(m, case, "spindle", m.marks[m.part_index("spindle")][0], [1.5, 0.0, 0.0])
    closed = "closed_form"  # (the maximum likelihood, fitting every mark, is moved less by the kept one)
    kept = hp.identify(bad, mechanism, keep_outliers=True, estimator=closed)
    left_out = hp.identify(bad, mechanism, estimator=closed)
    assert len(kept.outliers) == 1 and "kept (--keep-outliers)" in kept.warnings[0]
    clean = hp.identify(m, mechanism, estimator=closed)
    moved_kept = np.linalg.norm(kept.joint("front_ball").location - clean.joint("front_ball").location)
    moved_left = np.linalg.norm(left_out.joint("front_ball").location - clean.joint("front_ball").location)
    assert moved_kept > 5 * moved_left


@pytest.mark.parametrize("estimator", ESTIMATORS)
def test_a_bad_reference_mark_is_left_out_of_the_reference_only_and_used_everywhere_else(noisy, estimator):
    m, mechanism = noisy
    clean = hp.identify(m, mechanism, estimator=estimator)
    mark = m.marks[m.part_index("front_arm")][1]
    bad = _displaced(m, m.reference, "front_arm", mark, [0.0, 1.2, 0.0])
    result = hp.identify(bad, mechanism, estimator=estimator)
    (outlier,) = result.outliers
    assert (outlier["part"], outlier["mark"], outlier["load_case"]) == ("front_arm", mark, m.reference)
    assert outlier["offset_mm"] == pytest.approx(1.2, abs=0.15)
    arm = next(p for p in result.parts if p.name == "front_arm")
    others = [k for k, case in enumerate(m.load_cases) if case != m.reference]
    # Its local coordinates come from the part's shape: it fits every other load case to the noise.
    residuals = arm.mark_residuals_mm[others, arm.marks.index(mark)]
    assert np.isfinite(residuals).all() and residuals.max() < 5 * NOISE
    _as_without(clean, result, estimator)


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
TRACKING = 0.3  # mm, optical tracking
FRAMES = 300


#: The estimator of the sweeps' identifications: the screening (which runs before any estimator)
#: is what these tests are about, and the joints they compare are those of the same estimator on
#: the same marks; the closed form solves 300 frames many times faster than the maximum likelihood.
SWEEP_ESTIMATOR = "closed_form"


@pytest.fixture(scope="module")
def sweep():
    from hardpoints.testing import sweep_positions

    travel, rack = sweep_positions(FRAMES)
    return pseudo_mcpherson(np.random.default_rng(5), noise_mm=TRACKING, travel=travel, rack_travel=rack)


@pytest.fixture(scope="module")
def clean(sweep):
    """``clean(reference)``: identify of the sweep without a swap, in the frame of ``reference``
    (computed once per reference: three tests compare their swapped trials with it)."""

    @functools.cache
    def identified(reference):
        m = _with(sweep.measurement, sweep.measurement.points, reference)
        return hp.identify(m, sweep.mechanism, estimator=SWEEP_ESTIMATOR)

    return identified


def _with(m, points, reference=None):
    out = hp.Measurement(points, m.load_cases, m.parts, m.marks, m.reference)
    return out if reference is None else out.with_reference(reference)


def _same_joints(a, b, tol=1e-6):
    for ja, jb in zip(a.joints, b.joints):
        assert np.allclose(ja.location, jb.location, atol=tol, rtol=0), ja.name
        if ja.axis is not None:
            assert np.allclose(ja.axis, jb.axis, atol=tol, rtol=0), ja.name


def _screening(m, points, mechanism, reference=None, keep=False):
    columns = [m.part_index(p) for p in mechanism.parts]
    ref = m.reference_index if reference is None else m.load_cases.index(reference)
    marks = tuple(m.marks[k] for k in columns)
    return screen_marks(points[:, columns], ref, mechanism.parts, marks, m.load_cases, keep_outliers=keep)


def _said(result):
    """The screening's warnings."""
    words = ("swapped", "wrong", "do not fit", "reference load case is")
    return [w for w in result.warnings if any(word in w for word in words)]


# Marks '1' and '3' of the steering rod exchanged over ``frames``; the reference; the range named.
# The labels of the first frame are the true ones (they are assigned at the start of a sweep):
# a swap over the first 171 frames is named as one over the other 129 (the same rigid body).
WITHIN = {
    "the last 57%": (slice(129, FRAMES), None, ("129", "299", 171)),
    "the first 57%": (slice(0, 171), None, ("171", "299", 129)),
    "the last 57%, reference inside": (slice(129, FRAMES), "200", ("129", "299", 171)),
}


@pytest.mark.parametrize("case", WITHIN)
def test_a_swap_within_one_part_over_most_frames_is_named_with_its_range_and_undone(sweep, clean, case):
    m, mechanism = sweep.measurement, sweep.mechanism
    frames, reference, (first, last, count) = WITHIN[case]
    r = m.part_index("steering_rod")
    points = m.points.copy()
    points[frames, r, [0, 2]] = m.points[frames, r, [2, 0]]
    result = hp.identify(_with(m, points, reference), mechanism, estimator=SWEEP_ESTIMATOR)
    assert _said(result) == [
        f"mark '1' of part 'steering_rod' and mark '3' of part 'steering_rod' are swapped (each lies where"
        f" the other should) in load cases '{first}' to '{last}' ({count} load cases): exchanged back there"
    ]
    screening = _screening(m, points, mechanism, reference)
    assert np.array_equal(screening.used, screening.valid)  # no mark left out of any frame
    # The same rigid body as the trial with the swap undone: the same joints, to rounding.
    _same_joints(result, clean(reference))
    if reference is None:  # the true joints are given in the frame of frame 0
        for name in ("ball_front", "ball_rear", "tie_rod_outer"):
            joint = result.joint(name)
            error = np.linalg.norm(joint.location - sweep.truth[name]["location"])
            assert error < joint.error_95_mm, name


def test_a_trial_with_a_swap_is_screened_as_the_same_trial_with_the_swap_undone(sweep):
    # Two swaps over most of the frames (two parts of five) and two bad marks, one inside them, one
    # outside. Screened as the trial with the swaps exchanged back by hand: the same noise estimate,
    # the same marks used, the same bad marks told, the swaps named besides. (One pass estimated the
    # noise with the swapped fits among those it is the median of: 13% above, here.)
    m, mechanism = sweep.measurement, sweep.mechanism
    r, s, a = (m.part_index(p) for p in ("steering_rod", "spindle", "front_arm"))
    points = m.points.copy()
    points[20, s, 1] += [2.0, -2.0, 2.0]  # 3.5 mm, before the swaps
    points[200, a, 1] += [3.0, 2.0, -2.0]  # 4.1 mm, within them
    by_hand = points.copy()
    points[90:, r, [0, 2]] = points[90:, r, [2, 0]]
    points[90:, s, [1, 3]] = points[90:, s, [3, 1]]
    swapped, undone = _screening(m, points, mechanism), _screening(m, by_hand, mechanism)
    assert swapped.estimated_noise_mm == undone.estimated_noise_mm
    assert np.array_equal(swapped.used, undone.used)
    columns = [m.part_index(p) for p in mechanism.parts]
    assert np.array_equal(swapped.points, by_hand[:, columns]) and undone.points is not None
    told = [(o.part, o.mark, o.load_case) for o in swapped.outliers]
    assert told == [(o.part, o.mark, o.load_case) for o in undone.outliers]
    assert told == [("spindle", "2", "20"), ("front_arm", "2", "200")]
    runs = [(x.part, x.mark, x.first, x.last, x.count) for x in swapped.runs if x.swapped_with is None]
    assert runs == [(x.part, x.mark, x.first, x.last, x.count) for x in undone.runs]
    swaps = [
        (x.part, x.mark, x.first, x.last, x.swapped_with) for x in swapped.runs if x.swapped_with is not None
    ]
    assert swaps == [
        ("spindle", "2", "90", "299", ("spindle", "4")), ("spindle", "4", "90", "299", ("spindle", "2")),
        ("steering_rod", "1", "90", "299", ("steering_rod", "3")),
        ("steering_rod", "3", "90", "299", ("steering_rod", "1")),
    ]  # fmt: skip


@pytest.mark.parametrize("reference", [None, "120"])
def test_a_swap_between_two_parts_is_named_with_its_range_and_undone(sweep, clean, reference):
    m, mechanism = sweep.measurement, sweep.mechanism
    frames = slice(100, 160)
    s, a = m.part_index("spindle"), m.part_index("front_arm")
    points = m.points.copy()
    points[frames, [s, a], [0, 1]] = m.points[frames, [a, s], [1, 0]]
    result = hp.identify(_with(m, points, reference), mechanism, estimator=SWEEP_ESTIMATOR)
    assert _said(result) == [
        "mark '1' of part 'spindle' and mark '2' of part 'front_arm' are swapped (each lies where the other "
        "should) in load cases '100' to '159' (60 load cases): exchanged back there"
    ]
    screening = _screening(m, points, mechanism, reference)
    assert np.array_equal(screening.used, screening.valid)
    _same_joints(result, clean(reference))


def test_keep_outliers_names_a_swap_but_leaves_the_marks_as_measured(sweep):
    m, mechanism = sweep.measurement, sweep.mechanism
    r = m.part_index("steering_rod")
    points = m.points.copy()
    points[129:, r, [0, 2]] = m.points[129:, r, [2, 0]]
    kept = _screening(m, points, mechanism, keep=True)
    runs = [(run.mark, run.first, run.last, run.count, run.swapped_with, run.exchanged) for run in kept.runs]
    assert runs == [
        ("1", "129", "299", 171, ("steering_rod", "3"), 0),
        ("3", "129", "299", 171, ("steering_rod", "1"), 0),
    ]
    columns = [m.part_index(p) for p in mechanism.parts]
    assert np.array_equal(kept.points, points[:, columns], equal_nan=True)
    assert np.array_equal(kept.used, kept.valid)
    # Undone, the trial is one rigid body: screened again, nothing is found.
    undone = _screening(m, points, mechanism).points
    again = screen_marks(undone, 0, mechanism.parts, tuple(m.marks[k] for k in columns), m.load_cases)
    assert again.runs == [] and again.outliers == []


def test_a_jump_over_frames_is_one_warning_with_its_range_and_size(sweep):
    m, mechanism = sweep.measurement, sweep.mechanism
    s = m.part_index("spindle")
    points = m.points.copy()
    points[40:52, s, 3] += [0.0, 0.0, 6.0]
    points[45, s, 3] = np.nan  # a gap inside the run does not end it
    result = hp.identify(_with(m, points), mechanism, estimator=SWEEP_ESTIMATOR)
    said = _said(result)
    assert len(said) == 1
    assert said[0].startswith(
        "mark '4' of part 'spindle' is wrong in load cases '40' to '51' (11 of 12 load cases), up to 6."
    )
    (run,) = _screening(m, points, mechanism).runs
    assert (run.part, run.first, run.last, run.count, run.swapped_with) == ("spindle", "40", "51", 11, None)
    assert run.max_offset_mm == pytest.approx(6.0, abs=1.0)  # 0.3 mm noise on 4 marks, the largest of 11


def test_a_jump_through_the_reference_frame_leaves_the_mark_out_of_its_bad_frames_only(sweep):
    m, mechanism = sweep.measurement, sweep.mechanism
    s = m.part_index("spindle")
    points = m.points.copy()
    points[:20, s, 3] += [0.0, 6.0, 0.0]  # frame 0 is the reference
    result = hp.identify(_with(m, points), mechanism, estimator=SWEEP_ESTIMATOR)
    said = _said(result)
    assert said[0].startswith("mark '4' of part 'spindle' in the reference load case is ")
    assert said[1].startswith("mark '4' of part 'spindle' is wrong in load cases '0' to '19' (20 load cases)")
    assert len(said) == 2
    screening = _screening(m, points, mechanism)
    (outlier,) = [o for o in screening.outliers if o.load_case == "0"]
    assert outlier.offset_mm == pytest.approx(6.0, abs=1.0)
    k = mechanism.parts.index("spindle")
    left_out = np.flatnonzero(~screening.used[:, k, 3])
    assert list(left_out) == list(range(1, 20))  # the reference marks are the local coordinates
    # ... placed where the part's shape puts it: within a few noise sigma of the true mark.
    placed = screening.points[0, k, 3] - m.points[0, s, 3]
    assert np.linalg.norm(placed) < 4 * TRACKING
    for name in ("ball_front", "ball_rear", "tie_rod_outer"):
        joint = result.joint(name)
        assert np.linalg.norm(joint.location - sweep.truth[name]["location"]) < joint.error_95_mm, name


def test_a_clean_sweep_raises_no_alarm(sweep):
    m, mechanism = sweep.measurement, sweep.mechanism
    screening = _screening(m, m.points, mechanism)
    # 1 500 fits at a false-alarm rate of 1e-6 each: 0.0015 alarms expected.
    assert screening.outliers == [] and screening.inconsistent == [] and screening.runs == []
    assert screening.unchanged


def test_a_good_frame_ends_a_run():
    from hardpoints.screening import case_ranges

    cases = tuple(str(k) for k in range(1, 11))
    assert case_ranges(np.array([2]), cases) == "load case '3'"
    assert case_ranges(np.array([2, 3, 4, 7]), cases) == "load cases '3' to '5', '8' (4 load cases)"
    breaks = np.zeros(10, dtype=bool)  # nothing between them was measured good: one range
    assert case_ranges(np.array([2, 3, 4, 7]), cases, breaks) == "load cases '3' to '8' (4 load cases)"
    many = np.arange(0, 10, 2)
    assert case_ranges(many, cases) == "load cases '1', '3', '5', '7', '9' (5 load cases)"


@pytest.mark.parametrize("rows", [1, 2, 9, 10, 599, 600, 601, 3000])
def test_the_nan_median_is_numpys(rows):
    """``_nan_median`` (one sort) gives ``np.nanmedian(x, axis=0)`` bit for bit, on odd and even
    counts, repeated values, slices with a few, most or all numbers missing (NaN there)."""
    from hardpoints.screening import _nan_median

    rng = np.random.default_rng(rows)
    x = np.round(rng.normal(size=(rows, 2, 7, 3)) * 100.0 + 500.0, 1)  # rounded: ties
    x[rng.random(x.shape[:-1]) < 0.3] = np.nan
    x[:, 0, 0] = np.nan  # a mark never measured
    x[: rows // 2, 1, 1] = np.nan  # a mark measured in half of the load cases
    with pytest.warns(RuntimeWarning):  # numpy warns on the all-NaN slice
        expected = np.nanmedian(x, axis=0)
    np.testing.assert_array_equal(_nan_median(x), expected)
