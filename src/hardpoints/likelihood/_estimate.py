"""The pairwise joint-constrained maximum-likelihood estimate, its covariance and its model test."""

from __future__ import annotations

import functools
import inspect
from dataclasses import dataclass, replace

import numpy as np

from .._stats import chdtrc, fdtrc
from ..errors import IdentificationError, MeasurementError
from ..geometry import rotvecs_from_matrices
from ..joints import JOINT_TYPES, JointContext, Params
from ..joints._motions import (
    ML_TYPES,
    MOTIONS,
    JointMotion,
    canonical_motion,
    coordinates_from_relative,
    exp_rotations,
    frames_from_params,
    params_from_vectors,
    part_vectors,
    report_vectors,
    sign_axes,
)
from ..kinematics import PoseFit, fit_poses
from ..kinematics import relative_motion as relative_motion_of_poses
from ._model import Problem, State, in_part_frames, jacobian_blocks, part_frames, predict, relative_motion
from ._solver import (
    CONVERGENCE,
    NormalEquations,
    Solution,
    block_equations,
    block_normal_equations,
    blocked_information,
    case_blocks,
    evaluate,
    noise_information,
    reduced_information,
    solve,
    step_scales,
)
from ._verdict import Information, Verdict, profile_verdict

__all__ = [
    "FALSE_ALARM",
    "NOISE_SHARE",
    "VERDICTS",
    "corrected_information",
    "ParamsCovariance",
    "ModelTest",
    "JointLikelihood",
    "CramerRao",
    "fit_joint",
    "solve_joint",
    "finish_joint",
    "JointStart",
    "SolvedJoint",
    "cramer_rao_bound",
]

#: False-alarm rate of the model test (the joint type rejected although it is right).
FALSE_ALARM = 1e-3

#: The reduced information is singular (the joint not determined) when its smallest eigenvalue,
#: scaled to a unit diagonal, is below this.
SINGULAR_INFORMATION = 1e-12

#: The joint is not determined when, along some direction of its unknowns, more than this share of
#: the information at the estimate is made by the noise of the per-load-case unknowns
#: (:func:`~._solver.noise_information`). Below it the covariance inverts the rest
#: (:func:`corrected_information`). Measured (``validation/noise_excess.py``, docs/likelihood.md):
#: on a tracking sweep whose joint the truth's bound leaves undetermined (259 mm) the share is 0.82
#: to 0.97 (10% to 90%) and above 0.8 the corrected regions hold its truth in a quarter to a half
#: of the draws; up to 0.7 no draw of it is called determined, and on the paper's load cases the
#: corrected 95% regions of the draws called determined hold the truth in 96.6% of them.
NOISE_SHARE = 0.7

#: Finite-difference step of the reported quantities, relative to each unknown's scale.
_FD_STEP = 6e-6

_NOISE_CHOICES = ("given", "estimated")

#: The verdicts of :func:`fit_joint`: the corrected profile of the likelihood along the weakest
#: axis (the default, :func:`~._verdict.profile_verdict`), or the noise share at the estimate.
VERDICTS = ("profile", "share")


# ---------------------------------------------------------------------------------- results
@dataclass(frozen=True, eq=False)
class ParamsCovariance:
    """The covariance of a set of reported 3-vectors, taken together.

    Attributes
    ----------
    names : tuple of str
        The vectors, in order (``location``, ``axis``, ``axis2``; in the part frames the same
        with ``_1`` or ``_2``, and ``rotation_1_2``, the rotation vector of a prismatic joint's
        relative rotation about its estimate, rad).
    matrix : ndarray, shape (3 n, 3 n)
        mm^2 for locations, rad^2 for axes (a unit vector: rank 2), mm rad across. NaN when the
        data do not determine the joint.
    """

    names: tuple[str, ...]
    matrix: np.ndarray

    def block(self, name: str, other: str | None = None) -> np.ndarray:
        """The (3, 3) covariance of ``name`` (with ``other``: their cross-covariance)."""
        i = self.names.index(name)
        j = i if other is None else self.names.index(other)
        return self.matrix[3 * i : 3 * i + 3, 3 * j : 3 * j + 3]


@dataclass(frozen=True, eq=False)
class ModelTest:
    """Does the joint explain the data? Its ML cost against the free rigid fits of its two parts.

    Under the joint model, ``statistic`` follows a chi-square law with ``dof`` degrees of freedom
    (noise given) or an F law with ``(dof, dof_free)`` (noise estimated from the free fits).

    Attributes
    ----------
    cost, cost_free : float
        ``sum ((predicted - measured) / sigma)^2`` of the joint fit and of the free fits.
    dof, dof_free : int
        The difference of the two fits' degrees of freedom; the free fits' own.
    distribution : {"chi2", "F"}
    statistic : float
        ``cost - cost_free`` (chi2), or ``((cost - cost_free) / dof) / (cost_free / dof_free)`` (F).
    p_value : float
    false_alarm : float
    rejected : bool
        ``p_value < false_alarm``: the data are not those of this joint type.
    """

    cost: float
    cost_free: float
    dof: int
    dof_free: int
    distribution: str
    statistic: float
    p_value: float
    false_alarm: float
    rejected: bool


@dataclass(frozen=True, eq=False)
class JointLikelihood:
    """The joint-constrained maximum-likelihood estimate of one joint (see the package docstring).

    Per-load-case arrays have one row per load case given (NaN where a load case was left out:
    a part with fewer than 3 usable marks there).

    Attributes
    ----------
    kind : str
    params : Params
        The joint in the reporting frame (the global frame of the reference load case), a batch
        of one, as the closed-form estimators report it.
    part_params : tuple of Params
        The joint in S1's and in S2's part frame (:func:`~._model.part_frame`): what does not
        depend on the reference load case. See :func:`hardpoints.joints._motions.part_vectors`.
    covariance : ParamsCovariance or None
        Of ``params`` (``location``, ``axis``, ``axis2`` as the type has them): the inverse of the
        information at the estimate less its noise-made excess (:func:`corrected_information`: the
        information at the truth, estimated), through S1's pose in the reference load case with its
        correlation; with ``verdict="profile"`` (the default), its variance along the location's
        weakest axis is the profile's (:func:`~._verdict.profile_verdict`). None when not asked for
        (``fit_joint(..., covariances=False)``).
    part_covariance : ParamsCovariance or None
        Of ``part_params``, jointly.
    shapes : tuple of ndarray, shapes (M, 3), mm
        Each part's marks in its part frame (NaN for a mark used in no load case).
    part_to_report : tuple of (ndarray (3, 3), ndarray (3,))
        ``(R_report_part, t_report_part)`` for S1 and S2: their poses in the reference load case.
    R_world_1 : ndarray, shape (L, 3, 3)
    t_world_1 : ndarray, shape (L, 3), mm
        S1's part frame in each load case's world frame.
    R_1_2 : ndarray, shape (L, 3, 3)
    t_1_2 : ndarray, shape (L, 3), mm
        The motion of S2 seen from S1, between their part frames.
    coordinates : ndarray, shape (L, k)
        Joint coordinates relative to the reference load case (``coordinate_names``): angles
        (rad), slides (mm); a free rotation as the rotation vector of ``R_1_2[l] R_1_2[ref]^T``.
    coordinate_names : tuple of str
    residuals_mm : ndarray, shape (L, 2, M), mm
        Distance of each used mark from its ML position (NaN where not used).
    cases : ndarray of bool, shape (L,)
        The load cases in the likelihood.
    reference : int
    cost : float
        ``sum ((predicted - measured) / sigma)^2``.
    dof : int
        Used coordinates minus free unknowns (the gauge removed).
    noise_factor : float
        ``sqrt(cost / dof)``: the ratio of the noise the residuals show to the given sigma.
    noise_mm : float or None
        ``noise_factor * sigma`` for a scalar sigma.
    noise : {"given", "estimated"}
        Which noise the covariances use.
    determined : bool
        With ``verdict="profile"`` (the default): False when the likelihood along the weakest axis
        of the location, every other unknown re-optimised and its rise calibrated by the
        noise-made excess of the information along the way (:func:`~._verdict.calibrated_rise`),
        does not close a 95% interval within 8 of its uncorrected sigmas on both sides
        (:func:`~._verdict.profile_verdict`). With
        ``verdict="share"``: False when the information less its noise-made excess is singular, or
        when along some direction more than :data:`NOISE_SHARE` of the information is made by the
        noise of the per-load-case unknowns (``noise_share``). The covariances are then NaN.
    noise_share : float
        The largest share, over the directions of the unknowns, of the information at the
        estimate that the noise of the per-load-case unknowns makes
        (:func:`~._solver.noise_information`, with the noise the covariances use: the given one,
        or the estimated one with ``noise="estimated"``): near 0 when the motions themselves
        determine the joint; near 1 where only the noise of an unexcited motion seems to (NaN when
        singular).
        The covariances are from the rest of the information.
    model_test : ModelTest
    iterations : int
    converged : bool
    start : Params
        The closed-form start (reporting frame of the reference marks).
    profile : Verdict or None
        With ``verdict="profile"`` (and not ``cost_only``): the verdict along the location's weakest
        axis (:func:`~._verdict.profile_verdict`; its ``axis`` in the reporting frame of the fit),
        which :func:`~._mechanism.fit_mechanism` takes as the joint's verdict solved together.
        None with ``verdict="share"``.
    """

    kind: str
    params: Params
    part_params: tuple[Params, Params]
    covariance: ParamsCovariance | None
    part_covariance: ParamsCovariance | None
    shapes: tuple[np.ndarray, np.ndarray]
    part_to_report: tuple[tuple[np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray]]
    R_world_1: np.ndarray
    t_world_1: np.ndarray
    R_1_2: np.ndarray
    t_1_2: np.ndarray
    coordinates: np.ndarray
    coordinate_names: tuple[str, ...]
    residuals_mm: np.ndarray
    cases: np.ndarray
    reference: int
    cost: float
    dof: int
    noise_factor: float
    noise_mm: float | None
    noise: str
    determined: bool
    model_test: ModelTest
    iterations: int
    converged: bool
    start: Params
    noise_share: float = float("nan")
    profile: Verdict | None = None


@dataclass(frozen=True, eq=False)
class CramerRao:
    """The Cramer-Rao bound of a joint at given parameters (the inverse information there).

    Attributes
    ----------
    params, part_params : Params
        The given joint, reported as :class:`JointLikelihood` reports an estimate.
    covariance, part_covariance : ParamsCovariance
    determined : bool
    """

    params: Params
    part_params: tuple[Params, Params]
    covariance: ParamsCovariance
    part_covariance: ParamsCovariance
    determined: bool


# ---------------------------------------------------------------------------------- inputs
def _motion_of(kind: str) -> JointMotion:
    if kind not in ML_TYPES:
        raise IdentificationError(
            f"joint type {kind!r} has no maximum-likelihood fit; the ideal types have one: "
            f"{', '.join(ML_TYPES)} (elastic joints and struts deflect: their error is model error, "
            "not noise)"
        )
    return MOTIONS[kind]


def _check_marks(
    points: np.ndarray, used: np.ndarray | None, sigma_mm: float | np.ndarray, parts: tuple[str, str]
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Marks (L, 2, M, 3), the used mask (L, 2, M) (finite marks only) and sigma (L, 2, M, 3)."""
    points = np.asarray(points, dtype=float)
    if points.ndim != 4 or points.shape[1] != 2 or points.shape[3] != 3:
        raise MeasurementError(
            f"the marks of {parts[0]!r} and {parts[1]!r} must have shape (load cases, 2, marks, 3), "
            f"got {points.shape}"
        )
    finite = np.isfinite(points).all(axis=-1)
    if used is None:
        used = finite
    else:
        used = np.asarray(used, dtype=bool)
        if used.shape != points.shape[:3]:
            raise MeasurementError(
                f"used must have shape {points.shape[:3]} (load cases, 2, marks), got {used.shape}"
            )
        used = used & finite
    try:
        sigma = np.broadcast_to(np.asarray(sigma_mm, dtype=float), points.shape)
    except ValueError:
        raise MeasurementError(
            f"sigma_mm of shape {np.shape(sigma_mm)} does not broadcast to the marks' {points.shape} "
            "(load cases, 2, marks, 3): give a scalar, one per axis (3,), or per mark (L, 2, M, 1)"
        ) from None
    bad = used & ~((sigma > 0) & np.isfinite(sigma)).all(axis=-1)
    if bad.any():
        l, p, m = np.argwhere(bad)[0]
        raise MeasurementError(
            f"sigma_mm of mark {m} of part {parts[p]!r} in load case {l} is {sigma[l, p, m].tolist()}: "
            "each used coordinate needs a positive, finite 1-sigma noise (mm)"
        )
    return points, used, sigma


def _closed_form_start(
    kind: str,
    points: np.ndarray,
    used: np.ndarray,
    sigma: np.ndarray,
    reference: int,
    parts: tuple[str, str],
    start: Params | None,
    guess: np.ndarray | None,
    poses: PoseFit | None = None,
):
    """Today's estimate: poses fitted to the reference marks, the relative motion, the closed form.

    ``poses``: the poses already fitted (each part's reference marks against its marks), the
    start in place of a fit of its own.

    Returns the kept load cases (L,), the active marks (2, M), the shapes (closed-form frames,
    (M, 3) each, NaN for inactive marks), S1's poses and the relative motion over the kept load
    cases, and the closed-form joint.
    """
    L = len(points)
    if not 0 <= reference < L:
        raise IdentificationError(f"reference load case {reference} is not one of the {L} load cases")
    local = np.where(used[reference][..., None], points[reference], np.nan)  # (2, M, 3)
    fit = fit_poses(local[None], points, used) if poses is None else _checked_poses(poses, points.shape[0])
    cases = fit.fitted[:, 0] & fit.fitted[:, 1]
    for p in (0, 1):
        if not fit.fitted[reference, p]:
            raise MeasurementError(
                f"part {parts[p]!r} has {int(fit.n_marks[reference, p])} usable marks in the reference load "
                f"case {reference} (or they are collinear): at least 3 non-collinear are needed; choose "
                "another reference load case"
            )
    if cases.sum() < 3:
        raise IdentificationError(
            f"parts {parts[0]!r} and {parts[1]!r} both have a pose in {int(cases.sum())} load cases (the "
            "reference included); at least 3 are needed"
        )
    R_w, t_w = fit.R_world_part[cases], fit.t_world_part[cases]  # (Lk, 2, ...)
    kept_used = used[cases]
    # Each mark in its part's frame: its reference coordinates, else the mean over the load cases.
    seen = np.einsum("lpji,lpmj->lpmi", R_w, points[cases] - t_w[:, :, None, :])
    seen = np.where(kept_used[..., None], seen, 0.0)
    count = kept_used.sum(axis=0)
    mean = seen.sum(axis=0) / np.maximum(count, 1)[..., None]
    shapes = np.where(used[reference][..., None], local, np.where(count[..., None] > 0, mean, np.nan))
    active = count > 0
    for p in (0, 1):
        if active[p].sum() < 3:
            raise MeasurementError(f"part {parts[p]!r} has fewer than 3 marks used in any load case")
    R_1_2, t_1_2 = relative_motion_of_poses(R_w[:, 0], t_w[:, 0], R_w[:, 1], t_w[:, 1])
    ref = int(cases[:reference].sum())
    if start is None:
        marks = [local[p][np.isfinite(local[p]).all(axis=-1)] for p in (0, 1)]
        near = np.vstack(marks).mean(axis=0) if guess is None else np.asarray(guess, dtype=float)
        context = JointContext(
            parts=parts,
            reference_point=near,
            mark_noise_mm=float(np.sqrt(np.mean(sigma[used] ** 2))),
            marks_1=marks[0],
            marks_2=marks[1],
            guess=None if guess is None else np.asarray(guess, dtype=float),
        )
        start = JOINT_TYPES[kind].solve(R_1_2[None], t_1_2[None], context)
    return cases, active, shapes, (R_w[:, 0], t_w[:, 0]), (R_1_2, t_1_2), ref, start


def _checked_poses(poses: PoseFit, n_cases: int) -> PoseFit:
    if poses.R_world_part.shape != (n_cases, 2, 3, 3) or poses.fitted.shape != (n_cases, 2):
        raise IdentificationError(
            f"poses must be the fits of both parts in each of the {n_cases} load cases (R_world_part of "
            f"shape ({n_cases}, 2, 3, 3)), got {poses.R_world_part.shape}"
        )
    return poses


def initial_state(
    motion: JointMotion,
    shapes: tuple[np.ndarray, np.ndarray],
    R_world_1: np.ndarray,
    t_world_1: np.ndarray,
    R_1_2: np.ndarray,
    t_1_2: np.ndarray,
    params: Params,
    reference: int,
) -> State:
    """The state of the likelihood at given poses, relative motions and joint (closed-form frames).

    The joint frames come from ``params`` (:func:`~hardpoints.joints._motions.frames_from_params`)
    and the joint coordinates of each load case are those nearest its relative motion.
    """
    J1, o1, J2, o2 = frames_from_params(motion, params, R_1_2, t_1_2, reference)
    M_R = J1.T @ R_1_2 @ J2
    M_t = (t_1_2 + np.einsum("lij,j->li", R_1_2, o2) - o1) @ J1
    Q, s = coordinates_from_relative(motion, M_R, M_t)
    return State(shapes, J1, o1, J2, o2, R_world_1.copy(), t_world_1.copy(), Q, s)


def _problem(motion: JointMotion, points, used, sigma, cases, active) -> Problem:
    y, w = [], []
    for p in (0, 1):
        u = used[cases, p][:, active[p]]  # (one part's load cases taken, not every part's copied)
        y.append(np.where(u[..., None], points[cases, p][:, active[p]], 0.0))
        w.append(np.where(u[..., None], 1.0 / sigma[cases, p][:, active[p]], 0.0))
    return Problem(motion, (y[0], y[1]), (w[0], w[1]))


# ---------------------------------------------------------------------------------- covariances
def _flatten(vectors: dict[str, np.ndarray], nominal: dict[str, np.ndarray]) -> np.ndarray:
    """Vectors (each (..., 3), or (..., 3, 3)) in one array (..., q): axes with the sign of the
    nominal, a rotation as its rotation vector relative to the nominal."""
    out = []
    for name, v in vectors.items():
        if v.shape[-2:] == (3, 3):
            out.append(rotvecs_from_matrices(nominal[name].T @ v))
        elif "axis" in name:
            out.append(np.where((v @ nominal[name] < 0)[..., None], -v, v))
        else:
            out.append(v)
    return np.concatenate(out, axis=-1)


def _reported(motion: JointMotion, state: State, near: np.ndarray) -> tuple[dict, dict]:
    """Part-frame and reporting-frame vectors of a state of one load case (the reference)."""
    parts = part_vectors(motion, state.J1, state.o1, state.J2, state.o2)
    R_M, t_M = canonical_motion(motion, state.Q, state.s)
    report = report_vectors(motion, state.J1, state.o1, R_M[0], t_M[0], state.R[0], state.t[0], near)
    return parts, report


def _inverse(S: np.ndarray) -> tuple[bool, np.ndarray]:
    """``S^-1`` and whether ``S`` is regular (scaled to a unit diagonal, smallest eigenvalue)."""
    d = np.sqrt(np.maximum(np.diag(S), 1e-300))
    scaled = S / np.outer(d, d)
    if not np.all(np.isfinite(scaled)) or np.linalg.eigvalsh(scaled)[0] < SINGULAR_INFORMATION:
        return False, np.full_like(S, np.nan)
    return True, np.linalg.inv(scaled) / np.outer(d, d)


#: :func:`report_jacobians`' result: the part-frame vectors' names and Jacobian, then the reporting
#: frame's.
ReportJacobians = tuple[tuple[tuple[str, ...], np.ndarray], tuple[tuple[str, ...], np.ndarray]]


def _covariances(
    problem: Problem,
    state: State,
    neq: NormalEquations,
    bases: tuple[np.ndarray, np.ndarray],
    reference: int,
    near: np.ndarray,
    scale: float,
    information: tuple[np.ndarray, np.ndarray] | None = None,
    jacobians: ReportJacobians | None = None,
) -> tuple[ParamsCovariance, ParamsCovariance, bool]:
    """Covariances of the reported quantities: the inverse information propagated to first order.

    The joint covariance of the global unknowns ``g`` and of the reference load case's own
    ``x_r`` follows from the elimination: ``cov(g) = S^-1``, ``cov(x_r, g) = -X_r S^-1``,
    ``cov(x_r) = H_rr^-1 + X_r S^-1 X_r^T``. The reported quantities are gauge-free functions of
    those unknowns (re-expressed in the part frames); their Jacobian is taken by central
    differences, every step at once (:func:`_moved`). ``information``: ``reduced_information(neq)``,
    ``jacobians``: :func:`report_jacobians` of the same arguments, when already computed.
    """
    S, X = reduced_information(neq) if information is None else information
    determined, C_gg = _inverse(S)
    C = _joint_covariance(neq, X, C_gg, reference) * scale
    n_g = len(C_gg)
    if jacobians is None:
        jacobians = report_jacobians(problem, state, bases, reference, near)
    (names_p, G_p), (names_r, G_r) = jacobians
    part_cov = ParamsCovariance(names_p, G_p[:, :n_g] @ C[:n_g, :n_g] @ G_p[:, :n_g].T)
    report_cov = ParamsCovariance(names_r, G_r @ C @ G_r.T)
    return report_cov, part_cov, determined


def _joint_covariance(neq: NormalEquations, X: np.ndarray, C_gg: np.ndarray, reference: int) -> np.ndarray:
    """The covariance (n_g + n_l, n_g + n_l) of the global unknowns and the reference load case's
    own, from the global ones' ``C_gg`` (see :func:`_covariances`), in units of the given noise."""
    X_r = X[reference]
    H_rr_inv = np.linalg.inv(neq.H_ll[reference])
    C_rg = -X_r @ C_gg
    return np.block([[C_gg, C_rg.T], [C_rg, H_rr_inv + X_r @ C_gg @ X_r.T]])


def report_jacobians(
    problem: Problem,
    state: State,
    bases: tuple[np.ndarray, np.ndarray],
    reference: int,
    near: np.ndarray,
    global_only: bool = False,
) -> ReportJacobians:
    """The Jacobians of the reported vectors with respect to the unknowns, by central differences.

    Returns
    -------
    (names_p, G_p), (names_r, G_r) : tuple of str, ndarray (3 q, n_g + n_l)
        The part-frame vectors (:func:`~hardpoints.joints._motions.part_vectors`, which depend on
        the global unknowns alone) and the reporting frame's, with respect to the global unknowns
        ``g`` and the reference load case's own (``x_r``), in that order (a unit vector in
        radians, a rotation as its rotation vector); with ``global_only``, the global unknowns'
        columns alone (3 q, n_g), the load case's unknowns not moved.
    """
    motion = problem.motion
    n_g = sum(b.shape[-1] for b in bases) + len(motion.free)
    one = state.case(reference)
    nominal_parts, nominal_report = _reported(motion, one, near)
    g_scale, x_scale = step_scales(problem, state, n_g)
    steps = _FD_STEP * np.concatenate([g_scale, x_scale])
    n = len(steps)
    deltas = np.concatenate([np.diag(steps), -np.diag(steps)])  # every unknown moved up, then down
    if global_only:
        steps, n = steps[:n_g], n_g
        deltas = np.concatenate([deltas[:n_g], deltas[len(deltas) // 2 : len(deltas) // 2 + n_g]])
    J1, o1, J2, o2, R_M, t_M, R, t = _moved(motion, one, bases, deltas[:, :n_g], deltas[:, n_g:])
    values_p = _flatten(part_vectors(motion, J1, o1, J2, o2), nominal_parts)  # (2 n, q)
    values_r = _flatten(report_vectors(motion, J1, o1, R_M, t_M, R, t, near), nominal_report)
    G_p = ((values_p[:n] - values_p[n:]) / (2 * steps[:, None])).T
    G_r = ((values_r[:n] - values_r[n:]) / (2 * steps[:, None])).T
    return (tuple(nominal_parts), G_p), (tuple(nominal_report), G_r)


def _moved(
    motion: JointMotion, one: State, bases: tuple[np.ndarray, np.ndarray], dg: np.ndarray, dx: np.ndarray
) -> tuple[np.ndarray, ...]:
    """A batch of steps from one load case's state, each re-expressed in its part frames.

    :func:`~._model.retract` and :func:`~._model.in_part_frames` of ``one`` (a batch of one load
    case) by each of P steps ``dg`` (P, n_g), ``dx`` (P, n_l), vectorised over the steps.

    Returns
    -------
    J1, o1, J2, o2 : ndarray, shapes (P, 3, 3), (P, 3) mm, (P, 3, 3), (P, 3) mm
        The joint frames in the moved part frames.
    R_M, t_M : ndarray, shapes (P, 3, 3), (P, 3) mm
        The canonical motion of the moved joint coordinates.
    R, t : ndarray, shapes (P, 3, 3), (P, 3) mm
        S1's moved part frame in the load case's world frame.
    """
    N1, N2 = bases
    n1, n2 = N1.shape[-1], N2.shape[-1]
    theta = np.zeros((len(dg), 12))
    theta[:, list(motion.free)] = dg[:, n1 + n2 :]
    shape1 = one.shapes[0] + np.einsum("mij,pj->pmi", N1, dg[:, :n1])
    shape2 = one.shapes[1] + np.einsum("mij,pj->pmi", N2, dg[:, n1 : n1 + n2])
    J1, J2 = one.J1 @ exp_rotations(theta[:, 0:3]), one.J2 @ exp_rotations(theta[:, 6:9])
    o1, o2 = one.o1 + theta[:, 3:6] @ one.J1.T, one.o2 + theta[:, 9:12] @ one.J2.T
    R, t = one.R[0] @ exp_rotations(dx[:, :3]), one.t[0] + dx[:, 3:6]
    Q, dq = one.Q, dx[:, 6:]
    if motion.rotation:
        assert Q is not None
        Q = Q[0] @ exp_rotations(dq[:, :3])
        dq = dq[:, 3:]
    s = one.s[0] + dq
    (m1, V1), (m2, V2) = part_frames(shape1), part_frames(shape2)
    V1t, V2t = np.swapaxes(V1, 1, 2), np.swapaxes(V2, 1, 2)
    R_M, t_M = canonical_motion(motion, Q, s)
    return (
        V1t @ J1,
        np.einsum("pij,pj->pi", V1t, o1 - m1),
        V2t @ J2,
        np.einsum("pij,pj->pi", V2t, o2 - m2),
        R_M,
        t_M,
        R @ V1,
        t + np.einsum("pij,pj->pi", R, m1),
    )


def _default_near(motion: JointMotion, state: State, reference: int) -> np.ndarray:
    """The centroid of both parts' marks in the reference load case (reporting frame)."""
    y1, y2 = predict(motion, state.case(reference))
    return np.concatenate([y1[0], y2[0]]).mean(axis=0)


def _report_params(motion: JointMotion, state: State, reference: int, near: np.ndarray):
    parts, report = _reported(motion, state.case(reference), near)
    parts, report = sign_axes(motion, parts), sign_axes(motion, report)
    return params_from_vectors(report), (params_from_vectors(parts, "_1"), params_from_vectors(parts, "_2"))


# ---------------------------------------------------------------------------------- the estimate
def fit_joint(
    kind: str,
    points: np.ndarray,
    used: np.ndarray | None = None,
    *,
    sigma_mm: float | np.ndarray,
    reference: int = 0,
    noise: str = "given",
    start: Params | None = None,
    guess: np.ndarray | None = None,
    near: np.ndarray | None = None,
    parts: tuple[str, str] = ("S1", "S2"),
    max_iterations: int = 100,
    tolerance: float = CONVERGENCE,
    poses: PoseFit | None = None,
    covariances: bool = True,
    free_cost: float | None = None,
    noise_correction: bool = True,
    max_noise_share: float = NOISE_SHARE,
    cost_only: bool = False,
    verdict: str = "profile",
) -> JointLikelihood:
    """The joint-constrained maximum-likelihood estimate of one joint from the marks of its two parts.

    Minimises, over both parts' shapes ``a_p``, S1's world pose and the joint coordinates in
    every load case, and the joint's parameters::

        sum_{l, p, m used} | (y[l, p, m] - predicted[l, p, m]) / sigma[l, p, m] |^2

    (every coordinate an observation with independent Gaussian noise; predictions in
    :mod:`._model`), starting from the closed-form estimate. No load case is exact: the
    reference load case only chooses the reporting frame.

    Parameters
    ----------
    kind : str
        One of :data:`hardpoints.joints._motions.ML_TYPES`.
    points : array_like, shape (L, 2, M, 3), mm
        Marks of S1 (``[:, 0]``) and S2 (``[:, 1]``) in the world frame of each load case; NaN
        where not measured (a part with fewer marks is padded with NaN).
    used : array_like of bool, shape (L, 2, M), optional
        The marks that take part (missing marks and the screening's left-out samples drop out).
        Default: the finite ones. A load case where either part has fewer than 3 usable,
        non-collinear marks is left out.
    sigma_mm : float or array_like, broadcastable to (L, 2, M, 3), mm
        1-sigma noise of each coordinate, in the measurement frame: a scalar, one per axis (3,),
        per mark (L, 2, M, 1), ...
    reference : int
        The reference load case: the reporting frame is S1's estimated pose there (the global
        frame of that load case) and the closed-form start is computed from its marks.
    noise : {"given", "estimated"}
        The covariances use ``sigma_mm`` as given, or scaled by the noise the residuals show
        (``noise_factor``); the model test is then an F test.
    start : Params, optional
        A joint to start from instead of the closed-form estimate, in the closed-form estimators'
        convention (the frame of the reference load case).
    guess : array_like, shape (3,), mm, optional
        The user's guess, as for the closed form (it picks the point of an axis there).
    near : array_like, shape (3,), mm, optional
        The reported point of an axis is the one nearest this (reporting frame); default the
        centroid of both parts' estimated marks in the reference load case, else ``guess``.
    parts : tuple of str
        Names of S1 and S2, for the messages.
    max_iterations : int
    tolerance : float
        The iterations stop when the next step would move the estimate by at most this fraction
        of its standard deviation, in the metric of its information (:func:`~._solver.solve`).
        0 iterates to the rounding.
    poses : PoseFit, optional
        Both parts' poses fitted to their marks of the reference load case, shape (L, 2, ...)
        (:func:`hardpoints.kinematics.fit_poses` of ``points[reference]`` against ``points``):
        the start, instead of fitting them again (what ``identify`` has already fitted).
    covariances : bool
        False: skip the covariances (``covariance`` and ``part_covariance`` are None), for an
        estimate without its uncertainty.
    free_cost : float, optional
        The cost of the free rigid fits of both parts over the same load cases and marks (the
        sum of their :func:`~._free.free_fits`), for the model test; default: fitted here. NaN, with
        the noise given: not fitted, the model test's statistic and p-value NaN (a refit whose
        test is not read).
    noise_correction : bool
        True: the covariances invert the information at the estimate less its noise-made excess
        (:func:`corrected_information`: the information at the truth, estimated). False: the
        information at the estimate as it is, for comparison (``validation/noise_excess.py``).
    max_noise_share : float
        With ``noise_correction`` and ``verdict="share"``, the joint is not determined (NaN
        covariances) when ``noise_share`` exceeds this (default :data:`NOISE_SHARE`; ``inf``:
        whenever ``S - excess`` is regular).
    verdict : {"profile", "share"}
        With ``noise_correction``: whether the joint is determined, from the corrected profile of
        the likelihood along the weakest axis of the location (the default,
        :func:`~._verdict.profile_verdict`: it does not depend on where the estimate went along
        that axis; its sigma there is the profile's, the other directions keep ``S - excess``; a
        joint whose noise share is at most :data:`~._verdict.PROFILE_FLOOR` is judged on ``S -
        excess`` without a profile), or from the noise share at the estimate (not determined above
        ``max_noise_share``, else ``inv(S - excess)``). Measured side by side in
        ``validation/noise_excess.py --verdicts`` (docs/likelihood.md): on the paper's load cases
        the share's determined draws are those whose estimate wandered far along that axis (their
        errors there 1.40 times their sigmas, 89.8% within 1.96 sigma); the profile's are honest
        (0.80, 96.4%), and fewer (37% of the draws, against 49%). The profile costs about twice
        the fit where the share exceeds the floor.
    cost_only : bool
        True: a refit whose estimate and cost alone are read (the parametric bootstrap of
        :mod:`hardpoints.selection`): no covariances and no noise-made information
        (``covariance`` and ``part_covariance`` None, ``noise_share`` NaN, ``determined`` from
        the information at the estimate as it is).

    Returns
    -------
    JointLikelihood
    """
    solved, checked, solution = _solved(
        kind, points, used, sigma_mm, reference, noise, start, guess, near, parts, max_iterations, tolerance,
        poses, covariances, free_cost, noise_correction, max_noise_share, cost_only, verdict,
    )  # fmt: skip
    return _finished(solved, *checked, sigma_mm, solution)


@dataclass(frozen=True, eq=False)
class JointStart:
    """A pairwise fit's estimate alone (:func:`solve_joint`), what
    :func:`~._mechanism.fit_mechanism` starts from: the fields of the same names of the
    :class:`JointLikelihood` that :func:`finish_joint` makes of it (the same arrays).

    Attributes
    ----------
    params : Params
    shapes : tuple of ndarray, shapes (M, 3), mm
    R_world_1 : ndarray, shape (L, 3, 3)
    t_world_1 : ndarray, shape (L, 3), mm
    R_1_2 : ndarray, shape (L, 3, 3)
    t_1_2 : ndarray, shape (L, 3), mm
    iterations : int
    converged : bool
    """

    params: Params
    shapes: tuple[np.ndarray, np.ndarray]
    R_world_1: np.ndarray
    t_world_1: np.ndarray
    R_1_2: np.ndarray
    t_1_2: np.ndarray
    iterations: int
    converged: bool


@dataclass(frozen=True, eq=False)
class SolvedJoint:
    """A pairwise fit solved (:func:`solve_joint`), its results not computed yet: what
    :func:`finish_joint` needs besides the marks, which it takes again (not held here: the
    problem's weighted marks are the largest arrays of the fit). ``start``: the estimate."""

    start: JointStart
    kind: str
    reference: int
    options: dict
    cases: np.ndarray
    active: np.ndarray
    ref: int
    closed_form: Params
    state: State
    cost: float
    bases: tuple[np.ndarray, np.ndarray]
    near: np.ndarray
    free_cost: float
    part_params: tuple[Params, Params]
    coordinates: np.ndarray


def solve_joint(
    kind: str, points: np.ndarray, used: np.ndarray | None = None, *, sigma_mm: float | np.ndarray, **options
) -> SolvedJoint:
    """:func:`fit_joint`'s estimate, solved, without its results (covariances, verdict, model
    test, residuals): ``finish_joint(solve_joint(kind, points, used, sigma_mm=s, **options),
    points, used, sigma_mm=s)`` is ``fit_joint(kind, points, used, sigma_mm=s, **options)``, to
    the bit. For a fit whose results may not be read (``identify``'s pairwise fits, the start of
    the joints solved together): its :attr:`SolvedJoint.start` alone is the start.

    Parameters
    ----------
    kind, points, used, sigma_mm
        As for :func:`fit_joint`.
    **options
        :func:`fit_joint`'s keyword arguments.

    Returns
    -------
    SolvedJoint
    """
    arguments = _fit_joint_signature().bind(kind, points, used, sigma_mm=sigma_mm, **options)
    arguments.apply_defaults()  # fit_joint's defaults, the only ones
    return _solved(**arguments.arguments)[0]  # (its problem and equations released)


@functools.cache
def _fit_joint_signature() -> inspect.Signature:
    """:func:`fit_joint`'s signature (its parameters and their defaults), read once."""
    return inspect.signature(fit_joint)


def finish_joint(
    solved: SolvedJoint,
    points: np.ndarray,
    used: np.ndarray | None = None,
    *,
    sigma_mm: float | np.ndarray,
    free_cost: float | None = None,
) -> JointLikelihood:
    """The results of a pairwise fit solved by :func:`solve_joint`: its :class:`JointLikelihood`,
    :func:`fit_joint`'s.

    Parameters
    ----------
    solved : SolvedJoint
    points : array_like, shape (L, 2, M, 3), mm
    used : array_like of bool, shape (L, 2, M), optional
    sigma_mm : float or array_like, broadcastable to (L, 2, M, 3), mm
        The marks, their mask and their noise that ``solved`` was solved from, given again.
    free_cost : float, optional
        The model test's free fits' cost (as :func:`fit_joint` takes it), in place of the one
        ``solved`` was solved with (a placeholder, NaN, when it was not known yet).

    Returns
    -------
    JointLikelihood
    """
    if free_cost is not None:
        solved = replace(solved, free_cost=float(free_cost))
    return _finished(solved, *_check_marks(points, used, sigma_mm, solved.options["parts"]), sigma_mm)


def _solved(
    kind: str,
    points: np.ndarray,
    used: np.ndarray | None,
    sigma_mm: float | np.ndarray,
    reference: int,
    noise: str,
    start: Params | None,
    guess: np.ndarray | None,
    near: np.ndarray | None,
    parts: tuple[str, str],
    max_iterations: int,
    tolerance: float,
    poses: PoseFit | None,
    covariances: bool,
    free_cost: float | None,
    noise_correction: bool,
    max_noise_share: float,
    cost_only: bool,
    verdict: str,
) -> tuple[SolvedJoint, tuple[np.ndarray, np.ndarray, np.ndarray], Solution]:
    """:func:`fit_joint` to its estimate (:func:`solve_joint`); the marks, their mask and their
    noise as checked (:func:`_check_marks`); the solver's solution. Every argument is
    :func:`fit_joint`'s, given: its defaults are :func:`fit_joint`'s own alone
    (:func:`solve_joint` binds its options to :func:`fit_joint`'s signature)."""
    motion = _motion_of(kind)
    if noise not in _NOISE_CHOICES:
        raise IdentificationError(f"noise must be one of {', '.join(_NOISE_CHOICES)}, got {noise!r}")
    if verdict not in VERDICTS:
        raise IdentificationError(f"verdict must be one of {', '.join(VERDICTS)}, got {verdict!r}")
    points, used, sigma = _check_marks(points, used, sigma_mm, parts)
    cases, active, shapes, (R_w1, t_w1), (R_1_2, t_1_2), ref, start = _closed_form_start(
        kind, points, used, sigma, int(reference), parts, start, guess, poses
    )
    own = (shapes[0][active[0]], shapes[1][active[1]])
    problem = _problem(motion, points, used, sigma, cases, active)
    state = initial_state(motion, own, R_w1, t_w1, R_1_2, t_1_2, start, ref)
    solution = solve(problem, state, max_iterations, tolerance)
    if free_cost is None:
        free_problem = _problem(MOTIONS["free"], points, used, sigma, cases, active)
        free_state = initial_state(MOTIONS["free"], own, R_w1, t_w1, R_1_2, t_1_2, start, ref)
        free_cost = solve(free_problem, free_state, max_iterations, tolerance).cost
    state = solution.state
    if near is None:
        near = _default_near(motion, state, ref) if guess is None else np.asarray(guess, dtype=float)
    near = np.asarray(near, dtype=float)
    params, part_params = _report_params(motion, state, ref, near)
    per_case = _per_case(motion, state, cases, ref)
    joint_start = JointStart(
        params,
        tuple(_padded(state.shapes[p], active[p]) for p in (0, 1)),  # type: ignore[arg-type]
        per_case["R_world_1"],
        per_case["t_world_1"],
        per_case["R_1_2"],
        per_case["t_1_2"],
        solution.iterations,
        solution.converged,
    )
    options = {
        "noise": noise, "parts": parts, "covariances": covariances, "noise_correction": noise_correction,
        "max_noise_share": max_noise_share, "cost_only": cost_only, "verdict": verdict,
    }  # fmt: skip
    solved = SolvedJoint(
        joint_start, kind, int(reference), options, cases, active, ref, start, state, solution.cost,
        solution.bases, near, float(free_cost), part_params, per_case["coordinates"],
    )  # fmt: skip
    return solved, (points, used, sigma), solution


def _finished(
    solved: SolvedJoint,
    points: np.ndarray,
    used: np.ndarray,
    sigma: np.ndarray,
    sigma_mm: float | np.ndarray,
    solution: Solution | None = None,
) -> JointLikelihood:
    """The :class:`JointLikelihood` of ``solved``, from its marks, mask and noise as checked
    (``sigma_mm`` as given, for ``noise_mm``): :func:`finish_joint`. ``solution``: the solver's, when
    still held (:func:`fit_joint`), else made again from the marks (the same problem, the same
    normal equations at the estimate)."""
    kind, cases, active, ref, state, cost, near = (
        solved.kind, solved.cases, solved.active, solved.ref, solved.state, solved.cost, solved.near,
    )  # fmt: skip
    noise, covariances, noise_correction, max_noise_share, cost_only, verdict = (
        solved.options[key]
        for key in ("noise", "covariances", "noise_correction", "max_noise_share", "cost_only", "verdict")
    )
    motion = _motion_of(kind)
    if solution is None:
        problem = _problem(motion, points, used, sigma, cases, active)
        # the normal equations at the estimate, as the solver's last iteration evaluated them
        solution = Solution(
            state, cost, solved.bases, solved.start.iterations, solved.start.converged, problem,
            block_equations(problem, state, solved.bases),
        )  # fmt: skip
    problem = solution.problem
    n_shapes = sum(b.shape[-1] for b in solution.bases)
    n_unknowns = n_shapes + len(motion.free) + problem.n_cases * (6 + motion.size)
    n_free = n_shapes + problem.n_cases * 12
    dof = problem.n_observations - n_unknowns
    dof_free = problem.n_observations - n_free
    factor = float(np.sqrt(cost / dof)) if dof > 0 else float("nan")
    scale = 1.0 if noise == "given" else factor**2
    covariance: ParamsCovariance | None = None
    part_covariance: ParamsCovariance | None = None
    # block by block of load cases: the information, and the reference load case's own blocks
    S = blocked_information(solution.equations, case_blocks(problem.n_cases))
    one_problem = problem.block(slice(ref, ref + 1))
    at_reference = block_normal_equations(jacobian_blocks(one_problem, state.case(ref), solution.bases))
    judged: Verdict | None = None
    jacobians: ReportJacobians | None = None  # at the estimate's reference load case, when needed
    if cost_only:
        share, truth_information = float("nan"), S
    else:
        # The per-load-case unknowns' noise is the covariances' (``scale`` times the given sigma's):
        # the excess, the information's (1 / sigma^2) times the noise's variance, scales with it.
        excess = scale * noise_information(problem, state, solution.bases, None, S, solution.equations)
        share = _noise_share(S, excess)
        if not noise_correction:
            truth_information = S
        elif verdict == "share":
            truth_information = corrected_information(S, excess, share, max_noise_share)
        else:
            # the profile is not blocked: it takes the whole normal equations, built again here
            neq = solution.normal
            at = Information(state, neq, solution.bases, S, reduced_information(neq)[1], excess, share)
            jacobians = report_jacobians(one_problem, state.case(ref), solution.bases, 0, near)
            judged = profile_verdict(problem, at, ref, near, scale, jacobians[1])
            truth_information = judged.information
    if covariances and not cost_only:
        covariance, part_covariance, determined = _covariances(
            one_problem,
            state.case(ref),
            at_reference,
            solution.bases,
            0,
            near,
            scale,
            (truth_information, reduced_information(at_reference)[1]),
            jacobians,
        )
    else:
        determined = _inverse(truth_information)[0]
    model_test = _model_test(cost, solved.free_cost, dof - dof_free, dof_free, noise)
    sigma_scalar = np.asarray(sigma_mm, dtype=float)
    L, _, M, _ = points.shape
    start = solved.start
    return JointLikelihood(
        kind=kind,
        params=start.params,
        part_params=solved.part_params,
        covariance=covariance,
        part_covariance=part_covariance,
        shapes=start.shapes,
        part_to_report=_part_to_report(motion, state, ref),
        R_world_1=start.R_world_1,
        t_world_1=start.t_world_1,
        R_1_2=start.R_1_2,
        t_1_2=start.t_1_2,
        coordinates=solved.coordinates,
        coordinate_names=motion.coordinate_names,
        residuals_mm=_mark_residuals(problem, state, cases, active, (L, M)),
        cases=cases,
        reference=solved.reference,
        cost=cost,
        dof=int(dof),
        noise_factor=factor,
        noise_mm=float(sigma_scalar) * factor if sigma_scalar.ndim == 0 else None,
        noise=noise,
        determined=determined,
        model_test=model_test,
        iterations=start.iterations,
        converged=start.converged,
        start=solved.closed_form,
        noise_share=share,
        profile=judged,
    )


def corrected_information(
    S: np.ndarray, excess: np.ndarray, share: float, max_share: float = NOISE_SHARE
) -> np.ndarray:
    """The information at the truth, estimated: the information at the estimate less the excess its
    noise makes (``E S(x + n) = S(x) + excess``).

    Parameters
    ----------
    S : ndarray, shape (n_g, n_g)
        The reduced information at the estimate (:func:`~._solver.reduced_information`).
    excess : ndarray, shape (n_g, n_g)
        Its noise-made excess (:func:`~._solver.noise_information`, scaled to the noise used).
    share : float
        :func:`_noise_share` of the two.
    max_share : float
        Above this share (or NaN) too little is left to be the data's.

    Returns
    -------
    ndarray, shape (n_g, n_g)
        ``S - excess``, symmetric; NaN above ``max_share``.
    """
    if not share <= max_share:
        return np.full_like(S, np.nan)
    corrected = S - excess
    return 0.5 * (corrected + corrected.T)


def _noise_share(S: np.ndarray, excess: np.ndarray) -> float:
    """The largest generalised eigenvalue of ``excess`` against the information ``S`` (NaN when
    ``S`` is singular): the largest share of the information, over directions, that ``excess`` is."""
    d = np.sqrt(np.maximum(np.diag(S), 1e-300))
    scaled = S / np.outer(d, d)
    try:
        L = np.linalg.cholesky(scaled)
    except np.linalg.LinAlgError:
        return float("nan")
    X = np.linalg.solve(L, np.linalg.solve(L, excess / np.outer(d, d)).T)
    if not np.all(np.isfinite(X)):
        return float("nan")
    return float(np.linalg.eigvalsh(0.5 * (X + X.T))[-1])


def _padded(shape: np.ndarray, active: np.ndarray) -> np.ndarray:
    out = np.full((len(active), 3), np.nan)
    out[active] = shape
    return out


def _part_to_report(motion: JointMotion, state: State, ref: int):
    R_1_2, t_1_2 = relative_motion(motion, state.case(ref))
    R, t = state.R[ref], state.t[ref]
    return (R.copy(), t.copy()), (R @ R_1_2[0], R @ t_1_2[0] + t)


def _per_case(motion: JointMotion, state: State, cases: np.ndarray, ref: int) -> dict[str, np.ndarray]:
    """S1's poses, the relative motions and the joint coordinates, one row per load case given."""
    L = len(cases)
    R_1_2, t_1_2 = relative_motion(motion, state)
    coordinates = state.s - state.s[ref]
    if motion.rotation:
        turned = rotvecs_from_matrices(R_1_2 @ R_1_2[ref].T)
        coordinates = np.concatenate([turned, coordinates], axis=-1)

    def aligned(values: np.ndarray) -> np.ndarray:
        out = np.full((L,) + values.shape[1:], np.nan)
        out[cases] = values
        return out

    return {
        "R_world_1": aligned(state.R),
        "t_world_1": aligned(state.t),
        "R_1_2": aligned(R_1_2),
        "t_1_2": aligned(t_1_2),
        "coordinates": aligned(coordinates),
    }


def _mark_residuals(problem: Problem, state: State, cases, active, shape: tuple[int, int]) -> np.ndarray:
    L, M = shape
    out = np.full((L, 2, M), np.nan)
    for p, predicted in enumerate(predict(problem.motion, state)):
        distance = np.linalg.norm(predicted - problem.y[p], axis=-1)
        distance = np.where(problem.w[p][..., 0] > 0, distance, np.nan)
        block = np.full((int(cases.sum()), M), np.nan)
        block[:, active[p]] = distance
        out[cases, p] = block
    return out


def _model_test(cost: float, cost_free: float, dof: int, dof_free: int, noise: str) -> ModelTest:
    """The joint against the free rigid fits: chi-square (noise given) or F (noise estimated)."""
    difference = max(cost - cost_free, 0.0)
    if noise == "given" or dof_free <= 0:
        distribution, statistic = "chi2", difference
        p = float(chdtrc(dof, statistic)) if dof > 0 else 1.0
    else:
        distribution = "F"
        statistic = (difference / dof) / (cost_free / dof_free) if cost_free > 0 else float("inf")
        p = float(fdtrc(dof, dof_free, statistic)) if dof > 0 else 1.0
    return ModelTest(cost, cost_free, int(dof), int(dof_free), distribution, float(statistic), p, FALSE_ALARM,
                     bool(p < FALSE_ALARM))  # fmt: skip


# ---------------------------------------------------------------------------------- the bound
def state_at(
    motion: JointMotion,
    marks: np.ndarray,
    used: np.ndarray,
    sigma: np.ndarray,
    R_world_1: np.ndarray,
    t_world_1: np.ndarray,
    R_1_2: np.ndarray,
    t_1_2: np.ndarray,
    params: Params,
    reference: int,
) -> tuple[Problem, State]:
    """The likelihood's problem and its state at given (true) poses and joint, every load case in
    it: what the information is evaluated at, for the bound (:func:`cramer_rao_bound`) and for a
    plan. The measurement is zeros: only the weights and
    the Jacobians are read.

    Parameters
    ----------
    marks : ndarray, shape (2, M, 3), mm
        Each part's marks in its own frame (NaN pads a part with fewer marks).
    used : ndarray of bool, shape (L, 2, M)
    sigma : ndarray, shape (L, 2, M, 3), mm
    R_world_1, t_world_1, R_1_2, t_1_2, params, reference
        As for :func:`cramer_rao_bound`.
    """
    L = len(R_world_1)
    active: np.ndarray = np.asarray(used.any(axis=0))
    shapes = (marks[0][active[0]], marks[1][active[1]])
    state = initial_state(motion, shapes, R_world_1, t_world_1, R_1_2, t_1_2, params, reference)
    problem = _problem(motion, np.zeros((L,) + marks.shape), used, sigma, np.ones(L, dtype=bool), active)
    return problem, in_part_frames(state)


def cramer_rao_bound(
    kind: str,
    marks: np.ndarray,
    R_world_1: np.ndarray,
    t_world_1: np.ndarray,
    R_1_2: np.ndarray,
    t_1_2: np.ndarray,
    params: Params,
    *,
    sigma_mm: float | np.ndarray,
    used: np.ndarray | None = None,
    reference: int = 0,
    near: np.ndarray | None = None,
) -> CramerRao:
    """The Cramer-Rao bound of the joint at given (true) parameters: the same information matrix
    as :func:`fit_joint`'s covariance, evaluated there.

    Parameters
    ----------
    kind : str
    marks : array_like, shape (2, M, 3), mm
        Each part's marks in its own frame (the frames of ``R_1_2`` and ``params``); NaN pads a
        part with fewer marks.
    R_world_1 : array_like, shape (L, 3, 3)
    t_world_1 : array_like, shape (L, 3), mm
        S1's pose in each load case.
    R_1_2 : array_like, shape (L, 3, 3)
    t_1_2 : array_like, shape (L, 3), mm
        The motion of S2 seen from S1 (it must obey the joint).
    params : Params
        The joint, in the closed-form estimators' convention (S2's quantities in S2's frame,
        which coincides with S1's in the reference load case).
    sigma_mm, used, reference, near
        As for :func:`fit_joint` (``used`` (L, 2, M), default every finite mark).

    Returns
    -------
    CramerRao
    """
    motion = _motion_of(kind)
    marks = np.asarray(marks, dtype=float)
    L = len(R_world_1)
    finite = np.isfinite(marks).all(axis=-1)
    if used is None:
        used = np.broadcast_to(finite, (L,) + finite.shape)
    used = np.asarray(used, dtype=bool) & finite
    sigma = np.broadcast_to(np.asarray(sigma_mm, dtype=float), (L,) + marks.shape)
    poses = (np.asarray(R_world_1, dtype=float), np.asarray(t_world_1, dtype=float))
    motions = (np.asarray(R_1_2, dtype=float), np.asarray(t_1_2, dtype=float))
    problem, state = state_at(motion, marks, used, sigma, *poses, *motions, params, reference)
    neq, bases = evaluate(problem, state)
    near = _default_near(motion, state, reference) if near is None else np.asarray(near, dtype=float)
    covariance, part_covariance, determined = _covariances(problem, state, neq, bases, reference, near, 1.0)
    report, part_params = _report_params(motion, state, reference, near)
    return CramerRao(report, part_params, covariance, part_covariance, determined)
