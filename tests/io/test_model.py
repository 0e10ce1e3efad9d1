"""Model files: the built-in models load, user files load by path, mistakes are named."""

import numpy as np
import pytest

from hardpoints.errors import InputError
from hardpoints.io.model import builtin_models, parse_model, read_model

SMALL = """
name = "pendulum"
ground = "frame"

[inputs]
f = 0.0

[hardpoints]
pivot = [0.0, 0.0, 0.0]
tip = [0.0, 0.0, -500.0]

[bodies.frame.marks]
A = [0.0, 100.0, 0.0]
B = [100.0, 0.0, 0.0]
C = [0.0, 0.0, 100.0]

[bodies.arm.marks]
A = [10.0, 0.0, -100.0]
B = [0.0, 10.0, -300.0]
C = [-10.0, 5.0, -450.0]
D = [5.0, -10.0, -200.0]

[[joints]]
name = "hinge"
type = "revolute"
bodies = ["frame", "arm"]
at = "pivot"
axis = [0.0, 1.0, 0.0]

[[springs]]
name = "spring"
bodies = ["frame", "arm"]
from = [300.0, 0.0, 0.0]
to = "tip"
rate = 2.0
free_length = 600.0

[[loads]]
name = "push"
body = "arm"
at = "tip"
direction = [1.0, 0.0, 0.0]
input = "f"
"""


def test_builtin_models_are_listed_and_load():
    assert {"mcpherson", "mcpherson-rigid", "double-wishbone"} <= set(builtin_models())
    for name in builtin_models():
        model = read_model(name)
        assert model.name == name
        assert model.bodies[0].name == model.ground == "chassis"
        assert all(len(b.mark_names) == 4 for b in model.bodies if b.measured)


def test_mcpherson_hides_the_rack_and_the_strut_rod():
    model = read_model("mcpherson")
    hidden = {b.name for b in model.bodies if not b.measured}
    assert hidden == {"rack", "strut_rod"}
    assert {j.type for j in model.mechanism} == {"spherical", "spherical_translational", "elastic", "strut"}


def test_a_model_file_loads_by_path(tmp_path):
    path = tmp_path / "pendulum.toml"
    path.write_text(SMALL, encoding="utf-8")
    model = read_model(path)
    assert model.body_names == ("frame", "arm")
    assert model.source == str(path)
    spring = model.springs[0]
    assert np.isclose(spring.preload, 2.0 * (600.0 - np.hypot(300.0, 500.0)))


def test_without_a_mechanism_section_every_direct_joint_is_identified():
    model = parse_model(SMALL)
    assert [(j.name, j.type, j.parts) for j in model.mechanism] == [("hinge", "revolute", ("frame", "arm"))]


def test_an_unknown_name_lists_the_builtin_models():
    with pytest.raises(InputError, match="not a built-in model.*mcpherson"):
        read_model("macpherson")


def test_invalid_toml_gives_the_line():
    with pytest.raises(InputError, match=r"bad\.toml: not valid TOML.*line 2"):
        parse_model('name = "x"\nground = \n', source="bad.toml")


@pytest.mark.parametrize(
    ("old", "new", "message"),
    [
        ('at = "pivot"', 'at = "pivott"', r"joints\[0\] \('hinge'\)\.at: unknown hardpoint 'pivott'"),
        ('type = "revolute"', 'type = "hinge"', r"unknown joint type 'hinge'"),
        (
            'bodies = ["frame", "arm"]\nat = "pivot"',
            'bodies = ["frame", "bras"]\nat = "pivot"',
            "unknown body 'bras'",
        ),
        ("axis = [0.0, 1.0, 0.0]", "", "a revolute joint needs an axis"),
        ("free_length = 600.0", "free_length = 600.0\npreload = 10.0", "exactly one of preload"),
        ('ground = "frame"', 'ground = "floor"', "'floor' is not a body"),
        ("C = [-10.0, 5.0, -450.0]\nD = [5.0, -10.0, -200.0]", "", "at least 3 marks"),
        ('input = "f"', 'input = "g"', "unknown input 'g'"),
        ('name = "pendulum"', 'name = "pendulum"\ncolour = "red"', "colour: unknown top-level key"),
    ],
)
def test_a_mistake_is_named_with_its_key(old, new, message):
    assert old in SMALL
    with pytest.raises(InputError, match=message):
        parse_model(SMALL.replace(old, new, 1), source="pendulum.toml")


def test_universal_axes_must_be_perpendicular():
    text = SMALL.replace('type = "revolute"', 'type = "universal"').replace(
        "axis = [0.0, 1.0, 0.0]", "axis = [0.0, 1.0, 0.0]\naxis2 = [0.0, 1.0, 0.1]"
    )
    with pytest.raises(InputError, match="axis2 must be .*perpendicular"):
        parse_model(text)


def test_collinear_marks_are_refused():
    text = SMALL.replace(
        "A = [0.0, 100.0, 0.0]\nB = [100.0, 0.0, 0.0]\nC = [0.0, 0.0, 100.0]",
        "A = [0.0, 0.0, 0.0]\nB = [1.0, 0.0, 0.0]\nC = [2.0, 0.0, 0.0]",
    )
    with pytest.raises(InputError, match="collinear"):
        parse_model(text)
