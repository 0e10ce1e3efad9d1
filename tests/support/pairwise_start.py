"""A joint's likelihood problem at its closed-form start (``fit_joint``'s), on a noisy two-part
scene of :func:`hardpoints.testing.two_part_scene`: shared by the likelihood's test modules."""

from __future__ import annotations

import numpy as np

from hardpoints.joints._motions import MOTIONS
from hardpoints.likelihood import _estimate, _model
from hardpoints.testing import two_part_scene


def problem_at_start(kind: str, n_cases: int = 6, seed: int = 21, sigma: float = 0.02):
    """The scene of ``kind`` over ``n_cases`` load cases (``default_rng(seed)``) with ``sigma`` mm of
    noise (``default_rng(seed + 1)``): its ``Problem`` and the closed-form start, in part frames."""
    measurement, _, _ = two_part_scene(kind, np.random.default_rng(seed), n_cases=n_cases)
    points = measurement.points + np.random.default_rng(seed + 1).normal(
        scale=sigma, size=measurement.points.shape
    )
    points, used, sigmas = _estimate._check_marks(points, None, sigma, ("s1", "s2"))
    cases, active, shapes, (R_w1, t_w1), (R_1_2, t_1_2), ref, start = _estimate._closed_form_start(
        kind, points, used, sigmas, 0, ("s1", "s2"), None, None
    )
    problem = _estimate._problem(MOTIONS[kind], points, used, sigmas, cases, active)
    own = (shapes[0][active[0]], shapes[1][active[1]])
    state = _estimate.initial_state(MOTIONS[kind], own, R_w1, t_w1, R_1_2, t_1_2, start, ref)
    return problem, _model.in_part_frames(state)
