"""Reading a measurement CSV: hardpoints' reader against ``numpy.loadtxt``, same file, same run.

    python benchmarks/bench_csv.py [--quick] [--sizes N,N,...] [--repeat N] [--cli] [--against SRC]

The files replicate the load cases of ``examples/pseudo_mcpherson/marks.csv`` (5 parts x 4 marks,
about 73 bytes a row) under new load-case labels: 1 000 load cases (1.5 MB) and 100 000 (146 MB;
``--quick``: 10 000; ``--sizes``: the numbers given, 9 being the example itself). Every figure is
measured in a fresh Python process, the readers taking turns ``--repeat`` times (the best time, the
largest peak are kept): time is the wall time of the read alone, imports excluded (and its CPU
time, user + system of the process over the same span, the least of the rounds, which the other
processes of a loaded machine disturb less: the summary gives its ratio too); memory is the peak
resident memory of the whole process (``VmHWM`` of ``/proc/self/status``, which starts afresh at
``exec``; Linux keeps ``ru_maxrss`` across it, so a child of a large parent would report the
parent's size; elsewhere ``ru_maxrss``), and the same less the resident memory after the imports.

The anchor is what a user would write to read the file's coordinates with numpy:
``numpy.loadtxt(path, delimiter=",", skiprows=1, usecols=(3, 4, 5))`` (its C parser, float64).
Beside it, ``numpy.loadtxt`` of all six columns into a structured array (labels as ``U24``), and a
bare ``for row in csv.reader(f): pass``, the floor of any reader built on the stdlib.

``--cli`` also runs ``hardpoints identify`` on the largest file (in-process ``main``, in a
child) and prints its peak memory. ``--against SRC`` (another tree's ``src``, e.g. main's) also
runs that tree's reader in the same rounds, printed below the table of each size with its ratios
to this tree's and whether the two read the same points, to the bit.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from common import EXAMPLE, Line, machine, print_table

SIZES = (1_000, 100_000)  # load cases
QUICK_SIZES = (1_000, 10_000)
#: The aims of issue 20 against numpy.loadtxt of the coordinates: time and peak memory.
AIM_TIME = 1.2
AIM_MEMORY = 1.5
ANCHOR = "numpy.loadtxt"
#: The name of ``--against``'s reader: the hardpoints of another tree.
AGAINST = "hardpoints of --against"

PEAK = """
import resource, time
def cpu_s():
    return time.process_time()
def peak_kb():
    try:
        with open("/proc/self/status") as status:
            for line in status:
                if line.startswith("VmHWM:"):
                    return int(line.split()[1])
    except OSError:
        pass
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
"""
PRELUDE = (
    PEAK
    + """
import json, sys, time
path = sys.argv[1]
"""
)
CHILDREN = {
    "hardpoints": """
from hardpoints.io.csv import read_measurement_csv
imports = peak_kb()
start, cpu = time.perf_counter(), cpu_s()
m = read_measurement_csv(path)
seconds, cpu = time.perf_counter() - start, cpu_s() - cpu
shape = list(m.points.shape)
points = m.points
""",
    "numpy.loadtxt": """
import numpy as np
imports = peak_kb()
start, cpu = time.perf_counter(), cpu_s()
xyz = np.loadtxt(path, delimiter=",", skiprows=1, usecols=(3, 4, 5))
seconds, cpu = time.perf_counter() - start, cpu_s() - cpu
shape = list(xyz.shape)
""",
    "numpy.loadtxt, 6 columns": """
import numpy as np
imports = peak_kb()
start, cpu = time.perf_counter(), cpu_s()
dtype = [("load_case", "U24"), ("part", "U24"), ("mark", "U24"), ("x", "f8"), ("y", "f8"), ("z", "f8")]
table = np.loadtxt(path, delimiter=",", skiprows=1, dtype=dtype)
seconds, cpu = time.perf_counter() - start, cpu_s() - cpu
shape = list(table.shape)
""",
    "csv loop": """
import csv
imports = peak_kb()
start, cpu = time.perf_counter(), cpu_s()
with open(path, newline="") as f:
    for row in csv.reader(f):
        pass
seconds, cpu = time.perf_counter() - start, cpu_s() - cpu
shape = []
""",
}
EPILOGUE = """
peak = peak_kb()
figures = {"seconds": seconds, "cpu": cpu, "peak_mb": peak / 1024, "imports_mb": imports / 1024}
print(json.dumps({**figures, "shape": shape}))
if len(sys.argv) > 2:  # where to save the points, after the figures
    import numpy as np
    np.save(sys.argv[2], points)
"""
CLI_CHILD = (
    PEAK
    + """
import sys
from hardpoints.cli import main
code = 0
try:
    main(sys.argv[1:])
except SystemExit as exit_:
    code = exit_.code
peak = peak_kb() / 1024
print(f"peak {peak:.0f} MB, exit {code}", file=sys.stderr)
"""
)


def write_cases_csv(path: Path, n_cases: int) -> int:
    """Replicate the example's load cases to ``n_cases`` (new labels ``0, 1, ...``); the rows written."""
    header, *rows = (EXAMPLE / "marks.csv").read_text().splitlines()
    cases: dict[str, list[str]] = {}
    for row in rows:
        case, rest = row.split(",", 1)
        cases.setdefault(case, []).append(rest)
    blocks = list(cases.values())
    n_rows = 0
    with open(path, "w", newline="\n") as out:
        out.write(header + "\n")
        for first in range(0, n_cases, 50):
            chunk = []
            for case in range(first, min(first + 50, n_cases)):
                rests = blocks[case % len(blocks)]
                chunk.extend(f"{case},{rest}\n" for rest in rests)
                n_rows += len(rests)
            out.write("".join(chunk))
    return n_rows


def write_big_csv(path: Path, megabytes: float) -> tuple[int, int]:
    """Replicate the example's load cases (new labels ``0, 1, ...``) up to ``megabytes`` MB (1e6 bytes).

    Returns the number of load cases and of rows written.
    """
    header, *rows = (EXAMPLE / "marks.csv").read_text().splitlines()
    cases: dict[str, list[str]] = {}
    for row in rows:
        case, rest = row.split(",", 1)
        cases.setdefault(case, []).append(rest)
    blocks = list(cases.values())
    target, size, n_cases, n_rows = int(megabytes * 1e6), 0, 0, 0
    with open(path, "w", newline="\n") as out:
        out.write(header + "\n")
        while size < target:
            chunk = []
            for _ in range(50):
                rests = blocks[n_cases % len(blocks)]
                chunk.extend(f"{n_cases},{rest}\n" for rest in rests)
                n_cases += 1
                n_rows += len(rests)
            text = "".join(chunk)
            out.write(text)
            size += len(text)
    return n_cases, n_rows


def measure(name: str, path: Path, src: str | None = None, save: Path | None = None) -> dict:
    """Run one reader in a fresh process; its time (s), peak RSS and RSS after imports (MB).

    ``src``: the tree whose ``hardpoints`` it imports (first on ``PYTHONPATH``); ``save``: where the
    hardpoints reader saves its points (``.npy``).
    """
    code = PRELUDE + CHILDREN[name] + EPILOGUE
    env = None
    if src is not None:
        env = {**os.environ, "PYTHONPATH": os.pathsep.join([src, os.environ.get("PYTHONPATH", "")])}
    argv = [sys.executable, "-c", code, str(path), *([str(save)] if save else [])]
    done = subprocess.run(argv, capture_output=True, text=True, env=env)
    if done.returncode != 0:
        last = (done.stderr.strip().splitlines() or ["no message"])[-1]
        raise RuntimeError(f"{name} on {path.name} exited {done.returncode}: {last}")
    return json.loads(done.stdout.strip().splitlines()[-1])


def cli_peak(path: Path, out: Path) -> str:
    """``hardpoints identify`` on ``path`` in a fresh process: its peak memory and exit status."""
    mechanism = EXAMPLE / "mechanism.toml"
    start = time.perf_counter()
    done = subprocess.run(
        [sys.executable, "-c", CLI_CHILD, "identify", str(path), "-m", str(mechanism), "-o", str(out), "-q"],
        capture_output=True,
        text=True,
    )
    seconds = time.perf_counter() - start
    last = (done.stderr.strip().splitlines() or ["no message"])[-1]
    return f"{last}, {seconds:.1f} s"


def same_points(a: Path, b: Path) -> bool:
    """Whether the two saved points arrays have the same shape and the same bits."""
    import numpy as np

    x, y = np.load(a), np.load(b)
    return x.shape == y.shape and np.array_equal(x.view(np.uint64), y.view(np.uint64))


def against_line(against: str, theirs: dict, ours: dict, anchor: dict, same: bool) -> str:
    """The line of ``--against``'s reader: its figures, its ratios to the anchor's, this tree's to its."""

    def ratios(a: dict, b: dict) -> str:
        return (
            f"time {a['seconds'] / b['seconds']:.2f}x, CPU {a['cpu'] / b['cpu']:.2f}x, "
            f"peak memory {a['peak_mb'] / b['peak_mb']:.2f}x"
        )

    return (
        f"{'':>7} {'':>10} {AGAINST} ({against}): {theirs['seconds']:.3f} s, CPU {theirs['cpu']:.3f} s, "
        f"peak {theirs['peak_mb']:.0f} MB; it / {ANCHOR}: {ratios(theirs, anchor)}; this tree / it: "
        f"{ratios(ours, theirs)}; the same points, to the bit: {'yes' if same else 'NO'}"
    )


def run(
    repeat: int,
    quick: bool,
    cli: bool = False,
    against: str | None = None,
    sizes: tuple[int, ...] | None = None,
) -> list[Line]:
    sizes = sizes or (QUICK_SIZES if quick else SIZES)
    names = list(CHILDREN) + ([AGAINST] if against else [])
    rounds = max(1, min(repeat, 3))
    print(
        f"csv: read_measurement_csv against numpy.loadtxt on the same file; fresh processes, {rounds} rounds "
        "in turn (best time, largest peak)"
    )
    print("     (peak: resident memory of the whole process (VmHWM); 'over imports': less that after them)")
    header = f"{'size':>7} {'rows':>10} {'reader':<25} {'time s':>8} {'MB/s':>7} {'peak MB':>8}"
    header += f" {'over imports':>13}"
    print(header)
    print("-" * len(header))
    lines = []
    with tempfile.TemporaryDirectory() as tmp:
        for n_cases in sizes:
            path = Path(tmp) / f"marks_{n_cases}.csv"
            n_rows = write_cases_csv(path, n_cases)
            size_mb = path.stat().st_size / 1e6
            digits = 1 if size_mb >= 0.1 else 3  # the example itself: 0.012M
            runs: dict[str, list[dict]] = {name: [] for name in names}
            saved = {"hardpoints": Path(tmp) / "ours.npy", AGAINST: Path(tmp) / "against.npy"}
            for _ in range(rounds):
                for name in names:
                    if name == AGAINST:
                        runs[name].append(measure("hardpoints", path, against, saved[AGAINST]))
                    else:
                        runs[name].append(measure(name, path, save=saved.get(name) if against else None))
            figures = {}
            for name in names:
                best = min(runs[name], key=lambda r: r["seconds"])
                figures[name] = {
                    "seconds": best["seconds"],
                    "cpu": min(r["cpu"] for r in runs[name]),
                    "peak_mb": max(r["peak_mb"] for r in runs[name]),
                    "over_mb": max(r["peak_mb"] - r["imports_mb"] for r in runs[name]),
                    "spread": max(r["seconds"] for r in runs[name]) / best["seconds"],
                }
                f = figures[name]
                if name == AGAINST:
                    continue
                print(
                    f"{size_mb:6.{digits}f}M {n_rows:>10,} {name:<25} {f['seconds']:8.3f} "
                    f"{size_mb / f['seconds']:7.0f} {f['peak_mb']:8.0f} {f['over_mb']:13.0f}"
                )
            ours, anchor = figures["hardpoints"], figures[ANCHOR]
            time_ratio = ours["seconds"] / anchor["seconds"]
            memory_ratio = ours["peak_mb"] / anchor["peak_mb"]
            cpu_ratio = ours["cpu"] / anchor["cpu"]
            spread = max(f["spread"] for f in figures.values())
            print(
                f"{'':>7} {n_cases:>10,} load cases; hardpoints / {ANCHOR}: time {time_ratio:.2f}x, "
                f"peak memory {memory_ratio:.2f}x (slowest round / best, any reader: {spread:.2f}x); "
                f"CPU time {ours['cpu']:.3f} s / {anchor['cpu']:.3f} s = {cpu_ratio:.2f}x"
            )
            if against:
                same = same_points(saved["hardpoints"], saved[AGAINST])
                print(against_line(against, figures[AGAINST], ours, anchor, same))
            lines.append(
                Line(
                    f"read CSV {n_cases:,} load cases ({size_mb:.{digits}f} MB)",
                    f"{ours['seconds']:.3f} s, {ours['peak_mb']:.0f} MB",
                    f"{ANCHOR} {anchor['seconds']:.3f} s, {anchor['peak_mb']:.0f} MB",
                    f"{time_ratio:.2f}x, {memory_ratio:.2f}x (CPU {cpu_ratio:.2f}x)",
                    f"<= {AIM_TIME}x time, <= {AIM_MEMORY}x memory",
                    time_ratio <= AIM_TIME and memory_ratio <= AIM_MEMORY,
                )
            )
        if cli:
            print(f"hardpoints identify on {path.name}: {cli_peak(path, Path(tmp) / 'out.json')}")
    print()
    return lines


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="1 000 and 10 000 load cases only")
    parser.add_argument(
        "--sizes", metavar="N,N,...", help="these numbers of load cases instead (9: the example itself)"
    )
    parser.add_argument("--repeat", type=int, default=3, help="rounds of every reader, in turn (at most 3)")
    parser.add_argument("--cli", action="store_true", help="also the peak memory of hardpoints identify")
    parser.add_argument("--against", metavar="SRC", help="also the reader of the tree whose src is SRC")
    args = parser.parse_args(argv)
    print(f"machine: {machine()}\n")
    sizes = tuple(int(n) for n in args.sizes.split(",")) if args.sizes else None
    print_table(run(args.repeat, args.quick, cli=args.cli, against=args.against, sizes=sizes))


if __name__ == "__main__":
    main()
