"""The [fit] table: names expanded and checked, parameter vectors applied to the model's file."""

import copy
import dataclasses

import numpy as np
import pytest
from fit_cases import model_with_free

from hardpoints.errors import InputError
from hardpoints.fit import free_parameters, perturbed_model
from hardpoints.io.model import parse_model, read_model


def test_a_hardpoint_stands_for_its_three_coordinates_and_a_key_for_one_number():
    params = free_parameters(
        model_with_free("mcpherson", ["top_mount", "bushing_B.radial", "coil_spring.preload"])
    )
    assert params.names == (
        "top_mount.x", "top_mount.y", "top_mount.z", "bushing_B.radial", "coil_spring.preload"
    )  # fmt: skip
    assert [p.unit for p in params.items] == ["mm", "mm", "mm", "N/mm", "N"]
    assert params.log.tolist() == [False, False, False, True, False]
    np.testing.assert_array_equal(params.values(), [-25.0, 560.0, 880.0, 1200.0, 4345.0])


def test_a_moved_hardpoint_moves_every_element_and_direction_that_names_it():
    model = model_with_free("mcpherson", ["top_mount", "bushing_B.radial"])
    params = free_parameters(model)
    moved = params.apply(params.internal([-20.0, 565.0, 870.0, 1500.0]))
    expected_axis = np.array([-20.0, 565.0, 870.0]) - np.array(
        [-5.0, 650.0, 330.0]
    )  # top_mount - strut_lower
    expected_axis /= np.linalg.norm(expected_axis)
    np.testing.assert_allclose(moved.element("strut_slide").axis, expected_axis, rtol=0, atol=1e-15)
    np.testing.assert_array_equal(moved.element("top_mount").centre, [-20.0, 565.0, 870.0])
    np.testing.assert_allclose(moved.element("top_mount").R_design_bushing[:, 0], expected_axis, atol=1e-15)
    assert moved.element("bushing_B").stiffness[1] == moved.element("bushing_B").stiffness[2] == 1500.0
    assert model.element("bushing_B").stiffness[1] == 1200.0  # the start model is unchanged


def test_a_derived_model_changes_neither_the_start_document_nor_another_derived_model():
    model = model_with_free("mcpherson", ["top_mount", "bushing_B.radial"])
    before = copy.deepcopy(model.document)
    params = free_parameters(model)
    mark = next(iter(model.document["bodies"]["spindle"]["marks"]))
    first = params.apply(
        params.internal([-20.0, 565.0, 870.0, 1500.0]), marks={("spindle", mark): [1.0, 2.0, 3.0]}
    )
    second = params.apply(params.internal([-30.0, 555.0, 860.0, 900.0]))
    assert model.document == before
    assert first.document["bodies"]["spindle"]["marks"][mark] == [1.0, 2.0, 3.0]
    assert second.document["bodies"]["spindle"]["marks"][mark] == before["bodies"]["spindle"]["marks"][mark]
    assert first.document["hardpoints"]["top_mount"] == [-20.0, 565.0, 870.0]
    assert second.document["hardpoints"]["top_mount"] == [-30.0, 555.0, 860.0]
    assert first.element("bushing_B").stiffness[1] == pytest.approx(1500.0, rel=1e-15)
    assert second.element("bushing_B").stiffness[1] == pytest.approx(900.0, rel=1e-15)


def test_an_elements_only_model_has_the_full_models_elements_and_no_marks():
    model = model_with_free("mcpherson", ["top_mount", "bushing_B.radial"])
    params = free_parameters(model)
    u = params.internal([-20.0, 565.0, 870.0, 1500.0])
    full, lean = params.apply(u), params.apply(u, elements_only=True)
    for kind in ("joints", "bushings", "springs", "loads"):
        for a, b in zip(getattr(full, kind), getattr(lean, kind), strict=True):
            for field in dataclasses.fields(a):
                x, y = getattr(a, field.name), getattr(b, field.name)
                assert np.array_equal(x, y) if isinstance(x, np.ndarray) else x == y, (a.name, field.name)
    assert full.inputs == lean.inputs and full.body_names == lean.body_names
    assert all(len(body.marks) == 0 for body in lean.bodies) and any(len(b.marks) for b in full.bodies)


def test_every_model_the_fit_derives_keeps_the_bushings_law():
    """A bushing's law is a model choice, not a parameter: the fitted and perturbed models keep it."""
    bushings = [dict(table, law="intrinsic") for table in read_model("mcpherson").document["bushings"]]
    model = model_with_free("mcpherson", ["front_bushing", "bushing_B.radial"], bushings=bushings)
    params = free_parameters(model)
    moved = params.apply(params.internal([61.0, 361.0, 161.0, 1500.0]))
    assert [b.law for b in moved.bushings] == ["intrinsic"] * 3
    assert [b.law for b in perturbed_model(model, 0).bushings] == ["intrinsic"] * 3


def test_a_stiffness_is_fitted_by_its_logarithm():
    params = free_parameters(model_with_free("mcpherson", ["bushing_A.axial"]))
    u = params.internal(params.values())
    np.testing.assert_allclose(u, [np.log(1500.0)], rtol=1e-15)
    np.testing.assert_allclose(params.external(u + 0.5), [1500.0 * np.exp(0.5)], rtol=1e-14)


def _with_fit(table: str) -> str:
    from importlib import resources

    text = (resources.files("hardpoints.sim") / "models" / "mcpherson.toml").read_text(encoding="utf-8")
    start = text.index("[fit]")  # the built-in model's own table, replaced by the one under test
    end = text.index("]\n", text.index("free = [", start)) + 2
    return text[:start] + text[end:] + "\n" + table


@pytest.mark.parametrize(
    ("table", "match"),
    [
        ('[fit]\nfree = ["front_bushin"]', r"corner.toml: fit.free\[0\]: unknown name 'front_bushin'"),
        ('[fit]\nfree = ["bushing_B.axis"]', r"fit.free\[0\]: 'bushing_B.axis': 'axis' is not a number"),
        ('[fit]\nfree = ["bushing_B.stiffness"]', r"'stiffness' is not a key of the element"),
        ('[fit]\nfree = ["front_ball.at"]', r"'front_ball' is an ideal joint: it has no number to fit"),
        (
            '[fit]\nfree = ["coil_spring.free_length"]',
            r"the element gives no 'free_length'; it gives \['rate', 'preload'\]: free one of those",
        ),
        ("[fit]\nfree = []", r"fit.free: nothing is free"),
        ('[fit]\nfree = ["top_mount", "top_mount"]', r"fit.free\[1\]: 'top_mount' is named twice"),
        ('[fit]\nfixed = ["top_mount"]', r"fit.fixed: unknown key"),
    ],
)
def test_a_bad_fit_table_is_named_with_the_file_the_key_and_the_fix(table, match):
    with pytest.raises(InputError, match=match):
        parse_model(_with_fit(table), source="corner.toml")


def test_the_fit_table_is_read_and_the_simulator_ignores_it():
    model = parse_model(
        _with_fit('[fit]\nfree = ["front_bushing", "bushing_B.radial"]'), source="corner.toml"
    )
    assert model.fit_free == ("front_bushing", "bushing_B.radial")
    plain = parse_model(_with_fit(""), source="corner.toml")
    assert plain.fit_free == ()
    np.testing.assert_array_equal(model.element("bushing_B").stiffness, plain.element("bushing_B").stiffness)


def test_a_model_without_a_fit_table_cannot_be_fitted():
    with pytest.raises(InputError, match=r"the model has no \[fit\] table: add \[fit\] free ="):
        free_parameters(read_model("double-wishbone"))
