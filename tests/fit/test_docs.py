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


def _console_block(text: str, command: str) -> list[str]:
    """The lines after ``$ command`` in a ```` ```console ```` block of ``text``, to the block's end."""
    return text.split(f"$ {command}\n", 1)[1].split("```", 1)[0].rstrip("\n").splitlines()


def _start_cells(line: str) -> tuple[list[str], int, float | None]:
    """A row of the ``--starts`` table without its clock: the cells but the wall and CPU seconds and
    the iterations, the iterations, and the distance from the optimum (in sigma; None for the fit
    started at the truth, which is the optimum)."""
    cells = line.split()
    iterations = int(cells[2])
    if cells[1] == "truth":
        return cells[:2] + cells[3:], iterations, None
    return cells[:2] + cells[5:9] + cells[10:], iterations, float(cells[9])


def test_docs_quote_the_first_noise_seed_of_the_starts_table():
    """docs/fit.md's ``--starts`` block, its mcpherson lines of noise seed 0 (the optimum and the four far
    starts), as ``python benchmarks/bench_fit.py --starts --noise-seeds 0 --no-wishbone`` prints them
    (each seed's lines are the same whichever seeds run; about 5 s of CPU). Not compared: the wall and CPU
    times (the machine's). The iterations within one (a stop one rounding elsewhere), the distance from
    the optimum within 0.01 sigma (the fit stops within a hundredth of a sigma of it,
    ``fit._solve.CONVERGED_SIGMA``), the residual and the two stiffnesses within 1%, every word exactly
    (converged, the holds, the determined counts)."""
    text = (ROOT / "docs" / "fit.md").read_text(encoding="utf-8")
    shown = _console_block(text, "python benchmarks/bench_fit.py --starts")
    command = [sys.executable, str(ROOT / "benchmarks" / "bench_fit.py"), "--starts", "--noise-seeds", "0"]
    out = subprocess.run([*command, "--no-wishbone"], capture_output=True, text=True, check=True).stdout
    printed = [line for line in out.splitlines() if line.strip() and not line.startswith("machine:")]
    header = printed[:3]
    assert shown[:3] == header
    rows = printed[3:8]
    assert all(line.split()[0] == "0" for line in shown[3:8] + rows), (shown, printed)
    for a, b in zip(shown[3:8], rows, strict=True):
        (cells_a, iter_a, apart_a), (cells_b, iter_b, apart_b) = _start_cells(a), _start_cells(b)
        assert abs(iter_a - iter_b) <= 1, f"\nshown:   {a}\nprinted: {b}"
        assert (apart_a is None) == (apart_b is None)
        if apart_a is not None and apart_b is not None:
            assert abs(apart_a - apart_b) <= 0.01, f"\nshown:   {a}\nprinted: {b}"
        assert_figures_agree([" ".join(cells_a)], [" ".join(cells_b)], rtol=0.01)
    assert shown[8].startswith("  noise seed 0: the four starts ")
