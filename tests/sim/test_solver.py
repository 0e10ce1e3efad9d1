"""The quasi-static solver against physical laws: equilibrium, energy, exact constructions."""

import dataclasses
from importlib import resources

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from hardpoints.io.model import parse_model, read_model
from hardpoints.sim import SimulationError, _solver, residual_wrenches, solve

CENTRE = np.array([100.0, 200.0, 300.0])

#: One body on one bushing to the ground, loaded by a force at the bushing centre (input f)
#: and a couple about X (input m, N: two opposite forces 200 mm apart).
BUSHING_ALONE = """
name = "bushing alone"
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


SIDE_LOAD = """
[[loads]]
name = "side"
body = "spindle"
at = "contact_patch"
direction = [0.0, 1.0, 0.0]
input = "fy"
"""


def builtin_text(name):
    return (resources.files("hardpoints.sim") / "models" / f"{name}.toml").read_text(encoding="utf-8")


def point_of(eq, model, body, x):
    b = model.body_names.index(body)
    return np.einsum("lij,j->li", eq.R_g_b[:, b], x) + eq.t_g_b[:, b]


@pytest.fixture(scope="module")
def mcpherson():
    return read_model("mcpherson")


@pytest.fixture(scope="module")
def grid():
    return np.array([[fz, rack] for fz in (1000.0, 4000.0, 7000.0) for rack in (-40.0, 0.0, 40.0)])


@pytest.fixture(scope="module")
def solved(mcpherson, grid):
    return solve(mcpherson, grid)


def test_the_nine_paper_positions_converge_to_tight_residuals(solved):
    assert solved.force_residual.max() < 1e-6  # N
    assert solved.moment_residual.max() < 1e-6  # N*mm
    assert solved.length_residual.max() < 1e-9  # mm
    assert solved.angle_residual.max() < 1e-12  # rad


def test_recomputed_net_wrench_on_every_body_vanishes(mcpherson, solved, grid):
    wrench = residual_wrenches(mcpherson, solved, grid)
    assert wrench.shape == (9, len(mcpherson.bodies) - 1, 6)
    assert np.abs(wrench[..., :3]).max() < 1e-6
    assert np.abs(wrench[..., 3:]).max() < 1e-6


def test_the_reported_residuals_are_those_of_the_returned_poses(mcpherson):
    """``Equilibrium``'s largest net force and moment are those on the moving bodies at the poses it
    returns, recomputed from them (``residual_wrenches``), for load cases solved in 1 to 16 load steps
    and from a given start (no iteration): within the round-off of the reference points recomputed
    from ``t_g_b``, far below the solver's tolerance (3e-8 N at 30 kN)."""
    grid = np.array([[fz, rack] for fz in (500.0, 20000.0, 30000.0) for rack in (-80.0, 80.0)])
    stepped = solve(mcpherson, grid)
    assert stepped.load_steps.min() == 1 and stepped.load_steps.max() >= 4
    warm = solve(mcpherson, grid, start=(stepped.R_g_b, stepped.t_g_b, stepped.reactions), check=False)
    assert warm.iterations == 0
    for eq in (stepped, warm):
        wrench = np.abs(residual_wrenches(mcpherson, eq, grid))
        np.testing.assert_allclose(eq.force_residual, wrench[..., :3].max(axis=(1, 2)), rtol=0, atol=1e-10)
        np.testing.assert_allclose(eq.moment_residual, wrench[..., 3:].max(axis=(1, 2)), rtol=0, atol=1e-8)


def test_zero_load_and_zero_preload_leave_the_design_position(mcpherson):
    spring = dataclasses.replace(mcpherson.springs[0], preload=0.0)
    model = dataclasses.replace(mcpherson, springs=(spring,))
    eq = solve(model, np.array([[0.0, 0.0]]))
    assert np.abs(eq.R_g_b - np.eye(3)).max() < 1e-12
    assert np.abs(eq.t_g_b).max() < 1e-9


def test_driven_rack_moves_the_tie_rod_inner_joint_by_the_travel(mcpherson, solved, grid):
    centre = mcpherson.element("tie_rod_inner").centre
    moved = point_of(solved, mcpherson, "rack", centre) - centre
    expected = grid[:, 1:2] * np.array([0.0, 1.0, 0.0])
    assert np.abs(moved - expected).max() < 1e-9
    on_rod = point_of(solved, mcpherson, "steering_rod", centre)
    assert np.abs(on_rod - (centre + expected)).max() < 1e-9


def test_bushing_moment_is_stiffness_times_rotation_vector():
    model = parse_model(BUSHING_ALONE)
    eq = solve(model, np.array([[0.0, 500.0], [300.0, 900.0]]))
    bushing = model.bushings[0]
    A, k = bushing.R_design_bushing, bushing.stiffness
    R_b, t_b = eq.R_g_b[:, 1], eq.t_g_b[:, 1]
    angle = np.degrees(np.linalg.norm(Rotation.from_matrix(R_b).as_rotvec(), axis=1))
    assert angle.min() > 5.0  # the formulation matters at these angles
    for case, (f, m) in enumerate([(0.0, 500.0), (300.0, 900.0)]):
        load_points = np.array([CENTRE, CENTRE + [0, 0, 100.0], CENTRE - [0, 0, 100.0]])
        now = load_points @ R_b[case].T + t_b[case]
        forces = np.array(
            [f * np.array([0.3, -0.2, 0.9]) / np.linalg.norm([0.3, -0.2, 0.9]), [0.0, m, 0.0], [0.0, -m, 0.0]]
        )
        inner = now[0]
        moment = np.cross(now - inner, forces).sum(axis=0)
        phi = Rotation.from_matrix(A.T @ R_b[case] @ A).as_rotvec()
        assert np.allclose(k[3:] * phi, A.T @ moment, rtol=1e-9, atol=1e-6)
        u = A.T @ (inner - CENTRE)
        assert np.allclose(k[:3] * u, A.T @ forces.sum(axis=0), rtol=1e-9, atol=1e-9)


def test_bushing_deflection_scales_linearly_with_a_small_load():
    model = parse_model(BUSHING_ALONE)
    eq = solve(model, np.array([[1.0, 0.0], [2.0, 0.0], [0.0, 0.01], [0.0, 0.02]]))
    shift = eq.t_g_b[:, 1] + np.einsum("lij,j->li", eq.R_g_b[:, 1], CENTRE) - CENTRE
    assert np.allclose(shift[1], 2 * shift[0], rtol=1e-9, atol=1e-14)
    phi = Rotation.from_matrix(eq.R_g_b[2:, 1]).as_rotvec()
    # second order only: the couple's lever arm turns with the body
    assert np.allclose(phi[1], 2 * phi[0], rtol=0.0, atol=1e-5 * np.abs(phi[1]).max())


def test_mcpherson_bushings_deflect_linearly_under_a_small_side_force():
    text = builtin_text("mcpherson").replace("rack = 0.0 ", "rack = 0.0\nfy = 0.0 ", 1)
    text += SIDE_LOAD
    model = parse_model(text)
    from hardpoints.sim._solver import assemble, bushing_deflections

    eq = solve(model, np.array([[4000.0, 0.0, 0.0], [4000.0, 0.0, 0.01], [4000.0, 0.0, 0.02]]))
    asm = assemble(model)
    c = np.einsum("lnij,nj->lni", eq.R_g_b, asm.origin) + eq.t_g_b
    u, phi, _ = bushing_deflections(asm, eq.R_g_b, c)
    du1, du2 = u[1] - u[0], u[2] - u[0]
    assert np.abs(du1).max() > 1e-6  # 0.01 N moves the bushings measurably
    assert np.allclose(du2, 2 * du1, rtol=1e-5, atol=1e-5 * np.abs(du1).max())
    dphi1, dphi2 = phi[1] - phi[0], phi[2] - phi[0]
    assert np.allclose(dphi2, 2 * dphi1, rtol=1e-5, atol=1e-5 * np.abs(dphi1).max())


def potential_energy(model, eq):
    """Spring and isotropic-bushing energy (N*mm), computed here from the poses alone."""
    energy = np.zeros(len(eq.R_g_b))
    for spring in model.springs:
        a, b = (point_of(eq, model, body, p) for body, p in zip(spring.bodies, spring.points))
        stretch = np.linalg.norm(b - a, axis=1) - spring.design_length
        energy += -spring.preload * stretch + 0.5 * spring.rate * stretch**2
    for bushing in model.bushings:
        ia, ib = (model.body_names.index(body) for body in bushing.bodies)
        gap = point_of(eq, model, bushing.bodies[1], bushing.centre) - point_of(
            eq, model, bushing.bodies[0], bushing.centre
        )
        relative = np.swapaxes(eq.R_g_b[:, ia], 1, 2) @ eq.R_g_b[:, ib]
        angle = np.arccos(np.clip((np.trace(relative, axis1=1, axis2=2) - 1) / 2, -1, 1))
        energy += 0.5 * bushing.stiffness[0] * (gap**2).sum(axis=1) + 0.5 * bushing.stiffness[3] * angle**2
    return energy


def test_equilibrium_is_stationary_energy_along_the_load_path(mcpherson):
    # With isotropic bushings every element is conservative: dU/dFz = Fz dz/dFz (virtual work).
    bushings = tuple(
        dataclasses.replace(b, stiffness=np.repeat(b.stiffness[[1, 4]], 3)) for b in mcpherson.bushings
    )
    model = dataclasses.replace(mcpherson, bushings=bushings)
    fz, eps = 5000.0, 0.5
    eq = solve(model, np.array([[fz - eps, 40.0], [fz + eps, 40.0]]))
    energy = potential_energy(model, eq)
    z = point_of(eq, model, "spindle", model.loads[0].point)[:, 2]
    assert abs(z[1] - z[0]) > 1e-3
    assert (energy[1] - energy[0]) == pytest.approx(fz * (z[1] - z[0]), rel=1e-6)


def test_rigid_model_obeys_virtual_work_between_spring_and_tyre():
    model = read_model("mcpherson-rigid")
    fz, eps = 2500.0, 0.5
    eq = solve(model, np.array([[fz - eps, -40.0], [fz + eps, -40.0], [fz, -40.0]]))
    spring = model.springs[0]
    seats = [point_of(eq, model, body, p) for body, p in zip(spring.bodies, spring.points)]
    length = np.linalg.norm(seats[1] - seats[0], axis=1)
    compression = spring.preload + spring.rate * (spring.design_length - length[2])
    z = point_of(eq, model, "spindle", model.loads[0].point)[:, 2]
    assert fz == pytest.approx(-compression * (length[1] - length[0]) / (z[1] - z[0]), rel=1e-6)


def test_a_spinning_strut_rod_is_named_as_a_free_mode():
    text = builtin_text("mcpherson-rigid")
    top = text.index('name = "top_mount"')
    joint = text[top : text.index("[[", top)]
    text = text.replace(
        joint,
        'name = "top_mount"\ntype = "spherical"\nbodies = ["chassis", "strut_rod"]\nat = "top_mount"\n\n',
    )
    model = parse_model(text, source="spinning.toml")
    with pytest.raises(SimulationError, match=r"spinning\.toml: free mode: body 'strut_rod' can turn about"):
        solve(model, np.array([[4000.0, 0.0]]))


def test_a_body_on_nothing_is_named_as_a_free_mode():
    model = parse_model(BUSHING_ALONE.replace("[bodies.sleeve]", "[bodies.sleeve]\n[bodies.loose]"))
    with pytest.raises(SimulationError, match="body 'loose' can .* held by nothing"):
        solve(model, np.array([[0.0, 0.0]]))


def test_redundant_joints_are_named():
    text = (
        BUSHING_ALONE
        + """
[[joints]]
name = "hinge_1"
type = "revolute"
bodies = ["frame", "sleeve"]
at = "top"
axis = [0.0, 0.0, 1.0]

[[joints]]
name = "hinge_2"
type = "revolute"
bodies = ["frame", "sleeve"]
at = "bottom"
axis = [0.0, 0.0, 1.0]
"""
    )
    with pytest.raises(SimulationError, match="'hinge_1', 'hinge_2' impose 5 constraint"):
        solve(parse_model(text), np.array([[0.0, 0.0]]))


LEVER = """
name = "lever"
ground = "frame"

[inputs]
f = 0.0

[hardpoints]
pivot = [0.0, 0.0, 0.0]
tip = [0.0, 0.0, -400.0]

[bodies.frame]
[bodies.lever]

[[joints]]
name = "hinge"
type = "revolute"
bodies = ["frame", "lever"]
at = "pivot"
axis = [0.0, 1.0, 0.0]

[[bushings]]
name = "torsion"
bodies = ["frame", "lever"]
at = "pivot"
axis = [0.0, 1.0, 0.0]
axial = 1000.0
radial = 1000.0
torsional = 1.0e5
conical = 1.0e6

[[loads]]
name = "push"
body = "lever"
at = "tip"
direction = [1.0, 0.0, 0.0]
input = "f"
"""


def test_lever_on_a_revolute_joint_turns_to_the_exact_large_angle():
    from scipy.optimize import brentq

    eq = solve(parse_model(LEVER), np.array([[100.0], [300.0]]))
    for case, force in enumerate((100.0, 300.0)):
        # moment balance about the hinge: -400 F cos(theta) = k theta
        theta = brentq(lambda t, f=force: 400.0 * f * np.cos(t) + 1.0e5 * t, -np.pi / 2, 0.0)
        assert np.degrees(abs(theta)) > 15.0
        phi = Rotation.from_matrix(eq.R_g_b[case, 1]).as_rotvec()
        assert np.allclose(phi, [0.0, theta, 0.0], atol=1e-12)
        assert np.abs(eq.t_g_b[case, 1]).max() < 1e-9  # the pivot, at the origin, does not move


def test_slider_on_a_prismatic_joint_moves_by_force_over_rate():
    text = LEVER.replace('type = "revolute"', 'type = "prismatic"').replace(
        "axis = [0.0, 1.0, 0.0]", "axis = [1.0, 0.0, 0.0]", 1
    )
    text = text.replace("direction = [1.0, 0.0, 0.0]", "direction = [1.0, 1.0, 1.0]")
    text += (
        '\n[[springs]]\nname = "spring"\nbodies = ["frame", "lever"]\n'
        "from = [-500.0, 0.0, 0.0]\nto = [0.0, 0.0, 0.0]\nrate = 10.0\npreload = 0.0\n"
    )
    eq = solve(parse_model(text), np.array([[30.0]]))
    # the spring (10 N/mm) and the bushing's radial stiffness (1000 N/mm) act in parallel
    assert np.allclose(eq.t_g_b[0, 1], [30.0 / np.sqrt(3.0) / 1010.0, 0.0, 0.0], atol=1e-12)
    assert np.abs(eq.R_g_b[0, 1] - np.eye(3)).max() < 1e-12


def test_a_fixed_joint_holds_its_body_in_place():
    text = LEVER.replace('type = "revolute"', 'type = "fixed"').replace("axis = [0.0, 1.0, 0.0]\n", "", 1)
    eq = solve(parse_model(text), np.array([[500.0]]))
    assert np.abs(eq.R_g_b[0, 1] - np.eye(3)).max() < 1e-12 and np.abs(eq.t_g_b[0, 1]).max() < 1e-9
    assert eq.force_residual[0] < 1e-8


def test_no_convergence_is_reported_with_the_model_and_a_remedy(mcpherson):
    with pytest.raises(
        SimulationError, match="no static equilibrium found within 1 load steps.*reduce the loads"
    ):
        solve(mcpherson, np.array([[7000.0, 40.0]]), max_iter=1, max_steps=1)


# ------------------------------------------------------------------ load steps per case, failures
#: Two mcpherson load cases that each solve alone but on no common number of load steps: before
#: each case kept its own count, the first converged in 2, 4 or 16 steps only and the second in
#: 1, 8 or 32 only, so solving them together failed.
APART = np.array([[25000.0, 60.0], [30000.0, -60.0]])


def assert_same_poses(batch, case, alone):
    """Case ``case`` of ``batch`` has the poses of the single case of ``alone``, to 1e-12."""
    assert alone.converged.tolist() == [True]
    assert np.abs(batch.R_g_b[case] - alone.R_g_b[0]).max() <= 1e-12
    assert np.abs(batch.t_g_b[case] - alone.t_g_b[0]).max() <= 1e-12  # mm


def test_each_load_case_keeps_its_own_number_of_load_steps(mcpherson, solved):
    eq = solve(mcpherson, APART)
    alone = [solve(mcpherson, row[None]) for row in APART]
    assert eq.converged.tolist() == [True, True]
    assert eq.load_steps.tolist() == [a.load_steps[0] for a in alone]
    assert eq.load_steps[0] != eq.load_steps[1]  # no one count serves both
    for case, single in enumerate(alone):
        assert_same_poses(eq, case, single)
    wrench = residual_wrenches(mcpherson, eq, APART)
    assert np.abs(wrench[..., :3]).max() < 1e-6 and np.abs(wrench[..., 3:]).max() < 1e-5
    # the paper's positions: one step each, every case converged
    assert solved.load_steps.tolist() == [1] * 9 and solved.converged.all()


def test_a_failed_load_case_is_named_with_its_inputs(mcpherson):
    inputs = np.array([[7000.0, 40.0], [30000.0, 60.0]])  # the second needs more than 2 steps
    with pytest.raises(
        SimulationError,
        match=r"^built-in model 'mcpherson': no static equilibrium found within 2 load steps for load case "
        r"heavy \(fz = 30000 N, rack = 60 mm\); the loads may exceed what the mechanism can carry",
    ) as info:
        solve(mcpherson, inputs, max_iter=12, max_steps=2, labels=["light", "heavy"])
    assert "light" not in str(info.value) and info.value.failed_load_cases == (1,)


def test_every_failed_load_case_is_named_by_its_index_without_labels(mcpherson):
    inputs = np.array([[30000.0, 60.0], [7000.0, 40.0], [30000.0, 80.0]])
    with pytest.raises(
        SimulationError,
        match=r"within 1 load steps for load cases 0 \(fz = 30000 N, rack = 60 mm\), "
        r"2 \(fz = 30000 N, rack = 80 mm\);",
    ) as info:
        solve(mcpherson, inputs, max_iter=12, max_steps=1)
    assert info.value.failed_load_cases == (0, 2)


def test_keep_returns_the_other_load_cases_as_solved_alone(mcpherson):
    inputs = np.array([[7000.0, 40.0], [30000.0, 60.0], [1000.0, -40.0]])
    eq = solve(mcpherson, inputs, max_iter=12, max_steps=2, on_failure="keep")
    assert eq.converged.tolist() == [True, False, True]
    assert eq.load_steps.tolist() == [1, 2, 1]  # the failed case: the largest count tried
    assert np.isnan(eq.R_g_b[1]).all() and np.isnan(eq.t_g_b[1]).all() and np.isnan(eq.reactions[1]).all()
    assert np.isnan(eq.force_residual[1]) and eq.force_residual[[0, 2]].max() < 1e-6
    for case in (0, 2):
        assert_same_poses(eq, case, solve(mcpherson, inputs[case : case + 1], max_iter=12))


def test_bad_labels_and_on_failure_are_refused(mcpherson):
    with pytest.raises(ValueError, match="on_failure must be 'raise' or 'keep', got 'skip'"):
        solve(mcpherson, np.array([[4000.0, 0.0]]), on_failure="skip")
    with pytest.raises(ValueError, match="labels: 1 given for 2 load cases"):
        solve(mcpherson, np.array([[4000.0, 0.0], [1000.0, 0.0]]), labels=["one"])


def softened_mcpherson():
    """The mcpherson with a spring 10% softer and one bushing 20% stiffer: a nearby model."""
    text = (
        builtin_text("mcpherson")
        .replace("rate = 30.0", "rate = 27.0")
        .replace("radial = 1200.0", "radial = 1440.0")
    )
    assert text != builtin_text("mcpherson")
    return parse_model(text, source="softened mcpherson")


def test_a_start_at_a_nearby_equilibrium_finds_the_same_equilibrium_with_fewer_stiffnesses(
    solved, grid, monkeypatch
):
    model = softened_mcpherson()
    taken = []  # the load cases of every stiffness Newton's method takes (6(N-1) residuals each)
    stiffness = _solver._stiffness

    def counted(asm, R, *args, **kwargs):
        taken.append(len(R))
        return stiffness(asm, R, *args, **kwargs)

    monkeypatch.setattr(_solver, "_stiffness", counted)
    cold = solve(model, grid)
    cold_taken = sum(taken)
    warm = solve(model, grid, start=(solved.R_g_b, solved.t_g_b, solved.reactions))
    assert warm.converged.all() and warm.load_steps.tolist() == [1] * 9
    # the net wrench on every body vanishes (the physical law), and the poses are the cold solve's
    wrench = residual_wrenches(model, warm, grid)
    assert np.abs(wrench[..., :3]).max() < 1e-6 and np.abs(wrench[..., 3:]).max() < 1e-6
    assert np.abs(warm.R_g_b - cold.R_g_b).max() < 1e-10
    assert np.abs(warm.t_g_b - cold.t_g_b).max() < 1e-8  # mm
    # the cold solve takes a stiffness in every iteration of every case (3 to 7 each); from the
    # nearby start the first is kept while the residual falls tenfold an iteration
    warm_taken = sum(taken) - cold_taken
    assert warm_taken <= 2 * 9 and warm_taken < cold_taken / 3
    moved = np.abs(cold.t_g_b - solved.t_g_b).max()
    assert moved > 0.1  # mm: the start is not the answer


def test_a_load_case_that_does_not_converge_from_the_start_takes_the_load_steps(mcpherson, solved, grid):
    R, t, lam = solved.R_g_b.copy(), solved.t_g_b.copy(), solved.reactions.copy()
    R[4] = np.nan  # no start for load case 4
    warm = solve(mcpherson, grid, start=(R, t, lam))
    assert warm.converged.all()
    for case in (3, 4):
        assert_same_poses(warm, case, solve(mcpherson, grid[case : case + 1]))


def test_without_the_load_path_a_case_that_does_not_converge_from_the_start_fails(mcpherson, solved, grid):
    R, t, lam = solved.R_g_b.copy(), solved.t_g_b.copy(), solved.reactions.copy()
    R[4] = np.nan  # no start for load case 4
    with pytest.raises(SimulationError, match="from the given start") as raised:
        solve(mcpherson, grid, start=(R, t, lam), load_path=False)
    assert list(raised.value.failed_load_cases) == [4]
    kept = solve(mcpherson, grid, start=(R, t, lam), load_path=False, on_failure="keep")
    assert kept.converged.tolist() == [k != 4 for k in range(9)]
    for case in (3, 5):
        assert_same_poses(kept, case, solve(mcpherson, grid[case : case + 1]))


def test_from_a_start_a_residual_stalled_at_round_off_fails_without_waiting_for_max_iter(
    solved, grid, monkeypatch
):
    # bushing A at 6e11 N/mm: its force carries a round-off of eps * k * 1 m ~ 0.1 N, far above the
    # 1e-8 N tolerance, so that no Newton iteration converges
    text = builtin_text("mcpherson").replace("radial = 6000.0", "radial = 6.0e11")
    assert text != builtin_text("mcpherson")
    model = parse_model(text, source="almost rigid bushing A")
    residuals = []
    residual = _solver._residual

    def counted(asm, R, *args):
        residuals.append(len(R))
        return residual(asm, R, *args)

    monkeypatch.setattr(_solver, "_residual", counted)
    with pytest.raises(SimulationError, match="from the given start"):
        solve(model, grid, start=(solved.R_g_b, solved.t_g_b, solved.reactions), load_path=False, check=False)
    iterations = sum(1 for n in residuals if n <= 9)  # the stiffnesses' residuals are 36 per case
    assert _solver.STALL <= iterations < 40 // 2  # max_iter is 40


def test_a_start_of_the_wrong_shape_is_refused(mcpherson, solved, grid):
    with pytest.raises(ValueError, match=r"start must be poses of shapes \(2, "):
        solve(mcpherson, grid[:2], start=(solved.R_g_b, solved.t_g_b, solved.reactions))


def test_without_the_mobility_check_a_free_mode_fails_as_no_equilibrium():
    model = parse_model(
        """
name = "loose"
ground = "frame"
[inputs]
f = 0.0
[hardpoints]
p = [0.0, 0.0, 0.0]
q = [0.0, 0.0, 100.0]
[bodies.frame]
[bodies.ball]
[[joints]]
name = "ball_joint"
type = "spherical"
bodies = ["frame", "ball"]
at = "p"
[[loads]]
name = "push"
body = "ball"
at = "q"
direction = [1.0, 0.0, 0.0]
input = "f"
""",
        source="loose",
    )
    with pytest.raises(SimulationError, match="free mode"):
        solve(model, np.ones((1, 1)))
    with pytest.raises(SimulationError, match="no static equilibrium") as info:
        solve(model, np.ones((1, 1)), check=False, max_steps=2)
    assert info.value.failed_load_cases == (0,)
