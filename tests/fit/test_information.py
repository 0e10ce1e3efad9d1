"""hardpoints.fit.load_case_information: summed over load cases, it is the fit's own covariance."""

from __future__ import annotations

import numpy as np
import pytest

from hardpoints import io, sim
from hardpoints.errors import InputError
from hardpoints.fit import Loads, fit, free_parameters, load_case_information


@pytest.fixture(scope="module")
def corner():
    """The mcpherson (25 free parameters) in the paper's 9 load cases, noise-free, the scene moved
    by a random rigid motion in every load case but the reference."""
    model = io.read_model("mcpherson")
    simulation = sim.simulate(model, fz=[1000, 4000, 7000], rack=[-40, 0, 40], body_motion=True, seed=3)
    rows = np.column_stack([simulation.inputs["fz"], simulation.inputs["rack"]])
    return model, simulation, rows


def _subset(simulation, members):
    m = simulation.measurement
    labels = tuple(m.load_cases[k] for k in members)
    measurement = type(m)(m.points[members], labels, m.parts, m.marks, reference=labels[0])
    loads = Loads(labels, {n: np.asarray(v)[members] for n, v in simulation.inputs.items()})
    return measurement, loads


def _in_units(model, covariance):
    """Internal coordinates (mm, ln k) -> the parameters' units, as FitResult.covariance has it."""
    values = free_parameters(model).values()
    d = np.where(free_parameters(model).log, values, 1.0)
    return d[:, None] * covariance * d[None, :]


def test_the_summed_information_of_a_set_is_the_covariance_the_fit_reports(corner):
    """The information of the 9 load cases computed once, summed over 5 of them, gives the marginal
    covariance that fit() reports for those 5 (noise-free data, the truth as the start: the fit
    stops at the truth to 1e-9 mm, where its Jacobian is the one the information is made of)."""
    model, simulation, rows = corner
    information = load_case_information(model, rows)
    members = np.array([simulation.measurement.reference_index, 0, 2, 6, 8])
    measurement, loads = _subset(simulation, members)
    result = fit(measurement, model, loads, noise_mm=0.025)
    assert result.rms_mm < 1e-8
    predicted = _in_units(model, information.marginal(information.information(members), 0.025).covariance)
    first = result.first_order_covariance  # the information's share; the fit adds its curvature's
    scale = np.sqrt(np.outer(np.diag(first), np.diag(first)))
    np.testing.assert_allclose(np.diag(predicted), np.diag(first), rtol=1e-6)
    np.testing.assert_allclose(predicted / scale, first / scale, rtol=0, atol=1e-6)
    # the second-order share only adds variance
    assert np.all(np.diag(result.covariance) >= np.diag(first) * (1 - 1e-12))


def test_the_candidate_load_cases_shrink_a_weak_direction_as_the_fits_remedies_say(corner):
    """At 0.05 mm the stiff bushing A's radial stiffness is a weak direction of the paper's 9 (above
    50%); the fit's remedies add each candidate load case to the measurement's rows. The candidate's
    information added to the set's gives the same 1-sigma of that direction for every candidate."""
    model, simulation, rows = corner
    result = fit(simulation.measurement, model, Loads.from_simulation(simulation), noise_mm=0.05)
    weak = [w for w in result.weak_directions if np.isfinite(w.sigma)]
    assert weak and weak[0].remedies
    information = load_case_information(
        model, rows, remedies=True, reference=simulation.measurement.reference_index
    )
    scales = information.parameters.scales
    v = np.array([weak[0].coefficients[name] for name in information.parameters.names])
    S = information.information(np.arange(len(rows)))
    for remedy in weak[0].remedies:
        c = information.remedy_labels.index(remedy["load_case"])
        covariance = information.marginal(S + information.remedy_S[c], 0.05).covariance
        sigma = np.sqrt(v @ (covariance / np.outer(scales, scales)) @ v)
        assert sigma == pytest.approx(remedy["sigma"], rel=1e-6)
    # without a remedy: the first-order share of the fit's covariance along the direction (the fit's
    # own weak sigma adds the second-order share of its curvature)
    covariance = information.marginal(S, 0.05).covariance
    predicted = np.sqrt(v @ (covariance / np.outer(scales, scales)) @ v)
    values = free_parameters(model).values()
    d = np.where(free_parameters(model).log, values, 1.0) * scales
    first = result.first_order_covariance / np.outer(d, d)  # -> the fit's scaled internal coordinates
    assert predicted == pytest.approx(np.sqrt(v @ first @ v), rel=1e-6)
    assert weak[0].sigma >= predicted


def test_one_load_case_sees_no_parameter_the_marks_and_the_scene_explain_it_all(corner):
    """In one load case the 20 marks' 60 coordinates are 54 mark unknowns (60 less the 6 of the
    gauge) and the case's 6 of scene: nothing is left to see a parameter by."""
    model, _, rows = corner
    information = load_case_information(model, rows[:1])
    marginal = information.marginal(information.information([0]), 0.025)
    assert np.isinf(marginal.sigma).all() and not marginal.determined.any()


def test_inputs_of_the_wrong_width_are_refused_with_the_shape(corner):
    model, _, rows = corner
    with pytest.raises(InputError, match=r"every input of \['fz', 'rack'\].*got shape \(9, 1\)"):
        load_case_information(model, rows[:, :1])
