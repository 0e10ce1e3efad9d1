"""What each load case tells the fit about its free parameters: the information a plan sums.

For load case ``l``, take the rows of the fit's Jacobian (:meth:`._solve.Problem.jacobian`, at the
model's own values, its marks noise-free and the scene the identity) and split the columns into
the scaled parameters ``J_p``, the marks' design coordinates ``J_m`` (in the gauge's subspace: the
chassis marks keep their given centroid and orientation, :func:`._solve.gauge_basis`) and the
case's own scene motion ``J_s``. The case's information about (parameters, marks), its scene
eliminated (a Schur complement), per mm^2 of noise::

    S_l = B_l^T B_l - B_l^T J_s (J_s^T J_s)^-1 J_s^T B_l,      B_l = [J_p  J_m]

A set of load cases informs by the sum of its cases' ``S_l``. The marks, shared by every case,
are eliminated from the sum::

    N = S_pp - S_pm S_mm^+ S_mp

which is ``Jr^T Jr``, the fit's reduced Jacobian of the set (every nuisance unknown projected
out). Its inverse on the directions the data see, times the noise variance, is the fit's marginal
covariance (:func:`._identifiability.identifiability`); ``tests/fit/test_information.py`` checks
the sum against the fit's own covariance of the noise-free simulated set.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import InputError
from ..measurement import Measurement
from ..sim import solve
from ..sim._model import Model
from ..sim._solver import assemble
from ._equilibrium import equilibrium
from ._fit import _observations, _problem
from ._identifiability import MAX_SIGMA, NULL_SHARE, candidates, with_extra_loads
from ._parameters import Parameters

__all__ = ["FitInformation", "Marginal", "load_case_information"]

#: A direction of the summed information whose eigenvalue is below this fraction of the largest is
#: taken as one the data do not see (infinite variance). The fit's test is a singular value of the
#: reduced Jacobian below 1e-8 of the largest (1e-16 in eigenvalues), from an SVD; a sum of
#: informations, the marks eliminated, is accurate only to about 1e-16 of its largest eigenvalue
#: times the conditioning of the marks' block, so its test is a singular value below 1e-6 of the
#: largest: such a direction's 1-sigma is a million times the best one's, not determined either way.
NULL_INFORMATION = 1e-12

#: The marks' block is pseudo-inverted below this fraction of its largest eigenvalue (unit diagonal).
MARKS_RCOND = 1e-13


@dataclass(frozen=True, eq=False)
class Marginal:
    """The marginal covariance of the fit's free parameters for one or a batch of sets of load cases.

    Attributes
    ----------
    covariance : ndarray, shape (..., P, P)
        Of the internal coordinates (mm for a coordinate, the natural logarithm for a stiffness or
        a rate, N for a force or a preload); zero along the directions the data do not see.
    sigma : ndarray, shape (..., P)
        Marginal 1-sigma of each internal coordinate (for a stiffness: its relative 1-sigma,
        sigma / value, as the fit reports it); inf where a direction the data do not see touches it.
    determined : ndarray of bool, shape (..., P)
        As the fit judges it: not touched by such a direction, and a 1-sigma of at most 50 scaled
        units (50 mm, or 50%).
    """

    covariance: np.ndarray
    sigma: np.ndarray
    determined: np.ndarray


@dataclass(frozen=True, eq=False)
class FitInformation:
    """Each load case's information about the fit's free parameters and the marks (module docstring).

    Attributes
    ----------
    parameters : Parameters
        The model's free parameters (its ``[fit] free`` list).
    inputs : ndarray, shape (L, n_inputs)
        The load cases solved (of those given): N for a load, mm for a drive.
    solved : ndarray of bool, shape (L_given,)
        Which of the load cases given have an equilibrium (the others are left out of ``S``).
    S : ndarray, shape (L, P + q, P + q)
        Per load case, per mm^2 of noise: the information about the scaled parameters (the first
        P; one unit is 1 mm or 1%) and the ``q`` mark increments, the case's scene eliminated.
    remedy_labels : tuple of str
        The fit's candidate load cases (``docs/fit.md``, which load case would determine it): each
        input beyond the range of ``inputs``, a longitudinal and a lateral force at the point of
        each input's load, a camber couple; those with an equilibrium. Empty unless asked for.
    remedy_S : ndarray, shape (C, P + q, P + q)
        Their information, as ``S``.
    """

    parameters: Parameters
    inputs: np.ndarray
    solved: np.ndarray
    S: np.ndarray
    remedy_labels: tuple[str, ...]
    remedy_S: np.ndarray

    @property
    def n_parameters(self) -> int:
        return len(self.parameters)

    def information(self, members: np.ndarray) -> np.ndarray:
        """The information (P + q, P + q) of the load cases ``members`` (indices into ``inputs``)."""
        return self.S[np.asarray(members, dtype=int)].sum(axis=0)

    def reduced(self, S: np.ndarray) -> np.ndarray:
        """``N = S_pp - S_pm S_mm^+ S_mp`` (..., P, P), the marks eliminated from informations ``S``
        (..., P + q, P + q): the fit's ``Jr^T Jr`` in scaled units, per mm^2 of noise."""
        P = self.n_parameters
        S_pp, S_mp, S_mm = S[..., :P, :P], S[..., P:, :P], S[..., P:, P:]
        d = np.sqrt(np.maximum(np.einsum("...ii->...i", S_mm), 1e-300))
        scaled = S_mm / (d[..., :, None] * d[..., None, :])
        S_mp = S_mp / d[..., :, None]
        try:  # the marks' block is positive definite when the chassis marks fix the gauge
            W = np.linalg.solve(np.linalg.cholesky(scaled), S_mp)
            N = S_pp - np.swapaxes(W, -1, -2) @ W
        except np.linalg.LinAlgError:  # else the minimum-norm elimination, as the fit's least squares
            inverse = np.linalg.pinv(scaled, rcond=MARKS_RCOND, hermitian=True)
            N = S_pp - np.swapaxes(S_mp, -1, -2) @ inverse @ S_mp
        return 0.5 * (N + np.swapaxes(N, -1, -2))

    def marginal(self, S: np.ndarray, noise_mm: float) -> Marginal:
        """The marginal covariance of the parameters for informations ``S`` (..., P + q, P + q).

        ``noise^2 N^-1`` on the directions the data see (eigenvalue of ``N`` at least
        :data:`NULL_INFORMATION` of the largest), in internal coordinates.
        """
        N = self.reduced(S)
        values, vectors = np.linalg.eigh(N)
        top = np.maximum(values[..., -1:], 1e-300)
        seen = values >= NULL_INFORMATION * top
        inverse = np.where(seen, 1.0 / np.where(seen, values, 1.0), 0.0)
        scaled = noise_mm**2 * (vectors * inverse[..., None, :]) @ np.swapaxes(vectors, -1, -2)
        touched = ((np.abs(vectors) > NULL_SHARE) & ~seen[..., None, :]).any(axis=-1)
        sigma_scaled = np.where(touched, np.inf, np.sqrt(np.clip(np.einsum("...ii->...i", scaled), 0, None)))
        scales = self.parameters.scales
        return Marginal(
            scales[:, None] * scaled * scales[None, :],
            sigma_scaled * scales,
            sigma_scaled <= MAX_SIGMA,
        )


def load_case_information(
    model: Model, inputs: np.ndarray, *, remedies: bool = False, reference: int = 0
) -> FitInformation:
    """Each load case's information about the free parameters of ``model`` (module docstring).

    At the model's own values: its free parameters as the file gives them, its marks (every mark of
    every measured body, measured in every load case, noise-free) and its equilibria.

    Parameters
    ----------
    model : Model
        Read from a file, with a ``[fit]`` table (:class:`Parameters`).
    inputs : ndarray, shape (L, n_inputs)
        The load cases: every input of ``model.inputs`` in that order (N, mm).
    remedies : bool
        Also the information of the fit's candidate load cases for the range of ``inputs``
        (:attr:`FitInformation.remedy_labels`).
    reference : int
        The load case (an index into ``inputs``) whose other inputs those candidates keep; if it has
        no equilibrium, the first load case that has one.

    Raises
    ------
    InputError
        No ``[fit]`` table, a model without measured marks, inputs of the wrong width, or no load
        case with an equilibrium.
    """
    params = Parameters(model)
    rows = np.asarray(inputs, dtype=float)
    where = f"the model {model.source}"
    if rows.ndim != 2 or rows.shape[1] != len(model.inputs) or not np.isfinite(rows).all():
        raise InputError(
            f"{where}: give every input of {list(model.inputs)} in each load case, as finite numbers "
            f"(an array of shape (L, {len(model.inputs)}), got shape {rows.shape})"
        )
    u = params.internal(params.values())
    at_values = params.apply(u)
    solved = np.asarray(solve(at_values, rows, max_steps=32, on_failure="keep").converged, dtype=bool)
    if not solved.any():
        raise InputError(f"{where} finds no equilibrium in any of the load cases given")
    S = _informations(params, at_values, u, rows[solved])
    labels: tuple[str, ...] = ()
    remedy_S = np.zeros((0,) + S.shape[1:])
    if remedies:
        kept = int(np.cumsum(solved)[reference] - 1) if solved[reference] else 0
        extra, cases = candidates(model, rows[solved], kept)
        extended = with_extra_loads(at_values, extra)
        wider = Parameters(extended)
        candidate_rows = np.array([c.inputs for c in cases]).reshape(len(cases), len(extended.inputs))
        if len(cases):
            works = np.asarray(solve(extended, candidate_rows, max_steps=32, on_failure="keep").converged)
            if works.any():
                labels = tuple(c.label for c, ok in zip(cases, works) if ok)
                remedy_S = _informations(
                    wider, extended, wider.internal(wider.values()), candidate_rows[works]
                )
    return FitInformation(params, rows[solved], solved, S, labels, remedy_S)


def _informations(params: Parameters, model: Model, u: np.ndarray, rows: np.ndarray) -> np.ndarray:
    """(L, P + q, P + q): each load case's information, its scene eliminated (module docstring)."""
    asm = assemble(model)
    state = equilibrium(model, rows, asm.origin, asm.size, max_steps=32)
    measurement = _noise_free(model, state)
    observations, keys, marks = _observations(measurement, model)
    problem = _problem(params, model, rows, asm.origin, asm.size, observations, keys, marks, _no_probe)
    L = len(rows)
    A = np.broadcast_to(np.eye(3), (L, 3, 3)).copy()
    J_p, J_n, _, _ = problem.jacobian(state, u, marks, A, np.zeros((L, 3)))
    # the rows of each case together: every mark is measured in every case
    order = np.argsort(observations.case, kind="stable")
    coordinates = (3 * order[:, None] + np.arange(3)).reshape(-1)
    J_p = (J_p * params.scales)[coordinates].reshape(L, -1, J_p.shape[1])
    J_n = J_n[coordinates].reshape(L, -1, J_n.shape[1])
    q = J_n.shape[2] - 6 * L  # the marks' columns come first, then 6 scene columns per case
    B = np.concatenate([J_p, J_n[:, :, :q]], axis=2)
    scene = np.stack([J_n[l, :, q + 6 * l : q + 6 * l + 6] for l in range(L)])
    Bt = np.swapaxes(B, 1, 2)
    H_sb = np.swapaxes(scene, 1, 2) @ B
    S = Bt @ B - np.swapaxes(H_sb, 1, 2) @ np.linalg.solve(np.swapaxes(scene, 1, 2) @ scene, H_sb)
    return 0.5 * (S + np.swapaxes(S, 1, 2))


def _no_probe(model: Model) -> np.ndarray:
    return np.zeros(0)


def _noise_free(model: Model, state) -> Measurement:
    """Every mark of every measured body in every load case of ``state``, in the chassis frame."""
    measured = [(b, body) for b, body in enumerate(model.bodies) if body.measured and body.mark_names]
    if not measured:
        raise InputError(f"the model {model.source} has no measured marks: add [bodies.<name>.marks]")
    L = state.R.shape[0]
    width = max(len(body.mark_names) for _, body in measured)
    points = np.full((L, len(measured), width, 3), np.nan)
    for p, (b, body) in enumerate(measured):
        points[:, p, : len(body.marks)] = (
            np.einsum("lij,mj->lmi", state.R[:, b], body.marks) + state.t[:, b][:, None]
        )
    labels = tuple(f"case{l}" for l in range(L))
    return Measurement(
        points=points,
        load_cases=labels,
        parts=tuple(body.name for _, body in measured),
        marks=tuple(body.mark_names for _, body in measured),
        reference=labels[0],
        source=f"the model {model.source}, noise-free",
    )
