"""The package's one chi-square quantile and F test, against scipy.stats; and the start-up path
that imports neither scipy.stats nor, for the identification, scipy at all."""

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from scipy import stats

from hardpoints._stats import CHI2_95, chdtrc, chdtri, fdtrc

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


def test_the_f_test_is_scipys():
    for dfn, dfd, x in [(1, 5, 3.2), (4, 20, 0.7), (12, 3, 40.0), (1, 1000, 1e-3)]:
        assert fdtrc(dfn, dfd, x) == pytest.approx(stats.f.sf(x, dfn, dfd), rel=1e-12)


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


def test_an_identification_imports_neither_scipy_stats_nor_scipy_special():
    # the screening's tests, the bias test and the 95% regions use the closed-form quantile
    code = (
        "import hardpoints as hp\n"
        f"m = hp.read_measurement({str(EXAMPLE / 'marks.csv')!r})\n"
        f"result = hp.identify(m, hp.read_mechanism({str(EXAMPLE / 'mechanism.toml')!r}), monte_carlo=50)\n"
        "assert result.joints and result.joints[0].ellipsoid_95 is not None"
    )
    modules = _modules_after(code)
    assert not {m for m in modules if m.startswith(("scipy.stats", "scipy.special"))}, sorted(modules)
