"""benchmarks/plain_pipeline.py, the anchor of issue 20's speed aims, computes what identify computes.

An anchor that were wrong (or did less) would make any ratio against it meaningless: on the exact
pseudo-McPherson corner it finds every joint, its reader reads what ``read_measurement`` reads,
and its command writes the joints in mm.
"""

import json
import sys
import tomllib
from pathlib import Path

import numpy as np
import pytest

import hardpoints as hp
from hardpoints.testing import pseudo_mcpherson

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = ROOT / "examples" / "pseudo_mcpherson"
sys.path.insert(0, str(ROOT / "benchmarks"))

import plain_pipeline  # noqa: E402


def _joints(mechanism: hp.Mechanism) -> list[dict]:
    return [{"name": j.name, "type": j.type, "parts": list(j.parts)} for j in mechanism.joints]


def test_the_plain_pipeline_finds_every_joint_of_an_exact_corner():
    """Noise-free, the balls and bushings (linear least squares) to 1e-9 mm, the two joints on a
    line (alternating least squares, stopped at a step of 1e-6 mm) to 1e-4 mm, the rack's direction
    to 1e-6; the least-squares sigmas are then 0."""
    scene = pseudo_mcpherson(np.random.default_rng(1))
    m = scene.measurement
    rows = plain_pipeline.identify(m.points, list(m.parts), _joints(scene.mechanism))
    assert [r["name"] for r in rows] == [j.name for j in scene.mechanism.joints]
    for row in rows:
        truth = scene.truth[row["name"]]
        on_line = "axis" in row
        error = np.linalg.norm(np.asarray(row["location"]) - truth["location"])
        assert error <= (1e-4 if on_line else 1e-9), row["name"]
        assert np.max(row["sigma_mm"]) <= 1e-4, row["name"]
    inner = next(r for r in rows if r["name"] == "tie_rod_inner")
    assert abs(abs(np.dot(inner["axis"], scene.truth["tie_rod_inner"]["axis"])) - 1) <= 1e-6


def test_the_plain_pipeline_is_near_identify_with_noise():
    """At 0.02 mm the anchor finds what identify's closed form finds (the same least squares): each
    joint within 1e-3 of identify's largest 1-sigma of identify's estimate (the joints on a line
    stop at a step of 1e-6 mm); the least-squares sigmas of a ball joint (the regressors' noise
    ignored) within 0.8-1.5 of identify's propagated ones."""
    scene = pseudo_mcpherson(np.random.default_rng(3), noise_mm=0.02)
    m = scene.measurement
    rows = plain_pipeline.identify(m.points, list(m.parts), _joints(scene.mechanism))
    result = hp.identify(m, scene.mechanism, estimator="closed_form", noise_mm=0.02)
    for row in rows:
        joint = result.joint(row["name"])
        sigma = np.sqrt(np.linalg.eigvalsh(joint.uncertainty.covariance_mm2)[-1])
        assert np.linalg.norm(np.asarray(row["location"]) - joint.location) <= 1e-3 * sigma, row["name"]
    ball = result.joint("ball_front")
    ours = np.sqrt(np.diag(ball.uncertainty.covariance_mm2))
    theirs = np.asarray(next(r for r in rows if r["name"] == "ball_front")["sigma_mm"])
    assert np.all((theirs / ours > 0.8) & (theirs / ours < 1.5))


def test_the_plain_reader_reads_what_read_measurement_reads():
    points, parts = plain_pipeline.read_csv(EXAMPLE / "marks.csv")
    m = hp.read_measurement(EXAMPLE / "marks.csv")
    assert sorted(parts) == sorted(m.parts)
    for k, part in enumerate(parts):
        np.testing.assert_array_equal(points[:, k], m.points[:, list(m.parts).index(part)])


def test_the_plain_command_writes_the_joints_in_mm(tmp_path):
    out = tmp_path / "plain.json"
    plain_pipeline.main(str(EXAMPLE / "marks.csv"), str(EXAMPLE / "mechanism.toml"), str(out))
    written = json.loads(out.read_text())
    with open(EXAMPLE / "mechanism.toml", "rb") as stream:
        names = [j["name"] for j in tomllib.load(stream)["joints"]]
    assert written["units"] == "mm"
    assert [j["name"] for j in written["joints"]] == names
    assert all(np.all(np.isfinite(j["location"])) for j in written["joints"])


@pytest.mark.parametrize("flip", [False, True])
def test_the_plain_poses_are_rotations(flip):
    """The batched SVD gives proper rotations (det +1) even for a mirrored-looking mark set."""
    rng = np.random.default_rng(5)
    ref = rng.normal(size=(2, 4, 3)) * 50
    if flip:
        ref[:, :, 2] *= 0.01  # nearly planar marks
    angles = rng.normal(size=(6, 2, 3)) * 0.3
    from scipy.spatial.transform import Rotation

    R_true = Rotation.from_rotvec(angles.reshape(-1, 3)).as_matrix().reshape(6, 2, 3, 3)
    t_true = rng.normal(size=(6, 2, 3)) * 10
    points = np.einsum("lpij,pmj->lpmi", R_true, ref) + t_true[:, :, None]
    points[0] = ref
    R_true[0], t_true[0] = np.eye(3), 0
    R, t = plain_pipeline.poses(points)
    np.testing.assert_allclose(R, R_true, atol=1e-10)
    np.testing.assert_allclose(t, t_true, atol=1e-8)
    np.testing.assert_allclose(np.linalg.det(R), 1.0, atol=1e-12)
