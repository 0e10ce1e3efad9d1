"""The mechanism: which parts are joined, by which type of joint.

A mechanism file (TOML) lists the joints to identify::

    name = "pseudo McPherson, front left"

    [parts]             # optional: part numbers used by short IGES labels (S3M1 = part 3, mark 1)
    3 = "spindle"

    [[joints]]
    name = "ball_front"
    type = "spherical"                 # or "auto", or candidates: ["revolute", "universal"]
    parts = ["spindle", "front_arm"]   # [S1, S2]: the motion of S2 is seen from S1
    guess = [10.0, 700.0, 130.0]       # optional, mm: picks the point on an axis, starts a solver
    export_name = "hpl_lca_outer"      # optional: its name in hardpoints export (docs/export.md)

    [marker_sets]       # optional: C3D marker labels of each part (docs/c3d.md)
    spindle = ["SPN1", "SPN2", "SPN3", "SPN4"]
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from .errors import MechanismError
from .measurement import MAX_COORDINATE_MM

if TYPE_CHECKING:  # suspension_spec imports this module's checks: imported where used
    from .suspension_spec import SuspensionSpec

__all__ = ["AUTO", "JointSpec", "Mechanism", "check_marker_sets"]

#: ``type = "auto"``: the data choose the joint type (:mod:`hardpoints.selection`).
AUTO = "auto"

_PART_NUMBER = re.compile(r"[0-9]{1,9}")


@dataclass(frozen=True, eq=False)
class JointSpec:
    """One joint to identify, checked when it is made.

    Parameters
    ----------
    name : str
        Unique name of the joint.
    type : str or sequence of str
        Joint type, a key of :data:`hardpoints.joints.JOINT_TYPES`; or ``"auto"`` (the data choose
        among :data:`hardpoints.joints.AUTO_TYPES`), or a list of at least two candidate ideal types
        (:mod:`hardpoints.selection`). Either is kept as ``type = "auto"`` with its ``candidates``.
    parts : tuple of str, length 2
        ``(S1, S2)``: the motion of S2 is seen from S1; the result is expressed in S1's
        frame, which is the global frame of the reference load case.
    guess : ndarray, shape (3,), mm, optional
        A point near the joint: picks the reported point on an axis and starts solvers. Within
        :data:`~hardpoints.measurement.MAX_COORDINATE_MM` of the origin.
    export_name : str, optional
        The joint's name in an exported model (``hardpoints export``), e.g. ``"hpl_lca_front"``:
        a plain identifier (ASCII letters, digits and ``_``, not starting with a digit). A
        revolute joint (two chassis points in a model) is written as ``<export_name>_front`` and
        ``<export_name>_rear`` (``docs/export.md``).

    Attributes
    ----------
    candidates : tuple of str or None
        The types the data choose among, simplest first (``type = "auto"``); None for a type given.

    Raises
    ------
    MechanismError
        An empty name, an unknown type, parts that are not two different names, a guess that
        is not three finite numbers within range, an export name that is not a plain identifier.
    """

    name: str
    type: str
    parts: tuple[str, str]
    guess: np.ndarray | None = None
    export_name: str | None = None
    candidates: tuple[str, ...] | None = field(default=None, init=False)

    def __post_init__(self) -> None:
        from .joints import AUTO_TYPES, JOINT_TYPES

        if not isinstance(self.name, str) or not self.name.strip():
            raise MechanismError(f'give the joint a name, e.g. name = "ball_front" (got {self.name!r})')
        label = f"joint {self.name!r}"
        if isinstance(self.type, list | tuple):
            if not all(isinstance(t, str) for t in self.type):
                raise MechanismError(
                    f'{label}: the candidate types must be names, e.g. type = ["revolute", "universal"], '
                    f"got {self.type!r}"
                )
            from .selection import check_candidates

            object.__setattr__(self, "candidates", check_candidates(tuple(self.type), self.name))
            object.__setattr__(self, "type", AUTO)
        elif self.type == AUTO:
            object.__setattr__(self, "candidates", AUTO_TYPES)
        elif not isinstance(self.type, str) or self.type not in JOINT_TYPES:
            raise MechanismError(
                f"{label}: unknown joint type {self.type!r}; known types are {', '.join(JOINT_TYPES)}, or "
                f'"{AUTO}" (the data choose), or a list of candidates'
            )
        parts = self.parts
        if (
            not isinstance(parts, list | tuple)
            or len(parts) != 2
            or not all(isinstance(p, str) and p.strip() for p in parts)
        ):
            raise MechanismError(
                f'{label}: parts must name two parts [S1, S2], e.g. parts = ["spindle", "front_arm"], '
                f"got {parts!r}"
            )
        if parts[0] == parts[1]:
            raise MechanismError(f"{label}: joins part {parts[0]!r} to itself; name two different parts")
        object.__setattr__(self, "parts", (parts[0], parts[1]))
        if self.guess is not None:
            object.__setattr__(self, "guess", _check_guess(self.guess, label))
        if self.export_name is not None and not _is_plain_identifier(self.export_name):
            raise MechanismError(
                f"{label}: export_name must be a plain identifier (ASCII letters, digits and _, not "
                f'starting with a digit), e.g. export_name = "hpl_lca_front"; got {self.export_name!r}'
            )


def _is_plain_identifier(text: Any) -> bool:
    return isinstance(text, str) and text.isascii() and text.isidentifier()


def _three_numbers(raw: Any, label: str, expected: str) -> np.ndarray:
    """``raw`` as three floats (3,), or an error ``"{label}: {expected}, got {raw!r}"``."""
    values = list(raw) if isinstance(raw, list | tuple | np.ndarray) else None
    if (
        values is None
        or len(values) != 3
        or not all(
            isinstance(v, int | float | np.integer | np.floating) and not isinstance(v, bool) for v in values
        )
    ):
        raise MechanismError(f"{label}: {expected}, got {raw!r}")
    return np.array([float(v) for v in values])


def _check_guess(raw: Any, label: str) -> np.ndarray:
    """Three finite numbers in mm within MAX_COORDINATE_MM of the origin."""
    guess = _three_numbers(raw, label, "guess must be three numbers [x, y, z] in mm")
    if not np.isfinite(guess).all() or np.abs(guess).max() > MAX_COORDINATE_MM:
        raise MechanismError(
            f"{label}: guess {[float(v) for v in guess]} is beyond {MAX_COORDINATE_MM:.0e} mm (1 km) from "
            "the origin; give a point near the joint, in mm, in the frame of the reference load case"
        )
    guess.setflags(write=False)
    return guess


@dataclass(frozen=True, eq=False)
class Mechanism:
    """The joints of a mechanism, and optionally the part numbers of short mark labels.

    Parameters
    ----------
    name : str
    joints : tuple of JointSpec
    part_numbers : dict of int to str
        Part number -> part name, for IGES labels such as ``S3M1``.
    source : str, optional
        The file it was read from, used in error messages.
    suspension : SuspensionSpec, optional
        The ``[suspension]`` table: the wheel corner whose characteristics ``identify`` reports.
    marker_sets : dict of str to tuple of str
        The ``[marker_sets]`` table: part -> the labels of its markers in a C3D file
        (:func:`hardpoints.io.c3d.read_measurement_c3d`); empty: labels ``part.mark``.
    """

    name: str
    joints: tuple[JointSpec, ...]
    part_numbers: dict[int, str] = field(default_factory=dict)
    source: str | None = None
    suspension: SuspensionSpec | None = None
    marker_sets: dict[str, tuple[str, ...]] = field(default_factory=dict)

    def __post_init__(self) -> None:
        where = self.source or "the mechanism"
        joints = tuple(self.joints) if isinstance(self.joints, list | tuple) else None
        if not joints or not all(isinstance(j, JointSpec) for j in joints):
            raise MechanismError(
                f"{where}: joints must be a non-empty sequence of JointSpec, got {self.joints!r}"
            )
        names = [j.name for j in joints]
        twice = next((n for n in names if names.count(n) > 1), None)
        if twice is not None:
            raise MechanismError(
                f"{where}, joint {twice!r}: the name is used twice; joint names must be unique"
            )
        if not isinstance(self.name, str):
            raise MechanismError(f"{where}: name must be a string, got {self.name!r}")
        numbers = dict(self.part_numbers)
        if not all(isinstance(k, int) and k >= 0 and isinstance(v, str) and v for k, v in numbers.items()):
            raise MechanismError(f"{where}: part_numbers must map part numbers (int) to part names (str)")
        object.__setattr__(self, "joints", joints)
        object.__setattr__(self, "part_numbers", numbers)
        object.__setattr__(self, "marker_sets", check_marker_sets(self.marker_sets or {}, where))
        if self.suspension is not None:
            from .suspension_spec import SuspensionSpec

            if not isinstance(self.suspension, SuspensionSpec):
                raise MechanismError(f"{where}: suspension must be a SuspensionSpec, got {self.suspension!r}")
            self.suspension.check_parts(self)

    @property
    def parts(self) -> tuple[str, ...]:
        """Every part named by a joint, in order of first appearance."""
        return tuple(dict.fromkeys(p for joint in self.joints for p in joint.parts))

    @classmethod
    def from_dict(cls, data: dict[str, Any], source: str | None = None) -> Mechanism:
        """Validate the parsed content of a mechanism file."""
        where = source or "the mechanism"
        known = {"name", "joints", "parts", "suspension", "marker_sets"}
        unknown = sorted(set(data) - known)
        if unknown:
            raise MechanismError(f"{where}: unknown top-level key {unknown[0]!r}; expected {sorted(known)}")
        raw_joints = data.get("joints")
        if not isinstance(raw_joints, list) or not raw_joints:
            raise MechanismError(f"{where}: no joint given; add at least one [[joints]] table")
        joints: list[JointSpec] = []
        names: set[str] = set()
        for k, raw in enumerate(raw_joints, start=1):
            label = f"{where}, joint #{k}"
            if not isinstance(raw, dict):
                raise MechanismError(f"{label}: each joint must be a [[joints]] table")
            extra = sorted(set(raw) - {"name", "type", "parts", "guess", "export_name"})
            if extra:
                raise MechanismError(
                    f"{label}: unknown key {extra[0]!r}; a joint has name, type, parts, guess and export_name"
                )
            name = raw.get("name")
            if not isinstance(name, str) or not name.strip():
                raise MechanismError(f'{label}: give the joint a name, e.g. name = "ball_front"')
            if name in names:
                raise MechanismError(
                    f"{where}, joint {name!r}: the name is used twice; joint names must be unique"
                )
            names.add(name)
            # The values as the file has them (anything): JointSpec checks each.
            kind: Any = raw.get("type")
            parts: Any = raw.get("parts")
            try:
                joints.append(JointSpec(name, kind, parts, raw.get("guess"), raw.get("export_name")))
            except MechanismError as error:
                raise MechanismError(f"{where}, {error}") from None
        part_numbers = _parse_part_numbers(data.get("parts", {}), where)
        name = data.get("name", Path(source).stem if source else "mechanism")
        if not isinstance(name, str):
            raise MechanismError(f"{where}: name must be a string")
        suspension = None
        if "suspension" in data:
            from .suspension_spec import SuspensionSpec

            suspension = SuspensionSpec.from_dict(data["suspension"], source)
        marker_sets = check_marker_sets(data["marker_sets"], where) if "marker_sets" in data else {}
        return cls(
            name=name,
            joints=tuple(joints),
            part_numbers=part_numbers,
            source=source,
            suspension=suspension,
            marker_sets=marker_sets,
        )

    def to_toml(self) -> str:
        """The mechanism as the text of a mechanism file."""
        lines = [f"name = {_toml_string(self.name)}", ""]
        if self.part_numbers:
            lines.append("[parts]")
            lines += [
                f"{number} = {_toml_string(part)}" for number, part in sorted(self.part_numbers.items())
            ]
            lines.append("")
        for joint in self.joints:
            kind = _toml_string(joint.type)
            if joint.candidates is not None and joint.candidates != _auto_types():
                kind = "[" + ", ".join(map(_toml_string, joint.candidates)) + "]"
            lines += [
                "[[joints]]",
                f"name = {_toml_string(joint.name)}",
                f"type = {kind}",
                f"parts = [{_toml_string(joint.parts[0])}, {_toml_string(joint.parts[1])}]",
            ]
            if joint.guess is not None:
                lines.append("guess = [" + ", ".join(repr(float(v)) for v in joint.guess) + "]")
            if joint.export_name is not None:
                lines.append(f"export_name = {_toml_string(joint.export_name)}")
            lines.append("")
        if self.suspension is not None:
            lines += [*self.suspension.to_toml(_toml_string), ""]
        if self.marker_sets:
            lines.append("[marker_sets]")
            lines += [
                f"{_toml_string(part)} = [" + ", ".join(map(_toml_string, labels)) + "]"
                for part, labels in self.marker_sets.items()
            ]
            lines.append("")
        return "\n".join(lines)


def check_marker_sets(raw: Any, where: str = "the mechanism") -> dict[str, tuple[str, ...]]:
    """Marker sets checked: part -> a non-empty tuple of labels, each label in one set only.

    Parameters
    ----------
    raw : dict of str to sequence of str
        Part -> the labels of its markers in a C3D file (the ``[marker_sets]`` table).
    where : str
        Who gives them (the mechanism file), for the messages.

    Returns
    -------
    dict of str to tuple of str
        The sets, in the order given.

    Raises
    ------
    MechanismError
        Not a table of part names to lists of labels, an empty part name or set, a label that is
        not a non-empty printable string without surrounding spaces, a label given twice (in one
        set or in two: a marker belongs to one part).
    """
    label = f"{where}: [marker_sets]"
    if not isinstance(raw, dict):
        raise MechanismError(f'{label}: expected a table of part = ["label", ...], got {type(raw).__name__}')
    sets: dict[str, tuple[str, ...]] = {}
    owner: dict[str, str] = {}
    for part, entries in raw.items():
        if not isinstance(part, str) or not part.strip():
            raise MechanismError(f"{label}: part name {part!r}: expected a non-empty name")
        if not isinstance(entries, list | tuple) or not entries:
            raise MechanismError(
                f'{label}: {part}: expected a non-empty list of marker labels, e.g. {part} = ["M1", "M2"], '
                f"got {entries!r}"
            )
        for entry in entries:
            if not isinstance(entry, str) or not entry or entry != entry.strip() or not entry.isprintable():
                raise MechanismError(
                    f"{label}: {part}: marker label {entry!r}: expected a non-empty printable label "
                    "without surrounding spaces"
                )
            if entry in owner:
                twice = (
                    f"listed twice in {part}"
                    if owner[entry] == part
                    else f"in two sets, {owner[entry]} and {part}"
                )
                raise MechanismError(
                    f"{label}: marker label {entry!r} is {twice}; a marker belongs to one part"
                )
            owner[entry] = part
        sets[part] = tuple(entries)
    return sets


def _parse_part_numbers(raw: Any, where: str) -> dict[int, str]:
    if not isinstance(raw, dict):
        raise MechanismError(f'{where}: [parts] must be a table of part number = "part name"')
    numbers: dict[int, str] = {}
    for key, value in raw.items():
        if not _PART_NUMBER.fullmatch(str(key)) or not isinstance(value, str) or not value.strip():
            shown = value if isinstance(value, str) else type(value).__name__
            raise MechanismError(
                f"{where}: [parts] entry {str(key)[:40]!r} = {str(shown)[:40]!r}: expected a part number "
                '(1 to 9 digits 0-9) and a part name, e.g. 3 = "spindle"'
            )
        if int(key) in numbers:
            raise MechanismError(f"{where}: [parts] gives part number {int(key)} twice ({key!r})")
        numbers[int(key)] = value
    return numbers


def _auto_types() -> tuple[str, ...]:
    from .joints import AUTO_TYPES

    return AUTO_TYPES


def _toml_string(text: str) -> str:
    escaped = text.replace("\\", "\\\\").replace('"', '\\"')
    return f'"{escaped}"'
