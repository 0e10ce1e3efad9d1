"""Layer 5: read measurements from IGES files.

Two load-case layouts:

- ``"per-file"``: one file per load case; the file stem is the load-case label (or
  ``load_case_labels[path]``). Entity subscript numbers must be 0 (blank).
- ``"one-file"``: one file holds every load case; the entity subscript number of a point is
  its load case, labelled ``str(subscript)`` (or ``load_case_labels[subscript]``), in
  increasing order.

``layout="auto"`` (the default) takes several files as one per load case, and a single file
as holding every load case if any of its points has a non-zero subscript, else as one load
case.
"""

from __future__ import annotations

import csv
import glob as globbing
import os
import re
import stat
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Literal

from ...measurement import Measurement
from ._entities import IgesModel, IgesPoint, read_model
from ._errors import IgesError, shown
from ._identity import IdentityResolver, MarkId
from ._records import split_sections

__all__ = [
    "expand_paths",
    "read_iges",
    "read_label_map_csv",
    "read_measurement_iges",
    "read_measurement_iges_text",
]

Layout = Literal["auto", "per-file", "one-file"]
_Case = tuple[str, str, list[IgesPoint]]  # (load-case label, file, points)
PathLike = str | os.PathLike[str]
IGES_SUFFIXES = (".igs", ".iges")
#: A measurement this sparse (slots = load cases x parts x marks per part, beyond both figures) is
#: not a CMM measurement of a few parts, and its dense array would not fit in memory.
_MAX_SLOTS, _MAX_SLOTS_PER_POINT = 10_000_000, 100
#: The longest field of a label map (csv's own default limit, 128 kB).
MAX_LABEL_MAP_FIELD = 128 * 1024
_LINE_BREAK = re.compile(r"\r\n|\n|\r")


def read_iges(path: PathLike, *, lines: bool = True) -> IgesModel:
    """Read the points, lines and Global section of one IGES file (no identity is interpreted).

    Parameters
    ----------
    path : str or path-like
    lines : bool
        Decode the lines (entity 110); if False they are skipped and counted.

    Returns
    -------
    IgesModel
        Points and lines in millimetres, in model space; counts of the entities skipped.

    Raises
    ------
    IgesError
        The file is missing, unreadable or not valid IGES (the message names the line).
    """
    path = Path(path)
    data = _read_file(path, "IGES file")
    return read_model(split_sections(data.decode("latin-1"), str(path)), lines=lines)


def _read_file(path: Path, what: str) -> bytes:
    """The bytes of a regular file; an :class:`IgesError` for anything else (a directory, a pipe)."""
    try:
        mode = path.stat().st_mode
        data = path.read_bytes() if stat.S_ISREG(mode) else None
    except FileNotFoundError:
        raise IgesError(f"{path}: {what} not found") from None
    except (OSError, ValueError) as error:  # ValueError: a NUL character in the path
        reason = error.strerror if isinstance(error, OSError) and error.strerror else error
        raise IgesError(f"{path}: cannot read the {what} ({reason})") from None
    if data is None and stat.S_ISDIR(mode):
        raise IgesError(f"{path}: this is a directory, not {_a(what)}; give the file itself")
    if data is None:
        raise IgesError(f"{path}: this is not a regular file (a pipe or a device?); give {_a(what)}")
    return data


def read_measurement_iges(
    paths: PathLike | Sequence[PathLike],
    *,
    part_numbers: Mapping[int, str] | None = None,
    label_map: Mapping[str, tuple[str, str]] | None = None,
    reference: str | None = None,
    load_case_labels: Mapping[PathLike | int, str] | None = None,
    layout: Layout = "auto",
) -> Measurement:
    """Read CMM marks from IGES points (entity 116), one or several files.

    Parameters
    ----------
    paths : path, sequence of paths, directory or glob pattern
        The files: one per load case, or one holding every load case (see the module
        docstring). A directory stands for its ``*.igs`` and ``*.iges`` files, a pattern
        such as ``"cases/*.igs"`` for the files it matches, both in natural order
        (``case2`` before ``case10``).
    part_numbers : dict of int to str, optional
        Part number -> part name for short labels ``S3M1`` (``Mechanism.part_numbers``).
    label_map : dict of str to (str, str), optional
        Name or label -> (part, mark), e.g. from :func:`read_label_map_csv`.
    reference : str, optional
        The reference load case; the first one if omitted.
    load_case_labels : dict, optional
        Load-case labels: file path (or file stem) -> label in the per-file layout,
        subscript number -> label in the one-file layout.
    layout : {"auto", "per-file", "one-file"}

    Returns
    -------
    Measurement
        Points in millimetres, load cases in file (or subscript) order.

    Raises
    ------
    IgesError
        A file is not valid IGES, a point has no identity or two points the same one in a
        load case, a file name or label is ambiguous. Every message names file and line.
    MeasurementError
        ``reference`` is not one of the load cases.
    """
    files = expand_paths(paths)
    if layout not in ("auto", "per-file", "one-file"):
        raise IgesError(f"unknown IGES layout {layout!r}; use 'auto', 'per-file' or 'one-file'")
    models = [read_iges(path, lines=False) for path in files]
    if layout == "auto":
        has_subscripts = any(point.subscript for point in models[0].points)
        layout = "one-file" if len(files) == 1 and has_subscripts else "per-file"
    if layout == "one-file" and len(files) != 1:
        raise IgesError(
            f"the one-file layout reads a single file holding every load case, got {len(files)} files; "
            "pass one file, or use the per-file layout"
        )
    labels = dict(load_case_labels or {})
    if layout == "per-file":
        cases = _per_file_cases(files, models, labels)
    else:
        cases = _one_file_cases(models[0], labels)
    resolver = IdentityResolver(part_numbers=part_numbers, label_map=label_map)
    rows = _rows(cases, resolver)
    source = str(files[0]) if len(files) == 1 else f"{len(files)} IGES files ({files[0]}, ...)"
    return Measurement.from_records(rows, reference=reference, source=source)


def read_measurement_iges_text(
    text: str,
    *,
    source: str,
    part_numbers: Mapping[int, str] | None = None,
    label_map: Mapping[str, tuple[str, str]] | None = None,
    reference: str | None = None,
    load_case_labels: Mapping[PathLike | int, str] | None = None,
) -> Measurement:
    """Read CMM marks from the text of one IGES file holding every load case (the one-file layout),
    such as one read from standard input; ``source`` names it in messages (``"<stdin>"``).

    The other parameters are those of :func:`read_measurement_iges`. A text whose points have no
    entity subscript (one load case, the per-file layout) is refused: that layout takes its
    load-case labels from file names.
    """
    model = read_model(split_sections(text, source), lines=False)
    if model.points and not any(point.subscript for point in model.points):
        raise IgesError(
            f"{source}: no point has an entity subscript number, so this is one load case of a file-per-"
            "load-case set, whose labels are the file names; read from a stream, an IGES file must hold "
            "every load case (each point's subscript its load case): give the files by name"
        )
    cases = _one_file_cases(model, dict(load_case_labels or {}))
    rows = _rows(cases, IdentityResolver(part_numbers=part_numbers, label_map=label_map))
    return Measurement.from_records(rows, reference=reference, source=source)


# ---------------------------------------------------------------------- paths
def expand_paths(paths: PathLike | Sequence[PathLike]) -> list[Path]:
    """The IGES files that ``paths`` (a file, directory, glob pattern or a sequence of them) names."""
    items: Iterable[PathLike] = [paths] if isinstance(paths, str | os.PathLike) else paths
    files: list[Path] = []
    for item in items:
        files += _expand_one(item)
    if not files:
        raise IgesError("no IGES file given; pass files, a directory of *.igs files or a pattern")
    seen: set[Path] = set()
    for path in files:
        key = _resolved(path)
        if key in seen:
            raise IgesError(f"{path}: the file is given twice; list each load case once")
        seen.add(key)
    return files


def _a(what: str) -> str:
    return f"{'an' if what[0] in 'AEIOUaeiou' else 'a'} {what}"


def _resolved(path: Path) -> Path:
    """The real path, or the absolute one where it cannot be resolved (a symbolic link loop)."""
    try:
        return path.resolve()
    except (OSError, RuntimeError):
        return path.absolute()


def _expand_one(item: PathLike) -> list[Path]:
    path = Path(item)
    if "\x00" in str(item):
        raise IgesError(f"{shown(str(item))}: a file name cannot hold a NUL character")
    if path.is_dir():
        found = [p for p in path.iterdir() if p.is_file() and p.suffix.lower() in IGES_SUFFIXES]
        if not found:
            raise IgesError(f"{path}: the directory holds no .igs or .iges file")
        return sorted(found, key=_natural_key)
    if not path.exists() and globbing.has_magic(str(item)):
        matched = [Path(p) for p in globbing.glob(str(item)) if Path(p).is_file()]
        if not matched:
            raise IgesError(f"{item}: no file matches this pattern")
        return sorted(matched, key=_natural_key)
    if not path.exists():
        raise IgesError(f"{path}: IGES file not found")
    return [path]


def _natural_key(path: Path) -> list[object]:
    """Sort key that puts ``case2`` before ``case10`` (numbers compared without converting them)."""
    parts = re.split(r"([0-9]+)", str(path))  # text, number, text, number, ..., text
    return [
        (len(part.lstrip("0")), part.lstrip("0")) if k % 2 else (0, part.casefold())
        for k, part in enumerate(parts)
    ]


# ---------------------------------------------------------------------- layouts
def _per_file_cases(
    files: list[Path], models: list[IgesModel], labels: Mapping[PathLike | int, str]
) -> list[_Case]:
    by_path = {_resolved(Path(key)): value for key, value in labels.items() if not isinstance(key, int)}
    by_stem = {str(key): value for key, value in labels.items() if not isinstance(key, int)}
    cases: list[_Case] = []
    origin: dict[str, Path] = {}
    for path, model in zip(files, models, strict=True):
        case = str(by_path.get(_resolved(path), by_stem.get(path.stem, path.stem)))
        if case in origin:
            raise IgesError(
                f"{path}: the load case {case!r} is also {origin[case]}; give every file its own name, or "
                "map files to load-case labels (load_case_labels)"
            )
        origin[case] = path
        for point in model.points:
            if point.subscript:
                raise IgesError(
                    f"{path}: line {point.line}: entity subscript number {point.subscript} on a point of a "
                    "one-file-per-load-case set; a subscript is the load case only when one file holds "
                    "every load case: read that file alone, or clear the subscripts"
                )
        cases.append((case, str(path), list(model.points)))
    return cases


def _one_file_cases(model: IgesModel, labels: Mapping[PathLike | int, str]) -> list[_Case]:
    by_subscript: dict[int, list[IgesPoint]] = {}
    for point in model.points:
        by_subscript.setdefault(point.subscript, []).append(point)
    cases = []
    for subscript in sorted(by_subscript):
        label = labels.get(subscript, str(subscript))
        cases.append((str(label), model.source, by_subscript[subscript]))
    return cases


def _rows(cases: list[_Case], resolver: IdentityResolver) -> list[tuple[str, str, str, float, float, float]]:
    """Measurement rows, after resolving every identity (named points first) and refusing doubles."""
    for _, source, points in cases:
        if not points:
            raise IgesError(
                f"{source}: no point (entity 116) in the file; export the measured marks as points"
            )
    marks: dict[tuple[int, int], MarkId] = {}
    for named_first in (True, False):
        for c, (_, _, points) in enumerate(cases):
            for k, point in enumerate(points):
                if (point.name is not None) == named_first:
                    marks[c, k] = resolver.resolve(point)
    rows = []
    seen: dict[tuple[str, MarkId], IgesPoint] = {}
    for c, (case, _, points) in enumerate(cases):
        for k, point in enumerate(points):
            mark = marks[c, k]
            earlier = seen.setdefault((case, mark), point)
            if earlier is not point:
                raise IgesError(
                    f"{point.source}: line {point.line}: the mark {mark} appears twice in load case "
                    f"{case!r} (also at {earlier.line}); keep one point per mark and load case"
                )
            x, y, z = (float(v) for v in point.position)
            rows.append((case, mark.part, mark.mark, x, y, z))
    _refuse_sparse(rows, cases)
    return rows


def _refuse_sparse(rows: list[tuple[str, str, str, float, float, float]], cases: list[_Case]) -> None:
    """Refuse points spread over so many load cases, parts and marks that the array would explode."""
    marks: dict[str, set[str]] = {}
    for _, part, mark, *_ in rows:
        marks.setdefault(part, set()).add(mark)
    slots = len(cases) * len(marks) * max(len(m) for m in marks.values())
    if slots > _MAX_SLOTS and slots > _MAX_SLOTS_PER_POINT * len(rows):
        sources = list(dict.fromkeys(source for _, source, _ in cases))
        where = sources[0] if len(sources) == 1 else f"{len(sources)} IGES files ({sources[0]}, ...)"
        raise IgesError(
            f"{where}: {len(rows)} points make {len(cases)} load cases x {len(marks)} parts x up to "
            f"{max(len(m) for m in marks.values())} marks per part, {slots:,} places nearly all empty; this "
            "is not a CMM measurement of a few parts: check the entity subscripts (the load cases) and "
            "the Names or labels"
        )


# ---------------------------------------------------------------------- label map
def read_label_map_csv(path: PathLike) -> dict[str, tuple[str, str]]:
    """Read a label map: a CSV with the header ``label,part,mark`` and one row per label.

    Example::

        label,part,mark
        P017,spindle,1
        P018,spindle,2

    Each line is one row (a quoted field cannot run on to the next line); blank lines are
    skipped; blanks around a value are dropped.

    Parameters
    ----------
    path : str or path-like
        A UTF-8 text file (a byte-order mark is allowed).

    Returns
    -------
    dict of str to (str, str)
        Label -> (part, mark).

    Raises
    ------
    IgesError
        Naming the file and the line: a missing, empty or unreadable file; text that is not
        UTF-8 or holds a NUL byte; a wrong or duplicated header; a quote that is not closed
        on its line; a field over 128 kB; a row with too many or too few fields or an empty
        one; a label given twice.
    """
    path = Path(path)
    data = _read_file(path, "label map")
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError as error:
        number = data[: error.start].count(b"\n") + 1
        raise IgesError(
            f"{path}: line {number}: byte 0x{data[error.start]:02x} is not UTF-8; save the label map as "
            "UTF-8 text (a CSV label,part,mark)"
        ) from None
    mapping: dict[str, tuple[str, str]] = {}
    where: dict[str, int] = {}
    header: list[str] | None = None
    for number, line in enumerate(_LINE_BREAK.split(text), start=1):
        if "\x00" in line:
            raise IgesError(
                f"{path}: line {number}: a NUL byte in column {line.index(chr(0)) + 1}; a label map is a "
                "text CSV file (label,part,mark): this file is binary or damaged"
            )
        if not line.strip():
            continue
        cells = [cell.strip() for cell in _csv_row(line, path, number)]
        if header is None:
            header = _label_map_header(cells, path, number)
            continue
        if [cell.lower() for cell in cells] == header:
            raise IgesError(
                f"{path}: line {number}: the header label,part,mark again (two label maps joined?); keep "
                "one header, on the first line"
            )
        if len(cells) != 3:
            hint = " (a comma too many at the end?)" if len(cells) == 4 and not cells[3] else ""
            raise IgesError(
                f"{path}: line {number}: {len(cells)} field{'s' if len(cells) != 1 else ''}{hint}, "
                "expected 3: label,part,mark"
            )
        for cell, column in zip(cells, ("label", "part", "mark"), strict=True):
            if not cell:
                raise IgesError(f"{path}: line {number}: the {column} is empty; give label,part,mark")
        label, part, mark = cells
        if label in mapping:
            raise IgesError(
                f"{path}: line {number}: the label {shown(label)} is given twice (also line {where[label]}); "
                "map each label once"
            )
        mapping[label] = (part, mark)
        where[label] = number
    if header is None:
        raise IgesError(
            f"{path}: the label map is empty; write a header label,part,mark and one row per label"
        )
    return mapping


def _csv_row(line: str, path: Path, number: int) -> list[str]:
    """One line of a label map as CSV fields, or an error naming the line."""
    try:
        (cells,) = csv.reader([line], strict=True)
    except csv.Error as error:
        reason = str(error)
        if "field larger" in reason:
            problem = f"a field is longer than {MAX_LABEL_MAP_FIELD // 1024} kB" + (
                "; a quote opened on this line is not closed on it" if line.count('"') % 2 else ""
            )
        elif "end of data" in reason:
            problem = (
                'a quote opened on this line is not closed on it; close it ("P 17") or remove it, a '
                "value cannot run on to the next line"
            )
        else:
            problem = f'this is not valid CSV ({reason}); quote a value with a comma in it: "P,17"'
        raise IgesError(f"{path}: line {number}: {problem}") from None
    for column, cell in enumerate(cells, start=1):
        if len(cell) > MAX_LABEL_MAP_FIELD:
            raise IgesError(
                f"{path}: line {number}: field {column} is {len(cell)} characters long, over "
                f"{MAX_LABEL_MAP_FIELD // 1024} kB; a label map holds short labels, parts and marks"
            )
    return cells


def _label_map_header(cells: list[str], path: Path, number: int) -> list[str]:
    names = [cell.lower() for cell in cells]
    expected = ["label", "part", "mark"]
    if names != expected:
        doubled = next((name for k, name in enumerate(names) if name in names[:k] and name), None)
        said = f"names {doubled!r} twice" if doubled in expected else f"is {shown(','.join(cells))}"
        raise IgesError(f"{path}: line {number}: the header {said}, expected label,part,mark")
    return names
