"""How precise each joint is: first-order propagation of the mark noise, and a Monte Carlo check.

First order, through the whole pipeline, by the implicit function theorem:

1. **Joint.** The estimate ``x`` solves its optimality conditions ``F(x, motions) = 0``, a sum over
   the load cases of terms that each depend on one load case's relative motion
   (:class:`~hardpoints.joints.Linearization`). With ``H = dF/dx`` and ``F_l`` the term of load case
   ``l``, a change ``theta_l = (Omega_l, T_l)`` of that motion (``R' = exp([Omega]) R``, ``t' = t + T``,
   in S1's frame) moves the estimate by ``dx = -H^-1 dF_l/dtheta_l theta_l``. The derivatives are
   taken by complex step (exact to rounding: the conditions are written with complex-safe
   arithmetic), ``size + 6`` evaluations of the per-load-case terms in all: the cost is linear in
   the number of load cases.
2. **Relative motion.** ``R_1_2 = R_1^T R_2``, ``t_1_2 = R_1^T (t_2 - t_1)``: with the poses perturbed
   as ``R_p' = exp([omega_p]) R_p``, ``t_p' = t_p + tau_p`` (world frame),
   ``Omega = R_1^T (omega_2 - omega_1)`` and ``T = R_1^T (tau_2 - tau_1 + [t_2 - t_1]_x omega_1)``.
3. **Poses.** Each pose's change with each used mark coordinate, reference marks and measured marks,
   from the fit's own optimality conditions (:func:`hardpoints.kinematics.pose_sensitivities`). The
   reference pose is the identity whatever the marks: the reference marks define the part's frame,
   so their noise moves every other load case's pose, and the load cases are correlated through them.

With independent noise ``sigma`` on every used mark coordinate, ``cov = sigma^2 (sum_p S_p S_p^T +
sum_l sum_p Y_pl Y_pl^T)``: ``S_p`` the sensitivity to the reference marks of part p (summed over
the load cases), ``Y_pl`` to the marks measured in load case l. Load cases are processed in
chunks, so time and memory are linear in the number of load cases. A noise that is not the same on
every coordinate (:mod:`hardpoints.noise`: per instrument axis, per mark, a CMM's MPE) gives each
mark a covariance ``sigma^2 C C^T``: each sensitivity is multiplied by ``C`` (``factors=``).

Monte Carlo: ``N`` copies of the data, each with fresh Gaussian noise of ``sigma`` on every
mark, go through the same pose fit and the same joint solver (each draw started at the nominal
estimate); the scatter of the joints is the check on the first-order figures.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from .geometry import skew, tangent_bases
from .joints import JointContext, JointEstimate, JointType, Params, RelativeMotion
from .joints._base import RANK_TOLERANCE
from .kinematics import fit_poses, pose_sensitivities, relative_motion
from .result import CHI2_95, JointUncertainty

__all__ = [
    "JointProblem",
    "part_sensitivities",
    "joint_sensitivities",
    "first_order",
    "monte_carlo_poses",
    "sample_uncertainty",
    "summarise_covariance",
    "CHUNK",
    "BLOCK",
    "ElasticSums",
    "systematic_bound",
    "residual_noise_mm2",
    "deflection_bound_mm",
]

#: The complex step: far below any rounding of the real part, so the derivative is exact.
_STEP = 1e-30

#: Load cases between two calls of ``progress`` in :func:`first_order`.
CHUNK = 4096

#: Load cases processed at once (bounds the memory of the propagation: about 16 MB at 1024 with the
#: example's 5 parts of 4 marks); a divisor of :data:`CHUNK`.
BLOCK = 1024


@dataclass(frozen=True, eq=False)
class ElasticSums:
    """What :func:`systematic_bound` needs of an elastic joint, summed by :func:`first_order` on its
    way: ``gram`` (n, n), ``sum_l T_l T_l^T`` of the outputs' sensitivities to S2's translation over
    the moving load cases; ``noise_mm2``, :func:`residual_noise_mm2` (None without a mark noise)."""

    gram: np.ndarray
    noise_mm2: float | None


def _outputs(params: Params) -> np.ndarray:
    """The reported numbers of a joint, stacked: location, axis, axis2 (those it has), (n, 3 m)."""
    parts = [v for v in (params.location, params.axis, params.axis2) if v is not None]
    return np.concatenate(parts, axis=-1)


def joint_sensitivities(
    kind: JointType, estimate: JointEstimate, motion: RelativeMotion, context: JointContext
) -> np.ndarray | None:
    """How the joint's reported numbers move with each load case's relative motion.

    Returns
    -------
    ndarray, shape (L, n, 6), or None
        ``d outputs / d theta_l`` with the outputs stacked as location, axis, axis2 (those the
        type has; n = 3, 6 or 9) and ``theta_l = (Omega, T)`` the motion of load case l (see the
        module docstring). None when the optimality conditions are singular: the data do not
        determine the joint, and no first-order figure can be computed.
    """
    linear = _Linearized.of(kind, estimate, motion, context)
    if linear is None:
        return None
    return np.concatenate(
        [
            linear.sensitivities(np.arange(lo, min(lo + CHUNK, len(motion.R_1_2))))
            for lo in range(0, len(motion.R_1_2), CHUNK)
        ]
    )


class _Linearized:
    """A joint's optimality conditions about its estimate, and ``A = d outputs/dx H^-1`` (n, k)."""

    def __init__(self, linear, A: np.ndarray, motion: RelativeMotion) -> None:
        self.linear, self.A, self.motion = linear, A, motion

    @classmethod
    def of(cls, kind: JointType, estimate: JointEstimate, motion: RelativeMotion, context: JointContext):
        """None when the conditions are singular (the data do not determine the joint)."""
        linear = kind.linearize(estimate.params, context, motion)
        x = 1j * _STEP * np.eye(linear.size)  # complex steps along each local coordinate
        exact = getattr(linear, "jacobian", None)  # analytic, where the type has it
        if exact is None:
            H = _summed_conditions(linear, x, motion.R_1_2, motion.t_1_2).imag.T / _STEP  # dF/dx
        else:
            H = exact(motion.R_1_2, motion.t_1_2)
        if _singular(H):
            return None
        outputs = _outputs(linear.parameters(x)).imag.T / _STEP  # (n, k): d outputs / dx
        return cls(linear, outputs @ np.linalg.inv(H), motion)

    def sensitivities(self, rows: np.ndarray) -> np.ndarray:
        """``d outputs / d theta_l`` (len(rows), n, 6) for the motion's load cases ``rows``."""
        R, t = self.motion.R_1_2[rows], self.motion.t_1_2[rows]
        exact = getattr(self.linear, "motion_derivatives", None)  # analytic, where the type has them
        dF = _motion_derivatives(self.linear, R, t) if exact is None else exact(R, t)  # (Lc, k, 6)
        return -self.A @ dF


def _singular(H: np.ndarray) -> bool:
    """True when the optimality conditions do not determine the estimate: ``H``, with its rows and
    then its columns scaled to a largest entry of 1 (its coordinates and conditions mix mm and rad),
    has a singular value below ``RANK_TOLERANCE`` of its largest."""
    if not np.isfinite(H).all():
        return True
    rows = np.abs(H).max(axis=1)
    if not (rows > 0).all():
        return True
    scaled = H / rows[:, None]
    columns = np.abs(scaled).max(axis=0)
    if not (columns > 0).all():
        return True
    s = np.linalg.svd(scaled / columns[None, :], compute_uv=False)
    return bool(s[-1] <= RANK_TOLERANCE * s[0])


def _summed_conditions(linear, x: np.ndarray, R: np.ndarray, t: np.ndarray) -> np.ndarray:
    """``F(x) = sum_l terms + constant`` for a batch of local coordinates x (n, k), over chunks of R, t."""
    total = None
    for lo in range(0, len(R), CHUNK):
        Rc, tc = R[lo : lo + CHUNK], t[lo : lo + CHUNK]
        n = len(x)
        terms, constant = linear.conditions(
            x, np.broadcast_to(Rc, (n, *Rc.shape)), np.broadcast_to(tc, (n, *tc.shape))
        )
        part = terms.sum(axis=1)
        total = part + constant if total is None else total + part
    assert total is not None  # a motion has at least one load case (the reference one)
    return total


def _motion_derivatives(linear, R: np.ndarray, t: np.ndarray) -> np.ndarray:
    """``dF_l / dtheta_l`` (L, k, 6) at the nominal, by complex steps on the motions."""
    L = len(R)
    k = linear.size
    Rc = np.broadcast_to(R.astype(complex), (6, L, 3, 3)).copy()
    tc = np.broadcast_to(t.astype(complex), (6, L, 3)).copy()
    turn = 1j * _STEP * skew(np.eye(3))  # (3, 3, 3): [e_j]_x
    Rc[:3] = turn[:, None] @ R[None] + R[None]
    tc[3:] = t[None] + 1j * _STEP * np.eye(3)[:, None, :]
    terms, _ = linear.conditions(np.zeros((6, k), dtype=complex), Rc, tc)
    return np.moveaxis(terms.imag / _STEP, 0, -1)  # (L, k, 6)


def part_sensitivities(
    points: np.ndarray,
    used: np.ndarray,
    reference_points: np.ndarray,
    reference_used: np.ndarray,
    R_world_part: np.ndarray,
    t_world_part: np.ndarray,
    reference: int | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Pose sensitivities of parts over load cases, the reference pose held fixed.

    Parameters
    ----------
    points : ndarray, shape (L, ..., M, 3), mm
        The marks in each load case (any batch shape after L: parts).
    used : ndarray of bool, shape (L, ..., M)
    reference_points : ndarray, shape (..., M, 3), mm
        The marks in the reference load case (the parts' frames).
    reference_used : ndarray of bool, shape (..., M)
    R_world_part, t_world_part : ndarray, shapes (L, ..., 3, 3) and (L, ..., 3)
    reference : int, optional
        Index of the reference load case among the L, if it is one of them.

    Returns
    -------
    d_local, d_world : ndarray, shape (L, ..., 6, M, 3)
        ``d theta / d reference marks`` and ``d theta / d measured marks`` (0 where not used, and
        in the reference load case, whose pose is the identity whatever the marks).
    """
    G_local, G_world = pose_sensitivities(
        reference_points[None], points, used & reference_used[None], R_world_part, t_world_part
    )
    for G in (G_local, G_world):  # NaN where a mark is missing: it moves nothing
        np.copyto(G, 0.0, where=np.isnan(G))
    if reference is not None and 0 <= reference < len(points):
        G_local[reference] = 0.0
        G_world[reference] = 0.0
    return G_local, G_world


@dataclass(frozen=True, eq=False)
class JointProblem:
    """One joint as the first-order propagation needs it.

    Attributes
    ----------
    kind : JointType
    estimate : JointEstimate
    motion : RelativeMotion
        S2 seen from S1 over the load cases ``cases``.
    context : JointContext
    cases : ndarray of bool, shape (L,)
        The load cases (of all L) in which both parts have a pose: those of ``motion``.
    parts : (int, int)
        Indices of S1 and S2 among the parts of the pose arrays.
    name : str
        The joint's name.
    """

    kind: JointType
    estimate: JointEstimate
    motion: RelativeMotion
    context: JointContext
    cases: np.ndarray
    parts: tuple[int, int]
    name: str = ""


def first_order(
    problems: list[JointProblem],
    points: np.ndarray,
    used: np.ndarray,
    reference: int,
    R_world_part: np.ndarray,
    t_world_part: np.ndarray,
    noise_mm: float,
    *,
    factors: np.ndarray | None = None,
    gains: list | None = None,
    progress: Callable[[], None] | None = None,
) -> list[JointUncertainty]:
    """First-order uncertainty of every joint, through the whole pipeline (see the module docstring).

    The load cases are processed in chunks; in each, every part's pose sensitivities are computed
    once and serve all the joints of that part.

    Parameters
    ----------
    problems : list of JointProblem
    points : ndarray, shape (L, P, M, 3), mm
        The marks of the parts.
    used : ndarray of bool, shape (L, P, M)
        The marks that took part in the pose fits.
    reference : int
        The reference load case.
    R_world_part, t_world_part : ndarray, shapes (L, P, 3, 3) and (L, P, 3)
        The fitted poses (identity in the reference load case).
    noise_mm : float
        Mark noise, 1-sigma per coordinate (with ``factors``: their scale).
    factors : ndarray, shape (L, P, M, 3, 3), optional
        Each mark's covariance in the measurement frame is ``noise_mm**2 C C^T`` with ``C`` its
        factor (:class:`hardpoints.noise.NoiseShape`): each pose sensitivity to a mark's coordinates
        is multiplied by it, so ``Y Sigma Y^T = (Y C)(Y C)^T``. None: ``C`` the identity (isotropic).
    gains : list, optional
        If given, filled with one entry per problem: for an elastic joint what
        :func:`systematic_bound` needs, summed here on the way from the sensitivities computed
        anyway (:class:`ElasticSums`: the Gram matrix (n, n) of its outputs' sensitivities to S2's
        translation over the moving load cases, and the noise's part of its residual motion; the
        Gram matrix NaN where the conditions are singular); None for an ideal joint.
    progress : callable, optional
        ``progress()`` after each chunk of :data:`CHUNK` load cases.

    Returns
    -------
    list of JointUncertainty
        ``method="first_order"``, in the order of ``problems``; NaN figures where a joint's optimality
        conditions are singular (the caller warns).
    """
    linearized = [_Linearized.of(p.kind, p.estimate, p.motion, p.context) for p in problems]
    n_marks = points.shape[2]
    sums = []
    for p, lin in zip(problems, linearized):
        n = _n_outputs(p.kind)
        sums.append(
            None if lin is None else (np.zeros((n, n)), [np.zeros((n, 3 * n_marks)) for _ in range(2)])
        )
    position = [np.cumsum(p.cases) - 1 for p in problems]  # load case -> row of the joint's motion
    grams = [
        np.zeros((_n_outputs(p.kind),) * 2) if p.kind.elastic and lin is not None else None
        for p, lin in zip(problems, linearized)
    ]
    noises = [  # what the deflection bound needs of the noise (systematic_bound), summed on the way
        _NoiseSums(p.kind, p.estimate, p.motion, p.context)
        if g is not None and p.context.mark_noise_mm > 0
        else None
        for p, g in zip(problems, grams)
    ]
    for lo in range(0, len(points), BLOCK):
        hi = min(lo + BLOCK, len(points))
        G_local, G_world = part_sensitivities(
            points[lo:hi], used[lo:hi], points[reference], used[reference],
            R_world_part[lo:hi], t_world_part[lo:hi], reference - lo,
        )  # fmt: skip
        for index, (p, lin, total, rows) in enumerate(zip(problems, linearized, sums, position)):
            if lin is None:
                continue
            here = p.cases[lo:hi]
            if not here.any():
                continue
            picked = rows[lo:hi][here]  # the rows of the joint's motion in this block
            J = lin.sensitivities(picked)  # (Lc, n, 6)
            if grams[index] is not None:
                moving = picked != p.motion.reference
                grams[index] += _translation_gram(J[moving])
            noise = noises[index]
            if noise is not None:
                noise.add(picked, J)
            k1, k2 = p.parts
            R1 = R_world_part[lo:hi][here, k1]
            t1, t2 = t_world_part[lo:hi][here, k1], t_world_part[lo:hi][here, k2]
            assert total is not None  # None only where lin is None
            cov, S = total
            for side, k in enumerate((k1, k2)):
                W = J @ _motion_from_pose(R1, t1, t2, second=side == 1)  # (Lc, n, 6)
                Lc, n = W.shape[:2]
                g_local, g_world = G_local[here, k], G_world[here, k]  # (Lc, 6, M, 3)
                if factors is not None:  # the sensitivities to whitened coordinates
                    g_local = np.einsum("lima,mab->limb", g_local, factors[reference, k])
                    g_world = np.einsum("lima,lmab->limb", g_world, factors[lo:hi][here, k])
                # sum_l W_l G_local_l, and sum_l Y_l Y_l^T with Y_l = W_l G_world_l: one product each.
                S[side] += W.swapaxes(0, 1).reshape(n, Lc * 6) @ g_local.reshape(Lc * 6, -1)
                Y = (W @ g_world.reshape(Lc, 6, -1)).swapaxes(0, 1).reshape(n, -1)
                cov += Y @ Y.T
        if progress is not None and (hi % CHUNK == 0 or hi == len(points)):
            progress()
    if gains is not None:
        gains[:] = [
            None
            if not p.kind.elastic
            else ElasticSums(np.full((_n_outputs(p.kind),) * 2, np.nan), None)
            if g is None
            else ElasticSums(g, None if noise is None else noise.total())
            for p, g, noise in zip(problems, grams, noises)
        ]
    out = []
    for p, total in zip(problems, sums):
        if total is None:
            out.append(
                summarise_covariance(
                    "first_order", noise_mm, p.kind, p.estimate, np.full((_n_outputs(p.kind),) * 2, np.nan)
                )
            )
            continue
        cov, S = total
        cov = cov + S[0] @ S[0].T + S[1] @ S[1].T
        out.append(summarise_covariance("first_order", noise_mm, p.kind, p.estimate, noise_mm**2 * cov))
    return out


def _motion_from_pose(R1: np.ndarray, t1: np.ndarray, t2: np.ndarray, second: bool) -> np.ndarray:
    """``d theta_l / d (omega_p, tau_p)`` (Lc, 6, 6): how the relative motion of S2 seen from S1 moves
    with the pose of S1 (``second=False``) or S2, in each load case. R1 (Lc, 3, 3); t1, t2 (Lc, 3)."""
    R1T = R1.swapaxes(-1, -2)
    B = np.zeros((len(R1), 6, 6))
    if second:
        B[:, :3, :3] = R1T
        B[:, 3:, 3:] = R1T
    else:
        B[:, :3, :3] = -R1T
        B[:, 3:, :3] = R1T @ skew(t2 - t1)
        B[:, 3:, 3:] = -R1T
    return B


def systematic_bound(
    kind: JointType,
    estimate: JointEstimate,
    motion: RelativeMotion,
    context: JointContext,
    gram: np.ndarray | ElasticSums | None = None,
) -> tuple[float | None, float | None]:
    """A bound on the model error of an elastic joint: location (mm) and axis (degrees).

    An elastic joint has no point that stays exactly still (or exactly on its line): the
    element deflects under load, and the estimator, the point that moves least, takes the part of
    the deflection that looks like a shift of the centre for one. That part cannot be seen in the
    motion; the rest of the deflection can, as the joint's residual motion. The bound is the
    largest location change that a deflection as large as the residual one could cause::

        systematic = kappa * rho_d * s_max

    with ``rho_d`` (:func:`deflection_bound_mm`) a one-sided 95% upper confidence bound on the
    deflection's part of ``rho``, the root-sum-square over the load cases of the residual (the
    displacement of the point, or its distance to the line, mm): the mark noise's expected part
    of ``rho^2`` (:func:`residual_noise_mm2`) is taken out and the spread of what is left put
    back. Without a stated noise ``rho_d = rho``; with one, noise-free data still get a floor, a
    deflection the noise can hide. ``s_max`` the largest singular value of the estimate's
    sensitivity to a translation of S2 in each load case (the location rows for the location, the
    axis rows for the axis, from :func:`joint_sensitivities`): large when the relative rotations
    barely separate a deflection from a shift of the centre, and ``kappa`` the type's
    :class:`~hardpoints.joints.Compliance` factor (location or axis), calibrated on the simulator.

    Parameters
    ----------
    gram : ndarray, shape (n, n), or ElasticSums, optional
        ``sum_l S_l S_l^T`` over the moving load cases of the outputs' sensitivities ``S_l``
        (n, 3) to S2's translation, NaN where they cannot be computed; or that and the noise's part
        of the residual motion, as :func:`first_order` sums them (``gains=``) on its way. Computed
        here when not given.

    Returns
    -------
    (float or None, float or None)
        The location bound in mm and the axis bound in degrees (None without an axis); (None,
        None) for an ideal joint type. NaN when the sensitivities cannot be computed (singular
        optimality conditions: the joint is not determined anyway).
    """
    compliance = kind.compliance
    if compliance is None:
        return None, None
    has_axis = estimate.axis is not None
    noise_mm2 = None
    if isinstance(gram, ElasticSums):
        noise_mm2 = gram.noise_mm2
        gram = gram.gram
    noisy = context.mark_noise_mm > 0 and noise_mm2 is None  # the noise's part still to compute
    S = None  # the sensitivities of any load cases, in blocks: never all at once (memory)
    if gram is None or noisy:
        linear = _Linearized.of(kind, estimate, motion, context)
        S = None if linear is None else linear.sensitivities
    if gram is None:
        gram = np.full((6, 6), np.nan) if S is None else _blocked_gram(S, np.flatnonzero(motion.moving))
    if not np.isfinite(gram).all() or (S is None and noisy):
        return float("nan"), float("nan") if has_axis else None
    rho = deflection_bound_mm(kind, estimate, motion, context, S, noise_mm2=noise_mm2)

    def largest(rows: slice) -> float:
        return float(np.sqrt(max(np.linalg.eigvalsh(gram[rows, rows])[-1], 0.0)))

    location = compliance.location_factor * rho * largest(slice(0, 3))
    axis = None
    if has_axis and compliance.axis_factor is not None:  # a type with an axis has one (JointType)
        axis = float(np.degrees(compliance.axis_factor * rho * largest(slice(3, 6))))
    return location, axis


#: One-sided normal quantile of the upper confidence bound on the deflection's residual.
DEFLECTION_Z = 1.645


def deflection_bound_mm(
    kind: JointType,
    estimate: JointEstimate,
    motion: RelativeMotion,
    context: JointContext,
    sensitivities: np.ndarray | Callable[[np.ndarray], np.ndarray] | None,
    z: float | None = None,
    noise_mm2: float | None = None,
) -> float:
    """An upper confidence bound on the deflection's part of a joint's residual motion, mm.

    The residual motion's root-sum-square ``rho`` holds the deflection ``rho_d`` and the mark
    noise: ``E[rho^2] = rho_d^2 + E_n`` to first order, ``E_n`` from
    :func:`residual_noise_mm2`. ``rho^2 - E_n`` is unbiased for ``rho_d^2``; its spread is that of
    a scaled chi-square with ``nu`` degrees of freedom (the residual's components less the
    estimate's: ``3 L' - 3`` for a point over its ``L'`` moving load cases, ``2 L - 7`` for a
    point on a line) and a cross term with the deflection,
    ``var = 2 E_n^2 / nu + 4 rho_d^2 E_n / nu``. The bound is
    ``sqrt(max(rho^2 - E_n, 0) + z sqrt(var))`` with ``rho_d^2`` estimated by ``max(rho^2 - E_n, 0)``
    in the variance; ``z`` = :data:`DEFLECTION_Z`, one-sided 95%. Without noise it is ``rho``.
    ``noise_mm2``: ``E_n`` when known already (:class:`ElasticSums`); then ``sensitivities`` is not read.
    """
    z = DEFLECTION_Z if z is None else z
    residuals = estimate.residuals_mm[np.isfinite(estimate.residuals_mm)]
    rho2 = float(np.sum(residuals**2))
    if context.mark_noise_mm <= 0 or (sensitivities is None and noise_mm2 is None):
        return float(np.sqrt(rho2))
    if noise_mm2 is None:
        assert sensitivities is not None  # see above
        noise = residual_noise_mm2(kind, estimate, motion, context, sensitivities)
    else:
        noise = noise_mm2
    if estimate.axis is None:
        nu = 3 * int(motion.moving.sum()) - 3
    else:
        nu = 2 * len(motion.R_1_2) - 7
    nu = max(nu, 1)
    deflection2 = max(rho2 - noise, 0.0)
    spread = np.sqrt(2.0 * noise**2 / nu + 4.0 * deflection2 * noise / nu)
    return float(np.sqrt(deflection2 + z * spread))


def residual_noise_mm2(
    kind: JointType,
    estimate: JointEstimate,
    motion: RelativeMotion,
    context: JointContext,
    sensitivities: np.ndarray | Callable[[np.ndarray], np.ndarray],
) -> float:
    """The mark noise's expected part of ``rho^2``, the squared residual motion of a joint (mm^2).

    To first order the mark noise acts on an elastic joint (a point, or a point on a line) only
    through ``delta_l``, the displacement of the S2 point ``c`` seen from S1 in load case l (a
    rotation noise moves ``q_l = R_l c + t_l`` by ``Omega x R_l c``; its effect on ``R_l`` meets the
    estimate's own change only at second order), and ``delta_l`` acts as a translation of S2 would:
    the outputs move by ``d out = sum_m T_m delta_m``, ``T_m`` the translation columns of
    :func:`joint_sensitivities`. The residual of load case l then moves by

        d r_l = A_l (delta_l - w mean_m delta_m) + B_l d out = A_l delta_l + H_l N_m delta_m (summed over m)

    - point (``elastic``): ``r_l = q_l - c``, ``A_l = I``, ``w = 0``, ``B_l = R_l - I``;
    - point on a line (``strut``): ``r_l = P (q_l - mean q)``, ``P = I - u u^T``, ``A_l = P``,
      ``w = 1``, ``B_l = [P (R_l - mean R), -((u . v_l) I + u v_l^T)]`` on (``c``, ``u``),
      ``v_l = q_l - mean q``;

    with ``H_l = [A_l, B_l]`` and ``N_m = [-w I / L; T_m]``. With ``delta_l`` independent between
    load cases, of covariance ``Sigma`` (:meth:`JointContext.point_covariance`, its reference and
    load-case marks both counted; 0 in the reference load case, whose pose is the identity)::

        E |d r|^2 = sum_l tr(A_l Sigma_l A_l^T) + 2 sum_l tr(A_l Sigma_l N_l^T H_l^T)
                    + tr((sum_l H_l^T H_l) (sum_m N_m Sigma_m N_m^T))

    linear in the number of load cases. The sums run over the load cases whose residual counts
    (the moving ones for a point, all for a line).

    The sums are taken over blocks of :data:`CHUNK` load cases: no array of all of them beyond the
    motion's own.

    Parameters
    ----------
    sensitivities : ndarray, shape (L, n, 6), or callable
        :func:`joint_sensitivities` of the estimate, or ``sensitivities(rows)`` (len(rows), n, 6) of
        the load cases ``rows`` (the estimate's linearization: computed block by block).
    """
    table = sensitivities
    sensitivity = table if callable(table) else (lambda rows: table[rows])
    sums = _NoiseSums(kind, estimate, motion, context)
    for lo in range(0, len(motion.R_1_2), CHUNK):
        rows = np.arange(lo, min(lo + CHUNK, len(motion.R_1_2)))
        sums.add(rows, sensitivity(rows))
    return sums.total()


class _NoiseSums:
    """The sums over the load cases of :func:`residual_noise_mm2`, added block by block (any
    blocks of the motion's rows, each once): :func:`first_order` adds them on its way, from the
    sensitivities it computes anyway."""

    def __init__(
        self, kind: JointType, estimate: JointEstimate, motion: RelativeMotion, context: JointContext
    ):
        assert estimate.location is not None  # an elastic joint has a centre
        self.c, self.u, self.motion = estimate.location, estimate.axis, motion
        self.L = len(motion.R_1_2)
        Sigma = context.point_covariance(self.c)  # (3, 3): in every moving load case, 0 in the others
        self.own = 0.5 * Sigma  # the load-case marks' half: independent between load cases
        self.shared = 0.5 * Sigma  # the reference marks' half: one displacement shared by every moving case
        if self.u is not None:  # a point on a line: r_l = P (q_l - mean q), over all load cases
            self.A, self.w = np.eye(3) - np.outer(self.u, self.u), 1.0
            q = motion.points(self.c)  # the means as np.mean takes them (its sum, then / L), fewer calls
            self.R_mean = np.add.reduce(motion.R_1_2, axis=0) / self.L
            self.q_mean = np.add.reduce(q, axis=0) / self.L
        else:  # a point: r_l = q_l - c, over the moving load cases
            self.A, self.w = np.eye(3), 0.0
        n = _n_outputs(kind)
        self.direct = self.cross = 0.0
        self.HH = np.zeros((3 + n, 3 + n))  # sum over the counted l of H_l^T H_l
        self.NN = np.zeros((3 + n, 3 + n))  # sum over all m of N_m own_m N_m^T
        self.s_N = np.zeros((3 + n, 3))  # sum over the moving m of N_m
        self.s_H = np.zeros((3, 3 + n))  # sum over the counted, moving l of H_l
        self.n_both = 0  # counted and moving load cases

    def add(self, rows: np.ndarray, S: np.ndarray) -> None:
        """The load cases ``rows`` (rows of the motion) with their sensitivities S (len(rows), n, 6)."""
        c, u, A, own, motion = self.c, self.u, self.A, self.own, self.motion
        moving = motion.moving[rows]
        counted = moving if u is None else np.ones(len(rows), dtype=bool)
        mine = counted & moving  # where the load-case marks' noise counts (own_l is 0 elsewhere)
        R = motion.R_1_2[rows]
        if u is not None:
            v = np.einsum("lij,j->li", R, c) + motion.t_1_2[rows] - self.q_mean  # q_l - mean q
            B_c = A @ (R - self.R_mean)
            B_u = -((v @ u)[:, None, None] * np.eye(3) + u[None, :, None] * v[:, None, :])
            B = np.concatenate([B_c, B_u], axis=-1)
        else:
            B = R - np.eye(3)
        H = np.concatenate([np.broadcast_to(A, (len(rows), 3, 3)), B], axis=-1)  # (Lb, 3, 3 + n)
        N = np.concatenate(
            [np.broadcast_to(-self.w / self.L * np.eye(3), (len(rows), 3, 3)), S[..., 3:]], axis=1
        )  # (Lb, 3 + n, 3)
        # own_l is own where moving, 0 elsewhere: each sum over the load cases where it counts, as one
        # contraction over the load cases and a small product after (np.tensordot's transposes,
        # reshapes and product, without its argument checks: the same numbers)
        H_c, H_m, N_m, N_n = H[counted], H[mine], N[mine], N[moving]
        m = H.shape[-1]  # 3 + n
        self.direct += len(H_m) * float(np.einsum("ab,bc,ac->", A, own, A))
        H_N = np.dot(H_m.transpose(1, 0, 2).reshape(3, -1), N_m.reshape(-1, 3))  # sum_l H_l N_l (3, 3)
        self.cross += float(np.einsum("ac,ac->", A @ own, H_N))
        self.HH += np.dot(H_c.transpose(2, 0, 1).reshape(m, -1), H_c.reshape(-1, m))
        self.NN += np.dot(
            (N_n @ own).transpose(1, 0, 2).reshape(m, -1), N_n.transpose(0, 2, 1).reshape(-1, m)
        )
        self.s_N += N_n.sum(axis=0)
        self.s_H += H_m.sum(axis=0)
        self.n_both += len(H_m)

    def total(self) -> float:
        """``E |d r|^2`` (mm^2) of every load case added."""
        A, shared, s_N, s_H, HH = self.A, self.shared, self.s_N, self.s_H, self.HH
        spread = float(np.einsum("ij,ij->", HH, self.NN))
        # G_l = m_l A + H_l s_N over the counted l: sum_l tr(G_l shared G_l^T), expanded
        common = (
            self.n_both * float(np.einsum("ab,bc,ac->", A, shared, A))
            + 2.0 * float(np.einsum("ab,bc,dc,ad->", A, shared, s_N, s_H))
            + float(np.einsum("ia,ab,jb,ji->", s_N, shared, s_N, HH))
        )
        return float(self.direct + 2.0 * self.cross + spread + common)


def _blocked_gram(sensitivity: Callable[[np.ndarray], np.ndarray], rows: np.ndarray) -> np.ndarray:
    """:func:`_translation_gram` of ``sensitivity(rows)``, taken over blocks of :data:`CHUNK` rows."""
    total = None
    for lo in range(0, max(len(rows), 1), CHUNK):
        part = _translation_gram(sensitivity(rows[lo : lo + CHUNK]))
        total = part if total is None else total + part
    assert total is not None
    return total


def _translation_gram(S: np.ndarray) -> np.ndarray:
    """``sum_l T_l T_l^T`` (n, n) of the translation columns ``T_l`` of sensitivities S (L, n, 6)."""
    T = S[..., 3:]
    return np.einsum("lia,lja->ij", T, T)


def _n_outputs(kind: JointType) -> int:
    return 3 * (kind.has_location + kind.has_axis + kind.has_axis2)


def summarise_covariance(
    method: str, noise: float, kind: JointType, estimate: JointEstimate, cov: np.ndarray, draws=None
):
    """A JointUncertainty from the covariance of the stacked outputs (location, axis, axis2: those the
    type has, 3 rows each, mm and rad); NaN blocks (not computable) give NaN figures."""
    blocks: dict[str, np.ndarray] = {}
    k = 0
    for name, has in (("location", kind.has_location), ("axis", kind.has_axis), ("axis2", kind.has_axis2)):
        if has:
            blocks[name] = cov[k : k + 3, k : k + 3]
            k += 3
    angular: dict[str, tuple[float | None, float | None]] = {}
    for name in ("axis", "axis2"):
        block, u = blocks.get(name), getattr(estimate, name)
        if block is None or u is None:
            angular[name] = (None, None)
            continue
        if not np.isfinite(block).all():
            angular[name] = (float("nan"), float("nan"))
            continue
        E = tangent_bases(np.asarray(u, dtype=float))
        values = np.clip(np.linalg.eigvalsh(E.T @ (0.5 * (block + block.T)) @ E), 0, None)  # rad^2
        angular[name] = (
            float(np.degrees(np.sqrt(values.sum()))),
            float(np.degrees(np.sqrt(CHI2_95[2] * values.max()))),
        )
    return JointUncertainty(
        method=method,
        noise_mm=float(noise),
        covariance_mm2=blocks.get("location"),
        axis_sigma_deg=angular["axis"][0],
        axis_cone_95_deg=angular["axis"][1],
        axis2_sigma_deg=angular["axis2"][0],
        axis2_cone_95_deg=angular["axis2"][1],
        draws=draws,
    )


def _fit(points: np.ndarray, used: np.ndarray, reference: int) -> tuple[np.ndarray, np.ndarray]:
    """Poses (..., L, 3, 3), (..., L, 3) of one part's marks (..., L, M, 3); reference = identity."""
    fit = fit_poses(points[..., reference : reference + 1, :, :], points, used=used)
    R, t = fit.R_world_part.copy(), fit.t_world_part.copy()
    R[..., reference, :, :] = np.eye(3)
    t[..., reference, :] = 0.0
    return R, t


def monte_carlo_poses(
    points: np.ndarray,
    used: np.ndarray,
    reference: int,
    sigma: float,
    draws: int,
    rng: np.random.Generator,
    factors: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Poses of every part for ``draws`` noisy copies of the data.

    Parameters
    ----------
    points : ndarray, shape (L, P, M, 3), mm
    used : ndarray of bool, shape (L, P, M)
    sigma : float
        The noise, 1-sigma per coordinate, mm (with ``factors``: their scale).
    factors : ndarray, shape (L, P, M, 3, 3), optional
        Each mark's noise is ``sigma C z``, ``z`` standard normal (see :func:`first_order`).

    Returns
    -------
    R_world_part : ndarray, shape (draws, L, P, 3, 3)
    t_world_part : ndarray, shape (draws, L, P, 3), mm
    """
    if factors is None:
        noisy = points[None] + rng.normal(scale=sigma, size=(draws, *points.shape))
    else:
        z = rng.normal(size=(draws, *points.shape))
        noisy = points[None] + sigma * np.einsum("lpmab,nlpmb->nlpma", factors, z)
    # Fit part by part: arrays (draws, P, L, M, 3) with the load cases next to the marks.
    R, t = _fit(np.swapaxes(noisy, 1, 2), np.swapaxes(used, 0, 1), reference)
    return np.swapaxes(R, 1, 2), np.swapaxes(t, 1, 2)


def sample_uncertainty(
    kind: JointType,
    estimate: JointEstimate,
    context: JointContext,
    R_world: tuple[np.ndarray, np.ndarray],
    t_world: tuple[np.ndarray, np.ndarray],
) -> tuple[JointUncertainty, np.ndarray | None]:
    """Uncertainty of one joint from the scatter of its re-solved Monte Carlo copies, and their
    mean shift.

    Each draw goes through ``kind.solve``, the solver of the nominal estimate, started at it.

    Parameters
    ----------
    R_world, t_world : pairs of ndarray, (N, L, 3, 3) and (N, L, 3)
        Poses of S1 and S2 in the load cases of the joint, for N draws.

    Returns
    -------
    uncertainty : JointUncertainty
        ``method="monte_carlo"``.
    shift : ndarray, shape (3,), mm, or None
        The mean of the copies' locations minus the estimate's (None without a location). The
        copies carry the data's noise and as much again, so the shift estimates the bias the noise
        gives the estimate (errors in variables; the simulation-extrapolation idea, one step).
    """
    R_1_2, t_1_2 = relative_motion(R_world[0], t_world[0], R_world[1], t_world[1])
    params = kind.solve(R_1_2, t_1_2, context, start=estimate.params)
    values = _outputs(params)
    cov = np.cov(values, rowvar=False)
    shift = None if estimate.location is None else values[:, :3].mean(axis=0) - estimate.location
    uncertainty = summarise_covariance(
        "monte_carlo", context.mark_noise_mm, kind, estimate, np.atleast_2d(cov), draws=len(values)
    )
    return uncertainty, shift
