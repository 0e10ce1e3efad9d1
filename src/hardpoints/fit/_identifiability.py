"""What the data determine: the marginal covariance, the weak directions, the load cases that would help.

The covariance of the scaled parameters is the marginal one: the Gauss-Newton information with
every nuisance unknown (marks, scene) projected out, ``N = Jr^T Jr``, inverted on the directions
the data see (the complement of the null directions, which are held while iterating and have
infinite variance)::

    C = noise^2 * Q (Q^T N Q)^-1 Q^T          (scaled units^2: mm^2, or percent^2)

to which the fit adds the second-order share of its curvature (:mod:`._curvature`). The gauge is
fixed by a constraint (:func:`._solve.gauge_basis`), not by a prior, so ``C`` is the prior-free
covariance of the least-squares estimate in the gauge-fixed space: every weakly seen direction's
share is in it. A parameter is **determined** when no null direction touches it and
its marginal 1-sigma ``sqrt(C_ii)`` is at most :data:`MAX_SIGMA` scaled units (50 mm, or 50%).

A **weak direction** is a null direction or an eigenvector of ``C`` whose 1-sigma exceeds
:data:`MAX_SIGMA`; it is named by the parameters that make up :data:`NAMED_SHARE` of its norm.
For each, :func:`remedies` computes how much candidate extra load cases, solved by the model at
the fitted parameters, would shrink its 1-sigma: each input of the model beyond its measured range,
and the forces the model is not loaded with (a longitudinal and a lateral force at the point of
each input's load, a camber couple about the wheel centre).
"""

from __future__ import annotations

import copy
from dataclasses import dataclass

import numpy as np

from ..errors import HardpointsError
from ..io.model import model_from_document
from ..sim._model import Model
from ._equilibrium import equilibrium
from ._solve import (
    RANK_TOLERANCE,
    Observations,
    Problem,
    Solution,
    WeakDirection,
    readable_basis,
    reduced_jacobian,
)

__all__ = [
    "MAX_SIGMA",
    "NAMED_SHARE",
    "Candidate",
    "Identifiability",
    "candidates",
    "identifiability",
    "named_terms",
    "remedies",
]

#: A parameter or direction whose marginal 1-sigma exceeds this many scaled units (mm for a
#: coordinate, percent for a stiffness) is not determined by the data.
MAX_SIGMA = 50.0
#: A weak direction is named by the fewest parameters that make up this fraction of its norm.
NAMED_SHARE = 0.9
#: A parameter whose coefficient in a null direction exceeds this is not determined.
NULL_SHARE = 1e-3
#: The candidate forces are this fraction of the largest measured value of the load's input.
CANDIDATE_FRACTION = 0.5


@dataclass(frozen=True, eq=False)
class Identifiability:
    """The marginal covariance of the scaled parameters and what it says.

    Attributes
    ----------
    covariance : ndarray, shape (P, P)
        Scaled units squared (zero along the null directions).
    sigma : ndarray, shape (P,)
        Marginal 1-sigma, scaled units (inf where a null direction touches the parameter).
    determined : ndarray of bool, shape (P,)
    weak : list of WeakDirection
        The null directions (sigma inf), then the weakly seen ones (sigma above MAX_SIGMA).
    """

    covariance: np.ndarray
    sigma: np.ndarray
    determined: np.ndarray
    weak: list[WeakDirection]


def identifiability(
    J_params: np.ndarray,
    J_nuisance: np.ndarray,
    keep: np.ndarray,
    null: list[WeakDirection],
    noise_mm: float,
    second_order: np.ndarray | None = None,
) -> Identifiability:
    """The marginal covariance (see the module) and the determined parameters.

    Parameters
    ----------
    J_params : ndarray, shape (r, P)
        Derivative of the residuals with respect to the scaled parameters.
    J_nuisance : ndarray, shape (r, q)
    keep : ndarray, shape (P, P_kept)
        Orthonormal basis of the directions the data see.
    null : list of WeakDirection
        The null directions (in the complement of ``keep``).
    noise_mm : float
    second_order : ndarray, shape (P, P), optional
        The second-order covariance of the scaled parameters (:mod:`._curvature`), added to the
        Gauss-Newton one before the judgement.
    """
    P = J_params.shape[1]
    reduced = reduced_jacobian(J_params @ keep, J_nuisance)
    covariance = noise_mm**2 * keep @ np.linalg.pinv(reduced.T @ reduced, hermitian=True) @ keep.T
    if second_order is not None:
        covariance = covariance + second_order
    covariance = 0.5 * (covariance + covariance.T)
    sigma = np.sqrt(np.clip(np.diag(covariance), 0.0, None))
    for w in null:
        sigma[np.abs(w.vector) > NULL_SHARE] = np.inf
    values, vectors = np.linalg.eigh(covariance)
    loose = vectors[:, np.sqrt(np.clip(values, 0.0, None)) > MAX_SIGMA]
    weak = list(null)
    if loose.shape[1]:
        for v in readable_basis(loose).T:
            weak.append(
                WeakDirection(
                    v, float(noise_mm / np.sqrt(v @ covariance @ v)), float(np.sqrt(v @ covariance @ v))
                )
            )
    return Identifiability(covariance, sigma, sigma <= MAX_SIGMA if P else np.zeros(0, bool), weak)


def named_terms(v: np.ndarray, share: float = NAMED_SHARE) -> np.ndarray:
    """Indices of the fewest coefficients of ``v`` (P,) whose norm is ``share`` of its norm, largest first."""
    order = np.argsort(-np.abs(v))
    cumulative = np.sqrt(np.cumsum(v[order] ** 2))
    count = int(np.searchsorted(cumulative, share * np.linalg.norm(v) * (1 - 1e-12))) + 1
    return order[: min(count, len(v))]


# ---------------------------------------------------------------------------------- remedies
@dataclass(frozen=True, eq=False)
class Candidate:
    """An extra load case the measurement could have had.

    Attributes
    ----------
    label : str
        What it is, in words (``"a lateral force (Y) of 3500 N at contact_patch"``).
    inputs : ndarray, shape (n_inputs + n_extra,)
        The inputs of the model with the extra loads (:func:`candidates`' document).
    """

    label: str
    inputs: np.ndarray


def candidates(model: Model, inputs: np.ndarray, reference: int) -> tuple[dict, list[Candidate]]:
    """The candidate load cases, and the model document that can load them.

    Parameters
    ----------
    model : Model
        The fitted model's start (its document, with the ``[inputs]`` the measurement used).
    inputs : ndarray, shape (L, n_inputs)
        The measured load cases' inputs.
    reference : int
        The reference load case (its inputs are kept in each candidate but the one changed).

    Returns
    -------
    extra : dict
        ``{"inputs": {name: 0.0}, "loads": [tables]}``: the inputs and ``[[loads]]`` entries to add
        to a model document (:func:`with_extra_loads`).
    cases : list of Candidate
    """
    names = list(model.inputs)
    extra_inputs: dict[str, float] = {}
    extra_loads: list[dict] = []
    changes: list[tuple[str, dict[str, float]]] = []  # (label, the inputs changed from the reference)
    for k, name in enumerate(names):
        low, high = float(inputs[:, k].min()), float(inputs[:, k].max())
        span = high - low
        if span > 0:
            for value, word in ((high + 0.5 * span, "above"), (low - 0.5 * span, "below")):
                changes.append((f"{name} = {value:.4g} ({word} the measured range)", {name: value}))
    loads = [load for load in model.document.get("loads", []) if load.get("input") in names]
    words = ("longitudinal (X)", "lateral (Y)", "vertical (Z)")
    for load in loads:
        magnitude = CANDIDATE_FRACTION * float(np.abs(inputs[:, names.index(load["input"])]).max())
        if magnitude <= 0:
            continue
        direction = next(item.vector for item in model.loads if item.name == load["name"])
        for axis in sorted(np.argsort(np.abs(direction))[:2]):  # the two axes across the load
            extra = f"candidate_{load['name']}_{'xyz'[axis]}"
            extra_inputs[extra] = 0.0
            unit = [0.0, 0.0, 0.0]
            unit[axis] = 1.0
            extra_loads.append(
                {"name": extra, "body": load["body"], "at": load["at"], "direction": unit, "input": extra}
            )
            label = f"a {words[axis]} force of {magnitude:.4g} N at {load['at']} on {load['body']}"
            changes.append((label, {extra: magnitude}))
    suspension = model.document.get("suspension") or {}
    if loads and "wheel_centre" in suspension and suspension.get("upright"):
        load = loads[0]
        magnitude = CANDIDATE_FRACTION * float(np.abs(inputs[:, names.index(load["input"])]).max())
        extra_inputs["candidate_camber"] = 0.0
        for sign, at, end in ((1.0, suspension["wheel_centre"], "wheel"), (-1.0, load["at"], "ground")):
            extra_loads.append(
                {
                    "name": f"candidate_camber_{end}",
                    "body": suspension["upright"],
                    "at": at,
                    "direction": [0.0, sign, 0.0],
                    "input": "candidate_camber",
                }
            )
        label = (
            f"a camber couple: {magnitude:.4g} N along +Y at the wheel centre and along -Y at {load['at']}"
        )
        changes.append((label, {"candidate_camber": magnitude}))
    columns = names + list(extra_inputs)
    cases = []
    for label, changed in changes:
        row = np.concatenate([inputs[reference], np.zeros(len(extra_inputs))])
        for name, value in changed.items():
            row[columns.index(name)] = value
        cases.append(Candidate(label, row))
    return {"inputs": extra_inputs, "loads": extra_loads}, cases


def with_extra_loads(model: Model, extra: dict) -> Model:
    """``model`` with the candidate inputs and loads of :func:`candidates` added."""
    document = copy.deepcopy(model.document)
    document["inputs"] = {**document["inputs"], **extra["inputs"]}
    document["loads"] = [*document.get("loads", []), *copy.deepcopy(extra["loads"])]
    return model_from_document(document, model.source)


def remedies(
    problem: Problem,
    solution: Solution,
    weak: list[WeakDirection],
    extra: dict,
    cases: list[Candidate],
    noise_mm: float,
) -> list[list[tuple[str, float]]]:
    """For each weak direction, each candidate load case and the 1-sigma the direction would have
    with that case added to the measurement (every mark measured in it), best first.

    The candidate cases are solved by the model at the fitted parameters; their Jacobian rows join
    the measurement's, with a scene motion of their own and the same marks, and the marginal
    variance of the direction (scaled units) is recomputed. A candidate without an equilibrium is
    left out.

    Returns
    -------
    list (one per weak direction) of list of (label, sigma), sigma in scaled units (inf: still not seen).
    """
    if not weak or not cases:
        return [[] for _ in weak]

    def apply(u: np.ndarray) -> Model:
        return with_extra_loads(problem.apply(u), extra)

    inputs = np.array([c.inputs for c in cases])
    try:
        state = equilibrium(apply(solution.u), inputs, problem.origin, problem.size)
    except HardpointsError:
        solved = []
        for one in cases:
            try:
                equilibrium(apply(solution.u), one.inputs[None], problem.origin, problem.size)
            except HardpointsError:
                continue
            solved.append(one)
        if not solved:
            return [[] for _ in weak]
        cases = solved
        inputs = np.array([c.inputs for c in cases])
        state = equilibrium(apply(solution.u), inputs, problem.origin, problem.size)
    K = problem.n_marks
    marks_body = np.zeros(K, dtype=int)
    marks_body[problem.observations.mark] = problem.observations.body
    C = len(cases)
    case = np.repeat(np.arange(C), K)
    mark = np.tile(np.arange(K), C)
    body = marks_body[mark]
    y = np.einsum("nij,nj->ni", state.R[case, body], solution.marks[mark]) + state.t[case, body]
    centroid = np.array([y[case == c].mean(axis=0) for c in range(C)])
    observations = Observations(y, case, body, mark, np.zeros_like(case), centroid)
    size = 3 * K + 6 * C
    candidate = Problem(
        apply,
        problem.scales,
        inputs,
        problem.origin,
        problem.size,
        observations,
        K,
        problem.probe,
        np.eye(size),
    )
    A = np.broadcast_to(np.eye(3), (C, 3, 3)).copy()
    b = np.zeros((C, 3))
    J_c, N_c, _, _ = candidate.jacobian(state, solution.u, solution.marks, A, b)
    scales = problem.scales
    J_c = J_c * scales
    marks_basis = problem.nuisance_basis[: 3 * K]  # (3K, q)
    J_p = solution.J_params * scales
    J_n = solution.J_nuisance
    q = J_n.shape[1]
    rows = 3 * K
    out: list[list[tuple[str, float]]] = [[] for _ in weak]
    for c, case_ in enumerate(cases):
        sl = slice(rows * c, rows * (c + 1))
        nuisance = np.zeros((J_n.shape[0] + rows, q + 6))
        nuisance[: J_n.shape[0], :q] = J_n
        nuisance[J_n.shape[0] :, :q] = N_c[sl, : 3 * K] @ marks_basis
        nuisance[J_n.shape[0] :, q:] = N_c[sl, 3 * K + 6 * c : 3 * K + 6 * c + 6]
        reduced = reduced_jacobian(np.vstack([J_p, J_c[sl]]), nuisance)
        _, sv, Vt = np.linalg.svd(reduced, full_matrices=False)
        seen = sv > RANK_TOLERANCE * max(sv.max(initial=0.0), 1e-300)
        for k, w in enumerate(weak):
            hidden = np.linalg.norm(Vt[~seen] @ w.vector) > 1e-6
            coordinates = (Vt[seen] @ w.vector) / sv[seen]
            sigma = np.inf if hidden else float(noise_mm * np.linalg.norm(coordinates))
            out[k].append((case_.label, sigma))
    return [sorted(options, key=lambda item: item[1]) for options in out]
