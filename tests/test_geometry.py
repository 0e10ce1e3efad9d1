"""Rotation vectors: the exponential and logarithm maps against scipy and against each other."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from hardpoints.geometry import cross, matrices_from_rotvecs, norms, rotvecs_from_matrices, skew


def random_rotvecs(rng, n, max_angle):
    axes = rng.normal(size=(n, 3))
    axes /= np.linalg.norm(axes, axis=1, keepdims=True)
    return axes * rng.uniform(0.0, max_angle, (n, 1))


def test_exp_matches_scipy_at_every_angle():
    rng = np.random.default_rng(1)
    phi = random_rotvecs(rng, 500, np.pi)
    assert np.allclose(matrices_from_rotvecs(phi), Rotation.from_rotvec(phi).as_matrix(), atol=1e-14)


def test_log_inverts_exp_from_zero_to_pi():
    rng = np.random.default_rng(2)
    phi = random_rotvecs(rng, 500, np.pi - 1e-6)
    phi[:3] = [[0.0, 0.0, 0.0], [1e-10, -2e-10, 0.0], [0.0, 0.0, np.pi - 1e-9]]
    assert np.allclose(rotvecs_from_matrices(matrices_from_rotvecs(phi)), phi, atol=1e-12)


def test_log_of_a_half_turn_has_the_angle_pi():
    R = matrices_from_rotvecs(np.array([0.0, np.pi, 0.0]))
    assert np.isclose(np.linalg.norm(rotvecs_from_matrices(R)), np.pi)


def test_exp_is_a_proper_rotation_in_batch_shape():
    rng = np.random.default_rng(3)
    R = matrices_from_rotvecs(random_rotvecs(rng, 24, 3.0).reshape(2, 3, 4, 3))
    assert R.shape == (2, 3, 4, 3, 3)
    assert np.allclose(R @ np.swapaxes(R, -1, -2), np.eye(3), atol=1e-14)
    assert np.allclose(np.linalg.det(R), 1.0)


@pytest.mark.parametrize("v", [[1.0, 2.0, 3.0], [-0.5, 0.0, 4.0]])
def test_skew_is_the_cross_product(v):
    w = np.array([0.3, -1.2, 2.0])
    assert np.allclose(skew(np.array(v)) @ w, np.cross(v, w))


@pytest.mark.parametrize("shapes", [((3,), (3,)), ((5, 3), (5, 3)), ((3,), (4, 3)), ((2, 1, 3), (4, 3))])
def test_cross_is_numpys_cross_product_in_every_batch_shape(shapes):
    """Written out, broadcast like numpy's, and for complex arrays (the complex step) too."""
    rng = np.random.default_rng(4)
    a, b = rng.normal(size=shapes[0]), rng.normal(size=shapes[1])
    np.testing.assert_allclose(cross(a, b), np.cross(a, b), rtol=1e-15, atol=1e-15)
    ac = a + 1j * rng.normal(size=shapes[0])
    np.testing.assert_allclose(cross(ac, b), np.cross(ac, b), rtol=1e-15, atol=1e-15)


@pytest.mark.parametrize("shape", [(3,), (7, 3), (4, 5, 3), (6, 2), (0, 3)])
def test_norms_are_numpys_norms_to_the_bit(shape):
    v = np.random.default_rng(3).normal(size=shape) * 10.0 ** np.random.default_rng(4).uniform(-8, 8, shape)
    if v.size:
        v.flat[0] = np.nan  # a missing mark's NaN stays NaN
    expected = np.linalg.norm(v, axis=-1)
    np.testing.assert_array_equal(norms(v), expected)
    np.testing.assert_array_equal(norms(v, keepdims=True), np.linalg.norm(v, axis=-1, keepdims=True))
    assert norms(v, keepdims=True).shape == (*shape[:-1], 1)
