"""An open-kinematics corner geometry: YAML, mm (``hardpoints export --format open-kinematics``).

open-kinematics (github.com/nickmccleery/open-kinematics, experimental) reads a corner with
``load_geometry`` (``src/kinematics/cli/io/loaders.py``) into the pydantic models of
``src/kinematics/core/schema/geometry.py`` and ``config.py``; written for its commit 3cfc66a
(``docs/export.md`` gives the rules, ``tests/io/test_export_conformance.py`` encodes them):

- ``type`` (``macpherson`` when the result has a strut top mount, else ``double_wishbone``),
  ``name``, ``version``, ``units: millimeters`` (its ``Units`` enum, lower case), ``side: left``;
  no other top-level key (the models forbid extras).
- ``hardpoints``: its point names (the lower-case names of its ``PointID``) to ``{x, y, z}`` in mm,
  every one a number (a ``null`` point is refused). The steer axis survives: open-kinematics steers
  a MacPherson about ``lower_wishbone_outboard`` -> ``strut_top``, a double wishbone about the two
  ball joints; with the result's ``[suspension]`` characteristics those points are put on the
  identified steer axis (for two lower links, :meth:`CornerPoints.lower_outer`), and
  ``strut_bottom`` on the line between them (its loader refuses it 1 mm off). ``axle_outboard`` is
  the wheel's hub face (the wheel centre moved outboard by the wheel offset), ``axle_inboard``
  100 mm inboard along the spin axis.
- ``config`` (required): the steering (``rack`` when a tie rod's inner joint is measured), the wheel
  offset, the tyre, the centre of gravity, the wheelbase, and ``axle_position`` when the
  ``[suspension]`` table names a front or rear axle, from the vehicle file (:mod:`.vehicle`) or
  its placeholders, each named in a warning. Its contact patch is the wheel centre moved down the
  wheel plane by the tyre's nominal radius: without a given aspect ratio, the one that puts it on
  the ``[suspension]`` ground.
- A double wishbone also needs ``actuation`` and ``spring``: ``direct`` on the lower wishbone and
  ``none`` (the spring's mounts are not joints, so not measured).
- Text (the mechanism's name) is a double-quoted YAML scalar written by :func:`_string`, the
  comments by :func:`_comment`: printable ASCII only, every other character a YAML escape
  (:func:`~._escape.escape_ascii`), so a line break in ``source``, a load-case label or a joint
  name cannot start a forged key.
"""

from __future__ import annotations

import numpy as np

from ...errors import InputError
from ._escape import escape_ascii
from ._points import FRAME, CornerPoints
from .vehicle import VehicleData

__all__ = ["open_kinematics_text"]

#: open-kinematics point -> the hardpoint roles that give it (the measured joints).
_POINTS = {
    "lower_wishbone_inboard_front": ("lca_front",),
    "lower_wishbone_inboard_rear": ("lca_rear",),
    "upper_wishbone_inboard_front": ("uca_front",),
    "upper_wishbone_inboard_rear": ("uca_rear",),
    "trackrod_inboard": ("tierod_inner",),
    "trackrod_outboard": ("tierod_outer",),
}
#: Where ``axle_inboard`` is put: this far (mm) inboard of ``axle_outboard`` along the spin axis.
AXLE_LENGTH_MM = 100.0
#: ``strut_bottom``: this fraction of the way from ``lower_wishbone_outboard`` to ``strut_top``.
STRUT_BOTTOM_FRACTION = 0.4
_MM_PER_INCH = 25.4


def open_kinematics_text(corner: CornerPoints, vehicle: VehicleData | None = None) -> tuple[str, list[str]]:
    """The corner as open-kinematics geometry YAML.

    Returns
    -------
    text : str
    warnings : list of str
        Points moved onto the steer axis, placeholders, the joints left out.

    Raises
    ------
    InputError
        A point open-kinematics requires that the result does not give (a joint without a location,
        no wheel centre).
    """
    vehicle = vehicle if vehicle is not None else VehicleData()
    warnings: list[str] = []
    kind = "macpherson" if corner.get("top_mount", "strut_top") is not None else "double_wishbone"
    used = {"lca_outer", "lca_front_outer", "lca_rear_outer"}
    points: dict[str, np.ndarray] = {}
    for name, roles in _POINTS.items():
        if kind == "macpherson" and name.startswith("upper"):
            continue
        points[name] = _measured(corner, name, roles)
        used |= set(roles)
    lower, where = corner.lower_outer()
    if lower is None:
        raise InputError(f"open-kinematics: lower_wishbone_outboard: {where}")
    _say(warnings, "lower_wishbone_outboard", where, corner.get("lca_outer"))
    points["lower_wishbone_outboard"] = lower
    if kind == "macpherson":
        mount = corner.get("top_mount", "strut_top")
        assert mount is not None
        top, where = corner.on_steer_axis(_measured(corner, "strut_top", (mount.role,)), mount.name)
        _say(warnings, "strut_top", where, mount)
        points["strut_top"] = top
        points["strut_bottom"] = lower + STRUT_BOTTOM_FRACTION * (top - lower)
        warnings.append(
            "open-kinematics: strut_bottom (the strut's clamp, not a joint) is put on the line from "
            f"lower_wishbone_outboard to strut_top, {STRUT_BOTTOM_FRACTION:g} of the way up: open-kinematics "
            "takes the strut axis as the steer axis"
        )
        used.add(mount.role)
    else:
        upper_hp = corner.get("uca_outer")
        upper, where = corner.on_steer_axis(
            _measured(corner, "upper_wishbone_outboard", ("uca_outer",)), "uca_outer"
        )
        _say(warnings, "upper_wishbone_outboard", where, upper_hp)
        points["upper_wishbone_outboard"] = upper
        used |= {"uca_outer", "uca_front", "uca_rear"}
    centre, spin = _wheel(corner, vehicle)
    offset = float(vehicle.get("wheel.offset_mm"))
    points["axle_outboard"] = centre + offset * spin  # its wheel centre: axle_outboard - offset * spin
    points["axle_inboard"] = points["axle_outboard"] - AXLE_LENGTH_MM * spin
    config = _config(corner, vehicle, centre, spin, warnings)
    source = corner.source or "a result"
    lines = [
        _comment(f"open-kinematics corner geometry, written by hardpoints export from {source}"),
        _comment(f"mm; frame: {FRAME}; reference load case {corner.reference_load_case}"),
        _comment("axle_*, strut_bottom and config are not measured: see the export's warnings"),
        f"type: {kind}",
        f"name: {_string(corner.mechanism)}",
        'version: "0.0.1"',
        "units: millimeters",
        "side: left",
    ]
    if kind == "double_wishbone":
        lines += ["actuation: {type: direct, mount: lower_wishbone}", "spring: {type: none}"]
    lines.append("hardpoints:")
    lines += [f"  {name}: {_xyz(location)}" for name, location in points.items()]
    lines += config
    left_out = [p for p in corner.points if p.role not in used]
    if left_out:
        lines.append(_comment("hardpoints with no open-kinematics point (mm):"))
        for p in left_out:
            shown = "no location" if p.location is None else ", ".join(repr(float(v)) for v in p.location)
            lines.append(_comment(f"  {p.name} (joint {p.joint}): {shown}"))
        warnings.append(
            "open-kinematics: no point for "
            + ", ".join(f"{p.name} (joint {p.joint!r})" for p in left_out)
            + "; listed in comments at the end of the file"
        )
    said = vehicle.placeholder_warning("open-kinematics")
    if said:
        warnings.append(said)
    return "\n".join(lines) + "\n", warnings


def _measured(corner: CornerPoints, name: str, roles: tuple[str, ...]) -> np.ndarray:
    point = corner.get(*roles)
    if point is None:
        raise InputError(
            f"open-kinematics: {name}: no joint is exported as {' or '.join(roles)}, and open-kinematics "
            "requires the point; name the joint with export_name in the mechanism file (docs/export.md)"
        )
    if point.location is None:
        raise InputError(
            f"open-kinematics: {name}: {point.name} (joint {point.joint!r}) has no location: {point.missing}"
        )
    return point.location


def _say(warnings: list[str], name: str, where: str, point) -> None:
    if point is None or where != point.name:
        warnings.append(f"open-kinematics: {name} is {where}")


def _wheel(corner: CornerPoints, vehicle: VehicleData) -> tuple[np.ndarray, np.ndarray]:
    if corner.wheel is not None:
        return corner.wheel.wheel_centre, corner.wheel.spin_axis
    if vehicle.given("wheel.centre_mm") and vehicle.given("wheel.spin_axis"):
        spin = np.asarray(vehicle.get("wheel.spin_axis"), dtype=float)
        return np.asarray(vehicle.get("wheel.centre_mm"), dtype=float), spin / np.linalg.norm(spin)
    raise InputError(
        "open-kinematics: axle_inboard, axle_outboard: the wheel is not known: give a [suspension] table "
        "(wheel_centre, spin_axis) in the mechanism file before identify, or [wheel] centre_mm and "
        "spin_axis in the --vehicle file"
    )


def _config(corner, vehicle: VehicleData, centre, spin, warnings: list[str]) -> list[str]:
    width = float(vehicle.get("tyre.section_width_mm"))
    rim = float(vehicle.get("tyre.rim_diameter_in"))
    if vehicle.given("tyre.aspect_ratio") or corner.wheel is None:
        aspect = float(vehicle.get("tyre.aspect_ratio"))
    else:  # the aspect ratio whose nominal radius puts open-kinematics' contact patch on our ground
        down = np.array([0.0, 0.0, -1.0]) - (-spin[2]) * spin
        down /= np.linalg.norm(down)
        radius = (corner.wheel.contact_patch[2] - centre[2]) / down[2]
        aspect = (2.0 * radius - rim * _MM_PER_INCH) / (2.0 * width)
        if not 0.0 <= aspect <= 1.0:
            raise InputError(
                f"open-kinematics: a tyre of {width:g} mm on a {rim:g} in rim cannot have the loaded radius "
                f"{radius:.1f} mm of the [suspension] table; give [tyre] section_width_mm and "
                "rim_diameter_in in the --vehicle file"
            )
        warnings.append(
            f"open-kinematics: tyre aspect ratio {aspect:.4f}: the one whose nominal radius "
            f"({radius:.2f} mm) puts open-kinematics' contact patch on the ground of the [suspension] table"
        )
    cg = vehicle.get("vehicle.cg_mm")
    lines = [
        "config:",
        f"  steering: {{type: {'rack' if corner.get('tierod_inner') is not None else 'none'}}}",
        "  wheel:",
        f"    offset: {float(vehicle.get('wheel.offset_mm'))!r}",
        f"    tire: {{aspect_ratio: {float(aspect)!r}, section_width: {width!r}, rim_diameter: {rim!r}}}",
        f"  cg_position: {_xyz(cg)}",
        f"  wheelbase: {float(vehicle.get('vehicle.wheelbase_mm'))!r}",
    ]
    axle = corner.wheel.axle if corner.wheel is not None else None
    if axle in ("front", "rear"):
        lines.append(f"  axle_position: {axle}")
    return lines + _shares(vehicle, warnings)


def _shares(vehicle: VehicleData, warnings: list[str]) -> list[str]:
    """``front_brake_bias`` and ``driven_axle`` (optional in open-kinematics' ``VehicleConfig``,
    ``src/kinematics/core/schema/config.py:79-80`` at 3cfc66a: a fraction 0 to 1, ``front`` or
    ``rear``) from the vehicle file's shares, left out when it gives none; a drive split between
    the axles has no ``driven_axle``: left out, with a warning."""
    lines = []
    if vehicle.given("vehicle.brake_front_fraction"):
        lines.append(f"  front_brake_bias: {float(vehicle.get('vehicle.brake_front_fraction'))!r}")
    if vehicle.given("vehicle.drive_front_fraction"):
        drive = float(vehicle.get("vehicle.drive_front_fraction"))
        if drive in (0.0, 1.0):
            lines.append(f"  driven_axle: {'front' if drive == 1.0 else 'rear'}")
        else:
            warnings.append(
                f"open-kinematics: driven_axle left out: its config drives one axle, and the vehicle file "
                f"splits the drive ({drive:g} of it at the front)"
            )
    return lines


def _xyz(location) -> str:
    x, y, z = (repr(float(v)) for v in location)
    return f"{{x: {x}, y: {y}, z: {z}}}"


def _string(text: str) -> str:
    """A double-quoted YAML scalar that reads back as ``text``, on one line, in printable ASCII.

    The escapes (``\\\\``, ``\\n``, ``\\x22`` for the quote, ``\\u2028``...) are those of a YAML 1.1
    and 1.2 double-quoted scalar.
    """
    return '"' + escape_ascii(text, quote='"') + '"'


def _comment(text: str) -> str:
    """A YAML comment of ``text``: printable ASCII, so it ends at the end of its line."""
    return "# " + escape_ascii(text)
