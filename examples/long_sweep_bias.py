"""Where first order stops: the errors-in-variables bias of a long sweep with small rotations.

    python examples/long_sweep_bias.py [--draws 600]

A ball joint between two parts (``hardpoints.testing.two_part_scene``, 4 marks each, 0.025 mm
noise), measured in N load cases whose relative rotations reach 3 or 10 degrees. For each case
the script draws noisy copies of the exact marks, re-solves the joint in a batch (its own solver)
and prints: the bias of the estimates (their mean minus the truth), the first-order 1-sigma of
one noisy copy, the scatter of the copies over that 1-sigma, and how often the truth lies inside
the first-order 95% ellipsoid. The least-squares estimator is biased by the noise of the relative
motions it works on (errors in variables); the bias does not shrink with N while the 1-sigma
does, so with small rotations and many load cases the 95% region becomes optimistic.
``docs/design.md`` quotes what this prints.
"""

from __future__ import annotations

import argparse

import numpy as np

import hardpoints as hp
from hardpoints.joints import JOINT_TYPES
from hardpoints.kinematics import relative_motion
from hardpoints.pipeline import fit_part_poses, joint_problem
from hardpoints.result import CHI2_95
from hardpoints.testing import two_part_scene
from hardpoints.uncertainty import monte_carlo_poses

NOISE_MM = 0.025


def figures(n_cases: int, max_angle_deg: float, draws: int) -> tuple[float, np.ndarray, float, float]:
    """|bias| (mm), first-order principal 1-sigma (3,) mm, scatter / first order, 95% coverage."""
    base, mechanism, truth = two_part_scene(
        "spherical", np.random.default_rng(7), n_cases=n_cases, max_angle_deg=max_angle_deg
    )
    spec, parts = mechanism.joints[0], mechanism.parts
    motion, context = joint_problem(spec, base, fit_part_poses(base, parts, []), parts, NOISE_MM)
    kind = JOINT_TYPES["spherical"]
    rng = np.random.default_rng(1)
    noisy = hp.Measurement(
        base.points + rng.normal(scale=NOISE_MM, size=base.points.shape),
        base.load_cases,
        base.parts,
        base.marks,
    )
    # the closed form's first order (its bias is the subject; the maximum likelihood's is not)
    covariance = (
        hp.identify(noisy, mechanism, noise_mm=NOISE_MM, estimator="closed_form").joints[0].covariance_mm2
    )
    used = np.isfinite(base.points).all(axis=-1)
    found = []
    for start in range(0, draws, 200):
        R, t = monte_carlo_poses(
            base.points, used, base.reference_index, NOISE_MM, min(200, draws - start), rng
        )
        R_1_2, t_1_2 = relative_motion(R[:, :, 0], t[:, :, 0], R[:, :, 1], t[:, :, 1])
        found.append(kind.solve(R_1_2, t_1_2, context).location)
    found = np.concatenate(found)
    d = found - truth["location"]
    inside = float(np.mean(np.einsum("ki,ij,kj->k", d, np.linalg.inv(covariance), d) <= CHI2_95[3]))
    sigma = np.sqrt(np.linalg.eigvalsh(covariance))
    scatter = np.sqrt(np.linalg.eigvalsh(np.cov(found, rowvar=False)))
    return float(np.linalg.norm(d.mean(axis=0))), sigma, float(np.mean(scatter / sigma)), inside


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--draws", type=int, default=600)
    args = parser.parse_args()
    print(f"ball joint, {NOISE_MM} mm noise, {args.draws} noisy copies per case")
    print(f"{'load cases':>10} {'rotations':>10} {'|bias| mm':>10} {'1-sigma mm (first order)':>26} "
          f"{'scatter/1-sigma':>16} {'in 95% ellipsoid':>17}")  # fmt: skip
    for n_cases in (500, 2000):
        for angle in (3.0, 10.0):
            bias, sigma, ratio, inside = figures(n_cases, angle, args.draws)
            shown = " ".join(f"{s:.3f}" for s in sigma)
            print(f"{n_cases:>10} {angle:>8.0f} deg {bias:>10.4f} {shown:>26} {ratio:>16.2f} {inside:>17.1%}")


if __name__ == "__main__":
    main()
