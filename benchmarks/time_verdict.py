"""CPU time of ``identify`` on the README example in two source trees, side by side (issue 18: the
profile verdict's cost).

    python benchmarks/time_verdict.py BEFORE_SRC AFTER_SRC [--rounds 5] [--repeat 3] [--paper]

Each round runs, in turn, a fresh process of each tree (its ``src`` first on ``PYTHONPATH``) that
identifies ``examples/pseudo_mcpherson`` (7 joints, 9 load cases; with ``--paper`` the built-in
``mcpherson`` model in the paper's 9 load cases, seed 3, whose rack joint the profile judges) once
to warm up, then ``--repeat``
times, with the default (the ideal joints solved together) and ``together=False``: its CPU seconds
per identify (``time.process_time``, the median over the repeats). Printed per round and mode the
two trees' seconds and their ratio, then the medians over the rounds, and each tree's verdicts
(``determined`` per joint) so that a change of verdict shows beside its cost.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys

import numpy as np
from common import EXAMPLE

_CHILD = """
import json, sys, time
import numpy as np
import hardpoints as hp
if sys.argv[1] == "paper":
    from hardpoints import io, sim
    simulation = sim.simulate(io.read_model("mcpherson"), fz=[1000, 4000, 7000], rack=[-40, 0, 40],
                              noise_mm=0.025, seed=3)
    measurement, mechanism = simulation.measurement, simulation.mechanism
else:
    measurement = hp.read_measurement(sys.argv[1])
    mechanism = hp.read_mechanism(sys.argv[2])
repeat = int(sys.argv[3])
out = {}
for mode, options in (("together", {}), ("pairwise", {"together": False})):
    hp.identify(measurement, mechanism, **options)
    seconds = []
    for _ in range(repeat):
        clock = time.process_time()
        result = hp.identify(measurement, mechanism, **options)
        seconds.append(time.process_time() - clock)
    out[mode] = {"seconds": float(np.median(seconds)),
                 "determined": {j.name: bool(j.well_determined) for j in result.joints}}
print(json.dumps(out))
"""


def _run(src: str, repeat: int, paper: bool) -> dict:
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([src, os.environ.get("PYTHONPATH", "")]))
    data = ("paper", "-") if paper else (str(EXAMPLE / "marks.csv"), str(EXAMPLE / "mechanism.toml"))
    command = [sys.executable, "-c", _CHILD, *data, str(repeat)]
    done = subprocess.run(command, capture_output=True, text=True, env=env)
    if done.returncode:
        raise RuntimeError(f"identify in {src} failed: {done.stderr[-2000:]}")
    return json.loads(done.stdout.strip().splitlines()[-1])


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("before")
    parser.add_argument("after")
    parser.add_argument("--rounds", type=int, default=5)
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument(
        "--paper",
        action="store_true",
        help="hardpoints simulate mcpherson --fz 1000,4000,7000 --rack=-40,0,40 --noise-mm 0.025 --seed 3 "
        "instead (7 joints, 9 load cases; its rack joint profiled)",
    )
    args = parser.parse_args(argv)
    seconds: dict[str, list[tuple[float, float]]] = {"together": [], "pairwise": []}
    last = {}
    for k in range(args.rounds):
        a, b = _run(args.before, args.repeat, args.paper), _run(args.after, args.repeat, args.paper)
        last = {"before": a, "after": b}
        for mode in seconds:
            pair = (a[mode]["seconds"], b[mode]["seconds"])
            seconds[mode].append(pair)
            print(f"round {k + 1} {mode:<8}: before {pair[0]:.3f} s, after {pair[1]:.3f} s, "
                  f"ratio {pair[1] / pair[0]:.2f}", flush=True)  # fmt: skip
    for mode, pairs in seconds.items():
        before, after = np.median([p[0] for p in pairs]), np.median([p[1] for p in pairs])
        ratio = np.median([p[1] / p[0] for p in pairs])
        print(f"median {mode:<8}: before {before:.3f} s CPU, after {after:.3f} s CPU, ratio {ratio:.2f}")
    for tree, got in last.items():
        for mode in seconds:
            shown = ", ".join(f"{name} {'yes' if d else 'NO'}" for name, d in got[mode]["determined"].items())
            print(f"{tree:<6} {mode:<8} determined: {shown}")


if __name__ == "__main__":
    main()
