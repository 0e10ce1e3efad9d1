"""What the reduced information of the likelihood depends on (``_solver.information_coordinates``).

A load case's Jacobian is its pose's rotation times a pose-free one (up to a change of basis of the
translation's columns): with equal weights on a mark's three coordinates, the information about the
global unknowns with that load case eliminated is the same at any pose of S1, and only the joint
coordinates move it; with weights that differ between axes, S1's rotation moves it too.
"""

import numpy as np
import pytest
from pairwise_start import problem_at_start

from hardpoints.joints._motions import ML_TYPES
from hardpoints.likelihood import _model, _solver


def _information(problem, state, bases, dx):
    moved = _model.retract(problem.motion, state, bases, np.zeros(sum(b.shape[-1] for b in bases) +
                                                                   len(problem.motion.free)), dx)  # fmt: skip
    return _solver.reduced_information(_solver.normal_equations(*_model.jacobians(problem, moved, bases)))[0]


def _change(problem, state, coordinates, rng):
    """Relative change of the reduced information when each load case's ``coordinates`` move by
    0.3 (rad or mm) at random."""
    bases = (_model.shape_basis(state.shapes[0]), _model.shape_basis(state.shapes[1]))
    n_l = 6 + problem.motion.size
    S = _information(problem, state, bases, np.zeros((problem.n_cases, n_l)))
    dx = np.zeros((problem.n_cases, n_l))
    dx[:, coordinates] = 0.3 * rng.normal(size=(problem.n_cases, len(coordinates)))
    return np.abs(_information(problem, state, bases, dx) - S).max() / np.abs(S).max()


@pytest.mark.parametrize("kind", ML_TYPES)
def test_with_equal_weights_only_the_joint_coordinates_move_the_information(kind):
    problem, state = problem_at_start(kind, n_cases=6)
    rng = np.random.default_rng(3)
    assert list(_solver.information_coordinates(problem)) == list(range(6, 6 + problem.motion.size))
    assert _change(problem, state, [0, 1, 2, 3, 4, 5], rng) < 1e-11  # the pose: rounding only
    assert _change(problem, state, list(range(6, 6 + problem.motion.size)), rng) > 1e-5


def test_with_weights_that_differ_between_axes_the_rotation_moves_the_information_too():
    problem, state = problem_at_start("spherical", n_cases=6)
    axes = np.array([1.0, 0.5, 2.0])  # 1/sigma along x, y, z
    problem = _model.Problem(problem.motion, problem.y, tuple(w * axes for w in problem.w))
    rng = np.random.default_rng(3)
    assert list(_solver.information_coordinates(problem)) == [0, 1, 2, 6, 7, 8]
    assert _change(problem, state, [3, 4, 5], rng) < 1e-11  # the translation never
    assert _change(problem, state, [0, 1, 2], rng) > 1e-3
