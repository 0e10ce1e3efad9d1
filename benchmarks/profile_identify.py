"""Where ``identify``'s time goes, stage by stage: the figures behind docs/performance.md.

    python benchmarks/profile_identify.py [--cases N]
    python benchmarks/profile_identify.py --likelihood

1. The 7 joints x 9 load cases of the pseudo-McPherson example, 100 calls under ``cProfile``:
   the cumulative time of each stage of :func:`hardpoints.identify`, per call and as a share.
2. The same corner over about N load cases (default 100 600, the 9 positions replicated): the
   same stages, one call; then the command line's three steps timed without the profiler
   (reading the CSV, identifying, writing the result and its sidecar).

With ``--likelihood``: the default instead (the maximum likelihood, the ideal joints solved
together), the example's 9 load cases alone, its stages in the likelihood path (LIKELIHOOD_STAGES).

The profiler slows Python-heavy code more than numpy-heavy code: the shares are a guide to where
the time goes, the benchmarks (``benchmarks/run.py``) give the times.
"""

from __future__ import annotations

import argparse
import cProfile
import pstats
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

import bench_csv  # noqa: E402
from common import CLOSED, EXAMPLE  # noqa: E402

import hardpoints as hp  # noqa: E402

#: The stages of identify (module, function: or functions, joined by "|"), in the order they run,
#: and the steps inside the first-order uncertainty (indented).
STAGES = (
    ("screening", "screen_marks", "screening of the marks (its pose fits included)"),
    ("pipeline", "fit_part_poses", "pose fits, when screening left marks out"),
    ("pipeline", "_estimate_given|_estimate_joint", "the joint estimators (and their linearisation data)"),
    ("joints/line", "solve_lines|solve_line", "  of which the sphere-on-line solvers"),
    ("uncertainty", "first_order", "first-order uncertainty"),
    ("uncertainty", "part_sensitivities", "  pose sensitivities of the parts"),
    ("uncertainty", "of", "  optimality conditions by complex step"),
    ("uncertainty", "sensitivities", "  joint sensitivities to the relative motion"),
    ("pipeline", "_judge_joint", "verdicts (weak directions, residuals)"),
)

#: The stages of the default identify's maximum likelihood (module, function), as STAGES: the
#: pairwise fits, then the together fit (its solver, its results and the steps inside them).
LIKELIHOOD_STAGES = (
    ("pipeline", "_estimate_given|_estimate_joint", "the closed-form starts"),
    ("likelihood/_free", "free_fits", "free fits of the parts (pairwise and together)"),
    ("pipeline", "_maximum_likelihood", "pairwise maximum likelihood"),
    ("likelihood/_mechanism", "fit_mechanism", "the ideal joints solved together"),
    ("likelihood/_mechanism", "_solve", "  of which the solver"),
    ("likelihood/_mechanism", "_results", "  of which its results"),
    ("likelihood/_mechanism", "_noise_information", "    the noise's information (sigma points)"),
    ("likelihood/_mechanism", "_verdicts", "    the verdicts (noise shares)"),
    ("likelihood/_mechanism", "_moved_states", "    the finite-difference states"),
    ("likelihood/_mechanism", "_batched_vectors", "    the joints' vectors in them"),
    ("pipeline", "_judge_joint", "verdicts (weak directions, residuals)"),
)


def profile(function, calls: int, stages=STAGES) -> tuple[float, dict[str, float]]:
    """Total and per-stage cumulative seconds per call of ``function()`` under cProfile."""
    function()  # warm-up
    profiler = cProfile.Profile()
    profiler.enable()
    for _ in range(calls):
        function()
    profiler.disable()
    stats = pstats.Stats(profiler).stats
    per_stage = {}
    for module, name, _ in stages:
        per_stage[f"{module}.{name}"] = (
            sum(
                cumulative
                for (path, _, function_name), (_, _, _, cumulative, _) in stats.items()
                if function_name in name.split("|") and _module(path) == f"hardpoints/{module}"
            )
            / calls
        )
    total = (
        sum(
            cumulative
            for (path, _, function_name), (_, _, _, cumulative, _) in stats.items()
            if function_name == "identify" and path.endswith("pipeline.py")
        )
        / calls
    )
    return total, per_stage


def _module(path: str) -> str:
    """``hardpoints/joints/line`` for ``.../src/hardpoints/joints/line.py``."""
    parts = Path(path).with_suffix("").parts
    if "hardpoints" not in parts:
        return ""
    return "/".join(parts[len(parts) - 1 - parts[::-1].index("hardpoints") :])


def show(
    title: str, total: float, per_stage: dict[str, float], unit: str, scale: float, stages=STAGES
) -> None:
    print(f"{title}: {total * scale:.2f} {unit} per call under the profiler")
    for (_, _, what), seconds in zip(stages, per_stage.values(), strict=True):
        print(f"  {what:<52} {seconds * scale:8.2f} {unit}  {100 * seconds / total:5.1f} %")
    print()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cases", type=int, default=100_600, help="load cases of the long run")
    parser.add_argument("--likelihood", action="store_true", help="the default (ML), 9 load cases only")
    args = parser.parse_args()
    measurement = hp.read_measurement(EXAMPLE / "marks.csv")
    mechanism = hp.read_mechanism(EXAMPLE / "mechanism.toml")
    if args.likelihood:
        total, per_stage = profile(lambda: hp.identify(measurement, mechanism), 100, LIKELIHOOD_STAGES)
        title = "identify, default (maximum likelihood), 7 joints x 9 load cases (examples/pseudo_mcpherson)"
        show(title, total, per_stage, "ms", 1e3, LIKELIHOOD_STAGES)
        return
    total, per_stage = profile(lambda: hp.identify(measurement, mechanism, estimator=CLOSED), 100)
    show("identify, 7 joints x 9 load cases (examples/pseudo_mcpherson)", total, per_stage, "ms", 1e3)

    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "big.csv"
        megabytes = 147.0 * args.cases / 100_600
        n_cases, _ = bench_csv.write_big_csv(path, megabytes)
        start = time.perf_counter()
        big = hp.read_measurement(path)
        read_s = time.perf_counter() - start
        start = time.perf_counter()
        result = hp.identify(big, mechanism, estimator=CLOSED)
        identify_s = time.perf_counter() - start
        start = time.perf_counter()
        hp.io.write_result_json(result, Path(tmp) / "result.json")
        write_s = time.perf_counter() - start
        del result
        total, per_stage = profile(lambda: hp.identify(big, mechanism, estimator=CLOSED), 1)
    show(f"identify, 7 joints x {n_cases:,} load cases", total, per_stage, "s", 1.0)
    print(f"the command line's steps at {n_cases:,} load cases, without the profiler:")
    print(f"  read the CSV ({path.name}, {megabytes:.0f} MB)   {read_s:6.2f} s")
    print(f"  identify                          {identify_s:6.2f} s")
    print(f"  write result.json and its sidecar {write_s:6.2f} s")


if __name__ == "__main__":
    main()
