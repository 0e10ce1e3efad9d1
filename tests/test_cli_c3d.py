"""``hardpoints identify trial.c3d``: frames, marker sets, unknown labels; one-line errors, no traceback.

The C3D files are written by ezc3d directly (``write_c3d``), from the simulator's marks.
"""

import json

import numpy as np
import pytest

from hardpoints import io, sim
from hardpoints.fit import Loads
from hardpoints.io.loads import loads_csv_text
from hardpoints.io.model import read_model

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
    simulation = sim.simulate(
        read_model("mcpherson"), fz=[1000, 4000, 7000], rack=[-40, 0, 40], noise_mm=0.02, seed=5
    )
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


# ------------------------------------------------------------- a tracked sweep: gaps and a label swap
def test_a_label_swap_in_a_tracked_sweep_is_named_with_its_frames_and_undone(cli, tmp_path):
    # A 400-frame sweep of the pseudo-McPherson corner at 0.05 mm, written by ezc3d with gaps (a
    # residual of -1) and with the labels of two markers of two parts exchanged over frames 151-210.
    # The swap must be named with its frame range, and the joints must equal those of the same
    # trial without the swap: exchanged back wherever it is certain (both parts rigid), and the
    # marks left out only where it is not (frame 180, where the spindle cannot tell).
    from hardpoints.testing import pseudo_mcpherson, sweep_positions

    travel, rack = sweep_positions(400)
    scene = pseudo_mcpherson(np.random.default_rng(11), noise_mm=0.05, travel=travel, rack_travel=rack)
    m = scene.measurement
    pairs = [(p, k) for p, marks in enumerate(m.marks) for k in range(len(marks))]
    labels = [f"{m.parts[p]}.{m.marks[p][k]}" for p, k in pairs]
    xyz = m.points[:, [p for p, _ in pairs], [k for _, k in pairs]]
    gaps = np.zeros(xyz.shape[:2])
    rng = np.random.default_rng(0)
    gaps[rng.integers(1, 400, 60), rng.integers(0, len(labels), 60)] = -1.0  # 60 samples not seen
    a, b = labels.index("spindle.2"), labels.index("steering_rod.3")
    # Inside the swap, the two parts lose one marker only at frame 180: the spindle's 3 left (one
    # swapped) cannot tell which is wrong, so it is dropped there; the run goes on across it.
    swapped_parts = [
        k for k, label in enumerate(labels) if label.split(".")[0] in ("spindle", "steering_rod")
    ]
    gaps[150:210, swapped_parts] = 0.0
    gaps[179, labels.index("spindle.1")] = -1.0
    swapped = xyz.copy()
    swapped[150:210, [a, b]] = xyz[150:210, [b, a]]  # frames 151..210 (1-based)

    def write(path, points, residuals):
        c3d = ezc3d.c3d()
        c3d["parameters"]["POINT"]["RATE"]["value"] = [100.0]
        c3d["parameters"]["POINT"]["LABELS"]["value"] = labels
        c3d["parameters"]["POINT"]["UNITS"]["value"] = ["mm"]
        data = np.ones((4, len(labels), len(points)))
        data[:3] = points.transpose(2, 1, 0)
        c3d["data"]["points"] = data
        c3d["data"]["meta_points"]["residuals"] = residuals.T[None]
        c3d.write(str(path))

    write(tmp_path / "trial.c3d", swapped, gaps)
    without = gaps.copy()  # frame 180: the spindle dropped, the steering rod's swapped marker left out
    without[179, [k for k, label in enumerate(labels) if label.startswith("spindle.")] + [b]] = -1.0
    write(tmp_path / "without.c3d", xyz, without)
    (tmp_path / "mech.toml").write_text(scene.mechanism.to_toml(), encoding="utf-8")

    run = cli(
        "identify", "trial.c3d", "-m", "mech.toml", "-o", "trial.json", "--allow-undetermined", cwd=tmp_path
    )
    assert run.code == 0, run.stderr
    said = [line for line in run.stderr.splitlines() if "swapped" in line]
    assert said == [
        "hardpoints: warning: mark '2' of part 'spindle' and mark '3' of part 'steering_rod' are swapped "
        "(each lies where the other should) in load cases '151' to '210' (59 of 60 load cases): exchanged "
        "back there"
    ]
    assert (
        "hardpoints: warning: the marks of part 'spindle' in load case '180' do not fit a rigid motion and "
        "no single mark (nor an exchange of two) explains it: the part is dropped there"
    ) in run.stderr.splitlines()
    run = cli(
        "identify",
        "without.c3d",
        "-m",
        "mech.toml",
        "-o",
        "without.json",
        "--allow-undetermined",
        cwd=tmp_path,
    )
    assert run.code == 0, run.stderr
    got, truth = (io.read_result(tmp_path / f"{name}.json") for name in ("trial", "without"))
    (swap,) = [r for r in got.outlier_runs if r["swapped_with"] is not None and r["part"] == "spindle"]
    assert (swap["first_load_case"], swap["last_load_case"]) == ("151", "210")
    for joint, same in zip(got.joints, truth.joints):
        assert np.allclose(joint.location, same.location, atol=1e-9, rtol=0), joint.name
        if joint.axis is not None:
            assert np.allclose(joint.axis, same.axis, atol=1e-9, rtol=0), joint.name
