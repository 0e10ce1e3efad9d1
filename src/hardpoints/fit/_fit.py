"""``fit``: the elastokinematic identification, from the start to the result."""

from __future__ import annotations

import functools
from collections.abc import Callable

import numpy as np

from .._blas import one_blas_thread
from .._checks import check_count, check_real
from ..errors import HardpointsError, InputError
from ..geometry import skew, tangent_bases
from ..joints import JOINT_TYPES
from ..joints._base import canonical_sign
from ..kinematics import fit_poses
from ..measurement import MAX_NOISE_MM, Measurement
from ..mechanism import JointSpec, Mechanism
from ..pipeline import NOISE_FLOOR_MM, identify
from ..result import CHI2_95, JointResult, JointUncertainty
from ..sim._model import Bushing, Model
from ..sim._solver import SimulationError, assemble, check_mobility
from ._curvature import curvature
from ._equilibrium import State, equilibrium
from ._identifiability import MAX_SIGMA, candidates, identifiability, named_terms, remedies
from ._loads import Loads, load_inputs
from ._noise import model_test, rigid_fit
from ._parameters import Parameters
from ._result import FitParameter, FitResult, FitWeakDirection
from ._solve import (
    HOLD_SIGMA,
    Observations,
    Problem,
    Solution,
    gauge_basis,
    levenberg_marquardt,
    null_directions,
    spans_a_frame,
)

__all__ = ["fit"]

#: An ideal joint located by ``identify`` with a 1-sigma below this (mm) corrects the start of its
#: hardpoint.
START_SIGMA_MM = 1.0
#: The candidate load cases shown for each weak direction, best first.
REMEDIES_SHOWN = 3
#: The chi-square test warns below this p-value.
P_VALUE_WARNING = 1e-3


@one_blas_thread
def fit(
    measurement: Measurement,
    model: Model,
    loads: Loads,
    *,
    noise_mm: float | None = None,
    max_iterations: int = 50,
    progress: Callable[[int, int], None] | None = None,
) -> FitResult:
    """Fit the free parameters of ``model`` so that its equilibria reproduce the measured marks.

    Minimises, over the free parameters ``p`` (the model's ``[fit] free``), the design
    coordinates ``mu`` of every mark and one rigid motion ``(A_l, b_l)`` of the scene per load
    case::

        sum_l sum_marks | y_lbm - A_l (R_lb(p) mu_bm + t_lb(p)) - b_l |^2      (mm^2)

    where ``R_lb(p), t_lb(p)`` is the pose of body ``b`` in the model's static equilibrium under
    the loads of case ``l`` (``sim.solve``). See ``docs/fit.md``.

    Parameters
    ----------
    measurement : Measurement
        Marks of the measured bodies (part names as the model's bodies, mark names as its marks),
        mm, in the CMM frame of each load case.
    model : Model
        The start model, with a ``[fit]`` table (a model read from a file by
        ``hardpoints.io.read_model``).
    loads : Loads
        Every model input in every measured load case.
    noise_mm : float, optional
        Mark noise, 1-sigma per coordinate, mm; default: estimated from the fit's residuals.
    max_iterations : int
        Levenberg-Marquardt iterations at most.
    progress : callable, optional
        ``progress(done, total)`` after every iteration.

    Returns
    -------
    FitResult

    Raises
    ------
    InputError
        No ``[fit]`` table, loads that do not match the model or the measurement, a measured part
        or mark the model does not have.
    SimulationError
        The start model has no equilibrium in some load case.
    """
    if not isinstance(measurement, Measurement):
        raise TypeError(f"measurement must be a Measurement, got {type(measurement).__name__}")
    if not isinstance(loads, Loads):
        raise TypeError(f"loads must be hardpoints.fit.Loads, got {type(loads).__name__}")
    if not isinstance(model, Model):
        raise TypeError(
            f"model must be a hardpoints.sim.Model, got {type(model).__name__}; read the model file "
            "with hardpoints.io.read_model(path)"
        )
    if noise_mm is not None:
        noise_mm = check_real(
            noise_mm, "noise_mm", minimum=0.0, maximum=MAX_NOISE_MM, unit="mm", error=InputError
        )
    max_iterations = check_count(max_iterations, "max_iterations", minimum=1, error=InputError)
    params = Parameters(model)
    inputs = load_inputs(loads, model, measurement)
    observations, mark_keys, nominal_marks = _observations(measurement, model)
    unknowns = len(params) + 3 * len(mark_keys) + 6 * len(measurement.load_cases)
    if 3 * observations.n <= unknowns:
        raise InputError(
            f"{measurement.source or 'the measurement'}: {3 * observations.n} measured coordinates for "
            f"{unknowns} unknowns ({len(params)} parameters, {len(mark_keys)} marks, a scene motion per load "
            "case): measure more load cases or marks, or free fewer parameters"
        )
    start_asm = assemble(model)
    origin, size = start_asm.origin, start_asm.size
    probe_items = _probe_items(model)

    def probe(m: Model) -> np.ndarray:
        return np.concatenate([_probe_value(m, item) for item in probe_items] or [np.zeros(0)])

    warnings: list[str] = []
    problem = _problem(params, model, inputs, origin, size, observations, mark_keys, nominal_marks, probe)
    if problem.nuisance_basis.shape[0] == problem.nuisance_basis.shape[1]:
        warnings.append(
            f"the chassis ({model.ground!r}) has fewer than 3 measured marks that are not collinear: the "
            "frame in which the loads act is fixed only by the model's elements that are not free; measure "
            "3 marks on the chassis"
        )
    identified = _identify(measurement, model, warnings)
    rigid = rigid_fit(measurement)
    iteration_noise = max(noise_mm if noise_mm is not None else rigid.noise_mm, NOISE_FLOOR_MM)
    if not np.isfinite(iteration_noise):
        iteration_noise = NOISE_FLOOR_MM
    start_values = params.values()
    geometric = np.array([p.section == "hardpoints" for p in params.items])
    u = params.internal(start_values)
    state = problem.state(u)
    marks = nominal_marks
    corrections: list[dict] = []
    if state is None:  # some load case has no equilibrium at the start: fit the others first
        solvable = _solvable_cases(problem, u)
        if len(solvable) < 2 or measurement.reference_index not in solvable:
            _start_state(problem, u)  # raises the solver's error, naming the load cases
        failed = [measurement.load_cases[l] for l in range(problem.n_cases) if l not in solvable]
        warnings.append(
            f"the start model has no equilibrium in the load case(s) {', '.join(map(repr, failed))}: they "
            "were left out of a first fit of the stiffnesses, rates, preloads and forces, whose result "
            "started the fit of every load case"
        )
        part = _subset(measurement, solvable)
        sub_observations, sub_keys, sub_marks = _observations(part, model)
        sub_inputs = inputs[solvable]
        sub = _problem(params, model, sub_inputs, origin, size, sub_observations, sub_keys, sub_marks, probe)
        sub_state = _start_state(sub, u)
        u, corrections, sub_marks, A, b, sub_state = _start(
            sub, params, model, u, sub_state, sub_marks, part, identified
        )
        # the elastic parameters only: a start too soft to carry the highest load is the usual cause, and
        # the hardpoints, fitted to fewer load cases, could walk where the others have no equilibrium
        elastic = np.array([k for k, p in enumerate(params.items) if p.section != "hardpoints"], dtype=int)
        first = levenberg_marquardt(
            sub,
            u,
            sub_marks,
            A,
            b,
            sub_state,
            iteration_noise,
            max_iterations=max_iterations,
            active=elastic if elastic.size else None,
            geometric=geometric,
        )
        u = first.u
        known = {key: first.marks[k] for k, key in enumerate(sub_keys)}
        marks = np.array([known.get(key, nominal_marks[k]) for k, key in enumerate(mark_keys)])
        state = _start_state(problem, u)
        marks, A, b = _scene_and_marks(problem, state, marks)
    else:
        u, corrections, marks, A, b, state = _start(
            problem, params, model, u, state, marks, measurement, identified
        )
    initial_values = params.external(u)

    solution = levenberg_marquardt(
        problem,
        u,
        marks,
        A,
        b,
        state,
        iteration_noise,
        max_iterations=max_iterations,
        progress=progress,
        geometric=geometric,
    )
    return _result(
        measurement,
        model,
        params,
        problem,
        solution,
        start_values,
        initial_values,
        mark_keys,
        probe_items,
        noise_mm,
        rigid,
        corrections,
        warnings,
    )


# ---------------------------------------------------------------------------------- the data
def _observations(measurement: Measurement, model: Model):
    """The flattened observations, the fitted marks ``(body, mark)`` and their nominal coordinates."""
    where = measurement.source or "the measurement"
    bodies = {body.name: (k, body) for k, body in enumerate(model.bodies)}
    keys: list[tuple[str, str]] = []
    nominal = []
    y, case, body_index, mark_index, part_index = [], [], [], [], []
    for p, part in enumerate(measurement.parts):
        if part not in bodies:
            raise InputError(
                f"{where}: part {part!r} is not a body of the model {model.source}; its bodies are "
                f"{list(bodies)}"
            )
        b, body = bodies[part]
        for m, mark in enumerate(measurement.marks[p]):
            if mark not in body.mark_names:
                raise InputError(
                    f"{where}: mark {mark!r} of part {part!r} is not in the model's [bodies.{part}.marks] "
                    f"({model.source}); add it there (approximate design coordinates are enough: they are "
                    "fitted)"
                )
            xyz = measurement.points[:, p, m]
            seen = np.flatnonzero(np.isfinite(xyz).all(axis=1))
            if seen.size == 0:
                continue
            k = len(keys)
            keys.append((part, mark))
            nominal.append(body.marks[body.mark_names.index(mark)])
            y.append(xyz[seen])
            case.append(seen)
            body_index.append(np.full(seen.size, b))
            mark_index.append(np.full(seen.size, k))
            part_index.append(np.full(seen.size, p))
    if not keys:
        raise InputError(f"{where}: no mark is measured")
    case_all = np.concatenate(case)
    y_all = np.concatenate(y)
    n_cases = len(measurement.load_cases)
    centroid = np.array(
        [y_all[case_all == l].mean(axis=0) if (case_all == l).any() else np.zeros(3) for l in range(n_cases)]
    )
    for l, label in enumerate(measurement.load_cases):
        if (case_all == l).sum() < 3:
            raise InputError(f"{where}: load case {label!r} has fewer than 3 measured marks")
    observations = Observations(
        y_all,
        case_all,
        np.concatenate(body_index),
        np.concatenate(mark_index),
        np.concatenate(part_index),
        centroid,
    )
    return observations, keys, np.array(nominal)


#: The last identification (:func:`_identify`): the measurement, the mechanism's key, the result.
#: A fit from several starts of one measurement and model file identifies the joints once (a third
#: of a short fit's time); a measurement is immutable (frozen, its points read-only), so the same
#: object with the same ``[[mechanism]]`` has the same identification.
_IDENTIFIED: list[tuple[Measurement, tuple, object]] = []


def _identify(measurement: Measurement, model: Model, warnings: list[str]):
    """``hardpoints.identify`` with the model's ``[[mechanism]]`` (None if it cannot run)."""
    if not model.mechanism:
        warnings.append("the model has no [[mechanism]] joint to identify: the start is the model file's")
        return None
    key = (
        model.name,
        tuple(
            (j.name, j.type, tuple(j.parts), None if j.guess is None else tuple(np.ravel(j.guess)))
            for j in model.mechanism
        ),
    )
    if _IDENTIFIED and _IDENTIFIED[0][0] is measurement and _IDENTIFIED[0][1] == key:
        return _IDENTIFIED[0][2]
    mechanism = Mechanism(
        name=model.name, joints=tuple(JointSpec(j.name, j.type, j.parts, j.guess) for j in model.mechanism)
    )
    try:
        result = identify(measurement, mechanism)
    except HardpointsError as error:
        warnings.append(f"the geometric identification failed ({error}); the start is the model file's")
        return None
    _IDENTIFIED[:] = [(measurement, key, result)]
    return result


# ---------------------------------------------------------------------------------- the start
def _start_state(problem: Problem, u: np.ndarray, near: State | None = None) -> State:
    """The equilibrium at ``u`` of the start, Newton's method from ``near`` (a nearby model's, the
    load steps from the design position only where it does not converge from there) if given; the
    model's mobility checked either way (``sim.check_mobility``)."""
    model = problem.apply(u)
    try:
        if near is not None:  # equilibrium checks it only without a start
            check_mobility(model)
        return equilibrium(model, problem.inputs, problem.origin, problem.size, max_steps=32, start=near)
    except SimulationError as error:
        raise SimulationError(f"the start model: {error}") from None


def _start(
    problem: Problem,
    params: Parameters,
    model: Model,
    u: np.ndarray,
    state: State,
    marks: np.ndarray,
    measurement: Measurement,
    identified,
):
    """The start of the least squares: the scene from the model's marks, the ideal joints' hardpoints
    from the identification, then the marks and the scene alternately (3 rounds).

    Returns
    -------
    u, corrections, marks (K, 3), A (L, 3, 3), b (L, 3), state
    """
    A, b = _scene_from_marks(problem, state, marks)
    u, corrections = _corrected_start(params, model, u, state, A, b, measurement, identified)
    if corrections:  # the hardpoints moved by a few mm: from the equilibrium before
        state = _start_state(problem, u, state)
    marks, A, b = _scene_and_marks(problem, state, marks)
    return u, corrections, marks, A, b, state


def _scene_and_marks(problem: Problem, state: State, marks: np.ndarray):
    """Alternately (3 rounds) the scene from the marks and the marks from the scene, the chassis
    marks put back in the frame of their given coordinates each time (the gauge); then the scene.

    Returns
    -------
    marks (K, 3), A (L, 3, 3), b (L, 3)
    """
    for _ in range(3):
        A, b = _scene_from_marks(problem, state, marks)
        marks = _in_frame(problem, _marks_from_scene(problem, state, A, b))
    A, b = _scene_from_marks(problem, state, marks)
    return marks, A, b


def _in_frame(problem: Problem, marks: np.ndarray) -> np.ndarray:
    """``marks`` (K, 3) with the chassis marks carried by the rigid motion that best puts them on their
    given coordinates (Procrustes), so that they meet the gauge's constraint (:func:`gauge_basis`)."""
    if problem.frame is None:
        return marks
    index, given = problem.frame
    poses = fit_poses(marks[index][None], given[None])
    out = marks.copy()
    out[index] = marks[index] @ poses.R_world_part[0].T + poses.t_world_part[0]
    return out


def _problem(params, model, inputs, origin, size, observations, mark_keys, nominal, probe) -> Problem:
    """The least-squares problem, its gauge fixed by the measured chassis marks when they span a frame."""
    K, L = len(mark_keys), inputs.shape[0]
    chassis = np.array([k for k, (part, _) in enumerate(mark_keys) if part == model.ground], dtype=int)
    frame = None
    basis = np.eye(3 * K + 6 * L)
    if spans_a_frame(nominal[chassis]):
        frame = (chassis, nominal[chassis])
        basis = gauge_basis(nominal[chassis], chassis, K, L)
    elements = functools.partial(params.apply, elements_only=True)
    return Problem(
        params.apply,
        params.scales,
        inputs,
        origin,
        size,
        observations,
        K,
        probe,
        basis,
        frame,
        elements,
        params.external,
        params.parts(),
        params.apply_part,
    )


def _solvable_cases(problem: Problem, u: np.ndarray) -> list[int]:
    """The load cases in which the model at ``u`` has an equilibrium, each solved alone (a case that
    needs more than 2 load steps is left to the second fit, where it gets 8)."""
    model = problem.apply(u)
    solvable = []
    for l in range(problem.n_cases):
        try:
            equilibrium(model, problem.inputs[l : l + 1], problem.origin, problem.size, max_steps=2)
        except SimulationError:
            continue
        solvable.append(l)
    return solvable


def _subset(measurement: Measurement, cases: list[int]) -> Measurement:
    """The measurement of the load cases ``cases`` only (its reference among them)."""
    return Measurement(
        measurement.points[cases],
        tuple(measurement.load_cases[l] for l in cases),
        measurement.parts,
        measurement.marks,
        measurement.reference,
        measurement.source,
    )


def _scene_from_marks(problem: Problem, state: State, marks: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per load case, the rigid motion carrying the model's marks (chassis frame) onto the measured."""
    o = problem.observations
    L = problem.n_cases
    x = np.einsum("nij,nj->ni", state.R[o.case, o.body], marks[o.mark]) + state.t[o.case, o.body]
    width = np.bincount(o.case, minlength=L).max()
    local = np.full((L, width, 3), np.nan)
    world = np.full((L, width, 3), np.nan)
    slot = np.zeros(o.n, dtype=int)
    for l in range(L):
        rows = np.flatnonzero(o.case == l)
        slot[rows] = np.arange(rows.size)
    local[o.case, slot] = x
    world[o.case, slot] = o.y
    poses = fit_poses(local, world)
    if not poses.fitted.all():
        raise InputError("a load case has too few non-collinear marks to place the scene")
    return poses.R_world_part, poses.t_world_part


def _marks_from_scene(problem: Problem, state: State, A: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Each mark's design coordinates: the mean over its load cases of the measured mark carried back."""
    o = problem.observations
    M = A[o.case] @ state.R[o.case, o.body]  # design -> CMM
    offset = np.einsum("nij,nj->ni", A[o.case], state.t[o.case, o.body]) + b[o.case]
    back = np.einsum("nji,nj->ni", M, o.y - offset)
    total = np.zeros((problem.n_marks, 3))
    np.add.at(total, o.mark, back)
    return total / np.bincount(o.mark, minlength=problem.n_marks)[:, None]


def _corrected_start(
    params: Parameters,
    model: Model,
    u: np.ndarray,
    state: State,
    A: np.ndarray,
    b: np.ndarray,
    measurement: Measurement,
    identified,
) -> tuple[np.ndarray, list[dict]]:
    """Free hardpoints of ideal joints moved to where ``identify`` locates the joints."""
    if identified is None:
        return u, []
    u = u.copy()
    ref = measurement.reference_index
    bodies = list(model.body_names)
    at = _element_points(model)
    corrections = []
    for entry in model.mechanism:
        kind = JOINT_TYPES[entry.type]
        if kind.elastic or not kind.has_location:
            continue
        try:
            joint = identified.joint(entry.name)
        except KeyError:
            continue
        hardpoint = at.get(entry.location)
        if hardpoint is None or joint.location is None or not joint.well_determined:
            continue
        sigma = joint.sigma_mm
        if not (np.isfinite(sigma).all() and sigma.max() < START_SIGMA_MM):
            continue
        indices = [
            k for k, p in enumerate(params.items) if p.section == "hardpoints" and p.element == hardpoint
        ]
        if len(indices) != 3:
            continue
        body = bodies.index(model.element(entry.location).bodies[0])
        R, t = state.R[ref, body], state.t[ref, body]
        current = u[indices].copy()
        target = R.T @ (A[ref].T @ (np.asarray(joint.location, dtype=float) - b[ref]) - t)
        if kind.location_on_axis and joint.axis is not None:  # a point of the axis: the nearest one
            axis = R.T @ (A[ref].T @ np.asarray(joint.axis, dtype=float))
            target = target + axis * (axis @ (current - target))
        u[indices] = target
        corrections.append(
            {"hardpoint": hardpoint, "joint": entry.name, "moved_mm": float(np.linalg.norm(target - current))}
        )
    return u, corrections


def _element_points(model: Model) -> dict[str, str]:
    """Element name -> the hardpoint its ``at`` names (elements placed by a hardpoint name)."""
    out = {}
    for section in ("joints", "bushings"):
        for table in model.document.get(section, []):
            if isinstance(table.get("at"), str):
                out[table["name"]] = table["at"]
    return out


# ---------------------------------------------------------------------------------- joints
def _probe_items(model: Model) -> list[tuple[str, str]]:
    """The model quantities the joints are made of: (``centre`` | ``axis`` | ``axis2``, element)."""
    items = []
    for entry in model.mechanism:
        items.append(("centre", entry.location))
        if entry.axis is not None:
            items.append(("axis", entry.axis))
        if entry.axis2 is not None:
            items.append(("axis2", entry.axis2))
    return items


def _probe_value(model: Model, item: tuple[str, str]) -> np.ndarray:
    kind, name = item
    return np.asarray(getattr(model.element(name), kind), dtype=float)


def _carried(
    model: Model, solution: Solution, item: tuple[str, str], k: int, ref: int, n_columns: int
) -> tuple[np.ndarray, np.ndarray]:
    """A probed point or direction in the CMM frame of the reference case, and its derivative.

    The scene-rotation columns are left to the caller (they turn about the case's centroid).

    Returns
    -------
    value : ndarray, shape (3,)
    derivative : ndarray, shape (3, n_columns)
        With respect to the internal parameters (first P columns) and the reference case's scene
        (``db``, ``dw``: the last 6 columns).
    """
    kind, name = item
    element = model.element(name)
    body_name = element.bodies[1] if kind == "axis2" else element.bodies[0]
    body = model.body_names.index(body_name)
    state = solution.state
    A, b = solution.A[ref], solution.b[ref]
    R, t, c = state.R[ref, body], state.t[ref, body], state.c[ref, body]
    design = _probe_value(model, item)
    d_design = solution.dprobe[3 * k : 3 * k + 3]  # (3, P)
    P = d_design.shape[1]
    out = np.zeros((3, n_columns))
    if kind == "centre":
        x = R @ design + t
        dx = R @ d_design
        if body > 0:
            dq = solution.dq[ref, body - 1]  # (6, P)
            dx = dx + dq[:3] - np.cross(x - c, dq[3:].T).T
        value = A @ x + b
        out[:, :P] = A @ dx
        out[:, -6:-3] = np.eye(3)
    else:
        x = R @ design
        dx = R @ d_design
        if body > 0:
            dq = solution.dq[ref, body - 1]
            dx = dx - np.cross(x, dq[3:].T).T
        value = A @ x
        out[:, :P] = A @ dx
    return value, out


# ---------------------------------------------------------------------------------- the result
def _result(
    measurement,
    model,
    params,
    problem,
    solution,
    start_values,
    initial_values,
    mark_keys,
    probe_items,
    noise_given,
    rigid,
    corrections,
    warnings,
) -> FitResult:
    o = problem.observations
    e = solution.residuals
    ssr = float((e**2).sum())
    scales = params.scales
    P, L = len(params), problem.n_cases
    # the final judgement holds only the directions the data do not see at all: the variance of those
    # held while iterating (seen, if very weakly) is in every sigma
    J_scaled = solution.J_params * scales
    keep, null = null_directions(J_scaled, solution.J_nuisance)
    n_kept = keep.shape[1]
    # the nuisance unknowns: 3 per mark and 6 per scene, less the 6 the gauge fixes (positive: checked
    # before the fit, with every parameter)
    dof = 3 * o.n - (n_kept + problem.nuisance_basis.shape[1])
    noise_fit = float(np.sqrt(ssr / dof))
    if noise_given is not None:
        noise, source = max(noise_given, NOISE_FLOOR_MM), "given"
    else:
        noise, source = (
            max(noise_fit, NOISE_FLOOR_MM),
            f"estimated from the fit's residuals ({dof} degrees of freedom)",
        )

    # covariance of (parameters seen, marks, scene): every weakly seen direction's share included, and
    # the second-order share of the fit's curvature along its longest directions (fit/_curvature.py)
    J = np.concatenate([J_scaled @ keep, solution.J_nuisance], axis=1)
    cov_z = noise**2 * np.linalg.pinv(J.T @ J, rcond=1e-14, hermitian=True)
    bent = curvature(problem, solution, keep, J, cov_z, noise)
    cov_z = cov_z + bent.covariance()
    kept_to_scaled = np.zeros((P, J.shape[1]))
    kept_to_scaled[:, :n_kept] = keep
    second_scaled = bent.covariance(kept_to_scaled)

    # what the data determine: the marginal covariance, the weak directions and their remedies
    judged = identifiability(J_scaled, solution.J_nuisance, keep, null, noise, second_scaled)
    names = params.names
    extra, cases = candidates(model, problem.inputs, measurement.reference_index)
    options = remedies(problem, solution, judged.weak, extra, cases, noise)
    held_span = _span([w.vector for w in solution.weak], len(params))
    weak_out = []
    for w, found in zip(judged.weak, options):
        combination = _combination(w.vector, names)
        best = [{"load_case": label, "sigma": sigma} for label, sigma in found[:REMEDIES_SHOWN]]
        held = bool(np.linalg.norm(held_span.T @ w.vector) > 0.5) or not np.isfinite(w.sigma)
        weak_out.append(
            FitWeakDirection(combination, dict(zip(names, map(float, w.vector))), w.sigma, held, best)
        )
        warnings.append(_weak_warning(combination, w.sigma, held, found))

    T = scales[:, None] * keep  # d u / d kept
    dvalue = params.value_jacobian(solution.u)
    # the values' covariance: the scaled one's first-order share carried to the values, and the
    # second-order share with the values' own curvature (a stiffness is the exponential of its
    # internal coordinate)
    first = judged.covariance - second_scaled
    first_order = (dvalue * scales)[:, None] * first * (dvalue * scales)[None, :]
    covariance = first_order + bent.covariance(
        scales[:, None] * kept_to_scaled, dvalue, np.where(params.log, dvalue, 0.0)
    )
    values = params.external(solution.u)
    sigma = np.where(np.isfinite(judged.sigma), np.sqrt(np.clip(np.diag(covariance), 0.0, None)), np.inf)
    # a stiffness's relative 1-sigma as a compliance (its inverse, in which the marks are nearly linear):
    # c = exp(-u), so dc / c = -du and d2c / c = du^2
    ones = np.ones(P)
    second_compliance = bent.covariance(scales[:, None] * kept_to_scaled, -ones, ones)
    relative = np.diag(first) * scales**2 + np.diag(second_compliance)
    compliance = np.sqrt(np.clip(relative, 0.0, None))
    low, high = _intervals(values, sigma, compliance, params.log)
    parameters = [
        FitParameter(
            p.name,
            p.unit,
            float(start_values[i]),
            float(initial_values[i]),
            float(values[i]),
            float(sigma[i]) if np.isfinite(sigma[i]) else float("nan"),
            bool(judged.determined[i]),
            (float(low[i]), float(high[i])),
        )
        for i, p in enumerate(params.items)
    ]

    # the located joints, with their covariance
    ref = measurement.reference_index
    n_z = J.shape[1]
    scene_ref = n_z - 6 * (L - ref)  # the scene's columns close the nuisance basis

    def to_z(derivative: np.ndarray) -> np.ndarray:
        """(3, P + 6) in internal parameters and the reference scene -> (3, n_z)."""
        G = np.zeros((3, n_z))
        G[:, :n_kept] = derivative[:, :P] @ T
        G[:, scene_ref : scene_ref + 6] = derivative[:, P:]
        return G

    joints = []
    k = 0
    centroid = o.centroid[ref]
    for entry in model.mechanism:
        outputs = {}
        for kind in ("centre", "axis", "axis2"):
            name = {"centre": entry.location, "axis": entry.axis, "axis2": entry.axis2}[kind]
            if name is None:
                continue
            value, derivative = _carried(solution.state.model, solution, (kind, name), k, ref, P + 6)
            # scene rotation about the case's centroid
            lever = value - centroid if kind == "centre" else value
            derivative[:, -3:] = -skew(lever)
            outputs[kind] = (value, to_z(derivative))
            k += 1
        located = model.element(entry.location)
        location, G = outputs["centre"]
        cov_location = G @ cov_z @ G.T
        axis = axis2 = None
        axis_sigma = axis_cone = axis2_sigma = axis2_cone = None
        if "axis" in outputs:
            axis, G_axis = outputs["axis"]
            axis_sigma, axis_cone = _angular(axis, G_axis @ cov_z @ G_axis.T)
            axis = canonical_sign(axis)
        if "axis2" in outputs:
            axis2, G_axis2 = outputs["axis2"]
            axis2_sigma, axis2_cone = _angular(axis2, G_axis2 @ cov_z @ G_axis2.T)
            axis2 = canonical_sign(axis2)
        joints.append(
            JointResult(
                name=entry.name,
                type=entry.type,
                parts=tuple(entry.parts),
                location=location,
                axis=axis,
                axis2=axis2,
                well_determined=bool(np.sqrt(np.linalg.eigvalsh(cov_location).max(initial=0.0)) < 50.0),
                extra={
                    "model_element": located.name,
                    "model_element_type": "bushing" if isinstance(located, Bushing) else located.type,
                },
                uncertainty=JointUncertainty(
                    method="fit",
                    noise_mm=noise,
                    covariance_mm2=0.5 * (cov_location + cov_location.T),
                    axis_sigma_deg=axis_sigma,
                    axis_cone_95_deg=axis_cone,
                    axis2_sigma_deg=axis2_sigma,
                    axis2_cone_95_deg=axis2_cone,
                ),
            )
        )

    # residuals per part and load case
    distance2 = (e**2).sum(axis=1)
    n_parts = len(measurement.parts)
    sums = np.zeros((L, n_parts))
    counts = np.zeros((L, n_parts))
    np.add.at(sums, (o.case, o.part), distance2)
    np.add.at(counts, (o.case, o.part), 1)
    with np.errstate(invalid="ignore", divide="ignore"):
        per_part = np.where(counts > 0, np.sqrt(sums / np.maximum(counts, 1)), np.nan)

    statistic, p_value = model_test(ssr, dof, rigid, NOISE_FLOOR_MM)
    if np.isfinite(p_value) and p_value < P_VALUE_WARNING:
        warnings.append(
            f"the model does not explain the data: the fit leaves {noise_fit:.3g} mm of residual per "
            f"coordinate where rigid-body fits of the parts find {rigid.noise_mm:.3g} mm of mark noise "
            f"(F = {statistic:.3g} with {dof - rigid.dof} and {rigid.dof} degrees of freedom, "
            f"p = {p_value:.2g}); rubber is not linear and a real suspension is not the model: read the "
            "residuals per part and load case"
        )
    if not solution.converged:
        warnings.append(
            f"the fit did not converge in {solution.iterations} iterations: the values are the last iterate's"
        )

    marks = {key: solution.marks[k] for k, key in enumerate(mark_keys)}
    fitted = params.apply(solution.u, marks=marks, source=f"fit of {model.source}")
    return FitResult(
        model=fitted,
        parameters=parameters,
        covariance=covariance,
        first_order_covariance=first_order,
        weak_directions=weak_out,
        joints=joints,
        load_cases=measurement.load_cases,
        reference_load_case=measurement.reference,
        parts=measurement.parts,
        residuals_mm=per_part,
        rms_mm=float(np.sqrt(ssr / (3 * o.n))),
        max_mm=float(np.sqrt(distance2.max())),
        noise_mm=noise,
        noise_source=source,
        noise_fit_mm=noise_fit,
        noise_pose_fits_mm=rigid.noise_mm,
        dof=int(dof),
        dof_pose_fits=rigid.dof,
        f_statistic=statistic,
        p_value=p_value,
        R_cmm_chassis=solution.A,
        t_cmm_chassis=solution.b,
        iterations=solution.iterations,
        converged=solution.converged,
        warnings=warnings,
        start_corrections=corrections,
        source=measurement.source,
        model_source=model.source,
        frame_marks=() if problem.frame is None else tuple(mark_keys[k][1] for k in problem.frame[0]),
        internal_covariance=scales[:, None] * judged.covariance * scales[None, :],
        logarithmic=tuple(bool(flag) for flag in params.log),
    )


def _intervals(
    values: np.ndarray, sigma: np.ndarray, compliance: np.ndarray, log: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """The 95% intervals of the parameters: (P,) lower and upper ends, in their units.

    A coordinate, a preload or a force: ``value +- 1.96 sigma``. A stiffness or a rate: the interval
    of its compliance ``c = 1/k``, ``c_hat (1 +- 1.96 r)`` with ``r`` its relative 1-sigma
    (``compliance``), carried back: ``k_hat / (1 + 1.96 r)`` to ``k_hat / (1 - 1.96 r)`` (``inf`` when
    the data do not exclude an infinitely stiff element). The marks move with a deflection, the
    force over the stiffness: a stiff bushing known to tens of percent has a skewed stiffness and a
    symmetric compliance (``docs/fit.md``, "A stiffness's interval is its compliance's"). NaN where
    a null direction touches the parameter.
    """
    z = np.sqrt(CHI2_95[1])
    with np.errstate(divide="ignore", invalid="ignore"):
        low = np.where(log, values / (1.0 + z * compliance), values - z * sigma)
        stiff = np.where(z * compliance < 1.0, values / (1.0 - z * compliance), np.inf)
        high = np.where(log, stiff, values + z * sigma)
    unknown = ~np.isfinite(sigma)
    return np.where(unknown, np.nan, low), np.where(unknown, np.nan, high)


def _angular(u: np.ndarray, cov: np.ndarray) -> tuple[float, float]:
    """Angular 1-sigma (root of the two tilt variances) and 95% cone half-angle of an axis, degrees."""
    E = tangent_bases(u)
    values = np.clip(np.linalg.eigvalsh(E.T @ (0.5 * (cov + cov.T)) @ E), 0, None)
    return float(np.degrees(np.sqrt(values.sum()))), float(np.degrees(np.sqrt(CHI2_95[2] * values.max())))


def _span(vectors: list[np.ndarray], size: int) -> np.ndarray:
    """An orthonormal basis (size, k) of the span of ``vectors``."""
    if not vectors:
        return np.zeros((size, 0))
    return np.linalg.qr(np.array(vectors).T)[0]


def _weak_warning(combination: str, sigma: float, held: bool, found: list[tuple[str, float]]) -> str:
    """The warning for a weak direction: what it is, its 1-sigma, the load case that would pin it."""
    if not np.isfinite(sigma):
        text = f"not determined by the data: {combination} (the data do not see it: held at its start)"
    elif held:
        text = (
            f"not determined by the data: {combination} (1-sigma {sigma:.3g} scaled units, mm or %, above "
            f"{HOLD_SIGMA:g}: held at its start, its share in every sigma)"
        )
    else:
        text = (
            f"not determined by the data: {combination} (1-sigma {sigma:.3g} scaled units, mm or %, above "
            f"{MAX_SIGMA:g}; iterated, its share in every sigma)"
        )
    pins = [(label, s) for label, s in found if s <= MAX_SIGMA]
    if pins:
        label, s = pins[0]
        return text + f"; {label} would determine it (1-sigma {s:.3g})"
    if found and np.isfinite(found[0][1]):
        label, s = found[0]
        return text + f"; no candidate load case determines it ({label} helps most: 1-sigma {s:.3g})"
    return text


def _combination(v: np.ndarray, names: tuple[str, ...]) -> str:
    """``0.71 front_bushing.x - 0.70 rear_bushing.x``: the parameters that make up 90% of the norm of
    ``v``, largest first (``...`` when others are left out)."""
    order = [k for k in named_terms(v) if abs(v[k]) >= 0.005]  # shown as 0.01 or more
    text = ""
    for n, k in enumerate(order):
        sign = "-" if v[k] < 0 else "+"
        magnitude = f"{abs(v[k]):.2f} {names[k]}"
        text += (("-" if sign == "-" else "") + magnitude) if n == 0 else f" {sign} {magnitude}"
    if len(order) < int((np.abs(v) >= 0.005).sum()):
        text += " + ..."
    return text
