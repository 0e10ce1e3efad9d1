"""The simulator's model file (TOML): read, parsed and checked into a :class:`~hardpoints.sim.Model`.

The format is documented in ``docs/simulator.md``; the built-in models are files of
:mod:`hardpoints.sim` (``sim/models/*.toml``). The simulator and the fit take the
:class:`~hardpoints.sim.Model` this module makes and read no file.
"""

from __future__ import annotations

import os
import tomllib
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import InputError, MechanismError
from ..geometry import cross
from ..joints import JOINT_TYPES
from ..measurement import MAX_COORDINATE_MM
from ..sim import (
    BUSHING_LAWS,
    BUSHING_MEASURED_AS,
    SIM_JOINT_TYPES,
    Body,
    Bushing,
    IdealJoint,
    IdentifiedJoint,
    Load,
    Model,
    Spring,
)
from ..sim._model import MAX_MODEL_NUMBER
from ..suspension_spec import SuspensionSpec

__all__ = ["FIT_KEYS", "builtin_models", "derived_model", "model_from_document", "parse_model", "read_model"]

#: The numeric keys of each kind of element that ``[fit] free = ["<element>.<key>"]`` may name, and
#: their units. A hardpoint name stands for its three coordinates (mm); ``force`` for the three
#: components of a constant load (N).
FIT_KEYS: dict[str, dict[str, str]] = {
    "bushings": {"axial": "N/mm", "radial": "N/mm", "torsional": "N*mm/rad", "conical": "N*mm/rad"},
    "springs": {"rate": "N/mm", "preload": "N", "free_length": "mm"},
    "loads": {"force": "N"},
}


def builtin_models() -> tuple[str, ...]:
    """Names of the built-in models (``mcpherson``, ``mcpherson-rigid``, ``double-wishbone``)."""
    folder = resources.files("hardpoints.sim") / "models"
    return tuple(sorted(p.name[: -len(".toml")] for p in folder.iterdir() if p.name.endswith(".toml")))


def read_model(name_or_path: str | os.PathLike[str]) -> Model:
    """A built-in model by name, or a model file by path.

    Parameters
    ----------
    name_or_path : str or path-like
        ``"mcpherson"``, ``"mcpherson-rigid"``, ``"double-wishbone"`` (:func:`builtin_models`),
        or the path of a model file (TOML).

    Raises
    ------
    InputError
        Unknown name, missing file, invalid TOML, or an inconsistent model (the message
        names the file and the key).
    """
    text_name = os.fspath(name_or_path)
    if text_name in builtin_models():
        resource = resources.files("hardpoints.sim") / "models" / f"{text_name}.toml"
        return parse_model(resource.read_text(encoding="utf-8"), source=f"built-in model {text_name!r}")
    path = Path(text_name)
    if not path.exists():
        raise InputError(
            f"{text_name}: no such model file, and not a built-in model; "
            f"the built-in models are {', '.join(builtin_models())}"
        )
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as error:
        raise InputError(f"{path}: cannot read the model file ({error})") from None
    return parse_model(text, source=str(path))


def parse_model(text: str, source: str = "the model file") -> Model:
    """Parse and validate the text of a model file.

    Raises
    ------
    InputError
        The text is not valid TOML (the message gives the line) or the model is
        inconsistent (the message names the key and says how to fix it).
    """
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as error:
        raise InputError(f"{source}: not valid TOML: {error}") from None
    except RecursionError:
        raise InputError(f"{source}: not a model file: arrays or tables nested too deeply") from None
    return _Parser(data, source).model()


def model_from_document(document: dict[str, Any], source: str = "the model file") -> Model:
    """Validate a parsed model file (the dict :func:`tomllib.loads` gives) into a Model.

    The fit uses it to derive a model with new values from :attr:`Model.document`.

    Raises
    ------
    InputError
        The model is inconsistent (the message names the key and says how to fix it).
    """
    return _Parser(document, source).model()


def derived_model(document: dict[str, Any], source: str, memo: dict[int, tuple[Any, Any]]) -> Model:
    """The model of a document derived from a validated one by writing numbers into it (the fit's).

    ``document`` must have the structure of a document :func:`model_from_document` accepted: the same
    keys, tables, names and references, every value of the same kind (a number where a number was,
    three where three were), as :meth:`hardpoints.fit.Parameters.apply` writes them. The checks of
    that structure are left out; every check of a value is made as :func:`model_from_document`
    makes it, with its message (a finite number within its limits, a direction of non-zero length,
    two spring seats apart, marks spread over their body...), and the model is the same.

    Parameters
    ----------
    document : dict
        The derived document (its tables not changed afterwards: the model holds it).
    source : str
    memo : dict
        Kept by the caller across the documents derived from one model: the tables whose parse
        depends on them alone (a body's, a ``[[mechanism]]`` entry's) are parsed once per table
        object, the derived documents sharing the tables they do not change.

    Raises
    ------
    InputError
        A value the model file does not accept (:func:`model_from_document`'s message).
    """
    return _DerivedParser(document, source, memo).model()


class _Parser:
    """Validates the parsed TOML of one model file; every error names the file and key."""

    TOP_KEYS = {
        "name",
        "description",
        "ground",
        "inputs",
        "hardpoints",
        "bodies",
        "joints",
        "bushings",
        "springs",
        "loads",
        "mechanism",
        "fit",
        "suspension",
    }

    def __init__(self, data: dict[str, Any], source: str) -> None:
        self.data = data
        self.source = source
        self.hardpoints: dict[str, np.ndarray] = {}
        self.body_names: list[str] = []
        self.inputs: dict[str, float] = {}

    def fail(self, key: str, message: str) -> InputError:
        return InputError(f"{self.source}: {key}: {message}")

    def model(self) -> Model:
        data = self.data
        unknown = sorted(set(data) - self.TOP_KEYS)
        if unknown:
            raise self.fail(unknown[0], f"unknown top-level key; expected one of {sorted(self.TOP_KEYS)}")
        name = self.string(data, "name", "name", default=Path(self.source).stem)
        description = self.string(data, "description", "description", default="")
        self.hardpoints = self.parse_hardpoints(data.get("hardpoints", {}))
        bodies = self.parse_bodies(data.get("bodies"))
        self.body_names = [b.name for b in bodies]
        ground = self.string(data, "ground", "ground")
        if ground not in self.body_names:
            raise self.fail("ground", f"{ground!r} is not a body; the bodies are {self.body_names}")
        bodies = [b for b in bodies if b.name == ground] + [b for b in bodies if b.name != ground]
        self.inputs = self.parse_inputs(data.get("inputs", {}))
        joints = tuple(self.parse_joint(raw, f"joints[{k}]") for k, raw in enumerate(self.tables("joints")))
        bushings = tuple(
            self.parse_bushing(raw, f"bushings[{k}]") for k, raw in enumerate(self.tables("bushings"))
        )
        springs = tuple(
            self.parse_spring(raw, f"springs[{k}]") for k, raw in enumerate(self.tables("springs"))
        )
        loads = tuple(self.parse_load(raw, f"loads[{k}]") for k, raw in enumerate(self.tables("loads")))
        self.check_unique([item.name for item in joints + bushings + springs + loads])
        measured = {b.name for b in bodies if b.mark_names}
        elements = {item.name: item for item in joints + bushings}
        if "mechanism" in data:
            mechanism = tuple(
                self.parse_identified(raw, f"mechanism[{k}]", elements, measured)
                for k, raw in enumerate(self.tables("mechanism"))
            )
        else:
            mechanism = _direct_mechanism(joints, bushings, measured)
        fit_free = self.parse_fit(data["fit"]) if "fit" in data else ()
        suspension = self.parse_suspension(data["suspension"]) if "suspension" in data else None
        return Model(
            name=name,
            description=description,
            ground=ground,
            bodies=tuple(bodies),
            joints=joints,
            bushings=bushings,
            springs=springs,
            loads=loads,
            mechanism=mechanism,
            inputs=self.inputs,
            hardpoints=self.hardpoints,
            source=self.source,
            fit_free=fit_free,
            suspension=suspension,
            document=data,
        )

    # ------------------------------------------------------------------ small readers
    def tables(self, key: str) -> list[dict[str, Any]]:
        raw = self.data.get(key, [])
        if not isinstance(raw, list) or not all(isinstance(t, dict) for t in raw):
            raise self.fail(key, f"write each entry as a [[{key}]] table")
        return raw

    def string(self, table: dict[str, Any], key: str, label: str, default: str | None = None) -> str:
        value = table.get(key, default)
        if not isinstance(value, str) or (not value and default is None):
            raise self.fail(label, f'expected a string, e.g. {key} = "..."; got {value!r}')
        return value

    def number(self, table: dict[str, Any], key: str, label: str, minimum: float | None = 0.0) -> float:
        value = table.get(key)
        if not isinstance(value, int | float) or isinstance(value, bool) or not np.isfinite(value):
            raise self.fail(f"{label}.{key}", f"expected a number, got {value!r}")
        if minimum is not None and value < minimum:
            raise self.fail(f"{label}.{key}", f"must be at least {minimum}, got {value!r}")
        if abs(value) > MAX_MODEL_NUMBER:
            raise self.fail(f"{label}.{key}", f"{value!r} is beyond {MAX_MODEL_NUMBER:.0e}: check the unit")
        return float(value)

    def vector(self, value: Any, label: str, limit: float = MAX_COORDINATE_MM) -> np.ndarray:
        """Three finite numbers within ``limit`` (mm for a point, N for a force)."""
        if (
            not isinstance(value, list)
            or len(value) != 3
            or not all(isinstance(v, int | float) and not isinstance(v, bool) for v in value)
        ):
            raise self.fail(label, f"expected three numbers [x, y, z], got {value!r}")
        out = np.array(value, dtype=float)
        if not np.isfinite(out).all():
            raise self.fail(label, f"expected finite numbers, got {value!r}")
        if np.abs(out).max() > limit:
            raise self.fail(
                label, f"{value!r} is beyond {limit:.0e} (mm for a point, N for a force): check the unit"
            )
        return out

    def point(self, value: Any, label: str) -> np.ndarray:
        """A hardpoint name or [x, y, z] in mm."""
        if isinstance(value, str):
            if value not in self.hardpoints:
                raise self.fail(
                    label, f"unknown hardpoint {value!r}; add it to [hardpoints] or give [x, y, z] in mm"
                )
            return self.hardpoints[value]
        return self.vector(value, label)

    def direction(self, value: Any, label: str) -> np.ndarray:
        """A unit vector from [ux, uy, uz] or from two hardpoint names ["from", "to"]."""
        if isinstance(value, list) and len(value) == 2 and all(isinstance(v, str) for v in value):
            vector = self.point(value[1], label) - self.point(value[0], label)
        else:
            vector = self.vector(value, label)
        norm = np.linalg.norm(vector)
        if norm < 1e-9:
            raise self.fail(label, "the direction has zero length")
        return vector / norm

    def bodies_pair(self, table: dict[str, Any], label: str) -> tuple[str, str]:
        pair = table.get("bodies")
        if not isinstance(pair, list) or len(pair) != 2 or not all(isinstance(b, str) for b in pair):
            raise self.fail(f"{label}.bodies", f"expected two body names [a, b], got {pair!r}")
        for body in pair:
            if body not in self.body_names:
                raise self.fail(f"{label}.bodies", f"unknown body {body!r}; the bodies are {self.body_names}")
        if pair[0] == pair[1]:
            raise self.fail(f"{label}.bodies", f"joins body {pair[0]!r} to itself")
        return pair[0], pair[1]

    def check_keys(self, table: dict[str, Any], allowed: set[str], label: str) -> None:
        extra = sorted(set(table) - allowed)
        if extra:
            raise self.fail(f"{label}.{extra[0]}", f"unknown key; expected one of {sorted(allowed)}")

    def check_unique(self, names: list[str]) -> None:
        for item_name in names:
            if names.count(item_name) > 1:
                raise self.fail(item_name, "the name is used by two elements; element names must be unique")

    def element_name(self, table: dict[str, Any], label: str) -> tuple[str, str]:
        name = self.string(table, "name", f"{label}.name")
        return name, f"{label} ({name!r})"

    # ------------------------------------------------------------------ sections
    def parse_hardpoints(self, raw: Any) -> dict[str, np.ndarray]:
        if not isinstance(raw, dict):
            raise self.fail("hardpoints", "expected a [hardpoints] table of name = [x, y, z] (mm)")
        return {name: self.vector(value, f"hardpoints.{name}") for name, value in raw.items()}

    def parse_inputs(self, raw: Any) -> dict[str, float]:
        if not isinstance(raw, dict):
            raise self.fail("inputs", "expected an [inputs] table of name = reference value")
        inputs: dict[str, float] = {}
        for name, value in raw.items():
            if not isinstance(value, int | float) or isinstance(value, bool):
                raise self.fail(f"inputs.{name}", f"expected the reference value (a number), got {value!r}")
            inputs[name] = float(value)
        return inputs

    def parse_bodies(self, raw: Any) -> list[Body]:
        if not isinstance(raw, dict) or not raw:
            raise self.fail("bodies", "give at least the ground, e.g. [bodies.chassis]")
        bodies = []
        for name, table in raw.items():
            label = f"bodies.{name}"
            if not isinstance(table, dict):
                raise self.fail(label, "expected a table")
            self.check_keys(table, {"marks"}, label)
            marks = table.get("marks", {})
            if not isinstance(marks, dict):
                raise self.fail(f"{label}.marks", "expected a table of mark = [x, y, z] (mm)")
            if marks and len(marks) < 3:
                raise self.fail(
                    f"{label}.marks", f"a measured body needs at least 3 marks (4 advised), got {len(marks)}"
                )
            points = np.array([self.vector(v, f"{label}.marks.{m}") for m, v in marks.items()]).reshape(-1, 3)
            if len(points) >= 3:
                spread = np.linalg.svd(points - points.mean(axis=0), compute_uv=False)
                if spread[1] < 1.0:
                    raise self.fail(
                        f"{label}.marks", "the marks are (nearly) collinear; spread them over the body"
                    )
            bodies.append(Body(name, tuple(marks), points))
        return bodies

    def parse_joint(self, raw: dict[str, Any], label: str) -> IdealJoint:
        name, label = self.element_name(raw, label)
        self.check_keys(raw, {"name", "type", "bodies", "at", "axis", "axis2", "drive"}, label)
        kind = raw.get("type")
        if kind not in SIM_JOINT_TYPES:
            raise self.fail(
                f"{label}.type", f"unknown joint type {kind!r}; known types are {list(SIM_JOINT_TYPES)}"
            )
        joint_type = SIM_JOINT_TYPES[kind]
        bodies = self.bodies_pair(raw, label)
        centre = self.point(raw.get("at"), f"{label}.at")
        axis = axis2 = None
        if joint_type.axis:
            if "axis" not in raw:
                raise self.fail(
                    f"{label}.axis", f'a {kind} joint needs an axis: [ux, uy, uz] or ["from", "to"]'
                )
            axis = self.direction(raw["axis"], f"{label}.axis")
        elif "axis" in raw:
            raise self.fail(f"{label}.axis", f"a {kind} joint has no axis; remove the key")
        if joint_type.axis2 and axis is not None:
            if "axis2" not in raw:
                raise self.fail(
                    f"{label}.axis2", f"a {kind} joint needs axis2, the axis fixed in its second body"
                )
            axis2 = self.direction(raw["axis2"], f"{label}.axis2")
            if abs(axis @ axis2) > 0.5:
                raise self.fail(f"{label}.axis2", "axis2 must be (nearly) perpendicular to axis")
            axis2 = axis2 - (axis2 @ axis) * axis
            axis2 /= np.linalg.norm(axis2)
        elif "axis2" in raw:
            raise self.fail(f"{label}.axis2", f"only {_types_that('axis2')} joint has axis2")
        drive = raw.get("drive")
        if drive is not None:
            if not joint_type.drivable:
                raise self.fail(f"{label}.drive", f"only {_types_that('drivable')} joint can be driven")
            if drive not in self.inputs:
                raise self.fail(
                    f"{label}.drive",
                    f"unknown input {drive!r}; declare it in [inputs] with its reference value (mm)",
                )
        return IdealJoint(name, kind, bodies, centre, axis, axis2, drive)

    def parse_bushing(self, raw: dict[str, Any], label: str) -> Bushing:
        name, label = self.element_name(raw, label)
        keys = {
            "name",
            "bodies",
            "at",
            "axis",
            "radial_axis",
            "axial",
            "radial",
            "torsional",
            "conical",
            "law",
        }
        self.check_keys(raw, keys, label)
        law = raw.get("law", BUSHING_LAWS[0])
        if law not in BUSHING_LAWS:
            raise self.fail(
                f"{label}.law",
                f"unknown bushing law {law!r}; write one of {', '.join(repr(x) for x in BUSHING_LAWS)} "
                '(docs/simulator.md, "The bushing formulation"), or leave it out for the default '
                f"{BUSHING_LAWS[0]!r}",
            )
        bodies = self.bodies_pair(raw, label)
        centre = self.point(raw.get("at"), f"{label}.at")
        if "axis" not in raw:
            raise self.fail(
                f"{label}.axis", 'give the bushing\'s axial direction: [ux, uy, uz] or ["from", "to"]'
            )
        axial = self.direction(raw["axis"], f"{label}.axis")
        if "radial_axis" in raw:
            radial = self.direction(raw["radial_axis"], f"{label}.radial_axis")
        else:
            radial = np.eye(3)[np.argmin(np.abs(axial))]
        radial = radial - (radial @ axial) * axial
        if np.linalg.norm(radial) < 1e-6:
            raise self.fail(f"{label}.radial_axis", "must not be parallel to axis")
        radial /= np.linalg.norm(radial)
        R_design_bushing = np.column_stack([axial, radial, cross(axial, radial)])
        k = {key: self.number(raw, key, label) for key in ("axial", "radial", "torsional", "conical")}
        stiffness = np.array(
            [k["axial"], k["radial"], k["radial"], k["torsional"], k["conical"], k["conical"]]
        )
        return Bushing(name, bodies, centre, R_design_bushing, stiffness, law)

    def parse_spring(self, raw: dict[str, Any], label: str) -> Spring:
        name, label = self.element_name(raw, label)
        self.check_keys(raw, {"name", "bodies", "from", "to", "rate", "preload", "free_length"}, label)
        bodies = self.bodies_pair(raw, label)
        points = np.array(
            [self.point(raw.get("from"), f"{label}.from"), self.point(raw.get("to"), f"{label}.to")]
        )
        length = float(np.linalg.norm(points[1] - points[0]))
        if length < 1e-6:
            raise self.fail(label, "the two seats coincide; a spring needs a length")
        rate = self.number(raw, "rate", label)
        if ("preload" in raw) == ("free_length" in raw):
            raise self.fail(
                label, "give exactly one of preload (N, in the design position) or free_length (mm)"
            )
        if "preload" in raw:
            preload = self.number(raw, "preload", label, minimum=None)
        else:
            preload = rate * (self.number(raw, "free_length", label) - length)
        return Spring(name, bodies, points, rate, preload)

    def parse_load(self, raw: dict[str, Any], label: str) -> Load:
        name, label = self.element_name(raw, label)
        self.check_keys(raw, {"name", "body", "at", "direction", "input", "force"}, label)
        body = self.string(raw, "body", f"{label}.body")
        if body not in self.body_names:
            raise self.fail(f"{label}.body", f"unknown body {body!r}; the bodies are {self.body_names}")
        point = self.point(raw.get("at"), f"{label}.at")
        if "input" in raw:
            if "force" in raw or "direction" not in raw:
                raise self.fail(label, "a load with an input needs a direction and no force")
            source = raw["input"]
            if source not in self.inputs:
                raise self.fail(
                    f"{label}.input",
                    f"unknown input {source!r}; declare it in [inputs] with its reference value (N)",
                )
            return Load(name, body, point, self.direction(raw["direction"], f"{label}.direction"), source)
        if "force" not in raw or "direction" in raw:
            raise self.fail(label, "give either force = [fx, fy, fz] (N), or direction and input")
        return Load(name, body, point, self.vector(raw["force"], f"{label}.force", limit=MAX_MODEL_NUMBER))

    def parse_suspension(self, raw: Any) -> Any:
        """``[suspension]``: the mechanism file's table, points given as hardpoint names or [x, y, z]."""
        if not isinstance(raw, dict):
            raise self.fail("suspension", "expected a [suspension] table (see docs/suspension.md)")
        table = dict(raw)
        for key in ("wheel_centre", "contact_patch"):
            if key in table:
                table[key] = self.point(table[key], f"suspension.{key}")
        if "spin_axis" in table:
            table["spin_axis"] = self.direction(table["spin_axis"], "suspension.spin_axis")
        try:
            return SuspensionSpec.from_dict(table, self.source)
        except MechanismError as error:
            raise InputError(str(error)) from None

    def parse_fit(self, raw: Any) -> tuple[str, ...]:
        """``[fit] free = [...]``: hardpoint names and ``<element>.<key>`` numeric keys."""
        example = 'e.g. free = ["front_bushing", "bushing_B.radial"]'
        if not isinstance(raw, dict):
            raise self.fail("fit", f"expected a [fit] table with the list of what is free, {example}")
        self.check_keys(raw, {"free"}, "fit")
        free = raw.get("free")
        if not isinstance(free, list) or not all(isinstance(name, str) for name in free):
            raise self.fail("fit.free", f"expected a list of names, {example}; got {free!r}")
        if not free:
            raise self.fail(
                "fit.free", f"nothing is free: name the hardpoints and stiffnesses to fit, {example}"
            )
        elements: dict[str, tuple[str, dict[str, Any]]] = {}
        for section in ("joints", "bushings", "springs", "loads"):
            for table in self.tables(section):
                elements[table["name"]] = (section, table)
        for k, name in enumerate(free):
            label = f"fit.free[{k}]"
            if free.index(name) != k:
                raise self.fail(label, f"{name!r} is named twice; name each parameter once")
            if name in self.hardpoints:
                continue
            element, dot, key = name.rpartition(".")
            if not dot or element not in elements:
                raise self.fail(
                    label,
                    f"unknown name {name!r}: give a hardpoint of [hardpoints] (its 3 coordinates) or "
                    "<element>.<key> for a numeric key of a bushing, spring or load, e.g. bushing_B.radial",
                )
            section, table = elements[element]
            keys = FIT_KEYS.get(section, {})
            if not keys:
                raise self.fail(
                    label,
                    f"{element!r} is an ideal joint: it has no number to fit; free the hardpoint its "
                    "'at' names instead",
                )
            if key not in keys:
                given = table.get(key)
                what = "not a number" if key in table else "not a key of the element"
                raise self.fail(
                    label,
                    f"{name!r}: {key!r} is {what} ({given!r}); the numeric keys of {section} are "
                    f"{sorted(keys)}",
                )
            if key not in table:
                present = [other for other in keys if other in table]
                raise self.fail(
                    label, f"{name!r}: the element gives no {key!r}; it gives {present}: free one of those"
                )
        return tuple(free)

    def parse_identified(
        self,
        raw: dict[str, Any],
        label: str,
        elements: dict[str, IdealJoint | Bushing],
        measured: set[str],
    ) -> IdentifiedJoint:
        name, label = self.element_name(raw, label)
        self.check_keys(raw, {"name", "type", "parts", "location", "axis", "axis2", "guess"}, label)
        kind = raw.get("type")
        if kind not in JOINT_TYPES:
            raise self.fail(
                f"{label}.type", f"unknown joint type {kind!r}; known types are {list(JOINT_TYPES)}"
            )
        parts = raw.get("parts")
        if not isinstance(parts, list) or len(parts) != 2 or not all(p in measured for p in parts):
            raise self.fail(
                f"{label}.parts",
                f"expected two measured bodies [S1, S2] among {sorted(measured)}, got {parts!r}",
            )
        refs: dict[str, str | None] = {}
        for key in ("location", "axis", "axis2"):
            ref = raw.get(key)
            if ref is not None and ref not in elements:
                raise self.fail(f"{label}.{key}", f"{ref!r} is not a joint or bushing of the model")
            if ref is not None and key != "location" and getattr(elements[ref], key, None) is None:
                raise self.fail(f"{label}.{key}", f"{ref!r} has no {key}")
            refs[key] = ref
        if refs["location"] is None:
            raise self.fail(f"{label}.location", "name the joint or bushing that holds the true location")
        guess = self.vector(raw["guess"], f"{label}.guess") if "guess" in raw else None
        return IdentifiedJoint(
            name, kind, (parts[0], parts[1]), refs["location"] or "", refs["axis"], refs["axis2"], guess
        )


def _direct_mechanism(
    joints: tuple[IdealJoint, ...], bushings: tuple[Bushing, ...], measured: set[str]
) -> tuple[IdentifiedJoint, ...]:
    """Without a [[mechanism]] section: every joint and bushing between two measured bodies."""
    out = []
    for joint in joints:
        measured_as = SIM_JOINT_TYPES[joint.type].measured_as
        if set(joint.bodies) <= measured and measured_as is not None:
            out.append(
                IdentifiedJoint(
                    joint.name,
                    measured_as,
                    joint.bodies,
                    joint.name,
                    joint.name if joint.axis is not None else None,
                    joint.name if joint.axis2 is not None else None,
                )
            )
    for bushing in bushings:
        if set(bushing.bodies) <= measured:
            out.append(IdentifiedJoint(bushing.name, BUSHING_MEASURED_AS, bushing.bodies, bushing.name))
    return tuple(out)


def _types_that(flag: str) -> str:
    """``"a universal"``, ``"a revolute or prismatic"``: the simulator's joint types with ``flag``."""
    return "a " + " or ".join(name for name, kind in SIM_JOINT_TYPES.items() if getattr(kind, flag))


class _DerivedParser(_Parser):
    """:class:`_Parser` for :func:`derived_model`: the checks of the structure left out, those of the
    values kept; the tables :func:`derived_model`'s ``memo`` holds parsed once."""

    def __init__(self, data: dict[str, Any], source: str, memo: dict[int, tuple[Any, Any]]) -> None:
        super().__init__(data, source)
        self.memo = memo

    def _memoised(self, table: Any, parse: Any) -> Any:
        """``parse()``, or what it gave for this very ``table`` object before."""
        held = self.memo.get(id(table))
        if held is None or held[0] is not table:
            held = self.memo[id(table)] = (table, parse())
        return held[1]

    def tables(self, key: str) -> list[dict[str, Any]]:
        return self.data.get(key, [])

    def string(self, table: dict[str, Any], key: str, label: str, default: str | None = None) -> str:
        return table.get(key, default)  # type: ignore[return-value]

    def check_keys(self, table: dict[str, Any], allowed: set[str], label: str) -> None:
        pass

    def check_unique(self, names: list[str]) -> None:
        pass

    def element_name(self, table: dict[str, Any], label: str) -> tuple[str, str]:
        name = table["name"]
        return name, f"{label} ({name!r})"

    def bodies_pair(self, table: dict[str, Any], label: str) -> tuple[str, str]:
        pair = table["bodies"]
        return pair[0], pair[1]

    def parse_bodies(self, raw: Any) -> list[Body]:
        return [
            self._memoised(
                table,
                lambda name=name, table=table: super(_DerivedParser, self).parse_bodies({name: table})[0],
            )
            for name, table in raw.items()
        ]

    def parse_fit(self, raw: Any) -> tuple[str, ...]:
        return tuple(raw["free"])

    def parse_identified(
        self,
        raw: dict[str, Any],
        label: str,
        elements: dict[str, IdealJoint | Bushing],
        measured: set[str],
    ) -> IdentifiedJoint:
        return self._memoised(
            raw, lambda: super(_DerivedParser, self).parse_identified(raw, label, elements, measured)
        )
