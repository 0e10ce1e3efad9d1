"""Is a joint determined? The information and the likelihood along its weakest direction.

The noise share at the estimate (:func:`~._estimate._noise_share`) depends on where the estimate
went along the direction the data barely see: an estimate that wandered far along it shows more
information there. The functions here look at that direction around the estimate instead of at
the estimate alone (``validation/noise_excess.py --verdicts`` measures them side by side):

- :func:`information_at`: the reduced information, its noise-made excess and their share at any
  state (at the closed-form start, or along the weakest direction);
- :func:`along`: states moved along a direction of the global unknowns, each load case's own
  unknowns following (their conditional optimum to first order);
- :func:`profile`: the cost with every other unknown re-optimised, along a linear function of the
  global unknowns fixed at given values;
- :func:`profile_verdict`: ``fit_joint(verdict="profile")``'s verdict, from that profile along the
  location's weakest axis, its rise calibrated by the noise-made excess along the way
  (:func:`calibrated_rise`).

The constrained solves (:func:`walk`, :func:`constrained_solve`: Levenberg-Marquardt on the
blocked step of :func:`~._solver.blocked_step`, its global step held orthogonal to the constraint)
and the interval (:func:`profile_half_width`) take any likelihood with global and per-load-case
unknowns: the pairwise model's here, the mechanism's in :func:`~._mechanism._profile_verdicts`.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass
from typing import TypeVar

import numpy as np

from ._model import Problem, State, in_part_frames, retract
from ._solver import (
    BlockSums,
    NormalEquations,
    block_equations,
    block_sums,
    blocked_information,
    blocked_step,
    case_blocks,
    eliminated,
    evaluate,
    noise_information,
    reduced_information,
)

__all__ = [
    "PROFILE_FLOOR",
    "PROFILE_STEPS",
    "CHI2_1_95",
    "Information",
    "Verdict",
    "ProfilePoint",
    "information_at",
    "along",
    "share_direction",
    "weak_direction",
    "profile",
    "walk",
    "constrained_solve",
    "complement_of",
    "profile_half_width",
    "start_once",
    "ProfileInterval",
    "PROFILE_GROWTH",
    "calibrated_rise",
    "half_width_of_ends",
    "set_variance",
    "integrated_rise",
    "interval_end",
    "profile_verdict",
]

#: Below this noise share at the estimate the noise makes too little of the information to move
#: the verdict: the joint is judged on its curvature (``S - excess``) alone, without a profile.
PROFILE_FLOOR = 0.05

#: The profile's offsets along the weakest axis, each side, in the uncorrected 1-sigma there
#: (``inv(S)``): the 95% interval must close within the last.
PROFILE_STEPS = (1.0, 2.0, 3.0, 5.0, 8.0)

#: The most the information along the weakest axis (from ``S``) may grow, at the profile's points up
#: to where each side closes, over its value at the estimate, for the interval to be taken: beyond,
#: the likelihood along the axis is far from quadratic across its own interval and the calibration
#: of its rise (:func:`calibrated_rise`, an expansion about the truth) does not hold. On the paper's
#: load cases the growth is at most 2.8 over 177 determined draws; on the tracking sweep, where
#: the bound at the truth is 259 mm, the draws whose calibrated interval closes grow 26-27 fold
#: (``validation/noise_excess.py --growth``).
PROFILE_GROWTH = 4.0

#: chi-square(1) 95% quantile: the rise of the cost (``-2 log`` likelihood) at a 95% interval's end.
CHI2_1_95 = 3.841458820694124

#: A constrained solve of the profile stops when the next step would lower the cost by at most
#: this (in units of the noise's variance: a chi-square).
PROFILE_DECREASE = 1e-6

#: The normal's two-sided 95% quantile.
_Z_95 = 1.959963984540054

#: A likelihood's state: the pairwise model's (:class:`~._model.State`) or the mechanism's.
StateT = TypeVar("StateT")


@dataclass(frozen=True, eq=False)
class Information:
    """The reduced information at one state and its noise-made excess.

    Attributes
    ----------
    state : State
        In the part frames.
    normal : NormalEquations
    bases : tuple of ndarray
    S : ndarray, shape (n_g, n_g)
        :func:`~._solver.reduced_information`.
    X : ndarray, shape (L, n_l, n_g)
    excess : ndarray, shape (n_g, n_g)
        :func:`~._solver.noise_information`, times ``scale``.
    share : float
        The noise share of ``excess`` against ``S`` (NaN when ``S`` is singular).
    """

    state: State
    normal: NormalEquations
    bases: tuple[np.ndarray, np.ndarray]
    S: np.ndarray
    X: np.ndarray
    excess: np.ndarray
    share: float


def information_at(problem: Problem, state: State, scale: float = 1.0) -> Information:
    """:class:`Information` at ``state`` (re-expressed in its part frames); ``scale``: the noise's
    variance over the given one's (the excess scales with it)."""
    from ._estimate import _noise_share

    state = in_part_frames(state)
    neq, bases = evaluate(problem, state)
    S, X = reduced_information(neq)
    excess = scale * noise_information(problem, state, bases, neq, S)
    return Information(state, neq, bases, S, X, excess, _noise_share(S, excess))


def along(problem: Problem, at: Information, step: np.ndarray) -> State:
    """The state moved by ``step`` (n_g,) of the global unknowns, each load case's unknowns by
    ``-X_l step`` (where they are best for the moved global ones, to first order)."""
    dx = -(at.X @ step)
    return retract(problem.motion, at.state, at.bases, step, dx)


def share_direction(S: np.ndarray, excess: np.ndarray) -> np.ndarray:
    """One sigma of ``inv(S - excess)`` along the direction whose information the noise makes the
    largest share of (the generalised eigenvector of the noise share, :func:`~._estimate._noise_share`),
    shape (n_g,); ``S - excess`` must be positive definite."""
    d = np.sqrt(np.maximum(np.diag(S), 1e-300))
    L = np.linalg.cholesky(S / np.outer(d, d))
    W = np.linalg.solve(L, np.linalg.solve(L, excess / np.outer(d, d)).T)
    values, vectors = np.linalg.eigh(0.5 * (W + W.T))
    v = np.linalg.solve(L.T, vectors[:, -1]) / d  # v^T S v = 1
    return v / np.sqrt(1.0 - values[-1])


def weak_direction(
    covariance: np.ndarray, gradient: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """The weakest axis of a reported 3-vector and the step of the global unknowns along it.

    Parameters
    ----------
    covariance : ndarray, shape (n_g, n_g)
        Of the global unknowns (in units of the noise the step is for).
    gradient : ndarray, shape (3, n_g)
        The vector's Jacobian with respect to them.

    Returns
    -------
    u : ndarray, shape (3,)
        The vector's longest 1-sigma axis.
    a : ndarray, shape (n_g,)
        ``gradient^T u``: the vector along ``u`` is ``a . g`` to first order.
    step : ndarray, shape (n_g,)
        ``C a / sigma``: one sigma along ``u``, the other unknowns at their conditional mean.
    sigma : float
        ``sqrt(a^T C a)``, the 1-sigma along ``u`` (mm).
    """
    values, vectors = np.linalg.eigh(gradient @ covariance @ gradient.T)
    u = vectors[:, -1]
    a = gradient.T @ u
    sigma = float(np.sqrt(max(a @ covariance @ a, 0.0)))
    return u, a, covariance @ a / sigma, sigma


@dataclass(frozen=True, eq=False)
class ProfilePoint:
    """The cost with ``a . (g - g_hat)`` fixed and every other unknown re-optimised.

    Attributes
    ----------
    offset : float
        ``a . (g - g_hat)`` (mm along the weak axis).
    cost : float
    log_det : float
        ``log det`` of the information of every other unknown (the per-load-case blocks and the
        reduced information restricted to ``a``'s complement): the Cox-Reid adjustment's.
    converged : bool
    state : State
        Where the solve stopped (in the chart of the profile's start, not in the part frames).
    """

    offset: float
    cost: float
    log_det: float
    converged: bool
    state: State


def profile(
    problem: Problem,
    at: Information,
    a: np.ndarray,
    step: np.ndarray,
    offsets: np.ndarray,
    max_iterations: int = 30,
    cox_reid: bool = False,
) -> Iterator[ProfilePoint]:
    """The profile of the cost along ``a . g``, at each of ``offsets`` (mm, each list in order of
    growing ``|offset|``, one sign: every solve starts where the last one stopped), one point at a
    time (the verdict stops where its interval closes); ``cox_reid``: with each point's ``log_det``
    (NaN otherwise: the verdict reads none; ``validation/noise_excess.py`` compares the adjusted
    profile).

    The global unknowns keep the chart of ``at`` (its bases, no re-expression in the part frames),
    so that ``a . dg = 0`` holds the constrained value through the iterations (to first order in
    the rotations of the joint frames). Each solve starts at ``along(step * offset / (a . step))``
    and takes Levenberg-Marquardt steps in the complement of ``a`` (:func:`walk`).
    """
    blocks = case_blocks(problem.n_cases)
    complement = complement_of(a)
    walked = walk(
        at.state,
        lambda state: block_equations(problem, state, at.bases),
        lambda state, dg, dx: retract(problem.motion, state, at.bases, dg, dx),
        blocks,
        a,
        step,
        offsets,
        max_iterations,
    )
    for offset, (state, equations, sums, converged) in zip(offsets, walked, strict=True):
        log_det = float("nan")
        if cox_reid:
            S = blocked_information(equations, blocks)
            log_det = sum(float(np.sum(np.linalg.slogdet(equations(sl).H_ll)[1])) for sl in blocks)
            log_det += float(np.linalg.slogdet(complement.T @ S @ complement)[1])
        yield ProfilePoint(float(offset), sums.cost, log_det, converged, state)


def complement_of(a: np.ndarray) -> np.ndarray:
    """An orthonormal basis (n, n - 1) of the directions orthogonal to ``a`` (n,)."""
    return np.linalg.svd(a[None, :], full_matrices=True)[2][1:].T


def walk(
    start: StateT,
    equations_at: Callable[[StateT], Callable[[slice], NormalEquations]],
    moved: Callable[[StateT, np.ndarray, np.ndarray], StateT],
    blocks: list[slice],
    a: np.ndarray,
    step: np.ndarray,
    offsets: np.ndarray,
    max_iterations: int = 30,
) -> Iterator[tuple[StateT, Callable[[slice], NormalEquations], BlockSums, bool]]:
    """The constrained optima along ``a . g`` at each of ``offsets`` (growing in ``|offset|``, one
    sign), one at a time, of any likelihood whose unknowns are global ``g`` and per load case (the pairwise
    model's, the mechanism's): each solve (:func:`constrained_solve`) starts where the last one
    stopped, moved by ``step * (offset - done) / (a . step)`` of the global unknowns and each load
    case's ``-X_l`` times that (its conditional optimum, to first order, ``X_l = H_ll^-1 H_lg`` at
    the state it moves from).

    Parameters
    ----------
    start
        The state at offset 0 (the estimate).
    equations_at : callable
        ``equations_at(state)(sl)``: the normal equations of the load cases ``sl`` at ``state``.
    moved : callable
        ``moved(state, dg, dx)``: the state moved by ``dg`` (n_g,) and ``dx`` (L, n_l), in one chart.
    blocks : list of slice
        The blocks of load cases (:func:`~._solver.case_blocks`).
    a : ndarray, shape (n_g,)
    step : ndarray, shape (n_g,)
        The global unknowns' move along ``a`` (``a . step`` the offset it makes).
    offsets : ndarray, shape (K,)
    max_iterations : int

    Yields
    ------
    (state, equations, sums, converged)
        Per offset, where its solve stopped, the normal equations there (``equations(sl)``), their
        :class:`~._solver.BlockSums`, and whether it converged.
    """
    sigma = float(a @ step)
    complement = complement_of(a)
    state, equations, done = start, equations_at(start), 0.0
    for offset in offsets:
        dg = step * (offset - done) / sigma
        dx = np.concatenate([-(eliminated(equations(sl).H_ll, equations(sl).H_lg)[0] @ dg) for sl in blocks])
        state, done = moved(state, dg, dx), offset
        state, equations, sums, converged = constrained_solve(
            state, equations_at, moved, blocks, complement, max_iterations
        )
        yield state, equations, sums, converged


def constrained_solve(
    state: StateT,
    equations_at: Callable[[StateT], Callable[[slice], NormalEquations]],
    moved: Callable[[StateT, np.ndarray, np.ndarray], StateT],
    blocks: list[slice],
    complement: np.ndarray,
    max_iterations: int,
) -> tuple[StateT, Callable[[slice], NormalEquations], BlockSums, bool]:
    """Levenberg-Marquardt with the global step in the span of ``complement`` (n_g, n_g - 1)
    (:func:`~._solver.blocked_step`, block by block of load cases), until the next step would lower
    the cost by at most :data:`PROFILE_DECREASE` (converged), or after ``max_iterations``, or when
    the damping exceeds 1e12; ``equations_at`` and ``moved`` as :func:`walk` takes them. Returns
    the state, its normal equations, their sums and whether it converged."""
    equations = equations_at(state)
    sums = block_sums(equations, blocks)
    lam = 1e-6
    for _ in range(max_iterations):
        try:
            dg, dx, predicted = blocked_step(equations, blocks, sums, lam, complement)
            finite = bool(np.isfinite(dg).all() and np.isfinite(dx).all())
        except np.linalg.LinAlgError:
            finite = False
        if finite:
            if predicted <= PROFILE_DECREASE:
                return state, equations, sums, True
            trial = moved(state, dg, dx)
            trial_equations = equations_at(trial)
            trial_sums = block_sums(trial_equations, blocks)
            if trial_sums.cost <= sums.cost:
                state, equations, sums, lam = trial, trial_equations, trial_sums, max(lam / 10.0, 1e-15)
                continue
        lam *= 10.0
        if lam > 1e12:
            break
    return state, equations, sums, False


def integrated_rise(offsets: np.ndarray, information: np.ndarray) -> np.ndarray:
    """The rise of a cost whose curvature along a line is ``2 i(x)``: ``int_0^d 2 (d - x) i(x) dx``
    at each of ``offsets`` (K,) (from 0, growing in ``|offset|``), ``i`` (K,) linear between them
    (exact for that)."""
    x = np.abs(offsets)
    h = np.diff(x)
    i0, i1 = information[:-1], information[1:]
    slope = np.concatenate([[0.0], np.cumsum(0.5 * h * (i0 + i1))])  # int_0^x i
    # over [x_k, x_k+1]: 2 h int_0^x_k i, plus int 2 (x_k+1 - x) i(x) dx = 2 h^2 (i0 / 3 + i1 / 6)
    steps = 2.0 * h * slope[:-1] + 2.0 * h**2 * (i0 / 3.0 + i1 / 6.0)
    return np.concatenate([[0.0], np.cumsum(steps)])


def interval_end(offsets: np.ndarray, rise: np.ndarray, level: float = CHI2_1_95) -> float:
    """Where a rise (K,) at ``offsets`` (K,, from 0, growing in ``|offset|``) first reaches
    ``level``, interpolated in ``sqrt(rise)`` (linear for a quadratic rise): the distance from 0;
    inf when it does not within the offsets."""
    root = np.sqrt(np.maximum(rise, 0.0))
    target = np.sqrt(level)
    above = np.nonzero(root >= target)[0]
    if len(above) == 0:
        return float("inf")
    k = int(above[0])
    if k == 0:
        return 0.0
    x0, x1, r0 = abs(offsets[k - 1]), abs(offsets[k]), root[k - 1]
    return float(x0 + (target - r0) * (x1 - x0) / max(root[k] - r0, 1e-300))


@dataclass(frozen=True, eq=False)
class Verdict:
    """Whether the data determine a joint along its weakest axis, and its 1-sigma there.

    Attributes
    ----------
    determined : bool
    sigma : float
        The 1-sigma along ``axis`` of the vector ``name`` (mm, or rad for an axis): the corrected
        profile's 95% interval over 1.96 (NaN when not determined; the curvature's, ``S -
        excess``, when the share is below :data:`PROFILE_FLOOR`).
    axis : ndarray, shape (3,)
        The vector's longest 1-sigma axis (reporting frame).
    name : str
        ``location``, or ``axis`` for a type without one.
    information : ndarray, shape (n_g, n_g)
        The information whose inverse the covariances use: ``S - excess`` (``S`` where that is
        not positive definite) with the variance of the vector along ``axis`` set to ``sigma^2``
        (the other directions keep their curvature); NaN when not determined.
    profiled : bool
        Whether the profile was computed (the noise share above :data:`PROFILE_FLOOR`); else the
        verdict is the curvature's.
    growth : float
        With ``profiled``: the largest ratio of the information along ``axis`` (from ``S``) at the
        profile's points to its value at the estimate (:class:`ProfileInterval`); above
        :data:`PROFILE_GROWTH` the joint is not determined, its interval closed or not. NaN when
        not profiled.
    """

    determined: bool
    sigma: float
    axis: np.ndarray
    name: str
    information: np.ndarray
    profiled: bool = False
    growth: float = float("nan")


def _positive_inverse(M: np.ndarray) -> np.ndarray | None:
    """``M^-1`` of a symmetric positive definite ``M`` (scaled to a unit diagonal), else None."""
    d = np.sqrt(np.maximum(np.diag(M), 1e-300))
    with np.errstate(over="ignore", invalid="ignore"):  # an unseen direction: not finite, None below
        scaled = 0.5 * (M + M.T) / np.outer(d, d)
    if not np.all(np.isfinite(scaled)):
        return None
    values = np.linalg.eigvalsh(scaled)
    if values[0] <= 1e-12 * max(values[-1], 1e-300):
        return None
    return np.linalg.inv(scaled) / np.outer(d, d)


def _weak_gradient(
    problem: Problem,
    info: Information,
    reference: int,
    near: np.ndarray,
    reported: tuple[tuple[str, ...], np.ndarray] | None = None,
):
    """The name of the vector whose weakest axis is profiled and its Jacobian (3, n_g) with
    respect to the global unknowns at ``info``; ``reported``: the reporting frame's names and
    Jacobian there (:func:`~._estimate.report_jacobians`' second), when already computed."""
    from ._estimate import report_jacobians

    names, G = (
        report_jacobians(problem, info.state, info.bases, reference, near)[1]
        if reported is None
        else reported
    )
    name = "location" if "location" in names else "axis"
    i = names.index(name)
    return name, G[3 * i : 3 * i + 3, : len(info.S)]


def _weak_information(
    problem: Problem, state: State, reference: int, near: np.ndarray, u: np.ndarray, name: str, scale: float
) -> tuple[float, float]:
    """The information (1/mm^2 in the given noise's units) about the vector ``name`` along ``u``
    at ``state``, every other unknown free, from ``S - excess`` and from ``S`` (0 where the
    matrix is not positive definite): :func:`information_at`'s ``S`` and ``excess`` (without
    its noise share), the vector's Jacobian along the global unknowns alone."""
    from ._estimate import report_jacobians

    state = in_part_frames(state)
    neq, bases = evaluate(problem, state)
    S = reduced_information(neq)[0]
    excess = scale * noise_information(problem, state, bases, neq, S)
    _, (names, G) = report_jacobians(problem, state, bases, reference, near, global_only=True)
    i = names.index(name)
    a = G[3 * i : 3 * i + 3].T @ u
    out = []
    for M in (S - excess, S):
        C = _positive_inverse(M)
        out.append(0.0 if C is None else 1.0 / max(float(a @ C @ a), 1e-300))
    return out[0], out[1]


def profile_verdict(
    problem: Problem,
    at: Information,
    reference: int,
    near: np.ndarray,
    scale: float = 1.0,
    reported: tuple[tuple[str, ...], np.ndarray] | None = None,
) -> Verdict:
    """Is the joint determined along its weakest axis, wherever the estimate went along it?

    The noise share at the estimate (``at.share``) depends on how far the estimate wandered along
    the direction the data barely see: an estimate far along it shows more information there, is
    called determined and its sigma is too small (``validation/noise_excess.py --verdicts``). The
    verdict here is the likelihood's along that direction instead:

    1. the weakest axis ``u`` of the reported location (of the axis, for a type without one) under
       ``inv(S)``, and its 1-sigma ``s``;
    2. the profile of the cost along it (:func:`profile`: every other unknown re-optimised), at
       ``s`` times :data:`PROFILE_STEPS` on each side;
    3. each rise ``r`` calibrated by the noise-made excess along the profile's path
       (:func:`calibrated_rise`): ``r^2 / (r + R_E)``, ``R_E = R_S - R_{S - excess}``, with ``R_M``
       the rise that the information ``M`` along ``u`` at the profile's points, every other
       unknown free, integrates to (:func:`integrated_rise`; 0 where ``S - excess`` is not
       positive definite);
    4. determined when the calibrated rise reaches :data:`CHI2_1_95` (times ``scale``) on both
       sides within the offsets, the information along ``u`` from ``S`` growing on the way to at
       most :data:`PROFILE_GROWTH` times its value at the estimate; ``sigma`` is the half-width of
       the two ends' mean precision (:func:`half_width_of_ends`) over 1.96.

    Below a share of :data:`PROFILE_FLOOR` the curvature decides (``S - excess`` regular), as
    without a profile.

    Parameters
    ----------
    at : Information
        At the estimate.
    reference : int
        The reference load case's index among the kept ones.
    near : ndarray, shape (3,), mm
        As for :func:`~._estimate.fit_joint`.
    scale : float
        The covariances' noise variance over the given one's (``at.excess`` already scaled).
    reported : (tuple of str, ndarray (3 q, n_g + n_l)), optional
        The reporting frame's names and Jacobian at the estimate
        (:func:`~._estimate.report_jacobians`' second), when already computed.
    """
    name, G = _weak_gradient(problem, at, reference, near, reported)
    nan = np.full_like(at.S, np.nan)
    plain = _positive_inverse(at.S)
    corrected = _positive_inverse(at.S - at.excess)
    if plain is None:
        return Verdict(False, float("nan"), np.full(3, np.nan), name, nan)
    u, a, step, sigma_plain = weak_direction(plain, G)
    if at.share <= PROFILE_FLOOR:
        if corrected is None:
            return Verdict(False, float("nan"), u, name, nan)
        sigma = float(np.sqrt(scale * (a @ corrected @ a)))
        return Verdict(True, sigma, u, name, 0.5 * (at.S - at.excess + (at.S - at.excess).T))

    def point(walked: ProfilePoint) -> tuple[float, tuple[float, float]]:
        return walked.cost, _weak_information(problem, walked.state, reference, near, u, name, scale)

    points = start_once(point)

    def side(offsets: np.ndarray) -> Iterator[tuple[float, tuple[float, float]]]:
        return points(profile(problem, at, a, step, offsets))

    interval = profile_half_width(side, sigma_plain, scale)
    if not interval.closed:
        return Verdict(False, float("nan"), u, name, nan, profiled=True, growth=interval.growth)
    sigma = interval.half_width / _Z_95
    information = set_variance(plain if corrected is None else corrected, a, sigma, scale)
    return Verdict(True, float(sigma), u, name, information, profiled=True, growth=interval.growth)


ItemT = TypeVar("ItemT")
PointT = TypeVar("PointT")


def start_once(evaluate: Callable[[ItemT], PointT]) -> Callable[[Iterable[ItemT]], Iterator[PointT]]:
    """``points(walked)``: ``evaluate`` of each item a side of a profile walks, one at a time, the
    first (offset 0, where both sides start: the estimate) evaluated once for both sides
    (:func:`profile_half_width` reads a side's points up to where it closes)."""
    first: list[PointT] = []

    def points(walked: Iterable[ItemT]) -> Iterator[PointT]:
        for k, item in enumerate(walked):
            if k == 0 and first:
                yield first[0]
                continue
            point = evaluate(item)
            if k == 0:
                first.append(point)
            yield point

    return points


def calibrated_rise(rise: np.ndarray, excess: np.ndarray) -> np.ndarray:
    """A profile's rise (K,) calibrated by the rise ``excess`` (K,) that the noise-made excess
    along its path integrates to (``R_S - R_{S - excess}``, :func:`integrated_rise`): ``rise^2 /
    (rise + excess)`` (a negative rise, a solve stopped short, counts as none; so does a negative
    excess).

    In the functional errors-in-variables model (per-load-case unknowns seen through noise: a
    Neyman-Scott problem) the profile's curvature ``i_P`` is the information at the truth (the
    noise the fitted per-load-case unknowns take moves with them along the profile) and the
    estimate's variance is ``(1 + i_E / i_P) / i_P`` (Fuller 1987, section 1.3; ``i_E`` the
    noise-made excess, the term of order ``sigma^4``): over an offset ``d`` the rise ``i_P d^2``
    becomes ``i_P^2 d^2 / (i_P + i_E)``, a Bartlett-type rescaling (the rise over its expectation
    at the truth, ``1 + excess / rise``). Scaling the rise by the data share ``R_{S - excess} /
    R_S`` is the same where the profile's curvature is ``S - excess``'s, and more conservative
    where the realised profile already rises below ``S``'s (``validation/noise_excess.py
    --rules``).

    Parameters
    ----------
    rise : ndarray, shape (K,)
        The profile's rise of the cost (``-2 log`` likelihood, in units of the noise used).
    excess : ndarray, shape (K,)
        ``R_S - R_{S - excess}`` at the same offsets, same units.

    Returns
    -------
    ndarray, shape (K,)
    """
    rise = np.maximum(rise, 0.0)
    return rise**2 / np.maximum(rise + np.maximum(excess, 0.0), 1e-300)


def half_width_of_ends(upper: float, lower: float) -> float:
    """The half-width (mm) of a symmetric interval of the mean precision of two ends (mm, the
    distances from the estimate to each): ``1 / h^2 = (1 / upper^2 + 1 / lower^2) / 2``, the mean
    of the two sides' curvatures; inf when either end is."""
    if not (np.isfinite(upper) and np.isfinite(lower)):
        return float("inf")
    return float(np.sqrt(2.0) * upper * lower / max(np.hypot(upper, lower), 1e-300))


@dataclass(frozen=True)
class ProfileInterval:
    """A calibrated profile's 95% interval along its axis (:func:`profile_half_width`).

    Attributes
    ----------
    half_width : float
        The half-width (mm, or rad) of the two ends' mean precision (:func:`half_width_of_ends`);
        inf when a side does not close within :data:`PROFILE_STEPS` (or its walk stopped, the
        information having grown beyond :data:`PROFILE_GROWTH`).
    growth : float
        The largest ratio of the information along the axis from ``S``, at the points walked on
        either side, to its value at the estimate.
    """

    half_width: float
    growth: float

    @property
    def closed(self) -> bool:
        """Whether the interval is taken: both sides closed, the growth at most
        :data:`PROFILE_GROWTH`."""
        return bool(np.isfinite(self.half_width) and self.growth <= PROFILE_GROWTH)


def profile_half_width(
    side: Callable[[np.ndarray], Iterator[tuple[float, tuple[float, float]]]],
    sigma_plain: float,
    scale: float = 1.0,
) -> ProfileInterval:
    """The 95% interval of a profile whose rise is calibrated by the noise-made excess along its
    path (:func:`profile_verdict`'s steps 2 to 4): each side's end where :func:`calibrated_rise`
    reaches the level, the half-width of their mean precision (:func:`half_width_of_ends`); inf
    when either side does not close within :data:`PROFILE_STEPS`.

    The calibration is an expansion about the truth, in which the information along the axis is
    about the same over the interval. Where it grows on the way by more than
    :data:`PROFILE_GROWTH` times its value at the estimate, the estimate sits in a valley of the
    information that the truth is not in (on the tracking sweep of
    ``validation/exudyn_tracking.py`` it grows 26-27 fold toward the truth within the intervals
    that close, the truth 2.8 to 3.5 of their sigmas from the estimate): the side's walk stops
    there and the interval is not taken (:attr:`ProfileInterval.closed`).

    Parameters
    ----------
    side : callable
        ``side(offsets)`` of the offsets (K,) of one side (from 0, growing in ``|offset|``): per
        offset, one at a time, the cost there and the information (1/mm^2) along the axis from
        ``S - excess`` and from ``S``, every other unknown free. Read only up to the offset where
        the calibrated rise reaches the level (the interval's end depends on none beyond: the
        calibrated rise grows with the rise), or where the information from ``S`` has grown
        beyond :data:`PROFILE_GROWTH`.
    sigma_plain : float
        The uncorrected 1-sigma along the axis (mm): the unit of :data:`PROFILE_STEPS`.
    scale : float
        The noise's variance over the given one's.
    """
    level = CHI2_1_95 * scale
    ends = []
    growth = 0.0
    for sign in (1.0, -1.0):
        offsets = sign * sigma_plain * np.array((0.0,) + PROFILE_STEPS)
        costs: list[float] = []
        informations: list[tuple[float, float]] = []
        end = float("inf")
        for cost, information in side(offsets):
            costs.append(cost)
            informations.append(information)
            values = np.array(informations)
            growth = max(growth, float(values[-1, 1] / max(values[0, 1], 1e-300)))
            if growth > PROFILE_GROWTH:
                return ProfileInterval(float("inf"), growth)
            walked = offsets[: len(costs)]
            data = integrated_rise(walked, values[:, 0])
            total = integrated_rise(walked, values[:, 1])
            rise = calibrated_rise(np.array(costs) - costs[0], total - data)
            if np.sqrt(max(rise[-1], 0.0)) >= np.sqrt(level):
                end = interval_end(walked, rise, level)
                break
        if not np.isfinite(end):
            return ProfileInterval(float("inf"), growth)  # open on one side: not determined
        ends.append(end)
    return ProfileInterval(half_width_of_ends(*ends), growth)


def set_variance(C: np.ndarray, a: np.ndarray, sigma: float, scale: float = 1.0) -> np.ndarray:
    """The information (n, n) whose inverse is the covariance ``C`` (n, n) with the variance of
    ``a . g`` set to ``sigma^2 / scale`` (a rank-one change along ``C a``: the other directions'
    conditional variances kept)."""
    spread = C @ a
    variance = float(a @ spread)
    changed = C + (sigma**2 / scale - variance) * np.outer(spread, spread) / variance**2
    return np.linalg.inv(0.5 * (changed + changed.T))
