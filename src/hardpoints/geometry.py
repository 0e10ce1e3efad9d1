"""Rotations and vectors, batched: the one place of the package that writes them.

Every function takes arrays with the batch dimensions first: vectors ``(..., 3)``, rotation
matrices ``(..., 3, 3)``. A rotation vector ``phi`` (rad) turns by ``|phi|`` about the unit
axis ``phi / |phi|``. Names read ``<target>_from_<source>`` (plural: batches).
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "angles_and_axes_from_matrices",
    "cross",
    "matrices_from_rotvecs",
    "norms",
    "rotvecs_from_matrices",
    "skew",
    "tangent_bases",
]


def skew(v: np.ndarray) -> np.ndarray:
    """Cross-product matrices: ``skew(v) @ w == cross(v, w)``.

    Parameters
    ----------
    v : array_like, shape (..., 3)

    Returns
    -------
    ndarray, shape (..., 3, 3)
    """
    v = np.asarray(v, dtype=float)
    signed = np.zeros(v.shape[:-1] + (7,))  # (v, -v, 0): the entries, picked in one take
    signed[..., :3] = v
    np.negative(v, out=signed[..., 3:6])
    return signed.take(_SKEW_ENTRIES, axis=-1).reshape(v.shape[:-1] + (3, 3))


#: Where each entry of ``skew(v)`` (row by row) is in ``(v, -v, 0)``: :func:`skew`.
_SKEW_ENTRIES = np.array([6, 5, 1, 2, 6, 3, 4, 0, 6])


#: The components turned once (x, y, z -> y, z, x): :func:`cross`.
_TURN = np.array([1, 2, 0])


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Cross products of (..., 3) arrays, written out (``np.cross`` is slow on short rows).

    ``w_i = a_i b_(i+1) - a_(i+1) b_i`` is component ``i + 2`` of ``a x b``: the products of
    the written-out formula, in one array (no stacking of the components), turned once. The
    components are turned by ``take`` (the same numbers as indexing with ``[..., _TURN]``, a tenth
    of its cost on short rows).
    """
    a, b = np.asarray(a), np.asarray(b)
    return (a * b.take(_TURN, axis=-1) - a.take(_TURN, axis=-1) * b).take(_TURN, axis=-1)


def norms(v: np.ndarray, keepdims: bool = False) -> np.ndarray:
    """Lengths of real (..., n) vectors along the last axis: ``np.linalg.norm(v, axis=-1)``'s own
    arithmetic (the square root of its sum of squares), to the bit, without its checks and
    dispatch, which cost more than the sum on short rows.

    Parameters
    ----------
    v : ndarray, shape (..., n)
    keepdims : bool
        Keep the last axis, of length 1.

    Returns
    -------
    ndarray, shape (...) or (..., 1)
    """
    squares = np.add.reduce(v * v, axis=-1)
    return np.sqrt(squares[..., None] if keepdims else squares)


def matrices_from_rotvecs(phi: np.ndarray) -> np.ndarray:
    """Rotation matrices from rotation vectors (Rodrigues' formula, exact at every angle).

    Parameters
    ----------
    phi : array_like, shape (..., 3), rad

    Returns
    -------
    ndarray, shape (..., 3, 3)
    """
    phi = np.asarray(phi, dtype=float)
    theta2 = np.einsum("...i,...i->...", phi, phi)
    small = theta2 < 1e-12
    # sin(t)/t and (1 - cos(t))/t^2, with their Taylor series near zero (each formula only where
    # some angle takes it: a batch of one kind, the common case, skips the other and the selection)
    if not small.any():
        theta = np.sqrt(theta2)
        a, b = np.sin(theta) / theta, (1.0 - np.cos(theta)) / theta2
    elif small.all():
        a, b = 1.0 - theta2 / 6.0, 0.5 - theta2 / 24.0
    else:
        safe = np.where(small, 1.0, np.sqrt(theta2))
        a = np.where(small, 1.0 - theta2 / 6.0, np.sin(safe) / safe)
        b = np.where(small, 0.5 - theta2 / 24.0, (1.0 - np.cos(safe)) / np.where(small, 1.0, theta2))
    k = skew(phi)
    return _EYE + a[..., None, None] * k + b[..., None, None] * (k @ k)


#: The identity, read only (:func:`matrices_from_rotvecs`).
_EYE = np.eye(3)
_EYE.flags.writeable = False


def rotvecs_from_matrices(rotations: np.ndarray) -> np.ndarray:
    """Rotation vectors of rotation matrices (the logarithm map), for angles in [0, pi].

    Parameters
    ----------
    rotations : array_like, shape (..., 3, 3)

    Returns
    -------
    ndarray, shape (..., 3), rad

    Notes
    -----
    Computed through the unit quaternion of each matrix (Shepperd's method picks the
    largest component), so the result is accurate near 0 and near pi alike.
    """
    r = np.asarray(rotations, dtype=float)
    trace = np.trace(r, axis1=-2, axis2=-1)
    diag = np.diagonal(r, axis1=-2, axis2=-1)
    candidates = np.concatenate([trace[..., None], diag], axis=-1)
    pick = np.argmax(candidates, axis=-1)
    q = np.empty(r.shape[:-2] + (4,))  # (w, x, y, z)
    s = np.sqrt(np.maximum(1.0 + trace, 1e-300)) * 2.0  # w largest
    q[...] = np.stack(
        [
            0.25 * s,
            (r[..., 2, 1] - r[..., 1, 2]) / s,
            (r[..., 0, 2] - r[..., 2, 0]) / s,
            (r[..., 1, 0] - r[..., 0, 1]) / s,
        ],
        axis=-1,
    )
    for i in range(3):
        if not (pick == i + 1).any():  # (its candidate would be computed to be thrown away)
            continue
        j, k = (i + 1) % 3, (i + 2) % 3
        s = np.sqrt(np.maximum(1.0 + r[..., i, i] - r[..., j, j] - r[..., k, k], 1e-300)) * 2.0
        qi = np.empty_like(q)
        qi[..., 0] = (r[..., k, j] - r[..., j, k]) / s
        qi[..., 1 + i] = 0.25 * s
        qi[..., 1 + j] = (r[..., j, i] + r[..., i, j]) / s
        qi[..., 1 + k] = (r[..., k, i] + r[..., i, k]) / s
        q = np.where((pick == i + 1)[..., None], qi, q)
    q = q * np.where(q[..., :1] < 0.0, -1.0, 1.0)  # w >= 0: angle in [0, pi]
    vector_norm = norms(q[..., 1:])
    angle = 2.0 * np.arctan2(vector_norm, q[..., 0])
    small = vector_norm < 1e-12
    scale = np.where(small, 2.0 / np.maximum(q[..., 0], 1e-300), angle / np.where(small, 1.0, vector_norm))
    return q[..., 1:] * scale[..., None]


def angles_and_axes_from_matrices(R: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Angle (rad, shape (...)) and unit axis (shape (..., 3)) of each rotation matrix.

    Uses ``atan2(|vee(R - R^T)| / 2, (trace R - 1) / 2)``, accurate for small and large
    angles; the axis is ``vee(R - R^T)`` normalised, a zero vector where there is
    (numerically) no rotation.
    """
    R = np.asarray(R, dtype=float)
    vee = np.stack(
        [R[..., 2, 1] - R[..., 1, 2], R[..., 0, 2] - R[..., 2, 0], R[..., 1, 0] - R[..., 0, 1]], axis=-1
    )
    norm = np.linalg.norm(vee, axis=-1, keepdims=True)
    cos = 0.5 * (np.trace(R, axis1=-2, axis2=-1) - 1.0)
    angles = np.arctan2(0.5 * norm[..., 0], cos)
    axes = np.divide(vee, norm, out=np.zeros_like(vee), where=norm > 1e-15)
    return angles, axes


def tangent_bases(u: np.ndarray) -> np.ndarray:
    """For unit vectors ``u`` (..., 3), two unit vectors perpendicular to it and to each other.

    Returns
    -------
    ndarray, shape (..., 3, 2)
        Columns ``e1``, ``e2`` with ``(e1, e2, u)`` right-handed.
    """
    u = np.asarray(u, dtype=float)
    helper = np.eye(3)[np.argmin(np.abs(u), axis=-1)]
    e1 = cross(u, helper)
    e1 /= np.linalg.norm(e1, axis=-1, keepdims=True)
    return np.stack([e1, cross(u, e1)], axis=-1)
