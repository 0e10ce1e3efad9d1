"""Does the plan hold on a corner that is not the model it was made with? `docs/plan.md` quotes it.

    python examples/plan_check.py [--draws 200] [--seed 7]

1. ``hardpoints.plan.plan_load_cases`` plans 9 load cases of the built-in ``mcpherson`` within
   fz = 1000..7000 N, rack = -40..40 mm (a 7 x 7 grid) at 0.02 mm, criterion "worst".
2. The corner measured is ``hardpoints.fit.perturbed_model`` of it (every free hardpoint 3-8 mm
   off, every free stiffness 0.6-1.5x): the plan is only locally optimal.
3. The plan and the paper's 9 load cases are simulated on that corner and measured again and again
   with fresh 0.02 mm noise; each copy is identified by ``hardpoints.identify`` with the maximum
   likelihood (the ideal joints), which solves the ideal joints of the tree together
   (``fit_mechanism``), keeping a joint's pairwise fit in a draw where it is not determined
   together but is pairwise.

Printed per ideal joint: the bound the plan predicts (``together``: the tree's bound,
``hardpoints.likelihood.MechanismInformation``, as identify solves it), the plan's predicted sigma
(``sqrt trace C``, on the nominal model) and the bound on the perturbed corner, the RMSE over the
draws and RMSE / predicted sigma (and / the bound on the corner), and in how many draws identify
kept the joint's pairwise fit; then the tie-rod inner joint's 95% error (the largest semi-axis of
the 95% ellipsoid: predicted, and from the second moments of the draws' errors) for the plan and for
the paper's protocol; then the pairwise bound (each joint from its two parts alone, what the plan
predicted before identify solved the joints together) and the RMSE over it. Every measurement's
reference load case (its reporting frame) is the design load case, the frame of the truth.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

import hardpoints as hp
from hardpoints import io, sim
from hardpoints._stats import CHI2_95
from hardpoints.fit import perturbed_model
from hardpoints.joints import Params
from hardpoints.likelihood import IdealJoint, mechanism_cramer_rao_bound
from hardpoints.mechanism import Mechanism
from hardpoints.plan import (
    candidate_grid,
    paper_protocol,
    parse_input_ranges,
    plan_load_cases,
    predict_errors,
)

NOISE_MM = 0.02
PAPER = "paper's 9"
RANGES = "fz=1000:7000, rack=-40:40"


def measured_at(corner, loads):
    """The noise-free measurement of ``corner`` in the load cases ``loads`` and its truth: the
    candidate grid simulated, the load cases picked out. The reference load case is the one at the
    model's reference inputs (the simulation's, whose frame the truth is in), wherever it is in
    ``loads`` (the paper's 9 list it fifth)."""
    ranges = parse_input_ranges(RANGES, corner)
    simulation = sim.simulate(corner, fz=ranges["fz"], rack=ranges["rack"])
    grid = np.column_stack([simulation.inputs["fz"], simulation.inputs["rack"]])
    wanted = np.column_stack([loads.inputs["fz"], loads.inputs["rack"]])
    rows = [int(np.flatnonzero(np.all(np.isclose(grid, w, atol=1e-6), axis=1))[0]) for w in wanted]
    m = simulation.measurement
    labels = tuple(m.load_cases[r] for r in rows)
    reference = simulation.reference if simulation.reference in labels else labels[0]
    measurement = hp.Measurement(
        points=m.points[rows], load_cases=labels, parts=m.parts, marks=m.marks, reference=reference
    )
    return measurement, simulation.truth, simulation.mechanism


def draws(measurement, truth, mechanism, names, n, seed):
    """The maximum likelihood's errors over ``n`` noise draws (n, J, 3) mm, and per joint the draws
    where identify kept its pairwise fit (J,)."""
    ideal = Mechanism(name=mechanism.name, joints=tuple(j for j in mechanism.joints if j.name in names))
    rng = np.random.default_rng(seed)
    errors = np.zeros((n, len(names), 3))
    pairwise = np.zeros(len(names), dtype=int)
    for d in range(n):
        noisy = hp.Measurement(
            points=measurement.points + rng.normal(scale=NOISE_MM, size=measurement.points.shape),
            load_cases=measurement.load_cases,
            parts=measurement.parts,
            marks=measurement.marks,
            reference=measurement.reference,
        )
        result = hp.identify(noisy, ideal, noise_mm=NOISE_MM, estimator="maximum_likelihood")
        for j, name in enumerate(names):
            found = result.joint(name)
            errors[d, j] = found.location - truth.joint(name).location
            pairwise[j] += any("pairwise fit" in note and "kept" in note for note in found.notes)
    return errors, pairwise


def pairwise_bounds(model, loads, names):
    """Each joint's pairwise bound (its two parts alone, as ``fit_joint`` fits it: the plan's
    prediction before identify solved the joints together) on the noise-free marks of ``model`` in
    ``loads``: (3, 3) mm^2 by name."""
    measurement, truth, _ = measured_at(model, loads)
    reference = measurement.load_cases.index(measurement.reference)
    out = {}
    for name in names:
        joint = truth.joint(name)
        pick = [measurement.parts.index(p) for p in joint.parts]
        one = lambda v: None if v is None else np.asarray(v, dtype=float)[None]  # noqa: E731
        params = Params(one(joint.location), axis=one(joint.axis), axis2=one(joint.axis2))
        bound = mechanism_cramer_rao_bound(measurement.points[:, pick], joint.parts,
                                           [IdealJoint(name, joint.type, tuple(joint.parts))], {name: params},
                                           sigma_mm=NOISE_MM, reference=reference)  # fmt: skip
        out[name] = bound[name]
    return out


def error_95(covariance):
    return float(np.sqrt(CHI2_95[3] * np.linalg.eigvalsh(covariance)[-1]))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--draws", type=int, default=200)
    parser.add_argument("--seed", type=int, default=7, help="seed of the perturbed corner")
    args = parser.parse_args()
    nominal = io.read_model("mcpherson")
    start = time.perf_counter()
    plan = plan_load_cases(nominal, parse_input_ranges(RANGES, nominal), cases=9, noise_mm=NOISE_MM)
    planning = time.perf_counter() - start
    print(f"plan ({planning:.1f} s, {plan.evaluations} sets evaluated, {plan.exchanges} exchanges): "
          + ", ".join(plan.loads.load_cases))  # fmt: skip
    corner = perturbed_model(nominal, seed=args.seed)
    names = [p.name for p in plan.predicted if p.in_criterion]
    on_corner = {p.name: p for p in predict_errors(corner, plan.loads, noise_mm=NOISE_MM)}
    paper = paper_protocol(nominal)
    paper_corner = {p.name: p for p in predict_errors(corner, paper, noise_mm=NOISE_MM)}
    start = time.perf_counter()
    errors, kept_pairwise = draws(*measured_at(corner, plan.loads), names, args.draws, 1)
    paper_errors, paper_pairwise = draws(*measured_at(corner, paper), names, args.draws, 2)
    elapsed = time.perf_counter() - start
    print(f"\n{args.draws} draws at {NOISE_MM} mm on the corner perturbed with seed {args.seed} "
          f"({elapsed:.0f} s): the plan's load cases, maximum likelihood")  # fmt: skip
    print(f"{'joint':<15} {'bound':<9} {'predicted sigma':>15} {'on the corner':>13} {'RMSE':>9} "
          f"{'RMSE/predicted':>14} {'/on the corner':>14} {'kept pairwise':>13}")  # fmt: skip
    for j, name in enumerate(names):
        predicted = plan.joint(name).sigma_mm
        rmse = float(np.sqrt(np.mean(np.sum(errors[:, j] ** 2, axis=1))))
        corner_sigma = on_corner[name].sigma_mm
        print(f"{name:<15} {plan.joint(name).bound:<9} {predicted:>15.4g} {corner_sigma:>13.4g} {rmse:>9.4g} "
              f"{rmse / predicted:>14.3f} {rmse / corner_sigma:>14.3f} {kept_pairwise[j]:>13d}")  # fmt: skip
    j = names.index("tie_rod_inner")
    print(f"\ntie_rod_inner, 95% error (mm): predicted ({plan.joint('tie_rod_inner').bound} bound, nominal "
          "model), on the corner, from the draws; draws where identify kept its pairwise fit")  # fmt: skip
    rows = [
        ("plan", plan.joint("tie_rod_inner"), on_corner["tie_rod_inner"], errors[:, j], kept_pairwise[j]),
        (PAPER, plan.compared_joint("tie_rod_inner"), paper_corner["tie_rod_inner"], paper_errors[:, j],
         paper_pairwise[j]),
    ]  # fmt: skip
    drawn = {}
    for label, predicted, corner_prediction, e, kept in rows:
        drawn[label] = error_95(np.cov(e.T, bias=True) + np.outer(e.mean(0), e.mean(0)))
        figures = (predicted.error_95_mm, corner_prediction.error_95_mm, drawn[label])
        print(f"  {label:<10} " + " ".join(f"{x:8.3g}" for x in figures) + f" {kept:8d}")
    print(f"  paper / plan: predicted {rows[1][1].error_95_mm / rows[0][1].error_95_mm:.2f}x, "
          f"from the draws {drawn[PAPER] / drawn['plan']:.2f}x")  # fmt: skip
    # information only adds: no set drawn from the candidates does better than all of them at once
    grid = candidate_grid(nominal, parse_input_ranges(RANGES, nominal))
    every = {p.name: p for p in predict_errors(nominal, grid, noise_mm=NOISE_MM)}["tie_rod_inner"]
    gain = rows[1][1].error_95_mm / every.error_95_mm
    n_all, n_plan = len(grid.load_cases), len(plan.loads.load_cases)
    print(f"  all {n_all} candidates at once: predicted {every.error_95_mm:.3g}, {PAPER} / all {gain:.2f}x: "
          f"the most any {n_plan} of them can gain")  # fmt: skip
    alone = pairwise_bounds(nominal, plan.loads, names)
    paper_alone = pairwise_bounds(nominal, paper, ["tie_rod_inner"])["tie_rod_inner"]
    print("\nthe pairwise bound (each joint from its two parts alone), nominal model: sigma, RMSE / sigma")
    for j, name in enumerate(names):
        sigma = float(np.sqrt(np.trace(alone[name])))
        rmse = float(np.sqrt(np.mean(np.sum(errors[:, j] ** 2, axis=1))))
        print(f"  {name:<15} {sigma:>9.4g} {rmse / sigma:>7.3f}")
    plan_95, paper_95 = error_95(alone["tie_rod_inner"]), error_95(paper_alone)
    print(f"  tie_rod_inner, 95% error: plan {plan_95:.3g}, {PAPER} {paper_95:.3g}, paper / plan "
          f"{paper_95 / plan_95:.2f}x")  # fmt: skip


if __name__ == "__main__":
    main()
