"""The pairwise joint-constrained maximum likelihood (hardpoints.likelihood), against independent truths:
exact constructions (hardpoints.testing), finite differences, dense linear algebra, the statistics of
noise draws (efficiency against the Cramer-Rao bound, coverage, the model test's p-values)."""

import dataclasses

import numpy as np
import pytest

from hardpoints.errors import IdentificationError, MeasurementError
from hardpoints.joints import Params
from hardpoints.joints._motions import MOTIONS, exp_rotations
from hardpoints.kinematics import fit_poses, relative_motion
from hardpoints.likelihood import (
    ML_TYPES,
    _estimate,
    _free,
    _model,
    _solver,
    cramer_rao_bound,
    finish_joint,
    fit_joint,
    part_frame,
    solve_joint,
)
from hardpoints.testing import rotations_about, two_part_scene

SIGMA = 0.02


def _angle(a, b):
    """Angle between two lines (sign-free), rad (atan2: accurate near zero, where arccos is not)."""
    return float(np.arctan2(np.linalg.norm(np.cross(a, b)), abs(a @ b)))


def _true_params(truth):
    pick = lambda key: None if truth[key] is None else np.asarray(truth[key], dtype=float)[None]  # noqa: E731
    return Params(pick("location"), axis=pick("axis"), axis2=pick("axis2"))


def _bound(kind, measurement, truth, sigma=SIGMA, near=None):
    """The Cramer-Rao bound at the true joint: the true poses are the pose fits of the noise-free marks."""
    points = measurement.points
    fit = fit_poses(points[0][None], points)
    R, t = fit.R_world_part, fit.t_world_part
    R_1_2, t_1_2 = relative_motion(R[:, 0], t[:, 0], R[:, 1], t[:, 1])
    return cramer_rao_bound(
        kind, points[0], R[:, 0], t[:, 0], R_1_2, t_1_2, _true_params(truth), sigma_mm=sigma, near=near
    )


def _tilted(u, rng, degrees):
    """The unit vector ``u`` turned by ``degrees`` about a random axis across it."""
    across = np.cross(u, rng.normal(size=3))
    return rotations_about(across, np.radians([degrees]))[0] @ u


def _noisy(measurement, rng, sigma=SIGMA):
    return measurement.points + rng.normal(scale=sigma, size=measurement.points.shape)


# ------------------------------------------------------------------------------- exact constructions
@pytest.mark.parametrize("kind", ML_TYPES)
def test_noise_free_joint_is_recovered_exactly_from_a_perturbed_start(kind):
    rng = np.random.default_rng(11)
    measurement, _, truth = two_part_scene(kind, rng)
    start = Params(
        None if truth["location"] is None else (truth["location"] + [3.0, -2.0, 2.5])[None],
        axis=None if truth["axis"] is None else _tilted(truth["axis"], rng, 3.0)[None],
        axis2=None if truth["axis2"] is None else _tilted(truth["axis2"], rng, 3.0)[None],
    )
    fit = fit_joint(kind, measurement.points, sigma_mm=SIGMA, start=start)
    assert fit.converged
    if truth["location"] is not None:
        error = fit.params.location[0] - truth["location"]
        if kind in ("revolute", "cylindrical"):  # any point of the axis is right
            error -= (error @ truth["axis"]) * truth["axis"]
        assert np.linalg.norm(error) < 1e-8
    for key in ("axis", "axis2"):
        if truth[key] is not None:
            assert _angle(getattr(fit.params, key)[0], truth[key]) < 1e-8


@pytest.mark.parametrize("kind", ML_TYPES)
def test_noise_free_shapes_are_the_marks_in_their_part_frames(kind):
    measurement, _, truth = two_part_scene(kind, np.random.default_rng(12))
    fit = fit_joint(kind, measurement.points, sigma_mm=SIGMA)
    for p in (0, 1):
        shape = fit.shapes[p]
        R, t = fit.part_to_report[p]
        # The reporting frame is the world frame of the reference load case: there, the marks.
        assert np.abs(shape @ R.T + t - measurement.points[0, p]).max() < 1e-8
        # The part frame: origin at the centroid, axes along the principal axes, largest spread first.
        assert np.abs(shape.mean(axis=0)).max() < 1e-9
        scatter = shape.T @ shape
        assert np.abs(scatter - np.diag(np.diag(scatter))).max() < 1e-8
        assert np.all(np.diff(np.diag(scatter)) < 0)
        assert np.all(np.sum(shape[:, :2] ** 3, axis=0) > 0)  # x and y towards the positive third moment
        assert np.linalg.det(R) == pytest.approx(1.0)
    # The joint in S1's part frame, carried into the reporting frame, is the true joint.
    R1, t1 = fit.part_to_report[0]
    if truth["location"] is not None and kind not in ("revolute", "cylindrical", "spherical_translational"):
        assert np.linalg.norm(R1 @ fit.part_params[0].location[0] + t1 - truth["location"]) < 1e-8
    if truth["axis"] is not None:
        assert _angle(R1 @ fit.part_params[0].axis[0], truth["axis"]) < 1e-8


def test_noise_free_residuals_and_noise_vanish():
    measurement, _, _ = two_part_scene("spherical", np.random.default_rng(13))
    fit = fit_joint("spherical", measurement.points, sigma_mm=SIGMA)
    assert np.nanmax(fit.residuals_mm) < 1e-9
    assert fit.noise_mm < 1e-9
    # 9 load cases, 4 + 4 marks: 216 coordinates; 6 + 6 shape, 6 joint, 9 x (6 + 3) case unknowns.
    assert fit.dof == 216 - (6 + 6 + 6 + 9 * 9)


# ------------------------------------------------------------------------------- the linear algebra
def _problem_at_start(kind, seed=21, n_cases=4, motion=None, sigma=SIGMA, used=None):
    measurement, _, _ = two_part_scene(kind, np.random.default_rng(seed), n_cases=n_cases)
    points = _noisy(measurement, np.random.default_rng(seed + 1))
    points, used, sigma = _estimate._check_marks(points, used, sigma, ("s1", "s2"))
    cases, active, shapes, (R_w1, t_w1), (R_1_2, t_1_2), ref, start = _estimate._closed_form_start(
        kind, points, used, sigma, 0, ("s1", "s2"), None, None
    )
    motion = MOTIONS[motion or kind]
    problem = _estimate._problem(motion, points, used, sigma, cases, active)
    own = (shapes[0][active[0]], shapes[1][active[1]])
    state = _estimate.initial_state(motion, own, R_w1, t_w1, R_1_2, t_1_2, start, ref)
    return problem, _model.in_part_frames(state)


#: Weights that differ between a mark's axes, and a mark left out in one load case (S1's and S2's):
#: each mark's rows are its weights times S1's rotation (``_model.jacobian_blocks``).
_ANISOTROPIC = {"sigma": np.array([0.02, 0.035, 0.012])}


def _with_a_mark_left_out(n_cases=4):
    used = np.ones((n_cases, 2, 4), dtype=bool)
    used[1, 0, 2] = used[2, 1, 3] = False
    return {**_ANISOTROPIC, "used": used}


@pytest.mark.parametrize("kind, weights", [*((k, "equal") for k in [*ML_TYPES, "free"]),
                                           ("spherical", "by axis"), ("universal", "by axis")])  # fmt: skip
def test_jacobian_equals_central_differences(kind, weights):
    options = {} if weights == "equal" else _with_a_mark_left_out()
    problem, state = _problem_at_start("spherical" if kind == "free" else kind, motion=kind, **options)
    bases = (_model.shape_basis(state.shapes[0]), _model.shape_basis(state.shapes[1]))
    _, A, B = _model.jacobians(problem, state, bases)
    g_scale, x_scale = _solver.step_scales(problem, state, B.shape[-1])
    L, n_l, n_g = problem.n_cases, A.shape[-1], B.shape[-1]

    def moved(dg, dx):
        return _model.residuals(problem, _model.retract(problem.motion, state, bases, dg, dx))

    # Step 1e-6 of each unknown's scale: truncation (1e-6)^2, rounding 1e-12 / 1e-6 of the columns.
    for k in range(n_g):
        dg = np.zeros(n_g)
        dg[k] = 1e-6 * g_scale[k]
        column = (moved(dg, np.zeros((L, n_l))) - moved(-dg, np.zeros((L, n_l)))) / (2 * dg[k])
        assert np.abs(column - B[..., k]).max() <= 1e-6 * np.abs(B[..., k]).max(), f"global column {k}"
    for k in range(n_l):
        dx = np.zeros((L, n_l))
        dx[:, k] = 1e-6 * x_scale[k]
        column = (moved(np.zeros(n_g), dx) - moved(np.zeros(n_g), -dx)) / (2 * dx[0, k])
        assert np.abs(column - A[..., k]).max() <= 1e-6 * np.abs(A[..., k]).max(), f"load-case column {k}"


@pytest.mark.parametrize("kind", ML_TYPES)
def test_schur_information_equals_the_dense_one(kind):
    problem, state = _problem_at_start(kind)
    neq, bases = _solver.evaluate(problem, state)
    _, A, B = _model.jacobians(problem, state, bases)
    L, n_r, n_l = A.shape
    dense = np.zeros((L * n_r, L * n_l + B.shape[-1]))
    for l in range(L):  # the block-arrow Jacobian, written out
        dense[l * n_r : (l + 1) * n_r, l * n_l : (l + 1) * n_l] = A[l]
    dense[:, L * n_l :] = B.reshape(L * n_r, -1)
    H = dense.T @ dense
    d = 1.0 / np.sqrt(np.diag(H))  # equilibrated first: rad and mm columns differ by 1e4
    covariance = d[:, None] * np.linalg.inv(d[:, None] * H * d) * d
    S, X = _solver.reduced_information(neq)
    expected = np.linalg.inv(covariance[L * n_l :, L * n_l :])
    assert np.linalg.norm(S - expected) <= 1e-9 * np.linalg.norm(expected)
    # The cross-covariance of a load case's unknowns with the global ones: -X_l cov(g).
    C_gg = np.linalg.inv(S)
    l = 2
    cross = covariance[l * n_l : (l + 1) * n_l, L * n_l :]
    assert np.linalg.norm(-X[l] @ C_gg - cross) <= 1e-9 * np.linalg.norm(cross)


def _dense(A, B):
    """The block-arrow Jacobian (L n_r, L n_l + n_g) written out: each load case's own columns, then
    the global ones."""
    L, n_r, n_l = A.shape
    dense = np.zeros((L * n_r, L * n_l + B.shape[-1]))
    for l in range(L):
        dense[l * n_r : (l + 1) * n_r, l * n_l : (l + 1) * n_l] = A[l]
    dense[:, L * n_l :] = B.reshape(L * n_r, -1)
    return dense


@pytest.mark.parametrize("kind", ML_TYPES)
def test_normal_equations_by_part_are_the_dense_jacobians_products(kind):
    """The normal equations assembled from each part's own rows (its zero blocks left out) against
    ``J^T J`` and ``J^T e`` of the whole Jacobian written out, weights by axis, a mark left out."""
    problem, state = _problem_at_start(kind, **_with_a_mark_left_out())
    neq, bases = _solver.evaluate(problem, state)
    e, A, B = _model.jacobians(problem, state, bases)
    L, _, n_l = A.shape
    J = _dense(A, B)
    H, b = J.T @ J, J.T @ e.ravel()
    scale = np.abs(H).max()
    for l in range(L):
        own = slice(l * n_l, (l + 1) * n_l)
        assert np.abs(neq.H_ll[l] - H[own, own]).max() <= 1e-13 * scale
        assert np.abs(neq.H_lg[l] - H[own, L * n_l :]).max() <= 1e-13 * scale
        assert np.abs(neq.b_l[l] - b[own]).max() <= 1e-13 * np.abs(J).max() * np.abs(e).max() * len(e[0])
    assert np.abs(neq.H_gg - H[L * n_l :, L * n_l :]).max() <= 1e-13 * scale
    assert neq.cost == pytest.approx(float(e.ravel() @ e.ravel()), rel=1e-13)


@pytest.mark.parametrize("kind", ["spherical", "revolute", "spherical_translational"])
@pytest.mark.parametrize("block, budget", [(None, None), (2, 0), (3, 10**9)])
def test_blocked_step_equals_the_dense_damped_step(kind, block, budget, monkeypatch):
    """The Levenberg-Marquardt step by elimination of the load cases (Cholesky per load case),
    block by block of load cases (one block; blocks of 2 with nothing kept between the passes; of
    3, all kept), is the step of the whole damped system solved at once (``H + lam diag(H)``), and
    its predicted decrease that of the dense undamped model."""
    problem, state = _problem_at_start(kind)
    _, bases = _solver.evaluate(problem, state)
    e, A, B = _model.jacobians(problem, state, bases)
    J = _dense(A, B)
    H, b = J.T @ J, J.T @ e.ravel()
    L, n_l = A.shape[0], A.shape[-1]
    blocks = _solver.case_blocks(L, block)
    assert len(blocks) == (1 if block is None else -(-L // block))
    if budget is not None:
        monkeypatch.setattr(_solver, "CACHE_BYTES", budget)
    for lam in (1e-6, 1e-2):
        equations = _solver.block_equations(problem, state, bases)
        sums = _solver.block_sums(equations, blocks)
        damped = H + lam * np.diag(np.diag(H))
        d = 1.0 / np.sqrt(np.diag(damped))  # equilibrated: rad and mm columns differ by 1e4
        step = -d * np.linalg.solve(d[:, None] * damped * d, d * b)
        dg, dx, predicted = _solver.blocked_step(equations, blocks, sums, lam)
        assert np.abs(dg - step[L * n_l :]).max() <= 1e-8 * np.abs(step[L * n_l :]).max()
        assert np.abs(dx.ravel() - step[: L * n_l]).max() <= 1e-8 * np.abs(step[: L * n_l]).max()
        full = np.concatenate([dx.ravel(), dg])
        assert predicted == pytest.approx(-(2.0 * b @ full + full @ H @ full), rel=1e-9)


def test_inverse_cholesky_factors_the_inverse_and_elimination_falls_back_to_lu():
    rng = np.random.default_rng(3)
    J = rng.normal(size=(5, 12, 7)) * np.logspace(0, 4, 7)  # columns of different scales
    H = np.swapaxes(J, 1, 2) @ J
    K = _solver.inverse_cholesky(H)
    assert np.all(np.triu(K, 1) == 0.0)
    inverse = np.linalg.inv(H)
    assert np.abs(np.swapaxes(K, 1, 2) @ K - inverse).max() <= 1e-10 * np.abs(inverse).max()
    right = rng.normal(size=(5, 7, 3))
    indefinite = H.copy()
    indefinite[2] -= 2.0 * np.linalg.eigvalsh(H[2])[0] * np.eye(7)  # one eigenvalue below zero
    with pytest.raises(np.linalg.LinAlgError):
        _solver.inverse_cholesky(indefinite)
    for matrices in (H, indefinite):
        X, products = _solver.eliminated(matrices, right)
        expected = np.linalg.solve(matrices, right)
        assert np.abs(X - expected).max() <= 1e-9 * np.abs(expected).max()
        summed = np.einsum("lia,lib->ab", right, expected)
        for got in (products, _solver.eliminated_products(matrices, right)):
            assert np.abs(got - summed).max() <= 1e-9 * np.abs(summed).max()


@pytest.mark.parametrize("kind, weights", [("spherical", "equal"), ("spherical_translational", "equal"),
                                           ("universal", "equal"), ("spherical", "by axis")])  # fmt: skip
def test_noise_information_is_its_sigma_points_one_at_a_time(kind, weights):
    """The noise information against its definition evaluated plainly: each sigma point ``+-
    sqrt(n) L_l[:, i]`` (``L_l`` the Cholesky factor of the marginal ``H_ll^-1`` of the moving
    coordinates) applied to the state, and the reduced information of the dense Jacobian there
    (S1's rows, which the sigma points do not move with equal weights, and the load cases stacked,
    in the fast path)."""
    options = {} if weights == "equal" else _ANISOTROPIC
    problem, state = _problem_at_start(kind, n_cases=6, **options)
    neq, bases = _solver.evaluate(problem, state)
    moving = _solver.information_coordinates(problem)
    S = _solver.reduced_information(neq)[0]
    chol = np.linalg.cholesky(np.linalg.inv(neq.H_ll)[:, moving][:, :, moving])
    n, (L, n_l) = len(moving), neq.b_l.shape
    n_g = len(S)
    total = np.zeros_like(S)
    for i in range(n):
        for sign in (1.0, -1.0):
            dx = np.zeros((L, n_l))
            dx[:, moving] = sign * np.sqrt(n) * chol[:, :, i]
            moved = _model.retract(problem.motion, state, bases, np.zeros(n_g), dx)
            _, A, B = _model.jacobians(problem, moved, bases)
            H = _dense(A, B).T @ _dense(A, B)
            d = 1.0 / np.sqrt(np.diag(H))
            covariance = d[:, None] * np.linalg.inv(d[:, None] * H * d) * d
            total += np.linalg.inv(covariance[L * n_l :, L * n_l :])
    expected = total / (2 * n) - S
    got = _solver.noise_information(problem, state, bases, neq)
    # In the metric of the information (the noise share's): C^-1 X C^-T, C C^T = S.
    d = 1.0 / np.sqrt(np.diag(S))
    C = np.linalg.cholesky(d[:, None] * S * d)

    def whitened(X):
        return np.linalg.norm(np.linalg.solve(C, np.linalg.solve(C, d[:, None] * X * d).T), 2)

    # rounding: the two ways to the information agree to 1e-10 of it or better, and so does its excess
    assert whitened(got - expected) <= 1e-8
    assert whitened(expected) > 1e-6  # the excess itself (a noise share of 2e-5 to 4e-5 here)


@pytest.mark.parametrize("kind", ["spherical", "spherical_translational"])
def test_noise_information_is_the_monte_carlo_excess_of_the_information(kind):
    """The information's excess that noise of the per-load-case unknowns makes (sigma points) is
    the mean, over draws of that noise (``x_l + n_l``, ``n_l ~ N(0, H_ll^-1)``, antithetic pairs so
    that the odd orders cancel), of ``S(x + n) - S(x)``; in the trace against ``S``, within 4
    standard errors of the Monte Carlo mean (itself under a fifth of the excess: the test has power)."""
    problem, state = _problem_at_start(kind, n_cases=6)
    neq, bases = _solver.evaluate(problem, state)
    S = _solver.reduced_information(neq)[0]
    S_inv = np.linalg.inv(S)
    chol = np.linalg.cholesky(np.linalg.inv(neq.H_ll))
    rng = np.random.default_rng(5)

    def information(dx):
        moved = _model.retract(problem.motion, state, bases, np.zeros(len(S)), dx)
        return _solver.reduced_information(
            _solver.normal_equations(*_model.jacobians(problem, moved, bases))
        )[0]

    samples = []
    for _ in range(400):
        n = (chol @ rng.normal(size=chol.shape[:2])[..., None])[..., 0]
        excess = 0.5 * (information(n) + information(-n)) - S
        samples.append(np.trace(S_inv @ excess))
    mean, stderr = np.mean(samples), np.std(samples, ddof=1) / np.sqrt(len(samples))
    predicted = np.trace(S_inv @ _solver.noise_information(problem, state, bases, neq))
    assert stderr < 0.2 * abs(predicted)
    assert abs(mean - predicted) <= 4 * stderr, f"{mean:.4g} +- {stderr:.2g} vs {predicted:.4g}"


def test_free_fits_normal_equations_are_those_of_central_differences():
    """Each part's free-fit blocks (poses eliminated per load case, the reference pose held) against
    ``J^T J`` and ``J^T e`` of a central-difference Jacobian of its residuals: weights by axis, a
    mark left out in one load case."""
    measurement, _, _ = two_part_scene("spherical", np.random.default_rng(61), n_cases=4)
    points = _noisy(measurement, np.random.default_rng(62))
    L, P, M, _ = points.shape
    w = np.broadcast_to(1.0 / np.array([0.02, 0.035, 0.012]), points.shape).copy()
    w[2, 1, 3] = 0.0
    fit = fit_poses(points[0][None], points)
    R, t, shape = fit.R_world_part, fit.t_world_part, points[0] + 0.01
    e, (H_ll, H_lg, H_gg, b_l, b_g) = _free._normal_equations(points, w, R, t, shape, 0)

    def residuals(p, unknowns):  # part p's residuals at its poses (cases 1..L-1) and shape moved
        poses, d_shape = unknowns[: 6 * (L - 1)].reshape(L - 1, 6), unknowns[6 * (L - 1) :].reshape(M, 3)
        R_p, t_p = R.copy(), t.copy()
        R_p[1:, p] = exp_rotations(poses[:, :3]) @ R[1:, p]
        t_p[1:, p] = t[1:, p] + poses[:, 3:]
        moved = shape.copy()
        moved[p] = shape[p] + d_shape
        return _free._normal_equations(points, w, R_p, t_p, moved, 0)[0][:, p].ravel()

    n = 6 * (L - 1) + 3 * M
    for p in range(P):
        columns = []
        for k in range(n):
            step = np.zeros(n)
            step[k] = 1e-6 if k % 6 < 3 and k < 6 * (L - 1) else 1e-4  # rad, mm
            columns.append((residuals(p, step) - residuals(p, -step)) / (2 * step[k]))
        J = np.array(columns).T  # (L M 3, n)
        H, b = J.T @ J, J.T @ e[:, p].ravel()
        scale = np.abs(H).max()
        for l in range(1, L):
            own = slice(6 * (l - 1), 6 * l)
            assert np.abs(H_ll[l, p] - H[own, own]).max() <= 1e-6 * scale
            assert np.abs(H_lg[l, p].reshape(6, -1) - H[own, 6 * (L - 1) :]).max() <= 1e-6 * scale
            assert np.abs(b_l[l, p] - b[own]).max() <= 1e-6 * np.abs(b).max()
        assert np.abs(H_lg[0, p]).max() == 0.0  # the reference pose is held
        blocks = np.zeros((M, 3, M, 3))
        blocks[np.arange(M), :, np.arange(M), :] = H_gg[p]
        assert np.abs(blocks.reshape(3 * M, 3 * M) - H[6 * (L - 1) :, 6 * (L - 1) :]).max() <= 1e-6 * scale
        assert np.abs(b_g[p].ravel() - b[6 * (L - 1) :]).max() <= 1e-6 * np.abs(b).max()


def _one_at_a_time_jacobian(problem, one, bases, near):
    """The reported quantities' Jacobian by central differences, one unknown at a time: each
    moved state retracted and re-expressed in its part frames on its own (the reference for the
    batched differences of ``_estimate._covariances``)."""
    motion = problem.motion
    n_g = sum(b.shape[-1] for b in bases) + len(motion.free)
    g_scale, x_scale = _solver.step_scales(problem, one, n_g)
    steps = _estimate._FD_STEP * np.concatenate([g_scale, x_scale])
    nominal = _estimate._reported(motion, one, near)
    columns = []
    for k, h in enumerate(steps):
        values = []
        for sign in (1.0, -1.0):
            delta = np.zeros(len(steps))
            delta[k] = sign * h
            moved = _model.in_part_frames(_model.retract(motion, one, bases, delta[:n_g], delta[None, n_g:]))
            reported = _estimate._reported(motion, moved, near)
            values.append([_estimate._flatten(v, n) for v, n in zip(reported, nominal)])
        columns.append([(up - down) / (2 * h) for up, down in zip(*values)])
    return [np.array(c).T for c in zip(*columns)], n_g


@pytest.mark.parametrize("kind", ML_TYPES)
def test_covariances_equal_dense_inverse_through_one_at_a_time_differences(kind):
    """The covariances of the reported quantities against an independent computation: the dense
    information of the block-arrow Jacobian inverted whole, carried through a Jacobian of central
    differences taken one unknown at a time (the batched differences must agree to 1e-6)."""
    problem, state = _problem_at_start(kind, n_cases=6)
    solution = _solver.solve(problem, state)
    state, neq, bases = solution.state, solution.normal, solution.bases
    near = _estimate._default_near(problem.motion, state, 0)
    report, parts, determined = _estimate._covariances(problem, state, neq, bases, 0, near, 1.0)
    assert determined
    _, A, B = _model.jacobians(problem, state, bases)
    L, n_r, n_l = A.shape
    dense = np.zeros((L * n_r, L * n_l + B.shape[-1]))
    for l in range(L):
        dense[l * n_r : (l + 1) * n_r, l * n_l : (l + 1) * n_l] = A[l]
    dense[:, L * n_l :] = B.reshape(L * n_r, -1)
    H = dense.T @ dense
    d = 1.0 / np.sqrt(np.diag(H))
    full = d[:, None] * np.linalg.inv(d[:, None] * H * d) * d
    order = np.r_[L * n_l : len(H), 0:n_l]  # the global unknowns, then the reference load case's
    C = full[np.ix_(order, order)]
    (G_p, G_r), n_g = _one_at_a_time_jacobian(problem, state.case(0), bases, near)
    expected_report = G_r @ C @ G_r.T
    expected_parts = G_p[:, :n_g] @ C[:n_g, :n_g] @ G_p[:, :n_g].T
    for got, expected in ((report.matrix, expected_report), (parts.matrix, expected_parts)):
        assert np.linalg.norm(got - expected) <= 1e-6 * np.linalg.norm(expected)


def test_batched_part_frames_are_the_part_frames_of_each_shape():
    """Shapes of every kind in one batch: generic, with tied moments (a square: the axes from the
    marks) and symmetric (a vanishing third moment: the signs from the marks)."""
    rng = np.random.default_rng(7)
    square = np.array([[1.0, 1.0, 0.0], [-1.0, 1.0, 0.0], [-1.0, -1.0, 0.0], [1.0, -1.0, 0.0]]) * 40.0
    symmetric = np.array([[60.0, 0, 0], [-60.0, 0, 0], [0, 30.0, 0], [0, -30.0, 0]]) + 5.0
    shapes = np.stack([rng.normal(scale=50.0, size=(4, 3)), square, symmetric, rng.normal(size=(4, 3))])
    m, axes = _model.part_frames(shapes)
    for k, shape in enumerate(shapes):
        m_k, axes_k = part_frame(shape)
        assert np.allclose(m[k], m_k, rtol=0, atol=1e-12) and np.allclose(axes[k], axes_k, rtol=0, atol=1e-12)


# ------------------------------------------------------------------------------- the gauge
@pytest.mark.parametrize("kind", ML_TYPES)
def test_joint_in_its_parts_frames_does_not_depend_on_the_reference(kind):
    measurement, _, _ = two_part_scene(kind, np.random.default_rng(31))
    points = _noisy(measurement, np.random.default_rng(32))
    # iterated to the rounding (tolerance=0): the gauge, not the convergence test, is checked here
    fits = [fit_joint(kind, points, sigma_mm=SIGMA, reference=r, tolerance=0.0) for r in (0, 4)]
    assert all(f.converged for f in fits)
    for first, second in zip(*(f.part_params for f in fits)):
        for key in ("location", "axis", "axis2"):
            a, b = getattr(first, key), getattr(second, key)
            assert (a is None) == (b is None)
            if a is not None:
                assert np.abs(a - b).max() < 1e-9, key
    for p in (0, 1):
        assert np.abs(fits[0].shapes[p] - fits[1].shapes[p]).max() < 1e-9
    # The reporting frames differ: S1's pose in load case 4 seen from its pose in load case 0.
    assert fits[0].cost == pytest.approx(fits[1].cost, rel=1e-10)


def test_part_frame_rule_on_a_shape_with_known_axes():
    rng = np.random.default_rng(41)
    R = rotations_about(rng.normal(size=3), np.array([0.7]))[0]
    local = np.array([[40.0, 1.0, 0.0], [-25.0, 10.0, 2.0], [-10.0, -16.0, -3.0], [-5.0, 5.0, 1.0]])
    local -= local.mean(axis=0)
    _, V = np.linalg.eigh(local.T @ local)  # the exact principal axes of the local marks
    shape = local @ R.T + [100.0, -50.0, 20.0]
    centroid, axes = part_frame(shape)
    assert np.allclose(centroid, [100.0, -50.0, 20.0])
    for k, column in enumerate(V[:, ::-1].T):
        assert _angle(axes[:, k], R @ column) < 1e-9
    in_frame = (shape - centroid) @ axes
    assert np.all(np.sum(in_frame[:, :2] ** 3, axis=0) > 0)


def test_part_frame_rule_on_a_square_takes_its_axes_from_the_marks():
    # A square has two equal moments and no third moment: x points to mark 0 (within the tied plane),
    # y towards the first mark off x, z = x cross y.
    square = np.array([[10.0, 0.0, 0.0], [0.0, 10.0, 0.0], [-10.0, 0.0, 0.0], [0.0, -10.0, 0.0]])
    centroid, axes = part_frame(square + 5.0)
    assert np.allclose(centroid, 5.0)
    assert np.allclose(axes, np.eye(3), atol=1e-12)


# ------------------------------------------------------------------------------- missing marks
def test_a_masked_sample_is_the_sample_deleted():
    measurement, _, _ = two_part_scene("revolute", np.random.default_rng(51))
    points = _noisy(measurement, np.random.default_rng(52))
    deleted = points.copy()
    deleted[3, 1, 2] = np.nan
    masked = points.copy()
    masked[3, 1, 2] = [1e4, -1e4, 1e4]  # a wild value: the mask must keep it out
    used = np.ones(points.shape[:3], dtype=bool)
    used[3, 1, 2] = False
    a = fit_joint("revolute", deleted, sigma_mm=SIGMA)
    b = fit_joint("revolute", masked, used, sigma_mm=SIGMA)
    full = fit_joint("revolute", points, sigma_mm=SIGMA)
    for key in ("location", "axis"):
        assert np.abs(getattr(a.part_params[0], key) - getattr(b.part_params[0], key)).max() < 1e-9
    assert np.isnan(b.residuals_mm[3, 1, 2])
    assert a.dof == b.dof == full.dof - 3


def test_a_masked_load_case_is_the_load_case_deleted():
    measurement, _, _ = two_part_scene("universal", np.random.default_rng(53))
    points = _noisy(measurement, np.random.default_rng(54))
    used = np.ones(points.shape[:3], dtype=bool)
    used[5, 0, 1:] = False  # one mark of S1 left: the load case drops out
    masked = fit_joint("universal", points, used, sigma_mm=SIGMA)
    deleted = fit_joint("universal", np.delete(points, 5, axis=0), sigma_mm=SIGMA)
    assert not masked.cases[5] and np.isnan(masked.t_world_1[5]).all()
    for first, second in zip(masked.part_params, deleted.part_params):
        for key in ("location", "axis", "axis2"):
            if getattr(first, key) is not None:
                assert np.abs(getattr(first, key) - getattr(second, key)).max() < 1e-9


def _assert_bitwise(a, b, where="result"):
    """Two results equal field by field to the last bit (arrays with their NaNs, nested dataclasses)."""
    if dataclasses.is_dataclass(a):
        assert type(a) is type(b), where
        for f in dataclasses.fields(a):
            _assert_bitwise(getattr(a, f.name), getattr(b, f.name), f"{where}.{f.name}")
    elif isinstance(a, (tuple, list)):
        assert len(a) == len(b), where
        for k, (x, y) in enumerate(zip(a, b)):
            _assert_bitwise(x, y, f"{where}[{k}]")
    elif isinstance(a, dict):
        assert a.keys() == b.keys(), where
        for k in a:
            _assert_bitwise(a[k], b[k], f"{where}[{k!r}]")
    elif isinstance(a, np.ndarray):
        assert a.shape == b.shape and a.tobytes() == np.asarray(b).tobytes(), where
    elif isinstance(a, float) and np.isnan(a):
        assert isinstance(b, float) and np.isnan(b), where
    else:
        assert a == b, where


@pytest.mark.parametrize(
    "kind, options",
    [
        ("spherical", {}),
        ("revolute", {"verdict": "share", "noise": "estimated"}),
        ("cylindrical", {"covariances": False}),
        ("spherical", {"cost_only": True}),
    ],
)
def test_a_fit_solved_then_finished_is_fit_joint_s_to_the_bit(kind, options):
    # identify solves the pairwise fits of the joints solved together and finishes (covariances,
    # verdict, model test) only those whose together fit does not replace theirs: from the marks given
    # again, its problem and normal equations made again at the estimate
    measurement, _, _ = two_part_scene(kind, np.random.default_rng(55), noise_mm=SIGMA)
    points = measurement.points
    used = np.ones(points.shape[:3], dtype=bool)
    used[4, 1, 0] = False
    fitted = fit_joint(kind, points, used, sigma_mm=SIGMA, **options)
    solved = solve_joint(kind, points, used, sigma_mm=SIGMA, **options)
    _assert_bitwise(finish_joint(solved, points, used, sigma_mm=SIGMA), fitted)
    for name in ("params", "shapes", "R_world_1", "t_world_1", "R_1_2", "t_1_2", "iterations", "converged"):
        _assert_bitwise(getattr(solved.start, name), getattr(fitted, name), name)
    # the model test's free cost given when finished: as if given to the fit
    given = fit_joint(kind, points, used, sigma_mm=SIGMA, free_cost=0.5 * fitted.cost, **options)
    placeholder = solve_joint(kind, points, used, sigma_mm=SIGMA, free_cost=float("nan"), **options)
    finished = finish_joint(placeholder, points, used, sigma_mm=SIGMA, free_cost=0.5 * fitted.cost)
    _assert_bitwise(finished, given)
    assert given.model_test.cost_free == 0.5 * fitted.cost != fitted.model_test.cost_free


# ------------------------------------------------------------------------------- the noise model
def test_sigma_per_axis_equal_to_the_scalar_is_the_scalar():
    measurement, _, _ = two_part_scene("spherical", np.random.default_rng(61))
    points = _noisy(measurement, np.random.default_rng(62))
    scalar = fit_joint("spherical", points, sigma_mm=SIGMA)
    per_axis = fit_joint("spherical", points, sigma_mm=[SIGMA] * 3)
    assert np.abs(scalar.params.location - per_axis.params.location).max() < 1e-10
    assert np.allclose(scalar.covariance.matrix, per_axis.covariance.matrix, rtol=1e-8)


def test_covariance_scales_with_the_noise_and_the_estimate_does_not():
    # Every weight halved: the same minimum, four times the inverse information (at the estimate:
    # the excess the noise makes, which grows with the noise, left in).
    measurement, _, _ = two_part_scene("cylindrical", np.random.default_rng(63))
    points = _noisy(measurement, np.random.default_rng(64))
    sigma = np.full(points.shape, SIGMA)
    a = fit_joint("cylindrical", points, sigma_mm=sigma, noise_correction=False)
    b = fit_joint("cylindrical", points, sigma_mm=2 * sigma, noise_correction=False)
    assert np.abs(a.params.location - b.params.location).max() < 1e-9
    assert np.allclose(b.covariance.matrix, 4 * a.covariance.matrix, rtol=1e-6, atol=1e-14)
    assert b.noise_factor == pytest.approx(a.noise_factor / 2, rel=1e-9)
    # With the noise estimated, the covariance no longer depends on the sigma given.
    c = fit_joint("cylindrical", points, sigma_mm=2 * sigma, noise="estimated")
    d = fit_joint("cylindrical", points, sigma_mm=sigma, noise="estimated")
    assert np.allclose(c.covariance.matrix, d.covariance.matrix, rtol=1e-6, atol=1e-14)


def test_anisotropic_noise_weights_the_precise_axis():
    # A tracker 10 times worse along its depth (z): weighting by it gives a smaller error than
    # pretending the noise is isotropic, over the same draws.
    measurement, _, truth = two_part_scene("spherical", np.random.default_rng(65))
    sigma = np.array([0.02, 0.02, 0.2])
    rng = np.random.default_rng(66)
    weighted, flat = [], []
    for _ in range(40):
        points = measurement.points + rng.normal(size=measurement.points.shape) * sigma
        weighted.append(fit_joint("spherical", points, sigma_mm=sigma).params.location[0] - truth["location"])
        flat.append(fit_joint("spherical", points, sigma_mm=0.1).params.location[0] - truth["location"])
    assert np.mean(np.sum(np.square(weighted), axis=1)) < 0.8 * np.mean(np.sum(np.square(flat), axis=1))


# ------------------------------------------------------------------------------- efficiency and coverage
#: Draws per type: each test stays well under 20 s on one core.
DRAWS = 200


@pytest.mark.parametrize("kind", ML_TYPES)
def test_ml_error_is_the_cramer_rao_bound_and_its_95_percent_region_covers(kind):
    """At 9 load cases and 0.02 mm the RMSE over draws is the Cramer-Rao bound.

    Tolerance: for an efficient estimator the error ``e`` is ``N(0, C)``; the mean of ``|e|^2`` over
    N draws has mean ``tr C`` and standard deviation ``sqrt(2 tr(C^2) / N)``, so RMSE / CRB has a
    relative standard deviation ``sqrt(tr(C^2) / (2 N)) / tr(C)`` (1 / sqrt(2 N 3) = 0.029 for an
    isotropic C and N = 200). The test allows 4 of those (a false alarm 6e-5 per type) and
    nothing else: the bias and excess of the ML are O(sigma^2) and negligible at 0.02 mm. The 95%
    region (chi-square, 3 dof for a location, 2 for an axis) must hold the truth in a share that a
    binomial test cannot tell from 95% at 1e-3.
    """
    from scipy.stats import binomtest, chi2

    measurement, _, truth = two_part_scene(kind, np.random.default_rng(100))
    near = measurement.points[0].reshape(-1, 3).mean(axis=0)
    bound = _bound(kind, measurement, truth, near=near)
    name = "location" if truth["location"] is not None else "axis"
    C = bound.covariance.block(name)
    target = getattr(bound.params, name)[0]
    dof = 3 if name == "location" else 2
    rng = np.random.default_rng(200)
    errors, inside = [], 0
    for _ in range(DRAWS):
        fit = fit_joint(kind, _noisy(measurement, rng), sigma_mm=SIGMA, near=near)
        value = getattr(fit.params, name)[0]
        e = value - target if name == "location" or value @ target > 0 else -value - target
        errors.append(e)
        inside += e @ np.linalg.pinv(fit.covariance.block(name)) @ e <= chi2.ppf(0.95, dof)
    rmse = np.sqrt(np.mean(np.sum(np.square(errors), axis=1)))
    ratio = rmse / np.sqrt(np.trace(C))
    relative_sd = np.sqrt(np.trace(C @ C) / (2 * DRAWS)) / np.trace(C)
    assert abs(ratio - 1.0) <= 4 * relative_sd, f"RMSE / CRB {ratio:.3f} (sd {relative_sd:.3f})"
    assert binomtest(int(inside), DRAWS, 0.95).pvalue > 1e-3, f"coverage {inside / DRAWS:.3f}"


@pytest.mark.parametrize("kind", ["spherical", "cylindrical"])
def test_part_frame_covariance_is_the_scatter_of_the_joint_in_its_parts_frames(kind):
    """The joint in S1's part frame moves with the noise of the joint and of the part frame itself
    (a noisy shape has noisy principal axes): over draws, its error from the true joint in the true
    part frame has the bound's covariance. Tolerances as for the reporting frame (above)."""
    from scipy.stats import binomtest, chi2

    measurement, _, truth = two_part_scene(kind, np.random.default_rng(101))
    bound = _bound(kind, measurement, truth)
    C = bound.part_covariance.block("location_1")
    target = bound.part_params[0].location[0]
    rng = np.random.default_rng(201)
    errors, inside = [], 0
    for _ in range(DRAWS):
        fit = fit_joint(kind, _noisy(measurement, rng), sigma_mm=SIGMA)
        e = fit.part_params[0].location[0] - target
        errors.append(e)
        inside += e @ np.linalg.inv(fit.part_covariance.block("location_1")) @ e <= chi2.ppf(0.95, 3)
    ratio = np.sqrt(np.mean(np.sum(np.square(errors), axis=1)) / np.trace(C))
    relative_sd = np.sqrt(np.trace(C @ C) / (2 * DRAWS)) / np.trace(C)
    assert abs(ratio - 1.0) <= 4 * relative_sd, f"RMSE / CRB {ratio:.3f} (sd {relative_sd:.3f})"
    assert binomtest(int(inside), DRAWS, 0.95).pvalue > 1e-3, f"coverage {inside / DRAWS:.3f}"


# ------------------------------------------------------------------------------- the model test
def test_revolute_data_fitted_as_spherical_pass_the_model_test():
    # A hinge is a ball joint whose rotations happen to share an axis: the spherical model holds.
    measurement, _, _ = two_part_scene("revolute", np.random.default_rng(71))
    fit = fit_joint("spherical", _noisy(measurement, np.random.default_rng(72)), sigma_mm=SIGMA)
    assert fit.model_test.distribution == "chi2"
    assert fit.model_test.dof == 3 * 9 - 6
    assert not fit.model_test.rejected, fit.model_test


def test_spherical_data_fitted_as_revolute_fail_the_model_test():
    measurement, _, _ = two_part_scene("spherical", np.random.default_rng(73))
    fit = fit_joint("revolute", _noisy(measurement, np.random.default_rng(74)), sigma_mm=SIGMA)
    assert fit.model_test.rejected
    assert fit.model_test.p_value < 1e-12
    # The misfit shows as noise far above the given sigma.
    assert fit.noise_factor > 10


def test_model_test_with_estimated_noise_is_an_F_test():
    measurement, _, _ = two_part_scene("spherical", np.random.default_rng(75))
    fit = fit_joint(
        "spherical", _noisy(measurement, np.random.default_rng(76)), sigma_mm=1.0, noise="estimated"
    )
    test = fit.model_test
    assert test.distribution == "F" and not test.rejected
    assert test.statistic == pytest.approx(
        ((test.cost - test.cost_free) / test.dof) / (test.cost_free / test.dof_free)
    )


def test_model_test_p_values_are_uniform_on_the_right_model():
    """On correct models the p-value is uniform: its false-alarm rate is its level. A
    Kolmogorov-Smirnov test over 150 draws at a loose 1e-3 level."""
    from scipy.stats import kstest

    measurement, _, _ = two_part_scene("spherical_translational", np.random.default_rng(77))
    rng = np.random.default_rng(78)
    p = [fit_joint("spherical_translational", _noisy(measurement, rng), sigma_mm=SIGMA).model_test.p_value
         for _ in range(150)]  # fmt: skip
    assert kstest(p, "uniform").pvalue > 1e-3


# ------------------------------------------------------------------------------- errors
def test_elastic_joints_have_no_likelihood():
    measurement, _, _ = two_part_scene("spherical", np.random.default_rng(81))
    with pytest.raises(IdentificationError, match="'elastic' has no maximum-likelihood fit.*model error"):
        fit_joint("elastic", measurement.points, sigma_mm=SIGMA)


def test_a_non_positive_sigma_is_refused_naming_the_mark():
    measurement, _, _ = two_part_scene("spherical", np.random.default_rng(82))
    sigma = np.full(measurement.points.shape, SIGMA)
    sigma[2, 1, 3] = 0.0
    with pytest.raises(MeasurementError, match="mark 3 of part 'arm' in load case 2"):
        fit_joint("spherical", measurement.points, sigma_mm=sigma, parts=("body", "arm"))


def test_too_few_load_cases_are_refused():
    measurement, _, _ = two_part_scene("spherical", np.random.default_rng(83), n_cases=2)
    with pytest.raises(IdentificationError, match="both have a pose in 2 load cases"):
        fit_joint("spherical", measurement.points, sigma_mm=SIGMA)
