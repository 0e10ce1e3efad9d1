"""The bump geometry and its sigma against an independent engine: Exudyn's pseudo-McPherson corner.

The data and the truth come from ``validation/exudyn_bump.py`` (Exudyn's solved poses and joint
markers; no hardpoints solver or simulator). Needs Exudyn; skipped without it, failed without it
under CI (as tests/validation/test_exudyn_corner.py).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from exudyn_bump import DRAWS, SHOWN, draws_of, identified, instant, table
from figures import assert_figures_agree, docs_block
from under_ci import require_exudyn

ROOT = Path(__file__).resolve().parents[2]

#: The sigma test and the docs' table read the same noise draws (``draws_of``, cached per process):
#: one worker runs the module, so that they are identified once (about 35 s of CPU), not on each.
pytestmark = pytest.mark.xdist_group("exudyn_bump_draws")


@pytest.fixture(autouse=True)
def exudyn_installed() -> None:
    """Skip without Exudyn; fail instead under CI, where it must be installed."""
    require_exudyn("the bump geometry")


def test_exudyns_instant_bump_geometry_does_not_depend_on_its_step() -> None:
    """The truth is converged: Exudyn's central differences over 4 kN +-2 N and +-10 N agree to
    1e-5 relative (the roll-centre height to 1e-3 mm), far below hardpoints' errors."""
    fine, coarse = instant(2.0), instant(10.0)
    for key in SHOWN:
        assert fine[key] == pytest.approx(coarse[key], rel=1e-5, abs=1e-3), key


def test_the_bump_truncation_is_the_error_without_noise() -> None:
    """Exudyn's noise-free marks of the paper's 9 load cases (bump cases about 190 mm of wheel travel
    apart): every figure's error against Exudyn's instant value is 1/2 to 2 times its truncation
    estimate (made on the linkage of the identified joints, bushings and top mount taken as ball
    joints, which Exudyn's elastic corner is not; measured about 0.97)."""
    truth, clean = instant(), identified()
    for key in SHOWN:
        value, _, truncation = clean[key]
        assert 0.5 * truncation <= abs(value - truth[key]) <= 2.0 * truncation, key


def test_the_bump_sigma_holds_exudyns_instant_values_and_is_tight() -> None:
    """Over noise draws of 0.02 mm, each identified afresh: the 95% error (1.96 sigma) holds Exudyn's
    instant value in at least 95% of them less 3 binomial sigmas, the mean 1-sigma is at most 3 times
    the root-mean-square error (the chords' bound it replaces was 1.3 to 70 times the error), and the
    roll centre's is a few mm."""
    error, sigma = draws_of()
    held = np.mean(np.abs(error) <= 1.96 * sigma, axis=0)
    assert held.min() >= 0.95 - 3.0 * math.sqrt(0.95 * 0.05 / DRAWS)
    rmse = np.sqrt(np.mean(error**2, axis=0))
    assert np.all(sigma.mean(axis=0) <= 3.0 * rmse)
    assert sigma[:, SHOWN.index("roll_centre_height_mm")].mean() < 5.0


def test_docs_quote_the_exudyn_bump_table_as_printed() -> None:
    """docs/suspension.md quotes what validation/exudyn_bump.py prints (to the method's precision)."""
    text = (ROOT / "docs" / "suspension.md").read_text(encoding="utf-8")
    shown = docs_block(text, "exudyn_bump.py` prints")
    assert_figures_agree(shown, table().splitlines(), rtol=1e-4, atol=1e-4, percent_of=DRAWS)
