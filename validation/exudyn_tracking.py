"""A tracking-like sweep of the Exudyn corner: many small motions at tracking noise (issue 18, aim b).

The corner of ``exudyn_corner.py`` solved by Exudyn over ``n`` positions near the design load: the
reference (4000 N, rack centred) and ``n - 1`` positions of a sine sweep, tyre force 4000 +- 600 N
(3 periods) and rack +-6 mm (5 periods), a few degrees of motion. Every mark gets Gaussian noise
(0.2 mm, a tracker's) in each draw; ``hardpoints.identify`` finds the ideal joints with each
estimator.

The yardstick is the Cramer-Rao bound at Exudyn's truth (:func:`bound_at_truth`: the information of
the noise-free marks, poses and joint; no estimate enters it), not the covariance an estimator
reports. Per joint and estimator the table prints:

- ``median``: the median error |e| (mm) over the draws;
- ``bound median``: the median of |e| for e ~ N(0, C), C the bound at the truth (by simulation,
  :data:`BOUND_SAMPLES` samples), and ``ratio`` of the two (the aim: at most 1.1);
- ``shift/sigma``: the mean error in units of the bound's sigma along it, ``sqrt(m^T C^-1 m)`` (the
  aim: under 1/3; over D draws an unbiased estimator shows about ``sqrt(3 / D)``, the norm of
  the mean of D standard normal 3-vectors);
- ``inside``: the draws whose truth lies in the estimate's own 95% ellipsoid (the aim: 93-97%),
  of those where the estimate says it is determined; ``undet.``: the draws where it says the data
  do not determine the joint (no region).

Run ``python validation/exudyn_tracking.py [--positions N] [--draws D] [--noise MM]`` (``--bounds``:
only each joint's bound at the truth, its principal 1-sigma, in a second; ``--shares [--paper]``: the
maximum likelihood's noise share of each joint in one draw); the table in
``docs/validation.md`` is its output and is not re-run by CI (minutes of maximum likelihood).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from exudyn_corner import (  # noqa: E402
    IDEAL_JOINTS,
    JOINTS,
    REFERENCE,
    Corner,
    measurement_of,
    mechanism,
    noisy,
    simulate_corner,
)

__all__ = [
    "POSITIONS",
    "DRAWS",
    "NOISE_MM",
    "SEED",
    "sweep_load_cases",
    "bound_at_truth",
    "bound_table",
    "share_table",
    "draws",
    "table",
]

POSITIONS = 2000
DRAWS = 8
NOISE_MM = 0.2
SEED = 7
ESTIMATORS = ("closed_form", "maximum_likelihood")

#: Samples of N(0, C) for the median of |e| the bound predicts.
BOUND_SAMPLES = 200_000

#: chi-square(3) 95% quantile: the 95% ellipsoid.
CHI2_3_95 = 7.814727903251178


def sweep_load_cases(positions: int = POSITIONS) -> list[tuple[float, float]]:
    """The reference and ``positions - 1`` positions of the sweep: (tyre force N, rack mm)."""
    t = np.linspace(0.0, 1.0, positions - 1)
    fz = 4000.0 + 600.0 * np.sin(2 * np.pi * 3 * t) + 1e-3 * np.arange(positions - 1)  # distinct labels
    rack = 6.0 * np.sin(2 * np.pi * 5 * t + 0.7)
    return [REFERENCE] + [(round(float(a), 4), round(float(b), 5)) for a, b in zip(fz, rack, strict=True)]


def bound_at_truth(corner: Corner, name: str, noise_mm: float) -> np.ndarray:
    """The Cramer-Rao bound (3, 3) mm^2 of joint ``name``'s location at Exudyn's truth.

    The parts' shapes are their noise-free marks of the reference load case (so their frames are
    the world frame there), the poses fitted to the noise-free marks (exact to Exudyn's tolerance),
    the joint Exudyn's.
    """
    from hardpoints.joints import Params
    from hardpoints.kinematics import fit_poses
    from hardpoints.likelihood import cramer_rao_bound

    kind, parts = JOINTS[name]
    ref = corner.reference_index
    marks = corner.points[:, [corner.parts.index(p) for p in parts]]
    fit = fit_poses(marks[ref][None], marks, np.ones(marks.shape[:3], dtype=bool))
    (R1, R2), (t1, t2) = np.moveaxis(fit.R_world_part, 1, 0), np.moveaxis(fit.t_world_part, 1, 0)
    R_1_2 = np.swapaxes(R1, 1, 2) @ R2
    t_1_2 = np.einsum("lji,lj->li", R1, t2 - t1)
    truth = corner.truth[name]
    axis = None if truth.axis is None else truth.axis[ref][None]
    params = Params(truth.location[ref][None], axis=axis)
    bound = cramer_rao_bound(kind, marks[ref], R1, t1, R_1_2, t_1_2, params, sigma_mm=noise_mm, reference=ref)
    return bound.covariance.block("location")


def predicted_median(C: np.ndarray, seed: int = 0) -> float:
    """The median of |e| for e ~ N(0, C) (mm), by simulation."""
    e = np.random.default_rng(seed).multivariate_normal(np.zeros(3), C, size=BOUND_SAMPLES)
    return float(np.median(np.linalg.norm(e, axis=1)))


def draws(corner: Corner, estimator: str, n_draws: int, noise_mm: float, seed: int) -> dict[str, dict]:
    """Per ideal joint: errors (D, 3) mm and reported covariances (D, 3, 3) mm^2 (NaN: not determined)."""
    import hardpoints as hp

    rng = np.random.default_rng(seed)
    ref = corner.reference_index
    out: dict[str, dict] = {n: {"error": [], "covariance": []} for n in IDEAL_JOINTS}
    for _ in range(n_draws):
        measurement = measurement_of(corner, noisy(corner.points, noise_mm, rng))
        result = hp.identify(measurement, mechanism(IDEAL_JOINTS), estimator=estimator, noise_mm=noise_mm)
        for joint in result.joints:
            out[joint.name]["error"].append(joint.location - corner.truth[joint.name].location[ref])
            out[joint.name]["covariance"].append(np.asarray(joint.covariance_mm2, dtype=float))
    return {n: {k: np.array(v) for k, v in row.items()} for n, row in out.items()}


def table(
    positions: int = POSITIONS, n_draws: int = DRAWS, noise_mm: float = NOISE_MM, seed: int = SEED
) -> str:
    """The table of the module docstring, as text."""
    corner = simulate_corner(sweep_load_cases(positions))
    lines = [
        f"Exudyn corner, tracking sweep: {positions} positions (Fz 4000 +- 600 N, rack +- 6 mm), "
        f"{noise_mm} mm noise, {n_draws} draws (seed {seed}); bound: the Cramer-Rao bound at Exudyn's truth; "
        f"shift/sigma of an unbiased estimator: about sqrt(3 / draws) = {np.sqrt(3 / n_draws):.2f}",
        f"{'joint':<14} {'estimator':<19} {'median':>8} {'bound median':>12} {'ratio':>6} "
        f"{'shift/sigma':>11} {'inside':>7} {'undet.':>6} {'s/draw':>6}",
    ]
    bounds = {n: bound_at_truth(corner, n, noise_mm) for n in IDEAL_JOINTS}
    for estimator in ESTIMATORS:
        start = time.perf_counter()
        rows = draws(corner, estimator, n_draws, noise_mm, seed)
        seconds = (time.perf_counter() - start) / n_draws
        for name in IDEAL_JOINTS:
            e, covs, C = rows[name]["error"], rows[name]["covariance"], bounds[name]
            median = float(np.median(np.linalg.norm(e, axis=1)))
            bound_median = predicted_median(C)
            m = e.mean(axis=0)
            shift = float(np.sqrt(m @ np.linalg.solve(C, m)))
            determined = np.isfinite(covs).all(axis=(1, 2))
            inside = sum(
                float(x @ np.linalg.solve(c, x)) <= CHI2_3_95 for x, c in zip(e[determined], covs[determined])
            )
            lines.append(
                f"{name:<14} {estimator:<19} {median:8.3f} {bound_median:12.3f} {median / bound_median:6.2f} "
                f"{shift:11.2f} {f'{inside}/{int(determined.sum())}':>7} {int((~determined).sum()):>6} "
                f"{seconds:6.1f}"
            )
    return "\n".join(lines)


def bound_table(positions: int = POSITIONS, noise_mm: float = NOISE_MM) -> str:
    """Each ideal joint's bound at the truth: its principal 1-sigma (mm), largest first (no draws)."""
    corner = simulate_corner(sweep_load_cases(positions))
    lines = [
        f"Cramer-Rao bound at Exudyn's truth, {positions} positions, {noise_mm} mm: principal 1-sigma (mm)"
    ]
    for name in IDEAL_JOINTS:
        sigma = np.sqrt(np.maximum(np.linalg.eigvalsh(bound_at_truth(corner, name, noise_mm)), 0.0))[::-1]
        lines.append(f"{name:<14} " + " ".join(f"{s:8.3f}" for s in sigma))
    return "\n".join(lines)


def share_table(
    positions: int = POSITIONS, noise_mm: float = NOISE_MM, seed: int = SEED, paper: bool = False
) -> str:
    """The maximum likelihood's ``noise_share`` of each ideal joint in one draw (the share of its
    information that the noise of the per-load-case unknowns makes; above ``NOISE_SHARE`` the fit
    says the joint is not determined), on the sweep or (``paper``) the paper's 9 load cases."""
    from exudyn_corner import paper_load_cases

    from hardpoints.likelihood import NOISE_SHARE, fit_joint

    corner = simulate_corner(paper_load_cases() if paper else sweep_load_cases(positions))
    points = noisy(corner.points, noise_mm, np.random.default_rng(seed))
    where = "the paper's 9 load cases" if paper else f"{positions} positions"
    lines = [
        f"noise share of the ML fit (not determined above {NOISE_SHARE}), {where}, {noise_mm} mm, seed {seed}"
    ]
    for name in IDEAL_JOINTS:
        kind, parts = JOINTS[name]
        marks = points[:, [corner.parts.index(p) for p in parts]]
        fit = fit_joint(kind, marks, sigma_mm=noise_mm, reference=corner.reference_index, covariances=False)
        lines.append(
            f"{name:<14} {fit.noise_share:8.4f} {'determined' if fit.determined else 'not determined'}"
        )
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n", 1)[0])
    parser.add_argument("--positions", type=int, default=POSITIONS)
    parser.add_argument("--draws", type=int, default=DRAWS)
    parser.add_argument("--noise", type=float, default=NOISE_MM)
    parser.add_argument("--seed", type=int, default=SEED)
    parser.add_argument("--bounds", action="store_true", help="print only the bounds at the truth (no draws)")
    parser.add_argument("--shares", action="store_true", help="print only the ML's noise shares (one draw)")
    parser.add_argument("--paper", action="store_true", help="with --shares: the paper's 9 load cases")
    args = parser.parse_args(argv)
    if args.shares:
        print(share_table(args.positions, args.noise, args.seed, args.paper))
    elif args.bounds:
        print(bound_table(args.positions, args.noise))
    else:
        print(table(args.positions, args.draws, args.noise, args.seed))


if __name__ == "__main__":
    main()
