"""``fit_joint(verdict="profile")``: the verdict from the likelihood along the weakest axis
(``likelihood._verdict``).

The truths: closed-form integrals and quadratics for the rise and the interval; the
Gauss-Newton information at the noise-free truth of the built-in ``mcpherson`` model for the
constrained profile (its cost rises as ``offset^2`` times the information along the axis); the
simulator's truth for the errors of the draws the verdict calls determined. The side-by-side
measurement over 300 draws is ``validation/noise_excess.py --verdicts`` (docs/likelihood.md).
"""

import numpy as np
import pytest

from hardpoints import io, sim
from hardpoints.joints._motions import ML_TYPES, MOTIONS
from hardpoints.likelihood import _estimate, _verdict, fit_joint
from hardpoints.likelihood._solver import solve
from hardpoints.testing import two_part_scene

NOISE = 0.025
INNER = ("tie_rod_inner", "spherical_translational")

#: The normal's two-sided 95% quantile.
Z_95 = 1.959963984540054


@pytest.fixture(scope="module")
def paper():
    """The built-in model in the paper's 9 load cases, noise-free: the rack joint's marks (L, 2, M, 3),
    its true location (reporting frame) and the reference load case."""
    simulation = sim.simulate(io.read_model("mcpherson"), fz=[1000, 4000, 7000], rack=[-40, 0, 40])
    m = simulation.measurement
    truth = next(j for j in simulation.truth.joints if j.name == INNER[0])
    marks = m.points[:, [m.parts.index(p) for p in truth.parts]]
    return marks, np.asarray(truth.location), m.load_cases.index(m.reference)


def _at_estimate(marks, ref):
    """``fit_joint``'s problem and :class:`~hardpoints.likelihood._verdict.Information` at its
    estimate, its reference index among the kept load cases and its ``near``."""
    motion = MOTIONS[INNER[1]]
    points, used, sigma = _estimate._check_marks(marks, None, NOISE, ("S1", "S2"))
    cases, active, shapes, (R_w1, t_w1), (R_1_2, t_1_2), ref_k, start = _estimate._closed_form_start(
        INNER[1], points, used, sigma, ref, ("S1", "S2"), None, None
    )
    problem = _estimate._problem(motion, points, used, sigma, cases, active)
    own = (shapes[0][active[0]], shapes[1][active[1]])
    state = _estimate.initial_state(motion, own, R_w1, t_w1, R_1_2, t_1_2, start, ref_k)
    solution = solve(problem, state, tolerance=0.0)
    near = _estimate._default_near(motion, solution.state, ref_k)
    return problem, _verdict.information_at(problem, solution.state), ref_k, near


def test_the_rise_integrates_a_constant_and_a_linear_information_exactly():
    """``int_0^d 2 (d - x) i(x) dx``: ``i0 d^2`` for a constant, ``i0 d^2 + c d^3 / 3`` for
    ``i0 + c x``, at every offset of an uneven grid, either sign."""
    offsets = -np.array([0.0, 0.5, 1.5, 2.0, 4.0])
    d = np.abs(offsets)
    assert _verdict.integrated_rise(offsets, np.full(5, 3.0)) == pytest.approx(3.0 * d**2, rel=1e-12)
    linear = 3.0 + 0.25 * d
    expected = 3.0 * d**2 + 0.25 * d**3 / 3.0
    assert _verdict.integrated_rise(offsets, linear) == pytest.approx(expected, rel=1e-12)


def test_the_interval_of_a_quadratic_rise_ends_at_1_96_sigma():
    """A rise ``(d / sigma)^2`` reaches the chi-square(1) 95% quantile at ``1.96 sigma`` (the
    interpolation is linear in its square root: exact between any two offsets); one that stays
    below it within the offsets has no end."""
    sigma = 7.0
    offsets = sigma * np.array([0.0, 1.0, 2.0, 3.0, 5.0, 8.0])
    assert _verdict.interval_end(offsets, (offsets / sigma) ** 2) == pytest.approx(Z_95 * sigma, rel=1e-12)
    flat = 0.5 * np.minimum(offsets / sigma, 1.0) ** 2
    assert _verdict.interval_end(offsets, flat) == np.inf


def test_the_profile_at_the_noise_free_truth_rises_as_the_information_along_its_axis(paper):
    """Noise-free marks: the estimate is the truth (cost 0) and, for a small offset ``d`` of the
    location along its weakest axis, the cost with every other unknown re-optimised is
    ``d^2 / (a^T S^-1 a)`` (the Gauss-Newton information of that coordinate, all others free), to
    the third order in ``d``; the offset is held (the location there is ``d`` from the estimate's
    along the axis)."""
    marks, _, ref = paper
    problem, at, ref_k, near = _at_estimate(marks, ref)
    assert at.normal.cost < 1e-12
    name, G = _verdict._weak_gradient(problem, at, ref_k, near)
    C = np.linalg.inv(at.S)
    u, a, step, sigma = _verdict.weak_direction(C, G)
    offsets = sigma * np.array([0.0, 0.02, 0.04])
    points = list(_verdict.profile(problem, at, a, step, offsets))
    rises = np.array([p.cost for p in points[1:]])
    assert rises == pytest.approx((offsets[1:] / sigma) ** 2, rel=0.02)
    start = _estimate._report_params(problem.motion, at.state, ref_k, near)[0].location[0]
    moved = _estimate._report_params(problem.motion, points[-1].state, ref_k, near)[0].location[0]
    assert (moved - start) @ u == pytest.approx(offsets[-1], rel=0.02)


def test_the_verdict_s_information_has_the_profile_s_sigma_along_the_axis_alone(paper):
    """Of a determined draw: the variance along the weak axis ``a . g`` of the verdict's
    information's inverse is its sigma squared, and every direction that ``inv(S - excess)``
    (``inv(S)`` where ``S - excess`` is not positive definite, as in the first draw determined)
    makes uncorrelated with it keeps its variance (the rank-one update of the definition)."""
    marks, _, ref = paper
    rng = np.random.default_rng(4)
    for _ in range(20):
        noisy = marks + rng.normal(0.0, NOISE, marks.shape)
        problem, at, ref_k, near = _at_estimate(noisy, ref)
        verdict = _verdict.profile_verdict(problem, at, ref_k, near)
        if verdict.determined and at.share > _verdict.PROFILE_FLOOR:
            break
    else:
        pytest.fail("no draw of 20 determined")
    corrected = at.S - at.excess
    base = np.linalg.inv(corrected if np.linalg.eigvalsh(corrected)[0] > 0.0 else at.S)
    G = _verdict._weak_gradient(problem, at, ref_k, near)[1]
    a = G.T @ verdict.axis
    updated = np.linalg.inv(verdict.information)
    assert a @ updated @ a == pytest.approx(verdict.sigma**2, rel=1e-8)
    others = rng.normal(size=(5, len(a)))
    others -= np.outer(others @ base @ a / (a @ base @ a), a)  # b^T C a = 0
    for b in others:
        assert b @ updated @ b == pytest.approx(b @ base @ b, rel=1e-8)


def test_the_draws_the_verdict_determines_have_errors_their_sigmas_cover(paper):
    """40 draws at 0.025 mm, the simulator's truth: of the draws ``fit_joint(verdict="profile")``
    calls determined
    (measured over 300: 37%), the error along the weakest axis of the location is within 1.96 of
    its 1-sigma there in at least 80% (measured: 96.4%; 3 misses in 15 have a probability of about
    1.5% at that rate; here 12 of 13) and their RMS ratio is at most 1.25 (measured: 0.80; here
    0.94). The share at the estimate (``verdict="share"``) on the same draws: a larger RMS ratio
    (here 1.27 over 14 draws; measured over 300: 1.40)."""
    marks, truth, ref = paper
    rng = np.random.default_rng(41)
    ratios: dict[str, list[float]] = {"profile": [], "share": []}
    for _ in range(40):
        noisy = marks + rng.normal(0.0, NOISE, marks.shape)
        for verdict in ("profile", "share"):
            fit = fit_joint(INNER[1], noisy, sigma_mm=NOISE, reference=ref, verdict=verdict)
            if not fit.determined:
                assert np.isnan(fit.covariance.matrix).all()
                continue
            values, vectors = np.linalg.eigh(fit.covariance.block("location"))
            along = (fit.params.location[0] - truth) @ vectors[:, -1]
            ratios[verdict].append(along / np.sqrt(values[-1]))
    r = np.array(ratios["profile"])
    assert len(r) >= 8
    assert np.mean(np.abs(r) <= Z_95) >= 0.8, r
    assert np.sqrt(np.mean(r**2)) <= 1.25, r
    assert np.sqrt(np.mean(np.square(ratios["share"]))) > np.sqrt(np.mean(r**2)), ratios


@pytest.mark.parametrize("kind", ML_TYPES)
def test_a_well_seen_joint_s_profile_interval_is_its_curvature_s(kind, monkeypatch):
    """Two parts whose motion excites every joint type (``hardpoints.testing.two_part_scene``, 0.02
    mm): the likelihood is nearly quadratic over the interval and the noise makes almost none of
    the information, so the profile (taken here whatever the share: no floor) closes its 95%
    interval at 1.96 times the curvature's 1-sigma along the weakest axis of the location (of the
    axis, rad, for the prismatic joint): within 1% (measured: 3e-4 or less)."""
    rng = np.random.default_rng(12)
    measurement, _, _ = two_part_scene(kind, rng)
    marks = measurement.points + rng.normal(scale=0.02, size=measurement.points.shape)
    motion = MOTIONS[kind]
    points, used, sigma = _estimate._check_marks(marks, None, 0.02, ("S1", "S2"))
    cases, active, shapes, (R_w1, t_w1), (R_1_2, t_1_2), ref_k, start = _estimate._closed_form_start(
        kind, points, used, sigma, 0, ("S1", "S2"), None, None
    )
    problem = _estimate._problem(motion, points, used, sigma, cases, active)
    own = (shapes[0][active[0]], shapes[1][active[1]])
    state = _estimate.initial_state(motion, own, R_w1, t_w1, R_1_2, t_1_2, start, ref_k)
    solution = solve(problem, state, tolerance=0.0)
    near = _estimate._default_near(motion, solution.state, ref_k)
    at = _verdict.information_at(problem, solution.state)
    assert at.share < 0.05
    monkeypatch.setattr(_verdict, "PROFILE_FLOOR", -1.0)
    verdict = _verdict.profile_verdict(problem, at, ref_k, near)
    name, G = _verdict._weak_gradient(problem, at, ref_k, near)
    assert name == ("axis" if kind == "prismatic" else "location")
    a = G.T @ verdict.axis
    curvature = float(np.sqrt(a @ np.linalg.inv(at.S - at.excess) @ a))
    assert verdict.determined
    assert verdict.sigma == pytest.approx(curvature, rel=0.01), (verdict.sigma, curvature)
