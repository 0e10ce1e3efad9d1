"""Are the error bounds of elastic joints honest? Coverage of `error_95_mm` on the simulator.

    python examples/elastic_bounds.py [--draws 120] [--seed 2] [--per-key] [--calibrate] [--exudyn] [--aim]

Each draw simulates the built-in `mcpherson` with every bushing's stiffness (the top mount's
too) scaled by its own log-uniform factor between 0.3 and 3, in one of six load protocols, with
mark noise of 0, 0.01, 0.02 or 0.03 mm, its bushings under one of the simulator's two bushing laws
(`hardpoints.sim.BUSHING_LAWS`, drawn per draw: a real bushing follows neither exactly, and the
bound must hold for both), and identifies it. For bushing A, bushing B and the
strut it counts how often the true centre lies within `error_95_mm` of the location (and the true
axis within `axis_error_95_deg` of the strut axis), at each noise level and in all, and the
median of bound / actual error. `--per-key` scales each of a bushing's four stiffnesses by its own
factor (a harder test: the ratios of translational to rotational stiffness, which set where the
elastic centre sits, then vary too). `--calibrate` prints the smallest factor kappa of the
elastic joint types (`JOINT_TYPES[name].compliance`, `hardpoints.joints.Compliance`) that gives
90% (95%) coverage at every noise level under each bushing law of these draws. The shipped
factors were calibrated with `--draws 400 --seed 1 --calibrate`; the README quotes the validation
on other draws, `--draws 120 --seed 2` (a test checks it).

`--exudyn` checks the shipped factors on data hardpoints did not make: Exudyn's corner
(`validation/exudyn_corner.py`, Exudyn installed) with every bushing and the top mount 0.3, 1 and
3 times as stiff, in the paper's 9 and the 25-case grid of load cases, noise-free and in
`EXUDYN_DRAWS` draws at 0.025 mm (seed `EXUDYN_SEED`), identified with `noise_mm=0.025` stated
as a user states the instrument's noise. Per check it prints the coverage, the median bound /
error, whether every noise-free bound holds, and the largest ratio of a noisy bound to the
noise-free one of the same corner. The factors were calibrated on the simulator only: this is
their check.
"""

from __future__ import annotations

import argparse
import dataclasses
import warnings
from collections import defaultdict

import numpy as np

import hardpoints as hp
from hardpoints import sim
from hardpoints.io.model import read_model
from hardpoints.joints import JOINT_TYPES, Compliance
from hardpoints.result import CHI2_95
from hardpoints.sim import BUSHING_LAWS

#: Load protocols: fz values (N) x rack values (mm).
PROTOCOLS = {
    "paper 3x3": ([1000, 4000, 7000], [-40, 0, 40]),
    "5 x 3": ([1000, 2500, 4000, 5500, 7000], [-40, 0, 40]),
    "3 x 5": ([2000, 4000, 6000], [-40, -20, 0, 20, 40]),
    "small 3x3": ([3000, 4000, 5000], [-20, 0, 20]),
    "wide 4x4": ([500, 3000, 5500, 8000], [-60, -20, 20, 60]),
    "2 x 5": ([2500, 5500], [-40, -20, 0, 20, 40]),
}
NOISES = (0.0, 0.01, 0.02, 0.03)

#: The bushings and the strut are closed-form whatever the estimator; naming it skips the ideal
#: joints' maximum likelihood (the default), which nothing here reads.
CLOSED = "closed_form"
#: What is checked: (name, joint, figure): the location of three joints and the strut's axis.
CHECKS = (
    ("bushing B", "bushing_B", "location"),
    ("bushing A", "bushing_A", "location"),
    ("strut", "strut", "location"),
    ("strut axis", "strut", "axis"),
)


@dataclasses.dataclass
class Draws:
    """Per check: actual errors, bounds, the noise part of the bound, the raw systematic bound
    (before the factor) and the noise level of each draw; per draw, each bushing's stiffness factor
    (``scales[name]``, the geometric mean of its factors, in the order of ``model.bushings``) and
    the bushing law of every bushing (``laws``)."""

    error: dict[str, list[float]]
    bound: dict[str, list[float]]
    noise_part: dict[str, list[float]]
    raw: dict[str, list[float]]
    level: dict[str, list[float]]
    scales: dict[str, list[float]] = dataclasses.field(default_factory=lambda: defaultdict(list))
    laws: list[str] = dataclasses.field(default_factory=list)

    def arrays(self, name: str) -> tuple[np.ndarray, ...]:
        return tuple(
            np.array(getattr(self, f)[name]) for f in ("error", "bound", "noise_part", "raw", "level")
        )


def scaled_model(model: sim.Model, rng: np.random.Generator, per_key: bool, law: str) -> sim.Model:
    """The model with each bushing's stiffness scaled by log-uniform factors in [0.3, 3], every
    bushing under ``law``."""
    bushings = []
    for bushing in model.bushings:
        k = np.exp(rng.uniform(np.log(0.3), np.log(3.0), 4 if per_key else 1))
        factors = np.repeat(k, [1, 2, 1, 2]) if per_key else np.full(6, k[0])  # axial, radial x2, ...
        bushings.append(dataclasses.replace(bushing, stiffness=bushing.stiffness * factors, law=law))
    return dataclasses.replace(model, bushings=tuple(bushings))


def evaluate(n: int, seed: int, per_key: bool = False) -> Draws:
    """Simulate and identify ``n`` draws; collect every check's error and bounds."""
    rng = np.random.default_rng(seed)
    base = read_model("mcpherson")
    names = list(PROTOCOLS)
    out = Draws(*(defaultdict(list) for _ in range(5)))
    done = 0
    while done < n:
        fz, rack = PROTOCOLS[names[rng.integers(len(names))]]
        noise = float(NOISES[rng.integers(len(NOISES))])
        law = str(BUSHING_LAWS[rng.integers(len(BUSHING_LAWS))])
        model = scaled_model(base, rng, per_key, law)
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")  # a simulator warning of an odd equilibrium
                simulation = sim.simulate(
                    model, fz=fz, rack=rack, noise_mm=noise, seed=int(rng.integers(2**31))
                )
        except sim.SimulationError:  # a protocol the scaled model cannot reach
            continue
        result = hp.identify(simulation.measurement, simulation.mechanism, estimator=CLOSED)
        done += 1
        out.laws.append(law)
        for bushing, scaled in zip(base.bushings, model.bushings):
            out.scales[bushing.name].append(
                float(np.exp(np.mean(np.log(scaled.stiffness / bushing.stiffness))))
            )
        for name, joint_name, figure in CHECKS:
            joint, truth = result.joint(joint_name), simulation.truth.joint(joint_name)
            if figure == "location":
                error = float(np.linalg.norm(joint.location - truth.location))
                bound, noise_part = joint.error_95_mm, float(np.sqrt(CHI2_95[3]) * joint.sigma_mm[0])
                raw = joint.systematic_mm / _compliance(joint.type).location_factor
            else:
                error = float(np.degrees(np.arccos(min(1.0, abs(float(joint.axis @ truth.axis))))))
                bound, noise_part = joint.axis_error_95_deg, joint.uncertainty.axis_cone_95_deg
                raw = joint.axis_systematic_deg / _compliance(joint.type).axis_factor
            for field, value in zip(
                ("error", "bound", "noise_part", "raw", "level"), (error, bound, noise_part, raw, noise)
            ):
                getattr(out, field)[name].append(value)
    return out


def _compliance(type_name: str) -> Compliance:
    """The model-error factors of an elastic joint type."""
    compliance = JOINT_TYPES[type_name].compliance
    assert compliance is not None, f"{type_name} is not an elastic joint type"
    return compliance


def coverage(draws: Draws, name: str) -> tuple[float, float, float]:
    """The share of draws with the truth inside the bound, the lowest share at one noise level,
    and the median of bound / error."""
    error, bound, _, _, level = draws.arrays(name)
    inside = error <= bound
    lowest = min(float(np.mean(inside[level == n])) for n in np.unique(level))
    return float(np.mean(inside)), lowest, float(np.median(bound / error))


def summary(draws: Draws) -> str:
    """One sentence of the figures, as the README quotes it."""
    figures = [coverage(draws, name) for name, _, _ in CHECKS]
    n = len(draws.error[CHECKS[0][0]])
    within = ", ".join(
        f"{name} {c:.0%} (at worst {low:.0%})" for (name, _, _), (c, low, _) in zip(CHECKS, figures)
    )
    ratios = ", ".join(f"{name} {r:.1f}" for (name, _, _), (_, _, r) in zip(CHECKS, figures))
    return f"over {n} draws the truth lies within the bound in: {within}; median bound / error: {ratios}"


def calibrated(draws: Draws, name: str, level: float, law: str | None = None) -> str:
    """The smallest factor on the raw bound that puts the truth within the bound in ``level`` of
    the draws of every noise level under each bushing law (under ``law`` alone, if given)."""
    error, _, noise_part, raw, noise = draws.arrays(name)
    laws = np.array(draws.laws)
    chosen = np.unique(laws) if law is None else [law]
    cells = [(noise == n) & (laws == each) for n in np.unique(noise) for each in chosen]
    for kappa in np.arange(0.1, 20.0, 0.05):
        inside = error**2 <= (kappa * raw) ** 2 + noise_part**2
        if all(np.mean(inside[cell]) >= level for cell in cells):
            return f"{kappa:.2f}"
    return ">20"


def noise_only(n: int = 40) -> dict[str, int]:
    """How often the mark-noise 95% ellipsoid alone holds the true centre: mcpherson, the paper's
    9 load cases, 0.02 mm noise, seeds 0 to n - 1 (what the result offered before issue 11)."""
    inside = {"bushing_B": 0, "bushing_A": 0, "strut": 0}
    for seed in range(n):
        simulation = sim.simulate(
            read_model("mcpherson"), fz=[1000, 4000, 7000], rack=[-40, 0, 40], noise_mm=0.02, seed=seed
        )
        result = hp.identify(simulation.measurement, simulation.mechanism, estimator=CLOSED)
        for name in inside:
            gap = result.joint(name).location - simulation.truth.joint(name).location
            inside[name] += int(gap @ np.linalg.solve(result.joint(name).covariance_mm2, gap) <= CHI2_95[3])
    return inside


#: The Exudyn check: noise draws per corner, their noise (mm) and seed.
EXUDYN_DRAWS = 8
EXUDYN_NOISE_MM = 0.025
EXUDYN_SEED = 7
#: The Exudyn corner's joints for the checks (its names for bushing B, bushing A, the strut).
EXUDYN_JOINTS = {"bushing_B": "bushing_front", "bushing_A": "bushing_rear", "strut": "strut"}


@dataclasses.dataclass
class ExudynCheck:
    """Per check (``CHECKS``' names): errors, bounds, noise (0 or ``EXUDYN_NOISE_MM``) and the corner
    (0 to 5: load cases x stiffness) of each identification; the bound's noise part and its raw
    systematic part (before the factor), as in :class:`Draws`; and per corner, noise-free with no
    noise stated (so no floor: the deflection as the data show it), the error / raw bound
    (``seen``)."""

    error: dict[str, list[float]]
    bound: dict[str, list[float]]
    level: dict[str, list[float]]
    corner: dict[str, list[int]]
    noise_part: dict[str, list[float]] = dataclasses.field(default_factory=lambda: defaultdict(list))
    raw: dict[str, list[float]] = dataclasses.field(default_factory=lambda: defaultdict(list))
    seen: dict[str, list[float]] = dataclasses.field(default_factory=lambda: defaultdict(list))

    def arrays(self, name: str) -> tuple[np.ndarray, ...]:
        return tuple(np.array(getattr(self, f)[name]) for f in ("error", "bound", "level", "corner"))


def exudyn_check(draws: int = EXUDYN_DRAWS, seed: int = EXUDYN_SEED) -> ExudynCheck:
    """Identify Exudyn's corner at 0.3, 1 and 3 times the stiffness, 9 and 25 load cases, noise-free
    and in ``draws`` noise draws each; collect every check's error and bound."""
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "validation"))
    from exudyn_corner import (
        grid_load_cases,
        measurement_of,
        mechanism,
        noisy,
        paper_load_cases,
        simulate_corner,
    )

    rng = np.random.default_rng(seed)
    out = ExudynCheck(defaultdict(list), defaultdict(list), defaultdict(list), defaultdict(list))
    corners = [(cases, scale) for cases in (paper_load_cases, grid_load_cases) for scale in (0.3, 1.0, 3.0)]
    for index, (cases, scale) in enumerate(corners):
        corner = simulate_corner(cases(), bushing_scale=scale)
        ref = corner.reference_index
        for draw in range(draws + 1):
            noise = 0.0 if draw == 0 else EXUDYN_NOISE_MM
            points = corner.points if draw == 0 else noisy(corner.points, noise, rng)
            result = hp.identify(
                measurement_of(corner, points), mechanism(), noise_mm=EXUDYN_NOISE_MM, estimator=CLOSED
            )
            for name, joint_name, figure in CHECKS:
                exudyn_name = EXUDYN_JOINTS[joint_name]
                figures = _figures(result.joint(exudyn_name), corner.truth[exudyn_name], ref, figure)
                for field, value in zip(
                    ("error", "bound", "noise_part", "raw", "level", "corner"), (*figures, noise, index)
                ):
                    getattr(out, field)[name].append(value)
        result = hp.identify(measurement_of(corner), mechanism(), estimator=CLOSED)  # no noise stated
        for name, joint_name, figure in CHECKS:
            exudyn_name = EXUDYN_JOINTS[joint_name]
            error, _, _, raw = _figures(result.joint(exudyn_name), corner.truth[exudyn_name], ref, figure)
            out.seen[name].append(error / raw)
    return out


def _figures(joint, truth, ref: int, figure: str) -> tuple[float, float, float, float]:
    """Error, bound, the bound's noise part and its raw systematic part (before the factor) of one
    check of an Exudyn identification; ``truth`` Exudyn's, ``ref`` the reference load case."""
    if figure == "location":
        error = float(np.linalg.norm(joint.location - truth.location[ref]))
        noise_part = float(np.sqrt(CHI2_95[3]) * joint.sigma_mm[0])
        return (
            error,
            joint.error_95_mm,
            noise_part,
            joint.systematic_mm / _compliance(joint.type).location_factor,
        )
    cosine = min(1.0, abs(float(joint.axis @ truth.axis[ref])))
    raw = joint.axis_systematic_deg / _compliance(joint.type).axis_factor
    return (
        float(np.degrees(np.arccos(cosine))),
        joint.axis_error_95_deg,
        joint.uncertainty.axis_cone_95_deg,
        raw,
    )


def exudyn_figures(check: ExudynCheck, name: str) -> tuple[float, float, bool, float]:
    """Coverage, median bound / error, every noise-free bound holding, and the largest ratio of a
    noisy bound to the noise-free bound of its corner."""
    error, bound, level, corner = check.arrays(name)
    free = level == 0
    ratio = max(
        float(bound[(corner == k) & ~free].max() / bound[(corner == k) & free][0]) for k in np.unique(corner)
    )
    return (
        float(np.mean(error <= bound)),
        float(np.median(bound / error)),
        bool(np.all((error <= bound)[free])),
        ratio,
    )


def exudyn_table(check: ExudynCheck) -> str:
    """The Exudyn check as printed."""
    n = len(check.error[CHECKS[0][0]])
    lines = [
        f"Exudyn corner, stiffness 0.3x, 1x, 3x, 9 and 25 load cases, noise-free and {EXUDYN_DRAWS} draws at "
        f"{EXUDYN_NOISE_MM} mm each (seed {EXUDYN_SEED}), {n} identifications, noise_mm stated",
        f"{'':<11}{'truth within bound':>19}{'median bound/error':>20}{'noise-free held':>16}"
        f"{'noisy/noise-free bound':>23}",
    ]
    for name, _, _ in CHECKS:
        share, ratio, held, growth = exudyn_figures(check, name)
        lines.append(f"{name:<11}{share:>19.1%}{ratio:>20.2f}{'yes' if held else 'no':>16}{growth:>23.2f}")
    return "\n".join(lines)


#: Stiffness-factor bins of the ``--aim`` table.
SCALE_BINS = ((0.3, 0.7), (0.7, 1.4), (1.4, 3.0))
#: Issue 19's aim: the median of bound / error at most this, on Exudyn's corner.
AIM_RATIO = 3.0


def kappa_for_median(error: np.ndarray, noise_part: np.ndarray, raw: np.ndarray, ratio: float) -> float:
    """The largest factor ``kappa`` on the raw bound whose bound ``hypot(kappa raw, noise part)`` has a
    median of bound / error at most ``ratio`` (0 when the noise part alone exceeds it)."""
    best = 0.0
    for kappa in np.round(np.arange(0.05, 20.0, 0.05), 2):  # the grid of ``calibrated``, exact
        if np.median(np.hypot(kappa * raw, noise_part) / error) > ratio:
            break
        best = float(kappa)
    return best


def aim_table(uniform: Draws, per_key: Draws, check: ExudynCheck) -> str:
    """The ``--aim`` tables as printed: the factor each check needs for 90% on the simulator
    (``calibrated``), against the largest with which Exudyn's median bound / error is at most 3;
    the ratio error / raw bound on both engines, Exudyn's with and without a noise stated (the
    floor, a deflection the stated noise can hide, is in the raw bound only with one); then,
    noise-free on the simulator (one factor per bushing), that ratio by the stiffness factor of
    each bushing, median (90% quantile)."""
    n = len(uniform.error[CHECKS[0][0]])
    lines = [
        f"kappa for 90% at every noise level under each bushing law on the simulator ({n} draws each) "
        "against the largest kappa "
        f"with a median bound/error of at most {AIM_RATIO:g} on Exudyn's corner (the --exudyn draws)",
        f"{'':<11}{'one factor/bushing':>19}{'each stiffness':>15}{'Exudyn aim allows':>18}",
    ]
    for name, _, _ in CHECKS:
        error, _, _, _ = check.arrays(name)
        allowed = kappa_for_median(
            error, np.array(check.noise_part[name]), np.array(check.raw[name]), AIM_RATIO
        )
        lines.append(
            f"{name:<11}{calibrated(uniform, name, 0.90):>19}{calibrated(per_key, name, 0.90):>15}"
            f"{allowed:>18.2f}"
        )
    lines += [
        "",
        "error / raw bound (the factor each draw needs): simulator noise-free (one factor per bushing), "
        "median (90% quantile); Exudyn noise-free with no noise stated (9 load cases at 0.3x, 1x, 3x, then "
        f"25), noise-free with {EXUDYN_NOISE_MM} mm stated and at {EXUDYN_NOISE_MM} mm (medians)",
        f"{'':<11}{'simulator':>16}{'Exudyn, none stated':>38}{'stated, noise-free':>20}{'noisy':>8}",
    ]
    for name, _, _ in CHECKS:
        error, _, _, raw, level = uniform.arrays(name)
        q = (error / raw)[level == 0]
        error, _, level, _ = check.arrays(name)
        ratio = error / np.array(check.raw[name])
        seen = np.array(check.seen[name])
        lines.append(
            f"{name:<11}{f'{np.median(q):.2f} ({np.quantile(q, 0.9):.2f})':>16}"
            f"{' '.join(f'{x:.2f}' for x in seen):>38}{np.median(ratio[level == 0]):>20.2f}"
            f"{np.median(ratio[level > 0]):>8.2f}"
        )
    lines += [
        "",
        "noise-free simulator draws (one factor per bushing): error / raw bound, median (90% quantile), "
        "by the stiffness factor of each bushing",
        f"{'':<24}" + "".join(f"{f'{lo:g}-{hi:g}x':>16}" for lo, hi in SCALE_BINS),
    ]
    for name, _, _ in CHECKS:
        error, _, _, raw, level = uniform.arrays(name)
        free = level == 0
        for bushing, scales in uniform.scales.items():
            scale = np.array(scales)
            cells = []
            for lo, hi in SCALE_BINS:
                q = (error / raw)[free & (scale >= lo) & (scale <= hi)]
                cells.append(f"{np.median(q):.2f} ({np.quantile(q, 0.9):.2f})" if q.size else "-")
            lines.append(f"{name + ' by ' + bushing:<24}" + "".join(f"{c:>16}" for c in cells))
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--draws", type=int, default=120)
    parser.add_argument("--seed", type=int, default=2)
    parser.add_argument("--per-key", action="store_true")
    parser.add_argument("--calibrate", action="store_true")
    parser.add_argument("--noise-only", action="store_true", help="the noise ellipsoid alone, 40 draws")
    parser.add_argument("--exudyn", action="store_true", help="check the factors on Exudyn's corner")
    parser.add_argument("--aim", action="store_true", help="the factors issue 19's aim would need")
    args = parser.parse_args()
    if args.aim:
        uniform, per_key = evaluate(args.draws, args.seed), evaluate(args.draws, args.seed, per_key=True)
        print(aim_table(uniform, per_key, exudyn_check()))
        return
    if args.exudyn:
        print(exudyn_table(exudyn_check()))
        return
    if args.noise_only:
        inside = noise_only()
        print(
            "truth inside the mark-noise 95% ellipsoid, of 40 draws: "
            + ", ".join(f"{k} {v}" for k, v in inside.items())
        )
        return
    draws = evaluate(args.draws, args.seed, args.per_key)
    spread = "each stiffness its own factor" if args.per_key else "one factor per bushing"
    print(
        f"mcpherson, {args.draws} draws (seed {args.seed}), bushing stiffness 0.3x-3x ({spread}), "
        f"{len(PROTOCOLS)} protocols, noise {', '.join(map(str, NOISES))} mm"
    )
    print(
        f"{'':<11}{'truth within bound':>19}{'median bound/error':>20}{'median error':>14}"
        "   by noise level; by bushing law"
    )
    laws = np.array(draws.laws)
    for name, _, figure in CHECKS:
        error, bound, _, _, level = draws.arrays(name)
        share, _, ratio = coverage(draws, name)
        unit = "mm" if figure == "location" else "deg"
        inside = error <= bound
        levels = ", ".join(f"{n:g}: {np.mean(inside[level == n]):.0%}" for n in np.unique(level))
        by_law = ", ".join(f"{law}: {np.mean(inside[laws == law]):.0%}" for law in BUSHING_LAWS)
        print(
            f"{name:<11}{share:>19.1%}{ratio:>20.2f}{np.median(error):>10.3f} {unit:<3}   {levels}; {by_law}"
        )
    print(summary(draws))
    if args.calibrate:
        counts = ", ".join(f"{law} {int(np.sum(laws == law))}" for law in BUSHING_LAWS)
        print(f"smallest kappa for 90% / 95% coverage at every noise level (draws by law: {counts}):")
        print(f"  {'':<11} {'under each law':>14}" + "".join(f"{law:>18}" for law in BUSHING_LAWS))
        for name, _, _ in CHECKS:
            alone = "".join(
                f"{calibrated(draws, name, 0.90, law) + ' / ' + calibrated(draws, name, 0.95, law):>18}"
                for law in BUSHING_LAWS
            )
            both = f"{calibrated(draws, name, 0.90)} / {calibrated(draws, name, 0.95)}"
            print(f"  {name:<11} {both:>14}{alone}")
        shipped = {
            name: (kind.compliance.location_factor, kind.compliance.axis_factor)
            for name, kind in JOINT_TYPES.items()
            if kind.compliance is not None
        }
        print(f"shipped (location, axis): {shipped}")


if __name__ == "__main__":
    main()
