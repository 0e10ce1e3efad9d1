"""An open-kinematics corner geometry: YAML, mm (``hardpoints export --format open-kinematics``).

open-kinematics (github.com/nickmccleery/open-kinematics, experimental, its schema still
changing) reads a corner's geometry as YAML. This writes the layout of its corner test
geometries (``tests/data/corner_strut_geometry.yaml`` at commit 35311ce): ``type``, ``name``,
``version``, ``units: MILLIMETERS``, ``side`` and a flat ``hardpoints`` map of its point names
(the lower-case names of its ``PointID``) to ``{x: ..., y: ..., z: ...}``. Its newer schema adds
members (``scope``, ``config`` with the wheel and the tyre) that the measurement does not give.

- ``type: macpherson`` when the result has a strut top mount, else ``double_wishbone``.
- Points from the hardpoints' roles (``lca_front`` -> ``lower_wishbone_inboard_front``, ...; for
  two lower arms, ``lower_wishbone_outboard`` is the midpoint of their ball joints).
- Names: the one string value (``name``, the mechanism's name) is a double-quoted YAML scalar
  written by :func:`_string`, the comments by :func:`_comment`; both hold printable ASCII only,
  every other character shown as a YAML escape (:func:`~._escape.escape_ascii`), so a line break
  in ``source``, a load-case label or a joint name cannot start a forged key. The keys are fixed
  names of open-kinematics.
- A required point the measurement does not give (``axle_inboard``, ``axle_outboard``,
  ``strut_bottom``) is ``null``, named in a comment and a warning. Joints with no open-kinematics
  point are listed in comments at the end.
"""

from __future__ import annotations

from ._escape import escape_ascii
from ._points import FRAME, CornerPoints

__all__ = ["open_kinematics_text"]

#: open-kinematics point -> the hardpoint roles that give it, for each suspension type.
_POINTS = {
    "lower_wishbone_inboard_front": ("lca_front",),
    "lower_wishbone_inboard_rear": ("lca_rear",),
    "lower_wishbone_outboard": (),  # the lower arm's outer point (CornerPoints.lower_outer)
    "upper_wishbone_inboard_front": ("uca_front",),
    "upper_wishbone_inboard_rear": ("uca_rear",),
    "upper_wishbone_outboard": ("uca_outer",),
    "strut_top": ("top_mount", "strut_top"),
    "strut_bottom": ("strut_bottom",),
    "trackrod_inboard": ("tierod_inner",),
    "trackrod_outboard": ("tierod_outer",),
    "axle_inboard": ("axle_inboard",),
    "axle_outboard": ("axle_outboard",),
}
_REQUIRED = {
    "macpherson": (
        "lower_wishbone_inboard_front", "lower_wishbone_inboard_rear", "lower_wishbone_outboard",
        "strut_top", "strut_bottom", "trackrod_inboard", "trackrod_outboard", "axle_inboard", "axle_outboard",
    ),
    "double_wishbone": (
        "lower_wishbone_inboard_front", "lower_wishbone_inboard_rear", "lower_wishbone_outboard",
        "upper_wishbone_inboard_front", "upper_wishbone_inboard_rear", "upper_wishbone_outboard",
        "trackrod_inboard", "trackrod_outboard", "axle_inboard", "axle_outboard",
    ),
}  # fmt: skip
#: Why a point that no joint gives is not measured.
_NOT_MEASURED = {
    "strut_bottom": "the strut's lower clamp is not a joint, so not identified (open-kinematics wants it on "
    "the line from lower_wishbone_outboard to strut_top)",
    "axle_inboard": "the wheel axle is not identified from the marks",
    "axle_outboard": "the wheel axle is not identified from the marks",
}


def open_kinematics_text(corner: CornerPoints) -> tuple[str, list[str]]:
    """The corner as open-kinematics geometry YAML.

    Returns
    -------
    text : str
    warnings : list of str
        The points written as null, the joints left out, approximations.
    """
    warnings: list[str] = []
    kind = "macpherson" if corner.get("top_mount", "strut_top") is not None else "double_wishbone"
    used: set[str] = set()
    source = corner.source or "a result"
    lines = [
        _comment(f"open-kinematics corner geometry, written by hardpoints export from {source}"),
        _comment(f"mm; frame: {FRAME}; reference load case {corner.reference_load_case}"),
        _comment(
            "null: a point the measurement does not give; fill it in before open-kinematics reads the file"
        ),
        f"type: {kind}",
        f"name: {_string(corner.mechanism)}",
        'version: "0.0.1"',
        "units: MILLIMETERS",
        "side: left",
        "hardpoints:",
    ]
    for name in _REQUIRED[kind]:
        if name == "lower_wishbone_outboard":
            location, where = corner.lower_outer()
            if location is not None and "midpoint" in where:
                warnings.append(
                    f"open-kinematics: lower_wishbone_outboard is {where}: open-kinematics has one lower "
                    "arm with one ball joint, the measured corner two; an approximation"
                )
            used |= {"lca_outer", "lca_front_outer", "lca_rear_outer"}
        else:
            point = corner.get(*_POINTS[name])
            used |= set(_POINTS[name])
            location = point.location if point is not None else None
            if point is None:
                where = _NOT_MEASURED.get(name, f"no joint is exported as {' or '.join(_POINTS[name])}")
            else:
                where = point.missing or ""
        if location is None:
            lines.append(f"  {name}: null  " + _comment(where))
            warnings.append(f"open-kinematics: {name} is null: {where}")
        else:
            x, y, z = (repr(float(v)) for v in location)
            lines.append(f"  {name}: {{x: {x}, y: {y}, z: {z}}}")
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
    return "\n".join(lines) + "\n", warnings


def _string(text: str) -> str:
    """A double-quoted YAML scalar that reads back as ``text``, on one line, in printable ASCII.

    The escapes (``\\\\``, ``\\n``, ``\\x22`` for the quote, ``\\u2028``...) are those of a YAML 1.1
    and 1.2 double-quoted scalar.
    """
    return '"' + escape_ascii(text, quote='"') + '"'


def _comment(text: str) -> str:
    """A YAML comment of ``text``: printable ASCII, so it ends at the end of its line."""
    return "# " + escape_ascii(text)
