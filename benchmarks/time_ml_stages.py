"""CPU time of the maximum likelihood's stages in one ``identify`` (issue 20: where the time goes).

    PYTHONPATH=SRC python benchmarks/time_ml_stages.py MARKS.csv [--estimator closed-form]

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
it starts, and the peak of the whole ``identify``; the reading of the file is outside them.
"""

from __future__ import annotations

import functools
import sys
import time
from pathlib import Path

import hardpoints as hp
import hardpoints.pipeline as pipeline
from hardpoints.likelihood import _estimate, _mechanism

ROOT = Path(__file__).resolve().parents[1]


def closed_form_stages(path: str) -> None:
    """Print each closed-form stage's CPU time and peak traced memory (see the module docstring)."""
    import tracemalloc

    stages = ["screen_marks", "fit_part_poses", "_estimate_joint", "first_order", "_judge_joint"]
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
    measurement = hp.read_measurement(path)
    mechanism = hp.read_mechanism(ROOT / "examples" / "pseudo_mcpherson" / "mechanism.toml")
    held = tracemalloc.get_traced_memory()[0] / 1e6
    start = time.process_time()
    hp.identify(measurement, mechanism, estimator="closed_form")
    total = time.process_time() - start
    overall[0] = max(overall[0], tracemalloc.get_traced_memory()[1] / 1e6)
    print(
        f"closed form: identify CPU {total:.2f} s, traced peak {overall[0]:.0f} MB "
        f"({held:.0f} MB held by the measurement)"
    )
    for name, (cpu, rise) in spent.items():
        print(f"  {name:<16} CPU {cpu:6.2f} s  peak {rise:5.0f} MB above its start")


def main(argv: list[str] | None = None) -> None:
    argv = sys.argv[1:] if argv is None else argv
    if argv[1:] == ["--estimator", "closed-form"]:
        closed_form_stages(argv[0])
        return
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
    measurement = hp.read_measurement(argv[0])
    mechanism = hp.read_mechanism(ROOT / "examples" / "pseudo_mcpherson" / "mechanism.toml")
    start = time.process_time()
    hp.identify(measurement, mechanism)
    total = time.process_time() - start
    print(f"identify CPU {total:.2f} s; " + ", ".join(f"{k} {v:.2f}" for k, v in spent.items()))


if __name__ == "__main__":
    main()
