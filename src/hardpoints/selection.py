"""The joint type from the data: each candidate fitted by maximum likelihood, the simplest one kept
that the data do not reject (``type = "auto"`` or a list of candidates in the mechanism file).

The rule (``docs/design.md``, "The joint type from the data"), every test at :data:`TYPE_FALSE_ALARM`:

1. Each candidate is fitted by :func:`hardpoints.likelihood.fit_joint`. It is rejected when its
   model test against the free rigid fits of its two parts rejects it (a regular test: chi-square
   with the noise given, F with it estimated), or when a more general candidate that includes its
   motions (:attr:`~hardpoints.joints.JointType.inside`) fits significantly better:
   ``T = (cost_simple - cost_general) / s^2`` (``s^2`` = 1 with the noise given, else the free
   fits' ``cost / dof``), with ``k`` = the difference of the two fits' degrees of freedom,

   - a regular pair (no parameter of the general type undefined under the simpler one: revolute
     inside cylindrical, universal inside spherical): ``T ~ chi2(k)``, or ``k F(k, dof_free)``;
   - a pair where the simpler type leaves ``u`` parameters of the general one undefined (a
     universal's second axis and centre under a hinge): ``T`` is a supremum over those parameters,
     whose law is no chi-square. It is bracketed: at any fixed value of them the statistic would be
     ``chi2(k - u)``, so ``T`` below that quantile is not significant; and ``T`` is at most the
     simpler type's model-test statistic, so a candidate that passes its model test is only decided
     by a **parametric bootstrap** in between: data sets simulated from the simpler fit (its
     shapes, poses and joint, fresh noise of the mark noise), both types refitted to each (from
     their fits to the data; the cost alone: no free rigid fits with the noise given, no
     noise-made information), and the simpler type rejected when ``T`` exceeds the first 200
     bootstrap values (a sequential Monte Carlo test of level 1 / 201, half
     :data:`TYPE_FALSE_ALARM`: :data:`BOOTSTRAP_DRAWS` says why). The draws stop at the first that
     reaches ``T`` (a few, where the simpler type fits), or after 200 that do not: no later draw
     can change the decision then (:func:`_sequential_p`), so a rejection costs 200 draws.

2. The chosen type is the accepted one with the fewest freedoms (on a tie, the higher likelihood);
   when every candidate is rejected, the one with the largest p-value, said so (p-values that
   underflow to 0 ordered by their model tests' misfit, :func:`_misfit_z`). The nested tests run
   simplest first and stop once the choice is made: a more general candidate's tests cannot change
   it unless the motion cannot tell (3, 4), so they are run only then; otherwise its record keeps
   its model test and says its other tests were not run (:func:`_test_until_chosen`).

3. The motion cannot tell the chosen type from a more general accepted candidate when the relative
   rotations of S2 seen from S1 span fewer independent directions (beyond the noise) than a motion
   of the chosen type does (:attr:`~hardpoints.joints.JointType.rotation_span`): a universal joint's
   two turns do not commute, so its rotations span three directions, the third at second order; a
   ball joint moved in two freedoms with turns too small for that term to show fits a universal as
   well. Then the more general type is reported (the accepted one with the fewest freedoms among
   those that include the chosen type's motions: a spherical, not a sphere-on-line, for that ball
   joint, whose translations do tell that it does not slide), and the note says which load cases
   would tell.

4. Parts that do not move relative to each other (no rotation beyond the noise, and no mark of S2
   displaced from where S1 carries it beyond the pose fits' noise: :func:`relative_displacements`)
   fit every candidate: the most general accepted type is reported, with the note that the parts
   do not move relative to each other, that no type can be told, and what load cases would tell.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ._stats import chdtrc, chdtri, fdtrc
from .errors import MechanismError
from .geometry import rotvecs_from_matrices
from .joints import JOINT_TYPES, JointContext, Params
from .joints._base import fmt_vector, rms
from .joints._motions import ML_TYPES
from .kinematics import PoseFit, fit_poses, relative_motion
from .likelihood import JointLikelihood, fit_joint
from .result import TypeCandidate, TypeSelection

__all__ = [
    "TYPE_FALSE_ALARM",
    "BOOTSTRAP_DRAWS",
    "PairMarks",
    "check_candidates",
    "rotation_directions",
    "select_joint_type",
]

#: False-alarm rate of each test of the choice (a candidate rejected although it is right).
TYPE_FALSE_ALARM = 0.01

#: Most bootstrap data sets of a nested test where a parameter is undefined under the simpler type.
#: The draws stop at the first that exceeds the data's statistic (a sequential Monte Carlo test,
#: Besag and Clifford 1991: p = 1 / draws then) and the p-value is doubled: the fits of an undefined
#: parameter stop where their optimiser does, which simulated data reproduce only roughly, and at the
#: plain Monte Carlo level a hinge was rejected about twice as often as the level says. So a simpler
#: type is rejected when none of the first 200 draws exceeds it (level 1 / 201, half
#: :data:`TYPE_FALSE_ALARM`), and the draws stop there (:func:`_sequential_p`); one that fits costs a
#: few draws. This cap is reached only at a level below 2 / 250.
BOOTSTRAP_DRAWS = 249


@dataclass(frozen=True, eq=False)
class PairMarks:
    """The marks of a joint's two parts, and how :func:`~hardpoints.likelihood.fit_joint` takes them.

    Attributes
    ----------
    points : ndarray, shape (L, 2, M, 3), mm
    used : ndarray of bool, shape (L, 2, M)
    sigma_mm : float or ndarray, broadcastable to (L, 2, M, 3), mm
    reference : int
    noise : {"given", "estimated"}
    parts : tuple of str
    guess, near : ndarray, shape (3,), mm, or None
    poses : PoseFit or None
        The poses already fitted to ``points`` (the start).
    free_cost : float or None
        The free rigid fits' cost over ``points``, if known.
    """

    points: np.ndarray
    used: np.ndarray
    sigma_mm: float | np.ndarray
    reference: int
    noise: str
    parts: tuple[str, str]
    guess: np.ndarray | None = None
    near: np.ndarray | None = None
    poses: PoseFit | None = None
    free_cost: float | None = None

    def fit(
        self,
        kind: str,
        points: np.ndarray | None = None,
        start: Params | None = None,
        free_cost: float | None = None,
    ) -> JointLikelihood:
        """The fit of ``kind`` (no covariances) to these marks, or a bootstrap's refit to simulated
        ``points`` in their place (the same marks used where they are finite): its cost alone is
        read, so it computes no noise-made information, and no free rigid fits (``free_cost``)
        with the noise given, where the statistic does not scale by them (:func:`_scale`)."""
        simulated = points is not None
        marks = self.points if points is None else points
        used = self.used if points is None else self.used & np.isfinite(points).all(axis=-1)
        if simulated and free_cost is None and self.noise == "given":
            free_cost = float("nan")
        return fit_joint(
            kind,
            marks,
            used,
            sigma_mm=self.sigma_mm,
            reference=self.reference,
            noise=self.noise,
            start=start,
            guess=self.guess,
            near=self.near,
            parts=self.parts,
            poses=None if simulated else self.poses,
            covariances=False,
            free_cost=free_cost if simulated else self.free_cost,
            cost_only=simulated,
        )


def check_candidates(candidates: tuple[str, ...], joint: str) -> tuple[str, ...]:
    """The candidates of a joint's type, checked: at least two distinct ideal types.

    Raises
    ------
    MechanismError
        Naming the joint and how to fix it.
    """
    label = f"joint {joint!r}"
    known = ", ".join(ML_TYPES)
    for name in candidates:
        if name not in JOINT_TYPES:
            raise MechanismError(
                f"{label}: unknown candidate joint type {name!r}; the candidates are ideal types: {known}"
            )
        if name not in ML_TYPES or JOINT_TYPES[name].freedoms is None:
            raise MechanismError(
                f"{label}: {name!r} cannot be a candidate: the type is chosen by maximum likelihood, and an "
                f"{name} joint deflects (its error is model error, not noise); give type = {name!r} itself, "
                f"or candidates among {known}"
            )
    if len(set(candidates)) != len(candidates):
        twice = next(n for n in candidates if candidates.count(n) > 1)
        raise MechanismError(f"{label}: candidate {twice!r} is listed twice; list each type once")
    if len(candidates) < 2:
        raise MechanismError(
            f"{label}: a list of candidate types needs at least two; for one type write "
            f'type = "{candidates[0]}"'
            if candidates
            else f'{label}: the list of candidate types is empty; write type = "auto"'
        )
    return tuple(sorted(candidates, key=lambda n: (JOINT_TYPES[n].freedoms, ML_TYPES.index(n))))


def rotation_directions(
    R_1_2: np.ndarray, reference: int, noise_rad: float, false_alarm: float
) -> tuple[int, np.ndarray]:
    """How many independent directions the relative rotations span beyond the noise.

    The rotation vectors of the moving load cases, relative to the reference one, stacked (n, 3):
    a singular value counts when it exceeds what noise alone gives it at ``false_alarm``,
    ``noise_rad * sqrt(chi2_{1 - false_alarm}(n))`` (``noise_rad``: the 1-sigma of a relative
    rotation about its worst axis).

    Parameters
    ----------
    R_1_2 : ndarray, shape (L, 3, 3)
    reference : int
    noise_rad : float
    false_alarm : float

    Returns
    -------
    count : int
    weakest : ndarray, shape (3,)
        The direction they span least (the smallest right singular vector).
    """
    moving = np.ones(len(R_1_2), dtype=bool)
    moving[reference] = False
    vectors = rotvecs_from_matrices(R_1_2[moving] @ np.swapaxes(R_1_2[reference], -1, -2)[None])
    if not len(vectors):
        return 0, np.array([0.0, 0.0, 1.0])
    _, s, Vt = np.linalg.svd(vectors, full_matrices=True)
    threshold = noise_rad * math.sqrt(float(chdtri(len(vectors), false_alarm)))
    return int((s > threshold).sum()), Vt[-1]


def relative_displacements(data: PairMarks, noise_mm: float, false_alarm: float) -> tuple[bool, float]:
    """Do the marks of S2 move relative to S1 beyond the noise?

    Each mark ``a`` of S2 (its reference coordinates) sits at ``R_1_2 a + t_1_2`` in S1's frame in
    each load case (the pose fits of both parts); without relative motion its displacement from
    the reference load case is noise of covariance ``C(a)``
    (:meth:`~hardpoints.joints.JointContext.point_covariance`), and ``d^T C^-1 d`` a chi2(3). It
    moves when that exceeds its ``1 - false_alarm / n`` quantile for some load case and mark
    (Bonferroni over the ``n`` of them).

    Parameters
    ----------
    data : PairMarks
    noise_mm : float
        The mark noise, 1-sigma per coordinate (mm).
    false_alarm : float

    Returns
    -------
    moves : bool
    largest_mm : float
        The largest displacement of a mark of S2 seen from S1.
    """
    ref = data.reference
    local = np.where(data.used[ref][..., None], data.points[ref], np.nan)  # (2, M, 3)
    poses = data.poses if data.poses is not None else fit_poses(local[None], data.points, data.used)
    both = poses.fitted[:, 0] & poses.fitted[:, 1]
    both[ref] = False
    marks = [local[p][np.isfinite(local[p]).all(axis=-1)] for p in (0, 1)]
    if not both.any() or min(len(m) for m in marks) < 3:
        return True, float("nan")
    R, t = poses.R_world_part[both], poses.t_world_part[both]
    R_1_2, t_1_2 = relative_motion(R[:, 0], t[:, 0], R[:, 1], t[:, 1])
    d = np.einsum("lij,mj->lmi", R_1_2, marks[1]) + t_1_2[:, None] - marks[1]  # (n, M2, 3), mm
    context = JointContext(data.parts, marks[1].mean(axis=0), noise_mm, marks[0], marks[1])
    C_inv = np.stack([np.linalg.pinv(context.point_covariance(a)) for a in marks[1]])
    q = np.einsum("lmi,mij,lmj->lm", d, C_inv, d)
    moves = bool(q.max() > float(chdtri(3, false_alarm / q.size)))
    return moves, float(np.linalg.norm(d, axis=-1).max())


@dataclass
class _Candidate:
    kind: str
    fit: JointLikelihood
    p_value: float = 1.0
    why: str = ""
    untested: bool = False  # its nested tests not run: a simpler type is chosen whatever they say


def _scale(fit: JointLikelihood) -> float:
    """``s^2``: 1 with the noise given, else the free fits' cost per degree of freedom."""
    test = fit.model_test
    if test.distribution == "chi2":
        return 1.0
    return test.cost_free / test.dof_free if test.cost_free > 0 else 1e-300


def _misfit_z(fit: JointLikelihood) -> float:
    """The model test's statistic as a standard normal deviate (Wilson and Hilferty's cube root of
    a chi-square over its dof), which orders candidates whose p-values all underflow to 0."""
    test = fit.model_test
    k = max(test.dof, 1)
    ratio = test.statistic if test.distribution == "F" else test.statistic / k
    c = 2.0 / (9.0 * k)
    return (max(ratio, 0.0) ** (1.0 / 3.0) - (1.0 - c)) / math.sqrt(c)


def _tail(k: int, T: float, fit: JointLikelihood) -> float:
    """P(statistic >= T) for ``k`` degrees of freedom: chi2(k), or k F(k, dof_free)."""
    if k <= 0:
        return 1.0
    if fit.model_test.distribution == "chi2":
        return float(chdtrc(k, T))
    return float(fdtrc(k, fit.model_test.dof_free, T / k))


def _statistic(simple: JointLikelihood, general: JointLikelihood) -> float:
    return max(simple.cost - general.cost, 0.0) / _scale(simple)


def _nested_p(
    simple: _Candidate,
    general: _Candidate,
    undefined: int,
    data: PairMarks,
    rng: np.random.Generator,
    alpha: float,
    draws: int,
) -> tuple[float, str]:
    """The p-value of ``simple`` against ``general`` (which includes its motions), and how."""
    T = _statistic(simple.fit, general.fit)
    k = simple.fit.dof - general.fit.dof
    if undefined == 0:
        return _tail(k, T, simple.fit), f"{simple.fit.model_test.distribution} test, {k} dof"
    at_least = _tail(k - undefined, T, simple.fit)
    if at_least >= alpha:  # not significant even at fixed values of the undefined parameters
        return at_least, f"{simple.fit.model_test.distribution} bound, {k - undefined} dof"
    if simple.fit.model_test.p_value < alpha:  # T is at most the model test's statistic
        return simple.fit.model_test.p_value, "bounded by its model test"
    return _sequential_p(lambda: _bootstrap_statistic(simple, general, data, rng), T, alpha, draws)


def _sequential_p(draw, T: float, alpha: float, draws: int) -> tuple[float, str]:
    """The doubled p-value of Besag and Clifford's sequential Monte Carlo test with h = 1.

    ``draw()`` gives one bootstrap statistic. The draws stop at the first that reaches ``T``, at
    draw ``d`` (p = 2 / d), or once ``n`` draws have none reached it and ``2 / (n + 1) < alpha``:
    every later outcome (an exceedance at ``d > n``, or none) rejects as well, so the decision
    is that of all ``draws`` draws, at ``n`` = 200 for ``alpha`` = 0.01 instead of 249, and the
    p-value reported is its bound ``2 / (n + 1)``.
    """
    for drawn in range(1, draws + 1):
        if draw() >= T:
            return min(1.0, 2.0 / drawn), f"parametric bootstrap, exceeded at draw {drawn}"
        if 2.0 / (drawn + 1) < alpha:
            return 2.0 / (drawn + 1), f"parametric bootstrap, none of {drawn} draws exceeded"
    return 2.0 / (draws + 1), f"parametric bootstrap, {draws} draws, none exceeded"


def _bootstrap_statistic(
    simple: _Candidate, general: _Candidate, data: PairMarks, rng: np.random.Generator
) -> float:
    """The statistic on marks simulated from the simpler fit, both types refitted."""
    sigma = np.asarray(data.sigma_mm, dtype=float) * math.sqrt(_scale(simple.fit))
    points = simulate_marks(simple.fit, sigma, rng)
    again = data.fit(simple.kind, points=points, start=simple.fit.params)
    other = data.fit(
        general.kind, points=points, start=general.fit.params, free_cost=again.model_test.cost_free
    )
    return _statistic(again, other)


def simulate_marks(
    likely: JointLikelihood, sigma_mm: float | np.ndarray, rng: np.random.Generator
) -> np.ndarray:
    """Marks (L, 2, M, 3) where a fit puts them, plus Gaussian noise of ``sigma_mm`` (broadcast to
    (L, 2, M, 3)); NaN in the load cases the fit left out and for marks it does not have."""
    a1, a2 = likely.shapes
    R, t = likely.R_world_1, likely.t_world_1
    y1 = np.einsum("lij,mj->lmi", R, a1) + t[:, None]
    in_1 = np.einsum("lij,mj->lmi", likely.R_1_2, a2) + likely.t_1_2[:, None]
    y2 = np.einsum("lij,lmj->lmi", R, in_1) + t[:, None]
    points = np.stack([y1, y2], axis=1)
    return points + rng.normal(size=points.shape) * np.broadcast_to(sigma_mm, points.shape)


def log_likelihood(likely: JointLikelihood, sigma_mm: float | np.ndarray) -> float:
    """The Gaussian log-likelihood of the used marks at a fit (``sigma_mm`` as given to the fit,
    scaled, when the noise is estimated, by the noise the free rigid fits of the two parts show,
    ``sqrt(s^2)`` of :func:`_scale`).

    Every candidate is weighed at the same noise, the one the decisions use, so that the
    log-likelihoods of two candidates differ by half the statistic ``T`` that decides between them.
    A candidate's own residual would not do: a type that does not fit would estimate a larger noise
    from its own misfit, and the model error it absorbs would raise its likelihood (the hinge of
    the skin-marker knee of ``validation/real_knee.py``, which its model test rejects)."""
    used = np.isfinite(likely.residuals_mm)  # (L, 2, M)
    sigma = np.broadcast_to(np.asarray(sigma_mm, dtype=float), used.shape + (3,))[used]
    factor = math.sqrt(_scale(likely)) if likely.noise == "estimated" else 1.0
    log_sigma = float(np.log(sigma * factor).sum())
    cost = likely.cost / factor**2
    return -0.5 * cost - log_sigma - 0.5 * sigma.size * math.log(2.0 * math.pi)


def select_joint_type(
    candidates: tuple[str, ...],
    data: PairMarks,
    R_1_2: np.ndarray,
    reference: int,
    rotation_noise_rad: float,
    *,
    rng: np.random.Generator,
    false_alarm: float = TYPE_FALSE_ALARM,
    draws: int = BOOTSTRAP_DRAWS,
) -> tuple[TypeSelection, dict[str, JointLikelihood]]:
    """Choose a joint's type among ``candidates`` (see the module docstring).

    Parameters
    ----------
    candidates : tuple of str
        From :func:`check_candidates`, simplest first.
    data : PairMarks
        The joint's marks, as the maximum likelihood takes them.
    R_1_2 : ndarray, shape (L', 3, 3)
        The relative rotations of S2 seen from S1 (the pose fits'), for the span of the motion.
    reference : int
        Index of the reference load case in ``R_1_2``.
    rotation_noise_rad : float
        1-sigma of a relative rotation about its worst axis.
    rng : numpy.random.Generator
        The bootstrap's noise.
    false_alarm : float
        Of each test; the bootstrap is exact at ``1 / (draws + 1)``.

    Returns
    -------
    selection : TypeSelection
    fits : dict of str to JointLikelihood
        Every candidate's fit.
    """
    fits = [_Candidate(kind, data.fit(kind)) for kind in candidates]
    for c in fits:
        test = c.fit.model_test
        c.p_value, c.why = test.p_value, f"its model test against free rigid fits ({test.distribution})"
    span, weakest = rotation_directions(R_1_2, reference, rotation_noise_rad, false_alarm)
    noise_mm = float(np.sqrt(np.mean(np.asarray(data.sigma_mm, dtype=float) ** 2) * _scale(fits[0].fit)))
    moves, largest = (True, 0.0) if span else relative_displacements(data, noise_mm, false_alarm)
    _test_until_chosen(fits, data, rng, false_alarm, draws, span if moves else -1)
    accepted = [c for c in fits if c.p_value >= false_alarm]
    if accepted:
        chosen = _simplest(accepted)
    else:
        chosen = max(fits, key=lambda c: (c.p_value, -_misfit_z(c.fit)))
    cannot_tell = None
    simplest = chosen
    wanted = JOINT_TYPES[chosen.kind].rotation_span or 0
    if accepted and not moves:
        s1, s2 = data.parts
        chosen = max(accepted, key=lambda c: (_freedoms(c), -c.fit.cost))
        cannot_tell = (
            f"the parts {s1!r} and {s2!r} do not move relative to each other beyond the noise (the "
            f"marks of {s2} move by at most {largest:.3g} mm seen from {s1}, and their rotations span "
            f"0 directions beyond the noise): every candidate fits, no joint type can be told; "
            f"reported as {chosen.kind}, the most general accepted; load cases that move {s2} relative "
            f"to {s1}, turning it or sliding it at the joint, would tell"
        )
    elif accepted and span < wanted:
        general = [g for g in accepted if JOINT_TYPES[chosen.kind].undefined_inside(g.kind) is not None]
        s1, s2 = data.parts
        if general:
            chosen = _simplest(general)
            cannot_tell = (
                f"the motion cannot tell a {simplest.kind} from a {chosen.kind} joint: the rotations of "
                f"{s2} seen from {s1} span {span} direction{'s' * (span != 1)} beyond the noise, and a "
                f"{simplest.kind} joint's motion spans {wanted}; reported as {chosen.kind}, the more "
                f"general type; load cases that turn {s2} relative to {s1} about {fmt_vector(weakest)}, "
                "or by larger angles, would tell"
            )
        else:
            s1, s2 = data.parts
            cannot_tell = (
                f"the rotations of {s2} seen from {s1} span {span} direction{'s' * (span != 1)} beyond "
                f"the noise, and a {simplest.kind} joint's motion spans {wanted}: the motion cannot tell "
                "it from a more general type (none among the candidates); load cases that turn "
                f"{s2} relative to {s1} about {fmt_vector(weakest)} would tell"
            )
    records = tuple(
        _record(c, chosen, simplest, accepted, data.sigma_mm, false_alarm, still=not moves) for c in fits
    )
    selection = TypeSelection(chosen.kind, records, false_alarm, span, cannot_tell)
    return selection, {c.kind: c.fit for c in fits}


def _freedoms(c: _Candidate) -> int:
    return JOINT_TYPES[c.kind].freedoms or 0


def _simplest(candidates: list[_Candidate]) -> _Candidate:
    """The candidate with the fewest freedoms; on a tie, the lowest cost (the higher likelihood)."""
    return min(candidates, key=lambda c: (_freedoms(c), c.fit.cost))


def _test_until_chosen(
    fits: list[_Candidate], data: PairMarks, rng: np.random.Generator, alpha: float, draws: int, span: int
) -> None:
    """Each candidate's nested tests against the more general ones (its ``p_value`` and ``why``
    lowered to theirs), simplest first, until the choice is made.

    The choice is the accepted candidate with the fewest freedoms, so once every candidate with
    that many is decided, the more general ones' tests can change it only where the motion cannot
    tell (``span``, the rotations' span, below the chosen type's; -1: the parts do not move), whose
    rule reads which of them are accepted: only then are they tested too. Otherwise they keep their
    model test and ``untested`` (those bootstraps are most of a selection's time: a hinge's
    universal and spherical fits against a sphere-on-line)."""
    decided: list[_Candidate] = []
    for c in sorted(fits, key=_freedoms):
        accepted = [a for a in decided if a.p_value >= alpha]
        if accepted and _freedoms(c) > _freedoms(accepted[0]):
            chosen = _simplest(accepted)
            if span >= (JOINT_TYPES[chosen.kind].rotation_span or 0):
                for later in fits:
                    later.untested = later not in decided and later.p_value >= alpha
                return
        for g in fits:
            undefined = JOINT_TYPES[c.kind].undefined_inside(g.kind)
            if undefined is None or c.p_value < alpha:
                continue
            p, how = _nested_p(c, g, undefined, data, rng, alpha, draws)
            if p < c.p_value:
                c.p_value, c.why = p, f"the {g.kind} fit ({how})"
        decided.append(c)


def _record(
    c: _Candidate, chosen: _Candidate, simplest: _Candidate, accepted, sigma_mm, alpha, still: bool = False
) -> TypeCandidate:
    rejected = c.p_value < alpha
    if c is chosen and not accepted:
        decision = f"chosen, though rejected by {c.why} (p = {c.p_value:.2g}): every candidate is rejected"
    elif c is chosen and still:
        decision = "chosen: the parts do not move relative to each other; the most general type accepted"
    elif c is chosen and c is not simplest:
        decision = f"chosen: the motion cannot tell it from the {simplest.kind} the data accept"
    elif c is chosen:
        decision = "chosen: the simplest type the data do not reject"
    elif rejected:
        decision = f"rejected by {c.why} (p = {c.p_value:.2g})"
    elif c is simplest or _freedoms(c) < _freedoms(chosen):
        decision = f"not rejected, but the motion cannot tell it from the {chosen.kind}"
    elif c.untested:
        decision = (
            f"not rejected by {c.why} (p = {c.p_value:.2g}), but the {chosen.kind} is simpler (its tests "
            "against more general types not run: they cannot change the choice)"
        )
    else:
        decision = f"not rejected (p = {c.p_value:.2g}), but the {chosen.kind} is simpler"
    finite = c.fit.residuals_mm[np.isfinite(c.fit.residuals_mm)]
    return TypeCandidate(
        type=c.kind,
        cost=float(c.fit.cost),
        log_likelihood=log_likelihood(c.fit, sigma_mm),
        rms_residual_mm=rms(finite),
        dof=int(c.fit.dof),
        p_value=float(c.p_value),
        rejected=bool(rejected),
        decision=decision,
    )
