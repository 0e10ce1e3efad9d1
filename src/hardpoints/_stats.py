"""The distributions the package tests against: the chi-square quantile and the F test.

One implementation of each, used everywhere. The chi-square quantile is written here, in closed
form, because it is on the path of every identification (the screening's tests, the bias test,
the 95% regions), which imports no scipy: ``scipy.special`` alone costs about as much as an
identification of the example (``python benchmarks/bench_cli.py`` prints both), ``scipy.stats``
several times more. The F test is on that path too (the maximum likelihood's model test, the
default estimator's; also the joint-type choice, the fit's model test, the suspension's
polynomial degree): the regularised incomplete beta function, written here as well. And the
median of a few numbers, :func:`median`: ``np.median`` imports ``numpy.ma`` on its first call (15
ms of the start of every identification, for two medians of a dozen numbers).
"""

from __future__ import annotations

import math
from functools import lru_cache
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:  # numpy.typing imports numpy.ma (17 ms of every start)
    from numpy.typing import ArrayLike

__all__ = ["CHI2_95", "chdtrc", "chdtri", "fdtrc", "median"]


def chdtrc(dof: int, x: float) -> float:
    """P(X > x) for X chi-square with integer ``dof`` >= 1 degrees of freedom (closed form).

    ``exp(-x/2) sum_{i < k/2} (x/2)^i / i!`` for even ``k``; ``erfc(sqrt(x/2))`` plus
    ``sqrt(2 x / pi) exp(-x/2) sum_{i < (k-1)/2} x^i / (3 5 ... (2i+1))`` for odd ``k``. Every
    term is positive, so the sum is accurate to a few units in the last place. Beyond ``x`` =
    1400, where ``exp(-x/2)`` underflows (a model test over thousands of load cases), the terms
    are summed from their logarithms (relative error about 1e-12).
    """
    if x <= 0.0:
        return 1.0
    half = 0.5 * x
    if half > 700.0:
        return _chdtrc_logs(dof, x)
    if dof % 2 == 0:
        term = total = math.exp(-half)
        for i in range(1, dof // 2):
            term *= half / i
            total += term
        return total
    total = math.erfc(math.sqrt(half))
    term = math.sqrt(x) * math.exp(-half) / math.sqrt(math.pi / 2.0)
    for i in range(1, (dof + 1) // 2):
        total += term
        term *= x / (2 * i + 1)
    return total


def _chdtrc_logs(dof: int, x: float) -> float:
    """:func:`chdtrc` for large ``x``: the same series, from its largest term outwards.

    The largest term comes from its logarithm (``lgamma``), the others from it by the ratios of
    consecutive terms, so that no term underflows on the way and the rounding does not pile up
    over thousands of terms (relative error about 1e-12 at 40 000 degrees of freedom).
    """
    half = 0.5 * x
    n = dof // 2 if dof % 2 == 0 else (dof - 1) // 2  # the number of terms of the series
    if n == 0:  # dof 1: erfc(sqrt(x/2)) alone, below the smallest float here
        return 0.0
    i = np.arange(n)
    if dof % 2 == 0:
        ratios = half / (i + 1.0)  # term[i + 1] / term[i]
        top = min(int(half), n - 1)
        log_top = -half + top * math.log(half) - math.lgamma(top + 1)
    else:
        ratios = x / (2.0 * i + 3.0)
        top = min(max(int(half - 1.5), 0), n - 1)
        log_odd = math.lgamma(2 * top + 2) - top * math.log(2.0) - math.lgamma(top + 1)  # log 3 5 ... (2i+1)
        log_top = 0.5 * math.log(2.0 * x / math.pi) - half + top * math.log(x) - log_odd
    up = np.cumprod(ratios[top : n - 1])  # term[top + j] / term[top], j = 1 ...
    down = np.cumprod(1.0 / ratios[:top][::-1])  # term[top - j] / term[top], j = 1 ...
    return float(math.exp(log_top) * (1.0 + up.sum() + down.sum()))


@lru_cache(maxsize=256)
def _quantile(dof: int, p: float) -> float:
    """The x with ``chdtrc(dof, x) = p``, by bisection down to adjacent floating-point numbers."""
    low, high = 0.0, float(dof) + 10.0 * math.sqrt(2.0 * dof) - 4.0 * math.log(p) + 10.0
    while chdtrc(dof, high) > p:  # far in the tail (tiny p): widen until the bracket holds it
        high *= 2.0
    while True:
        middle = 0.5 * (low + high)
        if middle <= low or middle >= high:  # adjacent floats: the nearer to p
            return low if abs(chdtrc(dof, low) - p) <= abs(chdtrc(dof, high) - p) else high
        if chdtrc(dof, middle) > p:
            low = middle
        else:
            high = middle


def chdtri(dof: ArrayLike, p: float) -> np.ndarray:
    """The chi-square value exceeded with probability ``p``, elementwise over integer ``dof``.

    The convention of ``scipy.special.chdtri``: the quantile ``1 - p`` of the chi-square
    distribution, ``scipy.stats.chi2.isf(p, dof)``; a test checks it against
    ``scipy.stats.chi2.ppf`` to 1e-12 relative for 1 to 10 degrees of freedom and ``p`` from
    1e-9 to 0.5.

    Parameters
    ----------
    dof : int or array_like of int
        Degrees of freedom, each at least 1.
    p : float
        The probability of exceeding the value, in (0, 1).

    Returns
    -------
    ndarray, shape of ``dof``
    """
    dof = np.asarray(dof)
    if dof.size and (dof.min() < 1 or not np.array_equal(dof, np.round(dof))):
        raise ValueError(f"chdtri: degrees of freedom must be integers >= 1, got {dof.ravel()[:5]}")
    if not 0.0 < p < 1.0:
        raise ValueError(f"chdtri: the probability must be in (0, 1), got {p!r}")
    out = np.empty(dof.shape)
    for k in set(dof.ravel().tolist()):  # not np.unique, which imports numpy.ma (15 ms of a start)
        out[dof == k] = _quantile(int(k), float(p))
    return out


#: Chi-square quantiles at 95%: a 95% ellipsoid of a point (3 degrees of freedom), a 95% cone of
#: an axis (2, the two tangent directions), a 95% interval (1).
#: (``_quantile`` itself, as ``chdtri`` takes it: ``np.unique`` there would import ``numpy.ma``, 20 ms
#: of every start.)
CHI2_95: dict[int, float] = {k: _quantile(k, 0.05) for k in (1, 2, 3)}


def fdtrc(dfn: float, dfd: float, x: float) -> float:
    """P(F > x) for F Fisher-Snedecor with ``dfn``, ``dfd`` degrees of freedom (the F test).

    ``scipy.special.fdtrc``'s value, written here because the maximum likelihood's model test
    (the path of every identification) takes it and the identification imports no
    ``scipy.special``. It is the regularised incomplete beta function ``I_w(dfd/2, dfn/2)``, ``w =
    dfd / (dfd + dfn x)`` (:func:`_incomplete_beta`). A test checks it against
    ``scipy.special.fdtrc`` to 1e-12 relative for 1 to 100 000 degrees of freedom, out to
    probabilities of 1e-300.

    Parameters
    ----------
    dfn, dfd : float
        Degrees of freedom of the numerator and the denominator, each greater than 0.
    x : float
        The statistic; at most 0 gives 1, ``inf`` gives 0, NaN gives NaN (as scipy's does).

    Returns
    -------
    float
    """
    if not (dfn > 0.0 and dfd > 0.0 and math.isfinite(dfn) and math.isfinite(dfd)):
        raise ValueError(f"fdtrc: degrees of freedom must be finite and > 0, got {dfn!r}, {dfd!r}")
    if math.isnan(x):
        return math.nan
    if x <= 0.0:
        return 1.0
    if math.isinf(x):
        return 0.0
    a, b = 0.5 * dfd, 0.5 * dfn
    denominator = dfd + dfn * x
    w, v = dfd / denominator, dfn * x / denominator  # w + v = 1, each without the other's rounding
    # w and v over their means a / (a + b), b / (a + b), and those ratios less 1 (a e_w + b e_v = 0)
    over_w = ((dfd + dfn) / denominator, dfn * (1.0 - x) / denominator)
    over_v = (x * (dfd + dfn) / denominator, -dfd * (1.0 - x) / denominator)
    if over_w[1] <= 0.0:  # w at most its mean: the lower tail of w, the fraction's side
        return _incomplete_beta(a, b, w, v, over_w, over_v)
    return 1.0 - _incomplete_beta(b, a, v, w, over_v, over_w)


def _incomplete_beta(
    a: float, b: float, x: float, y: float, over_x: tuple[float, float], over_y: tuple[float, float]
) -> float:
    """The regularised incomplete beta function ``I_x(a, b)``, for ``x`` at most its mean ``a / (a +
    b)``, ``y = 1 - x`` (given: it keeps its digits near ``x`` = 1).

    ``I_x(a, b) = x^a y^b / B(a, b) CF`` (:func:`_beta_fraction`). The prefactor's logarithm is
    made of terms that do not cancel: with ``x = (1 + e_x) a / (a + b)`` and ``y = (1 + e_y) b /
    (a + b)`` (``over_x``: ``1 + e_x`` and ``e_x``, each computed without the other's rounding; so
    that ``a e_x + b e_y = 0``) and Stirling's series ``ln Gamma(z) = (z - 1/2) ln z - z + ln(2 pi)
    / 2 + corr(z)``, ``ln(x^a y^b / B(a, b)) = a log1pmx(e_x) + b log1pmx(e_y) + ln(a b / (2 pi (a +
    b))) / 2 - corr(a) - corr(b) + corr(a + b)``, ``log1pmx(e) = ln(1 + e) - e``: no term of the
    size of ``a ln x`` is computed, so a tail of 1e-300 at 100 000 degrees of freedom keeps its
    digits.
    """
    log_front = (
        a * _log1pmx(*over_x)
        + b * _log1pmx(*over_y)
        + 0.5 * math.log(a * b / (2.0 * math.pi * (a + b)))
        - _stirling_correction(a)
        - _stirling_correction(b)
        + _stirling_correction(a + b)
    )
    if log_front < -800.0:  # below the smallest float, whatever the fraction (about 1 / (1 + lambda))
        return 0.0
    return math.exp(log_front) * _beta_fraction(a, b, x, y, lam=b * over_y[1])


def _beta_fraction(a: float, b: float, x: float, y: float, lam: float) -> float:
    """The continued fraction of ``I_x(a, b) B(a, b) / (x^a y^b)`` for ``lam = (a + b) y - b`` >= 0.

    The form of Didonato and Morris (ACM TOMS 708, 1992, BFRAC), evaluated forwards with its
    convergents rescaled. The textbook fraction (Numerical Recipes 6.4) has partial numerators
    near ``-x``, so that near ``x`` = 1 with ``a`` much larger than ``b`` (an F test of a few
    degrees of freedom against thousands) each step cancels to ``y`` and the result kept about
    ``1e-16 / y`` of relative error (4e-12 measured at 1 and 100 000 degrees of freedom); this
    form takes ``lam``, where those differences are done once, exactly: 1e-13 there.
    """
    c, c0, c1, yp1 = 1.0 + lam, b / a, 1.0 + 1.0 / a, y + 1.0
    p, s = 1.0, a + 1.0
    an, bn, anp1, bnp1 = 0.0, 1.0, 1.0, c / c1
    r = c1 / c
    for n in range(1, 100_000):
        t = n / a
        w = n * (b - n) * x
        e = a / s
        alpha = p * (p + c0) * e * e * (w * x)
        beta = n + w / s + (t + 1.0) / (c1 + t + t) * (c + n * yp1)
        p, s = t + 1.0, s + 2.0
        an, anp1 = anp1, alpha * an + beta * anp1
        bn, bnp1 = bnp1, alpha * bn + beta * bnp1
        previous, r = r, anp1 / bnp1
        if abs(r - previous) <= 1e-16 * r:
            return r
        an, bn, anp1, bnp1 = an / bnp1, bn / bnp1, r, 1.0  # rescaled: the convergents stay finite
    raise ArithmeticError(f"the incomplete beta function's fraction did not converge (a={a}, b={b}, x={x})")


def _log1pmx(ratio: float, e: float) -> float:
    """``ln(ratio) - e`` for ``ratio = 1 + e`` (both given), to a few units in the last place, also
    where it is ``-e^2 / 2`` and tiny.

    Near 0 from ``ln(1 + e) = 2 atanh(t)``, ``t = e / (2 + e)``: ``-2 t^2 / (1 - t) + 2 sum_k
    t^(2k+1) / (2k+1)``, terms of one sign (``|t| <= 1/3``: 16 terms); elsewhere directly, from
    ``ratio`` (which keeps its digits where ``e`` is -1 to rounding).
    """
    if not -0.5 < e < 1.0:
        return math.log(ratio) - e
    t = e / (2.0 + e)
    t2 = t * t
    total, power = 0.0, t * t2
    for k in range(1, 40):
        term = power / (2 * k + 1)
        total += term
        if abs(term) <= 1e-17 * abs(total):
            break
        power *= t2
    return -2.0 * t2 / (1.0 - t) + 2.0 * total


#: Bernoulli numbers' coefficients of Stirling's series: ``corr(z) = sum_k c_k / z^(2k-1)``.
_STIRLING = (1 / 12, -1 / 360, 1 / 1260, -1 / 1680, 1 / 1188, -691 / 360360, 1 / 156, -3617 / 122400)


def _stirling_correction(z: float) -> float:
    """``ln Gamma(z) - ((z - 1/2) ln z - z + ln(2 pi) / 2)``, z > 0: from ``lgamma`` below 10
    (terms of a few tens, so a few 1e-15 absolute), from Stirling's series above (its eighth
    term at 10 is 3e-17)."""
    if z < 10.0:
        return math.lgamma(z) - ((z - 0.5) * math.log(z) - z + 0.5 * math.log(2.0 * math.pi))
    inverse2 = 1.0 / (z * z)
    total = 0.0
    for c in reversed(_STIRLING):
        total = total * inverse2 + c
    return total / z


def median(x: np.ndarray) -> float:
    """``float(np.median(x))`` of a non-empty float64 array of any shape, bit for bit: the middle
    value of the sorted numbers, or the mean of the two middle ones (``(a + b) / 2``, the sum and
    division ``np.mean`` makes of two); NaN if any is NaN. Without ``np.median``'s import of
    ``numpy.ma``.
    """
    ordered = np.sort(x, axis=None)  # (n,), NaN last
    n = len(ordered)
    if np.isnan(ordered[-1]):
        return float(ordered[-1])
    if n % 2:
        return float(ordered[n // 2])
    return float((ordered[n // 2 - 1] + ordered[n // 2]) / 2)
