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
