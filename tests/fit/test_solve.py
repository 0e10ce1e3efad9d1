"""Weak directions: what the nuisance unknowns explain is projected out, singular combinations named."""

import numpy as np

from hardpoints.fit._solve import readable_basis, weak_directions


def test_two_parameters_with_the_same_effect_give_one_weak_direction():
    rng = np.random.default_rng(0)
    J = rng.normal(size=(60, 3))
    J[:, 1] = J[:, 0]  # parameters 0 and 1 cannot be separated
    keep, weak, _ = weak_directions(J, rng.normal(size=(60, 5)), noise_mm=0.01)
    assert len(weak) == 1 and keep.shape == (3, 2)
    np.testing.assert_allclose(np.abs(weak[0].vector), [1 / np.sqrt(2), 1 / np.sqrt(2), 0.0], atol=1e-12)
    assert weak[0].vector[0] * weak[0].vector[1] < 0
    assert weak[0].sigma == np.inf
    np.testing.assert_allclose(keep.T @ weak[0].vector, 0.0, atol=1e-12)


def test_a_parameter_the_nuisance_unknowns_explain_is_weak():
    rng = np.random.default_rng(1)
    nuisance = rng.normal(size=(60, 4))
    J = rng.normal(size=(60, 2))
    J[:, 1] = nuisance @ [1.0, -2.0, 0.5, 0.0]  # a scene motion does what parameter 1 does
    _, weak, _ = weak_directions(J, nuisance, noise_mm=0.01)
    assert len(weak) == 1
    np.testing.assert_allclose(weak[0].vector, [0.0, 1.0], atol=1e-9)


def test_a_direction_the_noise_hides_is_weak_with_its_sigma():
    rng = np.random.default_rng(2)
    J = rng.normal(size=(60, 2))
    J[:, 1] *= 1e-4  # 1-sigma ~ 0.1 / (1e-4 * sqrt(60)) >> 50 scaled units
    _, weak, _ = weak_directions(J, np.zeros((60, 0)), noise_mm=0.1)
    assert len(weak) == 1
    expected = 0.1 / np.linalg.norm(J[:, 1] - J[:, 0] * (J[:, 0] @ J[:, 1]) / (J[:, 0] @ J[:, 0]))
    np.testing.assert_allclose(weak[0].sigma, expected, rtol=1e-3)


def test_a_readable_basis_gives_each_vector_one_of_the_parameters_that_take_most_part():
    W = np.linalg.qr(np.array([[1.0, 1.0], [1.0, -1.0], [0.0, 0.1], [0.0, 0.0]]))[0]
    B = readable_basis(W)
    np.testing.assert_allclose(B[0] * B[1], 0.0, atol=1e-12)  # each vector holds one of the two pivots
    np.testing.assert_allclose(np.linalg.norm(B, axis=0), 1.0)
    projector = W @ W.T
    np.testing.assert_allclose(projector @ B, B, atol=1e-12)  # the same span
