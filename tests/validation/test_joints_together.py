"""Solving a mechanism's ideal joints together against each with its two parts alone: the bounds of
``validation/joints_together.py`` (issue 18) and the table of ``docs/likelihood.md``.

The truths: the package's own pairwise bound (:func:`hardpoints.likelihood.cramer_rao_bound`, whose
Jacobian is analytic and written separately) for the script's pairwise computation; the simulators'
marks for the tree's kinematics; central differences for the script's analytic Jacobian; another
root of the tree (other per-load-case unknowns, the same model) for the together bound; the free rigid
fits of the parts (:func:`hardpoints.likelihood.free_fits`, a bigger model) for the together fit; and
two laws of the information: adding data and constraints never raises the bound of a quantity (the
pairwise model's data are a subset of the together model's, and its unknowns a function of the
together ones), and joints that share no part are independent problems (the bounds are equal).
"""

from __future__ import annotations

import os
from dataclasses import replace
from pathlib import Path

import joints_together as jt
import numpy as np
import pytest
from figures import assert_figures_agree, count_tolerance, docs_block, figures_agree, numbers, words
from scipy.stats import chi2

from hardpoints.kinematics import fit_poses
from hardpoints.likelihood import free_fits

ROOT = Path(__file__).resolve().parents[2]

#: Two computations of one bound differ by about its information's condition number times the
#: rounding (at most 2.5e7 x 2.2e-16 on the 9-load-case scenes, ``joints_together.py --checks``).
BOUND_RTOL = 1e-6


@pytest.fixture(scope="module")
def corner() -> jt.Scene:
    return jt.corner_scene()


@pytest.fixture(scope="module")
def paper() -> jt.Scene:
    return jt.paper_scene()


@pytest.fixture(scope="module", params=["corner", "paper"])
def scene(request, corner, paper) -> jt.Scene:
    return {"corner": corner, "paper": paper}[request.param]


def _joint_of(scene: jt.Scene, part: str) -> str:
    """The name of the one joint of ``scene`` that carries ``part``."""
    (name,) = [j.name for j in scene.joints if scene.parts.index(part) in j.parts]
    return name


def _close(a: dict[str, jt.Bound], b: dict[str, jt.Bound], rtol: float) -> None:
    assert a.keys() == b.keys()
    for name in a:
        assert a[name].names == b[name].names, name
        scale = np.abs(b[name].matrix).max()
        np.testing.assert_allclose(a[name].matrix, b[name].matrix, rtol=0, atol=rtol * scale, err_msg=name)


# ------------------------------------------------------------------------------ the computation
@pytest.mark.parametrize("frame", ["report", "parts"])
def test_pairwise_bound_is_cramer_rao_bound(scene, frame):
    """The script's bound of each joint from its two parts alone is the package's Cramer-Rao bound
    (its ``covariance`` in the reporting frame, its ``part_covariance`` in the parts' frames)."""
    _close(jt.pairwise_bounds(scene, 0.02, frame), jt.package_bounds(scene, 0.02, frame), BOUND_RTOL)


def test_tree_reproduces_the_simulated_marks(scene):
    """Down the tree of ideal joints, from the root's poses and the joints' coordinates, every
    part's marks land on the simulated ones (each simulator holds its joints to 1e-11 mm)."""
    forest = jt.spanning_forest(scene)
    predicted = jt.predict(scene, forest, jt.true_state(scene, forest))
    simulated = np.einsum("lpij,pmj->lpmi", scene.R, scene.marks) + scene.t[:, :, None]
    assert np.abs(predicted - simulated).max() < 1e-9


def test_analytic_jacobian_matches_central_differences(scene):
    """Central differences of the predicted marks (steps of 6e-6 of each coordinate's scale: error
    about 1e-10 of the largest entry) give the analytic Jacobian."""
    forest = jt.spanning_forest(scene)
    state = jt.true_state(scene, forest)
    layout = jt.layout_of(scene, forest, state)
    for analytic, difference in zip(
        jt.jacobians(scene, forest, state, layout),
        jt.difference_jacobians(scene, forest, state, layout),
        strict=True,
    ):
        np.testing.assert_allclose(analytic, difference, rtol=0, atol=1e-7 * np.abs(analytic).max())


def test_together_bound_does_not_depend_on_the_root(paper):
    """The chassis, the steering rod or a lower arm as the root: other per-load-case unknowns for
    the same model, the same bound."""
    spindle = jt.bounds(paper, 0.02, root="spindle")
    for root in ("chassis", "steering_rod", "front_arm"):
        _close(jt.bounds(paper, 0.02, root=root), spindle, BOUND_RTOL)


def test_a_loop_of_ideal_joints_is_refused(paper):
    """A second joint between the spindle and the front arm closes a loop: the tree's coordinates
    would not meet its constraint."""
    twin = replace(paper.joints[0], name="twin")
    looped = replace(paper, joints=(*paper.joints, twin))
    with pytest.raises(ValueError, match="joint 'twin' closes a loop"):
        jt.spanning_forest(looped)


# ------------------------------------------------------------------------------ the laws
@pytest.mark.parametrize("frame", ["report", "parts"])
def test_together_bound_never_exceeds_the_pairwise_one(scene, frame):
    """Information only adds: for every joint, pairwise minus together is positive semi-definite
    (down to the rounding of the two bounds)."""
    pairwise, together = jt.pairwise_bounds(scene, 0.02, frame), jt.bounds(scene, 0.02, frame=frame)
    for name in pairwise:
        P, T = pairwise[name].matrix, together[name].matrix
        assert np.linalg.eigvalsh(P - T)[0] >= -BOUND_RTOL * np.linalg.eigvalsh(P)[-1], name


@pytest.mark.parametrize("arm", ["front_arm", "rear_arm"])
def test_joints_that_share_no_part_have_their_pairwise_bounds(scene, arm):
    """A lower arm's ball joint on the spindle and the rack's joint of the steering rod on the
    chassis share no part: together they are two independent problems, and each bound is its
    pairwise one."""
    ball = _joint_of(scene, arm)
    rack = _joint_of(scene, "chassis")
    both = scene.subset([ball, rack])
    assert len(jt.spanning_forest(both).roots) == 2
    _close(jt.bounds(both, 0.02), jt.pairwise_bounds(both, 0.02), BOUND_RTOL)


def test_together_fit_finds_the_minimum_between_the_truth_and_the_free_fits(corner):
    """On one noise draw (0.02 mm) the together fit converges, and to first order in the noise
    its cost is below the truth's by a chi-square of its unknowns' number, and above the free rigid
    fits' (each part on its own, no joint: a bigger model, :func:`hardpoints.likelihood.free_fits`)
    by a chi-square of the unknowns the joints remove; both inside their 1e-6 two-sided quantiles."""
    sigma = 0.02
    exact = np.einsum("lpij,pmj->lpmi", corner.R, corner.marks) + corner.t[:, :, None]
    noise = np.random.default_rng(5).normal(scale=sigma, size=exact.shape)
    fit = jt.together_fit(corner, exact + noise, sigma)
    assert fit.converged
    ref = corner.reference
    marks = exact + noise
    free = free_fits(marks, np.ones(marks.shape[:3], dtype=bool), fit_poses(marks[ref][None], marks), ref,
                     sigma_mm=sigma, tolerance=0.0)  # fmt: skip
    L, P, M, _ = marks.shape
    free_unknowns = P * (3 * M - 6) + L * 6 * P
    for excess, dof in (
        (float(np.sum((noise / sigma) ** 2)) - fit.cost, fit.unknowns),
        (fit.cost - float(free.cost.sum()), free_unknowns - fit.unknowns),
    ):
        assert chi2.ppf(1e-6, dof) < excess < chi2.isf(1e-6, dof), (excess, dof)


# ------------------------------------------------------------------------------ the document
def test_docs_quote_the_table():
    """docs/likelihood.md shows the tables the script prints, to the bounds' rounding (a relative
    1e-4: the worst-conditioned information, the rack's joint on the tracking grid, has a condition
    number of 1e10, so its bound moves by about 1e-6 between machines)."""
    text = (ROOT / "docs" / "likelihood.md").read_text()
    shown = docs_block(text, "## The measurement")
    assert_figures_agree(shown, jt.tables(), rtol=1e-4)


@pytest.mark.skipif(
    not os.environ.get("HARDPOINTS_LONG_DOCS"), reason="6 minutes of CPU: set HARDPOINTS_LONG_DOCS=1"
)
def test_docs_quote_the_noise_scan():
    """docs/likelihood.md's noise scan (``--noise-scan 0.02,0.01,0.005,0.0025``, 500 draws each) is
    what the script prints: each fit stops within 0.01 of its sigma, so a figure over the draws
    within 1e-3 relative; the count of converged fits within one draw or its binomial error."""
    text = (ROOT / "docs" / "likelihood.md").read_text()
    shown = docs_block(text, "--noise-scan 0.02,0.01,0.005,0.0025` repeats")
    printed = jt.noise_scan([0.02, 0.01, 0.005, 0.0025], 500)
    assert len(shown) == len(printed), (shown, printed)
    for a, b in zip(shown, printed, strict=True):
        if b.startswith("together fit converged in"):
            ka, kb = numbers(a)[0][0], numbers(b)[0][0]
            assert words(a) == words(b) and abs(ka - kb) <= count_tolerance(kb, 500), (a, b)
        else:
            assert figures_agree(a, b, rtol=1e-3), f"\nshown:   {a}\nprinted: {b}"
