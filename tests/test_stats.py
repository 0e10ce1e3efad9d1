"""The package's one chi-square quantile and F test, against scipy.stats; and the start-up path
that imports neither scipy.stats nor, for the identification, scipy at all."""

import subprocess
import sys
from decimal import Decimal, localcontext
from pathlib import Path

import numpy as np
import pytest
from scipy import special, stats

from hardpoints._stats import CHI2_95, chdtrc, chdtri, fdtrc, median

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "pseudo_mcpherson"

#: Probabilities of the lower tail, 0.5 to 1 - 1e-9: the median (the robust noise) to the
#: screening's 1e-6 false alarms and beyond.
LOWER = np.concatenate([np.linspace(0.5, 0.999, 40), 1.0 - np.logspace(-3.0, -9.0, 25)])


@pytest.mark.parametrize("dof", range(1, 11))
def test_the_quantile_is_scipys_to_1e_12(dof):
    # p = 1 - q is exact in floating point for q in [0.5, 1]: both see the same probability
    mine = np.array([float(chdtri(dof, 1.0 - q)) for q in LOWER])
    np.testing.assert_allclose(mine, stats.chi2.ppf(LOWER, dof), rtol=1e-12, atol=0)


def test_the_quantile_is_elementwise_over_the_degrees_of_freedom_and_keeps_their_shape():
    dof = np.array([[1, 4], [30, 4]])
    out = chdtri(dof, 1e-6)
    assert out.shape == (2, 2) and out[0, 1] == out[1, 1]
    np.testing.assert_allclose(out, stats.chi2.isf(1e-6, dof), rtol=1e-12)
    assert chdtri(np.zeros(0, dtype=int), 0.5).shape == (0,)


@pytest.mark.parametrize("dof", [1, 2, 3, 7, 30, 200])
def test_the_survival_function_is_scipys(dof):
    x = np.concatenate([[0.0, 1e-3], np.linspace(0.1, 4.0 * dof + 40.0, 50)])
    mine = np.array([chdtrc(dof, float(v)) for v in x])
    np.testing.assert_allclose(mine, stats.chi2.sf(x, dof), rtol=1e-12, atol=1e-300)


@pytest.mark.parametrize("dof", [1, 2, 999, 1000, 1001, 6000, 6001, 40000])
def test_the_survival_function_holds_beyond_the_underflow_of_its_direct_sum(dof):
    # the model test of a joint over thousands of load cases has thousands of degrees of freedom:
    # about the mean, and out to p = 1e-12 on either side, within 1e-10 of scipy (atol: where the
    # true value is below the smallest float)
    spread = np.sqrt(2.0 * dof)
    x = np.concatenate([dof + spread * np.linspace(-7.0, 7.0, 29), [1401.0, 1500.0, 3000.0]])
    mine = np.array([chdtrc(dof, float(v)) for v in x])
    np.testing.assert_allclose(mine, stats.chi2.sf(x, dof), rtol=1e-10, atol=1e-300)


def test_the_95_percent_quantiles_are_those_of_an_interval_a_cone_and_an_ellipsoid():
    for dof, value in CHI2_95.items():
        assert value == pytest.approx(stats.chi2.ppf(0.95, dof), rel=1e-12)
    # and they mean what they say: 95% of Gaussian draws in 1, 2 and 3 dimensions lie inside
    draws = np.random.default_rng(0).normal(size=(200_000, 3))
    for dof in (1, 2, 3):
        inside = np.mean(np.sum(draws[:, :dof] ** 2, axis=1) <= CHI2_95[dof])
        assert inside == pytest.approx(0.95, abs=0.003)  # 5 binomial sigmas of 200 000 draws


@pytest.mark.parametrize(("dof", "p"), [(0, 0.5), (1.5, 0.5), (3, 0.0), (3, 1.0), (-1, 0.1)])
def test_degrees_of_freedom_and_probabilities_out_of_range_are_refused(dof, p):
    with pytest.raises(ValueError, match="chdtri: "):
        chdtri(dof, p)


#: Degrees of freedom of the F tests: a joint-type choice (1 to 4 against thousands), a model test
#: over thousands of load cases (thousands against thousands), and everything between.
F_DOFS = (1, 2, 3, 4, 7, 10, 11, 30, 100, 999, 1000, 1001, 9999, 10_000, 99_999, 100_000)


def _f_statistics(dfn: int, dfd: int) -> list[float]:
    """About the mean of F(dfn, dfd), out to 30 of its standard deviations, and fixed points."""
    spread = np.sqrt(2.0 / dfn + 2.0 / dfd)
    around = [1.0 + k * spread for k in (-5.0, -2.0, -1.0, -0.1, 0.1, 1.0, 2.0, 5.0, 10.0, 30.0)]
    return [x for x in around if x > 0] + [1e-6, 0.5, 1.0, 2.0, 10.0, 1e3]


def _f_exact(dfn: int, dfd: int, x: float) -> float:
    """P(F > x) from a finite sum of the binomial kind, in 40 decimal digits (360 where the
    complement of a sum is below 1e-25): for an even ``dfn``, ``w^a sum_{j < b} C(a + j - 1, j)
    v^j`` (``a = dfd/2``, ``b = dfn/2``, ``w = dfd / (dfd + dfn x)``, ``v = 1 - w``), terms of one sign;
    for an even ``dfd``, 1 less the same sum with the roles exchanged."""
    even_n = dfn % 2 == 0 and (dfd % 2 == 1 or dfn <= dfd)  # the shorter sum
    for digits in (40, 360):
        with localcontext() as context:
            context.prec = digits
            n, d, f = Decimal(dfn), Decimal(dfd), Decimal(x)  # x as it is stored: exact
            w, v = d / (d + n * f), n * f / (d + n * f)
            a, b, first, ratio = (d / 2, n / 2, w, v) if even_n else (n / 2, d / 2, v, w)
            term = total = (a * first.ln()).exp()
            for j in range(int(b) - 1):
                term *= (a + j) / (j + 1) * ratio
                total += term
            value = total if even_n else 1 - total
            if even_n or value > Decimal("1e-25"):
                return float(value)
    return float(value)


@pytest.mark.parametrize("dfn", F_DOFS)
def test_the_f_survival_function_is_the_exact_sum_to_1e_12(dfn):
    # the independent truth: every pair with an even degree of freedom, about the mean and out to
    # 1e-300 (1e-12: the far tail's logarithm, some 700, times the rounding of its terms)
    for dfd in F_DOFS:
        if dfn % 2 and dfd % 2:
            continue
        for x in _f_statistics(dfn, dfd):
            exact = _f_exact(dfn, dfd, x)
            if exact < 1e-300:  # (beyond the smallest normal float)
                assert fdtrc(dfn, dfd, x) < 1e-290
            else:
                assert fdtrc(dfn, dfd, x) == pytest.approx(exact, rel=1e-12, abs=0), (dfn, dfd, x)


@pytest.mark.parametrize("dfn", F_DOFS)
def test_the_f_survival_function_is_scipys(dfn):
    # every pair, odd with odd included; scipy's own error reaches 2.4e-12 at 100 000 degrees of
    # freedom (against the exact sums above), hence 5e-12 there and 1e-12 below 10 000
    for dfd in F_DOFS:
        rtol = 5e-12 if max(dfn, dfd) >= 9999 else 1e-12
        for x in _f_statistics(dfn, dfd):
            expected = special.fdtrc(dfn, dfd, x)
            mine = fdtrc(dfn, dfd, x)
            if expected < 1e-300:
                assert mine < 1e-290
            else:
                assert mine == pytest.approx(expected, rel=rtol, abs=0), (dfn, dfd, x)


def test_the_f_survival_function_at_its_ends_and_beyond_its_domain():
    assert fdtrc(3, 7, 0.0) == 1.0 and fdtrc(3, 7, -1e-300) == 1.0
    assert fdtrc(3, 7, float("inf")) == 0.0
    assert np.isnan(fdtrc(3, 7, float("nan")))  # as scipy's
    assert fdtrc(1, 1, 1.0) == pytest.approx(0.5, rel=1e-15)  # F(1, 1) is symmetric about 1 in log
    for dfn, dfd in [(0, 3), (3, 0), (-1, 3), (3, float("inf"))]:
        with pytest.raises(ValueError, match="fdtrc: degrees of freedom"):
            fdtrc(dfn, dfd, 1.0)


@pytest.mark.parametrize("n", [1, 2, 3, 4, 7, 12, 101])
def test_the_median_is_numpys_bit_for_bit(n):
    # odd and even counts, repeated values, a 2-d array (the median of all its numbers), a NaN
    rng = np.random.default_rng(n)
    draws = [rng.lognormal(size=n), rng.integers(0, 3, size=n).astype(float), rng.normal(size=(n, 3))]
    for x in draws:
        assert median(x) == float(np.median(x))
        assert type(median(x)) is float
    with_nan = rng.normal(size=n + 1)
    with_nan[n // 2] = np.nan
    assert np.isnan(median(with_nan)) and np.isnan(np.median(with_nan))


def test_the_median_of_an_even_count_is_the_mean_of_the_middle_two_as_numpy_rounds_it():
    # 0.1 + 0.2 rounds (to 0.30000000000000004): the same float as np.median's mean of the two
    x = np.array([5.0, 0.2, -1.0, 0.1])
    assert median(x) == float(np.median(x)) == (0.1 + 0.2) / 2 != 0.15


def _modules_after(code: str) -> set[str]:
    """The scipy modules a fresh interpreter has imported after ``code``."""
    script = f"{code}\nimport sys\nprint('modules:', *(m for m in sys.modules if m.split('.')[0] == 'scipy'))"
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, check=True)
    last = done.stdout.splitlines()[-1].split()  # after whatever the code printed
    assert last[0] == "modules:", done.stdout
    return set(last[1:])


def test_hardpoints_help_imports_no_scipy():
    code = (
        "import hardpoints.cli\n"
        "try:\n"
        "    hardpoints.cli.main(['--help'])\n"
        "except SystemExit as done:\n"
        "    assert done.code in (0, None)"
    )
    assert _modules_after(code) == set()


@pytest.mark.parametrize(
    "how",
    ["", "estimator='maximum_likelihood'", "estimator='closed_form', monte_carlo=50"],
    ids=["the default", "maximum likelihood", "closed form with monte carlo"],
)
def test_an_identification_imports_neither_scipy_stats_nor_scipy_special(how):
    # the screening's tests, the bias test and the 95% regions use the closed-form quantile, the
    # maximum likelihood's model test (an F test: the noise is estimated) the F survival function
    code = (
        "import hardpoints as hp\n"
        f"m = hp.read_measurement({str(EXAMPLE / 'marks.csv')!r})\n"
        f"result = hp.identify(m, hp.read_mechanism({str(EXAMPLE / 'mechanism.toml')!r}), {how})\n"
        "assert result.joints and result.joints[0].ellipsoid_95 is not None\n"
        "tested = [j for j in result.joints if j.model_test is not None]\n"
        "assert (len(tested) > 0) == ('closed' not in " + repr(how) + ")\n"
        "assert all(j.model_test.distribution == 'F' and 0 <= j.model_test.p_value <= 1 for j in tested)"
    )
    modules = _modules_after(code)
    assert not {m for m in modules if m.startswith(("scipy.stats", "scipy.special"))}, sorted(modules)
