"""An Adams/Car hardpoint table: TeimOrbit text, mm (``hardpoints export --format adams``).

The layout is that of the ``[HARDPOINT]`` block of Adams/Car's own subsystem and assembly
files (TeimOrbit: ``[BLOCK]`` headers, ``KEY = value`` lines, ``$`` comment lines, a
``{column names}`` line before table rows, strings in single quotes)::

    [HARDPOINT]
    {hardpoint_name      symmetry     x_value      y_value      z_value}
    'lca_front'          'left'       60.0         360.0        160.0

A row's name is the hardpoint's name without its side prefix (Adams/Car shows ``'lca_front'
'left'`` as ``hpl_lca_front`` and makes ``hpr_lca_front`` by symmetry); ``FILE_TYPE = 'hpt'``
marks a hardpoint table, which is not one of Adams/Car's file types: the block is meant to be
pasted into a subsystem file's ``[HARDPOINT]`` block or read by a script. Each block's
``HEADER_SIZE`` counts its lines, from its ``$---`` rule, as Adams/Car writes it. A hardpoint
without a location is not written (a ``$`` comment names it, and a warning).

Frame: Adams/Car's vehicle frame, X rearward, Y to the right, Z up (its documentation orients a
wheel's frame "with positive-x pointing toward the aft of the vehicle"; its templates have the left
hardpoints at negative y): the result's ISO frame (X forward, Y left, Z up) turned by 180 degrees
about Z, ``(x, y, z) -> (-x, -y, z)``. The left corner's rows then have y < 0.

Names: a row's name is a plain identifier (``corner_points`` refuses any other). Free text
(the mechanism's name, ``source``, the reference load case, a joint's name in a comment) goes
through :func:`_string` or :func:`_comment` only: printable ASCII, everything else shown as a
backslash escape (:func:`~._escape.escape_ascii`), so a line break in a name cannot end a
comment and start a forged row or block, and a quote in a name cannot close its string.
"""

from __future__ import annotations

import numpy as np

from ._escape import escape_ascii
from ._points import FRAME, CornerPoints

__all__ = ["ADAMS_FROM_ISO", "adams_text"]

_RULE_WIDTH = 80

#: Adams/Car's vehicle frame (X rearward, Y right, Z up) from the ISO 8855 frame of the result.
ADAMS_FROM_ISO = np.diag([-1.0, -1.0, 1.0])


def adams_text(corner: CornerPoints) -> tuple[str, list[str]]:
    """The hardpoint table of ``corner`` as TeimOrbit text.

    Returns
    -------
    text : str
    warnings : list of str
        The hardpoints not written, and why.
    """
    warnings: list[str] = []
    comments = [
        f"hardpoints of {corner.mechanism}" + (f", identified from {corner.source}" if corner.source else ""),
        f"frame: {FRAME}; reference load case {corner.reference_load_case}",
        "written in the Adams/Car frame: X rearward, Y right, Z up, the x and y of the result negated",
        f"measured corner: {corner.side}; rows named left are on the left (Y < 0 in the Adams/Car frame)",
    ]
    header = [
        "[MDI_HEADER]",
        "FILE_TYPE = 'hpt'",
        "FILE_VERSION = 1.0",
        "FILE_FORMAT = 'ASCII'",
        "HEADER_SIZE = {size}",
        "(COMMENTS)",
        "{comment_string}",
        *(_string(c) for c in comments),
    ]
    lines = [_rule("MDI_HEADER"), *header]
    lines[5] = lines[5].format(size=len(header) + 1)
    lines += [
        _rule("UNITS"),
        "[UNITS]",
        "LENGTH = 'mm'",
        "FORCE = 'newton'",
        "ANGLE = 'deg'",
        "MASS = 'kg'",
        "TIME = 'second'",
        _rule("HARDPOINT"),
        "[HARDPOINT]",
        "{hardpoint_name                 symmetry     x_value              y_value              z_value}",
    ]
    for point in corner.points:
        if point.location is None:
            lines.append(_comment(f"{point.name} (joint {point.joint}): not written: {point.missing}"))
            warnings.append(f"adams: {point.name} (joint {point.joint!r}) is not written: {point.missing}")
            continue
        x, y, z = (repr(float(v)) for v in ADAMS_FROM_ISO @ point.location)
        lines.append(f"{_string(point.role):32} {_string(point.symmetry):12} {x:20} {y:20} {z}")
    return "\n".join(lines) + "\n", warnings


def _rule(block: str) -> str:
    return "$" + block.rjust(_RULE_WIDTH - 1, "-")


def _string(text: str) -> str:
    """A TeimOrbit string: ``text`` in single quotes, on one line, without a quote inside.

    Every character but printable ASCII, and the quote itself, is shown as a backslash escape
    (``\\n``, ``\\x27``): TeimOrbit has no escape of its own, and a quote doubled (``''``) would
    close the string for a reader that does not know that convention.
    """
    return "'" + escape_ascii(text, quote="'") + "'"


def _comment(text: str) -> str:
    """A ``$`` comment line of ``text``: printable ASCII, so nothing can follow it on a new line."""
    return "$ " + escape_ascii(text)
