"""Joints with an axis: revolute, cylindrical and prismatic.

``revolute``: S2 turns about an axis fixed in S1. ``cylindrical``: S2 turns about and
slides along an axis fixed in S1. ``prismatic``: S2 slides along a direction of S1.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..geometry import angles_and_axes_from_matrices
from ..result import JointUncertainty
from ._base import (
    JointContext,
    JointEstimate,
    Params,
    RelativeMotion,
    assess_axis,
    canonical_sign,
    helper_axis,
    least_squares_near,
    misfit_note,
    rank_deficient,
    tangent_frame,
    unit,
)

__all__ = [
    "solve_revolute",
    "solve_cylindrical",
    "solve_prismatic",
    "AxisLinearization",
    "PrismaticLinearization",
    "describe_revolute",
    "describe_cylindrical",
    "describe_prismatic",
    "assess_axis_joint",
    "assess_prismatic",
]


def _kernel_axis(A: np.ndarray) -> np.ndarray:
    """Unit axes (K, 3): the right singular vector of the smallest singular value of the stacked ``A``."""
    return np.linalg.svd(A.reshape(len(A), -1, 3), full_matrices=False)[2][:, 2]


def _point_in_plane(B: np.ndarray, b: np.ndarray, u: np.ndarray, near: np.ndarray) -> np.ndarray:
    """``c = E y + u (u . near)`` minimising ``|B c - b|`` with ``E`` across ``u``: (K, 3).

    B (K, n, 3), b (K, n), u (K, 3) unit, near (3,). Along a direction of the plane that ``B``
    does not fix (no rotation), ``c`` takes the coordinate of ``near`` (the rank rule of
    :func:`~hardpoints.joints._base.least_squares_near`).
    """
    E = tangent_frame(u, helper_axis(u))
    along = u * (u @ near)[:, None]
    BE = np.einsum("kni,kia->kna", B, E)
    rhs = b - np.einsum("kni,ki->kn", B, along)
    y, _, _ = least_squares_near(BE, rhs, np.einsum("kia,i->ka", E, near))
    return np.einsum("kia,ka->ki", E, y) + along


def solve_revolute(
    R_1_2: np.ndarray, t_1_2: np.ndarray, context: JointContext, start: Params | None = None
) -> Params:
    """Axis and point of a revolute joint, for K motions at once (paper eqs. 11-16).

    The axis ``u`` minimises ``sum_l |(R_1_2[l] - I) u|^2`` over unit vectors: the right singular
    vector of the smallest singular value of the stacked ``A_l = R_1_2[l] - I``. The point ``c``
    minimises the displacement of the axis,

        sum_l | A_l c + t_1_2[l] |^2   over c with u . c = u . reference_point,

    the point of the axis nearest ``context.reference_point`` (the guess, else the centroid of
    both parts' marks). The problem is solved exactly: ``start`` is not needed.

    Parameters
    ----------
    R_1_2 : ndarray, shape (K, L, 3, 3)
    t_1_2 : ndarray, shape (K, L, 3), mm
    """
    A = R_1_2 - np.eye(3)
    u = _kernel_axis(A)
    K = len(A)
    c = _point_in_plane(A.reshape(K, -1, 3), -t_1_2.reshape(K, -1), u, context.reference_point)
    return Params(c, axis=_keep_sign(u, start))


def solve_cylindrical(
    R_1_2: np.ndarray, t_1_2: np.ndarray, context: JointContext, start: Params | None = None
) -> Params:
    """Axis and point of a cylindrical joint: a line of S2 that turns and slides along itself in S1.

    The axis ``u`` is found as for :func:`solve_revolute`, from the rotations alone; the point
    ``c`` then minimises the displacement across the axis,

        sum_l | P_u (A_l c + t_1_2[l]) |^2,  P_u = I - u u^T,   over c with u . c = u . reference_point.
    """
    A = R_1_2 - np.eye(3)
    u = _kernel_axis(A)
    P = np.eye(3) - u[:, :, None] * u[:, None, :]
    K, L = A.shape[:2]
    B = np.einsum("kij,kljm->klim", P, A).reshape(K, -1, 3)
    b = -np.einsum("kij,klj->kli", P, t_1_2).reshape(K, -1)
    c = _point_in_plane(B, b, u, context.reference_point)
    return Params(c, axis=_keep_sign(u, start))


def solve_prismatic(
    R_1_2: np.ndarray, t_1_2: np.ndarray, context: JointContext, start: Params | None = None
) -> Params:
    """Direction of a prismatic joint: S2 translates along one direction of S1.

    With ``d_l`` the displacement of ``context.reference_point`` (carried by S2) seen from S1,
    the direction ``u`` maximises ``sum_l (u . d_l)^2``, minimising ``sum_l |P_u d_l|^2``: the
    first right singular vector of the stacked ``d_l``. A prismatic joint has no centre.
    """
    r = context.reference_point
    d = np.einsum("klij,j->kli", R_1_2, r) + t_1_2 - r
    u = np.linalg.svd(d, full_matrices=False)[2][:, 0]
    return Params(None, axis=_keep_sign(u, start))


def _keep_sign(u: np.ndarray, start: Params | None) -> np.ndarray:
    """Unit axes with their largest component positive, or the sign of ``start``'s axis."""
    if start is None:
        return canonical_sign(u)
    assert start.axis is not None  # a start of the same joint type: it has an axis
    return np.where((np.einsum("ki,ki->k", u, np.broadcast_to(start.axis, u.shape)) < 0)[:, None], -u, u)


@dataclass(frozen=True, eq=False)
class AxisLinearization:
    """Optimality of a revolute or cylindrical joint's axis ``u`` and point ``c``.

    Local coordinates ``x = (a, b, c - c_0)``: ``u = unit(u_0 + E_0 (a, b))``. Conditions:
    ``E(u)^T sum_l A_l^T A_l u = 0`` (the axis, 2), ``E(u)^T sum_l A_l^T Q (A_l c + t_l) = 0`` (the
    point across the axis, 2; ``Q = I`` revolute, ``P_u`` cylindrical) and
    ``u . (c - reference_point) = 0`` (the point along the axis, 1).
    """

    nominal: Params
    reference_point: np.ndarray
    across: bool
    size: int = 5

    def _u(self, x: np.ndarray) -> np.ndarray:
        u0 = self.nominal.axis
        assert u0 is not None  # the nominal estimate of an axis joint has an axis
        return unit(u0 + np.einsum("kia,na->ni", tangent_frame(u0, helper_axis(u0)), x[:, :2]))

    def parameters(self, x: np.ndarray) -> Params:
        return Params(self.nominal.location + x[:, 2:], axis=self._u(x))

    def conditions(
        self, x: np.ndarray, R_1_2: np.ndarray, t_1_2: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        assert self.nominal.location is not None and self.nominal.axis is not None  # see _u
        u, c = self._u(x), self.nominal.location + x[:, 2:]
        E = tangent_frame(u, helper_axis(self.nominal.axis))
        A = R_1_2 - np.eye(3)
        Au = (A @ u[:, None, :, None])[..., 0]
        moved = (A @ c[:, None, :, None])[..., 0] + t_1_2
        if self.across:
            moved = moved - (moved @ u[:, :, None]) * u[:, None]
        terms = np.concatenate(
            [
                (np.swapaxes(A, -1, -2) @ Au[..., None])[..., 0] @ E,
                (np.swapaxes(A, -1, -2) @ moved[..., None])[..., 0] @ E,
                np.zeros(Au.shape[:2] + (1,), dtype=Au.dtype),
            ],
            axis=-1,
        )
        constant = np.zeros((len(x), 5), dtype=terms.dtype)
        constant[:, 4] = np.einsum("ni,ni->n", u, c - self.reference_point)
        return terms, constant


@dataclass(frozen=True, eq=False)
class PrismaticLinearization:
    """Optimality of a prismatic direction: ``E(u)^T sum_l d_l d_l^T u = 0``, ``x = (a, b)``."""

    nominal: Params
    reference_point: np.ndarray
    size: int = 2

    def _u(self, x: np.ndarray) -> np.ndarray:
        u0 = self.nominal.axis
        assert u0 is not None  # the nominal estimate of an axis joint has an axis
        return unit(u0 + np.einsum("kia,na->ni", tangent_frame(u0, helper_axis(u0)), x))

    def parameters(self, x: np.ndarray) -> Params:
        return Params(None, axis=self._u(x))

    def conditions(
        self, x: np.ndarray, R_1_2: np.ndarray, t_1_2: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        u = self._u(x)
        assert self.nominal.axis is not None  # see _u
        E = tangent_frame(u, helper_axis(self.nominal.axis))
        r = self.reference_point
        d = R_1_2 @ r + t_1_2 - r
        along = (d @ u[:, :, None])[..., 0]
        return (d * along[..., None]) @ E, np.zeros((len(x), 2), dtype=d.dtype)


def linearize_revolute(params: Params, context: JointContext, motion: RelativeMotion) -> AxisLinearization:
    """The optimality conditions of :func:`solve_revolute` about ``params`` (a batch of one)."""
    return AxisLinearization(params, context.reference_point, across=False)


def linearize_cylindrical(params: Params, context: JointContext, motion: RelativeMotion) -> AxisLinearization:
    """The optimality conditions of :func:`solve_cylindrical` about ``params`` (a batch of one)."""
    return AxisLinearization(params, context.reference_point, across=True)


def linearize_prismatic(
    params: Params, context: JointContext, motion: RelativeMotion
) -> PrismaticLinearization:
    """The optimality conditions of :func:`solve_prismatic` about ``params`` (a batch of one)."""
    return PrismaticLinearization(params, context.reference_point)


def describe_revolute(params: Params, motion: RelativeMotion, context: JointContext) -> JointEstimate:
    """Residual per load case: the displacement of ``c`` (mm; NaN in the reference case)."""
    return _describe_axis(params, motion, context, "revolute")


def describe_cylindrical(params: Params, motion: RelativeMotion, context: JointContext) -> JointEstimate:
    """Residual per load case: the displacement of ``c`` across the axis (mm); the slide along the
    axis in each load case is ``extra["slide_mm"]``."""
    estimate = _describe_axis(params, motion, context, "cylindrical")
    estimate.extra["slide_mm"] = motion.t_1_2 @ estimate.axis
    return estimate


def _describe_axis(params: Params, motion: RelativeMotion, context: JointContext, kind: str) -> JointEstimate:
    assert params.location is not None and params.axis is not None  # a revolute or cylindrical joint
    c, u = params.location[0], params.axis[0]
    M = (motion.R_1_2[motion.moving] - np.eye(3)).reshape(-1, 3)
    s = np.linalg.svd(M, compute_uv=False) if len(M) else np.zeros(3)
    moved = motion.points(c) - c
    if kind == "cylindrical":
        moved = moved - np.outer(moved @ u, u)
    residuals = np.linalg.norm(moved, axis=-1)
    residuals[motion.reference] = np.nan  # no equation in the reference load case
    return JointEstimate(
        params=params,
        residuals_mm=residuals,
        singular_values=s,
        notes=misfit_note(residuals[motion.moving], context, kind),
    )


def describe_prismatic(params: Params, motion: RelativeMotion, context: JointContext) -> JointEstimate:
    """Residual per load case: ``|P_u d_l|`` (mm); ``extra["slide_mm"]``: the travel along ``u``."""
    assert params.axis is not None  # a prismatic joint has an axis
    u = params.axis[0]
    r = context.reference_point
    moving = motion.moving
    d = motion.points(r) - r
    s = np.linalg.svd(d[moving], compute_uv=False) if moving.any() else np.zeros(3)
    residuals = np.linalg.norm(d - np.outer(d @ u, u), axis=-1)
    residuals[motion.reference] = np.nan
    s1, s2 = context.parts
    notes: list[str] = []
    angles, _ = angles_and_axes_from_matrices(motion.R_1_2[moving])
    if angles.size and angles.max() > 10 * max(context.rotation_noise_rad, 1e-9):
        notes.append(
            f"{s2} turns relative to {s1} by up to {np.degrees(angles.max()):.3g} deg: "
            "not a pure slide, is this joint prismatic?"
        )
    notes += misfit_note(residuals[moving], context, "prismatic")
    return JointEstimate(
        params=params, residuals_mm=residuals, singular_values=s, notes=notes, extra={"slide_mm": d @ u}
    )


def assess_axis_joint(
    motion: RelativeMotion, context: JointContext, estimate: JointEstimate, uncertainty: JointUncertainty
) -> tuple[bool, list[str]]:
    """Revolute and cylindrical joints: the axis' direction and its point must be bounded."""
    sigma = uncertainty.sigma_mm.copy()
    if rank_deficient(estimate.singular_values, 2):
        sigma[0] = np.inf
    s1, s2 = context.parts
    if not np.isnan(sigma[0]) and not sigma[0] <= context.max_sigma_mm:
        angles, _ = angles_and_axes_from_matrices(motion.R_1_2[motion.moving])
        largest = float(np.degrees(angles.max())) if angles.size else 0.0
        size = f"{sigma[0]:.3g} mm" if np.isfinite(sigma[0]) else "unbounded"
        return False, [
            f"{s2} barely rotates relative to {s1} (largest relative rotation {largest:.2g} deg): the axis "
            f"is not determined (1-sigma of its point {size}); load the mechanism so that {s2} turns further"
        ]
    return assess_axis(context, uncertainty)


def assess_prismatic(
    motion: RelativeMotion, context: JointContext, estimate: JointEstimate, uncertainty: JointUncertainty
) -> tuple[bool, list[str]]:
    """Prismatic joints: the direction must be bounded; a direction with too little travel is not."""
    well, notes = assess_axis(context, uncertainty, "the direction")
    if rank_deficient(estimate.singular_values, 1) and well:
        well, notes = False, ["the direction is not determined (no travel)"]
    if not well:
        travel = np.abs(np.asarray(estimate.extra["slide_mm"])).max()
        notes = [
            f"{context.parts[1]} barely slides relative to {context.parts[0]} (largest travel "
            f"{travel:.3g} mm): {notes[0]}"
        ]
    return well, notes
