"""docs/fit.md quotes what ``examples/fit_mcpherson.py`` prints (the figures' table, noise seeds 0
and 1 of its five: about 6 s of CPU), to the fit's own precision."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

from figures import assert_figures_agree, docs_block

ROOT = Path(__file__).resolve().parents[2]


def _without_clock(line: str) -> str:
    """A row of the table without its ``time s`` and ``iter`` columns (a fit row's third and
    second last): one run's clock, and an iteration count that a stop one rounding elsewhere may
    change. The header loses the same two column names."""
    cells = line.split()
    if cells[1:2] == ["fit"]:
        del cells[-3:-1]
    elif cells[0] == "seed":
        cells = [c for c in cells if c not in ("time", "s", "iter")]
    return " ".join(cells)


def test_docs_quote_the_first_two_seeds_of_the_fit_table():
    """The header and the rows of noise seeds 0 and 1 (the fit's and identify's), as printed by
    ``python examples/fit_mcpherson.py --seeds 2`` (the seeds are independent: the first two
    rows of a five-seed run are a two-seed run's). Tolerance: the fit stops within a hundredth of
    a sigma of its optimum (``fit._solve.CONVERGED_SIGMA``), which is below 0.003 mm on a centre
    and 0.05 % on a stiffness here: 1% relative and 0.002 absolute, on top of the printed digits."""
    text = (ROOT / "docs" / "fit.md").read_text(encoding="utf-8")
    shown = [
        line
        for line in docs_block(text, "python examples/fit_mcpherson.py`")
        if line.split()[:1] in (["seed"], ["0"], ["1"])
    ]
    out = subprocess.run(
        [sys.executable, str(ROOT / "examples" / "fit_mcpherson.py"), "--seeds", "2"],
        capture_output=True, text=True, check=True,
    ).stdout  # fmt: skip
    printed = [line for line in out.splitlines() if line.split()[:1] in (["seed"], ["0"], ["1"])]
    assert len(shown) == 5, shown
    assert_figures_agree(
        [_without_clock(line) for line in shown],
        [_without_clock(line) for line in printed],
        rtol=0.01,
        atol=0.002,
    )
