"""hardpoints.batch: many inputs on Dask, a result per input, the summary, reruns, the output rules.

Most tests share one in-process Dask cluster (one worker thread) for speed; the command-line
tests (``tests/test_cli_batch.py``) run one on real scheduler and worker processes.
"""

import csv
import math
import os
import subprocess
import sys
from pathlib import Path

import fleet_inputs
import pytest

import hardpoints as hp
from hardpoints.batch import BatchError, expand_inputs, result_paths, run_batch
from hardpoints.errors import InputError, OutputError

distributed = pytest.importorskip(
    "distributed", reason="hardpoints batch needs dask: pip install 'hardpoints[batch]'"
)

#: The columns of summary.csv as docs/batch.md lists them.
DOCUMENTED_COLUMNS = [
    "input", "status", "result", "joint", "type", "x_mm", "y_mm", "z_mm", "axis_x", "axis_y", "axis_z",
    "error_95_mm", "axis_error_95_deg", "determined", "noise_mm", "n_warnings", "error",
]  # fmt: skip


@pytest.fixture(scope="module")
def client():
    cluster = distributed.LocalCluster(
        n_workers=1, threads_per_worker=1, processes=False, dashboard_address="127.0.0.1:0", silence_logs=40
    )
    dask_client = distributed.Client(cluster, set_as_default=False)
    yield dask_client
    dask_client.close()
    cluster.close()


@pytest.fixture
def fleet(tmp_path, monkeypatch):
    """Three cars under ``tmp_path/cars``, the working folder ``tmp_path``."""
    fleet_inputs.write_fleet(tmp_path / "cars", 3)
    monkeypatch.chdir(tmp_path)
    return tmp_path


class Unusable:
    """A Dask client that fails the test if the run gets as far as using it."""

    def __getattr__(self, name):
        raise AssertionError(f"the run used its Dask client ({name}) although it should have stopped before")


def read_summary(path):
    with open(path, newline="", encoding="utf-8") as handle:
        return list(csv.DictReader(handle))


# ---------------------------------------------------------------------------------- inputs and names
def test_patterns_expand_to_sorted_inputs_each_once(fleet):
    found = expand_inputs(["cars/car02/marks.csv", "cars/*/marks.csv", "./cars/car01/marks.csv"])
    assert found == ["cars/car00/marks.csv", "cars/car01/marks.csv", "cars/car02/marks.csv"]
    assert expand_inputs("cars/**/marks.csv") == found


def test_a_pattern_that_matches_nothing_is_named(fleet):
    with pytest.raises(InputError, match="no input matches the pattern 'trucks/\\*/marks.csv'"):
        expand_inputs(["cars/*/marks.csv", "trucks/*/marks.csv"])
    with pytest.raises(InputError, match="cars/car09/marks.csv: no such file or directory"):
        expand_inputs("cars/car09/marks.csv")


def test_results_mirror_the_inputs_below_their_common_folder(fleet):
    (fleet / "cars" / "car01" / "cases").mkdir()
    inputs = ["cars/car00/marks.csv", "cars/car01/cases", "cars/car01/marks.csv"]
    assert result_paths(inputs, "results") == [
        Path("results/car00/marks.json"),
        Path("results/car01/cases.json"),
        Path("results/car01/marks.json"),
    ]
    assert result_paths(["cars/car01/marks.csv"], "out") == [Path("out/marks.json")]


def test_two_inputs_that_would_write_the_same_result_are_refused(fleet):
    with pytest.raises(
        InputError, match="cars/car00/marks.csv and cars/car00/marks.igs would both write the"
    ):
        result_paths(["cars/car00/marks.csv", "cars/car00/marks.igs"], "results")


# ---------------------------------------------------------------------------------- the run
def test_each_result_is_what_identify_gives_for_the_input_alone(fleet, client):
    summary = run_batch(
        "cars/*/marks.csv", mechanism="cars/mechanism.toml", output_dir="results", client=client
    )
    assert [o.status for o in summary.outcomes] == ["done"] * 3
    mechanism = hp.read_mechanism("cars/mechanism.toml")
    for k in range(3):
        alone = hp.identify(hp.read_measurement(f"cars/car{k:02d}/marks.csv"), mechanism)
        hp.write_result_json(alone, f"alone{k}.json")
        assert Path(f"results/car{k:02d}/marks.json").read_bytes() == Path(f"alone{k}.json").read_bytes()


def test_the_summary_has_the_documented_columns_and_the_results_values(fleet, client):
    run_batch("cars/*/marks.csv", mechanism_name="mechanism.toml", output_dir="results", client=client)
    text = Path("results/summary.csv").read_text(encoding="utf-8")
    assert text.splitlines()[0] == ",".join(DOCUMENTED_COLUMNS)
    rows = read_summary("results/summary.csv")
    assert [(r["input"], r["joint"]) for r in rows] == [
        (f"cars/car{k:02d}/marks.csv", j.name)
        for k in range(3)
        for j in hp.read_mechanism("cars/mechanism.toml").joints
    ]
    for row in rows:
        assert row["status"] == "done" and row["error"] == ""
        result = hp.read_result(row["result"])
        joint = result.joint(row["joint"])
        assert row["type"] == joint.type
        assert [float(row[f"{c}_mm"]) for c in "xyz"] == list(joint.location)  # to the last bit
        if joint.axis is None:
            assert [row[f"axis_{c}"] for c in "xyz"] == ["", "", ""]
        else:
            assert [float(row[f"axis_{c}"]) for c in "xyz"] == list(joint.axis)
        assert float(row["error_95_mm"]) == joint.error_95_mm
        assert row["determined"] == ("true" if joint.well_determined else "false")
        assert float(row["noise_mm"]) == result.noise_mm
        assert int(row["n_warnings"]) == len(result.warnings)


def test_a_failed_input_is_in_the_summary_and_the_others_are_done(fleet, client):
    Path("cars/car01/marks.csv").write_text("load_case,part,mark,x,y\n0,spindle,1,1.0,2.0\n")
    summary = run_batch(
        "cars/*/marks.csv", mechanism="cars/mechanism.toml", output_dir="results", client=client
    )
    assert [o.status for o in summary.outcomes] == ["done", "failed", "done"]
    failed = summary.failed[0]
    assert failed.error.startswith("cars/car01/marks.csv: line 1: header lacks column 'z'")
    rows = read_summary("results/summary.csv")
    bad = [r for r in rows if r["input"] == "cars/car01/marks.csv"]
    assert len(bad) == 1 and bad[0]["status"] == "failed" and bad[0]["joint"] == "" and bad[0]["x_mm"] == ""
    assert bad[0]["error"] == failed.error
    assert Path("results/car00/marks.json").is_file() and Path("results/car02/marks.json").is_file()
    assert not Path("results/car01").exists()  # nothing of the failed input, not even its folder


def test_an_unexpected_exception_in_a_worker_fails_that_input_only(fleet, client, monkeypatch):
    import hardpoints.pipeline

    real = hardpoints.pipeline.identify

    def buggy(measurement, mechanism, **options):
        if "car02" in str(measurement.source):
            raise ZeroDivisionError("a bug")
        return real(measurement, mechanism, **options)

    monkeypatch.setattr(hardpoints.pipeline, "identify", buggy)  # the worker is a thread of this process
    summary = run_batch(
        "cars/*/marks.csv", mechanism="cars/mechanism.toml", output_dir="results", client=client
    )
    assert [o.status for o in summary.outcomes] == ["done", "done", "failed"]
    assert summary.failed[0].error.startswith(
        "internal error: ZeroDivisionError: a bug (a bug: please report"
    )


def test_an_input_without_its_mechanism_beside_it_fails_the_others_go_on(fleet, client):
    os.remove("cars/car00/mechanism.toml")
    summary = run_batch(
        "cars/*/marks.csv", mechanism_name="mechanism.toml", output_dir="results", client=client
    )
    assert [o.status for o in summary.outcomes] == ["failed", "done", "done"]
    assert "cars/car00/marks.csv: no mechanism file 'mechanism.toml' beside it" in summary.failed[0].error


def test_a_joint_not_determined_is_written_and_not_a_failure(fleet, client):
    summary = run_batch(
        "cars/*/marks.csv",
        mechanism="cars/mechanism.toml",
        output_dir="results",
        client=client,
        max_sigma_mm=1e-3,
    )
    assert [o.status for o in summary.outcomes] == ["done"] * 3
    assert all(o.undetermined for o in summary.outcomes)
    rows = read_summary("results/summary.csv")
    assert {r["determined"] for r in rows} == {"false"}
    assert not hp.read_result("results/car00/marks.json").all_determined


def test_without_uncertainty_the_error_bounds_are_empty(fleet, client):
    run_batch(
        "cars/car0[01]/marks.csv",
        mechanism="cars/mechanism.toml",
        output_dir="r",
        client=client,
        uncertainty="none",
    )
    rows = read_summary("r/summary.csv")
    assert {r["error_95_mm"] for r in rows} == {""}
    assert hp.read_result(rows[0]["result"]).uncertainty_method == "none"


def test_the_options_object_is_taken_whole(fleet, client):
    run_batch(
        "cars/car00/marks.csv",
        mechanism="cars/mechanism.toml",
        output_dir="r",
        client=client,
        options=hp.IdentifyOptions(uncertainty="none", max_sigma_mm=math.inf),
    )
    result = hp.read_result("r/marks.json")
    assert result.uncertainty_method == "none" and result.all_determined  # never flagged on a 1-sigma


# ---------------------------------------------------------------------------------- reruns
def stamps(folder):
    return {p: (p.stat().st_mtime_ns, p.read_bytes()) for p in sorted(Path(folder).rglob("*.json"))}


def test_a_rerun_skips_what_is_up_to_date_and_redoes_what_changed(fleet, client):
    args = dict(mechanism_name="mechanism.toml", output_dir="results", client=client)
    run_batch("cars/*/marks.csv", **args)
    before = stamps("results")
    again = run_batch("cars/*/marks.csv", **args)
    assert [o.status for o in again.outcomes] == ["up to date"] * 3
    assert stamps("results") == before
    assert read_summary("results/summary.csv")[0]["status"] == "up to date"
    # an input changed after its result: redone; a mechanism changed: redone too (a second after
    # the newest result: under load the results of one run are written seconds apart)
    later = max(stamp for stamp, _ in before.values()) + 10**9
    os.utime("cars/car01/marks.csv", ns=(later, later))
    os.utime("cars/car02/mechanism.toml", ns=(later, later))
    third = run_batch("cars/*/marks.csv", **args)
    assert [o.status for o in third.outcomes] == ["up to date", "done", "done"]
    assert stamps("results")[Path("results/car00/marks.json")] == before[Path("results/car00/marks.json")]
    forced = run_batch("cars/*/marks.csv", force=True, **args)
    assert [o.status for o in forced.outcomes] == ["done"] * 3


def test_up_to_date_rows_are_the_rows_of_the_earlier_results(fleet, client):
    args = dict(mechanism="cars/mechanism.toml", output_dir="results", client=client)
    run_batch("cars/*/marks.csv", **args)
    first = read_summary("results/summary.csv")
    run_batch("cars/*/marks.csv", **args)
    second = read_summary("results/summary.csv")
    assert [{**r, "status": ""} for r in first] == [{**r, "status": ""} for r in second]


def test_an_interrupted_run_keeps_the_results_it_finished(fleet, client):
    def stop(done, total):
        if done == 1:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run_batch(
            "cars/*/marks.csv",
            mechanism="cars/mechanism.toml",
            output_dir="results",
            client=client,
            progress=stop,
        )
    written = sorted(Path("results").rglob("*"))
    assert [p for p in written if p.is_file()] == [p for p in written if p.suffix == ".json"]
    assert len([p for p in written if p.is_file()]) == 1  # one result, no summary, no fleet page
    assert not any(p.name.endswith(".tmp") for p in written)
    rerun = run_batch(
        "cars/*/marks.csv", mechanism="cars/mechanism.toml", output_dir="results", client=client
    )
    assert sorted(o.status for o in rerun.outcomes) == ["done", "done", "up to date"]


# ---------------------------------------------------------------------------------- the outputs
def test_an_output_folder_that_is_a_file_is_refused_before_any_work(fleet, snapshot):
    before = snapshot(fleet)
    with pytest.raises(OutputError, match="cars/car00/marks.csv is a file, not a folder"):
        run_batch(
            "cars/*/marks.csv",
            mechanism="cars/mechanism.toml",
            output_dir="cars/car00/marks.csv",
            client=Unusable(),
        )
    assert snapshot(fleet) == before


def test_an_output_that_is_an_input_is_refused_before_any_work(fleet, snapshot):
    Path("out").mkdir()
    Path("out/summary.csv").write_bytes(Path("cars/car00/marks.csv").read_bytes())  # a measurement called so
    before = snapshot(fleet)
    with pytest.raises(OutputError, match="the summary out/summary.csv is the input out/summary.csv"):
        run_batch("out/*.csv", mechanism="cars/mechanism.toml", output_dir="out", client=Unusable())
    assert snapshot(fleet) == before


def test_a_result_that_links_to_an_input_is_refused_before_any_work(fleet, snapshot):
    Path("results/car01").mkdir(parents=True)
    os.symlink(os.path.abspath("cars/car01/marks.csv"), "results/car01/marks.json")
    before = snapshot(fleet)
    with pytest.raises(
        OutputError, match="the result of cars/car01/marks.csv results/car01/marks.json is the input"
    ):
        run_batch(
            "cars/*/marks.csv", mechanism="cars/mechanism.toml", output_dir="results", client=Unusable()
        )
    assert snapshot(fleet) == before


def test_no_scheduler_at_the_address_is_one_error_and_leaves_no_folder(fleet, monkeypatch):
    monkeypatch.setattr("hardpoints.batch.CONNECT_TIMEOUT_S", 0.5)
    with pytest.raises(
        BatchError, match="cannot connect to the Dask scheduler tcp://127.0.0.1:9: .*is it running"
    ):
        run_batch(
            "cars/*/marks.csv",
            mechanism="cars/mechanism.toml",
            output_dir="new/results",
            scheduler="tcp://127.0.0.1:9",
        )
    assert not Path("new").exists()


@pytest.mark.parametrize(
    "arguments, message",
    [
        (dict(), "give exactly one of mechanism"),
        (dict(mechanism="m.toml", mechanism_name="m.toml"), "give exactly one of mechanism"),
        (dict(mechanism_name="sub/m.toml"), "expected a file name"),
        (dict(mechanism="m.toml", workers=2, scheduler="tcp://h:1"), "at most one of workers"),
        (dict(mechanism="m.toml", workers=0), "workers = 0: expected at least 1"),
        (dict(mechanism="m.toml", solver="fast"), "unknown solver 'fast'"),
        (dict(mechanism="m.toml", uncertainty="exact"), "unknown uncertainty 'exact'"),
        (dict(mechanism="m.toml", noise_mm=-1.0), "noise_mm"),
    ],
)
def test_arguments_are_checked_before_any_work(fleet, arguments, message):
    with pytest.raises(hp.HardpointsError, match=message):
        run_batch("cars/*/marks.csv", output_dir="results", **arguments)
    assert not Path("results").exists()


def test_without_dask_the_error_says_what_to_install(fleet, monkeypatch):
    monkeypatch.setitem(sys.modules, "distributed", None)  # import distributed raises ImportError
    with pytest.raises(BatchError, match=r'^hardpoints batch needs dask: pip install "hardpoints\[batch\]"$'):
        run_batch("cars/*/marks.csv", mechanism="cars/mechanism.toml", output_dir="results")


def test_importing_hardpoints_and_its_help_import_no_dask():
    code = (
        "import sys, hardpoints, hardpoints.batch, hardpoints.cli\n"
        "try:\n    hardpoints.cli.main(['batch', '--help'])\nexcept SystemExit:\n    pass\n"
        "print([m for m in sys.modules if m.split('.')[0] in ('dask', 'distributed')])"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip().splitlines()[-1] == "[]"


def test_inputs_go_to_the_workers_in_chunks_of_at_most_16_shrinking_to_single_inputs_at_the_end():
    from hardpoints.batch import MAX_CHUNK, chunk_sizes

    assert MAX_CHUNK == 16
    assert chunk_sizes(1000, 2)[:55] == [16] * 55  # 880 inputs in chunks of 16 while 8 chunks remain
    assert chunk_sizes(40, 2)[:3] == [5, 4, 3]  # a quarter of each worker's remaining share
    assert chunk_sizes(7, 2) == [1] * 7 and chunk_sizes(1, 8) == [1] and chunk_sizes(0, 2) == []
    for n, workers in [(1, 1), (9, 2), (100, 3), (1000, 2), (5000, 16)]:
        sizes = chunk_sizes(n, workers)
        assert sum(sizes) == n  # every input in one chunk
        assert all(1 <= size <= MAX_CHUNK for size in sizes)
        assert sizes == sorted(sizes, reverse=True)
        assert len(sizes) >= min(n, 4 * workers)
        tail = min(n, 4 * workers)  # the last inputs go one per task: no worker waits on a long chunk
        assert sizes[-tail:] == [1] * tail


def test_a_c3d_input_reads_its_markers_by_the_mechanisms_sets_as_identify_does(tmp_path, client, cli):
    # A tracking trial whose markers are named freely ("Rig:SPN1"...), mapped by [marker_sets]:
    # the batch's result is the one `hardpoints identify` writes for it alone.
    ezc3d = pytest.importorskip("ezc3d")
    import numpy as np

    from hardpoints.testing import pseudo_mcpherson

    scene = pseudo_mcpherson(np.random.default_rng(4), noise_mm=0.02)
    m = scene.measurement
    pairs = [(p, k) for p, marks in enumerate(m.marks) for k in range(len(marks))]
    names = {(p, k): f"M{p}{k}" for p, k in pairs}
    c3d = ezc3d.c3d()
    c3d["parameters"]["POINT"]["RATE"]["value"] = [100.0]
    c3d["parameters"]["POINT"]["LABELS"]["value"] = [f"Rig:{names[pair]}" for pair in pairs]
    c3d["parameters"]["POINT"]["UNITS"]["value"] = ["mm"]
    data = np.ones((4, len(pairs), len(m.load_cases)))
    data[:3] = m.points[:, [p for p, _ in pairs], [k for _, k in pairs]].transpose(2, 1, 0)
    c3d["data"]["points"] = data
    (tmp_path / "car").mkdir()
    c3d.write(str(tmp_path / "car" / "trial.c3d"))
    sets = "".join(
        f"{part} = [{', '.join(f'{chr(34)}{names[p, k]}{chr(34)}' for k in range(len(m.marks[p])))}]\n"
        for p, part in enumerate(m.parts)
    )
    (tmp_path / "mech.toml").write_text(
        scene.mechanism.to_toml() + "\n[marker_sets]\n" + sets, encoding="utf-8"
    )
    summary = run_batch(
        str(tmp_path / "car" / "*.c3d"),
        mechanism=str(tmp_path / "mech.toml"),
        output_dir=str(tmp_path / "out"),
        client=client,
    )
    assert [o.status for o in summary.outcomes] == ["done"], summary.outcomes
    run = cli(
        "identify",
        "car/trial.c3d",
        "-m",
        "mech.toml",
        "-o",
        "alone.json",
        "--allow-undetermined",
        cwd=tmp_path,
    )
    assert run.code == 0, run.stderr
    batch = hp.read_result(tmp_path / "out" / "trial.json")
    alone = hp.read_result(tmp_path / "alone.json")
    for a, b in zip(batch.joints, alone.joints):
        assert np.array_equal(a.location, b.location), a.name
