"""The noise-made information's elimination by the blocks of the tree of ideal joints.

``_noise_information`` eliminates each sigma point's load-case unknowns branch by branch of the
tree, then the root's pose (``_Reduced``), with the branches that no moved part is on eliminated
once at the estimate. The truth: the dense elimination of the whole ``H_ll`` and ``H_lg`` of the
same parts' rows (``_dense_products``: ``eliminated_products``, one factor of every load case's
``H_ll``; also the fallback where a tree's block is not positive definite), on
the paper's corner rooted at each of its parts in turn (branches one and two joints deep, the
root on one joint or on four).
"""

from __future__ import annotations

import joints_together as jt
import numpy as np
import pytest

from hardpoints.joints._motions import MOTIONS
from hardpoints.kinematics import fit_poses
from hardpoints.likelihood import IdealJoint
from hardpoints.likelihood._mechanism import (
    _dense_products,
    _layout,
    _Model,
    _part_equations,
    _part_information,
    _Reduced,
    _retract,
    _start_state,
    _trees,
    spanning_forest,
)
from hardpoints.likelihood._together_bound import _pairs


@pytest.fixture(scope="module")
def scene():
    return jt.paper_scene()


def _rooted(scene, root: int):
    """fit_mechanism's model of the corner's noise-free marks (0.02 mm) with its tree rooted at
    part ``root``, its state at the truth and the layout of its unknowns."""
    points = np.einsum("lpij,pmj->lpmi", scene.R, scene.marks) + scene.t[:, :, None]
    joints = [
        IdealJoint(j.name, j.kind, (scene.parts[j.parts[0]], scene.parts[j.parts[1]])) for j in scene.joints
    ]
    L, P = points.shape[:2]
    pairs = _pairs(joints, scene.parts)
    forest = spanning_forest(P, pairs, [j.name for j in joints], root)
    active = np.isfinite(points).all(axis=(0, -1))
    fit = fit_poses(points[scene.reference][None], points)
    y = tuple(np.zeros((L, int(a.sum()), 3)) for a in active)
    w = tuple(np.full((L, int(a.sum()), 3), 50.0) for a in active)
    model = _Model(tuple(MOTIONS[j.kind] for j in joints), pairs, forest, y, w)
    starts = [(points[scene.reference, p], fit.R_world_part[:, p], fit.t_world_part[:, p]) for p in range(P)]
    params = {j.name: j.params for j in scene.joints}
    state = _start_state(model, starts, active, [params[j.name] for j in joints], scene.reference)
    return model, state, _layout(model, state)


@pytest.mark.parametrize("root", range(5))
def test_the_tree_elimination_is_the_dense_one(scene, root):
    """For every set of moved parts (none, each alone, each part with its parent's, all), the
    products of 3 copies of the load cases, each moved by its own random step of the joints'
    coordinates (the moved parts' rows at the steps, the others' at the state): the dense
    elimination's, to 1e-12 of their largest."""
    model, state, layout = _rooted(scene, root)
    P, L = len(model.y), len(state.R_root)
    trees, places = _trees(model, layout)
    assert sum(len(t.branches) for t in trees) >= 1
    at_estimate = _part_equations(model, state, layout)
    rng = np.random.default_rng(root)
    k = 3
    steps = np.zeros((k * L, layout.n_x))
    for sl in layout.coordinates:
        steps[:, sl] = 0.05 * rng.standard_normal((k * L, sl.stop - sl.start))
    moved_state = _retract(model, state.tiled(k), layout, np.zeros(layout.n_g), steps)
    parent = {e.child: e.parent for e in model.forest.edges}
    sets = [(), tuple(range(P))] + [(p,) for p in range(P)] + [tuple(sorted({p, parent[p]})) for p in parent]
    for parts in sets:
        moved = frozenset(parts)
        own = _part_information(model, moved_state, layout, parts)
        expected = _dense_products(at_estimate, own, moved, layout, k)
        got = _Reduced(trees, places, at_estimate, moved, L, layout.n_g).products(own, k)
        np.testing.assert_allclose(got, expected, rtol=0, atol=1e-12 * np.abs(expected).max())
