"""The static report: one PNG image drawn with matplotlib (Agg, no display needed).

Every text is drawn as written: mathtext (``$...$``) and TeX are off while the report is made
and drawn (:data:`PLAIN_TEXT`), so a name like ``$x$`` or ``a_b$c`` shows its dollars. Long names
are wrapped onto several lines (:func:`wrapped`) so that they do not push the panels apart.
"""

from __future__ import annotations

import io
import math
import textwrap
from typing import TYPE_CHECKING, Any

import numpy as np

from ._content import (
    drawable,
    ellipsoid_of,
    expected_mark_residual_mm,
    fmt_mm,
    joint_parts,
    joint_rows,
    mark_residuals,
    outliers_of,
    part_outlines,
    point_of,
    summary_of,
    trajectory_of,
    worst_mark,
)
from ._figures import AXIS_LINE_MM, FLAG_COLOUR, OK_COLOUR, PALETTE
from ._text import plain

if TYPE_CHECKING:
    from matplotlib.typing import RcKeyType

__all__ = ["PLAIN_TEXT", "report_figure", "report_png"]

#: Panels per row for the residual and trajectory charts.
COLUMNS = 3
AXIS_NAMES = "xyz"
#: matplotlib settings under which the report is made and saved: no mathtext, no TeX.
PLAIN_TEXT: dict[RcKeyType, Any] = {"text.parse_math": False, "text.usetex": False}
#: Characters per line of: a tick label, a legend entry or a label in the 3D view, a table cell,
#: a panel's title, the page's title.
TICK, LABEL, CELL, TITLE, PAGE = 16, 40, 32, 90, 150


def wrapped(text: Any, width: int) -> str:
    """``text`` as written, in lines of at most ``width`` characters.

    Lines break at spaces (inside a word longer than a line); the text's own line breaks and
    tabs are kept, so every character but a space turned into a line break is still there.
    """
    lines = []
    for paragraph in plain(text).split("\n"):
        pieces = textwrap.wrap(  # tabs stay tabs
            paragraph, width, break_on_hyphens=False, expand_tabs=False, replace_whitespace=False
        )
        lines.extend(pieces or [paragraph])
    return "\n".join(lines)


def report_png(result: Any, measurement: Any = None, *, dpi: int = 110) -> bytes:
    """The report as PNG bytes: summary, 3D view, joint table, residuals and trajectories (mm)."""
    import matplotlib

    with matplotlib.rc_context(PLAIN_TEXT):
        figure = report_figure(result, measurement)
        buffer = io.BytesIO()
        # tick labels are made while drawing: they too must be drawn without mathtext
        figure.savefig(buffer, format="png", dpi=dpi, facecolor="white")
    return buffer.getvalue()


def report_figure(result: Any, measurement: Any = None) -> Any:
    """The report as a ``matplotlib.figure.Figure``; make and draw it under :data:`PLAIN_TEXT`."""
    from matplotlib.figure import Figure

    residual_rows = math.ceil(len(result.parts) / COLUMNS)
    trajectory_rows = math.ceil(len(result.joints) / COLUMNS)
    rows = _table_rows(result)
    heights = [
        5.5,
        0.45 + 0.32 + 0.18 * sum(_lines(row) for row in rows) + 0.14 * len(rows),
        *([2.8] * residual_rows),
        *([3.2] * trajectory_rows),
    ]
    figure = Figure(figsize=(17, sum(heights) + 1.0), layout="constrained")
    grid = figure.add_gridspec(len(heights), COLUMNS, height_ratios=heights)
    mechanism = result.mechanism or "mechanism"
    figure.suptitle(wrapped(f"hardpoints report: {mechanism} (all lengths in mm)", PAGE), fontsize=15)
    _summary_panel(figure.add_subplot(grid[0, 0]), result)
    _scene_panel(figure.add_subplot(grid[0, 1:], projection="3d"), result, measurement)
    _table_panel(figure.add_subplot(grid[1, :]), rows)
    for k, part in enumerate(result.parts):
        _residual_panel(figure.add_subplot(grid[2 + k // COLUMNS, k % COLUMNS]), result, part)
    for k, joint in enumerate(result.joints):
        _trajectory_panel(
            figure.add_subplot(grid[2 + residual_rows + k // COLUMNS, k % COLUMNS]), result, joint
        )
    return figure


def _summary_panel(ax: Any, result: Any) -> None:
    ax.axis("off")
    summary = summary_of(result)
    lines: list[tuple[str, str]] = []
    if summary.attention:
        lines.append(("NEEDS ATTENTION", FLAG_COLOUR))
        for head, text in summary.attention:
            lines.extend((line, FLAG_COLOUR) for line in textwrap.wrap(plain(f"- {head}: {text}"), 62))
    else:
        lines.append(("Every joint is well determined; no warnings.", OK_COLOUR))
    lines.append(("", "black"))
    for label, value in summary.facts:
        lines.extend(
            (line, "#24292f")
            for line in textwrap.wrap(plain(f"{label}: {value}"), 62, subsequent_indent="    ")
        )
    y = 1.0
    for text, colour in lines[:34]:
        ax.text(
            0.0, y, text, transform=ax.transAxes, fontsize=8.5, color=colour, va="top", family="DejaVu Sans"
        )
        y -= 0.029


def _scene_panel(ax: Any, result: Any, measurement: Any) -> None:
    outlines = part_outlines(result, measurement)
    for k, (name, (_, points)) in enumerate(outlines.items()):
        # "part ..." also keeps a name starting with "_" in the legend (matplotlib hides those labels)
        colour = PALETTE[k % len(PALETTE)]
        label = wrapped(f"part {name}", LABEL)
        ax.plot(*points.T, "-o", color=colour, markersize=3, linewidth=2, label=label)
    for joint in result.joints:
        location = _finite(joint.location)
        if location is None:
            continue
        colour = OK_COLOUR if joint.well_determined else FLAG_COLOUR
        ax.scatter(*location[:, None], s=40, color=colour, depthshade=False)
        ax.text(*location, " " + wrapped(joint.name, LABEL), fontsize=7.5)
        for axis in (joint.axis, joint.axis2):
            axis = _finite(axis)
            if axis is not None and np.linalg.norm(axis) > 0:
                ends = location + np.outer([-AXIS_LINE_MM, AXIS_LINE_MM], axis / np.linalg.norm(axis))
                ax.plot(*ends.T, color=colour, linewidth=1.5)
        shape = ellipsoid_of(joint)
        surface = None if shape is None else drawable(shape.surface(14))
        if surface is not None:
            ax.plot_surface(*np.moveaxis(surface, -1, 0), color=colour, alpha=0.3, linewidth=0)
    ax.set_xlabel("x (mm)")
    ax.set_ylabel("y (mm)")
    ax.set_zlabel("z (mm)")
    ax.set_aspect("equal")
    ax.view_init(elev=20, azim=-50)
    if outlines:
        ax.legend(loc="upper left", fontsize=8)
    ax.set_title("reference load case: parts' marks, joints (green: determined, red: not), axes", fontsize=10)


def _finite(value: Any) -> np.ndarray | None:
    return drawable(point_of(value))


def _table_rows(result: Any) -> list[list[str]]:
    """The cells of the joint table, names wrapped."""
    return [
        [
            wrapped(r.name, CELL),
            wrapped(r.type, CELL),
            wrapped(r.s1, CELL),
            wrapped(r.s2, CELL),
            *r.location,
            r.axis,
            r.rms_residual,
            r.uncertainty,
            r.error_95,
            "yes" if r.determined else "NO",
        ]
        for r in joint_rows(result)
    ]


def _lines(row: list[str]) -> int:
    return max(cell.count("\n") + 1 for cell in row)


def _table_panel(ax: Any, rows: list[list[str]]) -> None:
    ax.axis("off")
    head = [
        "joint",
        "type",
        "S1",
        "S2",
        "x (mm)",
        "y (mm)",
        "z (mm)",
        "axis",
        "rms res. (mm)",
        "uncertainty (mm)",
        "95% error (mm)",
        "determined",
    ]
    if not rows:
        ax.text(0.5, 0.5, "no joints", ha="center")
        return
    table = ax.table(cellText=rows, colLabels=head, loc="upper center", cellLoc="left")
    table.auto_set_font_size(False)
    table.set_fontsize(8.5)
    table.auto_set_column_width(list(range(len(head))))
    for k, row in enumerate(rows, start=1):
        for j in range(len(head)):
            cell = table[k, j]
            cell.set_height(cell.get_height() * _lines(row))  # a row as tall as its longest name
            if row[-1] == "NO":
                cell.set_facecolor("#fff1f0")


def _residual_panel(ax: Any, result: Any, part: Any) -> None:
    shown = [k for k, c in enumerate(result.load_cases) if c != result.reference_load_case]
    cases = [str(result.load_cases[k]) for k in shown]
    marks = mark_residuals(part, result.load_cases)
    width = 0.8 / max(len(marks), 1)
    x = np.arange(len(cases))
    for m, (mark, values) in enumerate(marks):
        y = values[shown]
        ax.bar(
            x + (m - (len(marks) - 1) / 2) * width,
            y,
            width,
            label=wrapped(f"mark {mark}", LABEL),
            color=PALETTE[m % len(PALETTE)],
        )
    outliers = [o for o in outliers_of(result, part.name) if o[1] in cases]
    if outliers:
        ax.scatter(
            [cases.index(c) for _, c, _ in outliers],
            [d for _, _, d in outliers],
            marker="x",
            s=50,
            color=FLAG_COLOUR,
            label="outlier, left out",
            zorder=3,
        )
    expected = expected_mark_residual_mm(result.noise_mm, len(marks))
    if math.isfinite(expected):
        ax.axhline(expected, color="#57606a", linestyle="--", linewidth=1, label="expected rms (noise)")
    ax.set_xticks(x, [wrapped(c, TICK) for c in cases], fontsize=7)
    ax.set_xlabel("load case")
    ax.set_ylabel("pose-fit residual (mm)")
    worst = worst_mark(part, list(result.load_cases), result.noise_mm, outliers_of(result, part.name))
    title = f"{part.name}: rms {fmt_mm(part.rms_fit_residual_mm, 4)}"
    if worst is not None:
        title += f", worst mark {worst.mark} ({worst.load_case}) {fmt_mm(worst.residual_mm, 3)}"
    ax.set_title(wrapped(title, TITLE), fontsize=9)
    if ax.get_legend_handles_labels()[0]:
        ax.legend(fontsize=6.5, ncols=3)


def _trajectory_panel(ax: Any, result: Any, joint: Any) -> None:
    trajectory = trajectory_of(joint, result.load_cases)
    if trajectory is None:
        ax.axis("off")
        text = wrapped(f"{joint.name}: no joint point ({joint.type})", TITLE)
        ax.text(0.5, 0.5, text, ha="center", transform=ax.transAxes)
        return
    offsets = trajectory.offsets_mm
    i, j = _widest_view(offsets if trajectory.line_mm is None else np.vstack([offsets, trajectory.line_mm]))
    if trajectory.line_mm is not None:
        ax.plot(trajectory.line_mm[:, i], trajectory.line_mm[:, j], color=OK_COLOUR, label="fitted line")
    reference = np.array([c == result.reference_load_case for c in trajectory.load_cases], dtype=bool)
    ax.scatter(offsets[~reference, i], offsets[~reference, j], s=18, color="#0969da", label="load cases")
    ax.scatter(offsets[reference, i], offsets[reference, j], s=24, color="#8250df", label="reference")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel(f"\u0394{AXIS_NAMES[i]} (mm)")
    ax.set_ylabel(f"\u0394{AXIS_NAMES[j]} (mm)")
    determined = "" if joint.well_determined else ", NOT determined"
    title = f"{joint.name} seen from {joint_parts(joint)[0]} ({joint.type}{determined})"
    ax.set_title(wrapped(title, TITLE), fontsize=9)
    ax.legend(fontsize=6.5)
    ax.grid(True, color="#eaeef2")


def _widest_view(points: np.ndarray) -> tuple[int, int]:
    """The two coordinates along which ``points`` spread most, in x, y, z order."""
    spread = np.ptp(points, axis=0) if len(points) else np.zeros(3)
    i, j = sorted(np.argsort(spread)[-2:].tolist())
    return i, j
