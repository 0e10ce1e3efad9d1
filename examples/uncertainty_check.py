"""Is the reported uncertainty honest? Coverage of the 95% regions, first order against Monte Carlo.

    python examples/uncertainty_check.py [--draws 2000] [--noise 0.025]

For every joint type, one exact two-part construction (hardpoints.testing; an elastic joint and a
strut move there as a ball joint and a sphere-on-line joint: the constructions are exact) is
measured again and again with fresh Gaussian noise; each copy is identified, and the script counts how
often the true location lies in the reported 95% ellipsoid (and the true axis in the 95% cone).
Then, on one noisy copy, it compares the first-order principal sigmas with those of a Monte
Carlo re-run of 3000 draws. It checks the closed form's (``estimator="closed_form"``, named: the
Monte Carlo check re-runs it); the maximum likelihood's coverage is tests/joints/test_likelihood.py's.
"""

from __future__ import annotations

import argparse

import numpy as np

import hardpoints as hp
from hardpoints.joints import JOINT_TYPES
from hardpoints.result import CHI2_95
from hardpoints.testing import two_part_scene

KINDS = list(JOINT_TYPES)

#: The estimator whose first-order uncertainty this checks (the Monte Carlo check re-runs it).
CLOSED = "closed_form"


def true_point(kind, truth, measurement):
    if truth["location"] is None:
        return None
    if JOINT_TYPES[kind].location_on_axis:  # identify reports the axis point nearest the marks' centroid
        u = truth["axis"]
        centroid = measurement.points[measurement.reference_index].reshape(-1, 3).mean(axis=0)
        return truth["location"] + ((centroid - truth["location"]) @ u) * u
    return truth["location"]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--draws", type=int, default=2000)
    parser.add_argument("--noise", type=float, default=0.025, help="mark noise, mm")
    args = parser.parse_args()
    print(f"noise {args.noise} mm, {args.draws} draws per joint type, 9 load cases, 4 marks per part")
    header = f"{'type':<24} {'location in 95% ellipsoid':>26} {'axis in 95% cone':>18}"
    print(header + "   first order vs Monte Carlo")
    for kind in KINDS:
        base, mechanism, truth = two_part_scene(kind, np.random.default_rng(100))
        rng = np.random.default_rng(200)
        inside = cone = 0
        for _ in range(args.draws):
            points = base.points + rng.normal(scale=args.noise, size=base.points.shape)
            noisy = hp.Measurement(points, base.load_cases, base.parts, base.marks)
            joint = hp.identify(noisy, mechanism, noise_mm=args.noise, estimator=CLOSED).joints[0]
            target = true_point(kind, truth, noisy)
            if target is not None:
                d = joint.location - target
                inside += d @ np.linalg.solve(joint.covariance_mm2, d) <= CHI2_95[3]
            if truth["axis"] is not None:
                angle = np.degrees(np.arccos(min(1.0, abs(joint.axis @ truth["axis"]))))
                cone += angle <= joint.uncertainty.axis_cone_95_deg
        location = f"{inside / args.draws:.1%}" if truth["location"] is not None else "-"
        axis = f"{cone / args.draws:.1%}" if truth["axis"] is not None else "-"
        points = base.points + rng.normal(scale=args.noise, size=base.points.shape)
        noisy = hp.Measurement(points, base.load_cases, base.parts, base.marks)
        checked = hp.identify(
            noisy, mechanism, noise_mm=args.noise, estimator=CLOSED, monte_carlo=3000, seed=1
        ).joints[0]
        if checked.location is not None:
            first = np.sqrt(np.linalg.eigvalsh(checked.covariance_mm2))[::-1]
            sampled = np.sqrt(np.linalg.eigvalsh(checked.monte_carlo.covariance_mm2))[::-1]
            ratio = ", ".join(f"{s / f:.3f}" for f, s in zip(first, sampled))
            agreement = f"sigma MC/FO {ratio}"
        else:
            agreement = ""
        if checked.axis_sigma_deg is not None:
            agreement += f"  axis MC/FO {checked.monte_carlo.axis_sigma_deg / checked.axis_sigma_deg:.3f}"
        print(f"{kind:<24} {location:>26} {axis:>18}   {agreement}")


if __name__ == "__main__":
    main()
