"""The bump geometry and its 1-sigma against Exudyn's instant motion: the table of docs/suspension.md.

The pseudo-McPherson corner built and solved by Exudyn (``validation/exudyn_corner.py``) in the
paper's 9 load cases, identified by hardpoints with the built-in mcpherson's ``[suspension]``
table and a car's data (those of ``examples/suspension_check.py``). The truth is Exudyn's own: the
spindle's twist per mm of the wheel centre's lift from its solved poses at 4 kN +-2 N (rack 0),
by central differences, and the strut's axis and top mount from Exudyn's joint markers. Printed
per figure: the instant value; hardpoints' value without noise, its error and its truncation
estimate (what the finite bump steps cost, estimated on the identified linkage); and over noise
draws (0.02 mm per coordinate, each identified afresh, the noise estimated from the pose fits as
a user would) the root-mean-square error, the mean 1-sigma and the share of draws whose 95% error
(1.96 sigma) holds the instant value. ``tests/validation/test_exudyn_bump.py`` checks the table
and that docs/suspension.md quotes it.

Run: python validation/exudyn_bump.py [--draws 200] [--seed 20270]
"""

from __future__ import annotations

import argparse
import functools
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from exudyn_corner import (  # noqa: E402
    measurement_of,
    mechanism,
    noisy,
    paper_load_cases,
    simulate_corner,
    solved_poses,
)

import hardpoints as hp  # noqa: E402
from hardpoints.geometry import rotvecs_from_matrices  # noqa: E402
from hardpoints.io.model import read_model  # noqa: E402
from hardpoints.suspension import BUMP_KEYS, bump_figures, roll_centre  # noqa: E402

__all__ = ["DRAWS", "NOISE_MM", "SEED", "SHOWN", "STEP_N", "instant", "identified", "draws_of", "table"]

#: Noise draws, the CMM noise (mm, 1-sigma per coordinate) and the seed.
DRAWS = 200
NOISE_MM = 0.02
SEED = 20270
#: The tyre-force step of the instant truth (N) either side of the reference's 4 kN.
STEP_N = 2.0
#: A passenger car's data for the anti figures (as examples/suspension_check.py).
VEHICLE = {"wheelbase": 2700.0, "cg_height": 550.0, "brake_front_fraction": 0.7, "drive_front_fraction": 0.6}
#: The figures shown: the roll-centre height, then those of BUMP_KEYS a front corner has.
SHOWN = ("roll_centre_height_mm",) + tuple(k for k in BUMP_KEYS if k != "anti_squat_percent")


def spec() -> hp.suspension_spec.SuspensionSpec:
    """The built-in mcpherson's [suspension] table with the car's data."""
    return replace(read_model("mcpherson").suspension, **VEHICLE)


def instant(step_n: float = STEP_N) -> dict[str, float]:
    """Exudyn's instant bump geometry at the reference: the spindle's twist per mm of the wheel
    centre's lift by central differences of its solved poses at 4 kN +- ``step_n`` (rack 0); the
    strut's top mount and axis from Exudyn's markers in the reference."""
    wheel = spec()
    poses = solved_poses([(4000.0 - step_n, 0.0), (4000.0, 0.0), (4000.0 + step_n, 0.0)])
    b = poses.bodies.index("spindle")
    R, t = poses.R[:, b], poses.t[:, b]  # the chassis is Exudyn's ground
    R, t = R @ R[1].T, t - np.einsum("lij,j->li", R @ R[1].T, t[1])  # relative to the reference
    lift = (R @ wheel.wheel_centre + t)[:, 2]
    w = (rotvecs_from_matrices(R[2]) - rotvecs_from_matrices(R[0])) / (lift[2] - lift[0])
    v = (t[2] - t[0]) / (lift[2] - lift[0])
    corner = simulate_corner(paper_load_cases())
    strut = corner.truth["strut"]
    axis = strut.axis[corner.reference_index]
    line = (strut.location[corner.reference_index], axis if axis[2] > 0 else -axis)
    figures = {k: float(x) for k, x in bump_figures(w, v, wheel, line).items()}
    return {"roll_centre_height_mm": float(roll_centre(w, v, wheel)["height_mm"]), **figures}


def identified(points: np.ndarray | None = None) -> dict[str, tuple[float, float, float]]:
    """hardpoints' (value, 1-sigma, truncation) per shown figure from Exudyn's marks of the paper's 9
    load cases (or ``points``, a noisy copy of them), identified with the [suspension] table."""
    corner = simulate_corner(paper_load_cases())
    result = hp.identify(measurement_of(corner, points), replace(mechanism(), suspension=spec()))
    suspension = result.suspension
    assert suspension is not None and suspension.bump_geometry is not None  # a [suspension] table
    rolling, geometry = suspension.roll_centre, suspension.bump_geometry
    assert rolling is not None  # the bump cases are those at rack 0
    row = {"roll_centre_height_mm": (rolling.height_mm, rolling.sigma_mm, rolling.truncation_mm)}
    for key in SHOWN[1:]:
        row[key] = (geometry.figures[key], geometry.sigma[key], geometry.truncation[key])
    return row


def draws_of(draws: int = DRAWS, seed: int = SEED) -> tuple[np.ndarray, np.ndarray]:
    """The error against :func:`instant` and the 1-sigma (D, k) of each shown figure over ``draws``
    noisy copies of Exudyn's marks, each identified afresh (computed once per process: ``draws_of()``
    and ``draws_of(DRAWS, SEED)`` are one call of the cache, which ``lru_cache`` on this signature
    would key apart)."""
    return _draws_of(draws, seed)


@functools.lru_cache(maxsize=2)
def _draws_of(draws: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    corner = simulate_corner(paper_load_cases())
    truth = instant()
    rng = np.random.default_rng(seed)
    errors, sigmas = [], []
    for _ in range(draws):
        row = identified(noisy(corner.points, NOISE_MM, rng))
        errors.append([row[k][0] - truth[k] for k in SHOWN])
        sigmas.append([row[k][1] for k in SHOWN])
    return np.array(errors), np.array(sigmas)


def table(draws: int = DRAWS, seed: int = SEED) -> str:
    """The table of docs/suspension.md, as printed."""
    truth, clean = instant(), identified()
    error, sigma = draws_of(draws, seed)
    held = np.mean(np.abs(error) <= 1.96 * sigma, axis=0)
    lines = [
        f"Exudyn's corner, the paper's 9 load cases: the instant value (Exudyn, 4 kN +-{STEP_N:g} N); "
        f"without noise; over {draws} draws of {NOISE_MM} mm noise",
        f"{'figure':34s} {'instant':>11s} {'noise-free':>11s} {'error':>9s} {'truncation':>10s} "
        f"{'RMSE':>9s} {'1-sigma':>9s} {'95% held':>8s}",
    ]
    for k, key in enumerate(SHOWN):
        value, _, truncation = clean[key]
        rmse, spread = float(np.sqrt(np.mean(error[:, k] ** 2))), float(np.mean(sigma[:, k]))
        lines.append(
            f"{key:34s} {truth[key]:11.4f} {value:11.4f} {value - truth[key]:9.4f} {truncation:10.4f} "
            f"{rmse:9.4f} {spread:9.4f} {held[k]:8.1%}"
        )
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--draws", type=int, default=DRAWS)
    parser.add_argument("--seed", type=int, default=SEED)
    args = parser.parse_args(argv)
    print(table(args.draws, args.seed))


if __name__ == "__main__":
    main()
