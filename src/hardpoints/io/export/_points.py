"""The hardpoints of a result, named and placed for an exporter (``docs/export.md``).

Each joint with a location becomes one named hardpoint; a revolute joint (a wishbone's pivot
axis) becomes two, ``<name>_front`` and ``<name>_rear``, on its axis. A hardpoint's name is, in
order: the joint's ``export_name`` in the mechanism file, the default name of the built-in
layouts (:data:`DEFAULT_NAMES`), else the joint's own name. Names follow Adams/Car: ``hpl_``
(left), ``hpr_`` (right) or ``hps_`` (single, on the centre line) before the part of the name
that says what the point is (its *role*: ``lca_front``, ``tierod_outer``...), which the Chrono
and open-kinematics exporters read.

Frame: the result's, the global frame of the reference load case, taken as the vehicle frame X
forward, Y left, Z up (ISO 8855), the frame of the built-in models. A right-hand corner
(``side="right"``) is mirrored (y -> -y) onto the left for every point named left.
"""

from __future__ import annotations

import re
from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

from ...errors import InputError
from ...joints import JOINT_TYPES

__all__ = [
    "DEFAULT_NAMES",
    "FRAME",
    "PIVOT_HALF_SPACING_MM",
    "STEER_AXIS_TOLERANCE_MM",
    "CornerPoints",
    "Hardpoint",
    "WheelCorner",
    "corner_points",
    "wheel_corner",
]

#: The frame every export states.
FRAME = (
    "the global frame of the reference load case of the result, taken as the vehicle frame X forward, "
    "Y left, Z up (ISO 8855), as the built-in models use; hardpoints does not check it"
)

#: A revolute joint is an axis: its two model points are put this far (mm) either side of the
#: joint's reported point, along the axis. Any two points on the axis give the same kinematics
#: of an ideal pivot; the bushings' true positions along it are not measured.
PIVOT_HALF_SPACING_MM = 100.0

#: Default export names of the joints of the built-in layouts, by (joint name, joint type):
#: ``mcpherson`` (hardpoints simulate), ``double-wishbone`` and the worked example
#: ``examples/pseudo_mcpherson``. A revolute joint's name is the stem of two points.
DEFAULT_NAMES: Mapping[tuple[str, str], str] = {
    # mcpherson: two lower arms, each with a ball joint on the spindle and a bushing on the chassis
    ("front_ball", "spherical"): "hpl_lca_front_outer",
    ("rear_ball", "spherical"): "hpl_lca_rear_outer",
    ("bushing_B", "elastic"): "hpl_lca_front",
    ("bushing_A", "elastic"): "hpl_lca_rear",
    ("strut", "strut"): "hpl_top_mount",
    ("tie_rod_outer", "spherical"): "hpl_tierod_outer",
    ("tie_rod_inner", "spherical_translational"): "hpl_tierod_inner",
    # examples/pseudo_mcpherson: the same layout, other joint names
    ("ball_front", "spherical"): "hpl_lca_front_outer",
    ("ball_rear", "spherical"): "hpl_lca_rear_outer",
    ("bushing_front", "elastic"): "hpl_lca_front",
    ("bushing_rear", "elastic"): "hpl_lca_rear",
    # double-wishbone: revolute wishbone pivots, ball joints on the upright
    ("lower_pivot", "revolute"): "hpl_lca",
    ("upper_pivot", "revolute"): "hpl_uca",
    ("lower_ball", "spherical"): "hpl_lca_outer",
    ("upper_ball", "spherical"): "hpl_uca_outer",
}

_PREFIXES = {"hpl_": "left", "hpr_": "right", "hps_": "single"}


@dataclass(frozen=True)
class Hardpoint:
    """One named point of an export.

    Attributes
    ----------
    name : str
        Full name, with its side prefix (``hpl_lca_front``).
    role : str
        The name without the prefix (``lca_front``).
    symmetry : {"left", "right", "single"}
    joint : str
        The joint it comes from.
    location : ndarray, shape (3,), mm, or None
        In the export's frame (see the module docstring); None when the result has none.
    missing : str or None
        Why ``location`` is None.
    """

    name: str
    role: str
    symmetry: str
    joint: str
    location: np.ndarray | None
    missing: str | None = None


@dataclass
class CornerPoints:
    """Every hardpoint of one corner, and what an exporter must say about them.

    Attributes
    ----------
    mechanism, source, reference_load_case : str
        From the result (``source`` may be None).
    side : {"left", "right"}
        The side of the car the measured corner is on.
    points : list of Hardpoint
    axes : dict of str to ndarray
        Role -> unit axis in the export's frame, for joints with an axis (the strut).
    warnings : list of str
        What the collection could not do: joints without a location, names made up.
    bushings : dict of str to dict
        Role -> the fitted stiffness of the bushing at that hardpoint (``radial``, ``axial`` N/mm,
        ``torsional``, ``conical`` N*mm/rad; None where the fit did not determine it), from a fit
        (:func:`fitted_bushings`); empty without one.
    wheel : WheelCorner or None
        The wheel and the identified steer axis (:func:`wheel_corner`), when the result has them.
    """

    mechanism: str
    source: str | None
    reference_load_case: str
    side: str
    points: list[Hardpoint]
    axes: dict[str, np.ndarray] = field(default_factory=dict)
    warnings: list[str] = field(default_factory=list)
    bushings: dict[str, dict[str, float | None]] = field(default_factory=dict)
    wheel: WheelCorner | None = None

    def get(self, *roles: str) -> Hardpoint | None:
        """The first hardpoint with one of ``roles``, or None."""
        for role in roles:
            for point in self.points:
                if point.role == role:
                    return point
        return None

    def lower_outer(self) -> tuple[np.ndarray | None, str]:
        """The lower arm's outer point (mm) and where it comes from: the lower end of the steer axis.

        ``lca_outer`` when there is one (moved onto the identified steer axis at its own height
        when the result has one). For two lower links (the pseudo-McPherson's ``lca_front_outer``
        and ``lca_rear_outer``), the point of the identified steer axis at the mean height of
        their two ball joints: the one point that keeps the steer axis at the reference (two links
        in 3D are in general skew, so no single ball joint reproduces their motion away from it).
        Without a steer axis (no ``[suspension]`` table), their midpoint, which is not on it.
        """
        single = self.get("lca_outer")
        if single is not None:
            if single.location is None:
                assert single.missing is not None  # a hardpoint without a location says why
                return None, single.missing
            return self.on_steer_axis(single.location, single.name)
        front, rear = self.get("lca_front_outer"), self.get("lca_rear_outer")
        if front is None or rear is None:
            return None, "no joint named lca_outer (or lca_front_outer and lca_rear_outer)"
        if front.location is None or rear.location is None:
            return None, f"{front.name} or {rear.name} has no location"
        mid = 0.5 * (front.location + rear.location)
        if self.wheel is None:
            return mid, (
                f"the midpoint of {front.name} and {rear.name}, which is not on the steer axis (the "
                "result has no [suspension] table, so no identified steer axis): kingpin inclination, "
                "caster, scrub and trail are not kept"
            )
        return self.wheel.at_height(mid[2]), (
            f"the identified steer axis at the mean height of {front.name} and {rear.name} (two links, "
            "in general skew, cannot be one ball joint away from the reference)"
        )

    def on_steer_axis(self, location: np.ndarray, name: str) -> tuple[np.ndarray, str]:
        """``location`` moved horizontally onto the identified steer axis at its own height (mm),
        and what was done; unchanged without a steer axis."""
        if self.wheel is None:
            return location, name
        moved = self.wheel.at_height(location[2])
        shift = float(np.linalg.norm(moved - location))
        if shift <= STEER_AXIS_TOLERANCE_MM:
            return moved, name
        return moved, (
            f"{name} moved {shift:.3g} mm onto the identified steer axis (at its own height), so that "
            "the format's steer axis is the identified one"
        )


#: A point that a format's steer axis runs through is put on the identified steer axis; a move
#: larger than this (mm) is said in a warning.
STEER_AXIS_TOLERANCE_MM = 0.05


@dataclass(frozen=True)
class WheelCorner:
    """What the result's ``[suspension]`` characteristics give an export, in the export's frame.

    Attributes
    ----------
    wheel_centre : ndarray, shape (3,), mm
    spin_axis : ndarray, shape (3,)
        Unit, outboard.
    contact_patch : ndarray, shape (3,), mm
        A point of the ground (the ground is the plane through it normal to Z).
    steer_axis_point : ndarray, shape (3,), mm
    steer_axis_direction : ndarray, shape (3,)
        Unit, pointing up.
    reference : dict of str to float
        The identified kingpin inclination, caster (deg), scrub radius, mechanical trail (mm)...
        (``hardpoints.suspension.REFERENCE_KEYS``).
    axle : str or None
        The ``[suspension]`` table's axle label (``"front"``...).
    """

    wheel_centre: np.ndarray
    spin_axis: np.ndarray
    contact_patch: np.ndarray
    steer_axis_point: np.ndarray
    steer_axis_direction: np.ndarray
    reference: dict[str, float]
    axle: str | None = None

    def at_height(self, z: float) -> np.ndarray:
        """The point of the steer axis at height ``z`` (mm), shape (3,)."""
        p, u = self.steer_axis_point, self.steer_axis_direction
        return p + u * ((z - p[2]) / u[2])


def wheel_corner(result, side: str, warnings: list[str]) -> WheelCorner | None:
    """The wheel and the identified steer axis of ``result`` (its ``[suspension]`` characteristics),
    mirrored onto the left for a right-hand corner; None without them.

    The one place the exports read ``Result.suspension``. Characteristics given in a vehicle frame
    other than the result's (a ``frame`` entry) are not used: the exported points are in the
    result's frame (a warning says so).
    """
    s = result.suspension
    if s is None:
        return None
    frame = s.frame
    if not frame.endswith("the frame of the reference load case"):
        warnings.append(
            "the [suspension] characteristics are in a vehicle frame other than the result's (its frame "
            "entry); the exports are in the result's frame, so they do not use the identified wheel and "
            "steer axis"
        )
        return None
    mirror = np.array([1.0, -1.0, 1.0]) if side == "right" else np.ones(3)  # as the points named left
    direction = np.asarray(s.steer_axis_direction, dtype=float) * mirror
    values = [
        np.asarray(v, dtype=float) * mirror
        for v in (s.wheel_centre_mm, s.spin_axis, s.contact_patch_mm, s.steer_axis_point_mm)
    ]
    if not all(np.isfinite(v).all() for v in (*values, direction)) or abs(direction[2]) < 1e-9:
        warnings.append("the [suspension] steer axis is not a number or is horizontal; not used")
        return None
    wheel, spin, contact, point = values
    direction = direction / np.linalg.norm(direction) * np.sign(direction[2])
    reference = {k: float(v) for k, v in s.reference.items()}
    axle = s.axle
    return WheelCorner(
        wheel,
        spin / np.linalg.norm(spin),
        contact,
        point,
        direction,
        reference,
        None if axle is None else str(axle),
    )


def corner_points(result, mechanism=None, side: str | None = None) -> CornerPoints:
    """Name and place every hardpoint of ``result`` for an exporter.

    Parameters
    ----------
    result : Result
    mechanism : Mechanism, optional
        Its joints' ``export_name`` name the hardpoints.
    side : {"left", "right"}, optional
        The side of the car the measured corner is on; default: from the sign of the median y of
        the joints (Y left: positive is left).

    Raises
    ------
    InputError
        A side that is not left or right; two hardpoints with one name.
    """
    if side is not None and side not in ("left", "right"):
        raise InputError(f"side {side!r}: expected 'left' or 'right'")
    warnings: list[str] = []
    names = _export_names(result, mechanism, warnings)
    ys = [float(j.location[1]) for j in result.joints if _finite(j.location)]
    measured_sign = np.sign(np.median(ys)) if ys else 0.0
    if side is None:
        side = "right" if measured_sign < 0 else "left"
    elif measured_sign != 0 and (measured_sign > 0) != (side == "left"):
        warnings.append(
            f"--side {side}: the joints lie at {'positive' if measured_sign > 0 else 'negative'} y (Y left), "
            f"on the {'left' if measured_sign > 0 else 'right'} of the car; check the side or the frame"
        )
    points: list[Hardpoint] = []
    axes: dict[str, np.ndarray] = {}
    for joint in result.joints:
        full = names[joint.name]
        symmetry, role = _split(full)
        mirror = np.array([1.0, -1.0, 1.0]) if _mirrored(symmetry, side) else np.ones(3)
        location, missing = _location(joint)
        if location is not None:
            location = location * mirror
        axis = joint.axis * mirror if _finite(joint.axis) else None
        if missing is not None:
            warnings.append(f"joint {joint.name!r} ({full}): {missing}; not written as a number")
        elif not joint.well_determined:
            warnings.append(
                f"joint {joint.name!r} ({full}) is not determined by the data (see the result's warnings): "
                "its location is written but is not to be trusted"
            )
        kind = JOINT_TYPES.get(joint.type)
        if kind is not None and kind.pivot:  # an axis: two model points on it
            points += _pivot_pair(joint.name, full, symmetry, role, location, axis, missing, warnings)
            continue
        points.append(Hardpoint(full, role, symmetry, joint.name, location, missing))
        if axis is not None:
            axes[role] = axis
    _check_unique(points, mechanism)
    wheel = wheel_corner(result, side, warnings)
    return CornerPoints(
        result.mechanism, result.source, result.reference_load_case, side, points, axes, warnings, {}, wheel
    )


def _export_names(result, mechanism, warnings: list[str]) -> dict[str, str]:
    given = {}
    if mechanism is not None:
        in_result = {j.name for j in result.joints}
        for spec in mechanism.joints:
            if spec.name not in in_result:
                warnings.append(
                    f"{mechanism.source or 'the mechanism'}: joint {spec.name!r} is not in the result; "
                    "its export_name is not used"
                )
            elif spec.export_name is not None:
                _check_hardpoint_name(spec.name, spec.export_name, mechanism)
                given[spec.name] = spec.export_name
    names = {}
    for joint in result.joints:
        if joint.name in given:
            names[joint.name] = given[joint.name]
        elif (joint.name, joint.type) in DEFAULT_NAMES:
            names[joint.name] = DEFAULT_NAMES[(joint.name, joint.type)]
        else:
            plain = re.sub(r"\W", "_", joint.name, flags=re.ASCII)
            plain = plain if plain and not plain[0].isdigit() else f"j_{plain}"
            names[joint.name] = plain
            if plain != joint.name:
                warnings.append(
                    f"joint {joint.name!r}: not a plain identifier, exported as {plain!r}; give it an "
                    "export_name in the mechanism file"
                )
    return names


def _check_hardpoint_name(joint: str, name: object, mechanism) -> None:
    """Refuse an ``export_name`` that is not a hardpoint name: ASCII letters, digits and ``_``, not
    starting with a digit. Every export writes it as is (a TeimOrbit row, a YAML key), so nothing
    else may reach it: a line break there would forge a row, a quote would close its string."""
    if isinstance(name, str) and name.isascii() and name.isidentifier():
        return
    where = getattr(mechanism, "source", None) or "the mechanism"
    if not isinstance(name, str) or not name:
        bad = f"{name!r} is not a name"
    else:
        ch = next((c for c in name if not (c.isascii() and (c.isalnum() or c == "_"))), name[0])
        bad = f"the character {ch!r} (U+{ord(ch):04X}) cannot be in a hardpoint name"
    raise InputError(
        f"{where}: joint {joint!r}: export_name {name!r}: {bad}; use ASCII letters, digits and _, not "
        'starting with a digit (export_name = "hpl_lca_front")'
    )


def _split(name: str) -> tuple[str, str]:
    for prefix, symmetry in _PREFIXES.items():
        if name.startswith(prefix) and len(name) > len(prefix):
            return symmetry, name[len(prefix) :]
    return "left", name


def _mirrored(symmetry: str, side: str) -> bool:
    return (symmetry == "left" and side == "right") or (symmetry == "right" and side == "left")


def _finite(vector) -> bool:
    return vector is not None and bool(np.isfinite(np.asarray(vector, dtype=float)).all())


def _location(joint) -> tuple[np.ndarray | None, str | None]:
    if joint.location is None:
        return None, f"a {joint.type} joint has no location"
    if not _finite(joint.location):
        return None, "its location is not a number (NaN): the data did not give it"
    return np.asarray(joint.location, dtype=float), None


def _pivot_pair(name, full, symmetry, role, location, axis, missing, warnings) -> list[Hardpoint]:
    """A revolute joint: two points on its axis, the front one first (larger x)."""
    if missing is None and axis is None:
        missing = "its axis is not a number (NaN)"
        warnings.append(f"joint {name!r} ({full}): {missing}; not written as a number")
    if missing is not None:
        return [
            Hardpoint(f"{full}_{end}", f"{role}_{end}", symmetry, name, None, missing)
            for end in ("front", "rear")
        ]
    a = location + PIVOT_HALF_SPACING_MM * axis
    b = location - PIVOT_HALF_SPACING_MM * axis
    front, rear = (a, b) if a[0] >= b[0] else (b, a)
    warnings.append(
        f"joint {name!r} is a pivot axis: {full}_front and {full}_rear are put on it "
        f"{2 * PIVOT_HALF_SPACING_MM:g} mm apart about the point found; the bushings' positions along the "
        "axis are not measured (an ideal pivot's kinematics do not depend on them)"
    )
    return [
        Hardpoint(f"{full}_front", f"{role}_front", symmetry, name, front),
        Hardpoint(f"{full}_rear", f"{role}_rear", symmetry, name, rear),
    ]


def _check_unique(points: list[Hardpoint], mechanism) -> None:
    seen: dict[str, str] = {}
    for point in points:
        key = point.role if point.symmetry != "single" else f"single:{point.role}"
        if key in seen and seen[key] != point.joint:
            where = mechanism.source if mechanism is not None and mechanism.source else "the mechanism"
            raise InputError(
                f"{where}: joints {seen[key]!r} and {point.joint!r} are both exported as {point.name!r}; "
                "give each joint its own export_name"
            )
        seen[key] = point.joint


#: The stiffnesses of a bushing that a fit may give, as ``<element>.<key>`` parameters.
BUSHING_KEYS = ("radial", "axial", "torsional", "conical")


def fitted_bushings(corner: CornerPoints, fit: dict) -> dict[str, dict[str, float | None]]:
    """Role -> the fitted stiffness of the bushing at each hardpoint of ``corner``.

    A hardpoint's joint is matched by name to a joint of the fit (``fit["joints"]``, the same
    mechanism) whose ``model_element`` is a bushing with fitted parameters ``<element>.radial``,
    ...; a key the fit did not free, or did not determine, is None.
    """
    elements = {j["name"]: j.get("model_element") for j in fit.get("joints", [])}
    values = {
        p["name"]: (float(p["value"]) if p.get("determined") and p.get("value") is not None else None)
        for p in fit.get("parameters", [])
    }
    out: dict[str, dict[str, float | None]] = {}
    for point in corner.points:
        element = elements.get(point.joint)
        if element is None or not any(f"{element}.{key}" in values for key in BUSHING_KEYS):
            continue
        out[point.role] = {key: values.get(f"{element}.{key}") for key in BUSHING_KEYS}
    return out
