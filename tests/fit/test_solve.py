"""Null directions, the gauge's nuisance basis and readable bases of the fit's least squares."""

from dataclasses import dataclass

import numpy as np

from hardpoints.fit._solve import (
    HOLD_SIGMA,
    LEVEL_HOLD_TOLERANCE,
    _times_basis,
    gauge_basis,
    levenberg_marquardt,
    null_directions,
    readable_basis,
    residual_level,
    spans_a_frame,
)
from hardpoints.kinematics import fit_poses


def test_two_parameters_with_the_same_effect_give_one_null_direction():
    rng = np.random.default_rng(0)
    J = rng.normal(size=(60, 3))
    J[:, 1] = J[:, 0]  # parameters 0 and 1 cannot be separated
    keep, null = null_directions(J, rng.normal(size=(60, 5)))
    assert len(null) == 1 and keep.shape == (3, 2)
    np.testing.assert_allclose(np.abs(null[0].vector), [1 / np.sqrt(2), 1 / np.sqrt(2), 0.0], atol=1e-12)
    assert null[0].vector[0] * null[0].vector[1] < 0
    assert null[0].sigma == np.inf
    np.testing.assert_allclose(keep.T @ null[0].vector, 0.0, atol=1e-12)


def test_a_parameter_the_nuisance_unknowns_explain_is_null():
    rng = np.random.default_rng(1)
    nuisance = rng.normal(size=(60, 4))
    J = rng.normal(size=(60, 2))
    J[:, 1] = nuisance @ [1.0, -2.0, 0.5, 0.0]  # a scene motion does what parameter 1 does
    _, null = null_directions(J, nuisance)
    assert len(null) == 1
    np.testing.assert_allclose(null[0].vector, [0.0, 1.0], atol=1e-9)


def test_a_weakly_seen_direction_is_not_null():
    rng = np.random.default_rng(2)
    J = rng.normal(size=(60, 2))
    J[:, 1] *= 1e-4  # seen, if weakly: iterated, judged by the marginal covariance afterwards
    keep, null = null_directions(J, np.zeros((60, 0)))
    assert not null and keep.shape == (2, 2)


def _three_directions(singular_values, rows=42):
    """A Jacobian (rows, 3) with orthonormal columns times ``singular_values`` along the unit axes,
    and an orthonormal complement (rows, rows - 3) of its columns."""
    Q = np.linalg.qr(np.random.default_rng(3).normal(size=(rows, rows)))[0]
    return Q[:, :3] * np.asarray(singular_values), Q[:, 3:]


def test_the_residuals_level_holds_only_a_hardpoint_direction_seen_at_second_order():
    # singular values 1, 1e-3 (the mcpherson's well seen direction, 8e-3 of the largest) and 1e-5 (the
    # double wishbone's spring seats): at the noise none is held (1-sigma 1e-3 / 1e-5 = 100 mm); at a
    # residual of 1 mm both have a 1-sigma above HOLD_SIGMA, and only the second-order one is held
    J, _ = _three_directions([1.0, 1e-3, 1e-5])
    nuisance = np.zeros((42, 0))
    noise, level = 1e-3, 1.0
    assert noise / 1e-5 < HOLD_SIGMA < level / 1e-3 and 1e-5 < LEVEL_HOLD_TOLERANCE < 1e-3
    geometric = np.ones(3, dtype=bool)
    keep, null = null_directions(J, nuisance, noise, geometric)
    assert not null and keep.shape == (3, 3)
    keep, null = null_directions(J, nuisance, noise, geometric, hold_mm=level)
    assert len(null) == 1 and null[0].by_residual and keep.shape == (3, 2)
    np.testing.assert_allclose(null[0].vector, [0.0, 0.0, 1.0], atol=1e-12)
    assert null[0].sigma == noise / null[0].singular_value  # the sigma at the noise, not at the level
    np.testing.assert_allclose(null[0].singular_value, 1e-5, rtol=1e-9)
    # a stiffness direction is never held so, nor at a level below the noise
    _, null = null_directions(J, nuisance, noise, np.array([True, True, False]), hold_mm=level)
    assert not null
    _, null = null_directions(J, nuisance, noise, geometric, hold_mm=noise / 10)
    assert not null


@dataclass
class _Linear:
    """A least squares without nuisance unknowns, ``e(u) = y - G u``, in :class:`Problem`'s terms."""

    G: np.ndarray
    y: np.ndarray
    scales: np.ndarray
    n_marks: int = 0

    @property
    def observations(self):
        return type("Observations", (), {"centroid": np.zeros((0, 3))})

    def nuisance_step(self, dz):
        return np.zeros((0, 3)), np.zeros((0, 6))

    def state(self, u, start=None, load_path=True):
        return np.array(u, dtype=float)

    def residuals(self, state, marks, A, b):
        return (self.y - self.G @ state).reshape(-1, 3)

    def jacobian(self, state, u, marks, A, b):
        return -self.G, np.zeros((len(self.y), 0)), None, None


def test_the_fit_does_not_stop_on_a_direction_held_only_at_the_residuals_level():
    # the data: the truth's image plus a residual no parameter explains (1 mm per coordinate): at the
    # least-squares optimum the residual's level is 1 mm and the direction seen at 1e-5 is held at it
    G, complement = _three_directions([1.0, 0.1, 1e-5])
    truth = np.array([2.0, -3.0, 5.0])
    y = G @ truth + complement @ np.ones(39)
    problem = _Linear(G, y, np.ones(3))
    start = np.zeros(3)
    noise = 1e-6  # noise-free: at the noise the direction is iterated (1-sigma 0.1 mm)
    np.testing.assert_allclose(residual_level(y - G @ truth, 3), 1.0)
    assert HOLD_SIGMA * 1e-5 < 1.0
    solution = levenberg_marquardt(
        problem, start, np.zeros((0, 3)), np.zeros((0, 3, 3)), np.zeros((0, 3)), start, noise,
        geometric=np.ones(3, dtype=bool),
    )  # fmt: skip
    assert solution.converged and not solution.weak
    expected = np.linalg.lstsq(G, y, rcond=None)[0]  # an independent solver: the whole least squares
    np.testing.assert_allclose(solution.u, expected, rtol=0, atol=1e-6)
    np.testing.assert_allclose(expected, truth, atol=1e-9)


def test_a_readable_basis_gives_each_vector_one_of_the_parameters_that_take_most_part():
    W = np.linalg.qr(np.array([[1.0, 1.0], [1.0, -1.0], [0.0, 0.1], [0.0, 0.0]]))[0]
    B = readable_basis(W)
    np.testing.assert_allclose(B[0] * B[1], 0.0, atol=1e-12)  # each vector holds one of the two pivots
    np.testing.assert_allclose(np.linalg.norm(B, axis=0), 1.0)
    projector = W @ W.T
    np.testing.assert_allclose(projector @ B, B, atol=1e-12)  # the same span


def _chassis(seed: int, count: int = 4) -> np.ndarray:
    return np.random.default_rng(seed).uniform(-400.0, 400.0, size=(count, 3))


def test_chassis_marks_moved_in_the_gauge_basis_keep_the_frame_of_their_given_coordinates():
    # any increment in the basis leaves the rigid motion that best carries the marks onto their given
    # coordinates (Procrustes, an independent solver) at the identity: the frame is the given marks'
    given = _chassis(3)
    index = np.array([1, 2, 4, 5])  # among 6 marks (0 and 3 on other bodies), 2 load cases
    basis = gauge_basis(given, index, 6, 2)
    assert basis.shape == (3 * 6 + 12, 3 * 6 + 12 - 6)
    np.testing.assert_allclose(basis.T @ basis, np.eye(basis.shape[1]), atol=1e-12)
    rng = np.random.default_rng(4)
    for _ in range(5):
        increment = basis @ rng.normal(scale=2.0, size=basis.shape[1])  # mm
        moved = given + increment[: 3 * 6].reshape(6, 3)[index]
        assert np.abs(moved - given).max() > 0.5  # the shape changes
        poses = fit_poses(moved[None], given[None])
        np.testing.assert_allclose(poses.R_world_part[0], np.eye(3), atol=1e-12)
        np.testing.assert_allclose(poses.t_world_part[0], 0.0, atol=1e-9)


def test_the_gauge_basis_leaves_out_exactly_the_rigid_motions_of_the_chassis_marks():
    given = _chassis(5)
    index = np.arange(4)
    basis = gauge_basis(given, index, 4, 1)
    rng = np.random.default_rng(6)
    turn, shift = rng.normal(size=3), rng.normal(size=3)
    rigid = np.zeros(3 * 4 + 6)
    rigid[:12] = (np.cross(turn, given - given.mean(axis=0)) + shift).reshape(-1)
    np.testing.assert_allclose(basis.T @ rigid, 0.0, atol=1e-12)
    scene = np.zeros(3 * 4 + 6)
    scene[12:] = rng.normal(size=6)  # the scene motion stays free
    np.testing.assert_allclose(basis @ (basis.T @ scene), scene, atol=1e-12)


def test_collinear_or_too_few_marks_do_not_span_a_frame():
    line = np.outer(np.arange(4.0), [1.0, 2.0, 3.0])
    assert not spans_a_frame(line) and not spans_a_frame(_chassis(7, 2)) and spans_a_frame(_chassis(7, 3))


def test_the_product_with_the_nuisance_basis_is_the_matrix_product():
    """The identity's columns copied and the gauge block multiplied: the same as ``J @ basis``."""
    rng = np.random.default_rng(3)
    K, L = 7, 5
    chassis = np.array([1, 4, 5])
    basis = gauge_basis(rng.normal(size=(3, 3)) * 100.0, chassis, K, L)
    J = rng.normal(size=(40, 3 * K + 6 * L))
    np.testing.assert_allclose(_times_basis(J, basis), J @ basis, rtol=0, atol=1e-12)
    identity = np.eye(3 * K + 6 * L)
    np.testing.assert_array_equal(_times_basis(J, identity), J)
