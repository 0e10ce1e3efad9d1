"""The distributions the package tests against: the chi-square quantile and the F test.

One implementation of each, used everywhere. The chi-square quantile is written here, in closed
form, because it is on the path of every identification (the screening's tests, the bias test,
the 95% regions), which imports no scipy: ``scipy.special`` alone costs about as much as an
identification of the example (``python benchmarks/bench_cli.py`` prints both), ``scipy.stats``
several times more. The F test (the fit's model test, the suspension's polynomial degree) is
on paths that import scipy anyway, and takes ``scipy.special`` when it is called.
"""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np
from numpy.typing import ArrayLike

__all__ = ["CHI2_95", "chdtrc", "chdtri", "fdtrc"]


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
    for k in np.unique(dof):
        out[dof == k] = _quantile(int(k), float(p))
    return out


#: Chi-square quantiles at 95%: a 95% ellipsoid of a point (3 degrees of freedom), a 95% cone of
#: an axis (2, the two tangent directions), a 95% interval (1).
CHI2_95: dict[int, float] = {k: float(chdtri(k, 0.05)) for k in (1, 2, 3)}


def fdtrc(dfn: int, dfd: int, x: float) -> float:
    """P(F > x) for F Fisher-Snedecor with ``dfn``, ``dfd`` degrees of freedom (the F test).

    ``scipy.special.fdtrc``, imported on the first call (the paths that test with it import
    scipy anyway); the same function as ``scipy.stats.f.sf`` without ``scipy.stats``'s import.
    """
    from scipy.special import fdtrc as survival

    return float(survival(dfn, dfd, x))
