"""``hardpoints batch`` on local Dask processes against ``identify`` in a loop in this process.

    python benchmarks/bench_batch.py [--inputs 1000] [--workers 2] [--estimator maximum-likelihood]

Makes ``--inputs`` measurements of 9 load cases in a temporary folder: the example corner
(``hardpoints.testing.pseudo_mcpherson``, the construction of ``examples/pseudo_mcpherson``,
its scene moved per load case), each with 0.02 mm of noise of its own seed, as CSV, with one
shared mechanism file. Then, in the same run, on the same files, each with ``--estimator`` (default:
the package's, the maximum likelihood) named to it explicitly:

1. the in-process loop: for each input, read the CSV, identify (first-order uncertainty) and make
   the result's JSON (in memory): the work of one input, without Dask or files written; and the
   same loop split over ``--workers`` plain processes (a process pool, start-up included, the
   estimator passed to each): what the machine gives to that many processes at once, the floor
   for the batch;
2. ``hardpoints.batch.run_batch`` on ``--workers`` local processes (a fresh ``LocalCluster``,
   its start-up and shutdown included), writing every result, ``summary.csv`` and ``fleet.html``;
3. the same batch again, every input up to date (its rows read back from its result);
4. a ``LocalCluster`` of ``--workers`` processes started and stopped alone.

It prints the throughput of each (inputs per second) and the overhead per input of the batch
against the loop: ``(workers x batch wall time - loop time) / inputs``, the worker time each input
costs beyond its own work (0 for a perfect batch: every worker busy with nothing but the loop's
work), and the same against the plain processes (what Dask and the files add). Then the CPU time
(user + system) per input of the loop, of the plain processes (theirs and this process's) and of
the batch (this process's: the scheduler, receiving and writing; its workers', start-up included),
and the Dask path's overhead in CPU, ``(batch CPU - loop CPU) / inputs``: what other work on the
machine, which stretches the wall times, moves much less. Speed belongs here, not in the tests;
``tests/test_batch_benchmark.py`` runs it with ``--inputs 20`` to check that it runs and prints
the lines ``docs/batch.md`` shows.
"""

from __future__ import annotations

import argparse
import io
import logging
import os
import resource
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

import numpy as np  # noqa: E402
from common import machine  # noqa: E402

NOISE_MM = 0.02


def make_inputs(folder: Path, n: int) -> list[Path]:
    """``n`` noisy copies of the example corner, ``folder/carNNNN/marks.csv``; ``folder/mechanism.toml``."""
    from hardpoints.io.csv import measurement_csv_text
    from hardpoints.measurement import Measurement
    from hardpoints.testing import pseudo_mcpherson

    scene = pseudo_mcpherson(np.random.default_rng(2026), noise_mm=0.0, body_motion=True)
    exact = scene.measurement
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "mechanism.toml").write_text(scene.mechanism.to_toml(), encoding="utf-8")
    paths = []
    for k in range(n):
        rng = np.random.default_rng(k)
        noisy = Measurement(
            exact.points + rng.normal(0.0, NOISE_MM, exact.points.shape),
            exact.load_cases,
            exact.parts,
            exact.marks,
            reference=exact.reference,
        )
        car = folder / f"car{k:04d}"
        car.mkdir()
        (car / "marks.csv").write_text(measurement_csv_text(noisy), encoding="utf-8")
        paths.append(car / "marks.csv")
    return paths


def cpu_seconds(who: int) -> float:
    """User + system CPU seconds of ``resource.RUSAGE_SELF`` (every thread of this process) or
    ``RUSAGE_CHILDREN`` (the child processes ended and waited for)."""
    usage = resource.getrusage(who)
    return usage.ru_utime + usage.ru_stime


def in_process(paths: list[Path], mechanism_path: Path, estimator: str) -> tuple[float, float, set[str]]:
    """Wall and CPU seconds of read + identify + result JSON for every input, in a loop in this
    process, and the estimators the results' joints name."""
    import hardpoints as hp
    from hardpoints.io import result_json

    mechanism = hp.read_mechanism(mechanism_path)
    hp.identify(
        hp.read_measurement(paths[0]), mechanism, estimator=estimator
    )  # warm-up: imports and first calls
    used: set[str] = set()
    start, cpu = time.perf_counter(), cpu_seconds(resource.RUSAGE_SELF)
    for path in paths:
        result = hp.identify(hp.read_measurement(path), mechanism, estimator=estimator)
        result_json(result)(io.BytesIO())
        used.update(j.estimator for j in result.joints)
    return time.perf_counter() - start, cpu_seconds(resource.RUSAGE_SELF) - cpu, used


def _loop_share(paths: list[str], mechanism_path: str, estimator: str) -> tuple[int, set[str]]:
    """One process's share of the loop (a process pool's task): read, identify, JSON; the count of
    inputs and the estimators the results' joints name (the parent checks they are its loop's)."""
    import hardpoints as hp
    from hardpoints.io import result_json

    mechanism = hp.read_mechanism(mechanism_path)
    used: set[str] = set()
    for path in paths:
        result = hp.identify(hp.read_measurement(path), mechanism, estimator=estimator)
        result_json(result)(io.BytesIO())
        used.update(j.estimator for j in result.joints)
    return len(paths), used


def process_pool(
    paths: list[Path], mechanism_path: Path, workers: int, estimator: str
) -> tuple[float, float, set[str]]:
    """Wall seconds of the loop split over ``workers`` plain processes (no Dask, no files), start-up
    included: what this machine gives to that many processes working at once; the CPU seconds of
    the children (start-up, imports and work) and this process."""
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor

    shares = [[str(p) for p in paths[k::workers]] for k in range(workers)]
    start, cpu = time.perf_counter(), _cpu_all()
    with ProcessPoolExecutor(workers, mp_context=multiprocessing.get_context("spawn")) as pool:
        answers = list(pool.map(_loop_share, shares, [str(mechanism_path)] * workers, [estimator] * workers))
    seconds, cpu = time.perf_counter() - start, _cpu_all() - cpu
    assert sum(count for count, _ in answers) == len(paths)
    return seconds, cpu, set().union(*(used for _, used in answers))


def _cpu_all() -> float:
    return cpu_seconds(resource.RUSAGE_SELF) + cpu_seconds(resource.RUSAGE_CHILDREN)


def cluster_start_stop(workers: int) -> float:
    """Seconds to start a LocalCluster of ``workers`` single-threaded processes and stop it."""
    import distributed

    start = time.perf_counter()
    cluster = distributed.LocalCluster(
        n_workers=workers, threads_per_worker=1, processes=True, dashboard_address="127.0.0.1:0",
        silence_logs=logging.ERROR,
    )  # fmt: skip
    client = distributed.Client(cluster, set_as_default=False)
    client.close()
    cluster.close()
    return time.perf_counter() - start


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--inputs", type=int, default=1000, help="number of inputs (default 1000)")
    parser.add_argument("--workers", type=int, default=2, help="local worker processes (default 2)")
    from hardpoints.options import ESTIMATORS, IdentifyOptions

    parser.add_argument(
        "--estimator",
        choices=[e.replace("_", "-") for e in ESTIMATORS],
        default=IdentifyOptions().estimator.replace("_", "-"),
        help="the estimator of every path (default: the package's, %(default)s)",
    )
    args = parser.parse_args(argv)
    from hardpoints.batch import run_batch
    from hardpoints.io import read_result

    n, workers, estimator = args.inputs, args.workers, args.estimator.replace("-", "_")
    if n < 1 or workers < 1:
        parser.error("--inputs and --workers: at least 1")
    print(f"machine: {machine()}")
    with tempfile.TemporaryDirectory(prefix="hardpoints-bench-batch-") as tmp:
        folder = Path(tmp)
        start = time.perf_counter()
        paths = make_inputs(folder / "cars", n)
        made = time.perf_counter() - start
        print(
            f"{n} inputs of 9 load cases (the example corner, {NOISE_MM} mm noise, one seed each) written as "
            f"CSV in {made:.1f} s; {workers} local worker processes; estimator {args.estimator}"
        )
        print(f"load average before (1, 5, 15 min): {', '.join(f'{v:.2f}' for v in os.getloadavg())}")
        mechanism = folder / "cars" / "mechanism.toml"
        loop, loop_cpu, loop_used = in_process(paths, mechanism, estimator)
        pool, pool_cpu, pool_used = process_pool(paths, mechanism, workers, estimator)
        if pool_used != loop_used:  # the children must run what the loop ran (not a default of their own)
            raise SystemExit(f"the plain processes ran {sorted(pool_used)}, the loop {sorted(loop_used)}")
        pattern = str(folder / "cars" / "*" / "marks.csv")
        options = dict(mechanism=mechanism, output_dir=folder / "results", estimator=estimator)
        start = time.perf_counter()
        own, children = cpu_seconds(resource.RUSAGE_SELF), cpu_seconds(resource.RUSAGE_CHILDREN)
        summary = run_batch(pattern, workers=workers, **options)
        batch = time.perf_counter() - start
        own = cpu_seconds(resource.RUSAGE_SELF) - own  # the scheduler, receiving, writing every file
        children = cpu_seconds(resource.RUSAGE_CHILDREN) - children  # the workers (start-up included)
        if len(summary.done) != n:
            raise SystemExit(f"the batch identified {len(summary.done)} of {n} inputs: {summary.to_text()}")
        batch_used = {
            j.estimator for o in (summary.done[0], summary.done[-1]) for j in read_result(o.result).joints
        }
        if not batch_used <= loop_used:
            raise SystemExit(f"the batch ran {sorted(batch_used)}, the loop {sorted(loop_used)}")
        start = time.perf_counter()
        again = run_batch(pattern, workers=workers, **options)
        rerun = time.perf_counter() - start
        if len(again.up_to_date) != n:
            raise SystemExit(f"the rerun found {len(again.up_to_date)} of {n} inputs up to date")
        cluster = cluster_start_stop(workers)
    overhead = (workers * batch - loop) / n
    inside = sum(o.seconds for o in summary.done) / n
    print()
    print(f"{'':44}{'seconds':>9}{'inputs/s':>10}{'ms per input':>14}")
    rows = [
        ("in-process loop (read, identify, JSON)", loop),
        (f"the loop on {workers} plain processes", pool),
        (f"hardpoints batch, {workers} workers, all written", batch),
        ("rerun, every input up to date", rerun),
    ]
    for name, seconds in rows:
        print(f"{name:44}{seconds:9.2f}{n / seconds:10.1f}{seconds / n * 1e3:14.2f}")
    print(f"{f'local cluster of {workers} workers, start + stop':44}{cluster:9.2f}")
    print()
    print(
        f"batch throughput {n / batch:.1f} inputs/s against {n / loop:.1f} inputs/s in-process "
        f"({loop / batch:.2f}x on {workers} workers)"
    )
    print(f"overhead per input ({workers} x batch wall - loop) / inputs: {overhead * 1e3:.2f} ms")
    print(
        f"overhead per input against the plain processes ({workers} x (batch - their wall)) / inputs: "
        f"{workers * (batch - pool) / n * 1e3:.2f} ms"
    )
    print(
        f"time per input inside a worker's task (read, identify, JSON): {inside * 1e3:.2f} ms, "
        f"{inside / (loop / n):.2f}x the loop's"
    )
    print(
        f"CPU per input (user + system, every process of each): loop {loop_cpu / n * 1e3:.2f} ms, "
        f"plain processes {pool_cpu / n * 1e3:.2f} ms, batch {(own + children) / n * 1e3:.2f} ms "
        f"(the command's process {own / n * 1e3:.2f} ms, its workers {children / n * 1e3:.2f} ms)"
    )
    print(
        "overhead per input of the Dask path in CPU (batch CPU - loop CPU) / inputs: "
        f"{(own + children - loop_cpu) / n * 1e3:.2f} ms"
    )
    print(f"load average after (1, 5, 15 min): {', '.join(f'{v:.2f}' for v in os.getloadavg())}")


if __name__ == "__main__":  # the local cluster's worker processes import this file: nothing runs then
    main()
