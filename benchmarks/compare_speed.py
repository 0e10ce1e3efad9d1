"""Two source trees' ``identify`` timed side by side in one run: how much a change sped it up.

    python benchmarks/compare_speed.py BEFORE_SRC AFTER_SRC [--sizes 9,1000] [--rounds 7]

For each tree a child process with its ``src`` first on ``PYTHONPATH`` reads the data once (9: the
example itself; more: its load cases replicated, ``bench_csv.write_cases_csv``) and warms up; then
the rounds take turns, tree after tree: in each, every size's ``hardpoints.identify`` with the
default (the ideal joints solved together, with uncertainty) and, at 9 load cases, the plain numpy
pipeline of issue 20 (``plain_pipeline.identify``), each timed in CPU seconds (``time.process_time``:
less moved by the other processes of a loaded machine than the wall time, printed beside it).
Printed: each tree's median per call, the AFTER over BEFORE ratio, and at 9 load cases each tree's
ratio to the plain pipeline timed in its own process (issue 20's aim: at most 3x).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

import bench_csv
import numpy as np
from common import EXAMPLE

HERE = Path(__file__).resolve().parent
#: Issue 20's aim for the default identify at 9 load cases, as a ratio to the plain pipeline.
AIM_PLAIN = 3.0

_CHILD = """
import json, sys, time, tomllib
sys.path.insert(0, sys.argv[1])
import plain_pipeline
import hardpoints as hp
mechanism = hp.read_mechanism(sys.argv[2])
with open(sys.argv[2], "rb") as stream:
    joints = tomllib.load(stream)["joints"]
data = {}
for item in sys.argv[3:]:
    size, path = item.split("=", 1)
    data[size] = hp.read_measurement(path)
calls = {size: (lambda m=m: hp.identify(m, mechanism)) for size, m in data.items()}
if "9" in data:
    m = data["9"]
    calls["plain"] = lambda: plain_pipeline.identify(m.points, list(m.parts), joints)
for call in calls.values():
    call()
print(json.dumps({"ready": hp.__file__}), flush=True)
for line in sys.stdin:
    name, calls_per_round = line.split()
    cpu, wall = time.process_time(), time.perf_counter()
    for _ in range(int(calls_per_round)):
        calls[name]()
    n = int(calls_per_round)
    print(json.dumps([(time.process_time() - cpu) / n, (time.perf_counter() - wall) / n]), flush=True)
"""


def _child(src: str, data: dict[str, Path]) -> subprocess.Popen:
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([src, os.environ.get("PYTHONPATH", "")]))
    items = [f"{size}={path}" for size, path in data.items()]
    command = [sys.executable, "-c", _CHILD, str(HERE), str(EXAMPLE / "mechanism.toml"), *items]
    child = subprocess.Popen(command, stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True, env=env)
    assert child.stdout is not None
    ready = json.loads(child.stdout.readline() or "{}")
    if "ready" not in ready:
        raise RuntimeError(f"the child of {src} did not start")
    if not ready["ready"].startswith(str(Path(src).resolve())):
        raise RuntimeError(f"the child of {src} imported {ready['ready']}")
    return child


def _timed(child: subprocess.Popen, name: str, calls: int) -> tuple[float, float]:
    assert child.stdin is not None and child.stdout is not None
    child.stdin.write(f"{name} {calls}\n")
    child.stdin.flush()
    cpu, wall = json.loads(child.stdout.readline())
    return float(cpu), float(wall)


def _calls(n_cases: int) -> int:
    """Calls per round: about as many load cases in all as 20 calls at 9."""
    return max(1, 180 // n_cases)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("before")
    parser.add_argument("after")
    parser.add_argument("--sizes", default="9,1000")
    parser.add_argument("--rounds", type=int, default=7)
    args = parser.parse_args(argv)
    sizes = [int(s) for s in args.sizes.split(",")]
    with tempfile.TemporaryDirectory() as tmp:
        data = {}
        for n_cases in sizes:
            data[str(n_cases)] = EXAMPLE / "marks.csv" if n_cases == 9 else Path(tmp) / f"{n_cases}.csv"
            if n_cases != 9:
                bench_csv.write_cases_csv(data[str(n_cases)], n_cases)
        trees = {"before": args.before, "after": args.after}
        children = {tree: _child(src, data) for tree, src in trees.items()}
        names = [str(n) for n in sizes] + (["plain"] if 9 in sizes else [])
        times: dict[tuple[str, str], list[tuple[float, float]]] = {}
        for _ in range(args.rounds):
            for name in names:
                calls = _calls(9 if name == "plain" else int(name))
                for tree, child in children.items():
                    times.setdefault((tree, name), []).append(_timed(child, name, calls))
        for child in children.values():
            assert child.stdin is not None
            child.stdin.close()
            child.wait()
    median = {key: np.median(np.array(value), axis=0) for key, value in times.items()}
    print(
        f"median of {args.rounds} interleaved rounds, CPU (wall) per call; "
        f"before {args.before}, after {args.after}"
    )
    for name in names:
        label = "plain pipeline, 9 cases" if name == "plain" else f"identify, {int(name):,} cases"
        (b_cpu, b_wall), (a_cpu, a_wall) = median[("before", name)], median[("after", name)]
        print(
            f"  {label:<26} before {b_cpu * 1e3:9.2f} ms ({b_wall * 1e3:9.2f})  after {a_cpu * 1e3:9.2f} ms "
            f"({a_wall * 1e3:9.2f})  after/before {a_cpu / b_cpu:5.2f} ({a_wall / b_wall:5.2f})"
        )
    if 9 in sizes:
        for tree in trees:
            cpu, wall = median[(tree, "9")] / median[(tree, "plain")]
            print(
                f"  {tree:<6} identify at 9 cases / plain pipeline: {cpu:5.2f}x CPU ({wall:5.2f}x wall), "
                f"aim <= {AIM_PLAIN:.0f}x"
            )


if __name__ == "__main__":
    main()
