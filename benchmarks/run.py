"""Benchmarks of hardpoints: every figure measured in the same run as what it is compared with.

    python benchmarks/run.py [--repeat N] [--quick]

1. Pose fitting, batched over parts and load cases (``hardpoints.kinematics.fit_poses``),
   against a loop of ``scipy.spatial.transform.Rotation.align_vectors`` on the same data.
2. ``identify`` on the 7 joints x 9 load cases of the pseudo-McPherson example, in-process,
   and the Monte Carlo uncertainty with 1 000 draws.
3. The default sphere-on-line solver against the paper's Nelder-Mead, on the tie-rod inner
   joint and the strut of the same corner, noise-free and with 0.02 mm noise: time and error.
4. Scaling: one spherical and one sphere-on-line joint from 10 to 100 000 load cases: time and
   peak memory (``--quick``: to 10 000).
5. The command line's cold start against ``python -c "import numpy"``.
6. Reading IGES files with chains of 100 to 10 000 transformation matrices (124): time per
   matrix, which must not grow with the chain (linear reading).
7. Reading a measurement CSV of 1 000 and 100 000 load cases (1.5 and 146 MB; ``--quick``: 1 000
   and 10 000): time and peak memory of the reader against ``numpy.loadtxt`` of the coordinates
   (the anchor), of all six columns, and the bare stdlib csv loop, each in a fresh process.
8. The elastokinematic fit (``hardpoints.fit``) of the pseudo-McPherson's 9 load cases, 25
   parameters, against one ``sim.solve`` of the same cases.
9. ``identify`` with the maximum-likelihood estimator against the closed form, side by side, on
   the pseudo-McPherson corner at 9, 100 and 2000 load cases, with and without the uncertainty.
10. ``identify`` on the pseudo-McPherson corner at 9, 2 000 and 100 000 load cases (``--quick``: 9
    and 2 000) with BLAS on its default threads against BLAS on one thread, side by side.
11. ``identify`` (closed form and default) against the plain numpy pipeline a user would write
    (``plain_pipeline.py``: SVD poses, linear least squares), at 9 load cases in-process and through
    the command line at 100 000 (``--quick``: 2 000): issue 20's anchor.

It ends with one table of every figure, what it was measured against, the ratio and the aim.
Every ``identify`` of 2, 4, 5 and 10 is the closed form's (``common.CLOSED``, named since the maximum
likelihood became the default): 9 measures the default beside it.
"""

from __future__ import annotations

import argparse
import datetime
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

import bench_cli  # noqa: E402
import bench_csv  # noqa: E402
import bench_fit  # noqa: E402
import bench_identify  # noqa: E402
import bench_iges  # noqa: E402
import bench_likelihood  # noqa: E402
import bench_plain  # noqa: E402
import bench_poses  # noqa: E402
import bench_scaling  # noqa: E402
import bench_solvers  # noqa: E402
import bench_threads  # noqa: E402
from common import Line, machine, print_table  # noqa: E402

BENCHMARKS = (
    bench_poses, bench_identify, bench_solvers, bench_scaling, bench_cli, bench_iges, bench_csv, bench_fit,
    bench_likelihood, bench_threads, bench_plain,
)  # fmt: skip


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--repeat", type=int, default=50, help="timed calls per figure (median); fewer for slow ones"
    )
    parser.add_argument(
        "--quick", action="store_true", help="a fast run (scaling to 10 000 load cases, fewer solver repeats)"
    )
    args = parser.parse_args(argv)
    start = time.perf_counter()
    print(f"machine: {machine()}")
    print(
        f"run: {datetime.datetime.now(datetime.UTC):%Y-%m-%d %H:%M} UTC, --repeat {args.repeat}"
        f"{' --quick' if args.quick else ''}"
    )
    print()
    lines, failed = [], []
    for benchmark in BENCHMARKS:
        try:
            lines.extend(benchmark.run(args.repeat, args.quick))
        except Exception as error:  # noqa: BLE001 - one broken benchmark must not hide the others
            name = benchmark.__name__.removeprefix("bench_")
            failed.append(name)
            print(f"benchmark {name} failed: {type(error).__name__}: {error}", file=sys.stderr)
            lines.append(Line(name, f"FAILED ({type(error).__name__})", "", "", "", False))
            print()
    print_table(lines)
    print()
    print(f"all benchmarks: {time.perf_counter() - start:.1f} s")
    if failed:
        raise SystemExit(f"benchmarks failed: {', '.join(failed)}")


if __name__ == "__main__":
    main()
