"""The estimated mark noise: from the reference marks (the estimate before), from each part's mean shape.

    python validation/noise_estimate.py [--draws N]

``identify`` estimates the mark noise (when ``--noise-mm`` is not given) from the residuals of each
part's rigid fits to its mean shape over the load cases (``hardpoints.pipeline.estimate_noise``):
no load case is privileged. The estimate before took the residuals of the pose fits against the
reference marks, ``SSR / (2 sum (3 n - 6))``: the noise of the reference load case is in every one
of those residuals, so the estimate moves with the choice of reference and its scatter does not
shrink with more load cases. That estimate is written here in plain numpy (``reference_marks``) as
the anchor, and both are computed on the same data:

1. the pseudo-McPherson corner (``hardpoints.testing.pseudo_mcpherson``: the paper's 9 load cases,
   5 parts of 4 marks, 0.02 mm), ``--draws`` noise draws (default 40), each with every load case
   as the reference in turn: the mean over the draws and references (against the truth), the
   scatter between draws (the standard deviation of the estimate with the first load case as the
   reference, relative to the truth), and the move with the reference (the standard deviation
   over the 9 references within a draw, averaged over the draws, relative to the truth);
2. the public real hip trial (biobuddy, ``validation/real_hip.py``'s extract, when it is found:
   ``tests/fixtures/realdata/README.md``), its six reference frames: each estimate, in mm.

docs/noise.md quotes what this prints (``tests/validation/test_noise_estimate.py`` compares).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

import hardpoints as hp
from hardpoints.kinematics import fit_poses
from hardpoints.pipeline import estimate_noise
from hardpoints.testing import pseudo_mcpherson

HERE = Path(__file__).resolve().parent
NOISE_MM = 0.02
DRAWS = 40


def reference_marks(points: np.ndarray, used: np.ndarray, reference: int) -> float:
    """The estimate before, in plain numpy: each part's reference marks fitted to its marks in every
    other load case (Kabsch, ``fit_poses``), ``sigma^2 = SSR / (2 sum (3 n - 6))`` (each residual
    the noise of the measured mark and of its reference position). ``points`` (L, P, M, 3) mm, the
    marks ``used`` (L, P, M)."""
    fit = fit_poses(np.where(used[reference][..., None], points[reference], np.nan)[None], points, used)
    moving = (np.arange(len(points)) != reference)[:, None] & fit.fitted
    ssr = float(np.nansum(np.where(moving[..., None], fit.residuals, np.nan) ** 2))
    dof = int(np.where(moving, 3 * fit.n_marks - 6, 0).sum())
    return float(np.sqrt(ssr / (2 * dof)))


def mean_shape(points: np.ndarray, used: np.ndarray, reference: int) -> float:
    """The package's estimate (``estimate_noise``) of the same marks, the poses it starts from fitted
    to the reference marks as ``identify`` fits them."""
    fit = fit_poses(np.where(used[reference][..., None], points[reference], np.nan)[None], points, used)
    return estimate_noise(fit, points, used)[0]


def simulated(draws: int) -> list[str]:
    """Part 1: the corner's figures, one line per estimate."""
    estimates = {"reference marks": [], "mean shape": []}
    for seed in range(draws):
        points = pseudo_mcpherson(np.random.default_rng(seed), noise_mm=NOISE_MM).measurement.points
        points = points[:, np.isfinite(points).all(axis=(0, 2, 3))]  # (the parts measured)
        L, used = len(points), np.ones(points.shape[:3], dtype=bool)
        estimates["reference marks"].append([reference_marks(points, used, r) for r in range(L)])
        estimates["mean shape"].append([mean_shape(points, used, r) for r in range(L)])
    lines = [
        f"pseudo-McPherson corner, {L} load cases, {points.shape[1]} parts of {points.shape[2]} marks, "
        f"{NOISE_MM} mm, {draws} draws, each load case the reference in turn:",
        f"  {'estimate':<18} {'mean / truth':>12} {'between draws':>14} {'with the reference':>19}",
    ]
    for name, values in estimates.items():
        a = np.asarray(values) / NOISE_MM  # (draws, L)
        lines.append(
            f"  {name:<18} {a.mean():12.4f} {a[:, 0].std(ddof=1):13.2%} "
            f"{100 * a.std(axis=1, ddof=1).mean():18.2g}%"
        )
    return lines


def real_hip() -> list[str]:
    """Part 2: the real hip trial's estimates over its reference frames, or a line saying it was
    not found."""
    sys.path.insert(0, str(HERE))
    import real_hip as trial
    from real_trials import find_extract, load

    path = find_extract(trial.TRIAL)
    if path is None:
        return ["real hip trial: the extract was not found (tests/fixtures/realdata/README.md)"]
    measurement, mechanism = load(trial.TRIAL, path)
    by_reference: dict[str, list[float]] = {"reference marks": [], "mean shape": [], "identify": []}
    for reference in trial.TRIAL.references:
        result = hp.identify(measurement, mechanism, reference=reference, uncertainty="none")
        by_reference["identify"].append(result.noise_mm)
        # both estimates of the marks the screening kept (a mark it left out in some frame, out there)
        m = measurement.with_reference(str(reference))
        parts = [m.part_index(p) for p in mechanism.joints[0].parts]
        points = m.points[:, parts]
        used = np.isfinite(points).all(axis=-1)
        for o in result.outliers:
            k = parts.index(m.part_index(o["part"]))
            used[m.load_cases.index(o["load_case"]), k, m.marks[parts[k]].index(o["mark"])] = False
        by_reference["reference marks"].append(reference_marks(points, used, m.reference_index))
        by_reference["mean shape"].append(mean_shape(points, used, m.reference_index))
    lines = [
        f"real hip trial (biobuddy), reference frames {', '.join(map(str, trial.TRIAL.references))} (mm; the "
        "marks the screening kept):"
    ]
    for name, values in by_reference.items():
        lines.append(f"  {name:<18} " + " ".join(f"{v:.3f}" for v in values) + " mm")
    return lines


def figures(draws: int = DRAWS) -> list[str]:
    """Every line the script prints."""
    return simulated(draws) + real_hip()


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--draws", type=int, default=DRAWS, help="noise draws on the simulated corner")
    args = parser.parse_args(argv)
    print("\n".join(figures(args.draws)))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
