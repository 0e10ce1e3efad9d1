import numpy as np
import pytest

from hardpoints import InputError, Mechanism, MechanismError, read_mechanism

GOOD = """
name = "test"
[parts]
3 = "spindle"
[[joints]]
name = "ball"
type = "spherical"
parts = ["spindle", "arm"]
guess = [1, 2.5, 3]
"""


def test_read_a_mechanism(tmp_path):
    path = tmp_path / "m.toml"
    path.write_text(GOOD)
    mech = read_mechanism(path)
    assert mech.name == "test"
    assert mech.part_numbers == {3: "spindle"}
    (joint,) = mech.joints
    assert (joint.name, joint.type, joint.parts) == ("ball", "spherical", ("spindle", "arm"))
    assert np.array_equal(joint.guess, [1.0, 2.5, 3.0])
    # The TOML it writes reads back to the same mechanism.
    again = Mechanism.from_dict(__import__("tomllib").loads(mech.to_toml()))
    assert again.joints[0].parts == joint.parts and np.array_equal(again.joints[0].guess, joint.guess)


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ('[[joints]]\nname = "j"\ntype = "hinge"\nparts = ["a", "b"]', "unknown joint type 'hinge'"),
        ('[[joints]]\nname = "j"\ntype = "spherical"\nparts = ["a", "a"]', "joins part 'a' to itself"),
        ('[[joints]]\nname = "j"\ntype = "spherical"\nparts = ["a"]', "parts must name two parts"),
        ('[[joints]]\nname = "j"\ntype = "spherical"\nparts = ["a", "b"]\nguess = [1, 2]', "guess must be"),
        ('[[joints]]\ntype = "spherical"\nparts = ["a", "b"]', "give the joint a name"),
        ('name = "x"', "no joint given"),
        (
            '[[joints]]\nname = "j"\ntype = "spherical"\nparts = ["a", "b"]\n'
            '[[joints]]\nname = "j"\ntype = "spherical"\nparts = ["a", "c"]',
            "used twice",
        ),
        (
            '[[joints]]\nname = "j"\ntype = "spherical"\nparts = ["a", "b"]\nstiffness = 3',
            "unknown key 'stiffness'",
        ),
    ],
)
def test_inconsistent_mechanism_is_an_error(tmp_path, text, message):
    path = tmp_path / "m.toml"
    path.write_text(text)
    with pytest.raises(MechanismError, match=message):
        read_mechanism(path)


def test_invalid_toml_names_the_line(tmp_path):
    path = tmp_path / "m.toml"
    path.write_text('name = "x"\n[[joints]\n')
    with pytest.raises(InputError, match=r"m.toml: not valid TOML: .*line 2"):
        read_mechanism(path)


def test_missing_and_empty_files(tmp_path):
    with pytest.raises(InputError, match="mechanism file not found"):
        read_mechanism(tmp_path / "none.toml")
    (tmp_path / "e.toml").write_text("  \n")
    with pytest.raises(InputError, match="is empty"):
        read_mechanism(tmp_path / "e.toml")


def test_a_joint_type_that_is_not_a_string_is_an_error(tmp_path):
    # Found by the property test: a list there used to raise TypeError.
    path = tmp_path / "m.toml"
    path.write_text('[[joints]]\nname = "j"\ntype = ["a", "b"]\nparts = ["a", "b"]\n')
    with pytest.raises(MechanismError, match="unknown candidate joint type 'a'"):
        read_mechanism(path)


# ------------------------------------------------------------------ [marker_sets] (C3D labels)
JOINT = '[[joints]]\nname = "ball"\ntype = "spherical"\nparts = ["spindle", "arm"]\n'


def test_marker_sets_are_read_in_order_and_written_back(tmp_path):
    path = tmp_path / "m.toml"
    path.write_text(
        JOINT + '[marker_sets]\nspindle = ["SPN1", "SPN2", "SPN3"]\n"arm, left" = ["A:1", "A\\"2"]\n'
    )
    mech = read_mechanism(path)
    assert mech.marker_sets == {"spindle": ("SPN1", "SPN2", "SPN3"), "arm, left": ("A:1", 'A"2')}
    again = tmp_path / "again.toml"
    again.write_text(mech.to_toml())
    assert read_mechanism(again).marker_sets == mech.marker_sets
    assert list(read_mechanism(again).marker_sets) == ["spindle", "arm, left"]


def test_no_marker_sets_is_an_empty_table_and_none_is_written():
    mech = Mechanism.from_dict(__import__("tomllib").loads(JOINT))
    assert mech.marker_sets == {}
    assert "marker_sets" not in mech.to_toml()


@pytest.mark.parametrize(
    ("table", "message"),
    [
        (
            'spindle = ["S1", "S2"]\narm = ["A1", "S2"]',
            r"marker label 'S2' is in two sets, spindle and arm",
        ),
        ('spindle = ["S1", "S1"]', r"marker label 'S1' is listed twice in spindle"),
        ("spindle = []", r"spindle: expected a non-empty list of marker labels"),
        ('spindle = "S1"', r"spindle: expected a non-empty list of marker labels"),
        ('spindle = ["S1", 2]', r"spindle: marker label 2: expected a non-empty printable label"),
        ('spindle = [" S1"]', r"spindle: marker label ' S1': expected"),
        ('spindle = [""]', r"spindle: marker label '': expected"),
    ],
)
def test_bad_marker_sets_name_the_file_and_the_key(tmp_path, table, message):
    path = tmp_path / "m.toml"
    path.write_text(JOINT + "[marker_sets]\n" + table + "\n")
    with pytest.raises(MechanismError, match=message) as info:
        read_mechanism(path)
    assert f"{path}: [marker_sets]" in str(info.value)


def test_marker_sets_that_are_not_a_table_are_an_error(tmp_path):
    path = tmp_path / "m.toml"
    path.write_text('marker_sets = ["S1"]\n' + JOINT)
    with pytest.raises(MechanismError, match=r"\[marker_sets\]: expected a table of part"):
        read_mechanism(path)


def test_marker_sets_given_in_python_are_checked_too():
    joint = Mechanism.from_dict(__import__("tomllib").loads(JOINT)).joints
    with pytest.raises(MechanismError, match="is in two sets, a and b"):
        Mechanism("m", joint, marker_sets={"a": ["X"], "b": ["X"]})
    assert Mechanism("m", joint, marker_sets={"a": ["X", "Y"]}).marker_sets == {"a": ("X", "Y")}
