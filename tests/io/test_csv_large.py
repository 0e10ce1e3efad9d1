"""Files large enough for the reader's vectorised path: the same points and the same errors as rows
read one by one (each compared with the measurement built from the records, or the line known by
construction)."""

import numpy as np
import pytest

import hardpoints.io.csv as csv_io
from hardpoints.errors import InputError
from hardpoints.io.csv import read_measurement_csv, write_measurement_csv
from hardpoints.measurement import Measurement

PARTS = ("spindle", "chassis", "steering_rod_with_a_long_name", "arm")  # not in natural order
MARKS = ("1", "2", "3")


def _rows(n_cases: int, rng: np.random.Generator) -> list[tuple]:
    return [
        (str(l), part, mark, *(float(v) for v in rng.normal(scale=400.0, size=3)))
        for l in range(n_cases)
        for part in PARTS
        for mark in MARKS
    ]


def _assert_reads_as(got: Measurement, rows: list[tuple]) -> None:
    """``got`` holds every record at its labels, NaN elsewhere; load cases in order of appearance."""
    assert got.load_cases == tuple(dict.fromkeys(r[0] for r in rows))
    assert got.parts == tuple(sorted({r[1] for r in rows}))  # these labels: natural order is sorted
    filled = np.zeros(got.points.shape[:3], bool)
    for case, part, mark, *xyz in rows:
        p = got.parts.index(part)
        at = got.load_cases.index(case), p, got.marks[p].index(mark)
        assert got.points[at].tolist() == xyz
        filled[at] = True
    assert np.isnan(got.points[~filled]).all()


def _text(rows: list[tuple]) -> str:
    return "load_case,part,mark,x,y,z\n" + "".join(
        f"{c},{p},{m},{x!r},{y!r},{z!r}\n" for c, p, m, x, y, z in rows
    )


@pytest.fixture(params=[1 << 20, 4096])
def block(request, monkeypatch):
    monkeypatch.setattr(csv_io, "_BLOCK_BYTES", request.param)
    return request.param


def test_a_large_file_reads_as_its_records(tmp_path, block):
    rows = _rows(400, np.random.default_rng(3))
    path = tmp_path / "m.csv"
    path.write_text(_text(rows))
    got = read_measurement_csv(path)
    _assert_reads_as(got, rows)
    assert not got.points.flags.writeable


def test_a_written_file_with_missing_marks_reads_back_bit_identical(tmp_path, block):
    rng = np.random.default_rng(4)
    points = rng.normal(scale=400.0, size=(300, 3, 4, 3)) * 10.0 ** rng.integers(-3, 3, size=(300, 3, 4, 3))
    points[rng.random((300, 3, 4)) < 0.05] = np.nan
    measurement = Measurement(
        points, [f"c{k}" for k in range(300)], ["a", "b", "c"], [["1", "2", "3", "4"]] * 3
    )
    write_measurement_csv(measurement, tmp_path / "m.csv")
    got = read_measurement_csv(tmp_path / "m.csv")
    assert np.array_equal(got.points, points, equal_nan=True)
    assert got.load_cases == measurement.load_cases


def test_rows_of_one_load_case_in_another_order(tmp_path, block):
    rows = _rows(300, np.random.default_rng(5))
    per_case = len(PARTS) * len(MARKS)
    rows[150 * per_case : 151 * per_case] = rows[150 * per_case : 151 * per_case][::-1]
    rows.append(("300", "arm", "1", 1.0, 2.0, 3.0))  # and a load case with one mark
    path = tmp_path / "m.csv"
    path.write_text(_text(rows))
    _assert_reads_as(read_measurement_csv(path), rows)


def test_spaces_labels_and_empty_coordinates_in_a_large_file(tmp_path, block):
    rows = _rows(300, np.random.default_rng(6))
    text = _text(rows).splitlines()
    text[2000] = text[2000].replace("spindle", " spindle\t").replace(",", ", ", 3)  # the same label
    case, part, mark, x, y, z = text[2100].split(",")
    text[2100] = ",".join([case, part, mark, "", f" {y} ", "NaN"])
    text[2200] = text[2200].replace("chassis", "châssis")
    path = tmp_path / "m.csv"
    path.write_text("\n".join(text) + "\n", encoding="utf-8")
    got = read_measurement_csv(path)
    assert "châssis" in got.parts and " spindle" not in got.parts
    l, p, m = got.load_cases.index(case), got.parts.index(part), got.marks[got.parts.index(part)].index(mark)
    assert np.isnan(got.points[l, p, m, 0]) and np.isnan(got.points[l, p, m, 2])
    assert got.points[l, p, m, 1] == float(y)


@pytest.mark.parametrize(
    ("field", "value", "message"),
    [
        ("x", "-nan", "coordinate x = '-nan' is not a number"),
        ("y", "inf", "coordinate y = 'inf' is not a number"),
        ("z", "infinity", "coordinate z = 'infinity' is not a number"),
        ("x", "1e400", "coordinate x = '1e400' mm is beyond"),
        ("x", "2e6", "coordinate x = '2e6' mm is beyond"),
        ("y", "12mm", "coordinate y = '12mm' is not a number"),
        ("y", "1_000", "coordinate y = '1_000' is not a number"),
        ("z", "12\u00a0", "coordinate z = '12\\\\xa0' is not a number"),
        ("z", "\uff11\uff12", "is not a number"),
        ("x", "\x0b12", "is not a number"),
        ("part", "", "empty part"),
        ("mark", "m\u200b", "holds an invisible or control character"),
        ("load_case", " ", "empty load_case"),
    ],
)
def test_a_bad_field_deep_in_a_large_file_is_named_at_its_line(tmp_path, block, field, value, message):
    rows = _rows(300, np.random.default_rng(8))
    text = _text(rows).splitlines()
    at = 3000  # line 3001 of the file
    fields = text[at].split(",")
    fields["load_case,part,mark,x,y,z".split(",").index(field)] = value
    text[at] = ",".join(fields)
    path = tmp_path / "m.csv"
    path.write_text("\n".join(text) + "\n", encoding="utf-8")
    with pytest.raises(InputError, match=rf"line {at + 1}: .*{message}"):
        read_measurement_csv(path)


def test_a_duplicate_deep_in_a_large_file_names_both_lines(tmp_path, block):
    rows = _rows(300, np.random.default_rng(9))
    rows.insert(3500, rows[1200])  # line 3502 repeats line 1202
    path = tmp_path / "m.csv"
    path.write_text(_text(rows))
    with pytest.raises(InputError, match=r"line 3502: .*already given on line 1202"):
        read_measurement_csv(path)
