"""The ``[suspension]`` table of a mechanism file: which part carries the wheel, and where it is.

::

    [suspension]
    side = "left"                          # "left" or "right" (default left)
    axle = "front"                         # optional label
    upright = "spindle"                    # required: the part that carries the wheel
    chassis = "chassis"                    # optional, default: the part named by most joints
    wheel_centre = [0.0, 750.0, 300.0]     # mm, a point of the upright, reference load case
    spin_axis = [0.0, 1.0, 0.0]            # the wheel's spin axis there (outboard)
    contact_patch = [0.0, 750.0, 0.0]      # or: tyre_radius = 300.0 (loaded: ground below the centre)
    steer_axis = ["lower_ball", "strut"]   # optional: two joints whose locations define it
    steer_input = "rack"                   # accepted, unused: load cases are grouped by the motion
    frame = {rotation = [[...], [...], [...]], translation = [x, y, z]}   # optional (mm)
    # optional, for anti-dive, anti-lift and anti-squat (with axle = "front" or "rear"):
    wheelbase = 2700.0                     # mm
    cg_height = 550.0                      # mm, the centre of gravity above the ground
    brake_front_fraction = 0.7             # of the total brake force, at the front axle
    drive_front_fraction = 1.0             # of the total drive force, at the front axle (1: FWD)
    brakes = "outboard"                    # default; "inboard": brakes on the chassis

What the characteristics are and how they are computed: :mod:`hardpoints.suspension` and
docs/suspension.md.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING, Any

import numpy as np

from .errors import MechanismError
from .measurement import MAX_COORDINATE_MM
from .mechanism import _three_numbers

if TYPE_CHECKING:
    from .mechanism import Mechanism

__all__ = ["SuspensionSpec"]

_KEYS = {
    "side",
    "axle",
    "upright",
    "chassis",
    "wheel_centre",
    "spin_axis",
    "contact_patch",
    "tyre_radius",
    "steer_axis",
    "steer_input",
    "frame",
    "wheelbase",
    "cg_height",
    "brake_front_fraction",
    "drive_front_fraction",
    "brakes",
}

#: The vehicle's data for the anti figures: key -> (lowest, highest, what), mm or a fraction.
VEHICLE_KEYS = {
    "wheelbase": (0.0, MAX_COORDINATE_MM, "a positive number of mm"),
    "cg_height": (0.0, MAX_COORDINATE_MM, "a positive number of mm, the centre of gravity above the ground"),
    "brake_front_fraction": (0.0, 1.0, "a fraction from 0 to 1 of the total brake force, at the front axle"),
    "drive_front_fraction": (0.0, 1.0, "a fraction from 0 to 1 of the total drive force, at the front axle"),
}
#: Of :data:`VEHICLE_KEYS`, the lengths: greater than 0 (a fraction may be 0 or 1).
_LENGTHS = ("wheelbase", "cg_height")
#: Where the brake torque is reacted: by the upright (outboard) or by the chassis (inboard).
BRAKES = ("outboard", "inboard")


@dataclass(frozen=True, eq=False)
class SuspensionSpec:
    """The ``[suspension]`` table: which part carries the wheel, and where the wheel is.

    Parameters
    ----------
    upright : str
        The part that carries the wheel (the spindle, the knuckle).
    wheel_centre : array_like, shape (3,), mm
        A point of the upright, in the reference load case.
    spin_axis : array_like, shape (3,)
        The wheel's spin axis in the reference load case, pointing outboard (normalised here).
    contact_patch : array_like, shape (3,), mm, optional
        The tyre's contact point in the reference load case; or give ``tyre_radius``.
    tyre_radius : float, mm, optional
        Loaded radius: the contact patch is this far below the wheel centre (along -Z).
    side : {"left", "right"}
        Which side of the car: sets the outboard direction (+Y left, -Y right).
    axle : str, optional
        A label ("front", "rear").
    steer_axis : tuple of two str, optional
        Two joints whose locations define the steer axis; default: the instant screw axis of
        the upright relative to the chassis in the load cases that differ only in steering.
    chassis : str, optional
        The part the upright moves relative to; default: the part other than the upright that
        is named by most joints of the mechanism.
    steer_input : str
        Accepted for older files and written back, no longer used: the load cases are grouped by
        the motion (:class:`hardpoints.suspension._Groups`), not by their labels.
    R_vehicle_cmm : array_like, shape (3, 3), optional
        The ``frame`` entry: the rotation from the CMM frame of the reference load case to the
        vehicle frame (a proper rotation, to 1e-6); default: the identity.
    t_vehicle_cmm : array_like, shape (3,), mm, optional
        Its translation: ``x_vehicle = R_vehicle_cmm @ x_cmm + t_vehicle_cmm``.
    wheelbase : float, mm, optional
    cg_height : float, mm, optional
        The vehicle's wheelbase and its centre of gravity's height above the ground: for the anti
        figures (:func:`hardpoints.suspension.bump_figures`), as are the next three.
    brake_front_fraction, drive_front_fraction : float, optional
        The fraction (0 to 1) of the vehicle's total brake force, and of its drive force, at the
        front axle (1 - it at the rear): 1 for front-wheel drive, 0 for rear-wheel drive.
    brakes : {"outboard", "inboard"}
        Where the brake torque is reacted: by the upright (brakes at the wheel, the default) or by
        the chassis (brakes on the differential or the chassis). The drive torque is taken as
        reacted by the chassis (drive shafts), as for an independent suspension.
    source : str, optional
        Where it was read from, for the messages.

    Raises
    ------
    MechanismError
        A missing or malformed entry, naming it.
    """

    upright: str
    wheel_centre: np.ndarray
    spin_axis: np.ndarray
    contact_patch: np.ndarray | None = None
    tyre_radius: float | None = None
    side: str = "left"
    axle: str | None = None
    steer_axis: tuple[str, str] | None = None
    chassis: str | None = None
    steer_input: str = "rack"
    R_vehicle_cmm: np.ndarray | None = None
    t_vehicle_cmm: np.ndarray | None = None
    wheelbase: float | None = None
    cg_height: float | None = None
    brake_front_fraction: float | None = None
    drive_front_fraction: float | None = None
    brakes: str = "outboard"
    source: str | None = field(default=None, repr=False)

    def __post_init__(self) -> None:
        where = f"{self.source or 'the mechanism'}: [suspension]"
        if not isinstance(self.upright, str) or not self.upright.strip():
            raise MechanismError(
                f'{where}: upright: name the part that carries the wheel, e.g. upright = "spindle"'
            )
        if self.side not in ("left", "right"):
            raise MechanismError(f'{where}: side: expected "left" or "right", got {self.side!r}')
        for key in ("axle", "chassis"):
            value = getattr(self, key)
            if value is not None and (not isinstance(value, str) or not value.strip()):
                raise MechanismError(f"{where}: {key}: expected a name, got {value!r}")
        if not isinstance(self.steer_input, str) or not self.steer_input.strip():
            raise MechanismError(f"{where}: steer_input: expected an input name, got {self.steer_input!r}")
        if self.brakes not in BRAKES:
            raise MechanismError(
                f'{where}: brakes: expected "outboard" (reacted by the upright) or "inboard" (by the '
                f"chassis), got {self.brakes!r}"
            )
        for key in VEHICLE_KEYS:
            object.__setattr__(self, key, _vehicle_number(getattr(self, key), key, where))
        object.__setattr__(self, "wheel_centre", _vector(self.wheel_centre, f"{where}: wheel_centre", "mm"))
        axis = _vector(self.spin_axis, f"{where}: spin_axis", "")
        if np.linalg.norm(axis) < 1e-9:
            raise MechanismError(f"{where}: spin_axis: a zero vector; give the wheel's spin axis, outboard")
        axis = axis / np.linalg.norm(axis)
        self._check_frame(where)
        if (self.rotation @ axis) @ self.outboard <= 0.0:
            raise MechanismError(
                f"{where}: spin_axis {axis.round(6).tolist()} points inboard for a {self.side} corner "
                f"(outboard is {self.outboard.tolist()}): give it pointing outboard"
            )
        axis.setflags(write=False)
        object.__setattr__(self, "spin_axis", axis)
        if (self.contact_patch is None) == (self.tyre_radius is None):
            raise MechanismError(
                f"{where}: give either contact_patch = [x, y, z] (mm) or tyre_radius = (loaded, mm), not "
                f"{'both' if self.contact_patch is not None else 'neither'}"
            )
        if self.contact_patch is not None:
            object.__setattr__(
                self, "contact_patch", _vector(self.contact_patch, f"{where}: contact_patch", "mm")
            )
        else:
            radius = self.tyre_radius
            if (
                not isinstance(radius, int | float)
                or isinstance(radius, bool)
                or not np.isfinite(radius)
                or not 0 < radius < MAX_COORDINATE_MM
            ):
                raise MechanismError(
                    f"{where}: tyre_radius: expected a positive number of mm, got {radius!r}"
                )
            object.__setattr__(self, "tyre_radius", float(radius))
        if self.steer_axis is not None:
            pair = self.steer_axis
            if (
                not isinstance(pair, list | tuple)
                or len(pair) != 2
                or not all(isinstance(p, str) and p.strip() for p in pair)
                or pair[0] == pair[1]
            ):
                raise MechanismError(
                    f'{where}: steer_axis: expected two different joint names, e.g. ["lower_ball", "strut"], '
                    f"got {pair!r}"
                )
            object.__setattr__(self, "steer_axis", (pair[0], pair[1]))

    def _check_frame(self, where: str) -> None:
        R, t = self.R_vehicle_cmm, self.t_vehicle_cmm
        if R is None and t is None:
            return
        R = np.eye(3) if R is None else np.asarray(R, dtype=float)
        if R.shape != (3, 3) or not np.isfinite(R).all():
            raise MechanismError(f"{where}: frame.rotation: expected 3 rows of 3 numbers")
        if np.abs(R @ R.T - np.eye(3)).max() > 1e-6 or np.linalg.det(R) < 0:
            raise MechanismError(
                f"{where}: frame.rotation is not a rotation (its rows must be orthonormal to 1e-6, its "
                "determinant +1): give the vehicle's X, Y and Z axes in CMM coordinates as its rows"
            )
        u, _, vt = np.linalg.svd(R)
        R = u @ vt  # the nearest rotation
        t = np.zeros(3) if t is None else _vector(t, f"{where}: frame.translation", "mm")
        for value in (R, t):
            value.setflags(write=False)
        object.__setattr__(self, "R_vehicle_cmm", R)
        object.__setattr__(self, "t_vehicle_cmm", t)

    @property
    def rotation(self) -> np.ndarray:
        """(3, 3): ``R_vehicle_cmm``, the identity without a ``frame`` entry."""
        return np.eye(3) if self.R_vehicle_cmm is None else self.R_vehicle_cmm

    def in_vehicle_frame(self) -> SuspensionSpec:
        """This table with its points in the vehicle frame and no ``frame`` entry (itself if none)."""
        if self.R_vehicle_cmm is None:
            return self
        R, t = self.R_vehicle_cmm, self.t_vehicle_cmm
        patch = None if self.contact_patch is None else R @ self.contact_patch + t
        return replace(
            self,
            wheel_centre=R @ self.wheel_centre + t,
            spin_axis=R @ self.spin_axis,
            contact_patch=patch,
            R_vehicle_cmm=None,
            t_vehicle_cmm=None,
        )

    @property
    def outboard(self) -> np.ndarray:
        """(3,): the outboard direction, +Y on the left, -Y on the right."""
        return np.array([0.0, 1.0 if self.side == "left" else -1.0, 0.0])

    @property
    def ground_point(self) -> np.ndarray:
        """(3,) mm: the contact patch in the reference load case (given, or below the wheel centre)."""
        if self.contact_patch is not None:
            return np.asarray(self.contact_patch, dtype=float)
        return self.wheel_centre - np.array([0.0, 0.0, self.tyre_radius])

    @classmethod
    def from_dict(cls, raw: Any, source: str | None = None) -> SuspensionSpec:
        """Validate the parsed ``[suspension]`` table of a mechanism file."""
        where = f"{source or 'the mechanism'}: [suspension]"
        if not isinstance(raw, dict):
            raise MechanismError(f"{where}: expected a table, [suspension]")
        unknown = sorted(set(raw) - _KEYS)
        if unknown:
            raise MechanismError(f"{where}: unknown key {unknown[0]!r}; expected some of {sorted(_KEYS)}")
        frame = raw.get("frame")
        if frame is not None and (
            not isinstance(frame, dict) or not frame or set(frame) - {"rotation", "translation"}
        ):
            raise MechanismError(
                f"{where}: frame: expected a table {{rotation = [[...], [...], [...]], translation = "
                "[x, y, z]} (x_vehicle = rotation @ x_cmm + translation, mm)"
            )
        frame = frame or {}
        for key in ("upright", "wheel_centre", "spin_axis"):
            if key not in raw:
                raise MechanismError(
                    f"{where}: {key} is missing (required: upright, wheel_centre, spin_axis)"
                )
        return cls(
            upright=raw["upright"],
            wheel_centre=raw["wheel_centre"],
            spin_axis=raw["spin_axis"],
            contact_patch=raw.get("contact_patch"),
            tyre_radius=raw.get("tyre_radius"),
            side=raw.get("side", "left"),
            axle=raw.get("axle"),
            steer_axis=raw.get("steer_axis"),
            chassis=raw.get("chassis"),
            steer_input=raw.get("steer_input", "rack"),
            R_vehicle_cmm=frame.get("rotation"),
            t_vehicle_cmm=frame.get("translation"),
            brakes=raw.get("brakes", "outboard"),
            source=source,
            **{key: raw.get(key) for key in VEHICLE_KEYS},
        )

    def to_toml(self, quote: Callable[[str], str]) -> list[str]:
        """The lines of the ``[suspension]`` table; ``quote(text)`` writes a TOML string."""

        def vector(v: np.ndarray) -> str:
            return "[" + ", ".join(repr(float(x)) for x in v) + "]"

        lines = ["[suspension]", f"side = {quote(self.side)}"]
        if self.axle is not None:
            lines.append(f"axle = {quote(self.axle)}")
        lines.append(f"upright = {quote(self.upright)}")
        if self.chassis is not None:
            lines.append(f"chassis = {quote(self.chassis)}")
        lines += [f"wheel_centre = {vector(self.wheel_centre)}", f"spin_axis = {vector(self.spin_axis)}"]
        if self.contact_patch is not None:
            lines.append(f"contact_patch = {vector(self.contact_patch)}")
        else:
            lines.append(f"tyre_radius = {self.tyre_radius!r}")
        if self.steer_axis is not None:
            lines.append(f"steer_axis = [{quote(self.steer_axis[0])}, {quote(self.steer_axis[1])}]")
        if self.steer_input != "rack":
            lines.append(f"steer_input = {quote(self.steer_input)}")
        if self.R_vehicle_cmm is not None:
            assert self.t_vehicle_cmm is not None  # _check_frame sets both or neither
            rows = ", ".join(vector(row) for row in self.R_vehicle_cmm)
            lines.append(f"frame = {{rotation = [{rows}], translation = {vector(self.t_vehicle_cmm)}}}")
        lines += [f"{key} = {getattr(self, key)!r}" for key in VEHICLE_KEYS if getattr(self, key) is not None]
        if self.brakes != "outboard":
            lines.append(f"brakes = {quote(self.brakes)}")
        return lines

    def check_parts(self, mechanism: Mechanism) -> None:
        """Refuse an upright, chassis or steer-axis joint that the mechanism does not name."""
        where = f"{mechanism.source or 'the mechanism'}: [suspension]"
        if self.upright not in mechanism.parts:
            raise MechanismError(
                f"{where}: upright {self.upright!r} is not a part of any joint; the parts are "
                f"{', '.join(map(repr, mechanism.parts))}"
            )
        if self.chassis is not None and (self.chassis not in mechanism.parts or self.chassis == self.upright):
            raise MechanismError(
                f"{where}: chassis {self.chassis!r} is not another part of the joints; the parts are "
                f"{', '.join(map(repr, mechanism.parts))}"
            )
        if self.chassis is None and len(mechanism.parts) < 2:
            raise MechanismError(f"{where}: the mechanism names no part besides the upright")
        names = [j.name for j in mechanism.joints]
        for name in self.steer_axis or ():
            if name not in names:
                raise MechanismError(
                    f"{where}: steer_axis: no joint {name!r}; the joints are {', '.join(map(repr, names))}"
                )
            from .joints import JOINT_TYPES

            joint = next(j for j in mechanism.joints if j.name == name)
            if not JOINT_TYPES[joint.type].has_location:
                raise MechanismError(
                    f"{where}: steer_axis: joint {name!r} ({joint.type}) has no location; name joints "
                    "with a centre"
                )


def _vehicle_number(raw: Any, key: str, where: str) -> float | None:
    """An entry of :data:`VEHICLE_KEYS` as a float in its range (None if not given)."""
    if raw is None:
        return None
    low, high, what = VEHICLE_KEYS[key]
    number = float(raw) if isinstance(raw, int | float) and not isinstance(raw, bool) else float("nan")
    inside = low < number <= high if key in _LENGTHS else low <= number <= high
    if not inside:  # NaN too
        raise MechanismError(f"{where}: {key}: expected {what}, got {raw!r}")
    return number


def _vector(raw: Any, label: str, unit: str) -> np.ndarray:
    """Three finite numbers within MAX_COORDINATE_MM (a point in ``unit``, or a direction)."""
    out = _three_numbers(raw, label, f"expected three numbers [x, y, z]{' in ' + unit if unit else ''}")
    if not np.isfinite(out).all() or np.abs(out).max() > MAX_COORDINATE_MM:
        raise MechanismError(f"{label}: {out.tolist()} is not finite or beyond {MAX_COORDINATE_MM:.0e} mm")
    out.setflags(write=False)
    return out
