"""Plan the measurement: which load cases to measure so that every joint comes out best.

A test crew can measure only so many load cases. Given a model of the corner (the simulator's,
:mod:`hardpoints.sim`), the ranges of its inputs (or a list of allowed load cases), the mark noise
and the number of load cases, :func:`plan_load_cases` chooses the set that minimises a documented
criterion of the joints' predicted errors, and says how well the plan and a reference protocol
(the paper's 9 cases, or one the user gives) determine each joint. See ``docs/plan.md``.

The prediction (ideal joints)
-----------------------------
For each ideal joint, the predicted covariance of its location is the Cramer-Rao bound of the
maximum likelihood as ``identify`` solves it, at the model's true joints and poses: the ideal
joints connected by their parts are solved together (:func:`hardpoints.likelihood.fit_mechanism`),
so their bound is the tree's (:class:`hardpoints.likelihood.MechanismInformation`); a joint that
shares no part with another, or one of a loop of ideal joints (which ``identify`` fits pairwise),
has its pairwise bound (the same of its two parts alone: that of
:func:`~hardpoints.likelihood.cramer_rao_bound`). Either way the information about the global
unknowns (the parts' shapes, the joints' frames) is a sum over the load cases of each case's
information with its own unknowns (poses, joint coordinates) eliminated (a Schur complement, per
candidate)::

    S(set) = sum_{l in set} S_l,   S_l = B_l^T B_l - B_l^T A_l (A_l^T A_l)^-1 A_l^T B_l

(``A_l``, ``B_l``: the weighted Jacobians of case ``l``'s marks with respect to its own and to the
global unknowns). ``S_l`` is computed once per candidate; a set's bound is then one small solve
(the reported location also depends on the reference load case's own unknowns, which every set
holds). Tests check that this is the covariance ``fit_mechanism`` reports on the noise-free marks
of the set (its information uncorrected for the noise's excess) and the together bound of
``validation/joints_together.py`` computed from the set at once. Where the noise of a draw leaves
a joint not determined together but determined pairwise, ``identify`` keeps its pairwise fit: a
draw's verdict, which the plan does not predict (it predicts the together bound).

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

The plan for the fit (``plan_for="fit"``)
-----------------------------------------
The stiffnesses that :func:`hardpoints.fit.fit` frees (the model's ``[fit] free`` list), and the
hardpoints it frees beside them. Each candidate's information about the fit's free parameters and
the marks, its own scene motion eliminated, comes from the fit's own Jacobian at the model's values
(:func:`hardpoints.fit.load_case_information`); a set's information is the sum, the marks (shared
by every load case, their gauge fixed by the chassis marks as the fit fixes it) are eliminated from
the sum, and the inverse is the fit's first-order marginal covariance of the set. A test checks that
it equals the covariance :func:`hardpoints.fit.fit` reports on the noise-free simulated set.

- ``"worst"``: the largest relative 1-sigma (sigma / value, as the fit reports it) over the free
  stiffnesses and rates (fitted by their logarithm).
- ``"d-optimal"``: log det of the stiffnesses' marginal covariance in their logarithms (D_s-optimality
  on the stiffnesses).

The hardpoints (and any free force or preload) are printed, not in the criterion. For the worst
stiffness, and for every stiffness the plan does not determine (above 50%, the fit's limit), the
fit's own candidate load cases (each input beyond the candidates' range, a longitudinal and a
lateral force at each input's load, a camber couple: ``docs/fit.md``) are each added to the plan,
and the best are reported: which input would pin it.
"""

from __future__ import annotations

import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace

import numpy as np

from ._stats import CHI2_95
from .errors import InputError, OptionError
from .fit import FitInformation, Loads, Marginal, load_case_information
from .joints import JOINT_TYPES, Params
from .likelihood import ML_TYPES, IdealJoint, MechanismInformation
from .mechanism import Mechanism
from .result import JointResult, Result
from .sim import Load, Model, simulate
from .sim import solve as solve_equilibria

__all__ = [
    "CRITERIA",
    "PAPER_FZ_N",
    "PAPER_RACK_MM",
    "PLAN_FOR",
    "JointPrediction",
    "ParameterPrediction",
    "Plan",
    "ProbeAdvice",
    "RemedyAdvice",
    "candidate_grid",
    "paper_protocol",
    "parse_input_ranges",
    "plan_load_cases",
    "plan_table",
    "predict_errors",
    "predict_parameters",
]

#: The criteria :func:`plan_load_cases` minimises (see the module docstring).
CRITERIA = ("worst", "d-optimal")

#: What a plan is made for: the ideal joints' locations (the maximum likelihood), or the free
#: parameters of the elastokinematic fit (its stiffnesses).
PLAN_FOR = ("joints", "fit")

#: The fit's candidate load cases reported per stiffness, best first.
REMEDIES_SHOWN = 3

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
    bound : {"together", "pairwise", ""}
        For an ideal joint, which bound: ``"together"`` (the ideal joints connected by their parts
        solved together, as ``identify`` solves them: the tree's bound) or ``"pairwise"`` (a joint
        that shares no part with another ideal joint, or one in a loop of ideal joints, which
        ``identify`` fits pairwise); empty for the closed form.
    why : str or None
        Why a joint that shares a part with other ideal joints is bound pairwise (a loop).
    """

    name: str
    type: str
    parts: tuple[str, str]
    covariance_mm2: np.ndarray
    error_95_mm: float
    sigma_mm: float
    weak_direction: np.ndarray
    source: str
    bound: str = ""
    why: str | None = None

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
class ParameterPrediction:
    """The predicted error of one of the fit's free parameters for one set of load cases.

    Attributes
    ----------
    name : str
        ``bushing_A.radial``; a hardpoint (or a force) by its name, its 3 coordinates together.
    unit : str
        ``N/mm``, ``N*mm/rad``, ``mm``, ``N``.
    kind : {"stiffness", "hardpoint", "other"}
        A stiffness or a rate (fitted by its logarithm, in the criterion), a hardpoint, or a free
        force, preload or length.
    value : ndarray, shape (k,)
        The model's value (k = 3 for a hardpoint or a force, else 1), in ``unit``.
    covariance : ndarray, shape (k, k)
        The fit's first-order marginal covariance, ``unit`` squared (inf where the set does not see
        it at all).
    sigma : float
        ``sqrt(trace covariance)``, in ``unit``.
    relative_sigma : float
        ``sigma / value`` for a stiffness, as the fit reports it; NaN otherwise.
    determined : bool
        As the fit judges it: a 1-sigma of at most 50 mm, or 50% (every coordinate).
    """

    name: str
    unit: str
    kind: str
    value: np.ndarray
    covariance: np.ndarray
    sigma: float
    relative_sigma: float
    determined: bool

    @property
    def in_criterion(self) -> bool:
        return self.kind == "stiffness"


@dataclass(frozen=True, eq=False)
class RemedyAdvice:
    """One load case more, one of the fit's candidates, for a stiffness the plan pins badly.

    Attributes
    ----------
    load_case : str
        The candidate, in the fit's words (``"a longitudinal (X) force of 3500 N at contact_patch
        on spindle"``).
    parameter : str
        The stiffness.
    relative_sigma : float
        Its relative 1-sigma with the plan and this load case.
    grid_relative_sigma : float
        The same with the best candidate of the grid as the load case more instead.
    """

    load_case: str
    parameter: str
    relative_sigma: float
    grid_relative_sigma: float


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
        What the plan could not do, in words (candidates without equilibrium, a joint or a
        stiffness the inputs cannot pin).
    plan_for : {"joints", "fit"}
        What the plan is made for. For ``"fit"``, ``predicted``, ``compared``, ``targets_mm`` and
        ``advice`` are empty and ``parameters``, ``compared_parameters`` and ``remedies`` hold it.
    parameters, compared_parameters : tuple of ParameterPrediction
        The fit's free parameters for the plan and for the compared protocol, the stiffnesses first.
    remedies : tuple of RemedyAdvice
        For the worst stiffness and every one the plan does not determine, the fit's candidate
        load cases that would pin it best, best first.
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
    plan_for: str = "joints"
    parameters: tuple[ParameterPrediction, ...] = ()
    compared_parameters: tuple[ParameterPrediction, ...] = ()
    remedies: tuple[RemedyAdvice, ...] = ()

    def parameter(self, name: str) -> ParameterPrediction:
        """The plan's prediction for the fit's parameter ``name``."""
        return next(p for p in self.parameters if p.name == name)

    def compared_parameter(self, name: str) -> ParameterPrediction:
        """The compared protocol's prediction for the fit's parameter ``name``."""
        return next(p for p in self.compared_parameters if p.name == name)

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


@dataclass(frozen=True, eq=False)
class _Bound:
    """The bound of ideal joints computed at once: a tree of them solved together, or one pairwise.

    ``joints``: the true joints with a location, in the order of the information's covariances;
    ``info``: the tree's :class:`~hardpoints.likelihood.MechanismInformation` (for one joint, its
    two parts: the pairwise bound, :func:`~hardpoints.likelihood.cramer_rao_bound`'s); ``why``: why
    a joint of a group of several is bound pairwise (a loop), None otherwise.
    """

    joints: tuple[JointResult, ...]
    info: MechanismInformation
    together: bool
    why: str | None = None

    @property
    def S(self) -> np.ndarray:
        """Each candidate's reduced information (n, n_g, n_g)."""
        return self.info.S

    def information(self, members: np.ndarray) -> np.ndarray:
        """The reduced information (n_g, n_g) of the load cases ``members``."""
        return self.info.information(members)

    def covariances(self, S: np.ndarray) -> np.ndarray:
        """Each joint's location bound (B, J, 3, 3) mm^2 for reduced informations ``S`` (B, n_g, n_g)."""
        return self.info.covariances(S)

    def covariance(self, name: str, members: np.ndarray) -> np.ndarray:
        """Joint ``name``'s (3, 3) mm^2 bound for the load cases ``members``."""
        k = [j.name for j in self.joints].index(name)
        return self.covariances(self.information(members)[None])[0, k]

    @property
    def kind(self) -> str:
        """``"together"`` or ``"pairwise"`` (:attr:`JointPrediction.bound`)."""
        return "together" if self.together else "pairwise"


def _true_params(joint: JointResult) -> Params:
    """The true joint as a batch of one (a prismatic joint has no location)."""

    def one(vector) -> np.ndarray | None:
        return None if vector is None else np.asarray(vector, dtype=float)[None]

    return Params(one(joint.location), axis=one(joint.axis), axis2=one(getattr(joint, "axis2", None)))


def _ideal_bounds(scene: _Scene, noise_mm: float) -> dict[str, tuple[tuple[JointResult, ...], _Bound]]:
    """The bound of every ideal joint with a location, as ``identify`` estimates it: the ideal
    joints connected by their parts solved together (``fit_mechanism``: the together bound of the
    tree, :class:`~hardpoints.likelihood.MechanismInformation`), a joint alone or in a loop of ideal
    joints pairwise (the same of its two parts alone). By group: its name (its joints' names) ->
    (its joints, its bound); every group in the exchange's form."""
    ideal = [j for j in scene.truth.joints if j.type in ML_TYPES]
    out: dict[str, tuple[tuple[JointResult, ...], _Bound]] = {}
    for group in _connected(ideal):
        located = tuple(j for j in group if j.location is not None)
        if not located:
            continue
        parts = {p for j in group for p in j.parts}
        if len(group) == len(parts) - 1:
            bound = _Bound(located, _information(scene, group, noise_mm), together=len(group) > 1)
            out[" + ".join(j.name for j in located)] = (located, bound)
            continue
        why = (
            f"the ideal joints {', '.join(j.name for j in group)} form a loop: identify solves them "
            "pairwise, and so does the plan's bound"
        )
        for j in located:
            out[j.name] = ((j,), _Bound((j,), _information(scene, [j], noise_mm), together=False, why=why))
    return out


def _information(scene: _Scene, joints: Sequence[JointResult], noise_mm: float) -> MechanismInformation:
    """The information of the tree of ``joints`` (true joints), on the parts they join."""
    parts = sorted({scene.parts.index(p) for j in joints for p in j.parts})
    return MechanismInformation(
        scene.points[:, parts],
        [scene.parts[p] for p in parts],
        [IdealJoint(j.name, j.type, (j.parts[0], j.parts[1])) for j in joints],
        {j.name: _true_params(j) for j in joints},
        scene.reference,
        noise_mm,
    )


def _connected(joints: Sequence[JointResult]) -> list[list[JointResult]]:
    """The joints grouped by the parts they connect (as ``identify`` groups them), in their order."""
    groups: list[tuple[set[str], list[JointResult]]] = []
    for joint in joints:
        touching = [g for g in groups if g[0] & set(joint.parts)]
        parts, members = set(joint.parts), [joint]
        for g in touching:
            parts |= g[0]
            members = g[1] + members
            groups.remove(g)
        groups.append((parts, members))
    order = {j.name: k for k, j in enumerate(joints)}
    merged = [sorted(members, key=lambda j: order[j.name]) for _, members in groups]
    return sorted(merged, key=lambda members: order[members[0].name])


def _bound_of(bounds: Mapping[str, tuple[tuple[JointResult, ...], _Bound]], name: str) -> _Bound:
    """The bound that holds joint ``name``."""
    return next(bound for joints, bound in bounds.values() if name in [j.name for j in joints])


def _prediction(
    joint, covariance: np.ndarray, source: str, bound: str = "", why: str | None = None
) -> JointPrediction:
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
            bound,
            why,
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
        bound,
        why,
    )


def _closed_form_predictions(scene: _Scene, members: np.ndarray, noise_mm: float) -> list[JointPrediction]:
    """The elastic joints and struts: the closed form's first-order noise covariance of the set."""
    from .measurement import Measurement
    from .pipeline import identify

    elastic = [j for j in scene.truth.joints if JOINT_TYPES[j.type].elastic]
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
        scene.mechanism, joints=tuple(j for j in scene.mechanism.joints if JOINT_TYPES[j.type].elastic)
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
        """The criterion (B,) of B sets given each group's reduced information (B, n_g, n_g)."""
        total = None
        for key, (joints, bound) in self.informations.items():
            C_all = bound.covariances(S[key])
            for k, joint in enumerate(joints):
                term = self._term(C_all[:, k], joint.name)
                total = (
                    term
                    if total is None
                    else (np.maximum(total, term) if self.kind == "worst" else total + term)
                )
        assert total is not None
        self.evaluations += len(total)
        return total

    def _term(self, C: np.ndarray, name: str) -> np.ndarray:
        """One joint's term (B,) from its location covariances (B, 3, 3); inf where not determined."""
        values = np.full((len(C), 3), np.nan)
        finite = np.isfinite(C).all(axis=(1, 2))
        values[finite] = np.linalg.eigvalsh(0.5 * (C[finite] + np.swapaxes(C[finite], 1, 2)))
        bad = ~finite | ~(values[:, 0] > 0)
        if self.kind == "worst":
            term = np.sqrt(CHI2_95[3] * np.where(bad, 1.0, values[:, -1])) / self.targets[name]
        else:
            term = np.sum(np.log(np.where(bad[:, None], 1.0, values)), axis=1)
        return np.where(bad, np.inf, term)

    def __call__(self, members: np.ndarray) -> float:
        S = {name: info.information(members)[None] for name, (_, info) in self.informations.items()}
        return float(self.of_informations(S)[0])


class _FitCriterion:
    """The criterion of sets of candidates for the fit's stiffnesses, batched (module docstring)."""

    def __init__(self, information: FitInformation, kind: str, noise_mm: float) -> None:
        self.informations = {"fit": (None, information)}
        self.information = information
        self.kind = kind
        self.noise_mm = noise_mm
        self.stiffness = information.parameters.log
        self.evaluations = 0

    def of_marginal(self, marginal: Marginal) -> np.ndarray:
        """The criterion (B,) of B sets' marginal covariances (inf where a stiffness is not seen)."""
        sigma = marginal.sigma[..., self.stiffness]
        if self.kind == "worst":
            return np.max(sigma, axis=-1)
        block = marginal.covariance[..., self.stiffness, :][..., self.stiffness]
        sign, logdet = np.linalg.slogdet(block)
        return np.where(np.isfinite(sigma).all(axis=-1) & (sign > 0), logdet, np.inf)

    def of_informations(self, S: Mapping[str, np.ndarray]) -> np.ndarray:
        """The criterion (B,) of B sets given their informations ``S["fit"]`` (B, P + q, P + q)."""
        values = self.of_marginal(self.information.marginal(S["fit"], self.noise_mm))
        self.evaluations += len(values)
        return values

    def __call__(self, members: np.ndarray) -> float:
        return float(self.of_informations({"fit": self.information.information(members)[None]})[0])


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
    criterion: _Criterion | _FitCriterion, members: np.ndarray, n: int, reference: int
) -> tuple[np.ndarray, float, int]:
    """Fedorov exchange: make the best swap of a chosen load case (not the reference) for a
    candidate, while one lowers the criterion by more than 1e-9 of it. Every swap of one chosen
    case is evaluated at once: its information is the set's, less that case's, plus the candidate's.

    ``criterion.informations`` maps a name to ``(anything, information)``, each information with
    ``S`` (n, k, k) per candidate and ``information(members)``; ``criterion.of_informations`` takes
    the name -> (B, k, k) informations of B sets. A start the criterion calls infinite (a set that
    does not determine everything) is left for any finite one."""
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
        if best[1] < 0 or not (best[0] < (value - 1e-9 * abs(value) if np.isfinite(value) else np.inf)):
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
    return _predictions(scene, _ideal_bounds(scene, noise_mm), members, noise_mm)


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
    plan_for: str = "joints",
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
        Also evaluate what a longitudinal or lateral force would add (:class:`ProbeAdvice`; for
        ``plan_for="fit"``, the fit's candidate load cases, :class:`RemedyAdvice`).
    plan_for : {"joints", "fit"}
        ``"joints"``: the ideal joints' locations; ``"fit"``: the stiffnesses the model's ``[fit]``
        table frees (see the module docstring; ``targets_mm`` is for joints only).

    Returns
    -------
    Plan

    Raises
    ------
    InputError
        Candidates both or neither given, fewer candidates than ``cases``, a target for a joint
        that is not an ideal joint of the model, a model without ideal joints; for ``"fit"``, a
        model without a ``[fit]`` table or that frees no stiffness.
    OptionError
        ``cases`` below 3, an unknown criterion or ``plan_for``, a noise or a target that is not
        positive, a target with ``plan_for="fit"``.
    """
    if criterion not in CRITERIA:
        raise OptionError(f"criterion must be one of {', '.join(CRITERIA)}, got {criterion!r}")
    if plan_for not in PLAN_FOR:
        raise OptionError(
            f"plan_for (--for) must be one of {', '.join(PLAN_FOR)} (the ideal joints, or the stiffnesses "
            f"hardpoints fit frees), got {plan_for!r}"
        )
    if plan_for == "fit" and targets_mm:
        raise OptionError(
            "targets are 95% errors of ideal joints (mm): the plan for the fit weighs every stiffness "
            "alike; leave out the targets"
        )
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
    if plan_for == "fit":
        return _fit_plan(model, pool, rows, cases, noise_mm, criterion, compare, probe)
    scene = _scene(model, rows, pool.load_cases)
    kept_pool, notes = _kept(pool, scene.kept, cases)
    n = len(scene.rows)
    informations = _ideal_bounds(scene, noise_mm)
    if not informations:
        raise InputError(f"the model {model.source} has no ideal joint with a location to plan for")
    targets = _targets(targets_mm, informations)
    score = _Criterion(informations, criterion, targets)
    members, value, swaps = _exchange(score, _start(scene.rows, scene.reference, cases), n, scene.reference)
    members = np.r_[scene.reference, np.sort(members[members != scene.reference])]
    predicted = _predictions(scene, informations, members, noise_mm)
    notes += list(dict.fromkeys(p.why for p in predicted if p.why))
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


def _kept(pool: Loads, kept: np.ndarray, cases: int) -> tuple[Loads, list[str]]:
    """The candidates with an equilibrium, and a note naming those without one.

    Raises
    ------
    InputError
        Fewer of them than ``cases``.
    """
    notes = []
    if not kept.all():
        failed = [c for c, k in zip(pool.load_cases, kept) if not k]
        notes.append(
            f"{len(failed)} candidate load case(s) find no equilibrium and were left out: {', '.join(failed)}"
        )
    n = int(kept.sum())
    if n < cases:
        raise InputError(
            f"{n} candidate load cases for a plan of {cases}: give more candidates or fewer cases"
        )
    kept_pool = Loads(
        tuple(c for c, k in zip(pool.load_cases, kept) if k),
        {name: np.asarray(v)[kept] for name, v in pool.inputs.items()},
        source=pool.source,
    )
    return kept_pool, notes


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
    targets = {joint.name: 1.0 for joints, _ in informations.values() for joint in joints}
    for name, value in (targets_mm or {}).items():
        if name not in targets:
            raise InputError(
                f"target for joint {name!r}: it is not an ideal joint of the model; the ideal joints "
                f"are {', '.join(targets)}"
            )
        if not np.isfinite(value) or value <= 0:
            raise OptionError(f"the target of joint {name!r} must be a positive number of mm, got {value!r}")
        targets[name] = float(value)
    return targets


def _predictions(
    scene: _Scene, informations: dict, members: np.ndarray, noise_mm: float
) -> tuple[JointPrediction, ...]:
    ideal = []
    for joints, bound in informations.values():
        C = bound.covariances(bound.information(members)[None])[0]
        ideal += [
            _prediction(joint, C[k], "cramer-rao", bound.kind, bound.why) for k, joint in enumerate(joints)
        ]
    order = [j.name for j in scene.truth.joints]
    ideal.sort(key=lambda p: order.index(p.name))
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
        score.targets,
        key=lambda name: (
            score.targets[name] ** -2
            * np.linalg.eigvalsh(_bound_of(informations, name).covariance(name, members))[-1]
        ),
    )
    worst = _bound_of(informations, worst_name)
    others = np.setdiff1d(np.arange(len(scene.rows)), members)
    grid_best = min(
        (_error_95(worst.covariance(worst_name, np.r_[members, c])) for c in others),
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
        probe_bound = _bound_of(_ideal_bounds(probe_scene, noise_mm), worst_name)
        m = np.arange(len(members))
        best = min(
            (
                _error_95(probe_bound.covariance(worst_name, np.r_[m, c]))
                for c in range(len(members), len(probe_scene.rows))
            ),
            default=float("inf"),
        )
        advice.append(ProbeAdvice(name, PROBE_FORCE_N, worst_name, best, grid_best))
    return advice


def _error_95(covariance: np.ndarray) -> float:
    if not np.isfinite(covariance).all():
        return float("inf")
    return float(np.sqrt(CHI2_95[3] * max(np.linalg.eigvalsh(covariance)[-1], 0.0)))


# ---------------------------------------------------------------------------------- the plan for the fit
def predict_parameters(model: Model, loads: Loads, *, noise_mm: float) -> tuple[ParameterPrediction, ...]:
    """The fit's first-order error of every free parameter of ``model`` measured in ``loads``.

    At the model's values, every mark of its measured bodies measured in every load case
    (:func:`hardpoints.fit.load_case_information`, the information summed over the load cases).

    Raises
    ------
    InputError
        A model without a ``[fit]`` table, loads with a column that is not an input of the model,
        or without an equilibrium in any load case.
    """
    noise_mm = _check_noise(noise_mm)
    information = load_case_information(model, _rows(model, loads))
    members = np.arange(len(information.inputs))
    return _parameter_predictions(
        information, information.marginal(information.information(members), noise_mm)
    )


def _parameter_predictions(
    information: FitInformation, marginal: Marginal
) -> tuple[ParameterPrediction, ...]:
    """Per ``[fit] free`` entry (a hardpoint's 3 coordinates together), the stiffnesses first."""
    params = information.parameters
    values = params.values()
    dvalue = np.where(params.log, values, 1.0)  # d value / d internal coordinate
    covariance = dvalue[:, None] * marginal.covariance * dvalue[None, :]
    sigma = marginal.sigma * dvalue
    out = []
    for entry in dict.fromkeys(p.entry for p in params.items):
        index = np.array([k for k, p in enumerate(params.items) if p.entry == entry])
        first = params.items[index[0]]
        kind = "stiffness" if first.log else "hardpoint" if first.section == "hardpoints" else "other"
        block = covariance[np.ix_(index, index)].copy()
        seen = np.isfinite(sigma[index])
        block[~seen, :] = block[:, ~seen] = np.inf
        total = float(np.sqrt(np.sum(sigma[index] ** 2))) if seen.all() else float("inf")
        out.append(
            ParameterPrediction(
                entry,
                first.unit,
                kind,
                values[index],
                block,
                total,
                float(marginal.sigma[index[0]]) if kind == "stiffness" else float("nan"),
                bool(marginal.determined[index].all()),
            )
        )
    return tuple(sorted(out, key=lambda p: p.kind != "stiffness"))


def _fit_plan(
    model: Model,
    pool: Loads,
    rows: np.ndarray,
    cases: int,
    noise_mm: float,
    criterion: str,
    compare: Loads | None,
    remedies: bool,
) -> Plan:
    """:func:`plan_load_cases` for the fit's stiffnesses (see the module docstring)."""
    information = load_case_information(
        model, rows, remedies=remedies, reference=_reference_index(model, rows)
    )
    kept_pool, notes = _kept(pool, information.solved, cases)
    if not information.parameters.log.any():
        raise InputError(
            f"the model {model.source} frees no stiffness or rate in its [fit] table: add one (e.g. "
            '"bushing_B.radial") or plan for the joints'
        )
    kept_rows = information.inputs
    reference = _reference_index(model, kept_rows)
    score = _FitCriterion(information, criterion, noise_mm)
    members, value, swaps = _exchange(score, _start(kept_rows, reference, cases), len(kept_rows), reference)
    members = np.r_[reference, np.sort(members[members != reference])]
    marginal = information.marginal(information.information(members), noise_mm)
    predicted = _parameter_predictions(information, marginal)
    compare = paper_protocol(model) if compare is None else compare
    compared_information = load_case_information(model, _rows(model, compare))
    compared_marginal = compared_information.marginal(
        compared_information.information(np.arange(len(compared_information.inputs))), noise_mm
    )
    advice = _remedies(information, members, marginal, noise_mm) if remedies else []
    notes += _remedy_notes(predicted, advice)
    plan = Loads(
        tuple(kept_pool.load_cases[k] for k in members),
        {name: np.asarray(v)[members] for name, v in kept_pool.inputs.items()},
        source="the plan",
    )
    return Plan(
        plan,
        compare,
        criterion,
        {},
        value,
        float(score.of_marginal(compared_marginal)),
        (),
        (),
        noise_mm,
        kept_pool,
        swaps,
        score.evaluations,
        (),
        tuple(notes),
        plan_for="fit",
        parameters=predicted,
        compared_parameters=_parameter_predictions(compared_information, compared_marginal),
        remedies=tuple(advice),
    )


def _remedies(
    information: FitInformation, members: np.ndarray, marginal: Marginal, noise_mm: float
) -> list[RemedyAdvice]:
    """For the worst stiffness and each one not determined: the fit's candidate load cases that would
    pin it best, each added to the plan, beside the best candidate of the grid added instead."""
    params = information.parameters
    stiffness = np.flatnonzero(params.log)
    if not len(information.remedy_labels) or not stiffness.size:
        return []
    worst = int(stiffness[np.argmax(marginal.sigma[stiffness])])
    wanted = [worst] + [int(k) for k in stiffness if not marginal.determined[k] and k != worst]
    S = information.information(members)
    with_remedy = information.marginal(S[None] + information.remedy_S, noise_mm).sigma
    others = np.setdiff1d(np.arange(len(information.inputs)), members)
    with_grid = information.marginal(S[None] + information.S[others], noise_mm).sigma if others.size else None
    advice = []
    for k in wanted:
        grid = float(with_grid[:, k].min()) if with_grid is not None else float("inf")
        for c in np.argsort(with_remedy[:, k], kind="stable")[:REMEDIES_SHOWN]:
            advice.append(
                RemedyAdvice(
                    information.remedy_labels[c], params.items[k].name, float(with_remedy[c, k]), grid
                )
            )
    return advice


def _remedy_notes(predicted: Sequence[ParameterPrediction], advice: Sequence[RemedyAdvice]) -> list[str]:
    """In words: how well the plan pins its worst stiffness and each one it does not determine, and
    which load case more would pin it (the fit's candidates)."""
    stiffnesses = [p for p in predicted if p.in_criterion]
    if not stiffnesses:
        return []
    worst = max(stiffnesses, key=lambda p: p.relative_sigma)
    notes = []
    for p in [worst] + [p for p in stiffnesses if not p.determined and p is not worst]:
        mine = [a for a in advice if a.parameter == p.name]
        state = (
            "is not determined by the plan"
            if not p.determined
            else "is the stiffness the plan determines least well"
        )
        text = f"{p.name!r} {state} (1-sigma {_percent(p.relative_sigma)} of its value"
        text += ", above the fit's 50%)" if not p.determined else ")"
        if mine:
            text += (
                f"; the best candidate load case more brings it to {_percent(mine[0].grid_relative_sigma)}"
            )
            said = "; ".join(f"{a.load_case}: {_percent(a.relative_sigma)}" for a in mine)
            text += f"; one load case more with {said} (the fit's candidate load cases, docs/fit.md)"
        notes.append(text)
    return notes


def _percent(fraction: float) -> str:
    return f"{100 * fraction:.3g}%" if np.isfinite(fraction) else "not seen"


# ---------------------------------------------------------------------------------- the table
def plan_table(plan: Plan, compare_label: str = "paper's 9") -> str:
    """The plan as text: its load cases, and each joint's predicted 95% error beside the protocol
    compared (mm; the elastic joints' and struts' figures are the closed form's noise alone); for a
    plan for the fit, each free parameter's predicted 1-sigma (relative for a stiffness)."""
    lines = _load_case_lines(plan)
    if plan.plan_for == "fit":
        return "\n".join(lines + _fit_lines(plan, compare_label))
    header = f"{'joint':<16} {'type':<24} {'plan 95% (mm)':>13} {compare_label + ' 95% (mm)':>20}   note"
    lines += ["", header, "-" * len(header)]
    for mine, theirs in zip(plan.predicted, plan.compared):
        note = (
            f"{mine.bound} bound"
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


def _load_case_lines(plan: Plan) -> list[str]:
    names = list(plan.loads.inputs)
    made_for = " for the fit's free parameters" if plan.plan_for == "fit" else ""
    lines = [
        f"plan: {len(plan.loads.load_cases)} load cases{made_for} (criterion {plan.criterion!r}, "
        f"noise {plan.noise_mm:g} mm)"
    ]
    lines.append("  " + "  ".join(f"{n:>9}" for n in ["load case", *names]))
    for k, case in enumerate(plan.loads.load_cases):
        lines.append("  " + "  ".join([f"{case:>9}", *(f"{plan.loads.inputs[n][k]:>9g}" for n in names)]))
    return lines


def _fit_lines(plan: Plan, compare_label: str) -> list[str]:
    """Each free parameter: its value and 1-sigma for the plan and the protocol compared."""
    theirs_label = compare_label + " 1-sigma"
    header = f"{'parameter':<18} {'value':>12} {'unit':<9} {'plan 1-sigma':>13} {theirs_label:>18}   note"
    lines = ["", header, "-" * len(header)]
    for mine, theirs in zip(plan.parameters, plan.compared_parameters):
        if mine.kind == "stiffness":
            value = f"{mine.value[0]:>12g}"
            figures = f"{_percent(mine.relative_sigma):>13} {_percent(theirs.relative_sigma):>18}"
            note = "relative; in the criterion"
        else:
            value = f"{'-':>12}" if len(mine.value) > 1 else f"{mine.value[0]:>12g}"
            figures = f"{_figure(mine.sigma, mine.unit):>13} {_figure(theirs.sigma, theirs.unit):>18}"
            note = "the 3 coordinates' root-sum-square" if len(mine.value) > 1 else ""
            note = note + ("; " if note else "") + "not in the criterion"
        if not mine.determined:
            note += "; not determined by the plan"
        lines.append(f"{mine.name:<18} {value} {mine.unit:<9} {figures}   {note}")
    what = "the worst stiffness's relative 1-sigma" if plan.criterion == "worst" else "log det"
    shown = (
        (_percent(plan.value), _percent(plan.compare_value))
        if plan.criterion == "worst"
        else (
            f"{plan.value:.4g}",
            f"{plan.compare_value:.4g}",
        )
    )
    lines.append(
        f"criterion ({what}): plan {shown[0]}, {compare_label} {shown[1]} "
        f"({len(plan.candidates.load_cases)} candidates, {plan.evaluations} sets evaluated, "
        f"{plan.exchanges} exchanges)"
    )
    return lines


def _figure(sigma: float, unit: str) -> str:
    return f"{sigma:.3g} {unit}" if np.isfinite(sigma) else "not seen"
