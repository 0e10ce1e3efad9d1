"""CPU time of the maximum likelihood's stages in one ``identify`` (issue 20: where the time goes).

    PYTHONPATH=SRC python benchmarks/time_ml_stages.py MARKS.csv [--estimator closed-form]
    python benchmarks/time_ml_stages.py --cases N [--estimator closed-form] [--trees DIR,DIR [--rounds N]]

``hardpoints.identify`` (the default: the ideal joints solved together) on the example's mechanism,
with each stage wrapped to sum its CPU time (``time.process_time``): the free fits
(``pipeline.free_fits``), the pairwise solver and its noise-made information (``_estimate.solve``,
``_estimate.noise_information``), the together fit (``fit_mechanism``), its solver (``_solve``), its
results (``_results``) and their noise-made information (``_noise_information``). Nested stages
are inside their callers' times. Run it with each source tree first on ``PYTHONPATH``, in
alternation, to compare two trees under the same load (make the file with
``bench_csv.write_cases_csv``).

``--estimator closed-form``: the closed form's stages instead (the screening, the pose fits, the
joints' estimates, the first-order uncertainty, the judges of the joints), each with its CPU time
and its peak of traced memory (``tracemalloc``, which numpy reports to) above the memory held when
it starts, and the peak of the whole ``identify``; the reading of the file is outside them. The measurement is
handed over as the command line hands it (``pipeline.identify_handed``, where the tree has it: its
points are then freed once ``identify`` has its canonical copy), so the peak is the command's.

``--cases N``: the example's load cases replicated to N (``bench_csv.write_cases_csv``) instead of
a file. ``--trees A,B``: the same run once per source tree (each first on ``PYTHONPATH``, in a fresh
process, one after the other), each tree's lines under its name: two trees side by side in one run.
``--rounds N`` (with ``--trees``): N such rounds, the trees' order reversed every other round, so
that a change of the machine's load weighs on both trees alike (their CPU times vary by 1.3x from
run to run on a loaded machine: compare the rounds' spread, not one run).
"""

from __future__ import annotations

import argparse
import functools
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _identify(path: str, **options) -> tuple[float, float]:
    """``identify`` of the file's measurement on the example's mechanism, handed over where the tree
    can take it (``identify_handed``), as the command line does: its CPU time (s), and the memory
    traced once the file is read (MB, 0 when not tracing)."""
    import tracemalloc

    import hardpoints as hp
    import hardpoints.pipeline as pipeline

    handed = [hp.read_measurement(path)]
    read = tracemalloc.get_traced_memory()[0] / 1e6
    mechanism = hp.read_mechanism(ROOT / "examples" / "pseudo_mcpherson" / "mechanism.toml")
    start = time.process_time()
    if hasattr(pipeline, "identify_handed"):
        pipeline.identify_handed(handed, mechanism, options=hp.IdentifyOptions(**options))
    else:
        hp.identify(handed.pop(), mechanism, **options)
    return time.process_time() - start, read


def closed_form_stages(path: str) -> None:
    """Print each closed-form stage's CPU time and peak traced memory (see the module docstring)."""
    import tracemalloc

    import hardpoints.pipeline as pipeline

    # _estimate_given: the estimates of the joints of given types, batched (an older tree has not it);
    # _estimate_joint: those of the joints whose type the data choose (all of them in an older tree)
    stages = ["screen_marks", "fit_part_poses", "_estimate_given", "_estimate_joint", "first_order"]
    stages = [name for name in [*stages, "_judge_joint"] if hasattr(pipeline, name)]
    spent: dict[str, list[float]] = {name: [0.0, 0.0] for name in stages}  # CPU s, peak rise MB
    overall = [0.0]  # the peak of traced memory, MB (each stage resets it: kept here)

    def wrap(name: str) -> None:
        function = getattr(pipeline, name)

        @functools.wraps(function)
        def timed(*args, **kwargs):
            held, before = tracemalloc.get_traced_memory()
            overall[0] = max(overall[0], before / 1e6)  # the peak between the stages
            tracemalloc.reset_peak()
            start = time.process_time()
            out = function(*args, **kwargs)
            spent[name][0] += time.process_time() - start
            peak = tracemalloc.get_traced_memory()[1]
            spent[name][1] = max(spent[name][1], (peak - held) / 1e6)
            overall[0] = max(overall[0], peak / 1e6)
            return out

        setattr(pipeline, name, timed)

    for name in stages:
        wrap(name)
    tracemalloc.start()
    total, read = _identify(path, estimator="closed_form")
    overall[0] = max(overall[0], tracemalloc.get_traced_memory()[1] / 1e6)
    print(
        f"closed form: identify CPU {total:.2f} s, traced peak {overall[0]:.0f} MB "
        f"({read:.0f} MB held once the file is read)"
    )
    for name, (cpu, rise) in spent.items():
        print(f"  {name:<16} CPU {cpu:6.2f} s  peak {rise:5.0f} MB above its start")


def likelihood_stages(path: str) -> None:
    """Print the default's CPU time and that of its stages (see the module docstring)."""
    import hardpoints.pipeline as pipeline
    from hardpoints.likelihood import _estimate, _mechanism

    spent: dict[str, float] = {}

    def wrap(module, name: str) -> None:
        function = getattr(module, name)

        @functools.wraps(function)
        def timed(*args, **kwargs):
            start = time.process_time()
            out = function(*args, **kwargs)
            spent[name] = spent.get(name, 0.0) + time.process_time() - start
            return out

        setattr(module, name, timed)

    for module, name in [
        (_mechanism, "_solve"),
        (_mechanism, "_noise_information"),
        (pipeline, "free_fits"),
        (_estimate, "solve"),
        (_estimate, "noise_information"),
        (_mechanism, "_results"),
        (pipeline, "fit_mechanism"),
    ]:
        wrap(module, name)
    total, _ = _identify(path)
    print(f"identify CPU {total:.2f} s; " + ", ".join(f"{k} {v:.2f}" for k, v in spent.items()))


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("marks", nargs="?", help="a measurement CSV (or --cases)")
    parser.add_argument("--cases", type=int, help="the example replicated to this many load cases")
    parser.add_argument("--estimator", choices=["closed-form"], help="the closed form's stages")
    parser.add_argument("--trees", default="", help="source trees to run in turn, comma-separated")
    parser.add_argument("--rounds", type=int, default=1, help="with --trees: rounds, alternating their order")
    args = parser.parse_args(argv)
    if (args.marks is None) == (args.cases is None):
        parser.error("give a measurement CSV or --cases N, not both")
    with tempfile.TemporaryDirectory() as tmp:
        path = args.marks
        if path is None:
            import bench_csv

            path = str(Path(tmp) / "marks.csv")
            bench_csv.write_cases_csv(Path(path), args.cases)
        if not args.trees:
            (closed_form_stages if args.estimator else likelihood_stages)(path)
            return
        trees = [str(Path(t).resolve()) for t in args.trees.split(",") if t]
        for round_ in range(args.rounds):
            for tree in trees if round_ % 2 == 0 else trees[::-1]:
                env = dict(os.environ, PYTHONPATH=os.pathsep.join([tree, os.environ.get("PYTHONPATH", "")]))
                command = [sys.executable, __file__, path]
                command += ["--estimator", "closed-form"] if args.estimator else []
                done = subprocess.run(command, capture_output=True, text=True, env=env, check=True)
                print(f"[{tree}]\n{done.stdout}", end="", flush=True)


if __name__ == "__main__":
    main()
