"""``hardpoints fit`` on marks an independent engine made: the Exudyn corner (issue 19, item 4).

    python validation/exudyn_fit.py

1. The model-form floor: the built-in ``mcpherson`` solved by hardpoints' simulator and by Exudyn
   (``validation/exudyn_corner.py``, the same design numbers) in the paper's 9 load cases, with
   the same parameters: the largest difference of each part's marks (mm). No fit can come closer
   to Exudyn's marks than the two engines' laws allow (the bushings' rotation measure, the
   top mount, the spring's line of action differ in form, not in their numbers).
2. The fit of Exudyn's marks at 0.025 mm (seed 5) from four starts, the model perturbed as issue 11
   asks (``hardpoints.fit.perturbed_model``, seeds 0-3): per start its iterations and the errors of
   the fitted bushing centres and top mount (against Exudyn's joint markers at the reference), and
   per stiffness its fitted value against the design's, in its own sigma, and whether the fit
   calls it determined.

``docs/validation.md`` quotes what it prints; ``tests/validation/test_exudyn_corner.py`` compares.
"""

from __future__ import annotations

import functools

import numpy as np
from exudyn_corner import measurement_of, noisy, paper_load_cases, simulate_corner

from hardpoints import sim
from hardpoints.fit import Loads, fit, free_parameters, perturbed_model
from hardpoints.io.model import read_model

NOISE_MM = 0.025
SEED = 5
STARTS = (0, 1, 2, 3)
#: The fitted hardpoints of the model against the Exudyn joints they are.
CENTRES = {"front_bushing": "bushing_front", "rear_bushing": "bushing_rear", "top_mount": "strut"}


def model_form_floor() -> dict[str, float]:
    """Per moving part, the largest distance (mm) between a mark as hardpoints' simulator and as
    Exudyn put it, same parameters, same 9 load cases."""
    corner = simulate_corner(paper_load_cases())
    simulation = sim.simulate(read_model("mcpherson"), fz=[1000, 4000, 7000], rack=[-40, 0, 40])
    ours = simulation.measurement
    rows = [ours.load_cases.index(label) for label in corner.labels]
    floor = {}
    for p, part in enumerate(corner.parts):
        q = ours.parts.index(part)
        d = np.linalg.norm(ours.points[rows, q, : len(corner.marks[p])] - corner.points[:, p], axis=-1)
        if np.nanmax(d) > 0:
            floor[part] = float(np.nanmax(d))
    return floor


@functools.cache
def fits() -> list[tuple[int, object]]:
    """(start seed, FitResult) of each start, on one noisy copy of Exudyn's marks."""
    corner = simulate_corner(paper_load_cases())
    loads = Loads(corner.labels, {"fz": corner.loads[:, 0], "rack": corner.loads[:, 1]})
    measurement = measurement_of(corner, noisy(corner.points, NOISE_MM, np.random.default_rng(SEED)))
    design = read_model("mcpherson")
    return [(seed, fit(measurement, perturbed_model(design, seed), loads)) for seed in STARTS]


def table() -> str:
    design = read_model("mcpherson")
    parameters = free_parameters(design)
    true_values = dict(zip(parameters.names, parameters.values(design), strict=True))
    corner = simulate_corner(paper_load_cases())
    ref = corner.reference_index
    lines = [
        "model-form floor (hardpoints.sim against Exudyn, same parameters, paper's 9 load cases), "
        "largest mark difference, mm: "
        + ", ".join(f"{part} {value:.3f}" for part, value in model_form_floor().items()),
        f"fit of Exudyn's marks at {NOISE_MM} mm (seed {SEED}) from {len(STARTS)} perturbed starts",
        f"{'start':>5} {'iterations':>10} " + " ".join(f"{name + ' mm':>16}" for name in CENTRES),
    ]
    for seed, result in fits():
        fitted = result.hardpoints("measurement")
        errors = [np.linalg.norm(fitted[h] - corner.truth[j].location[ref]) for h, j in CENTRES.items()]
        lines.append(f"{seed:>5} {result.iterations:>10} " + " ".join(f"{e:>16.2f}" for e in errors))
    spread = max(
        float(np.ptp([r.parameter(p.name).value for _, r in fits()]) / p.sigma)
        for p in fits()[0][1].parameters
        if p.determined
    )
    lines.append(f"largest spread between the starts of a determined parameter: {spread:.2g} sigma")
    header = f"{'stiffness':<18} {'design':>8} {'fitted':>8} {'error %':>8} {'error/sigma':>11}"
    lines.append(f"{header} determined")
    _, first = fits()[0]
    for p in first.parameters:
        if p.name not in true_values or p.unit == "mm":
            continue
        true = true_values[p.name]
        z = (p.value - true) / p.sigma
        lines.append(
            f"{p.name:<18} {true:>8.0f} {p.value:>8.4g} {100 * (p.value / true - 1):>+8.1f} {z:>+11.1f} "
            f"{'yes' if p.determined else 'no'}"
        )
    return "\n".join(lines)


def main() -> None:
    print(table())


if __name__ == "__main__":
    main()
