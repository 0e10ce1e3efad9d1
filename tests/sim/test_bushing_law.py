"""The two bushing laws (``docs/simulator.md``, "The bushing formulation") against their definitions.

The truth here is built independently of the solver's geometry: the relative pose's SE(3)
logarithm by scipy's matrix logarithm of the 4x4 homogeneous transform, the mid-frame by scipy's
matrix exponential, the energy's gradient by central differences of the energy computed from that
logarithm.
"""

import copy
import dataclasses

import numpy as np
import pytest
from scipy.linalg import expm, logm

from hardpoints.errors import InputError
from hardpoints.io.model import model_from_document, parse_model, read_model
from hardpoints.sim import BUSHING_LAWS, Equilibrium, SimulationError, residual_wrenches, solve
from hardpoints.sim._solver import assemble, bushing_deflections

CENTRE = np.array([100.0, 200.0, 300.0])

#: One body on one bushing to the ground, loaded by a force at the bushing centre (input f)
#: and a couple about Y (input m, N: two opposite forces 200 mm apart along Z).
ONE_BUSHING = """
name = "one bushing"
ground = "frame"

[inputs]
f = 0.0
m = 0.0

[hardpoints]
centre = [100.0, 200.0, 300.0]
top = [100.0, 200.0, 400.0]
bottom = [100.0, 200.0, 200.0]

[bodies.frame]
[bodies.sleeve]

[[bushings]]
name = "bush"
bodies = ["frame", "sleeve"]
at = "centre"
axis = [1.0, 1.0, 0.0]
axial = 500.0
radial = 1000.0
torsional = 2.0e5
conical = 5.0e5
law = "intrinsic"

[[loads]]
name = "force"
body = "sleeve"
at = "centre"
direction = [0.3, -0.2, 0.9]
input = "f"

[[loads]]
name = "couple_top"
body = "sleeve"
at = "top"
direction = [0.0, 1.0, 0.0]
input = "m"

[[loads]]
name = "couple_bottom"
body = "sleeve"
at = "bottom"
direction = [0.0, -1.0, 0.0]
input = "m"
"""

#: Two moving bodies joined by one bushing, nothing else (the wrenches are evaluated, not solved).
TWO_BODIES = """
name = "two bodies"
ground = "frame"

[inputs]

[hardpoints]
centre = [100.0, 200.0, 300.0]

[bodies.frame]
[bodies.outer]
[bodies.inner]

[[bushings]]
name = "bush"
bodies = ["outer", "inner"]
at = "centre"
axis = [1.0, 1.0, 0.0]
axial = 500.0
radial = 1000.0
torsional = 2.0e5
conical = 5.0e5
law = "LAW"
"""


def skew(v):
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


def homogeneous(R, x):
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = R, x
    return T


def se3_log(T_a, T_b):
    """(rho mm, theta rad): the logarithm of ``T_a^-1 T_b``, by scipy's matrix logarithm."""
    X = np.real(logm(np.linalg.solve(T_a, T_b)))
    return X[:3, 3], np.array([X[2, 1], X[0, 2], X[1, 0]])


def two_bodies(law, swapped=False):
    text = TWO_BODIES.replace("LAW", law)
    if swapped:
        text = text.replace('bodies = ["outer", "inner"]', 'bodies = ["inner", "outer"]')
    return parse_model(text)


def poses(scale, seed=1):
    """(R, t) of frame, outer, inner: the inner body turned by ``scale`` times about 0.6 rad and its
    centre moved ``scale`` times 1 mm off the outer body's, both bodies somewhere in space."""
    rng = np.random.default_rng(seed)
    R_outer = expm(skew(rng.normal(size=3) * 0.3))
    R_inner = expm(skew(scale * np.array([0.6, 0.2, -0.1]))) @ R_outer
    t_outer = np.array([1.0, -2.0, 3.0])
    x_outer = R_outer @ CENTRE + t_outer
    t_inner = x_outer + scale * np.array([0.8, -0.5, 0.3]) - R_inner @ CENTRE
    return np.array([np.eye(3), R_outer, R_inner]), np.array([np.zeros(3), t_outer, t_inner])


def wrenches(model, R, t):
    """(2, 6): the bushing's force (N) and moment (N*mm, about each body's reference point) on the
    two moving bodies at the poses ``R``, ``t`` (frame, outer, inner)."""
    order = [("frame", "outer", "inner").index(name) for name in model.body_names]
    one = np.ones(1)
    eq = Equilibrium(
        model.body_names, R[order][None], t[order][None], np.zeros((1, 0)), one, one, one, one, 0, one
    )
    on = residual_wrenches(model, eq, np.zeros((1, 0)))[0]
    moving = model.body_names[1:]
    return np.array([on[moving.index("outer")], on[moving.index("inner")]])


# ------------------------------------------------------------------------------ the definition
def test_intrinsic_bushing_balances_the_loads_as_its_definition_says():
    """Solved under a force and a couple that turn it beyond 5 degrees, the sleeve's loads balance
    the law computed here by hand: ``(rho, theta) = log(T_a^-1 T_b)`` (scipy's matrix logarithm of
    the sleeves' frames ``(A, x0)`` and ``(R_b A, x_b)``), the stiffness acting in the mid-frame
    ``R_m = A expm(theta / 2)``, the force at the mid-point ``(x0 + x_b) / 2``:
    ``R_m^T F_loads = K_t rho`` and ``R_m^T M_loads(about the mid-point) = K_r theta``."""
    model = parse_model(ONE_BUSHING)
    loads = np.array([[0.0, 500.0], [300.0, 900.0], [-700.0, -400.0]])
    eq = solve(model, loads)
    bushing = model.bushings[0]
    A, k = bushing.R_design_bushing, bushing.stiffness
    for case, (f, m) in enumerate(loads):
        R_b, t_b = eq.R_g_b[case, 1], eq.t_g_b[case, 1]
        x_b = R_b @ CENTRE + t_b
        rho, theta = se3_log(homogeneous(A, CENTRE), homogeneous(R_b @ A, x_b))
        assert np.degrees(np.linalg.norm(theta)) > 5.0  # the formulation matters at these angles
        R_m = A @ expm(skew(0.5 * theta))
        points = np.array([CENTRE, CENTRE + [0, 0, 100.0], CENTRE - [0, 0, 100.0]]) @ R_b.T + t_b
        direction = np.array([0.3, -0.2, 0.9]) / np.linalg.norm([0.3, -0.2, 0.9])
        forces = np.array([f * direction, [0.0, m, 0.0], [0.0, -m, 0.0]])
        moment = np.cross(points - 0.5 * (CENTRE + x_b), forces).sum(axis=0)
        np.testing.assert_allclose(R_m.T @ forces.sum(axis=0), k[:3] * rho, rtol=1e-9, atol=1e-7)
        np.testing.assert_allclose(R_m.T @ moment, k[3:] * theta, rtol=1e-9, atol=1e-5)


@pytest.mark.parametrize("turn", [0.0, 1e-9, 1e-5, 9.99e-4, 1.001e-3, 0.3, 1.5, 3.0])
def test_intrinsic_deflection_is_the_se3_logarithm_at_any_turn(turn):
    """``bushing_deflections`` gives scipy's SE(3) logarithm of the inner sleeve's frame relative to
    the outer one's (the translation in the mid-frame's axes, the rotation vector), on both sides
    of its small-angle series (1e-3 rad) and up to near half a turn."""
    model = two_bodies("intrinsic")
    R, t = poses(1.0)
    axis = np.array([0.6, 0.2, -0.1]) / np.linalg.norm([0.6, 0.2, -0.1])
    R[2] = expm(skew(turn * axis)) @ R[1]
    t[2] = R[1] @ CENTRE + t[1] + np.array([0.8, -0.5, 0.3]) - R[2] @ CENTRE
    asm = assemble(model)
    order = [("frame", "outer", "inner").index(name) for name in model.body_names]
    c = np.einsum("nij,nj->ni", R[order], asm.origin) + t[order]
    u, phi, R_g = bushing_deflections(asm, R[order][None], c[None])
    A = model.bushings[0].R_design_bushing
    rho, theta = se3_log(
        homogeneous(R[1] @ A, R[1] @ CENTRE + t[1]), homogeneous(R[2] @ A, R[2] @ CENTRE + t[2])
    )
    np.testing.assert_allclose(phi[0, 0], theta, rtol=0, atol=1e-12)
    np.testing.assert_allclose(u[0, 0], rho, rtol=0, atol=1e-12)
    np.testing.assert_allclose(R_g[0, 0], R[1] @ A @ expm(skew(0.5 * theta)), rtol=0, atol=1e-12)


# ------------------------------------------------------------------------------ properties
@pytest.mark.parametrize("law", BUSHING_LAWS)
def test_action_and_reaction_balance(law):
    """On two free bodies anywhere, the bushing's forces sum to zero and its moments about a common
    point too: the pair is in equilibrium by itself."""
    model = two_bodies(law)
    R, t = poses(1.0)
    on = wrenches(model, R, t)
    asm = assemble(model)
    order = [("frame", "outer", "inner").index(name) for name in model.body_names]
    c = np.einsum("nij,nj->ni", R[order], asm.origin) + t[order]
    centres = c[[model.body_names.index("outer"), model.body_names.index("inner")]]
    assert np.abs(on[:, :3]).max() > 100.0  # N: a real deflection
    np.testing.assert_allclose(on[:, :3].sum(axis=0), 0.0, atol=1e-9)
    np.testing.assert_allclose((on[:, 3:] + np.cross(centres, on[:, :3])).sum(axis=0), 0.0, atol=1e-7)


def test_intrinsic_law_does_not_depend_on_which_sleeve_is_outer():
    """Swapping the bodies of an intrinsic bushing gives each body the same force and moment (the
    logarithm changes sign, the mid-frame and the mid-point are the same)."""
    R, t = poses(1.0)
    np.testing.assert_allclose(
        wrenches(two_bodies("intrinsic", swapped=True), R, t),
        wrenches(two_bodies("intrinsic"), R, t),
        atol=1e-9,
    )


def test_rotation_vector_law_resolves_the_moment_in_the_outer_sleeves_axes():
    """The rotation-vector law's moment on the inner body is ``-(R_a A) K_r phi``: the outer sleeve's
    axes; with the sleeves swapped it is ``-(R_b A) K_r phi``, turned by the relative rotation, so
    the law depends on which body carries the outer sleeve (torsional and conical stiffness differ)."""
    R, t = poses(1.0)
    model = two_bodies("rotation_vector")
    A, k = model.bushings[0].R_design_bushing, model.bushings[0].stiffness
    _, theta = se3_log(homogeneous(R[1] @ A, CENTRE), homogeneous(R[2] @ A, CENTRE))
    for swapped, axes in ((False, R[1] @ A), (True, R[2] @ A)):
        model = two_bodies("rotation_vector", swapped)
        inner = wrenches(model, R, t)[1]
        x_b = (R[1] if swapped else R[2]) @ CENTRE + (t[1] if swapped else t[2])  # the force's point
        c = assemble(model).origin[model.body_names.index("inner")] @ R[2].T + t[2]
        moment = inner[3:] - np.cross(x_b - c, inner[:3])
        np.testing.assert_allclose(moment, -axes @ (k[3:] * theta), rtol=1e-10, atol=1e-6)


def _energy(model, R, t):
    """The law's energy ``(rho^T K_t rho + theta^T K_r theta) / 2`` (N*mm) from scipy's logarithm:
    the SE(3) one for the intrinsic law; for the rotation-vector law the rotation's logarithm and
    the translation in the outer sleeve's axes."""
    bushing = model.bushings[0]
    A, k = bushing.R_design_bushing, bushing.stiffness
    T_a, T_b = homogeneous(R[1] @ A, R[1] @ CENTRE + t[1]), homogeneous(R[2] @ A, R[2] @ CENTRE + t[2])
    rho, theta = se3_log(T_a, T_b)
    if bushing.law == "rotation_vector":
        rho = (R[1] @ A).T @ (T_b[:3, 3] - T_a[:3, 3])
    return 0.5 * (k[:3] @ rho**2 + k[3:] @ theta**2)


def _energy_gradient(model, R, t, h=1e-6):
    """(6,): minus the energy's derivative by the inner body's increments ``(dc, dtheta)`` (the
    solver's: ``c += dc``, ``R = expm(dtheta) R``), central differences of step ``h``."""
    origin = assemble(model).origin[model.body_names.index("inner")]
    out = np.zeros(6)
    for j in range(6):
        sides = []
        for sign in (1.0, -1.0):
            d = np.zeros(6)
            d[j] = sign * h
            Rp, tp = R.copy(), t.copy()
            Rp[2] = expm(skew(d[3:])) @ R[2]
            tp[2] = R[2] @ origin + t[2] + d[:3] - Rp[2] @ origin
            sides.append(_energy(model, Rp, tp))
        out[j] = -(sides[0] - sides[1]) / (2 * h)
    return out


@pytest.mark.parametrize(("law", "order"), [("rotation_vector", 1), ("intrinsic", 2)])
def test_law_is_the_gradient_of_its_energy_to_its_order(law, order):
    """Neither law with torsional and conical stiffness different is exactly conservative; the
    generalised force on the inner body differs from minus the gradient of the law's energy by a
    share that grows as the deflection (rotation vector, first order: the moment in the outer
    sleeve's axes instead of the mid-frame's) or as its square (intrinsic: the SE(3) Jacobian's
    second-order terms, ``|theta|^2 / 24`` and the like). Doubling the deflection (0.1 to 0.4 of a
    0.64 rad turn and a 1 mm offset) multiplies the share by 2 or 4, within 10%."""
    model = two_bodies(law)
    shares = []
    for scale in (0.1, 0.2, 0.4):
        R, t = poses(scale)
        inner = wrenches(model, R, t)[1]
        shares.append(np.abs(inner - _energy_gradient(model, R, t)).max() / np.abs(inner).max())
    ratios = np.array(shares[1:]) / np.array(shares[:-1])
    np.testing.assert_allclose(ratios, 2.0**order, rtol=0.1)
    assert shares[0] < (0.1 if order == 1 else 1e-3)


# ------------------------------------------------------------------------------ the model file
def test_a_bushings_law_is_read_and_defaults_to_the_rotation_vector():
    assert parse_model(ONE_BUSHING).bushings[0].law == "intrinsic"
    assert parse_model(ONE_BUSHING.replace('law = "intrinsic"\n', "")).bushings[0].law == "rotation_vector"
    assert {b.law for b in read_model("mcpherson").bushings} == {"rotation_vector"}


def test_an_unknown_law_is_named_with_its_key_and_the_choices():
    with pytest.raises(
        InputError, match=r"corner.toml: bushings\[0\] \('bush'\)\.law: unknown bushing law 'mid'"
    ):
        parse_model(ONE_BUSHING.replace('law = "intrinsic"', 'law = "mid"'), source="corner.toml")
    with pytest.raises(InputError, match="'rotation_vector', 'intrinsic'"):
        parse_model(ONE_BUSHING.replace('law = "intrinsic"', "law = 3"), source="corner.toml")


def test_a_model_built_in_memory_with_an_unknown_law_is_refused_by_the_solver():
    model = parse_model(ONE_BUSHING)
    model = dataclasses.replace(model, bushings=(dataclasses.replace(model.bushings[0], law="cardan"),))
    with pytest.raises(SimulationError, match="bushing 'bush' has the unknown law 'cardan'"):
        solve(model, np.zeros((1, 2)))


def test_mcpherson_on_the_intrinsic_law_solves_the_paper_positions():
    """Every bushing of the mcpherson on the intrinsic law: the 9 positions converge to the
    solver's tolerances and the net wrench on every body, recomputed, vanishes."""
    document = copy.deepcopy(read_model("mcpherson").document)
    for table in document["bushings"]:
        table["law"] = "intrinsic"
    model = model_from_document(document, "mcpherson, intrinsic")
    grid = np.array([[fz, rack] for fz in (1000.0, 4000.0, 7000.0) for rack in (-40.0, 0.0, 40.0)])
    eq = solve(model, grid)
    assert eq.converged.all()
    assert np.abs(residual_wrenches(model, eq, grid)).max() < 1e-6
