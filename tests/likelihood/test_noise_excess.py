"""The maximum likelihood's covariance less the noise-made excess of its information (issue 18).

``fit_joint`` inverts ``S - E``: the information at its estimate less the excess that the noise of
the per-load-case unknowns makes (``_solver.noise_information``), the information at the truth
estimated. The truths: the information at the true state (noise-free marks of the built-in
``mcpherson`` model, whose rack joint across the rack is seen mostly through that noise) and its
Cramer-Rao bound; the error of each fit against the simulator's truth. The measured coverage over
hundreds of draws is ``validation/noise_excess.py``'s (docs/likelihood.md).
"""

import numpy as np
import pytest

from hardpoints import io, sim
from hardpoints.joints import Params
from hardpoints.joints._motions import MOTIONS
from hardpoints.kinematics import fit_poses
from hardpoints.likelihood import NOISE_SHARE, _estimate, _model, _solver, cramer_rao_bound, fit_joint

NOISE = 0.025
INNER = ("tie_rod_inner", "spherical_translational")

#: chi-square(3) 95% quantile: the 95% ellipsoid.
CHI2_3_95 = 7.814727903251178


@pytest.fixture(scope="module")
def paper():
    """The built-in model in the paper's 9 load cases, noise-free: the rack joint's marks (L, 2, M, 3),
    its truth (reporting frame) and the reference load case."""
    simulation = sim.simulate(io.read_model("mcpherson"), fz=[1000, 4000, 7000], rack=[-40, 0, 40])
    m = simulation.measurement
    truth = next(j for j in simulation.truth.joints if j.name == INNER[0])
    marks = m.points[:, [m.parts.index(p) for p in truth.parts]]
    return marks, truth, m.load_cases.index(m.reference)


def _true_state(marks, truth, ref):
    """The likelihood's problem and state at the truth: shapes the reference marks, poses fitted to
    the noise-free marks (exact), the joint the simulator's (as ``cramer_rao_bound`` builds them)."""
    motion = MOTIONS[INNER[1]]
    fit = fit_poses(marks[ref][None], marks, np.ones(marks.shape[:3], dtype=bool))
    (R1, R2), (t1, t2) = np.moveaxis(fit.R_world_part, 1, 0), np.moveaxis(fit.t_world_part, 1, 0)
    R_1_2 = np.swapaxes(R1, 1, 2) @ R2
    t_1_2 = np.einsum("lji,lj->li", R1, t2 - t1)
    params = Params(np.asarray(truth.location)[None], axis=np.asarray(truth.axis)[None])
    state = _estimate.initial_state(motion, (marks[ref, 0], marks[ref, 1]), R1, t1, R_1_2, t_1_2, params, ref)
    L, _, M, _ = marks.shape
    used = np.ones((L, 2, M), dtype=bool)
    sigma = np.full(marks.shape, NOISE)
    problem = _estimate._problem(motion, marks, used, sigma, np.ones(L, dtype=bool), used.any(axis=0))
    return problem, _model.in_part_frames(state)


def test_the_information_less_its_excess_is_on_average_the_information_at_the_truth(paper):
    """At the true state, each load case's unknowns moved by their noise (``n_l ~ N(0, H_ll^-1)``,
    antithetic pairs): the mean of ``S(x + n)`` is ``S(x)`` plus the excess (the rack joint's is
    larger than its information at the truth along the rack's normal), and the mean of
    ``S(x + n) - E(x + n)`` is ``S(x)`` itself, the excess evaluated at each noisy state (the
    dependence on those unknowns is quadratic: the sigma points' mean is exact). In the trace
    against ``S(x)`` and along the direction of the largest excess, within 4 standard errors; the
    uncorrected mean is more than 10 standard errors off (the test has power)."""
    problem, state = _true_state(*paper)
    neq, bases = _solver.evaluate(problem, state)
    S = _solver.reduced_information(neq)[0]
    S_inv = np.linalg.inv(S)
    E = _solver.noise_information(problem, state, bases, neq, S)
    values, vectors = np.linalg.eig(S_inv @ E)
    u = np.real(vectors[:, np.argmax(np.real(values))])
    assert np.max(np.real(values)) > 1.0  # more excess than information there: a hard case
    chol = np.linalg.cholesky(np.linalg.inv(neq.H_ll))
    rng = np.random.default_rng(18)

    def at(dx):
        moved = _model.retract(problem.motion, state, bases, np.zeros(len(S)), dx)
        moved_neq = _solver.normal_equations(*_model.jacobians(problem, moved, bases))
        S_moved = _solver.reduced_information(moved_neq)[0]
        return S_moved, _solver.noise_information(problem, moved, bases, moved_neq, S_moved)

    plain, corrected = [], []
    for _ in range(200):
        n = (chol @ rng.normal(size=chol.shape[:2])[..., None])[..., 0]
        (S_up, E_up), (S_down, E_down) = at(n), at(-n)
        mean = 0.5 * (S_up + S_down)
        mean_corrected = 0.5 * (S_up - E_up + S_down - E_down)
        plain.append([np.trace(S_inv @ mean) - len(S), u @ mean @ u / (u @ S @ u) - 1])
        corrected.append(
            [np.trace(S_inv @ mean_corrected) - len(S), u @ mean_corrected @ u / (u @ S @ u) - 1]
        )
    for samples, should_be_zero in ((np.array(corrected), True), (np.array(plain), False)):
        mean, stderr = samples.mean(axis=0), samples.std(axis=0, ddof=1) / np.sqrt(len(samples))
        if should_be_zero:
            assert np.all(np.abs(mean) <= 4 * stderr), (mean, stderr)
        else:
            assert np.all(np.abs(mean) > 10 * stderr), (mean, stderr)


def test_the_rack_joint_s_corrected_regions_cover_its_truth_over_draws(paper):
    """The share's verdict (``verdict="share"``, whose covariance is ``inv(S - E)`` itself; the
    profile's, the default, is ``test_verdict.py``'s). 30 draws at 0.025 mm: of the draws the fit
    calls determined (about half: the noise share
    scatters from draw to draw about its threshold), the truth lies in the 95% ellipsoid of at
    least 80% (measured over 300 draws: 96.6%; 3 misses or more in 15 such draws have a probability
    of 1.3% at that rate, 5 in 25 of 0.5%). The inverse information at the estimate (today's
    ``noise_correction=False``) holds it in 81% of the draws whose share is under one half
    (``validation/noise_excess.py``)."""
    marks, truth, ref = paper
    rng = np.random.default_rng(40)
    inside, determined = 0, 0
    for _ in range(30):
        noisy = marks + rng.normal(0.0, NOISE, marks.shape)
        fit = fit_joint(INNER[1], noisy, sigma_mm=NOISE, reference=ref, verdict="share")
        if not fit.determined:
            assert fit.noise_share > NOISE_SHARE and np.isnan(fit.covariance.matrix).all()
            continue
        e = fit.params.location[0] - truth.location
        determined += 1
        inside += e @ np.linalg.solve(fit.covariance.block("location"), e) <= CHI2_3_95
    assert determined >= 8
    assert inside >= 0.8 * determined, (inside, determined)


@pytest.mark.parametrize("seed", [3, 5, 6])
def test_a_determined_rack_joint_s_sigma_is_near_its_bound_at_the_truth(paper, seed):
    """The draws of ``hardpoints simulate mcpherson --seed 3, 5, 6`` that the share's verdict
    (``verdict="share"``: ``inv(S - E)``) determines: its
    largest 1-sigma within a factor 2 of the Cramer-Rao bound's at the truth (18.4 mm; the
    estimate's RMSE over 300 draws is 1.2 times it). More than a fifth of its information was the
    noise's and was subtracted: the sigma is larger than the uncorrected one's."""
    marks, truth, ref = paper
    m = sim.simulate(
        io.read_model("mcpherson"), fz=[1000, 4000, 7000], rack=[-40, 0, 40], noise_mm=NOISE, seed=seed
    ).measurement
    noisy = m.points[:, [m.parts.index(p) for p in truth.parts]]
    fit = fit_joint(INNER[1], noisy, sigma_mm=NOISE, reference=ref, verdict="share")
    plain = fit_joint(INNER[1], noisy, sigma_mm=NOISE, reference=ref, noise_correction=False)
    bound = _bound_at_truth(marks, truth, ref)
    largest = np.sqrt(np.linalg.eigvalsh(fit.covariance.block("location"))[-1])
    assert fit.determined and 0.2 < fit.noise_share <= NOISE_SHARE
    assert 0.5 * bound < largest < 2.0 * bound, (largest, bound)
    assert largest > np.sqrt(np.linalg.eigvalsh(plain.covariance.block("location"))[-1])


def _bound_at_truth(marks, truth, ref) -> float:
    """The largest 1-sigma (mm) of the rack joint's Cramer-Rao bound at the simulator's truth."""
    fit = fit_poses(marks[ref][None], marks, np.ones(marks.shape[:3], dtype=bool))
    (R1, R2), (t1, t2) = np.moveaxis(fit.R_world_part, 1, 0), np.moveaxis(fit.t_world_part, 1, 0)
    R_1_2 = np.swapaxes(R1, 1, 2) @ R2
    t_1_2 = np.einsum("lji,lj->li", R1, t2 - t1)
    params = Params(np.asarray(truth.location)[None], axis=np.asarray(truth.axis)[None])
    bound = cramer_rao_bound(
        INNER[1], marks[ref], R1, t1, R_1_2, t_1_2, params, sigma_mm=NOISE, reference=ref
    )
    return float(np.sqrt(np.linalg.eigvalsh(bound.covariance.block("location"))[-1]))


def test_where_the_noise_makes_no_information_nothing_changes(paper):
    """The outer tie-rod ball (a spherical joint the swing determines: a noise share near 0) has the
    same covariance corrected or not, to the share's order."""
    simulation = sim.simulate(
        io.read_model("mcpherson"), fz=[1000, 4000, 7000], rack=[-40, 0, 40], noise_mm=NOISE, seed=1
    )
    m = simulation.measurement
    marks = m.points[:, [m.parts.index("spindle"), m.parts.index("steering_rod")]]
    ref = paper[2]
    fit = fit_joint("spherical", marks, sigma_mm=NOISE, reference=ref)
    plain = fit_joint("spherical", marks, sigma_mm=NOISE, reference=ref, noise_correction=False)
    assert fit.determined and fit.noise_share < 1e-3
    scale = np.abs(plain.covariance.matrix).max()
    assert np.abs(fit.covariance.matrix - plain.covariance.matrix).max() <= 2 * fit.noise_share * scale
