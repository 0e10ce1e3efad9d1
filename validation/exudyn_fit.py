"""``hardpoints fit`` on marks an independent engine made: the Exudyn corner (issue 19, item 4).

    python validation/exudyn_fit.py [--law rotation_vector]

1. The model-form floor: the built-in ``mcpherson`` solved by hardpoints' simulator and by Exudyn
   (``validation/exudyn_corner.py``, the same design numbers) in the paper's 9 load cases, with
   the same parameters: the largest difference of each part's marks (mm). Twice: as built (the
   bushings on hardpoints' default law, ``rotation_vector``; Exudyn's rod spin on a torsional
   spring), and with the two engines' elements the same (every bushing on the ``intrinsic`` law,
   Exudyn's formulation; Exudyn's rod on the model file's universal joint).
   ``validation/model_form.py`` switches one element at a time.
2. The fit of Exudyn's marks (the rod on a universal joint) at 0.025 mm (seed 5) from four starts,
   the model (every bushing on the law ``--law``, ``intrinsic`` by default) perturbed as issue 11
   asks (``hardpoints.fit.perturbed_model``, seeds 0-3): per start its iterations and the errors
   of the fitted bushing centres and top mount (against Exudyn's joint markers at the reference);
   the first start's residual against the mark noise (the F test of ``docs/fit.md``); per
   stiffness its fitted value against the design's, in its own sigma, and whether the fit calls
   it determined.

3. The fit of Exudyn's noise-free marks, started from the design: the model-form floor as the
   fit sees it (not part of :func:`table`).

``docs/validation.md`` quotes what it prints (``tests/validation/test_exudyn_corner.py`` compares
:func:`table` with the default law).
"""

from __future__ import annotations

import argparse
import functools

import numpy as np
from exudyn_corner import measurement_of, noisy, paper_load_cases, simulate_corner
from model_form import BUSHINGS, PARTS, all_intrinsic, floor, mcpherson

from hardpoints.fit import Loads, fit, free_parameters, perturbed_model
from hardpoints.sim import BUSHING_LAWS

NOISE_MM = 0.025
SEED = 5
STARTS = (0, 1, 2, 3)
#: The fitted hardpoints of the model against the Exudyn joints they are.
CENTRES = {"front_bushing": "bushing_front", "rear_bushing": "bushing_rear", "top_mount": "strut"}
#: Exudyn's build of the corner the fit is given: the rod spin held as the model file's universal joint.
ROD_SPIN = "universal"


def floors() -> list[tuple[str, dict[str, float]]]:
    """The model-form floor (mm per moving part) as built and with the elements matched."""
    return [
        ("bushing law rotation_vector, Exudyn's rod spin on a spring", floor(mcpherson(), rod_spin="spring")),
        (
            "bushing law intrinsic, Exudyn's rod on a universal joint",
            floor(mcpherson(all_intrinsic()), rod_spin=ROD_SPIN),
        ),
    ]


def fits(law: str = "intrinsic") -> list[tuple[int, object]]:
    """(start seed, FitResult) of each start, on one noisy copy of Exudyn's marks, the model's
    every bushing on ``law`` (computed once per law and process)."""
    return _fits(law)


@functools.cache
def _fits(law: str) -> list[tuple[int, object]]:
    corner = simulate_corner(paper_load_cases(), rod_spin=ROD_SPIN)
    loads = Loads(corner.labels, {"fz": corner.loads[:, 0], "rack": corner.loads[:, 1]})
    measurement = measurement_of(corner, noisy(corner.points, NOISE_MM, np.random.default_rng(SEED)))
    design = mcpherson(dict.fromkeys(BUSHINGS, law))
    return [(seed, fit(measurement, perturbed_model(design, seed), loads)) for seed in STARTS]


def table(law: str = "intrinsic") -> str:
    design = mcpherson(dict.fromkeys(BUSHINGS, law))
    parameters = free_parameters(design)
    true_values = dict(zip(parameters.names, parameters.values(design), strict=True))
    corner = simulate_corner(paper_load_cases(), rod_spin=ROD_SPIN)
    ref = corner.reference_index
    lines = [
        "model-form floor (hardpoints.sim against Exudyn, same parameters, paper's 9 load cases), "
        "largest mark difference, mm:"
    ]
    for label, values in floors():
        lines.append(f"  {label}: " + ", ".join(f"{part} {values[part]:.3g}" for part in PARTS))
    lines += [
        f"fit of Exudyn's marks (rod on a universal joint) at {NOISE_MM} mm (seed {SEED}) from "
        f"{len(STARTS)} perturbed starts, bushing law {law}",
        f"{'start':>5} {'iterations':>10} " + " ".join(f"{name + ' mm':>16}" for name in CENTRES),
    ]
    for seed, result in fits(law):
        fitted = result.hardpoints("measurement")
        errors = [np.linalg.norm(fitted[h] - corner.truth[j].location[ref]) for h, j in CENTRES.items()]
        lines.append(f"{seed:>5} {result.iterations:>10} " + " ".join(f"{e:>16.3f}" for e in errors))
    spread = max(
        float(np.ptp([r.parameter(p.name).value for _, r in fits(law)]) / p.sigma)
        for p in fits(law)[0][1].parameters
        if p.determined
    )
    lines.append(f"largest spread between the starts of a determined parameter: {spread:.2g} sigma")
    _, first = fits(law)[0]
    lines.append(
        f"residual {first.rms_mm:.4f} mm per coordinate against {first.noise_pose_fits_mm:.4f} mm of mark "
        f"noise in the parts' rigid-body fits: F = {first.f_statistic:.3g} (p = {first.p_value:.2g})"
    )
    header = f"{'stiffness':<18} {'design':>8} {'fitted':>8} {'error %':>8} {'error/sigma':>11}"
    lines.append(f"{header} determined")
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


def noise_free(law: str = "intrinsic") -> str:
    """One line: the fit of Exudyn's noise-free marks from the design (the noise stated as
    ``NOISE_MM``), its iterations, the errors of the centres and the largest stiffness error."""
    corner = simulate_corner(paper_load_cases(), rod_spin=ROD_SPIN)
    loads = Loads(corner.labels, {"fz": corner.loads[:, 0], "rack": corner.loads[:, 1]})
    design = mcpherson(dict.fromkeys(BUSHINGS, law))
    result = fit(measurement_of(corner), design, loads, noise_mm=NOISE_MM)
    fitted = result.hardpoints("measurement")
    ref = corner.reference_index
    errors = [np.linalg.norm(fitted[h] - corner.truth[j].location[ref]) for h, j in CENTRES.items()]
    parameters = free_parameters(design)
    true_values = dict(zip(parameters.names, parameters.values(design), strict=True))
    worst = max(abs(p.value / true_values[p.name] - 1) for p in result.parameters if p.unit != "mm")
    return (
        f"noise-free marks, from the design, bushing law {law}: {result.iterations} iterations, "
        + ", ".join(f"{h} {e:.2g} mm" for h, e in zip(CENTRES, errors))
        + f", largest stiffness error {100 * worst:.2g}%"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--law", choices=BUSHING_LAWS, default="intrinsic", help="every bushing's law")
    law = parser.parse_args().law
    print(table(law))
    print(noise_free(law))


if __name__ == "__main__":
    main()
