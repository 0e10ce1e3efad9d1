"""``identify`` on the 7 joints x 9 load cases of the pseudo-McPherson example, in-process.

Measured in one run: ``identify`` with the first-order uncertainty (the default), without it
(``uncertainty="none"``), and the paper's plain method on the same data (the paper's Nelder-Mead
for the sphere-on-line joints, no uncertainty: ``solver="paper", uncertainty="none"``); and the
Monte Carlo check with 1 000 draws.
"""

from __future__ import annotations

from common import CLOSED, EXAMPLE, Line, median_time

import hardpoints as hp

MONTE_CARLO_DRAWS = 1000


def run(repeat: int, quick: bool) -> list[Line]:
    measurement = hp.read_measurement(EXAMPLE / "marks.csv")
    mechanism = hp.read_mechanism(EXAMPLE / "mechanism.toml")
    n_joints, n_cases = len(mechanism.joints), len(measurement.load_cases)
    seconds = median_time(lambda: hp.identify(measurement, mechanism, estimator=CLOSED), repeat)
    bare = median_time(
        lambda: hp.identify(measurement, mechanism, estimator=CLOSED, uncertainty="none"), repeat
    )
    paper = median_time(
        lambda: hp.identify(measurement, mechanism, estimator=CLOSED, solver="paper", uncertainty="none"),
        max(1, min(repeat, 5)),
    )
    print(
        f"identify, {n_joints} joints x {n_cases} load cases (examples/pseudo_mcpherson), median of {repeat}:"
    )
    print(f"  with the first-order uncertainty   {seconds * 1e3:8.2f} ms")
    print(f"  without it (uncertainty='none')    {bare * 1e3:8.2f} ms")
    print(f"  the paper's method (Nelder-Mead)   {paper * 1e3:8.2f} ms   ({paper / seconds:.0f}x identify)")
    lines = [
        Line(
            f"identify, {n_joints} joints x {n_cases} cases, with uncertainty",
            f"{seconds * 1e3:.2f} ms",
            f"paper method {paper * 1e3:.1f} ms",
            f"{paper / seconds:.0f}x faster",
            "<= 3 ms, >= 10x",
            seconds <= 0.003 and paper / seconds >= 10,
        ),
        Line(
            f"identify, {n_joints} joints x {n_cases} cases, no uncertainty",
            f"{bare * 1e3:.2f} ms",
            f"with it {seconds * 1e3:.2f} ms",
            f"{seconds / bare:.1f}x",
            "",
            None,
        ),
    ]
    lines.append(_monte_carlo(measurement, mechanism, seconds, repeat))
    print()
    return lines


def _monte_carlo(measurement, mechanism, plain_seconds: float, repeat: int) -> Line:
    """``identify(..., monte_carlo=1000)`` against one plain identify."""
    name = f"Monte Carlo, {MONTE_CARLO_DRAWS} draws"
    seconds = median_time(
        lambda: hp.identify(measurement, mechanism, estimator=CLOSED, monte_carlo=MONTE_CARLO_DRAWS, seed=0),
        max(1, min(repeat, 3)),
    )
    print(f"{name} on the example: {seconds:.3f} s ({seconds / plain_seconds:.0f}x one identify)")
    return Line(
        name,
        f"{seconds:.3f} s",
        f"one identify {plain_seconds * 1e3:.2f} ms",
        f"{seconds / plain_seconds:.0f}x",
        "< 2 s",
        seconds < 2.0,
    )
