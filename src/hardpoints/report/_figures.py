"""The interactive figures of the HTML report, drawn with plotly (imported by the caller's call only).

Every function takes a :class:`~hardpoints.result.Result` (or one of its parts or joints) and
returns a ``plotly.graph_objects.Figure``. Lengths are mm and every axis says so.

plotly.js reads its texts as a subset of HTML: every user string (a name, a load case) enters a
figure through :func:`~hardpoints.report._text.plotly_text` (written ``_t`` here), so that it
shows as written, and only the ``<b>`` and ``<br>`` written here are markup. Hover texts are
made here in full (``hovertext``), never from a ``hovertemplate`` holding a user string, and
names in the 3D view are SVG annotations of the scene, not WebGL text.
"""

from __future__ import annotations

import math
import textwrap
from typing import Any

import numpy as np

from ._content import (
    DASH,
    drawable,
    ellipsoid_of,
    error_text,
    expected_mark_residual_mm,
    fmt_count,
    fmt_mm,
    fmt_number,
    fmt_vector,
    joint_parts,
    mark_residuals,
    monte_carlo_ellipsoid_of,
    outliers_of,
    part_outlines,
    point_of,
    slides_on_a_line,
    trajectory_of,
    worst_mark,
)
from ._text import plain
from ._text import plotly_text as _t

__all__ = ["PALETTE", "scene_figure", "residual_figure", "trajectory_figure", "AXIS_LINE_MM"]

#: Colours of the parts (and of the joints' S2), a colour-blind-safe qualitative palette.
PALETTE = ("#0072B2", "#E69F00", "#009E73", "#CC79A7", "#56B4E9", "#D55E00", "#F0E442", "#000000")
#: Half-length of the axis lines drawn through a joint, mm (as the IGES writer's 100 mm lines).
AXIS_LINE_MM = 100.0
OK_COLOUR = "#1a7f37"
#: Above this many load cases (a tracked sweep) the per-load-case figures draw lines and points
#: with one hover template per trace instead of bars with a text per point, and round the
#: numbers to 0.1 um: a 10 000-frame report stays a few MB instead of tens.
LONG_SWEEP = 500
#: A sweep's trajectory figure shows every k-th load case, at most this many (the title says so).
MAX_TRAJECTORY_POINTS = 2000
FLAG_COLOUR = "#cf222e"
FONT = "system-ui, -apple-system, Segoe UI, Roboto, Helvetica, Arial, sans-serif"
#: Characters per line of a legend entry or a label in the 3D view: a long name in one line
#: would take the width of the view.
LINE = 40


def _lines(text: Any, width: int = LINE) -> str:
    """``text`` for plotly, as written, in lines of at most ``width`` characters (``<br>`` between).

    Lines break at spaces (inside a word longer than a line): every character but a space
    turned into a line break is shown.
    """
    pieces = textwrap.wrap(
        plain(text), width, break_on_hyphens=False, expand_tabs=False, replace_whitespace=False
    )
    return "<br>".join(_t(line) for line in pieces) or _t(text)


def _go():
    import plotly.graph_objects as go

    return go


def part_colours(result: Any) -> dict[str, str]:
    """A colour per part name, in the result's order."""
    return {part.name: PALETTE[k % len(PALETTE)] for k, part in enumerate(result.parts)}


# ---------------------------------------------------------------------------------- 3D view
def scene_figure(result: Any, measurement: Any = None) -> Any:
    """The mechanism in the reference load case: parts, joints, axes and confidence ellipsoids."""
    go = _go()
    colours = part_colours(result)
    figure = go.Figure()
    outlines = part_outlines(result, measurement)
    for name, (labels, points) in outlines.items():
        figure.add_trace(_part_trace(go, name, labels, points, colours[name]))
        star = _part_star(go, result, name, points[:-1], colours[name])
        if star is not None:
            figure.add_trace(star)
    named = []
    for joint in result.joints:
        for trace in _joint_traces(go, joint):
            figure.add_trace(trace)
        location = _finite_point(joint.location)
        if location is not None:
            named.append((location, _lines(joint.name)))
    ranges = _scene_ranges(figure)
    points = np.array([location for location, _ in named]).reshape(-1, 3)
    offsets = label_offsets(_screen_px(points, ranges), [text for _, text in named])
    annotations = [
        dict(
            x=location[0],
            y=location[1],
            z=location[2],
            text=text,
            showarrow=True,
            arrowhead=0,
            arrowwidth=1,
            arrowcolor="#57606a",
            standoff=6,
            ax=float(dx),
            ay=float(dy),
            bgcolor="rgba(255, 255, 255, 0.75)",
            font=dict(size=LABEL_FONT_PX, color="#24292f"),
        )
        for (location, text), (dx, dy) in zip(named, offsets)
    ]
    axis = dict(showbackground=True, backgroundcolor="#f6f8fa", gridcolor="#d0d7de", zerolinecolor="#8c959f")
    figure.update_layout(
        scene=dict(
            xaxis=dict(title=dict(text="x (mm)"), range=list(ranges[0]), **axis),
            yaxis=dict(title=dict(text="y (mm)"), range=list(ranges[1]), **axis),
            zaxis=dict(title=dict(text="z (mm)"), range=list(ranges[2]), **axis),
            aspectmode="data",
            camera=dict(eye=dict(zip("xyz", EYE))),
            annotations=annotations,
        ),
        height=SCENE_HEIGHT_PX,
        margin=dict(l=0, r=0, t=SCENE_TOP_PX, b=0),
        legend=dict(itemsizing="constant", groupclick="toggleitem"),
        font=dict(family=FONT),
        paper_bgcolor="white",
        hoverlabel=dict(font=dict(family=FONT)),
    )
    return figure


# ---------------------------------------------------------------------------------- 3D labels
#: The 3D view's first camera (plotly's scene units, from the centre of the box), its height and top
#: margin (px): the labels of the joints are laid out for that view.
EYE = (1.6, -1.6, 0.9)
SCENE_HEIGHT_PX, SCENE_TOP_PX = 680, 30
#: Font size of a joint's label (px), and the width of one of its characters, about (px).
LABEL_FONT_PX, LABEL_CHAR_PX = 11, 6.2
#: Where a label may go: at these distances (px) from its joint, in these directions.
LABEL_RADII_PX = (34.0, 52.0, 75.0, 105.0)
LABEL_DIRECTIONS = 16


def _scene_ranges(figure: Any) -> np.ndarray:
    """The box the 3D view shows (mm, shape (3, 2): min and max of x, y, z): everything drawn, and
    4% of the largest side beyond it, so that the labels' layout knows the view."""
    columns = []
    for trace in figure.data:
        xyz = [np.asarray(getattr(trace, k), dtype=float).reshape(-1) for k in "xyz"]
        columns.append(np.stack(xyz, axis=-1))  # None (a gap between lines) reads as NaN
    points = np.concatenate(columns) if columns else np.zeros((0, 3))
    points = points[np.isfinite(points).all(axis=-1)]
    if not len(points):
        return np.array([[-1.0, 1.0]] * 3)
    low, high = points.min(axis=0), points.max(axis=0)
    pad = 0.04 * max(float((high - low).max()), 1.0)
    return np.stack([low - pad, high + pad], axis=-1)


def _screen_px(points: np.ndarray, ranges: np.ndarray) -> np.ndarray:
    """Where the first camera (:data:`EYE`) shows ``points`` (mm, shape (N, 3)): px, shape (N, 2),
    right and down, up to a shift.

    plotly's 3D view with ``aspectmode="data"`` scales the box to unit volume about its centre and
    projects in perspective, 45 degrees of view over the height of the plot.
    """
    sides = ranges[:, 1] - ranges[:, 0]
    q = (points - ranges.mean(axis=1)) / np.cbrt(np.prod(sides))
    eye = np.array(EYE)
    forward = -eye / np.linalg.norm(eye)
    right = np.cross(forward, [0.0, 0.0, 1.0])
    right /= np.linalg.norm(right)
    up = np.cross(right, forward)
    depth = (q - eye) @ forward
    scale = (SCENE_HEIGHT_PX - SCENE_TOP_PX) / 2 / math.tan(math.pi / 8)
    return scale * np.stack([q @ right / depth, -(q @ up) / depth], axis=-1)


def label_offsets(points_px: np.ndarray, texts: list[str]) -> np.ndarray:
    """Where to put each joint's label, as offsets from its joint on the screen (px, right and down;
    shape (N, 2)), so that labels do not cover each other nor other joints.

    Each label is a box of its text; in turn, the joints with most neighbours first, each takes
    the place among :data:`LABEL_RADII_PX` x :data:`LABEL_DIRECTIONS` that covers the least of the
    labels placed and of the joints (px^2), nearest first and facing away from the other joints.
    A leader line joins it to its joint.

    Parameters
    ----------
    points_px : ndarray, shape (N, 2)
        The joints on the screen (px).
    texts : list of str
        Their labels (``<br>`` between lines).
    """
    n = len(points_px)
    offsets = np.zeros((n, 2))
    if not n:
        return offsets
    lines = [text.split("<br>") for text in texts]
    sizes = np.array(
        [[LABEL_CHAR_PX * max(len(plain(line)) for line in ls) + 6, 15 * len(ls)] for ls in lines]
    )
    angles = 2 * np.pi * np.arange(LABEL_DIRECTIONS) / LABEL_DIRECTIONS
    unit = np.stack([np.cos(angles), np.sin(angles)], axis=-1)
    candidates = (np.array(LABEL_RADII_PX)[:, None, None] * unit).reshape(-1, 2)  # nearest first
    radii = np.linalg.norm(candidates, axis=-1)
    marker = np.full((n, 2), 20.0)  # a joint's marker (and its ellipsoid), about
    distance = np.linalg.norm(points_px[:, None] - points_px[None], axis=-1)
    crowd = (distance < 80).sum(axis=1)
    placed_centres, placed_sizes = [points_px], [marker]
    for k in np.argsort(-crowd, kind="stable"):
        centres = points_px[k] + candidates  # (C, 2)
        others = np.concatenate(placed_centres), np.concatenate(placed_sizes)
        covered = _overlap(centres, sizes[k], *others)
        away = points_px[k] - points_px.mean(axis=0)
        facing = candidates @ away / (radii * max(float(np.linalg.norm(away)), 1e-9))
        score = covered + 0.5 * radii - 8.0 * facing
        best = int(np.argmin(score))
        offsets[k] = candidates[best]
        placed_centres.append(centres[best][None])
        placed_sizes.append(sizes[k][None])
    return offsets


def _overlap(
    centres: np.ndarray, size: np.ndarray, others: np.ndarray, other_sizes: np.ndarray
) -> np.ndarray:
    """The area (px^2) that boxes of ``size`` (2,) at ``centres`` (C, 2) cover of the boxes
    ``others`` (K, 2) of ``other_sizes`` (K, 2), summed over them: shape (C,)."""
    reach = (size + other_sizes) / 2  # (K, 2)
    gap = reach - np.abs(centres[:, None] - others[None])  # (C, K, 2)
    return np.clip(gap, 0.0, None).prod(axis=-1).sum(axis=-1)


def _part_trace(go: Any, name: str, labels: list[str], points: np.ndarray, colour: str) -> Any:
    hover = [f"<b>{_t(name)}</b>, mark {_t(m)}<br>{fmt_vector(p)} mm" for m, p in zip(labels, points)]
    return go.Scatter3d(
        x=points[:, 0],
        y=points[:, 1],
        z=points[:, 2],
        mode="lines+markers",
        name=_lines(f"part {name}"),
        legendgroup=f"part {_t(name)}",
        line=dict(color=colour, width=5),
        marker=dict(color=colour, size=3.5),
        hovertext=hover,
        hoverinfo="text",
        surfaceaxis=-1,
    )


def _part_star(go: Any, result: Any, name: str, marks: np.ndarray, colour: str) -> Any | None:
    """Thin lines from the part's mark centroid to each of its joints: the part as a link."""
    centre = marks.mean(axis=0)
    xs: list[float | None] = []
    ys: list[float | None] = []
    zs: list[float | None] = []
    for joint in result.joints:
        location = _finite_point(joint.location)
        if name in joint_parts(joint) and location is not None:
            for column, a, b in (
                (xs, centre[0], location[0]),
                (ys, centre[1], location[1]),
                (zs, centre[2], location[2]),
            ):
                column.extend([float(a), float(b), None])
    if not xs:
        return None
    return go.Scatter3d(
        x=xs,
        y=ys,
        z=zs,
        mode="lines",
        line=dict(color=colour, width=2, dash="dot"),
        legendgroup=f"part {_t(name)}",
        showlegend=False,
        hoverinfo="skip",
        name=f"{_t(name)} links",
    )


def _finite_point(value: Any) -> np.ndarray | None:
    return drawable(point_of(value))


def _joint_hover(joint: Any) -> str:
    sigma = point_of(joint.sigma_mm)
    s1, s2 = joint_parts(joint)
    lines = [
        f"<b>{_t(joint.name)}</b> ({_t(joint.type)})",
        f"S1 {_t(s1)}, S2 {_t(s2)}",
        f"location {fmt_vector(joint.location)} mm",
    ]
    if joint.axis is not None:
        lines.append(f"axis {fmt_vector(joint.axis, signed=True)}")
    if joint.axis2 is not None:
        lines.append(f"axis 2 {fmt_vector(joint.axis2, signed=True)}")
    lines.append(f"rms residual {fmt_mm(joint.rms_residual_mm)}")
    if getattr(joint, "uncertainty", None) is None:
        lines.append("uncertainty not computed")
    elif sigma is not None:
        lines.append("1-sigma " + " / ".join(fmt_number(s) for s in sigma) + " mm")
    error = error_text(getattr(joint, "error_95_mm", None), getattr(joint, "systematic_mm", None), " mm")
    if error != DASH:
        lines.append(f"95% error {error}")
    lines.append("well determined" if joint.well_determined else "<b>NOT well determined</b>")
    return "<br>".join(lines)


def _joint_traces(go: Any, joint: Any) -> list[Any]:
    colour = OK_COLOUR if joint.well_determined else FLAG_COLOUR
    group = f"joint {_t(joint.name)}"
    traces = []
    location = _finite_point(joint.location)
    if location is not None:
        traces.append(
            go.Scatter3d(
                x=[location[0]],
                y=[location[1]],
                z=[location[2]],
                mode="markers",
                name=_lines(f"joint {joint.name}"),
                legendgroup=group,
                marker=dict(size=7, color=colour, symbol="circle", line=dict(color="white", width=1)),
                hovertext=[_joint_hover(joint)],
                hoverinfo="text",
            )
        )
    for label, axis in (("axis", joint.axis), ("axis 2", joint.axis2)):
        axis = _finite_point(axis)
        if axis is None or location is None or not np.linalg.norm(axis) > 0:
            continue
        ends = location + np.outer([-AXIS_LINE_MM, AXIS_LINE_MM], axis / np.linalg.norm(axis))
        traces.append(
            go.Scatter3d(
                x=ends[:, 0],
                y=ends[:, 1],
                z=ends[:, 2],
                mode="lines",
                name=f"{_t(joint.name)} {label}",
                legendgroup=group,
                showlegend=False,
                line=dict(color=colour, width=4, dash="dash" if label == "axis 2" else "solid"),
                hovertext=f"<b>{_t(joint.name)}</b> {label} {fmt_vector(axis, signed=True)}",
                hoverinfo="text",
            )
        )
    shapes = [ellipsoid_of(joint), monte_carlo_ellipsoid_of(joint)] if location is not None else []
    for shape, opacity in zip(shapes, (0.35, 0.2)):
        if shape is None:
            continue
        surface = drawable(shape.surface(18))
        if surface is None:
            continue
        hover = (
            f"<b>{_t(joint.name)}</b>: {shape.level} ellipsoid ({_t(shape.source)}), semi-axes "
            + " / ".join(fmt_number(a) for a in shape.semi_axes_mm)
            + " mm"
        )
        traces.append(
            go.Surface(
                x=surface[..., 0],
                y=surface[..., 1],
                z=surface[..., 2],
                surfacecolor=np.zeros(surface.shape[:2]),
                colorscale=[[0, colour], [1, colour]],
                cmin=0,
                cmax=1,
                showscale=False,
                opacity=opacity,
                name=f"{_t(joint.name)} {shape.level} ellipsoid ({_t(shape.source)})",
                legendgroup=group,
                showlegend=False,
                hovertext=np.full(surface.shape[:2], hover, dtype=object),
                hoverinfo="text",
            )
        )
    return traces


# ---------------------------------------------------------------------------------- residuals
def residual_figure(result: Any, part: Any) -> Any:
    """Pose-fit residual of every mark of ``part`` in every load case, as grouped bars (mm)."""
    go = _go()
    load_cases = [str(label) for label in result.load_cases]
    reference = result.reference_load_case
    shown = [k for k, label in enumerate(load_cases) if label != reference]
    x = [_t(load_cases[k]) for k in shown]
    name = _t(part.name)
    figure = go.Figure()
    marks = mark_residuals(part, load_cases)
    long = len(shown) > LONG_SWEEP
    for m, (mark, values) in enumerate(marks):
        y = [_none_if_not_finite(values[k]) for k in shown]
        colour = PALETTE[m % len(PALETTE)]
        if long:  # a sweep: one line per mark (an SVG path), one hover template (the JSON stays small)
            figure.add_trace(
                go.Scatter(
                    x=x,
                    y=[None if v is None else round(v, 4) for v in y],
                    mode="lines",
                    line=dict(color=colour, width=1),
                    name=_lines(f"mark {mark}"),
                    # no user string in a template (plotly reads %{...} in it): the mark's name
                    # shows beside, as the trace's name
                    hovertemplate="load case %{x}<br>%{y:.4f} mm",
                )
            )
            continue
        figure.add_trace(
            go.Bar(
                x=x,
                y=y,
                name=_lines(f"mark {mark}"),
                marker_color=colour,
                hovertext=[
                    f"{name}, mark {_t(mark)}<br>load case {case}<br>{fmt_number(value, 4)} mm"
                    for case, value in zip(x, y)
                ],
                hoverinfo="text",
            )
        )
    expected = expected_mark_residual_mm(result.noise_mm, len(marks))
    if math.isfinite(expected) and x:
        figure.add_hline(
            y=expected,
            line=dict(color="#57606a", dash="dash", width=1.5),
            annotation_text=f"rms expected from the mark noise ({fmt_mm(expected, 4)})",
            annotation_position="top left",
            annotation_font=dict(size=11, color="#57606a"),
        )
    outliers = [o for o in outliers_of(result, part.name) if o[1] != reference]
    if outliers:
        figure.add_trace(
            go.Scatter(
                x=[_t(case) for _, case, _ in outliers],
                y=[offset for _, _, offset in outliers],
                mode="markers+text",
                marker=dict(symbol="x", size=12, color=FLAG_COLOUR),
                text=[f"mark {_t(mark)}" for mark, _, _ in outliers],
                textposition="top center",
                name="outlier, left out of the fit (its offset)",
                hovertext=[
                    f"{name}, outlier mark {_t(mark)}<br>load case {_t(case)}<br>{offset:.4f} mm "
                    "from where the other marks put it"
                    for mark, case, offset in outliers
                ],
                hoverinfo="text",
            )
        )
    worst = worst_mark(part, load_cases, result.noise_mm, outliers_of(result, part.name))
    title = f"<b>{name}</b>: {fmt_count(len(marks))} marks, rms {fmt_mm(part.rms_fit_residual_mm, 4)}"
    if worst is not None:
        title += (
            f"; largest: mark {_t(worst.mark)} in load case {_t(worst.load_case)}, "
            f"{fmt_mm(worst.residual_mm, 4)}"
        )
        if math.isfinite(worst.ratio):
            title += f" ({worst.ratio:.1f}x the expected rms)"
        if worst.left_out:
            title += ", left out as an outlier"
    figure.update_layout(
        title=dict(text=title, font=dict(size=14)),
        barmode="group",
        height=300,
        margin=dict(l=60, r=20, t=50, b=50),
        xaxis=dict(title=dict(text="load case"), type="category"),
        yaxis=dict(title=dict(text="pose-fit residual (mm)"), rangemode="tozero"),
        legend=dict(orientation="h", y=1.02, x=1, xanchor="right", yanchor="bottom"),
        font=dict(family=FONT),
        plot_bgcolor="white",
    )
    figure.update_yaxes(gridcolor="#eaeef2")
    return figure


def _none_if_not_finite(value: Any) -> float | None:
    if value is None:
        return None
    value = float(value)
    return value if math.isfinite(value) else None


# ---------------------------------------------------------------------------------- trajectories
VIEWS = (("top view", 0, 1), ("side view", 0, 2), ("front view", 1, 2))
AXIS_NAMES = "xyz"


def trajectory_figure(result: Any, joint: Any) -> Any | None:
    """The joint point seen from S1 in every load case, in three views, offsets from ``location`` (mm).

    For a sliding joint (sphere-on-line, strut, cylindrical) the fitted line through
    ``location`` along ``axis`` is drawn too. None when the joint has no point.
    """
    trajectory = trajectory_of(joint, result.load_cases)
    if trajectory is None:
        return None
    go = _go()
    from plotly.subplots import make_subplots

    figure = make_subplots(rows=1, cols=3, subplot_titles=[v[0] for v in VIEWS], horizontal_spacing=0.08)
    reference = result.reference_load_case
    n_points = len(trajectory.load_cases)
    long = n_points > LONG_SWEEP
    stride = -(-n_points // MAX_TRAJECTORY_POINTS)
    if stride > 1:  # a long sweep: every stride-th load case (the reference kept), said in the title
        keep = np.zeros(n_points, dtype=bool)
        keep[::stride] = True
        keep |= np.array([label == reference for label in trajectory.load_cases])
        trajectory = type(trajectory)(
            [label for label, k in zip(trajectory.load_cases, keep) if k],
            trajectory.offsets_mm[keep],
            trajectory.line_mm,
        )
    is_reference = np.array([label == reference for label in trajectory.load_cases], dtype=bool)
    labels = np.array([_t(label) for label in trajectory.load_cases], dtype=object)
    hover = (
        None
        if long
        else np.array(
            [
                f"load case {label}{' (reference)' if ref else ''}<br>"
                f"offset {fmt_vector(offset, 4, signed=True)} mm"
                for label, offset, ref in zip(labels, trajectory.offsets_mm, is_reference)
            ],
            dtype=object,
        )
    )
    for column, (_, i, j) in enumerate(VIEWS, start=1):
        if trajectory.line_mm is not None:
            figure.add_trace(
                go.Scatter(
                    x=trajectory.line_mm[:, i],
                    y=trajectory.line_mm[:, j],
                    mode="lines",
                    line=dict(color=OK_COLOUR if joint.well_determined else FLAG_COLOUR, width=2),
                    name="fitted line (axis)",
                    showlegend=column == 1,
                    hoverinfo="skip",
                ),
                row=1,
                col=column,
            )
        for which, name, colour in (
            (~is_reference, "other load cases", "#0969da"),
            (is_reference, f"reference load case {_t(reference)}", "#8250df"),
        ):
            if not which.any():
                continue
            if hover is None:  # a sweep: small points, one hover template (the JSON stays small)
                shown_as = dict(
                    marker=dict(size=3, color=colour),
                    text=labels[which],
                    hovertemplate=f"load case %{{text}}<br>\u0394{AXIS_NAMES[i]} %{{x:+.4f}} mm, "
                    f"\u0394{AXIS_NAMES[j]} %{{y:+.4f}} mm<extra></extra>",
                )
            else:
                shown_as = dict(
                    marker=dict(size=8, color=colour, line=dict(color="white", width=1)),
                    hovertext=hover[which],
                    hoverinfo="text",
                )
            figure.add_trace(
                go.Scatter(
                    x=np.round(trajectory.offsets_mm[which, i], 4)
                    if long
                    else trajectory.offsets_mm[which, i],
                    y=np.round(trajectory.offsets_mm[which, j], 4)
                    if long
                    else trajectory.offsets_mm[which, j],
                    mode="markers",
                    name=name,
                    showlegend=column == 1,
                    **shown_as,
                ),
                row=1,
                col=column,
            )
        figure.update_xaxes(
            title_text=f"\u0394{AXIS_NAMES[i]} (mm)",
            row=1,
            col=column,
            gridcolor="#eaeef2",
            zerolinecolor="#afb8c1",
        )
        figure.update_yaxes(
            title_text=f"\u0394{AXIS_NAMES[j]} (mm)",
            row=1,
            col=column,
            gridcolor="#eaeef2",
            zerolinecolor="#afb8c1",
            scaleanchor=f"x{'' if column == 1 else column}",
            scaleratio=1,
        )
    kind = (
        "slides along its fitted line"
        if trajectory.line_mm is not None
        else "stays put if the joint is ideal"
    )
    s1, s2 = joint_parts(joint)
    title = (
        f"<b>{_t(joint.name)}</b> ({_t(joint.type)}): where {_t(s1)} sees the point of {_t(s2)}, "
        f"offsets from {fmt_vector(joint.location, 2)} mm; it {kind}"
    )
    if slides_on_a_line(joint.type) and trajectory.line_mm is None:
        title += " (no axis to draw)"
    if stride > 1:
        shown = fmt_count(len(trajectory.load_cases))
        title += f"<br>{shown} of the {fmt_count(n_points)} load cases shown (one in {stride})"
    figure.update_layout(
        title=dict(text=title, font=dict(size=14)),
        height=380,
        margin=dict(l=60, r=20, t=80, b=50),
        legend=dict(orientation="h", y=-0.25, x=0),
        font=dict(family=FONT),
        plot_bgcolor="white",
    )
    return figure
