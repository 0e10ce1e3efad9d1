"""The least squares of the fit: model parameters, mark positions and scene motions at once.

Observation model, for mark ``m`` of body ``b`` measured in load case ``l``::

    y_lbm = A_l (R_lb(p) mu_bm + t_lb(p)) + b_l + noise

``R_lb, t_lb`` is the model's equilibrium pose of the body in the chassis frame (a function of the
free parameters ``p``), ``mu_bm`` the mark's design coordinates (unknown: no load case is the
design position) and ``(A_l, b_l)`` the rigid motion of the whole scene in load case ``l`` (the
car body moves and the CMM is placed again). The loss is ``sum |y - yhat|^2`` (mm^2) over every
measured coordinate.

Unknowns and their increments: ``p`` in internal coordinates (:mod:`._parameters`), scaled by
each parameter's scale; ``mu`` in mm; the scene by ``yhat <- exp(dw) (yhat - o_l) + o_l + db`` with
``o_l`` the centroid of the marks measured in case ``l``. Levenberg-Marquardt with Marquardt's
diagonal scaling and the analytic Jacobian: ``d yhat / d mu = A R``, the scene's columns, and
``d yhat / dp = A (dc_b + dtheta_b x (x - c_b))`` with the poses' derivatives from the implicit
function theorem (:func:`._equilibrium.sensitivities`).

Weak directions: the parameter columns are reduced by projecting out everything the nuisance
unknowns (marks, scene) can explain; a singular direction ``v`` of the scaled reduced Jacobian
with singular value ``s`` is weak when ``s < RANK_TOLERANCE * s_max`` (numerically singular, as a
gauge is) or when its 1-sigma ``noise / s`` exceeds :data:`MAX_SIGMA` scaled units (50 mm, or 50%
of a stiffness). The steps are taken in the complement of the weak directions, which are held at
their start.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ..errors import HardpointsError
from ..geometry import matrices_from_rotvecs, skew
from ..sim._model import Model
from ._equilibrium import State, equilibrium, sensitivities

__all__ = ["Observations", "Problem", "Solution", "WeakDirection", "levenberg_marquardt", "weak_directions"]

#: A singular value of the scaled reduced Jacobian below this fraction of the largest is a
#: direction the data do not see at all (a gauge, a point along a revolute axis).
RANK_TOLERANCE = 1e-8
#: The iterations stop when a step lowers the cost by less than this fraction of it...
CONVERGED_DECREASE = 1e-8
#: ... or when the residual RMS is below this (mm): the data are reproduced to the solver's accuracy.
EXACT_MM = 1e-9
#: A direction whose 1-sigma exceeds this many scaled units (mm for a coordinate, percent for a
#: stiffness) is not determined by the data.
MAX_SIGMA = 50.0


@dataclass(frozen=True, eq=False)
class Observations:
    """The measured coordinates, flattened over (load case, part, mark).

    Attributes
    ----------
    y : ndarray, shape (n, 3), mm
        Measured mark coordinates (CMM frame of their load case).
    case : ndarray of int, shape (n,)
        Load case of each observation.
    body : ndarray of int, shape (n,)
        Model body index (0: the ground).
    mark : ndarray of int, shape (n,)
        Index of the mark among the fitted marks.
    part : ndarray of int, shape (n,)
        Index of the part in the measurement.
    centroid : ndarray, shape (L, 3), mm
        Centroid of the marks measured in each load case (the scene rotations turn about it).
    """

    y: np.ndarray
    case: np.ndarray
    body: np.ndarray
    mark: np.ndarray
    part: np.ndarray
    centroid: np.ndarray

    @property
    def n(self) -> int:
        """Number of measured marks (each gives 3 coordinates)."""
        return len(self.y)


@dataclass(frozen=True, eq=False)
class WeakDirection:
    """A combination of parameters the data do not determine.

    Attributes
    ----------
    vector : ndarray, shape (P,)
        Unit direction in scaled parameters (mm for a coordinate, percent for a stiffness).
    singular_value : float
        Its singular value in the scaled reduced Jacobian (mm of mark residual per scaled unit).
    sigma : float
        Its 1-sigma in scaled units at the noise level (inf for a singular direction).
    """

    vector: np.ndarray
    singular_value: float
    sigma: float


def weak_directions(
    J_params: np.ndarray, J_nuisance: np.ndarray, noise_mm: float
) -> tuple[np.ndarray, list[WeakDirection], np.ndarray]:
    """Split the scaled parameter space into determined and weak directions.

    Parameters
    ----------
    J_params : ndarray, shape (r, P)
        Derivative of the residuals with respect to the scaled parameters.
    J_nuisance : ndarray, shape (r, q)
        Derivative with respect to the nuisance unknowns (marks, scene).
    noise_mm : float
        Mark noise, 1-sigma per coordinate.

    Returns
    -------
    keep : ndarray, shape (P, P_kept)
        Orthonormal basis of the determined directions (the identity when none is weak).
    weak : list of WeakDirection
    singular_values : ndarray, shape (P,)
        Of the reduced Jacobian, largest first.
    """
    P = J_params.shape[1]
    if P == 0:
        return np.eye(0), [], np.zeros(0)
    reduced = J_params - J_nuisance @ _least_squares(J_nuisance, J_params)
    _, sv, Vt = np.linalg.svd(reduced, full_matrices=False)
    top = max(sv.max(initial=0.0), 1e-300)
    with np.errstate(divide="ignore"):
        sigma = np.where(sv > 0, noise_mm / sv, np.inf)
    weak_mask = (sv < RANK_TOLERANCE * top) | (sigma > MAX_SIGMA)
    if not weak_mask.any():
        return np.eye(P), [], sv
    return Vt[~weak_mask].T, _described(reduced, Vt[weak_mask].T, top, noise_mm), sv


def _split(
    J_params: np.ndarray, J_nuisance: np.ndarray, noise_mm: float, held: list[WeakDirection] | None
) -> tuple[np.ndarray, list[WeakDirection]]:
    """:func:`weak_directions` in the complement of the ``held`` directions, which are weak too:
    the basis ``keep`` (P, P_kept) the steps are taken in, and every weak direction."""
    if not held:
        keep, weak, _ = weak_directions(J_params, J_nuisance, noise_mm)
        return keep, weak
    H = np.linalg.qr(np.array([w.vector for w in held]).T)[0]  # (P, h) orthonormal
    Q = np.linalg.svd(np.eye(len(H)) - H @ H.T)[0][:, : len(H) - H.shape[1]]  # its complement
    keep, weak, _ = weak_directions(J_params @ Q, J_nuisance, noise_mm)
    found = [WeakDirection(Q @ w.vector, w.singular_value, w.sigma) for w in weak]
    return Q @ keep, list(held) + found


def _described(reduced: np.ndarray, span: np.ndarray, top: float, noise_mm: float) -> list[WeakDirection]:
    """The span (P, k) as readable weak directions, each with its singular value and 1-sigma."""
    weak = []
    for v in readable_basis(span).T:
        s_v = float(np.linalg.norm(reduced @ v))
        exact = s_v < RANK_TOLERANCE * top
        weak.append(WeakDirection(v, s_v, np.inf if exact else float(noise_mm / s_v)))
    return weak


def readable_basis(W: np.ndarray) -> np.ndarray:
    """A basis of the span of ``W`` (P, k) whose vectors each involve few parameters.

    The singular vectors of a multiple (or near-multiple) singular value mix unrelated
    parameters arbitrarily. Pivoted QR picks the k parameters that take most part in the span;
    each returned unit vector has one of them and none of the others (the reduced row echelon
    form on those columns), its largest coefficient positive.
    """
    from scipy.linalg import qr

    _, _, pivots = qr(W.T, pivoting=True, mode="economic")
    chosen = pivots[: W.shape[1]]
    B = W @ np.linalg.inv(W[chosen])
    B /= np.linalg.norm(B, axis=0)
    largest = B[np.argmax(np.abs(B), axis=0), np.arange(B.shape[1])]
    return B * np.sign(largest)


def _least_squares(A: np.ndarray, B: np.ndarray) -> np.ndarray:
    """``argmin_X |A X - B|`` (minimum norm) by the normal equations of the column-scaled ``A``.

    The nuisance block is tall and thin (3n x (3K + 6L)); its Gram matrix is small, and LAPACK's
    QR or SVD of the tall matrix is much slower (and, with BLAS threads competing on a loaded
    machine, slower still).
    """
    norms = np.linalg.norm(A, axis=0)
    norms = np.where(norms > 0, norms, 1.0)
    scaled = A / norms
    values, vectors = np.linalg.eigh(scaled.T @ scaled)
    keep = values > 1e-13 * max(values.max(initial=0.0), 1e-300)
    inverse = (vectors[:, keep] / values[keep]) @ vectors[:, keep].T
    return (inverse @ (scaled.T @ B)) / norms[:, None]


@dataclass(eq=False)
class Problem:
    """Everything fixed during the least squares.

    Attributes
    ----------
    apply : callable
        ``apply(u) -> Model`` at internal parameters ``u`` (P,).
    scales : ndarray, shape (P,)
    inputs : ndarray, shape (L, n_inputs)
    origin, size : ndarray, shapes (N, 3) and (N,)
        The held body reference points and sizes (mm).
    observations : Observations
    n_marks : int
        Number of fitted marks K.
    probe : callable
        ``probe(model) -> ndarray (k,)``, model quantities whose derivatives are wanted.
    """

    apply: Callable[[np.ndarray], Model]
    scales: np.ndarray
    inputs: np.ndarray
    origin: np.ndarray
    size: np.ndarray
    observations: Observations
    n_marks: int
    probe: Callable[[Model], np.ndarray]

    @property
    def n_cases(self) -> int:
        return self.inputs.shape[0]

    def state(self, u: np.ndarray) -> State | None:
        """The equilibrium at ``u``, or None if the model has none (a step too far)."""
        try:
            return equilibrium(self.apply(u), self.inputs, self.origin, self.size)
        except HardpointsError:
            return None

    def predict(self, state: State, marks: np.ndarray, A: np.ndarray, b: np.ndarray):
        """Marks in the chassis frame ``x`` (n, 3) and in the CMM frames ``yhat`` (n, 3), mm."""
        o = self.observations
        x = np.einsum("nij,nj->ni", state.R[o.case, o.body], marks[o.mark]) + state.t[o.case, o.body]
        return x, np.einsum("nij,nj->ni", A[o.case], x) + b[o.case]

    def residuals(self, state: State, marks: np.ndarray, A: np.ndarray, b: np.ndarray) -> np.ndarray:
        """``y - yhat`` (n, 3), mm."""
        return self.observations.y - self.predict(state, marks, A, b)[1]

    def jacobian(self, state: State, u: np.ndarray, marks: np.ndarray, A: np.ndarray, b: np.ndarray):
        """Derivatives of the residuals (3n rows) with respect to the unknowns.

        Returns
        -------
        J_params : ndarray, shape (3n, P)
            With respect to the internal parameters (not scaled).
        J_nuisance : ndarray, shape (3n, 3K + 6L)
            Marks (3 per mark), then the scene (``db``, ``dw``) per load case.
        dq : ndarray, shape (L, N-1, 6, P)
            The poses' derivatives (implicit function theorem).
        dprobe : ndarray, shape (k, P)
        """
        o = self.observations
        n, K, L = o.n, self.n_marks, self.n_cases
        dq, dprobe = sensitivities(state, self.apply, u, self.scales, self.inputs, self.probe)
        x, yhat = self.predict(state, marks, A, b)
        Al = A[o.case]
        # parameters: dx = dc_b + dtheta_b x (x - c_b) for a moving body, nothing for the ground
        moving = o.body > 0
        dpose = np.zeros((n, 6, len(u)))
        dpose[moving] = dq[o.case[moving], o.body[moving] - 1]
        lever = x - state.c[o.case, o.body]
        dx = dpose[:, :3] - np.einsum("nij,njp->nip", skew(lever), dpose[:, 3:])
        J_params = -np.einsum("nij,njp->nip", Al, dx).reshape(3 * n, -1)
        J_nuisance = np.zeros((n, 3, 3 * K + 6 * L))
        rows = np.arange(n)
        block = -Al @ state.R[o.case, o.body]  # (n, 3, 3)
        for k in range(3):
            J_nuisance[rows, :, 3 * o.mark + k] = block[:, :, k]
        scene = 3 * K + 6 * o.case
        for k in range(3):
            J_nuisance[rows, k, scene + k] = -1.0
        turn = skew(yhat - o.centroid[o.case])
        for k in range(3):
            J_nuisance[rows, :, scene + 3 + k] = turn[:, :, k]
        return J_params, J_nuisance.reshape(3 * n, -1), dq, dprobe


def update_scene(
    A: np.ndarray, b: np.ndarray, db: np.ndarray, dw: np.ndarray, centroid: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Scene motions after ``yhat <- exp(dw) (yhat - o) + o + db``: shapes (L, 3, 3), (L, 3)."""
    E = matrices_from_rotvecs(dw)
    return E @ A, np.einsum("lij,lj->li", E, b - centroid) + centroid + db


@dataclass(eq=False)
class Solution:
    """Where the least squares ended.

    Attributes
    ----------
    u : ndarray, shape (P,)
        Internal parameters.
    marks : ndarray, shape (K, 3), mm
    A, b : ndarray, shapes (L, 3, 3) and (L, 3)
        Scene motions: chassis frame to the CMM frame of each load case.
    state : State
    residuals : ndarray, shape (n, 3), mm
    J_params, J_nuisance : ndarray
        The Jacobian at the end (see :meth:`Problem.jacobian`).
    dq, dprobe : ndarray
    keep : ndarray, shape (P, P_kept)
        Determined directions (scaled parameters) the steps were taken in.
    weak : list of WeakDirection
        Held directions.
    iterations : int
    converged : bool
    """

    u: np.ndarray
    marks: np.ndarray
    A: np.ndarray
    b: np.ndarray
    state: State
    residuals: np.ndarray
    J_params: np.ndarray
    J_nuisance: np.ndarray
    dq: np.ndarray
    dprobe: np.ndarray
    keep: np.ndarray
    weak: list[WeakDirection]
    iterations: int
    converged: bool


def levenberg_marquardt(
    problem: Problem,
    u: np.ndarray,
    marks: np.ndarray,
    A: np.ndarray,
    b: np.ndarray,
    state: State,
    noise_mm: float,
    *,
    max_iterations: int = 50,
    progress: Callable[[int, int], None] | None = None,
    held: list[WeakDirection] | None = None,
) -> Solution:
    """Minimise ``sum |y - yhat|^2`` over the parameters, the marks and the scene (see the module).

    Parameters
    ----------
    problem : Problem
    u, marks, A, b, state
        The start: internal parameters (P,), marks (K, 3) mm, scene (L, 3, 3) and (L, 3), and the
        equilibrium at ``u``.
    noise_mm : float
        Mark noise used to judge the weak directions while iterating.
    max_iterations : int
    progress : callable, optional
        ``progress(done, total)`` after every iteration.
    held : list of WeakDirection, optional
        Directions (scaled parameters) held from the first iteration on, whatever the Jacobian
        says of them: those a first run found weak (see :func:`~hardpoints.fit._fit.fit`).
    """
    scales = problem.scales
    centroid = problem.observations.centroid
    K, L = problem.n_marks, problem.n_cases
    e = problem.residuals(state, marks, A, b).reshape(-1)
    cost = 0.5 * e @ e
    mu = 1e-6
    converged = False
    iterations = 0
    J_params, J_nuisance, dq, dprobe = problem.jacobian(state, u, marks, A, b)
    # the weak directions are those of the current linearisation (along an axis given by two
    # hardpoints, say, turns with the axis): found again at every iteration, the steps kept off them
    keep, weak = _split(J_params * scales, J_nuisance, noise_mm, held)
    while iterations < max_iterations and not converged:
        iterations += 1
        J = np.concatenate([(J_params * scales) @ keep, J_nuisance], axis=1)
        H = J.T @ J
        gradient = J.T @ e
        d = np.diag(H).copy()
        d = np.maximum(d, 1e-12 * max(d.max(initial=0.0), 1e-300))
        while True:
            try:
                step = np.linalg.solve(H + mu * np.diag(d), -gradient)
            except np.linalg.LinAlgError:
                mu *= 10.0
                continue
            n_kept = keep.shape[1]
            u_new = u + scales * (keep @ step[:n_kept])
            marks_new = marks + step[n_kept : n_kept + 3 * K].reshape(K, 3)
            scene = step[n_kept + 3 * K :].reshape(L, 6)
            A_new, b_new = update_scene(A, b, scene[:, :3], scene[:, 3:], centroid)
            small = np.abs(step).max(initial=0.0) < 1e-10
            trial = problem.state(u_new)
            if trial is not None:
                e_new = problem.residuals(trial, marks_new, A_new, b_new).reshape(-1)
                cost_new = 0.5 * e_new @ e_new
                if cost_new < cost:
                    predicted = -(gradient @ step + 0.5 * step @ H @ step)
                    rho = (cost - cost_new) / predicted if predicted > 0 else 0.0
                    mu = mu / 10.0 if rho > 0.75 else mu * 4.0 if rho < 0.25 else mu
                    mu = max(mu, 1e-12)
                    converged = (
                        small
                        or (cost - cost_new) <= CONVERGED_DECREASE * cost
                        or cost_new <= 0.5 * e_new.size * EXACT_MM**2
                    )
                    u, marks, A, b, state, e, cost = u_new, marks_new, A_new, b_new, trial, e_new, cost_new
                    break
            if small or mu > 1e16:
                converged = small
                break
            mu *= 4.0
        if progress is not None:
            progress(iterations, max_iterations)
        J_params, J_nuisance, dq, dprobe = problem.jacobian(state, u, marks, A, b)
        if not converged:
            keep, weak = _split(J_params * scales, J_nuisance, noise_mm, held)
        if mu > 1e16:
            break
    return Solution(
        u,
        marks,
        A,
        b,
        state,
        e.reshape(-1, 3),
        J_params,
        J_nuisance,
        dq,
        dprobe,
        keep,
        weak,
        iterations,
        converged,
    )
