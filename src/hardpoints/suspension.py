"""Suspension characteristics of a wheel corner: steer axis, kingpin, caster, camber, toe, curves.

The ``[suspension]`` table of a mechanism file names the upright (the part that carries the
wheel) and where the wheel is in the reference load case::

    [suspension]
    side = "left"                          # "left" or "right" (default left)
    axle = "front"                         # optional label
    upright = "spindle"                    # required: the part that carries the wheel
    chassis = "chassis"                    # optional, default: the part named by most joints
    wheel_centre = [0.0, 750.0, 300.0]     # mm, a point of the upright, reference load case
    spin_axis = [0.0, 1.0, 0.0]            # the wheel's spin axis there (outboard)
    contact_patch = [0.0, 750.0, 0.0]      # or: tyre_radius = 300.0 (loaded: ground below the centre)
    steer_axis = ["lower_ball", "strut"]   # optional: two joints whose locations define it
    steer_input = "rack"                   # optional: the input of the load-case labels that steers

Frame: the characteristics are given in the vehicle frame of ISO 8855: X forward, Y left, Z up,
mm; the ground is the plane through the contact patch normal to Z. By default the frame of the
reference load case (the CMM frame, in which every joint is given, and the points of this table)
is that frame; when the CMM was set up otherwise, ``frame = {rotation = [[...], [...], [...]],
translation = [x, y, z]}`` gives ``x_vehicle = rotation @ x_cmm + translation`` (mm). Definitions
and signs: docs/suspension.md.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from typing import Any

import numpy as np

from ._stats import fdtrc
from .errors import MechanismError
from .geometry import rotvecs_from_matrices
from .kinematics import fit_poses, relative_motion
from .measurement import Measurement
from .mechanism import SuspensionSpec

__all__ = [
    "SuspensionSpec",
    "SuspensionCharacteristics",
    "Curve",
    "characteristics",
    "parse_load_case_label",
    "roll_centre",
    "twists",
    "REFERENCE_KEYS",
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

#: Significance level of the F test that chooses a curve's polynomial degree.
F_TEST_ALPHA = 0.05
#: Highest polynomial degree of a curve.
MAX_DEGREE = 3
#: Step (mm) of the central differences that carry the mark noise to an instant screw axis.
_MARK_STEP_MM = 1e-3
#: Step (mm) of the central differences through the steer-axis joints' locations.
_POINT_STEP_MM = 1e-3

_TOKEN = re.compile(r"([A-Za-z][A-Za-z_]*?)([-+]?(?:[0-9]+(?:\.[0-9]*)?|\.[0-9]+)(?:[eE][-+]?[0-9]+)?)")


def default_chassis(spec: SuspensionSpec, mechanism) -> str:
    """The part the upright moves relative to: ``spec.chassis``, else the part other than the upright
    named by most joints (the first named on a tie)."""
    if spec.chassis is not None:
        return spec.chassis
    counts: dict[str, int] = {}
    for joint in mechanism.joints:
        for part in joint.parts:
            if part != spec.upright:
                counts[part] = counts.get(part, 0) + 1
    return max(counts, key=lambda p: counts[p])  # dicts keep the order of first appearance


def parse_load_case_label(label: str) -> dict[str, float] | None:
    """The inputs of a load-case label such as ``fz4000_rack-40``: ``{"fz": 4000.0, "rack": -40.0}``.

    Tokens joined by ``_``, each an input name followed by a number; None if the label is not of
    that form (or names an input twice).
    """
    out: dict[str, float] = {}
    for token in label.split("_"):
        match = _TOKEN.fullmatch(token)
        if match is None or match.group(1) in out:
            return None
        out[match.group(1)] = float(match.group(2))
    return out or None


# ================================================================================ results
@dataclass(eq=False)
class Curve:
    """A characteristic curve's polynomial fit and its slope at the reference.

    Attributes
    ----------
    name : str
        ``bump_steer_deg_per_m``, ``camber_gain_deg_per_m`` or ``steer_ratio_deg_per_mm``.
    slope : float
        Slope at the reference (units in the name).
    sigma : float
        Standard error of the slope from the fit's residual (NaN with no residual degree of freedom).
    degree : int
        Polynomial degree: the lowest whose next term is not significant by an F test (5%).
    load_cases : tuple of str
        The load cases of the fit.
    x, y : ndarray, shape (n,)
        The abscissa (travel mm, or steer input) and the ordinate (deg), relative to the reference.
    coefficients : ndarray, shape (degree + 1,)
        Of ``x^0 ... x^degree``, in the units of ``y`` per mm^k.
    """

    name: str
    slope: float
    sigma: float
    degree: int
    load_cases: tuple[str, ...]
    x: np.ndarray
    y: np.ndarray
    coefficients: np.ndarray

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready numbers (NaN as NaN: the writer makes it null)."""
        return {
            "slope": float(self.slope),
            "sigma": float(self.sigma),
            "degree": int(self.degree),
            "n_points": len(self.load_cases),
            "load_cases": list(self.load_cases),
            "coefficients": self.coefficients.tolist(),
        }


@dataclass(eq=False)
class SuspensionCharacteristics:
    """A wheel corner's characteristics in the reference load case, per load case, and its curves.

    Attributes
    ----------
    spec : SuspensionSpec
    chassis : str
        The part the upright is seen from.
    steer_axis_point : ndarray, shape (3,), mm
        A point of the steer axis (its closest point to the wheel centre), reference load case.
    steer_axis_direction : ndarray, shape (3,)
        Unit, pointing up.
    steer_axis_source : str
        What the steer axis was taken from.
    reference : dict of str to float
        :data:`REFERENCE_KEYS`, degrees and mm.
    sigma : dict of str to float
        Their first-order 1-sigma (NaN where not computable).
    sigma_source : str
        What the sigma was propagated from.
    load_cases : tuple of str, length L
    camber_deg, toe_deg, steer_angle_deg : ndarray, shape (L,), deg
        ISO 8855 camber (positive: top outboard), toe (positive: toe-in), steer angle (positive:
        to the left, relative to the reference); NaN where a part has no pose.
    wheel_centre_mm : ndarray, shape (L, 3), mm
        Where the chassis sees the wheel centre.
    curves : dict of str to Curve or None
    frame : str
        The frame every point and angle is given in (the vehicle frame; with a ``frame`` entry, how
        it was reached from the CMM frame).
    roll_centre : dict or None
        ``height_mm``, ``sigma_mm``, ``instant_centre_mm`` (3,), ``source``: from this corner alone,
        assuming left-right symmetry (:func:`roll_centre`); None without load cases of equal steer
        input (their labels must give the inputs).
    """

    spec: SuspensionSpec
    chassis: str
    steer_axis_point: np.ndarray
    steer_axis_direction: np.ndarray
    steer_axis_source: str
    reference: dict[str, float]
    sigma: dict[str, float]
    sigma_source: str
    load_cases: tuple[str, ...]
    camber_deg: np.ndarray
    toe_deg: np.ndarray
    steer_angle_deg: np.ndarray
    wheel_centre_mm: np.ndarray
    curves: dict[str, Curve | None]
    roll_centre: dict[str, Any] | None = None
    frame: str = "ISO 8855 (X forward, Y left, Z up): the frame of the reference load case"

    def to_dict(self) -> dict[str, Any]:
        """The JSON form (``Result.suspension``): numbers, lists, units in the key names."""
        spec = self.spec
        return {
            "side": spec.side,
            "axle": spec.axle,
            "upright": spec.upright,
            "chassis": self.chassis,
            "frame": self.frame,
            "wheel_centre_mm": spec.wheel_centre.tolist(),
            "spin_axis": spec.spin_axis.tolist(),
            "contact_patch_mm": spec.ground_point.tolist(),
            "steer_axis_source": self.steer_axis_source,
            "steer_axis_point_mm": self.steer_axis_point.tolist(),
            "steer_axis_direction": self.steer_axis_direction.tolist(),
            "reference": {k: float(v) for k, v in self.reference.items()},
            "reference_sigma": {k: float(v) for k, v in self.sigma.items()},
            "sigma_source": self.sigma_source,
            "camber_deg": self.camber_deg.tolist(),
            "toe_deg": self.toe_deg.tolist(),
            "steer_angle_deg": self.steer_angle_deg.tolist(),
            "wheel_centre_per_load_case_mm": self.wheel_centre_mm.tolist(),
            "curves": {k: None if c is None else c.to_dict() for k, c in self.curves.items()},
            "roll_centre": self.roll_centre,
        }


# ================================================================================ geometry
def axis_figures(point: np.ndarray, direction: np.ndarray, spec: SuspensionSpec) -> dict[str, np.ndarray]:
    """The reference characteristics of steer axes, vectorised.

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
        trail, kingpin offset at the wheel centre and spindle length (mm).
    """
    p = np.asarray(point, dtype=float)
    u = np.asarray(direction, dtype=float)
    u = u / np.linalg.norm(u, axis=-1, keepdims=True)
    u = np.where(u[..., 2:3] < 0, -u, u)  # pointing up
    out = spec.outboard
    lateral = u @ out  # outboard component: negative when the top leans inboard
    wheel, contact = spec.wheel_centre, spec.ground_point

    def at_height(z: float) -> np.ndarray:
        return p + u * ((z - p[..., 2]) / u[..., 2])[..., None]

    ground = at_height(contact[2])  # where the steer axis meets the ground
    centre = at_height(wheel[2])  # the steer axis at the wheel centre's height
    return {
        "kingpin_inclination_deg": np.degrees(np.arctan2(-lateral, u[..., 2])),
        "caster_deg": np.degrees(np.arctan2(-u[..., 0], u[..., 2])),
        "scrub_radius_mm": (contact - ground) @ out,
        "mechanical_trail_mm": ground[..., 0] - contact[0],
        "kingpin_offset_mm": (wheel - centre) @ out,
        "spindle_length_mm": np.linalg.norm(np.cross(wheel - p, u), axis=-1),
    }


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


def twists(R: np.ndarray, t: np.ndarray, s: np.ndarray, reference: int) -> tuple[np.ndarray, np.ndarray]:
    """The twist ``(w, v)`` at the reference of one-parameter motions, vectorised over a batch.

    The rotation vector ``w(s)`` of ``R`` and the translation ``t(s)`` are each fitted by a
    polynomial in ``s - s_ref`` (a quadratic, a line through two cases); their derivatives at the
    reference are ``w`` (rad per unit of s) and ``v`` (mm per unit of s): a point ``x`` of the
    moving body moves at ``v + w x x`` there (``R = I, t = 0``).

    Parameters
    ----------
    R : array_like, shape (..., n, 3, 3)
    t : array_like, shape (..., n, 3), mm
    s : array_like, shape (n,) or (..., n)
    reference : int

    Returns
    -------
    w, v : ndarray, shape (..., 3)
    """
    s = np.asarray(s, dtype=float)
    s = s - s[..., reference : reference + 1]
    degree = min(2, s.shape[-1] - 1)
    V = s[..., :, None] ** np.arange(degree + 1)  # (..., n, d+1)
    slope_row = np.linalg.pinv(V)[..., 1, :]  # the derivative at s = 0 is the coefficient of s
    w = np.einsum("...n,...ni->...i", slope_row, rotvecs_from_matrices(R))
    v = np.einsum("...n,...ni->...i", slope_row, np.asarray(t, dtype=float))
    return w, v


def screw_axes(
    R: np.ndarray, t: np.ndarray, s: np.ndarray, reference: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Instant screw axes at the reference of one-parameter motions, vectorised over a batch.

    The rotation vector ``w(s)`` of ``R`` and the translation ``t(s)`` are each fitted by a
    polynomial in ``s - s_ref`` (a quadratic, a line through two cases); their derivatives at the
    reference, ``w'`` and ``v = t'``, are the twist of the motion there (``R = I, t = 0``).

    Parameters
    ----------
    R : array_like, shape (..., n, 3, 3)
        The motions, the reference one the identity.
    t : array_like, shape (..., n, 3), mm
    s : array_like, shape (n,) or (..., n)
        The motion's parameter in each case (rack travel mm, or a rotation angle).
    reference : int
        Index of the reference case.

    Returns
    -------
    point : ndarray, shape (..., 3), mm
        The axis' point closest to the origin, ``w' x v / |w'|^2``.
    direction : ndarray, shape (..., 3)
        Unit ``w' / |w'|``.
    pitch : ndarray, shape (...), mm/rad
        ``w' . v / |w'|^2``.
    """
    w, v = twists(R, t, s, reference)
    ww = np.einsum("...i,...i->...", w, w)
    point = np.cross(w, v) / ww[..., None]
    return point, w / np.sqrt(ww)[..., None], np.einsum("...i,...i->...", w, v) / ww


def fit_curve(name: str, x: np.ndarray, y: np.ndarray, labels: tuple[str, ...], scale: float) -> Curve | None:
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
    return Curve(name, float(coeffs[1]) * scale, sigma, degree, labels, x, y, coeffs)


# ================================================================================ the whole
def characteristics(result, measurement: Measurement, spec: SuspensionSpec, *, chassis: str | None = None):
    """The suspension characteristics of a wheel corner from an identification and its marks.

    Parameters
    ----------
    result : Result
        The identification (its joints' locations and ``covariance_mm2`` for a steer axis
        through two joints, its ``noise_mm`` for an instant screw axis).
    measurement : Measurement
        The marks it was identified from (the reference load case the result's).
    spec : SuspensionSpec
    chassis : str, optional
        The part the upright is seen from; default ``spec.chassis``, else the part other than
        the upright named by most of the result's joints.

    Returns
    -------
    SuspensionCharacteristics

    Notes
    -----
    Poses of the upright and the chassis are fitted to every finite mark (an outlier the
    identification left out is used here). The 1-sigma of the reference characteristics is
    propagated to first order (central differences): through the two steer-axis joints'
    locations, taken as independent, or through every mark of the upright and the chassis in the
    steering load cases (mark noise ``result.noise_mm``) for an instant screw axis.
    """
    if measurement.reference != result.reference_load_case:
        measurement = measurement.with_reference(result.reference_load_case)
    frame = "ISO 8855 (X forward, Y left, Z up): the frame of the reference load case"
    transform: tuple[np.ndarray, np.ndarray] = (np.eye(3), np.zeros(3))
    if spec.R_vehicle_cmm is not None:  # every point into the vehicle frame first
        assert spec.t_vehicle_cmm is not None  # SuspensionSpec sets both or neither
        transform = (spec.R_vehicle_cmm, spec.t_vehicle_cmm)
        R_vc, t_vc = transform
        measurement = Measurement(
            measurement.points @ R_vc.T + t_vc,
            measurement.load_cases,
            measurement.parts,
            measurement.marks,
            measurement.reference,
            measurement.source,
        )
        spec = spec.in_vehicle_frame()
        frame = (
            "ISO 8855 (X forward, Y left, Z up): the vehicle frame, x_vehicle = R x_cmm + t by the "
            f"[suspension] frame entry, R = {np.round(R_vc, 9).tolist()}, t = {np.round(t_vc, 9).tolist()} mm"
        )
    if chassis is None:
        chassis = spec.chassis
    if chassis is None:

        class _Joints:  # the result's joints in the shape default_chassis reads
            joints = result.joints

        chassis = default_chassis(spec, _Joints)
    for part in (spec.upright, chassis):
        if part not in measurement.parts:
            raise MechanismError(
                f"[suspension]: part {part!r} is not in {measurement.source or 'the measurement'}"
            )
    columns = [measurement.part_index(chassis), measurement.part_index(spec.upright)]
    points = measurement.points[:, columns]  # (L, 2, M, 3)
    ref = measurement.reference_index
    labels = measurement.load_cases
    R, t, fitted = _chassis_upright(points, ref)
    camber, toe, heading = wheel_angles(R, spec)
    wheel = np.einsum("lij,j->li", R, spec.wheel_centre) + t
    steer = heading - heading[ref]
    parsed_labels = [parse_load_case_label(label) for label in labels]
    inputs = [i for i in parsed_labels if i is not None]
    parsed = len(inputs) == len(parsed_labels) and len({tuple(sorted(i)) for i in inputs}) == 1
    grouped = parsed and spec.steer_input in inputs[0]
    steering = bump = None
    if grouped:
        others = [tuple(sorted((k, v) for k, v in i.items() if k != spec.steer_input)) for i in inputs]
        racks = np.array([i[spec.steer_input] for i in inputs])
        steering = np.flatnonzero([o == others[ref] for o in others])
        bump = np.flatnonzero(racks == racks[ref])
    elif parsed:  # the labels give the inputs, and none steers: every load case is at the same steer
        bump = np.arange(len(labels))
    # ------------------------------------------------------------- the steer axis
    if spec.steer_axis is not None:
        point, direction, sigma, source, sigma_source = _joint_axis(result, spec, transform)
    elif parsed and not grouped:  # no load case steers: no instant steer axis
        point, direction = np.full(3, np.nan), np.full(3, np.nan)
        sigma = {key: float("nan") for key in REFERENCE_KEYS}
        source = (
            f"none: no load case differs in {spec.steer_input} travel (name the steer axis's joints, "
            "steer_axis = [...], or measure load cases that steer)"
        )
        sigma_source = "not computed: no steer axis"
    else:
        point, direction, sigma, source, sigma_source = _screw_axis(
            points, ref, fitted, steering, racks if grouped else None, labels, spec, result.noise_mm
        )
    figures = axis_figures(point, direction, spec)
    rolling = _roll_centre(points, ref, fitted, bump, spec, result.noise_mm)
    # point of the axis closest to the wheel centre, for the reader
    closest = point + direction * ((spec.wheel_centre - point) @ direction)
    curves: dict[str, Curve | None] = {
        "bump_steer_deg_per_m": None,
        "camber_gain_deg_per_m": None,
        "steer_ratio_deg_per_mm": None,
    }
    travel = wheel[:, 2] - wheel[ref, 2]
    if bump is not None and len(bump) >= 2:
        sub = tuple(labels[k] for k in bump)
        curves["bump_steer_deg_per_m"] = fit_curve(
            "bump_steer_deg_per_m", travel[bump], toe[bump] - toe[ref], sub, 1000.0
        )
        curves["camber_gain_deg_per_m"] = fit_curve(
            "camber_gain_deg_per_m", travel[bump], camber[bump] - camber[ref], sub, 1000.0
        )
    if steering is not None and len(steering) >= 2:
        curves["steer_ratio_deg_per_mm"] = fit_curve(
            "steer_ratio_deg_per_mm",
            racks[steering] - racks[ref],
            steer[steering],
            tuple(labels[k] for k in steering),
            1.0,
        )
    return SuspensionCharacteristics(
        spec=spec,
        chassis=chassis,
        steer_axis_point=closest,
        steer_axis_direction=direction,
        steer_axis_source=source,
        reference={k: float(v) for k, v in figures.items()},
        sigma=sigma,
        sigma_source=sigma_source,
        load_cases=tuple(labels),
        camber_deg=camber,
        toe_deg=toe,
        steer_angle_deg=steer,
        wheel_centre_mm=wheel,
        curves=curves,
        roll_centre=rolling,
        frame=frame,
    )


def _chassis_upright(points: np.ndarray, ref: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The upright's motion seen from the chassis, from marks (..., L, 2, M, 3): R (..., L, 3, 3),
    t (..., L, 3), and where both parts have a pose (..., L); NaN where not."""
    fit = fit_poses(points[..., ref : ref + 1, :, :, :], points)
    Rw, tw = fit.R_world_part.copy(), fit.t_world_part.copy()
    Rw[..., ref, :, :, :] = np.eye(3)
    tw[..., ref, :, :] = 0.0
    R, t = relative_motion(Rw[..., 0, :, :], tw[..., 0, :], Rw[..., 1, :, :], tw[..., 1, :])
    fitted = np.asarray(fit.fitted.all(axis=-1))  # (..., L): an array (numpy's stubs allow a scalar)
    return R, t, fitted


def _joint_axis(result, spec: SuspensionSpec, transform: tuple[np.ndarray, np.ndarray]):
    """The steer axis through two joints' locations, and its characteristics' 1-sigma (the joints
    taken as independent; central differences through the six coordinates); the locations are
    brought into the vehicle frame by ``transform`` = (R, t)."""
    assert spec.steer_axis is not None  # called for a [suspension] table with a steer_axis entry
    joints = [result.joint(name) for name in spec.steer_axis]
    for joint in joints:
        if joint.location is None or not np.isfinite(joint.location).all():
            raise MechanismError(f"[suspension]: steer_axis: joint {joint.name!r} has no location")
    R_vc, t_vc = transform
    a, b = (R_vc @ np.asarray(j.location, dtype=float) + t_vc for j in joints)
    h = _POINT_STEP_MM
    steps = np.concatenate([np.zeros((1, 6)), h * np.eye(6), -h * np.eye(6)])  # (13, 6)
    pa, pb = a + steps[:, :3], b + steps[:, 3:]
    figures = axis_figures(pa, pb - pa, spec)
    covs = [None if j.covariance_mm2 is None else R_vc @ j.covariance_mm2 @ R_vc.T for j in joints]
    sigma = {}
    if all(c is not None and np.isfinite(c).all() for c in covs):
        C = np.zeros((6, 6))
        C[:3, :3], C[3:, 3:] = covs
        for key, values in figures.items():
            g = (values[1:7] - values[7:13]) / (2 * h)
            sigma[key] = float(np.sqrt(max(g @ C @ g, 0.0)))
        sigma_source = (
            f"first order from the locations' covariances of joints {spec.steer_axis[0]!r} and "
            f"{spec.steer_axis[1]!r}, taken as independent (their model error, systematic_mm, not included)"
        )
    else:
        sigma = {key: float("nan") for key in figures}
        sigma_source = "not computed: a steer-axis joint has no first-order covariance"
    u = (b - a) / np.linalg.norm(b - a)
    u = -u if u[2] < 0 else u
    source = f"the line through the locations of joints {spec.steer_axis[0]!r} and {spec.steer_axis[1]!r}"
    return a, u, sigma, source, sigma_source


def _perturbed_motions(sub: np.ndarray, r: int) -> tuple[np.ndarray, np.ndarray, int]:
    """The upright's motion seen from the chassis, for the marks ``sub`` (n, 2, M, 3) as measured
    (batch element 0) and with each of their k finite coordinates moved by +h (elements 1..k) and
    by -h (elements k+1..2k), h = :data:`_MARK_STEP_MM`: R (1 + 2k, n, 3, 3), t (1 + 2k, n, 3), k."""
    where = np.flatnonzero(np.isfinite(sub).reshape(-1))
    h = _MARK_STEP_MM
    batch = np.repeat(sub[None], 1 + 2 * len(where), axis=0).reshape(1 + 2 * len(where), -1)
    k = np.arange(len(where))
    batch[1 + k, where] += h
    batch[1 + len(where) + k, where] -= h
    R, t, _ = _chassis_upright(batch.reshape(-1, *sub.shape), r)
    return R, t, len(where)


def roll_centre(w: np.ndarray, v: np.ndarray, spec: SuspensionSpec) -> dict[str, np.ndarray]:
    """Roll-centre height from the wheel's motion in bump, one corner and left-right symmetry.

    In the front view (the wheel's transverse plane, ``x`` of the contact patch) the upright turns
    about its instant centre: the point of that plane whose velocity ``v + w x p`` has no Y and no
    Z component. The line from the contact patch through it meets the vehicle's centre plane,
    ``y = 0`` of the frame, at the roll centre (the other corner's line meets it there too, by
    symmetry). Vectorised.

    Parameters
    ----------
    w, v : array_like, shape (..., 3)
        The twist of the upright relative to the chassis in bump (:func:`twists`).
    spec : SuspensionSpec

    Returns
    -------
    dict of str to ndarray
        ``height_mm`` (...) above the ground, ``instant_centre_mm`` (..., 3).
    """
    w, v = np.asarray(w, dtype=float), np.asarray(v, dtype=float)
    contact = spec.ground_point
    x = np.full(w.shape[:-1], contact[0])
    y = (w[..., 1] * x - v[..., 2]) / w[..., 0]  # v_z + w_x y - w_y x = 0
    z = (v[..., 1] + w[..., 2] * x) / w[..., 0]  # v_y + w_z x - w_x z = 0
    height = (z - contact[2]) * (0.0 - contact[1]) / (y - contact[1])
    return {"height_mm": height, "instant_centre_mm": np.stack([x, y, z], axis=-1)}


def _roll_centre(points, ref, fitted, bump, spec, noise_mm) -> dict[str, Any] | None:
    """The roll centre (one corner, symmetric) from the bump load cases and its 1-sigma through every
    mark of the upright and the chassis in them (central differences, mark noise ``noise_mm``)."""
    if bump is None:
        return None
    cases = bump[fitted[bump]]
    if len(cases) < 2:
        return None
    r = int(np.flatnonzero(cases == ref)[0])
    R, t, n = _perturbed_motions(points[cases], r)
    wheel_z = np.einsum("...ij,j->...i", R, spec.wheel_centre)[..., 2] + t[..., 2]
    figures = roll_centre(*twists(R, t, wheel_z, r), spec)
    height = figures["height_mm"]
    g = (height[1 : 1 + n] - height[1 + n :]) / (2 * _MARK_STEP_MM)
    return {
        "height_mm": float(height[0]),
        "sigma_mm": float(noise_mm * np.sqrt(g @ g)),
        "instant_centre_mm": figures["instant_centre_mm"][0].tolist(),
        "source": (
            "one corner, left-right symmetry assumed (the centre plane is y = 0 of the frame): the "
            f"front-view instant centre of the upright from its motion in the {len(cases)} load cases of "
            "equal steer input; the line from the contact patch through it meets the centre plane at the "
            "roll centre"
        ),
    }


def _screw_axis(points, ref, fitted, steering, racks, labels, spec, noise_mm):
    """The instant screw axis of the upright relative to the chassis at the reference, from the
    steering load cases (else all), and its characteristics' 1-sigma through every mark of both
    parts in those cases (central differences, mark noise ``noise_mm``)."""
    if steering is not None and len(steering) >= 2:
        cases = steering[fitted[steering]]
        s = racks[cases]
        source = (
            f"instant screw axis of the upright relative to the chassis in the {len(cases)} load cases that "
            f"differ only in {spec.steer_input} travel ({', '.join(labels[k] for k in cases)})"
        )
        parameter = None
    else:
        cases = np.flatnonzero(fitted)
        source = (
            f"instant screw axis of the upright relative to the chassis over all {len(cases)} load cases "
            f"(their labels do not give the {spec.steer_input} travel: the load cases cannot be grouped)"
        )
        parameter = "rotation"
    if len(cases) < 2:
        raise MechanismError("[suspension]: fewer than 2 load cases give the upright a pose: no steer axis")
    r = int(np.flatnonzero(cases == ref)[0])
    R, t, n = _perturbed_motions(points[cases], r)
    h = _MARK_STEP_MM
    where = np.arange(n)
    if parameter is None:
        s_all = s
    else:  # the signed rotation angle about the motion's main rotation direction
        w = rotvecs_from_matrices(R)
        main = np.linalg.svd(w[0], full_matrices=False)[2][0]
        s_all = w @ main  # (batch, n)
    point, direction, _ = screw_axes(R, t, s_all, r)
    figures = axis_figures(point, direction, spec)
    sigma = {}
    for key, values in figures.items():
        g = (values[1 : 1 + len(where)] - values[1 + len(where) :]) / (2 * h)
        sigma[key] = float(noise_mm * np.sqrt(g @ g))
    sigma_source = (
        f"first order from the mark noise ({noise_mm:.3g} mm) of every mark of the upright and the chassis "
        "in those load cases"
    )
    u = direction[0] if direction[0, 2] >= 0 else -direction[0]
    return point[0], u, sigma, source, sigma_source
