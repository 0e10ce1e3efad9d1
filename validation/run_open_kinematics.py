"""Load hardpoints' open-kinematics exports through open-kinematics' own reader and compare.

open-kinematics (github.com/nickmccleery/open-kinematics) needs Python >= 3.12 and numpy, scipy,
pydantic, pyyaml; hardpoints runs on an older Python, so the reader runs in a Python of its own::

    python validation/run_open_kinematics.py --checkout /path/to/open-kinematics --python /path/to/python3.13

For each of two simulated corners (the built-in ``mcpherson``, the paper's pseudo-McPherson with
two lower links, and the built-in ``double-wishbone`` with a ``[suspension]`` table added, both
with the vehicle data of the export's placeholders), this identifies the joints from the simulated
marks (0.02 mm noise), exports the corner with ``hardpoints export --format open-kinematics`` (a
vehicle file with the brake and drive shares alone, :data:`SHARES`, which the export writes as its
``config``'s ``front_brake_bias`` and ``driven_axle``; every other value a placeholder), then, in
the other Python, loads the file with ``kinematics.cli.io.loaders.load_geometry``, solves it at the
reference (wheel travel and rack travel 0, a +-1 mm wheel-travel step either side) with
``kinematics.core.sweep.solve_sweep`` and prints what ``compute_sweep_metrics`` gives there, beside
hardpoints' identified values; the roll centre is an axle's figure in open-kinematics, so the same
corner is also loaded as an axle (its right side the mirror image, as hardpoints assumes) and
solved in heave.

Every characteristic both compute, one row each (docs/suspension.md, "Compared with
open-kinematics", gives each tool's definition):

- ``hardpoints (1 sigma)``: the identified figure and its stated sigma;
- ``linkage``: hardpoints' definition applied to the exact instant motion of the identified joints
  taken as ideal (the null space of their constraints, ``suspension._Linkage``): no bump steps, no
  noise;
- ``ok, ours``: hardpoints' definition applied to open-kinematics' solution of the exported corner
  (its twist of the upright per mm of the wheel centre's lift, fitted to the velocities of the
  upright's points in its solution tangent), or its own figure converted to hardpoints' definition
  (a sign, per mm to per m) where the two definitions are the same figure;
- ``ok, own``: open-kinematics' own figure, its definition and units;
- ``diff``: ``ok, ours`` less hardpoints'; ``export``: ``ok, ours`` less ``linkage``, what the export's
  approximation costs (a two-link lower arm exported as one ball joint on the steer axis, the top
  mount moved onto it); ``ratio``: ``|diff| / (hypot(sigma, linkage sigma) + |export|)``, above 1
  where the difference is not explained by the three.

Then, per corner: the rack travel that hardpoints' steer ratio rests on, its noise-free steer ratio
over +-40 and +-1 mm of rack (a secant and nearly the tangent), and how far open-kinematics'
instant centres are from those of its own solved motion less that motion's turn about its steer
axis (:func:`steer_free_centres`: they are the arms' alone, the tie rod ignored).
``tests/validation/test_open_kinematics.py`` compares docs/suspension.md's block with this output:
hardpoints' columns always, the whole block when ``HARDPOINTS_OK_CHECKOUT`` and
``HARDPOINTS_OK_PYTHON`` give the checkout and the Python.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import os
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

import hardpoints as hp
from hardpoints import sim
from hardpoints.geometry import tangent_bases
from hardpoints.io import export_text
from hardpoints.io.export import VehicleData
from hardpoints.io.model import read_model
from hardpoints.result import Result
from hardpoints.suspension import _Linkage, _rack_travel, _strut, bump_figures, roll_centre
from hardpoints.suspension_spec import SuspensionSpec

#: The double-wishbone model has no [suspension] table: this one (its wheel centre outboard of
#: its upright, ground 300 mm below).
DOUBLE_WISHBONE_WHEEL = SuspensionSpec(
    upright="upright",
    wheel_centre=np.array([0.0, 780.0, 300.0]),
    spin_axis=np.array([0.0, 1.0, 0.0]),
    contact_patch=np.array([0.0, 780.0, 0.0]),
    side="left",
    axle="front",
    chassis="chassis",
)

#: The vehicle data of both corners: those of the export's placeholders (a 2600 mm wheelbase, the
#: centre of gravity 550 mm up), a 70% front brake share, outboard brakes, front-wheel drive.
VEHICLE = {"wheelbase": 2600.0, "cg_height": 550.0, "brake_front_fraction": 0.7, "drive_front_fraction": 1.0}
#: The vehicle file of the export: the brake and drive shares of :data:`VEHICLE` (its config's
#: front_brake_bias and driven_axle), every other value a placeholder.
SHARES = VehicleData(
    {
        "vehicle.brake_front_fraction": VEHICLE["brake_front_fraction"],
        "vehicle.drive_front_fraction": VEHICLE["drive_front_fraction"],
    }
)

#: open-kinematics' points fixed in the upright (its solution tangent's velocities give the twist).
_UPRIGHT_POINTS = (
    "lower_wishbone_outboard",
    "upper_wishbone_outboard",
    "strut_bottom",
    "trackrod_outboard",
    "axle_inboard",
    "axle_outboard",
)

#: Run in open-kinematics' Python: load the corner (and as an axle), solve at the reference, print
#: its metrics, its axle's roll centre, and its twist of the upright per mm of wheel travel as JSON.
_READER = r"""
import json, sys
from pathlib import Path
import numpy as np
import yaml
from kinematics.cli.io.loaders import load_geometry
from kinematics.core.enums import PointID
from kinematics.core.input import build_sweep
from kinematics.core.sweep import solve_sweep, compute_sweep_metrics, compute_sweep_tangents

path, upright_points = Path(sys.argv[1]), sys.argv[2].split(",")
corner = yaml.safe_load(path.read_text())
suspension = load_geometry(path)
bump = {"point": "wheel_center", "direction": {"axis": "z"}, "mode": "relative", "start": -1.0, "stop": 1.0}
rack = {"point": "trackrod_inboard", "direction": {"axis": "y"}, "mode": "relative", "start": 0.0,
        "stop": 0.0}
config = build_sweep({"version": 1, "steps": 3, "targets": [bump, rack]}, suspension)
states, _ = solve_sweep(suspension, config)
row = dict(compute_sweep_metrics(suspension, config, states).rows[1])
state = states[1]
tangent = next(t for t in compute_sweep_tangents(suspension, config, states).per_step[1]
               if t.target.point_id is PointID.WHEEL_CENTER)
rows, rhs = [], []
for name in upright_points:
    key = PointID[name.upper()]
    if key not in state.positions:
        continue
    p, u = np.asarray(state.positions[key].data, float), tangent.velocity(key)
    skew = np.array([[0.0, -p[2], p[1]], [p[2], 0.0, -p[0]], [-p[1], p[0], 0.0]])
    rows.append(np.hstack([-skew, np.eye(3)]))  # u = v + w x p = v - [p] w
    rhs.append(u)
twist, residual = np.linalg.lstsq(np.vstack(rows), np.concatenate(rhs), rcond=None)[:2]
points = {k: np.asarray(state.positions[PointID[k.upper()]].data, float).tolist()
          for k in ("strut_top", "strut_bottom", "lower_wishbone_outboard", "upper_wishbone_outboard")
          if PointID[k.upper()] in state.positions}
cfg = corner["config"]
axle_config = {"axle_position": cfg["axle_position"], "steering": cfg["steering"], "wheel": cfg["wheel"],
               "anti_roll": {"type": "none"}, "heave_link": {"type": "none"}}
axle_config.update({k: corner[k] for k in ("actuation", "spring") if k in corner})
axle = {k: corner[k] for k in ("type", "name", "version", "units")}
vehicle = {k: cfg[k] for k in ("cg_position", "wheelbase", "front_brake_bias", "driven_axle")}
axle.update(scope="axle", axle_config=axle_config, vehicle_config=vehicle,
            hardpoints={"left": corner["hardpoints"]})
axle_path = path.with_suffix(".axle.yaml")
axle_path.write_text(yaml.safe_dump(axle))
axle_suspension = load_geometry(axle_path)
heave = [dict(bump, side="left"), dict(bump, side="right"), dict(rack, side="left")]
axle_sweep = build_sweep({"version": 1, "steps": 3, "targets": heave}, axle_suspension)
axle_states, _ = solve_sweep(axle_suspension, axle_sweep)
axle_row = compute_sweep_metrics(axle_suspension, axle_sweep, axle_states).rows[1].axle
print(json.dumps({"row": row, "roll_center_z": axle_row["roll_center_z"], "twist": twist.tolist(),
                  "twist_residual": float(np.sqrt(residual.sum() / len(rhs) / 3)) if len(residual) else 0.0,
                  "points": points}))
"""

#: Degrees per radian, per metre of wheel travel from per mm.
_DEG_PER_M = 1000.0 * 180.0 / math.pi


def corners() -> dict[str, tuple[Result, SuspensionSpec]]:
    """name -> an identified result with [suspension] characteristics, and its [suspension] table
    (with the vehicle data)."""
    out = {}
    for model, wheel in (("mcpherson", None), ("double-wishbone", DOUBLE_WISHBONE_WHEEL)):
        simulation = sim.simulate(
            read_model(model), fz=[1000.0, 4000.0, 7000.0], rack=[-40.0, 0.0, 40.0], noise_mm=0.02, seed=3
        )
        mechanism = simulation.mechanism
        spec = wheel if wheel is not None else mechanism.suspension
        assert spec is not None  # the built-in mcpherson has its [suspension] table
        spec = dataclasses.replace(
            spec,
            wheelbase=VEHICLE["wheelbase"],
            cg_height=VEHICLE["cg_height"],
            brake_front_fraction=VEHICLE["brake_front_fraction"],
            drive_front_fraction=VEHICLE["drive_front_fraction"],
        )
        out[model] = (
            hp.identify(simulation.measurement, dataclasses.replace(mechanism, suspension=spec)),
            spec,
        )
    return out


def wheel_rates(w: np.ndarray, spec: SuspensionSpec) -> dict[str, float]:
    """Toe (toe-in) and camber (top outboard) rates of a twist per mm of lift, deg per m: the spin
    axis ``a`` turns at ``w x a``; toe ``atan2(a_x, a.o)``, camber ``asin(-a_z)`` (docs/suspension.md)."""
    a, out = spec.spin_axis, spec.outboard
    da = np.cross(w, a)
    along = a @ out
    toe = (along * da[0] - a[0] * (da @ out)) / (a[0] ** 2 + along**2)
    camber = -da[2] / math.sqrt(1.0 - a[2] ** 2)
    return {"bump_steer": _DEG_PER_M * toe, "camber_gain": _DEG_PER_M * camber}


def ours_of_twist(
    w: np.ndarray, v: np.ndarray, spec: SuspensionSpec, strut: tuple[np.ndarray, np.ndarray] | None
) -> dict[str, float]:
    """hardpoints' bump figures (its definitions) of a twist ``(w, v)`` of the upright in bump."""
    lift = (v + np.cross(w, spec.wheel_centre))[2]
    w, v = w / lift, v / lift
    figures = {k: float(f) for k, f in bump_figures(w, v, spec, strut).items()}
    figures["roll_centre_height_mm"] = float(roll_centre(w, v, spec)["height_mm"])
    rates = wheel_rates(w, spec)
    figures["bump_steer_deg_per_m"], figures["camber_gain_deg_per_m"] = (
        rates["bump_steer"],
        rates["camber_gain"],
    )
    return figures


def linkage_figures(result: Result, spec: SuspensionSpec) -> dict[str, float]:
    """hardpoints' bump figures of the exact instant motion of the identified joints taken as ideal
    (``spec`` in the vehicle frame)."""
    suspension = result.suspension
    assert suspension is not None
    identity = (np.eye(3), np.zeros(3))
    linkage = _Linkage.of(result, suspension.chassis, spec, identity)
    assert not isinstance(linkage, str), linkage
    twist = linkage.twist(spec.wheel_centre)
    assert twist is not None
    w, c = twist[:3], twist[3:]
    strut = _strut(result, suspension.chassis, spec, identity)
    return ours_of_twist(w, c - np.cross(w, spec.wheel_centre), spec, None if strut is None else strut[1:])


def linkage_sigma(result: Result, spec: SuspensionSpec) -> dict[str, float]:
    """The 1-sigma of :func:`linkage_figures` from the identified joints' own uncertainty, to first
    order by central differences: each joint's location moved by its 1-sigma along each principal
    direction of its covariance, each axis tilted by ``axis_sigma_deg / sqrt(2)`` about each of two
    normals, the joints taken as independent (as for a steer axis through two joints)."""
    moves = []
    for k, joint in enumerate(result.joints):
        if joint.uncertainty is None or joint.location is None:
            continue
        for sigma, direction in zip(joint.sigma_mm, joint.sigma_directions, strict=True):
            if np.isfinite(sigma) and sigma > 0.0:
                moves.append((k, sigma * direction, None))
        tilt = joint.uncertainty.axis_sigma_deg
        if joint.axis is not None and tilt is not None and np.isfinite(tilt):
            for normal in tangent_bases(np.asarray(joint.axis, dtype=float)).T:
                moves.append((k, None, math.radians(tilt) / math.sqrt(2.0) * normal))
    variance: dict[str, float] = {}
    for k, shift, turn in moves:
        joint, sides = result.joints[k], []
        for sign in (1.0, -1.0):
            moved = dataclasses.replace(
                joint,
                location=joint.location if shift is None else joint.location + sign * shift,
                axis=joint.axis if turn is None else _unit(joint.axis + sign * turn),
            )
            joints = [*result.joints[:k], moved, *result.joints[k + 1 :]]
            sides.append(linkage_figures(dataclasses.replace(result, joints=joints), spec))
        for key in sides[0]:
            variance[key] = variance.get(key, 0.0) + ((sides[0][key] - sides[1][key]) / 2.0) ** 2
    return {key: math.sqrt(v) for key, v in variance.items()}


def unsure_joints(result: Result) -> str:
    """The joints of the result whose location has no sigma (left out of :func:`linkage_sigma`)."""
    names = [
        repr(j.name) for j in result.joints if j.location is not None and not np.isfinite(j.sigma_mm).all()
    ]
    return ", ".join(names) if names else "none"


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v)


def theirs_converted(theirs: dict, spec: SuspensionSpec) -> dict[str, tuple[float, float | None]]:
    """By key: (open-kinematics' figure in hardpoints' definition, its own value or None)."""
    row = theirs["row"]
    twist = np.asarray(theirs["twist"])
    points = theirs["points"]
    strut = None
    if "strut_top" in points:
        top, bottom = np.asarray(points["strut_top"]), np.asarray(points["strut_bottom"])
        strut = (top, (top - bottom) / np.linalg.norm(top - bottom))
    mine = ours_of_twist(twist[:3], twist[3:], spec, strut)
    own = {
        "roll_centre_height_mm": theirs["roll_center_z"],
        "front_view_instant_centre_y_mm": row["fvic_y"],
        "front_view_instant_centre_z_mm": row["fvic_z"],
        "front_view_swing_arm_mm": row["fvsa_length"],
        "side_view_instant_centre_x_mm": row["svic_x"],
        "side_view_instant_centre_z_mm": row["svic_z"],
        "side_view_swing_arm_mm": row["svsa_length"],
        "half_track_change_mm_per_m": row["deriv_half_track_wrt_hub_z"],
        "wheel_centre_forward_mm_per_m": row["deriv_wheel_center_x_wrt_hub_z"],
        "strut_motion_ratio": row.get("deriv_damper_length_wrt_hub_z"),
        "anti_dive_percent": row["anti_dive"],
        "anti_lift_percent": row["anti_squat"],
        "bump_steer_deg_per_m": row["deriv_roadwheel_angle_wrt_hub_z"],
        "camber_gain_deg_per_m": row["deriv_camber_wrt_hub_z"],
    }
    out: dict[str, tuple[float, float | None]] = {k: (mine[k], own.get(k)) for k in mine if k in own}
    for key, their_key in (
        ("kingpin_inclination_deg", "kpi"),
        ("caster_deg", "caster"),
        ("scrub_radius_mm", "scrub_radius"),
        ("mechanical_trail_mm", "mechanical_trail"),
    ):  # the same definitions (the steer axis through its two points)
        out[key] = (row[their_key], row[their_key])
    out["half_track_mm"] = (row["half_track"], row["half_track"])  # |CP_y|: on a left corner CP.o
    # their roadwheel angle is the toe, minus the heading of a left wheel; per mm of rack along +Y
    rack = row["deriv_roadwheel_angle_wrt_rack_displacement"]
    out["steer_ratio_deg_per_mm"] = (-spec.outboard[1] * rack, rack)
    camber = row["deriv_camber_wrt_rack_displacement"]  # camber as hardpoints', the rack along +Y
    out["camber_per_rack_deg_per_mm"] = (camber, camber)
    return out


#: The rows: label (unit), key; hardpoints' value and sigma come from :func:`ours`.
ROWS = (
    ("kingpin inclination (deg)", "kingpin_inclination_deg"),
    ("caster (deg)", "caster_deg"),
    ("scrub radius (mm)", "scrub_radius_mm"),
    ("mechanical trail (mm)", "mechanical_trail_mm"),
    ("half-track (mm)", "half_track_mm"),
    ("steer ratio tangent (deg/mm)", "steer_ratio_deg_per_mm"),
    ("camber/rack tangent (deg/mm)", "camber_per_rack_deg_per_mm"),
    ("bump steer (deg/m)", "bump_steer_deg_per_m"),
    ("camber gain (deg/m)", "camber_gain_deg_per_m"),
    ("half-track change (mm/m)", "half_track_change_mm_per_m"),
    ("wheel centre forward (mm/m)", "wheel_centre_forward_mm_per_m"),
    ("roll centre height (mm)", "roll_centre_height_mm"),
    ("front-view IC y (mm)", "front_view_instant_centre_y_mm"),
    ("front-view IC z (mm)", "front_view_instant_centre_z_mm"),
    ("front-view swing arm (mm)", "front_view_swing_arm_mm"),
    ("side-view IC x (mm)", "side_view_instant_centre_x_mm"),
    ("side-view IC z (mm)", "side_view_instant_centre_z_mm"),
    ("side-view swing arm (mm)", "side_view_swing_arm_mm"),
    ("strut motion ratio", "strut_motion_ratio"),
    ("anti-dive (%)", "anti_dive_percent"),
    ("anti-lift, drive (%)", "anti_lift_percent"),
)


def ours(result: Result, spec: SuspensionSpec) -> dict[str, tuple[float, float]]:
    """By key of :data:`ROWS`: hardpoints' identified figure and its stated 1-sigma (the half-track,
    the ``[suspension]`` contact patch's outboard coordinate, is given: no sigma; the curves against
    the rack: their tangent at the reference, open-kinematics' definition, where there is one)."""
    s = result.suspension
    assert s is not None and s.roll_centre is not None and s.bump_geometry is not None
    out = {k: (s.reference[k], s.reference_sigma[k]) for k in s.reference}
    out |= {k: (s.bump_geometry.figures[k], s.bump_geometry.sigma[k]) for k in s.bump_geometry.figures}
    out["roll_centre_height_mm"] = (s.roll_centre.height_mm, s.roll_centre.sigma_mm)
    for key, curve in s.curves.items():
        if curve is not None and math.isfinite(curve.tangent):
            out[key] = (curve.tangent, curve.tangent_sigma)
        elif curve is not None:
            out[key] = (curve.slope, curve.sigma)
    out["half_track_mm"] = (float(s.contact_patch_mm @ spec.outboard), 0.0)
    return out


#: The width of hardpoints' own columns (the label, ``hardpoints (1 sigma)``, ``linkage (1 sigma)``):
#: what :func:`table` prints without open-kinematics, and what a test can check without it.
OURS_WIDTH = 2 + 28 + 1 + 21 + 1 + 21

HEADER = (
    f"  {'':28} {'hardpoints (1 sigma)':>21} {'linkage (1 sigma)':>21} {'ok, ours':>10} {'ok, own':>10} "
    f"{'diff':>9} {'export':>9} {'ratio':>6}"
)


def _number(value: float | None, width: int, digits: int, sign: str = "") -> str:
    if value is None or not math.isfinite(value):
        return f"{'-':>{width}}"
    return f"{value:{sign}{width}.{digits}f}"


def table(result: Result, spec: SuspensionSpec, theirs: dict | None = None) -> list[str]:
    """The comparison lines of one corner (:data:`HEADER`'s columns), ``spec`` its [suspension]
    table; without ``theirs`` (the reader's output), hardpoints' columns only (:data:`OURS_WIDTH`)."""
    spec = spec.in_vehicle_frame()
    mine = ours(result, spec)
    linkage, linkage_1sigma = linkage_figures(result, spec), linkage_sigma(result, spec)
    lines = [HEADER if theirs is not None else HEADER[:OURS_WIDTH]]
    for label, key in ROWS:
        value, sigma = mine[key]
        exact = linkage.get(key)
        digits = 4 if "ratio" in key or key.endswith("per_mm") else 1 if abs(value) > 1000 else 3
        shown = "-" if not math.isfinite(value) else f"{value:.{digits}f} ({sigma:.{digits}f})"
        exact_shown = (
            "-"
            if exact is None or not math.isfinite(exact)
            else f"{exact:.{digits}f} ({linkage_1sigma[key]:.{digits}f})"
        )
        line = f"  {label:28} {shown:>21} {exact_shown:>21}"
        if theirs is None:
            lines.append(line)
            continue
        theirs_ours, theirs_own = theirs_converted(theirs, spec)[key]
        diff = theirs_ours - value
        export = None if exact is None else theirs_ours - exact
        allowed = (
            sigma if exact is None else math.hypot(sigma, linkage_1sigma[key]) + abs(theirs_ours - exact)
        )
        ratio = abs(diff) / allowed if allowed > 0.0 else math.nan
        lines.append(
            f"{line} {_number(theirs_ours, 10, digits)} {_number(theirs_own, 10, digits)} "
            f"{_number(diff, 9, digits, '+')} {_number(export, 9, digits, '+')} {_number(ratio, 6, 2)}"
        )
    return lines


def steer_free_centres(theirs: dict, spec: SuspensionSpec) -> float:
    """How far open-kinematics' instant centres are from those of its solved motion less its turn
    about its steer axis, mm (the largest of the four coordinates).

    Its construction (the lower arm's plane and the plane through the strut top normal to the strut,
    or the two wishbones' planes) gives the instant axis of the upright with the tie rod taken away:
    of the two motions the arms leave it, a turn about that axis and one about the steer axis. Its
    solved twist ``(w, v)`` is a combination of the two; less ``b`` turns about the steer axis
    (direction ``k`` through ``q``: the twist ``(k, q x k)``) it has no pitch, ``(w - b k).(v - b q x
    k) = 0``, linear in ``b`` since ``k.(q x k) = 0``; the axis of what is left, met by the planes
    ``x = W_x`` and ``y = W_y`` of its wheel centre, should be its centres.
    """
    points, row = theirs["points"], theirs["row"]
    lower = np.asarray(points["lower_wishbone_outboard"])
    upper = np.asarray(points.get("upper_wishbone_outboard", points.get("strut_top")))
    k = _unit(upper - lower)
    turn = np.cross(lower, k)
    w, v = np.asarray(theirs["twist"][:3]), np.asarray(theirs["twist"][3:])
    b = (w @ v) / (w @ turn + k @ v)
    w, v = w - b * k, v - b * turn
    on_axis = np.cross(w, v) / (w @ w)
    front = on_axis + (spec.wheel_centre[0] - on_axis[0]) / w[0] * w
    side = on_axis + (spec.wheel_centre[1] - on_axis[1]) / w[1] * w
    return float(
        np.max(
            np.abs(
                [
                    front[1] - row["fvic_y"],
                    front[2] - row["fvic_z"],
                    side[0] - row["svic_x"],
                    side[2] - row["svic_z"],
                ]
            )
        )
    )


def rack_line(result: Result, spec: SuspensionSpec) -> str:
    """The rack travel hardpoints measured in the steering cases of its steer ratio (the inner
    tie-rod joint's travel along its line), and how well that joint's location is determined."""
    s = result.suspension
    assert s is not None
    curve = s.curves["steer_ratio_deg_per_mm"]
    assert curve is not None
    name, travel = _rack_travel(result, s.chassis, spec, (np.eye(3), np.zeros(3)))
    assert name is not None and travel is not None
    cases = [result.load_cases.index(label) for label in curve.load_cases]
    shown = ", ".join(f"{travel[k]:+.3f}" for k in cases)
    sigma = result.joint(name).sigma_mm
    worst = f"largest 1-sigma {np.max(sigma):.1f} mm" if np.isfinite(sigma).all() else "sigma not computed"
    return (
        f"  rack travel of joint {name!r} in the steering cases {', '.join(curve.load_cases)}: {shown} mm "
        f"(simulated: -40, 0, +40); its location's {worst}"
    )


#: The figures :func:`true_rack_joint_line` shows.
_SIDE_VIEW = (
    ("side-view IC x", "side_view_instant_centre_x_mm", ".1f"),
    ("wheel centre forward", "wheel_centre_forward_mm_per_m", ".3f"),
    ("bump steer", "bump_steer_deg_per_m", ".3f"),
    ("anti-dive", "anti_dive_percent", ".3f"),
)


def true_rack_joint_line(model: str, result: Result, spec: SuspensionSpec) -> str:
    """Where the identified inner tie-rod joint (the rack's: what the export writes as
    ``trackrod_inboard``) is against the model's own hardpoint, and the linkage's side-view figures
    with it put there (the other joints as identified)."""
    s = result.suspension
    assert s is not None
    name, _ = _rack_travel(result, s.chassis, spec, (np.eye(3), np.zeros(3)))
    assert name is not None
    truth = np.asarray(read_model(model).hardpoints[name], dtype=float)
    joints = [j if j.name != name else dataclasses.replace(j, location=truth) for j in result.joints]
    moved = linkage_figures(dataclasses.replace(result, joints=joints), spec)
    found = result.joint(name).location
    assert found is not None
    figures = ", ".join(f"{label} {moved[key]:{digits}}" for label, key, digits in _SIDE_VIEW)
    return (
        f"  joint {name!r} identified {np.array2string(found, precision=2, separator=', ')}, "
        f"the model's {np.array2string(truth, precision=2, separator=', ')}; the linkage with it "
        f"there: {figures}"
    )


def steer_ratio_steps(model: str, spec: SuspensionSpec) -> str:
    """hardpoints' steer ratio noise-free, the line through rack travels -h, 0, +h at 4 kN (the
    paper's loads, each with those rack travels): over the
    +-40 mm of :func:`corners` (a secant) and over +-1 mm (nearly the tangent at the reference), and
    the tangent of the joints identified from each, the wheel centre's height held."""
    slopes, tangents = [], []
    for h in (40.0, 1.0):
        simulation = sim.simulate(read_model(model), fz=[1000.0, 4000.0, 7000.0], rack=[-h, 0.0, h])
        mechanism = dataclasses.replace(simulation.mechanism, suspension=spec)
        s = hp.identify(simulation.measurement, mechanism).suspension
        assert s is not None and s.curves["steer_ratio_deg_per_mm"] is not None
        slopes.append(s.curves["steer_ratio_deg_per_mm"].slope)
        tangents.append(s.curves["steer_ratio_deg_per_mm"].tangent)
    return (
        "  noise-free steer ratio (deg/mm), the line through rack -h, 0, +h: "
        f"h = 40: {slopes[0]:.4f}, h = 1: {slopes[1]:.4f}; the identified linkage's tangent (the wheel "
        f"centre's height held): {tangents[0]:.4f}, {tangents[1]:.4f}"
    )


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--checkout", required=True, type=Path, help="an open-kinematics checkout")
    parser.add_argument("--python", required=True, help="a Python that can import its dependencies")
    args = parser.parse_args(argv)
    env = dict(os.environ, PYTHONPATH=str(args.checkout.resolve() / "src"))
    commit = subprocess.run(
        ["git", "-C", str(args.checkout), "rev-parse", "--short", "HEAD"], capture_output=True, text=True
    ).stdout.strip()
    print(f"open-kinematics at {commit or 'an unknown commit'}")
    worst = {"deg": 0.0, "mm": 0.0}
    with tempfile.TemporaryDirectory() as folder:
        for name, (result, spec) in corners().items():
            text, _ = export_text(result, "open-kinematics", vehicle=SHARES)
            path = Path(folder) / f"{name}.yaml"
            path.write_text(text)
            reader = [args.python, "-c", _READER, str(path)]
            run = subprocess.run(
                [*reader, ",".join(_UPRIGHT_POINTS)], capture_output=True, text=True, env=env
            )
            if run.returncode != 0:
                print(f"{name}: open-kinematics refused the file:\n{run.stderr}")
                return 1
            theirs = json.loads(run.stdout)
            print(f"\n{name}: loaded by load_geometry, solved at the reference")
            print("\n".join(table(result, spec, theirs)))
            print(rack_line(result, spec.in_vehicle_frame()))
            print(steer_ratio_steps(name, spec))
            print(true_rack_joint_line(name, result, spec.in_vehicle_frame()))
            print(f"  joints without a sigma, left out of the linkage's: {unsure_joints(result)}")
            centres = steer_free_centres(theirs, spec.in_vehicle_frame())
            print(
                "  open-kinematics' instant centres are those of its solved motion less its turn about its "
                f"steer axis (the one combination without pitch), to {centres:.6f} mm"
            )
            s = result.suspension
            assert s is not None
            for key, their_key in (
                ("kingpin_inclination_deg", "kpi"),
                ("caster_deg", "caster"),
                ("scrub_radius_mm", "scrub_radius"),
                ("mechanical_trail_mm", "mechanical_trail"),
            ):
                unit = "deg" if "deg" in key else "mm"
                worst[unit] = max(worst[unit], abs(theirs["row"][their_key] - s.reference[key]))
    print(f"\nsteer axis, largest difference: {worst['deg']:.3f} deg (aim 0.2), {worst['mm']:.3f} mm (aim 1)")
    return 0 if worst["deg"] <= 0.2 and worst["mm"] <= 1.0 else 1


if __name__ == "__main__":
    sys.exit(main())
