import io
import json
import shutil
from pathlib import Path

import numpy as np
import pytest

import hardpoints as hp
import hardpoints.io.csv as csv_io
from hardpoints import InputError, MeasurementError
from hardpoints.io.csv import measurement_csv_text, read_measurement_csv, write_measurement_csv
from hardpoints.measurement import Measurement
from hardpoints.testing import pseudo_mcpherson

HEADER = "load_case,part,mark,x,y,z\n"
EXAMPLE = Path(__file__).resolve().parents[2] / "examples" / "pseudo_mcpherson"


def test_round_trip_is_exact(tmp_path):
    measurement = pseudo_mcpherson(np.random.default_rng(0), noise_mm=0.02).measurement
    path = tmp_path / "marks.csv"
    write_measurement_csv(measurement, path)
    back = read_measurement_csv(path)
    assert back.load_cases == measurement.load_cases
    # the parts come back in their canonical (alphabetical) order, each with its marks
    assert back.parts == tuple(sorted(measurement.parts))
    for p, part in enumerate(measurement.parts):
        q = back.parts.index(part)
        assert back.marks[q] == measurement.marks[p] == ("1", "2", "3", "4")
        assert np.array_equal(back.points[:, q], measurement.points[:, p])


def test_reference_written_first_reads_back_as_reference(tmp_path):
    measurement = pseudo_mcpherson().measurement.with_reference("4")
    path = tmp_path / "marks.csv"
    write_measurement_csv(measurement, path)
    assert read_measurement_csv(path).reference == "4"


def test_extra_columns_any_order_and_blank_lines(tmp_path):
    path = tmp_path / "m.csv"
    path.write_text("x,y,z,operator,part,mark,load_case\n1,2,3,ann,a,1,0\n\n4,5,6,bob,a,2,0\n")
    m = read_measurement_csv(path)
    assert np.array_equal(m.points[0, 0, :2], [[1, 2, 3], [4, 5, 6]])


def test_empty_or_nan_coordinates_are_missing(tmp_path):
    path = tmp_path / "m.csv"
    path.write_text(HEADER + "0,a,1,1,2,3\n0,a,2,,,\n0,a,3,nan,1,1\n")
    m = read_measurement_csv(path)
    assert np.isfinite(m.points).all(axis=-1).tolist() == [[[True, False, False]]]


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("", "the file is empty"),
        ("a,b,c\n1,2,3\n", "line 1: header lacks column 'load_case'"),
        (HEADER, "no data row"),
        (HEADER + "0,a,1,1,2,three\n", r"line 2: coordinate z = 'three' is not a number"),
        (HEADER + "0,a,1,1,2,3\n0,a,1,1,2,3\n", r"line 3: .* already given on line 2"),
        (HEADER + "0,a,1,1,2\n", "line 2: 5 fields, the header has 6"),
        (HEADER + "0,,1,1,2,3\n", "line 2: empty part"),
        (HEADER + "0,a,1,1,2,inf\n", "line 2: coordinate z = 'inf' is not a number"),
        ("x,load_case,part,mark,x,y,z\n", "line 1: the header names column 'x' twice"),
    ],
)
def test_bad_csv_names_file_and_line(tmp_path, text, message):
    path = tmp_path / "bad.csv"
    path.write_text(text)
    with pytest.raises(InputError, match=message) as info:
        read_measurement_csv(path)
    assert "bad.csv" in str(info.value)


def test_missing_file_and_unknown_format(tmp_path):
    with pytest.raises(InputError, match="not found"):
        hp.read_measurement(tmp_path / "none.csv")
    with pytest.raises(InputError, match="unknown measurement format '.xyz'"):
        hp.read_measurement(tmp_path / "m.xyz")


def test_writing_never_leaves_a_partial_file(tmp_path, monkeypatch):
    path = tmp_path / "marks.csv"
    path.write_text("old content")
    import hardpoints.io._atomic as atomic

    def broken_replace(src, dst):
        raise OSError("disk full")

    monkeypatch.setattr(atomic.os, "replace", broken_replace)
    with pytest.raises(OSError):
        write_measurement_csv(pseudo_mcpherson().measurement, path)
    assert path.read_text() == "old content"
    assert list(tmp_path.iterdir()) == [path]


def test_measurement_csv_text_is_the_file_written(tmp_path):
    nan = np.nan
    points = [
        [[[1.5, -0.0, 1e-7], [nan, 2.0, nan]], [[3.0, 4.0, 5.0], [nan, nan, nan]]],
        [[[0.1, 0.2, 0.3], [1e6, -1e6, 5e-324]], [[nan, nan, nan], [nan, nan, nan]]],
    ]
    measurement = Measurement(points, ["c0", "c1"], ["arm, left", 'rod "r"'], [["1", "2"], ["m"]], "c1")
    text = measurement_csv_text(measurement)
    assert text == (
        "load_case,part,mark,x,y,z\n"
        'c1,"arm, left",1,0.1,0.2,0.3\n'
        'c1,"arm, left",2,1000000.0,-1000000.0,5e-324\n'
        'c1,"rod ""r""",m,,,\n'
        'c0,"arm, left",1,1.5,-0.0,1e-07\n'
        'c0,"arm, left",2,,2.0,\n'
        'c0,"rod ""r""",m,3.0,4.0,5.0\n'
    )
    write_measurement_csv(measurement, tmp_path / "m.csv")
    assert (tmp_path / "m.csv").read_bytes() == text.encode()
    back = read_measurement_csv(tmp_path / "m.csv")
    assert back.load_cases == ("c1", "c0") and back.reference == "c1"
    assert back.parts == measurement.parts and back.marks == measurement.marks
    expected = measurement.points[[1, 0]]
    assert np.array_equal(np.isnan(back.points), np.isnan(expected))
    finite = ~np.isnan(expected)
    assert np.array_equal(back.points[finite].view(np.int64), expected[finite].view(np.int64))


@pytest.mark.parametrize("label", ["", " a", "a\tb", "a\nb", "a\u00a0b"])
def test_a_label_that_would_not_read_back_is_not_written(tmp_path, label):
    measurement = Measurement(np.zeros((1, 1, 1, 3)), ["0"], ["arm"], [[label]])
    with pytest.raises(MeasurementError, match="cannot be written to CSV"):
        write_measurement_csv(measurement, tmp_path / "m.csv")
    assert not (tmp_path / "m.csv").exists()


@pytest.mark.parametrize("reference", [None, "", "L2"])
def test_load_cases_keep_their_first_appearance_parts_and_marks_are_sorted(tmp_path, reference):
    # parts and marks appear in a different order in different load cases
    records = [
        ("L1", "b", "2", 1.0, 2.0, 3.0),
        ("L2", "a", "9", 4.0, 5.0, 6.0),
        ("L1", "a", "1", 7.0, 8.0, 9.0),
        ("L2", "b", "1", 1.5, 2.5, 3.5),
        ("L3", "b", "2", 0.0, 0.0, 0.0),
        ("L2", "a", "1", -1.0, -2.0, -3.0),
        ("L1", "c", "x", 9.0, 9.0, 9.0),
    ]
    path = tmp_path / "m.csv"
    path.write_text(HEADER + "".join(f"{c},{p},{m},{x!r},{y!r},{z!r}\n" for c, p, m, x, y, z in records))
    got = read_measurement_csv(path, reference=reference)
    assert got.load_cases == ("L1", "L2", "L3")
    assert got.parts == ("a", "b", "c")
    assert got.marks == (("1", "9"), ("1", "2"), ("x",))
    assert got.reference == (reference or "L1")
    nan = [np.nan] * 3
    assert np.array_equal(
        got.points,
        [
            [[[7, 8, 9], nan], [nan, [1, 2, 3]], [[9, 9, 9], nan]],
            [[[-1, -2, -3], [4, 5, 6]], [[1.5, 2.5, 3.5], nan], [nan, nan]],
            [[nan, nan], [nan, [0, 0, 0]], [nan, nan]],
        ],
        equal_nan=True,
    )


@pytest.mark.parametrize(
    ("labels", "order"),
    [
        (["m10", "M2", "m1"], ["m1", "M2", "m10"]),  # digits as numbers, letters in any case
        (["1", "01", "001", "2"], ["001", "01", "1", "2"]),  # equal numbers: by the labels themselves
        (["b", "a", "B", "A"], ["A", "a", "B", "b"]),
        (["rack-40", "rack0", "rack40", "rack"], ["rack", "rack0", "rack40", "rack-40"]),
        (["front_arm", "chassis", "Spindle", "rear_arm"], ["chassis", "front_arm", "rear_arm", "Spindle"]),
        (["x2y10", "x2y9", "x10y1", "x"], ["x", "x2y9", "x2y10", "x10y1"]),
        (["é", "e", "z"], ["e", "z", "é"]),
    ],
)
def test_the_canonical_order_of_parts_and_marks(tmp_path, labels, order):
    rows = "".join(f"0,{label},1,1,2,3\n0,p,{label},1,2,3\n" for label in labels)
    (tmp_path / "m.csv").write_text(HEADER + rows)
    m = read_measurement_csv(tmp_path / "m.csv")
    assert [p for p in m.parts if p != "p"] == order
    assert list(m.marks[m.parts.index("p")]) == order


def _long_file(bad_row: int | None = None) -> tuple[bytes, list[tuple], int | None]:
    """600 rows in CRLF with quoted notes (one holding a line break), blank lines, no final line end.

    Returns the bytes, the records (load_case, part, mark, x, y, z) and the line of ``bad_row``,
    whose x is then written ``12,5`` (quoted).
    """
    rng = np.random.default_rng(7)
    lines, records, line, bad_line = ["load_case,note,part,mark,x,y,z"], [], 2, None
    for k in range(600):
        case, part, mark = f"case {k // 12}", f"part{k % 3}", str(k % 12 // 3)
        x, y, z = (float(v) for v in rng.normal(scale=300.0, size=3))
        note = '"one\r\ntwo, ""three"""' if k % 7 == 0 else ("plain" if k % 5 == 0 else "")
        shown_x = '"12,5"' if k == bad_row else repr(x)
        lines.append(f"{case},{note},{part},{mark},{shown_x},{y!r},{z!r}")
        records.append((case, part, mark, x, y, z))
        if k == bad_row:
            bad_line = line
        line += 2 if k % 7 == 0 else 1
        if k % 50 == 0:
            lines.append("" if k % 100 else ",,,,,,")
            line += 1
    return "\r\n".join(lines).encode(), records, bad_line


@pytest.mark.parametrize(("block", "few"), [(7, 0), (64, 0), (500, 3), (4096, 48), (1 << 20, 48)])
def test_rows_across_blocks_read_as_in_one_block(tmp_path, monkeypatch, block, few):
    monkeypatch.setattr(csv_io, "_BLOCK_BYTES", block)
    monkeypatch.setattr(csv_io, "_FEW_LINES", few)
    data, records, _ = _long_file()
    path = tmp_path / "m.csv"
    path.write_bytes(data)
    got = read_measurement_csv(path)
    expected = Measurement.from_records(records)
    assert got.load_cases == expected.load_cases and got.parts == expected.parts
    assert got.marks == expected.marks
    assert np.array_equal(got.points, expected.points)

    data, _, line = _long_file(bad_row=590)
    path.write_bytes(data)
    with pytest.raises(InputError, match=f"line {line}: coordinate x = '12,5' is not a number"):
        read_measurement_csv(path)


def _rows_keeping_the_load_cases_first_appearance(rows: list[str], order: list[int]) -> list[str]:
    """``rows`` (no header) in the ``order`` given, but for the first row of each load case, which
    go first, in the order of the load cases: the file's load cases then appear in the same order."""
    firsts = {}
    for k, row in enumerate(rows):
        firsts.setdefault(row.split(",", 1)[0], k)
    lead = list(firsts.values())
    return [rows[k] for k in lead] + [rows[k] for k in order if k not in set(lead)]


def _result_bytes(path) -> bytes:
    from hardpoints.io import read_mechanism, result_json
    from hardpoints.pipeline import identify

    result = identify(read_measurement_csv(path), read_mechanism(EXAMPLE / "mechanism.toml"))
    buffer = io.BytesIO()
    result_json(result)(buffer)
    return buffer.getvalue().replace(json.dumps(str(path)).encode(), b'"<source>"', 1)


@pytest.mark.parametrize("order", ["shuffled", "sorted by part and mark"])
def test_the_result_does_not_depend_on_the_order_of_the_rows(tmp_path, order):
    # before the marks were sorted on reading, reordered rows moved the weakly determined strut
    header, *rows = (EXAMPLE / "marks.csv").read_text().splitlines()
    if order == "shuffled":
        permutation = np.random.default_rng(11).permutation(len(rows)).tolist()
        reordered = _rows_keeping_the_load_cases_first_appearance(rows, permutation)
    else:  # a spreadsheet's sort on the columns part then mark, descending (a stable sort)
        reordered = sorted(rows, key=lambda row: row.split(",")[1:3], reverse=True)
    assert reordered != rows and sorted(reordered) == sorted(rows)
    (tmp_path / "reordered.csv").write_text("\n".join([header, *reordered]) + "\n")
    shutil.copy(EXAMPLE / "marks.csv", tmp_path / "marks.csv")
    assert _result_bytes(tmp_path / "reordered.csv") == _result_bytes(tmp_path / "marks.csv")
