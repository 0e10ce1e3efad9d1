"""hardpoints against an independent engine: the pseudo-McPherson corner solved by Exudyn.

The data come from ``validation/exudyn_corner.py``: Exudyn's bodies, joints, bushings and static
solver, with nothing of hardpoints' simulator but the design numbers. The truth is read from
Exudyn's joint markers carried by its solved poses.

Needs Exudyn (``pip install exudyn``, in the ``test`` extra). Where it is missing the tests are
skipped with a message saying so; but when the environment variable ``CI`` is set (to anything
but ``""``, ``0`` or ``false``) they fail instead: CI must not pass without the independent check.
"""

from __future__ import annotations

import functools
import importlib.util
import os

import numpy as np
import pytest
from exudyn_corner import (
    IDEAL_JOINTS,
    JOINTS,
    grid_load_cases,
    measurement_of,
    mechanism,
    noisy,
    paper_load_cases,
    simulate_corner,
)

import hardpoints as hp

#: Noise draws per estimator: the whole file runs in about 25 s on one core (measured).
DRAWS = 300

#: CMM noise, 1-sigma per coordinate (mm).
NOISE_MM = 0.02

#: chi-square 95% quantiles, 3 degrees of freedom (a location).
CHI2_3_95 = 7.814727903251178

#: Rounding of a coordinate near 1 m (mm): a few units of the last place of 1000 mm.
ROUNDING_MM = 1e-12


def in_ci() -> bool:
    """True when the environment variable CI is set (to anything but "", "0" or "false")."""
    return os.environ.get("CI", "").strip().lower() not in ("", "0", "false")


@pytest.fixture(autouse=True)
def exudyn_installed() -> None:
    """Skip without Exudyn; fail instead under CI, where it must be installed."""
    if importlib.util.find_spec("exudyn") is None:
        reason = "Exudyn is not installed (pip install exudyn)"
        if in_ci():
            pytest.fail(f"{reason}; CI is set, so hardpoints must be checked against it", pytrace=False)
        pytest.skip(f"{reason}; hardpoints was not checked against an independent engine")


def _angle_deg(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.degrees(np.arccos(min(1.0, abs(float(a @ b)) / np.linalg.norm(a) / np.linalg.norm(b)))))


# ------------------------------------------------------------------------------ the engine itself
@pytest.mark.parametrize("cases", [paper_load_cases, grid_load_cases])
def test_exudyn_parts_are_rigid(cases):
    """Every distance between two marks of a part is the same in every load case (Exudyn's Euler
    parameters stay normalised to its Newton tolerance; the design gives the distances)."""
    corner = simulate_corner(cases())
    distance = np.linalg.norm(corner.points[:, :, :, None] - corner.points[:, :, None, :], axis=-1)
    assert np.abs(distance - distance[corner.reference_index]).max() < 1e-9


@pytest.mark.parametrize("cases", [paper_load_cases, grid_load_cases])
def test_exudyn_joints_hold(cases):
    """Each ball's centre is the same point in both its bodies, the rack's ball stays on the
    rack's line and moves along it by the rack travel, and the rods slide along the strut axis."""
    corner = simulate_corner(cases())
    assert corner.constraint_violation_mm < 1e-9
    for name in ("ball_front", "ball_rear", "tie_rod_outer", "tie_rod_inner"):
        truth = corner.truth[name]
        assert np.abs(truth.location - truth.other).max() < 1e-9
    inner = corner.truth["tie_rod_inner"].location
    design = np.array([-150.0, 335.0, 255.0])  # tie_rod_inner of mcpherson.toml
    np.testing.assert_allclose(inner - design, np.outer(corner.loads[:, 1], [0.0, 1.0, 0.0]), atol=1e-9)


def test_exudyn_loads_move_the_corner():
    """The corner really moves: the wheel rises with the tyre force, the rack steers the spindle,
    and the bushings deflect (their two centres apart) in proportion to their compliance."""
    corner = simulate_corner(paper_load_cases())
    marks = corner.points[:, corner.parts.index("spindle")]
    fz, _ = corner.loads.T
    spindle = marks.mean(axis=1)
    assert spindle[fz == 7000, 2].mean() - spindle[fz == 1000, 2].mean() > 150  # mm, about 30 N/mm
    across = marks[:, 0] - marks[:, 3]  # S1 - S4, mostly along X: its heading is the steer angle
    heading = np.degrees(np.arctan2(across[:, 1], across[:, 0]))
    assert np.ptp(heading[fz == 4000]) > 15  # degrees over the rack's +-40 mm
    gap = {n: np.linalg.norm(corner.truth[n].location - corner.truth[n].other, axis=1).max() for n in JOINTS}
    assert 0.1 < gap["bushing_rear"] < gap["bushing_front"]  # B compliant, A stiff


# ------------------------------------------------------------------------------ noise-free
@pytest.mark.parametrize("estimator", ["closed_form", "maximum_likelihood"])
@pytest.mark.parametrize("cases", [paper_load_cases, grid_load_cases])
def test_ideal_joints_are_found_without_noise(estimator, cases):
    """Every ideal joint at Exudyn's truth, within the data's error times the estimate's gain.

    Tolerance: Exudyn leaves its joints violated by ``v`` (under 1e-12 mm) and the coordinates
    carry rounding ``ROUNDING_MM``; an error ``e`` of the marks moves a joint by at most its gain,
    its 1-sigma per unit of mark noise (the first-order sigma at ``noise_mm=1``), times ``|e|``
    (and an axis by its angular sigma at ``noise_mm=1``, in rad).
    Allowed: 100 x gain x (v + rounding), a few 1e-9 mm for the tie-rod inner joint (gain 150)."""
    corner = simulate_corner(cases())
    ref = corner.reference_index
    measurement = measurement_of(corner)
    result = hp.identify(measurement, mechanism(IDEAL_JOINTS), estimator=estimator, noise_mm=1.0)
    for joint in result.joints:
        gain = float(joint.sigma_mm[0])
        tolerance = 100 * gain * (corner.constraint_violation_mm + ROUNDING_MM)
        truth = corner.truth[joint.name]
        assert np.linalg.norm(joint.location - truth.location[ref]) < tolerance, joint.name
        if truth.axis is not None:
            axis_gain = np.radians(joint.axis_sigma_deg)  # rad per mm of mark noise
            axis_tolerance = 100 * axis_gain * (corner.constraint_violation_mm + ROUNDING_MM)
            assert np.radians(_angle_deg(joint.axis, truth.axis[ref])) < axis_tolerance, joint.name


# ------------------------------------------------------------------------------ CMM noise
@functools.lru_cache(maxsize=2)
def _draws(estimator: str) -> dict[str, dict[str, np.ndarray]]:
    """Per joint over DRAWS noise draws (0.02 mm, the paper's 9 load cases, the noise estimated
    from the pose fits as a user would): error (D, 3), covariance (D, 3, 3), axis angle and cone
    (D,), error_95_mm (D,) and axis_error_95_deg (D,)."""
    corner = simulate_corner(paper_load_cases())
    ref = corner.reference_index
    joints = IDEAL_JOINTS if estimator == "maximum_likelihood" else tuple(JOINTS)
    mech = mechanism(joints)
    rng = np.random.default_rng(20270)
    rows: dict[str, dict[str, list]] = {name: {} for name in joints}
    for _ in range(DRAWS):
        result = hp.identify(
            measurement_of(corner, noisy(corner.points, NOISE_MM, rng)), mech, estimator=estimator
        )
        for joint in result.joints:
            truth, row = corner.truth[joint.name], rows[joint.name]
            row.setdefault("error", []).append(joint.location - truth.location[ref])
            row.setdefault("covariance", []).append(joint.covariance_mm2)
            row.setdefault("error_95", []).append(joint.error_95_mm)
            if truth.axis is not None:
                row.setdefault("angle", []).append(_angle_deg(joint.axis, truth.axis[ref]))
                row.setdefault("cone", []).append(joint.uncertainty.axis_cone_95_deg)
                row.setdefault("axis_error_95", []).append(joint.axis_error_95_deg)
    return {name: {k: np.array(v, float) for k, v in row.items()} for name, row in rows.items()}


def _inside(row: dict[str, np.ndarray]) -> np.ndarray:
    """(D,) bool: the truth inside the draw's 95% ellipsoid."""
    e = row["error"]
    return np.einsum("di,di->d", e, np.linalg.solve(row["covariance"], e[..., None])[..., 0]) <= CHI2_3_95


@pytest.mark.parametrize("estimator", ["closed_form", "maximum_likelihood"])
@pytest.mark.parametrize("name", IDEAL_JOINTS)
def test_95_percent_regions_of_ideal_joints_cover_exudyns_truth(estimator, name):
    """The 95% ellipsoid (and, for the rack joint, the 95% cone of the rack axis) holds Exudyn's
    truth in a share of the draws that a binomial test cannot tell from 95% at 1e-3 (for 300
    draws: 272 to 295)."""
    from scipy.stats import binomtest

    row = _draws(estimator)[name]
    inside = int(_inside(row).sum())
    assert binomtest(inside, DRAWS, 0.95).pvalue > 1e-3, f"{name}: {inside} of {DRAWS}"
    if "angle" in row:
        inside = int((row["angle"] <= row["cone"]).sum())
        assert binomtest(inside, DRAWS, 0.95).pvalue > 1e-3, f"{name} axis: {inside} of {DRAWS}"


@pytest.mark.parametrize("name", IDEAL_JOINTS)
def test_maximum_likelihood_error_is_its_cramer_rao_bound(name):
    """Over the draws the ML's RMSE is its predicted sigma, ``sqrt(mean tr C)``.

    For an efficient estimator the squared error ``|e|^2`` has mean ``tr C`` and variance
    ``2 tr(C^2)``: the RMSE over N draws is off its bound by a relative standard deviation of about
    ``sqrt(tr(C^2) / (2 N)) / tr(C)``, 0.041 at N = 300 for the tie-rod inner joint (whose C is
    one long axis), 0.024 for an isotropic C. Allowed: 4 of those (a false alarm 6e-5 per joint)."""
    row = _draws("maximum_likelihood")[name]
    cov = row["covariance"].mean(axis=0)
    rmse = np.sqrt(np.mean(np.sum(row["error"] ** 2, axis=1)))
    predicted = np.sqrt(np.trace(cov))
    relative_sd = np.sqrt(np.trace(cov @ cov) / (2 * DRAWS)) / np.trace(cov)
    assert abs(rmse / predicted - 1.0) <= 4 * relative_sd, f"RMSE {rmse:.4g} vs {predicted:.4g} mm"


# ------------------------------------------------------------------------------ elastic joints
@pytest.mark.parametrize("name", ["bushing_front", "bushing_rear", "strut"])
def test_elastic_joint_error_is_model_error_and_its_bound_says_so(name):
    """A bushing centre, or the strut's top mount, is off Exudyn's truth by more than the noise can
    explain (the noise-only 95% ellipsoid misses the truth in most draws: the error is model
    error), and the result says so: the truth lies within its own ``error_95_mm`` (which adds the
    model-error bound ``systematic_mm``) in at least 90% of the draws, the level its factor was
    calibrated to, beyond binomial doubt at 1e-3 (for 300 draws: 257 or more)."""
    from scipy.stats import binomtest

    row = _draws("closed_form")[name]
    error = np.linalg.norm(row["error"], axis=1)
    assert _inside(row).mean() < 0.8
    inside = int((error <= row["error_95"]).sum())
    assert binomtest(inside, DRAWS, 0.90, alternative="less").pvalue > 1e-3, f"{inside} of {DRAWS}"
    if "angle" in row:
        inside = int((row["angle"] <= row["axis_error_95"]).sum())
        assert binomtest(inside, DRAWS, 0.90, alternative="less").pvalue > 1e-3, f"axis: {inside} of {DRAWS}"


@pytest.mark.parametrize("scale", [0.3, 1.0, 3.0])
@pytest.mark.parametrize("cases", [paper_load_cases, grid_load_cases])
def test_elastic_joints_lie_within_their_bound_without_noise(scale, cases):
    """With every bushing (and the top mount) 0.3 to 3 times as stiff, noise-free, each elastic
    location is within its ``error_95_mm`` of Exudyn's truth, and is flagged as elastic in its
    notes. (The strut axis at 0.3x is not: see the next test.)"""
    corner = simulate_corner(cases(), bushing_scale=scale)
    ref = corner.reference_index
    result = hp.identify(measurement_of(corner), mechanism(), noise_mm=NOISE_MM)
    for name in ("bushing_front", "bushing_rear", "strut"):
        joint = result.joint(name)
        assert np.linalg.norm(joint.location - corner.truth[name].location[ref]) <= joint.error_95_mm, name
        assert any("elastic" in note for note in joint.notes), name
    strut = result.joint("strut")
    if scale >= 1.0:
        assert _angle_deg(strut.axis, corner.truth["strut"].axis[ref]) <= strut.axis_error_95_deg


@pytest.mark.xfail(strict=True, reason="finding: the strut axis bound does not hold for a soft top mount")
@pytest.mark.parametrize("cases", [paper_load_cases, grid_load_cases])
def test_strut_axis_lies_within_its_bound_with_a_soft_top_mount(cases):
    """With the top mount (and the bushings) at 0.3x, noise-free, the strut axis is 0.36 degree off
    Exudyn's truth beside an ``axis_error_95_deg`` of 0.31 degree: the bound, calibrated on
    hardpoints' own simulator, is short here. Strict: when the bound is fixed this test passes and
    the mark must go."""
    corner = simulate_corner(cases(), bushing_scale=0.3)
    ref = corner.reference_index
    strut = hp.identify(measurement_of(corner), mechanism(["strut"]), noise_mm=NOISE_MM).joint("strut")
    assert _angle_deg(strut.axis, corner.truth["strut"].axis[ref]) <= strut.axis_error_95_deg
