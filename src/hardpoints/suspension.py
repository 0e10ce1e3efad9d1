"""Suspension characteristics of a wheel corner: steer axis, kingpin, caster, camber, toe, curves.

The ``[suspension]`` table of a mechanism file (:class:`hardpoints.suspension_spec.SuspensionSpec`)
names the upright (the part that carries the wheel) and where the wheel is in the reference load
case. Everything here is computed from the motion of the upright seen from the chassis, which the
identification already fitted: :class:`CornerPoses` holds the two parts' poses in every load case
and the marks that took part in them (the pipeline's, with the marks its screening left out
staying out; :func:`corner_poses` fits them afresh for a result that has none, a simulator's truth).

Frame: the characteristics are given in the vehicle frame of ISO 8855: X forward, Y left, Z up,
mm; the ground is the plane through the contact patch normal to Z. By default the frame of the
reference load case (the CMM frame, in which every joint is given, and the points of the table)
is that frame; a ``frame`` entry gives ``x_vehicle = rotation @ x_cmm + translation`` (mm), and
the relative motions are carried into the vehicle frame before any figure is computed.

The default steer axis is the instant screw axis at the reference of the measured steering
motion (a quadratic in the rack travel over the steering cases, :class:`_Twist`), corrected by the
truncation of the identified joints' linkage (:class:`_Linkage`, taken as ideal; :func:`_corrected_axis`):
the linkage's instant axis steered by its rack with the wheel centre's height held
(:class:`_Steered`: no finite steps) less the same fit of its own poses at the steering cases' rack
travels and wheel heights; its sigma first order from the mark noise. What taking elastic joints
as ideal costs stays in the measurement. With fewer than 3 distinct rack travels among the steering
cases the axis is the linkage's instant axis, its sigma from the joints' covariances; the linkage's
solve gives the curves' tangents against the rack travel. Where no linkage steers the upright
(a joint it cannot take, a part that is not a link, no sliding rack joint), the axis is the
measured steering motion's, as the bump geometry below.

Uncertainty of the measured motion's figures, to first order and linear in the number of load
cases: a figure ``f`` is a function of the twist ``(w, v)`` of the upright at the reference
(:class:`_Twist`), which is a function of
the relative motions of the load cases it is fitted to, which are functions of the two parts'
poses, which are functions of the marks (:func:`hardpoints.kinematics.pose_sensitivities`). The
chain ``df/d marks`` is taken analytically: the twist's derivative with respect to the figure by a
complex step (exact to rounding), the log map's by its inverse left Jacobian, the polynomial fit's
(its abscissa too, when the abscissa is the wheel's own height or rotation) in closed form. With
independent noise ``sigma`` on every used mark coordinate,
``var f = sigma^2 (sum_p |S_p|^2 + sum_l sum_p |Y_pl|^2)``: ``S_p`` the sensitivity to the
reference marks of part p, summed over the load cases (they define its frame), ``Y_pl`` to the
marks measured in load case l (as in :mod:`hardpoints.uncertainty`). What the finite steps of
the load cases cost the derivative is counted in quadrature: for the measured motion's steer axis
an estimate (the secant screw's figures less the derivative's), for the bump geometry and the roll centre an
estimate on the identified joints' linkage (:func:`_linkage_cost`: the same fit's error on the
linkage's own path through the same wheel heights), or without one a bound (:func:`_truncation`:
the slopes of the chords to the nearest cases on either side bracket the slope at the
reference). The curves against the rack travel (:func:`_rack_curve`) count the rack travel's error
too: its poses' (the tie rod's and the chassis') and the rack joint's location and axis (from the
identification's covariances, taken as independent of the marks); their tangent at the reference
is the identified joints' linkage's (:meth:`_Steered.tangents`), its sigma from the joints'
covariances. Definitions and signs: docs/suspension.md.
"""

from __future__ import annotations

import itertools
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING, Protocol

import numpy as np

from ._stats import fdtrc
from .errors import MechanismError
from .geometry import matrices_from_rotvecs, rotvecs_from_matrices, skew, tangent_bases
from .joints import joint_type
from .kinematics import PoseFit, fit_poses, relative_motion
from .measurement import Measurement
from .suspension_spec import SuspensionSpec
from .uncertainty import _motion_from_pose, part_sensitivities

if TYPE_CHECKING:
    from .result import JointResult, Result

__all__ = [
    "BumpGeometry",
    "CornerPoses",
    "Curve",
    "NamesParts",
    "RollCentre",
    "SuspensionCharacteristics",
    "anti_inputs",
    "axis_figures",
    "bump_figures",
    "characteristics",
    "corner_poses",
    "default_chassis",
    "motion_group",
    "roll_centre",
    "wheel_angles",
    "REFERENCE_KEYS",
    "CURVE_KEYS",
    "BUMP_KEYS",
    "ANTI_KEYS",
]

#: The reference characteristics, with their units in the key names.
REFERENCE_KEYS = (
    "kingpin_inclination_deg",
    "caster_deg",
    "scrub_radius_mm",
    "mechanical_trail_mm",
    "kingpin_offset_mm",
    "spindle_length_mm",
)

#: The characteristic curves, with their units in the key names.
CURVE_KEYS = (
    "bump_steer_deg_per_m",
    "camber_gain_deg_per_m",
    "steer_ratio_deg_per_mm",
    "camber_per_rack_deg_per_mm",
)

#: The anti figures of the side view (:func:`bump_figures`), percent: a front axle's anti-dive (braking)
#: and anti-lift (drive), a rear axle's anti-squat (drive) and anti-lift (braking).
ANTI_KEYS = ("anti_dive_percent", "anti_lift_percent", "anti_squat_percent")

#: The instantaneous bump geometry at the reference (:func:`bump_figures`), units in the key names.
BUMP_KEYS = (
    "front_view_instant_centre_y_mm",
    "front_view_instant_centre_z_mm",
    "front_view_swing_arm_mm",
    "side_view_instant_centre_x_mm",
    "side_view_instant_centre_z_mm",
    "side_view_swing_arm_mm",
    "half_track_change_mm_per_m",
    "wheel_centre_forward_mm_per_m",
    "strut_motion_ratio",
    *ANTI_KEYS,
)

#: The frame of the characteristics without a ``frame`` entry.
REFERENCE_FRAME = "ISO 8855 (X forward, Y left, Z up): the frame of the reference load case"

#: Significance level of the F test that chooses a curve's polynomial degree.
F_TEST_ALPHA = 0.05
#: Highest polynomial degree of a curve.
MAX_DEGREE = 3
#: The complex step of the derivatives of the figures: far below any rounding of the real part.
_STEP = 1e-30

#: Load cases split into groups of wheel travel (of steer) at gaps wider than this fraction of how far
#: the wheel travels or turns (how far the steer measure ranges) over all of them (:class:`_Groups`).
GROUP_GAP = 0.1
#: ... and wider than this many mark-noise sigmas (mm).
GROUP_GAP_NOISE = 20.0


class NamesParts(Protocol):
    """A joint as :func:`default_chassis` reads it: a :class:`~hardpoints.mechanism.JointSpec` or a
    :class:`~hardpoints.result.JointResult`."""

    @property
    def parts(self) -> tuple[str, str]: ...


def default_chassis(spec: SuspensionSpec, joints: Iterable[NamesParts]) -> str:
    """The part the upright moves relative to: ``spec.chassis``, else the part other than the upright
    named by most ``joints`` (the first named on a tie)."""
    if spec.chassis is not None:
        return spec.chassis
    counts: dict[str, int] = {}
    for joint in joints:
        for part in joint.parts:
            if part != spec.upright:
                counts[part] = counts.get(part, 0) + 1
    if not counts:
        raise MechanismError(f"[suspension]: no joint names a part besides the upright {spec.upright!r}")
    return max(counts, key=lambda p: counts[p])  # dicts keep the order of first appearance


def motion_group(values: np.ndarray, reference: int, gap: float) -> np.ndarray:
    """The load cases in the reference's group of a travel measured per load case.

    The finite values, sorted, are split at every gap wider than ``gap``: the groups of a
    measurement made at a few settings of an input (the paper's three loads, three rack
    positions), however the load cases are labelled.

    Parameters
    ----------
    values : ndarray, shape (L,)
        The travel per load case (mm or deg); NaN where not measured.
    reference : int
        The reference load case (its value finite).
    gap : float
        The narrowest gap that separates two groups, in the unit of ``values``.

    Returns
    -------
    ndarray of int, shape (n,)
        The reference's group, in load-case order (every finite case when no gap separates them).
    """
    values = np.asarray(values, dtype=float)
    finite = np.flatnonzero(np.isfinite(values))
    order = finite[np.argsort(values[finite], kind="stable")]
    label = np.concatenate([[0], np.cumsum(np.diff(values[order]) > gap)])
    return np.sort(order[label == label[np.flatnonzero(order == reference)[0]]])


# ================================================================================ results
@dataclass(frozen=True, eq=False)
class Curve:
    """A characteristic curve's polynomial fit and its slope at the reference.

    Attributes
    ----------
    slope : float
        Slope at the reference of the fitted polynomial (units in the curve's key, :data:`CURVE_KEYS`):
        a secant over the load cases' steps, not the tangent (through three cases at ``-h, 0, +h``
        the central difference, off the tangent by ``f3 h^2 / 6``, ``f3`` the third derivative).
    sigma : float
        Its 1-sigma. The curves against the rack travel: first order from every estimated input,
        the angle's poses and the rack travel's (its poses and the rack joint's location and axis:
        :func:`_rack_curve`); NaN where an input has no error stated. The curves against the wheel
        travel: the standard error of the fit from its residual (NaN with no residual degree of
        freedom).
    degree : int
        Polynomial degree: the lowest whose next term is not significant by an F test (5%).
    load_cases : tuple of str
        The load cases of the fit.
    coefficients : ndarray, shape (degree + 1,)
        Of ``x^0 ... x^degree`` (``x`` the travel in mm, or the steer input, relative to the
        reference), in the units of the ordinate (deg) per unit of ``x^k``.
    tangent : float
        The curves against the rack travel: the tangent at the reference (the local steer ratio at
        straight ahead), of the identified joints' linkage steered by its rack with the wheel
        centre's height held (:meth:`_Steered.tangents`); NaN without such a linkage (and for the
        curves against the wheel travel, and in files written before it).
    tangent_sigma : float
        Its 1-sigma, first order from the joints' location covariances and axis sigmas, taken as
        independent; NaN where a joint has none.
    """

    slope: float
    sigma: float
    degree: int
    load_cases: tuple[str, ...]
    coefficients: np.ndarray
    tangent: float = float("nan")
    tangent_sigma: float = float("nan")


@dataclass(frozen=True, eq=False)
class RollCentre:
    """The roll centre from one corner, assuming left-right symmetry (:func:`roll_centre`).

    Attributes
    ----------
    height_mm : float
        Above the ground.
    sigma_mm : float
        Its 1-sigma: first order from the mark noise, in quadrature with ``truncation_mm`` (NaN
        where that is not bounded: not determined from these load cases, ``source`` says why).
    instant_centre_mm : ndarray, shape (3,), mm
        The upright's front-view instant centre.
    source : str
        What it was computed from.
    truncation_mm : float
        What the finite bump steps cost the height (:func:`_truncation`: an estimate on the
        identified linkage, or without one the chords' bound); NaN where not determined (and in
        files written before it).
    """

    height_mm: float
    sigma_mm: float
    instant_centre_mm: np.ndarray
    source: str
    truncation_mm: float = float("nan")


@dataclass(frozen=True, eq=False)
class BumpGeometry:
    """The instantaneous geometry of the wheel's bump motion at the reference (:func:`bump_figures`).

    Attributes
    ----------
    figures : dict of str to float
        :data:`BUMP_KEYS` (mm, mm per m of wheel travel, the strut's motion ratio, mm per mm, and
        the anti figures, percent); NaN where absent (``notes`` says why): ``strut_motion_ratio``
        without an identified sliding joint (a ``strut``) of the upright and the chassis, the anti
        figures without the vehicle's data or of the other axle.
    sigma : dict of str to float
        Their 1-sigma: first order from the mark noise, in quadrature with ``truncation`` (NaN
        where that is not bounded: the figure is not determined from these load cases).
    load_cases : tuple of str
        The load cases of the bump motion (the reference's rack travel or steer angle).
    source : str
        What they were computed from.
    truncation : dict of str to float
        What the finite bump steps cost each figure (:func:`_truncation`: an estimate on the
        identified linkage, or without one the chords' bound); NaN where not determined (and in
        files written before it).
    notes : dict of str to str
        Why a figure is absent or not determined, by key (empty where nothing is to be said).
    """

    figures: dict[str, float]
    sigma: dict[str, float]
    load_cases: tuple[str, ...]
    source: str
    truncation: dict[str, float] = field(default_factory=dict)
    notes: dict[str, str] = field(default_factory=dict)


@dataclass(frozen=True, eq=False)
class SuspensionCharacteristics:
    """A wheel corner's characteristics in the reference load case, per load case, and its curves.

    Every point and angle is in the vehicle frame (:attr:`frame`); per-load-case arrays are aligned
    with the result's load cases. The names are those of the ``"suspension"`` table of
    ``result.json`` (units in the names).

    Attributes
    ----------
    side : {"left", "right"}
    axle : str or None
    upright, chassis : str
        The part that carries the wheel, and the part it is seen from.
    frame : str
        The frame of every figure (with a ``frame`` entry, how it was reached from the CMM frame).
    wheel_centre_mm, spin_axis, contact_patch_mm : ndarray, shape (3,)
        The wheel in the reference load case (mm; the spin axis unit, outboard).
    steer_axis_source : str
        What the steer axis was taken from.
    steer_axis_point_mm : ndarray, shape (3,), mm
        The steer axis' point closest to the wheel centre (NaN without a steer axis).
    steer_axis_direction : ndarray, shape (3,)
        Unit, pointing up.
    reference : dict of str to float
        :data:`REFERENCE_KEYS`, degrees and mm.
    reference_sigma : dict of str to float
        Their 1-sigma (NaN where not computable): for the default, the measured motion's axis
        corrected by the linkage's truncation, first order from the mark noise; from the joints'
        covariances for the linkage's instant axis (too few steering cases for the fit) and an
        axis through two joints; for the measured motion's screw axis without a linkage, from the
        mark noise in quadrature with ``reference_truncation``.
    reference_truncation : dict of str to float
        What the finite steer steps cost each figure: for the default, the identified linkage's
        instant figure less that of the same fit over its own poses at the steering cases' rack
        travels and wheel heights (signed; the correction applied, not counted in the sigma); 0
        for the linkage's instant axis and an axis through two joints (no steps); for the measured
        motion's screw axis without a linkage, the derivative's figure less the secant screw's
        between the extreme steering cases (counted in the sigma); NaN where unknown, as in files
        written before it.
    sigma_source : str
        What the sigma was propagated from.
    camber_deg, toe_deg, steer_angle_deg : ndarray, shape (L,), deg
        ISO 8855 camber (positive: top outboard), toe (positive: toe-in), steer angle (positive:
        to the left, relative to the reference); NaN where a part has no pose.
    wheel_centre_per_load_case_mm : ndarray, shape (L, 3), mm
        Where the chassis sees the wheel centre.
    wheel_travel_mm : ndarray, shape (L,), mm
        The wheel centre's height seen from the chassis, less the reference's (positive: bump).
    half_track_change_mm : ndarray, shape (L,), mm
        The contact patch's lateral displacement, positive outboard, relative to the reference: the
        reference contact patch carried by the upright's motion (NaN where a part has no pose).
    curves : dict of str to Curve or None
        :data:`CURVE_KEYS`; None where the load cases do not give the curve.
    roll_centre : RollCentre or None
        None without load cases at the reference's rack travel (or steer angle) that move in bump.
    bump_geometry : BumpGeometry or None
        The instant centres, swing arms, half-track change, strut motion ratio and anti figures at
        the reference; None as ``roll_centre`` (and in files written before it).
    """

    side: str
    axle: str | None
    upright: str
    chassis: str
    frame: str
    wheel_centre_mm: np.ndarray
    spin_axis: np.ndarray
    contact_patch_mm: np.ndarray
    steer_axis_source: str
    steer_axis_point_mm: np.ndarray
    steer_axis_direction: np.ndarray
    reference: dict[str, float]
    reference_sigma: dict[str, float]
    reference_truncation: dict[str, float]
    sigma_source: str
    camber_deg: np.ndarray
    toe_deg: np.ndarray
    steer_angle_deg: np.ndarray
    wheel_centre_per_load_case_mm: np.ndarray
    wheel_travel_mm: np.ndarray
    half_track_change_mm: np.ndarray
    curves: dict[str, Curve | None]
    roll_centre: RollCentre | None
    bump_geometry: BumpGeometry | None


# ================================================================================ poses
@dataclass(frozen=True, eq=False)
class CornerPoses:
    """The chassis's and the upright's poses in every load case (and the other parts'), and the marks
    they were fitted to.

    Attributes
    ----------
    parts : tuple of str, (chassis, upright, ...)
        The chassis, the upright, then the measurement's other parts (P in all; the rack's part, the
        tie rod, moves the rack travel whose error the curves against it count: :class:`_RackTravel`).
    reference : int
        The reference load case (its poses are the identity).
    points : ndarray, shape (L, P, M, 3), mm
        The marks of the parts, in the CMM frame of each load case.
    used : ndarray of bool, shape (L, P, M)
        The marks that took part in the pose fits (False for those the screening left out, and
        in a load case where the part has no pose).
    R_world_part : ndarray, shape (L, P, 3, 3)
    t_world_part : ndarray, shape (L, P, 3), mm
        The fitted poses; NaN where a part has no pose.
    fitted : ndarray of bool, shape (L, P)
        Where the part has a pose.
    """

    parts: tuple[str, ...]
    reference: int
    points: np.ndarray
    used: np.ndarray
    R_world_part: np.ndarray
    t_world_part: np.ndarray
    fitted: np.ndarray

    @classmethod
    def of(
        cls,
        fit: PoseFit,
        points: np.ndarray,
        used: np.ndarray,
        reference: int,
        parts: Sequence[str],
        pair: tuple[str, str],
    ) -> CornerPoses:
        """An identification's poses of ``parts``, ``pair = (chassis, upright)`` first, then the other
        parts in their order: ``fit`` (L, P), its marks ``points`` (L, P, M, 3) and the marks it used
        ``used`` (L, P, M)."""
        names = list(parts)
        k = [names.index(pair[0]), names.index(pair[1])]
        k += [j for j in range(len(names)) if j not in k]
        return cls(
            tuple(names[j] for j in k),
            reference,
            points[:, k],
            used[:, k],
            fit.R_world_part[:, k],
            fit.t_world_part[:, k],
            fit.fitted[:, k],
        )

    def sensitivities(
        self, cases: np.ndarray, r: int, parts: Sequence[int] = (0, 1)
    ) -> tuple[np.ndarray, np.ndarray]:
        """``d theta / d reference marks`` and ``d theta / d measured marks`` of the poses of the parts
        ``parts`` (K indices into :attr:`parts`, default the chassis and the upright) in the load cases
        ``cases`` (n,), ``r`` the reference's position among them: (n, K, 6, M, 3) each, zero for a
        mark not used and in the reference load case (:func:`hardpoints.uncertainty.part_sensitivities`)."""
        ref, k = self.reference, list(parts)
        return part_sensitivities(
            self.points[cases][:, k], self.used[cases][:, k], self.points[ref][k], self.used[ref][k],
            self.R_world_part[cases][:, k], self.t_world_part[cases][:, k], r,
        )  # fmt: skip


def corner_poses(
    measurement: Measurement, pair: tuple[str, str], used: np.ndarray | None = None
) -> CornerPoses:
    """Fit the poses of ``pair = (chassis, upright)``, and of the measurement's other parts, to its marks.

    For a result that has no poses of its own (a simulator's truth); ``identify`` hands over its
    own, screened ones.

    Parameters
    ----------
    measurement : Measurement
        Its reference load case is that of the poses (the identity).
    pair : (str, str)
    used : ndarray of bool, shape (L, P, M), optional
        The marks to fit to, the parts in the order of :attr:`CornerPoses.parts` (the pair first,
        then the measurement's other parts in its order); default: every finite mark.

    Raises
    ------
    MechanismError
        A part the measurement does not hold.
    """
    for part in pair:
        if part not in measurement.parts:
            raise MechanismError(
                f"[suspension]: part {part!r} is not in {measurement.source or 'the measurement'}; its "
                f"parts are {', '.join(map(repr, measurement.parts))}"
            )
    order = [measurement.part_index(part) for part in pair]
    order += [k for k in range(len(measurement.parts)) if k not in order]
    points = measurement.points[:, order]
    ref = measurement.reference_index
    fit = fit_poses(points[ref][None], points, used=used)
    R, t = fit.R_world_part.copy(), fit.t_world_part.copy()
    R[ref], t[ref] = np.eye(3), 0.0
    taken = np.isfinite(points).all(axis=-1) & np.isfinite(points[ref]).all(axis=-1) & fit.fitted[..., None]
    if used is not None:
        taken &= used
    parts = tuple(measurement.parts[k] for k in order)
    return CornerPoses(parts, ref, points, taken, R, t, fit.fitted)


# ================================================================================ geometry
def axis_figures(point: np.ndarray, direction: np.ndarray, spec: SuspensionSpec) -> dict[str, np.ndarray]:
    """The reference characteristics of steer axes, vectorised (complex-step safe).

    Parameters
    ----------
    point : array_like, shape (..., 3), mm
        A point of each steer axis.
    direction : array_like, shape (..., 3)
        Its direction (either sense; normalised here).
    spec : SuspensionSpec

    Returns
    -------
    dict of str to ndarray, shape (...)
        :data:`REFERENCE_KEYS`: kingpin inclination and caster (deg), scrub radius, mechanical
        trail, kingpin offset at the wheel centre and spindle length (mm). Complex input (a complex
        step) gives complex figures whose imaginary parts are the step's first-order changes.
    """
    p = np.asarray(point)
    u = np.asarray(direction)
    p, u = (x.astype(complex if np.iscomplexobj(x) else float) for x in (p, u))
    u = u / _norm(u)[..., None]
    u = np.where(u[..., 2:3].real < 0, -u, u)  # pointing up
    out = spec.outboard
    lateral = u @ out  # outboard component: negative when the top leans inboard
    wheel, contact = spec.wheel_centre, spec.ground_point

    def at_height(z: float) -> np.ndarray:
        return p + u * ((z - p[..., 2]) / u[..., 2])[..., None]

    ground = at_height(contact[2])  # where the steer axis meets the ground
    centre = at_height(wheel[2])  # the steer axis at the wheel centre's height
    return {
        "kingpin_inclination_deg": _degrees_atan2(-lateral, u[..., 2]),
        "caster_deg": _degrees_atan2(-u[..., 0], u[..., 2]),
        "scrub_radius_mm": (contact - ground) @ out,
        "mechanical_trail_mm": ground[..., 0] - contact[0],
        "kingpin_offset_mm": (wheel - centre) @ out,
        "spindle_length_mm": _norm(np.cross(wheel - p, u)),
    }


def _norm(v: np.ndarray) -> np.ndarray:
    """``|v|`` over the last axis, (...,), without conjugating a complex step."""
    return np.sqrt(np.sum(v * v, axis=-1))


def _degrees_atan2(y: np.ndarray, x: np.ndarray) -> np.ndarray:
    """``atan2(y, x)`` in degrees; for a complex step, its first-order change as the imaginary part."""
    angle = np.arctan2(np.real(y), np.real(x))
    if np.iscomplexobj(y) or np.iscomplexobj(x):
        xr, yr = np.real(x), np.real(y)
        angle = angle + 1j * (xr * np.imag(y) - yr * np.imag(x)) / (xr * xr + yr * yr)
    return angle * (180.0 / np.pi)


def wheel_angles(
    R_chassis_upright: np.ndarray, spec: SuspensionSpec
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Camber, toe and heading of the wheel, vectorised over poses.

    Parameters
    ----------
    R_chassis_upright : array_like, shape (..., 3, 3)
        The upright's orientation seen from the chassis (identity in the reference load case).
    spec : SuspensionSpec

    Returns
    -------
    camber_deg, toe_deg, heading_deg : ndarray, shape (...)
        Camber positive when the top of the wheel leans outboard, toe positive toe-in, heading
        the angle of the wheel's forward direction from +X about +Z (ISO, positive to the left).
    """
    a = np.einsum("...ij,j->...i", np.asarray(R_chassis_upright, dtype=float), spec.spin_axis)
    out = spec.outboard
    camber = np.degrees(np.arcsin(np.clip(-a[..., 2], -1.0, 1.0)))
    toe = np.degrees(np.arctan2(a[..., 0], a @ out))
    a_left = a * out[1]  # the normal pointing to +Y, on either side
    heading = np.degrees(np.arctan2(-a_left[..., 0], a_left[..., 1]))
    return camber, toe, heading


def fit_curve(x: np.ndarray, y: np.ndarray, labels: tuple[str, ...], scale: float) -> Curve | None:
    """A polynomial of the degree the data support, and its slope at ``x = 0`` times ``scale``.

    The degree is the lowest ``d`` (1 to :data:`MAX_DEGREE`) whose next term is not significant
    by an F test at :data:`F_TEST_ALPHA`; a term that would leave no residual degree of freedom
    cannot be tested and is not taken. None with fewer than 2 distinct abscissae.
    """
    keep = np.isfinite(x) & np.isfinite(y)
    x, y, labels = x[keep], y[keep], tuple(np.array(labels, dtype=object)[keep])
    n = len(x)
    if len(np.unique(np.round(x, 9))) < 2:
        return None

    def fit(d: int) -> tuple[np.ndarray, float]:
        V = np.vander(x, d + 1, increasing=True)
        c, *_ = np.linalg.lstsq(V, y, rcond=None)
        return c, float(np.sum((y - V @ c) ** 2))

    degree = 1
    coeffs, ssr = fit(1)
    while degree < MAX_DEGREE and n - (degree + 2) >= 1:
        c_next, ssr_next = fit(degree + 1)
        dof = n - (degree + 2)
        if ssr_next <= 1e-30 * max(1.0, float(y @ y)):
            significant = ssr > ssr_next
        else:
            F = (ssr - ssr_next) / (ssr_next / dof)
            significant = fdtrc(1, dof, F) < F_TEST_ALPHA
        if not significant:
            break
        degree, coeffs, ssr = degree + 1, c_next, ssr_next
    dof = n - (degree + 1)
    sigma = np.nan
    if dof > 0:
        V = np.vander(x, degree + 1, increasing=True)
        cov = np.linalg.pinv(V.T @ V) * ssr / dof
        sigma = float(np.sqrt(cov[1, 1])) * scale
    return Curve(float(coeffs[1]) * scale, sigma, degree, labels, coeffs)


def roll_centre(w: np.ndarray, v: np.ndarray, spec: SuspensionSpec) -> dict[str, np.ndarray]:
    """Roll-centre height from the wheel's motion in bump, one corner and left-right symmetry.

    In the front view (the wheel's transverse plane, ``x`` of the contact patch) the upright turns
    about its instant centre: the point of that plane whose velocity ``v + w x p`` has no Y and no
    Z component. The line from the contact patch through it meets the vehicle's centre plane,
    ``y = 0`` of the frame, at the roll centre (the other corner's line meets it there too, by
    symmetry). Vectorised (complex-step safe).

    Parameters
    ----------
    w, v : array_like, shape (..., 3)
        The twist of the upright relative to the chassis in bump (:class:`_Twist`).
    spec : SuspensionSpec

    Returns
    -------
    dict of str to ndarray
        ``height_mm`` (...) above the ground, ``instant_centre_mm`` (..., 3).
    """
    w, v = np.asarray(w), np.asarray(v)
    contact = spec.ground_point
    x = np.full(w.shape[:-1], contact[0])
    y = (w[..., 1] * x - v[..., 2]) / w[..., 0]  # v_z + w_x y - w_y x = 0
    z = (v[..., 1] + w[..., 2] * x) / w[..., 0]  # v_y + w_z x - w_x z = 0
    numerator, denominator = _roll_ratio(w, v, spec)
    return {"height_mm": numerator / denominator, "instant_centre_mm": np.stack([x, y, z], axis=-1)}


def _roll_ratio(w: np.ndarray, v: np.ndarray, spec: SuspensionSpec) -> tuple[np.ndarray, np.ndarray]:
    """The roll-centre height as a ratio of two linear functions of the twist, ``(N, D)`` (...):
    ``(z - C_z) (0 - C_y) / (y - C_y)`` of the instant centre ``(y, z)``, ``w_x`` cancelled (finite
    for an instant centre at infinity)."""
    contact = spec.ground_point
    x = contact[0]
    numerator = -contact[1] * (v[..., 1] + w[..., 2] * x - contact[2] * w[..., 0])
    return numerator, w[..., 1] * x - v[..., 2] - contact[1] * w[..., 0]


def anti_inputs(spec: SuspensionSpec) -> dict[str, tuple[float, np.ndarray] | str]:
    """What each anti figure (:data:`ANTI_KEYS`) is made of, or why it is absent.

    Returns
    -------
    dict of str to (float, ndarray) or str
        By key: ``(factor, P)``, the figure being ``factor * P'_x / P'_z`` (``P'`` the velocity of
        the point ``P``, mm, of the upright: the contact patch for outboard brakes, the wheel centre
        for inboard brakes and for the drive); or a note naming the missing ``[suspension]`` keys,
        or saying the figure is the other axle's.
    """
    roles = {
        "front": {"anti_dive_percent": "brake", "anti_lift_percent": "drive"},
        "rear": {"anti_squat_percent": "drive", "anti_lift_percent": "brake"},
    }
    lengths = [key for key in ("wheelbase", "cg_height") if getattr(spec, key) is None]
    out: dict[str, tuple[float, np.ndarray] | str] = {}
    for key in ANTI_KEYS:
        if spec.axle not in roles:
            got = "" if spec.axle is None else f", not {spec.axle!r}"
            out[key] = f'absent: [suspension] axle = "front" or "rear" is needed{got}'
            continue
        role = roles[spec.axle].get(key)
        if role is None:
            other = "rear" if spec.axle == "front" else "front"
            out[key] = f"absent: a {other} axle's figure (axle = {spec.axle!r})"
            continue
        fraction = f"{role}_front_fraction"
        missing = lengths + ([fraction] if getattr(spec, fraction) is None else [])
        if missing:
            names = ", ".join(missing[:-1]) + (" and " if len(missing) > 1 else "") + missing[-1]
            out[key] = f"absent: [suspension] {names} missing"
            continue
        front: float = getattr(spec, fraction)
        share = front if spec.axle == "front" else 1.0 - front
        assert spec.wheelbase is not None and spec.cg_height is not None  # not missing
        inward = -1.0 if spec.axle == "front" else 1.0  # towards the vehicle's centre, along X
        on_patch = role == "brake" and spec.brakes == "outboard"
        point = spec.ground_point if on_patch else spec.wheel_centre
        out[key] = (-inward * 100.0 * share * spec.wheelbase / spec.cg_height, point)
    return out


def bump_figures(
    w: np.ndarray, v: np.ndarray, spec: SuspensionSpec, strut: tuple[np.ndarray, np.ndarray] | None = None
) -> dict[str, np.ndarray]:
    """The instantaneous bump geometry of twists of the upright in bump, vectorised.

    Definitions after Milliken & Milliken, *Race Car Vehicle Dynamics* (1995), ch. 17: the front
    view is the plane ``x`` of the contact patch, the side view the plane ``y`` of the contact
    patch; in each, the instant centre is the point whose velocity ``v + w x p`` has no component
    in that plane (the upright turns about it as seen in that view). The rates are per mm of the
    wheel centre's lift ``(v + w x W)_z``, whatever the twist's scale. Complex-step safe.

    Parameters
    ----------
    w, v : array_like, shape (..., 3)
        The twist of the upright relative to the chassis in bump (rad and mm per unit of the
        motion's parameter; :class:`_Twist` with the wheel height as abscissa: per mm of it).
    spec : SuspensionSpec
        In the vehicle frame; its vehicle data (``wheelbase``, ``cg_height``, the brake and drive
        fractions, ``brakes``) and ``axle`` give the anti figures (:func:`anti_inputs`).
    strut : (ndarray, ndarray), optional
        The strut's top mount (mm, a point of the chassis) and its axis (unit, fixed in the upright,
        pointing up), in the vehicle frame; without it the motion ratio is NaN.

    Returns
    -------
    dict of str to ndarray, shape (...)
        :data:`BUMP_KEYS`: the front-view instant centre's ``y, z`` and its swing arm (the contact
        patch's lateral distance from it, positive when it lies inboard); the side-view instant
        centre's ``x, z`` and its swing arm (positive when it lies behind the contact patch); the
        half-track change (the contact patch's outboard velocity, a point of the upright to first
        order, mm per m of wheel travel); the wheel centre's forward velocity (mm per m of wheel
        travel, positive when it moves forward in bump: the change of the wheelbase on a front
        axle); the strut's motion ratio (its compression per mm of wheel
        travel: the chassis' top mount seen from the upright, along the axis); the anti figures
        (percent; NaN where :func:`anti_inputs` says absent): ``100 share tan(theta) wheelbase /
        cg_height``, ``tan(theta)`` the slope, rising towards the vehicle's centre, of the line from
        the point where the force acts (the contact patch, or the wheel centre for inboard brakes
        and the drive) through its side-view instant centre. An instant centre at infinity (no
        turn in that view) has infinite or NaN coordinates and swing arm.
    """
    ratios = _bump_ratios(np.asarray(w), np.asarray(v), spec, strut)
    with np.errstate(divide="ignore", invalid="ignore"):  # an instant centre at infinity: inf, or NaN
        return {key: n / d for key, (n, d) in ratios.items()}


def _bump_ratios(
    w: np.ndarray, v: np.ndarray, spec: SuspensionSpec, strut: tuple[np.ndarray, np.ndarray] | None
) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """:func:`bump_figures` as ratios ``(N, D)`` (...) of two linear functions of the twist each (the
    figure ``N / D``): its instant centres' coordinates over ``w_x`` or ``w_y``, its rates over the
    wheel centre's lift. A ratio of linear functions takes its extremes over a box of twists at the
    box's corners, unless ``D`` changes sign in it (:func:`_truncation`)."""
    contact, out = spec.ground_point, spec.outboard
    x, y = contact[0], contact[1]

    def velocity(point: np.ndarray) -> np.ndarray:  # (..., 3): of a point of the upright
        return v + np.cross(w, np.broadcast_to(point, w.shape))

    centre = velocity(spec.wheel_centre)
    lift = centre[..., 2]
    patch = velocity(contact)
    # front view, p = (x_c, y, z): v_z + w_x y - w_y x_c = 0 and v_y + w_z x_c - w_x z = 0
    front_y = w[..., 1] * x - v[..., 2]
    # side view, p = (x, y_c, z): v_z + w_x y_c - w_y x = 0 and v_x + w_y z - w_z y_c = 0
    side_x = v[..., 2] + w[..., 0] * y
    if strut is None:
        ratio = np.full(w.shape[:-1], np.nan), lift
    else:
        ratio = velocity(strut[0]) @ strut[1], lift
    ratios = {
        "front_view_instant_centre_y_mm": (front_y, w[..., 0]),
        "front_view_instant_centre_z_mm": (v[..., 1] + w[..., 2] * x, w[..., 0]),
        "front_view_swing_arm_mm": ((y * w[..., 0] - front_y) * out[1], w[..., 0]),
        "side_view_instant_centre_x_mm": (side_x, w[..., 1]),
        "side_view_instant_centre_z_mm": (w[..., 2] * y - v[..., 0], w[..., 1]),
        "side_view_swing_arm_mm": (x * w[..., 1] - side_x, w[..., 1]),
        "half_track_change_mm_per_m": (1000.0 * (patch @ out), lift),
        "wheel_centre_forward_mm_per_m": (1000.0 * centre[..., 0], lift),
        "strut_motion_ratio": ratio,
    }
    for key, inputs in anti_inputs(spec).items():
        if isinstance(inputs, str):
            ratios[key] = np.full(w.shape[:-1], np.nan), lift
        else:
            factor, point = inputs
            moving = velocity(point)
            ratios[key] = factor * moving[..., 0], moving[..., 2]
    return ratios


# ================================================================================ the identified linkage
#: The Gauss-Newton solve of the linkage's pose at a wheel height: at most this many steps, to this
#: step (mm, rad).
_SOLVE_STEPS, _SOLVE_TOLERANCE = 50, 1e-11
#: The central differences of the linkage's constraint Jacobian (mm and rad): the constraints are
#: quadratic in the point coordinates, so their error is far below the figures' rounding.
_JACOBIAN_STEP = 1e-6
#: Singular values below this fraction of the largest count as zero (the linkage's degrees of freedom).
_RANK_TOLERANCE = 1e-7


def _linkage_kind(type_name: str) -> str:
    """How the linkage takes a joint of this type, from the type's own description: ``"point"``
    (a centre and no axis: a ball, an elastic joint's centre), ``"cross"`` (a centre and two axes:
    a universal joint), ``"line"`` (a point of the second part sliding on a line of the first: a
    sphere-on-line, a strut), ``"hinge"`` (a turn about an axis through the centre: a revolute
    joint) or ``""`` (none it can take)."""
    kind = joint_type(type_name)
    if not kind.has_location:
        return ""
    if not kind.has_axis:
        return "point"
    if kind.has_axis2:
        return "cross"
    if kind.slides and not kind.location_on_axis:
        return "line"
    return "hinge" if kind.location_on_axis and not kind.slides else ""


@dataclass(frozen=True, eq=False)
class _Linkage:
    """The upright's pose relative to the chassis as the identified joints, taken as ideal, hold it.

    The upright is held by links (measured parts with a ball joint to the upright at ``B`` and one
    joint to the chassis: a centre there, a ball, an elastic joint's centre or a universal joint,
    keeps ``|x(B) - A|`` constant; a revolute joint keeps ``B`` on its circle about the axis; a
    sphere-on-line, the rack's, is held at its reference travel, since the bump cases are those of
    the reference's rack travel) and by joints of the upright and the chassis themselves (a ball at
    a centre; a point of one on a line of the other: a strut's top mount on the upright's strut
    axis). Elastic joints are taken as ball joints at their centres: a kinematic model of the
    corner, not its elastic motion. All points in the reference's vehicle frame, mm; the pose
    ``x = (phi, t)`` (6,) of the upright seen from the chassis (``x_chassis = exp([phi]) x_upright +
    t``), the reference's zero.

    Attributes
    ----------
    spheres : ndarray, shape (k, 2, 3)
        ``(B, A)``: the upright's point ``B`` keeps its distance to the chassis' point ``A``.
    circles : ndarray, shape (c, 2, 3)
        ``(B, a)``: ``B`` also stays in its plane normal to the unit axis ``a`` (of a revolute joint).
    balls : ndarray, shape (b, 3)
        Points common to the upright and the chassis.
    struts : ndarray, shape (r, 3, 3)
        ``(T, e1, e2)``: the chassis' point ``T`` stays on the upright's line through ``T``, normal
        to ``e1`` and ``e2``.
    rails : ndarray, shape (q, 3, 3)
        ``(P, e1, e2)``: the upright's point ``P`` stays on the chassis' line through ``P``.
    names : tuple of str
        The joints it is made of.
    rack : int or None
        The sphere of the rack's link (the tie rod, whose chassis joint slides on a line), None
        without one; ``rack_axis`` (3,) that line's unit direction, positive to +Y; ``rack_names``
        the link's two joints (empty without one).
    """

    spheres: np.ndarray
    circles: np.ndarray
    balls: np.ndarray
    struts: np.ndarray
    rails: np.ndarray
    names: tuple[str, ...]
    rack: int | None = None
    rack_axis: np.ndarray | None = None
    rack_names: tuple[str, ...] = ()

    @classmethod
    def of(
        cls, result: Result, chassis: str, spec: SuspensionSpec, to_vehicle: tuple[np.ndarray, np.ndarray]
    ) -> _Linkage | str:
        """The linkage of ``result``'s joints, or why there is none (a joint it cannot take)."""
        return cls.of_joints(result.joints, chassis, spec, to_vehicle)

    @classmethod
    def of_joints(
        cls,
        joints: Sequence[JointResult],
        chassis: str,
        spec: SuspensionSpec,
        to_vehicle: tuple[np.ndarray, np.ndarray],
    ) -> _Linkage | str:
        """The linkage of ``joints``, or why there is none (:meth:`of`)."""
        R_vc, t_vc = to_vehicle
        upright = spec.upright
        rows: dict[str, list[np.ndarray]] = {
            key: [] for key in ("spheres", "circles", "balls", "struts", "rails")
        }
        names: list[str] = []
        by_part: dict[str, list[JointResult]] = {}
        rack: tuple[int, np.ndarray, tuple[str, ...]] | None = None
        for joint in joints:
            ends = set(joint.parts)
            located = joint.location is not None and np.isfinite(joint.location).all()
            if {upright, chassis} & ends and not located:
                return f"joint {joint.name!r} has no location"
            if ends == {upright, chassis}:
                why = _hold_directly(joint, upright, to_vehicle, rows)
                if why:
                    return why
                names.append(joint.name)
            else:
                for part in ends - {upright, chassis}:
                    by_part.setdefault(part, []).append(joint)
        for part, joints in by_part.items():
            to_upright = [j for j in joints if upright in j.parts]
            to_chassis = [j for j in joints if chassis in j.parts]
            if not (to_upright and to_chassis) and len(joints) == 1:
                continue  # a part hanging from one of them: it holds nothing
            if not to_upright and not to_chassis:
                continue  # between other parts
            link = len(joints) == 2 and len(to_upright) == 1 and len(to_chassis) == 1
            if not link or _linkage_kind(to_upright[0].type) != "point":
                return f"part {part!r} is not a link (a ball joint to the upright, one joint to the chassis)"
            ball, pivot = to_upright[0], to_chassis[0]
            B, A = (R_vc @ np.asarray(j.location, dtype=float) + t_vc for j in (ball, pivot))
            kind = _linkage_kind(pivot.type)
            if kind in ("point", "cross", "line"):  # a sphere-on-line held at its reference travel
                if kind == "line" and pivot.axis is not None and rack is None:
                    axis = R_vc @ np.asarray(pivot.axis, dtype=float)
                    axis = axis / np.linalg.norm(axis)
                    rack = (len(rows["spheres"]), axis if axis[1] >= 0 else -axis, (ball.name, pivot.name))
                rows["spheres"].append(np.stack([B, A]))
            elif kind == "hinge" and pivot.axis is not None:
                axis = R_vc @ np.asarray(pivot.axis, dtype=float)
                rows["spheres"].append(np.stack([B, A]))
                rows["circles"].append(np.stack([B, axis / np.linalg.norm(axis)]))
            else:
                return f"joint {pivot.name!r} of link {part!r} and the chassis is a {pivot.type}"
            names += [ball.name, pivot.name]
        shapes = {"spheres": (2, 3), "circles": (2, 3), "balls": (3,), "struts": (3, 3), "rails": (3, 3)}
        arrays = {
            key: np.array(rows[key], dtype=float).reshape((len(rows[key]), *shape))
            for key, shape in shapes.items()
        }
        a = arrays
        rack_sphere, rack_axis, rack_names = (None, None, ()) if rack is None else rack
        return cls(
            a["spheres"],
            a["circles"],
            a["balls"],
            a["struts"],
            a["rails"],
            tuple(names),
            rack_sphere,
            rack_axis,
            rack_names,
        )

    def residual(self, x: np.ndarray) -> np.ndarray:
        """The constraints (..., m), mm, at the poses ``x`` (..., 6) (zero at the reference, ``x = 0``)."""
        R, t = matrices_from_rotvecs(x[..., :3]), x[..., None, 3:]  # (..., 3, 3), (..., 1, 3)
        Rt = np.swapaxes(R, -1, -2)
        B, A = self.spheres[:, 0], self.spheres[:, 1]
        length = np.linalg.norm(B - A, axis=1)
        moved = B @ Rt + t - A
        distance = (np.sum(moved**2, axis=-1) - length**2) / (2.0 * length)
        Bc, a = self.circles[:, 0], self.circles[:, 1]
        plane = np.sum((Bc @ Rt + t - Bc) * a, axis=-1)
        ball = (self.balls @ Rt + t - self.balls).reshape(*x.shape[:-1], -1)
        T = self.struts[:, 0]
        seen = (T - t) @ R  # the chassis' top mount seen from the upright
        strut = np.einsum("...rj,rkj->...rk", seen - T, self.struts[:, 1:]).reshape(*x.shape[:-1], -1)
        P = self.rails[:, 0]
        rail = np.einsum("...rj,rkj->...rk", P @ Rt + t - P, self.rails[:, 1:]).reshape(*x.shape[:-1], -1)
        return np.concatenate([distance, plane, ball, strut, rail], axis=-1)

    def jacobian(self) -> np.ndarray:
        """``d residual / d x`` (m, 6) at the reference, ``x = 0``: per twist ``(w, v)``, a point ``p``
        of the upright moving at ``v + w x p`` (rows in :meth:`residual`'s order). A sphere's row is
        ``(B x (B - A), B - A) / |B - A|``, a circle's ``(B x a, a)``, a ball's ``(-[P]x, I)``, a
        strut's ``(e x T, -e)`` (the chassis' point seen from the upright moves at ``-(v + w x T)``),
        a rail's ``(P x e, e)``."""
        B, A = self.spheres[:, 0], self.spheres[:, 1]
        d = (B - A) / np.linalg.norm(B - A, axis=1)[:, None]
        Bc, a = self.circles[:, 0], self.circles[:, 1]
        P = self.balls
        ball = np.concatenate([-skew(P), np.broadcast_to(np.eye(3), (len(P), 3, 3))], axis=2)
        T, e_strut = self.struts[:, 0], self.struts[:, 1:]
        strut = np.concatenate([np.cross(e_strut, T[:, None]), -e_strut], axis=2)
        Q, e_rail = self.rails[:, 0], self.rails[:, 1:]
        rail = np.concatenate([np.cross(Q[:, None], e_rail), e_rail], axis=2)
        return np.concatenate(
            [
                np.concatenate([np.cross(B, d), d], axis=1),
                np.concatenate([np.cross(Bc, a), a], axis=1),
                ball.reshape(-1, 6),
                strut.reshape(-1, 6),
                rail.reshape(-1, 6),
            ],
            axis=0,
        )

    def twist(self, centre: np.ndarray) -> np.ndarray | None:
        """The linkage's twist ``(w, c)`` (6,) at the reference per mm of the lift of the point
        ``centre`` (``c`` its velocity, ``c_z = 1``); None unless the joints leave it one degree of
        freedom that lifts it."""
        singular, vt = np.linalg.svd(self.jacobian())[1:]
        free = len(singular) < 6 or singular[5] <= _RANK_TOLERANCE * singular[0]
        if len(singular) < 5 or singular[4] <= _RANK_TOLERANCE * singular[0] or not free:
            return None
        w, v = vt[-1, :3], vt[-1, 3:]
        c = v + np.cross(w, centre)
        if abs(c[2]) <= _RANK_TOLERANCE * np.linalg.norm(c):
            return None
        return np.concatenate([w, c]) / c[2]

    def steer_twist(self, centre: np.ndarray) -> np.ndarray | str:
        """The linkage's twist ``(w, v)`` (6,) at the reference per mm of rack travel (the rack's
        sphere centre moved along :attr:`rack_axis`), the height of the point ``centre`` held; or
        why there is none.

        The constraints other than the rack's link, with the lift's row ``(centre x e_z, e_z)``,
        leave the upright one motion, ``n`` (the null space of their Jacobian): its screw axis is
        the steer axis, whatever the tie rod. The rack's row sets its rate: ``x' = -(d distance /
        d s) / (J_rack . n) n``, the solution of ``J x' = -d residual / d s`` with the lift held.
        """
        if self.rack is None or self.rack_axis is None:
            return "no link of the upright and the chassis slides on a line (a rack)"
        J = self.jacobian()
        lift = np.concatenate([np.cross(centre, [0.0, 0.0, 1.0]), [0.0, 0.0, 1.0]])
        held = np.concatenate([np.delete(J, self.rack, axis=0), lift[None]], axis=0)
        singular, vt = np.linalg.svd(held)[1:]
        free = len(singular) < 6 or singular[5] <= _RANK_TOLERANCE * singular[0]
        if len(singular) < 5 or singular[4] <= _RANK_TOLERANCE * singular[0] or not free:
            return "the joints but the tie rod's do not leave the upright one motion, the wheel height held"
        n = vt[-1]
        rate = J[self.rack] @ n
        if abs(rate) <= _RANK_TOLERANCE * np.linalg.norm(J[self.rack]):
            return "the rack's link does not steer the motion the other joints leave"
        B, A = self.spheres[self.rack]
        by_rack = -((B - A) @ self.rack_axis) / np.linalg.norm(B - A)  # d distance / d s
        return -(by_rack / rate) * n

    def at_height(self, s: np.ndarray, centre: np.ndarray, start: np.ndarray) -> np.ndarray | None:
        """The poses ``x`` (n, 6) of the linkage that lift the point ``centre`` by ``s`` (n,) mm, by
        Gauss-Newton from ``start`` (n, 6); None unless every one converges."""
        s = np.asarray(s, dtype=float)

        def equations(y: np.ndarray) -> np.ndarray:  # (n, m + 1)
            lift = (matrices_from_rotvecs(y[:, :3]) @ centre + y[:, 3:])[:, 2] - centre[2]
            return np.concatenate([self.residual(y), (lift - s)[:, None]], axis=1)

        return _gauss_newton(equations, start)

    def at_rack(
        self, rack: np.ndarray, lift: np.ndarray, centre: np.ndarray, start: np.ndarray
    ) -> np.ndarray | None:
        """The poses ``x`` (n, 6) of the linkage steered to the rack travels ``rack`` (n,) mm (the rack
        link's chassis point moved along :attr:`rack_axis`) that lift the point ``centre`` by ``lift``
        (n,) mm, by Gauss-Newton from ``start`` (n, 6); None unless every one converges."""
        assert self.rack is not None and self.rack_axis is not None  # asked only of a linkage that steers
        rack, lift = np.asarray(rack, dtype=float), np.asarray(lift, dtype=float)
        B, A = self.spheres[self.rack]
        length = float(np.linalg.norm(B - A))
        pivots = A + rack[:, None] * self.rack_axis  # (n, 3)

        def equations(y: np.ndarray) -> np.ndarray:  # (n, m + 1)
            R, t = matrices_from_rotvecs(y[:, :3]), y[:, 3:]
            residual = self.residual(y)
            moved = np.einsum("nij,j->ni", R, B) + t - pivots
            residual[:, self.rack] = (np.sum(moved**2, axis=-1) - length**2) / (2.0 * length)
            raised = (np.einsum("nij,j->ni", R, centre) + t)[:, 2] - centre[2]
            return np.concatenate([residual, (raised - lift)[:, None]], axis=1)

        return _gauss_newton(equations, start)


def _gauss_newton(equations: Callable[[np.ndarray], np.ndarray], start: np.ndarray) -> np.ndarray | None:
    """The poses ``x`` (n, 6) that zero ``equations(x)`` (n, m) in least squares, by Gauss-Newton from
    ``start`` (n, 6) with central-difference Jacobians; None unless every one converges."""
    x = np.array(start, dtype=float)
    for _ in range(_SOLVE_STEPS):
        step = -np.einsum("nij,nj->ni", np.linalg.pinv(_central_differences(equations, x)), equations(x))
        x = x + step
        if np.abs(step).max() < _SOLVE_TOLERANCE:
            return x
    return None


def _central_differences(f: Callable[[np.ndarray], np.ndarray], x: np.ndarray) -> np.ndarray:
    """``d f / d x`` (..., m, 6) at ``x`` (..., 6) by central differences of step :data:`_JACOBIAN_STEP`."""
    steps = _JACOBIAN_STEP * np.eye(x.shape[-1])
    return np.stack([f(x + d) - f(x - d) for d in steps], axis=-1) / (2.0 * _JACOBIAN_STEP)


def _hold_directly(
    joint: JointResult,
    upright: str,
    to_vehicle: tuple[np.ndarray, np.ndarray],
    rows: dict[str, list[np.ndarray]],
) -> str:
    """Add what a joint of the upright and the chassis holds to ``rows`` (:class:`_Linkage`'s
    ``balls``, ``struts`` or ``rails``); a note saying why not where the linkage cannot take it."""
    R_vc, t_vc = to_vehicle
    kind = _linkage_kind(joint.type)
    assert joint.location is not None  # _Linkage.of checked every location
    centre = R_vc @ np.asarray(joint.location, dtype=float) + t_vc
    if kind == "point":
        rows["balls"].append(centre)
        return ""
    if kind == "line" and joint.axis is not None:
        axis = R_vc @ np.asarray(joint.axis, dtype=float)
        bases = tangent_bases(axis / np.linalg.norm(axis))
        # the line is fixed in the first part: the upright's (the chassis' point on it) or the chassis'
        on_upright = joint.parts[0] == upright
        rows["struts" if on_upright else "rails"].append(np.stack([centre, bases[:, 0], bases[:, 1]]))
        return ""
    return (
        f"joint {joint.name!r} of the upright and the chassis is a {joint.type}: the linkage does not take it"
    )


# ================================================================================ the whole
def characteristics(result: Result, poses: CornerPoses, spec: SuspensionSpec) -> SuspensionCharacteristics:
    """The suspension characteristics of a wheel corner from an identification and its poses.

    Parameters
    ----------
    result : Result
        The identification (its joints' locations and ``covariance_mm2`` for the steer axis, its
        ``noise_mm`` for the measured motion's screw axis and the roll centre).
    poses : CornerPoses
        The chassis's and the upright's poses in the result's load cases, the reference's the
        identity: the identification's own (``identify`` hands them over, fitted to the marks its
        screening kept), or :func:`corner_poses` for a result without them.
    spec : SuspensionSpec

    Returns
    -------
    SuspensionCharacteristics

    Notes
    -----
    The 1-sigma of the reference characteristics is propagated to first order (see the module
    notes): through the identified linkage's joints (their location covariances and axis sigmas)
    or the two steer-axis joints' locations, taken as independent, or through every mark of the
    upright and the chassis that the poses of the steering load cases used (mark noise
    ``result.noise_mm``) for the measured motion's screw axis; the roll centre's and the bump geometry's
    through those of the load cases of equal steer input, in quadrature with what the finite bump
    steps cost (:func:`_truncation`: estimated on the identified joints' linkage, or bounded by the
    chords; where neither, not determined).
    """
    if len(poses.points) != len(result.load_cases) or result.load_cases[poses.reference] != (
        result.reference_load_case
    ):
        raise MechanismError(
            f"[suspension]: the poses are of {len(poses.points)} load cases with reference "
            f"#{poses.reference}, the result of {len(result.load_cases)} with reference "
            f"{result.reference_load_case!r}: fit the poses to the marks the result was identified from, "
            "in its reference load case"
        )
    frame = REFERENCE_FRAME
    to_vehicle = (np.eye(3), np.zeros(3))
    if spec.R_vehicle_cmm is not None:  # every motion and point into the vehicle frame first
        assert spec.t_vehicle_cmm is not None  # SuspensionSpec sets both or neither
        to_vehicle = (spec.R_vehicle_cmm, spec.t_vehicle_cmm)
        R_vc, t_vc = to_vehicle
        frame = (
            "ISO 8855 (X forward, Y left, Z up): the vehicle frame, x_vehicle = R x_cmm + t by the "
            f"[suspension] frame entry, R = {np.round(R_vc, 9).tolist()}, t = {np.round(t_vc, 9).tolist()} mm"
        )
    motion = _Motion.of(poses, to_vehicle)
    spec = spec.in_vehicle_frame()
    ref = poses.reference
    labels = result.load_cases
    camber, toe, heading = wheel_angles(motion.R, spec)
    wheel = np.einsum("lij,j->li", motion.R, spec.wheel_centre) + motion.t
    steer = heading - heading[ref]
    groups = _Groups.of(result, motion, spec, wheel[:, 2] - wheel[ref, 2], steer, to_vehicle)
    steering, bump = groups.steering, groups.bump
    chassis = poses.parts[0]
    # the identified linkage steered at the reference: the steer axis and the rack curves' tangents
    steered = None if steering is None else _steered(result, chassis, spec, to_vehicle)
    # ------------------------------------------------------------- the steer axis
    if spec.steer_axis is not None:
        point, direction, sigma, source, sigma_source = _joint_axis(result, spec, to_vehicle)
        truncation = dict.fromkeys(REFERENCE_KEYS, 0.0)
    elif steering is None:  # no load case steers: no instant steer axis
        point, direction = np.full(3, np.nan), np.full(3, np.nan)
        sigma = {key: float("nan") for key in REFERENCE_KEYS}
        truncation = dict(sigma)
        source = (
            f"none: no load case steers ({groups.steer_what} spans {groups.steer_span:.3g} about the "
            "reference); name the steer axis's joints, steer_axis = [...], or measure load cases that steer"
        )
        sigma_source = "not computed: no steer axis"
    elif isinstance(steered, _Steered):
        point, direction, sigma, truncation, source, sigma_source = _corrected_axis(
            steered, motion, groups, labels, spec, result.noise_mm
        )
    else:  # no linkage: the secant of the measured steering motion
        point, direction, sigma, truncation, source, sigma_source = _screw_axis(
            motion, steering, groups, labels, spec, result.noise_mm
        )
        source += f"; no linkage of the identified joints steers the upright ({steered})"
    figures = axis_figures(point, direction, spec)
    bump_twist = _bump_twist(motion, bump, spec)
    cost = None
    if bump_twist is not None:
        linkage = (
            steered.linkage
            if isinstance(steered, _Steered)
            else _Linkage.of(result, chassis, spec, to_vehicle)
        )
        cost = _linkage_cost(bump_twist, linkage, spec)
    rolling = _roll_centre(bump_twist, spec, result.noise_mm, cost)
    strut = _strut(result, chassis, spec, to_vehicle)
    geometry = _bump_geometry(bump_twist, spec, result.noise_mm, strut, labels, cost)
    half_track = (
        np.einsum("lij,j->li", motion.R, spec.ground_point) + motion.t - spec.ground_point
    ) @ spec.outboard
    # point of the axis closest to the wheel centre, for the reader
    closest = point + direction * ((spec.wheel_centre - point) @ direction)
    curves: dict[str, Curve | None] = dict.fromkeys(CURVE_KEYS)
    travel = groups.wheel_travel
    if bump is not None and len(bump) >= 2:
        sub = tuple(labels[k] for k in bump)
        curves["bump_steer_deg_per_m"] = fit_curve(travel[bump], toe[bump] - toe[ref], sub, 1000.0)
        curves["camber_gain_deg_per_m"] = fit_curve(travel[bump], camber[bump] - camber[ref], sub, 1000.0)
    if steering is not None and groups.rack is not None and groups.rack_joint is not None:
        cases = steering[motion.fitted[steering] & np.isfinite(groups.rack[steering])]
        if len(cases) >= 2:
            rack = _RackTravel.of(result, poses, groups.rack_joint, to_vehicle)
            rates = _angle_rates(motion.R[cases], spec)
            tangents = steered.tangents(spec) if isinstance(steered, _Steered) else None
            for i, (key, angle, rate) in enumerate(
                (
                    ("steer_ratio_deg_per_mm", steer, rates[0]),
                    ("camber_per_rack_deg_per_mm", camber - camber[ref], rates[1]),
                )
            ):
                curve = _rack_curve(
                    motion, cases, groups.rack[cases], angle[cases], rate, rack, labels, result.noise_mm
                )
                if curve is not None and tangents is not None:
                    curve = replace(curve, tangent=float(tangents[0][i]), tangent_sigma=float(tangents[1][i]))
                curves[key] = curve
    return SuspensionCharacteristics(
        side=spec.side,
        axle=spec.axle,
        upright=spec.upright,
        chassis=chassis,
        frame=frame,
        wheel_centre_mm=spec.wheel_centre,
        spin_axis=spec.spin_axis,
        contact_patch_mm=spec.ground_point,
        steer_axis_source=source,
        steer_axis_point_mm=closest,
        steer_axis_direction=direction,
        reference={k: float(v) for k, v in figures.items()},
        reference_sigma=sigma,
        reference_truncation=truncation,
        sigma_source=sigma_source,
        camber_deg=camber,
        toe_deg=toe,
        steer_angle_deg=steer,
        wheel_centre_per_load_case_mm=wheel,
        wheel_travel_mm=groups.wheel_travel,
        half_track_change_mm=np.where(motion.fitted, half_track, np.nan),
        curves=curves,
        roll_centre=rolling,
        bump_geometry=geometry,
    )


@dataclass(frozen=True, eq=False)
class _Motion:
    """The upright seen from the chassis in every load case, in the vehicle frame, with what carries
    a change of the two parts' poses into it.

    ``R`` (L, 3, 3), ``t`` (L, 3) mm: ``x_chassis = R x_upright + t`` in the reference's vehicle
    coordinates; ``fitted`` (L,): both parts have a pose; ``poses`` and ``to_vehicle = (R_vc, t_vc)``.
    """

    R: np.ndarray
    t: np.ndarray
    fitted: np.ndarray
    poses: CornerPoses
    to_vehicle: tuple[np.ndarray, np.ndarray]

    @classmethod
    def of(cls, poses: CornerPoses, to_vehicle: tuple[np.ndarray, np.ndarray]) -> _Motion:
        Rw, tw = poses.R_world_part, poses.t_world_part
        R, t = relative_motion(Rw[:, 0], tw[:, 0], Rw[:, 1], tw[:, 1])  # in the CMM frame
        R_vc, t_vc = to_vehicle
        R = R_vc @ R @ R_vc.T  # x_v = R_vc x + t_vc on both sides of x_c = R x_u + t
        t = t @ R_vc.T + t_vc - R @ t_vc
        return cls(R, t, np.asarray(poses.fitted[:, :2].all(axis=1)), poses, to_vehicle)

    def pose_jacobians(self, cases: np.ndarray) -> np.ndarray:
        """``d theta' / d (omega_p, tau_p)`` (n, 2, 6, 6): how the motion in the vehicle frame, ``theta' =
        (Omega', T')`` (``R' -> exp([Omega']) R'``, ``t' -> t' + T'``), moves with the pose of the chassis
        (p = 0) and of the upright (p = 1) in the load cases ``cases``, world frame
        (:mod:`hardpoints.uncertainty`'s convention)."""
        Rw, tw = self.poses.R_world_part[cases], self.poses.t_world_part[cases]
        R_vc, t_vc = self.to_vehicle
        # theta (CMM frame) -> theta' (vehicle): Omega' = R_vc Omega, T' = R_vc T + [R' t_vc]_x R_vc Omega
        F = np.zeros((len(cases), 6, 6))
        F[:, :3, :3] = R_vc
        F[:, 3:, 3:] = R_vc
        F[:, 3:, :3] = skew(self.R[cases] @ t_vc) @ R_vc
        return np.stack(
            [F @ _motion_from_pose(Rw[:, 0], tw[:, 0], tw[:, 1], second=side) for side in (False, True)],
            axis=1,
        )


def _joint_axis(result: Result, spec: SuspensionSpec, to_vehicle: tuple[np.ndarray, np.ndarray]):
    """The steer axis through two joints' locations, and its characteristics' 1-sigma (the joints
    taken as independent; a complex step through the six coordinates); the locations are
    brought into the vehicle frame by ``to_vehicle`` = (R, t)."""
    assert spec.steer_axis is not None  # called for a [suspension] table with a steer_axis entry
    joints = [result.joint(name) for name in spec.steer_axis]
    for joint in joints:
        if joint.location is None or not np.isfinite(joint.location).all():
            raise MechanismError(f"[suspension]: steer_axis: joint {joint.name!r} has no location")
    R_vc, t_vc = to_vehicle
    a, b = (R_vc @ np.asarray(j.location, dtype=float) + t_vc for j in joints)
    steps = 1j * _STEP * np.eye(6)  # (6, 6)
    pa, pb = a + steps[:, :3], b + steps[:, 3:]
    gradients = _stacked(axis_figures(pa, pb - pa, spec)).imag / _STEP  # (k, 6)
    covs = [None if j.covariance_mm2 is None else R_vc @ j.covariance_mm2 @ R_vc.T for j in joints]
    if all(c is not None and np.isfinite(c).all() for c in covs):
        C = np.zeros((6, 6))
        C[:3, :3], C[3:, 3:] = covs
        variances = np.einsum("ki,ij,kj->k", gradients, C, gradients)
        sigma = dict(zip(REFERENCE_KEYS, np.sqrt(np.maximum(variances, 0.0)).tolist(), strict=True))
        sigma_source = (
            f"first order from the locations' covariances of joints {spec.steer_axis[0]!r} and "
            f"{spec.steer_axis[1]!r}, taken as independent (their model error, systematic_mm, not included)"
        )
    else:
        sigma = {key: float("nan") for key in REFERENCE_KEYS}
        sigma_source = "not computed: a steer-axis joint has no first-order covariance"
    u = (b - a) / np.linalg.norm(b - a)
    u = -u if u[2] < 0 else u
    source = f"the line through the locations of joints {spec.steer_axis[0]!r} and {spec.steer_axis[1]!r}"
    return a, u, sigma, source, sigma_source


def _stacked(figures: dict[str, np.ndarray]) -> np.ndarray:
    """The figures of :func:`axis_figures` as one array (k, ...), in :data:`REFERENCE_KEYS` order."""
    return np.stack([figures[key] for key in REFERENCE_KEYS])


def _axis_of_twist(w: np.ndarray, v: np.ndarray, spec: SuspensionSpec) -> np.ndarray:
    """The reference figures (k, ...) of the screw axes of twists ``(w, v)`` (..., 3) (complex-step safe)."""
    ww = np.sum(w * w, axis=-1)
    return _stacked(axis_figures(np.cross(w, v) / ww[..., None], w, spec))


def _height_of_twist(w: np.ndarray, v: np.ndarray, spec: SuspensionSpec) -> np.ndarray:
    """The roll-centre height (1, ...) of twists ``(w, v)`` (..., 3) (complex-step safe)."""
    return roll_centre(w, v, spec)["height_mm"][None]


def _bump_twist(motion: _Motion, bump: np.ndarray | None, spec: SuspensionSpec) -> _Twist | None:
    """The twist of the upright per mm of the wheel centre's height over the bump load cases that
    give both parts a pose (None without two of them)."""
    if bump is None:
        return None
    cases = bump[motion.fitted[bump]]
    if len(cases) < 2:
        return None
    r = int(np.flatnonzero(cases == motion.poses.reference)[0])
    return _Twist.fit(motion, cases, r, "wheel height", spec)


@dataclass(frozen=True, eq=False)
class _StepsCost:
    """What the finite bump steps cost the fitted slope ``(w, c)`` of a :class:`_Twist`.

    ``delta`` (6,): the fit's error estimated on the identified linkage ``linkage``
    (:func:`_linkage_cost`); or both None, and ``why`` says why: then :func:`_truncation` bounds it
    from the chords.
    """

    delta: np.ndarray | None
    linkage: _Linkage | None
    why: str


def _linkage_cost(twist: _Twist, linkage: _Linkage | str, spec: SuspensionSpec) -> _StepsCost:
    """What the finite bump steps cost the twist, estimated on the identified linkage's own path.

    The linkage of the identified joints (:class:`_Linkage`, taken as ideal) is solved at the wheel
    heights of the bump cases (from their measured poses); at the reference its twist is exact (the
    null space of its constraints' Jacobian). The same polynomial fit of its poses gives ``delta``,
    the fit's slope less the exact one: the error that the steps and the path's curvature make (for
    a quadratic through cases at ``-h1, 0, h2``, ``-f3 h1 h2 / 6`` per component, ``f3`` the third
    derivative). The measured motion differs from the linkage's by the joints' elasticity and the
    noise, which change the path's curvature far less than its slope.
    """
    if isinstance(linkage, str):
        return _StepsCost(None, None, linkage)
    centre = spec.wheel_centre
    exact = linkage.twist(centre)
    joints = ", ".join(repr(name) for name in linkage.names)
    if exact is None:
        return _StepsCost(
            None, None, f"joints {joints} do not leave the upright one motion that lifts the wheel"
        )
    R, t = twist.motion.R[twist.cases], twist.motion.t[twist.cases]
    starts = np.concatenate([rotvecs_from_matrices(R), t], axis=1)
    x = linkage.at_height(twist.s, centre, starts)
    if x is None:
        return _StepsCost(
            None, None, f"the linkage of joints {joints} has no pose at the bump cases' wheel heights"
        )
    Y = np.concatenate([x[:, :3], x[:, 3:] + matrices_from_rotvecs(x[:, :3]) @ centre - centre], axis=1)
    return _StepsCost(twist.weights() @ Y - exact, linkage, "")


def _truncation(
    twist: _Twist,
    ratios: Callable[[np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray]],
    spec: SuspensionSpec,
    cost: _StepsCost,
) -> np.ndarray:
    """What the finite steps cost figures ``N / D`` (k,) of the twist; NaN where not determined.

    With the identified linkage's estimate ``cost.delta`` of the fitted slope's error
    (:func:`_linkage_cost`): the change of each figure when the slope ``(w, c)`` less ``delta`` is
    taken instead, an estimate. Without one, a bound:

    Each of the six fitted motions (the rotation vector and the wheel centre's translation, as
    functions of the abscissa) is taken to have a monotone slope between the nearest cases below
    and above the reference (no inflection there): by the mean value theorem its slope at the
    reference then lies between those of its chords to them, so the slope ``(w, c)`` that was
    fitted is off by at most ``h = max(|fitted - chord|)`` in each component. ``ratios(w, v)``
    gives the figures as ratios of linear functions of the twist, ``(N, D)`` (k, ...), which take
    their extremes over the box ``fitted +- h`` at its 64 corners; the bound is the largest change
    of each figure there, NaN where ``D`` changes sign in the box (the figure may be anywhere: an
    instant centre at infinity) or the cases do not lie on both sides of the reference. The bound
    falls as the steps, the fit's error as their square.
    """
    centre = spec.wheel_centre
    numerator, denominator = ratios(twist.w, twist.v)
    value = numerator / denominator  # (k,)
    slope = np.concatenate([twist.w, twist.v + np.cross(twist.w, centre)])
    if cost.delta is not None:
        w, c = slope[:3] - cost.delta[:3], slope[3:] - cost.delta[3:]
        N, D = ratios(w, c - np.cross(w, centre))
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.abs(N / D - value)
    chords = twist.chords()
    if chords is None:
        return np.full(value.shape, np.nan)
    half = np.abs(chords - slope).max(axis=0)  # (6,)
    corners = slope + np.array(list(itertools.product((-1.0, 1.0), repeat=6))) * half  # (64, 6)
    w = corners[:, :3]
    N, D = ratios(w, corners[:, 3:] - np.cross(w, centre))  # (k, 64)
    with np.errstate(divide="ignore", invalid="ignore"):
        bound = np.abs(N / D - value[:, None]).max(axis=1)
    crosses = (D.min(axis=1) <= 0.0) & (D.max(axis=1) >= 0.0)
    return np.where(crosses, np.nan, bound)


def _steps(twist: _Twist, cost: _StepsCost) -> str:
    """What the truncation is, in words."""
    if cost.linkage is not None:
        return (
            "in quadrature with an estimate of what the finite bump steps cost (truncation: the same fit's "
            "error on the path of the identified linkage through the same wheel heights, its joints "
            f"{', '.join(repr(name) for name in cost.linkage.names)} taken as ideal)"
        )
    below, above = twist.s[twist.s < 0.0], twist.s[twist.s > 0.0]
    if not (len(below) and len(above)):
        return (
            f"no bound on what the finite steps cost (no linkage: {cost.why}): the bump cases do not lie on "
            "both sides of the reference; the figures are not determined from these load cases (measure "
            "bump cases above and below the reference, close to it)"
        )
    return (
        f"in quadrature with a bound on what the finite steps cost (no linkage: {cost.why}; truncation: "
        "each fitted motion's slope taken as monotone between the nearest bump cases, "
        f"{-below.max():.3g} mm below and {above.min():.3g} mm above the reference; it falls as those steps)"
    )


#: What a figure whose truncation has no bound is said to be.
_NOT_DETERMINED = (
    "not determined from these load cases: between the slopes of the chords to the nearest bump cases "
    "below and above the reference, it may take any value (its denominator changes sign); measure bump "
    "cases closer to the reference"
)


def _roll_centre(
    twist: _Twist | None, spec: SuspensionSpec, noise_mm: float, cost: _StepsCost | None
) -> RollCentre | None:
    """The roll centre (one corner, symmetric) from the bump load cases' twist, its 1-sigma through
    every mark the poses of those cases used, in quadrature with its truncation (:func:`_truncation`)."""
    if twist is None or cost is None:
        return None
    figures = roll_centre(twist.w, twist.v, spec)
    noise = twist.sigma(lambda w, v: _height_of_twist(w, v, spec), noise_mm)

    def ratio(w: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        numerator, denominator = _roll_ratio(w, v, spec)
        return numerator[None], denominator[None]

    bound = _truncation(twist, ratio, spec, cost)
    unbounded = cost.delta is None and twist.chords() is not None and np.isnan(bound[0])
    return RollCentre(
        height_mm=float(figures["height_mm"]),
        sigma_mm=float(np.hypot(noise[0], bound[0])),
        instant_centre_mm=figures["instant_centre_mm"],
        source=(
            "one corner, left-right symmetry assumed (the centre plane is y = 0 of the frame): the "
            f"front-view instant centre of the upright from its motion in the {len(twist.cases)} load cases "
            "of equal steer input; the line from the contact patch through it meets the centre plane at the "
            f"roll centre; 1-sigma first order from the mark noise, {_steps(twist, cost)}"
            + (f"; {_NOT_DETERMINED}" if unbounded else "")
        ),
        truncation_mm=float(bound[0]),
    )


def _strut(
    result: Result, chassis: str, spec: SuspensionSpec, to_vehicle: tuple[np.ndarray, np.ndarray]
) -> tuple[str, np.ndarray, np.ndarray] | None:
    """The first identified sliding joint of the upright and the chassis (a ``strut``, or a
    cylindrical joint: a damper's line): its name, a point of its line (the strut's top mount, mm)
    and its axis (unit, pointing up) in the vehicle frame; None without one (or without its
    location). At the reference both parts' frames coincide, so the rate along the line does not
    depend on which part carries it, nor on where along it the point is."""
    R_vc, t_vc = to_vehicle
    for joint in result.joints:
        if not joint_type(joint.type).slides or set(joint.parts) != {spec.upright, chassis}:
            continue
        if joint.location is None or joint.axis is None:
            continue
        top = R_vc @ np.asarray(joint.location, dtype=float) + t_vc
        axis = R_vc @ np.asarray(joint.axis, dtype=float)
        if not (np.isfinite(top).all() and np.isfinite(axis).all()):
            continue
        axis = axis / np.linalg.norm(axis)
        return joint.name, top, axis if axis[2] >= 0 else -axis
    return None


def _bump_geometry(
    twist: _Twist | None,
    spec: SuspensionSpec,
    noise_mm: float,
    strut: tuple[str, np.ndarray, np.ndarray] | None,
    labels: Sequence[str],
    cost: _StepsCost | None,
) -> BumpGeometry | None:
    """The bump geometry (:func:`bump_figures`) from the twist of the bump load cases per mm of the
    wheel centre's height, its 1-sigma through every mark the poses of those cases used (the
    strut's top mount and axis, and the vehicle's data, taken as exact) in quadrature with its
    truncation (:func:`_truncation`), and why a figure is absent or not determined."""
    if twist is None or cost is None:
        return None
    line = None if strut is None else (strut[1], strut[2])

    def ratios(w: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        pairs = _bump_ratios(w, v, spec, line)
        return np.stack([pairs[key][0] for key in BUMP_KEYS]), np.stack([pairs[key][1] for key in BUMP_KEYS])

    def stacked(w: np.ndarray, v: np.ndarray) -> np.ndarray:
        numerator, denominator = ratios(w, v)
        return numerator / denominator

    values = stacked(twist.w, twist.v)
    finite = np.isfinite(values.real)
    noise = np.where(finite, twist.sigma(stacked, noise_mm), np.nan)
    bound = _truncation(twist, ratios, spec, cost)
    notes = {key: why for key, why in anti_inputs(spec).items() if isinstance(why, str)}
    if strut is None:
        notes["strut_motion_ratio"] = "absent: no sliding joint (a strut) of the upright and the chassis"
    if cost.delta is None and twist.chords() is not None:
        notes |= {
            key: _NOT_DETERMINED
            for key, f, b in zip(BUMP_KEYS, finite, bound, strict=True)
            if f and np.isnan(b)
        }
    what = (
        "no strut joint identified: no motion ratio"
        if strut is None
        else (f"the motion ratio along the axis of joint {strut[0]!r} at its top mount")
    )
    cases = twist.cases
    return BumpGeometry(
        figures=dict(zip(BUMP_KEYS, values.real.tolist(), strict=True)),
        sigma=dict(zip(BUMP_KEYS, np.hypot(noise, bound).tolist(), strict=True)),
        load_cases=tuple(labels[k] for k in cases),
        source=(
            "the instant screw of the upright relative to the chassis per mm of the wheel centre's "
            f"height, the derivative of a {'line' if len(cases) < 3 else 'quadratic'} fitted to the motion "
            f"in the {len(cases)} load cases of equal steer input, projected into the front view (the plane "
            f"x of the contact patch) and the side view (its plane y); {what}; 1-sigma first order from "
            f"the mark noise of every mark those poses used, {_steps(twist, cost)}"
        ),
        truncation=dict(zip(BUMP_KEYS, np.where(finite, bound, np.nan).tolist(), strict=True)),
        notes=notes,
    )


@dataclass(frozen=True, eq=False)
class _Groups:
    """The load cases grouped by the motion itself, not by their labels.

    ``wheel_travel`` (L,) mm: the wheel centre's height seen from the chassis, less the
    reference's. ``rack`` (L,) mm or None: the travel along the rack of a sphere-on-line joint of
    the chassis (the inner tie-rod joint, ``extra["travel_mm"]``), positive to +Y of the vehicle
    frame, relative to the reference; ``rack_joint`` its name. ``steer_measure`` (L,): the rack
    travel, else the steer angle (deg); ``steer_what`` says which, ``steer_span`` its range over
    the steering cases. ``steering``: the reference's group of wheel travel (:func:`motion_group`),
    None when it does not steer; ``bump``: the reference's group of the steer measure, None when
    the wheel does not travel in it.
    """

    wheel_travel: np.ndarray
    rack: np.ndarray | None
    rack_joint: str | None
    steer_measure: np.ndarray
    steer_what: str
    steer_span: float
    steering: np.ndarray | None
    bump: np.ndarray | None
    floor_mm: float

    @classmethod
    def of(
        cls,
        result: Result,
        motion: _Motion,
        spec: SuspensionSpec,
        wheel_travel: np.ndarray,
        steer_deg: np.ndarray,
        to_vehicle: tuple[np.ndarray, np.ndarray],
    ) -> _Groups:
        ref = motion.poses.reference
        floor = GROUP_GAP_NOISE * result.noise_mm if np.isfinite(result.noise_mm) else 0.0
        wheel_travel = np.where(motion.fitted, wheel_travel, np.nan)
        heading = np.where(motion.fitted, np.radians(steer_deg), np.nan)
        lever = float(np.linalg.norm(spec.wheel_centre - spec.ground_point))
        rack_joint, rack = _rack_travel(result, motion.poses.parts[0], spec, to_vehicle)
        if rack is not None:
            measure, what, floor_steer = (
                rack,
                f"the travel of joint {rack_joint!r} along the rack (mm)",
                floor,
            )
        else:
            measure, what = np.degrees(heading), "the steer angle (deg)"
            floor_steer = float(np.degrees(floor / lever))
        bumps, turns = _span(wheel_travel), lever * _span(heading)  # mm: how far each moves the wheel
        steering = motion_group(wheel_travel, ref, max(GROUP_GAP * max(bumps, turns), floor))
        bump = motion_group(
            measure, ref, max(GROUP_GAP * _span(measure) * max(1.0, bumps / turns), floor_steer)
        )
        span = _span(measure[steering])
        # a group steers when its turn moves the wheel further than its wheel travel, and more than the noise
        steers = (
            lever * _span(heading[steering]) > max(_span(wheel_travel[steering]), floor)
            and span > floor_steer
        )
        travels = _span(wheel_travel[bump]) > max(lever * _span(heading[bump]), floor)
        return cls(
            wheel_travel,
            rack,
            rack_joint,
            measure,
            what,
            span,
            steering if steers and len(steering) >= 2 else None,
            bump if travels and len(bump) >= 2 else None,
            floor,
        )


def _angle_rates(R_chassis_upright: np.ndarray, spec: SuspensionSpec) -> tuple[np.ndarray, np.ndarray]:
    """How the heading and the camber of :func:`wheel_angles` move with a turn ``Omega`` of the upright
    seen from the chassis (``R -> exp([Omega]) R``): ``d heading / d Omega`` and ``d camber / d Omega``,
    (n, 3) each, deg per rad. With ``a`` the spin axis so turned, ``da = Omega x a``:
    ``d heading = (a_x da_y - a_y da_x) / (a_x^2 + a_y^2)``, ``d camber = -da_z / sqrt(1 - a_z^2)``, and
    ``q . (Omega x a) = Omega . (a x q)``."""
    a = np.einsum("...ij,j->...i", R_chassis_upright, spec.spin_axis)
    e = np.eye(3)
    heading = (a[:, 0, None] * np.cross(a, e[1]) - a[:, 1, None] * np.cross(a, e[0])) / (
        a[:, 0, None] ** 2 + a[:, 1, None] ** 2
    )
    camber = -np.cross(a, e[2]) / np.sqrt(np.maximum(1.0 - a[:, 2, None] ** 2, 1e-300))
    return np.degrees(heading), np.degrees(camber)


@dataclass(frozen=True, eq=False)
class _RackTravel:
    """What moves the rack travel of :func:`_rack_travel`: the travel of the rack joint's centre ``c``
    (its location, carried by the rack's part ``k``, the tie rod) along its axis ``u`` (both in the
    CMM frame of the reference), ``s_l = sign u . (R_l c + t_l - c)``, ``(R_l, t_l)`` the tie rod seen
    from the chassis and ``sign`` that of ``u``'s Y in the vehicle frame. Its error has three parts:
    the two parts' poses (their marks), ``c`` (``covariance`` (3, 3) mm^2, the identification's) and
    ``u`` (``axis_sigma_rad``, split equally between its two tilts). ``k`` is None when the poses do
    not hold the tie rod; ``covariance`` None when the joint has no first-order covariance.
    """

    k: int | None
    c: np.ndarray
    u: np.ndarray
    sign: float
    covariance: np.ndarray | None
    axis_sigma_rad: float
    poses: CornerPoses

    @classmethod
    def of(
        cls, result: Result, poses: CornerPoses, name: str, to_vehicle: tuple[np.ndarray, np.ndarray]
    ) -> _RackTravel:
        joint = result.joint(name)
        assert joint.location is not None and joint.axis is not None  # _rack_travel found it
        other = joint.parts[1] if joint.parts[0] == poses.parts[0] else joint.parts[0]
        k = poses.parts.index(other) if other in poses.parts else None
        u = np.asarray(joint.axis, dtype=float)
        cov = joint.covariance_mm2
        axis_sigma = joint.uncertainty.axis_sigma_deg if joint.uncertainty is not None else None
        finite = cov is not None and np.isfinite(cov).all() and axis_sigma is not None
        return cls(
            k,
            np.asarray(joint.location, dtype=float),
            u,
            1.0 if (to_vehicle[0] @ u)[1] >= 0 else -1.0,
            np.asarray(cov, dtype=float) if finite else None,
            float(np.radians(axis_sigma)) if finite and axis_sigma is not None else float("nan"),
            poses,
        )

    def gradients(self, cases: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``d s_l / d`` the poses of the chassis and the tie rod (n, 2, 6) (world frame, the
        convention of :mod:`hardpoints.uncertainty`), ``d s_l / d c`` (n, 3) and ``d s_l / d u`` (n, 3)."""
        assert self.k is not None  # asked only when the poses hold the tie rod
        Rw, tw = self.poses.R_world_part[cases], self.poses.t_world_part[cases]
        R, t = relative_motion(Rw[:, 0], tw[:, 0], Rw[:, self.k], tw[:, self.k])
        carried = R @ self.c  # (n, 3)
        by_motion = self.sign * np.concatenate(
            [np.cross(carried, self.u), np.broadcast_to(self.u, carried.shape)], axis=1
        )  # (n, 6): d s / d (Omega, T), R -> exp([Omega]) R, t -> t + T
        by_pose = np.stack(
            [
                np.einsum(
                    "ni,nij->nj", by_motion, _motion_from_pose(Rw[:, 0], tw[:, 0], tw[:, self.k], second=side)
                )
                for side in (False, True)
            ],
            axis=1,
        )
        by_location = self.sign * np.einsum("nji,j->ni", R - np.eye(3), self.u)
        by_axis = self.sign * (carried + t - self.c)
        return by_pose, by_location, by_axis


def _slope_gradients(x: np.ndarray, y: np.ndarray, degree: int) -> tuple[np.ndarray, np.ndarray]:
    """``d slope / d y_l`` and ``d slope / d x_l`` (n,) each of the least-squares polynomial of ``degree``
    through ``(x, y)`` (n,), its slope at ``x = 0`` (the coefficient of ``x``): ``c = (V^T V)^-1 V^T y``,
    and ``dc / dx_l = (V^T V)^-1 (g_l e_l - V_l (g_l . c))``, ``g_l = dV_l / dx_l``, ``e_l`` the residual."""
    powers = np.arange(degree + 1)
    V = x[:, None] ** powers
    pinv = np.linalg.pinv(V)
    coefficients = pinv @ y
    g = powers * x[:, None] ** np.maximum(powers - 1, 0)
    residual = y - V @ coefficients
    by_x = ((pinv @ pinv.T) @ (g * residual[:, None] - V * (g @ coefficients)[:, None]).T)[1]
    return pinv[1], by_x


def _rack_curve(
    motion: _Motion,
    cases: np.ndarray,
    rack: np.ndarray,
    angle: np.ndarray,
    rate: np.ndarray,
    travel: _RackTravel,
    labels: Sequence[str],
    noise_mm: float,
) -> Curve | None:
    """A curve of a wheel angle against the rack travel over the steering cases ``cases`` (n,): the fit
    of :func:`fit_curve` and the 1-sigma of its slope propagated to first order from every estimated
    input, the abscissa's included.

    ``rack`` (n,) mm and ``angle`` (n,) deg are relative to the reference's; ``rate`` (n, 3) is the
    angle's change with a turn of the upright seen from the chassis (:func:`_angle_rates`). The slope
    moves with the angle through the poses of the upright and the chassis, and with the rack travel
    through the poses of the chassis and the tie rod and the rack joint's location and axis
    (:class:`_RackTravel`): the marks' part at ``noise_mm`` on every mark those poses used, the
    location's and the axis' from the identification's covariances, taken as independent of the
    marks' part (the location's dominates: its error along the weak direction moves the travel as
    the tie rod turns). NaN where an input has no error stated (no noise, no covariance, the poses
    without the tie rod).
    """
    curve = fit_curve(rack, angle, tuple(labels[k] for k in cases), 1.0)
    if curve is None:
        return None
    if travel.k is None or travel.covariance is None or not np.isfinite(noise_mm):
        return Curve(curve.slope, float("nan"), curve.degree, curve.load_cases, curve.coefficients)
    by_y, by_x = _slope_gradients(rack, angle, curve.degree)
    r = int(np.flatnonzero(cases == motion.poses.reference)[0])
    rack_pose, by_location, by_axis = travel.gradients(cases)
    by_motion = np.concatenate([by_y[:, None] * rate, np.zeros_like(rate)], axis=1)  # (n, 6)
    angle_pose = np.einsum("nj,npji->npi", by_motion, motion.pose_jacobians(cases))  # (n, 2, 6)
    by_pose = np.stack(
        [
            angle_pose[:, 0] + by_x[:, None] * rack_pose[:, 0],
            angle_pose[:, 1],
            by_x[:, None] * rack_pose[:, 1],
        ],
        axis=1,
    )  # (n, 3, 6): the chassis, the upright, the tie rod
    d_local, d_world = motion.poses.sensitivities(cases, r, (0, 1, travel.k))
    n, _, _, m, _ = d_local.shape
    S = np.einsum("npi,npij->pj", by_pose, d_local.reshape(n, 3, 6, 3 * m))
    Y = np.einsum("npi,npij->npj", by_pose, d_world.reshape(n, 3, 6, 3 * m))
    marks = noise_mm**2 * (np.sum(S * S) + np.sum(Y * Y))
    J_c = by_x @ by_location
    J_u = by_x @ by_axis
    J_u = J_u - travel.u * (travel.u @ J_u)  # the axis tilts normal to itself
    variance = marks + J_c @ travel.covariance @ J_c + 0.5 * travel.axis_sigma_rad**2 * (J_u @ J_u)
    return Curve(curve.slope, float(np.sqrt(variance)), curve.degree, curve.load_cases, curve.coefficients)


#: The step (mm, and rad for an axis) of the central differences of the steered linkage over the joints.
_TANGENT_STEP = 1e-3


@dataclass(frozen=True, eq=False)
class _Steered:
    """The identified joints' linkage (:class:`_Linkage`, taken as ideal) steered by its rack at the
    reference with the wheel centre's height held, and what moves it: one solve shared by the steer
    axis and the tangents of the curves against the rack travel.

    ``twist`` (6,): ``(w, v)`` per mm of rack travel (:meth:`_Linkage.steer_twist`). ``terms``: per
    joint of the linkage, ``(name, D, C)``: ``D`` (6, q) the twist's derivative with respect to the
    joint's q inputs (its location's coordinates, mm, and where the linkage takes its axis the
    axis' two tilts, rad), by central differences of step :data:`_TANGENT_STEP`; ``C`` (q, q) their
    covariance (the location's, and the axis' sigma split equally between its two tilts), the
    joints taken as independent; both None where the joint has no first-order covariance (or the
    linkage does not steer with it moved).
    """

    twist: np.ndarray
    linkage: _Linkage
    terms: tuple[tuple[str, np.ndarray | None, np.ndarray | None], ...]

    def sigma(
        self, figures: Callable[[np.ndarray, np.ndarray], np.ndarray], scale_free: bool
    ) -> tuple[np.ndarray, tuple[str, ...]]:
        """The first-order 1-sigma (k,) of ``figures(w, v)`` (k, ...) of the twist (complex-step safe),
        and the joints without a covariance that move them (then NaN). ``scale_free``: the figures
        do not change with the twist's size (those of its screw axis), which is all the rack link's
        joints move, so those joints do not enter."""
        z = self.twist + 1j * _STEP * np.eye(6)
        gradient = figures(z[:, :3], z[:, 3:]).imag / _STEP  # (k, 6)
        variance = np.zeros(len(gradient))
        missing = []
        for name, D, C in self.terms:
            if scale_free and name in self.linkage.rack_names:
                continue
            if D is None or C is None:
                missing.append(name)
                continue
            G = gradient @ D
            variance += np.einsum("ki,ij,kj->k", G, C, G)
        if missing:
            return np.full(len(gradient), np.nan), tuple(missing)
        return np.sqrt(variance), ()

    def tangents(self, spec: SuspensionSpec) -> tuple[np.ndarray, np.ndarray]:
        """The tangents at the reference of the steer angle and the camber against the rack travel,
        deg/mm (2,), and their 1-sigma (2,), NaN where a joint of the linkage has no covariance."""
        heading_rate, camber_rate = (rate[0] for rate in _angle_rates(np.eye(3)[None], spec))
        rates = np.stack([heading_rate, camber_rate])

        def angles(w: np.ndarray, v: np.ndarray) -> np.ndarray:  # (2, ...)
            return np.einsum("kj,...j->k...", rates, w)

        return angles(self.twist[:3], self.twist[3:]), self.sigma(angles, scale_free=False)[0]


def _steered(
    result: Result, chassis: str, spec: SuspensionSpec, to_vehicle: tuple[np.ndarray, np.ndarray]
) -> _Steered | str:
    """The identified joints' linkage steered by its rack, the wheel centre's height held
    (:class:`_Steered`), with its twist's derivatives over every joint that has a first-order
    covariance; or why there is none (a joint the linkage cannot take, a part that is not a link, no
    rack, or joints that do not leave the upright one steering motion)."""
    joints = list(result.joints)
    linkage = _Linkage.of_joints(joints, chassis, spec, to_vehicle)
    if isinstance(linkage, str):
        return linkage
    twist = linkage.steer_twist(spec.wheel_centre)
    if isinstance(twist, str):
        return f"the linkage of joints {', '.join(map(repr, linkage.names))}: {twist}"

    def moved(k: int, joint: JointResult) -> np.ndarray | None:
        trial = _Linkage.of_joints(joints[:k] + [joint] + joints[k + 1 :], chassis, spec, to_vehicle)
        x = trial if isinstance(trial, str) else trial.steer_twist(spec.wheel_centre)
        return None if isinstance(x, str) else x

    terms: list[tuple[str, np.ndarray | None, np.ndarray | None]] = []
    for k, joint in enumerate(joints):
        if joint.name not in linkage.names:
            continue
        cov, axis_sigma = joint.covariance_mm2, joint.axis_sigma_deg
        uses_axis = joint.axis is not None and _linkage_kind(joint.type) != "point"
        if cov is None or not np.isfinite(cov).all() or (uses_axis and axis_sigma is None):
            terms.append((joint.name, None, None))
            continue
        assert joint.location is not None  # a joint of the linkage has one
        location = np.asarray(joint.location, dtype=float)
        changes = [replace(joint, location=location + _TANGENT_STEP * d) for d in np.eye(3)]
        changes += [replace(joint, location=location - _TANGENT_STEP * d) for d in np.eye(3)]
        blocks = [np.asarray(cov, dtype=float)]
        if uses_axis and joint.axis is not None and axis_sigma is not None:
            axis = np.asarray(joint.axis, dtype=float)
            tilts = tangent_bases(axis / np.linalg.norm(axis)).T
            changes[3:3] = [replace(joint, axis=axis + _TANGENT_STEP * e) for e in tilts]
            changes += [replace(joint, axis=axis - _TANGENT_STEP * e) for e in tilts]
            blocks.append(np.eye(2) * np.radians(axis_sigma) ** 2 / 2.0)
        twists = [moved(k, change) for change in changes]
        ends = [x for x in twists if x is not None]
        if len(ends) < len(twists):
            terms.append((joint.name, None, None))
            continue
        q = len(ends) // 2
        D = (np.stack(ends[:q], axis=1) - np.stack(ends[q:], axis=1)) / (2.0 * _TANGENT_STEP)  # (6, q)
        C = np.zeros((q, q))
        C[:3, :3] = blocks[0]
        if len(blocks) > 1:
            C[3:, 3:] = blocks[1]
        terms.append((joint.name, D, C))
    return _Steered(twist, linkage, tuple(terms))


def _span(values: np.ndarray) -> float:
    """The range of the finite ``values`` (0 without any)."""
    finite = values[np.isfinite(values)]
    return float(np.ptp(finite)) if len(finite) else 0.0


def _rack_travel(
    result: Result, chassis: str, spec: SuspensionSpec, to_vehicle: tuple[np.ndarray, np.ndarray]
) -> tuple[str | None, np.ndarray | None]:
    """The first sliding joint of the chassis and a part other than the upright (a sphere-on-line:
    the inner tie-rod joint) whose travel
    the identification measured (``extra["travel_mm"]``), and that travel signed positive to +Y of
    the vehicle frame; ``(None, None)`` without one."""
    for joint in result.joints:
        travel = joint.extra.get("travel_mm") if joint.extra else None
        if (
            not joint_type(joint.type).slides
            or chassis not in joint.parts
            or spec.upright in joint.parts
            or travel is None
            or joint.axis is None
        ):
            continue
        travel = np.asarray(travel, dtype=float)
        if travel.shape != (len(result.load_cases),):
            continue
        sign = 1.0 if (to_vehicle[0] @ np.asarray(joint.axis, dtype=float))[1] >= 0 else -1.0
        return joint.name, sign * (travel - travel[result.load_cases.index(result.reference_load_case)])
    return None, None


def _linkage_axis(steered: _Steered, spec: SuspensionSpec, groups: _Groups, labels: Sequence[str]):
    """The instant screw axis of the upright at the reference from the identified joints' linkage
    steered by its rack with the wheel centre's height held (:class:`_Steered`: no steps), and its
    characteristics' 1-sigma from the joints' covariances (the rack link's joints, which only scale
    the twist, do not move it)."""
    w, v = steered.twist[:3], steered.twist[3:]
    point, direction = np.cross(w, v) / (w @ w), w / np.linalg.norm(w)
    noise, missing = steered.sigma(lambda w, v: _axis_of_twist(w, v, spec), scale_free=True)
    sigma = dict(zip(REFERENCE_KEYS, noise.tolist(), strict=True))
    linkage = steered.linkage
    held = [name for name in linkage.names if name not in linkage.rack_names]
    assert groups.steering is not None  # steered only when some load cases steer
    cases = groups.steering
    source = (
        "instant screw axis of the upright relative to the chassis at the reference: the identified "
        f"joints' linkage (joints {', '.join(map(repr, linkage.names))} taken as ideal) steered by its "
        f"rack (joint {linkage.rack_names[1]!r}) with the wheel centre's height held, the derivative at the "
        f"reference (no steps); steered in the {len(cases)} load cases of the reference's wheel travel "
        f"({', '.join(labels[k] for k in cases)}), grouped by the motion, not by their labels"
    )
    if missing:
        sigma_source = (
            f"not computed: joint{'s' if len(missing) > 1 else ''} {', '.join(map(repr, missing))} of the "
            "linkage ha{} no first-order covariance".format("ve" if len(missing) > 1 else "s")
        )
    else:
        sigma_source = (
            "first order from the location covariances and axis sigmas of joints "
            f"{', '.join(map(repr, held))} (an axis' tilt split equally between its two "
            "directions), taken as independent; the rack link's joints only scale the twist and do "
            "not move the axis; the joints' model error (elastic joints taken as ideal ones at their "
            "centres, systematic_mm) not included"
        )
    u = direction if direction[2] >= 0 else -direction
    return point, u, sigma, source, sigma_source


def _corrected_axis(
    steered: _Steered,
    motion: _Motion,
    groups: _Groups,
    labels: Sequence[str],
    spec: SuspensionSpec,
    noise_mm: float,
):
    """The steer axis at the reference where the identified joints' linkage steers the upright: the
    measured steering motion's derivative (the quadratic in the rack travel over the steering cases,
    :class:`_Twist`) corrected by the linkage's own truncation, its characteristics' 1-sigma from
    the mark noise; the linkage's instant axis (:func:`_linkage_axis`) where the steering cases are
    too few for the fit.

    With ``tau_i`` the linkage's instant twist per mm of rack (:meth:`_Linkage.steer_twist`),
    ``tau_m`` the measured fit's and ``tau_o`` the same fit of the linkage's own poses solved at the
    steering cases' rack travels and wheel heights (:func:`_linkage_fit`: the same steps, the same
    truncation), the twist is ``tau_i + tau_m - tau_o``: the measured motion's derivative less what
    the steps cost the linkage, so that what taking the joints as ideal costs (elastic joints) stays
    in the measurement. ``reference_truncation`` is the linkage's own truncation, the figures of
    ``tau_i`` less those of ``tau_o``. The truncation correction's own sigma from the joints'
    covariances is left out: over noise draws it moves with the measured fit (both fits share the
    measured rack travels and wheel heights), and the corrected figures' error stays within the
    mark-noise sigma (docs/suspension.md, 50 draws per corner).
    """
    fitted = _linkage_fit(steered, motion, groups, spec)
    if isinstance(fitted, str):
        point, u, sigma, source, sigma_source = _linkage_axis(steered, spec, groups, labels)
        return point, u, sigma, dict.fromkeys(REFERENCE_KEYS, 0.0), f"{source}; {fitted}", sigma_source
    measured, own = fitted
    instant = steered.twist
    twist = instant + np.concatenate([measured.w, measured.v]) - own
    w, v = twist[:3], twist[3:]
    point, direction = np.cross(w, v) / (w @ w), w / np.linalg.norm(w)
    own_truncation = _axis_of_twist(instant[:3], instant[3:], spec) - _axis_of_twist(own[:3], own[3:], spec)
    noise = measured.sigma(lambda w, v: _axis_of_twist(w, v, spec), noise_mm)
    cases = measured.cases
    linkage = steered.linkage
    spread = float(np.ptp(groups.wheel_travel[cases]))
    source = (
        "instant screw axis of the upright relative to the chassis at the reference: the derivative "
        f"along {groups.steer_what} of a quadratic fitted to the measured motion (rotation vector, and "
        f"the wheel centre's translation) in the {len(cases)} load cases of the reference's wheel travel "
        f"(within {spread:.3g} mm: {', '.join(labels[k] for k in cases)}), grouped by the motion, not by "
        "their labels, corrected by the steps' truncation on the identified joints' linkage (joints "
        f"{', '.join(map(repr, linkage.names))} taken as ideal, steered by its rack, joint "
        f"{linkage.rack_names[1]!r}): its instant axis with the wheel centre's height held less the same "
        "fit of its poses at those cases' rack travels and wheel heights (reference_truncation)"
    )
    sigma_source = (
        f"first order from the mark noise ({noise_mm:.3g} mm) of every mark of the upright and the chassis "
        "that the pose fits of those load cases used; the linkage's truncation correction "
        "(reference_truncation) taken as exact (it moves with the measured fit's rack travels and wheel "
        "heights, which both fits share)"
    )
    return (
        point,
        direction if direction[2] >= 0 else -direction,
        dict(zip(REFERENCE_KEYS, noise.tolist(), strict=True)),
        dict(zip(REFERENCE_KEYS, own_truncation.tolist(), strict=True)),
        source,
        sigma_source,
    )


def _linkage_fit(
    steered: _Steered, motion: _Motion, groups: _Groups, spec: SuspensionSpec
) -> tuple[_Twist, np.ndarray] | str:
    """The measured steering motion's fit (:class:`_Twist`, a quadratic in the rack travel over the
    steering cases with a pose) and the same fit's twist ``(w, v)`` (6,) of the linkage's own poses
    solved at those cases' rack travels and wheel-centre heights (:meth:`_Linkage.at_rack`); or why
    not (fewer than 3 distinct rack travels, more than 20 mark-noise sigmas apart, or no pose of
    the linkage there), in words."""
    ref = motion.poses.reference
    if groups.steering is None or groups.rack is None:
        return "not corrected by the measured motion: the identification measured no rack travel"
    steering = groups.steering
    cases = steering[motion.fitted[steering] & np.isfinite(groups.rack[steering])]
    rack = groups.rack[cases]
    gap = max(groups.floor_mm, 1e-9 * max(_span(rack), 1.0))
    distinct = 1 + int(np.count_nonzero(np.diff(np.sort(rack)) > gap)) if len(rack) else 0
    if ref not in cases or distinct < 3:
        return (
            f"not corrected by the measured motion: the steering cases with a pose have {distinct} "
            f"distinct rack travel{'s' if distinct != 1 else ''} (more than {gap:.3g} mm apart), the "
            "quadratic fit needs 3, the reference's among them: the linkage's axis, its joints taken as ideal"
        )
    r = int(np.flatnonzero(cases == ref)[0])
    measured = _Twist.fit(motion, cases, r, rack, spec)
    centre = spec.wheel_centre
    R, t = motion.R[cases], motion.t[cases]
    lift = (R @ centre + t)[:, 2] - centre[2]
    x = steered.linkage.at_rack(rack, lift, centre, np.concatenate([rotvecs_from_matrices(R), t], axis=1))
    if x is None:
        return (
            "not corrected by the measured motion: the linkage has no pose at the steering cases' rack "
            "travels and wheel heights (Gauss-Newton did not converge)"
        )
    moved = matrices_from_rotvecs(x[:, :3]) @ centre
    slope = measured.weights() @ np.concatenate([x[:, :3], x[:, 3:] + moved - centre], axis=1)
    w = slope[:3]
    return measured, np.concatenate([w, slope[3:] - np.cross(w, centre)])


def _screw_axis(
    motion: _Motion,
    steering: np.ndarray,
    groups: _Groups,
    labels: Sequence[str],
    spec: SuspensionSpec,
    noise_mm: float,
):
    """The instant screw axis of the upright relative to the chassis at the reference, from the
    steering load cases (the reference's group of wheel travel), its characteristics' 1-sigma
    through every mark the poses of those cases used (mark noise ``noise_mm``) and what the finite
    steps cost (:func:`_secant_cost`), combined in quadrature."""
    cases = steering[motion.fitted[steering]]
    if len(cases) < 2:
        raise MechanismError(
            "[suspension]: fewer than 2 steering load cases give the upright a pose: no steer axis"
        )
    r = int(np.flatnonzero(cases == motion.poses.reference)[0])
    parameter: str | np.ndarray = "rotation" if groups.rack is None else groups.rack[cases]
    twist = _Twist.fit(motion, cases, r, parameter, spec)
    ww = twist.w @ twist.w
    point, direction = np.cross(twist.w, twist.v) / ww, twist.w / np.sqrt(ww)
    noise = twist.sigma(lambda w, v: _axis_of_twist(w, v, spec), noise_mm)
    cost = _secant_cost(motion, cases, groups.steer_measure[cases], point, direction, spec)
    total = np.sqrt(noise**2 + cost**2)
    sigma = dict(zip(REFERENCE_KEYS, total.tolist(), strict=True))
    truncation = dict(zip(REFERENCE_KEYS, cost.tolist(), strict=True))
    spread = float(np.ptp(groups.wheel_travel[cases]))
    source = (
        f"instant screw axis of the upright relative to the chassis at the reference, the derivative "
        f"along {groups.steer_what} of a {'line' if len(cases) < 3 else 'quadratic'} fitted to the "
        f"motion (rotation vector, and the wheel centre's translation) in the {len(cases)} load cases "
        f"of the reference's wheel travel (within {spread:.3g} mm: {', '.join(labels[k] for k in cases)}), "
        "grouped by the motion, not by their labels"
    )
    sigma_source = (
        f"first order from the mark noise ({noise_mm:.3g} mm) of every mark of the upright and the chassis "
        "that the pose fits of those load cases used, and, in quadrature, what the finite steer steps "
        "cost (reference_truncation: the derivative's figures less those of the secant screw between "
        "the two extreme steering cases)"
    )
    u = direction if direction[2] >= 0 else -direction
    return point, u, sigma, truncation, source, sigma_source


def _secant_cost(
    motion: _Motion,
    cases: np.ndarray,
    measure: np.ndarray,
    point: np.ndarray,
    direction: np.ndarray,
    spec: SuspensionSpec,
) -> np.ndarray:
    """What the finite steer steps cost the axis (k,): the figures of the derivative estimate less
    those of the secant screw axis of the motion between the two extreme steering cases.

    Both are estimates of the axis at the reference whose error falls as the square of the steps;
    their difference measures how far the motion bends over the steps (zero for a screw about a
    fixed axis), and is counted as the derivative's truncation.
    """
    lo, hi = cases[np.argmin(measure)], cases[np.argmax(measure)]
    R = motion.R[hi] @ motion.R[lo].T  # the motion from the lo pose to the hi pose, chassis frame
    t = motion.t[hi] - R @ motion.t[lo]
    phi = rotvecs_from_matrices(R[None])[0]
    n = phi / np.linalg.norm(phi)
    secant_point = np.linalg.lstsq(np.eye(3) - R, t - n * (n @ t), rcond=None)[0]
    derivative = _stacked(axis_figures(point, direction, spec))
    secant = _stacked(axis_figures(secant_point, n, spec))
    return np.abs(derivative - secant)


@dataclass(frozen=True, eq=False)
class _Twist:
    """The twist ``(w, v)`` of the upright at the reference over some load cases, and its derivative
    with respect to the motions of those cases.

    The rotation vectors ``phi_l`` of the motions and the translations of the wheel centre ``W``,
    ``R_l W + t_l - W``, are each fitted by a polynomial in the motion's parameter ``s - s_ref`` (a
    quadratic, a line through two cases); the coefficients of ``s`` are ``w`` (rad per unit of s)
    and the wheel centre's velocity ``c`` (mm per unit of s), and ``v = c - w x W``: a point ``x`` of
    the upright moves at ``v + w x x`` there (``R = I, t = 0``). (The translation of a point near
    the steer axis, not of the CMM origin metres away: a turn about a fixed axis moves the origin
    along an arc whose secant is shorter than its tangent, which moved the axis of the demo's
    +-40 mm rack steps by 9 mm.) ``K`` (n, 6, 6) is
    ``d(w, v) / d theta'_l`` for each load case l of the fit, ``theta' = (Omega', T')`` the change of
    its motion in the vehicle frame: directly through ``(phi_l, t_l)`` (``d phi = J_l^-1(phi) Omega'``,
    the inverse left Jacobian of the log map), and through the abscissa when it is the motion's own
    (the wheel centre's height; the rotation about the motions' main rotation direction, which
    moves with every case). ``Y`` (n, 6) and ``s`` (n,) are the fitted points and their abscissae,
    the reference's zero.
    """

    w: np.ndarray
    v: np.ndarray
    K: np.ndarray
    motion: _Motion
    cases: np.ndarray
    reference: int
    Y: np.ndarray
    s: np.ndarray

    @classmethod
    def fit(
        cls, motion: _Motion, cases: np.ndarray, r: int, parameter: str | np.ndarray, spec: SuspensionSpec
    ) -> _Twist:
        """Over the load cases ``cases`` (n,), ``r`` the reference's position among them; ``parameter``
        the abscissa per case (n,), ``"wheel height"`` or ``"rotation"``."""
        R, t = motion.R[cases], motion.t[cases]
        phi = rotvecs_from_matrices(R)
        centre = spec.wheel_centre
        moved = R @ centre  # (n, 3)
        Y = np.concatenate([phi, t + moved - centre], axis=1)  # (n, 6): the wheel centre's translation
        n = len(cases)
        inverse_jacobians = _log_jacobians_inverse(phi)  # (n, 3, 3)
        direct = np.zeros((n, 6, 6))
        direct[:, :3, :3] = inverse_jacobians
        direct[:, 3:, :3] = -skew(moved)  # R -> exp([Omega']) R moves the centre by Omega' x R W
        direct[:, 3:, 3:] = np.eye(3)
        if isinstance(parameter, str) and parameter == "rotation":
            _, _, vt = np.linalg.svd(phi, full_matrices=False)
            main = vt[0]
            s = phi @ main
        elif isinstance(parameter, str):  # the wheel centre's height
            s = (R @ spec.wheel_centre + t)[:, 2]
        else:
            s = np.asarray(parameter, dtype=float)
        s = s - s[r]
        powers = np.arange(min(2, n - 1) + 1)
        V = s[:, None] ** powers  # (n, d+1)
        pinv = np.linalg.pinv(V)
        A = pinv @ Y  # (d+1, 6): the polynomials' coefficients
        K = pinv[1][:, None, None] * direct
        if not isinstance(parameter, str):
            return cls._at_origin(A[1], K, centre, motion, cases, r, Y, s)
        # d(w, v)/d s_l of a least-squares fit: (V^T V)^-1 (dV^T E - V^T dV A), row 1, dV = e_l g_l^T
        g = powers * s[:, None] ** np.maximum(powers - 1, 0)  # dV/ds (n, d+1)
        E = Y - V @ A
        D = ((pinv @ pinv.T) @ (g[:, :, None] * E[:, None, :] - V[:, :, None] * (g @ A)[:, None, :]))[:, 1]
        if parameter == "rotation":  # s_l = main . phi_l, main the top right singular vector of phi
            K[:, :, :3] += (D[:, :, None] * main) @ inverse_jacobians
            K[:, :, :3] += (D.T @ phi) @ _main_direction_derivatives(phi, main) @ inverse_jacobians
        else:  # s_l = e_z . (R_l W + t_l): d s / d Omega' = (R_l W) x e_z, d s / d T' = e_z
            ds = np.zeros((n, 6))
            ds[:, :3] = np.cross(R @ spec.wheel_centre, [0.0, 0.0, 1.0])
            ds[:, 5] = 1.0
            K += D[:, :, None] * ds[:, None, :]
        return cls._at_origin(A[1], K, centre, motion, cases, r, Y, s)

    @classmethod
    def _at_origin(
        cls,
        slope: np.ndarray,
        K: np.ndarray,
        centre: np.ndarray,
        motion: _Motion,
        cases: np.ndarray,
        r: int,
        Y: np.ndarray,
        s: np.ndarray,
    ) -> _Twist:
        """From the slope ``(w, c)`` (6,) of the fit (``c`` the wheel centre's velocity) and its
        derivative ``K`` (n, 6, 6): the twist ``(w, v = c - w x centre)`` and its derivative."""
        M = np.eye(6)
        M[3:, :3] = skew(centre)  # v = c + centre x w
        w = slope[:3]
        return cls(w, slope[3:] - np.cross(w, centre), M @ K, motion, cases, r, Y, s)

    def weights(self) -> np.ndarray:
        """The weights (n,) that give the fit's slope from its points: ``slope = weights @ Y``."""
        powers = np.arange(min(2, len(self.s) - 1) + 1)
        return np.linalg.pinv(self.s[:, None] ** powers)[1]

    def chords(self) -> np.ndarray | None:
        """The slopes ``(w, c)`` (2, 6) of the chords from the reference to its nearest cases below and
        above in the abscissa; None when the cases do not lie on both sides of it."""
        below, above = self.s < 0.0, self.s > 0.0
        if not (below.any() and above.any()):
            return None
        nearest = [
            np.flatnonzero(below)[np.argmax(self.s[below])],
            np.flatnonzero(above)[np.argmin(self.s[above])],
        ]
        rise, run = self.Y[nearest] - self.Y[self.reference], self.s[nearest] - self.s[self.reference]
        return rise / run[:, None]

    def sigma(self, figures: Callable[[np.ndarray, np.ndarray], np.ndarray], noise_mm: float) -> np.ndarray:
        """The first-order 1-sigma (k,) of ``figures(w, v)`` (k, ...) of the twist (complex-step safe)
        from the noise ``noise_mm`` on every mark the poses of the load cases used."""
        z = np.concatenate([self.w, self.v]) + 1j * _STEP * np.eye(6)
        gradient = figures(z[:, :3], z[:, 3:]).imag / _STEP  # (k, 6)
        by_motion = np.einsum("ki,nij->nkj", gradient, self.K)  # (n, k, 6)
        by_pose = np.einsum("nkj,npji->npki", by_motion, self.motion.pose_jacobians(self.cases))
        d_local, d_world = self.motion.poses.sensitivities(self.cases, self.reference)
        n, _, _, m, _ = d_local.shape
        S = np.einsum("npki,npij->pkj", by_pose, d_local.reshape(n, 2, 6, 3 * m))
        Y = np.einsum("npki,npij->npkj", by_pose, d_world.reshape(n, 2, 6, 3 * m))
        variance = np.einsum("pkj,pkj->k", S, S) + np.einsum("npkj,npkj->k", Y, Y)
        return noise_mm * np.sqrt(variance)


def _log_jacobians_inverse(phi: np.ndarray) -> np.ndarray:
    """The inverse left Jacobians (..., 3, 3) of the rotation vectors ``phi`` (..., 3): the log map's
    change under a left turn, ``log(exp([Omega]) exp([phi])) = phi + J_l^-1(phi) Omega + O(Omega^2)``,
    ``J_l^-1 = I - [phi]/2 + (1/theta^2 - (1 + cos theta) / (2 theta sin theta)) [phi]^2``."""
    theta = np.linalg.norm(phi, axis=-1)
    small = theta < 1e-4
    safe = np.where(small, 1.0, theta)
    c = np.where(
        small,
        1.0 / 12.0 + theta**2 / 720.0,
        1.0 / safe**2 - (1.0 + np.cos(safe)) / (2.0 * safe * np.sin(safe)),
    )
    P = skew(phi)
    return np.eye(3) - 0.5 * P + c[..., None, None] * (P @ P)


def _main_direction_derivatives(phi: np.ndarray, main: np.ndarray) -> np.ndarray:
    """``d main / d phi_l`` (n, 3, 3), ``main`` the top eigenvector of ``Phi^T Phi``, ``Phi`` (n, 3)
    the rotation vectors: ``B ((phi_l . main) I + phi_l main^T)``, ``B = sum_j v_j v_j^T / (l_1 - l_j)``
    over the other eigenvectors."""
    values, vectors = np.linalg.eigh(phi.T @ phi)  # ascending: the last is main's
    B = sum(np.outer(vectors[:, j], vectors[:, j]) / (values[2] - values[j]) for j in range(2))
    return B @ ((phi @ main)[:, None, None] * np.eye(3) + phi[:, :, None] * main[None, None, :])
