"""Exact synthetic motions that obey each joint type, and a pseudo-McPherson-like scene.

These constructions are the independent truth of the tests and of the shipped example:
every ideal joint holds to rounding error, by construction, with no solver involved. (The
elastokinematic simulator, ``hardpoints.sim``, is the physical counterpart.)

Frame names follow the package rule: ``R_a_b, t_a_b`` map frame b to frame a.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .geometry import cross, matrices_from_rotvecs
from .joints import JOINT_TYPES, JointType, joint_type
from .measurement import Measurement
from .mechanism import JointSpec, Mechanism

__all__ = [
    "rotations_about",
    "random_rotations",
    "minimal_rotation",
    "joint_motion",
    "measure_scene",
    "PseudoMcPherson",
    "pseudo_mcpherson",
    "sweep_positions",
    "two_part_scene",
    "ball_turned_in_a_plane",
]


def rotations_about(axis: np.ndarray, angles: np.ndarray) -> np.ndarray:
    """Rotations by ``angles`` (rad, shape (L,)) about the unit ``axis`` (3,): shape (L, 3, 3)."""
    axis = np.asarray(axis, dtype=float) / np.linalg.norm(axis)
    return matrices_from_rotvecs(np.asarray(angles, dtype=float)[:, None] * axis)


def random_rotations(rng: np.random.Generator, n: int, max_angle_deg: float) -> np.ndarray:
    """``n`` rotations about random axes by random angles up to ``max_angle_deg``: (n, 3, 3)."""
    axes = rng.normal(size=(n, 3))
    axes /= np.linalg.norm(axes, axis=1, keepdims=True)
    angles = np.radians(rng.uniform(-max_angle_deg, max_angle_deg, size=n))
    return matrices_from_rotvecs(angles[:, None] * axes)


def minimal_rotation(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The smallest rotations carrying directions ``a`` onto ``b`` (both (L, 3)): (L, 3, 3)."""
    a = a / np.linalg.norm(a, axis=-1, keepdims=True)
    b = b / np.linalg.norm(b, axis=-1, keepdims=True)
    axis = cross(a, b)
    sin = np.linalg.norm(axis, axis=-1)
    angle = np.arctan2(sin, np.einsum("li,li->l", a, b))
    unit = np.divide(axis, sin[:, None], out=np.zeros_like(axis), where=sin[:, None] > 1e-15)
    return matrices_from_rotvecs(angle[:, None] * unit)


def joint_motion(
    kind: str | JointType,
    rng: np.random.Generator,
    n_cases: int,
    *,
    centre: np.ndarray,
    axis: np.ndarray | None = None,
    axis2: np.ndarray | None = None,
    max_angle_deg: float = 10.0,
    max_travel_mm: float = 40.0,
) -> tuple[np.ndarray, np.ndarray]:
    """Motions of S2 seen from S1 that obey a joint exactly; the first case is the identity.

    The motion follows the type's flags (:class:`~hardpoints.joints.JointType`, Notes): no
    location, no turn; a second axis, turns about both axes through the centre; a location on
    the axis, turns about the axis; else any turn about the centre; and a sliding type adds a
    travel along the axis. An elastic type moves as its ideal counterpart: the motions here are
    exact (its deflections are :mod:`hardpoints.sim`'s).

    Parameters
    ----------
    kind : str or JointType
        A joint type of :data:`hardpoints.joints.JOINT_TYPES`, or its name.
    rng : numpy.random.Generator
    n_cases : int
        Number of load cases L, the reference (identity) included.
    centre : array_like, shape (3,), mm
        Joint centre, or a point of the axis or line, in the reference configuration.
    axis : array_like, shape (3,)
        Revolute/cylindrical axis, prismatic direction, universal axis of S1, line of a
        sphere-on-line joint.
    axis2 : array_like, shape (3,)
        Universal joint: the axis of S2, perpendicular to ``axis``.
    max_angle_deg : float
        Turns are drawn up to this angle, degrees.
    max_travel_mm : float
        Travels are drawn up to this length, mm.

    Returns
    -------
    R_1_2 : ndarray, shape (L, 3, 3)
    t_1_2 : ndarray, shape (L, 3), mm
    """
    joint = joint_type(kind) if isinstance(kind, str) else kind
    name = joint.name
    c = np.asarray(centre, dtype=float)
    angles = np.radians(rng.uniform(-max_angle_deg, max_angle_deg, size=n_cases))
    angles[0] = 0.0
    travel = rng.uniform(-max_travel_mm, max_travel_mm, size=n_cases)
    travel[0] = 0.0
    u = _unit_axis(axis, name) if joint.has_axis else None
    if not joint.has_location:  # slides only
        R = np.repeat(np.eye(3)[None], n_cases, axis=0)
    elif u is not None and joint.has_axis2:  # about the axis of S1, then the axis of S2
        beta = np.radians(rng.uniform(-max_angle_deg, max_angle_deg, size=n_cases))
        beta[0] = 0.0
        R = rotations_about(u, angles) @ rotations_about(_given(axis2, "axis2", name), beta)
    elif u is not None and joint.location_on_axis:  # about the axis
        R = rotations_about(u, angles)
    else:  # any turn about the centre
        R = random_rotations(rng, n_cases, max_angle_deg)
        R[0] = np.eye(3)
    slide = travel[:, None] * u if u is not None and joint.slides else np.zeros((n_cases, 3))
    return R, (c + slide - R @ c if joint.has_location else slide)


def _given(value: np.ndarray | None, name: str, kind: str) -> np.ndarray:
    """``value`` as floats, or a ValueError saying that a ``kind`` joint's motion needs ``name``."""
    if value is None:
        raise ValueError(f"a {kind} joint's motion needs {name}, a direction (3,)")
    return np.asarray(value, dtype=float)


def _unit_axis(axis: np.ndarray | None, kind: str) -> np.ndarray:
    """``axis`` (3,) scaled to unit length; a ValueError if it is missing."""
    u = _given(axis, "axis", kind)
    return u / np.linalg.norm(u)


def measure_scene(
    poses: dict[str, tuple[np.ndarray, np.ndarray]],
    marks: dict[str, np.ndarray],
    *,
    rng: np.random.Generator | None = None,
    noise_mm: float = 0.0,
    body_motion: bool = False,
    labels: list[str] | None = None,
) -> Measurement:
    """The measurement of parts moving with the given poses.

    Parameters
    ----------
    poses : dict of part -> (R_world_part (L, 3, 3), t_world_part (L, 3) mm)
    marks : dict of part -> ndarray (M, 3), mm
        Mark coordinates in the reference configuration (= the part's frame).
    rng : numpy.random.Generator, optional
        Needed for noise or body motion.
    noise_mm : float
        Gaussian noise, 1-sigma per coordinate.
    body_motion : bool
        Apply one extra random rigid motion of the whole scene to every load case but the
        first (the car body moves and the CMM is re-placed): up to 2 degrees and 50 mm.
    labels : list of str, optional
        Load-case labels; default "0", "1", ...
    """
    parts = list(marks)
    n_cases = len(next(iter(poses.values()))[0])
    n_slots = max(len(m) for m in marks.values())
    points = np.full((n_cases, len(parts), n_slots, 3), np.nan)
    for p, part in enumerate(parts):
        R, t = poses[part]
        local = np.asarray(marks[part], dtype=float)
        points[:, p, : len(local)] = np.einsum("lij,mj->lmi", R, local) + t[:, None, :]
    if body_motion or noise_mm:
        if rng is None:
            raise ValueError(
                "measure_scene: body_motion and noise_mm need a random generator; give "
                "rng=np.random.default_rng(seed)"
            )
        if body_motion:
            G = random_rotations(rng, n_cases, 2.0)
            G[0] = np.eye(3)
            g = rng.uniform(-50, 50, size=(n_cases, 3))
            g[0] = 0.0
            points = np.einsum("lij,lpmj->lpmi", G, points) + g[:, None, None, :]
        if noise_mm:
            points = points + rng.normal(scale=noise_mm, size=points.shape)
    return Measurement(
        points=points,
        load_cases=tuple(labels or [str(l) for l in range(n_cases)]),
        parts=tuple(parts),
        marks=tuple(tuple(str(k + 1) for k in range(len(marks[p]))) for p in parts),
    )


@dataclass(frozen=True, eq=False)
class PseudoMcPherson:
    """A synthetic pseudo-McPherson corner: its measurement, mechanism and true joints.

    Attributes
    ----------
    measurement : Measurement
    mechanism : Mechanism
    truth : dict of str to dict
        Per joint: ``{"location": (3,), "axis": (3,) or None}``, mm, reference frame.
    poses : dict of part -> (R_world_part, t_world_part)
        The exact poses (before any body motion).
    """

    measurement: Measurement
    mechanism: Mechanism
    truth: dict[str, dict[str, np.ndarray | None]]
    poses: dict[str, tuple[np.ndarray, np.ndarray]]


# Hardpoints of the front-left corner, mm, paper frame (X forward, Y left, Z up, origin
# midway between the contact patches). Typical of a small car; not taken from any one model.
_HARDPOINTS = {
    "ball_front": np.array([10.0, 690.0, 135.0]),
    "ball_rear": np.array([-25.0, 700.0, 128.0]),
    "bushing_front": np.array([15.0, 370.0, 140.0]),
    "bushing_rear": np.array([-290.0, 400.0, 150.0]),
    "tie_rod_outer": np.array([-140.0, 660.0, 185.0]),
    "tie_rod_inner": np.array([-155.0, 300.0, 195.0]),
    "top_mount": np.array([-25.0, 560.0, 690.0]),
}
_MARKS = {
    "chassis": [[120.0, 420.0, 300.0], [-320.0, 380.0, 260.0], [-60.0, 480.0, 640.0], [60.0, 330.0, 120.0]],
    "spindle": [[80.0, 700.0, 330.0], [-60.0, 690.0, 380.0], [20.0, 660.0, 220.0], [-20.0, 650.0, 450.0]],
    "front_arm": [[20.0, 460.0, 145.0], [12.0, 600.0, 132.0], [45.0, 520.0, 150.0], [-15.0, 560.0, 125.0]],
    "rear_arm": [[-220.0, 470.0, 145.0], [-120.0, 600.0, 135.0], [-200.0, 540.0, 125.0],
                 [-150.0, 500.0, 160.0]],
    "steering_rod": [[-150.0, 380.0, 193.0], [-146.0, 560.0, 188.0], [-158.0, 470.0, 205.0],
                     [-140.0, 430.0, 180.0]],
}  # fmt: skip


def sweep_positions(
    n_frames: int, *, travel_mm: float = 30.0, rack_mm: float = 40.0
) -> tuple[np.ndarray, np.ndarray]:
    """A continuous sweep of the pseudo-McPherson corner, as a tracking system records it.

    The wheel travels ``travel_mm * sin`` over 3 cycles while the rack travels ``rack_mm * sin``
    over 1, so that every frame is a new combination; frame 0 is the design position (0, 0).

    Returns
    -------
    travel, rack_travel : ndarray, shape (n_frames,), mm
        Arguments of :func:`pseudo_mcpherson`.
    """
    phase = np.linspace(0.0, 2.0 * np.pi, n_frames)
    return travel_mm * np.sin(3.0 * phase), rack_mm * np.sin(phase)


def _close_the_loop(
    hp: dict[str, np.ndarray],
    strut_axis: np.ndarray,
    rack: np.ndarray,
    travel: np.ndarray,
    rack_travel: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """Spindle poses that keep both arms' lengths and the tie rod's length, the top mount on the
    strut axis, for a prescribed wheel-centre travel (mm, along Z) and rack travel (mm).

    Unknowns per position: the spindle's rotation vector and its slide along the strut axis; four
    equations, solved for every position at once by Newton's method (central-difference
    Jacobian) until the largest equation is below 1e-11 mm.
    """
    from scipy.spatial.transform import Rotation

    top = hp["top_mount"]
    spindle = np.array([hp["ball_front"], hp["ball_rear"], hp["tie_rod_outer"]])  # (3, 3)
    inboard = np.array([hp["bushing_front"], hp["bushing_rear"], hp["tie_rod_inner"]])
    lengths = np.linalg.norm(spindle - inboard, axis=1)
    wheel_centre = np.array([0.0, 730.0, 300.0])
    travel, rack_travel = np.asarray(travel, dtype=float), np.asarray(rack_travel, dtype=float)
    ends = np.repeat(inboard[None], len(travel), axis=0)  # (N, 3, 3)
    ends[:, 2] += rack_travel[:, None] * rack

    def pose(x):
        R = Rotation.from_rotvec(x[:, :3]).as_matrix()
        return R, top - np.einsum("nij,nj->ni", R, top + x[:, 3:] * strut_axis)

    def equations(x):  # (N, 4)
        R, t = pose(x)
        moved = np.einsum("nij,kj->nki", R, spindle) + t[:, None]
        centre = np.einsum("nij,j->ni", R, wheel_centre) + t
        gaps = np.linalg.norm(moved - ends, axis=-1) - lengths
        return np.concatenate([gaps, (centre[:, 2] - wheel_centre[2] - travel)[:, None]], axis=1)

    x = np.zeros((len(travel), 4))
    h = 1e-6
    for _ in range(50):
        f = equations(x)
        if np.abs(f).max(initial=0.0) < 1e-11:
            break
        J = np.stack([(equations(x + h * e) - equations(x - h * e)) / (2 * h) for e in np.eye(4)], axis=-1)
        x = x - np.linalg.solve(J, f[..., None])[..., 0]
    else:
        raise RuntimeError("the pseudo-McPherson loop did not close: a position beyond its reach")
    return pose(x)


def pseudo_mcpherson(
    rng: np.random.Generator | None = None,
    *,
    noise_mm: float = 0.0,
    body_motion: bool = False,
    travel: np.ndarray | None = None,
    rack_travel: np.ndarray | None = None,
) -> PseudoMcPherson:
    """A pseudo-McPherson corner moved through 9 positions, every joint exact (rigid kinematics).

    A closed kinematic loop: the spindle plate hangs on the front and rear arms (ball joints
    to the spindle, bushing centres fixed on the chassis), its strut axis slides through the
    chassis top mount, and the steering rod links the spindle to the rack, which slides along
    Y. The 9 positions are a wheel-centre travel of -30, 0, +30 mm times a rack travel of
    -40, 0, +40 mm (the paper's range), the reference (0, 0) first.

    ``travel`` and ``rack_travel`` (mm, shape (N,)) give other positions instead, the first one
    the reference: a continuous sweep of N frames, as optical tracking records it
    (:func:`sweep_positions`).

    The bushings are ideal here (their centres do not move): declared ``elastic`` in the
    mechanism, they are found exactly. ``hardpoints.sim`` models real, deflecting bushings.
    """
    rng = np.random.default_rng(0) if rng is None else rng
    hp = _HARDPOINTS
    if (travel is None) != (rack_travel is None):
        raise ValueError("give both travel and rack_travel, or neither")
    if travel is None or rack_travel is None:  # both or neither (checked above)
        travel, rack_travel = np.meshgrid([0.0, -30.0, 30.0], [0.0, -40.0, 40.0], indexing="ij")
    travel, rack_travel = np.ravel(travel).astype(float), np.ravel(rack_travel).astype(float)
    if travel.shape != rack_travel.shape or len(travel) < 2:
        raise ValueError(f"travel and rack_travel need one value per position (at least 2): {travel.shape}")
    n = len(travel)
    # The damper (strut) axis runs from the top mount to a point 45 mm inboard of the front ball
    # joint, so it is not the steering axis.
    strut_axis = hp["top_mount"] - (hp["ball_front"] - [0.0, 45.0, 0.0])
    strut_axis /= np.linalg.norm(strut_axis)
    rack = np.array([0.0, 1.0, 0.0])
    R_sp, t_sp = _close_the_loop(hp, strut_axis, rack, travel, rack_travel)
    identity = (np.repeat(np.eye(3)[None], n, axis=0), np.zeros((n, 3)))
    poses = {"chassis": identity, "spindle": (R_sp, t_sp)}
    # Lower arms: ball joint on the spindle, centre of the bushing fixed on the chassis.
    for arm, ball, bushing in (
        ("front_arm", "ball_front", "bushing_front"),
        ("rear_arm", "ball_rear", "bushing_rear"),
    ):
        ball_world = np.einsum("lij,j->li", R_sp, hp[ball]) + t_sp
        R = minimal_rotation(np.repeat((hp[ball] - hp[bushing])[None], n, axis=0), ball_world - hp[bushing])
        poses[arm] = (R, hp[bushing] - np.einsum("lij,j->li", R, hp[bushing]))
    # Steering rod: from the outer ball joint to the inner joint on the rack, which has slid by
    # the rack travel; a small spin about its own axis (a spherical-spherical link is free to).
    outer = np.einsum("lij,j->li", R_sp, hp["tie_rod_outer"]) + t_sp
    inner = hp["tie_rod_inner"] + rack_travel[:, None] * rack
    rod = hp["tie_rod_inner"] - hp["tie_rod_outer"]
    spin = rotations_about(rod, np.radians(1.5) * np.sin(np.arange(n)))
    R_rod = minimal_rotation(np.repeat(rod[None], n, axis=0), inner - outer) @ spin
    poses["steering_rod"] = (R_rod, outer - np.einsum("lij,j->li", R_rod, hp["tie_rod_outer"]))

    marks = {part: np.array(m) for part, m in _MARKS.items()}
    measurement = measure_scene(poses, marks, rng=rng, noise_mm=noise_mm, body_motion=body_motion)
    joints = (
        JointSpec("ball_front", "spherical", ("spindle", "front_arm")),
        JointSpec("ball_rear", "spherical", ("spindle", "rear_arm")),
        JointSpec("tie_rod_outer", "spherical", ("spindle", "steering_rod")),
        JointSpec("tie_rod_inner", "spherical_translational", ("chassis", "steering_rod")),
        JointSpec("bushing_front", "elastic", ("chassis", "front_arm")),
        JointSpec("bushing_rear", "elastic", ("chassis", "rear_arm")),
        JointSpec("strut", "strut", ("spindle", "chassis")),
    )
    truth: dict[str, dict[str, np.ndarray | None]] = {
        "ball_front": {"location": hp["ball_front"], "axis": None},
        "ball_rear": {"location": hp["ball_rear"], "axis": None},
        "tie_rod_outer": {"location": hp["tie_rod_outer"], "axis": None},
        "tie_rod_inner": {"location": hp["tie_rod_inner"], "axis": rack},
        "bushing_front": {"location": hp["bushing_front"], "axis": None},
        "bushing_rear": {"location": hp["bushing_rear"], "axis": None},
        "strut": {"location": hp["top_mount"], "axis": strut_axis},
    }
    mechanism = Mechanism("pseudo McPherson, front left (synthetic, rigid kinematics)", joints)
    return PseudoMcPherson(measurement, mechanism, truth, poses)


def two_part_scene(
    kind: str,
    rng: np.random.Generator,
    *,
    n_cases: int = 9,
    noise_mm: float = 0.0,
    body_motion: bool = True,
    centre: np.ndarray | None = None,
    axis: np.ndarray | None = None,
    axis2: np.ndarray | None = None,
    mark_spread_mm: float = 100.0,
    **motion: float,
) -> tuple[Measurement, Mechanism, dict[str, np.ndarray | None]]:
    """Two parts ``s1`` and ``s2`` joined by one exact joint, 4 marks each, measured in ``n_cases``.

    ``kind`` is a joint type of :data:`hardpoints.joints.JOINT_TYPES`.

    S1 itself moves (a random rigid motion per load case, as a car body does), S2 follows it
    with :func:`joint_motion`; ``body_motion`` adds a re-placed CMM on top.

    Returns
    -------
    measurement : Measurement
    mechanism : Mechanism
        One joint named ``"joint"``, parts ``("s1", "s2")``.
    truth : dict
        ``location``, ``axis``, ``axis2`` (None where the type has none).
    """
    centre = rng.uniform(-300, 300, size=3) if centre is None else np.asarray(centre, dtype=float)
    if axis is None:
        axis = rng.normal(size=3)
    axis = np.asarray(axis, dtype=float) / np.linalg.norm(axis)
    if JOINT_TYPES[kind].has_axis2 and axis2 is None:
        axis2 = np.cross(axis, rng.normal(size=3))
    if axis2 is not None:
        axis2 = np.asarray(axis2, dtype=float) / np.linalg.norm(axis2)
    R_1_2, t_1_2 = joint_motion(kind, rng, n_cases, centre=centre, axis=axis, axis2=axis2, **motion)
    R_w1 = random_rotations(rng, n_cases, 3.0)
    R_w1[0] = np.eye(3)
    t_w1 = rng.uniform(-20, 20, size=(n_cases, 3))
    t_w1[0] = 0.0
    poses = {
        "s1": (R_w1, t_w1),
        "s2": (R_w1 @ R_1_2, np.einsum("lij,lj->li", R_w1, t_1_2) + t_w1),
    }
    marks = {
        "s1": centre + rng.uniform(-mark_spread_mm, mark_spread_mm, size=(4, 3)) + [150.0, 0.0, 0.0],
        "s2": centre + rng.uniform(-mark_spread_mm, mark_spread_mm, size=(4, 3)) - [150.0, 0.0, 0.0],
    }
    measurement = measure_scene(poses, marks, rng=rng, noise_mm=noise_mm, body_motion=body_motion)
    mechanism = Mechanism("two parts", (JointSpec("joint", kind, ("s1", "s2")),))
    joint = JOINT_TYPES[kind]
    truth = {
        "location": centre if joint.has_location else None,
        "axis": axis if joint.has_axis else None,
        "axis2": axis2 if joint.has_axis2 else None,
    }
    return measurement, mechanism, truth


def ball_turned_in_a_plane(
    rng: np.random.Generator, *, n_cases: int = 9, max_angle_deg: float = 1.0, noise_mm: float = 0.0
) -> tuple[Measurement, np.ndarray, np.ndarray]:
    """Two parts ``s1`` and ``s2`` joined by a ball joint turned in two freedoms only.

    The relative rotation vectors lie in one plane (up to ``max_angle_deg`` about two directions):
    they commute to first order, as no universal joint's rotations do, so a universal joint fits
    such small turns as well as the ball does. S1 moves with the car body between load cases;
    4 marks a part, ``noise_mm`` Gaussian noise (:func:`measure_scene`).

    Returns
    -------
    measurement : Measurement
        Parts ``s1``, ``s2``; the first load case is the reference, where the parts' frames
        coincide with the world's.
    centre : ndarray, shape (3,), mm
        The ball's centre in the reference load case.
    normal : ndarray, shape (3,)
        The unit normal of the plane of the rotation vectors: a turn about it is what the motion
        lacks.
    """
    centre = rng.uniform(-300, 300, size=3)
    plane = np.linalg.qr(rng.normal(size=(3, 2)))[0]  # (3, 2)
    angles = np.radians(rng.uniform(-max_angle_deg, max_angle_deg, size=(n_cases, 2)))
    angles[0] = 0.0
    R_1_2 = matrices_from_rotvecs(angles @ plane.T)
    t_1_2 = centre - R_1_2 @ centre
    R_w1 = random_rotations(rng, n_cases, 3.0)
    R_w1[0] = np.eye(3)
    t_w1 = rng.uniform(-20, 20, size=(n_cases, 3))
    t_w1[0] = 0.0
    poses = {"s1": (R_w1, t_w1), "s2": (R_w1 @ R_1_2, np.einsum("lij,lj->li", R_w1, t_1_2) + t_w1)}
    marks = {
        "s1": centre + rng.uniform(-100, 100, size=(4, 3)) + [150.0, 0.0, 0.0],
        "s2": centre + rng.uniform(-100, 100, size=(4, 3)) - [150.0, 0.0, 0.0],
    }
    measurement = measure_scene(poses, marks, rng=rng, noise_mm=noise_mm, body_motion=True)
    return measurement, centre, np.cross(plane[:, 0], plane[:, 1])
