"""Batched absolute orientation, its sensitivities and relative motion against independent constructions."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from hardpoints import kinematics
from hardpoints.geometry import angles_and_axes_from_matrices, matrices_from_rotvecs, rotvecs_from_matrices
from hardpoints.kinematics import COLLINEAR_TOLERANCE, fit_poses, pose_sensitivities, relative_motion


def _random_scene(rng, shape=(5, 3), n_marks=4):
    local = rng.uniform(-100, 100, size=shape[1:] + (n_marks, 3))
    R = (
        Rotation.random(int(np.prod(shape)), random_state=rng.integers(1 << 31))
        .as_matrix()
        .reshape(shape + (3, 3))
    )
    t = rng.uniform(-500, 500, size=shape + (3,))
    world = np.einsum("...ij,...aj->...ai", R, local[None]) + t[..., None, :]
    return local, world, R, t


def _scipy_pose(local, world):
    """The least-squares pose of one part from scipy's ``align_vectors`` (an independent solver)."""
    mean0, mean = local.mean(axis=0), world.mean(axis=0)
    rotation, _ = Rotation.align_vectors(world - mean, local - mean0)
    R = rotation.as_matrix()
    return R, mean - R @ mean0


def test_exact_poses_are_recovered_for_a_batch():
    rng = np.random.default_rng(0)
    local, world, R, t = _random_scene(rng)
    fit = fit_poses(local[None], world)
    assert fit.fitted.all()
    assert np.abs(fit.R_world_part - R).max() < 1e-12
    assert np.abs(fit.t_world_part - t).max() < 1e-9
    assert np.nanmax(fit.residuals) < 1e-9


def test_noisy_poses_match_scipy_align_vectors():
    rng = np.random.default_rng(1)
    local, world, _, _ = _random_scene(rng, shape=(4, 2), n_marks=5)
    world = world + rng.normal(scale=0.05, size=world.shape)
    fit = fit_poses(local[None], world)
    for l in range(4):
        for p in range(2):
            a = world[l, p] - world[l, p].mean(axis=0)
            b = local[p] - local[p].mean(axis=0)
            rotation, _ = Rotation.align_vectors(a, b)
            assert np.abs(fit.R_world_part[l, p] - rotation.as_matrix()).max() < 1e-9


def test_a_mirror_image_gives_a_proper_rotation_not_a_reflection():
    rng = np.random.default_rng(2)
    local = rng.uniform(-100, 100, size=(4, 3))
    mirrored = local * [-1.0, 1.0, 1.0]  # the best orthogonal fit is the reflection itself
    fit = fit_poses(local, mirrored)
    R = fit.R_world_part
    assert np.linalg.det(R) == pytest.approx(1.0)
    assert np.abs(R @ R.T - np.eye(3)).max() < 1e-12
    # It is the best rotation: no other rotation (scipy, an independent solver) fits better.
    rotation, _ = Rotation.align_vectors(mirrored - mirrored.mean(0), local - local.mean(0))
    assert np.abs(R - rotation.as_matrix()).max() < 1e-8
    assert np.nanmax(fit.residuals) > 1.0


def test_missing_marks_use_the_three_left():
    rng = np.random.default_rng(3)
    local, world, R, t = _random_scene(rng, shape=(2, 1))
    world[1, 0, 2] = np.nan
    fit = fit_poses(local[None], world)
    assert fit.fitted.all()
    assert fit.n_marks[1, 0] == 3
    assert np.isnan(fit.residuals[1, 0, 2])
    assert np.abs(fit.R_world_part[1, 0] - R[1, 0]).max() < 1e-12


def test_two_marks_or_collinear_marks_give_no_pose():
    rng = np.random.default_rng(4)
    local, world, _, _ = _random_scene(rng, shape=(2, 1))
    world[0, 0, :2] = np.nan
    line = np.outer(np.arange(4.0), [1.0, 2.0, 3.0])
    fit = fit_poses(np.stack([local[0], line]), np.stack([world[0, 0], line + 5.0]))
    assert not fit.fitted.any()
    assert np.isnan(fit.R_world_part).all()


@pytest.mark.parametrize("n_marks", [3, 4, 7])
def test_exact_poses_of_a_batch_of_many_chunks_are_recovered(n_marks):
    rng = np.random.default_rng(10 + n_marks)
    n_cases = 3 * kinematics._CHUNK_MARKS // (2 * n_marks) + 5  # x 2 parts: three chunks and a bit
    # Far from the origin, as on a car: the fit must not lose digits to the offset.
    local, world, R, t = _random_scene(rng, shape=(n_cases, 2), n_marks=n_marks)
    local = local + [1500.0, -700.0, 400.0]
    world = np.einsum("...ij,...aj->...ai", R, local[None]) + t[..., None, :]
    fit = fit_poses(local[None], world)
    assert fit.fitted.all() and (fit.n_marks == n_marks).all()
    assert np.abs(fit.R_world_part - R).max() < 1e-12
    assert np.abs(fit.t_world_part - t).max() < 1e-9
    assert np.nanmax(fit.residuals) < 1e-9


def test_chunks_broadcasting_and_missing_marks_match_scipy(monkeypatch):
    monkeypatch.setattr(kinematics, "_CHUNK_MARKS", 14)  # 3 poses of 4 marks per chunk
    rng = np.random.default_rng(12)
    n_cases, n_parts, n_marks = 23, 3, 4
    local, world, _, _ = _random_scene(rng, shape=(n_cases, n_parts), n_marks=n_marks)
    world = world + rng.normal(scale=0.05, size=world.shape)
    world[rng.random(world.shape[:-1]) < 0.1] = np.nan  # marks not measured
    local = local.copy()
    local[1, 3, 0] = np.inf  # a reference mark that is unusable in every case
    used = rng.random((2, n_cases, n_parts, n_marks)) > 0.15  # a batch axis that only ``used`` has
    fit = fit_poses(local[None], world, used=used)
    assert fit.R_world_part.shape == (2, n_cases, n_parts, 3, 3)
    assert fit.residuals.shape == (2, n_cases, n_parts, n_marks)
    usable = used & np.isfinite(world).all(axis=-1) & np.isfinite(local).all(axis=-1)
    assert (fit.n_marks == usable.sum(axis=-1)).all()
    assert (fit.fitted == (fit.n_marks >= 3)).all()  # random marks are never collinear
    assert 0 < (~fit.fitted).sum() < fit.fitted.sum()
    assert np.isnan(fit.R_world_part[~fit.fitted]).all() and np.isnan(fit.t_world_part[~fit.fitted]).all()
    assert np.array_equal(np.isnan(fit.residuals), ~(usable & fit.fitted[..., None]))
    for k, l, p in zip(*np.nonzero(fit.fitted)):
        mask = usable[k, l, p]
        R, t = _scipy_pose(local[p][mask], world[l, p][mask])
        assert np.abs(fit.R_world_part[k, l, p] - R).max() < 1e-9
        assert np.abs(fit.t_world_part[k, l, p] - t).max() < 1e-7
        residuals = np.linalg.norm(world[l, p][mask] - local[p][mask] @ R.T - t, axis=-1)
        assert np.abs(fit.residuals[k, l, p][mask] - residuals).max() < 1e-8


def test_small_and_large_chunks_compute_the_same_numbers(monkeypatch):
    # Chunks of at most _GROUPED poses take the minors, the adjugate and the cofactors a group of
    # entries per call on gathered rows, larger ones entry by entry: the same sums of the same
    # products, hence the same bits (mirror images and noisy, missing marks included).
    rng = np.random.default_rng(14)
    local, world, _, _ = _random_scene(rng, shape=(40, 3), n_marks=5)
    scale = np.array([0.02, 2.0, 30.0])[rng.integers(3, size=world.shape[:2])]  # mm, per pose
    world = world + rng.normal(size=world.shape) * scale[..., None, None]
    world[::7] = -world[::7]  # mirror images: the best proper rotation is not the best orthogonal one
    world[rng.random(world.shape[:-1]) < 0.1] = np.nan
    results = []
    for grouped in (0, 10**9):
        monkeypatch.setattr(kinematics, "_GROUPED", grouped)
        fit = fit_poses(local[None], world)
        sensitivities = pose_sensitivities(local[None], world, None, fit.R_world_part, fit.t_world_part)
        results.append((fit.R_world_part, fit.t_world_part, fit.residuals, *sensitivities))
    assert 0 < np.isfinite(results[0][0]).all(axis=(-2, -1)).sum() < 120
    for entry, other in zip(*results, strict=True):
        assert np.array_equal(entry, other, equal_nan=True)


def test_reflection_cases_inside_a_batch_give_the_best_proper_rotations():
    rng = np.random.default_rng(13)
    local, world, _, _ = _random_scene(rng, shape=(30, 1), n_marks=5)
    world = world + rng.normal(scale=0.05, size=world.shape)
    mirror = np.arange(30) % 3 == 0  # every third one measured as a mirror image: H has det < 0
    world[mirror] = world[mirror] * [1.0, -1.0, 1.0]
    fit = fit_poses(local[None], world)
    R = fit.R_world_part[:, 0]
    assert np.allclose(np.linalg.det(R), 1.0, atol=1e-12, rtol=0)
    assert np.abs(R @ np.swapaxes(R, -1, -2) - np.eye(3)).max() < 1e-12
    for l in range(30):
        R_scipy, t_scipy = _scipy_pose(local[0], world[l, 0])
        assert np.abs(R[l] - R_scipy).max() < 1e-9
        assert np.abs(fit.t_world_part[l, 0] - t_scipy).max() < 1e-7
    assert (np.nanmax(fit.residuals[mirror], axis=(1, 2)) > 1.0).all()
    assert (np.nanmax(fit.residuals[~mirror], axis=(1, 2)) < 0.5).all()


def test_a_mirror_with_a_tied_best_rotation_takes_the_svd_and_still_fits_best():
    # A regular tetrahedron's scatter is isotropic; mirrored, H = mu diag(-1, 1, 1) has three equal
    # singular values, and the best rotations form a family (no certificate is possible).
    local = 50.0 * np.array([[1.0, 1, 1], [1, -1, -1], [-1, 1, -1], [-1, -1, 1]])
    mirrored = local * [-1.0, 1.0, 1.0]
    fit, fallback = kinematics._fit_poses(local, mirrored, None)
    assert fallback
    R = fit.R_world_part
    assert np.linalg.det(R) == pytest.approx(1.0)
    H = (local - local.mean(0)).T @ (mirrored - mirrored.mean(0))
    s = np.linalg.svd(H, compute_uv=False)
    assert np.trace(R @ H) == pytest.approx(s[0] + s[1] - s[2], rel=1e-12)  # Umeyama's optimum


def test_nearly_collinear_marks_follow_the_collinearity_rule_and_the_fit_stays_exact():
    rng = np.random.default_rng(14)
    flatness = np.logspace(-8, -1, 57)
    n = len(flatness)
    local = rng.uniform(-100, 100, size=(n, 4, 3))
    local[..., 1:] *= flatness[:, None, None]  # marks close to the x axis
    local += [300.0, -200.0, 50.0]
    s = np.linalg.svd(local - local.mean(axis=1, keepdims=True), compute_uv=False)
    ratio = s[:, 1] / s[:, 0]  # the rule: second singular value of the centred marks over the first
    R = Rotation.random(n, random_state=15).as_matrix()
    t = rng.uniform(-500, 500, size=(n, 3))
    world = np.einsum("nij,naj->nai", R, local) + t[:, None]
    fit, fallback = kinematics._fit_poses(local, world, None)
    clear = np.abs(np.log10(ratio / COLLINEAR_TOLERANCE)) > 0.05
    assert (fit.fitted == (ratio > COLLINEAR_TOLERANCE))[clear].all()
    ok = fit.fitted
    assert ok.sum() > 25 and fallback[ok].any() and not fallback[ok & (ratio > 1e-3)].any()
    # exact data: as exact as the conditioning allows (the turn about the line is ill-determined)
    error = np.abs(fit.R_world_part[ok] - R[ok]).max(axis=(1, 2))
    assert (error < 1e-13 + 4e-15 / ratio[ok]).all()
    noisy = world + rng.normal(scale=0.05, size=world.shape) * flatness[:, None, None]
    fit = fit_poses(local, noisy)
    for i in np.flatnonzero(fit.fitted):
        R_scipy, _ = _scipy_pose(local[i], noisy[i])
        assert np.abs(fit.R_world_part[i] - R_scipy).max() < 1e-12 + 4e-15 / ratio[i]


def test_half_turns_are_recovered():
    rng = np.random.default_rng(16)
    special = [[1.0, 1.0, 0.0], [0.0, 1.0, -1.0], [1.0, -1.0, 1.0]]  # and the coordinate axes
    axes = np.concatenate([np.eye(3), special, rng.normal(size=(20, 3))])
    axes /= np.linalg.norm(axes, axis=1, keepdims=True)
    R = Rotation.from_rotvec(np.pi * axes).as_matrix()
    local = rng.uniform(-100, 100, size=(len(axes), 4, 3))
    t = rng.uniform(-500, 500, size=(len(axes), 3))
    world = np.einsum("nij,naj->nai", R, local) + t[:, None]
    fit = fit_poses(local, world)
    assert np.abs(fit.R_world_part - R).max() < 1e-12
    assert np.abs(fit.t_world_part - t).max() < 1e-9
    noisy = world + rng.normal(scale=0.05, size=world.shape)
    fit = fit_poses(local, noisy)
    for i in range(len(axes)):
        R_scipy, t_scipy = _scipy_pose(local[i], noisy[i])
        assert np.abs(fit.R_world_part[i] - R_scipy).max() < 1e-9
        assert np.abs(fit.t_world_part[i] - t_scipy).max() < 1e-7


def test_ordinary_poses_never_need_the_svd_fallback():
    rng = np.random.default_rng(17)
    for n_marks in (3, 4, 6):
        local, world, _, _ = _random_scene(rng, shape=(500, 4), n_marks=n_marks)
        world = world + rng.normal(scale=0.05, size=world.shape)
        fit, fallback = kinematics._fit_poses(local[None], world, None)
        assert fit.fitted.all()
        assert fallback.mean() < 0.01  # thin triangles (3 marks) may take it, rarely


def _pose_change(fit_plus, fit_minus, h):
    """Central differences of the poses in the convention of ``pose_sensitivities``: (..., 6)."""
    R_minus_T = np.swapaxes(fit_minus.R_world_part, -1, -2)
    # omega from R' = exp([omega]) R: half the rotation vector carrying the '-' pose onto the '+' one
    omega = rotvecs_from_matrices(fit_plus.R_world_part @ R_minus_T) / (2 * h)
    tau = (fit_plus.t_world_part - fit_minus.t_world_part) / (2 * h)
    return np.concatenate([omega, tau], axis=-1)


@pytest.mark.parametrize("noise", [0.05, 3.0])
def test_pose_sensitivities_match_central_differences_of_the_fit(noise, monkeypatch):
    monkeypatch.setattr(kinematics, "_CHUNK_MARKS", 40)  # several chunks
    rng = np.random.default_rng(20)
    n_cases, n_parts, n_marks = 4, 3, 5
    local, world, _, _ = _random_scene(rng, shape=(n_cases, n_parts), n_marks=n_marks)
    local = local + [800.0, -300.0, 200.0]
    world = world + rng.normal(scale=noise, size=world.shape)
    used = rng.random(world.shape[:-1]) > 0.2
    used[..., :3] = True
    world[0, 1, 4] = np.nan
    fit = fit_poses(local[None], world, used)
    assert fit.fitted.all()
    d_local, d_world = pose_sensitivities(local[None], world, used, fit.R_world_part, fit.t_world_part)
    assert d_local.shape == d_world.shape == (n_cases, n_parts, 6, n_marks, 3)
    h = 1e-6
    numeric_local = np.empty_like(d_local)
    numeric_world = np.empty_like(d_world)
    for a in range(n_marks):
        for j in range(3):
            step = np.zeros(3)
            step[j] = h
            # a reference mark is shared by every load case: each pose moves by its own derivative
            plus, minus = local.copy(), local.copy()
            plus[:, a] += step
            minus[:, a] -= step
            change = _pose_change(fit_poses(plus[None], world, used), fit_poses(minus[None], world, used), h)
            numeric_local[..., a, j] = change
            plus, minus = world.copy(), world.copy()
            plus[..., a, :] += step
            minus[..., a, :] -= step
            change = _pose_change(fit_poses(local[None], plus, used), fit_poses(local[None], minus, used), h)
            numeric_world[..., a, j] = change
    usable = used & np.isfinite(world).all(axis=-1)
    for analytic, numeric in ((d_local, numeric_local), (d_world, numeric_world)):
        for rows in (slice(0, 3), slice(3, 6)):  # rotation (rad/mm), translation (mm/mm)
            scale = np.abs(analytic[..., rows, :, :]).max(axis=(-3, -2, -1), keepdims=True)
            error = np.abs(analytic[..., rows, :, :] - numeric[..., rows, :, :]) / scale
            assert error.max() < 1e-6, error.max()
        unused = np.broadcast_to(~usable[..., None, :, None], analytic.shape)
        assert (analytic[unused] == 0).all()


def test_pose_sensitivities_of_rigid_moves_of_the_marks_are_exact():
    rng = np.random.default_rng(21)
    local, world, _, _ = _random_scene(rng, shape=(6, 2), n_marks=4)
    local = local + [600.0, 100.0, -200.0]
    world = world + rng.normal(scale=0.05, size=world.shape)
    fit = fit_poses(local[None], world)
    R, t = fit.R_world_part, fit.t_world_part
    d_local, d_world = pose_sensitivities(local[None], world, None, R, t)
    delta = np.array([0.3, -1.2, 0.7])
    psi = np.array([2e-3, 1e-3, -4e-3])
    # All measured marks shifted by delta: the pose shifts by delta and does not turn.
    expected = np.concatenate([np.zeros(3), delta])
    assert np.abs(np.einsum("...iaj,j->...i", d_world, delta) - expected).max() < 1e-12
    # All measured marks turned by psi about the part's origin t: the pose turns by psi about t.
    move = np.cross(psi, world - t[..., None, :])
    expected = np.concatenate([psi, np.zeros(3)])
    assert np.abs(np.einsum("...iaj,...aj->...i", d_world, move) - expected).max() < 1e-12
    # All reference marks shifted by delta in the part's frame: the part's origin moves by -R delta.
    expected = np.concatenate([np.zeros(R.shape[:-2] + (3,)), -R @ delta], axis=-1)
    assert np.abs(np.einsum("...iaj,j->...i", d_local, delta) - expected).max() < 1e-12
    # All reference marks turned by psi about the part's origin: R' = R exp(-[psi]) = exp(-[R psi]) R.
    move = np.broadcast_to(np.cross(psi, local), d_local.shape[:-3] + local.shape[-2:])
    expected = np.concatenate([-R @ psi, np.zeros(R.shape[:-2] + (3,))], axis=-1)
    assert np.abs(np.einsum("...iaj,...aj->...i", d_local, move) - expected).max() < 1e-12
    # The same directly, through the fit: a finite turn of the reference marks.
    turned = local @ matrices_from_rotvecs(psi).T
    fit_turned = fit_poses(turned[None], world)
    assert np.abs(fit_turned.R_world_part - R @ matrices_from_rotvecs(-psi)).max() < 1e-12


def test_pose_sensitivities_are_nan_without_a_pose_and_zero_for_unused_marks():
    rng = np.random.default_rng(22)
    local, world, _, _ = _random_scene(rng, shape=(3, 1), n_marks=4)
    world[1, 0, :2] = np.nan  # two marks left: no pose
    used = np.ones((3, 1, 4), dtype=bool)
    used[2, 0, 3] = False
    fit = fit_poses(local[None], world, used)
    d_local, d_world = pose_sensitivities(local[None], world, used, fit.R_world_part, fit.t_world_part)
    for d in (d_local, d_world):
        assert np.isnan(d[1]).all()
        assert np.isfinite(d[[0, 2]]).all()
        assert (d[2, 0, :, 3] == 0).all() and (np.abs(d[2, 0, :, :3]).max(axis=(-2, -1)) > 0).all()
    # A pose handed over without a fit (NaN) and collinear marks give NaN too.
    line = np.outer(np.arange(4.0), [1.0, 2.0, 3.0])
    d_local, d_world = pose_sensitivities(line, line + 1.0, None, np.eye(3), np.ones(3))
    assert np.isnan(d_local).all() and np.isnan(d_world).all()
    d_local, d_world = pose_sensitivities(local[0], world[0, 0], None, np.full((3, 3), np.nan), np.zeros(3))
    assert np.isnan(d_local).all() and np.isnan(d_world).all()


def test_relative_motion_carries_points_of_part_2_into_part_1():
    rng = np.random.default_rng(5)
    R1, R2 = Rotation.random(2, random_state=6).as_matrix()
    t1, t2 = rng.normal(size=(2, 3)) * 100
    R_1_2, t_1_2 = relative_motion(R1, t1, R2, t2)
    x_2 = rng.normal(size=3) * 100
    world = R2 @ x_2 + t2
    x_1 = np.linalg.solve(R1, world - t1)  # the world point expressed in part 1's frame
    assert np.abs(R_1_2 @ x_2 + t_1_2 - x_1).max() < 1e-10


def test_rotation_angles_small_and_large():
    angles = np.array([1e-9, 0.3, 3.0])
    axes = np.array([[0, 0, 1.0], [1.0, 0, 0], [0.6, 0.8, 0]])
    R = Rotation.from_rotvec(axes * angles[:, None]).as_matrix()
    found, axes_found = angles_and_axes_from_matrices(R)
    assert np.allclose(found, angles, rtol=1e-6, atol=1e-15)
    assert np.allclose(axes_found[1:], axes[1:], atol=1e-12)
