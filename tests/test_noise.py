"""The noise model (hardpoints.noise) against independent truths: its covariances from their
definitions (a rotation of a diagonal, the MPE formula), the first-order uncertainty against finite
differences weighted by the model's covariance, the 95% regions' coverage over noise drawn from the
model (per instrument axis with the depth 4 times worse, and a CMM's MPE), the maximum likelihood's
error against the Cramer-Rao bound of the same noise, the gain of weighting, and a scalar model
giving today's result to the bit."""

from dataclasses import replace

import numpy as np
import pytest
from scipy.stats import binomtest

import hardpoints as hp
from hardpoints.errors import InputError, OptionError
from hardpoints.joints import JOINT_TYPES
from hardpoints.joints._motions import ML_TYPES
from hardpoints.kinematics import fit_poses, relative_motion
from hardpoints.likelihood import cramer_rao_bound
from hardpoints.noise import NoiseModel, noise_from_flags, read_noise_marks
from hardpoints.pipeline import fit_part_poses, joint_problem
from hardpoints.result import CHI2_95
from hardpoints.testing import two_part_scene

ML = "maximum_likelihood"
#: The depth axis (the instrument's z) of the tracker, tilted in the measurement frame.
DEPTH = np.array([0.0, 0.6, 0.8])
#: 1-sigma along the instrument's x, y, z (mm): the depth 4 times worse.
AXES = (0.01, 0.01, 0.04)
#: A CMM of MPE 5 + L/50 um, its origin 1.5 m from the scene: 1-sigma 9 to 16 um over the marks.
MPE, ORIGIN = (5.0, 50.0), np.array([-1500.0, 0.0, 0.0])


def _frame(depth):
    """An orthonormal frame (columns) whose third axis is ``depth``: built here, not by the module."""
    z = depth / np.linalg.norm(depth)
    x = np.cross([0.0, 0.0, 1.0] if abs(z[2]) < 0.9 else [1.0, 0.0, 0.0], z)
    x /= np.linalg.norm(x)
    return np.column_stack([x, np.cross(z, x), z])


def _draw_per_axis(points, rng, axes=AXES, depth=DEPTH):
    """Noise with 1-sigma ``axes`` along a frame whose z is ``depth`` (any x, y: sigma_x = sigma_y)."""
    R = _frame(depth)
    return points + (rng.normal(size=points.shape) * np.asarray(axes)) @ R.T


def _cmm_sigma(points, a_um=MPE[0], k=MPE[1], origin=ORIGIN):
    """1-sigma per coordinate (mm) of a CMM of MPE = A + L/K um, L from its origin: MPE / (2 sqrt 2)."""
    L = np.linalg.norm(points - origin, axis=-1)
    return (a_um + L / k) / 1000.0 / (2.0 * np.sqrt(2.0))


def _draw_cmm(points, rng):
    return points + rng.normal(size=points.shape) * _cmm_sigma(points)[..., None]


MODELS = {
    "per_axis": (NoiseModel.per_axis(AXES, depth_axis=DEPTH), _draw_per_axis),
    "cmm": (NoiseModel.cmm(*MPE, origin_mm=ORIGIN), _draw_cmm),
}


# ---------------------------------------------------------------------------------- the model itself
def test_per_axis_covariance_is_the_diagonal_turned_into_the_measurement_frame():
    model = NoiseModel.per_axis(AXES, depth_axis=DEPTH)
    points = np.zeros((2, 1, 3, 3))
    C = model.factors(points, ("a",), (("1", "2", "3"),))
    cov = C @ np.swapaxes(C, -1, -2)
    d = DEPTH / np.linalg.norm(DEPTH)
    across = np.cross(d, [1.0, 0.0, 0.0])
    across /= np.linalg.norm(across)
    np.testing.assert_allclose(cov @ d, AXES[2] ** 2 * np.broadcast_to(d, (2, 1, 3, 3)), atol=1e-15)
    np.testing.assert_allclose(cov @ across, AXES[0] ** 2 * np.broadcast_to(across, (2, 1, 3, 3)), atol=1e-15)
    # the whole rotation, given, is kept: a depth along x is the permutation z -> x
    permuted = NoiseModel.per_axis((0.01, 0.02, 0.04), rotation=[[0, 0, 1], [1, 0, 0], [0, 1, 0]])
    C = permuted.factors(points, ("a",), (("1", "2", "3"),))[0, 0, 0]
    np.testing.assert_allclose(C @ C.T, np.diag(np.square([0.04, 0.01, 0.02])), atol=1e-18)


def test_cmm_sigma_is_the_mpe_at_the_distance_from_its_origin_over_2_sqrt_2():
    model = NoiseModel.cmm(1.5, 333.0, origin_mm=[100.0, 0.0, 0.0])
    points = np.array([[[[100.0, 0.0, 0.0], [100.0, 600.0, 800.0]]]])  # L = 0 and 1000 mm
    sigma = model.sigma_instrument(points, ("a",), (("1", "2"),))
    expected = np.array([1.5, 1.5 + 1000.0 / 333.0]) * 1e-3 / (2 * np.sqrt(2))
    np.testing.assert_allclose(sigma[0, 0], np.repeat(expected[:, None], 3, axis=1), rtol=1e-14)


def test_per_mark_table_from_its_csv_with_a_default_row_and_errors_naming_the_line(tmp_path):
    path = tmp_path / "noise.csv"
    path.write_text("part,mark,sigma_mm\ns1,1,0.03\n*,*,0.01\n")
    model = noise_from_flags(noise_marks=path)
    points = np.zeros((1, 2, 2, 3))
    sigma = model.sigma_instrument(points, ("s1", "s2"), (("1", "2"), ("1", "2")))
    np.testing.assert_array_equal(sigma[0, :, :, 0], [[0.03, 0.01], [0.01, 0.01]])
    path.write_text("part,mark,sigma_mm\ns1,1,0.03\ns1,2,-1\n")
    with pytest.raises(InputError, match=r"line 3: sigma_mm '-1' of mark '2' of part 's1'"):
        read_noise_marks(path)
    path.write_text("part,mark,sigma_mm\ns1,1,0.03\n")
    with pytest.raises(hp.errors.IdentificationError, match="mark '2' of part 's1' has no noise"):
        noise_from_flags(noise_marks=path).sigma_instrument(points, ("s1", "s2"), (("1", "2"), ("1", "2")))


def test_the_flags_are_checked_and_named():
    with pytest.raises(OptionError, match="two noise models") as error:
        noise_from_flags(noise_axes_mm="0.01,0.01,0.04", cmm_mpe="1.5,333")
    assert error.value.option == "cmm_mpe"
    with pytest.raises(OptionError, match="give the whole rotation") as error:
        noise_from_flags(noise_axes_mm="0.01,0.02,0.04", instrument_depth_axis="0,0,1")
    assert error.value.option == "instrument_depth_axis"
    with pytest.raises(OptionError, match="expected A,K"):
        noise_from_flags(cmm_mpe="1.5")
    with pytest.raises(OptionError, match="two noises"):
        hp.IdentifyOptions(noise_mm=0.02, noise_model=NoiseModel.cmm(*MPE))
    model = noise_from_flags(cmm_mpe="5,50", cmm_origin_mm="-1500,0,0", estimate_noise_scale=True)
    assert model.scale == "estimated" and model.origin_mm.tolist() == [-1500.0, 0.0, 0.0]


# ---------------------------------------------------------------------------------- today's result, bitwise
@pytest.mark.parametrize("estimator", ["closed_form", ML])
@pytest.mark.parametrize("given", [True, False])
def test_a_scalar_model_is_todays_noise_mm_to_the_bit(estimator, given):
    measurement, mechanism, _ = two_part_scene("universal", np.random.default_rng(5), noise_mm=0.02)
    today = hp.identify(measurement, mechanism, noise_mm=0.02 if given else None, estimator=estimator)
    model = NoiseModel.isotropic(0.02, scale="given" if given else "estimated")
    new = hp.identify(measurement, mechanism, noise_model=model, estimator=estimator)
    a, b = today.joints[0], new.joints[0]
    assert today.noise_mm == new.noise_mm
    for name in ("location", "axis", "axis2"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))
    np.testing.assert_array_equal(a.uncertainty.covariance_mm2, b.uncertainty.covariance_mm2)
    assert new.noise_model["form"] == "isotropic" and new.noise_model["rms_mm"] == new.noise_mm


# ------------------------------------------------------------------------- first order: a second method
@pytest.mark.parametrize("kind", ["spherical", "revolute"])
def test_first_order_covariance_is_finite_differences_weighted_by_the_model(kind):
    # Every mark coordinate moved by +-h, the poses, the relative motion and the joint refitted:
    # G the central differences, the covariance G^T Sigma G with Sigma the model's (a rotated
    # diagonal per mark, from _frame, not from the module).
    m, mechanism, _ = two_part_scene(kind, np.random.default_rng(300), noise_mm=0.02)
    model = NoiseModel.per_axis(AXES, depth_axis=DEPTH)
    joint = hp.identify(m, mechanism, noise_model=model, estimator="closed_form").joints[0]  # its first order
    spec, parts = mechanism.joints[0], mechanism.parts
    fit = fit_part_poses(m, parts, [])
    motion, context = joint_problem(spec, m, fit, parts, 0.02)
    kind_ = JOINT_TYPES[kind]
    nominal = kind_.estimate(motion, context).params
    h = 1e-4
    R = _frame(DEPTH)
    block = R @ np.diag(np.square(AXES)) @ R.T  # one mark's covariance
    cov = np.zeros((3, 3))
    for index in np.ndindex(m.points.shape[:3]):
        if not np.isfinite(m.points[index]).all():
            continue
        G = []
        for axis in range(3):
            ends = []
            for step in (h, -h):
                points = m.points.copy()
                points[(*index, axis)] += step
                moved = hp.Measurement(points, m.load_cases, m.parts, m.marks, m.reference)
                motion_, _ = joint_problem(spec, moved, fit_part_poses(moved, parts, []), parts, 0.02)
                solved = kind_.solve(motion_.R_1_2[None], motion_.t_1_2[None], context, start=nominal)
                ends.append(solved.location[0])
            G.append((ends[0] - ends[1]) / (2 * h))
        G = np.array(G).T  # (3 outputs, 3 coordinates of this mark)
        cov += G @ block @ G.T
    assert np.abs(joint.covariance_mm2 - cov).max() < 1e-3 * np.abs(cov).max()


# ---------------------------------------------------------------------------------- coverage
def _truth_point(kind, truth, measurement):
    """The reported location's true counterpart: for an axis, its point nearest the centroid of
    both parts' reference marks (the point identify reports)."""
    if JOINT_TYPES[kind].location_on_axis:
        u = truth["axis"]
        centroid = measurement.points[measurement.reference_index].reshape(-1, 3).mean(axis=0)
        return truth["location"] + ((centroid - truth["location"]) @ u) * u
    return truth["location"]


def _angle_deg(u, v):
    return np.degrees(np.arctan2(np.linalg.norm(np.cross(u, v)), abs(u @ v)))


def _coverage(kind, form, estimator, draws):
    """Shares of draws whose 95% location ellipsoid holds the truth, and whose 95% axis cone does."""
    model, draw = MODELS[form]
    base, mechanism, truth = two_part_scene(kind, np.random.default_rng(100))
    kind_ = JOINT_TYPES[kind]
    rng = np.random.default_rng(200)
    inside = {"location": 0, "axis": 0}
    for _ in range(draws):
        noisy = hp.Measurement(draw(base.points, rng), base.load_cases, base.parts, base.marks)
        joint = hp.identify(noisy, mechanism, noise_model=model, estimator=estimator).joints[0]
        if kind_.has_location:
            d = joint.location - _truth_point(kind, truth, noisy)
            inside["location"] += d @ np.linalg.solve(joint.covariance_mm2, d) <= CHI2_95[3]
        if kind_.has_axis:
            inside["axis"] += _angle_deg(joint.axis, truth["axis"]) <= joint.uncertainty.axis_cone_95_deg
    return {k: v / draws for k, v in inside.items()}


def _check_coverage(kind, shares, draws):
    # The ellipsoid: a share a binomial test cannot tell from 95% at 1e-3. The cone is the circle
    # around the 95% ellipse of the two tilts (its larger semi-axis): at least 95% (up to 98.6%).
    kind_ = JOINT_TYPES[kind]
    if kind_.has_location:
        assert binomtest(round(shares["location"] * draws), draws, 0.95).pvalue > 1e-3, shares
    if kind_.has_axis:
        assert binomtest(round(shares["axis"] * draws), draws, 0.95, alternative="less").pvalue > 1e-3, shares


@pytest.mark.parametrize("form", list(MODELS))
@pytest.mark.parametrize("kind", list(JOINT_TYPES))
def test_closed_form_95_percent_regions_cover_under_the_model(kind, form):
    draws = 150
    _check_coverage(kind, _coverage(kind, form, "closed_form", draws), draws)


# ---------------------------------------------------------------------------------- efficiency, weighting
def _bound(kind, measurement, truth, sigma, near):
    """The Cramer-Rao bound at the true joint, with the per-coordinate 1-sigma ``sigma``
    (broadcast to (L, 2, M, 3)) in the measurement frame."""
    points = measurement.points
    fit = fit_poses(points[0][None], points)
    R, t = fit.R_world_part, fit.t_world_part
    R_1_2, t_1_2 = relative_motion(R[:, 0], t[:, 0], R[:, 1], t[:, 1])
    pick = lambda key: None if truth[key] is None else np.asarray(truth[key], dtype=float)[None]  # noqa: E731
    params = hp.joints.Params(pick("location"), axis=pick("axis"), axis2=pick("axis2"))
    return cramer_rao_bound(
        kind, points[0], R[:, 0], t[:, 0], R_1_2, t_1_2, params, sigma_mm=sigma, near=near
    )


def _error(kind, joint, truth):
    """The error the bound speaks of: the location (across the axis for a point of an axis, whose
    along-axis place is set by the noisy centroid), else the axis's tilt (rad)."""
    kind_ = JOINT_TYPES[kind]
    if kind_.has_location:
        e = joint.location - truth["location"]
        if kind_.location_on_axis:
            e = e - (e @ truth["axis"]) * truth["axis"]
        return e
    u = joint.axis if joint.axis @ truth["axis"] > 0 else -joint.axis
    return u - truth["axis"]


def _bound_trace(kind, bound, truth):
    kind_ = JOINT_TYPES[kind]
    name = "location" if kind_.has_location else "axis"
    C = bound.covariance.block(name)
    if kind_.location_on_axis:
        P = np.eye(3) - np.outer(truth["axis"], truth["axis"])
        C = P @ C @ P
    return C


@pytest.mark.parametrize("form", list(MODELS))
@pytest.mark.parametrize("kind", ML_TYPES)
def test_ml_error_is_the_cramer_rao_bound_of_the_model_its_regions_cover_and_weighting_helps(kind, form):
    """Over the same draws of the model's noise:

    - RMSE / sqrt(tr CRB) within 4 of its relative standard deviations sqrt(tr C^2 / (2 N)) / tr C
      (as in tests/joints/test_likelihood.py). The bound is computed from the model's definition: for
      the tracker, in the scene turned into the instrument's frame (``_frame``), where its 1-sigma is
      the diagonal AXES, and turned back (a rotation of the world moves the joint and its
      covariance with it); for the CMM, with its 1-sigma per mark from the MPE formula.
    - the 95% regions cover (as for the closed form);
    - the draws fitted as if the noise were isotropic (at its RMS) are worse: the bound bounds them
      too, and for the tracker the mean paired excess of their squared error is positive beyond 3
      of its standard errors (a CMM's 1-sigma varies too little over the marks to show).
    """
    draws = 100
    model, draw = MODELS[form]
    base, mechanism, truth = two_part_scene(kind, np.random.default_rng(100))
    near = base.points[0].reshape(-1, 3).mean(axis=0)
    if form == "cmm":
        C = _bound_trace(kind, _bound(kind, base, truth, _cmm_sigma(base.points)[..., None], near), truth)
    else:
        R = _frame(DEPTH)
        turned = hp.Measurement(base.points @ R, base.load_cases, base.parts, base.marks)
        truth_turned = {k: None if v is None else R.T @ v for k, v in truth.items()}
        C = _bound_trace(kind, _bound(kind, turned, truth_turned, np.array(AXES), R.T @ near), truth_turned)
        C = R @ C @ R.T
    rng = np.random.default_rng(201)
    weighted, flat, inside = [], [], {"location": 0, "axis": 0}
    kind_ = JOINT_TYPES[kind]
    rms = model.sigma_instrument(base.points, base.parts, base.marks)
    rms = float(np.sqrt(np.mean(rms[np.isfinite(base.points).all(axis=-1)] ** 2)))
    for _ in range(draws):
        noisy = hp.Measurement(draw(base.points, rng), base.load_cases, base.parts, base.marks)
        joint = hp.identify(noisy, mechanism, noise_model=model, estimator=ML).joints[0]
        weighted.append(_error(kind, joint, truth))
        if kind_.has_location:
            d = joint.location - _truth_point(kind, truth, noisy)
            inside["location"] += d @ np.linalg.solve(joint.covariance_mm2, d) <= CHI2_95[3]
        if kind_.has_axis:
            inside["axis"] += _angle_deg(joint.axis, truth["axis"]) <= joint.uncertainty.axis_cone_95_deg
        # the isotropic fit's error alone is used: its uncertainty is not computed (the estimate is
        # the same to the bit)
        unweighted = hp.identify(noisy, mechanism, noise_mm=rms, estimator=ML, uncertainty="none")
        flat.append(_error(kind, unweighted.joints[0], truth))
    mse_w, mse_u = np.sum(np.square(weighted), axis=1), np.sum(np.square(flat), axis=1)
    ratio = np.sqrt(mse_w.mean() / np.trace(C))
    relative_sd = np.sqrt(np.trace(C @ C) / (2 * draws)) / np.trace(C)
    assert abs(ratio - 1.0) <= 4 * relative_sd, f"RMSE / CRB {ratio:.3f} (sd {relative_sd:.3f})"
    assert np.sqrt(mse_u.mean() / np.trace(C)) >= 1.0 - 4 * relative_sd
    _check_coverage(kind, {k: v / draws for k, v in inside.items()}, draws)
    if form != "cmm":
        excess = mse_u - mse_w
        assert excess.mean() > 3 * excess.std(ddof=1) / np.sqrt(draws), (mse_u.mean(), mse_w.mean())


def test_an_estimated_scale_is_the_truths_whatever_the_reference():
    """Marks with 0.01, 0.02 and 0.04 mm along the axes (RMS 0.0265 mm) and a per-axis model of that
    shape with its scale estimated: over 40 draws the estimated RMS is the truth's within 3 of its
    standard errors (the whitened residuals are chi-square with 192 degrees of freedom a draw, the
    three balls' four parts: sqrt(2 / 192) / sqrt(40) = 1.6% on the mean square; the whitened sum
    of an unweighted fit, the estimate before, made it 18% too large), and every reference gives
    the same estimate within 1e-6 (the weighted free fits stop within 0.01 of their sigma: 7e-8
    over the 9 references of the first draw)."""
    from hardpoints.testing import pseudo_mcpherson

    axes = np.array([0.01, 0.02, 0.04])
    truth = float(np.sqrt(np.mean(axes**2)))
    model = NoiseModel.per_axis(axes / axes.max(), scale="estimated")
    estimates = []
    for seed in range(40):
        rng = np.random.default_rng(seed)
        scene = pseudo_mcpherson(rng, noise_mm=0.0)
        m = scene.measurement
        noisy = replace(m, points=m.points + rng.standard_normal(m.points.shape) * axes)
        mechanism = hp.Mechanism("balls", tuple(j for j in scene.mechanism.joints if j.type == "spherical"))
        result = hp.identify(noisy, mechanism, noise_model=model, uncertainty="none", estimator="closed_form")
        estimates.append(result.noise_mm / truth)
        if seed == 0:
            for label in m.load_cases[1:4]:
                other = hp.identify(
                    noisy, mechanism, noise_model=model, uncertainty="none", estimator="closed_form",
                    reference=label,
                )  # fmt: skip
                assert other.noise_mm == pytest.approx(result.noise_mm, rel=1e-6), label
    assert abs(np.mean(np.square(estimates)) - 1.0) < 3 * np.sqrt(2 / 192) / np.sqrt(40)
