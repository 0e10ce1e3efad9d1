"""The free rigid fits of parts, each on its own: the alternative of the model test, batched over parts.

Under the free model a part is a rigid body with no joint: its unknowns are its shape (its
marks in its own frame) and its pose in every load case. Two parts with free poses do not
share an unknown, so the free fit of a joint's two parts (the alternative of
:class:`~._estimate.ModelTest`) is the sum of each part's own free fit: a part carried by
several joints (a spindle) is fitted once for all of them.

Each part's cost is minimised by Gauss-Newton / Levenberg-Marquardt over its shape and its
poses, every part of the batch at once (parts with fewer marks padded). The gauge (a part's
frame) is fixed by holding its pose in the reference load case: that changes no prediction
nor the minimum. The shape's unknowns are per mark, so its block of the normal equations is
block-diagonal; the poses are eliminated per load case (Schur complement), as in
:mod:`._solver`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import MeasurementError
from ..geometry import skew
from ..joints._motions import exp_rotations
from ..kinematics import PoseFit
from ._solver import CONVERGENCE, eliminated, stacked_product

__all__ = ["FreeFits", "free_fits"]


@dataclass(frozen=True, eq=False)
class FreeFits:
    """Each part's free rigid fit.

    Attributes
    ----------
    cost : ndarray, shape (P,)
        ``sum ((predicted - measured) / sigma)^2`` of each part at its minimum.
    cases : ndarray of bool, shape (L, P)
        The load cases of each part's fit.
    used : ndarray of bool, shape (L, P, M)
        The marks in them.
    iterations : int
    converged : ndarray of bool, shape (P,)
    """

    cost: np.ndarray
    cases: np.ndarray
    used: np.ndarray
    iterations: int
    converged: np.ndarray


def free_fits(
    points: np.ndarray,
    used: np.ndarray,
    poses: PoseFit,
    reference: int,
    *,
    sigma_mm: float | np.ndarray,
    cases: np.ndarray | None = None,
    tolerance: float = CONVERGENCE,
    max_iterations: int = 100,
) -> FreeFits:
    """The free rigid fit of each part: its cost at the minimum over its shape and its poses.

    Parameters
    ----------
    points : ndarray, shape (L, P, M, 3), mm
        Marks of every part in every load case (NaN pads a part with fewer marks).
    used : ndarray of bool, shape (L, P, M)
        The marks that take part (finite ones only).
    poses : PoseFit
        Each part's poses fitted to its marks of the reference load case (shape (L, P, ...)):
        the start, and in the reference load case the gauge.
    reference : int
        The reference load case (each part must have a pose there).
    sigma_mm : float or array_like, broadcastable to (L, P, M, 3), mm
        1-sigma noise of each coordinate, as for :func:`~._estimate.fit_joint`.
    cases : ndarray of bool, shape (L, P), optional
        The load cases of each part's fit; default those with a pose (``poses.fitted``).
    tolerance : float
        As for :func:`~._solver.solve`: a part stops when its next step would move it by at most
        this fraction of its standard deviation.
    max_iterations : int

    Returns
    -------
    FreeFits
    """
    points = np.asarray(points, dtype=float)
    L, P, M, _ = points.shape
    cases = poses.fitted if cases is None else np.asarray(cases, dtype=bool)
    if not cases[reference].all():
        raise MeasurementError(f"every part needs its pose in the reference load case {reference}")
    used = np.asarray(used, dtype=bool) & cases[..., None] & np.isfinite(points).all(axis=-1)
    sigma = np.broadcast_to(np.asarray(sigma_mm, dtype=float), points.shape)
    w = np.where(used[..., None], 1.0 / np.where(used[..., None], sigma, 1.0), 0.0)  # (L, P, M, 3)
    y = np.where(used[..., None], points, 0.0)
    R = np.where(cases[..., None, None], np.nan_to_num(poses.R_world_part), np.eye(3))
    t = np.where(cases[..., None], np.nan_to_num(poses.t_world_part), 0.0)
    shape = _start_shape(y, used, R, t, reference)
    n_obs = np.maximum(np.count_nonzero(w, axis=(0, 2, 3)), 1)
    e, neq = _normal_equations(y, w, R, t, shape, reference)
    cost = np.einsum("lpmi,lpmi->p", e, e)
    lam = np.full(P, 1e-6)
    done = np.zeros(P, dtype=bool)
    converged = np.zeros(P, dtype=bool)
    iterations = 0
    while iterations < max_iterations and not done.all():
        iterations += 1
        d_shape, d_pose, predicted = _step(neq, lam)
        rounding = _rounding(y, w, cost)
        stop = ~done & (predicted <= tolerance**2 * cost / n_obs)
        converged |= stop
        done |= stop
        if done.all():
            break
        trial_R = exp_rotations(d_pose[..., :3]) @ R
        trial_t, trial_shape = t + d_pose[..., 3:], shape + d_shape
        e_trial, neq_trial = _normal_equations(y, w, trial_R, trial_t, trial_shape, reference)
        cost_trial = np.einsum("lpmi,lpmi->p", e_trial, e_trial)
        accept = ~done & (cost_trial <= cost + rounding)
        R = np.where(accept[:, None, None], trial_R, R)
        t = np.where(accept[:, None], trial_t, t)
        shape = np.where(accept[:, None, None], trial_shape, shape)
        cost = np.where(accept, cost_trial, cost)
        neq = tuple(np.where(_along(accept, a, axis), a_trial, a) for a, a_trial, axis in
                    zip(neq, neq_trial, _PART_AXES))  # fmt: skip
        lam = np.where(accept, np.maximum(lam / 10.0, 1e-15), lam * 10.0)
        done |= lam > 1e12
    return FreeFits(cost, cases, used, iterations, converged)


#: The axis of the parts in each array of the normal equations (H_ll, H_lg, H_gg, b_l, b_g).
_PART_AXES = (1, 1, 0, 1, 0)


def _along(mask: np.ndarray, array: np.ndarray, axis: int) -> np.ndarray:
    """``mask`` (P,) shaped to broadcast along ``axis`` of ``array``."""
    shape = [1] * array.ndim
    shape[axis] = len(mask)
    return mask.reshape(shape)


def _start_shape(y, used, R, t, reference: int) -> np.ndarray:
    """Each mark in its part's frame: its reference coordinates, else its mean over the load cases."""
    seen = np.einsum("lpji,lpmj->lpmi", R, y - t[:, :, None, :])
    seen = np.where(used[..., None], seen, 0.0)
    count = used.sum(axis=0)
    mean = seen.sum(axis=0) / np.maximum(count, 1)[..., None]
    return np.where(used[reference][..., None], y[reference], mean)  # (P, M, 3)


def _normal_equations(y, w, R, t, shape, reference: int):
    """Weighted residuals (L, P, M, 3) and the blocks of the normal equations.

    The unknowns of part p: the pose of each load case ``(omega, delta_t)`` (``R <- Exp(omega) R``;
    none in the reference load case) and each mark's shape coordinates. Returns ``e`` and
    ``(H_ll (L, P, 6, 6), H_lg (L, P, 6, M, 3), H_gg (P, M, 3, 3), b_l (L, P, 6), b_g (P, M, 3))``.
    """
    L, P, M, _ = y.shape
    Ra = shape[None] @ np.swapaxes(R, -1, -2)  # (L, P, M, 3): R a
    e = w * (Ra + t[:, :, None, :] - y)
    A = np.concatenate([-skew(Ra), np.broadcast_to(np.eye(3), Ra.shape + (3,))], axis=-1)  # (L, P, M, 3, 6)
    A = A * w[..., None]
    A[reference] = 0.0  # the gauge: the reference pose is held
    G = R[:, :, None] * w[..., None]  # (L, P, M, 3, 3): d(e)/d(a_m)
    rows = A.reshape(L, P, 3 * M, 6)  # each pose's rows, mark by mark
    rows_t = np.swapaxes(rows, -1, -2)
    H_ll = rows_t @ rows
    H_ll[reference] = np.eye(6)
    H_ll[np.all(w == 0.0, axis=(2, 3))] += np.eye(6)  # a load case left out of a part's fit
    # A^T G per mark, A = W [-[Ra]_x, I], G = W R: [[Ra]_x W^2 R; W^2 R] (L, P, M, 6, 3)
    W2R = w[..., None] * G
    H_lg = np.concatenate([np.cross(Ra[..., None], W2R, axis=-2), W2R], axis=-2)
    H_lg[reference] = 0.0  # the gauge, as in A
    # sum_l G^T G = sum_l R^T diag(w^2) R: the weights (M, 3 per load case) against R's rows' products
    outer = (R[..., :, None] * R[..., None, :]).reshape(L, P, 3, 9)  # (L, P, 3, 9): R[j, a] R[j, b]
    H_gg = np.stack([stacked_product(np.swapaxes(w[:, p] ** 2, 1, 2), outer[:, p]) for p in range(P)])
    H_gg = H_gg.reshape(P, M, 3, 3) + np.where(
        np.all(w == 0.0, axis=(0, 3))[..., None, None], np.eye(3), 0.0
    )  # a mark used nowhere: a unit prior, so that it does not move
    b_l = (rows_t @ e.reshape(L, P, 3 * M, 1))[..., 0]
    b_g = np.einsum("lpmji,lpmj->pmi", G, e)
    return e, (H_ll, np.moveaxis(H_lg, 2, 3), H_gg, b_l, b_g)


def _damped(H: np.ndarray, lam: np.ndarray) -> np.ndarray:
    """``H (..., n, n) + lam diag(H)``, ``lam`` broadcast over the leading axes."""
    diag = np.einsum("...ii->...i", H)
    return H + (lam[..., None] * np.maximum(diag, 1e-300))[..., None] * np.eye(H.shape[-1])


def _step(neq, lam: np.ndarray):
    """The damped Gauss-Newton step of every part: shapes (P, M, 3), poses (L, P, 6), and its
    decrease of the cost on the undamped model (P,)."""
    H_ll, H_lg, H_gg, b_l, b_g = neq
    L, P, _, M, _ = H_lg.shape
    n = 3 * M
    H_lg = H_lg.reshape(L, P, 6, n)
    blocks = _damped(H_gg, lam[:, None])  # (P, M, 3, 3)
    H_gg_full = np.zeros((P, M, 3, M, 3))
    H_gg_full[:, np.arange(M), :, np.arange(M), :] = np.moveaxis(blocks, 1, 0)
    S = H_gg_full.reshape(P, n, n)
    damped = _damped(H_ll, lam[None])
    right = np.concatenate([H_lg, b_l[..., None]], axis=-1)  # (L, P, 6, n + 1)
    X = np.empty_like(right)
    products = np.empty((P, n + 1, n + 1))  # sum_l right^T H_ll^-1 right, per part
    for p in range(P):
        X[:, p], products[p] = eliminated(damped[:, p], right[:, p])
    X_g, X_b = X[..., :-1], X[..., -1]
    S = S - products[:, :n, :n]
    rhs = b_g.reshape(P, n) - products[:, :n, n]
    dg = -np.linalg.solve(S, rhs[..., None])[..., 0]  # (P, n)
    dx = -(X_b + np.einsum("lpin,pn->lpi", X_g, dg))  # (L, P, 6)
    H_gg_undamped = np.zeros((P, M, 3, M, 3))
    H_gg_undamped[:, np.arange(M), :, np.arange(M), :] = np.moveaxis(H_gg, 1, 0)
    H_gg_undamped = H_gg_undamped.reshape(P, n, n)
    b_d = np.einsum("pn,pn->p", b_g.reshape(P, n), dg) + np.einsum("lpi,lpi->p", b_l, dx)
    d_H_d = (
        np.einsum("pn,pnk,pk->p", dg, H_gg_undamped, dg)
        + 2.0 * np.einsum("lpi,lpin,pn->p", dx, H_lg, dg)
        + np.einsum("lpi,lpij,lpj->p", dx, H_ll, dx)
    )
    return dg.reshape(P, M, 3), dx, -(2.0 * b_d + d_H_d)


def _rounding(y, w, cost: np.ndarray) -> np.ndarray:
    """A bound on the rounding of each part's cost (as :func:`~._solver.cost_rounding`)."""
    scale = np.einsum("lpmi->p", (np.abs(y) * w) ** 2)
    return 16.0 * np.finfo(float).eps * np.sqrt(np.maximum(cost, 1e-300) * scale) + 1e-300
