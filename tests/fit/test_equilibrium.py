"""The poses' derivatives by the implicit function theorem, against finite differences through Newton."""

import copy
import functools

import numpy as np
import pytest
from fit_cases import FZ, RACK, model_with_free

from hardpoints.fit import free_parameters
from hardpoints.fit._equilibrium import (
    Part,
    continuous_perpendiculars,
    direct_entries,
    equilibrium,
    rebase,
    sensitivities,
)
from hardpoints.geometry import rotvecs_from_matrices
from hardpoints.io.model import model_from_document, read_model
from hardpoints.sim._solver import _residual, assemble, stacked

GRID = np.array([[f, r] for f in FZ for r in RACK])


def _differenced_poses(params, asm, u, j):
    """The bodies' equilibrium poses' central difference (L, B - 1, 6) along internal parameter
    ``j`` by a hundredth of its scale, each side solved afresh (Newton from the design position):
    the centres' (mm) and the rotation vectors' rates."""
    h = 1e-2 * params.scales[j]
    plus, minus = u.copy(), u.copy()
    plus[j] += h
    minus[j] -= h
    a = equilibrium(params.apply(plus), GRID, asm.origin, asm.size)
    b = equilibrium(params.apply(minus), GRID, asm.origin, asm.size)
    dc = (a.c - b.c)[:, 1:] / (2 * h)
    dtheta = rotvecs_from_matrices(a.R[:, 1:] @ np.swapaxes(b.R[:, 1:], -1, -2)) / (2 * h)
    return np.concatenate([dc, dtheta], axis=-1)


@pytest.mark.parametrize("elements_only", [False, True])
def test_the_implicit_function_theorem_matches_finite_differences_through_the_solver(elements_only):
    model = model_with_free("mcpherson", ["front_bushing", "bushing_B.radial", "coil_spring.preload"])
    params = free_parameters(model)
    asm = assemble(model)
    u = params.internal(params.values())
    state = equilibrium(model, GRID, asm.origin, asm.size)
    apply = functools.partial(params.apply, elements_only=elements_only)
    dq, _, _ = sensitivities(state, apply, u, params.scales, GRID, lambda m: np.zeros(0))
    for j in (0, 2, 3, 4):  # front_bushing.x and .z, the radial stiffness, the preload
        expected = _differenced_poses(params, asm, u, j)
        scale = np.abs(expected).max()
        assert scale > 1e-3
        np.testing.assert_allclose(dq[..., j], expected, rtol=0, atol=1e-6 * scale)


def test_an_axis_whose_perpendiculars_switch_between_the_two_sides_has_the_derivatives_of_the_solver():
    """The double wishbone's lower pivot axis, ``lower_front - lower_rear = [400, -10, -10]``, has two
    components of equal size: the simulator's rule for the pair of vectors perpendicular to it turns the
    pair by a quarter turn between the two sides of a difference step of ``lower_front.y`` or ``.z``.
    The poses do not depend on the pair; their derivatives through Newton (an independent solver) must
    not either (reading the state's reactions along the other pair, they were 2.5 times the derivative)."""
    model = model_with_free("double-wishbone", ["lower_front", "lower_rear", "upper_front"])
    params = free_parameters(model)
    asm = assemble(model)
    u = params.internal(params.values())
    state = equilibrium(model, GRID, asm.origin, asm.size)
    dq, _, _ = sensitivities(state, params.apply, u, params.scales, GRID, lambda m: np.zeros(0))
    for j in range(len(u)):
        expected = _differenced_poses(params, asm, u, j)
        scale = np.abs(expected).max()
        assert scale > 1e-3, params.names[j]
        np.testing.assert_allclose(dq[..., j], expected, rtol=0, atol=1e-6 * scale, err_msg=params.names[j])


def test_carried_perpendiculars_are_the_same_constraint_continuous_in_the_axis():
    """A side's pair of perpendiculars, carried over from the state's model: orthonormal, perpendicular
    to the side's own axis (the same constraint as the simulator's pair), and within the step of the
    state's pair, where the simulator's rule turned it by a quarter turn."""
    model = model_with_free("double-wishbone", ["lower_front"])
    params = free_parameters(model)
    u = params.internal(params.values())
    k = params.names.index("lower_front.y")
    turned = []
    for step in (1e-3, -1e-3):
        moved = u.copy()
        moved[k] += step
        side_model = params.apply(moved)
        own = assemble(side_model)
        carried = continuous_perpendiculars(own, side_model, model)
        base = assemble(model)
        rows = own.perpendicular.joint == side_model.joints.index(side_model.element("lower_pivot"))
        axis = side_model.element("lower_pivot").axis
        pair = carried.perpendicular.lb[rows]  # (axis, e1) and (axis, e2): the pair is lb
        np.testing.assert_allclose(pair @ pair.T, np.eye(2), atol=1e-12)
        np.testing.assert_allclose(pair @ axis, 0.0, atol=1e-12)
        own_pair = own.perpendicular.lb[rows]
        np.testing.assert_allclose(np.abs(np.linalg.det(own_pair @ pair.T)), 1.0, atol=1e-12)  # one plane
        assert np.abs(pair - base.perpendicular.lb[rows]).max() < 1e-5  # continuous: within the step
        turned.append(np.abs(own_pair - base.perpendicular.lb[rows]).max())
    assert turned[0] < 1e-5 < 0.5 < turned[1]  # the simulator's own pair turns on one side only


def test_rebasing_the_reference_points_keeps_every_element_where_it_is():
    model = model_with_free("mcpherson", ["front_bushing"])
    asm = assemble(model)
    origin = asm.origin + np.random.default_rng(0).normal(scale=50.0, size=asm.origin.shape)
    moved = rebase(asm, origin, asm.size)
    state = equilibrium(model, GRID, asm.origin, asm.size)
    c_moved = np.einsum("lnij,nj->lni", state.R, origin) + state.t  # the same poses, other points
    wrench, g, _ = _residual(asm, state.R, state.c, state.lam, GRID)
    wrench_moved, g_moved, _ = _residual(moved, state.R, c_moved, state.lam, GRID)
    np.testing.assert_allclose(g_moved, g, rtol=0, atol=1e-9)
    np.testing.assert_allclose(wrench_moved[..., :3], wrench[..., :3], rtol=0, atol=1e-6)


def test_a_stacked_residual_is_each_models_own_residual():
    """Three models of one file with other numbers, in one batched residual: each batch entry is
    the residual of its model in its state, as evaluated alone."""
    model = model_with_free("mcpherson", ["front_bushing", "bushing_B.radial", "coil_spring.rate"])
    params = free_parameters(model)
    asm = assemble(model)
    state = equilibrium(model, GRID, asm.origin, asm.size)
    u = params.internal(params.values())
    models = [
        params.apply(u + shift) for shift in ([0, 0, 0, 0, 0], [3.0, -2.0, 1.0, 0.2, 0], [0, 0, 0, 0, -0.3])
    ]
    moved = [rebase(assemble(m), asm.origin, asm.size) for m in models]
    L = len(GRID)

    def tile(x):
        return np.concatenate([x] * len(models))

    wrench, g, J = _residual(stacked(moved, L), tile(state.R), tile(state.c), tile(state.lam), tile(GRID))
    for k, one in enumerate(moved):
        w1, g1, J1 = _residual(one, state.R, state.c, state.lam, GRID)
        assert np.abs(w1).max() > 1.0 or k == 0  # the other models are out of equilibrium here
        np.testing.assert_allclose(wrench[k * L : (k + 1) * L], w1, rtol=1e-13, atol=1e-9)
        np.testing.assert_allclose(g[k * L : (k + 1) * L], g1, rtol=1e-13, atol=1e-12)
        np.testing.assert_allclose(J[k * L : (k + 1) * L], J1, rtol=1e-13, atol=1e-12)


def test_the_parameters_held_as_they_are_are_moved_in_the_assembly_to_the_same_derivatives():
    """A stiffness or a rate is copied into the assembly unchanged; a hardpoint moves elements and
    directions. Moving the first in the assembly's arrays gives the derivatives through the file."""
    model = model_with_free("mcpherson", ["front_bushing", "bushing_B.radial", "coil_spring.rate"])
    params = free_parameters(model)
    asm = assemble(model)
    u = params.internal(params.values())
    direct = direct_entries(params.apply, u, params.scales, params.external, asm.origin, asm.size, _no_probe)
    assert [None if d is None else {k: int(v.sum()) for k, v in d.items()} for d in direct] == [
        None,
        None,
        None,
        {"bushing_stiffness": 2},  # the two radial entries
        {"spring_rate": 1},
    ]
    state = equilibrium(model, GRID, asm.origin, asm.size)
    through_file = sensitivities(state, params.apply, u, params.scales, GRID, _no_probe)
    in_arrays = sensitivities(state, params.apply, u, params.scales, GRID, _no_probe, direct, params.external)
    for a, b in zip(through_file, in_arrays, strict=True):
        np.testing.assert_allclose(b, a, rtol=0, atol=1e-9 * np.abs(a).max(initial=1.0))


def _no_probe(model):
    return np.zeros(0)


def _every_element_kind_named():
    """The mcpherson with hardpoints named by every kind of element: a joint's ``at`` and axis, a
    bushing's centre and axis (the top mount's, from two hardpoints), a spring's seats with a free
    length (its preload follows them), a load's point and direction (from two hardpoints); free: those
    hardpoints, the free length and a stiffness."""
    document = copy.deepcopy(read_model("mcpherson").document)
    spring = next(t for t in document["springs"] if t["name"] == "coil_spring")
    model = read_model("mcpherson")
    length = model.springs[0].design_length
    spring["free_length"] = length + spring.pop("preload") / spring["rate"]
    document["loads"].append(
        {
            "name": "tyre_fx",
            "body": "spindle",
            "at": "contact_patch",
            "direction": ["strut_lower", "top_mount"],
            "input": "fz",
        }
    )
    document["fit"] = {
        "free": [
            "top_mount",
            "strut_lower",
            "spring_lower",
            "contact_patch",
            "coil_spring.free_length",
            "bushing_B.radial",
        ]
    }
    return model_from_document(document, "mcpherson, every element naming a hardpoint")


def test_a_part_of_the_model_spliced_into_the_assembly_gives_the_whole_models_derivatives():
    """A hardpoint's two sides derive and assemble only the elements that name it, spliced into the
    state's assembly; the poses' and probed quantities' derivatives are those through the whole model
    (derived from the file and assembled), and a part that leaves out an element the parameter moves
    is refused (the whole model is derived for it)."""
    model = _every_element_kind_named()
    params = free_parameters(model)
    asm = assemble(model)
    u = params.internal(params.values())
    parts = params.parts()
    names = params.names
    assert parts[names.index("top_mount.x")] == Part(joints=(2,), bushings=(2,), loads=(1,))
    assert parts[names.index("contact_patch.z")] == Part(loads=(0, 1))
    assert parts[names.index("coil_spring.free_length")] == Part(springs=(0,))

    def probe(m):
        return np.concatenate([m.element("strut_slide").axis, m.element("top_mount").centre])

    wrong = list(parts)
    wrong[names.index("top_mount.y")] = Part(joints=(2,), bushings=(2,))  # the load along the strut left out
    direct = direct_entries(
        params.apply, u, params.scales, params.external, asm.origin, asm.size, probe, wrong, params.apply_part
    )
    kinds = [type(d).__name__ for d in direct]
    assert kinds.count("dict") == 1  # the radial stiffness, in the assembly's arrays
    assert direct[names.index("top_mount.y")] is None
    assert all(
        isinstance(d, Part) for k, d in enumerate(direct) if k not in (names.index("top_mount.y"), len(u) - 1)
    )
    state = equilibrium(model, GRID, asm.origin, asm.size)
    through_file = sensitivities(state, params.apply, u, params.scales, GRID, probe)
    spliced = sensitivities(
        state, params.apply, u, params.scales, GRID, probe, direct, params.external, params.apply_part
    )
    for a, b in zip(through_file, spliced, strict=True):
        np.testing.assert_allclose(b, a, rtol=0, atol=1e-9 * np.abs(a).max(initial=1.0))
