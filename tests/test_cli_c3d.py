"""``hardpoints identify trial.c3d``: frames, marker sets, unknown labels; one-line errors, no traceback.

The C3D files are written by ezc3d directly (``write_c3d``), from the simulator's marks.
"""

import json

import numpy as np
import pytest

from hardpoints import io, sim
from hardpoints.fit import Loads
from hardpoints.io.loads import loads_csv_text

ezc3d = pytest.importorskip("ezc3d")


def write_c3d(path, xyz, labels, *, first_frame=1):
    """``xyz`` (frames, markers, 3) mm as a C3D file written by ezc3d itself."""
    c3d = ezc3d.c3d()
    c3d["parameters"]["POINT"]["RATE"]["value"] = [100.0]
    c3d["parameters"]["POINT"]["LABELS"]["value"] = list(labels)
    c3d["parameters"]["POINT"]["UNITS"]["value"] = ["mm"]
    data = np.ones((4, xyz.shape[1], xyz.shape[0]))
    data[:3] = np.asarray(xyz).transpose(2, 1, 0)
    c3d["data"]["points"] = data
    c3d["header"]["points"]["first_frame"] = first_frame - 1  # ezc3d counts from 0
    c3d.write(str(path))


@pytest.fixture(scope="module")
def trial(tmp_path_factory):
    """trial.c3d (the paper's 9 load cases, the reference first, frames 1..9, labels 'Car:<mark>'),
    mech.toml with [marker_sets] naming the marks, and plain.c3d labelled part.mark."""
    folder = tmp_path_factory.mktemp("trial")
    simulation = sim.simulate("mcpherson", fz=[1000, 4000, 7000], rack=[-40, 0, 40], noise_mm=0.02, seed=5)
    m = simulation.measurement
    order = [m.reference_index] + [k for k in range(len(m.load_cases)) if k != m.reference_index]
    pairs = [(p, k) for p, marks in enumerate(m.marks) for k in range(len(marks))]
    xyz = m.points[order][:, [p for p, _ in pairs], [k for _, k in pairs]]
    write_c3d(folder / "trial.c3d", xyz, [f"Car:{m.marks[p][k]}" for p, k in pairs])
    write_c3d(folder / "plain.c3d", xyz, [f"{m.parts[p]}.{m.marks[p][k]}" for p, k in pairs], first_frame=11)
    sets = "".join(
        f"{part} = [{', '.join(repr(k) for k in marks)}]\n".replace("'", '"')
        for part, marks in zip(m.parts, m.marks)
    )
    (folder / "mech.toml").write_text(simulation.mechanism.to_toml() + "\n[marker_sets]\n" + sets)
    (folder / "plain.toml").write_text(simulation.mechanism.to_toml())
    io.write_measurement_csv(m, folder / "marks.csv")
    return folder, simulation, order


def test_identify_reads_a_c3d_with_marker_sets_and_subject_prefixes(cli, trial):
    folder, simulation, _ = trial
    run = cli("identify", "trial.c3d", "--mechanism", "mech.toml", "-o", "r.json", cwd=folder)
    assert run.code == 0, run.stderr
    data = json.loads((folder / "r.json").read_text())
    assert data["load_cases"] == [str(k) for k in range(1, 10)] and data["reference_load_case"] == "1"
    assert [j["name"] for j in data["joints"]] == [j.name for j in simulation.mechanism.joints]
    assert data["joints"][0]["name"] in run.stdout


def test_frames_every_and_reference_select_the_load_cases(cli, trial):
    folder, _, _ = trial
    run = cli(
        "identify", "plain.c3d", "-m", "plain.toml", "--frames", "12:19", "--every", "2",
        "--reference", "14", "-o", "sel.json", "--no-uncertainty", "--allow-undetermined", "-q", cwd=folder,
    )  # fmt: skip
    assert run.code == 0, run.stderr
    data = json.loads((folder / "sel.json").read_text())
    assert data["load_cases"] == ["12", "14", "16", "18"] and data["reference_load_case"] == "14"


@pytest.mark.parametrize(
    ("options", "fragments"),
    [
        (("--frames", "5"), ("--frames", "'5': expected frame numbers A:B, A: or :B")),
        (("--frames", "a:b"), ("--frames", "'a:b': expected frame numbers")),
        (("--frames", ":"), ("--frames", "':': expected frame numbers")),
        (("--frames", "-1:4"), ("--frames", "'-1:4'")),
        (("--frames", "7:3"), ("--frames", "'7:3': the first frame is after the last")),
        (("--every", "0"), ("--every",)),
        (("--unknown-labels", "skip"), ("--unknown-labels", "'skip': expected error or ignore")),
    ],
)
def test_bad_c3d_options_are_one_line_usage_errors(cli, trial, options, fragments):
    folder, _, _ = trial
    run = cli("identify", "plain.c3d", "-m", "plain.toml", *options, cwd=folder)
    assert run.code == 2
    run.one_line_error(*fragments)


@pytest.mark.parametrize("option", [("--frames", "1:5"), ("--every", "2"), ("--unknown-labels", "ignore")])
def test_c3d_options_with_a_csv_are_one_line_usage_errors(cli, trial, option):
    folder, _, _ = trial
    run = cli("identify", "marks.csv", "-m", "mech.toml", *option, cwd=folder)
    assert run.code == 2
    run.one_line_error(option[0], "applies to C3D input (.c3d); marks.csv is not a C3D file")


def test_a_csv_with_a_mechanism_that_has_marker_sets_still_reads(cli, trial):
    folder, _, _ = trial
    run = cli("identify", "marks.csv", "-m", "mech.toml", "-q", "--no-uncertainty", cwd=folder)
    assert run.code == 0, run.stderr


def test_frames_outside_the_file_are_one_line_and_status_1(cli, trial):
    folder, _, _ = trial
    run = cli("identify", "plain.c3d", "-m", "plain.toml", "--frames", "5:30", "-o", "x.json", cwd=folder)
    assert run.code == 1
    run.one_line_error("plain.c3d: frames 5 to 30 are outside the file: the file's frames are 11 to 19")
    assert not (folder / "x.json").exists()
    run = cli("identify", "plain.c3d", "-m", "plain.toml", "--reference", "12", "--every", "2", cwd=folder)
    assert run.code == 1
    run.one_line_error("the reference frame 12 is not among the frames read (11 to 19, every 2)")


def test_unknown_labels_error_then_ignored_with_a_warning(cli, trial):
    folder, _, _ = trial
    # with the part.mark mechanism, the labels Car:C1... have no dot: no part
    run = cli("identify", "trial.c3d", "-m", "plain.toml", cwd=folder)
    assert run.code == 1
    run.one_line_error(
        "trial.c3d: 20 marker label(s) match no part (not of the form part.mark): 'Car:C1'", "(20 in all)",
        "[marker_sets]", "--unknown-labels ignore",
    )  # fmt: skip
    extra = folder / "extra.c3d"
    c3d = ezc3d.c3d(str(folder / "plain.c3d"))
    points = c3d["data"]["points"][:3].transpose(2, 1, 0)
    labels = c3d["parameters"]["POINT"]["LABELS"]["value"]
    write_c3d(extra, np.concatenate([points, points[:, :1] + 40.0], axis=1), [*labels, "wand"])
    run = cli("identify", "extra.c3d", "-m", "plain.toml", "--unknown-labels", "ignore", "-q", cwd=folder)
    assert run.code == 0, run.stderr
    assert (
        f"hardpoints: warning: {extra.name}: ignored 1 marker label(s) not of the form part.mark: 'wand'"
        in run.stderr
    )


@pytest.mark.parametrize("kind", ["garbage", "truncated", "no points", "empty"])
def test_hostile_c3d_files_are_one_line_naming_the_file(cli, trial, tmp_path, kind):
    folder, _, _ = trial
    path = tmp_path / "bad.c3d"
    if kind == "garbage":
        path.write_bytes(np.random.default_rng(1).bytes(5000))
    elif kind == "truncated":
        data = (folder / "plain.c3d").read_bytes()
        path.write_bytes(data[: len(data) * 2 // 3])
    elif kind == "no points":
        c3d = ezc3d.c3d()
        c3d["parameters"]["POINT"]["RATE"]["value"] = [100.0]
        del c3d["data"]["rotations"]
        c3d.write(str(path))
    else:
        path.write_bytes(b"")
    before = path.read_bytes()
    run = cli("identify", path, "-m", folder / "plain.toml", "-o", tmp_path / "r.json")
    assert run.code == 1
    run.one_line_error(str(path))
    assert path.read_bytes() == before and not (tmp_path / "r.json").exists()


def test_fit_reads_a_c3d(cli, trial, tmp_path):
    # hardpoints fit goes through read_measurement: a .c3d is read with labels part.mark
    folder, simulation, order = trial
    loads = Loads.from_simulation(simulation)
    frames = [str(11 + k) for k in range(len(order))]
    relabelled = Loads(frames, {name: np.asarray(v)[order] for name, v in loads.inputs.items()})
    (tmp_path / "loads.csv").write_text(loads_csv_text(relabelled), encoding="utf-8")
    run = cli(
        "fit", folder / "plain.c3d", "--model", "mcpherson", "--inputs", tmp_path / "loads.csv",
        "--max-iterations", "1", "--allow-undetermined", "-q", "-o", tmp_path / "fit.json",
    )  # fmt: skip
    assert run.code == 0, run.stderr
    assert json.loads((tmp_path / "fit.json").read_text())["schema"] == "hardpoints.fit/1"
