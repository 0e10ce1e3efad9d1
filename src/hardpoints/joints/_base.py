"""What every joint estimator takes and returns, and the numerics they share.

Every estimator is batched over a leading axis of K motions (the nominal estimate is K = 1;
Monte Carlo draws are K = N) and goes through the same two solvers: :func:`least_squares_near`
(one rank rule) and :func:`levenberg_marquardt` (one damped Gauss-Newton).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np

from ..geometry import angles_and_axes_from_matrices, cross, norms, skew
from ..result import JointUncertainty

__all__ = [
    "RelativeMotion",
    "JointContext",
    "JointEstimate",
    "Linearization",
    "Params",
    "least_squares_near",
    "mark_factors",
    "levenberg_marquardt",
    "levenberg_marquardt_normal",
]

#: Singular values below this fraction of the largest are treated as zero (numerical rank).
RANK_TOLERANCE = 1e-10

#: Singular values of a relative rotation's ``R - I`` below this (rad) are no rotation at all: the
#: rounding of a rotation fitted to marks is about 1e-15 rad.
ROTATION_FLOOR = 1e-12

#: An axis whose first-order 1-sigma direction error exceeds this is undetermined (degrees).
MAX_AXIS_SIGMA_DEG = 5.0


@dataclass(frozen=True, eq=False)
class RelativeMotion:
    """The motion of S2 seen from S1 over the load cases where both parts have a pose.

    Attributes
    ----------
    R_1_2 : ndarray, shape (L, 3, 3)
        Rotation of S2's frame into S1's frame in each load case.
    t_1_2 : ndarray, shape (L, 3), mm
        Translation of S2's frame into S1's frame in each load case.
    load_cases : tuple of str, length L
    reference : int
        Index of the reference load case (identity motion) in these arrays.
    """

    R_1_2: np.ndarray
    t_1_2: np.ndarray
    load_cases: tuple[str, ...]
    reference: int

    @property
    def moving(self) -> np.ndarray:
        """(L,) bool: every load case but the reference one."""
        keep = np.ones(len(self.load_cases), dtype=bool)
        keep[self.reference] = False
        return keep

    def points(self, x_2: np.ndarray) -> np.ndarray:
        """Positions in S1's frame, shape (L, 3) mm, of the S2 point ``x_2`` (3,) mm."""
        return np.einsum("lij,j->li", self.R_1_2, x_2) + self.t_1_2


@dataclass(frozen=True, eq=False)
class JointContext:
    """What an estimator knows besides the motion: the marks, the noise, the user's guess.

    Attributes
    ----------
    parts : tuple of str
        ``(S1, S2)``, for the messages.
    reference_point : ndarray, shape (3,), mm
        A point near the joint: the user's guess, else the centroid of both parts' marks.
        Picks the reported point on an axis, and the coordinate of a centre along a direction
        the data do not determine.
    mark_noise_mm : float
        Mark noise, 1-sigma per coordinate.
    marks_1, marks_2 : ndarray, shape (M, 3), mm
        Reference coordinates of the marks of S1 and S2 (for the noise model of the notes).
    max_sigma_mm : float
        A joint whose 1-sigma uncertainty exceeds this along some direction is undetermined.
    guess : ndarray, shape (3,), mm, or None
        The user's guess, if any.
    solver : str
        ``"default"`` or ``"paper"`` (sphere-on-line joints only).
    factors : tuple
        Per part, S1 then S2: ``(1/n, centroid (3,) mm, J^+ (3, 3) mm^-2)`` of its marks
        (:func:`mark_factors`); formed here from ``marks_1`` and ``marks_2`` when not given (empty):
        the pipeline forms those of every part once, for all the joints it carries.

    Notes
    -----
    Noise model of the notes (a quick figure; the uncertainty itself is propagated exactly to
    first order by :mod:`hardpoints.uncertainty`): a pose fitted to ``n`` marks at ``a_i``
    (centroid ``m``, inertia ``J = sum |a_i - m|^2 I - (a_i - m)(a_i - m)^T``), each measured
    twice (reference and load case) with noise ``sigma``, moves a point ``x`` of the part by a
    random vector of covariance ``2 sigma^2 (I / n + K J^-1 K^T)``, ``K = [x - m]_x``.
    """

    parts: tuple[str, str]
    reference_point: np.ndarray
    mark_noise_mm: float
    marks_1: np.ndarray
    marks_2: np.ndarray
    max_sigma_mm: float = 50.0
    guess: np.ndarray | None = None
    solver: str = "default"
    factors: tuple[tuple[float, np.ndarray, np.ndarray], ...] = field(default=(), repr=False)

    def __post_init__(self) -> None:
        if not self.factors:  # the covariance model below reuses them for every point
            object.__setattr__(self, "factors", tuple(mark_factors((self.marks_1, self.marks_2))))

    def point_covariance(self, x: np.ndarray) -> np.ndarray:
        """Covariance (3, 3), mm^2, of the displacement of the S2 point ``x`` seen from S1."""
        cov = np.zeros((3, 3))
        for inv_n, m, J_inv in self.factors:
            K = skew(np.asarray(x, dtype=float) - m)
            cov += inv_n * _AXES + K @ J_inv @ K.T
        return 2.0 * self.mark_noise_mm**2 * cov

    def displacement_noise_mm(self, x: np.ndarray) -> float:
        """Typical 1-sigma (rms over the axes) of the displacement of the S2 point ``x``, mm."""
        return float(np.sqrt(np.trace(self.point_covariance(x)) / 3.0))

    @property
    def rotation_noise_rad(self) -> float:
        """1-sigma of the relative rotation about its worst axis, rad."""
        worst = sum(np.linalg.eigvalsh(J_inv).max() for _, _, J_inv in self.factors)
        return float(np.sqrt(2.0 * self.mark_noise_mm**2 * worst))


def mark_factors(marks: Sequence[np.ndarray]) -> list[tuple[float, np.ndarray, np.ndarray]]:
    """Per part of ``marks`` (each (M, 3), mm, finite): ``(1/M, centroid (3,) mm, J^+ (3, 3) mm^-2)``,
    ``J`` the inertia of its marks about their centroid (:class:`JointContext`'s noise model); the
    pseudo-inverses of every part in one stacked ``pinv``, each as alone."""
    parts, inertias = [], []
    for each in marks:
        m = np.add.reduce(each, axis=0) / len(each)  # the mean's sum and division, fewer calls
        a = each - m
        parts.append((1.0 / len(each), m))
        inertias.append((a**2).sum() * _AXES - a.T @ a)
    J_inv = np.linalg.pinv(np.stack(inertias))
    return [(*part, J) for part, J in zip(parts, J_inv, strict=True)]


@dataclass(frozen=True, eq=False)
class Params:
    """The parameters of a joint for a batch of K motions.

    Attributes
    ----------
    location : ndarray, shape (K, 3), mm, or None
        Centre or point of the axis; None for a type without one (prismatic).
    axis, axis2 : ndarray, shape (K, 3), or None
        Unit vectors.
    extra : dict of str to ndarray
        Type-specific unknowns that are not reported (a point of a sphere-on-line joint's line),
        each with the batch axis first.
    """

    location: np.ndarray | None
    axis: np.ndarray | None = None
    axis2: np.ndarray | None = None
    extra: dict[str, np.ndarray] = field(default_factory=dict)

    def __len__(self) -> int:
        first = next(v for v in (self.location, self.axis, self.axis2) if v is not None)
        return len(first)

    def one(self, k: int = 0) -> Params:
        """The ``k``-th element as a batch of one."""
        pick = lambda v: None if v is None else v[k : k + 1]  # noqa: E731
        return Params(
            pick(self.location),
            pick(self.axis),
            pick(self.axis2),
            {n: v[k : k + 1] for n, v in self.extra.items()},
        )


class Linearization(Protocol):
    """A joint's estimate as the root of its optimality conditions, for the implicit function theorem.

    ``x`` (n, size) are local coordinates about the nominal estimate (0: the nominal), complex
    allowed (the uncertainty differentiates by complex step). The conditions are a sum over the
    load cases of terms that each depend on that load case's motion only, plus a constant:
    ``F(x) = sum_l terms(x, R_l, t_l) + constant(x) = 0`` at the estimate.
    """

    size: int

    def parameters(self, x: np.ndarray) -> Params:
        """The joint's parameters at local coordinates ``x`` (n, size)."""
        ...

    def conditions(
        self, x: np.ndarray, R_1_2: np.ndarray, t_1_2: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """``(terms (n, L, size), constant (n, size))`` for motions R_1_2 (n, L, 3, 3), t_1_2 (n, L, 3)."""
        ...


@dataclass(eq=False)
class JointEstimate:
    """The nominal estimate of one joint, with what the pipeline reports of it.

    Attributes
    ----------
    params : Params
        The estimate, a batch of one.
    residuals_mm : ndarray, shape (L,), mm
        Per load case, how far the data are from the joint's defining equations; NaN where
        a load case carries no equation (the reference case of a fixed-point equation).
    singular_values : ndarray
        Singular values (or eigenvalues) of the estimator's equations, largest first.
    well_determined : bool
        False where the motion cannot fix the joint whatever the noise (a sphere-on-line
        joint that does not slide); the uncertainty decides the rest.
    notes : list of str
        Plain-words remarks (a residual too large for the noise, a bushing's deflection...).
    extra : dict
        Type-specific figures (solver, travel per load case as an (L,) array, deflection...).
    """

    params: Params
    residuals_mm: np.ndarray
    singular_values: np.ndarray
    well_determined: bool = True
    notes: list[str] = field(default_factory=list)
    extra: dict[str, Any] = field(default_factory=dict)

    @property
    def location(self) -> np.ndarray | None:
        """(3,) mm, or None."""
        return None if self.params.location is None else self.params.location[0]

    @property
    def axis(self) -> np.ndarray | None:
        """(3,), or None."""
        return None if self.params.axis is None else self.params.axis[0]

    @property
    def axis2(self) -> np.ndarray | None:
        """(3,), or None."""
        return None if self.params.axis2 is None else self.params.axis2[0]


# ---------------------------------------------------------------------------------- solvers
def least_squares_near(
    M: np.ndarray, b: np.ndarray, near: np.ndarray, rank: int | None = None
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Batched least squares ``min |M x - b|``, nearest ``near`` along undetermined directions.

    The one rank rule of the package: directions whose singular value is below
    ``RANK_TOLERANCE`` times the largest (or beyond the first ``rank`` ones) take their
    component from ``near``.

    Parameters
    ----------
    M : ndarray, shape (K, n, p)
    b : ndarray, shape (K, n)
    near : ndarray, shape (p,) or (K, p)

    Returns
    -------
    x : ndarray, shape (K, p)
    singular_values : ndarray, shape (K, min(n, p)), largest first
    Vt : ndarray, shape (K, min(n, p), p)
        Rows are the right singular vectors, in the order of ``singular_values``.
    """
    U, s, Vt = np.linalg.svd(M, full_matrices=False)
    keep = s > RANK_TOLERANCE * np.maximum(s[:, :1], 1e-300)
    if rank is not None:
        keep &= np.arange(s.shape[-1]) < rank
    near = np.broadcast_to(near, (len(M), M.shape[-1]))
    along_near = np.einsum("kij,kj->ki", Vt, near)
    with np.errstate(divide="ignore", invalid="ignore"):
        solved = np.einsum("kni,kn->ki", U, b) / s
    coefficients = np.where(keep, solved, along_near)
    return np.einsum("kij,ki->kj", Vt, coefficients), s, Vt


def levenberg_marquardt(
    residual_and_jacobian: Callable[[Any], tuple[np.ndarray, np.ndarray]],
    x0: Any,
    retract: Callable[[Any, np.ndarray], Any],
    max_iterations: int = 100,
    tol: float = 1e-15,
    step_scale: np.ndarray | float = 1.0,
) -> tuple[Any, np.ndarray]:
    """Minimise ``|r_k(x_k)|^2`` for K independent problems at once (Levenberg-Marquardt).

    Marquardt's diagonal scaling; each problem has its own damping and stops on its own when a
    step no longer lowers its cost by more than ``tol`` (relative), or would move every parameter
    by less than 1e-13 of its ``step_scale`` (then it is not taken: a problem started at its own
    solution stays there to the last bit).

    Parameters
    ----------
    residual_and_jacobian : callable
        ``f(x) -> (r (K, n), J (K, n, p))``, ``J`` in the coordinates of the steps.
    x0 : tuple of ndarray
        Starting parameters, each with the batch axis first, as ``retract`` understands them.
    retract : callable
        ``retract(x, step (K, p)) -> x``: apply a step (on a manifold: unit vectors stay unit).
    step_scale : float or ndarray, shape (p,) or (K, p)
        The size of each parameter (mm for a point far from the origin, 1 for a tangent step).

    Returns
    -------
    x : tuple of ndarray
    iterations : ndarray of int, shape (K,)
    """

    def normal(x: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        r, J = residual_and_jacobian(x)
        JT = np.swapaxes(J, 1, 2)
        return JT @ J, (JT @ r[..., None])[..., 0], (r * r).sum(axis=-1)

    return levenberg_marquardt_normal(normal, x0, retract, max_iterations, tol, step_scale)


def levenberg_marquardt_normal(
    normal: Callable[[Any], tuple[np.ndarray, np.ndarray, np.ndarray]],
    x0: Any,
    retract: Callable[[Any, np.ndarray], Any],
    max_iterations: int = 100,
    tol: float = 1e-15,
    step_scale: np.ndarray | float = 1.0,
    floor: float = 0.0,
    give_up: Callable[[np.ndarray, np.ndarray], np.ndarray] | None = None,
) -> tuple[Any, np.ndarray]:
    """:func:`levenberg_marquardt` from the normal equations: ``normal(x) -> (J^T J (K, p, p),
    J^T r (K, p), |r|^2 (K,))``, for residuals too many to hold whose Gram matrix is cheap (sums
    over the load cases of products of a few numbers, formed once). The other arguments and the
    result as there; ``floor``: a problem whose step is refused although the Gauss-Newton model
    predicts it lowers the cost by at most ``floor`` times the cost has converged (the cost's own
    rounding refused it: without a floor the damping climbs tenfold a step until the step is
    tiny, some twenty refusals). ``give_up(cost (K,), decrease (K,)) -> (K,) bool``, after each
    iteration, with every problem's cost and what its step took off it (0 where refused): the
    problems of a step taken for which it is True stop there (starts of a multi-start search that
    can no longer matter); the others' iterates are those without it."""
    x = x0
    A, g, cost = normal(x)
    K, p = g.shape
    eye = np.eye(p)
    lam = np.full(K, 1e-6)
    active = np.ones(K, dtype=bool)
    iterations = np.zeros(K, dtype=int)
    small = 1e-13 * np.asarray(step_scale)  # a step at most this (each parameter) is at the rounding level
    for _ in range(max_iterations):
        scale = np.maximum(np.einsum("kii->ki", A), 1e-300)
        damped = A + (lam[:, None] * scale)[:, :, None] * eye
        try:
            step = -np.linalg.solve(damped, g[..., None])[..., 0]
        except np.linalg.LinAlgError:  # one singular problem of the batch: it stops, the others go on
            step = np.zeros_like(g)
            for k in np.flatnonzero(active):
                try:
                    step[k] = -np.linalg.solve(damped[k], g[k])
                except np.linalg.LinAlgError:
                    active[k] = False
        step = np.where(active[:, None] & np.isfinite(step).all(axis=-1, keepdims=True), step, 0.0)
        # A step at the rounding level: the problem has converged where it is.
        tiny = (np.abs(step) <= small).all(axis=-1)
        x_new = retract(x, step)
        A_new, g_new, cost_new = normal(x_new)
        better = active & ~tiny & (cost_new <= cost)
        converged = tiny | (better & (cost - cost_new <= tol * np.maximum(cost, 1e-300)))
        if floor > 0.0:
            refused = active & ~better
            if refused.any():  # the model only where a step was refused
                model = -(2.0 * np.einsum("ki,ki->k", g, step) + np.einsum("ki,kij,kj->k", step, A, step))
                converged |= refused & (model <= floor * cost)
        if give_up is not None:
            current, taken_off = np.where(better, cost_new, cost), np.where(better, cost - cost_new, 0.0)
            converged |= better & give_up(current, taken_off)
        if better.all():  # every problem takes its step (what the np.where below would pick, uncopied)
            x, A, g, cost = x_new, A_new, g_new, cost_new
        elif better.any():
            x = tuple(np.where(_expand(better, a), b, a) for a, b in zip(x, x_new))
            A = np.where(better[:, None, None], A_new, A)
            g = np.where(better[:, None], g_new, g)
            cost = np.where(better, cost_new, cost)
        iterations += active
        lam = np.where(better, np.maximum(lam / 10.0, 1e-12), lam * 10.0)
        active &= ~converged & (lam <= 1e12)
        if not active.any():
            break
    return x, iterations


def _expand(mask: np.ndarray, like: np.ndarray) -> np.ndarray:
    return mask.reshape(mask.shape + (1,) * (like.ndim - 1))


# ---------------------------------------------------------------------------------- vectors
def canonical_sign(u: np.ndarray) -> np.ndarray:
    """The unit vectors ``u`` (..., 3) or ``-u``, whichever has its largest component positive."""
    u = np.asarray(u, dtype=float)
    u = u / norms(u, keepdims=True)
    largest = np.take_along_axis(u, np.argmax(np.abs(u), axis=-1)[..., None], axis=-1)
    return np.where(largest >= 0, u, -u)


def unit(v: np.ndarray) -> np.ndarray:
    """``v / |v|`` along the last axis, written so that it also takes complex arrays (complex step)."""
    return v / np.sqrt(np.einsum("...i,...i->...", v, v))[..., None]


def tangent_frame(u: np.ndarray, helper: np.ndarray) -> np.ndarray:
    """Two unit vectors across ``u`` (K, 3), smooth in ``u``: ``e1 = unit(helper x u)``, ``e2 = u x e1``.

    ``helper`` (3,) or (K, 3) is a fixed direction away from ``u`` (the axis of ``u``'s smallest
    component at the nominal), so the frame is a smooth function of ``u`` near the nominal: the
    complex step and the Jacobians of the solvers use it. Returns (K, 3, 2).
    """
    e1 = unit(cross(helper, u))
    frame = np.empty(e1.shape + (2,), dtype=e1.dtype)
    frame[..., 0] = e1
    frame[..., 1] = cross(u, e1)
    return frame


#: The identity (3, 3), formed once: its rows are the coordinate axes of :func:`helper_axis`.
_AXES = np.eye(3)
_AXES.flags.writeable = False


def helper_axis(u: np.ndarray) -> np.ndarray:
    """The coordinate axis farthest from each unit vector ``u`` (K, 3): (K, 3)."""
    return _AXES.take(np.abs(np.real(u)).argmin(axis=-1), axis=0)


def hemisphere_directions(n: int) -> np.ndarray:
    """About ``n`` unit vectors spread evenly over a hemisphere (a Fibonacci lattice).

    Every line direction is within about ``sqrt(2 pi / n)`` rad of one of them, up to sign.

    Returns
    -------
    ndarray, shape (n, 3)
    """
    k = np.arange(n) + 0.5
    z = k / n
    phi = np.pi * (3.0 - np.sqrt(5.0)) * k
    r = np.sqrt(1.0 - z**2)
    return np.stack([r * np.cos(phi), r * np.sin(phi), z], axis=-1)


# ---------------------------------------------------------------------------------- reporting
def rms(values: np.ndarray) -> float:
    """Root mean square of the finite values (0.0 for none)."""
    values = np.asarray(values, dtype=float)
    values = values[np.isfinite(values)]
    return float(np.sqrt(np.add.reduce(values**2) / values.size)) if values.size else 0.0  # np.mean's steps


def fmt_vector(v: np.ndarray, digits: int = 3) -> str:
    """A vector for a message: ``[0.123, -0.992, 0.000]``."""
    return "[" + ", ".join(f"{x:.{digits}f}" for x in v) + "]"


def rank_deficient(singular_values: np.ndarray, rank: int, floor: float = ROTATION_FLOOR) -> bool:
    """True when fewer than ``rank`` singular values stand above ``RANK_TOLERANCE`` of the largest
    and above ``floor`` (the singular values of stacked ``R - I``: rad, by default)."""
    s = np.asarray(singular_values, dtype=float)
    return bool(len(s) < rank or not s[rank - 1] > max(RANK_TOLERANCE * s[0], floor, 1e-300))


def assess_point(
    motion: RelativeMotion,
    context: JointContext,
    uncertainty: JointUncertainty,
    singular_values: np.ndarray,
    what: str = "the centre",
) -> tuple[bool, list[str]]:
    """Is a point found from fixed-point equations determined? If not, say why in plain words.

    Undetermined: its equations are rank-deficient, or its 1-sigma along some direction is
    above ``max_sigma_mm``; the note names the direction and, from the relative rotations, the
    motion that would fix it. Weak (a note only): a 1-sigma above a tenth of ``max_sigma_mm``.
    An uncertainty that was not computed (NaN) leaves the verdict to the equations.
    """
    sigma, directions = uncertainty.sigma_mm.copy(), uncertainty.sigma_directions
    deficient = rank_deficient(singular_values, 3)
    if deficient:
        sigma[0] = np.inf
        directions = np.asarray(_weakest_direction(motion))[None]
    s1, s2 = context.parts
    notes: list[str] = []
    known = not np.isnan(sigma[0])
    well = bool(not known or sigma[0] <= context.max_sigma_mm)
    weak = canonical_sign(directions[0])
    size = "unbounded" if not np.isfinite(sigma[0]) else f"{sigma[0]:.3g} mm"
    if not well:
        angles, axes = angles_and_axes_from_matrices(motion.R_1_2[motion.moving])
        largest = float(np.degrees(angles.max())) if angles.size else 0.0
        if largest < 1e-6 or not np.isfinite(largest):
            notes.append(
                f"{s2} barely rotates relative to {s1} (largest relative rotation {largest:.2g} deg): "
                f"{what} is not determined; load the mechanism so that {s2} turns relative to {s1}"
            )
        else:
            turning = angles > 0.05 * angles.max()
            spread = float(np.degrees(np.arccos(np.clip(np.abs(axes[turning] @ weak), 0, 1)).max()))
            notes.append(
                f"all relative rotations of {s2} seen from {s1} (up to {largest:.2g} deg) turn about one "
                f"axis {fmt_vector(weak)} within {spread:.2g} deg: {what} is not determined along that "
                f"axis (1-sigma {size}); add load cases that turn {s2} about another axis"
            )
    elif known and sigma[0] > 0.1 * context.max_sigma_mm:
        notes.append(f"{what} is weakly determined along {fmt_vector(weak)}: 1-sigma {size}")
    return well, notes


def _weakest_direction(motion: RelativeMotion) -> np.ndarray:
    """The direction the fixed-point equations fix least: their smallest right singular vector."""
    M = (motion.R_1_2[motion.moving] - np.eye(3)).reshape(-1, 3)
    if not len(M):
        return np.array([0.0, 0.0, 1.0])
    return np.linalg.svd(M, full_matrices=False)[2][-1]


def assess_axis(
    context: JointContext, uncertainty: JointUncertainty, what: str = "the axis"
) -> tuple[bool, list[str]]:
    """Is an axis direction determined (1-sigma at most ``MAX_AXIS_SIGMA_DEG``)?"""
    sigma = uncertainty.axis_sigma_deg
    if sigma is not None and not np.isnan(sigma) and not sigma <= MAX_AXIS_SIGMA_DEG:
        size = "unbounded" if not np.isfinite(sigma) else f"{sigma:.3g} deg"
        return False, [
            f"{what} is not determined (1-sigma {size}): {context.parts[1]} moves too little relative to "
            f"{context.parts[0]} to fix its direction; add load cases with more motion"
        ]
    return True, []


def misfit_note(residuals_mm: np.ndarray, context: JointContext, kind: str) -> list[str]:
    """A note when the residual is far above what the noise explains (a wrong joint type?)."""
    value = rms(residuals_mm)
    floor = max(context.displacement_noise_mm(context.reference_point), 1e-6)
    if value > 10.0 * floor and value > 1e-3:
        return [
            f"rms residual {value:.3g} mm is {value / floor:.0f} times what the mark noise explains: "
            f"the motion of {context.parts[1]} seen from {context.parts[0]} is not that of an ideal {kind} "
            "joint (elastic, or another joint type?)"
        ]
    return []
