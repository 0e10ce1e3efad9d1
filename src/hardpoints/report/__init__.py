"""Reports a person wants to look at: one self-contained HTML file, or a static PNG.

``write_report(result, "report.html")`` writes the summary (flagged joints and warnings first),
an interactive 3D view of the mechanism, the joint table, every mark's pose-fit residual and
every joint's trajectory seen from S1, in mm. The HTML carries plotly.js inline and opens
offline in any browser; ``format="png"`` draws the same content with matplotlib. Every name
from the user's files is shown as written, in every format.

The HTML report needs plotly (a dependency of hardpoints), the PNG report matplotlib (an extra:
``pip install "hardpoints[report]"``); both are imported only when a report is made, never by
``import hardpoints``. A command that will write a report calls :func:`check_format` (with
:func:`format_for_path` to read the format off the file name) before doing any work, so that a
missing library fails it early.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

from ..errors import HardpointsError

__all__ = [
    "FORMATS",
    "SUFFIXES",
    "ReportError",
    "check_format",
    "fleet_html",
    "format_for_path",
    "report_html",
    "report_png",
    "write_report",
]

FORMATS = ("html", "png")
#: File name suffixes (lower case) and the report format each stands for.
SUFFIXES = {".html": "html", ".htm": "html", ".png": "png"}
#: Per format: the library it needs, what it is called, and how to install it.
_LIBRARIES = {
    "html": ("plotly", "the HTML report", "pip install plotly"),
    "png": ("matplotlib", "the PNG report", 'pip install "hardpoints[report]" (or: pip install matplotlib)'),
}


class ReportError(HardpointsError):
    """A report cannot be made: an unknown format or a missing plotting library."""


def check_format(format: str) -> None:
    """Check that a report can be made in ``format``, without importing its plotting library.

    Parameters
    ----------
    format : str
        ``"html"`` or ``"png"``.

    Raises
    ------
    ReportError
        For an unknown format, or when the library the format needs is not installed; the
        message says what to install.
    """
    if format not in _LIBRARIES:
        raise ReportError(f"unknown report format {format!r}; choose one of {', '.join(FORMATS)}")
    module, what, install = _LIBRARIES[format]
    import importlib.util

    if importlib.util.find_spec(module) is None:
        raise ReportError(f"{what} needs {module}, which is not installed; install it with: {install}")


def format_for_path(path: str | os.PathLike[str]) -> str:
    """The report format a file name asks for: ``"html"`` for ``.html`` / ``.htm``, ``"png"`` for ``.png``.

    The suffix is read regardless of case (``REPORT.HTML`` is HTML).

    Parameters
    ----------
    path : path
        The report file to write.

    Returns
    -------
    str
        One of :data:`FORMATS`.

    Raises
    ------
    ReportError
        When the file name ends otherwise; the message lists the accepted suffixes.
    """
    suffix = Path(path).suffix
    try:
        return SUFFIXES[suffix.lower()]
    except KeyError:
        found = f"ends in {suffix!r}" if suffix else "has no suffix"
        raise ReportError(
            f"cannot tell the report format of {os.fspath(path)!r}: the name {found}; "
            f"it must end in {', '.join(SUFFIXES)}"
        ) from None


def write_report(
    result: Any,
    path: str | os.PathLike[str],
    *,
    format: str = "html",
    measurement: Any = None,
) -> None:
    """Write the report of an identification, completely or not at all.

    Parameters
    ----------
    result : hardpoints.Result
        From :func:`hardpoints.identify` or :func:`hardpoints.read_result`.
    path : path
        The file to write (``report.html`` or ``report.png``).
    format : {"html", "png"}
        ``"html"``: one self-contained interactive page (plotly). ``"png"``: one static image
        (matplotlib).
    measurement : hardpoints.Measurement, optional
        Supplies the parts' reference marks when the result has none (an older result file).

    Raises
    ------
    ReportError
        For an unknown format, or when the plotting library is not installed (the message says
        what to install); nothing is written then.
    OSError
        When the file cannot be written; an earlier file at ``path`` is then left intact.
    """
    from ..io._atomic import atomic_write_bytes, atomic_write_text

    check_format(format)
    if format == "html":
        atomic_write_text(path, report_html(result, measurement))
    else:
        atomic_write_bytes(path, report_png(result, measurement))


def report_html(result: Any, measurement: Any = None) -> str:
    """The HTML report as text (see :func:`write_report`)."""
    check_format("html")
    from ._html import report_html as make

    return make(result, measurement)


def report_png(result: Any, measurement: Any = None, *, dpi: int = 110) -> bytes:
    """The PNG report as bytes (see :func:`write_report`)."""
    check_format("png")
    from ._png import report_png as make

    return make(result, measurement, dpi=dpi)


def fleet_html(rows: Any, *, title: str | None = None) -> str:
    """The fleet page of a batch run as HTML text: each joint's location across the inputs (mm).

    ``rows`` are the rows of a batch summary (:attr:`hardpoints.batch.BatchSummary.rows`, or
    ``summary.csv`` read with :class:`csv.DictReader`); see :mod:`hardpoints.report._fleet`.
    Self-contained like the report (plotly.js inline).
    """
    check_format("html")
    from ._fleet import fleet_html as make

    return make(rows, title=title)
