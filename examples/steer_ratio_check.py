"""The steer ratio and the camber per rack of the mcpherson, their sigma against the scatter of noisy draws.

The paper's 9 load cases (docs/suspension.md, "Curves"), identified afresh in each draw as a user
would (``hp.identify``, the noise estimated from the pose fits): the secant (the line through the
three steering cases at rack -40, 0, +40 mm, the fit's slope at the reference) and the tangent (the
identified joints' linkage steered by its rack, the wheel centre's height held), noise-free and over
draws of 0.02 mm of noise: the root-mean-square error against the noise-free value, the
root-mean-square of the stated 1-sigma over the draws that state one (the others: the rack joint
has no first-order covariance, the data do not determine it), and their ratio. Beside them,
the true tangents: the model's own hardpoints as a linkage (the height held, as the tangent is
defined) and the simulator's elastic corner at 4 kN, rack +-0.01 mm (the load held).

Run: python examples/steer_ratio_check.py [--draws 100] [--seed 0]
"""

from __future__ import annotations

import argparse

import numpy as np

import hardpoints as hp
from hardpoints import sim
from hardpoints.io.model import read_model
from hardpoints.suspension import _Steered, _steered, wheel_angles

#: The curves against the rack travel.
KEYS = ("steer_ratio_deg_per_mm", "camber_per_rack_deg_per_mm")
#: The paper's load cases.
FZ, RACK = [1000.0, 4000.0, 7000.0], [-40.0, 0.0, 40.0]
#: The rack joint: the inner tie-rod joint.
RACK_JOINT = "tie_rod_inner"


def figures(model, noise: float, seed: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(secant, its sigma, tangent, its sigma) (2, 4) of :data:`KEYS`, from one identification, and
    the rack joint's location (3,) and covariance (3, 3) (NaN where not computed)."""
    simulation = sim.simulate(model, fz=FZ, rack=RACK, noise_mm=noise, seed=seed)
    result = hp.identify(simulation.measurement, simulation.mechanism)
    corner = result.suspension
    assert corner is not None  # the model has a [suspension] table
    rows = []
    for key in KEYS:
        curve = corner.curves[key]
        assert curve is not None  # the three steering cases give both curves
        rows.append((curve.slope, curve.sigma, curve.tangent, curve.tangent_sigma))
    rack = result.joint(RACK_JOINT)
    assert rack.location is not None
    covariance = rack.covariance_mm2 if rack.covariance_mm2 is not None else np.full((3, 3), np.nan)
    return np.array(rows), np.asarray(rack.location, dtype=float), covariance


def simulator_tangents(model) -> np.ndarray:
    """The elastic corner's steer and camber per mm of rack at 4 kN, central differences at +-0.01 mm."""
    h = 0.01
    simulation = sim.simulate(model, fz=[4000.0], rack=[-h, 0.0, h])
    b = simulation.model.body_names.index("spindle")
    R = simulation.equilibrium.R_g_b[:, b]
    camber, _, heading = wheel_angles(R @ R[1].T, model.suspension)
    return np.array([heading[2] - heading[0], camber[2] - camber[0]]) / (2 * h)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--draws", type=int, default=100)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    model = read_model("mcpherson")
    clean, clean_location, _ = figures(model, 0.0, 0)
    runs = [figures(model, 0.02, args.seed + 1000 + k) for k in range(args.draws)]
    draws = np.array([run[0] for run in runs])
    truth = sim.simulate(model, fz=FZ, rack=RACK).truth
    steered = _steered(truth, "chassis", model.suspension, (np.eye(3), np.zeros(3)))
    assert isinstance(steered, _Steered)  # the model's hardpoints make a linkage the rack steers
    linkage = steered.tangents(model.suspension)
    elastic = simulator_tangents(model)
    print(
        f"mcpherson, the paper's 9 load cases identified: noise-free, and over {args.draws} draws of "
        "0.02 mm noise the root-mean-square error against it and the root-mean-square 1-sigma"
    )
    header = ("noise-free", "mean error", "RMSE", "1-sigma", "ratio", "stated")
    print(f"{'figure (deg/mm)':38s} " + " ".join(f"{h:>10s}" for h in header))
    for i, key in enumerate(KEYS):
        for j, kind in ((0, "secant"), (2, "tangent")):
            value, sigma = draws[:, i, j], draws[:, i, j + 1]
            stated = np.isfinite(sigma)
            error = value[stated] - clean[i, j]
            rmse = float(np.sqrt(np.mean(error**2)))
            rms_sigma = float(np.sqrt(np.mean(sigma[stated] ** 2)))
            numbers = (clean[i, j], error.mean(), rmse, rms_sigma)
            cells = " ".join(f"{x:10.5f}" for x in numbers) + f" {rms_sigma / rmse:10.2f}"
            print(f"{key + ' ' + kind:38s} {cells} {f'{stated.mean():.0%}':>10s}")
    errors = np.array([run[1] - clean_location for run in runs])
    covariances = np.array([run[2] for run in runs])
    stated = np.isfinite(covariances).all(axis=(1, 2))
    whitened = np.linalg.solve(covariances[stated], errors[stated][..., None])[..., 0]
    z2 = np.einsum("ni,ni->n", errors[stated], whitened)
    print(
        f"joint {RACK_JOINT!r} over the {stated.sum()} draws that state its covariance: along X the "
        f"root-mean-square error {np.sqrt(np.mean(errors[stated, 0] ** 2)):.1f} mm for a 1-sigma of "
        f"{np.sqrt(np.mean(covariances[stated, 0, 0])):.1f} mm; its z^2 averages {z2.mean():.2f} (3 when "
        "the covariance holds)"
    )
    print(
        f"true tangents (steer, camber per rack): the model's hardpoints as a linkage, the height held: "
        f"{linkage[0][0]:.5f}, {linkage[0][1]:.5f}; the simulator's elastic corner at 4 kN, the load "
        f"held: {elastic[0]:.5f}, {elastic[1]:.5f}"
    )


if __name__ == "__main__":
    main()
