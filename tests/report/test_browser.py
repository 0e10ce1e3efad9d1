"""The HTML report in a real browser: headless Chromium loads it offline, with no console error,
draws the 3D view and the charts, shows every joint in the table, and shows every name as
written, everywhere, running nothing.

The report is that of the example with hostile names (``hostile_result``: tags, entities,
dollars, a template placeholder, a script closing the page's script; a flagged joint, a warning
and an outlier): one page, as loading one takes seconds.

Needs Debian's ``chromium`` and ``chromium-driver`` (``.ci/run`` installs them) and selenium.
Where they are missing, or Chromium cannot be started, the tests are skipped with a message
saying so; but when the environment variable ``CI`` is set (to anything but ``""``, ``0`` or
``false``) they fail instead: CI must not pass without the report having been seen in a browser.
"""

import importlib.util
import io
import json
import shutil
import time
from pathlib import Path

import numpy as np
import pytest
from under_ci import in_ci

from hardpoints.report import write_report

CHROMIUM = next(
    (p for p in ("/usr/bin/chromium", shutil.which("chromium") or "") if p and Path(p).exists()), None
)
CHROMEDRIVER = next(
    (p for p in ("/usr/bin/chromedriver", shutil.which("chromedriver") or "") if p and Path(p).exists()), None
)
FLAGS = (
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--window-size=1400,1000",
)
#: Run before any script of every page: an alert() from an injected name is recorded, not shown.
RECORD_ALERTS = "window.alert = function () { window.alerted = true; };"


def unavailable(reason: str) -> None:
    """Skip with ``reason``; fail instead under CI, where the browser must be there."""
    if in_ci():
        pytest.fail(f"{reason}; CI is set, so the report must be checked in a browser", pytrace=False)
    pytest.skip(f"{reason}; the report was not checked in a browser")


def test_without_a_browser_the_tests_fail_when_ci_is_set(monkeypatch):
    monkeypatch.setenv("CI", "true")
    with pytest.raises(pytest.fail.Exception, match="no chromium; CI is set"):
        unavailable("no chromium")


@pytest.mark.parametrize("value", [None, "", "0", "false"])
def test_without_a_browser_the_tests_are_skipped_when_ci_is_not_set(monkeypatch, value):
    if value is None:
        monkeypatch.delenv("CI", raising=False)
    else:
        monkeypatch.setenv("CI", value)
    with pytest.raises(pytest.skip.Exception, match="no chromium; the report was not checked"):
        unavailable("no chromium")


@pytest.fixture(scope="module")
def browser(tmp_path_factory):
    if importlib.util.find_spec("plotly") is None:
        unavailable("the HTML report needs plotly: pip install plotly")
    try:
        from selenium import webdriver
        from selenium.webdriver.chrome.service import Service
    except ImportError:
        unavailable("the browser test needs selenium (the test extra)")
    if CHROMIUM is None or CHROMEDRIVER is None:
        unavailable(
            "headless Chromium not found (install Debian's chromium and chromium-driver: "
            "apt-get install chromium chromium-driver)"
        )
    options = webdriver.ChromeOptions()
    options.binary_location = CHROMIUM
    for flag in FLAGS:
        options.add_argument(flag)
    options.add_argument(f"--user-data-dir={tmp_path_factory.mktemp('chromium-profile')}")
    options.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    try:
        driver = webdriver.Chrome(options=options, service=Service(executable_path=CHROMEDRIVER))
    except Exception as error:  # noqa: BLE001 - whatever stops Chromium from starting
        unavailable(f"headless Chromium could not be started ({type(error).__name__}: {error})")
    driver.set_page_load_timeout(60)
    try:
        driver.set_network_conditions(offline=True, latency=0, download_throughput=0, upload_throughput=0)
    except Exception:  # noqa: BLE001 - an older driver without network emulation: the page is still file://
        pass
    driver.execute_cdp_cmd("Page.addScriptToEvaluateOnNewDocument", {"source": RECORD_ALERTS})
    yield driver
    driver.quit()


@pytest.fixture(scope="module")
def page(browser, tmp_path_factory, request):
    """The browser console's messages while the report of ``hostile_result`` loaded."""
    path = tmp_path_factory.mktemp("report") / "report.html"
    write_report(request.getfixturevalue("hostile_result"), path)
    browser.get(path.as_uri())
    _wait_for(browser, "return !!(window.Plotly && document.querySelector('#scene-3d canvas'))")
    _wait_for(browser, "return document.querySelectorAll('.js-plotly-plot').length >= 13")
    _wait_for(browser, "return document.querySelectorAll('#scene-3d .annotation-text').length >= 7")
    time.sleep(1.0)  # WebGL draws on the next frames
    return browser.get_log("browser")


@pytest.fixture
def loaded_report(page, hostile_result):
    return hostile_result


def _wait_for(driver, script, *args, timeout=30.0):
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if driver.execute_script(script, *args):
            return
        time.sleep(0.05)
    raise AssertionError(f"the page never satisfied: {script} {args}")


def _texts(browser, selector):
    """The text of every element matching ``selector``, exactly as in the DOM (no trimming)."""
    return browser.execute_script(
        "return Array.from(document.querySelectorAll(arguments[0])).map(e => e.textContent)", selector
    )


def squeezed(text):
    """``text`` without its whitespace: long names are wrapped, a space turned into a line break."""
    return "".join(text.split())


def _hover(browser, div, curve, point):
    """The hover label plotly.js shows for a point (its lines run together)."""
    # plotly.js throttles hovering: ask again until the label is that of the point
    _wait_for(
        browser,
        "const gd = document.getElementById(arguments[0]);"
        "Plotly.Fx.hover(gd, [{curveNumber: arguments[1], pointNumber: arguments[2]}]);"
        "const on = gd._hoverdata && gd._hoverdata[0];"
        "return !!on && on.curveNumber === arguments[1] && on.pointNumber === arguments[2]"
        " && !!gd.querySelector('.hovertext');",
        div,
        curve,
        point,
    )
    return "".join(_texts(browser, f"#{div} .hovertext"))


# ---------------------------------------------------------------------------------- the page
def test_the_report_loads_with_no_console_error(page):
    assert [entry for entry in page if entry["level"] in ("SEVERE", "ERROR")] == []


def test_every_joint_appears_in_the_table(browser, loaded_report):
    from selenium.webdriver.common.by import By

    rows = browser.find_elements(By.CSS_SELECTOR, "#joint-table tbody tr")
    names = [row.find_element(By.CSS_SELECTOR, "td").text for row in rows]
    assert names == [joint.name for joint in loaded_report.joints]
    assert all(row.is_displayed() for row in rows)


def test_the_3d_view_has_drawn(browser, loaded_report):
    from PIL import Image
    from selenium.webdriver.common.by import By

    scene = browser.find_element(By.ID, "scene-3d")
    browser.execute_script("arguments[0].scrollIntoView({block: 'center'});", scene)
    time.sleep(0.5)
    png = scene.screenshot_as_png

    pixels = np.asarray(Image.open(io.BytesIO(png)).convert("RGB")).astype(int)
    height, width, _ = pixels.shape
    assert width > 600 and height > 500
    # The part outlines and joint markers are saturated colours; the page, grid and axis planes are grey.
    coloured = (pixels.max(axis=-1) - pixels.min(axis=-1)) > 60
    plot_area = coloured[:, : int(width * 0.8)]  # the legend (right) has coloured swatches too
    assert plot_area.sum() > 2000, f"only {plot_area.sum()} coloured pixels: the 3D view looks blank"


def test_the_charts_have_drawn(browser, loaded_report):
    drawn = browser.execute_script(
        "return Array.from(document.querySelectorAll('[id^=residuals-], [id^=trajectory-]'))"
        ".map(d => d.querySelectorAll('.point, .bars path').length)"
    )
    assert len(drawn) == len(loaded_report.parts) + len(loaded_report.joints)
    assert all(n > 0 for n in drawn)


# ---------------------------------------------------------------------------------- hostile names
def test_no_script_or_handler_from_a_name_runs(browser, loaded_report):
    browser.execute_script(  # hover everything, in case a name made an element with a handler
        "document.querySelectorAll('body *').forEach("
        "e => e.dispatchEvent(new MouseEvent('mouseover', {bubbles: false})))"
    )
    assert browser.execute_script("return [typeof window.pwned, typeof window.alerted]") == [
        "undefined",
        "undefined",
    ]
    made = "return document.querySelectorAll('[onmouseover], [onerror], img').length"
    assert browser.execute_script(made) == 0


def test_no_link_from_a_name_exists_in_the_figures_or_the_page(browser, loaded_report):
    links = browser.execute_script(
        "return Array.from(document.querySelectorAll('a')).map(a => a.getAttribute('href') || "
        "a.getAttributeNS('http://www.w3.org/1999/xlink', 'href') || '')"
    )
    assert not [link for link in links if "example.com" in link]
    assert browser.execute_script("return document.querySelectorAll('.js-plotly-plot a').length") == 0


def test_the_legends_show_part_mark_and_joint_names_as_written(browser, loaded_report, hostile):
    scene = [squeezed(text) for text in _texts(browser, "#scene-3d .legendtext")]
    parts = [t for t in scene if t.startswith("part")]
    joints = [t for t in scene if t.startswith("joint")]
    assert parts == [squeezed(f"part {name}") for name in hostile["parts"].values()]
    assert joints == [squeezed(f"joint {name}") for name in hostile["joints"].values()]
    for k in range(len(hostile["parts"])):
        legend = [squeezed(text) for text in _texts(browser, f"#residuals-{k} .legendtext")]
        marks = [squeezed(f"mark {mark}") for mark in hostile["marks"].values()]
        assert [text for text in legend if text.startswith("mark")] == marks


def test_the_3d_view_labels_its_joints_as_written(browser, loaded_report, hostile):
    labels = _texts(browser, "#scene-3d .annotation-text")
    assert [squeezed(text) for text in labels] == [squeezed(name) for name in hostile["joints"].values()]


def test_the_tick_labels_show_the_load_cases_as_written(browser, loaded_report, hostile):
    reference = hostile["load_cases"]["0"]
    cases = [case for case in hostile["load_cases"].values() if case != reference]
    for k in range(len(hostile["parts"])):
        assert _texts(browser, f"#residuals-{k} .xtick text") == cases


def test_the_hover_of_a_bar_shows_part_mark_and_load_case_as_written(browser, loaded_report, hostile):
    part = hostile["parts"]["spindle"]
    marks = list(hostile["marks"].values())
    cases = [case for key, case in hostile["load_cases"].items() if key != "0"]
    for m, mark in enumerate(marks):  # each mark, each at another load case
        shown = _hover(browser, "residuals-0", m, 2 * m)
        assert shown.startswith(f"{part}, mark {mark}load case {cases[2 * m]}")


def test_the_hover_of_a_trajectory_shows_the_load_case_as_written(browser, loaded_report, hostile):
    cases = [case for key, case in hostile["load_cases"].items() if key != "0"]
    shown = [_hover(browser, "trajectory-0", 0, k) for k in range(len(cases))]
    assert [text.split("offset")[0] for text in shown] == [f"load case {case}" for case in cases]


def test_the_titles_show_names_as_written(browser, loaded_report, hostile):
    for k, name in enumerate(hostile["parts"].values()):
        assert _texts(browser, f"#residuals-{k} .gtitle")[0].startswith(f"{name}: 4 marks")
    strut = loaded_report.joint(hostile["joints"]["strut"])
    title = _texts(browser, f"#trajectory-{len(hostile['joints']) - 1} .gtitle")[0]
    s1, s2 = strut.parts
    assert title.startswith(f"{strut.name} (strut): where {s1} sees the point of {s2}")


def test_the_table_shows_joint_and_part_names_as_written(browser, loaded_report):
    rows = browser.execute_script(
        "return Array.from(document.querySelectorAll('#joint-table tbody tr'))"
        ".map(r => Array.from(r.cells).slice(0, 4).map(c => c.textContent))"
    )
    assert rows == [[j.name, j.type, *j.parts] for j in loaded_report.joints]


def test_the_page_shows_the_mechanism_source_warning_and_note_as_written(browser, loaded_report, hostile):
    text = browser.execute_script("return document.body.textContent")
    for name in (hostile["mechanism"], hostile["source"], hostile["warning"], hostile["note"]):
        assert name in text, json.dumps(name)
    assert browser.title == f"hardpoints report: {hostile['mechanism']}"


# ---------------------------------------------------------------------------------- layout at 1400 px
@pytest.fixture(scope="module")
def _example_tab_handle(browser, page, tmp_path_factory, example_result):
    """The report of the example (ordinary names), loaded once in a second tab of the 1400 px
    window (a page load takes seconds); the hostile page's tab stays the current one."""
    path = tmp_path_factory.mktemp("example") / "example.html"
    write_report(example_result, path)
    first = browser.current_window_handle
    browser.switch_to.new_window("tab")
    try:
        browser.get(path.as_uri())
        _wait_for(browser, "return document.querySelectorAll('#scene-3d .annotation-text').length >= 7")
        time.sleep(0.5)  # the annotations are placed on the next frames
        handle = browser.current_window_handle
    finally:
        browser.switch_to.window(first)
    yield handle
    browser.switch_to.window(handle)
    browser.close()
    browser.switch_to.window(first)


@pytest.fixture
def example_tab(browser, _example_tab_handle):
    """The browser on the example's tab; back on the hostile page's after the test. The tests
    that use it only read the page (its layout), so each sees it as loaded."""
    first = browser.current_window_handle
    browser.switch_to.window(_example_tab_handle)
    try:
        yield browser
    finally:
        browser.switch_to.window(first)


TABLE_BOXES = """
const wrap = document.getElementById('joint-table').parentElement;
const box = e => { const r = e.getBoundingClientRect(); return [r.left, r.right, r.top, r.bottom]; };
return {
  window: document.documentElement.clientWidth,
  page: document.documentElement.scrollWidth,
  wrap: box(wrap),
  overflow: getComputedStyle(wrap).overflowX,
  scroll: [wrap.scrollWidth, wrap.clientWidth],
  last: box(document.querySelector('#joint-table thead th:last-child')),
  first: box(document.querySelector('#joint-table tbody td:first-child')),
};
"""


def test_the_joint_table_fits_a_1400_px_window(example_tab):
    # the hostile suite's finding: at 1400 px the last column ("determined") was cut off
    assert example_tab.execute_script("return window.innerWidth") == 1400
    boxes = example_tab.execute_script(TABLE_BOXES)
    wrap_left, wrap_right = boxes["wrap"][:2]
    assert boxes["scroll"][0] <= boxes["scroll"][1], "the table is wider than its box"
    assert boxes["last"][1] <= wrap_right + 0.5 and wrap_right <= boxes["window"]
    assert boxes["page"] <= boxes["window"]  # nor does anything else widen the page


def test_a_table_wider_than_its_box_scrolls_in_it_keeping_the_joint_names(browser, loaded_report):
    # long unbreakable names (the hostile ones) make the table wider than 1400 px: it scrolls in
    # its box, the page does not, and the joint's name stays in view on the left
    boxes = browser.execute_script(TABLE_BOXES)
    assert boxes["scroll"][0] > boxes["scroll"][1] and boxes["overflow"] in ("auto", "scroll")
    assert boxes["page"] <= boxes["window"] and boxes["wrap"][1] <= boxes["window"]
    try:
        browser.execute_script("document.getElementById('joint-table').parentElement.scrollLeft = 1e6")
        scrolled = browser.execute_script(TABLE_BOXES)
        wrap_left, wrap_right = scrolled["wrap"][:2]
        assert wrap_left - 0.5 <= scrolled["last"][0] and scrolled["last"][1] <= wrap_right + 0.5
        assert abs(scrolled["first"][0] - wrap_left) < 1.5  # the name column, stuck to the left
        shown = browser.execute_script(
            "const td = document.querySelector('#joint-table tbody td:first-child');"
            "td.scrollIntoView({block: 'center', inline: 'nearest'});"
            "const q = td.getBoundingClientRect();"
            "const at = document.elementFromPoint(q.left + 5, q.top + q.height / 2);"
            "return td.contains(at);"
        )
        assert shown, "the joint's name is covered by the cells scrolled under it"
    finally:
        browser.execute_script("document.getElementById('joint-table').parentElement.scrollLeft = 0")


def test_the_joint_labels_of_the_3d_view_do_not_overlap(example_tab):
    boxes = example_tab.execute_script(
        "return Array.from(document.querySelectorAll('#scene-3d .annotation-text')).map(e => {"
        " const r = e.getBoundingClientRect(); return [r.left, r.right, r.top, r.bottom, e.textContent]; })"
    )
    assert len(boxes) == 7
    for k, a in enumerate(boxes):
        for b in boxes[k + 1 :]:
            apart = a[1] <= b[0] or b[1] <= a[0] or a[3] <= b[2] or b[3] <= a[2]
            assert apart, f"the labels {a[4]!r} and {b[4]!r} overlap"
