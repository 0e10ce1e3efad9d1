"""docs/likelihood.md quotes ``validation/noise_excess.py --verdicts`` (the verdicts side by side).

Runs the script's 300 draws of the paper's load cases and 20 of the tracking sweep (about 2
minutes of CPU). The shares of draws (determined, inside, weak) are counts: compared within one
draw or their binomial sampling error (``figures.count_tolerance``, of the smallest group quoted:
on the paper's load cases the 61 draws the start's share determines, on the sweep its 20 draws);
the other figures within a relative 5% and 0.02
(Spearman's correlations and RMS ratios move by a few hundredths when one draw falls on the other
side of a threshold on another machine).
"""

from __future__ import annotations

import os
from pathlib import Path

import noise_excess as ne
import pytest
from figures import figures_agree, numbers, words

ROOT = Path(__file__).resolve().parents[2]


def _blocks() -> list[list[str]]:
    """The text blocks of docs/likelihood.md's section on the verdicts, as lines."""
    text = (ROOT / "docs" / "likelihood.md").read_text()
    section = text.split("## The verdict along the weakest axis", 1)[1].split("\n## ", 1)[0]
    return [block.split("```", 1)[0].rstrip("\n").splitlines() for block in section.split("```text\n")[1:]]


def test_docs_quote_the_seed_table():
    """The seeds' table: its words (each verdict's yes or no) exactly, its sigmas and errors to
    1% (0.05 mm of rounding)."""
    shown, printed = _blocks()[1], ne.verdict_seed_table().splitlines()
    assert len(shown) == len(printed), (len(shown), len(printed))
    for a, b in zip(shown, printed, strict=True):
        assert figures_agree(a, b, rtol=0.01), f"\nshown:   {a}\nprinted: {b}"


#: The verdict, rules and growth tables' runs take about 2, 12 and 15 minutes of CPU: as
#: docs/likelihood.md says, CI does not run them; ``HARDPOINTS_LONG_DOCS=1`` does (the seeds' table,
#: a few seconds, always runs).
LONG_DOCS = pytest.mark.skipif(
    not os.environ.get("HARDPOINTS_LONG_DOCS"), reason="2 to 15 minutes of CPU: set HARDPOINTS_LONG_DOCS=1"
)


@LONG_DOCS
def test_docs_quote_the_verdict_table():
    shown = _blocks()[0]
    printed = ne.verdict_table()[0].splitlines()
    assert len(shown) == len(printed), (len(shown), len(printed))
    sweep = printed.index("")  # the tracking sweep's table follows the blank line
    for k, (a, b) in enumerate(zip(shown, printed, strict=True)):
        group = 61 if k < sweep else 20
        assert figures_agree(a, b, rtol=0.05, atol=0.02, percent_of=group), f"\nshown:   {a}\nprinted: {b}"


@LONG_DOCS
def test_docs_quote_the_rules_table():
    """The profile's rules side by side (``--rules``: its three protocols, about 12 minutes of CPU,
    Exudyn needed for the third): shares of draws within their binomial error (of the smallest
    group quoted, the 70 draws of --coverage), the other figures within a relative 5% and 0.02."""
    pytest.importorskip("exudyn")
    text = (ROOT / "docs" / "likelihood.md").read_text()
    section = text.split("**Calibrating the profile", 1)[1].split("\n## ", 1)[0]
    shown = section.split("```text\n", 1)[1].split("```", 1)[0].rstrip("\n").splitlines()
    printed = ne.rules_tables().splitlines()
    assert len(shown) == len(printed), (len(shown), len(printed))
    for a, b in zip(shown, printed, strict=True):
        assert figures_agree(a, b, rtol=0.05, atol=0.02, percent_of=70), f"\nshown:   {a}\nprinted: {b}"


@LONG_DOCS
def test_docs_quote_the_growth_table():
    """The profile's growth on four protocols (``--growth``: ``--rules``' three and 60 draws of the
    tracking sweep, about 15 minutes of CPU, Exudyn needed for two): the words exactly, a count of
    draws within one draw (one draw on the other side of a threshold on another machine), the
    growth's percentiles within a relative 5% and 0.02."""
    pytest.importorskip("exudyn")
    text = (ROOT / "docs" / "likelihood.md").read_text()
    section = text.split("**How far from quadratic the interval may be", 1)[1].split("\n## ", 1)[0]
    shown = section.split("```text\n", 1)[1].split("```", 1)[0].rstrip("\n").splitlines()
    printed = ne.growth_table().splitlines()
    assert len(shown) == len(printed), (len(shown), len(printed))
    for a, b in zip(shown, printed, strict=True):
        assert words(a) == words(b), f"\nshown:   {a}\nprinted: {b}"
        for (x, hx), (y, hy) in zip(numbers(a), numbers(b), strict=True):
            allowed = 1.0 if hx == 0.5 else 0.02 + 0.05 * max(abs(x), abs(y))  # a count, or a growth
            assert abs(x - y) <= hx + hy + allowed, f"\nshown:   {a}\nprinted: {b}"
