"""The mcpherson model's suspension characteristics against its true instant steer axis (docs/suspension.md).

The paper's 9 load cases labelled 1..9 (the grouping comes from the motion, not the labels),
noise-free and at 0.02 mm; the true instant axis at the reference from the simulator solved at
rack +-0.01 mm at 4 kN; then the bump geometry (instant centres, swing arms, half-track change, the
strut's motion ratio) against the true instant bump motion, the simulator solved at 4 kN +-10 N.

Run: python examples/suspension_check.py [--seed 0]
"""

from __future__ import annotations

import argparse

import numpy as np
from scipy.spatial.transform import Rotation

import hardpoints as hp
from hardpoints import sim
from hardpoints.io.model import read_model
from hardpoints.suspension import BUMP_KEYS, axis_figures, bump_figures


def instant_axis(model) -> dict[str, float]:
    """The true instant steer axis' figures: the spindle's twist by central differences at rack +-0.01 mm."""
    h = 0.01
    simulation = sim.simulate(model, fz=[4000.0], rack=[-h, 0.0, h])
    b = simulation.model.body_names.index("spindle")
    R, t = simulation.equilibrium.R_g_b[:, b], simulation.equilibrium.t_g_b[:, b]
    R_rel = R @ R[1].T
    t_rel = t - np.einsum("lij,j->li", R_rel, t[1])
    w = (Rotation.from_matrix(R_rel[2]).as_rotvec() - Rotation.from_matrix(R_rel[0]).as_rotvec()) / (2 * h)
    v = (t_rel[2] - t_rel[0]) / (2 * h)
    figures = axis_figures(np.cross(w, v) / (w @ w), w, model.suspension)
    return {k: float(x) for k, x in figures.items()}


def instant_bump(model) -> dict[str, float]:
    """The true bump geometry: the spindle's twist per mm of wheel-centre lift by central differences
    at 4 kN +-10 N, the strut along the model's strut_lower -> top_mount."""
    simulation = sim.simulate(model, fz=[3990.0, 4000.0, 4010.0])
    b = simulation.model.body_names.index("spindle")
    R, t = simulation.equilibrium.R_g_b[:, b], simulation.equilibrium.t_g_b[:, b]
    R_rel = R @ R[1].T
    t_rel = t - np.einsum("lij,j->li", R_rel, t[1])
    lift = (R_rel @ model.suspension.wheel_centre + t_rel)[:, 2]
    step = lift[2] - lift[0]
    w = (Rotation.from_matrix(R_rel[2]).as_rotvec() - Rotation.from_matrix(R_rel[0]).as_rotvec()) / step
    v = (t_rel[2] - t_rel[0]) / step
    h = model.hardpoints
    axis = (h["top_mount"] - h["strut_lower"]) / np.linalg.norm(h["top_mount"] - h["strut_lower"])
    figures = bump_figures(w, v, model.suspension, (h["top_mount"], axis))
    return {k: float(x) for k, x in figures.items()}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    model = read_model("mcpherson")
    truth = instant_axis(model)
    rows = {}
    for noise in (0.0, 0.02):
        simulation = sim.simulate(
            model, fz=[1000.0, 4000.0, 7000.0], rack=[-40.0, 0.0, 40.0], noise_mm=noise, seed=args.seed
        )
        m = simulation.measurement
        labels = tuple(str(k + 1) for k in range(len(m.load_cases)))
        plain = hp.Measurement(m.points, labels, m.parts, m.marks, labels[m.reference_index], m.source)
        corner = hp.identify(plain, simulation.mechanism).suspension
        assert corner is not None  # the model has a [suspension] table
        rows[noise] = corner
    print(rows[0.0].steer_axis_source)
    header = ("instant", "noise-free", "truncation", "0.02 mm", "1-sigma")
    print(f"{'figure':26s} " + " ".join(f"{h:>11s}" for h in header))
    noisy = rows[0.02]
    for key, value in truth.items():
        cells = (value, rows[0.0].reference[key], rows[0.0].reference_truncation[key])
        cells += (noisy.reference[key], noisy.reference_sigma[key])
        print(f"{key:26s} " + " ".join(f"{x:11.4f}" for x in cells))
    clean, rolling = rows[0.0].roll_centre, noisy.roll_centre
    assert clean is not None and rolling is not None  # the motion gives the load cases at rack 0
    print(f"{'roll_centre_height_mm':26s} {'':11s} {clean.height_mm:11.4f} {'':11s} "
          f"{rolling.height_mm:11.4f} {rolling.sigma_mm:11.4f}")  # fmt: skip
    bump = instant_bump(model)
    clean_bump, noisy_bump = rows[0.0].bump_geometry, noisy.bump_geometry
    assert clean_bump is not None and noisy_bump is not None  # as the roll centre
    print(
        f"{'bump geometry':34s} "
        + " ".join(f"{h:>11s}" for h in ("instant", "noise-free", "0.02 mm", "1-sigma"))
    )
    for key in BUMP_KEYS:
        cells = (bump[key], clean_bump.figures[key], noisy_bump.figures[key], noisy_bump.sigma[key])
        print(f"{key:34s} " + " ".join(f"{x:11.4f}" for x in cells))


if __name__ == "__main__":
    main()
