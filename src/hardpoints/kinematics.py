"""Rigid motions: batched absolute orientation, its sensitivities, and relative motion of two parts.

Frame convention (used in every name of the package): ``R_a_b, t_a_b`` map coordinates in
frame ``b`` to coordinates in frame ``a``, ``x_a = R_a_b @ x_b + t_a_b``. ``world`` is the
CMM frame of one load case; a part's own frame coincides with ``world`` in the reference load
case, so reference coordinates are local coordinates.

How the poses are computed (``fit_poses``). The batch is cut into chunks of a few thousand
poses, so the temporaries are bounded by the chunk; inside a chunk every quantity is an array
with the poses on its last axis (one numpy call per formula, not per pose). For each pose:

1. the centred marks give the cross-covariance ``H`` and the scatter of the local marks;
2. the rotation is the unit quaternion of the largest eigenvalue of Horn's symmetric 4x4
   matrix built from ``H`` (Horn 1987). That eigenvalue is the largest root of the
   characteristic quartic, found by Newton's method started above it (at half the sum of the
   squared spreads, which bounds it), and the eigenvector is the largest column of the adjugate
   of ``N - lambda I``. This maximises ``trace(R H)`` over rotations only, so it is Umeyama's
   reflection-guarded answer (Arun's SVD with ``diag(1, 1, det(V U^T))``) without a sign test;
3. one Newton step on the rotation group for ``trace(R H)``, with the gradient taken from the
   mark residuals (which keeps its rounding small when the marks are nearly collinear), polishes
   the rotation to rounding and certifies it: the Hessian must be positive definite (a strict
   maximum, hence the global one, the only one with that property) and the step small enough
   that another would change nothing. A pose that fails gets up to two more steps, then the
   SVD of ``H`` (the former method) for that pose only.
"""

from __future__ import annotations

from dataclasses import dataclass
from math import prod

import numpy as np

__all__ = [
    "PoseFit",
    "fit_poses",
    "pose_sensitivities",
    "relative_motion",
]

#: Second singular value of the centred marks, relative to the first, under which the marks
#: of a part are taken as collinear (the pose about their line is then undetermined).
COLLINEAR_TOLERANCE = 1e-6

#: Marks per chunk: a chunk holds ``max(1, _CHUNK_MARKS // M)`` poses of ``M`` marks, and its
#: temporaries (a few MB) do not grow with the batch.
_CHUNK_MARKS = 8192

#: The fast path keeps a rotation when the next Newton step would move it by less than this
#: (rad), below rounding; otherwise it takes up to ``_POLISH_STEPS`` steps in all, then the SVD.
_CERTIFIED = 1e-16
_POLISH_STEPS = 3

#: Newton steps on the largest eigenvalue: at most this many, stopping at ``_EIGEN_TOLERANCE``.
_EIGEN_STEPS = 40
_EIGEN_TOLERANCE = 1e-10


@dataclass(frozen=True, eq=False)
class PoseFit:
    """Rigid motions fitted to marks, with their quality.

    Attributes
    ----------
    R_world_part : ndarray, shape (..., 3, 3)
        Rotation from the part's frame to the world frame; NaN where no pose could be fitted.
    t_world_part : ndarray, shape (..., 3), mm
        Translation from the part's frame to the world frame; NaN where no pose.
    residuals : ndarray, shape (..., M), mm
        Distance of each measured mark from its fitted position; NaN where not used.
    n_marks : ndarray of int, shape (...)
        Number of marks used in each fit.
    fitted : ndarray of bool, shape (...)
        True where at least 3 non-collinear marks gave a pose.
    """

    R_world_part: np.ndarray
    t_world_part: np.ndarray
    residuals: np.ndarray
    n_marks: np.ndarray
    fitted: np.ndarray


def fit_poses(points_local: np.ndarray, points_world: np.ndarray, used: np.ndarray | None = None) -> PoseFit:
    """Fit the rigid motion that carries local marks onto measured marks, for a batch.

    For each batch element, minimise over the rotation ``R`` and translation ``t``::

        sum_a used[a] * | points_world[a] - t - R @ points_local[a] |^2

    The solution is that of Arun, Huang & Blostein (1987) with the reflection guard of
    Umeyama (1991): with ``H = sum (p0 - mean0)(p - mean)^T = U S V^T``,
    ``R = V diag(1, 1, det(V U^T)) U^T`` and ``t = mean - R mean0`` (method.md, section 1;
    paper eq. 5): the best proper rotation, even where the best orthogonal matrix is a
    reflection. It is computed by Horn's quaternion method, polished by a Newton step and
    certified; the SVD is used only for the poses the certificate rejects (see the module
    notes).

    Parameters
    ----------
    points_local : array_like, shape (..., M, 3), mm
        Mark coordinates in the part's frame (the reference load case).
    points_world : array_like, shape (..., M, 3), mm
        Measured mark coordinates in the world frame. Broadcast against ``points_local``.
    used : array_like of bool, shape (..., M), optional
        Which marks take part in each fit; default: those finite in both point sets. Marks
        that are not finite are never used.

    Returns
    -------
    PoseFit
        Poses, per-mark residuals and the number of marks used. A fit with fewer than 3
        marks, or with collinear marks, is NaN and ``fitted`` is False.
    """
    return _fit_poses(points_local, points_world, used)[0]


def _fit_poses(
    points_local: np.ndarray, points_world: np.ndarray, used: np.ndarray | None
) -> tuple[PoseFit, np.ndarray]:
    """``fit_poses``, and where its rotation came from the SVD fallback (bool, shape (...))."""
    p0, p, used, batch = _broadcast_marks(points_local, points_world, used)
    n_marks = p.shape[-2]
    R = np.empty(batch + (3, 3))
    t = np.empty(batch + (3,))
    residuals = np.empty(batch + (n_marks,))
    counts = np.empty(batch, dtype=int)
    fitted = np.empty(batch, dtype=bool)
    fallback = np.empty(batch, dtype=bool)
    step = max(1, _CHUNK_MARKS // max(n_marks, 1))
    _by_chunks(_fit_chunk, batch, step, (p0, p, used), (R, t, residuals, counts, fitted, fallback))
    return PoseFit(R, t, residuals, counts, fitted), fallback


def _broadcast_marks(
    points_local: np.ndarray, points_world: np.ndarray, used: np.ndarray | None
) -> tuple[np.ndarray, np.ndarray, np.ndarray | None, tuple[int, ...]]:
    """Marks broadcast to one shape (..., M, 3), ``used`` to (..., M), and the batch shape (...): read-only
    views, or the arrays themselves where they have that shape already (read, never written)."""
    p0 = np.asarray(points_local, dtype=float)
    p = np.asarray(points_world, dtype=float)
    if p0.ndim < 2 or p.ndim < 2 or p0.shape[-1] != 3 or p.shape[-1] != 3:
        raise ValueError(f"marks must have shape (..., M, 3); got {p0.shape} and {p.shape}")
    shape = np.broadcast_shapes(p0.shape, p.shape)
    if used is not None:
        used = np.asarray(used, dtype=bool)
        shape = np.broadcast_shapes(shape[:-1], used.shape) + (3,)
        used = _broadcast(used, shape[:-1])
    return _broadcast(p0, shape), _broadcast(p, shape), used, shape[:-2]


def _broadcast(array: np.ndarray, shape: tuple[int, ...]) -> np.ndarray:
    """``np.broadcast_to(array, shape)``, or ``array`` itself where it has that shape (no call)."""
    return array if array.shape == shape else np.broadcast_to(array, shape)


def _by_chunks(kernel, batch: tuple[int, ...], step: int, inputs: tuple, outputs: tuple) -> None:
    """``kernel(*inputs, *outputs)`` on chunks of ``step`` rows of the arrays flattened over ``batch``.

    Inputs (broadcast to ``batch`` + their own trailing shape; None passes through as None) are
    handed over as rows (n, ...), views where possible; outputs (fresh arrays) as writable rows.
    """
    n_poses = prod(batch)
    flat = [a.reshape((n_poses,) + a.shape[len(batch) :]) for a in outputs]
    if n_poses <= step:  # one chunk: the rows of every input at once (a copy where not a view)
        kernel(*(None if a is None else a.reshape((n_poses,) + a.shape[len(batch) :]) for a in inputs), *flat)
        return
    rows = [None if a is None else _Rows(a, batch) for a in inputs]
    gather = any(r is not None and r.flat is None for r in rows)
    for start in range(0, n_poses, step):
        stop = min(start + step, n_poses)
        index = np.unravel_index(np.arange(start, stop), batch) if gather else None
        chunk = [None if r is None else r.get(start, stop, index) for r in rows]
        kernel(*chunk, *(a[start:stop] for a in flat))


class _Rows:
    """Rows ``[start, stop)`` of an array flattened over its batch axes, without copying the batch.

    Where the batch axes of ``array`` collapse into one (a contiguous array, or one broadcast
    over all of them) the rows are a view; otherwise (an array broadcast over some batch axes
    only, as the reference marks against every load case) they are gathered chunk by chunk.
    """

    def __init__(self, array: np.ndarray, batch: tuple[int, ...]):
        self.array = array
        nb = len(batch)
        stride, expected = 0, None  # stride of the flattened batch axis; that of the next axis out
        for size, s in zip(reversed(batch), reversed(array.strides[:nb])):
            if size == 1:
                continue
            if expected is None:
                stride = s
            elif s != expected:
                self.flat = None
                return
            expected = s * size
        self.flat = np.lib.stride_tricks.as_strided(
            array, (prod(batch),) + array.shape[nb:], (stride,) + array.strides[nb:], writeable=False
        )

    def get(self, start: int, stop: int, index: tuple[np.ndarray, ...] | None) -> np.ndarray:
        return self.flat[start:stop] if self.flat is not None else self.array[index]


def _fit_chunk(
    X: np.ndarray,
    Y: np.ndarray,
    used: np.ndarray | None,
    R_out: np.ndarray,
    t_out: np.ndarray,
    residuals_out: np.ndarray,
    counts_out: np.ndarray,
    fitted_out: np.ndarray,
    fallback_out: np.ndarray,
) -> None:
    """Fit the n poses of one chunk: marks ``X``, ``Y`` (n, M, 3), ``used`` (n, M) or None.

    Writes R (n, 3, 3), t (n, 3), residuals (n, M), counts, fitted and fallback (n,) into the
    ``*_out`` arrays. Inside, arrays have the poses last: marks (3, M, n), matrices (3, 3, n).
    """
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        x, y, ok, counts, m0, m = _centred_marks(X, Y, used)
        H = np.einsum("ian,jan->ijn", x, y)  # sum_a x_a y_a^T
        C = np.einsum("ian,jan->ijn", x, x)  # scatter of the local marks
        fitted = (counts >= 3) & _non_collinear(C)
        bound = 0.5 * (C[0, 0] + C[1, 1] + C[2, 2] + np.einsum("ian,ian->n", y, y))
        q = _horn_quaternions(H, bound, fitted)
        q, certified, positive = _polish(q, H, x, y)
        todo = np.flatnonzero(fitted & positive & ~certified)
        for _ in range(_POLISH_STEPS - 1):
            if not todo.size:
                break
            q_more, sure, positive = _polish(q[:, todo], H[..., todo], x[..., todo], y[..., todo])
            q[:, todo] = q_more
            certified[todo] = sure
            todo = todo[positive & ~sure]
        R = _matrices_from_quaternions(q)
        fallback = fitted & ~certified
        if fallback.any():
            k = np.flatnonzero(fallback)
            R[:, :, k] = np.moveaxis(_svd_rotations(np.moveaxis(H[:, :, k], -1, 0)), 0, -1)
        t = m - np.einsum("ijn,jn->in", R, m0)
        e = y - np.einsum("ijn,jan->ian", R, x)
        residuals = np.sqrt(np.einsum("ian,ian->an", e, e))
    R_out[...] = np.where(fitted, R, np.nan).transpose(2, 0, 1)
    t_out[...] = np.where(fitted, t, np.nan).T
    residuals_out[...] = np.where(ok & fitted, residuals, np.nan).T
    counts_out[...] = counts
    fitted_out[...] = fitted
    fallback_out[...] = fallback


def _centred_marks(
    X: np.ndarray, Y: np.ndarray, used: np.ndarray | None
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Marks (n, M, 3) as (3, M, n), centred on the used ones and zero where not used.

    Returns the centred local and world marks (3, M, n), the mask of used marks (M, n) (finite
    in both, and ``used``), their count (n,) and the centroids (3, n) of the local and the
    world marks (mm). Both sets of marks are held in one array (2, 3, M, n), one call for both.
    """
    n, n_marks = X.shape[:2]
    xy = np.empty((2, 3, n_marks, n))
    xy[0] = X.transpose(2, 1, 0)
    xy[1] = Y.transpose(2, 1, 0)
    finite = np.logical_and.reduce(np.isfinite(xy), axis=1)
    ok = finite[0] & finite[1]
    if used is not None:
        ok &= used.T
    np.copyto(xy, 0.0, where=~ok)
    counts = ok.sum(axis=0)
    centroids = xy.sum(axis=2) * (1.0 / np.maximum(counts, 1))
    xy -= centroids[:, :, None]
    xy *= ok
    return xy[0], xy[1], ok, counts, centroids[0], centroids[1]


def _non_collinear(C: np.ndarray) -> np.ndarray:
    """The collinearity rule, cheaply, on the scatter matrices C (3, 3, n) of the centred marks.

    The marks are collinear where their second singular value is below ``COLLINEAR_TOLERANCE``
    times the first: ``mu_2 <= tol^2 mu_1`` for the eigenvalues ``mu_1 >= mu_2 >= mu_3`` of C.
    With ``T = trace C`` and ``I2`` the sum of its principal 2x2 minors,
    ``I2 / (3 T^2) <= mu_2 / mu_1 <= 9 I2 / T^2``; only the poses these bounds (with a margin
    for rounding) cannot decide go through ``eigvalsh``.
    """
    c00, c11, c22 = C[0, 0], C[1, 1], C[2, 2]
    c01, c02, c12 = C[0, 1], C[0, 2], C[1, 2]
    T2 = (c00 + c11 + c22) ** 2
    I2 = (c00 * c11 - c01 * c01) + (c00 * c22 - c02 * c02) + (c11 * c22 - c12 * c12)
    tol2 = COLLINEAR_TOLERANCE**2
    spread_out = I2 > 4.0 * tol2 * T2
    unsure = np.flatnonzero(~spread_out & ~(16.0 * I2 <= tol2 * T2))
    if unsure.size:
        mu = np.linalg.eigvalsh(np.moveaxis(C[:, :, unsure], -1, 0))
        spread = np.sqrt(np.clip(mu, 0, None))
        spread_out[unsure] = spread[:, 1] > COLLINEAR_TOLERANCE * np.maximum(spread[:, 2], 1e-300)
    return spread_out


def _horn_quaternions(H: np.ndarray, bound: np.ndarray, fitted: np.ndarray) -> np.ndarray:
    """Unit quaternions (w, x, y, z) (4, n) of the rotations maximising ``trace(R H)``, H (3, 3, n).

    The largest eigenvalue of Horn's matrix ``N`` is the largest root of
    ``det(N - l I) = l^4 + c2 l^2 + c1 l + c0``, with ``c2 = -2 |H|_F^2``, ``c1 = -8 det H``,
    ``c0 = det N``; Newton's method from ``bound`` (above the root, since
    ``trace(R H) <= (sum |x|^2 + sum |y|^2) / 2``) falls onto it monotonically. Its eigenvector
    is the column of ``adj(N - l I)`` (rank one) with the largest diagonal entry. Poses not
    ``fitted`` get whatever comes out.
    """
    (sxx, sxy, sxz), (syx, syy, syz), (szx, szy, szz) = H
    n00, n11 = sxx + syy + szz, sxx - syy - szz
    n22, n33 = syy - sxx - szz, szz - sxx - syy
    n01, n02, n03 = syz - szy, szx - sxz, sxy - syx
    n12, n13, n23 = sxy + syx, szx + sxz, syz + szy
    c2 = -2.0 * np.einsum("ijn,ijn->n", H, H)
    det = sxx * (syy * szz - syz * szy) - sxy * (syx * szz - syz * szx) + sxz * (syx * szy - syy * szx)
    c1 = -8.0 * det
    s, k = _minors(n00, n11, n22, n33, n01, n02, n03, n12, n13, n23)
    c0 = s[0] * k[5] - s[1] * k[4] + s[2] * k[3] + s[3] * k[2] - s[4] * k[1] + s[5] * k[0]
    lam = bound.copy()
    active = np.flatnonzero(fitted)
    for i in range(_EIGEN_STEPS):
        if not active.size:
            break
        every = i < 2  # the first steps on the whole chunk, then on the poses still moving
        la, a2, a1, a0 = (lam, c2, c1, c0) if every else (lam[active], c2[active], c1[active], c0[active])
        l2 = la * la
        change = ((l2 + a2) * l2 + a1 * la + a0) / ((4.0 * l2 + 2.0 * a2) * la + a1)
        moving = ~(np.abs(change) <= _EIGEN_TOLERANCE * np.abs(la))
        if every:
            lam -= change
            active = np.flatnonzero(fitted & moving)
        else:
            lam[active] = la - change
            active = active[moving]
    q = _largest_column(n00 - lam, n11 - lam, n22 - lam, n33 - lam, n01, n02, n03, n12, n13, n23)
    return q / np.sqrt(np.einsum("kn,kn->n", q, q))


#: Chunks of at most this many poses take the 2x2 minors and the adjugate of Horn's matrices
#: (:func:`_minors`, :func:`_largest_column`) a group of like entries at a time, each group one numpy call
#: on rows gathered from one array (on a few dozen poses the cost is the calls, about 80 for the
#: adjugate written out); larger ones entry by entry, on views (there the gathered copies would cost
#: more than the calls). Each entry is the same sum of the same products either way.
_GROUPED = 256


def _largest_column(a00, a11, a22, a33, a01, a02, a03, a12, a13, a23) -> np.ndarray:
    """The column (4, n) of the adjugate of the symmetric 4x4 matrices of the given entries (n,) each
    with the largest diagonal entry (of columns 3, 0, 1, 2, the first to reach it)."""
    if a00.shape[-1] <= _GROUPED:
        entries = np.array((a00, a11, a22, a33, a01, a02, a03, a12, a13, a23))
        minors = _grouped_minors(entries)
        u, v = entries.take(_ADJUGATE_ENTRIES, 0), minors.take(_ADJUGATE_MINORS, 0)
        adjugate = (u[:10] * v[:10] - u[10:20] * v[10:20]) + u[20:] * v[20:] * _ADJUGATE_SIGN
        columns = adjugate.take(_SYMMETRIC, 0).reshape(4, 4, -1)
        q = columns[3]
        largest = np.abs(q[3])
        for j in range(3):
            diagonal = np.abs(columns[j, j])
            take = diagonal > largest
            largest = np.maximum(largest, diagonal)
            q = np.where(take, columns[j], q)
        return q
    s, k = _minors(a00, a11, a22, a33, a01, a02, a03, a12, a13, a23)
    adj00 = a11 * k[5] - a12 * k[4] + a13 * k[3]
    adj01 = a02 * k[4] - a01 * k[5] - a03 * k[3]
    adj02 = a13 * s[5] - a23 * s[4] + a33 * s[3]
    adj03 = a22 * s[4] - a12 * s[5] - a23 * s[3]
    adj11 = a00 * k[5] - a02 * k[2] + a03 * k[1]
    adj12 = a23 * s[2] - a03 * s[5] - a33 * s[1]
    adj13 = a02 * s[5] - a22 * s[2] + a23 * s[1]
    adj22 = a03 * s[4] - a13 * s[2] + a33 * s[0]
    adj23 = a12 * s[2] - a02 * s[4] - a23 * s[0]
    adj33 = a02 * s[3] - a12 * s[1] + a22 * s[0]
    by_column = ((adj00, adj01, adj02, adj03), (adj01, adj11, adj12, adj13), (adj02, adj12, adj22, adj23))
    vector = (adj03, adj13, adj23, adj33)
    largest = np.abs(adj33)
    for j, column in enumerate(by_column):  # component by component: (n,) temporaries only
        diagonal = np.abs(column[j])
        take = diagonal > largest
        largest = np.maximum(largest, diagonal)
        vector = tuple(np.where(take, a, b) for a, b in zip(column, vector))
    return np.array(vector)


#: The 2x2 minors s0..s5, k1..k5 of :func:`_minors`, each ``e[a] e[b] - e[c] e[d]`` over the entries
#: ``e`` in the order (a00, a11, a22, a33, a01, a02, a03, a12, a13, a23): rows a, b, c, d.
_MINOR_ENTRIES = np.array(
    [
        [0, 0, 0, 4, 4, 5, 5, 5, 7, 7, 2],
        [1, 7, 8, 7, 8, 8, 9, 3, 9, 3, 3],
        [4, 4, 4, 1, 1, 7, 6, 6, 8, 8, 9],
        [4, 5, 6, 5, 6, 6, 2, 9, 2, 9, 9],
    ]
).reshape(-1)

#: The adjugate's entries (00, 01, 02, 03, 11, 12, 13, 22, 23, 33) of :func:`_largest_column`, each
#: ``e1 m1 - e2 m2 +- e3 m3`` (``adj00 = a11 k5 - a12 k4 + a13 k3``, ...): the entries e1, e2, e3, the
#: minors m1, m2, m3 (rows 0-5 s0..s5, 6-10 k1..k5, as :func:`_grouped_minors` returns them), and the
#: sign of the third product.
_ADJUGATE_ENTRIES = np.array(
    [[1, 5, 8, 2, 0, 9, 5, 6, 7, 5], [7, 4, 9, 7, 5, 6, 2, 8, 5, 7], [8, 6, 3, 9, 6, 3, 9, 3, 9, 2]]
).reshape(-1)
_ADJUGATE_MINORS = np.array(
    [[10, 9, 5, 4, 10, 2, 5, 4, 2, 3], [9, 10, 4, 5, 7, 5, 2, 2, 4, 1], [8, 8, 3, 3, 6, 1, 1, 0, 0, 0]]
).reshape(-1)
_ADJUGATE_SIGN = np.array([1.0, -1.0, 1.0, -1.0, 1.0, -1.0, 1.0, 1.0, -1.0, 1.0])[:, None]
#: The symmetric 4x4 adjugate, row by row, from its 10 entries.
_SYMMETRIC = np.array([0, 1, 2, 3, 1, 4, 5, 6, 2, 5, 7, 8, 3, 6, 8, 9])


def _grouped_minors(entries: np.ndarray) -> np.ndarray:
    """The minors s0..s5, k1..k5 (11, n) of :func:`_minors` from the entries (10, n), in three calls."""
    f = entries.take(_MINOR_ENTRIES, 0)
    return f[:11] * f[11:22] - f[22:33] * f[33:]


def _minors(a00, a11, a22, a33, a01, a02, a03, a12, a13, a23):
    """The 2x2 minors of rows (0, 1) and of rows (2, 3) of a symmetric 4x4 matrix, by column pairs
    (0,1), (0,2), (0,3), (1,2), (1,3), (2,3): the pieces of its determinant and adjugate."""
    if a00.shape[-1] <= _GROUPED:
        m = _grouped_minors(np.array((a00, a11, a22, a33, a01, a02, a03, a12, a13, a23)))
        return tuple(m[:6]), (m[5], *m[6:])
    s = (
        a00 * a11 - a01 * a01,
        a00 * a12 - a01 * a02,
        a00 * a13 - a01 * a03,
        a01 * a12 - a11 * a02,
        a01 * a13 - a11 * a03,
        a02 * a13 - a12 * a03,
    )
    k = (
        s[5],
        a02 * a23 - a03 * a22,
        a02 * a33 - a03 * a23,
        a12 * a23 - a13 * a22,
        a12 * a33 - a13 * a23,
        a22 * a33 - a23 * a23,
    )
    return s, k


def _polish(
    q: np.ndarray, H: np.ndarray, x: np.ndarray, y: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """One Newton step for ``max trace(exp([w]) R H)`` from the rotations R of quaternions q (4, n).

    With ``A = R H``, the gradient in ``w`` is ``b = sum_a (R x_a) x (y_a - R x_a)`` (the
    antisymmetric part of A, computed from the residuals) and the Hessian is
    ``-(trace(A) I - sym(A))``; the step is ``w = (trace(A) I - sym(A))^-1 b``. Returns the
    stepped quaternions, whether they are certified (``trace(A) I - sym(A)`` positive definite,
    a strict maximum, and the step so small that the next, about ``|w|^2 trace(A) / h_min``
    with ``h_min`` its smallest eigenvalue, is below ``_CERTIFIED``), and whether that matrix
    was positive definite.
    """
    R = _matrices_from_quaternions(q)
    A = np.einsum("ijn,jkn->ikn", R, H)
    r = np.einsum("ijn,jan->ian", R, x)
    Q = np.einsum("ian,jan->ijn", r, y - r)
    b = (Q[1, 2] - Q[2, 1], Q[2, 0] - Q[0, 2], Q[0, 1] - Q[1, 0])
    trace = A[0, 0] + A[1, 1] + A[2, 2]
    h00, h11, h22 = trace - A[0, 0], trace - A[1, 1], trace - A[2, 2]
    h01, h02, h12 = -0.5 * (A[0, 1] + A[1, 0]), -0.5 * (A[0, 2] + A[2, 0]), -0.5 * (A[1, 2] + A[2, 1])
    g00, g11, g22 = h11 * h22 - h12 * h12, h00 * h22 - h02 * h02, h00 * h11 - h01 * h01
    g01, g02, g12 = h02 * h12 - h01 * h22, h01 * h12 - h02 * h11, h01 * h02 - h00 * h12
    det = h00 * g00 + h01 * g01 + h02 * g02
    h_trace = h00 + h11 + h22
    positive = (h_trace > 0) & (g00 + g11 + g22 > 0) & (det > 0)
    half = 0.5 / det
    wx = (g00 * b[0] + g01 * b[1] + g02 * b[2]) * half  # half the step: the quaternion's
    wy = (g01 * b[0] + g11 * b[1] + g12 * b[2]) * half
    wz = (g02 * b[0] + g12 * b[1] + g22 * b[2]) * half
    # exp([w]) R, to second order: the quaternion (1, w/2) (x) q, normalised
    q0, q1, q2, q3 = q
    stepped = np.array(
        [
            q0 - wx * q1 - wy * q2 - wz * q3,
            q1 + wx * q0 + wy * q3 - wz * q2,
            q2 + wy * q0 + wz * q1 - wx * q3,
            q3 + wz * q0 + wx * q2 - wy * q1,
        ]
    )
    stepped /= np.sqrt(np.einsum("kn,kn->n", stepped, stepped))
    # |w|^2 trace / h_min <= CERTIFIED, with |w|^2 = 4 (wx^2 + wy^2 + wz^2), h_min >= 4 det / h_trace^2
    certified = positive & ((wx * wx + wy * wy + wz * wz) * trace * h_trace * h_trace <= _CERTIFIED * det)
    return stepped, certified, positive


def _matrices_from_quaternions(q: np.ndarray) -> np.ndarray:
    """Rotation matrices (3, 3, n) of unit quaternions (w, x, y, z) (4, n)."""
    w, a, b, c = q
    ww, aa, bb, cc = w * w, a * a, b * b, c * c
    ab, ac, bc, wa, wb, wc = a * b, a * c, b * c, w * a, w * b, w * c
    return np.array(
        [
            [ww + aa - bb - cc, 2.0 * (ab - wc), 2.0 * (ac + wb)],
            [2.0 * (ab + wc), ww - aa + bb - cc, 2.0 * (bc - wa)],
            [2.0 * (ac - wb), 2.0 * (bc + wa), ww - aa - bb + cc],
        ]
    )


def _svd_rotations(H: np.ndarray) -> np.ndarray:
    """Umeyama's rotations ``V diag(1, 1, det(V U^T)) U^T`` for ``H = U S V^T`` (k, 3, 3)."""
    U, _, Vt = np.linalg.svd(H)
    V = np.swapaxes(Vt, -1, -2)
    Ut = np.swapaxes(U, -1, -2)
    sign = np.sign(np.linalg.det(V @ Ut))
    V[..., 2] *= np.where(sign == 0, 1.0, sign)[..., None]
    return V @ Ut


def pose_sensitivities(
    points_local: np.ndarray,
    points_world: np.ndarray,
    used: np.ndarray | None,
    R_world_part: np.ndarray,
    t_world_part: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """d(pose)/d(local marks) and d(pose)/d(world marks), shapes (..., 6, M, 3) each.

    The first-order change of each least-squares pose of ``fit_poses`` with each coordinate of
    each used mark, by the implicit function theorem on the fit's optimality conditions (exact:
    the residual terms are kept, this is not the Gauss-Newton approximation).

    Convention: the pose change is ``theta = (omega, tau)`` (rad, mm), both in the world frame,
    with the perturbed pose ``R' = exp([omega]_x) R``, ``t' = t + tau``: a point ``x`` of the
    part (part frame) moves from ``R x + t`` to ``R x + t + omega x (R x) + tau`` to first
    order. ``omega`` thus turns about the part frame's origin ``t``, and ``tau`` is the motion
    of that origin (for the motion of the marks' centroid ``c``, use
    ``tau + omega x (c - t)``). Entry ``[..., i, a, j]`` is ``d theta_i / d p[a, j]``: ``i`` in
    0..5 over ``(omega_x, omega_y, omega_z, tau_x, tau_y, tau_z)``, mark ``a``, coordinate
    ``j``. It is zero for marks not used, and NaN everywhere in a pose that was not fitted
    (non-finite ``R`` or ``t``, fewer than 3 used marks) or that is not a strict minimum
    (collinear marks).

    Derivation. With ``e_a = p_a - R p0_a - t``, the fit is optimal where
    ``g_omega = sum_a (R p0_a + t - c) x e_a = 0`` and ``g_tau = sum_a e_a = 0`` (sums over the
    used marks), here with ``c = R mean0 + t`` the fitted centroid, about which the two
    conditions decouple. In the pose change ``theta' = (omega, tau')`` about ``c``, a part
    point at ``x`` moving by ``omega x (x - c) + tau'``, their derivatives are
    ``d g / d theta' = diag(A - trace(A) I, -n I)``, with ``A = sum_a q_a (p_a - c)^T`` and
    ``q_a = R (p0_a - mean0)`` (the residuals are in ``p_a - c = q_a + e_a``), and
    ``d g / d p_a = ([q_a]_x ; I)``, ``d g / d p0_a = (-[p_a - c]_x R ; -R)``. Then
    ``d theta' = -(d g / d theta')^-1 dg`` and ``tau = tau' + (c - t) x omega``.

    Parameters
    ----------
    points_local : array_like, shape (..., M, 3), mm
        Mark coordinates in the part's frame, as given to ``fit_poses``.
    points_world : array_like, shape (..., M, 3), mm
        Measured mark coordinates in the world frame, as given to ``fit_poses``.
    used : array_like of bool, shape (..., M), or None
        The marks used, as given to ``fit_poses`` (None: those finite in both point sets).
    R_world_part : array_like, shape (..., 3, 3)
        The fitted rotations (``PoseFit.R_world_part``).
    t_world_part : array_like, shape (..., 3), mm
        The fitted translations (``PoseFit.t_world_part``).

    Returns
    -------
    d_local : ndarray, shape (..., 6, M, 3)
        ``d theta / d points_local`` (rad/mm in rows 0-2, dimensionless in rows 3-5), per pose.
        Where one set of local marks is broadcast over many poses, a change of a local mark
        changes every one of those poses by its own entry.
    d_world : ndarray, shape (..., 6, M, 3)
        ``d theta / d points_world``.

    Notes
    -----
    Work and memory are linear in the batch, which is processed in chunks; the results
    themselves take ``2 * 6 * M * 3`` floats per pose.
    """
    p0, p, used, batch = _broadcast_marks(points_local, points_world, used)
    R = np.asarray(R_world_part, dtype=float)
    t = np.asarray(t_world_part, dtype=float)
    batch = np.broadcast_shapes(batch, R.shape[:-2], t.shape[:-1])
    n_marks = p.shape[-2]
    p0 = _broadcast(p0, batch + p0.shape[-2:])
    p = _broadcast(p, batch + p.shape[-2:])
    used = None if used is None else _broadcast(used, batch + used.shape[-1:])
    R = _broadcast(R, batch + (3, 3))
    t = _broadcast(t, batch + (3,))
    d_local = np.empty(batch + (6, n_marks, 3))
    d_world = np.empty(batch + (6, n_marks, 3))
    step = max(1, _CHUNK_MARKS // max(2 * n_marks, 1))
    _by_chunks(_sensitivity_chunk, batch, step, (p0, p, R, t, used), (d_local, d_world))
    return d_local, d_world


def _sensitivity_chunk(
    X: np.ndarray,
    Y: np.ndarray,
    R: np.ndarray,
    t: np.ndarray,
    used: np.ndarray | None,
    local_out: np.ndarray,
    world_out: np.ndarray,
) -> None:
    """``pose_sensitivities`` for one chunk of n poses: marks (n, M, 3), R (n, 3, 3), t (n, 3).

    Every block is ``B [v_a]_x`` for a 3x3 matrix B per pose and a vector per mark: with
    ``K = (trace(A) I - A)^-1`` and ``l = c - t``, d omega / d p_a = ``K [q_a]_x``,
    d tau / d p_a = ``[l]_x K [q_a]_x + I / n``, and, as ``[u]_x R = R [R^T u]_x``,
    d omega / d p0_a = ``-K R [v_a]_x``, d tau / d p0_a = ``-[l]_x K R [v_a]_x - R / n`` with
    ``v_a = R^T (p_a - c)``.
    """
    n, n_marks = X.shape[:2]
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        x, y, ok, counts, m0, _ = _centred_marks(X, Y, used)
        Rn = np.ascontiguousarray(R.transpose(1, 2, 0))
        lever = np.einsum("ijn,jn->in", Rn, m0)  # the fitted centroid c from the part's origin: c - t
        q = np.einsum("ijn,jan->ian", Rn, x)  # R (p0_a - mean0), zero where not used
        u = np.where(ok, Y.transpose(2, 1, 0) - (lever + t.T)[:, None], 0.0)  # p_a - c
        v = np.einsum("jin,jan->ian", Rn, u)  # R^T (p_a - c)
        A = np.einsum("ian,jan->ijn", q, u)
        trace = A[0, 0] + A[1, 1] + A[2, 2]
        h = -A
        for i in range(3):
            h[i, i] += trace
        K = np.empty_like(h)  # (trace(A) I - A)^-1, by cofactors
        if n <= _GROUPED:  # the nine in three calls (as the minors of Horn's matrices)
            f = h.reshape(9, n).take(_COFACTOR_ROWS, 0)
            np.subtract(f[:9] * f[9:18], f[18:27] * f[27:], K.reshape(9, n))
        else:
            for i in range(3):
                i1, i2 = (i + 1) % 3, (i + 2) % 3
                for j in range(3):
                    j1, j2 = (j + 1) % 3, (j + 2) % 3
                    K[j, i] = h[i1, j1] * h[i2, j2] - h[i1, j2] * h[i2, j1]
        det = h[0, 0] * K[0, 0] + h[0, 1] * K[1, 0] + h[0, 2] * K[2, 0]
        K /= det
        sym = 0.5 * (h + h.transpose(1, 0, 2))
        minors = (sym[1, 1] * sym[2, 2] - sym[1, 2] ** 2 + sym[0, 0] * sym[2, 2] - sym[0, 2] ** 2) + (
            sym[0, 0] * sym[1, 1] - sym[0, 1] ** 2
        )
        valid = (
            np.isfinite(Rn).all(axis=(0, 1))
            & np.isfinite(lever + t.T).all(axis=0)
            & (counts >= 3)
            & (sym[0, 0] + sym[1, 1] + sym[2, 2] > 0)
            & (minors > 0)
            & (det > 0)
        )
        KR = -np.einsum("ikn,kjn->ijn", K, Rn)
        share = ok / np.maximum(counts, 1)  # 1 / n for the used marks, (M, n)
        for out, B, w in ((world_out, K, q), (local_out, KR, v)):
            D = np.empty((6, 3, n_marks, n))  # [row of theta, coordinate, mark, pose]
            _rows_cross(np.concatenate([B, _columns_cross(lever, B)]), w, D)
            if out is world_out:
                for j in range(3):
                    D[3 + j, j] += share
            else:
                D[3:] -= Rn[:, :, None, :] * share
            out[...] = D.transpose(3, 0, 2, 1)
            out[~valid] = np.nan


#: The cofactors ``K[j, i] = h[i1, j1] h[i2, j2] - h[i1, j2] h[i2, j1]`` (``i1 = i + 1``, ``i2 = i + 2``
#: mod 3, likewise j) of a 3x3 matrix, entry ``3 j + i`` of ``K``, as rows of ``h.reshape(9, n)``: the
#: four factors, each over the nine entries.
_COFACTOR_ROWS = np.array(
    [
        [3 * ((k % 3 + 1) % 3) + (k // 3 + 1) % 3 for k in range(9)],
        [3 * ((k % 3 + 2) % 3) + (k // 3 + 2) % 3 for k in range(9)],
        [3 * ((k % 3 + 1) % 3) + (k // 3 + 2) % 3 for k in range(9)],
        [3 * ((k % 3 + 2) % 3) + (k // 3 + 1) % 3 for k in range(9)],
    ]
).reshape(-1)


def _rows_cross(B: np.ndarray, v: np.ndarray, out: np.ndarray) -> None:
    """``out = B @ [v_a]_x`` for matrices B (k, 3, n) and vectors v (3, M, n): out (k, 3, M, n).

    Row i of ``B [v]_x`` is ``B[i] x v``.
    """
    b0, b1, b2 = B[:, 0, None, :], B[:, 1, None, :], B[:, 2, None, :]
    np.multiply(b1, v[2], out=out[:, 0])
    out[:, 0] -= b2 * v[1]
    np.multiply(b2, v[0], out=out[:, 1])
    out[:, 1] -= b0 * v[2]
    np.multiply(b0, v[1], out=out[:, 2])
    out[:, 2] -= b1 * v[0]


def _columns_cross(c: np.ndarray, B: np.ndarray) -> np.ndarray:
    """``[c]_x @ B`` for vectors c (3, n) and matrices B (3, 3, n): each column crossed with c."""
    return np.stack([c[1] * B[2] - c[2] * B[1], c[2] * B[0] - c[0] * B[2], c[0] * B[1] - c[1] * B[0]])


def relative_motion(
    R_world_1: np.ndarray, t_world_1: np.ndarray, R_world_2: np.ndarray, t_world_2: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Motion of part 2 seen from part 1 (method.md, section 2; paper eq. 6).

    ``R_1_2 = R_world_1^T R_world_2`` and ``t_1_2 = R_world_1^T (t_world_2 - t_world_1)``: a
    point with reference coordinates ``x`` fixed on part 2 sits at ``R_1_2 @ x + t_1_2`` in
    part 1's frame.

    Parameters
    ----------
    R_world_1, R_world_2 : array_like, shape (..., 3, 3)
    t_world_1, t_world_2 : array_like, shape (..., 3), mm

    Returns
    -------
    R_1_2 : ndarray, shape (..., 3, 3)
    t_1_2 : ndarray, shape (..., 3), mm
    """
    R_1_world = np.swapaxes(np.asarray(R_world_1, dtype=float), -1, -2)
    R_1_2 = R_1_world @ R_world_2
    t_1_2 = np.einsum("...ij,...j->...i", R_1_world, np.asarray(t_world_2) - np.asarray(t_world_1))
    return R_1_2, t_1_2
