"""Layer 1: split an IGES file into its fixed 80-column records and its five sections.

An IGES 5.3 ASCII file is a sequence of 80-column records. Columns 1-72 hold data, column
73 the section letter (S Start, G Global, D Directory Entry, P Parameter Data, T Terminate)
and columns 74-80 the sequence number, which counts 1, 2, 3, ... within each section. The
sections come in that order; the single Terminate record counts the lines of the others.

This layer checks exactly that and nothing more: record length, section letters and order,
sequence numbers without gaps, and the Terminate counts. Line endings may be LF, CRLF or CR;
blanks after column 80 are ignored, and so are blank lines and a DOS end-of-file character
(Ctrl-Z) after the last record. A record shorter than 80 columns is truncated (trailing
blanks cannot shorten a valid record: the sequence number fills columns 74-80).

Every number this layer reads sits in a fixed field of at most 7 digits (columns 74-80, the
Terminate counts), so no conversion here can meet an integer of absurd length.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

from ._errors import IgesError, line_name

__all__ = ["RECORD_LENGTH", "Record", "Sections", "split_sections"]

RECORD_LENGTH = 80
_SECTION_ORDER = "SGDPT"
_SECTION_NAMES = {
    "S": "Start",
    "G": "Global",
    "D": "Directory Entry",
    "P": "Parameter Data",
    "T": "Terminate",
}
_LINE_BREAK = re.compile(r"\r\n|\n|\r")
_SEQUENCE = re.compile(r" *[0-9]+")


@dataclass(frozen=True)
class Record:
    """One 80-column line of an IGES file.

    Attributes
    ----------
    section : str
        The section letter of column 73: one of ``S G D P T``.
    number : int
        The sequence number of columns 74-80.
    text : str
        Columns 1-72.
    """

    section: str
    number: int
    text: str

    @property
    def name(self) -> str:
        """``D0000012``: how the messages name this line."""
        return line_name(self.section, self.number)


@dataclass(frozen=True)
class Sections:
    """The records of an IGES file, by section, each in sequence order.

    Attributes
    ----------
    source : str
        The file name, used in every message.
    start, glob, directory, parameter : tuple of Record
    terminate : Record
    """

    source: str
    start: tuple[Record, ...]
    glob: tuple[Record, ...]
    directory: tuple[Record, ...]
    parameter: tuple[Record, ...]
    terminate: Record

    def error(self, record: Record | str | None, problem: str) -> IgesError:
        """An :class:`IgesError` naming this file and ``record`` (a Record or a line name)."""
        return file_error(self.source, record, problem)


def file_error(source: str, record: Record | str | None, problem: str) -> IgesError:
    """``IgesError("case3.igs: line D0000012: <problem>")``; without a record, no line."""
    if record is None:
        return IgesError(f"{source}: {problem}")
    name = record.name if isinstance(record, Record) else record
    return IgesError(f"{source}: line {name}: {problem}")


def split_sections(text: str, source: str) -> Sections:
    """Check the record structure of an IGES file and group its records by section.

    Parameters
    ----------
    text : str
        The whole file, decoded one byte per character (latin-1), so columns are bytes.
    source : str
        The file name for messages.

    Raises
    ------
    IgesError
        Empty file; binary or compressed IGES; a record of the wrong length; an unknown
        section letter; sections out of order or missing; a gap in the sequence numbers;
        Terminate counts that disagree with the file.
    """
    lines = _LINE_BREAK.split(text)
    while lines and not lines[-1].replace("\x1a", "").strip():
        lines.pop()
    if not lines:
        raise file_error(source, None, "the file is empty; export the measurement again as IGES")
    if "\x00" in text:
        bad_line = next(k for k, line in enumerate(lines, start=1) if "\x00" in line)
        raise file_error(
            source,
            None,
            f"line {bad_line} of the file holds a NUL byte: this is a binary file, not ASCII IGES; export it "
            "as fixed 80-column ASCII IGES",
        )
    _refuse_compressed_or_binary(lines[0], source)
    records: list[Record] = []
    for index, line in enumerate(lines, start=1):
        records.append(_parse_record(line, index, source, records[-1] if records else None))
    by_section = _group_in_order(records, source)
    for letter in "SGT":
        if not by_section[letter]:
            raise _missing_section(letter, records, source)
    if len(by_section["T"]) != 1:
        raise file_error(
            source,
            by_section["T"][1],
            "a second Terminate line; an IGES file ends with exactly one T line",
        )
    sections = Sections(
        source=source,
        start=tuple(by_section["S"]),
        glob=tuple(by_section["G"]),
        directory=tuple(by_section["D"]),
        parameter=tuple(by_section["P"]),
        terminate=by_section["T"][0],
    )
    _check_terminate_counts(sections)
    return sections


def _refuse_compressed_or_binary(first_line: str, source: str) -> None:
    flag = first_line[72:73]
    if flag == "C":
        raise file_error(
            source,
            "C0000001",
            "compressed ASCII IGES (form C) is not supported; export the file as fixed 80-column "
            "ASCII IGES (the usual form)",
        )
    if flag == "B":
        raise file_error(
            source,
            "B0000001",
            "binary IGES is not supported; export the file as fixed 80-column ASCII IGES",
        )


def _parse_record(line: str, index: int, source: str, previous: Record | None) -> Record:
    where = f"line {index} of the file" + (f" (after {previous.name})" if previous else "")
    if len(line) > RECORD_LENGTH:
        if line[RECORD_LENGTH:].strip(" \t"):
            raise file_error(
                source,
                None,
                f"{where} has {len(line)} columns, and text after column 80; IGES records are exactly "
                "80 columns: the file was edited or is not IGES",
            )
        line = line[:RECORD_LENGTH]
    if len(line) < RECORD_LENGTH:
        label = _record_label(line, previous)
        problem = (
            f"the record is {len(line)} columns long, IGES records are exactly 80; the file is "
            "truncated or was edited: export it again"
        )
        raise file_error(source, label, problem) if label else file_error(source, None, f"{where}: {problem}")
    section, sequence = line[72], line[73:80]
    if section not in _SECTION_ORDER:
        raise file_error(
            source,
            None,
            f"{where} has {section!r} in column 73, expected a section letter S, G, D, P or T; "
            "the file is not fixed-format IGES or was edited",
        )
    if not _SEQUENCE.fullmatch(sequence):
        raise file_error(
            source,
            None,
            f"{where} (section {section}) has {sequence!r} in columns 74-80, expected a sequence number",
        )
    return Record(section=section, number=int(sequence), text=line[:72])


def _record_label(line: str, previous: Record | None) -> str | None:
    """The line name a short record ends with (``D0000012``), if it is the one expected there.

    Only a name that follows the previous record (the next number of its section, or line 1
    of a later section) is trusted: a record cut at its end has lost digits of its own.
    """
    match = re.search(r"([SGDPT]) *([0-9]{1,7})$", line)
    if not match:
        return None
    section, number = match.group(1), int(match.group(2))
    if previous is None:
        expected = number == 1
    elif section == previous.section:
        expected = number == previous.number + 1
    else:
        expected = number == 1 and _SECTION_ORDER.index(section) > _SECTION_ORDER.index(previous.section)
    return line_name(section, number) if expected else None


def _group_in_order(records: list[Record], source: str) -> dict[str, list[Record]]:
    by_section: dict[str, list[Record]] = {letter: [] for letter in _SECTION_ORDER}
    current = 0
    for record in records:
        position = _SECTION_ORDER.index(record.section)
        if position < current:
            raise file_error(
                source,
                record,
                f"a {_SECTION_NAMES[record.section]} line after the "
                f"{_SECTION_NAMES[_SECTION_ORDER[current]]} section; the sections must come in the "
                "order S, G, D, P, T",
            )
        current = position
        lines = by_section[record.section]
        expected = len(lines) + 1
        if record.number != expected:
            raise file_error(
                source,
                record,
                f"sequence number {record.number} where {expected} was expected; a line is missing, "
                "doubled or out of order: export the file again",
            )
        lines.append(record)
    return by_section


def _missing_section(letter: str, records: list[Record], source: str) -> IgesError:
    """The error for a missing S, G or T section, naming the line where it should be."""
    name = _SECTION_NAMES[letter]
    position = _SECTION_ORDER.index(letter)
    following = next((r for r in records if _SECTION_ORDER.index(r.section) > position), None)
    if letter == "T":
        return file_error(
            source,
            records[-1],
            "no Terminate (T) line after this last line; the file is truncated: export it again",
        )
    if following is None:
        return file_error(
            source,
            records[-1],
            f"the file ends after this line without a {name} ({letter}) section; the file is truncated: "
            "export it again",
        )
    return file_error(
        source,
        following,
        f"no {name} ({letter}) section before this {_SECTION_NAMES[following.section]} line; this is not "
        "an IGES file, or its start is missing",
    )


def _check_terminate_counts(sections: Sections) -> None:
    text = sections.terminate.text
    actual = {
        "S": len(sections.start),
        "G": len(sections.glob),
        "D": len(sections.directory),
        "P": len(sections.parameter),
    }
    for k, letter in enumerate("SGDP"):
        field = text[8 * k : 8 * k + 8]
        if field[:1] != letter or not _SEQUENCE.fullmatch(field[1:]):
            raise sections.error(
                sections.terminate,
                f"columns {8 * k + 1}-{8 * k + 8} hold {field!r}, expected {letter} and the number of "
                f"{_SECTION_NAMES[letter]} lines",
            )
        declared = int(field[1:])
        if declared != actual[letter]:
            raise sections.error(
                sections.terminate,
                f"the Terminate line counts {declared} {_SECTION_NAMES[letter]} lines, the file has "
                f"{actual[letter]}; the file is truncated or was edited: export it again",
            )
