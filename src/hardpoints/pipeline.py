"""The pipeline: measurement + mechanism -> poses -> relative motions -> joints -> Result."""

from __future__ import annotations

import functools
from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import Any, cast

import numpy as np

from ._blas import one_blas_thread
from ._stats import chdtri, median
from .errors import IdentificationError, MeasurementError, MechanismError
from .joints import BATCH_ROWS, JOINT_TYPES, JointContext, JointEstimate, RelativeMotion, estimate_joints
from .joints._base import mark_factors, rms
from .kinematics import PoseFit, fit_poses, relative_motion
from .likelihood import (
    NOISE_SHARE,
    PROFILE_FLOOR,
    PROFILE_GROWTH,
    PROFILE_STEPS,
    FreeFits,
    IdealJoint,
    JointLikelihood,
    JointStart,
    SolvedJoint,
    Verdict,
    finish_joint,
    fit_joint,
    fit_mechanism,
    free_fits,
    solve_joint,
)
from .measurement import Measurement, OwnedPoints
from .mechanism import JointSpec, Mechanism
from .noise import NoiseModel, NoiseShape, noise_shape
from .options import IdentifyOptions
from .result import (
    JointInPart,
    JointModelTest,
    JointResult,
    JointUncertainty,
    PartFit,
    Result,
    TypeSelection,
)
from .rows import type_selection_text
from .screening import Screening, case_ranges, screen_marks
from .selection import PairMarks, select_joint_type
from .uncertainty import (
    CHUNK,
    JointProblem,
    first_order,
    monte_carlo_poses,
    sample_uncertainty,
    summarise_covariance,
    systematic_bound,
)

__all__ = [
    "identify",
    "identify_handed",
    "fit_part_poses",
    "estimate_noise",
    "joint_problem",
    "NOISE_FLOOR_MM",
]

#: Below this mark noise (mm) the data are taken as exact: coordinates carry rounding at least.
NOISE_FLOOR_MM = 1e-6

#: A given mark noise this many times below (or above) what the pose fits show is refused (warned of).
NOISE_DISAGREEMENT = 3.0

#: A mark noise below this (mm) is no instrument's: marks computed from tracker poses, or exact data.
IMPLAUSIBLE_NOISE_MM = 1e-4

#: Memory the Monte Carlo draws may take (bytes); more draws are refused before the work.
MONTE_CARLO_MEMORY_BYTES = 2 * 1024**3

#: Monte Carlo draws fitted at once (a step of the progress).
MONTE_CARLO_CHUNK = 250


#: The options' defaults, the keywords' of identify.
_DEFAULTS = IdentifyOptions()


@one_blas_thread  # BLAS's threads cost more than they save here (hardpoints._blas)
def identify(
    measurement: Measurement,
    mechanism: Mechanism,
    *,
    options: IdentifyOptions | None = None,
    reference: str | None = _DEFAULTS.reference,
    solver: str = _DEFAULTS.solver,
    noise_mm: float | None = _DEFAULTS.noise_mm,
    noise_model: NoiseModel | None = _DEFAULTS.noise_model,
    max_sigma_mm: float = _DEFAULTS.max_sigma_mm,
    keep_outliers: bool = _DEFAULTS.keep_outliers,
    uncertainty: str = _DEFAULTS.uncertainty,
    estimator: str = _DEFAULTS.estimator,
    together: bool = _DEFAULTS.together,
    monte_carlo: int = _DEFAULTS.monte_carlo,
    seed: int | None = _DEFAULTS.seed,
    progress: Callable[[int, int], None] | None = None,
) -> Result:
    """Locate every joint of ``mechanism`` from the marks in ``measurement``.

    Parameters
    ----------
    measurement : Measurement
        Marks of every part in every load case, mm.
    mechanism : Mechanism
        The joints to identify (types and parts).
    options : IdentifyOptions, optional
        Every option below in one object, checked already (what ``hardpoints identify`` and
        ``hardpoints batch`` pass); then leave the keywords at their defaults.
    reference : str, optional
        Reference load case label; default: the measurement's own (its first load case).
    solver : {"default", "paper"}
        Solver of the sphere-on-line joints (``spherical_translational``, ``strut``).
    noise_mm : float, optional
        Mark noise, 1-sigma per coordinate (mm); if omitted, estimated from the residuals of each
        part's rigid fits to its mean shape over the load cases (:func:`estimate_noise`: no load case
        privileged).
    noise_model : NoiseModel, optional
        The noise per instrument axis, per mark or a CMM's length-dependent error
        (:mod:`hardpoints.noise`), instead of ``noise_mm``: the residuals of the screening and of
        the noise estimate are whitened by it, the first-order uncertainty
        propagates its covariance, the maximum likelihood weights every coordinate by it. With
        ``scale="estimated"`` its numbers give the shape and one factor on them is estimated. The
        result records it (:attr:`Result.noise_model`) and reports its RMS 1-sigma per
        coordinate as ``noise_mm``.
    max_sigma_mm : float
        A joint whose first-order 1-sigma exceeds this along some direction is flagged as
        not determined.
    keep_outliers : bool
        Report marks that do not move rigidly with their part (:mod:`hardpoints.screening`)
        but keep them in the fits; by default they are left out of their load case.
    uncertainty : {"first_order", "none"}
        ``"first_order"``: every joint's covariance, propagated from the mark noise through the
        poses, the relative motions and the estimator (:mod:`hardpoints.uncertainty`; linear in
        the number of load cases). ``"none"``: skip it for throughput; the joints are then judged
        on their equations alone, and the result says so.
    estimator : {"maximum_likelihood", "closed_form"}
        ``"maximum_likelihood"`` (the default): each ideal joint (spherical, revolute,
        cylindrical, prismatic, universal, spherical_translational) from every measured
        coordinate of its two parts in every load case, no load case exact
        (:func:`hardpoints.likelihood.fit_joint`, started from the closed form); its uncertainty
        is the inverse information at the estimate, the result gives it also in each part's own
        frame (:attr:`JointResult.in_part_frames`) and tests the joint type against free rigid
        fits (:attr:`JointResult.model_test`). Elastic joints and struts stay closed-form.
        ``"closed_form"``: each joint from the relative motions of its parts, fitted to their
        marks in the reference load case (the paper's method; the reference marks are taken as
        exact). Each joint's :attr:`JointResult.estimator` says which it got.
    together : bool
        With the maximum likelihood (the default: True), after the pairwise fits, the ideal joints
        that form a tree (a connected group of parts joined by two or more ideal joints, no loop)
        are solved together (:func:`hardpoints.likelihood.fit_mechanism`, started from the pairwise
        fits): each part's shape and per-load-case pose is shared by every joint it carries, and
        each joint's estimate, covariance, joint in its parts' frames and model test come from that
        one likelihood (its note says "solved together with ..."), its covariance corrected for
        the noise-made information and its verdict its own (docs/likelihood.md). A loop of ideal
        joints, or a group whose parts do not have their poses in the same load cases, keeps its
        pairwise fits, and so does a joint not determined together but determined pairwise (a
        note says why). False: every ideal joint from its two parts alone.
    monte_carlo : int
        Also re-run the identification on this many copies of the data with fresh noise of
        the mark noise level (vectorised), as a check on the first-order uncertainty. It re-runs
        the closed form, so it needs ``estimator="closed_form"``, named; with the default
        estimator it is an :class:`~hardpoints.errors.OptionError` that says so (the estimator is
        not switched behind the user's back: a check must not change what it checks).
    seed : int, optional
        Seed of the Monte Carlo noise.
    progress : callable, optional
        ``progress(done, total)`` is called as the work completes, in steps: the screening, the
        poses, each joint's estimate, each chunk of 4096 load cases of the first-order uncertainty,
        each 250 Monte Carlo draws, the suspension's characteristics (a long sweep's bar moves).

    Returns
    -------
    Result
        Every joint with its location, axes, residuals, singular values and verdict, in
        the global frame of the reference load case, in mm.

    Notes
    -----
    The order of the load cases. The result keeps the measurement's: its ``load_cases``, every
    per-load-case array, and the default reference (the first load case). The computation runs
    over the load cases in an order of the data alone (the reference first, then the others in
    the order of their coordinates' bytes) whatever the measurement's, so that the joints, their
    uncertainty and the Monte Carlo draws (for a given ``seed``) are the same to the last bit
    however the rows of a file are ordered and its load cases labelled, for the same reference.
    What reads the load cases as a sequence follows the measurement's order: the screening (the
    labels of the first load case are taken as right; a sweep's runs of consecutive frames), the
    ranges of load cases its warnings name, and the suspension's characteristics (whose last bits
    therefore still follow it).
    """
    _check_types(measurement, mechanism)
    options = IdentifyOptions.given(
        options,
        reference=reference,
        solver=solver,
        noise_mm=noise_mm,
        noise_model=noise_model,
        max_sigma_mm=max_sigma_mm,
        keep_outliers=keep_outliers,
        uncertainty=uncertainty,
        estimator=estimator,
        together=together,
        monte_carlo=monte_carlo,
        seed=seed,
    )
    return _identify([measurement], mechanism, options, progress)


@one_blas_thread
def identify_handed(
    handed: list[Measurement],
    mechanism: Mechanism,
    *,
    options: IdentifyOptions | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> Result:
    """:func:`identify` of the one measurement in ``handed``, which it takes out of the list: the
    caller hands over its reference, so that, when it keeps no other, the measurement's points are
    freed as soon as :func:`identify` has its own copy of them in canonical order (the command line's
    ``hardpoints identify``: 48 MB of marks at 100 000 load cases of the example). The result is that
    of ``identify(measurement, mechanism, options=options, progress=progress)``.
    """
    if not isinstance(handed, list) or len(handed) != 1:
        raise TypeError(f"handed must be a list of one Measurement, got {handed!r}")
    _check_types(handed[0], mechanism)
    return _identify(handed, mechanism, IdentifyOptions.given(options), progress)


def _identify(
    handed: list[Measurement],
    mechanism: Mechanism,
    options: IdentifyOptions,
    progress: Callable[[int, int], None] | None,
) -> Result:
    """The body of :func:`identify`, on the measurement taken out of ``handed`` (then held here only,
    until its canonical copy is made: see :func:`identify_handed`)."""
    measurement = handed.pop()
    reference, solver, noise_mm, max_sigma_mm = (
        options.reference,
        options.solver,
        options.noise_mm,
        options.max_sigma_mm,
    )
    keep_outliers, uncertainty, estimator, monte_carlo, seed = (
        options.keep_outliers,
        options.uncertainty,
        options.estimator,
        options.monte_carlo,
        options.seed,
    )
    if progress is not None and not callable(progress):
        raise TypeError(f"progress must be a callable progress(done, total), got {progress!r}")
    if reference is not None and reference != measurement.reference:  # (a reader may have set it already)
        measurement = measurement.with_reference(reference)
    warnings: list[str] = list(measurement.notes)  # what the reader noticed (ignored labels, ...)
    parts = _check_parts(measurement, mechanism, warnings)
    check_monte_carlo_memory(monte_carlo, len(measurement.load_cases), len(parts), len(mechanism.joints))
    measurement = _of_parts(measurement, parts)  # (the file's points freed here if handed over, and copied)
    columns = list(range(len(parts)))
    points = measurement.points  # (L, P, M, 3): the parts of the mechanism
    canonical = _CaseOrder.of(points, measurement.reference_index)
    model, shape, noise_mm = _noise_model(  # its RMS is a mean over the load cases: in canonical order
        options, points, canonical, parts, tuple(measurement.marks[k] for k in columns)
    )
    n_cases = len(measurement.load_cases)
    step = _Steps(
        progress,
        2
        + len(mechanism.joints)
        + (-(-n_cases // CHUNK) if uncertainty == "first_order" else 0)
        + -(-monte_carlo // MONTE_CARLO_CHUNK)
        + (mechanism.suspension is not None),
    )
    # The screening and the pose fits run in the file's order: the screening reads the load cases as
    # a sequence (the first one's labels are right, runs of consecutive frames), and their warnings
    # name ranges of load cases as the file has them. Their numbers do not depend on that order (fits
    # of one load case each, medians over the load cases).
    screening = screen_marks(
        points,
        measurement.reference_index,
        parts,
        tuple(measurement.marks[k] for k in columns),
        measurement.load_cases,
        noise_mm=noise_mm,
        keep_outliers=keep_outliers,
        noise_floor_mm=NOISE_FLOOR_MM,
        whitening=None if shape is None else canonical.back(shape.whitening()),
    )
    if screening.repairs and screening.points is not None:
        # Swaps undone, reference marks placed by their part's shape: the fits below use these.
        repaired = measurement.points.copy()
        repaired[:, columns] = screening.points
        measurement = replace(measurement, points=repaired)
        points = measurement.points
    if noise_mm is not None:
        warnings += _check_given_noise(noise_mm, screening)
    warnings += _screening_warnings(screening, measurement.load_cases, measurement.reference, keep_outliers)
    step()
    reuse = screening.reference_fit if screening.unchanged else None  # no second fit when nothing left out
    fit = fit_part_poses(measurement, parts, warnings, used=screening.used, fit=reuse)
    del reuse  # the fit in the file's order: copied in the canonical one below, not kept (68 MB at 1e5)
    step()
    # Everything that sums over the load cases, from here to the result, in their canonical order
    # (_CaseOrder); the result is put back in the measurement's order before the suspension's figures.
    # One copy at a time, each original released before the next is made (memory): the screening's
    # arrays, then the measurement (the points of the file: freed here if the caller handed them
    # over, identify_handed), then the poses.
    file_cases, file_reference = measurement.load_cases, measurement.reference_index
    used = canonical(screening.used)
    outliers, runs = screening.outliers, screening.runs
    del screening  # its arrays, in the file's order, are copied in the canonical one: not kept
    measurement = canonical.measurement(measurement, columns)
    points = measurement.points  # (L, P, M, 3): the mechanism's parts only, from here
    fit = canonical.fit(fit)
    factors = None if shape is None else shape.factors
    used = used & fit.fitted[..., None]  # the marks that took part in the pose fits
    ref = measurement.reference_index
    if not keep_outliers:
        # A mark wrong in the reference load case was put where its part's shape over the other load
        # cases puts it, the local coordinates the closed form takes (the screening); the likelihood
        # takes no load case as exact and needs no such stand-in: that coordinate is no observation,
        # so the mark is left out of the reference load case there, as it would be in any other (the
        # likelihood's own fits: the joints, the type chosen among candidates, the free fits).
        likely_used = used.copy()
        for o in outliers:
            if o.load_case == measurement.reference:
                p = measurement.part_index(o.part)
                likely_used[ref, p, measurement.marks[p].index(o.mark)] = False
    else:
        likely_used = used
    if noise_mm is None:  # (a reference mark's stand-in is no observation: left out, as the likelihood does)
        noise, noise_source = estimate_noise(fit, points, likely_used, shape=shape)
        noise_source = f"estimated from each part's rigid fits to its mean shape ({noise_source})"
    else:
        noise, noise_source = float(noise_mm), "given by the user"
    if model is not None and shape is not None:
        noise_source = f"{model.describe()}; its RMS 1-sigma per coordinate {noise_source}"
    if uncertainty == "none":
        warnings.append(
            "the uncertainty was not computed (uncertainty='none'): the joints are judged on their equations "
            "alone"
        )
    draws = _monte_carlo_draws(points, used, ref, noise, monte_carlo, seed, step, factors=factors)
    problems = []
    pairwise: list[_Pairwise | None] = []
    free = None
    selections: list[TypeSelection | None] = []
    if any(spec.candidates is not None for spec in mechanism.joints) or (
        estimator == "maximum_likelihood" and any(_fitted_by_likelihood(spec) for spec in mechanism.joints)
    ):  # each part once, for every joint it carries; made when first read (a model test of a pairwise fit)
        free = functools.cache(functools.partial(free_fits, points, likely_used, fit, ref, sigma_mm=noise))
    given = _estimate_given(mechanism.joints, measurement, fit, parts, noise, max_sigma_mm, solver)
    deferred = (
        _deferred_pairwise(mechanism, parts, fit)
        if estimator == "maximum_likelihood" and options.together
        else set()
    )
    for k, spec in enumerate(mechanism.joints):
        selection = None
        if spec.candidates is not None:  # the data choose the type; then as if it had been given
            spec, selection = _choose_type(
                spec, measurement, points, likely_used, fit, parts, None if free is None else free(), noise,
                noise_mm is not None, shape,
                np.random.default_rng([k, 0 if seed is None else seed]),
            )  # fmt: skip
        selections.append(selection)
        if k in given:
            problem = given.pop(k)
        else:
            problem = _estimate_joint(spec, measurement, fit, parts, noise, max_sigma_mm, solver)
        solved = None
        if estimator == "maximum_likelihood" and problem.kind.likelihood is not None:
            problem, solved = _maximum_likelihood(
                problem, spec, points, likely_used, fit, free, ref, noise, noise_mm is not None,
                uncertainty == "first_order", shape, deferred=deferred is None or k in deferred,
            )  # fmt: skip
        problems.append(problem)
        pairwise.append(solved)
        step()
    likelihoods: list[JointLikelihood | None] = [None] * len(problems)
    if estimator == "maximum_likelihood" and options.together:
        _solve_together(
            problems, pairwise, likelihoods, points, likely_used, fit, parts, ref, noise,
            noise_mm is not None, uncertainty == "first_order", shape,
        )  # fmt: skip
    # the pairwise fits' estimates and results, of the joints whose fit solved together does not
    # replace theirs
    for k, alone in enumerate(pairwise):
        if alone is not None and likelihoods[k] is None:
            problems[k], likelihoods[k] = alone.problem(problems[k]), alone.fit()
    del pairwise
    firsts: list[JointUncertainty | None] = [None] * len(problems)
    gains: list = [None] * len(problems)
    if uncertainty == "first_order":
        closed = [k for k, likely in enumerate(likelihoods) if likely is None]
        closed_gains: list = [None] * len(closed)
        closed_firsts = first_order(
            [problems[k] for k in closed],
            points, used, ref, fit.R_world_part, fit.t_world_part, noise, factors=factors, gains=closed_gains,
            progress=step,
        )  # fmt: skip
        for k, first, gain in zip(closed, closed_firsts, closed_gains, strict=True):
            firsts[k], gains[k] = first, gain
        for k, likely in enumerate(likelihoods):
            if likely is not None:
                firsts[k] = _likelihood_uncertainty(problems[k], likely)
    joints, estimates = [], []
    for joint_first, gain in zip(firsts, gains, strict=True):  # each problem released once judged: its
        problem = problems.pop(0)  # motion (L, 3, 3) and (L, 3) is in no result (10 MB at 1e5 cases)
        joints.append(_judge_joint(problem, joint_first, draws, measurement, noise, gain))
        estimates.append(problem.estimate)
        del problem
    for joint, likely, selection in zip(joints, likelihoods, selections, strict=True):
        if likely is not None:
            _report_likelihood(joint, likely, uncertainty == "first_order")
            warnings += _model_warnings(joint) + (_noise_warnings(joint) if joint.well_determined else [])
        if selection is not None:
            joint.type_selection = selection
            joint.notes.append(type_selection_text(selection))
            if selection.cannot_tell is not None:
                joint.notes.append(selection.cannot_tell)
                warnings.append(f"joint {joint.name!r}: {selection.cannot_tell}")
    if noise_mm is None and noise < IMPLAUSIBLE_NOISE_MM:
        warnings.append(
            f"the marks fit rigid parts to {noise:.2g} mm, which no instrument measures (were they computed "
            "from tracker poses?): the 95% regions mean nothing; give the instrument's noise with noise_mm "
            "(--noise-mm)"
        )
    warnings += _uncertainty_warnings(joints, uncertainty)
    warnings += _determination_warnings(joints)
    part_fits = [_part_fit(measurement, fit, part, k) for k, part in enumerate(parts)]
    result = Result(
        mechanism=mechanism.name,
        source=measurement.source,
        reference_load_case=measurement.reference,
        load_cases=measurement.load_cases,
        noise_mm=noise,
        noise_source=noise_source,
        noise_model=_noise_record(model, noise, noise_mm is not None),
        parts=part_fits,
        joints=joints,
        warnings=warnings,
        outliers=[o.to_dict() for o in outliers],
        outlier_runs=[r.to_dict() for r in runs],
        uncertainty_method=uncertainty,
    )
    result = canonical.result(result, file_cases, estimates)
    if mechanism.suspension is not None:  # from the poses above, with the marks screening left out
        from .suspension import CornerPoses, characteristics, default_chassis

        # In the file's order: the characteristics list the load cases of their groups and fits in
        # load-case order (their fits' sums then run in that order: their last bits follow the file).
        corner = mechanism.suspension
        pair = (default_chassis(corner, mechanism.joints), corner.upright)
        in_file = canonical.fit_back(fit), canonical.back(points), canonical.back(used)
        poses = CornerPoses.of(*in_file, file_reference, parts, pair)
        result.suspension = characteristics(result, poses, corner)
        step()
    return result


@dataclass(frozen=True, eq=False)
class _CaseOrder:
    """The canonical order of the load cases, in which :func:`identify` computes: the reference
    first, then the others in the order of their coordinates' bytes (:meth:`of`), an order of the
    data alone, whatever the order of the file's rows and the labels of its load cases.

    ``order`` (L,) int: the measurement's index of each load case in canonical order, None when the
    measurement's order is canonical already (nothing is moved). Calling it puts an array (L, ...)
    in canonical order; :meth:`back` puts it back.
    """

    order: np.ndarray | None

    @classmethod
    def of(cls, points: np.ndarray, reference: int) -> _CaseOrder:
        """The order of the marks ``points`` (L, P, M, 3), mm, the mechanism's parts as measured.

        Each load case's coordinates are one row of little-endian float64 bytes (NaN and -0.0
        written as one NaN and 0.0), compared byte by byte: a total order of distinct load cases,
        the same on every machine. Load cases with the same coordinates keep the measurement's
        order among them (the same terms in every sum, in either order).
        """
        n = len(points)
        rows = points.reshape(n, -1) + 0.0  # a copy, -0.0 as 0.0
        rows[np.isnan(rows)] = np.nan
        rows = np.ascontiguousarray(rows, dtype="<f8")
        keys = rows.view(np.dtype((np.void, rows.shape[1] * rows.itemsize))).ravel()
        order = np.argsort(keys, kind="stable")
        order = np.concatenate([[reference], order[order != reference]])
        return cls(None if (order == np.arange(n)).all() else order)

    def __call__(self, values: np.ndarray) -> np.ndarray:
        return values if self.order is None else values[self.order]

    def back(self, values: np.ndarray) -> np.ndarray:
        if self.order is None:
            return values
        out = np.empty_like(values)
        out[self.order] = values
        return out

    def measurement(self, measurement: Measurement, columns: list[int]) -> Measurement:
        """The parts ``columns`` of ``measurement`` in canonical order: a copy, unless that is all of
        it as it is."""
        m = measurement
        if self.order is None and columns == list(range(len(m.parts))):
            return m
        cases = np.arange(len(m.load_cases)) if self.order is None else self.order
        if columns == list(range(len(m.parts))):  # (identify's: a take along the load cases, 4x faster)
            taken = np.take(m.points, cases, axis=0)
        else:
            taken = m.points[np.ix_(cases, np.array(columns))]
        points = cast(np.ndarray, OwnedPoints(taken))  # a copy: not copied again
        labels = tuple(m.load_cases[k] for k in cases)
        parts, marks = tuple(m.parts[k] for k in columns), tuple(m.marks[k] for k in columns)
        return Measurement(points, labels, parts, marks, m.reference, m.source, m.notes)

    def fit(self, fit: PoseFit) -> PoseFit:
        return PoseFit(*map(self, _pose_arrays(fit)))

    def fit_back(self, fit: PoseFit) -> PoseFit:
        return PoseFit(*map(self.back, _pose_arrays(fit)))

    def result(self, result: Result, load_cases: tuple[str, ...], estimates: list[JointEstimate]) -> Result:
        """``result``, computed in canonical order, with every per-load-case array in the order of
        ``load_cases`` (the measurement's), as its :attr:`~hardpoints.result.Result.load_cases`."""
        if self.order is None:
            return result
        result.load_cases = load_cases
        for part in result.parts:
            part.mark_residuals_mm = self.back(part.mark_residuals_mm)
        for joint, estimate in zip(result.joints, estimates, strict=True):
            joint.residuals_mm = self.back(joint.residuals_mm)
            joint.trajectory_mm = self.back(joint.trajectory_mm)
            for key in _per_case_extra(estimate):
                joint.extra[key] = self.back(joint.extra[key])
        return result


def _pose_arrays(fit: PoseFit) -> tuple[np.ndarray, ...]:
    """The arrays of ``fit``, in the order :class:`~hardpoints.kinematics.PoseFit` takes them."""
    return fit.R_world_part, fit.t_world_part, fit.residuals, fit.n_marks, fit.fitted


class _Steps:
    """``identify``'s progress: ``step()`` after each step of work, ``progress(done, total)`` told."""

    def __init__(self, progress: Callable[[int, int], None] | None, total: int) -> None:
        self.progress, self.total, self.done = progress, int(total), 0

    def __call__(self) -> None:
        self.done += 1
        if self.progress is not None:
            self.progress(min(self.done, self.total), self.total)


def _check_types(measurement: object, mechanism: object) -> None:
    if not isinstance(measurement, Measurement):
        raise TypeError(
            f"measurement must be a Measurement, got {type(measurement).__name__} {measurement!r}; read the "
            "file first: hp.identify(hp.read_measurement(path), hp.read_mechanism(path))"
        )
    if not isinstance(mechanism, Mechanism):
        raise TypeError(
            f"mechanism must be a Mechanism, got {type(mechanism).__name__} {mechanism!r}; read the file "
            "first: hp.read_mechanism(path)"
        )


def check_monte_carlo_memory(draws: int, load_cases: int, parts: int, joints: int) -> None:
    """Refuse, before any work, more Monte Carlo draws than :data:`MONTE_CARLO_MEMORY_BYTES` holds.

    The estimate, ``draws x load cases x (96 parts + 200 joints)`` bytes, counts the poses of
    every part in every draw (12 float64 each) and each joint's batched re-solve; it was
    measured at 1.4-2.3 kB per draw and load case on the example (5 parts, 7 joints).
    """
    needed = draws * load_cases * (96 * parts + 200 * joints)
    if needed > MONTE_CARLO_MEMORY_BYTES:
        most = MONTE_CARLO_MEMORY_BYTES // max(load_cases * (96 * parts + 200 * joints), 1)
        raise IdentificationError(
            f"monte_carlo = {draws}: {draws} draws of {load_cases} load cases would take about "
            f"{needed / 1e9:.3g} GB of memory, beyond the {MONTE_CARLO_MEMORY_BYTES / 1e9:.3g} GB allowed; "
            f"use at most {most} draws (a few thousand already check the uncertainty to a few percent)"
        )


def _check_given_noise(noise_mm: float, screening: Screening) -> list[str]:
    """Refuse a given noise far below what the fits show; warn of one far above."""
    shown = screening.estimated_noise_mm
    where = f"{shown:.3g} mm, the median of {screening.fits} pose fits"
    if shown > NOISE_DISAGREEMENT * max(noise_mm, NOISE_FLOOR_MM):
        raise IdentificationError(
            f"the given mark noise {noise_mm:g} mm is far below what the pose fits show ({where}): every "
            f"part would fail the bad-mark test; give the real noise of the measurement (at least "
            f"{shown / NOISE_DISAGREEMENT:.2g} mm), or leave it out to estimate it"
        )
    if noise_mm > NOISE_DISAGREEMENT * shown and shown > NOISE_FLOOR_MM:
        return [
            f"the given mark noise {noise_mm:g} mm is {noise_mm / shown:.3g} times what the pose fits show "
            f"({where}): the uncertainties are that much wider, and bad marks that small go unnoticed"
        ]
    return []


def _screening_warnings(
    screening: Screening, load_cases: tuple[str, ...], reference: str, kept: bool
) -> list[str]:
    """One warning per bad mark and run of load cases (a sweep's jump or swap is one line)."""
    out = []
    for o in screening.outliers:
        if o.load_case == reference:
            fate = (
                "kept (--keep-outliers)"
                if kept
                else "its reference coordinates (the part's local ones) are taken from the part's shape over "
                "the other load cases, where it is still used"
            )
            out.append(
                f"mark {o.mark!r} of part {o.part!r} in the reference load case is {o.offset_mm:.3g} mm from "
                f"where the part's other marks put it: {fate}"
            )
    index = {case: k for k, case in enumerate(load_cases)}
    done: set[tuple[str, str, str]] = set()
    for run in screening.runs:
        if run.first == reference and run.count == 1 and run.swapped_with is None:
            continue  # said above
        if (run.part, run.mark, run.first) in done:
            continue  # the partner of a swap said it
        span = index[run.last] - index[run.first] + 1
        count = f"{run.count} load cases" if run.count == span else f"{run.count} of {span} load cases"
        cases = (
            f"load case {run.first!r}" if span == 1 else f"load cases {run.first!r} to {run.last!r} ({count})"
        )
        fate = "left out of " + ("that load case" if span == 1 else "them")
        fate = "kept (--keep-outliers)" if kept else fate
        mark = f"mark {run.mark!r} of part {run.part!r}"
        if run.swapped_with is not None:
            other_part, other_mark = run.swapped_with
            partners = [
                r
                for r in screening.runs
                if (r.part, r.mark) == run.swapped_with and r.swapped_with == (run.part, run.mark)
            ]
            done.update((r.part, r.mark, r.first) for r in partners)
            if not kept and run.exchanged:
                fate = "exchanged back" + (
                    " there" if run.exchanged == run.count else f" in {run.exchanged}, left out of the others"
                )
            out.append(
                f"{mark} and mark {other_mark!r} of part {other_part!r} are swapped (each lies where the "
                f"other should) in {cases}: {fate}"
            )
        else:
            where = f"in load case {run.first!r} is" if span == 1 else f"is wrong in {cases}, up to"
            offset = f"{run.max_offset_mm:.3g} mm"
            out.append(f"{mark} {where} {offset} from where the part's other marks put it: {fate}")
    by_part: dict[str, list[int]] = {}
    for part, case in screening.inconsistent:
        by_part.setdefault(part, []).append(index[case])
    for part, indices in by_part.items():
        where = case_ranges(np.array(sorted(indices)), load_cases)
        fate = "kept (--keep-outliers)" if kept else "the part is dropped there"
        out.append(
            f"the marks of part {part!r} in {where} do not fit a rigid motion and no single mark (nor an "
            f"exchange of two) explains it: {fate}"
        )
    return out


def _of_parts(measurement: Measurement, parts: tuple[str, ...]) -> Measurement:
    """``measurement`` with the parts ``parts`` only, in that order: itself when they are all its
    parts in its order, else a measurement of a copy of their marks (the original is then no longer
    read: :func:`identify_handed` frees it here)."""
    columns = [measurement.part_index(part) for part in parts]
    if columns == list(range(len(measurement.parts))):
        return measurement
    m = measurement
    points = cast(np.ndarray, OwnedPoints(np.take(m.points, columns, axis=1)))  # a copy: not copied again
    marks = tuple(m.marks[k] for k in columns)
    return Measurement(points, m.load_cases, parts, marks, m.reference, m.source, m.notes)


def _part_points(measurement: Measurement, columns: list[int]) -> np.ndarray:
    """The marks (L, P, M, 3) mm of the parts ``columns`` of ``measurement``: its own array, read-only
    and not copied, when they are all its parts in its order (the common case: 48 MB at 100 000 load
    cases of the example), else a copy."""
    if columns == list(range(len(measurement.parts))):
        return measurement.points
    return measurement.points[:, columns]


def fit_part_poses(
    measurement: Measurement,
    parts: tuple[str, ...],
    warnings: list[str],
    used: np.ndarray | None = None,
    fit: PoseFit | None = None,
) -> PoseFit:
    """Poses of ``parts`` in every load case, batched: arrays of shape (L, P, ...).

    The reference pose is the identity and has no residuals (NaN). A part without 3 non-collinear
    marks in the reference load case is an error; in another load case it is dropped with a warning.
    ``fit``: the same fit already made (by the screening), checked and completed instead of redone.
    """
    ref = measurement.reference_index
    if fit is None:
        points = _part_points(measurement, [measurement.part_index(part) for part in parts])
        fit = fit_poses(points[ref][None], points, used=used)
    where = f" in {measurement.source}" if measurement.source else ""
    for k, part in enumerate(parts):
        if not fit.fitted[ref, k]:
            n = int(fit.n_marks[ref, k])
            raise MeasurementError(
                f"part {part!r}{where} has {'only ' if n < 3 else ''}{n} usable marks in the reference load "
                f"case {measurement.reference!r}{' and they are collinear' if n >= 3 else ''}: at least 3 "
                "non-collinear marks are needed to locate a part; measure more marks, or choose another "
                "reference load case"
            )
        dropped = np.flatnonzero(~fit.fitted[:, k])
        for n in sorted(set(fit.n_marks[dropped, k].tolist())):  # a warning per count of usable marks
            n = int(n)
            cases = case_ranges(dropped[fit.n_marks[dropped, k] == n], measurement.load_cases)
            warnings.append(
                f"part {part!r} dropped from {cases}: "
                f"{n} usable marks{' (collinear)' if n >= 3 else ''}, at least 3 non-collinear are needed"
            )
    fit.R_world_part[ref] = np.eye(3)
    fit.t_world_part[ref] = 0.0
    fit.residuals[ref] = np.nan  # the reference marks define the part: no residual there
    return fit


#: Load cases per pass of :func:`estimate_noise` (its arrays bounded at any size).
NOISE_CHUNK = 8192


def estimate_noise(
    fit: PoseFit, points: np.ndarray, used: np.ndarray, *, shape: NoiseShape | None = None
) -> tuple[float, str]:
    """Mark noise (1-sigma per coordinate, mm), pooled over each part's rigid fits to its mean shape:
    no load case is privileged.

    Each part's shape is the mean over the load cases of its used marks seen in its frame (through
    the poses ``fit``, fitted to the reference marks); every pose is fitted again to that shape
    (:func:`~hardpoints.kinematics.fit_poses`), and ``sigma^2 = SSR / dof`` over the residuals of
    those fits, with ``dof = sum_l (3 n_l - 6) - (3 m - 6)`` for each part (``n_l`` marks used in
    load case ``l``, ``m`` in any: the shape's ``3 m`` coordinates less the 6 of its rigid motion,
    which the poses take up). These are the residuals of the free rigid fit, each part's shape and
    poses from every load case (generalized Procrustes), to the rounding: one refit reaches it (a
    second changes the estimate by 4e-13 on the pseudo-McPherson corner). The residuals against the
    reference marks, the estimate before (``SSR / (2 sum (3 n - 6))``), carry the noise of the
    reference load case into every one: on that corner (9 load cases, 4 marks a part, 0.02 mm, 40
    draws) that estimate moved by 6.1% with the reference and scattered by 8.4% between draws, this
    one by 5e-14 (rounding) and 4.5% (``validation/noise_estimate.py``, docs/noise.md).

    With a noise ``shape`` (:class:`~hardpoints.noise.NoiseShape`) the scale ``s`` of the noise
    ``s C C^T``: ``s^2 = sum r^T (C C^T)^-1 r / dof`` at the minimum of that whitened sum, each
    part's shape and poses fitted with every coordinate weighted by its own 1-sigma, in the
    instrument's frame (:func:`~hardpoints.likelihood.free_fits`, from the mean shape's poses): the
    whitened sum of an unweighted fit is no chi-square of ``dof`` degrees of freedom (with 1-sigma
    0.01, 0.02 and 0.04 mm along the axes, it made the scale 18% too large, as the estimate before
    did; ``tests/test_noise.py``). Iterative, so slower than the unweighted fit (about 1 s of CPU per
    10 000 load cases of the example's five parts): a noise model's estimated scale alone takes it.

    Parameters
    ----------
    fit : PoseFit
        The pose fits, shape (L, P): each part's reference marks against its marks.
    points : ndarray, shape (L, P, M, 3), mm
    used : ndarray of bool, shape (L, P, M)
        The marks that count (a mark outside ``fit.fitted`` never does).
    shape : NoiseShape, optional

    Returns
    -------
    sigma : float
        At least :data:`NOISE_FLOOR_MM`.
    how : str
        The degrees of freedom, for the result's ``noise_source``.
    """
    L = len(points)
    used = used & fit.fitted[..., None] & np.isfinite(points).all(axis=-1)
    chunks = [slice(a, min(a + NOISE_CHUNK, L)) for a in range(0, L, NOISE_CHUNK)]
    total = np.zeros(points.shape[1:])  # (P, M, 3): each mark in its part's frame, summed
    count = np.zeros(points.shape[1:3], dtype=int)
    for sl in chunks:
        R, t, u = fit.R_world_part[sl], fit.t_world_part[sl], used[sl]
        local = np.einsum("lpji,lpmj->lpmi", R, np.where(u[..., None], points[sl], 0.0) - t[:, :, None, :])
        total += np.where(u[..., None], local, 0.0).sum(axis=0)
        count += u.sum(axis=0)
    seen = count > 0
    mean = np.where(seen[..., None], total / np.maximum(count, 1)[..., None], np.nan)
    ssr, dof = 0.0, -int((3 * seen.sum(axis=-1) - 6).clip(min=0).sum())
    refits = []
    for sl in chunks:
        refit = fit_poses(mean[None], points[sl], used[sl])
        dof += int(np.where(refit.fitted, 3 * refit.n_marks - 6, 0).sum())
        if shape is None:
            u = used[sl] & refit.fitted[..., None]
            ssr += float(np.sum(np.where(u, refit.residuals, 0.0) ** 2))
        else:
            refits.append(refit)
    if dof <= 0:
        return NOISE_FLOOR_MM, "no redundant marks: taken at the floor of 1e-6 mm"
    if shape is not None:
        ssr = _whitened_minimum(points, used, refits, shape)
    return max(float(np.sqrt(ssr / dof)), NOISE_FLOOR_MM), f"{dof} degrees of freedom"


def _whitened_minimum(
    points: np.ndarray, used: np.ndarray, refits: list[PoseFit], shape: NoiseShape
) -> float:
    """``sum r^T (C C^T)^-1 r`` at its minimum over each part's shape and poses (:func:`estimate_noise`):
    the free rigid fits weighted by ``shape.sigma``, in the instrument's frame (where each mark's
    covariance is diagonal), started from the poses ``refits`` (chunks of load cases, in order).
    Part by part, each with the first load case of its poses as its gauge (no cost depends on it):
    no load case need hold a pose of every part."""
    R = np.concatenate([f.R_world_part for f in refits])
    t = np.concatenate([f.t_world_part for f in refits])
    fitted = np.concatenate([f.fitted for f in refits])
    turn = None if shape.aligned else shape.rotation  # R_measurement_instrument
    if turn is not None:
        points, R, t = points @ turn, turn.T @ R, t @ turn
    used = used & fitted[..., None]
    residuals = np.full(used.shape, np.nan)  # (not read by the free fits: they start at the poses)
    total = 0.0
    for p in np.flatnonzero(fitted.any(axis=0)):
        one = slice(p, p + 1)
        poses = PoseFit(R[:, one], t[:, one], residuals[:, one], used[:, one].sum(axis=-1), fitted[:, one])
        gauge = int(np.flatnonzero(fitted[:, p])[0])
        total += float(
            free_fits(points[:, one], used[:, one], poses, gauge, sigma_mm=shape.sigma[:, one]).cost.sum()
        )
    return total


def _noise_model(
    options: IdentifyOptions,
    points: np.ndarray,
    order: _CaseOrder,
    parts: tuple[str, ...],
    marks: tuple[tuple[str, ...], ...],
) -> tuple[NoiseModel | None, NoiseShape | None, float | None]:
    """The noise model of the options, its shape on the marks ``points`` (L, P, M, 3) mm put in the
    canonical ``order`` (None for a scalar noise: today's path, unchanged to the bit, and no copy of
    the marks) and the scalar noise given (None: estimated)."""
    model = options.noise_model
    if model is None:
        return None, None, options.noise_mm
    if model.is_isotropic:
        return model, None, model.sigma_mm if model.scale == "given" else None
    shape = noise_shape(model, order(points), parts, marks)
    return model, shape, shape.rms_mm if model.scale == "given" else None


def _noise_record(model: NoiseModel | None, noise: float, given: bool) -> dict:
    """The noise model the result records: the model's numbers, and the RMS 1-sigma used (mm)."""
    if model is None:
        model = NoiseModel.isotropic(max(noise, 1e-300), scale="given" if given else "estimated")
        record = model.to_dict()
        record["sigma_mm"] = noise
    else:
        record = model.to_dict()
    record["rms_mm"] = noise
    return record


def _check_parts(measurement: Measurement, mechanism: Mechanism, warnings: list[str]) -> tuple[str, ...]:
    parts = mechanism.parts
    for part in parts:
        if part not in measurement.parts:
            joint = next(j.name for j in mechanism.joints if part in j.parts)
            raise MeasurementError(
                f"part {part!r} of joint {joint!r} is not in {measurement.source or 'the measurement'}; "
                f"the measured parts are {', '.join(repr(p) for p in measurement.parts)}"
            )
    _warn_if_metres(measurement, parts, warnings)
    unused = [p for p in measurement.parts if p not in parts]
    if unused:
        warnings.append(f"measured parts used by no joint: {', '.join(repr(p) for p in unused)}")
    if len(measurement.load_cases) < 2:
        raise MeasurementError(
            f"{measurement.source or 'the measurement'} holds one load case only: joints are found from the "
            "motion between load cases; measure the marks in several load cases"
        )
    return parts


def joint_problem(
    spec: JointSpec,
    measurement: Measurement,
    fit: PoseFit,
    parts: tuple[str, ...],
    noise_mm: float,
    *,
    max_sigma_mm: float = 50.0,
    solver: str = "default",
    marks: dict[str, tuple[np.ndarray, tuple | None]] | None = None,
) -> tuple[RelativeMotion, JointContext]:
    """What the estimator of one joint takes: the motion of S2 seen from S1, and its context.

    Parameters
    ----------
    spec : JointSpec
    measurement : Measurement
    fit : PoseFit
        Poses of ``parts`` from :func:`fit_part_poses`, arrays (L, P, ...).
    parts : tuple of str
        The parts of ``fit``, in its order.
    noise_mm : float
        Mark noise, 1-sigma per coordinate.
    marks : dict, optional
        By part name, its finite reference marks (M, 3) mm and their noise factors
        (:func:`~hardpoints.joints._base.mark_factors`), as :func:`_reference_marks` forms them
        once for every joint; formed here for this joint's parts when not given.
    """
    k1, k2 = parts.index(spec.parts[0]), parts.index(spec.parts[1])
    both = fit.fitted[:, k1] & fit.fitted[:, k2]
    if both.sum() < 3:
        raise IdentificationError(
            f"joint {spec.name!r}: parts {spec.parts[0]!r} and {spec.parts[1]!r} both have a pose in "
            f"{int(both.sum())} load cases (the reference included); at least 3 are needed"
        )
    R_1_2, t_1_2 = relative_motion(
        fit.R_world_part[both, k1],
        fit.t_world_part[both, k1],
        fit.R_world_part[both, k2],
        fit.t_world_part[both, k2],
    )
    labels = measurement.load_cases  # the same tuple where both parts have every pose (memory)
    if not both.all():
        labels = tuple(np.array(labels, dtype=object)[both])
    motion = RelativeMotion(R_1_2, t_1_2, labels, labels.index(measurement.reference))
    if marks is None or any(p not in marks for p in spec.parts):
        marks = _reference_marks(measurement, spec.parts)
    (marks_1, factors_1), (marks_2, factors_2) = (marks[p] for p in spec.parts)
    factors = () if factors_1 is None or factors_2 is None else (factors_1, factors_2)
    context = JointContext(
        parts=spec.parts,
        reference_point=spec.guess if spec.guess is not None else np.vstack([marks_1, marks_2]).mean(axis=0),
        mark_noise_mm=noise_mm,
        marks_1=marks_1,
        marks_2=marks_2,
        max_sigma_mm=max_sigma_mm,
        guess=spec.guess,
        solver=solver,
        factors=factors,
    )
    return motion, context


def _reference_marks(measurement: Measurement, names) -> dict[str, tuple[np.ndarray, tuple | None]]:
    """By part of ``names``: its finite marks (M, 3) mm in the reference load case and their noise
    factors (:func:`~hardpoints.joints._base.mark_factors`: every part's in one call, each as alone;
    None for a part without a finite mark, whose joint's context then fails as it would alone)."""
    ref = measurement.points[measurement.reference_index]
    out: dict[str, tuple[np.ndarray, tuple | None]] = {}
    for name in dict.fromkeys(names):
        marks = ref[measurement.part_index(name)]
        out[name] = (marks[np.isfinite(marks).all(axis=-1)], None)
    finite = [name for name, (marks, _) in out.items() if len(marks)]
    for name, factors in zip(
        finite, mark_factors([out[n][0] for n in finite]) if finite else [], strict=True
    ):
        out[name] = (out[name][0], factors)
    return out


def _monte_carlo_draws(points, used, reference, noise, draws, seed, step, chunk: int = 0, factors=None):
    """Poses of every part for ``draws`` noisy copies, in chunks (a ``step()`` after each); ``factors``
    (L, P, M, 3, 3): the noise's shape (:func:`~hardpoints.uncertainty.monte_carlo_poses`)."""
    if not draws:
        return None
    chunk = chunk or MONTE_CARLO_CHUNK
    rng = np.random.default_rng(seed)
    R, t = [], []
    for start in range(0, draws, chunk):
        size = min(chunk, draws - start)
        R_k, t_k = monte_carlo_poses(points, used, reference, noise, size, rng, factors)
        R.append(R_k)
        t.append(t_k)
        step()
    return np.concatenate(R), np.concatenate(t)


def _warn_if_metres(measurement: Measurement, parts: tuple[str, ...], warnings: list[str]) -> None:
    """Marks a few mm apart on every part: the file is probably in metres (hardpoints reads mm)."""
    ref = measurement.points[measurement.reference_index, [measurement.part_index(p) for p in parts]]
    finite = np.isfinite(ref).all(axis=-1)  # (P, M)
    pairs = finite[:, :, None] & finite[:, None, :]
    distances = np.linalg.norm(ref[:, :, None] - ref[:, None], axis=-1)  # (P, M, M), each part's pairs
    spans = np.where(pairs, distances, -np.inf).max(axis=(1, 2), initial=-np.inf)[finite.sum(axis=-1) >= 2]
    typical = median(spans) if len(spans) else float("inf")
    if typical < 5.0:
        warnings.append(
            f"the marks of a part lie about {typical:.3g} apart: are the coordinates in metres? "
            "hardpoints reads millimetres; convert the file (x 1000)"
        )


def _determination_warnings(joints: list[JointResult]) -> list[str]:
    out = []
    for joint in joints:
        if not joint.well_determined:
            reasons = "; ".join(joint.notes) or "see its notes"
            out.append(f"joint {joint.name!r} is NOT determined by the data: {reasons}")
        else:
            out += [
                f"joint {joint.name!r}: {note}"
                for note in joint.notes
                if "weakly determined" in note or "biases the estimate" in note
            ]
    return out


def _estimate_joint(
    spec: JointSpec,
    measurement: Measurement,
    fit: PoseFit,
    parts: tuple[str, ...],
    noise: float,
    max_sigma_mm: float,
    solver: str,
) -> JointProblem:
    """The nominal estimate of one joint, with what its uncertainty and its verdict need."""
    motion, context = joint_problem(
        spec, measurement, fit, parts, noise, max_sigma_mm=max_sigma_mm, solver=solver
    )
    kind = JOINT_TYPES[spec.type]
    k1, k2 = parts.index(spec.parts[0]), parts.index(spec.parts[1])
    cases = fit.fitted[:, k1] & fit.fitted[:, k2]  # the load cases of `motion`
    return JointProblem(kind, kind.estimate(motion, context), motion, context, cases, (k1, k2), spec.name)


def _estimate_given(
    specs: tuple[JointSpec, ...],
    measurement: Measurement,
    fit: PoseFit,
    parts: tuple[str, ...],
    noise: float,
    max_sigma_mm: float,
    solver: str,
) -> dict[int, JointProblem]:
    """:func:`_estimate_joint` of each joint whose type is given (not chosen from the data), by its
    index in ``specs``, those of a type in batches (:func:`~hardpoints.joints.estimate_joints`: the
    same estimates), on a measurement short enough that all their motions together hold at most
    :data:`~hardpoints.joints.BATCH_ROWS` load-case rows (their time is Python calls; on a long
    one they are formed one by one, as before: memory). Empty otherwise, or when a joint's problem
    cannot be formed (or a type is unknown): the joints one by one then raise its error in their
    order."""
    chosen = [k for k, spec in enumerate(specs) if spec.candidates is None]
    if len(measurement.load_cases) * len(chosen) > BATCH_ROWS or any(
        specs[k].type not in JOINT_TYPES for k in chosen
    ):
        return {}
    marks = _reference_marks(measurement, [p for k in chosen for p in specs[k].parts])
    try:
        formed = [
            joint_problem(
                specs[k],
                measurement,
                fit,
                parts,
                noise,
                max_sigma_mm=max_sigma_mm,
                solver=solver,
                marks=marks,
            )
            for k in chosen
        ]
    except IdentificationError:
        return {}
    kinds = [JOINT_TYPES[specs[k].type] for k in chosen]
    estimates = estimate_joints(kinds, [m for m, _ in formed], [c for _, c in formed])
    out = {}
    for k, kind, (motion, context), estimate in zip(chosen, kinds, formed, estimates, strict=True):
        k1, k2 = parts.index(specs[k].parts[0]), parts.index(specs[k].parts[1])
        cases = fit.fitted[:, k1] & fit.fitted[:, k2]  # the load cases of `motion`
        out[k] = JointProblem(kind, estimate, motion, context, cases, (k1, k2), specs[k].name)
    return out


def _judge_joint(
    problem: JointProblem,
    first: JointUncertainty | None,
    draws: tuple[np.ndarray, np.ndarray] | None,
    measurement: Measurement,
    noise: float,
    gain: np.ndarray | None = None,
) -> JointResult:
    """The verdict on one joint (from its first-order uncertainty), its Monte Carlo check, its result,
    and for an elastic joint the bound on its model error (not with ``uncertainty="none"``: it
    costs as much as the first-order figures; ``gain`` from :func:`first_order`)."""
    kind, estimate, motion, context, cases = (
        problem.kind,
        problem.estimate,
        problem.motion,
        problem.context,
        problem.cases,
    )
    spec_parts = context.parts
    determined, notes = kind.assess(motion, context, estimate, first or JointUncertainty("none", noise))
    if first is not None and _not_computable(first) and determined:
        determined = False
        notes.append(
            f"{_SINGULAR_NOTE}, so the data do not determine this joint; add load cases that move "
            f"{spec_parts[1]} relative to {spec_parts[0]} in more ways"
        )
    monte_carlo = None
    if draws is not None:
        R, t = draws
        k1, k2 = problem.parts
        monte_carlo, shift = sample_uncertainty(
            kind, estimate, context, (R[:, cases, k1], R[:, cases, k2]), (t[:, cases, k1], t[:, cases, k2])
        )
        assert monte_carlo.draws is not None  # a Monte Carlo figure counts its draws
        notes += _bias_notes(shift, first, monte_carlo.draws)
    result = _joint_result(problem, measurement, determined, notes, first, monte_carlo)
    if first is not None:
        bounds = systematic_bound(kind, estimate, motion, context, gain)
        result.systematic_mm, result.axis_systematic_deg = bounds
        result.notes += systematic_notes(result)
    return result


#: The Monte Carlo mean shift is called a bias when it is this unlikely from the draws' noise alone.
BIAS_FALSE_ALARM = 1e-3


def _bias_notes(shift: np.ndarray | None, first: JointUncertainty | None, draws: int) -> list[str]:
    """A note when the Monte Carlo copies' mean shift shows a bias beyond the joint's 1-sigma.

    Without a bias the shift of ``draws`` copies scatters with the covariance divided by
    ``draws``; it is reported when it is both significant (chi-square, 3 degrees of freedom, at
    :data:`BIAS_FALSE_ALARM`) and larger than the 1-sigma ellipsoid.
    """
    if shift is None or first is None or first.covariance_mm2 is None:
        return []
    cov = first.covariance_mm2
    if not np.isfinite(cov).all() or not np.isfinite(shift).all():
        return []
    m2 = float(shift @ np.linalg.pinv(cov) @ shift)
    if m2 <= 1.0 or draws * m2 <= float(chdtri(3, BIAS_FALSE_ALARM)):
        return []
    return [
        f"the Monte Carlo copies move it by {np.linalg.norm(shift):.3g} mm on average, "
        f"{np.sqrt(m2):.1f} times its 1-sigma that way: the noise in the relative motions biases the "
        "estimate (errors in variables; a long sweep with small rotations at tracking noise), by about "
        "that much or more, so its 95% ellipsoid is optimistic that way; less noise or larger rotations "
        "between the load cases shrink it"
    ]


def _joint_result(
    problem: JointProblem,
    measurement: Measurement,
    determined: bool,
    notes: list[str],
    first: JointUncertainty | None,
    monte_carlo: JointUncertainty | None,
) -> JointResult:
    """The joint as the result reports it: per-load-case arrays aligned with all the load cases."""
    estimate, motion, cases = problem.estimate, problem.motion, problem.cases
    n = len(measurement.load_cases)

    def aligned(values: np.ndarray) -> np.ndarray:
        out = np.full((n, *np.shape(values)[1:]), np.nan)
        out[cases] = values
        return out

    residuals = estimate.residuals_mm
    finite = residuals[np.isfinite(residuals)]
    per_case = _per_case_extra(estimate)
    extra = {
        key: aligned(np.asarray(value)) if key in per_case else value for key, value in estimate.extra.items()
    }
    trajectory = (
        np.full((n, 3), np.nan) if estimate.location is None else aligned(motion.points(estimate.location))
    )
    return JointResult(
        name=problem.name,
        type=problem.kind.name,
        parts=problem.context.parts,
        location=estimate.location,
        axis=estimate.axis,
        axis2=estimate.axis2,
        rms_residual_mm=rms(finite),
        max_residual_mm=float(finite.max()) if finite.size else 0.0,
        singular_values=estimate.singular_values,
        well_determined=estimate.well_determined and determined,
        notes=estimate.notes + notes,
        residuals_mm=aligned(residuals),
        trajectory_mm=trajectory,
        extra=extra,
        uncertainty=first,
        monte_carlo=monte_carlo,
    )


def _per_case_extra(estimate: JointEstimate) -> set[str]:
    """The keys of ``estimate.extra`` that hold a value per load case of its motion (a travel)."""
    n = len(estimate.residuals_mm)
    return {key for key, value in estimate.extra.items() if isinstance(value, np.ndarray) and len(value) == n}


def systematic_notes(joint: JointResult) -> list[str]:
    """The model error of an elastic joint, in plain words (none for an ideal joint)."""
    kind = JOINT_TYPES.get(joint.type)
    if joint.systematic_mm is None or kind is None or kind.compliance is None:
        return []
    what = kind.compliance.element
    if not np.isfinite(joint.systematic_mm):
        return [
            f"{what} deflects under load, and no bound on the model error of this location can be computed"
        ]
    axis = (
        ""
        if joint.axis_systematic_deg is None
        else f", that of the axis by {joint.axis_systematic_deg:.2g} deg"
    )
    error = joint.error_95_mm
    within = (
        ""
        if error is None or not np.isfinite(error)
        else f"; counting the mark noise, the true centre lies within {error:.2g} mm of the location (95%)"
    )
    return [
        f"{what} deflects under load, and the part of its deflection that looks like a shift of the "
        f"centre cannot be seen in the motion: from the residual motion (rms {joint.rms_residual_mm:.2g} mm) "
        "and how well the relative rotations separate a deflection from a shift of the centre, the model "
        f"error of the location is bounded by {joint.systematic_mm:.2g} mm{axis}{within}; with the loads, "
        "`hardpoints fit` finds the elastic centre itself"
    ]


def _not_computable(u: JointUncertainty) -> bool:
    """True when a first-order figure came out NaN (singular optimality conditions)."""
    figures = [u.axis_sigma_deg, u.axis2_sigma_deg]
    if u.covariance_mm2 is not None:
        figures.append(float(np.sum(u.covariance_mm2)))
    return any(f is not None and np.isnan(f) for f in figures)


def _uncertainty_warnings(joints: list[JointResult], method: str) -> list[str]:
    """A warning for every joint whose first-order uncertainty could not be computed."""
    if method == "none":
        return []
    return [
        f"joint {j.name!r}: its first-order uncertainty cannot be computed (its optimality conditions are "
        "singular, or the noise makes too much of its information: the data do not determine it); its "
        "figures are null"
        for j in joints
        if j.uncertainty is not None and _not_computable(j.uncertainty)
    ]


def _part_fit(measurement: Measurement, fit: PoseFit, part: str, k: int) -> PartFit:
    residuals = fit.residuals[:, k]
    p = measurement.part_index(part)
    marks = measurement.marks[p]
    finite = residuals[np.isfinite(residuals)]
    return PartFit(
        name=part,
        marks=marks,
        n_load_cases=int(fit.fitted[:, k].sum()),
        rms_fit_residual_mm=rms(finite),
        max_fit_residual_mm=float(finite.max()) if finite.size else 0.0,
        mark_residuals_mm=residuals[:, : len(marks)].copy(),
        reference_marks_mm=measurement.points[measurement.reference_index, p, : len(marks)].copy(),
    )


# ---------------------------------------------------------------------------------- maximum likelihood
def _fitted_by_likelihood(spec: JointSpec) -> bool:
    """The joint's given type is one the maximum likelihood fits (:attr:`JointType.likelihood`, which a
    renamed copy of a type keeps); ``type = "auto"`` is not a type."""
    kind = JOINT_TYPES.get(spec.type)
    return kind is not None and kind.likelihood is not None


@dataclass(eq=False)
class _Pairwise:
    """An ideal joint's pairwise maximum likelihood (:func:`_maximum_likelihood`) solved, its results
    (covariances, verdict, model test) made when first asked, :meth:`fit`: a joint whose fit solved
    together replaces its own needs its estimate alone, ``start`` (measurement frame), the together
    fit's start (:func:`_solve_together`).

    A deferred fit leaves the closed form's estimate in the joint's problem (``pending``), which
    :meth:`problem` replaces where the pairwise fit is kept. Its solve (``solve()``, the
    :class:`~hardpoints.likelihood.SolvedJoint` its results are made from) is made again where they
    are: not held (its per-load-case state, 20 MB a joint at 100 000 load cases) beside the joints
    solved together, which replace it in the common case.

    ``inputs()``: the marks (in the fit's frame), their mask and their noise it was solved from,
    made again from the arrays of :func:`identify` (not held); ``turn``: the fit's frame
    (:func:`_maximum_likelihood`), None for the measurement's; ``free_cost()``: the model test's free
    fits' cost, when the solve did not have it (the parts' shared free fits, made when first read).
    """

    solve: Callable[[], SolvedJoint] | None
    start: JointStart
    inputs: Callable[[], tuple[np.ndarray, np.ndarray, float | np.ndarray]]
    turn: np.ndarray | None
    free_cost: Callable[[], float | None] | None = None
    finished: JointLikelihood | None = None
    pending: bool = False

    def problem(self, problem: JointProblem) -> JointProblem:
        """``problem`` with the pairwise estimate in place of the closed form's (:func:`_estimated`),
        where a deferred fit (``pending``) left it out: put in once, where the fit is kept."""
        if not self.pending:
            return problem
        self.pending = False
        return _estimated(problem, self.start)

    def handed(self) -> JointStart:
        """``start``, handed over to the joints solved together (their start, :func:`_solve_together`):
        the fit keeps its estimate alone, ``start`` without its per-load-case poses (of no load case:
        :meth:`problem` reads its parameters alone), which are then not held beside the together fit
        (80 MB for the example's four joints at 100 000 load cases)."""
        start = self.start
        self.start = replace(
            start, R_world_1=np.empty((0, 3, 3)), t_world_1=np.empty((0, 3)), R_1_2=np.empty((0, 3, 3)),
            t_1_2=np.empty((0, 3)),
        )  # fmt: skip
        return start

    def fit(self) -> JointLikelihood:
        """The pairwise fit's :class:`~hardpoints.likelihood.JointLikelihood`, in the measurement
        frame: :func:`~hardpoints.likelihood.fit_joint`'s, to the bit."""
        if self.finished is None:
            assert self.solve is not None
            solved = self.solve()
            marks, used, sigma = self.inputs()
            free_cost = None if self.free_cost is None else self.free_cost()
            likely = finish_joint(solved, marks, used, sigma_mm=sigma, free_cost=free_cost)
            self.finished = likely if self.turn is None else _turned(likely, self.turn)
        return self.finished


def _maximum_likelihood(
    problem: JointProblem,
    spec: JointSpec,
    points: np.ndarray,
    used: np.ndarray,
    fit: PoseFit,
    free: Callable[[], FreeFits] | None,
    reference: int,
    noise: float,
    noise_given: bool,
    with_covariances: bool,
    shape: NoiseShape | None = None,
    deferred: bool = False,
) -> tuple[JointProblem, _Pairwise]:
    """The joint-constrained maximum likelihood of an ideal joint, started at its closed form and
    at the poses already fitted (``fit``); its covariances only ``with_covariances``. The model
    test's free fit is the parts' own (``free()``, read only when the model test is: a deferred fit's
    when its results are) when both parts have their poses in the same load cases (the joint's), else
    the fit fits its own.

    Returns the problem with the maximum-likelihood estimate in place of the closed form's
    (:func:`_estimated`), and the fit (:class:`_Pairwise`): its results made now; or, ``deferred``
    (a joint the joints solved together may replace: :func:`_deferred_pairwise`), the problem as it
    is and the fit, its estimate put in the problem and its results made where they are kept
    (:meth:`_Pairwise.problem`, :meth:`_Pairwise.fit`).
    The noise is the given one, else estimated from the fit's own residuals (an F test then).
    With a noise ``shape`` each coordinate is weighted by its own 1-sigma, ``noise * shape.sigma``
    along the instrument's axes: the marks are fitted in the instrument's frame (where each mark's
    covariance is diagonal; a rotation of the world moves every reported vector with it and no
    part frame) and the estimate and its covariance turned back (:func:`_turned`).
    """
    k1, k2 = problem.parts
    start, guess, near = problem.estimate.params, spec.guess, problem.context.reference_point
    sigma: float | np.ndarray = noise
    turn = None
    if shape is not None:
        sigma = noise * shape.sigma[:, [k1, k2]]
        if not shape.aligned:
            turn = shape.rotation  # R_measurement_instrument: the marks in the instrument's frame
            start = _turned_params(start, turn.T)
            guess = None if guess is None else turn.T @ guess
            near = turn.T @ near

    def inputs() -> tuple[np.ndarray, np.ndarray, float | np.ndarray]:
        marks = points[:, [k1, k2]]
        return (marks if turn is None else marks @ turn), used[:, [k1, k2]], sigma

    assert problem.kind.likelihood is not None  # (an ideal type: the caller checked)
    marks, pair_used, _ = inputs()
    options: dict[str, Any] = {
        "sigma_mm": sigma,
        "reference": reference,
        "noise": "given" if noise_given else "estimated",
        "start": start,
        "guess": guess,
        "near": near,
        "parts": spec.parts,
        "covariances": with_covariances,
    }
    # the shared free fits weigh every coordinate alike: with a noise shape the fit makes its own
    shared = shape is None and free is not None and np.array_equal(fit.fitted[:, k1], fit.fitted[:, k2])
    if deferred:
        free_cost = None
        if shared:
            assert free is not None
            options["free_cost"] = float("nan")  # (the model test's, given when finished)
            free_cost = functools.partial(_free_cost, free, fit, k1, k2)
        kind = problem.kind.likelihood

        def solve() -> SolvedJoint:  # the same solve of the same arrays, to the bit
            marks, pair_used, _ = inputs()
            return solve_joint(kind, marks, pair_used, poses=_pair_poses(fit, k1, k2, turn), **options)

        first = solve_joint(kind, marks, pair_used, poses=_pair_poses(fit, k1, k2, turn), **options).start
        estimated = first if turn is None else _turned_start(first, turn)
        return problem, _Pairwise(solve, estimated, inputs, turn, free_cost, pending=True)
    options["free_cost"] = _free_cost(free, fit, k1, k2) if shared else None
    options["poses"] = _pair_poses(fit, k1, k2, turn)
    likely = fit_joint(problem.kind.likelihood, marks, pair_used, **options)
    if turn is not None:
        likely = _turned(likely, turn)
    pair = _Pairwise(None, _start_of(likely), inputs, turn, None, likely)
    return _estimated(problem, pair.start), pair


def _estimated(problem: JointProblem, start: JointStart) -> JointProblem:
    """``problem`` with the pairwise maximum-likelihood estimate ``start`` (measurement frame) in
    place of the closed form's, described on the same relative motion (its residuals, singular
    values and notes, one more when the fit did not converge)."""
    estimate = problem.kind.describe(start.params, problem.motion, problem.context)
    if not start.converged:
        estimate.notes.append(
            f"the maximum-likelihood fit did not converge in {start.iterations} iterations: the "
            "estimate is where it stopped"
        )
    return replace(problem, estimate=estimate)


def _start_of(likely: JointLikelihood) -> JointStart:
    """A pairwise fit's estimate alone, the fields of :class:`~hardpoints.likelihood.JointStart`."""
    return JointStart(
        likely.params, likely.shapes, likely.R_world_1, likely.t_world_1, likely.R_1_2, likely.t_1_2,
        likely.iterations, likely.converged,
    )  # fmt: skip


def _together_groups(
    names: list[str], pairs: list[tuple[int, int]], ideal: list[int], fit: PoseFit, parts: tuple[str, ...]
) -> list[tuple[list[int], str | None]]:
    """The joints ``ideal`` (indices into ``names``, the joints' names, and ``pairs``, their parts'
    indices into ``parts``) grouped by connected parts (the part graph of those joints), each group
    in the joints' order, the groups in the order of their first joint; those of two joints or more,
    each with why it cannot be solved together (:func:`_why_pairwise`), None when it can."""
    root: dict[int, int] = {}

    def find(p: int) -> int:
        while root.setdefault(p, p) != p:
            p = root[p]
        return p

    for k in ideal:
        a, b = (find(p) for p in pairs[k])
        root[max(a, b)] = min(a, b)
    groups: dict[int, list[int]] = {}
    for k in ideal:
        groups.setdefault(find(pairs[k][0]), []).append(k)
    return [
        (group, _why_pairwise(names, pairs, group, fit, parts)) for group in groups.values() if len(group) > 1
    ]


def _why_pairwise(
    names: list[str], pairs: list[tuple[int, int]], group: list[int], fit: PoseFit, parts: tuple[str, ...]
) -> str | None:
    """Why the ideal joints ``group`` (connected by their parts) cannot be solved together, or None."""
    members = sorted({p for k in group for p in pairs[k]})
    named = ", ".join(repr(names[k]) for k in group)
    if len(group) != len(members) - 1:
        return (
            f"the ideal joints {named} form a loop (their parts {', '.join(parts[p] for p in members)}): "
            "the likelihood solved together takes a tree of ideal joints (a loop's closure would be a "
            "constraint, not modelled); the pairwise fit is kept"
        )
    fitted = fit.fitted[:, members]
    if not (fitted == fitted[:, :1]).all():
        return (
            f"the parts {', '.join(parts[p] for p in members)} of the ideal joints {named} do not have their "
            "poses in the same load cases: they are not solved together (the likelihood solved together "
            "takes the load cases where every part has a pose); the pairwise fit is kept"
        )
    return None


def _deferred_pairwise(mechanism: Mechanism, parts: tuple[str, ...], fit: PoseFit) -> set[int] | None:
    """The joints whose pairwise maximum likelihood the joints solved together may replace (those of
    the groups :func:`_solve_together` solves): their pairwise results are made only if read
    (:class:`_Pairwise`); None: every one's, when a joint's type is chosen by the data (the groups
    then known only once chosen)."""
    if any(spec.candidates is not None for spec in mechanism.joints):
        return None
    names = [spec.name for spec in mechanism.joints]
    pairs = [(parts.index(spec.parts[0]), parts.index(spec.parts[1])) for spec in mechanism.joints]
    ideal = [k for k, spec in enumerate(mechanism.joints) if _fitted_by_likelihood(spec)]
    return {
        k for group, why in _together_groups(names, pairs, ideal, fit, parts) if why is None for k in group
    }


def _solve_together(
    problems: list[JointProblem],
    pairwise: list[_Pairwise | None],
    likelihoods: list[JointLikelihood | None],
    points: np.ndarray,
    used: np.ndarray,
    fit: PoseFit,
    parts: tuple[str, ...],
    reference: int,
    noise: float,
    noise_given: bool,
    with_covariances: bool,
    shape: NoiseShape | None,
) -> None:
    """The ideal joints whose pairwise maximum likelihood ran (``pairwise``), re-estimated together
    where they form a tree (:func:`hardpoints.likelihood.fit_mechanism`, started from the pairwise
    estimates): each such joint's problem replaced in place (``problems``) and its fit solved together
    set (``likelihoods``, None for a joint that keeps its pairwise fit); a group that cannot be solved
    together keeps its pairwise fits, with a note on each joint saying why. A joint not determined
    together (by the profile, the mechanism's: where it does not close, or the together information
    less its noise-made excess is singular; by the share, its own above ``NOISE_SHARE``) but
    determined pairwise keeps its pairwise fit, with a note (:func:`_kept_pairwise_note`).

    The marks are weighed as :func:`_maximum_likelihood` weighs them: with a noise ``shape``, each
    coordinate by ``noise * shape.sigma``, fitted in the instrument's frame and turned back.
    """
    ideal = [k for k, alone in enumerate(pairwise) if alone is not None]
    names, pairs = [problem.name for problem in problems], [problem.parts for problem in problems]
    for group, why in _together_groups(names, pairs, ideal, fit, parts):
        members = sorted({p for k in group for p in problems[k].parts})
        marks = points if members == list(range(points.shape[1])) else points[:, members]  # no copy of all
        sigma: float | np.ndarray = noise if shape is None else noise * shape.sigma[:, members]
        turn = None if shape is None or shape.aligned else shape.rotation
        if turn is not None:
            marks = marks @ turn
        near = {
            problems[k].name: problems[k].context.reference_point @ (np.eye(3) if turn is None else turn)
            for k in group
        }
        joints = [
            IdealJoint(problems[k].name, cast(str, problems[k].kind.likelihood),
                       (parts[problems[k].parts[0]], parts[problems[k].parts[1]]))
            for k in group
        ]  # fmt: skip
        together = None
        if why is None:
            handed: list[dict[str, JointStart]] = [{}]  # the starts, handed over: released once read
            for k in group:
                alone = pairwise[k]
                assert alone is not None
                first = alone.handed()
                handed[0][problems[k].name] = first if turn is None else _turned_start(first, turn.T)
                del first
            try:
                together = fit_mechanism(
                    marks, used[:, members], parts=[parts[p] for p in members], joints=joints,
                    sigma_mm=sigma, reference=reference, start=handed.pop(), near=near,
                    noise="given" if noise_given else "estimated", covariances=with_covariances,
                )  # fmt: skip
            except (MechanismError, MeasurementError, IdentificationError) as error:
                why = f"the ideal joints could not be solved together ({error}); the pairwise fit is kept"
        for k in group:
            problem, alone = problems[k], pairwise[k]
            assert alone is not None
            if together is None:
                problems[k] = problem = alone.problem(problem)
                problem.estimate.notes.append(str(why))
                continue
            likely = together.joints[problem.name]
            others = ", ".join(repr(problems[o].name) for o in group if o != k)
            if not likely.determined and alone.fit().determined:
                problems[k] = problem = alone.problem(problem)
                problem.estimate.notes.append(_kept_pairwise_note(likely, others))
                continue
            if turn is not None:
                likely = _turned(likely, turn)
            estimate = problem.kind.describe(likely.params, problem.motion, problem.context)
            estimate.notes.append(
                f"solved together with {others} (one maximum likelihood of the tree of ideal joints on the "
                f"parts {', '.join(parts[p] for p in members)}: each part's shape and pose shared by its "
                "joints)"
            )
            if not likely.converged:
                estimate.notes.append(
                    f"the maximum-likelihood fit of the joints solved together did not converge in "
                    f"{likely.iterations} iterations: the estimate is where it stopped"
                )
            problems[k], likelihoods[k] = replace(problem, estimate=estimate), likely


def _open_profile(verdict: Verdict) -> str:
    """Why a profiled verdict (:func:`~hardpoints.likelihood._verdict.profile_verdict`) is not
    determined, as the end of a sentence: its interval open, or the information along its axis
    grown beyond :data:`~hardpoints.likelihood._verdict.PROFILE_GROWTH` on the way."""
    if verdict.growth > PROFILE_GROWTH:
        return (
            f"is far from quadratic: the information along that axis grows {verdict.growth:.1f}-fold "
            f"within the interval, more than {PROFILE_GROWTH:.0f}-fold, too far from the quadratic that "
            "the calibration of its rise assumes for the interval to be taken"
        )
    return f"does not close a 95% interval within {PROFILE_STEPS[-1]:.0f} of its sigmas on both sides"


def _kept_pairwise_note(likely: JointLikelihood, others: str) -> str:
    """Why a joint the data determine pairwise keeps its pairwise fit rather than the together one
    (``validation/noise_excess.py --together``: so kept, its 95% regions hold the truth as the
    pairwise ones do, and more joints are determined): with the share's verdict, its share solved
    together; with the profile's (the mechanism's, :func:`~hardpoints.likelihood.fit_mechanism`), its
    together profile along its weakest axis does not close, or the together information less its
    noise-made excess was singular."""
    share = likely.noise_share
    if likely.profile is not None and likely.profile.profiled and not likely.profile.determined:
        made = "its likelihood along its weakest axis " + _open_profile(likely.profile)
    elif likely.profile is not None:
        made = "the information less its noise-made excess singular"
    else:
        made = "the noise of the fitted per-load-case motions makes " + (
            "an excess larger than the information itself"
            if not share < 1
            else f"{100 * share:.0f}% of its information, more than {100 * NOISE_SHARE:.0f}%"
        )
    return (
        f"solved together with {others}, {made} (not determined together); its pairwise fit, which the "
        "data determine, is kept (the other joints are solved together, this joint's noise-made information "
        "left in theirs)"
    )


def _choose_type(
    spec: JointSpec,
    measurement: Measurement,
    points: np.ndarray,
    used: np.ndarray,
    fit: PoseFit,
    parts: tuple[str, ...],
    free: FreeFits | None,
    noise: float,
    noise_given: bool,
    shape: NoiseShape | None,
    rng: np.random.Generator,
) -> tuple[JointSpec, TypeSelection]:
    """The type of a joint given as candidates (``type = "auto"``), chosen by maximum likelihood
    (:func:`hardpoints.selection.select_joint_type`), whatever the estimator: the choice needs a
    likelihood, the joint is then estimated as if its type had been given. The marks are weighed as
    :func:`_maximum_likelihood` weighs them (a noise ``shape``: in the instrument's frame)."""
    assert spec.candidates is not None
    motion, context = joint_problem(spec, measurement, fit, parts, noise)
    k1, k2 = parts.index(spec.parts[0]), parts.index(spec.parts[1])
    marks, guess, near = points[:, [k1, k2]], spec.guess, context.reference_point
    sigma: float | np.ndarray = noise
    turn = None
    if shape is not None:
        sigma = noise * shape.sigma[:, [k1, k2]]
        if not shape.aligned:
            turn = shape.rotation
            marks = marks @ turn
            guess = None if guess is None else turn.T @ guess
            near = turn.T @ near
    data = PairMarks(
        marks, used[:, [k1, k2]], sigma, measurement.reference_index,
        "given" if noise_given else "estimated", spec.parts, guess, near, _pair_poses(fit, k1, k2, turn),
        None if shape is not None else _free_cost(free, fit, k1, k2),
    )  # fmt: skip
    selection, _ = select_joint_type(
        spec.candidates, data, motion.R_1_2, motion.reference, context.rotation_noise_rad, rng=rng
    )
    return JointSpec(spec.name, selection.chosen, spec.parts, spec.guess, spec.export_name), selection


def _free_cost(
    free: FreeFits | Callable[[], FreeFits] | None, fit: PoseFit, k1: int, k2: int
) -> float | None:
    """The free fits' cost of parts ``k1`` and ``k2`` over the joint's load cases, if ``free`` (or
    ``free()``) has it."""
    if free is None or not np.array_equal(fit.fitted[:, k1], fit.fitted[:, k2]):
        return None
    if callable(free):
        free = free()
    return float(free.cost[k1] + free.cost[k2])


def _pair_poses(fit: PoseFit, k1: int, k2: int, turn: np.ndarray | None = None) -> PoseFit:
    """The poses of parts ``k1`` and ``k2`` of ``fit`` (L, P, ...), as a fit of shape (L, 2, ...); with
    ``turn`` (R_measurement_instrument), in the instrument's frame, as the marks ``marks @ turn`` are:
    the local coordinates (the reference marks, in the measurement frame) turn too, so
    ``R -> turn^T R turn`` and ``t -> turn^T t``."""
    pair = [k1, k2]
    R, t = fit.R_world_part[:, pair], fit.t_world_part[:, pair]
    if turn is not None:
        R, t = turn.T @ R @ turn, t @ turn
    return PoseFit(R, t, fit.residuals[:, pair], fit.n_marks[:, pair], fit.fitted[:, pair])


def _turned_params(params, Q: np.ndarray):
    """``params`` with every vector of the reporting frame (location, axes, a line's point) turned by Q."""
    turn = lambda v: None if v is None else v @ Q.T  # noqa: E731
    extra = {
        name: turn(v) if isinstance(v, np.ndarray) and v.ndim == 2 and v.shape[-1] == 3 else v
        for name, v in params.extra.items()
    }
    return replace(params, location=turn(params.location), axis=turn(params.axis), axis2=turn(params.axis2),
                   extra=extra)  # fmt: skip


def _turned(likely: JointLikelihood, Q: np.ndarray) -> JointLikelihood:
    """A maximum-likelihood fit made in a frame turned by ``Q^T``, in the measurement frame again: the
    reporting-frame vectors and poses turned by ``Q``, their covariance by ``Q`` on each 3-block; what is
    in the part frames (shapes, the joint in them, the relative motions) is the same."""
    covariance = likely.covariance  # None: fitted without its covariances
    if covariance is not None:
        T = np.kron(np.eye(len(covariance.names)), Q)
        covariance = replace(covariance, matrix=T @ covariance.matrix @ T.T)
    (R1, t1), (R2, t2) = likely.part_to_report
    profile = likely.profile
    if profile is not None:
        profile = replace(profile, axis=Q @ profile.axis)
    return replace(
        likely,
        profile=profile,
        params=_turned_params(likely.params, Q),
        start=_turned_params(likely.start, Q),
        covariance=covariance,
        part_to_report=((Q @ R1, Q @ t1), (Q @ R2, Q @ t2)),
        R_world_1=Q @ likely.R_world_1,
        t_world_1=likely.t_world_1 @ Q.T,
    )


def _turned_start(start: JointStart, Q: np.ndarray) -> JointStart:
    """A pairwise estimate made in a frame turned by ``Q^T``, in the measurement frame again, as
    :func:`_turned` turns its fit: its joint and S1's poses turned by ``Q``."""
    return replace(
        start, params=_turned_params(start.params, Q), R_world_1=Q @ start.R_world_1,
        t_world_1=start.t_world_1 @ Q.T,
    )  # fmt: skip


def _likelihood_uncertainty(problem: JointProblem, likely: JointLikelihood) -> JointUncertainty:
    """The inverse information at the maximum-likelihood estimate, as the joint's uncertainty."""
    noise = problem.context.mark_noise_mm * (likely.noise_factor if likely.noise == "estimated" else 1.0)
    assert likely.covariance is not None  # fitted with its covariances (uncertainty="first_order")
    return summarise_covariance(
        "first_order", noise, problem.kind, problem.estimate, likely.covariance.matrix
    )


def _report_likelihood(joint: JointResult, likely: JointLikelihood, with_sigma: bool) -> None:
    """What the maximum likelihood adds to a joint's result: the joint in its parts' frames, the
    model test (and a note when it rejects the joint type)."""
    joint.estimator = "maximum_likelihood"
    in_parts = []
    for k, (part, params) in enumerate(zip(joint.parts, likely.part_params, strict=True)):
        name = f"location_{k + 1}"
        sigma = None
        covariance = likely.part_covariance
        if with_sigma and params.location is not None and covariance is not None and name in covariance.names:
            # its principal 1-sigma, largest first (NaN where the information is singular)
            sigma = JointUncertainty("first_order", 0.0, covariance.block(name)).sigma_mm
        in_parts.append(
            JointInPart(
                part=part,
                location=None if params.location is None else params.location[0],
                axis=None if params.axis is None else params.axis[0],
                axis2=None if params.axis2 is None else params.axis2[0],
                sigma_mm=sigma,
            )
        )
    joint.in_part_frames = (in_parts[0], in_parts[1])
    if with_sigma:
        joint.notes = _noise_share_notes(joint, likely)
    test = likely.model_test
    joint.model_test = JointModelTest(
        test.distribution,
        test.statistic,
        test.dof,
        test.dof_free,
        test.p_value,
        test.false_alarm,
        test.rejected,
    )
    if test.rejected:
        # the misfit per constrained coordinate, in mark noises (1: what the noise explains)
        misfit = np.sqrt(max(test.cost - test.cost_free, 0.0) / max(test.dof, 1))
        joint.notes.append(
            f"the motion is not that of an ideal {joint.type} joint: its maximum-likelihood fit leaves "
            f"{misfit:.2g} times the mark noise per coordinate it constrains, against free rigid fits of "
            f"{joint.parts[0]} and {joint.parts[1]} (p = {test.p_value:.2g}, {test.distribution} test, "
            f"{test.dof} degrees of freedom): its 95% region is a lower bound; is it another joint type, or "
            "elastic?"
        )


#: A determined joint's note says how much of its information was noise above this noise share.
NOTED_NOISE_SHARE = 0.2

_SINGULAR_NOTE = (
    "the first-order uncertainty cannot be computed: the estimate's optimality conditions are singular"
)

#: How a note on a covariance corrected for its noise-made information ends.
_CORRECTED_NOTE = "its sigma is from the rest (the information at the truth, estimated)"


def _noise_share_notes(joint: JointResult, likely: JointLikelihood) -> list[str]:
    """The joint's notes with what the verdict of its maximum-likelihood fit (with its covariances)
    says: how much of its information the noise made, when its covariance is corrected for it
    substantially (and, with the profile verdict, that its sigma along its weakest axis is the
    profile's); when the verdict leaves the joint undetermined, why, in place of the note on
    singular optimality conditions (docs/likelihood.md, "The verdict along the weakest axis")."""
    share, notes = likely.noise_share, list(joint.notes)
    made = (
        f"the noise of the fitted per-load-case motions makes {100 * share:.0f}% of the maximum-likelihood "
        "information along some combination of the joint's unknowns"
    )
    profiled = likely.profile is not None and share > PROFILE_FLOOR
    if likely.determined and share > NOTED_NOISE_SHARE:
        if profiled:
            made += (
                "; its sigma along its weakest axis is from the profile of the likelihood there (every other "
                "unknown re-optimised, the rise calibrated by the noise-made excess of the information "
                "along it); elsewhere"
            )
        notes.append(f"{made}; {_CORRECTED_NOTE}" if not profiled else f"{made} {_CORRECTED_NOTE}")
        return notes
    if likely.determined or joint.well_determined:
        return notes
    if likely.profile is not None and not likely.profile.determined:
        why = (
            f"the likelihood along the weakest axis of the joint's {likely.profile.name}, "
            "every other unknown re-optimised and its rise calibrated by the noise-made excess of the "
            f"information along the way, {_open_profile(likely.profile)}"
        )
        if np.isfinite(share):
            why += f" ({made})"
    elif likely.profile is None and share > NOISE_SHARE:
        why = (
            f"{made} ("
            + (
                "an excess larger than the information itself"
                if share >= 1
                else f"more than {100 * NOISE_SHARE:.0f}%: too little of it is the data's"
            )
            + ")"
        )
    else:
        return notes
    notes = [note for note in notes if not note.startswith(_SINGULAR_NOTE)]
    notes.insert(
        0,
        f"{why}, so the data do not determine this joint; add load cases that move "
        f"{joint.parts[1]} relative to {joint.parts[0]} in more ways",
    )
    return notes


def _noise_warnings(joint: JointResult) -> list[str]:
    """A warning for a determined joint whose covariance was corrected for its noise-made information."""
    return [f"joint {joint.name!r}: {note}" for note in joint.notes if note.endswith(_CORRECTED_NOTE)]


def _model_warnings(joint: JointResult) -> list[str]:
    """A warning for a joint whose model test rejects its type."""
    if joint.model_test is None or not joint.model_test.rejected:
        return []
    return [f"joint {joint.name!r}: {joint.notes[-1]}"]
