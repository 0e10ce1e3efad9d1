"""``identify(estimator="maximum_likelihood")``: the joints from every load case, through the pipeline.

The estimator itself is tested against exact constructions, finite differences and the Cramer-Rao
bound in ``tests/joints/test_likelihood.py``; here what the pipeline makes of it: the joints, their
frames and model test in the result and its file, the independence from the reference load case,
the warnings, and the options.
"""

import json
from dataclasses import replace

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

import hardpoints as hp
from hardpoints.errors import OptionError
from hardpoints.io.csv import write_measurement_csv
from hardpoints.joints import JOINT_TYPES
from hardpoints.joints._motions import ML_TYPES
from hardpoints.likelihood import IdealJoint, fit_joint, fit_mechanism
from hardpoints.likelihood._solver import CONVERGENCE
from hardpoints.noise import NoiseModel
from hardpoints.testing import pseudo_mcpherson, two_part_scene

ML = "maximum_likelihood"


def _line_distance(point, on_line, direction):
    d = point - on_line
    return np.linalg.norm(d - (d @ direction) * direction)


@pytest.mark.parametrize("kind", ML_TYPES)
def test_noise_free_joints_are_exact_and_the_result_says_how_they_were_found(kind):
    measurement, mechanism, truth = two_part_scene(kind, np.random.default_rng(3))
    joint = hp.identify(measurement, mechanism, estimator=ML, noise_mm=0.01).joints[0]
    assert joint.estimator == ML and joint.well_determined, joint.notes
    if truth["location"] is not None:
        if JOINT_TYPES[kind].location_on_axis:  # any point of the axis is right
            assert _line_distance(joint.location, truth["location"], truth["axis"]) < 1e-8
        else:
            assert np.linalg.norm(joint.location - truth["location"]) < 1e-8
    if truth["axis"] is not None:
        assert abs(abs(joint.axis @ truth["axis"]) - 1.0) < 1e-12
    assert [p.part for p in joint.in_part_frames] == ["s1", "s2"]
    assert joint.model_test is not None and not joint.model_test.rejected
    assert joint.model_test.dof > 0 and joint.uncertainty.method == "first_order"


def test_the_joint_in_its_parts_frames_does_not_depend_on_the_reference_load_case():
    # tracking-like noise: the closed form moves with the reference, the maximum likelihood does not
    # (each estimate stops within CONVERGENCE of its sigma from the same minimum)
    measurement, mechanism, _ = two_part_scene("spherical", np.random.default_rng(11), noise_mm=0.2)
    a = hp.identify(measurement, mechanism, estimator=ML).joints[0]
    for reference in measurement.load_cases[3:6]:
        b = hp.identify(measurement, mechanism, estimator=ML, reference=reference).joints[0]
        for pa, pb in zip(a.in_part_frames, b.in_part_frames, strict=True):
            assert np.linalg.norm(pa.location - pb.location) < 2 * CONVERGENCE * np.linalg.norm(pa.sigma_mm)


def test_a_mark_wrong_in_the_reference_load_case_does_not_move_the_joint_with_the_reference():
    # The screening puts a mark wrong in the reference load case where its part's shape puts it
    # (the closed form's local coordinates); that stand-in is no measurement: the likelihood leaves
    # the mark out of that load case, as it does where the same mark is wrong in any other, so the
    # joint in its parts' frames is the same whichever load case is the reference. (Taken as an
    # observation, the stand-in moved it by 0.23 of its sigma here.)
    measurement, mechanism, _ = two_part_scene("spherical", np.random.default_rng(11), noise_mm=0.2)
    points = measurement.points.copy()
    points[0, 1, 2] += [6.0, -4.0, 3.0]  # s2's third mark, 7.8 mm off in the first load case (+ noise)
    wrong = replace(measurement, points=points)
    joints = []
    for reference in wrong.load_cases[:4]:
        result = hp.identify(wrong, mechanism, estimator=ML, reference=reference)
        told = [w for w in result.warnings if w.startswith("mark '3' of part 's2' in ")]
        assert len(told) == 1 and "load case" in told[0], result.warnings
        joints.append(result.joints[0])
    for b in joints[1:]:
        for pa, pb in zip(joints[0].in_part_frames, b.in_part_frames, strict=True):
            assert np.linalg.norm(pa.location - pb.location) < 2 * CONVERGENCE * np.linalg.norm(pa.sigma_mm)


def test_the_frames_and_the_model_test_survive_the_result_file(tmp_path):
    measurement, mechanism, _ = two_part_scene("revolute", np.random.default_rng(5), noise_mm=0.02)
    result = hp.identify(measurement, mechanism, estimator=ML)
    hp.write_result_json(result, tmp_path / "r.json")
    back = hp.read_result(tmp_path / "r.json").joints[0]
    joint = result.joints[0]
    assert back.estimator == ML
    for a, b in zip(joint.in_part_frames, back.in_part_frames, strict=True):
        assert a.part == b.part
        np.testing.assert_array_equal(a.location, b.location)
        np.testing.assert_array_equal(a.axis, b.axis)
        np.testing.assert_array_equal(a.sigma_mm, b.sigma_mm)
    assert vars(back.model_test) == vars(joint.model_test)
    data = json.loads((tmp_path / "r.json").read_text())["joints"][0]
    assert data["estimator"] == ML and data["model_test"]["distribution"] == "F"  # noise estimated


def test_a_ball_joint_fitted_as_a_hinge_is_rejected_with_a_warning_naming_it():
    # the motion of a free rotation (spherical) is not a hinge's: the model test says so, the closed
    # form says nothing of the kind
    measurement, mechanism, _ = two_part_scene("spherical", np.random.default_rng(2), noise_mm=0.02)
    hinge = hp.Mechanism("two parts", (hp.JointSpec("joint", "revolute", ("s1", "s2")),))
    result = hp.identify(measurement, hinge, estimator=ML, noise_mm=0.02)
    joint = result.joints[0]
    assert joint.model_test.rejected and joint.model_test.p_value < 1e-3
    assert any("not that of an ideal revolute joint" in w and "'joint'" in w for w in result.warnings)
    assert "95% region is a lower bound" in joint.notes[-1]


def test_a_noise_no_instrument_gives_is_a_warning_unless_the_noise_is_given():
    # marks made from poses, rigid to the last bit: whichever estimator, the bounds then mean nothing
    measurement, mechanism, _ = two_part_scene("spherical", np.random.default_rng(4))  # exact marks
    for estimator in ("closed_form", ML):
        estimated = hp.identify(measurement, mechanism, estimator=estimator)
        assert any("which no instrument measures" in w for w in estimated.warnings), estimator
    given = hp.identify(measurement, mechanism, estimator=ML, noise_mm=0.01)
    assert not any("which no instrument measures" in w for w in given.warnings)


def test_elastic_joints_and_struts_stay_closed_form():
    scene = pseudo_mcpherson(np.random.default_rng(0), noise_mm=0.02)
    result = hp.identify(scene.measurement, scene.mechanism, estimator=ML)
    for joint in result.joints:
        expected = ML if joint.type in ML_TYPES else "closed_form"
        assert joint.estimator == expected, joint.name
        assert (joint.in_part_frames is None) == (expected == "closed_form")


def test_the_estimator_option_is_checked_once_and_the_monte_carlo_refused_with_it():
    measurement, mechanism, _ = two_part_scene("spherical", np.random.default_rng(4), noise_mm=0.02)
    with pytest.raises(OptionError, match="estimator"):
        hp.identify(measurement, mechanism, estimator="bayes")
    with pytest.raises(OptionError, match="monte_carlo = 20 with estimator = 'maximum_likelihood'"):
        hp.identify(measurement, mechanism, estimator=ML, monte_carlo=20)


def test_the_maximum_likelihood_is_the_default_and_the_closed_form_a_named_choice():
    scene = pseudo_mcpherson(np.random.default_rng(0), noise_mm=0.02)
    assert hp.IdentifyOptions().estimator == ML
    default = hp.identify(scene.measurement, scene.mechanism)
    named = hp.identify(scene.measurement, scene.mechanism, estimator=ML)
    closed = hp.identify(scene.measurement, scene.mechanism, estimator="closed_form")
    for a, b, c in zip(default.joints, named.joints, closed.joints, strict=True):
        assert a.estimator == b.estimator == (ML if a.type in ML_TYPES else "closed_form"), a.name
        assert c.estimator == "closed_form" and c.in_part_frames is None and c.model_test is None
        np.testing.assert_array_equal(a.location, b.location)
        np.testing.assert_array_equal(a.covariance_mm2, b.covariance_mm2)
        if a.type in ML_TYPES:  # two estimators: not the same numbers (to the last bit, at least)
            assert not np.array_equal(a.location, c.location), a.name
        else:
            np.testing.assert_array_equal(a.location, c.location)


@pytest.mark.parametrize(
    ("flags", "expected"),
    [((), ML), (("--estimator", "maximum-likelihood"), ML), (("--estimator", "closed-form"), "closed_form")],
    ids=["the default", "maximum likelihood", "closed form"],
)
def test_the_command_line_takes_the_estimator(cli, tmp_path, flags, expected):
    measurement, mechanism, _ = two_part_scene("universal", np.random.default_rng(8), noise_mm=0.02)
    write_measurement_csv(measurement, tmp_path / "m.csv")
    (tmp_path / "m.toml").write_text(mechanism.to_toml())
    out = cli("identify", tmp_path / "m.csv", "--mechanism", tmp_path / "m.toml", *flags,
              "--output", tmp_path / "r.json", cwd=tmp_path)  # fmt: skip
    assert out.code == 0, out.stderr
    joint = json.loads((tmp_path / "r.json").read_text())["joints"][0]
    assert joint["estimator"] == expected and (joint["model_test"] is not None) == (expected == ML)
    bad = cli("identify", tmp_path / "m.csv", "--mechanism", tmp_path / "m.toml", "--estimator", "bayes",
              cwd=tmp_path)  # fmt: skip
    assert bad.code == 2 and "--estimator" in bad.stderr


@pytest.mark.parametrize(
    ("moved_as", "fitted", "seed"),
    [("revolute", "spherical", 6), ("prismatic", "revolute", 8), ("spherical", "spherical_translational", 9)],
)
def test_a_joint_the_motion_cannot_fix_is_flagged_not_a_crash(moved_as, fitted, seed):
    # rotations about one axis cannot fix a ball joint's centre, no rotation a hinge: the information is
    # singular, its figures NaN, and the joint is not determined (these raised LinAlgError once)
    measurement, _, _ = two_part_scene(moved_as, np.random.default_rng(seed))
    mechanism = hp.Mechanism("degenerate", (hp.JointSpec("joint", fitted, ("s1", "s2")),))
    result = hp.identify(measurement, mechanism, estimator=ML, noise_mm=0.01)
    joint = result.joints[0]
    assert not joint.well_determined
    assert any("is NOT determined by the data" in w for w in result.warnings)


# ---------------------------------------------------------------------------------- the fast path
def _cold(kind, measurement, columns, noise):
    """The reference solve: fit_joint from its own start (its own pose fits and free fit), iterated
    to the rounding."""
    return fit_joint(kind, measurement.points[:, columns], sigma_mm=noise, tolerance=0.0)


def _assert_same_estimate(joint, cold):
    """identify's estimate against the cold solve: within twice the convergence tolerance of the
    joint's sigma (each stops within CONVERGENCE of it from the same minimum), and the same model test."""
    location_sigma = None if joint.location is None else np.sqrt(np.trace(cold.covariance.block("location")))
    if joint.axis is not None:
        axis = cold.params.axis[0]
        axis_sigma = np.sqrt(np.trace(cold.covariance.block("axis")))
        assert np.arccos(min(abs(joint.axis @ axis), 1.0)) < 2 * CONVERGENCE * axis_sigma, joint.name
    if location_sigma is not None:
        location = cold.params.location[0]
        if JOINT_TYPES[joint.type].location_on_axis:  # a point of the axis: the distance to the line
            distance = _line_distance(joint.location, location, cold.params.axis[0])
        else:
            distance = np.linalg.norm(joint.location - location)
        assert distance < 2 * CONVERGENCE * location_sigma, joint.name
    test = cold.model_test
    assert joint.model_test.dof == test.dof and joint.model_test.dof_free == test.dof_free
    bound = (
        4 * CONVERGENCE**2 * cold.noise_factor**2
    )  # each cost within CONVERGENCE^2 cost / n of its minimum
    assert abs(joint.model_test.statistic - test.statistic) < bound, joint.name


@pytest.mark.parametrize("kind", ML_TYPES)
def test_identify_starts_at_its_own_poses_and_stops_where_a_cold_solve_to_the_rounding_does(kind):
    # identify starts the likelihood at its pose fits, takes the model test's free fit of each part
    # from free_fits and stops at its convergence test; fit_joint alone fits its own poses and its
    # own free fit of the pair, and here iterates to the rounding
    measurement, mechanism, _ = two_part_scene(kind, np.random.default_rng(81), noise_mm=0.05)
    joint = hp.identify(measurement, mechanism, estimator=ML, noise_mm=0.05).joints[0]
    _assert_same_estimate(joint, _cold(kind, measurement, [0, 1], 0.05))


def test_the_corner_s_joints_sharing_the_spindle_are_those_of_cold_solves():
    scene = pseudo_mcpherson(np.random.default_rng(82), noise_mm=0.02)
    measurement, mechanism = scene.measurement, scene.mechanism
    result = hp.identify(measurement, mechanism, estimator=ML, noise_mm=0.02, together=False)
    checked = 0
    for spec, joint in zip(mechanism.joints, result.joints, strict=True):
        if spec.type in ML_TYPES:
            columns = [measurement.part_index(part) for part in spec.parts]
            _assert_same_estimate(joint, _cold(spec.type, measurement, columns, 0.02))
            checked += 1
    assert checked == 4


# ---------------------------------------------------------------------------------- solved together
def _ideal(mechanism):
    return [spec for spec in mechanism.joints if spec.type in ML_TYPES]


def test_the_corner_s_tree_of_ideal_joints_is_fit_mechanism_s_solved_to_the_rounding():
    # identify starts the joints solved together at its pairwise fits; fit_mechanism alone makes its
    # own pose fits, pairwise starts and free fits, and here iterates to the rounding
    scene = pseudo_mcpherson(np.random.default_rng(84), noise_mm=0.02)
    measurement, mechanism = scene.measurement, scene.mechanism
    result = hp.identify(measurement, mechanism, estimator=ML, noise_mm=0.02)
    ideal = _ideal(mechanism)
    parts = sorted({part for spec in ideal for part in spec.parts})
    columns = [measurement.part_index(part) for part in parts]
    cold = fit_mechanism(
        measurement.points[:, columns], parts=parts,
        joints=[IdealJoint(s.name, s.type, s.parts) for s in ideal],
        sigma_mm=0.02, reference=measurement.reference_index, tolerance=0.0,
    )  # fmt: skip
    pairwise = hp.identify(measurement, mechanism, estimator=ML, noise_mm=0.02, together=False)
    for spec in ideal:
        joint, alone = result.joint(spec.name), pairwise.joint(spec.name)
        _assert_same_estimate(joint, cold.joints[spec.name])
        assert any(note.startswith("solved together with") for note in joint.notes), joint.notes
        assert not any(note.startswith("solved together") for note in alone.notes), alone.notes
        # the together covariance, not the pairwise one (its bound is below: docs/likelihood.md)
        covariance = cold.joints[spec.name].covariance.block("location")
        np.testing.assert_allclose(
            joint.covariance_mm2, covariance, rtol=1e-3, atol=1e-3 * np.abs(covariance).max()
        )
        assert np.trace(joint.covariance_mm2) < np.trace(alone.covariance_mm2), spec.name
        assert joint.model_test.dof == cold.model_test.dof != alone.model_test.dof


def test_ideal_joints_that_share_no_part_are_their_pairwise_fits_to_the_last_bit():
    scene = pseudo_mcpherson(np.random.default_rng(85), noise_mm=0.02)
    apart = hp.Mechanism(
        "apart",
        tuple(s for s in scene.mechanism.joints if s.name in ("ball_front", "tie_rod_inner", "strut")),
    )
    together = hp.identify(scene.measurement, apart, noise_mm=0.02)
    pairwise = hp.identify(scene.measurement, apart, noise_mm=0.02, together=False)
    for a, b in zip(together.joints, pairwise.joints, strict=True):
        np.testing.assert_array_equal(a.location, b.location)
        np.testing.assert_array_equal(a.covariance_mm2, b.covariance_mm2)
        assert a.notes == b.notes and not any("together" in note for note in a.notes)
        if a.in_part_frames is not None:
            for pa, pb in zip(a.in_part_frames, b.in_part_frames, strict=True):
                np.testing.assert_array_equal(pa.location, pb.location)
            assert vars(a.model_test) == vars(b.model_test)


def _kept_pairwise(measurement, mechanism, why):
    together = hp.identify(measurement, mechanism, noise_mm=0.02)
    pairwise = hp.identify(measurement, mechanism, noise_mm=0.02, together=False)
    for a, b in zip(together.joints, pairwise.joints, strict=True):
        np.testing.assert_array_equal(a.location, b.location)
        np.testing.assert_array_equal(a.covariance_mm2, b.covariance_mm2)
        if a.type in ML_TYPES:
            assert [n for n in a.notes if n not in b.notes] == [next(n for n in a.notes if why in n)], a.notes
        else:
            assert a.notes == b.notes


def test_a_loop_of_ideal_joints_keeps_its_pairwise_fits_and_says_why():
    scene = pseudo_mcpherson(np.random.default_rng(86), noise_mm=0.02)
    ideal = _ideal(scene.mechanism)
    again = hp.JointSpec("ball_front_again", "spherical", ("spindle", "front_arm"))  # a second path: a loop
    _kept_pairwise(scene.measurement, hp.Mechanism("loop", (*ideal, again)), "form a loop")


def test_parts_posed_in_different_load_cases_keep_their_pairwise_fits_and_say_why():
    scene = pseudo_mcpherson(np.random.default_rng(87), noise_mm=0.02)
    measurement = scene.measurement
    points = measurement.points.copy()
    points[2, measurement.part_index("spindle")] = np.nan  # the spindle not measured in one load case
    blind = replace(measurement, points=points)
    _kept_pairwise(blind, hp.Mechanism("corner", tuple(_ideal(scene.mechanism))), "the same load cases")


def test_the_pairwise_option_is_checked_once_and_taken_by_the_command_line(cli, tmp_path):
    with pytest.raises(TypeError, match="together must be True or False"):
        hp.IdentifyOptions(together=1)
    scene = pseudo_mcpherson(np.random.default_rng(88), noise_mm=0.02)
    write_measurement_csv(scene.measurement, tmp_path / "m.csv")
    (tmp_path / "m.toml").write_text(scene.mechanism.to_toml())
    for flags, expected in (((), True), (("--pairwise",), False)):
        out = cli("identify", tmp_path / "m.csv", "--mechanism", tmp_path / "m.toml", *flags,
                  "--output", tmp_path / "r.json", cwd=tmp_path)  # fmt: skip
        assert out.code == 0, out.stderr
        joints = json.loads((tmp_path / "r.json").read_text())["joints"]
        for joint in joints:
            said = any(note.startswith("solved together with") for note in joint["notes"])
            assert said == (expected and joint["type"] in ML_TYPES), joint["name"]


def test_without_the_uncertainty_the_estimate_is_the_same_and_no_covariance_is_computed():
    measurement, mechanism, _ = two_part_scene("revolute", np.random.default_rng(83), noise_mm=0.05)
    with_it = hp.identify(measurement, mechanism, estimator=ML, noise_mm=0.05).joints[0]
    without = hp.identify(measurement, mechanism, estimator=ML, noise_mm=0.05, uncertainty="none").joints[0]
    np.testing.assert_array_equal(with_it.location, without.location)
    np.testing.assert_array_equal(with_it.axis, without.axis)
    assert without.uncertainty is None and all(p.sigma_mm is None for p in without.in_part_frames)
    bare = fit_joint("revolute", measurement.points, sigma_mm=0.05, covariances=False)
    assert bare.covariance is None and bare.part_covariance is None and bare.determined


def _paper_rack_joint(seed):
    """``hardpoints simulate mcpherson --fz 1000,4000,7000 --rack=-40,0,40 --noise-mm 0.025 --seed S``
    identified: the result and its inner tie-rod joint (a ball on the rack line)."""
    from hardpoints import io, sim

    simulation = sim.simulate(
        io.read_model("mcpherson"), fz=[1000, 4000, 7000], rack=[-40, 0, 40], noise_mm=0.025, seed=seed
    )
    result = hp.identify(simulation.measurement, simulation.mechanism)
    return result, next(j for j in result.joints if j.name == "tie_rod_inner")


def test_a_covariance_corrected_for_its_noise_made_information_says_how_much():
    """Seed 3: the noise of the rod's fitted spins makes much of the rack joint's information
    (above the note's threshold, 20%; solved together about 70%); the profile along its weakest
    axis closes (the default verdict): the joint is determined, its sigma along that axis the
    profile's, elsewhere from the rest, and a warning says so with the share."""
    result, joint = _paper_rack_joint(3)
    assert joint.well_determined
    said = [w for w in result.warnings if w.startswith("joint 'tie_rod_inner': the noise of the fitted")]
    assert len(said) == 1 and said[0].endswith(
        "its sigma is from the rest (the information at the truth, estimated)"
    )
    assert "its sigma along its weakest axis is from the profile of the likelihood there" in said[0]
    share = float(said[0].split("makes ")[1].split("%")[0])
    assert 20 < share
    assert not any("optimality conditions are singular" in note for note in joint.notes)


def test_a_joint_whose_profile_does_not_close_is_undetermined_for_that_reason():
    """Seed 2: the likelihood along the rack joint's weakest axis (across the rack, seen only
    through the noise of the rod's spin) does not close a 95% interval within 8 of its sigmas
    (docs/likelihood.md: seed 2 is not determined by the profile, the noise given or estimated):
    not determined, and its notes say it is the profile, not singular optimality conditions (its
    information is regular); the other joints are determined.

    (Seed 4, this test's draw under the share's verdict, whose share is above 1, is determined by
    the profile: its error 6.6 mm against a sigma of 24 mm, docs/likelihood.md.)"""
    result, joint = _paper_rack_joint(2)
    assert not joint.well_determined
    assert joint.notes[0].startswith("the likelihood along the weakest axis of the joint's location")
    assert "so the data do not determine this joint" in joint.notes[0]
    assert not any("optimality conditions are singular" in note for note in joint.notes)
    assert all(j.well_determined for j in result.joints if j.name != "tie_rod_inner")


def test_the_joints_solved_together_turn_with_the_world_and_the_instrument():
    # a noise along the instrument's axes: the marks are fitted in its frame and turned back. Turning
    # the measured world and the instrument with it turns every joint (each fit stops within
    # CONVERGENCE of its sigma from the same minimum)
    scene = pseudo_mcpherson(np.random.default_rng(89), noise_mm=0.02)
    corner = hp.Mechanism("corner", tuple(_ideal(scene.mechanism)))
    Q = Rotation.from_rotvec([0.4, -0.7, 0.5]).as_matrix()
    axes = (0.015, 0.02, 0.03)
    turned = replace(scene.measurement, points=scene.measurement.points @ Q.T)
    a = hp.identify(scene.measurement, corner, noise_model=NoiseModel.per_axis(axes))
    b = hp.identify(turned, corner, noise_model=NoiseModel.per_axis(axes, rotation=Q))
    pairwise = hp.identify(scene.measurement, corner, noise_model=NoiseModel.per_axis(axes), together=False)
    for ja, jb, jp in zip(a.joints, b.joints, pairwise.joints, strict=True):
        assert any(note.startswith("solved together") for note in jb.notes), jb.notes
        sigma = np.sqrt(np.trace(ja.covariance_mm2))
        if JOINT_TYPES[ja.type].location_on_axis:
            distance = _line_distance(Q @ ja.location, jb.location, Q @ ja.axis)
        else:
            distance = np.linalg.norm(Q @ ja.location - jb.location)
        assert distance < 2 * CONVERGENCE * sigma, ja.name
        assert np.linalg.norm(ja.location - jp.location) > 2 * CONVERGENCE * sigma, ja.name  # not pairwise
        np.testing.assert_allclose(
            Q @ ja.covariance_mm2 @ Q.T, jb.covariance_mm2, rtol=1e-3, atol=1e-3 * sigma**2
        )


def test_a_joint_solved_together_is_determined_where_the_mechanisms_profile_closes():
    """Seed 3 of the paper's protocol: the rack joint's profile along its weakest axis closes, the
    mechanism's (``fit_mechanism``'s verdict: every other unknown re-optimised) as its pairwise one,
    so solved together it is determined and keeps the together estimate (a note says so), as the
    balls do. (Under the share's verdict it was not determined together, its share above
    NOISE_SHARE, and its pairwise fit was kept: ``pipeline._kept_pairwise_note``, which the profile
    leaves to a together profile that does not close.)"""
    from hardpoints import io, sim

    simulation = sim.simulate(
        io.read_model("mcpherson"), fz=[1000, 4000, 7000], rack=[-40, 0, 40], noise_mm=0.025, seed=3
    )
    together = hp.identify(simulation.measurement, simulation.mechanism)
    pairwise = hp.identify(simulation.measurement, simulation.mechanism, together=False)
    for a, b in zip(together.joints, pairwise.joints, strict=True):
        if a.type not in ML_TYPES:
            continue
        kept = [n for n in a.notes if "its pairwise fit, which the data determine, is kept" in n]
        assert not kept and any(n.startswith("solved together with") for n in a.notes), a.notes
        assert not np.array_equal(a.location, b.location)
        assert a.well_determined and b.well_determined, a.name


def test_a_joint_not_determined_together_keeps_its_pairwise_fit_to_the_last_bit():
    """Seed 1 of the paper's protocol at 0.05 mm: solved together, the rack joint's profile does not
    close (not determined together), pairwise it does: it keeps its pairwise fit, whose estimate and
    results identify makes only there (a joint the together fit replaces has its pairwise fit solved,
    the together fit's start, and no more): every figure and note that of ``together=False``, which
    makes each pairwise fit whole, to the last bit, but the note saying why it is kept."""
    from hardpoints import io, sim

    simulation = sim.simulate(
        io.read_model("mcpherson"), fz=[1000, 4000, 7000], rack=[-40, 0, 40], noise_mm=0.05, seed=1
    )
    together = hp.identify(simulation.measurement, simulation.mechanism)
    pairwise = hp.identify(simulation.measurement, simulation.mechanism, together=False)
    kept = [
        (a, b)
        for a, b in zip(together.joints, pairwise.joints, strict=True)
        if any("its pairwise fit, which the data determine, is kept" in n for n in a.notes)
    ]
    assert [a.name for a, _ in kept] == ["tie_rod_inner"]
    for a, b in kept:
        assert a.well_determined == b.well_determined
        for key in ("location", "axis", "covariance_mm2", "residuals_mm", "trajectory_mm"):
            np.testing.assert_array_equal(getattr(a, key), getattr(b, key), err_msg=key)
        assert vars(a.model_test) == vars(b.model_test)
        for pa, pb in zip(a.in_part_frames, b.in_part_frames, strict=True):
            np.testing.assert_array_equal(pa.location, pb.location)
        why = [n for n in a.notes if "is kept" in n]
        assert len(why) == 1 and [n for n in a.notes if n != why[0]] == b.notes
