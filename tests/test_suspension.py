"""Suspension characteristics: signs on hand-built cases, the mcpherson model against geometry
computed here from the simulator's true poses, noise against the propagated sigma, the files."""

from __future__ import annotations

import io
import math
import tomllib
from dataclasses import replace

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

import hardpoints as hp
from hardpoints import sim
from hardpoints.errors import MechanismError
from hardpoints.io.model import read_model
from hardpoints.io.result import read_result, result_json, write_result_json
from hardpoints.io.table import print_joint_table
from hardpoints.mechanism import Mechanism
from hardpoints.suspension import (
    BUMP_KEYS,
    REFERENCE_KEYS,
    SuspensionCharacteristics,
    _Linkage,
    anti_inputs,
    axis_figures,
    bump_figures,
    characteristics,
    corner_poses,
    roll_centre,
    wheel_angles,
)
from hardpoints.suspension_spec import SuspensionSpec

WHEEL = [0.0, 750.0, 300.0]
PATCH = [0.0, 750.0, 0.0]
#: A passenger car's data for the anti figures ([suspension] wheelbase, cg_height, fractions).
VEHICLE = {"wheelbase": 2700.0, "cg_height": 550.0, "brake_front_fraction": 0.7, "drive_front_fraction": 0.6}


def _spec(side: str = "left", **extra) -> SuspensionSpec:
    sign = 1.0 if side == "left" else -1.0
    return SuspensionSpec(
        upright="spindle",
        wheel_centre=[0.0, sign * 750.0, 300.0],
        spin_axis=[0.0, sign, 0.0],
        contact_patch=[0.0, sign * 750.0, 0.0],
        side=side,
        chassis="chassis",
        **extra,
    )


# ------------------------------------------------------------------------- signs
def test_kingpin_tilted_inboard_by_10_deg_and_its_mirror() -> None:
    tilt = math.radians(10.0)
    # left: through the ground 40 mm inboard of the patch, the top leaning to -Y (inboard)
    left = axis_figures([0.0, 710.0, 0.0], [0.0, -math.sin(tilt), math.cos(tilt)], _spec("left"))
    right = axis_figures([0.0, -710.0, 0.0], [0.0, math.sin(tilt), math.cos(tilt)], _spec("right"))
    for figures in (left, right):
        assert figures["kingpin_inclination_deg"] == pytest.approx(10.0, abs=1e-12)
        assert figures["caster_deg"] == pytest.approx(0.0, abs=1e-12)
        assert figures["scrub_radius_mm"] == pytest.approx(40.0, abs=1e-9)
        assert figures["mechanical_trail_mm"] == pytest.approx(0.0, abs=1e-9)
        # at the wheel centre's height the axis is 300 tan(10 deg) further inboard
        assert figures["kingpin_offset_mm"] == pytest.approx(40.0 + 300.0 * math.tan(tilt), abs=1e-9)
        assert figures["spindle_length_mm"] == pytest.approx((40.0 + 300.0 * math.tan(tilt)) * math.cos(tilt))
    # the sense in which the axis is given does not matter
    flipped = axis_figures([0.0, 710.0, 0.0], [0.0, math.sin(tilt), -math.cos(tilt)], _spec("left"))
    assert flipped["kingpin_inclination_deg"] == pytest.approx(10.0)


def test_caster_and_trail_signs() -> None:
    caster = math.radians(5.0)
    # top leaning rearward (-X), meeting the ground 20 mm ahead of the patch
    figures = axis_figures([20.0, 750.0, 0.0], [-math.sin(caster), 0.0, math.cos(caster)], _spec())
    assert figures["caster_deg"] == pytest.approx(5.0, abs=1e-12)
    assert figures["mechanical_trail_mm"] == pytest.approx(20.0, abs=1e-12)
    assert figures["kingpin_inclination_deg"] == pytest.approx(0.0, abs=1e-12)
    assert figures["scrub_radius_mm"] == pytest.approx(0.0, abs=1e-12)


def _rz(deg: float) -> np.ndarray:
    return Rotation.from_euler("z", deg, degrees=True).as_matrix()


def _rx(deg: float) -> np.ndarray:
    return Rotation.from_euler("x", deg, degrees=True).as_matrix()


def test_camber_toe_and_steer_signs_on_both_sides() -> None:
    # left: the front of the wheel turned to -Y (inboard) is toe-in, and a right turn (negative steer)
    camber, toe, heading = wheel_angles(_rz(-1.0), _spec("left"))
    assert (toe, heading, camber) == pytest.approx((1.0, -1.0, 0.0), abs=1e-12)
    # right: the front turned to +Y (inboard) is toe-in, and a left turn
    camber, toe, heading = wheel_angles(_rz(1.0), _spec("right"))
    assert (toe, heading, camber) == pytest.approx((1.0, 1.0, 0.0), abs=1e-12)
    # the top of the wheel leaning outboard is positive camber: +Y on the left, -Y on the right
    assert wheel_angles(_rx(-2.0), _spec("left"))[0] == pytest.approx(2.0, abs=1e-12)
    assert wheel_angles(_rx(2.0), _spec("right"))[0] == pytest.approx(2.0, abs=1e-12)


# ------------------------------------------------------------------------- the model
def _true_relative(simulation, body: str) -> tuple[np.ndarray, np.ndarray]:
    """The true poses of ``body`` relative to the reference load case (the chassis is the ground)."""
    names = simulation.model.body_names
    b = names.index(body)
    R, t = simulation.equilibrium.R_g_b[:, b], simulation.equilibrium.t_g_b[:, b]
    ref = simulation.load_cases.index(simulation.reference)
    R_rel = R @ R[ref].T  # x_l = R_l R_ref^T (x_ref - t_ref) + t_l
    t_rel = t - np.einsum("lij,j->li", R_rel, t[ref])
    return R_rel, t_rel


def _true_axis_by_hand(simulation, minus: int, plus: int, rack_step: float) -> tuple[np.ndarray, np.ndarray]:
    """The steer axis: the twist of the spindle at the reference, by central differences of its true
    rotation vector and translation between two rack cases (scipy's rotation vectors)."""
    R, t = _true_relative(simulation, "spindle")
    w = (Rotation.from_matrix(R[plus]).as_rotvec() - Rotation.from_matrix(R[minus]).as_rotvec()) / rack_step
    v = (t[plus] - t[minus]) / rack_step
    point = np.cross(w, v) / (w @ w)
    u = w / np.linalg.norm(w)
    return point, (u if u[2] > 0 else -u)


def _trig(point: np.ndarray, u: np.ndarray) -> dict[str, float]:
    """Kingpin inclination, caster, scrub, trail and offset of a left corner, by hand."""
    dx, dy, dz = u
    kpi = math.degrees(math.atan(-dy / dz))  # front view, the top leaning to -Y is inboard
    caster = math.degrees(math.atan(-dx / dz))  # side view, the top leaning to -X is rearward
    down = (0.0 - point[2]) / dz
    ground = point + down * u
    up = (300.0 - point[2]) / dz
    at_centre = point + up * u
    offset = np.asarray(WHEEL) - point
    return {
        "kingpin_inclination_deg": kpi,
        "caster_deg": caster,
        "scrub_radius_mm": PATCH[1] - ground[1],
        "mechanical_trail_mm": ground[0] - PATCH[0],
        "kingpin_offset_mm": WHEEL[1] - at_centre[1],
        "spindle_length_mm": float(np.linalg.norm(offset - (offset @ u) * u)),
    }


@pytest.fixture(scope="module")
def model():
    return read_model("mcpherson")


@pytest.fixture(scope="module")
def double_wishbone_wheel() -> SuspensionSpec:
    """The double wishbone's wheel, the one the export conformance test and validation/ use."""
    from run_open_kinematics import DOUBLE_WISHBONE_WHEEL  # validation/, on pytest's path

    return DOUBLE_WISHBONE_WHEEL


def _standalone(result, measurement, spec: SuspensionSpec) -> SuspensionCharacteristics:
    """The characteristics of ``result`` from poses fitted here to every mark of ``measurement``."""
    return characteristics(result, corner_poses(measurement, ("chassis", spec.upright)), spec)


def test_the_model_carries_its_suspension_table(model) -> None:
    spec = model.suspension
    assert spec.upright == "spindle" and spec.side == "left"
    # the wheel centre is the contact patch raised by the loaded radius, 300 mm
    np.testing.assert_array_equal(spec.wheel_centre, model.hardpoints["contact_patch"] + [0.0, 0.0, 300.0])
    np.testing.assert_array_equal(spec.ground_point, model.hardpoints["contact_patch"])


def _secant_only(result):
    """``result`` with its inner tie-rod joint taken as a plain ball joint: no joint slides on the
    rack, so no linkage of the joints steers the upright, and the steer axis is the measured motion's."""
    joints = [
        replace(j, type="spherical", axis=None) if j.name == "tie_rod_inner" else j for j in result.joints
    ]
    return replace(result, joints=joints)


def test_without_a_linkage_the_steer_axis_is_the_measured_motions_derivative(model) -> None:
    """No joint slides on the rack (the fallback): rack steps of 0.01 mm, the code's steer axis from
    the marks against the twist computed here from the simulator's poses, and the characteristics by
    explicit trigonometry, to 1e-6 (deg, mm)."""
    h = 0.01
    simulation = sim.simulate(model, fz=[4000.0], rack=[-h, 0.0, h])
    corner = _standalone(_secant_only(simulation.truth), simulation.measurement, model.suspension)
    assert "grouped by the motion" in corner.steer_axis_source
    assert "no linkage of the identified joints steers the upright" in corner.steer_axis_source
    assert "slides on a line (a rack)" in corner.steer_axis_source
    point, u = _true_axis_by_hand(simulation, 0, 2, 2 * h)
    expected = _trig(point, u)
    for key, value in expected.items():
        assert corner.reference[key] == pytest.approx(value, abs=1e-6), key
    np.testing.assert_allclose(corner.steer_axis_direction, u, atol=1e-8)


def _height_held_axis(model, spec: SuspensionSpec, body: str) -> dict[str, float]:
    """The true instant steer axis at the reference (4 kN, rack 0), the wheel centre's height held:
    the simulator (its own solver and joints) solved at rack +-0.001 mm and at 4 kN +-1 N, the twist
    of the upright per mm of rack by central differences of its rotation vector and translation,
    less the bump twist times the lift the rack makes (``d/ds|z = d/ds|F - d/dF (dz/ds|F) /
    (dz/dF)``), the figures by trigonometry here. Central differences of these steps err by about
    4e-8 deg and mm (they fall as the square of the steps: 4e-6 at 0.01 mm and 10 N)."""
    h, f = 0.001, 1.0

    def rates(fz: list[float], rack: list[float], step: float) -> tuple[np.ndarray, float]:
        simulation = sim.simulate(model, fz=fz, rack=rack)
        b = simulation.model.body_names.index(body)
        R, t = simulation.equilibrium.R_g_b[:, b], simulation.equilibrium.t_g_b[:, b]
        R_rel = R @ R[0].T
        t_rel = t - np.einsum("lij,j->li", R_rel, t[0])
        phi = Rotation.from_matrix(R_rel).as_rotvec()
        z = (R_rel @ spec.wheel_centre + t_rel)[:, 2]
        return np.concatenate([phi[2] - phi[1], t_rel[2] - t_rel[1]]) / step, (z[2] - z[1]) / step

    by_rack, lift_by_rack = rates([4000.0], [0.0, -h, h], 2 * h)
    by_load, lift_by_load = rates([4000.0, 4000.0 - f, 4000.0 + f], [0.0], 2 * f)
    held = by_rack - by_load * lift_by_rack / lift_by_load
    w, v = held[:3], held[3:]
    u = w / np.linalg.norm(w)
    figures = axis_figures(np.cross(w, v) / (w @ w), u, spec)
    return {k: float(x) for k, x in figures.items()}


def _central_fit(simulation, body: str, minus: int, plus: int, step: float, spec: SuspensionSpec):
    """The figures of the quadratic fit's derivative over three rack cases symmetric about the
    reference (the central difference over ``step`` mm of rack): the true rotation vectors and the
    wheel centre's true translations, ``v = c' - w' x W``."""
    R, t = _true_relative(simulation, body)
    phi = Rotation.from_matrix(R).as_rotvec()
    c = R @ spec.wheel_centre + t
    w, rate = (phi[plus] - phi[minus]) / step, (c[plus] - c[minus]) / step
    v = rate - np.cross(w, spec.wheel_centre)
    return {k: float(x) for k, x in axis_figures(np.cross(w, v) / (w @ w), w, spec).items()}


@pytest.mark.parametrize("name", ["double-wishbone", "mcpherson-rigid"])
def test_the_steer_axis_is_the_instant_axis_with_the_height_held(name, double_wishbone_wheel) -> None:
    """Corners whose joints are ideal (their identified linkage is their kinematics), the paper's 9
    load cases labelled 1..9, noise-free: the steer axis (the measured motion's +-40 mm quadratic fit
    corrected by the linkage's own truncation) is the simulator's instant axis with the wheel
    centre's height held (:func:`_height_held_axis`), to 1e-6 deg and mm (the truth's central
    differences, 4e-8, and the noise-free identification's rounding); ``reference_truncation`` is
    what the +-40 mm steps cost, the truth less the figures of the true poses' central difference
    over them (:func:`_central_fit`), to 1e-6. The +-40 mm secant of the measured motion without the
    correction was 0.02 to 1.2 deg and mm off."""
    model = read_model(name)
    if name == "double-wishbone":
        spec, body = double_wishbone_wheel, "upright"
    else:
        spec, body = read_model("mcpherson").suspension, "spindle"
    truth = _height_held_axis(model, spec, body)
    simulation = sim.simulate(model, fz=[1000.0, 4000.0, 7000.0], rack=[-40.0, 0.0, 40.0])
    mechanism = replace(simulation.mechanism, suspension=spec)
    corner = hp.identify(_plainly_labelled(simulation), mechanism).suspension
    assert corner is not None
    assert "corrected by the steps' truncation on the identified joints' linkage" in corner.steer_axis_source
    assert "4, 5, 6" in corner.steer_axis_source
    labels = simulation.load_cases
    minus, plus = labels.index("fz4000_rack-40"), labels.index("fz4000_rack40")
    steps = _central_fit(simulation, body, minus, plus, 80.0, spec)
    for key, value in truth.items():
        assert corner.reference[key] == pytest.approx(value, abs=1e-6), key
        assert corner.reference_truncation[key] == pytest.approx(value - steps[key], abs=1e-6), key
    assert max(abs(steps[k] - truth[k]) for k in truth) > 0.02
    secant = _standalone(_secant_only(simulation.truth), _plainly_labelled(simulation), spec)
    assert max(abs(secant.reference[k] - truth[k]) for k in truth) > 0.02


def test_with_two_steering_cases_the_steer_axis_is_the_linkages_instant_axis() -> None:
    """``mcpherson-rigid`` at rack 0 and +40 mm (three loads each), noise-free: two steering cases
    are too few for the quadratic fit, so the steer axis is the identified linkage's instant axis,
    the simulator's with the height held to 1e-6, no steps (``reference_truncation`` 0), and
    ``steer_axis_source`` says why."""
    model = read_model("mcpherson-rigid")
    spec = read_model("mcpherson").suspension
    truth = _height_held_axis(model, spec, "spindle")
    simulation = sim.simulate(model, fz=[1000.0, 4000.0, 7000.0], rack=[0.0, 40.0])
    corner = hp.identify(simulation.measurement, replace(simulation.mechanism, suspension=spec)).suspension
    assert corner is not None
    assert "2 distinct rack travels" in corner.steer_axis_source
    assert "the quadratic fit needs 3" in corner.steer_axis_source
    for key, value in truth.items():
        assert corner.reference[key] == pytest.approx(value, abs=1e-6), key
        assert corner.reference_truncation[key] == 0.0


def test_noise_free_identification_per_load_case_and_curves(model) -> None:
    """The paper's 9 load cases: camber, toe, wheel centre and steer angle per load case against the
    true spindle poses, to 1e-6; the curves' slopes against a line fitted here to those truths."""
    simulation = sim.simulate(model, fz=[1000.0, 4000.0, 7000.0], rack=[-40.0, 0.0, 40.0])
    result = hp.identify(simulation.measurement, simulation.mechanism)
    s = result.suspension
    assert s is not None
    R, t = _true_relative(simulation, "spindle")
    a = R @ np.array([0.0, 1.0, 0.0])
    camber = np.degrees(np.arcsin(-a[:, 2]))
    toe = np.degrees(np.arctan2(a[:, 0], a[:, 1]))
    centre = R @ np.asarray(WHEEL) + t
    np.testing.assert_allclose(s.camber_deg, camber, atol=1e-6)
    np.testing.assert_allclose(s.toe_deg, toe, atol=1e-6)
    np.testing.assert_allclose(s.steer_angle_deg, -(toe - toe[4]), atol=1e-6)  # left: toe-in steers right
    np.testing.assert_allclose(s.wheel_centre_per_load_case_mm, centre, atol=1e-6)
    labels = simulation.load_cases
    bump = [labels.index(f"fz{fz}_rack0") for fz in (1000, 4000, 7000)]
    travel = centre[bump, 2] - centre[4, 2]
    for key, y in (("bump_steer_deg_per_m", toe), ("camber_gain_deg_per_m", camber)):
        slope = np.polyfit(travel, y[bump], 1)[0] * 1000.0  # three cases: a line (no test of a square)
        curve = s.curves[key]
        assert curve is not None and curve.degree == 1
        assert curve.slope == pytest.approx(slope, abs=1e-6)
    steer = [labels.index(f"fz4000_rack{r}") for r in (-40, 0, 40)]
    # the rack travel is measured by the inner tie-rod joint, signed to +Y: +-40 mm as simulated
    rack = result.joint("tie_rod_inner").extra["travel_mm"] * np.sign(result.joint("tie_rod_inner").axis[1])
    np.testing.assert_allclose(np.abs(rack[steer]), [40.0, 0.0, 40.0], atol=1e-6)
    ratio = np.polyfit(rack[steer], -(toe[steer] - toe[4]), 1)[0]
    steer_ratio = s.curves["steer_ratio_deg_per_mm"]
    assert steer_ratio is not None and steer_ratio.slope == pytest.approx(ratio, abs=1e-9)
    assert steer_ratio.load_cases == tuple(labels[k] for k in steer)  # grouped by the wheel travel
    camber_per_rack = s.curves["camber_per_rack_deg_per_mm"]
    assert camber_per_rack is not None and camber_per_rack.load_cases == steer_ratio.load_cases
    assert camber_per_rack.slope == pytest.approx(np.polyfit(rack[steer], camber[steer], 1)[0], abs=1e-9)


def _plainly_labelled(simulation) -> hp.Measurement:
    return _relabelled(simulation.measurement, [str(k + 1) for k in range(len(simulation.load_cases))])


def test_default_steer_axis_on_unlabelled_data_is_the_instant_axis(model) -> None:
    """The paper's 9 load cases of the elastic mcpherson labelled 1..9, noise-free: the load cases
    are grouped by the motion (the steering ones are those of the reference's wheel travel), and
    the axis (the measured motion's fit corrected by the identified linkage's own truncation) is
    within the aims of issue 22 (0.1 deg, 1 mm) of the true instant axis with the height held, and
    within 3 of the sigma it states at 0.02 mm of noise (0.003 deg and 0.05 mm off for a sigma of
    0.01 deg and 0.1 mm: what remains of the bushings and top mount taken as ideal joints, which
    the linkage's axis alone missed by 0.016 deg and 0.3 mm). The axis with the load held instead
    (the simulator at rack +-0.01 mm) is another axis: 0.22 deg of caster and 4.2 mm of trail away."""
    truth = _height_held_axis(model, model.suspension, "spindle")
    simulation = sim.simulate(model, fz=[1000.0, 4000.0, 7000.0], rack=[-40.0, 0.0, 40.0])
    corner = hp.identify(_plainly_labelled(simulation), simulation.mechanism).suspension
    assert (
        corner is not None
        and "in the 3 load cases of the reference's wheel travel" in corner.steer_axis_source
    )
    assert "4, 5, 6" in corner.steer_axis_source  # the 4 kN ones
    error = {k: corner.reference[k] - truth[k] for k in truth}
    for key in ("kingpin_inclination_deg", "caster_deg"):
        assert abs(error[key]) < 0.1, key
    for key in ("scrub_radius_mm", "mechanical_trail_mm", "kingpin_offset_mm"):
        assert abs(error[key]) < 1.0, key
    noisy = sim.simulate(model, fz=[1000.0, 4000.0, 7000.0], rack=[-40.0, 0.0, 40.0], noise_mm=0.02, seed=0)
    stated = hp.identify(_plainly_labelled(noisy), noisy.mechanism).suspension
    assert stated is not None
    for key in truth:
        assert abs(error[key]) < 3.0 * stated.reference_sigma[key], key
    loaded = sim.simulate(model, fz=[4000.0], rack=[-0.01, 0.0, 0.01])
    load_held = _trig(*_true_axis_by_hand(loaded, 0, 2, 0.02))
    assert abs(load_held["caster_deg"] - truth["caster_deg"]) > 0.2
    assert abs(load_held["mechanical_trail_mm"] - truth["mechanical_trail_mm"]) > 4.0
    assert corner.roll_centre is not None and corner.curves["bump_steer_deg_per_m"] is not None


@pytest.mark.parametrize("name", ["double-wishbone", "mcpherson"])
def test_noise_is_within_the_propagated_sigma(name, double_wishbone_wheel) -> None:
    """0.02 mm of noise, the paper's 9 load cases labelled 1..9, each draw identified afresh, 20 draws
    of the double wishbone (ideal joints) and of the elastic mcpherson (whose linkage takes its
    bushings and top mount as ideal: the correction by the linkage's own truncation leaves that in
    the measurement): every reference figure within 3 of its stated sigma (the measured fit's mark
    noise) of the true instant axis with the height held, within the aims of issue 22 (0.1 deg, 1
    mm), and each figure's squared errors over sigma summed within the two-sided 99.8% chi-square
    interval of 20 degrees of freedom. The largest ``|z|`` of all draws and figures stays below the
    level that all of them pass together with probability 0.999 (Bonferroni: 4.46 for 120 values;
    a bound of 3 on the largest of 120 standard normal values fails in 28% of seed sets)."""
    from hardpoints._stats import chdtri

    model = read_model(name)
    spec, body = (
        (double_wishbone_wheel, "upright") if name == "double-wishbone" else (model.suspension, "spindle")
    )
    truth = _height_held_axis(model, spec, body)
    z = []
    for seed in range(20):
        simulation = sim.simulate(
            model, fz=[1000.0, 4000.0, 7000.0], rack=[-40.0, 0.0, 40.0], noise_mm=0.02, seed=seed
        )
        mechanism = replace(simulation.mechanism, suspension=spec)
        corner = hp.identify(_plainly_labelled(simulation), mechanism).suspension
        assert corner is not None
        z.append([(corner.reference[k] - truth[k]) / corner.reference_sigma[k] for k in truth])
        for key, limit in zip(REFERENCE_KEYS[:5], (0.1, 0.1, 1.0, 1.0, 1.0), strict=True):
            assert abs(corner.reference[key] - truth[key]) < limit, (seed, key)
    z2 = np.sum(np.square(z), axis=0)
    assert np.abs(z).max() < np.sqrt(float(chdtri(1, 0.001 / np.size(z)))), np.abs(z).max()
    assert np.all((float(chdtri(20, 0.999)) < z2) & (z2 < float(chdtri(20, 0.001)))), z2


# ------------------------------------------------------------------------- named joints
def _rigid_with(steer_axis):
    model = read_model("mcpherson-rigid")
    return model, SuspensionSpec(
        upright="spindle",
        wheel_centre=WHEEL,
        spin_axis=[0.0, 1.0, 0.0],
        tyre_radius=300.0,
        steer_axis=steer_axis,
        chassis="chassis",
    )


def test_steer_axis_through_two_joints_with_its_sigma() -> None:
    """A line through two identified ball joints (a geometric check of the named path): noise-free
    against the true locations by hand; with noise, sigma from the joints' covariances checked by
    finite differences of the trigonometry done here."""
    model, spec = _rigid_with(("front_ball", "tie_rod_outer"))
    simulation = sim.simulate(model, fz=[1000.0, 4000.0, 7000.0], rack=[-40.0, 0.0, 40.0])
    mechanism = Mechanism(simulation.mechanism.name, simulation.mechanism.joints, suspension=spec)
    result = hp.identify(simulation.measurement, mechanism)
    a, b = (simulation.truth.joint(n).location for n in spec.steer_axis)
    u = (b - a) / np.linalg.norm(b - a)
    u = u if u[2] > 0 else -u
    assert result.suspension is not None
    for key, value in _trig(a, u).items():
        assert result.suspension.reference[key] == pytest.approx(value, abs=1e-6), key
    assert "front_ball" in result.suspension.steer_axis_source
    noisy = sim.simulate(model, fz=[1000.0, 4000.0, 7000.0], rack=[-40.0, 0.0, 40.0], noise_mm=0.02, seed=3)
    result = hp.identify(
        noisy.measurement, Mechanism(noisy.mechanism.name, noisy.mechanism.joints, suspension=spec)
    )
    ja, jb = (result.joint(n) for n in spec.steer_axis)

    def kpi(pa, pb):
        d = pb - pa
        d = d if d[2] > 0 else -d
        return math.degrees(math.atan(-d[1] / d[2]))

    g = np.zeros(6)
    for k in range(6):
        step = np.zeros(6)
        step[k] = 1e-4
        g[k] = (
            kpi(ja.location + step[:3], jb.location + step[3:])
            - kpi(ja.location - step[:3], jb.location - step[3:])
        ) / 2e-4
    sigma = math.sqrt(g[:3] @ ja.covariance_mm2 @ g[:3] + g[3:] @ jb.covariance_mm2 @ g[3:])
    assert result.suspension is not None
    assert result.suspension.reference_sigma["kingpin_inclination_deg"] == pytest.approx(sigma, rel=1e-5)


# ------------------------------------------------------------------------- files
def test_result_json_round_trip_and_table(tmp_path, model) -> None:
    """The characteristics written and read back are the same in every field, and written again
    the same bytes; the terminal table prints them."""
    simulation = sim.simulate(model, fz=[1000.0, 4000.0], rack=[-40.0, 0.0, 40.0], noise_mm=0.02, seed=0)
    result = hp.identify(simulation.measurement, simulation.mechanism)
    path = tmp_path / "r.json"
    write_result_json(result, path)
    back = read_result(path)
    assert isinstance(back.suspension, SuspensionCharacteristics) and result.suspension is not None
    for name, value in vars(result.suspension).items():
        again = getattr(back.suspension, name)
        if name == "curves":
            assert again.keys() == value.keys()
            for key, curve in value.items():
                assert (curve is None) == (again[key] is None), key
                if curve is not None:
                    assert vars(again[key]).keys() == vars(curve).keys()
                    for field, x in vars(curve).items():
                        np.testing.assert_array_equal(getattr(again[key], field), x)
        elif name in ("roll_centre", "bump_geometry"):
            assert value is not None and again is not None, name
            for field, x in vars(value).items():
                if isinstance(x, dict):  # of numbers (NaN where absent) or of notes
                    assert getattr(again, field).keys() == x.keys(), field
                    for key, item in x.items():
                        np.testing.assert_array_equal(getattr(again, field)[key], item, err_msg=key)
                else:
                    np.testing.assert_array_equal(getattr(again, field), x)
        else:
            np.testing.assert_array_equal(
                again if isinstance(again, np.ndarray) else [again],
                value if isinstance(value, np.ndarray) else [value],
            )
    curve = back.suspension.curves["bump_steer_deg_per_m"]
    assert curve is not None and math.isnan(curve.sigma)  # 2 cases: null, read as NaN
    # 2 bump cases, the reference at one end: the identified linkage estimates what the steps cost
    geometry, rolling = back.suspension.bump_geometry, back.suspension.roll_centre
    assert geometry is not None and rolling is not None
    for key in BUMP_KEYS:
        assert math.isfinite(geometry.sigma[key]) == math.isfinite(geometry.figures[key]), key
    assert math.isfinite(rolling.sigma_mm) and rolling.sigma_mm >= rolling.truncation_mm > 0.0
    assert "identified linkage" in geometry.source and "identified linkage" in rolling.source
    first, second = io.BytesIO(), io.BytesIO()
    result_json(result)(first)
    result_json(back)(second)
    assert first.getvalue() == second.getvalue()
    stream = io.StringIO()
    print_joint_table(result, stream)
    text = stream.getvalue()
    assert "kingpin inclination" in text and "+-" in text and "steer ratio" in text
    # the bump geometry has its rows; an anti figure without the vehicle's data says which keys it needs
    track, spread = (
        geometry.figures["half_track_change_mm_per_m"],
        geometry.sigma["half_track_change_mm_per_m"],
    )
    assert f"half-track change               {track:.4g} +- {spread:.3g} mm/m (1-sigma)" in text
    forward, spread = (
        geometry.figures["wheel_centre_forward_mm_per_m"],
        geometry.sigma["wheel_centre_forward_mm_per_m"],
    )
    assert f"wheel centre forward            {forward:.4g} +- {spread:.3g} mm/m (1-sigma)" in text
    # the curves against the rack: the secant with its sigma, then the linkage's tangent with its own
    for label, key in (
        ("steer ratio", "steer_ratio_deg_per_mm"),
        ("camber per rack", "camber_per_rack_deg_per_mm"),
    ):
        rack = result.suspension.curves[key]
        assert rack is not None and math.isfinite(rack.sigma) and math.isfinite(rack.tangent)
        assert f"{label:<30s}  {rack.slope:.4g} +- {rack.sigma:.3g} deg/mm (1-sigma), secant" in text
        tangent = (
            f"{label + ', tangent':<30s}  {rack.tangent:.4g} +- {rack.tangent_sigma:.3g} deg/mm (1-sigma)"
        )
        assert tangent in text
    assert "anti-dive                       absent: [suspension] wheelbase, cg_height and " in text
    assert "anti-squat" not in text  # a rear axle's figure, on a front corner


# --------------------------------------------------------------------- roll centre
def test_roll_centre_from_the_front_view_instant_centre_of_the_true_motion(model) -> None:
    """Bump steps of 10 N at rack 0: the code's roll-centre height from the marks against the one
    constructed here from the simulator's true spindle poses: the front-view instant centre is the
    point of the wheel's transverse plane whose velocity has no Y and Z component (solved as a
    2 x 2 linear system), the roll centre where the line from the contact patch through it meets
    y = 0 (one corner, symmetry); to 1e-3 mm. No load case steers: no default steer axis."""
    simulation = sim.simulate(model, fz=[3990.0, 4000.0, 4010.0])  # labels fz3990, ...: no rack
    corner = _standalone(simulation.truth, simulation.measurement, model.suspension)
    assert corner.steer_axis_source.startswith("none: no load case steers")
    assert all(math.isnan(v) for v in corner.reference.values())
    R, t = _true_relative(simulation, "spindle")
    z = (R @ np.asarray(WHEEL) + t)[:, 2]  # the wheel centre's height: the motion's parameter
    w = (Rotation.from_matrix(R[2]).as_rotvec() - Rotation.from_matrix(R[0]).as_rotvec()) / (z[2] - z[0])
    v = (t[2] - t[0]) / (z[2] - z[0])
    x = PATCH[0]
    # velocity v + w x p of p = (x, y, z): its y and z components vanish
    A = np.array([[0.0, -w[0]], [w[0], 0.0]])  # d(y-, z-components)/d(y, z)
    b = -np.array([v[1] + w[2] * x, v[2] - w[1] * x])
    y_ic, z_ic = np.linalg.solve(A, b)
    height = z_ic * (0.0 - PATCH[1]) / (y_ic - PATCH[1])
    rolling = corner.roll_centre
    assert rolling is not None
    assert rolling.height_mm == pytest.approx(height, abs=1e-3)
    assert 0.0 < rolling.height_mm < 300.0  # a McPherson's: between the ground and the wheel centre
    # the code fits a quadratic through the three cases, the test takes a central difference: the
    # steps in wheel travel are not quite equal, so the instant centre, 2.8 m away, agrees to 1e-5
    np.testing.assert_allclose(rolling.instant_centre_mm[1:], [y_ic, z_ic], rtol=1e-5)
    assert "symmetry" in rolling.source


# ------------------------------------------------------------------- bump geometry
def _linkage_twist(h: dict[str, np.ndarray], wheel_centre: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The double wishbone's upright twist ``(w, v)`` per mm of wheel-centre lift at the design
    position, from its hardpoints alone: each ball joint moves as a point of its wishbone turning
    about the axis through the wishbone's two chassis bushings, the tie rod keeps its length (the
    rack held); the 1-dimensional null space of those 7 linear equations in ``(w, v, rate_lower,
    rate_upper)``, scaled to a unit vertical velocity of the wheel centre."""
    from scipy.linalg import null_space

    A = np.zeros((7, 8))
    for row, arm in ((0, "lower"), (3, "upper")):
        ball, rear = h[f"{arm}_ball"], h[f"{arm}_rear"]
        u = (h[f"{arm}_front"] - rear) / np.linalg.norm(h[f"{arm}_front"] - rear)
        # v + w x ball = rate * u x (ball - rear)
        A[row : row + 3, :3] = -np.array(
            [[0, -ball[2], ball[1]], [ball[2], 0, -ball[0]], [-ball[1], ball[0], 0]]
        )
        A[row : row + 3, 3:6] = np.eye(3)
        A[row : row + 3, 6 + row // 3] = -np.cross(u, ball - rear)
    rod = h["tie_rod_outer"] - h["tie_rod_inner"]  # rod . (v + w x outer) = 0
    A[6, :3], A[6, 3:6] = np.cross(h["tie_rod_outer"], rod), rod
    x = null_space(A)[:, 0]
    w, v = x[:3], x[3:6]
    lift = (v + np.cross(w, wheel_centre))[2]
    return w / lift, v / lift


def test_double_wishbone_instant_centres_against_its_linkage(double_wishbone_wheel) -> None:
    """Bump steps of 10 N on the built-in double wishbone: the front- and side-view instant centres,
    swing arms and half-track change from the marks against those constructed here from the
    model's hardpoints (:func:`_linkage_twist`, the view planes solved as 2 x 2 systems), to 5e-6
    relative (the code's derivative is a quadratic through steps of 0.3 mm). And the front view of
    the arms (Milliken ch. 17): the lower ball joint lies in the front-view plane, so the instant
    centre lies exactly on the lower wishbone plane's trace in it; the intersection with the upper
    wishbone plane's trace is the classical construction, which ignores the tie rod's steer and the
    upper ball joint 10 mm behind the plane: within 2% of the instant centre's distance."""
    spec = double_wishbone_wheel
    model = read_model("double-wishbone")
    simulation = sim.simulate(model, fz=[3990.0, 4000.0, 4010.0])
    corner = _standalone(simulation.truth, simulation.measurement, spec)
    geometry = corner.bump_geometry
    assert geometry is not None and geometry.load_cases == simulation.measurement.load_cases
    h = model.hardpoints
    w, v = _linkage_twist(h, spec.wheel_centre)
    x_c, y_c, z_c = spec.ground_point
    y_f, z_f = np.linalg.solve([[0.0, -w[0]], [w[0], 0.0]], -np.array([v[1] + w[2] * x_c, v[2] - w[1] * x_c]))
    # side view, p = (x, y_c, z): the x and z components of v + w x p vanish
    x_s, z_s = np.linalg.solve([[0.0, w[1]], [-w[1], 0.0]], -np.array([v[0] - w[2] * y_c, v[2] + w[0] * y_c]))
    expected = {
        "front_view_instant_centre_y_mm": y_f,
        "front_view_instant_centre_z_mm": z_f,
        "front_view_swing_arm_mm": y_c - y_f,
        "side_view_instant_centre_x_mm": x_s,
        "side_view_instant_centre_z_mm": z_s,
        "side_view_swing_arm_mm": x_c - x_s,
        "half_track_change_mm_per_m": 1000.0 * (v + np.cross(w, spec.ground_point))[1],
        "wheel_centre_forward_mm_per_m": 1000.0 * (v + np.cross(w, spec.wheel_centre))[0],
    }
    for key, value in expected.items():
        assert geometry.figures[key] == pytest.approx(value, rel=5e-6), key
    assert math.isnan(geometry.figures["strut_motion_ratio"])  # no strut joint
    assert 1000.0 < geometry.figures["front_view_swing_arm_mm"] < 5000.0  # inboard, a car's
    # the arms in the front view: each wishbone plane (two bushings and the ball joint) cut by x = x_c
    traces = []
    for arm in ("lower", "upper"):
        n = np.cross(h[f"{arm}_front"] - h[f"{arm}_rear"], h[f"{arm}_ball"] - h[f"{arm}_rear"])
        traces.append((n[1:], n @ h[f"{arm}_ball"] - n[0] * x_c))  # n_y y + n_z z = c
    centre = np.array(
        [
            geometry.figures["front_view_instant_centre_y_mm"],
            geometry.figures["front_view_instant_centre_z_mm"],
        ]
    )
    normal, c = traces[0]
    assert abs(normal @ centre - c) / np.linalg.norm(normal) < 1e-3 * np.linalg.norm(centre - [y_c, z_c])
    crossing = np.linalg.solve([traces[0][0], traces[1][0]], [traces[0][1], traces[1][1]])
    assert np.linalg.norm(crossing - centre) < 0.02 * np.linalg.norm(centre - [y_c, z_c])


def test_a_sliding_pillar_linkage_moves_as_its_hand_solution() -> None:
    """A sliding pillar (two sphere-on-line joints of the upright on one vertical line of the
    chassis, x = 0, y = 700) and a tie rod 350 mm long along Y: the upright rises along the pillar
    without turning at the reference (the rod is horizontal), and at a lift ``s`` it has turned
    about the pillar by the angle that keeps the rod's length, solved here by bisection."""
    from types import SimpleNamespace

    from scipy.optimize import brentq

    from hardpoints.result import JointResult

    pillar, ball, pivot = (
        np.array([0.0, 700.0, 0.0]),
        np.array([-150.0, 700.0, 250.0]),
        np.array([-150.0, 350.0, 250.0]),
    )
    up = np.array([0.0, 0.0, 1.0])
    joints = [
        JointResult("pillar_low", "spherical_translational", ("chassis", "spindle"), pillar + 200.0 * up, up),
        JointResult(
            "pillar_high", "spherical_translational", ("chassis", "spindle"), pillar + 500.0 * up, up
        ),
        JointResult("rod_outer", "spherical", ("spindle", "rod"), ball),
        JointResult("rod_inner", "spherical", ("chassis", "rod"), pivot),
    ]
    spec = _spec()
    linkage = _Linkage.of(SimpleNamespace(joints=joints), "chassis", spec, (np.eye(3), np.zeros(3)))
    assert isinstance(linkage, _Linkage)
    assert (len(linkage.rails), len(linkage.spheres), len(linkage.struts)) == (2, 1, 0)
    np.testing.assert_allclose(linkage.twist(spec.wheel_centre), [0, 0, 0, 0, 0, 1], atol=1e-9)
    lifts = np.array([-80.0, 60.0])
    x = linkage.at_height(lifts, spec.wheel_centre, np.zeros((2, 6)))
    assert x is not None
    for lift, pose in zip(lifts, x, strict=True):

        def stretch(theta: float, lift: float = lift) -> float:  # the rod's length less 350 mm
            moved = pillar + Rotation.from_rotvec([0.0, 0.0, theta]).apply(ball - pillar) + lift * up
            return float(np.linalg.norm(moved - pivot)) - 350.0

        theta = brentq(stretch, 0.0, 1.0)
        turned = Rotation.from_rotvec([0.0, 0.0, theta])
        np.testing.assert_allclose(pose[:3], [0.0, 0.0, theta], atol=1e-10)
        np.testing.assert_allclose(pose[3:], pillar - turned.apply(pillar) + lift * up, atol=1e-8)


def test_the_linkage_jacobian_at_the_reference_is_the_central_differences_of_its_constraints() -> None:
    """Every kind of constraint (spheres, circles, balls, struts, rails) at random points and axes:
    the closed-form Jacobian at the reference against central differences of the constraints
    themselves (step 1e-5 in the rotation vector and the translation; their error, the third
    derivative's, about 1e-10 of the entries), to 1e-8 relative."""
    rng = np.random.default_rng(5)

    def unit(n: int) -> np.ndarray:
        x = rng.normal(size=(n, 3))
        return x / np.linalg.norm(x, axis=1)[:, None]

    def line(n: int) -> np.ndarray:  # (n, 3, 3): a point and two unit normals of a line
        axis = unit(n)
        e1 = unit(n) - axis * np.sum(unit(n) * axis, axis=1)[:, None]
        e1 /= np.linalg.norm(e1, axis=1)[:, None]
        return np.stack([rng.uniform(-800, 800, (n, 3)), e1, np.cross(axis, e1)], axis=1)

    linkage = _Linkage(
        spheres=rng.uniform(-800, 800, (3, 2, 3)),
        circles=np.stack([rng.uniform(-800, 800, (2, 3)), unit(2)], axis=1),
        balls=rng.uniform(-800, 800, (2, 3)),
        struts=line(2),
        rails=line(2),
        names=(),
    )
    closed = linkage.jacobian()
    assert closed.shape == (3 + 2 + 6 + 4 + 4, 6)
    steps = 1e-5 * np.eye(6)
    by_hand = np.stack([linkage.residual(d) - linkage.residual(-d) for d in steps], axis=-1) / 2e-5
    np.testing.assert_allclose(closed, by_hand, rtol=0, atol=1e-8 * np.abs(by_hand).max())


def test_the_identified_linkage_moves_as_the_simulated_double_wishbone(double_wishbone_wheel) -> None:
    """The linkage of the double wishbone's true joints (all ideal: the wishbones' revolute pivots
    and ball joints, the tie rod with the rack held): its twist at the reference is the one
    constructed here (:func:`_linkage_twist`, from the same joints: the true joints are those of the
    reference equilibrium, 5e-5 mm from the design hardpoints), and its poses at the wheel heights
    of 1 and 7 kN, solved from the reference pose, are the simulator's solved poses of the upright
    (its own solver, about 190 mm of wheel travel apart). To 1e-8: the linkage's Jacobian is a
    central difference, which rounds at about 1e-10 of its entries."""
    spec = double_wishbone_wheel
    model = read_model("double-wishbone")
    simulation = sim.simulate(model, fz=[1000.0, 4000.0, 7000.0])
    linkage = _Linkage.of(simulation.truth, "chassis", spec, (np.eye(3), np.zeros(3)))
    assert isinstance(linkage, _Linkage)
    assert (len(linkage.spheres), len(linkage.circles), len(linkage.balls), len(linkage.struts)) == (
        3,
        2,
        0,
        0,
    )
    joints = {j.name: j for j in simulation.truth.joints}
    points = {name: joints[name].location for name in ("tie_rod_outer", "tie_rod_inner")}
    for arm in ("lower", "upper"):
        pivot = joints[f"{arm}_pivot"]
        points |= {f"{arm}_ball": joints[f"{arm}_ball"].location, f"{arm}_rear": pivot.location}
        points[f"{arm}_front"] = pivot.location + 100.0 * pivot.axis
    w, v = _linkage_twist(points, spec.wheel_centre)
    twist = linkage.twist(spec.wheel_centre)
    assert twist is not None
    np.testing.assert_allclose(
        twist, np.concatenate([w, v + np.cross(w, spec.wheel_centre)]), rtol=0, atol=1e-8
    )
    R, t = _true_relative(simulation, "upright")
    lift = (R @ spec.wheel_centre + t)[:, 2] - spec.wheel_centre[2]
    assert np.all(np.abs(lift[[0, 2]]) > 80.0)
    x = linkage.at_height(lift, spec.wheel_centre, np.zeros((3, 6)))
    assert x is not None
    np.testing.assert_allclose(x[:, :3], Rotation.from_matrix(R).as_rotvec(), atol=1e-9)
    np.testing.assert_allclose(x[:, 3:], t, atol=1e-6)


def test_strut_motion_ratio_and_half_track_change_of_the_true_motion(model) -> None:
    """Bump steps of 10 N on the mcpherson: the strut's motion ratio against the true spindle poses
    (the chassis' top mount seen from the spindle, along the strut axis through the model's
    strut_lower and top_mount, its change per wheel-centre lift by central differences), and the
    per-load-case wheel travel and half-track change against the contact patch carried by the true
    poses; the ratio to 1e-4 (the identified axis and mount are the truth's here)."""
    simulation = sim.simulate(model, fz=[3990.0, 4000.0, 4010.0])
    spec = model.suspension
    corner = _standalone(simulation.truth, simulation.measurement, spec)
    geometry = corner.bump_geometry
    assert geometry is not None and "'strut'" in geometry.source
    R, t = _true_relative(simulation, "spindle")
    h = model.hardpoints
    u = (h["top_mount"] - h["strut_lower"]) / np.linalg.norm(h["top_mount"] - h["strut_lower"])
    along = np.einsum("lji,lj->li", R, h["top_mount"] - t) @ u  # R^T (top - t): in the spindle's frame
    lift = (R @ np.asarray(WHEEL) + t)[:, 2]
    ratio = -(along[2] - along[0]) / (lift[2] - lift[0])
    assert geometry.figures["strut_motion_ratio"] == pytest.approx(ratio, rel=1e-4)
    assert 0.8 < ratio < 1.0  # a McPherson's: the strut nearly along the wheel's travel
    np.testing.assert_allclose(corner.wheel_travel_mm, lift - lift[1], atol=1e-6)
    patch = R @ np.asarray(PATCH) + t - PATCH
    np.testing.assert_allclose(corner.half_track_change_mm, patch[:, 1], atol=1e-6)
    slope = 1000.0 * (patch[2, 1] - patch[0, 1]) / (lift[2] - lift[0])
    assert geometry.figures["half_track_change_mm_per_m"] == pytest.approx(slope, rel=1e-3)


# ------------------------------------------------------ anti-dive and anti-squat
def _turn_about_a_lateral_axis(centre: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The twist ``(w, v)`` of a side-view swing arm: a turn about the line through ``centre`` along
    +Y, scaled so that the wheel centre (WHEEL's x and z) rises by 1 mm per unit."""
    w = np.array([0.0, 1.0, 0.0])
    v = np.cross(centre, w)  # v + w x centre = 0: the line is at rest
    lift = (v + np.cross(w, [0.0, 0.0, 300.0]))[2]
    return w / lift, v / lift


@pytest.mark.parametrize("brakes", ["outboard", "inboard"])
def test_anti_figures_of_a_side_view_swing_arm_with_a_known_instant_centre(brakes) -> None:
    """Milliken ch. 17, by hand: a front wheel (patch at x = 0, wheel centre 300 mm up) swinging about
    a side-view instant centre 2000 mm behind the patch and 200 mm up, a car of 2700 mm wheelbase
    with its CG 540 mm up (l / h = 5), 60% of the braking and 100% of the drive at the front:
    anti-dive = 60 x tan(theta) x 5, the line from the contact patch to the centre rising 200 in 2000
    towards the car's centre (outboard brakes: 30%), or from the wheel centre falling 100 in 2000
    (inboard: -15%); anti-lift in drive from the wheel centre, 100 x (-0.05) x 5 = -25%. The same
    centre 2000 mm ahead of a rear wheel: anti-squat with 0% of the drive at the front, 100 x
    tan(theta) x 5 from the wheel centre (-25%), anti-lift in braking 40 x tan x 5 (outboard: +20%).
    And without the vehicle's data the figures are absent, the note naming each missing key."""
    vehicle = {"wheelbase": 2700.0, "cg_height": 540.0, "brakes": brakes}
    front = _spec(axle="front", brake_front_fraction=0.6, drive_front_fraction=1.0, **vehicle)
    w, v = _turn_about_a_lateral_axis(np.array([-2000.0, 0.0, 200.0]))
    figures = bump_figures(w, v, front)
    # the side-view instant centre is the constructed one
    assert figures["side_view_instant_centre_x_mm"] == pytest.approx(-2000.0, abs=1e-9)
    assert figures["side_view_instant_centre_z_mm"] == pytest.approx(200.0, abs=1e-9)
    patch_slope, centre_slope = 200.0 / 2000.0, (200.0 - 300.0) / 2000.0
    dive = 60.0 * (patch_slope if brakes == "outboard" else centre_slope) * 5.0
    assert figures["anti_dive_percent"] == pytest.approx(dive, abs=1e-9)
    assert figures["anti_lift_percent"] == pytest.approx(100.0 * centre_slope * 5.0, abs=1e-9)
    assert math.isnan(figures["anti_squat_percent"])  # a rear axle's
    rear = _spec(axle="rear", brake_front_fraction=0.6, drive_front_fraction=0.0, **vehicle)
    w, v = _turn_about_a_lateral_axis(np.array([2000.0, 0.0, 200.0]))
    figures = bump_figures(w, v, rear)
    assert figures["anti_squat_percent"] == pytest.approx(100.0 * centre_slope * 5.0, abs=1e-9)
    lift = 40.0 * (patch_slope if brakes == "outboard" else centre_slope) * 5.0
    assert figures["anti_lift_percent"] == pytest.approx(lift, abs=1e-9)
    assert math.isnan(figures["anti_dive_percent"])
    notes = anti_inputs(_spec(axle="front", cg_height=540.0))
    assert notes["anti_dive_percent"] == "absent: [suspension] wheelbase and brake_front_fraction missing"
    assert notes["anti_lift_percent"] == "absent: [suspension] wheelbase and drive_front_fraction missing"
    assert notes["anti_squat_percent"] == "absent: a rear axle's figure (axle = 'front')"
    assert 'axle = "front" or "rear" is needed' in anti_inputs(_spec(**VEHICLE))["anti_dive_percent"]
    assert math.isnan(bump_figures(w, v, _spec(axle="rear"))["anti_squat_percent"])


@pytest.mark.parametrize(("centre_x", "centre_z"), [(-2000.0, 200.0), (2000.0, 200.0), (-1500.0, 450.0)])
def test_the_wheel_centre_moves_normal_to_its_line_to_the_side_view_centre(centre_x, centre_z) -> None:
    """A side-view swing arm about a lateral axis through (x, z): the wheel centre (x = 0, 300 mm up)
    turns about it, so per mm of lift it moves forward by ``-(300 - z) / (0 - x)`` mm (its velocity
    is normal to the line from the centre): 2000 mm behind and 200 mm up, -50 mm per m of lift (it
    moves rearward in bump); 2000 mm ahead, +50; 1500 mm behind and 450 mm up (above the wheel
    centre), +100. The patch's half-track change is 0 (the axis is along Y)."""
    w, v = _turn_about_a_lateral_axis(np.array([centre_x, 0.0, centre_z]))
    figures = bump_figures(w, v, _spec())
    expected = -1000.0 * (300.0 - centre_z) / (0.0 - centre_x)
    assert expected == pytest.approx({-2000.0: -50.0, 2000.0: 50.0, -1500.0: 100.0}[centre_x])
    assert figures["wheel_centre_forward_mm_per_m"] == pytest.approx(expected, abs=1e-9)
    assert figures["half_track_change_mm_per_m"] == pytest.approx(0.0, abs=1e-9)


# ----------------------------------------------------- what the bump steps cost
def _mcpherson_instant_bump(model, spec: SuspensionSpec) -> tuple[np.ndarray, np.ndarray, tuple]:
    """The mcpherson's true bump twist at the reference, per mm of wheel-centre lift: the simulator
    solved at 4 kN +-10 N, central differences of the spindle's true poses; its strut along the
    model's strut_lower -> top_mount."""
    simulation = sim.simulate(model, fz=[3990.0, 4000.0, 4010.0])
    R, t = _true_relative(simulation, "spindle")
    lift = (R @ spec.wheel_centre + t)[:, 2]
    step = lift[2] - lift[0]
    w = (Rotation.from_matrix(R[2]).as_rotvec() - Rotation.from_matrix(R[0]).as_rotvec()) / step
    h = model.hardpoints
    axis = (h["top_mount"] - h["strut_lower"]) / np.linalg.norm(h["top_mount"] - h["strut_lower"])
    return w, (t[2] - t[0]) / step, (h["top_mount"], axis)


@pytest.mark.parametrize("name", ["mcpherson", "double-wishbone"])
def test_the_bump_truncation_is_the_error_of_the_finite_steps(name, double_wishbone_wheel) -> None:
    """Against the instant bump geometry at the reference (the double wishbone's from its
    hardpoints alone, :func:`_linkage_twist`; the mcpherson's from its true poses at 4 kN +-10 N),
    noise-free: on the paper's 9 load cases (bump cases about 190 mm of wheel travel apart), and on
    two one-sided pairs (1 and 4 kN, 4 and 7 kN: a line, whose error is first order), each figure's
    error is 1/2 to 2 times its truncation estimate (measured: 0.67 to 1.11; on the mcpherson the
    estimate comes from the linkage of its joints taken as ideal, its bushings and top mount as
    ball joints, and the elastic motion differs). The noise part of the sigma alone would miss
    several figures by far. With 0.02 mm of noise, over 200 draws, the 95% error (1.96 sigma) holds
    the instant value in at least 95% of them less 3 binomial sigmas, and the sigma is tight: at
    most 3 times the root-mean-square error of the draws (the chords' bound it replaces was 1.3 to 70
    times the error)."""
    model = read_model(name)
    if name == "mcpherson":
        spec, upright = replace(model.suspension, **VEHICLE), "spindle"
        w, v, strut = _mcpherson_instant_bump(model, spec)
    else:
        spec, upright = replace(double_wishbone_wheel, **VEHICLE), "upright"
        (w, v), strut = _linkage_twist(model.hardpoints, spec.wheel_centre), None
    truth = {k: float(x) for k, x in bump_figures(w, v, spec, strut).items()}
    truth["roll"] = float(roll_centre(w, v, spec)["height_mm"])
    keys = [k for k in truth if math.isfinite(truth[k])]
    assert len(keys) == (12 if name == "mcpherson" else 11)  # no anti-squat on a front axle; no strut

    def figures(corner: SuspensionCharacteristics) -> dict[str, tuple[float, float, float]]:
        g, r = corner.bump_geometry, corner.roll_centre
        assert g is not None and r is not None
        assert "identified linkage" in g.source and "identified linkage" in r.source
        table = {k: (g.figures[k], g.sigma[k], g.truncation[k]) for k in BUMP_KEYS}
        return {**table, "roll": (r.height_mm, r.sigma_mm, r.truncation_mm)}

    missed = 0
    for fz in ([1000.0, 4000.0, 7000.0], [1000.0, 4000.0], [4000.0, 7000.0]):
        simulation = sim.simulate(model, fz=fz, rack=[-40.0, 0.0, 40.0])
        result = replace(simulation.truth, noise_mm=0.02)
        poses = corner_poses(simulation.measurement, ("chassis", upright))
        clean = figures(characteristics(result, poses, spec))
        for key in keys:
            value, sigma, truncation = clean[key]
            assert 0.5 * truncation <= abs(value - truth[key]) <= 2.0 * truncation, (fz, key)
            missed += abs(value - truth[key]) > 3.0 * math.sqrt(sigma**2 - truncation**2)
    assert missed >= 15
    simulation = sim.simulate(model, fz=[1000.0, 4000.0, 7000.0], rack=[-40.0, 0.0, 40.0])
    result = replace(simulation.truth, noise_mm=0.02)
    rng = np.random.default_rng(11)
    m, draws = simulation.measurement, 200
    rows = []
    for _ in range(draws):
        noisy = replace(m, points=m.points + rng.normal(scale=0.02, size=m.points.shape))
        drawn = figures(characteristics(result, corner_poses(noisy, ("chassis", upright)), spec))
        rows.append([(drawn[k][0] - truth[k], drawn[k][1]) for k in keys])
    error, sigma = np.moveaxis(np.array(rows), -1, 0)  # (draws, keys) each
    held = np.mean(np.abs(error) <= 1.96 * sigma, axis=0)
    assert held.min() >= 0.95 - 3.0 * math.sqrt(0.95 * 0.05 / draws)
    assert np.all(sigma.mean(axis=0) <= 3.0 * np.sqrt(np.mean(error**2, axis=0)))


def test_a_figure_the_bump_steps_cannot_bound_is_reported_not_determined(model) -> None:
    """A constructed bump motion of the spindle (its marks carried by it; 60 mm down and 50 mm up):
    the rotation vector ``(c s + a s^2, b s, 0)``, the wheel centre lifted by ``s`` and moved out by
    ``d s``, so that the fitted quadratic is exact. Its camber rate ``c`` is small beside ``a s``: the
    chords' slopes about X, ``c - 60 a`` and ``c + 50 a``, have opposite signs, and between them the
    front-view instant centre may be anywhere: not determined (no bound, no sigma, a note saying so
    and the remedy). The chords' bound is what counts when the joints do not hold the upright in a
    linkage: here the strut is left out of the result's joints. The side view turns at the fixed
    rate ``b`` and is bounded, as is the roll centre, whose ratio does not pass through the
    front-view centre's ``1 / w_x``."""
    simulation = sim.simulate(model, fz=[1000.0, 4000.0, 7000.0])
    m, spec = simulation.measurement, model.suspension
    c, a, b, d = 1e-5, 2e-6, -2e-4, 0.1
    travel = np.array([-60.0, 0.0, 50.0])
    phi = np.stack([c * travel + a * travel**2, b * travel, 0.0 * travel], axis=1)
    R = Rotation.from_rotvec(phi).as_matrix()
    t = spec.wheel_centre + np.stack([0 * travel, d * travel, travel], axis=1) - R @ spec.wheel_centre
    points = m.points.copy()
    k = m.part_index("spindle")
    points[:, k] = np.einsum("lij,mj->lmi", R, m.points[m.reference_index, k]) + t[:, None]
    joints = tuple(j for j in simulation.truth.joints if j.type != "strut")
    corner = _standalone(replace(simulation.truth, joints=joints), replace(m, points=points), spec)
    geometry, rolling = corner.bump_geometry, corner.roll_centre
    assert "no linkage: joints" in geometry.source and "do not leave the upright one motion" in rolling.source
    assert geometry is not None and rolling is not None
    np.testing.assert_allclose(corner.wheel_travel_mm, travel, atol=1e-9)
    front = [k for k in BUMP_KEYS if k.startswith("front_view")]
    for key in front:
        assert math.isfinite(geometry.figures[key]), key
        assert math.isnan(geometry.truncation[key]) and math.isnan(geometry.sigma[key]), key
        assert geometry.notes[key].startswith("not determined from these load cases"), key
        assert "closer to the reference" in geometry.notes[key]
    # the exact quadratic's derivative: the front-view centre of w = (c, b, 0), v = (0, d, 1) - w x W
    w = np.array([c, b, 0.0])
    v = np.array([0.0, d, 1.0]) - np.cross(w, spec.wheel_centre)
    assert geometry.figures["front_view_instant_centre_z_mm"] == pytest.approx(
        (v[1] + w[2] * PATCH[0]) / c, rel=1e-6
    )
    for key in ("side_view_instant_centre_x_mm", "half_track_change_mm_per_m"):
        assert math.isfinite(geometry.truncation[key]) and key not in geometry.notes, key
    assert math.isfinite(rolling.truncation_mm) and "not determined" not in rolling.source
    stream = io.StringIO()
    print_joint_table(replace(simulation.truth, suspension=corner), stream)
    assert "front-view swing arm" in stream.getvalue() and "not determined from these" in stream.getvalue()


def test_the_anti_figures_are_in_the_report_with_their_sigma(model) -> None:
    """With a car's data in the [suspension] table, identify gives anti-dive and anti-lift with a
    sigma, and the terminal table and the HTML report show them beside the other characteristics."""
    from hardpoints.report import report_html

    spec = replace(model.suspension, **VEHICLE)
    simulation = sim.simulate(
        model, fz=[1000.0, 4000.0, 7000.0], rack=[-40.0, 0.0, 40.0], noise_mm=0.02, seed=1
    )
    result = hp.identify(simulation.measurement, replace(simulation.mechanism, suspension=spec))
    geometry = result.suspension.bump_geometry if result.suspension is not None else None
    assert geometry is not None
    dive, sigma = geometry.figures["anti_dive_percent"], geometry.sigma["anti_dive_percent"]
    assert math.isfinite(dive) and 0.0 < sigma < abs(dive)
    stream = io.StringIO()
    print_joint_table(result, stream)
    assert f"anti-dive                       {dive:.4g} +- {sigma:.3g} % (1-sigma)" in stream.getvalue()
    page = report_html(result)
    assert f"<td>anti-dive</td><td class='num'>{dive:.4g}</td><td class='num'>{sigma:.3g}</td>" in page


# ---------------------------------------------------------------------------- frame
def test_a_cmm_set_up_otherwise_gives_the_same_characteristics_through_the_frame_entry(model) -> None:
    """The same corner measured in a CMM frame turned by 30 degrees and moved: with the frame entry
    that maps it back, identify gives the characteristics of the vehicle frame, to 1e-6."""
    simulation = sim.simulate(model, fz=[1000.0, 4000.0, 7000.0], rack=[-40.0, 0.0, 40.0])
    straight = hp.identify(simulation.measurement, simulation.mechanism).suspension
    cmm, in_cmm = _turned(simulation.measurement, model.suspension)
    text = "\n".join(in_cmm.to_toml(lambda v: f'"{v}"'))
    read_back = SuspensionSpec.from_dict(tomllib.loads(text)["suspension"])
    assert read_back.R_vehicle_cmm == pytest.approx(in_cmm.R_vehicle_cmm)
    mechanism = Mechanism(name="turned", joints=simulation.mechanism.joints, suspension=in_cmm)
    turned = hp.identify(cmm, mechanism).suspension
    assert turned is not None and straight is not None
    for key, value in straight.reference.items():
        assert turned.reference[key] == pytest.approx(value, abs=1e-6), key
    np.testing.assert_allclose(turned.camber_deg, straight.camber_deg, atol=1e-6)
    assert turned.roll_centre is not None and straight.roll_centre is not None
    assert turned.roll_centre.height_mm == pytest.approx(straight.roll_centre.height_mm, abs=1e-6)
    assert "frame entry" in turned.frame
    with pytest.raises(MechanismError, match="frame.rotation is not a rotation"):
        SuspensionSpec.from_dict(
            {"upright": "spindle", "wheel_centre": WHEEL, "spin_axis": [0, 1, 0], "tyre_radius": 300.0,
             "frame": {"rotation": [[1, 0, 0], [0, 1, 0], [0, 0, -1]]}}
        )  # fmt: skip
    with pytest.raises(MechanismError, match="frame: expected a table"):
        SuspensionSpec.from_dict(
            {"upright": "spindle", "wheel_centre": WHEEL, "spin_axis": [0, 1, 0], "tyre_radius": 300.0,
             "frame": {"origin": [0, 0, 0]}}
        )  # fmt: skip


# ---------------------------------------------------------------------- uncertainty
def _relabelled(measurement: hp.Measurement, labels: list[str]) -> hp.Measurement:
    m = measurement
    return hp.Measurement(m.points, tuple(labels), m.parts, m.marks, labels[m.reference_index], m.source)


def _turned(measurement: hp.Measurement, spec: SuspensionSpec):
    """The same marks in a CMM frame turned and moved, and the table with the frame entry back."""
    R_vc = Rotation.from_rotvec([0.1, -0.2, 0.5]).as_matrix()  # vehicle from CMM
    t_vc = np.array([1200.0, -300.0, 50.0])
    m = measurement
    cmm = hp.Measurement((m.points - t_vc) @ R_vc, m.load_cases, m.parts, m.marks, m.reference, m.source)
    in_cmm = replace(
        spec,
        wheel_centre=R_vc.T @ (spec.wheel_centre - t_vc),
        spin_axis=R_vc.T @ spec.spin_axis,
        contact_patch=R_vc.T @ (spec.ground_point - t_vc),
        tyre_radius=None,
        R_vehicle_cmm=R_vc,
        t_vehicle_cmm=t_vc,
    )
    return cmm, in_cmm


def _figures(result, measurement, spec) -> np.ndarray:
    """The six reference figures, the roll-centre height and the bump geometry (NaN without), from
    poses refitted here."""
    corner = _standalone(result, measurement, spec)
    height = np.nan if corner.roll_centre is None else corner.roll_centre.height_mm
    geometry = corner.bump_geometry
    bump = [np.nan if geometry is None else geometry.figures[k] for k in BUMP_KEYS]
    return np.array([corner.reference[k] for k in REFERENCE_KEYS] + [height] + bump)


def _sigmas(corner: SuspensionCharacteristics) -> np.ndarray:
    """The noise's part of the sigmas (the truncation's taken out of the quadrature, where the
    sigma counts it: not the default steer axis', whose truncation is a correction applied)."""

    def noise(sigma: float, truncation: float, counted: bool = True) -> float:
        return math.sqrt(sigma**2 - truncation**2) if counted else sigma

    rolling = corner.roll_centre
    height = np.nan if rolling is None else noise(rolling.sigma_mm, rolling.truncation_mm)
    counted = "in quadrature" in corner.sigma_source
    steer = [
        noise(corner.reference_sigma[k], corner.reference_truncation[k], counted) for k in REFERENCE_KEYS
    ]
    geometry = corner.bump_geometry
    bump = [
        np.nan if geometry is None else noise(geometry.sigma[k], geometry.truncation[k]) for k in BUMP_KEYS
    ]
    return np.array(steer + [height] + bump)


@pytest.mark.parametrize("case", ["rack travel", "no labels", "frame entry"])
def test_the_analytic_sigma_equals_central_differences_over_every_mark_coordinate(model, case) -> None:
    """On the noise-free mcpherson in the paper's 9 load cases, its inner tie-rod joint taken as a ball
    joint (:func:`_secant_only`: the steer axis from the measured motion of the steering cases, its
    sigma from the marks), the roll centre from the bump cases; or labels that give no inputs; or
    the marks in a turned CMM frame with a frame entry: the analytic
    1-sigma of each figure (its noise part: the truncation bound taken out of the quadrature; the
    anti figures with a car's data) against a second method, the poses refitted after moving each
    coordinate of each mark of the chassis and the upright by +-1e-4 mm (the former method), to 1e-6."""
    simulation = sim.simulate(model, fz=[1000.0, 4000.0, 7000.0], rack=[-40.0, 0.0, 40.0])
    measurement, spec = simulation.measurement, replace(model.suspension, **VEHICLE)
    if case == "no labels":
        measurement = _relabelled(
            measurement, [f"pose{chr(97 + k)}" for k in range(len(measurement.load_cases))]
        )
    elif case == "frame entry":
        measurement, spec = _turned(measurement, spec)
    noise = 0.02
    result = replace(
        _secant_only(simulation.truth),
        load_cases=measurement.load_cases,
        reference_load_case=measurement.reference,
        noise_mm=noise,
    )
    corner = _standalone(result, measurement, spec)
    if case == "no labels":  # grouped by the motion as with the labels
        assert "(within 5.78 mm: posed, posee, posef)" in corner.steer_axis_source
        assert corner.roll_centre is not None
    columns = [measurement.part_index(p) for p in ("chassis", spec.upright)]
    h = 1e-4
    gradient = []
    for index in np.ndindex(measurement.points[:, columns].shape):
        l, p, a, j = index
        moved = []
        for sign in (1.0, -1.0):
            points = measurement.points.copy()
            points[l, columns[p], a, j] += sign * h
            m = hp.Measurement(
                points, measurement.load_cases, measurement.parts, measurement.marks, measurement.reference
            )
            moved.append(_figures(result, m, spec))
        gradient.append((moved[0] - moved[1]) / (2 * h))
    expected = noise * np.sqrt(np.sum(np.square(gradient), axis=0))
    np.testing.assert_allclose(_sigmas(corner), expected, rtol=1e-6)


def test_the_analytic_sigma_is_the_scatter_of_noisy_copies(model) -> None:
    """Monte Carlo: 1000 copies of the noise-free marks with 0.02 mm of fresh Gaussian noise on every
    coordinate, each through the pose fits and the characteristics; each figure's sample standard
    deviation against the analytic 1-sigma at the noise-free marks (the steer axis from the measured
    motion: the inner tie-rod joint taken as a ball joint, :func:`_secant_only`). The sample deviation of 1000
    draws scatters by 1/sqrt(2 * 999) = 2.2% of itself: each must agree within 5 of those (11%)."""
    simulation = sim.simulate(model, fz=[1000.0, 4000.0, 7000.0], rack=[-40.0, 0.0, 40.0])
    measurement, spec, noise = simulation.measurement, replace(model.suspension, **VEHICLE), 0.02
    result = replace(_secant_only(simulation.truth), noise_mm=noise)
    sigma = _sigmas(_standalone(result, measurement, spec))
    rng = np.random.default_rng(7)
    draws = 1000
    shape = measurement.points.shape
    samples = np.array(
        [
            _figures(
                result,
                replace(measurement, points=measurement.points + rng.normal(scale=noise, size=shape)),
                spec,
            )
            for _ in range(draws)
        ]
    )
    ratio = samples.std(axis=0, ddof=1) / sigma
    tolerance = 5.0 / math.sqrt(2 * (draws - 1))
    absent = [k for k, s in zip(REFERENCE_KEYS + ("roll",) + BUMP_KEYS, sigma, strict=True) if np.isnan(s)]
    assert absent == ["anti_squat_percent"]  # a rear axle's figure, on a front corner
    np.testing.assert_allclose(ratio[np.isfinite(sigma)], 1.0, atol=tolerance)


def test_a_mark_the_screening_left_out_does_not_enter_the_characteristics(model) -> None:
    """A spindle mark moved by 3 mm in one steering load case: identify leaves it out of that case,
    and the characteristics (figures, sigmas, per-load-case angles) are those of the same data with
    that mark not measured there, to rounding; kept in (keep_outliers), it moves them far beyond."""
    simulation = sim.simulate(
        model, fz=[1000.0, 4000.0, 7000.0], rack=[-40.0, 0.0, 40.0], noise_mm=0.02, seed=2
    )
    m = simulation.measurement
    case, part, mark = m.load_cases.index("fz4000_rack40"), m.part_index("spindle"), 1
    bad = m.points.copy()
    bad[case, part, mark] += [3.0, -1.0, 2.0]
    planted = replace(m, points=bad)
    missing = bad.copy()
    missing[case, part, mark] = np.nan
    without = replace(m, points=missing)
    screened = hp.identify(planted, simulation.mechanism)
    assert {(o["part"], o["mark"], o["load_case"]) for o in screened.outliers} == {
        ("spindle", m.marks[part][mark], "fz4000_rack40")
    }
    clean = hp.identify(without, simulation.mechanism)
    kept = hp.identify(planted, simulation.mechanism, keep_outliers=True)
    a, b, c = screened.suspension, clean.suspension, kept.suspension
    assert a is not None and b is not None and c is not None
    np.testing.assert_allclose(_sigmas(a), _sigmas(b), rtol=1e-9)
    for key in REFERENCE_KEYS:
        assert a.reference[key] == pytest.approx(b.reference[key], abs=1e-9), key
    np.testing.assert_allclose(a.toe_deg, b.toe_deg, atol=1e-9)
    np.testing.assert_allclose(a.camber_deg, b.camber_deg, atol=1e-9)
    # the planted mark matters: kept in, the kingpin inclination moves by many of its sigmas
    kpi = "kingpin_inclination_deg"
    assert abs(c.reference[kpi] - b.reference[kpi]) > 5 * b.reference_sigma[kpi]


def test_docs_quote_what_suspension_check_prints():
    # docs/suspension.md's block is what examples/suspension_check.py prints (the simulator's exact
    # kinematics and fixed-seed noise): numbers within 1e-5 relative (the simulator's Newton
    # tolerance and the fits' rounding, below the 4 decimals shown: the mean 1-sigma of the side
    # view's instant centre, 5.3 m away, moved by 2e-6 relative when the maximum likelihood's sums
    # were taken in blocks of load cases), words exactly.
    import subprocess
    import sys
    from pathlib import Path

    from figures import assert_figures_agree, docs_block

    root = Path(__file__).resolve().parents[1]
    text = (root / "docs" / "suspension.md").read_text(encoding="utf-8")
    shown = docs_block(text, "suspension_check.py` prints")
    out = subprocess.run(
        [sys.executable, str(root / "examples" / "suspension_check.py")],
        capture_output=True,
        text=True,
        check=True,
    ).stdout
    assert_figures_agree(shown, out.rstrip("\n").splitlines(), rtol=1e-5)


def test_the_figure_of_the_docs_is_what_suspension_figure_draws(tmp_path):
    # docs/suspension.svg's labels (kingpin inclination, scrub, offset, caster, trail and the axis
    # ticks, as matplotlib's text comments) are those examples/suspension_figure.py draws now:
    # numbers within their printed half units (the noise-free identification, exact to ~1e-9).
    import re
    import subprocess
    import sys
    from pathlib import Path

    from figures import figures_agree

    root = Path(__file__).resolve().parents[1]
    out = tmp_path / "suspension.svg"
    subprocess.run(
        [sys.executable, str(root / "examples" / "suspension_figure.py"), "--output", str(out)],
        capture_output=True,
        check=True,
    )

    def labels(path: Path) -> list[str]:
        return re.findall(r"<!-- (.*?) -->", path.read_text(encoding="utf-8"))

    shown, drawn = labels(root / "docs" / "suspension.svg"), labels(out)
    assert any("scrub radius" in label for label in drawn)
    assert len(shown) == len(drawn)
    for a, b in zip(shown, drawn, strict=True):
        assert figures_agree(a, b, rtol=1e-6), f"\n{a}\n{b}"
