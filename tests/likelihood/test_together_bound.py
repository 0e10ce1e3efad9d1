"""hardpoints.likelihood.MechanismInformation: the bound of a tree of ideal joints solved together,
per load case, summed over any set.

The truths: ``validation/joints_together.py``'s together bound (its own model, tree state and
analytic Jacobian, written apart from the package's: ``docs/likelihood.md``) of the set computed
at once; :func:`hardpoints.likelihood.fit_mechanism`'s covariance on the noise-free marks of the set
(the estimate at the truth, its information uncorrected); and a law of the information: the data
and constraints of the tree hold the pairwise model's, so no joint's bound is above its pairwise one.
"""

from __future__ import annotations

import joints_together as jt
import numpy as np
import pytest

from hardpoints.errors import MechanismError
from hardpoints.likelihood import IdealJoint, MechanismInformation, fit_mechanism, mechanism_cramer_rao_bound

NOISE_MM = 0.02

#: Two computations of one bound differ by about its information's condition number times the
#: rounding (at most 2.5e7 x 2.2e-16 on the 9-load-case scenes, ``joints_together.py --checks``).
BOUND_RTOL = 1e-6


@pytest.fixture(scope="module")
def paper() -> jt.Scene:
    """The built-in mcpherson corner in the paper's 9 load cases (noise-free), its 4 ideal joints."""
    return jt.paper_scene()


def _points(scene: jt.Scene) -> np.ndarray:
    """Every part's marks in every load case (L, P, M, 3), mm."""
    return np.einsum("lpij,pmj->lpmi", scene.R, scene.marks) + scene.t[:, :, None]


def _joints(scene: jt.Scene) -> list[IdealJoint]:
    return [
        IdealJoint(j.name, j.kind, (scene.parts[j.parts[0]], scene.parts[j.parts[1]])) for j in scene.joints
    ]


def _information(scene: jt.Scene) -> MechanismInformation:
    params = {j.name: j.params for j in scene.joints}
    return MechanismInformation(
        _points(scene), scene.parts, _joints(scene), params, scene.reference, NOISE_MM
    )


def _of_set(scene: jt.Scene, members: np.ndarray) -> jt.Scene:
    """The scene in the load cases ``members`` only (the reference among them)."""
    reference = int(np.flatnonzero(members == scene.reference)[0])
    return jt.Scene(scene.parts, scene.marks, scene.R[members], scene.t[members], scene.joints, reference)


def _assert_bounds_close(actual: np.ndarray, expected: np.ndarray) -> None:
    np.testing.assert_allclose(actual, expected, rtol=BOUND_RTOL, atol=BOUND_RTOL * np.abs(expected).max())


def test_the_tree_state_at_the_truth_predicts_the_simulated_marks(paper):
    """The state the information is taken at is the truth: its marks, predicted down the tree
    through the joints' coordinates, are the simulator's (to its tolerance)."""
    assert _information(paper).residual_mm < 1e-9


def test_the_sum_over_a_set_is_the_together_bound_of_the_set_computed_at_once(paper):
    """Summed over 5 of the 9 load cases, each load case's reduced information gives, per joint,
    the location bound that joints_together.py (another model of the tree) computes from those 5
    load cases at once; the inner tie-rod joint's too (its information spans 9 decades)."""
    information = _information(paper)
    members = np.array([0, 2, paper.reference, 6, 8])
    expected = jt.bounds(_of_set(paper, members), NOISE_MM)
    covariance = information.covariance(members)
    assert information.names == tuple(j.name for j in paper.joints)
    for k, name in enumerate(information.names):
        _assert_bounds_close(covariance[k], expected[name].block("location"))


def test_fit_mechanism_on_the_noise_free_marks_reports_the_bound(paper):
    """fit_mechanism on the noise-free marks of a set (its estimate the truth, its information
    uncorrected for the noise's excess) reports each joint's location covariance as the sum says."""
    information = _information(paper)
    members = np.array([1, 3, paper.reference, 5, 7, 8])
    points = _points(paper)[members]
    reference = int(np.flatnonzero(members == paper.reference)[0])
    fit = fit_mechanism(points, parts=paper.parts, joints=_joints(paper), sigma_mm=NOISE_MM,
                        reference=reference, noise_correction=False)  # fmt: skip
    covariance = information.covariance(members)
    for k, name in enumerate(information.names):
        assert fit.joints[name].covariance is not None
        _assert_bounds_close(covariance[k], fit.joints[name].covariance.block("location"))


def test_no_joint_is_bound_worse_together_than_pairwise(paper):
    """The pairwise model's data are the tree's two parts' and its unknowns a function of the tree's:
    on every set, each joint's together bound is below its pairwise bound (cramer_rao_bound, its
    own analytic Jacobian, on the set) in the Loewner order, and a mechanism of the joint alone
    gives the pairwise bound; the inner tie-rod joint's RMS bound on the paper's 9 load cases is
    12.73 mm together, 14.77 mm pairwise (joints_together.py, docs/likelihood.md, 0.02 mm)."""
    information = _information(paper)
    rng = np.random.default_rng(3)
    others = [l for l in range(len(paper.R)) if l != paper.reference]
    sets = [np.arange(len(paper.R))] + [
        np.sort(np.r_[paper.reference, rng.choice(others, size=4, replace=False)]) for _ in range(3)
    ]
    for members in sets:
        scene = _of_set(paper, members)
        pairwise = jt.package_bounds(scene, NOISE_MM)
        covariance = information.covariance(members)
        for k, joint in enumerate(paper.joints):
            alone = pairwise[joint.name].block("location")
            smallest = np.linalg.eigvalsh(alone - covariance[k])[0]
            assert smallest >= -1e-9 * np.abs(alone).max(), (joint.name, members)
            one = scene.subset([joint.name])
            _assert_bounds_close(_information(one).covariance(np.arange(len(members)))[0], alone)
    whole = information.covariance(np.arange(len(paper.R)))[-1]
    assert np.sqrt(np.trace(whole)) == pytest.approx(12.7328, rel=1e-4)
    assert np.sqrt(np.trace(jt.package_bounds(paper, NOISE_MM)["tie_rod_inner"].block("location"))) == (
        pytest.approx(14.7658, rel=1e-4)
    )


def test_a_loop_of_ideal_joints_is_refused_with_the_joint_that_closes_it(paper):
    """A fifth joint from the front arm to the rear arm closes a loop (front arm - spindle - rear
    arm): refused, naming it, as fit_mechanism refuses it."""
    joints = _joints(paper) + [IdealJoint("arm_link", "spherical", ("front_arm", "rear_arm"))]
    params = {j.name: j.params for j in paper.joints}
    with pytest.raises(MechanismError, match="joint 'arm_link' closes a loop of ideal joints"):
        mechanism_cramer_rao_bound(_points(paper), paper.parts, joints, params, sigma_mm=NOISE_MM,
                                   reference=paper.reference)  # fmt: skip
