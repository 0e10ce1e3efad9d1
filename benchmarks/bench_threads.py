"""``identify`` with BLAS on its default threads against BLAS on one thread, side by side, same process.

    python benchmarks/bench_threads.py [--quick] [--repeat N]

The pseudo-McPherson corner (7 joints, 5 parts, 0.02 mm noise; ``hardpoints.testing``) at 9 load
cases, and as a sweep of 2 000 and 100 000 load cases (its 9 positions again and again, each with
fresh noise; ``--quick``: 9 and 2 000), with the first-order uncertainty. The two settings take
turns, ``--repeat`` rounds each (fewer at 100 000), the first one switching every round: one thread
under ``threadpoolctl.threadpool_limits(1, user_api="blas")``, the default as BLAS set it up. Each
figure is the median of its rounds; the ratio is default / one thread (above 1: the threads cost
time), with its range over the rounds (each round's default against the same round's one thread).
The aim of issue 20: at most 1.10 at every size.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from common import CLOSED, Line, machine, print_table
from threadpoolctl import threadpool_info, threadpool_limits

import hardpoints as hp
from hardpoints.testing import pseudo_mcpherson

SIZES = (9, 2_000, 100_000)
QUICK_SIZES = (9, 2_000)
AIM = 1.10


def corner(n_cases: int) -> tuple[hp.Measurement, hp.Mechanism]:
    """The pseudo-McPherson corner at ``n_cases`` load cases (its 9 positions, fresh noise each time)."""
    scene = pseudo_mcpherson(np.random.default_rng(1), noise_mm=0.02)
    m = scene.measurement
    if n_cases == len(m.load_cases):
        return m, scene.mechanism
    reps = -(-n_cases // len(m.load_cases))
    rng = np.random.default_rng(2)
    points = np.concatenate([m.points + rng.normal(scale=0.02, size=m.points.shape) for _ in range(reps)])
    sweep = hp.Measurement(points[:n_cases], [str(k) for k in range(n_cases)], m.parts, m.marks)
    return sweep, scene.mechanism


def one_call(measurement: hp.Measurement, mechanism: hp.Mechanism, calls: int) -> float:
    """Wall time of one ``identify`` call (the median of ``calls``), s."""
    times = []
    for _ in range(calls):
        start = time.perf_counter()
        hp.identify(measurement, mechanism, estimator=CLOSED)
        times.append(time.perf_counter() - start)
    return float(np.median(times))


def blas_threads() -> str:
    return ", ".join(
        f"{i['internal_api']} {i['num_threads']} threads"
        for i in threadpool_info()
        if i["user_api"] == "blas"
    )


def run(repeat: int, quick: bool) -> list[Line]:
    sizes = QUICK_SIZES if quick else SIZES
    print(f"BLAS threads: identify, the pseudo-McPherson corner, with uncertainty; BLAS: {blas_threads()}")
    header = f"{'load cases':>10} {'rounds':>6} {'default ms':>11} {'1 thread ms':>12} {'ratio':>6}"
    header += f" {'range':>12}"
    print(header)
    print("-" * len(header))
    lines = []
    for n_cases in sizes:
        measurement, mechanism = corner(n_cases)
        calls = 20 if n_cases < 1000 else 1
        rounds = max(1, min(repeat, 3 if n_cases >= 100_000 else 5))
        hp.identify(measurement, mechanism, estimator=CLOSED)  # warm-up
        default, single = [], []
        for r in range(rounds):
            for one in (False, True) if r % 2 == 0 else (True, False):
                if one:
                    with threadpool_limits(1, user_api="blas"):
                        single.append(one_call(measurement, mechanism, calls))
                else:
                    default.append(one_call(measurement, mechanism, calls))
        ratios = [d / s for d, s in zip(default, single)]
        ratio = float(np.median(default) / np.median(single))
        print(
            f"{n_cases:>10,} {rounds:>6} {1e3 * np.median(default):11.1f} {1e3 * np.median(single):12.1f} "
            f"{ratio:6.2f} {min(ratios):5.2f}-{max(ratios):<5.2f}"
        )
        lines.append(
            Line(
                f"identify 7 joints x {n_cases:,} cases, BLAS default threads",
                f"{1e3 * np.median(default):.1f} ms",
                f"one thread {1e3 * np.median(single):.1f} ms",
                f"{ratio:.2f}x ({min(ratios):.2f}-{max(ratios):.2f})",
                f"<= {AIM:.2f}x",
                ratio <= AIM,
            )
        )
    print()
    return lines


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="9 and 2 000 load cases only")
    parser.add_argument("--repeat", type=int, default=5, help="rounds per setting (at most 5; 3 at 100 000)")
    args = parser.parse_args(argv)
    print(f"machine: {machine()}\n")
    print_table(run(args.repeat, args.quick))


if __name__ == "__main__":
    main()
