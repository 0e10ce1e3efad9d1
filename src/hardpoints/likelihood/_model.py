"""The likelihood of one joint: unknowns, gauge, residuals and their Jacobians, batched over load cases.

Unknowns (:class:`State`): each part's mark coordinates in its own frame (its **shape**), the
joint frames (:mod:`hardpoints.joints._motions`), and per load case S1's world pose ``(R_world_1, t_world_1)``
and the joint coordinates. Predicted marks::

    S1:  R_world_1 a_1 + t_world_1
    S2:  R_world_1 (R_1_2 a_2 + t_1_2) + t_world_1

Residuals are ``(predicted - measured) / sigma`` per coordinate, zero where a mark is not used.

**The gauge.** A part's frame is free (6 per part): moving the shape rigidly and the poses
and joint frames with it changes no prediction. Each step moves a shape only orthogonally to
the 6 infinitesimal rigid motions of the current shape (:func:`shape_basis`), and after each
step every part is re-expressed in its **part frame** (:func:`part_frame`), defined by its
shape alone, so that no mark and no load case is taken as exact.

Local coordinates of a step: the global ones ``g = (xi_1, xi_2, theta)`` (shape coordinates in
the bases, the free joint-frame directions of
:class:`hardpoints.joints._motions.JointMotion`) and per load case
``x_l = (omega, delta_t, delta_q)``: ``R_world_1 <- R_world_1 Exp(omega)``,
``t_world_1 <- t_world_1 + delta_t``, the joint coordinates (``Q <- Q Exp(.)``, scalars added).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from ..geometry import cross, skew
from ..joints._motions import JointMotion, canonical_motion, exp_rotations, motion_derivatives

__all__ = [
    "Problem",
    "State",
    "part_frame",
    "part_frames",
    "shape_basis",
    "predict",
    "residuals",
    "JacobianBlocks",
    "jacobian_blocks",
    "s1_rows",
    "s2_rows",
    "jacobians",
    "retract",
    "in_part_frames",
]

#: Principal moments (scatter eigenvalues) closer than this fraction of the largest are taken as
#: equal: the axes within their eigenspace then come from the marks (see :func:`part_frame`).
TIED_MOMENTS = 1e-9

#: A third moment below this fraction of ``largest moment ** 1.5`` does not set an axis' sign.
SKEW_FLOOR = 1e-9


@dataclass(frozen=True, eq=False)
class Problem:
    """The data of one joint: measured marks and their weights, in the load cases kept.

    Attributes
    ----------
    motion : JointMotion
    y : tuple of ndarray, shapes (L, M1, 3) and (L, M2, 3), mm
        Measured marks of S1 and S2 (world frame of each load case), 0 where not used.
    w : tuple of ndarray, same shapes, 1/mm
        ``1 / sigma`` per coordinate where the mark is used, 0 where not.
    """

    motion: JointMotion
    y: tuple[np.ndarray, np.ndarray]
    w: tuple[np.ndarray, np.ndarray]

    @property
    def n_cases(self) -> int:
        return len(self.y[0])

    @property
    def n_observations(self) -> int:
        """Number of used coordinates."""
        return int(sum(np.count_nonzero(w) for w in self.w))

    def block(self, sl: slice) -> Problem:
        """The data of the load cases ``sl`` only."""
        return replace(self, y=(self.y[0][sl], self.y[1][sl]), w=(self.w[0][sl], self.w[1][sl]))


@dataclass(frozen=True, eq=False)
class State:
    """A point of the unknowns (see the module docstring).

    Attributes
    ----------
    shapes : tuple of ndarray, shapes (M1, 3), (M2, 3), mm
        Marks of S1 and S2 in their own frames.
    J1, J2 : ndarray, shape (3, 3)
        Joint frames' axes (columns) in S1's and S2's frames.
    o1, o2 : ndarray, shape (3,), mm
        Joint frames' origins.
    R : ndarray, shape (L, 3, 3)
        ``R_world_1`` per load case.
    t : ndarray, shape (L, 3), mm
        ``t_world_1`` per load case.
    Q : ndarray, shape (L, 3, 3), or None
        Rotation coordinate of the joint, for the types that have one.
    s : ndarray, shape (L, n_scalars)
        Scalar joint coordinates (rad or mm).
    """

    shapes: tuple[np.ndarray, np.ndarray]
    J1: np.ndarray
    o1: np.ndarray
    J2: np.ndarray
    o2: np.ndarray
    R: np.ndarray
    t: np.ndarray
    Q: np.ndarray | None
    s: np.ndarray

    def case(self, l: int) -> State:
        """The state restricted to load case ``l`` (a batch of one load case)."""
        return self.block(slice(l, l + 1))

    def block(self, pick: slice) -> State:
        """The state restricted to the load cases ``pick``."""
        return replace(self, R=self.R[pick], t=self.t[pick], Q=None if self.Q is None else self.Q[pick],
                       s=self.s[pick])  # fmt: skip


# ---------------------------------------------------------------------------------- the part frame
def part_frame(shape: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The part frame of a shape: origin at its centroid, axes along its principal axes.

    Rule:

    - origin: the centroid of the marks;
    - axes: eigenvectors of the scatter ``sum (a - m)(a - m)^T``, largest spread first (the
      principal axes of inertia, smallest moment first);
    - tied moments (within :data:`TIED_MOMENTS` of the largest): inside their eigenspace the
      first axis points to the first mark (in mark order) that stands off the axes already
      chosen, projected onto the eigenspace, the next one likewise;
    - signs: x and y point where the third moment ``sum ((a - m) . e)^3`` is positive; when it
      vanishes (a symmetric shape, below :data:`SKEW_FLOOR`), towards the first mark with a
      non-zero coordinate along the axis; ``z = x cross y`` (right-handed).

    Parameters
    ----------
    shape : ndarray, shape (M, 3), mm
        At least 3 non-collinear marks.

    Returns
    -------
    centroid : ndarray, shape (3,), mm
    axes : ndarray, shape (3, 3)
        Columns are the part frame's axes in the shape's current frame (a rotation).
    """
    m = shape.mean(axis=0)
    d = shape - m
    values, vectors = np.linalg.eigh(d.T @ d)
    values, vectors = values[::-1], vectors[:, ::-1]
    scale = max(values[0], 1e-300)
    axes: list[np.ndarray] = []
    k = 0
    while k < 3:
        group = [k]
        while group[-1] + 1 < 3 and values[group[-1]] - values[group[-1] + 1] <= TIED_MOMENTS * scale:
            group.append(group[-1] + 1)
        if len(group) == 1:
            axes.append(vectors[:, k])
        else:
            axes += _axes_from_marks(d, vectors[:, group], axes, len(group))
        k = group[-1] + 1
    x, y = (_signed(d, a, scale) for a in axes[:2])
    return m, np.column_stack([x, y, cross(x, y)])


def part_frames(shapes: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """:func:`part_frame` of a batch of shapes (P, M, 3), mm: centroids (P, 3), axes (P, 3, 3).

    The same rule, vectorised over the batch; a shape with tied moments or a vanishing third
    moment (where the rule turns to the marks' order) goes through :func:`part_frame` itself.
    """
    m = shapes.mean(axis=1)
    d = shapes - m[:, None]
    values, vectors = np.linalg.eigh(np.swapaxes(d, 1, 2) @ d)
    values, vectors = values[:, ::-1], vectors[:, :, ::-1]
    scale = np.maximum(values[:, 0], 1e-300)
    tied = (values[:, :2] - values[:, 1:] <= TIED_MOMENTS * scale[:, None]).any(axis=1)
    third = np.sum((d @ vectors[:, :, :2]) ** 3, axis=1)  # (P, 2)
    weak = (np.abs(third) <= SKEW_FLOOR * scale[:, None] ** 1.5).any(axis=1)
    axes = np.empty_like(vectors)
    axes[..., :2] = vectors[:, :, :2] * np.where(third > 0, 1.0, -1.0)[:, None, :]
    axes[..., 2] = cross(axes[..., 0], axes[..., 1])
    for k in np.flatnonzero(tied | weak):
        m[k], axes[k] = part_frame(shapes[k])
    return m, axes


def _axes_from_marks(d: np.ndarray, space: np.ndarray, chosen: list[np.ndarray], n: int) -> list[np.ndarray]:
    """``n`` orthonormal axes of the eigenspace ``space`` (3, n), from the marks in their order."""
    out: list[np.ndarray] = []
    spread = np.sqrt(max(float((d**2).sum()), 1e-300))
    for mark in d:
        if len(out) == n - 1:
            break
        v = space @ (space.T @ mark)
        for a in out:
            v = v - (a @ v) * a
        if np.linalg.norm(v) > 1e-6 * spread:
            out.append(v / np.linalg.norm(v))
    if len(out) < n:  # the last axis of the eigenspace: what is left of it
        rest = space - sum(np.outer(a, a @ space) for a in out)
        _, _, Vt = np.linalg.svd(rest.T)
        out.append(Vt[0] if out else space[:, 0])
    return out


def _signed(d: np.ndarray, axis: np.ndarray, scale: float) -> np.ndarray:
    c = d @ axis
    third = float(np.sum(c**3))
    if abs(third) > SKEW_FLOOR * scale**1.5:
        return axis if third > 0 else -axis
    standing = np.flatnonzero(np.abs(c) > 1e-6 * np.sqrt(scale))
    return axis if not standing.size or c[standing[0]] > 0 else -axis


def shape_basis(shape: np.ndarray) -> np.ndarray:
    """An orthonormal basis (M, 3, 3M - 6) of the shape changes orthogonal to its 6 rigid motions.

    The rigid motions of the shape ``a`` (M, 3): the 3 translations and the 3 infinitesimal
    rotations ``e_i x a_m``; the basis spans their orthogonal complement in ``R^{3M}``.
    """
    M = len(shape)
    d = shape - shape.mean(axis=0)
    rigid = np.concatenate([np.tile(np.eye(3), (M, 1)), -skew(d).reshape(3 * M, 3)], axis=1)  # (3M, 6)
    U, _, _ = np.linalg.svd(rigid, full_matrices=True)
    return U[:, 6:].reshape(M, 3, 3 * M - 6)


def in_part_frames(state: State) -> State:
    """The same state with each shape in its part frame (:func:`part_frame`): no prediction changes."""
    (m1, V1), (m2, V2) = part_frame(state.shapes[0]), part_frame(state.shapes[1])
    return replace(
        state,
        shapes=((state.shapes[0] - m1) @ V1, (state.shapes[1] - m2) @ V2),
        J1=V1.T @ state.J1,
        o1=V1.T @ (state.o1 - m1),
        J2=V2.T @ state.J2,
        o2=V2.T @ (state.o2 - m2),
        R=state.R @ V1,
        t=state.t + state.R @ m1,
    )


# ---------------------------------------------------------------------------------- predictions
@dataclass(frozen=True, eq=False)
class _Kinematics:
    """What S2's predictions and its Jacobians share."""

    R_M: np.ndarray  # (L, 3, 3)
    t_M: np.ndarray  # (L, 3)
    z2: np.ndarray  # (M2, 3): S2's marks in its joint frame
    w: np.ndarray  # (L, M2, 3): S2's marks in S1's joint frame
    x2: np.ndarray  # (L, M2, 3): S2's marks in S1's frame
    y2: np.ndarray  # (L, M2, 3): predicted S2 marks


def _kinematics(motion: JointMotion, state: State) -> _Kinematics:
    a2 = state.shapes[1]
    R_M, t_M = canonical_motion(motion, state.Q, state.s)
    z2 = (a2 - state.o2) @ state.J2
    w = z2 @ np.swapaxes(R_M, 1, 2) + t_M[:, None]
    x2 = w @ state.J1.T + state.o1
    y2 = x2 @ np.swapaxes(state.R, 1, 2) + state.t[:, None]
    return _Kinematics(R_M, t_M, z2, w, x2, y2)


def predict(motion: JointMotion, state: State) -> tuple[np.ndarray, np.ndarray]:
    """Predicted marks of S1 (L, M1, 3) and S2 (L, M2, 3), mm, world frame of each load case."""
    y1 = state.shapes[0] @ np.swapaxes(state.R, 1, 2) + state.t[:, None]
    return y1, _kinematics(motion, state).y2


def relative_motion(motion: JointMotion, state: State) -> tuple[np.ndarray, np.ndarray]:
    """``R_1_2`` (L, 3, 3) and ``t_1_2`` (L, 3) mm of the state, in the parts' frames."""
    R_M, t_M = canonical_motion(motion, state.Q, state.s)
    R_1_2 = state.J1 @ R_M @ state.J2.T
    return R_1_2, state.o1 + t_M @ state.J1.T - R_1_2 @ state.o2


def residuals(problem: Problem, state: State) -> np.ndarray:
    """Weighted residuals (L, 3 M1 + 3 M2): ``(predicted - measured) / sigma``, 0 where not used."""
    y1, y2 = predict(problem.motion, state)
    L = problem.n_cases
    e1, e2 = (w * (y - measured) for w, y, measured in zip(problem.w, (y1, y2), problem.y))
    return np.concatenate([e1.reshape(L, -1), e2.reshape(L, -1)], axis=1)


@dataclass(frozen=True, eq=False)
class JacobianBlocks:
    """The weighted residuals and their Jacobian by part, without the zero blocks of :func:`jacobians`.

    S1's residuals depend on no joint coordinate, on neither S2's shape nor the joint frames; S2's
    not on S1's shape. Each block is weighted (``1 / sigma`` per coordinate, 0 where a mark is not
    used); its rows are **coordinate-major**: row ``i M + m`` is coordinate ``i`` of mark ``m``
    (:func:`jacobians` has them mark by mark).

    Attributes
    ----------
    e1 : ndarray, shape (L, 3 M1)
        S1's weighted residuals.
    A1 : ndarray, shape (L, 3 M1, 6)
        With respect to the load case's ``(omega, delta_t)``.
    B1 : ndarray, shape (L, 3 M1, n1)
        With respect to S1's shape coordinates ``xi_1``.
    e2 : ndarray, shape (L, 3 M2)
    A2 : ndarray, shape (L, 3 M2, 6 + k)
        With respect to ``(omega, delta_t, delta_q)``.
    B2 : ndarray, shape (L, 3 M2, n2 + n_theta)
        With respect to ``(xi_2, theta)``.
    """

    e1: np.ndarray
    A1: np.ndarray
    B1: np.ndarray
    e2: np.ndarray
    A2: np.ndarray
    B2: np.ndarray


def jacobian_blocks(problem: Problem, state: State, bases: tuple[np.ndarray, np.ndarray]) -> JacobianBlocks:
    """Residuals and their Jacobians in the local coordinates, by part, batched over the load cases.

    Each derivative is written in one of S1's frames (its part frame, its joint frame) for all of
    a part's marks at once, ``(3, M, n)``, and turned into the world by one ``(3, 3) @ (3, M n)``
    product per load case (:func:`_turn`); then weighted. :class:`JacobianBlocks` gives the layout.

    Parameters
    ----------
    bases : tuple of ndarray, shapes (M1, 3, n1), (M2, 3, n2)
        The shape bases (:func:`shape_basis` of the current shapes).
    """
    return JacobianBlocks(*s1_rows(problem, state, bases[0]), *s2_rows(problem, state, bases[1]))


def s1_rows(problem: Problem, state: State, N1: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """S1's blocks of :func:`jacobian_blocks`: ``e1`` (L, 3 M1), ``A1`` (L, 3 M1, 6), ``B1`` (L, 3 M1, n1).

    ``d/d(omega) = -R [a1]_x``, ``d/d(delta_t) = I``, ``d/d(xi_1) = R N1``: S1's rows depend on its
    shape and its pose alone.
    """
    R, a1 = state.R, state.shapes[0]
    L, M1, n1 = len(R), len(a1), N1.shape[-1]
    w1 = np.swapaxes(problem.w[0], 1, 2)[..., None]  # (L, 3, M1, 1)
    turned = _turn(R, np.concatenate([-_cross_matrices(a1), np.moveaxis(N1, 1, 0)], axis=-1)) * w1
    A1 = np.empty((L, 3, M1, 6))
    A1[..., :3] = turned[..., :3]
    A1[..., 3:] = w1 * np.eye(3)[:, None, :]
    e1 = w1[..., 0] * (R @ a1.T + state.t[..., None] - np.swapaxes(problem.y[0], 1, 2))
    return e1.reshape(L, 3 * M1), A1.reshape(L, 3 * M1, 6), turned[..., 3:].reshape(L, 3 * M1, n1)


def s2_rows(problem: Problem, state: State, N2: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """S2's blocks of :func:`jacobian_blocks`: ``e2`` (L, 3 M2), ``A2`` (L, 3 M2, 6 + k), ``B2``
    (L, 3 M2, n2 + n_theta).

    ``d/d(omega) = -R [x2]_x``, ``d/d(delta_t) = I``, ``d/d(q_j) = R J1 (R_M (omega_j x z2) + tau_j)``,
    ``d/d(xi_2) = R R_1_2 N2``, the joint frames' in :func:`_frame_columns`.
    """
    motion = problem.motion
    kin = _kinematics(motion, state)
    R = state.R
    L, M2, k, n2 = len(R), len(N2), motion.size, N2.shape[-1]
    w2 = np.swapaxes(problem.w[1], 1, 2)[..., None]  # (L, 3, M2, 1)
    RJ1 = R @ state.J1
    RJ1RM = RJ1 @ kin.R_M
    omega, tau = motion_derivatives(motion, state.s)  # (L, k, 3) each
    turned = (-_cross_matrices(kin.z2).reshape(3 * M2, 3) @ np.swapaxes(omega, 1, 2)).reshape(L, 3, M2, k)
    A2 = np.empty((L, 3, M2, 6 + k))
    A2[..., :3] = _turn(R, -_cross_matrices(kin.x2))
    A2[..., 3:6] = np.eye(3)[:, None, :]
    A2[..., 6:] = _turn(RJ1RM, turned)
    if np.any(tau):
        A2[..., 6:] += (RJ1 @ np.swapaxes(tau, 1, 2))[:, :, None, :]
    B2 = np.empty((L, 3, M2, n2 + len(motion.free)))
    B2[..., :n2] = _turn(RJ1RM @ state.J2.T, np.moveaxis(N2, 1, 0))
    B2[..., n2:] = _frame_columns(motion, kin, RJ1, RJ1RM)
    A2 *= w2
    B2 *= w2
    e2 = w2[..., 0] * np.swapaxes(kin.y2 - problem.y[1], 1, 2)
    return e2.reshape(L, 3 * M2), A2.reshape(L, 3 * M2, 6 + k), B2.reshape(L, 3 * M2, -1)


def _cross_matrices(x: np.ndarray) -> np.ndarray:
    """``[x_m]_x`` of points x (..., M, 3) coordinate-major, (..., 3, M, 3): ``out[..., i, m, j] =
    skew(x[..., m, :])[i, j]``."""
    out = np.zeros(x.shape[:-2] + (3,) + x.shape[-2:])
    out[..., 0, :, 1], out[..., 0, :, 2] = -x[..., 2], x[..., 1]
    out[..., 1, :, 0], out[..., 1, :, 2] = x[..., 2], -x[..., 0]
    out[..., 2, :, 0], out[..., 2, :, 1] = -x[..., 1], x[..., 0]
    return out


def _turn(R: np.ndarray, d: np.ndarray) -> np.ndarray:
    """``R[l] @ d[l]`` over the first axis of d: R (L, 3, 3), d (3, M, n) or (L, 3, M, n) -> (L, 3, M, n).

    One ``(3, 3) @ (3, M n)`` product per load case (a batch of small products: no BLAS threads)."""
    flat = d.reshape(d.shape[:-3] + (3, -1))
    return (R @ flat).reshape((len(R),) + d.shape[-3:])


def _frame_columns(motion: JointMotion, kin: _Kinematics, RJ1: np.ndarray, RJ1RM: np.ndarray) -> np.ndarray:
    """S2's derivatives (L, 3, M2, n_theta) along the free joint-frame directions, coordinate-major.

    The 12 directions in groups of 3: ``omega_1`` (``-R J1 [w]_x``), ``delta_o1`` (``R J1``),
    ``omega_2`` (``R J1 R_M [z2]_x``), ``delta_o2`` (``-R J1 R_M``); only the groups with a free
    direction are computed.
    """
    L, M2 = len(RJ1), len(kin.z2)
    groups = (
        lambda: _turn(RJ1, -_cross_matrices(kin.w)),
        lambda: RJ1[:, :, None, :],
        lambda: _turn(RJ1RM, _cross_matrices(kin.z2)),
        lambda: -RJ1RM[:, :, None, :],
    )
    free = np.asarray(motion.free, dtype=int)
    out = np.empty((L, 3, M2, len(free)))
    for g, group in enumerate(groups):
        chosen = np.flatnonzero(free // 3 == g)
        if chosen.size:
            out[..., chosen] = group()[..., free[chosen] % 3]
    return out


def jacobians(
    problem: Problem, state: State, bases: tuple[np.ndarray, np.ndarray]
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Residuals and their Jacobians in the local coordinates, batched over the load cases: the
    blocks of :func:`jacobian_blocks` written out with their zeros.

    Parameters
    ----------
    bases : tuple of ndarray, shapes (M1, 3, n1), (M2, 3, n2)
        The shape bases (:func:`shape_basis` of the current shapes).

    Returns
    -------
    e : ndarray, shape (L, n_r)
        Weighted residuals, ``n_r = 3 M1 + 3 M2``.
    A : ndarray, shape (L, n_r, 6 + k)
        With respect to the load case's own coordinates ``(omega, delta_t, delta_q)``.
    B : ndarray, shape (L, n_r, n1 + n2 + n_theta)
        With respect to the global coordinates ``(xi_1, xi_2, theta)``.
    """
    blocks = jacobian_blocks(problem, state, bases)
    L, M1, M2 = problem.n_cases, problem.w[0].shape[1], problem.w[1].shape[1]

    def by_mark(rows: np.ndarray, M: int) -> np.ndarray:  # (L, 3 M, ...) coordinate-major -> mark by mark
        return np.swapaxes(rows.reshape(L, 3, M, -1), 1, 2).reshape(L, 3 * M, -1)

    n_l, n1, n_2 = blocks.A2.shape[-1], blocks.B1.shape[-1], blocks.B2.shape[-1]
    A = np.zeros((L, 3 * (M1 + M2), n_l))
    B = np.zeros((L, 3 * (M1 + M2), n1 + n_2))
    A[:, : 3 * M1, :6], A[:, 3 * M1 :] = by_mark(blocks.A1, M1), by_mark(blocks.A2, M2)
    B[:, : 3 * M1, :n1], B[:, 3 * M1 :, n1:] = by_mark(blocks.B1, M1), by_mark(blocks.B2, M2)
    e = np.concatenate([by_mark(blocks.e1, M1), by_mark(blocks.e2, M2)], axis=1)[..., 0]
    return e, A, B


def retract(
    motion: JointMotion,
    state: State,
    bases: tuple[np.ndarray, np.ndarray],
    dg: np.ndarray,
    dx: np.ndarray,
) -> State:
    """Apply a step: global ``dg`` (n1 + n2 + n_theta,) and per load case ``dx`` (L, 6 + k)."""
    N1, N2 = bases
    n1, n2 = N1.shape[-1], N2.shape[-1]
    theta = np.zeros(12)
    theta[list(motion.free)] = dg[n1 + n2 :]
    Q, s = state.Q, state.s
    dq = dx[:, 6:]
    if motion.rotation:
        assert Q is not None
        Q = Q @ exp_rotations(dq[:, :3])
        dq = dq[:, 3:]
    return State(
        shapes=(state.shapes[0] + N1 @ dg[:n1], state.shapes[1] + N2 @ dg[n1 : n1 + n2]),
        J1=state.J1 @ exp_rotations(theta[0:3]),
        o1=state.o1 + state.J1 @ theta[3:6],
        J2=state.J2 @ exp_rotations(theta[6:9]),
        o2=state.o2 + state.J2 @ theta[9:12],
        R=state.R @ exp_rotations(dx[:, :3]),
        t=state.t + dx[:, 3:6],
        Q=Q,
        s=s + dq,
    )
