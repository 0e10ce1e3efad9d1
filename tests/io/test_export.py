"""hardpoints.io.export: each format read back by a parser of its own, against the result's joints."""

from __future__ import annotations

import copy
import json
import re
import tomllib

import numpy as np
import pytest

import hardpoints as hp
from hardpoints import sim
from hardpoints.errors import InputError, MechanismError
from hardpoints.io import export_text
from hardpoints.io.model import read_model
from hardpoints.mechanism import JointSpec, Mechanism

# The built-in mcpherson's joints and the Adams/Car names docs/export.md gives them.
MCPHERSON_NAMES = {
    "lca_front_outer": "front_ball",
    "lca_rear_outer": "rear_ball",
    "lca_front": "bushing_B",
    "lca_rear": "bushing_A",
    "top_mount": "strut",
    "tierod_outer": "tie_rod_outer",
    "tierod_inner": "tie_rod_inner",
}

# The member tree of Chrono::Vehicle's own templates, projectchrono/chrono,
# data/vehicle/generic/suspension/MacPhersonStrut.json (commit 24ceac1) and
# data/vehicle/generic/suspension/DoubleWishbone.json (commit c9b2e70); None: a leaf.
_SPINDLE = {"Mass": None, "COM": None, "Inertia": None, "Radius": None, "Width": None}
_ARM_LOCATIONS = {"Location Chassis Front": None, "Location Chassis Back": None, "Location Upright": None}
_DW_BODY = {
    "Mass": None,
    "COM": None,
    "Moments of Inertia": None,
    "Products of Inertia": None,
    "Radius": None,
}
CHRONO_MACPHERSON = {
    "Name": None, "Type": None, "Template": None,
    "Spindle": _SPINDLE,
    "Upright": {"Mass": None, "COM": None, "Inertia": None, "Radius": None},
    "Control Arm": {"Mass": None, "COM": None, "Inertia": None, "Radius": None, **_ARM_LOCATIONS},
    "Strut": {"Mass": None, "Inertia": None, "Radius": None},
    "Tierod": {"Location Chassis": None, "Location Upright": None},
    "Spring": {
        "Location Chassis": None, "Location Upright": None, "Spring Coefficient": None, "Free Length": None
    },
    "Shock": {"Location Chassis": None, "Location Upright": None, "Damping Coefficient": None},
    "Axle": {"Inertia": None},
}  # fmt: skip
CHRONO_DOUBLE_WISHBONE = {
    "Name": None, "Type": None, "Template": None,
    "Spindle": _SPINDLE,
    "Upright": _DW_BODY,
    "Upper Control Arm": {**_DW_BODY, **_ARM_LOCATIONS},
    "Lower Control Arm": {**_DW_BODY, **_ARM_LOCATIONS},
    "Tierod": {"Location Chassis": None, "Location Upright": None},
    "Spring": {
        "Location Chassis": None, "Location Arm": None, "Spring Coefficient": None, "Free Length": None
    },
    "Shock": {"Location Chassis": None, "Location Arm": None, "Damping Coefficient": None},
    "Axle": {"Inertia": None},
}  # fmt: skip


@pytest.fixture(scope="module")
def mcpherson():
    simulation = sim.simulate(
        read_model("mcpherson"), fz=[1000.0, 4000.0, 7000.0], rack=[-40.0, 0.0, 40.0], noise_mm=0.02, seed=3
    )
    return simulation, hp.identify(simulation.measurement, simulation.mechanism)


@pytest.fixture(scope="module")
def wishbone():
    simulation = sim.simulate(
        read_model("double-wishbone"), fz=[1000.0, 4000.0, 7000.0], rack=[-40.0, 0.0, 40.0]
    )
    return simulation, hp.identify(simulation.measurement, simulation.mechanism)


# ------------------------------------------------------------------------------ small parsers
def teimorbit(text):
    """The blocks of a TeimOrbit file: {block: {"keys": {KEY: value}, "rows": [[fields]], "lines": n}}."""
    blocks, current = {}, None
    for line in text.splitlines():
        if line.startswith("$"):
            if current is not None and re.fullmatch(r"\$-+[A-Z_]+", line):
                current = None
            continue
        header = re.fullmatch(r"\[([A-Z_]+)\]", line)
        if header:
            current = blocks.setdefault(header.group(1), {"keys": {}, "rows": [], "columns": None})
            continue
        assignment = re.fullmatch(r"(\w+) = (.*)", line)
        if assignment:
            value = assignment.group(2)
            current["keys"][assignment.group(1)] = value[1:-1] if value.startswith("'") else float(value)
        elif line.startswith("{"):
            current["columns"] = line.strip("{}").split()
        elif line.strip():
            current["rows"].append(re.findall(r"'((?:[^']|'')*)'|(\S+)", line))
    return blocks


def hardpoint_rows(text):
    """{name: (symmetry, array of x, y, z)} of the [HARDPOINT] block."""
    block = teimorbit(text)["HARDPOINT"]
    assert block["columns"] == ["hardpoint_name", "symmetry", "x_value", "y_value", "z_value"]
    rows = {}
    for fields in block["rows"]:
        (name, _), (symmetry, _), *numbers = fields
        rows[name] = (symmetry, np.array([float(number) for _, number in numbers]))
    return rows


def simple_yaml(text):
    """The YAML subset the open-kinematics export writes: scalars, one nested map of flow maps or null."""
    data, inner = {}, None
    for line in text.splitlines():
        line = re.sub(r"\s+#.*$", "", line) if not line.startswith("#") else ""
        if not line.strip():
            continue
        key, _, value = line.strip().partition(":")
        value = value.strip()
        if not line.startswith(" "):
            inner = None
            if value:
                data[key] = json.loads(value) if value.startswith('"') else value
            else:
                inner = data[key] = {}
        elif value == "null":
            inner[key] = None
        else:
            pairs = {k.strip(): float(v) for k, v in (p.split(":") for p in value.strip("{}").split(","))}
            inner[key] = np.array([pairs["x"], pairs["y"], pairs["z"]])
    return data


def key_tree(data):
    return {
        k: (key_tree(v) if isinstance(v, dict) else None)
        for k, v in data.items()
        if not k.startswith("_hardpoints")
    }


def nulls(data, path=""):
    out = []
    for k, v in data.items():
        if k.startswith("_"):
            continue
        here = f"{path}/{k}" if path else k
        out += nulls(v, here) if isinstance(v, dict) else ([here] if v is None else [])
    return out


# ----------------------------------------------------------------------------------- adams
def test_adams_rows_are_the_joints_named_as_documented(mcpherson):
    _, result = mcpherson
    text, warnings = export_text(result, "adams")
    rows = hardpoint_rows(text)
    assert set(rows) == set(MCPHERSON_NAMES)
    for name, joint in MCPHERSON_NAMES.items():
        symmetry, xyz = rows[name]
        assert symmetry == "left"
        # Adams/Car's frame: X rearward, Y right, Z up
        np.testing.assert_allclose(xyz, result.joint(joint).location * [-1.0, -1.0, 1.0], rtol=0, atol=1e-9)
        assert xyz[1] < 0  # the left corner
    blocks = teimorbit(text)
    assert blocks["UNITS"]["keys"] == {
        "LENGTH": "mm", "FORCE": "newton", "ANGLE": "deg", "MASS": "kg", "TIME": "second"
    }  # fmt: skip
    header = blocks["MDI_HEADER"]["keys"]
    assert header["FILE_TYPE"] == "hpt" and header["FILE_FORMAT"] == "ASCII"
    # HEADER_SIZE counts the header's lines from its $--- rule, as Adams/Car writes it
    lines = text.splitlines()
    assert lines[0].startswith("$---") and lines[0].endswith("MDI_HEADER")
    assert lines[int(header["HEADER_SIZE"])].startswith("$---") and lines[
        int(header["HEADER_SIZE"])
    ].endswith("UNITS")
    assert "X rearward, Y right, Z up" in text
    assert not any("not written" in w for w in warnings)


def test_export_names_from_the_mechanism_file(mcpherson, tmp_path):
    simulation, result = mcpherson
    given = {"front_ball": "hpl_arm_a_ball", "strut": "hpl_strut_top", "tie_rod_inner": "hps_rack_end"}
    joints = tuple(
        JointSpec(j.name, j.type, j.parts, j.guess, export_name=given.get(j.name))
        for j in simulation.mechanism.joints
    )
    mechanism = Mechanism(name="corner", joints=joints)
    path = tmp_path / "corner.mechanism.toml"
    path.write_text(mechanism.to_toml())
    read = hp.read_mechanism(path)
    assert {j.name: j.export_name for j in read.joints if j.export_name} == given  # written back and read
    rows = hardpoint_rows(export_text(result, "adams", read)[0])
    assert (
        rows["arm_a_ball"][0] == "left" and rows["strut_top"][0] == "left" and rows["rack_end"][0] == "single"
    )
    adams = np.array([-1.0, -1.0, 1.0])  # Adams/Car's frame
    np.testing.assert_allclose(rows["arm_a_ball"][1], result.joint("front_ball").location * adams, atol=1e-9)
    np.testing.assert_allclose(rows["rack_end"][1], result.joint("tie_rod_inner").location * adams, atol=1e-9)
    assert "lca_front_outer" not in rows and "lca_rear_outer" in rows  # the others keep their defaults


def test_an_export_name_must_be_a_plain_identifier():
    data = {"joints": [{"name": "a", "type": "spherical", "parts": ["x", "y"], "export_name": "lca front"}]}
    with pytest.raises(MechanismError, match=r"m\.toml, joint 'a': export_name must be a plain identifier"):
        Mechanism.from_dict(data, source="m.toml")
    data["joints"][0]["export_name"] = "hpl_lca_front"
    assert tomllib.loads(Mechanism.from_dict(data).to_toml())["joints"][0]["export_name"] == "hpl_lca_front"


def test_two_joints_under_one_name_are_refused(mcpherson):
    simulation, result = mcpherson
    joints = tuple(
        JointSpec(j.name, j.type, j.parts, export_name="hpl_ball" if "ball" in j.name else None)
        for j in simulation.mechanism.joints
    )
    mechanism = Mechanism(name="corner", joints=joints, source="corner.toml")
    with pytest.raises(
        InputError, match=r"corner\.toml: joints 'front_ball' and 'rear_ball' are both exported"
    ):
        export_text(result, "adams", mechanism)


def test_a_joint_without_a_location_is_named_and_not_written(mcpherson):
    _, result = mcpherson
    broken = copy.deepcopy(result)
    broken.joint("bushing_A").location = np.full(3, np.nan)
    broken.joint("tie_rod_outer").location = None
    text, warnings = export_text(broken, "adams")
    rows = hardpoint_rows(text)
    assert "lca_rear" not in rows and "tierod_outer" not in rows and "lca_front" in rows
    assert not re.search(
        r"nan", "".join(line for line in text.splitlines() if not line.startswith("$")), re.I
    )
    assert any("'bushing_A'" in w and "not a number" in w for w in warnings)
    assert any("'tie_rod_outer'" in w and "no location" in w for w in warnings)
    # Chrono and open-kinematics read a number at every point: no file rather than a null
    with pytest.raises(InputError, match=r"chrono: .*(hpl_lca_rear|hpl_tierod_outer) .*no location"):
        export_text(broken, "chrono")
    with pytest.raises(InputError, match=r"open-kinematics: .*(hpl_lca_rear|hpl_tierod_outer) .*no location"):
        export_text(broken, "open-kinematics")


def test_a_right_hand_corner_is_written_as_the_left(mcpherson):
    _, result = mcpherson
    right = copy.deepcopy(result)
    for joint in right.joints:
        joint.location = joint.location * [1.0, -1.0, 1.0]
        joint.axis = None if joint.axis is None else joint.axis * [1.0, -1.0, 1.0]
    rows, mirrored = (
        hardpoint_rows(export_text(result, "adams")[0]),
        hardpoint_rows(export_text(right, "adams")[0]),
    )
    for name in rows:
        np.testing.assert_allclose(mirrored[name][1], rows[name][1], rtol=0, atol=1e-9)
    _, warnings = export_text(right, "adams", side="left")
    assert any("--side left" in w and "negative y" in w for w in warnings)


# ---------------------------------------------------------------------------------- chrono
def test_chrono_macpherson_has_the_templates_members_in_metres(mcpherson):
    _, result = mcpherson
    text, warnings = export_text(result, "chrono")
    data = json.loads(text)
    assert key_tree(data) == CHRONO_MACPHERSON
    assert data["Type"] == "Suspension" and data["Template"] == "MacPhersonStrut"
    assert nulls(data) == []

    def m(joint):
        return result.joint(joint).location / 1000.0

    arm = data["Control Arm"]
    np.testing.assert_allclose(arm["Location Chassis Front"], m("bushing_B"), rtol=0, atol=1e-9)
    np.testing.assert_allclose(arm["Location Chassis Back"], m("bushing_A"), rtol=0, atol=1e-9)
    # two lower links: the identified steer axis at the mean height of their ball joints
    p, u = result.suspension.steer_axis_point_mm, result.suspension.steer_axis_direction
    height = 0.5 * (result.joint("front_ball").location[2] + result.joint("rear_ball").location[2])
    ball = (p + u * (height - p[2]) / u[2]) / 1000.0
    np.testing.assert_allclose(arm["Location Upright"], ball, rtol=0, atol=1e-12)
    assert any("Control Arm/Location Upright is the identified steer axis" in w for w in warnings)
    np.testing.assert_allclose(data["Tierod"]["Location Chassis"], m("tie_rod_inner"), rtol=0, atol=1e-9)
    np.testing.assert_allclose(data["Tierod"]["Location Upright"], m("tie_rod_outer"), rtol=0, atol=1e-9)
    # the strut's top: the top mount moved horizontally onto the steer axis at its own height
    z = result.joint("strut").location[2]
    top, axis = (p + u * (z - p[2]) / u[2]) / 1000.0, result.joint("strut").axis
    for element in ("Spring", "Shock"):
        np.testing.assert_allclose(data[element]["Location Chassis"], top, rtol=0, atol=1e-12)
        low = np.array(data[element]["Location Upright"])
        offset = low - top
        assert np.linalg.norm(offset - np.dot(offset, axis) * axis) < 1e-12  # on the strut axis
        assert abs(np.dot(ball - low, axis)) < 1e-12  # where it passes nearest the ball joint
    assert any("hpl_top_mount moved" in w and "onto the identified steer axis" in w for w in warnings)
    # the spindle's centre of mass is the [suspension] wheel centre; the rest placeholders, in SI
    np.testing.assert_allclose(data["Spindle"]["COM"], np.array(result.suspension.wheel_centre_mm) / 1000.0)
    assert data["Spring"]["Spring Coefficient"] == pytest.approx(369149.0)  # Chrono's generic, N/m
    assert data["Spring"]["Free Length"] == pytest.approx(np.linalg.norm(top - low))  # installed, no preload
    assert "spindle.mass_kg" in data["_hardpoints_placeholders"]
    assert any("spindle.mass_kg" in w and "placeholders of a generic passenger car" in w for w in warnings)
    assert "Camber Angle (deg)" not in data and "Toe Angle (deg)" not in data  # optional: left out


def test_chrono_values_from_a_vehicle_file_are_converted_to_si(mcpherson, tmp_path):
    from hardpoints.io.export import read_vehicle

    _, result = mcpherson
    path = tmp_path / "vehicle.toml"
    path.write_text(
        "[spindle]\nmass_kg = 3.5\ninertia_kg_mm2 = [1000.0, 2000.0, 3000.0]\n"
        "[spring]\nrate_n_per_mm = 25.0\nfree_length_mm = 410.0\n[shock]\ndamping_n_s_per_mm = 2.5\n"
    )
    data, warnings = export_text(result, "chrono", vehicle=read_vehicle(path))
    data = json.loads(data)
    assert data["Spindle"]["Mass"] == 3.5
    np.testing.assert_allclose(data["Spindle"]["Inertia"], [1e-3, 2e-3, 3e-3], rtol=1e-12)  # kg*m^2
    assert data["Spring"]["Spring Coefficient"] == pytest.approx(25000.0, rel=1e-12)  # N/m
    assert data["Spring"]["Free Length"] == pytest.approx(0.41, rel=1e-12)  # m
    assert data["Shock"]["Damping Coefficient"] == pytest.approx(2500.0, rel=1e-12)  # N*s/m
    assert "spindle.mass_kg" not in data["_hardpoints_placeholders"]
    assert "upright.mass_kg" in data["_hardpoints_placeholders"]
    path.write_text("[spindle]\nmass = 3.5\n")
    with pytest.raises(InputError, match=r"vehicle.toml: \[spindle\] mass: not a key of a vehicle file"):
        read_vehicle(path)
    path.write_text("[spindle]\ninertia_kg_mm2 = [1.0, 2.0]\n")
    with pytest.raises(
        InputError, match=r"inertia_kg_mm2 = \[1.0, 2.0\]: expected a list of 3 finite numbers"
    ):
        read_vehicle(path)


def test_the_vehicle_template_reads_back_to_the_placeholders():
    from hardpoints.io.export import read_vehicle, vehicle_template
    from hardpoints.io.export.vehicle import VEHICLE_KEYS

    data = tomllib.loads(vehicle_template())
    given = {k.path: k.placeholder for k in VEHICLE_KEYS if k.placeholder is not None}
    read = {f"{section}.{name}": value for section, table in data.items() for name, value in table.items()}
    assert read == {k: list(v) if isinstance(v, tuple) else v for k, v in given.items()}
    assert read_vehicle(None).values == {}


def test_chrono_double_wishbone_puts_the_pivots_on_the_true_axes(wishbone):
    simulation, result = wishbone
    text, warnings = export_text(result, "chrono", vehicle=_wheel_only())
    data = json.loads(text)
    assert key_tree(data) == CHRONO_DOUBLE_WISHBONE and data["Template"] == "DoubleWishbone"
    assert nulls(data) == []
    truth = simulation.model.hardpoints
    for arm, prefix in (("Upper Control Arm", "upper"), ("Lower Control Arm", "lower")):
        front = np.array(data[arm]["Location Chassis Front"]) * 1000.0
        back = np.array(data[arm]["Location Chassis Back"]) * 1000.0
        np.testing.assert_allclose(
            data[arm]["Location Upright"], result.joint(f"{prefix}_ball").location / 1000.0, rtol=0, atol=1e-9
        )
        # on the model's own pivot axis (through its two bushings), 200 mm apart, front first
        a, b = np.asarray(truth[f"{prefix}_front"]), np.asarray(truth[f"{prefix}_rear"])
        u = (a - b) / np.linalg.norm(a - b)
        for p in (front, back):
            assert np.linalg.norm((p - b) - np.dot(p - b, u) * u) < 1e-6
        assert np.linalg.norm(front - back) == pytest.approx(200.0, abs=1e-9) and front[0] > back[0]
        np.testing.assert_allclose(0.5 * (front + back), result.joint(f"{prefix}_pivot").location, atol=1e-9)
    assert "spring.chassis_mm" in data["_hardpoints_placeholders"]
    assert any("pivot axis" in w for w in warnings)
    with pytest.raises(InputError, match="chrono: Spindle/COM: the wheel centre is not known"):
        export_text(result, "chrono")


def _wheel_only():
    """Vehicle data giving only the wheel (the double-wishbone model has no [suspension] table)."""
    from hardpoints.io.export import VehicleData

    return VehicleData({"wheel.centre_mm": (0.0, 780.0, 300.0), "wheel.spin_axis": (0.0, 1.0, 0.0)})


def test_chrono_needs_a_strut_or_an_upper_arm(wishbone):
    _, result = wishbone
    lower_only = copy.deepcopy(result)
    lower_only.joints = [j for j in lower_only.joints if j.name != "upper_pivot" and j.name != "upper_ball"]
    with pytest.raises(InputError, match="chrono: the result has neither a strut top mount"):
        export_text(lower_only, "chrono")


# ------------------------------------------------------------------------- open-kinematics
def test_open_kinematics_geometry_in_mm(mcpherson, wishbone):
    import yaml  # an independent YAML reader (a test dependency)

    _, result = mcpherson
    text, warnings = export_text(result, "open-kinematics")
    data = yaml.safe_load(text)
    assert (data["type"], data["units"], data["side"], data["name"]) == (
        "macpherson",
        "millimeters",
        "left",
        "mcpherson",
    )
    points = {k: np.array([v["x"], v["y"], v["z"]]) for k, v in data["hardpoints"].items()}
    expected = {
        "lower_wishbone_inboard_front": "bushing_B",
        "lower_wishbone_inboard_rear": "bushing_A",
        "trackrod_inboard": "tie_rod_inner",
        "trackrod_outboard": "tie_rod_outer",
    }
    for name, joint in expected.items():
        np.testing.assert_allclose(points[name], result.joint(joint).location, rtol=0, atol=1e-9)
    ball, top = points["lower_wishbone_outboard"], points["strut_top"]
    np.testing.assert_allclose(points["strut_bottom"], ball + 0.4 * (top - ball), rtol=0, atol=1e-9)
    np.testing.assert_allclose(points["axle_outboard"], result.suspension.wheel_centre_mm, atol=1e-12)
    np.testing.assert_allclose(
        points["axle_inboard"], points["axle_outboard"] - [0.0, 100.0, 0.0], atol=1e-12
    )
    tyre = data["config"]["wheel"]["tire"]  # its nominal radius: the wheel centre's height above our ground
    radius = (tyre["rim_diameter"] * 25.4 + 2 * tyre["aspect_ratio"] * tyre["section_width"]) / 2
    assert radius == pytest.approx(300.0, abs=1e-9)
    assert any("tyre aspect ratio" in w for w in warnings)

    _, result = wishbone
    data = yaml.safe_load(export_text(result, "open-kinematics", vehicle=_wheel_only())[0])
    points = {k: np.array([v["x"], v["y"], v["z"]]) for k, v in data["hardpoints"].items()}
    np.testing.assert_allclose(
        points["upper_wishbone_outboard"], result.joint("upper_ball").location, atol=1e-9
    )
    np.testing.assert_allclose(
        points["lower_wishbone_outboard"], result.joint("lower_ball").location, atol=1e-9
    )
    assert data["actuation"] == {"type": "direct", "mount": "lower_wishbone"} and data["spring"] == {
        "type": "none"
    }


def test_the_brake_and_drive_shares_of_the_vehicle_file_reach_open_kinematics_only(mcpherson, tmp_path):
    # open-kinematics' VehicleConfig reads front_brake_bias (0 to 1) and driven_axle (front or rear),
    # both optional (src/kinematics/core/schema/config.py:79-80 at 3cfc66a): written when the vehicle
    # file gives them, left out otherwise (no placeholder). Chrono's suspension templates read neither
    # (its brake split is the brake files' Maximum Torque, its driven axles the vehicle file's
    # Driveline/Suspension Indexes: files the export does not write).
    import yaml

    from hardpoints.io.export import read_vehicle

    _, result = mcpherson
    config = yaml.safe_load(export_text(result, "open-kinematics")[0])["config"]
    assert "front_brake_bias" not in config and "driven_axle" not in config
    path = tmp_path / "vehicle.toml"
    for drive, axle in ((1.0, "front"), (0.0, "rear")):
        path.write_text(f"[vehicle]\nbrake_front_fraction = 0.7\ndrive_front_fraction = {drive}\n")
        text, warnings = export_text(result, "open-kinematics", vehicle=read_vehicle(path))
        config = yaml.safe_load(text)["config"]
        assert (config["front_brake_bias"], config["driven_axle"]) == (0.7, axle)
        assert not any("brake_front_fraction" in w or "drive_front_fraction" in w for w in warnings)
    path.write_text("[vehicle]\ndrive_front_fraction = 0.6\n")
    text, warnings = export_text(result, "open-kinematics", vehicle=read_vehicle(path))
    assert "driven_axle" not in yaml.safe_load(text)["config"]
    assert any("driven_axle left out" in w and "0.6 of it at the front" in w for w in warnings)
    path.write_text("[vehicle]\nbrake_front_fraction = 0.7\ndrive_front_fraction = 1.0\n")
    data = json.loads(export_text(result, "chrono", vehicle=read_vehicle(path))[0])
    assert "0.7" not in json.dumps(data["_hardpoints_placeholders"]) and "vehicle.brake" not in json.dumps(
        data
    )
    path.write_text("[vehicle]\nbrake_front_fraction = 1.5\n")
    with pytest.raises(
        InputError, match=r"\[vehicle\] brake_front_fraction = 1.5: expected a fraction, 0 to 1"
    ):
        read_vehicle(path)


def test_an_unknown_format_is_refused(mcpherson):
    with pytest.raises(InputError, match="unknown export format 'csv'; known formats are adams, chrono"):
        export_text(mcpherson[1], "csv")


def test_the_docs_give_the_default_names_and_the_pivot_spacing_of_the_code():
    from pathlib import Path

    from hardpoints.io.export import DEFAULT_NAMES, PIVOT_HALF_SPACING_MM

    docs = (Path(__file__).resolve().parents[2] / "docs" / "export.md").read_text(encoding="utf-8")
    rows = {
        (cells[1].strip("`"), cells[2]): cells[3].split()[0].strip("`")
        for line in docs.splitlines()
        if line.startswith("| `") and len(cells := [c.strip() for c in line.strip("|").split("|")]) == 4
        and cells[2] in {"spherical", "elastic", "strut", "revolute", "spherical_translational"}
    }  # fmt: skip
    assert rows == dict(DEFAULT_NAMES)
    assert f"{2 * PIVOT_HALF_SPACING_MM:g} mm apart" in " ".join(docs.split())


def test_a_fit_gives_chrono_the_bushing_data_of_the_control_arm(mcpherson, tmp_path):
    # A fit's stiffnesses (N/mm, N*mm/rad) of the two arm bushings at the control arm's front and
    # back points, as SI Chrono Bushing Data: constrained translations the radial stiffnesses in
    # parallel, constrained rotations the conical ones plus the radial ones at their lever arms from
    # the joint's centre, the free rotation the torsional ones; computed here from the numbers given.
    _, result = mcpherson
    given = {
        "bushing_B": {"radial": 1250.0, "axial": 410.0, "torsional": 6.1e4, "conical": 1.1e6},
        "bushing_A": {"radial": 5900.0, "axial": 1480.0, "torsional": 1.4e5, "conical": 2.9e6},
    }
    fit = {
        "joints": [{"name": name, "model_element": name} for name in given],
        "parameters": [
            {"name": f"{name}.{key}", "value": value, "determined": True}
            for name, values in given.items()
            for key, value in values.items()
        ],
    }
    data = json.loads(export_text(result, "chrono", fit=fit)[0])["Control Arm"]
    front, back = (np.array(data[f"Location Chassis {k}"]) for k in ("Front", "Back"))  # m
    centre = (front + back) / 2
    bushing = data["Bushing Data"]
    k_b, k_a = (given[n]["radial"] * 1e3 for n in ("bushing_B", "bushing_A"))  # N/m
    assert bushing["Stiffness Linear"] == pytest.approx(k_b + k_a, rel=1e-12)
    lever = k_b * np.sum((front - centre) ** 2) + k_a * np.sum((back - centre) ** 2)  # N*m/rad
    conical = (given["bushing_B"]["conical"] + given["bushing_A"]["conical"]) * 1e-3
    assert bushing["Stiffness Rotational"] == pytest.approx(conical + lever, rel=1e-12)
    torsional = (given["bushing_B"]["torsional"] + given["bushing_A"]["torsional"]) * 1e-3
    assert bushing["DOF"]["Stiffness Rotational"] == pytest.approx(torsional, rel=1e-12)
    assert bushing["Damping Linear"] == pytest.approx(35.0e3)  # not measured: the placeholder, N*s/m
    assert bushing["DOF"]["Stiffness Linear"] == 0.0
    # a stiffness the fit did not determine is the placeholder, named
    fit["parameters"][3]["determined"] = False  # bushing_B.conical
    text, warnings = export_text(result, "chrono", fit=fit)
    loaded = json.loads(text)
    assert loaded["Control Arm"]["Bushing Data"]["Stiffness Rotational"] == pytest.approx(1.0e5)  # N*m/rad
    assert "bushing.stiffness_rotational_n_mm_per_rad" in loaded["_hardpoints_placeholders"]
    assert nulls(loaded) == []
    assert any("Bushing Data from the fitted bushings at 2 point(s)" in w for w in warnings)
    # without a fit: no Bushing Data, as before
    assert "Bushing Data" not in json.loads(export_text(result, "chrono")[0])["Control Arm"]
