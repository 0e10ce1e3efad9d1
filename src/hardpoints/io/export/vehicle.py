"""Vehicle data: what the marks cannot give an export (``hardpoints export --vehicle FILE``).

A vehicle-dynamics model needs masses, inertias, radii, spring and damper data, a tyre and a
wheelbase, which no CMM measurement of joints gives. ``hardpoints export --vehicle-template FILE``
writes :func:`vehicle_template`, a TOML file with every value this module knows, each set to its
placeholder and commented; ``--vehicle FILE`` reads the user's copy (:func:`read_vehicle`). A value
the file leaves out is its placeholder, and the export names it in a warning.

Units: hardpoints' own, in the key names (mm, kg, s, N: ``mass_kg``, ``inertia_kg_mm2``,
``rate_n_per_mm``); points in the result's frame (X forward, Y left, Z up), left side. Each writer
converts to its target's units (Chrono: SI, m, kg, N, s) and nothing else does.

Optional keys (``[vehicle] brake_front_fraction`` and ``drive_front_fraction``, the front axle's
shares of the brake and the drive force) have no placeholder: without them a writer leaves out the
members they give (open-kinematics' ``front_brake_bias`` and ``driven_axle``, both optional in its
``VehicleConfig``).

Placeholders: those of a passenger car, taken from the generic vehicle that Chrono::Vehicle ships
(projectchrono/chrono at 7689fbc, ``data/vehicle/generic/suspension/DoubleWishbone.json`` for the
spindle, upright and upper arm, ``MacPhersonStrut.json`` for the lower arm, strut, spring, damper
and axle; bushing damping from ``data/vehicle/hmmwv/suspension/HMMWV_DoubleWishboneFront_bushings.json``),
converted to these units; a 205/55 R16 tyre, a 2600 mm wheelbase. They let a file load and run;
they are not this car's.
"""

from __future__ import annotations

import math
import os
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

from ...errors import InputError

__all__ = ["VEHICLE_KEYS", "VehicleData", "read_vehicle", "vehicle_template"]


@dataclass(frozen=True)
class VehicleKey:
    """One value of the vehicle file: ``[section] name``, its placeholder and what it is."""

    section: str
    name: str
    placeholder: float | tuple[float, ...] | None
    help: str

    @property
    def path(self) -> str:
        return f"{self.section}.{self.name}"

    @property
    def length(self) -> int:
        """0 for a number, else the length of its list."""
        if isinstance(self.placeholder, tuple) or self.name in _VECTORS:
            return 3
        return 0


def _key(section: str, name: str, placeholder, help: str) -> VehicleKey:
    return VehicleKey(section, name, placeholder, help)


#: Every value the vehicle file may give. A placeholder of None is computed from the geometry
#: (a centre of mass at its body's points, a spring's free length at its installed length...).
VEHICLE_KEYS: tuple[VehicleKey, ...] = (
    _key("spindle", "mass_kg", 14.705, "spindle (hub) mass"),
    _key("spindle", "inertia_kg_mm2", (41170.0, 73520.0, 41170.0), "spindle moments of inertia, Ixx Iyy Izz"),
    _key("spindle", "radius_mm", 100.0, "spindle radius (drawing and contact only)"),
    _key("spindle", "width_mm", 60.0, "spindle width (drawing and contact only)"),
    _key("upright", "mass_kg", 19.45, "upright mass"),
    _key("upright", "inertia_kg_mm2", (165600.0, 193400.0, 43670.0), "upright moments of inertia"),
    _key("upright", "products_kg_mm2", (0.0, 0.0, 0.0), "upright products of inertia Ixy Ixz Iyz"),
    _key("upright", "radius_mm", 40.0, "upright radius (drawing only)"),
    _key("upright", "com_mm", None, "upright centre of mass; default: the centroid of its joints"),
    _key("lower_arm", "mass_kg", 5.091, "lower control arm mass"),
    _key("lower_arm", "inertia_kg_mm2", (26900.0, 60580.0, 33770.0), "lower arm moments of inertia"),
    _key("lower_arm", "products_kg_mm2", (0.0, 0.0, 0.0), "lower arm products of inertia"),
    _key("lower_arm", "radius_mm", 20.0, "lower arm radius (drawing only)"),
    _key("lower_arm", "com_mm", None, "lower arm centre of mass; default: the centroid of its three points"),
    _key("upper_arm", "mass_kg", 5.813, "upper control arm mass (double wishbone)"),
    _key("upper_arm", "inertia_kg_mm2", (30000.0, 30000.0, 62760.0), "upper arm moments of inertia"),
    _key("upper_arm", "products_kg_mm2", (0.0, 0.0, 0.0), "upper arm products of inertia"),
    _key("upper_arm", "radius_mm", 20.0, "upper arm radius (drawing only)"),
    _key("upper_arm", "com_mm", None, "upper arm centre of mass; default: the centroid of its three points"),
    _key("strut", "mass_kg", 5.0, "strut (damper body) mass (MacPherson)"),
    _key("strut", "inertia_kg_mm2", (10000.0, 10000.0, 5000.0), "strut moments of inertia"),
    _key("strut", "radius_mm", 20.0, "strut radius (drawing only)"),
    _key("spring", "rate_n_per_mm", 369.149, "spring rate"),
    _key("spring", "free_length_mm", None, "spring free length; default: its installed length (no preload)"),
    _key("spring", "chassis_mm", None, "double wishbone: the spring's chassis mount (not a measured joint)"),
    _key("spring", "arm_mm", None, "double wishbone: the spring's lower-arm mount (not a measured joint)"),
    _key("shock", "damping_n_s_per_mm", 22.459, "damping coefficient"),
    _key("shock", "chassis_mm", None, "double wishbone: the damper's chassis mount"),
    _key("shock", "arm_mm", None, "double wishbone: the damper's lower-arm mount"),
    _key("axle", "inertia_kg_mm2", 400000.0, "axle (half shaft) spin inertia"),
    _key("bushing", "stiffness_linear_n_per_mm", 70000.0, "arm bushing: where not fitted"),
    _key("bushing", "stiffness_rotational_n_mm_per_rad", 1.0e8, "arm bushing: where not fitted"),
    _key("bushing", "dof_stiffness_rotational_n_mm_per_rad", 0.0, "arm bushing, about its pivot axis"),
    _key("bushing", "damping_linear_n_s_per_mm", 35.0, "arm bushing damping (not measured)"),
    _key("bushing", "damping_rotational_n_mm_s_per_rad", 5.0e5, "arm bushing damping (not measured)"),
    _key("wheel", "centre_mm", None, "wheel centre, when the result has no [suspension] table"),
    _key("wheel", "spin_axis", None, "wheel spin axis (unit, outboard), with centre_mm"),
    _key("wheel", "offset_mm", 0.0, "wheel offset ET (inboard +), hub face to wheel centre"),
    _key("tyre", "section_width_mm", 205.0, "tyre section width"),
    _key("tyre", "aspect_ratio", 0.55, "tyre aspect ratio (with [suspension]: the one giving its radius)"),
    _key("tyre", "rim_diameter_in", 16.0, "rim diameter, inches"),
    _key("vehicle", "wheelbase_mm", 2600.0, "wheelbase"),
    _key("vehicle", "cg_mm", (-1300.0, 0.0, 550.0), "centre of gravity (its height matters)"),
    _key("vehicle", "brake_front_fraction", None, "front axle's share of the brake force, 0 to 1 (optional)"),
    _key("vehicle", "drive_front_fraction", None, "front axle's drive share: 1 FWD, 0 RWD (optional)"),
)  # fmt: skip

#: Keys that are a fraction, 0 to 1.
_FRACTIONS = frozenset({"vehicle.brake_front_fraction", "vehicle.drive_front_fraction"})

_BY_PATH = {key.path: key for key in VEHICLE_KEYS}
_VECTORS = {"com_mm", "chassis_mm", "arm_mm", "centre_mm", "spin_axis"}


@dataclass
class VehicleData:
    """The values of a vehicle file, and the placeholders the exports used.

    Attributes
    ----------
    values : dict of str to float or tuple of float
        ``"section.name"`` -> its value, as read (hardpoints' units).
    source : str or None
        The file's path.
    used_placeholders : list of str
        Filled by :meth:`get`: every path that came from its placeholder.
    """

    values: dict[str, float | tuple[float, ...]] = field(default_factory=dict)
    source: str | None = None
    used_placeholders: list[str] = field(default_factory=list)

    def given(self, path: str) -> bool:
        """Whether the file gives ``path``."""
        return path in self.values

    def get(self, path: str, computed=None):
        """The value at ``path``: the file's, else ``computed`` (a placeholder made from the
        geometry), else the table's placeholder; a placeholder's path is recorded."""
        if path in self.values:
            value = self.values[path]
            return np.array(value) if isinstance(value, tuple) else value
        self.used_placeholders.append(path)
        default = computed if computed is not None else _BY_PATH[path].placeholder
        if default is None:
            raise InputError(f"vehicle data: {path} has no placeholder; give it in the --vehicle file")
        return np.array(default, dtype=float) if isinstance(default, tuple | list | np.ndarray) else default

    def placeholder_warning(self, writer: str) -> str | None:
        """One warning naming every placeholder used, or None."""
        if not self.used_placeholders:
            return None
        where = f"the vehicle file {self.source}" if self.source else "no --vehicle file"
        paths = list(dict.fromkeys(self.used_placeholders))
        return (
            f"{writer}: {len(paths)} value(s) the marks cannot give are placeholders of a generic passenger "
            f"car ({where} gives them; hardpoints export --vehicle-template FILE writes one to fill in): "
            + ", ".join(paths)
        )


def read_vehicle(path: str | os.PathLike[str] | None) -> VehicleData:
    """Read a vehicle file (TOML, :func:`vehicle_template`); None: no file, every value a placeholder.

    Raises
    ------
    InputError
        Not TOML, an unknown section or key, a value that is not a finite number (or a list of
        three), naming the file and the key.
    """
    if path is None:
        return VehicleData()
    source = os.fspath(path)
    try:
        with open(source, "rb") as handle:
            data = tomllib.load(handle)
    except OSError as error:
        raise InputError(f"{source}: cannot read the vehicle file: {error.strerror or error}") from None
    except tomllib.TOMLDecodeError as error:
        raise InputError(f"{source}: not a TOML vehicle file: {error}") from None
    return VehicleData(_values(data, source), source)


def _values(data: Mapping, source: str) -> dict[str, float | tuple[float, ...]]:
    values: dict[str, float | tuple[float, ...]] = {}
    sections = {key.section for key in VEHICLE_KEYS}
    for section, table in data.items():
        if section not in sections or not isinstance(table, Mapping):
            raise InputError(
                f"{source}: [{section}] is not a section of a vehicle file; expected one of "
                f"{', '.join(sorted(sections))} (hardpoints export --vehicle-template FILE writes them all)"
            )
        for name, value in table.items():
            path = f"{section}.{name}"
            key = _BY_PATH.get(path)
            if key is None:
                known = ", ".join(k.name for k in VEHICLE_KEYS if k.section == section)
                raise InputError(
                    f"{source}: [{section}] {name}: not a key of a vehicle file; expected {known}"
                )
            values[path] = _number(value, key, source)
    return values


def _number(value, key: VehicleKey, source: str) -> float | tuple[float, ...]:
    n = key.length
    where = f"{source}: [{key.section}] {key.name}"
    if n:
        if not isinstance(value, list) or len(value) != n or not all(_finite(v) for v in value):
            raise InputError(f"{where} = {value!r}: expected a list of {n} finite numbers")
        return tuple(float(v) for v in value)
    if not _finite(value):
        raise InputError(f"{where} = {value!r}: expected a finite number")
    if key.path in _FRACTIONS and not 0.0 <= value <= 1.0:
        raise InputError(f"{where} = {value!r}: expected a fraction, 0 to 1")
    return float(value)


def _finite(value) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool) and math.isfinite(value)


def vehicle_template() -> str:
    """A vehicle file with every key at its placeholder, each commented (TOML)."""
    lines = [
        "# hardpoints vehicle data: what the marks cannot give an export (hardpoints export --vehicle FILE).",
        "# Units: mm, kg, s, N (in the key names); points in the result's frame (X forward, Y left, Z up),",
        "# left side. The Chrono export converts to SI (m, kg, N, s). Every value below is a placeholder of",
        "# a generic passenger car: replace it with this car's, or delete the line to keep the placeholder",
        "# (the export names each placeholder it used). A commented key is computed from the geometry",
        "# unless given, or, marked optional, left out of the export unless given.",
    ]
    section = None
    for key in VEHICLE_KEYS:
        if key.section != section:
            section = key.section
            lines += ["", f"[{section}]"]
        if key.placeholder is None:
            example = "[0.0, 0.0, 0.0]" if key.length else "0.0"
            lines.append(f"# {key.name} = {example}  # {key.help}")
            continue
        value = key.placeholder
        shown = (
            "[" + ", ".join(repr(float(v)) for v in value) + "]" if isinstance(value, tuple) else repr(value)
        )
        lines.append(f"{key.name} = {shown}  # {key.help}")
    return "\n".join(lines) + "\n"
