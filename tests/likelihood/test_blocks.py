"""The likelihood's fits block by block of load cases give what one block gives (issue 20).

``free_fits``, ``fit_joint`` and ``fit_mechanism`` build and eliminate their normal equations and
take their noise-made information block by block of load cases (``_solver.CASE_BLOCK``), keeping
a block's equations between the passes of a step only within ``_solver.CACHE_BYTES``. The truth
here is the same fit of the same seeded data in one block: blocks of 2 load cases with nothing kept
(every block evaluated again in each pass) must land on the same estimate, cost, covariance and
noise share to the rounding (each sum over the load cases is taken in another order). The dense
step itself is checked in ``tests/joints/test_likelihood.py`` (``blocked_step`` against the whole
damped system).
"""

import joints_together as jt
import numpy as np
import pytest
from pairwise_start import problem_at_start

from hardpoints.joints._motions import MOTIONS
from hardpoints.kinematics import fit_poses
from hardpoints.likelihood import IdealJoint, _mechanism, _solver, fit_joint, fit_mechanism
from hardpoints.likelihood._free import free_fits
from hardpoints.testing import two_part_scene

SIGMA = 0.02


def _small_blocks(monkeypatch):
    monkeypatch.setattr(_solver, "CASE_BLOCK", 2)
    monkeypatch.setattr(_solver, "CACHE_BYTES", 0)


@pytest.fixture(scope="module")
def paper():
    scene = jt.paper_scene()
    exact = np.einsum("lpij,pmj->lpmi", scene.R, scene.marks) + scene.t[:, :, None]
    return scene, exact + np.random.default_rng(7).normal(0.0, SIGMA, exact.shape)


def test_free_fits_in_blocks_are_those_of_one_block(monkeypatch):
    measurement, _, _ = two_part_scene("spherical", np.random.default_rng(5), n_cases=7)
    points = measurement.points + np.random.default_rng(6).normal(0.0, SIGMA, measurement.points.shape)
    used = np.isfinite(points).all(axis=-1)
    used[3, 1, 2] = False  # a mark left out in one load case
    poses = fit_poses(points[0][None], points)
    one = free_fits(points, used, poses, 0, sigma_mm=SIGMA)
    _small_blocks(monkeypatch)
    blocked = free_fits(points, used, poses, 0, sigma_mm=SIGMA)
    assert one.cost.min() > 1.0  # noisy: a cost of order the observations, not nil
    np.testing.assert_allclose(blocked.cost, one.cost, rtol=1e-12)
    assert blocked.converged.all() and one.converged.all()
    assert blocked.iterations == one.iterations


def test_fit_joint_in_blocks_is_that_of_one_block(monkeypatch, paper):
    scene, marks = paper
    joint = scene.joints[0]
    points = marks[:, list(joint.parts)]
    one = fit_joint(joint.kind, points, sigma_mm=SIGMA, reference=scene.reference, tolerance=0.0)
    _small_blocks(monkeypatch)
    blocked = fit_joint(joint.kind, points, sigma_mm=SIGMA, reference=scene.reference, tolerance=0.0)
    _same(blocked, one)


def test_fit_mechanism_in_blocks_is_that_of_one_block(monkeypatch, paper):
    scene, marks = paper
    joints = [
        IdealJoint(j.name, j.kind, (scene.parts[j.parts[0]], scene.parts[j.parts[1]])) for j in scene.joints
    ]
    options = dict(parts=scene.parts, joints=joints, sigma_mm=SIGMA, reference=scene.reference, tolerance=0.0)
    one = fit_mechanism(marks, **options)
    _small_blocks(monkeypatch)
    blocked = fit_mechanism(marks, **options)
    # the together fit (21 iterations, run to no decrease) ends 1.8e-12 relative apart in its cost
    # with the closed-form start of the moments' line solver (its estimates 1e-10 mm apart): 1e-10
    # is still rounding, a shift of 1e-5 sigma along the cost's curvature (2 x 1e-10 x 239 = 5e-8)
    assert blocked.cost == pytest.approx(one.cost, rel=1e-10)
    for name, joint in one.joints.items():
        _same(blocked.joints[name], joint, cost_rtol=1e-10)


@pytest.mark.parametrize("block, budget", [(None, None), (2, 0), (3, 10**9)])
def test_summed_step_is_block_sums_then_blocked_step(block, budget, monkeypatch):
    """``summed_step``'s one pass over the blocks gives ``block_sums``' sums and ``blocked_step``'s
    step, to the bit (the same products summed in the same order): in one block, in blocks of 2
    with nothing kept (each block evaluated again for the second pass), in blocks of 3 all kept."""
    problem, state = problem_at_start("spherical", n_cases=7, seed=11, sigma=SIGMA)
    _, bases = _solver.evaluate(problem, state)
    blocks = _solver.case_blocks(problem.n_cases, block)
    if budget is not None:
        monkeypatch.setattr(_solver, "CACHE_BYTES", budget)
    for lam in (1e-6, 1e-2):
        sums, (dg, dx, predicted) = _solver.summed_step(
            _solver.block_equations(problem, state, bases), blocks, lam
        )
        equations = _solver.block_equations(problem, state, bases)
        expected = _solver.block_sums(equations, blocks)
        dg_expected, dx_expected, predicted_expected = _solver.blocked_step(equations, blocks, expected, lam)
        assert sums.cost == expected.cost > 1.0  # noisy: a cost of order the observations
        assert np.array_equal(sums.H_gg, expected.H_gg) and np.array_equal(sums.b_g, expected.b_g)
        assert np.array_equal(dg, dg_expected) and np.array_equal(dx, dx_expected)
        assert predicted == predicted_expected > 0.0


def test_sigma_points_in_one_batch_are_those_by_groups_of_parts(monkeypatch, paper):
    """With few load cases every sigma point of the together fit's noise-made information is taken
    in one batch with the rows of every part some point moves; by groups of the parts each point
    moves (one point a batch) the same information, to the rounding (the parts' rows summed in
    another order): the estimate is the same, the noise shares (1 less a ratio of the information
    less its excess to it) to 1e-9, the covariances (its inverse: the rounding times its condition,
    as in :func:`_same`) to 1e-6 of their largest (1e-9 apart on the corner)."""
    scene, marks = paper
    joints = [
        IdealJoint(j.name, j.kind, (scene.parts[j.parts[0]], scene.parts[j.parts[1]])) for j in scene.joints
    ]
    options = dict(
        parts=scene.parts, joints=joints, sigma_mm=SIGMA, reference=scene.reference, verdict="share"
    )
    n = sum(MOTIONS[j.kind].size for j in joints)  # 2 n sigma points per load case
    assert 2 * n * len(marks) <= _mechanism.SIGMA_POINT_CASES  # in one batch by default
    one = fit_mechanism(marks, **options)
    monkeypatch.setattr(_mechanism, "SIGMA_POINT_CASES", 1)
    grouped = fit_mechanism(marks, **options)
    assert grouped.cost == one.cost
    for name, joint in one.joints.items():
        other = grouped.joints[name]
        assert np.array_equal(other.params.location, joint.params.location)
        assert other.noise_share == pytest.approx(joint.noise_share, rel=1e-6, abs=1e-9)
        assert joint.covariance is not None and other.covariance is not None
        scale = np.abs(joint.covariance.matrix).max()
        np.testing.assert_allclose(
            other.covariance.matrix, joint.covariance.matrix, rtol=0, atol=1e-6 * scale
        )


def _same(blocked, one, cost_rtol=1e-12):
    """Two fits of one joint agree: estimate to 1e-9 mm, cost (``cost_rtol``) and covariance to the
    rounding times the information's condition (the covariance inverts it: 1e-6)."""
    assert blocked.cost == pytest.approx(one.cost, rel=cost_rtol)
    np.testing.assert_allclose(blocked.params.location, one.params.location, rtol=0, atol=1e-9)
    if one.params.axis is not None:
        np.testing.assert_allclose(blocked.params.axis, one.params.axis, rtol=0, atol=1e-12)
    assert one.covariance is not None and blocked.covariance is not None
    scale = np.abs(one.covariance.matrix).max()
    np.testing.assert_allclose(blocked.covariance.matrix, one.covariance.matrix, rtol=0, atol=1e-6 * scale)
    assert blocked.noise_share == pytest.approx(one.noise_share, rel=1e-6, abs=1e-9)
    assert blocked.determined == one.determined
