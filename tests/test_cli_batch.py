"""hardpoints batch on the command line: a real scheduler and workers, exit statuses, one-line errors."""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import fleet_inputs
import pytest

distributed = pytest.importorskip(
    "distributed", reason="hardpoints batch needs dask: pip install 'hardpoints[batch]'"
)

#: Seconds a started scheduler or worker may take to come up, and a batch to finish.
START_TIMEOUT_S = 60
RUN_TIMEOUT_S = 180


@pytest.fixture(scope="module")
def scheduler():
    """The address of an in-process Dask cluster (one worker thread), for the fast tests."""
    cluster = distributed.LocalCluster(
        n_workers=1, threads_per_worker=1, processes=False, dashboard_address="127.0.0.1:0", silence_logs=40
    )
    yield cluster.scheduler_address
    cluster.close()


@pytest.fixture
def fleet(tmp_path, monkeypatch):
    fleet_inputs.write_fleet(tmp_path / "cars", 3)
    monkeypatch.chdir(tmp_path)
    return tmp_path


# ---------------------------------------------------------------------------------- a real cluster
@pytest.fixture
def cluster(tmp_path):
    """A scheduler (``--port 0``, a scheduler file) and 2 single-threaded workers, each a process of its
    own, started in another folder; all stopped at the end, whatever happens."""
    processes: list[subprocess.Popen] = []
    logs = tmp_path / "dask-logs"
    elsewhere = tmp_path / "elsewhere"  # the workers' folder: they must read the inputs by absolute path
    logs.mkdir()
    elsewhere.mkdir()

    def start(name, *args):
        log = open(logs / f"{name}.log", "wb")  # noqa: SIM115 - closed with the process
        process = subprocess.Popen(
            [sys.executable, "-m", *args], cwd=elsewhere, stdout=log, stderr=subprocess.STDOUT,
            start_new_session=True,  # its own process group: a nanny's worker is stopped with it
        )  # fmt: skip
        log.close()
        processes.append(process)
        return process

    def failed_to_start(what):
        text = "\n".join(f"--- {p.name}\n{p.read_text(errors='replace')[-2000:]}" for p in logs.iterdir())
        pytest.fail(f"{what} did not start within {START_TIMEOUT_S} s\n{text}")

    file = tmp_path / "scheduler.json"
    try:
        scheduler = start(
            "scheduler", "distributed.cli.dask_scheduler", "--host", "127.0.0.1", "--port", "0",
            "--scheduler-file", str(file), "--no-dashboard",
        )  # fmt: skip
        deadline = time.monotonic() + START_TIMEOUT_S
        while not (file.exists() and file.read_text().strip()):
            if scheduler.poll() is not None or time.monotonic() > deadline:
                failed_to_start("the scheduler")
            time.sleep(0.1)
        address = json.loads(file.read_text())["address"]
        for k in range(2):
            start(
                f"worker{k}", "distributed.cli.dask_worker", "--scheduler-file", str(file), "--nthreads", "1",
                "--nworkers", "1", "--no-dashboard", "--name", f"worker{k}", "--memory-limit", "0",
            )  # fmt: skip
        with distributed.Client(address, timeout=START_TIMEOUT_S, set_as_default=False) as client:
            try:
                client.wait_for_workers(2, timeout=START_TIMEOUT_S)
            except TimeoutError:
                failed_to_start("2 workers")
        yield address
    finally:
        for process in processes:
            if process.poll() is None:
                os.killpg(process.pid, signal.SIGTERM)
        for process in processes:
            try:
                process.wait(timeout=20)
            except subprocess.TimeoutExpired:
                os.killpg(process.pid, signal.SIGKILL)
                process.wait(timeout=20)


def test_on_a_scheduler_and_two_workers_each_result_is_that_of_identify_alone(tmp_path, cluster, cli):
    fleet_inputs.write_fleet(tmp_path / "cars", 4, first_seed=10)
    command = [sys.executable, "-m", "hardpoints", "batch", "cars/*/marks.csv", "--mechanism-name",
               "mechanism.toml", "--output-dir", "results", "--scheduler", cluster]  # fmt: skip
    out = subprocess.run(command, cwd=tmp_path, capture_output=True, text=True, timeout=RUN_TIMEOUT_S)
    assert out.returncode == 0, out.stderr
    assert "Traceback" not in out.stderr
    assert out.stdout.startswith("4 inputs in ")
    assert "(2 Dask workers): 4 done, 0 up to date, 0 failed" in out.stdout
    for k in range(4):
        car = f"cars/car{k:02d}"
        alone = cli("identify", f"{car}/marks.csv", "-m", f"{car}/mechanism.toml", "-o", f"alone{k}.json",
                    "--allow-undetermined", "--quiet", cwd=tmp_path)  # fmt: skip
        assert alone.code == 0, alone.stderr
        # every byte, the joints' locations to the last bit, and the source as the user spelt it
        assert (tmp_path / "results" / f"car{k:02d}" / "marks.json").read_bytes() == (
            tmp_path / f"alone{k}.json"
        ).read_bytes()


def test_the_monte_carlo_options_of_identify_apply_to_every_input(fleet, scheduler, cli):
    # batch takes identify's whole option set (one declaration): the same seed gives each input the
    # result `identify` gives it alone, to the byte
    options = ("-m", "cars/mechanism.toml", "--estimator", "closed-form", "--monte-carlo", "5", "--seed", "7",
               "--no-uncertainty", "-q")  # fmt: skip
    out = cli("batch", "cars/car0[01]/marks.csv", "-o", "results", "--scheduler", scheduler, *options)
    assert out.code == 0, out.stderr
    for k in range(2):
        car = f"cars/car{k:02d}"
        alone = cli("identify", f"{car}/marks.csv", "-o", f"alone{k}.json", "--allow-undetermined", *options)
        assert alone.code == 0, alone.stderr
        written = Path(f"results/car{k:02d}/marks.json").read_bytes()
        assert written == Path(f"alone{k}.json").read_bytes()
        data = json.loads(written)
        assert data["uncertainty_method"] == "none"
        assert {j["monte_carlo"]["draws"] for j in data["joints"]} == {5}


# ---------------------------------------------------------------------------------- exit statuses
def test_a_failed_input_exits_1_with_one_line_each_and_a_last_line(fleet, scheduler, cli):
    Path("cars/car01/marks.csv").write_text("load_case,part,mark,x,y\n0,spindle,1,1.0,2.0\n")
    out = cli(
        "batch", "cars/*/marks.csv", "-m", "cars/mechanism.toml", "-o", "results", "--scheduler", scheduler
    )
    assert out.code == 1
    assert "Traceback" not in out.stderr + out.stdout
    lines = out.stderr.splitlines()
    assert lines[-1] == "hardpoints: error: 1 of 3 inputs failed; see results/summary.csv"
    assert lines[-2].startswith("hardpoints: error: cars/car01/marks.csv: line 1: header lacks column 'z'")
    assert all(line.startswith("hardpoints: warning: ") for line in lines[:-2])
    assert "3 inputs in " in out.stdout and ": 2 done, 0 up to date, 1 failed" in out.stdout
    assert Path("results/summary.csv").is_file() and Path("results/fleet.html").is_file()


def test_an_input_without_its_mechanism_fails_alone(fleet, scheduler, cli):
    os.remove("cars/car02/mechanism.toml")
    out = cli(
        "batch", "cars/*/marks.csv", "--mechanism-name", "mechanism.toml", "-o", "r", "--scheduler", scheduler
    )
    assert out.code == 1
    assert (
        "hardpoints: error: cars/car02/marks.csv: no mechanism file 'mechanism.toml' beside it" in out.stderr
    )
    assert out.stderr.splitlines()[-1] == "hardpoints: error: 1 of 3 inputs failed; see r/summary.csv"
    assert Path("r/car00/marks.json").is_file() and Path("r/car01/marks.json").is_file()


def test_joints_not_determined_exit_0_and_say_so(fleet, scheduler, cli):
    out = cli("batch", "cars/*/marks.csv", "-m", "cars/mechanism.toml", "-o", "results", "--scheduler",
              scheduler, "--max-sigma-mm", "0.001")  # fmt: skip
    assert out.code == 0, out.stderr
    assert "3 inputs with joints not determined by the data" in out.stdout
    assert (
        "hardpoints: warning: 3 of 3 inputs have joints not determined by the data (determined = false in "
        "results/summary.csv; their results are written)"
    ) in out.stderr.splitlines()


def test_a_rerun_says_up_to_date_and_force_redoes(fleet, scheduler, cli):
    args = (
        "batch",
        "cars/*/marks.csv",
        "-m",
        "cars/mechanism.toml",
        "-o",
        "results",
        "--scheduler",
        scheduler,
    )
    assert cli(*args).code == 0
    again = cli(*args)
    assert again.code == 0 and "(no Dask workers needed): 0 done, 3 up to date, 0 failed." in again.stdout
    forced = cli(*args, "--force")
    assert forced.code == 0 and ": 3 done, 0 up to date, 0 failed" in forced.stdout


def test_quiet_prints_nothing_but_warnings(fleet, scheduler, cli):
    out = cli("batch", "cars/*/marks.csv", "-m", "cars/mechanism.toml", "-o", "results", "--scheduler",
              scheduler, "--quiet")  # fmt: skip
    assert out.code == 0
    assert out.stdout == ""
    assert all(line.startswith("hardpoints: warning: ") for line in out.stderr.splitlines())


def test_an_output_folder_that_is_a_file_is_one_line_and_nothing_changes(fleet, cli, snapshot):
    before = snapshot(fleet)
    out = cli("batch", "cars/*/marks.csv", "-m", "cars/mechanism.toml", "-o", "cars/mechanism.toml")
    assert out.code == 1
    out.one_line_error("cannot write into cars/mechanism.toml", "is a file, not a folder")
    assert snapshot(fleet) == before


def test_a_pattern_that_matches_nothing_is_one_line(fleet, cli):
    out = cli("batch", "trucks/*.csv", "-m", "cars/mechanism.toml", "-o", "results")
    assert out.code == 1
    out.one_line_error("no input matches the pattern 'trucks/*.csv'")
    assert not Path("results").exists()


@pytest.mark.parametrize(
    "options, fragment",
    [
        ((), "give exactly one of --mechanism"),
        (
            ("-m", "cars/mechanism.toml", "--mechanism-name", "mechanism.toml"),
            "give exactly one of --mechanism",
        ),
        (("-m", "cars/mechanism.toml", "--workers", "0"), "--workers"),
        (("-m", "cars/mechanism.toml", "--workers", "2", "--scheduler", "tcp://127.0.0.1:1"), "give one"),
        (("-m", "cars/mechanism.toml", "--solver", "fast"), "'fast': expected default or paper"),
        (("-m", "cars/mechanism.toml", "--noise-mm", "-1"), "--noise-mm"),
    ],
)
def test_usage_errors_are_one_line_and_exit_2(fleet, cli, options, fragment):
    out = cli("batch", "cars/*/marks.csv", "-o", "results", *options)
    assert out.code == 2
    out.one_line_error(fragment)
    assert not Path("results").exists()


def test_without_dask_the_command_says_what_to_install(fleet, cli, monkeypatch):
    monkeypatch.setitem(sys.modules, "distributed", None)
    out = cli("batch", "cars/*/marks.csv", "-m", "cars/mechanism.toml", "-o", "results")
    assert out.code == 1
    assert (
        out.one_line_error()
        == 'hardpoints: error: hardpoints batch needs dask: pip install "hardpoints[batch]"\n'
    )


def test_sigterm_keeps_the_finished_results_whole_writes_no_summary_and_says_so(tmp_path):
    # 200 inputs on one local worker (chunks of 16); SIGTERM once the first results are written.
    fleet_inputs.write_fleet(tmp_path / "cars", 200)
    command = [
        sys.executable, "-m", "hardpoints", "batch", "cars/*/marks.csv", "--mechanism", "cars/mechanism.toml",
        "--output-dir", "results", "--workers", "1", "--quiet",
    ]  # fmt: skip
    process = subprocess.Popen(command, cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    deadline = time.monotonic() + 120
    while not list((tmp_path / "results").glob("car*/marks.json")) and process.poll() is None:
        assert time.monotonic() < deadline
        time.sleep(0.05)
    assert process.poll() is None, process.stderr.read()
    process.send_signal(signal.SIGTERM)
    _, err = process.communicate(timeout=60)
    assert process.returncode == 130, err
    assert err.decode().strip().splitlines()[-1] == (
        "hardpoints: interrupted: the results finished so far are kept in results; summary.csv and "
        "fleet.html are not written (run the same command again to go on: finished inputs are skipped)"
    )
    written = sorted((tmp_path / "results").rglob("*"))
    results = [p for p in written if p.is_file()]
    assert 0 < len(results) < 200
    assert all(p.suffix == ".json" and not p.name.startswith(".") for p in results)  # no temporary file
    for path in results:
        json.loads(path.read_text(encoding="utf-8"))  # each one whole


def test_an_output_folder_that_is_a_device_is_refused_as_one(cli, fleet):
    out = cli("batch", "cars/*/marks.csv", "--mechanism", "cars/mechanism.toml", "--output-dir", "/dev/null")
    assert out.code == 1
    assert out.stderr.strip() == (
        "hardpoints: error: cannot write into /dev/null: /dev/null is a device or another special file, "
        "not a folder; give another --output-dir"
    )
