"""The uncertainty is honest and exact: the first-order covariance equals finite differences through
the whole pipeline, the 95% regions (location ellipsoids and axis cones) hold the truth 95% of the
time for every joint type (at 9 and at 2000 load cases), and the Monte Carlo check goes through the
estimator's own solver. These are the closed form's (``hardpoints.uncertainty``): its tests name
``estimator="closed_form"``; the maximum likelihood's are in tests/joints/test_likelihood.py."""

import numpy as np
import pytest

import hardpoints as hp
from hardpoints.joints import JOINT_TYPES
from hardpoints.kinematics import relative_motion
from hardpoints.pipeline import fit_part_poses, joint_problem
from hardpoints.result import CHI2_95
from hardpoints.testing import two_part_scene
from hardpoints.uncertainty import (
    DEFLECTION_Z,
    joint_sensitivities,
    monte_carlo_poses,
    residual_noise_mm2,
    systematic_bound,
)

NOISE = 0.025
TYPES = list(JOINT_TYPES)

#: The estimator these tests are about (the default is the maximum likelihood).
CLOSED = "closed_form"


def _outputs(params):
    return np.concatenate([v for v in (params.location, params.axis, params.axis2) if v is not None], axis=-1)


def _truth_point(kind, truth, measurement):
    """The true counterpart of the reported location: for an axis, its point nearest the
    centroid of both parts' reference marks, the point identify reports."""
    if JOINT_TYPES[kind].location_on_axis:
        u = truth["axis"]
        centroid = measurement.points[measurement.reference_index].reshape(-1, 3).mean(axis=0)
        return truth["location"] + ((centroid - truth["location"]) @ u) * u
    return truth["location"]


@pytest.mark.parametrize("kind", TYPES)
def test_first_order_covariance_equals_finite_differences_through_the_pipeline(kind):
    # The second method: move every mark coordinate (reference marks included) by +-h, refit the
    # poses, the relative motion and the joint (its own solver, from the nominal), and take
    # sigma^2 G G^T of the central differences. Exact to first order; O(L^2) work, so 9 cases.
    m, mechanism, _ = two_part_scene(kind, np.random.default_rng(300), noise_mm=NOISE)
    joint = hp.identify(m, mechanism, noise_mm=NOISE, estimator=CLOSED).joints[0]
    spec, parts = mechanism.joints[0], mechanism.parts
    fit = fit_part_poses(m, parts, [])
    motion, context = joint_problem(spec, m, fit, parts, NOISE)
    kind_ = JOINT_TYPES[kind]
    nominal = kind_.estimate(motion, context).params
    h = 1e-4
    columns = []
    for index in np.ndindex(m.points.shape):
        if not np.isfinite(m.points[index]):
            continue
        ends = []
        for step in (h, -h):
            points = m.points.copy()
            points[index] += step
            moved = hp.Measurement(points, m.load_cases, m.parts, m.marks, m.reference)
            motion_, _ = joint_problem(spec, moved, fit_part_poses(moved, parts, []), parts, NOISE)
            ends.append(
                _outputs(kind_.solve(motion_.R_1_2[None], motion_.t_1_2[None], context, start=nominal))[0]
            )
        columns.append((ends[0] - ends[1]) / (2 * h))
    G = np.array(columns)
    cov = NOISE**2 * G.T @ G
    k = 0
    if kind_.has_location:
        assert np.abs(joint.covariance_mm2 - cov[:3, :3]).max() < 1e-3 * np.abs(cov[:3, :3]).max()
        k = 3
    if kind_.has_axis:
        E = _tangent(joint.axis)
        variances = np.linalg.eigvalsh(E.T @ cov[k : k + 3, k : k + 3] @ E)
        assert joint.uncertainty.axis_sigma_deg == pytest.approx(
            np.degrees(np.sqrt(variances.sum())), rel=1e-3
        )


def _tangent(u):
    from hardpoints.geometry import tangent_bases

    return tangent_bases(np.asarray(u))


def _sampled_cone_deg(axes, truth):
    """The 95% cone of the sampled ``axes`` (K, 3) around ``truth`` by the rule identify uses:
    sqrt(chi2_2(0.95)) times the larger sigma of their two tilts, from the sample's covariance."""
    axes = axes * np.sign(axes @ truth)[:, None]
    tilts = axes @ _tangent(truth)  # (K, 2), rad to first order
    return float(np.degrees(np.sqrt(CHI2_95[2] * np.linalg.eigvalsh(np.cov(tilts.T)).max())))


def _angle_deg(u, v):
    """Angle between two lines (a line has no sign), degrees."""
    return np.degrees(np.arccos(min(1.0, abs(float(np.dot(u, v)) / np.linalg.norm(u) / np.linalg.norm(v)))))


@pytest.mark.parametrize("kind", TYPES)
def test_95_percent_regions_hold_the_truth_95_percent_of_the_time(kind):
    # Every region identify reports: the location's 95% ellipsoid holds the true point 95% of the
    # time; each axis's 95% cone, the circular cone around the 95% ellipse of its two tilts
    # (half-angle sqrt(chi2_2(0.95)) times the larger tilt sigma), holds the true axis at least
    # 95% of the time (up to 98.6% when one tilt dominates), and is no wider than that rule gives
    # from the spread of the axes found over the draws.
    base, mechanism, truth = two_part_scene(kind, np.random.default_rng(100))
    kind_ = JOINT_TYPES[kind]
    rng = np.random.default_rng(200)
    draws = 500
    inside = {"location": 0, "axis": 0, "axis2": 0}
    axes, cones = {"axis": [], "axis2": []}, {"axis": [], "axis2": []}
    for _ in range(draws):
        points = base.points + rng.normal(scale=NOISE, size=base.points.shape)
        noisy = hp.Measurement(points, base.load_cases, base.parts, base.marks)
        joint = hp.identify(noisy, mechanism, noise_mm=NOISE, estimator=CLOSED).joints[0]
        if kind_.has_location:
            d = joint.location - _truth_point(kind, truth, noisy)
            inside["location"] += d @ np.linalg.solve(joint.covariance_mm2, d) <= CHI2_95[3]
        for name in ("axis", "axis2"):
            if getattr(kind_, f"has_{name}"):
                axes[name].append(getattr(joint, name))
                cones[name].append(getattr(joint.uncertainty, f"{name}_cone_95_deg"))
                inside[name] += _angle_deg(axes[name][-1], truth[name]) <= cones[name][-1]
    if kind_.has_location:
        assert 0.93 <= inside["location"] / draws <= 0.97, inside
    for name in ("axis", "axis2"):
        if getattr(kind_, f"has_{name}"):
            assert inside[name] / draws >= 0.93, inside
            sampled = _sampled_cone_deg(np.array(axes[name]), truth[name])
            assert np.median(cones[name]) == pytest.approx(sampled, rel=0.1)


@pytest.mark.parametrize("kind", TYPES)
def test_95_percent_regions_hold_the_truth_at_2000_load_cases(kind):
    # A long sweep (relative rotations up to 10 degrees, as a suspension arm turns over its travel):
    # the covariance of one noisy measurement, and 600 fresh noisy copies of it re-solved in a
    # batch (the estimator's own solver, from the nominal): the truth must lie inside the 95%
    # ellipsoid 95% of the time, and inside each axis's 95% cone at least 95% of the time, the cone
    # no wider than the spread of the axes found gives (as at 9 load cases). (With rotations of
    # 3 degrees only, the least-squares estimators' errors-in-variables bias, which does not shrink
    # with the number of load cases, is 0.4 of the 1-sigma at 2000 load cases and the coverage falls
    # to about 90%: see docs/design.md.)
    base, mechanism, truth = two_part_scene(kind, np.random.default_rng(7), n_cases=2000, max_angle_deg=10.0)
    rng = np.random.default_rng(8)
    noisy = hp.Measurement(
        base.points + rng.normal(scale=NOISE, size=base.points.shape), base.load_cases, base.parts, base.marks
    )
    joint = hp.identify(noisy, mechanism, noise_mm=NOISE, estimator=CLOSED).joints[0]
    spec, parts = mechanism.joints[0], mechanism.parts
    fit = fit_part_poses(base, parts, [])
    motion, context = joint_problem(spec, base, fit, parts, NOISE)
    kind_ = JOINT_TYPES[kind]
    nominal = kind_.estimate(motion, context).params
    points = base.points[:, [base.part_index(p) for p in parts]]
    used = np.isfinite(points).all(axis=-1)
    C_inv = np.linalg.inv(joint.covariance_mm2) if kind_.has_location else None
    inside = {"location": 0, "axis": 0, "axis2": 0}
    axes, total = {"axis": [], "axis2": []}, 0
    for _ in range(3):
        R, t = monte_carlo_poses(points, used, base.reference_index, NOISE, 200, rng)
        R_1_2, t_1_2 = relative_motion(R[:, :, 0], t[:, :, 0], R[:, :, 1], t[:, :, 1])
        found = kind_.solve(R_1_2, t_1_2, context, start=nominal)
        total += len(R_1_2)
        if kind_.has_location:
            d = found.location - _truth_point(kind, truth, base)
            inside["location"] += int((np.einsum("ki,ij,kj->k", d, C_inv, d) <= CHI2_95[3]).sum())
        for name in ("axis", "axis2"):
            if getattr(kind_, f"has_{name}"):
                cone = getattr(joint.uncertainty, f"{name}_cone_95_deg")
                axes[name].append(getattr(found, name))
                inside[name] += sum(_angle_deg(u, truth[name]) <= cone for u in axes[name][-1])
    if kind_.has_location:
        assert 0.93 <= inside["location"] / total <= 0.97, inside
    for name in ("axis", "axis2"):
        if getattr(kind_, f"has_{name}"):
            assert inside[name] / total >= 0.93, inside
            sampled = _sampled_cone_deg(np.concatenate(axes[name]), truth[name])
            assert getattr(joint.uncertainty, f"{name}_cone_95_deg") == pytest.approx(sampled, rel=0.1)


@pytest.mark.parametrize("kind", TYPES)
def test_first_order_and_monte_carlo_agree_within_10_percent(kind):
    measurement, mechanism, _ = two_part_scene(kind, np.random.default_rng(300), noise_mm=NOISE)
    joint = hp.identify(
        measurement, mechanism, noise_mm=NOISE, estimator=CLOSED, monte_carlo=3000, seed=1
    ).joints[0]
    assert joint.monte_carlo.method == "monte_carlo" and joint.monte_carlo.draws == 3000
    if joint.location is not None:
        first = np.sqrt(np.linalg.eigvalsh(joint.covariance_mm2))
        sampled = np.sqrt(np.linalg.eigvalsh(joint.monte_carlo.covariance_mm2))
        assert np.allclose(sampled, first, rtol=0.10), (first, sampled)
    if joint.axis is not None:
        assert joint.monte_carlo.axis_sigma_deg == pytest.approx(joint.axis_sigma_deg, rel=0.10)


@pytest.mark.parametrize("seed", [0, 8, 9])
@pytest.mark.parametrize("kind", TYPES)
def test_a_monte_carlo_draw_without_noise_reproduces_the_nominal(kind, seed):
    # The nominal estimate and the Monte Carlo draws go through one solver: a draw of the same
    # data (no noise), started at the nominal, lands on it. The solvers stop when a step lowers
    # the cost by less than 1e-15 of it, so along a weakly determined direction (the sphere-on-line
    # types' centre along the line) they stop within about sqrt(1e-15 x dof) ~ 2e-7 of the
    # estimate's own 1-sigma from the minimum, not at its last bit: a draw may move that far, a
    # thousandth of the Monte Carlo's sampling error and far below its noise.
    measurement, mechanism, _ = two_part_scene(kind, np.random.default_rng(seed), noise_mm=NOISE)
    spec, parts = mechanism.joints[0], mechanism.parts
    fit = fit_part_poses(measurement, parts, [])
    motion, context = joint_problem(spec, measurement, fit, parts, NOISE)
    kind_ = JOINT_TYPES[kind]
    nominal = kind_.estimate(motion, context).params
    twice = np.repeat(motion.R_1_2[None], 2, axis=0), np.repeat(motion.t_1_2[None], 2, axis=0)
    again = kind_.solve(*twice, context, start=nominal)
    joint = hp.identify(measurement, mechanism, noise_mm=NOISE, estimator=CLOSED).joints[0]
    if nominal.location is not None:
        sigma_mm = np.sqrt(np.linalg.eigvalsh(joint.covariance_mm2).max())
        assert np.abs(again.location - nominal.location).max() <= 1e-6 * sigma_mm
    for name in ("axis", "axis2"):
        if getattr(nominal, name) is not None:
            turned = np.linalg.norm(getattr(again, name) - getattr(nominal, name), axis=-1)
            assert turned.max() <= 1e-6 * np.radians(joint.axis_sigma_deg)


def test_uncertainty_can_be_left_out_and_the_result_says_so():
    measurement, mechanism, _ = two_part_scene("revolute", np.random.default_rng(5), noise_mm=NOISE)
    result = hp.identify(measurement, mechanism, uncertainty="none")
    assert result.uncertainty_method == "none" and result.joints[0].uncertainty is None
    assert any("uncertainty was not computed" in w for w in result.warnings)
    with pytest.raises(hp.IdentificationError, match="unknown uncertainty 'fast'"):
        hp.identify(measurement, mechanism, uncertainty="fast")


def test_noise_free_data_give_a_vanishing_uncertainty():
    measurement, mechanism, _ = two_part_scene("spherical", np.random.default_rng(6))
    joint = hp.identify(measurement, mechanism).joints[0]
    assert 0 < joint.sigma_mm[0] < 1e-4  # scaled by the 1e-6 mm noise floor


def test_monte_carlo_needs_two_draws():
    measurement, mechanism, _ = two_part_scene("spherical", np.random.default_rng(6))
    with pytest.raises(
        hp.IdentificationError, match="monte_carlo = 1: give 0 .no Monte Carlo check. or at least 2 draws"
    ):
        hp.identify(measurement, mechanism, monte_carlo=1)


# ------------------------------------------------------------------ systematic error of elastic joints
def _deflected(kind, rng, size_mm, noise_mm=1e-9):
    """An exact two-part motion whose S2 point at the true centre is displaced by a random
    deflection of rms ``size_mm`` per moving load case: (motion, context, truth, deflections).
    The context states a mark noise of ``noise_mm`` (the data have none)."""
    m, mechanism, truth = two_part_scene(kind, rng)
    parts = mechanism.parts
    fit = fit_part_poses(m, parts, [])
    motion, context = joint_problem(mechanism.joints[0], m, fit, parts, noise_mm)
    d = rng.normal(scale=size_mm / np.sqrt(3), size=motion.t_1_2.shape)
    d[motion.reference] = 0.0
    moved = type(motion)(motion.R_1_2, motion.t_1_2 + d, motion.load_cases, motion.reference)
    return moved, context, truth, d


def test_systematic_bound_of_a_bushing_is_the_worst_case_shift_a_deflection_of_the_residual_size_causes():
    # The least-moving point is linear in the data: a deflection d moves it by exactly
    # -(M^T M)^-1 M^T d, M the stacked (R_l - I), whose largest gain is 1 / s_min(M). The bound
    # is kappa * rho_d / s_min(M), computed here independently of the code's sensitivities; with a
    # stated noise of 1e-9 mm beside a 0.2 mm deflection the deflection's part rho_d is the
    # residual norm itself (to 1e-8).
    kind = JOINT_TYPES["elastic"]
    motion, context, truth, d = _deflected("elastic", np.random.default_rng(5), 0.2)
    estimate = kind.estimate(motion, context)
    M = (motion.R_1_2[motion.moving] - np.eye(3)).reshape(-1, 3)
    shift = -np.linalg.lstsq(M, d[motion.moving].reshape(-1), rcond=None)[0]
    np.testing.assert_allclose(estimate.location - truth["location"], shift, atol=1e-9)
    residual = np.linalg.norm(d[motion.moving].reshape(-1) + M @ shift)
    location, axis = systematic_bound(kind, estimate, motion, context)
    s_min = np.linalg.svd(M, compute_uv=False)[-1]
    assert axis is None
    assert location == pytest.approx(kind.compliance.location_factor * residual / s_min, rel=1e-7)
    # and it scales with the deflection
    motion2 = type(motion)(motion.R_1_2, motion.t_1_2 + d, motion.load_cases, motion.reference)
    twice, _ = systematic_bound(kind, kind.estimate(motion2, context), motion2, context)
    assert twice == pytest.approx(2 * location, rel=1e-6)


def test_systematic_bound_of_noise_free_bushing_data_is_the_deflection_a_stated_noise_can_hide():
    # Noise-free data, a noise of 0.02 mm stated: rho = 0, and the bound is its floor,
    # kappa * sqrt(z sqrt(2 / nu) E_n) / s_min(M). E_n from linear regression, not from the code's
    # sensitivities: the residual is (I - H) delta, H the hat matrix of the stacked M = (R_l - I),
    # delta the stacked displacements of the S2 point at the centre, half of whose covariance
    # (the load case's marks) is independent between load cases and half (the reference marks)
    # shared by all of them; so E_n = tr((I - H) Cov(delta)) and nu = 3 L' - 3.
    kind = JOINT_TYPES["elastic"]
    m, mechanism, _ = two_part_scene("elastic", np.random.default_rng(5))
    parts = mechanism.parts
    motion, context = joint_problem(mechanism.joints[0], m, fit_part_poses(m, parts, []), parts, 0.02)
    estimate = kind.estimate(motion, context)
    assert np.sqrt(np.nansum(estimate.residuals_mm**2)) < 1e-9
    M = (motion.R_1_2[motion.moving] - np.eye(3)).reshape(-1, 3)
    n = len(M)
    H = M @ np.linalg.solve(M.T @ M, M.T)
    half = 0.5 * context.point_covariance(estimate.location)
    cov = np.kron(np.eye(n // 3), half) + np.kron(np.ones((n // 3, n // 3)), half)
    noise = np.trace((np.eye(n) - H) @ cov)
    floor = np.sqrt(DEFLECTION_Z * np.sqrt(2.0 / (n - 3)) * noise)
    s_min = np.linalg.svd(M, compute_uv=False)[-1]
    location, _ = systematic_bound(kind, estimate, motion, context)
    assert location == pytest.approx(kind.compliance.location_factor * floor / s_min, rel=1e-9)
    # the floor is proportional to the stated noise
    _, context_2 = joint_problem(mechanism.joints[0], m, fit_part_poses(m, parts, []), parts, 0.04)
    assert systematic_bound(kind, estimate, motion, context_2)[0] == pytest.approx(2 * location, rel=1e-9)


def test_systematic_bound_of_a_strut_bounds_the_first_order_effect_of_any_deflection():
    # For a strut (a sphere on a line) the bound's gain is the largest singular value of the
    # location's (axis's) response to a translation of S2 per load case: no deflection of a given
    # size moves the estimate more, to first order. Checked on 200 random small deflections.
    kind = JOINT_TYPES["strut"]
    rng = np.random.default_rng(6)
    m, mechanism, truth = two_part_scene("strut", rng)
    parts = mechanism.parts
    fit = fit_part_poses(m, parts, [])
    motion, context = joint_problem(mechanism.joints[0], m, fit, parts, 1e-9)
    exact = kind.estimate(motion, context)
    # noise-free data: only the floor (the deflection the stated noise can hide), which vanishes
    # with the noise and is proportional to it (rho = 0: rho_d = sqrt(z sd), sd proportional to E_n)
    floor_location, floor_axis = systematic_bound(kind, exact, motion, context)
    assert floor_location == pytest.approx(0.0, abs=1e-6)
    _, context_3 = joint_problem(mechanism.joints[0], m, fit, parts, 1e-3)
    location_3, axis_3 = systematic_bound(kind, exact, motion, context_3)
    assert location_3 == pytest.approx(1e6 * floor_location, rel=1e-6)
    assert axis_3 == pytest.approx(1e6 * floor_axis, rel=1e-6)
    # gains from a deflected copy whose residual norm is known (rho_d = rho at a 1e-9 mm noise)
    deflected, context, _, d = _deflected("strut", np.random.default_rng(6), 0.05)
    estimate = kind.estimate(deflected, context)
    rho = np.sqrt(np.nansum(estimate.residuals_mm[deflected.moving] ** 2))
    location, axis = systematic_bound(kind, estimate, deflected, context)
    gain_location = location / (kind.compliance.location_factor * rho)
    gain_axis = np.radians(axis) / (kind.compliance.axis_factor * rho)
    R = np.broadcast_to(motion.R_1_2, (200, *motion.R_1_2.shape))
    h = 1e-4
    D = rng.normal(size=(200, *motion.t_1_2.shape))
    D[:, motion.reference] = 0.0
    D *= h / np.linalg.norm(D.reshape(200, -1), axis=1)[:, None, None]
    moved = kind.solve(R, motion.t_1_2 + D, context, start=exact.params)
    shift = np.linalg.norm(moved.location - exact.location, axis=1) / h
    tilt = np.linalg.norm(moved.axis - exact.axis, axis=1) / h
    assert shift.max() <= gain_location * 1.01 and shift.max() >= 0.3 * gain_location
    assert tilt.max() <= gain_axis * 1.01 and tilt.max() >= 0.3 * gain_axis


def test_identify_reports_the_systematic_bound_summed_on_the_way_as_computed_alone():
    # identify sums the sensitivities' Gram matrix inside first_order; systematic_bound alone
    # computes the sensitivities again: the same numbers. Not computed with uncertainty="none".
    for kind in ("elastic", "strut"):
        m, mechanism, _ = two_part_scene(kind, np.random.default_rng(8), noise_mm=NOISE)
        joint = hp.identify(m, mechanism, noise_mm=NOISE).joints[0]
        parts = mechanism.parts
        motion, context = joint_problem(mechanism.joints[0], m, fit_part_poses(m, parts, []), parts, NOISE)
        estimate = JOINT_TYPES[kind].estimate(motion, context)
        location, axis = systematic_bound(JOINT_TYPES[kind], estimate, motion, context)
        assert joint.systematic_mm == pytest.approx(location, rel=1e-9)
        assert (joint.axis_systematic_deg is None) == (axis is None)
        if axis is not None:
            assert joint.axis_systematic_deg == pytest.approx(axis, rel=1e-9)
        plain = hp.identify(m, mechanism, noise_mm=NOISE, uncertainty="none").joints[0]
        assert plain.systematic_mm is None and plain.error_95_mm is None


def test_ideal_joints_have_no_systematic_bound_and_their_95_error_is_the_largest_semi_axis():
    m, mechanism, _ = two_part_scene("spherical", np.random.default_rng(7), noise_mm=NOISE)
    joint = hp.identify(m, mechanism, noise_mm=NOISE).joints[0]
    assert joint.systematic_mm is None and joint.axis_systematic_deg is None
    assert joint.error_95_mm == pytest.approx(max(joint.ellipsoid_95["semi_axes_mm"]), rel=1e-12)


def _elastic_bounds_script():
    """examples/elastic_bounds.py, imported as a module."""
    import importlib.util
    import sys
    from pathlib import Path

    path = Path(__file__).resolve().parents[1] / "examples" / "elastic_bounds.py"
    spec = importlib.util.spec_from_file_location("elastic_bounds", path)
    script = importlib.util.module_from_spec(spec)
    sys.modules["elastic_bounds"] = script  # its dataclass looks itself up there
    spec.loader.exec_module(script)
    return script


def test_the_largest_factor_the_median_aim_allows_is_the_ratio_over_the_median_need():
    # Without a noise part, bound / error = kappa raw / error, whose median is at most 3 exactly
    # when kappa <= 3 / median(raw / error): errors 1 to 5 of raw bounds 1 (median raw / error
    # 1/3) allow 9.0; halving every raw bound doubles it. A noise part alone 4 times the error
    # leaves no factor at all; one of 2 times the error leaves hypot(kappa / 3, 2) <= 3 at the
    # median draw, kappa <= 3 sqrt(5), on the 0.05 grid 6.7.
    script = _elastic_bounds_script()
    error, raw, none = np.arange(1.0, 6.0), np.ones(5), np.zeros(5)
    assert script.kappa_for_median(error, none, raw, 3.0) == 9.0
    assert script.kappa_for_median(error, none, 0.5 * raw, 3.0) == 18.0
    assert script.kappa_for_median(error, 4.0 * error, raw, 3.0) == 0.0
    assert script.kappa_for_median(error, 2.0 * error, raw, 3.0) == pytest.approx(
        np.floor(20 * 3 * np.sqrt(5)) / 20
    )


def test_error_95_of_bushings_and_the_strut_holds_the_truth_on_the_simulator_as_the_readme_says():
    # The promise of issue 11: over bushing stiffnesses 0.3x to 3x, six load protocols, four
    # noise levels and both bushing laws (examples/elastic_bounds.py, on draws other than those
    # the factors were calibrated on), the true centre lies within error_95_mm of the location in
    # at least 90% of the draws (asserted: 85% of 120, which a true 92% misses by chance 2% of the
    # time), the true strut axis within axis_error_95_deg; the bound stays useful (median bound /
    # error); and the README quotes these figures.
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    script = _elastic_bounds_script()
    draws = script.evaluate(120, seed=2)
    for name, _, _ in script.CHECKS:
        share, _, ratio = script.coverage(draws, name)
        assert share >= 0.85, (name, share)
        # the stiff bushing A is over-bounded: its residual motion is large beside its error; the
        # others within 6 times the error at the median (the factors hold under both bushing laws,
        # docs/design.md, "kappa"; the README quotes 5.1, 5.7 and 4.8 for these draws)
        assert ratio <= (9.0 if name == "bushing A" else 6.0), (name, ratio)
    # The README quotes the coverage as shares of 120 draws and "at worst" of the 30 at one noise
    # level: each within one draw of 30 (count_tolerance), the median ratios within 1e-4.
    from figures import find_quoted

    find_quoted(
        script.summary(draws), (root / "README.md").read_text(encoding="utf-8"), rtol=1e-4, percent_of=30
    )


@pytest.mark.parametrize("kind", ["elastic", "strut"])
def test_residual_noise_is_the_mean_squared_residual_over_noise_draws(kind):
    # The second method: an exact joint (no deflection), 200 noisy copies of its marks, each
    # through the pose fits and the joint's solver; the mean of rho^2 is the noise's part alone.
    # Allowed: 12%, the context's pose-noise model (a quick figure, half reference, half load
    # case) and three standard deviations of the draws' mean (about 2.5% each here).
    import dataclasses

    m, mechanism, _ = two_part_scene(kind, np.random.default_rng(12), n_cases=9)
    parts = mechanism.parts
    motion, context = joint_problem(mechanism.joints[0], m, fit_part_poses(m, parts, []), parts, NOISE)
    k = JOINT_TYPES[kind]
    estimate = k.estimate(motion, context)
    expected = residual_noise_mm2(
        k, estimate, motion, context, joint_sensitivities(k, estimate, motion, context)
    )
    rng = np.random.default_rng(112)
    rho2 = []
    for _ in range(200):
        noisy = dataclasses.replace(m, points=m.points + rng.normal(scale=NOISE, size=m.points.shape))
        moved, ctx = joint_problem(mechanism.joints[0], noisy, fit_part_poses(noisy, parts, []), parts, NOISE)
        rho2.append(np.nansum(k.estimate(moved, ctx).residuals_mm ** 2))
    assert expected == pytest.approx(np.mean(rho2), rel=0.12)


@pytest.mark.parametrize("kind", ["spherical", "elastic", "spherical_translational", "strut"])
def test_exact_motion_derivatives_are_the_complex_step_ones(kind):
    # The point and line conditions have their motion derivatives written out (motion_derivatives);
    # the second method is the complex step on the conditions themselves, exact to rounding.
    from hardpoints import uncertainty

    m, mechanism, _ = two_part_scene(kind, np.random.default_rng(31), noise_mm=NOISE)
    parts = mechanism.parts
    motion, context = joint_problem(mechanism.joints[0], m, fit_part_poses(m, parts, []), parts, NOISE)
    k = JOINT_TYPES[kind]
    linear = k.linearize(k.estimate(motion, context).params, context, motion)
    exact = linear.motion_derivatives(motion.R_1_2, motion.t_1_2)
    stepped = uncertainty._motion_derivatives(linear, motion.R_1_2, motion.t_1_2)
    assert exact.shape == stepped.shape == (len(motion.R_1_2), linear.size, 6)
    np.testing.assert_allclose(exact, stepped, rtol=0, atol=1e-12 * np.abs(stepped).max())


@pytest.mark.parametrize("kind", ["spherical", "elastic", "spherical_translational", "strut"])
def test_exact_jacobian_of_the_point_and_line_conditions_is_the_complex_step_one(kind):
    # dF/dx summed over the load cases, written out (jacobian) against the complex step on the
    # conditions (the second method), across more load cases than one block of the sum; entries
    # that cancel to about 0 compared to the rounding of the largest.
    from hardpoints import uncertainty

    m, mechanism, _ = two_part_scene(kind, np.random.default_rng(32), noise_mm=NOISE, n_cases=5000)
    parts = mechanism.parts
    motion, context = joint_problem(mechanism.joints[0], m, fit_part_poses(m, parts, []), parts, NOISE)
    k = JOINT_TYPES[kind]
    linear = k.linearize(k.estimate(motion, context).params, context, motion)
    x = 1j * uncertainty._STEP * np.eye(linear.size)
    stepped = uncertainty._summed_conditions(linear, x, motion.R_1_2, motion.t_1_2).imag.T / uncertainty._STEP
    exact = linear.jacobian(motion.R_1_2, motion.t_1_2)
    np.testing.assert_allclose(exact, stepped, rtol=1e-10, atol=1e-13 * np.abs(stepped).max())
