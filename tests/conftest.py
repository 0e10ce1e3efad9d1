"""Fixtures shared by the tests: the command line run in-process, and snapshots of folders."""

from __future__ import annotations

import hashlib
import os
from dataclasses import dataclass
from pathlib import Path

import pytest


@dataclass(frozen=True)
class CliRun:
    """What one ``hardpoints`` command did: its exit status and what it printed."""

    code: int
    stdout: str
    stderr: str

    def one_line_error(self, *fragments: str) -> str:
        """Assert a one-line ``hardpoints: error: ...`` on stderr holding every fragment; return it."""
        assert self.stderr.count("\n") == 1, self.stderr
        assert self.stderr.startswith("hardpoints: error: "), self.stderr
        assert "Traceback" not in self.stderr + self.stdout
        for fragment in fragments:
            assert fragment in self.stderr, (fragment, self.stderr)
        return self.stderr


@pytest.fixture
def cli(capsys, monkeypatch):
    """Run ``hardpoints ARGS...`` in this process (fast); ``cli(*args, cwd=path)``."""
    from hardpoints.cli import main

    def run(*args: object, cwd: str | os.PathLike[str] | None = None) -> CliRun:
        if cwd is not None:
            monkeypatch.chdir(cwd)
        capsys.readouterr()
        try:
            main([str(a) for a in args])
            code = 0
        except SystemExit as exit_:
            code = exit_.code if isinstance(exit_.code, int) else (0 if exit_.code is None else 1)
        out = capsys.readouterr()
        return CliRun(code, out.out, out.err)

    return run


@pytest.fixture
def snapshot():
    """``snapshot(folder)``: see :func:`take_snapshot`."""
    return take_snapshot


def take_snapshot(folder: str | os.PathLike[str]) -> dict[str, tuple]:
    """Every entry under ``folder``: kind, content hash, mode and mtime, link target.

    Two snapshots are equal when no file changed, appeared or disappeared (temporaries included).
    """
    out: dict[str, tuple] = {}
    root = Path(folder)
    for path in sorted(root.rglob("*")):
        key = str(path.relative_to(root))
        stat = path.lstat()
        if path.is_symlink():
            out[key] = ("link", os.readlink(path))
        elif path.is_file():
            out[key] = ("file", hashlib.sha256(path.read_bytes()).hexdigest(), stat.st_mode, stat.st_mtime_ns)
        elif path.is_dir():
            out[key] = ("dir", stat.st_mode)
        else:
            out[key] = ("special", stat.st_mode)
    return out


@pytest.fixture(scope="session")
def predicted_bias():
    """``predicted_bias(simulation)``: where the geometric estimate of each elastic and strut joint
    must land, predicted from the simulator's body poses and bushing deflections alone.

    - ``elastic`` (a bushing, the least-moving point): exactly, since the problem is linear. The
      centre ``c1`` fixed on S1 and the centre carried by S2 (``c2_l`` seen from S1) differ by the
      deflection ``w_l``; with ``A_l = R_l - I`` the least-moving point is
      ``c1 - (sum A_l^T A_l)^-1 sum A_l^T (w_l - R_l w_ref)``.
    - ``strut`` (the top mount on the strut axis): to first order, ``-J^+ r`` from the truth, with
      ``r`` the distances of the top mount's positions (seen from the spindle) to the true axis,
      which the top-mount deflection bends, and ``J`` their Jacobian in (centre, axis angles).

    Returns a dict: joint name -> ``{"location": (3,) mm, "axis": (3,) or None}``, in the frame of
    the reference load case.
    """
    import numpy as np

    def relative(simulation, s1, s2):
        eq, ref = simulation.equilibrium, simulation.load_cases.index(simulation.reference)
        k1, k2 = eq.bodies.index(s1), eq.bodies.index(s2)
        R1, t1, R2, t2 = eq.R_g_b[:, k1], eq.t_g_b[:, k1], eq.R_g_b[:, k2], eq.t_g_b[:, k2]

        def seen_from_s1(g):  # global points (L, 3) of each load case -> S1's frame (reference)
            return np.einsum("ij,lkj,lk->li", R1[ref], R1, g - t1) + t1[ref]

        R = np.einsum("ij,lkj,lkm,nm->lin", R1[ref], R1, R2, R2[ref])  # S2 seen from S1
        origin = seen_from_s1(t2 - np.einsum("lij,jk,k->li", R2, R2[ref].T, t2[ref]))
        return R, origin, seen_from_s1, (R1[ref], t1[ref]), (R2, t2)

    def elastic(simulation, joint):
        centre = simulation.model.element(joint["model_element"]).centre
        R, _, seen_from_s1, (R1_ref, t1_ref), (R2, t2) = relative(simulation, *joint["parts"])
        ref = simulation.load_cases.index(simulation.reference)
        c1 = R1_ref @ centre + t1_ref
        w = seen_from_s1(np.einsum("lij,j->li", R2, centre) + t2) - c1
        A = R - np.eye(3)
        rhs = w - np.einsum("lij,j->li", R, w[ref])
        location = c1 - np.linalg.solve(np.einsum("lki,lkj->ij", A, A), np.einsum("lki,lk->i", A, rhs))
        return {"location": location, "axis": None}

    def direction(theta, phi):
        return np.array([np.sin(theta) * np.cos(phi), np.sin(theta) * np.sin(phi), np.cos(theta)])

    def strut(simulation, joint):
        R, t, *_ = relative(simulation, *joint["parts"])

        def residuals(x):
            c, u = x[:3], direction(*x[3:])
            d = np.einsum("lij,j->li", R, c) + t
            d -= d.mean(axis=0)
            return (d - np.outer(d @ u, u)).ravel()

        u = np.asarray(joint["axis"], dtype=float)
        x0 = np.r_[joint["location"], np.arccos(u[2]), np.arctan2(u[1], u[0])]
        h = 1e-6
        J = np.stack([(residuals(x0 + h * e) - residuals(x0 - h * e)) / (2 * h) for e in np.eye(5)], axis=1)
        x = x0 + np.linalg.lstsq(J, -residuals(x0), rcond=None)[0]
        return {"location": x[:3], "axis": direction(*x[3:])}

    def predict(simulation):
        out = {}
        for true in simulation.truth.joints:  # a Result of kind "truth"
            joint = {"name": true.name, "type": true.type, "parts": list(true.parts)}
            joint |= {
                "location": true.location,
                "axis": true.axis,
                "model_element": true.extra["model_element"],
            }
            if joint["type"] == "elastic":
                out[joint["name"]] = elastic(simulation, joint)
            elif joint["type"] == "strut":
                out[joint["name"]] = strut(simulation, joint)
        return out

    return predict


def pytest_configure(config):
    """Under CI, hypothesis runs the same examples every time (a failure there is reproducible);
    elsewhere it explores new ones on every run. Under pytest-xdist, the units of work (the groups
    of :func:`pytest_collection_modifyitems`, and each test outside one) are handed out in the
    order of the collection, which that hook sorts longest first: by default ``--dist loadgroup``
    would instead hand out every group of several tests before any test alone (it sorts the units
    by their number of tests), the longest tests, which stand alone, last."""
    import os

    from hypothesis import settings

    settings.register_profile("ci", derandomize=True)
    if os.environ.get("CI", "").lower() not in ("", "0", "false"):
        settings.load_profile("ci")
    if getattr(config.option, "loadscopereorder", None):
        config.option.loadscopereorder = False


def _module_fixtures(item: pytest.Item) -> list[str]:
    """The module-scoped fixtures ``item`` uses."""
    defs = getattr(item, "_fixtureinfo", None)
    if defs is None:
        return []
    return [name for name, fixtures in defs.name2fixturedefs.items() if fixtures[-1].scope == "module"]


@pytest.hookimpl(tryfirst=True)
def pytest_collection_modifyitems(config, items):
    """Under pytest-xdist (``--dist loadgroup``, ``pyproject.toml``): the tests of a module that
    share a module-scoped fixture (a simulation, an identification, a browser) go to one worker as
    one unit, so that the fixture is built once, not on every worker and again each time the
    module's tests come back to a worker; and the longest tests (``LONG_FIRST``) start first, so
    that no worker is left finishing one alone. It changes which worker runs a test and when, never
    what it does: each test still stands alone (docs/design.md, "Tests")."""
    for item in items:
        if item.get_closest_marker("xdist_group") is None and _module_fixtures(item):
            item.add_marker(pytest.mark.xdist_group(item.nodeid.split("::")[0]))
    rank = {name: k for k, name in enumerate(LONG_FIRST)}
    items.sort(key=lambda item: rank.get(item.nodeid.split("[")[0], len(rank)))


#: The tests that take longest, longest first: ``python -m pytest -p no:cacheprovider -q -n 2
#: --durations=80`` on 2026-12-25 (a shared machine, 69% of two cores: the order, not the seconds),
#: those over 15 s, less the sweeps of tests/test_screening.py (now the closed form's, under a second
#: each) and the second test of the browser's example tab (which the first loads for both); after
#: them those of the earlier list under 15 s, in their earlier order.
LONG_FIRST = (
    "tests/test_plan.py::test_docs_quote_what_plan_check_prints",
    "tests/validation/test_exudyn_corner.py::test_95_percent_regions_of_ideal_joints_cover_exudyns_truth",
    "tests/validation/test_exudyn_bump.py::test_the_bump_sigma_holds_exudyns_instant_values_and_is_tight",
    "tests/test_readme.py::test_the_readmes_benchmark_command_runs",
    "tests/joints/test_likelihood_mechanism.py::test_the_together_95_percent_regions_hold_the_truth_in_95_percent_of_the_draws_they_determine",
    "tests/test_suspension_rack.py::test_docs_quote_what_steer_ratio_check_prints",
    "tests/test_joint_type_selection.py::test_each_true_type_among_the_six_candidates_is_chosen_within_its_false_alarm_budget",
    "tests/test_suspension.py::test_docs_quote_what_suspension_check_prints",
    "tests/test_static.py::test_mypy_finds_no_error_in_the_package",
    "tests/report/test_browser.py::test_the_report_loads_with_no_console_error",
    "tests/test_joint_type_selection.py::test_each_true_type_moved_through_its_freedoms_is_chosen_in_95_percent_of_200_draws",
    "tests/test_readme.py::test_the_reference_independence_quoted_is_what_the_script_prints",
    "tests/test_suspension_rack.py::test_rack_curves_sigma_counts_the_rack_travel_error_over_noisy_identifications",
    "tests/test_suspension.py::test_noise_is_within_the_propagated_sigma",
    "tests/report/test_browser.py::test_the_joint_table_fits_a_1400_px_window",
    "tests/test_readme.py::test_readme_commands_run_in_order",
    "tests/test_suspension.py::test_the_analytic_sigma_is_the_scatter_of_noisy_copies",
    "tests/fit/test_coverage.py::test_every_determined_parameters_intervals_hold_the_truth_in_95_percent_of_draws",
    "tests/test_result.py::test_a_result_the_reader_accepts_makes_a_report",
    "tests/io/test_result_schema.py::test_the_reader_and_the_schema_accept_and_refuse_the_same_mutations",
    "tests/test_uncertainty.py::test_error_95_of_bushings_and_the_strut_holds_the_truth_on_the_simulator_as_the_readme_says",
    "tests/validation/test_joint_type_rates.py::test_a_few_draws_of_a_case_fill_one_row_per_joint",
    "tests/validation/test_exudyn_steer.py::test_docs_quote_the_exudyn_steer_table_as_printed",
    "tests/validation/test_exudyn_steer.py::test_the_noise_free_steer_axis_is_exudyns_within_its_sigma",
    "tests/fit/test_fit.py::test_four_starts_reach_the_same_optimum_within_a_tenth_of_a_sigma",
    "tests/test_joint_type_selection.py::test_a_sphere_on_line_turned_a_little_tests_the_slide_against_it",
    "tests/test_noise.py::test_ml_error_is_the_cramer_rao_bound_of_the_model_its_regions_cover_and_weighting_helps",
    "tests/test_readme.py::test_the_tracking_sweep_quoted_in_docs_c3d_is_what_the_script_prints",
    "tests/test_result.py::test_the_schema_1_reader_accepts_and_refuses_what_its_schema_does",
    "tests/test_result.py::test_a_hand_edited_result_reads_or_names_its_bad_field",
    "tests/test_suspension.py::test_the_analytic_sigma_equals_central_differences_over_every_mark_coordinate",
    "tests/validation/test_exudyn_corner.py::test_docs_quote_the_table_as_printed",
    "tests/test_cli_batch.py::test_sigterm_keeps_the_finished_results_whole_writes_no_summary_and_says_so",
    "tests/fit/test_fit.py::test_the_double_wishbone_converges_with_every_hardpoint_free",
    "tests/test_readme.py::test_the_profile_script_accounts_for_identify",
    "tests/test_cli.py::test_demo_prints_the_papers_table_beside_this_run",
    "tests/test_uncertainty.py::test_95_percent_regions_hold_the_truth_at_2000_load_cases",
    "tests/joints/test_likelihood.py::test_ml_error_is_the_cramer_rao_bound_and_its_95_percent_region_covers",
    "tests/test_stats.py::test_the_f_survival_function_is_the_exact_sum_to_1e_12",
    "tests/test_readme.py::test_the_readme_demo_table_is_what_the_demo_prints",
    "tests/test_joint_type_selection.py::test_the_nested_test_of_a_hinge_inside_a_sliding_hinge_raises_false_alarms_at_its_level",
    "tests/joints/test_likelihood.py::test_model_test_p_values_are_uniform_on_the_right_model",
    "tests/test_uncertainty.py::test_95_percent_regions_hold_the_truth_95_percent_of_the_time",
    "tests/test_readme.py::test_the_screening_rates_quoted_are_what_the_script_prints",
    "tests/test_plan_fit.py::test_docs_quote_what_plan_stiffness_check_predicts",
    "tests/validation/test_exudyn_corner.py::test_fit_of_exudyns_marks_reaches_one_optimum_from_every_start",
    "tests/test_uncertainty.py::test_residual_noise_is_the_mean_squared_residual_over_noise_draws",
    "tests/test_joint_type_selection.py::test_the_double_wishbone_pivots_come_out_revolute",
    "tests/test_batch_benchmark.py::test_the_benchmark_runs_and_prints_the_lines_the_docs_show",
    "tests/test_cli.py::test_simulate_to_iges_identifies_like_csv",
    "tests/test_noise.py::test_closed_form_95_percent_regions_cover_under_the_model",
)
