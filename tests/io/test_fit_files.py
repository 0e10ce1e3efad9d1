"""The files of a fit: the result JSON read back and checked, the fitted model TOML read back."""

import copy
import json

import numpy as np
import pytest
from fit_cases import small_fit

from hardpoints import sim
from hardpoints.errors import InputError
from hardpoints.fit import FIT_SCHEMA
from hardpoints.io.fit import fit_json, model_toml, read_fit
from hardpoints.io.model import builtin_models, model_from_document, parse_model, read_model


def test_the_result_file_holds_every_parameter_joint_and_residual(tmp_path):
    _, simulation, _, result = small_fit()
    path = tmp_path / "fit.json"
    path.write_text(fit_json(result), encoding="utf-8")
    data = read_fit(path)
    assert data["schema"] == FIT_SCHEMA and data["units"]["length"] == "mm"
    assert [p["name"] for p in data["parameters"]] == [p.name for p in result.parameters]
    for saved, p in zip(data["parameters"], result.parameters):
        assert saved["value"] == p.value and saved["sigma"] == p.sigma and saved["start"] == p.start
        assert saved["interval_95"] == list(p.interval_95)  # every end finite in this fit
    assert [j["name"] for j in data["joints"]] == [j.name for j in simulation.truth.joints]
    assert np.array(data["residuals"]["per_part_rms_mm"]).shape == (9, len(simulation.measurement.parts))
    np.testing.assert_array_equal(data["covariance"], result.covariance)
    assert data["noise"]["used_mm"] == result.noise_mm and data["noise"]["dof"] == result.dof


@pytest.mark.parametrize(
    ("change", "match"),
    [
        (lambda d: d.update(schema="hardpoints.result/2"), r"\$.schema: expected 'hardpoints.fit/1'"),
        (lambda d: d["parameters"][1].pop("sigma"), r"\$.parameters\[1\].sigma: missing"),
        (lambda d: d["parameters"][0].update(value="12"), r"\$.parameters\[0\].value: expected"),
        (lambda d: d["parameters"][0].update(sigma=-1.0), r"\$.parameters\[0\].sigma: must not be negative"),
        (lambda d: d["parameters"][2].update(interval_95=[1.0]), r"\$.parameters\[2\].interval_95: expected"),
        (
            lambda d: d["joints"][0].update(location=[1.0, 2.0]),
            r"\$.joints\[0\].location: expected 3 numbers",
        ),
        (lambda d: d.update(reference_load_case="other"), r"\$.reference_load_case: 'other' is not one of"),
        (lambda d: d["residuals"]["per_part_rms_mm"].pop(), r"\$.residuals.per_part_rms_mm: expected 9 rows"),
    ],
)
def test_a_damaged_result_file_is_named_by_its_json_path(tmp_path, change, match):
    data = json.loads(fit_json(small_fit()[3]))
    change(data)
    path = tmp_path / "fit.json"
    path.write_text(json.dumps(data), encoding="utf-8")
    with pytest.raises(InputError, match=match):
        read_fit(path)


def _same_model(a: sim.Model, b: sim.Model) -> None:
    def close(x, y):
        np.testing.assert_allclose(np.asarray(x, float), np.asarray(y, float), rtol=1e-12, atol=1e-12)

    assert a.body_names == b.body_names and a.fit_free == b.fit_free
    for x, y in zip(a.bodies, b.bodies):
        assert x.mark_names == y.mark_names
        close(x.marks, y.marks)
    for x, y in zip(a.joints, b.joints):
        close(x.centre, y.centre)
        for key in ("axis", "axis2"):
            assert (getattr(x, key) is None) == (getattr(y, key) is None)
            if getattr(x, key) is not None:
                close(getattr(x, key), getattr(y, key))
    for x, y in zip(a.bushings, b.bushings):
        assert x.law == y.law
        close(x.centre, y.centre)
        close(x.R_design_bushing, y.R_design_bushing)
        close(x.stiffness, y.stiffness)
    for x, y in zip(a.springs, b.springs):
        close(x.points, y.points)
        close([x.rate, x.preload], [y.rate, y.preload])


def test_the_fitted_model_written_as_toml_reads_back_the_same(tmp_path):
    result = small_fit()[3]
    path = tmp_path / "fitted.toml"
    path.write_text(model_toml(result.model, comment="fitted"), encoding="utf-8")
    back = read_model(path)
    _same_model(result.model, back)
    assert back.element("lower_ball").centre.tolist() == [p.value for p in result.parameters[:3]]
    assert back.springs[0].rate == result.parameter("coil_over.rate").value


@pytest.mark.parametrize("name", builtin_models())
def test_every_built_in_model_written_as_toml_reads_back_the_same(name):
    model = read_model(name)
    _same_model(model, parse_model(model_toml(model)))


def test_a_bushings_law_is_written_and_read_back():
    document = copy.deepcopy(read_model("mcpherson").document)
    document["bushings"][1]["law"] = "intrinsic"
    model = model_from_document(document, "mcpherson, bushing_A intrinsic")
    back = parse_model(model_toml(model))
    assert [b.law for b in back.bushings] == ["rotation_vector", "intrinsic", "rotation_vector"]
    _same_model(model, back)
