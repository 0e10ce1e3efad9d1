"""The equilibrium stiffness's closed form (``_solver._stiffness``) against central differences and
an exact construction.

The truth: Richardson-extrapolated central differences of the residual wrench ``_residual`` (the
loads', springs', bushings' wrenches and the constraints' ``J^T lam``), the increment applied here
as the solver defines it (``c += dc``, ``R = expm(skew(dtheta)) R``, scipy's matrix exponential),
element kind by element kind (every other element taken out of the assembly, the reactions zero
but for the constraints), at poses off the equilibrium and reactions off their solved values; and a
single bushing at zero deflection, whose stiffness is its diagonal one carried by its lever arm.
"""

import dataclasses
from importlib import resources

import numpy as np
import pytest
from scipy.linalg import expm
from scipy.spatial.transform import Rotation

from hardpoints.geometry import skew
from hardpoints.io.model import parse_model
from hardpoints.sim import _solver, solve
from hardpoints.sim._solver import assemble

KINDS = ("loads", "springs", "bushings", "constraints")
#: Every model the simulator builds, the mcpherson under both bushing laws.
MODELS = ("mcpherson", "mcpherson-intrinsic", "mcpherson-rigid", "double-wishbone")
#: The element kinds of every model (the rigid mcpherson and the double wishbone have no bushing).
WITHOUT_BUSHINGS = ("mcpherson-rigid", "double-wishbone")
CASES = [(m, k) for m in MODELS for k in KINDS if not (k == "bushings" and m in WITHOUT_BUSHINGS)]


def builtin_text(name):
    return (resources.files("hardpoints.sim") / "models" / f"{name}.toml").read_text(encoding="utf-8")


def model_named(name):
    if name == "mcpherson-intrinsic":
        text = builtin_text("mcpherson").replace("\nconical = ", '\nlaw = "intrinsic"\nconical = ')
        assert text.count('law = "intrinsic"') == 3  # every bushing
        return parse_model(text, source=name)
    return parse_model(builtin_text(name), source=name)


def only(asm, kind):
    """``asm`` with the elements of every other kind taken out (the constraint rows stay: their
    ``J^T lam`` vanishes with the reactions)."""
    empty = {
        "loads": {
            "load_body": np.zeros(0, int),
            "load_local": np.zeros((0, 3)),
            "load_vector": np.zeros((0, 3)),
        },
        "springs": {
            "spring_bodies": np.zeros((0, 2), int),
            "spring_local": np.zeros((0, 2, 3)),
            "spring_rate": np.zeros(0),
            "spring_preload": np.zeros(0),
            "spring_length": np.zeros(0),
        },
        "bushings": {
            "bushing_bodies": np.zeros((0, 2), int),
            "bushing_local": np.zeros((0, 2, 3)),
            "bushing_axes": np.zeros((0, 3, 3)),
            "bushing_stiffness": np.zeros((0, 6)),
            "bushing_intrinsic": np.zeros(0, bool),
        },
    }
    empty["loads"]["load_input"] = np.zeros(0, int)
    changes = {}
    for other, fields in empty.items():
        if other != kind:
            changes.update(fields)
    return dataclasses.replace(asm, **changes)


def moved(R, c, body, coordinate, h):
    """The state with body ``body``'s coordinate ``coordinate`` (0-2: dc, 3-5: dtheta) moved by ``h``."""
    R, c = R.copy(), c.copy()
    if coordinate < 3:
        c[:, body, coordinate] += h
    else:
        turn = np.zeros(3)
        turn[coordinate - 3] = h
        R[:, body] = expm(skew(turn)) @ R[:, body]
    return R, c


def differences(asm, R, c, lam, inputs, h=1e-6):
    """(B, 6(N-1), 6(N-1)): Richardson's extrapolation of central differences of steps h and 2h."""
    batch, n_moving = R.shape[0], asm.n_bodies - 1
    out = np.zeros((batch, 6 * n_moving, 6 * n_moving))

    def wrench(state):
        return _solver._residual(asm, *state, lam, inputs)[0].reshape(batch, -1)

    for body in range(n_moving):
        for k in range(6):
            w = {s: wrench(moved(R, c, body + 1, k, s * h)) for s in (1, -1, 2, -2)}
            out[:, :, 6 * body + k] = (8 * (w[1] - w[-1]) - (w[2] - w[-2])) / (12 * h)
    return out


@pytest.fixture(scope="module", params=MODELS)
def state(request):
    return off_equilibrium(request.param)


def off_equilibrium(name):
    """A model's name, its assembly, and states off its equilibrium at 4 load cases with a drive:
    ``(name, asm, R (4, N, 3, 3), c (4, N, 3) mm, lam (4, m), inputs (4, n_inputs))``."""
    model = model_named(name)
    asm = assemble(model)
    rng = np.random.default_rng(7)
    units = _solver._input_units(model)  # a load's input (N) or a drive's (mm)
    inputs = np.stack(
        [
            rng.uniform(1000.0, 7000.0, 4) if units[name] == " N" else rng.uniform(-30.0, 30.0, 4)
            for name in asm.inputs
        ],
        axis=1,
    )
    eq = solve(model, inputs)
    R = eq.R_g_b.copy()
    c = np.einsum("bnij,nj->bni", R, asm.origin) + eq.t_g_b
    n_moving = asm.n_bodies - 1
    turns = (
        Rotation.from_rotvec(rng.normal(0.0, 0.05, (4 * n_moving, 3))).as_matrix().reshape(4, n_moving, 3, 3)
    )
    R[:, 1:] = turns @ R[:, 1:]
    c[:, 1:] += rng.normal(0.0, 2.0, (4, n_moving, 3))
    lam = eq.reactions * rng.uniform(0.5, 1.5, eq.reactions.shape) + rng.normal(0.0, 10.0, eq.reactions.shape)
    return name, asm, R, c, lam, inputs


@pytest.mark.parametrize(("state", "kind"), CASES, indirect=["state"])
def test_each_element_kinds_stiffness_is_the_derivative_of_its_wrench(state, kind):
    """Each kind's closed form against the central differences of that kind's wrench alone, to 1e-7
    of its largest entry (found: below 7e-10, the differences' round-off), at poses 2 mm and 0.05 rad
    off the equilibrium and reactions 50% off theirs (the bushings then turn by 0.01 to 0.25 rad)."""
    name, asm, R, c, lam, inputs = state
    part = only(asm, kind)
    reactions = lam if kind == "constraints" else np.zeros_like(lam)
    truth = differences(part, R, c, reactions, inputs)
    closed = _solver._stiffness(asm, R, c, reactions, inputs, kinds=(kind,))
    scale = np.abs(truth).max()
    assert scale > 0
    assert np.abs(closed - truth).max() < 1e-7 * scale, f"{name}: {kind}"


def test_the_whole_stiffness_is_the_derivative_of_the_residual(state):
    """All kinds together, as Newton's method and the fit use it, to 1e-7 of its largest entry."""
    name, asm, R, c, lam, inputs = state
    truth = differences(asm, R, c, lam, inputs)
    closed = _solver._stiffness(asm, R, c, lam, inputs)
    assert np.abs(closed - truth).max() < 1e-7 * np.abs(truth).max(), name


#: One body on one bushing to the ground, its reference point (the mean of its marks and the bushing
#: centre) about 50 mm off the centre; ``{law}`` the bushing's law.
ONE_BUSHING = """
name = "one bushing"
ground = "frame"
[hardpoints]
centre = [100.0, 200.0, 300.0]
[bodies.frame]
[bodies.sleeve.marks]
m1 = [180.0, 230.0, 260.0]
m2 = [120.0, 290.0, 330.0]
m3 = [150.0, 210.0, 390.0]
[[bushings]]
name = "bush"
bodies = ["frame", "sleeve"]
at = "centre"
axis = [1.0, 2.0, -0.5]
axial = 500.0
radial = 1000.0
torsional = 2.0e5
law = "{law}"
conical = 5.0e5
"""


@pytest.mark.parametrize("law", ["rotation_vector", "intrinsic"])
@pytest.mark.parametrize("angle", [1e-5, 0.9e-3, 1.1e-3, 0.0499, 0.0501, 0.4])
def test_a_bushings_stiffness_is_the_derivative_of_its_wrench_at_every_angle(law, angle):
    """On both sides of the angles where the residual's and the stiffness's coefficients change from
    their series to their closed forms (1e-3 rad, 0.05 rad), the bushing's closed form against
    central differences, to 1e-7 of its largest entry: the sleeve turned by ``angle`` about a
    skew axis and moved 0.7 mm."""
    model = parse_model(ONE_BUSHING.format(law=law), source=law)
    asm = assemble(model)
    axis = np.array([0.3, -0.8, 0.5]) / np.linalg.norm([0.3, -0.8, 0.5])
    R = np.broadcast_to(np.eye(3), (1, 2, 3, 3)).copy()
    R[0, 1] = Rotation.from_rotvec(angle * axis).as_matrix()
    c = asm.origin[None].copy()
    c[0, 1] += [0.4, -0.5, 0.3]
    none = np.zeros((1, 0))
    truth = differences(asm, R, c, none, none)
    closed = _solver._stiffness(asm, R, c, none, none)
    assert np.abs(closed - truth).max() < 1e-7 * np.abs(truth).max()


def test_a_bushings_stiffness_at_zero_deflection_is_its_diagonal_one_at_its_lever_arm():
    """One body on one bushing to the ground, its reference point off the bushing centre by the arm
    ``r`` (the body's marks move it): at the design pose, under either law, the stiffness is
    ``-L^T diag(A K_u A^T, A K_phi A^T) L`` with ``L = [[I, -[r]x], [0, I]]`` (the force at the
    centre, ``r x F`` about the reference point), ``A`` the bushing axes; exact to round-off."""
    for law in ("rotation_vector", "intrinsic"):
        model = parse_model(ONE_BUSHING.format(law=law), source=law)
        asm = assemble(model)
        R = np.broadcast_to(np.eye(3), (1, 2, 3, 3)).copy()
        c = asm.origin[None].copy()
        K = _solver._stiffness(asm, R, c, np.zeros((1, 0)), np.zeros((1, 0)))[0]
        bushing = model.bushings[0]
        A, k = bushing.R_design_bushing, bushing.stiffness
        r = bushing.centre - asm.origin[1]
        assert np.linalg.norm(r) > 50.0  # mm: the lever arm matters
        L = np.block([[np.eye(3), -skew(r)], [np.zeros((3, 3)), np.eye(3)]])
        diagonal = np.block(
            [[A @ np.diag(k[:3]) @ A.T, np.zeros((3, 3))], [np.zeros((3, 3)), A @ np.diag(k[3:]) @ A.T]]
        )
        expected = -L.T @ diagonal @ L
        np.testing.assert_allclose(K, expected, rtol=0, atol=1e-12 * np.abs(expected).max(), err_msg=law)
