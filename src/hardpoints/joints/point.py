"""Joints located as one point of S2 that does not move relative to S1.

``spherical``: a ball joint, whose centre is exactly fixed. ``elastic``: a rubber bushing,
located, as in the paper, as the point of S2 that moves least relative to S1.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..geometry import norms, skew
from ..result import JointUncertainty
from ._base import (
    JointContext,
    JointEstimate,
    Params,
    RelativeMotion,
    assess_point,
    least_squares_near,
    misfit_note,
    rms,
)

__all__ = [
    "solve_fixed_point",
    "describe_spherical",
    "describe_elastic",
    "FixedPointLinearization",
    "solve_fixed_points",
    "assess_fixed_point",
]


def solve_fixed_point(
    R_1_2: np.ndarray, t_1_2: np.ndarray, context: JointContext, start: Params | None = None
) -> Params:
    """The point of S2 that moves least relative to S1, for K motions at once (paper eqs. 7-10).

    Minimises, over the centre ``c`` (mm, S1's frame)::

        sum_l | (R_1_2[l] - I) c + t_1_2[l] |^2

    the squared displacement of ``c`` over the load cases, by SVD of the stacked matrix
    ``M = [R_1_2[l] - I]`` (the reference load case adds nothing). Along a direction where
    ``M`` has a (near) zero singular value the centre takes the coordinate of
    ``context.reference_point``. The problem is linear: ``start`` is not needed.

    Parameters
    ----------
    R_1_2 : ndarray, shape (K, L, 3, 3)
    t_1_2 : ndarray, shape (K, L, 3), mm
    """
    return solve_fixed_points(R_1_2, t_1_2, context.reference_point)


def solve_fixed_points(R_1_2: np.ndarray, t_1_2: np.ndarray, near: np.ndarray) -> Params:
    """:func:`solve_fixed_point` of K motions that each have their own context (the joints of a
    mechanism that turn about a point, as one batch): ``near`` (3,) or (K, 3), mm, each motion's
    ``context.reference_point``. R_1_2 (K, L, 3, 3), t_1_2 (K, L, 3) mm; ``location`` (K, 3) mm."""
    K = len(R_1_2)
    M = (R_1_2 - np.eye(3)).reshape(K, -1, 3)
    c, _, _ = least_squares_near(M, -t_1_2.reshape(K, -1), near)
    return Params(c)


@dataclass(frozen=True, eq=False)
class FixedPointLinearization:
    """Optimality of the least-moving point: ``sum_l A_l^T (A_l c + t_l) = 0``, ``A_l = R_l - I``.

    Local coordinates: ``x = c - c_0`` (3).
    """

    nominal: Params
    size: int = 3

    def parameters(self, x: np.ndarray) -> Params:
        return Params(self.nominal.location + x)

    def conditions(
        self, x: np.ndarray, R_1_2: np.ndarray, t_1_2: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        c = self.nominal.location + x
        A = R_1_2 - np.eye(3)
        # einsum, not matmul: 3x3 products over every load case, which BLAS would run on its threads,
        # slower than on one (issue 20)
        moved = np.einsum("...ij,...j->...i", A, c[:, None]) + t_1_2
        return np.einsum("...ji,...j->...i", A, moved), np.zeros_like(x)

    def jacobian(self, R_1_2: np.ndarray, t_1_2: np.ndarray) -> np.ndarray:
        """``dF / dx = sum_l A_l^T A_l`` (3, 3), exact (the conditions are linear in c); summed over
        blocks of 4096 load cases (rounding: a sum of the blocks' sums)."""
        total = np.zeros((3, 3))
        for lo in range(0, len(R_1_2), 4096):
            A = R_1_2[lo : lo + 4096] - np.eye(3)
            total += np.einsum("lji,ljk->ik", A, A)
        return total

    def motion_derivatives(self, R_1_2: np.ndarray, t_1_2: np.ndarray) -> np.ndarray:
        """``dF_l / dtheta_l`` (L, 3, 6) at the nominal, exact: with ``R' = exp([Omega]) R``,
        ``t' = t + T`` and ``m = A c + t``, ``dF = R^T [m]_x Omega + A^T (T - [R c]_x Omega)``."""
        assert self.nominal.location is not None  # a fixed point has a location
        c = self.nominal.location[0]
        A = R_1_2 - np.eye(3)
        Rc = np.einsum("lij,j->li", R_1_2, c)
        moved = Rc - c + t_1_2
        out = np.empty((len(R_1_2), 3, 6))
        out[..., :3] = np.einsum("lji,ljk->lik", R_1_2, skew(moved)) - np.einsum("lji,ljk->lik", A, skew(Rc))
        out[..., 3:] = np.swapaxes(A, -1, -2)
        return out


def linearize_fixed_point(
    params: Params, context: JointContext, motion: RelativeMotion
) -> FixedPointLinearization:
    """The optimality conditions of :func:`solve_fixed_point` about ``params`` (a batch of one)."""
    return FixedPointLinearization(params)


def describe_spherical(params: Params, motion: RelativeMotion, context: JointContext) -> JointEstimate:
    """Residuals (the displacement of the centre per load case, mm; NaN in the reference case),
    singular values of ``M``, and a note when the residual is far above the noise."""
    estimate = _describe(params, motion)
    estimate.notes += misfit_note(estimate.residuals_mm[motion.moving], context, "spherical")
    return estimate


def describe_elastic(params: Params, motion: RelativeMotion, context: JointContext) -> JointEstimate:
    """A rubber bushing (paper, section III.D): as :func:`describe_spherical`, plus its deflection.

    A bushing deflects under load, so no point is exactly fixed: the residual motion of the
    centre (``extra["deflection_rms_mm"]``, ``extra["deflection_max_mm"]``) measures the
    bushing deflection.
    """
    estimate = _describe(params, motion)
    moved = estimate.residuals_mm[motion.moving]
    deflection = rms(moved)
    estimate.extra["deflection_rms_mm"] = deflection
    estimate.extra["deflection_max_mm"] = float(moved.max()) if moved.size else 0.0
    assert estimate.location is not None  # an elastic joint has a centre
    noise = float(np.sqrt(np.trace(context.point_covariance(estimate.location))))  # of a 3D displacement
    estimate.notes.append(
        "elastic joint located as the point that moves least (paper, section III.D): its residual "
        f"motion, rms {deflection:.3g} mm (mark noise alone: about {noise:.2g} mm), is the part of the "
        "bushing deflection that a shift of the centre cannot explain"
    )
    return estimate


def _describe(params: Params, motion: RelativeMotion) -> JointEstimate:
    assert params.location is not None  # a spherical or elastic joint has a centre
    c = params.location[0]
    M = (motion.R_1_2[motion.moving] - np.eye(3)).reshape(-1, 3)
    s = np.linalg.svd(M, compute_uv=False) if len(M) else np.zeros(3)
    moved = motion.points(c) - c
    residuals = norms(moved)
    residuals[motion.reference] = np.nan  # no equation in the reference load case
    return JointEstimate(params=params, residuals_mm=residuals, singular_values=s)


def assess_fixed_point(
    motion: RelativeMotion, context: JointContext, estimate: JointEstimate, uncertainty: JointUncertainty
) -> tuple[bool, list[str]]:
    """Spherical and elastic joints: determined when the centre's 1-sigma is bounded."""
    return assess_point(motion, context, uncertainty, estimate.singular_values)
