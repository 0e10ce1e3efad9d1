"""The mcpherson and the double wishbone against their true instant motion (docs/suspension.md).

The paper's 9 load cases labelled 1..9 (the grouping comes from the motion, not the labels),
noise-free and at 0.02 mm. The steer axis (the identified joints' linkage steered by its rack, the
wheel centre's height held) against the true instant axis with the height held (the simulator
solved at rack +-0.001 mm and at 4 kN +-1 N, the rack's central differences less the load's times
the lift the rack makes), beside the axis with the load held (rack +-0.001 mm at 4 kN) and the
+-40 mm secant of the measured motion (the fallback without a linkage: the inner tie-rod joint
taken as a ball joint); over draws of 0.02 mm noise, each identified afresh, the root-mean-square
error, the root-mean-square 1-sigma, their ratio and the largest error over its sigma. Then the
bump geometry (instant centres, swing arms, half-track change, the strut's motion ratio,
anti-dive and anti-lift with a car's data, the roll centre) against the true instant bump motion,
the simulator solved at 4 kN +-10 N, on the mcpherson and the double wishbone (the wheel of
validation/run_open_kinematics.py); how the truncation estimate and the error fall with the bump
steps; and over 200 draws of 0.02 mm noise how often the 95% error (1.96 sigma) holds the instant
value, and the mean 1-sigma over the root-mean-square error.

Run: python examples/suspension_check.py [--seed 0] [--draws 50]
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

import hardpoints as hp
from hardpoints import sim
from hardpoints._stats import chdtri
from hardpoints.io.model import read_model
from hardpoints.suspension import (
    BUMP_KEYS,
    axis_figures,
    bump_figures,
    characteristics,
    corner_poses,
    roll_centre,
)

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "validation"))
from run_open_kinematics import DOUBLE_WISHBONE_WHEEL  # noqa: E402

#: A passenger car's data for the anti figures.
VEHICLE = {"wheelbase": 2700.0, "cg_height": 550.0, "brake_front_fraction": 0.7, "drive_front_fraction": 0.6}
#: The bump figures shown: the roll-centre height, then those of BUMP_KEYS a front corner has.
SHOWN = ("roll_centre_height_mm",) + tuple(k for k in BUMP_KEYS if k != "anti_squat_percent")


def relative(simulation, body: str) -> tuple[np.ndarray, np.ndarray]:
    """The true poses of ``body`` relative to the middle load case (the chassis is the ground)."""
    b = simulation.model.body_names.index(body)
    R, t = simulation.equilibrium.R_g_b[:, b], simulation.equilibrium.t_g_b[:, b]
    R_rel = R @ R[1].T
    return R_rel, t - np.einsum("lij,j->li", R_rel, t[1])


def instant_axes(model, spec, body: str) -> tuple[dict[str, float], dict[str, float]]:
    """The true instant steer axis' figures with the wheel centre's height held, and with the load
    held: the upright's twist per mm of rack by central differences at rack +-0.001 mm (4 kN), less
    the twist per N at 4 kN +-1 N times the lift per mm of rack, for the height held (central
    differences of these steps err by about 4e-8 deg and mm)."""
    h, f = 0.001, 1.0

    def rates(fz: list[float], rack: list[float]) -> tuple[np.ndarray, float]:  # per step, middle case first
        R, t = relative(sim.simulate(model, fz=fz, rack=rack), body)
        phi = Rotation.from_matrix(R).as_rotvec()
        lift = (R @ spec.wheel_centre + t)[:, 2]
        return np.concatenate([phi[2] - phi[0], t[2] - t[0]]), float(lift[2] - lift[0])

    by_rack, rack_lift = rates([4000.0], [-h, 0.0, h])
    by_load, load_lift = rates([4000.0 - f, 4000.0, 4000.0 + f], [0.0])
    axes = []
    for x in (by_rack - by_load * rack_lift / load_lift, by_rack):
        w, v = x[:3] / (2 * h), x[3:] / (2 * h)
        axes.append({k: float(y) for k, y in axis_figures(np.cross(w, v) / (w @ w), w, spec).items()})
    return axes[0], axes[1]


def secant_only(result):
    """``result`` with its inner tie-rod joint taken as a ball joint: no linkage the rack steers, so the
    steer axis is the fallback, the measured steering motion's derivative (the +-40 mm secant)."""
    joints = [
        replace(j, type="spherical", axis=None) if j.name == "tie_rod_inner" else j for j in result.joints
    ]
    return replace(result, joints=joints)


def steer_axis(model, spec, body: str, seed: int, draws: int) -> None:
    """Print the steer-axis table of one corner (the module's notes)."""
    held, loaded = instant_axes(model, spec, body)
    clean = paper_cases(model, spec, seed, 0.0)
    simulation = sim.simulate(model, fz=[1000.0, 4000.0, 7000.0], rack=[-40.0, 0.0, 40.0])
    poses = corner_poses(simulation.measurement, ("chassis", body))
    secant = characteristics(secant_only(simulation.truth), poses, spec)
    rows = []
    for k in range(draws):
        corner = paper_cases(model, spec, seed + 100 + k, 0.02)
        rows.append(
            [
                (
                    corner.reference[key] - held[key],
                    corner.reference_sigma[key],
                    corner.reference_truncation[key],
                )
                for key in held
            ]
        )
    error, sigma, truncation = np.moveaxis(np.array(rows), -1, 0)  # (draws, keys) each
    rmse, rms_sigma = np.sqrt(np.mean(error**2, axis=0)), np.sqrt(np.mean(sigma**2, axis=0))
    z = np.abs(error / sigma).max(axis=0)
    header: tuple[str, ...] = (
        "instant",
        "noise-free",
        "truncation",
        "load held",
        "secant",
        "RMSE",
        "1-sigma",
    )
    header += ("ratio", "max |z|", "trunc. sd")
    print(f"{model.name + ' steer axis':26s} " + " ".join(f"{h:>10s}" for h in header))
    for i, key in enumerate(held):
        cells: tuple[float, ...] = (
            held[key],
            clean.reference[key],
            clean.reference_truncation[key],
            loaded[key],
        )
        cells += (secant.reference[key], rmse[i], rms_sigma[i])
        ratio, spread = rmse[i] / rms_sigma[i], np.std(truncation[:, i])
        print(
            f"{key:26s} "
            + " ".join(f"{x:10.4f}" for x in cells)
            + f" {ratio:10.2f} {z[i]:10.2f} {spread:10.4f}"
        )
    z2 = np.sum((error / sigma) ** 2, axis=0)
    print(
        f"{model.name}: the squared errors over sigma summed over the {draws} draws, {z2.min():.1f} to "
        f"{z2.max():.1f} over the figures (the two-sided 99.8% chi-square interval: "
        f"{float(chdtri(draws, 0.999)):.1f} to {float(chdtri(draws, 0.001)):.1f})"
    )


def instant_bump(model, spec, body: str) -> dict[str, float]:
    """The true bump geometry and roll-centre height: the upright's twist per mm of wheel-centre lift
    by central differences at 4 kN +-10 N, a strut along the model's strut_lower -> top_mount."""
    R, t = relative(sim.simulate(model, fz=[3990.0, 4000.0, 4010.0]), body)
    lift = (R @ spec.wheel_centre + t)[:, 2]
    step = lift[2] - lift[0]
    w = (Rotation.from_matrix(R[2]).as_rotvec() - Rotation.from_matrix(R[0]).as_rotvec()) / step
    v = (t[2] - t[0]) / step
    h = model.hardpoints
    strut = None
    if "top_mount" in h:
        axis = (h["top_mount"] - h["strut_lower"]) / np.linalg.norm(h["top_mount"] - h["strut_lower"])
        strut = (h["top_mount"], axis)
    figures = {k: float(x) for k, x in bump_figures(w, v, spec, strut).items()}
    return {"roll_centre_height_mm": float(roll_centre(w, v, spec)["height_mm"]), **figures}


def bump_row(corner) -> dict[str, tuple[float, float, float]]:
    """Each shown figure's (value, 1-sigma, truncation bound)."""
    rolling, geometry = corner.roll_centre, corner.bump_geometry
    assert rolling is not None and geometry is not None  # the motion gives the load cases at rack 0
    row = {"roll_centre_height_mm": (rolling.height_mm, rolling.sigma_mm, rolling.truncation_mm)}
    for key in SHOWN[1:]:
        row[key] = (geometry.figures[key], geometry.sigma[key], geometry.truncation[key])
    return row


def paper_cases(model, spec, seed: int, noise: float):
    """The paper's 9 load cases labelled 1..9, identified with the [suspension] table ``spec``."""
    simulation = sim.simulate(
        model, fz=[1000.0, 4000.0, 7000.0], rack=[-40.0, 0.0, 40.0], noise_mm=noise, seed=seed
    )
    m = simulation.measurement
    labels = tuple(str(k + 1) for k in range(len(m.load_cases)))
    plain = hp.Measurement(m.points, labels, m.parts, m.marks, labels[m.reference_index], m.source)
    corner = hp.identify(plain, replace(simulation.mechanism, suspension=spec)).suspension
    assert corner is not None  # a [suspension] table
    return corner


def print_bump(title: str, truth: dict[str, float], clean, noisy) -> None:
    print(
        f"{title:34s} "
        + " ".join(f"{h:>11s}" for h in ("instant", "noise-free", "truncation", "0.02 mm", "1-sigma"))
    )
    a, b = bump_row(clean), bump_row(noisy)
    for key in SHOWN:
        cells = (truth[key], a[key][0], a[key][2], b[key][0], b[key][1])
        print(f"{key:34s} " + " ".join(f"{x:11.4f}" for x in cells))


def coverage(
    model, spec, body: str, truth: dict[str, float], draws: int, seed: int
) -> tuple[np.ndarray, np.ndarray]:
    """Over ``draws`` copies of the paper's 9 cases with 0.02 mm of fresh noise (the poses fitted to
    every mark), per shown figure: the fraction whose 95% error (1.96 sigma) holds the instant
    value, and the mean 1-sigma over the root-mean-square error."""
    simulation = sim.simulate(model, fz=[1000.0, 4000.0, 7000.0], rack=[-40.0, 0.0, 40.0])
    m, result = simulation.measurement, replace(simulation.truth, noise_mm=0.02)
    rng = np.random.default_rng(seed)
    errors, sigmas = [], []
    for _ in range(draws):
        noisy = replace(m, points=m.points + rng.normal(scale=0.02, size=m.points.shape))
        row = bump_row(characteristics(result, corner_poses(noisy, ("chassis", body)), spec))
        errors.append([row[k][0] - truth[k] for k in SHOWN])
        sigmas.append([row[k][1] for k in SHOWN])
    error, sigma = np.array(errors), np.array(sigmas)
    return np.mean(np.abs(error) <= 1.96 * sigma, axis=0), sigma.mean(axis=0) / np.sqrt(
        np.mean(error**2, axis=0)
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--draws", type=int, default=50)
    args = parser.parse_args()
    model = read_model("mcpherson")
    spec = replace(model.suspension, **VEHICLE)
    wishbone = read_model("double-wishbone")
    wheel = replace(DOUBLE_WISHBONE_WHEEL, **VEHICLE)
    rows = {noise: paper_cases(model, spec, args.seed, noise) for noise in (0.0, 0.02)}
    print(rows[0.0].steer_axis_source)
    print(f"over {args.draws} draws of 0.02 mm noise, each identified afresh:")
    steer_axis(model, spec, "spindle", args.seed, args.draws)
    steer_axis(wishbone, wheel, "upright", args.seed, args.draws)
    noisy = rows[0.02]
    bump = instant_bump(model, spec, "spindle")
    print_bump("mcpherson bump geometry", bump, rows[0.0], noisy)
    wishbone_bump = instant_bump(wishbone, wheel, "upright")  # no strut: no motion ratio
    clean, noisy = (paper_cases(wishbone, wheel, args.seed, noise) for noise in (0.0, 0.02))
    print_bump("double-wishbone bump geometry", wishbone_bump, clean, noisy)
    # the remedy: bump cases closer to the reference (noise-free, at rack 0)
    spans = (3000.0, 1000.0, 200.0)
    steps = [sim.simulate(model, fz=[4000.0 - f, 4000.0, 4000.0 + f]) for f in spans]
    corners = [
        characteristics(s.truth, corner_poses(s.measurement, ("chassis", "spindle")), spec) for s in steps
    ]
    travel = [np.ptp(c.wheel_travel_mm) for c in corners]
    print(f"{'mcpherson, bump cases spanning':34s} " + " ".join(f"{f'{x:.1f} mm':>23s}" for x in travel))
    print(f"{'':34s} " + " ".join(f"{'error':>11s} {'truncation':>11s}" for _ in spans))
    tables = [bump_row(c) for c in corners]
    for key in SHOWN:
        cells = [x for row in tables for x in (row[key][0] - bump[key], row[key][2])]
        print(f"{key:34s} " + " ".join(f"{x:11.4f}" for x in cells))
    for name, m, wheel_spec, body, instant in (
        ("mcpherson", model, spec, "spindle", bump),
        ("double-wishbone", wishbone, wheel, "upright", wishbone_bump),
    ):
        held, tight = coverage(m, wheel_spec, body, instant, 200, args.seed)
        finite = [SHOWN.index(k) for k in SHOWN if np.isfinite(instant[k])]
        print(
            f"{name}: the 95% error (1.96 sigma) holds the instant value in {held[finite].min():.1%} of 200 "
            f"draws of 0.02 mm noise (the fewest over its {len(finite)} figures); the mean 1-sigma is "
            f"{tight[finite].min():.2f} to {tight[finite].max():.2f} times the root-mean-square error"
        )


if __name__ == "__main__":
    main()
