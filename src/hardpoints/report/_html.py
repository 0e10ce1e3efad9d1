"""The self-contained HTML report: one file, plotly.js inline, opens offline in any browser.

Every user string on the page goes through :func:`~hardpoints.report._text.html_text` (written
``escape`` here); the figures escape theirs for plotly.js (:mod:`._figures`). The figures' JSON
sits in ``<script>`` blocks: plotly writes ``<``, ``>`` and ``/`` in it as ``\u003c``,
``\u003e`` and ``\u002f``, and the figures' user strings hold no ``<`` at all, so no name can
close the script.
"""

from __future__ import annotations

import datetime as _dt
from typing import Any

from ._content import DASH, NOT_COMPUTED, JointRow, Summary, fmt_number, joint_rows, quoted, summary_of
from ._text import html_text as escape

__all__ = ["report_html"]

STYLE = """
:root {
  --fg: #24292f;
  --muted: #57606a;
  --line: #d0d7de;
  --ok: #1a7f37;
  --flag: #cf222e;
  --bg: #f6f8fa;
}
* { box-sizing: border-box; }
body {
  font-family: system-ui, -apple-system, "Segoe UI", Roboto, Helvetica, Arial, sans-serif;
  color: var(--fg);
  margin: 0 auto;
  max-width: 1640px;
  padding: 24px 24px 48px;
  line-height: 1.45;
}
h1 { font-size: 26px; margin: 0 0 4px; }
h2 { font-size: 20px; margin: 36px 0 10px; padding-bottom: 6px; border-bottom: 1px solid var(--line); }
p.sub, .muted { color: var(--muted); }
nav a { margin-right: 14px; color: #0969da; text-decoration: none; }
.box {
  border: 1px solid var(--line);
  border-left-width: 6px;
  border-radius: 6px;
  padding: 10px 16px;
  margin: 12px 0;
}
.box.attention { border-left-color: var(--flag); background: #fff8f8; }
.box.ok { border-left-color: var(--ok); background: #f6fff8; }
.box ul { margin: 6px 0; padding-left: 20px; }
dl.facts { display: grid; grid-template-columns: max-content 1fr; gap: 4px 18px; margin: 12px 0; }
dl.facts dt { color: var(--muted); }
dl.facts dd { margin: 0; }
table { border-collapse: collapse; width: 100%; font-size: 13px; }
th, td {
  padding: 6px 5px;
  border-bottom: 1px solid var(--line);
  text-align: left;
  vertical-align: top;
}
th { background: var(--bg); position: sticky; top: 0; }
/* a table wider than its box scrolls inside it, the joint's name staying in view on the left */
#joint-table td:first-child, #joint-table th:first-child { position: sticky; left: 0; z-index: 1; }
#joint-table td:first-child { background: white; }
#joint-table tr.flagged td:first-child { background: #fff1f0; }
td.num { text-align: right; font-variant-numeric: tabular-nums; white-space: nowrap; }
td.vec {
  font-family: ui-monospace, SFMono-Regular, Menlo, Consolas, monospace;
  font-size: 12.5px;
  white-space: nowrap;
}
tr.flagged td { background: #fff1f0; }
.yes { color: var(--ok); font-weight: 600; }
.no { color: var(--flag); font-weight: 700; }
.figure { border: 1px solid var(--line); border-radius: 6px; margin: 12px 0; padding: 4px; }
.table-wrap { overflow-x: auto; }
td.wrap { text-align: right; font-variant-numeric: tabular-nums; min-width: 6.5em; }
footer { margin-top: 40px; color: var(--muted); font-size: 12.5px; }
"""


def report_html(result: Any, measurement: Any = None) -> str:
    """The whole report as one HTML document (text), plotly.js included inline.

    Parameters
    ----------
    result : hardpoints.Result
    measurement : hardpoints.Measurement, optional
        Supplies the parts' reference marks when the result has none (an older result file).
    """
    import plotly.io as pio

    from ._figures import residual_figure, scene_figure, trajectory_figure

    figures = _FigureWriter(pio)
    scene = figures.div(scene_figure(result, measurement), "scene-3d")
    residuals = [
        figures.div(residual_figure(result, part), f"residuals-{k}") for k, part in enumerate(result.parts)
    ]
    trajectories = []
    for k, joint in enumerate(result.joints):
        figure = trajectory_figure(result, joint)
        if figure is None:
            trajectories.append(
                f"<p class='muted'>{escape(joint.name)}: no joint point to follow ({escape(joint.type)}).</p>"
            )
        else:
            trajectories.append(figures.div(figure, f"trajectory-{k}"))
    title = f"hardpoints report: {result.mechanism or 'mechanism'}"
    body = "\n".join(
        [
            f"<h1>{escape(title)}</h1>",
            _subtitle(result),
            "<nav><a href='#summary'>Summary</a><a href='#view'>3D view</a><a href='#joints'>Joints</a>"
            + (
                "<a href='#suspension'>Suspension</a>"
                if getattr(result, "suspension", None) is not None
                else ""
            )
            + "<a href='#residuals'>Pose-fit residuals</a><a href='#trajectories'>Trajectories</a></nav>",
            "<section id='summary'><h2>Summary</h2>",
            _summary_html(summary_of(result)),
            "</section>",
            "<section id='view'><h2>The mechanism in the reference load case (mm)</h2>",
            "<p class='muted'>Each part's marks joined as a polygon, dotted lines from its marks to its "
            "joints; joint centres (green: well determined, red: not), axes as lines (100 mm either side), "
            "95% confidence ellipsoids where known, to scale (most are under a millimetre: zoom in). Drag to "
            "rotate, scroll to zoom, hover for values; click a "
            "legend entry to hide it.</p>",
            scene,
            "</section>",
            "<section id='joints'><h2>Joints</h2>",
            _table_html(joint_rows(result)),
            "</section>",
            _suspension_html(result),
            "<section id='residuals'><h2>Pose-fit residual of every mark in every load case (mm)</h2>",
            "<p class='muted'>The distance of each measured mark from where the part's fitted rigid motion "
            "puts it; the dashed line is the rms that the mark noise alone explains. A badly measured or "
            f"moved mark stands out. The reference load case {escape(quoted(result.reference_load_case))} "
            "defines the marks and has no residual.</p>",
            *residuals,
            "</section>",
            "<section id='trajectories'><h2>Joint points seen from S1 across load cases (mm)</h2>",
            "<p class='muted'>Where S1 sees the joint point carried by S2 in each load case, as offsets from "
            "the identified location in three views of S1's frame (equal scales). A ball joint's point stays "
            "put up to the noise; a sphere-on-line joint's slides along the fitted line.</p>",
            *trajectories,
            "</section>",
            f"<footer>Written by hardpoints {escape(_version())} on {escape(_today())}. All lengths in mm, "
            "in the global frame of the reference load case.</footer>",
        ]
    )
    return (
        "<!DOCTYPE html>\n<html lang='en'>\n<head>\n<meta charset='utf-8'>\n"
        "<meta name='viewport' content='width=device-width, initial-scale=1'>\n"
        f"<title>{escape(title)}</title>\n<style>{STYLE}</style>\n</head>\n<body>\n{body}\n</body>\n</html>\n"
    )


class _FigureWriter:
    """Turns figures into ``<div>``s; the first one carries plotly.js inline, the others reuse it."""

    def __init__(self, pio: Any) -> None:
        self._pio = pio
        self._first = True

    def div(self, figure: Any, div_id: str) -> str:
        html = self._pio.to_html(
            figure,
            full_html=False,
            include_plotlyjs=self._first,
            include_mathjax=False,
            div_id=div_id,
            config={
                "displaylogo": False,
                "responsive": True,
                "toImageButtonOptions": {"format": "png"},
                # no TeX even where MathJax is on the page (the names' "$" are escaped anyway)
                "typesetMath": False,
            },
        )
        self._first = False
        return f"<div class='figure'>{html}</div>"


def _subtitle(result: Any) -> str:
    source = escape(result.source) if result.source else "an unnamed measurement"
    how = "The true joints of" if getattr(result, "kind", "identification") == "truth" else "Identified from"
    return (
        f"<p class='sub'>{how} {source}: {len(result.joints)} joints, {len(result.parts)} parts, "
        f"{len(result.load_cases)} load cases. Millimetres throughout.</p>"
    )


def _suspension_html(result: Any) -> str:
    """The wheel corner's characteristics (``Result.suspension``): the reference figures with their
    1-sigma, the roll centre and the curves, then camber, toe and steer per load case; nothing
    without them."""
    suspension = getattr(result, "suspension", None)
    if suspension is None:
        return ""
    from ..io.table import suspension_rows

    head = "".join(f"<th>{label}</th>" for label in ("figure", "value", "1-sigma", "unit", ""))
    body = "".join(
        "<tr>" + "".join(f"<td class='num'>{escape(c)}</td>" if k in (1, 2) else f"<td>{escape(c)}</td>"
                         for k, c in enumerate(row)) + "</tr>"
        for row in suspension_rows(suspension)
    )  # fmt: skip
    cases = "".join(
        f"<tr><td>{escape(str(case))}</td>"
        + "".join(f"<td class='num'>{escape(fmt_number(v))}</td>" for v in values)
        + "</tr>"
        for case, *values in zip(
            result.load_cases,
            suspension.camber_deg,
            suspension.toe_deg,
            suspension.steer_angle_deg,
            suspension.wheel_centre_per_load_case_mm[:, 2],
        )
    )
    side = " ".join(v for v in (suspension.axle, suspension.side) if v)
    return (
        "<section id='suspension'><h2>Suspension characteristics</h2>"
        f"<p class='muted'>{escape(side)} corner, {escape(suspension.upright)} seen from "
        f"{escape(suspension.chassis)}, in the reference load case, ISO 8855 signs "
        "(docs/suspension.md). "
        f"Steer axis: {escape(suspension.steer_axis_source)}.</p>"
        f"<div class='table-wrap'><table id='suspension-table'><thead><tr>{head}</tr></thead>"
        f"<tbody>{body}</tbody></table></div>"
        "<div class='table-wrap'><table id='suspension-cases'><thead><tr><th>load case</th>"
        "<th>camber (deg)</th><th>toe-in (deg)</th><th>steer (deg)</th><th>wheel centre z (mm)</th>"
        "</tr></thead>"
        f"<tbody>{cases}</tbody></table></div></section>"
    )


def _summary_html(summary: Summary) -> str:
    parts = []
    if summary.attention:
        items = "".join(f"<li><b>{escape(head)}</b>: {escape(text)}</li>" for head, text in summary.attention)
        parts.append(
            f"<div class='box attention' id='attention'><b>Needs attention</b><ul>{items}</ul></div>"
        )
    else:
        parts.append(
            "<div class='box ok' id='attention'>Every joint is well determined by the data; "
            "no warnings.</div>"
        )
    facts = "".join(f"<dt>{escape(label)}</dt><dd>{escape(value)}</dd>" for label, value in summary.facts)
    parts.append(f"<dl class='facts'>{facts}</dl>")
    return "\n".join(parts)


TABLE_COLUMNS = (
    ("joint", "", "name"),
    ("type", "words", "type"),
    ("S1", "", "s1"),
    ("S2", "", "s2"),
    ("x (mm)", "num", 0),
    ("y (mm)", "num", 1),
    ("z (mm)", "num", 2),
    ("axis", "vec", "axis"),
    ("axis 2", "vec", "axis2"),
    ("rms residual (mm)", "num", "rms_residual"),
    ("max residual (mm)", "num", "max_residual"),
    ("uncertainty (mm)", "wrap", "uncertainty"),
    ("95% error (mm)", "wrap", "error_95"),
    ("axis 1-sigma", "num", "axis_uncertainty"),
    ("axis 95% error (deg)", "wrap", "axis_error_95"),
    ("Monte Carlo (mm)", "wrap", "monte_carlo"),
)
#: Columns left out when no joint has a value in them.
OPTIONAL_COLUMNS = ("axis2", "axis_uncertainty", "axis_error_95", "monte_carlo")


def _cell(row: JointRow, key: str | int) -> str:
    return row.location[key] if isinstance(key, int) else getattr(row, key)


def _td(text: str, cls: str) -> str:
    """One cell: ``words`` may break after an underscore (``spherical_translational``)."""
    if cls == "words":
        return "<td>" + "_<wbr>".join(escape(piece) for piece in text.split("_")) + "</td>"
    return f"<td class='{cls}'>{escape(text)}</td>" if cls else f"<td>{escape(text)}</td>"


def _table_html(rows: list[JointRow]) -> str:
    columns = [
        column
        for column in TABLE_COLUMNS
        if column[2] not in OPTIONAL_COLUMNS or any(_cell(row, column[2]) != DASH for row in rows)
    ]
    head = "".join(f"<th>{escape(label)}</th>" for label, _, _ in columns) + "<th>determined</th>"
    body = []
    for row in rows:
        verdict = "<span class='yes'>yes</span>" if row.determined else "<span class='no'>NO</span>"
        tds = "".join(_td(_cell(row, key), cls) for _, cls, key in columns)
        flagged = "" if row.determined else " class='flagged'"
        body.append(f"<tr data-joint='{escape(row.name)}'{flagged}>{tds}<td>{verdict}</td></tr>")
    notes = "".join(
        f"<li><b>{escape(row.name)}</b>: {escape(note)}</li>" for row in rows for note in row.notes
    )
    legend = (
        "<p class='muted'>Location: the joint centre or the reported point of its axis; "
        f"{DASH} where the type has none. Uncertainty: semi-axes of the 95% confidence ellipsoid when known, "
        "else the first-order 1-sigma along the principal directions, weakest first; "
        f"“{NOT_COMPUTED}” where it was not computed; 95% error: the radius about the location that "
        "holds the true centre with 95% confidence, for an elastic joint (a bushing, a strut's top mount) "
        "with the bound on its model error in brackets; axis 95% error: the same cone for the axis; "
        "Monte Carlo: the semi-axes from the scatter of re-runs with simulated mark noise, when they were "
        "made.</p>"
    )
    table = (
        f"<div class='table-wrap'><table id='joint-table'><thead><tr>{head}</tr></thead>"
        f"<tbody>{''.join(body)}</tbody></table></div>"
    )
    return (
        table
        + legend
        + (f"<div class='box'><b>Notes on the joints</b><ul>{notes}</ul></div>" if notes else "")
    )


def _version() -> str:
    from .. import __version__

    return __version__


def _today() -> str:
    return _dt.datetime.now(_dt.UTC).strftime("%Y-%m-%d %H:%M UTC")
