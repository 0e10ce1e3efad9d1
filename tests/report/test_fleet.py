"""The fleet page of a batch run: every input and joint, each deviation, valid and self-contained."""

import copy
import csv
import io
import json
import re
from html.parser import HTMLParser

import numpy as np
import pytest

pytest.importorskip("plotly", reason="the fleet page needs plotly")

from hardpoints.io.summary import failed_row, summary_csv_text, summary_rows  # noqa: E402
from hardpoints.report import fleet_html  # noqa: E402

#: Known shifts of every joint of the example, per input (mm): the deviations the page must show.
OFFSETS = {
    "cars/car00/marks.csv": np.array([0.0, 0.0, 0.0]),
    "cars/car01/marks.csv": np.array([0.5, -0.25, 1.0]),
    "cars/car02/marks.csv": np.array([-1.5, 0.75, 0.125]),
    "cars/car03/marks.csv": np.array([2.0, 0.5, -3.0]),
}
FAILED = {"cars/car04/marks.csv": "cars/car04/marks.csv: line 3: a decimal comma in column 'x'"}
VOID = {"meta", "br", "img", "input", "link", "hr", "wbr", "col", "area", "base", "source"}


def shifted(result, offset, *, name_of=lambda name: name):
    copied = copy.deepcopy(result)
    for joint in copied.joints:
        joint.name = name_of(joint.name)
        if joint.location is not None:
            joint.location = np.asarray(joint.location, dtype=float) + offset
    return copied


def fleet_rows(result, offsets=OFFSETS, failed=FAILED, name_of=lambda name: name):
    rows = []
    for k, (name, offset) in enumerate(offsets.items()):
        status = "done" if k % 2 == 0 else "up to date"
        rows += summary_rows(
            shifted(result, offset, name_of=name_of), input=name, status=status, result_path=f"r{k}.json"
        )
    for name, error in failed.items():
        rows.append(failed_row(name, error))
    return rows


class Checked(HTMLParser):
    """Every element closed in order (void elements aside), the visible text, the ids, the scripts."""

    def __init__(self, page):
        super().__init__(convert_charrefs=True)
        self.open, self.text, self.ids, self.scripts, self.skip = [], [], [], [], 0
        self.feed(page)
        self.close()
        assert self.open == [], f"unclosed: {self.open}"

    def handle_starttag(self, tag, attrs):
        attrs = dict(attrs)
        if "id" in attrs:
            self.ids.append(attrs["id"])
        if tag == "script":
            self.scripts.append(attrs)
        if tag in ("script", "style"):
            self.skip += 1
        if tag not in VOID:
            self.open.append(tag)

    def handle_endtag(self, tag):
        if tag in VOID:
            return
        assert self.open and self.open[-1] == tag, (tag, self.open[-3:])
        self.open.pop()
        if tag in ("script", "style"):
            self.skip -= 1

    def handle_data(self, data):
        if not self.skip:
            self.text.append(data)

    @property
    def visible(self):
        return " ".join(" ".join(self.text).split())


def figures(page):
    """The data of every plotly figure on the page: div id -> list of traces (plain JSON)."""
    out = {}
    for match in re.finditer(r'Plotly\.newPlot\(\s*"([^"]+)",\s*', page):
        out[match.group(1)], _ = json.JSONDecoder().raw_decode(page, match.end())
    return out


@pytest.fixture(scope="module")
def page(request):
    return fleet_html(fleet_rows(request.getfixturevalue("example_result")), title="hardpoints fleet: cars")


def test_the_page_is_valid_html_and_self_contained(page):
    assert page.startswith("<!DOCTYPE html>")
    checked = Checked(page)
    assert not any("src" in attrs for attrs in checked.scripts), "no script may load from elsewhere"
    assert not re.search(r"<link[^>]+href=", page)
    assert len(page) > 1_000_000  # plotly.js inline
    assert page.count("Plotly.newPlot") == 7  # one figure per joint


def test_every_joint_and_every_input_is_on_the_page(example_result, page):
    checked = Checked(page)
    rows = re.findall(r"<tr data-joint='([^']*)'", page)
    assert rows == [j.name for j in example_result.joints]
    data = figures(page)
    assert sorted(data) == [f"fleet-{k}" for k in range(7)]
    for traces in data.values():
        scatter = [t for t in traces if t["type"] == "scatter"]
        assert [t["name"] for t in scatter] == ["x (mm)", "y (mm)", "z (mm)"]
        for trace in scatter:
            assert trace["x"] == list(OFFSETS)  # every input that gave a location, in order
    assert "5 inputs (2 done, 2 up to date, 1 failed), 7 joints" in checked.visible


def test_each_point_is_the_inputs_deviation_from_the_fleet_median(example_result, page):
    offsets = np.array(list(OFFSETS.values()))
    expected = offsets - np.median(offsets, axis=0)
    for k, joint in enumerate(example_result.joints):
        traces = figures(page)[f"fleet-{k}"]
        scatter = [t for t in traces if t["type"] == "scatter"]
        boxes = [t for t in traces if t["type"] == "box"]
        for c in range(3):
            assert np.allclose(scatter[c]["y"], expected[:, c], atol=1e-9), (joint.name, c)
            assert np.allclose(boxes[c]["y"], expected[:, c], atol=1e-9)
            assert scatter[c]["error_y"]["array"] == [joint.error_95_mm] * 4
        hover = scatter[0]["hovertext"][1]
        assert (
            f"x = {joint.location[0] + 0.5:.3f} mm" in hover
            and f"deviation {expected[1, 0]:+.3f} mm" in hover
        )


def test_the_table_gives_the_medians_and_spreads(example_result, page):
    offsets = np.array(list(OFFSETS.values()))
    ball = example_result.joint("ball_front")
    row = re.search(r"<tr data-joint='ball_front'>(.*?)</tr>", page).group(1)
    cells = re.findall(r"<td[^>]*>(.*?)</td>", row)
    median = ball.location + np.median(offsets, axis=0)
    spread = offsets.max(axis=0) - offsets.min(axis=0)
    assert cells[:3] == ["ball_front", "spherical", "4"]
    assert cells[3:9] == [f"{v:.3f}" for v in [*median, *spread]]
    assert cells[10] == "0"


def test_the_failed_inputs_are_listed_with_their_errors(page):
    checked = Checked(page)
    assert "1 of 5 inputs failed" in checked.visible
    assert "cars/car04/marks.csv : line 3: a decimal comma in column 'x'" in checked.visible
    assert "failures" in checked.ids


def test_the_summary_read_back_from_csv_makes_the_same_figures(example_result, page):
    text = summary_csv_text(fleet_rows(example_result))
    read = list(csv.DictReader(io.StringIO(text)))
    assert all(isinstance(v, str) for row in read for v in row.values())
    again = fleet_html(read, title="hardpoints fleet: cars")
    assert figures(again) == figures(page)


def test_undetermined_joints_are_crosses_and_no_nan_reaches_the_figures(example_result):
    rows = fleet_rows(example_result)
    for row in rows:
        if row["input"] == "cars/car02/marks.csv" and row["joint"] == "strut":
            row["determined"] = False
            row["error_95_mm"] = float("nan")
        if row["input"] == "cars/car03/marks.csv" and row["joint"] == "ball_rear":
            row["x_mm"] = None  # no location: left out of that joint's figure
    page = fleet_html(rows)
    assert not re.search(r"\b(NaN|Infinity)\b", "".join(json.dumps(t) for t in figures(page).values()))
    strut = [t for t in figures(page)["fleet-6"] if t["type"] == "scatter"][0]
    assert strut["marker"]["symbol"] == ["circle", "circle", "x", "circle"]
    assert strut["error_y"]["array"][2] is None
    ball_rear = [t for t in figures(page)["fleet-1"] if t["type"] == "scatter"][0]
    assert ball_rear["x"] == list(OFFSETS)[:3]
    assert re.search(r"<tr data-joint='strut' class='flagged'>", page)


def test_a_fleet_of_failures_makes_a_page_without_figures():
    page = fleet_html([failed_row("a.csv", "a.csv: not found"), failed_row("b.csv", "b.csv: empty")])
    checked = Checked(page)
    assert "2 of 2 inputs failed" in checked.visible
    assert "Plotly.newPlot" not in page


HOSTILE_INPUTS = {
    "</script><script>window.pwned=1</script>.csv": np.zeros(3),
    "<b onmouseover=alert(1)>x</b>.csv": np.ones(3),
    "a & b $x$ %{y}.csv": -np.ones(3),
}


def test_hostile_names_are_shown_as_written(example_result, hostile, plotly_shows):
    joints = hostile["joints"]
    rows = fleet_rows(
        example_result,
        offsets=HOSTILE_INPUTS,
        failed={"<img src=x onerror=alert(2)>.csv": "<i>broken</i> & $x$"},
        name_of=lambda name: joints[name],
    )
    page = fleet_html(rows, title="<b>fleet</b> </script>")
    plain = fleet_html(
        fleet_rows(example_result, offsets={f"car{k}.csv": v for k, v in enumerate(HOSTILE_INPUTS.values())})
    )
    for tag in ("<script", "</script", "<img", "<b ", "<a "):
        assert page.count(tag) == plain.count(tag), tag
    checked = Checked(page)
    for name in [*joints.values(), "<img src=x onerror=alert(2)>.csv", "<i>broken</i> & $x$"]:
        assert name in checked.visible
    for traces in figures(page).values():
        scatter = [t for t in traces if t["type"] == "scatter"][0]
        assert [plotly_shows(label) for label in scatter["x"]] == [(name, []) for name in HOSTILE_INPUTS]
