"""The loads of the measured load cases, as CSV: one row per load case, one column per model input.

::

    load_case,fz,rack
    fz1000_rack-40,1000,-40

What is read
------------
- UTF-8 text (a byte-order mark is dropped), ``\\n`` or ``\\r\\n`` line ends, fields separated by
  ``,`` and quoted as in RFC 4180 where needed.
- The header is the first line that is not blank: ``load_case`` and the name of every input of the
  model, as in its ``[inputs]`` (``fz`` in N, ``rack`` in mm), in any order. Names are compared
  after stripping white space; ``load_case`` ignores case. A name given twice is an error. Which
  inputs the model has is checked when the loads meet the model (:func:`hardpoints.fit.load_inputs`).
- Every row has as many fields as the header; blank lines and rows of empty fields are skipped.
  ``load_case`` is a label as in the measurement (surrounding white space stripped, not empty);
  each load case is given once.
- Values are plain ASCII decimal numbers (``[+-]digits[.digits][(e|E)[+-]digits]``, spaces around
  allowed); anything else (an empty field, ``nan``, ``inf``, a decimal comma, a unit) is an error
  naming the line and the column.

Every error is an :class:`~hardpoints.errors.InputError` naming the file and the line.
"""

from __future__ import annotations

import csv
import io
import os
import re
from pathlib import Path

import numpy as np

from ..errors import InputError
from ..fit._loads import Loads
from ._text import read_text

__all__ = ["read_loads", "loads_csv_text"]

_NUMBER = re.compile(r"[ \t]*[+-]?(?:[0-9]+(?:\.[0-9]*)?|\.[0-9]+)(?:[eE][+-]?[0-9]+)?[ \t]*")
#: The largest input value accepted (N or mm): beyond it a number is a unit or typing error.
MAX_INPUT = 1e15


def read_loads(path: str | os.PathLike[str]) -> Loads:
    """Read a loads CSV file (see the module documentation for what is accepted).

    Parameters
    ----------
    path : path-like
        The file: ``load_case`` and one column per model input.

    Returns
    -------
    Loads
        Load cases in file order, every input's values (N for a load, mm for a drive).

    Raises
    ------
    InputError
        The file is missing or unreadable, or a line is malformed (the message names the line
        and the column).
    """
    path = Path(path)
    text = read_text(path, "loads file")
    if "\0" in text:
        raise InputError(f"{path}: the file holds a NUL byte: it is not CSV text")
    reader = csv.reader(io.StringIO(text, newline=""), strict=True)
    header: list[str] | None = None
    header_line = 0
    cases: list[str] = []
    lines: dict[str, int] = {}
    rows: list[list[float]] = []
    try:
        for record in reader:
            line = reader.line_num
            if not any(field.strip() for field in record):
                continue
            if header is None:
                header, header_line = _header(record, path, line), line
                continue
            if len(record) != len(header):
                raise InputError(
                    f"{path}, line {line}: {len(record)} fields where the header (line {header_line}) names "
                    f"{len(header)}: {','.join(header)}"
                )
            values = dict(zip(header, record))
            case = values["load_case"].strip()
            if not case:
                raise InputError(f"{path}, line {line}: the load_case is empty; name the load case")
            if case in lines:
                raise InputError(
                    f"{path}, line {line}: load case {case!r} is given twice (first on line {lines[case]}); "
                    "give each load case once"
                )
            lines[case] = line
            cases.append(case)
            rows.append([_number(values[name], path, line, name) for name in header if name != "load_case"])
    except csv.Error as error:
        raise InputError(f"{path}, line {reader.line_num}: not valid CSV ({error})") from None
    if header is None:
        raise InputError(
            f"{path}: the file is empty; expected a header load_case,<input>,... and one row per load case"
        )
    if not cases:
        raise InputError(f"{path}: a header and no load case; add one row per load case")
    names = [name for name in header if name != "load_case"]
    array = np.array(rows, dtype=float).reshape(len(cases), len(names))
    return Loads(tuple(cases), {name: array[:, k] for k, name in enumerate(names)}, source=str(path))


def _header(record: list[str], path: Path, line: int) -> list[str]:
    names = [field.strip() for field in record]
    if len(names) == 1 and (";" in names[0] or "\t" in names[0]):
        raise InputError(
            f"{path}, line {line}: the header is separated by {'semicolons' if ';' in names[0] else 'tabs'}; "
            "separate the columns with commas"
        )
    names = ["load_case" if name.lower() == "load_case" else name for name in names]
    if "load_case" not in names:
        raise InputError(
            f"{path}, line {line}: no load_case column; the header names load_case and the model's inputs, "
            "e.g. load_case,fz,rack"
        )
    for k, name in enumerate(names):
        if not name:
            raise InputError(f"{path}, line {line}: column {k + 1} has no name; name it after a model input")
        if names.index(name) != k:
            raise InputError(f"{path}, line {line}: column {name!r} is named twice; name each column once")
    return names


def _number(field: str, path: Path, line: int, column: str) -> float:
    if not _NUMBER.fullmatch(field):
        raise InputError(
            f"{path}, line {line}, column {column!r}: {field!r} is not a number; write plain decimal numbers "
            "(N for a load, mm for a drive), e.g. 4000 or -40.5"
        )
    value = float(field)
    if abs(value) > MAX_INPUT:
        raise InputError(
            f"{path}, line {line}, column {column!r}: {field.strip()} is beyond {MAX_INPUT:.0e}; "
            "check the unit"
        )
    return value


def loads_csv_text(loads: Loads) -> str:
    """The loads as CSV text (``load_case`` then the inputs in their order), numbers written exactly."""
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    names = list(loads.inputs)
    writer.writerow(["load_case", *names])
    for l, case in enumerate(loads.load_cases):
        writer.writerow([case, *(repr(float(loads.inputs[name][l])) for name in names)])
    return buffer.getvalue()
