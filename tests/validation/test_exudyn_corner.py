"""hardpoints against an independent engine: the pseudo-McPherson corner solved by Exudyn.

The data come from ``validation/exudyn_corner.py``: Exudyn's bodies, joints, bushings and static
solver, with nothing of hardpoints' simulator but the design numbers. The truth is read from
Exudyn's joint markers carried by its solved poses.

Needs Exudyn (``pip install exudyn``, in the ``test`` extra). Where it is missing the tests are
skipped with a message saying so; but when the environment variable ``CI`` is set (to anything
but ``""``, ``0`` or ``false``) they fail instead: CI must not pass without the independent check.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest
from exudyn_corner import (
    IDEAL_JOINTS,
    JOINTS,
    grid_load_cases,
    measurement_of,
    mechanism,
    paper_load_cases,
    simulate_corner,
)
from figures import assert_figures_agree, count_tolerance, docs_block, figures_agree
from independent_engine import DRAWS, NOISE_MM, SEED, inside_ellipsoid, noise_draws, noise_free, table
from independent_engine import angle_deg as _angle_deg
from under_ci import require_exudyn

import hardpoints as hp

ROOT = Path(__file__).resolve().parents[2]

#: Rounding of a coordinate near 1 m (mm): a few units of the last place of 1000 mm.
ROUNDING_MM = 1e-12


#: The tests that read the noise draws (computed once per process) run on one pytest-xdist worker,
#: which computes them once; so do the two that read the fit from four starts.
NOISE_DRAWS = pytest.mark.xdist_group("exudyn_noise_draws")
EXUDYN_FIT = pytest.mark.xdist_group("exudyn_fit")


@pytest.fixture(autouse=True)
def exudyn_installed() -> None:
    """Skip without Exudyn; fail instead under CI, where it must be installed."""
    require_exudyn("hardpoints")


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
    its 1-sigma per unit of mark noise (the first-order sigma at ``noise_mm=NOISE_MM`` over
    ``NOISE_MM``: it scales with the noise; at 1 mm the rack joint's information would be mostly
    noise-made and the fit would call it undetermined), times ``|e|`` (and an axis by its angular
    sigma per unit of noise, in rad).
    Allowed: 100 x gain x (v + rounding), a few 1e-9 mm for the tie-rod inner joint (gain 150)."""
    corner = simulate_corner(cases())
    ref = corner.reference_index
    measurement = measurement_of(corner)
    result = hp.identify(measurement, mechanism(IDEAL_JOINTS), estimator=estimator, noise_mm=NOISE_MM)
    for joint in result.joints:
        gain = float(joint.sigma_mm[0]) / NOISE_MM
        tolerance = 100 * gain * (corner.constraint_violation_mm + ROUNDING_MM)
        truth = corner.truth[joint.name]
        assert np.linalg.norm(joint.location - truth.location[ref]) < tolerance, joint.name
        if truth.axis is not None:
            axis_gain = np.radians(joint.axis_sigma_deg) / NOISE_MM  # rad per mm of mark noise
            axis_tolerance = 100 * axis_gain * (corner.constraint_violation_mm + ROUNDING_MM)
            assert np.radians(_angle_deg(joint.axis, truth.axis[ref])) < axis_tolerance, joint.name


# ------------------------------------------------------------------------------ CMM noise
def _draws(estimator: str) -> dict[str, dict[str, np.ndarray]]:
    """Per joint over DRAWS noise draws (0.02 mm, the paper's 9 load cases, the noise estimated
    from the pose fits as a user would): the errors, covariances and bounds (shared with the
    table of docs/validation.md, computed once per process)."""
    return noise_draws(estimator, DRAWS, SEED)


def _inside(row: dict[str, np.ndarray]) -> np.ndarray:
    """(D,) bool: the truth inside the draw's 95% ellipsoid."""
    return inside_ellipsoid(row)


@NOISE_DRAWS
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


@NOISE_DRAWS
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
@NOISE_DRAWS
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


@pytest.mark.parametrize(
    ("cases", "scale"),
    [(cases, scale) for cases in (paper_load_cases, grid_load_cases) for scale in (0.3, 1.0, 3.0)],
)
def test_elastic_joints_lie_within_their_bound_without_noise(cases, scale):
    """With every bushing (and the top mount) 0.3 to 3 times as stiff, noise-free, each elastic
    location is within its ``error_95_mm`` of Exudyn's truth, the strut axis within its
    ``axis_error_95_deg``, and each is flagged as elastic in its notes. On the paper's 9 load cases
    at 0.3x the strut axis was 1% outside its bound while the factors were calibrated under the
    rotation-vector bushing law alone (Exudyn's connector is intrinsic; docs/design.md, "kappa")."""
    corner = simulate_corner(cases(), bushing_scale=scale)
    ref = corner.reference_index
    result = hp.identify(measurement_of(corner), mechanism(), noise_mm=NOISE_MM)
    for name in ("bushing_front", "bushing_rear", "strut"):
        joint = result.joint(name)
        assert np.linalg.norm(joint.location - corner.truth[name].location[ref]) <= joint.error_95_mm, name
        assert any("elastic" in note for note in joint.notes), name
    strut = result.joint("strut")
    assert _angle_deg(strut.axis, corner.truth["strut"].axis[ref]) <= strut.axis_error_95_deg


@pytest.mark.parametrize("cases", [paper_load_cases, grid_load_cases])
def test_strut_axis_lies_within_its_bound_with_a_soft_top_mount(cases):
    """With the top mount (and the bushings) at 0.3x, noise-free, the strut axis is 0.36 degree off
    Exudyn's truth; its ``axis_error_95_deg`` holds it once the bound counts the deflection the
    stated noise can hide (issue 19) and its factor is calibrated under both bushing laws (on the
    paper's 9 load cases it was 0.357 degree, 1% short, under one)."""
    corner = simulate_corner(cases(), bushing_scale=0.3)
    ref = corner.reference_index
    strut = hp.identify(measurement_of(corner), mechanism(["strut"]), noise_mm=NOISE_MM).joint("strut")
    assert _angle_deg(strut.axis, corner.truth["strut"].axis[ref]) <= strut.axis_error_95_deg


@NOISE_DRAWS
@pytest.mark.parametrize("name", ["bushing_front", "bushing_rear", "strut"])
def test_elastic_bound_with_noise_is_at_most_twice_the_noise_free_one(name):
    """The mark noise is not counted as model error: at 0.02 mm, in 95% of the draws (the 95th
    percentile), the bound (``error_95_mm``, and the strut's ``axis_error_95_deg``) is at most
    twice the bound of the same corner measured without noise, the same noise stated (issue 19;
    it was 5 to 11 times for
    the strut when the noise's residual counted as deflection)."""
    row = _draws("closed_form")[name]
    _, bound, _, axis_bound = noise_free("closed_form")[name]
    assert bound is not None
    assert np.quantile(row["error_95"], 0.95) <= 2.0 * bound
    if axis_bound is not None:
        assert np.quantile(row["axis_error_95"], 0.95) <= 2.0 * axis_bound


@NOISE_DRAWS
@pytest.mark.xfail(
    strict=True,
    reason="issue 19's aim, not met with an honest calibration: docs/validation.md, "
    "'Why the elastic bounds stay loose'",
)
@pytest.mark.parametrize("name", ["bushing_front", "bushing_rear", "strut"])
def test_elastic_bound_is_at_most_three_times_the_error(name):
    """Issue 19's aim: the median of bound / error at most 3 over the draws. Not met: the factors,
    calibrated on hardpoints' simulator, give 4.9 (B), 8.2 (A) and 7.9 (strut) here. Each for its
    own reason (``python examples/elastic_bounds.py --aim``): the strut's bound is mostly the
    deflection the noise can hide; bushing A shares its type's factor with bushing B, which needs
    2.35 where A needs 0.5; bushing B's own need varies with the other arm's bushing, which its data
    do not show. Strict: when the bound gets tighter the mark must go."""
    row = _draws("closed_form")[name]
    assert np.median(row["error_95"] / np.linalg.norm(row["error"], axis=1)) <= 3.0


# ------------------------------------------------------------------------------ the docs
@NOISE_DRAWS
def test_docs_quote_the_table_as_printed():
    """docs/validation.md shows the table ``python validation/independent_engine.py`` prints.

    Tolerances: an error below 1e-9 mm (1e-9 degree) is rounding, whatever its digits; a coverage
    is a count of draws, compared within its binomial sampling error (``figures.count_tolerance``);
    the other figures (RMSE, sigma, bounds: fixed seeds, so the same draws on every machine) to
    1e-4 relative, the solvers' stopping tolerances."""
    text = (ROOT / "docs" / "validation.md").read_text(encoding="utf-8")
    assert_figures_agree(docs_block(text), table().splitlines(), rtol=1e-4, atol=1e-9, percent_of=DRAWS)


# ------------------------------------------------------------------------------ the bushing law
def test_intrinsic_deflections_are_exudyns_connector_outputs():
    """At Exudyn's solved poses, hardpoints' ``bushing_deflections`` under the intrinsic law is what
    Exudyn's ``RigidBodySpringDamper`` (intrinsic formulation) reports, ``DisplacementLocal`` and
    ``Rotation`` in the same axes, to 1e-9 (mm, rad: Exudyn's poses are solved to 1e-12 mm); the
    rotation-vector law measures the same rotation, not the same translation."""
    from model_form import BUSHINGS, _exudyn_axes, _state, mcpherson

    from hardpoints.sim._solver import bushing_deflections

    for law in ("intrinsic", "rotation_vector"):
        model = mcpherson(dict.fromkeys(BUSHINGS, law))
        asm, R, c, _, poses = _state(model)
        u, phi, _ = bushing_deflections(asm, R, c)
        for k, bushing in enumerate(model.bushings):
            theirs = _exudyn_axes(poses.deflections[bushing.name], model, bushing.name)
            assert np.abs(phi[:, k] - theirs[:, 3:]).max() < 1e-9, bushing.name
            if law == "intrinsic":
                assert np.abs(u[:, k] - theirs[:, :3]).max() < 1e-9, bushing.name


def test_with_the_same_elements_the_two_engines_agree_to_the_force_point():
    """Every bushing on the intrinsic law, Exudyn's rod on the model's universal joint: the marks
    of the two engines agree to 1e-4 mm in the paper's 9 load cases (the floor was 0.4 mm), and
    with each force moved to where Exudyn's connector applies it (``x_b - R_m rho / 2``, not the
    mid-point: a difference of order ``|theta|^2 |x_b - x_a| / 24``, 1e-5 mm here) hardpoints'
    equations hold at Exudyn's poses: one Newton step moves no mark by 1e-9 mm."""
    from model_form import all_intrinsic, balance, floor, mcpherson

    model = mcpherson(all_intrinsic())
    assert max(floor(model, rod_spin="universal").values()) < 1e-4
    force, moment, step = balance(model, exudyns_points=True)
    assert step < 1e-9
    assert force < 1e-6 and moment < 1e-5  # N, N*mm: Exudyn's Newton tolerance, 5e-7


# ------------------------------------------------------------------------------ the fit
@EXUDYN_FIT
def test_fit_of_exudyns_marks_reaches_one_optimum_from_every_start():
    """Four perturbed starts (3-8 mm, 0.6-1.5x) end at one optimum: every determined parameter
    within 0.1 of its sigma across the starts (issue 19's aim), each fit converged."""
    from exudyn_fit import fits

    results = [result for _, result in fits()]
    assert all(result.converged for result in results)
    for p in results[0].parameters:
        if p.determined:
            values = [result.parameter(p.name).value for result in results]
            assert np.ptp(values) <= 0.1 * p.sigma, p.name


@EXUDYN_FIT
def test_docs_quote_the_fit_table_as_printed():
    """docs/validation.md shows what ``python validation/exudyn_fit.py`` prints. The fit stops
    within 0.01 of each parameter's sigma, and its four starts end within 1e-5 sigma of each other
    (bushing A's undetermined radial stiffness within 1e-6 of its value): the spread line within
    0.01 (sigma), the other figures within 3%; words exactly."""
    from exudyn_fit import table

    text = (ROOT / "docs" / "validation.md").read_text(encoding="utf-8")
    block = docs_block(text, "## The elastokinematic fit on Exudyn's marks")
    printed = table().splitlines()
    assert len(block) == len(printed)
    for shown, line in zip(block, printed, strict=True):
        spread = line.startswith("largest spread")
        assert figures_agree(shown, line, rtol=0.0 if spread else 0.03, atol=0.01 if spread else 0.0), (
            f"\n{shown}\n{line}"
        )


#: The fit's coverage over 100 noise draws takes about 3 minutes of CPU (``validation/fit_coverage.py``):
#: as docs/validation.md says, CI does not run it; ``HARDPOINTS_LONG_DOCS=1`` does.
LONG_DOCS = pytest.mark.skipif(
    not os.environ.get("HARDPOINTS_LONG_DOCS"), reason="about 3 minutes of CPU: set HARDPOINTS_LONG_DOCS=1"
)


@LONG_DOCS
def test_docs_quote_the_fit_coverage_and_the_aims_against_the_noise():
    """docs/validation.md's coverage table (the second-order one) and its table of issue 19's aims
    against the noise, as ``python validation/fit_coverage.py`` prints them from its 100 draws of
    Exudyn's marks. The fits stop within a hundredth of a sigma of their optima, which moves a
    median or a mean of ``error / sigma`` over the draws by about that, and a draw near a threshold
    (determined, inside an interval, within an aim) may fall on its other side on another machine:
    counts of draws within one (the half unit of an integer), fractions of the draws and the
    statistics of ``error / sigma`` within 0.03, the RMSEs and sigmas within 2%; words exactly."""
    import fit_coverage as fc

    text = (ROOT / "docs" / "validation.md").read_text(encoding="utf-8")
    section = text.split("### Do the fit's intervals hold the truth? (issue 19)", 1)[1]
    coverage = docs_block(section)
    aims = docs_block(section, "### Issue 19's aims against the noise")
    data = fc.draws("exudyn", fc.DRAWS)
    printed = fc.table(data, fc.coverage_title("exudyn", fc.DRAWS)).splitlines()
    assert len(coverage) == len(printed)
    assert coverage[0] == printed[0]
    assert_figures_agree(coverage[1:], printed[1:], rtol=0.02, atol=0.03)
    printed = fc.aims_table(data, fc.aims_title("exudyn", fc.DRAWS)).splitlines()
    assert len(aims) == len(printed)
    assert aims[:2] == printed[:2]
    for shown, line in zip(aims[2:], printed[2:], strict=True):
        figures, within = line.rsplit(maxsplit=1)
        figures_shown, within_shown = shown.rsplit(maxsplit=1)
        assert figures_agree(figures_shown, figures, rtol=0.02), f"\n{shown}\n{line}"
        allowed = count_tolerance(float(within) * fc.DRAWS, fc.DRAWS) / fc.DRAWS
        assert abs(float(within) - float(within_shown)) <= allowed + 0.01, f"\n{shown}\n{line}"


# ------------------------------------------------------------------------------ a tracking sweep
def test_on_a_tracking_sweep_the_rack_joint_is_undetermined_as_its_bound_at_the_truth_says():
    """200 small positions (``validation/exudyn_tracking.py``), one draw at 0.2 mm. Exudyn's rod
    barely spins about the rack, so across the rack its inner ball is seen only through that
    spin: the Cramer-Rao bound at the truth (noise-free poses, no estimate) is over 50 mm, while the
    information at the maximum-likelihood estimate, inflated by the noise of the fitted spins,
    would say about a millimetre. The fit must say the joint is not determined (most of its
    information noise-made, NaN covariance); the outer ball, which the swing determines, must stay
    determined, little of its information noise-made, the truth inside its 1 - 1e-3 ellipsoid."""
    from exudyn_tracking import bound_at_truth, sweep_load_cases

    from hardpoints.likelihood import NOISE_SHARE, fit_joint

    corner = simulate_corner(sweep_load_cases(200))
    ref = corner.reference_index
    points = corner.points + np.random.default_rng(3).normal(0.0, 0.2, corner.points.shape)
    fits = {}
    for name in ("tie_rod_inner", "tie_rod_outer"):
        kind, parts = JOINTS[name]
        marks = points[:, [corner.parts.index(p) for p in parts]]
        fits[name] = fit_joint(kind, marks, sigma_mm=0.2, reference=ref)
    assert np.sqrt(np.trace(bound_at_truth(corner, "tie_rod_inner", 0.2))) > 50.0
    inner = fits["tie_rod_inner"]
    assert inner.noise_share > NOISE_SHARE and not inner.determined
    assert np.isnan(inner.covariance.matrix).all()
    outer = fits["tie_rod_outer"]
    assert outer.determined and outer.noise_share < 0.1
    error = outer.params.location[0] - corner.truth["tie_rod_outer"].location[ref]
    assert error @ np.linalg.solve(outer.covariance.block("location"), error) < 16.27  # chi2(3), 1 - 1e-3


def test_a_sweep_draw_whose_calibrated_interval_closes_is_not_determined_where_it_is_far_from_quadratic(
    monkeypatch,
):
    """Draw 16 of the sweep's 200 positions at 0.2 mm (``validation/noise_excess.py --growth``: 3
    of 60 draws behave so): the calibrated profile of the rack joint closes on both sides (49 and
    62 mm) with Exudyn's truth 83 mm off, 3 sigmas, where the bound at the truth is 259 mm. Along
    the way toward the truth the information from ``S`` grows over its value at the estimate 8-fold
    at 43 mm and 27-fold at the first offset beyond the interval's end (at most 2.8-fold on the
    paper's load cases): beyond ``PROFILE_GROWTH`` the walk stops, the interval is not taken and
    the joint is not determined; ``identify`` (the joints solved together, then the pairwise fit
    that the together profile does not determine) says so in the joint's notes, where before it
    kept the pairwise fit with a 95% error of 136 mm."""
    from exudyn_tracking import sweep_load_cases

    from hardpoints.likelihood import _verdict, fit_joint

    corner = simulate_corner(sweep_load_cases(200))
    ref = corner.reference_index
    points = corner.points + np.random.default_rng(16).normal(0.0, 0.2, corner.points.shape)
    kind, parts = JOINTS["tie_rod_inner"]
    marks = points[:, [corner.parts.index(p) for p in parts]]
    truth = corner.truth["tie_rod_inner"].location[ref]
    fit = fit_joint(kind, marks, sigma_mm=0.2, reference=ref)
    assert fit.profile.profiled and not fit.determined
    assert fit.profile.growth > _verdict.PROFILE_GROWTH
    assert np.isnan(fit.covariance.matrix).all()
    monkeypatch.setattr(_verdict, "PROFILE_GROWTH", np.inf)  # the interval taken whatever its growth
    taken = fit_joint(kind, marks, sigma_mm=0.2, reference=ref)
    assert taken.determined
    error = (taken.params.location[0] - truth) @ taken.profile.axis
    assert abs(error) > 2.5 * taken.profile.sigma  # the truth outside the 95% interval taken
    monkeypatch.undo()
    joint = hp.identify(measurement_of(corner, points), mechanism(IDEAL_JOINTS), noise_mm=0.2).joint(
        "tie_rod_inner"
    )
    assert np.isnan(joint.error_95_mm)
    assert any("grows" in note and "far from quadratic" in note for note in joint.notes), joint.notes


@pytest.mark.parametrize("seed", [1, 2])
def test_on_a_tracking_sweep_the_closed_form_finds_the_rack_line_basin(seed):
    """500 small positions at 0.001 mm: the true line's basin is narrower than the grid's spacing
    (7 degrees), and from the grid's best direction alone the closed form ended 42 degrees off
    with the centre 1.2 m away. From the grid's lowest local minima it must find the rack: the
    axis within 0.1 degree and the centre within 10 mm of Exudyn's truth (its bound at the truth
    is 0.8 mm across the rack, the estimate is not efficient: 2 to 4 mm)."""
    from exudyn_tracking import sweep_load_cases

    corner = simulate_corner(sweep_load_cases(500))
    ref = corner.reference_index
    points = corner.points + np.random.default_rng(seed).normal(0.0, 0.001, corner.points.shape)
    measurement = measurement_of(corner, points)
    joint = hp.identify(
        measurement, mechanism(["tie_rod_inner"]), estimator="closed_form", noise_mm=0.001
    ).joints[0]
    truth = corner.truth["tie_rod_inner"]
    assert _angle_deg(joint.axis, truth.axis[ref]) < 0.1
    assert np.linalg.norm(joint.location - truth.location[ref]) < 10.0
