"""The profile verdict's calibrated rise (:func:`~hardpoints.likelihood._verdict.calibrated_rise`)
and the half-width of its two ends (:func:`~hardpoints.likelihood._verdict.half_width_of_ends`,
:func:`~hardpoints.likelihood._verdict.profile_half_width`: ``fit_joint``'s and ``fit_mechanism``'s
default verdict; ``validation/noise_excess.py --rules`` measures it against the other rules).

The truths: the functional errors-in-variables model's variance for a quadratic profile, and an
exact Neyman-Scott construction (a slope seen through 200 nuisance regressors, every one observed
with noise) whose true slope the intervals must cover at their nominal rate.
"""

import numpy as np
import pytest
from scipy.stats import binom

from hardpoints.likelihood import _verdict

#: The normal's two-sided 95% quantile.
Z_95 = 1.959963984540054


def test_a_quadratic_profile_with_a_constant_excess_closes_at_the_functional_model_s_sigma():
    """A rise ``i_P d^2`` whose path's noise-made excess integrates to ``i_E d^2`` closes at ``1.96
    sqrt(i_P + i_E) / i_P``: the estimate's 1-sigma in the functional errors-in-variables model
    (Fuller 1987, section 1.3: the variance ``(1 + i_E / i_P) / i_P``, its second term the nuisance
    noise's); with no excess, at the profile's own ``1.96 / sqrt(i_P)``."""
    i_P, i_E = 0.04, 0.03
    offsets = np.linspace(0.0, 40.0, 9)
    rise = _verdict.calibrated_rise(i_P * offsets**2, i_E * offsets**2)
    assert _verdict.interval_end(offsets, rise) == pytest.approx(Z_95 * np.sqrt(i_P + i_E) / i_P, rel=1e-9)
    plain = _verdict.calibrated_rise(i_P * offsets**2, np.zeros_like(offsets))
    assert _verdict.interval_end(offsets, plain) == pytest.approx(Z_95 / np.sqrt(i_P), rel=1e-9)


def test_the_half_width_of_two_ends_is_their_mean_precision():
    """Ends at ``1.96 s_+`` and ``1.96 s_-`` (a rise ``(d / s_+)^2`` on one side, ``(d / s_-)^2`` on
    the other): the half-width is ``1.96`` over the root of the mean of ``1 / s^2``; equal ends give
    themselves; an open side gives inf."""
    upper, lower = 3.0, 5.0
    expected = Z_95 / np.sqrt(0.5 * (1.0 / upper**2 + 1.0 / lower**2))
    assert _verdict.half_width_of_ends(Z_95 * upper, Z_95 * lower) == pytest.approx(expected, rel=1e-12)
    assert _verdict.half_width_of_ends(2.5, 2.5) == pytest.approx(2.5, rel=1e-12)
    assert _verdict.half_width_of_ends(2.5, np.inf) == np.inf


def test_profile_half_width_closes_each_side_at_the_functional_model_s_sigma():
    """:func:`~._verdict.profile_half_width` of a profile that is quadratic on each side, its own
    curvature ``i_P`` (``0.04`` and ``0.02``) and a constant excess ``i_E = 0.03`` (the information
    from ``S`` is ``i_P + i_E``, from ``S - excess`` ``i_P``): each side closes at ``1.96 sqrt(i_P
    + i_E) / i_P`` (Fuller's variance) and the half-width is their mean precision's; a side whose
    rise stays below the level is open (inf)."""
    i_E = 0.03
    curvature = {1.0: 0.04, -1.0: 0.02}

    def side(offsets):
        i_P = curvature[float(np.sign(offsets[-1]))]
        for d in offsets:
            yield i_P * d**2, (i_P, i_P + i_E)

    sigma_plain = 1.0 / np.sqrt(0.02 + i_E)
    ends = [Z_95 * np.sqrt(i_P + i_E) / i_P for i_P in curvature.values()]
    expected = 1.0 / np.sqrt(0.5 * (1.0 / ends[0] ** 2 + 1.0 / ends[1] ** 2))
    interval = _verdict.profile_half_width(side, sigma_plain)
    assert interval.closed and interval.half_width == pytest.approx(expected, rel=1e-9)
    assert interval.growth == pytest.approx(1.0, rel=1e-12)  # the information the same everywhere

    def flat(offsets):
        for d in offsets:
            yield 1e-4 * d**2 * (d > 0) + 0.04 * d**2 * (d < 0), (0.04, 0.07)

    assert _verdict.profile_half_width(flat, sigma_plain).half_width == np.inf
    assert not _verdict.profile_half_width(flat, sigma_plain).closed


@pytest.mark.parametrize("growth", [3.9, 4.1, 27.0])
def test_an_interval_across_which_the_information_grows_more_than_fourfold_is_not_taken(growth):
    """A rise quadratic on each side, no excess (it closes at ``1.96 / sqrt(i_P)``, 1.96 sigma of
    the estimate's own curvature, the first offset beyond at 2 sigma), while the information (from
    ``S`` and from ``S - excess`` alike) at that offset and beyond is ``growth`` times its value at
    the estimate on one side (the tracking sweep's draws that close: 26-27). Up to
    :data:`~._verdict.PROFILE_GROWTH` (4) the interval is taken, its half-width unchanged; beyond,
    it is not (``closed`` False), the side's walk stopping at that point, and the growth is
    reported."""
    i_P = 0.04
    walked = []

    def side(offsets):
        for d in offsets:
            walked.append(d)
            g = growth if d * np.sqrt(i_P) >= 2.0 else 1.0  # from 2 sigmas on the positive side
            yield i_P * d**2, (g * i_P, g * i_P)

    interval = _verdict.profile_half_width(side, 1.0 / np.sqrt(i_P))
    assert interval.growth == pytest.approx(growth, rel=1e-12)
    assert interval.closed is (growth <= _verdict.PROFILE_GROWTH)
    if interval.closed:
        assert interval.half_width == pytest.approx(Z_95 / np.sqrt(i_P), rel=1e-9)
    else:
        assert max(walked) == pytest.approx(2.0 / np.sqrt(i_P)) and min(walked) == 0.0  # stopped there


def _orthogonal_regression(x: np.ndarray, y: np.ndarray) -> float:
    """The maximum-likelihood slope of ``y = psi z``, ``x = z`` (equal noise on both): the normal of
    the smallest principal axis of the scatter matrix."""
    values, vectors = np.linalg.eigh(np.array([[x @ x, x @ y], [x @ y, y @ y]]))
    return float(-vectors[0, 0] / vectors[1, 0])


def test_the_calibrated_profile_covers_a_neyman_scott_slope_where_the_plain_one_does_not():
    """An exact errors-in-variables construction: ``L = 200`` cases, ``y_l = psi z_l + e_l``, ``x_l =
    z_l + d_l``, unit noise, each ``z_l`` a nuisance (a Neyman-Scott problem). The cost along
    ``psi`` with every ``z_l`` re-optimised is ``sum (y - psi x)^2 / (1 + psi^2)``; the information
    about ``psi``, every ``z_l`` free, ``sum z_hat^2 / (1 + psi^2)`` at the fitted ``z_hat = (x +
    psi y) / (1 + psi^2)``, whose noise makes the excess ``L / (1 + psi^2)^2`` (a noise share of
    about 0.45). Over 400 draws the calibrated profile's 95% interval (its ends' mean precision)
    holds the true slope within the binomial band at 1e-3 of 95% (364 to 393 draws; measured: 381,
    95.2%), the plain profile's below it (333, 83%)."""
    rng = np.random.default_rng(7)
    L, psi0, draws = 200, 0.5, 400
    z = rng.normal(0.0, 1.0, L)
    covered = {"calibrated": 0, "plain": 0}
    for _ in range(draws):
        x, y = z + rng.normal(size=L), psi0 * z + rng.normal(size=L)
        psi = _orthogonal_regression(x, y)
        ends: dict[str, list[float]] = {"calibrated": [], "plain": []}
        for sign in (1.0, -1.0):
            i_S0 = float(((x + psi * y) / (1.0 + psi**2)) @ ((x + psi * y) / (1.0 + psi**2))) / (1.0 + psi**2)
            offsets = sign * np.array((0.0,) + _verdict.PROFILE_STEPS) / np.sqrt(i_S0)
            p = psi + offsets
            cost = np.array([np.sum((y - q * x) ** 2) / (1.0 + q * q) for q in p])
            z_hat = (x[None] + p[:, None] * y[None]) / (1.0 + p[:, None] ** 2)
            i_S = np.sum(z_hat**2, axis=1) / (1.0 + p**2)
            i_C = np.maximum(i_S - L / (1.0 + p**2) ** 2, 0.0)
            excess = _verdict.integrated_rise(offsets, i_S) - _verdict.integrated_rise(offsets, i_C)
            rise = cost - cost[0]
            ends["calibrated"].append(_verdict.interval_end(offsets, _verdict.calibrated_rise(rise, excess)))
            ends["plain"].append(_verdict.interval_end(offsets, rise))
        covered["calibrated"] += int(abs(psi - psi0) <= _verdict.half_width_of_ends(*ends["calibrated"]))
        covered["plain"] += int(abs(psi - psi0) <= 0.5 * sum(ends["plain"]))
    low, high = binom.ppf(5e-4, draws, 0.95), binom.ppf(1.0 - 5e-4, draws, 0.95)
    assert low <= covered["calibrated"] <= high, covered
    assert covered["plain"] < low, covered
