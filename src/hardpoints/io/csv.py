"""The measurement as CSV, long format: one row per mark per load case.

::

    load_case,part,mark,x,y,z
    0,spindle,1,12.5,700.1,130.0

What is read
------------
- The file is UTF-8 text, with or without a byte-order mark, with ``\\n`` or ``\\r\\n`` line
  ends; the last line may lack its line end.
- The header is the first line that is not blank. Column names are compared after stripping
  white space and ignoring case (``Load_Case , X`` is fine); the columns may come in any order and
  extra columns are ignored. A name given twice is an error (which column would count?); unnamed
  columns (``x,y,z,,``: trailing commas) are extra columns. A header separated by ``;`` or tabs
  (European spreadsheets) is named as such.
- Every row has exactly as many fields as the header; blank lines and rows of empty fields
  (``,,,,,``, as spreadsheets write them) are skipped.
- Fields are separated by ``,``. A field may be quoted whole (RFC 4180): ``"spindle, left"``,
  ``""`` for a quote inside quotes, line breaks allowed inside quotes; spaces may come before the
  opening quote, spaces or tabs after the closing one. A ``"`` inside an unquoted field, a tab
  before an opening quote, or text after a closing quote, is an error.
- ``load_case``, ``part`` and ``mark`` are labels, compared as text after stripping surrounding
  white space: ``01`` and ``1`` are two labels, ``nan`` is a label like any other, UTF-8 labels
  are fine. An empty label, or one holding a control or invisible character (a line break, a tab,
  a no-break space U+00A0, a zero-width space, a byte-order mark), is an error: such labels
  look equal and are not.
- ``x``, ``y``, ``z`` are millimetres written as plain ASCII decimal numbers,
  ``[+-]digits[.digits][(e|E)[+-]digits]``, ``.5`` and ``5.`` included, with spaces or tabs
  around them if need be. An empty field, or ``nan`` in any case, is a coordinate that was not
  measured. Anything else is an error naming the line, the column and the value: a decimal comma
  (``12,5``, also quoted), ``inf``, ``1_000``, full-width digits, a no-break space, a unit
  (``12mm``), ``-nan``, a line break inside a quoted number. A coordinate beyond
  :data:`~hardpoints.measurement.MAX_COORDINATE_MM` (1 km; ``1e400`` included) is an error.
- One row per (load_case, part, mark): a second one is an error naming both lines.
- The rows may come in any order. Load cases keep the order in which they first appear (the
  order of a sweep as measured, which the result's per-load-case arrays and trajectories
  follow); parts, and the marks of each part, are put in natural order (:func:`label_order`:
  ``m2`` before ``m10``, case ignored), so that the order of the rows changes nothing, not a
  bit of the result, as long as the load cases first appear in the same order. Shuffled load
  cases change no joint either, to the bit, when the reference is the same (the identification
  computes over the load cases in an order of their coordinates, :func:`hardpoints.identify`);
  the reference is the first load case unless one is named.

What is refused as a whole file: a missing file, a directory, an unreadable file, an empty file
(or one of white space), a header without data rows, UTF-16 text, a ZIP archive (an ``.xlsx``
workbook renamed), gzip data; and labels that would make a dense array mostly empty (more than
16 slots per row given, beyond a million slots: the columns are not what the header says).

What is refused at a line, as soon as it is read (a binary file or a 1 GB line is not read to
its end): a NUL byte, a carriage return that does not end a line, bytes that are not UTF-8
(Latin-1, Windows-1252), a line or a field longer than 128 KiB, a quote never closed (named at
the line where it opened).

Every error is an :class:`~hardpoints.errors.InputError` naming the file and the line, saying
what is wrong and how to fix it. When a file holds several errors, the first line at fault is
named, except that a duplicated (load_case, part, mark) is looked for once every line is read.

How it is read
--------------
The file is streamed in blocks of 1 MiB. A stretch of complete rows without quotes, each with one
field per column, is read at numpy's pace (:meth:`_Table.fast`): the offsets of its fields from its
commas and line ends; each label as the bytes at its offset (one 8-byte integer for a label of up
to 8 bytes), looked up in a sorted array of the labels met so far, a new label checked and given
its index in order of first appearance; the coordinates, when each is ``[+-]digits[.digits]`` of
at most 19 digits within 1 km (what a CMM and :func:`repr` write), as words of 8 bytes turned into
integers by multiplications and divided by a power of ten in extended precision
(:func:`_decimal_numbers`: the value :func:`float` reads, to the bit); else by :func:`numpy.loadtxt`'s
parser (called as ``loadtxt`` calls it on a file it opens, :func:`_loadtxt`) when the stretch is
printable ASCII and every coordinate is finite (on such text it reads a number as :func:`float`
does), else by :func:`float` on fields whose bytes are those of plain numbers. A
stretch that needs more (a blank row, an empty or unprintable label, an empty, ``nan``, infinite
or far coordinate, anything not a plain number) is read by the checks below, column by column:
the bytes of each column checked in one pass and converted with one :func:`numpy.fromiter`, every
error named at its line; so is a quoted stretch (through :mod:`csv` unless its quotes can simply
be dropped). The file's text is never held whole. Each row leaves its three float64 coordinates,
and, unless the rows repeat the first load case's parts and marks (a sweep written load case by
load case: a stretch that keeps to them is recognised from its label indices alone), its three
int32 label indices; lines are kept by runs of rows. When every load case
has its parts and marks in the same order, the coordinates become the points in place (reordered
within each load case to the natural order), which :class:`~hardpoints.measurement.Measurement`
takes without a copy; otherwise they are scattered into a dense array.
"""

from __future__ import annotations

import bisect
import csv
import io
import itertools
import os
import re
from pathlib import Path
from typing import BinaryIO, NoReturn, TextIO, cast

import numpy as np

try:  # numpy.loadtxt's parser, as it reads a file (numpy 2; not public): see _loadtxt
    from numpy._core._multiarray_umath import _load_from_filelike  # type: ignore[import-not-found]
except ImportError:  # pragma: no cover - numpy 1
    _load_from_filelike = None

from ..errors import InputError, MeasurementError
from ..measurement import MAX_COORDINATE_MM, Measurement, OwnedPoints
from ._atomic import atomic_write_text

__all__ = ["read_measurement_csv", "write_measurement_csv", "measurement_csv_text", "label_order", "COLUMNS"]

COLUMNS = ("load_case", "part", "mark", "x", "y", "z")

#: The longest row accepted, in bytes (the field limit of Python's csv module).
MAX_ROW_BYTES = 128 * 1024
#: Bytes read at a time.
_BLOCK_BYTES = 1 << 20
#: Below this many lines a quote-free stretch is split in Python rather than with numpy.
_FEW_LINES = 48
#: The dense points array may hold at most this many times more slots than rows (plus a margin).
_MAX_SLOTS_PER_ROW = 16
_SLOT_MARGIN = 1 << 20

_NUMBER = re.compile(
    rb"[ \t]*(?:[+-]?(?:[0-9]+(?:\.[0-9]*)?|\.[0-9]+)(?:[eE][+-]?[0-9]+)?|[nN][aA][nN])?[ \t]*"
)
_NUMBER_BYTES = b"0123456789+-.eEnNaA \t\0"
#: Up to this many labels in a column, :meth:`_Table.fast` looks them up in a sorted array.
_SORTED_LABELS = 4096
#: A column's first stretch of more than ``_SEED_ABOVE`` runs of equal fields names its first labels from
#: its first ``_SEED_RUNS`` runs, in Python, then looks the others up among them (:func:`_plain_labels`),
#: not one by one in a dictionary.
_SEED_RUNS = 64
_SEED_ABOVE = 1024
#: The mask of the first n bytes of a little-endian uint64, n = 0 ... 8.
_FIRST_BYTES = np.array([(1 << (8 * n)) - 1 for n in range(9)], "<u8")
_IS_NUMBER_BYTE = np.zeros(256, bool)
_IS_NUMBER_BYTE[list(_NUMBER_BYTES)] = True
_QUOTED = re.compile(rb' *"([^"]*+(?:""[^"]*+)*+)"[ \t]*([,\n])|([^",\n]*)([,\n])')
_QUOTED_CONTENT = re.compile(rb'[^"]*+(?:""[^"]*+)*+')
_FIELD = rb'(?> *"[^"]*+(?:""[^"]*+)*+"[ \t]*|[^",\n]*)'
#: Records whose quotes are well placed: a field is quoted whole (spaces before the opening quote,
#: spaces or tabs after the closing one) or holds no quote.
_RECORDS = re.compile(rb"(?>" + _FIELD + rb"(?>," + _FIELD + rb")*\n)*+")
_OPENING = re.compile(rb' *"')
_UNQUOTED = re.compile(rb'[^",\n]*')
_DECIMAL_COMMA = re.compile(rb"[0-9],[0-9]")
_NUL_MESSAGE = (
    "the file holds a NUL byte: it is binary (or UTF-16) data, not CSV text; "
    "save it as 'CSV UTF-8 (comma delimited)'"
)
_CR_MESSAGE = (
    "a carriage return (\\r) that does not end a line (old Mac line ends?); lines must end with \\n or \\r\\n"
)
_SIGNATURES = (
    (b"\xff\xfe", "is UTF-16 text (Excel's 'Unicode Text'?); save it as 'CSV UTF-8 (comma delimited)'"),
    (b"\xfe\xff", "is UTF-16 text; save it as 'CSV UTF-8 (comma delimited)'"),
    (
        b"PK\x03\x04",
        "is a ZIP archive (an .xlsx workbook renamed .csv?), not CSV text; in the spreadsheet, "
        "save as 'CSV UTF-8 (comma delimited)'",
    ),
    (b"\x1f\x8b", "is gzip-compressed; decompress it first (gunzip)"),
)


def read_measurement_csv(
    path: str | os.PathLike[str] | BinaryIO | TextIO,
    *,
    reference: str | None = None,
    name: str | None = None,
) -> Measurement:
    """Read a measurement CSV file (see the module documentation for what is accepted).

    Parameters
    ----------
    path : path-like or readable stream
        The CSV file: a header naming ``load_case,part,mark,x,y,z`` (any order, extra columns
        ignored), then one row per mark per load case, coordinates in mm. Or an open stream
        (standard input): binary (``sys.stdin.buffer``), read as a file is, or text (its own
        decoding and line-end translation apply), read to its end and not closed.
    reference : str, optional
        Reference load case label; default (None or ``""``): the first load case of the file.
    name : str, optional
        How messages and :attr:`Measurement.source` name a stream (``"<stdin>"``); default: its
        ``name`` if it is text, else ``"<stream>"``. Not given with a path.

    Returns
    -------
    Measurement
        ``points`` of shape (L, P, M, 3) in mm, NaN where a mark was not measured; load cases in
        the order in which they first appear, parts and the marks of each part in natural order
        (:func:`label_order`).

    Raises
    ------
    InputError
        A missing, unreadable or empty file, a malformed header or row, a coordinate that is not a
        plain decimal number or lies beyond 1 km, a duplicated (load_case, part, mark), an unknown
        reference: the message names the file (or the stream) and the line and says how to fix it.
    """
    if hasattr(path, "read"):
        stream = cast("BinaryIO | TextIO", path)
        table = _Table(name if name is not None else _stream_name(stream))
        table.read(_as_binary(stream))
        return table.measurement(reference)
    if name is not None:
        raise TypeError("read_measurement_csv: name is for a stream; a file is named by its path")
    path = Path(cast("str | os.PathLike[str]", path))
    table = _Table(str(path))
    with _open(path) as handle:
        table.read(handle)
    return table.measurement(reference)


def measurement_csv_text(measurement: Measurement) -> str:
    """The CSV text of ``measurement``, as :func:`write_measurement_csv` writes it.

    Parameters
    ----------
    measurement : Measurement
        ``points`` of shape (L, P, M, 3), mm.

    Returns
    -------
    str
        A header ``load_case,part,mark,x,y,z`` then one row per mark of every part in every load
        case, the reference load case first, then the others in order; coordinates in mm at full
        precision (``repr``), an empty field for a coordinate that is NaN. Reading the text back
        gives the same labels, the same reference and bit-identical points.

    Raises
    ------
    MeasurementError
        A label that would not read back as itself: empty, with surrounding white space or an
        invisible character.
    """
    cases = [_label_cell(c, "load case") for c in measurement.load_cases]
    parts = [_label_cell(p, "part") for p in measurement.parts]
    marks = [
        [_label_cell(m, f"mark of part {p!r}") for m in ms]
        for p, ms in zip(measurement.parts, measurement.marks)
    ]
    ref = measurement.reference_index
    out = [",".join(COLUMNS) + "\n"]
    for l in [ref, *(k for k in range(len(cases)) if k != ref)]:
        case = cases[l]
        coordinates = measurement.points[l].tolist()
        for part, part_marks, part_points in zip(parts, marks, coordinates):
            out.extend(
                f"{case},{part},{mark},{_cell(x)},{_cell(y)},{_cell(z)}\n"
                for mark, (x, y, z) in zip(part_marks, part_points)
            )
    return "".join(out)


def write_measurement_csv(measurement: Measurement, path: str | os.PathLike[str]) -> None:
    """Write ``measurement`` as CSV (mm, full float precision), completely or not at all.

    The text is :func:`measurement_csv_text`: the reference load case first, so the file reads
    back with the same reference; a mark not measured is a row with empty coordinates.
    """
    atomic_write_text(path, measurement_csv_text(measurement))


# ---------------------------------------------------------------------------------- writing
def _cell(value: float) -> str:
    return "" if value != value else repr(value)


def _label_cell(label: str, what: str) -> str:
    if not label or label != label.strip() or not label.isprintable():
        raise MeasurementError(
            f"{what} {label!r} cannot be written to CSV: it would not read back the same (labels are "
            "stripped of surrounding white space and must be non-empty and printable); rename it"
        )
    if "," in label or '"' in label:
        return '"' + label.replace('"', '""') + '"'
    return label


# ---------------------------------------------------------------------------------- reading
def _stream_name(stream: BinaryIO | TextIO) -> str:
    name = getattr(stream, "name", None)
    return name if isinstance(name, str) and name else "<stream>"


class _EncodedText:
    """A text stream read as the UTF-8 bytes of its text, for :meth:`_Table.read`."""

    def __init__(self, stream: TextIO) -> None:
        self.stream = stream

    def read(self, size: int) -> bytes:
        return self.stream.read(size).encode("utf-8", "surrogateescape")

    def fileno(self) -> int:
        raise OSError("a text stream: its size in bytes is not known")


def _as_binary(stream: BinaryIO | TextIO) -> BinaryIO:
    """``stream`` as a source of bytes: itself if binary, its text encoded as UTF-8 if text."""
    if isinstance(stream.read(0), str):
        return cast(BinaryIO, _EncodedText(cast(TextIO, stream)))
    return cast(BinaryIO, stream)


def _open(path: Path) -> BinaryIO:
    try:
        return open(path, "rb")
    except FileNotFoundError:
        raise InputError(f"{path}: measurement file not found") from None
    except IsADirectoryError:
        raise InputError(f"{path}: is a directory, not a measurement file; give one .csv file") from None
    except OSError as error:
        raise InputError(f"{path}: cannot read the measurement file ({error.strerror or error})") from None


def _shown(raw: bytes, limit: int = 40) -> str:
    """``raw`` as it is shown in a message: decoded, stripped, quoted, at most ``limit`` characters."""
    text = raw.decode("utf-8", "backslashreplace").strip(" \t")
    return repr(text) if len(text) <= limit else repr(text[:limit]) + f"... ({len(text)} characters)"


class _Incomplete(Exception):
    """A quoted field runs past the bytes read so far; ``at`` is its opening quote."""

    def __init__(self, at: int) -> None:
        self.at = at


class _Table:
    """The reader's state: the header, the labels met so far (label -> index, in order of first
    appearance), the rows read as compact arrays (:class:`_Store`), and the fields of the rows of
    the current block, waiting to be turned into arrays by :meth:`flush`.
    """

    def __init__(self, path: str) -> None:
        self.path = path  # how messages name the file (or the stream)
        self.width = 0  # fields per row; 0 until the header is read
        self.columns: list[int] = []  # field index of each of COLUMNS
        self.header: list[str] = []
        self.header_line = 1
        self.cases: dict[str, int] = {}
        self.parts: dict[str, int] = {}
        self.marks: list[dict[str, int]] = []  # per part: mark label -> index
        self.mark_labels: dict[str, int] = {}  # every mark label -> global id
        self.mark_names: list[str] = []
        self.raw: tuple[dict[bytes, int], dict[bytes, int], dict[bytes, int]] = ({}, {}, {})
        self.pairs: dict[int, int] = {}  # part index << 32 | mark label id -> mark index
        self.vocabularies = (_Vocabulary(), _Vocabulary(), _Vocabulary())
        self.store = _Store()
        self.n_rows = 0
        self.size = 0  # bytes in the file, 0 if unknown
        self.done = 0  # bytes read so far
        # the rows of the block being read
        self.fields: list[bytes] = []
        self.lines: list[np.ndarray] = []
        self.line_list: list[int] = []
        self.scratch = np.zeros(0, bool)  # for :meth:`equal`

    # ------------------------------------------------------------------ errors
    def fail(self, line: int, message: str) -> NoReturn:
        """Raise ``path: line N: message``, after any error on an earlier line of this block."""
        self.flush()
        raise InputError(f"{self.path}: line {line}: {message}")

    # ------------------------------------------------------------------ the file, block by block
    def read(self, handle: BinaryIO) -> None:
        """Read every row of the open file ``handle``."""
        try:
            self.size = os.fstat(handle.fileno()).st_size
        except (OSError, ValueError, AttributeError):
            self.size = 0
        buffer = b""
        line = 1  # the line at which ``buffer`` starts
        first = True
        while True:
            try:
                chunk = handle.read(_BLOCK_BYTES)
            except (OSError, UnicodeDecodeError) as error:  # the second: a text stream's own decoding
                reason = error.strerror if isinstance(error, OSError) and error.strerror else error
                raise InputError(f"{self.path}: cannot read the measurement file ({reason})") from None
            if first:
                chunk = self.start(chunk)
                first = False
            eof = not chunk
            self.done += len(chunk)
            buffer += chunk
            if eof and buffer and not buffer.endswith(b"\n"):
                buffer += b"\n"
            end = buffer.rfind(b"\n") + 1
            if end:
                buffer, end = self.clean(buffer, end, line)
                used, line = self.take(buffer, end, line)
                buffer = buffer[used:]
            if len(buffer) > MAX_ROW_BYTES or (eof and buffer):
                self.unfinished(buffer, line, eof)
            if eof:
                break
        self.flush()
        if not self.width:
            raise InputError(
                f"{self.path}: the file is empty; expected a header {','.join(COLUMNS)} and one row per mark"
            )
        if not self.n_rows:
            raise InputError(f"{self.path}: no data row after the header (line {self.header_line})")

    def start(self, chunk: bytes) -> bytes:
        """The first bytes of the file: drop a UTF-8 byte-order mark, recognise what is not CSV."""
        for signature, what in _SIGNATURES:
            if chunk.startswith(signature):
                raise InputError(f"{self.path}: {what}")
        return chunk.removeprefix(b"\xef\xbb\xbf")

    def clean(self, buffer: bytes, end: int, line: int) -> tuple[bytes, int]:
        """Check the complete lines ``buffer[:end]`` byte by byte; ``\\r\\n`` becomes ``\\n``.

        A NUL byte, a carriage return alone or bytes that are not UTF-8 raise, after the rows before
        them (which may hold an earlier error).
        """
        if buffer.find(b"\r", 0, end) >= 0:
            piece = buffer[:end].replace(b"\r\n", b"\n")
            buffer, end = piece + buffer[end:], len(piece)
        problems = []
        nul, cr = buffer.find(b"\0", 0, end), buffer.find(b"\r", 0, end)
        if nul >= 0:
            problems.append((nul, _NUL_MESSAGE))
        if cr >= 0:
            problems.append((cr, _CR_MESSAGE))
        if not buffer.isascii() and not (piece := buffer[:end]).isascii():  # (no copy of an ASCII block)
            try:
                piece.decode("utf-8")
            except UnicodeDecodeError as error:
                start = piece.rfind(b"\n", 0, error.start) + 1
                problems.append(
                    (
                        error.start,
                        f"byte 0x{piece[error.start]:02x} (byte {error.start - start + 1} of the line) is "
                        "not UTF-8 (Latin-1 or Windows-1252 text?); save the file as 'CSV UTF-8'",
                    )
                )
        if problems:
            at, message = min(problems)
            self.take(buffer, buffer.rfind(b"\n", 0, at) + 1, line)
            self.fail(line + buffer.count(b"\n", 0, at), message)
        return buffer, end

    def unfinished(self, buffer: bytes, line: int, eof: bool) -> NoReturn:
        """``buffer`` holds the start of a row and no line end: too long, or an unclosed quote."""
        head = buffer[: MAX_ROW_BYTES + 1]
        if b"\0" in head:
            self.fail(line + head.count(b"\n", 0, head.index(b"\0")), _NUL_MESSAGE)
        if b"\r" in head.replace(b"\r\n", b"\n"):
            self.fail(line, _CR_MESSAGE)
        try:
            _record(buffer, 0, len(buffer))
        except _Incomplete as open_quote:
            if open_quote.at >= 0:
                opened = line + buffer.count(b"\n", 0, open_quote.at)
                if eof:
                    self.fail(opened, 'a quote (") opened here is never closed; close it or remove it')
                self.fail(
                    opened,
                    f'a quote (") opened here is not closed within {MAX_ROW_BYTES // 1024} KiB (a field '
                    "that long is refused); close the quote or remove it",
                )
        except _Malformed as error:
            self.fail(line + buffer.count(b"\n", 0, error.at), error.message)
        self.fail(line, self.long_message())

    def long_message(self) -> str:
        return (
            f"a row longer than {MAX_ROW_BYTES // 1024} KiB; a row holds one mark "
            f"({','.join(COLUMNS)}): is this a measurement file?"
        )

    def take(self, buffer: bytes, end: int, line: int) -> tuple[int, int]:
        """Read the rows in ``buffer[:end]`` (complete lines); return where it stopped and its line.

        It stops early only at a row whose quoted field goes on past ``end``.
        """
        pos = 0
        if not self.width:
            while pos < end:
                stop = buffer.index(b"\n", pos)
                if buffer[pos:stop].strip(b" \t"):
                    break
                pos, line = stop + 1, line + 1
            if pos == end:
                return pos, line
            try:
                fields, stop = _record(buffer, pos, end)
            except _Incomplete:
                return pos, line
            except _Malformed as error:
                self.separators(buffer[pos : buffer.index(b"\n", pos)], line)
                self.fail(line + buffer.count(b"\n", pos, error.at), error.message)
            if stop - pos > MAX_ROW_BYTES:
                self.fail(line, self.long_message())
            self.read_header(fields, buffer[pos:stop], line)
            line += buffer.count(b"\n", pos, stop)
            pos = stop
        while pos < end:
            quote = buffer.find(b'"', pos, end)
            if quote < 0:
                line = self.plain(buffer, pos, end, line)
                pos = end
                break
            start = buffer.rfind(b"\n", pos, quote) + 1
            if start > pos:
                line = self.plain(buffer, pos, start, line)
                pos = start
            stop = _match_end(_RECORDS, buffer, pos, end)
            if stop > pos:
                line = self.quoted(buffer[pos:stop], line)
                pos = stop
                continue
            try:  # the record at pos is malformed or goes on past end: say which
                _record(buffer, pos, end)
            except _Incomplete:
                break
            except _Malformed as error:
                self.fail(line + buffer.count(b"\n", pos, error.at), error.message)
            raise AssertionError("a record that _RECORDS refuses and _record accepts")  # pragma: no cover
        if len(self.fields) > 1 << 18:
            self.flush()
        return pos, line

    # ------------------------------------------------------------------ header and rows
    def read_header(self, fields: list[bytes], text: bytes, line: int) -> None:
        names = [f.decode("utf-8").strip().lower() for f in fields]
        missing = [c for c in COLUMNS if c not in names]
        if missing:
            self.separators(text, line)
            found = ",".join(names)
            self.fail(
                line,
                f"header lacks column {missing[0]!r}; the first line must be a header naming "
                f"{','.join(COLUMNS)} (found {found[:200]!a})",
            )
        seen: set[str] = set()
        for name in names:
            if name and name in seen:
                self.fail(
                    line,
                    f"the header names column {name!r} twice; keep one column of each name "
                    "(names are compared ignoring case and surrounding spaces)",
                )
            seen.add(name)
        self.header, self.header_line = names, line
        self.width = len(names)
        self.columns = [names.index(c) for c in COLUMNS]

    def separators(self, text: bytes, line: int) -> None:
        """Raise if the header ``text`` names every column when split at ';' or tabs."""
        for separator, name in ((b";", "';'"), (b"\t", "tabs")):
            names = [n.strip(b' \t"').lower() for n in text.rstrip(b"\n").split(separator)]
            if all(c.encode() in names for c in COLUMNS):
                self.fail(
                    line,
                    f"the columns are separated by {name}, not commas (found {_shown(text.rstrip(), 60)}); "
                    "hardpoints reads comma-separated values with '.' decimals: save the file as CSV "
                    "with ',' between fields",
                )

    def plain(self, buffer: bytes, start: int, stop: int, line: int) -> int:
        """Read the complete lines ``buffer[start:stop]``, which hold no quote; return the next line."""
        n, size = self.width, stop - start
        if size < _FEW_LINES * 128 and buffer.count(b"\n", start, stop) < _FEW_LINES:
            return self.few(buffer[start:stop], line)
        padded = _padded(buffer, start, stop)
        data = padded[8 : 8 + size]
        ends = np.flatnonzero(self.equal(data, 10))
        n_lines = len(ends)
        if n_lines < _FEW_LINES:
            return self.few(buffer[start:stop], line)
        commas = np.flatnonzero(self.equal(data, 44))
        lengths = np.diff(ends, prepend=-1) - 1
        if len(commas) == (n - 1) * n_lines:  # as many commas as a field per column needs: where?
            grid = commas.reshape(n_lines, n - 1)
            counted = bool((grid[:, -1] < ends).all() and (grid[1:, 0] > ends[:-1]).all())
        else:
            counted = False
        if counted:  # each line holds its n - 1 commas
            counts = np.full(n_lines, n - 1)
        else:
            counts = np.diff(np.searchsorted(commas, ends), prepend=0)
        odd = np.flatnonzero((counts != n - 1) | (lengths > MAX_ROW_BYTES))
        if not odd.size and self.fast(padded, ends, commas, line):
            return line + n_lines
        text = buffer[start:stop]
        keep = None
        if odd.size:
            keep = np.ones(n_lines, bool)
            for k in odd.tolist():
                first = int(ends[k - 1]) + 1 if k else 0
                row = text[first : int(ends[k])]
                if len(row) > MAX_ROW_BYTES or row.strip(b" \t,"):
                    self.plain(text, 0, first, line)
                    self.fail(
                        line + k,
                        self.long_message()
                        if len(row) > MAX_ROW_BYTES
                        else self.count_message(row, int(counts[k]) + 1),
                    )
                keep[k] = False
            runs, previous = [], 0
            for k in np.flatnonzero(~keep).tolist():
                runs.append(text[previous : int(ends[k - 1]) + 1 if k else 0])
                previous = int(ends[k]) + 1
            runs.append(text[previous:])
            text = b"".join(runs)
        fields = text.replace(b"\n", b",").split(b",")
        fields.pop()
        self.fields += fields
        self.add_lines(np.arange(line, line + n_lines) if keep is None else line + np.flatnonzero(keep))
        return line + n_lines

    def few(self, text: bytes, line: int) -> int:
        """Read the complete lines ``text`` (a few, without quotes) in Python; return the next line."""
        n = self.width
        rows = text[:-1].split(b"\n")
        for k, row in enumerate(rows):
            fields = row.split(b",")
            if not row.strip(b" \t,"):
                continue
            if len(row) > MAX_ROW_BYTES:
                self.fail(line + k, self.long_message())
            if len(fields) != n:
                self.fail(line + k, self.count_message(row, len(fields)))
            self.fields += fields
            self.line_list.append(line + k)
        return line + len(rows)

    def fast(self, padded: np.ndarray, ends: np.ndarray, commas: np.ndarray, line: int) -> bool:
        """Store the rows of a quote-free stretch at numpy's pace, or store nothing and return False.

        ``padded`` (uint8, :func:`_padded`) holds complete lines, each with one field per column,
        after 8 NUL bytes and before 64: ``ends`` (shape (k,)) are the offsets of their line ends,
        ``commas`` (shape (k * (width - 1),)) of their commas (both from the first line's start);
        ``line`` is the line of the first. False (the rows then go through :meth:`flush`, which
        names what is wrong) for any row that needs more than a plain reading: an empty label or one
        that is not printable (a blank row included), a label longer than 64 bytes, a coordinate
        that is not a plain number or ``nan``, blank, or beyond 1 km. A new label gets its index
        here, in the order of first appearance, as :meth:`flush` gives it.
        """
        self.flush()  # the rows before these come first, and so do their labels
        n, k = self.width, len(ends)
        stops = np.empty((k, n), np.int32)  # the offset of the separator after each field
        stops[:, :-1] = commas.reshape(k, n - 1)
        stops[:, -1] = ends
        starts = np.empty_like(stops)
        starts.reshape(-1)[0] = 0
        starts.reshape(-1)[1:] = stops.reshape(-1)[:-1] + 1
        c_case, c_part, c_mark, *c_xyz = self.columns
        ids = []
        for column, vocabulary, labels in zip(
            (c_case, c_part, c_mark), self.vocabularies, (self.cases, self.parts, self.mark_labels)
        ):
            found = _plain_labels(padded[8:], starts[:, column], stops[:, column], vocabulary, labels)
            if found is None:
                return False
            ids.append(found)
        xyz = _decimal_numbers(padded, starts[:, c_xyz] + 8, stops[:, c_xyz] + 8, self.equal(padded, 46))
        if xyz is None:
            data = padded[8:-64]
            xyz = _parsed_numbers(data.tobytes(), data, k, c_xyz)
        if xyz is None:
            xyz = _plain_numbers(data, starts[:, c_xyz], stops[:, c_xyz])
            if xyz is None:
                return False
        self.store_rows(ids[0], ids[1], ids[2], xyz, line)
        return True

    def equal(self, data: np.ndarray, byte: int) -> np.ndarray:
        """``data == byte`` (bool, the shape of ``data``, uint8 (n,)), in a buffer kept for the next block."""
        if len(self.scratch) < len(data):
            self.scratch = np.empty(len(data) + MAX_ROW_BYTES, bool)
        return np.equal(data, byte, out=self.scratch[: len(data)])

    def add_lines(self, lines: np.ndarray) -> None:
        if self.line_list:
            self.lines.append(np.array(self.line_list, np.int64))
            self.line_list = []
        self.lines.append(lines)

    def quoted(self, text: bytes, line: int) -> int:
        """Read the records ``text``, well-formed as :data:`_RECORDS` says; return the next line."""
        data = np.frombuffer(text, np.uint8)
        quotes, separators = np.flatnonzero(data == 34), np.flatnonzero((data == 10) | (data == 44))
        if not (np.searchsorted(quotes, separators) % 2).any() and not (np.diff(quotes)[1::2] == 1).any():
            # no separator inside quotes, no "" inside a quoted field (as in "a""b"): the quotes can go
            return self.plain(text.replace(b'"', b""), 0, len(text) - len(quotes), line)
        n, n_lines = self.width, text.count(b"\n")
        source = text.decode("utf-8")
        try:
            rows, failed = list(csv.reader(io.StringIO(source), skipinitialspace=True)), False
        except csv.Error:
            rows, failed = [], True
        if failed or len(rows) != n_lines:  # a record across lines: find where each one starts
            rows, starts, failed = _csv_rows(source, line)
        else:
            starts = list(range(line, line + n_lines))
        problems = []  # (row, message): the first goes
        if failed:  # a field beyond csv.field_size_limit(), 128 KiB
            problems.append((len(rows), self.long_message()))
        lengths = np.diff(np.flatnonzero(data == 10), prepend=-1) - 1
        if lengths.max() > MAX_ROW_BYTES:
            at = line + int(np.argmax(lengths > MAX_ROW_BYTES))
            problems.append((bisect.bisect_right(starts, at) - 1, self.long_message()))
        if set(map(len, rows)) != {n}:
            for k, row in enumerate(rows):
                if len(row) != n and any(f.strip(" \t") for f in row):
                    stop = starts[k + 1] - line if k + 1 < len(starts) else n_lines
                    record = b"\n".join(text.split(b"\n")[starts[k] - line : stop])
                    problems.append((k, self.count_message(record, len(row))))
                    break
        if problems:
            k, message = min(problems)
            self.add_rows(rows[:k], starts[:k])
            self.fail(starts[k], message)
        self.add_rows(rows, starts)
        return line + n_lines

    def add_rows(self, rows: list[list[str]], starts: list[int]) -> None:
        """Add the rows of :meth:`quoted` that have a field per column (the others are blank)."""
        if set(map(len, rows)) != {self.width}:
            keep = [k for k, row in enumerate(rows) if len(row) == self.width]
            rows, starts = [rows[k] for k in keep], [starts[k] for k in keep]
        if rows:
            # one encode for every field: no field holds a NUL (the file has none)
            self.fields += "\0".join(itertools.chain.from_iterable(rows)).encode("utf-8").split(b"\0")
            self.add_lines(np.array(starts, np.int64))

    def count_message(self, row: bytes, count: int) -> str:
        message = f"{count} fields, the header has {self.width}"
        if count > self.width and _DECIMAL_COMMA.search(row):
            return message + (
                "; a decimal comma (12,5)? The decimal separator must be '.' (12.5); a label holding a "
                'comma must be quoted ("a,b")'
            )
        for separator, name in ((b";", "';'"), (b"\t", "tabs")):
            if count < self.width and separator in row:
                return message + (
                    f"; the fields are separated by {name}, but hardpoints reads comma-separated values "
                    "with '.' decimals"
                )
        return message + "; every row needs one field per column of the header"

    # ------------------------------------------------------------------ rows to arrays
    def flush(self) -> None:
        """Turn the rows of the block into indices and coordinates (or raise the first error)."""
        if not self.fields:
            return
        fields, self.fields = self.fields, []
        self.add_lines(np.zeros(0, np.int64))
        lines = np.concatenate(self.lines)
        self.lines = []
        n = self.width
        c_case, c_part, c_mark, *c_xyz = self.columns
        case_col = fields[c_case::n]
        if any(not value.strip(b" \t") for value in dict.fromkeys(case_col)):
            # rows of empty fields (",,,,,") are skipped like blank lines
            blank = [
                r
                for r, value in enumerate(case_col)
                if not value.strip(b" \t") and not any(f.strip(b" \t") for f in fields[r * n : (r + 1) * n])
            ]
            if blank:
                keep = np.ones(len(lines), bool)
                keep[blank] = False
                fields = [f for r in np.flatnonzero(keep).tolist() for f in fields[r * n : (r + 1) * n]]
                lines = lines[keep]
                case_col = fields[c_case::n]
        k = len(lines)
        if not k:
            return
        errors: list[tuple[int, int, str]] = []
        part_col, mark_col = fields[c_part::n], fields[c_mark::n]

        cases = self.labels(case_col, self.raw[0], self.cases, "load_case", errors)
        parts = self.labels(part_col, self.raw[1], self.parts, "part", errors)
        mark_ids = self.labels(mark_col, self.raw[2], self.mark_labels, "mark", errors)
        xyz = np.empty((k, 3))
        for axis, (name, column) in enumerate(zip("xyz", c_xyz)):
            values = self.numbers(fields[column::n], name, errors)
            if values is not None:
                xyz[:, axis] = values
        if errors:
            row, _, message = min(errors)
            row_fields = fields[row * n : (row + 1) * n]
            if [f.decode("utf-8", "replace").strip().lower() for f in row_fields] == self.header:
                message = "the header is repeated here (two files pasted together?); keep one header line"
            raise InputError(f"{self.path}: line {lines[row]}: {message}")
        assert cases is not None and parts is not None and mark_ids is not None
        self.store_rows(cases, parts, mark_ids, xyz, lines)

    def store_rows(
        self,
        cases: np.ndarray,
        parts: np.ndarray,
        mark_ids: np.ndarray,
        xyz: np.ndarray,
        lines: int | np.ndarray,
    ) -> None:
        """Store ``k`` checked rows: label indices (int32, (k,); ``mark_ids`` over every mark label),
        coordinates (float64, (k, 3), mm), the line of the first row (consecutive lines) or of each."""
        k = len(cases)
        store = self.store
        marks = store.pattern_marks_of(cases, parts, mark_ids)
        kept = marks is not None
        if marks is None:
            marks = self.mark_indices(parts, mark_ids)
        if not store.capacity and self.size:
            # room for the whole file at the rate of this first block: one allocation, no copy
            store.reserve(int(k * self.size / max(self.done, 1) * 1.05) + 1024)
        store.append(cases, parts, marks, xyz, lines, mark_ids, kept=kept)
        self.n_rows += k

    def mark_indices(self, parts: np.ndarray, mark_ids: np.ndarray) -> np.ndarray:
        """The index of each row's mark among its part's marks (int32, (k,)), new marks added in order;
        ``parts`` and ``mark_ids`` (over every mark label) as :meth:`store_rows` takes them."""
        while len(self.marks) < len(self.parts):
            self.marks.append({})
        if len(self.mark_names) < len(self.mark_labels):
            self.mark_names += list(self.mark_labels)[len(self.mark_names) :]
        pair = (parts.astype(np.int64) << 32) | mark_ids
        unique, first, inverse = _unique(pair)
        for key in unique[np.argsort(first)].tolist():
            if key not in self.pairs:
                part_marks = self.marks[key >> 32]
                self.pairs[key] = part_marks.setdefault(self.mark_names[key & 0xFFFFFFFF], len(part_marks))
        lookup = np.array([self.pairs[key] for key in unique.tolist()], np.int32)
        return lookup[inverse.reshape(-1)]

    def labels(
        self,
        column: list[bytes],
        raw: dict[bytes, int],
        labels: dict[str, int],
        name: str,
        errors: list[tuple[int, int, str]],
    ) -> np.ndarray | None:
        """Indices (int32, shape (k,)) of the labels of ``column``, adding new labels in order.

        ``raw`` caches field bytes -> index; ``labels`` maps each label (stripped text) to its index.
        """
        if len(raw) > 1 << 16:
            raw.clear()  # load cases come and go: keep the cache small
        for value in dict.fromkeys(column):
            if value in raw:
                continue
            label = value.decode("utf-8").strip()
            if not label:
                message = f"empty {name}; every row needs a load_case, part and mark"
                errors.append((column.index(value), len(errors), message))
                return None
            if not label.isprintable():
                bad = next(c for c in label if not c.isprintable())
                message = (
                    f"the {name} label {label!a} holds an invisible or control character "
                    f"(U+{ord(bad):04X}); labels must be printable text"
                )
                errors.append((column.index(value), len(errors), message))
                return None
            raw[value] = labels.setdefault(label, len(labels))
        return np.fromiter(map(raw.__getitem__, column), np.int32, len(column))

    def numbers(
        self, column: list[bytes], name: str, errors: list[tuple[int, int, str]]
    ) -> np.ndarray | None:
        """The coordinates of ``column`` (float64, shape (k,), mm), NaN where empty or ``nan``.

        None if a field is not a number; every error (the first field that is not a number, the
        first beyond 1 km before it) goes to ``errors`` as (row, order, message).
        """
        values = _floats(column)
        if values is None:
            bad = next(k for k, f in enumerate(column) if not _NUMBER.fullmatch(f))
            errors.append((bad, len(errors), _number_message(name, column[bad])))
            column = column[:bad]
            values = _floats(column)
            assert values is not None
        else:
            bad = None
            for k in np.flatnonzero(np.isnan(values)).tolist():
                if column[k].strip(b" \t").lower() not in (b"", b"nan"):  # float() also takes -nan
                    errors.append((k, len(errors), _number_message(name, column[k])))
                    break
        with np.errstate(invalid="ignore"):
            far = np.flatnonzero(np.abs(values) > MAX_COORDINATE_MM)
        if far.size:
            k = int(far[0])
            errors.append(
                (
                    k,
                    len(errors),
                    f"coordinate {name} = {_shown(column[k])} mm is beyond {MAX_COORDINATE_MM:.0e} mm (1 km) "
                    "from the origin; coordinates are read in mm: check the unit and the value",
                )
            )
        return values if bad is None else None

    # ------------------------------------------------------------------ the measurement
    def measurement(self, reference: str | None) -> Measurement:
        """The :class:`Measurement` of the rows read (a duplicated mark or an unknown reference raise)."""
        n_cases, n_parts = len(self.cases), len(self.parts)
        n_marks = max(len(m) for m in self.marks)
        slots = n_cases * n_parts * n_marks
        if slots > _MAX_SLOTS_PER_ROW * self.n_rows + _SLOT_MARGIN:
            raise InputError(
                f"{self.path}: the rows name {n_cases} load cases x {n_parts} parts x up to {n_marks} marks "
                f"({slots * 24 / 2**30:.1f} GiB of coordinates) but hold only {self.n_rows} marks; "
                "check that the columns load_case, part and mark hold what the header says"
            )
        self.raw = ({}, {}, {})
        self.vocabularies = (_Vocabulary(), _Vocabulary(), _Vocabulary())
        self.pairs = {}
        store, self.store = self.store, _Store()
        self.sort_labels(store, n_marks)
        order = store.case_order(n_parts, n_marks) if store.n == slots else None
        if order is not None:
            # every slot given once, each load case's rows in the same order (as a file written by
            # this module, or a sweep): the coordinates as read are the points, put in order in place
            cases = store.xyz[: store.n].reshape(n_cases, n_parts * n_marks, 3)
            if not np.array_equal(order, np.arange(len(order))):
                step = max(1, (1 << 16) // len(order))
                for first in range(0, n_cases, step):
                    cases[first : first + step, order] = cases[first : first + step].copy()
            points = cases.reshape(n_cases, n_parts, n_marks, 3)
            del cases
            del store
        else:
            points = self.scatter(store, slots, n_cases, n_parts, n_marks)
        try:
            return Measurement(
                cast(np.ndarray, OwnedPoints(points)),
                load_cases=tuple(self.cases),
                parts=tuple(self.parts),
                marks=tuple(tuple(m) for m in self.marks),
                reference=reference or "",
                source=self.path,
            )
        except MeasurementError as error:
            raise InputError(str(error)) from None

    def scatter(self, store: _Store, slots: int, n_cases: int, n_parts: int, n_marks: int) -> np.ndarray:
        """The dense points (L, P, M, 3) of the rows of ``store``, NaN where no row gives a mark
        (a duplicated mark raises); ``store`` is emptied."""
        index = store.index(n_parts, n_marks)
        seen = np.zeros(slots, bool)
        seen[index] = True
        if np.count_nonzero(seen) != store.n:
            self.duplicate(index, store, n_parts, n_marks)
        del seen
        xyz = store.xyz[: store.n]
        store.drop_labels()  # the label indices go before the points come
        points = np.full((n_cases, n_parts, n_marks, 3), np.nan)
        points.reshape(-1, 3)[index] = xyz
        return points

    def sort_labels(self, store: _Store, n_marks: int) -> None:
        """Put the parts, and the marks of each part, in their canonical order (:func:`label_order`),
        renumbering the rows of ``store`` to match; load cases keep the order of first appearance."""
        old_parts = list(self.parts)
        part_order = label_order(old_parts)
        mark_orders = [label_order(list(self.marks[p])) for p in range(len(old_parts))]
        if part_order == list(range(len(old_parts))) and all(o == sorted(o) for o in mark_orders):
            return
        new_part = np.empty(len(old_parts), np.int32)
        new_part[part_order] = np.arange(len(old_parts), dtype=np.int32)
        new_mark = np.zeros((len(old_parts), n_marks), np.int32)  # (old part, old mark) -> new mark
        for p, order in enumerate(mark_orders):
            new_mark[p, order] = np.arange(len(order), dtype=np.int32)
        store.renumber(new_part, new_mark, n_marks)
        marks = [list(m) for m in self.marks]
        self.parts = {old_parts[p]: k for k, p in enumerate(part_order)}
        self.marks = [{marks[p][m]: k for k, m in enumerate(mark_orders[p])} for p in part_order]

    def duplicate(self, index: np.ndarray, store: _Store, n_parts: int, n_marks: int) -> NoReturn:
        """Name the first row that repeats an earlier (load_case, part, mark), and that earlier row.

        ``index`` (int64, shape (rows,)) is the slot of every row of ``store``.
        """
        order = np.argsort(index, kind="stable")
        ordered = index[order]
        repeats = np.flatnonzero(ordered[1:] == ordered[:-1]) + 1
        second = int(order[repeats].min())
        first = int(order[np.searchsorted(ordered, index[second])])
        rest, m = divmod(int(index[second]), n_marks)
        l, p = divmod(rest, n_parts)
        case, part = list(self.cases)[l], list(self.parts)[p]
        mark = list(self.marks[p])[m]
        raise InputError(
            f"{self.path}: line {store.line(second)}: load case {case!r}, part {part!r}, mark {mark!r} "
            f"already given on line {store.line(first)}; keep one row per mark per load case"
        )


class _Store:
    """Rows as compact arrays that grow: label indices (int32) and coordinates (float64, mm).

    ``xyz``: shape (capacity, 3); the first ``n`` rows are filled. While the rows repeat the
    pattern of the first load case (``regular``: row ``r`` is of load case ``r // period``, with the
    part and mark of row ``r % period``, ``pattern_parts`` and ``pattern_marks``, all distinct), as
    a sweep written load case by load case does, no label index is kept per row; otherwise
    ``cases``, ``parts``, ``marks`` (shape (capacity,)) hold them. The line of each row is kept by
    runs: ``runs`` holds, for each run of rows appended together, its first row and either the
    line of its first row (its rows are consecutive lines) or the line of every row (int64).
    """

    def __init__(self) -> None:
        self.n = 0
        self.capacity = 0
        self.regular = True
        self.period = 0
        self.pattern_parts = self.pattern_marks = self.pattern_mark_ids = np.zeros(0, np.int32)
        self.cases = self.parts = self.marks = np.zeros(0, np.int32)
        self.xyz = np.zeros((0, 3))
        self.runs: list[tuple[int, int | np.ndarray]] = []

    def reserve(self, capacity: int) -> None:
        if capacity <= self.capacity:
            return
        for name in ("xyz",) if self.regular else ("cases", "parts", "marks", "xyz"):
            old = getattr(self, name)
            new = np.empty((capacity, *old.shape[1:]), old.dtype)
            new[: self.n] = old[: self.n]
            setattr(self, name, new)
            del old
        self.capacity = capacity

    def append(
        self,
        cases: np.ndarray,
        parts: np.ndarray,
        marks: np.ndarray,
        xyz: np.ndarray,
        lines: int | np.ndarray,
        mark_ids: np.ndarray,
        kept: bool = False,
    ) -> None:
        """Append ``k`` rows; ``lines``: the line of the first (rows on consecutive lines) or of each row;
        ``mark_ids``: the rows' marks as ids over every mark label (the pattern keeps them too);
        ``kept``: :meth:`pattern_marks_of` found that they keep to the pattern."""
        k = len(cases)
        if self.n + k > self.capacity:
            self.reserve(max(2 * self.capacity, self.n + k, 1 << 16))
        if self.regular and not kept and not self.follows(cases, parts, marks):
            self.materialize()
        if self.regular and len(self.pattern_mark_ids) != self.period:  # the pattern was just set
            self.pattern_mark_ids = mark_ids[: self.period].copy()
        rows = slice(self.n, self.n + k)
        if not self.regular:
            self.cases[rows], self.parts[rows], self.marks[rows] = cases, parts, marks
        self.xyz[rows] = xyz
        self.runs.append((self.n, lines))
        self.n += k

    def pattern_marks_of(
        self, cases: np.ndarray, parts: np.ndarray, mark_ids: np.ndarray
    ) -> np.ndarray | None:
        """The mark indices of rows ``n, n + 1, ...`` that keep to the pattern (int32, (k,)), given their
        load cases, parts and mark ids (over every mark label); None if they do not, or no pattern yet."""
        if not (self.regular and self.period and len(self.pattern_mark_ids) == self.period):
            return None
        rows = np.arange(self.n, self.n + len(cases))
        within = rows % self.period
        if (
            np.array_equal(cases, rows // self.period)
            and np.array_equal(parts, self.pattern_parts[within])
            and np.array_equal(mark_ids, self.pattern_mark_ids[within])
        ):
            return self.pattern_marks[within]
        return None

    def follows(self, cases: np.ndarray, parts: np.ndarray, marks: np.ndarray) -> bool:
        """Whether rows ``n, n + 1, ...`` with these labels keep to the pattern (the first set it)."""
        if not self.n:
            later = np.flatnonzero(cases != cases[0])
            if cases[0] != 0 or not later.size:
                return False
            period = int(later[0])
            pairs = (parts[:period].astype(np.int64) << 32) | marks[:period]
            if len(_unique(pairs)[0]) != period:
                return False
            self.period = period
            self.pattern_parts, self.pattern_marks = parts[:period].copy(), marks[:period].copy()
        rows = np.arange(self.n, self.n + len(cases))
        within = rows % self.period
        return bool(
            np.array_equal(cases, rows // self.period)
            and np.array_equal(parts, self.pattern_parts[within])
            and np.array_equal(marks, self.pattern_marks[within])
        )

    def materialize(self) -> None:
        """Keep the label indices of every row from now on (those of the rows so far from the pattern)."""
        self.regular = False
        self.cases, self.parts, self.marks = (np.empty(self.capacity, np.int32) for _ in range(3))
        if self.n:
            rows = np.arange(self.n)
            within = rows % self.period
            self.cases[: self.n] = rows // self.period
            self.parts[: self.n] = self.pattern_parts[within]
            self.marks[: self.n] = self.pattern_marks[within]

    def renumber(self, new_part: np.ndarray, new_mark: np.ndarray, n_marks: int) -> None:
        """Give every row its part ``new_part[part]`` and mark ``new_mark[part, mark]`` (int32)."""
        parts, marks = (self.pattern_parts, self.pattern_marks) if self.regular else (self.parts, self.marks)
        rows = slice(0, len(parts) if self.regular else self.n)
        slot = parts[rows].astype(np.int64) * n_marks + marks[rows]  # (old part, old mark)
        marks[rows] = new_mark.reshape(-1)[slot]
        del slot
        parts[rows] = new_part[parts[rows]]

    def drop_labels(self) -> None:
        """Let the label indices go (the coordinates stay)."""
        self.cases = self.parts = self.marks = np.zeros(0, np.int32)

    def line(self, row: int) -> int:
        """The line of the file on which row ``row`` is."""
        run = bisect.bisect_right([first for first, _ in self.runs], row) - 1
        first, lines = self.runs[run]
        return lines + row - first if isinstance(lines, int) else int(lines[row - first])

    def index(self, n_parts: int, n_marks: int, rows: slice | None = None) -> np.ndarray:
        """The slot of every row (or of ``rows``) in points of shape (L, P, M, 3) seen as
        (L * P * M, 3): int64, (n,)."""
        rows = rows or slice(0, self.n)
        if self.regular:
            at = np.arange(rows.start, rows.stop)
            within = at % self.period
            index = at // self.period
            index *= n_parts
            index += self.pattern_parts[within]
        else:
            index = self.cases[rows].astype(np.int64)
            index *= n_parts
            index += self.parts[rows]
        index *= n_marks
        index += self.pattern_marks[within] if self.regular else self.marks[rows]
        return index

    def case_order(self, n_parts: int, n_marks: int) -> np.ndarray | None:
        """If every load case has its P * M slots in the same order, row by row, that order: the slot
        (int64, shape (P * M,)) of each of a load case's rows; else None. For ``n`` = L * P * M rows."""
        per_case = n_parts * n_marks
        order = self.index(n_parts, n_marks, slice(0, per_case))
        if not np.array_equal(np.sort(order), np.arange(per_case)):
            return None
        if self.regular:  # the rows keep to the pattern of the first load case
            return order if self.period == per_case else None
        step = per_case * max(1, (1 << 20) // per_case)
        for start in range(0, self.n, step):
            rows = slice(start, min(start + step, self.n))
            expected = np.arange(rows.start, rows.stop, per_case)[:, None] + order  # first slot of the case
            if not np.array_equal(self.index(n_parts, n_marks, rows), expected.reshape(-1)):
                return None
        return order


class _Malformed(Exception):
    """A quote where a field cannot hold one; ``at`` is its offset."""

    def __init__(self, at: int, message: str) -> None:
        self.at = at
        self.message = message


def _csv_rows(source: str, line: int) -> tuple[list[list[str]], list[int], bool]:
    """The rows of ``source`` by :mod:`csv`, the line where each starts (``line`` for the first),
    and whether csv raised: then one more line is given, where the record it refused starts."""
    reader = csv.reader(io.StringIO(source), skipinitialspace=True)
    rows, starts, done = [], [], 0
    try:
        for row in reader:
            rows.append(row)
            starts.append(line + done)
            done = reader.line_num
    except csv.Error:
        starts.append(line + done)
        return rows, starts, True
    return rows, starts, False


def _record(buffer: bytes, pos: int, end: int) -> tuple[list[bytes], int]:
    """The fields of the record at ``buffer[pos:end]`` (quotes removed) and the offset after it.

    Raises
    ------
    _Incomplete
        The record goes on past ``end``: ``at`` is the opening quote of a field still open, or -1.
    _Malformed
        A quote inside an unquoted field, or text after a closing quote.
    """
    fields = []
    while True:
        match = _QUOTED.match(buffer, pos, end)
        if match is None:
            opening = _OPENING.match(buffer, pos, end)
            if opening is None:
                stop = _match_end(_UNQUOTED, buffer, pos, end)
                if stop >= end:
                    raise _Incomplete(-1)
                raise _Malformed(
                    stop,
                    'a quote (") inside a field that does not start with one; quote the whole field '
                    '("a""b" for a"b) or remove the quote',
                )
            closing = _match_end(_QUOTED_CONTENT, buffer, opening.end(), end)
            if closing + 1 >= end:
                raise _Incomplete(opening.end() - 1)
            later = buffer.count(b"\n", opening.end(), closing)
            if later:
                raise _Malformed(
                    opening.end() - 1,
                    f'the quote (") opened here closes {later} line(s) later, followed by text: a quote is '
                    "missing or one too many",
                )
            raise _Malformed(
                closing,
                'text after the closing quote (") of a field; a quoted field ends at its quote: '
                'write "a""b" for a"b',
            )
        if match.group(1) is not None:
            fields.append(match.group(1).replace(b'""', b'"'))
            terminator = match.group(2)
        else:
            fields.append(match.group(3))
            terminator = match.group(4)
        pos = match.end()
        if terminator == b"\n":
            return fields, pos


def label_order(labels: list[str]) -> list[int]:
    """The canonical order of part or mark labels: the indices of ``labels`` in that order.

    Labels are compared in natural order, runs of digits as numbers and other text ignoring case
    (``M2`` before ``m10``), ties broken by the labels themselves (``01`` before ``1``), so
    that the order, and every number computed from a measurement, does not depend on the order
    of the rows of the file.
    """
    return sorted(range(len(labels)), key=lambda k: (_natural_key(labels[k]), labels[k]))


def _natural_key(label: str) -> list[tuple[int, str]]:
    pieces = re.split(r"([0-9]+)", label)  # text, digits, text, digits, ..., text
    return [
        (len(piece.lstrip("0")), piece.lstrip("0")) if k % 2 else (-1, piece.casefold())
        for k, piece in enumerate(pieces)
    ]


def _unique(values: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``np.unique(values, return_index=True, return_inverse=True)`` of a 1-d array (shape (k,), k >= 1):
    the sorted distinct values, the first index of each, the index of each value among them.

    Written out because ``np.unique`` imports ``numpy.ma`` on its first call (20 ms, a small file's
    whole read).
    """
    order = np.argsort(values, kind="stable")
    ordered = values[order]
    new = np.empty(len(values), bool)
    new[0] = True
    np.not_equal(ordered[1:], ordered[:-1], out=new[1:])
    inverse = np.empty(len(values), np.intp)
    inverse[order] = np.cumsum(new) - 1
    return ordered[new], order[new], inverse


def _match_end(pattern: re.Pattern[bytes], buffer: bytes, pos: int, end: int) -> int:
    """Where ``pattern``, which matches the empty string too (a ``*`` pattern), stops at ``pos``."""
    match = pattern.match(buffer, pos, end)
    assert match is not None, "a pattern that matches the empty string always matches"
    return match.end()


def _floats(column: list[bytes]) -> np.ndarray | None:
    """``column`` as float64 (shape (k,), NaN for an empty field), or None if a field is not a number.

    Only the bytes of plain decimal numbers, ``nan`` and spaces pass the first check, so ``float``
    sees no underscore, ``inf`` or non-ASCII digit; ``float`` then checks the grammar.
    """
    joined = b"\0".join(column)  # no field holds a NUL: the file has none
    if joined.translate(None, _NUMBER_BYTES):
        return None
    if (
        not joined
        or b"\0\0" in joined
        or joined.startswith(b"\0")
        or joined.endswith(b"\0")
        or b" " in joined
        or b"\t" in joined
    ):
        column = [f if f.strip(b" \t") else b"nan" for f in column]
    try:
        return np.fromiter(map(float, column), np.float64, len(column))
    except ValueError:
        return None


def _padded(buffer: bytes, start: int, stop: int) -> np.ndarray:
    """``buffer[start:stop]`` as uint8 after 8 NUL bytes and before 64 (shape (stop - start + 72,)), in
    one copy: 8 bytes are readable before each of its offsets and 64 after."""
    size = stop - start
    padded = np.empty(size + 72, np.uint8)
    padded[:8] = 0
    padded[8 + size :] = 0
    padded[8 : 8 + size] = np.frombuffer(buffer, np.uint8, size, start)
    return padded


def _gather(data: np.ndarray, starts: np.ndarray, lengths: np.ndarray, width: int) -> np.ndarray:
    """The fields of ``data`` (uint8) at ``starts`` of ``lengths`` (same shape S), as uint8 of shape
    (*S, width), each field padded with NUL bytes (the file holds none); ``width`` >= every length."""
    offsets = np.arange(width, dtype=np.int32)
    index = starts[..., None] + offsets
    np.minimum(index, len(data) - 1, out=index)
    fields = data[index]
    fields[offsets >= lengths[..., None]] = 0
    return fields


class _Vocabulary:
    """The labels of one column met by :meth:`_Table.fast`: field bytes -> label index, and the same as
    two sorted arrays (``keys``, of the fields as ``key_dtype``, and ``ids``) while there are few of
    them, for a vectorised look-up."""

    def __init__(self) -> None:
        self.raw: dict[bytes, int] = {}
        self.keys: np.ndarray | None = None
        self.ids = np.zeros(0, np.int32)
        self.key_dtype = ""

    def arrays(self, key_dtype: str) -> tuple[np.ndarray, np.ndarray] | None:
        """The sorted keys as ``key_dtype`` (``"u8"`` or ``"S<n>"``) and their indices, if few."""
        if len(self.raw) > _SORTED_LABELS or not self.raw:
            return None
        if self.keys is None or self.key_dtype != key_dtype or len(self.keys) != len(self.raw):
            width = 8 if key_dtype == "u8" else int(key_dtype[1:])
            if max(map(len, self.raw)) > width:
                return None
            keys = np.array(list(self.raw), dtype=f"S{width}").view("<u8" if key_dtype == "u8" else key_dtype)
            order = np.argsort(keys)
            self.keys, self.key_dtype = keys[order], key_dtype
            self.ids = np.array(list(self.raw.values()), np.int32)[order]
        return self.keys, self.ids


def _plain_labels(
    data: np.ndarray, starts: np.ndarray, stops: np.ndarray, vocabulary: _Vocabulary, labels: dict[str, int]
) -> np.ndarray | None:
    """The label index (int32, shape (k,)) of the fields ``data[starts:stops]``, new labels added to
    ``labels`` in order of first appearance (``vocabulary``: field bytes -> index); None if a field is
    empty, longer than 64 bytes or not a printable label (stripped of white space)."""
    lengths = stops - starts
    if lengths.min() <= 0 or lengths.max() > 64:
        return None
    words = -(-int(lengths.max()) // 8)
    key_dtype = "u8" if words == 1 else f"S{8 * words}"
    if words == 1:  # the 8 bytes at each start, as one little-endian integer, cut to the field
        keys = np.ndarray((len(data) - 7,), "<u8", data, strides=(1,))[starts]
        keys &= _FIRST_BYTES[lengths]
    else:  # the 8 * words bytes at each start, word by word, those past the field set to NUL
        every = np.ndarray((len(data) - 7,), "<u8", data, strides=(1,))
        columns = np.empty((len(starts), words), "<u8")
        for word in range(words):
            columns[:, word] = every[starts + 8 * word]
            columns[:, word] &= _FIRST_BYTES[np.clip(lengths - 8 * word, 0, 8)]
        keys = columns.view(key_dtype).reshape(-1)  # little-endian words: the field's bytes in order
    k = len(keys)
    change = np.empty(k, bool)
    change[0] = True
    if words == 1:
        np.not_equal(keys[1:], keys[:-1], out=change[1:])
    else:  # word by word: numpy compares integers several times faster than byte strings
        np.not_equal(columns[1:, 0], columns[:-1, 0], out=change[1:])
        for word in range(1, words):
            change[1:] |= columns[1:, word] != columns[:-1, word]
    runs = np.flatnonzero(change)  # labels come in runs (a load case's rows, a part's marks)
    short = 2 * len(runs) > k  # runs of one or two rows (the marks): looked up row by row
    run_keys = keys if short else keys[runs]
    known = vocabulary.arrays(key_dtype)
    if known is None and not vocabulary.raw and len(run_keys) > _SEED_ABOVE:
        # the column's first stretch: the labels of its first runs, in order, then the others among them
        seed = run_keys[:_SEED_RUNS].view(f"S{8 * words}").tolist()
        if not _new_labels(list(dict.fromkeys(seed)), vocabulary.raw, labels):
            return None
        known = vocabulary.arrays(key_dtype)
    if known is not None:
        sorted_keys, sorted_ids = known
        at = np.minimum(np.searchsorted(sorted_keys, run_keys), len(sorted_keys) - 1)
        if words == 1:
            hit = sorted_keys[at] == run_keys
        else:  # word by word, as above
            found, wanted = sorted_keys[at].view("<u8"), run_keys.view("<u8")
            equal = found == wanted
            hit = equal.reshape(-1, words).all(axis=1)
        if hit.all():
            ids = sorted_ids[at]
            return ids if short else np.repeat(ids, np.diff(runs, append=k))
        ids = np.empty(len(run_keys), np.int32)
        ids[hit] = sorted_ids[at[hit]]
        todo = np.flatnonzero(~hit)
    else:
        ids = np.empty(len(run_keys), np.int32)
        todo = np.arange(len(run_keys))
    if todo.size:
        raw = vocabulary.raw
        if len(raw) > 1 << 16:
            raw.clear()  # load cases come and go: keep the cache small
        values = run_keys[todo].view(f"S{8 * words}").tolist()  # the field's bytes: the padding goes
        new = [value for value in dict.fromkeys(values) if value not in raw]
        if new and not _new_labels(new, raw, labels):
            return None
        ids[todo] = np.fromiter(map(raw.__getitem__, values), np.int32, len(values))
    return ids if short else np.repeat(ids, np.diff(runs, append=k))


def _new_labels(new: list[bytes], raw: dict[bytes, int], labels: dict[str, int]) -> bool:
    """Give the fields ``new`` (distinct, not in ``raw``) their label index, in order, new labels added
    to ``labels``; False (nothing added) if one is blank or not printable once stripped."""
    texts = b"\0".join(new).decode("utf-8").split("\0")  # no field holds a NUL
    whole = "".join(texts)
    if not (whole.isprintable() and " " not in whole):
        # (printable text without a space holds no white space: stripping would change nothing)
        texts = [text.strip() for text in texts]
        if not all(texts) or not "".join(texts).isprintable():
            return False
    start = len(labels)
    if len(dict.fromkeys(texts)) == len(texts) and labels.keys().isdisjoint(texts):
        # labels met for the first time (a load case's, most often): numbered in a row
        labels.update(zip(texts, range(start, start + len(texts))))
        raw.update(zip(new, range(start, start + len(new))))
    else:
        raw.update(zip(new, [labels.setdefault(label, len(labels)) for label in texts]))
    return True


#: The words of :func:`_decimal_numbers`: ASCII ``0`` in every byte, the low and high nibbles.
_ASCII_ZEROS = np.uint64(0x3030303030303030)
_LOW_NIBBLES = np.uint64(0x0F0F0F0F0F0F0F0F)
_HIGH_NIBBLES = np.uint64(0xF0F0F0F0F0F0F0F0)
_SIXES = np.uint64(0x0606060606060606)
#: The mask of the last (highest-addressed) n bytes of a little-endian uint64, n = 0 ... 8.
_LAST_BYTES = np.array([((1 << (8 * n)) - 1) << (8 * (8 - n)) for n in range(9)], "<u8")
#: 2 ** (8 * (8 - n)), n = 0 ... 8 (0 for n = 0): moves the first n bytes of a word to its last n.
_TO_LAST = np.array([(1 << (8 * (8 - n))) % (1 << 64) for n in range(9)], "<u8")
_POWERS_OF_TEN = np.array([10**n for n in range(20)], "<u8")
#: Whether numpy's long double has a 64-bit significand (x87 extended precision, as on x86-64 Linux)
#: stored little-endian, and its arithmetic is carried out at that precision: see _decimal_numbers.
_EXTENDED = (
    np.finfo(np.longdouble).nmant == 63
    and np.dtype(np.longdouble).itemsize == 16
    and np.little_endian
    and bool(
        (np.array([2**64 - 1], "<u8").astype(np.longdouble) / np.longdouble(3))[0]
        == np.array([(2**64 - 1) // 3], "<u8").astype(np.longdouble)[0]
    )
)
#: 10**n then -10**n, n = 0 ... 19, in long double: the divisor of a field of n digits after the point,
#: the second half for a field with a minus sign (``_SIGNED_POWERS_OF_TEN_LD[n + 20]``).
_SIGNED_POWERS_OF_TEN_LD = np.concatenate([_POWERS_OF_TEN, _POWERS_OF_TEN]).astype(np.longdouble)
_SIGNED_POWERS_OF_TEN_LD[20:] *= -1
#: ASCII ``0`` in the bytes of a word outside its last n (``_ZEROS_BEFORE``) or first n (``_ZEROS_AFTER``).
_ZEROS_BEFORE = _ASCII_ZEROS & ~_LAST_BYTES
_ZEROS_AFTER = _ASCII_ZEROS & ~_FIRST_BYTES
#: Fields read at a time by :func:`_decimal_numbers`: its temporaries stay in the cache, and its
#: long double ones (16 bytes a field) below the 128 KiB from which malloc maps fresh pages each time.
_DECIMAL_CHUNK = 6144


def _eight_digits(digits: np.ndarray) -> np.ndarray:
    """The integers (uint64, < 10**8) written by the digit values (0 ... 9) in the bytes of ``digits``
    (uint64, shape (k,)), the first (lowest-addressed) byte the most significant digit."""
    pairs = digits * np.uint64(10) + (digits >> np.uint64(8))  # bytes 0, 2, 4, 6: two digits each
    mask = np.uint64(0x000000FF000000FF)
    high = (pairs & mask) * np.uint64(100 + (1000000 << 32))
    high += ((pairs >> np.uint64(16)) & mask) * np.uint64(1 + (10000 << 32))
    return high >> np.uint64(32)


def _all_digits(words: np.ndarray) -> bool:
    """Whether every byte of every word (uint64) is an ASCII digit."""
    high = words & _HIGH_NIBBLES
    return bool((high == _ASCII_ZEROS).all() and (((words + _SIXES) & _HIGH_NIBBLES) == _ASCII_ZEROS).all())


def _decimal_numbers(
    data: np.ndarray, starts: np.ndarray, stops: np.ndarray, is_point: np.ndarray | None = None
) -> np.ndarray | None:
    """The coordinates (float64, shape S, mm) of the fields ``data[starts:stops]`` (shape S), each
    exactly as :func:`float` reads it, if every field is ``[+-]digits[.digits]`` (``.5``, ``5.``
    included) with at most 8 digits before the point, 16 after it and 19 in all, and every value
    is within 1 km; else None.

    ``data`` (uint8) holds 8 readable bytes before every start and 17 after every stop;
    ``is_point``, if given, is ``data == ord(".")`` (bool, the shape of ``data``). Each field
    is read as words of 8 bytes (the digits before the point, two words after it), each checked
    to hold digits only and turned into an integer by multiplications (SWAR): the field is the
    integer ``m`` (< 10**19) of its digits over 10**f, f the digits after the point. ``m`` and
    10**f are exact in x87 extended precision (64-bit significand), so the quotient there is ``m /
    10**f`` correctly rounded; rounded again to float64 it is the correctly rounded value (what
    :func:`float` gives) unless the quotient is exactly halfway between two doubles (its 11 low
    bits ``10000000000``: about one number in 2048), which a number closer to the other double
    may round to; those are read by :func:`float`. Where numpy's long double is not extended
    precision (an ARM Mac, Windows), None: numpy's parser reads them.
    """
    if not _EXTENDED or not starts.size:
        return None
    shape = starts.shape
    starts, stops = starts.reshape(-1), stops.reshape(-1)
    dots = np.flatnonzero(data == 46 if is_point is None else is_point)
    if len(dots) == len(starts) and bool(((dots >= starts) & (dots < stops)).all()):
        points = dots  # one point in every field and none elsewhere: the coordinates of a sweep
    else:
        dots = np.append(dots, len(data))
        points = dots[np.searchsorted(dots, starts)]
        points = np.where(points < stops, points, stops)  # no point: an integer
    del dots
    words = np.ndarray((len(data) - 7,), "<u8", data, strides=(1,))
    values = np.empty(len(starts))
    for first in range(0, len(starts), _DECIMAL_CHUNK):  # a few hundred kB of temporaries at a time
        rows = slice(first, first + _DECIMAL_CHUNK)
        if not _decimal_chunk(data, words, starts[rows], stops[rows], points[rows], values[rows]):
            return None
    if not (np.abs(values) <= MAX_COORDINATE_MM).all():
        return None
    return values.reshape(shape)


def _decimal_chunk(
    data: np.ndarray,
    words: np.ndarray,
    starts: np.ndarray,
    stops: np.ndarray,
    points: np.ndarray,
    out: np.ndarray,
) -> bool:
    """Read the fields ``data[starts:stops]`` (shape (k,)), whose decimal point is at ``points`` (the
    stop if none), into ``out`` (float64, (k,)), as :func:`_decimal_numbers` says; False if one is
    not a plain decimal it reads. ``words``: the 8 bytes at each offset of ``data``, as uint64."""
    first = data[starts]
    minus = first == 45
    n_whole = points - starts - (minus | (first == 43))
    n_fraction = np.maximum(stops - points - 1, 0)
    n_digits = n_whole + n_fraction
    if n_whole.max() > 8 or n_fraction.max() > 16 or n_digits.max() > 19 or n_digits.min() < 1:
        return False
    n_first = np.minimum(n_fraction, 8)
    n_second = n_fraction - n_first
    whole = words[points - 8] & _LAST_BYTES[n_whole]  # the digits before the point, at the word's end
    first_eight = words[points + 1] & _FIRST_BYTES[n_first]
    second_eight = words[points + 9] & _FIRST_BYTES[n_second]
    if not (
        _all_digits(whole | _ZEROS_BEFORE[n_whole])
        and _all_digits(first_eight | _ZEROS_AFTER[n_first])
        and _all_digits(second_eight | _ZEROS_AFTER[n_second])
    ):
        return False
    whole &= _LOW_NIBBLES
    first_eight &= _LOW_NIBBLES
    first_eight *= _TO_LAST[n_first]
    second_eight &= _LOW_NIBBLES
    second_eight *= _TO_LAST[n_second]
    mantissa = _eight_digits(whole) * _POWERS_OF_TEN[n_first]
    mantissa += _eight_digits(first_eight)
    mantissa *= _POWERS_OF_TEN[n_second]
    mantissa += _eight_digits(second_eight)
    quotient = mantissa.astype(np.longdouble)
    quotient /= _SIGNED_POWERS_OF_TEN_LD[n_fraction + 20 * minus]  # -10**f for a minus: the sign, exactly
    out[:] = quotient
    significand = quotient.view("<u8")[::2]  # the low 8 bytes of each 16: the 64-bit significand
    halfway = np.flatnonzero((significand & np.uint64(0x7FF)) == np.uint64(0x400))
    for k in halfway.tolist():
        out[k] = float(data[starts[k] : stops[k]].tobytes())
    return True


def _parsed_numbers(text: bytes, data: np.ndarray, n_lines: int, columns: list[int]) -> np.ndarray | None:
    """The coordinates (float64, shape (k, 3), mm) of the fields ``columns`` of the ``n_lines`` lines
    ``text`` (``data``: the same as uint8), by
    :func:`numpy.loadtxt`'s parser, if ``text`` is printable ASCII and every one is finite and within
    1 km; else None.

    On such text numpy's parser reads a number as :func:`float` does (spaces and tabs around it),
    except that it takes ``inf``, ``infinity`` and ``nan`` with a sign, and refuses an empty field:
    none of these passes.
    """
    if not text.isascii() or b"\x7f" in text:
        return None  # a byte beyond printable ASCII, tabs and line ends: numpy would take some for spaces
    controls = np.count_nonzero(data < 32)
    if controls != n_lines and controls != n_lines + text.count(b"\t"):
        return None
    try:
        xyz = _loadtxt(text.decode("ascii"), columns)
    except ValueError:
        return None
    with np.errstate(invalid="ignore"):
        if not (np.abs(xyz) <= MAX_COORDINATE_MM).all():  # NaN, inf or beyond 1 km
            return None
    return xyz


class _Once:
    """``text`` as a file that gives it whole at its first read, for numpy's parser."""

    def __init__(self, text: str) -> None:
        self.text = text

    def read(self, size: int = -1) -> str:
        text, self.text = self.text, ""
        return text


def _loadtxt(text: str, columns: list[int]) -> np.ndarray:
    """``numpy.loadtxt(io.StringIO(text), delimiter=",", comments=None, usecols=columns, ndmin=2)``:
    float64, shape (lines, len(columns)); ValueError where it raises.

    Through the parser that :func:`numpy.loadtxt` calls on a file it opens, read in blocks, when numpy
    has it where numpy 2 keeps it (not public): ``loadtxt`` reads any other source line by line,
    one Python string per line, 14 % more time over a measurement file.
    """
    if _load_from_filelike is not None:
        try:
            xyz = _load_from_filelike(
                _Once(text),
                delimiter=",",
                comment=None,
                quote=None,
                imaginary_unit="j",
                usecols=columns,
                skiplines=0,
                max_rows=-1,
                converters=None,
                dtype=np.dtype(np.float64),
                encoding=None,
                filelike=True,
                byte_converters=False,
            )
        except TypeError:  # pragma: no cover - another numpy's signature: the public way
            pass
        else:
            return cast(np.ndarray, xyz).reshape(-1, len(columns))
    return np.loadtxt(io.StringIO(text), delimiter=",", comments=None, usecols=columns, ndmin=2)


def _plain_numbers(data: np.ndarray, starts: np.ndarray, stops: np.ndarray) -> np.ndarray | None:
    """The coordinates (float64, shape (k, 3), mm) of the fields ``data[starts:stops]`` (shape (k, 3)),
    NaN for an empty field or ``nan``; None if a field is anything else than a plain decimal number
    (as :func:`_floats` checks it), blank, ``nan`` with a sign, longer than 40 bytes, or beyond 1 km."""
    lengths = stops - starts
    width = int(lengths.max())
    if width > 40:
        return None
    width = max(width, 3)
    fields = _gather(data, starts, lengths, width)
    if not _IS_NUMBER_BYTE[fields].all():
        return None
    empty = lengths == 0
    if empty.any():
        fields[empty] = np.frombuffer(b"nan".ljust(width, b"\0"), np.uint8)
    text = fields.view(f"S{width}").reshape(lengths.shape)
    try:
        values = text.astype(np.float64)  # float()'s grammar: only sign-less nan is left to refuse
    except ValueError:
        return None
    nan = np.isnan(values)
    if nan.any() and any(f.strip(b" \t").lower() != b"nan" for f in text[nan].tolist()):
        return None
    with np.errstate(invalid="ignore"):
        if (np.abs(values) > MAX_COORDINATE_MM).any():
            return None
    return values


def _number_message(name: str, raw: bytes) -> str:
    hint = (
        "the decimal separator must be '.' (write 12.5, not 12,5)"
        if b"," in raw
        else "write a plain decimal number in mm such as -12.5 or 1.25e3 ('.' for decimals), or leave the "
        "field empty (or nan) for a mark not measured"
    )
    return f"coordinate {name} = {_shown(raw)} is not a number (mm); {hint}"
