"""The reader's vectorised path (``_Table.fast``) reads what its row-by-row checks read, and raises
what they raise.

Each text is read twice: as the reader reads it, and with the vectorised path turned off, so that
every row goes through the column-wise checks that name a bad field; the two must give the same
labels and bit-identical points, or the same error. Every text also has a truth of its own: the
points are ``float`` of the fields written, at the labels written (stripped).
"""

import io

import numpy as np
import pytest

import hardpoints.io.csv as csv_io
from hardpoints.errors import InputError
from hardpoints.io.csv import read_measurement_csv

PARTS = ("arm", "knuckle_left", "steering_rod_with_a_long_name", "u")  # 3, 12, 29 and 1 bytes
MARKS = ("1", "m2", "10")
#: Numbers as people write them: float() reads each.
NUMBERS = ("12.5", "-0.25", ".5", "5.", "+7", "-0", "1E3", "1e-3", "007", "-119.96913785354938", "0.1")


def _records(n_cases: int, seed: int = 0) -> list[list[str]]:
    """Rows (load_case, part, mark, x, y, z) as text: enough rows for the vectorised path."""
    rng = np.random.default_rng(seed)
    rows = []
    for case in range(n_cases):
        for part in PARTS:
            for mark in MARKS:
                xyz = [NUMBERS[i] for i in rng.integers(0, len(NUMBERS), 3)]
                rows.append([f"c{case}", part, mark, *xyz])
    return rows


def _text(rows: list[list[str]], header: str = "load_case,part,mark,x,y,z", end: str = "\n") -> str:
    return end.join([header, *(",".join(row) for row in rows)]) + end


def _read(text: str | bytes, monkeypatch: pytest.MonkeyPatch, fast: bool) -> object:
    """The measurement read from ``text``, or the InputError's message (path-free: a stream)."""
    with monkeypatch.context() as patch:
        if not fast:
            patch.setattr(csv_io._Table, "fast", lambda self, *args: False)
        data = text.encode("utf-8") if isinstance(text, str) else text
        try:
            return read_measurement_csv(io.BytesIO(data), name="m.csv")
        except InputError as error:
            return str(error)


def _same(a: object, b: object) -> None:
    if isinstance(a, str) or isinstance(b, str):
        assert a == b
        return
    assert (a.load_cases, a.parts, a.marks) == (b.load_cases, b.parts, b.marks)
    assert np.array_equal(a.points, b.points, equal_nan=True)
    assert np.array_equal(np.isnan(a.points), np.isnan(b.points))
    assert a.reference == b.reference


def _assert_truth(got: object, rows: list[list[str]]) -> None:
    """``got`` holds ``float`` of every record's fields at its stripped labels, NaN elsewhere."""
    assert not isinstance(got, str), got
    filled = np.zeros(got.points.shape[:3], bool)
    cases = {case: l for l, case in enumerate(got.load_cases)}
    for case, part, mark, *xyz in rows:
        p = got.parts.index(part.strip(' \t"'))
        at = cases[case.strip(' \t"')], p, got.marks[p].index(mark.strip(' \t"'))
        want = [float(v) if v.strip(" \t") and v.strip(" \t").lower() != "nan" else np.nan for v in xyz]
        np.testing.assert_array_equal(got.points[at], want)  # NaN where NaN, else bit for bit
        filled[at] = True
    assert np.isnan(got.points[~filled]).all()


@pytest.fixture
def fast_used(monkeypatch):
    """How many stretches the vectorised path stored, while the test reads."""
    stored = []
    original = csv_io._Table.fast

    def counting(self, *args):
        done = original(self, *args)
        stored.append(done)
        return done

    monkeypatch.setattr(csv_io._Table, "fast", counting)
    return stored


def _variant(name: str) -> tuple[str | bytes, list[list[str]]]:
    rows = _records(12)
    if name == "plain":
        return _text(rows), rows
    if name == "crlf":
        return _text(rows, end="\r\n"), rows
    if name == "bom":
        return b"\xef\xbb\xbf" + _text(rows).encode(), rows
    if name == "spaces and tabs around fields":
        spaced = [[f" {f}" if k % 2 else f"{f}\t " for k, f in enumerate(row)] for row in rows]
        return _text(spaced), spaced
    if name == "blank lines and rows of empty fields":
        lines = _text(rows).splitlines()
        lines[10:10] = ["", "  ", ",,,,,", " , ,,,,"]
        lines.insert(40, "")
        return "\n".join(lines) + "\n\n", rows
    if name == "quoted labels":
        quoted = [
            [f'"{f}"' if k < 3 and r % 3 == 0 else f for k, f in enumerate(row)] for r, row in enumerate(rows)
        ]
        return _text(quoted), quoted
    if name == "quoted label with a comma":
        quoted = [[*row[:1], '"arm, left"' if row[1] == "arm" else row[1], *row[2:]] for row in rows]
        truth = [[*row[:1], "arm, left" if row[1] == "arm" else row[1], *row[2:]] for row in rows]
        return _text(quoted), truth
    if name == "empty and nan coordinates":
        holes = [list(row) for row in rows]
        for r, row in enumerate(holes):
            row[3 + r % 3] = ("", "nan", "NaN", " ")[r % 4] if r % 5 == 0 else row[3 + r % 3]
        return _text(holes), holes
    if name == "utf-8 labels":
        accented = [
            [f"cas_é{row[0]}", "bras_gauche" if row[1] == "arm" else row[1], *row[2:]] for row in rows
        ]
        return _text(accented), accented
    if name == "a label longer than 64 bytes":
        long = [[*row[:1], "p" * 70 if row[1] == "u" else row[1], *row[2:]] for row in rows]
        return _text(long), long
    if name == "no line end at the end":
        return _text(rows)[:-1], rows
    if name == "columns in another order, extra columns":
        header = "z,mark,note,load_case,x,part,y"
        moved = [[z, mark, "n", case, x, part, y] for case, part, mark, x, y, z in rows]
        return _text(moved, header=header), rows
    if name == "load cases met again later":
        split = [row for row in rows if row[1] != "u"] + [row for row in rows if row[1] == "u"]
        return _text(split), split
    if name == "a sweep that changes its order":  # after several blocks of 4 KiB that keep to it
        rows = _records(40)
        later = rows[: 30 * 12] + sorted(rows[30 * 12 :], key=lambda row: (row[0], row[2], row[1]))
        return _text(later), later
    if name == "a sweep that loses a mark":
        rows = _records(40)
        return _text(rows[:-5] + rows[-4:]), rows[:-5] + rows[-4:]
    raise AssertionError(name)


VARIANTS = (
    "plain",
    "crlf",
    "bom",
    "spaces and tabs around fields",
    "blank lines and rows of empty fields",
    "quoted labels",
    "quoted label with a comma",
    "empty and nan coordinates",
    "utf-8 labels",
    "a label longer than 64 bytes",
    "no line end at the end",
    "columns in another order, extra columns",
    "load cases met again later",
    "a sweep that changes its order",
    "a sweep that loses a mark",
)


@pytest.mark.parametrize("block", [1 << 20, 4096], ids=["one block", "blocks of 4 KiB"])
@pytest.mark.parametrize("name", VARIANTS)
def test_the_vectorised_path_reads_what_the_checks_read(name, block, monkeypatch):
    monkeypatch.setattr(csv_io, "_BLOCK_BYTES", block)  # 4 KiB: about 90 rows a block
    text, rows = _variant(name)
    got = _read(text, monkeypatch, fast=True)
    _same(got, _read(text, monkeypatch, fast=False))
    _assert_truth(got, rows)


@pytest.mark.parametrize("name", ["plain", "crlf", "bom", "spaces and tabs around fields", "utf-8 labels"])
def test_these_files_take_the_vectorised_path(name, fast_used):
    # the comparison above is not between one path and itself: these go the vectorised way
    text, _ = _variant(name)
    read_measurement_csv(io.BytesIO(text if isinstance(text, bytes) else text.encode()), name="m.csv")
    assert fast_used and all(fast_used)


@pytest.mark.parametrize(
    ("field", "value", "message"),
    [
        (3, "1.5\x0b", "is not a number"),  # a vertical tab, which float() would strip
        (4, "\x0c2", "is not a number"),  # a form feed
        (5, "inf", "is not a number"),
        (5, "-nan", "is not a number"),
        (3, "1_000", "is not a number"),
        (4, "0x10", "is not a number"),
        (4, "1e400", "beyond"),
        (3, "2e6", "beyond"),
        (1, "", "empty part"),
        (2, "m\x7f", "invisible or control character"),
        (1, "ar\xa0m", "invisible or control character"),  # (str.strip would drop one around it)
        (0, "c\u200b1", "invisible or control character"),
    ],
)
def test_a_bad_field_in_a_vectorised_stretch_is_named_as_the_checks_name_it(
    field, value, message, monkeypatch
):
    rows = _records(12)
    rows[100] = [*rows[100][:field], value, *rows[100][field + 1 :]]
    text = _text(rows)
    got = _read(text, monkeypatch, fast=True)
    assert isinstance(got, str) and got.startswith("m.csv: line 102: ") and message in got, got
    _same(got, _read(text, monkeypatch, fast=False))


def _late_labels() -> list[list[str]]:
    """Rows of one stretch whose part and mark columns hold more than ``_SEED_ABOVE`` runs of equal
    fields (the columns whose first ``_SEED_RUNS`` runs name the labels the others are looked up
    among), with labels first met after those runs."""
    rows = _records(300)  # 3 600 rows: runs of one row in the mark column, of 3 in the part column
    rows[3000] = ["c250", "late_part_after_the_seed", "1", "1.5", "2", "3"]
    rows[3001] = ["c250", "arm", "late_mark", "-1", ".5", "7"]
    # knuckle_left's first 8 bytes, sorted before it:
    rows[3002] = ["c250", "knuckle_aft", "1", "8", "9", "10"]
    rows.insert(700, ["c_first_met_here", "arm", "1", "0", "0", "0"])
    return rows


def test_labels_first_met_after_those_a_stretch_is_seeded_with_read_as_the_checks_read(
    monkeypatch, fast_used
):
    rows = _late_labels()
    assert len(rows) // len(MARKS) > csv_io._SEED_ABOVE and 3 * csv_io._SEED_RUNS < 700
    text = _text(rows)
    got = _read(text, monkeypatch, fast=True)
    assert fast_used and all(fast_used)  # the vectorised way
    _assert_truth(got, rows)
    _same(got, _read(text, monkeypatch, fast=False))
    cases = list(dict.fromkeys(row[0] for row in rows))  # in order of first appearance
    assert list(got.load_cases) == cases and cases.index("c_first_met_here") == 59
    assert {"late_part_after_the_seed", "knuckle_aft"} < set(got.parts)
    assert "late_mark" in got.marks[got.parts.index("arm")]


@pytest.mark.parametrize("row", [10, 1000], ids=["among the seed runs", "after them"])
@pytest.mark.parametrize(
    ("field", "value"), [(0, "c\u200b1"), (1, "ar\xa0m"), (2, "m\x7f")], ids=["load_case", "part", "mark"]
)
def test_a_bad_label_in_a_seeded_stretch_is_named_as_the_checks_name_it(row, field, value, monkeypatch):
    rows = _late_labels()
    rows[row] = [*rows[row][:field], value, *rows[row][field + 1 :]]
    text = _text(rows)
    got = _read(text, monkeypatch, fast=True)
    assert isinstance(got, str) and got.startswith(f"m.csv: line {row + 2}: "), got
    assert "invisible or control character" in got, got
    _same(got, _read(text, monkeypatch, fast=False))


def test_the_parser_without_numpys_file_reader_reads_the_same(monkeypatch):
    text, rows = _variant("plain")
    got = _read(text, monkeypatch, fast=True)
    monkeypatch.setattr(csv_io, "_load_from_filelike", None)  # numpy.loadtxt on a StringIO instead
    _same(got, _read(text, monkeypatch, fast=True))
    _assert_truth(got, rows)


@pytest.mark.parametrize(
    "text",
    [
        "a,b,1.5,2,3\nc,d,-0.25,1e3,.5\n",
        "a,b, 1.5 ,\t2,3\t\n",
        "a,b,1.5,2,x\n",
        "a,b,1.5,2\n",
        "a,b,1.5,,3\n",
        "a,b,nan,-inf,3\n",
    ],
)
def test_the_parser_is_numpy_loadtxt(text):
    columns = [2, 3, 4]

    def loadtxt(parse):
        try:
            return parse()
        except ValueError:
            return "ValueError"

    ours = loadtxt(lambda: csv_io._loadtxt(text, columns))
    numpy = loadtxt(
        lambda: np.loadtxt(io.StringIO(text), delimiter=",", comments=None, usecols=columns, ndmin=2)
    )
    if isinstance(numpy, str):
        assert ours == numpy
    else:
        assert ours.shape == numpy.shape and np.array_equal(ours, numpy, equal_nan=True)


def test_many_new_load_cases_in_a_block_and_beyond_the_cache(monkeypatch):
    # 70 000 load cases of one row: more labels than the look-up cache keeps (65 536), most of
    # them new in their block, one met again after the cache was cleared
    rows = [[f"{case}", "arm", "1", f"{case}.5", "0", "-1"] for case in range(70_000)]
    rows.append(["3", "arm", "2", "1", "2", "3"])
    text = _text(rows)
    got = _read(text, monkeypatch, fast=True)
    _assert_truth(got, rows)
    assert got.load_cases[:3] == ("0", "1", "2") and len(got.load_cases) == 70_000


def test_a_row_with_a_field_too_many_beside_one_with_a_field_too_few_is_named(monkeypatch):
    # the stretch has as many commas as its rows need, but not one per row where it should be
    rows = _records(12)
    rows[100] = [*rows[100], "7"]
    rows[101] = rows[101][:-1]
    text = _text(rows)
    got = _read(text, monkeypatch, fast=True)
    assert isinstance(got, str) and got.startswith("m.csv: line 102: 7 fields, the header has 6"), got
    _same(got, _read(text, monkeypatch, fast=False))


@pytest.mark.parametrize("n", [1, 2, 7, 1000])
def test_the_readers_unique_is_numpys(n):
    values = np.random.default_rng(n).integers(0, 9, n).astype(np.int64) << 32
    ours = csv_io._unique(values)
    numpy = np.unique(values, return_index=True, return_inverse=True)
    for a, b in zip(ours, numpy, strict=True):
        assert np.array_equal(a, b.reshape(-1))


# ------------------------------------------------------------------ the decimal reader
needs_extended = pytest.mark.skipif(not csv_io._EXTENDED, reason="numpy's long double is not x87 extended")


def _fields(strings: list[str]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``strings`` as the fields of comma-separated text, as :func:`csv_io._decimal_numbers` takes them:
    the padded bytes and the start and stop of each field (shape (len // 3, 3))."""
    text = ",".join(strings).encode()
    data = np.frombuffer(bytes(8) + text + b"\n" + bytes(64), np.uint8)
    lengths = np.array([len(s.encode()) for s in strings])
    stops = np.cumsum(lengths + 1) - 1 + 8
    return data, (stops - lengths).reshape(-1, 3), stops.reshape(-1, 3)


def _plain_decimals(n: int, seed: int) -> list[str]:
    """``n`` decimals of every shape the decimal reader takes: signs, 0 to 6 digits before the point
    (so within 1 km), 0 to 16 after it and 19 in all, no point at all, the shortest repr of random doubles."""
    rng = np.random.default_rng(seed)
    out = []
    while len(out) < n:
        if rng.random() < 0.3:
            text = repr(float(rng.uniform(-1e6, 1e6) / 10.0 ** rng.integers(0, 4)))
            whole_digits, _, fraction_digits = text.lstrip("-").partition(".")
            if "e" in text or len(fraction_digits) > 16 or len(whole_digits + fraction_digits) > 19:
                continue
        else:
            whole = int(rng.integers(0, 7))
            fraction = min(int(rng.integers(0, 17)), 19 - whole)
            digits = "".join(rng.choice(list("0123456789"), whole + fraction))
            point = "." if fraction or rng.random() < 0.5 else ""
            text = str(rng.choice(["", "-", "+"])) + digits[:whole] + point + digits[whole:]
            if not whole + fraction:
                continue
        out.append(text)
    return out


def _halfway_decimals(n: int, seed: int) -> list[str]:
    """Decimals of 17 digits whose quotient in extended precision lies exactly halfway between two
    doubles and whose double is not what a second rounding of that quotient gives: the cases a
    reader that rounds twice gets wrong."""
    rng = np.random.default_rng(seed)
    out: list[str] = []
    while len(out) < n:
        mantissa = rng.integers(10**16, 10**17, 200_000).astype(np.uint64)
        fraction = rng.integers(11, 17, len(mantissa))
        quotient = mantissa.astype(np.longdouble) / (np.longdouble(10) ** fraction.astype(np.longdouble))
        halfway = (quotient.view("<u8")[::2] & np.uint64(0x7FF)) == np.uint64(0x400)
        for m, f, twice in zip(mantissa[halfway], fraction[halfway], quotient[halfway].astype(np.float64)):
            digits = str(int(m))
            text = digits[: 17 - f] + "." + digits[17 - f :]
            if float(text) != twice:
                out.append(text)
    return out[:n]


@needs_extended
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_the_decimal_reader_reads_as_float_does(seed):
    strings = _plain_decimals(30_000, seed)
    values = csv_io._decimal_numbers(*_fields(strings))
    assert values is not None and values.shape == (10_000, 3)
    want = np.array([float(s) for s in strings])
    assert np.array_equal(values.reshape(-1).view(np.uint64), want.view(np.uint64))  # -0.0 included


@needs_extended
def test_the_decimal_reader_reads_numbers_halfway_in_extended_precision_as_float_does():
    strings = _halfway_decimals(60, seed=3)
    assert len(strings) == 60
    values = csv_io._decimal_numbers(*_fields(strings))
    assert values is not None
    want = np.array([float(s) for s in strings])
    assert np.array_equal(values.reshape(-1).view(np.uint64), want.view(np.uint64))


@needs_extended
@pytest.mark.parametrize(
    "field",
    ["1e3", " 1.5", "1.5\t", "1.2.3", "--1", "1-2", "+-1", "nan", "", ".", "-", "-.", "1,5", "0x10", "1_0",
     "123456789.5", "1.12345678901234567", "1234.1234567890123456", "1000000.5", "-2e6", "\u0661.5", "1.5mm"],
)  # fmt: skip
def test_the_decimal_reader_leaves_any_other_field_to_the_parser(field):
    assert csv_io._decimal_numbers(*_fields(["1.5", "-2.25", field])) is None


@needs_extended
def test_a_file_of_halfway_numbers_reads_as_float_does(monkeypatch, fast_used):
    halfway = _halfway_decimals(30, seed=4) + _plain_decimals(3 * 12 * 12 - 30, seed=5)
    rows = [row[:3] + halfway[3 * r : 3 * r + 3] for r, row in enumerate(_records(12))]
    _assert_truth(_read(_text(rows), monkeypatch, fast=True), rows)
    assert fast_used and all(fast_used)
