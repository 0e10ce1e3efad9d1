"""Reading a result file (``read_result``): this tree's reader against an earlier revision's.

Two files are written once, by this tree: a long sweep of 100 000 load cases, 5 parts of 4 marks
and 7 joints, every per-load-case array inline in the JSON (``sidecar=False``), and the
7-joint, 9-load-case identification of the pseudo-McPherson example
(``tests/support/result_examples.py``). Each reader times ``read_result`` on both in a fresh
process of its own (median of several calls after a warm-up call, so the JSON Schema is loaded
and compiled once, as in any process that reads more than one file), the two processes taking
turns three times; the figure is the median over the turns. The earlier revision's ``src`` is
taken with ``git archive`` (``--before``, default ``main``). The aim: at most 1.1x the earlier
reader. A third figure is the first read in each process (the small file, after the imports):
it includes loading and compiling the JSON Schema, which later reads reuse.

    python benchmarks/bench_result.py [--before REV] [--repeat N] [--load-cases N]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

from common import ROOT, Line

LOAD_CASES = 100_000
TURNS = 3
AIM = 1.1

#: Run in each reader's process: the first read of the last file (the schema loaded and compiled),
#: then the median time of read_result on each file, as JSON.
TIMING = """
import json, sys, time
sys.path.insert(0, sys.argv[1])
from common import median_time
from hardpoints.io.result import read_result
repeat = int(sys.argv[2])
start = time.perf_counter()
read_result(sys.argv[-1])
figures = {"first": time.perf_counter() - start}
figures.update({path: median_time(lambda: read_result(path), repeat) for path in sys.argv[3:]})
print(json.dumps(figures))
"""


def write_files(folder: Path, n_load_cases: int) -> dict[str, Path]:
    """The two result files, written by this tree's writer."""
    sys.path.insert(0, str(ROOT / "tests" / "support"))
    from hardpoints.io.result import write_result_json

    import result_examples as examples

    files = {
        f"{n_load_cases:,} load cases, inline": folder / "long.json",
        "7 joints, 9 load cases": folder / "corner.json",
    }
    long, corner = files.values()
    write_result_json(examples.long_sweep(n_load_cases), long, sidecar=False)
    write_result_json(examples.identified(monte_carlo=True), corner)
    return files


def checkout(revision: str, folder: Path) -> Path:
    """The ``src`` folder of ``revision`` of this repository, extracted into ``folder``."""
    archive = subprocess.run(
        ["git", "-C", str(ROOT), "archive", revision, "src"], capture_output=True, check=True
    ).stdout
    subprocess.run(["tar", "-x", "-C", str(folder)], input=archive, check=True)
    return folder / "src"


def times(src: Path, files: list[Path], repeat: int) -> dict[str, float]:
    """Median seconds of ``read_result`` on each file, in a fresh process importing ``src``."""
    env = {**os.environ, "PYTHONPATH": str(src)}
    done = subprocess.run(
        [sys.executable, "-c", TIMING, str(Path(__file__).parent), str(repeat), *map(str, files)],
        capture_output=True,
        text=True,
        env=env,
        check=False,
    )
    if done.returncode != 0:
        raise RuntimeError(done.stderr)
    return json.loads(done.stdout)


def run(repeat: int, before: str = "main", n_load_cases: int = LOAD_CASES) -> list[Line]:
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        files = write_files(folder, n_load_cases)
        (folder / "before").mkdir()
        sources = {"before": checkout(before, folder / "before"), "now": ROOT / "src"}
        turns: dict[str, list[dict[str, float]]] = {"before": [], "now": []}
        for _ in range(TURNS):
            for side, src in sources.items():
                turns[side].append(times(src, list(files.values()), repeat))
    print(f"Result file: read_result, this tree against {before} (median of {repeat} calls, {TURNS} turns)")
    lines = []
    keys = {**{name: str(path) for name, path in files.items()}, "first read in a process, 7 joints": "first"}
    for name, key in keys.items():
        now, old = (sorted(t[key] for t in turns[side])[TURNS // 2] for side in ("now", "before"))
        print(f"  {name:<34} now {now * 1e3:9.2f} ms   {before} {old * 1e3:9.2f} ms   ratio {now / old:.2f}x")
        aimed = key != "first"  # the first read also loads and compiles the schema: no aim, a figure
        lines.append(
            Line(
                f"read_result, {name}",
                f"{now * 1e3:.2f} ms",
                f"{before}: {old * 1e3:.2f} ms",
                f"{now / old:.2f}x",
                f"<= {AIM}x" if aimed else "",
                now / old <= AIM if aimed else None,
            )
        )
    return lines


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--before", default="main", help="the git revision to compare with (default: main)")
    parser.add_argument("--repeat", type=int, default=5, help="timed calls per turn (median)")
    parser.add_argument("--load-cases", type=int, default=LOAD_CASES, help="load cases of the long file")
    args = parser.parse_args(argv)
    for line in run(args.repeat, args.before, args.load_cases):
        print(f"{line.name}: {line.figure}; {line.against}; {line.ratio}; aim {line.aim}: {line.met}")


if __name__ == "__main__":
    main()
