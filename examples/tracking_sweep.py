"""A long sweep as optical tracking records it: time of a 10 000-frame identification, and how
honest the 95% bounds stay at tracking noise.

    python examples/tracking_sweep.py [--frames 10000] [--seeds 10] [--noise-mm 0.2]

The pseudo-McPherson corner (``hardpoints.testing``, rigid kinematics: every joint exact) swept
continuously (``sweep_positions``: 3 wheel-travel cycles of +-30 mm over 1 rack cycle of +-40 mm),
with Gaussian mark noise of a few tenths of a millimetre. First one identification of
``--frames`` frames with the full first-order uncertainty, timed; then ``--seeds`` sweeps of 2 000
frames, for each joint: the mean error over the seeds (the bias), the rms error, the median
``error_95_mm``, how often the true joint lies within it, and in how many seeds the Monte Carlo
check (20 draws) flags its estimate as biased. ``docs/c3d.md`` quotes what this prints. All of it
in closed form (``estimator="closed_form"``, named: the Monte Carlo check re-runs the closed form,
and its bias at tracking noise is what this shows; the default is the maximum likelihood).
"""

from __future__ import annotations

import argparse
import time

import numpy as np

import hardpoints as hp
from hardpoints.testing import pseudo_mcpherson, sweep_positions

#: The estimator this shows (and that the Monte Carlo check re-runs).
CLOSED = "closed_form"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=10_000)
    parser.add_argument("--seeds", type=int, default=10)
    parser.add_argument("--noise-mm", type=float, default=0.2)
    args = parser.parse_args()

    travel, rack = sweep_positions(args.frames)
    scene = pseudo_mcpherson(
        np.random.default_rng(0), noise_mm=args.noise_mm, travel=travel, rack_travel=rack
    )
    start = time.perf_counter()
    result = hp.identify(scene.measurement, scene.mechanism, estimator=CLOSED)
    seconds = time.perf_counter() - start
    assert all(j.uncertainty is not None for j in result.joints)
    print(
        f"{args.frames} frames, 7 joints, {args.noise_mm} mm noise: identify with the first-order "
        f"uncertainty in {seconds:.2f} s"
    )

    travel, rack = sweep_positions(2000)
    rows: dict[str, list[tuple[np.ndarray, float, bool]]] = {}
    for seed in range(args.seeds):
        scene = pseudo_mcpherson(
            np.random.default_rng(seed), noise_mm=args.noise_mm, travel=travel, rack_travel=rack
        )
        result = hp.identify(scene.measurement, scene.mechanism, estimator=CLOSED, monte_carlo=20, seed=seed)
        for joint in result.joints:
            error = joint.location - scene.truth[joint.name]["location"]
            flagged = any("biases the estimate" in note for note in joint.notes)
            rows.setdefault(joint.name, []).append((error, joint.error_95_mm, flagged))
    print(f"2000 frames, {args.noise_mm} mm noise, {args.seeds} seeds (errors in mm)")
    print(
        f"{'joint':<15}{'|mean error|':>13}{'rms error':>11}{'median error_95':>17}{'within':>8}"
        f"{'flagged biased':>16}"
    )
    for name, values in rows.items():
        errors = np.array([e for e, _, _ in values])
        bounds = np.array([b for _, b, _ in values])
        flags = sum(f for _, _, f in values)
        norms = np.linalg.norm(errors, axis=1)
        print(
            f"{name:<15}{np.linalg.norm(errors.mean(axis=0)):>13.3f}{np.sqrt(np.mean(norms**2)):>11.3f}"
            f"{np.median(bounds):>17.3f}{np.mean(norms <= bounds):>8.0%}{f'{flags} of {len(values)}':>16}"
        )


if __name__ == "__main__":
    main()
