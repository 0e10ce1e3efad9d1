"""The command line as a hostile user meets it: every case exits with its status and one line, and
no file changes or appears.

Reader-specific cases (malformed CSV and IGES files) are in ``tests/io/test_csv_hostile.py`` and
``tests/io/test_iges_hostile.py``.
"""

import importlib
import io
import json
import re
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

import hardpoints as hp

EXAMPLE = Path(__file__).resolve().parent.parent / "examples" / "pseudo_mcpherson"


@pytest.fixture
def work(tmp_path, monkeypatch):
    """A folder holding a copy of the example (marks.csv, mechanism.toml), made the current folder."""
    for name in ("marks.csv", "mechanism.toml"):
        shutil.copy(EXAMPLE / name, tmp_path / name)
    monkeypatch.chdir(tmp_path)
    return tmp_path


IDENTIFY = ("identify", "marks.csv", "-m", "mechanism.toml")
JOINT = '[[joints]]\nname = "j"\ntype = "spherical"\nparts = ["spindle", "front_arm"]\n'
RESULT = '{"schema": "hardpoints.result/1", "joints": [], '


# ------------------------------------------------------------------ data loss
@pytest.mark.parametrize(
    ("options", "fragments"),
    [
        (("-o", "marks.csv"), ("--output marks.csv is the measurement marks.csv", "never writes over")),
        (("--csv", "mechanism.toml"), ("--csv mechanism.toml is the mechanism file mechanism.toml",)),
        (("--report", "./marks.csv"), ("--report marks.csv is the measurement marks.csv",)),
        (("-o", "r.json", "--csv", "r.json"), ("--output r.json and --csv r.json are the same file",)),
        (("-o", "/dev/null"), ("cannot write /dev/null: it is a character device, not a regular file",)),
        (("-o", "ok.json", "--csv", "no/j.csv"), ("cannot write no/j.csv: no such folder 'no'",)),
        (("-o", ""), ("--output '': an empty path",)),
        (("-o", "."), ("cannot write .: it is a folder",)),
        (("--report", "r.pdf"), ("r.pdf", "html", "png")),
        (("--iges", "-"), ("--iges -: standard output is not available",)),
    ],
)
def test_identify_refuses_an_output_before_any_work(cli, work, snapshot, options, fragments):
    before = snapshot(work)
    out = cli(*IDENTIFY, *options)
    assert out.code == 1
    out.one_line_error(*fragments)
    assert out.stdout == ""  # refused before the work: no table
    assert snapshot(work) == before


def test_an_output_inside_the_iges_input_folder_that_is_an_input_is_refused(cli, work, snapshot):
    hp.write_measurement_iges(hp.read_measurement("marks.csv"), work / "cases", layout="per-file")
    before = snapshot(work)
    out = cli("identify", "cases", "-m", "mechanism.toml", "--iges", "cases/0.igs")
    assert out.code == 1
    out.one_line_error("--iges cases/0.igs is the measurement cases/0.igs")
    assert snapshot(work) == before


def test_report_refuses_to_overwrite_the_result_it_reads(cli, work, snapshot):
    assert cli(*IDENTIFY, "-q", "-o", "r.json").code == 0
    before = snapshot(work)
    out = cli("report", "r.json", "--output", "r.json")
    assert out.code == 1
    out.one_line_error("--output r.json is the result file r.json")
    assert snapshot(work) == before


def test_simulate_refuses_to_overwrite_its_model_file(cli, work, snapshot):
    from hardpoints import sim

    model = Path(sim.__file__).parent / "models" / "mcpherson-rigid.toml"
    shutil.copy(model, work / "corner.mechanism.toml")
    before = snapshot(work)
    out = cli("simulate", "corner.mechanism.toml", "-o", "corner.csv", "--fz", "1000,4000")
    assert out.code == 1
    out.one_line_error("corner.mechanism.toml is the model file corner.mechanism.toml")
    assert snapshot(work) == before


def test_demo_refuses_a_file_as_its_folder(cli, work, snapshot):
    before = snapshot(work)
    out = cli("demo", "--folder", "marks.csv")
    assert out.code == 1
    out.one_line_error("--folder marks.csv: exists and is not a folder")
    assert snapshot(work) == before


def test_an_output_symlink_is_followed_and_stays_a_link(cli, work):
    (work / "real.json").write_text("stale")
    (work / "link.json").symlink_to("real.json")
    assert cli(*IDENTIFY, "-q", "-o", "link.json").code == 0
    assert (work / "link.json").is_symlink()
    assert json.loads((work / "real.json").read_text())["schema"] == "hardpoints.result/2"


def test_results_to_standard_output_replace_the_table(cli, work):
    out = cli(*IDENTIFY, "-o", "-")
    assert out.code == 0 and json.loads(out.stdout)["schema"] == "hardpoints.result/2"
    out = cli(*IDENTIFY, "--csv", "-")
    assert out.code == 0 and out.stdout.splitlines()[0].startswith("joint,type,S1,S2,x_mm")


def test_sigterm_while_writing_leaves_the_earlier_files(work):
    # stdout is a pipe nobody reads: the JSON of 72 load cases (about 300 kB) overfills it and the
    # command blocks while writing it, after the CSV is already in place; SIGTERM then must put the
    # earlier CSV back. The load cases are the example's, each given 8 times under new labels.
    rows = (work / "marks.csv").read_text().splitlines()
    copies = [f"{k}-{row}" if k else row for k in range(8) for row in rows[1:]]
    (work / "marks.csv").write_text("\n".join([rows[0], *copies]) + "\n")
    (work / "j.csv").write_text("earlier")
    process = subprocess.Popen(
        [sys.executable, "-m", "hardpoints", *IDENTIFY, "-o", "-", "--csv", "j.csv"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
    )
    deadline = time.monotonic() + 60
    while (work / "j.csv").read_text() == "earlier" and process.poll() is None:
        assert time.monotonic() < deadline
        time.sleep(0.02)  # wait until the CSV is renamed into place
    time.sleep(0.2)
    assert process.poll() is None, process.stderr.read()
    assert (work / "j.csv").read_text().startswith("joint,type")
    process.send_signal(signal.SIGTERM)
    _, err = process.communicate(timeout=30)
    assert process.returncode == 130, err
    assert err.decode().strip().endswith("interrupted (the outputs of a run are written all or none)")
    assert (work / "j.csv").read_text() == "earlier"
    assert sorted(p.name for p in work.iterdir()) == ["j.csv", "marks.csv", "mechanism.toml"]


# ------------------------------------------------------------------ options
@pytest.mark.parametrize(
    ("options", "fragment"),
    [
        (("--noise-mm", "inf"), "Invalid value for '--noise-mm': inf: must be a finite number of mm"),
        (("--noise-mm", "1e300"), "Invalid value for '--noise-mm': 1e+300: must be at most 100 mm"),
        (("--noise-mm", "-0.1"), "'--noise-mm': -0.1: must be at least 0 mm"),
        (("--max-sigma-mm", "-1"), "'--max-sigma-mm': -1.0: must be greater than 0"),
        (("--max-sigma-mm", "nan"), "'--max-sigma-mm': nan: must be a finite number"),
        (("--seed", "-1"), "Invalid value for '--seed': -1 is not in the range x>=0"),
        (("--monte-carlo", "-5"), "Invalid value for '--monte-carlo'"),
        (("--monte-carlo", "x"), "Invalid value for '--monte-carlo'"),
        (
            ("--monte-carlo", "1"),
            "Invalid value for '--monte-carlo': 1: give 0 (no Monte Carlo check) or at least 2",
        ),
        # a usage error as in batch (the options are checked by one object); it was bad input (status 1)
        (("--solver", "fast"), "Invalid value for '--solver': 'fast': expected default or paper"),
        # the Monte Carlo check re-runs the closed form, which the default estimator is not
        (
            ("--monte-carlo", "20"),
            "Invalid value for '--monte-carlo': 20 with estimator = 'maximum_likelihood' (the default): the "
            "Monte Carlo check re-runs the closed form; name estimator = 'closed_form' (on the command line, "
            "--estimator closed-form)",
        ),
        (("--bogus",), "No such option"),  # click's words: 8.1 "No such option: --bogus", 8.2 '--bogus'
        (("--bogus",), "--bogus"),
    ],
)
def test_a_bad_option_is_a_one_line_usage_error(cli, work, snapshot, options, fragment):
    before = snapshot(work)
    out = cli(*IDENTIFY, "-o", "r.json", *options)
    assert out.code == 2
    out.one_line_error(fragment, "(see hardpoints identify --help)")
    assert snapshot(work) == before


def test_a_missing_argument_is_a_one_line_usage_error(cli, work):
    out = cli("identify")
    assert out.code == 2
    out.one_line_error("Missing argument")


@pytest.mark.parametrize(
    ("args", "missing"),
    [
        (("identify", "marks.csv"), "Missing option '--mechanism' / '-m'"),
        (("simulate",), "Missing argument 'MODEL'"),
        (("report",), "Missing argument 'RESULT_PATH'"),
        (("plan",), "Missing argument 'MODEL'"),
        (("fit", "marks.csv", "--inputs", "loads.csv"), "Missing option '--model' / '-m'"),
        (("fit", "marks.csv", "-m", "mcpherson"), "Missing option '--inputs'"),
        (("batch", "marks.csv", "-m", "mechanism.toml"), "Missing option '--output-dir' / '-o'"),
    ],
)
def test_every_required_argument_and_option_is_asked_for_in_one_line(cli, work, snapshot, args, missing):
    # a required one has no default: none reaches the command (click >= 8.3 would pass an explicit
    # default None on to it, and the command would fail on it as a bug)
    before = snapshot(work)
    out = cli(*args)
    assert out.code == 2
    out.one_line_error(missing, f"(see hardpoints {args[0]} --help)")
    assert snapshot(work) == before


@pytest.mark.parametrize(
    ("options", "fragments"),
    [
        (("--noise-mm", "0.001"), ("the given mark noise 0.001 mm is far below what the pose fits show",)),
        (
            ("--estimator", "closed-form", "--monte-carlo", "100000000"),
            ("monte_carlo = 100000000", "GB of memory", "use at most"),
        ),
        (("--reference", "nine"), ("reference load case 'nine' does not exist",)),
    ],
)
def test_a_value_the_data_contradict_is_bad_input(cli, work, snapshot, options, fragments):
    before = snapshot(work)
    out = cli(*IDENTIFY, "-o", "r.json", *options)
    assert out.code == 1
    out.one_line_error(*fragments)
    assert snapshot(work) == before


def test_a_flag_given_a_value_is_named_and_the_good_file_is_not_blamed(cli, work):
    out = cli(*IDENTIFY, "--quiet", "true")
    assert out.code == 1
    message = out.one_line_error("1 more measurement argument(s) follow (true)", "takes no value")
    assert "unknown measurement format" not in message


def test_help_shows_flags_as_switches_and_the_exit_codes(cli):
    out = cli("identify", "--help")
    assert out.code == 0
    assert "-q, --quiet " in out.stdout and "<bool>" not in out.stdout
    assert "2 usage error; 3 a joint not determined by the data; 70 internal" in " ".join(out.stdout.split())
    assert "'-': standard output" in " ".join(out.stdout.split())


def _commands() -> list[str]:
    from hardpoints.cli import app

    return sorted(app.list_commands(None))


@pytest.mark.parametrize("command", ["", *_commands()])
def test_h_is_help_for_the_app_and_every_command(cli, command):
    words = [command] if command else []
    long, short = cli(*words, "--help"), cli(*words, "-h")
    assert short.code == long.code == 0
    assert short.stdout == long.stdout and short.stderr == long.stderr == ""
    assert "-h, --help " in short.stdout


# ------------------------------------------------------------------ mechanism and result files
@pytest.mark.parametrize(
    ("text", "fragments"),
    [
        ("a = " + "[" * 5000 + "]" * 5000, ("not a mechanism file: arrays or tables nested too deeply",)),
        ('[parts]\n"²" = "spindle"\n', ("[parts] entry '²'", "1 to 9 digits")),
        ('[parts]\n"' + "9" * 5000 + '" = "spindle"\n', ("[parts] entry", "1 to 9 digits")),
        (
            JOINT + "guess = [1e300, 0, 0]\n",
            ("joint 'j': guess [1e+300, 0.0, 0.0] is beyond 1e+06 mm (1 km)",),
        ),
        (JOINT.replace("spherical", "ball"), ("unknown joint type 'ball'",)),
    ],
)
def test_a_hostile_mechanism_file_is_one_line(cli, work, snapshot, text, fragments):
    mechanism = text if "[[joints]]" in text else text + "\n" + JOINT
    (work / "mechanism.toml").write_text(mechanism)
    before = snapshot(work)
    out = cli(*IDENTIFY, "-o", "r.json")
    assert out.code == 1
    out.one_line_error("mechanism.toml", *fragments)
    assert snapshot(work) == before


def _edited(data, path, value):
    """``data`` with the field at ``path`` (a list of keys and indices) set to ``value``."""
    target = data
    for key in path[:-1]:
        target = target[key]
    target[path[-1]] = value
    return data


@pytest.mark.parametrize(
    ("path", "value", "fragment"),
    [
        (
            ["joints", 0, "location"],
            [1.0, 2.0],
            "$.joints[0].location: expected a list of 3 numbers or null, found a list of 2",
        ),
        (
            ["joints", 2, "rms_residual_mm"],
            "0.1",
            "$.joints[2].rms_residual_mm: expected a number or null, found the text",
        ),
        (
            ["joints", 1, "residuals_mm"],
            [1, 2],
            "$.joints[1].residuals_mm: expected one value per load case (9), found 2",
        ),
        (
            ["parts", 0, "mark_residuals_mm", 0, 3],
            "x",
            "$.parts[0].mark_residuals_mm[0][3]: expected a number or null, found the text 'x'",
        ),
        (["joints", 0, "well_determined"], "yes", "$.joints[0].well_determined: expected true or false"),
        (["joints", 0, "extra"], {"a": json.loads("[" * 40 + "]" * 40)}, "nested more than 32 deep"),
        (["joints"], {}, "$.joints: expected a list, found a table"),
        (["warnings"], [None], "$.warnings[0]: expected text, found null"),
        (["joints", 3, "name"], "ball_front", "$.joints[3].name: the joint name 'ball_front' is given twice"),
    ],
)
def test_report_on_a_hand_edited_result_names_the_field(cli, work, snapshot, path, value, fragment):
    assert cli(*IDENTIFY, "-q", "-o", "r.json").code == 0
    data = json.loads((work / "r.json").read_text())
    (work / "r.json").write_text(json.dumps(_edited(data, path, value)))
    before = snapshot(work)
    out = cli("report", "r.json", "-o", "report.html")
    assert out.code == 1
    out.one_line_error("r.json: $.", fragment)
    assert snapshot(work) == before


@pytest.mark.parametrize(
    ("text", "fragment"),
    [
        ("[" * 5000 + "]" * 5000, "r.json: not a result file: lists or tables nested too deeply"),
        (RESULT + '"noise_mm": NaN}', "r.json: NaN is not a JSON value"),
        (RESULT + '"noise_mm": 1e400}', "$.noise_mm: expected a number or null"),
        (RESULT + '"noise_mm": ' + "1" * 5000 + "}", "r.json: not a result file"),
        (
            '{"schema": "hardpoints.result/0"}',
            "expected a result of schema 'hardpoints.result/2' (or the older",
        ),
        ("", "r.json: line 1: not valid JSON"),
    ],
)
def test_report_on_a_broken_result_file_is_one_line(cli, work, snapshot, text, fragment):
    (work / "r.json").write_text(text)
    before = snapshot(work)
    out = cli("report", "r.json", "-o", "report.html")
    assert out.code == 1
    out.one_line_error(fragment)
    assert snapshot(work) == before


def test_report_says_what_it_wrote(cli, work):
    assert cli(*IDENTIFY, "-q", "-o", "r.json").code == 0
    out = cli("report", "r.json", "-o", "report.html")
    assert out.code == 0 and out.stdout.startswith("wrote report.html: the HTML report of r.json (")


# ------------------------------------------------------------------ what is printed where
def test_quiet_hides_the_table_but_never_a_warning(cli, work):
    out = cli(*IDENTIFY, "-q")
    assert out.code == 0 and out.stdout == ""
    assert "hardpoints: warning: joint 'strut': the joint centre is weakly determined" in out.stderr


def test_a_bad_mark_is_warned_on_stderr_with_quiet(cli, work):
    lines = (work / "marks.csv").read_text().splitlines()
    case, part, mark, x, y, z = lines[40].split(",")
    lines[40] = ",".join([case, part, mark, str(float(x) + 2.0), y, z])
    (work / "marks.csv").write_text("\n".join(lines) + "\n")
    out = cli(*IDENTIFY, "-q")
    assert out.code == 0 and out.stdout == ""
    assert f"hardpoints: warning: mark '{mark}' of part '{part}' in load case '{case}' is 2" in out.stderr


def test_the_table_is_never_cut_short_on_a_narrow_terminal(work, monkeypatch):
    import io

    from hardpoints.io.table import print_joint_table

    class Terminal(io.StringIO):
        def isatty(self):
            return True

    monkeypatch.setenv("COLUMNS", "60")
    result = hp.identify(hp.read_measurement("marks.csv"), hp.read_mechanism("mechanism.toml"))
    screen = Terminal()
    print_joint_table(result, screen)
    text = re.sub(r"\x1b\[[0-9;]*m", "", screen.getvalue())  # without the colours
    assert "…" not in text and max(len(line) for line in text.splitlines()) <= 60
    for joint in result.joints:  # every value whole
        assert joint.name in text and joint.type in text
        assert " ".join(f"{v:.3f}" for v in joint.location) in text


def test_names_with_markup_print_as_written(work):
    import io

    from hardpoints.io.table import print_joint_table

    result = hp.identify(hp.read_measurement("marks.csv"), hp.read_mechanism("mechanism.toml"))
    result.joints[0].name = "[bold]ball[/bold]"
    result.mechanism = "[red]car[/]"
    stream = io.StringIO()
    print_joint_table(result, stream)
    assert "[bold]ball[/bold]" in stream.getvalue() and "[red]car[/]" in stream.getvalue()


# ------------------------------------------------------------------ the Python API
def test_identify_on_paths_says_to_read_the_files_first():
    with pytest.raises(TypeError, match=r"must be a Measurement, got str 'marks.csv'; read the file first"):
        hp.identify("marks.csv", "mech.toml")


def test_identify_accepts_numpy_integers_and_refuses_numbers_as_text(work):
    import numpy as np

    m, mech = hp.read_measurement("marks.csv"), hp.read_mechanism("mechanism.toml")
    result = hp.identify(m, mech, estimator="closed_form", monte_carlo=np.int64(10), seed=np.int64(3))
    assert result.joints[0].monte_carlo.draws == 10
    with pytest.raises(TypeError, match=r"noise_mm must be a number of mm, got str '0.02'"):
        hp.identify(m, mech, noise_mm="0.02")
    with pytest.raises(TypeError, match="monte_carlo must be an integer, got float 10.0"):
        hp.identify(m, mech, monte_carlo=10.0)


def test_a_joint_spec_of_an_unknown_type_fails_when_made():
    with pytest.raises(hp.MechanismError, match=r"joint 'j': unknown joint type 'ball'; known types are "):
        hp.JointSpec("j", "ball", ("a", "b"))


def test_huge_coordinates_through_the_api_are_refused():
    import numpy as np

    points = np.zeros((2, 1, 3, 3))
    points[1, 0, 2, 1] = 1e308
    with pytest.raises(
        hp.MeasurementError, match=r"mark '3' of part 'p' in load case 'b': coordinate y = 1e\+308"
    ):
        hp.Measurement(points, ["a", "b"], ["p"], [["1", "2", "3"]])


def test_an_internal_error_is_one_line_and_status_70(cli, work, monkeypatch):
    pipeline = importlib.import_module("hardpoints.pipeline")  # (the command imports it as it runs)

    def broken(*args, **kwargs):
        raise ZeroDivisionError("a bug")

    monkeypatch.setattr(pipeline, "identify_handed", broken)  # what the command calls
    monkeypatch.delenv("HARDPOINTS_DEBUG", raising=False)
    out = cli(*IDENTIFY)
    assert out.code == 70
    assert out.stderr.count("\n") == 1
    assert out.stderr.startswith(
        "hardpoints: internal error: ZeroDivisionError: a bug (a bug: please report it"
    )


# ------------------------------------------------------------------ the simulator's inputs
def test_simulate_refuses_absurd_loads_in_one_line(cli, work, snapshot):
    before = snapshot(work)
    out = cli("simulate", "mcpherson", "--fz", "1e300", "-o", "m.csv")
    assert out.code == 1
    out.one_line_error("input 'fz': [1e+300] is beyond 1e+15; check the unit")
    assert snapshot(work) == before


@pytest.mark.parametrize(
    ("options", "fragment"),
    [
        (("--fz", "1000,,2000"), "item 2 of 3 is empty; expected finite numbers separated by commas"),
        (("--fz", "1000,2000,"), "item 3 of 3 is empty"),
        (("--rack", ",40"), "item 1 of 2 is empty"),
        (("--rack", "-40, ,40"), "item 2 of 3 is empty"),
        (("--rack", ""), "the whole value is empty"),
        (("--fz", "1000,heavy"), "expected finite numbers separated by commas"),
        (("--fz", "1000,heavy"), "e.g. --fz 1000,4000,7000; item 2, 'heavy', is not one"),
        (("--rack", "0,inf"), "e.g. --rack -40,0,40; item 2, 'inf', is not one"),
    ],
)
def test_simulate_refuses_a_load_list_with_an_empty_or_bad_item(cli, work, snapshot, options, fragment):
    before = snapshot(work)
    out = cli("simulate", "mcpherson", "-o", "m.csv", *options)
    assert out.code == 2
    out.one_line_error(f"Invalid value for '{options[0]}': '{options[1]}': ", fragment)
    out.one_line_error("(see hardpoints simulate --help)")
    assert snapshot(work) == before


@pytest.mark.parametrize("name", ["model.toml", "marks.txt", "marks.json", "run.v2"])
def test_simulate_refuses_an_output_that_is_neither_csv_nor_iges(cli, work, snapshot, name):
    before = snapshot(work)
    out = cli("simulate", "mcpherson", "-o", name)
    assert out.code == 1
    stem = name.rsplit(".", 1)[0]
    out.one_line_error(f"cannot write {name}: ", "written as .csv or .igs/.iges", f"e.g. {stem}.csv")
    assert snapshot(work) == before


@pytest.mark.parametrize(("name", "written"), [("m", "m.csv"), ("m.CSV", "m.csv"), ("m.iges", "m.iges")])
def test_simulate_takes_csv_iges_or_no_suffix(cli, work, name, written):
    out = cli("simulate", "mcpherson-rigid", "-q", "--fz", "1000,4000", "-o", name)
    assert out.code == 0, out.stderr
    stem = name.rsplit(".", 1)[0]
    assert {p.name for p in work.iterdir()} >= {written, f"{stem}.truth.json", f"{stem}.mechanism.toml"}


@pytest.mark.parametrize(
    ("old", "new", "fragment"),
    [
        (
            "front_bushing  = [60.0, 360.0, 160.0]",
            "front_bushing  = [1e308, 360.0, 160.0]",
            "hardpoints.front_bushing",
        ),
        ("radial = 1200.0", "radial = 1e308", "radial: 1e+308 is beyond 1e+15"),
        ("radial = 1200.0", 'radial = "stiff"', "radial: expected a number"),
        ("radial = 1200.0", "radial = -5.0", "must be at least 0"),
    ],
)
def test_a_hostile_model_file_is_one_line(cli, work, snapshot, old, new, fragment):
    from hardpoints import sim

    text = (Path(sim.__file__).parent / "models" / "mcpherson.toml").read_text()
    assert old in text
    (work / "corner.toml").write_text(text.replace(old, new, 1))
    before = snapshot(work)
    out = cli("simulate", "corner.toml", "-o", "m.csv")
    assert out.code == 1
    out.one_line_error("corner.toml", fragment)
    assert snapshot(work) == before


SLOW_WRITE = """
import os, sys, time
real_fsync, calls = os.fsync, []
def fsync(fd):  # the second temporary file (the report) is written: say so, and wait to be killed
    calls.append(fd)
    real_fsync(fd)
    if len(calls) == 2:
        open(sys.argv[1], "w").close()
        time.sleep(600)
os.fsync = fsync
from hardpoints.cli import main
main(sys.argv[2:])
"""


def test_a_run_killed_while_writing_leaves_nothing_behind_the_next_run(work):
    # kill -9 cannot be caught: the killed run leaves its temporary file (a 5 MB report); the next
    # run into the folder removes it, and writes its own outputs whole
    options = (*IDENTIFY, "-q", "-o", "r.json", "--report", "r.html")
    ready = work.parent / f"{work.name}.writing"
    killed = subprocess.Popen(
        [sys.executable, "-c", SLOW_WRITE, str(ready), *options], stderr=subprocess.PIPE
    )
    try:
        deadline = time.monotonic() + 120
        while not ready.exists():
            assert killed.poll() is None, killed.stderr.read()
            assert time.monotonic() < deadline
            time.sleep(0.02)
        killed.send_signal(signal.SIGKILL)
        killed.wait(timeout=30)
    finally:
        killed.kill()
        killed.wait()
    hidden = sorted(p for p in work.iterdir() if p.name.startswith("."))
    assert [p.name[:8] for p in hidden] == [".r.html.", ".r.json."], hidden
    assert all(p.name.endswith(".tmp") for p in hidden) and hidden[0].stat().st_size > 1e6
    assert not (work / "r.json").exists()  # the set of outputs is all or nothing
    done = subprocess.run([sys.executable, "-m", "hardpoints", *options], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    assert sorted(p.name for p in work.iterdir()) == ["marks.csv", "mechanism.toml", "r.html", "r.json"]
    assert json.loads((work / "r.json").read_text())["schema"] == "hardpoints.result/2"
    assert (work / "r.html").read_text().rstrip().endswith("</html>")


# ------------------------------------------------------------------ the measurement from standard input
def _stdin(monkeypatch, data: bytes) -> None:
    monkeypatch.setattr(sys, "stdin", io.TextIOWrapper(io.BytesIO(data), encoding="utf-8"))


def _without_source(path: Path) -> dict:
    document = json.loads(path.read_text())
    return {**document, "source": None}


def test_identify_reads_a_csv_from_standard_input_as_from_the_file(cli, work):
    piped = subprocess.run(
        [sys.executable, "-m", "hardpoints", "identify", "-", "--format", "csv", "-m", "mechanism.toml"]
        + ["-q", "-o", "piped.json"],
        input=(work / "marks.csv").read_bytes(),
        capture_output=True,
    )
    assert piped.returncode == 0, piped.stderr
    assert cli(*IDENTIFY, "-q", "-o", "file.json").code == 0
    assert json.loads((work / "piped.json").read_text())["source"] == "<stdin>"
    assert _without_source(work / "piped.json") == _without_source(work / "file.json")


def test_identify_reads_one_iges_file_from_standard_input(cli, work, monkeypatch):
    hp.write_measurement_iges(hp.read_measurement("marks.csv"), work / "all.igs", layout="one-file")
    _stdin(monkeypatch, (work / "all.igs").read_bytes())
    assert (
        cli("identify", "-", "--format", "iges", "-m", "mechanism.toml", "-q", "-o", "piped.json").code == 0
    )
    assert cli("identify", "all.igs", "-m", "mechanism.toml", "-q", "-o", "file.json").code == 0
    assert _without_source(work / "piped.json") == _without_source(work / "file.json")


@pytest.mark.parametrize(
    ("command", "options", "fragments"),
    [
        (IDENTIFY[:1], ("-",), ("Invalid value for '-'", "give --format csv or --format iges")),
        (IDENTIFY[:1], ("-", "--format", "c3d"), ("'c3d': C3D is read from its .c3d file", "csv or iges")),
        (IDENTIFY[:1], ("-", "--format", "CSV"), ("'CSV': expected csv or iges",)),
        (IDENTIFY[:1], ("-", "marks.csv", "--format", "csv"), ("- (standard input)", "given alone")),
        (
            IDENTIFY[:1],
            ("marks.csv", "--format", "csv"),
            ("format of a measurement read from standard input",),
        ),
        (
            IDENTIFY[:1],
            ("-", "--format", "csv", "--every", "2"),
            ("'--every'", "standard input is read as CSV"),
        ),
        (("fit",), ("-",), ("give --format csv or --format iges",)),
    ],
)
def test_standard_input_without_a_format_is_a_usage_error(
    cli, work, snapshot, monkeypatch, command, options, fragments
):
    _stdin(monkeypatch, (work / "marks.csv").read_bytes())
    before = snapshot(work)
    rest = (
        ("-m", "mechanism.toml")
        if command == ("identify",)
        else ("--model", "mcpherson", "--inputs", "l.csv")
    )
    out = cli(*command, *options, *rest)
    assert out.code == 2
    out.one_line_error(*fragments, f"(see hardpoints {command[0]} --help)")
    assert snapshot(work) == before


@pytest.mark.parametrize("command", ["identify", "fit"])
def test_an_error_in_standard_input_names_it_and_the_line(cli, work, snapshot, monkeypatch, command):
    rows = (work / "marks.csv").read_text().splitlines()
    rows[5] = rows[5].replace(".", ",", 1)  # a decimal comma on line 6
    _stdin(monkeypatch, "\n".join(rows).encode() + b"\n")
    before = snapshot(work)
    rest = (
        ("-m", "mechanism.toml") if command == "identify" else ("--model", "mcpherson", "--inputs", "l.csv")
    )
    out = cli(command, "-", "--format", "csv", *rest, "-o", "r.json")
    assert out.code == 1
    out.one_line_error("<stdin>: line 6: 7 fields, the header has 6", "decimal separator must be '.'")
    assert snapshot(work) == before


def test_an_output_that_is_the_file_standard_input_reads_is_refused(work, snapshot):
    # `identify - --format csv -o marks.csv < marks.csv`: the output would replace the input
    (work / "other.csv").symlink_to("marks.csv")
    before = snapshot(work)
    for output in ("marks.csv", "./other.csv"):
        with (work / "marks.csv").open("rb") as stdin:
            done = subprocess.run(
                [sys.executable, "-m", "hardpoints", *IDENTIFY[:1], "-", "--format", "csv", *IDENTIFY[2:]]
                + ["-o", output],
                stdin=stdin,
                capture_output=True,
                text=True,
            )
        assert done.returncode == 1
        assert done.stderr.count("\n") == 1, done.stderr
        assert (
            f"--output {output.removeprefix('./')} is the measurement, read from standard input"
            in done.stderr
        )
    assert snapshot(work) == before
