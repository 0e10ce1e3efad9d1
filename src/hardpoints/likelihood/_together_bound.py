"""The Cramer-Rao bound of a tree of ideal joints solved together, per load case, for a plan.

:func:`~._mechanism.fit_mechanism` solves a mechanism's ideal joints together: every part's shape
and every joint's frames are global unknowns, and per load case the root's pose and every joint's
coordinates. Its covariance is the inverse of the reduced information, the per-load-case unknowns
eliminated (a Schur complement per load case)::

    S(set) = sum_{l in set} S_l,    S_l = H_gg,l - H_lg,l^T H_ll,l^-1 H_lg,l

(``H_..,l``: load case ``l``'s blocks of ``J^T J``, ``J`` the weighted Jacobian of its marks), so
the bound of any set of load cases is a sum of per-candidate terms and one inverse.
:class:`MechanismInformation` evaluates ``S_l`` at a known (simulated) truth, once per candidate,
with :mod:`._mechanism`'s own model, tree, Jacobians and reported vectors; ``hardpoints plan``
sums them over thousands of sets.

A joint's reported location depends on the global unknowns and on the reference load case's own
(the root's pose there, the joints' coordinates there), which every set holds. With ``G = [G_g
G_x]`` the location's derivatives (central differences, as ``fit_mechanism``'s covariance takes
them) and ``X_r = H_rr^-1 H_rg``, the covariance ``fit_mechanism`` reports,
``G C G^T`` with ``C`` the joint covariance of ``g`` and ``x_r``, is::

    K S^-1 K^T + F,    K = G_g - G_x X_r,    F = G_x H_rr^-1 G_x^T

(``cov(g) = S^-1``, ``cov(x_r, g) = -X_r S^-1``, ``cov(x_r) = H_rr^-1 + X_r S^-1 X_r^T``): ``K`` and
``F`` come from the reference load case alone. The bound is the information at the truth:
``fit_mechanism(noise_correction=False)`` on noise-free marks reports it; with noise, its
covariance corrects the information at the estimate for the noise-made excess (its expectation
at the truth is this information).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import replace

import numpy as np

from ..joints import Params
from ..joints._motions import MOTIONS
from ..kinematics import fit_poses
from ._estimate import SINGULAR_INFORMATION
from ._mechanism import (
    IdealJoint,
    _batched_vectors,
    _differenced,
    _layout,
    _Model,
    _moved_states,
    _normal_equations,
    _pairs,
    _predict,
    _start_state,
    spanning_forest,
)
from ._solver import reduced_information

__all__ = ["MechanismInformation", "mechanism_cramer_rao_bound"]


class MechanismInformation:
    """A tree of ideal joints' information, per candidate load case, and the bound of any set.

    Parameters
    ----------
    points : ndarray, shape (L, P, M, 3), mm
        Every part's marks in each candidate load case, noise-free (NaN pads a part with fewer
        marks); every part must have at least 3 non-collinear marks in every load case.
    parts : sequence of str, length P
    joints : sequence of IdealJoint
        The ideal joints; they must form a tree (or several: a forest).
    params : mapping of str to Params
        Each joint's truth, in the closed-form estimators' convention (the world frame of the
        reference load case, where every part's frame is that frame).
    reference : int
        The load case every set holds (its state carries the reported locations).
    noise_mm : float
        Mark noise, 1-sigma per coordinate, mm.

    Attributes
    ----------
    names : tuple of str
        The joints with a location (every type but prismatic), in the order of ``joints``.
    S : ndarray, shape (L, n_g, n_g)
        Each load case's information about the global unknowns (every part's shape, every joint's
        frames), its own unknowns eliminated.
    residual_mm : float
        The largest distance of a mark predicted down the tree at the truth from its given
        position: the state's consistency with the marks (the simulator's tolerance).

    Raises
    ------
    MechanismError
        A loop of ideal joints, a joint on parts not given, names not unique.
    """

    def __init__(
        self,
        points: np.ndarray,
        parts: Sequence[str],
        joints: Sequence[IdealJoint],
        params: Mapping[str, Params],
        reference: int,
        noise_mm: float,
    ) -> None:
        points = np.asarray(points, dtype=float)
        parts, joints = tuple(parts), tuple(joints)
        model, state = _true_state(points, parts, joints, params, reference, noise_mm)
        self.reference = int(reference)
        layout = _layout(model, state)
        per_case = [_case_equations(model, state, layout, l) for l in range(len(points))]
        self.S = np.stack([S for S, _ in per_case])
        predicted = _predict(model, state)
        self.residual_mm = max(
            float(np.max(np.linalg.norm(np.where(w > 0, p - y, 0.0), axis=-1)))
            for p, y, w in zip(predicted, _marks(points, model), model.w, strict=True)
        )
        H_rr, H_rg = per_case[reference][1]
        moved = _moved_states(model, state, layout, state.case(reference))
        maps = {
            j: _location_map(model, state, layout, moved, j, reference, H_rr, H_rg)
            for j in range(len(joints))
        }
        located = [j for j, m in maps.items() if m is not None]
        self.names = tuple(joints[j].name for j in located)
        self._K = np.stack([maps[j][0] for j in located])  # (J, 3, n_g)
        self._F = np.stack([maps[j][1] for j in located])  # (J, 3, 3)

    def information(self, members: np.ndarray) -> np.ndarray:
        """The reduced information (n_g, n_g) of the load cases ``members`` (the reference among them)."""
        return self.S[np.asarray(members)].sum(axis=0)

    def covariances(self, S: np.ndarray) -> np.ndarray:
        """Every located joint's bound (B, J, 3, 3) mm^2 for reduced informations ``S`` (B, n_g, n_g).

        NaN for every joint where ``S`` is singular (scaled to a unit diagonal, its smallest
        eigenvalue below 1e-12, as ``fit_mechanism`` judges its information): the set does not
        determine the tree.
        """
        S = np.asarray(S, dtype=float)
        d = np.sqrt(np.maximum(np.einsum("bii->bi", S), 1e-300))
        scaled = S / (d[:, :, None] * d[:, None, :])
        regular = np.isfinite(scaled).all(axis=(1, 2))
        regular[regular] = np.linalg.eigvalsh(scaled[regular])[:, 0] >= SINGULAR_INFORMATION
        J = len(self.names)
        out = np.full((len(S), J, 3, 3), np.nan)
        if regular.any():
            K = self._K.reshape(3 * J, -1) / d[regular][:, None, :]  # (B, 3 J, n_g)
            KP = np.linalg.solve(scaled[regular], np.swapaxes(K, 1, 2))  # (B, n_g, 3 J)
            full = (K @ KP).reshape(-1, J, 3, J, 3)
            out[regular] = np.einsum("bjkjl->bjkl", full) + self._F
        return out

    def covariance(self, members: np.ndarray) -> np.ndarray:
        """Every located joint's (J, 3, 3) mm^2 bound for the load cases ``members`` (indices; the
        reference among them); NaN when the set does not determine the tree."""
        return self.covariances(self.information(members)[None])[0]


def mechanism_cramer_rao_bound(
    points: np.ndarray,
    parts: Sequence[str],
    joints: Sequence[IdealJoint],
    params: Mapping[str, Params],
    *,
    sigma_mm: float,
    reference: int = 0,
) -> dict[str, np.ndarray]:
    """The Cramer-Rao bound of the locations of a tree of ideal joints solved together, at the truth.

    The covariance :func:`~._mechanism.fit_mechanism` reports (``noise_correction=False``) on the
    noise-free marks ``points``: :class:`MechanismInformation` of every load case given.

    Returns
    -------
    dict of str to ndarray, shape (3, 3), mm^2
        Each joint with a location, in the world frame of the reference load case.
    """
    information = MechanismInformation(points, parts, joints, params, reference, sigma_mm)
    covariance = information.covariance(np.arange(len(points)))
    return dict(zip(information.names, covariance, strict=True))


def _marks(points: np.ndarray, model: _Model) -> tuple[np.ndarray, ...]:
    """Each part's given marks (L, M_p, 3), its used marks only (the model's order)."""
    active = [np.isfinite(points[:, p]).all(axis=(0, -1)) for p in range(points.shape[1])]
    return tuple(points[:, p][:, a] for p, a in enumerate(active))


def _true_state(points, parts, joints, params, reference, noise_mm):
    """``fit_mechanism``'s model and its state at the truth: each part's shape and poses from the
    fits of its noise-free marks, each joint's frames from its true parameters and its coordinates
    from the relative motions (:func:`~._mechanism._start_state`, as the pairwise starts make it)."""
    L, P = points.shape[:2]
    pairs = _pairs(joints, parts)
    forest = spanning_forest(P, pairs, [j.name for j in joints])
    active = np.isfinite(points).all(axis=(0, -1))  # (P, M)
    fit = fit_poses(points[reference][None], points)
    weight = 1.0 / float(noise_mm)
    y = tuple(np.zeros((L, int(a.sum()), 3)) for a in active)
    w = tuple(np.full((L, int(a.sum()), 3), weight) for a in active)
    model = _Model(tuple(MOTIONS[j.kind] for j in joints), pairs, forest, y, w)
    starts = [(points[reference, p], fit.R_world_part[:, p], fit.t_world_part[:, p]) for p in range(P)]
    state = _start_state(model, starts, active, [params[j.name] for j in joints], reference)
    return model, state


def _case_equations(model: _Model, state, layout, l: int):
    """Load case ``l``'s reduced information ``S_l`` (n_g, n_g) and its own blocks ``(H_ll, H_lg)``.

    One load case at a time: ``_normal_equations`` sums ``H_gg`` over the load cases it is given
    (what the solver needs), and each candidate's own is wanted here; this runs once per candidate,
    not per set evaluated."""
    one = replace(model, y=tuple(y[l : l + 1] for y in model.y), w=tuple(w[l : l + 1] for w in model.w))
    neq = _normal_equations(one, state.case(l), layout)
    S, _ = reduced_information(neq)
    return S, (neq.H_ll[0], neq.H_lg[0])


def _location_map(
    model: _Model, state, layout, moved, j: int, reference: int, H_rr: np.ndarray, H_rg: np.ndarray
):
    """Joint ``j``'s location covariance as ``K S^-1 K^T + F`` (module docstring): ``K`` (3, n_g),
    ``F`` (3, 3), from the location's central differences along every unknown (global, then the
    reference load case's own), as ``fit_mechanism`` takes them (``moved``: the reference load
    case's state moved along each, :func:`~._mechanism._moved_states`); None for a joint whose type
    reports no location (a prismatic joint)."""
    one = state.case(reference)
    predicted = _predict(model, one)
    i1, i2 = model.pairs[j]
    near = np.concatenate([predicted[i1][0], predicted[i2][0]]).mean(axis=0)
    _, vectors = _batched_vectors(model, moved, j, near)
    nominal, G = _differenced(vectors, moved.steps)
    if "location" not in nominal:
        return None
    at = 3 * list(nominal).index("location")
    G = G[at : at + 3]  # (3, n_g + n_x)
    G_g, G_x = G[:, : layout.n_g], G[:, layout.n_g :]
    K = G_g - G_x @ np.linalg.solve(H_rr, H_rg)
    F = G_x @ np.linalg.solve(H_rr, G_x.T)
    return K, 0.5 * (F + F.T)
