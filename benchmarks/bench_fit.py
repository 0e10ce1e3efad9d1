"""``hardpoints.fit`` on the built-in pseudo-McPherson's 9 load cases (the paper's grid), in-process.

The fit frees, as the model's ``[fit]`` table says, 6 hardpoints (18 coordinates) and 7
stiffnesses and rates (25 parameters), starts from the model with every free hardpoint 3 to 8 mm
off and every stiffness 0.6 to 1.5 times off (``perturbed_model``, seed 0), on marks simulated
with 0.02 mm noise and body motion. Measured in the same run: one ``sim.solve`` of the 9 load
cases from the design position, what each Levenberg-Marquardt iteration needs at least once.
"""

from __future__ import annotations

import numpy as np
from common import Line, timed

from hardpoints import sim
from hardpoints.fit import Loads, fit, perturbed_model
from hardpoints.io.model import read_model


def run(repeat: int, quick: bool) -> list[Line]:
    truth = read_model("mcpherson")  # its [fit] table frees the 25 parameters
    simulation = sim.simulate(
        truth, fz=[1000, 4000, 7000], rack=[-40, 0, 40], body_motion=True, noise_mm=0.02, seed=0
    )
    loads = Loads.from_simulation(simulation)
    start = perturbed_model(truth, 0)
    grid = np.column_stack([simulation.inputs[name] for name in truth.inputs])
    solve_seconds = timed(lambda: sim.solve(start, grid), max(1, min(repeat, 10)))[0]
    seconds, result = timed(lambda: fit(simulation.measurement, start, loads), max(1, min(repeat, 3)))
    n = len(result.parameters)
    print(f"fit, mcpherson, {n} parameters x {len(result.load_cases)} load cases, 0.02 mm noise:")
    print(f"  fit                       {seconds:8.2f} s   ({result.iterations} iterations)")
    print(f"  per iteration             {seconds / result.iterations:8.2f} s")
    print(f"  one sim.solve (9 cases)   {solve_seconds * 1e3:8.1f} ms")
    print()
    return [
        Line(
            f"fit, mcpherson {n} parameters x {len(result.load_cases)} cases",
            f"{seconds:.2f} s",
            f"one solve {solve_seconds * 1e3:.0f} ms",
            f"{seconds / solve_seconds:.0f}x",
            "< 10 s",
            seconds < 10.0,
        )
    ]
