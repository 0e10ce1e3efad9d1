"""The CLI's wall time, CPU time and peak memory under ``/usr/bin/time -v`` (issue 20, the ML's memory).

    python benchmarks/time_ml_cli.py [--sizes 20000,100000] [--src DIR] [--trees DIR,DIR --skip ...]

For each size: the example's load cases replicated to that many (``bench_csv.write_cases_csv``,
as ``bench_plain.py`` makes its file), then, each in a fresh process and one after the other, the
plain pipeline (``benchmarks/plain_pipeline.py``), ``hardpoints identify`` with ``--estimator
closed-form``, with ``--pairwise`` and with the default (the maximum likelihood, joints solved
together). ``--src`` puts another source tree first on ``PYTHONPATH`` (to time an earlier commit
exported with ``git archive``). Prints wall and CPU (user + system) seconds and the maximum
resident set size, as ``/usr/bin/time -v`` reports them, and the wall and peak ratios to the plain
pipeline's of the same size.

``--trees A,B``: the hardpoints commands once per source tree (each first on ``PYTHONPATH``),
one after the other after the plain pipeline, to compare trees side by side in one run (e.g.
``--trees /work/main/src,src --skip pairwise,default`` for the closed form of two trees); the CPU
ratio is then printed too (on a loaded machine the wall time of one run says little).
"""

from __future__ import annotations

import argparse
import os
import re
import subprocess
import sys
import tempfile
from pathlib import Path

import bench_csv
from common import EXAMPLE

HERE = Path(__file__).resolve().parent


def _timed(command: list[str], env: dict[str, str]) -> tuple[float, float, float]:
    """(wall s, CPU s, peak MB) of ``command`` under ``/usr/bin/time -v``."""
    done = subprocess.run(["/usr/bin/time", "-v", *command], capture_output=True, text=True, env=env)
    if done.returncode:
        raise RuntimeError(f"{command} exited {done.returncode}: {done.stderr[-2000:]}")
    text = done.stderr

    def field(name: str) -> str:
        found = re.search(rf"{re.escape(name)}: (.+)", text)
        if found is None:
            raise RuntimeError(f"no {name!r} in the output of /usr/bin/time: {text[-2000:]}")
        return found.group(1).strip()

    parts = [float(p) for p in field("Elapsed (wall clock) time (h:mm:ss or m:ss)").split(":")]
    wall = sum(p * 60.0**k for k, p in enumerate(reversed(parts)))
    cpu = float(field("User time (seconds)")) + float(field("System time (seconds)"))
    return wall, cpu, float(field("Maximum resident set size (kbytes)")) / 1024


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", default="20000,100000", help="load cases, comma-separated")
    parser.add_argument("--src", help="a source tree to put first on PYTHONPATH")
    parser.add_argument("--skip", default="", help="commands to leave out, comma-separated names")
    parser.add_argument("--trees", default="", help="source trees to run each command with, comma-separated")
    args = parser.parse_args(argv)
    trees = [str(Path(t).resolve()) for t in args.trees.split(",") if t] or [""]
    env = dict(os.environ)
    if args.src:
        env["PYTHONPATH"] = os.pathsep.join([args.src, env.get("PYTHONPATH", "")])
    mechanism = str(EXAMPLE / "mechanism.toml")
    skip = set(filter(None, args.skip.split(",")))
    with tempfile.TemporaryDirectory() as tmp:
        for n_cases in (int(s) for s in args.sizes.split(",")):
            csv = Path(tmp) / "big.csv"
            bench_csv.write_cases_csv(csv, n_cases)
            hp = [sys.executable, "-m", "hardpoints", "identify", str(csv), "-m", mechanism, "-q", "-o"]
            commands = {
                "plain": [sys.executable, str(HERE / "plain_pipeline.py"), str(csv), mechanism, f"{tmp}/p"],
                "closed-form": [*hp, f"{tmp}/c.json", "--estimator", "closed-form"],
                "pairwise": [*hp, f"{tmp}/w.json", "--pairwise"],
                "default": [*hp, f"{tmp}/d.json"],
            }
            plain = None
            for name, command in commands.items():
                if name in skip:
                    continue
                for tree in trees if name != "plain" else [""]:
                    here = (
                        env
                        if not tree
                        else dict(env, PYTHONPATH=os.pathsep.join([tree, env.get("PYTHONPATH", "")]))
                    )
                    wall, cpu, peak = _timed(command, here)
                    plain = (wall, cpu, peak) if name == "plain" else plain
                    ratio = ""
                    if plain is not None:
                        ratio = f"  {wall / plain[0]:5.2f}x wall"
                        ratio += f" {cpu / plain[1]:5.2f}x CPU" if args.trees else ""
                        ratio += f" {peak / plain[2]:5.2f}x peak"
                    figures = f"wall {wall:7.2f} s  CPU {cpu:7.2f} s  peak {peak:6.0f} MB"
                    label = name if not tree else f"{name} [{tree}]"
                    print(f"{n_cases:>7,} cases  {label:<12} {figures}{ratio}", flush=True)


if __name__ == "__main__":
    main()
