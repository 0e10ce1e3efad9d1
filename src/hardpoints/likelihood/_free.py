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
from ._solver import CONVERGENCE, BlockCache, case_blocks, eliminated, stacked_product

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
    marks = _Marks(points, used, sigma)  # the weighted marks y, w made block by block (memory)
    R = np.where(cases[..., None, None], np.nan_to_num(poses.R_world_part), np.eye(3))
    t = np.where(cases[..., None], np.nan_to_num(poses.t_world_part), 0.0)
    blocks = case_blocks(L)
    shape = _start_shape(marks, R, t, reference, blocks)
    n_obs, unused, scale = _counts(marks, blocks)
    sums, cache = _sums(marks, R, t, shape, reference, unused, blocks)
    lam = np.full(P, 1e-6)
    done = np.zeros(P, dtype=bool)
    converged = np.zeros(P, dtype=bool)
    iterations = 0
    while iterations < max_iterations and not done.all():
        iterations += 1
        d_shape, d_pose, predicted = _step(marks, R, t, shape, reference, blocks, sums, cache, lam)
        cost = sums.cost
        rounding = _rounding(scale, cost)
        stop = ~done & (predicted <= tolerance**2 * cost / n_obs)
        converged |= stop
        done |= stop
        if done.all():
            break
        trial_R = np.empty_like(R)  # block by block: the rotations' temporaries bounded by a block
        for sl in blocks:
            trial_R[sl] = exp_rotations(d_pose[sl, ..., :3]) @ R[sl]
        trial_t, trial_shape = t + d_pose[..., 3:], shape + d_shape
        cost_trial = _costs(marks, trial_R, trial_t, trial_shape, blocks)
        accept = ~done & (cost_trial <= cost + rounding)
        lam = np.where(accept, np.maximum(lam / 10.0, 1e-15), lam * 10.0)
        done |= lam > 1e12
        if accept.any():  # each part's normal equations are its own: those of the state kept
            R = np.where(accept[None, :, None, None], trial_R, R)
            t = np.where(accept[None, :, None], trial_t, t)
            shape = np.where(accept[:, None, None], trial_shape, shape)
            del cache, trial_R, trial_t, d_pose  # not held beside the next state's blocks
            sums, cache = _sums(marks, R, t, shape, reference, unused, blocks)
    return FreeFits(sums.cost, cases, used, iterations, converged)


@dataclass(frozen=True, eq=False)
class _Marks:
    """The marks ``points`` (L, P, M, 3) mm, the ``used`` ones (L, P, M) and their 1-sigma ``sigma``
    (L, P, M, 3) mm (broadcast): the weighted marks of a block of load cases, :meth:`block`, made
    when read (not held for every load case beside the fit's blocks)."""

    points: np.ndarray
    used: np.ndarray
    sigma: np.ndarray

    def block(self, sl: slice) -> tuple[np.ndarray, np.ndarray]:
        """``y`` (l, P, M, 3), the marks used (0 elsewhere), and their weights ``w = 1 / sigma``
        (l, P, M, 3) (0 where not used) of the load cases ``sl``."""
        used = self.used[sl][..., None]
        return (
            np.where(used, self.points[sl], 0.0),
            np.where(used, 1.0 / np.where(used, self.sigma[sl], 1.0), 0.0),
        )


def _counts(marks: _Marks, blocks: list[slice]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Each part's number of weighted coordinates (at least 1) (P,), the marks used in no load
    case (P, M), and each part's ``sum (|y| w)^2`` (P,), the scale of its cost's rounding
    (:func:`_rounding`, the same at every state); block by block of load cases."""
    L, P, M, _ = marks.points.shape
    count, unused = np.zeros(P, dtype=np.intp), np.ones((P, M), dtype=bool)
    terms = np.empty((L, P, M, 3))  # the scale's terms, summed at once as over the whole arrays
    for sl in blocks:
        y, w = marks.block(sl)
        count += np.count_nonzero(w, axis=(0, 2, 3))
        unused &= np.all(w == 0.0, axis=(0, 3))
        terms[sl] = (np.abs(y) * w) ** 2
    return np.maximum(count, 1), unused, np.einsum("lpmi->p", terms)


@dataclass(frozen=True, eq=False)
class _Sums:
    """The global blocks of every part's normal equations, summed over the load cases.

    ``H_gg`` (P, M, 3, 3) (with the unit prior of a mark used nowhere), ``b_g`` (P, M, 3),
    ``cost`` (P,).
    """

    H_gg: np.ndarray
    b_g: np.ndarray
    cost: np.ndarray


def _sums(marks: _Marks, R, t, shape, reference: int, unused: np.ndarray, blocks: list[slice]):
    """:class:`_Sums` at the state, from the normal equations of each block of load cases, and
    those blocks' normal equations kept for the step (:class:`~._solver.BlockCache`)."""
    P, M = unused.shape
    H_gg, b_g, cost = np.zeros((P, M, 3, 3)), np.zeros((P, M, 3)), np.zeros(P)
    cache = BlockCache()
    for sl in blocks:
        e, neq = _normal_equations(*marks.block(sl), R[sl], t[sl], shape, _within(reference, sl))
        H_gg += neq[2]
        b_g += neq[4]
        cost += np.einsum("lpmi,lpmi->p", e, e)
        cache.keep(sl, neq)
    H_gg += np.where(unused[..., None, None], np.eye(3), 0.0)  # a unit prior, so that it does not move
    return _Sums(H_gg, b_g, cost), cache


def _within(reference: int, sl: slice) -> int | None:
    """The reference load case's index in the block ``sl``, None when not in it."""
    return reference - sl.start if sl.start <= reference < sl.stop else None


def _costs(marks: _Marks, R, t, shape, blocks: list[slice]) -> np.ndarray:
    """Each part's cost (P,) at the state, block by block."""
    cost = np.zeros(shape.shape[0])
    for sl in blocks:
        y, w = marks.block(sl)
        e = w * (shape[None] @ np.swapaxes(R[sl], -1, -2) + t[sl, :, None, :] - y)
        cost += np.einsum("lpmi,lpmi->p", e, e)
    return cost


def _start_shape(marks: _Marks, R, t, reference: int, blocks: list[slice]) -> np.ndarray:
    """Each mark in its part's frame: its reference coordinates, else its mean over the load cases
    (the marks in the part frames made block by block, summed at once)."""
    used = marks.used
    seen = np.empty(marks.points.shape)
    for sl in blocks:
        seen[sl] = np.einsum("lpji,lpmj->lpmi", R[sl], marks.block(sl)[0] - t[sl, :, None, :])
    seen[~used] = 0.0
    count = used.sum(axis=0)
    mean = seen.sum(axis=0) / np.maximum(count, 1)[..., None]
    y_ref = marks.block(slice(reference, reference + 1))[0][0]
    return np.where(used[reference][..., None], y_ref, mean)  # (P, M, 3)


def _normal_equations(y, w, R, t, shape, reference: int | None):
    """Weighted residuals (L, P, M, 3) and the blocks of the normal equations of these load cases.

    The unknowns of part p: the pose of each load case ``(omega, delta_t)`` (``R <- Exp(omega) R``;
    none in the reference load case, ``reference``: its index here, None when it is not among
    them) and each mark's shape coordinates. Returns ``e`` and ``(H_ll (L, P, 6, 6), H_lg (L, P, 6,
    M, 3), H_gg (P, M, 3, 3), b_l (L, P, 6), b_g (P, M, 3))``; ``H_gg`` without the prior of a mark
    used in none of the load cases (:func:`_sums` adds it).
    """
    L, P, M, _ = y.shape
    Ra = shape[None] @ np.swapaxes(R, -1, -2)  # (L, P, M, 3): R a
    e = w * (Ra + t[:, :, None, :] - y)
    A = np.concatenate([-skew(Ra), np.broadcast_to(np.eye(3), Ra.shape + (3,))], axis=-1)  # (L, P, M, 3, 6)
    A = A * w[..., None]
    if reference is not None:
        A[reference] = 0.0  # the gauge: the reference pose is held
    G = R[:, :, None] * w[..., None]  # (L, P, M, 3, 3): d(e)/d(a_m)
    rows = A.reshape(L, P, 3 * M, 6)  # each pose's rows, mark by mark
    rows_t = np.swapaxes(rows, -1, -2)
    H_ll = rows_t @ rows
    if reference is not None:
        H_ll[reference] = np.eye(6)
    H_ll[np.all(w == 0.0, axis=(2, 3))] += np.eye(6)  # a load case left out of a part's fit
    # A^T G per mark, A = W [-[Ra]_x, I], G = W R: [[Ra]_x W^2 R; W^2 R] (L, P, M, 6, 3)
    W2R = w[..., None] * G
    H_lg = np.concatenate([np.cross(Ra[..., None], W2R, axis=-2), W2R], axis=-2)
    if reference is not None:
        H_lg[reference] = 0.0  # the gauge, as in A
    # sum_l G^T G = sum_l R^T diag(w^2) R: the weights (M, 3 per load case) against R's rows' products
    outer = (R[..., :, None] * R[..., None, :]).reshape(L, P, 3, 9)  # (L, P, 3, 9): R[j, a] R[j, b]
    H_gg = np.stack([stacked_product(np.swapaxes(w[:, p] ** 2, 1, 2), outer[:, p]) for p in range(P)])
    b_l = (rows_t @ e.reshape(L, P, 3 * M, 1))[..., 0]
    b_g = np.einsum("lpmji,lpmj->pmi", G, e)
    return e, (H_ll, np.moveaxis(H_lg, 2, 3), H_gg.reshape(P, M, 3, 3), b_l, b_g)


def _damped(H: np.ndarray, lam: np.ndarray) -> np.ndarray:
    """``H (..., n, n) + lam diag(H)``, ``lam`` broadcast over the leading axes."""
    diag = np.einsum("...ii->...i", H)
    return H + (lam[..., None] * np.maximum(diag, 1e-300))[..., None] * np.eye(H.shape[-1])


def _step(
    marks: _Marks, R, t, shape, reference: int, blocks: list[slice], sums: _Sums, cache: BlockCache, lam
):
    """The damped Gauss-Newton step of every part: shapes (P, M, 3), poses (L, P, 6), and its
    decrease of the cost on the undamped model (P,).

    Block by block of load cases (their normal equations from ``cache``, else evaluated again):
    first each block's poses eliminated and its Schur products summed, then, with the shapes' step,
    each block's poses' step and its terms of the decrease."""
    P, M = sums.b_g.shape[:2]
    n = 3 * M
    S = _block_diagonal(_damped(sums.H_gg, lam[:, None]))
    rhs = sums.b_g.reshape(P, n).copy()
    solved = BlockCache()
    for sl in blocks:
        X, products = _eliminated_block(_block(marks, R, t, shape, reference, sl, cache), lam)
        S -= products[:, :n, :n]
        rhs -= products[:, :n, n]
        solved.keep(sl, X)
    dg = -np.linalg.solve(S, rhs[..., None])[..., 0]  # (P, n)
    H_gg = _block_diagonal(sums.H_gg)
    b_d = np.einsum("pn,pn->p", sums.b_g.reshape(P, n), dg)
    d_H_d = np.einsum("pn,pnk,pk->p", dg, H_gg, dg)
    dx = np.empty((R.shape[0], P, 6))
    for sl in blocks:
        neq = _block(marks, R, t, shape, reference, sl, cache)
        X = solved.get(sl)
        if X is None:
            X = _eliminated_block(neq, lam)[0]
        H_ll, H_lg, _, b_l, _ = neq
        H_lg = H_lg.reshape(H_lg.shape[:3] + (n,))
        dx[sl] = d = -(X[..., -1] + np.einsum("lpin,pn->lpi", X[..., :-1], dg))  # (l, P, 6)
        b_d += np.einsum("lpi,lpi->p", b_l, d)
        d_H_d += 2.0 * np.einsum("lpi,lpin,pn->p", d, H_lg, dg) + np.einsum("lpi,lpij,lpj->p", d, H_ll, d)
    return dg.reshape(P, M, 3), dx, -(2.0 * b_d + d_H_d)


def _block_diagonal(blocks: np.ndarray) -> np.ndarray:
    """The (P, 3 M, 3 M) block-diagonal matrices of each part's marks' blocks (P, M, 3, 3)."""
    P, M = blocks.shape[:2]
    out = np.zeros((P, M, 3, M, 3))
    out[:, np.arange(M), :, np.arange(M), :] = np.moveaxis(blocks, 1, 0)
    return out.reshape(P, 3 * M, 3 * M)


def _block(marks: _Marks, R, t, shape, reference: int, sl: slice, cache: BlockCache):
    """The normal equations of the load cases ``sl`` at the state: kept in ``cache``, else evaluated."""
    neq = cache.get(sl)
    if neq is None:
        neq = _normal_equations(*marks.block(sl), R[sl], t[sl], shape, _within(reference, sl))[1]
    return neq


def _eliminated_block(neq, lam: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """One block's poses eliminated, damped: ``X = H_ll^-1 [H_lg, b_l]`` (l, P, 6, 3 M + 1) and the
    products ``sum_l [H_lg, b_l]^T H_ll^-1 [H_lg, b_l]`` (P, 3 M + 1, 3 M + 1)
    (:func:`~._solver.eliminated`)."""
    H_ll, H_lg, _, b_l, _ = neq
    l, P = H_ll.shape[:2]
    right = np.concatenate([H_lg.reshape(l, P, 6, -1), b_l[..., None]], axis=-1)  # (l, P, 6, n + 1)
    damped = _damped(H_ll, lam[None])
    X = np.empty_like(right)
    products = np.empty((P,) + right.shape[-1:] * 2)
    for p in range(P):
        X[:, p], products[p] = eliminated(damped[:, p], right[:, p])
    return X, products


def _rounding(scale: np.ndarray, cost: np.ndarray) -> np.ndarray:
    """A bound on the rounding of each part's cost (P,) (as :func:`~._solver.cost_rounding`), of its
    :func:`_counts`' scale."""
    return 16.0 * np.finfo(float).eps * np.sqrt(np.maximum(cost, 1e-300) * scale) + 1e-300
