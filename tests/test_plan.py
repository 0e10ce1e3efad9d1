"""hardpoints.plan: the summed information is the bound of the ideal joints as identify solves them
(together, fit_mechanism), the exchange finds the best set, the plan command writes a loads file and
refuses bad input in one line."""

from __future__ import annotations

import itertools
import re
import subprocess
import sys

import numpy as np
import pytest

from hardpoints import io
from hardpoints._stats import CHI2_95
from hardpoints.errors import InputError
from hardpoints.fit import Loads
from hardpoints.kinematics import fit_poses, relative_motion
from hardpoints.likelihood import (
    ML_TYPES,
    IdealJoint,
    cramer_rao_bound,
    fit_mechanism,
    mechanism_cramer_rao_bound,
)
from hardpoints.plan import (
    _ideal_bounds,
    _rows,
    _scene,
    _true_params,
    candidate_grid,
    plan_load_cases,
    predict_errors,
)

NOISE_MM = 0.02


@pytest.fixture(scope="module")
def model():
    return io.read_model("mcpherson")


@pytest.fixture(scope="module")
def small(model):
    """The mcpherson corner solved on a 3 x 3 grid, with its ideal joints' information."""
    pool = candidate_grid(model, {"fz": [1000.0, 4000.0, 7000.0], "rack": [-40.0, 0.0, 40.0]})
    scene = _scene(model, _rows(model, pool), pool.load_cases)
    return pool, scene, _ideal_bounds(scene, NOISE_MM)


def _ideal(scene):
    """The true ideal joints of the scene (all four of mcpherson's: one tree)."""
    return [j for j in scene.truth.joints if j.type in ML_TYPES]


def _bounds(scene, members):
    """Every ideal joint's together bound for the load cases ``members``, computed from the set at
    once (mechanism_cramer_rao_bound of those load cases), by name."""
    ideal = _ideal(scene)
    joints = [IdealJoint(j.name, j.type, tuple(j.parts)) for j in ideal]
    ref = int(np.flatnonzero(members == scene.reference)[0])
    return mechanism_cramer_rao_bound(scene.points[members], scene.parts, joints,
                                      {j.name: _true_params(j) for j in ideal}, sigma_mm=NOISE_MM,
                                      reference=ref)  # fmt: skip


def test_the_plan_predicts_the_covariance_fit_mechanism_reports(small):
    """The plan's bound of a set, per joint, is what identify's together fit (fit_mechanism, its
    information uncorrected for the noise's excess) reports on the noise-free marks of the set: the
    four ideal joints are one tree (the spindle and the steering rod shared), so every joint is
    predicted 'together' (to the rounding of an ill-conditioned inverse: the inner tie-rod joint's
    information spans 9 decades)."""
    _, scene, informations = small
    members = np.array([0, 2, scene.reference, 6, 8])
    ref = int(np.flatnonzero(members == scene.reference)[0])
    ideal = _ideal(scene)
    fit = fit_mechanism(scene.points[members], parts=scene.parts, sigma_mm=NOISE_MM, reference=ref,
                        joints=[IdealJoint(j.name, j.type, tuple(j.parts)) for j in ideal],
                        noise_correction=False)  # fmt: skip
    assert len(informations) == 1
    ((joints, bound),) = informations.values()
    assert bound.together and {j.name for j in joints} == {j.name for j in ideal}
    for joint in joints:
        expected = fit.joints[joint.name].covariance.block("location")
        np.testing.assert_allclose(
            bound.covariance(joint.name, members), expected, rtol=1e-6, atol=1e-9 * np.abs(expected).max()
        )


def test_a_loop_of_ideal_joints_is_predicted_pairwise_as_identify_fits_it():
    """The double wishbone's ideal joints close a loop through the chassis (its pivots are ideal):
    identify fits them pairwise, and the plan predicts each joint's pairwise bound, which is
    cramer_rao_bound of the set computed at once, and says why."""
    model = io.read_model("double-wishbone")
    loads = candidate_grid(model, {"fz": [1000.0, 7000.0], "rack": [-30.0, 0.0, 30.0]})
    scene = _scene(model, _rows(model, loads), loads.load_cases)
    predicted = {p.name: p for p in predict_errors(model, loads, noise_mm=NOISE_MM) if p.in_criterion}
    assert len(predicted) == 6
    for joint in scene.truth.joints:
        if joint.name not in predicted:
            continue
        assert predicted[joint.name].bound == "pairwise" and "form a loop" in predicted[joint.name].why
        pick = [scene.parts.index(p) for p in joint.parts]
        points = scene.points[:, pick]
        fit = fit_poses(points[scene.reference][None], points)
        R, t = fit.R_world_part, fit.t_world_part
        R_1_2, t_1_2 = relative_motion(R[:, 0], t[:, 0], R[:, 1], t[:, 1])
        ref = scene.reference
        bound = cramer_rao_bound(joint.type, points[ref], R[:, 0], t[:, 0], R_1_2, t_1_2, _true_params(joint),
                                 sigma_mm=NOISE_MM, reference=ref)  # fmt: skip
        expected = bound.covariance.block("location")
        np.testing.assert_allclose(
            predicted[joint.name].covariance_mm2, expected, rtol=1e-6, atol=1e-9 * np.abs(expected).max()
        )


def test_exchange_finds_the_best_set_that_an_exhaustive_search_finds(model, small):
    """On 9 candidates, 4 load cases (the reference and 3 of 8: 56 sets), the plan's worst 95%
    error is the smallest over every set, each set's errors from its together bound computed from
    the set at once."""
    pool, scene, _ = small
    plan = plan_load_cases(model, candidates=pool, cases=4, noise_mm=NOISE_MM, probe=False)
    others = [k for k in range(len(pool.load_cases)) if k != scene.reference]
    best = np.inf
    for chosen in itertools.combinations(others, 3):
        members = np.array([scene.reference, *chosen])
        worst = max(np.sqrt(CHI2_95[3] * np.linalg.eigvalsh(C)[-1]) for C in _bounds(scene, members).values())
        best = min(best, worst)
    assert plan.value == pytest.approx(best, rel=1e-6)
    assert plan.loads.load_cases[0] == pool.load_cases[scene.reference]


def test_a_target_weights_the_joint_it_names(model, small):
    """With the tie-rod inner joint's target 1e6 mm it drops out of the worst case: the plan's
    criterion is then the worst ball joint's 95% error, which no plan can push below the best
    set's for those joints alone."""
    pool, _, _ = small
    plan = plan_load_cases(model, candidates=pool, cases=4, noise_mm=NOISE_MM, probe=False,
                           targets_mm={"tie_rod_inner": 1e6})  # fmt: skip
    balls = [p for p in plan.predicted if p.type == "spherical"]
    assert plan.value == pytest.approx(max(p.error_95_mm for p in balls), rel=1e-9)


def test_candidates_without_the_reference_load_case_are_refused(model):
    loads = Loads(("a", "b", "c"), {"fz": [1000.0, 2000.0, 3000.0], "rack": [0.0, 0.0, 0.0]}, source="c.csv")
    with pytest.raises(InputError, match="c.csv: no load case at the model's reference inputs"):
        plan_load_cases(model, candidates=loads, cases=3)


def _cli(*args, cwd):
    return subprocess.run(
        [sys.executable, "-m", "hardpoints", *args], cwd=cwd, capture_output=True, text=True
    )


def test_plan_command_writes_a_loads_file_that_reads_back(tmp_path):
    run = _cli("plan", "mcpherson", "--inputs", "fz=1000:7000:3, rack=-40:40:3", "--cases", "5",
               "--output", "loads.csv", cwd=tmp_path)  # fmt: skip
    assert run.returncode == 0, run.stderr
    loads = io.read_loads(tmp_path / "loads.csv")
    assert len(loads.load_cases) == 5
    assert (loads.inputs["fz"][0], loads.inputs["rack"][0]) == (4000.0, 0.0)
    assert "tie_rod_inner" in run.stdout and "paper's 9" in run.stdout


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--inputs", "fz=1000:7000, rok=1"], "has no input 'rok'"),
        (["--inputs", "fz=1000:7000", "--cases", "2"], "at least 3"),
        (["--inputs", "fz=1000:x"], "not start:stop"),
    ],
)
def test_plan_command_refuses_bad_input_in_one_line(cli, tmp_path, args, message):
    # in this process (the command line's main, as the process runs it): the test above runs the
    # command as a process
    run = cli("plan", "mcpherson", *args, cwd=tmp_path)
    assert run.code == 1
    assert run.stderr.count("\n") == 1 and message in run.stderr


def test_plan_command_refuses_to_write_over_its_input(cli, tmp_path):
    (tmp_path / "loads.csv").write_text("load_case,fz,rack\nref,4000,0\n")
    run = cli("plan", "mcpherson", "--inputs", "fz=1000:7000:3", "--compare", "loads.csv", "--output",
              "loads.csv", cwd=tmp_path)  # fmt: skip
    assert run.code == 1 and "never writes over its inputs" in run.stderr
    assert (tmp_path / "loads.csv").read_text() == "load_case,fz,rack\nref,4000,0\n"


def test_docs_quote_what_plan_check_prints():
    # docs/plan.md's block is printed by examples/plan_check.py (200 fixed-seed draws, the maximum
    # likelihood). Each estimate stops within 0.01 of its sigma (likelihood.CONVERGENCE): a figure
    # over the draws is compared within 1e-3 relative; the words exactly. Timing lines are left out.
    from pathlib import Path

    from figures import docs_block, figures_agree

    root = Path(__file__).resolve().parents[1]
    text = (root / "docs" / "plan.md").read_text(encoding="utf-8")
    shown = [line for line in docs_block(text, "plan_check.py` prints") if line.strip()]
    out = subprocess.run(
        [sys.executable, str(root / "examples" / "plan_check.py")], capture_output=True, text=True, check=True
    ).stdout
    timing = re.compile(r"\(\d+(\.\d+)? s[,)]")  # "(2.8 s, ...", "(22 s)": one run's clock
    printed = [line for line in out.splitlines() if line.strip() and not timing.search(line)]
    for line in shown:
        same = [p for p in printed if figures_agree(line, p, rtol=1e-3)]
        assert same, f"docs/plan.md shows {line!r}; examples/plan_check.py printed:\n{out}"
