"""The quasi-static solver: equilibrium of rigid bodies held by joints, bushings and springs.

Unknowns, per load case: the pose of every moving body and one Lagrange multiplier per
scalar joint constraint (a reaction force or moment). Equations: for every moving body, the
net force and the net moment about its reference point vanish; every constraint holds.

    Q_b(x) + J_b(x)^T lam = 0      (6 per moving body: N and N*mm)
    g(x) = s                       (one per scalar constraint: mm, or a dot product)

``Q`` collects bushings, springs and external loads, ``J = dg/dx`` is the constraint
Jacobian and ``J^T lam`` the joint reactions. Newton's method solves all load cases at once
(batched over the first axis). ``J`` and the stiffness block ``dQ/dx + d(J^T lam)/dx`` are
exact (closed forms, element by element: :func:`_stiffness`). The inputs are stepped from their
reference values (where the design position is nearly in equilibrium) when a full step does not
converge, each load case on its own count of steps; a load case that converges is not iterated
further, so it comes out as it would solved alone.

Poses: a body's pose ``(R, c)`` maps its design coordinates ``x0`` to
``x = R @ (x0 - o) + c``, with ``o`` the body's reference point in the design position.
Increments are ``c += dc`` and ``R = expm(skew(dtheta)) @ R``, so ``dx = dc + dtheta x (x - c)``.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass, replace
from dataclasses import fields as fields_of
from typing import Any

import numpy as np

from ..errors import HardpointsError
from ..geometry import cross, matrices_from_rotvecs, norms, rotvecs_from_matrices, skew
from ._joints import SIM_JOINT_TYPES
from ._model import BUSHING_LAWS, Bushing, Model

__all__ = [
    "Assembly",
    "Equilibrium",
    "SimulationError",
    "SimulationWarning",
    "assemble",
    "equilibrated_kkt",
    "bushing_deflections",
    "bushing_wrenches",
    "check_mobility",
    "residual_wrenches",
    "solve",
]

#: Convergence tolerances for loads up to 10 kN on bodies within 1 m of the origin: force N,
#: moment N*mm, length constraint mm, angular constraint (rad). Larger models scale them, see
#: :func:`_tolerances`.
TOLERANCES = {"force": 1e-8, "moment": 1e-6, "length": 1e-11, "angle": 1e-14}

#: From a given start (``solve``'s ``start``), Newton's stiffness is kept from one iteration to
#: the next (the constraint Jacobian is always the current one) while the largest residual, relative
#: to its tolerance, falls to below this fraction of the last iteration's; it is taken again
#: (:func:`_stiffness`) where it does not. A start that is a first-order prediction of the
#: equilibrium (a fit's trial step) then converges in a few iterations of one residual and one
#: linear solve each.
KEEP_STIFFNESS = 0.1
#: From a given start, a case whose largest residual relative to its tolerance has not fallen
#: tenfold in this many iterations fails there (it does not wait for ``max_iter``): a fit's trial
#: whose bushing is so stiff that the force residual stalls at round-off above the tolerance.
STALL = 6

#: Largest number of load steps :func:`solve` tries by default (1, 2, 4, ... up to this).
MAX_LOAD_STEPS = 32


class SimulationError(HardpointsError, RuntimeError):
    """The model cannot be solved: a free mode, redundant joints, or no convergence.

    Attributes
    ----------
    failed_load_cases : tuple of int
        For no convergence: the indices of the load cases that found no equilibrium; empty otherwise.
    """

    def __init__(self, message: str, failed_load_cases: Iterable[int] = ()) -> None:
        super().__init__(message)
        self.failed_load_cases = tuple(int(i) for i in failed_load_cases)


class SimulationWarning(UserWarning):
    """An equilibrium was found that no real suspension reaches (a spring in tension, a wheel
    steered beyond 45 degrees, a bushing turned beyond 30 degrees), or load cases were left out."""


# ------------------------------------------------------------------------------ assembly
@dataclass(frozen=True, eq=False)
class _Rows:
    """One kind of scalar constraint rows, vectorised: body indices and local vectors."""

    a: np.ndarray  # (k,) int
    b: np.ndarray  # (k,) int
    la: np.ndarray  # (k, 3) point or direction on a, local (relative to a's reference point)
    lb: np.ndarray  # (k, 3) point or direction on b, local
    normal: np.ndarray  # (k, 3) plane rows: normal fixed in a (design); unused otherwise
    target: np.ndarray  # (k,) design value
    drive: np.ndarray  # (k,) int: index of the input added to the target, or -1
    joint: np.ndarray  # (k,) int: index of the joint the row comes from


@dataclass(frozen=True, eq=False)
class Assembly:
    """The model compiled to index arrays: what the residual function reads.

    Attributes
    ----------
    bodies : tuple of str
        Body names, the ground (index 0) first.
    origin : ndarray, shape (N, 3), mm
        Reference point of every body in the design position.
    size : ndarray, shape (N,), mm
        A length scale of every body (used to weigh rotations against translations).
    inputs : tuple of str
        Names of the inputs, in the order of the ``inputs`` arrays given to :func:`solve`.
    """

    bodies: tuple[str, ...]
    origin: np.ndarray
    size: np.ndarray
    inputs: tuple[str, ...]
    joint_names: tuple[str, ...]
    coincide: _Rows
    perpendicular: _Rows
    plane: _Rows
    bushing_bodies: np.ndarray  # (kb, 2)
    bushing_local: np.ndarray  # (kb, 2, 3)
    bushing_axes: np.ndarray  # (kb, 3, 3) R_design_bushing
    bushing_stiffness: np.ndarray  # (kb, 6)
    bushing_intrinsic: np.ndarray  # (kb,) bool: the law is "intrinsic" (else "rotation_vector")
    spring_bodies: np.ndarray  # (ks, 2)
    spring_local: np.ndarray  # (ks, 2, 3)
    spring_rate: np.ndarray  # (ks,)
    spring_preload: np.ndarray  # (ks,)
    spring_length: np.ndarray  # (ks,)
    load_body: np.ndarray  # (kl,)
    load_local: np.ndarray  # (kl, 3)
    load_vector: np.ndarray  # (kl, 3)
    load_input: np.ndarray  # (kl,) int, -1 for a constant force

    @property
    def n_bodies(self) -> int:
        return len(self.bodies)

    @property
    def n_rows(self) -> int:
        return 3 * len(self.coincide.a) + len(self.perpendicular.a) + len(self.plane.a)

    def row_joints(self) -> np.ndarray:
        """(m,) index of the joint of every constraint row, in residual order."""
        return np.concatenate([np.repeat(self.coincide.joint, 3), self.perpendicular.joint, self.plane.joint])

    def row_is_angle(self) -> np.ndarray:
        """(m,) True for the dimensionless (direction) rows."""
        n3 = 3 * len(self.coincide.a)
        flags = np.zeros(self.n_rows, dtype=bool)
        flags[n3 : n3 + len(self.perpendicular.a)] = True
        return flags


#: The fields of an :class:`Assembly` that hold values (points, directions, stiffnesses, targets),
#: as against its structure (bodies, indices, laws): what :func:`stacked` stacks.
VALUE_FIELDS = (
    "bushing_local", "bushing_axes", "bushing_stiffness", "spring_local", "spring_rate", "spring_preload",
    "spring_length", "load_local", "load_vector",
)  # fmt: skip
#: The constraint rows of an :class:`Assembly`, and the fields of each that hold values.
ROW_KINDS = ("coincide", "perpendicular", "plane")
ROW_VALUE_FIELDS = ("la", "lb", "normal", "target")


def stacked(assemblies: Sequence[Assembly], repeat: int) -> Assembly:
    """Assemblies of one structure (the same model with other values) as one, for one batched residual.

    Every value field (:data:`VALUE_FIELDS` and the constraint rows' points, directions and targets)
    gets a leading batch dimension: assembly ``k``'s values, each repeated ``repeat`` times, so that
    batch entry ``k * repeat + l`` of :func:`_residual` is assembly ``k`` in state ``l``. The
    structure (bodies, reference points, indices, laws) is the first assembly's.

    Parameters
    ----------
    assemblies : sequence of Assembly, length M
        The same bodies, elements and rows (e.g. one model file with other numbers).
    repeat : int
        States per assembly (load cases).

    Returns
    -------
    Assembly
        To be given to :func:`_residual` with states of batch ``M * repeat`` only.
    """
    first = assemblies[0]

    def stack(values: list[np.ndarray]) -> np.ndarray:
        return np.repeat(np.stack(values), repeat, axis=0)

    def rows(name: str) -> _Rows:
        parts = [getattr(a, name) for a in assemblies]
        return replace(parts[0], **{f: stack([getattr(r, f) for r in parts]) for f in ROW_VALUE_FIELDS})

    values: dict[str, Any] = {name: stack([getattr(a, name) for a in assemblies]) for name in VALUE_FIELDS}
    values.update({name: rows(name) for name in ROW_KINDS})
    return replace(first, **values)


def _perpendiculars(axis: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Two unit vectors that make ``(axis, e1, e2)`` a right-handed orthonormal basis.

    ``e1`` is the global axis least aligned with ``axis``, its component along ``axis`` removed;
    ``e2 = axis x e1``. Written out for one vector: ``numpy.cross`` costs 10 us a call here.
    """
    k = int(np.argmin(np.abs(axis)))
    e1 = -axis[k] * axis  # e_k - (e_k . axis) axis
    e1[k] += 1.0
    e1 /= np.linalg.norm(e1)
    (a0, a1, a2), (b0, b1, b2) = axis, e1
    return e1, np.array([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0])


def _bushing_law(bushing: Bushing, source: str) -> str:
    """The bushing's law, checked: one of :data:`~hardpoints.sim.BUSHING_LAWS`."""
    if bushing.law not in BUSHING_LAWS:
        raise SimulationError(
            f"{source}: bushing {bushing.name!r} has the unknown law {bushing.law!r}; "
            f"choose one of {', '.join(map(repr, BUSHING_LAWS))}"
        )
    return bushing.law


def assemble(model: Model) -> Assembly:
    """Compile a model into the index arrays of the residual function."""
    names = model.body_names
    index = {name: i for i, name in enumerate(names)}
    points: dict[str, list[np.ndarray]] = {name: [] for name in names}
    for joint in model.joints:
        for body in joint.bodies:
            points[body].append(joint.centre)
    for bushing in model.bushings:
        for body in bushing.bodies:
            points[body].append(bushing.centre)
    for spring in model.springs:
        for body, point in zip(spring.bodies, spring.points):
            points[body].append(point)
    for load in model.loads:
        points[load.body].append(load.point)
    for rigid in model.bodies:
        points[rigid.name].extend(rigid.marks)
    # the mean of a body's points and their largest distance from it (at least 10 mm), 100 mm for a
    # body without points: np.mean's and np.linalg.norm's arithmetic, without their dispatch
    origin = np.zeros((len(names), 3))
    size = np.full(len(names), 100.0)
    for i, n in enumerate(names):
        if points[n]:
            held = np.array(points[n])
            origin[i] = np.add.reduce(held, axis=0) / len(held)
            size[i] = max(np.max(norms(held - origin[i])), 10.0)
    inputs = tuple(model.inputs)

    rows: dict[str, list[tuple]] = {"coincide": [], "perpendicular": [], "plane": []}
    for j, joint in enumerate(model.joints):
        a, b = index[joint.bodies[0]], index[joint.bodies[1]]
        la, lb = joint.centre - origin[a], joint.centre - origin[b]
        zero = np.zeros(3)
        kind = SIM_JOINT_TYPES[joint.type]
        if kind.shares_centre:
            rows["coincide"].append((a, b, la, lb, zero, 0.0, -1, j))
        if joint.axis is None:  # the global axes: what a joint without an axis locks, it locks about them
            axis, e1, e2 = np.eye(3)
        else:
            axis = joint.axis
            e1, e2 = _perpendiculars(axis)
        directions = {"axis": axis, "axis2": joint.axis2, "e1": e1, "e2": e2}
        for u, v in kind.perpendicular:
            rows["perpendicular"].append((a, b, directions[u], directions[v], zero, 0.0, -1, j))
        if kind.on_axis:
            rows["plane"].append((a, b, la, lb, e1, 0.0, -1, j))
            rows["plane"].append((a, b, la, lb, e2, 0.0, -1, j))
        if joint.drive is not None:
            rows["plane"].append((a, b, la, lb, axis, 0.0, inputs.index(joint.drive), j))

    def pack(entries: list[tuple]) -> _Rows:
        if not entries:
            e3 = np.zeros((0, 3))
            ei = np.zeros(0, dtype=int)
            return _Rows(ei, ei, e3, e3, e3, np.zeros(0), ei, ei)
        a, b, la, lb, normal, target, drive, joint = zip(*entries)
        return _Rows(
            np.array(a),
            np.array(b),
            np.array(la),
            np.array(lb),
            np.array(normal),
            np.array(target, dtype=float),
            np.array(drive),
            np.array(joint),
        )

    def pairs(items: tuple) -> np.ndarray:
        """(k, 2) body indices of elements that join two bodies."""
        return np.array([[index[body] for body in item.bodies] for item in items], dtype=int).reshape(-1, 2)

    bushing_bodies = pairs(model.bushings)
    springs = model.springs
    spring_bodies = pairs(springs)
    return Assembly(
        bodies=names,
        origin=origin,
        size=size,
        inputs=inputs,
        joint_names=tuple(j.name for j in model.joints),
        coincide=pack(rows["coincide"]),
        perpendicular=pack(rows["perpendicular"]),
        plane=pack(rows["plane"]),
        bushing_bodies=bushing_bodies,
        bushing_local=np.array(
            [[b.centre - origin[i] for i in pair] for b, pair in zip(model.bushings, bushing_bodies)]
        ).reshape(-1, 2, 3),
        bushing_axes=np.array([b.R_design_bushing for b in model.bushings]).reshape(-1, 3, 3),
        bushing_stiffness=np.array([b.stiffness for b in model.bushings]).reshape(-1, 6),
        bushing_intrinsic=np.array(
            [_bushing_law(b, model.source) == "intrinsic" for b in model.bushings], dtype=bool
        ),
        spring_bodies=spring_bodies,
        spring_local=np.array(
            [[p - origin[i] for p, i in zip(s.points, pair)] for s, pair in zip(springs, spring_bodies)]
        ).reshape(-1, 2, 3),
        spring_rate=np.array([s.rate for s in springs], dtype=float),
        spring_preload=np.array([s.preload for s in springs], dtype=float),
        spring_length=np.array([s.design_length for s in springs], dtype=float),
        load_body=np.array([index[load.body] for load in model.loads], dtype=int),
        load_local=np.array([load.point - origin[index[load.body]] for load in model.loads]).reshape(-1, 3),
        load_vector=np.array([load.vector for load in model.loads]).reshape(-1, 3),
        load_input=np.array(
            [inputs.index(load.input) if load.input else -1 for load in model.loads], dtype=int
        ),
    )


# ------------------------------------------------------------------------------ residual
def _carry(R: np.ndarray, c: np.ndarray, body: np.ndarray, local: np.ndarray) -> np.ndarray:
    """Current position (B, k, 3) of local points ``local`` (k, 3) or (B, k, 3) of bodies ``body`` (k,)."""
    return _turn(R, body, local) + c[:, body]


def _turn(R: np.ndarray, body: np.ndarray, local: np.ndarray) -> np.ndarray:
    """Current direction (B, k, 3) of design directions ``local`` (k, 3) or (B, k, 3) of bodies ``body``."""
    return np.einsum("bkij,kj->bki" if local.ndim == 2 else "bkij,bkj->bki", R[:, body], local)


def _take(inputs: np.ndarray, index: np.ndarray, default: float) -> np.ndarray:
    """Input values (B, k) of the inputs ``index`` (k,), ``default`` where the index is -1."""
    padded = np.concatenate([inputs, np.full((len(inputs), 1), default)], axis=1)
    return padded[:, index]


def _scatter(values: np.ndarray, index: np.ndarray, n: int) -> np.ndarray:
    """Sum ``values`` (B, k, ...) into the ``n`` slots ``index`` (k,) names: (B, n, ...).

    A product with the (n, k) incidence matrix: ``np.add.at``'s sum, without its per-element cost.
    """
    incidence = (np.arange(n)[:, None] == index[None, :]).astype(float)
    flat = values.reshape(*values.shape[:2], -1)
    return (incidence @ flat).reshape(values.shape[0], n, *values.shape[2:])


def bushing_deflections(
    asm: Assembly, R: np.ndarray, c: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Deflection of every bushing, in the axes its stiffness acts in (``docs/simulator.md``).

    With ``A`` the design bushing axes, ``x_a``, ``x_b`` the centre carried by the outer (a) and
    the inner (b) sleeve's body and ``phi = log(A^T R_a^T R_b A)`` the relative rotation vector:

    - ``"rotation_vector"``: the axes are the outer sleeve's, ``R_a A``; the translation is
      ``u = (R_a A)^T (x_b - x_a)``;
    - ``"intrinsic"``: the axes are the mid-frame's, ``R_m = R_a A exp(phi / 2)``; ``(u, phi)`` is the
      SE(3) logarithm of the inner sleeve's frame ``(R_b A, x_b)`` relative to the outer one's
      ``(R_a A, x_a)``, whose translation is ``V(phi)^-1 (R_a A)^T (x_b - x_a) = S(phi)^-1 R_m^T (x_b - x_a)``
      (``V`` the left Jacobian of SO(3), ``V(phi) = exp(phi / 2) S(phi)``: :func:`_se3_translation`).

    Parameters
    ----------
    R : ndarray, shape (B, N, 3, 3)
    c : ndarray, shape (B, N, 3), mm

    Returns
    -------
    u : ndarray, shape (B, kb, 3), mm
        Translation of the inner sleeve relative to the outer one, in the axes below
        (axial, radial 1, radial 2).
    phi : ndarray, shape (B, kb, 3), rad
        Rotation vector of the inner sleeve relative to the outer one, in the bushing axes: the
        same components in the outer sleeve's, the inner sleeve's and the mid-frame's axes (a
        rotation leaves its own axis unchanged).
    R_g_bushing : ndarray, shape (B, kb, 3, 3)
        The axes the stiffness acts in, in the global frame: ``R_a A`` or ``R_m``.
    """
    return _deflections(asm, R, c)[:3]


def _deflections(
    asm: Assembly, R: np.ndarray, c: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """:func:`bushing_deflections`, and the centres carried by the outer and the inner sleeve's body
    ``x_a``, ``x_b`` (B, kb, 3) mm."""
    a, b = asm.bushing_bodies[:, 0], asm.bushing_bodies[:, 1]
    xa = _carry(R, c, a, asm.bushing_local[..., 0, :])
    xb = _carry(R, c, b, asm.bushing_local[..., 1, :])
    R_g_outer = R[:, a] @ asm.bushing_axes
    u = np.einsum("bkji,bkj->bki", R_g_outer, xb - xa)
    phi = rotvecs_from_matrices(np.swapaxes(R_g_outer, -1, -2) @ R[:, b] @ asm.bushing_axes)
    if not asm.bushing_intrinsic.any():
        return u, phi, R_g_outer, xa, xb
    half = matrices_from_rotvecs(0.5 * phi)  # (B, kb, 3, 3): the outer sleeve's axes to the mid-frame's
    mid = np.einsum("bkji,bkj->bki", half, u)  # R_m^T (x_b - x_a)
    intrinsic = asm.bushing_intrinsic[None, :, None]
    u = np.where(intrinsic, _se3_translation(phi, mid), u)
    R_g_bushing = np.where(intrinsic[..., None], R_g_outer @ half, R_g_outer)
    return u, phi, R_g_bushing, xa, xb


def _se3_translation(phi: np.ndarray, w: np.ndarray) -> np.ndarray:
    """``S(phi)^-1 w``: the translation of an SE(3) logarithm from the mid-frame's translation.

    The left Jacobian of SO(3) factors as ``V(phi) = exp(phi / 2) S(phi)`` with the symmetric
    ``S = alpha I + (1 - alpha) n n^T``, ``n = phi / t``, ``alpha = sin(t/2) / (t/2)``, ``t = |phi|``
    (both sides reduce to ``sin t / t I + (1 - sin t / t) n n^T + (1 - cos t) / t [n]x``), so
    ``V^-1 v = S^-1 exp(-phi / 2) v`` and ``S^-1 w = w / alpha + (1 - 1 / alpha) (n . w) n``.

    Parameters
    ----------
    phi : ndarray, shape (..., 3), rad
    w : ndarray, shape (..., 3), mm
        The translation in the mid-frame's axes.

    Returns
    -------
    ndarray, shape (..., 3), mm
    """
    t = np.linalg.norm(phi, axis=-1)
    half = 0.5 * t
    small = t < 1e-3
    # 1 / alpha = x / sin x (x = t/2) = 1 + x^2/6 + 7 x^4/360 + ...; c = (1 - 1/alpha) / t^2
    safe = np.where(small, 1.0, half)
    inverse_alpha = np.where(small, 1.0 + t**2 / 24.0, safe / np.sin(safe))
    c = np.where(small, -1.0 / 24.0 - 7.0 * t**2 / 5760.0, (1.0 - inverse_alpha) / np.where(small, 1.0, t**2))
    along = np.einsum("...i,...i->...", phi, w)
    return inverse_alpha[..., None] * w + (c * along)[..., None] * phi


def _element_wrenches(asm: Assembly, R: np.ndarray, c: np.ndarray, inputs: np.ndarray) -> np.ndarray:
    """Net force (N) and moment about the reference point (N*mm) of every element on every body.

    Returns
    -------
    ndarray, shape (B, N, 6)
    """
    wrenches, bodies = [], []  # (B, k, 6) each, on bodies (k,): summed into the bodies at the end
    if len(asm.load_body):
        p = _carry(R, c, asm.load_body, asm.load_local)
        scale = _take(inputs, asm.load_input, default=1.0)
        force = scale[..., None] * asm.load_vector
        arm = p - c[:, asm.load_body]
        wrenches.append(np.concatenate([force, cross(arm, force)], axis=-1))
        bodies.append(asm.load_body)
    if len(asm.spring_bodies):
        a, b = asm.spring_bodies[:, 0], asm.spring_bodies[:, 1]
        pa = _carry(R, c, a, asm.spring_local[..., 0, :])
        pb = _carry(R, c, b, asm.spring_local[..., 1, :])
        d = pb - pa
        length = norms(d)
        compression = asm.spring_preload + asm.spring_rate * (asm.spring_length - length)
        on_b = (compression / length)[..., None] * d
        wrenches += [
            np.concatenate([on_b, cross(pb - c[:, b], on_b)], axis=-1),
            np.concatenate([-on_b, cross(pa - c[:, a], -on_b)], axis=-1),
        ]
        bodies += [b, a]
    if len(asm.bushing_bodies):
        a, b = asm.bushing_bodies[:, 0], asm.bushing_bodies[:, 1]
        force_b, moment_b, at = bushing_wrenches(asm, R, c)
        wrenches += [
            np.concatenate([force_b, cross(at - c[:, b], force_b) + moment_b], -1),
            np.concatenate([-force_b, cross(at - c[:, a], -force_b) - moment_b], -1),
        ]
        bodies += [b, a]
    if not wrenches:
        return np.zeros((R.shape[0], asm.n_bodies, 6))
    return _scatter(np.concatenate(wrenches, axis=1), np.concatenate(bodies), asm.n_bodies)


def bushing_wrenches(
    asm: Assembly, R: np.ndarray, c: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The force and moment every bushing puts on its inner sleeve's body, and where the force acts.

    The stiffness acts on the deflection in the axes :func:`bushing_deflections` returns; the
    outer sleeve's body receives the opposite force at the same point and the opposite moment, so
    the pair is in equilibrium by itself.

    Parameters
    ----------
    R : ndarray, shape (B, N, 3, 3)
    c : ndarray, shape (B, N, 3), mm

    Returns
    -------
    force_b : ndarray, shape (B, kb, 3), N
        ``-R_g_bushing diag(k_axial, k_radial, k_radial) u``, global frame.
    moment_b : ndarray, shape (B, kb, 3), N*mm
        ``-R_g_bushing diag(k_torsional, k_conical, k_conical) phi``, global frame.
    at : ndarray, shape (B, kb, 3), mm
        The force's point: the inner sleeve's centre ``x_b`` (``"rotation_vector"``) or the
        mid-point ``(x_a + x_b) / 2`` (``"intrinsic"``).
    """
    u, phi, R_g_bushing, xa, xb = _deflections(asm, R, c)
    intrinsic = asm.bushing_intrinsic
    at = np.where(intrinsic[None, :, None], 0.5 * (xa + xb), xb) if intrinsic.any() else xb
    force_b = -np.einsum("bkij,bkj->bki", R_g_bushing, asm.bushing_stiffness[..., :3] * u)
    moment_b = -np.einsum("bkij,bkj->bki", R_g_bushing, asm.bushing_stiffness[..., 3:] * phi)
    return force_b, moment_b, at


def _constraints(
    asm: Assembly, R: np.ndarray, c: np.ndarray, inputs: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Constraint values and their Jacobian.

    Returns
    -------
    g : ndarray, shape (B, m)
        Constraint violation: mm for point rows, a dot product for direction rows.
    J : ndarray, shape (B, m, N, 6)
        Derivative of ``g`` with respect to ``(dc, dtheta)`` of every body.
    """
    batch, n = R.shape[0], asm.n_bodies
    g = np.zeros((batch, asm.n_rows))
    J = np.zeros((batch, asm.n_rows, n, 6))
    row = 0
    rc = asm.coincide
    k = len(rc.a)
    if k:
        pa, pb = _carry(R, c, rc.a, rc.la), _carry(R, c, rc.b, rc.lb)
        g[:, : 3 * k] = (pb - pa).reshape(batch, -1)
        rows = np.arange(3 * k)
        J[:, rows, np.repeat(rc.b, 3)] = _point_jacobian(pb - c[:, rc.b]).reshape(batch, 3 * k, 6)
        J[:, rows, np.repeat(rc.a, 3)] = -_point_jacobian(pa - c[:, rc.a]).reshape(batch, 3 * k, 6)
        row = 3 * k
    rp = asm.perpendicular
    k = len(rp.a)
    if k:
        da, db = _turn(R, rp.a, rp.la), _turn(R, rp.b, rp.lb)
        rows = np.arange(row, row + k)
        g[:, rows] = np.einsum("bki,bki->bk", da, db) - rp.target
        turn = cross(da, db)
        J[:, rows, rp.a, 3:] = turn
        J[:, rows, rp.b, 3:] = -turn
        row += k
    rq = asm.plane
    k = len(rq.a)
    if k:
        pa, pb = _carry(R, c, rq.a, rq.la), _carry(R, c, rq.b, rq.lb)
        normal = _turn(R, rq.a, rq.normal)
        rows = np.arange(row, row + k)
        target = rq.target + _take(inputs, rq.drive, default=0.0)
        gap = pb - pa
        g[:, rows] = np.einsum("bki,bki->bk", gap, normal) - target
        J[:, rows, rq.b, :3] = normal
        J[:, rows, rq.b, 3:] = cross(pb - c[:, rq.b], normal)
        J[:, rows, rq.a, :3] = -normal
        J[:, rows, rq.a, 3:] = -cross(pa - c[:, rq.a], normal) + cross(normal, gap)
    return g, J


def _residual(
    asm: Assembly, R: np.ndarray, c: np.ndarray, lam: np.ndarray, inputs: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Equilibrium residual of the moving bodies (B, N-1, 6), constraints g (B, m), J (B, m, N-1, 6)."""
    g, J = _constraints(asm, R, c, inputs)
    J = J[:, :, 1:]
    wrench = _element_wrenches(asm, R, c, inputs)[:, 1:] + np.einsum("bmnk,bm->bnk", J, lam)
    return wrench, g, J


def _perturbed(R: np.ndarray, c: np.ndarray, dq: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Apply increments ``dq`` (B, N-1, 6) = (dc, dtheta) to the moving bodies."""
    R = R.copy()
    c = c.copy()
    c[:, 1:] += dq[..., :3]
    R[:, 1:] = matrices_from_rotvecs(dq[..., 3:]) @ R[:, 1:]
    return R, c


#: Below this angle (rad) the coefficients of the rotation Jacobians and of the SE(3) translation's
#: derivative are taken from their series (the closed forms cancel as the angle falls): at it both
#: are within 1e-12 of 50-digit values, relative, but ``c'/t`` of
#: :func:`_se3_translation_derivative`'s closed form within 1e-8 (it enters times ``|phi|^2``).
SERIES_ANGLE = 0.05


def _inverse_left_jacobian(phi: np.ndarray) -> np.ndarray:
    """The inverse left Jacobian of SO(3): ``log(exp(e) exp(phi)) = phi + Jl^-1(phi) e`` to first order.

    ``Jl^-1 = I - [phi]x / 2 + beta [phi]x^2``, ``beta = 1/t^2 - (1 + cos t) / (2 t sin t)``, ``t = |phi|``.

    Parameters
    ----------
    phi : ndarray, shape (..., 3), rad

    Returns
    -------
    ndarray, shape (..., 3, 3)
    """
    t = np.linalg.norm(phi, axis=-1)
    small = t < SERIES_ANGLE
    s = np.where(small, 1.0, t)
    t2 = t**2
    beta = np.where(
        small,
        1 / 12 + t2 / 720 + t2**2 / 30240 + t2**3 / 1209600,
        1 / s**2 - (1 + np.cos(s)) / (2 * s * np.sin(s)),
    )
    P = skew(phi)
    return np.eye(3) - 0.5 * P + beta[..., None, None] * (P @ P)


def _half_right_jacobian(phi: np.ndarray) -> np.ndarray:
    """The right Jacobian of SO(3) at ``phi / 2``: ``exp((phi + d) / 2) = exp(phi / 2) exp(Jr d / 2)``.

    ``Jr(x) = I - (1 - cos s) / s^2 [x]x + (s - sin s) / s^3 [x]x^2``, ``x = phi / 2``, ``s = |x|``.

    Parameters
    ----------
    phi : ndarray, shape (..., 3), rad

    Returns
    -------
    ndarray, shape (..., 3, 3)
    """
    t = np.linalg.norm(phi, axis=-1)
    small = t < SERIES_ANGLE
    h, h2 = 0.5 * np.where(small, 1.0, t), 0.25 * t**2  # the half angle (where not small), its square
    first = np.where(small, 0.5 - h2 / 24 + h2**2 / 720, (1 - np.cos(h)) / h**2)
    second = np.where(small, 1 / 6 - h2 / 120 + h2**2 / 5040, (h - np.sin(h)) / h**3)
    P = skew(phi)
    return np.eye(3) - (0.5 * first)[..., None, None] * P + (0.25 * second)[..., None, None] * (P @ P)


def _se3_translation_derivative(phi: np.ndarray, w: np.ndarray) -> np.ndarray:
    """The derivative of :func:`_se3_translation`'s ``S(phi)^-1 w`` with respect to ``phi`` (``w`` held).

    With ``S^-1 w = a(t) w + c(t) (phi . w) phi`` (``a = 1 / alpha``, ``c = (1 - a) / t^2``), it is
    ``(a'/t) w phi^T + (c'/t) (phi . w) phi phi^T + c (phi w^T + (phi . w) I)``, where
    ``a'/t = (sin x - x cos x) / (4 x sin^2 x)`` (``x = t / 2``) and ``c'/t = -(a'/t + 2 c) / t^2``.

    Parameters
    ----------
    phi : ndarray, shape (..., 3), rad
    w : ndarray, shape (..., 3), mm

    Returns
    -------
    ndarray, shape (..., 3, 3), mm/rad
    """
    t = np.linalg.norm(phi, axis=-1)
    small = t < SERIES_ANGLE
    t2 = t**2
    x = np.where(small, 1.0, 0.5 * t)
    a = x / np.sin(x)
    c = np.where(
        small,
        -1 / 24 - 7 * t2 / 5760 - 31 * t2**2 / 967680 - 127 * t2**3 / 154828800,
        (1 - a) / np.where(small, 1.0, t2),
    )
    da = np.where(
        small,
        1 / 12 + 7 * t2 / 1440 + 31 * t2**2 / 161280 + 127 * t2**3 / 19353600,
        (np.sin(x) - x * np.cos(x)) / (4 * x * np.sin(x) ** 2),
    )
    dc = np.where(
        small, -7 / 2880 - 31 * t2 / 241920 - 127 * t2**2 / 25804800, -(da + 2 * c) / np.where(small, 1.0, t2)
    )
    along = np.einsum("...i,...i->...", phi, w)
    outer = phi[..., :, None]
    return (
        da[..., None, None] * w[..., :, None] * outer.swapaxes(-1, -2)
        + (dc * along)[..., None, None] * outer * outer.swapaxes(-1, -2)
        + c[..., None, None] * (outer * w[..., None, :] + along[..., None, None] * np.eye(3))
    )


def _point_jacobian(arm: np.ndarray) -> np.ndarray:
    """``[I, -[arm]x]`` (..., 3, 6): the motion of a point at ``arm`` (mm) from its body's reference
    point per increment ``(dc, dtheta)`` of the body (:func:`_perturbed`).

    Its entries picked from ``(-arm, arm, 0, 1)`` in one ``take`` (as :func:`~hardpoints.geometry.skew`
    does), not an identity and a skew matrix made and joined.
    """
    signed = np.zeros((*arm.shape[:-1], 8))
    np.negative(arm, out=signed[..., :3])
    signed[..., 3:6] = arm
    signed[..., 7] = 1.0
    return signed.take(_POINT_ENTRIES, axis=-1).reshape(*arm.shape[:-1], 3, 6)


#: Where each entry of ``[I, -[v]x]`` (row by row) is in ``(-v, v, 0, 1)``: :func:`_point_jacobian`.
_POINT_ENTRIES = np.array([7, 6, 6, 6, 5, 1, 6, 7, 6, 2, 6, 3, 6, 6, 7, 4, 0, 6])


def _turn_jacobian(matrix: np.ndarray) -> np.ndarray:
    """``[0, matrix]`` (..., 3, 6): a derivative that only a body's rotation increment moves."""
    return np.concatenate([np.zeros_like(matrix), matrix], axis=-1)


@dataclass(frozen=True, eq=False)
class _Pairs:
    """Elements that put a force ``F`` and a moment ``m`` on body ``b`` and the opposite on body ``a``,
    with the derivatives of the force, the moment and the forces' points (:func:`_pair_stiffness`).

    ``D*`` arrays, shape (B, k, 2, 3, 6): the derivative with respect to ``(dc, dtheta)`` of body
    ``a`` (index 0) and of body ``b`` (index 1); N/mm and N/rad, N*mm/mm and N*mm/rad, mm/mm and mm/rad.
    """

    a: np.ndarray  # (k,) int
    b: np.ndarray  # (k,) int
    force: np.ndarray  # (B, k, 3) N, on b
    at_a: np.ndarray  # (B, k, 3) mm: where -force acts on a
    at_b: np.ndarray  # (B, k, 3) mm: where force acts on b
    d_force: np.ndarray
    d_moment: np.ndarray  # of the free moment on b (N*mm), -moment on a
    d_at_a: np.ndarray
    d_at_b: np.ndarray


def _pair_stiffness(pairs: _Pairs, c: np.ndarray) -> np.ndarray:
    """The elements' derivative blocks of the wrench on each of their two bodies.

    The wrench on body ``j`` is ``(F_j, (p_j - c_j) x F_j + m_j)``; its derivative with respect to
    body ``i``'s increment is ``(dF_j, -[F_j]x (dp_j - delta_ij dc) + [p_j - c_j]x dF_j + dm_j)``.

    Parameters
    ----------
    pairs : _Pairs
    c : ndarray, shape (B, N, 3), mm

    Returns
    -------
    ndarray, shape (B, k, 2, 2, 6, 6)
        Block ``[:, e, j, i]``: the wrench on body ``(a, b)[j]`` per increment of ``(a, b)[i]``.
    """
    select = np.zeros((2, 3, 6))
    select[1, :, :3] = np.eye(3)  # d(c_b)/d(q_i): the wrench on b is about c_b
    sides = []
    for sign, force, at, d_at, body in (
        (-1.0, -pairs.force, pairs.at_a, pairs.d_at_a, pairs.a),
        (1.0, pairs.force, pairs.at_b, pairs.d_at_b, pairs.b),
    ):
        own = select if sign > 0 else select[::-1]  # the reference point's own body: a or b
        d_force = sign * pairs.d_force
        arm = skew(at - c[:, body])[:, :, None]
        moment = -skew(force)[:, :, None] @ (d_at - own) + arm @ d_force + sign * pairs.d_moment
        sides.append(np.concatenate([d_force, moment], axis=-2))
    return np.stack(sides, axis=2)


def _load_pairs(asm: Assembly, R: np.ndarray, c: np.ndarray, inputs: np.ndarray) -> _Pairs:
    """Loads as :class:`_Pairs` on (ground, their body): a fixed global force at a carried point.

    Parameters
    ----------
    asm : Assembly
    R : ndarray, shape (B, N, 3, 3)
    c : ndarray, shape (B, N, 3), mm
    inputs : ndarray, shape (B, n_inputs)

    Returns
    -------
    _Pairs
        One per load (kl).
    """
    body = asm.load_body
    p = _carry(R, c, body, asm.load_local)
    force = _take(inputs, asm.load_input, default=1.0)[..., None] * asm.load_vector
    zero = np.zeros((*p.shape[:2], 2, 3, 6))
    d_at = zero.copy()
    d_at[:, :, 1] = _point_jacobian(p - c[:, body])
    return _Pairs(np.zeros_like(body), body, force, p, p, zero, zero, zero, d_at)


def _two_points(
    R: np.ndarray, c: np.ndarray, a: np.ndarray, b: np.ndarray, la: np.ndarray, lb: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Points carried by bodies ``a`` and ``b`` (B, k, 3) mm and their motions (B, k, 2, 3, 6):
    each moves with its own body only."""
    pa, pb = _carry(R, c, a, la), _carry(R, c, b, lb)
    d_pa = np.zeros((*pa.shape[:2], 2, 3, 6))
    d_pb = d_pa.copy()
    d_pa[:, :, 0] = _point_jacobian(pa - c[:, a])
    d_pb[:, :, 1] = _point_jacobian(pb - c[:, b])
    return pa, pb, d_pa, d_pb


def _spring_pairs(asm: Assembly, R: np.ndarray, c: np.ndarray) -> _Pairs:
    """Coil springs as :class:`_Pairs`: ``F = f(L) d`` along ``d = p_b - p_a``, ``f = compression / L``,
    of derivative ``dF = (f (I - n n^T) - k n n^T) dd``, ``n = d / L``, ``k`` the rate.

    Parameters
    ----------
    asm : Assembly
    R : ndarray, shape (B, N, 3, 3)
    c : ndarray, shape (B, N, 3), mm

    Returns
    -------
    _Pairs
        One per spring (ks).
    """
    a, b = asm.spring_bodies[:, 0], asm.spring_bodies[:, 1]
    pa, pb, d_pa, d_pb = _two_points(R, c, a, b, asm.spring_local[..., 0, :], asm.spring_local[..., 1, :])
    d = pb - pa
    length = np.linalg.norm(d, axis=-1)
    f = (asm.spring_preload + asm.spring_rate * (asm.spring_length - length)) / length
    n = d / length[..., None]
    nn = n[..., :, None] * n[..., None, :]
    rate = np.broadcast_to(asm.spring_rate, f.shape)
    tangent = f[..., None, None] * (np.eye(3) - nn) - rate[..., None, None] * nn
    d_force = tangent[:, :, None] @ (d_pb - d_pa)
    return _Pairs(a, b, f[..., None] * d, pa, pb, d_force, np.zeros_like(d_force), d_pa, d_pb)


def _bushing_pairs(asm: Assembly, R: np.ndarray, c: np.ndarray) -> _Pairs:
    """Bushings as :class:`_Pairs`, under either law (:func:`bushing_deflections`).

    With ``G = R_a A``, ``d = x_b - x_a`` and ``phi = log(G^T R_b A)``: ``dphi = Jl^-1(phi) G^T
    (dtheta_b - dtheta_a)`` (:func:`_inverse_left_jacobian`). ``"rotation_vector"``: ``u = G^T d``,
    ``du = G^T (dd + [d]x dtheta_a)``; ``F = -G K_u u``, ``m = -G K_phi phi``, at ``x_b``.
    ``"intrinsic"``: ``R_m = G exp(phi / 2)`` turns by ``dtheta_a`` and, on the right, by
    ``omega = Jr(phi / 2) dphi / 2`` (:func:`_half_right_jacobian`); ``w = R_m^T d``,
    ``dw = R_m^T (dd + [d]x dtheta_a) + [w]x omega``; ``u = S^-1(phi) w`` (:func:`_se3_translation`,
    :func:`_se3_translation_derivative`); ``F = -R_m K_u u``, ``m = -R_m K_phi phi``, at
    ``(x_a + x_b) / 2``. In both, ``d(-R k) = -[-R k]x dtheta_a + R [k]x omega - R dk`` (``omega = 0``
    for ``G``).

    Parameters
    ----------
    asm : Assembly
    R : ndarray, shape (B, N, 3, 3)
    c : ndarray, shape (B, N, 3), mm

    Returns
    -------
    _Pairs
        One per bushing (kb).
    """
    a, b = asm.bushing_bodies[:, 0], asm.bushing_bodies[:, 1]
    xa, xb, d_xa, d_xb = _two_points(R, c, a, b, asm.bushing_local[..., 0, :], asm.bushing_local[..., 1, :])
    d = xb - xa
    G = R[:, a] @ asm.bushing_axes
    Gt = np.swapaxes(G, -1, -2)
    phi = rotvecs_from_matrices(Gt @ R[:, b] @ asm.bushing_axes)
    turn_b = _inverse_left_jacobian(phi) @ Gt
    d_phi = np.stack([_turn_jacobian(-turn_b), _turn_jacobian(turn_b)], axis=2)  # (B, kb, 2, 3, 6)
    d_d = d_xb - d_xa
    d_d[:, :, 0] += _turn_jacobian(skew(d))  # the frame G turns with body a: + [d]x dtheta_a
    k_u, k_phi = asm.bushing_stiffness[..., :3], asm.bushing_stiffness[..., 3:]
    u = np.einsum("bkji,bkj->bki", G, d)
    frame = G
    d_u = Gt[:, :, None] @ d_d
    at, d_at = xb, d_xb
    intrinsic = asm.bushing_intrinsic
    if intrinsic.any():
        half = matrices_from_rotvecs(0.5 * phi)
        Rm = G @ half
        Rmt = np.swapaxes(Rm, -1, -2)
        w = np.einsum("bkji,bkj->bki", Rm, d)
        omega = 0.5 * _half_right_jacobian(phi)[:, :, None] @ d_phi
        d_w = Rmt[:, :, None] @ d_d + skew(w)[:, :, None] @ omega
        S_inv = _se3_translation(phi[..., None, :], np.eye(3))  # columns S^-1 e_j (S is symmetric)
        d_u_mid = S_inv[:, :, None] @ d_w + _se3_translation_derivative(phi, w)[:, :, None] @ d_phi
        u_mid = _se3_translation(phi, w)
        mid = 0.5 * (xa + xb)
        which = intrinsic[None, :, None]
        u = np.where(which, u_mid, u)
        frame = np.where(which[..., None], Rm, G)
        d_u = np.where(which[..., None, None], d_u_mid, d_u)
        at = np.where(which, mid, xb)
        d_at = np.where(which[..., None, None], 0.5 * (d_xa + d_xb), d_xb)
    force = -np.einsum("bkij,bkj->bki", frame, k_u * u)
    moment = -np.einsum("bkij,bkj->bki", frame, k_phi * phi)
    frame_k = frame[:, :, None]
    d_force = -(frame_k * k_u[..., None, None, :]) @ d_u
    d_moment = -(frame_k * k_phi[..., None, None, :]) @ d_phi
    d_force[:, :, 0, :, 3:] -= skew(force)  # the frame turns with body a
    d_moment[:, :, 0, :, 3:] -= skew(moment)
    if intrinsic.any():  # and the mid-frame with omega
        which = intrinsic[None, :, None, None, None]
        d_force += np.where(which, Rm[:, :, None] @ skew(k_u * u)[:, :, None] @ omega, 0.0)
        d_moment += np.where(which, Rm[:, :, None] @ skew(k_phi * phi)[:, :, None] @ omega, 0.0)
    return _Pairs(a, b, force, at, at, d_force, d_moment, d_at, d_at)


def _constraint_pairs(asm: Assembly, R: np.ndarray, c: np.ndarray, lam: np.ndarray) -> list[_Pairs]:
    """The reactions ``J^T lam`` of the constraint rows (:func:`_constraints`) as :class:`_Pairs`.

    A coincident point's three rows are the force ``lam`` on b at ``p_b`` and ``-lam`` on a at
    ``p_a``; a perpendicular row the moment ``-lam (d_a x d_b)`` on b, whose derivative is
    ``-lam ([d_b]x [d_a]x dtheta_a - [d_a]x [d_b]x dtheta_b)``; a point-in-plane row (a drive's too:
    its input moves the target only) the force ``lam n`` on b and ``-lam n`` on a, both at ``p_b``,
    the normal ``n`` turning with a.

    Parameters
    ----------
    asm : Assembly
    R : ndarray, shape (B, N, 3, 3)
    c : ndarray, shape (B, N, 3), mm
    lam : ndarray, shape (B, m)
        Reactions: N for point rows, N*mm for direction rows.

    Returns
    -------
    list of _Pairs
        One per kind of row present: the coincident points (one per joint), the perpendicular
        rows, the point-in-plane rows.
    """
    out = []
    batch = R.shape[0]
    row = 0
    rc = asm.coincide
    k = len(rc.a)
    if k:
        pa, pb, d_pa, d_pb = _two_points(R, c, rc.a, rc.b, rc.la, rc.lb)
        zero = np.zeros_like(d_pa)
        out.append(_Pairs(rc.a, rc.b, lam[:, : 3 * k].reshape(batch, k, 3), pa, pb, zero, zero, d_pa, d_pb))
        row = 3 * k
    rp = asm.perpendicular
    k = len(rp.a)
    if k:
        da, db = _turn(R, rp.a, rp.la), _turn(R, rp.b, rp.lb)
        Da, Db = skew(da), skew(db)
        weight = -lam[:, row : row + k, None, None]
        d_moment = np.stack([_turn_jacobian(weight * Db @ Da), _turn_jacobian(-weight * Da @ Db)], axis=2)
        zero = np.zeros_like(d_moment)
        point = np.zeros_like(da)
        out.append(_Pairs(rp.a, rp.b, point, point, point, zero, d_moment, zero, zero))
        row += k
    rq = asm.plane
    k = len(rq.a)
    if k:
        _, pb, _, d_pb = _two_points(R, c, rq.a, rq.b, rq.la, rq.lb)
        normal = _turn(R, rq.a, rq.normal)
        weight = lam[:, row : row + k, None]
        d_force = np.zeros_like(d_pb)
        d_force[:, :, 0] = _turn_jacobian(-skew(weight * normal))
        out.append(_Pairs(rq.a, rq.b, weight * normal, pb, pb, d_force, np.zeros_like(d_pb), d_pb, d_pb))
    return out


def _element_pairs(
    asm: Assembly, R: np.ndarray, c: np.ndarray, lam: np.ndarray, inputs: np.ndarray, kind: str
) -> list[_Pairs]:
    """The residual's elements of one kind as :class:`_Pairs`: ``"loads"``, ``"springs"``,
    ``"bushings"`` or ``"constraints"`` (none where the model has none of them)."""
    if kind == "loads":
        return [_load_pairs(asm, R, c, inputs)] if len(asm.load_body) else []
    if kind == "springs":
        return [_spring_pairs(asm, R, c)] if len(asm.spring_bodies) else []
    if kind == "bushings":
        return [_bushing_pairs(asm, R, c)] if len(asm.bushing_bodies) else []
    if kind == "constraints":
        return _constraint_pairs(asm, R, c, lam)
    raise ValueError(f"unknown element kind {kind!r}: one of loads, springs, bushings, constraints")


def _stiffness(
    asm: Assembly,
    R: np.ndarray,
    c: np.ndarray,
    lam: np.ndarray,
    inputs: np.ndarray,
    kinds: Sequence[str] = ("loads", "springs", "bushings", "constraints"),
) -> np.ndarray:
    """Derivative of the equilibrium residual with respect to the pose increments, in closed form.

    The derivative of :func:`_residual`'s wrench (loads, springs, bushings and ``J^T lam``) with
    respect to :func:`_perturbed`'s increment ``(dc, dtheta)`` of every moving body, element by
    element (:func:`_pair_stiffness`); all load cases at once.

    Parameters
    ----------
    asm : Assembly
    R : ndarray, shape (B, N, 3, 3)
    c : ndarray, shape (B, N, 3), mm
    lam : ndarray, shape (B, m)
        Reactions: N for point rows, N*mm for direction rows.
    inputs : ndarray, shape (B, n_inputs)
    kinds : sequence of str
        The elements to include (all by default): of ``"loads"``, ``"springs"``, ``"bushings"``,
        ``"constraints"``.

    Returns
    -------
    ndarray, shape (B, 6(N-1), 6(N-1))
        Row ``6 j + r``: force (N) or moment (N*mm) component ``r`` on moving body ``j``; column
        ``6 i + s``: translation (mm) or rotation (rad) coordinate ``s`` of moving body ``i``.
    """
    batch, n = R.shape[0], asm.n_bodies
    K = np.zeros((batch, n * n, 6, 6))
    chosen = [element for kind in kinds for element in _element_pairs(asm, R, c, lam, inputs, kind)]
    if chosen:  # one batch of every element, summed into the blocks of its two bodies
        element = _Pairs(
            **{
                f.name: np.concatenate(
                    [getattr(e, f.name) for e in chosen], axis=0 if f.name in ("a", "b") else 1
                )
                for f in fields_of(_Pairs)
            }
        )
        blocks = _pair_stiffness(element, c)  # (B, k, 2 wrench body, 2 moved body, 6, 6)
        ends = np.stack([element.a, element.b], axis=1)  # (k, 2)
        index = ends[:, :, None] * n + ends[:, None, :]
        K = _scatter(blocks.reshape(batch, -1, 6, 6), index.reshape(-1), n * n)
    K = K.reshape(batch, n, n, 6, 6)[:, 1:, 1:]
    return np.swapaxes(K, 2, 3).reshape(batch, 6 * (n - 1), 6 * (n - 1))


# ------------------------------------------------------------------------------ solving
@dataclass(frozen=True, eq=False)
class Equilibrium:
    """The solved poses of every body in every load case, and how well they satisfy the equations.

    Attributes
    ----------
    bodies : tuple of str
        Body names, the ground first.
    R_g_b : ndarray, shape (L, N, 3, 3)
        Rotation of every body from its design pose: ``x_g = R_g_b @ x_design + t_g_b``.
    t_g_b : ndarray, shape (L, N, 3), mm
    reactions : ndarray, shape (L, m)
        Lagrange multipliers (joint reactions: N for point rows, N*mm for direction rows).
    force_residual : ndarray, shape (L,), N
        Largest net force on any moving body.
    moment_residual : ndarray, shape (L,), N*mm
        Largest net moment on any moving body, about its reference point.
    length_residual : ndarray, shape (L,), mm
        Largest violation of a point constraint (spherical centres apart, a point off its line).
    angle_residual : ndarray, shape (L,), rad
        Largest violation of a direction constraint.
    iterations : int
        Newton iterations, summed over load steps: the largest over the converged load cases.
    load_steps : ndarray, shape (L,), int
        Number of steps each load case's inputs were applied in (1, 2, 4, ...); for a load case
        that found no equilibrium, the largest number tried.
    converged : ndarray, shape (L,), bool
        True where an equilibrium was found: every load case, unless ``solve`` was told
        ``on_failure="keep"``. The poses, reactions and residuals of the others are NaN.
    """

    bodies: tuple[str, ...]
    R_g_b: np.ndarray
    t_g_b: np.ndarray
    reactions: np.ndarray
    force_residual: np.ndarray
    moment_residual: np.ndarray
    length_residual: np.ndarray
    angle_residual: np.ndarray
    iterations: int
    load_steps: np.ndarray
    converged: np.ndarray | None = None  # None: every load case (filled in on construction)

    def __post_init__(self) -> None:
        if self.converged is None:
            object.__setattr__(self, "converged", np.ones(len(self.R_g_b), dtype=bool))


def _norms(
    asm: Assembly, wrench: np.ndarray, g: np.ndarray, angle: np.ndarray | None = None
) -> dict[str, np.ndarray]:
    """The largest force, moment, length and angle residual of every case (B,); ``angle``:
    ``asm.row_is_angle()``, when the caller has it."""
    angle = asm.row_is_angle() if angle is None else angle
    return {
        "force": np.abs(wrench[..., :3]).max(axis=(1, 2), initial=0.0),
        "moment": np.abs(wrench[..., 3:]).max(axis=(1, 2), initial=0.0),
        "length": np.abs(g[:, ~angle]).max(axis=1, initial=0.0),
        "angle": np.abs(g[:, angle]).max(axis=1, initial=0.0),
    }


def _tolerances(
    asm: Assembly, inputs: np.ndarray, reference: np.ndarray | None = None
) -> dict[str, np.ndarray]:
    """:data:`TOLERANCES` of every load case, scaled up for forces above 10 kN and coordinates beyond 1 m.

    Parameters
    ----------
    inputs : ndarray, shape (B, n_inputs)
    reference : ndarray, shape (n_inputs,), optional
        The reference inputs, where the load path starts: their loads count in every case.

    Returns
    -------
    dict of str to ndarray, shape (B,)
        ``force`` N, ``moment`` N*mm, ``length`` mm, ``angle``. Each case's own loads set its
        tolerances, so that a case converges to the same answer whatever it is solved with.
    """
    inputs = np.atleast_2d(inputs)

    def largest_load(values: np.ndarray) -> np.ndarray:
        loads = np.abs(_take(values, asm.load_input, default=1.0))[..., None] * np.abs(asm.load_vector)
        return loads.reshape(len(values), -1).max(axis=1, initial=0.0)

    largest = largest_load(inputs)
    if reference is not None:
        largest = np.maximum(largest, largest_load(np.atleast_2d(reference))[0])
    force = np.maximum(max(1e4, np.abs(asm.spring_preload).max(initial=0.0)), largest) / 1e4
    length = max(1e3, np.abs(asm.origin).max(initial=0.0) + asm.size.max(initial=0.0)) / 1e3
    return {
        "force": TOLERANCES["force"] * force,
        "moment": TOLERANCES["moment"] * force * length,
        "length": np.full(len(inputs), TOLERANCES["length"] * length),
        "angle": np.full(len(inputs), TOLERANCES["angle"]),
    }


def _converged(norms: dict[str, np.ndarray], tolerances: dict[str, np.ndarray]) -> np.ndarray:
    """(B,) True for the load cases whose every residual is within its tolerance (NaN: False)."""
    return np.all([norms[key] <= tolerances[key] for key in tolerances], axis=0)


def equilibrated_kkt(K: np.ndarray, J: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The equations of a constrained equilibrium, ``[[K, J^T], [J, 0]]``, with their rows and then
    their columns scaled to a largest entry of 1 (forces, moments and the two kinds of constraint
    rows differ by 1e3).

    Parameters
    ----------
    K : ndarray, shape (B, n, n)
        Stiffness: derivative of the residual wrench with respect to the pose increments.
    J : ndarray, shape (B, m, n)
        Constraint Jacobian.

    Returns
    -------
    kkt : ndarray, shape (B, n + m, n + m)
        The scaled matrix: ``x = col * solve(kkt, row * rhs)`` solves the unscaled equations.
    row, col : ndarray, shape (B, n + m)
    """
    batch, m, n = J.shape
    kkt = np.zeros((batch, n + m, n + m))
    kkt[:, :n, :n] = K
    kkt[:, :n, n:] = np.swapaxes(J, 1, 2)
    kkt[:, n:, :n] = J
    row = 1.0 / np.maximum(np.abs(kkt).max(axis=2), 1e-300)
    kkt = kkt * row[:, :, None]
    col = 1.0 / np.maximum(np.abs(kkt).max(axis=1), 1e-300)
    return kkt * col[:, None, :], row, col


def _newton_step(
    asm: Assembly,
    R: np.ndarray,
    c: np.ndarray,
    lam: np.ndarray,
    inputs: np.ndarray,
    wrench: np.ndarray,
    g: np.ndarray,
    J: np.ndarray,
    K: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Solve the linearised equations for the increments (B, N-1, 6) and (B, m).

    The stiffness at the state (:func:`_stiffness`), or ``K`` (B, 6(N-1), 6(N-1)) as given (an
    earlier iteration's, :data:`KEEP_STIFFNESS`).

    Returns also ``ok`` (B,) bool: False where the linearised equations are singular (a dead
    centre), whose increments are zero.
    """
    batch, m = g.shape
    n = 6 * (asm.n_bodies - 1)
    if K is None:
        K = _stiffness(asm, R, c, lam, inputs)
    rhs = -np.concatenate([wrench.reshape(batch, n), g], axis=1)
    kkt, row, col = equilibrated_kkt(K, J.reshape(batch, m, n))
    scaled = (rhs * row)[..., None]
    ok = np.ones(batch, dtype=bool)
    try:
        step = np.linalg.solve(kkt, scaled)[..., 0] * col
    except np.linalg.LinAlgError:  # some case is singular: find which, and solve the others
        step = np.zeros((batch, n + m))
        for i in range(batch):
            try:
                step[i] = np.linalg.solve(kkt[i], scaled[i])[:, 0] * col[i]
            except np.linalg.LinAlgError:
                ok[i] = False
    dq = step[:, :n].reshape(batch, -1, 6)
    # limit a step to 0.2 rad, and to 50 mm or a fifth of the body size, keeping its direction
    reach = np.maximum(50.0, 0.2 * asm.size[1:])
    excess = np.maximum(
        np.linalg.norm(dq[..., 3:], axis=-1).max(axis=1) / 0.2,
        (np.linalg.norm(dq[..., :3], axis=-1) / reach).max(axis=1),
    )
    shrink = 1.0 / np.maximum(excess, 1.0)
    return dq * shrink[:, None, None], step[:, n:] * shrink[:, None], ok


def _solve_cases(
    asm: Assembly,
    inputs: np.ndarray,
    reference: np.ndarray,
    n_steps: int,
    max_iter: int,
    tolerances: dict[str, np.ndarray],
    start: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, np.ndarray]]:
    """Newton's method on every load case, the inputs applied in ``n_steps`` equal steps.

    The cases are batched, but each is iterated only until it converges (then left as it is)
    or fails (non-finite residuals, a singular step, ``max_iter`` iterations in a step), so
    that every case comes out as it would solved alone.

    Parameters
    ----------
    inputs : ndarray, shape (B, n_inputs)
    reference : ndarray, shape (n_inputs,)
    tolerances : dict of str to ndarray (B,)
        See :func:`_tolerances`.
    start : (ndarray (B, N, 3, 3), ndarray (B, N, 3) mm, ndarray (B, m)), optional
        Where the iterations start: the bodies' rotations and reference points ``(R, c)`` and the
        reactions (default: the design position, no reactions). From a given start Newton's
        stiffness is kept while the residual falls fast (:data:`KEEP_STIFFNESS`).

    Returns
    -------
    converged : ndarray, shape (B,), bool
    R : ndarray, shape (B, N, 3, 3)
    c : ndarray, shape (B, N, 3), mm
    lam : ndarray, shape (B, m)
    iterations : ndarray, shape (B,), int
        Newton iterations of each case, summed over the steps.
    norms : dict of str to ndarray, shape (B,)
        The residual norms of :func:`_norms` where each case converged in the last step (NaN
        elsewhere): the residual is not evaluated again there.
    """
    batch = inputs.shape[0]
    n = asm.n_bodies
    if start is None:
        R = np.broadcast_to(np.eye(3), (batch, n, 3, 3)).copy()
        c = np.broadcast_to(asm.origin, (batch, n, 3)).copy()
        lam = np.zeros((batch, asm.n_rows))
    else:
        R, c, lam = (np.array(x, dtype=float) for x in start)
    iterations = np.zeros(batch, dtype=int)
    alive = np.ones(batch, dtype=bool)
    n_pose = 6 * (n - 1)
    kept = np.zeros((batch, n_pose, n_pose)) if start is not None else None  # the stiffness in use
    merit = np.full(batch, np.inf)  # the last iteration's largest residual / tolerance
    history = np.full((batch, max_iter + 1), np.inf)  # every iteration's, from a given start
    final = {key: np.full(batch, np.nan) for key in tolerances}  # the norms where a case converged
    angle = asm.row_is_angle()
    for k in range(1, n_steps + 1):
        current = reference + (inputs - reference) * (k / n_steps)
        active = alive.copy()  # the cases still iterating in this step
        for iteration in range(max_iter + 1):
            idx = np.flatnonzero(active)
            if idx.size == 0:
                break
            wrench, g, J = _residual(asm, R[idx], c[idx], lam[idx], current[idx])
            finite = np.isfinite(wrench).all(axis=(1, 2)) & np.isfinite(g).all(axis=1)
            norms = _norms(asm, wrench, g, angle)
            within = {key: v[idx] for key, v in tolerances.items()}
            done = finite & _converged(norms, within)
            if k == n_steps:
                for key, value in norms.items():
                    final[key][idx[done]] = value[done]
            failed = ~finite | (~done if iteration == max_iter else np.zeros_like(done))
            if kept is not None:  # from a given start: a case whose residual stalls fails
                worst = np.max([norms[key] / within[key] for key in tolerances], axis=0)
                history[idx, iteration] = worst
                if iteration >= STALL:
                    failed |= ~done & ~(worst <= 0.1 * history[idx, iteration - STALL])
            alive[idx[failed]] = False
            go = ~(done | failed)
            active[idx[~go]] = False
            if not go.any():
                break
            moving = idx[go]
            if kept is None:
                dq, dlam, ok = _newton_step(
                    asm, R[moving], c[moving], lam[moving], current[moving], wrench[go], g[go], J[go]
                )
            else:  # from a given start: the stiffness kept while the residual falls fast enough
                ratio = worst[go]
                stale = (iterations[moving] == 0) | (ratio > KEEP_STIFFNESS * merit[moving])
                merit[moving] = ratio
                renew = moving[stale]
                if renew.size:
                    kept[renew] = _stiffness(asm, R[renew], c[renew], lam[renew], current[renew])
                dq, dlam, ok = _newton_step(
                    asm,
                    R[moving],
                    c[moving],
                    lam[moving],
                    current[moving],
                    wrench[go],
                    g[go],
                    J[go],
                    K=kept[moving],
                )
            alive[moving[~ok]] = False  # a singular position (a dead centre): more steps may pass it
            active[moving[~ok]] = False
            moving = moving[ok]
            R[moving], c[moving] = _perturbed(R[moving], c[moving], dq[ok])
            lam[moving] = lam[moving] + dlam[ok]
            iterations[moving] += 1
    return alive, R, c, lam, iterations, final


def _input_units(model: Model) -> dict[str, str]:
    """The unit of every input: N for a load's, mm for a drive's."""
    loads = {load.input for load in model.loads}
    drives = {joint.drive for joint in model.joints}
    return {name: " N" if name in loads else " mm" if name in drives else "" for name in model.inputs}


def _load_case_names(
    model: Model, inputs: np.ndarray, cases: Iterable[int], labels: Sequence[str] | None = None
) -> list[str]:
    """Each load case named with its inputs, for messages: ``fz60000_rack0 (fz = 60000 N, rack = 0 mm)``.

    Parameters
    ----------
    model : Model
    inputs : ndarray, shape (L, n_inputs)
        Value of every input of ``model.inputs`` in each load case: N or mm.
    cases : iterable of int
        The load cases to name (indices into ``inputs``).
    labels : sequence of str, optional, length L
        Load case labels; by default a case is named by its index.

    Returns
    -------
    list of str
    """
    units = _input_units(model)
    names = []
    for i in cases:
        name = str(labels[i]) if labels is not None else str(int(i))
        values = ", ".join(f"{key} = {inputs[i, k]:g}{units[key]}" for k, key in enumerate(model.inputs))
        names.append(f"{name} ({values})" if values else name)
    return names


def _no_equilibrium(
    model: Model, inputs: np.ndarray, cases: np.ndarray, labels: Sequence[str] | None, max_steps: int
) -> SimulationError:
    """The error for the load cases ``cases`` (indices into ``inputs``) that found no equilibrium."""
    names = _load_case_names(model, inputs, cases, labels)
    where = f"within {max_steps} load steps" if max_steps else "from the given start (no load steps)"
    return SimulationError(
        f"{model.source}: no static equilibrium found {where} for load "
        f"case{'s' if len(names) > 1 else ''} {', '.join(names)}; the loads may exceed what the "
        "mechanism can carry (a spring bottoming out, a link passing a dead centre): reduce the loads "
        "or the rack travel, or check the stiffness values",
        failed_load_cases=cases,
    )


def solve(
    model: Model,
    inputs: np.ndarray,
    *,
    max_iter: int = 40,
    max_steps: int = MAX_LOAD_STEPS,
    labels: Sequence[str] | None = None,
    on_failure: str = "raise",
    start: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None,
    check: bool = True,
    load_path: bool = True,
    assembly: Assembly | None = None,
) -> Equilibrium:
    """Static equilibrium of the model in every load case.

    Every load case starts from the design position (or from ``start``). All cases are solved
    together with the inputs applied in 1 step; the cases that fail are solved again, together,
    from the design position in 2 steps, then 4, ... up to ``max_steps``: each keeps its own count
    (``Equilibrium.load_steps``), and a converged case is not iterated further, so it comes out as
    it would solved alone.

    Parameters
    ----------
    model : Model
    inputs : ndarray, shape (L, n_inputs)
        Value of every input of ``model.inputs`` (in that order) in each load case:
        N for a load, mm for a driven joint.
    max_iter : int
        Newton iterations allowed per load step.
    max_steps : int
        Largest number of load steps tried (1, 2, 4, ... up to this).
    labels : sequence of str, optional, length L
        Load case labels, to name the cases that fail (by default: their indices).
    on_failure : {"raise", "keep"}
        What to do when some load case finds no equilibrium within ``max_steps`` steps:
        raise, or return the others with ``Equilibrium.converged`` False (and NaN poses)
        for the failed ones.
    start : (R_g_b, t_g_b, reactions), optional
        Poses (L, N, 3, 3) and (L, N, 3) mm and reactions (L, m) to start the first, one-step
        Newton iterations from, as :class:`Equilibrium` holds them: e.g. the equilibrium of a
        slightly different model (a fit's previous iterate), from which Newton's method needs a
        few iterations instead of the load path from the design position. It finds the same
        equilibrium to the tolerances where that is the one nearest the start; the cases that do
        not converge from it take the load steps from the design position as without it.
    check : bool
        Check first that the model has no free mode and no redundant joint
        (:func:`check_mobility`). A caller that checked a nearby model of the same structure may
        skip it (a fit's iterations): a free mode then shows as no convergence.
    load_path : bool
        With ``start``: False solves from ``start`` only, the cases that do not converge from it
        failing without the load steps from the design position (a fit's trial step, which is
        rejected then: on the far starts of ``benchmarks/bench_fit.py --starts`` the load path
        never found an equilibrium Newton's method had not found from the start, and a failure
        cost 5 to 10 times as much with it).
    assembly : Assembly, optional
        ``assemble(model)``, when the caller has it (it is not compiled again).

    Returns
    -------
    Equilibrium

    Raises
    ------
    SimulationError
        A free mode or redundant joints (see :func:`check_mobility`; with ``check``), or no
        convergence in some load case (with ``on_failure="raise"``): the message names every such
        case and its inputs, ``failed_load_cases`` holds their indices.
    ValueError
        ``inputs`` of the wrong shape, ``labels`` of the wrong length, an unknown ``on_failure``.
    """
    if on_failure not in ("raise", "keep"):
        raise ValueError(f"on_failure must be 'raise' or 'keep', got {on_failure!r}")
    asm = assemble(model) if assembly is None else assembly
    if check:
        check_mobility(model, asm)
    inputs = np.atleast_2d(np.asarray(inputs, dtype=float))
    if inputs.ndim != 2 or inputs.shape[1] != len(asm.inputs):
        raise ValueError(
            f"inputs must have shape (L, {len(asm.inputs)}) for {asm.inputs}, got {inputs.shape}"
        )
    n_cases, n = inputs.shape[0], asm.n_bodies
    if labels is not None and len(labels) != n_cases:
        raise ValueError(f"labels: {len(labels)} given for {n_cases} load cases")
    reference = np.array([model.inputs[name] for name in asm.inputs])
    tolerances = _tolerances(asm, inputs, reference)
    R = np.full((n_cases, n, 3, 3), np.nan)
    c = np.full((n_cases, n, 3), np.nan)
    lam = np.full((n_cases, asm.n_rows), np.nan)
    iterations = np.zeros(n_cases, dtype=int)
    load_steps = np.zeros(n_cases, dtype=int)
    converged = np.zeros(n_cases, dtype=bool)
    todo = np.arange(n_cases)
    norms = {key: np.full(n_cases, np.nan) for key in ("force", "moment", "length", "angle")}
    n_steps = 1
    attempts = [] if start is None else [_warm(asm, start, n_cases)]
    steps = max_steps if start is None or load_path else 0  # 0: the start's attempt only
    while todo.size and (attempts or n_steps <= steps):
        first = attempts.pop() if attempts else None
        ok, R_k, c_k, lam_k, iterations_k, norms_k = _solve_cases(
            asm,
            inputs[todo],
            reference,
            n_steps,
            max_iter,
            {k: v[todo] for k, v in tolerances.items()},
            None if first is None else (first[0][todo], first[1][todo], first[2][todo]),
        )
        done = todo[ok]
        R[done], c[done], lam[done], iterations[done] = R_k[ok], c_k[ok], lam_k[ok], iterations_k[ok]
        for key, value in norms_k.items():
            norms[key][done] = value[ok]
        converged[done] = True
        load_steps[todo] = n_steps
        todo = todo[~ok]
        if first is None:
            n_steps *= 2
    if todo.size and on_failure == "raise":
        raise _no_equilibrium(model, inputs, todo, labels, steps)
    t = c - np.einsum("bnij,nj->bni", R, asm.origin)
    return Equilibrium(
        bodies=asm.bodies,
        R_g_b=R,
        t_g_b=t,
        reactions=lam,
        force_residual=norms["force"],
        moment_residual=norms["moment"],
        length_residual=norms["length"],
        angle_residual=norms["angle"],
        iterations=int(iterations[converged].max(initial=0)),
        load_steps=load_steps,
        converged=converged,
    )


def _warm(
    asm: Assembly, start: tuple[np.ndarray, np.ndarray, np.ndarray], n_cases: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``solve``'s ``start`` (poses and reactions as :class:`Equilibrium` holds them) as the
    solver's state ``(R, c, lam)``: shapes (L, N, 3, 3), (L, N, 3) mm, (L, m); checked."""
    R, t, lam = (np.asarray(x, dtype=float) for x in start)
    n = asm.n_bodies
    if R.shape != (n_cases, n, 3, 3) or t.shape != (n_cases, n, 3) or lam.shape != (n_cases, asm.n_rows):
        raise ValueError(
            f"start must be poses of shapes {(n_cases, n, 3, 3)} and {(n_cases, n, 3)} and reactions of "
            f"shape {(n_cases, asm.n_rows)}, got {R.shape}, {t.shape} and {lam.shape}"
        )
    return R, np.einsum("bnij,nj->bni", R, asm.origin) + t, lam


def residual_wrenches(model: Model, equilibrium: Equilibrium, inputs: np.ndarray) -> np.ndarray:
    """Net force (N) and moment about the body's reference point (N*mm) on every moving body.

    Returns
    -------
    ndarray, shape (L, N-1, 6)
    """
    asm = assemble(model)
    R = equilibrium.R_g_b
    c = np.einsum("bnij,nj->bni", R, asm.origin) + equilibrium.t_g_b
    wrench, _, _ = _residual(asm, R, c, equilibrium.reactions, np.atleast_2d(inputs))
    return wrench


# ------------------------------------------------------------------------------ mobility
def check_mobility(model: Model, asm: Assembly | None = None) -> None:
    """Raise a clear error if the model has redundant joints or a free (zero-stiffness) mode.

    In the design position: the constraint Jacobian ``J`` must have full row rank (no joint
    repeats what another already imposes); on its null space (the motions the joints allow)
    the stiffness of the bushings and springs (loads off) must be non-singular, else some body can
    move with nothing to resist it, and the error names the body, the motion and the joints
    that hold it.

    Raises
    ------
    SimulationError
    """
    asm = asm or assemble(model)
    n_moving = asm.n_bodies - 1
    if n_moving == 0:
        return
    n = 6 * n_moving
    R = np.eye(3)[None, None].repeat(asm.n_bodies, axis=1)
    c = asm.origin[None].copy()
    inputs = np.zeros((1, len(asm.inputs)))
    lam = np.zeros((1, asm.n_rows))
    _, g, J = _residual(asm, R, c, lam, inputs)
    # weigh rotations by the body size so that every column is a length
    scale = np.repeat(np.stack([np.ones(n_moving), 1.0 / asm.size[1:]], axis=1), 3, axis=1).reshape(n)
    Jf = J.reshape(asm.n_rows, n) * scale
    joint_of_row = asm.row_joints()
    if asm.n_rows:
        U, s, Vt = np.linalg.svd(Jf)
        tol = 1e-9 * max(s.max(initial=0.0), 1.0)
        rank = int((s > tol).sum())
    else:
        s, Vt, rank = np.zeros(0), np.eye(n), 0
    if rank < asm.n_rows:
        dependent = U[:, rank:]
        involved = sorted(
            {asm.joint_names[joint_of_row[r]] for r in np.flatnonzero(np.abs(dependent).max(axis=1) > 1e-6)}
        )
        raise SimulationError(
            f"{model.source}: the joints {', '.join(map(repr, involved))} impose {asm.n_rows - rank} "
            "constraint(s) twice (redundant joints): replace one of them by a joint with more freedom "
            "(a spherical joint by a universal or an in-line joint) or by a bushing"
        )
    null = Vt[rank:].T  # (n, n - rank), scaled coordinates
    if null.shape[1] == 0:
        return
    K = _stiffness(asm, R, c, lam, np.zeros_like(inputs))[0]
    K = scale[:, None] * K * scale[None, :]  # the stiffness in the scaled coordinates
    reduced = null.T @ K @ null
    reduced = 0.5 * (reduced + reduced.T)
    values, vectors = np.linalg.eigh(reduced)
    reference = max(np.abs(K).max(initial=0.0), 1e-300)
    free = np.flatnonzero(np.abs(values) <= 1e-9 * reference)
    if free.size == 0:
        return
    motion = (null @ vectors[:, free[0]]).reshape(n_moving, 6)
    body = int(np.argmax(np.linalg.norm(motion, axis=1)))
    raise SimulationError(
        f"{model.source}: " + _describe_free_mode(model, asm, body, motion[body], free.size)
    )


def _describe_free_mode(model: Model, asm: Assembly, body: int, motion: np.ndarray, count: int) -> str:
    name = asm.bodies[body + 1]
    holders = [f"{j.name!r} ({j.type})" for j in model.joints if name in j.bodies] + [
        f"{b.name!r} (bushing)" for b in model.bushings if name in b.bodies
    ]
    held = ", ".join(holders) if holders else "nothing"
    dc = motion[:3]
    dtheta = motion[3:] / asm.size[body + 1]
    more = f" ({count} free modes in all)" if count > 1 else ""
    if np.linalg.norm(dtheta) * asm.size[body + 1] > 1e-3 * np.linalg.norm(motion):
        axis = dtheta / np.linalg.norm(dtheta)
        point = asm.origin[body + 1] + np.cross(dtheta, dc) / (dtheta @ dtheta)
        return (
            f"free mode{more}: body {name!r} can turn about the axis through "
            f"({point[0]:.1f}, {point[1]:.1f}, {point[2]:.1f}) mm along "
            f"({axis[0]:.3f}, {axis[1]:.3f}, {axis[2]:.3f}) with nothing to resist it; it is held by "
            f"{held}. A link between two spherical joints, or a rod between a spherical and a "
            "cylindrical joint, spins freely about its own axis: replace one spherical joint by a "
            "universal joint, or hold the body with a bushing that is stiff about that axis"
        )
    axis = dc / np.linalg.norm(dc)
    return (
        f"free mode{more}: body {name!r} can slide along ({axis[0]:.3f}, {axis[1]:.3f}, {axis[2]:.3f}) "
        f"with nothing to resist it; it is held by {held}: add a joint, a bushing, a spring, "
        "or drive the joint"
    )
