"""``hardpoints fit``: outputs checked before the work, written all or nothing, one-line errors."""

import copy
import json

import numpy as np
import pytest
from fit_cases import model_with_free, perturbed, simulated

from hardpoints import io
from hardpoints.io.fit import model_toml
from hardpoints.io.loads import loads_csv_text
from hardpoints.io.model import model_from_document, read_model


@pytest.fixture(scope="module")
def corner(tmp_path_factory):
    """marks.csv, loads.csv and corner.toml (a perturbed start) of a double wishbone at 0.02 mm."""
    folder = tmp_path_factory.mktemp("corner")
    truth = model_with_free("double-wishbone", ["lower_ball", "coil_over.rate"])
    simulation, loads = simulated(truth, noise_mm=0.02, seed=7)
    io.write_measurement_csv(simulation.measurement, folder / "marks.csv")
    (folder / "loads.csv").write_text(loads_csv_text(loads), encoding="utf-8")
    (folder / "corner.toml").write_text(model_toml(perturbed(truth, 7)), encoding="utf-8")
    return folder, truth


def test_fit_writes_the_result_and_the_fitted_model_and_prints_the_parameters(cli, corner):
    folder, truth = corner
    run = cli(
        "fit", "marks.csv", "--model", "corner.toml", "--inputs", "loads.csv",
        "--output", "fit.json", "--model-out", "fitted.toml", cwd=folder,
    )  # fmt: skip
    assert run.code == 0, run.stderr
    assert "lower_ball.x" in run.stdout and "->" in run.stdout and "N/mm" in run.stdout
    data = json.loads((folder / "fit.json").read_text())
    assert data["schema"] == "hardpoints.fit/1" and data["converged"]
    fitted = read_model(folder / "fitted.toml")
    assert abs(fitted.springs[0].rate - 85.0) < 5 * data["parameters"][3]["sigma"]
    np.testing.assert_allclose(fitted.element("lower_ball").centre, truth.hardpoints["lower_ball"], atol=0.5)
    rerun = cli("simulate", str(folder / "fitted.toml"), "-o", str(folder / "again.csv"), "-q")
    assert rerun.code == 0, rerun.stderr


def test_an_unknown_free_name_is_one_line_and_status_1(cli, corner):
    folder, truth = corner
    document = copy.deepcopy(truth.document)
    document["fit"] = {"free": ["lower_ball"]}
    text = model_toml(model_from_document(document, "x")).replace('"lower_ball"]', '"lower_bal"]')
    (folder / "bad.toml").write_text(text, encoding="utf-8")
    run = cli("fit", "marks.csv", "--model", "bad.toml", "--inputs", "loads.csv", cwd=folder)
    assert run.code == 1
    run.one_line_error("bad.toml: fit.free[0]: unknown name 'lower_bal'")


def test_a_load_case_missing_from_the_loads_file_is_named(cli, corner):
    folder, _ = corner
    lines = (folder / "loads.csv").read_text().splitlines()
    (folder / "short.csv").write_text("\n".join(lines[:-1]) + "\n")
    run = cli(
        "fit", "marks.csv", "--model", "corner.toml", "--inputs", "short.csv", "-o", "out.json", cwd=folder
    )
    assert run.code == 1
    run.one_line_error("short.csv: no loads for the measured load case 'fz7000_rack40'")
    assert not (folder / "out.json").exists()


def test_an_output_that_is_an_input_is_refused_before_the_work(cli, corner):
    folder, _ = corner
    before = (folder / "loads.csv").read_bytes()
    run = cli(
        "fit", "marks.csv", "--model", "corner.toml", "--inputs", "loads.csv", "-o", "loads.csv", cwd=folder
    )
    assert run.code == 1
    run.one_line_error("--output loads.csv is the loads file")
    assert (folder / "loads.csv").read_bytes() == before
