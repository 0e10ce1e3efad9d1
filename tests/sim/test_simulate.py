"""Simulated measurements: rigid marks, exact joints, truth, files, and identification."""

import ast
import json
from pathlib import Path

import numpy as np
import pytest

import hardpoints as hp
from hardpoints.errors import InputError
from hardpoints.io import simulation_files, simulation_paths, write_simulation
from hardpoints.io.model import read_model
from hardpoints.result import Result
from hardpoints.sim import simulate

FZ, RACK = (1000.0, 4000.0, 7000.0), (-40.0, 0.0, 40.0)


@pytest.fixture(scope="module")
def mcpherson():
    return simulate(read_model("mcpherson"), fz=FZ, rack=RACK)


def pairwise(points):
    return np.linalg.norm(points[..., :, None, :] - points[..., None, :, :], axis=-1)


def kabsch(a, b):
    """R, t with b ~ R a + t (a, b: (M, 3))."""
    ca, cb = a.mean(axis=0), b.mean(axis=0)
    U, _, Vt = np.linalg.svd((a - ca).T @ (b - cb))
    D = np.diag([1.0, 1.0, np.linalg.det(Vt.T @ U.T)])
    R = Vt.T @ D @ U.T
    return R, cb - R @ ca


def test_nine_load_cases_on_a_grid_with_the_design_case_as_reference(mcpherson):
    assert len(mcpherson.load_cases) == 9
    assert mcpherson.load_cases[0] == "fz1000_rack-40"
    assert mcpherson.reference == "fz4000_rack0" == mcpherson.measurement.reference
    assert mcpherson.measurement.parts == ("chassis", "front_arm", "rear_arm", "spindle", "steering_rod")
    assert np.array_equal(mcpherson.inputs["rack"], np.tile(RACK, 3))


def test_mark_distances_within_each_body_are_constant(mcpherson):
    distances = pairwise(mcpherson.measurement.points)
    assert np.abs(distances - distances[mcpherson.measurement.reference_index]).max() < 1e-9


def test_ideal_joint_centres_coincide_on_both_bodies(mcpherson):
    model = mcpherson.model
    for joint in model.joints:
        if joint.type in ("spherical", "universal"):
            a, b = (mcpherson.points(body, joint.centre) for body in joint.bodies)
            assert np.abs(a - b).max() < 1e-9, joint.name


def test_strut_rod_stays_on_the_strut_axis_of_the_spindle(mcpherson):
    slide = mcpherson.model.element("strut_slide")
    top = mcpherson.model.hardpoints["top_mount"]
    on_rod = mcpherson.points("strut_rod", top)
    base = mcpherson.points("spindle", slide.centre)
    axis = mcpherson.points("spindle", slide.centre + slide.axis) - base
    off = (on_rod - base) - np.einsum("li,li->l", on_rod - base, axis)[:, None] * axis
    assert np.abs(off).max() < 1e-9
    travel = np.einsum("li,li->l", on_rod - base, axis)
    assert np.ptp(travel) > 100.0  # the strut really strokes between 1 and 7 kN


def test_universal_joint_axes_stay_perpendicular(mcpherson):
    joint = mcpherson.model.element("tie_rod_inner")
    eq = mcpherson.equilibrium
    a, b = (eq.bodies.index(body) for body in joint.bodies)
    dots = np.einsum("li,li->l", eq.R_g_b[:, a] @ joint.axis, eq.R_g_b[:, b] @ joint.axis2)
    assert np.abs(dots).max() < 1e-12


def test_the_truth_is_a_result_of_kind_truth(mcpherson):
    truth = mcpherson.truth
    assert isinstance(truth, Result) and truth.kind == "truth" and truth.uncertainty_method == "none"
    assert truth.reference_load_case == mcpherson.reference and truth.load_cases == mcpherson.load_cases
    assert [j.name for j in truth.joints] == [j.name for j in mcpherson.mechanism.joints]
    assert [(j.type, j.parts) for j in truth.joints] == [
        (j.type, j.parts) for j in mcpherson.mechanism.joints
    ]
    assert all(j.estimator is None for j in truth.joints)  # true joints, not estimated
    strut = truth.joint("strut")
    assert strut.parts == ("spindle", "chassis") and np.isclose(np.linalg.norm(strut.axis), 1.0)
    assert np.allclose(strut.location, mcpherson.model.hardpoints["top_mount"])
    assert strut.extra == {"model_element": "top_mount", "model_element_type": "bushing"}
    ball = truth.joint("front_ball")
    ref = mcpherson.load_cases.index(mcpherson.reference)
    assert np.allclose(
        ball.location, mcpherson.points("spindle", mcpherson.model.hardpoints["front_ball"])[ref]
    )
    assert ball.axis is None and ball.axis2 is None and ball.uncertainty is None
    assert ball.extra == {"model_element": "front_ball", "model_element_type": "spherical"}
    inner = truth.joint("tie_rod_inner")  # located at a universal joint, its axis that of the rack's slide
    assert inner.extra == {"model_element": "tie_rod_inner", "model_element_type": "universal"}
    rack = mcpherson.model.element("rack_slide")  # on the chassis, the ground: not turned
    assert np.array_equal(inner.axis, rack.axis) and inner.axis2 is None
    n = len(mcpherson.load_cases)
    for joint in truth.joints:  # nothing identified: per-load-case arrays NaN, aligned
        assert joint.residuals_mm.shape == (n,) and np.isnan(joint.residuals_mm).all()
        assert joint.trajectory_mm.shape == (n, 3) and joint.n_load_cases == 0
    assert truth.parts == [] and np.isnan(truth.noise_mm)
    deflections = truth.simulation["bushing_deflections"]
    assert [d["name"] for d in deflections] == ["bushing_B", "bushing_A", "top_mount"]
    assert np.array(deflections[0]["translation_mm"]).shape == (9, 3)
    cases = truth.simulation["load_cases"]
    assert [c["name"] for c in cases] == list(mcpherson.load_cases)
    assert [c["inputs"]["rack"] for c in cases] == list(mcpherson.inputs["rack"])
    assert truth.simulation["residuals"]["force_N"] == mcpherson.equilibrium.force_residual.tolist()


def test_the_simulator_imports_nothing_of_hardpoints_io():
    """The simulator computes on model objects; every file is io's (hardpoints.io.model reads a model,
    hardpoints.io.simulation writes a simulation): no module of hardpoints.sim imports io, at the top
    or inside a function, so there is no import circle between the two."""
    folder = Path(hp.sim.__file__).parent
    for path in folder.glob("*.py"):
        tree = ast.parse(path.read_text())
        for node in ast.walk(tree):
            if isinstance(node, ast.ImportFrom):
                module = "." * node.level + (node.module or "")
                assert not module.startswith(("..io", "hardpoints.io")), (path.name, module)
                assert not (module == ".." and any(a.name == "io" for a in node.names)), path.name
            elif isinstance(node, ast.Import):
                assert not any(a.name.startswith("hardpoints.io") for a in node.names), path.name
    assert not hasattr(hp.sim, "write_simulation") and not hasattr(hp.sim, "load_model")


def test_a_name_or_a_path_given_to_the_simulator_says_how_to_read_the_model():
    with pytest.raises(TypeError, match=r"got str; read a built-in model or a model file with hardpoints.io"):
        simulate("mcpherson", fz=FZ)


def test_mechanism_lists_every_measured_joint_with_the_documented_part_order(mcpherson):
    joints = {j.name: (j.type, j.parts) for j in mcpherson.mechanism.joints}
    assert joints["strut"] == ("strut", ("spindle", "chassis"))
    assert joints["tie_rod_inner"] == ("spherical_translational", ("chassis", "steering_rod"))
    assert joints["bushing_B"] == ("elastic", ("chassis", "front_arm"))
    measured = set(mcpherson.measurement.parts)
    assert all(set(parts) <= measured for _, parts in joints.values())


def test_noise_has_the_requested_spread_and_follows_the_seed(mcpherson):
    noisy = simulate(read_model("mcpherson"), fz=FZ, rack=RACK, noise_mm=0.02, seed=7)
    again = simulate(read_model("mcpherson"), fz=FZ, rack=RACK, noise_mm=0.02, seed=7)
    error = noisy.measurement.points - mcpherson.measurement.points
    assert np.std(error) == pytest.approx(0.02, rel=0.1)
    assert abs(np.mean(error)) < 0.005
    assert np.array_equal(noisy.measurement.points, again.measurement.points)


def test_body_motion_keeps_the_reference_and_every_relative_motion(mcpherson):
    moved = simulate(read_model("mcpherson"), fz=FZ, rack=RACK, body_motion=True, seed=3)
    ref = mcpherson.measurement.reference_index
    still, shaken = mcpherson.measurement.points, moved.measurement.points
    assert np.array_equal(still[ref], shaken[ref])
    assert np.abs(shaken - still).max() > 10.0
    for case in range(len(moved.load_cases)):
        R, t = kabsch(still[case].reshape(-1, 3), shaken[case].reshape(-1, 3))
        assert np.abs(still[case] @ R.T + t - shaken[case]).max() < 1e-9


def test_unknown_input_and_reference_are_refused():
    with pytest.raises(InputError, match="no input 'speed'"):
        simulate(read_model("mcpherson"), inputs={"speed": [1.0]})
    with pytest.raises(InputError, match="reference load case 'fz9' is not simulated"):
        simulate(read_model("mcpherson"), fz=FZ, reference="fz9")


def test_files_read_back_as_written(mcpherson, tmp_path):
    paths = write_simulation(mcpherson, tmp_path / "marks.csv")
    assert sorted(p.name for p in paths.values()) == ["marks.csv", "marks.mechanism.toml", "marks.truth.json"]
    assert paths["measurement"].read_text().splitlines()[0] == "load_case,part,mark,x,y,z"
    measurement = hp.read_measurement(paths["measurement"])
    assert measurement.reference == mcpherson.reference
    order = [measurement.load_cases.index(c) for c in mcpherson.load_cases]
    assert np.array_equal(measurement.points[order], mcpherson.measurement.points)
    mechanism = hp.read_mechanism(paths["mechanism"])
    assert [(j.name, j.type, j.parts) for j in mechanism.joints] == [
        (j.name, j.type, j.parts) for j in mcpherson.mechanism.joints
    ]
    document = json.loads(paths["truth"].read_text())
    assert document["schema"] == "hardpoints.result/2" and document["kind"] == "truth"
    assert document["sidecar"] is None  # a simulation's three files: the truth is one file
    truth = hp.read_result(paths["truth"])  # the truth reads as a result, equal to the one written
    assert [j.name for j in truth.joints] == [j.name for j in mcpherson.mechanism.joints]
    for written, read in zip(mcpherson.truth.joints, truth.joints):
        assert np.array_equal(written.location, read.location) and written.extra == read.extra
        assert (written.axis is None and read.axis is None) or np.array_equal(written.axis, read.axis)
    assert truth.simulation == json.loads(json.dumps(mcpherson.truth.simulation))


def test_simulation_paths_and_files_name_the_three_files(mcpherson, tmp_path):
    paths = simulation_paths(tmp_path / "run.igs")
    assert [p.name for p in paths.values()] == ["run.igs", "run.truth.json", "run.mechanism.toml"]
    assert simulation_paths("marks")["measurement"].name == "marks.csv"
    with pytest.raises(InputError, match="give the measurement a file name"):
        simulation_paths("")
    files = simulation_files(mcpherson, paths)
    assert isinstance(files["measurement"], bytes) and callable(files["truth"])
    assert files["mechanism"].startswith("# mechanism of mcpherson, written by hardpoints.sim\n")


def test_a_simulation_is_written_all_or_nothing(mcpherson, tmp_path):
    (tmp_path / "marks.truth.json").mkdir()  # a folder where the truth goes
    with pytest.raises(hp.OutputError, match="marks.truth.json: it is a folder"):
        write_simulation(mcpherson, tmp_path / "marks.csv")
    assert [p.name for p in tmp_path.iterdir()] == ["marks.truth.json"]


def identification_errors(simulation):
    result = hp.identify(simulation.measurement, simulation.mechanism)
    errors = {}
    for true in simulation.truth.joints:
        found = result.joint(true.name)
        gap = found.location - true.location
        if true.type in ("revolute", "cylindrical"):
            gap -= (gap @ found.axis) * found.axis
        angle = None
        if true.axis is not None:
            angle = np.degrees(np.arccos(min(1.0, abs(float(np.dot(found.axis, true.axis))))))
        errors[true.name] = (float(np.linalg.norm(gap)), angle)
    return errors


@pytest.mark.parametrize("name", ["mcpherson-rigid", "double-wishbone"])
def test_ideal_models_are_identified_exactly_even_with_body_motion(name):
    errors = identification_errors(simulate(read_model(name), fz=FZ, rack=RACK, body_motion=True, seed=11))
    for joint, (location, angle) in errors.items():
        assert location < 1e-6, joint
        assert angle is None or angle < 1e-6, joint


def test_mcpherson_ideal_joints_exact_and_elastic_ones_where_their_deflections_put_them(
    mcpherson, predicted_bias
):
    errors = identification_errors(mcpherson)
    for joint in ("front_ball", "rear_ball", "tie_rod_outer", "tie_rod_inner"):
        assert errors[joint][0] < 1e-4, joint
    # The bushings and the top mount deflect: the geometric estimate lands where the deflections
    # put it (exactly for a bushing, to first order for the strut), not merely "a few mm off".
    result = hp.identify(mcpherson.measurement, mcpherson.mechanism)
    predicted = predicted_bias(mcpherson)
    for joint in ("bushing_A", "bushing_B"):
        assert np.linalg.norm(result.joint(joint).location - predicted[joint]["location"]) < 1e-6, joint
    strut = result.joint("strut")
    assert np.linalg.norm(strut.location - predicted["strut"]["location"]) < 0.01 * errors["strut"][0]
    off_axis = np.degrees(np.arccos(min(1.0, abs(float(strut.axis @ predicted["strut"]["axis"])))))
    assert off_axis < 0.01 * errors["strut"][1]
    assert errors["bushing_A"][0] < errors["bushing_B"][0]  # the stiff one less, as in the paper


def test_a_model_file_read_by_path_is_simulated_under_its_own_name(tmp_path):
    from importlib import resources

    text = (resources.files("hardpoints.sim") / "models" / "double-wishbone.toml").read_text()
    path = tmp_path / "my_suspension.toml"
    path.write_text(text.replace('name = "double-wishbone"', 'name = "my suspension"'))
    simulation = simulate(read_model(str(path)), fz=[2000.0, 6000.0])
    assert simulation.model.source == str(path) and simulation.mechanism.name == "my suspension"
    assert simulation.load_cases == ("fz2000", "fz6000")


def test_a_model_without_inputs_has_one_load_case_named_design():
    from hardpoints.io.model import parse_model

    model = parse_model(
        """
ground = "frame"
[bodies.frame.marks]
A = [0.0, 100.0, 0.0]
B = [100.0, 0.0, 0.0]
C = [0.0, 0.0, 100.0]
[bodies.arm.marks]
A = [10.0, 0.0, -100.0]
B = [0.0, 10.0, -300.0]
C = [-10.0, 5.0, -450.0]
[[joints]]
name = "hinge"
type = "revolute"
bodies = ["frame", "arm"]
at = [0.0, 0.0, 0.0]
axis = [0.0, 1.0, 0.0]
[[bushings]]
name = "torsion"
bodies = ["frame", "arm"]
at = [0.0, 0.0, 0.0]
axis = [0.0, 1.0, 0.0]
axial = 1000.0
radial = 1000.0
torsional = 1.0e5
conical = 1.0e6
[[loads]]
name = "push"
body = "arm"
at = [0.0, 0.0, -400.0]
force = [100.0, 0.0, 0.0]
"""
    )
    simulation = simulate(model)
    assert simulation.load_cases == ("design",) and simulation.reference == "design"
    assert simulation.residuals["force_N"] < 1e-6


# ------------------------------------------------------------------ failures and warnings
FRAME_MARKS = """
[bodies.frame.marks]
F1 = [0.0, 100.0, 50.0]
F2 = [100.0, 0.0, 50.0]
F3 = [0.0, 0.0, 150.0]
"""

#: A crank turned by a driven slider through a link, without elasticity (see the file); no
#: equilibrium beyond rack = 123.6 mm, where the link cannot reach the slider.
SLIDER_CRANK = (Path(__file__).parent / "slider_crank.toml").read_text(encoding="utf-8")


def crank_angle_deg(rack):
    """The crank's turn about Z (deg) from the loop's closure, for the slider at 200 + rack mm.

    The crank pin at 100 (-sin a, cos a, 0) stays 223.607 mm (sqrt(200^2 + 100^2)) from the slider
    pin at (x, 0, 0): x^2 + 200 x sin(a) + 100^2 = 200^2 + 100^2.
    """
    x = 200.0 + np.asarray(rack)
    return np.degrees(np.arcsin((200.0**2 - x**2) / (200.0 * x)))


#: A slider on a prismatic joint along X, pulled by the load f (N) against a spring from x = -500 mm:
#: the spring's compression force is -f in equilibrium, whatever its rate and preload.
SLIDER_SPRING = (
    """
name = "slider spring"
ground = "frame"

[inputs]
f = 0.0
"""
    + FRAME_MARKS
    + """
[bodies.slider.marks]
S1 = [10.0, 20.0, 30.0]
S2 = [60.0, -20.0, 0.0]
S3 = [-30.0, 10.0, -40.0]

[[joints]]
name = "slide"
type = "prismatic"
bodies = ["frame", "slider"]
at = [0.0, 0.0, 0.0]
axis = [1.0, 0.0, 0.0]

[[springs]]
name = "coil"
bodies = ["frame", "slider"]
from = [-500.0, 0.0, 0.0]
to = [0.0, 0.0, 0.0]
rate = 10.0
preload = 20.0

[[loads]]
name = "pull"
body = "slider"
at = [0.0, 0.0, 0.0]
direction = [1.0, 0.0, 0.0]
input = "f"
"""
)

#: An arm on a hinge about Z held by a torsion bushing (1e5 N*mm/rad), pushed along Y at 400 mm:
#: it turns by the angle t with 400 f cos(t) = 1e5 t.
ARM_ON_Z = (
    """
name = "arm on z"
ground = "frame"

[inputs]
f = 0.0
"""
    + FRAME_MARKS
    + """
[bodies.arm.marks]
A1 = [100.0, 10.0, 0.0]
A2 = [250.0, -10.0, 20.0]
A3 = [380.0, 0.0, -20.0]

[[joints]]
name = "hinge"
type = "revolute"
bodies = ["frame", "arm"]
at = [0.0, 0.0, 0.0]
axis = [0.0, 0.0, 1.0]

[[bushings]]
name = "torsion"
bodies = ["frame", "arm"]
at = [0.0, 0.0, 0.0]
axis = [0.0, 0.0, 1.0]
axial = 1000.0
radial = 1000.0
torsional = 1.0e5
conical = 1.0e6

[[loads]]
name = "push"
body = "arm"
at = [400.0, 0.0, 0.0]
direction = [0.0, 1.0, 0.0]
input = "f"
"""
)


def arm_angle_deg(force):
    from scipy.optimize import brentq

    return np.degrees(brentq(lambda t: 400.0 * force * np.cos(t) - 1.0e5 * t, 0.0, np.pi / 2))


def simulation_warnings(*args, **kwargs):
    """simulate(...) and the messages of the SimulationWarnings it issued."""
    import warnings

    from hardpoints.sim import SimulationWarning

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        simulation = simulate(*args, **kwargs)
    assert all(issubclass(w.category, SimulationWarning) for w in caught), [str(w.message) for w in caught]
    return simulation, [str(w.message) for w in caught]


def test_skip_failed_leaves_out_the_load_case_without_equilibrium():
    from hardpoints.io.model import parse_model

    model = parse_model(SLIDER_CRANK, source="crank.toml")
    simulation, messages = simulation_warnings(model, rack=[50.0, 1000.0, 100.0], skip_failed=True)
    assert simulation.load_cases == ("rack50", "rack100") == simulation.measurement.load_cases
    assert simulation.truth.load_cases == simulation.load_cases and simulation.inputs["rack"].tolist() == [
        50,
        100,
    ]
    left_out, steered = messages  # the middle case was the default reference: chosen again
    assert left_out == (
        "crank.toml: no static equilibrium found within 32 load steps for load case rack1000 "
        "(rack = 1000 mm): left out of the measurement and the truth; the reference load case is now rack100"
    )
    # only the other cases, simulated without the failed one, are what was kept
    alone, again = simulation_warnings(model, rack=[50.0, 100.0])
    assert again == [steered]
    assert simulation.reference == alone.reference == "rack100"
    assert np.abs(simulation.measurement.points - alone.measurement.points).max() <= 1e-12
    # the crank is turned as the closed loop says: beyond 45 degrees at rack 100 only
    turn = crank_angle_deg([50.0, 100.0])
    assert abs(turn[0]) < 45.0 < abs(turn[1])
    assert steered.startswith("crank.toml: body 'crank' (loaded by 'weight') is steered beyond 45 degrees")
    assert f"in load case rack100 ({turn[1]:.1f} deg)" in steered and "rack50" not in steered


def test_a_failed_reference_load_case_is_an_error_even_with_skip_failed():
    from hardpoints.io.model import parse_model
    from hardpoints.sim import SimulationError

    model = parse_model(SLIDER_CRANK, source="crank.toml")
    with pytest.raises(
        SimulationError,
        match=r"load case rack1000 \(rack = 1000 mm\).*the reference load case rack1000 is among",
    ):
        simulate(model, rack=[0.0, 1000.0], reference="rack1000", skip_failed=True)


def test_a_spring_in_tension_is_warned_of():
    from hardpoints.io.model import parse_model

    simulation, messages = simulation_warnings(
        parse_model(SLIDER_SPRING, source="s.toml"), inputs={"f": [-50.0, 50.0]}
    )
    assert len(messages) == 1
    assert messages[0].startswith(
        "s.toml: spring 'coil' is in tension (its compression force is below 0) in "
    )
    assert "load case f50 (-50.0 N)" in messages[0] and "f-50" not in messages[0]  # compression = -f
    assert simulation.load_cases == ("f-50", "f50")


def test_a_steered_loaded_body_and_a_turned_bushing_are_warned_of():
    from hardpoints.io.model import parse_model

    forces = [100.0, 200.0, 500.0]
    angle = {f: arm_angle_deg(f) for f in forces}  # 21.3, 36.7, 59.0 deg
    assert angle[100.0] < 30.0 < angle[200.0] < 45.0 < angle[500.0]
    _, messages = simulation_warnings(parse_model(ARM_ON_Z, source="arm.toml"), inputs={"f": forces})
    steered, turned = messages
    assert steered == (
        f"arm.toml: body 'arm' (loaded by 'push') is steered beyond 45 degrees about the ground's Z axis in "
        f"load case f500 ({angle[500.0]:.1f} deg): no real suspension steers that far; check the rack travel "
        "and the loads"
    )
    assert turned.startswith("arm.toml: bushing 'torsion' is turned beyond 30 degrees in load cases ")
    assert f"f200 ({angle[200.0]:.1f} deg), f500 ({angle[500.0]:.1f} deg):" in turned and "f100" not in turned


@pytest.mark.parametrize("name", ["mcpherson", "mcpherson-rigid", "double-wishbone"])
def test_no_warning_for_the_builtin_models_in_the_papers_load_cases(name):
    simulation, messages = simulation_warnings(read_model(name), fz=FZ, rack=RACK)
    assert messages == [] and len(simulation.load_cases) == 9
