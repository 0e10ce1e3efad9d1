"""The steer axis and its 1-sigma against Exudyn's instant steer axis: a section of docs/validation.md.

The pseudo-McPherson corner built and solved by Exudyn (``validation/exudyn_corner.py``, the rod's
spin on a torsional spring) in the paper's 9 load cases, identified by hardpoints with the built-in
mcpherson's ``[suspension]`` table: its default steer axis at the reference (4 kN, rack 0), the
measured steering motion's derivative corrected by the identified linkage's truncation
(docs/suspension.md, "The steer axis").

The truth is Exudyn's instant steer axis with the wheel centre's height held, defined as the
simulator's truth is (``examples/suspension_check.py``): the screw axis of the spindle's twist
relative to the chassis (Exudyn's ground) along the motion in which the rack moves and the tyre
force (vertical, at the contact patch) changes so that the height (Z) of the wheel centre, carried
by the spindle, stays that of the reference. To first order that twist is the rack's central
difference at 4 kN (rack +-``rack_step`` mm) less the tyre force's central difference at rack 0
(4 kN +-``load_step`` N) times the wheel centre's lift per mm of rack over its lift per N, each
difference taken on Exudyn's solved poses relative to the reference pose (rotation vector, and
the translation of the point at the origin), per mm of rack. The figures of an axis are
``hardpoints.suspension.axis_figures`` (their definitions, docs/suspension.md); nothing else of
hardpoints enters the truth.

Printed per figure: Exudyn's instant value; its instant axis with the tyre force held instead (the
rack's central difference at 4 kN: the paper's steering cases' motion); hardpoints' simulator's
instant axis (the same definition, ``hardpoints.sim``) with the same design numbers less Exudyn's,
as built (bushings on the ``rotation_vector`` law, the rod on the model file's universal joint)
and with Exudyn's elements (every bushing on the ``intrinsic`` law, the rod's spin on Exudyn's
spring: ``validation/model_form.py``), the model-form floor between the engines; hardpoints' value
without noise, its error against Exudyn and its ``reference_truncation`` (the correction applied);
and over noise draws (``NOISE_MM`` per coordinate, each identified afresh, the noise estimated from the pose
fits as a user would; Exudyn's solves are made once, the marks noised afterwards) the mean error,
the root-mean-square error, the root-mean-square stated 1-sigma, their ratio and the largest
|error| / sigma; last the squared errors over sigma summed over the draws beside the two-sided
99.8% chi-square interval. ``tests/validation/test_exudyn_steer.py`` checks the figures and that
docs/validation.md quotes the default run.

Run: python validation/exudyn_steer.py [--draws 20] [--seed 20270]
"""

from __future__ import annotations

import argparse
import functools
import sys
from collections.abc import Callable, Sequence
from dataclasses import replace
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation
from scipy.stats import chi2

sys.path.insert(0, str(Path(__file__).resolve().parent))

from exudyn_corner import (  # noqa: E402
    REFERENCE,
    measurement_of,
    mechanism,
    noisy,
    paper_load_cases,
    simulate_corner,
    solved_poses,
)
from model_form import all_intrinsic, mcpherson  # noqa: E402

import hardpoints as hp  # noqa: E402
from hardpoints import sim  # noqa: E402
from hardpoints.io.model import read_model  # noqa: E402
from hardpoints.suspension import REFERENCE_KEYS, axis_figures  # noqa: E402
from hardpoints.suspension_spec import SuspensionSpec  # noqa: E402

__all__ = [
    "DRAWS",
    "NOISE_MM",
    "SEED",
    "RACK_STEP_MM",
    "LOAD_STEP_N",
    "SHOWN",
    "spec",
    "height_held_twist",
    "load_held_twist",
    "exudyn_instant",
    "exudyn_load_held",
    "simulator_instant",
    "identified",
    "noise_free",
    "draws_of",
    "table",
]

#: Noise draws of the default run (the one the test re-runs), the CMM noise (mm, 1-sigma per
#: coordinate) and the seed (that of validation/exudyn_bump.py).
DRAWS = 20
NOISE_MM = 0.02
SEED = 20270
#: The steps of the instant truth's central differences: rack travel (mm) and tyre force (N).
RACK_STEP_MM = 0.01
LOAD_STEP_N = 2.0
#: The figures shown: every reference characteristic of the steer axis.
SHOWN = REFERENCE_KEYS
#: The upright: the body whose twist is the steer axis (in Exudyn's build and in the model file).
UPRIGHT = "spindle"

#: (R, t) of the upright, (3, 3, 3) and (3, 3) mm, in three load cases (tyre force N, rack mm).
PosesAt = Callable[[Sequence[tuple[float, float]]], tuple[np.ndarray, np.ndarray]]


def spec() -> SuspensionSpec:
    """The built-in mcpherson's [suspension] table (the wheel centre, the contact patch, the side)."""
    suspension = read_model("mcpherson").suspension
    assert suspension is not None  # the built-in model has one
    return suspension


def _difference(R: np.ndarray, t: np.ndarray, wheel_centre: np.ndarray) -> tuple[np.ndarray, float]:
    """The central difference of three poses (the middle one the reference) relative to the middle.

    Parameters
    ----------
    R : ndarray, shape (3, 3, 3)
        The upright's rotations from its design pose in the three load cases.
    t : ndarray, shape (3, 3), mm
    wheel_centre : ndarray, shape (3,), mm
        The wheel centre where the upright carries it in the middle (reference) pose.

    Returns
    -------
    ndarray, shape (6,)
        Last less first of the rotation vector (rad) and the translation (mm) relative to the middle.
    float
        Last less first of the wheel centre's height (mm).
    """
    R_rel = R @ R[1].T
    t_rel = t - np.einsum("lij,j->li", R_rel, t[1])
    phi = Rotation.from_matrix(R_rel).as_rotvec()
    lift = (R_rel @ wheel_centre + t_rel)[:, 2]
    return np.concatenate([phi[2] - phi[0], t_rel[2] - t_rel[0]]), float(lift[2] - lift[0])


def height_held_twist(
    poses_at: PosesAt, wheel_centre: np.ndarray, rack_step: float, load_step: float
) -> tuple[np.ndarray, np.ndarray]:
    """The upright's instant twist per mm of rack at the reference with the wheel centre's height held.

    Parameters
    ----------
    poses_at : callable
        The upright's solved poses (R, t) in three load cases (tyre force N, rack mm).
    wheel_centre : ndarray, shape (3,), mm
        The wheel centre in the reference pose (the [suspension] table's, in the world frame).
    rack_step, load_step : float
        The central differences' steps (mm of rack, N of tyre force) about :data:`REFERENCE`.

    Returns
    -------
    w : ndarray, shape (3,), rad/mm
    v : ndarray, shape (3,), mm/mm
        The twist (the velocity of the point at the origin): the rack's rate at the reference's
        tyre force less the tyre force's rate times the wheel centre's lift per mm of rack over its
        lift per N.
    """
    fz, rack = REFERENCE
    by_rack, rack_lift = _difference(
        *poses_at([(fz, rack - rack_step), (fz, rack), (fz, rack + rack_step)]), wheel_centre
    )
    by_load, load_lift = _difference(
        *poses_at([(fz - load_step, rack), (fz, rack), (fz + load_step, rack)]), wheel_centre
    )
    x = (by_rack - by_load * rack_lift / load_lift) / (2.0 * rack_step)
    return x[:3], x[3:]


def load_held_twist(
    poses_at: PosesAt, wheel_centre: np.ndarray, rack_step: float
) -> tuple[np.ndarray, np.ndarray]:
    """The upright's instant twist per mm of rack at the reference with the tyre force held instead
    (the rack's central difference at the reference's tyre force: the paper's steering cases' motion).

    Parameters and returns as :func:`height_held_twist`.
    """
    fz, rack = REFERENCE
    by_rack, _ = _difference(
        *poses_at([(fz, rack - rack_step), (fz, rack), (fz, rack + rack_step)]), wheel_centre
    )
    x = by_rack / (2.0 * rack_step)
    return x[:3], x[3:]


def _figures(w: np.ndarray, v: np.ndarray) -> dict[str, float]:
    """The steer axis' figures of the twist ``(w, v)``: the screw axis through ``w x v / |w|^2``."""
    return {k: float(x) for k, x in axis_figures(np.cross(w, v) / (w @ w), w, spec()).items()}


def _exudyn_poses(cases: Sequence[tuple[float, float]]) -> tuple[np.ndarray, np.ndarray]:
    poses = solved_poses(cases)
    b = poses.bodies.index(UPRIGHT)
    return poses.R[:, b], poses.t[:, b]  # the chassis is Exudyn's ground


def exudyn_instant(rack_step: float = RACK_STEP_MM, load_step: float = LOAD_STEP_N) -> dict[str, float]:
    """Exudyn's instant steer axis' figures at the reference, the wheel centre's height held."""
    return _figures(*height_held_twist(_exudyn_poses, spec().wheel_centre, rack_step, load_step))


def exudyn_load_held(rack_step: float = RACK_STEP_MM) -> dict[str, float]:
    """Exudyn's instant steer axis' figures at the reference with the tyre force held instead."""
    return _figures(*load_held_twist(_exudyn_poses, spec().wheel_centre, rack_step))


def simulator_instant(elements: str) -> dict[str, float]:
    """hardpoints' simulator's instant steer axis' figures, the same definition and steps.

    Parameters
    ----------
    elements : {"as built", "Exudyn's"}
        The built-in mcpherson as built (bushings on the ``rotation_vector`` law, the rod on a
        universal joint), or with Exudyn's elements (every bushing ``intrinsic``, the rod's spin
        on a torsional spring: ``model_form.mcpherson(all_intrinsic(), exudyns_rod=True)``).
    """
    as_built = elements == "as built"
    model = read_model("mcpherson") if as_built else mcpherson(all_intrinsic(), exudyns_rod=True)
    b = model.body_names.index(UPRIGHT)

    def poses_at(cases: Sequence[tuple[float, float]]) -> tuple[np.ndarray, np.ndarray]:
        # three cases along one input: a 3 x 1 or 1 x 3 grid, in the cases' order
        fz, rack = (sorted({c[k] for c in cases}) for k in (0, 1))
        equilibrium = sim.simulate(model, fz=fz, rack=rack).equilibrium
        return equilibrium.R_g_b[:, b], equilibrium.t_g_b[:, b]  # the chassis is the ground

    return _figures(*height_held_twist(poses_at, spec().wheel_centre, RACK_STEP_MM, LOAD_STEP_N))


def identified(points: np.ndarray | None = None) -> dict[str, tuple[float, float, float]]:
    """hardpoints' (value, 1-sigma, reference_truncation) per shown figure of the default steer axis
    from Exudyn's marks of the paper's 9 load cases (or ``points``, a noisy copy of them)."""
    corner = simulate_corner(paper_load_cases())
    result = hp.identify(measurement_of(corner, points), replace(mechanism(), suspension=spec()))
    suspension = result.suspension
    assert suspension is not None  # a [suspension] table
    value, sigma, truncation = (
        suspension.reference,
        suspension.reference_sigma,
        suspension.reference_truncation,
    )
    return {key: (value[key], sigma[key], truncation[key]) for key in SHOWN}


@functools.cache
def noise_free() -> dict[str, tuple[float, float, float]]:
    """:func:`identified` of Exudyn's noise-free marks (computed once per process)."""
    return identified()


@functools.lru_cache(maxsize=2)
def draws_of(draws: int = DRAWS, seed: int = SEED) -> tuple[np.ndarray, np.ndarray]:
    """The error against :func:`exudyn_instant` and the stated 1-sigma (D, k) of each shown figure over
    ``draws`` noisy copies of Exudyn's marks (one solve, noised afterwards), each identified afresh."""
    corner = simulate_corner(paper_load_cases())
    truth = exudyn_instant()
    rng = np.random.default_rng(seed)
    errors, sigmas = [], []
    for _ in range(draws):
        row = identified(noisy(corner.points, NOISE_MM, rng))
        errors.append([row[k][0] - truth[k] for k in SHOWN])
        sigmas.append([row[k][1] for k in SHOWN])
    return np.array(errors), np.array(sigmas)


def table(draws: int = DRAWS, seed: int = SEED) -> str:
    """The table of docs/validation.md, as printed."""
    truth, loaded, clean = exudyn_instant(), exudyn_load_held(), noise_free()
    built, same = simulator_instant("as built"), simulator_instant("Exudyn's")
    error, sigma = draws_of(draws, seed)
    rmse, rms_sigma = np.sqrt(np.mean(error**2, axis=0)), np.sqrt(np.mean(sigma**2, axis=0))
    z = error / sigma
    header = "Exudyn|load held|sim built|sim same|noise-free|error|truncation|mean err|RMSE|1-sigma|ratio"
    lines = [
        "Exudyn's corner, the paper's 9 load cases: the steer axis at the reference against Exudyn's "
        "instant axis, the wheel centre's height held "
        f"(rack +-{RACK_STEP_MM:g} mm, 4 kN +-{LOAD_STEP_N:g} N); without noise; "
        f"over {draws} draws of {NOISE_MM} mm noise (seed {seed})",
        f"{'figure':24s} " + " ".join(f"{h:>10s}" for h in [*header.split("|"), "max |z|"]),
    ]
    for k, key in enumerate(SHOWN):
        value, _, truncation = clean[key]
        floors = (built[key] - truth[key], same[key] - truth[key])
        drawn = (float(np.mean(error[:, k])), float(rmse[k]), float(rms_sigma[k]))
        cells = (truth[key], loaded[key], *floors, value, value - truth[key], truncation, *drawn)
        lines.append(
            f"{key:24s} "
            + " ".join(f"{x:10.4f}" if abs(x) >= 1e-3 or x == 0 else f"{x:10.1e}" for x in cells)
            + f" {rmse[k] / rms_sigma[k]:10.2f} {np.abs(z[:, k]).max():10.2f}"
        )
    z2 = np.sum(z**2, axis=0)
    lines.append(
        f"the squared errors over sigma summed over the {draws} draws: {z2.min():.1f} to {z2.max():.1f} over "
        f"the figures (the two-sided 99.8% chi-square interval: {chi2.ppf(0.001, draws):.1f} to "
        f"{chi2.ppf(0.999, draws):.1f})"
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
