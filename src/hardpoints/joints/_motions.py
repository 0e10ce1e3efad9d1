"""What each ideal joint lets S2 do relative to S1, written with two joint frames.

Every joint type is one canonical motion ``M(q) = (R_M(q), t_M(q))`` about the z axis of a
joint frame, carried by two frames: ``F1 = (J1, o1)`` fixed in S1 and ``F2 = (J2, o2)`` fixed
in S2 (``J`` a rotation whose columns are the frame's axes, ``o`` its origin, both in the
part's frame). The motion of S2 seen from S1 in a load case is::

    R_1_2 = J1 R_M J2^T,    t_1_2 = o1 + J1 t_M - R_1_2 o2,

so a point ``x`` of S2 sits at ``J1 (R_M J2^T (x - o2) + t_M) + o1`` in S1's frame. The joint
coordinates ``q`` of a load case and the canonical motions (conventions of
:func:`hardpoints.testing.joint_motion`):

=======================  ===================  ==================  =====================
type                     coordinates          ``R_M``             ``t_M``
=======================  ===================  ==================  =====================
spherical                rotation ``Q``       ``Q``               0
revolute                 angle ``phi``        ``Rz(phi)``         0
cylindrical              ``phi``, slide ``d``  ``Rz(phi)``        ``d e_z``
prismatic                slide ``d``          I                   ``d e_z``
universal                ``alpha, beta``      ``Rz(alpha) Rx(beta)``  0
spherical_translational  ``Q``, slide ``d``   ``Q``               ``d e_z``
free (no joint)          ``Q``, ``tau``       ``Q``               ``tau``
=======================  ===================  ==================  =====================

A rotation coordinate ``Q`` is a full rotation per load case (updated as ``Q Exp(delta)``), its
three local coordinates first. ``free`` is the rigid fit of two parts that no joint ties: the
alternative of the model test.

Not every change of the frames changes the motion: turning ``F1`` about its z axis is the same
as shifting every angle, sliding both origins together along the axis of a revolute joint
changes nothing. Each type therefore lists the **free directions** of the frames, as indices
into the 12 local coordinates ``(omega_1, delta_o1, omega_2, delta_o2)`` (``J <- J Exp(omega)``,
``o <- o + J delta_o``, both in the frame's own axes), one for each geometric degree of freedom
of the joint: spherical 6 (``o1``, ``o2``), revolute 9 (two lines and where they meet),
cylindrical 8 (two lines), prismatic 7 (a direction and the constant relative rotation, the
offset across the direction), universal 10 (the centre in both parts, the axis of S1 and the
axis of S2), spherical_translational 7 (a line of S1, a point of S2).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..geometry import matrices_from_rotvecs, tangent_bases
from ._base import Params, canonical_sign

__all__ = [
    "ML_TYPES",
    "JointMotion",
    "MOTIONS",
    "canonical_motion",
    "motion_derivatives",
    "coordinates_from_relative",
    "frames_from_params",
    "frame_with_z",
    "part_vectors",
    "report_vectors",
    "params_from_vectors",
]

#: The ideal joint types that the pairwise maximum likelihood fits (elastic joints and the strut
#: are not: their error is model error, not noise).
ML_TYPES = ("spherical", "revolute", "cylindrical", "prismatic", "universal", "spherical_translational")

_EX, _EY, _EZ = np.eye(3)


@dataclass(frozen=True)
class JointMotion:
    """How one joint type moves (see the module docstring).

    Attributes
    ----------
    name : str
    rotation : bool
        The coordinates hold a full rotation ``Q`` per load case (3 local coordinates, first).
    scalars : tuple of str
        The scalar coordinates, ``"angle"`` (rad) or ``"length"`` (mm), in order.
    free : tuple of int
        Free directions of the joint frames among the 12 local coordinates
        ``(omega_1 (0-2), delta_o1 (3-5), omega_2 (6-8), delta_o2 (9-11))``.
    coordinate_names : tuple of str
        Names of the reported coordinates (relative to the reference load case).
    """

    name: str
    rotation: bool
    scalars: tuple[str, ...]
    free: tuple[int, ...]
    coordinate_names: tuple[str, ...]

    @property
    def size(self) -> int:
        """Number of local joint coordinates per load case."""
        return 3 * self.rotation + len(self.scalars)

    @property
    def angular(self) -> np.ndarray:
        """(size,) bool: which local coordinates are angles (rad); the rest are lengths (mm)."""
        return np.array([True] * (3 * self.rotation) + [s == "angle" for s in self.scalars])

    @property
    def free_angular(self) -> np.ndarray:
        """(len(free),) bool: which free frame directions are rotations (rad)."""
        return np.array([(k // 3) % 2 == 0 for k in self.free])


_ROT = ("rx", "ry", "rz")

#: Joint type (and ``"free"``) -> its motion.
MOTIONS: dict[str, JointMotion] = {
    m.name: m
    for m in (
        JointMotion("spherical", True, (), (3, 4, 5, 9, 10, 11), _ROT),
        JointMotion("revolute", False, ("angle",), (0, 1, 3, 4, 5, 6, 7, 9, 10), ("angle",)),
        JointMotion("cylindrical", False, ("angle", "length"), (0, 1, 3, 4, 6, 7, 9, 10), ("angle", "slide")),
        JointMotion("prismatic", False, ("length",), (0, 1, 2, 3, 4, 6, 7), ("slide",)),
        JointMotion("universal", False, ("angle", "angle"), (0, 1, 3, 4, 5, 7, 8, 9, 10, 11),
                    ("angle_1", "angle_2")),
        JointMotion("spherical_translational", True, ("length",), (0, 1, 3, 4, 9, 10, 11), _ROT + ("slide",)),
        JointMotion("free", True, ("length",) * 3, (), _ROT + ("tx", "ty", "tz")),
    )
}  # fmt: skip


def _rz(angle: np.ndarray) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    out = np.zeros(angle.shape + (3, 3))
    out[..., 0, 0], out[..., 0, 1], out[..., 1, 0], out[..., 1, 1], out[..., 2, 2] = c, -s, s, c, 1.0
    return out


def _rx(angle: np.ndarray) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    out = np.zeros(angle.shape + (3, 3))
    out[..., 0, 0], out[..., 1, 1], out[..., 1, 2], out[..., 2, 1], out[..., 2, 2] = 1.0, c, -s, s, c
    return out


def canonical_motion(
    motion: JointMotion, Q: np.ndarray | None, s: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """The canonical motion ``R_M`` (L, 3, 3), ``t_M`` (L, 3) mm of the coordinates ``Q`` (L, 3, 3) or
    None and ``s`` (L, len(scalars))."""
    L = len(s)
    t_M = np.zeros((L, 3))
    name = motion.name
    if motion.rotation:
        assert Q is not None
        R_M = Q
        if name == "spherical_translational":
            t_M[:, 2] = s[:, 0]
        elif name == "free":
            t_M = s[:, :3].copy()
    elif name == "revolute":
        R_M = _rz(s[:, 0])
    elif name == "cylindrical":
        R_M = _rz(s[:, 0])
        t_M[:, 2] = s[:, 1]
    elif name == "prismatic":
        R_M = np.broadcast_to(np.eye(3), (L, 3, 3))
        t_M[:, 2] = s[:, 0]
    elif name == "universal":
        R_M = _rz(s[:, 0]) @ _rx(s[:, 1])
    else:
        raise ValueError(f"unknown joint motion {name!r}")
    return R_M, t_M


def motion_derivatives(motion: JointMotion, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Derivatives of the canonical motion along each local coordinate, for L load cases.

    Returns
    -------
    omega : ndarray, shape (L, size, 3)
        Angular velocity of ``R_M`` in its own (body) axes: ``dR_M = R_M [omega]_x``.
    tau : ndarray, shape (L, size, 3), mm
        ``dt_M``.
    """
    L, k = len(s), motion.size
    omega, tau = np.zeros((L, k, 3)), np.zeros((L, k, 3))
    name = motion.name
    if motion.rotation:
        omega[:, :3] = np.eye(3)
        if name == "spherical_translational":
            tau[:, 3] = _EZ
        elif name == "free":
            tau[:, 3:] = np.eye(3)
    elif name == "revolute":
        omega[:, 0] = _EZ
    elif name == "cylindrical":
        omega[:, 0], tau[:, 1] = _EZ, _EZ
    elif name == "prismatic":
        tau[:, 0] = _EZ
    elif name == "universal":  # d/d alpha: Rx(beta)^T e_z in the body axes; d/d beta: e_x
        omega[:, 0, 1], omega[:, 0, 2] = np.sin(s[:, 1]), np.cos(s[:, 1])
        omega[:, 1] = _EX
    return omega, tau


def coordinates_from_relative(
    motion: JointMotion, M_R: np.ndarray, M_t: np.ndarray
) -> tuple[np.ndarray | None, np.ndarray]:
    """The coordinates nearest a relative motion seen in the joint frames (a start, not a fit).

    ``M_R = J1^T R_1_2 J2`` (L, 3, 3) and ``M_t = J1^T (t_1_2 + R_1_2 o2 - o1)`` (L, 3) mm: exactly
    ``R_M, t_M`` when the motion obeys the joint. Returns ``Q`` (L, 3, 3) or None, and ``s``.
    """
    name = motion.name
    phi = np.arctan2(M_R[:, 1, 0] - M_R[:, 0, 1], M_R[:, 0, 0] + M_R[:, 1, 1])
    if name == "spherical":
        return M_R.copy(), np.zeros((len(M_R), 0))
    if name == "spherical_translational":
        return M_R.copy(), M_t[:, 2:3].copy()
    if name == "free":
        return M_R.copy(), M_t.copy()
    if name == "revolute":
        return None, phi[:, None]
    if name == "cylindrical":
        return None, np.stack([phi, M_t[:, 2]], axis=-1)
    if name == "prismatic":
        return None, M_t[:, 2:3].copy()
    if name == "universal":
        alpha = np.arctan2(M_R[:, 1, 0], M_R[:, 0, 0])
        N = _rz(-alpha) @ M_R
        return None, np.stack([alpha, np.arctan2(N[:, 2, 1], N[:, 1, 1])], axis=-1)
    raise ValueError(f"unknown joint motion {name!r}")


def frame_with_z(u: np.ndarray) -> np.ndarray:
    """A rotation (3, 3) whose third column is the unit vector ``u`` (3,)."""
    u = np.asarray(u, dtype=float) / np.linalg.norm(u)
    E = tangent_bases(u)
    return np.column_stack([E[:, 0], E[:, 1], u])


def _first(values: np.ndarray) -> np.ndarray:
    """The first vector of a batch, as a fresh float array (3,)."""
    return np.array(values, dtype=float)[0]


def _chordal_mean(R: np.ndarray) -> np.ndarray:
    """The rotation nearest the mean of the rotations ``R`` (L, 3, 3) (Frobenius)."""
    U, _, Vt = np.linalg.svd(R.sum(axis=0))
    return U @ np.diag([1.0, 1.0, np.linalg.det(U @ Vt)]) @ Vt


def frames_from_params(
    motion: JointMotion, params: Params, R_1_2: np.ndarray, t_1_2: np.ndarray, reference: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Joint frames ``J1, o1, J2, o2`` from a closed-form estimate (or a true joint).

    ``params`` (a batch of one) follows the closed-form estimators of :mod:`hardpoints.joints`:
    S1's quantities in S1's frame, S2's (a universal joint's second axis, a sphere-on-line
    joint's centre) in S2's frame, both frames coinciding in the reference load case; ``R_1_2``
    (L, 3, 3), ``t_1_2`` (L, 3) the relative motions in those frames. Where a point of S2 is
    needed it is the least-squares point that S1 sees at S1's point.
    """
    name = motion.name
    eye = np.eye(3)
    if name == "free":
        return eye, np.zeros(3), eye.copy(), np.zeros(3)
    location = None if params.location is None else _first(params.location)
    axis = None if params.axis is None else _first(params.axis)
    axis2 = None if params.axis2 is None else _first(params.axis2)
    R_ref = R_1_2[reference]

    def carried(c1: np.ndarray) -> np.ndarray:  # the S2 point that S1 sees at c1, least squares
        return np.einsum("lji,lj->i", R_1_2, c1 - t_1_2) / len(R_1_2)

    if name == "spherical":
        assert location is not None
        return eye, location, eye.copy(), carried(location)
    if name in ("revolute", "cylindrical"):
        assert location is not None and axis is not None
        J1 = frame_with_z(axis)
        return J1, location, R_ref.T @ J1, carried(location)
    if name == "prismatic":
        assert axis is not None
        J1 = frame_with_z(axis)
        u = J1[:, 2]
        R0 = _chordal_mean(R_1_2)
        across = t_1_2 - np.outer(t_1_2 @ u, u)
        return J1, across.mean(axis=0), R0.T @ J1, np.zeros(3)
    if name == "universal":
        assert location is not None and axis is not None and axis2 is not None
        a1 = axis / np.linalg.norm(axis)
        x1 = R_ref @ axis2
        x1 = x1 - (x1 @ a1) * a1
        x1 = x1 / np.linalg.norm(x1)
        J1 = np.column_stack([x1, np.cross(a1, x1), a1])
        return J1, location, R_ref.T @ J1, carried(location)
    if name == "spherical_translational":
        assert location is not None and axis is not None
        q = np.einsum("lij,j->li", R_1_2, location) + t_1_2
        return frame_with_z(axis), q.mean(axis=0), eye, location
    raise ValueError(f"unknown joint motion {name!r}")


# ---------------------------------------------------------------------------------- what is reported
def part_vectors(
    motion: JointMotion, J1: np.ndarray, o1: np.ndarray, J2: np.ndarray, o2: np.ndarray
) -> dict[str, np.ndarray]:
    """The joint in its parts' own frames: name -> (..., 3) vector (or (..., 3, 3) rotation).

    ``J1, J2`` (..., 3, 3), ``o1, o2`` (..., 3) mm: one set of frames, or a batch of them.
    Names end in ``_1`` (S1's frame) or ``_2`` (S2's frame). A point on an axis is the point of
    the axis nearest the part's origin (the centroid of its marks); for a revolute joint the S2
    point is the one that coincides with S1's. Axes are as the frames give them (signs are fixed
    by :func:`params_from_vectors`).
    """
    name = motion.name
    u1, u2 = J1[..., :, 2], J2[..., :, 2]
    if name == "spherical":
        return {"location_1": o1, "location_2": o2}
    if name == "revolute":
        along = -_dot(u1, o1)
        return {"location_1": o1 + along * u1, "axis_1": u1, "location_2": o2 + along * u2, "axis_2": u2}
    if name == "cylindrical":
        return {
            "location_1": o1 - _dot(u1, o1) * u1,
            "axis_1": u1,
            "location_2": o2 - _dot(u2, o2) * u2,
            "axis_2": u2,
        }
    if name == "prismatic":
        return {"axis_1": u1, "rotation_1_2": J1 @ np.swapaxes(J2, -1, -2), "axis_2": u2}
    if name == "universal":
        return {"location_1": o1, "axis_1": u1, "location_2": o2, "axis2_2": J2[..., :, 0]}
    if name == "spherical_translational":
        return {"location_1": o1 - _dot(u1, o1) * u1, "axis_1": u1, "location_2": o2}
    raise ValueError(f"no joint parameters for {name!r}")


def _dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``a . b`` over the last axis, kept (..., 1)."""
    return np.sum(a * b, axis=-1, keepdims=True)


def _apply(R: np.ndarray, v: np.ndarray) -> np.ndarray:
    """``R v`` of (..., 3, 3) and (..., 3)."""
    return (R @ v[..., None])[..., 0]


def report_vectors(
    motion: JointMotion,
    J1: np.ndarray,
    o1: np.ndarray,
    R_M: np.ndarray,
    t_M: np.ndarray,
    R_r1: np.ndarray,
    t_r1: np.ndarray,
    near: np.ndarray,
) -> dict[str, np.ndarray]:
    """The joint in the reporting frame, as the closed-form estimators report it.

    ``R_r1, t_r1`` map S1's frame to the reporting frame (S1's pose in the reference load case);
    ``R_M`` (3, 3), ``t_M`` (3,) are the canonical motion in the reference load case. A point of an
    axis is the one nearest ``near`` (3,), mm, reporting frame; a sphere-on-line joint's location
    is its centre in the reference load case; a universal joint's ``axis2`` is S2's axis there.
    Every argument but ``near`` may have leading batch axes (the vectors then have them too).
    """
    name = motion.name
    u = _apply(R_r1, J1[..., :, 2])
    p = _apply(R_r1, o1) + t_r1
    if name in ("spherical", "universal"):
        out = {"location": p}
        if name == "universal":
            out.update(axis=u, axis2=_apply(R_r1 @ J1 @ R_M, np.broadcast_to(_EX, u.shape)))
        return out
    if name in ("revolute", "cylindrical"):
        return {"location": p + _dot(u, near - p) * u, "axis": u}
    if name == "prismatic":
        return {"axis": u}
    if name == "spherical_translational":
        return {"location": _apply(R_r1, o1 + _apply(J1, t_M)) + t_r1, "axis": u}
    raise ValueError(f"no joint parameters for {name!r}")


def params_from_vectors(vectors: dict[str, np.ndarray], suffix: str = "") -> Params:
    """A :class:`~hardpoints.joints.Params` (batch of one) from the vectors named ``location``,
    ``axis``, ``axis2`` (+ ``suffix``); a ``rotation_1_2`` goes to ``extra["R_1_2"]``."""

    def pick(key: str) -> np.ndarray | None:
        v = vectors.get(key + suffix)
        return None if v is None else np.asarray(v, dtype=float)[None].copy()

    extra = {}
    if suffix == "_1" and "rotation_1_2" in vectors:
        extra["R_1_2"] = np.asarray(vectors["rotation_1_2"], dtype=float)[None].copy()
    return Params(pick("location"), axis=pick("axis"), axis2=pick("axis2"), extra=extra)


def sign_axes(motion: JointMotion, vectors: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """Axes (lines) with their largest component positive, in their own frame.

    The axis of a revolute, cylindrical or prismatic joint is one line seen from both parts: S2's
    takes the sign of S1's, so that ``R_1_2 u_2 = u_1``.
    """
    out = dict(vectors)
    for key in ("axis", "axis2", "axis_1", "axis2_2"):
        if key in out:
            flipped = canonical_sign(out[key])
            if key == "axis_1" and "axis_2" in out and flipped @ out[key] < 0:
                out["axis_2"] = -out["axis_2"]
            out[key] = flipped
    return out


def exp_rotations(phi: np.ndarray) -> np.ndarray:
    """``Exp(phi)`` (..., 3, 3) of rotation vectors ``phi`` (..., 3), rad."""
    return matrices_from_rotvecs(phi)
