"""fit_mechanism's finite differences of the reported vectors, taken in one batch of states.

The reference load case's state moved along every unknown, each way, is one batch (``_retract``
with a step per member, ``_moved_states``). The truths: the same retraction one state at a time
(the solver's, one step shared by the load cases), each state's poses down the tree one at a time,
and the closed form of a spherical joint's location on the root part, ``R o1 + t`` (its derivative
along the root's pose and the joint's frame written out by hand). The covariances these differences
make are checked against another model of the tree in ``test_together_bound.py``
(``test_fit_mechanism_on_the_noise_free_marks_reports_the_bound``).
"""

from __future__ import annotations

import joints_together as jt
import numpy as np
import pytest

from hardpoints.geometry import skew
from hardpoints.likelihood import IdealJoint
from hardpoints.likelihood._mechanism import (
    _batched_vectors,
    _differenced,
    _layout,
    _moved_states,
    _poses,
    _retract,
)
from hardpoints.likelihood._model import part_frames
from hardpoints.likelihood._together_bound import _true_state


@pytest.fixture(scope="module")
def tree():
    """The paper's mcpherson corner (noise-free, 9 load cases, 4 ideal joints on a tree rooted at
    the spindle): fit_mechanism's model, its state at the truth and the layout of its unknowns."""
    scene = jt.paper_scene()
    points = np.einsum("lpij,pmj->lpmi", scene.R, scene.marks) + scene.t[:, :, None]
    joints = [
        IdealJoint(j.name, j.kind, (scene.parts[j.parts[0]], scene.parts[j.parts[1]])) for j in scene.joints
    ]
    params = {j.name: j.params for j in scene.joints}
    model, state = _true_state(points, scene.parts, joints, params, scene.reference, 0.02)
    return model, state.case(scene.reference), _layout(model, state)


def _leaves(state) -> list[np.ndarray]:
    """Every array of a state, in a fixed order."""
    out = list(state.shapes)
    for frames in state.frames:
        out += list(frames)
    out += [q for q in state.Q if q is not None] + list(state.s) + [state.R_root, state.t_root]
    return out


def test_the_batched_retraction_is_the_one_state_retraction_of_each_member(tree):
    """Random steps of every unknown, 7 states in one batch: each member, and its poses down the
    tree, are those of its step taken alone (to the rounding)."""
    model, one, layout = tree
    rng = np.random.default_rng(5)
    dg, dx = 1e-3 * rng.standard_normal((7, layout.n_g)), 1e-3 * rng.standard_normal((7, layout.n_x))
    batch = _retract(model, one, layout, dg, dx)
    R, t = _poses(model, batch)
    for k in range(7):
        alone = _retract(model, one, layout, dg[k], dx[k : k + 1])
        for got, expected in zip(_leaves(batch), _leaves(alone), strict=True):
            np.testing.assert_allclose(got[k], expected.reshape(got[k].shape), rtol=0, atol=1e-12)
        R_k, t_k = _poses(model, alone)
        np.testing.assert_allclose(R[k], R_k[0], rtol=0, atol=1e-12)
        np.testing.assert_allclose(t[k], t_k[0], rtol=0, atol=1e-9)


def test_the_batch_starts_with_the_nominal_state_unmoved(tree):
    """The first member is the reference load case's state itself, exactly; without differences
    the batch is that state alone."""
    model, one, layout = tree
    for perturbed in (True, False):
        moved = _moved_states(model, one, layout, one, perturbed)
        assert len(moved.states.R_root) == 1 + 2 * len(moved.steps)
        for got, expected in zip(_leaves(moved.states), _leaves(one), strict=True):
            np.testing.assert_array_equal(got[0], expected.reshape(got[0].shape))
    assert len(_moved_states(model, one, layout, one, False).steps) == 0


def test_the_differences_of_a_spherical_location_on_the_root_are_its_closed_form_derivative(tree):
    """front_ball's S1 is the spindle, the root: its location ``R o1 + t`` in the reporting frame
    moves by ``-R [o1]x omega + delta`` along the root's pose ``(omega, delta)`` and by ``R J1``
    along its frame's origin directions; along every other unknown not at all. The central
    differences of the batch are that derivative to their truncation (h^2 of the step) and
    rounding (1e-16 / h)."""
    model, one, layout = tree
    j = 0
    assert model.pairs[j][0] == model.forest.roots[0] and model.motions[j].name == "spherical"
    moved = _moved_states(model, one, layout, one)
    J1, o1, _, _ = one.frames[j]
    R = one.R_root[0, 0]
    near = np.zeros(3)
    _, report = _batched_vectors(model, moved, j, near)
    nominal, G = _differenced(report, moved.steps)
    np.testing.assert_allclose(nominal["location"], R @ o1 + one.t_root[0, 0], rtol=0, atol=1e-12)
    expected = np.zeros((3, layout.n_g + layout.n_x))
    free = list(model.motions[j].free)
    origin = [free.index(k) for k in (3, 4, 5)]  # o1 <- o1 + J1 theta[3:6]
    expected[:, layout.frames[j].start + np.array(origin)] = R @ J1
    root = layout.n_g + layout.root[0].start
    expected[:, root : root + 3] = -R @ skew(o1)
    expected[:, root + 3 : root + 6] = np.eye(3)
    np.testing.assert_allclose(G, expected, rtol=0, atol=1e-8 * np.abs(expected).max())


def test_the_batch_s_part_frames_are_those_of_every_member(tree):
    """Each part's frame in each member of the batch, taken only where the member moves that
    part's shape, is the frame the rule gives that member's shape (part_frames of the whole batch)."""
    model, one, layout = tree
    moved = _moved_states(model, one, layout, one)
    for p, (m, V) in enumerate(moved.frames):
        m_all, V_all = part_frames(moved.states.shapes[p])
        np.testing.assert_allclose(m, m_all, rtol=0, atol=1e-12)
        np.testing.assert_allclose(V, V_all, rtol=0, atol=1e-14)
        assert np.ptp(V, axis=0).max() > 0  # some members turn the part's frame
