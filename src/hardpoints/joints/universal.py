"""Universal (Cardan) joint: a centre, an axis fixed in S1 and an axis fixed in S2.

S2 turns relative to S1 about the axis ``a1`` of S1 and the axis ``a2`` of S2, which cross
at the centre and are perpendicular. The centre is a fixed point, found as for a
spherical joint; the axes satisfy ``a1 . R_1_2[l] a2 = 0`` in every load case.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..result import JointUncertainty
from ._base import (
    MAX_AXIS_SIGMA_DEG,
    JointContext,
    JointEstimate,
    Params,
    RelativeMotion,
    assess_point,
    canonical_sign,
    helper_axis,
    hemisphere_directions,
    levenberg_marquardt,
    tangent_frame,
    unit,
)
from .point import describe_spherical, solve_fixed_point

__all__ = [
    "solve_universal",
    "UniversalLinearization",
    "linearize_universal",
    "describe_universal",
    "assess_universal",
]

#: Directions tried for the S1 axis before the local refinement.
GRID_DIRECTIONS = 2000


def solve_universal(
    R_1_2: np.ndarray, t_1_2: np.ndarray, context: JointContext, start: Params | None = None
) -> Params:
    """Centre and both axes of a universal joint, for K motions at once.

    The centre minimises the fixed-point loss of :func:`~hardpoints.joints.point.solve_fixed_point`.
    The axes minimise, over unit ``a1`` (fixed in S1) and ``a2`` (fixed in S2)::

        sum_l ( a1 . R_1_2[l] a2 )^2

    (the reference load case included, where the axes are perpendicular). For a given ``a1``
    the best ``a2`` is the eigenvector of the smallest eigenvalue of ``sum_l R_l^T a1 a1^T R_l``:
    a grid of ``a1`` over the hemisphere finds the basin (skipped from a ``start``) and
    Levenberg-Marquardt on both refines it. ``axis`` is ``a1``, ``axis2`` is ``a2`` (both in
    the reference load case).

    Parameters
    ----------
    R_1_2 : ndarray, shape (K, L, 3, 3)
    t_1_2 : ndarray, shape (K, L, 3), mm
    """
    K = len(R_1_2)
    centre = solve_fixed_point(R_1_2, t_1_2, context).location
    if start is None:
        A1 = hemisphere_directions(GRID_DIRECTIONS)
        T = np.einsum("klpi,klqj->kpiqj", R_1_2, R_1_2)  # sum_l R_l[p, i] R_l[q, j]
        S = np.einsum("gp,gq,kpiqj->kgij", A1, A1, T)  # sum_l R_l^T a a^T R_l, per direction
        values, vectors = np.linalg.eigh(S)
        best = np.argmin(values[..., 0], axis=1)
        x0 = (A1[best], vectors[np.arange(K), best, :, 0])
    else:
        assert start.axis is not None and start.axis2 is not None  # a start of a universal joint
        x0 = (np.broadcast_to(start.axis, (K, 3)).copy(), np.broadcast_to(start.axis2, (K, 3)).copy())
    (a1, a2), iterations = levenberg_marquardt(lambda x: _axes_residuals(R_1_2, *x), x0, _step_axes)
    if start is None:
        a1, a2 = canonical_sign(a1), canonical_sign(a2)
    else:
        assert start.axis is not None and start.axis2 is not None  # a start of a universal joint
        a1, a2 = (np.where((np.einsum("ki,ki->k", a, np.broadcast_to(s, a.shape)) < 0)[:, None], -a, a)
                  for a, s in ((a1, start.axis), (a2, start.axis2)))  # fmt: skip
    return Params(centre, axis=a1, axis2=a2, extra={"iterations": iterations})


def _axes_residuals(R: np.ndarray, a1: np.ndarray, a2: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Residuals ``a1 . R_l a2`` (K, L) and their Jacobian (K, L, 4) in the tangents of a1 and a2.

    R (K, L, 3, 3), a1 and a2 (K, 3) unit.
    """
    Ra2 = (R @ a2[:, None, :, None])[..., 0]
    RTa1 = (a1[:, None, None, :] @ R)[..., 0, :]
    r = (Ra2 @ a1[:, :, None])[..., 0]
    J = np.concatenate(
        [Ra2 @ tangent_frame(a1, helper_axis(a1)), RTa1 @ tangent_frame(a2, helper_axis(a2))], axis=-1
    )
    return r, J


def _step_axes(x, step):
    """Turn both axes by tangent steps (K, 4), keeping them unit."""
    a1, a2 = x
    b1 = a1 + np.einsum("kia,ka->ki", tangent_frame(a1, helper_axis(a1)), step[:, :2])
    b2 = a2 + np.einsum("kia,ka->ki", tangent_frame(a2, helper_axis(a2)), step[:, 2:])
    return b1 / np.linalg.norm(b1, axis=-1, keepdims=True), b2 / np.linalg.norm(b2, axis=-1, keepdims=True)


@dataclass(frozen=True, eq=False)
class UniversalLinearization:
    """Optimality of a universal joint: the centre's fixed-point conditions and the axes'.

    Local coordinates ``x = (c - c_0, tangent of a1 (2), tangent of a2 (2))``. Conditions, with
    ``r_l = a1 . R_l a2``: ``sum_l A_l^T (A_l c + t_l) = 0`` (3), ``E(a1)^T sum_l r_l R_l a2 = 0`` (2),
    ``E(a2)^T sum_l r_l R_l^T a1 = 0`` (2).
    """

    nominal: Params
    size: int = 7

    def _axes(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        out = []
        for u0, dx in ((self.nominal.axis, x[:, 3:5]), (self.nominal.axis2, x[:, 5:7])):
            assert u0 is not None  # the nominal estimate of a universal joint has both axes
            out.append(unit(u0 + np.einsum("kia,na->ni", tangent_frame(u0, helper_axis(u0)), dx)))
        return out[0], out[1]

    def parameters(self, x: np.ndarray) -> Params:
        a1, a2 = self._axes(x)
        return Params(self.nominal.location + x[:, :3], axis=a1, axis2=a2)

    def conditions(
        self, x: np.ndarray, R_1_2: np.ndarray, t_1_2: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        c = self.nominal.location + x[:, :3]
        a1, a2 = self._axes(x)
        A = R_1_2 - np.eye(3)
        moved = (A @ c[:, None, :, None])[..., 0] + t_1_2
        Ra2 = (R_1_2 @ a2[:, None, :, None])[..., 0]
        RTa1 = (a1[:, None, None, :] @ R_1_2)[..., 0, :]
        r = (Ra2 @ a1[:, :, None])[..., 0]
        assert self.nominal.axis is not None and self.nominal.axis2 is not None  # see _axes
        E1 = tangent_frame(a1, helper_axis(self.nominal.axis))
        E2 = tangent_frame(a2, helper_axis(self.nominal.axis2))
        terms = np.concatenate(
            [
                (np.swapaxes(A, -1, -2) @ moved[..., None])[..., 0],
                (Ra2 * r[..., None]) @ E1,
                (RTa1 * r[..., None]) @ E2,
            ],
            axis=-1,
        )
        return terms, np.zeros((len(x), 7), dtype=terms.dtype)


def linearize_universal(
    params: Params, context: JointContext, motion: RelativeMotion
) -> UniversalLinearization:
    """The optimality conditions of :func:`solve_universal` about ``params`` (a batch of one)."""
    return UniversalLinearization(Params(params.location, axis=params.axis, axis2=params.axis2))


def describe_universal(params: Params, motion: RelativeMotion, context: JointContext) -> JointEstimate:
    """The centre as :func:`~hardpoints.joints.point.describe_spherical`; ``extra["axis_residual_deg"]``
    is the rms departure of the axes from perpendicularity."""
    estimate = describe_spherical(Params(params.location), motion, context)
    assert params.axis is not None and params.axis2 is not None  # a universal joint has both axes
    r, J = _axes_residuals(motion.R_1_2[None], params.axis, params.axis2)
    estimate.params = Params(params.location, axis=params.axis, axis2=params.axis2)
    estimate.extra["axis_residual_deg"] = float(np.degrees(np.arcsin(min(1.0, np.sqrt(np.mean(r**2))))))
    estimate.extra["axes_singular_values"] = np.linalg.svd(J[0], compute_uv=False).tolist()
    estimate.extra["centre_singular_values"] = estimate.singular_values.tolist()
    return estimate


def assess_universal(
    motion: RelativeMotion, context: JointContext, estimate: JointEstimate, uncertainty: JointUncertainty
) -> tuple[bool, list[str]]:
    """Universal joints: the centre and both axes must be bounded."""
    well, notes = assess_point(motion, context, uncertainty, estimate.extra["centre_singular_values"])
    for sigma, which in (
        (uncertainty.axis_sigma_deg, "axis of S1"),
        (uncertainty.axis2_sigma_deg, "axis of S2"),
    ):
        if sigma is not None and not np.isnan(sigma) and not sigma <= MAX_AXIS_SIGMA_DEG:
            well = False
            notes.append(
                f"the {which} is not determined (1-sigma {sigma:.3g} deg): {context.parts[1]} must turn "
                f"relative to {context.parts[0]} about both axes of the joint"
            )
    return well, notes
