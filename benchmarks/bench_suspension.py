"""The suspension characteristics' cost inside ``identify``, at 9 and 1000 load cases.

    python benchmarks/bench_suspension.py [--repeat 5]

The built-in ``mcpherson`` is simulated at 0.02 mm of noise over a grid of vertical tyre force
times rack travel: the demo's 3 x 3 (9 load cases) and 10 x 100 (1000 load cases: 100 that differ
only in rack travel give the steer axis, 10 at the reference's rack travel the roll centre).
``hp.identify`` is timed on the same marks with the model's ``[suspension]`` table and without it
(``uncertainty="none"``, so that the joints' own propagation does not drown the figure); the
difference is what the characteristics cost there. ``characteristics`` is also timed alone, on
poses fitted beforehand (``corner_poses``). Times are the fastest of ``repeat`` calls (the least
disturbed by other work on the machine).
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Callable

import numpy as np
from common import CLOSED, Line, machine, print_table

import hardpoints as hp
from hardpoints import sim
from hardpoints.io.model import read_model
from hardpoints.mechanism import Mechanism
from hardpoints.suspension import characteristics, corner_poses

#: (vertical tyre forces N, rack travels mm) of each size.
GRIDS = (
    ((1000.0, 4000.0, 7000.0), (-40.0, 0.0, 40.0)),
    (tuple(np.linspace(1000.0, 7000.0, 10)), tuple(np.linspace(-40.0, 40.0, 100))),
)


def fastest(function: Callable[[], object], repeat: int) -> float:
    """The shortest wall time of ``function()`` over ``repeat`` calls after a warm-up, seconds."""
    function()
    times = []
    for _ in range(max(1, repeat)):
        start = time.perf_counter()
        function()
        times.append(time.perf_counter() - start)
    return min(times)


def run(repeat: int) -> list[Line]:
    model = read_model("mcpherson")
    lines = []
    print(f"identify with the [suspension] table and without it (uncertainty='none'), fastest of {repeat}:")
    for fz, rack in GRIDS:
        simulation = sim.simulate(model, fz=list(fz), rack=list(rack), noise_mm=0.02, seed=0)
        with_table = simulation.mechanism
        without = Mechanism(with_table.name, with_table.joints)
        m = simulation.measurement

        def corner(m: hp.Measurement = m, mechanism: Mechanism = with_table) -> None:
            hp.identify(m, mechanism, estimator=CLOSED, uncertainty="none")

        def bare(m: hp.Measurement = m, mechanism: Mechanism = without) -> None:
            hp.identify(m, mechanism, estimator=CLOSED, uncertainty="none")

        t_with = fastest(corner, repeat)
        t_without = fastest(bare, repeat)
        cost = t_with - t_without
        result = hp.identify(m, with_table, estimator=CLOSED, uncertainty="none")
        spec = with_table.suspension
        assert spec is not None  # the model has a [suspension] table
        poses = corner_poses(m, ("chassis", spec.upright))
        alone = fastest(lambda r=result, p=poses, s=spec: characteristics(r, p, s), repeat)
        name = f"suspension characteristics, {len(m.load_cases)} cases"
        print(
            f"  {len(m.load_cases):5d} load cases: identify {t_with * 1e3:9.1f} ms with, "
            f"{t_without * 1e3:9.1f} ms without: characteristics {cost * 1e3:9.1f} ms, "
            f"alone {alone * 1e3:7.2f} ms"
        )
        lines.append(Line(name, f"{alone * 1e3:.2f} ms", f"identify without {t_without * 1e3:.1f} ms"))
    print()
    return lines


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=5)
    args = parser.parse_args()
    print(machine())
    print_table(run(args.repeat))


if __name__ == "__main__":
    main()
