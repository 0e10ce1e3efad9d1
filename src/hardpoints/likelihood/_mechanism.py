"""The maximum likelihood of a mechanism's ideal joints solved together (issue 18).

One likelihood holds every ideal joint of a mechanism: every part's **shape** (its marks in its
part frame), every joint's **frames** in its two parts (:mod:`hardpoints.joints._motions`), and
per load case the **pose of one root part** per connected group of parts and every joint's
**coordinates**. The ideal joints must form a tree (a forest): every other part's pose then follows
from its parent's down the tree, through the joint between them, so each joint's constraint is met
by construction and a part carried by several joints (a spindle) has one shape and one pose per
load case for all of them. A loop of ideal joints is refused (its closure would be a constraint).

Predicted marks of part ``p`` in load case ``l``: ``R_world_p a_p + t_world_p``, with::

    (R_world_c, t_world_c) = (R_world_p, t_world_p) o X_j   (the child c of p through joint j)
    X_j = (J1 R_M J2^T, o1 + J1 t_M - X_R o2)               (S2 seen from S1; its inverse when c is S1)

``R_M, t_M`` the joint's canonical motion of its coordinates. The estimate minimises::

    sum_(l, p, m used) | (y[l, p, m] - predicted[l, p, m]) / sigma[l, p, m] |^2

by the Levenberg-Marquardt of :mod:`._solver` (its damped Schur step, :func:`~._solver.predicted_decrease`
and its stopping rule) with the per-load-case unknowns eliminated: time and memory linear in the
number of load cases. The gauge is the pairwise fit's: each shape moves only orthogonally to its
6 rigid motions (:func:`~._model.shape_basis`) and after each step every part is re-expressed in
its part frame (:func:`~._model.part_frame`); the reference load case only names the reporting frame.

Local coordinates of a step: global ``g`` (every part's shape coordinates in its basis, then every
joint's free frame directions) and per load case ``x_l`` (each root's ``(omega, delta_t)``:
``R <- R Exp(omega)``, ``t <- t + delta_t``; then every joint's coordinates, ``Q <- Q Exp(.)``,
scalars added).
"""

from __future__ import annotations

import functools
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass, replace

import numpy as np

from ..errors import IdentificationError, MeasurementError, MechanismError
from ..geometry import rotvecs_from_matrices, skew
from ..joints import Params
from ..joints._motions import (
    MOTIONS,
    JointMotion,
    canonical_motion,
    exp_rotations,
    motion_derivatives,
    params_from_vectors,
    part_vectors,
    report_vectors,
    sign_axes,
)
from ..kinematics import PoseFit, fit_poses, relative_motion
from ._estimate import (
    NOISE_SHARE,
    VERDICTS,
    JointLikelihood,
    JointStart,
    ModelTest,
    ParamsCovariance,
    _flatten,
    _inverse,
    _model_test,
    _motion_of,
    _noise_share,
    fit_joint,
    initial_state,
)
from ._free import free_fits
from ._model import part_frame, part_frames, shape_basis
from ._solver import (
    CONVERGENCE,
    SIGMA_POINT_CASES,
    STEP_TOLERANCE,
    BlockCache,
    BlockSums,
    InformationBlocks,
    NormalEquations,
    block_sums,
    blocked_information,
    blocked_step,
    cached,
    case_blocks,
    eliminated_products,
    information_blocks,
    inverse_cholesky,
    normal_equations,
    reduced_information,
    stacked_product,
    summed_step,
)
from ._verdict import (
    _Z_95,
    PROFILE_FLOOR,
    Verdict,
    _positive_inverse,
    profile_half_width,
    set_variance,
    start_once,
    walk,
    weak_direction,
)

__all__ = ["IdealJoint", "MechanismLikelihood", "fit_mechanism", "spanning_forest", "Forest", "Edge"]

#: Finite-difference step of the reported quantities, relative to each unknown's scale (as the
#: pairwise fit's).
_FD_STEP = 6e-6

_NOISE_CHOICES = ("given", "estimated")

#: ``fit_mechanism``'s verdicts: ``fit_joint``'s, and ``pairwise`` (each joint judged by its
#: pairwise profile, :func:`_pairwise_profiles`: for a comparison).
_VERDICTS = VERDICTS + ("pairwise",)


# ---------------------------------------------------------------------------------- the tree
@dataclass(frozen=True)
class IdealJoint:
    """An ideal joint of the mechanism.

    Attributes
    ----------
    name : str
    kind : str
        One of :data:`hardpoints.joints._motions.ML_TYPES`.
    parts : tuple of str
        ``(S1, S2)``: S2's motion is seen from S1, as for :func:`~._estimate.fit_joint`.
    """

    name: str
    kind: str
    parts: tuple[str, str]


@dataclass(frozen=True)
class Edge:
    """A joint walked from its ``parent`` part to its ``child``; ``forward``: the parent is S1."""

    joint: int
    parent: int
    child: int
    forward: bool


@dataclass(frozen=True)
class Forest:
    """Root parts (one per connected group of parts) and the edges, each parent reached before its
    child (indices into the parts and the joints)."""

    roots: tuple[int, ...]
    edges: tuple[Edge, ...]


def spanning_forest(
    n_parts: int, pairs: Sequence[tuple[int, int]], names: Sequence[str], root: int | None = None
) -> Forest:
    """The tree of the ideal joints, breadth first from ``root`` (default: the part carrying most
    joints; then the next part not reached, for another connected group).

    Parameters
    ----------
    n_parts : int
    pairs : sequence of (int, int)
        Each joint's S1 and S2 (part indices).
    names : sequence of str
        The joints' names, for the messages.
    root : int, optional

    Raises
    ------
    MechanismError
        A joint closes a loop of ideal joints.
    """
    carried = np.zeros(n_parts, dtype=int)
    for pair in pairs:
        carried[list(pair)] += 1
    order = [int(p) for p in np.argsort(-carried, kind="stable")]
    if root is not None:
        order.insert(0, int(root))
    seen: set[int] = set()
    walked: set[int] = set()
    roots: list[int] = []
    edges: list[Edge] = []
    for start in order:
        if start in seen:
            continue
        roots.append(start)
        seen.add(start)
        queue = [start]
        while queue:
            part = queue.pop(0)
            for j, pair in enumerate(pairs):
                if j in walked or part not in pair:
                    continue
                other = pair[1] if pair[0] == part else pair[0]
                if other in seen:
                    raise MechanismError(
                        f"joint {names[j]!r} closes a loop of ideal joints: the mechanism's likelihood "
                        "solves a tree of ideal joints (its closure would be a constraint, not modelled); "
                        "fit the joints of the loop pairwise (fit_joint), or leave this one out"
                    )
                walked.add(j)
                seen.add(other)
                queue.append(other)
                edges.append(Edge(j, part, other, pair[0] == part))
    return Forest(tuple(roots), tuple(edges))


# ---------------------------------------------------------------------------------- the model
@dataclass(frozen=True, eq=False)
class _Model:
    """The data: the joints' motions and parts, the tree, the measured marks and their weights.

    ``y[p]``, ``w[p]`` (L, M_p, 3): part p's measured marks (0 where not used) and ``1 / sigma``
    (0 where not used), over the kept load cases and the part's active marks.
    """

    motions: tuple[JointMotion, ...]
    pairs: tuple[tuple[int, int], ...]
    forest: Forest
    y: tuple[np.ndarray, ...]
    w: tuple[np.ndarray, ...]

    @property
    def n_observations(self) -> int:
        return int(sum(np.count_nonzero(w) for w in self.w))

    def block(self, sl: slice) -> _Model:
        """The data of the load cases ``sl`` only."""
        return replace(self, y=tuple(y[sl] for y in self.y), w=tuple(w[sl] for w in self.w))


@dataclass(frozen=True, eq=False)
class _State:
    """A point of the unknowns.

    ``shapes[p]`` (M_p, 3) mm; ``frames[j] = (J1, o1, J2, o2)``; ``Q[j]`` (L, 3, 3) or None,
    ``s[j]`` (L, n_scalars); ``R_root`` (L, n_roots, 3, 3), ``t_root`` (L, n_roots, 3) mm.
    """

    shapes: tuple[np.ndarray, ...]
    frames: tuple[tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray], ...]
    Q: tuple[np.ndarray | None, ...]
    s: tuple[np.ndarray, ...]
    R_root: np.ndarray
    t_root: np.ndarray

    def case(self, l: int) -> _State:
        """The state in load case ``l`` only (a batch of one)."""
        return self.block(slice(l, l + 1))

    def block(self, pick: slice) -> _State:
        """The state in the load cases ``pick`` only."""
        Q = tuple(None if q is None else q[pick] for q in self.Q)
        return replace(
            self, Q=Q, s=tuple(s[pick] for s in self.s), R_root=self.R_root[pick], t_root=self.t_root[pick]
        )

    def tiled(self, n: int) -> _State:
        """``n`` copies of the load cases, stacked along them."""
        Q = tuple(None if q is None else np.tile(q, (n, 1, 1)) for q in self.Q)
        return replace(
            self,
            Q=Q,
            s=tuple(np.tile(s, (n, 1)) for s in self.s),
            R_root=np.tile(self.R_root, (n, 1, 1, 1)),
            t_root=np.tile(self.t_root, (n, 1, 1)),
        )


@dataclass(frozen=True)
class _Layout:
    """Where each local coordinate sits: global (shapes, then joint frames) and per load case
    (roots' poses, then joints' coordinates); the shape bases of the state."""

    bases: tuple[np.ndarray, ...]
    shape: tuple[slice, ...]
    frames: tuple[slice, ...]
    root: tuple[slice, ...]
    coordinates: tuple[slice, ...]
    n_g: int
    n_x: int


def _slices(sizes: Sequence[int], start: int = 0) -> tuple[tuple[slice, ...], int]:
    out = []
    for n in sizes:
        out.append(slice(start, start + n))
        start += n
    return tuple(out), start


def _layout(model: _Model, state: _State) -> _Layout:
    bases = tuple(shape_basis(a) for a in state.shapes)
    shape, n = _slices([b.shape[-1] for b in bases])
    frames, n_g = _slices([len(m.free) for m in model.motions], n)
    root, n = _slices([6] * len(model.forest.roots))
    coordinates, n_x = _slices([m.size for m in model.motions], n)
    return _Layout(bases, shape, frames, root, coordinates, n_g, n_x)


def _scales(model: _Model, state: _State, layout: _Layout) -> tuple[np.ndarray, np.ndarray]:
    """Each local coordinate's size (g (n_g,), x (n_x,)): the marks' rms spread (mm) for a
    length, 1 for an angle."""
    spread = max(float(np.sqrt(np.mean(np.concatenate(state.shapes) ** 2))), 1.0)
    g, x = np.full(layout.n_g, spread), np.full(layout.n_x, spread)
    for j, motion in enumerate(model.motions):
        g[layout.frames[j]] = np.where(motion.free_angular, 1.0, spread)
        x[layout.coordinates[j]] = np.where(motion.angular, 1.0, spread)
    for sl in layout.root:
        x[sl.start : sl.start + 3] = 1.0
    return g, x


def _retract(model: _Model, state: _State, layout: _Layout, dg: np.ndarray, dx: np.ndarray) -> _State:
    """The state moved by ``dg`` and ``dx`` (L, n_x), as the pairwise ``retract`` moves it.

    ``dg`` (n_g,) moves the global unknowns every load case shares; ``dg`` (L, n_g) moves them in
    each load case by its own step: the result is then a batch of L states, batch dimension first
    (each shape (L, M_p, 3), each frame (L, 3, 3) and (L, 3)), as :func:`_moved_states` makes
    them, from a ``state`` of L load cases or of one (broadcast)."""
    shapes = tuple(
        a + _along(b, dg[..., sl]) for a, b, sl in zip(state.shapes, layout.bases, layout.shape, strict=True)
    )
    frames, Qs, ss = [], [], []
    for j, (J1, o1, J2, o2) in enumerate(state.frames):
        motion = model.motions[j]
        theta = np.zeros(dg.shape[:-1] + (12,))
        theta[..., list(motion.free)] = dg[..., layout.frames[j]]
        frames.append(
            (
                _turned(J1, theta[..., 0:3]),
                o1 + _rotated(J1, theta[..., 3:6]),
                _turned(J2, theta[..., 6:9]),
                o2 + _rotated(J2, theta[..., 9:12]),
            )
        )
        dq = dx[:, layout.coordinates[j]]
        Q = state.Q[j]
        if motion.rotation:
            assert Q is not None
            Q = _turned(Q, dq[:, :3])
            dq = dq[:, 3:]
        Qs.append(Q)
        ss.append(state.s[j] + dq)
    omega = np.stack([dx[:, sl][:, :3] for sl in layout.root], axis=1)
    delta = np.stack([dx[:, sl][:, 3:] for sl in layout.root], axis=1)
    return _State(
        shapes, tuple(frames), tuple(Qs), tuple(ss), _turned(state.R_root, omega), state.t_root + delta
    )


def _along(basis: np.ndarray, d: np.ndarray) -> np.ndarray:
    """The shape change ``basis @ d`` (M, 3) of ``basis`` (M, 3, k) and ``d`` (k,), or a batch
    of them (N, M, 3) of ``d`` (N, k)."""
    return basis @ d if d.ndim == 1 else np.einsum("mik,nk->nmi", basis, d)


def _rotated(R: np.ndarray, v: np.ndarray) -> np.ndarray:
    """``R v`` of ``R`` (..., 3, 3) and ``v`` (..., 3), the batch axes broadcast (one product
    where either is a single one)."""
    if v.ndim == 1:
        return R @ v
    if R.ndim == 2:
        return v @ R.T
    return (R @ v[..., None])[..., 0]


def _turned(R: np.ndarray, omega: np.ndarray) -> np.ndarray:
    """``R Exp(omega)`` (batched; ``Exp(0)`` is the identity exactly), ``R`` itself where no
    rotation is asked for (the solver's steps leave the frames of the joints' rotations as they
    are, without their exponentials), repeated along a batch of ``omega`` that ``R`` lacks."""
    if omega.any():
        return R @ exp_rotations(omega)
    batch = np.broadcast_shapes(R.shape[:-2], omega.shape[:-1])
    return R if batch == R.shape[:-2] else np.broadcast_to(R, batch + R.shape[-2:])


def _in_part_frames(model: _Model, state: _State) -> _State:
    """The same state with every shape in its part frame: no prediction changes (a child's pose
    follows its frames; each root's pose is re-expressed)."""
    m, V = zip(*(part_frame(a) for a in state.shapes), strict=True)
    shapes = tuple((a - c) @ v for a, c, v in zip(state.shapes, m, V, strict=True))
    frames = []
    for (i1, i2), (J1, o1, J2, o2) in zip(model.pairs, state.frames, strict=True):
        frames.append((V[i1].T @ J1, V[i1].T @ (o1 - m[i1]), V[i2].T @ J2, V[i2].T @ (o2 - m[i2])))
    roots = list(model.forest.roots)
    V_r, m_r = np.stack([V[p] for p in roots]), np.stack([m[p] for p in roots])
    R_root = state.R_root @ V_r
    t_root = state.t_root + np.einsum("lrij,rj->lri", state.R_root, m_r)
    return replace(state, shapes=shapes, frames=tuple(frames), R_root=R_root, t_root=t_root)


def _relative(model: _Model, state: _State, j: int):
    """Joint ``j``'s canonical motion and S2 seen from S1, ``(R_M, t_M, X_R, X_t)`` (L, ...); of
    a batch of states (:func:`_retract`), each load case with its own frames."""
    J1, o1, J2, o2 = state.frames[j]
    R_M, t_M = canonical_motion(model.motions[j], state.Q[j], state.s[j])
    X_R = J1 @ R_M @ np.swapaxes(J2, -1, -2)
    return R_M, t_M, X_R, o1 + _rotated(J1, t_M) - _rotated(X_R, o2)


def _inverted(X_R: np.ndarray, X_t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The inverse of a batch of motions."""
    return np.swapaxes(X_R, 1, 2), -np.einsum("lji,lj->li", X_R, X_t)


def _poses(model: _Model, state: _State) -> tuple[np.ndarray, np.ndarray]:
    """Every part's pose (L, P, 3, 3), (L, P, 3) mm, down the tree."""
    L, P = len(state.R_root), len(model.y)
    R, t = np.zeros((L, P, 3, 3)), np.zeros((L, P, 3))
    R[:, list(model.forest.roots)], t[:, list(model.forest.roots)] = state.R_root, state.t_root
    for e in model.forest.edges:
        _, _, Y_R, Y_t = _relative(model, state, e.joint)
        if not e.forward:
            Y_R, Y_t = _inverted(Y_R, Y_t)
        R[:, e.child] = R[:, e.parent] @ Y_R
        t[:, e.child] = np.einsum("lij,lj->li", R[:, e.parent], Y_t) + t[:, e.parent]
    return R, t


def _predict(model: _Model, state: _State) -> tuple[np.ndarray, ...]:
    """Predicted marks of each part (L, M_p, 3), mm."""
    R, t = _poses(model, state)
    return tuple(a @ np.swapaxes(R[:, p], 1, 2) + t[:, p, None] for p, a in enumerate(state.shapes))


def _joint_derivatives(model: _Model, state: _State, j: int, relative=None):
    """How S2's motion seen from S1 moves (``X_R <- X_R Exp(eta)``, ``X_t <- X_t + tau``) along
    joint ``j``'s coordinates, ``eta_q, tau_q`` (L, 3, k), and its free frame directions,
    ``eta_f, tau_f`` (L, 3, n_free); ``relative``: :func:`_relative` of the joint, when computed."""
    motion = model.motions[j]
    J1, _, J2, o2 = state.frames[j]
    R_M, t_M, X_R, _ = _relative(model, state, j) if relative is None else relative
    L = len(X_R)
    omega, tau = motion_derivatives(motion, state.s[j])
    X_o2 = X_R @ skew(o2)
    eta_q = np.einsum("ij,lkj->lik", J2, omega)
    tau_q = np.einsum("ij,lkj->lik", J1, tau) + X_o2 @ eta_q
    eta_w1 = J2 @ np.swapaxes(R_M, 1, 2)
    eta_w2 = np.broadcast_to(-J2, (L, 3, 3))
    zero = np.zeros((L, 3, 3))
    eta = np.concatenate([eta_w1, zero, eta_w2, zero], axis=-1)  # (omega_1, delta_o1, omega_2, delta_o2)
    tau12 = np.concatenate(
        [-J1 @ skew(t_M) + X_o2 @ eta_w1, np.broadcast_to(J1, (L, 3, 3)), X_o2 @ eta_w2, -X_R @ J2], axis=-1
    )
    free = list(motion.free)
    return eta_q, tau_q, eta[..., free], tau12[..., free]


def _part_columns(model: _Model, layout: _Layout) -> list[tuple[np.ndarray, np.ndarray]]:
    """The unknowns each part's rows depend on: per part, the indices of its load-case unknowns
    (its root's pose, the coordinates of every joint on its path from the root) and of its global
    ones (the frames of those joints, then its shape); every other column of its rows is zero.

    Made once per tree and layout of the unknowns (:func:`_columns_of`, kept): the same arrays
    each call, which the callers only read."""
    spans = tuple(
        tuple((sl.start, sl.stop) for sl in slices)
        for slices in (layout.shape, layout.frames, layout.root, layout.coordinates)
    )
    return list(_columns_of(model.forest, len(model.y), spans))


@functools.lru_cache(maxsize=64)
def _columns_of(
    forest: Forest, n_parts: int, spans: tuple[tuple[tuple[int, int], ...], ...]
) -> tuple[tuple[np.ndarray, np.ndarray], ...]:
    """:func:`_part_columns` of the tree ``forest`` of ``n_parts`` parts and the layout's
    ``(start, stop)`` of its shapes', frames', roots' and coordinates' unknowns ``spans``."""
    shape, frames, root, coordinates = (tuple(slice(a, b) for a, b in part) for part in spans)
    path: dict[int, list[int]] = {}
    root_of: dict[int, int] = {}
    for r, part in enumerate(forest.roots):
        path[part], root_of[part] = [], r
    for e in forest.edges:
        path[e.child], root_of[e.child] = path[e.parent] + [e.joint], root_of[e.parent]
    out = []
    for p in range(n_parts):
        x = [np.arange(root[root_of[p]].start, root[root_of[p]].stop)]
        x += [np.arange(coordinates[j].start, coordinates[j].stop) for j in path[p]]
        g = [np.arange(frames[j].start, frames[j].stop) for j in path[p]]
        g.append(np.arange(shape[p].start, shape[p].stop))
        columns = (np.concatenate(x), np.concatenate(g))
        for c in columns:
            c.flags.writeable = False
        out.append(columns)
    return tuple(out)


@dataclass(frozen=True, eq=False)
class _Branch:
    """A joint below a root part and every joint below it (a branch of the tree): the load-case
    unknowns ``x`` (c_x,) of their coordinates, the global ones ``g`` (c_g,) of their frames and
    of the shapes of the parts they carry, those ``parts``, and where the branch's ``g`` sit in
    its tree's (``in_tree``, a slice). No other part's rows touch ``x``, and these parts' rows
    touch no other global unknown: the branch's rows couple to the rest of the tree through the
    root's pose alone."""

    x: np.ndarray
    g: np.ndarray
    parts: frozenset[int]
    in_tree: slice


@dataclass(frozen=True, eq=False)
class _Tree:
    """The global unknowns ``g`` of a root part's tree (its root's shape, then each branch's), the
    branches below it (:class:`_Branch`) and its parts (each part's rows start with its root's
    pose, :func:`_part_columns`)."""

    g: np.ndarray
    branches: tuple[_Branch, ...]
    parts: frozenset[int]


@dataclass(frozen=True, eq=False)
class _Place:
    """Where a part's own blocks (:func:`_part_information`, over its columns :func:`_part_columns`:
    its root's pose first, then its path's coordinates; its path's frames, then its shape) go
    in :class:`_TreeBlocks`: its tree and branch (None: the root part) among the trees, and the
    runs (:func:`_runs`) of its path's coordinates in the branch's ``x``, of its global unknowns
    in the tree's ``g`` and in the branch's."""

    tree: int
    branch: int | None
    x_branch: tuple[tuple[slice, slice], ...]
    g_tree: tuple[tuple[slice, slice], ...]
    g_branch: tuple[tuple[slice, slice], ...]


def _trees(model: _Model, layout: _Layout) -> tuple[tuple[_Tree, ...], tuple[_Place, ...]]:
    """The trees of the forest (:class:`_Tree`, one per root) in the layout's unknowns, and where
    each part's blocks go in them (:class:`_Place`); made once per tree and layout
    (:func:`_trees_of`, kept; the callers only read them)."""
    spans = tuple(
        tuple((sl.start, sl.stop) for sl in slices)
        for slices in (layout.shape, layout.frames, layout.root, layout.coordinates)
    )
    return _trees_of(model.forest, len(model.y), spans)


@functools.lru_cache(maxsize=64)
def _trees_of(
    forest: Forest, n_parts: int, spans: tuple[tuple[tuple[int, int], ...], ...]
) -> tuple[tuple[_Tree, ...], tuple[_Place, ...]]:
    """:func:`_trees` of the tree ``forest`` of ``n_parts`` parts and the layout's ``(start,
    stop)`` of its shapes', frames', roots' and coordinates' unknowns ``spans``."""
    shape, frames, _, coordinates = (tuple(np.arange(a, b) for a, b in part) for part in spans)
    below: dict[int, list[Edge]] = {}
    for e in forest.edges:
        below.setdefault(e.parent, []).append(e)
    trees = []
    for part in forest.roots:
        branches, at = [], len(shape[part])
        for top in below.get(part, []):
            x, g, carried, queue = [], [], set(), [top]
            while queue:
                e = queue.pop(0)
                x.append(coordinates[e.joint])
                g += [frames[e.joint], shape[e.child]]
                carried.add(e.child)
                queue += below.get(e.child, [])
            g_b = np.concatenate(g)
            branches.append(_Branch(np.concatenate(x), g_b, frozenset(carried), slice(at, at + len(g_b))))
            at += len(g_b)
        g_t = np.concatenate([shape[part]] + [b.g for b in branches])
        parts = frozenset({part}.union(*(b.parts for b in branches)))
        trees.append(_Tree(g_t, tuple(branches), parts))
    places = []
    for p, (columns_x, columns_g) in enumerate(_columns_of(forest, n_parts, spans)):
        t = next(i for i, tree in enumerate(trees) if p in tree.parts)
        tree = trees[t]
        b = next((i for i, branch in enumerate(tree.branches) if p in branch.parts), None)
        g_tree = _runs(_positions(columns_g, tree.g))
        if b is None:
            places.append(_Place(t, None, (), g_tree, ()))
            continue
        branch = tree.branches[b]
        x_branch = _runs(_positions(columns_x[6:], branch.x))  # (after its root's pose)
        places.append(_Place(t, b, x_branch, g_tree, _runs(_positions(columns_g, branch.g))))
    for tree in trees:
        for a in (tree.g, *(c for b in tree.branches for c in (b.x, b.g))):
            a.flags.writeable = False
    return tuple(trees), tuple(places)


def _positions(index: np.ndarray, within: np.ndarray) -> np.ndarray:
    """Where each of ``index`` (n,) is in ``within`` (m,) (every one is, once)."""
    at = {int(v): i for i, v in enumerate(within)}
    return np.array([at[int(v)] for v in index], dtype=int)


class _Reduced:
    """The trees' blocks of the normal equations of the parts a group of sigma points does not move
    (:func:`_noise_information`), at the estimate, over L load cases, with every branch that none
    of the moved parts is on already eliminated (:func:`_eliminated_branch`): what
    :meth:`products` completes with the moved parts' own blocks, for ``k`` sigma points at once.

    Per tree: ``rr`` (L, 6, 6) and ``rg`` (L, 6, c_t), the root's pose's rows of ``H_ll`` and
    ``H_lg`` less the eliminated branches' Schur products; per branch a moved part is on, its
    ``(bb, br, bg)`` (L, c_x, c_x), (L, c_x, 6), (L, c_x, c_b): its coordinates' rows of ``H_ll``
    (against themselves and the root's pose) and of ``H_lg`` (its global unknowns); ``fixed``
    (n_g, n_g): the eliminated branches' own products and those of every tree no moved part is in.
    Raises ``numpy.linalg.LinAlgError`` when a block eliminated is not positive definite.
    """

    def __init__(
        self,
        trees: tuple[_Tree, ...],
        places: tuple[_Place, ...],
        at_estimate: Sequence[tuple[np.ndarray, np.ndarray, NormalEquations]],
        moved: frozenset[int],
        L: int,
        n_g: int,
    ) -> None:
        self.trees, self.places, self.moved = trees, places, moved
        self.rr = [np.zeros((L, 6, 6)) for _ in trees]
        self.rg = [np.zeros((L, 6, len(tree.g))) for tree in trees]
        self.branches = {
            (t, b): (np.zeros((L, len(br.x), len(br.x))), np.zeros((L, len(br.x), 6)),
                     np.zeros((L, len(br.x), len(br.g))))
            for t, tree in enumerate(trees) for b, br in enumerate(tree.branches)
        }  # fmt: skip
        for p, (_, _, neq) in enumerate(at_estimate):
            if p not in moved:
                _add_to_trees(self.rr, self.rg, self.branches, places[p], neq.H_ll, neq.H_lg)
        self.fixed = np.zeros((n_g, n_g))
        for t, tree in enumerate(trees):
            for b, branch in enumerate(tree.branches):
                if not branch.parts & moved:
                    bb, br, bg = self.branches.pop((t, b))
                    _eliminated_branch(bb, br, bg, self.rr[t], self.rg[t], branch, self.fixed)
            if not tree.parts & moved:
                _eliminated_root(self.rr[t], self.rg[t], tree, self.fixed)

    def products(self, own: Sequence[tuple[np.ndarray, np.ndarray, InformationBlocks]], k: int) -> np.ndarray:
        """``sum_l H_gl H_ll^-1 H_lg`` (n_g, n_g) over ``k`` copies of the load cases, each with the
        moved parts' own blocks ``own`` (k L load cases, :func:`_part_information`, in the order of
        the moved parts) in place of theirs at the estimate."""
        out = k * self.fixed
        rr = [_stacked_copies(a, k) for a in self.rr]
        rg = [_stacked_copies(a, k) for a in self.rg]
        branches = {
            key: (_stacked_copies(bb, k), _stacked_copies(br, k), _stacked_copies(bg, k))
            for key, (bb, br, bg) in self.branches.items()
        }
        for p, (_, _, (H_ll, H_lg, _)) in zip(sorted(self.moved), own, strict=True):
            _add_to_trees(rr, rg, branches, self.places[p], H_ll, H_lg)
        for (t, b), (bb, br, bg) in branches.items():
            _eliminated_branch(bb, br, bg, rr[t], rg[t], self.trees[t].branches[b], out)
        for t, tree in enumerate(self.trees):
            if tree.parts & self.moved:
                _eliminated_root(rr[t], rg[t], tree, out)
        return out


def _add_to_trees(
    rr: list[np.ndarray],
    rg: list[np.ndarray],
    branches: dict[tuple[int, int], tuple[np.ndarray, np.ndarray, np.ndarray]],
    place: _Place,
    H_ll: np.ndarray,
    H_lg: np.ndarray,
) -> None:
    """A part's own blocks ``H_ll`` (L, c_x, c_x), ``H_lg`` (L, c_x, c_g) (:func:`_part_information`)
    added into the trees' ones (:class:`_Reduced`) at its ``place``, in place (a branch not in
    ``branches``, eliminated, takes none)."""
    t = place.tree
    rr[t] += H_ll[:, :6, :6]
    for to, of in place.g_tree:
        rg[t][:, :, to] += H_lg[:, :6, of]
    if place.branch is None or (t, place.branch) not in branches:
        return
    bb, br, bg = branches[t, place.branch]
    for to, of in place.x_branch:
        rows = slice(of.start + 6, of.stop + 6)
        for to_x, of_x in place.x_branch:
            bb[:, to, to_x] += H_ll[:, rows, of_x.start + 6 : of_x.stop + 6]
        br[:, to] += H_ll[:, rows, :6]
        for to_g, of_g in place.g_branch:
            bg[:, to, to_g] += H_lg[:, rows, of_g]


def _eliminated_branch(
    bb: np.ndarray, br: np.ndarray, bg: np.ndarray, rr: np.ndarray, rg: np.ndarray, branch: _Branch,
    products: np.ndarray,
) -> None:  # fmt: skip
    """A branch's coordinates eliminated: ``Z = C^-1 [br, bg]`` (``C C^T = bb``), their Schur
    products taken from the root's blocks ``rr``, ``rg`` (in place) and the products over the
    branch's global unknowns added into ``products`` (n_g, n_g), summed over the load cases."""
    K = inverse_cholesky(bb)
    Z_r, Z_g = K @ br, K @ bg
    Z_rt = np.swapaxes(Z_r, 1, 2)
    rr -= Z_rt @ Z_r
    rg[:, :, branch.in_tree] -= Z_rt @ Z_g
    products[np.ix_(branch.g, branch.g)] += stacked_product(Z_g, Z_g)


def _eliminated_root(rr: np.ndarray, rg: np.ndarray, tree: _Tree, products: np.ndarray) -> None:
    """A root's pose eliminated once its branches are (:func:`_eliminated_branch`): its products
    ``Y^T Y`` (``Y = C^-1 rg``, ``C C^T = rr``) added into ``products``, summed over the load cases."""
    Y = inverse_cholesky(rr) @ rg
    products[np.ix_(tree.g, tree.g)] += stacked_product(Y, Y)


def _dense_products(
    at_estimate: Sequence[tuple[np.ndarray, np.ndarray, NormalEquations]],
    own: Sequence[tuple[np.ndarray, np.ndarray, InformationBlocks]],
    moved: frozenset[int],
    layout: _Layout,
    k: int,
) -> np.ndarray:
    """:meth:`_Reduced.products` from the whole ``H_ll`` and ``H_lg``
    (:func:`~._solver.eliminated_products`, by LU where some ``H_ll`` is not numerically positive
    definite): where some block of the trees is not."""
    L = len(at_estimate[0][2].H_ll)
    H_ll, H_lg = np.zeros((L, layout.n_x, layout.n_x)), np.zeros((L, layout.n_x, layout.n_g))
    unused = np.zeros((layout.n_g, layout.n_g))
    for p, (x, g, neq) in enumerate(at_estimate):
        if p not in moved:
            _add_information((H_ll, H_lg, unused), x, g, (neq.H_ll, neq.H_lg, neq.H_gg))
    H_ll, H_lg = _stacked_copies(H_ll, k), _stacked_copies(H_lg, k)
    for x, g, part in own:
        _add_information((H_ll, H_lg, unused), x, g, part)
    return eliminated_products(H_ll, H_lg)


def _jacobians(
    model: _Model,
    state: _State,
    layout: _Layout,
    parts: Sequence[int] | None = None,
    residuals: bool = True,
) -> list[tuple[np.ndarray, np.ndarray, np.ndarray | None, np.ndarray, np.ndarray]]:
    """Weighted residuals and their analytic Jacobians, batched over the load cases, part by part.

    Each part's pose perturbation ``(omega, delta_t)`` is carried down the tree: a child ``c = p Y``
    moves by ``(Y_R^T omega_p, delta_p - R_p [Y_t]_x omega_p)`` when ``p`` moves and by
    ``(eta, R_p tau)`` when the joint's motion does (for a child that is S1, the inverse motion's
    ``(-X_R eta, -X_R^T tau - [X_R^T X_t]_x eta)``); a mark ``a`` of part ``p`` then moves by
    ``-R_p [a]_x omega + delta_t``, plus ``R_p N`` along its shape basis ``N``.

    Parameters
    ----------
    parts : sequence of int, optional
        Only these parts' rows (default every part's).
    residuals : bool
        False: the Jacobians alone (``e`` None). The model's weights (L', M_p, 3) may then be of
        fewer load cases than the state's L, a multiple of them: a state of ``L / L'`` copies of
        the model's load cases stacked along them (the sigma points of
        :func:`_noise_information`), each copy weighted by the model's weights.

    Returns
    -------
    list of (x, g, e, A, B), one per part (of ``parts``)
        ``x`` (c_x,), ``g`` (c_g,): the columns its rows depend on (:func:`_part_columns`), among
        the load-case and the global unknowns; ``e`` (L, 3 M_p) its weighted residuals (None
        without ``residuals``); ``A`` (L, 3 M_p, c_x), ``B`` (L, 3 M_p, c_g) their Jacobians
        along those columns (the others are zero).
    """
    w = model.w
    L, P = len(state.R_root), len(state.shapes)
    # per part: d(omega, delta_t) / d(its load-case unknowns), d(...) / d(its path's frames), over its
    # own columns (:func:`_part_columns`, in their order): (L, 6, c_x), (L, 6, c_f)
    D_x: dict[int, np.ndarray] = {}
    D_f: dict[int, np.ndarray] = {}
    R, t = np.zeros((L, P, 3, 3)), np.zeros((L, P, 3))
    for r, part in enumerate(model.forest.roots):
        D_x[part], D_f[part] = np.broadcast_to(np.eye(6), (L, 6, 6)), np.zeros((L, 6, 0))
        R[:, part], t[:, part] = state.R_root[:, r], state.t_root[:, r]
    needed = _carrying(model, parts)
    for e in model.forest.edges:
        j, p, c = e.joint, e.parent, e.child
        if c not in needed:
            continue
        relative = _relative(model, state, j)
        _, _, X_R, X_t = relative
        eta_q, tau_q, eta_f, tau_f = _joint_derivatives(model, state, j, relative)
        Y_R, Y_t = (X_R, X_t) if e.forward else _inverted(X_R, X_t)
        if not e.forward:
            flip = skew(Y_t)  # -[X_R^T X_t]_x
            X_Rt = np.swapaxes(X_R, 1, 2)
            eta_q, tau_q = -X_R @ eta_q, -X_Rt @ tau_q + flip @ eta_q
            eta_f, tau_f = -X_R @ eta_f, -X_Rt @ tau_f + flip @ eta_f
        carry = np.zeros((L, 6, 6))
        carry[:, :3, :3] = np.swapaxes(Y_R, 1, 2)
        carry[:, 3:, :3] = -R[:, p] @ skew(Y_t)
        carry[:, 3:, 3:] = np.eye(3)
        D_x[c] = np.concatenate([carry @ D_x[p], np.concatenate([eta_q, R[:, p] @ tau_q], axis=1)], axis=-1)
        D_f[c] = np.concatenate([carry @ D_f[p], np.concatenate([eta_f, R[:, p] @ tau_f], axis=1)], axis=-1)
        R[:, c] = R[:, p] @ Y_R
        t[:, c] = np.einsum("lij,lj->li", R[:, p], Y_t) + t[:, p]
    out = []
    for p, ((x, g), a, basis) in enumerate(
        zip(_part_columns(model, layout), state.shapes, layout.bases, strict=True)
    ):
        if parts is not None and p not in parts:
            continue
        moves = np.concatenate([D_x[p], D_f[p]], axis=-1)  # (L, 6, c): along x, then the frames of g
        Ra = a @ np.swapaxes(R[:, p], 1, 2)  # (L, M_p, 3)
        J = np.empty(Ra.shape + (moves.shape[-1] + basis.shape[-1],))
        J[..., : moves.shape[-1]] = _moved_marks(R[:, p] @ moves[:, :3], moves[:, 3:], Ra)
        J[..., moves.shape[-1] :] = _turned_basis(R[:, p], basis)
        copies = J.reshape((-1,) + w[p].shape + J.shape[-1:])  # (L / L', L', M_p, 3, c): a view
        copies *= w[p][..., None]
        J = J.reshape(L, -1, J.shape[-1])
        weighted = ((Ra + t[:, p, None] - model.y[p]) * w[p]).reshape(L, -1) if residuals else None
        out.append((x, g, weighted, J[..., : len(x)], J[..., len(x) :]))
    return out


def _carrying(model: _Model, parts: Sequence[int] | None) -> set[int]:
    """The parts whose poses the rows of ``parts`` need (those parts and the parts on their paths
    from their roots); every part when ``parts`` is None."""
    if parts is None:
        return set(range(len(model.y)))
    parent = {e.child: e.parent for e in model.forest.edges}
    needed: set[int] = set()
    for p in parts:
        while p not in needed:
            needed.add(p)
            if p not in parent:
                break
            p = parent[p]
    return needed


def _moved_marks(turn: np.ndarray, shift: np.ndarray, Ra: np.ndarray) -> np.ndarray:
    """How the marks move (L, M, 3, c) along c directions that turn their part by ``turn`` (L, 3, c)
    (world frame) and shift it by ``shift`` (L, 3, c) mm: ``turn x Ra + shift = -[Ra]_x turn +
    shift``, ``Ra`` (L, M, 3) the marks turned by the part's rotation (``-R [a]_x omega = (R omega) x
    (R a)``); one ``(3 M, 3) @ (3, c)`` product per load case."""
    L, M, _ = Ra.shape
    out = (skew(Ra).reshape(L, 3 * M, 3) @ turn).reshape(L, M, 3, -1)
    out *= -1.0
    out += shift[:, None]
    return out


def _turned_basis(R: np.ndarray, basis: np.ndarray) -> np.ndarray:
    """``R[l] @ basis[m]`` (L, M, 3, n) of rotations R (L, 3, 3) and a shape basis (M, 3, n): one
    ``(3, 3) @ (3, M n)`` product per load case."""
    M, _, n = basis.shape
    turned = R @ np.moveaxis(basis, 1, 0).reshape(3, M * n)  # (L, 3, M n)
    return np.moveaxis(turned.reshape(len(R), 3, M, n), 1, 2)


def _normal_equations(model: _Model, state: _State, layout: _Layout) -> NormalEquations:
    """:func:`~._solver.normal_equations` of the whole Jacobian, summed part by part over the columns
    each part's rows depend on (:func:`_jacobians`): without the products of its zeros."""
    return _assembled(_part_equations(model, state, layout), layout, len(state.R_root))


def _part_equations(
    model: _Model, state: _State, layout: _Layout
) -> list[tuple[np.ndarray, np.ndarray, NormalEquations]]:
    """Each part's own normal equations ``(x, g, neq)`` over the columns its rows depend on
    (:func:`_jacobians`)."""
    out = []
    for x, g, e, A, B in _jacobians(model, state, layout):
        assert e is not None
        out.append((x, g, normal_equations(e, A, B)))
    return out


def _part_information(
    model: _Model, state: _State, layout: _Layout, parts: Sequence[int]
) -> list[tuple[np.ndarray, np.ndarray, InformationBlocks]]:
    """``parts``' own information blocks ``(x, g, (H_ll, H_lg, H_gg))`` over the columns their rows
    depend on (:func:`_jacobians` without the residuals, :func:`~._solver.information_blocks`):
    those of :func:`_part_equations`, to the bit, without ``b`` and the cost; ``state`` may be
    copies of the model's load cases stacked along them (:func:`_jacobians`)."""
    return [
        (x, g, information_blocks(A, B)) for x, g, _, A, B in _jacobians(model, state, layout, parts, False)
    ]


def _assembled(
    parts: Sequence[tuple[np.ndarray, np.ndarray, NormalEquations]],
    layout: _Layout,
    L: int,
    base: NormalEquations | None = None,
    in_place: bool = False,
) -> NormalEquations:
    """The normal equations of the parts' own ones (:func:`_part_equations`) added into their
    columns, on top of ``base`` (L load cases; default zeros): into ``base``'s own arrays with
    ``in_place`` (a base made for it, :func:`_tiled_equations`), else into copies."""
    if base is None:
        H_ll, H_lg = np.zeros((L, layout.n_x, layout.n_x)), np.zeros((L, layout.n_x, layout.n_g))
        H_gg, b_l, b_g = np.zeros((layout.n_g, layout.n_g)), np.zeros((L, layout.n_x)), np.zeros(layout.n_g)
        cost = 0.0
    elif in_place:
        H_ll, H_lg, H_gg, b_l, b_g, cost = base.H_ll, base.H_lg, base.H_gg, base.b_l, base.b_g, base.cost
    else:
        H_ll, H_lg, H_gg = base.H_ll.copy(), base.H_lg.copy(), base.H_gg.copy()
        b_l, b_g, cost = base.b_l.copy(), base.b_g.copy(), base.cost
    for x, g, part in parts:
        _add_information((H_ll, H_lg, H_gg), x, g, (part.H_ll, part.H_lg, part.H_gg))
        for to, of in _runs(x):
            b_l[:, to] += part.b_l[:, of]
        b_g[g] += part.b_g
        cost += part.cost
    return NormalEquations(H_ll, H_lg, H_gg, b_l, b_g, cost)


def _add_information(into: InformationBlocks, x: np.ndarray, g: np.ndarray, part: InformationBlocks) -> None:
    """A part's own information blocks ``part`` (over its columns ``x`` (c_x,), ``g`` (c_g,),
    :func:`_part_columns`) added into the whole ``into`` = (H_ll (L, n_x, n_x), H_lg (L, n_x, n_g),
    H_gg (n_g, n_g)), in place: by runs of consecutive columns (:func:`_runs`)."""
    H_ll, H_lg, H_gg = into
    _add_ll(H_ll, x, part[0])
    x_runs, g_runs = _runs(x), _runs(g)
    for to, of in x_runs:
        for to_g, of_g in g_runs:
            H_lg[:, to, to_g] += part[1][:, of, of_g]
    H_gg[np.ix_(g, g)] += part[2]


def _add_ll(H_ll: np.ndarray, x: np.ndarray, part: np.ndarray) -> None:
    """A part's own ``H_ll`` block ``part`` (L, c_x, c_x) added into the whole ``H_ll`` (L, n_x,
    n_x) at its columns ``x`` (c_x,), in place (:func:`_add_information`'s)."""
    x_runs = _runs(x)
    for to, of in x_runs:
        for to_x, of_x in x_runs:
            H_ll[:, to, to_x] += part[:, of, of_x]


def _runs(index: np.ndarray) -> tuple[tuple[slice, slice], ...]:
    """The runs of consecutive values of ``index`` (c,): ``(where they go, where they are in
    index)``, so that a block's columns are added by slices (no copies of fancy indexing); kept
    per index (:func:`_index_runs`: a part's columns are the same at every call)."""
    return _index_runs(tuple(index.tolist()))


@functools.lru_cache(maxsize=1024)
def _index_runs(index: tuple[int, ...]) -> tuple[tuple[slice, slice], ...]:
    """:func:`_runs` of ``index``."""
    runs, a = [], 0
    for b in range(1, len(index) + 1):
        if b == len(index) or index[b] != index[b - 1] + 1:
            runs.append((slice(index[a], index[b - 1] + 1), slice(a, b)))
            a = b
    return tuple(runs)


def _block_equations(model: _Model, state: _State, layout: _Layout):
    """The normal equations of a block of load cases ``sl`` at ``state``, ``equations(sl)``, each
    kept (:func:`~._solver.cached`) within the budget of a :class:`~._solver.BlockCache`."""
    return cached(lambda sl: _normal_equations(model.block(sl), state.block(sl), layout), BlockCache())


class _Equations:
    """At one state: the normal equations of a block of load cases ``sl``, ``equations(sl)``, and
    each part's own ones they are assembled from, ``equations.parts(sl)`` (:func:`_part_equations`),
    each kept within the budget of its own :class:`~._solver.BlockCache` (the parts' within a
    quarter of it: beyond, a block's are evaluated again): what :func:`_noise_information` at the
    same state reads instead of evaluating them again (a profile's points,
    :func:`_profile_verdict`; the estimate's, :func:`_results`).

    ``equations``: the state's normal equations already kept (:func:`_block_equations`, the same
    assembly of the same parts), read instead of assembling them again.
    """

    def __init__(
        self,
        model: _Model,
        state: _State,
        layout: _Layout,
        equations: Callable[[slice], NormalEquations] | None = None,
    ) -> None:
        self.parts = cached(
            lambda sl: _part_equations(model.block(sl), state.block(sl), layout), BlockCache(share=0.25)
        )
        self._equations = equations or cached(
            lambda sl: _assembled(self.parts(sl), layout, len(state.R_root[sl])), BlockCache()
        )

    def __call__(self, sl: slice) -> NormalEquations:
        return self._equations(sl)


def _cost(model: _Model, state: _State, blocks: list[slice]) -> float:
    """``sum e^2`` at ``state``, block by block of load cases (the residuals alone)."""
    cost = 0.0
    for sl in blocks:
        one = model.block(sl)
        for a, y, w in zip(_predict(one, state.block(sl)), one.y, one.w, strict=True):
            e = ((a - y) * w).ravel()
            cost += float(e @ e)
    return cost


# ---------------------------------------------------------------------------------- the solver
def _cost_rounding(model: _Model, cost: float) -> float:
    """A bound on the rounding of the cost (the rule of :func:`~._solver.cost_rounding`)."""
    scale = sum(float(np.sum((np.abs(y) * w) ** 2)) for y, w in zip(model.y, model.w, strict=True))
    return 16.0 * np.finfo(float).eps * np.sqrt(max(cost, 1e-300) * scale) + 1e-300


@dataclass(frozen=True, eq=False)
class _Solution:
    """Where the iterations stopped: the state, the cost there (``sum e^2``), the layout of its
    local coordinates and ``equations(sl)``, the normal equations of the load cases ``sl`` at the
    state (those the last iteration kept, else evaluated)."""

    state: _State
    cost: float
    layout: _Layout
    iterations: int
    converged: bool
    model: _Model
    equations: Callable[[slice], NormalEquations]

    @property
    def normal(self) -> NormalEquations:
        """The normal equations at ``state``, every load case at once (evaluated at each call;
        memory linear in the load cases: the fit itself reads them block by block)."""
        return _normal_equations(self.model, self.state, self.layout)


def _solve(model: _Model, state: _State, max_iterations: int, tolerance: float) -> _Solution:
    """Levenberg-Marquardt from ``state``, the rule of :func:`~._solver.solve`: the damped Schur
    step, in the part frames after each accepted step, accepted when the cost does not rise beyond
    its rounding; converged when the next step would move the estimate by at most ``tolerance`` of
    its standard deviation or an accepted step moves no unknown by more than ``STEP_TOLERANCE`` of
    its scale.

    Block by block of load cases (:func:`~._solver.case_blocks`): the normal equations of a block
    are evaluated, eliminated and summed, and kept only within :data:`~._solver.CACHE_BYTES`; a
    state's sums and its first step in one pass (:func:`~._solver.summed_step`), a step after a
    refused one from its sums (:func:`~._solver.blocked_step`); a trial step is judged by its
    residuals alone."""
    state = _in_part_frames(model, state)
    blocks = case_blocks(len(state.R_root))
    layout = _layout(model, state)
    equations = _block_equations(model, state, layout)
    sums: BlockSums | None = None  # of the state, with its first step (summed_step)
    lam, converged, iterations = 1e-6, False, 0
    n_obs = max(model.n_observations, 1)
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
            if predicted <= tolerance**2 * sums.cost / n_obs:
                converged = True
                break
            g_scale, x_scale = _scales(model, state, layout)
            size = max(float(np.max(np.abs(dg) / g_scale, initial=0.0)), float(np.max(np.abs(dx) / x_scale)))
            trial = _in_part_frames(model, _retract(model, state, layout, dg, dx))
            if _cost(model, trial, blocks) <= sums.cost + _cost_rounding(model, sums.cost):
                state, layout = trial, _layout(model, trial)
                equations = _block_equations(model, state, layout)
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
    return _Solution(state, sums.cost, layout, iterations, converged, model, equations)


# ---------------------------------------------------------------------------------- the noise share
def _noise_information(
    model: _Model,
    state: _State,
    layout: _Layout,
    equations: _Equations | None,
    S: np.ndarray,
    joints: Sequence[int] | None = None,
) -> np.ndarray:
    """The part of the reduced information that the noise of the per-load-case unknowns makes
    (n_g, n_g): :func:`~._solver.noise_information`'s symmetric sigma points of the marginal noise
    of the coordinates the information depends on (every joint's coordinates, and the roots'
    rotations when some mark's weights differ between axes).

    Block by block of load cases (:func:`~._solver.case_blocks`): ``S`` is a sum over the load
    cases of each one's own term, and each sigma point moves every load case by its own step, so
    the mean over the sigma points is the sum over the blocks of each block's mean. Each block's
    parts' own normal equations at ``state`` are ``equations.parts``' (:class:`_Equations` at
    ``state``), or evaluated when it is None, and its ``H_ll`` is put together from them (not
    read from ``equations``: beyond its cache a block's would be evaluated again); its ``2 n``
    sigma points are evaluated :data:`~._solver.SIGMA_POINT_CASES` load cases at a time.

    A part's rows depend on its load-case unknowns only through its root's pose and the
    coordinates of the joints on its path (:func:`_part_columns`). The sigma points are the columns
    of the Cholesky factor of the marginal covariance, lower triangular: column ``i`` moves only
    the coordinates from the ``i``-th on. So each sigma point evaluates again the rows of the parts
    it moves alone, and takes the others' normal equations as they are at the estimate (the root
    part's rows, with equal weights along the axes, are never moved). When every sigma point of a
    block fits in one batch (few load cases), they are evaluated at once, each with the rows of
    every part some sigma point moves (a part a point does not move has the same rows as at the
    estimate): one evaluation instead of one per group.

    Each sigma point's load-case unknowns are eliminated by the blocks of the tree (:class:`_Reduced`:
    each branch's coordinates, then the root's pose), not from the whole ``H_ll`` and ``H_lg``
    (the same products to the rounding, without those of their zeros): the blocks of the parts a
    group does not move are put together once per group, and a branch none of its parts is on is
    eliminated once there. Where a block is not numerically positive definite, the whole ``H_ll``
    and ``H_lg`` are put together and eliminated (:func:`_dense_products`).
    """
    isotropic = all(bool(np.all(w[..., 1:] == w[..., :1])) for w in model.w)
    picked = range(len(layout.coordinates)) if joints is None else joints
    moving = [np.arange(layout.coordinates[j].start, layout.coordinates[j].stop) for j in picked]
    if not isotropic:
        moving += [np.arange(sl.start, sl.start + 3) for sl in layout.root]
    index = np.concatenate(moving) if moving else np.zeros(0, dtype=int)
    n = len(index)
    if n == 0:
        return np.zeros_like(S)
    columns_of = [x for x, _ in _part_columns(model, layout)]
    trees, places = _trees(model, layout)
    total = np.zeros_like(S)
    for sl in case_blocks(len(state.R_root)):
        one, model_one = state.block(sl), model.block(sl)
        L = len(one.R_root)
        at_estimate = _part_equations(model_one, one, layout) if equations is None else equations.parts(sl)
        H_ll = np.zeros((L, layout.n_x, layout.n_x))  # the estimate's, to the bit: as _assembled adds it
        for x, _, neq in at_estimate:
            _add_ll(H_ll, x, neq.H_ll)
        try:
            chol = np.linalg.cholesky(np.linalg.inv(H_ll)[:, index][:, :, index])  # (l, n, n)
        except np.linalg.LinAlgError:
            return np.full_like(S, np.nan)
        steps = np.zeros((2 * n, L, layout.n_x))
        columns = np.sqrt(n) * np.moveaxis(chol, 2, 0)  # (n, l, n)
        steps[:n, :, index] = columns
        steps[n:, :, index] = -columns
        groups = _sigma_groups(columns, index, columns_of)
        if 2 * n * L <= SIGMA_POINT_CASES:  # every sigma point in one batch: its parts, the groups'
            groups = {tuple(sorted({p for parts in groups for p in parts})): list(range(2 * n))}
        for parts, points in groups.items():
            moved = frozenset(parts)
            H_gg = np.zeros((layout.n_g, layout.n_g))  # of the parts not moved
            for p, (_, g, neq) in enumerate(at_estimate):
                if p not in moved:
                    H_gg[np.ix_(g, g)] += neq.H_gg
            reduced: _Reduced | None
            try:
                reduced = _Reduced(trees, places, at_estimate, moved, L, layout.n_g)
            except np.linalg.LinAlgError:
                reduced = None
            per_batch = max(1, SIGMA_POINT_CASES // L)
            for first in range(0, len(points), per_batch):
                batch = steps[points[first : first + per_batch]]
                k = len(batch)
                at_points = _retract(
                    model_one, one.tiled(k), layout, np.zeros(layout.n_g), batch.reshape(-1, layout.n_x)
                )
                own = _part_information(model_one, at_points, layout, parts)
                information = k * H_gg
                for _, g, (_, _, own_gg) in own:
                    information[np.ix_(g, g)] += own_gg
                products = None
                if reduced is not None:
                    try:
                        products = reduced.products(own, k)
                    except np.linalg.LinAlgError:  # a block not positive definite: the dense way
                        pass
                if products is None:
                    products = _dense_products(at_estimate, own, moved, layout, k)
                total += information - products
    return 0.5 * (total + total.T) / (2 * n) - S


def _sigma_groups(
    columns: np.ndarray, index: np.ndarray, columns_of: Sequence[np.ndarray]
) -> dict[tuple[int, ...], list[int]]:
    """The sigma points (``i`` and ``n + i`` for column ``i`` of ``columns`` (n, l, n)) grouped by
    the parts whose rows they move: a part's when the column moves one of its load-case unknowns
    ``columns_of[p]`` (the coordinates ``index`` (n,) are where the columns' rows go)."""
    n = len(index)
    moving = np.any(columns != 0.0, axis=1)  # (n, n): the coordinates each column moves
    owned = np.stack([np.isin(index, x) for x in columns_of])  # (P, n): those each part's rows see
    touched = (moving[:, None, :] & owned[None]).any(axis=-1)  # (n, P)
    groups: dict[tuple[int, ...], list[int]] = {}
    for i in range(n):
        groups.setdefault(tuple(int(p) for p in np.flatnonzero(touched[i])), []).extend([i, n + i])
    return groups


def _stacked_copies(a: np.ndarray, k: int) -> np.ndarray:
    """``k`` copies of ``a`` (L, ...) stacked along its first axis (k L, ...): ``np.tile``'s, into
    one new array."""
    out = np.empty((k,) + a.shape)
    out[...] = a
    return out.reshape((k * len(a),) + a.shape[1:])


def _joint_globals(model: _Model, layout: _Layout, j: int) -> np.ndarray:
    """The global unknowns of joint ``j``: its two parts' shapes and its frames."""
    i1, i2 = model.pairs[j]
    slices = (layout.shape[i1], layout.shape[i2], layout.frames[j])
    return np.concatenate([np.arange(sl.start, sl.stop) for sl in slices])


def _joint_share(S: np.ndarray, excess: np.ndarray, index: np.ndarray) -> float:
    """Joint ``index``'s noise share: 1 less the smallest generalised eigenvalue of its marginal
    information less the excess against its marginal information.

    The marginal information of the joint's global unknowns ``I`` (the others ``O`` free) is the
    inverse of their block of the inverse, the Schur complement ``M(A) = A_II - A_IO A_OO^-1 A_OI``,
    of ``A = S`` and of ``A = S - excess``. The share is the largest generalised eigenvalue of
    ``M(S) - M(S - excess)`` against ``M(S)`` (:func:`~._estimate._noise_share`), the difference
    written ``excess_II - (S_IO S_OO^-1 S_OI - C_IO C_OO^-1 C_OI)`` (``C = S - excess``): for a
    mechanism of one joint (``O`` empty) it is ``_noise_share(S, excess)``, the pairwise share.
    Another joint's excess changes this joint's share only through what they share. NaN when ``S``
    or ``S_OO - excess_OO`` is singular.

    Parameters
    ----------
    S, excess : ndarray, shape (n_g, n_g)
        The mechanism's reduced information and its noise-made excess.
    index : ndarray of int, shape (n_j,)
        The joint's global unknowns (:func:`_joint_globals`).
    """
    outside = np.ones(len(S), dtype=bool)
    outside[index] = False
    rest = np.flatnonzero(outside)  # np.setdiff1d's, without its np.unique's import of numpy.ma (15 ms)
    I, O = np.ix_(index, index), np.ix_(index, rest)
    difference = excess[I]
    information = S[I]
    if len(rest):
        corrected = S - excess
        try:
            through_S = S[O] @ np.linalg.solve(S[np.ix_(rest, rest)], S[O].T)
            through_C = corrected[O] @ np.linalg.solve(corrected[np.ix_(rest, rest)], corrected[O].T)
        except np.linalg.LinAlgError:
            return float("nan")
        information = information - through_S
        difference = difference - (through_S - through_C)
    return _noise_share(0.5 * (information + information.T), 0.5 * (difference + difference.T))


def _verdicts(
    model: _Model,
    layout: _Layout,
    S: np.ndarray,
    excess: np.ndarray,
    indices: Sequence[np.ndarray],
    max_share: float,
    profiles: Sequence[Verdict | None] | None = None,
    with_shares: bool = True,
    memo: dict | None = None,
) -> tuple[list[bool], list[float]]:
    """Which joints are not determined (``condemned``), and each joint's noise share (none
    without ``with_shares``: the screen of :func:`_profile_verdicts` reads ``condemned`` alone).

    With ``profiles`` (``verdict="profile"``, the default) the profile decides whether a joint is
    determined (:func:`_profile_verdicts`, in :func:`_results`), and ``condemned`` says only whose
    own excess is left in: the joints whose profile does not close, and more, the worst first,
    while ``S`` less the excess kept is not regular (as below; the share's threshold is not
    applied). A joint the profile determines whose excess is left in has the covariance of ``S``
    along its own unknowns, as ``fit_joint`` has where ``S - excess`` is not positive definite.
    Without (``verdict="share"``):

    A joint's marginal share (:func:`_joint_share`) means something only where the rest of the
    corrected information is positive definite: one joint whose excess exceeds its information
    (the rack's ball, seen across the rack only through the noise of the rod's spin) makes every
    other joint's share through it meaningless. So, in turns: while ``S`` less the excess kept
    (:func:`_kept_excess`, the condemned joints' own excess left in) is not regular, the joint with
    the largest share of its own block (its unknowns alone, the others held; always defined) is
    condemned; else the joint with the largest marginal share is, if it exceeds ``max_share`` (or
    is NaN), and the others' shares are taken again without its excess: one joint at a time, the
    worst first, since a nearly singular ``S - E`` along one joint's unknowns lowers the marginal
    information of every joint coupled to them. A determined joint's share is from the excess
    kept (the last turn's marginal share, where the turns ended on it); a condemned joint's from
    the excess with its own put back (the others condemned left out).

    Parameters
    ----------
    S, excess : ndarray, shape (n_g, n_g)
    indices : sequence of ndarray of int
        Each joint's global unknowns (:func:`_joint_globals`).
    max_share : float
    profiles : sequence of Verdict or None, optional
        Each joint's profile verdict (None: judged by the share).
    with_shares : bool
        False: the shares are not taken (an empty list).
    memo : dict, optional
        What earlier calls at the same ``S``, ``excess`` and ``indices`` took, read instead of
        taking it again (:func:`_kept_inverse`, :func:`_kept_share`: the screen of
        :func:`_profile_verdicts` and the verdicts of :func:`_results` take the same first turn).

    Returns
    -------
    condemned : list of bool
    shares : list of float
    """
    n = len(indices)
    condemned = [False] * n
    if profiles is not None:
        condemned = [p is not None and not p.determined for p in profiles]
        max_share = np.inf
    memo = {} if memo is None else memo
    marginal: dict[int, float] = {}  # the last turn's shares, while they are of ``condemned``
    while not all(condemned):
        kept = _kept_excess(model, layout, excess, condemned)
        if not _kept_inverse(S, kept, condemned, memo)[0]:
            blocks = {
                j: _noise_share(S[np.ix_(index, index)], kept[np.ix_(index, index)])
                for j, index in enumerate(indices)
                if not condemned[j]
            }
            worst = max(blocks, key=lambda j: -np.inf if np.isnan(blocks[j]) else blocks[j])
            condemned[worst] = True
            continue
        marginal = {
            j: _kept_share(S, kept, indices, j, condemned, memo) for j in range(n) if not condemned[j]
        }
        worst = max(marginal, key=lambda j: np.inf if np.isnan(marginal[j]) else marginal[j])
        if marginal[worst] <= max_share:
            break
        condemned[worst] = True
        marginal = {}
    if not with_shares:
        return condemned, []
    shares = []
    for j in range(n):
        if j in marginal:  # (its excess kept that of the turn's: the others condemned left out)
            shares.append(marginal[j])
            continue
        others = [c and k != j for k, c in enumerate(condemned)]
        shares.append(_kept_share(S, _kept_excess(model, layout, excess, others), indices, j, others, memo))
    return condemned, shares


def _kept_inverse(
    S: np.ndarray, kept: np.ndarray, condemned: Sequence[bool], memo: dict
) -> tuple[bool, np.ndarray]:
    """:func:`~._estimate._inverse` of ``S`` less ``kept`` (:func:`_kept_excess` of ``condemned``),
    symmetrised, kept in ``memo`` (:func:`_verdicts`)."""
    key = ("inverse", tuple(condemned))
    if key not in memo:
        memo[key] = _inverse(0.5 * ((S - kept) + (S - kept).T))
    return memo[key]


def _kept_share(
    S: np.ndarray,
    kept: np.ndarray,
    indices: Sequence[np.ndarray],
    j: int,
    condemned: Sequence[bool],
    memo: dict,
) -> float:
    """Joint ``j``'s :func:`_joint_share` with the excess ``kept`` (:func:`_kept_excess` of
    ``condemned``), kept in ``memo`` (:func:`_verdicts`)."""
    key = ("share", tuple(condemned), j)
    if key not in memo:
        memo[key] = _joint_share(S, kept, indices[j])
    return memo[key]


def _kept_excess(model: _Model, layout: _Layout, excess: np.ndarray, condemned: Sequence[bool]) -> np.ndarray:
    """The excess the covariances take out: ``excess`` less that of the joints ``condemned`` (not
    determined), its rows and columns of their own global unknowns zeroed (their frames, and the
    shapes of parts no other joint carries), so that one joint's excess larger than its information
    does not condemn its neighbours: theirs is from the information with that joint's excess
    left in (``validation/noise_excess.py --together`` measures it)."""
    if not any(condemned):
        return excess
    carried = {p for j, pair in enumerate(model.pairs) if not condemned[j] for p in pair}
    own = [
        np.arange(layout.frames[j].start, layout.frames[j].stop)
        for j in range(len(model.pairs))
        if condemned[j]
    ]
    own += [
        np.arange(layout.shape[p].start, layout.shape[p].stop)
        for j, pair in enumerate(model.pairs)
        if condemned[j]
        for p in pair
        if p not in carried
    ]
    index = np.concatenate(own)
    kept = excess.copy()
    kept[index, :] = 0.0
    kept[:, index] = 0.0
    return kept


# ---------------------------------------------------------------------------------- the profile
def _profile_verdicts(
    model: _Model,
    state: _State,
    layout: _Layout,
    S: np.ndarray,
    excess: np.ndarray,
    indices: Sequence[np.ndarray],
    moved: _Moved,
    nears: Sequence[np.ndarray],
    ref: int,
    scale: float,
    equations: _Equations | None = None,
    memo: dict | None = None,
) -> list[Verdict]:
    """Each joint's verdict along its weakest axis, from the mechanism's likelihood
    (``verdict="profile"``: :func:`~._verdict.profile_verdict`'s, every other unknown of the
    mechanism re-optimised along the profile).

    The screen is :func:`_verdicts`' with :data:`~._verdict.PROFILE_FLOOR` as its threshold: in
    turns, the joint with the largest share above it (or that leaves ``S`` less the excess kept
    singular) is profiled (:func:`_profile_verdict`), and its own excess (:func:`_kept_excess`)
    left out of the others' shares; the others are judged on their curvature, ``S`` less the
    excess of the joints not profiled, its inverse regular (:func:`_curvature_verdict`). A
    profiled joint's excess along its path (the calibration of its rise,
    :func:`~._verdict.calibrated_rise`) leaves in the own excess of the other profiled joints
    (one weakly seen joint's excess, larger than its information, must not condemn another's).

    Parameters
    ----------
    S, excess : ndarray, shape (n_g, n_g)
        The mechanism's reduced information at the estimate and its noise-made excess (at the
        noise used).
    indices : sequence of ndarray of int
        Each joint's global unknowns (:func:`_joint_globals`).
    moved : _Moved
        The reference load case's states moved along every unknown (:func:`_moved_states`).
    nears : sequence of ndarray (3,), mm
        Each joint's point an axis is reported nearest.
    ref : int
        The reference load case's index among the kept ones.
    scale : float
        The noise's variance over the given one's.
    equations : _Equations, optional
        At ``state`` (its normal equations and its parts' own), when already made.
    memo : dict, optional
        As :func:`_verdicts` takes it.
    """
    profiled = _verdicts(model, layout, S, excess, indices, PROFILE_FLOOR, with_shares=False, memo=memo)[0]
    curvature = S - _kept_excess(model, layout, excess, profiled)
    inverses = (_positive_inverse(S), _positive_inverse(curvature))  # the same for every joint
    out = []
    for j in range(len(model.pairs)):
        name, G = _weak_gradient(model, moved, j, nears[j], layout.n_g)
        if not profiled[j]:
            out.append(_curvature_verdict(S, curvature, G, name, scale, inverses))
            continue
        out.append(_profile_verdict(model, state, layout, S, G, name, j, ref, nears[j], scale, equations))
    return out


def _weak_gradient(
    model: _Model, moved: _Moved, j: int, near: np.ndarray, n_g: int, columns: slice | None = None
) -> tuple[str, np.ndarray]:
    """The name of joint ``j``'s vector whose weakest axis is profiled (``location``, or ``axis``
    for a type without one) and its gradient (3, n_g) with respect to the global unknowns, S1's
    pose in the reference load case held: the pairwise profile's functional
    (:func:`~._verdict.profile_verdict`, where that pose is a load case's own unknown), whatever
    the tree's root (S1's pose follows from the root's through the joints on its path, their
    frames among the global unknowns). ``columns``: the global unknowns ``moved`` is moved along
    (:func:`_moved_states` ``only``; default the first ``n_g``), the gradient zero along the others."""
    motion, states = model.motions[j], moved.states
    J1, o1, _, _ = states.frames[j]
    i1 = model.pairs[j][0]
    R_M, t_M = canonical_motion(motion, states.Q[j], states.s[j])
    R1, t1 = (np.broadcast_to(v[:1, i1], v[:, i1].shape) for v in (moved.R, moved.t))
    report_v = report_vectors(motion, J1, o1, R_M, t_M, R1, t1, near)
    name = "location" if "location" in report_v else "axis"
    G = _report_gradient(report_v, moved.steps, name)
    if columns is None:
        return name, G[:, :n_g]
    out = np.zeros((3, n_g))
    out[:, columns] = G
    return name, out


def _curvature_verdict(
    S: np.ndarray,
    corrected: np.ndarray,
    G: np.ndarray,
    name: str,
    scale: float,
    inverses: tuple[np.ndarray | None, np.ndarray | None],
) -> Verdict:
    """A joint under the profile's screen, judged on its curvature: determined when ``corrected``
    (``S`` less the excess kept) is positive definite, its sigma along the weakest axis of
    ``inv(S)`` the curvature's (:func:`~._verdict.profile_verdict` below the floor).
    ``inverses``: :func:`~._verdict._positive_inverse` of ``S`` and of ``corrected`` (taken once
    for every joint of the mechanism)."""
    plain, inverse = inverses
    nan = np.full_like(S, np.nan)
    if plain is None:
        return Verdict(False, float("nan"), np.full(3, np.nan), name, nan)
    u, a, _, _ = weak_direction(plain, G)
    if inverse is None:
        return Verdict(False, float("nan"), u, name, nan)
    return Verdict(True, float(np.sqrt(scale * (a @ inverse @ a))), u, name, 0.5 * (corrected + corrected.T))


def _profile_verdict(
    model: _Model,
    state: _State,
    layout: _Layout,
    S: np.ndarray,
    G: np.ndarray,
    name: str,
    j: int,
    ref: int,
    near: np.ndarray,
    scale: float,
    equations: _Equations | None = None,
    max_iterations: int = 30,
) -> Verdict:
    """Joint ``j``'s profile verdict on the mechanism's likelihood: :func:`~._verdict.profile_verdict`
    with every other unknown of the mechanism (the other joints' frames and coordinates, every
    shape and every root's pose) re-optimised at each offset along the weakest axis ``u`` of its
    vector ``name`` under ``inv(S)`` (:func:`~._verdict.walk`: the blocked, constrained
    Levenberg-Marquardt of :func:`~._solver.blocked_step`, in the chart of the estimate), the
    rise calibrated by the noise-made excess of the information along ``u`` on the way
    (:func:`~._verdict.calibrated_rise`, from :func:`_weak_information`), its sigma the half-width
    of the two ends' mean precision over 1.96 (:func:`~._verdict.profile_half_width`).

    The excess there is the one the noise of the joint's own coordinates makes
    (:func:`_noise_information` of joint ``j``), as in its pairwise model, whose load cases'
    unknowns are S1's pose and the joint's coordinates: the other joints' coordinates are seen
    through their own marks, and their sigma points would cost most of the profile. Where the
    joint shares no part with the others, its verdict is the pairwise one.

    Parameters
    ----------
    S : ndarray, shape (n_g, n_g)
        The mechanism's reduced information at the estimate.
    G : ndarray, shape (3, n_g)
        The vector's gradient with respect to the global unknowns (:func:`_weak_gradient`).
    equations : _Equations, optional
        At ``state``, when already made.
    """
    nan = np.full_like(S, np.nan)
    plain = _positive_inverse(S)
    if plain is None:
        return Verdict(False, float("nan"), np.full(3, np.nan), name, nan)
    u, a, step, sigma_plain = weak_direction(plain, G)
    blocks = case_blocks(len(state.R_root))

    def point(walked: tuple) -> tuple[float, tuple[float, float]]:
        at, at_equations, sums, _ = walked
        assert isinstance(at_equations, _Equations)
        S_at = blocked_information(at_equations, blocks)
        information = _weak_information(model, at, layout, S_at, ref, near, j, u, name, scale, at_equations)
        return sums.cost, information

    points = start_once(point)

    def side(offsets: np.ndarray) -> Iterator[tuple[float, tuple[float, float]]]:
        return points(
            walk(
                state,
                lambda at: _Equations(model, at, layout),
                lambda at, dg, dx: _retract(model, at, layout, dg, dx),
                blocks,
                a,
                step,
                offsets,
                max_iterations,
            )
        )

    interval = profile_half_width(side, sigma_plain, scale)
    if not interval.closed:
        return Verdict(False, float("nan"), u, name, nan, profiled=True, growth=interval.growth)
    sigma = interval.half_width / _Z_95
    corrected = _positive_inverse(S - scale * _noise_information(model, state, layout, equations, S, [j]))
    information = set_variance(plain if corrected is None else corrected, a, sigma, scale)
    return Verdict(True, float(sigma), u, name, information, profiled=True, growth=interval.growth)


def _weak_information(
    model: _Model,
    state: _State,
    layout: _Layout,
    S: np.ndarray,
    ref: int,
    near: np.ndarray,
    j: int,
    u: np.ndarray,
    name: str,
    scale: float,
    equations: _Equations | None = None,
) -> tuple[float, float]:
    """The information (1/mm^2 in the given noise's units) about joint ``j``'s vector ``name``
    along ``u`` at ``state``, every other unknown of the mechanism free, from ``S`` (its reduced
    information there, in the chart ``layout``) less the excess the noise of the joint's own
    coordinates makes (:func:`_profile_verdict`) and from ``S`` (0 where the matrix is not
    positive definite):
    :func:`~._verdict._weak_information`'s. The information about one reported quantity, every
    other unknown free, does not depend on the chart: the profile's (the estimate's shape bases,
    no re-expression in the part frames) serves. ``equations``: at ``state``, when already made
    (the profile's walk's).

    The vector's gradient is :func:`_weak_gradient`'s with the reference load case's state moved
    along joint ``j``'s frames alone (:func:`_moved_states` ``only``): S1's pose held, the vector
    moves with no other global unknown (its differences along them are zeros)."""
    excess = scale * _noise_information(model, state, layout, equations, S, [j])
    frames = layout.frames[j]
    moved = _moved_states(model, state, layout, state.case(ref), global_only=True, only=frames)
    a = _weak_gradient(model, moved, j, near, layout.n_g, frames)[1].T @ u
    out = []
    for M in (S - excess, S):
        C = _positive_inverse(M)
        out.append(0.0 if C is None else 1.0 / max(float(a @ C @ a), 1e-300))
    return out[0], out[1]


# ---------------------------------------------------------------------------------- results
@dataclass(frozen=True, eq=False)
class MechanismLikelihood:
    """The maximum-likelihood estimate of a mechanism's ideal joints solved together.

    Attributes
    ----------
    joints : dict of str to JointLikelihood
        Each joint, with the fields :func:`~._estimate.fit_joint` gives (its covariances from the
        mechanism's information). ``cost``, ``dof``, ``noise_factor``, ``noise_mm``,
        ``model_test``, ``iterations`` and ``converged`` are the mechanism's (one likelihood);
        ``noise_share`` is the joint's own (:func:`_joint_share`: of the marginal information of
        its parts' shapes and its frames, the other unknowns free); ``determined`` the joint's own
        (by default the mechanism's profile along its weakest axis, ``profile`` that verdict:
        :func:`_profile_verdicts`; with ``verdict="pairwise"`` its pairwise fit's,
        :func:`_pairwise_profiles`; with ``verdict="share"`` its share at most
        ``max_noise_share``); ``start`` the pairwise estimate it started from.
    parts : tuple of str
    shapes : tuple of ndarray, shapes (M, 3), mm
        Each part's marks in its part frame (NaN for a mark used in no load case).
    R_world_part : ndarray, shape (L, P, 3, 3)
    t_world_part : ndarray, shape (L, P, 3), mm
        Each part's part frame in each load case's world frame (NaN where a load case was left out).
    cases : ndarray of bool, shape (L,)
        The load cases in the likelihood: those where every part has a pose.
    root : str
        The tree's root (of its first connected group).
    cost : float
    dof : int
        Used coordinates minus free unknowns (the gauge removed).
    noise_factor : float
        ``sqrt(cost / dof)``.
    model_test : ModelTest
        The mechanism against the free rigid fits of all its parts.
    iterations : int
    converged : bool
    """

    joints: dict[str, JointLikelihood]
    parts: tuple[str, ...]
    shapes: tuple[np.ndarray, ...]
    R_world_part: np.ndarray
    t_world_part: np.ndarray
    cases: np.ndarray
    root: str
    cost: float
    dof: int
    noise_factor: float
    model_test: ModelTest
    iterations: int
    converged: bool


# ---------------------------------------------------------------------------------- inputs
def _check_input(
    points: np.ndarray, used: np.ndarray | None, sigma_mm: float | np.ndarray, parts: tuple[str, ...]
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Marks (L, P, M, 3), the used mask (L, P, M) (finite marks only), sigma (L, P, M, 3)."""
    points = np.asarray(points, dtype=float)
    if points.ndim != 4 or points.shape[1] != len(parts) or points.shape[3] != 3:
        raise MeasurementError(
            f"the marks of the parts {', '.join(map(repr, parts))} must have shape (load cases, "
            f"{len(parts)}, marks, 3) (a part with fewer marks padded with NaN), got {points.shape}"
        )
    finite = np.isfinite(points).all(axis=-1)
    if used is None:
        used = finite
    else:
        used = np.asarray(used, dtype=bool)
        if used.shape != points.shape[:3]:
            raise MeasurementError(
                f"used must have shape {points.shape[:3]} (load cases, parts, marks), got {used.shape}"
            )
        used = used & finite
    try:
        sigma = np.broadcast_to(np.asarray(sigma_mm, dtype=float), points.shape)
    except ValueError:
        raise MeasurementError(
            f"sigma_mm of shape {np.shape(sigma_mm)} does not broadcast to the marks' {points.shape} "
            "(load cases, parts, marks, 3): give a scalar, one per axis (3,), or per mark (L, P, M, 1)"
        ) from None
    bad = used & ~((sigma > 0) & np.isfinite(sigma)).all(axis=-1)
    if bad.any():
        l, p, m = np.argwhere(bad)[0]
        raise MeasurementError(
            f"sigma_mm of mark {m} of part {parts[p]!r} in load case {l} is {sigma[l, p, m].tolist()}: "
            "each used coordinate needs a positive, finite 1-sigma noise (mm)"
        )
    return points, used, sigma


def _pairs(joints: Sequence[IdealJoint], parts: tuple[str, ...]) -> tuple[tuple[int, int], ...]:
    names = [j.name for j in joints]
    if len(set(names)) != len(names):
        raise MechanismError(f"the ideal joints' names must be unique, got {names}")
    pairs = []
    for joint in joints:
        _motion_of(joint.kind)
        missing = [p for p in joint.parts if p not in parts]
        if missing or len(joint.parts) != 2 or joint.parts[0] == joint.parts[1]:
            raise MechanismError(
                f"joint {joint.name!r} joins {tuple(joint.parts)}: it needs two different parts among "
                f"the parts measured ({', '.join(parts)})"
            )
        pairs.append((parts.index(joint.parts[0]), parts.index(joint.parts[1])))
    return tuple(pairs)


def _pair_poses(poses: PoseFit, i1: int, i2: int) -> PoseFit:
    pick = [i1, i2]
    return PoseFit(
        poses.R_world_part[:, pick],
        poses.t_world_part[:, pick],
        poses.residuals[:, pick],
        poses.n_marks[:, pick],
        poses.fitted[:, pick],
    )


def _part_starts(
    pairs: tuple[tuple[int, int], ...],
    fits: list[JointLikelihood | JointStart],
    P: int,
    cases: np.ndarray,
) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """Each part's shape (M, 3) in its part frame and its poses (Lk, 3, 3), (Lk, 3) over the kept
    load cases, from the first pairwise fit that carries it. ``fits`` is emptied: each fit's
    per-load-case poses (L, ...) are released once read, where no one else holds them (the fits
    :func:`fit_mechanism` was handed, ``identify``'s)."""
    out: list[tuple[np.ndarray, np.ndarray, np.ndarray] | None] = [None] * P
    handed, fits[:] = list(fits), []
    for i1, i2 in pairs:
        fit = handed.pop(0)
        R1, t1 = fit.R_world_1[cases], fit.t_world_1[cases]
        R2 = R1 @ fit.R_1_2[cases]
        t2 = np.einsum("lij,lj->li", R1, fit.t_1_2[cases]) + t1
        for p, shape, R, t in ((i1, fit.shapes[0], R1, t1), (i2, fit.shapes[1], R2, t2)):
            if out[p] is None:
                out[p] = (shape, R, t)
    assert all(o is not None for o in out)
    return out  # type: ignore[return-value]


def _start_state(
    model: _Model,
    starts: list[tuple[np.ndarray, np.ndarray, np.ndarray]],
    active: np.ndarray,
    params: Sequence[Params],
    ref: int,
) -> _State:
    """The start: each part's marks and poses in the world frame of the reference load case (its
    frame there), each joint's frames and coordinates from its pairwise ``params`` and the relative
    motions of those poses (:func:`~._estimate.initial_state`); then in the part frames."""
    marks, R, t = [], [], []
    for (shape, R_p, t_p), act in zip(starts, active, strict=True):
        R_ref, t_ref = R_p[ref], t_p[ref]
        marks.append(shape[act] @ R_ref.T + t_ref)
        R_rel = R_p @ R_ref.T
        R.append(R_rel)
        t.append(t_p - np.einsum("lij,j->li", R_rel, t_ref))
    frames, Qs, ss = [], [], []
    for (i1, i2), motion, joint in zip(model.pairs, model.motions, params, strict=True):
        R_1_2, t_1_2 = relative_motion(R[i1], t[i1], R[i2], t[i2])
        one = initial_state(motion, (marks[i1], marks[i2]), R[i1], t[i1], R_1_2, t_1_2, joint, ref)
        frames.append((one.J1, one.o1, one.J2, one.o2))
        Qs.append(one.Q)
        ss.append(one.s)
    roots = list(model.forest.roots)
    state = _State(
        tuple(marks),
        tuple(frames),
        tuple(Qs),
        tuple(ss),
        np.stack([R[p] for p in roots], axis=1),
        np.stack([t[p] for p in roots], axis=1),
    )
    return _in_part_frames(model, state)


# ---------------------------------------------------------------------------------- the estimate
def fit_mechanism(
    points: np.ndarray,
    used: np.ndarray | None = None,
    *,
    parts: Sequence[str],
    joints: Sequence[IdealJoint],
    sigma_mm: float | np.ndarray,
    reference: int = 0,
    start: Mapping[str, JointLikelihood | JointStart] | None = None,
    root: str | None = None,
    noise: str = "given",
    near: Mapping[str, np.ndarray] | None = None,
    max_iterations: int = 100,
    tolerance: float = CONVERGENCE,
    covariances: bool = True,
    noise_correction: bool = True,
    max_noise_share: float = NOISE_SHARE,
    verdict: str = "profile",
) -> MechanismLikelihood:
    """The maximum-likelihood estimate of a mechanism's ideal joints, solved together.

    Minimises, over every part's shape, every joint's frames, and per load case the root's pose
    and every joint's coordinates (the other parts' poses down the tree of the joints)::

        sum_{l, p, m used} | (y[l, p, m] - predicted[l, p, m]) / sigma[l, p, m] |^2

    starting from the pairwise estimates (:func:`~._estimate.fit_joint`); see the module
    docstring. A load case is kept when every part has a pose there (at least 3 usable,
    non-collinear marks).

    Parameters
    ----------
    points : array_like, shape (L, P, M, 3), mm
        Marks of every part in the world frame of each load case; NaN where not measured (a part
        with fewer marks padded with NaN).
    used : array_like of bool, shape (L, P, M), optional
        The marks that take part; default the finite ones.
    parts : sequence of str, length P
    joints : sequence of IdealJoint
        The ideal joints; they must form a tree (or several: a forest).
    sigma_mm : float or array_like, broadcastable to (L, P, M, 3), mm
        1-sigma noise of each coordinate.
    reference : int
        The reference load case: names the reporting frame (and the pairwise fits' start).
    start : mapping of str to JointLikelihood or JointStart, optional
        Each joint's pairwise fit (``fit_joint`` of its two parts over the same load cases and
        marks), or its estimate alone (``solve_joint(...).start``: the same start); default: fitted
        here, from the closed form.
    root : str, optional
        The root part; default the part carrying most joints (the estimate does not depend on it).
    noise : {"given", "estimated"}
        As for ``fit_joint``.
    near : mapping of str to ndarray (3,), mm, optional
        Per joint, the point an axis is reported nearest (reporting frame); default the centroid of
        the joint's two parts' estimated marks in the reference load case.
    max_iterations, tolerance
        As for ``fit_joint``.
    covariances : bool
        False: skip the covariances.
    noise_correction : bool
        True: the covariances invert the mechanism's information at the estimate less its
        noise-made excess (``S - E``, as :func:`~._estimate.fit_joint`'s), each joint judged by
        ``verdict``; a joint not determined has NaN covariances and its own excess is left
        uncorrected for the others (:func:`_kept_excess`). False: the information at the estimate
        as it is, for comparison.
    max_noise_share : float
        With ``noise_correction`` and ``verdict="share"``: the largest noise share of a determined
        joint (default :data:`~._estimate.NOISE_SHARE`; ``inf``: every joint judged on ``S - E``
        alone).
    verdict : {"profile", "share", "pairwise"}
        With ``noise_correction``: each joint judged by the profile of the mechanism's likelihood
        along its location's weakest axis (the default: ``fit_joint(verdict="profile")``'s verdict
        with every other unknown of the mechanism re-optimised along the profile,
        :func:`_profile_verdicts`; a determined joint's variance along that axis is the
        profile's, :func:`_profiled_covariance`), by its own noise share (``"share"``:
        :func:`_joint_share`, not determined above ``max_noise_share``), or by the profile of its
        two parts' likelihood alone (``"pairwise"``, the default before, for a comparison:
        :func:`_pairwise_profiles`; the start fits' own when they have one).

    Returns
    -------
    MechanismLikelihood

    Raises
    ------
    MechanismError
        A loop of ideal joints, a joint on parts not measured, names not unique.
    MeasurementError, IdentificationError
        Marks of the wrong shape, a part without a pose in the reference load case, fewer than 3
        load cases where every part has a pose.
    """
    parts = tuple(parts)
    joints = tuple(joints)
    if noise not in _NOISE_CHOICES:
        raise IdentificationError(f"noise must be one of {', '.join(_NOISE_CHOICES)}, got {noise!r}")
    if verdict not in _VERDICTS:
        raise IdentificationError(f"verdict must be one of {', '.join(_VERDICTS)}, got {verdict!r}")
    points, used, sigma = _check_input(points, used, sigma_mm, parts)
    pairs = _pairs(joints, parts)
    if root is not None and root not in parts:
        raise MechanismError(f"the root {root!r} is not one of the parts ({', '.join(parts)})")
    forest = spanning_forest(
        len(parts), pairs, [j.name for j in joints], None if root is None else parts.index(root)
    )
    L, P, M, _ = points.shape
    if not 0 <= reference < L:
        raise IdentificationError(f"reference load case {reference} is not one of the {L} load cases")
    local = np.where(used[reference][..., None], points[reference], np.nan)
    poses = fit_poses(local[None], points, used)
    for p in range(P):
        if not poses.fitted[reference, p]:
            raise MeasurementError(
                f"part {parts[p]!r} has {int(poses.n_marks[reference, p])} usable marks in the reference "
                f"load case {reference} (or they are collinear): at least 3 non-collinear are needed; choose "
                "another reference load case"
            )
    cases: np.ndarray = np.asarray(poses.fitted.all(axis=1), dtype=bool)
    if cases.sum() < 3:
        raise IdentificationError(
            f"every part has a pose in {int(cases.sum())} load cases only: at least 3 are needed"
        )
    used = used & cases[:, None, None]
    active = used.any(axis=0)  # (P, M)
    for p in range(P):
        if active[p].sum() < 3:
            raise MeasurementError(f"part {parts[p]!r} has fewer than 3 marks used in any load case")
    # each part's free fit once, for the model test of the mechanism and of the pairwise starts
    free = free_fits(
        points, used, poses, reference, sigma_mm=sigma, cases=np.broadcast_to(cases[:, None], (L, P))
    )
    free_costs, free_total = free.cost, float(free.cost.sum())
    del free
    # with a load case left out of the mechanism a pairwise fit keeps it: its free fit is its own
    free_cost = (
        (lambda i1, i2: float(free_costs[i1] + free_costs[i2])) if cases.all() else (lambda i1, i2: None)
    )
    if start is None:
        start = {
            joint.name: _pair_fit(
                joint,
                pair,
                points,
                used,
                sigma,
                poses,
                reference,
                near,
                free_cost,
                max_iterations=max_iterations,
                tolerance=tolerance,
                noise=noise,
                cost_only=True,
            )
            for joint, pair in zip(joints, pairs, strict=True)
        }
    missing = [j.name for j in joints if j.name not in start]
    if missing:
        raise IdentificationError(
            f"no pairwise start for the joints {missing}: give every joint's fit_joint result"
        )
    fits = [start[j.name] for j in joints]
    del start  # (a mapping handed over is released here: its fits' poses once the start is made, below)
    pairwise = None
    if noise_correction and verdict == "pairwise":
        pairwise = _pairwise_profiles(
            joints, pairs, fits, points, used, sigma, poses, reference, noise, near, free_cost,
            max_iterations, tolerance,
        )  # fmt: skip
    del poses  # (L, P, ...): read by no stage below, not held through the solve (memory)
    motions = tuple(MOTIONS[j.kind] for j in joints)
    y = tuple(
        np.where(used[cases, p][:, active[p], None], points[cases, p][:, active[p]], 0.0) for p in range(P)
    )
    w = tuple(
        np.where(used[cases, p][:, active[p], None], 1.0 / sigma[cases, p][:, active[p]], 0.0)
        for p in range(P)
    )
    model = _Model(motions, pairs, forest, y, w)
    ref = int(cases[:reference].sum())
    params = [f.params for f in fits]
    # the start and its parts' poses made in the call, the fits' released as read (_part_starts): not
    # held here beside the solve's states
    solution = _solve(
        model,
        _start_state(model, _part_starts(pairs, fits, P, cases), active, params, ref),
        max_iterations,
        tolerance,
    )
    return _results(
        model,
        solution,
        points,
        sigma_mm,
        parts,
        joints,
        params,
        cases,
        active,
        ref,
        reference,
        free_total,
        noise,
        near,
        covariances,
        noise_correction,
        max_noise_share,
        noise_correction and verdict == "profile",
        pairwise,
    )


def _pair_fit(
    joint: IdealJoint,
    pair: tuple[int, int],
    points: np.ndarray,
    used: np.ndarray,
    sigma: np.ndarray,
    poses: PoseFit,
    reference: int,
    near: Mapping[str, np.ndarray] | None,
    free_cost: Callable[[int, int], float | None],
    **options,
) -> JointLikelihood:
    """``joint``'s pairwise fit (:func:`~._estimate.fit_joint`, no covariances) from the marks of
    its two parts ``pair`` (indices into the mechanism's parts) alone; ``options`` as ``fit_joint``
    takes them (the start, the iterations, the noise, the verdict)."""
    return fit_joint(
        joint.kind,
        points[:, list(pair)],
        used[:, list(pair)],
        sigma_mm=sigma[:, list(pair)],
        reference=reference,
        parts=joint.parts,
        poses=_pair_poses(poses, *pair),
        near=None if near is None else near.get(joint.name),
        covariances=False,
        free_cost=free_cost(*pair),
        **options,
    )


def _pairwise_profiles(
    joints: Sequence[IdealJoint],
    pairs: Sequence[tuple[int, int]],
    fits: Sequence[JointLikelihood | JointStart],
    points: np.ndarray,
    used: np.ndarray,
    sigma: np.ndarray,
    poses: PoseFit,
    reference: int,
    noise: str,
    near: Mapping[str, np.ndarray] | None,
    free_cost: Callable[[int, int], float | None],
    max_iterations: int,
    tolerance: float,
) -> list[JointLikelihood]:
    """Each joint's pairwise fit with its profile verdict along its location's weakest axis
    (``profile``: :func:`~._verdict.profile_verdict`, the likelihood of the joint's two parts), for
    ``verdict="pairwise"`` (the default before the mechanism's profile, kept for a comparison:
    ``validation/noise_excess.py --together``).

    The start fit when it has one with the same noise (``fit_joint`` made with
    ``verdict="profile"``), else (a start of another noise or verdict, or an estimate alone, a
    :class:`~._estimate.JointStart`) ``fit_joint(verdict="profile")`` again from its estimate.
    It does not see the information the other joints add through the shared parts, so its sigma
    along the axis is the larger.
    """
    out = []
    for joint, pair, fit in zip(joints, pairs, fits, strict=True):
        if not isinstance(fit, JointLikelihood) or fit.profile is None or fit.noise != noise:
            fit = _pair_fit(
                joint,
                pair,
                points,
                used,
                sigma,
                poses,
                reference,
                near,
                free_cost,
                start=fit.params,
                max_iterations=max_iterations,
                tolerance=tolerance,
                noise=noise,
                verdict="profile",
            )
        out.append(fit)
    return out


def _at_noise(fit: JointLikelihood, scale: float) -> Verdict:
    """A pairwise fit's profile verdict, its sigma taken from the pairwise fit's noise to the
    mechanism's (``scale``: its variance over the given one's)."""
    verdict = fit.profile
    assert verdict is not None
    if fit.noise == "estimated":
        verdict = replace(verdict, sigma=verdict.sigma * np.sqrt(scale) / fit.noise_factor)
    return verdict


def _profiled_covariance(G: np.ndarray, C: np.ndarray, verdict: Verdict) -> np.ndarray:
    """The covariance of every unknown (global, then the reference load case's; scaled to the noise
    used) with a joint's reported location's variance along the profile's axis ``u``
    (``verdict.axis``) set to the profile's ``sigma^2`` (:func:`_profile_verdict`, at the noise
    used): a rank-one change along ``C a`` (``a = G^T u``), the other directions kept.

    Parameters
    ----------
    G : ndarray, shape (3, n)
        The gradient of the vector the profile is of (``verdict.name``: the location, or the axis
        of a type without one) with respect to every unknown (:func:`_report_gradient`).
    C : ndarray, shape (n, n)
    verdict : Verdict
        The joint's profile verdict, determined.

    The profile's functional is ``a . g`` over the global unknowns alone, S1's pose in the
    reference load case held; the variance set here is that of the reported location itself (the
    two differ by the reference load case's own unknowns' share of it: 0.1% on the rack joint).
    """
    a = G.T @ verdict.axis
    spread = C @ a
    variance = float(a @ spread)
    if not variance > 0.0:
        return C
    return C + (verdict.sigma**2 - variance) * np.outer(spread, spread) / variance**2


def _report_gradient(report_v: dict[str, np.ndarray], steps: np.ndarray, name: str) -> np.ndarray:
    """The gradient (3, n) of a joint's reported vector ``name`` with respect to every unknown, by
    central differences over the states of :func:`_moved_states` (``report_v``: the joint's
    reporting-frame vectors in each, :func:`_batched_vectors`; as :func:`_joint_covariances` takes it)."""
    nominal, G = _differenced(report_v, steps)
    i = list(nominal).index(name)
    return G[3 * i : 3 * i + 3]


def _results(
    model,
    solution,
    points,
    sigma_mm,
    parts,
    joints,
    start_params,
    cases,
    active,
    ref,
    reference,
    free_cost,
    noise,
    near,
    covariances,
    noise_correction=True,
    max_noise_share=NOISE_SHARE,
    profiled=False,
    pairwise=None,
) -> MechanismLikelihood:
    """Each joint's JointLikelihood and the mechanism's own figures (``profiled``: each joint judged
    by the mechanism's profile along its weakest axis, :func:`_profile_verdicts`; ``pairwise``: by
    its pairwise fit's profile, :func:`_pairwise_profiles`; else by the share)."""
    state, layout, cost = solution.state, solution.layout, solution.cost
    L, P, M, _ = points.shape
    Lk = int(cases.sum())
    n_shapes = sum(b.shape[-1] for b in layout.bases)
    n_unknowns = layout.n_g + Lk * layout.n_x
    n_free = n_shapes + Lk * 6 * P
    n_obs = model.n_observations
    dof, dof_free = n_obs - n_unknowns, n_obs - n_free
    factor = float(np.sqrt(cost / dof)) if dof > 0 else float("nan")
    scale = 1.0 if noise == "given" else factor**2
    model_test = _model_test(cost, free_cost, dof - dof_free, dof_free, noise)
    S = blocked_information(solution.equations, case_blocks(len(state.R_root)))
    # the per-load-case unknowns' noise is the covariances' (``scale`` times the given sigma's): the
    # excess scales with it, as fit_joint's
    at_estimate = _Equations(model, state, layout, solution.equations)
    excess = scale * _noise_information(model, state, layout, at_estimate, S)
    indices = [_joint_globals(model, layout, j) for j in range(len(joints))]
    predicted = _predict(model, state)
    nears = []
    for j, joint in enumerate(joints):
        given = None if near is None else near.get(joint.name)
        if given is None:
            i1, i2 = model.pairs[j]
            given = np.concatenate([predicted[i1][ref], predicted[i2][ref]]).mean(axis=0)
        nears.append(np.asarray(given, dtype=float))
    moved = _moved_states(model, state, layout, state.case(ref), perturbed=covariances or profiled)
    verdicts = None
    memo: dict = {}  # the screen's first turn is the verdicts' (_verdicts)
    if profiled:
        verdicts = _profile_verdicts(
            model, state, layout, S, excess, indices, moved, nears, ref, scale, at_estimate, memo
        )
    elif pairwise is not None:
        verdicts = [_at_noise(fit, scale) for fit in pairwise]
    if noise_correction:
        condemned, shares = _verdicts(model, layout, S, excess, indices, max_noise_share, verdicts, memo=memo)
        kept = _kept_excess(model, layout, excess, condemned)
        regular, C_gg = _kept_inverse(S, kept, condemned, memo)
    else:
        condemned = [False] * len(joints)
        shares = [_joint_share(S, excess, index) for index in indices]
        regular, C_gg = _inverse(S)
    C = None
    if covariances:
        at_ref = _normal_equations(model.block(slice(ref, ref + 1)), state.case(ref), layout)
        X_r = reduced_information(at_ref)[1][0]
        C_rg = -X_r @ C_gg
        C = np.block([[C_gg, C_rg.T], [C_rg, np.linalg.inv(at_ref.H_ll[0]) + X_r @ C_gg @ X_r.T]]) * scale
    R_all, t_all = _poses(model, state)
    sigma_scalar = np.asarray(sigma_mm, dtype=float)
    out = {}
    for j, joint in enumerate(joints):
        motion = model.motions[j]
        i1, i2 = model.pairs[j]
        share = shares[j]
        verdict = None if verdicts is None else verdicts[j]
        determined = regular and (not condemned[j] if verdict is None else verdict.determined)
        covariance = part_covariance = None
        parts_all, report_all = _batched_vectors(model, moved, j, nears[j])
        if covariances:
            assert C is not None
            C_j = C
            if verdict is not None and determined and verdict.profiled:
                # the profile's sigma along the weakest axis (under the screen: the curvature's, C)
                G = _report_gradient(report_all, moved.steps, verdict.name)
                C_j = _profiled_covariance(G, C, verdict)
            covariance, part_covariance = _joint_covariances(
                parts_all, report_all, moved.steps, layout.n_g, C_j, determined
            )
        parts_v, report_v = _nominal(parts_all), _nominal(report_all)
        report_v, parts_v = sign_axes(motion, report_v), sign_axes(motion, parts_v)
        _, _, X_R, X_t = _relative(model, state, j)
        out[joint.name] = JointLikelihood(
            kind=joint.kind,
            params=params_from_vectors(report_v),
            part_params=(params_from_vectors(parts_v, "_1"), params_from_vectors(parts_v, "_2")),
            covariance=covariance,
            part_covariance=part_covariance,
            shapes=(_padded(state.shapes[i1], active[i1]), _padded(state.shapes[i2], active[i2])),
            part_to_report=(
                (R_all[ref, i1].copy(), t_all[ref, i1].copy()),
                (R_all[ref, i2].copy(), t_all[ref, i2].copy()),
            ),
            **_per_case(motion, state, j, R_all[:, i1], t_all[:, i1], X_R, X_t, cases, ref),
            coordinate_names=motion.coordinate_names,
            residuals_mm=_mark_residuals(model, predicted, (i1, i2), cases, active, (L, M)),
            cases=cases.copy(),
            reference=int(reference),
            cost=cost,
            dof=int(dof),
            noise_factor=factor,
            noise_mm=float(sigma_scalar) * factor if sigma_scalar.ndim == 0 else None,
            noise=noise,
            determined=bool(determined),
            model_test=model_test,
            iterations=solution.iterations,
            converged=solution.converged,
            start=start_params[j],
            noise_share=share,
            profile=verdict,
        )
    R_w, t_w = np.full((L, P, 3, 3), np.nan), np.full((L, P, 3), np.nan)
    R_w[cases], t_w[cases] = R_all, t_all
    return MechanismLikelihood(
        joints=out,
        parts=parts,
        shapes=tuple(_padded(a, act) for a, act in zip(state.shapes, active, strict=True)),
        R_world_part=R_w,
        t_world_part=t_w,
        cases=cases.copy(),
        root=parts[model.forest.roots[0]],
        cost=cost,
        dof=int(dof),
        noise_factor=factor,
        model_test=model_test,
        iterations=solution.iterations,
        converged=solution.converged,
    )


# ---------------------------------------------------------------------------------- reported
@dataclass(frozen=True, eq=False)
class _Moved:
    """The reference load case's state, then moved up and down along every unknown (global, then
    its own) by ``steps`` (n,): a batch of ``1 + 2 n`` states (:func:`_retract`), the nominal
    first; every part's pose in each, ``R`` (1 + 2 n, P, 3, 3), ``t`` (1 + 2 n, P, 3) mm, and its
    part frame (:func:`~._model.part_frames`), ``frames[p]`` = (centroids (1 + 2 n, 3) mm, axes
    (1 + 2 n, 3, 3)). Without ``steps`` (0,), the nominal alone."""

    states: _State
    R: np.ndarray
    t: np.ndarray
    frames: tuple[tuple[np.ndarray, np.ndarray], ...]
    steps: np.ndarray


def _moved_states(
    model: _Model,
    state: _State,
    layout: _Layout,
    one: _State,
    perturbed: bool = True,
    global_only: bool = False,
    only: slice | None = None,
) -> _Moved:
    """The reference load case's state ``one`` (of one load case) moved, in one batch, by
    :data:`_FD_STEP` of each unknown's scale (:func:`_scales`) along every unknown (the global
    ones alone with ``global_only``; with it, ``only`` those global unknowns), up then down, after
    the nominal itself; the nominal alone unless ``perturbed``."""
    nominal = np.zeros((1, layout.n_g + layout.n_x))
    if perturbed:
        g_scale, x_scale = _scales(model, state, layout)
        steps = _FD_STEP * (g_scale if global_only else np.concatenate([g_scale, x_scale]))
        along = np.eye(len(steps), layout.n_g + layout.n_x) * steps[:, None]
        if global_only and only is not None:
            steps, along = steps[only], along[only]
        deltas = np.concatenate([nominal, along, -along])
    else:
        steps, deltas = np.zeros(0), nominal
    states = _retract(model, one, layout, deltas[:, : layout.n_g], deltas[:, layout.n_g :])
    frames = tuple(
        _moved_frames(a, np.flatnonzero(deltas[:, sl].any(axis=1)))
        for a, sl in zip(states.shapes, layout.shape, strict=True)
    )
    return _Moved(states, *_poses(model, states), frames, steps)


def _moved_frames(shapes: np.ndarray, moving: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The part frames (:func:`~._model.part_frames`) of a batch of a part's shapes (N, M, 3) mm,
    the first the nominal, whose members ``moving`` alone differ from it (the others are the
    nominal shape itself, and so its frame): centroids (N, 3) mm, axes (N, 3, 3)."""
    rows = np.concatenate([[0], moving[moving != 0]])
    m_rows, V_rows = part_frames(shapes[rows])
    m, V = np.repeat(m_rows[:1], len(shapes), axis=0), np.repeat(V_rows[:1], len(shapes), axis=0)
    m[rows], V[rows] = m_rows, V_rows
    return m, V


def _batched_vectors(model: _Model, moved: _Moved, j: int, near: np.ndarray) -> tuple[dict, dict]:
    """Joint ``j``'s vectors in each state of ``moved`` (each vector (1 + 2 n, ...)): in its
    parts' part frames (each shape re-expressed in its part frame) and in the reporting frame
    (through S1's pose)."""
    motion, states = model.motions[j], moved.states
    i1, i2 = model.pairs[j]
    J1, o1, J2, o2 = states.frames[j]
    (m1, V1), (m2, V2) = moved.frames[i1], moved.frames[i2]
    V1t, V2t = np.swapaxes(V1, 1, 2), np.swapaxes(V2, 1, 2)
    parts_v = part_vectors(motion, V1t @ J1, _rotated(V1t, o1 - m1), V2t @ J2, _rotated(V2t, o2 - m2))
    R_M, t_M = canonical_motion(motion, states.Q[j], states.s[j])
    return parts_v, report_vectors(motion, J1, o1, R_M, t_M, moved.R[:, i1], moved.t[:, i1], near)


def _nominal(vectors: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """The vectors of the nominal state, the first of a batch of :func:`_moved_states`."""
    return {name: v[0] for name, v in vectors.items()}


def _differenced(
    vectors: dict[str, np.ndarray], steps: np.ndarray
) -> tuple[dict[str, np.ndarray], np.ndarray]:
    """The nominal vectors and their central differences (q, n) along the ``steps`` (n,) of
    :func:`_moved_states` (``q`` the flattened vectors' length)."""
    nominal = _nominal(vectors)
    n = len(steps)
    flat = _flatten({name: v[1:] for name, v in vectors.items()}, nominal)
    return nominal, ((flat[:n] - flat[n:]) / (2 * steps[:, None])).T


def _joint_covariances(
    parts_v: dict[str, np.ndarray],
    report_v: dict[str, np.ndarray],
    steps: np.ndarray,
    n_g: int,
    C: np.ndarray,
    determined: bool,
) -> tuple[ParamsCovariance, ParamsCovariance]:
    """Joint ``j``'s covariances (reporting frame, part frames) from its vectors in the states of
    :func:`_moved_states` (:func:`_batched_vectors`): the inverse information ``C`` of the global
    unknowns (the first ``n_g``) and the reference load case's, through central differences."""
    nominal_parts, G_p = _differenced(parts_v, steps)
    nominal_report, G_r = _differenced(report_v, steps)
    part_matrix = G_p[:, :n_g] @ C[:n_g, :n_g] @ G_p[:, :n_g].T
    report_matrix = G_r @ C @ G_r.T
    if not determined:
        part_matrix, report_matrix = np.full_like(part_matrix, np.nan), np.full_like(report_matrix, np.nan)
    return ParamsCovariance(tuple(nominal_report), report_matrix), ParamsCovariance(
        tuple(nominal_parts), part_matrix
    )


def _padded(shape: np.ndarray, active: np.ndarray) -> np.ndarray:
    out = np.full((len(active), 3), np.nan)
    out[active] = shape
    return out


def _per_case(motion, state, j, R1, t1, X_R, X_t, cases, ref) -> dict[str, np.ndarray]:
    """S1's poses, the relative motions and the joint coordinates, one row per load case given."""
    L = len(cases)
    coordinates = state.s[j] - state.s[j][ref]
    if motion.rotation:
        coordinates = np.concatenate([rotvecs_from_matrices(X_R @ X_R[ref].T), coordinates], axis=-1)

    def aligned(values: np.ndarray) -> np.ndarray:
        out = np.full((L,) + values.shape[1:], np.nan)
        out[cases] = values
        return out

    return {
        "R_world_1": aligned(R1),
        "t_world_1": aligned(t1),
        "R_1_2": aligned(X_R),
        "t_1_2": aligned(X_t),
        "coordinates": aligned(coordinates),
    }


def _mark_residuals(model: _Model, predicted, pair, cases, active, shape: tuple[int, int]) -> np.ndarray:
    """Distance of each used mark of the joint's two parts from its ML position (L, 2, M), mm."""
    L, M = shape
    out = np.full((L, 2, M), np.nan)
    for k, p in enumerate(pair):
        distance = np.linalg.norm(predicted[p] - model.y[p], axis=-1)
        distance = np.where(model.w[p][..., 0] > 0, distance, np.nan)
        block = np.full((int(cases.sum()), M), np.nan)
        block[:, active[p]] = distance
        out[cases, k] = block
    return out
