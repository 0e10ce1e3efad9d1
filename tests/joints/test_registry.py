"""The joint-type registry is the one place that knows a joint type: every consumer asks the type.

Two checks: no module outside ``joints/`` tests a type by its name (the source is read, so the
rule holds for code written later), and a type registered only in ``JOINT_TYPES`` (a renamed
copy of each built-in one) goes through the whole identification, the uncertainty, the model-error
bound, the exports and the result file exactly as the original does.
"""

from __future__ import annotations

import ast
import dataclasses
from pathlib import Path

import numpy as np
import pytest

import hardpoints as hp
from hardpoints import io
from hardpoints.io.export import export_text
from hardpoints.joints import JOINT_TYPES, Compliance, JointType
from hardpoints.sim import BUSHING_MEASURED_AS, SIM_JOINT_TYPES
from hardpoints.testing import joint_motion, two_part_scene

SRC = Path(hp.__file__).parent

#: Modules outside ``joints/`` that may quote a joint type's name, and why: data about one built-in
#: example or table, never a test of a type. A comparison or a lookup by a quoted type name is
#: refused everywhere, these files included.
ALLOWED = {
    "demo.py": "the paper's Table 1, keyed by (S1, S2, type) as the paper prints it",
    "testing.py": "the joints of the pseudo-McPherson example (its mechanism)",
    "io/export/_points.py": "DEFAULT_NAMES: the built-in layouts' joints (name, type) and their Adams names",
    "io/export/chrono.py": "Chrono's own body 'strut' (a MacPherson's strut body), not the joint type",
    "io/export/vehicle.py": "the vehicle file's [strut] section (the strut body's mass and inertia)",
    "sim/_joints.py": "the simulator's joint types, and the identification type each is measured as",
}

#: Every type name: the identification's and the simulator's.
NAMES = set(JOINT_TYPES) | set(SIM_JOINT_TYPES)


def _docstrings(tree: ast.AST) -> set[int]:
    """ids of the docstring nodes of a module, its classes and functions (prose, not code)."""
    out = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Module | ast.ClassDef | ast.FunctionDef | ast.AsyncFunctionDef):
            body = node.body
            if body and isinstance(body[0], ast.Expr) and isinstance(body[0].value, ast.Constant):
                out.add(id(body[0].value))
    return out


def _is_name(node: ast.AST) -> bool:
    """A quoted type name, or a tuple, list or set holding one."""
    if isinstance(node, ast.Constant):
        return node.value in NAMES
    if isinstance(node, ast.Tuple | ast.List | ast.Set):
        return any(_is_name(item) for item in node.elts)
    return False


def _quoted_names(path: Path) -> tuple[list[str], list[str]]:
    """``(quotes, tests)``: every quoted type name outside a docstring, and every comparison or
    subscript by one, as ``line: source``."""
    text = path.read_text(encoding="utf-8")
    tree = ast.parse(text)
    docstrings = _docstrings(tree)
    lines = text.splitlines()
    quotes, tests = [], []
    for node in ast.walk(tree):
        if isinstance(node, ast.Constant) and node.value in NAMES and id(node) not in docstrings:
            quotes.append(f"{node.lineno}: {lines[node.lineno - 1].strip()}")
        if isinstance(node, ast.Compare) and any(_is_name(n) for n in [node.left, *node.comparators]):
            tests.append(f"{node.lineno}: {lines[node.lineno - 1].strip()}")
        if isinstance(node, ast.Subscript) and _is_name(node.slice):
            tests.append(f"{node.lineno}: {lines[node.lineno - 1].strip()}")
    by_line = lambda item: int(item.split(":")[0])  # noqa: E731
    return sorted(quotes, key=by_line), sorted(tests, key=by_line)


def _modules() -> list[Path]:
    return sorted(p for p in SRC.rglob("*.py") if p.relative_to(SRC).parts[0] != "joints")


def test_no_module_outside_joints_tests_a_joint_type_by_its_name():
    found = {}
    for path in _modules():
        _, tests = _quoted_names(path)
        if tests:
            found[str(path.relative_to(SRC))] = tests
    assert not found, f"ask the JointType (or the simulator's SimJointType) instead: {found}"


def test_type_names_are_quoted_only_in_the_listed_data_outside_joints():
    found = {}
    for path in _modules():
        quotes, _ = _quoted_names(path)
        name = path.relative_to(SRC).as_posix()
        if quotes and name not in ALLOWED:
            found[name] = quotes
    assert not found, f"a type name outside joints/ and the listed data: {found}"
    # and the list is not stale: every entry still quotes a type
    assert all(_quoted_names(SRC / name)[0] for name in ALLOWED)


def test_the_scan_sees_a_comparison_a_lookup_and_not_a_docstring(tmp_path):
    # the checks above would pass on any tree if the scan saw nothing: it is shown one of each
    path = tmp_path / "module.py"
    path.write_text(
        '"""A "strut" and spherical in prose."""\n'
        "def f(kind, table):\n"
        '    """The "strut" case."""\n'
        '    a = kind == "strut"\n'
        '    b = kind in ("revolute", "x")\n'
        '    return table["elastic"], "universal"\n'
    )
    quotes, tests = _quoted_names(path)
    assert [q.split(":")[0] for q in quotes] == ["4", "5", "6", "6"]
    assert [t.split(":")[0] for t in tests] == ["4", "5", "6"]


# --------------------------------------------------------------------- a type known only by the registry
def _copy(kind: JointType) -> JointType:
    """The same type under another name (its compliance, if any, says what deflects in other words)."""
    compliance = kind.compliance
    if compliance is not None:
        compliance = dataclasses.replace(compliance, element=f"the new element of {kind.name}")
    return dataclasses.replace(kind, name=f"new_{kind.name}", compliance=compliance)


@pytest.mark.parametrize("name", list(JOINT_TYPES))
def test_a_type_known_only_by_the_registry_is_identified_as_the_one_it_copies(name, monkeypatch, tmp_path):
    original = JOINT_TYPES[name]
    copy = _copy(original)
    monkeypatch.setitem(JOINT_TYPES, copy.name, copy)
    # the same exact motions, with noise, under either name (the construction reads the flags only)
    scenes = {k: two_part_scene(k, np.random.default_rng(4), noise_mm=0.01) for k in (name, copy.name)}
    assert np.array_equal(scenes[name][0].points, scenes[copy.name][0].points)
    measurement, mechanism, truth = scenes[copy.name]
    # the closed form (the Monte Carlo check re-runs it); the default estimator below
    found = hp.identify(measurement, mechanism, estimator="closed_form", monte_carlo=8, seed=1).joints[0]
    expected = hp.identify(*scenes[name][:2], estimator="closed_form", monte_carlo=8, seed=1).joints[0]
    assert found.type == copy.name
    # the truth of the construction: within the 95% error of the estimate (0.01 mm noise)
    if truth["location"] is not None:
        gap = found.location - truth["location"]
        if original.location_on_axis:  # a point of the axis: any one is right
            gap -= (gap @ truth["axis"]) * truth["axis"]
        assert np.linalg.norm(gap) < 1.0
    for key in ("location", "axis", "axis2", "sigma_mm", "covariance_mm2"):
        a, b = getattr(found, key), getattr(expected, key)
        assert (a is None) == (b is None), key
        if a is not None:
            np.testing.assert_array_equal(a, b, err_msg=key)
    assert (found.systematic_mm, found.axis_systematic_deg, found.well_determined) == (
        expected.systematic_mm,
        expected.axis_systematic_deg,
        expected.well_determined,
    )
    assert found.monte_carlo is not None and expected.monte_carlo is not None
    np.testing.assert_array_equal(found.monte_carlo.sigma_mm, expected.monte_carlo.sigma_mm)
    element = str(original.compliance.element if original.compliance is not None else None)
    assert [note.replace(f"the new element of {name}", element) for note in found.notes] == expected.notes
    if copy.elastic:
        assert any("the new element of" in note for note in found.notes)
    # with the default estimator, the maximum likelihood fits a copy as the type it copies; the result
    # file and the exports read the type from the registry too
    result = hp.identify(measurement, mechanism)
    original_result = hp.identify(*scenes[name][:2])
    assert result.joints[0].estimator == original_result.joints[0].estimator
    assert result.joints[0].estimator == (
        "closed_form" if original.likelihood is None else "maximum_likelihood"
    )
    np.testing.assert_array_equal(result.joints[0].location, original_result.joints[0].location)
    path = tmp_path / "result.json"
    io.write_result_json(result, path)
    back = io.read_result(path).joints[0]
    assert back.type == copy.name and back.systematic_mm == result.joints[0].systematic_mm
    text, _ = export_text(result, "adams")
    expected_text, _ = export_text(original_result, "adams")
    assert text.replace(copy.name, name) == expected_text  # a message may name the type


def test_a_type_whose_compliance_and_axis_disagree_is_refused_when_registered():
    spherical = JOINT_TYPES["elastic"]
    with pytest.raises(ValueError, match="an axis_factor if and only if the type has an axis"):
        dataclasses.replace(spherical, compliance=Compliance("a bushing", 2.4, 4.5))


@pytest.mark.parametrize("name", list(JOINT_TYPES))
def test_the_exact_motion_of_each_type_keeps_what_the_type_says_it_keeps(name):
    # an independent reading of the flags: the centre stays still (no slide), or on the axis line
    # (a slide); an axis of S1 through a point on the axis stays itself; universal keeps its axes
    # perpendicular; prismatic does not turn
    kind = JOINT_TYPES[name]
    rng = np.random.default_rng(9)
    centre, axis = rng.normal(size=3) * 100.0, rng.normal(size=3)
    axis /= np.linalg.norm(axis)
    axis2 = np.cross(axis, rng.normal(size=3))
    axis2 /= np.linalg.norm(axis2)
    R, t = joint_motion(name, rng, 12, centre=centre, axis=axis, axis2=axis2)
    moved = np.einsum("lij,j->li", R, centre) + t
    along = (moved - centre) @ axis
    across = moved - centre - along[:, None] * axis
    if not kind.has_location:
        np.testing.assert_allclose(R, np.broadcast_to(np.eye(3), R.shape), atol=0)
    elif kind.slides:
        assert np.abs(across).max() < 1e-12 and np.abs(along).max() > 1.0
    else:
        assert np.abs(moved - centre).max() < 1e-12
    if kind.location_on_axis:  # S2 turns about the axis: the axis is fixed
        turned_axis = np.einsum("lij,j->li", R, axis)
        np.testing.assert_allclose(turned_axis, np.broadcast_to(axis, (12, 3)), atol=1e-14)
    if kind.has_axis2:
        assert np.abs(np.einsum("i,lij,j->l", axis, R, axis2)).max() < 1e-12
    turned = np.linalg.norm(R - np.eye(3), axis=(1, 2))
    assert (turned.max() > 1e-3) == kind.has_location


def _freedoms(kind: JointType) -> int:
    """Degrees of freedom of S2 relative to S1 that the type's flags allow (JointType, Notes)."""
    turns = 0 if not kind.has_location else 2 if kind.has_axis2 else 1 if kind.location_on_axis else 3
    return turns + kind.slides


def test_every_simulator_joint_is_measured_as_a_registered_type_that_moves_as_it_does():
    measured = [t for t in SIM_JOINT_TYPES.values() if t.measured_as is not None]
    unmeasured = [t for t in SIM_JOINT_TYPES.values() if t.measured_as is None]
    assert [t.name for t in unmeasured] == ["fixed"] and unmeasured[0].n_rows == 6
    for sim_type in measured:
        kind = JOINT_TYPES[sim_type.measured_as]
        assert (kind.has_axis, kind.has_axis2) == (sim_type.axis, sim_type.axis2), sim_type.name
        # the simulator's constraint rows remove exactly the freedoms the identification type lacks,
        # and it slides exactly when the simulator lets the centre move along the axis line
        assert sim_type.n_rows == 6 - _freedoms(kind), sim_type.name
        assert not kind.elastic and kind.slides == sim_type.on_axis, sim_type.name
    bushing = JOINT_TYPES[BUSHING_MEASURED_AS]
    assert bushing.elastic and bushing.has_location and not bushing.has_axis
