"""Two source trees' ``identify`` on the same data, compared: how far a change moved the results.

    python benchmarks/compare_trees.py BEFORE_SRC AFTER_SRC [--sizes 9,3000,20000]
        [--block N --cache BYTES]

For each size (9: the example itself; more: its load cases replicated, ``bench_csv.write_cases_csv``),
``hardpoints.identify`` with the default (the ideal joints solved together) and with
``together=False`` (``--pairwise``), each tree in a fresh process with its ``src`` first on
``PYTHONPATH`` (export an earlier commit with ``git archive``). Printed: the largest difference of
each part's free-fit cost (of the fits both trees made, per mode: they are made where a model test
reads them), and over the joints of each reported figure (location, axis, covariance,
95% error, rms residual, the model test's p-value), relative to its largest magnitude. ``--block``
and ``--cache`` set the AFTER tree's ``likelihood._solver.CASE_BLOCK`` and ``CACHE_BYTES`` (to
compare blocks of load cases against one block). ``--modes`` picks the runs compared, of
``together``, ``pairwise`` and ``closed_form`` (``estimator="closed_form"``).
"""

from __future__ import annotations

import argparse
import os
import pickle
import subprocess
import sys
import tempfile
from pathlib import Path

import bench_csv
import numpy as np
from common import EXAMPLE

_CHILD = """
import pickle, sys
import numpy as np
import hardpoints as hp
import hardpoints.pipeline as pipeline
from hardpoints.likelihood import _solver
source, out, block, cache = sys.argv[1:5]
modes = sys.argv[6].split(",")
if block != "-":
    _solver.CASE_BLOCK = int(block)
if cache != "-":
    _solver.CACHE_BYTES = int(cache)
got = {"free": {}}
free_fits = pipeline.free_fits
def recorded(*args, **kwargs):
    fits = free_fits(*args, **kwargs)
    got["free"][mode].append(fits.cost.copy())
    return fits
pipeline.free_fits = recorded
measurement = hp.read_measurement(source)
mechanism = hp.read_mechanism(sys.argv[5])
all_modes = {"together": {}, "pairwise": {"together": False}, "closed_form": {"estimator": "closed_form"}}
for mode, options in ((m, all_modes[m]) for m in modes):
    got["free"][mode] = []
    result = hp.identify(measurement, mechanism, **options)
    got[mode] = {
        j.name: {
            **{k: np.asarray(getattr(j, k), dtype=float) for k in
               ("location", "axis", "covariance_mm2", "error_95_mm", "rms_residual_mm")
               if getattr(j, k, None) is not None},
            "p_value": np.asarray(getattr(j.model_test, "p_value", np.nan), dtype=float),
        }
        for j in result.joints
    }
with open(out, "wb") as stream:
    pickle.dump(got, stream)
"""


def _run(src: str, csv: Path, out: Path, block: str, cache: str, modes: str = "together,pairwise") -> dict:
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([src, os.environ.get("PYTHONPATH", "")]))
    mechanism = str(EXAMPLE / "mechanism.toml")
    command = [sys.executable, "-c", _CHILD, str(csv), str(out), block, cache, mechanism, modes]
    done = subprocess.run(command, capture_output=True, text=True, env=env)
    if done.returncode:
        raise RuntimeError(f"identify in {src} failed: {done.stderr[-2000:]}")
    with open(out, "rb") as stream:
        return pickle.load(stream)


def _largest(a: np.ndarray, b: np.ndarray) -> float:
    """The largest difference of a and b relative to a's largest magnitude; inf where NaNs differ."""
    if a.shape != b.shape or not np.array_equal(np.isnan(a), np.isnan(b)):
        return float("inf")
    finite = ~np.isnan(a)
    if not finite.any():
        return 0.0
    scale = max(float(np.abs(a[finite]).max()), 1e-300)
    return float(np.abs(a[finite] - b[finite]).max()) / scale


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("before")
    parser.add_argument("after")
    parser.add_argument("--sizes", default="9,3000,20000")
    parser.add_argument("--block", default="-", help="the AFTER tree's CASE_BLOCK")
    parser.add_argument("--cache", default="-", help="the AFTER tree's CACHE_BYTES")
    parser.add_argument("--modes", default="together,pairwise", help="of together, pairwise, closed_form")
    args = parser.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        for n_cases in (int(s) for s in args.sizes.split(",")):
            csv = EXAMPLE / "marks.csv" if n_cases == 9 else Path(tmp) / "cases.csv"
            if n_cases != 9:
                bench_csv.write_cases_csv(csv, n_cases)
            a = _run(args.before, csv, Path(tmp) / "a.pkl", "-", "-", args.modes)
            b = _run(args.after, csv, Path(tmp) / "b.pkl", args.block, args.cache, args.modes)
            # (the parts' shared free fits are made where a pairwise fit's model test is read: a tree
            # may make fewer, those of a pairwise fit the joints solved together replace)
            made = {mode: (len(a["free"][mode]), len(b["free"][mode])) for mode in a["free"]}
            free = max(
                (_largest(x, y) for mode in a["free"] for x, y in zip(a["free"][mode], b["free"][mode])),
                default=0.0,
            )
            counts = ", ".join(f"{mode} {n_a}/{n_b}" for mode, (n_a, n_b) in made.items() if n_a != n_b)
            print(
                f"{n_cases:>7,} cases: free-fit costs {free:.1e}"
                + (f" (made before/after: {counts})" if counts else "")
            )
            for mode in args.modes.split(","):
                worst: dict[str, float] = {}
                for name, figures in a[mode].items():
                    for key, value in figures.items():
                        worst[key] = max(worst.get(key, 0.0), _largest(value, b[mode][name][key]))
                shown = ", ".join(f"{k} {v:.1e}" for k, v in worst.items())
                print(f"{'':>7}        {mode:<8} (largest over the joints, relative): {shown}", flush=True)


if __name__ == "__main__":
    main()
