"""Plan the measurement: which load cases to measure so that every joint comes out best.

A test crew can measure only so many load cases. Given a model of the corner (the simulator's,
:mod:`hardpoints.sim`), the ranges of its inputs (or a list of allowed load cases), the mark noise
and the number of load cases, :func:`plan_load_cases` chooses the set that minimises a documented
criterion of the joints' predicted errors, and says how well the plan and a reference protocol
(the paper's 9 cases, or one the user gives) determine each joint. See ``docs/plan.md``.

The prediction (ideal joints)
-----------------------------
For each ideal joint, the predicted covariance of its location is the Cramer-Rao bound of the
joint-constrained maximum likelihood (:func:`hardpoints.likelihood.cramer_rao_bound`) at the
model's true joint and poses. The information about the joint's global unknowns (both parts'
shapes and the joint frames) is a sum over the load cases of each case's information with its
own pose and joint coordinates eliminated (a Schur complement, per candidate)::

    S(set) = sum_{l in set} S_l,   S_l = B_l^T B_l - B_l^T A_l (A_l^T A_l)^-1 A_l^T B_l

(``A_l``, ``B_l``: the weighted Jacobians of case ``l``'s marks with respect to its own and to the
global unknowns). ``S_l`` is computed once per candidate; a set's bound is then one small solve
(the reported location also depends on the reference load case's pose, which is in every set).
A test checks that this equals :func:`~hardpoints.likelihood.cramer_rao_bound` of the set.

The criterion and the search
----------------------------
- ``"worst"`` (default): the largest, over the ideal joints, of ``error_95 / target``, with
  ``error_95 = sqrt(chi2_3(0.95) lambda_max(C))`` (the largest semi-axis of the 95% ellipsoid, as
  the result reports it) and ``target`` in mm per joint (default 1 mm for every joint: the worst
  95% error in mm).
- ``"d-optimal"``: ``sum_j log det C_j`` over the ideal joints' location covariances (D_s-optimality
  on the joint locations; the targets then do not matter).

The reference load case (the model's reference inputs, the design load) is always in the set.
The start is a space-filling set (farthest points in the inputs scaled to their ranges, from the
reference); then a Fedorov exchange: the best swap of one chosen case for one candidate, until no
swap lowers the criterion. Each load case is chosen at most once.

Elastic joints and struts deflect: their error is model error more than noise, and the
information above does not hold them. They are left out of the criterion; for the plan and the
protocol compared the closed form's first-order noise 95% error is printed beside them
(:func:`hardpoints.identify` on the noise-free marks at the given noise), marked as such.
"""

from __future__ import annotations

import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace

import numpy as np

from ._stats import CHI2_95
from .errors import InputError, OptionError
from .fit._loads import Loads
from .likelihood._estimate import SINGULAR_INFORMATION
from .mechanism import Mechanism
from .result import JointResult, Result
from .sim import Load, Model, simulate
from .sim import solve as solve_equilibria

__all__ = [
    "CRITERIA",
    "PAPER_FZ_N",
    "PAPER_RACK_MM",
    "JointPrediction",
    "Plan",
    "ProbeAdvice",
    "candidate_grid",
    "paper_protocol",
    "parse_input_ranges",
    "plan_load_cases",
    "plan_table",
    "predict_errors",
]

#: The criteria :func:`plan_load_cases` minimises (see the module docstring).
CRITERIA = ("worst", "d-optimal")

#: The paper's protocol: every combination of these vertical forces (N) and rack travels (mm).
PAPER_FZ_N = (1000.0, 4000.0, 7000.0)
PAPER_RACK_MM = (-40.0, 0.0, 40.0)

#: Values per input range when the range gives no count (``fz=1000:7000``).
DEFAULT_STEPS = 7

#: The force (N) of a probe input (a longitudinal or lateral force at the tyre's load point).
PROBE_FORCE_N = 3000.0

_RANGE = re.compile(r"^\s*([A-Za-z_][A-Za-z0-9_]*)\s*=\s*([^=]+?)\s*$")


# ---------------------------------------------------------------------------------- results
@dataclass(frozen=True, eq=False)
class JointPrediction:
    """The predicted error of one joint for one set of load cases.

    Attributes
    ----------
    name, type : str
    parts : tuple of str
    covariance_mm2 : ndarray, shape (3, 3), mm^2
        Of the location in the reference load case's frame (NaN when not determined).
    error_95_mm : float
        ``sqrt(chi2_3(0.95) lambda_max)``: the largest semi-axis of the 95% ellipsoid (inf when not
        determined).
    sigma_mm : float
        ``sqrt(trace covariance)``: the predicted root-mean-square error of the location.
    weak_direction : ndarray, shape (3,)
        The ellipsoid's longest axis (unit).
    source : {"cramer-rao", "closed-form"}
        The maximum likelihood's bound (ideal joints, in the criterion), or the closed form's
        first-order noise covariance (elastic joints and struts: not in the criterion; their
        model error is not in it either).
    """

    name: str
    type: str
    parts: tuple[str, str]
    covariance_mm2: np.ndarray
    error_95_mm: float
    sigma_mm: float
    weak_direction: np.ndarray
    source: str

    @property
    def in_criterion(self) -> bool:
        return self.source == "cramer-rao"


@dataclass(frozen=True, eq=False)
class ProbeAdvice:
    """What one load case with an input the candidates do not vary would add.

    Attributes
    ----------
    input : str
        ``"fx"`` (longitudinal) or ``"fy"`` (lateral), a force at the tyre's load point.
    force_N : float
    joint : str
        The joint the criterion is worst for.
    error_95_mm : float
        That joint's 95% error with the plan and one load case more: the reference inputs, this
        force (either sign, the better) and the rack that helps most.
    grid_error_95_mm : float
        The same with the best candidate of the grid as the load case more instead.
    """

    input: str
    force_N: float
    joint: str
    error_95_mm: float
    grid_error_95_mm: float


@dataclass(frozen=True, eq=False)
class Plan:
    """The chosen load cases, and how well they and a protocol compared determine every joint.

    Attributes
    ----------
    loads : Loads
        The plan, the reference load case first: a loads file for ``simulate``, ``fit`` and a crew.
    compare : Loads
        The protocol compared (the paper's, or the user's).
    criterion : str
    targets_mm : dict of str to float
        The target 95% error of each ideal joint (criterion ``"worst"``).
    value, compare_value : float
        The criterion of the plan and of the compared protocol (lower is better).
    predicted, compared : tuple of JointPrediction
        Per joint, the ideal joints first.
    noise_mm : float
    candidates : Loads
        Every load case the plan could choose from (the reference among them).
    exchanges : int
        Swaps the exchange made after the start.
    evaluations : int
        Sets whose criterion was evaluated.
    advice : tuple of ProbeAdvice
        The information a longitudinal or lateral force would add to the worst joint.
    notes : tuple of str
        What the plan could not do, in words (candidates without equilibrium, a joint the inputs
        cannot pin).
    """

    loads: Loads
    compare: Loads
    criterion: str
    targets_mm: dict[str, float]
    value: float
    compare_value: float
    predicted: tuple[JointPrediction, ...]
    compared: tuple[JointPrediction, ...]
    noise_mm: float
    candidates: Loads
    exchanges: int
    evaluations: int
    advice: tuple[ProbeAdvice, ...]
    notes: tuple[str, ...]

    def joint(self, name: str) -> JointPrediction:
        """The plan's prediction for the joint ``name``."""
        return next(p for p in self.predicted if p.name == name)

    def compared_joint(self, name: str) -> JointPrediction:
        """The compared protocol's prediction for the joint ``name``."""
        return next(p for p in self.compared if p.name == name)


# ---------------------------------------------------------------------------------- inputs
def parse_input_ranges(text: str, model: Model) -> dict[str, np.ndarray]:
    """Input ranges from text: ``'fz=1000:7000, rack=-40:40'``.

    Each item is ``name=start:stop`` (:data:`DEFAULT_STEPS` values, evenly spaced, both ends
    included), ``name=start:stop:count`` or ``name=value``. An input of the model left out keeps its
    reference value.

    Returns
    -------
    dict of str to ndarray
        Input name -> its values (N for a load, mm for a drive), for every input given.

    Raises
    ------
    InputError
        A malformed item, an input the model does not have, a count below 2, a number that is
        not finite.
    """
    out: dict[str, np.ndarray] = {}
    for item in (part for part in text.split(",") if part.strip()):
        match = _RANGE.match(item)
        if match is None:
            raise InputError(
                f"input range {item.strip()!r}: write name=start:stop[:count] or name=value, "
                "e.g. 'fz=1000:7000'"
            )
        name, spec = match.groups()
        if name not in model.inputs:
            raise InputError(
                f"input range {item.strip()!r}: the model {model.source} has no input {name!r}; "
                f"its inputs are {list(model.inputs)}"
            )
        if name in out:
            raise InputError(f"input {name!r} is given twice in {text!r}; give each input once")
        fields = [f.strip() for f in spec.split(":")]
        try:
            numbers = [float(f) for f in fields]
        except ValueError:
            raise InputError(
                f"input range {item.strip()!r}: {spec!r} is not start:stop[:count] in numbers"
            ) from None
        if len(fields) > 3 or not np.isfinite(numbers).all():
            raise InputError(
                f"input range {item.strip()!r}: write name=start:stop[:count] with finite numbers"
            )
        if len(numbers) == 1:
            out[name] = np.array(numbers)
            continue
        count = DEFAULT_STEPS if len(numbers) == 2 else numbers[2]
        if count != int(count) or count < 2:
            raise InputError(f"input range {item.strip()!r}: the count must be a whole number of 2 or more")
        out[name] = np.linspace(numbers[0], numbers[1], int(count))
    if not out:
        raise InputError(f"no input range in {text!r}; give e.g. 'fz=1000:7000, rack=-40:40'")
    return out


def candidate_grid(model: Model, ranges: Mapping[str, Sequence[float] | np.ndarray]) -> Loads:
    """Every combination of the input values (the first input of the model varying slowest), and
    the reference load case (the model's reference inputs) if the grid does not hold it.

    Labels read as :func:`hardpoints.sim.simulate` labels its load cases (``fz1000_rack-40``).
    """
    axes = [np.atleast_1d(np.asarray(ranges.get(n, [v]), dtype=float)) for n, v in model.inputs.items()]
    rows = np.array(np.meshgrid(*axes, indexing="ij")).reshape(len(axes), -1).T
    reference = np.array(list(model.inputs.values()), dtype=float)
    if not np.any(np.all(np.isclose(rows, reference, rtol=0, atol=1e-9), axis=1)):
        rows = np.vstack([reference[None], rows])
    return _loads(model, rows, source="the candidate grid")


def paper_protocol(model: Model) -> Loads:
    """The paper's 9 load cases: vertical force 1, 4, 7 kN times rack travel -40, 0, +40 mm."""
    missing = [n for n in ("fz", "rack") if n not in model.inputs]
    if missing:
        raise InputError(
            f"the model {model.source} has no input {' or '.join(map(repr, missing))}: the paper's protocol "
            "varies fz and rack; give the protocol to compare with (--compare loads.csv)"
        )
    return candidate_grid(model, {"fz": PAPER_FZ_N, "rack": PAPER_RACK_MM})


def _loads(model: Model, rows: np.ndarray, source: str) -> Loads:
    names = list(model.inputs)
    varied = [k for k in range(len(names)) if len(np.unique(rows[:, k])) > 1] or [0]
    labels = ["_".join(f"{names[k]}{row[k]:g}" for k in varied) for row in rows]
    return Loads(tuple(labels), {n: rows[:, k].copy() for k, n in enumerate(names)}, source=source)


def _rows(model: Model, loads: Loads) -> np.ndarray:
    """The (L, n_inputs) inputs of ``loads`` in the model's order; a missing input at its reference."""
    where = loads.source or "the loads"
    for name in loads.inputs:
        if name not in model.inputs:
            raise InputError(
                f"{where}: column {name!r} is not an input of the model {model.source}; its inputs "
                f"are {list(model.inputs)}"
            )
    L = len(loads.load_cases)
    return np.column_stack(
        [np.asarray(loads.inputs.get(n, np.full(L, v)), dtype=float) for n, v in model.inputs.items()]
    ).reshape(L, len(model.inputs))


def _reference_index(model: Model, rows: np.ndarray) -> int:
    """The load case at the model's reference inputs, else the first (as ``identify`` takes it)."""
    reference = np.array(list(model.inputs.values()), dtype=float)
    hits = np.flatnonzero(np.all(np.isclose(rows, reference, rtol=0, atol=1e-9), axis=1))
    return int(hits[0]) if hits.size else 0


# ---------------------------------------------------------------------------------- the information
@dataclass(frozen=True, eq=False)
class _Scene:
    """The model solved in a set of load cases: marks (noise-free) and the true joints."""

    rows: np.ndarray  # (L, n_inputs)
    points: np.ndarray  # (L, P, M, 3) mm
    parts: tuple[str, ...]
    marks: tuple[tuple[str, ...], ...]
    reference: int
    truth: Result  # kind "truth": the true joints in the reference load case
    mechanism: Mechanism
    kept: np.ndarray  # (L_given,) bool: the load cases with an equilibrium


def _scene(model: Model, rows: np.ndarray, labels: Sequence[str]) -> _Scene:
    """Solve ``model`` at every row of inputs; leave out the rows without an equilibrium."""
    equilibrium = solve_equilibria(model, rows, labels=list(labels), on_failure="keep")
    kept = np.asarray(equilibrium.converged, dtype=bool)
    measured = [body for body in model.bodies if body.measured]
    n_marks = max(len(body.mark_names) for body in measured)
    points = np.full((int(kept.sum()), len(measured), n_marks, 3), np.nan)
    for p, body in enumerate(measured):
        b = equilibrium.bodies.index(body.name)
        R, t = equilibrium.R_g_b[kept, b], equilibrium.t_g_b[kept, b]
        points[:, p, : len(body.marks)] = np.einsum("lij,mj->lmi", R, body.marks) + t[:, None]
    rows = rows[kept]
    ref = _reference_index(model, rows)
    if not kept.any():
        raise InputError(f"the model {model.source} finds no equilibrium in any of the load cases given")
    at_reference = simulate(model, inputs={n: [float(rows[ref, k])] for k, n in enumerate(model.inputs)})
    return _Scene(
        rows,
        points,
        tuple(b.name for b in measured),
        tuple(b.mark_names for b in measured),
        ref,
        at_reference.truth,
        at_reference.mechanism,
        kept,
    )


class _JointInformation:
    """One ideal joint's information, per candidate load case, and the bound of any set of them.

    Built on the likelihood's own pieces (:mod:`hardpoints.likelihood`): its state at the true
    joint and poses, its per-load-case Jacobians, and its propagation of the global unknowns'
    covariance to the reported location (through the reference load case's pose). Only the sum
    over the load cases is done here.
    """

    def __init__(self, kind: str, points: np.ndarray, params, reference: int, noise_mm: float) -> None:
        from .kinematics import fit_poses, relative_motion
        from .likelihood._estimate import _default_near, _motion_of, _problem, initial_state
        from .likelihood._model import in_part_frames, jacobians, shape_basis

        motion = _motion_of(kind)
        L = len(points)
        fit = fit_poses(points[reference][None], points)
        R, t = fit.R_world_part, fit.t_world_part
        R_1_2, t_1_2 = relative_motion(R[:, 0], t[:, 0], R[:, 1], t[:, 1])
        marks = points[reference]
        used = np.broadcast_to(np.asarray(np.isfinite(marks).all(axis=-1)), (L,) + marks.shape[:2])
        active: np.ndarray = np.asarray(used.any(axis=0))
        shapes = (marks[0][active[0]], marks[1][active[1]])
        sigma = np.full((L,) + marks.shape, float(noise_mm))
        state = initial_state(motion, shapes, R[:, 0], t[:, 0], R_1_2, t_1_2, params, reference)
        problem = _problem(motion, np.zeros((L,) + marks.shape), used, sigma, np.ones(L, bool), active)
        state = in_part_frames(state)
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
        from .likelihood._estimate import _covariances
        from .likelihood._solver import NormalEquations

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


def _ideal_informations(scene: _Scene, noise_mm: float) -> dict[str, tuple[JointResult, _JointInformation]]:
    """The information of every ideal joint with a location, by name, with its true joint."""
    from .joints import Params
    from .likelihood import ML_TYPES

    out = {}
    for joint in scene.truth.joints:
        if joint.type not in ML_TYPES or joint.location is None:
            continue
        pick = [scene.parts.index(p) for p in joint.parts]
        params = Params(
            np.asarray(joint.location, dtype=float)[None],
            axis=None if joint.axis is None else np.asarray(joint.axis, dtype=float)[None],
            axis2=None
            if getattr(joint, "axis2", None) is None
            else np.asarray(joint.axis2, dtype=float)[None],
        )
        out[joint.name] = (
            joint,
            _JointInformation(joint.type, scene.points[:, pick], params, scene.reference, noise_mm),
        )
    return out


def _prediction(joint, covariance: np.ndarray, source: str) -> JointPrediction:
    if not np.isfinite(covariance).all():
        return JointPrediction(
            joint.name,
            joint.type,
            tuple(joint.parts),
            covariance,
            float("inf"),
            float("inf"),
            np.full(3, np.nan),
            source,
        )
    values, vectors = np.linalg.eigh(0.5 * (covariance + covariance.T))
    largest = max(float(values[-1]), 0.0)
    return JointPrediction(
        joint.name,
        joint.type,
        tuple(joint.parts),
        covariance,
        float(np.sqrt(CHI2_95[3] * largest)),
        float(np.sqrt(max(np.trace(covariance), 0.0))),
        vectors[:, -1],
        source,
    )


def _closed_form_predictions(scene: _Scene, members: np.ndarray, noise_mm: float) -> list[JointPrediction]:
    """The elastic joints and struts: the closed form's first-order noise covariance of the set."""
    from .measurement import Measurement
    from .pipeline import identify

    elastic = [j for j in scene.truth.joints if j.type in ("elastic", "strut")]
    if not elastic:
        return []
    order = np.r_[scene.reference, members[members != scene.reference]]
    labels = tuple(f"case{k}" for k in order)
    measurement = Measurement(
        points=scene.points[order],
        load_cases=labels,
        parts=scene.parts,
        marks=scene.marks,
        reference=labels[0],
        source="the plan (noise-free)",
    )
    mechanism = replace(
        scene.mechanism, joints=tuple(j for j in scene.mechanism.joints if j.type in ("elastic", "strut"))
    )
    result = identify(measurement, mechanism, noise_mm=noise_mm)
    out = []
    for joint in elastic:
        found = result.joint(joint.name)
        covariance = found.uncertainty.covariance_mm2 if found.uncertainty is not None else None
        out.append(
            _prediction(joint, np.full((3, 3), np.nan) if covariance is None else covariance, "closed-form")
        )
    return out


# ---------------------------------------------------------------------------------- the criterion
class _Criterion:
    """The criterion of sets of candidates, batched, with a count of the sets evaluated."""

    def __init__(self, informations: dict, kind: str, targets: Mapping[str, float]) -> None:
        self.informations = informations
        self.kind = kind
        self.targets = targets
        self.evaluations = 0

    def of_informations(self, S: Mapping[str, np.ndarray]) -> np.ndarray:
        """The criterion (B,) of B sets given each joint's reduced information (B, n_g, n_g)."""
        total = None
        for name, (_, info) in self.informations.items():
            C = info.covariances(S[name])
            values = np.full((len(C), 3), np.nan)
            finite = np.isfinite(C).all(axis=(1, 2))
            values[finite] = np.linalg.eigvalsh(0.5 * (C[finite] + np.swapaxes(C[finite], 1, 2)))
            bad = ~finite | ~(values[:, 0] > 0)
            if self.kind == "worst":
                term = np.sqrt(CHI2_95[3] * np.where(bad, 1.0, values[:, -1])) / self.targets[name]
            else:
                term = np.sum(np.log(np.where(bad[:, None], 1.0, values)), axis=1)
            term = np.where(bad, np.inf, term)
            total = (
                term if total is None else (np.maximum(total, term) if self.kind == "worst" else total + term)
            )
        assert total is not None
        self.evaluations += len(total)
        return total

    def __call__(self, members: np.ndarray) -> float:
        S = {name: info.information(members)[None] for name, (_, info) in self.informations.items()}
        return float(self.of_informations(S)[0])


def _start(rows: np.ndarray, reference: int, cases: int) -> np.ndarray:
    """A space-filling start: from the reference, each next the farthest from those chosen (inputs
    scaled to their ranges; ties to the first candidate)."""
    span = np.ptp(rows, axis=0)
    x = (rows - rows.min(axis=0)) / np.where(span > 0, span, 1.0)
    chosen = [reference]
    distance = np.linalg.norm(x - x[reference], axis=1)
    while len(chosen) < cases:
        nxt = int(np.argmax(np.where(np.isin(np.arange(len(x)), chosen), -1.0, distance)))
        chosen.append(nxt)
        distance = np.minimum(distance, np.linalg.norm(x - x[nxt], axis=1))
    return np.array(chosen)


def _exchange(
    criterion: _Criterion, members: np.ndarray, n: int, reference: int
) -> tuple[np.ndarray, float, int]:
    """Fedorov exchange: make the best swap of a chosen load case (not the reference) for a
    candidate, while one lowers the criterion by more than 1e-9 of it. Every swap of one chosen
    case is evaluated at once: its information is the set's, less that case's, plus the candidate's."""
    value = criterion(members)
    swaps = 0
    while True:
        best = (value, -1, -1)
        outside = np.setdiff1d(np.arange(n), members)
        for k in np.flatnonzero(members != reference):
            S = {}
            for name, (_, info) in criterion.informations.items():
                S[name] = info.information(members)[None] - info.S[members[k]] + info.S[outside]
            values = criterion.of_informations(S)
            c = int(np.argmin(values))
            if values[c] < best[0]:
                best = (float(values[c]), int(k), int(outside[c]))
        if best[1] < 0 or not (best[0] < value - 1e-9 * abs(value)):
            return members, value, swaps
        members = members.copy()
        members[best[1]] = best[2]
        value = best[0]
        swaps += 1


# ---------------------------------------------------------------------------------- the plan
def predict_errors(model: Model, loads: Loads, *, noise_mm: float) -> tuple[JointPrediction, ...]:
    """The predicted error of every joint of ``model`` measured in the load cases ``loads``.

    The reference load case is the one at the model's reference inputs, else the first.
    Ideal joints: the maximum likelihood's Cramer-Rao bound; elastic joints and struts: the closed
    form's first-order noise covariance (see the module docstring).
    """
    noise_mm = _check_noise(noise_mm)
    scene = _scene(model, _rows(model, loads), loads.load_cases)
    members = np.arange(len(scene.rows))
    informations = _ideal_informations(scene, noise_mm)
    ideal = [
        _prediction(joint, info.covariance(members), "cramer-rao") for joint, info in informations.values()
    ]
    return tuple(ideal + _closed_form_predictions(scene, members, noise_mm))


def plan_load_cases(
    model: Model,
    inputs: Mapping[str, Sequence[float] | np.ndarray] | None = None,
    *,
    candidates: Loads | None = None,
    cases: int = 9,
    noise_mm: float = 0.02,
    criterion: str = "worst",
    targets_mm: Mapping[str, float] | None = None,
    compare: Loads | None = None,
    probe: bool = True,
) -> Plan:
    """Choose ``cases`` load cases of ``model`` that minimise ``criterion`` (see the module docstring).

    Parameters
    ----------
    model : Model
        The corner as the simulator has it (``hardpoints.io.read_model``): its true joints and
        marks are what the plan is made for (a plan is only locally optimal).
    inputs : dict of str to sequence of float, optional
        The candidate values of each input (N, mm; :func:`parse_input_ranges`): the candidates are
        every combination (:func:`candidate_grid`). Either this or ``candidates``.
    candidates : Loads, optional
        The allowed load cases (a loads file).
    cases : int
        How many load cases to measure, the reference one included (at least 3).
    noise_mm : float, mm
        1-sigma of the mark noise (every coordinate).
    criterion : {"worst", "d-optimal"}
    targets_mm : dict of str to float, optional
        Target 95% error (mm) per ideal joint for ``"worst"``; the joints not named: 1 mm.
    compare : Loads, optional
        The protocol to compare with; default the paper's (:func:`paper_protocol`).
    probe : bool
        Also evaluate what a longitudinal or lateral force would add (:class:`ProbeAdvice`).

    Returns
    -------
    Plan

    Raises
    ------
    InputError
        Candidates both or neither given, fewer candidates than ``cases``, a target for a joint
        that is not an ideal joint of the model, a model without ideal joints.
    OptionError
        ``cases`` below 3, an unknown criterion, a noise or a target that is not positive.
    """
    if criterion not in CRITERIA:
        raise OptionError(f"criterion must be one of {', '.join(CRITERIA)}, got {criterion!r}")
    if isinstance(cases, bool) or not isinstance(cases, (int, np.integer)) or cases < 3:
        raise OptionError(
            f"cases must be a whole number of at least 3 (the reference load case included), got {cases!r}"
        )
    noise_mm = _check_noise(noise_mm)
    if (inputs is None) == (candidates is None):
        raise InputError("give the input ranges or the candidate load cases (one of the two)")
    pool = candidate_grid(model, inputs) if inputs is not None else candidates
    assert pool is not None
    rows = _rows(model, pool)
    if candidates is not None and not np.any(
        np.all(np.isclose(rows, list(model.inputs.values()), rtol=0, atol=1e-9), axis=1)
    ):
        raise InputError(
            f"{pool.source or 'the candidates'}: no load case at the model's reference inputs "
            f"({', '.join(f'{n} = {v:g}' for n, v in model.inputs.items())}), the design load every plan "
            "holds; add it"
        )
    scene = _scene(model, rows, pool.load_cases)
    notes = []
    if not scene.kept.all():
        failed = [c for c, k in zip(pool.load_cases, scene.kept) if not k]
        notes.append(
            f"{len(failed)} candidate load case(s) find no equilibrium and were left out: {', '.join(failed)}"
        )
    kept_pool = Loads(
        tuple(c for c, k in zip(pool.load_cases, scene.kept) if k),
        {n: np.asarray(v)[scene.kept] for n, v in pool.inputs.items()},
        source=pool.source,
    )
    n = len(scene.rows)
    if n < cases:
        raise InputError(
            f"{n} candidate load cases for a plan of {cases}: give more candidates or fewer cases"
        )
    informations = _ideal_informations(scene, noise_mm)
    if not informations:
        raise InputError(f"the model {model.source} has no ideal joint with a location to plan for")
    targets = _targets(targets_mm, informations)
    score = _Criterion(informations, criterion, targets)
    members, value, swaps = _exchange(score, _start(scene.rows, scene.reference, cases), n, scene.reference)
    members = np.r_[scene.reference, np.sort(members[members != scene.reference])]
    predicted = _predictions(scene, informations, members, noise_mm)
    compare = paper_protocol(model) if compare is None else compare
    compared = predict_errors(model, compare, noise_mm=noise_mm)
    compare_value = _value_of(compared, criterion, targets)
    advice = _probe_advice(model, scene, informations, members, score, noise_mm) if probe else ()
    worst = max((p for p in predicted if p.in_criterion), key=lambda p: p.error_95_mm / targets[p.name])
    if advice:
        notes.append(_weak_note(worst, advice))
    plan = Loads(
        tuple(kept_pool.load_cases[k] for k in members),
        {name: np.asarray(v)[members] for name, v in kept_pool.inputs.items()},
        source="the plan",
    )
    return Plan(
        plan,
        compare,
        criterion,
        dict(targets),
        value,
        compare_value,
        predicted,
        compared,
        noise_mm,
        kept_pool,
        swaps,
        score.evaluations,
        tuple(advice),
        tuple(notes),
    )


def _weak_note(worst: JointPrediction, advice: Sequence[ProbeAdvice]) -> str:
    """The worst joint's weak direction, and what a longitudinal or lateral force would do for it."""
    direction = ", ".join(f"{x:+.3f}" for x in worst.weak_direction)
    said = "; ".join(
        f"one load case more with {a.input} = +-{a.force_N:g} N: {a.error_95_mm:.3g} mm" for a in advice
    )
    return (
        f"joint {worst.name!r} is weakest along [{direction}] (95% error {worst.error_95_mm:.3g} mm); "
        f"the best load case more of the candidates brings it to {advice[0].grid_error_95_mm:.3g} mm; {said} "
        "(a force at the tyre's load point: x longitudinal, y lateral)"
    )


def _check_noise(noise_mm: float) -> float:
    value = float(noise_mm)
    if not np.isfinite(value) or value <= 0:
        raise OptionError(f"noise_mm must be a positive number of mm, got {noise_mm!r}")
    return value


def _targets(targets_mm: Mapping[str, float] | None, informations: dict) -> dict[str, float]:
    targets = {name: 1.0 for name in informations}
    for name, value in (targets_mm or {}).items():
        if name not in informations:
            raise InputError(
                f"target for joint {name!r}: it is not an ideal joint of the model; the ideal joints "
                f"are {', '.join(informations)}"
            )
        if not np.isfinite(value) or value <= 0:
            raise OptionError(f"the target of joint {name!r} must be a positive number of mm, got {value!r}")
        targets[name] = float(value)
    return targets


def _predictions(
    scene: _Scene, informations: dict, members: np.ndarray, noise_mm: float
) -> tuple[JointPrediction, ...]:
    ideal = [
        _prediction(joint, info.covariance(members), "cramer-rao") for joint, info in informations.values()
    ]
    return tuple(ideal + _closed_form_predictions(scene, members, noise_mm))


def _value_of(predictions: Sequence[JointPrediction], criterion: str, targets: Mapping[str, float]) -> float:
    ideal = [p for p in predictions if p.in_criterion and p.name in targets]
    if criterion == "worst":
        return max(p.error_95_mm / targets[p.name] for p in ideal)
    values = [
        np.linalg.eigvalsh(p.covariance_mm2) if np.isfinite(p.covariance_mm2).all() else [0.0] for p in ideal
    ]
    return float(sum(np.sum(np.log(v)) if min(v) > 0 else np.inf for v in values))


def _probe_advice(
    model: Model, scene: _Scene, informations: dict, members: np.ndarray, score: _Criterion, noise_mm: float
) -> list[ProbeAdvice]:
    """What one more load case with a longitudinal or lateral force at the tyre's load point would
    do for the worst joint, against the best candidate as one more load case.

    The probe model is the model with two more loads (``fx``, ``fy``: along X and Y at the point of
    the load driven by ``fz``); each probe case has the reference inputs, the force of either sign
    and each rack value of the candidates.
    """
    tyre = next((load for load in model.loads if load.input == "fz"), None)
    if tyre is None:
        return []
    worst_name = max(
        informations,
        key=lambda name: (
            score.targets[name] ** -2 * np.linalg.eigvalsh(informations[name][1].covariance(members))[-1]
        ),
    )
    others = np.setdiff1d(np.arange(len(scene.rows)), members)
    grid_best = min(
        (_error_95(informations[worst_name][1].covariance(np.r_[members, c])) for c in others),
        default=float("inf"),
    )
    extra = {"fx": np.array([1.0, 0.0, 0.0]), "fy": np.array([0.0, 1.0, 0.0])}
    probe_model = replace(
        model,
        loads=model.loads
        + tuple(
            Load(f"probe_{n}", tyre.body, tyre.point, v, n) for n, v in extra.items() if n not in model.inputs
        ),
        inputs={**model.inputs, **{n: 0.0 for n in extra if n not in model.inputs}},
    )
    names = list(probe_model.inputs)
    base = np.array(
        [
            scene.rows[members][:, list(model.inputs).index(n)]
            if n in model.inputs
            else np.zeros(len(members))
            for n in names
        ]
    ).T
    racks = np.unique(scene.rows[:, list(model.inputs).index("rack")]) if "rack" in model.inputs else [None]
    advice = []
    for name in extra:
        probes = []
        for sign in (-1.0, 1.0):
            for rack in racks:
                row = np.array([probe_model.inputs[n] for n in names])
                row[names.index(name)] = sign * PROBE_FORCE_N
                if rack is not None:
                    row[names.index("rack")] = rack
                probes.append(row)
        rows = np.vstack([base, probes])
        labels = [f"c{k}" for k in range(len(rows))]
        probe_scene = _scene(probe_model, rows, labels)
        if not probe_scene.kept[: len(members)].all():
            continue
        info = _ideal_informations(probe_scene, noise_mm)[worst_name][1]
        m = np.arange(len(members))
        best = min(
            (_error_95(info.covariance(np.r_[m, c])) for c in range(len(members), len(probe_scene.rows))),
            default=float("inf"),
        )
        advice.append(ProbeAdvice(name, PROBE_FORCE_N, worst_name, best, grid_best))
    return advice


def _error_95(covariance: np.ndarray) -> float:
    if not np.isfinite(covariance).all():
        return float("inf")
    return float(np.sqrt(CHI2_95[3] * max(np.linalg.eigvalsh(covariance)[-1], 0.0)))


# ---------------------------------------------------------------------------------- the table
def plan_table(plan: Plan, compare_label: str = "paper's 9") -> str:
    """The plan as text: its load cases, and each joint's predicted 95% error beside the protocol
    compared (mm; the elastic joints' and struts' figures are the closed form's noise alone)."""
    names = list(plan.loads.inputs)
    lines = [
        f"plan: {len(plan.loads.load_cases)} load cases (criterion {plan.criterion!r}, "
        f"noise {plan.noise_mm:g} mm)"
    ]
    lines.append("  " + "  ".join(f"{n:>9}" for n in ["load case", *names]))
    for k, case in enumerate(plan.loads.load_cases):
        lines.append("  " + "  ".join([f"{case:>9}", *(f"{plan.loads.inputs[n][k]:>9g}" for n in names)]))
    header = f"{'joint':<16} {'type':<24} {'plan 95% (mm)':>13} {compare_label + ' 95% (mm)':>20}   note"
    lines += ["", header, "-" * len(header)]
    for mine, theirs in zip(plan.predicted, plan.compared):
        note = (
            ""
            if mine.in_criterion
            else "closed form, noise only (model error not in it); not in the criterion"
        )
        lines.append(
            f"{mine.name:<16} {mine.type:<24} {mine.error_95_mm:>13.3g} {theirs.error_95_mm:>20.3g}   {note}"
        )
    lines.append(
        f"criterion: plan {plan.value:.4g}, {compare_label} {plan.compare_value:.4g} "
        f"({len(plan.candidates.load_cases)} candidates, {plan.evaluations} sets evaluated, "
        f"{plan.exchanges} exchanges)"
    )
    return "\n".join(lines)
