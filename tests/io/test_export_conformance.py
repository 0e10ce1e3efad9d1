"""The exports against what their targets' real readers read (issue 22).

Chrono::Vehicle is C++ and cannot run here: :data:`CHRONO_MACPHERSON` and :data:`CHRONO_DOUBLE_WISHBONE`
encode, member by member, what the loaders read at projectchrono/chrono commit 7689fbc, each rule
citing its file and line: ``GetDouble()`` (a number), ``ReadVectorJSON`` (an array of exactly three
numbers, ``src/chrono/input_output/ChUtilsJSON.cpp:53-57``), ``GetString()``. open-kinematics needs
Python >= 3.12: :func:`check_open_kinematics` encodes its schema at nickmccleery/open-kinematics
commit 3cfc66a (``validation/run_open_kinematics.py`` runs the real ``load_geometry``).

The steer axis: kingpin inclination, caster, scrub radius and mechanical trail are computed here
from the exported points alone, by their textbook definitions (ISO 8855 / SAE J670, with the
wheel centre and the ground of the ``[suspension]`` table), and must be the identified ones.
"""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest
import yaml
from run_open_kinematics import DOUBLE_WISHBONE_WHEEL  # validation/, on pytest's path

import hardpoints as hp
from hardpoints import sim
from hardpoints.io import export_text
from hardpoints.io.model import read_model

NUMBER, VECTOR, STRING = "number", "vector", "string"
_MP = "src/chrono_vehicle/wheeled_vehicle/suspension/MacPhersonStrut.cpp"
_DW = "src/chrono_vehicle/wheeled_vehicle/suspension/DoubleWishbone.cpp"
_PART = "src/chrono_vehicle/ChPart.cpp"
_TSDA = "src/chrono/input_output/ChUtilsJSON.cpp"

#: (path, type, where it is read) of every member MacPhersonStrut::Create reads unconditionally.
CHRONO_MACPHERSON = [
    ("Name", STRING, f"{_PART}:55"), ("Type", STRING, f"{_PART}:50"), ("Template", STRING, f"{_PART}:51"),
    ("Spindle/Mass", NUMBER, f"{_MP}:74"), ("Spindle/COM", VECTOR, f"{_MP}:75"),
    ("Spindle/Inertia", VECTOR, f"{_MP}:76"), ("Spindle/Radius", NUMBER, f"{_MP}:77"),
    ("Spindle/Width", NUMBER, f"{_MP}:78"),
    ("Upright/Mass", NUMBER, f"{_MP}:84"), ("Upright/COM", VECTOR, f"{_MP}:85"),
    ("Upright/Inertia", VECTOR, f"{_MP}:86"), ("Upright/Radius", NUMBER, f"{_MP}:87"),
    ("Control Arm/Mass", NUMBER, f"{_MP}:93"), ("Control Arm/COM", VECTOR, f"{_MP}:94"),
    ("Control Arm/Inertia", VECTOR, f"{_MP}:95"), ("Control Arm/Radius", NUMBER, f"{_MP}:96"),
    ("Control Arm/Location Chassis Front", VECTOR, f"{_MP}:97"),
    ("Control Arm/Location Chassis Back", VECTOR, f"{_MP}:98"),
    ("Control Arm/Location Upright", VECTOR, f"{_MP}:99"),
    ("Strut/Mass", NUMBER, f"{_MP}:108"), ("Strut/Inertia", VECTOR, f"{_MP}:109"),
    ("Strut/Radius", NUMBER, f"{_MP}:110"),
    ("Tierod/Location Chassis", VECTOR, f"{_MP}:133"), ("Tierod/Location Upright", VECTOR, f"{_MP}:134"),
    ("Spring/Location Chassis", VECTOR, f"{_MP}:139"), ("Spring/Location Upright", VECTOR, f"{_MP}:140"),
    # ReadTSDAFunctorJSON, LinearSpring: Spring Coefficient without Damping Coefficient
    ("Spring/Spring Coefficient", NUMBER, f"{_TSDA}:285-289,324"),
    ("Spring/Free Length", NUMBER, f"{_TSDA}:321-322"),
    ("Shock/Location Chassis", VECTOR, f"{_MP}:146"), ("Shock/Location Upright", VECTOR, f"{_MP}:147"),
    # LinearDamper: Damping Coefficient only
    ("Shock/Damping Coefficient", NUMBER, f"{_TSDA}:290-294,355"),
    ("Axle/Inertia", NUMBER, f"{_MP}:153"),
]  # fmt: skip
#: The same for DoubleWishbone::Create.
CHRONO_DOUBLE_WISHBONE = [
    ("Name", STRING, f"{_PART}:55"), ("Type", STRING, f"{_PART}:50"), ("Template", STRING, f"{_PART}:51"),
    ("Spindle/Mass", NUMBER, f"{_DW}:91"), ("Spindle/COM", VECTOR, f"{_DW}:92"),
    ("Spindle/Inertia", VECTOR, f"{_DW}:93"), ("Spindle/Radius", NUMBER, f"{_DW}:94"),
    ("Spindle/Width", NUMBER, f"{_DW}:95"),
    ("Upright/Mass", NUMBER, f"{_DW}:101"), ("Upright/COM", VECTOR, f"{_DW}:102"),
    ("Upright/Moments of Inertia", VECTOR, f"{_DW}:103"),
    ("Upright/Products of Inertia", VECTOR, f"{_DW}:104"),
    ("Upright/Radius", NUMBER, f"{_DW}:105"),
    *(
        (f"{arm}/{key}", kind, f"{_DW}:{line + offset}")
        for arm, line in (("Upper Control Arm", 111), ("Lower Control Arm", 127))
        for offset, (key, kind) in enumerate(
            [("Mass", NUMBER), ("COM", VECTOR), ("Moments of Inertia", VECTOR),
             ("Products of Inertia", VECTOR),
             ("Radius", NUMBER), ("Location Chassis Front", VECTOR), ("Location Chassis Back", VECTOR),
             ("Location Upright", VECTOR)]
        )
    ),
    ("Tierod/Location Chassis", VECTOR, f"{_DW}:160"), ("Tierod/Location Upright", VECTOR, f"{_DW}:161"),
    ("Spring/Location Chassis", VECTOR, f"{_DW}:166"), ("Spring/Location Arm", VECTOR, f"{_DW}:167"),
    ("Spring/Spring Coefficient", NUMBER, f"{_TSDA}:285-289,324"),
    ("Spring/Free Length", NUMBER, f"{_TSDA}:321-322"),
    ("Shock/Location Chassis", VECTOR, f"{_DW}:173"), ("Shock/Location Arm", VECTOR, f"{_DW}:174"),
    ("Shock/Damping Coefficient", NUMBER, f"{_TSDA}:290-294,355"),
    ("Axle/Inertia", NUMBER, f"{_DW}:180"),
]  # fmt: skip
#: ReadBushingDataJSON (ChUtilsJSON.cpp:111-127), read when "Bushing Data" is present.
CHRONO_BUSHING = [
    (key, NUMBER, f"{_TSDA}:{line}")
    for key, line in (("Stiffness Linear", 114), ("Damping Linear", 115), ("Stiffness Rotational", 116),
                      ("Damping Rotational", 117), ("DOF/Stiffness Linear", 120), ("DOF/Damping Linear", 121),
                      ("DOF/Stiffness Rotational", 122), ("DOF/Damping Rotational", 123))
]  # fmt: skip
#: Members the loaders read only if present (HasMember): written only with a value.
CHRONO_OPTIONAL = {
    "Camber Angle (deg)": f"{_MP}:60",
    "Toe Angle (deg)": f"{_MP}:65",
    "Tierod/Mass": f"{_MP}:116",
}


def _at(data, path):
    for key in path.split("/"):
        assert isinstance(data, dict) and key in data, f"missing {path}"
        data = data[key]
    return data


def check_chrono(data, rules, optional=CHRONO_OPTIONAL):
    for path, kind, where in rules:
        value = _at(data, path)
        if kind == NUMBER:  # GetDouble(): a JSON number, not null, not a bool
            assert isinstance(value, float | int) and not isinstance(value, bool), (
                f"{path} ({where}): {value!r}"
            )
            assert np.isfinite(value), f"{path} ({where})"
        elif kind == VECTOR:  # ReadVectorJSON: IsArray, Size() == 3, three GetDouble()
            assert isinstance(value, list) and len(value) == 3, f"{path} ({where}): {value!r}"
            assert all(isinstance(v, float | int) and np.isfinite(v) for v in value), f"{path} ({where})"
        else:
            assert isinstance(value, str), f"{path} ({where})"
    for path, where in optional.items():  # left out, as the loader allows, or a number
        head, _, tail = path.rpartition("/")
        parent = _at(data, head) if head else data
        assert tail not in parent or isinstance(parent[tail], float | int), f"{path} ({where})"


# ------------------------------------------------------------------ open-kinematics 3cfc66a
_OK_GEOMETRY = "src/kinematics/core/schema/geometry.py"
_OK_CONFIG = "src/kinematics/core/schema/config.py"
#: PointID (src/kinematics/core/enums.py:33-81), lower case (decoding.py:19-37).
OK_POINT_IDS = {
    "lower_wishbone_inboard_front", "lower_wishbone_inboard_rear", "lower_wishbone_outboard",
    "upper_wishbone_inboard_front", "upper_wishbone_inboard_rear", "upper_wishbone_outboard",
    "pushrod_inboard", "pushrod_outboard", "trackrod_inboard", "trackrod_outboard", "toe_link_inboard",
    "toe_link_outboard", "axle_inboard", "axle_outboard", "axle_midpoint", "strut_top", "strut_bottom",
}  # fmt: skip
#: REQUIRED_POINTS: macpherson.py:92-101 with the track rod's (track_rod.py:31); double_wishbone.py:78-88.
OK_REQUIRED = {
    "macpherson": {"lower_wishbone_inboard_front", "lower_wishbone_inboard_rear", "lower_wishbone_outboard",
                   "strut_top", "strut_bottom", "axle_inboard", "axle_outboard", "trackrod_inboard",
                   "trackrod_outboard"},
    "double_wishbone": {"lower_wishbone_inboard_front", "lower_wishbone_inboard_rear",
                        "lower_wishbone_outboard", "upper_wishbone_inboard_front",
                        "upper_wishbone_inboard_rear", "upper_wishbone_outboard",
                        "axle_inboard", "axle_outboard", "trackrod_inboard", "trackrod_outboard"},
}  # fmt: skip


def check_open_kinematics(data):
    kind = data["type"]
    assert kind in {"macpherson", "double_wishbone"}  # SuspensionType, enums.py:90-94
    allowed = {"name", "version", "units", "type", "scope", "side", "config", "hardpoints"}  # extra="forbid",
    if kind == "double_wishbone":  # geometry.py:31-52, 95-101, 110-114
        allowed |= {"actuation", "spring"}
        assert data["actuation"]["type"] in {"direct", "pushrod_rocker"}  # enums.py:111-115
        assert data["actuation"]["mount"] in {"lower_wishbone", "upright"}  # enums.py:118-122
        assert data["spring"]["type"] in {"none", "coilover", "torsion_bar"}  # enums.py:125-130
        assert not (
            data["actuation"]["type"] == "direct" and data["spring"]["type"] == "torsion_bar"
        )  # :83-92
    assert set(data) <= allowed, f"{_OK_GEOMETRY}: extra keys {set(data) - allowed}"
    assert data["units"] in {"millimeters", "degrees"}  # Units, enums.py:21-25: lower case
    assert data["side"] in {"left", "right"}  # geometry.py:54-59
    assert isinstance(data["name"], str) and isinstance(data["version"], str)
    points = data["hardpoints"]
    assert set(points) <= OK_POINT_IDS and OK_REQUIRED[kind] <= set(points)
    for name, value in points.items():  # parse_point3, decoding.py:40-62: x, y, z, numbers; null refused
        assert isinstance(value, dict) and set(value) == {"x", "y", "z"}, name
        assert all(isinstance(v, float | int) and np.isfinite(v) for v in value.values()), name
    config = data["config"]  # required, geometry.py:52; SuspensionConfig, config.py:72-89, 135-141
    assert set(config) <= {"cg_position", "wheelbase", "front_brake_bias", "driven_axle", "steering", "wheel",
                           "axle_position", "camber_shim"}  # fmt: skip
    assert set(config["cg_position"]) == {"x", "y", "z"} and isinstance(config["wheelbase"], float)
    assert config["steering"] == {"type": "rack"} or config["steering"] == {
        "type": "none"
    }  # enums.py:148-152
    assert config.get("axle_position", "front") in {"front", "rear"}  # enums.py:104-108
    wheel = config["wheel"]  # WheelConfig, config.py:44-50; TireConfig, config.py:12-26
    assert set(wheel) == {"offset", "tire"} and set(wheel["tire"]) == {
        "aspect_ratio",
        "section_width",
        "rim_diameter",
    }
    assert 0.0 <= wheel["tire"]["aspect_ratio"] <= 1.0  # config.py:21-26
    if kind == "macpherson":  # macpherson.py:162-197: strut_bottom on the axis (1 mm), between its ends
        p = {k: np.array([v["x"], v["y"], v["z"]]) for k, v in points.items()}
        ball, top, clamp = p["lower_wishbone_outboard"], p["strut_top"], p["strut_bottom"]
        u = (top - ball) / np.linalg.norm(top - ball)
        assert np.linalg.norm(np.cross(clamp - ball, u)) <= 1.0  # STRUT_AXIS_ALIGNMENT_TOLERANCE_MM, :79
        assert 0.0 < (clamp - ball) @ u < np.linalg.norm(top - ball)


# ------------------------------------------------------------------------------ fixtures
# The double wishbone's wheel (it has no [suspension] table): DOUBLE_WISHBONE_WHEEL, the one the
# script that runs the real open-kinematics reader uses, so that both check the same corner.


@pytest.fixture(scope="module", params=["mcpherson", "double-wishbone"])
def corner(request):
    simulation = sim.simulate(
        read_model(request.param), fz=[1000.0, 4000.0, 7000.0], rack=[-40.0, 0.0, 40.0], noise_mm=0.02, seed=3
    )
    mechanism = simulation.mechanism
    if request.param == "double-wishbone":
        mechanism = dataclasses.replace(mechanism, suspension=DOUBLE_WISHBONE_WHEEL)
    return request.param, hp.identify(simulation.measurement, mechanism)


def _fit_for(result):
    names = [j.name for j in result.joints if j.type == "elastic"]  # the arm bushings
    return {
        "joints": [{"name": n, "model_element": n} for n in names],
        "parameters": [
            {"name": f"{n}.{key}", "value": 1000.0, "determined": key != "conical"}
            for n in names
            for key in ("radial", "axial", "torsional", "conical")
        ],
    }


@pytest.mark.parametrize("with_fit", [False, True])
def test_chrono_gives_every_member_its_loader_reads(corner, with_fit):
    name, result = corner
    data = json.loads(export_text(result, "chrono", fit=_fit_for(result) if with_fit else None)[0])
    rules = CHRONO_MACPHERSON if name == "mcpherson" else CHRONO_DOUBLE_WISHBONE
    assert data["Template"] == ("MacPhersonStrut" if name == "mcpherson" else "DoubleWishbone")
    check_chrono(data, rules)
    arms = [a for a in ("Control Arm", "Upper Control Arm", "Lower Control Arm") if a in data]
    with_bushings = [a for a in arms if "Bushing Data" in data[a]]
    assert bool(with_bushings) == (with_fit and name == "mcpherson")  # the DW pivots are revolute joints
    for arm in with_bushings:
        check_chrono(data[arm]["Bushing Data"], CHRONO_BUSHING, optional={})


def test_open_kinematics_follows_its_schema(corner):
    _, result = corner
    check_open_kinematics(yaml.safe_load(export_text(result, "open-kinematics")[0]))


def _figures(lower, upper, wheel_centre, contact, outboard):
    """Kingpin inclination, caster (deg), scrub radius, mechanical trail (mm) of the steer axis
    through ``lower`` and ``upper``, by their textbook definitions: the angles of the axis to the
    vertical in the front view (top inboard positive) and the side view (top rearward positive);
    scrub radius, the lateral distance in the ground plane from the axis' ground point to the
    contact patch (positive when the ground point is inboard of it); trail, the longitudinal
    distance (positive when the ground point is ahead of it)."""
    u = upper - lower
    kingpin = np.degrees(np.arctan2(-(u @ outboard), u[2]))
    caster = np.degrees(np.arctan2(-u[0], u[2]))
    ground = lower + u * (contact[2] - lower[2]) / u[2]
    return kingpin, caster, (contact - ground) @ outboard, ground[0] - contact[0]


def test_the_exported_points_keep_the_identified_steer_axis(corner):
    name, result = corner
    s = result.suspension
    wheel, contact = np.array(s.wheel_centre_mm), np.array(s.contact_patch_mm)
    outboard = np.array([0.0, 1.0, 0.0])  # the left side
    reference = s.reference
    identified = [
        reference[k]
        for k in ("kingpin_inclination_deg", "caster_deg", "scrub_radius_mm", "mechanical_trail_mm")
    ]
    yaml_points = yaml.safe_load(export_text(result, "open-kinematics")[0])["hardpoints"]
    p = {k: np.array([v["x"], v["y"], v["z"]]) for k, v in yaml_points.items()}
    upper_name = "strut_top" if name == "mcpherson" else "upper_wishbone_outboard"
    chrono = json.loads(export_text(result, "chrono")[0])
    if name == "mcpherson":
        lower_c = np.array(chrono["Control Arm"]["Location Upright"]) * 1000.0
        upper_c = np.array(chrono["Spring"]["Location Chassis"]) * 1000.0  # the strut's universal joint
    else:
        lower_c = np.array(chrono["Lower Control Arm"]["Location Upright"]) * 1000.0
        upper_c = np.array(chrono["Upper Control Arm"]["Location Upright"]) * 1000.0
    for lower, upper in ((p["lower_wishbone_outboard"], p[upper_name]), (lower_c, upper_c)):
        got = _figures(lower, upper, wheel, contact, outboard)
        np.testing.assert_allclose(got[:2], identified[:2], rtol=0, atol=1e-9)  # deg
        np.testing.assert_allclose(got[2:], identified[2:], rtol=0, atol=1e-9)  # mm
    if name == "mcpherson":  # the midpoint of the two ball joints would be far off (issue 22: 9.6 deg)
        mid = 0.5 * (result.joint("front_ball").location + result.joint("rear_ball").location)
        assert abs(_figures(mid, p[upper_name], wheel, contact, outboard)[0] - identified[0]) > 1.0
