"""The exact constructions of hardpoints.testing: what they need, and what they say when it is missing."""

import numpy as np
import pytest

from hardpoints.testing import joint_motion, measure_scene


@pytest.mark.parametrize("kind", ["revolute", "cylindrical", "prismatic", "universal", "strut"])
def test_a_joint_motion_about_an_axis_without_one_names_the_axis(kind):
    with pytest.raises(ValueError, match=r"joint's motion needs axis, a direction \(3,\)"):
        joint_motion(kind, np.random.default_rng(0), 5, centre=np.zeros(3))


def test_a_universal_joint_motion_without_its_second_axis_names_axis2():
    with pytest.raises(ValueError, match="a universal joint's motion needs axis2"):
        joint_motion("universal", np.random.default_rng(0), 5, centre=np.zeros(3), axis=np.array([0, 0, 1]))


def test_a_universal_joint_motion_keeps_its_two_axes_perpendicular_in_every_case():
    rng = np.random.default_rng(3)
    a1 = rng.normal(size=3)
    a2 = np.cross(a1, rng.normal(size=3)) * 7.0  # perpendicular to a1, not unit: the construction scales both
    R, _ = joint_motion("universal", rng, 20, centre=np.zeros(3), axis=a1, axis2=a2)
    u1, u2 = a1 / np.linalg.norm(a1), a2 / np.linalg.norm(a2)
    assert np.abs(np.einsum("i,lij,j->l", u1, R, u2)).max() < 1e-12  # rounding of unit vectors


def _one_part_scene():
    R = np.repeat(np.eye(3)[None], 3, axis=0)
    return {"s": (R, np.zeros((3, 3)))}, {"s": np.eye(3) * 100.0}


@pytest.mark.parametrize("option", [{"noise_mm": 0.1}, {"body_motion": True}])
def test_a_scene_with_noise_or_body_motion_and_no_generator_asks_for_rng(option):
    poses, marks = _one_part_scene()
    with pytest.raises(ValueError, match=r"need a random generator; give rng=np.random.default_rng\(seed\)"):
        measure_scene(poses, marks, **option)


def test_a_still_exact_scene_needs_no_generator_and_measures_the_marks_where_they_are():
    poses, marks = _one_part_scene()
    measurement = measure_scene(poses, marks)
    assert measurement.load_cases == ("0", "1", "2") and measurement.marks == (("1", "2", "3"),)
    assert np.array_equal(measurement.points[:, 0], np.broadcast_to(marks["s"], (3, 3, 3)))
