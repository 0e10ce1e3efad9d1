"""One ideal joint's information per load case, for planning which load cases to measure.

:class:`JointInformation` evaluates the likelihood's information (:mod:`._estimate`) at a known
(simulated) joint, once per candidate load case, so that the bound of any set of load cases is a
sum and a small inverse (``hardpoints plan``: a greedy exchange over thousands of sets).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from ..kinematics import fit_poses, relative_motion
from ._estimate import SINGULAR_INFORMATION, _covariances, _default_near, _motion_of, state_at
from ._model import jacobians, shape_basis
from ._solver import NormalEquations

__all__ = ["JointInformation"]


class JointInformation:
    """One ideal joint's information, per candidate load case, and the bound of any set of them.

    Built on the likelihood's own pieces (:mod:`hardpoints.likelihood`): its state at the true
    joint and poses, its per-load-case Jacobians, and its propagation of the global unknowns'
    covariance to the reported location (through the reference load case's pose). Only the sum
    over the load cases is done here.

    Parameters
    ----------
    kind : str
        The joint type (one of :data:`~hardpoints.likelihood.ML_TYPES`).
    points : ndarray, shape (L, 2, M, 3), mm
        The two parts' marks (S1, S2) in each candidate load case, noise-free (NaN pads a part
        with fewer marks).
    params : Params
        The true joint, in the closed-form estimators' convention (S2's quantities in S2's frame,
        which coincides with S1's in the reference load case).
    reference : int
        The load case every set holds (its pose carries the reported location).
    noise_mm : float
        Mark noise, 1-sigma per coordinate, mm.

    Attributes
    ----------
    S : ndarray, shape (L, n_g, n_g)
        Each load case's information about the joint's and the shapes' unknowns, its own
        unknowns (poses, joint coordinates) eliminated.
    """

    def __init__(self, kind: str, points: np.ndarray, params, reference: int, noise_mm: float) -> None:
        motion = _motion_of(kind)
        L = len(points)
        fit = fit_poses(points[reference][None], points)
        R, t = fit.R_world_part, fit.t_world_part
        R_1_2, t_1_2 = relative_motion(R[:, 0], t[:, 0], R[:, 1], t[:, 1])
        marks = points[reference]
        used = np.broadcast_to(np.asarray(np.isfinite(marks).all(axis=-1)), (L,) + marks.shape[:2])
        sigma = np.full((L,) + marks.shape, float(noise_mm))
        poses = (R[:, 0], t[:, 0], R_1_2, t_1_2)
        problem, state = state_at(motion, marks, used, sigma, *poses, params, reference)
        self.bases = (shape_basis(state.shapes[0]), shape_basis(state.shapes[1]))
        _, A, B = jacobians(problem, state, self.bases)
        At = np.swapaxes(A, 1, 2)
        H_ll, H_lg = At @ A, At @ B
        #: S_l: each load case's information about the global unknowns, its own unknowns eliminated.
        self.S = np.swapaxes(B, 1, 2) @ B - np.swapaxes(H_lg, 1, 2) @ np.linalg.solve(H_ll, H_lg)
        self.S = 0.5 * (self.S + np.swapaxes(self.S, 1, 2))
        self.reference = reference
        self._near = _default_near(motion, state, reference)
        self._map, self._fixed = self._reported_map(motion, problem, state, H_ll[reference], H_lg[reference])

    def _reported_map(self, motion, problem, state, H_rr: np.ndarray, H_rg: np.ndarray):
        """The location's covariance as a linear function of ``P = S^-1``: ``K P K^T + F``.

        The reported location depends on the global unknowns and on the reference load case's
        own (its pose), which every set holds: with ``X_r = H_rr^-1 H_rg``, ``K = G_g - G_x X_r``
        and ``F = G_x H_rr^-1 G_x^T`` (``G``: the location's derivatives), whatever the other load
        cases. The likelihood's own propagation (:func:`hardpoints.likelihood._estimate._covariances`,
        fed the reference load case and a reduced information ``S``) is that map; it is read once,
        at ``P = I`` and ``I + E_ii`` (``k_i k_i^T``: each column of ``K`` up to its sign) and
        ``I + (E_ri + E_ir) / 2`` (the signs, against the largest column ``r``): ``K`` (3, n_g), ``F``.
        """
        reference = self.reference
        one_problem = replace(
            problem,
            y=tuple(y[reference : reference + 1] for y in problem.y),
            w=tuple(w[reference : reference + 1] for w in problem.w),
        )
        one_state = state.case(reference)
        eliminated = H_rg.T @ np.linalg.solve(H_rr, H_rg)
        n_l, n_g = H_rg.shape

        def location(P: np.ndarray) -> np.ndarray:
            neq = NormalEquations(
                H_rr[None], H_rg[None], eliminated + np.linalg.inv(P), np.zeros((1, n_l)), np.zeros(n_g), 0.0
            )
            report, _, _ = _covariances(one_problem, one_state, neq, self.bases, 0, self._near, 1.0)
            return report.block("location")

        eye = np.eye(n_g)
        base = location(eye)
        K = np.zeros((3, n_g))
        for i in range(n_g):  # P = I + E_ii: k_i k_i^T, k_i up to its sign
            values, vectors = np.linalg.eigh(location(eye + np.diag(eye[i])) - base)
            K[:, i] = np.sqrt(max(values[-1], 0.0)) * vectors[:, -1]
        r = int(np.argmax(np.linalg.norm(K, axis=0)))
        for j in range(n_g):  # P = I + (E_rj + E_jr) / 2: (k_r k_j^T + k_j k_r^T) / 2, the sign of k_j
            if j == r:
                continue
            E = np.zeros((n_g, n_g))
            E[r, j] = E[j, r] = 0.5
            if np.sum((location(eye + E) - base) * np.outer(K[:, r], K[:, j])) < 0:
                K[:, j] = -K[:, j]
        return K, base - K @ K.T

    def covariances(self, S: np.ndarray) -> np.ndarray:
        """The location's bound (B, 3, 3) mm^2 for reduced informations ``S`` (B, n_g, n_g) (NaN where
        ``S`` is singular: scaled to a unit diagonal, its smallest eigenvalue below 1e-12, as the
        likelihood has it)."""
        d = np.sqrt(np.maximum(np.einsum("bii->bi", S), 1e-300))
        scaled = S / (d[:, :, None] * d[:, None, :])
        regular = np.isfinite(scaled).all(axis=(1, 2))
        regular[regular] = np.linalg.eigvalsh(scaled[regular])[:, 0] >= SINGULAR_INFORMATION
        out = np.full((len(S), 3, 3), np.nan)
        if regular.any():
            P = np.linalg.inv(scaled[regular]) / (d[regular][:, :, None] * d[regular][:, None, :])
            out[regular] = self._map @ P @ self._map.T + self._fixed
        return out

    def information(self, members: np.ndarray) -> np.ndarray:
        """The reduced information (n_g, n_g) of the load cases ``members`` (the reference among them)."""
        return self.S[members].sum(axis=0)

    def covariance(self, members: np.ndarray) -> np.ndarray:
        """The (3, 3) mm^2 bound of the location for the load cases ``members`` (indices; the
        reference among them); NaN when the set does not determine the joint."""
        return self.covariances(self.information(members)[None])[0]
