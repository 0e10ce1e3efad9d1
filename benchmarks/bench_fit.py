"""``hardpoints.fit`` on the built-in pseudo-McPherson's 9 load cases (the paper's grid), in-process.

The fit frees 6 hardpoints (18 coordinates) and 7 stiffnesses and rates (25 parameters), starts
from the model with every free hardpoint 3 to 8 mm off and every stiffness 0.6 to 1.5 times off
(``perturbed_model``, seed 0), on marks simulated with 0.02 mm noise and body motion. Measured in
the same run: one ``sim.solve`` of the 9 load cases from the design position, what each
Levenberg-Marquardt iteration needs at least once.
"""

from __future__ import annotations

import copy

import numpy as np
from common import Line, timed

from hardpoints import sim
from hardpoints.fit import Loads, fit, perturbed_model
from hardpoints.sim._model import model_from_document

FREE = [
    "front_bushing", "rear_bushing", "top_mount", "front_ball", "rear_ball", "tie_rod_outer",
    "bushing_B.radial", "bushing_B.axial", "bushing_A.radial", "bushing_A.axial",
    "top_mount.radial", "top_mount.axial", "coil_spring.rate",
]  # fmt: skip


def run(repeat: int, quick: bool) -> list[Line]:
    document = copy.deepcopy(sim.load_model("mcpherson").document)
    document["fit"] = {"free": FREE}
    truth = model_from_document(document, "mcpherson with [fit]")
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
