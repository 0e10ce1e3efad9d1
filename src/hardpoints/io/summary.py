"""The summary of a batch run (``hardpoints batch``): one CSV row per input and joint, in mm.

``summary.csv`` is meant for a spreadsheet: plain CSV (UTF-8, fields separated by ``,``, quoted
as RFC 4180 says where needed, lines ending in ``\\n``), one header line, the columns of
:data:`SUMMARY_COLUMNS` in that order, then one row per joint of every input, the inputs in the
run's order and the joints in the mechanism's order. A failed input has one row: its ``joint``
and figures are empty and ``error`` says why.

Columns (lengths in mm, in the global frame of each input's reference load case):

- ``input``: the input as the run found it (the path its pattern matched).
- ``status``: ``done`` (identified in this run), ``up to date`` (skipped: its result was newer
  than the input and its mechanism file; the row is read back from that result) or ``failed``.
- ``result``: the result file (JSON, schema ``hardpoints.result/2``); empty for a failed input.
- ``joint``, ``type``: as in the mechanism file.
- ``x_mm``, ``y_mm``, ``z_mm``: the joint's location; empty for a joint without one (prismatic).
- ``axis_x``, ``axis_y``, ``axis_z``: its unit axis where the type has one, else empty.
- ``error_95_mm``: the radius about the location that holds the true centre with 95% confidence
  (``error_95_mm`` of the result); ``axis_error_95_deg``: the same cone for the axis, degrees.
  Empty where not computed (``--no-uncertainty``, a joint the data do not determine).
- ``determined``: ``true`` or ``false`` (``well_determined`` of the result).
- ``noise_mm``: the mark noise of the input (1-sigma per coordinate).
- ``n_warnings``: how many warnings the input's result carries (they are in its ``warnings``).
- ``error``: for a failed input, the error message on one line; else empty.

Numbers are written at full precision (Python's ``repr``: reading them back gives the same
float), ``inf`` for an infinite one, an empty field for a value that does not exist or is NaN.
A text field starting with ``=``, ``+``, ``-``, ``@``, a tab or a carriage return (a formula to a
spreadsheet) is prefixed with a single quote, as OWASP recommends against CSV injection.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from typing import Any

from ..rows import JOINT_FIELDS, _optional, joint_rows
from .table import _csv_text

__all__ = ["SUMMARY_COLUMNS", "STATUSES", "summary_rows", "failed_row", "summary_csv_text"]

#: The columns of ``summary.csv``, in order (see the module docstring).
SUMMARY_COLUMNS = (
    "input", "status", "result", "joint", "type",
    "x_mm", "y_mm", "z_mm", "axis_x", "axis_y", "axis_z",
    "error_95_mm", "axis_error_95_deg", "determined", "noise_mm", "n_warnings", "error",
)  # fmt: skip
#: The columns a joint's row (:func:`hardpoints.rows.joint_row`) fills: column -> its field.
_JOINT_COLUMNS = {column: column for column in SUMMARY_COLUMNS if column in {f.name for f in JOINT_FIELDS}}
_JOINT_COLUMNS["determined"] = "well_determined"
#: What became of an input.
STATUSES = ("done", "up to date", "failed")


def summary_rows(result: Any, *, input: str, status: str, result_path: str) -> list[dict[str, Any]]:
    """The rows of one identified input: one per joint (one row with ``joint`` empty if it has none).

    Parameters
    ----------
    result : hardpoints.Result
        The input's result (from :func:`hardpoints.identify` or :func:`hardpoints.read_result`).
    input : str
        The input as the run names it.
    status : {"done", "up to date"}
    result_path : str
        The result file.

    Returns
    -------
    list of dict
        Keys :data:`SUMMARY_COLUMNS`; lengths in mm as floats (NaN or None where there is none),
        ``determined`` a bool, ``n_warnings`` an int.
    """
    if status not in STATUSES[:2]:
        raise ValueError(f"status {status!r}: an identified input is 'done' or 'up to date'")
    common = dict(
        input=input,
        status=status,
        result=result_path,
        noise_mm=_optional(result.noise_mm),
        n_warnings=len(result.warnings),
        error="",
    )
    rows = [
        _row(**common, **{column: row[field] for column, field in _JOINT_COLUMNS.items()})
        for row in joint_rows(result)
    ]
    return rows or [_row(**common)]


def failed_row(input: str, error: str) -> dict[str, Any]:
    """The one row of a failed input: its ``error`` (on one line), every figure empty."""
    return _row(input=input, status="failed", error=" ".join(str(error).split()))


def summary_csv_text(rows: Iterable[Mapping[str, Any]]) -> str:
    """``summary.csv`` as text: the header line of :data:`SUMMARY_COLUMNS`, then ``rows`` in order."""
    return _csv_text(SUMMARY_COLUMNS, ([row.get(column) for column in SUMMARY_COLUMNS] for row in rows))


def _row(**values: Any) -> dict[str, Any]:
    return {column: values.get(column) for column in SUMMARY_COLUMNS}
