"""A Chrono::Vehicle suspension JSON file, SI units (``hardpoints export --format chrono``).

Written for the loaders of projectchrono/chrono at commit 7689fbc (``docs/export.md``):
``MacPhersonStrut::Create`` and ``DoubleWishbone::Create`` in
``src/chrono_vehicle/wheeled_vehicle/suspension/``, which read every number with ``GetDouble()``
and every point or inertia with ``ReadVectorJSON`` (an array of three numbers), the spring and the
shock with ``ReadTSDAFunctorJSON`` and ``"Bushing Data"`` with ``ReadBushingDataJSON``
(``src/chrono/input_output/ChUtilsJSON.cpp``). So every member they read is written, with that
type; nothing is ``null``. The members they treat as optional and that the marks cannot give
(``"Camber Angle (deg)"``, ``"Toe Angle (deg)"``, the tie rod's mass) are left out.

Units: Chrono's JSON is SI (m, kg, N, s); hardpoints works in mm. The conversion is made here and
nowhere else: a location in mm times 1e-3, an inertia in kg*mm^2 times 1e-6, a rate in N/mm times
1e3, a rotational stiffness in N*mm/rad times 1e-3. Locations are for the left side, in the ISO
vehicle frame (X forward, Y left, Z up), relative to the suspension's location in the vehicle file.

- ``MacPhersonStrut`` when the result has a strut top mount (``top_mount``), ``DoubleWishbone``
  when it has an upper arm (``uca_outer``, ``uca_front``, ``uca_rear``).
- The steer axis survives: Chrono steers a MacPherson about the line from the control arm's
  ``Location Upright`` to the strut's top (``Spring/Location Chassis``, its universal joint), a
  double wishbone about the line through its two ball joints. With the result's ``[suspension]``
  characteristics, these points are put on the identified steer axis (:meth:`CornerPoints.lower_outer`,
  :meth:`CornerPoints.on_steer_axis`); every move is a warning.
- Values the marks cannot give (masses, inertias, radii, spring and damper data, a double
  wishbone's spring and damper mounts) come from the vehicle file (:mod:`.vehicle`), else from its
  placeholders, each named in a warning and listed in ``"_hardpoints_placeholders"``, a member the
  loaders do not read. The spindle's centre of mass is the wheel centre.
- Text (the mechanism's name, the reference load case) goes through :func:`json.dumps` with its
  default ``ensure_ascii``: a quote, a backslash, a line break, U+2028 are JSON escapes, so no
  name can close its string or add a member.
"""

from __future__ import annotations

import json
from typing import Any

import numpy as np

from ...errors import InputError
from ._points import FRAME, CornerPoints
from .vehicle import VehicleData

__all__ = ["chrono_json", "chrono_text"]

_M_PER_MM = 1e-3
_KG_M2_PER_KG_MM2 = 1e-6
_N_PER_M_PER_N_PER_MM = 1e3  # N/mm -> N/m, and N*s/mm -> N*s/m
_NM_PER_NMM = 1e-3  # N*mm/rad -> N*m/rad, and N*mm*s/rad -> N*m*s/rad


def chrono_text(corner: CornerPoints, vehicle: VehicleData | None = None) -> tuple[str, list[str]]:
    """The suspension of ``corner`` as Chrono::Vehicle JSON text (see :func:`chrono_json`)."""
    data, warnings = chrono_json(corner, vehicle)
    return json.dumps(data, indent=2) + "\n", warnings


def chrono_json(corner: CornerPoints, vehicle: VehicleData | None = None) -> tuple[dict, list[str]]:
    """The suspension of ``corner`` as a Chrono::Vehicle template (a dict, ready for JSON).

    Parameters
    ----------
    corner : CornerPoints
    vehicle : VehicleData, optional
        The values the marks cannot give; default: every one a placeholder.

    Raises
    ------
    InputError
        Neither a strut top mount nor an upper control arm (no template fits); a point the loader
        reads that the result does not give (a joint without a location, no wheel centre).
    """
    writer = _Writer(corner, vehicle if vehicle is not None else VehicleData())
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
    said = writer.vehicle.placeholder_warning("chrono")
    if said:
        writer.warnings.append(said)
    data["_hardpoints_placeholders"] = list(dict.fromkeys(writer.vehicle.used_placeholders))
    return data, writer.warnings


def _m(location_mm: np.ndarray) -> list[float]:
    return [float(v) * _M_PER_MM for v in location_mm]


class _Writer:
    def __init__(self, corner: CornerPoints, vehicle: VehicleData):
        self.corner = corner
        self.vehicle = vehicle
        self.warnings: list[str] = []

    # ------------------------------------------------------------------ points (mm)
    def point(self, path: str, *roles: str) -> np.ndarray:
        """A measured hardpoint (mm); an error when the result does not give it."""
        point = self.corner.get(*roles)
        if point is None:
            raise InputError(
                f"chrono: {path}: no joint is exported as {' or '.join(roles)}, and Chrono reads a point "
                "there; "
                "name the joint with export_name in the mechanism file (docs/export.md)"
            )
        if point.location is None:
            raise InputError(
                f"chrono: {path}: {point.name} (joint {point.joint!r}) has no location: {point.missing}"
            )
        return point.location

    def lower_ball(self, path: str) -> np.ndarray:
        location, where = self.corner.lower_outer()
        if location is None:
            raise InputError(f"chrono: {path}: {where}")
        self.say(path, where, self.corner.get("lca_outer"))
        return location

    def say(self, path: str, where: str, point) -> None:
        """Warn when a point is not the measured joint as it is."""
        if point is None or where != point.name:
            self.warnings.append(f"chrono: {path} is {where}")

    def wheel_centre(self) -> np.ndarray:
        if self.corner.wheel is not None:
            return self.corner.wheel.wheel_centre
        if self.vehicle.given("wheel.centre_mm"):
            return self.vehicle.get("wheel.centre_mm")
        raise InputError(
            "chrono: Spindle/COM: the wheel centre is not known: give a [suspension] table (wheel_centre, "
            "spin_axis) in the mechanism file before identify, or [wheel] centre_mm in the --vehicle file"
        )

    # ------------------------------------------------------------------ members
    def head(self, template: str) -> dict:
        return {
            "Name": f"{self.corner.mechanism} (hardpoints export)",
            "Type": "Suspension",
            "Template": template,
            "_hardpoints_notes": [
                "SI units as Chrono reads them (m, kg, N, s), converted from hardpoints' mm by the export",
                f"locations for the left side, frame: {FRAME}; "
                f"reference load case {self.corner.reference_load_case}",
                "Chrono reads them relative to the suspension's location in the vehicle file",
                "every value in _hardpoints_placeholders is a generic passenger car's, not this car's",
            ],
        }

    def body(self, section: str, moments: str = "Inertia", products: bool = False, com=None) -> dict:
        v = self.vehicle
        data: dict[str, Any] = {"Mass": float(v.get(f"{section}.mass_kg"))}
        if com is not None:
            data["COM"] = _m(com)
        data[moments] = [float(x) * _KG_M2_PER_KG_MM2 for x in v.get(f"{section}.inertia_kg_mm2")]
        if products:
            data["Products of Inertia"] = [
                float(x) * _KG_M2_PER_KG_MM2 for x in v.get(f"{section}.products_kg_mm2")
            ]
        data["Radius"] = float(v.get(f"{section}.radius_mm")) * _M_PER_MM
        return data

    def spindle(self) -> dict:
        v = self.vehicle
        return {
            "Mass": float(v.get("spindle.mass_kg")),
            "COM": _m(self.wheel_centre()),
            "Inertia": [float(x) * _KG_M2_PER_KG_MM2 for x in v.get("spindle.inertia_kg_mm2")],
            "Radius": float(v.get("spindle.radius_mm")) * _M_PER_MM,
            "Width": float(v.get("spindle.width_mm")) * _M_PER_MM,
        }

    def arm(self, name: str, section: str, prefix: str, outer: np.ndarray, dw: bool) -> dict:
        front = self.point(f"{name}/Location Chassis Front", f"{prefix}_front")
        rear = self.point(f"{name}/Location Chassis Back", f"{prefix}_rear")
        com = self.vehicle.get(f"{section}.com_mm", (front + rear + outer) / 3.0)
        arm = self.body(section, "Moments of Inertia" if dw else "Inertia", dw, com)
        arm["Location Chassis Front"] = _m(front)
        arm["Location Chassis Back"] = _m(rear)
        arm["Location Upright"] = _m(outer)
        if any(role in self.corner.bushings for role in (f"{prefix}_front", f"{prefix}_rear")):
            arm["Bushing Data"] = self.bushing_data(name, prefix)
        return arm

    def bushing_data(self, name: str, prefix: str) -> dict:
        """Chrono's ``"Bushing Data"`` of an arm's chassis joint (a revolute through its front and back
        points) from the fitted bushings at those points, SI units: the constrained translations'
        stiffness is the bushings' radial stiffnesses in parallel, the constrained rotations' their
        conical stiffnesses plus their radial stiffnesses at their lever arms from the joint's
        centre, the free rotation's their torsional stiffnesses. A stiffness the fit did not
        determine, and every damping (not measured), from the vehicle file or its placeholder."""
        path = f"{name}/Bushing Data"
        bushings = []
        for role in (f"{prefix}_front", f"{prefix}_rear"):
            point = self.corner.get(role)
            if role in self.corner.bushings and point is not None and point.location is not None:
                bushings.append((point.location * _M_PER_MM, self.corner.bushings[role]))
        points = np.array([location for location, _ in bushings])  # m
        centre = points.mean(axis=0)

        def total(key: str) -> float | None:
            values = [stiffness[key] for _, stiffness in bushings]
            return None if any(v is None for v in values) else float(sum(values))  # type: ignore[arg-type]

        radial, conical, torsional = total("radial"), total("conical"), total("torsional")  # N/mm, N*mm/rad
        v = self.vehicle
        fitted = []
        if radial is None:
            linear = float(v.get("bushing.stiffness_linear_n_per_mm")) * _N_PER_M_PER_N_PER_MM
        else:
            linear = radial * _N_PER_M_PER_N_PER_MM
            fitted.append("Stiffness Linear")
        if radial is None or conical is None:
            rotational = float(v.get("bushing.stiffness_rotational_n_mm_per_rad")) * _NM_PER_NMM
        else:
            levers = np.sum((points - centre) ** 2, axis=1)  # m^2
            rotational = conical * _NM_PER_NMM + float(
                sum(b["radial"] * _N_PER_M_PER_N_PER_MM * d for (_, b), d in zip(bushings, levers))  # type: ignore[operator]
            )
            fitted.append("Stiffness Rotational")
        if torsional is None:
            free_rotation = float(v.get("bushing.dof_stiffness_rotational_n_mm_per_rad")) * _NM_PER_NMM
        else:
            free_rotation = torsional * _NM_PER_NMM
            fitted.append("DOF/Stiffness Rotational")
        damping_linear = float(v.get("bushing.damping_linear_n_s_per_mm")) * _N_PER_M_PER_N_PER_MM
        damping_rotational = float(v.get("bushing.damping_rotational_n_mm_s_per_rad")) * _NM_PER_NMM
        self.warnings.append(
            f"chrono: {path} from the fitted bushings at {len(bushings)} point(s) "
            f"({', '.join(fitted) or 'no stiffness determined by the fit'}): one linear stiffness for the "
            "joint's three constrained translations (Chrono's form; the radial ones, the axial "
            "stiffness left out), the revolute's linear DOF stiffness 0; an equivalent, not the "
            "bushings one by one"
        )
        return {
            "Stiffness Linear": linear,
            "Damping Linear": damping_linear,
            "Stiffness Rotational": rotational,
            "Damping Rotational": damping_rotational,
            "DOF": {
                "Stiffness Linear": 0.0,
                "Damping Linear": 0.0,
                "Stiffness Rotational": free_rotation,
                "Damping Rotational": damping_rotational,
            },
        }

    def tierod(self) -> dict:
        return {
            "Location Chassis": _m(self.point("Tierod/Location Chassis", "tierod_inner")),
            "Location Upright": _m(self.point("Tierod/Location Upright", "tierod_outer")),
        }

    def spring_shock(self, chassis: np.ndarray, lower: np.ndarray, lower_key: str) -> tuple[dict, dict]:
        v = self.vehicle
        installed = float(np.linalg.norm(chassis - lower))
        spring = {
            "Location Chassis": _m(chassis),
            lower_key: _m(lower),
            "Spring Coefficient": float(v.get("spring.rate_n_per_mm")) * _N_PER_M_PER_N_PER_MM,
            "Free Length": float(v.get("spring.free_length_mm", installed)) * _M_PER_MM,
        }
        shock = {
            "Location Chassis": _m(chassis),
            lower_key: _m(lower),
            "Damping Coefficient": float(v.get("shock.damping_n_s_per_mm")) * _N_PER_M_PER_N_PER_MM,
        }
        return spring, shock

    def macpherson(self) -> dict:
        data = self.head("MacPhersonStrut")
        lower = self.lower_ball("Control Arm/Location Upright")
        mount = self.corner.get("top_mount", "strut_top")
        assert mount is not None  # chrono_json chose this template for it
        top_measured = self.point("Spring/Location Chassis", mount.role)
        top, where = self.corner.on_steer_axis(top_measured, mount.name)
        self.say("Spring/Location Chassis (the strut's top, its universal joint)", where, mount)
        axis = self.corner.axes.get(mount.role)
        if axis is None:
            raise InputError(
                f"chrono: {mount.name} (joint {mount.joint!r}) has no strut axis; Chrono needs one"
            )
        seat = top + float(np.dot(lower - top, axis)) * axis  # the strut axis' point nearest the lower ball
        self.warnings.append(
            "chrono: Spring and Shock run from the strut's top down the measured strut axis to its point "
            "nearest the lower ball joint; the spring seat is not measured: move Location Upright along the "
            "axis to it, and set [spring] free_length_mm in the vehicle file to match"
        )
        tierod_outer = self.point("Tierod/Location Upright", "tierod_outer")
        upright_com = self.vehicle.get("upright.com_mm", (lower + seat + tierod_outer) / 3.0)
        data["Spindle"] = self.spindle()
        data["Upright"] = self.body("upright", com=upright_com)
        data["Control Arm"] = self.arm("Control Arm", "lower_arm", "lca", lower, dw=False)
        data["Strut"] = self.body("strut")
        data["Tierod"] = self.tierod()
        data["Spring"], data["Shock"] = self.spring_shock(top, seat, "Location Upright")
        data["Axle"] = {"Inertia": float(self.vehicle.get("axle.inertia_kg_mm2")) * _KG_M2_PER_KG_MM2}
        return data

    def double_wishbone(self) -> dict:
        data = self.head("DoubleWishbone")
        lower = self.lower_ball("Lower Control Arm/Location Upright")
        upper_point = self.point("Upper Control Arm/Location Upright", "uca_outer")
        upper_hp = self.corner.get("uca_outer")
        upper, where = self.corner.on_steer_axis(upper_point, upper_hp.name if upper_hp else "uca_outer")
        self.say("Upper Control Arm/Location Upright", where, upper_hp)
        tierod_outer = self.point("Tierod/Location Upright", "tierod_outer")
        upright_com = self.vehicle.get("upright.com_mm", (lower + upper + tierod_outer) / 3.0)
        data["Spindle"] = self.spindle()
        data["Upright"] = self.body("upright", "Moments of Inertia", True, upright_com)
        data["Upper Control Arm"] = self.arm("Upper Control Arm", "upper_arm", "uca", upper, dw=True)
        data["Lower Control Arm"] = self.arm("Lower Control Arm", "lower_arm", "lca", lower, dw=True)
        data["Tierod"] = self.tierod()
        path = "Spring/Location Arm"
        inner = 0.5 * (self.point(path, "lca_front") + self.point(path, "lca_rear"))
        arm_mount = inner + 0.6 * (lower - inner)  # on the lower arm, 60 % of the way out
        chassis_mount = arm_mount + np.array([0.0, 0.0, 300.0])  # 300 mm above it
        spring_arm = self.vehicle.get("spring.arm_mm", arm_mount)
        spring_chassis = self.vehicle.get("spring.chassis_mm", chassis_mount)
        shock_arm = self.vehicle.get("shock.arm_mm", arm_mount)
        shock_chassis = self.vehicle.get("shock.chassis_mm", chassis_mount)
        data["Spring"], _ = self.spring_shock(spring_chassis, spring_arm, "Location Arm")
        _, data["Shock"] = self.spring_shock(shock_chassis, shock_arm, "Location Arm")
        data["Axle"] = {"Inertia": float(self.vehicle.get("axle.inertia_kg_mm2")) * _KG_M2_PER_KG_MM2}
        return data
