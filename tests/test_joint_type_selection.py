"""The joint type from the data (hardpoints.selection): each candidate fitted by maximum likelihood,
the simplest one the data do not reject, "cannot tell" where the motion cannot.

The truths are exact constructions (hardpoints.testing) and the simulator's double wishbone. The
rates are binomial counts, each asserted against what the rule promises, with the margin derived
here (:func:`_binomial_floor`): a true type that the motion tells is rejected only by a false
alarm of one of its tests (its model test, and one nested test per more general candidate, each at
``TYPE_FALSE_ALARM``), so over ``n`` draws it is chosen at least ``n (1 - alpha)`` times in
expectation, ``alpha`` the sum of those levels (Bonferroni), and a count below that by more than 4
binomial sigmas ``sqrt(n alpha (1 - alpha))`` has a probability under 1e-4 (one-sided normal tail,
3.2e-5). ``python validation/joint_type_rates.py`` prints the whole confusion table over 200 draws
per case (docs/design.md quotes it; about an hour of one core, so CI does not re-run it).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import hardpoints as hp
from hardpoints.errors import IdentificationError, MechanismError
from hardpoints.io import read_model
from hardpoints.joints import AUTO_TYPES, JOINT_TYPES, JointContext, Params
from hardpoints.kinematics import fit_poses, relative_motion
from hardpoints.likelihood import fit_joint
from hardpoints.mechanism import JointSpec, Mechanism
from hardpoints.selection import TYPE_FALSE_ALARM, PairMarks, check_candidates, select_joint_type
from hardpoints.sim import simulate
from hardpoints.testing import ball_turned_in_a_plane, two_part_scene

NOISE = 0.02
DRAWS = 200

#: The six ideal types, simplest first.
SIX = ("revolute", "prismatic", "cylindrical", "universal", "spherical", "spherical_translational")

#: Draws per true type among the six candidates (about 1 s each on one core: the bootstrap).
SIX_DRAWS = 20


def _budget(kind: str, candidates: tuple[str, ...]) -> float:
    """``alpha``: the sum of the levels of the tests that can reject a true ``kind``."""
    general = [g for g in candidates if JOINT_TYPES[kind].undefined_inside(g) is not None]
    return TYPE_FALSE_ALARM * (1 + len(general))


def _binomial_floor(n: int, alpha: float, z: float = 4.0) -> float:
    """The fewest successes of ``n`` draws at success rate ``1 - alpha`` within ``z`` sigmas."""
    return n * (1 - alpha) - z * math.sqrt(n * alpha * (1 - alpha))


def _pair(measurement):
    """The PairMarks of the scene's two parts, the relative rotations and their noise."""
    points = measurement.points
    used = np.isfinite(points).all(axis=-1)
    fit = fit_poses(points[0][None], points, used)
    R_1_2, _ = relative_motion(
        fit.R_world_part[:, 0], fit.t_world_part[:, 0], fit.R_world_part[:, 1], fit.t_world_part[:, 1]
    )
    context = JointContext(
        ("s1", "s2"), points[0].reshape(-1, 3).mean(axis=0), NOISE, points[0, 0], points[0, 1]
    )
    data = PairMarks(points, used, NOISE, 0, "given", ("s1", "s2"), poses=fit)
    return data, R_1_2, context.rotation_noise_rad


def _chosen(kind: str, candidates: tuple[str, ...], rng: np.random.Generator) -> str:
    measurement, _, _ = two_part_scene(kind, rng, noise_mm=NOISE)
    data, R_1_2, noise_rad = _pair(measurement)
    selection, _ = select_joint_type(
        check_candidates(candidates, "joint"), data, R_1_2, 0, noise_rad, rng=rng
    )
    return selection.chosen


def _binomial_lower(n: int, p: float, z: float = 3.0) -> float:
    return n * p - z * math.sqrt(n * p * (1 - p))


@pytest.mark.parametrize(
    ("kind", "candidates"),
    [
        ("revolute", ("revolute", "cylindrical")),
        ("cylindrical", ("revolute", "cylindrical")),
        ("universal", ("revolute", "universal", "spherical")),
        ("spherical", ("universal", "spherical")),
    ],
)
def test_each_true_type_moved_through_its_freedoms_is_chosen_in_95_percent_of_200_draws(kind, candidates):
    # the candidates next to it in the nesting, whose tests are regular or decided by the model test
    # (no bootstrap): alpha = 0.02 for each (its model test, and the one candidate that includes it),
    # a 4-sigma floor of 188 of 200, under the 95% (190), which is what is asserted
    rng = np.random.default_rng(21)
    chosen = [_chosen(kind, candidates, rng) for _ in range(DRAWS)]
    floor = max(_binomial_floor(DRAWS, _budget(kind, candidates)), 0.95 * DRAWS)
    assert chosen.count(kind) >= floor, {k: chosen.count(k) for k in set(chosen)}


@pytest.mark.parametrize("kind", SIX)
def test_each_true_type_among_the_six_candidates_is_chosen_within_its_false_alarm_budget(kind):
    # every ideal type a candidate, the bootstrap included (a hinge inside a universal, a spherical,
    # a sphere-on-line). alpha: 0.05 for a revolute (4 more general candidates), 0.02 for
    # cylindrical (sphere-on-line) and spherical, 0.03 for prismatic (cylindrical, sphere-on-line)
    # and universal, 0.01 for the sphere-on-line; at 20 draws the 4-sigma floors are 15.1, 17.1, 16.4
    # and 18.0 of 20
    rng = np.random.default_rng(2100 + SIX.index(kind))
    candidates = check_candidates(SIX, "joint")
    chosen = [_chosen(kind, candidates, rng) for _ in range(SIX_DRAWS)]
    counts = {k: chosen.count(k) for k in set(chosen)}
    assert chosen.count(kind) >= _binomial_floor(SIX_DRAWS, _budget(kind, candidates)), counts
    # a false alarm reports a more general type, one that can make the motion; never one that cannot
    # (turns of 10 degrees and slides of 40 mm are hundreds of noise sigmas from any other motion).
    # "More general" is transitive: a prismatic's false alarm that leaves the cylindrical accepted,
    # whose turn the slide does not show, is reported as the sphere-on-line that includes it
    assert all(_can_make(c, kind) for c in chosen), counts


def _can_make(general: str, kind: str) -> bool:
    """Whether ``general`` includes every motion of ``kind``: itself, or through a chain of
    :attr:`~hardpoints.joints.JointType.inside`."""
    return general == kind or any(_can_make(general, g) for g, _ in JOINT_TYPES[kind].inside)


def test_the_nested_test_of_a_hinge_inside_a_sliding_hinge_raises_false_alarms_at_its_level():
    # revolute inside cylindrical is regular: T = cost_revolute - cost_cylindrical ~ chi2(L - 1) on a true
    # hinge; at a 10% level, 200 draws give 20 alarms, within the binomial 3-sigma band [7, 33]
    rng = np.random.default_rng(5)
    alarms = 0
    level = 0.1
    for _ in range(DRAWS):
        measurement, _, _ = two_part_scene("revolute", rng, noise_mm=NOISE)
        data, R_1_2, noise_rad = _pair(measurement)
        selection, fits = select_joint_type(
            ("revolute", "cylindrical"), data, R_1_2, 0, noise_rad, rng=rng, false_alarm=level
        )
        alarms += selection.chosen != "revolute"
    assert (
        _binomial_lower(DRAWS, level) <= alarms <= DRAWS * level + 3 * math.sqrt(DRAWS * level * (1 - level))
    )


def _auto(measurement, candidates="auto", **options):
    mechanism = Mechanism("scene", (JointSpec("joint", candidates, ("s1", "s2")),))
    return hp.identify(measurement, mechanism, noise_mm=NOISE, uncertainty="none", **options).joints[0]


def test_a_hinge_fitted_among_revolute_universal_and_spherical_is_a_revolute():
    rng = np.random.default_rng(3)
    for _ in range(3):
        measurement, _, truth = two_part_scene("revolute", rng, noise_mm=NOISE)
        joint = _auto(measurement, ["revolute", "universal", "spherical"], estimator="maximum_likelihood")
        assert joint.type == "revolute"
        selection = joint.type_selection
        assert [c.type for c in selection.candidates] == ["revolute", "universal", "spherical"]
        assert selection.cannot_tell is None
        assert abs(abs(joint.axis @ truth["axis"]) - 1.0) < 1e-5
        # the general types fit a hinge at least as well: none rejected, none chosen
        assert not any(c.rejected for c in selection.candidates)
        assert all(
            c.log_likelihood >= selection.candidates[0].log_likelihood - 1e-6 for c in selection.candidates
        )


@pytest.mark.parametrize("candidates", ["auto", list(SIX)])
def test_a_ball_turned_in_two_freedoms_is_reported_spherical_with_the_motion_that_would_tell(candidates):
    # among the six, a sphere-on-line includes a universal's motions too; but the marks' translations
    # tell that the ball does not slide: the note reports the least general type that resolves the
    # turns the motion lacks, the spherical
    rng = np.random.default_rng(8)
    for _ in range(3):
        measurement, centre, missing = ball_turned_in_a_plane(rng, noise_mm=NOISE)
        joint = _auto(measurement, candidates, estimator="maximum_likelihood")
        selection = joint.type_selection
        assert joint.type == "spherical"
        assert selection.rotation_directions == 2
        by_type = {c.type: c for c in selection.candidates}
        assert by_type["revolute"].rejected  # two freedoms: no hinge
        if not by_type["universal"].rejected:  # a universal fits as well: the motion cannot tell
            assert selection.cannot_tell is not None and "cannot tell a universal from a spherical" in (
                selection.cannot_tell
            )
            # the load case that would tell: a turn about the direction the rotations lack
            shown = np.array(
                [float(v) for v in selection.cannot_tell.split("about [")[1].split("]")[0].split(",")]
            )
            assert abs(abs(shown @ missing) - 1.0) < 0.01
        # turns of 1 degree fix the centre to a few mm only (the joint's 1-sigma, not computed here)
        assert np.linalg.norm(joint.location - centre) < 10.0


def _log_chi2_tail(x: float, k: int) -> float:
    """log P(chi2(k) > x): scipy's, or where it underflows (x >> k), the asymptotic series of the
    upper incomplete gamma function, log Gamma(a, z) = (a - 1) log z - z + log(1 + (a - 1) / z +
    (a - 1)(a - 2) / z^2 + ...), less log Gamma(a), a = k / 2, z = x / 2."""
    from scipy.stats import chi2

    value = float(chi2.logsf(x, k))
    if math.isfinite(value):
        return value
    a, z = k / 2, x / 2
    series, term = 1.0, 1.0
    for i in range(1, 30):
        term *= (a - i) / z
        series += term
    return (a - 1) * math.log(z) - z + math.log(series) - math.lgamma(a)


def test_a_sliding_ball_among_the_four_auto_types_is_told_that_every_candidate_is_rejected():
    # a sphere-on-line is no auto candidate: every candidate is rejected by its model test, whose
    # p-values underflow to 0; the choice is then the least misfit, checked here with the log of
    # the chi-square tail (independent of the selection's own normal approximation)
    rng = np.random.default_rng(13)
    for _ in range(3):
        measurement, _, _ = two_part_scene("spherical_translational", rng, noise_mm=NOISE)
        joint = _auto(measurement, estimator="maximum_likelihood")
        selection, test = joint.type_selection, joint.model_test
        assert all(c.rejected for c in selection.candidates)
        chosen = next(c for c in selection.candidates if c.type == selection.chosen)
        assert "every candidate is rejected" in chosen.decision
        assert any("every candidate is rejected" in note for note in joint.notes)
        # with the noise given, each model test is cost - cost_free on dof - dof_free: both common
        cost_free = chosen.cost - test.statistic
        log_tails = {
            c.type: _log_chi2_tail(c.cost - cost_free, c.dof - test.dof_free) for c in selection.candidates
        }
        assert selection.chosen == max(log_tails, key=log_tails.get), log_tails


@pytest.mark.parametrize(
    ("kind", "still", "candidates"),
    [
        ("revolute", {"max_angle_deg": 0.0}, "auto"),
        ("revolute", {"max_angle_deg": 0.0}, list(SIX)),
        ("prismatic", {"max_travel_mm": 0.0}, list(SIX)),
    ],
)
def test_parts_that_do_not_move_relative_to_each_other_are_reported_with_a_message(kind, still, candidates):
    # parts fixed to each other (a joint moved by 0): every candidate fits a motion that is not
    # there; the note says that they do not move relative to each other, that no type can be told and
    # what would tell, and the type reported is the most general one accepted (before, a prismatic
    # was reported among the six with no note: a slide of 0 is a prismatic's motion)
    rng = np.random.default_rng(17)
    measurement, _, _ = two_part_scene(kind, rng, noise_mm=NOISE, **still)
    joint = _auto(measurement, candidates, estimator="maximum_likelihood")
    selection = joint.type_selection
    assert selection.rotation_directions == 0
    assert not any(c.rejected for c in selection.candidates)
    assert joint.type == selection.candidates[-1].type  # the most general: the candidates simplest first
    note = selection.cannot_tell
    assert note is not None and "'s1' and 's2' do not move relative to each other beyond the noise" in note
    assert "no joint type can be told" in note and "would tell" in note
    assert any("do not move relative to each other" in n for n in joint.notes)


def test_a_slide_is_told_from_parts_that_do_not_move():
    # the same prismatic construction, slid by up to 40 mm (2 000 noise sigmas): prismatic, no note
    rng = np.random.default_rng(17)
    for _ in range(3):
        measurement, _, _ = two_part_scene("prismatic", rng, noise_mm=NOISE)
        joint = _auto(measurement, list(SIX), estimator="maximum_likelihood")
        assert joint.type == "prismatic" and joint.type_selection.cannot_tell is None


def test_too_few_load_cases_for_any_candidate_is_a_clear_error():
    rng = np.random.default_rng(19)
    measurement, _, _ = two_part_scene("revolute", rng, noise_mm=NOISE, n_cases=2)
    with pytest.raises(
        IdentificationError, match=r"joint 'joint': .* in 2 load cases .* at least 3 are needed"
    ):
        _auto(measurement, list(SIX), estimator="maximum_likelihood")


def test_the_double_wishbone_pivots_come_out_revolute():
    model = read_model("double-wishbone")
    simulation = simulate(model, fz=[1000, 4000, 7000], rack=[-30, 0, 30], noise_mm=NOISE, seed=4)
    pivots = [j for j in simulation.mechanism.joints if j.name.endswith("pivot")]
    assert len(pivots) == 2
    joints = tuple(JointSpec(j.name, "auto", j.parts, j.guess) for j in pivots)
    result = hp.identify(simulation.measurement, Mechanism("dw", joints), noise_mm=NOISE, uncertainty="none")
    for joint in result.joints:
        assert joint.type == "revolute", joint.notes
        assert joint.type_selection.cannot_tell is None


@pytest.mark.parametrize(
    ("candidates", "message"),
    [
        (
            ["revolute", "elastic"],
            r"joint 'knee': 'elastic' cannot be a candidate.*give type = 'elastic' itself",
        ),
        (["revolute", "strut"], r"joint 'knee': 'strut' cannot be a candidate"),
        (["revolute", "hinge"], r"joint 'knee': unknown candidate joint type 'hinge'; the candidates are"),
        (["revolute"], r'joint \'knee\': .*at least two; for one type write type = "revolute"'),
        (["revolute", "revolute"], r"joint 'knee': candidate 'revolute' is listed twice"),
        ([], r"joint 'knee': the list of candidate types is empty"),
    ],
)
def test_a_bad_candidate_list_is_refused_naming_the_joint(candidates, message):
    with pytest.raises(MechanismError, match=message):
        JointSpec("knee", candidates, ("femur", "tibia"))


def test_a_mechanism_file_carries_auto_and_candidates_and_writes_them_back(tmp_path):
    text = (
        'name = "knee"\n[[joints]]\nname = "a"\ntype = "auto"\nparts = ["femur", "tibia"]\n'
        '[[joints]]\nname = "b"\ntype = ["universal", "revolute"]\nparts = ["femur", "patella"]\n'
    )
    path = tmp_path / "knee.toml"
    path.write_text(text)
    mechanism = hp.read_mechanism(path)
    assert mechanism.joints[0].candidates == AUTO_TYPES
    assert mechanism.joints[1].candidates == ("revolute", "universal")  # simplest first
    again = Mechanism.from_dict(__import__("tomllib").loads(mechanism.to_toml()))
    assert [j.candidates for j in again.joints] == [j.candidates for j in mechanism.joints]


def test_the_choice_is_in_the_json_the_table_and_the_cli(tmp_path):
    from click.testing import CliRunner

    from hardpoints.cli import app
    from hardpoints.io import read_result, write_measurement_csv

    rng = np.random.default_rng(2)
    measurement, _, _ = two_part_scene("universal", rng, noise_mm=NOISE)
    write_measurement_csv(measurement, tmp_path / "marks.csv")
    (tmp_path / "m.toml").write_text(
        'name = "u"\n[[joints]]\nname = "joint"\n'
        'type = ["revolute", "universal", "spherical"]\nparts = ["s1", "s2"]\n'
    )
    out = CliRunner().invoke(
        app,
        ["identify", str(tmp_path / "marks.csv"), "--mechanism", str(tmp_path / "m.toml"),
         "--noise-mm", "0.02", "--output", str(tmp_path / "r.json")],
    )  # fmt: skip
    assert out.exit_code == 0, out.output
    assert "universal (from the data)" in out.output
    assert "type universal chosen from the data" in out.output
    selection = read_result(tmp_path / "r.json").joints[0].type_selection
    assert selection.chosen == "universal"
    assert [c.type for c in selection.candidates] == ["revolute", "universal", "spherical"]
    assert selection.candidates[0].rejected and not selection.candidates[1].rejected
    # the residual of the universal's fit is that of the mark noise: 0.02 mm per coordinate, the rms
    # distance of a mark from its fitted place sqrt(3) times less a share of the fitted freedoms
    assert 0.5 * NOISE < selection.candidates[1].rms_residual_mm < math.sqrt(3) * NOISE


def _full_monte_carlo_rejects(statistics: np.ndarray, T: float, alpha: float) -> bool:
    """The doubled sequential p-value over every one of ``statistics`` (the draws never stopped
    early): 2 / d at the first draw d that reaches ``T``, else 2 / (n + 1); rejected below ``alpha``."""
    reached = np.flatnonzero(statistics >= T)
    p = 2.0 / (reached[0] + 1) if len(reached) else 2.0 / (len(statistics) + 1)
    return bool(p < alpha)


@pytest.mark.parametrize("alpha", [TYPE_FALSE_ALARM, 0.05, 0.1])
def test_the_bootstrap_stops_once_no_later_draw_can_change_its_decision(alpha):
    # on sequences of statistics whose first exceedance falls anywhere (none, in the first 200, at
    # draws 201 to 249 which the test no longer draws), the decision is that of all 249 draws
    from hardpoints.selection import BOOTSTRAP_DRAWS, _sequential_p

    rng = np.random.default_rng(31)
    needed = math.floor(2.0 / alpha)  # none of these reaching T rejects: 2 / (needed + 1) < alpha
    for first in [None, 1, 2, needed - 1, needed, needed + 1, BOOTSTRAP_DRAWS, *rng.integers(1, 250, 40)]:
        statistics = rng.uniform(0.0, 1.0, BOOTSTRAP_DRAWS)
        if first is not None:
            statistics[first - 1] = 2.0
        drawn = iter(statistics)
        counted = []

        def draw(drawn=drawn, counted=counted):
            counted.append(1)
            return next(drawn)

        p, how = _sequential_p(draw, 1.5, alpha, BOOTSTRAP_DRAWS)
        assert (p < alpha) == _full_monte_carlo_rejects(statistics, 1.5, alpha), (first, p, how)
        assert len(counted) == min(needed, first or needed), (first, len(counted))


def test_the_bootstraps_statistic_on_a_regular_pair_follows_its_chi_square():
    # revolute inside cylindrical is regular: on data simulated from the hinge's fit, the refitted
    # statistic is chi2(k), k = L - 1 (the sliding hinge's one slide per load case but the
    # reference's); 80 draws of it are compared with that law by Kolmogorov-Smirnov. A simulated
    # noise 1.5x too small (or too large) scales them by 1 / 2.25 (or 2.25): a KS distance of about
    # 0.6 from chi2(8), p under 1e-15 at 80 draws, where the test fails below 1e-3
    from scipy.stats import chi2, kstest

    from hardpoints.selection import _bootstrap_statistic, _Candidate

    rng = np.random.default_rng(41)
    measurement, _, _ = two_part_scene("revolute", rng, noise_mm=NOISE)
    data, _, _ = _pair(measurement)
    simple, general = (_Candidate(kind, data.fit(kind)) for kind in ("revolute", "cylindrical"))
    k = simple.fit.dof - general.fit.dof
    assert k == 8
    statistics = [_bootstrap_statistic(simple, general, data, rng) for _ in range(80)]
    assert kstest(statistics, chi2(k).cdf).pvalue > 1e-3, np.mean(statistics)


def test_a_bootstrap_refit_has_the_cost_of_a_full_fit_without_the_free_fits_or_the_noise_information():
    rng = np.random.default_rng(43)
    measurement, _, _ = two_part_scene("universal", rng, noise_mm=NOISE)
    data, _, _ = _pair(measurement)
    full = data.fit("universal")
    points = measurement.points + rng.normal(size=measurement.points.shape) * NOISE
    again = data.fit("universal", points=points, start=full.params)
    reference = hp.likelihood.fit_joint(
        "universal", points, sigma_mm=NOISE, start=full.params, covariances=False
    )
    assert again.cost == pytest.approx(reference.cost, rel=1e-12)
    assert math.isnan(again.noise_share) and not math.isnan(reference.noise_share)
    # the noise given, the statistic does not scale by the free fits: not fitted
    assert math.isnan(again.model_test.cost_free) and reference.model_test.cost_free > 0


def test_a_hinge_that_the_motion_tells_leaves_the_more_general_candidates_tests_unrun():
    # the choice is the accepted type with the fewest freedoms: once the hinge is accepted and its
    # motion spans its one direction, no test of a universal, a ball or a sphere-on-line can change
    # it, so their bootstraps are not run; their records say so and keep their model tests' p-values
    rng = np.random.default_rng(23)
    for _ in range(3):
        measurement, _, _ = two_part_scene("revolute", rng, noise_mm=NOISE)
        joint = _auto(measurement, list(SIX), estimator="maximum_likelihood")
        selection = joint.type_selection
        assert joint.type == "revolute" and selection.cannot_tell is None
        for c in selection.candidates[2:]:  # cylindrical onwards: 2 freedoms or more
            if not c.rejected:
                assert "tests against more general types not run" in c.decision, c.decision
                assert "bootstrap" not in c.decision


def test_a_slide_is_a_sphere_on_line_whose_sphere_does_not_turn_at_any_centre():
    # prismatic inside spherical_translational, 3 parameters undefined: started from any centre
    # (here 3 centres spanning space, hundreds of mm apart) and the slide's direction, the
    # sphere-on-line fits the noise-free marks of a slide exactly and stays there: every point of
    # S2 slides along a line of S1 when S2 does not turn, so its centre is undefined in 3 dimensions
    rng = np.random.default_rng(23)
    measurement, _, truth = two_part_scene("prismatic", rng)
    points = measurement.points
    axis = np.asarray(truth["axis"])[None]
    assert JOINT_TYPES["prismatic"].undefined_inside("spherical_translational") == 3
    centres = np.array([[0.0, 0.0, 0.0], [250.0, -120.0, 40.0], [-60.0, 300.0, -200.0]])
    for centre in centres:
        start = Params(centre[None], axis=axis)
        fit = fit_joint("spherical_translational", points, sigma_mm=NOISE, start=start, covariances=False)
        assert fit.cost < 1e-12
        along = float(np.dot(fit.params.location[0] - centre, truth["axis"]))
        assert np.linalg.norm(fit.params.location[0] - centre - along * truth["axis"]) < 1e-6


def test_a_sphere_on_line_turned_a_little_tests_the_slide_against_it():
    # with the relation the slide's p-value is also that of its nested test against the
    # sphere-on-line (3 parameters undefined: bracketed, then a parametric bootstrap), which tests
    # turns of up to 0.03 degrees (a few rotation-noise sigmas) over fewer degrees of freedom than
    # the model test against the free rigid fits: it lowers the slide's p-value below its model
    # test's in most draws (9 of 10 with this seed; without the relation it never runs). It rejects
    # the slide only where the model test does too, in these draws: the bootstrap's doubled p-value
    # of a supremum over an undefined centre is not more powerful than that
    rng = np.random.default_rng(11)
    candidates = check_candidates(("prismatic", "spherical_translational"), "joint")
    lowered = 0
    for _ in range(10):
        measurement, _, _ = two_part_scene("spherical_translational", rng, noise_mm=NOISE, max_angle_deg=0.03)
        data, R_1_2, noise_rad = _pair(measurement)
        selection, fits = select_joint_type(candidates, data, R_1_2, 0, noise_rad, rng=rng)
        slide = next(c for c in selection.candidates if c.type == "prismatic")
        lowered += slide.p_value < fits["prismatic"].model_test.p_value
    assert lowered >= 7
