"""docs/noise.md quotes what ``validation/noise_estimate.py`` prints: the noise estimate from each
part's mean shape (the package's) beside the one from the reference marks (the estimate before,
written in the script in plain numpy), on the simulated corner and, where its extract is found, on
the public real hip trial.

The truths are the simulation's noise (0.02 mm) and a move with the reference (none for an
estimate that privileges no load case); the test here is that the document shows what the code
prints: fixed seeds, so the same draws on every machine, compared to 1e-6 relative; the move with
the reference of the mean shape is rounding (1e-12 %), whatever its digits (1e-9 absolute)."""

from __future__ import annotations

from pathlib import Path

from figures import assert_figures_agree, docs_block
from noise_estimate import figures
from real_hip import TRIAL
from real_trials import find_extract

ROOT = Path(__file__).resolve().parents[2]
SIMULATED_LINES = 4  # the corner's: its title, the header, one line per estimate


def test_docs_quote_what_noise_estimate_prints():
    text = (ROOT / "docs" / "noise.md").read_text(encoding="utf-8")
    shown = docs_block(text, "validation/noise_estimate.py")
    printed = figures()
    if find_extract(TRIAL) is None:  # the real trial's lines are checked where its extract is
        shown, printed = shown[:SIMULATED_LINES], printed[:SIMULATED_LINES]
    assert_figures_agree(shown, printed, rtol=1e-6, atol=1e-9)


def test_the_mean_shape_estimate_does_not_move_with_the_reference_and_the_one_before_does():
    # the printed table's own numbers, read back: what the section says of them
    corner = figures(draws=10)[2:SIMULATED_LINES]
    before, now = (line.split() for line in corner)
    assert float(now[-1].rstrip("%")) < 1e-6  # percent: rounding
    assert float(before[-1].rstrip("%")) > 2.0  # the reference's noise in every residual
    assert float(now[-2].rstrip("%")) < float(before[-2].rstrip("%"))  # the scatter between draws
