"""The straightforward pipeline a user would write with numpy alone: the anchor of issue 20.

The paper's method (``/work/shared/docs/method.md``, section 3) without its Nelder-Mead: each
part's pose in each load case by a batched SVD (Kabsch) against its marks in the reference load
case, each joint from the relative motions of its two parts by linear least squares, and the
least-squares covariance ``s^2 (A^T A)^-1`` (``s^2`` from the residuals and their degrees of
freedom) as its uncertainty. No screening, no checks, no notes, no type-specific care: what
``identify`` must at least match in speed to be worth its extra work.

- spherical and elastic (the paper's approximation): ``(R21[l] - I) c = -t21[l]`` stacked;
- spherical + translational (the inner tie-rod joint, and the strut with S1 the spindle): the
  point ``c`` of S2 whose positions ``q[l] = R21[l] c + t21[l]`` in S1 are collinear, by
  alternating least squares: for a fixed direction ``u`` the problem is linear in ``c``
  (``(I - u u^T)(q[l] - mean q) = 0``), then ``u`` is the principal direction of the ``q``, from
  the spherical solution's ``q``, until ``c`` moves by less than 1e-6 mm (a thousandth of a CMM's
  noise; at most 200 rounds).

Frames: every location is in the reference load case's measurement frame (S1's marks there), mm.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

#: Stop the alternating least squares when the centre moves less than this (mm), or after ROUNDS.
TOLERANCE_MM = 1e-6
ROUNDS = 200


def poses(points: np.ndarray, reference: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """Each part's rigid motion from the reference load case, by a batched SVD.

    Parameters
    ----------
    points : ndarray, shape (L, P, M, 3), mm
    reference : int

    Returns
    -------
    R : ndarray, shape (L, P, 3, 3)
    t : ndarray, shape (L, P, 3), mm
        ``points[l, p] ~ points[reference, p] @ R[l, p].T + t[l, p]``.
    """
    ref = points[reference]
    ref_mean = ref.mean(axis=1)
    cur_mean = points.mean(axis=2)
    H = np.einsum("pmi,lpmj->lpij", ref - ref_mean[:, None], points - cur_mean[:, :, None])
    U, _, Vt = np.linalg.svd(H)
    V = np.swapaxes(Vt, -1, -2)
    flip = np.sign(np.linalg.det(V @ np.swapaxes(U, -1, -2)))
    V[..., 2] *= flip[..., None]
    R = V @ np.swapaxes(U, -1, -2)
    t = cur_mean - np.einsum("lpij,pj->lpi", R, ref_mean)
    return R, t


def relative(R: np.ndarray, t: np.ndarray, p1: int, p2: int) -> tuple[np.ndarray, np.ndarray]:
    """The motion of part ``p2`` seen from part ``p1``, in the reference frame: shapes (L, 3, 3), (L, 3)."""
    R1T = np.swapaxes(R[:, p1], -1, -2)
    return R1T @ R[:, p2], np.einsum("lij,lj->li", R1T, t[:, p2] - t[:, p1])


def _least_squares(A: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``x`` minimising ``|A x - b|`` and its covariance ``s^2 (A^T A)^+``; A (n, 3), b (n,)."""
    x, *_ = np.linalg.lstsq(A, b, rcond=None)
    residual = A @ x - b
    dof = max(len(b) - 3, 1)
    return x, residual @ residual / dof * np.linalg.pinv(A.T @ A)


def spherical(R21: np.ndarray, t21: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The point of S2 that does not move in S1: ``(R21[l] - I) c = -t21[l]``; (3,), (3, 3)."""
    A = (R21 - np.eye(3)).reshape(-1, 3)
    return _least_squares(A, -t21.reshape(-1))


def sphere_on_line(R21: np.ndarray, t21: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, int]:
    """The point of S2 that moves on a line of S1, and the line's direction.

    Returns
    -------
    c : ndarray, shape (3,), mm
    covariance : ndarray, shape (3, 3), mm^2
        Of ``c``, the direction held.
    u : ndarray, shape (3,)
    rounds : int
    """
    c, _ = spherical(R21, t21)
    dR, dt = R21 - R21.mean(axis=0), t21 - t21.mean(axis=0)
    rounds = 0
    while rounds < ROUNDS:
        rounds += 1
        q = dR @ c + dt
        u = np.linalg.eigh(q.T @ q)[1][:, -1]
        A = (dR - u[:, None] * (u @ dR)[:, None, :]).reshape(-1, 3)  # (I - u u^T) dR[l], stacked
        b = -(dt - np.outer(dt @ u, u)).reshape(-1)
        new = np.linalg.solve(A.T @ A, A.T @ b)
        moved = np.linalg.norm(new - c)
        c = new
        if moved < TOLERANCE_MM:
            break
    c, covariance = _least_squares(A, b)
    return c, covariance, u, rounds


def identify(points: np.ndarray, parts: list[str], joints: list[dict]) -> list[dict]:
    """Every joint of ``joints`` (``name``, ``type``, ``parts``: a mechanism file's tables).

    Returns
    -------
    list of dict
        Per joint: ``name``, ``location`` (mm, reference frame of the measurement), ``sigma_mm``
        (the square roots of the covariance's diagonal) and, for a joint on a line, ``axis``.
    """
    R, t = poses(points)
    index = {name: k for k, name in enumerate(parts)}
    out = []
    for joint in joints:
        R21, t21 = relative(R, t, index[joint["parts"][0]], index[joint["parts"][1]])
        row: dict = {"name": joint["name"]}
        if joint["type"] in ("spherical_translational", "strut"):
            location, covariance, axis, _ = sphere_on_line(R21, t21)
            row["axis"] = axis.tolist()
        else:  # spherical, and elastic as the paper approximates it
            location, covariance = spherical(R21, t21)
        row["location"] = location.tolist()
        row["sigma_mm"] = np.sqrt(np.diag(covariance)).tolist()
        out.append(row)
    return out


def read_csv(path: Path) -> tuple[np.ndarray, list[str]]:
    """A measurement CSV (``load_case,part,mark,x,y,z``, rows grouped by load case, the same parts
    and marks in the same order in each) by ``numpy.loadtxt``: points (L, P, M, 3) and part names."""
    with open(path) as stream:
        next(stream)
        first_case, layout = None, []
        for line in stream:
            case, part, mark, _ = line.split(",", 3)
            if first_case is None:
                first_case = case
            elif case != first_case:
                break
            layout.append((part, mark))
    parts = list(dict.fromkeys(part for part, _ in layout))
    marks = len(layout) // len(parts)
    xyz = np.loadtxt(path, delimiter=",", skiprows=1, usecols=(3, 4, 5))
    return xyz.reshape(-1, len(parts), marks, 3), parts


def main(csv: str, mechanism: str, output: str) -> None:
    """Read, identify, write the JSON: the plain pipeline as a command."""
    import tomllib

    points, parts = read_csv(Path(csv))
    with open(mechanism, "rb") as stream:
        joints = tomllib.load(stream)["joints"]
    Path(output).write_text(json.dumps({"units": "mm", "joints": identify(points, parts, joints)}))


if __name__ == "__main__":
    import sys

    main(*sys.argv[1:4])
