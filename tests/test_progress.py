"""Progress bars: drawn on a terminal only, never in a pipe or with quiet; items pass unchanged."""

import io
import subprocess
import sys

import pytest

from hardpoints.progress import progress_bar, progress_callback, show_progress, track


class FakeTerminal(io.StringIO):
    """A text stream that says it is a terminal, to see what a person would see."""

    def isatty(self) -> bool:
        return True


def test_track_yields_every_item_in_order():
    assert list(track(iter("abc"), description="letters", stream=io.StringIO())) == ["a", "b", "c"]


def test_track_prints_nothing_when_the_stream_is_not_a_terminal():
    stream = io.StringIO()
    assert sum(track(range(100), description="Monte Carlo", stream=stream)) == 4950
    assert stream.getvalue() == ""


def test_track_prints_nothing_when_disabled_even_on_a_terminal():
    stream = FakeTerminal()
    assert list(track(range(5), description="Monte Carlo", enabled=False, stream=stream)) == list(range(5))
    assert stream.getvalue() == ""


def test_track_draws_a_bar_with_its_description_and_count_on_a_terminal():
    stream = FakeTerminal()
    assert list(track(range(7), description="Monte Carlo draws", stream=stream)) == list(range(7))
    text = stream.getvalue()
    assert "Monte Carlo draws" in text
    assert "7/7" in text


def test_track_takes_a_total_for_an_iterable_without_a_length():
    stream = FakeTerminal()
    list(track((k for k in range(3)), total=3, description="sweep", stream=stream))
    assert "3/3" in stream.getvalue()


def test_track_draws_a_bar_without_an_end_when_the_total_is_unknown():
    stream = FakeTerminal()
    assert list(track((k for k in range(4)), description="sweep", stream=stream)) == [0, 1, 2, 3]
    assert "sweep" in stream.getvalue()


def test_progress_bar_advances_by_batches():
    stream = FakeTerminal()
    with progress_bar(total=1000, description="draws", stream=stream) as bar:
        assert bar.shown
        for _ in range(4):
            bar.advance(250)
    assert "1000/1000" in stream.getvalue()


def test_progress_bar_is_a_silent_no_op_in_a_pipe():
    stream = io.StringIO()
    with progress_bar(total=10, description="draws", stream=stream) as bar:
        assert not bar.shown
        bar.advance(10)
    assert stream.getvalue() == ""


def test_progress_bar_closes_when_the_work_raises():
    stream = FakeTerminal()
    with pytest.raises(RuntimeError, match="boom"):
        with progress_bar(total=3, description="draws", stream=stream) as bar:
            bar.advance(1)
            raise RuntimeError("boom")
    # The bar is gone (transient) and the terminal is given back: a new bar can start.
    with progress_bar(total=1, description="again", stream=stream) as bar:
        bar.advance(1)
    assert "again" in stream.getvalue()


def test_show_progress_is_false_for_a_closed_stream():
    stream = io.StringIO()
    stream.close()
    assert show_progress(True, stream) is False


def test_show_progress_defaults_to_stderr_at_call_time(monkeypatch):
    monkeypatch.setattr(sys, "stderr", FakeTerminal())
    assert show_progress() is True
    monkeypatch.setattr(sys, "stderr", io.StringIO())
    assert show_progress() is False


def test_importing_the_module_does_not_import_rich():
    code = "import sys, hardpoints.progress; print('rich.progress' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"


def test_progress_callback_follows_done_and_total_reported_by_the_work():
    stream = FakeTerminal()
    with progress_callback("Monte Carlo draws", stream=stream) as report:
        for done in (250, 500, 750, 1000):
            report(done, 1000)
    text = stream.getvalue()
    assert "Monte Carlo draws" in text
    assert "1000/1000" in text


def test_progress_callback_is_a_silent_no_op_when_quiet():
    stream = FakeTerminal()
    with progress_callback("Monte Carlo draws", enabled=False, stream=stream) as report:
        report(10, 10)
    assert stream.getvalue() == ""


def test_progress_callback_drives_identify_monte_carlo():
    from pathlib import Path

    import hardpoints as hp

    example = Path(__file__).resolve().parents[1] / "examples" / "pseudo_mcpherson"
    m = hp.read_measurement(example / "marks.csv")
    mech = hp.read_mechanism(example / "mechanism.toml")
    seen = []
    stream = FakeTerminal()
    with progress_callback("Monte Carlo draws", stream=stream) as report:

        def both(done, total):
            seen.append((done, total))
            report(done, total)

        hp.identify(m, mech, estimator="closed_form", monte_carlo=300, seed=1, progress=both)
    # The steps: screening, poses, 7 joints, 1 chunk of first-order uncertainty, 2 chunks of draws.
    assert seen == [(k, 12) for k in range(1, 13)]
    assert "12/12" in stream.getvalue()


def test_identify_draws_its_bar_on_a_terminal_and_nothing_with_quiet(tmp_path):
    # A long sweep through the real CLI with stderr on a pseudo-terminal: the bar shows the steps.
    import os
    import pty
    import re
    import subprocess
    import sys

    import numpy as np

    import hardpoints as hp
    from hardpoints.testing import pseudo_mcpherson, sweep_positions

    travel, rack = sweep_positions(1000)
    scene = pseudo_mcpherson(np.random.default_rng(0), noise_mm=0.05, travel=travel, rack_travel=rack)
    hp.io.write_measurement_csv(scene.measurement, tmp_path / "sweep.csv")
    (tmp_path / "mech.toml").write_text(scene.mechanism.to_toml(), encoding="utf-8")

    def run(*extra):
        main, secondary = pty.openpty()
        command = [sys.executable, "-m", "hardpoints", "identify", "sweep.csv", "-m", "mech.toml", *extra]
        env = {**os.environ, "COLUMNS": "100"}
        # read while it runs: a bar redrawn longer than the terminal's buffer holds would block it
        process = subprocess.Popen(
            command, cwd=tmp_path, stderr=secondary, stdout=subprocess.DEVNULL, env=env
        )
        os.close(secondary)
        chunks = []
        while True:
            try:
                chunk = os.read(main, 65536)
            except OSError:  # the terminal closed: all read
                break
            if not chunk:
                break
            chunks.append(chunk)
        os.close(main)
        process.wait()
        text = b"".join(chunks).decode("utf-8", "replace")
        return process.returncode, re.sub(r"\x1b\[[0-9;?]*[A-Za-z]", "", text)  # colours and moves out

    code, shown = run("-o", "result.json")
    assert code in (0, 3) and (tmp_path / "result.json").is_file()
    assert "Identifying" in shown and re.search(r"\b\d+/10\b", shown)  # 2 + 7 joints + 1 chunk
    # the bar's steps do not depend on the estimator (2 + joints + chunks): the closed form, a
    # fraction of the maximum likelihood's CPU, would draw the same bar if --quiet did not hide it
    code, shown = run("-o", "quiet.json", "--quiet", "--estimator", "closed-form")
    assert "Identifying" not in shown
