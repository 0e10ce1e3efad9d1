"""The mechanism-wide profile verdict of ``fit_mechanism`` (``_mechanism._profile_verdicts``).

The truths: the pairwise profile (``fit_joint(verdict="profile")``, a separate model and its own
profile) where the other joints add nothing to a joint (joints that share no part: the
mechanism's likelihood is the sum of theirs); a direct constrained minimisation by
``scipy.optimize.least_squares`` (its own trust-region iterations and finite-difference
Jacobian, the constraint eliminated by a basis of its complement) for the profile's rise, on two
joints that share a part (the steering rod: the other joint's unknowns re-optimised). The
coverage of the default path over noise draws is
``tests/joints/test_likelihood_mechanism.py``'s (the 95% regions of ``fit_mechanism``, the rack
joint along its weakest axis).
"""

from __future__ import annotations

import joints_together as jt
import numpy as np
import pytest
from scipy.optimize import least_squares

from hardpoints.likelihood import IdealJoint, _mechanism, fit_joint, fit_mechanism
from hardpoints.likelihood._solver import blocked_information, case_blocks, eliminated
from hardpoints.likelihood._verdict import PROFILE_DECREASE, complement_of, walk, weak_direction

SIGMA = 0.02


@pytest.fixture(scope="module")
def paper() -> jt.Scene:
    return jt.paper_scene()


def _marks(scene: jt.Scene, seed: int) -> np.ndarray:
    exact = np.einsum("lpij,pmj->lpmi", scene.R, scene.marks) + scene.t[:, :, None]
    return exact + np.random.default_rng(seed).normal(scale=SIGMA, size=exact.shape)


def _fit(scene: jt.Scene, marks: np.ndarray, **options):
    joints = [
        IdealJoint(j.name, j.kind, (scene.parts[j.parts[0]], scene.parts[j.parts[1]])) for j in scene.joints
    ]
    near = {j.name: scene.near(j) for j in scene.joints}
    return fit_mechanism(
        marks,
        parts=scene.parts,
        joints=joints,
        sigma_mm=SIGMA,
        reference=scene.reference,
        near=near,
        **options,
    )


@pytest.mark.parametrize("seed", [8, 11])
def test_joints_that_share_no_part_have_their_pairwise_profiles(paper, seed):
    """The rack joint (chassis, steering rod) and the front arm's ball (spindle, front arm) share no
    part: the mechanism's likelihood is the sum of their pairwise ones, and so is its profile along
    the rack joint's weakest axis (the ball's unknowns at their own optimum at every offset). Its
    verdict, its sigma along that axis and the axis are ``fit_joint``'s (both iterated to the
    rounding; the profiles' solves stop within :data:`PROFILE_DECREASE` of their optima: a
    relative 1e-4 on the sigma); the ball, under the screen, has its curvature's sigma."""
    scene = paper.subset(["tie_rod_inner", "front_ball"])
    marks = _marks(scene, seed)
    fit = _fit(scene, marks, tolerance=0.0)
    for spec in scene.joints:
        joint = fit.joints[spec.name]
        pairwise = fit_joint(
            spec.kind,
            marks[:, list(spec.parts)],
            sigma_mm=SIGMA,
            reference=scene.reference,
            near=scene.near(spec),
            tolerance=0.0,
        )
        assert joint.profile is not None and pairwise.profile is not None
        assert joint.profile.profiled == pairwise.profile.profiled == (spec.name == "tie_rod_inner")
        assert joint.determined == pairwise.determined, spec.name
        assert joint.noise_share == pytest.approx(pairwise.noise_share, rel=1e-4)
        if pairwise.determined:
            assert joint.profile.sigma == pytest.approx(pairwise.profile.sigma, rel=1e-4), spec.name
            assert abs(joint.profile.axis @ pairwise.profile.axis) == pytest.approx(1.0, abs=1e-8)
    assert fit.joints["tie_rod_inner"].profile.profiled


def test_the_profiles_rise_is_the_constrained_minimum_of_the_mechanisms_cost(paper, monkeypatch):
    """The rack joint and the steering rod's outer ball (they share the rod), one draw: the cost of
    the mechanism at 2 uncorrected sigmas along the rack joint's weakest axis, every other unknown
    re-optimised (:func:`~hardpoints.likelihood._verdict.walk` on the mechanism's blocked
    Levenberg-Marquardt), rises from the maximum likelihood by what ``scipy.optimize.least_squares``
    finds minimising the same weighted residuals over the complement of the constraint and every
    load case's unknowns: within 10 times :data:`PROFILE_DECREASE`, the walk's stopping rule (the
    two reach the constrained manifold through different charts of the frames' rotations, which
    differ at second order: about 1e-7 here). The rise is about 2.5: the other joint's information
    shows (on the rack joint's pair alone the same offset would rise by its own profile)."""
    scene = paper.subset(["tie_rod_outer", "tie_rod_inner"])
    captured = {}
    results = _mechanism._results

    def capture(model, solution, *args, **options):
        captured["model"], captured["solution"] = model, solution
        return results(model, solution, *args, **options)

    monkeypatch.setattr(_mechanism, "_results", capture)
    _fit(scene, _marks(scene, 8), tolerance=0.0, covariances=False, noise_correction=False)
    model, solution = captured["model"], captured["solution"]
    state, layout = solution.state, solution.layout
    L, ref, j = len(state.R_root), int(scene.reference), 1
    blocks = case_blocks(L)
    S = blocked_information(solution.equations, blocks)
    moved = _mechanism._moved_states(model, state, layout, state.case(ref))
    G = _mechanism._weak_gradient(model, moved, j, scene.near(scene.joints[j]), layout.n_g)[1]
    _, a, step, sigma = weak_direction(np.linalg.inv(S), G)
    offsets = sigma * np.array([0.0, 1.0, 2.0])
    walked = list(
        walk(
            state,
            lambda at: _mechanism._block_equations(model, at, layout),
            lambda at, dg, dx: _mechanism._retract(model, at, layout, dg, dx),
            blocks,
            a,
            step,
            offsets,
        )
    )
    assert all(converged for *_, converged in walked)
    rise = walked[-1][2].cost - walked[0][2].cost

    complement = complement_of(a)
    n_z = layout.n_g - 1

    def residuals(v: np.ndarray, dg: np.ndarray) -> np.ndarray:
        at = _mechanism._retract(model, state, layout, dg + complement @ v[:n_z], v[n_z:].reshape(L, -1))
        predicted = _mechanism._predict(model, at)
        return np.concatenate(
            [((p - y) * w).ravel() for p, y, w in zip(predicted, model.y, model.w, strict=True)]
        )

    start = residuals(np.zeros(n_z + L * layout.n_x), np.zeros(layout.n_g))
    dg = step * offsets[-1] / sigma
    X = np.concatenate(
        [eliminated(solution.equations(sl).H_ll, solution.equations(sl).H_lg)[0] for sl in blocks]
    )
    v0 = np.concatenate([np.zeros(n_z), -(X @ dg).ravel()])
    direct = least_squares(residuals, v0, args=(dg,), x_scale="jac", ftol=1e-8, xtol=1e-8, gtol=1e-8)
    assert direct.success
    expected = 2.0 * direct.cost - float(start @ start)
    assert rise == pytest.approx(expected, abs=10 * PROFILE_DECREASE)
    assert 2.0 < expected < 3.0  # about offset^2: two uncorrected sigmas
