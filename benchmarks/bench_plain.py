"""``identify`` against the plain numpy pipeline a user would write (issue 20's anchor).

    python benchmarks/bench_plain.py [--repeat N] [--quick]

The anchor is ``benchmarks/plain_pipeline.py``: the paper's method without its Nelder-Mead
(batched SVD poses, linear least squares, the least-squares covariance), written here in about 90
lines. Measured side by side in one run:

1. in-process, the 7 joints x 9 load cases of ``examples/pseudo_mcpherson``: the plain pipeline
   (poses, joints and their covariance, from the points in memory) against ``hardpoints.identify``
   with the closed form (``--estimator closed-form``) and with the maximum likelihood (the
   default), both with their first-order uncertainty; median of ``--repeat`` calls, interleaved;
2. the command line at 100 000 load cases (``--quick``: 10 000; the example's 9 cases replicated
   under new labels, ``bench_csv.write_cases_csv``): read, identify, write the JSON, each in a
   fresh process (imports included), taking turns ``--repeat`` times (at most 3; the best kept):
   ``python benchmarks/plain_pipeline.py`` (``numpy.loadtxt`` and the above) against ``hardpoints
   identify`` with the closed form and with the default. Wall time and peak resident memory
   (``VmHWM``).

Issue 20's aims, as ratios to the plain pipeline: in-process at 9 load cases, the closed form at
most 1.0x and the default at most 3x; the CLI at 100 000 load cases, the closed form at most 1.0x
and the default at most 2x, peak memory at most 1.2x.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
import time
import tomllib
from pathlib import Path

import bench_csv
import numpy as np
import plain_pipeline
from common import CLOSED, EXAMPLE, Line, machine, print_table

import hardpoints as hp

HERE = Path(__file__).resolve().parent
SIZE, QUICK_SIZE = 100_000, 2_000
#: Issue 20's aims: (closed form, default) time over the plain pipeline's; the CLI's peak memory.
AIM_IN_PROCESS = (1.0, 3.0)
AIM_CLI = (1.0, 2.0)
AIM_MEMORY = 1.2

_CHILD = (
    bench_csv.PEAK
    + """
import sys
sys.argv = sys.argv[1:]
start = time.perf_counter()
code = 0
if sys.argv[0] == "plain":
    sys.path.insert(0, sys.argv[1])
    import plain_pipeline
    plain_pipeline.main(*sys.argv[2:5])
else:
    from hardpoints.cli import main
    try:
        main(sys.argv[1:])
    except SystemExit as exit_:
        code = exit_.code or 0
print(time.perf_counter() - start, peak_kb() / 1024, code, file=sys.stderr)
"""
)


def _in_process(repeat: int) -> list[Line]:
    measurement = hp.read_measurement(EXAMPLE / "marks.csv")
    mechanism = hp.read_mechanism(EXAMPLE / "mechanism.toml")
    with open(EXAMPLE / "mechanism.toml", "rb") as stream:
        joints = tomllib.load(stream)["joints"]
    points, parts = measurement.points, list(measurement.parts)
    calls = {
        "plain pipeline": lambda: plain_pipeline.identify(points, parts, joints),
        "identify, closed form": lambda: hp.identify(measurement, mechanism, estimator=CLOSED),
        "identify, default (ML)": lambda: hp.identify(measurement, mechanism),
    }
    times: dict[str, list[float]] = {name: [] for name in calls}
    for k in range(max(1, repeat) + 1):  # interleaved, after one warm-up round
        for name, call in calls.items():
            start = time.perf_counter()
            call()
            if k:
                times[name].append(time.perf_counter() - start)
    median = {name: float(np.median(t)) for name, t in times.items()}
    plain = median["plain pipeline"]
    n = f"{len(mechanism.joints)} joints x {len(measurement.load_cases)} cases"
    print(f"in-process, {n} (examples/pseudo_mcpherson), with uncertainty, median of {repeat}, interleaved:")
    for name, seconds in median.items():
        print(f"  {name:<24} {seconds * 1e3:9.3f} ms  {seconds / plain:6.2f}x the plain pipeline")
    return [
        Line(
            f"{name} ({n}, with uncertainty)",
            f"{median[name] * 1e3:.2f} ms",
            f"plain pipeline {plain * 1e3:.2f} ms",
            f"{median[name] / plain:.2f}x",
            f"<= {aim:.1f}x",
            median[name] / plain <= aim,
        )
        for name, aim in zip(list(calls)[1:], AIM_IN_PROCESS, strict=True)
    ]


def _cli(repeat: int, n_cases: int) -> list[Line]:
    mechanism = str(EXAMPLE / "mechanism.toml")
    with tempfile.TemporaryDirectory() as tmp:
        csv = Path(tmp) / "big.csv"
        bench_csv.write_cases_csv(csv, n_cases)
        commands = {
            "plain pipeline": ["plain", str(HERE), str(csv), mechanism, str(Path(tmp) / "plain.json")],
            "hardpoints, closed form": ["hp", "identify", str(csv), "-m", mechanism, "-o",
                                        str(Path(tmp) / "closed.json"), "-q", "--estimator", "closed-form"],
            "hardpoints, default (ML)": ["hp", "identify", str(csv), "-m", mechanism, "-o",
                                         str(Path(tmp) / "ml.json"), "-q"],
        }  # fmt: skip
        best: dict[str, tuple[float, float]] = {}
        for _ in range(max(1, min(repeat, 3))):
            for name, arguments in commands.items():
                done = subprocess.run(
                    [sys.executable, "-c", _CHILD, *arguments], capture_output=True, text=True
                )
                last = (done.stderr.strip().splitlines() or ["no output"])[-1]
                try:
                    seconds, peak, code = (float(v) for v in last.split())
                except ValueError:
                    raise RuntimeError(f"{name} failed: {last}") from None
                if done.returncode or code:
                    raise RuntimeError(f"{name} exited {done.returncode or int(code)}: {last}")
                old = best.get(name, (np.inf, 0.0))
                best[name] = (min(old[0], seconds), max(old[1], peak))
        size_mb = csv.stat().st_size / 1e6
    plain_s, plain_mb = best["plain pipeline"]
    print(
        f"the CLI at {n_cases:,} load cases ({size_mb:.1f} MB of CSV): read, identify with uncertainty, "
        f"write the JSON; fresh processes, imports included, best of {max(1, min(repeat, 3))}:"
    )
    for name, (seconds, peak) in best.items():
        print(
            f"  {name:<26} {seconds:8.2f} s {seconds / plain_s:6.2f}x  peak {peak:6.0f} MB "
            f"{peak / plain_mb:5.2f}x"
        )
    lines = []
    for name, aim in zip(list(commands)[1:], AIM_CLI, strict=True):
        seconds, peak = best[name]
        lines.append(
            Line(
                f"CLI {name}, {n_cases:,} cases",
                f"{seconds:.2f} s, {peak:.0f} MB",
                f"plain pipeline {plain_s:.2f} s, {plain_mb:.0f} MB",
                f"{seconds / plain_s:.2f}x, {peak / plain_mb:.2f}x",
                f"<= {aim:.1f}x, <= {AIM_MEMORY}x",
                seconds / plain_s <= aim and peak / plain_mb <= AIM_MEMORY,
            )
        )
    return lines


def run(repeat: int, quick: bool) -> list[Line]:
    lines = _in_process(repeat)
    print()
    lines += _cli(repeat, QUICK_SIZE if quick else SIZE)
    print()
    return lines


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=50, help="timed calls per in-process figure (median)")
    parser.add_argument("--quick", action="store_true", help=f"the CLI at {QUICK_SIZE:,} load cases")
    args = parser.parse_args(argv)
    print(f"machine: {machine()}")
    print()
    print_table(run(args.repeat, args.quick))


if __name__ == "__main__":
    main()
