"""Layer 2: free-format parameters, and the Global section they start with.

The Global section (columns 1-72 of the G lines) and each entity's Parameter Data (columns
1-64 of its P lines) are parameters separated by the *parameter delimiter* and ended by the
*record delimiter*; text after the record delimiter is a comment. The Global section
declares both delimiters in its first two parameters (default ``,`` and ``;``): a Global
section starting ``,,`` keeps the defaults, one starting ``1H/`` ``/`` ``1H#`` ``/`` (written
together: ``1H//1H#/``) declares ``/`` and ``#``; a declared delimiter is followed at once by
the parameter delimiter.

A parameter is

- empty (defaulted): blanks only; the entity definition says what it means;
- a Hollerith string ``nHxxx``: exactly ``n`` characters after the ``H``, delimiters and
  blanks included (``8HS1,M1;L2`` is the one string ``S1,M1;L2``); it may run on to the
  next line, whose text continues it column for column;
- a number: an integer ``-12``, or a real ``1.5``, ``1.E-3``, ``1.5D2`` (``D``: double
  precision exponent). Blanks around a number are ignored.

Every parameter keeps the line it started on, so messages point at the right line. No
number is converted before its length is bounded: a Hollerith count longer than the data
that follows it, or an integer of more than 18 digits, is an error, never a conversion of
thousands of digits (Python's ``int`` refuses more than 4300).
"""

from __future__ import annotations

import functools
import math
import re
from collections.abc import Callable, Sequence
from dataclasses import dataclass

from ._errors import IgesError, shown
from ._records import Record, Sections

__all__ = [
    "DEFAULT_PARAMETER_DELIMITER",
    "DEFAULT_RECORD_DELIMITER",
    "GlobalSection",
    "Parameter",
    "ParameterReader",
    "parse_global",
    "split_parameters",
]

DEFAULT_PARAMETER_DELIMITER = ","
DEFAULT_RECORD_DELIMITER = ";"

_HOLLERITH = re.compile(r" *([0-9]+)H")
_INTEGER = re.compile(r"[+-]?[0-9]+")
_REAL = re.compile(r"[+-]?([0-9]+\.?[0-9]*|\.[0-9]+)([EeDd][+-]?[0-9]+)?")
_FORBIDDEN_DELIMITERS = set("0123456789+-.EeDdH ")
#: An IGES integer is 32 (at most 64) bits: 18 digits always fit; more is damage, not a count.
MAX_INTEGER_DIGITS = 18
#: Global parameter 13 (model space / real world) outside this range is nonsense, not a scale.
SCALE_RANGE = (1e-6, 1e6)

# Unit flag (Global parameter 14) -> (millimetres per unit, names parameter 15 may give).
UNITS: dict[int, tuple[float, tuple[str, ...]]] = {
    1: (25.4, ("IN", "INCH", "INCHES")),
    2: (1.0, ("MM", "MILLIMETER", "MILLIMETRE", "MILLIMETERS", "MILLIMETRES")),
    4: (304.8, ("FT", "FOOT", "FEET")),
    5: (1_609_344.0, ("MI", "MILE", "MILES")),
    6: (1000.0, ("M", "METER", "METRE", "METERS", "METRES")),
    7: (1_000_000.0, ("KM", "KILOMETER", "KILOMETRE", "KILOMETERS", "KILOMETRES")),
    8: (0.0254, ("MIL", "MILS")),
    9: (0.001, ("UM", "MICRON", "MICRONS", "MICROMETER", "MICROMETRE")),
    10: (10.0, ("CM", "CENTIMETER", "CENTIMETRE", "CENTIMETERS", "CENTIMETRES")),
    11: (2.54e-5, ("UIN", "MICROINCH", "MICROINCHES")),
}
NAMED_UNIT_FLAG = 3  # "the unit is the one named by parameter 15"


@dataclass(frozen=True)
class Parameter:
    """One free-format parameter.

    Attributes
    ----------
    text : str
        The characters of the parameter, blanks around a number removed; the content of a
        string. Empty when defaulted.
    is_string : bool
        True for a Hollerith string.
    record : Record
        The line the parameter starts on.
    """

    text: str
    is_string: bool
    record: Record

    @property
    def defaulted(self) -> bool:
        """True for an empty parameter (a zero-length string ``0H`` is not defaulted)."""
        return not self.is_string and self.text == ""


def split_parameters(
    records: Sequence[Record],
    width: int,
    parameter_delimiter: str,
    record_delimiter: str,
    sections: Sections,
    what: str,
) -> list[Parameter]:
    """Split the free-format text of ``records`` (columns 1-``width``) into parameters.

    Parameters
    ----------
    records : sequence of Record
        The lines, in order; their first ``width`` columns are concatenated.
    width : int
        72 for the Global section, 64 for Parameter Data.
    parameter_delimiter, record_delimiter : str
    sections : Sections
        For messages.
    what : str
        What is being read, for messages (``"the Global section"``).

    Raises
    ------
    IgesError
        A Hollerith string that runs past the end, text between a string and the next
        delimiter, or no record delimiter at the end.
    """
    text = "".join(record.text[:width].ljust(width) for record in records)

    def record_at(position: int) -> Record:
        index = min(position // width, len(records) - 1)
        return records[index]

    parameters: list[Parameter] = []
    position = 0
    while True:
        if position >= len(text):
            raise sections.error(
                records[-1],
                f"{what} ends without the record delimiter {record_delimiter!r}; the data is truncated "
                "or the delimiter is wrong",
            )
        parameter, position = _next_parameter(
            text, position, parameter_delimiter, record_delimiter, record_at, sections, what
        )
        parameters.append(parameter)
        delimiter = text[position]
        position += 1
        if delimiter == record_delimiter:
            return parameters


def _next_parameter(
    text: str,
    position: int,
    parameter_delimiter: str,
    record_delimiter: str,
    record_at: Callable[[int], Record],
    sections: Sections,
    what: str,
) -> tuple[Parameter, int]:
    """Read the parameter at ``position``; return it and the position of its delimiter."""
    record = record_at(position)
    hollerith = _HOLLERITH.match(text, position)
    if hollerith:
        digits = hollerith.group(1)
        begin = hollerith.end()
        available = len(text) - begin
        # Compare lengths first: a count of thousands of digits is never converted.
        if len(digits.lstrip("0")) > len(str(available)) or int(digits) > available:
            if len(digits) <= 20:
                announced = f"the string {digits}H... in {what} announces {digits} characters"
            else:
                announced = (
                    f"the string {digits[:10]}...H... in {what} announces a {len(digits)}-digit number of "
                    "characters"
                )
            raise sections.error(
                record,
                f"{announced} but only {available} follow; the count before H must equal the string's length",
            )
        count = int(digits)
        end = begin + count
        after = end
        while after < len(text) and text[after] == " ":
            after += 1
        if after >= len(text) or text[after] not in (parameter_delimiter, record_delimiter):
            found = repr(text[after]) if after < len(text) else "the end of the data"
            raise sections.error(
                record_at(min(after, len(text) - 1)),
                f"the string {_as_hollerith(text[begin:end])} in {what} is followed by {found}, expected the "
                f"parameter delimiter {parameter_delimiter!r} or the record delimiter "
                f"{record_delimiter!r}; the count before H must equal the string's length",
            )
        return Parameter(text[begin:end], True, record), after
    delimiter = _delimiters(parameter_delimiter, record_delimiter).search(text, position)
    end = delimiter.start() if delimiter else len(text)
    if end >= len(text):
        raise sections.error(
            record_at(len(text) - 1),
            f"{what} ends without the record delimiter {record_delimiter!r}; the data is truncated or "
            "the delimiter is wrong",
        )
    return Parameter(text[position:end].strip(" "), False, record), end


@functools.cache
def _delimiters(parameter_delimiter: str, record_delimiter: str) -> re.Pattern[str]:
    """The pattern of either delimiter (a few pairs per run: cached)."""
    return re.compile(f"[{re.escape(parameter_delimiter)}{re.escape(record_delimiter)}]")


def _as_hollerith(string: str) -> str:
    """``7Hspindle`` for a message; a long or unprintable string is shown quoted and cut."""
    if len(string) <= 40 and string.isprintable():
        return f"{len(string)}H{string}"
    return f"{len(string)}H{shown(string, 40)}"


class ParameterReader:
    """Typed access to the parameters of one entity (or of the Global section).

    Parameters
    ----------
    parameters : list of Parameter
    sections : Sections
        For messages.
    what : str
        Names the entity in messages, e.g. ``"point (entity 116) at D0000003"``.
    fallback : Record
        The line to name when a parameter is missing altogether.
    """

    def __init__(self, parameters: list[Parameter], sections: Sections, what: str, fallback: Record):
        self.parameters = parameters
        self.sections = sections
        self.what = what
        self.fallback = fallback

    def __len__(self) -> int:
        return len(self.parameters)

    def error(self, index: int, problem: str) -> IgesError:
        """An error naming the line of parameter ``index`` (0-based) and the entity."""
        record = self.parameters[index].record if index < len(self.parameters) else self.fallback
        return self.sections.error(record, f"{self.what}, parameter {index + 1}: {problem}")

    def present(self, index: int) -> bool:
        """True when parameter ``index`` (0-based) exists and is not defaulted."""
        return index < len(self.parameters) and not self.parameters[index].defaulted

    def _absent(self, index: int, name: str, kind: str) -> IgesError:
        """The error for a parameter the record delimiter cut off (``116,1.,2.;`` has no Z)."""
        given = len(self.parameters)
        return self.error(
            index,
            f"the {name} is missing: the record ends after {given} parameter{'s' if given != 1 else ''}; "
            f"give {kind} (an empty parameter between two delimiters is read as its default)",
        )

    def real(
        self, index: int, default: float | None = None, name: str = "value", *, absent_ok: bool = True
    ) -> float:
        """Parameter ``index`` as a finite real.

        Parameters
        ----------
        index : int
            0-based.
        default : float, optional
            The value of a defaulted (empty) parameter, and of an absent one when
            ``absent_ok``; None makes the parameter required.
        name : str
            What the parameter is, for messages.
        absent_ok : bool
            False: a parameter cut off by the record delimiter is an error even with a
            default (a coordinate must be given, if only as an empty parameter).
        """
        if not absent_ok and index >= len(self.parameters):
            raise self._absent(index, name, "a number")
        if not self.present(index):
            if default is None:
                raise self.error(index, f"the {name} is missing; give a number")
            return default
        parameter = self.parameters[index]
        if parameter.is_string or not _REAL.fullmatch(parameter.text):
            raise self.error(
                index, f"the {name} is {self._shown(parameter)}, not a number; give a number such as 12.5"
            )
        value = float(parameter.text.replace("D", "E").replace("d", "e"))
        if not math.isfinite(value):
            number = parameter.text if len(parameter.text) <= 40 else shown(parameter.text, 40)
            raise self.error(index, f"the {name} {number} is too large for a double")
        return value

    def integer(self, index: int, default: int | None = None, name: str = "value") -> int:
        """Parameter ``index`` as an integer (at most 18 digits); ``default`` when empty or absent."""
        if not self.present(index):
            if default is None:
                raise self.error(index, f"the {name} is missing; give an integer")
            return default
        parameter = self.parameters[index]
        if parameter.is_string or not _INTEGER.fullmatch(parameter.text):
            raise self.error(index, f"the {name} is {self._shown(parameter)}, expected an integer")
        digits = len(parameter.text.lstrip("+-").lstrip("0"))
        if digits > MAX_INTEGER_DIGITS:
            raise self.error(
                index,
                f"the {name} {shown(parameter.text, 40)} has {digits} digits; an IGES integer has at most "
                f"{MAX_INTEGER_DIGITS}: the file is damaged",
            )
        return int(parameter.text)

    def string(self, index: int, default: str | None = None, name: str = "value") -> str:
        """Parameter ``index`` as a string; ``default`` when empty or absent (None: required)."""
        if index >= len(self.parameters) or self.parameters[index].defaulted:
            if default is None:
                raise self.error(index, f"the {name} is missing; give a string such as 4HNAME")
            return default
        parameter = self.parameters[index]
        if not parameter.is_string:
            raise self.error(
                index, f"the {name} is {shown(parameter.text)}, expected a Hollerith string such as 4HNAME"
            )
        return _decoded(parameter.text)

    @staticmethod
    def _shown(parameter: Parameter) -> str:
        """A parameter as the file has it, quoted and cut for a message."""
        if parameter.is_string:
            return repr(_as_hollerith(parameter.text))
        return shown(parameter.text)


def _decoded(text: str) -> str:
    """A string read one byte per character, as UTF-8 if it is valid UTF-8 (else as latin-1)."""
    try:
        return text.encode("latin-1").decode("utf-8")
    except UnicodeDecodeError:
        return text


@dataclass(frozen=True)
class GlobalSection:
    """What the Global section declares that matters for reading coordinates.

    Attributes
    ----------
    parameter_delimiter, record_delimiter : str
    unit_flag : int
        Global parameter 14 (1 inch, 2 millimetre, ... as IGES 5.3 numbers them).
    unit_name : str
        Global parameter 15, upper case ("" when defaulted).
    model_scale : float
        Global parameter 13: model space / real world (1.0 for full size).
    mm_per_unit : float
        Millimetres per model-space unit: the unit's size divided by the model scale.
    """

    parameter_delimiter: str
    record_delimiter: str
    unit_flag: int
    unit_name: str
    model_scale: float
    mm_per_unit: float


def parse_global(sections: Sections) -> GlobalSection:
    """Read the delimiters, the unit and the model scale of the Global section.

    Raises
    ------
    IgesError
        Bad delimiter declarations, an unknown unit flag, a unit name that contradicts the
        flag, a model scale that is not a positive number.
    """
    records = sections.glob
    text = "".join(record.text[:72].ljust(72) for record in records)
    parameter_delimiter, position = _declared_delimiter(
        text, 0, DEFAULT_PARAMETER_DELIMITER, None, records, sections, "parameter"
    )
    record_delimiter, position = _declared_delimiter(
        text, position, DEFAULT_RECORD_DELIMITER, parameter_delimiter, records, sections, "record"
    )
    if record_delimiter == parameter_delimiter:
        raise sections.error(
            records[0],
            f"the Global section declares {parameter_delimiter!r} as both the parameter and the record "
            "delimiter; they must differ",
        )
    consumed_lines = position // 72
    rest_records = records[consumed_lines:]
    if not rest_records:
        raise sections.error(
            records[-1], "the Global section ends after its delimiters, without the record delimiter"
        )
    rest = split_parameters(
        _shifted(rest_records, position - 72 * consumed_lines),
        72,
        parameter_delimiter,
        record_delimiter,
        sections,
        "the Global section",
    )
    reader = ParameterReader([_placeholder(records[0])] * 2 + rest, sections, "Global section", records[-1])
    model_scale = reader.real(12, 1.0, "model space scale")
    low, high = SCALE_RANGE
    if not low <= model_scale <= high:
        kind = "it must be positive" if not model_scale > 0.0 else f"hardpoints accepts {low:g} to {high:g}"
        raise sections.error(
            reader.parameters[12].record,
            f"Global parameter 13, the model space scale, is {model_scale}; {kind} (1.0 for full size, "
            "0.5 for a half-size model): fix the file's Global section or export it again",
        )
    unit_flag = reader.integer(13, 1, "unit flag")
    unit_name = reader.string(14, "", "unit name").strip().upper()
    mm = _unit_in_mm(unit_flag, unit_name, reader)
    return GlobalSection(
        parameter_delimiter=parameter_delimiter,
        record_delimiter=record_delimiter,
        unit_flag=unit_flag,
        unit_name=unit_name,
        model_scale=model_scale,
        mm_per_unit=mm / model_scale,
    )


def _placeholder(record: Record) -> Parameter:
    return Parameter("", False, record)


def _shifted(records: Sequence[Record], offset: int) -> list[Record]:
    """The records with the first ``offset`` columns of the first one blanked."""
    if not records:
        return []
    first = records[0]
    blanked = Record(first.section, first.number, " " * offset + first.text[offset:])
    return [blanked, *records[1:]]


def _declared_delimiter(
    text: str,
    position: int,
    default: str,
    parameter_delimiter: str | None,
    records: Sequence[Record],
    sections: Sections,
    which: str,
) -> tuple[str, int]:
    """Read Global parameter 1 or 2 at ``position``; return the delimiter and where parameter 2/3 starts.

    For parameter 1, ``parameter_delimiter`` is None: a declared ``1Hx`` is followed by ``x``
    itself, a defaulted parameter by the default ``,``.
    """
    record = records[min(position // 72, len(records) - 1)]
    while position < len(text) and text[position] == " ":
        position += 1
    follow = parameter_delimiter
    if text.startswith("1H", position):
        if position + 3 >= len(text):
            raise sections.error(record, f"the Global section is cut off in its {which} delimiter")
        declared = text[position + 2]
        if declared in _FORBIDDEN_DELIMITERS:
            raise sections.error(
                record,
                f"the Global section declares {declared!r} as the {which} delimiter; a delimiter cannot "
                "be a blank, a digit, a sign, a point, E, D or H",
            )
        follow = follow or declared
        after = text[position + 3]
        if after != follow:
            raise sections.error(
                record,
                f"the {which} delimiter 1H{declared} at the start of the Global section is followed by "
                f"{after!r}, expected the parameter delimiter {follow!r}",
            )
        return declared, position + 4
    follow = follow or DEFAULT_PARAMETER_DELIMITER
    if text[position : position + 1] != follow:
        found = text[position : position + 10].rstrip()
        raise sections.error(
            record,
            f"the Global section starts its {which} delimiter with {found!r}; expected 1H and the "
            f"delimiter, or {follow!r} for the default {default!r} (a Global section starts ,, or 1H,,1H;,)",
        )
    return default, position + 1


def _unit_in_mm(unit_flag: int, unit_name: str, reader: ParameterReader) -> float:
    """Millimetres per unit, from the unit flag and the unit name (Global parameters 14 and 15)."""
    if unit_flag == NAMED_UNIT_FLAG:
        for size, names in UNITS.values():
            if unit_name in names:
                return size
        raise reader.error(
            14,
            f"unit flag 3 says the unit name gives the unit, but {shown(unit_name)} is not a unit hardpoints "
            "knows; use IN, MM, FT, MI, M, KM, MIL, UM, CM or UIN",
        )
    if unit_flag not in UNITS:
        raise reader.error(
            13,
            f"unknown unit flag {unit_flag}; IGES 5.3 defines 1 (inch) to 11 (microinch), e.g. 2 for "
            "millimetres: fix the file's Global section or export it again",
        )
    size, names = UNITS[unit_flag]
    if unit_name and unit_name not in names:
        raise reader.error(
            14,
            f"the unit name {shown(unit_name)} contradicts unit flag {unit_flag} ({names[0]}); make them "
            f"agree (e.g. {unit_flag},{len(names[0])}H{names[0]})",
        )
    return size
