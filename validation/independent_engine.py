"""hardpoints against Exudyn's pseudo-McPherson corner: the table of docs/validation.md.

Run ``python validation/independent_engine.py`` (from the repository root, with Exudyn installed).
For every joint it prints the error against Exudyn's truth without noise, and over noise draws
(0.02 mm per coordinate, the paper's 9 load cases, the noise estimated from the pose fits as a
user would) the RMSE, the predicted 1-sigma (``sqrt(mean tr C)``) and the share of draws whose
95% region holds the truth, for the closed form and the maximum likelihood; for the elastic
joints also the result's own bound ``error_95_mm`` (with its model error) and its coverage.
``tests/validation/test_validation_doc.py`` checks that docs/validation.md quotes it.
"""

from __future__ import annotations

import argparse
import functools
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from exudyn_corner import (  # noqa: E402
    IDEAL_JOINTS,
    JOINTS,
    measurement_of,
    mechanism,
    noisy,
    paper_load_cases,
    simulate_corner,
)

import hardpoints as hp  # noqa: E402

__all__ = ["DRAWS", "NOISE_MM", "SEED", "noise_draws", "noise_free", "inside_ellipsoid", "table"]

#: Noise draws per estimator, the CMM noise (mm, 1-sigma per coordinate) and the seed.
DRAWS = 300
NOISE_MM = 0.02
SEED = 20270

#: chi-square 95% quantile, 3 degrees of freedom (a location).
CHI2_3_95 = 7.814727903251178

ESTIMATORS = ("closed_form", "maximum_likelihood")
ELASTIC = ("bushing_front", "bushing_rear", "strut")


def angle_deg(a: np.ndarray, b: np.ndarray) -> float:
    """Angle (degrees) between two lines (the sign of a direction does not count)."""
    cosine = abs(float(a @ b)) / float(np.linalg.norm(a) * np.linalg.norm(b))
    return float(np.degrees(np.arccos(min(1.0, cosine))))


@functools.lru_cache(maxsize=4)
def noise_draws(estimator: str, draws: int = DRAWS, seed: int = SEED) -> dict[str, dict[str, np.ndarray]]:
    """Per joint over ``draws`` noise draws: ``error`` (D, 3) mm, ``covariance`` (D, 3, 3) mm^2,
    ``error_95`` (D,) mm and, with an axis, ``angle``, ``cone`` (the noise-only 95% cone) and
    ``axis_error_95`` (D,) degrees. The maximum likelihood identifies the ideal joints only (it
    leaves the others to the closed form, which the closed form's draws give)."""
    corner = simulate_corner(paper_load_cases())
    ref = corner.reference_index
    joints = IDEAL_JOINTS if estimator == "maximum_likelihood" else tuple(JOINTS)
    mech = mechanism(joints)
    rng = np.random.default_rng(seed)
    rows: dict[str, dict[str, list]] = {name: {} for name in joints}
    for _ in range(draws):
        measurement = measurement_of(corner, noisy(corner.points, NOISE_MM, rng))
        for joint in hp.identify(measurement, mech, estimator=estimator).joints:
            truth, row = corner.truth[joint.name], rows[joint.name]
            row.setdefault("error", []).append(joint.location - truth.location[ref])
            row.setdefault("covariance", []).append(joint.covariance_mm2)
            row.setdefault("error_95", []).append(joint.error_95_mm)
            if truth.axis is not None:
                assert joint.axis is not None and joint.uncertainty is not None
                row.setdefault("angle", []).append(angle_deg(joint.axis, truth.axis[ref]))
                row.setdefault("cone", []).append(joint.uncertainty.axis_cone_95_deg)
                row.setdefault("axis_error_95", []).append(joint.axis_error_95_deg)
    return {name: {k: np.array(v, float) for k, v in row.items()} for name, row in rows.items()}


def noise_free(estimator: str) -> dict[str, tuple[float, float | None, float | None, float | None]]:
    """Per joint without noise: location error (mm), its ``error_95_mm`` at 0.02 mm, axis error
    (degrees) and ``axis_error_95_deg`` (None without an axis)."""
    corner = simulate_corner(paper_load_cases())
    ref = corner.reference_index
    joints = IDEAL_JOINTS if estimator == "maximum_likelihood" else tuple(JOINTS)
    result = hp.identify(measurement_of(corner), mechanism(joints), estimator=estimator, noise_mm=NOISE_MM)
    out: dict[str, tuple[float, float | None, float | None, float | None]] = {}
    for joint in result.joints:
        truth = corner.truth[joint.name]
        error = float(np.linalg.norm(joint.location - truth.location[ref]))
        axis = None if truth.axis is None or joint.axis is None else angle_deg(joint.axis, truth.axis[ref])
        out[joint.name] = (error, joint.error_95_mm, axis, joint.axis_error_95_deg)
    return out


def inside_ellipsoid(row: dict[str, np.ndarray]) -> np.ndarray:
    """(D,) bool: the truth inside the draw's (noise-only) 95% ellipsoid."""
    e = row["error"]
    return np.einsum("di,di->d", e, np.linalg.solve(row["covariance"], e[..., None])[..., 0]) <= CHI2_3_95


def _rmse(values: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.sum(np.square(values).reshape(len(values), -1), axis=1))))


def table(draws: int = DRAWS, seed: int = SEED) -> str:
    """The two tables of docs/validation.md, as printed."""
    lines = [
        f"ideal joints: error against Exudyn's truth; at {NOISE_MM} mm noise over {draws} draws: RMSE, "
        "predicted 1-sigma sqrt(mean tr C), share of draws whose 95% region holds the truth",
        f"{'joint':<14} {'estimator':<19} {'noise-free mm':>13} {'RMSE mm':>8} {'sigma mm':>8} "
        f"{'95% cover':>9} {'axis deg':>8} {'axis 95% cover':>14}",
    ]
    for name in IDEAL_JOINTS:
        for estimator in ESTIMATORS:
            row = noise_draws(estimator, draws, seed)[name]
            error, _, axis, _ = noise_free(estimator)[name]
            sigma = float(np.sqrt(np.trace(row["covariance"].mean(axis=0))))
            cover = f"{100 * inside_ellipsoid(row).mean():.1f}%"
            axis_text = "-" if axis is None else f"{axis:.1e}"
            axis_cover = "-" if "angle" not in row else f"{100 * np.mean(row['angle'] <= row['cone']):.1f}%"
            lines.append(
                f"{name:<14} {estimator:<19} {error:>13.1e} {_rmse(row['error']):>8.4f} {sigma:>8.4f} "
                f"{cover:>9} {axis_text:>8} {axis_cover:>14}"
            )
    lines += [
        "",
        f"elastic joints (closed form): noise-free error and its bound error_95_mm; at {NOISE_MM} mm over "
        f"{draws} draws: RMSE, median bound, share held by the noise-only 95% ellipsoid and by the bound",
        f"{'joint':<14} {'noise-free mm':>13} {'bound mm':>8} {'RMSE mm':>8} {'median bound':>12} "
        f"{'ellipsoid':>9} {'bound':>6}",
    ]
    for name in ELASTIC:
        row = noise_draws("closed_form", draws, seed)[name]
        error, bound, axis, axis_bound = noise_free("closed_form")[name]
        assert bound is not None
        held = f"{100 * np.mean(np.linalg.norm(row['error'], axis=1) <= row['error_95']):.1f}%"
        lines.append(
            f"{name:<14} {error:>13.2f} {bound:>8.2f} {_rmse(row['error']):>8.2f} "
            f"{np.median(row['error_95']):>12.2f} {100 * inside_ellipsoid(row).mean():>8.1f}% {held:>6}"
        )
        if axis is not None and axis_bound is not None:
            cone = f"{100 * np.mean(row['angle'] <= row['cone']):.1f}%"
            held = f"{100 * np.mean(row['angle'] <= row['axis_error_95']):.1f}%"
            lines.append(
                f"{name + ' axis':<14} {axis:>13.3f} {axis_bound:>8.3f} {_rmse(row['angle']):>8.3f} "
                f"{np.median(row['axis_error_95']):>12.3f} {cone:>9} {held:>6}"
            )
    lines.append("(strut axis rows in degrees)")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--draws", type=int, default=DRAWS)
    parser.add_argument("--seed", type=int, default=SEED)
    args = parser.parse_args(argv)
    print(table(args.draws, args.seed))


if __name__ == "__main__":
    main()
