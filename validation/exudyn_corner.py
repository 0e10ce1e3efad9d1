"""The paper's pseudo-McPherson front corner, built and solved in Exudyn: an independent data source.

hardpoints' estimators are otherwise validated on data from its own simulator (``hardpoints.sim``),
which shares their assumptions. This module builds the same corner from Exudyn's own bodies,
joints and springs and lets Exudyn's static solver find each equilibrium; only the design numbers
(hardpoint coordinates, marks, stiffnesses, spring rate and preload) are read from the model file
``mcpherson.toml``. No hardpoints solver, simulator or kinematics code is used to compute the
motion: the marks are Exudyn's solved body points and the truth is read from the markers of
Exudyn's joints, carried by the solved poses.

The corner (mm, N, N*mm/rad; X forward, Y left, Z up; the chassis is Exudyn's ground):

- ``front_arm``, ``rear_arm``: a spherical joint to the spindle each, and a rubber bushing to the
  chassis (``RigidBodySpringDamper``, 6x6 diagonal stiffness in the bushing's axes, intrinsic
  formulation);
- ``steering_rod``: a spherical joint to the spindle (outer) and a spherical joint to the rack
  (inner); its spin about its own axis, which nothing else holds, is held (``rod_spin``) either by
  a torsional spring between rack and rod about the rod axis (``"spring"``, the default: no force,
  no other moment, so the inner joint stays an ideal ball), or as the model file's universal joint
  ``tie_rod_inner`` holds it (``"universal"``: a generic joint that keeps the joint's ``axis``,
  fixed in the rack, perpendicular to its ``axis2``, fixed in the rod, as hardpoints' universal
  joint does);
- ``rack``: a generic joint to the chassis that leaves only the translation along Y free, driven
  by a coordinate constraint on its Y displacement (the hardpoints joint ``spherical_translational``
  between chassis and rod: the ball centre slides on a line fixed in the chassis);
- ``strut_rod``: a generic joint to the spindle that leaves translation along and rotation about
  the strut axis free (a cylindrical joint), an elastic top mount to the chassis (a bushing), and
  the coil spring from the spindle's lower seat to the rod's upper seat;
- the tyre force, vertical, at the contact patch of the spindle.

Nothing here is imported by hardpoints, and hardpoints never imports Exudyn.
"""

from __future__ import annotations

import functools
import tomllib
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

__all__ = [
    "MODEL_FILE",
    "PARTS",
    "JOINTS",
    "IDEAL_JOINTS",
    "REFERENCE",
    "ROD_SPINS",
    "Corner",
    "Poses",
    "JointTruth",
    "paper_load_cases",
    "grid_load_cases",
    "simulate_corner",
    "solved_poses",
    "measurement_of",
    "mechanism",
    "noisy",
]

#: The design numbers: the built-in model file of hardpoints' simulator (read as data, nothing else).
MODEL_FILE = Path(__file__).resolve().parents[1] / "src" / "hardpoints" / "sim" / "models" / "mcpherson.toml"

#: The measured parts, in the order of the points' part axis.
PARTS = ("chassis", "front_arm", "rear_arm", "spindle", "steering_rod")

#: The joints to identify: name -> (hardpoints type, (S1, S2)), as in examples/pseudo_mcpherson.
JOINTS: dict[str, tuple[str, tuple[str, str]]] = {
    "ball_front": ("spherical", ("spindle", "front_arm")),
    "ball_rear": ("spherical", ("spindle", "rear_arm")),
    "tie_rod_outer": ("spherical", ("spindle", "steering_rod")),
    "tie_rod_inner": ("spherical_translational", ("chassis", "steering_rod")),
    "bushing_front": ("elastic", ("chassis", "front_arm")),
    "bushing_rear": ("elastic", ("chassis", "rear_arm")),
    "strut": ("strut", ("spindle", "chassis")),
}

#: The joints that are ideal in the Exudyn model: their truth holds to the solver's precision.
IDEAL_JOINTS = ("ball_front", "ball_rear", "tie_rod_outer", "tie_rod_inner")

#: The reference load case: the design load, rack centred (as ``hardpoints simulate``).
REFERENCE = (4000.0, 0.0)

#: Torsional stiffness (N*mm/rad) holding the steering rod's spin about its own axis.
ROD_SPIN_STIFFNESS = 1.0e4

#: What may hold the steering rod's spin (``simulate_corner(rod_spin=...)``).
ROD_SPINS = ("spring", "universal")

#: Newton tolerances of Exudyn's static solver: the residual (N and N*mm) stalls near 1e-7.
NEWTON_ABSOLUTE = 5e-7
NEWTON_RELATIVE = 1e-13


@dataclass(frozen=True)
class JointTruth:
    """The true joint in the world (chassis, CMM) frame in every load case.

    Attributes
    ----------
    location : ndarray, shape (L, 3), mm
        The centre carried by the joint element's first Exudyn body (a ball: the spindle or the
        rack side; a bushing or the top mount: the chassis side).
    other : ndarray, shape (L, 3), mm
        The same centre carried by the element's second body; equal to ``location`` to the
        solver's precision for an ideal joint, apart by the deflection for an elastic one.
    axis : ndarray, shape (L, 3), or None
        Unit axis: the rack's line (fixed in the chassis) for ``tie_rod_inner``, the strut axis
        (fixed in the spindle) for ``strut``.
    """

    location: np.ndarray
    other: np.ndarray
    axis: np.ndarray | None = None


@dataclass(frozen=True)
class Corner:
    """Exudyn's equilibria of the corner in a set of load cases.

    Attributes
    ----------
    points : ndarray, shape (L, P, M, 3), mm
        World coordinates of mark ``m`` of part ``p`` in load case ``l`` (noise-free).
    parts : tuple of str, length P
    marks : tuple of tuple of str, length P
    labels : tuple of str, length L
        ``fz<N>_rack<mm>``, as ``hardpoints simulate`` labels them.
    loads : ndarray, shape (L, 2)
        Tyre force (N) and rack travel (mm) of each load case.
    truth : dict of str to JointTruth
        Every joint of :data:`JOINTS`.
    constraint_violation_mm : float
        The largest violation of an ideal joint Exudyn leaves over the load cases: a ball's two
        centres apart, the rod's point off the spindle's strut line, the rack off its line.
    """

    points: np.ndarray
    parts: tuple[str, ...]
    marks: tuple[tuple[str, ...], ...]
    labels: tuple[str, ...]
    loads: np.ndarray
    truth: dict[str, JointTruth]
    constraint_violation_mm: float

    @property
    def reference_index(self) -> int:
        """Index of the reference load case (:data:`REFERENCE`) in :attr:`labels`."""
        return self.labels.index(label_of(*REFERENCE))


# ------------------------------------------------------------------------------------- load cases
def label_of(fz: float, rack: float) -> str:
    """The label ``hardpoints simulate`` gives a load case: ``fz4000_rack-40``."""
    return f"fz{fz:g}_rack{rack:g}"


def paper_load_cases() -> list[tuple[float, float]]:
    """The paper's 9 load cases: Fz = 1, 4, 7 kN times rack = -40, 0, +40 mm (Fz slowest)."""
    return [(fz, rack) for fz in (1000.0, 4000.0, 7000.0) for rack in (-40.0, 0.0, 40.0)]


def grid_load_cases() -> list[tuple[float, float]]:
    """25 load cases: Fz = 1 to 7 kN in 5 steps times rack = -40 to +40 mm in 5 steps."""
    return [(fz, rack) for fz in np.linspace(1000.0, 7000.0, 5) for rack in np.linspace(-40.0, 40.0, 5)]


# ------------------------------------------------------------------------------------- the model
def _design() -> dict[str, Any]:
    with MODEL_FILE.open("rb") as handle:
        return tomllib.load(handle)


def _direction(raw: Any, hardpoints: dict[str, np.ndarray]) -> np.ndarray:
    """A unit direction given as [ux, uy, uz] or as two hardpoint names."""
    vector = hardpoints[raw[1]] - hardpoints[raw[0]] if isinstance(raw[0], str) else np.asarray(raw, float)
    return vector / np.linalg.norm(vector)


def _frame_with_z(z: np.ndarray) -> np.ndarray:
    """(3, 3) rotation whose third column is ``z``."""
    helper = np.array([1.0, 0.0, 0.0]) if abs(z[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    x = np.cross(helper, z)
    x /= np.linalg.norm(x)
    return np.column_stack([x, np.cross(z, x), z])


def _frame_with_x(x: np.ndarray) -> np.ndarray:
    """(3, 3) rotation whose first column is ``x``."""
    frame = _frame_with_z(x)
    return np.column_stack([frame[:, 2], frame[:, 0], frame[:, 1]])


#: The model elements of each moving body, whose mean (with its marks) is the body's reference point.
_FEATURES = {
    "front_arm": ("front_ball", "front_bushing"),
    "rear_arm": ("rear_ball", "rear_bushing"),
    "spindle": ("front_ball", "rear_ball", "tie_rod_outer", "strut_lower", "contact_patch"),
    "steering_rod": ("tie_rod_outer", "tie_rod_inner"),
    "strut_rod": ("strut_lower", "top_mount"),
    "rack": ("tie_rod_inner",),
}


class _ExudynCorner:
    """The Exudyn system of the corner, with the items the load cases and the truth need."""

    def __init__(self, bushing_scale: float, rod_spin: str = "spring") -> None:
        import exudyn as exu
        from exudyn.utilities import InertiaCuboid

        self.exu = exu
        design = _design()
        hp = {name: np.asarray(value, float) for name, value in design["hardpoints"].items()}
        self.marks = {
            body: {mark: np.asarray(xyz, float) for mark, xyz in design["bodies"][body]["marks"].items()}
            for body in PARTS
        }
        self.container = exu.SystemContainer()
        mbs = self.mbs = self.container.AddSystem()
        self.bodies: dict[str, Any] = {"chassis": mbs.CreateGround(referencePosition=[0.0, 0.0, 0.0])}
        self.origin = {"chassis": np.zeros(3)}
        for body, features in _FEATURES.items():
            points = [hp[f] for f in features] + list(self.marks.get(body, {}).values())
            self.origin[body] = np.mean(points, axis=0)
            # statics: the inertia only has to be regular (a 100 mm cube of 1 kg, in t and mm)
            self.bodies[body] = mbs.CreateRigidBody(
                referencePosition=self.origin[body],
                inertia=InertiaCuboid(density=1e-9, sideLengths=[100.0, 100.0, 100.0]),
                nodeType=exu.NodeType.RotationEulerParameters,
            )
        self.elements: dict[str, Any] = {}
        for name, (a, b) in {
            "front_ball": ("spindle", "front_arm"),
            "rear_ball": ("spindle", "rear_arm"),
            "tie_rod_outer": ("spindle", "steering_rod"),
            "tie_rod_inner": ("rack", "steering_rod"),
        }.items():
            self.elements[name] = mbs.CreateSphericalJoint(
                itemNumbers=[self.bodies[a], self.bodies[b]], position=hp[name], useGlobalFrame=True
            )
        if rod_spin == "spring":
            rod_axis = _direction(["tie_rod_inner", "tie_rod_outer"], hp)
            self._bushing("rod_spin", "rack", "steering_rod", hp["tie_rod_inner"], _frame_with_z(rod_axis),
                          [0.0, 0.0, 0.0, 0.0, 0.0, ROD_SPIN_STIFFNESS])  # fmt: skip
        elif rod_spin == "universal":
            self._universal(next(j for j in design["joints"] if j["name"] == "tie_rod_inner"), hp)
        else:
            raise ValueError(f"rod_spin must be one of {ROD_SPINS}, got {rod_spin!r}")
        rack = next(j for j in design["joints"] if j["name"] == "rack_slide")
        if not np.allclose(_direction(rack["axis"], hp), [0.0, 1.0, 0.0]):
            raise ValueError(f"{MODEL_FILE}: the rack must slide along +Y (its drive is the Y coordinate)")
        self.rack_axis = np.array([0.0, 1.0, 0.0])
        self.elements["rack_slide"] = mbs.CreateGenericJoint(
            itemNumbers=[self.bodies["chassis"], self.bodies["rack"]],
            position=hp["tie_rod_inner"],
            rotationMatrixAxes=np.eye(3),
            constrainedAxes=[1, 0, 1, 1, 1, 1],
            useGlobalFrame=True,
        )
        # the drive: the rack node's coordinate 1 is its Y displacement from the design position
        self.rack_drive = mbs.CreateCoordinateConstraint(
            itemNumbers=[None, self.bodies["rack"]], coordinates=[None, 1], offset=0.0
        )
        strut_axis = _direction(["strut_lower", "top_mount"], hp)
        self.elements["strut_slide"] = mbs.CreateGenericJoint(
            itemNumbers=[self.bodies["spindle"], self.bodies["strut_rod"]],
            position=hp["strut_lower"],
            rotationMatrixAxes=_frame_with_z(strut_axis),
            constrainedAxes=[1, 1, 0, 1, 1, 0],
            useGlobalFrame=True,
        )
        for bushing in design["bushings"]:
            a, b = bushing["bodies"]
            axis = _direction(bushing["axis"], hp)
            stiffness = bushing_scale * np.array(
                [bushing[k] for k in ("axial", "radial", "radial", "torsional", "conical", "conical")]
            )
            self._bushing(bushing["name"], a, b, hp[bushing["at"]], _frame_with_x(axis), stiffness)
        spring = design["springs"][0]
        lower, upper = hp[spring["from"]], hp[spring["to"]]
        length = float(np.linalg.norm(upper - lower))
        a, b = spring["bodies"]
        mbs.CreateSpringDamper(
            itemNumbers=[self.bodies[a], self.bodies[b]],
            localPosition0=lower - self.origin[a],
            localPosition1=upper - self.origin[b],
            stiffness=float(spring["rate"]),
            damping=0.0,
            referenceLength=length + float(spring["preload"]) / float(spring["rate"]),  # compressed
        )
        tyre = design["loads"][0]
        self.tyre_direction = _direction(tyre["direction"], hp)
        self.tyre = mbs.CreateForce(
            itemNumber=self.bodies[tyre["body"]],
            localPosition=hp[tyre["at"]] - self.origin[tyre["body"]],
            loadVector=[0.0, 0.0, 0.0],
        )
        mbs.Assemble()
        self.settings = self._settings()

    def _bushing(self, name: str, a: str, b: str, at: np.ndarray, axes: np.ndarray, stiffness: Any) -> None:
        self.elements[name] = self.mbs.CreateRigidBodySpringDamper(
            itemNumbers=[self.bodies[a], self.bodies[b]],
            localPosition0=at - self.origin[a],
            localPosition1=at - self.origin[b],
            stiffness=np.diag(stiffness),
            damping=np.zeros((6, 6)),
            rotationMatrixJoint=axes,
            useGlobalFrame=True,
            useIntrinsicFormulation=True,
        )

    def _universal(self, joint: dict[str, Any], hp: dict[str, np.ndarray]) -> None:
        """The spin part of the universal joint ``joint`` of the model file, between rack and rod.

        Exudyn's generic joint with only its rotation about the joint's z axis locked keeps its x
        axis, fixed in the first body, perpendicular to its y axis, fixed in the second: with the
        columns (``axis``, ``axis2``, their cross product) that is the universal joint's one
        constraint. Its centre is held by the spherical joint ``tie_rod_inner`` already.
        """
        a, b = joint["bodies"]
        axis, axis2 = (_direction(joint[key], hp) for key in ("axis", "axis2"))
        if abs(axis @ axis2) > 1e-5:
            raise ValueError(f"{MODEL_FILE}: {joint['name']}: axis and axis2 must be perpendicular")
        axis2 = axis2 - (axis2 @ axis) * axis
        axis2 /= np.linalg.norm(axis2)
        self.elements["rod_spin"] = self.mbs.CreateGenericJoint(
            itemNumbers=[self.bodies[a], self.bodies[b]],
            position=hp[joint["at"]],
            rotationMatrixAxes=np.column_stack([axis, axis2, np.cross(axis, axis2)]),
            constrainedAxes=[0, 0, 0, 0, 0, 1],
            useGlobalFrame=True,
        )

    def _settings(self) -> Any:
        exu = self.exu
        settings = exu.SimulationSettings()
        settings.staticSolver.newton.relativeTolerance = NEWTON_RELATIVE
        settings.staticSolver.newton.absoluteTolerance = NEWTON_ABSOLUTE
        settings.staticSolver.newton.maxIterations = 40
        settings.staticSolver.numberOfLoadSteps = 1
        settings.staticSolver.useLoadFactor = False
        settings.staticSolver.verboseMode = 0
        settings.solution.file.write = False
        settings.linearSolver.solverType = exu.LinearSolverType.EXUdense
        return settings

    # ------------------------------------------------------------------ one load case
    def solve(self, fz: float, rack: float) -> None:
        """Solve the equilibrium at tyre force ``fz`` (N) and rack travel ``rack`` (mm).

        Exudyn's static solver starts every solve from the design position (its initial state),
        so a load case's equilibrium does not depend on the others.
        """
        self.mbs.SetLoadParameter(self.tyre, "loadVector", (float(fz) * self.tyre_direction).tolist())
        self.mbs.SetObjectParameter(self.rack_drive, "offset", float(rack))
        self.exu.SolveStatic(self.mbs, self.settings)

    def mark_positions(self) -> np.ndarray:
        """(P, M, 3) mm: every mark, from Exudyn's solved poses."""
        return np.array([[self.point(body, xyz) for xyz in self.marks[body].values()] for body in PARTS])

    def point(self, body: str, design: np.ndarray) -> np.ndarray:
        """(3,) mm: the point of ``body`` at ``design`` (design position), where it is now."""
        if body == "chassis":
            return np.array(design, float)
        return np.asarray(
            self.mbs.GetObjectOutputBody(
                self.bodies[body],
                self.exu.OutputVariableType.Position,
                localPosition=design - self.origin[body],
            )
        )

    def marker_positions(self, element: str) -> tuple[np.ndarray, np.ndarray]:
        """(3,), (3,) mm: the positions of an element's two markers (its centre on body 0, body 1)."""
        m0, m1 = self.mbs.GetObject(self.elements[element])["markerNumbers"]
        position = self.exu.OutputVariableType.Position
        return np.asarray(self.mbs.GetMarkerOutput(m0, position)), np.asarray(
            self.mbs.GetMarkerOutput(m1, position)
        )

    def marker_axis(self, element: str, column: int) -> np.ndarray:
        """(3,): a column of an element's joint axes on its body 0, in the world frame now.

        The joint axes are the rotation of the element's first marker (its ``localHT``, where
        ``Create...`` puts the axes given) times the element's ``rotationMarker0``, carried by the
        solved rotation of the marker's body.
        """
        item = self.mbs.GetObject(self.elements[element])
        marker = self.mbs.GetMarker(item["markerNumbers"][0])
        local = np.asarray(marker["localHT"])[:3, :3] if "localHT" in marker else np.eye(3)
        body = self.mbs.GetObject(marker["bodyNumber"])
        carried = np.eye(3) if body["objectType"] == "Ground" else self._rotation(marker["bodyNumber"])
        return carried @ local @ np.asarray(item["rotationMarker0"])[:, column]

    def _rotation(self, body: Any) -> np.ndarray:
        """(3, 3): the solved rotation of the body with object number ``body``."""
        return np.asarray(
            self.mbs.GetObjectOutputBody(
                body, self.exu.OutputVariableType.RotationMatrix, localPosition=[0, 0, 0]
            )
        ).reshape(3, 3)


# ------------------------------------------------------------------------------------- the data
#: Each joint's Exudyn elements: its location element, and its axis element and axis column.
_TRUTH_ELEMENTS: dict[str, tuple[str, tuple[str, int] | None]] = {
    "ball_front": ("front_ball", None),
    "ball_rear": ("rear_ball", None),
    "tie_rod_outer": ("tie_rod_outer", None),
    "tie_rod_inner": ("tie_rod_inner", ("rack_slide", 1)),
    "bushing_front": ("bushing_B", None),
    "bushing_rear": ("bushing_A", None),
    "strut": ("top_mount", ("strut_slide", 2)),
}

#: The spherical joints of the Exudyn model.
_BALLS = ("front_ball", "rear_ball", "tie_rod_outer", "tie_rod_inner")


@functools.lru_cache(maxsize=4)
def _system(bushing_scale: float, rod_spin: str) -> _ExudynCorner:
    return _ExudynCorner(bushing_scale, rod_spin)


def _off_line(point: np.ndarray, origin: np.ndarray, axis: np.ndarray) -> float:
    """Distance (mm) of ``point`` from the line through ``origin`` along the unit ``axis``."""
    d = point - origin
    return float(np.linalg.norm(d - (d @ axis) * axis))


def _violation(system: _ExudynCorner) -> float:
    """The largest violation (mm) of an ideal joint in the current equilibrium: a ball's two
    centres apart, the rack's point off its line in the chassis, the rod's off the spindle's."""
    gaps = [float(np.linalg.norm(np.subtract(*system.marker_positions(name)))) for name in _BALLS]
    for element, column in (("rack_slide", 1), ("strut_slide", 2)):
        on_a, on_b = system.marker_positions(element)
        gaps.append(_off_line(on_b, on_a, system.marker_axis(element, column)))
    return max(gaps)


@functools.lru_cache(maxsize=8)
def _simulate(load_cases: tuple[tuple[float, float], ...], bushing_scale: float, rod_spin: str) -> Corner:
    system = _system(bushing_scale, rod_spin)
    points, locations, others, axes, violations = [], [], [], [], []
    for fz, rack in load_cases:
        system.solve(fz, rack)
        points.append(system.mark_positions())
        pairs = [system.marker_positions(element) for element, _ in _TRUTH_ELEMENTS.values()]
        locations.append([p[0] for p in pairs])
        others.append([p[1] for p in pairs])
        axes.append(
            [
                np.full(3, np.nan) if spec is None else system.marker_axis(*spec)
                for _, spec in _TRUTH_ELEMENTS.values()
            ]
        )
        violations.append(_violation(system))
    location, other, axis = (np.array(x) for x in (locations, others, axes))
    truth = {
        name: JointTruth(
            location=location[:, j], other=other[:, j], axis=None if spec is None else axis[:, j]
        )
        for j, (name, (_, spec)) in enumerate(_TRUTH_ELEMENTS.items())
    }
    array = np.array(points)
    array.setflags(write=False)
    return Corner(
        points=array,
        parts=PARTS,
        marks=tuple(tuple(system.marks[p]) for p in PARTS),
        labels=tuple(label_of(fz, rack) for fz, rack in load_cases),
        loads=np.array(load_cases, float),
        truth=truth,
        constraint_violation_mm=float(max(violations)),
    )


def simulate_corner(
    load_cases: Sequence[tuple[float, float]], *, bushing_scale: float = 1.0, rod_spin: str = "spring"
) -> Corner:
    """Exudyn's equilibria of the corner in ``load_cases``, with marks and truth (cached per process).

    Parameters
    ----------
    load_cases : sequence of (float, float)
        Tyre force (N, vertical, at the contact patch) and rack travel (mm, along +Y) of each load
        case. It must hold the reference :data:`REFERENCE` (4000 N, 0 mm).
    bushing_scale : float
        Every bushing's (and the top mount's) stiffnesses times this factor.
    rod_spin : {"spring", "universal"}
        What holds the steering rod's spin about its axis (the module docstring).

    Returns
    -------
    Corner
        The marks (L, P, M, 3) mm in the world (chassis) frame, noise-free, the labels, the truth
        of every joint in every load case and the largest constraint violation Exudyn left.
    """
    cases = tuple((float(fz), float(rack)) for fz, rack in load_cases)
    if label_of(*REFERENCE) not in {label_of(*c) for c in cases}:
        raise ValueError(f"the load cases must hold the reference {label_of(*REFERENCE)}")
    if rod_spin not in ROD_SPINS:
        raise ValueError(f"rod_spin must be one of {ROD_SPINS}, got {rod_spin!r}")
    return _simulate(cases, float(bushing_scale), rod_spin)


@dataclass(frozen=True)
class Poses:
    """Exudyn's solved body poses and connector deflections in a set of load cases.

    Attributes
    ----------
    bodies : tuple of str
        The chassis and the moving bodies (the model file's names).
    R : ndarray, shape (L, N, 3, 3)
        Rotation of every body from its design pose: ``x = R @ x_design + t``.
    t : ndarray, shape (L, N, 3), mm
    deflections : dict of str to ndarray, shape (L, 6)
        Per bushing of the model file (and the rod's spin spring, if it has one): Exudyn's
        ``DisplacementLocal`` (mm) and ``Rotation`` (rad) outputs, in its joint axes.
    """

    bodies: tuple[str, ...]
    R: np.ndarray
    t: np.ndarray
    deflections: dict[str, np.ndarray]


def solved_poses(
    load_cases: Sequence[tuple[float, float]], *, bushing_scale: float = 1.0, rod_spin: str = "spring"
) -> Poses:
    """Exudyn's body poses and connector deflections in ``load_cases`` (as :func:`simulate_corner`)."""
    system = _system(float(bushing_scale), rod_spin)
    exu, mbs = system.exu, system.mbs
    bodies = tuple(system.bodies)
    connectors = [bushing["name"] for bushing in _design()["bushings"]]
    connectors += ["rod_spin"] if rod_spin == "spring" else []
    R, t, deflections = [], [], {name: [] for name in connectors}
    for fz, rack in load_cases:
        system.solve(fz, rack)
        R.append([np.eye(3) if b == "chassis" else system._rotation(system.bodies[b]) for b in bodies])
        t.append([system.point(b, np.zeros(3)) for b in bodies])
        for name in connectors:
            deflections[name].append(
                np.concatenate(
                    [
                        mbs.GetObjectOutput(system.elements[name], variable)
                        for variable in (
                            exu.OutputVariableType.DisplacementLocal,
                            exu.OutputVariableType.Rotation,
                        )
                    ]
                )
            )
    return Poses(bodies, np.array(R), np.array(t), {k: np.array(v) for k, v in deflections.items()})


def noisy(points: np.ndarray, noise_mm: float, rng: np.random.Generator) -> np.ndarray:
    """``points`` with Gaussian noise of ``noise_mm`` (1-sigma, mm) on every coordinate."""
    return points + rng.normal(0.0, noise_mm, size=points.shape)


def measurement_of(corner: Corner, points: np.ndarray | None = None) -> Any:
    """The corner's marks (or ``points``, the same shape: a noisy copy) as a ``hardpoints.Measurement``.

    The reference load case is :data:`REFERENCE`; the joints found are then in the world frame
    of that load case, the frame of the truth.
    """
    import hardpoints as hp

    return hp.Measurement(
        points=corner.points if points is None else points,
        load_cases=corner.labels,
        parts=corner.parts,
        marks=corner.marks,
        reference=label_of(*REFERENCE),
        source="Exudyn pseudo-McPherson corner",
    )


def mechanism(joints: Sequence[str] = tuple(JOINTS)) -> Any:
    """The ``hardpoints.Mechanism`` of ``joints`` (names of :data:`JOINTS`; by default all of them)."""
    import hardpoints as hp

    return hp.Mechanism(
        name="pseudo McPherson, front left (Exudyn)",
        joints=tuple(hp.JointSpec(name=n, type=JOINTS[n][0], parts=JOINTS[n][1]) for n in joints),
    )
