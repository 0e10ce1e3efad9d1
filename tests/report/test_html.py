"""The HTML report: self-contained, every joint in the table, summary first, no NaN shown as a number."""

import copy
import html
import re
import subprocess
import sys
from html.parser import HTMLParser
from pathlib import Path

import pytest

import hardpoints as hp

pytest.importorskip("plotly", reason="the HTML report needs plotly: pip install 'hardpoints[report]'")

from hardpoints.io.model import read_model
from hardpoints.report import ReportError, report_html, write_report  # noqa: E402


class Page(HTMLParser):
    """The visible text (scripts and styles left out), the ids in order, and the joint table's rows."""

    def __init__(self, html: str) -> None:
        super().__init__()
        self.text: list[str] = []
        self.ids: list[str] = []
        self.rows: list[list[str]] = []
        self.scripts: list[dict] = []
        self._skip = 0
        self._in_table = False
        self._cell: list[str] | None = None
        self.feed(html)

    def handle_starttag(self, tag, attrs):
        attrs = dict(attrs)
        if "id" in attrs:
            self.ids.append(attrs["id"])
        if tag in ("script", "style"):
            self._skip += 1
            if tag == "script":
                self.scripts.append(attrs)
        if tag == "table" and attrs.get("id") == "joint-table":
            self._in_table = True
        if self._in_table and tag == "tr":
            self.rows.append([])
        if self._in_table and tag in ("td", "th"):
            self._cell = []

    def handle_endtag(self, tag):
        if tag in ("script", "style"):
            self._skip -= 1
        if tag == "table":
            self._in_table = False
        if self._in_table and tag in ("td", "th") and self._cell is not None:
            self.rows[-1].append("".join(self._cell).strip())
            self._cell = None

    def handle_data(self, data):
        if self._skip:
            return
        self.text.append(data)
        if self._cell is not None:
            self._cell.append(data)

    @property
    def visible(self) -> str:
        return " ".join(self.text)


@pytest.fixture(scope="module")
def example_page(request):
    result = request.getfixturevalue("example_result")
    return report_html(result)


def test_every_joint_of_the_result_is_a_row_of_the_table(example_result, example_page):
    page = Page(example_page)
    header, *rows = page.rows
    assert header[:4] == ["joint", "type", "S1", "S2"]
    assert [row[0] for row in rows] == [j.name for j in example_result.joints]
    strut = rows[-1]
    assert strut[1:4] == ["strut", "spindle", "chassis"]
    assert strut[4] == f"{example_result.joint('strut').location[0]:.3f}"


def test_every_length_column_says_mm(example_page):
    header = Page(example_page).rows[0]
    assert {"x (mm)", "y (mm)", "z (mm)", "rms residual (mm)", "uncertainty (mm)"} <= set(header)


def test_the_summary_comes_first_then_the_3d_view_table_residuals_and_trajectories(
    example_result, example_page
):
    ids = Page(example_page).ids
    order = ["summary", "attention", "view", "scene-3d", "joints", "joint-table", "residuals", "trajectories"]
    assert [i for i in ids if i in order] == order
    assert sum(i.startswith("residuals-") for i in ids) == len(example_result.parts)
    assert sum(i.startswith("trajectory-") for i in ids) == len(example_result.joints)


def test_flagged_joints_and_warnings_lead_the_summary(troubled_result):
    page = Page(report_html(troubled_result))
    text = page.visible
    attention = text.index("Needs attention")
    flagged = text.index("joint strut is NOT well determined")
    warning = text.index("dropped from load case '7'")
    facts = text.index("reference load case")
    assert attention < flagged < warning < facts
    strut_row = next(row for row in page.rows if row[0] == "strut")
    assert strut_row[-1] == "NO"


def test_no_nan_or_infinity_is_printed_as_a_number(troubled_result):
    html = report_html(troubled_result)
    visible = Page(html).visible
    assert not re.search(r"\b(nan|inf|infinity)\b", visible, flags=re.IGNORECASE), visible
    # ...nor in the figures' hover texts and titles (the plotly.js library itself aside)
    figure_data = "".join(re.findall(r"Plotly\.newPlot\((.*?)\)\s*};?", html, flags=re.S))
    assert figure_data
    assert not re.search(r"\b(NaN|Infinity)\b", figure_data)
    assert "undetermined" in visible


def test_the_report_is_self_contained(example_page):
    page = Page(example_page)
    assert not any("src" in attrs for attrs in page.scripts), "no script may load from elsewhere"
    assert not re.search(r"<link[^>]+href=", example_page)
    assert "cdn.plot.ly" not in example_page.split("Plotly.newPlot", 1)[1]
    assert len(example_page) > 1_000_000  # plotly.js inline
    assert example_page.count("Plotly.newPlot") == 1 + 5 + 7  # 3D view, parts, joints


def test_a_report_from_json_reads_the_same_joints(example_result, tmp_path):
    hp.write_result_json(example_result, tmp_path / "result.json")
    result = hp.read_result(tmp_path / "result.json")
    rows = Page(report_html(result)).rows[1:]
    assert [row[0] for row in rows] == [j.name for j in example_result.joints]


def test_a_joint_without_uncertainty_says_not_computed_and_the_summary_says_how(troubled_result):
    page = Page(report_html(troubled_result))
    rows = {row[0]: row for row in page.rows[1:]}
    header = page.rows[0]
    column = header.index("uncertainty (mm)")
    assert rows["tie_rod_outer"][column] == "not computed"
    assert rows["strut"][column] == "undetermined"
    assert rows["ball_front"][column].startswith("95%: ")
    assert "first order, propagated from the mark noise (not computed for 1 of the 7 joints)" in page.visible


def test_the_report_of_a_truth_file_says_it_is_a_truth(tmp_path):
    import hardpoints as hp

    truth = hp.read_result(
        Path(__file__).resolve().parents[2] / "examples" / "pseudo_mcpherson" / "truth.json"
    )
    page = Page(report_html(truth))
    assert "The true joints of hardpoints.testing.pseudo_mcpherson" in page.visible
    assert "none: the true joints of a simulation" in page.visible
    assert [row[0] for row in page.rows[1:]] == [j.name for j in truth.joints]


def test_outliers_are_drawn_in_their_parts_chart(example_result):
    result = copy.deepcopy(example_result)
    result.outliers = [{"part": "spindle", "mark": "3", "load_case": "5", "offset_mm": 0.5}]
    html = report_html(result)
    assert "outlier, left out of the fit" in html
    assert "largest: mark 3 in load case 5, 0.5000 mm" in html


def test_write_report_writes_html(example_result, tmp_path):
    path = tmp_path / "report.html"
    write_report(example_result, path)
    assert path.read_text(encoding="utf-8").startswith("<!DOCTYPE html>")
    assert [p.name for p in tmp_path.iterdir()] == ["report.html"]


def test_an_unknown_format_is_an_error_and_writes_nothing(example_result, tmp_path):
    with pytest.raises(ReportError, match="unknown report format 'pdf'; choose one of html, png"):
        write_report(example_result, tmp_path / "report.pdf", format="pdf")
    assert list(tmp_path.iterdir()) == []


def test_a_failed_report_leaves_an_earlier_file_intact(example_result, tmp_path, monkeypatch):
    path = tmp_path / "report.html"
    path.write_text("earlier report")

    def failing_replace(source, target):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr("os.replace", failing_replace)
    with pytest.raises(OSError, match="No space left"):
        write_report(example_result, path)
    assert path.read_text() == "earlier report"
    assert [p.name for p in tmp_path.iterdir()] == ["report.html"]  # no temporary file left behind


def test_importing_hardpoints_imports_no_plotting_library():
    code = (
        "import sys, hardpoints, hardpoints.report; "
        "print([m for m in ('plotly', 'matplotlib') if m in sys.modules])"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"


@pytest.fixture(scope="module")
def hostile_page(request):
    return report_html(request.getfixturevalue("hostile_result"))


def test_hostile_names_are_the_page_text_as_written(hostile_page, hostile):
    text = Page(hostile_page).visible
    for name in [hostile["mechanism"], hostile["source"], hostile["warning"], hostile["note"]]:
        assert name in text
    for name in [*hostile["parts"].values(), *hostile["joints"].values()]:
        assert name in text
    assert f"reference load case '{hostile['load_cases']['0']}'" in text


def test_hostile_names_fill_the_joint_table_as_written(hostile_result, hostile_page):
    rows = Page(hostile_page).rows[1:]
    assert [row[:4] for row in rows] == [[j.name, j.type, *j.parts] for j in hostile_result.joints]


def test_the_page_title_is_the_mechanism_as_written(hostile_page, hostile):
    title = re.search(r"<title>(.*?)</title>", hostile_page, flags=re.S).group(1)
    assert html.unescape(title) == f"hardpoints report: {hostile['mechanism']}"


def test_no_name_can_close_a_script_or_open_an_element(example_page, hostile_page, hostile):
    # the example's names hold no "<": every script and element of its page is the report's own
    for tag in ("<script", "</script", "<img", "<a "):
        assert hostile_page.count(tag) == example_page.count(tag), tag
    names = [*hostile["parts"].values(), *hostile["joints"].values(), *hostile["load_cases"].values()]
    for name in [n for n in names if "<" in n]:
        assert name not in hostile_page


def test_a_degenerate_result_makes_a_page_that_can_be_written(degenerate_result, tmp_path):
    write_report(degenerate_result, tmp_path / "report.html")
    assert Page((tmp_path / "report.html").read_text(encoding="utf-8")).rows[0][0] == "joint"


def test_a_result_with_nan_everywhere_prints_no_nan_as_a_number(nan_result):
    html = report_html(nan_result)
    visible = Page(html).visible
    assert not re.search(r"\bnan\b", visible, flags=re.IGNORECASE), visible
    figure_data = "".join(re.findall(r"Plotly\.newPlot\((.*?)\)\s*};?", html, flags=re.S))
    assert not re.search(r"\b(NaN|nan)\b", figure_data)


def test_the_suspension_characteristics_have_their_section_and_a_json_round_trip_keeps_it(tmp_path):
    from hardpoints import sim
    from hardpoints.io.result import read_result, write_result_json

    simulation = sim.simulate(
        read_model("mcpherson"), fz=[1000, 4000, 7000], rack=[-40, 0, 40], noise_mm=0.02, seed=3
    )
    result = hp.identify(simulation.measurement, simulation.mechanism)
    write_result_json(result, tmp_path / "r.json")
    for shown in (result, read_result(tmp_path / "r.json")):
        page = report_html(shown)
        assert "<a href='#suspension'>Suspension</a>" in page and "id='suspension-table'" in page
        assert shown.suspension is not None
        kpi = shown.suspension.reference["kingpin_inclination_deg"]
        sigma = shown.suspension.reference_sigma["kingpin_inclination_deg"]
        assert (
            f"<td>kingpin inclination</td><td class='num'>{kpi:.3f}</td><td class='num'>{sigma:.3f}</td>"
            in page
        )
        camber = shown.suspension.camber_deg[0]
        assert f"<tr><td>{shown.load_cases[0]}</td><td class='num'>{camber:.3f}</td>" in page
        assert "roll centre height" in page
    assert "id='suspension'" not in report_html(
        hp.identify(
            simulation.measurement,
            simulation.mechanism.__class__(name="no corner", joints=simulation.mechanism.joints),
        )
    )
