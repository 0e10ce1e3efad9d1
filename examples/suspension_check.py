"""The mcpherson model's suspension characteristics, noise-free and at 0.02 mm (docs/suspension.md).

Run: python examples/suspension_check.py [--seed 0]
"""

from __future__ import annotations

import argparse

import hardpoints as hp
from hardpoints import sim
from hardpoints.io.model import read_model


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    model = read_model("mcpherson")
    rows = {}
    for noise in (0.0, 0.02):
        simulation = sim.simulate(
            model, fz=[1000.0, 4000.0, 7000.0], rack=[-40.0, 0.0, 40.0], noise_mm=noise, seed=args.seed
        )
        corner = hp.identify(simulation.measurement, simulation.mechanism).suspension
        assert corner is not None  # the model has a [suspension] table
        rows[noise] = corner
    print(rows[0.0].steer_axis_source)
    print(f"{'figure':28s} {'noise-free':>12s} {'0.02 mm':>12s} {'1-sigma':>10s}")
    noisy = rows[0.02]
    for key, value in rows[0.0].reference.items():
        print(f"{key:28s} {value:12.4f} {noisy.reference[key]:12.4f} {noisy.reference_sigma[key]:10.4f}")
    clean, rolling = rows[0.0].roll_centre, noisy.roll_centre
    assert clean is not None and rolling is not None  # the labels give the load cases of equal rack travel
    figures = f"{clean.height_mm:12.4f} {rolling.height_mm:12.4f} {rolling.sigma_mm:10.4f}"
    print(f"{'roll_centre_height_mm':28s} {figures}")


if __name__ == "__main__":
    main()
