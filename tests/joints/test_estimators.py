"""Every estimator on exact synthetic motions: noise-free to 1e-6 mm and 1e-6 degree; with
noise, errors of the size first-order theory predicts; degenerate motions flagged."""

import re

import numpy as np
import pytest

import hardpoints as hp
from hardpoints.joints import JOINT_TYPES, JointContext, RelativeMotion
from hardpoints.testing import joint_motion, two_part_scene

#: Every joint type the package knows: a new type is tested here without a line changed.
KINDS = list(JOINT_TYPES)


def _angle_deg(a, b):
    """Angle between two lines (sign-free), degrees."""
    return np.degrees(np.arccos(np.clip(abs(a @ b) / np.linalg.norm(a) / np.linalg.norm(b), 0, 1)))


def _across(d, u):
    return d - (d @ u) * u


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_noise_free_joint_is_found_exactly(kind, seed):
    measurement, mechanism, truth = two_part_scene(kind, np.random.default_rng(seed))
    joint = hp.identify(measurement, mechanism).joints[0]
    assert joint.well_determined, joint.notes
    if truth["location"] is not None:
        error = joint.location - truth["location"]
        if kind in ("revolute", "cylindrical"):  # any point of the axis is right
            error = _across(error, truth["axis"])
        assert np.linalg.norm(error) < 1e-6
    else:
        assert joint.location is None
    if truth["axis"] is not None:
        assert _angle_deg(joint.axis, truth["axis"]) < 1e-6
    if truth["axis2"] is not None:
        assert _angle_deg(joint.axis2, truth["axis2"]) < 1e-6
    assert joint.rms_residual_mm < 1e-6


@pytest.mark.parametrize("kind", ["revolute", "cylindrical"])
def test_point_on_axis_is_nearest_the_guess(kind):
    rng = np.random.default_rng(5)
    centre, axis = np.array([100.0, 600.0, 200.0]), np.array([1.0, 0.2, 0.1])
    R, t = joint_motion(kind, rng, 7, centre=centre, axis=axis)
    guess = centre + 80.0 * axis / np.linalg.norm(axis) + np.array([0.0, 0.0, 3.0])
    context = JointContext(
        ("a", "b"), guess, 1e-6, rng.normal(size=(4, 3)) * 100, rng.normal(size=(4, 3)) * 100
    )
    estimate = JOINT_TYPES[kind].estimate(RelativeMotion(R, t, tuple("abcdefg"), 0), context)
    u = estimate.axis
    # The foot of the perpendicular from the guess onto the true axis.
    foot = centre + ((guess - centre) @ u) * u
    assert np.linalg.norm(estimate.location - foot) < 1e-6


def test_universal_axes_are_perpendicular_and_fixed_in_their_parts():
    measurement, mechanism, truth = two_part_scene("universal", np.random.default_rng(3))
    joint = hp.identify(measurement, mechanism).joints[0]
    assert abs(joint.axis @ joint.axis2) < 1e-9
    assert _angle_deg(joint.axis, truth["axis"]) < 1e-6


def test_reference_case_is_free_to_choose():
    measurement, mechanism, truth = two_part_scene("spherical", np.random.default_rng(4), body_motion=False)
    # Seen from another reference, the centre is where S1 carries it in that load case.
    result = hp.identify(measurement, mechanism, reference="3")
    from hardpoints.pipeline import fit_part_poses

    fit = fit_part_poses(measurement, ("s1", "s2"), [])
    expected = fit.R_world_part[3, 0] @ truth["location"] + fit.t_world_part[3, 0]
    assert np.linalg.norm(result.joints[0].location - expected) < 1e-6


# ------------------------------------------------------------------------------- with noise
def _noisy_errors(kind, n_draws=120, noise=0.02):
    """Errors of location (across the axis where there is one) and the predicted 1-sigma, per draw."""
    base, mechanism, truth = two_part_scene(kind, np.random.default_rng(1000))
    rng = np.random.default_rng(7)
    squared, predicted, axis_errors = [], [], []
    for _ in range(n_draws):
        points = base.points + rng.normal(scale=noise, size=base.points.shape)
        noisy = hp.Measurement(points, base.load_cases, base.parts, base.marks)
        joint = hp.identify(noisy, mechanism, noise_mm=noise).joints[0]
        if truth["location"] is not None:
            error = joint.location - truth["location"]
            if kind in ("revolute", "cylindrical"):
                error = _across(error, truth["axis"])
            squared.append(error @ error)
            sigma = joint.sigma_mm[np.isfinite(joint.sigma_mm)]
            predicted.append(sigma @ sigma)
        if truth["axis"] is not None:
            axis_errors.append(_angle_deg(joint.axis, truth["axis"]))
    return np.array(squared), np.array(predicted), np.array(axis_errors)


@pytest.mark.parametrize(
    "kind", ["spherical", "revolute", "cylindrical", "universal", "spherical_translational"]
)
def test_noisy_location_error_is_the_size_first_order_theory_predicts(kind):
    squared, predicted, _ = _noisy_errors(kind)
    ratio = np.sqrt(squared.mean() / predicted.mean())
    # First order, load cases taken as independent: within 40% of the observed scatter.
    assert 0.7 < ratio < 1.4, ratio


@pytest.mark.parametrize("kind", ["revolute", "cylindrical", "prismatic", "spherical_translational"])
def test_noisy_axis_error_is_small(kind):
    _, _, axis_errors = _noisy_errors(kind, n_draws=40)
    assert np.sqrt(np.mean(axis_errors**2)) < 0.5


def test_sphere_on_line_solvers_agree_where_both_converge():
    measurement, mechanism, truth = two_part_scene(
        "spherical_translational", np.random.default_rng(11), noise_mm=0.02
    )
    default = hp.identify(measurement, mechanism).joints[0]
    paper = hp.identify(measurement, mechanism, solver="paper").joints[0]
    # Same loss, same minimum: far closer to each other than to the truth.
    assert np.linalg.norm(default.location - paper.location) < 1e-3
    assert _angle_deg(default.axis, paper.axis) < 1e-4
    assert np.linalg.norm(default.location - truth["location"]) > 1e-3


def test_default_sphere_on_line_solver_needs_no_starting_point():
    # A start hundreds of mm off, in the direction that fools a local search, changes nothing.
    measurement, mechanism, truth = two_part_scene("spherical_translational", np.random.default_rng(12))
    far = hp.Mechanism(
        "far guess",
        (
            hp.JointSpec(
                "joint", "spherical_translational", ("s1", "s2"), truth["location"] + [400.0, -300.0, 0]
            ),
        ),
    )
    joint = hp.identify(measurement, far).joints[0]
    assert np.linalg.norm(joint.location - truth["location"]) < 1e-6


def test_the_default_sphere_on_line_starts_in_blocks_give_the_result_of_all_at_once(monkeypatch):
    """The grid's starts are solved in blocks of at most ``START_ROWS`` load-case rows (memory):
    independent problems, so K motions solved at once, all their starts in one block or one start
    per block, give what each motion solved alone gives (three motions of 40 load cases, their
    translations 0.05 mm off the exact joint; to 1e-9 mm, not to the bit, so that another BLAS's
    rounding passes: a start solved on the wrong motion puts it 0.011 mm off here)."""
    from hardpoints.joints import line

    rng = np.random.default_rng(21)
    centre, axis = np.array([30.0, -80.0, 150.0]), np.array([0.2, 1.0, 0.1])
    R, t = [], []
    for _ in range(3):
        R_k, t_k = joint_motion("spherical_translational", rng, 40, centre=centre, axis=axis)
        R.append(R_k)
        t.append(t_k + rng.normal(scale=0.05, size=t_k.shape))  # off the exact solution
    R_1_2, t_1_2 = np.stack(R), np.stack(t)
    marks = rng.normal(size=(4, 3)) * 100
    context = JointContext(("a", "b"), centre + [5.0, 5.0, 5.0], 0.05, marks, marks + 50.0)
    alone = [line.solve_line(R_1_2[k : k + 1], t_1_2[k : k + 1], context) for k in range(3)]
    stacked = line.solve_line(R_1_2, t_1_2, context)  # every start of every motion in one block
    monkeypatch.setattr(line, "START_ROWS", 1)  # one start of one motion per block
    in_blocks = line.solve_line(R_1_2, t_1_2, context)
    for solved in (stacked, in_blocks):
        for k, one in enumerate(alone):
            np.testing.assert_allclose(solved.location[k], one.location[0], rtol=0, atol=1e-9)
            np.testing.assert_allclose(solved.axis[k], one.axis[0], rtol=0, atol=1e-12)


def test_sphere_on_line_joints_estimated_together_are_found_as_each_alone(monkeypatch):
    """``estimate_joints`` solves the joints that slide on a line, with as many load cases, as one
    batch (``solve_lines``), and those that turn about a point (``solve_fixed_points``): two
    sphere-on-line joints (a tie rod, a strut) with their own lines and reference points, a ball
    joint and a bushing, noise-free, are found exactly, and with noise as each alone gives (to 1e-9
    mm: another BLAS's rounding passes; a start solved on the other motion puts it mm off); a
    sphere-on-line joint of another number of load cases beside them is estimated alone, and so is
    every joint where two motions hold more than ``BATCH_ROWS`` load-case rows."""
    import hardpoints.joints as joints

    rng = np.random.default_rng(31)
    truths = [
        (np.array([30.0, -80.0, 150.0]), np.array([0.2, 1.0, 0.1]), "spherical_translational", 9),
        (np.array([-200.0, 40.0, 600.0]), np.array([0.1, -0.3, 1.0]), "strut", 9),
        (np.array([10.0, 20.0, 30.0]), None, "spherical", 9),
        (np.array([-150.0, 300.0, 80.0]), None, "elastic", 9),
        (np.array([5.0, -60.0, 90.0]), np.array([1.0, 0.1, 0.2]), "spherical_translational", 12),
    ]
    calls = []

    def counted(name):
        solve = getattr(joints, name)

        def solve_counted(R, t, near):
            calls.append((name, len(R)))
            return solve(R, t, near)

        return solve_counted

    for name in ("solve_lines", "solve_fixed_points"):
        monkeypatch.setattr(joints, name, counted(name))

    for noise in (0.0, 0.05):
        kinds, motions, contexts = [], [], []
        for centre, axis, kind, n in truths:
            motion_kind = {"strut": "spherical_translational", "elastic": "spherical"}.get(kind, kind)
            R, t = joint_motion(motion_kind, rng, n, centre=centre, axis=axis)
            t = t + rng.normal(scale=noise, size=t.shape) * (np.arange(n) > 0)[:, None]
            marks = rng.normal(size=(4, 3)) * 100
            kinds.append(JOINT_TYPES[kind])
            motions.append(RelativeMotion(R, t, tuple(f"c{k}" for k in range(n)), 0))
            contexts.append(JointContext(("a", "b"), centre + [5.0, -5.0, 5.0], 0.05, marks, marks + 50.0))
        calls.clear()
        together = joints.estimate_joints(kinds, motions, contexts)
        assert sorted(calls) == [("solve_fixed_points", 2), ("solve_lines", 2)]  # of 9 load cases
        monkeypatch.setattr(joints, "BATCH_ROWS", 17)  # fewer rows than two motions hold: one by one
        calls.clear()
        one_by_one = joints.estimate_joints(kinds, motions, contexts)
        assert calls == []
        monkeypatch.setattr(joints, "BATCH_ROWS", 20_000)
        alone = [kind.estimate(m, c) for kind, m, c in zip(kinds, motions, contexts, strict=True)]
        for c, d in zip(one_by_one, alone, strict=True):
            np.testing.assert_array_equal(c.location, d.location)  # the same calls
        for (centre, axis, _, _), a, b in zip(truths, together, alone, strict=True):
            np.testing.assert_allclose(a.location, b.location, rtol=0, atol=1e-9)
            if axis is not None:
                np.testing.assert_allclose(a.axis, b.axis, rtol=0, atol=1e-12)
                assert a.extra["iterations"] == b.extra["iterations"]
            np.testing.assert_allclose(a.residuals_mm, b.residuals_mm, rtol=0, atol=1e-9)
            if noise == 0.0:
                assert np.linalg.norm(a.location - centre) < 1e-6
                if axis is not None:
                    assert _angle_deg(a.axis, axis) < 1e-6


def test_the_batched_sphere_on_line_solver_is_the_one_of_each_motion_alone():
    """``solve_lines`` of K motions, each with its reference point, gives what ``solve_line`` gives
    each alone (three motions of 30 load cases, 0.05 mm off their exact joints; to 1e-9 mm)."""
    from hardpoints.joints import line

    rng = np.random.default_rng(32)
    R, t, near, contexts = [], [], [], []
    for _ in range(3):
        centre, axis = rng.normal(size=3) * 200, rng.normal(size=3)
        R_k, t_k = joint_motion("spherical_translational", rng, 30, centre=centre, axis=axis)
        R.append(R_k)
        t.append(t_k + rng.normal(scale=0.05, size=t_k.shape))
        near.append(centre + rng.normal(size=3) * 10)
        marks = rng.normal(size=(4, 3)) * 100
        contexts.append(JointContext(("a", "b"), near[-1], 0.05, marks, marks + 50.0))
    batch = line.solve_lines(np.stack(R), np.stack(t), np.stack(near))
    for k in range(3):
        one = line.solve_line(R[k][None], t[k][None], contexts[k])
        np.testing.assert_allclose(batch.location[k], one.location[0], rtol=0, atol=1e-9)
        np.testing.assert_allclose(batch.axis[k], one.axis[0], rtol=0, atol=1e-12)
        assert batch.extra["iterations"][k] == one.extra["iterations"][0]


def test_a_singular_step_of_one_problem_does_not_stop_the_others_of_its_batch():
    """Levenberg-Marquardt on a batch (the joints of a mechanism solved as one): problem 0's damped
    normal matrix is exactly singular at the first step (``[[v, v], [v, v]]``, ``v = 1 + 1e-6``, the
    damping of a unit diagonal), so it stays where it started; problem 1, a quadratic ``|x - c|^2``,
    still reaches its minimum ``c`` as it does alone."""
    from hardpoints.joints._base import levenberg_marquardt_normal

    v = 1.0 + 1e-6 * 1.0
    c = np.array([3.0, -2.0])

    def normal(x):
        (points,) = x
        A = np.stack([[[1.0, v], [v, 1.0]], np.eye(2)])
        g = np.stack([np.ones(2), points[1] - c])
        cost = np.array([1.0, float((points[1] - c) @ (points[1] - c))])
        return A, g, cost

    def retract(x, step):
        return (x[0] + step,)

    start = np.zeros((2, 2))
    (x,), iterations = levenberg_marquardt_normal(normal, (start,), retract)
    np.testing.assert_array_equal(x[0], start[0])
    assert iterations[0] == 0
    np.testing.assert_allclose(x[1], c, rtol=0, atol=1e-12)
    (alone,), _ = levenberg_marquardt_normal(
        lambda x: tuple(a[1:] for a in normal((np.vstack([start[:1], x[0]]),))), (start[1:],), retract
    )
    np.testing.assert_array_equal(x[1], alone[0])


def test_the_grid_sums_over_directions_are_the_einsum_over_them():
    """``_quadratic_in_directions`` is ``sum_ij U_gi U_gj T_kiajb``, ``_vector_quadratic_in_directions``
    ``sum_ij U_gi U_gj S_kiaj`` (here against ``np.einsum``, to rounding: they sum in einsum's order,
    to the bit on this machine's numpy)."""
    from hardpoints.joints import line

    rng = np.random.default_rng(33)
    U = line._grid(line.GRID_DIRECTIONS)[0]
    T = rng.normal(size=(3, 3, 3, 3, 3)) * 10.0
    expected = np.einsum("gi,gj,kiajb->kgab", U, U, T)
    np.testing.assert_allclose(line._quadratic_in_directions(U, T), expected, rtol=1e-13, atol=1e-13 * 10)
    S = rng.normal(size=(3, 3, 3, 3)) * 10.0
    expected = np.einsum("gi,gj,kiaj->kga", U, U, S)
    np.testing.assert_allclose(line._vector_quadratic_in_directions(U, S), expected, rtol=1e-13, atol=1e-12)


def test_the_sphere_on_line_normal_equations_from_moments_are_those_of_the_full_residuals():
    """``_line_normal`` builds ``J^T J``, ``J^T r`` and ``|r|^2`` from the 12 x 12 moments of the
    motion; the same from the residuals and Jacobian of every load case (``_line_residuals``)."""
    from hardpoints.joints import line

    rng = np.random.default_rng(5)
    D, e = rng.normal(size=(3, 60, 3, 3)), rng.normal(size=(3, 60, 3)) * 20
    c, u = rng.normal(size=(3, 3)) * 100, rng.normal(size=(3, 3))
    u /= np.linalg.norm(u, axis=-1, keepdims=True)
    r, J = line._line_residuals(D, e, c, u)
    A, g, cost = line._line_normal(line._line_moments(D, e), c, u)
    JT = np.swapaxes(J, 1, 2)
    np.testing.assert_allclose(A, JT @ J, rtol=1e-12, atol=1e-12 * np.abs(A).max())
    np.testing.assert_allclose(g, (JT @ r[..., None])[..., 0], rtol=1e-12, atol=1e-12 * np.abs(g).max())
    np.testing.assert_allclose(cost, (r * r).sum(axis=-1), rtol=1e-12)


def test_the_default_sphere_on_line_solution_is_a_minimum_of_the_full_residuals():
    """Found on the moments and polished on the full residuals, the line is where the full cost's
    gradient vanishes (to rounding) and no nearby line has a lower cost."""
    from hardpoints.joints import line

    rng = np.random.default_rng(8)
    centre, axis = np.array([30.0, -80.0, 150.0]), np.array([0.2, 1.0, 0.1])
    R, t = joint_motion("spherical_translational", rng, 400, centre=centre, axis=axis)
    t = t + rng.normal(scale=0.02, size=t.shape)
    marks = rng.normal(size=(4, 3)) * 100
    context = JointContext(("a", "b"), centre + [5.0, 5.0, 5.0], 0.02, marks, marks + 50.0)
    found = line.solve_line(R[None], t[None], context)
    D, e = line._centred(R[None], t[None])
    r, J = line._line_residuals(D, e, found.location, found.axis)
    gradient = np.einsum("kni,kn->ki", J, r)[0]
    scale = np.linalg.norm(J[0], axis=0) * np.linalg.norm(r[0])
    assert (np.abs(gradient) <= 1e-9 * scale).all(), gradient / scale
    cost = (r * r).sum()
    for step in np.eye(5) * 1e-5:
        for sign in (1.0, -1.0):
            c, u = line._step_line((found.location, found.axis), sign * step[None])
            assert (line._line_residuals(D, e, c, u)[0] ** 2).sum() >= cost


def test_the_moments_iterations_stop_at_their_rounding_where_they_would_go_on_refusing_steps(monkeypatch):
    """With ``MOMENT_FLOOR`` the moments' Levenberg-Marquardt stops where the cost's rounding refuses
    a step the model says gains almost nothing: at the same minimum (to the moments' rounding) as
    when it climbs the damping until the step is tiny, in fewer iterations; the full residuals' polish
    then puts both on the same line to the last bits."""
    from hardpoints.joints import line

    rng = np.random.default_rng(3)
    centre, axis = np.array([-40.0, 120.0, 60.0]), np.array([0.1, 0.3, 1.0])
    R, t = joint_motion("strut", rng, 9, centre=centre, axis=axis)
    t = t + rng.normal(scale=0.02, size=t.shape)
    D, e = line._centred(R[None], t[None])
    moments = line._line_moments(D, e)
    starts = line._grid(line.GRID_DIRECTIONS)[0][[0, 100, 200, 300]]  # four lines, four minima or one
    c0 = np.zeros((4, 3))
    stopped, n_stopped = line._moment_steps(np.repeat(moments, 4, axis=0), (c0, starts))
    monkeypatch.setattr(line, "MOMENT_FLOOR", 0.0)
    climbed, n_climbed = line._moment_steps(np.repeat(moments, 4, axis=0), (c0, starts))
    assert n_stopped.max() < n_climbed.max()
    cost = [line._line_normal(np.repeat(moments, 4, axis=0), *x)[2] for x in (stopped, climbed)]
    np.testing.assert_allclose(cost[0], cost[1], rtol=1e-9)
    owner = np.zeros(4, dtype=int)
    polished = [line._polished(D, e, None, owner, x)[0] for x in (stopped, climbed)]
    np.testing.assert_allclose(polished[0][0], polished[1][0], rtol=0, atol=1e-9)
    np.testing.assert_allclose(np.abs(polished[0][1] @ polished[1][1].T).diagonal(), 1.0, rtol=0, atol=1e-12)


def test_the_parts_noise_factors_formed_once_are_those_of_each_context():
    """``mark_factors`` of several parts at once: each part's ``1/n``, centroid and pseudo-inverse
    inertia as a context of that part alone forms them (to the bit), the inertia's inverse that of
    its sum over the marks (``sum |a|^2 I - a a^T``, to 1e-12); a context given them covers a point
    as one that forms them."""
    from hardpoints.joints._base import mark_factors

    rng = np.random.default_rng(40)
    parts = [rng.normal(size=(n, 3)) * 80 + rng.normal(size=3) * 300 for n in (3, 4, 6)]
    together = mark_factors(parts)
    for marks, (inv_n, centre, J_inv) in zip(parts, together, strict=True):
        alone = JointContext(("a", "b"), marks[0], 0.05, marks, parts[0]).factors[0]
        assert inv_n == alone[0] == 1.0 / len(marks)
        np.testing.assert_array_equal(centre, alone[1])
        np.testing.assert_array_equal(J_inv, alone[2])
        a = marks - marks.mean(axis=0)
        inertia = sum(float(v @ v) * np.eye(3) - np.outer(v, v) for v in a)
        np.testing.assert_allclose(J_inv @ inertia, np.eye(3), rtol=0, atol=1e-12)
    given = JointContext(("a", "b"), parts[1][0], 0.05, parts[1], parts[2], factors=tuple(together[1:]))
    formed = JointContext(("a", "b"), parts[1][0], 0.05, parts[1], parts[2])
    x = rng.normal(size=3) * 100
    np.testing.assert_array_equal(given.point_covariance(x), formed.point_covariance(x))


def test_a_far_start_stops_in_its_slow_tail_and_the_estimate_is_the_one_without_the_rule(monkeypatch):
    """``MOMENT_FAR``: a grid start far above its motion's lowest, in the slow tail of a large-residual
    minimum, stops there; the line and centre found are those, to the bit, of the starts all run to
    their end (``MOMENT_FAR`` infinite), in fewer iterations where the rule stopped one; and on
    noise-free motions the true joint (twelve motions of 9 load cases, 0.02 mm noise)."""
    from hardpoints.joints import line

    rng = np.random.default_rng(12)
    fewer = 0
    for noise in (0.02, 0.0):
        for _ in range(6):
            centre, axis = rng.normal(size=3) * 200, rng.normal(size=3)
            R, t = joint_motion("spherical_translational", rng, 9, centre=centre, axis=axis)
            t = t + rng.normal(scale=noise, size=t.shape) * (np.arange(9) > 0)[:, None]
            marks = rng.normal(size=(4, 3)) * 100
            context = JointContext(("a", "b"), centre + 5.0, 0.02, marks, marks + 50.0)
            stopped = line.solve_line(R[None], t[None], context)
            monkeypatch.setattr(line, "MOMENT_FAR", np.inf)
            run_out = line.solve_line(R[None], t[None], context)
            monkeypatch.undo()
            np.testing.assert_array_equal(stopped.location, run_out.location)
            np.testing.assert_array_equal(stopped.axis, run_out.axis)
            assert stopped.extra["iterations"][0] <= run_out.extra["iterations"][0]
            fewer += stopped.extra["iterations"][0] < run_out.extra["iterations"][0]
            if noise == 0.0:
                np.testing.assert_allclose(stopped.location[0], centre, rtol=0, atol=1e-6)
                assert _angle_deg(stopped.axis[0], axis) < 1e-6
    assert fewer >= 1


# ------------------------------------------------------------------------------- degenerate motions
def test_spherical_from_rotations_about_one_axis_is_flagged():
    measurement, _, truth = two_part_scene("revolute", np.random.default_rng(6))
    mechanism = hp.Mechanism("one axis", (hp.JointSpec("joint", "spherical", ("s1", "s2")),))
    result = hp.identify(measurement, mechanism)
    joint = result.joints[0]
    assert not joint.well_determined
    (note,) = [note for note in joint.notes if "turn about one axis" in note]
    # The direction named is the rotation axis (printed to 3 decimals).
    named = np.array([float(v) for v in re.search(r"one axis \[([^\]]*)\]", note).group(1).split(",")])
    assert _angle_deg(named, truth["axis"]) < 0.1
    # The first-order covariance cannot be computed: null, and the result says so.
    assert np.isnan(joint.covariance_mm2).all()
    assert any("first-order uncertainty cannot be computed" in w for w in result.warnings)


def test_revolute_without_rotation_is_flagged():
    measurement, _, _ = two_part_scene("prismatic", np.random.default_rng(8))
    mechanism = hp.Mechanism("no turn", (hp.JointSpec("joint", "revolute", ("s1", "s2")),))
    joint = hp.identify(measurement, mechanism).joints[0]
    assert not joint.well_determined
    assert any("barely rotates" in note for note in joint.notes)


def test_sphere_on_line_without_travel_is_flagged():
    measurement, _, _ = two_part_scene("spherical", np.random.default_rng(9))
    mechanism = hp.Mechanism("no slide", (hp.JointSpec("joint", "spherical_translational", ("s1", "s2")),))
    joint = hp.identify(measurement, mechanism).joints[0]
    assert not joint.well_determined
    assert "barely slides" in " ".join(joint.notes)


def test_wrong_joint_type_shows_in_the_residual():
    measurement, _, _ = two_part_scene("spherical", np.random.default_rng(10))
    mechanism = hp.Mechanism("wrong", (hp.JointSpec("joint", "revolute", ("s1", "s2")),))
    joint = hp.identify(measurement, mechanism).joints[0]
    assert joint.rms_residual_mm > 1.0
    assert any("not that of an ideal revolute" in note for note in joint.notes)


def test_elastic_joint_reports_its_deflection():
    rng = np.random.default_rng(13)
    base, _, truth = two_part_scene("spherical", rng, body_motion=False)
    # Move every mark of s2 by a known offset in each load case: a bushing deflecting by up to 1 mm.
    offsets = rng.uniform(-1, 1, size=(len(base.load_cases), 3)) / np.sqrt(3)
    offsets[0] = 0.0
    points = base.points.copy()
    points[:, 1] += offsets[:, None, :]
    measurement = hp.Measurement(points, base.load_cases, base.parts, base.marks)
    mechanism = hp.Mechanism("bushing", (hp.JointSpec("joint", "elastic", ("s1", "s2")),))
    joint = hp.identify(measurement, mechanism).joints[0]
    # Pure translations of S2: the least-moving point moves by exactly the offsets.
    assert joint.extra["deflection_max_mm"] == pytest.approx(np.linalg.norm(offsets, axis=1).max(), rel=0.2)
    assert np.linalg.norm(joint.location - truth["location"]) < 20.0
