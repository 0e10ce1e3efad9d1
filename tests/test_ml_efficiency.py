"""docs/likelihood.md's efficiency tables ("Efficiency per joint type", issue 18's aims (a) and (b))
are what ``examples/ml_efficiency.py`` prints.

The runs take minutes (table a: 500 draws of 6 types at 9 load cases) and an hour of CPU (table b:
500 draws at 2000 load cases): as docs/likelihood.md says, CI does not run them;
``HARDPOINTS_LONG_DOCS=1`` does. Each maximum likelihood stops within 0.01 of its sigma and the
closed form's line search may stop a few ulps elsewhere on another CPU: a figure over the draws is
compared within 1e-3 relative (the medians within 1%, a median being one draw's error), a count of
draws (a share, a number of draws rejected or undetermined) within one draw or its binomial error.
"""

from __future__ import annotations

import importlib.util
import os
import re
from pathlib import Path

import numpy as np
import pytest
from figures import docs_block, figures_agree

ROOT = Path(__file__).resolve().parents[1]

LONG_DOCS = pytest.mark.skipif(
    not os.environ.get("HARDPOINTS_LONG_DOCS"), reason="minutes to an hour of CPU: set HARDPOINTS_LONG_DOCS=1"
)


def _script():
    spec = importlib.util.spec_from_file_location("ml_efficiency", ROOT / "examples" / "ml_efficiency.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _as_shares(line: str, draws: int, undetermined_column: int = 5) -> str:
    """``line`` with each count of draws written as a share (``3 of 500`` -> ``0.6%``; the
    undetermined column's bare count likewise), so that :func:`figures_agree` compares every count
    within its binomial error."""
    line = re.sub(r"\b(\d+) of (\d+)\b", lambda m: f"{100 * int(m[1]) / int(m[2]):.1f}%", line)
    tokens = line.split()
    if len(tokens) > undetermined_column and tokens[undetermined_column].isdigit():
        tokens[undetermined_column] = f"{100 * int(tokens[undetermined_column]) / draws:.1f}%"
    return " ".join(tokens)


def _compare(marker: str, printed: list[str], draws: int, rtol: float) -> None:
    text = (ROOT / "docs" / "likelihood.md").read_text(encoding="utf-8")
    shown = docs_block(text, marker)
    assert len(shown) == len(printed), (shown, printed)
    for a, b in zip(shown, printed, strict=True):
        same = figures_agree(_as_shares(a, draws), _as_shares(b, draws), rtol=rtol, percent_of=draws)
        assert same, f"\nshown:   {a}\nprinted: {b}"


def test_counts_become_shares_of_the_draws():
    row = "spherical  location  0.245  1.005  96.6%  3  1.312  95.0%  1 of 500  500 of 500"
    assert _as_shares(row, 500) == "spherical location 0.245 1.005 96.6% 0.6% 1.312 95.0% 0.2% 100.0%"
    one_more, six_more = (_as_shares(row.replace(" 3 ", f" {n} "), 500) for n in (4, 9))
    assert figures_agree(_as_shares(row, 500), one_more, rtol=0, percent_of=500)
    assert not figures_agree(_as_shares(row, 500), six_more, rtol=0, percent_of=500)


def test_the_two_estimators_are_compared_on_the_same_draws():
    """The closed-form column is the closed form's (the script once ran ``identify``'s default, the
    maximum likelihood, for both) and both errors are of the bound's size: over 20 draws of the
    paper's protocol the mean of ``e^T CRB^-1 e`` is 3 for an efficient estimate (3 dof; its
    sampling spread over 20 draws 0.55) and larger for the closed form (1.31^2 times over 500)."""
    out, C, name = _script().run("spherical", 0.02, 20, 200)
    assert name == "location" and out["ml"].shape == out["cf"].shape == (20, 3)
    assert np.abs(out["ml"] - out["cf"]).max() > 1e-3 * np.sqrt(np.trace(C))
    quadratic = {k: np.einsum("di,ij,dj->d", out[k], np.linalg.inv(C), out[k]).mean() for k in ("ml", "cf")}
    assert 1.5 < quadratic["ml"] < 5.0, quadratic
    assert quadratic["cf"] > quadratic["ml"], quadratic
    assert out["converged"] == out["ml_determined"] == 20


@LONG_DOCS
def test_docs_quote_the_paper_protocols_table():
    script, lines = _script(), []
    script.paper_case(script.ML_TYPES, 500, say=lines.append)
    _compare("ml_efficiency.py --draws-b 0` prints", lines, 500, rtol=1e-3)


@LONG_DOCS
def test_docs_quote_the_tracking_table():
    script, lines = _script(), []
    script.tracking_case(script.ML_TYPES, 500, say=lines.append)
    _compare("ml_efficiency.py --draws-a 0` prints", lines, 500, rtol=1e-2)
