"""``hardpoints.io.read_inputs``: the one reader of an identification's inputs (a measurement and its
mechanism), used by ``hardpoints identify`` and by ``hardpoints batch``'s workers."""

import inspect
import io as _io

import numpy as np
import pytest

import hardpoints as hp
from hardpoints import batch, cli
from hardpoints.io import STDIN_NAME, read_inputs

MECHANISM = """name = "two parts"

[[joints]]
name = "ball"
type = "spherical"
parts = ["arm", "hub"]
"""
#: The trial's markers, named freely as a tracking system names them, and the part each is on.
MARKERS = {"A1": "arm", "A2": "arm", "A3": "arm", "H1": "hub", "H2": "hub", "H3": "hub"}


def _trial_xyz() -> np.ndarray:
    """(3 frames, 6 markers, 3) mm: quarters of a mm, exact in the file's float32."""
    return np.arange(3 * 6 * 3, dtype=np.float64).reshape(3, 6, 3) * 0.25 + 100.0


@pytest.fixture
def trial(tmp_path):
    """trial.c3d (markers 'Rig:A1'...), sets.toml (the mechanism with [marker_sets]), marks.csv."""
    ezc3d = pytest.importorskip("ezc3d")
    c3d = ezc3d.c3d()
    c3d["parameters"]["POINT"]["RATE"]["value"] = [100.0]
    c3d["parameters"]["POINT"]["LABELS"]["value"] = [f"Rig:{label}" for label in MARKERS]
    c3d["parameters"]["POINT"]["UNITS"]["value"] = ["mm"]
    data = np.ones((4, len(MARKERS), 3))
    data[:3] = _trial_xyz().transpose(2, 1, 0)
    c3d["data"]["points"] = data
    c3d.write(str(tmp_path / "trial.c3d"))
    sets = "".join(
        f"{part} = [{', '.join(f'{chr(34)}{k}{chr(34)}' for k, p in MARKERS.items() if p == part)}]\n"
        for part in ("arm", "hub")
    )
    (tmp_path / "sets.toml").write_text(MECHANISM + "\n[marker_sets]\n" + sets, encoding="utf-8")
    (tmp_path / "plain.toml").write_text(MECHANISM, encoding="utf-8")
    rows = ["load_case,part,mark,x,y,z"]
    for case in range(3):
        for k, (label, part) in enumerate(MARKERS.items()):
            x, y, z = _trial_xyz()[case, k]
            rows.append(f"c{case},{part},{label},{x},{y},{z}")
    (tmp_path / "marks.csv").write_text("\n".join(rows) + "\n", encoding="utf-8")
    return tmp_path


def test_a_c3d_is_read_with_the_mechanisms_marker_sets(trial):
    measurement, mechanism = read_inputs(trial / "trial.c3d", trial / "sets.toml")
    assert mechanism.name == "two parts" and set(mechanism.marker_sets) == {"arm", "hub"}
    assert measurement.load_cases == ("1", "2", "3")
    xyz = _trial_xyz()
    for k, (label, part) in enumerate(MARKERS.items()):
        mark = measurement.marks[measurement.part_index(part)].index(label)
        np.testing.assert_array_equal(measurement.points[:, measurement.part_index(part), mark], xyz[:, k])


def test_a_c3d_without_sets_needs_labels_part_dot_mark(trial):
    with pytest.raises(
        hp.MeasurementError, match=r"6 marker label\(s\) match no part \(not of the form part.mark\)"
    ):
        read_inputs(trial / "trial.c3d", trial / "plain.toml")


def test_the_c3d_options_thin_the_trial_and_pick_the_reference(trial):
    options = hp.ReadOptions(frames="2:", every=1)
    measurement, _ = read_inputs(trial / "trial.c3d", trial / "sets.toml", options, reference="3")
    assert measurement.load_cases == ("2", "3") and measurement.reference == "3"


def test_a_mechanism_already_read_is_used_as_it_is(trial):
    shared = hp.read_mechanism(trial / "sets.toml")
    _, mechanism = read_inputs(trial / "trial.c3d", shared)
    assert mechanism is shared


def test_a_csv_ignores_the_marker_sets_and_refuses_a_c3d_option(trial):
    measurement, _ = read_inputs(trial / "marks.csv", trial / "sets.toml")
    np.testing.assert_array_equal(
        measurement.points[:, measurement.part_index("hub"), measurement.marks[1].index("H2")],
        _trial_xyz()[:, 4],
    )
    with pytest.raises(
        hp.OptionError, match=r"^every applies to C3D input \(\.c3d\); .*marks.csv is not a C3D file$"
    ) as caught:
        read_inputs(trial / "marks.csv", trial / "sets.toml", hp.ReadOptions(every=2))
    assert caught.value.option == "every" and caught.value.usage.startswith("applies to C3D input")


def test_a_stream_is_read_in_its_format_and_named_as_given(trial):
    data = (trial / "marks.csv").read_bytes()
    from_file, _ = read_inputs(trial / "marks.csv", trial / "plain.toml")
    piped, _ = read_inputs(
        _io.BytesIO(data), trial / "plain.toml", hp.ReadOptions(format="csv"), name=STDIN_NAME
    )
    assert piped.source == STDIN_NAME
    np.testing.assert_array_equal(piped.points, from_file.points)
    with pytest.raises(
        hp.OptionError, match=r"^frames applies to C3D input \(\.c3d\); standard input is read as CSV$"
    ):
        read_inputs(
            _io.BytesIO(data),
            trial / "plain.toml",
            hp.ReadOptions(format="csv", frames="1:2"),
            name=STDIN_NAME,
        )


def test_batch_and_the_command_line_have_no_reading_code_of_their_own():
    # both read through read_inputs: neither picks marker sets, label maps or readers itself (a batch
    # reads a shared mechanism file once, before any work, and gives it to read_inputs)
    batch_source, cli_source = inspect.getsource(batch), inspect.getsource(cli)
    reading = (".marker_sets", "marker_sets=", ".part_numbers", "part_numbers=", "read_label_map")
    for what in (*reading, "read_measurement", "measurement_format("):
        assert what not in batch_source, what
    for what in reading:
        assert what not in cli_source, what
    assert "read_inputs(" in batch_source and "read_inputs(" in cli_source
