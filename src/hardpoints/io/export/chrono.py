"""A Chrono::Vehicle suspension JSON file, metres (``hardpoints export --format chrono``).

The members and their nesting are those of the suspension templates that Chrono::Vehicle ships,
``data/vehicle/generic/suspension/MacPhersonStrut.json`` and ``DoubleWishbone.json`` in
projectchrono/chrono (read by ``MacPhersonStrut::Create`` and ``DoubleWishbone::Create``):
locations in metres, for the left side, in the ISO vehicle frame (X forward, Y left, Z up),
relative to the suspension's location in the vehicle file.

- ``MacPhersonStrut`` when the result has a strut top mount (``top_mount``), ``DoubleWishbone``
  when it has an upper arm (``uca_outer``, ``uca_front``, ``uca_rear``).
- The points come from the hardpoints' roles: ``lca_front``, ``lca_rear``, ``lca_outer`` (for two
  lower arms, the midpoint of ``lca_front_outer`` and ``lca_rear_outer``), ``uca_*``,
  ``tierod_inner``, ``tierod_outer``, ``top_mount``. A MacPherson strut's spring and shock run
  from the top mount down the measured strut axis to its point nearest the lower ball joint.
- Every value the measurement cannot give (masses, inertias, radii, spring and damper rates,
  free length, camber and toe, a point not measured) is ``null``, and its path is listed in
  ``"_hardpoints_placeholders"`` (``"Spindle/Mass"``): Chrono cannot run the file until each is
  filled in. Chrono's reader ignores the members starting with ``_``.
- Names (the mechanism's, the reference load case in ``"_hardpoints_notes"``) are JSON strings
  written by :func:`json.dumps` with its default ``ensure_ascii``: a quote, a backslash, a line
  break or any character outside ASCII (U+2028 too) is a JSON escape, so no name can close its
  string or add a member. The member names are fixed.
"""

from __future__ import annotations

import json
from typing import Any

import numpy as np

from ...errors import InputError
from ._points import FRAME, CornerPoints

__all__ = ["chrono_json", "chrono_text"]

_SPINDLE = ("Mass", "COM", "Inertia", "Radius", "Width")
_BODY_MP = ("Mass", "COM", "Inertia", "Radius")  # MacPhersonStrut: diagonal inertia
_BODY_DW = ("Mass", "COM", "Moments of Inertia", "Products of Inertia", "Radius")  # DoubleWishbone


def chrono_text(corner: CornerPoints) -> tuple[str, list[str]]:
    """The suspension of ``corner`` as Chrono::Vehicle JSON text (see :func:`chrono_json`)."""
    data, warnings = chrono_json(corner)
    return json.dumps(data, indent=2) + "\n", warnings


def chrono_json(corner: CornerPoints) -> tuple[dict, list[str]]:
    """The suspension of ``corner`` as a Chrono::Vehicle template (a dict, ready for JSON).

    Raises
    ------
    InputError
        Neither a strut top mount nor an upper control arm: no template fits.
    """
    writer = _Writer(corner)
    if corner.get("top_mount", "strut_top") is not None:
        data = writer.macpherson()
    elif corner.get("uca_outer", "uca_front", "uca_rear") is not None:
        data = writer.double_wishbone()
    else:
        raise InputError(
            "chrono: the result has neither a strut top mount (top_mount: MacPhersonStrut) nor an upper "
            "control arm (uca_outer, uca_front, uca_rear: DoubleWishbone); name the joints with export_name "
            "in the mechanism file (docs/export.md)"
        )
    if writer.placeholders:
        writer.warnings.append(
            f"chrono: {len(writer.placeholders)} values the measurement cannot give are null, listed in "
            f"_hardpoints_placeholders: {', '.join(writer.placeholders)}; fill them in before Chrono reads "
            "the file"
        )
    data["_hardpoints_placeholders"] = writer.placeholders
    return data, writer.warnings


class _Writer:
    def __init__(self, corner: CornerPoints):
        self.corner = corner
        self.placeholders: list[str] = []
        self.warnings: list[str] = []

    def head(self, template: str) -> dict:
        return {
            "Name": f"{self.corner.mechanism} (hardpoints export)",
            "Type": "Suspension",
            "Template": template,
            "_hardpoints_notes": [
                f"locations in metres, left side, frame: {FRAME}; reference load case "
                f"{self.corner.reference_load_case}",
                "Chrono reads them relative to the suspension's location in the vehicle file",
                "every null is a value the measurement cannot give: see _hardpoints_placeholders",
            ],
            "Camber Angle (deg)": self.unknown("Camber Angle (deg)"),
            "Toe Angle (deg)": self.unknown("Toe Angle (deg)"),
        }

    def unknown(self, path: str) -> Any:
        """Record ``path`` as a placeholder; its value, JSON null (None, whatever the member's type)."""
        self.placeholders.append(path)
        return None

    def body(self, name: str, members: tuple[str, ...]) -> dict:
        return {member: self.unknown(f"{name}/{member}") for member in members}

    def point(self, path: str, location: np.ndarray | None, why: str = "") -> list[float] | None:
        if location is None:
            self.warnings.append(f"chrono: {path} is null: {why}")
            return self.unknown(path)
        return [float(v) / 1000.0 for v in location]

    def role(self, path: str, *roles: str) -> list[float] | None:
        point = self.corner.get(*roles)
        if point is None:
            return self.point(path, None, f"no joint is exported as {' or '.join(roles)}")
        return self.point(path, point.location, f"{point.name}: {point.missing}")

    def lower_outer(self, path: str) -> list[float] | None:
        location, where = self.corner.lower_outer()
        if location is not None and "midpoint" in where:
            self.warnings.append(
                f"chrono: {path} is {where}: Chrono's template has one lower arm with one ball joint, the "
                "measured corner two; an approximation"
            )
        return self.point(path, location, where)

    def arm(self, name: str, members: tuple[str, ...], prefix: str) -> dict:
        arm = self.body(name, members)
        arm["Location Chassis Front"] = self.role(f"{name}/Location Chassis Front", f"{prefix}_front")
        arm["Location Chassis Back"] = self.role(f"{name}/Location Chassis Back", f"{prefix}_rear")
        if prefix == "lca":
            arm["Location Upright"] = self.lower_outer(f"{name}/Location Upright")
        else:
            arm["Location Upright"] = self.role(f"{name}/Location Upright", f"{prefix}_outer")
        bushings = []
        for role in (f"{prefix}_front", f"{prefix}_rear"):
            point = self.corner.get(role)
            if role in self.corner.bushings and point is not None and point.location is not None:
                bushings.append((point.location, self.corner.bushings[role]))
        if bushings:
            arm["Bushing Data"] = self.bushing_data(name, bushings)
        return arm

    def bushing_data(self, name: str, bushings: list) -> dict:
        """Chrono's ``"Bushing Data"`` of an arm's chassis joint (a revolute through its front and back
        points) from the fitted bushings at those points, SI units: the constrained translations'
        stiffness is the bushings' radial stiffnesses in parallel, the constrained rotations' their
        conical stiffnesses plus their radial stiffnesses at their lever arms from the joint's
        centre, the free rotation's their torsional stiffnesses; no damping was measured (null)."""
        path = f"{name}/Bushing Data"
        points = np.array([location for location, _ in bushings]) / 1000.0  # m
        centre = points.mean(axis=0)

        def total(key: str, scale: float) -> float | None:
            values = [stiffness[key] for _, stiffness in bushings]
            return None if any(v is None for v in values) else scale * float(sum(values))

        radial = total("radial", 1e3)  # N/mm -> N/m
        conical, torsional = total("conical", 1e-3), total("torsional", 1e-3)  # N*mm/rad -> N*m/rad
        rotational = None
        if radial is not None and conical is not None:
            levers = np.sum((points - centre) ** 2, axis=1)  # m^2
            rotational = conical + float(sum(1e3 * b["radial"] * d for (_, b), d in zip(bushings, levers)))
        dof: dict[str, float | None] = {
            "Stiffness Linear": 0.0,
            "Damping Linear": 0.0,
            "Stiffness Rotational": torsional,
            "Damping Rotational": None,
        }
        data: dict[str, Any] = {
            "Stiffness Linear": radial,
            "Damping Linear": None,
            "Stiffness Rotational": rotational,
            "Damping Rotational": None,
            "DOF": dof,
        }
        for key, value in (*data.items(), *((f"DOF/{k}", v) for k, v in dof.items())):
            if value is None:
                self.unknown(f"{path}/{key}")
        self.warnings.append(
            f"chrono: {path} from the fitted bushings at {len(bushings)} point(s): one linear stiffness "
            "for the joint's three constrained translations (Chrono's form; the radial ones, the axial "
            "stiffness left out), the revolute's linear DOF stiffness 0; an equivalent, not the bushings "
            "one by one"
        )
        return data

    def tierod(self) -> dict:
        return {
            "Location Chassis": self.role("Tierod/Location Chassis", "tierod_inner"),
            "Location Upright": self.role("Tierod/Location Upright", "tierod_outer"),
        }

    def macpherson(self) -> dict:
        data = self.head("MacPhersonStrut")
        data["Spindle"] = self.body("Spindle", _SPINDLE)
        data["Upright"] = self.body("Upright", _BODY_MP)
        data["Control Arm"] = self.arm("Control Arm", _BODY_MP, "lca")
        data["Strut"] = self.body("Strut", ("Mass", "Inertia", "Radius"))
        data["Tierod"] = self.tierod()
        top, low = self.strut_ends()
        data["Spring"] = {
            "Location Chassis": self.point("Spring/Location Chassis", top[0], top[1]),
            "Location Upright": self.point("Spring/Location Upright", low[0], low[1]),
            "Spring Coefficient": self.unknown("Spring/Spring Coefficient"),
            "Free Length": self.unknown("Spring/Free Length"),
        }
        data["Shock"] = {
            "Location Chassis": self.point("Shock/Location Chassis", top[0], top[1]),
            "Location Upright": self.point("Shock/Location Upright", low[0], low[1]),
            "Damping Coefficient": self.unknown("Shock/Damping Coefficient"),
        }
        data["Axle"] = {"Inertia": self.unknown("Axle/Inertia")}
        return data

    def strut_ends(self):
        """(top mount, why) and (the strut axis' point nearest the lower ball joint, why)."""
        mount = self.corner.get("top_mount", "strut_top")
        top = mount.location
        axis = self.corner.axes.get(mount.role)
        outer, where = self.corner.lower_outer()
        if top is None:
            return (None, f"{mount.name}: {mount.missing}"), (None, f"{mount.name}: {mount.missing}")
        if axis is None or outer is None:
            why = "the strut axis is not known" if axis is None else f"no lower ball joint ({where})"
            return (top, ""), (None, why)
        low = top + float(np.dot(outer - top, axis)) * axis
        self.warnings.append(
            "chrono: Spring and Shock run from the top mount down the measured strut axis to its point "
            f"nearest the lower ball joint ({where}); the spring seat is not measured: move Location Upright "
            "along the axis to it, and set Free Length to match"
        )
        return (top, ""), (low, "")

    def double_wishbone(self) -> dict:
        data = self.head("DoubleWishbone")
        data["Spindle"] = self.body("Spindle", _SPINDLE)
        data["Upright"] = self.body("Upright", _BODY_DW)
        data["Upper Control Arm"] = self.arm("Upper Control Arm", _BODY_DW, "uca")
        data["Lower Control Arm"] = self.arm("Lower Control Arm", _BODY_DW, "lca")
        data["Tierod"] = self.tierod()
        why = "the spring and the shock are not joints: their mounts are not identified"
        data["Spring"] = {
            "Location Chassis": self.point("Spring/Location Chassis", None, why),
            "Location Arm": self.point("Spring/Location Arm", None, why),
            "Spring Coefficient": self.unknown("Spring/Spring Coefficient"),
            "Free Length": self.unknown("Spring/Free Length"),
        }
        data["Shock"] = {
            "Location Chassis": self.point("Shock/Location Chassis", None, why),
            "Location Arm": self.point("Shock/Location Arm", None, why),
            "Damping Coefficient": self.unknown("Shock/Damping Coefficient"),
        }
        data["Axle"] = {"Inertia": self.unknown("Axle/Inertia")}
        return data
