"""Does the plan for the fit's stiffnesses hold on a corner that is not its model? `docs/plan.md` quotes it.

    python examples/plan_stiffness_check.py [--draws 200] [--seed 7]

1. ``hardpoints.plan.plan_load_cases(..., plan_for="fit")`` plans 9 load cases of the built-in
   ``mcpherson`` (its ``[fit]`` table frees 7 stiffnesses and rates and 6 hardpoints) within
   fz = 1000..7000 N, rack = -40..40 mm (a 7 x 7 grid) at 0.025 mm, criterion "worst".
2. The corner measured is ``hardpoints.fit.perturbed_model`` of it (every free hardpoint 3-8 mm
   off, every free stiffness 0.6-1.5x): the plan is only locally optimal.
3. The plan and the paper's 9 load cases are simulated on that corner (a random rigid motion of
   the scene per load case) and measured again and again with fresh 0.025 mm noise; each copy is
   fitted by ``hardpoints.fit.fit`` from the nominal model (the plan's), the noise given.

Printed: per free parameter, the predicted 1-sigma (relative for a stiffness; the root-sum-square
of the 3 coordinates for a hardpoint, mm) on the nominal model and on the corner, for the plan and
the paper's 9; with ``--draws`` above 0, the RMSE over the draws (for a stiffness, of the relative
error of its compliance, ``k_true / k_fit - 1``, and of ``ln(k_fit / k_true)``, the fit's own
coordinate: both its relative error to first order; of the 3D error for a hardpoint) and its ratio
to the prediction on the nominal model and on the corner; the worst stiffness's figures.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

import hardpoints as hp
from hardpoints import io, sim
from hardpoints.errors import HardpointsError
from hardpoints.fit import Loads, fit, free_parameters, perturbed_model
from hardpoints.plan import paper_protocol, parse_input_ranges, plan_load_cases, predict_parameters

NOISE_MM = 0.025
PAPER = "paper's 9"
RANGES = "fz=1000:7000, rack=-40:40"


def measured_at(corner: sim.Model, loads: Loads, seed: int) -> tuple[hp.Measurement, Loads]:
    """The noise-free measurement of ``corner`` in the load cases ``loads`` (a rigid motion of the
    scene per load case), and its loads: the candidate grid simulated, the load cases picked out."""
    ranges = parse_input_ranges(RANGES, corner)
    simulation = sim.simulate(
        corner, fz=ranges["fz"].tolist(), rack=ranges["rack"].tolist(), body_motion=True, seed=seed
    )
    grid = np.column_stack([simulation.inputs["fz"], simulation.inputs["rack"]])
    wanted = np.column_stack([loads.inputs["fz"], loads.inputs["rack"]])
    rows = [int(np.flatnonzero(np.all(np.isclose(grid, w, atol=1e-6), axis=1))[0]) for w in wanted]
    m = simulation.measurement
    labels = tuple(m.load_cases[r] for r in rows)
    measurement = hp.Measurement(
        points=m.points[rows], load_cases=labels, parts=m.parts, marks=m.marks, reference=labels[0]
    )
    inputs = {name: np.asarray(values)[rows] for name, values in simulation.inputs.items()}
    return measurement, Loads(labels, inputs, source="the corner's load cases")


def draws(measurement, loads, start, truth, n, seed):
    """The fit's errors over ``n`` noise draws: (n, P) in internal coordinates (mm, ln k), the count
    of fits that did not converge and of those that failed."""
    params = free_parameters(start)
    rng = np.random.default_rng(seed)
    errors = np.full((n, len(params)), np.nan)
    unconverged = failed = 0
    for d in range(n):
        noisy = hp.Measurement(
            points=measurement.points + rng.normal(scale=NOISE_MM, size=measurement.points.shape),
            load_cases=measurement.load_cases,
            parts=measurement.parts,
            marks=measurement.marks,
            reference=measurement.reference,
        )
        try:
            result = fit(noisy, start, loads, noise_mm=NOISE_MM)
        except HardpointsError:
            failed += 1
            continue
        unconverged += not result.converged
        errors[d] = params.internal(result.values) - params.internal(truth)
    return errors, unconverged, failed


def worst(predictions) -> str:
    """The stiffness of ``predictions`` with the largest relative 1-sigma, and that 1-sigma."""
    p = max((p for p in predictions if p.kind == "stiffness"), key=lambda p: p.relative_sigma)
    return f"{p.name} {100 * p.relative_sigma:.3g}%"


def figure(p) -> str:
    return f"{100 * p.relative_sigma:.3g}%" if p.kind == "stiffness" else f"{p.sigma:.3g} mm"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--draws", type=int, default=200)
    parser.add_argument("--seed", type=int, default=7, help="seed of the perturbed corner")
    args = parser.parse_args()
    nominal = io.read_model("mcpherson")
    start = time.perf_counter()
    plan = plan_load_cases(
        nominal, parse_input_ranges(RANGES, nominal), cases=9, noise_mm=NOISE_MM, plan_for="fit"
    )
    planning = time.perf_counter() - start
    print(f"plan ({planning:.1f} s, {plan.evaluations} sets evaluated, {plan.exchanges} exchanges): "
          + ", ".join(plan.loads.load_cases))  # fmt: skip
    corner = perturbed_model(nominal, seed=args.seed)
    paper = paper_protocol(nominal)
    on_corner = {p.name: p for p in predict_parameters(corner, plan.loads, noise_mm=NOISE_MM)}
    paper_corner = {p.name: p for p in predict_parameters(corner, paper, noise_mm=NOISE_MM)}
    names = [p.name for p in plan.parameters if p.kind in ("stiffness", "hardpoint")]

    print(f"\npredicted 1-sigma at {NOISE_MM} mm (a stiffness: relative; a hardpoint: its 3 coordinates, mm)")
    print(f"{'parameter':<17} {'plan':>8} {PAPER:>10} {'plan, corner':>13} {PAPER + ', corner':>17}")
    for name in names:
        four = (plan.parameter(name), plan.compared_parameter(name), on_corner[name], paper_corner[name])
        print(f"{name:<17} {figure(four[0]):>8} {figure(four[1]):>10} {figure(four[2]):>13} "
              f"{figure(four[3]):>17}")  # fmt: skip
    stiff = [p.name for p in plan.parameters if p.kind == "stiffness"]
    sets = (
        ("plan", plan.parameters),
        (PAPER, plan.compared_parameters),
        ("plan on the corner", on_corner.values()),
        (PAPER + " on the corner", paper_corner.values()),
    )
    print("worst stiffness, predicted: " + "; ".join(f"{label} {worst(ps)}" for label, ps in sets))
    every = predict_parameters(nominal, plan.candidates, noise_mm=NOISE_MM)
    print(f"all {len(plan.candidates.load_cases)} candidates measured: worst stiffness {worst(every)}")
    for note in plan.notes:
        print(f"note: {note}")
    if args.draws <= 0:
        return

    truth = free_parameters(corner).values()
    params = free_parameters(nominal)
    start = time.perf_counter()
    runs = {}
    for label, loads, seed in (("plan", plan.loads, 1), (PAPER, paper, 2)):
        measurement, corner_loads = measured_at(corner, loads, seed)
        runs[label] = draws(measurement, corner_loads, nominal, truth, args.draws, seed)
    elapsed = time.perf_counter() - start
    print(f"\n{args.draws} draws at {NOISE_MM} mm on the corner perturbed with seed {args.seed}, each fitted "
          f"from the nominal model ({elapsed:.0f} s for {2 * args.draws} fits)")  # fmt: skip
    for label, (_, unconverged, failed) in runs.items():
        print(f"  {label}: {unconverged} fits did not converge, {failed} failed")
    print("RMSE over the draws (a stiffness: of the relative error of its compliance 1/k; 'ln k': of")
    print("ln k, the fit's coordinate), over the predicted 1-sigma on the nominal model and on the corner")
    print(f"{'parameter':<17} {'plan RMSE':>10} {'/ nominal':>9} {'/ corner':>8} {'ln k':>6} "
          f"{PAPER + ' RMSE':>15} {'/ nominal':>9} {'/ corner':>8} {'ln k':>6}")  # fmt: skip
    rmse: dict[str, dict[str, float]] = {label: {} for label in runs}
    for name in names:
        index = [k for k, p in enumerate(params.items) if p.entry == name]
        cells = []
        for label, nominal_prediction, corner_prediction in (
            ("plan", plan.parameter(name), on_corner[name]),
            (PAPER, plan.compared_parameter(name), paper_corner[name]),
        ):
            errors = runs[label][0][:, index]
            errors = errors[np.isfinite(errors).all(axis=1)]
            stiffness = corner_prediction.kind == "stiffness"
            value = root_mean_square(np.expm1(-errors) if stiffness else errors)  # k_true / k_fit - 1
            rmse[label][name] = value
            ratios = [
                value / (p.relative_sigma if stiffness else p.sigma)
                for p in (nominal_prediction, corner_prediction)
            ]
            log = f"{root_mean_square(errors) / corner_prediction.relative_sigma:.3f}" if stiffness else "-"
            shown = f"{100 * value:.3g}%" if stiffness else f"{value:.3g} mm"
            width = 10 if label == "plan" else 15
            cells.append(f"{shown:>{width}} {ratios[0]:>9.3f} {ratios[1]:>8.3f} {log:>6}")
        print(f"{name:<17} " + " ".join(cells))
    drawn = {label: max(stiff, key=lambda n: rmse[label][n]) for label in runs}
    said = (f"{label} {drawn[label]} {100 * rmse[label][drawn[label]]:.3g}%" for label in runs)
    print("worst stiffness (compliance), from the draws: " + "; ".join(said))
    for label in runs:
        k = next(k for k, p in enumerate(params.items) if p.entry == drawn[label])
        u = runs[label][0][:, k][np.isfinite(runs[label][0][:, k])]
        print(f"  {label}: ln(k_fit / k_true) of {drawn[label]}: mean {u.mean():+.3f}, median "
              f"{np.median(u):+.3f}, smallest {u.min():+.3f}, largest {u.max():+.3f}")  # fmt: skip


def root_mean_square(errors: np.ndarray) -> float:
    """sqrt(mean |e|^2) over the draws of errors (n, k) (the norm of each row: a hardpoint's 3D error)."""
    return float(np.sqrt(np.mean(np.sum(errors**2, axis=1))))


if __name__ == "__main__":
    main()
