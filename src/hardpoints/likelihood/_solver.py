"""Gauss-Newton / Levenberg-Marquardt on the sparse structure of the likelihood.

The Jacobian of the residuals is block-arrow shaped: each load case's residuals depend on its
own coordinates ``x_l`` (6 + k) and on the few global ones ``g`` (shapes and joint frames).
The normal equations::

    [ H_ll  H_lg ] [dx_l]     [b_l]
    [ H_gl  H_gg ] [dg  ] = - [b_g]

are solved by eliminating every ``dx_l`` (the Schur complement, batched over the load cases
with numpy): ``S = H_gg - sum_l H_gl H_ll^-1 H_lg``, ``S dg = -(b_g - sum_l H_gl H_ll^-1 b_l)``,
then ``dx_l = -H_ll^-1 (b_l + H_lg dg)``. Time and memory are linear in the number of load
cases; the reduced system is small (at most 3 M1 + 3 M2 - 12 + 10 unknowns).

Every per-load-case object is a batch ``(L, ...)`` of small blocks, none of size L x L: the
blocks of the normal equations come from each part's own rows (:func:`block_normal_equations`:
S1's rows touch neither the joint coordinates nor S2's shape and the joint frames), each
``H_ll`` is factored by Cholesky (:func:`eliminated`), and the sums over the load cases are
products of stacked blocks (:func:`stacked_product`).

``S`` at the estimate (undamped) is the information about the global unknowns with every
per-load-case unknown eliminated: its inverse is their covariance (the Cramer-Rao bound at
the estimate when the weights are ``1 / sigma``).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import TypeVar

import numpy as np

from ._model import (
    JacobianBlocks,
    Problem,
    State,
    in_part_frames,
    jacobian_blocks,
    residuals,
    retract,
    s1_rows,
    s2_rows,
    shape_basis,
)

__all__ = [
    "BlockCache",
    "BlockSums",
    "block_sums",
    "blocked_information",
    "blocked_step",
    "cached",
    "case_blocks",
    "InformationBlocks",
    "information_blocks",
    "NormalEquations",
    "normal_equations",
    "block_normal_equations",
    "joined",
    "eliminated",
    "eliminated_products",
    "inverse_cholesky",
    "information_coordinates",
    "noise_information",
    "predicted_decrease",
    "reduced_information",
    "solve",
    "Solution",
    "summed_step",
]

#: The iterations end when the next Gauss-Newton step would move the estimate by at most this
#: fraction of its standard deviation, in the metric of its information: when it would lower the
#: cost by at most ``CONVERGENCE**2 * cost / n_observations`` (``cost / n_observations``: the
#: noise the residuals show, squared, in units of the given one).
CONVERGENCE = 0.01

#: Scaled step (mm over the size of the marks' spread, rad) at which the iterations end.
STEP_TOLERANCE = 1e-11

#: Multiply-adds per product in :func:`stacked_product`: OpenBLAS keeps a ``(n, r) @ (r, k)``
#: product on one thread up to about ``n k r = 2^18``.
PRODUCT_SIZE = 2**18

#: Load cases (sigma points times load cases) per evaluation of the Jacobians in
#: :func:`noise_information`.
SIGMA_POINT_CASES = 2048

#: Load cases per block: the normal equations, their elimination and the noise-made information
#: are built block by block and summed, so that what they hold at once is bounded by a block, not
#: by the number of load cases.
CASE_BLOCK = 1024

#: Bytes of per-load-case blocks (normal equations, eliminations) a :class:`BlockCache` keeps
#: between the passes of one step; the blocks beyond are evaluated again.
CACHE_BYTES = 2**26

#: A block's value that :func:`cached` keeps.
BlockT = TypeVar("BlockT")


def case_blocks(n_cases: int, size: int | None = None) -> list[slice]:
    """The load cases ``0 .. n_cases - 1`` in consecutive blocks of ``size`` (default
    :data:`CASE_BLOCK`, read at the call); one empty block when there are none."""
    size = max(1, CASE_BLOCK if size is None else int(size))
    return [slice(start, min(start + size, n_cases)) for start in range(0, max(n_cases, 1), size)]


class BlockCache:
    """Per-block values (arrays, or tuples or dataclasses of arrays) kept up to :data:`CACHE_BYTES`.

    :meth:`keep` stores a block's value while the bytes kept stay within the budget (default
    ``share`` of :data:`CACHE_BYTES`, read at the call); :meth:`get` returns it, or None when it
    was not kept (the caller evaluates it again). So a problem of few load cases evaluates each
    block once per step, and a large one holds a bounded amount.
    """

    def __init__(self, budget: int | None = None, share: float = 1.0) -> None:
        self.budget = int(share * CACHE_BYTES) if budget is None else int(budget)
        self.bytes = 0
        self.kept: dict[int, object] = {}

    def keep(self, sl: slice, value) -> None:
        size = _nbytes(value)
        if self.bytes + size <= self.budget:
            self.kept[sl.start] = value
            self.bytes += size

    def get(self, sl: slice):
        return self.kept.get(sl.start)


def _nbytes(value) -> int:
    """Bytes of the arrays in ``value`` (an array, a tuple of them, or a dataclass of them)."""
    if isinstance(value, np.ndarray):
        return value.nbytes
    if isinstance(value, tuple | list):
        return sum(_nbytes(v) for v in value)
    if hasattr(value, "__dataclass_fields__"):
        return sum(_nbytes(getattr(value, name)) for name in value.__dataclass_fields__)
    return 0


@dataclass(frozen=True, eq=False)
class NormalEquations:
    """``J^T J`` and ``J^T e`` in blocks, at one state.

    Attributes
    ----------
    H_ll : ndarray, shape (L, n_l, n_l)
    H_lg : ndarray, shape (L, n_l, n_g)
    H_gg : ndarray, shape (n_g, n_g)
    b_l : ndarray, shape (L, n_l)
    b_g : ndarray, shape (n_g,)
    cost : float
        ``sum e^2`` (chi-square when the weights are ``1 / sigma``).
    """

    H_ll: np.ndarray
    H_lg: np.ndarray
    H_gg: np.ndarray
    b_l: np.ndarray
    b_g: np.ndarray
    cost: float


#: ``J^T J`` in blocks, ``(H_ll (L, n_l, n_l), H_lg (L, n_l, n_g), H_gg (n_g, n_g))``: the
#: information part of :class:`NormalEquations` (:func:`information_blocks`).
InformationBlocks = tuple[np.ndarray, np.ndarray, np.ndarray]


def information_blocks(A: np.ndarray, B: np.ndarray) -> InformationBlocks:
    """``(H_ll, H_lg, H_gg)`` of :func:`normal_equations` (the same products, to the bit), without
    the residuals: of A (L, n_r, n_l) and B (L, n_r, n_g)."""
    At = np.swapaxes(A, 1, 2)
    return At @ A, At @ B, stacked_product(B, B)


def normal_equations(e: np.ndarray, A: np.ndarray, B: np.ndarray) -> NormalEquations:
    """Blocks of the normal equations from residuals e (L, n_r), A (L, n_r, n_l), B (L, n_r, n_g)."""
    H_ll, H_lg, H_gg = information_blocks(A, B)
    e_flat = e.ravel()
    return NormalEquations(
        H_ll=H_ll,
        H_lg=H_lg,
        H_gg=H_gg,
        b_l=(np.swapaxes(A, 1, 2) @ e[..., None])[..., 0],
        b_g=stacked_product(B, e[..., None])[:, 0],
        cost=float(np.sum(e_flat * e_flat)),
    )


def block_normal_equations(blocks: JacobianBlocks) -> NormalEquations:
    """The blocks of the normal equations from the Jacobian by part (:func:`~._model.jacobian_blocks`):
    :func:`normal_equations` of the same Jacobian written out with its zeros, without the products
    of those zeros (:func:`joined`)."""
    first = normal_equations(blocks.e1, blocks.A1, blocks.B1)
    return joined(first, normal_equations(blocks.e2, blocks.A2, blocks.B2))


def joined(first: NormalEquations, second: NormalEquations) -> NormalEquations:
    """The normal equations of both parts from each part's own (:func:`normal_equations` of its rows).

    S1's rows touch only the first 6 load-case unknowns (its pose) and the first ``n1`` global
    ones (its shape); S2's rows every load-case unknown and the other global ones.
    """
    L, n_l = second.H_ll.shape[:2]
    n1 = first.H_gg.shape[0]
    H_ll = second.H_ll.copy()
    H_ll[:, :6, :6] += first.H_ll
    H_lg = np.zeros((L, n_l, n1 + second.H_gg.shape[0]))
    H_lg[:, :6, :n1] = first.H_lg
    H_lg[:, :, n1:] = second.H_lg
    H_gg = np.zeros((H_lg.shape[-1],) * 2)
    H_gg[:n1, :n1], H_gg[n1:, n1:] = first.H_gg, second.H_gg
    b_l = second.b_l.copy()
    b_l[:, :6] += first.b_l
    b_g = np.concatenate([first.b_g, second.b_g])
    return NormalEquations(H_ll, H_lg, H_gg, b_l, b_g, first.cost + second.cost)


def stacked_product(X: np.ndarray, Y: np.ndarray) -> np.ndarray:
    """``sum_l X[l]^T Y[l]`` of X (L, r, n) and Y (L, r, k): (n, k), the products of the load
    cases stacked.

    By blocks of load cases, each one ``(n, r') @ (r', k)`` product of at most
    :data:`PRODUCT_SIZE` multiply-adds: a single tall, skinny product over every load case goes
    to the multithreaded BLAS, whose threads, on a loaded machine, can make it a thousand times
    slower (seconds instead of a millisecond at 2000 load cases). Up to that size, one product.
    """
    L, r = X.shape[:2]
    step = max(1, PRODUCT_SIZE // max(r * X.shape[-1] * Y.shape[-1], 1))
    out = np.zeros((X.shape[-1], Y.shape[-1]))
    for start in range(0, L, step):
        x = X[start : start + step].reshape(-1, X.shape[-1])
        out += x.T @ Y[start : start + step].reshape(-1, Y.shape[-1])
    return out


@dataclass(frozen=True, eq=False)
class BlockSums:
    """The global blocks of the normal equations at one state, summed over the blocks of load cases.

    Attributes
    ----------
    H_gg : ndarray, shape (n_g, n_g)
    b_g : ndarray, shape (n_g,)
    cost : float
    """

    H_gg: np.ndarray
    b_g: np.ndarray
    cost: float


def block_sums(equations: Callable[[slice], NormalEquations], blocks: list[slice]) -> BlockSums:
    """:class:`BlockSums` of the normal equations ``equations(sl)`` of each block of load cases."""
    H_gg = b_g = None
    cost = 0.0
    for sl in blocks:
        neq = equations(sl)
        H_gg = neq.H_gg.copy() if H_gg is None else H_gg + neq.H_gg
        b_g = neq.b_g.copy() if b_g is None else b_g + neq.b_g
        cost += neq.cost
    assert H_gg is not None and b_g is not None
    return BlockSums(H_gg, b_g, cost)


def blocked_step(
    equations: Callable[[slice], NormalEquations],
    blocks: list[slice],
    sums: BlockSums,
    lam: float,
    complement: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray, float]:
    """The damped Gauss-Newton step by elimination of the load cases (the module docstring; the
    damping ``H + lam diag(H)``, Marquardt's) and its :func:`predicted_decrease`, block by block of
    load cases: what the step holds at once is bounded by a block. With ``complement`` (n_g, k), the
    global step is held in its span (``dg = complement z``, the reduced system projected on it):
    the constrained solves of a profile (:func:`~._verdict.constrained_solve`).

    First each block's load cases eliminated (damped) and its Schur products summed into the
    reduced system; then, with the global step ``dg``, each block's own step ``dx`` and its terms
    of the decrease. ``equations(sl)`` gives a block's normal equations at the state (kept, or
    evaluated again: a :class:`BlockCache`); each block's solutions ``H_ll^-1 [H_lg, b_l]`` are kept
    between the two passes within the cache's budget, else solved again.

    Returns
    -------
    dg : ndarray, shape (n_g,)
    dx : ndarray, shape (L, n_l)
    predicted : float
        The decrease of the cost on the undamped Gauss-Newton model.
    """
    solved = BlockCache()
    products = [_kept_elimination(equations(sl), lam, sl, solved) for sl in blocks]
    return _finished_step(equations, blocks, sums, lam, products, solved, complement)


def summed_step(
    equations: Callable[[slice], NormalEquations], blocks: list[slice], lam: float
) -> tuple[BlockSums, tuple[np.ndarray, np.ndarray, float]]:
    """:func:`block_sums` and :func:`blocked_step` at one state in one pass over its blocks: each
    block's normal equations read once for both (a block the :class:`BlockCache` does not keep is
    evaluated once less), the same sums and the same step, to the bit."""
    H_gg = b_g = None
    cost = 0.0
    solved = BlockCache()
    products = []
    for sl in blocks:
        neq = equations(sl)
        H_gg = neq.H_gg.copy() if H_gg is None else H_gg + neq.H_gg
        b_g = neq.b_g.copy() if b_g is None else b_g + neq.b_g
        cost += neq.cost
        products.append(_kept_elimination(neq, lam, sl, solved))
    assert H_gg is not None and b_g is not None
    sums = BlockSums(H_gg, b_g, cost)
    return sums, _finished_step(equations, blocks, sums, lam, products, solved)


def _eliminated_block(neq: NormalEquations, lam: float) -> tuple[np.ndarray, np.ndarray]:
    """A block's damped elimination: ``X = H_ll^-1 [H_lg, b_l]`` (l, n_l, n_g + 1) and its Schur
    products (n_g + 1, n_g + 1) (:func:`eliminated`)."""
    return eliminated(_damped(neq.H_ll, lam), np.concatenate([neq.H_lg, neq.b_l[..., None]], axis=-1))


def _kept_elimination(neq: NormalEquations, lam: float, sl: slice, solved: BlockCache) -> np.ndarray:
    """The Schur products of the block ``sl``'s :func:`_eliminated_block`, its solutions kept in
    ``solved`` (within its budget)."""
    X, products = _eliminated_block(neq, lam)
    solved.keep(sl, X)
    return products


def _finished_step(
    equations: Callable[[slice], NormalEquations],
    blocks: list[slice],
    sums: BlockSums,
    lam: float,
    products: list[np.ndarray],
    solved: BlockCache,
    complement: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray, float]:
    """:func:`blocked_step` from each block's Schur products (:func:`_kept_elimination`, in the
    order of ``blocks``) and the solutions ``solved`` kept: the reduced system solved, then each
    block's own step and its terms of the decrease (a solution not kept is solved again)."""
    S, rhs = _damped(sums.H_gg, lam), sums.b_g.copy()
    for block_products in products:
        S -= block_products[:-1, :-1]
        rhs -= block_products[:-1, -1]
    if complement is None:
        dg = -np.linalg.solve(S, rhs)
    else:
        dg = -complement @ np.linalg.solve(complement.T @ S @ complement, complement.T @ rhs)
    dx: np.ndarray | None = None
    b_d, d_H_d = float(sums.b_g @ dg), float(dg @ sums.H_gg @ dg)
    for sl in blocks:
        neq = equations(sl)
        X = solved.get(sl)
        if X is None:
            X = _eliminated_block(neq, lam)[0]
        if dx is None:
            dx = np.empty((blocks[-1].stop, neq.H_ll.shape[-1]))
        dx[sl] = d = -(X[..., -1] + X[..., :-1] @ dg)
        H_lg_dg = (neq.H_lg @ dg[:, None])[..., 0]
        H_ll_d = (neq.H_ll @ d[..., None])[..., 0]
        b_d += float(np.sum(neq.b_l * d))
        d_H_d += 2.0 * float(np.sum(d * H_lg_dg)) + float(np.sum(d * H_ll_d))
    assert dx is not None
    return dg, dx, -(2.0 * b_d + d_H_d)


def cached(evaluate: Callable[[slice], BlockT], cache: BlockCache) -> Callable[[slice], BlockT]:
    """``evaluate`` of a block of load cases (its normal equations, or any value of arrays), kept in
    ``cache`` (within its budget) for the next call."""

    def equations(sl: slice) -> BlockT:
        neq = cache.get(sl)
        if neq is None:
            neq = evaluate(sl)
            cache.keep(sl, neq)
        return neq

    return equations


def blocked_information(equations: Callable[[slice], NormalEquations], blocks: list[slice]) -> np.ndarray:
    """:func:`reduced_information`'s ``S`` (n_g, n_g), summed block by block of load cases."""
    S = None
    for sl in blocks:
        neq = equations(sl)
        part = neq.H_gg - eliminated_products(neq.H_ll, neq.H_lg)
        S = part if S is None else S + part
    assert S is not None
    return 0.5 * (S + S.T)


def _damped(H: np.ndarray, lam: float) -> np.ndarray:
    """``H + lam diag(H)`` (Marquardt's scaling), batched over leading axes."""
    diag = np.einsum("...ii->...i", H)
    return H + lam * np.maximum(diag, 1e-300 + 1e-12 * diag.max(axis=-1, keepdims=True))[..., None] * np.eye(
        H.shape[-1]
    )


def eliminated(H_ll: np.ndarray, right: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Each load case's system solved, and the products the elimination sums.

    Parameters
    ----------
    H_ll : ndarray, shape (L, n, n)
        Symmetric positive definite.
    right : ndarray, shape (L, n, c)

    Returns
    -------
    X : ndarray, shape (L, n, c)
        ``H_ll^-1 right``.
    products : ndarray, shape (c, c)
        ``sum_l right_l^T H_ll^-1 right_l``.

    By the inverse ``K`` of each Cholesky factor (``K^T K = H_ll^-1``, :func:`inverse_cholesky`):
    ``products = sum (K right)^T (K right)``, ``X = K^T (K right)``; where some ``H_ll`` is not
    numerically positive definite, by LU (``numpy.linalg.solve``).
    """
    try:
        K = inverse_cholesky(H_ll)
    except np.linalg.LinAlgError:
        X = np.linalg.solve(H_ll, right)
        return X, stacked_product(right, X)
    Y = K @ right
    return np.swapaxes(K, 1, 2) @ Y, stacked_product(Y, Y)


def eliminated_products(H_ll: np.ndarray, right: np.ndarray) -> np.ndarray:
    """``products`` of :func:`eliminated` alone (c, c), without the solutions."""
    try:
        Y = inverse_cholesky(H_ll) @ right
    except np.linalg.LinAlgError:
        return stacked_product(right, np.linalg.solve(H_ll, right))
    return stacked_product(Y, Y)


def inverse_cholesky(H: np.ndarray) -> np.ndarray:
    """``K = C^-1`` (L, n, n), lower triangular, for the Cholesky factors ``C C^T = H`` of a batch
    of symmetric positive definite ``H`` (L, n, n): ``K^T K = H^-1``.

    By forward substitution over the n rows, every load case at once, after numpy's batched
    Cholesky: less time than its batched LU solve of the same small systems (n of 6 to 10).
    Raises ``numpy.linalg.LinAlgError`` when some ``H`` is not positive definite.
    """
    C = np.linalg.cholesky(H)
    n = H.shape[-1]
    K = np.zeros_like(H)
    eye = np.eye(n)
    for i in range(n):
        K[:, i] = (eye[i] - (C[:, i : i + 1, :i] @ K[:, :i])[:, 0]) / C[:, i, i, None]
    return K


def reduced_information(neq: NormalEquations) -> tuple[np.ndarray, np.ndarray]:
    """The information about the global unknowns once the load cases are eliminated.

    Returns
    -------
    S : ndarray, shape (n_g, n_g)
        ``H_gg - sum_l H_gl H_ll^-1 H_lg``.
    X : ndarray, shape (L, n_l, n_g)
        ``H_ll^-1 H_lg``: how each load case's unknowns follow the global ones, for their
        covariances (``cov(x_l, g) = -X_l cov(g)``).
    """
    X, products = eliminated(neq.H_ll, neq.H_lg)
    S = neq.H_gg - products
    return 0.5 * (S + S.T), X


def noise_information(
    problem: Problem,
    state: State,
    bases: tuple[np.ndarray, np.ndarray],
    neq: NormalEquations | None,
    information: np.ndarray | None = None,
    equations: Callable[[slice], NormalEquations] | None = None,
) -> np.ndarray:
    """The part of the reduced information (:func:`reduced_information`) that the noise of the
    per-load-case unknowns makes, to second order (n_g, n_g).

    The information at the estimate is evaluated at each load case's estimated unknowns ``x_l``,
    which carry noise of covariance ``H_ll^-1``. Where the joint's information comes from a motion
    the data barely excite (a rack's ball whose rod does not spin: its centre across the rack is
    seen only through the rod's spin), that noise acts as signal and the information at the
    estimate is much larger than at the truth (an incidental-parameter effect: ``E S(x_l + n_l) =
    S(x_l) + 1/2 sum_l tr(d^2 S_l H_ll^-1)``). That excess is taken, exactly for a quadratic
    dependence, from symmetric sigma points of the noise: the mean of ``S`` over them, minus ``S``
    at the estimate.

    Each load case's term ``S_l`` depends on its own unknowns only through those that move its
    Jacobian's column space (:func:`information_coordinates`): its joint coordinates, and S1's
    rotation when a mark's weights differ between axes, never its translation. The sigma points
    are those of the marginal noise of these ``n`` coordinates, ``+- sqrt(n) L_l[:, i]``
    (``L_l L_l^T`` their block of ``H_ll^-1``): ``2 n`` evaluations of the Jacobians per load case.

    Block by block of load cases (:func:`case_blocks`): ``S`` is a sum of each load case's own
    term and each sigma point moves every load case by its own step, so the mean over the sigma
    points is the sum over the blocks of each block's mean; a block's sigma points are stacked
    along its load cases, :data:`SIGMA_POINT_CASES` at a time.

    Parameters
    ----------
    neq : NormalEquations or None
        At ``state``: each block's ``H_ll`` is taken from it, or, when None, from ``equations``
        (a block's normal equations at ``state``, :func:`block_equations`), else evaluated again.
    information : ndarray, shape (n_g, n_g), optional
        ``reduced_information(neq)[0]``, when already computed (required when ``neq`` is None).
    equations : callable, optional
        ``equations(sl)``: the normal equations of the load cases ``sl`` at ``state``.
    """
    if information is None:
        assert neq is not None, "noise_information needs the normal equations or the information"
    S = reduced_information(neq)[0] if information is None else information  # type: ignore[arg-type]
    moving = information_coordinates(problem)
    n = len(moving)
    if n == 0:
        return np.zeros_like(S)
    total = np.zeros_like(S)
    for sl in case_blocks(problem.n_cases):
        one, data = state.block(sl), problem.block(sl)
        if neq is not None:
            H_ll = neq.H_ll[sl]
        elif equations is not None:
            H_ll = equations(sl).H_ll
        else:
            H_ll = block_normal_equations(jacobian_blocks(data, one, bases)).H_ll
        try:
            K = inverse_cholesky(H_ll)[:, :, moving]  # H_ll^-1 = K^T K
            chol = np.linalg.cholesky(np.swapaxes(K, 1, 2) @ K)  # (l, n, n)
        except np.linalg.LinAlgError:
            return np.full_like(S, np.nan)
        L, n_l = H_ll.shape[:2]
        steps = np.zeros((2 * n, L, n_l))  # sigma point j = (i, sign): load case l moved by steps[j, l]
        columns = np.sqrt(n) * np.moveaxis(chol, 2, 0)  # (n, l, n): column i of every L_l
        steps[:n, :, moving] = columns
        steps[n:, :, moving] = -columns
        # S1's rows depend on its pose alone: unmoved unless the pose's rotation is among ``moving``.
        still = normal_equations(*s1_rows(data, one, bases[0])) if moving[0] >= 6 else None
        per_batch = max(1, SIGMA_POINT_CASES // L)
        for first in range(0, 2 * n, per_batch):
            batch = steps[first : first + per_batch]
            moved, tiled = _stacked(data, one, bases, batch)
            if still is None:
                total += _information(block_normal_equations(jacobian_blocks(tiled, moved, bases)))
            else:
                s2 = normal_equations(*s2_rows(tiled, moved, bases[1]))
                total += _information(joined(_repeated(still, len(batch)), s2))
    return total / (2 * n) - S


def _repeated(neq: NormalEquations, P: int) -> NormalEquations:
    """The normal equations of ``P`` copies of the load cases, stacked along them."""
    return NormalEquations(
        np.tile(neq.H_ll, (P, 1, 1)), np.tile(neq.H_lg, (P, 1, 1)), P * neq.H_gg, np.tile(neq.b_l, (P, 1)),
        P * neq.b_g, P * neq.cost,
    )  # fmt: skip


def _information(neq: NormalEquations) -> np.ndarray:
    """``reduced_information(neq)[0]`` alone."""
    S = neq.H_gg - eliminated_products(neq.H_ll, neq.H_lg)
    return 0.5 * (S + S.T)


def information_coordinates(problem: Problem) -> np.ndarray:
    """The indices of the per-load-case coordinates ``(omega, delta_t, delta_q)`` on which the
    reduced information depends.

    A load case's Jacobian is ``diag(R_world_1) J'`` with ``J'`` free of its pose, up to a change
    of the translation's columns (``I = R R^T``) that leaves their span, hence the projection of
    the reduced information, unchanged. Its translation never enters ``J'``; its rotation cancels
    when every mark's three weights are equal (``R^T w^2 R = w^2``). What remains: the joint
    coordinates, and S1's rotation when some mark is weighted differently along the axes.
    """
    isotropic = all(bool(np.all(w[..., 1:] == w[..., :1])) for w in problem.w)
    joint = np.arange(6, 6 + problem.motion.size)
    return joint if isotropic else np.concatenate([np.arange(3), joint])


def _stacked(
    problem: Problem, state: State, bases: tuple[np.ndarray, np.ndarray], steps: np.ndarray
) -> tuple[State, Problem]:
    """The state moved by each of P per-load-case steps ``steps`` (P, L, n_l), stacked along the
    load cases (P L of them), and the problem with its data repeated to match."""
    P = len(steps)
    tiled = replace(
        state,
        R=np.tile(state.R, (P, 1, 1)),
        t=np.tile(state.t, (P, 1)),
        Q=None if state.Q is None else np.tile(state.Q, (P, 1, 1)),
        s=np.tile(state.s, (P, 1)),
    )
    moved = retract(
        problem.motion,
        tiled,
        bases,
        np.zeros(sum(b.shape[-1] for b in bases) + len(problem.motion.free)),
        steps.reshape(-1, steps.shape[-1]),
    )
    data = Problem(
        problem.motion,
        (np.tile(problem.y[0], (P, 1, 1)), np.tile(problem.y[1], (P, 1, 1))),
        (np.tile(problem.w[0], (P, 1, 1)), np.tile(problem.w[1], (P, 1, 1))),
    )
    return moved, data


@dataclass(frozen=True, eq=False)
class Solution:
    """Where the iterations stopped.

    Attributes
    ----------
    state : State
        In the part frames.
    cost : float
        ``sum e^2`` at ``state``.
    bases : tuple of ndarray
        The shape bases at ``state``.
    iterations : int
    converged : bool
    problem : Problem
        The data.
    equations : callable
        ``equations(sl)``: the normal equations of the load cases ``sl`` at ``state``, those the
        last iteration kept (:func:`block_equations`), else evaluated.
    """

    state: State
    cost: float
    bases: tuple[np.ndarray, np.ndarray]
    iterations: int
    converged: bool
    problem: Problem
    equations: Callable[[slice], NormalEquations]

    @property
    def normal(self) -> NormalEquations:
        """The normal equations at ``state``, every load case at once (memory linear in the load
        cases: the estimate itself reads them block by block), put together block by block of load
        cases from ``equations`` (kept, else evaluated): each block's per-load-case arrays in
        place, the global ones summed in the order of :func:`block_sums`; beyond the result, what
        it holds at once is a block's Jacobians, not every load case's."""
        blocks = case_blocks(self.problem.n_cases)
        first = self.equations(blocks[0])
        L = blocks[-1].stop
        H_ll = np.empty((L,) + first.H_ll.shape[1:])
        H_lg = np.empty((L,) + first.H_lg.shape[1:])
        b_l = np.empty((L,) + first.b_l.shape[1:])
        H_gg, b_g, cost = first.H_gg.copy(), first.b_g.copy(), first.cost
        for k, sl in enumerate(blocks):
            neq = first if k == 0 else self.equations(sl)
            H_ll[sl], H_lg[sl], b_l[sl] = neq.H_ll, neq.H_lg, neq.b_l
            if k:
                H_gg, b_g, cost = H_gg + neq.H_gg, b_g + neq.b_g, cost + neq.cost
        return NormalEquations(H_ll, H_lg, H_gg, b_l, b_g, cost)


def block_equations(problem: Problem, state: State, bases: tuple[np.ndarray, np.ndarray]):
    """The normal equations of a block of load cases ``sl`` at ``state``, ``equations(sl)``, each kept
    (:func:`cached`) within the budget of a :class:`BlockCache`."""

    def evaluate_block(sl: slice) -> NormalEquations:
        return block_normal_equations(jacobian_blocks(problem.block(sl), state.block(sl), bases))

    return cached(evaluate_block, BlockCache())


def blocked_cost(problem: Problem, state: State, blocks: list[slice]) -> float:
    """``sum e^2`` at ``state`` from the residuals alone, block by block of load cases."""
    cost = 0.0
    for sl in blocks:
        e = residuals(problem.block(sl), state.block(sl)).ravel()
        cost += float(e @ e)
    return cost


def evaluate(problem: Problem, state: State) -> tuple[NormalEquations, tuple[np.ndarray, np.ndarray]]:
    """The normal equations at ``state`` and the shape bases they use."""
    bases = (shape_basis(state.shapes[0]), shape_basis(state.shapes[1]))
    return block_normal_equations(jacobian_blocks(problem, state, bases)), bases


def step_scales(problem: Problem, state: State, n_global: int) -> tuple[np.ndarray, np.ndarray]:
    """The size of each local coordinate: the marks' rms spread (mm) for a length, 1 for an angle."""
    spread = max(float(np.sqrt(np.mean(np.concatenate(state.shapes) ** 2))), 1.0)
    motion = problem.motion
    n_theta = len(motion.free)
    g = np.full(n_global, spread)
    g[n_global - n_theta :] = np.where(motion.free_angular, 1.0, spread)
    x = np.concatenate([np.ones(3), np.full(3, spread), np.where(motion.angular, 1.0, spread)])
    return g, x


def cost_rounding(problem: Problem, cost: float) -> float:
    """A bound on the rounding of the cost (its terms are differences of coordinates of ``|y|`` mm).

    Each weighted residual carries a rounding of a few ``eps |y| w``; the cost, ``sum e^2``,
    then ``2 sqrt(cost) sqrt(sum (eps |y| w)^2)`` times a safety factor of 8.
    """
    scale = sum(float(np.sum((np.abs(y) * w) ** 2)) for y, w in zip(problem.y, problem.w))
    return 16.0 * np.finfo(float).eps * np.sqrt(max(cost, 1e-300) * scale) + 1e-300


def predicted_decrease(neq: NormalEquations, dg: np.ndarray, dx: np.ndarray) -> float:
    """How much the step ``(dg, dx)`` lowers the cost on the Gauss-Newton model at ``neq``.

    ``-(2 b^T d + d^T H d)`` with the undamped blocks: for the Gauss-Newton step, ``b^T H^-1 b``,
    the distance to the minimum in the metric of the information (squared, in noise units).
    """
    b_d = float(neq.b_g @ dg) + float(np.sum(neq.b_l * dx))
    H_lg_dg = (neq.H_lg @ dg[:, None])[..., 0]  # (L, n_l)
    H_ll_dx = (neq.H_ll @ dx[..., None])[..., 0]
    d_H_d = float(dg @ neq.H_gg @ dg) + 2.0 * float(np.sum(dx * H_lg_dg)) + float(np.sum(dx * H_ll_dx))
    return -(2.0 * b_d + d_H_d)


def solve(
    problem: Problem, state: State, max_iterations: int = 100, tolerance: float = CONVERGENCE
) -> Solution:
    """Minimise the cost ``sum e^2`` from ``state`` by Levenberg-Marquardt (see the module docstring).

    After every accepted step the parts are re-expressed in their part frames. A step is
    accepted when it does not raise the cost beyond its rounding (:func:`cost_rounding`: near
    the minimum the last Gauss-Newton steps lower it by less than that). The iterations stop,
    converged, when the next step would move the estimate by at most ``tolerance`` of its
    standard deviation (:data:`CONVERGENCE`, :func:`predicted_decrease`; ``tolerance=0`` iterates
    to the rounding), without taking that step, or when
    an accepted step moves no unknown by more than :data:`STEP_TOLERANCE` of its scale
    (:func:`step_scales`); not converged after ``max_iterations`` or when the damping exceeds 1e12
    (no step lowers the cost). ``iterations`` counts the steps computed.

    Block by block of load cases (:func:`case_blocks`, :func:`blocked_step`): each block's normal
    equations are evaluated, eliminated and summed, and kept only within :data:`CACHE_BYTES`; a
    state's sums and its first step in one pass (:func:`summed_step`), a step after a refused one
    from its sums; a trial step is judged by its residuals alone (:func:`blocked_cost`).
    """
    motion = problem.motion
    state = in_part_frames(state)
    blocks = case_blocks(problem.n_cases)
    bases = (shape_basis(state.shapes[0]), shape_basis(state.shapes[1]))
    equations = block_equations(problem, state, bases)
    sums: BlockSums | None = None  # of the state, with its first step (summed_step)
    lam = 1e-6
    converged = False
    iterations = 0
    while iterations < max_iterations:
        iterations += 1
        try:
            if sums is None:
                sums, (dg, dx, predicted) = summed_step(equations, blocks, lam)
            else:
                dg, dx, predicted = blocked_step(equations, blocks, sums, lam)
            finite = bool(np.isfinite(dg).all() and np.isfinite(dx).all())
        except np.linalg.LinAlgError:
            finite = False
        if finite:
            assert sums is not None
            # (the predicted decrease comes from the gradient: no cancellation, exact below the
            # cost's rounding)
            if predicted <= tolerance**2 * sums.cost / max(problem.n_observations, 1):
                converged = True
                break
            g_scale, x_scale = step_scales(problem, state, len(dg))
            size = max(float(np.max(np.abs(dg) / g_scale, initial=0.0)), float(np.max(np.abs(dx) / x_scale)))
            trial = in_part_frames(retract(motion, state, bases, dg, dx))
            if blocked_cost(problem, trial, blocks) <= sums.cost + cost_rounding(problem, sums.cost):
                state = trial
                bases = (shape_basis(state.shapes[0]), shape_basis(state.shapes[1]))
                equations = block_equations(problem, state, bases)
                sums = None
                lam = max(lam / 10.0, 1e-15)
                if size <= STEP_TOLERANCE:
                    converged = True
                    break
                continue
        lam *= 10.0
        if lam > 1e12:
            break
    if sums is None:
        sums = block_sums(equations, blocks)
    return Solution(state, sums.cost, bases, iterations, converged, problem, equations)
