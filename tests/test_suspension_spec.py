"""The [suspension] table of a mechanism file: parsed, checked with messages that name it, written back."""

from __future__ import annotations

import tomllib

import numpy as np
import pytest

import hardpoints as hp
from hardpoints.errors import MechanismError
from hardpoints.mechanism import Mechanism


def test_mechanism_file_round_trip_and_errors(tmp_path) -> None:
    text = """
name = "corner"
[[joints]]
name = "ball"
type = "spherical"
parts = ["spindle", "arm"]
[[joints]]
name = "top"
type = "spherical"
parts = ["spindle", "chassis"]
[[joints]]
name = "pivot"
type = "revolute"
parts = ["chassis", "arm"]
[suspension]
side = "right"
upright = "spindle"
wheel_centre = [0.0, -760.0, 300.0]
spin_axis = [0.0, -2.0, 0.0]
tyre_radius = 300.0
steer_axis = ["ball", "top"]
"""
    path = tmp_path / "m.toml"
    path.write_text(text)
    mechanism = hp.read_mechanism(path)
    spec = mechanism.suspension
    assert spec.side == "right" and spec.steer_axis == ("ball", "top")
    np.testing.assert_array_equal(spec.spin_axis, [0.0, -1.0, 0.0])
    np.testing.assert_array_equal(spec.ground_point, [0.0, -760.0, 0.0])
    again = Mechanism.from_dict(tomllib.loads(mechanism.to_toml()), "again.toml").suspension
    assert (again.side, again.steer_axis, again.tyre_radius) == ("right", ("ball", "top"), 300.0)
    for old, new, message in (
        ('upright = "spindle"', 'upright = "hub"', "upright 'hub' is not a part"),
        ("tyre_radius = 300.0", "tyre_radius = 300.0\ncontact_patch = [0.0, -760.0, 0.0]", "not both"),
        ("tyre_radius = 300.0", "", "not neither"),
        ("spin_axis = [0.0, -2.0, 0.0]", "spin_axis = [0.0, 1.0, 0.0]", "points inboard"),
        ('side = "right"', 'side = "middle"', "side"),
        ('steer_axis = ["ball", "top"]', 'steer_axis = ["ball", "nope"]', "no joint 'nope'"),
        ('side = "right"', 'side = "right"\nframe = "SAE"', "frame: expected a table"),
        ('side = "right"', 'side = "right"\ncamber = 1', "unknown key 'camber'"),
    ):
        path.write_text(text.replace(old, new))
        with pytest.raises(MechanismError, match=message) as error:
            hp.read_mechanism(path)
        assert str(path) in str(error.value) and "[suspension]" in str(error.value)


def test_the_vehicle_data_of_the_anti_figures_round_trip_and_are_checked(tmp_path) -> None:
    """wheelbase, cg_height, the brake and drive fractions and brakes: read, written back the same,
    each refused out of its range with a message naming the key and what it takes."""
    text = """
name = "corner"
[[joints]]
name = "top"
type = "spherical"
parts = ["spindle", "chassis"]
[suspension]
axle = "rear"
upright = "spindle"
wheel_centre = [0.0, 760.0, 300.0]
spin_axis = [0.0, 1.0, 0.0]
tyre_radius = 300.0
wheelbase = 2700
cg_height = 550.0
brake_front_fraction = 0.7
drive_front_fraction = 0.0
brakes = "inboard"
"""
    path = tmp_path / "m.toml"
    path.write_text(text)
    spec = hp.read_mechanism(path).suspension
    assert (spec.wheelbase, spec.cg_height, spec.brake_front_fraction, spec.drive_front_fraction) == (
        2700.0,
        550.0,
        0.7,
        0.0,
    )
    assert spec.brakes == "inboard" and isinstance(spec.wheelbase, float)
    again = Mechanism.from_dict(tomllib.loads(hp.read_mechanism(path).to_toml()), "again.toml").suspension
    for key in ("wheelbase", "cg_height", "brake_front_fraction", "drive_front_fraction", "brakes"):
        assert getattr(again, key) == getattr(spec, key), key
    default = Mechanism.from_dict(tomllib.loads(text.split("wheelbase")[0]), "plain.toml").suspension
    assert default.wheelbase is None and default.brakes == "outboard"
    for old, new, message in (
        ("cg_height = 550.0", "cg_height = 0.0", "cg_height: expected a positive number of mm"),
        ("wheelbase = 2700", 'wheelbase = "long"', "wheelbase: expected a positive number of mm"),
        (
            "brake_front_fraction = 0.7",
            "brake_front_fraction = 1.2",
            "brake_front_fraction: expected a fraction",
        ),
        (
            "drive_front_fraction = 0.0",
            "drive_front_fraction = -0.1",
            "drive_front_fraction: expected a fraction",
        ),
        ('brakes = "inboard"', 'brakes = "drum"', 'brakes: expected "outboard"'),
    ):
        path.write_text(text.replace(old, new))
        with pytest.raises(MechanismError, match=message) as error:
            hp.read_mechanism(path)
        assert str(path) in str(error.value) and "[suspension]" in str(error.value)
