"""The plotly figures show every user string as written, and draw results with holes in them."""

import numpy as np
import pytest

pytest.importorskip("plotly", reason="the HTML report needs plotly: pip install plotly")

from hardpoints.report._figures import residual_figure, scene_figure, trajectory_figure  # noqa: E402


def _texts(figure):
    """Every text plotly.js draws in SVG from the figure: names, hover texts, titles, annotations."""
    layout = figure.layout
    texts = [layout.title.text or ""]
    texts += [a.text for a in layout.annotations] + [a.text for a in layout.scene.annotations]
    for trace in figure.data:
        texts.append(trace.name or "")
        for key in ("hovertext", "text"):
            value = getattr(trace, key, None)
            texts += [] if value is None else [str(v) for v in np.ravel(np.asarray(value, dtype=object))]
        if trace.type == "bar":
            texts += list(trace.x)  # category tick labels
    return texts


def squeezed(text):
    """``text`` without its whitespace: long names are wrapped, a space turned into a line break."""
    return "".join(text.split())


def _shown(figure, plotly_shows):
    shown = [plotly_shows(text) for text in _texts(figure)]
    allowed = {"b", "/b", "br"}  # the report's own markup
    assert all(set(tags) <= allowed for _, tags in shown), [t for t in shown if set(t[1]) - allowed]
    return " | ".join(text for text, _ in shown)


def test_the_3d_view_shows_part_mark_and_joint_names_as_written(hostile_result, hostile, plotly_shows):
    shown = squeezed(_shown(scene_figure(hostile_result), plotly_shows))
    for name in hostile["parts"].values():
        assert squeezed(f"|part {name}|") in shown  # the legend
    for mark in hostile["marks"].values():
        assert squeezed(f", mark {mark}") in shown  # the hover
    for name in hostile["joints"].values():
        assert squeezed(f"|joint {name}|") in shown


def test_the_3d_view_names_its_joints_in_svg_annotations_not_in_webgl_text(hostile_result, plotly_shows):
    figure = scene_figure(hostile_result)
    assert all("text" not in trace.mode for trace in figure.data if trace.type == "scatter3d")
    labels = [plotly_shows(a.text) for a in figure.layout.scene.annotations]
    assert all(set(tags) <= {"br"} for _, tags in labels)  # a long name is wrapped
    assert [squeezed(text) for text, _ in labels] == [squeezed(joint.name) for joint in hostile_result.joints]


def test_a_residual_chart_shows_load_cases_and_marks_as_written(hostile_result, hostile, plotly_shows):
    part = hostile_result.parts[0]  # the hostile spindle, with the outlier
    figure = residual_figure(hostile_result, part)
    bars = [trace for trace in figure.data if trace.type == "bar"]
    reference = hostile["load_cases"]["0"]
    cases = [case for case in hostile["load_cases"].values() if case != reference]
    assert [[plotly_shows(x)[0] for x in bar.x] for bar in bars] == [cases] * len(bars)
    names = [squeezed(plotly_shows(bar.name)[0]) for bar in bars]
    assert names == [squeezed(f"mark {m}") for m in hostile["marks"].values()]
    shown = _shown(figure, plotly_shows)
    assert f"{part.name}, outlier mark {hostile['marks']['3']}" in shown
    assert f"load case {hostile['load_cases']['5']}" in shown


def test_no_hovertemplate_holds_a_user_string(hostile_result):
    figures = [scene_figure(hostile_result)]
    figures += [residual_figure(hostile_result, part) for part in hostile_result.parts]
    figures += [trajectory_figure(hostile_result, joint) for joint in hostile_result.joints]
    assert all(trace.hovertemplate is None for figure in figures if figure for trace in figure.data)


def test_a_trajectory_chart_shows_its_parts_and_load_cases_as_written(hostile_result, hostile, plotly_shows):
    joint = hostile_result.joint(hostile["joints"]["strut"])
    shown = _shown(trajectory_figure(hostile_result, joint), plotly_shows)
    assert f"{joint.name} ({joint.type}): where {hostile['parts']['spindle']} sees the point of" in shown
    assert f"reference load case {hostile['load_cases']['0']}" in shown
    for case in hostile["load_cases"].values():
        assert f"load case {case}" in shown


def test_the_figures_draw_a_degenerate_result(degenerate_result):
    scene_figure(degenerate_result)
    for part in degenerate_result.parts:
        residual_figure(degenerate_result, part)
    for joint in degenerate_result.joints:
        trajectory_figure(degenerate_result, joint)


# ---------------------------------------------------------------------------------- long sweeps
@pytest.fixture(scope="module")
def sweep_result():
    import hardpoints as hp
    from hardpoints.testing import pseudo_mcpherson, sweep_positions

    travel, rack = sweep_positions(4500)
    scene = pseudo_mcpherson(np.random.default_rng(2), noise_mm=0.1, travel=travel, rack_travel=rack)
    # the closed form: the figures draw what any result holds (residuals, trajectories), and the
    # default maximum likelihood at 4500 load cases cost ten times its time (8-12 s)
    return hp.identify(scene.measurement, scene.mechanism, estimator="closed_form")


def test_a_long_sweep_draws_lines_of_the_residuals_rounded_to_a_tenth_of_a_micrometre(sweep_result):
    part = sweep_result.parts[1]
    figure = residual_figure(sweep_result, part)
    lines = [trace for trace in figure.data if trace.type == "scatter" and trace.mode == "lines"]
    assert len(lines) == len(part.marks) and not [t for t in figure.data if t.type == "bar"]
    reference = sweep_result.load_cases.index(sweep_result.reference_load_case)
    for m, trace in enumerate(lines):
        expected = np.delete(np.asarray(part.mark_residuals_mm)[:, m], reference)
        got = np.array([np.nan if v is None else v for v in trace.y], dtype=float)
        assert np.allclose(got, np.round(expected, 4), atol=0, rtol=0, equal_nan=True)
        assert trace.hovertemplate == "load case %{x}<br>%{y:.4f} mm"  # no user string in it
        assert trace.hovertext is None


def test_a_long_sweeps_trajectory_shows_one_load_case_in_three_the_reference_kept(sweep_result):
    joint = sweep_result.joint("ball_front")
    figure = trajectory_figure(sweep_result, joint)
    points = [trace for trace in figure.data if trace.mode == "markers"]
    shown = sum(len(trace.x) for trace in points) // 3  # three views
    assert shown == 1500  # 4500 load cases, one in 3, the reference (the first) among them
    assert "1500 of the 4500 load cases shown (one in 3)" in figure.layout.title.text
    offsets = np.asarray(joint.trajectory_mm) - joint.location
    first_view = [trace for trace in points][0]  # other load cases, top view: x and y
    kept = np.arange(4500)[::3]
    kept = kept[kept != sweep_result.load_cases.index(sweep_result.reference_load_case)]
    assert np.allclose(first_view.x, np.round(offsets[kept, 0], 4), atol=0, rtol=0)
    assert list(first_view.text) == [sweep_result.load_cases[k] for k in kept]
    templates = {trace.hovertemplate for trace in points}
    assert templates == {
        "load case %{text}<br>\u0394x %{x:+.4f} mm, \u0394y %{y:+.4f} mm<extra></extra>",
        "load case %{text}<br>\u0394x %{x:+.4f} mm, \u0394z %{y:+.4f} mm<extra></extra>",
        "load case %{text}<br>\u0394y %{x:+.4f} mm, \u0394z %{y:+.4f} mm<extra></extra>",
    }


def _label_boxes(points, texts, offsets):
    """Each label's box (left, right, top, bottom, px): its text's width and lines about its place."""
    from hardpoints.report._figures import LABEL_CHAR_PX

    boxes = []
    for point, text, offset in zip(points, texts, offsets):
        lines = text.split("<br>")
        width, height = LABEL_CHAR_PX * max(map(len, lines)) + 6, 15 * len(lines)
        x, y = point + offset
        boxes.append((x - width / 2, x + width / 2, y - height / 2, y + height / 2))
    return boxes


def _apart(a, b):
    return a[1] <= b[0] or b[1] <= a[0] or a[3] <= b[2] or b[3] <= a[2]


@pytest.mark.parametrize(
    "points",
    [
        np.zeros((6, 2)),  # six joints on one spot of the screen
        np.array([[0.0, 0.0], [8, 3], [16, -2], [-6, 9], [300, 0], [302, 4]]),  # two clusters
    ],
)
def test_joint_labels_are_placed_apart_and_off_every_joint(points):
    from hardpoints.report._figures import label_offsets

    texts = ["ball_front", "ball_rear", "tie_rod_outer", "x", "bushing_front", "a long<br>name in two lines"]
    offsets = label_offsets(points, texts)
    boxes = _label_boxes(points, texts, offsets)
    for k, a in enumerate(boxes):
        assert all(_apart(a, b) for b in boxes[k + 1 :]), (k, boxes)
        for x, y in points:  # no label covers a joint's marker (10 px about its centre)
            assert _apart(a, (x - 10, x + 10, y - 10, y + 10)), (k, x, y)
    assert np.all(np.linalg.norm(offsets, axis=1) <= 105.0 + 1e-9)  # each stays near its joint


def test_a_lone_joint_label_sits_beside_it():
    from hardpoints.report._figures import LABEL_RADII_PX, label_offsets

    (offset,) = label_offsets(np.array([[10.0, 20.0]]), ["strut"])
    assert np.isclose(np.linalg.norm(offset), LABEL_RADII_PX[0])  # the nearest place: nothing in the way
    assert label_offsets(np.zeros((0, 2)), []).shape == (0, 2)
