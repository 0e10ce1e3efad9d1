"""The marginal covariance, the determined flags and the names of the weak directions."""

import numpy as np

from hardpoints.fit._identifiability import MAX_SIGMA, identifiability, named_terms
from hardpoints.fit._solve import null_directions


def _nearly_collinear(seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    J = rng.normal(size=(200, 3))
    J[:, 1] = J[:, 0] + 1e-3 * rng.normal(size=200)  # parameters 0 and 1 are hard to tell apart
    return J


def test_the_sigmas_are_marginal_the_closed_form_inverse_not_the_conditional():
    J = _nearly_collinear(0)
    noise = 0.01
    keep, null = null_directions(J, np.zeros((200, 0)))
    judged = identifiability(J, np.zeros((200, 0)), keep, null, noise)
    marginal = noise * np.sqrt(np.diag(np.linalg.inv(J.T @ J)))
    conditional = noise / np.linalg.norm(J, axis=0)  # each parameter with the others held
    np.testing.assert_allclose(judged.sigma, marginal, rtol=1e-8)
    assert judged.sigma[0] > 100 * conditional[0]  # holding the weak direction would hide this
    assert judged.determined.tolist() == [sigma <= MAX_SIGMA for sigma in marginal]


def test_a_weak_direction_inflates_only_the_parameters_it_is_made_of():
    J = _nearly_collinear(1)
    J[:, :2] *= 0.05  # 1-sigma of the difference ~ 0.5 / (0.05 * 1e-3 * sqrt(200)), far above 50
    keep, null = null_directions(J, np.zeros((200, 0)))
    judged = identifiability(J, np.zeros((200, 0)), keep, null, 0.5)
    assert judged.determined.tolist() == [False, False, True]
    assert len(judged.weak) == 1 and np.isfinite(judged.weak[0].sigma)
    assert sorted(named_terms(judged.weak[0].vector)) == [0, 1]
    v = judged.weak[0].vector
    np.testing.assert_allclose(judged.weak[0].sigma, np.sqrt(v @ judged.covariance @ v), rtol=1e-12)


def test_a_null_direction_marks_every_parameter_it_touches_and_only_those():
    rng = np.random.default_rng(2)
    J = rng.normal(size=(100, 4))
    J[:, 2] = 2.0 * J[:, 3]  # parameter 2 does what 2 x parameter 3 does: p2 - 2 p3 is not seen at all
    keep, null = null_directions(J, np.zeros((100, 0)))
    judged = identifiability(J, np.zeros((100, 0)), keep, null, 0.01)
    assert judged.determined.tolist() == [True, True, False, False]
    assert np.isinf(judged.sigma[2:]).all() and np.isfinite(judged.sigma[:2]).all()
    # the seen parameters' sigmas are those of the problem without the unseen combination
    reduced = np.column_stack([J[:, :2], J[:, 3]])
    np.testing.assert_allclose(
        judged.sigma[:2], 0.01 * np.sqrt(np.diag(np.linalg.inv(reduced.T @ reduced)))[:2], rtol=1e-8
    )


def test_a_direction_is_named_by_the_fewest_parameters_that_make_90_percent_of_its_norm():
    v = np.array([0.1, -0.8, 0.5, 0.3, 0.05])
    v /= np.linalg.norm(v)
    named = named_terms(v)
    assert named.tolist() == [1, 2]  # |(0.8, 0.5)| = 0.943 of |v| = 0.99...: 0.95 > 0.9; 0.8 alone is 0.81
    assert np.linalg.norm(v[named]) >= 0.9 > np.linalg.norm(v[named[:-1]])
