"""The maximum likelihood of a mechanism's ideal joints solved together (:func:`fit_mechanism`).

The truths: exact constructions (the corner of ``examples/pseudo_mcpherson`` and the built-in
``mcpherson`` model, noise-free: every joint recovered); the together Cramer-Rao bound of
``validation/joints_together.py`` (its own model, Jacobian and elimination) for the covariance; the
pairwise fit (:func:`fit_joint`, a separate model) for a mechanism of one joint; the chi-square law
of the Mahalanobis errors over noise draws; and two laws of the information: the root of the tree
names other unknowns of the same model (the same estimate), and adding data never raises a bound
(fewer marks, or a joint fitted from its two parts alone, can only lose).
"""

from __future__ import annotations

from dataclasses import replace

import joints_together as jt
import numpy as np
import pytest
from scipy.stats import chi2

from hardpoints.errors import MeasurementError, MechanismError
from hardpoints.joints import Params
from hardpoints.likelihood import NOISE_SHARE, IdealJoint, fit_joint, fit_mechanism
from hardpoints.likelihood._verdict import PROFILE_FLOOR

SIGMA = 0.02

#: Two computations of one bound differ by about its information's condition number times the
#: rounding (at most 2.5e7 x 2.2e-16 on these scenes, ``joints_together.py --checks``).
BOUND_RTOL = 1e-6

#: Two profiles of one likelihood (``fit_mechanism``'s, in two charts) agree to this, relative.
PROFILE_RTOL = 1e-4


@pytest.fixture(scope="module")
def corner() -> jt.Scene:
    return jt.corner_scene()


@pytest.fixture(scope="module")
def paper() -> jt.Scene:
    return jt.paper_scene()


@pytest.fixture(scope="module", params=["corner", "paper"])
def scene(request, corner, paper) -> jt.Scene:
    return {"corner": corner, "paper": paper}[request.param]


def _exact(scene: jt.Scene) -> np.ndarray:
    """The scene's noise-free marks (L, P, M, 3), mm."""
    return np.einsum("lpij,pmj->lpmi", scene.R, scene.marks) + scene.t[:, :, None]


def _joints(scene: jt.Scene) -> list[IdealJoint]:
    return [
        IdealJoint(j.name, j.kind, (scene.parts[j.parts[0]], scene.parts[j.parts[1]])) for j in scene.joints
    ]


def _fit(scene: jt.Scene, marks: np.ndarray, **options):
    near = {j.name: scene.near(j) for j in scene.joints}
    return fit_mechanism(
        marks,
        parts=scene.parts,
        joints=_joints(scene),
        sigma_mm=options.pop("sigma_mm", SIGMA),
        reference=scene.reference,
        near=near,
        **options,
    )


def _truth(scene: jt.Scene) -> dict[str, dict[str, np.ndarray]]:
    """Each joint's true vectors in the reporting frame (location, axis, axis2)."""
    forest = jt.spanning_forest(scene)
    one = jt.true_state(scene, forest).case(scene.reference)
    return {j.name: jt._reported(scene, forest, one, k) for k, j in enumerate(scene.joints)}


def _vectors(params: Params) -> dict[str, np.ndarray]:
    named = {"location": params.location, "axis": params.axis, "axis2": params.axis2}
    return {k: v[0] for k, v in named.items() if v is not None}


def _error(estimate: np.ndarray, truth: np.ndarray, name: str) -> np.ndarray:
    """An estimate's error (3,): an axis (a line) with the truth's sign."""
    if name.startswith("axis") and estimate @ truth < 0:
        estimate = -estimate
    return estimate - truth


def _block(covariance, names: tuple[str, ...]) -> np.ndarray:
    """The covariance of the vectors ``names``, in that order."""
    rows = np.concatenate(
        [np.arange(3 * covariance.names.index(n), 3 * covariance.names.index(n) + 3) for n in names]
    )
    return covariance.matrix[np.ix_(rows, rows)]


# ------------------------------------------------------------------------------ exact constructions
def test_noise_free_marks_give_every_joint(scene):
    """From noise-free marks every joint comes back, to the rounding, and the cost is nil."""
    fit = _fit(scene, _exact(scene), covariances=False)
    assert fit.converged
    assert fit.cost < 1e-12
    for name, truth in _truth(scene).items():
        got = _vectors(fit.joints[name].params)
        assert got.keys() == truth.keys(), name
        for q, v in truth.items():
            tol = 1e-9 if q == "location" else 1e-11
            assert np.abs(_error(got[q], v, q)).max() < tol, (name, q)


def test_a_start_off_the_truth_is_corrected(corner):
    """Each joint started 0.4 mm off its pairwise estimate (the rack's joint's axis 5 mrad off):
    the iterations bring every joint back to the truth of the noise-free marks."""
    marks = _exact(corner)
    pairwise = _fit(corner, marks, covariances=False)
    start = {}
    for name, joint in pairwise.joints.items():
        p = joint.start
        axis = None if p.axis is None else p.axis + np.array([0.005, -0.003, 0.0])
        axis = None if axis is None else axis / np.linalg.norm(axis, axis=-1, keepdims=True)
        start[name] = replace(joint, params=Params(p.location + np.array([0.4, -0.3, 0.2]), axis=axis))
    fit = _fit(corner, marks, start=start, covariances=False)
    assert fit.converged and fit.iterations > 1
    for name, truth in _truth(corner).items():
        got = _vectors(fit.joints[name].params)
        assert np.abs(got["location"] - truth["location"]).max() < 1e-9, name


# ------------------------------------------------------------------------------ the covariance
@pytest.mark.parametrize("frame", ["report", "parts"])
def test_covariance_is_the_together_bound_at_the_truth(scene, frame):
    """At the noise-free estimate (the truth) each joint's covariance is the together Cramer-Rao
    bound of ``validation/joints_together.py`` (its own Jacobian and elimination), in the reporting
    frame and in the parts' own frames: the inverse information there, uncorrected for the excess
    its noise would make (``noise_correction=False``; the correction is the excess's, which the
    noise-free truth does not have). (The rack's joint of the built-in model is not determined:
    :func:`test_an_unexcited_joint_is_not_determined_by_its_share`.)"""
    fit = _fit(scene, _exact(scene), noise_correction=False)
    bounds = jt.bounds(scene, SIGMA, frame=frame)
    undetermined = {name for name, joint in fit.joints.items() if not joint.determined}
    assert undetermined <= {"tie_rod_inner"}
    for name, bound in bounds.items():
        joint = fit.joints[name]
        if name in undetermined:
            continue
        covariance = joint.covariance if frame == "report" else joint.part_covariance
        got = _block(covariance, bound.names)
        scale = np.abs(bound.matrix).max()
        np.testing.assert_allclose(got, bound.matrix, rtol=0, atol=BOUND_RTOL * scale, err_msg=name)


@pytest.mark.parametrize("sigma", [SIGMA, np.array([0.02, 0.03, 0.015])])
@pytest.mark.parametrize(("name", "seed"), [("corner", 3), ("paper", 8), ("paper", 3)])
def test_one_joint_is_the_pairwise_fit(corner, paper, name, seed, sigma):
    """A mechanism of one joint is the pairwise likelihood: on one noise draw (a scalar sigma, then
    one per axis) the rack's joint (a ball on a line of the chassis) has the estimate, covariance,
    noise share and verdict of ``fit_joint`` (a separate model), both iterated to the rounding, with
    and without the correction, by the share and (corrected) by the profile (its variance along the
    weak axis set on a functional that differs by the reference load case's own unknowns: within
    0.3%): the covariance the inverse of ``S - E`` of both, the joint's
    marginal share the pairwise share (no other unknown to marginalise). On the corner (the rod
    spins) little of the information is noise-made; on the built-in model (its spin held) seed 8
    makes about a third of it, seed 3 more than ``NOISE_SHARE`` at the scalar sigma (both not
    determined, NaN)."""
    one = {"corner": corner, "paper": paper}[name].subset(["tie_rod_inner"])
    marks = _exact(one) + np.random.default_rng(seed).normal(scale=0.02, size=_exact(one).shape)
    for correction, verdict in ((True, "share"), (False, "share"), (True, "profile")):
        fit = _fit(one, marks, sigma_mm=sigma, tolerance=0.0, noise_correction=correction, verdict=verdict)
        joint = fit.joints["tie_rod_inner"]
        pairwise = fit_joint(
            one.joints[0].kind,
            marks,
            sigma_mm=sigma,
            reference=one.reference,
            near=one.near(one.joints[0]),
            tolerance=0.0,
            noise_correction=correction,
            verdict=verdict,
        )
        for q, v in _vectors(pairwise.params).items():
            np.testing.assert_allclose(_vectors(joint.params)[q], v, rtol=0, atol=1e-7, err_msg=q)
        assert joint.covariance is not None and pairwise.covariance is not None
        assert joint.determined == pairwise.determined
        assert joint.noise_share == pytest.approx(pairwise.noise_share, rel=1e-4)
        if pairwise.determined:
            scale = np.abs(pairwise.covariance.matrix).max()
            # the profile's variance is set on the reported location together, on its global
            # unknowns' part pairwise (``_mechanism._profiled_covariance``): they differ by the
            # reference load case's own unknowns' share of it
            rtol = 1e-6 if verdict == "share" or pairwise.noise_share <= PROFILE_FLOOR else 3e-3
            np.testing.assert_allclose(
                joint.covariance.matrix, pairwise.covariance.matrix, rtol=0, atol=rtol * scale
            )
        else:
            assert np.isnan(joint.covariance.matrix).all() and np.isnan(pairwise.covariance.matrix).all()
        assert joint.model_test.dof == pairwise.model_test.dof
        assert fit.cost == pytest.approx(pairwise.cost, rel=1e-9)
    if np.ndim(sigma) == 0:  # the draw's share, whatever the correction (the scalar noise it was drawn at)
        share = pairwise.noise_share
        expected = {("corner", 3): share < 0.05, ("paper", 8): 0.2 < share < NOISE_SHARE}
        assert expected.get((name, seed), share > NOISE_SHARE), share


def test_an_unexcited_joint_is_not_determined_by_its_share(paper):
    """The built-in model's rack joint at the noise-free marks: its ball's centre across the rack is
    seen only through the rod's spin, which the universal joint holds; pairwise, the noise of the
    per-load-case unknowns makes more than half of its information (``NOISE_SHARE``), and together
    too (sharing the rod's pose does not show the spin): by its share (``verdict="share"``) not
    determined, NaN covariances. The other joints are determined.

    By the profile (the default) it is determined, together as pairwise (the profile is the pair's,
    ``_mechanism._pairwise_profiles``), at a sigma along its weakest axis larger than the together
    Cramer-Rao bound at the truth (``validation/joints_together.py``): the profile's rise is
    calibrated by the noise-made excess ``E`` of the information along its path
    (``_verdict.calibrated_rise``), and at the noise-free marks ``E``, the excess the noise would
    make, is not there."""
    marks = _exact(paper)
    bound = jt.bounds(paper, SIGMA)["tie_rod_inner"]
    for verdict in ("share", "profile"):
        fit = _fit(paper, marks, verdict=verdict)
        for k, name in enumerate(fit.joints):
            joint, spec = fit.joints[name], paper.joints[k]
            pairwise = fit_joint(
                spec.kind,
                marks[:, list(spec.parts)],
                sigma_mm=SIGMA,
                reference=paper.reference,
                covariances=False,
                verdict=verdict,
            )
            expected = verdict == "profile" or name != "tie_rod_inner"
            assert joint.determined == pairwise.determined == expected, (verdict, name)
            if name == "tie_rod_inner" and verdict == "share":
                assert NOISE_SHARE < joint.noise_share < pairwise.noise_share
                assert np.isnan(joint.covariance.matrix).all()
                assert np.isnan(joint.part_covariance.matrix).all()
            if name == "tie_rod_inner" and verdict == "profile":
                largest = np.sqrt(np.linalg.eigvalsh(joint.covariance.block("location"))[-1])
                assert largest > np.sqrt(np.linalg.eigvalsh(bound.matrix[:3, :3])[-1])
                assert largest == pytest.approx(joint.profile.sigma, rel=1e-3)


# ------------------------------------------------------------------------------ the laws
def test_the_root_names_other_unknowns_of_the_same_estimate(paper):
    """The spindle (3 joints), the chassis (a leaf) or the steering rod (in the middle) as the root:
    on one noise draw, the same estimate (to the rounding of the iterations) and covariance."""
    marks = _exact(paper) + np.random.default_rng(7).normal(scale=SIGMA, size=_exact(paper).shape)
    roots = ("spindle", "chassis", "steering_rod")
    fits = {root: _fit(paper, marks, root=root, tolerance=0.0) for root in roots}
    first = fits["spindle"]
    assert [f.root for f in fits.values()] == list(roots)
    for fit in fits.values():
        assert fit.cost == pytest.approx(first.cost, rel=1e-10)
        for name, joint in fit.joints.items():
            for q, v in _vectors(first.joints[name].params).items():
                np.testing.assert_allclose(_vectors(joint.params)[q], v, rtol=0, atol=1e-7, err_msg=(name, q))
            scale = np.abs(first.joints[name].covariance.matrix).max()
            # a profiled joint's variance along its weakest axis is the mechanism's profile's, whose
            # solves stop within PROFILE_DECREASE of their optima (a state within about 1e-3 of a
            # sigma of them, in each root's chart): its information along the path to about 1e-4
            rtol = PROFILE_RTOL if joint.profile is not None and joint.profile.profiled else BOUND_RTOL
            np.testing.assert_allclose(
                joint.covariance.matrix,
                first.joints[name].covariance.matrix,
                rtol=0,
                atol=rtol * scale,
                err_msg=name,
            )


def test_missing_marks_drop_out_and_only_lose_information(corner):
    """A mark of the spindle measured in no load case (the spindle has one mark fewer) and a mark of
    the steering rod left out of two load cases: every joint still comes back exactly from the
    noise-free marks, and no bound falls below the one with every mark."""
    marks = _exact(corner).copy()
    spindle, rod = corner.parts.index("spindle"), corner.parts.index("steering_rod")
    marks[:, spindle, 1] = np.nan
    used = np.isfinite(marks).all(axis=-1)
    used[[2, 5], rod, 0] = False
    fit = _fit(corner, marks, used=used)
    full = _fit(corner, _exact(corner))
    assert np.isnan(fit.shapes[spindle][1]).all()
    for name, truth in _truth(corner).items():
        joint = fit.joints[name]
        assert np.abs(_vectors(joint.params)["location"] - truth["location"]).max() < 1e-9, name
        lost = joint.covariance.matrix - full.joints[name].covariance.matrix
        assert (
            np.linalg.eigvalsh(lost)[0] >= -BOUND_RTOL * np.abs(full.joints[name].covariance.matrix).max()
        ), name
    assert np.isnan(fit.joints["ball_front"].residuals_mm[:, 0, 1]).all()  # S1 is the spindle


def test_errors_reach_the_together_bound_and_no_more_than_the_pairwise_ones(corner):
    """Over 100 noise draws (0.02 mm) on the spindle's joints (both lower ball joints, the tie rod's
    outer one): each location's Mahalanobis error in its together bound sums to a chi-square of 300
    (inside its 1e-4 two-sided quantiles), and each joint's mean squared error is below the
    pairwise fit's (the pairwise estimates are the fit's start): information only adds."""
    spindle = corner.subset(["ball_front", "ball_rear", "tie_rod_outer"])
    exact = _exact(spindle)
    truth = _truth(spindle)
    bounds = jt.bounds(spindle, SIGMA)
    inverse = {name: np.linalg.inv(b.block("location")) for name, b in bounds.items()}
    rng = np.random.default_rng(18)
    draws = 100
    mahalanobis = {name: 0.0 for name in truth}
    squared = {(kind, name): 0.0 for kind in ("together", "pairwise") for name in truth}
    for _ in range(draws):
        fit = _fit(spindle, exact + rng.normal(scale=SIGMA, size=exact.shape), covariances=False)
        for name, joint in fit.joints.items():
            for kind, params in (("together", joint.params), ("pairwise", joint.start)):
                e = params.location[0] - truth[name]["location"]
                squared[kind, name] += float(e @ e)
                if kind == "together":
                    mahalanobis[name] += float(e @ inverse[name] @ e)
    for name, total in mahalanobis.items():
        assert chi2.ppf(1e-4, 3 * draws) < total < chi2.isf(1e-4, 3 * draws), (name, total)
        assert squared["together", name] < squared["pairwise", name], name


# ------------------------------------------------------------------------------ refusals
def test_a_loop_of_ideal_joints_is_refused(paper):
    """A second joint between the spindle and the front arm closes a loop."""
    joints = _joints(paper)
    joints.append(replace(joints[0], name="twin"))
    with pytest.raises(MechanismError, match="joint 'twin' closes a loop of ideal joints"):
        fit_mechanism(_exact(paper), parts=paper.parts, joints=joints, sigma_mm=SIGMA)


def test_a_joint_on_a_part_not_measured_is_refused(paper):
    joints = [*_joints(paper), IdealJoint("extra", "spherical", ("spindle", "wheel"))]
    with pytest.raises(
        MechanismError, match="joint 'extra' joins .*two different parts among the parts measured"
    ):
        fit_mechanism(_exact(paper), parts=paper.parts, joints=joints, sigma_mm=SIGMA)


def test_marks_of_the_wrong_shape_are_refused(paper):
    with pytest.raises(MeasurementError, match="must have shape \\(load cases, 5, marks, 3\\)"):
        fit_mechanism(_exact(paper)[:, :3], parts=paper.parts, joints=_joints(paper), sigma_mm=SIGMA)


#: Noise draws of the coverage test of the together covariance, and its seed.
COVERAGE_DRAWS = 70
COVERAGE_SEED = 181


def test_the_together_95_percent_regions_hold_the_truth_in_95_percent_of_the_draws_they_determine(paper):
    """The built-in model in the paper's 9 load cases, ``COVERAGE_DRAWS`` seeded draws at 0.02 mm,
    ``fit_mechanism``'s default (``identify``'s): each joint's 95% ellipsoid of the together
    covariance (``S - E`` inverted, each joint judged by the mechanism's profile along its weakest
    axis, its variance there the profile's) holds its truth in a share of the draws it determines
    that a binomial test cannot tell from 95% at 1e-3 (for 70 draws: 60 to 70). The spindle's
    three balls are determined in every draw, whatever the rack joint's verdict (its own excess
    left out of theirs); the rack joint, seen across the rack only through the noise of the rod's
    spin, in some of them (here all 70; 67 by the profile scaled by its data share, the rule
    before the calibrated rise).

    Along the rack joint's weakest axis (across the rack, its location's longest 1-sigma axis),
    where the share's verdict is dishonest: its error is within 1.96 sigma in a share of the
    determined draws that a one-sided binomial test cannot tell from at least 95% at 1e-3 (here
    65 of 70, Clopper-Pearson 95% bounds 84.1-97.6%), and the RMS of the error over its sigma is
    within issue 18's 0.8-1.25 of 1 (here 1.10; 0.93 by the rule before, which the test then held
    at most 1: a calibrated sigma is as likely above as below). By the share
    (``verdict="share"``) on the same draws: 42 of 48 (87.5%), RMS ratio 1.38
    (``validation/noise_excess.py --coverage`` prints both; ``--together`` measures them over 200
    draws at 0.025 mm). 70 draws, not 100 as with the pairwise profile: the mechanism's profile
    costs more (100 draws took 32 s of CPU for their fits here, 70 took 21 s)."""
    from scipy.stats import binomtest, norm

    rng = np.random.default_rng(COVERAGE_SEED)
    exact = _exact(paper)
    truth = _truth(paper)
    inside = {name: 0 for name in truth}
    determined = {name: 0 for name in truth}
    weak = []  # the rack joint's error along its longest 1-sigma axis, over that sigma
    for _ in range(COVERAGE_DRAWS):
        fit = _fit(paper, exact + rng.normal(scale=SIGMA, size=exact.shape))
        for name, joint in fit.joints.items():
            if not joint.determined:
                continue
            determined[name] += 1
            e = joint.params.location[0] - truth[name]["location"]
            C = joint.covariance.block("location")
            inside[name] += bool(e @ np.linalg.solve(C, e) <= chi2.ppf(0.95, 3))
            if name == "tie_rod_inner":
                values, vectors = np.linalg.eigh(C)
                weak.append(float(e @ vectors[:, -1]) / np.sqrt(values[-1]))
    r = np.array(weak)
    within = int(np.sum(np.abs(r) <= norm.ppf(0.975)))
    assert binomtest(within, len(r), 0.95, alternative="less").pvalue > 1e-3, (within, len(r))
    assert 0.8 <= np.sqrt(np.mean(r**2)) <= 1.25, r
    for name in truth:
        if name != "tie_rod_inner":
            assert determined[name] == COVERAGE_DRAWS, name
        else:
            assert determined[name] > 0
        assert binomtest(inside[name], determined[name], 0.95).pvalue > 1e-3, (
            name,
            inside[name],
            determined[name],
        )
