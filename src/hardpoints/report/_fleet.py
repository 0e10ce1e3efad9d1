"""The fleet page of a batch run: each joint's location across the inputs, one self-contained HTML file.

It is made from the rows of a batch summary (``summary.csv``, :mod:`hardpoints.io.summary`), so
a summary read back from its file (every value a string) makes the same page as the rows of
:func:`hardpoints.batch.run_batch`. Per joint: the deviation of each input's location from the
fleet median (mm), coordinate by coordinate, with the input's 95% error as an error bar, and the
box plot of those deviations; a table of the medians and spreads; the failed inputs with their
errors. Locations are compared as they are, each in its input's frame (the global frame of its
reference load case): the comparison means something when every input is measured in the same
vehicle frame.

User strings (inputs, joints, types, errors) are escaped as in the report: ``html_text`` for the
page, ``plotly_text`` for the figures (:mod:`hardpoints.report._text`).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from typing import Any

import numpy as np

from ._html import STYLE, _FigureWriter, _today, _version
from ._text import html_text as escape
from ._text import plotly_text as _t

__all__ = ["fleet_html"]

COORDINATES = ("x", "y", "z")
COLOURS = ("#0072B2", "#E69F00", "#009E73")
FLAG_COLOUR = "#cf222e"
#: Above this many inputs the input names leave the figures' axis (hover shows them).
MAX_TICK_LABELS = 40


def fleet_html(rows: Iterable[Mapping[str, Any]], *, title: str | None = None) -> str:
    """The fleet page as one HTML document (text), plotly.js included inline.

    Parameters
    ----------
    rows : iterable of mappings
        Rows of a batch summary, with at least the keys ``input``, ``status``, ``joint``,
        ``type``, ``x_mm``, ``y_mm``, ``z_mm`` (mm), ``error_95_mm`` (mm), ``determined`` and
        ``error``; numbers as numbers or as the text of ``summary.csv`` (an empty text: none).
    title : str, optional
        The page's heading; default ``"hardpoints fleet"``.

    Returns
    -------
    str
        The page; it opens offline.
    """
    import plotly.io as pio

    fleet = _Fleet(rows)
    title = title or "hardpoints fleet"
    figures = _FigureWriter(pio)
    sections = []
    for k, joint in enumerate(fleet.joints):
        figure = _joint_figure(fleet, joint)
        heading = f"<h3 id='joint-{k}'>{escape(joint)} ({escape(fleet.types[joint])})</h3>"
        if figure is None:
            sections.append(heading + "<p class='muted'>No input gave this joint a location.</p>")
        else:
            sections.append(heading + figures.div(figure, f"fleet-{k}"))
    body = "\n".join(
        [
            f"<h1>{escape(title)}</h1>",
            _subtitle(fleet),
            "<nav><a href='#failed'>Failed inputs</a><a href='#fleet-joints'>Joints</a>"
            "<a href='#locations'>Locations</a></nav>",
            "<section id='failed'><h2>Failed inputs</h2>",
            _failed_html(fleet),
            "</section>",
            "<section id='fleet-joints'><h2>Joints across the fleet (mm)</h2>",
            _table_html(fleet),
            "</section>",
            "<section id='locations'><h2>Each joint's location, input by input (mm)</h2>",
            "<p class='muted'>Left: the deviation of each input's joint location from the fleet median, "
            "x, y and z, with the input's 95% error (the radius that holds the true centre with 95% "
            "confidence) as an error bar; a cross marks a joint the input's data do not determine. Right: "
            "the box plot of the same deviations. Hover for the input and its values. Locations are "
            "compared as they are, each in its input's frame: the comparison means something when every "
            "input is measured in the same vehicle frame.</p>",
            *sections,
            "</section>",
            f"<footer>Written by hardpoints {escape(_version())} on {escape(_today())}. All lengths in "
            "mm.</footer>",
        ]
    )
    return (
        "<!DOCTYPE html>\n<html lang='en'>\n<head>\n<meta charset='utf-8'>\n"
        "<meta name='viewport' content='width=device-width, initial-scale=1'>\n"
        f"<title>{escape(title)}</title>\n<style>{STYLE}</style>\n</head>\n<body>\n{body}\n</body>\n</html>\n"
    )


class _Fleet:
    """The rows sorted out: inputs in order with their status, joints in order with their values."""

    def __init__(self, rows: Iterable[Mapping[str, Any]]) -> None:
        self.inputs: list[str] = []
        self.status: dict[str, str] = {}
        self.errors: dict[str, str] = {}
        self.joints: list[str] = []
        self.types: dict[str, str] = {}
        #: joint -> input -> (location (3,) mm, error_95 mm, determined)
        self.values: dict[str, dict[str, tuple[np.ndarray, float, bool]]] = {}
        for row in rows:
            name = str(row.get("input", ""))
            status = str(row.get("status", ""))
            if name not in self.status:
                self.inputs.append(name)
                self.status[name] = status
            if status == "failed":
                self.errors[name] = str(row.get("error") or "")
                continue
            joint = row.get("joint")
            if joint is None or joint == "":
                continue
            joint = str(joint)
            if joint not in self.values:
                self.joints.append(joint)
                self.types[joint] = str(row.get("type") or "")
                self.values[joint] = {}
            location = np.array([_number(row.get(f"{c}_mm")) for c in COORDINATES])
            self.values[joint][name] = (
                location,
                _number(row.get("error_95_mm")),
                _flag(row.get("determined")),
            )
        self.identified = [name for name in self.inputs if self.status[name] != "failed"]

    def counts(self) -> dict[str, int]:
        out: dict[str, int] = {}
        for name in self.inputs:
            out[self.status[name]] = out.get(self.status[name], 0) + 1
        return out

    def located(self, joint: str) -> tuple[list[str], np.ndarray, np.ndarray, np.ndarray]:
        """Inputs with a finite location of ``joint``: names, locations (N, 3) mm, error_95 (N,) mm,
        determined (N,)."""
        names, points, errors, determined = [], [], [], []
        for name in self.identified:
            value = self.values[joint].get(name)
            if value is not None and np.isfinite(value[0]).all():
                names.append(name)
                points.append(value[0])
                errors.append(value[1])
                determined.append(value[2])
        shape = (len(names), 3)
        return (
            names,
            np.array(points, dtype=float).reshape(shape),
            np.array(errors, dtype=float),
            np.array(determined, dtype=bool),
        )


def _number(value: Any) -> float:
    if value is None or (isinstance(value, str) and not value.strip()):
        return math.nan
    try:
        return float(value)
    except (TypeError, ValueError):
        return math.nan


def _flag(value: Any) -> bool:
    if isinstance(value, str):
        return value.strip().lower() in ("true", "yes", "1")
    return bool(value)


def _fmt(x: float, digits: int = 3) -> str:
    return "-" if not math.isfinite(x) else f"{x:.{digits}f}"


def _subtitle(fleet: _Fleet) -> str:
    counts = fleet.counts()
    states = ", ".join(f"{counts.get(s, 0)} {s}" for s in ("done", "up to date", "failed"))
    return (
        f"<p class='sub'>{len(fleet.inputs)} inputs ({escape(states)}), {len(fleet.joints)} joints. "
        "Millimetres throughout.</p>"
    )


def _failed_html(fleet: _Fleet) -> str:
    if not fleet.errors:
        return "<div class='box ok' id='no-failures'>No input failed.</div>"
    items = "".join(
        f"<li><b>{escape(name)}</b>: {escape(error.removeprefix(name + ': '))}</li>"
        for name, error in fleet.errors.items()
    )
    return (
        f"<div class='box attention' id='failures'><b>{len(fleet.errors)} of {len(fleet.inputs)} inputs "
        f"failed</b><ul>{items}</ul></div>"
    )


def _table_html(fleet: _Fleet) -> str:
    head = (
        "<th>joint</th><th>type</th><th>inputs</th>"
        + "".join(f"<th>median {c} (mm)</th>" for c in COORDINATES)
        + "".join(f"<th>spread {c} (mm)</th>" for c in COORDINATES)
        + "<th>median 95% error (mm)</th><th>not determined in</th>"
    )
    body = []
    for joint in fleet.joints:
        names, points, errors, determined = fleet.located(joint)
        median = np.median(points, axis=0) if len(names) else np.full(3, np.nan)
        spread = np.ptp(points, axis=0) if len(names) else np.full(3, np.nan)
        finite = errors[np.isfinite(errors)]
        error = float(np.median(finite)) if finite.size else math.nan
        undetermined = sum(not value[2] for value in fleet.values[joint].values())
        cells = [
            f"<td>{escape(joint)}</td>",
            f"<td>{escape(fleet.types[joint])}</td>",
            f"<td class='num'>{len(names)}</td>",
            *(f"<td class='num'>{_fmt(v)}</td>" for v in median),
            *(f"<td class='num'>{_fmt(v)}</td>" for v in spread),
            f"<td class='num'>{_fmt(error)}</td>",
            f"<td class='num'>{undetermined}</td>",
        ]
        flagged = " class='flagged'" if undetermined else ""
        body.append(f"<tr data-joint='{escape(joint)}'{flagged}>{''.join(cells)}</tr>")
    return (
        f"<div class='table-wrap'><table id='fleet-table'><thead><tr>{head}</tr></thead>"
        f"<tbody>{''.join(body)}</tbody></table></div>"
        "<p class='muted'>Median and spread (largest minus smallest) of each coordinate over the inputs that "
        "gave the joint a location; the median of their 95% errors; in how many inputs the data do not "
        "determine the joint.</p>"
    )


def _joint_figure(fleet: _Fleet, joint: str) -> Any | None:
    import plotly.graph_objects as go
    from plotly.subplots import make_subplots

    names, points, errors, determined = fleet.located(joint)
    if not names:
        return None
    median = np.median(points, axis=0)
    deviations = points - median
    labels = [_t(name) for name in names]
    bars = [float(e) if math.isfinite(e) else None for e in errors]
    figure = make_subplots(
        rows=1,
        cols=2,
        column_widths=[0.72, 0.28],
        horizontal_spacing=0.07,
        subplot_titles=("deviation from the fleet median, per input", "over the fleet"),
    )
    for c, (coordinate, colour) in enumerate(zip(COORDINATES, COLOURS)):
        hover = [
            f"<b>{_t(name)}</b><br>{_t(joint)}: {coordinate} = {points[n, c]:.3f} mm<br>"
            f"deviation {deviations[n, c]:+.3f} mm (fleet median {median[c]:.3f} mm)<br>"
            f"95% error {_fmt(errors[n])} mm" + ("" if determined[n] else "<br><b>NOT determined</b>")
            for n, name in enumerate(names)
        ]
        figure.add_trace(
            go.Scatter(
                x=labels,
                y=[float(v) for v in deviations[:, c]],
                mode="markers",
                name=f"{coordinate} (mm)",
                legendgroup=coordinate,
                marker=dict(
                    color=colour,
                    size=7,
                    symbol=["circle" if d else "x" for d in determined],
                    line=dict(color=[colour if d else FLAG_COLOUR for d in determined], width=1),
                ),
                error_y=dict(type="data", array=bars, visible=True, thickness=1, width=2, color=colour),
                hovertext=hover,
                hoverinfo="text",
            ),
            row=1,
            col=1,
        )
        figure.add_trace(
            go.Box(
                y=[float(v) for v in deviations[:, c]],
                name=f"{coordinate} (mm)",
                legendgroup=coordinate,
                showlegend=False,
                marker=dict(color=colour),
                boxpoints="outliers",
                hovertext=labels,
            ),
            row=1,
            col=2,
        )
    many = len(names) > MAX_TICK_LABELS
    figure.update_xaxes(
        type="category",
        categoryorder="array",
        categoryarray=labels,
        title=dict(text="input (hover for its name)" if many else "input"),
        showticklabels=not many,
        tickangle=-45,
        automargin=True,
        row=1,
        col=1,
    )
    figure.update_yaxes(title=dict(text="deviation from the fleet median (mm)"), zeroline=True, row=1, col=1)
    figure.update_yaxes(title=dict(text="deviation (mm)"), zeroline=True, row=1, col=2)
    figure.update_layout(
        height=460,
        margin=dict(l=60, r=20, t=80, b=40),
        legend=dict(orientation="h", x=0, y=1.2),
        scattermode="group",
        paper_bgcolor="white",
    )
    return figure
