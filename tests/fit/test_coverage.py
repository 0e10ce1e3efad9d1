"""Do the fit's intervals hold the truth? Coverage over noise draws on hardpoints' own simulator.

The truth is the simulator's model (its parameter values). The case is a curved valley: the
mcpherson's spindle joints (their common height known to about a millimetre) with the series of
the coil spring and the top mount's axial stiffness, in 5 load cases (the three tyre forces at
the straight-ahead rack, the two rack travels at the design load). The series is pinned to a small
fraction of either stiffness's sigma and the valley bends across their spread, so the Gauss-Newton
ellipsoid misses the truth in the thin direction; the second-order term of ``fit/_curvature.py``
is what makes the joint region hold (``docs/fit.md``, "The second-order term").
"""

import numpy as np
import pytest
from fit_cases import model_with_free
from scipy.stats import binom, chi2

import hardpoints.fit._fit as fit_module
from hardpoints import Measurement, sim
from hardpoints.fit import Loads, fit, free_parameters

CURVED = ["front_ball", "rear_ball", "tie_rod_outer", "top_mount.axial", "coil_spring.rate"]
#: The tyre forces at the straight-ahead rack and the rack travels at the design load.
CASES = ("fz1000_rack0", "fz4000_rack-40", "fz4000_rack0", "fz4000_rack40", "fz7000_rack0")
NOISE_MM = 0.025
DRAWS = 40
#: The two-sided probability of each band: a calibrated fit falls outside one this rarely.
TAIL = 1e-3
#: The 1.96 of a two-sided 95% interval.
Z95 = 1.959963984540054


def _case():
    """The truth, the fitted model (no [[mechanism]]: the start is the truth, identify adds nothing)
    and the noise-free measurement of the 5 load cases with their loads."""
    truth = model_with_free("mcpherson", CURVED)
    start = model_with_free("mcpherson", CURVED, mechanism=[])
    simulation = sim.simulate(
        truth, fz=[1000.0, 4000.0, 7000.0], rack=[-40.0, 0.0, 40.0], body_motion=True, seed=0
    )
    m = simulation.measurement
    rows = [m.load_cases.index(label) for label in CASES]
    measurement = Measurement(m.points[rows], CASES, m.parts, m.marks, m.reference, m.source)
    loads = Loads.from_simulation(simulation)
    columns = [loads.load_cases.index(label) for label in CASES]
    return truth, start, measurement, Loads(CASES, {k: v[columns] for k, v in loads.inputs.items()})


def _noisy(measurement: Measurement, seed: int) -> Measurement:
    noise = np.random.default_rng(seed).normal(0.0, NOISE_MM, measurement.points.shape)
    m = measurement
    return Measurement(m.points + noise, m.load_cases, m.parts, m.marks, m.reference, m.source)


@pytest.fixture(scope="module")
def draws():
    """``DRAWS`` fits of noisy copies: the truth, and per draw the values, sigmas, intervals, the
    determined flags and the truth's joint chi-square."""
    truth, start, measurement, loads = _case()
    true = free_parameters(truth).values()
    results = [fit(_noisy(measurement, seed), start, loads) for seed in range(DRAWS)]
    return true, results


def _band(n: int) -> tuple[float, float]:
    """The two-sided ``1 - TAIL`` band of a chi-square with ``n`` degrees of freedom."""
    return float(chi2.ppf(TAIL / 2, n)), float(chi2.ppf(1 - TAIL / 2, n))


def test_every_determined_parameters_intervals_hold_the_truth_in_95_percent_of_draws(draws):
    # per parameter, over the draws where it is determined, the count whose truth lies in its 95%
    # interval is Binomial(n, 0.95) for calibrated intervals, and the sum of (error / sigma)^2 is
    # chi-square(n)
    true, results = draws
    assert all(r.converged for r in results)
    determined = np.array([[p.determined for p in r.parameters] for r in results])  # (DRAWS, P)
    assert (determined.mean(axis=0) >= 0.9).all(), determined.mean(axis=0)  # top_mount.axial: 26%
    z = np.array([(r.values - true) / r.sigmas for r in results])
    inside = np.array([[a <= t <= b for (a, b), t in zip(_intervals(r), true)] for r in results])
    for k in range(len(true)):
        n = int(determined[:, k].sum())
        zk, inside_k = z[determined[:, k], k], inside[determined[:, k], k]
        fewest = binom.ppf(TAIL, n, 0.95)
        low, high = _band(n)
        assert inside_k.sum() >= fewest and np.sum(np.abs(zk) <= Z95) >= fewest, (k, inside_k.sum(), n)
        assert low < (zk**2).sum() < high, (k, (zk**2).sum(), n)
    # on 40 draws a parameter's own bands see a sigma 1.5 times too small about half the time (5 of the
    # 11 here); the joint band of the next test sees it for certain


def _intervals(result) -> list[tuple[float, float]]:
    """The 95% interval of each parameter, in its unit."""
    return [p.interval_95 for p in result.parameters]


def test_the_joint_region_holds_the_truth_and_fails_a_sigma_too_small_by_1_5(draws):
    # the truth's joint chi-square (stiffnesses by their logarithm) is chi-square(P) in every draw,
    # independent across draws: the sum is chi-square(DRAWS P)
    true, results = draws
    statistics = np.array([r.chi_square(true) for r in results])
    total, dof = statistics[:, 0].sum(), int(statistics[:, 1].sum())
    low, high = _band(dof)
    assert low < total < high, (total, dof)
    # the band has the power to see a sigma 1.5 times too small: every statistic 2.25 times larger
    assert 1.5**2 * total > high, (total, high)


def test_the_second_order_offset_is_the_estimates_own_response_to_data_moved_along_a_sigma(monkeypatch):
    # data moved by +-t times the first-order image of the longest direction's 1-sigma step s: the
    # estimate moves by +-t s + t^2 B + O(t^3), B the offset of fit/_curvature.py (from one-sided
    # differences of the model); here measured by fitting the moved data (the solver, not the model's
    # differences): the mean of the two fits less the truth is t^2 B
    truth, start, measurement, loads = _case()
    seen = {}
    original = fit_module.curvature

    def recorded(problem, solution, keep, J, covariance, noise_mm):
        seen.update(problem=problem, keep=keep, J=J, covariance=covariance)
        seen["curvature"] = original(problem, solution, keep, J, covariance, noise_mm)
        return seen["curvature"]

    monkeypatch.setattr(fit_module, "curvature", recorded)
    params = free_parameters(truth)
    at_truth = fit(measurement, start, loads, noise_mm=NOISE_MM)
    problem, keep, J, bent = seen["problem"], seen["keep"], seen["J"], seen["curvature"]
    P = len(params)
    assert keep.shape == (P, P)  # every direction seen: the scaled parameters are the first P unknowns
    step, offset = bent.steps[0], bent.offsets[0, 0]
    block = seen["covariance"][:P, :P]
    o = problem.observations
    image = -(J @ step).reshape(-1, 3)  # d yhat along s, per observation (mm)
    mark_of = [(p, m) for p, marks in enumerate(measurement.marks) for m in range(len(marks))]
    t = 0.5
    scaled = []
    for sign in (1.0, -1.0):
        points = measurement.points.copy()
        p_index, m_index = np.array([mark_of[k] for k in o.mark]).T
        points[o.case, p_index, m_index] += sign * t * image
        moved = Measurement(
            points,
            *[getattr(measurement, k) for k in ("load_cases", "parts", "marks", "reference", "source")],
        )
        result = fit(moved, start, loads, noise_mm=NOISE_MM)
        scaled.append((params.internal(result.values) - params.internal(at_truth.values)) / params.scales)
    first = 0.5 * (scaled[0] - scaled[1])
    second = 0.5 * (scaled[0] + scaled[1])

    def norm(v: np.ndarray) -> float:
        """Length in sigmas (the Mahalanobis norm in the parameters' first-order covariance)."""
        return float(np.sqrt(v @ np.linalg.solve(block, v)))

    assert norm(offset[:P]) > 2.0  # one sigma along s bends the estimate by more than two sigmas

    # the odd part is the first-order step (to 2%; its third-order term is many sigmas of the thin
    # direction, so the comparison is in scaled units); the even part the second-order offset, to 10%
    # of its length in sigmas
    assert np.linalg.norm(first - t * step[:P]) < 0.02 * np.linalg.norm(t * step[:P]), (first, t * step[:P])
    assert norm(second - t**2 * offset[:P]) < 0.1 * norm(t**2 * offset[:P]), (second, t**2 * offset[:P])
