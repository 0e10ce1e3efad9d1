"""Write measurements and results as IGES 5.3 fixed 80-column files, in millimetres.

:class:`IgesDocument` collects entities and lays out the five sections; the two writers
build on it:

- :func:`write_measurement_iges`: every mark as a point (116) with a Name property
  (406 form 15) ``part.mark`` and/or a short label ``S<part number>M<mark>``, all load cases
  in one file (the entity subscript number is the load case) or one file per load case;
- :func:`write_result_iges`: every joint centre as a named point, every axis as a named line
  (110) through the joint, optionally the marks of every part in the reference load case.

Formatting is apart from writing: :func:`measurement_iges_text` and :func:`result_iges_text`
give the file as text (one character per byte), so a caller can format several outputs of a
run and write them all or nothing; the writers write that text atomically.

Reals are written with the shortest decimal form that reads back to the same float, so a
write-read round trip is exact. Strings are UTF-8, their Hollerith counts in bytes.
"""

from __future__ import annotations

import os
import re
import textwrap
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path
from typing import Any, Literal

import numpy as np

from ...errors import MeasurementError, MechanismError
from ...measurement import Measurement
from .._atomic import atomic_write_bytes

__all__ = [
    "IgesDocument",
    "measurement_iges_text",
    "result_iges_text",
    "write_measurement_iges",
    "write_result_iges",
]

PathLike = str | os.PathLike[str]
_PARAMETER_WIDTH, _GLOBAL_WIDTH, _START_WIDTH = 64, 72, 72
_LABEL_WIDTH, _MAX_SUBSCRIPT = 8, 99_999_999
_IGES_5_3 = 11
_MM = 2
# Directory Entry colour numbers of IGES: 2 red, 3 green, 4 blue.
_RED, _GREEN, _BLUE = 2, 3, 4
_NAME_STATUS = "00010000"  # a Name property is physically dependent on the entity it names
# A line break in a string would break the 80-column records; a NUL makes the file look binary.
_CONTROL = re.compile(r"[\x00-\x1f\x7f]")


@dataclass(frozen=True)
class _Entity:
    entity_type: int
    parameters: tuple[Any, ...]
    form: int
    label: str
    subscript: int
    color: int
    status: str


class IgesDocument:
    """An IGES file under construction: add entities, then take its :meth:`text`.

    Parameters
    ----------
    description : sequence of str
        Lines of the Start section (free text for people).
    file_name : str
        Recorded in the Global section.
    """

    def __init__(self, description: Sequence[str], file_name: str):
        self.description = list(description)
        self.file_name = file_name
        self._entities: list[_Entity] = []

    @property
    def next_pointer(self) -> int:
        """The Directory Entry pointer the next entity added will get."""
        return 2 * len(self._entities) + 1

    def add(
        self,
        entity_type: int,
        parameters: Sequence[Any],
        *,
        form: int = 0,
        label: str = "",
        subscript: int = 0,
        color: int = 0,
        status: str = "00000000",
    ) -> int:
        """Add an entity; ``parameters`` are ints, floats (written as reals) and strings.

        Returns
        -------
        int
            Its Directory Entry pointer, for other entities to point at.
        """
        label_bytes = label.encode("utf-8")
        if len(label_bytes) > _LABEL_WIDTH or not label.isascii() or label != label.strip():
            raise ValueError(f"IGES entity label {label!r}: at most 8 ASCII characters, no outer blanks")
        if not 0 <= subscript <= _MAX_SUBSCRIPT:
            raise ValueError(f"IGES entity subscript {subscript}: must be between 0 and {_MAX_SUBSCRIPT}")
        self._entities.append(_Entity(entity_type, tuple(parameters), form, label, subscript, color, status))
        return self.next_pointer - 2

    def add_named(self, entity_type: int, parameters: Sequence[Any], name: str | None, **fields: Any) -> int:
        """Add an entity with a Name property (406 form 15) when ``name`` is given.

        ``parameters`` are the entity's own; the pointer groups (no associativity, one
        property) are appended.
        """
        if name is None:
            return self.add(entity_type, parameters, **fields)
        name_pointer = self.add(406, [1, name], form=15, status=_NAME_STATUS)
        return self.add(entity_type, [*parameters, 0, 1, name_pointer], **fields)

    def text(self, max_coordinate: float = 1000.0) -> str:
        """The whole file; each character stands for one byte (UTF-8 bytes as latin-1)."""
        start = [
            line
            for text in self.description
            for line in _wrap(_bytes_as_text(_CONTROL.sub("?", text)), _START_WIDTH)
        ]
        glob = _free_format(self._global_parameters(max_coordinate), _GLOBAL_WIDTH)
        directory: list[str] = []
        parameter: list[str] = []
        for k, entity in enumerate(self._entities):
            pointer = 2 * k + 1
            chunks = _free_format([entity.entity_type, *entity.parameters], _PARAMETER_WIDTH)
            first = len(parameter) + 1
            parameter += [f"{chunk:<64} {pointer:7d}" for chunk in chunks]
            directory += _directory_lines(entity, first, len(chunks))
        sections = [("S", start or [""]), ("G", glob), ("D", directory), ("P", parameter)]
        lines = [
            f"{text:<72}{letter}{n:07d}" for letter, texts in sections for n, text in enumerate(texts, 1)
        ]
        counts = "".join(f"{letter}{len(texts):7d}" for letter, texts in sections)
        lines.append(f"{counts:<72}T0000001")
        return "\n".join(lines) + "\n"

    def write(self, path: PathLike, max_coordinate: float = 1000.0) -> None:
        """Write the file atomically (complete or not at all)."""
        atomic_write_bytes(path, self.text(max_coordinate).encode("latin-1"))

    def _global_parameters(self, max_coordinate: float) -> list[Any]:
        stamp = datetime.now(UTC).strftime("%Y%m%d.%H%M%S")
        file_name = _CONTROL.sub("_", self.file_name)
        return [
            ",",  # 1 parameter delimiter
            ";",  # 2 record delimiter
            Path(file_name).stem,  # 3 product identification from the sender
            file_name,  # 4 file name
            "hardpoints",  # 5 native system
            "hardpoints IGES writer",  # 6 preprocessor version
            32,  # 7 bits of an integer
            38,  # 8 single precision: max power of ten
            6,  # 9 single precision: significant digits
            308,  # 10 double precision: max power of ten
            15,  # 11 double precision: significant digits
            Path(file_name).stem,  # 12 product identification for the receiver
            1.0,  # 13 model space scale: full size
            _MM,  # 14 unit flag: millimetres
            "MM",  # 15 unit name
            1,  # 16 line weight gradations
            1.0,  # 17 width of the heaviest line, mm
            stamp,  # 18 date and time the file was made
            1e-9,  # 19 minimum intended resolution, mm
            float(max_coordinate),  # 20 approximate largest coordinate, mm
            "",  # 21 author
            "",  # 22 organisation
            _IGES_5_3,  # 23 IGES version 5.3
            0,  # 24 drafting standard: none
            stamp,  # 25 date and time the model was made
        ]


def _directory_lines(entity: _Entity, first: int, count: int) -> list[str]:
    first_line = f"{entity.entity_type:8d}{first:8d}{0:8d}{0:8d}{0:8d}{0:8d}{0:8d}{0:8d}{entity.status:>8}"
    second_line = (
        f"{entity.entity_type:8d}{0:8d}{entity.color:8d}{count:8d}{entity.form:8d}{'':8}{'':8}"
        f"{entity.label:>8}{entity.subscript:8d}"
    )
    return [first_line, second_line]


# ---------------------------------------------------------------------- free format
def format_real(value: float | np.floating) -> str:
    """A real as IGES writes it: shortest round-trip digits, a decimal point, ``E`` exponent."""
    value = float(value)
    if not np.isfinite(value):
        raise ValueError(f"cannot write {value} to IGES: coordinates must be finite")
    mantissa, _, exponent = repr(value).partition("e")
    if "." not in mantissa:
        mantissa += "."
    return mantissa + (f"E{exponent}" if exponent else "")


def _format(value: Any) -> str:
    if isinstance(value, bool):
        raise TypeError("IGES has no boolean parameter; write 0 or 1")
    if isinstance(value, int | np.integer):
        return str(int(value))
    if isinstance(value, float | np.floating):
        return format_real(value)
    if isinstance(value, str):
        if _CONTROL.search(value):
            raise ValueError(f"cannot write {value!r} to IGES: a string cannot hold a control character")
        encoded = _bytes_as_text(value)
        return f"{len(encoded)}H{encoded}" if encoded else ""
    raise TypeError(f"cannot write {value!r} as an IGES parameter")


def _bytes_as_text(text: str) -> str:
    """UTF-8 bytes of ``text``, one character per byte, so columns and Hollerith counts are bytes."""
    return text.encode("utf-8").decode("latin-1")


def _free_format(values: Sequence[Any], width: int) -> list[str]:
    """Parameters joined by ``,`` and ended by ``;``, cut into lines of ``width`` columns.

    A parameter goes on the next line when it does not fit the rest of this one; one longer
    than a line (a long string) fills every line to the last column, so the reader, which
    pads lines to ``width``, puts it back together unchanged.
    """
    pieces = [_format(v) + ("," if k < len(values) - 1 else ";") for k, v in enumerate(values)]
    lines = [""]
    for piece in pieces:
        if len(lines[-1]) + len(piece) <= width:
            lines[-1] += piece
            continue
        if len(piece) <= width:
            lines.append(piece)
            continue
        while piece:
            room = width - len(lines[-1])
            if room == 0:
                lines.append("")
                room = width
            lines[-1] += piece[:room]
            piece = piece[room:]
    return lines


def _wrap(text: str, width: int) -> list[str]:
    """Start-section text cut into lines at blanks where it can be."""
    return textwrap.wrap(text, width, break_on_hyphens=False) or [""]


# ---------------------------------------------------------------------- measurements
def measurement_iges_text(
    measurement: Measurement,
    *,
    names: bool = True,
    labels: bool = True,
    part_numbers: Mapping[int, str] | None = None,
    file_name: str = "measurement.igs",
) -> str:
    """A measurement as one IGES file holding every load case, as text, without writing it.

    The layout of ``write_measurement_iges(..., layout="one-file")``: formatting is apart
    from writing, so several outputs of one run can be formatted first and then written
    all or nothing.

    Parameters
    ----------
    measurement : Measurement
        Every measured mark is written (NaN marks are left out).
    names : bool
        Give every point a Name property (406 form 15) ``part.mark``.
    labels : bool
        Give every point the Directory Entry label ``S<part number>M<mark>``; needs numeric
        mark labels (``"1"``, ``"12"``).
    part_numbers : dict of int to str, optional
        Part number -> part name for the labels; parts are numbered 1, 2, ... in measurement
        order if omitted.
    file_name : str
        The file name recorded in the Global section (the writers give the real one).

    Returns
    -------
    str
        The whole file, lines ended by LF. Each character stands for one byte of the file
        (a non-ASCII Name is UTF-8 bytes, one latin-1 character each): write it with
        ``text.encode("latin-1")``, which for ASCII text is also its UTF-8.

    Raises
    ------
    MeasurementError
        A mark label or part name that cannot be written as asked (see
        :func:`write_measurement_iges`).
    """
    numbers, identities = _identities(measurement, names, labels, part_numbers)
    subscripts = _subscripts_for(measurement.load_cases)
    document = IgesDocument(_describe(measurement, numbers, subscripts), file_name)
    for case, part, mark, x, y, z in measurement.records():
        name, label = identities[part, mark]
        document.add_named(116, [x, y, z, 0], name, label=label, subscript=subscripts[case])
    return document.text(_largest(measurement))


def write_measurement_iges(
    measurement: Measurement,
    path: PathLike,
    *,
    names: bool = True,
    labels: bool = True,
    part_numbers: Mapping[int, str] | None = None,
    layout: Literal["one-file", "per-file"] = "one-file",
) -> list[Path]:
    """Write a measurement as IGES points, in millimetres.

    Parameters
    ----------
    measurement : Measurement
        Every measured mark is written (NaN marks are left out).
    path : str or path-like
        The file (``layout="one-file"``), or the directory that gets one
        ``<load case>.igs`` per load case (``layout="per-file"``; created if needed).
    names : bool
        Give every point a Name property (406 form 15) ``part.mark``.
    labels : bool
        Give every point the Directory Entry label ``S<part number>M<mark>``; needs numeric
        mark labels (``"1"``, ``"12"``).
    part_numbers : dict of int to str, optional
        Part number -> part name for the labels; parts are numbered 1, 2, ... in measurement
        order if omitted. The Start section lists the numbers either way.
    layout : {"one-file", "per-file"}
        One file holding every load case, the entity subscript number being the load case
        (the load-case labels themselves if they are all integers like ``"0"``, ``"12"``,
        else 1, 2, ... in order, listed in the Start section); or one file per load case.

    Returns
    -------
    list of Path
        The files written.

    Raises
    ------
    MeasurementError
        A mark label that cannot be written as asked (a dot in it with ``names``, not a
        number with ``labels``), a part or mark with a control character (a line break) in
        it, or a load-case label that cannot be a file name. Every file is formatted before
        the first is written, so such an error leaves no file behind; each file is written
        atomically (complete or not at all).

    See Also
    --------
    measurement_iges_text : the one-file layout as text, to write yourself.
    """
    if layout not in ("one-file", "per-file"):
        raise ValueError(f"unknown IGES layout {layout!r}; use 'one-file' or 'per-file'")
    path = Path(path)
    if layout == "one-file":
        text = measurement_iges_text(
            measurement, names=names, labels=labels, part_numbers=part_numbers, file_name=path.name
        )
        atomic_write_bytes(path, text.encode("latin-1"))
        return [path]
    numbers, identities = _identities(measurement, names, labels, part_numbers)
    largest = _largest(measurement)
    texts: list[tuple[Path, str]] = []
    for case in measurement.load_cases:
        file = path / f"{_file_stem(case)}.igs"
        document = IgesDocument(_describe(measurement, numbers, None, case), file.name)
        for row_case, part, mark, x, y, z in measurement.records():
            if row_case == case:
                name, label = identities[part, mark]
                document.add_named(116, [x, y, z, 0], name, label=label)
        texts.append((file, document.text(largest)))
    path.mkdir(parents=True, exist_ok=True)
    for file, text in texts:
        atomic_write_bytes(file, text.encode("latin-1"))
    return [file for file, _ in texts]


def _identities(
    measurement: Measurement, names: bool, labels: bool, part_numbers: Mapping[int, str] | None
) -> tuple[dict[str, int], dict[tuple[str, str], tuple[str | None, str]]]:
    """Part numbers, and (part, mark) -> (Name or None, label or "")."""
    if not (names or labels):
        raise ValueError("names and labels are both off; an IGES point needs an identity")
    numbers = _part_numbers_for(measurement, part_numbers) if labels else {}
    identities = {
        (part, mark): (
            _name_of(part, mark) if names else None,
            _label_of(numbers, part, mark) if labels else "",
        )
        for p, part in enumerate(measurement.parts)
        for mark in measurement.marks[p]
    }
    return numbers, identities


def _largest(measurement: Measurement) -> float:
    """The largest coordinate (mm), at least 1, for the Global section."""
    finite = np.abs(measurement.points[np.isfinite(measurement.points)])
    return float(finite.max(initial=1.0))


def _name_of(part: str, mark: str) -> str:
    if "." in mark or not mark or not part:
        raise MeasurementError(
            f"mark {mark!r} of part {part!r}: a Name part.mark needs a part and a mark label without a "
            "dot; rename the mark or write labels only (names=False)"
        )
    _refuse_control(part, mark)
    return f"{part}.{mark}"


def _refuse_control(part: str, mark: str) -> None:
    if _CONTROL.search(part + mark):
        raise MeasurementError(
            f"mark {mark!r} of part {part!r}: a control character (a line break, a tab...) cannot be "
            "written in an IGES Name; rename the part or the mark"
        )


def _label_of(numbers: Mapping[str, int], part: str, mark: str) -> str:
    label = f"S{numbers[part]}M{mark}"
    if not re.fullmatch(r"0|[1-9][0-9]*", mark) or len(label) > _LABEL_WIDTH:
        raise MeasurementError(
            f"mark {mark!r} of part {part!r} cannot be written as a short label S<part>M<mark> of at most 8 "
            "characters (the mark must be a number like 1 or 12); write Names only (labels=False)"
        )
    return label


def _part_numbers_for(measurement: Measurement, part_numbers: Mapping[int, str] | None) -> dict[str, int]:
    if part_numbers is None:
        return {part: k for k, part in enumerate(measurement.parts, start=1)}
    numbers = {part: number for number, part in part_numbers.items()}
    missing = [part for part in measurement.parts if part not in numbers]
    if missing:
        raise MeasurementError(
            f"part {missing[0]!r} has no part number for its short labels; add it to part_numbers "
            "(the [parts] table of the mechanism file)"
        )
    return numbers


def _subscripts_for(load_cases: Sequence[str]) -> dict[str, int]:
    """Load case -> subscript: the labels themselves if all are integers 0..99999999, else 1, 2, ..."""
    if all(re.fullmatch(r"0|[1-9][0-9]{0,7}", case) for case in load_cases):
        return {case: int(case) for case in load_cases}
    return {case: k for k, case in enumerate(load_cases, start=1)}


def _file_stem(case: str) -> str:
    if not case or case in (".", "..") or re.search(r'[\\/:*?"<>|\x00-\x1f]', case):
        raise MeasurementError(
            f"load case {case!r} cannot be a file name; rename the load case or write one file "
            "(layout='one-file')"
        )
    return case


def _describe(
    measurement: Measurement,
    numbers: Mapping[str, int],
    subscripts: Mapping[str, int] | None,
    case: str | None = None,
) -> list[str]:
    lines = ["hardpoints measurement: CMM marks as points (entity 116), lengths in millimetres."]
    if case is not None:
        lines.append(f"load case {case} (reference load case: {measurement.reference})")
    else:
        lines.append(f"entity subscript = load case; reference load case: {measurement.reference}")
        assert subscripts is not None  # given for the file of every load case
        lines += [f"  load case {subscript} = {label}" for label, subscript in subscripts.items()]
    if numbers:
        lines.append("labels S<part>M<mark>, parts:")
        lines += [f"  part {number} = {part}" for part, number in numbers.items()]
    return lines


# ---------------------------------------------------------------------- results
def result_iges_text(
    result: Any,
    *,
    measurement: Measurement | None = None,
    axis_length_mm: float = 100.0,
    file_name: str = "result.igs",
) -> str:
    """Identified joints as IGES text, without writing it (the layout of :func:`write_result_iges`).

    Parameters
    ----------
    result : Result
        Anything with ``joints``: objects with ``name``, ``location`` ((3,) mm or None),
        ``axis`` and ``axis2`` ((3,) or None).
    measurement : Measurement, optional
        Also give the marks of every part in its reference load case, named ``part.mark``.
    axis_length_mm : float
        Length of the line drawn for every axis, centred on the joint.
    file_name : str
        The file name recorded in the Global section.

    Returns
    -------
    str
        The whole file; each character stands for one byte (write it with
        ``text.encode("latin-1")``, see :func:`measurement_iges_text`).

    Raises
    ------
    ValueError
        ``axis_length_mm`` is not a positive finite number.
    MechanismError
        A joint name with a control character (a line break) in it.
    MeasurementError
        A part or mark name with a control character in it.
    """
    if not 0 < axis_length_mm < np.inf:
        raise ValueError(f"axis_length_mm must be a positive number, got {axis_length_mm}")
    document = IgesDocument([], file_name)
    left_out: list[str] = []
    largest = 1.0
    for joint in result.joints:
        if _CONTROL.search(str(joint.name)):
            raise MechanismError(
                f"joint {joint.name!r}: a control character (a line break, a tab...) cannot be written in "
                "an IGES Name; rename the joint"
            )
        location = _finite_vector(getattr(joint, "location", None))
        if location is None:
            if getattr(joint, "location", None) is not None:
                left_out.append(f"{joint.name}: location not finite")
        else:
            document.add_named(116, [*location, 0], joint.name, color=_RED)
            largest = max(largest, float(np.abs(location).max()))
        for attribute in ("axis", "axis2"):
            raw = getattr(joint, attribute, None)
            axis = _finite_vector(raw)
            if raw is None:
                continue
            if axis is None or location is None or not np.linalg.norm(axis) > 0:
                reason = "no location" if location is None else "no finite direction"
                left_out.append(f"{joint.name}.{attribute}: {reason}")
                continue
            half = 0.5 * axis_length_mm * axis / np.linalg.norm(axis)
            ends = [*(location - half), *(location + half)]
            document.add_named(110, ends, f"{joint.name}.{attribute}", color=_BLUE)
    if measurement is not None:
        reference = measurement.reference
        for case, part, mark, x, y, z in measurement.records():
            if case == reference:
                _refuse_control(part, mark)
                document.add_named(116, [x, y, z, 0], f"{part}.{mark}", color=_GREEN)
                largest = max(largest, abs(x), abs(y), abs(z))
    document.description = [
        "hardpoints result: joint centres (red points), axes (blue lines, "
        f"{format_real(axis_length_mm)} mm, centred on the joint), lengths in millimetres.",
        *(
            [f"marks of the reference load case {measurement.reference} (green points)"]
            if measurement
            else []
        ),
        *(f"not drawn: {item}" for item in left_out),
    ]
    return document.text(largest)


def write_result_iges(
    result: Any,
    path: PathLike,
    *,
    axis_length_mm: float = 100.0,
    measurement: Measurement | None = None,
) -> Path:
    """Write identified joints as IGES, in millimetres, to open beside the car's CAD model.

    Parameters
    ----------
    result : Result
        Anything with ``joints``: objects with ``name``, ``location`` ((3,) mm or None),
        ``axis`` and ``axis2`` ((3,) or None).
    path : str or path-like
    axis_length_mm : float
        Length of the line drawn for every axis, centred on the joint.
    measurement : Measurement, optional
        Also write the marks of every part in its reference load case, named ``part.mark``.

    Returns
    -------
    Path

    Notes
    -----
    A joint centre is a red point named after the joint; its axes are blue lines named
    ``<joint>.axis`` and ``<joint>.axis2``; marks are green points. An axis without a
    location (a prismatic joint) or a non-finite figure is not drawn; the Start section
    lists what was left out. The file is written atomically (complete or not at all).

    See Also
    --------
    result_iges_text : the same as text, to write yourself.
    """
    path = Path(path)
    text = result_iges_text(
        result, measurement=measurement, axis_length_mm=axis_length_mm, file_name=path.name
    )
    atomic_write_bytes(path, text.encode("latin-1"))
    return path


def _finite_vector(value: Any) -> np.ndarray | None:
    if value is None:
        return None
    vector = np.asarray(value, dtype=float).reshape(-1)
    if vector.shape != (3,) or not np.isfinite(vector).all():
        return None
    return vector
