"""The maximum likelihood's covariance with and without the noise-made excess of its information.

The information at the maximum-likelihood estimate ``S`` is evaluated at each load case's fitted
unknowns, which carry noise; where a joint is seen through a motion the data barely excite, that
noise acts as signal and ``S`` exceeds the information at the truth by about ``E``
(:func:`hardpoints.likelihood._solver.noise_information`: ``E S(x + n) = S(x) + E``). This script
compares, over noise draws, the 95% regions of the joint's location from

- ``inv(S)``: the inverse information at the estimate (``fit_joint(noise_correction=False)``);
- ``inv(S-E)``: the estimated information at the truth inverted (the default), with the joint not
  determined above a noise share (the largest generalised eigenvalue of ``E`` against ``S``).

Cases: the paper's 9 load cases of the built-in ``mcpherson`` model (``hardpoints simulate
mcpherson --fz 1000,4000,7000 --rack=-40,0,40 --noise-mm 0.025``), its inner tie-rod joint (a ball
on the rack line, across the rack seen only through the rod's spin) and its outer one (a ball the
swing determines: a share near 0); and the Exudyn corner on a tracking sweep
(``exudyn_tracking.py``: 200 small positions, 0.2 mm), its inner tie-rod joint (the bound at the
truth is hundreds of mm across the rack). Per case and covariance:

- ``inside``: the draws whose truth lies in the 95% ellipsoid (chi-square, 3 degrees of freedom),
  of the draws it calls determined (a finite covariance, the largest 1-sigma at most
  ``MAX_SIGMA_MM``, as ``identify`` calls it); ``weak``: the same along the ellipsoid's longest axis
  alone (``|u.e| < 1.96 sigma``); ``RMSE/sigma``: the RMS error along that axis over the RMS of its
  1-sigma;
- ``determined``: the share of the draws called determined.

Run ``python validation/noise_excess.py [--draws D] [--sweep-draws D]``; ``docs/likelihood.md``
quotes its output. It is not run by CI (minutes: every draw is fitted twice).

``--together [--draws D]``: the ideal joints of the paper's load cases solved together
(:func:`hardpoints.likelihood.fit_mechanism`, started from the pairwise fits, as ``identify``
solves them), against the pairwise fits, for the inner tie-rod joint and the two balls on the
spindle's steering rod and front arm (:func:`together_table`). Together, each joint's covariance is
from the mechanism's ``S - E``; its noise share is its own (the marginal information of its
unknowns less its excess against its marginal information). Rows:

- ``pairwise, share``: ``fit_joint(verdict="share")``, ``inv(S-E)``, not determined above
  ``NOISE_SHARE``;
- ``together, share``: ``fit_mechanism(verdict="share")``: not determined above ``NOISE_SHARE`` of
  its own share, the others' covariance with that joint's own excess left in
  (``_mechanism._verdicts``);
- ``pairwise``: ``fit_joint``'s default, the profile along the weakest axis
  (``_verdict.profile_verdict``);
- ``together``: ``fit_mechanism``'s default (and ``identify``'s): each joint judged by the profile
  of the mechanism's likelihood along its weakest axis (every other unknown of the mechanism
  re-optimised), its variance along that axis the profile's (``_mechanism._profile_verdicts``,
  ``_profiled_covariance``);
- ``together, pairwise profile``: ``fit_mechanism(verdict="pairwise")``, the default before: each
  joint judged by its pairwise profile, its variance along that axis that profile's
  (``_mechanism._pairwise_profiles``);
- ``together, inv(S)``: the uncorrected information, not determined above 0.5 (before the
  correction);
- ``together, else pairwise``: what ``identify`` keeps: the joint's pairwise fit where the together
  one is not determined and the pairwise one is.

``--verdicts [--draws D] [--sweep-draws D]``: the inner tie-rod joint's verdict (is it determined,
and its sigma along its weakest axis) by several rules side by side on the same draws
(:data:`VERDICTS`, :func:`verdict_table`: 300 draws of the paper's load cases, 20 of the tracking
sweep): the share at the estimate or at the closed-form start, the share along a segment of the
weakest axis, the profile of the likelihood along it (plain, Cox-Reid adjusted, integrated,
scaled by its path's data share) and ``fit_joint(verdict="profile")``; and, on the CLI's seeds and
the README's C3D trial, ``fit_joint`` with either verdict and either noise
(:func:`verdict_seed_table`). docs/likelihood.md ("The verdict along the weakest axis") quotes both.

``--coverage``: the draws of the together coverage test, with either verdict (:func:`coverage_table`).

``--rules [--draws D]``: the rack joint's mechanism profile (``fit_mechanism``'s default verdict)
walked to its last offset on both sides and recorded (:class:`_ProfileRecorder`), its 95% interval
then taken by several rules side by side on the same draws (:data:`RULES`, :func:`rules_tables`):
the default before (the rise scaled by its path's data share), the default
:func:`~hardpoints.likelihood._verdict.calibrated_rise` (the
functional errors-in-variables model's variance), the share at the estimate alone, the plain and
the Cox-Reid adjusted profile; on :func:`together_table`'s 200 draws, :func:`coverage_table`'s 70
and ``validation/independent_engine.py``'s 300 (Exudyn's corner). docs/likelihood.md ("Calibrating
the profile") quotes it.

``--screen [--draws D]``: the profile verdict's screen (a joint whose noise share is at most
``_verdict.PROFILE_FLOOR`` is judged on its curvature, without a profile) against the profile
itself on every ideal joint of the paper's load cases (:func:`screen_table`).
"""

from __future__ import annotations

import argparse
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

__all__ = [
    "DRAWS",
    "SWEEP_DRAWS",
    "TOGETHER_DRAWS",
    "SHARES",
    "Draws",
    "paper_draws",
    "sweep_draws",
    "table",
    "seed_table",
    "together_draws",
    "together_table",
    "VERDICTS",
    "verdict_draw",
    "verdict_draws",
    "verdict_table",
    "verdict_seed_table",
    "RULES",
    "rule_rises",
    "rule_draws",
    "exudyn_rule_draws",
    "rules_table",
    "rules_tables",
    "GROWTH_SWEEP_DRAWS",
    "side_growth",
    "sweep_growth_draws",
    "growth_table",
]

DRAWS = 300
TOGETHER_DRAWS = 200
VERDICT_DRAWS = 300
VERDICT_SWEEP_DRAWS = 20
SWEEP_DRAWS = 100
SEED = 18
NOISE_MM = 0.025
SWEEP_NOISE_MM = 0.2
SWEEP_POSITIONS = 200
#: --growth's draws of the tracking sweep (draw ``k`` with the noise of ``default_rng(k)``).
GROWTH_SWEEP_DRAWS = 60

#: The largest 1-sigma (mm) of a determined joint: ``identify``'s default ``max_sigma_mm``.
MAX_SIGMA_MM = 50.0

#: Noise shares above which ``inv(S-E)`` is tabulated as not determined.
SHARES = (0.5, 0.6, 0.7, 0.8, 0.9, 1.0)

#: chi-square(3) 95% quantile; the normal's two-sided 95% quantile.
CHI2_3_95 = 7.814727903251178
Z_95 = 1.959963984540054

#: The inner tie rod's fit: a ball on a line (the rack's); the outer one's: a ball.
KINDS = {"tie_rod_inner": "spherical_translational", "tie_rod_outer": "spherical"}


@dataclass
class Draws:
    """One joint's fits over the draws: errors (D, 3) mm, covariances (D, 3, 3) mm^2 of ``inv(S)``
    and of ``inv(S-E)`` (NaN: not regular), noise shares (D,)."""

    error: np.ndarray
    plain: np.ndarray
    corrected: np.ndarray
    share: np.ndarray


def _fits(kind: str, marks: np.ndarray, sigma: float, ref: int, truth: np.ndarray):
    from hardpoints.likelihood import fit_joint

    plain = fit_joint(kind, marks, sigma_mm=sigma, reference=ref, noise_correction=False)
    corrected = fit_joint(kind, marks, sigma_mm=sigma, reference=ref, max_noise_share=np.inf, verdict="share")
    return (
        plain.params.location[0] - truth,
        plain.covariance.block("location"),
        corrected.covariance.block("location"),
        corrected.noise_share,
    )


def _collect(rows: list) -> Draws:
    error, plain, corrected, share = (np.array(v) for v in zip(*rows, strict=True))
    return Draws(error, plain, corrected, share)


def paper_simulation():
    """The built-in mcpherson model in the paper's 9 load cases, noise-free."""
    from hardpoints import io, sim

    return sim.simulate(io.read_model("mcpherson"), fz=[1000, 4000, 7000], rack=[-40, 0, 40])


def _paper_marks(simulation, name: str):
    m = simulation.measurement
    truth = next(j for j in simulation.truth.joints if j.name == name)
    ref = m.load_cases.index(m.reference)
    return [m.parts.index(p) for p in truth.parts], np.asarray(truth.location), ref


def paper_bound(simulation, name: str, noise_mm: float = NOISE_MM) -> np.ndarray:
    """The Cramer-Rao bound (3, 3) mm^2 of joint ``name``'s location at the simulator's truth: the
    shapes its noise-free reference marks, the poses fitted to its noise-free marks (exact)."""
    from hardpoints.joints import Params
    from hardpoints.kinematics import fit_poses
    from hardpoints.likelihood import cramer_rao_bound

    parts, location, ref = _paper_marks(simulation, name)
    marks = simulation.measurement.points[:, parts]
    truth = next(j for j in simulation.truth.joints if j.name == name)
    fit = fit_poses(marks[ref][None], marks, np.ones(marks.shape[:3], dtype=bool))
    (R1, R2), (t1, t2) = np.moveaxis(fit.R_world_part, 1, 0), np.moveaxis(fit.t_world_part, 1, 0)
    R_1_2 = np.swapaxes(R1, 1, 2) @ R2
    t_1_2 = np.einsum("lji,lj->li", R1, t2 - t1)
    axis = None if truth.axis is None else np.asarray(truth.axis)[None]
    params = Params(location[None], axis=axis)
    bound = cramer_rao_bound(
        KINDS[name], marks[ref], R1, t1, R_1_2, t_1_2, params, sigma_mm=noise_mm, reference=ref
    )
    return bound.covariance.block("location")


def paper_draws(n_draws: int = DRAWS, seed: int = SEED, noise_mm: float = NOISE_MM) -> dict[str, Draws]:
    """The inner and outer tie-rod joints of the paper's load cases over ``n_draws`` draws (each
    draw's noise on every mark, as ``hardpoints simulate`` adds it)."""
    simulation = paper_simulation()
    points = simulation.measurement.points
    rng = np.random.default_rng(seed)
    rows: dict[str, list] = {name: [] for name in KINDS}
    for _ in range(n_draws):
        noisy = points + rng.normal(0.0, noise_mm, points.shape)
        for name, kind in KINDS.items():
            parts, truth, ref = _paper_marks(simulation, name)
            rows[name].append(_fits(kind, noisy[:, parts], noise_mm, ref, truth))
    return {name: _collect(r) for name, r in rows.items()}


def sweep_draws(n_draws: int = SWEEP_DRAWS, seed: int = SEED) -> tuple[Draws, np.ndarray]:
    """The Exudyn corner's inner tie-rod joint on the tracking sweep, and its bound at the truth."""
    from exudyn_corner import JOINTS, noisy, simulate_corner
    from exudyn_tracking import bound_at_truth, sweep_load_cases

    corner = simulate_corner(sweep_load_cases(SWEEP_POSITIONS))
    ref = corner.reference_index
    kind, parts = JOINTS["tie_rod_inner"]
    index = [corner.parts.index(p) for p in parts]
    truth = corner.truth["tie_rod_inner"].location[ref]
    rng = np.random.default_rng(seed)
    rows = [
        _fits(kind, noisy(corner.points, SWEEP_NOISE_MM, rng)[:, index], SWEEP_NOISE_MM, ref, truth)
        for _ in range(n_draws)
    ]
    return _collect(rows), bound_at_truth(corner, "tie_rod_inner", SWEEP_NOISE_MM)


def figures(error: np.ndarray, covariance: np.ndarray) -> tuple[float, float, float, float]:
    """Of the draws called determined: the share of them (of all), ``inside``, ``weak`` and
    ``RMSE/sigma`` along each covariance's longest axis (NaN when none is determined)."""
    finite = np.isfinite(covariance).all(axis=(1, 2))
    largest = np.full(len(covariance), np.inf)
    values, vectors = np.linalg.eigh(np.where(finite[:, None, None], covariance, np.eye(3)))
    largest[finite] = np.sqrt(np.maximum(values[finite, -1], 0.0))
    determined = finite & (values[:, 0] > 0) & (largest <= MAX_SIGMA_MM)
    if not determined.any():
        return 0.0, float("nan"), float("nan"), float("nan")
    e, C, u = error[determined], covariance[determined], vectors[determined, :, -1]
    d2 = np.einsum("di,di->d", e, np.linalg.solve(C, e[..., None])[..., 0])
    along = np.einsum("di,di->d", e, u)
    sigma = largest[determined]
    return (
        float(determined.mean()),
        float(np.mean(d2 <= CHI2_3_95)),
        float(np.mean(np.abs(along) <= Z_95 * sigma)),
        float(np.sqrt(np.mean(along**2)) / np.sqrt(np.mean(sigma**2))),
    )


def _rows(draws: Draws) -> list[str]:
    lines = []
    plain = figures(draws.error, draws.plain)
    lines.append(_row("inv(S)", "-", plain))
    lines.append(_row("inv(S)", "0.5", figures(draws.error, _above(draws.plain, draws.share, 0.5))))
    for limit in SHARES:
        corrected = _above(draws.corrected, draws.share, limit)
        lines.append(_row("inv(S-E)", f"{limit:g}", figures(draws.error, corrected)))
    return lines


def _above(covariance: np.ndarray, share: np.ndarray, limit: float) -> np.ndarray:
    """``covariance`` with NaN where the share exceeds ``limit`` (not determined)."""
    return np.where((share <= limit)[:, None, None], covariance, np.nan)


def _row(name: str, limit: str, values: tuple[float, float, float, float]) -> str:
    determined, inside, weak, ratio = values
    percent = f"{100 * determined:10.1f}% {100 * inside:7.1f}% {100 * weak:6.1f}%"
    return f"{name:<9} {limit:>10} {percent} {ratio:10.2f}"


def _header(title: str, draws: Draws) -> list[str]:
    q = np.quantile(draws.share, [0.1, 0.5, 0.9])
    rmse = np.sqrt(np.mean(np.sum(draws.error**2, axis=1)))
    return [
        title,
        f"noise share: 10% {q[0]:.3f}, median {q[1]:.3f}, 90% {q[2]:.3f}; RMS error {rmse:.2f} mm",
        f"{'covariance':<9} {'share max':>10} {'determined':>11} {'inside':>8} {'weak':>7} "
        f"{'RMSE/sigma':>10}",
    ]


def table(n_draws: int = DRAWS, sweep: int = SWEEP_DRAWS, seed: int = SEED) -> str:
    """The tables of the module docstring, as text."""
    lines = []
    simulation = paper_simulation()
    for name, draws in paper_draws(n_draws, seed).items():
        largest = np.sqrt(np.linalg.eigvalsh(paper_bound(simulation, name))[-1])
        title = (
            f"the paper's 9 load cases (built-in mcpherson), {NOISE_MM} mm, {name}, {n_draws} draws "
            f"(seed {seed}); largest 1-sigma of the bound at the truth {largest:.3g} mm"
        )
        lines += _header(title, draws) + _rows(draws) + [""]
    if sweep:
        draws, bound = sweep_draws(sweep, seed)
        title = (
            f"Exudyn corner, tracking sweep of {SWEEP_POSITIONS} positions, {SWEEP_NOISE_MM} mm, "
            f"tie_rod_inner, {sweep} draws (seed {seed}); largest 1-sigma of the bound at the truth "
            f"{np.sqrt(np.linalg.eigvalsh(bound)[-1]):.1f} mm"
        )
        lines += _header(title, draws) + _rows(draws)
    return "\n".join(lines).rstrip()


#: The joints of :func:`together_table`: the rack's ball on a line and two balls of the tree.
TOGETHER_JOINTS = ("tie_rod_inner", "tie_rod_outer", "front_ball")


def _together_draw(simulation, noisy: np.ndarray, noise_mm: float) -> dict[str, tuple]:
    """One draw: per joint of :data:`TOGETHER_JOINTS`, the error (3,) mm and the location's
    covariance (3, 3) mm^2 (NaN: not determined) of each row of :func:`together_table`."""
    from hardpoints.joints._motions import ML_TYPES
    from hardpoints.likelihood import IdealJoint, fit_joint, fit_mechanism

    m = simulation.measurement
    ref = m.load_cases.index(m.reference)
    ideal = [spec for spec in simulation.mechanism.joints if spec.type in ML_TYPES]
    parts = sorted({p for spec in ideal for p in spec.parts})
    columns = [m.parts.index(p) for p in parts]
    marks = noisy[:, columns]

    def paired(verdict):
        return {
            spec.name: fit_joint(
                spec.type,
                marks[:, [parts.index(p) for p in spec.parts]],
                sigma_mm=noise_mm,
                reference=ref,
                parts=spec.parts,
                verdict=verdict,
            )
            for spec in ideal
        }

    pairwise, pairwise_share = paired("profile"), paired("share")
    joints = [IdealJoint(spec.name, spec.type, spec.parts) for spec in ideal]

    def solved(start, **options):
        return fit_mechanism(marks, parts=parts, joints=joints, sigma_mm=noise_mm, reference=ref, start=start,
                             **options)  # fmt: skip

    together = solved(pairwise)
    by_pair = solved(pairwise, verdict="pairwise")
    by_share = solved(pairwise_share, verdict="share")
    again = together.joints  # the together estimate: the other covariances at it, one step from it
    plain = solved(again, noise_correction=False)
    out = {}
    for name in TOGETHER_JOINTS:
        truth = np.asarray(next(j for j in simulation.truth.joints if j.name == name).location)
        alone, joint = pairwise[name], together.joints[name]
        error, alone_error = joint.params.location[0] - truth, alone.params.location[0] - truth
        shared = by_share.joints[name]
        nan = np.full((3, 3), np.nan)
        uncorrected = (
            plain.joints[name].covariance.block("location") if plain.joints[name].noise_share <= 0.5 else nan
        )
        fallback = (
            (error, joint.covariance.block("location"))
            if joint.determined or not alone.determined
            else (alone_error, alone.covariance.block("location"))
        )
        out[name] = (
            (alone_error, pairwise_share[name].covariance.block("location"), alone.noise_share),
            (error, shared.covariance.block("location"), shared.noise_share),
            (alone_error, alone.covariance.block("location"), alone.noise_share),
            (error, joint.covariance.block("location"), joint.noise_share),
            (error, by_pair.joints[name].covariance.block("location"), by_pair.joints[name].noise_share),
            (error, uncorrected, plain.joints[name].noise_share),
            fallback + (float("nan"),),
        )
    return out


#: The rows of :func:`together_table`.
TOGETHER_ROWS = (
    "pairwise, share",
    "together, share",
    "pairwise",
    "together",
    "together, pairwise profile",
    "together, inv(S)",
    "together, else pairwise",
)


def together_draws(n_draws: int = TOGETHER_DRAWS, seed: int = SEED, noise_mm: float = NOISE_MM):
    """Per joint of :data:`TOGETHER_JOINTS` and row of :data:`TOGETHER_ROWS`, the :class:`Draws`
    (``plain`` unused, NaN) over ``n_draws`` noise draws of the paper's load cases."""
    simulation = paper_simulation()
    points = simulation.measurement.points
    rng = np.random.default_rng(seed)
    rows: dict[str, list[list]] = {name: [[] for _ in TOGETHER_ROWS] for name in TOGETHER_JOINTS}
    for _ in range(n_draws):
        noisy = points + rng.normal(0.0, noise_mm, points.shape)
        for name, values in _together_draw(simulation, noisy, noise_mm).items():
            for k, (error, covariance, share) in enumerate(values):
                rows[name][k].append((error, np.full((3, 3), np.nan), covariance, share))
    return {name: [_collect(r) for r in per] for name, per in rows.items()}


def together_table(n_draws: int = TOGETHER_DRAWS, seed: int = SEED) -> str:
    """Pairwise against together (the rows of :data:`TOGETHER_ROWS`) on the paper's load cases, as
    text: per joint the RMS error of each estimate and its noise share's quantiles, per row the
    share of draws determined, the 95% ellipsoid's coverage among them (``inside``), along its
    longest axis alone (``weak``, with its Clopper-Pearson 95% bounds) and the RMS error along it
    over its RMS 1-sigma."""
    lines = []
    for name, per in together_draws(n_draws, seed).items():
        rmse = [np.sqrt(np.mean(np.sum(per[k].error ** 2, axis=1))) for k in (2, 3)]
        shares = [np.quantile(per[k].share, [0.1, 0.5, 0.9]) for k in (2, 3)]
        lines += [
            f"the paper's 9 load cases (built-in mcpherson), {NOISE_MM} mm, {name}, {n_draws} draws "
            f"(seed {seed})",
            f"RMS error: pairwise {rmse[0]:.3g} mm, together {rmse[1]:.3g} mm; noise share 10%/median/90%: "
            f"pairwise {shares[0][0]:.3f}/{shares[0][1]:.3f}/{shares[0][2]:.3f}, "
            f"together {shares[1][0]:.3f}/{shares[1][1]:.3f}/{shares[1][2]:.3f}",
            f"{'fit':<24} {'determined':>11} {'inside':>8} {'weak':>7} {'95% bounds':>13} {'RMSE/sigma':>10}",
        ]
        for row, draws in zip(TOGETHER_ROWS, per, strict=True):
            determined, inside, weak, ratio = figures(draws.error, draws.corrected)
            n = int(round(determined * n_draws))
            low, high = _binomial_bounds(int(round(weak * n)), n) if n else (float("nan"), float("nan"))
            lines.append(
                f"{row:<24} {100 * determined:10.1f}% {100 * inside:7.1f}% {100 * weak:6.1f}% "
                f"{100 * low:5.1f}-{100 * high:5.1f}% {ratio:10.2f}"
            )
        lines.append("")
    return "\n".join(lines).rstrip()


def coverage_table(n_draws: int = 70, seed: int = 181, sigma_mm: float = 0.02) -> str:
    """The draws of ``tests/joints/test_likelihood_mechanism.py``'s together coverage test (the
    built-in model in the paper's 9 load cases, ``validation/joints_together.py``'s scene, seed
    181, 0.02 mm), by ``fit_mechanism`` with either verdict: of the rack joint's determined draws,
    how many hold the truth in the 95% ellipsoid and within 1.96 sigma along its longest axis, and
    the RMS error along it over its sigma."""
    from hardpoints.likelihood import fit_mechanism

    exact, truth, joints, near, parts, reference = _coverage_scene()
    lines = [
        f"fit_mechanism, the paper's 9 load cases ({n_draws} draws at {sigma_mm} mm, seed {seed}), "
        "tie_rod_inner",
        f"{'verdict':<8} {'determined':>10} {'inside':>7} {'weak':>5} {'95% bounds':>13} {'RMSE/sigma':>10}",
    ]
    for verdict in ("profile", "share"):
        rng = np.random.default_rng(seed)
        inside, ratios = 0, []
        for _ in range(n_draws):
            marks = exact + rng.normal(scale=sigma_mm, size=exact.shape)
            joint = fit_mechanism(
                marks, parts=parts, joints=joints, sigma_mm=sigma_mm, reference=reference,
                near=near, verdict=verdict,
            ).joints["tie_rod_inner"]  # fmt: skip
            if not joint.determined:
                continue
            C = joint.covariance.block("location")
            e = joint.params.location[0] - truth
            inside += int(e @ np.linalg.solve(C, e) <= CHI2_3_95)
            values, vectors = np.linalg.eigh(C)
            ratios.append(float(e @ vectors[:, -1]) / np.sqrt(values[-1]))
        r = np.array(ratios)
        weak = int(np.sum(np.abs(r) <= Z_95))
        low, high = _binomial_bounds(weak, len(r))
        lines.append(
            f"{verdict:<8} {len(r):>10} {inside:>7} {weak:>5} {100 * low:5.1f}-{100 * high:5.1f}% "
            f"{np.sqrt(np.mean(r**2)):10.2f}"
        )
    return "\n".join(lines)


#: Noise draws of :func:`screen_table`.
SCREEN_DRAWS = 30


def screen_table(n_draws: int = SCREEN_DRAWS, seed: int = SEED) -> str:
    """The profile verdict's screen (``_verdict.PROFILE_FLOOR``: at most that noise share, a joint
    is judged on its curvature without a profile) against the profile itself, on the ideal joints
    of the paper's load cases (pairwise, ``fit_joint``'s default), ``n_draws`` draws at
    ``NOISE_MM``: per joint the draws screened, the draws whose verdict differs, the largest
    relative difference of the largest 1-sigma of the location (of the draws determined both ways)
    and the CPU seconds per fit with the screen and without."""
    from hardpoints.joints._motions import ML_TYPES
    from hardpoints.likelihood import _verdict, fit_joint

    simulation = paper_simulation()
    m = simulation.measurement
    ref = m.load_cases.index(m.reference)
    ideal = [spec for spec in simulation.mechanism.joints if spec.type in ML_TYPES]
    rng = np.random.default_rng(seed)
    rows = {
        spec.name: {"screened": 0, "differ": 0, "sigma": 0.0, "with": 0.0, "without": 0.0} for spec in ideal
    }
    floor = _verdict.PROFILE_FLOOR
    for _ in range(n_draws):
        noisy = m.points + rng.normal(0.0, NOISE_MM, m.points.shape)
        for spec in ideal:
            marks = noisy[:, [m.parts.index(p) for p in spec.parts]]
            fits = {}
            for name, value in (("with", floor), ("without", -1.0)):
                _verdict.PROFILE_FLOOR = value
                clock = time.process_time()
                try:
                    fits[name] = fit_joint(
                        spec.type, marks, sigma_mm=NOISE_MM, reference=ref, parts=spec.parts
                    )
                finally:
                    _verdict.PROFILE_FLOOR = floor
                rows[spec.name][name] += (time.process_time() - clock) / n_draws
            row, a, b = rows[spec.name], fits["with"], fits["without"]
            row["screened"] += int(a.noise_share <= floor)
            row["differ"] += int(a.determined != b.determined)
            if a.determined and b.determined:
                largest = [np.sqrt(np.linalg.eigvalsh(f.covariance.block("location"))[-1]) for f in (a, b)]
                row["sigma"] = max(row["sigma"], abs(largest[0] / largest[1] - 1.0))
    lines = [
        f"the profile verdict's screen (noise share at most {floor}), the paper's 9 load cases, "
        f"{NOISE_MM} mm, "
        f"{n_draws} draws (seed {seed}), pairwise",
        f"{'joint':<14} {'screened':>8} {'verdicts differ':>15} {'largest 1-sigma differs':>23} "
        f"{'CPU s, screen':>13} {'no screen':>9}",
    ]
    for name, row in rows.items():
        lines.append(
            f"{name:<14} {row['screened']:>8} {row['differ']:>15} {100 * row['sigma']:>22.2f}% "
            f"{row['with']:>13.3f} {row['without']:>9.3f}"
        )
    return "\n".join(lines)


def seed_table(seeds: tuple[int, ...] = (1, 2, 3, 4, 5, 6)) -> str:
    """``hardpoints identify`` (the defaults: maximum likelihood, the noise estimated, the ideal
    joints solved together) and ``--pairwise`` of the inner tie-rod joint in ``hardpoints simulate
    mcpherson --fz 1000,4000,7000 --rack=-40,0,40 --noise-mm 0.025 --seed S``: its verdict, its
    largest 1-sigma, its error, and which fit identify kept."""
    import hardpoints as hp
    from hardpoints import io, sim

    model = io.read_model("mcpherson")
    lines = [
        "identify, the paper's 9 load cases at 0.025 mm (hardpoints simulate --seed S), tie_rod_inner",
        f"{'seed':>4} {'fit':<9} {'determined':>10} {'1-sigma mm':>10} {'error mm':>9}  kept",
    ]
    for seed in seeds:
        simulation = sim.simulate(
            model, fz=[1000, 4000, 7000], rack=[-40, 0, 40], noise_mm=NOISE_MM, seed=seed
        )
        truth = next(j for j in simulation.truth.joints if j.name == "tie_rod_inner")
        for name, together in (("together", True), ("pairwise", False)):
            result = hp.identify(simulation.measurement, simulation.mechanism, together=together)
            joint = next(j for j in result.joints if j.name == "tie_rod_inner")
            sigma = joint.uncertainty.sigma_mm if joint.uncertainty is not None else None
            largest = float("nan") if sigma is None or np.isnan(sigma[0]) else float(sigma[0])
            error = float(np.linalg.norm(np.asarray(joint.location) - np.asarray(truth.location)))
            kept = (
                "pairwise"
                if not any(n.startswith("solved together with") for n in joint.notes)
                else (
                    "pairwise"
                    if any("its pairwise fit, which the data determine, is kept" in n for n in joint.notes)
                    else "together"
                )
            )
            lines.append(
                f"{seed:>4} {name:<9} {'yes' if joint.well_determined else 'no':>10} {largest:10.1f} "
                f"{error:9.1f}  {kept}"
            )
    return "\n".join(lines)


#: The verdicts of :func:`verdict_table`, in its order.
VERDICTS = (
    "at the estimate",
    "at the start",
    "segment +-2 sigma",
    "profile",
    "profile, Cox-Reid",
    "profile, corrected",
    "profile, integrated S",
    "profile x (S-E)/S",
    "segment, share axis",
    "fit_joint, profile",
)

#: Segment points (in corrected 1-sigma along the weakest axis) and profile offsets (in the
#: uncorrected 1-sigma, each side) of :func:`verdict_draw`.
SEGMENT = (-2.0, -1.0, 1.0, 2.0)
PROFILE = (1.0, 2.0, 3.0, 5.0, 8.0)


def _internals(kind: str, marks: np.ndarray, sigma: float, ref: int):
    """``fit_joint``'s problem, its closed-form start state and its solution (noise given)."""
    from hardpoints.joints._motions import MOTIONS
    from hardpoints.likelihood import _estimate
    from hardpoints.likelihood._solver import solve

    motion = MOTIONS[kind]
    points, used, sig = _estimate._check_marks(marks, None, sigma, ("S1", "S2"))
    cases, active, shapes, (R_w1, t_w1), (R_1_2, t_1_2), ref_k, start = _estimate._closed_form_start(
        kind, points, used, sig, ref, ("S1", "S2"), None, None
    )
    own = (shapes[0][active[0]], shapes[1][active[1]])
    problem = _estimate._problem(motion, points, used, sig, cases, active)
    state = _estimate.initial_state(motion, own, R_w1, t_w1, R_1_2, t_1_2, start, ref_k)
    return problem, state, solve(problem, state), ref_k


def _location(problem, info, ref, near, corrected: bool = True):
    """The reported location (3,), its covariance (3, 3) (NaN: not regular) and its Jacobian
    (3, n_g) with respect to the global unknowns, at :class:`~hardpoints.likelihood._verdict.Information`
    ``info``; ``corrected``: from ``S - excess``, else ``S``."""
    from hardpoints.likelihood import _estimate

    S = info.S - info.excess if corrected else info.S
    regular, C_gg = _estimate._inverse(0.5 * (S + S.T))
    if regular and np.linalg.eigvalsh(S)[0] <= 0:
        regular, C_gg = False, np.full_like(C_gg, np.nan)
    _, (names, G) = _estimate.report_jacobians(problem, info.state, info.bases, ref, near)
    i = names.index("location")
    rows = G[3 * i : 3 * i + 3]
    C = _estimate._joint_covariance(info.normal, info.X, C_gg, ref)
    params = _estimate._report_params(problem.motion, info.state, ref, near)[0]
    return params.location[0], rows @ C @ rows.T, rows[:, : len(C_gg)], C_gg


def _with_sigma(covariance: np.ndarray, u: np.ndarray, sigma: float) -> np.ndarray:
    """``covariance`` with its variance along ``u`` (a principal axis) set to ``sigma^2``; NaN for a
    NaN or infinite ``sigma``."""
    if not np.isfinite(sigma) or not np.isfinite(covariance).all():
        return np.full((3, 3), np.nan)
    return covariance + (sigma**2 - u @ covariance @ u) * np.outer(u, u)


def verdict_draw(kind: str, marks: np.ndarray, sigma: float, ref: int, truth: np.ndarray) -> dict:
    """One draw's statistics and location covariances (3, 3) mm^2 per verdict of :data:`VERDICTS`,
    its error (3,) mm, and its CPU seconds per verdict beyond the fit."""
    from hardpoints.likelihood import _verdict
    from hardpoints.likelihood._estimate import _default_near

    clock = time.process_time()
    problem, start_state, solution, ref_k = _internals(kind, marks, sigma, ref)
    near = _default_near(problem.motion, solution.state, ref_k)
    at = _verdict.information_at(problem, solution.state)
    location, C0, G, C_gg = _location(problem, at, ref_k, near)
    _, C_plain, _, C_gg_plain = _location(problem, at, ref_k, near, corrected=False)
    seconds = {"fit": time.process_time() - clock}
    out: dict = {"error": location - truth, "statistic": {}, "covariance": {}, "seconds": seconds}
    out["statistic"]["at the estimate"] = at.share
    out["covariance"]["at the estimate"] = C0 if at.share <= NOISE_SHARE_LIMIT else np.full((3, 3), np.nan)

    clock = time.process_time()
    start = _verdict.information_at(problem, start_state)
    _, C_start, _, _ = _location(problem, start, ref_k, near)
    seconds["at the start"] = time.process_time() - clock
    out["statistic"]["at the start"] = start.share
    out["covariance"]["at the start"] = (
        C_start if start.share <= NOISE_SHARE_LIMIT else np.full((3, 3), np.nan)
    )

    # The weakest axis: of the corrected covariance where it is regular, else of inv(S).
    regular = np.isfinite(C_gg).all()
    u, a, step, sigma_u = _verdict.weak_direction(C_gg if regular else C_gg_plain, G)
    clock = time.process_time()
    shares, sigmas = [at.share], [sigma_u if regular else np.inf]
    if regular:
        for t in SEGMENT:
            moved = _verdict.information_at(problem, _verdict.along(problem, at, t * step))
            _, C_t, _, _ = _location(problem, moved, ref_k, near)
            shares.append(moved.share)
            along_u = u @ C_t @ u
            sigmas.append(np.sqrt(along_u) if np.isfinite(along_u) and along_u > 0 else np.inf)
    seconds["segment +-2 sigma"] = time.process_time() - clock
    worst = max(shares) if regular else at.share
    out["statistic"]["segment +-2 sigma"] = worst
    out["covariance"]["segment +-2 sigma"] = (
        _with_sigma(C0, _axis(C0), max(sigmas)) if worst <= NOISE_SHARE_LIMIT else np.full((3, 3), np.nan)
    )

    clock = time.process_time()
    shares = [at.share]
    if regular:
        direction = _verdict.share_direction(at.S, at.excess)
        for t in SEGMENT:
            shares.append(_verdict.information_at(problem, _verdict.along(problem, at, t * direction)).share)
    seconds["segment, share axis"] = time.process_time() - clock
    worst = max(shares)
    out["statistic"]["segment, share axis"] = worst
    out["covariance"]["segment, share axis"] = C0 if worst <= NOISE_SHARE_LIMIT else np.full((3, 3), np.nan)
    clock = time.process_time()
    u_p, a_p, step_p, sigma_p = _verdict.weak_direction(C_gg_plain, G)
    sides = []
    for sign in (1.0, -1.0):
        offsets = sign * sigma_p * np.array((0.0,) + PROFILE)
        sides.append(list(_verdict.profile(problem, at, a_p, step_p, offsets, cox_reid=True)))
    seconds["profile"] = seconds["profile, Cox-Reid"] = time.process_time() - clock
    clock = time.process_time()
    cost0, log0 = sides[0][0].cost, sides[0][0].log_det
    ends: dict[str, list[float]] = {
        "profile, corrected": [],
        "profile, integrated S": [],
        "profile x (S-E)/S": [],
    }
    for points in sides:
        offsets = np.array([p.offset for p in points])
        informations = np.array(
            [_verdict._weak_information(problem, p.state, ref_k, near, u_p, "location", 1.0) for p in points]
        )
        data, total = (_verdict.integrated_rise(offsets, informations[:, k]) for k in (0, 1))
        ends["profile, corrected"].append(_verdict.interval_end(offsets, data))
        ends["profile, integrated S"].append(_verdict.interval_end(offsets, total))
        actual = np.array([p.cost - cost0 for p in points])
        scaled = actual * data / np.maximum(total, 1e-300)
        ends["profile x (S-E)/S"].append(_verdict.interval_end(offsets, scaled))
    for name, (upper, lower) in ends.items():
        half = 0.5 * (upper + lower) / Z_95
        out["statistic"][name] = half / sigma_p
        base = C0 if np.isfinite(C0).all() else C_plain
        out["covariance"][name] = _with_sigma(base, _axis(base), half)
    seconds["profile, corrected"] = seconds["profile"] + time.process_time() - clock
    seconds["profile x (S-E)/S"] = seconds["profile, corrected"]
    from hardpoints.likelihood import fit_joint

    clock = time.process_time()
    landed = fit_joint(kind, marks, sigma_mm=sigma, reference=ref, verdict="profile")
    seconds["fit_joint, profile"] = time.process_time() - clock - seconds["fit"]
    C_landed = landed.covariance.block("location")
    out["statistic"]["fit_joint, profile"] = (
        np.sqrt(np.linalg.eigvalsh(C_landed)[-1]) if landed.determined else np.inf
    )
    out["covariance"]["fit_joint, profile"] = C_landed
    for name, adjusted in (("profile", False), ("profile, Cox-Reid", True)):
        closes = []
        for points in sides:
            offsets = np.array([p.offset for p in points])
            rise = np.array([p.cost - cost0 + (p.log_det - log0 if adjusted else 0.0) for p in points])
            closes.append(_verdict.interval_end(offsets, rise))
        half = 0.5 * (closes[0] + closes[1]) / Z_95
        out["statistic"][name] = half / sigma_p
        base = C0 if np.isfinite(C0).all() else C_plain
        out["covariance"][name] = _with_sigma(base, _axis(base), half)
    return out


#: The share above which the segment verdict calls a joint not determined.
NOISE_SHARE_LIMIT = 0.7


def _axis(covariance: np.ndarray) -> np.ndarray:
    return np.linalg.eigh(covariance)[1][:, -1]


def verdict_draws(n_draws: int = VERDICT_DRAWS, seed: int = SEED, sweep: bool = False) -> dict:
    """:func:`verdict_draw` of the inner tie-rod joint over ``n_draws`` draws of :func:`paper_draws`'s
    protocol (``sweep``: of :func:`sweep_draws`'s): per verdict the statistics (D,), covariances
    (D, 3, 3), CPU seconds (D,); the errors (D, 3)."""
    rng = np.random.default_rng(seed)
    rows = []
    if sweep:
        from exudyn_corner import JOINTS, noisy, simulate_corner
        from exudyn_tracking import sweep_load_cases

        corner = simulate_corner(sweep_load_cases(SWEEP_POSITIONS))
        ref = corner.reference_index
        kind, names = JOINTS["tie_rod_inner"]
        index = [corner.parts.index(p) for p in names]
        truth = corner.truth["tie_rod_inner"].location[ref]
        for _ in range(n_draws):
            marks = noisy(corner.points, SWEEP_NOISE_MM, rng)[:, index]
            rows.append(verdict_draw(kind, marks, SWEEP_NOISE_MM, ref, truth))
    else:
        simulation = paper_simulation()
        points = simulation.measurement.points
        parts, truth, ref = _paper_marks(simulation, "tie_rod_inner")
        for _ in range(n_draws):
            noisy_points = points + rng.normal(0.0, NOISE_MM, points.shape)
            rows.append(verdict_draw(KINDS["tie_rod_inner"], noisy_points[:, parts], NOISE_MM, ref, truth))
    return {
        "error": np.array([r["error"] for r in rows]),
        "statistic": {v: np.array([r["statistic"][v] for r in rows]) for v in VERDICTS},
        "covariance": {v: np.array([r["covariance"][v] for r in rows]) for v in VERDICTS},
        "seconds": {k: np.array([r["seconds"][k] for r in rows]) for k in rows[0]["seconds"]},
    }


def _binomial_bounds(k: int, n: int) -> tuple[float, float]:
    """Clopper-Pearson 95% bounds of a rate seen ``k`` times in ``n``."""
    from scipy.stats import beta

    low = float(beta.ppf(0.025, k, n - k + 1)) if k > 0 else 0.0
    high = float(beta.ppf(0.975, k + 1, n - k)) if k < n else 1.0
    return low, high


def _verdict_rows(draws: dict, axis: np.ndarray, sigma_truth: float) -> list[str]:
    """One row per verdict of :data:`VERDICTS` (see :func:`verdict_table`)."""
    from scipy.stats import spearmanr

    n_draws = len(draws["error"])
    scaled = np.abs(draws["error"] @ axis) / sigma_truth
    lines = [
        f"{'verdict':<21} {'determined':>10} {'Spearman':>9} {'of sigma':>9} {'RMSE/sigma':>10} "
        f"{'inside':>7} {'95% bounds':>13} {'weak':>7} {'95% bounds':>13}",
    ]
    for name in VERDICTS:
        statistic = np.where(np.isfinite(draws["statistic"][name]), draws["statistic"][name], np.inf)
        rho = spearmanr(statistic, scaled)[0] if len(np.unique(statistic)) > 1 else float("nan")
        C = draws["covariance"][name]
        finite = np.isfinite(C).all(axis=(1, 2))
        largest = np.sqrt(np.linalg.eigvalsh(np.where(finite[:, None, None], C, np.eye(3)))[:, -1])
        rho_sigma = spearmanr(largest[finite], scaled[finite])[0] if finite.sum() > 2 else float("nan")
        determined, inside, weak, ratio = figures(draws["error"], C)
        n = int(round(determined * n_draws))
        k, k_weak = (int(round(inside * n)), int(round(weak * n))) if n else (0, 0)
        low, high = _binomial_bounds(k, n) if n else (float("nan"), float("nan"))
        low_w, high_w = _binomial_bounds(k_weak, n) if n else (float("nan"), float("nan"))
        lines.append(
            f"{name:<21} {100 * determined:9.1f}% {rho:9.2f} {rho_sigma:9.2f} {ratio:10.2f} "
            f"{100 * inside:6.1f}% {100 * low:5.1f}-{100 * high:5.1f}% {100 * weak:6.1f}% "
            f"{100 * low_w:5.1f}-{100 * high_w:5.1f}%"
        )
    return lines


def _seconds(draws: dict) -> str:
    """CPU seconds per fit of each verdict, its fit included (the machine's, not compared)."""
    fit = draws["seconds"]["fit"]
    return ", ".join(f"{name} {np.mean(fit + draws['seconds'].get(name, 0.0)):.3f}" for name in VERDICTS)


def verdict_table(n_draws: int = VERDICT_DRAWS, sweep: int = VERDICT_SWEEP_DRAWS, seed: int = SEED):
    """The verdicts of :data:`VERDICTS` side by side on the same draws (the paper's load cases; the
    tracking sweep's with ``sweep`` draws), as text, and their CPU seconds per fit (see
    ``docs/likelihood.md``): per verdict the share of the draws determined, Spearman's rank
    correlation of its statistic (the share; the profile's half-width over the uncorrected sigma;
    ``fit_joint``'s largest 1-sigma) and of the largest 1-sigma of the determined draws with
    ``|error|`` along the bound's weakest axis over the bound's sigma there; of the draws
    determined, the RMS error along their covariance's longest axis over its RMS 1-sigma, the share
    inside the 95% ellipsoid and within 1.96 sigma along that axis (``weak``), each with its
    Clopper-Pearson 95% bounds."""
    simulation = paper_simulation()
    values, vectors = np.linalg.eigh(paper_bound(simulation, "tie_rod_inner"))
    sigma_truth, axis = float(np.sqrt(values[-1])), vectors[:, -1]
    draws = verdict_draws(n_draws, seed)
    scaled = np.abs(draws["error"] @ axis) / sigma_truth
    lines = [
        f"the paper's 9 load cases (built-in mcpherson), {NOISE_MM} mm, tie_rod_inner, {n_draws} draws "
        f"(seed {seed}); the bound's 1-sigma at the truth along its weakest axis {sigma_truth:.2f} mm; "
        f"RMS error along it / that sigma {np.sqrt(np.mean(scaled**2)):.2f}",
        *_verdict_rows(draws, axis, sigma_truth),
    ]
    seconds = [f"paper: {_seconds(draws)}"]
    if sweep:
        from exudyn_corner import simulate_corner
        from exudyn_tracking import bound_at_truth, sweep_load_cases

        corner = simulate_corner(sweep_load_cases(SWEEP_POSITIONS))
        values, vectors = np.linalg.eigh(bound_at_truth(corner, "tie_rod_inner", SWEEP_NOISE_MM))
        sigma_truth, axis = float(np.sqrt(values[-1])), vectors[:, -1]
        draws = verdict_draws(sweep, seed, sweep=True)
        lines += [
            "",
            f"Exudyn corner, tracking sweep of {SWEEP_POSITIONS} positions, {SWEEP_NOISE_MM} mm, "
            f"tie_rod_inner, {sweep} draws (seed {seed}); the bound's 1-sigma at the truth along its "
            f"weakest axis {sigma_truth:.1f} mm",
            *_verdict_rows(draws, axis, sigma_truth),
        ]
        seconds.append(f"sweep: {_seconds(draws)}")
    return "\n".join(lines), "\n".join(seconds)


def verdict_seed_table(seeds: tuple[int, ...] = tuple(range(1, 13))) -> str:
    """``fit_joint`` of the rack joint with either verdict and either noise, on ``hardpoints simulate
    mcpherson --fz 1000,4000,7000 --rack=-40,0,40 --noise-mm 0.025 --seed S`` and on the README's C3D
    trial (``examples/c3d_trial.py``: 21 load cases at 0.05 mm, seed 1, every second one kept as
    ``--every 2`` keeps them): per fit whether it is determined, its largest 1-sigma (mm), and the
    error (mm) and the noise factor."""
    from hardpoints import io, sim
    from hardpoints.likelihood import fit_joint

    model = io.read_model("mcpherson")
    cases = [
        (f"seed {seed}", dict(fz=[1000, 4000, 7000], rack=[-40, 0, 40], noise_mm=NOISE_MM, seed=seed), 1)
        for seed in seeds
    ]
    c3d = dict(fz=np.linspace(1000.0, 7000.0, 7), rack=[-40.0, 0.0, 40.0], noise_mm=0.05, seed=1)
    cases.append(("c3d trial", c3d, 2))
    lines = [
        "fit_joint, tie_rod_inner: determined and largest 1-sigma (mm) by verdict and noise",
        f"{'case':<10} {'share, given':>14} {'share, est.':>14} {'profile, given':>15} "
        f"{'profile, est.':>14} {'error mm':>9} {'factor':>7}",
    ]
    for name, options, every in cases:
        simulation = sim.simulate(model, **options)
        m = simulation.measurement
        truth = next(j for j in simulation.truth.joints if j.name == "tie_rod_inner")
        ref = m.load_cases.index(m.reference)
        kept = np.union1d(np.arange(0, len(m.load_cases), every), [ref])
        marks = m.points[kept][:, [m.parts.index(p) for p in truth.parts]]
        reference = int(np.searchsorted(kept, ref))
        cells = []
        for verdict in ("share", "profile"):
            for noise in ("given", "estimated"):
                fit = fit_joint(
                    KINDS["tie_rod_inner"], marks, sigma_mm=options["noise_mm"], reference=reference,
                    noise=noise, verdict=verdict,
                )  # fmt: skip
                largest = (
                    np.sqrt(np.linalg.eigvalsh(fit.covariance.block("location"))[-1])
                    if fit.determined
                    else None
                )
                cells.append("no" if largest is None else f"yes {largest:5.1f}")
        error = float(np.linalg.norm(fit.params.location[0] - np.asarray(truth.location)))
        lines.append(
            f"{name:<10} {cells[0]:>14} {cells[1]:>14} {cells[2]:>15} {cells[3]:>14} {error:9.1f} "
            f"{fit.noise_factor:7.2f}"
        )
    return "\n".join(lines)


#: The rules of :func:`rules_table`: how the mechanism's profile along the rack joint's weakest
#: axis becomes a 95% interval (a rise of the cost against :data:`~._verdict.CHI2_1_95` on each
#: side, the interval's half-width the mean of its two ends unless said otherwise). ``scaled,
#: integrated`` is ``fit_mechanism``'s default before; ``calibrated`` the default
#: (:func:`~hardpoints.likelihood._verdict.calibrated_rise`, its ends' mean precision:
#: :func:`~hardpoints.likelihood._verdict.half_width_of_ends`).
RULES = (
    "scaled, integrated",
    "calibrated",
    "calibrated, mean of ends",
    "scaled at the estimate",
    "plain",
    "Cox-Reid",
    "Cox-Reid, scaled",
    "S - E integrated",
)


class _ProfileRecorder:
    """While entered, every profile of ``fit_mechanism``'s default verdict is walked to its last
    offset on both sides and recorded (per joint index: per side the offsets, costs, the
    information along the axis from ``S - excess`` and ``S``, the Cox-Reid ``log det`` of every
    other unknown's information; the axis ``u``, the verdict and the noise scale); the verdict
    returned is the default's, from the same points (its interval depends on none beyond where it
    closes)."""

    def __enter__(self):
        from hardpoints.likelihood import _mechanism, _verdict

        self._saved = (_mechanism.walk, _mechanism.profile_half_width, _mechanism._profile_verdict)
        self.records: dict[int, dict] = {}
        self._sides: list[dict] = []
        self._log_dets: list[float] = []
        walk, half_width, verdict = self._saved

        def recording_walk(start, equations_at, moved, blocks, a, step, offsets, max_iterations=30):
            complement = _verdict.complement_of(a)
            for state, equations, sums, converged in walk(
                start, equations_at, moved, blocks, a, step, offsets, max_iterations
            ):
                S = _verdict.blocked_information(equations, blocks)
                log_det = sum(float(np.sum(np.linalg.slogdet(equations(sl).H_ll)[1])) for sl in blocks)
                log_det += float(np.linalg.slogdet(complement.T @ S @ complement)[1])
                self._log_dets.append(log_det)
                yield state, equations, sums, converged

        def recording_half_width(side, sigma_plain, scale=1.0):
            self._sides = []
            for sign in (1.0, -1.0):
                offsets = sign * sigma_plain * np.array((0.0,) + _verdict.PROFILE_STEPS)
                self._log_dets = []
                points = list(side(offsets))
                self._sides.append(
                    {
                        "offsets": offsets,
                        "cost": np.array([p[0] for p in points]),
                        "information": np.array([p[1] for p in points]),
                        "log_det": np.array(self._log_dets),
                    }
                )
            stored = iter(self._sides)

            def replay(offsets):
                recorded = next(stored)
                return iter(zip(recorded["cost"], map(tuple, recorded["information"]), strict=True))

            return half_width(replay, sigma_plain, scale)

        def recording_verdict(model, state, layout, S, G, name, j, ref, near, scale, max_iterations=30):
            self._sides = []
            out = verdict(model, state, layout, S, G, name, j, ref, near, scale, max_iterations)
            self.records[j] = {"sides": self._sides, "u": out.axis, "verdict": out, "scale": scale}
            return out

        _mechanism.walk, _mechanism.profile_half_width = recording_walk, recording_half_width
        _mechanism._profile_verdict = recording_verdict
        return self

    def __exit__(self, *exc):
        from hardpoints.likelihood import _mechanism

        _mechanism.walk, _mechanism.profile_half_width, _mechanism._profile_verdict = self._saved
        return False


def rule_rises(side: dict) -> dict[str, np.ndarray]:
    """Per rule of :data:`RULES`, the rise (K,) of one recorded side of a profile."""
    from hardpoints.likelihood._verdict import calibrated_rise, integrated_rise

    offsets, information = side["offsets"], side["information"]
    rise = side["cost"] - side["cost"][0]
    data = integrated_rise(offsets, information[:, 0])
    total = integrated_rise(offsets, information[:, 1])
    share = data / np.maximum(total, 1e-300)
    adjusted = rise + side["log_det"] - side["log_det"][0]
    calibrated = calibrated_rise(rise, total - data)
    return {
        "scaled, integrated": rise * share,
        "calibrated": calibrated,
        "calibrated, mean of ends": calibrated,
        "scaled at the estimate": rise * information[0, 0] / max(information[0, 1], 1e-300),
        "plain": rise,
        "Cox-Reid": adjusted,
        "Cox-Reid, scaled": adjusted * share,
        "S - E integrated": data,
    }


def _rise_at(offsets: np.ndarray, rise: np.ndarray, t: float) -> float:
    """A side's rise at offset ``t`` (same sign as ``offsets``), interpolated in ``sqrt(rise)``
    (inf beyond the last offset)."""
    x, root = np.abs(offsets), np.sqrt(np.maximum(rise, 0.0))
    if abs(t) > x[-1]:
        return float("inf")
    return float(np.interp(abs(t), x, root) ** 2)


def _coverage_scene():
    """--coverage's scene (``validation/joints_together.py``): its noise-free marks (L, P, M, 3), the
    rack joint's true location, the joints, their ``near``, the parts and the reference."""
    import joints_together as jt

    from hardpoints.likelihood import IdealJoint

    scene = jt.paper_scene()
    exact = np.einsum("lpij,pmj->lpmi", scene.R, scene.marks) + scene.t[:, :, None]
    forest = jt.spanning_forest(scene)
    one = jt.true_state(scene, forest).case(scene.reference)
    k = [j.name for j in scene.joints].index("tie_rod_inner")
    truth = jt._reported(scene, forest, one, k)["location"]
    joints = [
        IdealJoint(j.name, j.kind, (scene.parts[j.parts[0]], scene.parts[j.parts[1]])) for j in scene.joints
    ]
    near = {j.name: scene.near(j) for j in scene.joints}
    return exact, truth, joints, near, list(scene.parts), scene.reference


def rule_draws(
    n_draws: int = TOGETHER_DRAWS, seed: int = SEED, noise_mm: float = NOISE_MM, coverage: bool = False
) -> list[dict]:
    """The rack joint's mechanism profile recorded (:class:`_ProfileRecorder`) over ``n_draws`` draws
    of :func:`together_draws`' protocol (the built-in model in the paper's load cases at
    ``noise_mm``, ``fit_mechanism`` with the noise given; ``coverage``: of :func:`coverage_table`'s),
    one row per draw (:func:`_rule_row`)."""
    from hardpoints.joints._motions import ML_TYPES
    from hardpoints.likelihood import IdealJoint, fit_mechanism

    if coverage:
        exact, truth, joints, near, parts, ref = _coverage_scene()

        def marks_of(rng):
            return exact + rng.normal(scale=noise_mm, size=exact.shape)
    else:
        simulation = paper_simulation()
        m = simulation.measurement
        ref = m.load_cases.index(m.reference)
        ideal = [spec for spec in simulation.mechanism.joints if spec.type in ML_TYPES]
        parts = sorted({p for spec in ideal for p in spec.parts})
        columns = [m.parts.index(p) for p in parts]
        joints = [IdealJoint(spec.name, spec.type, spec.parts) for spec in ideal]
        truth = np.asarray(next(j for j in simulation.truth.joints if j.name == "tie_rod_inner").location)
        near = None

        def marks_of(rng):
            return (m.points + rng.normal(0.0, noise_mm, m.points.shape))[:, columns]

    k = [j.name for j in joints].index("tie_rod_inner")
    rng = np.random.default_rng(seed)
    rows = []
    for _ in range(n_draws):
        marks = marks_of(rng)
        with _ProfileRecorder() as recorder:
            fit = fit_mechanism(
                marks, parts=parts, joints=joints, sigma_mm=noise_mm, reference=ref, near=near
            )
        joint = fit.joints["tie_rod_inner"]
        location, covariance = joint.params.location[0], joint.covariance.block("location")
        rows.append(_rule_row(recorder.records.get(k), location, truth, covariance))
    return rows


def exudyn_rule_draws(n_draws: int = 300, seed: int = 20270) -> list[dict]:
    """:func:`rule_draws` of the rack joint on ``validation/independent_engine.py``'s draws (Exudyn's
    corner in the paper's 9 load cases, 0.02 mm, ``identify`` with the noise estimated)."""
    import independent_engine as ie
    from exudyn_corner import (
        IDEAL_JOINTS,
        measurement_of,
        mechanism,
        noisy,
        paper_load_cases,
        simulate_corner,
    )

    import hardpoints as hp

    corner = simulate_corner(paper_load_cases())
    ref = corner.reference_index
    mech = mechanism(IDEAL_JOINTS)
    truth = corner.truth["tie_rod_inner"].location[ref]
    rng = np.random.default_rng(seed)
    rows = []
    for _ in range(n_draws):
        measurement = measurement_of(corner, noisy(corner.points, ie.NOISE_MM, rng))
        with _ProfileRecorder() as recorder:
            result = hp.identify(measurement, mech, estimator="maximum_likelihood")
        joint = next(j for j in result.joints if j.name == "tie_rod_inner")
        records = list(recorder.records.values())  # the rack joint is the only one profiled
        record = records[0] if len(records) == 1 else None
        rows.append(_rule_row(record, np.asarray(joint.location), truth, np.asarray(joint.covariance_mm2)))
    return rows


def _rule_row(record: dict | None, location: np.ndarray, truth: np.ndarray, covariance: np.ndarray) -> dict:
    """One draw: ``profiled``; the error along the profile's axis (mm); per rule of :data:`RULES` its
    half-width (mm, inf: not determined), its two ends and its rise at the truth (in units of the
    noise used). A draw not profiled (``record`` None: its share under the profile's screen) has
    for every rule the curvature's sigma along the longest axis of ``covariance`` (3, 3) mm^2."""
    from hardpoints.likelihood._verdict import CHI2_1_95, half_width_of_ends, interval_end

    row: dict
    if record is None or len(record["sides"]) != 2:
        if not np.isfinite(covariance).all():
            return {"profiled": False, "error": 0.0, "growth": np.nan, **{rule: np.inf for rule in RULES}}
        values, vectors = np.linalg.eigh(covariance)
        e, sigma = float((location - truth) @ vectors[:, -1]), float(np.sqrt(values[-1]))
        row = {"profiled": False, "error": e, "growth": np.nan}
        for rule in RULES:
            row[rule], row[rule + " ends"], row[rule + " at truth"] = (
                Z_95 * sigma,
                (Z_95 * sigma,) * 2,
                (e / sigma) ** 2,
            )
        return row
    e = float((location - truth) @ record["u"])
    sides, scale = record["sides"], record["scale"]
    row = {"profiled": True, "error": e}
    level = CHI2_1_95 * scale
    row["growth"] = max(side_growth(side, level) for side in sides)
    rises = [rule_rises(side) for side in sides]
    at = 0 if -e >= 0 else 1  # the side the truth is on
    for rule in RULES:
        ends = tuple(
            interval_end(side["offsets"], r[rule], level) for side, r in zip(sides, rises, strict=True)
        )
        row[rule + " ends"] = ends
        row[rule] = half_width_of_ends(*ends) if rule == "calibrated" else 0.5 * (ends[0] + ends[1])
        row[rule + " at truth"] = _rise_at(sides[at]["offsets"], rises[at][rule], -e) / scale
    return row


def rules_table(rows: list[dict], title: str) -> str:
    """Per rule of :data:`RULES`, on the draws of :func:`rule_draws`: the draws determined (the
    half-width over 1.96 at most :data:`MAX_SIGMA_MM`); of those, within 1.96 sigma along the axis
    (``weak``, with its Clopper-Pearson 95% bounds), the RMS error along it over the RMS sigma
    (``RMSE/sigma``, as :func:`together_table`'s) and the RMS of their ratio (``RMS e/sigma``, as
    :func:`coverage_table`'s), within the interval itself (``interval``: between its two ends,
    asymmetric); of every draw, the truth's rise below the 95% level (``truth in``) and its mean
    (1 for a chi-square(1))."""
    from hardpoints.likelihood._verdict import CHI2_1_95

    profiled = sum(r["profiled"] for r in rows)
    lines = [
        title,
        f"{profiled} of {len(rows)} draws profiled (the others' sigma the curvature's)",
        f"{'rule':<24} {'determined':>10} {'weak':>7} {'95% bounds':>13} {'RMSE/sigma':>10} "
        f"{'RMS e/sigma':>11} {'interval':>8} {'truth in':>8} {'mean rise':>9}",
    ]
    e = np.array([r["error"] for r in rows])
    for rule in RULES:
        sigma = np.array([r[rule] for r in rows]) / Z_95
        ends = np.array([r.get(rule + " ends", (np.inf, np.inf)) for r in rows])
        at_truth = np.array([r.get(rule + " at truth", np.inf) for r in rows])
        determined = np.isfinite(sigma) & (sigma <= MAX_SIGMA_MM)
        n = int(determined.sum())
        ed, sd = e[determined], sigma[determined]
        weak = int(np.sum(np.abs(ed) <= Z_95 * sd))
        low, high = _binomial_bounds(weak, n) if n else (float("nan"), float("nan"))
        ratio = float(np.sqrt(np.mean(ed**2) / np.mean(sd**2))) if n else float("nan")
        z = float(np.sqrt(np.mean((ed / sd) ** 2))) if n else float("nan")
        t = -ed
        inside = np.where(t >= 0, t <= ends[determined, 0], -t <= ends[determined, 1])
        finite = at_truth[np.isfinite(at_truth)]
        lines.append(
            f"{rule:<24} {100 * n / len(rows):9.1f}% {100 * weak / max(n, 1):6.1f}% "
            f"{100 * low:5.1f}-{100 * high:5.1f}% {ratio:10.2f} {z:11.2f} {100 * np.mean(inside):7.1f}% "
            f"{100 * np.mean(at_truth <= CHI2_1_95):7.1f}% {np.mean(finite):9.2f}"
        )
    return "\n".join(lines)


def rules_tables(n_draws: int = TOGETHER_DRAWS, seed: int = SEED, exudyn_draws: int = 300) -> str:
    """:func:`rules_table` of the three protocols side by side: ``n_draws`` of the paper's load
    cases at 0.025 mm (:func:`together_table`'s draws), :func:`coverage_table`'s 70 draws at 0.02 mm
    and ``exudyn_draws`` of ``validation/independent_engine.py``'s (0: none; none without Exudyn)."""
    tables = [
        rules_table(
            rule_draws(n_draws, seed),
            f"the paper's 9 load cases (built-in mcpherson), {NOISE_MM} mm, tie_rod_inner, {n_draws} draws "
            f"(seed {seed}), fit_mechanism",
        ),
        rules_table(
            rule_draws(70, 181, 0.02, coverage=True),
            "fit_mechanism, the paper's 9 load cases (70 draws at 0.02 mm, seed 181), tie_rod_inner",
        ),
    ]
    try:
        import exudyn  # noqa: F401
    except ImportError:
        exudyn_draws = 0
    if exudyn_draws:
        tables.append(
            rules_table(
                exudyn_rule_draws(exudyn_draws),
                f"Exudyn corner, the paper's 9 load cases, 0.02 mm, tie_rod_inner, {exudyn_draws} draws "
                "(seed 20270), identify (the noise estimated)",
            )
        )
    return "\n\n".join(tables)


def side_growth(side: dict, level: float) -> float:
    """A recorded side's growth (:class:`~hardpoints.likelihood._verdict.ProfileInterval`): the
    largest ratio of the information along the axis from ``S``, at its points up to the first whose
    calibrated rise reaches ``level`` (all of them when none does), to its value at the estimate."""
    from hardpoints.likelihood._verdict import calibrated_rise, integrated_rise

    offsets, information = side["offsets"][: len(side["cost"])], side["information"]
    excess = integrated_rise(offsets, information[:, 1]) - integrated_rise(offsets, information[:, 0])
    rise = calibrated_rise(side["cost"] - side["cost"][0], excess)
    reached = np.nonzero(np.sqrt(np.maximum(rise, 0.0)) >= np.sqrt(level))[0]
    k = int(reached[0]) if len(reached) else len(rise) - 1
    information = side["information"][: k + 1, 1]
    return float(np.max(information) / max(information[0], 1e-300))


def sweep_growth_draws(n_draws: int = GROWTH_SWEEP_DRAWS) -> list[dict]:
    """The rack joint's pairwise profile (``fit_joint``'s default verdict) on the tracking sweep
    (:data:`SWEEP_POSITIONS` positions at :data:`SWEEP_NOISE_MM`), draw ``k`` with the noise of
    ``default_rng(k)``, each side walked to its last offset and recorded; one :func:`_rule_row`
    per draw."""
    from exudyn_corner import JOINTS, simulate_corner
    from exudyn_tracking import sweep_load_cases

    from hardpoints.likelihood import _verdict, fit_joint

    corner = simulate_corner(sweep_load_cases(SWEEP_POSITIONS))
    ref = corner.reference_index
    kind, parts = JOINTS["tie_rod_inner"]
    index = [corner.parts.index(p) for p in parts]
    truth = corner.truth["tie_rod_inner"].location[ref]
    saved = _verdict.profile_half_width
    record: dict = {}

    def recording(side, sigma_plain, scale=1.0):
        record["sides"], record["scale"] = [], scale
        for sign in (1.0, -1.0):
            offsets = sign * sigma_plain * np.array((0.0,) + _verdict.PROFILE_STEPS)
            points = list(side(offsets))
            record["sides"].append(
                {
                    "offsets": offsets,
                    "cost": np.array([p[0] for p in points]),
                    "information": np.array([p[1] for p in points]),
                    "log_det": np.zeros(len(points)),  # no Cox-Reid term recorded: --growth uses none
                }
            )
        stored = iter(record["sides"])

        def replay(offsets):
            recorded = next(stored)
            return iter(zip(recorded["cost"], map(tuple, recorded["information"]), strict=True))

        return saved(replay, sigma_plain, scale)

    rows = []
    _verdict.profile_half_width = recording
    try:
        for k in range(n_draws):
            record.clear()
            points = corner.points + np.random.default_rng(k).normal(0.0, SWEEP_NOISE_MM, corner.points.shape)
            fit = fit_joint(kind, points[:, index], sigma_mm=SWEEP_NOISE_MM, reference=ref)
            covariance = fit.covariance.block("location")
            profiled = dict(record, u=fit.profile.axis) if record else None
            rows.append(_rule_row(profiled, fit.params.location[0], truth, covariance))
    finally:
        _verdict.profile_half_width = saved
    return rows


def growth_table(
    n_draws: int = TOGETHER_DRAWS, seed: int = SEED, exudyn_draws: int = 300, sweep: int = GROWTH_SWEEP_DRAWS
) -> str:
    """The profile's growth (``--growth``): per protocol, of the draws profiled, those whose
    calibrated interval closes on both sides (its rule alone, ``_verdict.PROFILE_GROWTH`` not
    applied), the percentiles of their growth (:func:`side_growth`, the larger side's), how many
    grow beyond ``PROFILE_GROWTH``, and of those at most and those beyond it, how many hold the
    truth within the interval's half-width along its axis. Protocols: :func:`rules_tables`' three
    (the mechanism's profile) and :func:`sweep_growth_draws` (the pairwise one)."""
    from hardpoints.likelihood._verdict import PROFILE_GROWTH

    protocols = [
        (f"paper's 9 load cases, {NOISE_MM} mm, fit_mechanism", lambda: rule_draws(n_draws, seed)),
        ("paper's 9 load cases, 0.02 mm, coverage scene", lambda: rule_draws(70, 181, 0.02, coverage=True)),
    ]
    try:
        import exudyn  # noqa: F401
    except ImportError:
        exudyn_draws = sweep = 0
    if exudyn_draws:
        protocols.append(
            ("Exudyn, paper's 9 load cases, 0.02 mm, identify", lambda: exudyn_rule_draws(exudyn_draws))
        )
    if sweep:
        protocols.append(
            (
                f"Exudyn sweep, {SWEEP_POSITIONS} positions, {SWEEP_NOISE_MM} mm, fit_joint",
                lambda: sweep_growth_draws(sweep),
            )
        )
    lines = [
        "the profile's growth: the largest ratio of the information along its axis (from S), up to "
        "where each side closes, to its value at the estimate; not determined above PROFILE_GROWTH = "
        f"{PROFILE_GROWTH:g}",
        f"{'protocol':<52} {'draws':>5} {'profiled':>8} {'closed':>6} {'50%':>6} {'90%':>6} {'99%':>6} "
        f"{'max':>6} {'above':>5} {'within, at most':>15} {'within, above':>13}",
    ]
    for title, draws in protocols:
        every = draws()
        rows = [r for r in every if r["profiled"]]
        closed = [r for r in rows if np.isfinite(r["calibrated"])]
        growth = np.array([r["growth"] for r in closed])
        within = np.array([abs(r["error"]) <= r["calibrated"] for r in closed], dtype=bool)
        above = growth > PROFILE_GROWTH
        q = np.percentile(growth, [50, 90, 99]) if len(growth) else np.full(3, np.nan)
        top = float(growth.max()) if len(growth) else float("nan")
        kept = f"{int(within[~above].sum())}/{int((~above).sum())}"
        dropped = f"{int(within[above].sum())}/{int(above.sum())}"
        lines.append(
            f"{title:<52} {len(every):5d} {len(rows):8d} {len(closed):6d} "
            f"{q[0]:6.2f} {q[1]:6.2f} {q[2]:6.2f} {top:6.2f} {int(above.sum()):5d} {kept:>15} {dropped:>13}"
        )
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n", 1)[0])
    parser.add_argument("--draws", type=int, default=DRAWS)
    parser.add_argument("--sweep-draws", type=int, default=SWEEP_DRAWS, help="0: no tracking sweep")
    parser.add_argument("--seed", type=int, default=SEED)
    parser.add_argument("--together", action="store_true", help="pairwise against together (--draws: 200)")
    parser.add_argument("--verdicts", action="store_true", help="the verdicts side by side (--draws: 150)")
    parser.add_argument(
        "--screen", action="store_true", help="the profile's screen against none (--draws: 30)"
    )
    parser.add_argument("--coverage", action="store_true", help="the together coverage test's draws")
    parser.add_argument(
        "--rules",
        action="store_true",
        help="the mechanism profile's interval by several rules (--draws: 200)",
    )
    parser.add_argument(
        "--growth",
        action="store_true",
        help="the profile's growth along its interval on four protocols (--draws: 200)",
    )
    args = parser.parse_args(argv)
    start = time.perf_counter()
    if args.growth:
        draws = TOGETHER_DRAWS if args.draws == DRAWS else args.draws
        print(growth_table(draws, args.seed))
        print(f"\n({time.perf_counter() - start:.0f} s)", file=sys.stderr)
        return
    if args.rules:
        draws = TOGETHER_DRAWS if args.draws == DRAWS else args.draws
        print(rules_tables(draws, args.seed))
        print(f"\n({time.perf_counter() - start:.0f} s)", file=sys.stderr)
        return
    if args.coverage:
        print(coverage_table())
        return
    if args.screen:
        print(screen_table(SCREEN_DRAWS if args.draws == DRAWS else args.draws, args.seed))
        print(f"\n({time.perf_counter() - start:.0f} s)", file=sys.stderr)
        return
    if args.verdicts:
        draws = VERDICT_DRAWS if args.draws == DRAWS else args.draws
        sweep = VERDICT_SWEEP_DRAWS if args.sweep_draws == SWEEP_DRAWS else args.sweep_draws
        print(verdict_seed_table())
        print()
        text, seconds = verdict_table(draws, sweep, args.seed)
        print(text)
        print(f"\nCPU seconds per fit: {seconds}", file=sys.stderr)
        print(f"\n({time.perf_counter() - start:.0f} s)", file=sys.stderr)
        return
    if args.together:
        draws = TOGETHER_DRAWS if args.draws == DRAWS else args.draws
        print(together_table(draws, args.seed))
        print(f"\n({time.perf_counter() - start:.0f} s)", file=sys.stderr)
        return
    print(seed_table())
    print()
    print(table(args.draws, args.sweep_draws, args.seed))
    print(f"\n({time.perf_counter() - start:.0f} s)", file=sys.stderr)


if __name__ == "__main__":
    main()
