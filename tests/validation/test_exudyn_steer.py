"""The steer axis and its sigma against an independent engine: Exudyn's pseudo-McPherson corner.

The data and the truth come from ``validation/exudyn_steer.py`` (Exudyn's solved poses; no
hardpoints solver or simulator in the truth). The draws are the script's default run (20 of them,
about 5 s of CPU); the paper's 9 load cases are solved once per process and shared with the other
Exudyn tests. Needs Exudyn; skipped without it, failed without it under CI (as
tests/validation/test_exudyn_corner.py).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from exudyn_steer import (
    DRAWS,
    SHOWN,
    draws_of,
    exudyn_instant,
    exudyn_load_held,
    noise_free,
    simulator_instant,
    table,
)
from figures import assert_figures_agree, docs_block
from scipy.stats import chi2
from under_ci import require_exudyn

ROOT = Path(__file__).resolve().parents[2]

#: Four tests read the noise draws (``draws_of``, cached per process): one pytest-xdist worker runs
#: the module, so that they are identified once, not on each worker.
pytestmark = pytest.mark.xdist_group("exudyn_steer_draws")

#: Issue 22's aims for the steer axis: 0.1 deg for the angles, 1 mm for the lengths.
AIMS = {key: 0.1 if key.endswith("_deg") else 1.0 for key in SHOWN}


@pytest.fixture(autouse=True)
def exudyn_installed() -> None:
    """Skip without Exudyn; fail instead under CI, where it must be installed."""
    require_exudyn("the steer axis")


def test_exudyns_instant_steer_axis_does_not_depend_on_its_steps() -> None:
    """The truth is converged: Exudyn's central differences over rack +-0.01 mm and 4 kN +-2 N agree
    with those over +-0.1 mm and +-10 N to 1e-4 deg and mm (measured 5e-5 at most; the truncation
    falls as the square of the steps, so the default's is 100 times smaller), far below hardpoints'
    noise-free errors (2e-3 deg, 1e-3 to 5e-2 mm)."""
    fine, coarse = exudyn_instant(), exudyn_instant(0.1, 10.0)
    for key in SHOWN:
        assert fine[key] == pytest.approx(coarse[key], abs=1e-4), key


def test_with_exudyns_elements_the_simulator_has_exudyns_instant_steer_axis() -> None:
    """Two engines, one definition: hardpoints' simulator with Exudyn's elements (every bushing on the
    intrinsic law, the rod's spin on Exudyn's spring; their marks agree to 1e-5 mm,
    docs/validation.md) gives Exudyn's instant steer axis to 1e-6 deg and mm (measured 3e-9)."""
    same, truth = simulator_instant("Exudyn's"), exudyn_instant()
    for key in SHOWN:
        assert same[key] == pytest.approx(truth[key], abs=1e-6), key


def test_the_noise_free_steer_axis_is_exudyns_within_its_sigma() -> None:
    """Without noise the default steer axis is Exudyn's instant axis within issue 22's aims and within
    the root-mean-square 1-sigma stated at 0.02 mm (measured 0.35 of it at most: what the truncation's
    linkage, its elastic joints taken as ideal, misses of the elastic corner's own), and within a
    tenth of the truncation correction, what the +-40 mm steering steps cost (measured 2.4% of it at
    most)."""
    truth, clean = exudyn_instant(), noise_free()
    _, sigma = draws_of()
    rms_sigma = np.sqrt(np.mean(sigma**2, axis=0))
    for k, key in enumerate(SHOWN):
        value, _, truncation = clean[key]
        error = abs(value - truth[key])
        assert error <= AIMS[key], key
        assert error <= rms_sigma[k], key
        assert error <= 0.1 * abs(truncation), key


def test_the_check_tells_what_is_held() -> None:
    """What is held while steering matters on Exudyn's corner as on the simulator's (docs/suspension.md):
    its instant axis with the tyre force held instead of the wheel centre's height is more than 3 of
    the root-mean-square 1-sigma at 0.02 mm from the height-held one in every figure (measured 3.7 in
    kingpin inclination to 40 in spindle length; 0.22 deg of caster, 4.2 mm of trail), so a steer
    axis of the wrong definition would fail the checks here."""
    held, loaded = exudyn_instant(), exudyn_load_held()
    _, sigma = draws_of()
    rms_sigma = np.sqrt(np.mean(sigma**2, axis=0))
    for k, key in enumerate(SHOWN):
        assert abs(loaded[key] - held[key]) > 3.0 * rms_sigma[k], key


def test_over_noise_draws_the_steer_axis_sigma_is_its_error() -> None:
    """Over 20 draws of 0.02 mm noise, each identified afresh, against Exudyn's instant axis: every
    figure's squared errors over its stated sigma, summed, lie within the two-sided 99.8% chi-square
    interval of 20 degrees of freedom, no error is beyond 3.5 sigma (of 120), and the root-mean-square
    error is within the aims."""
    error, sigma = draws_of()
    z = error / sigma
    z2 = np.sum(z**2, axis=0)
    assert np.all(z2 >= chi2.ppf(0.001, DRAWS)) and np.all(z2 <= chi2.ppf(0.999, DRAWS)), z2
    assert np.abs(z).max() <= 3.5
    rmse = np.sqrt(np.mean(error**2, axis=0))
    assert np.all(rmse <= np.array([AIMS[key] for key in SHOWN]))


def test_docs_quote_the_exudyn_steer_table_as_printed() -> None:
    """docs/validation.md quotes what validation/exudyn_steer.py prints by default (to the method's
    precision; the simulator-less-Exudyn differences of 1e-9 fall within the absolute tolerance)."""
    text = (ROOT / "docs" / "validation.md").read_text(encoding="utf-8")
    shown = docs_block(text, "python validation/exudyn_steer.py` prints")
    assert_figures_agree(shown, table().splitlines(), rtol=1e-4, atol=1e-4)
