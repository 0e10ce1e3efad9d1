"""The command line: results on disk, one-line errors, no traceback, no partial output."""

import json
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "pseudo_mcpherson"


def run(*args, cwd=None):
    return subprocess.run(
        [sys.executable, "-m", "hardpoints", *map(str, args)], capture_output=True, text=True, cwd=cwd
    )


def test_identify_writes_json_and_csv_and_prints_the_table(tmp_path):
    out = run(
        "identify", EXAMPLE / "marks.csv", "-m", EXAMPLE / "mechanism.toml",
        "-o", tmp_path / "r.json", "--csv", tmp_path / "r.csv",
    )  # fmt: skip
    assert out.returncode == 0, out.stderr
    data = json.loads((tmp_path / "r.json").read_text())
    names = [j["name"] for j in data["joints"]]
    assert names == [
        "ball_front",
        "ball_rear",
        "tie_rod_outer",
        "tie_rod_inner",
        "bushing_front",
        "bushing_rear",
        "strut",
    ]
    assert len((tmp_path / "r.csv").read_text().splitlines()) == 8
    for name in names:
        assert name in out.stdout
    assert "(mm)" in out.stdout


def test_quiet_prints_nothing(tmp_path):
    out = run("identify", EXAMPLE / "marks.csv", "-m", EXAMPLE / "mechanism.toml", "-q")
    assert out.returncode == 0 and out.stdout == ""


@pytest.mark.parametrize(
    ("csv_text", "message"),
    [
        ("", "the file is empty"),
        ("load_case,part,mark,x,y\n", "header lacks column 'z'"),
        ("load_case,part,mark,x,y,z\n0,spindle,1,a,2,3\n", "line 2: coordinate x = 'a' is not a number"),
    ],
)
def test_bad_input_is_one_line_and_exit_1(cli, tmp_path, csv_text, message):
    # the refusals in this process (the command line's main, as the process runs it; the cli
    # fixture): the tests around them run the command as a process
    bad = tmp_path / "bad.csv"
    bad.write_text(csv_text)
    result_path = tmp_path / "r.json"
    out = cli("identify", bad, "-m", EXAMPLE / "mechanism.toml", "-o", result_path)
    assert out.code == 1
    assert out.stderr.count("\n") == 1 and out.stderr.startswith("hardpoints: error: ")
    assert message in out.stderr and "bad.csv" in out.stderr
    assert "Traceback" not in out.stderr + out.stdout
    assert not result_path.exists()


def test_unknown_part_and_reference_are_clear_errors(cli, tmp_path):
    mech = tmp_path / "m.toml"
    mech.write_text('[[joints]]\nname = "j"\ntype = "spherical"\nparts = ["spindle", "hub"]\n')
    out = cli("identify", EXAMPLE / "marks.csv", "-m", mech)
    assert out.code == 1 and "part 'hub' of joint 'j' is not in" in out.stderr
    out = cli("identify", EXAMPLE / "marks.csv", "-m", EXAMPLE / "mechanism.toml", "--reference", "99")
    assert out.code == 1 and "reference load case '99' does not exist" in out.stderr


def test_an_existing_output_survives_a_failed_run(cli, tmp_path):
    result_path = tmp_path / "r.json"
    result_path.write_text("previous")
    out = cli("identify", tmp_path / "missing.csv", "-m", EXAMPLE / "mechanism.toml", "-o", result_path)
    assert out.code == 1 and "not found" in out.stderr
    assert result_path.read_text() == "previous"


def test_unwritable_output_is_a_one_line_error(cli, tmp_path):
    out = cli(
        "identify", EXAMPLE / "marks.csv", "-m", EXAMPLE / "mechanism.toml", "-o", tmp_path / "no" / "r.json"
    )
    assert out.code == 1 and out.stderr.startswith("hardpoints: error: cannot write")


def test_version_and_help():
    assert run("--version").stdout.startswith("hardpoints ")
    help_text = run("--help").stdout
    assert "identify" in help_text


def test_installed_command_exists():
    if shutil.which("hardpoints") is None:
        pytest.skip("the hardpoints command is not on PATH (package not installed with pip)")
    out = subprocess.run(["hardpoints", "--version"], capture_output=True, text=True)
    assert out.returncode == 0


def test_iges_measurement_gives_the_csv_result_and_iges_output(tmp_path):
    import hardpoints as hp

    measurement = hp.read_measurement(EXAMPLE / "marks.csv")
    hp.write_measurement_iges(measurement, tmp_path / "cases", layout="per-file")
    from_csv = run(
        "identify", EXAMPLE / "marks.csv", "-m", EXAMPLE / "mechanism.toml", "-o", tmp_path / "c.json"
    )
    cases = sorted((tmp_path / "cases").glob("*.igs"))
    from_iges = run(
        "identify",
        *cases,
        "-m",
        EXAMPLE / "mechanism.toml",
        "-o",
        tmp_path / "i.json",
        "--iges",
        tmp_path / "r.igs",
    )
    assert from_csv.returncode == 0 and from_iges.returncode == 0, from_iges.stderr
    a = json.loads((tmp_path / "c.json").read_text())["joints"]
    b = json.loads((tmp_path / "i.json").read_text())["joints"]
    for ja, jb in zip(a, b):
        assert max(abs(x - y) for x, y in zip(ja["location"], jb["location"])) < 1e-9
    # The result file reads back as IGES: one named point per joint.
    model = hp.io.iges.read_iges(tmp_path / "r.igs")
    names = {p.name for p in model.points}
    assert {j["name"] for j in a} <= names


def test_simulate_writes_marks_truth_and_mechanism_that_identify_reads(tmp_path):
    out = run(
        "simulate", "mcpherson-rigid", "--fz", "1000,4000,7000", "--rack", "-40,0,40",
        "--output", tmp_path / "marks.csv", "--body-motion", "--seed", "1",
    )  # fmt: skip
    assert out.returncode == 0, out.stderr
    assert "9 load cases" in out.stdout
    out = run(
        "identify", tmp_path / "marks.csv", "-m", tmp_path / "marks.mechanism.toml", "-o", tmp_path / "r.json"
    )
    assert out.returncode == 0, out.stderr
    result = json.loads((tmp_path / "r.json").read_text())
    truth = json.loads((tmp_path / "marks.truth.json").read_text())
    assert result["reference_load_case"] == truth["reference_load_case"]
    true = {j["name"]: j for j in truth["joints"]}
    for joint in result["joints"]:
        if joint["type"] in ("spherical", "spherical_translational", "elastic", "universal"):
            error = max(abs(a - b) for a, b in zip(joint["location"], true[joint["name"]]["location"]))
            assert error < 1e-6, joint["name"]


def test_simulate_to_iges_identifies_like_csv(tmp_path):
    common = (
        "simulate",
        "mcpherson",
        "--fz",
        "1000,7000",
        "--rack",
        "-40,0,40",
        "--noise-mm",
        "0.02",
        "--seed",
        "4",
    )
    assert run(*common, "--output", tmp_path / "a.csv").returncode == 0
    assert run(*common, "--output", tmp_path / "b.igs").returncode == 0
    for stem in ("a", "b"):
        suffix = ".csv" if stem == "a" else ".igs"
        # (6 load cases: the maximum likelihood does not determine the inner tie-rod joint across the
        # rack, where its information is mostly the noise of the rod's unexcited spin; status 3 then)
        out = run("identify", tmp_path / f"{stem}{suffix}", "-m", tmp_path / f"{stem}.mechanism.toml",
                  "-o", tmp_path / f"{stem}.json", "--allow-undetermined")  # fmt: skip
        assert out.returncode == 0, out.stderr
    a = json.loads((tmp_path / "a.json").read_text())["joints"]
    b = json.loads((tmp_path / "b.json").read_text())["joints"]
    for ja, jb in zip(a, b):
        assert max(abs(x - y) for x, y in zip(ja["location"], jb["location"])) < 1e-9, ja["name"]


def test_simulate_bad_numbers_and_unknown_model_are_one_line_errors(tmp_path):
    out = run("simulate", "mcpherson", "--fz", "1000,heavy", "--output", tmp_path / "m.csv")
    assert out.returncode == 2  # a usage error
    assert "Invalid value for '--fz': '1000,heavy': expected finite numbers separated by commas" in out.stderr
    out = run("simulate", "no-such-model", "--output", tmp_path / "m.csv")
    assert (
        out.returncode == 1 and out.stderr.startswith("hardpoints: error:") and "Traceback" not in out.stderr
    )


def test_demo_prints_the_papers_table_beside_this_run(tmp_path):
    out = run("demo", "--folder", tmp_path / "demo")
    assert out.returncode == 0, out.stderr
    for figure in ("3.2", "1.0", "6.9"):  # the paper's column
        assert figure in out.stdout
    assert "spherical_translational" in out.stdout and "strut" in out.stdout
    assert (tmp_path / "demo" / "mcpherson.result.json").exists()


def test_an_undetermined_joint_exits_3_unless_allowed(tmp_path):
    import numpy as np

    import hardpoints as hp
    from hardpoints.testing import two_part_scene

    # Rotations about one axis only: a ball joint's centre is free along it.
    measurement, _, _ = two_part_scene("revolute", np.random.default_rng(6))
    hp.write_measurement_csv(measurement, tmp_path / "m.csv")
    (tmp_path / "mech.toml").write_text('[[joints]]\nname = "j"\ntype = "spherical"\nparts = ["s1", "s2"]\n')
    args = ("identify", tmp_path / "m.csv", "-m", tmp_path / "mech.toml", "-o", tmp_path / "r.json")
    out = run(*args)
    assert out.returncode == 3 and "not determined by the data: j" in out.stderr
    assert json.loads((tmp_path / "r.json").read_text())["joints"][0]["well_determined"] is False
    assert run(*args, "--allow-undetermined").returncode == 0


def test_monte_carlo_option_writes_its_figures(tmp_path):
    out = run(
        "identify", EXAMPLE / "marks.csv", "-m", EXAMPLE / "mechanism.toml",
        "--estimator", "closed-form", "--monte-carlo", "200", "--seed", "3", "-o", tmp_path / "r.json", "-q",
    )  # fmt: skip
    assert out.returncode == 0, out.stderr
    joints = json.loads((tmp_path / "r.json").read_text())["joints"]
    assert all(j["monte_carlo"]["draws"] == 200 for j in joints)


def test_report_command_and_identify_report(tmp_path):
    pytest.importorskip("plotly")
    out = run("identify", EXAMPLE / "marks.csv", "-m", EXAMPLE / "mechanism.toml", "-o", tmp_path / "r.json",
              "--report", tmp_path / "a.html", "-q")  # fmt: skip
    assert out.returncode in (0, 3), out.stderr
    assert run("report", tmp_path / "r.json", "--output", tmp_path / "b.html").returncode == 0
    for name in ("a.html", "b.html"):
        html = (tmp_path / name).read_text()
        assert "tie_rod_inner" in html and "plotly" in html.lower()
    out = run("report", tmp_path / "r.json", "--format", "pdf", "--output", tmp_path / "c.pdf")
    assert out.returncode == 1 and out.stderr.startswith("hardpoints: error:")


def run_here(capsys, *args):
    """The command in this process (no start-up cost): exit status, stdout, stderr."""
    from hardpoints.cli import app

    code = app(args=[str(a) for a in args], prog_name="hardpoints", standalone_mode=False)
    out = capsys.readouterr()
    return code or 0, out.out, out.err


def test_simulate_names_a_failed_load_case_and_skips_it_on_request(tmp_path, capsys):
    model = tmp_path / "crank.toml"  # the link cannot reach the slider at rack 1000 mm
    shutil.copy(Path(__file__).parent / "sim" / "slider_crank.toml", model)
    marks = tmp_path / "marks.csv"
    args = ("simulate", model, "--rack", "0,100,1000", "-o", marks)
    code, _, err = run_here(capsys, *args)
    assert code == 1 and len(err.splitlines()) == 1 and not marks.exists()
    assert err.startswith(f"hardpoints: error: {model}: no static equilibrium found within 32 load steps")
    assert "for load case rack1000 (rack = 1000 mm);" in err
    assert err.endswith("(--skip-failed leaves them out)\n")
    code, out, err = run_here(capsys, *args, "--skip-failed", "--quiet")
    assert code == 0 and out == "" and marks.exists()  # warnings even with --quiet
    left_out, steered = err.splitlines()  # the crank turns by -56.4 degrees at rack 100 mm
    assert left_out.startswith(f"hardpoints: warning: {model}: no static equilibrium found")
    assert "load case rack1000 (rack = 1000 mm): left out of the measurement" in left_out
    assert steered.startswith(f"hardpoints: warning: {model}: body 'crank' (loaded by 'weight') is steered")
    assert "load case rack100 (-56.4 deg)" in steered
    assert marks.read_text().count("\nrack100,") == 9 and "rack1000" not in marks.read_text()  # 3 bodies x 3
