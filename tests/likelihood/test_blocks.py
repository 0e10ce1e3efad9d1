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

from hardpoints.kinematics import fit_poses
from hardpoints.likelihood import IdealJoint, _solver, fit_joint, fit_mechanism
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
