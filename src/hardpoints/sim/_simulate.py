"""Simulated measurements: solve a model in a grid of load cases and record its marks.

The result is what a CMM would give on the real car (a :class:`~hardpoints.measurement.Measurement`
of the marks of the measured bodies, hidden bodies left out), together with the truth that
the identification should find (a :class:`~hardpoints.result.Result` of kind ``"truth"``) and
the mechanism that tells it what to look for. Nothing here writes a file: the files of a
simulation are :mod:`hardpoints.io.simulation`'s.
"""

from __future__ import annotations

import dataclasses
import itertools
import warnings
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from .._checks import check_real, check_seed
from ..errors import InputError
from ..geometry import matrices_from_rotvecs
from ..measurement import MAX_NOISE_MM, Measurement
from ..mechanism import JointSpec, Mechanism
from ..result import JointResult, Result
from ._model import MAX_MODEL_NUMBER, Bushing, IdealJoint, Model
from ._solver import (
    MAX_LOAD_STEPS,
    Equilibrium,
    SimulationError,
    SimulationWarning,
    _load_case_names,
    _no_equilibrium,
    assemble,
    bushing_deflections,
    solve,
)

__all__ = ["Simulation", "simulate"]

#: A body that carries a load (a wheel) steered further than this (deg) is warned of.
MAX_STEER_DEG = 45.0
#: A bushing turned further than this (deg, the norm of its rotation vector) is warned of.
MAX_BUSHING_TURN_DEG = 30.0
#: Load cases named in a warning, at most (the worst ones).
MAX_LISTED = 10


@dataclass(frozen=True, eq=False)
class Simulation:
    """A solved model in several load cases, as measured.

    Attributes
    ----------
    model : Model
    load_cases : tuple of str, length L
        The load cases simulated (with ``skip_failed``: those that found an equilibrium).
    inputs : dict of str to ndarray (L,)
        Value of every input in every load case (N for a load, mm for a drive).
    reference : str
        The reference load case.
    equilibrium : Equilibrium
        Body poses in the simulation frame (before any ``body_motion``) and residuals, of the
        load cases ``load_cases``.
    measurement : Measurement
        The marks of the measured bodies (noise and body motion included).
    truth : Result
        The joints to identify (``kind="truth"``): name, type, parts, location, axis, axis2 in
        the reference load case; ``extra["model_element"]`` and ``extra["model_element_type"]``
        name the model element each comes from; per-load-case arrays NaN, no uncertainty.
        ``truth.simulation``: the model, the inputs of every load case, the bushing deflections
        per load case and the residuals.
    mechanism : Mechanism
        What ``hardpoints.identify`` needs to identify the measurement.
    """

    model: Model
    load_cases: tuple[str, ...]
    inputs: dict[str, np.ndarray]
    reference: str
    equilibrium: Equilibrium
    measurement: Measurement
    truth: Result
    mechanism: Mechanism

    @property
    def residuals(self) -> dict[str, float]:
        """Largest residual over all load cases: force N, moment N*mm, length mm, angle rad."""
        eq = self.equilibrium
        return {
            "force_N": float(eq.force_residual.max()),
            "moment_Nmm": float(eq.moment_residual.max()),
            "constraint_mm": float(eq.length_residual.max()),
            "constraint_rad": float(eq.angle_residual.max()),
        }

    def points(self, body: str, points: np.ndarray) -> np.ndarray:
        """Where design points of ``body`` are in every load case (simulation frame, no body motion).

        Parameters
        ----------
        body : str
        points : array_like, shape (K, 3) or (3,), mm

        Returns
        -------
        ndarray, shape (L, K, 3) or (L, 3), mm
        """
        b = self.equilibrium.bodies.index(body)
        x = np.asarray(points, dtype=float)
        R, t = self.equilibrium.R_g_b[:, b], self.equilibrium.t_g_b[:, b]
        return np.einsum("lij,...j->l...i", R, x) + t.reshape((len(t),) + (1,) * (x.ndim - 1) + (3,))


def _grid(model: Model, values: dict[str, Sequence[float] | None]) -> tuple[tuple[str, ...], np.ndarray]:
    """Load-case labels and the (L, n_inputs) input grid: every combination of the given values."""
    for name in values:
        if name not in model.inputs:
            raise InputError(
                f"{model.source}: the model has no input {name!r}; its inputs are {list(model.inputs)}"
            )
    axes = []
    for name, reference in model.inputs.items():
        given = values.get(name)
        axes.append([reference] if given is None else [float(v) for v in np.atleast_1d(given)])
    for name, axis in zip(model.inputs, axes):
        if not axis or not np.isfinite(axis).all():
            raise InputError(f"input {name!r}: give at least one finite value, got {axis!r}")
        if np.abs(axis).max() > MAX_MODEL_NUMBER:
            raise InputError(
                f"input {name!r}: {axis!r} is beyond {MAX_MODEL_NUMBER:.0e}; check the unit (N, mm)"
            )
    combinations = list(itertools.product(*axes))  # one empty combination without inputs
    grid = np.array(combinations, dtype=float).reshape(len(combinations), len(model.inputs))
    shown = [name for name, axis in zip(model.inputs, axes) if len(axis) > 1] or list(model.inputs)[:1]
    labels = tuple(
        "_".join(f"{name}{row[list(model.inputs).index(name)]:g}" for name in shown) or "design"
        for row in grid
    )
    if len(set(labels)) != len(labels):
        raise InputError(f"the load cases {labels} repeat; give each input value once")
    return labels, grid


def simulate(
    model: Model,
    fz: Sequence[float] | None = None,
    rack: Sequence[float] | None = None,
    *,
    inputs: dict[str, Sequence[float]] | None = None,
    reference: str | None = None,
    noise_mm: float = 0.0,
    seed: int | None = None,
    body_motion: bool = False,
    skip_failed: bool = False,
) -> Simulation:
    """Solve a model in every combination of the given inputs and measure its marks.

    Parameters
    ----------
    model : Model
        The model (``hardpoints.io.read_model("mcpherson")`` reads a built-in one or a model
        file).
    fz : sequence of float, N, optional
        Values of the input ``fz`` (vertical tyre force); its reference value if omitted.
    rack : sequence of float, mm, optional
        Values of the input ``rack`` (rack travel); its reference value if omitted.
    inputs : dict of str to sequence of float, optional
        Values of any other input of the model.
    reference : str, optional
        Label of the reference load case. By default the case where every input has its
        reference value (``[inputs]`` of the model file), else the middle case.
    noise_mm : float, mm
        Standard deviation of Gaussian noise added to every coordinate.
    seed : int, optional
        Seed of the noise and body motion.
    body_motion : bool
        Move the whole scene by a random rigid motion in every load case but the reference
        (rotation up to 5 deg, translation up to 100 mm), as when the loaded car body moves
        and the CMM is placed again.
    skip_failed : bool
        Leave the load cases that find no equilibrium out of the measurement and the truth
        (with a :class:`SimulationWarning` naming them) instead of raising. If the default
        reference case is among them, the reference is chosen again among the others.

    Returns
    -------
    Simulation

    Raises
    ------
    TypeError
        ``model`` is not a Model (a name or a path: read it with ``hardpoints.io.read_model``).
    InputError
        Unknown input or reference load case, a model without measured bodies.
    SimulationError
        A free mode, redundant joints, or no equilibrium in some load case (from the solver; the
        message names the cases and their inputs). With ``skip_failed``: no equilibrium in any
        case, or in the ``reference`` case given.

    Warns
    -----
    SimulationWarning
        One per element, naming the load cases and the values: a spring in tension (its
        compression force below 0 N), a body carrying a load steered beyond 45 degrees (its
        turn about the ground's Z axis from its design orientation), a bushing turned beyond
        30 degrees (the norm of its rotation vector); and, with ``skip_failed``, the load cases
        left out.

    Notes
    -----
    The load cases are the Cartesian product of the input values, the first input varying
    slowest; labels read ``fz4000_rack-40``.
    """
    if not isinstance(model, Model):
        raise TypeError(
            f"model must be a hardpoints.sim.Model, got {type(model).__name__}; read a built-in model "
            "or a model file with hardpoints.io.read_model(name_or_path)"
        )
    if not any(body.measured for body in model.bodies):
        raise InputError(
            f"{model.source}: no body carries marks; give the measured bodies [bodies.NAME.marks]"
        )
    values: dict[str, Sequence[float] | None] = dict(inputs or {})
    if fz is not None:
        values["fz"] = fz
    if rack is not None:
        values["rack"] = rack
    noise_mm = check_real(
        noise_mm, "noise_mm", minimum=0.0, maximum=MAX_NOISE_MM, unit="mm", error=InputError
    )
    seed = check_seed(seed, "seed", error=InputError)
    labels, grid = _grid(model, values)
    ref_index = _reference_index(model, labels, grid, reference)
    on_failure = "keep" if skip_failed else "raise"
    equilibrium = solve(model, grid, max_steps=MAX_LOAD_STEPS, labels=labels, on_failure=on_failure)
    assert equilibrium.converged is not None  # filled in when an Equilibrium is made
    if not equilibrium.converged.all():
        labels, grid, equilibrium, ref_index = _leave_out_failed(
            model, labels, grid, equilibrium, ref_index, reference is not None
        )
    for message in _implausible(model, equilibrium, labels):
        warnings.warn(message, SimulationWarning, stacklevel=2)
    rng = np.random.default_rng(seed)
    measurement = _measure(model, equilibrium, labels, labels[ref_index], noise_mm, body_motion, rng)
    truth = _truth(model, equilibrium, labels, grid, ref_index)
    mechanism = Mechanism(
        name=model.name,
        joints=tuple(JointSpec(j.name, j.type, j.parts, j.guess) for j in model.mechanism),
        suspension=model.suspension,
    )
    return Simulation(
        model=model,
        load_cases=labels,
        inputs={name: grid[:, k].copy() for k, name in enumerate(model.inputs)},
        reference=labels[ref_index],
        equilibrium=equilibrium,
        measurement=measurement,
        truth=truth,
        mechanism=mechanism,
    )


def _leave_out_failed(
    model: Model,
    labels: tuple[str, ...],
    grid: np.ndarray,
    equilibrium: Equilibrium,
    ref_index: int,
    reference_given: bool,
) -> tuple[tuple[str, ...], np.ndarray, Equilibrium, int]:
    """The load cases that found an equilibrium: labels, grid, equilibrium, reference index.

    ``ref_index`` is the reference among all the load cases, ``reference_given`` whether the
    user chose it (then it must have an equilibrium).
    """
    assert equilibrium.converged is not None  # filled in when an Equilibrium is made
    failed = np.flatnonzero(~equilibrium.converged)
    kept = np.flatnonzero(equilibrium.converged)
    if kept.size == 0:
        raise _no_equilibrium(model, grid, failed, labels, MAX_LOAD_STEPS)
    if reference_given and ref_index in failed:
        error = _no_equilibrium(model, grid, failed, labels, MAX_LOAD_STEPS)
        raise SimulationError(
            f"{error}; the reference load case {labels[ref_index]} is among them: choose another",
            failed_load_cases=failed,
        )
    names = _load_case_names(model, grid, failed, labels)
    new_labels = tuple(labels[i] for i in kept)
    new_grid = grid[kept]
    moved = ""
    if ref_index in kept:
        ref_index = int(np.flatnonzero(kept == ref_index)[0])
    else:  # the default reference failed: choose again among the others
        ref_index = _reference_index(model, new_labels, new_grid, None)
        moved = f"; the reference load case is now {new_labels[ref_index]}"
    warnings.warn(
        f"{model.source}: no static equilibrium found within {MAX_LOAD_STEPS} load steps for load "
        f"case{'s' if len(names) > 1 else ''} {', '.join(names)}: left out of the measurement and the "
        f"truth{moved}",
        SimulationWarning,
        stacklevel=3,
    )
    per_case = {
        field.name: getattr(equilibrium, field.name)[kept]
        for field in dataclasses.fields(equilibrium)
        if isinstance(getattr(equilibrium, field.name), np.ndarray)
    }
    return new_labels, new_grid, dataclasses.replace(equilibrium, **per_case), ref_index


def _listed(labels: tuple[str, ...], values: np.ndarray, flagged: np.ndarray, unit: str) -> str:
    """``case (value unit), ...`` for the flagged cases, in load-case order: the worst MAX_LISTED."""
    cases = np.flatnonzero(flagged)
    if cases.size > MAX_LISTED:
        cases = np.sort(cases[np.argsort(-np.abs(values[cases]), kind="stable")[:MAX_LISTED]])
    shown = ", ".join(f"{labels[i]} ({values[i]:.1f} {unit})" for i in cases)
    more = int(flagged.sum()) - cases.size
    plural = "s" if flagged.sum() > 1 else ""
    return f"load case{plural} {shown}" + (f" and {more} more" if more else "")


def _implausible(model: Model, equilibrium: Equilibrium, labels: tuple[str, ...]) -> list[str]:
    """Warnings for equilibria no real suspension reaches, one per element.

    A spring in tension (compression force below 0 N), a body carrying a load turned about the
    ground's Z axis by more than :data:`MAX_STEER_DEG` from its design orientation (the angle,
    seen from above, of its X axis: ``atan2(R[1, 0], R[0, 0])`` of its rotation relative to
    the ground), a bushing turned by more than :data:`MAX_BUSHING_TURN_DEG` (the norm of its
    rotation vector).

    Returns
    -------
    list of str
    """
    messages = []
    bodies = equilibrium.bodies
    R, t = equilibrium.R_g_b, equilibrium.t_g_b
    for spring in model.springs:
        ends = [bodies.index(body) for body in spring.bodies]
        seats = [R[:, b] @ point + t[:, b] for b, point in zip(ends, spring.points)]  # (L, 3) mm
        length = np.linalg.norm(seats[1] - seats[0], axis=-1)
        compression = spring.preload + spring.rate * (spring.design_length - length)  # (L,) N
        if (compression < 0).any():
            messages.append(
                f"{model.source}: spring {spring.name!r} is in tension (its compression force is below 0) "
                f"in {_listed(labels, compression, compression < 0, 'N')}: a coil spring only pushes and "
                "would leave its seat, which the simulator does not model; check its preload or free "
                "length, and the loads"
            )
    ground = bodies.index(model.ground)
    relative = np.swapaxes(R[:, ground], -1, -2)[:, None] @ R  # (L, N, 3, 3): from the ground
    steer = np.degrees(np.arctan2(relative[..., 1, 0], relative[..., 0, 0]))  # (L, N)
    for name in dict.fromkeys(load.body for load in model.loads if load.body != model.ground):
        angle = steer[:, bodies.index(name)]
        if (np.abs(angle) > MAX_STEER_DEG).any():
            carried = ", ".join(repr(load.name) for load in model.loads if load.body == name)
            messages.append(
                f"{model.source}: body {name!r} (loaded by {carried}) is steered beyond "
                f"{MAX_STEER_DEG:g} degrees about the ground's Z axis in "
                f"{_listed(labels, angle, np.abs(angle) > MAX_STEER_DEG, 'deg')}: no real suspension "
                "steers that far; check the rack travel and the loads"
            )
    if model.bushings:
        asm = assemble(model)
        c = np.einsum("lnij,nj->lni", R, asm.origin) + t
        _, phi, _ = bushing_deflections(asm, R, c)
        turn = np.degrees(np.linalg.norm(phi, axis=-1))  # (L, kb)
        for k, bushing in enumerate(model.bushings):
            if (turn[:, k] > MAX_BUSHING_TURN_DEG).any():
                messages.append(
                    f"{model.source}: bushing {bushing.name!r} is turned beyond {MAX_BUSHING_TURN_DEG:g} "
                    f"degrees in {_listed(labels, turn[:, k], turn[:, k] > MAX_BUSHING_TURN_DEG, 'deg')}: "
                    "a rubber bushing tears or slips on its sleeve long before, which the simulator does "
                    "not model (its moment stays linear); check the loads and its stiffness"
                )
    return messages


#: The axes a bushing's deflection, force and moment are given in, per law (``bushing_deflections``):
#: the outer sleeve's, or the mid-frame's.
_DEFLECTION_AXES = {
    "rotation_vector": "axial, radial 1, radial 2 (columns of R_design_bushing)",
    "intrinsic": "axial, radial 1, radial 2 (columns of R_design_bushing) of the mid-frame, intrinsic "
    "law: the outer sleeve's axes turned by half the relative rotation",
}


def _reference_index(model: Model, labels: tuple[str, ...], grid: np.ndarray, reference: str | None) -> int:
    if reference is not None:
        if reference not in labels:
            raise InputError(
                f"reference load case {reference!r} is not simulated; the load cases are {labels}"
            )
        return labels.index(reference)
    design = np.array(list(model.inputs.values()))
    match = np.flatnonzero(np.all(np.isclose(grid, design), axis=1))
    return int(match[0]) if match.size else len(labels) // 2


def _measure(
    model: Model,
    equilibrium: Equilibrium,
    labels: tuple[str, ...],
    reference: str,
    noise_mm: float,
    body_motion: bool,
    rng: np.random.Generator,
) -> Measurement:
    measured = [body for body in model.bodies if body.measured]
    n_marks = max(len(body.mark_names) for body in measured)
    points = np.full((len(labels), len(measured), n_marks, 3), np.nan)
    for p, body in enumerate(measured):
        b = equilibrium.bodies.index(body.name)
        R, t = equilibrium.R_g_b[:, b], equilibrium.t_g_b[:, b]
        points[:, p, : len(body.marks)] = np.einsum("lij,mj->lmi", R, body.marks) + t[:, None]
    if body_motion:
        angle = np.deg2rad(rng.uniform(0.0, 5.0, len(labels)))
        axis = rng.normal(size=(len(labels), 3))
        axis /= np.linalg.norm(axis, axis=1, keepdims=True)
        R_motion = matrices_from_rotvecs(angle[:, None] * axis)
        t_motion = rng.uniform(-100.0, 100.0, (len(labels), 3))
        ref = labels.index(reference)
        R_motion[ref], t_motion[ref] = np.eye(3), 0.0
        points = np.einsum("lij,lpmj->lpmi", R_motion, points) + t_motion[:, None, None]
    if noise_mm > 0:
        points = points + rng.normal(scale=noise_mm, size=points.shape)
    return Measurement(
        points=points,
        load_cases=labels,
        parts=tuple(body.name for body in measured),
        marks=tuple(body.mark_names for body in measured),
        reference=reference,
        source=f"simulation of {model.source}",
    )


def _truth(
    model: Model, equilibrium: Equilibrium, labels: tuple[str, ...], grid: np.ndarray, ref: int
) -> Result:
    """The joints the identification should find, in the reference load case, as a result."""
    bodies = equilibrium.bodies
    R, t = equilibrium.R_g_b[ref], equilibrium.t_g_b[ref]
    n = len(labels)

    def carried(body: str, point: np.ndarray) -> np.ndarray:
        b = bodies.index(body)
        return R[b] @ point + t[b]

    def turned(body: str, direction: np.ndarray) -> np.ndarray:
        return R[bodies.index(body)] @ direction

    joints = []
    for joint in model.mechanism:
        located = model.element(joint.location)
        axis = axis2 = None
        if joint.axis is not None:
            with_axis = model.element(joint.axis)
            assert isinstance(with_axis, IdealJoint) and with_axis.axis is not None
            axis = turned(with_axis.bodies[0], with_axis.axis)
        if joint.axis2 is not None:
            with_axis2 = model.element(joint.axis2)
            assert isinstance(with_axis2, IdealJoint) and with_axis2.axis2 is not None
            axis2 = turned(with_axis2.bodies[1], with_axis2.axis2)
        joints.append(
            JointResult(
                name=joint.name,
                type=joint.type,
                parts=joint.parts,
                location=carried(located.bodies[0], located.centre),
                axis=axis,
                axis2=axis2,
                residuals_mm=np.full(n, np.nan),
                trajectory_mm=np.full((n, 3), np.nan),
                estimator=None,
                extra={
                    "model_element": located.name,
                    "model_element_type": "bushing" if isinstance(located, Bushing) else located.type,
                },
            )
        )

    asm = assemble(model)
    c = np.einsum("lnij,nj->lni", equilibrium.R_g_b, asm.origin) + equilibrium.t_g_b
    u, phi, _ = bushing_deflections(asm, equilibrium.R_g_b, c)
    bushings = []
    for k, bushing in enumerate(model.bushings):
        stiffness = bushing.stiffness
        bushings.append(
            {
                "name": bushing.name,
                "bodies": list(bushing.bodies),
                "axes": _DEFLECTION_AXES[bushing.law],
                "R_design_bushing": bushing.R_design_bushing.tolist(),
                "translation_mm": u[:, k].tolist(),
                "rotation_deg": np.rad2deg(phi[:, k]).tolist(),
                "force_N": (stiffness[:3] * u[:, k]).tolist(),
                "moment_Nmm": (stiffness[3:] * phi[:, k]).tolist(),
            }
        )
    simulation = {
        "model": model.name,
        "model_source": model.source,
        "frame": "global frame of the reference load case (X forward, Y left, Z up)",
        "location_rule": "centre of the named model element carried by its first body, in the "
        "reference configuration; axis carried by the element's first body (axis2: second body)",
        "load_cases": [
            {"name": label, "inputs": {name: float(grid[l, k]) for k, name in enumerate(model.inputs)}}
            for l, label in enumerate(labels)
        ],
        "bushing_deflections": bushings,
        "residuals": {
            "force_N": equilibrium.force_residual.tolist(),
            "moment_Nmm": equilibrium.moment_residual.tolist(),
            "constraint_mm": equilibrium.length_residual.tolist(),
            "constraint_rad": equilibrium.angle_residual.tolist(),
        },
    }
    return Result(
        mechanism=model.name,
        source=f"simulation of {model.source}",
        reference_load_case=labels[ref],
        load_cases=labels,
        noise_mm=float("nan"),
        noise_source="not applicable: the truth of a simulation",
        parts=[],
        joints=joints,
        uncertainty_method="none",
        kind="truth",
        simulation=simulation,
    )
