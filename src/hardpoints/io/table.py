"""The joint table: one row per joint, as CSV and as rows for the terminal.

Locations in mm in the frame of the reference load case; ``weakest_sigma_mm`` is the largest
first-order 1-sigma of the location (along its weakest direction), ``ellipsoid_95_a/b/c_mm`` the
semi-axes of its 95% confidence ellipsoid, largest first; ``axis_sigma_deg`` the angular standard
deviation of the axis and ``axis_cone_95_deg`` the half-angle of its 95% cone (mark noise alone).
``systematic_mm`` and ``axis_systematic_deg`` bound the model error of an elastic joint (empty for
an ideal one); ``error_95_mm`` is the radius of the sphere about the location that holds the true
centre with 95% confidence and ``axis_error_95_deg`` the half-angle of the cone that holds the true
axis, noise and systematic error together. The uncertainty columns are empty where a value does
not exist: no location or no axis, a joint whose uncertainty was not computed
(``JointResult.uncertainty`` None, ``uncertainty="none"``), or a covariance that could not be
computed. Text fields cannot start a spreadsheet formula (:func:`_inert`) nor break a row
(:func:`_csv_text`).
"""

from __future__ import annotations

import math
import unicodedata
from typing import TYPE_CHECKING

from ..rows import JOINT_FIELDS
from ..rows import joint_rows as _joint_rows

if TYPE_CHECKING:
    from ..suspension import SuspensionCharacteristics

__all__ = [
    "TABLE_COLUMNS",
    "comparison_rows",
    "comparison_table",
    "joint_rows",
    "joint_table_csv",
    "print_joint_table",
]

#: The columns of the joint table CSV, in order: the fields of a joint's row
#: (:data:`hardpoints.rows.JOINT_FIELDS`) but its estimator.
TABLE_COLUMNS = tuple(field.name for field in JOINT_FIELDS if field.name != "estimator")


def joint_rows(result) -> list[dict[str, object]]:
    """One dict per joint with the keys of :data:`TABLE_COLUMNS` (numbers as floats or None), made
    from :func:`hardpoints.rows.joint_row`; ``notes`` joined by ``" | "``."""
    return [
        {column: " | ".join(row["notes"]) if column == "notes" else row[column] for column in TABLE_COLUMNS}
        for row in _joint_rows(result)
    ]


def joint_table_csv(result) -> str:
    """The joint table as CSV text; empty cells where a value does not exist (mm)."""
    return _csv_text(TABLE_COLUMNS, ([row[c] for c in TABLE_COLUMNS] for row in joint_rows(result)))


#: Characters that end a line for some reader (RFC 4180's CR and LF, and what Python's
#: ``str.splitlines`` also breaks at): a field holding one is quoted.
_LINE_BREAKS = frozenset("\n\r\x0b\x0c\x1c\x1d\x1e\x85\u2028\u2029")


def _csv_text(header, rows) -> str:
    """CSV text, RFC 4180: fields separated by ``,``, lines ended by ``\\n``, each field made by
    :func:`_cell`; a field holding ``,``, ``"`` or a line break is in double quotes, a quote inside
    doubled. (The csv module leaves a carriage return unquoted when the line ends in ``\\n``, which
    a spreadsheet then reads as the end of the row: a joint name could forge one.) The joint table
    and the batch summary share it."""
    return "".join(",".join(_csv_field(_cell(value)) for value in line) + "\n" for line in [header, *rows])


def _csv_field(text: str) -> str:
    if "," in text or '"' in text or not _LINE_BREAKS.isdisjoint(text):
        return '"' + text.replace('"', '""') + '"'
    return text


def _cell(value: object) -> str:
    """One CSV field: empty for None and NaN, true/false, floats at full precision (they read back
    to the same float), inf and -inf spelled out, text that cannot start a formula (:func:`_inert`).
    The joint table and the batch summary share it."""
    if value is None:
        return ""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        if math.isnan(value):
            return ""
        return ("inf" if value > 0 else "-inf") if math.isinf(value) else repr(value)
    if isinstance(value, str):
        return _inert(value)
    return str(value)


#: The first characters that make a spreadsheet read a cell as a formula (OWASP, "CSV Injection").
_FORMULA_START = ("=", "+", "-", "@", "\t", "\r")


def _inert(text: str) -> str:
    """A text field that no spreadsheet runs as a formula.

    A name starting with ``=``, ``+``, ``-``, ``@``, a tab or a carriage return (a joint named
    ``=HYPERLINK(...)``) is a formula to Excel, LibreOffice and Google Sheets. As OWASP's "CSV
    Injection" page recommends, such a field is prefixed with a single quote, which the
    spreadsheet shows as text; the csv module then quotes the field where RFC 4180 needs it (a
    comma, a quote, a line break). Numbers are not text and are written as they are.
    """
    return "'" + text if text.startswith(_FORMULA_START) else text


#: Columns of the terminal table: (title, right-aligned).
_TERMINAL_COLUMNS = (
    ("joint", False), ("type", False), ("S1", False), ("S2", False),
    ("x", True), ("y", True), ("z", True), ("axis", False),
    ("rms res.", True), ("95% error", True), ("axis 95% error", True), ("determined", False),
)  # fmt: skip


def print_joint_table(result, stream) -> None:
    """Print the joint table, its legend and each joint's notes on ``stream`` (mm).

    Every value is shown whole, never cut short: in a file or a pipe the table takes the width it
    needs, laid out here in plain text (no colour, no trailing blanks; rich, which would cost a
    command's start 0.03 s to import, is left unloaded: issue 20); on a terminal rich prints it,
    and on a terminal too narrow for it each joint is printed as a short block of labelled values
    instead. Names are printed as written (no markup is interpreted). Notes that are also warnings
    of the result are left to the warnings (stderr).
    """
    title = f"{result.mechanism}: joints in the reference load case {result.reference_load_case!r} (mm)"
    rows = [_terminal_cells(row) for row in joint_rows(result)]
    after = _lines_after_table(result)
    isatty = getattr(stream, "isatty", None)
    if isatty and isatty():
        _print_on_terminal(stream, title, rows, after)
        return
    lines = [_plain(title), *_plain_table(rows), *(_plain(prefix + text) for prefix, _, text in after)]
    stream.write("".join(line.rstrip() + "\n" for line in "\n".join(lines).splitlines()))


def _lines_after_table(result) -> list[tuple[str, str, str]]:
    """The lines under the joint table, each ``(prefix, its style, the rest)``: the legend, the
    suspension characteristics, each joint's notes (prefixed with its name, in yellow or red)."""
    known = isinstance(result.noise_mm, int | float) and math.isfinite(result.noise_mm)
    noise = f"mark noise {f'{result.noise_mm:.3g} mm' if known else 'not known'} ({result.noise_source})"
    if getattr(result, "uncertainty_method", "first_order") == "none":
        legend = "95% error, axis 95% error: the uncertainty was not computed."
    else:
        legend = (
            "95% error: the radius about the location that holds the true centre with 95% confidence "
            "(the largest semi-axis of the 95% ellipsoid; for an elastic joint, with its model error); "
            "axis 95% error: the half-angle of the cone that holds the true axis."
        )
    lines = [("", "", f"{len(result.load_cases)} load cases, {noise}; {legend}")]
    lines += [("", "", line) for line in suspension_lines(getattr(result, "suspension", None))]
    warned = set(result.warnings)  # printed on stderr: not twice
    for joint in result.joints:
        for note in joint.notes:
            if f"joint {joint.name!r}: {note}" in warned:
                continue
            lines.append((joint.name, "yellow" if joint.well_determined else "bold red", f": {note}"))
    return lines


#: The control characters rich drops from a text (bell, backspace, vertical tab, form feed, carriage
#: return): the plain layout drops them too.
_DROPPED = str.maketrans("", "", "\a\b\v\f\r")
#: Unicode categories of no width on a terminal (rich's widths): control, format, line and
#: paragraph separators; the soft hyphen (a format character) takes one column.
_ZERO_WIDTH = frozenset(("Cc", "Cf", "Zl", "Zp"))


def _plain(text: str) -> str:
    """``text`` as rich prints it: those control characters dropped, tabs expanded to the next
    multiple of 8 columns."""
    out: list[str] = []
    for line in text.translate(_DROPPED).split("\n"):
        pieces = line.split("\t")
        expanded = pieces[0]
        for piece in pieces[1:]:
            expanded += " " * (8 - _cell_width(expanded) % 8) + piece
        out.append(expanded)
    return "\n".join(out)


def _char_width(c: str) -> int:
    if unicodedata.combining(c) or (unicodedata.category(c) in _ZERO_WIDTH and c != "\xad"):
        return 0
    return 2 if unicodedata.east_asian_width(c) in "WF" else 1


def _cell_width(text: str) -> int:
    """The columns ``text`` takes on a terminal: 2 for a wide (East Asian) character, 0 for a
    combining, control or zero-width one (:data:`_ZERO_WIDTH`)."""
    return sum(_char_width(c) for c in text)


def _plain_table(rows: list[tuple[list[str], bool]]) -> list[str]:
    """The table's lines in a file, laid out as rich lays out a ``SIMPLE_HEAD`` table without edges:
    each column as wide as its widest cell, three spaces apart, numbers right-aligned, a rule under
    the titles."""
    table = [[[title] for title, _ in _TERMINAL_COLUMNS]]  # each cell as its lines (a name may break)
    table += [
        [_plain(text).split("\n") for text in [*cells, "yes" if determined else "NO"]]
        for cells, determined in rows
    ]
    widths = [max(_cell_width(text) for cell in column for text in cell) for column in zip(*table)]

    def lines(cells: list[list[str]]) -> list[str]:
        height = max(len(cell) for cell in cells)
        return [
            "   ".join(
                " " * (width - _cell_width(text)) + text
                if right
                else text + " " * (width - _cell_width(text))
                for text, width, (_, right) in zip(
                    (cell[k] if k < len(cell) else "" for cell in cells), widths, _TERMINAL_COLUMNS
                )
            )
            for k in range(height)
        ]

    rule = "\u2500" * (sum(widths) + 3 * (len(widths) - 1))
    return [*lines(table[0]), rule, *(line for cells in table[1:] for line in lines(cells))]


def _print_on_terminal(stream, title: str, rows: list[tuple[list[str], bool]], after) -> None:
    """The table on a terminal, by rich: as wide as the terminal, the verdicts and notes coloured;
    one block per joint where the table is wider than the terminal."""
    from rich import box
    from rich.console import Console
    from rich.measure import Measurement
    from rich.table import Table
    from rich.text import Text

    console = Console(file=stream, highlight=False)
    heading = Text(title)
    table = Table(title=heading, title_justify="left", box=box.SIMPLE_HEAD, show_edge=False, pad_edge=False)
    for column, right in _TERMINAL_COLUMNS:
        table.add_column(column, justify="right" if right else "left", no_wrap=True)
    for cells, determined in rows:
        verdict = Text("yes") if determined else Text("NO", style="bold red")
        table.add_row(*(Text(cell) for cell in cells), verdict)
    if Measurement.get(console, console.options.update_width(1_000_000), table).maximum <= console.width:
        console.print(table)
    else:  # too narrow for the table: one block per joint
        console.print(heading)
        for cells, determined in rows:
            named = dict(zip((title for title, _ in _TERMINAL_COLUMNS), cells))
            verdict = Text(
                "determined" if determined else "NOT determined", style="" if determined else "bold red"
            )
            console.print(
                Text.assemble(
                    f"{named['joint']} ({named['type']}, {named['S1']} -> {named['S2']}): ", verdict
                )
            )
            for label, value in (
                ("x y z", " ".join(named[k] for k in "xyz")),
                ("axis", named["axis"]),
                ("rms res.", named["rms res."]),
                ("95% error", named["95% error"]),
                ("axis 95% error", named["axis 95% error"]),
            ):
                if value.strip():
                    console.print(Text(f"  {label}: {value}"))
    for prefix, style, text in after:
        console.print(Text.assemble((prefix, style), text))


def _terminal_cells(row: dict[str, object]) -> tuple[list[str], bool]:
    """The text of the terminal columns but the verdict, and the verdict."""
    axis = [row["axis_x"], row["axis_y"], row["axis_z"]]
    error = row["error_95_mm"]
    axis_cone = row["axis_error_95_deg"]
    cells = [
        str(row["joint"]),
        str(row["type"]) + (" (from the data)" if row["type_selection"] else ""),
        str(row["S1"]),
        str(row["S2"]),
        *(_mm(row[k]) for k in ("x_mm", "y_mm", "z_mm")),
        "" if axis[0] is None else " ".join(f"{a:+.3f}" for a in axis),
        _mm(row["rms_residual_mm"]),
        _mm(error),
        "" if axis_cone is None or axis_cone != axis_cone else f"{axis_cone:.3g} deg",
    ]
    return cells, bool(row["well_determined"])


def _mm(value) -> str:
    if value is None or value != value:
        return ""
    if value == float("inf"):
        return "inf"
    return f"{value:.3f}" if abs(value) >= 0.001 else f"{value:.1e}"


def comparison_rows(rows) -> list[list[str]]:
    """The demo's comparison (:class:`~hardpoints.demo.DemoRow` s) as rows of text, a header first.

    Each error is followed, in brackets, by the 95% bound its result states (mm or degrees); the
    fit's columns are left out when the demo made no fit.
    """
    fitted = any(row.fit_error_mm is not None for row in rows)
    header = ["S1", "S2", "joint", "paper (mm)", "identify (mm)"]
    header += ["fit (mm)"] if fitted else []
    header += ["identify axis (deg)"] + (["fit axis (deg)"] if fitted else [])
    out = [header]
    for row in rows:
        cells = [
            row.s1,
            row.s2,
            row.type,
            "-" if row.paper_error_mm is None else f"{row.paper_error_mm:.1f}",
            _with_bound(_error_mm(row.location_error_mm), row.error_95_mm),
        ]
        if fitted:
            cells.append(_with_bound(_error_mm(row.fit_error_mm), row.fit_error_95_mm))
        cells.append(_with_bound(_angle(row.axis_error_deg), row.axis_error_95_deg))
        if fitted:
            cells.append(_with_bound(_angle(row.fit_axis_error_deg), row.fit_axis_error_95_deg))
        out.append(cells)
    return out


def _with_bound(error: str, bound: float | None) -> str:
    """``"5.01 (23.7)"``: an error and its 95% bound; the error alone without a bound."""
    if error == "-" or bound is None or bound != bound:
        return error
    return f"{error} ({bound:.3g})"


def _angle(value: float | None) -> str:
    """An axis error as text: two decimals, or the exponent of an error below 0.005 degree."""
    if value is None:
        return "-"
    if value == 0.0:  # the axes agree to the last bit of their cosine
        return "0"
    return f"{value:.1e}" if value < 0.005 else f"{value:.2f}"


def comparison_table(rows) -> str:
    """The demo's comparison as an aligned plain-text table."""
    cells = comparison_rows(rows)
    widths = [max(len(r[k]) for r in cells) for k in range(len(cells[0]))]
    lines = ["  ".join(cell.ljust(w) for cell, w in zip(r, widths)).rstrip() for r in cells]
    lines.insert(1, "  ".join("-" * w for w in widths))
    return "\n".join(lines)


def _error_mm(value: float | None) -> str:
    """A location error as text: two decimals, or the exponent of an error below 0.005 mm."""
    if value is None:
        return "-"
    return f"{value:.1e}" if value < 0.005 else f"{value:.2f}"


_SUSPENSION_ROWS = (
    ("kingpin inclination", "kingpin_inclination_deg", "deg"),
    ("caster", "caster_deg", "deg"),
    ("scrub radius", "scrub_radius_mm", "mm"),
    ("mechanical trail", "mechanical_trail_mm", "mm"),
    ("kingpin offset at wheel centre", "kingpin_offset_mm", "mm"),
    ("spindle length", "spindle_length_mm", "mm"),
)
_BUMP_ROWS = (
    ("front-view instant centre y", "front_view_instant_centre_y_mm", "mm"),
    ("front-view instant centre z", "front_view_instant_centre_z_mm", "mm"),
    ("front-view swing arm", "front_view_swing_arm_mm", "mm"),
    ("side-view instant centre x", "side_view_instant_centre_x_mm", "mm"),
    ("side-view instant centre z", "side_view_instant_centre_z_mm", "mm"),
    ("side-view swing arm", "side_view_swing_arm_mm", "mm"),
    ("half-track change", "half_track_change_mm_per_m", "mm/m"),
    ("wheel centre forward", "wheel_centre_forward_mm_per_m", "mm/m"),
    ("strut motion ratio", "strut_motion_ratio", "mm/mm"),
    ("anti-dive", "anti_dive_percent", "%"),
    ("anti-lift", "anti_lift_percent", "%"),
    ("anti-squat", "anti_squat_percent", "%"),
)
_CURVE_ROWS = (
    ("bump steer (toe-in)", "bump_steer_deg_per_m", "deg/m"),
    ("camber gain", "camber_gain_deg_per_m", "deg/m"),
    ("steer ratio", "steer_ratio_deg_per_mm", "deg/mm"),
    ("camber per rack", "camber_per_rack_deg_per_mm", "deg/mm"),
)


def suspension_rows(suspension: SuspensionCharacteristics | None) -> list[tuple[str, str, str, str, str]]:
    """The suspension characteristics of a result (``Result.suspension``) as rows of text:
    ``(figure, value, 1-sigma, unit, note)``, the reference figures, the roll centre, the bump
    geometry and the anti figures, the curves' slopes (and, for those against the rack travel, their
    tangent at the reference); empty cells where a value does not exist (a
    bump figure absent for want of ``[suspension]`` data has its row, saying which; one absent
    otherwise, none); no rows without characteristics."""
    if suspension is None:
        return []

    def number(value: float | None, digits: str) -> str:
        return "" if value is None or not math.isfinite(value) else format(value, digits)

    rows = []
    for label, key, unit in _SUSPENSION_ROWS:
        value = number(suspension.reference.get(key), ".3f")
        rows.append((label, value, number(suspension.reference_sigma.get(key), ".3f"), unit, ""))
    rolling = suspension.roll_centre
    if rolling is not None:
        height, error = number(rolling.height_mm, ".2f"), number(rolling.sigma_mm, ".3g")
        note = "one corner, left-right symmetry assumed"
        note += _truncation_note(rolling.height_mm, rolling.sigma_mm, rolling.truncation_mm, None)
        rows.append(("roll centre height", height, error, "mm", note))
    geometry = suspension.bump_geometry
    for label, key, unit in _BUMP_ROWS if geometry is not None else ():
        assert geometry is not None  # for mypy: the loop is empty without it
        figure, spread = geometry.figures.get(key, math.nan), geometry.sigma.get(key, math.nan)
        why = geometry.notes.get(key)
        if not math.isfinite(figure) and not (why and "[suspension]" in why):
            continue  # of the other axle, or no strut: nothing to say in a table
        note = _truncation_note(figure, spread, geometry.truncation.get(key, math.nan), why)
        rows.append((label, number(figure, ".4g"), number(spread, ".3g"), unit, note.removeprefix(", ")))
    for label, key, unit in _CURVE_ROWS:
        curve = suspension.curves.get(key)
        if curve is None:
            continue
        note = f"at the reference (degree {curve.degree}, {len(curve.load_cases)} load cases)"
        if math.isfinite(curve.tangent):  # a curve against the rack: its fit is a secant over the steps
            note = (
                f"secant: the slope at the reference of a fit of degree {curve.degree} "
                f"to {len(curve.load_cases)} load cases"
            )
        rows.append((label, number(curve.slope, ".4g"), number(curve.sigma, ".3g"), unit, note))
        if math.isfinite(curve.tangent):
            tangent = (
                "at the reference, of the identified joints' linkage with the wheel centre's height held"
            )
            rows.append(
                (
                    f"{label}, tangent",
                    number(curve.tangent, ".4g"),
                    number(curve.tangent_sigma, ".3g"),
                    unit,
                    tangent,
                )
            )
    return rows


def _truncation_note(value: float, sigma: float, truncation: float, why: str | None) -> str:
    """What a bump figure's row says of its uncertainty: why it is absent or not determined, or,
    when the bound on what the finite bump steps cost is most of its 1-sigma, so (and the remedy)."""
    if why:
        return f", {why}"
    if math.isfinite(value) and math.isfinite(truncation) and truncation * truncation > sigma * sigma / 2:
        return f", mostly the bump steps' truncation ({truncation:.3g}): bump cases closer to the reference"
    return ""


def suspension_lines(suspension: SuspensionCharacteristics | None) -> list[str]:
    """The short block of a result's suspension characteristics (``Result.suspension``), as text
    lines: the reference figures with their 1-sigma, the roll centre, then the curves' slopes; none
    without."""
    if suspension is None:
        return []
    side = " ".join(v for v in (suspension.axle, suspension.side) if v)
    lines = [
        f"suspension ({side}, {suspension.upright} seen from {suspension.chassis}), reference load "
        f"case; steer axis: {suspension.steer_axis_source}"
    ]
    rows = suspension_rows(suspension)
    width = max(len(row[0]) for row in rows)
    for label, value, error, unit, note in rows:
        if not value and note.startswith("absent"):  # a bump figure without its [suspension] data
            lines.append(f"  {label:<{width}}  {note}")
            continue
        text = f"  {label:<{width}}  {value or 'nan'}"
        text += f" +- {error} {unit} (1-sigma)" if error else f" {unit}"
        lines.append(text + (f", {note}" if note else ""))
    return lines
