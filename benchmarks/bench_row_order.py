"""What the canonical order of the load cases costs ``identify``, at 9 and 2000 load cases.

    python benchmarks/bench_row_order.py [--repeat 7]

``identify`` computes over the load cases in an order of their coordinates (``pipeline._CaseOrder``,
issue 23): it sorts them, permutes the marks and the poses, and puts the result back. That is timed
on the pseudo-McPherson example (9 load cases) and a 2000-case sweep of the same corner at 0.02 mm
(``hardpoints.testing``), as made and with the load cases shuffled (the reference kept first), with
each estimator: the whole ``identify`` and, in the same calls, the time spent in ``_CaseOrder``'s
methods (each wrapped in a timer), the cost itself (the whole times differ by the machine's noise
as much). Each is the smallest of ``repeat`` calls (the least disturbed by other work on the
machine).
"""

from __future__ import annotations

import argparse
import functools
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager

import numpy as np
from common import EXAMPLE, Line, machine, print_table

import hardpoints as hp
from hardpoints.pipeline import _CaseOrder
from hardpoints.testing import pseudo_mcpherson, sweep_positions

ESTIMATORS = ("closed_form", "maximum_likelihood")
METHODS = ("of", "__call__", "back", "measurement", "fit", "fit_back", "result")


@contextmanager
def order_timer() -> Iterator[list[float]]:
    """Every method of ``_CaseOrder`` timed while the block runs: ``spent[0]``, seconds, in all (a
    method called by another counted once)."""
    spent = [0.0]
    depth = [0]
    saved = {name: _CaseOrder.__dict__[name] for name in METHODS}

    def timed(function: Callable) -> Callable:
        @functools.wraps(function)
        def wrapper(*args, **kwargs):
            depth[0] += 1
            start = time.perf_counter()
            try:
                return function(*args, **kwargs)
            finally:
                depth[0] -= 1
                if depth[0] == 0:
                    spent[0] += time.perf_counter() - start

        return wrapper

    for name, method in saved.items():
        wrapped = classmethod(timed(method.__func__)) if isinstance(method, classmethod) else timed(method)
        setattr(_CaseOrder, name, wrapped)
    try:
        yield spent
    finally:
        for name, method in saved.items():
            setattr(_CaseOrder, name, method)


def fastest(function: Callable[[], object], repeat: int, spent: list[float]) -> tuple[float, float]:
    """The shortest wall time of ``function()`` over ``repeat`` calls after a warm-up, and the
    smallest that ``spent`` counted in one call, seconds (each the least disturbed)."""
    function()
    total, part = float("inf"), float("inf")
    for _ in range(max(1, repeat)):
        spent[0] = 0.0
        start = time.perf_counter()
        function()
        total, part = min(total, time.perf_counter() - start), min(part, spent[0])
    return total, part


def shuffled(m: hp.Measurement, seed: int = 0) -> hp.Measurement:
    """``m`` with its load cases in a random order, the reference first (still the default)."""
    rest = [k for k in range(len(m.load_cases)) if k != m.reference_index]
    order = [m.reference_index, *np.random.default_rng(seed).permutation(rest)]
    return hp.Measurement(m.points[order], [m.load_cases[k] for k in order], m.parts, m.marks)


def scenes() -> list[tuple[hp.Measurement, hp.Mechanism]]:
    example = (hp.read_measurement(EXAMPLE / "marks.csv"), hp.read_mechanism(EXAMPLE / "mechanism.toml"))
    travel, rack = sweep_positions(2000)
    sweep = pseudo_mcpherson(np.random.default_rng(5), noise_mm=0.02, travel=travel, rack_travel=rack)
    return [example, (sweep.measurement, sweep.mechanism)]


def run(repeat: int) -> list[Line]:
    lines = []
    print(f"identify on load cases as made and shuffled, fastest of {repeat}:")
    for m, mechanism in scenes():
        other = shuffled(m)
        n = len(m.load_cases)
        for estimator in ESTIMATORS:
            for what, data in (("as made", m), ("shuffled", other)):
                with order_timer() as spent:
                    total, order = fastest(
                        lambda d=data, k=mechanism, e=estimator: hp.identify(d, k, estimator=e), repeat, spent
                    )
                print(
                    f"  {n:5d} load cases, {estimator:18s}, {what:8s}: identify {total * 1e3:9.2f} ms, "
                    f"in the order {order * 1e3:7.3f} ms ({order / total:.2%})"
                )
                lines.append(
                    Line(
                        f"the order, {estimator}, {n} cases {what}",
                        f"{order * 1e3:.3f} ms",
                        f"identify {total * 1e3:.2f} ms",
                        f"{order / total:.2%}",
                    )
                )
    print()
    return lines


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=7, help="timed calls per figure (the fastest is kept)")
    args = parser.parse_args()
    print(f"machine: {machine()}")
    print()
    print_table(run(args.repeat))


if __name__ == "__main__":
    main()
