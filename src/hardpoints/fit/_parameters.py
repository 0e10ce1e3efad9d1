"""The free parameters of a fit: the model's ``[fit] free`` list, expanded, and applied to a model.

A hardpoint name stands for its three coordinates (``front_bushing.x``, ``.y``, ``.z``, mm);
``<element>.<key>`` for a numeric key of a bushing, spring or load (``bushing_B.radial``, N/mm;
``tyre_fx.force`` for the three components of a constant force, N). The names are checked by the
model parser (:data:`hardpoints.io.model.FIT_KEYS`).

A parameter vector is applied to a model through the model's own file: the values are written
into a copy of :attr:`Model.document` and the copy is parsed again
(:func:`~hardpoints.io.model.derived_model`: the document's structure, validated once, is not
checked again; its values are). A hardpoint then moves every element that
names it, a direction given by two hardpoints turns with them, a spring's design length follows
its seats and a ``free_length`` gives the preload, exactly as the file says, and the fitted model
written back to TOML reads back to the same model.

Internal coordinates (what the least squares moves): a coordinate, a preload, a force or a free
length as it is; a stiffness or a rate by its logarithm, so that it stays positive and its steps are
relative. Each has a scale (:attr:`Parameter.scale`, one "unit" of the scaled problem): 1 mm for a
length, 1% for a stiffness (0.01 in the logarithm), 1% of the start value (at least 1 N) for a
preload or a force.
"""

from __future__ import annotations

import functools
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..errors import InputError
from ..io.model import FIT_KEYS, derived_model, model_from_document
from ..sim import Model
from ._equilibrium import Part

__all__ = ["Parameter", "Parameters", "free_parameters", "perturbed_model"]

#: Keys fitted by their logarithm (stiffnesses and rates: positive, known in relative terms).
LOG_KEYS = frozenset({"axial", "radial", "torsional", "conical", "rate"})

_AXES = "xyz"

#: The model file's sections of elements, each a list of tables (a :class:`Part`'s fields).
PART_SECTIONS = ("joints", "bushings", "springs", "loads")


@dataclass(frozen=True)
class Parameter:
    """One scalar free parameter.

    Attributes
    ----------
    name : str
        ``front_bushing.x``, ``bushing_B.radial``, ``tyre_fx.force.z``.
    entry : str
        The ``[fit] free`` entry it comes from (``front_bushing``).
    section : str
        ``"hardpoints"``, ``"bushings"``, ``"springs"`` or ``"loads"``.
    element : str
        The hardpoint or element name.
    key : str or None
        The element's key (None for a hardpoint).
    component : int or None
        0, 1, 2 for a coordinate or force component; None for a scalar key.
    unit : str
        ``mm``, ``N/mm``, ``N*mm/rad``, ``N``.
    log : bool
        Fitted by its logarithm.
    scale : float
        One unit of the scaled problem, in internal coordinates.
    """

    name: str
    entry: str
    section: str
    element: str
    key: str | None
    component: int | None
    unit: str
    log: bool
    scale: float


class Parameters:
    """The expanded free parameters of a model, and the map between values and models.

    Parameters
    ----------
    model : Model
        A model read from a file (with its :attr:`~hardpoints.sim.Model.document`) and a
        non-empty ``[fit] free`` list.
    """

    def __init__(self, model: Model) -> None:
        if not model.document:
            raise InputError(
                f"{model.source}: this model was built in memory; the fit needs a model read from a file "
                "(hardpoints.io.read_model or hardpoints.io.parse_model)"
            )
        if not model.fit_free:
            raise InputError(
                f'{model.source}: the model has no [fit] table: add [fit] free = ["front_bushing", '
                '"bushing_B.radial", ...] naming the hardpoints and stiffnesses to fit'
            )
        model_from_document(model.document, model.source)  # the structure every derived document keeps
        self.model = model
        #: :func:`~hardpoints.io.model.derived_model`'s tables parsed once.
        self._memo: dict[int, tuple[object, object]] = {}
        #: Where each parameter is written in the documents copied from a template (:meth:`_tables`).
        self._where: dict[int, tuple[dict, list[int]]] = {}
        items: list[Parameter] = []
        for entry in model.fit_free:
            if entry in model.hardpoints:
                for k in range(3):
                    items.append(
                        Parameter(
                            f"{entry}.{_AXES[k]}", entry, "hardpoints", entry, None, k, "mm", False, 1.0
                        )
                    )
                continue
            element, _, key = entry.rpartition(".")
            section = next(
                s for s in FIT_KEYS if any(t.get("name") == element for t in model.document.get(s, []))
            )
            unit = FIT_KEYS[section][key]
            raw = _table(model.document, section, element)[key]
            if isinstance(raw, list):
                for k in range(3):
                    scale = max(0.01 * abs(float(raw[k])), 1.0)
                    items.append(
                        Parameter(f"{entry}.{_AXES[k]}", entry, section, element, key, k, unit, False, scale)
                    )
            elif key in LOG_KEYS:
                if not float(raw) > 0:
                    raise InputError(
                        f"{model.source}: fit.free: {entry!r} starts at {raw!r}; a stiffness is fitted in "
                        "relative terms from a positive start: give it a positive value"
                    )
                items.append(Parameter(entry, entry, section, element, key, None, unit, True, 0.01))
            else:
                scale = max(0.01 * abs(float(raw)), 1.0) if unit == "N" else 1.0
                items.append(Parameter(entry, entry, section, element, key, None, unit, False, scale))
        self.items: tuple[Parameter, ...] = tuple(items)

    def __len__(self) -> int:
        return len(self.items)

    @property
    def names(self) -> tuple[str, ...]:
        """Name of every scalar parameter."""
        return tuple(p.name for p in self.items)

    @property
    def scales(self) -> np.ndarray:
        """(P,) one unit of each scaled parameter, in internal coordinates."""
        return np.array([p.scale for p in self.items])

    @property
    def log(self) -> np.ndarray:
        """(P,) bool: fitted by its logarithm."""
        return np.array([p.log for p in self.items], dtype=bool)

    # ------------------------------------------------------------------ values
    def values(self, model: Model | None = None) -> np.ndarray:
        """(P,) the parameters' values in ``model`` (default: the start model), in their units."""
        document = (model or self.model).document
        out = np.empty(len(self.items))
        for i, p in enumerate(self.items):
            raw = (
                document["hardpoints"][p.element]
                if p.key is None
                else _table(document, p.section, p.element)[p.key]
            )
            out[i] = float(raw[p.component]) if p.component is not None else float(raw)
        return out

    def internal(self, values: np.ndarray) -> np.ndarray:
        """(P,) internal coordinates of ``values`` (logarithm of the stiffnesses)."""
        values = np.asarray(values, dtype=float)
        return np.where(self._log, np.log(np.where(self._log, values, 1.0)), values)

    def external(self, u: np.ndarray) -> np.ndarray:
        """(P,) values (in their units) of internal coordinates ``u``."""
        u = np.asarray(u, dtype=float)
        return np.where(self._log, np.exp(np.where(self._log, u, 0.0)), u)

    def value_jacobian(self, u: np.ndarray) -> np.ndarray:
        """(P,) d value / d internal coordinate (the value for a logarithm, 1 otherwise)."""
        return np.where(self._log, self.external(u), 1.0)

    @functools.cached_property
    def _log(self) -> np.ndarray:
        """:attr:`log`, made once (read only here)."""
        return self.log

    # ------------------------------------------------------------------ models
    def apply(
        self,
        u: np.ndarray,
        marks: Mapping[tuple[str, str], np.ndarray] | None = None,
        source: str | None = None,
        *,
        elements_only: bool = False,
        part: Part | None = None,
    ) -> Model:
        """The start model with the parameters at internal coordinates ``u`` (and marks moved).

        The new model's document shares with the start model's every table the parameters do not
        change (the documents are never changed in place); those they change are copied.

        Parameters
        ----------
        u : ndarray, shape (P,)
            Internal coordinates (see the module docstring).
        marks : dict of (body, mark) to ndarray (3,), mm, optional
            New design coordinates of marks.
        source : str, optional
            The new model's source (default: the start model's).
        elements_only : bool
            Leave out the marks, the ``[[mechanism]]`` and the ``[suspension]`` table: a model whose
            joints, bushings, springs, loads and inputs are the full model's (the simulator's
            elements, all the equilibrium's derivatives read), parsed in about half the time.
            Its bodies have no marks and its reference points differ: use it only through
            :func:`~hardpoints.fit._equilibrium.rebase`.
        part : Part, optional
            With ``elements_only``: keep only the part's joints, bushings, springs and loads, in the
            model's order (:meth:`parts`), the hardpoints they name, and no ``[fit]`` table; the
            parameters of what is left out are not written. For
            :func:`~hardpoints.fit._equilibrium.part_side` only.

        Raises
        ------
        InputError
            A value the model file does not accept (the parser's message).
        """
        if part is not None and not elements_only:
            raise ValueError("a part is a model of elements only: give elements_only=True")
        if part is None:
            template = self._elements_document if elements_only else self.model.document
        else:
            template = self._part_document(part)
        document = dict(template)
        copied: set[object] = set()
        values = self.external(u)
        for p, value, k in zip(self.items, values, self._tables(template)):
            value = float(value)
            if k < 0:  # a hardpoint or an element the part's elements do not name
                continue
            if p.key is None:
                assert p.component is not None  # a hardpoint's parameter is one of its coordinates
                hardpoints = _own(document, "hardpoints", copied, dict)
                target = hardpoints[p.element] = list(hardpoints[p.element])
                target[p.component] = value
            else:
                tables = _own(document, p.section, copied, list)
                table = _own(tables, k, copied, dict)
                if p.component is not None:
                    table[p.key] = list(table[p.key])
                    table[p.key][p.component] = value
                else:
                    table[p.key] = value
        for (body, mark), xyz in ({} if elements_only else marks or {}).items():
            bodies = _own(document, "bodies", copied, dict)
            body_marks = _own(_own(bodies, body, copied, dict), "marks", copied, dict)
            body_marks[mark] = [float(v) for v in xyz]
        return derived_model(document, source or self.model.source, self._memo)

    def _tables(self, template: dict) -> list[int]:
        """(P,) where each parameter is written in documents copied from ``template`` (the model's,
        the elements' or a part's): 0 for a hardpoint it has, the index of the element's table in
        its section, or -1 for what it leaves out. Made once per template."""
        cached = self._where.get(id(template))
        if cached is None or cached[0] is not template:
            where = []
            for p in self.items:
                if p.key is None:
                    where.append(0 if p.element in template["hardpoints"] else -1)
                else:
                    tables = template.get(p.section, [])
                    where.append(next((k for k, t in enumerate(tables) if t.get("name") == p.element), -1))
            cached = self._where[id(template)] = (template, where)
        return cached[1]

    def apply_part(self, u: np.ndarray, part: Part) -> Model:
        """The model of the part's elements alone at internal coordinates ``u`` (:meth:`apply`)."""
        return self.apply(u, elements_only=True, part=part)

    def parts(self) -> list[Part]:
        """(P,) the elements each parameter changes (:class:`~hardpoints.fit._equilibrium.Part`).

        A hardpoint's coordinate: every joint, bushing, spring and load whose table names the
        hardpoint in one of its values (``at``, an axis ``["strut_lower", "top_mount"]``, a spring's
        seats, ...; the parser reads a hardpoint nowhere else the elements are made from); a number of
        an element: that element.
        """
        out = []
        for p in self.items:
            if p.key is None:
                index = {
                    section: tuple(
                        k
                        for k, table in enumerate(self.model.document.get(section, []))
                        if any(_names(value, p.element) for key, value in table.items() if key != "name")
                    )
                    for section in PART_SECTIONS
                }
            else:
                index = {
                    section: tuple(
                        k
                        for k, table in enumerate(self.model.document.get(section, []))
                        if section == p.section and table.get("name") == p.element
                    )
                    for section in PART_SECTIONS
                }
            out.append(Part(**index))
        return out

    def _part_document(self, part: Part) -> dict:
        """The elements document (:attr:`_elements_document`) with the part's elements alone, the
        hardpoints they name alone, and no ``[fit]``."""
        cached = self._parts.get(part)
        if cached is None:
            document = {k: v for k, v in self._elements_document.items() if k != "fit"}
            for section in PART_SECTIONS:
                if section in document:
                    document[section] = [document[section][k] for k in getattr(part, section)]
            tables = [table for section in PART_SECTIONS for table in document.get(section, [])]
            document["hardpoints"] = {
                name: xyz
                for name, xyz in document.get("hardpoints", {}).items()
                if any(
                    _names(value, name) for table in tables for key, value in table.items() if key != "name"
                )
            }
            cached = self._parts[part] = document
        return cached

    @functools.cached_property
    def _parts(self) -> dict[Part, dict]:
        return {}

    @functools.cached_property
    def _elements_document(self) -> dict:
        """The start model's document without the marks, ``[[mechanism]]`` and ``[suspension]``."""
        document = {k: v for k, v in self.model.document.items() if k not in ("mechanism", "suspension")}
        document["bodies"] = {
            name: {k: v for k, v in table.items() if k != "marks"}
            for name, table in document["bodies"].items()
        }
        return document


def perturbed_model(
    model: Model,
    seed: int | None = None,
    *,
    hardpoint_mm: tuple[float, float] = (3.0, 8.0),
    factor: tuple[float, float] = (0.6, 1.5),
    force_fraction: float = 0.03,
) -> Model:
    """A start model for a study: every free parameter of ``model`` moved at random.

    Each free hardpoint moves by a distance drawn uniformly in ``hardpoint_mm`` in a uniformly random
    direction; each free stiffness or rate is multiplied by a factor drawn uniformly in ``factor``;
    each free preload or force component by ``1 + u``, ``u`` uniform in ``+-force_fraction``; a free
    length is left as it is. The marks are left as they are (a fit fits them).

    Parameters
    ----------
    model : Model
        With a ``[fit]`` table.
    seed : int, optional
    hardpoint_mm : (float, float), mm
    factor : (float, float)
    force_fraction : float
    """
    rng = np.random.default_rng(seed)
    params = Parameters(model)
    values = params.values()
    for entry in dict.fromkeys(p.entry for p in params.items):
        index = [k for k, p in enumerate(params.items) if p.entry == entry]
        first = params.items[index[0]]
        if first.section == "hardpoints":
            direction = rng.normal(size=3)
            values[index] += rng.uniform(*hardpoint_mm) * direction / np.linalg.norm(direction)
        elif first.log:
            values[index] *= rng.uniform(*factor)
        elif first.unit == "N":
            values[index] *= 1.0 + rng.uniform(-force_fraction, force_fraction)
    return params.apply(params.internal(values), source=f"{model.source}, perturbed (seed {seed})")


def free_parameters(model: Model) -> Parameters:
    """The expanded ``[fit] free`` parameters of ``model`` (see :class:`Parameters`)."""
    return Parameters(model)


def _own(container: Any, key: Any, copied: set[object], kind: type) -> Any:
    """``container[key]``, replaced by a shallow copy (``kind(...)``) the first time it is asked for.

    ``copied`` holds the ids of the copies made for the document being written, so that each shared
    table is copied once and a copy is written into freely.
    """
    value = container[key]
    if id(value) not in copied:
        value = container[key] = kind(value)
        copied.add(id(value))
    return value


def _names(value: Any, hardpoint: str) -> bool:
    """Whether a value of an element's table names ``hardpoint`` (a string or a list of them)."""
    if isinstance(value, str):
        return value == hardpoint
    return isinstance(value, list) and any(v == hardpoint for v in value if isinstance(v, str))


def _table(document: dict, section: str, element: str) -> dict:
    return next(t for t in document[section] if t.get("name") == element)
