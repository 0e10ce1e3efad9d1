"""CPU time of the maximum likelihood's stages in one ``identify`` (issue 20: where the time goes).

    PYTHONPATH=SRC python benchmarks/time_ml_stages.py MARKS.csv

``hardpoints.identify`` (the default: the ideal joints solved together) on the example's mechanism,
with each stage wrapped to sum its CPU time (``time.process_time``): the free fits
(``pipeline.free_fits``), the pairwise solver and its noise-made information (``_estimate.solve``,
``_estimate.noise_information``), the together fit (``fit_mechanism``), its solver (``_solve``), its
results (``_results``) and their noise-made information (``_noise_information``). Nested stages
are inside their callers' times. Run it with each source tree first on ``PYTHONPATH``, in
alternation, to compare two trees under the same load (make the file with
``bench_csv.write_cases_csv``).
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


def main(argv: list[str] | None = None) -> None:
    argv = sys.argv[1:] if argv is None else argv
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
