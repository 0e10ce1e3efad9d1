"""Joints whose centre, a point of S2, slides along a straight line of S1.

``spherical_translational``: the tie-rod inner ball joint on the hidden steering rack
(S1 chassis, S2 steering rod). ``strut``: the McPherson top mount, a point of the chassis
(S2) that slides along the strut axis fixed in the spindle plate (S1) (paper, III.C and E).

The unknowns are the point ``c`` (reference coordinates, mm) and the line direction
``u``. The positions ``q_l = R_1_2[l] c + t_1_2[l]`` must be collinear; both solvers
minimise the sum of their squared distances to their best-fit line,

    F(c, u) = sum_l | P_u (q_l - mean_l q_l) |^2,   P_u = I - u u^T,

which is the smallest eigenvalue of the inertia tensor of the points (paper eqs. 17-21).

- ``solver="paper"``: Nelder-Mead on ``c`` of that smallest eigenvalue, as in the paper,
  started from the user's guess or else from the least-squares fixed point.
- ``solver="default"``: for a fixed ``u`` the problem is linear in ``c``. A grid of line
  directions over the whole hemisphere, each solved exactly for ``c``, finds the candidate
  basins without any starting point; Levenberg-Marquardt on ``(c, u)`` from the grid's lowest
  local minima (:data:`GRID_STARTS`) then converges quadratically (a start far above the lowest
  stops in the slow tail of its own minimum, :data:`MOMENT_FAR`), the lowest minimum is kept,
  and ``c`` is finally solved exactly for the final ``u``. It cannot be sent to a far false
  minimum by a poor start. From a ``start`` (a Monte Carlo draw started at the
  nominal estimate) the grid is skipped.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

from ..geometry import cross, norms, skew
from ..result import JointUncertainty
from ._base import (
    JointContext,
    JointEstimate,
    Params,
    RelativeMotion,
    assess_axis,
    canonical_sign,
    fmt_vector,
    helper_axis,
    hemisphere_directions,
    least_squares_near,
    levenberg_marquardt_normal,
    misfit_note,
    tangent_frame,
    unit,
)
from .point import solve_fixed_point

__all__ = [
    "SOLVERS",
    "GRID_DIRECTIONS",
    "solve_line",
    "solve_lines",
    "LineLinearization",
    "linearize_line",
    "describe_line",
    "describe_strut",
    "assess_line",
]

SOLVERS = ("default", "paper")

#: Number of line directions tried over the hemisphere by the default solver (about 7 degrees apart).
GRID_DIRECTIONS = 400

#: Levenberg-Marquardt starts from the grid's lowest local minima: with small motions (a few degrees,
#: a few mm of travel) the basin of the true line is narrower than the grid's spacing, and the grid's
#: best direction can lie in a far basin (on a tracking sweep of the Exudyn corner at 0.001 mm, 43
#: degrees off with the centre 1.2 m away).
GRID_STARTS = 8

#: The default solver's starts are solved in blocks of at most this many load-case rows (the
#: starts of a short motion all at once, those of a long one a few at a time): memory, not result.
START_ROWS = 20_000

#: The identity (3, 3) and, for :func:`_line_normal`'s columns of c, the first three unit vectors of
#: ``y = (c, 1)`` (1, 3, 1, 1, 4): formed once, read-only.
_EYE3 = np.eye(3)
_UNIT_COLUMNS = np.eye(4)[:3][None, :, None, None, :]
_EYE3.flags.writeable = _UNIT_COLUMNS.flags.writeable = False


def solve_line(
    R_1_2: np.ndarray, t_1_2: np.ndarray, context: JointContext, start: Params | None = None
) -> Params:
    """Centre and line of a sphere-on-line joint for K motions at once (see the module docstring).

    Parameters
    ----------
    R_1_2 : ndarray, shape (K, L, 3, 3)
    t_1_2 : ndarray, shape (K, L, 3), mm
    start : Params, optional
        Where to start (a batch of one or of K): the grid search is skipped.

    Returns
    -------
    Params
        ``location`` (K, 3), ``axis`` (K, 3) and ``extra["iterations"]`` (K,).
    """
    if context.solver == "paper":
        c, u, iterations = _solve_paper(R_1_2, t_1_2, context, start)
    elif context.solver == "default":
        c, u, iterations = _solve_default(R_1_2, t_1_2, context.reference_point, start)
    else:
        raise ValueError(f"unknown solver {context.solver!r}; expected one of {SOLVERS}")
    if start is None:
        u = canonical_sign(u)
    else:
        assert start.axis is not None  # a start of a sphere-on-line joint has a line
        u = _same_sign(u, start.axis)
    return Params(c, axis=u, extra={"iterations": iterations})


def _same_sign(u: np.ndarray, reference: np.ndarray) -> np.ndarray:
    return np.where((np.einsum("ki,ki->k", u, np.broadcast_to(reference, u.shape)) < 0)[:, None], -u, u)


def _centred(R_1_2: np.ndarray, t_1_2: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``D_l = R_l - mean R`` (K, L, 3, 3), ``e_l = t_l - mean t`` (K, L, 3): q_l - mean q = D_l c + e_l."""
    L = R_1_2.shape[1]  # the means as np.mean takes them (its sum, then / L), fewer calls
    return (
        R_1_2 - np.add.reduce(R_1_2, axis=1, keepdims=True) / L,
        t_1_2 - np.add.reduce(t_1_2, axis=1, keepdims=True) / L,
    )


def _best_points_for_directions(
    D: np.ndarray, e: np.ndarray, U: np.ndarray, near: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """For each motion k and direction ``U[g]``, the ``c`` minimising F(c, U[g]) and that minimum.

    ``F(c, u) = c^T N c - 2 c^T g + |e|^2 - u^T Q u`` with ``N(u) = sum_l D_l^T P_u D_l`` and
    ``g(u) = -sum_l D_l^T P_u e_l``; both are quadratic in ``u``, so they are built from a few
    sums over the load cases (81 numbers at most) and the cost of the grid does not grow with
    the number of load cases. A tiny Tikhonov term towards ``near`` (K, 3) keeps directions where
    ``c`` is undetermined finite. D (K, L, 3, 3), e (K, L, 3), U (G, 3): returns (K, G, 3), (K, G).
    """
    N0 = np.einsum("klia,klib->kab", D, D)
    T = np.einsum("klia,kljb->kiajb", D, D)
    S = np.einsum("klia,klj->kiaj", D, e)
    h0 = np.einsum("klia,kli->ka", D, e)
    Q = np.einsum("kli,klj->kij", e, e)
    N = N0[:, None] - _quadratic_in_directions(U, T)
    g = -h0[:, None] + _vector_quadratic_in_directions(U, S)
    eps = 1e-12 * np.maximum(np.einsum("kii->k", N0), 1e-300)[:, None, None, None]
    c = np.linalg.solve(N + eps * _EYE3, (g + eps[..., 0] * near[:, None])[..., None])[..., 0]
    # F only ranks the directions (_grid_minima): its sums as two-operand products (a three-operand
    # einsum loops over every index at once), the same to rounding
    F = (
        np.einsum("kgb,kgb->kg", np.einsum("kga,kgab->kgb", c, N), c)
        - 2.0 * np.einsum("kga,kga->kg", c, g)
        + np.einsum("kli,kli->k", e, e)[:, None]
        - np.einsum("kgj,gj->kg", U @ Q, U)
    )
    return c, F


def _quadratic_in_directions(U: np.ndarray, T: np.ndarray) -> np.ndarray:
    """``sum_ij U_gi U_gj T_kiajb`` (K, G, 3, 3) for the directions U (G, 3) and T (K, 3, 3, 3, 3).

    The products and the sum of ``np.einsum("gi,gj,kiajb->kgab", U, U, T)``, in its order (``(U_gi
    U_gj) T``, ``i`` then ``j``, left to right; the same numbers to the bit with numpy 2.4), six times
    faster: the three-operand einsum loops over every index at once, this over the directions.
    """
    Ut = np.ascontiguousarray(U.T)
    W = Ut[:, None, :] * Ut[None, :, :]  # (3, 3, G)
    total = T[:, 0, :, 0, :, None] * W[0, 0]  # (K, 3, 3, G)
    for i, j in ((i, j) for i in range(3) for j in range(3)):
        if i or j:
            total = total + T[:, i, :, j, :, None] * W[i, j]
    return np.ascontiguousarray(np.moveaxis(total, -1, 1))


def _vector_quadratic_in_directions(U: np.ndarray, S: np.ndarray) -> np.ndarray:
    """``sum_ij U_gi U_gj S_kiaj`` (K, G, 3) for the directions U (G, 3) and S (K, 3, 3, 3).

    The products and the sum of ``np.einsum("gi,gj,kiaj->kga", U, U, S)``, in its order (``(U_gi
    U_gj) S``; over ``j`` for each ``i``, then those three sums left to right; the same numbers to the
    bit with numpy 2.4), three times faster, as :func:`_quadratic_in_directions`.
    """
    Ut = np.ascontiguousarray(U.T)
    W = Ut[:, None, :] * Ut[None, :, :]  # (3, 3, G)
    blocks = []
    for i in range(3):
        block = S[:, i, :, 0, None] * W[i, 0]  # (K, 3, G)
        block = block + S[:, i, :, 1, None] * W[i, 1]
        blocks.append(block + S[:, i, :, 2, None] * W[i, 2])
    return np.ascontiguousarray(np.moveaxis(blocks[0] + blocks[1] + blocks[2], -1, 1))


def _line_residuals(
    D: np.ndarray, e: np.ndarray, c: np.ndarray, u: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Residuals ``P_u (D_l c + e_l)`` (K, 3L) and their Jacobian (K, 3L, 5) in (c, tangent of u).

    D (K, L, 3, 3), e (K, L, 3), c (K, 3), u (K, 3) unit. The derivative along a tangent step
    ``delta`` of ``u`` is ``-(delta (u . v) + u (delta . v))``.
    """
    K = len(c)
    P = _EYE3 - u[:, :, None] * u[:, None, :]
    E = tangent_frame(u, helper_axis(u))
    v = (D @ c[:, None, :, None])[..., 0] + e  # (K, L, 3)
    r = v @ P
    J_c = P[:, None] @ D
    uv = (v @ u[:, :, None])[..., 0]
    vE = v @ E
    J_u = -(uv[..., None, None] * E[:, None] + u[:, None, :, None] * vE[:, :, None, :])
    return r.reshape(K, -1), np.concatenate([J_c, J_u], axis=-1).reshape(K, -1, 5)


def _step_line(x, step):
    """Apply steps (K, 5) to ``(c, u)``: c moves, u turns in its tangent plane and stays unit."""
    c, u = x
    return _turned(c, u, _frame(u), step)


def _frame(u: np.ndarray) -> np.ndarray:
    """The tangent frame (K, 3, 2) of the unit vectors u (K, 3) that the steps of u are taken in."""
    return tangent_frame(u, helper_axis(u))


def _turned(c: np.ndarray, u: np.ndarray, E: np.ndarray, step: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """c (K, 3) and u (K, 3) moved by steps (K, 5), u in its tangent frame E (K, 3, 2)."""
    u = u + np.einsum("kia,ka->ki", E, step[:, 3:])
    u /= norms(u, keepdims=True)
    return c + step[:, :3], u


def _step_framed(x, step):
    """:func:`_step_line` of ``(c, u, E)``, E the tangent frame of u (the moments' iterations carry it:
    their normal equations and their next step both need it)."""
    c, u = _turned(*x, step)
    return c, u, _frame(u)


def _line_moments(D: np.ndarray, e: np.ndarray) -> np.ndarray:
    """``sum_l w_l w_l^T`` (K, 12, 12) of ``w_l = [D_l | e_l]`` (3 x 4, row by row): every sum over the
    load cases that the normal equations of F(c, u) need (:func:`_line_normal`). D (K, L, 3, 3),
    e (K, L, 3)."""
    W = np.concatenate([D, e[..., None]], axis=-1).reshape(*D.shape[:2], 12)
    return np.einsum("kla,klb->kab", W, W)


def _line_normal(moments: np.ndarray, c: np.ndarray, u: np.ndarray, E: np.ndarray | None = None):
    """The normal equations of the residuals of :func:`_line_residuals` from their moments (K, 12, 12):
    ``(J^T J (K, 5, 5), J^T r (K, 5), |r|^2 (K,))`` at c (K, 3), u (K, 3) unit (E: its tangent frame
    (K, 3, 2), :func:`_frame`, when already known), at a cost that does not grow with the number of
    load cases.

    Each column of ``[J_l | r_l]`` is ``T w_l`` with ``T`` (3, 12) of c and u alone (``v_l = W_l y``,
    ``y = (c, 1)``): ``P W_l e_a`` (c), ``-(E_b u^T + u E_b^T) W_l y`` (tangent b of u), ``P W_l y``
    (r); so ``[J | r]^T [J | r] = T^T moments T`` summed. Rounding: the moments hold the
    squares of the points' spread, the cost only that of the residuals, so the cost is as precise as
    ``eps |v|^2 / |r|^2`` (about 1e-10 relative): a start for the full residuals' last steps.
    """
    K = len(c)
    E = _frame(u) if E is None else E  # (K, 3, 2)
    y = np.empty((K, 4))  # (c, 1)
    y[:, :3] = c
    y[:, 3] = 1.0
    Eb = E.transpose(0, 2, 1)  # (K, 2, 3): the tangents
    # the matrices that multiply y: the two turns of u (negated below) and P, in one array, so that
    # one product writes the columns of both
    Z = np.empty((K, 3, 3, 3))
    turn, P = Z[:, :2], Z[:, 2]
    np.multiply(Eb[..., :, None], u[:, None, None, :], out=turn)
    turn += u[:, None, :, None] * Eb[..., None, :]
    np.negative(turn, out=turn)
    np.subtract(_EYE3, u[:, :, None] * u[:, None, :], out=P)
    T = np.empty((K, 6, 3, 3, 4))  # column, row i of the residual, (j, A) of w
    np.multiply(P[:, None, :, :, None], _UNIT_COLUMNS, out=T[:, :3])
    np.multiply(Z[..., None], y[:, None, None, None, :], out=T[:, 3:])
    # G_xy = sum_i T_xi moments T_yi^T, as two matrix products (a three-operand einsum loops in C
    # over every index at once: ten times slower at 8 problems)
    weighted = (T.reshape(K, 18, 12) @ moments).reshape(K, 6, 36)
    G = weighted @ T.reshape(K, 6, 36).transpose(0, 2, 1)
    return G[:, :5, :5], G[:, :5, 5], G[:, 5, 5]


#: The moments' Levenberg-Marquardt stops at this relative change of the cost, or where their
#: rounding (about 1e-10 of the cost, :func:`_line_normal`) no longer lets a step lower it; the full
#: residuals' steps then take it to the last bits.
MOMENT_TOL = 1e-15

#: The moments' Levenberg-Marquardt also stops where a step is refused although the Gauss-Newton
#: model predicts it lowers the cost by at most this fraction: the cost's rounding (about 1e-10,
#: :func:`_line_normal`), not the model, refused it (``floor`` of :func:`levenberg_marquardt_normal`).
MOMENT_FLOOR = 1e-12

#: The starts whose minima from the moments lie within this (relative) of the lowest are polished
#: on the full residuals, and the lowest of those kept: distinct minima, closer than that, would be
#: a tie the moments' rounding cannot break. A start that came to the lowest one's line (to 1e-7 rad:
#: the point is then solved exactly for the line, :func:`_exact_point`) is not polished again.
MOMENT_TIE = 1e-6

#: A grid start of the moments' Levenberg-Marquardt stops where its cost is above this many times the
#: lowest any start of its motion has come to (the lowest minimum is at most that: a cost only falls)
#: while its last step took off less than :data:`MOMENT_SLOW` of it: the slow tail of a far, wider
#: minimum (a large residual: Gauss-Newton's steps there shrink by a constant ratio, about 0.2 on the
#: pseudo-McPherson tie rod's, ten steps to its last bits), which it cannot leave for one that ties
#: the lowest (:data:`MOMENT_TIE`, the starts polished): that would take its steps growing a
#: millionfold. The minima kept, and every number of the estimate, are those without the rule.
MOMENT_FAR = 10.0

#: See :data:`MOMENT_FAR`.
MOMENT_SLOW = 1e-6


def solve_lines(R_1_2: np.ndarray, t_1_2: np.ndarray, near: np.ndarray) -> Params:
    """:func:`solve_line` (the default solver, no start) of K motions that each have their own
    context, solved as one batch: the joints of a mechanism that slide on a line, whose starts then
    take their Levenberg-Marquardt steps together (one loop of Python calls for all of them, where
    each joint ran its own); each motion's numbers are those :func:`solve_line` gives it alone.

    Parameters
    ----------
    R_1_2 : ndarray, shape (K, L, 3, 3)
    t_1_2 : ndarray, shape (K, L, 3), mm
    near : ndarray, shape (K, 3), mm
        Each motion's ``context.reference_point``.

    Returns
    -------
    Params
        ``location`` (K, 3), ``axis`` (K, 3) and ``extra["iterations"]`` (K,).
    """
    c, u, iterations = _solve_default(R_1_2, t_1_2, near, None)
    return Params(c, axis=canonical_sign(u), extra={"iterations": iterations})


def _solve_default(R_1_2, t_1_2, near, start):
    """The default solver of K motions; ``near`` (3,) or (K, 3), mm: the point nearest which an
    undetermined centre is taken (the context's reference point)."""
    D, e = _centred(R_1_2, t_1_2)
    K = len(D)
    near = np.broadcast_to(near, (K, 3))
    moments = _line_moments(D, e)
    if start is not None:
        x0 = (np.broadcast_to(start.location, (K, 3)).copy(), np.broadcast_to(start.axis, (K, 3)).copy())
        (_, u), iterations, _ = _polished(D, e, moments, np.arange(K), x0)
        return _exact_point(D, e, u, near), u, iterations
    U, neighbours = _grid(GRID_DIRECTIONS)
    c_grid, F = _best_points_for_directions(D, e, U, near)
    picks = _grid_minima(neighbours, F, GRID_STARTS)  # (K, S), the grid's best first
    n_starts = picks.shape[1]
    c0, u0 = c_grid[np.arange(K)[:, None], picks].reshape(-1, 3), U[picks].reshape(-1, 3)
    # Problem i = k * S + s (motion k from start s): each start's minimum from the moments, at a cost
    # that does not grow with the load cases, then the starts tied for the lowest polished on the full
    # residuals (at 100 000 load cases, 8 starts of the two sphere-on-line joints on the full
    # residuals took about 7 s).
    owner = np.repeat(np.arange(K), n_starts)
    (c, u), iterations = _moment_steps(moments[owner], (c0, u0), n_starts)
    cost = _line_normal(moments[owner], c, u)[2].reshape(K, n_starts)
    polish = np.flatnonzero(_to_polish(cost, u.reshape(K, n_starts, 3)))
    full = np.full(K * n_starts, np.inf)
    (c[polish], u[polish]), more, full[polish] = _polished(D, e, None, owner[polish], (c[polish], u[polish]))
    iterations[polish] += more
    # the lowest of the starts' minima (the first among equals)
    pick = np.arange(K) * n_starts + np.argmin(full.reshape(K, n_starts), axis=1)
    u, iterations = u[pick], iterations.reshape(K, n_starts).sum(axis=1)
    return _exact_point(D, e, u, near), u, iterations


def _to_polish(cost: np.ndarray, u: np.ndarray) -> np.ndarray:
    """Which starts (K, S) of bool to polish: each motion's lowest minimum from the moments, and the
    others within :data:`MOMENT_TIE` of it on another line. cost (K, S), u (K, S, 3)."""
    K = len(cost)
    best = np.argmin(cost, axis=1)
    low = cost[np.arange(K), best][:, None]
    tied = cost <= low + MOMENT_TIE * np.abs(low)
    turn = cross(u, u[np.arange(K), best][:, None])
    turned = norms(turn)  # sine of their angle
    same = turned <= 1e-7
    out = tied & ~same
    out[np.arange(K), best] = True
    return out


def _block(D: np.ndarray) -> int:
    """Problems solved at once on the full residuals: at most :data:`START_ROWS` load-case rows."""
    return max(1, START_ROWS // max(D.shape[1], 1))


def _moment_steps(moments: np.ndarray, x0: tuple[np.ndarray, np.ndarray], starts: int = 1):
    """Levenberg-Marquardt on ``(c, u)`` from the moments (K, 12, 12) of each problem, from x0. With
    ``starts`` > 1 the problems are those many starts of each motion in turn (``k * starts + s``):
    a start far above the lowest of its motion stops in its slow tail (:data:`MOMENT_FAR`)."""
    c, u = x0

    def far(cost: np.ndarray, decrease: np.ndarray) -> np.ndarray:
        lowest = np.repeat(cost.reshape(-1, starts).min(axis=1), starts)
        return (cost > MOMENT_FAR * lowest) & (decrease < MOMENT_SLOW * cost)

    (c, u, _), iterations = levenberg_marquardt_normal(
        lambda x: _line_normal(moments, *x), (c, u, _frame(u)), _step_framed, tol=MOMENT_TOL,
        step_scale=_scale(c), floor=MOMENT_FLOOR, give_up=far if starts > 1 else None,
    )  # fmt: skip
    return (c, u), iterations


def _polished(D, e, moments, owner: np.ndarray, x0: tuple[np.ndarray, np.ndarray]):
    """Problems ``i`` (motions ``owner[i]`` of D, e) from x0: first on the moments (when given),
    then :data:`POLISH_STEPS` Gauss-Newton steps on the full residuals, in blocks of at most
    :data:`START_ROWS` load-case rows (memory, not result). Returns ``(c, u)`` and the iterations,
    (n,) each."""
    c, u = x0[0].copy(), x0[1].copy()
    iterations = np.zeros(len(owner), dtype=int)
    if moments is not None:
        (c, u), iterations = _moment_steps(moments[owner], (c, u))
    cost = np.empty(len(owner))
    for first in range(0, len(owner), _block(D)):
        i = np.arange(first, min(first + _block(D), len(owner)))
        c[i], u[i], cost[i] = _gauss_newton_line(*_rows(D, e, owner[i]), (c[i], u[i]))
    return (c, u), iterations + POLISH_STEPS, cost


def _rows(D: np.ndarray, e: np.ndarray, owner: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The motions ``owner`` of D, e: a view for one (a long motion is not copied), else a copy."""
    if len(owner) == 1:
        return D[owner[0], None], e[owner[0], None]
    return D[owner], e[owner]


#: Gauss-Newton steps on the full residuals after the moments' minimum: it is within their rounding
#: of the true one (a flat valley: the cost changes there by less than its own rounding, so a step
#: cannot be judged by it), and each step squares the distance, down to the gradient's rounding.
POLISH_STEPS = 2


def _gauss_newton_line(D: np.ndarray, e: np.ndarray, x: tuple[np.ndarray, np.ndarray]):
    """:data:`POLISH_STEPS` undamped Gauss-Newton steps on ``(c, u)`` from x, for each motion of D
    (K, L, 3, 3), e (K, L, 3); a step that fails (singular normal equations) or raises the cost by
    more than its rounding is not taken. Returns c, u and their cost |r|^2 (K,). One set of
    residuals and Jacobian is held at a time (memory)."""
    c, u = x
    r, J = _line_residuals(D, e, c, u)
    cost = (r * r).sum(axis=-1)
    for k in range(POLISH_STEPS):
        JT = np.swapaxes(J, 1, 2)
        step = _solve(JT @ J, (JT @ r[..., None])[..., 0])
        del JT, J
        solved = np.isfinite(step).all(axis=-1)
        c_new, u_new = _step_line((c, u), np.where(solved[:, None], step, 0.0))
        r, J = _line_residuals(D, e, c_new, u_new)
        cost_new = (r * r).sum(axis=-1)
        take = solved & (cost_new <= cost * (1.0 + 1e-12))
        c, u = np.where(take[:, None], c_new, c), np.where(take[:, None], u_new, u)
        cost = np.where(take, cost_new, cost)
        if not take.all() and k + 1 < POLISH_STEPS:  # back where a step did not go: its residuals
            r, J = _line_residuals(D, e, c, u)
    return c, u, cost


def _solve(A: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``-A^-1 b`` for each (K, p, p), (K, p); NaN where A is singular."""
    try:
        return -np.linalg.solve(A, b[..., None])[..., 0]
    except np.linalg.LinAlgError:
        pass
    out = np.full(b.shape, np.nan)
    for k in range(len(A)):  # one by one: the singular ones stay NaN
        try:
            out[k] = -np.linalg.solve(A[k], b[k])
        except np.linalg.LinAlgError:
            pass
    return out


def _scale(c: np.ndarray) -> np.ndarray:
    """Marquardt's step scale of ``(c, tangent of u)``: mm of the point's size, 1 for the tangent."""
    return np.concatenate(
        [np.repeat(np.maximum(np.abs(c).max(axis=-1, keepdims=True), 1.0), 3, axis=-1), np.ones((len(c), 2))],
        axis=-1,
    )


@functools.cache
def _grid(n: int) -> tuple[np.ndarray, np.ndarray]:
    """The grid of :func:`hemisphere_directions` ``(n, 3)`` and each direction's 8 nearest lines
    (indices (8, n): row ``r`` holds every direction's ``r``-th nearest, sign-free), formed once
    per size: both are read-only."""
    U = hemisphere_directions(n)
    neighbours = np.ascontiguousarray(np.argsort(-np.abs(U @ U.T), axis=1)[:, 1:9].T)
    U.flags.writeable = neighbours.flags.writeable = False
    return U, neighbours


def _grid_minima(neighbours: np.ndarray, F: np.ndarray, n: int) -> np.ndarray:
    """The grid directions (indices (K, n)) where F (K, G) is lowest among their 8 nearest lines
    (``neighbours`` (8, G), :func:`_grid`), lowest first (the grid's best first); fewer minima than
    ``n``: the next lowest directions fill in."""
    # F at most the least of its neighbours' (NaN: no minimum), each neighbour a row of F's columns
    minimum = F <= np.minimum.reduce(np.take(F, neighbours, axis=1), axis=1)
    order = np.lexsort((F, ~minimum), axis=-1)  # minima first, each group by F
    return order[:, : min(n, F.shape[1])]


def _exact_point(D: np.ndarray, e: np.ndarray, u: np.ndarray, near: np.ndarray) -> np.ndarray:
    """The exact ``c`` minimising F(c, u) for each final ``u``, nearest ``near`` along a free direction."""
    K = len(D)
    P = _EYE3 - u[:, :, None] * u[:, None, :]
    M = np.einsum("kij,kljm->klim", P, D).reshape(K, -1, 3)
    b = -np.einsum("kli,kij->klj", e, P).reshape(K, -1)
    return least_squares_near(M, b, near)[0]


def _inertia_smallest(D: np.ndarray, e: np.ndarray, c: np.ndarray) -> tuple[float, np.ndarray]:
    """Smallest eigenvalue of the inertia tensor of the points ``q_l(c)`` (one motion) and its eigenvector."""
    d = np.einsum("lij,j->li", D, c) + e
    tau = (d**2).sum() * np.eye(3) - d.T @ d
    values, vectors = np.linalg.eigh(tau)
    return float(values[0]), vectors[:, 0]


def _solve_paper(R_1_2, t_1_2, context, start):
    """The paper's Nelder-Mead, one motion at a time (it is sequential by nature)."""
    from scipy.optimize import minimize

    D, e = _centred(R_1_2, t_1_2)
    K = len(D)
    if start is not None:
        starts = np.broadcast_to(start.location, (K, 3))
    elif context.guess is not None:
        starts = np.broadcast_to(context.guess, (K, 3))
    else:
        starts = solve_fixed_point(R_1_2, t_1_2, context).location
    c, u, iterations = np.empty((K, 3)), np.empty((K, 3)), np.empty(K, dtype=int)
    for k in range(K):
        found = minimize(
            lambda x, k=k: _inertia_smallest(D[k], e[k], x)[0],
            starts[k],
            method="Nelder-Mead",
            options={"xatol": 1e-7, "fatol": 1e-14, "maxiter": 20000, "maxfev": 20000},
        )
        c[k], u[k], iterations[k] = found.x, _inertia_smallest(D[k], e[k], found.x)[1], found.nit
    return c, u, iterations


@dataclass(frozen=True, eq=False)
class LineLinearization:
    """Optimality of a sphere-on-line joint, with the line's point ``p`` as an unknown.

    ``F = sum_l |P_u (q_l - p)|^2``, ``q_l = R_l c + t_l``, is the loss of the module docstring
    once minimised over ``p`` (``p`` = the mean of the ``q_l``, across ``u``), so each term depends on
    one load case. Local coordinates ``x = (c - c_0, a, b, p_1, p_2)`` (7): ``u = unit(u_0 + E_0 (a, b))``,
    ``p = p_0 + E_0 (p_1, p_2)``. Conditions, with ``v_l = q_l - p``: ``sum_l R_l^T P_u v_l = 0`` (3),
    ``E(u)^T sum_l (u . v_l) v_l = 0`` (2), ``E_0^T sum_l P_u v_l = 0`` (2).
    """

    nominal: Params
    size: int = 7

    def _frame0(self) -> np.ndarray:
        u0 = self.nominal.axis
        assert u0 is not None  # the nominal estimate of a sphere-on-line joint has a line
        return tangent_frame(u0, helper_axis(u0))

    def _unknowns(self, x: np.ndarray):
        E0 = self._frame0()
        c = self.nominal.location + x[:, :3]
        u = unit(self.nominal.axis + np.einsum("kia,na->ni", E0, x[:, 3:5]))
        p = self.nominal.extra["line_point"] + np.einsum("kia,na->ni", E0, x[:, 5:7])
        return c, u, p, E0

    def parameters(self, x: np.ndarray) -> Params:
        c, u, _, _ = self._unknowns(x)
        return Params(c, axis=u)

    def conditions(
        self, x: np.ndarray, R_1_2: np.ndarray, t_1_2: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        c, u, p, E0 = self._unknowns(x)
        assert self.nominal.axis is not None  # see _frame0
        E = tangent_frame(u, helper_axis(self.nominal.axis))
        # einsum, not matmul: products of 3-vectors over every load case, which BLAS would run as
        # tall matrix products on its threads, slower than on one (issue 20)
        v = np.einsum("...ij,...j->...i", R_1_2, c[:, None]) + t_1_2 - p[:, None]
        along = np.einsum("...i,...i->...", v, u[:, None])
        across = v - along[..., None] * u[:, None]
        terms = np.concatenate(
            [
                np.einsum("...ji,...j->...i", R_1_2, across),
                np.einsum("...li,...ia->...la", v * along[..., None], E),
                np.einsum("...i,ia->...a", across, E0[0]),
            ],
            axis=-1,
        )
        return terms, np.zeros((len(x), 7), dtype=terms.dtype)

    def jacobian(self, R_1_2: np.ndarray, t_1_2: np.ndarray) -> np.ndarray:
        """``dF / dx`` (7, 7) summed over the load cases at the nominal, exact, from a few sums over
        them (in blocks of 4096). With ``dv = R dc - E_0 dp``, ``du = E_0 da``, ``along = u . v``:
        ``d across = P dv - (du . v) u - along du``, and the frame's turn ``dE`` meets only
        ``m = sum_l v_l along_l``."""
        assert self.nominal.location is not None and self.nominal.axis is not None  # see _frame0
        c, u, p = self.nominal.location[0], self.nominal.axis[0], self.nominal.extra["line_point"][0]
        E0 = self._frame0()[0]  # (3, 2)
        P = _EYE3 - np.outer(u, u)
        S_R, RuRu, Ruv, aR, vRu, vv = (np.zeros((3, 3)) for _ in range(6))
        a_sum, m = 0.0, np.zeros(3)
        for lo in range(0, len(R_1_2), 4096):
            R = R_1_2[lo : lo + 4096]
            v = np.einsum("lij,j->li", R, c) + t_1_2[lo : lo + 4096] - p
            along = v @ u
            Ru = np.einsum("lji,j->li", R, u)  # R^T u
            S_R += R.sum(axis=0)
            RuRu += np.einsum("li,lj->ij", Ru, Ru)
            Ruv += np.einsum("li,lj->ij", Ru, v)  # sum R^T u v^T
            aR += np.einsum("l,lij->ij", along, R)
            vRu += np.einsum("li,lj->ij", v, Ru)  # sum v (R^T u)^T = sum v u^T R
            vv += np.einsum("li,lj->ij", v, v)
            a_sum += float(along.sum())
            m += np.einsum("li,l->i", v, along)
        L = len(R_1_2)
        H = np.zeros((7, 7))
        # term 1: sum_l R^T across
        H[:3, :3] = L * np.eye(3) - RuRu  # sum R^T P R
        H[:3, 3:5] = -(Ruv + aR.T) @ E0
        H[:3, 5:] = -S_R.T @ P @ E0
        # term 2: E^T sum_l v along
        H[3:5, :3] = E0.T @ (aR + vRu)
        H[3:5, 3:5] = E0.T @ vv @ E0 + self._frame_turn(u, E0, m)
        H[3:5, 5:] = -a_sum * np.eye(2)
        # term 3: E_0^T sum_l across
        H[5:, :3] = E0.T @ S_R
        H[5:, 3:5] = -a_sum * np.eye(2)
        H[5:, 5:] = -L * np.eye(2)
        return H

    def _frame_turn(self, u: np.ndarray, E0: np.ndarray, m: np.ndarray) -> np.ndarray:
        """``d(E^T) m / da`` (2, 2): how the frame ``E(u)`` (e1 = unit(h x u), e2 = u x e1, h the
        nominal's helper axis) turns with u along each tangent ``E_0[:, j]``."""
        h = helper_axis(u[None])[0]
        w = cross(h, u)
        size = np.sqrt(w.dot(w))  # np.linalg.norm's, fewer calls
        e1 = w / size
        out = np.empty((2, 2))
        for j in range(2):
            du = E0[:, j]
            de1 = (_EYE3 - np.outer(e1, e1)) @ cross(h, du) / size
            de2 = cross(du, e1) + cross(u, de1)
            out[:, j] = [de1 @ m, de2 @ m]
        return out

    def motion_derivatives(self, R_1_2: np.ndarray, t_1_2: np.ndarray) -> np.ndarray:
        """``dF_l / dtheta_l`` (L, 7, 6) at the nominal, exact. With ``R' = exp([Omega]) R``,
        ``t' = t + T``: ``dv = D theta``, ``D = [-[R c]_x, I]``, and (``P = I - u u^T``)
        ``d(R^T P v) = R^T [P v]_x Omega + R^T P dv``, ``d(E^T v (u . v)) = E^T ((u . v) I + v u^T) dv``,
        ``d(E_0^T P v) = E_0^T P dv``."""
        assert self.nominal.location is not None and self.nominal.axis is not None  # see _frame0
        c, u, p = self.nominal.location[0], self.nominal.axis[0], self.nominal.extra["line_point"][0]
        E0 = self._frame0()[0]  # (3, 2); E = E_0 at the nominal
        P = _EYE3 - np.outer(u, u)
        Rc = np.einsum("lij,j->li", R_1_2, c)
        v = Rc + t_1_2 - p
        along = v @ u
        D = np.empty((len(R_1_2), 3, 6))
        D[..., :3] = -skew(Rc)
        D[..., 3:] = np.eye(3)
        PD = np.einsum("ij,ljk->lik", P, D)
        out = np.empty((len(R_1_2), 7, 6))
        out[:, :3] = np.einsum("lji,ljk->lik", R_1_2, PD)
        out[:, :3, :3] += np.einsum("lji,ljk->lik", R_1_2, skew(v @ P))
        # E^T ((u . v) I + v u^T) D = (u . v) E^T D + (E^T v) (u^T D)
        uD = np.einsum("i,lik->lk", u, D)
        out[:, 3:5] = (
            along[:, None, None] * np.einsum("ia,lik->lak", E0, D) + (v @ E0)[:, :, None] * uD[:, None, :]
        )
        out[:, 5:] = np.einsum("ia,lik->lak", E0, PD)
        return out


def linearize_line(params: Params, context: JointContext, motion: RelativeMotion) -> LineLinearization:
    """The optimality conditions of :func:`solve_line` about ``params`` (a batch of one)."""
    assert params.location is not None and params.axis is not None  # a sphere-on-line joint
    c, u = params.location[0], params.axis[0]
    q = motion.points(c)
    point = np.add.reduce(q, axis=0) / len(q)  # np.mean's steps, fewer calls
    nominal = Params(
        params.location, axis=params.axis, extra={"line_point": point[None] - u * (u @ (point - c))}
    )
    return LineLinearization(nominal)


def describe_line(params: Params, motion: RelativeMotion, context: JointContext) -> JointEstimate:
    """Residual per load case: the distance of the joint centre to the fitted line (mm).

    ``extra["travel_mm"]`` is its position along the line in each load case, relative to the
    reference load case; ``extra["solver"]`` and ``extra["iterations"]`` say how it was found.
    """
    assert params.location is not None and params.axis is not None  # a sphere-on-line joint
    c, u = params.location[0], params.axis[0]
    D, e = _centred(motion.R_1_2[None], motion.t_1_2[None])
    r, J = _line_residuals(D, e, params.location, params.axis)
    r = r[0].reshape(-1, 3)
    residuals = norms(r)
    travel = (motion.points(c) - c) @ u
    notes: list[str] = []
    well = True
    if np.ptp(travel) <= 10 * max(context.displacement_noise_mm(c), 1e-9):
        well = False
        notes.append(
            f"the joint centre barely slides along the line ({np.ptp(travel):.3g} mm): the line is not "
            f"determined; add load cases that move {context.parts[1]} along it (steering)"
        )
    notes += misfit_note(residuals, context, "sphere-on-line")
    iterations = params.extra.get("iterations")
    return JointEstimate(
        params=Params(params.location, axis=params.axis),
        residuals_mm=residuals,
        singular_values=np.linalg.svd(J[0, :, :3], compute_uv=False),
        well_determined=well,
        notes=notes,
        extra={
            "solver": context.solver,
            "iterations": None if iterations is None else int(np.asarray(iterations)[0]),
            "travel_mm": travel,
        },
    )


def describe_strut(params: Params, motion: RelativeMotion, context: JointContext) -> JointEstimate:
    """McPherson strut: as :func:`describe_line`; the top mount is a rubber mount, so the point
    found is where the chassis best stays on the strut axis: the axis direction comes out well,
    the location less so."""
    estimate = describe_line(params, motion, context)
    estimate.notes.append(
        "strut top mount is elastic: the point found is where the chassis best stays on the strut axis, "
        "which the mount's deflection shifts"
    )
    return estimate


def assess_line(
    motion: RelativeMotion, context: JointContext, estimate: JointEstimate, uncertainty: JointUncertainty
) -> tuple[bool, list[str]]:
    """Sphere-on-line joints: the centre's 1-sigma and the line's direction must be bounded.

    The weak direction of a tie-rod inner joint found from vertical loads and steering is
    across the rack line: to first order, a point moved that way still slides on a line.
    """
    sigma, directions = uncertainty.sigma_mm, uncertainty.sigma_directions
    s1, s2 = context.parts
    if np.isnan(sigma[0]):
        return True, []
    weak = canonical_sign(directions[0])
    size = f"{sigma[0]:.3g} mm" if np.isfinite(sigma[0]) else "unbounded"
    if not (np.isfinite(sigma[0]) and sigma[0] <= context.max_sigma_mm):
        return False, [
            f"the joint centre is not determined along {fmt_vector(weak)} (1-sigma {size}): to first order "
            f"a point moved that way still slides on a line; add load cases that turn {s2} relative to "
            f"{s1} about another axis"
        ]
    notes = []
    if sigma[0] > 0.1 * context.max_sigma_mm or sigma[0] > 10 * sigma[-1]:
        notes.append(
            f"the joint centre is weakly determined along {fmt_vector(weak)}: 1-sigma {size}, "
            f"{sigma[0] / max(sigma[-1], 1e-300):.0f} times its best direction; load cases that turn "
            f"{s2} relative to {s1} about another axis (or measuring the point directly) would pin it"
        )
    well, axis_notes = assess_axis(context, uncertainty, "the line")
    return well, notes + axis_notes
