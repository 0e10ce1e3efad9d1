"""The model's equilibria and their derivatives with respect to the free parameters.

The equilibrium of load case ``l`` is the root of the simulator's residual
(:mod:`hardpoints.sim._solver`)::

    F(q, lam; p) = Q(q; p) + J(q; p)^T lam = 0       (6 per moving body, N and N*mm)
    g(q; p) = s                                       (one per constraint row)

with ``q`` the poses of the moving bodies. Differentiating at the root (implicit function
theorem)::

    [K  J^T] [dq/dp  ]     [dF/dp]
    [J   0 ] [dlam/dp] = - [dg/dp]

``K = dF/dq`` and ``J = dg/dq`` come from the solver's own helpers (``_stiffness``'s closed form,
the constraint Jacobian of ``_residual``); ``dF/dp`` and ``dg/dp`` are central differences of the
solver's residual at a fixed state (``q`` and ``lam`` held, only the model changes), which is
cheap and exact to truncation (the residual is linear in a stiffness, a preload or a force, and
smooth in a coordinate). No derivative goes through Newton's iterations.

The state has one meaning for every parameter value: a body pose is ``x = R (x0 - o) + c`` with
``o`` the body's reference point, and the solver's :func:`~hardpoints.sim._solver.assemble`
takes ``o`` as the mean of the body's hardpoints and marks, which move with the parameters.
:func:`rebase` holds ``o`` (and the body sizes) at the start model's values, so a change of a
parameter never silently changes what ``(R, c)`` means.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any, TypeVar

import numpy as np

from ..geometry import matrices_from_rotvecs
from ..sim import solve
from ..sim._model import Model
from ..sim._solver import (
    ROW_KINDS,
    ROW_VALUE_FIELDS,
    VALUE_FIELDS,
    Assembly,
    _perpendiculars,
    _residual,
    _stiffness,
    assemble,
    equilibrated_kkt,
    stacked,
)

__all__ = [
    "Part",
    "State",
    "continuous_perpendiculars",
    "direct_entries",
    "equilibrium",
    "predicted",
    "rebase",
    "sensitivities",
]

#: Load steps the solver may take in a fit (1, 2, 4, 8): a parameter set that needs more has, for
#: the fit, no equilibrium (a step too far, rejected), and a failure costs a fraction of the default 32.
MAX_LOAD_STEPS = 8

#: Central-difference step of the residual, in units of each parameter's scale
#: (1e-3 mm for a coordinate, 1e-5 relative for a stiffness).
STEP = 1e-3

#: Entries of the constraint Jacobian one batched residual of the sensitivities may hold (about
#: 32 MB): the parameters' sides are evaluated in chunks of at most this size.
RESIDUAL_BATCH = 4_000_000


@dataclass(frozen=True, eq=False)
class State:
    """The equilibrium of a model in every load case, in the start model's state parameterisation.

    Attributes
    ----------
    model : Model
    assembly : Assembly
        The model compiled, with the start model's reference points (:func:`rebase`).
    R : ndarray, shape (L, N, 3, 3)
        Body rotations (design to chassis frame), the ground first.
    t : ndarray, shape (L, N, 3), mm
        Body translations: ``x = R @ x_design + t``.
    c : ndarray, shape (L, N, 3), mm
        Where each body's reference point is: ``R @ o + t``.
    lam : ndarray, shape (L, m)
        Joint reactions (N, N*mm).
    """

    model: Model
    assembly: Assembly
    R: np.ndarray
    t: np.ndarray
    c: np.ndarray
    lam: np.ndarray


_T = TypeVar("_T")


def _with(instance: _T, **changes: Any) -> _T:
    """``dataclasses.replace(instance, **changes)`` for the frozen dataclasses of the simulator (an
    :class:`Assembly`, its rows, a :class:`Model`: no ``__post_init__``, no init-only fields), without
    ``__init__``'s assignment of every field: the instance's fields, ``changes`` put in."""
    out = object.__new__(type(instance))
    out.__dict__.update(instance.__dict__, **changes)
    return out


def rebase(asm: Assembly, origin: np.ndarray, size: np.ndarray) -> Assembly:
    """The same assembly with the body reference points ``origin`` (N, 3) mm and sizes ``size`` (N,).

    Every point held in local coordinates (relative to its body's reference point) is shifted so
    that it stays where it is in the design position; directions are unchanged.
    """
    shift = asm.origin - origin  # (N, 3): local_new = local_old + shift[body]

    def points(rows):
        return _with(rows, la=rows.la + shift[rows.a], lb=rows.lb + shift[rows.b])

    return _with(
        asm,
        origin=origin,
        size=size,
        coincide=points(asm.coincide),
        plane=points(asm.plane),
        bushing_local=asm.bushing_local + shift[asm.bushing_bodies],
        spring_local=asm.spring_local + shift[asm.spring_bodies],
        load_local=asm.load_local + shift[asm.load_body],
    )


def equilibrium(
    model: Model,
    inputs: np.ndarray,
    origin: np.ndarray,
    size: np.ndarray,
    max_steps: int = MAX_LOAD_STEPS,
    start: State | None = None,
    load_path: bool = True,
) -> State:
    """Solve ``model`` in every load case (``sim.solve``) and express the poses in the held state.

    Parameters
    ----------
    inputs : ndarray, shape (L, n_inputs)
    origin : ndarray, shape (N, 3), mm
        The held body reference points.
    size : ndarray, shape (N,), mm
    max_steps : int
        Load steps the solver may take at most.
    start : State, optional
        The equilibrium of a nearby model in the same load cases (a previous iterate): Newton's
        method starts there (``sim.solve``'s ``start``), the load steps from the design position
        being taken only where it does not converge from there. The mobility of the model is then
        not checked again (``sim.solve``'s ``check``): a free mode fails as no equilibrium.
    load_path : bool
        With ``start``: False fails where Newton's method does not converge from it, without the
        load steps from the design position (``sim.solve``'s ``load_path``).

    Raises
    ------
    SimulationError
        No equilibrium (from the solver).
    """
    warm = None if start is None else (start.R, start.t, start.lam)
    own = assemble(model)
    solved = solve(
        model,
        inputs,
        max_steps=max_steps,
        start=warm,
        check=start is None,
        load_path=load_path,
        assembly=own,
    )
    asm = rebase(own, origin, size)
    R, t = solved.R_g_b, solved.t_g_b
    c = np.einsum("lnij,nj->lni", R, origin) + t
    return State(model, asm, R, t, c, solved.reactions)


#: Where a parameter that is one number of the model can sit in the assembly, as is.
DIRECT_FIELDS = ("bushing_stiffness", "spring_rate", "spring_preload", "load_vector")


@dataclass(frozen=True)
class Part:
    """The elements of a model one parameter changes: their indices among its joints, bushings, springs
    and loads (in the model's order).

    A hardpoint changes the elements whose tables name it (a joint ``at`` it, an axis from it, a
    spring seated on it); a number of an element changes that element. A model made of these elements
    alone (:meth:`~hardpoints.fit._parameters.Parameters.apply`'s ``part``) is parsed and assembled in
    a fraction of the whole model's time, and its arrays written into the state's assembly
    (:func:`spliced`) give the whole model's.
    """

    joints: tuple[int, ...] = ()
    bushings: tuple[int, ...] = ()
    springs: tuple[int, ...] = ()
    loads: tuple[int, ...] = ()


#: For each parameter, how the two sides of its difference step are made (:func:`direct_entries`):
#: the entries of the assembly (field to a mask of its array) that hold its value and are all it
#: changes; or the :class:`Part` of the model it changes; or None, a model derived and assembled whole.
Direct = list[dict[str, np.ndarray] | Part | None]

#: Largest difference, relative to the entry (and absolute, in the assembly's units: mm, N, N/mm),
#: between an assembly spliced from a part and the whole model's: round-off only.
SPLICE_TOLERANCE = 1e-12


def direct_entries(
    apply: Callable[[np.ndarray], Model],
    u: np.ndarray,
    scales: np.ndarray,
    values: Callable[[np.ndarray], np.ndarray],
    origin: np.ndarray,
    size: np.ndarray,
    probe: Callable[[Model], np.ndarray],
    parts: Sequence[Part | None] | None = None,
    apply_part: Callable[[np.ndarray, Part], Model] | None = None,
) -> Direct:
    """The parameters that are copied into the assembly as they are, and where; the others' parts.

    A stiffness, a rate, a preload or a force component without a ``free_length`` or any other
    number derived from it is written by the model parser into its element and by
    :func:`~hardpoints.sim._solver.assemble` into the assembly's arrays unchanged. Found by
    moving each parameter by its difference step: it is direct when the assembly entries that
    change are all in :data:`DIRECT_FIELDS`, hold the parameter's value before and after, and the
    probed quantities do not change. The parser's mapping does not depend on the values, so what
    holds at ``u`` holds everywhere.

    With ``parts``, a parameter that is not direct and has a part is moved through its part
    (:func:`part_side`) where, at the same step, that gives the whole model's assembly and probed
    quantities to :data:`SPLICE_TOLERANCE` (which parts a parameter changes does not depend on the
    values either); otherwise, and without ``parts``, through the whole model (None).

    Parameters
    ----------
    apply : callable
        ``apply(u) -> Model``.
    u : ndarray, shape (P,)
    scales : ndarray, shape (P,)
    values : callable
        ``values(u) -> ndarray (P,)``: the parameters' values (in the model file's units).
    origin, size : ndarray, shapes (N, 3) and (N,), mm
        The held reference points and sizes (:func:`rebase`).
    probe : callable
    parts : sequence of (Part or None), length P, optional
        The elements each parameter changes (None: not known).
    apply_part : callable, optional
        ``apply_part(u, part) -> Model``: the model of the part's elements alone, at ``u``; with
        ``parts``.

    Returns
    -------
    list of (dict of str to ndarray of bool, or Part, or None), length P
    """
    base_model = apply(u)
    base_asm = rebase(assemble(base_model), origin, size)
    base = _value_arrays(base_asm)
    base_probe = probe(base_model)
    out: Direct = []
    for j in range(len(u)):
        moved_u = u.copy()
        moved_u[j] += STEP * scales[j]
        model = apply(moved_u)
        moved_asm = rebase(assemble(model), origin, size)
        moved = _value_arrays(moved_asm)
        changed = {name: moved[name] != base[name] for name in base}
        where = {name: mask for name, mask in changed.items() if mask.any()}
        direct = (
            bool(where)
            and set(where) <= set(DIRECT_FIELDS)
            and all(np.all(moved[k][mask] == values(moved_u)[j]) for k, mask in where.items())
            and all(np.all(base[k][mask] == values(u)[j]) for k, mask in where.items())
            and np.array_equal(probe(model), base_probe)
        )
        part = None if parts is None or apply_part is None else parts[j]
        if direct:
            out.append(where)
        elif part is not None and apply_part is not None:
            whole = _value_arrays(continuous_perpendiculars(moved_asm, model, base_model))
            try:
                side, side_model = part_side(base_asm, base_model, apply_part(moved_u, part), part)
            except ValueError:  # the part's elements are not the model's (another number of rows)
                out.append(None)
                continue
            spliced_arrays = _value_arrays(side)
            same = all(
                np.allclose(spliced_arrays[k], whole[k], rtol=SPLICE_TOLERANCE, atol=SPLICE_TOLERANCE)
                for k in whole
            ) and np.allclose(probe(side_model), probe(model), rtol=SPLICE_TOLERANCE, atol=SPLICE_TOLERANCE)
            out.append(part if same else None)
        else:
            out.append(None)
    return out


def part_side(asm: Assembly, model: Model, part_model: Model, part: Part) -> tuple[Assembly, Model]:
    """The assembly and model of ``model`` with the elements of ``part`` replaced by ``part_model``'s.

    Parameters
    ----------
    asm : Assembly
        ``model``'s, with the held reference points (:func:`rebase`).
    model : Model
        The model whose other elements are kept (the state's).
    part_model : Model
        A model of the same file made of the part's elements alone, in the part's order, with the
        other numbers (``Parameters.apply(..., part=part)``).
    part : Part

    Returns
    -------
    side : Assembly
        ``asm`` with the part's entries from ``part_model``'s assembly, rebased to ``asm``'s reference
        points, each joint's perpendiculars carried over from ``model`` (:func:`continuous_perpendiculars`).
    side_model : Model
        ``model`` with the part's elements from ``part_model`` (for the probed quantities).
    """
    reference = _with(model, joints=tuple(model.joints[k] for k in part.joints))
    own = continuous_perpendiculars(rebase(assemble(part_model), asm.origin, asm.size), part_model, reference)
    side_model = _with(
        model,
        joints=_replaced(model.joints, part.joints, part_model.joints),
        bushings=_replaced(model.bushings, part.bushings, part_model.bushings),
        springs=_replaced(model.springs, part.springs, part_model.springs),
        loads=_replaced(model.loads, part.loads, part_model.loads),
    )
    return spliced(asm, own, part), side_model


def spliced(asm: Assembly, own: Assembly, part: Part) -> Assembly:
    """``asm`` with the entries of the part's elements taken from ``own``, the assembly of the part alone.

    A joint's constraint rows are, in each kind, in the order of the joints; a bushing's, a spring's
    and a load's entries at its index. ``own`` must have ``asm``'s reference points (:func:`rebase`).

    Raises
    ------
    ValueError
        ``own`` has another number of constraint rows than the part's joints in ``asm``.
    """
    changes: dict[str, object] = {}
    for kind in ROW_KINDS:
        rows, ours = getattr(asm, kind), getattr(own, kind)
        where = np.flatnonzero((rows.joint[:, None] == np.array(part.joints, dtype=int)).any(axis=1))
        if len(where) != len(ours.joint):
            raise ValueError(
                f"{kind}: {len(where)} rows of the part's joints, {len(ours.joint)} in its assembly"
            )
        if len(where):
            changes[kind] = _with(
                rows,
                **{name: _put(getattr(rows, name), where, getattr(ours, name)) for name in ROW_VALUE_FIELDS},
            )
    for prefix, index in (("bushing_", part.bushings), ("spring_", part.springs), ("load_", part.loads)):
        if index:
            for name in VALUE_FIELDS:
                if name.startswith(prefix):
                    changes[name] = _put(getattr(asm, name), np.array(index), getattr(own, name))
    return _with(asm, **changes)


def _put(array: np.ndarray, index: np.ndarray, values: np.ndarray) -> np.ndarray:
    """A copy of ``array`` with ``array[index] = values``."""
    out = array.copy()
    out[index] = values
    return out


def _replaced(items: tuple, index: tuple[int, ...], new: tuple) -> tuple:
    """``items`` with ``items[index[k]]`` replaced by ``new[k]``."""
    out = list(items)
    for k, item in zip(index, new, strict=True):
        out[k] = item
    return tuple(out)


def _value_arrays(asm: Assembly) -> dict[str, np.ndarray]:
    """Every value array of ``asm`` by name (``coincide.la`` for a constraint row's)."""
    arrays = {name: getattr(asm, name) for name in VALUE_FIELDS}
    for kind in ROW_KINDS:
        rows = getattr(asm, kind)
        arrays.update({f"{kind}.{f}": getattr(rows, f) for f in ROW_VALUE_FIELDS})
    return arrays


def _with_value(asm: Assembly, where: dict[str, np.ndarray], value: float) -> Assembly:
    """``asm`` with the entries ``where`` (field to mask) set to ``value``."""
    changes = {}
    for name, mask in where.items():
        array = getattr(asm, name).copy()
        array[mask] = value
        changes[name] = array
    return _with(asm, **changes)


def sensitivities(
    state: State,
    apply: Callable[[np.ndarray], Model],
    u: np.ndarray,
    scales: np.ndarray,
    inputs: np.ndarray,
    probe: Callable[[Model], np.ndarray],
    direct: Direct | None = None,
    values: Callable[[np.ndarray], np.ndarray] | None = None,
    apply_part: Callable[[np.ndarray, Part], Model] | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Derivatives of the body poses, and of ``probe``, with respect to the internal parameters.

    Parameters
    ----------
    state : State
        The equilibrium at ``u``.
    apply : callable
        ``apply(u) -> Model``: the model at internal coordinates ``u``.
    u : ndarray, shape (P,)
    scales : ndarray, shape (P,)
        Each parameter's scale; the difference step is ``STEP * scale``.
    inputs : ndarray, shape (L, n_inputs)
    probe : callable
        ``probe(model) -> ndarray (k,)``: model quantities whose derivatives are wanted too (the
        design centres and axes of the located elements).
    direct : list, optional
        :func:`direct_entries`: the parameters whose two sides are the state's assembly with their
        entries set (no model derived and parsed for them), with ``values``; and those whose two sides
        are the state's assembly with their :class:`Part`'s entries spliced in (:func:`part_side`: only
        the part's elements derived and parsed), with ``apply_part``.
    values : callable, optional
        ``values(u) -> ndarray (P,)``, the parameters' values.
    apply_part : callable, optional
        ``apply_part(u, part) -> Model``, the model of a part's elements alone at ``u``.

    Returns
    -------
    dq : ndarray, shape (L, N-1, 6, P)
        ``d(dc, dtheta)/du`` of every moving body: mm and rad per internal unit.
    dprobe : ndarray, shape (k, P)
    dlam : ndarray, shape (L, m, P)
        The reactions' derivatives (N, N*mm per internal unit), for :func:`predicted`.
    """
    asm = state.assembly
    R, c, lam = state.R, state.c, state.lam
    n_cases, n_moving = R.shape[0], asm.n_bodies - 1
    n, m = 6 * n_moving, asm.n_rows
    P = len(u)
    h = STEP * np.asarray(scales, dtype=float)
    shifted = u + np.concatenate([np.diag(h), -np.diag(h)])  # (2P, P): every column's two sides
    direct = direct if direct is not None else [None] * P
    at_state = probe(state.model)
    assemblies, probed = [], []
    for k, row in enumerate(shifted):
        where = direct[k % P]
        if isinstance(where, Part) and apply_part is not None:
            side, side_model = part_side(asm, state.model, apply_part(row, where), where)
            assemblies.append(side)
            probed.append(probe(side_model))
        elif isinstance(where, dict) and values is not None:
            assemblies.append(_with_value(asm, where, float(values(row)[k % P])))
            probed.append(at_state)
        else:
            model = apply(row)
            side = rebase(assemble(model), asm.origin, asm.size)
            assemblies.append(continuous_perpendiculars(side, model, state.model))
            probed.append(probe(model))
    dprobe = (np.stack(probed[:P]) - np.stack(probed[P:])).T / (2 * h)
    wrench = np.empty((2 * P, n_cases, n))
    g = np.empty((2 * P, n_cases, m))
    chunk = max(1, RESIDUAL_BATCH // max(n_cases * max(m, 1) * n, 1))
    for lo in range(0, 2 * P, chunk):
        part = assemblies[lo : lo + chunk]
        moved = stacked(part, n_cases)

        def tile(x: np.ndarray, k: int = len(part)) -> np.ndarray:
            return np.broadcast_to(x, (k, *x.shape)).reshape(k * x.shape[0], *x.shape[1:])

        w, gk, _ = _residual(moved, tile(R), tile(c), tile(lam), tile(inputs))
        wrench[lo : lo + len(part)] = w.reshape(len(part), n_cases, n)
        g[lo : lo + len(part)] = gk.reshape(len(part), n_cases, m)
    dF = np.moveaxis((wrench[:P] - wrench[P:]) / (2 * h)[:, None, None], 0, -1)  # (L, n, P)
    dg = np.moveaxis((g[:P] - g[P:]) / (2 * h)[:, None, None], 0, -1)  # (L, m, P)
    _, _, J = _residual(asm, R, c, lam, inputs)
    K = _stiffness(asm, R, c, lam, inputs)
    kkt, row, col = equilibrated_kkt(K, J.reshape(n_cases, m, n))
    rhs = -np.concatenate([dF, dg], axis=1)
    solution = np.linalg.solve(kkt, rhs * row[:, :, None]) * col[:, :, None]
    dq = solution[:, :n].reshape(n_cases, n_moving, 6, P)
    return dq, dprobe, solution[:, n:]


def continuous_perpendiculars(side: Assembly, side_model: Model, model: Model) -> Assembly:
    """``side`` with each joint's two perpendiculars carried over from ``model``'s.

    A joint with an axis is held by rows along two unit vectors ``e1, e2`` perpendicular to it,
    which the simulator picks by a rule (:func:`~hardpoints.sim._solver._perpendiculars`: ``e1``
    from the global axis least aligned with the axis). Any such pair gives the same constraint,
    hence the same equilibrium, but not the same reactions: the reaction of a row is the moment
    about its own vector. Where two components of the axis are equal in size (the double
    wishbone's pivot axes, ``[400, -10, -10]``) the rule changes with the sign of their
    difference and turns the pair by 90 degrees, so that the two sides of a difference step may
    differ by a quarter turn of the pair: the state's reactions, read along the other pair, are
    then a huge spurious change of the residual. Here the side's pair is ``model``'s ``e1``
    projected onto the plane perpendicular to the side's axis (``e2 = axis x e1``): the same
    constraint, continuous in the parameters.

    Parameters
    ----------
    side : Assembly
        The assembly of ``side_model`` (a model of the same file with other numbers).
    side_model, model : Model
        The model of the side and the model whose reactions the state holds.

    Returns
    -------
    Assembly
        ``side``, its perpendicular and plane rows along the carried-over pair.
    """
    rows = {"perpendicular": side.perpendicular, "plane": side.plane}
    fields = {"perpendicular": ("la", "lb"), "plane": ("normal",)}
    for j, (joint, reference) in enumerate(zip(side_model.joints, model.joints, strict=True)):
        axis, reference_axis = joint.axis, reference.axis
        if axis is None or reference_axis is None or np.array_equal(axis, reference_axis):
            continue
        own = _perpendiculars(axis)
        e1 = _perpendiculars(reference_axis)[0]
        e1 = e1 - (e1 @ axis) * axis
        e1 /= np.linalg.norm(e1)
        carried = (e1, np.cross(axis, e1))
        for kind, kind_rows in rows.items():
            ours = kind_rows.joint == j
            updated = {}
            for name in fields[kind]:
                vectors = getattr(kind_rows, name).copy()
                for old, new in zip(own, carried, strict=True):
                    vectors[ours & np.all(vectors == old, axis=1)] = new
                updated[name] = vectors
            rows[kind] = _with(kind_rows, **updated)
    if rows["perpendicular"] is side.perpendicular and rows["plane"] is side.plane:
        return side
    return _with(side, perpendicular=rows["perpendicular"], plane=rows["plane"])


def predicted(state: State, dq: np.ndarray, dlam: np.ndarray, du: np.ndarray) -> State:
    """The first-order prediction of the equilibrium at ``u + du`` from the one at ``u``.

    Where the next solve starts (``equilibrium``'s ``start``): the poses moved by the
    solver's own increments ``c += dc``, ``R = exp(dtheta) R`` with ``(dc, dtheta) = dq @ du``, the
    reactions by ``dlam @ du``. Newton's method then finds the same equilibrium in fewer
    iterations.

    Parameters
    ----------
    state : State
        The equilibrium at ``u``.
    dq : ndarray, shape (L, N-1, 6, P)
    dlam : ndarray, shape (L, m, P)
        The derivatives at ``u`` (:func:`sensitivities`).
    du : ndarray, shape (P,)
        The step of the internal parameters.

    Returns
    -------
    State
        With the model and assembly of ``state``: a start, not an equilibrium.
    """
    step = dq @ du  # (L, N-1, 6)
    R, c = state.R.copy(), state.c.copy()
    c[:, 1:] += step[..., :3]
    R[:, 1:] = matrices_from_rotvecs(step[..., 3:]) @ R[:, 1:]
    t = c - np.einsum("lnij,nj->lni", R, state.assembly.origin)
    return State(state.model, state.assembly, R, t, c, state.lam + dlam @ du)
