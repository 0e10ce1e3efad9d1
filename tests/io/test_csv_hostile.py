"""Hostile CSV measurements: each one is read as documented or ends as one InputError naming file and line.

Every file here is written byte by byte in the test; what it must read as (labels, coordinates)
or which line the error must name is worked out by hand, not taken from the reader.
"""

from __future__ import annotations

import io
import os
import re
import threading
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import hardpoints.io as hio
import hardpoints.io.csv as csv_io
from hardpoints.errors import InputError, MeasurementError
from hardpoints.io.csv import measurement_csv_text, read_measurement_csv, write_measurement_csv
from hardpoints.measurement import Measurement

EXAMPLE = Path(__file__).resolve().parents[2] / "examples" / "pseudo_mcpherson"
H = b"load_case,part,mark,x,y,z\n"
ROW = b"0,a,1,1,2,3\n"
NUMBER = "write a plain decimal number"

# ---------------------------------------------------------------------- refused, naming the line
REFUSED = {
    # 1. the header
    "duplicated column": (b"x,load_case,part,mark,x,y,z\n100,0,a,1,1,2,3\n", 1, "names column 'x' twice"),
    "duplicated column, other case": (
        b"load_case,part,mark,x,y,z, X \n0,a,1,1,2,3,4\n",
        1,
        "column 'x' twice",
    ),
    "duplicated extra column": (b"load_case,part,mark,x,y,z,note,Note\n0,a,1,1,2,3,,\n", 1, "'note' twice"),
    "semicolons": (b"load_case;part;mark;x;y;z\n0;a;1;1,5;2;3\n", 1, "separated by ';', not commas"),
    "semicolons, quoted": (b'"load_case";"part";"mark";"x";"y";"z"\n', 1, "separated by ';'"),
    "tabs": (b"load_case\tpart\tmark\tx\ty\tz\n0\ta\t1\t1.5\t2\t3\n", 1, "separated by tabs, not commas"),
    "no header": (ROW, 1, "header lacks column 'load_case'"),
    "header with a space inside a name": (
        b"load case,part,mark,x,y,z\n" + ROW,
        1,
        "lacks column 'load_case'",
    ),
    "header after blank lines": (b"\n \n\nload_case,part,mark,x,y\n", 4, "header lacks column 'z'"),
    # 2. field counts
    "a field more": (H + ROW + b"0,a,2,1,2,3,4\n", 3, "line 3: 7 fields, the header has 6"),
    "a field less": (
        H + b"0,a,1,1,2\n",
        2,
        "5 fields, the header has 6; every row needs one field per column",
    ),
    "trailing comma": (H + ROW + b"0,a,2,1,2,3,\n", 3, "7 fields, the header has 6"),
    # 3. separators
    "comma decimals": (H + b"0,spindle,1,12,5,700,1,130,0\n", 2, "9 fields.*decimal separator must be '.'"),
    "quoted comma decimal": (H + b'0,a,1,"12,5",2,3\n', 2, r"x = '12,5' is not a number.*must be '\.'"),
    "semicolon rows under a comma header": (H + b"0;a;1;1.5;2;3\n", 2, "1 fields.*separated by ';'"),
    "tab rows under a comma header": (H + b"0\ta\t1\t1.5\t2\t3\n", 2, "separated by tabs"),
    # 4. numbers
    "underscores": (H + b"0,a,1,417_155,2,3\n", 2, "coordinate x = '417_155' is not a number"),
    "full-width digits": (
        H + "0,a,1,2,\uff11\uff12,3\n".encode(),
        2,
        "coordinate y = '\uff11\uff12' is not a",
    ),
    "infinity": (H + b"0,a,1,1,2,infinity\n", 2, "coordinate z = 'infinity' is not a number"),
    "inf": (H + b"0,a,1,1,2,-inf\n", 2, "coordinate z = '-inf' is not a number"),
    "underscore in the exponent": (H + b"0,a,1,1e5_0,2,3\n", 2, "x = '1e5_0' is not a number"),
    "a dot alone": (H + b"0,a,1,.,2,3\n", 2, "x = '.' is not a number"),
    "a sign alone": (H + b"0,a,1,1,-,3\n", 2, "y = '-' is not a number"),
    "an exponent without digits": (H + b"0,a,1,1e,2,3\n", 2, "x = '1e' is not a number"),
    "hexadecimal": (H + b"0,a,1,0x1p3,2,3\n", 2, "x = '0x1p3' is not a number"),
    "a unit": (H + b"0,a,1,12mm,2,3\n", 2, "x = '12mm' is not a number"),
    "a signed nan": (H + b"0,a,1,-nan,2,3\n", 2, "x = '-nan' is not a number"),
    "a no-break space": (H + "0,a,1,\u00a012,2,3\n".encode(), 2, r"x = '\\xa012' is not a number"),
    "a space inside": (H + b"0,a,1,1 2,2,3\n", 2, "x = '1 2' is not a number"),
    "a repeated header": (H + ROW + H + b"1,a,1,1,2,3\n", 3, "header is repeated here"),
    "a long value is cut in the message": (
        H + b"0,a,1,1,2," + b"x" * 5000 + b"\n",
        2,
        r"'xxxx+'\.\.\. \(5000",
    ),
    # 5. field sizes, NUL
    "unterminated quote": (
        H + b'0,"a,1,1,2,3\n' + ROW * 20000,
        2,
        "quote .* opened here is not closed within 128",
    ),
    "unterminated quote at the end": (H + ROW + b'0,a,2,"1,2,3\n', 3, "opened here is never closed"),
    "a line of 300 kB": (H + ROW + b"0,a,2,1,2," + b"3" * 300_000 + b"\n", 3, "a row longer than 128 KiB"),
    "a line of 3 MB without a line end": (
        H + b"0,a,1,1,2," + b"3" * 3_000_000,
        2,
        "a row longer than 128 KiB",
    ),
    "NUL": (H + ROW + b"0,a,2,1,2\x003\n", 3, "holds a NUL byte"),
    "UTF-16 without a byte-order mark": ((H + ROW).decode().encode("utf-16-le"), 1, "NUL byte.*UTF-16"),
    "binary": (bytes(range(256)) * 8, 1, "NUL byte: it is binary"),
    # 6. range
    "beyond 1 km": (H + b"0,a,1,1000000.001,2,3\n", 2, r"x = '1000000.001' mm is beyond 1e\+06 mm"),
    "1e308": (H + ROW + b"0,a,2,1,-1e308,3\n", 3, r"y = '-1e308' mm is beyond"),
    "overflows to inf": (H + b"0,a,1,1,2,1e400\n", 2, r"z = '1e400' mm is beyond"),
    # 9. other bytes and labels
    "Latin-1": (H + "0,pi\u00e8ce,1,1,2,3\n".encode("latin-1"), 2, "byte 0xe8 .*is not UTF-8"),
    "a carriage return alone (old Mac)": (H.replace(b"\n", b"\r") + ROW.replace(b"\n", b"\r"), 1, r"\(\\r\)"),
    "a carriage return alone inside": (H + b"0,a,1,1\r,2,3\n", 2, "carriage return"),
    "empty label": (H + b"0,,1,1,2,3\n", 2, "empty part"),
    "blank label": (H + ROW + b"0,a, \t,1,2,3\n", 3, "empty mark"),
    "empty quoted label": (H + b'"",a,1,1,2,3\n', 2, "empty load_case"),
    "no-break space in a label": (H + "0,front\u00a0arm,1,1,2,3\n".encode(), 2, r"U\+00A0"),
    "zero-width space in a label": (H + "0,arm\u200b,1,1,2,3\n".encode(), 2, r"U\+200B"),
    "line break in a quoted label": (H + ROW + b'0,"a\nb",1,1,2,3\n', 3, r"'a\\nb' holds an invisible"),
    "byte-order mark in the middle": (H + "0,\ufeffa,1,1,2,3\n".encode(), 2, r"U\+FEFF"),
    "a quote inside an unquoted field": (H + b'0,a"b,1,1,2,3\n', 2, "a quote .* inside a field"),
    "text after a closing quote": (H + ROW + b'0,"a"b,2,1,2,3\n', 3, "text after the closing quote"),
    "a missing closing quote": (
        H + ROW + b'0,"a,2,1,2,3\n0,"a",3,1,2,3\n',
        3,
        r"opened here closes 1 line\(s\) later",
    ),
    "a tab before an opening quote": (H + b'0,\t"a",1,1,2,3\n', 2, "a quote .* inside a field"),
    "a line break in a quoted number": (H + b'0,a,1,"1\n2",2,3\n', 2, r"x = '1\\n2' is not a number"),
    "a line break after a quoted number": (H + b'0,a,1,"12\n",2,3\n', 2, r"x = '12\\n' is not a number"),
    "a quoted field of 200 kB": (
        H + ROW + b'0,a,2,1,2,3,"' + b"n" * 200_000 + b'"\n',
        3,
        "row longer than 128 KiB",
    ),
    "a duplicated mark": (H + ROW + b"0,b,1,1,2,3\n0, a ,1,4,5,6\n", 4, "mark '1' already given on line 2"),
    "a duplicated missing mark": (H + b"0,a,1,,,\n\n0,a,1,,,\n", 4, "already given on line 2"),
    "a duplicated mark after a quoted note": (
        b'load_case,part,mark,x,y,z,note\n0,a,1,1,2,3,"one\ntwo"\n0,a,1,1,2,3,\n',
        4,
        "already given on line 2",
    ),
    "the first line at fault is named": (H + ROW + b"0,a,2,1,x,3\n0,a,3,1,2\n0,a,4\x00\n", 3, "y = 'x'"),
    "a bad number before a bad label in the same row": (H + b"0,,1,x,2,3\n", 2, "empty part"),
    "the first line at fault, in quoted rows": (
        H + b'"0","a","1","1","2","3"\n"0","a","2","""1""","2","3"\n"0","a",3\n',
        3,
        r"""x = '"1"' is not a number""",
    ),
    "the first line at fault, in quoted rows across lines": (
        b'load_case,part,mark,x,y,z,note\n0,a,1,1,2,3,"a\nb"\n0,a,2,1,2,z,"c\nd"\n0,a,3,1,2,3\n',
        4,
        "z = 'z' is not a number",
    ),
}


@pytest.mark.parametrize(("data", "line", "message"), REFUSED.values(), ids=list(REFUSED))
def test_hostile_csv_is_refused_naming_file_and_line(tmp_path, data, line, message):
    path = tmp_path / "bad.csv"
    path.write_bytes(data)
    with pytest.raises(InputError, match=message) as info:
        read_measurement_csv(path)
    text = str(info.value)
    assert text.startswith(f"{path}: line {line}: "), text
    assert "\n" not in text and len(text) < 600


FILE_LEVEL = {
    "empty": (b"", "the file is empty; expected a header load_case,part,mark,x,y,z"),
    "white space only": (b" \n\t\r\n\n", "the file is empty"),
    "a byte-order mark only": (b"\xef\xbb\xbf", "the file is empty"),
    "a header only": (H + b",,,,,\n\n", "no data row after the header"),
    "UTF-16": ((H + ROW).decode().encode("utf-16"), "is UTF-16 text"),
    "an Excel workbook": (b"PK\x03\x04\x14\x00\x06\x00" + bytes(100), "is a ZIP archive .*xlsx"),
    "gzip": (b"\x1f\x8b\x08\x00" + bytes(100), "is gzip-compressed"),
    "a label per row makes a huge array": (
        H + b"".join(b"%d,p%d,m%d,1,2,3\n" % (k, k, k) for k in range(400)),
        r"400 load cases x 400 parts x up to 1 marks .* hold only 400 marks",
    ),
}


@pytest.mark.parametrize(("data", "message"), FILE_LEVEL.values(), ids=list(FILE_LEVEL))
def test_hostile_file_is_refused_naming_the_file(tmp_path, data, message, monkeypatch):
    monkeypatch.setattr(csv_io, "_SLOT_MARGIN", 0)
    path = tmp_path / "bad.csv"
    path.write_bytes(data)
    with pytest.raises(InputError, match=message) as info:
        read_measurement_csv(path)
    assert str(info.value).startswith(f"{path}: ")


def test_a_directory_a_missing_file_an_unknown_reference(tmp_path):
    (tmp_path / "d.csv").mkdir()
    with pytest.raises(InputError, match=r"d\.csv: is a directory, not a measurement file"):
        read_measurement_csv(tmp_path / "d.csv")
    with pytest.raises(InputError, match=r"none\.csv: measurement file not found"):
        read_measurement_csv(tmp_path / "none.csv")
    (tmp_path / "m.csv").write_bytes(H + ROW)
    with pytest.raises(InputError, match=r"reference load case '1' does not exist in .*m\.csv"):
        read_measurement_csv(tmp_path / "m.csv", reference="1")


@pytest.mark.skipif(not hasattr(os, "geteuid") or os.geteuid() == 0, reason="root reads any file")
def test_an_unreadable_file(tmp_path):
    path = tmp_path / "m.csv"
    path.write_bytes(H + ROW)
    path.chmod(0)
    with pytest.raises(InputError, match="cannot read the measurement file"):
        read_measurement_csv(path)


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="needs a named pipe")
def test_a_1_gb_line_is_refused_after_reading_little_of_it(tmp_path):
    """A writer offers a 1 GB line through a pipe; the reader stops within a few MB."""
    path = tmp_path / "endless.csv"
    os.mkfifo(path)
    written = [0]

    def offer() -> None:
        with open(path, "wb") as pipe:
            try:
                pipe.write(H + b"0,a,1,1,2,")
                block = b"3" * (1 << 16)
                while written[0] < 1 << 30:
                    pipe.write(block)
                    written[0] += len(block)
            except BrokenPipeError:
                pass

    writer = threading.Thread(target=offer, daemon=True)
    writer.start()
    with pytest.raises(InputError, match=f"{re.escape(str(path))}: line 2: a row longer than 128 KiB"):
        read_measurement_csv(path)
    writer.join(timeout=10)
    assert not writer.is_alive() and written[0] < 8 << 20


# ---------------------------------------------------------------------- read, as documented
ACCEPTED = {
    "byte-order mark": (b"\xef\xbb\xbf" + H + ROW, [("0", "a", "1", 1, 2, 3)]),
    "CRLF": (
        (H + ROW + b"0,a,2,4,5,6\n").replace(b"\n", b"\r\n"),
        [("0", "a", "1", 1, 2, 3), ("0", "a", "2", 4, 5, 6)],
    ),
    "no line end at the end": (
        H + b"0,a,1,1,2,3\r\n0,a,2,4,5,6",
        [("0", "a", "1", 1, 2, 3), ("0", "a", "2", 4, 5, 6)],
    ),
    "blank lines and rows of empty fields": (
        b"\n \n" + H + b"\n\t\n,,,,,\n" + ROW + b" , ,, ,,\n\n",
        [("0", "a", "1", 1, 2, 3)],
    ),
    "white space around labels and numbers": (
        b" Load_Case ,\tPART,Mark , X,y ,Z\n 0 ,\ta , 1 , 1.5 ,\t2 , 3 \n",
        [("0", "a", "1", 1.5, 2, 3)],
    ),
    "quoted fields": (
        b'"load_case","part","mark","x","y","z"\n"0","a","1","1.5"," 2 ","3"\n',
        [("0", "a", "1", 1.5, 2, 3)],
    ),
    "a quoted label with a comma and a quote": (
        H + b'0,"left, ""big"" arm",1,1,2,3\n',
        [("0", 'left, "big" arm', "1", 1, 2, 3)],
    ),
    "spaces around a quoted field": (H + b'0, "a" ,1,1,2,3\n', [("0", "a", "1", 1, 2, 3)]),
    "a quoted note across lines in an extra column": (
        b'load_case,part,mark,x,y,z,note\n0,a,1,1,2,3,"one,\n\ntwo ""q"""\n0,a,2,4,5,6,\n',
        [("0", "a", "1", 1, 2, 3), ("0", "a", "2", 4, 5, 6)],
    ),
    "a load case labelled nan": (
        H + b"nan,a,1,1,2,3\nNaN,a,1,4,5,6\n",
        [("nan", "a", "1", 1, 2, 3), ("NaN", "a", "1", 4, 5, 6)],
    ),
    "labels 01 and 1 differ": (
        H + b"01,a,1,1,2,3\n1,a,1,4,5,6\n",
        [("01", "a", "1", 1, 2, 3), ("1", "a", "1", 4, 5, 6)],
    ),
    "UTF-8 labels": (
        H + "0,pi\u00e8ce \u2192 bras,\u2460,1,2,3\n".encode(),
        [("0", "pi\u00e8ce \u2192 bras", "\u2460", 1, 2, 3)],
    ),
    "nan in any case, with spaces": (
        H + b"0,a,1,  nan  ,NaN,2\n0,a,2,NAN,nAn,\n",
        [("0", "a", "1", np.nan, np.nan, 2), ("0", "a", "2", np.nan, np.nan, np.nan)],
    ),
    "empty coordinates": (H + b"0,a,1,,2,\n", [("0", "a", "1", np.nan, 2, np.nan)]),
    "plain decimal forms": (
        H + b"0,a,1,.5,5.,-.5e-3\n0,a,2,+1.5,+2E+2,-0\n",
        [("0", "a", "1", 0.5, 5, -0.0005), ("0", "a", "2", 1.5, 200, -0.0)],
    ),
    "1 km exactly": (H + b"0,a,1,1e6,-1000000,1e-400\n", [("0", "a", "1", 1e6, -1e6, 0.0)]),
    "extra columns, any order, unnamed ones": (
        b"z,,note,y,x,mark,part,load_case,\n3,,hi,2,1,1,a,0,\n",
        [("0", "a", "1", 1, 2, 3)],
    ),
}


@pytest.mark.parametrize(("data", "rows"), ACCEPTED.values(), ids=list(ACCEPTED))
def test_hostile_but_valid_csv_reads_as_documented(tmp_path, data, rows):
    path = tmp_path / "m.csv"
    path.write_bytes(data)
    got = read_measurement_csv(path)
    expected = Measurement.from_records(rows)
    assert got.load_cases == expected.load_cases and got.parts == expected.parts
    assert got.marks == expected.marks
    assert _same_bits(got.points, expected.points)


def _same_bits(a: np.ndarray, b: np.ndarray) -> bool:
    """Equal shapes, NaN at the same places, every other value bit for bit (-0.0 is not 0.0)."""
    if a.shape != b.shape or not np.array_equal(np.isnan(a), np.isnan(b)):
        return False
    return bool(np.array_equal(a[~np.isnan(a)].view(np.int64), b[~np.isnan(b)].view(np.int64)))


# ---------------------------------------------------------------------- the command line
CLI_CASES = {
    "duplicated column": (b"x,load_case,part,mark,x,y,z\n", "line 1", "names column 'x' twice"),
    "comma decimals": (
        H + ROW + b"0,spindle,1,12,5,700,1,130,0\n",
        "line 3",
        "decimal separator must be '.'",
    ),
    "NUL": (H + ROW + b"0,a,2,1,2,3\n" + b"\x00", "line 4", "NUL byte"),
    "unterminated quote": (H + b'0,a,1,1,2,3\n0,"a,2,1,2,3\n' + ROW * 3, "line 3", "never closed"),
    "duplicated mark": (H + ROW + ROW, "line 3", "already given on line 2"),
}


@pytest.mark.parametrize(("data", "line", "message"), CLI_CASES.values(), ids=list(CLI_CASES))
def test_cli_prints_one_line_exits_1_and_writes_nothing(tmp_path, cli, snapshot, data, line, message):
    bad = tmp_path / "bad.csv"
    bad.write_bytes(data)
    before = snapshot(tmp_path)
    out = cli("identify", bad, "-m", EXAMPLE / "mechanism.toml", "-o", tmp_path / "r.json")
    assert out.code == 1
    out.one_line_error("bad.csv", line, message)
    assert snapshot(tmp_path) == before


# ---------------------------------------------------------------------- fuzz and round trip
SEED = (EXAMPLE / "marks.csv").read_bytes()[:2500]
SEED = SEED[: SEED.rindex(b"\n") + 1]
PIECES = [b",", b'"', b";", b"\t", b"\r", b"\n", b"\r\n", b"\0", b" ", b".", b"e", b"-", b"_", b"nan", b"inf"]
PIECES += [
    b"\xef\xbb\xbf",
    b"\xe9",
    b"\xff",
    "\u00a0".encode(),
    "\uff11".encode(),
    b"1e999",
    b'""',
    b",,,,,\n",
]


@st.composite
def mutated(draw) -> bytes:
    data = bytearray(SEED)
    for _ in range(draw(st.integers(1, 5))):
        at = int(draw(st.floats(0.0, 1.0, exclude_max=True)) * (len(data) + 1))
        kind = draw(st.sampled_from(["insert", "replace", "delete", "truncate", "duplicate line"]))
        piece = draw(st.sampled_from(PIECES) | st.binary(min_size=1, max_size=3))
        if kind == "insert":
            data[at:at] = piece
        elif kind == "replace":
            data[at : at + len(piece)] = piece
        elif kind == "delete":
            del data[at : at + draw(st.integers(1, 80))]
        elif kind == "truncate":
            del data[at:]
        else:
            start = data.rfind(b"\n", 0, at) + 1
            stop = data.find(b"\n", at) + 1 or len(data)
            data[stop:stop] = data[start:stop]
    return bytes(data)


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=mutated())
def test_mutated_csv_reads_or_raises_input_error(tmp_path, data):
    path = tmp_path / "mutated.csv"
    path.write_bytes(data)
    try:
        measurement = read_measurement_csv(path)
    except (InputError, MeasurementError) as error:
        message = str(error)
        assert str(path) in message and "\n" not in message, message
    else:
        assert isinstance(measurement, Measurement)
        assert measurement.points.dtype == np.float64 and measurement.points.ndim == 4


LABEL = (
    (
        st.text(
            st.characters(codec="utf-8", exclude_categories=("Cc", "Cs", "Co", "Cn", "Cf", "Zl", "Zp", "Zs"))
            | st.sampled_from([",", '"', " ", "\u00e9"]),
            min_size=1,
            max_size=6,
        )
        | st.sampled_from(["nan", "NaN", "0", "01", "a, b", '"q"'])
    )
    .map(str.strip)
    .filter(bool)
)
COORDINATE = st.floats(-1e6, 1e6, allow_nan=False) | st.sampled_from([np.nan, 0.0, -0.0, 5e-324, -1e6])


@st.composite
def measurements(draw) -> Measurement:
    """1-4 load cases, 1-3 parts of 1-4 marks (labels with commas, quotes, nan...), NaN here and there."""
    cases = draw(st.lists(LABEL, min_size=1, max_size=4, unique=True))
    parts = draw(st.lists(LABEL, min_size=1, max_size=3, unique=True))
    marks = [draw(st.lists(LABEL, min_size=1, max_size=4, unique=True)) for _ in parts]
    shape = (len(cases), len(parts), max(len(m) for m in marks), 3)
    size = int(np.prod(shape))
    points = np.array(draw(st.lists(COORDINATE, min_size=size, max_size=size))).reshape(shape)
    return Measurement(points, cases, parts, marks, reference=draw(st.sampled_from(cases)))


@settings(max_examples=80, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(measurement=measurements())
def test_a_written_measurement_reads_back_bit_for_bit(tmp_path, measurement):
    path = tmp_path / "m.csv"
    write_measurement_csv(measurement, path)
    back = read_measurement_csv(path)
    ref = measurement.reference_index
    order = [ref, *(k for k in range(len(measurement.load_cases)) if k != ref)]
    assert back.load_cases == tuple(measurement.load_cases[k] for k in order)
    assert back.reference == measurement.reference
    # parts and marks come back in their canonical order (tests/io/test_csv.py): compare by label
    assert sorted(back.parts) == sorted(measurement.parts)
    for p, part in enumerate(measurement.parts):
        q = back.parts.index(part)
        assert sorted(back.marks[q]) == sorted(measurement.marks[p])
        for m, mark in enumerate(measurement.marks[p]):
            n = back.marks[q].index(mark)
            assert _same_bits(back.points[:, q, n], measurement.points[order, p, m])


# ---------------------------------------------------------------------- from a stream (standard input)
@pytest.mark.parametrize(("data", "line", "message"), REFUSED.values(), ids=list(REFUSED))
def test_a_stream_is_refused_as_a_file_is_naming_the_stream_and_line(data, line, message):
    with pytest.raises(InputError, match=message) as info:
        read_measurement_csv(io.BytesIO(data), name="<stdin>")
    assert str(info.value).startswith(f"<stdin>: line {line}: "), str(info.value)


@pytest.mark.parametrize(("data", "message"), FILE_LEVEL.values(), ids=list(FILE_LEVEL))
def test_a_hostile_stream_is_refused_naming_the_stream(data, message, monkeypatch):
    monkeypatch.setattr(csv_io, "_SLOT_MARGIN", 0)
    with pytest.raises(InputError, match=message) as info:
        read_measurement_csv(io.BytesIO(data), name="<stdin>")
    assert str(info.value).startswith("<stdin>: ")


def _same(a: Measurement, b: Measurement) -> bool:
    return (a.load_cases, a.parts, a.marks, a.reference) == (
        b.load_cases,
        b.parts,
        b.marks,
        b.reference,
    ) and (a.points.tobytes() == b.points.tobytes())


def test_a_binary_or_text_stream_reads_as_the_file_does():
    path = EXAMPLE / "marks.csv"
    from_file = read_measurement_csv(path)
    data = path.read_bytes()
    binary = read_measurement_csv(io.BytesIO(data), name="<stdin>")
    text = read_measurement_csv(io.StringIO(data.decode("utf-8")))
    assert _same(binary, from_file) and _same(text, from_file)
    assert (binary.source, text.source) == ("<stdin>", "<stream>")
    with path.open("rb") as handle:  # an open file is named by its path
        assert read_measurement_csv(handle).source == str(path)


def test_a_stream_is_read_in_blocks_as_a_file_is(monkeypatch):
    # blocks of 7 bytes: rows, quotes and line ends cut anywhere
    monkeypatch.setattr(csv_io, "_BLOCK_BYTES", 7)
    data = H + b'0,"spindle, left",1,1.5,2,3\r\n0,a,1,4,5,6\n1,a,1,4,5,6'
    m = read_measurement_csv(io.BytesIO(data), name="<stdin>")
    assert m.load_cases == ("0", "1") and m.parts == ("a", "spindle, left")
    assert np.array_equal(m.points[0, :, 0], [[4, 5, 6], [1.5, 2, 3]])


def test_a_text_stream_that_cannot_be_decoded_is_one_input_error():
    stream = io.TextIOWrapper(io.BytesIO(H + b"0,\xe9t\xe9,1,1,2,3\n"), encoding="utf-8")
    with pytest.raises(InputError, match=r"^<stdin>: cannot read the measurement file \('utf-8' codec"):
        read_measurement_csv(stream, name="<stdin>")


def test_read_measurement_takes_a_stream_with_its_format():
    data = (EXAMPLE / "marks.csv").read_bytes()
    m = hio.read_measurement(io.BytesIO(data), format="csv", name="<stdin>", reference="3")
    assert _same(m, read_measurement_csv(EXAMPLE / "marks.csv", reference="3"))
    for format, message in [
        (None, "<stdin>: a stream has no suffix to tell its format; give format 'csv' or 'iges'"),
        ("c3d", "<stdin>: C3D is read from its .c3d file, not from a stream"),
        ("xlsx", "<stdin>: unknown format 'xlsx'"),
    ]:
        with pytest.raises(InputError, match=f"^{re.escape(message)}"):
            hio.read_measurement(io.BytesIO(data), format=format, name="<stdin>")
    with pytest.raises(InputError, match="an option of C3D input"):
        hio.read_measurement(io.BytesIO(data), format="csv", frames=(1, 3))
    with pytest.raises(InputError, match="format and name are for a stream"):
        hio.read_measurement(EXAMPLE / "marks.csv", format="csv")


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(measurement=measurements(), data=st.data())
def test_rows_in_any_order_read_as_the_same_measurement(tmp_path, measurement, data):
    # any order of the rows that keeps the load cases' order of first appearance (the one order
    # kept from the file) gives the same labels in the same order and the same bits
    header, *rows = measurement_csv_text(measurement).splitlines(keepends=True)
    permuted = data.draw(st.permutations(rows))
    cases = [next(row for row in permuted if row.startswith(_cell(case) + ",")) for case in _first_seen(rows)]
    reordered = cases + [row for row in permuted if row not in cases]
    (tmp_path / "rows.csv").write_text(header + "".join(rows))
    (tmp_path / "reordered.csv").write_text(header + "".join(reordered))
    a, b = read_measurement_csv(tmp_path / "rows.csv"), read_measurement_csv(tmp_path / "reordered.csv")
    assert (a.load_cases, a.parts, a.marks, a.reference) == (b.load_cases, b.parts, b.marks, b.reference)
    assert _same_bits(a.points, b.points)


def _cell(label: str) -> str:
    return '"' + label.replace('"', '""') + '"' if "," in label or '"' in label else label


def _first_seen(rows: list[str]) -> list[str]:
    import csv

    return list(dict.fromkeys(next(csv.reader([row]))[0] for row in rows))
