"""The joint type from the data (hardpoints.selection): each candidate fitted by maximum likelihood,
the simplest one the data do not reject, "cannot tell" where the motion cannot.

The truths are exact constructions (hardpoints.testing) and the simulator's double wishbone. The
rates over 200 draws use, per true type, the candidates its decision turns on (the types next to
it in the nesting, whose tests are regular or decided by the model test), so that the file runs in
about 30 s of one core; ``python examples/joint_type_rates.py`` runs every type with
``type = "auto"`` (the four candidates, the bootstrap included) over 200 draws each.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import hardpoints as hp
from hardpoints.errors import MechanismError
from hardpoints.io import read_model
from hardpoints.joints import AUTO_TYPES, JointContext
from hardpoints.kinematics import fit_poses, relative_motion
from hardpoints.mechanism import JointSpec, Mechanism
from hardpoints.selection import PairMarks, check_candidates, select_joint_type
from hardpoints.sim import simulate
from hardpoints.testing import ball_turned_in_a_plane, two_part_scene

NOISE = 0.02
DRAWS = 200


def _pair(measurement):
    """The PairMarks of the scene's two parts, the relative rotations and their noise."""
    points = measurement.points
    used = np.isfinite(points).all(axis=-1)
    fit = fit_poses(points[0][None], points, used)
    R_1_2, _ = relative_motion(
        fit.R_world_part[:, 0], fit.t_world_part[:, 0], fit.R_world_part[:, 1], fit.t_world_part[:, 1]
    )
    context = JointContext(
        ("s1", "s2"), points[0].reshape(-1, 3).mean(axis=0), NOISE, points[0, 0], points[0, 1]
    )
    data = PairMarks(points, used, NOISE, 0, "given", ("s1", "s2"), poses=fit)
    return data, R_1_2, context.rotation_noise_rad


def _chosen(kind: str, candidates: tuple[str, ...], rng: np.random.Generator) -> str:
    measurement, _, _ = two_part_scene(kind, rng, noise_mm=NOISE)
    data, R_1_2, noise_rad = _pair(measurement)
    selection, _ = select_joint_type(
        check_candidates(candidates, "joint"), data, R_1_2, 0, noise_rad, rng=rng
    )
    return selection.chosen


def _binomial_lower(n: int, p: float, z: float = 3.0) -> float:
    return n * p - z * math.sqrt(n * p * (1 - p))


@pytest.mark.parametrize(
    ("kind", "candidates"),
    [
        ("revolute", ("revolute", "cylindrical")),
        ("cylindrical", ("revolute", "cylindrical")),
        ("universal", ("revolute", "universal", "spherical")),
        ("spherical", ("universal", "spherical")),
    ],
)
def test_each_true_type_moved_through_its_freedoms_is_chosen_in_95_percent_of_200_draws(kind, candidates):
    rng = np.random.default_rng(21)
    chosen = [_chosen(kind, candidates, rng) for _ in range(DRAWS)]
    assert chosen.count(kind) >= 0.95 * DRAWS, {k: chosen.count(k) for k in set(chosen)}


def test_the_nested_test_of_a_hinge_inside_a_sliding_hinge_raises_false_alarms_at_its_level():
    # revolute inside cylindrical is regular: T = cost_revolute - cost_cylindrical ~ chi2(L - 1) on a true
    # hinge; at a 10% level, 200 draws give 20 alarms, within the binomial 3-sigma band [7, 33]
    rng = np.random.default_rng(5)
    alarms = 0
    level = 0.1
    for _ in range(DRAWS):
        measurement, _, _ = two_part_scene("revolute", rng, noise_mm=NOISE)
        data, R_1_2, noise_rad = _pair(measurement)
        selection, fits = select_joint_type(
            ("revolute", "cylindrical"), data, R_1_2, 0, noise_rad, rng=rng, false_alarm=level
        )
        alarms += selection.chosen != "revolute"
    assert (
        _binomial_lower(DRAWS, level) <= alarms <= DRAWS * level + 3 * math.sqrt(DRAWS * level * (1 - level))
    )


def _auto(measurement, candidates="auto", **options):
    mechanism = Mechanism("scene", (JointSpec("joint", candidates, ("s1", "s2")),))
    return hp.identify(measurement, mechanism, noise_mm=NOISE, uncertainty="none", **options).joints[0]


def test_a_hinge_fitted_among_revolute_universal_and_spherical_is_a_revolute():
    rng = np.random.default_rng(3)
    for _ in range(3):
        measurement, _, truth = two_part_scene("revolute", rng, noise_mm=NOISE)
        joint = _auto(measurement, ["revolute", "universal", "spherical"], estimator="maximum_likelihood")
        assert joint.type == "revolute"
        selection = joint.type_selection
        assert [c.type for c in selection.candidates] == ["revolute", "universal", "spherical"]
        assert selection.cannot_tell is None
        assert abs(abs(joint.axis @ truth["axis"]) - 1.0) < 1e-5
        # the general types fit a hinge at least as well: none rejected, none chosen
        assert not any(c.rejected for c in selection.candidates)
        assert all(
            c.log_likelihood >= selection.candidates[0].log_likelihood - 1e-6 for c in selection.candidates
        )


def test_a_ball_turned_in_two_freedoms_is_reported_spherical_with_the_motion_that_would_tell():
    rng = np.random.default_rng(8)
    for _ in range(3):
        measurement, centre, missing = ball_turned_in_a_plane(rng, noise_mm=NOISE)
        joint = _auto(measurement, estimator="maximum_likelihood")
        selection = joint.type_selection
        assert joint.type == "spherical"
        assert selection.rotation_directions == 2
        by_type = {c.type: c for c in selection.candidates}
        assert by_type["revolute"].rejected  # two freedoms: no hinge
        if not by_type["universal"].rejected:  # a universal fits as well: the motion cannot tell
            assert selection.cannot_tell is not None and "cannot tell a universal from a spherical" in (
                selection.cannot_tell
            )
            # the load case that would tell: a turn about the direction the rotations lack
            shown = np.array(
                [float(v) for v in selection.cannot_tell.split("about [")[1].split("]")[0].split(",")]
            )
            assert abs(abs(shown @ missing) - 1.0) < 0.01
        # turns of 1 degree fix the centre to a few mm only (the joint's 1-sigma, not computed here)
        assert np.linalg.norm(joint.location - centre) < 10.0


def test_the_double_wishbone_pivots_come_out_revolute():
    model = read_model("double-wishbone")
    simulation = simulate(model, fz=[1000, 4000, 7000], rack=[-30, 0, 30], noise_mm=NOISE, seed=4)
    pivots = [j for j in simulation.mechanism.joints if j.name.endswith("pivot")]
    assert len(pivots) == 2
    joints = tuple(JointSpec(j.name, "auto", j.parts, j.guess) for j in pivots)
    result = hp.identify(simulation.measurement, Mechanism("dw", joints), noise_mm=NOISE, uncertainty="none")
    for joint in result.joints:
        assert joint.type == "revolute", joint.notes
        assert joint.type_selection.cannot_tell is None


@pytest.mark.parametrize(
    ("candidates", "message"),
    [
        (
            ["revolute", "elastic"],
            r"joint 'knee': 'elastic' cannot be a candidate.*give type = 'elastic' itself",
        ),
        (["revolute", "strut"], r"joint 'knee': 'strut' cannot be a candidate"),
        (["revolute", "hinge"], r"joint 'knee': unknown candidate joint type 'hinge'; the candidates are"),
        (["revolute"], r'joint \'knee\': .*at least two; for one type write type = "revolute"'),
        (["revolute", "revolute"], r"joint 'knee': candidate 'revolute' is listed twice"),
        ([], r"joint 'knee': the list of candidate types is empty"),
    ],
)
def test_a_bad_candidate_list_is_refused_naming_the_joint(candidates, message):
    with pytest.raises(MechanismError, match=message):
        JointSpec("knee", candidates, ("femur", "tibia"))


def test_a_mechanism_file_carries_auto_and_candidates_and_writes_them_back(tmp_path):
    text = (
        'name = "knee"\n[[joints]]\nname = "a"\ntype = "auto"\nparts = ["femur", "tibia"]\n'
        '[[joints]]\nname = "b"\ntype = ["universal", "revolute"]\nparts = ["femur", "patella"]\n'
    )
    path = tmp_path / "knee.toml"
    path.write_text(text)
    mechanism = hp.read_mechanism(path)
    assert mechanism.joints[0].candidates == AUTO_TYPES
    assert mechanism.joints[1].candidates == ("revolute", "universal")  # simplest first
    again = Mechanism.from_dict(__import__("tomllib").loads(mechanism.to_toml()))
    assert [j.candidates for j in again.joints] == [j.candidates for j in mechanism.joints]


def test_the_choice_is_in_the_json_the_table_and_the_cli(tmp_path):
    from typer.testing import CliRunner

    from hardpoints.cli import app
    from hardpoints.io import read_result, write_measurement_csv

    rng = np.random.default_rng(2)
    measurement, _, _ = two_part_scene("universal", rng, noise_mm=NOISE)
    write_measurement_csv(measurement, tmp_path / "marks.csv")
    (tmp_path / "m.toml").write_text(
        'name = "u"\n[[joints]]\nname = "joint"\n'
        'type = ["revolute", "universal", "spherical"]\nparts = ["s1", "s2"]\n'
    )
    out = CliRunner().invoke(
        app,
        ["identify", str(tmp_path / "marks.csv"), "--mechanism", str(tmp_path / "m.toml"),
         "--noise-mm", "0.02", "--output", str(tmp_path / "r.json")],
    )  # fmt: skip
    assert out.exit_code == 0, out.output
    assert "universal (from the data)" in out.output
    assert "type universal chosen from the data" in out.output
    selection = read_result(tmp_path / "r.json").joints[0].type_selection
    assert selection.chosen == "universal"
    assert [c.type for c in selection.candidates] == ["revolute", "universal", "spherical"]
    assert selection.candidates[0].rejected and not selection.candidates[1].rejected
    # the residual of the universal's fit is that of the mark noise: 0.02 mm per coordinate, the rms
    # distance of a mark from its fitted place sqrt(3) times less a share of the fitted freedoms
    assert 0.5 * NOISE < selection.candidates[1].rms_residual_mm < math.sqrt(3) * NOISE
