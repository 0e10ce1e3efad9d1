"""The elastokinematic fit beside the geometric identification, on the simulated pseudo-McPherson.

    python examples/fit_mcpherson.py [--seeds 5] [--noise 0.02]
    python examples/fit_mcpherson.py --starts        # any start: four starts per noise seed
    python examples/fit_mcpherson.py --calibration   # the sigmas against the errors, noise seeds 0-5

For each seed: the built-in ``mcpherson`` is simulated in the paper's 9 load cases (Fz = 1, 4, 7 kN
x rack = -40, 0, +40 mm) with a random rigid motion of the scene per load case and Gaussian mark
noise; the fit starts from the model with every free hardpoint moved 3 to 8 mm and every free
stiffness multiplied by 0.6 to 1.5 (``hardpoints.fit.perturbed_model``, seeded). ``hp.identify``
runs on the same measurement. Errors are against the simulator's truth: joint locations in the
frame of the reference load case (mm), the strut axis (degrees), stiffnesses (relative).
"""

from __future__ import annotations

import argparse
import copy
import time

import numpy as np

import hardpoints as hp
from hardpoints import sim
from hardpoints.fit import Loads, fit, free_parameters, perturbed_model
from hardpoints.io.model import model_from_document, read_model

LOCATED = ("bushing_B", "bushing_A", "strut")
STIFFNESSES = ("bushing_B.radial", "bushing_B.axial", "bushing_A.radial", "bushing_A.axial")


def truth_model() -> sim.Model:
    """The built-in mcpherson: its ``[fit]`` table frees the 25 parameters."""
    return read_model("mcpherson")


def angle_deg(u: np.ndarray, v: np.ndarray) -> float:
    return float(np.degrees(np.arccos(min(1.0, abs(float(u @ v))))))


#: The double wishbone with every hardpoint free but the contact patch, and its spring rate.
WISHBONE_FREE = [
    "lower_front", "lower_rear", "lower_pivot", "lower_ball", "upper_front", "upper_rear", "upper_pivot",
    "upper_ball", "spring_lower", "spring_upper", "tie_rod_outer", "tie_rod_inner", "coil_over.rate",
]  # fmt: skip


def far_start(model: sim.Model, seed: int) -> sim.Model:
    """A start with every free hardpoint 3-10 mm and every stiffness 0.5-2x off (issue 19)."""
    return perturbed_model(model, seed, hardpoint_mm=(3.0, 10.0), factor=(0.5, 2.0))


def with_free(name: str, free: list[str]) -> sim.Model:
    document = copy.deepcopy(read_model(name).document)
    document["fit"] = {"free": free}
    return model_from_document(document, f"{name}, every hardpoint free")


def starts(model: sim.Model, noise_seeds: range, noise: float) -> None:
    """Four starts per noise seed: iterations, residual, and how far apart the fits end (in sigma)."""
    true = free_parameters(model).values()
    for noise_seed in noise_seeds:
        simulation = sim.simulate(
            model, fz=[1000, 4000, 7000], rack=[-40, 0, 40], body_motion=True, noise_mm=noise, seed=noise_seed
        )
        loads = Loads.from_simulation(simulation)
        results = []
        for start in range(4):
            t0 = time.perf_counter()
            results.append(fit(simulation.measurement, far_start(model, start), loads))
            r = results[-1]
            determined = sum(p.determined for p in r.parameters)
            print(
                f"  noise seed {noise_seed} start {start}: {r.iterations:2d} iterations, "
                f"converged {r.converged}, RMS {r.rms_mm:.6f} mm, {determined}/{len(true)} determined, "
                f"{time.perf_counter() - t0:5.2f} s"
            )
        determined = np.array([p.determined for p in results[0].parameters])
        values = np.array([r.values for r in results])[:, determined]
        spread = np.ptp(values, axis=0) / results[0].sigmas[determined]
        z = (results[0].values - true)[determined] / results[0].sigmas[determined]
        print(
            f"  noise seed {noise_seed}: largest spread over the 4 starts {spread.max():.2g} sigma; "
            f"|error| / sigma at most {np.abs(z).max():.2f}, "
            f"{(np.abs(z) > 1.96).sum()} outside the 95% interval"
        )


def calibration(model: sim.Model, noise_seeds: range, noise: float) -> None:
    """The errors against the sigmas (noise given): outside the 95% intervals, Mahalanobis distance."""
    true = free_parameters(model).values()
    for noise_seed in noise_seeds:
        simulation = sim.simulate(
            model, fz=[1000, 4000, 7000], rack=[-40, 0, 40], body_motion=True, noise_mm=noise, seed=noise_seed
        )
        r = fit(
            simulation.measurement,
            far_start(model, noise_seed),
            Loads.from_simulation(simulation),
            noise_mm=noise,
        )
        e = r.values - true
        print(
            f"  noise {noise} mm, seed {noise_seed}: {(np.abs(e / r.sigmas) > 1.96).sum()} of {len(e)} "
            f"outside the 95% interval; Mahalanobis distance {e @ np.linalg.solve(r.covariance, e):.1f} "
            f"(chi-square, {len(e)} degrees of freedom: {len(e)} +- {np.sqrt(2 * len(e)):.0f})"
        )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=5)
    parser.add_argument("--noise", type=float, default=0.02, help="mark noise, mm")
    parser.add_argument("--starts", action="store_true", help="four starts per noise seed (0.025 mm)")
    parser.add_argument("--calibration", action="store_true", help="sigmas against errors (0.025, 0.002 mm)")
    args = parser.parse_args()
    if args.starts:
        print("mcpherson, 25 parameters, 0.025 mm, starts 3-10 mm and 0.5-2x off:")
        starts(truth_model(), range(2), 0.025)
        print("double wishbone, every hardpoint free and the spring rate, 0.025 mm:")
        starts(with_free("double-wishbone", WISHBONE_FREE), range(1), 0.025)
        return
    if args.calibration:
        print("mcpherson, 25 parameters, starts 3-10 mm and 0.5-2x off, noise given:")
        calibration(truth_model(), range(6), 0.025)
        calibration(truth_model(), range(2), 0.002)
        return
    truth = truth_model()
    names = free_parameters(truth).names
    true_values = dict(zip(names, free_parameters(truth).values()))
    print(
        f"mcpherson, 9 load cases, {args.noise} mm noise, body motion; {len(names)} free parameters "
        f"({', '.join(truth.fit_free)})"
    )
    header = (
        f"{'seed':>4}  {'':8}  {'B mm':>6}  {'A mm':>6}  {'top mm':>6}  {'axis deg':>8}  "
        + "  ".join(f"{s:>16}" for s in STIFFNESSES)
        + f"  {'time s':>6}  {'iter':>4}  {'p':>6}"
    )
    print(header)
    rows = {"fit": [], "identify": []}
    for seed in range(args.seeds):
        simulation = sim.simulate(
            truth, fz=[1000, 4000, 7000], rack=[-40, 0, 40], body_motion=True, noise_mm=args.noise, seed=seed
        )
        loads = Loads.from_simulation(simulation)
        start = perturbed_model(truth, seed)
        t0 = time.perf_counter()
        result = fit(simulation.measurement, start, loads)
        seconds = time.perf_counter() - t0
        identified = hp.identify(simulation.measurement, simulation.mechanism)
        for label, joints in (("fit", result), ("identify", identified)):
            errors = [
                float(np.linalg.norm(joints.joint(n).location - simulation.truth.joint(n).location))
                for n in LOCATED
            ]
            errors.append(angle_deg(joints.joint("strut").axis, simulation.truth.joint("strut").axis))
            if label == "fit":
                relative = [result.parameter(s).value / true_values[s] - 1 for s in STIFFNESSES]
                sigmas = [result.parameter(s).sigma / true_values[s] for s in STIFFNESSES]
                stiff = "  ".join(f"{100 * r:+6.1f}% +-{100 * s:4.1f}%" for r, s in zip(relative, sigmas))
                tail = f"  {seconds:6.2f}  {result.iterations:4d}  {result.p_value:6.3f}"
                errors += [abs(r) for r in relative]
            else:
                stiff = "  ".join(f"{'-':>16}" for _ in STIFFNESSES)
                tail = ""
            rows[label].append(errors)
            print(
                f"{seed:>4}  {label:8}  "
                + "  ".join(f"{e:6.3f}" for e in errors[:3])
                + f"  {errors[3]:8.4f}  "
                + stiff
                + tail
            )
        if result.warnings:
            print("      warnings: " + " | ".join(result.warnings))
    fit_rows, ident_rows = np.array(rows["fit"]), np.array(rows["identify"])
    print()
    print(f"largest over {args.seeds} seeds:        fit      identify   aim")
    for k, (what, aim) in enumerate(
        (
            ("bushing B centre, mm", 0.5),
            ("bushing A centre, mm", 0.5),
            ("top mount, mm", 1.0),
            ("strut axis, deg", 0.1),
        )
    ):
        print(f"  {what:24} {fit_rows[:, k].max():9.4f} {ident_rows[:, k].max():9.4f}   {aim}")
    for k, what in enumerate(STIFFNESSES):
        print(f"  {what + ', relative':24} {100 * fit_rows[:, 4 + k].max():8.1f}%         -   10%")


if __name__ == "__main__":
    main()
