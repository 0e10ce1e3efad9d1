"""What every benchmark shares: timing, the machine's description, and one line of the final table."""

from __future__ import annotations

import os
import platform
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import TypeVar

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = ROOT / "examples" / "pseudo_mcpherson"

#: The estimator the benchmarks time, named since the maximum likelihood became the default (issue
#: 18): their figures, and those docs/performance.md quotes, are the closed form's.
#: ``bench_likelihood.py`` times the default beside it.
CLOSED = "closed_form"
T = TypeVar("T")


@dataclass
class Line:
    """One line of the final table: a figure, what it is measured against in the same run, the aim.

    ``met`` is True, False, or None where there is no aim (or no figure yet).
    """

    name: str
    figure: str
    against: str = ""
    ratio: str = ""
    aim: str = ""
    met: bool | None = None


def median_time(function: Callable[[], object], repeat: int, warm_up: bool = True) -> float:
    """Median wall time of ``function()`` over ``repeat`` calls, in seconds (after one warm-up call)."""
    return timed(function, repeat, warm_up)[0]


def timed(function: Callable[[], T], repeat: int, warm_up: bool = True) -> tuple[float, T]:
    """Median wall time of ``function()`` over ``repeat`` calls (after an optional warm-up), and its value."""
    value = function() if warm_up else None
    times = []
    for _ in range(max(1, repeat)):
        start = time.perf_counter()
        value = function()
        times.append(time.perf_counter() - start)
    return float(np.median(times)), value  # type: ignore[return-value]


def machine() -> str:
    """CPU model, cores, memory, OS and the versions of Python, numpy and scipy."""
    import scipy

    return (
        f"{_cpu_model()}, {os.cpu_count()} logical cores, {_memory_gib():.0f} GiB RAM, "
        f"{platform.system()} {platform.release()}; Python {platform.python_version()}, "
        f"numpy {np.__version__}, scipy {scipy.__version__}"
    )


def _cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def _memory_gib() -> float:
    try:
        for line in Path("/proc/meminfo").read_text().splitlines():
            if line.startswith("MemTotal:"):
                return int(line.split()[1]) / 2**20
    except OSError:
        pass
    return float("nan")


def print_table(lines: list[Line]) -> None:
    """The final table, one line per figure."""
    head = ("benchmark", "figure", "measured against", "ratio", "aim", "met")
    rows = [
        (l.name, l.figure, l.against, l.ratio, l.aim, {True: "yes", False: "NO", None: ""}[l.met])
        for l in lines
    ]
    widths = [max(len(str(r[k])) for r in [head, *rows]) for k in range(len(head))]
    fmt = "  ".join(f"{{:<{w}}}" for w in widths)
    print(fmt.format(*head))
    print("-" * (sum(widths) + 2 * (len(widths) - 1)))
    for row in rows:
        print(fmt.format(*row))
