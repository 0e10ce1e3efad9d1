"""``hardpoints demo``: the paper's validation, end to end through the files."""

import json

import numpy as np
import pytest

import hardpoints as hp
from hardpoints.demo import PAPER_TABLE_1, compare, run_demo
from hardpoints.io.model import read_model
from hardpoints.result import JointResult, Result


@pytest.fixture(scope="module")
def demo():
    return run_demo()


@pytest.fixture(scope="module")
def written(demo, tmp_path_factory):
    """The demo's files, written as ``hardpoints demo`` writes them."""
    folder = tmp_path_factory.mktemp("demo")
    paths = hp.io.demo_paths(folder)
    outputs = hp.io.check_outputs(paths)
    files = hp.io.demo_files(demo, paths)
    hp.io.write_outputs((outputs[kind], files[kind]) for kind in paths)
    return paths


def test_demo_writes_every_file_into_its_folder(demo, written):
    for kind in ("measurement", "truth", "mechanism", "result", "fit", "comparison"):
        assert written[kind].stat().st_size > 0, kind
    assert hp.io.read_fit(written["fit"])["schema"] == "hardpoints.fit/1"
    assert json.loads(written["comparison"].read_text())["rows"][0]["name"] == demo.rows[0].name


def test_demo_covers_the_papers_table_in_nine_positions(demo):
    assert len(demo.load_cases) == 9 and demo.reference == "fz4000_rack0"
    assert {(r.s1, r.s2, r.type) for r in demo.rows} == set(PAPER_TABLE_1)
    assert demo.residuals["force_N"] < 1e-6 and demo.residuals["constraint_mm"] < 1e-9


def test_demo_finds_ideal_joints_exactly_and_elastic_ones_where_their_deflections_put_them(
    demo, predicted_bias
):
    from hardpoints import sim

    simulation = sim.simulate(read_model("mcpherson"), fz=[1000.0, 4000.0, 7000.0], rack=[-40.0, 0.0, 40.0])
    predicted = predicted_bias(simulation)
    for row in demo.rows:
        if row.paper_error_mm == 0.0:
            assert row.location_error_mm < 1e-4, row.name
            continue
        expected = np.linalg.norm(predicted[row.name]["location"] - simulation.truth.joint(row.name).location)
        # exact for a bushing (a linear least-squares problem), first order for the strut
        tolerance = 1e-6 if row.type == "elastic" else 0.01 * expected
        assert abs(row.location_error_mm - expected) < tolerance, row.name


def test_demo_fit_finds_every_joint_from_a_start_3_to_8_mm_off_to_the_simulators_truth(demo):
    # noise-free: the fit of the model to the marks and the loads recovers the simulator's truth
    # (the true model), bushings and strut included, where identify is millimetres off
    truth = demo.simulation.model
    fitted = demo.fit.model
    for row in demo.rows:
        assert row.fit_error_mm < 1e-6, row.name
        assert row.fit_axis_error_deg is None or row.fit_axis_error_deg < 1e-6, row.name
        assert row.fit_error_mm <= row.fit_error_95_mm, row.name
    for name in ("front_bushing", "rear_bushing", "top_mount"):
        np.testing.assert_allclose(fitted.hardpoints[name], truth.hardpoints[name], atol=1e-6)
    assert all(parameter.determined for parameter in demo.fit.parameters)
    start = {p.name: p.start for p in demo.fit.parameters}
    for name in ("front_bushing", "rear_bushing", "top_mount"):  # the start was 3 to 8 mm off
        offset = np.array([start[f"{name}.{axis}"] for axis in "xyz"]) - truth.hardpoints[name]
        assert 3.0 <= np.linalg.norm(offset) <= 8.0, name
    stiffness = {b.name: b.stiffness for b in fitted.bushings}
    for bushing in truth.bushings:
        np.testing.assert_allclose(stiffness[bushing.name], bushing.stiffness, rtol=1e-6)


def test_demo_table_has_a_header_and_one_line_per_joint(demo):
    lines = demo.to_text().splitlines()
    assert lines[0].split()[:3] == ["S1", "S2", "joint"]
    assert len(lines) == 2 + len(demo.rows)
    assert demo.table()[1][:3] == [demo.rows[0].s1, demo.rows[0].s2, demo.rows[0].type]


def test_demo_writes_the_truth_and_the_result_as_result_files(demo, written):
    truth, result = hp.read_result(written["truth"]), hp.read_result(written["result"])
    assert truth.kind == "truth" and result.kind == "identification"
    assert [j.name for j in truth.joints] == [row.name for row in demo.rows]
    assert compare(result, truth, demo.fit) == demo.rows  # the files hold what was compared


def _joints(*joints, kind="identification"):
    return Result(
        mechanism="m", source=None, reference_load_case="0", load_cases=("0",), noise_mm=0.02,
        noise_source="", parts=[], kind=kind, uncertainty_method="none",
        joints=[JointResult(name=n, type=t, parts=("spindle", "front_arm"), location=None if x is None else
                            np.array(x, dtype=float), axis=None if a is None else np.array(a, dtype=float),
                            residuals_mm=np.full(1, np.nan), trajectory_mm=np.full((1, 3), np.nan))
                for n, t, x, a in joints],
    )  # fmt: skip


def test_compare_measures_locations_and_axes_against_the_truth():
    tilt = np.radians(2.0)
    truth = _joints(
        ("ball", "spherical", [0, 0, 0], None),
        ("hinge", "revolute", [0, 0, 0], [0, 0, 1]),
        ("slider", "prismatic", None, [1, 0, 0]),
        kind="truth",
    )
    found = _joints(
        ("slider", "prismatic", None, [-np.cos(tilt), np.sin(tilt), 0]),  # the sign of an axis is no error
        ("hinge", "revolute", [3, 4, 100], [0, 0, 1]),  # along its own axis: no error, 5 mm across
        ("ball", "spherical", [1, 2, 2], None),
    )
    rows = {row.name: row for row in compare(found, truth)}
    assert [row.name for row in compare(found, truth)] == ["ball", "hinge", "slider"]  # the truth's order
    assert rows["ball"].location_error_mm == pytest.approx(3.0) and rows["ball"].axis_error_deg is None
    assert rows["hinge"].location_error_mm == pytest.approx(5.0) and rows["hinge"].axis_error_deg == 0.0
    assert rows["slider"].location_error_mm is None
    assert rows["slider"].axis_error_deg == pytest.approx(2.0)
    assert rows["ball"].paper_error_mm == 0.0 and rows["hinge"].paper_error_mm is None
    with pytest.raises(KeyError, match="no joint 'extra'"):
        compare(_joints(), _joints(("extra", "spherical", [0, 0, 0], None), kind="truth"))
