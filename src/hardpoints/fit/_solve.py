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

Null directions: the parameter columns are reduced by projecting out everything the nuisance
unknowns (marks, scene) can explain; a singular direction of the scaled reduced Jacobian whose
singular value is below ``RANK_TOLERANCE`` of the largest is one the data do not see at all (a
point along a revolute axis). The steps are taken in their complement; every other direction,
however weakly seen, is iterated (:mod:`._identifiability` judges them afterwards, from the
marginal covariance).

The gauge: the chassis marks' increments stay in the subspace that keeps their given centroid and
orientation (:func:`gauge_basis`), so a rigid motion of the whole model relative to the frame in
which the loads act is not an unknown.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

from ..errors import HardpointsError
from ..geometry import matrices_from_rotvecs, skew
from ..sim._model import Model
from ._equilibrium import Direct, Part, State, direct_entries, equilibrium, predicted, sensitivities

__all__ = [
    "Observations",
    "Problem",
    "Solution",
    "WeakDirection",
    "gauge_basis",
    "levenberg_marquardt",
    "null_directions",
    "reduced_jacobian",
    "residual_level",
    "spans_a_frame",
]

#: A singular value of the scaled reduced Jacobian below this fraction of the largest is a
#: direction the data do not see at all (a gauge, a point along a revolute axis).
RANK_TOLERANCE = 1e-8
#: While iterating, a direction of hardpoint coordinates whose singular value is below this fraction
#: of the largest is held: between this and RANK_TOLERANCE lie directions seen only at second order
#: (a spring seat moved along the spring: the double wishbone's are at 1e-8), which otherwise flip
#: between held and iterated from one iteration to the next and stall the fit ...
HOLD_TOLERANCE = 1e-6
#: ... and so is one whose 1-sigma exceeds this many mm: the double wishbone's spring seats, seen at
#: sigmas of 800 mm and more, otherwise walk hundreds of millimetres along it and the fit does not
#: converge in 50 iterations. Held off its optimum by d mm, such a direction moves any parameter p by
#: at most sigma_p * d / HOLD_SIGMA: a start 10 mm off moves none by more than 0.05 of its sigma.
#: Far from the optimum, a direction seen at second order (singular value below
#: :data:`LEVEL_HOLD_TOLERANCE` of the largest) has its 1-sigma judged at the larger of the noise and
#: the current residual's level (:func:`residual_level`): a step along it is then the other
#: directions' error, not its own (the noise-free double wishbone's upper spring seat, 1e-5 of the
#: largest, at 0.6 mm of residual: a step of 100 mm along a direction of 1-sigma 17 m there, and
#: more than 50 iterations to walk back). Such a hold is provisional (:func:`levenberg_marquardt`):
#: the fit never stops on it.
#: Only hardpoint directions are held so: a stiffness's sensitivity falls with its value (a bushing
#: 2x too stiff deflects half as much), so a stiffness direction barely seen at the start may be
#: well seen at the optimum (the mcpherson's top-mount radial stiffness: 470% at 2x, 25% at the
#: optimum). The final judgement (:mod:`._identifiability`) holds only the null directions: the
#: variance of these is in every sigma.
HOLD_SIGMA = 200.0
#: The largest singular value, relative to the largest, of a direction held at the residual's level
#: (:data:`HOLD_SIGMA`): the double wishbone's spring seats are at 1e-5. A well seen direction is not
#: held so: on the mcpherson at 0.025 mm (noise seed 1, start 0) the first step, at 5 mm of residual,
#: held one at 8e-3 of the largest and the fit went into another basin: converged at 0.077 mm RMS (the
#: model test fails), the top mount's radial stiffness 3650 N/mm for the optimum's 2027, called
#: undetermined (``python benchmarks/bench_fit.py --starts --hold-tolerance 1``).
LEVEL_HOLD_TOLERANCE = 1e-4
#: The iterations stop when a step lowers the cost by less than this fraction of it...
CONVERGED_DECREASE = 1e-8
#: ... or by less than this fraction squared of the cost per degree of freedom (half the residual
#: variance): the step moved the estimate by about this fraction of its 1-sigma (in the metric of
#: the whole parameter vector), so that walking along a barely seen direction does not go on for
#: ever; noise-free, the cost per degree of freedom is the solver's and this never stops early ...
CONVERGED_SIGMA = 0.01
#: ... or when the residual RMS is below this (mm): the data are reproduced to the solver's accuracy
#: (1e-9 stopped the demo's noise-free fit with joints 2e-8 mm off).
EXACT_MM = 1e-11
#: Geodesic acceleration: on, the difference step (fraction of the step), and the largest ratio of
#: the acceleration's contribution to the step (Transtrum & Sethna 2012, alpha = 0.75). A step with
#: it is judged (the gain ratio) against the decrease its own second-order model predicts,
#: ``|e|^2 - |e + J v + (J a + e_vv) / 2|^2`` halved: against the linear model of ``v + a / 2`` the
#: prediction of a good step along a curved valley was often negative, the step counted as a failure
#: and the damping raised (the noise-free double wishbone: one step in two).
GEODESIC = True
GEODESIC_STEP = 0.1
GEODESIC_RATIO = 0.75
#: Whether a trial step's equilibrium (and the geodesic acceleration's) may take the load steps from
#: the design position where Newton's method does not converge from the first-order prediction
#: (:func:`~._equilibrium.predicted`). Off: such a step is rejected at once and the damping raised.
#: On the mcpherson at 0.025 mm from the far starts (``bench_fit.py --starts``, noise seeds 0 and 1)
#: the load path never found an equilibrium the prediction had not: the trials that failed were
#: steps of bushing A's radial stiffness by a factor of e^8 to e^18 (to 1e8-1e12 N/mm, where the
#: force residual stalls at round-off above the solver's tolerance), 3 and 5 of start 0's, each
#: 0.2 s of Newton iterations from the prediction and 1.3 to 1.7 s more along the load path.
TRIAL_LOAD_PATH = False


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
    by_residual : bool
        Held only because the residual's level, above the noise, was given to judge it
        (``hold_mm`` of :func:`null_directions`): at the noise it would be iterated.
    """

    vector: np.ndarray
    singular_value: float
    sigma: float
    by_residual: bool = False


def null_directions(
    J_params: np.ndarray,
    J_nuisance: np.ndarray,
    noise_mm: float = 0.0,
    geometric: np.ndarray | None = None,
    hold_mm: float | None = None,
) -> tuple[np.ndarray, list[WeakDirection]]:
    """Split the scaled parameter space into the directions the data see and those they do not.

    Parameters
    ----------
    J_params : ndarray, shape (r, P)
        Derivative of the residuals with respect to the scaled parameters.
    J_nuisance : ndarray, shape (r, q)
        Derivative with respect to the nuisance unknowns (marks, scene).
    noise_mm : float
        Mark noise, to judge the barely seen geometric directions.
    geometric : ndarray of bool, shape (P,), optional
        The hardpoint coordinates. A direction made of them (90% of its norm) is held too when its
        singular value is below :data:`HOLD_TOLERANCE` of the largest or its 1-sigma
        ``noise_mm / s`` exceeds :data:`HOLD_SIGMA` (default: only the null directions are held).
    hold_mm : float, optional
        A level (mm) above ``noise_mm`` at which the 1-sigma of those directions whose singular
        value is also below :data:`LEVEL_HOLD_TOLERANCE` of the largest is judged instead (the
        residual's, far from the optimum); the directions held only at it are marked
        ``by_residual``. Every sigma stays at ``noise_mm``.

    Returns
    -------
    keep : ndarray, shape (P, P_kept)
        Orthonormal basis of the directions not held (the identity when none is).
    null : list of WeakDirection
        The held directions: sigma inf for those whose singular value is below
        :data:`RANK_TOLERANCE` of the largest (a point along a revolute axis), ``noise_mm / s``
        for the others; those held only at ``hold_mm`` last.
    """
    P = J_params.shape[1]
    if P == 0:
        return np.eye(0), []
    reduced = reduced_jacobian(J_params, J_nuisance)
    _, sv, Vt = np.linalg.svd(reduced, full_matrices=False)
    top = max(sv.max(initial=0.0), 1e-300)
    held = sv < RANK_TOLERANCE * top
    by_residual = np.zeros_like(held)
    if geometric is not None and geometric.any():
        made_of = np.linalg.norm(Vt[:, geometric], axis=1) >= 0.9
        level = noise_mm if hold_mm is None else max(noise_mm, hold_mm)
        with np.errstate(divide="ignore"):
            barely = sv < HOLD_TOLERANCE * top
            at_noise = made_of & (barely | (noise_mm / sv > HOLD_SIGMA))
            second_order = sv < LEVEL_HOLD_TOLERANCE * top
            at_level = made_of & (barely | ((level / sv > HOLD_SIGMA) & second_order))
        by_residual = at_level & ~at_noise & ~held
        held |= at_noise | at_level
    if not held.any():
        return np.eye(P), []
    null = []
    for group, flag in ((held & ~by_residual, False), (by_residual, True)):
        if not group.any():
            continue
        for v in readable_basis(Vt[group].T).T:
            s_v = float(np.linalg.norm(reduced @ v))
            sigma = np.inf if s_v < RANK_TOLERANCE * top else noise_mm / s_v
            null.append(WeakDirection(v, s_v, sigma, flag))
    return Vt[~held].T, null


def reduced_jacobian(J_params: np.ndarray, J_nuisance: np.ndarray) -> np.ndarray:
    """``J_params`` (r, P) with everything the nuisance columns (r, q) can explain projected out."""
    return J_params - J_nuisance @ _least_squares(J_nuisance, J_params)


def residual_level(e: np.ndarray, unknowns: int) -> float:
    """The residual's 1-sigma per coordinate, ``sqrt(|e|^2 / dof)`` (mm), ``e`` (r,) with ``unknowns``
    fitted (``dof = r - unknowns``, at least 1): the noise the current iterate's residual stands for."""
    return float(np.sqrt(e @ e / max(e.size - unknowns, 1)))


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
    nuisance_basis : ndarray, shape (3K + 6L, q)
        The nuisance increments ``(dmu, db, dw)`` are ``nuisance_basis @ dz``: the identity but for
        the chassis marks, whose increments stay in the gauge's subspace (:func:`gauge_basis`).
    frame : (ndarray of int (Kc,), ndarray (Kc, 3)) or None
        The chassis marks that fix the gauge: their indices and given coordinates (mm); None when
        they do not span a frame (``nuisance_basis`` is then the identity).
    apply_elements : callable, optional
        ``apply_elements(u) -> Model`` whose joints, bushings, springs, loads and inputs are
        ``apply(u)``'s (its marks may be left out: ``Parameters.apply(..., elements_only=True)``),
        for the sensitivities' ``2P`` models; default ``apply``.
    values : callable, optional
        ``values(u) -> ndarray (P,)``, the parameters' values: with it, the parameters the
        assembly holds as they are (stiffnesses, rates) are moved in the assembly's arrays
        instead of through a derived model (:func:`~._equilibrium.direct_entries`).
    parts : sequence of (Part or None), optional
        The elements each parameter changes (``Parameters.parts``), with ``apply_part``: a hardpoint's
        sensitivities then derive and assemble only the elements that name it
        (:func:`~._equilibrium.part_side`), where that gives the whole model's assembly.
    apply_part : callable, optional
        ``apply_part(u, part) -> Model``, the part's elements alone at ``u``
        (``Parameters.apply(..., elements_only=True, part=part)``).
    """

    apply: Callable[[np.ndarray], Model]
    scales: np.ndarray
    inputs: np.ndarray
    origin: np.ndarray
    size: np.ndarray
    observations: Observations
    n_marks: int
    probe: Callable[[Model], np.ndarray]
    nuisance_basis: np.ndarray
    frame: tuple[np.ndarray, np.ndarray] | None = None
    apply_elements: Callable[[np.ndarray], Model] | None = None
    values: Callable[[np.ndarray], np.ndarray] | None = None
    parts: Sequence[Part | None] | None = None
    apply_part: Callable[[np.ndarray, Part], Model] | None = None
    _direct: Direct | None = field(default=None, init=False, repr=False)
    #: The last linearisation (:meth:`jacobian`): its state, ``u``, ``dq`` and ``dlam``.
    _tangent: tuple[State, np.ndarray, np.ndarray, np.ndarray] | None = field(
        default=None, init=False, repr=False
    )

    @property
    def n_cases(self) -> int:
        return self.inputs.shape[0]

    def nuisance_step(self, dz: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The mark increments (K, 3) mm and the scene increments (L, 6) (``db``, ``dw``) of ``dz`` (q,)."""
        full = self.nuisance_basis @ dz
        K = self.n_marks
        return full[: 3 * K].reshape(K, 3), full[3 * K :].reshape(-1, 6)

    def state(self, u: np.ndarray, start: State | None = None, load_path: bool = True) -> State | None:
        """The equilibrium at ``u``, or None if the model has none (a step too far).

        ``start``: a nearby equilibrium (the current iterate's) to start Newton's method from; if
        it is the state of the last :meth:`jacobian`, its first-order prediction at ``u``
        (:func:`~._equilibrium.predicted`). ``load_path`` False: None where Newton's method does
        not converge from there (:data:`TRIAL_LOAD_PATH`), without the load steps from the design
        position.
        """
        if start is not None and self._tangent is not None and self._tangent[0] is start:
            _, u0, dq, dlam = self._tangent
            start = predicted(start, dq, dlam, np.asarray(u, dtype=float) - u0)
        try:
            return equilibrium(
                self.apply(u), self.inputs, self.origin, self.size, start=start, load_path=load_path
            )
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
        J_nuisance : ndarray, shape (3n, q)
            Marks (3 per mark), then the scene (``db``, ``dw``) per load case, times
            :attr:`nuisance_basis`.
        dq : ndarray, shape (L, N-1, 6, P)
            The poses' derivatives (implicit function theorem).
        dprobe : ndarray, shape (k, P)
        """
        o = self.observations
        n, K, L = o.n, self.n_marks, self.n_cases
        elements = self.apply_elements or self.apply
        if self.values is not None and self._direct is None:
            self._direct = direct_entries(
                elements,
                u,
                self.scales,
                self.values,
                self.origin,
                self.size,
                self.probe,
                self.parts,
                self.apply_part,
            )
        dq, dprobe, dlam = sensitivities(
            state,
            elements,
            u,
            self.scales,
            self.inputs,
            self.probe,
            self._direct,
            self.values,
            self.apply_part,
        )
        self._tangent = (state, np.array(u, dtype=float), dq, dlam)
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
        return J_params, _times_basis(J_nuisance.reshape(3 * n, -1), self.nuisance_basis), dq, dprobe


def _times_basis(J: np.ndarray, basis: np.ndarray) -> np.ndarray:
    """``J @ basis`` for a nuisance basis that is the identity but for a block (:func:`gauge_basis`).

    The identity's columns are copied and only the block is multiplied: the product of the whole
    (3n x (3K + 6L)) by ((3K + 6L) x q) grew as the square of the load cases.

    Parameters
    ----------
    J : ndarray, shape (r, 3K + 6L)
    basis : ndarray, shape (3K + 6L, q)

    Returns
    -------
    ndarray, shape (r, q)
    """
    nonzero = basis != 0
    per_row, per_column = nonzero.sum(axis=1), nonzero.sum(axis=0)
    unit = nonzero & (basis == 1.0) & (per_row == 1)[:, None] & (per_column == 1)[None, :]
    rows, columns = np.nonzero(unit)
    out = np.empty((J.shape[0], basis.shape[1]))
    out[:, columns] = J[:, rows]
    rest_rows = np.setdiff1d(np.arange(basis.shape[0]), rows)
    rest_columns = np.setdiff1d(np.arange(basis.shape[1]), columns)
    out[:, rest_columns] = J[:, rest_rows] @ basis[np.ix_(rest_rows, rest_columns)]
    return out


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
    active: np.ndarray | None = None,
    geometric: np.ndarray | None = None,
) -> Solution:
    """Minimise ``sum |y - yhat|^2`` over the parameters, the marks and the scene (see the module).

    The steps are taken in the complement of the held directions of the current linearisation
    (found again at every iteration: a point along an axis given by two hardpoints turns with the
    axis; :func:`null_directions`); every other direction, however weakly the data see it, is
    iterated. The hardpoint directions seen at second order are judged at the larger of the noise
    and the residual's level (:func:`residual_level`, :data:`LEVEL_HOLD_TOLERANCE`) until the fit
    would stop (converged, or no step lowers the cost) with a direction held only because of that
    level: from there on, at the noise alone. So the fit stops only where the hold at the noise
    would stop it, and the held directions it returns are judged at the noise.

    Parameters
    ----------
    problem : Problem
    u, marks, A, b, state
        The start: internal parameters (P,), marks (K, 3) mm, scene (L, 3, 3) and (L, 3), and the
        equilibrium at ``u``.
    noise_mm : float
        Mark noise, 1-sigma per coordinate, to judge the directions held (:data:`HOLD_SIGMA`) and
        their sigmas.
    max_iterations : int
    progress : callable, optional
        ``progress(done, total)`` after every iteration.
    active : ndarray of int, optional
        The parameters iterated (default: all); the others stay at ``u``.
    geometric : ndarray of bool, shape (P,), optional
        The hardpoint coordinates: the barely seen directions made of them are held too
        (:func:`null_directions`).
    """
    scales = problem.scales
    active_ = np.arange(len(u)) if active is None else active
    embed = np.eye(len(u))[:, active_]

    by_residual = True  # the barely seen directions judged at the residual's level too, until released

    def split(
        J_params: np.ndarray, J_nuisance: np.ndarray, e: np.ndarray
    ) -> tuple[np.ndarray, list[WeakDirection]]:
        chosen = None if geometric is None else geometric[active_]
        level = residual_level(e, J_nuisance.shape[1] + len(active_)) if by_residual else None
        keep, null = null_directions((J_params * scales) @ embed, J_nuisance, noise_mm, chosen, level)
        return embed @ keep, [
            WeakDirection(embed @ w.vector, w.singular_value, w.sigma, w.by_residual) for w in null
        ]

    e = problem.residuals(state, marks, A, b).reshape(-1)
    cost = 0.5 * e @ e
    mu = 1e-6
    converged = False
    iterations = 0
    J_params, J_nuisance, dq, dprobe = problem.jacobian(state, u, marks, A, b)
    keep, null = split(J_params, J_nuisance, e)
    while iterations < max_iterations and not converged:
        iterations += 1
        J = np.concatenate([(J_params * scales) @ keep, J_nuisance], axis=1)
        dof = max(J.shape[0] - J.shape[1], 1)
        H = J.T @ J
        gradient = J.T @ e
        d = np.diag(H).copy()
        d = np.maximum(d, 1e-12 * max(d.max(initial=0.0), 1e-300))
        while True:
            try:
                damped = H + mu * np.diag(d)
                step = np.linalg.solve(damped, -gradient)
            except np.linalg.LinAlgError:
                mu *= 10.0
                continue
            small = np.abs(step).max(initial=0.0) < 1e-10
            # the residuals the step's own model predicts: linear, or to second order along a
            # geodesic step (the acceleration's share and the curvature it leaves)
            expected = e + J @ step
            if GEODESIC and not small:
                second = _acceleration(problem, keep, u, marks, A, b, e, J, step, damped, state)
                # used only where the second-order term is small beside the step (else: plain LM)
                if second is not None and 2 * np.sqrt(second[0] ** 2 @ d) <= GEODESIC_RATIO * np.sqrt(
                    step**2 @ d
                ):
                    acceleration, e_vv = second
                    expected = expected + 0.5 * (J @ acceleration + e_vv)
                    step = step + 0.5 * acceleration
            u_new, marks_new, A_new, b_new = _moved(problem, keep, u, marks, A, b, step)
            trial = problem.state(u_new, start=state, load_path=TRIAL_LOAD_PATH)
            if trial is not None:
                e_new = problem.residuals(trial, marks_new, A_new, b_new).reshape(-1)
                cost_new = 0.5 * e_new @ e_new
                if cost_new < cost:
                    predicted = cost - 0.5 * expected @ expected
                    rho = (cost - cost_new) / predicted if predicted > 0 else 0.0
                    mu = mu / 10.0 if rho > 0.75 else mu * 4.0 if rho < 0.25 else mu
                    mu = max(mu, 1e-12)
                    converged = (
                        small
                        or (cost - cost_new) <= max(CONVERGED_DECREASE, CONVERGED_SIGMA**2 / dof) * cost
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
        if (converged or mu > 1e16) and any(w.by_residual for w in null):
            # not a stop: a direction was held only because the residual is above the noise;
            # from here on the hold is judged at the noise alone
            by_residual, converged, mu = False, False, min(mu, 1e-6)
        if not converged:
            keep, null = split(J_params, J_nuisance, e)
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
        null,
        iterations,
        converged,
    )


def _moved(problem: Problem, keep: np.ndarray, u, marks, A, b, step: np.ndarray):
    """The unknowns after ``step`` (kept parameters, then the nuisance): u, marks, A, b."""
    n_kept = keep.shape[1]
    dmarks, scene = problem.nuisance_step(step[n_kept:])
    A_new, b_new = update_scene(A, b, scene[:, :3], scene[:, 3:], problem.observations.centroid)
    return u + problem.scales * (keep @ step[:n_kept]), marks + dmarks, A_new, b_new


def _acceleration(
    problem, keep, u, marks, A, b, e, J, step, damped, start=None
) -> tuple[np.ndarray, np.ndarray] | None:
    """Geodesic acceleration (Transtrum & Sethna 2012): the second-order correction of ``step``.

    ``e_vv``, the second directional derivative of the residuals along ``step``, from one residual
    at ``h * step``; the acceleration solves the same damped normal equations for ``-J^T e_vv``.
    Returns the acceleration (like ``step``) and ``e_vv`` (like ``e``), or None when the model has no
    equilibrium at ``h * step``. ``start``: the current equilibrium, where the solve at ``h * step``
    starts.
    """
    h = GEODESIC_STEP
    u_h, marks_h, A_h, b_h = _moved(problem, keep, u, marks, A, b, h * step)
    state = problem.state(u_h, start=start, load_path=TRIAL_LOAD_PATH)
    if state is None:
        return None
    e_h = problem.residuals(state, marks_h, A_h, b_h).reshape(-1)
    e_vv = (2.0 / h) * ((e_h - e) / h - J @ step)
    return np.linalg.solve(damped, -(J.T @ e_vv)), e_vv


def gauge_basis(
    chassis_marks: np.ndarray, chassis_index: np.ndarray, n_marks: int, n_cases: int
) -> np.ndarray:
    """The nuisance basis that fixes the gauge: the chassis marks' design coordinates keep their
    given centroid and orientation.

    For increments ``delta_k`` of the chassis marks about their given coordinates ``n_k``,
    ``sum_k delta_k = 0`` and ``sum_k (n_k - c) x delta_k = 0`` (``c`` their centroid) say exactly
    that the rigid motion best carrying the fitted marks onto the given ones (Procrustes) is the
    identity: the cross-covariance ``sum (n_k - c)(n_k + delta_k - c)^T`` is symmetric. The chassis
    frame is the frame of the given marks, no mark being taken as exact; the shape is fitted.

    Parameters
    ----------
    chassis_marks : ndarray, shape (Kc, 3), mm
        The given (model file's) coordinates of the measured chassis marks, Kc >= 3 not collinear.
    chassis_index : ndarray of int, shape (Kc,)
        Their indices among the K fitted marks.
    n_marks, n_cases : int
        K and L.

    Returns
    -------
    ndarray, shape (3K + 6L, 3K + 6L - 6)
        Orthonormal columns; the identity on every other mark and on the scene.
    """
    lever = chassis_marks - chassis_marks.mean(axis=0)
    constraint = np.concatenate(
        [np.tile(np.eye(3), (1, len(lever))), np.hstack(list(skew(lever)))]
    )  # (6, 3Kc)
    Vt = np.linalg.svd(constraint)[2]
    free = Vt[6:].T  # (3Kc, 3Kc - 6): the increments that keep the frame
    columns = (3 * chassis_index[:, None] + np.arange(3)).reshape(-1)
    size = 3 * n_marks + 6 * n_cases
    others = np.setdiff1d(np.arange(size), columns)
    basis = np.zeros((size, size - 6))
    basis[columns, : free.shape[1]] = free
    basis[others, free.shape[1] + np.arange(len(others))] = 1.0
    return basis


def spans_a_frame(points: np.ndarray) -> bool:
    """True when ``points`` (k, 3) mm fix a frame: at least 3, not collinear (within 1e-6 relative)."""
    if len(points) < 3:
        return False
    sv = np.linalg.svd(points - points.mean(axis=0), compute_uv=False)
    return bool(sv[1] > 1e-6 * sv[0])
