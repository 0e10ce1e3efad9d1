"""Does solving a mechanism's ideal joints together lower their error? The Cramer-Rao bounds of
both likelihoods at the truth, and a Monte Carlo of both estimates (issue 18).

    python validation/joints_together.py [--positions 200] [--checks] [--monte-carlo [--draws 500]]
    python validation/joints_together.py --noise-scan 0.02,0.01,0.005,0.0025 [--draws 500]

**Pairwise** (today, :func:`hardpoints.likelihood.fit_joint`): each ideal joint from its two parts
alone. Unknowns: the two parts' shapes (their marks in their own frames), S1's pose and the joint's
coordinates in every load case, the joint's parameters. A part carried by several joints (the
spindle carries both lower ball joints and the tie rod's outer one) has its shape and poses
estimated again for each.

**Together**: one likelihood for every ideal joint of the mechanism. Unknowns: every part's shape,
per load case every part's pose, every joint's parameters; each joint ties the poses of its two
parts. The ideal joints of the pseudo-McPherson corner form a tree (its bushings and strut are not
ideal joints, so they close no loop): spindle - front arm, spindle - rear arm, spindle - steering
rod, steering rod - chassis (the hidden rack is inside the last one, a ball sliding on a line of
the chassis). On a tree the joints' constraints are met by construction: per load case the
unknowns are the pose of one root part per connected group of parts and every joint's
coordinates, and every other part's pose follows down the tree (:func:`spanning_forest`; a loop
would need its closure as a constraint: not modelled, refused).

**The bound**: the information ``J^T J / sigma^2`` of the model at the truth (every coordinate of
every mark an observation with Gaussian noise ``sigma``), the gauge fixed as the package fixes it
(each shape moves only orthogonally to its 6 rigid motions,
:func:`hardpoints.likelihood._model.shape_basis`), the per-load-case unknowns **eliminated**
(Schur complement, :func:`hardpoints.likelihood._solver.reduced_information`; no pseudo-inverse:
the reduced information is regular) and inverted, then carried to each joint's reported
quantities by central differences, as :func:`hardpoints.likelihood.cramer_rao_bound` does: in the
reporting frame (location, axis in the world frame of the reference load case, through S1's pose
there with its correlation) and in the joint's parts' own part frames. The pairwise bound is the
same computation on a mechanism of one joint and its two parts; ``--checks`` compares it with
``cramer_rao_bound`` (whose Jacobian is analytic and written separately).

**The Jacobian** (:func:`jacobians`) is analytic: each part's pose perturbation is carried down the
tree (a parent's through the joint's adjoint, a joint's own through the derivative of its relative
motion). ``--checks`` compares it with central differences of the predicted marks
(:func:`difference_jacobians`) and the bounds they give, and the together bound with the spindle
as the root with the bound with the chassis as the root (other per-load-case unknowns, the same
model: the same bound).

Cases: the corner of ``examples/pseudo_mcpherson`` (:func:`hardpoints.testing.pseudo_mcpherson`:
9 positions, its steering rod spinning up to 1.5 degrees) at 0.02 mm; the paper's 9 load cases
(tyre force 1, 4, 7 kN times rack -40, 0, +40 mm) of the built-in ``mcpherson`` model
(:mod:`hardpoints.sim`; its rod's spin held by the universal joint on the rack) at 0.02 mm; a
tracking-like grid of ``--positions`` small motions of that model (4000 +- 600 N times rack
+- 6 mm, as ``validation/exudyn_tracking.py``) at 0.2 mm. The tables printed are those of
``docs/likelihood.md`` (``tests/validation/test_joints_together.py`` compares them).

``--monte-carlo``: over ``--draws`` noise draws on the first two cases, the RMSE of the package's
pairwise estimate (``fit_joint``, from its closed-form start) and of its together estimate
(:func:`hardpoints.likelihood.fit_mechanism`, from those pairwise fits: :func:`together_fit`), each
against its bound (minutes; quoted in ``docs/likelihood.md``, not re-run by the tests).
``--noise-scan``: that Monte Carlo of the paper's load cases alone at each noise given
(:func:`noise_scan`; ``docs/likelihood.md`` quotes it, the tests compare it under
``HARDPOINTS_LONG_DOCS=1``).

This script's model (:class:`State`, :func:`predict`, :func:`jacobians`, :func:`retract`,
:func:`bounds`) is written apart from the package's (:mod:`hardpoints.likelihood._mechanism`): it is
the independent check of ``fit_mechanism``'s covariance (``tests/joints/test_likelihood_mechanism.py``).
The tree of the joints is the package's (:func:`spanning_forest`).
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np

from hardpoints import sim
from hardpoints.geometry import skew
from hardpoints.io import read_model
from hardpoints.joints import Params
from hardpoints.joints._motions import (
    ML_TYPES,
    MOTIONS,
    JointMotion,
    canonical_motion,
    exp_rotations,
    motion_derivatives,
    part_vectors,
    report_vectors,
)
from hardpoints.kinematics import fit_poses, relative_motion
from hardpoints.likelihood import IdealJoint, cramer_rao_bound, fit_mechanism
from hardpoints.likelihood._estimate import initial_state
from hardpoints.likelihood._mechanism import Forest
from hardpoints.likelihood._mechanism import spanning_forest as tree_of
from hardpoints.likelihood._model import part_frame, shape_basis
from hardpoints.likelihood._solver import normal_equations, reduced_information
from hardpoints.testing import pseudo_mcpherson

__all__ = [
    "PAPER_NOISE_MM",
    "TRACKING_NOISE_MM",
    "TRACKING_POSITIONS",
    "Joint",
    "Scene",
    "paper_scene",
    "tracking_scene",
    "spanning_forest",
    "bounds",
    "pairwise_bounds",
    "package_bounds",
    "jacobians",
    "difference_jacobians",
    "TogetherFit",
    "together_fit",
    "monte_carlo",
    "cases",
    "table",
    "sources",
    "tables",
    "condition",
    "checks",
]

PAPER_NOISE_MM = 0.02
TRACKING_NOISE_MM = 0.2
TRACKING_POSITIONS = 200

#: Monte Carlo draws per case and the seed of their noise.
DRAWS = 500
SEED = 18

#: Central-difference step, relative to each local coordinate's scale (as the package's).
FD_STEP = 6e-6

#: The reduced information is singular when its smallest eigenvalue, scaled to a unit diagonal,
#: is below this (as the package's).
SINGULAR_INFORMATION = 1e-12


# ---------------------------------------------------------------------------------- the scene
@dataclass(frozen=True)
class Joint:
    """An ideal joint at its truth.

    Attributes
    ----------
    name, kind : str
    parts : tuple of int
        S1 and S2, indices into :attr:`Scene.parts`.
    params : Params
        The true joint in the closed-form estimators' convention (the reporting frame, where every
        part's frame is the world frame of the reference load case).
    """

    name: str
    kind: str
    parts: tuple[int, int]
    params: Params


@dataclass(frozen=True, eq=False)
class Scene:
    """Measured parts moving with their true poses, and the ideal joints between them.

    Attributes
    ----------
    parts : tuple of str
    marks : ndarray, shape (P, M, 3), mm
        Each part's marks in its frame (the world frame of the reference load case).
    R : ndarray, shape (L, P, 3, 3)
    t : ndarray, shape (L, P, 3), mm
        Each part's pose in each load case (the identity in the reference one).
    joints : tuple of Joint
    reference : int
    """

    parts: tuple[str, ...]
    marks: np.ndarray
    R: np.ndarray
    t: np.ndarray
    joints: tuple[Joint, ...]
    reference: int

    def subset(self, names: Sequence[str]) -> Scene:
        """The joints named and the parts they carry (a mechanism of its own)."""
        chosen = [j for j in self.joints if j.name in names]
        keep = sorted({p for j in chosen for p in j.parts})
        new = {old: k for k, old in enumerate(keep)}
        joints = tuple(replace(j, parts=(new[j.parts[0]], new[j.parts[1]])) for j in chosen)
        return Scene(tuple(self.parts[p] for p in keep), self.marks[keep], self.R[:, keep], self.t[:, keep],
                     joints, self.reference)  # fmt: skip

    def near(self, joint: Joint) -> np.ndarray:
        """The centroid of the joint's two parts' marks in the reference load case (3,), mm: the
        point an axis is reported nearest (``cramer_rao_bound``'s default)."""
        return self.marks[list(joint.parts)].reshape(-1, 3).mean(axis=0)


def _one(vector: np.ndarray | None) -> np.ndarray | None:
    """A vector (3,) as a batch of one (1, 3); None stays None."""
    return None if vector is None else np.asarray(vector, dtype=float)[None]


def scene_of(simulation: sim.Simulation) -> Scene:
    """The measured parts of a noise-free simulation, their poses and its ideal joints.

    The poses are the fits of each part's marks of the reference load case to its marks (exact to
    the simulator's tolerance); the joints are the simulation's truth.
    """
    measurement = simulation.measurement
    ref = measurement.load_cases.index(simulation.reference)
    points = measurement.points
    fit = fit_poses(points[ref][None], points)
    parts = tuple(measurement.parts)
    joints = []
    for truth in simulation.truth.joints:
        if truth.type not in ML_TYPES:
            continue
        params = Params(_one(truth.location), axis=_one(truth.axis), axis2=_one(truth.axis2))
        pair = (parts.index(truth.parts[0]), parts.index(truth.parts[1]))
        joints.append(Joint(truth.name, truth.type, pair, params))
    return Scene(parts, points[ref], fit.R_world_part, fit.t_world_part, tuple(joints), ref)


def corner_scene() -> Scene:
    """The corner of ``examples/pseudo_mcpherson`` (:func:`hardpoints.testing.pseudo_mcpherson`, rigid
    kinematics): 9 positions, wheel travel -30, 0, +30 mm times rack -40, 0, +40 mm, the steering
    rod spinning up to 1.5 degrees about its own axis; noise-free, the reference first."""
    corner = pseudo_mcpherson()
    measurement = corner.measurement
    parts = tuple(measurement.parts)
    points = measurement.points
    fit = fit_poses(points[0][None], points)
    joints = []
    for spec in corner.mechanism.joints:
        if spec.type in ML_TYPES:
            truth = corner.truth[spec.name]
            params = Params(_one(truth["location"]), axis=_one(truth["axis"]))
            pair = (parts.index(spec.parts[0]), parts.index(spec.parts[1]))
            joints.append(Joint(spec.name, spec.type, pair, params))
    return Scene(parts, points[0], fit.R_world_part, fit.t_world_part, tuple(joints), 0)


def paper_scene() -> Scene:
    """The built-in ``mcpherson`` corner in the paper's 9 load cases (1, 4, 7 kN x -40, 0, +40 mm)."""
    return scene_of(sim.simulate(read_model("mcpherson"), fz=[1000, 4000, 7000], rack=[-40, 0, 40]))


def tracking_scene(positions: int = TRACKING_POSITIONS) -> Scene:
    """A tracking-like grid of small motions: 4000 +- 600 N (20 values) times rack +- 6 mm
    (``positions / 20`` values); the reference is the simulator's default (the middle case)."""
    fz = np.linspace(3400.0, 4600.0, 20).tolist()
    rack = np.linspace(-6.0, 6.0, max(positions // 20, 2)).tolist()
    return scene_of(sim.simulate(read_model("mcpherson"), fz=fz, rack=rack))


# ---------------------------------------------------------------------------------- the tree
def spanning_forest(scene: Scene, root: str | None = None) -> Forest:
    """The tree of the ideal joints, from ``root`` (default: the part carrying most joints): the
    package's (:func:`hardpoints.likelihood._mechanism.spanning_forest`).

    Raises
    ------
    MechanismError
        A joint closes a loop: its constraint is not met by the tree's coordinates.
    """
    pairs = [j.parts for j in scene.joints]
    names = [j.name for j in scene.joints]
    return tree_of(len(scene.parts), pairs, names, None if root is None else scene.parts.index(root))


# ---------------------------------------------------------------------------------- the unknowns
@dataclass(frozen=True, eq=False)
class State:
    """A point of the together likelihood's unknowns.

    Attributes
    ----------
    shapes : ndarray, shape (P, M, 3), mm
        Each part's marks in its frame.
    frames : tuple of (J1, o1, J2, o2)
        Each joint's frames in its parts' frames (:mod:`hardpoints.joints._motions`).
    Q : tuple of ndarray (L, 3, 3) or None
    s : tuple of ndarray (L, n_scalars)
        Each joint's coordinates per load case.
    R_root : ndarray, shape (L, n_roots, 3, 3)
    t_root : ndarray, shape (L, n_roots, 3), mm
        The roots' poses.
    """

    shapes: np.ndarray
    frames: tuple[tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray], ...]
    Q: tuple[np.ndarray | None, ...]
    s: tuple[np.ndarray, ...]
    R_root: np.ndarray
    t_root: np.ndarray

    def case(self, l: int) -> State:
        """The state in load case ``l`` only (a batch of one)."""
        pick = slice(l, l + 1)
        Q = tuple(None if q is None else q[pick] for q in self.Q)
        s = tuple(s[pick] for s in self.s)
        return replace(self, Q=Q, s=s, R_root=self.R_root[pick], t_root=self.t_root[pick])


def _motion(scene: Scene, j: int) -> JointMotion:
    return MOTIONS[scene.joints[j].kind]


def true_state(scene: Scene, forest: Forest) -> State:
    """The truth, each part in its part frame (:func:`~hardpoints.likelihood.part_frame`).

    Each joint's frames and coordinates are those the package starts from at the true joint and the
    true relative motions (:func:`~hardpoints.likelihood._estimate.initial_state`), then every part
    is re-expressed in its part frame (centroid and principal axes: a well-scaled frame; no
    prediction changes).
    """
    centres, axes = zip(*(part_frame(m) for m in scene.marks), strict=True)
    frames, Qs, ss = [], [], []
    for joint in scene.joints:
        i1, i2 = joint.parts
        R_1_2, t_1_2 = relative_motion(scene.R[:, i1], scene.t[:, i1], scene.R[:, i2], scene.t[:, i2])
        one = initial_state(MOTIONS[joint.kind], (scene.marks[i1], scene.marks[i2]), scene.R[:, i1],
                            scene.t[:, i1], R_1_2, t_1_2, joint.params, scene.reference)  # fmt: skip
        (m1, V1), (m2, V2) = (centres[i1], axes[i1]), (centres[i2], axes[i2])
        frames.append((V1.T @ one.J1, V1.T @ (one.o1 - m1), V2.T @ one.J2, V2.T @ (one.o2 - m2)))
        Qs.append(one.Q)
        ss.append(one.s)
    shapes = np.stack([(scene.marks[p] - centres[p]) @ axes[p] for p in range(len(scene.parts))])
    roots = list(forest.roots)
    V = np.stack([axes[p] for p in roots])  # (n_roots, 3, 3)
    m = np.stack([centres[p] for p in roots])
    R_root = scene.R[:, roots] @ V
    t_root = scene.t[:, roots] + np.einsum("lrij,rj->lri", scene.R[:, roots], m)
    return State(shapes, tuple(frames), tuple(Qs), tuple(ss), R_root, t_root)


@dataclass(frozen=True)
class Layout:
    """Where each local coordinate sits: global ``g`` (shapes, then joint frames) and per load case
    ``x`` (roots' poses ``(omega, delta_t)``, then joints' coordinates)."""

    bases: tuple[np.ndarray, ...]
    shape: tuple[slice, ...]
    frames: tuple[slice, ...]
    root: tuple[slice, ...]
    coordinates: tuple[slice, ...]
    n_g: int
    n_x: int


def _slices(sizes: Sequence[int], start: int = 0) -> tuple[tuple[slice, ...], int]:
    """Consecutive slices of the given sizes from ``start``, and where the last one ends."""
    out = []
    for n in sizes:
        out.append(slice(start, start + n))
        start += n
    return tuple(out), start


def layout_of(scene: Scene, forest: Forest, state: State) -> Layout:
    """The local coordinates at ``state`` (the shape bases are those of its shapes)."""
    bases = tuple(shape_basis(a) for a in state.shapes)
    shape, n = _slices([b.shape[-1] for b in bases])
    frames, n_g = _slices([len(_motion(scene, j).free) for j in range(len(scene.joints))], n)
    root, n = _slices([6] * len(forest.roots))
    coordinates, n_x = _slices([_motion(scene, j).size for j in range(len(scene.joints))], n)
    return Layout(bases, shape, frames, root, coordinates, n_g, n_x)


def scales(scene: Scene, state: State, layout: Layout) -> tuple[np.ndarray, np.ndarray]:
    """Each local coordinate's size: the marks' rms spread (mm) for a length, 1 for an angle."""
    spread = max(float(np.sqrt(np.mean(state.shapes**2))), 1.0)
    g, x = np.full(layout.n_g, spread), np.full(layout.n_x, spread)
    for j in range(len(scene.joints)):
        motion = _motion(scene, j)
        g[layout.frames[j]] = np.where(motion.free_angular, 1.0, spread)
        x[layout.coordinates[j]] = np.where(motion.angular, 1.0, spread)
    for sl in layout.root:
        x[sl.start : sl.start + 3] = 1.0
    return g, x


def retract(scene: Scene, state: State, layout: Layout, dg: np.ndarray, dx: np.ndarray) -> State:
    """The state moved by ``dg`` (n_g,) and ``dx`` (L, n_x), as the package's ``retract`` moves it:
    ``R <- R Exp(omega)``, ``t <- t + delta_t``, ``J <- J Exp(omega)``, ``o <- o + J delta_o``,
    ``Q <- Q Exp(.)``, scalars added, shapes along their bases."""
    shapes = state.shapes + np.stack([b @ dg[sl] for b, sl in zip(layout.bases, layout.shape, strict=True)])
    frames, Qs, ss = [], [], []
    for j, (J1, o1, J2, o2) in enumerate(state.frames):
        motion = _motion(scene, j)
        theta = np.zeros(12)
        theta[list(motion.free)] = dg[layout.frames[j]]
        frames.append((J1 @ exp_rotations(theta[0:3]), o1 + J1 @ theta[3:6], J2 @ exp_rotations(theta[6:9]),
                       o2 + J2 @ theta[9:12]))  # fmt: skip
        dq = dx[:, layout.coordinates[j]]
        Q = state.Q[j]
        if motion.rotation:
            assert Q is not None
            Q = Q @ exp_rotations(dq[:, :3])
            dq = dq[:, 3:]
        Qs.append(Q)
        ss.append(state.s[j] + dq)
    omega = np.stack([dx[:, sl][:, :3] for sl in layout.root], axis=1)
    delta = np.stack([dx[:, sl][:, 3:] for sl in layout.root], axis=1)
    return State(shapes, tuple(frames), tuple(Qs), tuple(ss), state.R_root @ exp_rotations(omega),
                 state.t_root + delta)  # fmt: skip


# ---------------------------------------------------------------------------------- predictions
def _relative(scene: Scene, state: State, j: int):
    """Joint ``j``'s canonical motion and the motion of S2 seen from S1, ``(R_M, t_M, X_R, X_t)``."""
    J1, o1, J2, o2 = state.frames[j]
    R_M, t_M = canonical_motion(_motion(scene, j), state.Q[j], state.s[j])
    X_R = J1 @ R_M @ J2.T
    return R_M, t_M, X_R, o1 + t_M @ J1.T - X_R @ o2


def poses(scene: Scene, forest: Forest, state: State) -> tuple[np.ndarray, np.ndarray]:
    """Every part's pose (L, P, 3, 3), (L, P, 3) mm, down the tree."""
    L, P = len(state.R_root), len(scene.parts)
    R, t = np.zeros((L, P, 3, 3)), np.zeros((L, P, 3))
    R[:, list(forest.roots)], t[:, list(forest.roots)] = state.R_root, state.t_root
    for e in forest.edges:
        _, _, Y_R, Y_t = _relative(scene, state, e.joint)
        if not e.forward:  # the child is S1: the inverse motion
            Y_R, Y_t = np.swapaxes(Y_R, 1, 2), -np.einsum("lji,lj->li", Y_R, Y_t)
        R[:, e.child] = R[:, e.parent] @ Y_R
        t[:, e.child] = np.einsum("lij,lj->li", R[:, e.parent], Y_t) + t[:, e.parent]
    return R, t


def predict(scene: Scene, forest: Forest, state: State) -> np.ndarray:
    """Predicted marks (L, P, M, 3), mm."""
    R, t = poses(scene, forest, state)
    return np.einsum("lpij,pmj->lpmi", R, state.shapes) + t[:, :, None]


# ---------------------------------------------------------------------------------- Jacobians
def _joint_derivatives(
    scene: Scene, state: State, j: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """How S2's motion seen from S1, ``X = (X_R, X_t)``, moves along joint ``j``'s local
    coordinates: ``X_R <- X_R Exp(eta)``, ``X_t <- X_t + tau``.

    Returns ``eta_q, tau_q`` (L, 3, k) along the joint's coordinates and ``eta_f, tau_f``
    (L, 3, n_free) along its frames' free directions.
    """
    motion = _motion(scene, j)
    J1, o1, J2, o2 = state.frames[j]
    R_M, t_M, X_R, _ = _relative(scene, state, j)
    L = len(X_R)
    omega, tau = motion_derivatives(motion, state.s[j])  # (L, k, 3): dR_M = R_M [omega]_x, dt_M = tau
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


def jacobians(scene: Scene, forest: Forest, state: State, layout: Layout) -> tuple[np.ndarray, np.ndarray]:
    """Analytic derivatives of the predicted marks, mm per unit of each local coordinate.

    Each part's pose perturbation ``(omega, delta_t)`` (``R <- R Exp(omega)``, ``t <- t + delta_t``)
    is carried down the tree: a child ``c = p X`` of part ``p`` moves by ``(X_R^T omega_p,
    delta_p - R_p [X_t]_x omega_p)`` when ``p`` moves, and by ``(eta, R_p tau)`` when the joint's
    motion does (:func:`_joint_derivatives`; for a child that is S1 the inverse motion's
    ``(-X_R eta, -X_R^T tau - [X_R^T X_t]_x eta)``). A mark ``a`` of part ``p`` then moves by
    ``-R_p [a]_x omega + delta_t`` (plus ``R_p N`` along its shape basis ``N``).

    Returns
    -------
    A : ndarray, shape (L, 3 P M, n_x)
        Along the per-load-case coordinates.
    B : ndarray, shape (L, 3 P M, n_g)
        Along the global ones.
    """
    L, P = len(state.R_root), len(scene.parts)
    D = np.zeros((L, P, 6, layout.n_x + layout.n_g))  # per part: d(omega, delta_t) / d(x, g)
    R, t = np.zeros((L, P, 3, 3)), np.zeros((L, P, 3))
    for r, (part, sl) in enumerate(zip(forest.roots, layout.root, strict=True)):
        D[:, part, :, sl] = np.eye(6)
        R[:, part], t[:, part] = state.R_root[:, r], state.t_root[:, r]
    for e in forest.edges:
        j, p, c = e.joint, e.parent, e.child
        _, _, X_R, X_t = _relative(scene, state, j)
        eta_q, tau_q, eta_f, tau_f = _joint_derivatives(scene, state, j)
        if e.forward:
            Y_R, Y_t = X_R, X_t
        else:
            Y_R, Y_t = np.swapaxes(X_R, 1, 2), -np.einsum("lji,lj->li", X_R, X_t)
            flip = skew(Y_t)  # -[X_R^T X_t]_x
            eta_q, tau_q = -X_R @ eta_q, -np.swapaxes(X_R, 1, 2) @ tau_q + flip @ eta_q
            eta_f, tau_f = -X_R @ eta_f, -np.swapaxes(X_R, 1, 2) @ tau_f + flip @ eta_f
        carry = np.zeros((L, 6, 6))
        carry[:, :3, :3] = np.swapaxes(Y_R, 1, 2)
        carry[:, 3:, :3] = -R[:, p] @ skew(Y_t)
        carry[:, 3:, 3:] = np.eye(3)
        D[:, c] = carry @ D[:, p]
        q, f = layout.coordinates[j], layout.frames[j]
        f = slice(layout.n_x + f.start, layout.n_x + f.stop)
        D[:, c, :3, q] += eta_q
        D[:, c, 3:, q] += R[:, p] @ tau_q
        D[:, c, :3, f] += eta_f
        D[:, c, 3:, f] += R[:, p] @ tau_f
        R[:, c] = R[:, p] @ Y_R
        t[:, c] = np.einsum("lij,lj->li", R[:, p], Y_t) + t[:, p]
    M = state.shapes.shape[1]
    turned = -R[:, :, None] @ skew(state.shapes)[None]  # (L, P, M, 3, 3): d(mark) / d(omega)
    moves = np.concatenate([turned, np.broadcast_to(np.eye(3), turned.shape)], axis=-1)
    J = np.einsum("lpmik,lpkn->lpmin", moves, D)
    for p, (basis, sl) in enumerate(zip(layout.bases, layout.shape, strict=True)):
        J[:, p, :, :, layout.n_x + sl.start : layout.n_x + sl.stop] += R[:, p, None] @ basis
    J = J.reshape(L, P * M * 3, -1)
    return J[..., : layout.n_x], J[..., layout.n_x :]


def difference_jacobians(
    scene: Scene, forest: Forest, state: State, layout: Layout
) -> tuple[np.ndarray, np.ndarray]:
    """The same derivatives by central differences of :func:`predict` (steps :data:`FD_STEP` of
    each coordinate's scale, every load case at once)."""
    g_scale, x_scale = scales(scene, state, layout)
    L = len(state.R_root)
    columns = []
    for n, scale, which in ((layout.n_x, x_scale, "x"), (layout.n_g, g_scale, "g")):
        for k in range(n):
            h = FD_STEP * scale[k]
            moved = []
            for sign in (1.0, -1.0):
                dg, dx = np.zeros(layout.n_g), np.zeros((L, layout.n_x))
                if which == "x":
                    dx[:, k] = sign * h
                else:
                    dg[k] = sign * h
                moved.append(predict(scene, forest, retract(scene, state, layout, dg, dx)).reshape(L, -1))
            columns.append((moved[0] - moved[1]) / (2 * h))
    J = np.stack(columns, axis=-1)
    return J[..., : layout.n_x], J[..., layout.n_x :]


# ---------------------------------------------------------------------------------- the bound
@dataclass(frozen=True, eq=False)
class Bound:
    """The Cramer-Rao bound of one joint's reported quantities.

    Attributes
    ----------
    names : tuple of str
        ``location`` (mm), ``axis`` (unit vector, rad), as the type reports them.
    matrix : ndarray, shape (3 n, 3 n)
    """

    names: tuple[str, ...]
    matrix: np.ndarray

    def block(self, name: str) -> np.ndarray:
        i = self.names.index(name)
        return self.matrix[3 * i : 3 * i + 3, 3 * i : 3 * i + 3]


def _inverse(S: np.ndarray) -> np.ndarray:
    d = np.sqrt(np.diag(S))
    scaled = S / np.outer(d, d)
    if np.linalg.eigvalsh(scaled)[0] < SINGULAR_INFORMATION:
        raise ValueError("the reduced information is singular: the data do not determine the joints")
    return np.linalg.inv(scaled) / np.outer(d, d)


def _reported(scene: Scene, forest: Forest, one: State, j: int) -> dict[str, np.ndarray]:
    """Joint ``j``'s vectors in the reporting frame (``report_vectors``: location, axis) of a
    one-load-case state."""
    joint = scene.joints[j]
    R, t = poses(scene, forest, one)
    R_M, t_M, _, _ = _relative(scene, one, j)
    J1, o1, _, _ = one.frames[j]
    p1 = joint.parts[0]
    return report_vectors(_motion(scene, j), J1, o1, R_M[0], t_M[0], R[0, p1], t[0, p1], scene.near(joint))


def _in_parts(scene: Scene, one: State, j: int) -> dict[str, np.ndarray]:
    """Joint ``j``'s vectors in its parts' own part frames (``part_vectors``, each shape
    re-expressed in its part frame: location_1, axis_1, location_2, ...; no relative rotation)."""
    joint = scene.joints[j]
    J1, o1, J2, o2 = one.frames[j]
    (m1, V1), (m2, V2) = (part_frame(one.shapes[p]) for p in joint.parts)
    vectors = part_vectors(_motion(scene, j), V1.T @ J1, V1.T @ (o1 - m1), V2.T @ J2, V2.T @ (o2 - m2))
    return {k: v for k, v in vectors.items() if v.shape == (3,)}


def _vectors(scene: Scene, forest: Forest, one: State, j: int, frame: str) -> dict[str, np.ndarray]:
    return _reported(scene, forest, one, j) if frame == "report" else _in_parts(scene, one, j)


def bounds(
    scene: Scene, sigma_mm: float, root: str | None = None, difference: bool = False, frame: str = "report"
) -> dict[str, Bound]:
    """The together bound of every joint of ``scene`` (with one joint: the pairwise bound).

    ``difference``: the Jacobian by central differences instead of analytic (a check).

    The covariance of the global unknowns ``g`` and the reference load case's ``x_r`` follows
    from the elimination: ``cov(g) = S^-1``, ``cov(x_r, g) = -X_r S^-1``, ``cov(x_r) = H_rr^-1 +
    X_r S^-1 X_r^T`` (as ``hardpoints.likelihood._estimate._covariances``); the reported vectors'
    Jacobian over them is taken by central differences.
    """
    forest = spanning_forest(scene, root)
    state = true_state(scene, forest)
    layout = layout_of(scene, forest, state)
    A, B = (difference_jacobians if difference else jacobians)(scene, forest, state, layout)
    neq = normal_equations(np.zeros(A.shape[:2]), A / sigma_mm, B / sigma_mm)
    S, X = reduced_information(neq)
    C_gg = _inverse(S)
    ref = scene.reference
    X_r = X[ref]
    C_rg = -X_r @ C_gg
    C = np.block([[C_gg, C_rg.T], [C_rg, np.linalg.inv(neq.H_ll[ref]) + X_r @ C_gg @ X_r.T]])
    g_scale, x_scale = scales(scene, state, layout)
    steps = FD_STEP * np.concatenate([g_scale, x_scale])
    one = state.case(ref)
    deltas = np.concatenate([np.diag(steps), -np.diag(steps)])
    moved = [retract(scene, one, layout, d[: layout.n_g], d[None, layout.n_g :]) for d in deltas]
    n = len(steps)
    out = {}
    for j, joint in enumerate(scene.joints):
        values = np.array(
            [np.concatenate(list(_vectors(scene, forest, m, j, frame).values())) for m in moved]
        )
        G = ((values[:n] - values[n:]) / (2 * steps[:, None])).T
        out[joint.name] = Bound(tuple(_vectors(scene, forest, one, j, frame)), G @ C @ G.T)
    return out


def pairwise_bounds(scene: Scene, sigma_mm: float, frame: str = "report") -> dict[str, Bound]:
    """Each joint's bound from its two parts alone: :func:`bounds` of a mechanism of one joint."""
    return {j.name: bounds(scene.subset([j.name]), sigma_mm, frame=frame)[j.name] for j in scene.joints}


def package_bounds(scene: Scene, sigma_mm: float, frame: str = "report") -> dict[str, Bound]:
    """Each joint's pairwise bound by :func:`hardpoints.likelihood.cramer_rao_bound` (its analytic
    Jacobian), at the same truth: its ``covariance`` (``frame="report"``) or ``part_covariance``."""
    out = {}
    for joint in scene.joints:
        i1, i2 = joint.parts
        R_1_2, t_1_2 = relative_motion(scene.R[:, i1], scene.t[:, i1], scene.R[:, i2], scene.t[:, i2])
        pose_1 = (scene.R[:, i1], scene.t[:, i1])
        near = scene.near(joint)
        bound = cramer_rao_bound(joint.kind, scene.marks[[i1, i2]], *pose_1, R_1_2, t_1_2, joint.params,
                                 sigma_mm=sigma_mm, reference=scene.reference, near=near)  # fmt: skip
        covariance = bound.covariance if frame == "report" else bound.part_covariance
        keep = [k for k, name in enumerate(covariance.names) if name != "rotation_1_2"]
        rows = np.concatenate([np.arange(3 * k, 3 * k + 3) for k in keep])
        out[joint.name] = Bound(
            tuple(covariance.names[k] for k in keep), covariance.matrix[np.ix_(rows, rows)]
        )
    return out


# ---------------------------------------------------------------------------------- the Monte Carlo
@dataclass(frozen=True, eq=False)
class TogetherFit:
    """Both estimates of one draw, by :func:`together_fit`.

    Attributes
    ----------
    vectors : dict of str to dict of str to ndarray
        Each joint's reported vectors (location, axis: mm, unit), reporting frame, together.
    pairwise : dict of str to dict of str to ndarray
        The same of the pairwise estimates (``fit_joint``, from its closed-form start) it started from.
    cost : float
        ``sum ((predicted - measured) / sigma)^2``, together.
    unknowns : int
        The free unknowns (the gauge removed): global ones plus per-load-case ones.
    converged : bool
    """

    vectors: dict[str, dict[str, np.ndarray]]
    pairwise: dict[str, dict[str, np.ndarray]]
    cost: float
    unknowns: int
    converged: bool


def _named(params: Params) -> dict[str, np.ndarray]:
    vectors = {"location": params.location, "axis": params.axis, "axis2": params.axis2}
    return {name: v[0] for name, v in vectors.items() if v is not None}


def together_fit(scene: Scene, marks: np.ndarray, sigma_mm: float) -> TogetherFit:
    """The package's together estimate (:func:`hardpoints.likelihood.fit_mechanism`, from the
    pairwise fits, each axis reported nearest :meth:`Scene.near`) and the pairwise fits it started
    from, without covariances.

    Parameters
    ----------
    marks : ndarray, shape (L, P, M, 3), mm
        Every part's marks in every load case.

    Returns
    -------
    TogetherFit
    """
    joints = [
        IdealJoint(j.name, j.kind, (scene.parts[j.parts[0]], scene.parts[j.parts[1]])) for j in scene.joints
    ]
    near = {j.name: scene.near(j) for j in scene.joints}
    fit = fit_mechanism(marks, parts=scene.parts, joints=joints, sigma_mm=sigma_mm, reference=scene.reference,
                        near=near, covariances=False)  # fmt: skip
    vectors = {name: _named(joint.params) for name, joint in fit.joints.items()}
    pairwise = {name: _named(joint.start) for name, joint in fit.joints.items()}
    return TogetherFit(vectors, pairwise, fit.cost, marks.size - fit.dof, fit.converged)


def _error(estimate: np.ndarray, truth: np.ndarray, name: str) -> np.ndarray:
    """An estimate's error (3,): an axis (a line) with the truth's sign, in rad to first order."""
    if name.startswith("axis") and estimate @ truth < 0:
        estimate = -estimate
    return estimate - truth


def monte_carlo(scene: Scene, sigma_mm: float, draws: int, seed: int, title: str) -> list[str]:
    """Both estimators' errors over noise draws against their bounds, as lines of text.

    Per joint and reported vector: the bound (sqrt(trace)) and the RMSE (sqrt of the mean squared
    error over the draws) of the pairwise estimate (``fit_joint``) and of the together one
    (:func:`together_fit`), each RMSE over its bound, and the together RMSE over the pairwise one.
    """
    rng = np.random.default_rng(seed)
    exact = np.einsum("lpij,pmj->lpmi", scene.R, scene.marks) + scene.t[:, :, None]
    forest = spanning_forest(scene)
    one = true_state(scene, forest).case(scene.reference)
    truth = {joint.name: _reported(scene, forest, one, j) for j, joint in enumerate(scene.joints)}
    bound = {"pairwise": pairwise_bounds(scene, sigma_mm), "together": bounds(scene, sigma_mm)}
    squared = {(k, j.name, q): 0.0 for k in bound for j in scene.joints for q in truth[j.name]}
    converged = 0
    for _ in range(draws):
        marks = exact + rng.normal(scale=sigma_mm, size=exact.shape)
        fit = together_fit(scene, marks, sigma_mm)
        estimates = {"pairwise": fit.pairwise, "together": fit.vectors}
        converged += fit.converged
        for (kind, name, q), total in squared.items():
            squared[kind, name, q] = total + float(
                np.sum(_error(estimates[kind][name][q], truth[name][q], q) ** 2)
            )
    lines = [title, f"{'joint':<15} {'quantity':<14} {'pairwise bound':>14} {'RMSE':>9} {'RMSE/bound':>10} "
             f"{'together bound':>14} {'RMSE':>9} {'RMSE/bound':>10} {'RMSE ratio':>10}"]  # fmt: skip
    for joint in scene.joints:
        for q in truth[joint.name]:
            cells, rmse = [], {}
            for kind in bound:
                crb = _size(bound[kind][joint.name], q)
                rmse[kind] = np.sqrt(squared[kind, joint.name, q] / draws) * _UNITS[q][1]
                cells.append(f"{crb:>14.4f} {rmse[kind]:>9.4f} {rmse[kind] / crb:>10.3f}")
            ratio = rmse["together"] / rmse["pairwise"]
            lines.append(
                f"{joint.name:<15} {q + ' ' + _UNITS[q][0]:<14} {cells[0]} {cells[1]} {ratio:>10.3f}"
            )
    lines.append(f"together fit converged in {converged} of {draws} draws")
    return lines


def noise_scan(noises: Sequence[float], draws: int) -> list[str]:
    """The Monte Carlo (:func:`monte_carlo`) of the paper's 9 load cases at each of ``noises`` (mm),
    the same seed: the bound scales with the noise, so ``RMSE/bound`` at a smaller noise is the
    efficiency with proportionally more information (as many more repeated measurements), which an
    efficient estimator approaches 1 with; a ratio that stays above 1 would be the estimator's, one
    that falls to 1 the likelihood's curvature over the noise's reach."""
    scene = paper_scene()
    lines: list[str] = []
    for sigma in noises:
        title = f"the paper's 9 load cases (built-in mcpherson, hardpoints.sim), {sigma} mm, {draws} draws"
        lines += ([""] if lines else []) + monte_carlo(scene, sigma, draws, SEED, title)
    return lines


# ---------------------------------------------------------------------------------- the table
_UNITS = {"location": ("mm", 1.0), "axis": ("mrad", 1e3), "axis2": ("mrad", 1e3)}


def _size(bound: Bound, name: str) -> float:
    """sqrt(trace) of the blocks of ``name`` (in the parts' frames: of ``name_1`` and ``name_2``
    together), in the table's unit."""
    blocks = [n for n in bound.names if n == name or n.rpartition("_")[0] == name]
    return float(np.sqrt(sum(np.trace(bound.block(n)) for n in blocks))) * _UNITS[name][1]


def table(scene: Scene, sigma_mm: float, title: str) -> list[str]:
    """Per joint and reported vector: sqrt(trace) of the pairwise and the together bound in the
    reporting frame, their ratio, and the ratio in the parts' own frames."""
    report = pairwise_bounds(scene, sigma_mm), bounds(scene, sigma_mm)
    parts = pairwise_bounds(scene, sigma_mm, "parts"), bounds(scene, sigma_mm, frame="parts")
    lines = [title, f"{'joint':<15} {'quantity':<14} {'pairwise':>9} {'together':>9} {'ratio':>6} "
             f"{'ratio in parts':>14}"]  # fmt: skip
    for joint in scene.joints:
        for name in report[0][joint.name].names:
            a, b = (_size(bound[joint.name], name) for bound in report)
            c, d = (_size(bound[joint.name], name) for bound in parts)
            unit = f"{name} {_UNITS[name][0]}"
            lines.append(f"{joint.name:<15} {unit:<14} {a:>9.4f} {b:>9.4f} {b / a:>6.3f} {d / c:>14.3f}")
    return lines


def cases(positions: int = TRACKING_POSITIONS) -> list[tuple[str, Scene, float]]:
    """The cases: (title, scene, noise mm) of the corner of ``examples/pseudo_mcpherson``, the paper's
    9 load cases and the tracking-like grid."""
    tracking = tracking_scene(positions)
    return [
        (f"examples/pseudo_mcpherson corner (hardpoints.testing), 9 positions, {PAPER_NOISE_MM} mm",
         corner_scene(), PAPER_NOISE_MM),
        (f"the paper's 9 load cases (built-in mcpherson, hardpoints.sim), {PAPER_NOISE_MM} mm",
         paper_scene(), PAPER_NOISE_MM),
        (f"tracking-like grid (built-in mcpherson), {len(tracking.R)} small motions, {TRACKING_NOISE_MM} mm",
         tracking, TRACKING_NOISE_MM),
    ]  # fmt: skip


def sources(scene: Scene, sigma_mm: float, title: str) -> list[str]:
    """Where the gain comes from: each location's ratio (together over pairwise, sqrt(trace),
    reporting frame) when only some of the joints are solved together: the spindle's (the lower ball
    joints, one of them with the tie rod's outer joint, all three) or the steering rod's (its outer
    and inner joints). The joints are the corner's, in its order: the front and rear ball joints,
    the tie rod's outer and inner joints."""
    names = [j.name for j in scene.joints]
    pairwise = pairwise_bounds(scene, sigma_mm)
    lines = [title, f"{'solved together':<44}" + "".join(f" {n:>14}" for n in names)]
    front, rear, outer, inner = names
    for group in ([front, rear], [front, outer], [front, rear, outer], [outer, inner], names):
        together = bounds(scene.subset(group), sigma_mm)
        cells = "".join(
            f" {_size(together[n], 'location') / _size(pairwise[n], 'location'):>14.3f}"
            if n in group
            else f" {'-':>14}"
            for n in names
        )
        lines.append(f"{' + '.join(group) if len(group) < 4 else 'all four':<44}{cells}")
    return lines


def tables(positions: int = TRACKING_POSITIONS) -> list[str]:
    """Every case's table, as printed."""
    lines = [
        "Cramer-Rao bound at the truth, sqrt(trace), in the reporting frame, pairwise and together;",
        "ratio = together / pairwise; ratio in parts = the same ratio in the joint's parts' own frames",
    ]
    every = cases(positions)
    for title, scene, sigma in every:
        lines += ["", *table(scene, sigma, title)]
    lines += [
        "",
        "where the gain comes from: the location's ratio when only the joints named are solved together",
    ]
    for title, scene, sigma in every[:2]:
        lines += ["", *sources(scene, sigma, title)]
    return lines


def _relative_gap(a: np.ndarray, b: np.ndarray) -> float:
    """``max |a - b|`` over ``max |b|``."""
    return float(np.abs(a - b).max() / np.abs(b).max())


def _differences(a: dict[str, Bound], b: dict[str, Bound]) -> str:
    """The largest difference of two sets of bounds, relative to each matrix's largest entry, with
    its joint, and the largest of the other joints'."""
    gaps = sorted(((_relative_gap(a[k].matrix, b[k].matrix), k) for k in a), reverse=True)
    text = f"{gaps[0][0]:.1e} ({gaps[0][1]})"
    return text if len(gaps) == 1 else f"{text}, others at most {gaps[1][0]:.1e}"


def condition(scene: Scene, sigma_mm: float) -> float:
    """The condition number of the reduced information of ``scene``'s joints, scaled to a unit diagonal."""
    forest = spanning_forest(scene)
    state = true_state(scene, forest)
    A, B = jacobians(scene, forest, state, layout_of(scene, forest, state))
    S, _ = reduced_information(normal_equations(np.zeros(A.shape[:2]), A / sigma_mm, B / sigma_mm))
    d = np.sqrt(np.diag(S))
    values = np.linalg.eigvalsh(S / np.outer(d, d))
    return float(values[-1] / values[0])


def checks(scene: Scene, sigma_mm: float) -> list[str]:
    """The checks of the computation (see the module docstring), as lines of text."""
    forest = spanning_forest(scene)
    state = true_state(scene, forest)
    layout = layout_of(scene, forest, state)
    gap = np.abs(predict(scene, forest, state) - np.einsum("lpij,pmj->lpmi", scene.R, scene.marks)
                 - scene.t[:, :, None]).max()  # fmt: skip
    A, B = jacobians(scene, forest, state, layout)
    A_fd, B_fd = difference_jacobians(scene, forest, state, layout)
    jac = max(_relative_gap(A_fd, A), _relative_gap(B_fd, B))
    together = bounds(scene, sigma_mm)
    root = scene.parts[forest.roots[0]]
    other = "chassis" if root != "chassis" else scene.parts[forest.roots[0] - 1]
    pairwise = {f: _differences(pairwise_bounds(scene, sigma_mm, f), package_bounds(scene, sigma_mm, f))
                for f in ("report", "parts")}  # fmt: skip
    worst = max((condition(scene.subset([j.name]), sigma_mm), j.name) for j in scene.joints)
    return [
        f"the tree's marks at the truth against the simulated ones: largest gap {gap:.1e} mm",
        "pairwise bound against cramer_rao_bound, largest relative difference: reporting frame "
        f"{pairwise['report']}",
        f"  parts' frames {pairwise['parts']}",
        f"analytic Jacobian against central differences: largest relative difference {jac:.1e}",
        "together bound, central-difference Jacobian against analytic: largest relative difference "
        f"{_differences(bounds(scene, sigma_mm, difference=True), together)}",
        f"together bound, root {other} against root {root}: largest relative difference "
        f"{_differences(bounds(scene, sigma_mm, root=other), together)}",
        "condition of the reduced information (unit diagonal): pairwise at most "
        f"{worst[0]:.1e} ({worst[1]}), together {condition(scene, sigma_mm):.1e}",
    ]


def main(argv: Sequence[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--positions", type=int, default=TRACKING_POSITIONS, help="tracking-like positions")
    parser.add_argument("--checks", action="store_true", help="also print the checks of the computation")
    parser.add_argument("--monte-carlo", action="store_true", help="also the Monte Carlo (minutes)")
    parser.add_argument("--draws", type=int, default=DRAWS, help="Monte Carlo draws per case")
    parser.add_argument(
        "--noise-scan", type=str, default=None, metavar="MM,MM,...",
        help="only the Monte Carlo of the paper's 9 load cases at each of these noises (mm)",
    )  # fmt: skip
    args = parser.parse_args(argv)
    if args.noise_scan:
        print("\n".join(noise_scan([float(x) for x in args.noise_scan.split(",")], args.draws)))
        return
    print("\n".join(tables(args.positions)))
    if args.checks:
        for title, scene, sigma in cases(args.positions):
            print(f"\nchecks, {title}:")
            print("\n".join(checks(scene, sigma)))
    if args.monte_carlo:
        for title, scene, sigma in cases(args.positions)[:2]:
            print()
            print("\n".join(monte_carlo(scene, sigma, args.draws, SEED, f"{title}, {args.draws} draws")))


if __name__ == "__main__":
    main()
