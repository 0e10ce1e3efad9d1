"""The C3D reader and writer (optical tracking), checked against files written by ezc3d directly."""

import subprocess
import sys

import numpy as np
import pytest

import hardpoints as hp
from hardpoints import InputError, MeasurementError, MechanismError
from hardpoints.io import read_measurement, write_measurement_csv
from hardpoints.io.c3d import read_measurement_c3d, write_measurement_c3d
from hardpoints.io.model import read_model
from hardpoints.measurement import Measurement

ezc3d = pytest.importorskip("ezc3d")

#: float32's relative spacing: a coordinate x is stored within |x| * EPS32 / 2 of its value.
EPS32 = float(np.finfo(np.float32).eps)


def write_c3d(path, xyz, labels, *, units="mm", first_frame=1, residuals=None, rate=100.0):
    """A C3D file written by ezc3d itself: ``xyz`` (frames, markers, 3) in ``units``.

    ``first_frame`` is the frame number the tracking software shows (1-based); ``units=None``
    writes no POINT:UNITS value.
    """
    xyz = np.asarray(xyz, dtype=float)
    c3d = ezc3d.c3d()
    c3d["parameters"]["POINT"]["RATE"]["value"] = [rate]
    c3d["parameters"]["POINT"]["LABELS"]["value"] = list(labels)
    if units is not None:
        c3d["parameters"]["POINT"]["UNITS"]["value"] = [units]
    data = np.ones((4, xyz.shape[1], xyz.shape[0]))
    data[:3] = xyz.transpose(2, 1, 0)
    c3d["data"]["points"] = data
    if residuals is not None:
        c3d["data"]["meta_points"]["residuals"] = np.asarray(residuals, dtype=float).T[None]
    c3d["header"]["points"]["first_frame"] = first_frame - 1  # ezc3d counts it from 0
    c3d.write(str(path))
    return path


def float32(x):
    return np.asarray(x, dtype=np.float32).astype(np.float64)


def simple(tmp_path, n_frames=6, labels=("arm.1", "arm.2", "arm.3", "hub.a", "hub.b"), **kwargs):
    """A small file with exactly representable coordinates: marker k at frame f = (f, k, f + k)."""
    f, k = np.meshgrid(np.arange(n_frames), np.arange(len(labels)), indexing="ij")
    xyz = np.stack([f, k, f + k], axis=-1).astype(float) + 0.5
    return write_c3d(tmp_path / "trial.c3d", xyz, labels, **kwargs), xyz


@pytest.fixture(scope="module")
def simulation():
    from hardpoints import sim

    return sim.simulate(
        read_model("mcpherson"), fz=[1000, 4000, 7000], rack=[-40, 0, 40], noise_mm=0.02, seed=3
    )


def marks_of(measurement):
    """(L, K, 3) mm and labels part.mark of every mark of ``measurement``."""
    pairs = [(p, m) for p, marks in enumerate(measurement.marks) for m in range(len(marks))]
    labels = [f"{measurement.parts[p]}.{measurement.marks[p][m]}" for p, m in pairs]
    return measurement.points[:, [p for p, _ in pairs], [m for _, m in pairs]], labels


# ---------------------------------------------------------------------------------- the same numbers
def test_csv_and_c3d_of_the_same_numbers_identify_alike(tmp_path, simulation):
    # the reference load case first, as the CSV writer puts it: both files hold the load cases in
    # one order, frames 1..9, the reference frame 1
    m = simulation.measurement
    order = [m.reference_index] + [k for k in range(len(m.load_cases)) if k != m.reference_index]
    frames = [str(k + 1) for k in range(len(order))]
    xyz, labels = marks_of(m)
    from_c3d = read_measurement(write_c3d(tmp_path / "trial.c3d", xyz[order], labels))
    # the CSV holds what the C3D holds: the float32-rounded coordinates
    rounded = Measurement(float32(m.points[order]), frames, m.parts, m.marks)
    write_measurement_csv(rounded, tmp_path / "trial.csv")
    from_csv = read_measurement(tmp_path / "trial.csv")
    assert (from_c3d.load_cases, from_c3d.reference) == (from_csv.load_cases, from_csv.reference)
    assert from_c3d.parts == from_csv.parts and from_c3d.marks == from_csv.marks
    assert np.array_equal(from_c3d.points, from_csv.points)
    a = hp.identify(from_c3d, simulation.mechanism)
    b = hp.identify(from_csv, simulation.mechanism)
    assert [j.name for j in a.joints] == [j.name for j in b.joints] and len(a.joints) == 7
    for ja, jb in zip(a.joints, b.joints):
        assert np.abs(ja.location - jb.location).max() <= 1e-9, ja.name


# ---------------------------------------------------------------------------------- units
@pytest.mark.parametrize(("unit", "mm_per_unit"), [("mm", 1.0), ("cm", 10.0), ("m", 1000.0), ("in", 25.4)])
def test_units_are_converted_to_mm(tmp_path, simulation, unit, mm_per_unit):
    xyz, labels = marks_of(simulation.measurement)
    written = xyz / mm_per_unit
    read = read_measurement(write_c3d(tmp_path / "t.c3d", written, labels, units=unit)).points
    # the file holds float32(written); the reader multiplies by the unit in float64
    assert np.array_equal(marks_of_array(read), float32(written) * mm_per_unit)


def marks_of_array(points):
    return points.reshape(points.shape[0], -1, 3)


def test_metres_and_millimetres_read_the_same_within_float32_rounding(tmp_path, simulation):
    xyz, labels = marks_of(simulation.measurement)
    in_mm = read_measurement(write_c3d(tmp_path / "mm.c3d", xyz, labels, units="mm")).points
    in_m = read_measurement(write_c3d(tmp_path / "m.c3d", xyz / 1000.0, labels, units="m")).points
    # Each file rounds x (or x / 1000) to float32, within |x| * EPS32 / 2 each; the two readings
    # differ by at most |x| * EPS32 (0.1 um at the 830 mm of this corner), plus float64 rounding.
    x = marks_of_array(simulation.measurement.points)
    bound = np.abs(x) * EPS32 * (1 + 1e-9)
    difference = np.abs(marks_of_array(in_mm) - marks_of_array(in_m))
    assert (difference <= bound).all()
    assert difference.max() > 0  # the two roundings do differ: the bound is what is tested
    assert bound.max() < 1.1e-4


def test_unit_is_stripped_and_case_insensitive(tmp_path):
    path, xyz = simple(tmp_path, units=" M ")
    assert np.array_equal(read_measurement(path).points[:, 0, 0], xyz[:, 0] * 1000.0)


def test_an_unknown_unit_is_an_error_naming_file_and_unit(tmp_path):
    path, _ = simple(tmp_path, units="ft")
    with pytest.raises(
        InputError, match=r"trial.c3d: unknown unit POINT:UNITS = 'ft'; hardpoints reads mm, cm, m, in"
    ):
        read_measurement(path)


def test_no_unit_is_taken_as_mm_with_a_note(tmp_path):
    path, xyz = simple(tmp_path, units=None)
    m = read_measurement(path)
    assert np.array_equal(m.points[:, 0, 0], xyz[:, 0])
    assert m.notes == (f"{path}: the C3D file gives no POINT:UNITS; its coordinates are taken as mm",)


# ---------------------------------------------------------------------------------- frames and gaps
def test_every_frame_is_a_load_case_labelled_by_its_number(tmp_path):
    path, xyz = simple(tmp_path, n_frames=4)
    m = read_measurement(path)
    assert m.load_cases == ("1", "2", "3", "4") and m.reference == "1"
    assert m.parts == ("arm", "hub") and m.marks == (("1", "2", "3"), ("a", "b"))
    assert np.array_equal(m.points[:, 0, :3], xyz[:, :3]) and np.array_equal(m.points[:, 1, :2], xyz[:, 3:])
    assert np.isnan(m.points[:, 1, 2]).all() and m.notes == ()


def test_frame_labels_follow_the_first_frame_of_the_header(tmp_path):
    path, xyz = simple(tmp_path, n_frames=5, first_frame=120)
    m = read_measurement(path)
    assert m.load_cases == ("120", "121", "122", "123", "124") and m.reference == "120"
    part = read_measurement(path, frames=(122, None), reference=123)
    assert part.load_cases == ("122", "123", "124") and part.reference == "123"
    assert np.array_equal(part.points[:, 0, 0], xyz[2:, 0])


def test_frames_and_every_select_and_reference_picks(tmp_path):
    path, xyz = simple(tmp_path, n_frames=10)
    m = read_measurement(path, frames=(3, 8), every=2, reference="5")
    assert m.load_cases == ("3", "5", "7") and m.reference == "5"
    assert np.array_equal(m.points[:, 0, 0], xyz[[2, 4, 6], 0])
    assert read_measurement(path, frames=(None, 2)).load_cases == ("1", "2")
    assert read_measurement(path, every=4).load_cases == ("1", "5", "9")


@pytest.mark.parametrize(
    ("options", "message"),
    [
        ({"frames": (0, 5)}, r"frames 0 to 5 are outside the file: the file's frames are 1 to 10"),
        ({"frames": (5, 11)}, r"frames 5 to 11 are outside the file: the file's frames are 1 to 10"),
        ({"frames": (7, 3)}, r"frames 7 to 3 select nothing .* the file's frames are 1 to 10"),
        (
            {"reference": 4, "every": 2},
            r"the reference frame 4 is not among the frames read \(1 to 9, every 2\)",
        ),
        ({"reference": "11"}, r"the reference frame 11 is not among the frames read \(1 to 10\)"),
        ({"reference": "first"}, r"the reference frame = 'first': expected a frame number"),
    ],
)
def test_selections_outside_the_file_are_errors_giving_its_range(tmp_path, options, message):
    path, _ = simple(tmp_path, n_frames=10)
    with pytest.raises(InputError, match=message):
        read_measurement_c3d(path, **options)


def test_every_must_be_a_positive_integer(tmp_path):
    path, _ = simple(tmp_path)
    with pytest.raises(InputError, match="every = 0: must be at least 1"):
        read_measurement_c3d(path, every=0)
    with pytest.raises(TypeError, match="every must be an integer"):
        read_measurement_c3d(path, every=1.5)


def test_negative_residuals_and_nan_coordinates_are_missing_marks(tmp_path):
    f, k = np.meshgrid(np.arange(5), np.arange(4), indexing="ij")
    xyz = np.stack([f, k, f * k], axis=-1).astype(float) + 10.0
    residuals = np.zeros((5, 4))
    residuals[1, 2] = -1.0  # a gap the tracker marked, its coordinates still written
    residuals[4, 0] = -1.0
    xyz[3, 1, 2] = np.nan  # a gap written as NaN
    labels = ["s.1", "s.2", "s.3", "s.4"]
    m = read_measurement(write_c3d(tmp_path / "gaps.c3d", xyz, labels, residuals=residuals))
    missing = np.isnan(m.points[:, 0]).any(axis=-1)
    assert sorted(map(tuple, np.argwhere(missing))) == [(1, 2), (3, 1), (4, 0)]
    assert np.isnan(m.points[:, 0][missing]).all()
    assert np.array_equal(m.points[:, 0][~missing], xyz[~missing])


# ---------------------------------------------------------------------------------- markers to parts
def test_marker_sets_map_plain_labels_to_parts_in_the_sets_order(tmp_path):
    path, xyz = simple(tmp_path, labels=("RASIS", "LASIS", "T1", "T2", "SACR"))
    m = read_measurement(path, marker_sets={"thigh": ["T2", "T1"], "pelvis": ["RASIS", "LASIS", "SACR"]})
    assert m.parts == ("thigh", "pelvis") and m.marks == (("T2", "T1"), ("RASIS", "LASIS", "SACR"))
    assert np.array_equal(m.points[:, 0, :2], xyz[:, [3, 2]])
    assert np.array_equal(m.points[:, 1, :3], xyz[:, [0, 1, 4]])


def test_a_subject_prefix_matches_the_set_entry(tmp_path):
    path, xyz = simple(tmp_path, labels=("Car:S1", "Car:S2", "S3", "Car:S3", "Rig:C1"))
    m = read_measurement(
        path, marker_sets={"spindle": ["S1", "S2", "S3"], "chassis": ["C1"]}, unknown_labels="ignore"
    )
    assert m.marks == (("S1", "S2", "S3"), ("C1",))
    # the full label S3 is in a set: it is that marker, and Car:S3 is of no part
    assert np.array_equal(m.points[:, 0, :3], xyz[:, [0, 1, 2]]) and np.array_equal(
        m.points[:, 1, 0], xyz[:, 4]
    )
    assert m.notes == (f"{path}: ignored 1 marker label(s) in no marker set: 'Car:S3'",)
    # a full label listed in a set is matched as written
    full = read_measurement(
        path, marker_sets={"spindle": ["Car:S1", "Car:S2", "Car:S3"]}, unknown_labels="ignore"
    )
    assert np.array_equal(full.points[:, 0, :3], xyz[:, [0, 1, 3]])


def test_without_sets_a_subject_prefix_stays_in_the_part_name(tmp_path):
    path, _ = simple(tmp_path, labels=("Car:arm.1", "Car:arm.2", "Car:arm.3", "hub.a.b", "hub.c"))
    m = read_measurement(path)
    assert m.parts == ("Car:arm", "hub.a", "hub") and m.marks == (("1", "2", "3"), ("b",), ("c",))


def test_two_subjects_matching_one_entry_are_an_error(tmp_path):
    path, _ = simple(tmp_path, labels=("A:S1", "B:S1", "S2", "S3", "S4"))
    with pytest.raises(MeasurementError, match=r"marker labels 'A:S1' and 'B:S1' both match the entry 'S1'"):
        read_measurement(path, marker_sets={"spindle": ["S1", "S2"]}, unknown_labels="ignore")


def test_a_label_in_two_sets_is_an_error(tmp_path):
    path, _ = simple(tmp_path)
    with pytest.raises(MechanismError, match=r"marker label 'arm.1' is in two sets, arm and hub"):
        read_measurement(path, marker_sets={"arm": ["arm.1"], "hub": ["arm.1"]})


def test_unknown_labels_are_an_error_listing_them_and_the_fix(tmp_path):
    labels = [f"M{k}" for k in range(15)] + ["arm.1", "arm.2", "arm.3"]
    path = write_c3d(tmp_path / "trial.c3d", np.ones((2, len(labels), 3)), labels)
    with pytest.raises(MeasurementError) as info:
        read_measurement(path)
    message = str(info.value)
    assert message.startswith(
        f"{path}: 15 marker label(s) match no part (not of the form part.mark): 'M0', 'M1',"
    )
    assert "'M11', ... (15 in all)" in message and "'M12'" not in message
    assert "[marker_sets]" in message and "--unknown-labels ignore" in message


def test_unknown_labels_ignored_are_left_out_and_the_note_reaches_identify(tmp_path, simulation):
    xyz, labels = marks_of(simulation.measurement)
    extra = np.concatenate([xyz, xyz[:, :2] + 50.0], axis=1)
    path = write_c3d(tmp_path / "trial.c3d", extra, [*labels, "LED1", "wand"])
    m = read_measurement(
        path, unknown_labels="ignore", reference=str(simulation.measurement.reference_index + 1)
    )
    assert m.parts == simulation.measurement.parts and m.marks == simulation.measurement.marks
    note = f"{path}: ignored 2 marker label(s) not of the form part.mark: 'LED1', 'wand'"
    assert m.notes == (note,)
    assert note in hp.identify(m, simulation.mechanism, uncertainty="none").warnings


def test_a_set_entry_not_in_the_file_is_a_note_a_part_with_none_an_error(tmp_path):
    path, xyz = simple(tmp_path, labels=("S1", "S2", "S3", "C1", "C2"))
    m = read_measurement(path, marker_sets={"spindle": ["S1", "S9", "S2", "S3"], "chassis": ["C1", "C2"]})
    assert m.marks == (("S1", "S2", "S3"), ("C1", "C2"))
    assert m.notes == (
        f"{path}: marker set 'spindle': 'S9' not in the file; the part is read from its other 3 marker(s)",
    )
    with pytest.raises(
        MeasurementError, match=r"no marker of the set 'hub' is in the file \(it lists 'H1', 'H2'\)"
    ):
        read_measurement(
            path, marker_sets={"spindle": ["S1", "S2", "S3"], "hub": ["H1", "H2"]}, unknown_labels="ignore"
        )


def test_unknown_labels_takes_error_or_ignore(tmp_path):
    path, _ = simple(tmp_path)
    with pytest.raises(MeasurementError, match="unknown_labels = 'skip': expected 'error' or 'ignore'"):
        read_measurement_c3d(path, unknown_labels="skip")


# ---------------------------------------------------------------------------------- hostile files
def test_garbage_bytes_named_c3d_are_one_clear_error(tmp_path):
    path = tmp_path / "trial.c3d"
    path.write_bytes(np.random.default_rng(0).bytes(3000))
    with pytest.raises(InputError, match=r"trial.c3d: not a readable C3D file \(ezc3d: .*\)"):
        read_measurement(path)
    path.write_bytes(b"load_case,part,mark,x,y,z\n")
    with pytest.raises(InputError, match=r"trial.c3d: not a readable C3D file"):
        read_measurement(path)


def test_a_truncated_c3d_is_an_error_not_garbage_frames(tmp_path):
    path, _ = simple(tmp_path, n_frames=400)
    data = path.read_bytes()
    for size in (len(data) // 2, 1100, 1024, 600, 100):
        cut = tmp_path / f"cut{size}.c3d"
        cut.write_bytes(data[:size])
        with pytest.raises(
            InputError, match=rf"cut{size}.c3d: (the C3D file is truncated|not a readable C3D file)"
        ):
            read_measurement(cut)


def test_a_c3d_without_points_is_an_error(tmp_path):
    c3d = ezc3d.c3d()
    c3d["parameters"]["POINT"]["RATE"]["value"] = [100]
    c3d["parameters"]["ANALOG"]["RATE"]["value"] = [1000]
    c3d["parameters"]["ANALOG"]["LABELS"]["value"] = ["emg"]
    c3d["data"]["analogs"] = np.zeros((1, 1, 100))
    del c3d["data"]["rotations"]
    c3d.write(str(tmp_path / "analog.c3d"))
    with pytest.raises(InputError, match=r"analog.c3d: the C3D file holds no 3D point"):
        read_measurement(tmp_path / "analog.c3d")


def test_empty_missing_and_folder_are_clear_errors(tmp_path):
    (tmp_path / "empty.c3d").write_bytes(b"")
    with pytest.raises(InputError, match="empty.c3d: the file is empty"):
        read_measurement(tmp_path / "empty.c3d")
    with pytest.raises(InputError, match="none.c3d: measurement file not found"):
        read_measurement(tmp_path / "none.c3d")
    (tmp_path / "dir.c3d").mkdir()
    with pytest.raises(InputError, match="dir.c3d: is a directory"):
        read_measurement(tmp_path / "dir.c3d")


def test_the_file_read_is_not_modified(tmp_path):
    path, _ = simple(tmp_path)
    before = (path.read_bytes(), path.stat().st_mtime_ns)
    read_measurement(path, frames=(2, 4))
    assert (path.read_bytes(), path.stat().st_mtime_ns) == before


def test_without_ezc3d_the_error_says_how_to_install_it(tmp_path, monkeypatch):
    path, _ = simple(tmp_path)
    monkeypatch.setitem(sys.modules, "ezc3d", None)  # import ezc3d raises ImportError
    with pytest.raises(InputError, match=r'reading .*trial.c3d needs ezc3d: pip install "hardpoints\[c3d\]"'):
        read_measurement(path)


def test_importing_hardpoints_does_not_import_ezc3d():
    code = "import sys, hardpoints, hardpoints.io, hardpoints.cli; assert 'ezc3d' not in sys.modules"
    subprocess.run([sys.executable, "-c", code], check=True)


# ---------------------------------------------------------------------------------- the other readers
def test_c3d_options_are_refused_for_other_formats(tmp_path, simulation):
    write_measurement_csv(simulation.measurement, tmp_path / "m.csv")
    for option in (
        {"frames": (1, 2)},
        {"every": 2},
        {"marker_sets": {"a": ["x"]}},
        {"unknown_labels": "ignore"},
    ):
        name = next(iter(option))
        with pytest.raises(
            InputError,
            match=rf"m.csv: {name} is an option of C3D input \(.c3d files\); this measurement is CSV",
        ):
            read_measurement(tmp_path / "m.csv", **option)


def test_measurement_files_and_format_know_c3d(tmp_path):
    assert hp.io.measurement_files(tmp_path / "a.C3D") == [tmp_path / "a.C3D"]
    assert hp.io.measurement_format(tmp_path / "a.c3d") == "c3d"
    with pytest.raises(
        InputError, match=r"a.c3d: a .c3d measurement holds every load case in one file and is given alone"
    ):
        hp.io.measurement_files([tmp_path / "a.c3d", tmp_path / "b.c3d"])


# ---------------------------------------------------------------------------------- the writer
def test_written_and_read_back_is_the_same_measurement_to_float32(tmp_path, simulation):
    original = simulation.measurement
    points = np.array(original.points)
    points[2, 1, 3] = np.nan  # a missing mark
    points[5, 4, 0] = np.nan
    m = Measurement(points, original.load_cases, original.parts, original.marks, original.reference)
    write_measurement_c3d(m, tmp_path / "sim.c3d")
    back = read_measurement(tmp_path / "sim.c3d")
    # the reference first, then the others in order; frames 1..9
    order = [m.reference_index] + [k for k in range(len(m.load_cases)) if k != m.reference_index]
    assert back.load_cases == tuple(str(k + 1) for k in range(len(order))) and back.reference == "1"
    assert back.parts == m.parts and back.marks == m.marks and back.notes == ()
    assert np.array_equal(back.points, float32(m.points[order]), equal_nan=True)
    assert (
        np.isnan(back.points[order.index(2), 1, 3]).all()
        and np.isnan(back.points[order.index(5), 4, 0]).all()
    )
    # the residual of a missing mark is -1, as a tracker writes it (read by ezc3d itself)
    c3d = ezc3d.c3d(str(tmp_path / "sim.c3d"))
    residuals = c3d["data"]["meta_points"]["residuals"][0]
    assert (residuals < 0).sum() == 2 and c3d["parameters"]["POINT"]["UNITS"]["value"] == ["mm"]
    assert c3d["parameters"]["POINT"]["LABELS"]["value"][:2] == ["chassis.C1", "chassis.C2"]


def test_written_in_metres_reads_back_in_mm(tmp_path, simulation):
    m = simulation.measurement
    write_measurement_c3d(m, tmp_path / "sim.c3d", units="m", frame_rate=250.0)
    c3d = ezc3d.c3d(str(tmp_path / "sim.c3d"))
    assert (
        c3d["parameters"]["POINT"]["UNITS"]["value"] == ["m"]
        and c3d["header"]["points"]["frame_rate"] == 250.0
    )
    back = read_measurement(tmp_path / "sim.c3d")
    order = [m.reference_index] + [k for k in range(len(m.load_cases)) if k != m.reference_index]
    assert np.array_equal(back.points, float32(m.points[order] / 1000.0) * 1000.0)


def test_the_writer_refuses_labels_that_would_not_read_back_and_writes_nothing(tmp_path):
    m = Measurement(np.zeros((1, 1, 1, 3)), ["0"], ["arm"], [["a.1"]])
    target = tmp_path / "out.c3d"
    target.write_bytes(b"earlier")
    with pytest.raises(MeasurementError, match=r"mark 'a.1' of part 'arm' cannot be written to C3D"):
        write_measurement_c3d(m, target)
    with pytest.raises(MeasurementError, match=r"units = 'furlong'"):
        write_measurement_c3d(
            Measurement(np.zeros((1, 1, 1, 3)), ["0"], ["arm"], [["1"]]), target, units="furlong"
        )
    assert target.read_bytes() == b"earlier" and sorted(p.name for p in tmp_path.iterdir()) == ["out.c3d"]


def test_the_writer_replaces_a_file_whole_and_leaves_no_temporary(tmp_path, simulation):
    target = tmp_path / "out.c3d"
    target.write_bytes(b"earlier")
    write_measurement_c3d(simulation.measurement, target)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.c3d"]
    assert read_measurement(target).parts == simulation.measurement.parts
