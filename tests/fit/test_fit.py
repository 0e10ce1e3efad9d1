"""Round trips: simulate with known parameters, fit from a perturbed start, compare with the truth.

The truth is the simulator's model (its parameter values) and its truth file (the joints), never
an earlier output of the fit. Starts are 3 to 8 mm off for every free hardpoint and 0.6 to 1.5
times off for every free stiffness (``fit_cases.perturbed``); marks' design coordinates and the
scene motion of every load case are unknowns.
"""

import copy

import numpy as np
import pytest
from fit_cases import model_with_free, perturbed, simulated, small_fit
from scipy.stats import chi2

from hardpoints.errors import InputError
from hardpoints.fit import Loads, fit, free_parameters, perturbed_model
from hardpoints.io.model import model_from_document, read_model
from hardpoints.kinematics import fit_poses

MCPHERSON_FREE = [
    "front_bushing", "rear_bushing", "top_mount", "front_ball", "rear_ball", "tie_rod_outer",
    "bushing_B.radial", "bushing_B.axial", "bushing_A.radial", "bushing_A.axial",
    "top_mount.radial", "top_mount.axial", "coil_spring.rate",
]  # fmt: skip
WISHBONE_FREE = ["lower_ball", "upper_ball", "tie_rod_outer", "tie_rod_inner", "coil_over.rate"]


def _check_exact(result, truth):
    true = free_parameters(truth).values()
    for p, value in zip(result.parameters, true):
        assert p.determined, p.name
        if p.unit == "mm":
            assert abs(p.value - value) < 1e-6, (p.name, p.value, value)
        else:
            assert abs(p.value - value) < 1e-6 * abs(value), (p.name, p.value, value)
    assert result.converged and result.rms_mm < 1e-6
    assert not [w for w in result.warnings if "not determined" in w or "does not explain" in w], (
        result.warnings
    )


def test_mcpherson_noise_free_recovers_hardpoints_and_stiffnesses():
    truth = model_with_free("mcpherson", MCPHERSON_FREE)
    simulation, loads = simulated(truth)
    result = fit(simulation.measurement, perturbed(truth, 0), loads)
    _check_exact(result, truth)
    for joint in simulation.truth.joints:  # located as identify locates them, in its frame
        fitted = result.joint(joint.name)
        assert np.linalg.norm(fitted.location - joint.location) < 1e-6, joint.name
        if joint.axis is not None:
            assert 1 - abs(fitted.axis @ joint.axis) < 1e-12, joint.name
    # the transform to the measurement frame: the rigid motion that carries the chassis marks' given
    # coordinates onto those measured in the reference case (Procrustes, an independent solver)
    m = simulation.measurement
    chassis = m.parts.index("chassis")
    given = np.array([truth.bodies[0].marks[truth.bodies[0].mark_names.index(k)] for k in m.marks[chassis]])
    pose = fit_poses(given[None], m.points[m.reference_index, chassis][None])
    np.testing.assert_allclose(result.R_measurement_model, pose.R_world_part[0], atol=1e-9)
    np.testing.assert_allclose(result.t_measurement_model, pose.t_world_part[0], atol=1e-6)
    assert result.frame_marks == tuple(m.marks[chassis])
    for name, xyz in result.hardpoints("measurement").items():
        true = pose.R_world_part[0] @ truth.hardpoints[name] + pose.t_world_part[0]
        np.testing.assert_allclose(xyz, true, atol=1e-6, err_msg=name)


def test_double_wishbone_noise_free_recovers_its_geometry_and_spring():
    truth = model_with_free("double-wishbone", WISHBONE_FREE)
    simulation, loads = simulated(truth, seed=1)
    result = fit(simulation.measurement, perturbed(truth, 1), loads)  # a spring 0.72 times too soft
    _check_exact(result, truth)
    # which has no equilibrium at 7 kN: those cases are left out of a first fit, then put back
    assert any("no equilibrium in the load case(s) 'fz7000_rack-40'" in w for w in result.warnings)


def test_the_errors_at_0_02_mm_are_as_large_as_the_reported_sigma():
    truth = model_with_free(
        "double-wishbone", ["lower_ball", "upper_ball", "tie_rod_outer", "coil_over.rate"]
    )
    true = free_parameters(truth).values()
    start = perturbed(truth, 2)
    mahalanobis, count = 0.0, 0
    for seed in range(3):
        simulation, loads = simulated(truth, noise_mm=0.02, seed=seed)
        result = fit(simulation.measurement, start, loads)
        assert result.all_determined and result.converged
        assert 0.015 < result.noise_mm < 0.025  # estimated from the residuals, 0.02 simulated
        error = result.values - true
        mahalanobis += error @ np.linalg.solve(result.covariance, error)
        count += len(error)
    # independent draws: the sum of the squared normalised errors is chi-square with `count` dof
    assert chi2.ppf(0.0005, count) < mahalanobis < chi2.ppf(0.9995, count), (mahalanobis, count)


def test_a_point_along_a_revolute_axis_is_reported_and_held():
    truth = model_with_free("double-wishbone", ["lower_pivot", "upper_ball"])
    simulation, loads = simulated(truth, seed=3)
    start = perturbed(truth, 3)
    result = fit(simulation.measurement, start, loads)
    axis = truth.element("lower_pivot").axis
    assert len(result.weak_directions) == 1
    weak = result.weak_directions[0]
    assert weak.held and weak.sigma == np.inf
    direction = np.array([weak.coefficients[f"lower_pivot.{c}"] for c in "xyz"])
    assert 1 - abs(direction @ axis) < 1e-6  # the direction the data cannot see: along the axis
    assert weak.combination.startswith("1.00 lower_pivot.x")
    assert [p.determined for p in result.parameters] == [False, False, False, True, True, True]
    initial = np.array([p.initial for p in result.parameters[:3]])
    fitted = np.array([p.value for p in result.parameters[:3]])
    assert abs((fitted - initial) @ axis) < 1e-6  # held: no step along it
    offset = fitted - truth.element("lower_pivot").centre
    assert np.linalg.norm(offset - (offset @ axis) * axis) < 1e-6  # and on the true axis
    np.testing.assert_allclose(result.values[3:], truth.hardpoints["upper_ball"], rtol=0, atol=1e-6)
    assert any("not determined by the data: 1.00 lower_pivot.x" in w for w in result.warnings)


def test_the_right_model_passes_the_test_against_the_rigid_fits_and_a_wrong_one_is_warned_about():
    truth, simulation, loads, result = small_fit()
    assert result.p_value > 1e-3 and not [w for w in result.warnings if "does not explain" in w]
    assert abs(result.noise_pose_fits_mm - 0.02) < 0.004 and 0.5 < result.f_statistic < 2.0
    document = copy.deepcopy(truth.document)
    document["fit"] = {"free": ["lower_ball"]}
    document["springs"][0]["rate"] = 70.0  # 85 N/mm simulated, and not free
    wrong = fit(simulation.measurement, model_from_document(document, "wrong.toml"), loads)
    assert wrong.p_value < 1e-6
    assert any("the model does not explain the data" in w for w in wrong.warnings)


def test_a_given_noise_scales_the_sigmas():
    truth, simulation, loads, estimated = small_fit()
    given = fit(simulation.measurement, perturbed(truth, 0), loads, noise_mm=0.04)
    assert given.noise_source == "given" and given.noise_mm == 0.04
    np.testing.assert_allclose(given.sigmas, estimated.sigmas * 0.04 / estimated.noise_mm, rtol=1e-6)


# ---------------------------------------------------------------------------------- errors
@pytest.fixture(scope="module")
def wishbone():
    truth = model_with_free("double-wishbone", ["lower_ball"])
    simulation, loads = simulated(truth)
    return truth, simulation, loads


def test_a_model_path_given_to_the_fit_says_how_to_read_it(wishbone):
    _, simulation, loads = wishbone
    with pytest.raises(TypeError, match=r"got str; read the model file with hardpoints.io.read_model"):
        fit(simulation.measurement, "corner.toml", loads)


def test_a_load_case_missing_from_the_loads_is_named(wishbone):
    truth, simulation, loads = wishbone
    short = Loads(loads.load_cases[1:], {k: v[1:] for k, v in loads.inputs.items()}, source="loads.csv")
    with pytest.raises(InputError, match=r"loads.csv: no loads for the measured load case 'fz1000_rack-40'"):
        fit(simulation.measurement, truth, short)


def test_a_load_case_missing_from_the_measurement_is_named(wishbone):
    truth, simulation, loads = wishbone
    extra = Loads(
        (*loads.load_cases, "fz9000_rack0"),
        {k: np.append(v, 0.0) for k, v in loads.inputs.items()},
        source="loads.csv",
    )
    with pytest.raises(InputError, match=r"loads.csv: load case 'fz9000_rack0' is not in the measurement"):
        fit(simulation.measurement, truth, extra)


@pytest.mark.parametrize(
    ("columns", "match"),
    [
        (("fz",), r"loads.csv: no column for the input 'rack' of the model"),
        (("fz", "rack", "steer"), r"loads.csv: column 'steer' is not an input of the model"),
    ],
)
def test_columns_that_are_not_the_model_inputs_are_named(wishbone, columns, match):
    truth, simulation, loads = wishbone
    values = {name: loads.inputs.get(name, np.zeros(len(loads.load_cases))) for name in columns}
    with pytest.raises(InputError, match=match):
        fit(simulation.measurement, truth, Loads(loads.load_cases, values, source="loads.csv"))


def test_a_measured_mark_the_model_does_not_have_is_named(wishbone):
    truth, simulation, loads = wishbone
    document = copy.deepcopy(truth.document)
    del document["bodies"]["upright"]["marks"]["P4"]
    model = model_from_document(document, "corner.toml")
    with pytest.raises(
        InputError, match=r"mark 'P4' of part 'upright' is not in the model's \[bodies.upright.marks\]"
    ):
        fit(simulation.measurement, model, loads)


def test_every_chassis_hardpoint_free_leaves_no_gauge_the_moving_parts_pin_the_frame():
    # the chassis is seen only through its marks (unknown) and the scene moves in every case, yet the
    # suspension's own hardpoints, the load and the axes given as numbers fix the frame: no weak direction
    truth = model_with_free("mcpherson", ["front_bushing", "rear_bushing", "top_mount", "tie_rod_inner"])
    simulation, loads = simulated(truth, seed=6)
    result = fit(simulation.measurement, perturbed(truth, 6), loads)
    assert not result.weak_directions
    _check_exact(result, truth)


# ---------------------------------------------------------------------------------- the gauge, any start
FOUR_STARTS = (0, 1, 2, 3)


@pytest.fixture(scope="module")
def mcpherson_starts():
    """The built-in mcpherson's 25 free parameters at 0.025 mm, fitted from four starts with every
    hardpoint 3-10 mm and every stiffness 0.5-2x off."""
    truth = read_model("mcpherson")
    simulation, loads = simulated(truth, noise_mm=0.025, seed=1)
    starts = [perturbed_model(truth, s, hardpoint_mm=(3.0, 10.0), factor=(0.5, 2.0)) for s in FOUR_STARTS]
    return truth, simulation, [fit(simulation.measurement, start, loads) for start in starts]


def test_four_starts_reach_the_same_optimum_within_a_tenth_of_a_sigma(mcpherson_starts):
    _, _, results = mcpherson_starts
    assert all(r.converged for r in results)
    determined = np.array([p.determined for p in results[0].parameters])
    assert all([p.determined for p in r.parameters] == determined.tolist() for r in results)
    assert determined.sum() >= 24
    values = np.array([r.values for r in results])[:, determined]
    sigmas = results[0].sigmas[determined]
    assert (np.ptp(values, axis=0) < 0.1 * sigmas).all(), np.ptp(values, axis=0) / sigmas


def test_the_stiff_bushing_weak_under_vertical_loads_is_pinned_by_a_longitudinal_force(mcpherson_starts):
    # the rear bushing A (6000 N/mm radially) barely deflects radially under vertical wheel loads and
    # steering; a longitudinal tyre force loads it radially through the rear arm
    _, _, results = mcpherson_starts
    for result in results:
        undetermined = [p.name for p in result.parameters if not p.determined]
        assert undetermined in ([], ["bushing_A.radial"])
        for weak in result.weak_directions:
            assert weak.combination.startswith("1.00 bushing_A.radial") and not weak.held
            assert weak.remedies[0]["load_case"].startswith("a longitudinal (X) force")
            assert weak.remedies[0]["sigma"] < 50.0 < weak.sigma


def test_the_truth_is_inside_the_95_percent_intervals(mcpherson_starts):
    # 24-25 determined parameters: with calibrated sigmas the count outside follows Binomial(25, 0.05)
    # at most (the errors are correlated); 6 or more has a probability of 0.001. At this noise the
    # fit's curvature shows: over noise seeds 0-5, 7, 0, 0, 0, 2, 0 fall outside (docs/fit.md)
    truth, _, results = mcpherson_starts
    determined = np.array([p.determined for p in results[0].parameters])
    z = (results[0].values - free_parameters(truth).values()) / results[0].sigmas
    assert (np.abs(z[determined]) > 1.96).sum() <= 5, z


def test_the_chassis_marks_keep_the_frame_of_their_given_coordinates(mcpherson_starts):
    truth, _, results = mcpherson_starts
    given = truth.bodies[0].marks
    for result in results:
        fitted = result.model.bodies[0].marks
        assert 0.005 < np.abs(fitted - given).max() < 0.2  # the shape is fitted, to the noise
        pose = fit_poses(fitted[None], given[None])
        np.testing.assert_allclose(pose.R_world_part[0], np.eye(3), atol=1e-12)
        np.testing.assert_allclose(pose.t_world_part[0], 0.0, atol=1e-9)


#: The double wishbone with every hardpoint free but the contact patch, and its spring rate.
WISHBONE_EVERY_HARDPOINT = [
    "lower_front", "lower_rear", "lower_pivot", "lower_ball", "upper_front", "upper_rear",
    "upper_pivot", "upper_ball", "spring_lower", "spring_upper", "tie_rod_outer", "tie_rod_inner",
    "coil_over.rate",
]  # fmt: skip
#: What the data determine of it: the balls, the tie rod's ends, the rate.
WISHBONE_DETERMINED = 13


def _far_starts(truth):
    return [perturbed_model(truth, s, hardpoint_mm=(3.0, 10.0), factor=(0.5, 2.0)) for s in FOUR_STARTS]


def test_the_double_wishbone_converges_with_every_hardpoint_free():
    truth = model_with_free("double-wishbone", WISHBONE_EVERY_HARDPOINT)
    simulation, loads = simulated(truth, noise_mm=0.025, seed=0)
    results = [fit(simulation.measurement, start, loads) for start in _far_starts(truth)[:2]]
    assert all(r.converged for r in results)
    determined = np.array([p.determined for p in results[0].parameters])
    assert determined.sum() >= WISHBONE_DETERMINED
    assert all((np.array([p.determined for p in r.parameters]) == determined).all() for r in results)
    values = np.array([r.values for r in results])[:, determined]
    # the barely seen spring-seat directions are held at their start: the bound of HOLD_SIGMA
    assert (np.ptp(values, axis=0) < 0.1 * results[0].sigmas[determined]).all()
    true = free_parameters(truth).values()[determined]
    z = (results[0].values[determined] - true) / results[0].sigmas[determined]
    assert (np.abs(z) < 3.3).all(), z  # 13 parameters: each within 3.3 sigma (0.1% two-sided)


def _assert_the_truth_on_what_is_determined(result, truth):
    """Converged to the truth on every determined parameter (1e-6 mm, 1e-6 relative), the others
    touched by the directions the data do not see at all, which are held and reported as such."""
    true = free_parameters(truth).values()
    assert result.converged and result.rms_mm < 1e-9
    determined = np.array([p.determined for p in result.parameters])
    names = [p.name for p in result.parameters]
    assert determined.sum() == WISHBONE_DETERMINED, [n for n, d in zip(names, determined) if d]
    for p, value in zip(result.parameters, true):
        if p.determined:
            tolerance = 1e-6 if p.unit == "mm" else 1e-6 * abs(value)
            assert abs(p.value - value) < tolerance, (p.name, p.value, value)
    assert result.weak_directions and all(w.held and w.sigma == np.inf for w in result.weak_directions)
    for p, d in zip(result.parameters, determined):  # every undetermined one is along a null direction
        assert d or any(abs(w.coefficients[p.name]) > 1e-3 for w in result.weak_directions), p.name


def test_the_noise_free_double_wishbone_with_every_hardpoint_free_converges_to_the_truth():
    # from the design and from four starts 3-10 mm and 0.5-2x off (within the 50 iterations)
    truth = model_with_free("double-wishbone", WISHBONE_EVERY_HARDPOINT)
    simulation, loads = simulated(truth, seed=0)
    for start in [truth, *_far_starts(truth)]:
        _assert_the_truth_on_what_is_determined(fit(simulation.measurement, start, loads), truth)


def test_the_fit_does_not_stop_while_a_determined_parameter_is_off():
    # the truth but for the spring rate, 1.3 times too stiff: no identification corrects it, and the
    # geometry, right at the start, gives no step of its own to stop on
    truth = model_with_free("double-wishbone", WISHBONE_EVERY_HARDPOINT)
    simulation, loads = simulated(truth, seed=0)
    params = free_parameters(truth)
    values = params.values()
    values[params.names.index("coil_over.rate")] *= 1.3
    result = fit(simulation.measurement, params.apply(params.internal(values)), loads)
    _assert_the_truth_on_what_is_determined(result, truth)


def test_several_starts_on_one_measurement_identify_the_joints_once(monkeypatch):
    from hardpoints.fit import _fit

    truth, simulation, loads, _ = small_fit()
    calls = []
    identify = _fit.identify

    def counted(*args, **kwargs):
        calls.append(args[0])
        return identify(*args, **kwargs)

    monkeypatch.setattr(_fit, "identify", counted)
    monkeypatch.setattr(_fit, "_IDENTIFIED", [])
    first = fit(simulation.measurement, perturbed(truth, 1), loads)
    second = fit(simulation.measurement, perturbed(truth, 2), loads)
    assert calls == [simulation.measurement]  # once, for both
    _fit._IDENTIFIED.clear()
    again = fit(simulation.measurement, perturbed(truth, 2), loads)  # identified afresh
    assert len(calls) == 2
    assert first.start_corrections and second.start_corrections == again.start_corrections
    np.testing.assert_array_equal(second.values, again.values)
    other = simulated(truth, noise_mm=0.02, seed=1)[0].measurement  # another measurement: identified
    fit(other, perturbed(truth, 2), loads)
    assert len(calls) == 3 and calls[-1] is other
