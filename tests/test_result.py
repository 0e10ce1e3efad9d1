"""The result file, schema hardpoints.result/2: written and read back equal, with and without its
sidecar; every bad field named; the older schema read; the joint table."""

import copy
import csv
import io
import json
import math
import os
import re
import zipfile
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import hardpoints as hp
from hardpoints import InputError
from hardpoints.io import REMOVE
from hardpoints.io.result import (
    SIDECAR_LOAD_CASES,
    read_result,
    result_contents,
    result_from_dict,
    result_to_dict,
    sidecar_path,
    write_result_json,
)
from hardpoints.io.table import TABLE_COLUMNS, joint_rows, joint_table_csv, print_joint_table
from hardpoints.result import CHI2_95

import result_examples as examples

assert_same_result = examples.assert_same_result


@pytest.fixture(scope="module")
def result():
    return examples.identified(monte_carlo=True)


RESULTS = {
    "first order and Monte Carlo": lambda: examples.identified(monte_carlo=True),
    "first order": lambda: examples.identified(),
    "no uncertainty": lambda: examples.identified(uncertainty="none"),
    "every oddity": examples.every_oddity,
    "no load cases, parts or joints": lambda: examples.long_sweep(0, parts=0, joints=0),
}


def _strict(text):
    def refuse(name):
        raise AssertionError(f"{name} in the JSON")

    return json.loads(text, parse_constant=refuse)


# ---------------------------------------------------------------------------------- round trips
@pytest.mark.parametrize("sidecar", [False, True], ids=["inline", "sidecar"])
@pytest.mark.parametrize("kind", list(RESULTS))
def test_a_result_written_and_read_back_is_equal(kind, sidecar, tmp_path):
    result = RESULTS[kind]()
    path = tmp_path / "result.json"
    written = write_result_json(result, path, sidecar=sidecar)
    assert written == ([path, tmp_path / "result.cases.npz"] if sidecar else [path])
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(p.name for p in written)
    assert_same_result(result, read_result(path))


@pytest.mark.parametrize("indent", [None, 2])
def test_the_json_is_strict_compact_by_default_and_lists_every_field(result, tmp_path, indent):
    path = tmp_path / "result.json"
    write_result_json(result, path, indent=indent)
    text = path.read_text(encoding="ascii")  # non-ASCII names are \u escapes
    data = _strict(text)
    separators = (",", ":") if indent is None else (",", ": ")
    assert text == json.dumps(data, indent=indent, separators=separators) + "\n"  # compact: no blank
    assert list(data) == [
        "schema", "kind", "units", "frame", "hardpoints_version", "mechanism", "source",
        "reference_load_case", "n_load_cases", "load_cases", "noise_mm", "noise_source",
        "uncertainty_method", "sidecar", "parts", "joints", "outliers", "outlier_runs", "warnings",
    ]  # fmt: skip
    assert (data["schema"], data["kind"], data["units"], data["sidecar"]) == (
        "hardpoints.result/2",
        "identification",
        "mm",
        None,
    )
    assert data["n_load_cases"] == len(data["load_cases"]) == 9
    part = data["parts"][0]
    assert list(part) == [
        "name", "marks", "n_marks", "n_load_cases", "rms_fit_residual_mm", "max_fit_residual_mm",
        "reference_marks_mm", "mark_residuals_mm",
    ]  # fmt: skip
    assert part["marks"] == ["1", "2", "3", "4"] and len(part["mark_residuals_mm"]) == 4
    assert part["mark_residuals_mm"][0][0] is None  # the reference load case has no residual
    joint = data["joints"][3]
    assert joint["name"] == "tie_rod_inner" and len(joint["trajectory_mm"]) == 9
    assert list(joint["uncertainty"]) == [
        "method", "noise_mm", "covariance_mm2", "sigma_mm", "sigma_directions", "ellipsoid_95",
        "axis_sigma_deg", "axis_cone_95_deg", "axis2_sigma_deg", "axis2_cone_95_deg", "draws",
    ]  # fmt: skip
    assert joint["uncertainty"]["method"] == "first_order" and joint["monte_carlo"]["draws"] == 200
    assert joint["uncertainty"]["axis2_sigma_deg"] is None  # no second axis
    assert len(joint["extra"]["travel_mm"]) == 9


def test_the_derived_figures_of_an_uncertainty_are_those_of_its_covariance(result):
    cov = result.joint("strut").uncertainty.covariance_mm2
    figures = result_to_dict(result)["joints"][6]["uncertainty"]
    values, vectors = np.linalg.eigh(cov)
    np.testing.assert_allclose(figures["sigma_mm"], np.sqrt(values[::-1]), rtol=1e-12)
    directions = np.array(figures["sigma_directions"])
    np.testing.assert_allclose(np.abs(directions @ vectors[:, ::-1]), np.eye(3), atol=1e-12)
    semi_axes = np.sqrt(7.814727903251178 * values[::-1])
    np.testing.assert_allclose(figures["ellipsoid_95"]["semi_axes_mm"], semi_axes)
    assert figures["ellipsoid_95"]["directions"] == figures["sigma_directions"]


def test_a_sidecar_keeps_every_per_load_case_array_by_index(tmp_path):
    result = examples.every_oddity()
    path = tmp_path / "odd.json"
    write_result_json(result, path, sidecar=True)
    data = _strict(path.read_text())
    assert data["sidecar"] == "odd.cases.npz"
    assert data["parts"][0]["mark_residuals_mm"] == {"sidecar": "part0.mark_residuals_mm"}
    assert data["joints"][0]["trajectory_mm"] == {"sidecar": "joint0.trajectory_mm"}
    assert data["joints"][0]["extra"]["travel_mm"] == {"sidecar": "joint0.extra.travel_mm"}
    assert data["joints"][0]["extra"]['odd key \u00e9/."'] == {"sidecar": "joint0.extra.3"}  # by index
    assert data["joints"][0]["extra"]["axes_singular_values"] == [1.0, 0.5]  # not per load case
    with np.load(tmp_path / "odd.cases.npz", allow_pickle=False) as npz:
        assert npz["part0.mark_residuals_mm"].shape == (3, 4)  # the JSON field's shape: (M, L)
        assert npz["joint0.trajectory_mm"].dtype == np.float64
        assert np.isnan(npz["joint0.residuals_mm"][2])  # infinity is kept as NaN, as in the JSON
        assert not any(name in key for key in npz.files for name in examples.ODD_NAMES)


def test_a_long_sweep_goes_to_the_sidecar_by_default():
    short, long = examples.long_sweep(SIDECAR_LOAD_CASES), examples.long_sweep(SIDECAR_LOAD_CASES + 1)
    assert result_contents(short, "r.json")[1] is REMOVE  # inline: an older sidecar must go
    assert callable(result_contents(long, "r.json")[1])
    assert result_contents(long, "r.json", sidecar=False)[1] is REMOVE
    assert result_contents(long, "-")[1] is None  # standard output: one stream, inline
    with pytest.raises(ValueError, match="standard output cannot have a sidecar"):
        result_contents(short, "-", sidecar=True)


def test_a_result_of_100000_load_cases_is_a_few_megabytes_of_json_beside_its_sidecar(tmp_path):
    result = examples.long_sweep(100_000)
    path = tmp_path / "result.json"
    write_result_json(result, path)
    size, sidecar = path.stat().st_size, sidecar_path(path).stat().st_size
    assert size < 5e6, size  # the load case labels, mostly
    assert sidecar > 8 * 100_000 * (5 * 4 + 7 * 4)  # every array, float64
    assert_same_result(result, read_result(path))


@pytest.mark.parametrize(
    ("name", "sidecar"),
    [("result.json", "result.cases.npz"), ("out/R.JSON", "out/R.cases.npz"), ("result", "result.cases.npz"),
     ("r.json.bak", "r.json.bak.cases.npz")],
)  # fmt: skip
def test_sidecar_path(name, sidecar):
    assert sidecar_path(name) == Path(sidecar)


def test_hardpoints_write_result_json_is_this_one(result, tmp_path):
    assert hp.write_result_json is write_result_json and hp.read_result is read_result
    assert hp.io.read_result is read_result


def test_a_result_whose_arrays_are_not_aligned_with_its_load_cases_is_not_written(result):
    broken = copy.deepcopy(result)
    broken.joints[2].trajectory_mm = broken.joints[2].trajectory_mm[:5]
    with pytest.raises(
        ValueError, match=r"'tie_rod_outer': trajectory_mm: shape \(5, 3\), expected \(9, 3\)"
    ):
        result_to_dict(broken)
    broken = copy.deepcopy(result)
    broken.uncertainty_method = "none"
    with pytest.raises(ValueError, match="has an uncertainty, but the result's uncertainty_method is 'none'"):
        result_to_dict(broken)


def test_a_failed_write_leaves_both_earlier_files(result, tmp_path, monkeypatch):
    path = tmp_path / "result.json"
    write_result_json(examples.long_sweep(3), path, sidecar=True)
    before = {p.name: p.read_bytes() for p in tmp_path.iterdir()}
    real = np.savez

    def failing(*args, **kwargs):
        real(*args, **kwargs)
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(np, "savez", failing)
    with pytest.raises(hp.OutputError, match="No space left"):
        write_result_json(result, path, sidecar=True)
    assert {p.name: p.read_bytes() for p in tmp_path.iterdir()} == before


def test_a_result_rewritten_inline_removes_the_older_sidecar(tmp_path):
    path, npz = tmp_path / "result.json", tmp_path / "result.cases.npz"
    write_result_json(examples.long_sweep(6000), path)
    assert json.loads(path.read_text())["sidecar"] == npz.name and npz.is_file()
    short = examples.long_sweep(9)
    assert write_result_json(short, path) == [path]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["result.json"]  # no sidecar, no backup
    assert_same_result(short, read_result(path))


@pytest.mark.parametrize("failure", [OSError(13, "Permission denied"), KeyboardInterrupt()], ids=repr)
def test_an_inline_rewrite_that_fails_in_the_middle_leaves_both_older_files(tmp_path, monkeypatch, failure):
    path, npz = tmp_path / "result.json", tmp_path / "result.cases.npz"
    long = examples.long_sweep(6000)
    write_result_json(long, path)
    before = {p.name: p.read_bytes() for p in tmp_path.iterdir()}
    real_unlink, removed = os.unlink, []

    def unlink(target, *args, **kwargs):
        if Path(target) == npz:  # the new JSON is in place by now: the sidecar goes last
            removed.append(json.loads(path.read_text())["n_load_cases"])
            raise failure
        return real_unlink(target, *args, **kwargs)

    monkeypatch.setattr(os, "unlink", unlink)
    with pytest.raises(hp.OutputError if isinstance(failure, OSError) else KeyboardInterrupt):
        write_result_json(examples.long_sweep(9), path)
    monkeypatch.setattr(os, "unlink", real_unlink)
    assert removed == [9]  # the failure came after the JSON was replaced
    assert {p.name: p.read_bytes() for p in tmp_path.iterdir()} == before
    assert_same_result(long, read_result(path))


# ---------------------------------------------------------------------------------- hostile files
@pytest.fixture(scope="module")
def document(result):
    return json.loads(json.dumps(result_to_dict(result)))


def _edited(data, path, value):
    data = copy.deepcopy(data)
    target = data
    for key in path[:-1]:
        target = target[key]
    if value is _DELETE:
        del target[path[-1]]
    else:
        target[path[-1]] = value
    return data


_DELETE = object()


def _refused(tmp_path, data_or_text):
    file = tmp_path / "r.json"
    file.write_text(data_or_text if isinstance(data_or_text, str) else json.dumps(data_or_text))
    with pytest.raises(InputError) as error:
        read_result(file)
    message = str(error.value)
    assert message.startswith(f"{file}: ") and "\n" not in message, message
    return message[len(f"{file}: ") :]


# The hand edits of tests/test_cli_hostile.py::test_report_on_a_hand_edited_result_names_the_field, for /2.
HAND_EDITS = [
    (["joints", 0, "location"], [1.0, 2.0], "$.joints[0].location: expected a list of 3 numbers or null, "
     "found a list of 2"),
    (["joints", 2, "rms_residual_mm"], "0.1", "$.joints[2].rms_residual_mm: expected a number or null, "
     "found the text '0.1'"),
    (["joints", 1, "residuals_mm"], [1, 2], "$.joints[1].residuals_mm: expected one value per load case (9), "
     "found 2"),
    (["joints", 1, "residuals_mm"], {"0": 1.0}, "$.joints[1].residuals_mm: expected a list of numbers or "
     'a sidecar reference {"sidecar": key}, found a table'),
    (["parts", 0, "mark_residuals_mm", 0, 3], "x", "$.parts[0].mark_residuals_mm[0][3]: expected a number "
     "or null, found the text 'x'"),
    (["joints", 0, "well_determined"], "yes", "$.joints[0].well_determined: expected true or false"),
    (["joints", 0, "extra"], {"a": json.loads("[" * 40 + "]" * 40)}, '$.joints[0].extra["a"]' + "[0]" * 32
     + ": expected an empty list or table (a free-form value is never nested more than 32 deep), found a "
     "list of 1"),
    (["joints"], {}, "$.joints: expected a list, found a table"),
    (["warnings"], [None], "$.warnings[0]: expected text, found null"),
    (["joints", 3, "name"], "ball_front", "$.joints[3].name: the joint name 'ball_front' is given twice"),
    (["parts", 1, "name"], "spindle", "$.parts[1].name: the part name 'spindle' is given twice"),
    (["joints", 0, "colour"], "red", "$.joints[0].colour: unknown field; a joint has the fields name, "),
    (["joints", 0, "notes"], _DELETE, "$.joints[0].notes: missing"),
    (["n_load_cases"], 8, "$.n_load_cases: 8, but $.load_cases lists 9"),
    (["load_cases", 1], "0", "$.load_cases[1]: '0' is given twice (first at $.load_cases[0])"),
    (["parts", 0, "n_marks"], 5, "$.parts[0].n_marks: 5, but $.parts[0].marks lists 4"),
    (["parts", 0, "reference_marks_mm"], [[0, 0, 0]], "$.parts[0].reference_marks_mm: expected one entry "
     "per mark (4), found 1"),
    (["joints", 4, "trajectory_mm", 2], [1, 2, 3, 4], "$.joints[4].trajectory_mm[2]: expected a list of 3 "
     "numbers or null, found a list of 4"),
    (["joints", 0, "uncertainty", "method"], "monte_carlo", "$.joints[0].uncertainty.method: expected "
     "'first_order', found the text 'monte_carlo'"),
    (["joints", 0, "uncertainty", "draws"], -1, "$.joints[0].uncertainty.draws: expected a count (an "
     "integer >= 0), found the number -1"),
    (["joints", 0, "uncertainty", "sigma_mm"], _DELETE, "$.joints[0].uncertainty.sigma_mm: missing"),
    (["uncertainty_method"], "none", "$.joints[0].uncertainty: expected null, found a table "
     "($.uncertainty_method is 'none': no joint has an uncertainty)"),
    (["kind"], "guess", "$.kind: expected 'identification' or 'truth', found the text 'guess'"),
    (["units"], "m", "$.units: expected 'mm', found the text 'm'"),
    (["noise_mm"], 10**400, "$.noise_mm: expected a number or null, found an integer of 401 digits"),
    (["joints", 0, "residuals_mm"], {"sidecar": "joint0.residuals_mm"}, "$.joints[0].residuals_mm: expected "
     "a list, found a table ($.sidecar is null: every per-load-case field is inline)"),
    (["sidecar"], "../elsewhere.npz", "$.sidecar: expected a file name beside the JSON file (no folder), "
     "found the text '../elsewhere.npz'"),
    (["parts", 0, "n_load_cases"], 9.5, "$.parts[0].n_load_cases: expected a count (an integer >= 0), "
     "found the number 9.5"),
]  # fmt: skip


@pytest.mark.parametrize(
    ("path", "value", "message"), HAND_EDITS, ids=[m.split(": ")[0][:40] for *_, m in HAND_EDITS]
)
def test_a_hand_edited_result_is_refused_naming_the_field(document, tmp_path, path, value, message):
    assert _refused(tmp_path, _edited(document, path, value)).startswith(message)


# The broken files of tests/test_cli_hostile.py::test_report_on_a_broken_result_file_is_one_line, for /2.
#: A result without its noise_mm, and the start of one more field.
RESULT_2 = (
    json.dumps(
        {
            k: v
            for k, v in result_to_dict(examples.long_sweep(0, parts=0, joints=0)).items()
            if k != "noise_mm"
        }
    )[:-1]
    + ", "
)
EXPECTED_SCHEMA = (
    "expected a result of schema 'hardpoints.result/2' (or the older 'hardpoints.result/1'), found"
)
BROKEN_FILES = [
    ("[" * 5000 + "]" * 5000, "not a result file: lists or tables nested too deeply"),
    (RESULT_2 + '"noise_mm": NaN}', "NaN is not a JSON value; a missing number is null"),
    (RESULT_2 + '"noise_mm": Infinity}', "Infinity is not a JSON value"),
    (RESULT_2 + '"noise_mm": 1e400}', "$.noise_mm: expected a number or null, found the number inf"),
    (RESULT_2 + '"noise_mm": ' + "1" * 5000 + "}", "not a result file: Exceeds the limit"),
    ('{"schema": "hardpoints.result/0"}', f"{EXPECTED_SCHEMA} 'hardpoints.result/0'"),
    ("[1, 2]", f"{EXPECTED_SCHEMA} 'a JSON list'"),
    ("", "line 1: not valid JSON (Expecting value)"),
    ("{not json", "line 1: not valid JSON"),
]


@pytest.mark.parametrize(("text", "message"), BROKEN_FILES, ids=[m[:30] for _, m in BROKEN_FILES])
def test_a_broken_result_file_is_one_line(tmp_path, text, message):
    assert _refused(tmp_path, text).startswith(message)


def test_a_missing_or_odd_result_path_is_one_line(tmp_path):
    with pytest.raises(InputError, match="r.json: result file not found"):
        read_result(tmp_path / "r.json")
    with pytest.raises(InputError, match="is a folder, not a result file"):
        read_result(tmp_path)


# ---------------------------------------------------------------------------------- the sidecar
@pytest.fixture
def with_sidecar(tmp_path):
    """A result written with its sidecar, and a function rewriting the sidecar's arrays."""
    path = tmp_path / "result.json"
    write_result_json(examples.identified(), path, sidecar=True)
    npz = tmp_path / "result.cases.npz"
    with np.load(npz) as data:
        arrays = dict(data)

    def rewrite(**changes):
        values = {**arrays, **changes}
        np.savez(npz, **{k: v for k, v in values.items() if v is not None})

    return path, npz, rewrite


def test_a_missing_sidecar_is_named_with_the_json_file(with_sidecar):
    path, npz, _ = with_sidecar
    npz.unlink()
    with pytest.raises(InputError) as error:
        read_result(path)
    assert str(error.value) == (
        f"{path}: $.sidecar: the sidecar {npz} is missing (it holds the per-load-case arrays; keep it beside "
        "the JSON file)"
    )


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"joint3.trajectory_mm": None}, "$.joints[3].trajectory_mm: the sidecar {npz} has no array "
         "'joint3.trajectory_mm'"),
        ({"joint3.trajectory_mm": np.zeros((8, 3))}, "$.joints[3].trajectory_mm: the sidecar {npz}: array "
         "'joint3.trajectory_mm' has shape (8, 3), expected (9, 3)"),
        ({"part1.mark_residuals_mm": np.zeros((9, 4))}, "$.parts[1].mark_residuals_mm: the sidecar {npz}: "
         "array 'part1.mark_residuals_mm' has shape (9, 4), expected (4, 9)"),
        ({"joint0.residuals_mm": np.arange(9)}, "$.joints[0].residuals_mm: the sidecar {npz}: array "
         "'joint0.residuals_mm' has dtype int64, expected float64"),
        ({"joint0.residuals_mm": np.zeros(9, dtype=np.float32)}, "has dtype float32, expected float64"),
        ({"joint0.residuals_mm": np.array([None] * 9, dtype=object)}, "has dtype object, expected float64"),
        ({"joint3.extra.travel_mm": np.full(9, np.inf)}, '$.joints[3].extra["travel_mm"]: the sidecar {npz}: '
         "array 'joint3.extra.travel_mm' holds infinity"),
    ],
    ids=["no array", "shape", "marks shape", "int", "float32", "object", "infinity"],
)  # fmt: skip
def test_a_wrong_sidecar_array_is_named_with_its_field(with_sidecar, change, message):
    path, npz, rewrite = with_sidecar
    rewrite(**change)
    with pytest.raises(InputError) as error:
        read_result(path)
    assert str(error.value).startswith(f"{path}: ") and "\n" not in str(error.value)
    assert message.format(npz=npz) in str(error.value)


def test_a_sidecar_that_is_not_an_npz_is_named(with_sidecar):
    path, npz, _ = with_sidecar
    for content in (b"not a zip", b""):
        npz.write_bytes(content)
        with pytest.raises(InputError, match=f"\\$.sidecar: cannot read the sidecar {npz}: not a .npz file"):
            read_result(path)
    with zipfile.ZipFile(npz, "w") as archive:
        archive.writestr("part0.mark_residuals_mm.npy", b"garbage")
    with pytest.raises(InputError, match="'part0.mark_residuals_mm' is not a .npy array"):
        read_result(path)


def test_a_renamed_json_still_finds_the_sidecar_it_names(with_sidecar, tmp_path):
    path, _, _ = with_sidecar
    moved = path.rename(tmp_path / "renamed.json")
    assert read_result(moved).joint("strut").trajectory_mm.shape == (9, 3)


def test_a_document_with_sidecar_references_needs_its_folder(with_sidecar):
    path, _, _ = with_sidecar
    data = json.loads(path.read_text())
    with pytest.raises(InputError, match="no folder to find it in"):
        result_from_dict(data, "r.json")
    assert result_from_dict(data, "r.json", path.parent).joint("strut").n_load_cases == 9


# ---------------------------------------------------------------------------------- schema 1
#: A hardpoints.result/1 file as the old writer wrote it (every key it wrote), made by hand:
#: 3 load cases, the reference "0" first, one part, a ball joint with its uncertainty and Monte
#: Carlo figures, a sliding joint with its travel and a joint without uncertainty figures.
SCHEMA_1_RESULT = {
    "schema": "hardpoints.result/1", "units": "mm",
    "frame": "global frame of the reference load case (= frame of S1 of every joint)",
    "hardpoints_version": "0.1.0", "mechanism": "corner", "source": "marks.csv",
    "reference_load_case": "0", "load_cases": ["0", "1", "2"], "noise_mm": 0.02,
    "noise_source": "given by the user",
    "parts": [{"name": "spindle", "marks": 2, "load_cases": 3, "rms_fit_residual_mm": 0.03,
               "max_fit_residual_mm": 0.05,
               "mark_residuals_mm": {"1": [None, 0.02, 0.05], "2": [None, 0.01, None]},
               "reference_marks_mm": {"1": [1.0, 2.0, 3.0], "2": [4.0, 5.0, 6.0]}}],
    "joints": [
        {"name": "ball", "type": "spherical", "parts": ["spindle", "arm"], "location": [10.0, 20.0, 30.0],
         "axis": None, "axis2": None, "rms_residual_mm": 0.1, "max_residual_mm": 0.2,
         "singular_values": [0.9, 0.8, 0.2], "well_determined": True, "notes": [],
         "sigma_mm": [0.2, 0.1, 0.05], "sigma_directions": [[0, 0, 1], [0, 1, 0], [1, 0, 0]],
         "load_cases": 2, "residuals_mm": {"1": 0.1, "2": 0.2},
         "trajectory_mm": {"1": [10.0, 20.0, 30.1], "2": [10.0, 20.1, 30.0]},
         "covariance_mm2": [[0.0025, 0, 0], [0, 0.01, 0], [0, 0, 0.04]],
         "ellipsoid_95": {"semi_axes_mm": [0.559, 0.28, 0.14],
                          "directions": [[0, 0, 1], [0, 1, 0], [1, 0, 0]]},
         "monte_carlo": {"covariance_mm2": [[0.003, 0, 0], [0, 0.01, 0], [0, 0, 0.05]],
                         "ellipsoid_95": {"semi_axes_mm": [0.63, 0.28, 0.15],
                                          "directions": [[0, 0, 1], [0, 1, 0], [1, 0, 0]]},
                         "draws": 500},
         "extra": {}},
        {"name": "slider", "type": "spherical_translational", "parts": ["chassis", "rod"],
         "location": [0.0, 300.0, 0.0], "axis": [0.0, 1.0, 0.0], "axis2": None,
         "rms_residual_mm": 0.03, "max_residual_mm": 0.04, "singular_values": [0.5, 0.4, 0.01],
         "well_determined": True, "notes": ["weakly determined"], "sigma_mm": [0.7, 0.1, 0.05],
         "sigma_directions": [[1, 0, 0], [0, 0, 1], [0, 1, 0]], "load_cases": 3,
         "residuals_mm": {"0": None, "1": 0.03, "2": 0.04},
         "trajectory_mm": {"0": [0.0, 300.0, 0.0], "1": [0.0, 340.0, 0.0], "2": [0.0, 260.0, 0.0]},
         "ellipsoid_95": {"semi_axes_mm": [1.96, 0.28, 0.14],
                          "directions": [[1, 0, 0], [0, 0, 1], [0, 1, 0]]},
         "axis_sigma_deg": 0.05, "axis_cone_95_deg": 0.12, "monte_carlo": None,
         "extra": {"solver": "default", "iterations": 9, "travel_mm": [0.0, 40.0, -40.0]}},
        {"name": "far", "type": "spherical", "parts": ["spindle", "rod"], "location": [1.0, 1.0, 1.0],
         "axis": None, "axis2": None, "rms_residual_mm": 0.0, "max_residual_mm": 0.0,
         "singular_values": [], "well_determined": True, "notes": [],
         "sigma_mm": [None, None, None], "sigma_directions": [[1, 0, 0], [0, 1, 0], [0, 0, 1]],
         "load_cases": 3, "residuals_mm": {}, "trajectory_mm": {}, "monte_carlo": None, "extra": {}},
    ],
    "outliers": [{"part": "spindle", "mark": "2", "load_case": "2", "offset_mm": 1.2}],
    "warnings": ["an old warning"],
}  # fmt: skip


def test_a_schema_1_file_is_read_as_the_new_objects_with_a_warning(tmp_path):
    path = tmp_path / "old.json"
    path.write_text(json.dumps(SCHEMA_1_RESULT))
    old = read_result(path)
    assert old.load_cases == ("0", "1", "2") and old.uncertainty_method == "first_order"
    assert old.warnings[0] == "an old warning" and "hardpoints.result/1" in old.warnings[1]
    spindle = old.parts[0]
    assert spindle.marks == ("1", "2") and spindle.n_load_cases == 3
    np.testing.assert_array_equal(spindle.mark_residuals_mm, [[np.nan, np.nan], [0.02, 0.01], [0.05, np.nan]])
    np.testing.assert_array_equal(spindle.reference_marks_mm, [[1, 2, 3], [4, 5, 6]])
    ball, slider, far = old.joints
    np.testing.assert_array_equal(ball.residuals_mm, [np.nan, 0.1, 0.2])
    np.testing.assert_array_equal(ball.trajectory_mm, [[np.nan] * 3, [10, 20, 30.1], [10, 20.1, 30]])
    assert ball.uncertainty.method == "first_order" and ball.uncertainty.noise_mm == 0.02
    np.testing.assert_array_equal(ball.covariance_mm2, np.diag([0.0025, 0.01, 0.04]))
    assert ball.monte_carlo.method == "monte_carlo" and ball.monte_carlo.draws == 500
    np.testing.assert_array_equal(ball.monte_carlo.covariance_mm2, np.diag([0.003, 0.01, 0.05]))
    assert ball.uncertainty.axis_sigma_deg is None  # no axis
    # without a covariance: from the 95% ellipsoid (semi-axis = sqrt(chi2_3(95%)) sigma)
    np.testing.assert_allclose(slider.sigma_mm, np.array([1.96, 0.28, 0.14]) / np.sqrt(7.814727903251178))
    assert slider.uncertainty.axis_sigma_deg == 0.05 and slider.uncertainty.axis_cone_95_deg == 0.12
    np.testing.assert_array_equal(slider.extra["travel_mm"], [0.0, 40.0, -40.0])  # aligned: an array
    assert far.uncertainty is None  # no figure at all: not propagated
    assert old.outliers == [{"part": "spindle", "mark": "2", "load_case": "2", "offset_mm": 1.2}]
    # ...and written again, it is a /2 file that reads back the same
    again = tmp_path / "new.json"
    write_result_json(old, again)
    assert json.loads(again.read_text())["schema"] == "hardpoints.result/2"
    assert_same_result(old, read_result(again))


def test_a_small_hand_made_schema_1_file_and_a_truth_of_schema_1_are_read(tmp_path):
    path = tmp_path / "old.json"
    joint = {"name": "b", "type": "spherical", "parts": ["x", "y"], "location": [1, 2, 3]}
    path.write_text(json.dumps({"schema": "hardpoints.result/1", "joints": [joint]}))
    old = read_result(path)
    assert old.load_cases == () and old.joints[0].location.tolist() == [1.0, 2.0, 3.0]
    assert old.joints[0].uncertainty is None and old.uncertainty_method == "none"
    assert old.kind == "identification"
    element = {"model_element": "front_ball", "model_element_type": "spherical"}
    truth = {
        "schema": "hardpoints.result/1", "units": "mm", "reference_load_case": "fz4000",
        "joints": [{**joint, "axis": None, "axis2": None, **element}],
        "simulation": {"model": "m", "residuals": {"force_N": [1e-9, None]}},
    }  # fmt: skip
    path.write_text(json.dumps(truth))
    old = read_result(path)
    assert old.kind == "truth" and old.joints[0].extra == element
    assert old.joints[0].estimator is None  # a truth is not estimated
    assert old.simulation["model"] == "m" and np.isnan(old.simulation["residuals"]["force_N"][1])


@pytest.mark.parametrize(
    ("path", "value", "message"),
    [
        (["joints", 0, "location"], [1, 2], "$.joints[0].location: expected a list of 3 numbers or null"),
        (["joints", 1, "residuals_mm"], [1, 2], "$.joints[1].residuals_mm: expected a table, found a list"),
        (["parts", 0, "mark_residuals_mm", "1", 1], "x", '$.parts[0].mark_residuals_mm["1"][1]: expected a'),
        (["joints", 2, "name"], "ball", "$.joints[2].name: the joint name 'ball' is given twice"),
        (["noise_mm"], 10**400, "$.noise_mm: expected a number or null, found an integer of 401 digits"),
    ],
)
def test_a_bad_field_of_a_schema_1_file_is_named(tmp_path, path, value, message):
    assert _refused(tmp_path, _edited(SCHEMA_1_RESULT, path, value)).startswith(message)


@pytest.fixture(scope="module")
def schema_1_validator():
    """jsonschema's validator of schema/result-1.json (which takes its value types from result-2.json)."""
    jsonschema = pytest.importorskip("jsonschema", reason="needs jsonschema (the test extra)")
    from referencing import Registry, Resource

    from hardpoints.io._schema import shipped_schema

    one, two = shipped_schema("result-1.json"), shipped_schema("result-2.json")
    registry = Registry().with_resources([(s["$id"], Resource.from_contents(s)) for s in (one, two)])
    jsonschema.Draft202012Validator.check_schema(one)
    return jsonschema.Draft202012Validator(one, registry=registry)


def test_a_schema_1_file_validates_against_its_schema(schema_1_validator):
    assert list(schema_1_validator.iter_errors(SCHEMA_1_RESULT)) == []


@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=st.data())
def test_the_schema_1_reader_accepts_and_refuses_what_its_schema_does(schema_1_validator, data):
    document = json.loads(json.dumps(mutated(SCHEMA_1_RESULT, data)))  # infinity: refused by both
    names = [j["name"] for j in document["joints"]] if schema_1_validator.is_valid(document) else []
    expected = schema_1_validator.is_valid(document) and len(set(names)) == len(names)
    try:
        result_from_dict(document, "old.json")
    except InputError:
        assert not expected, document
    else:
        assert expected, next(iter(schema_1_validator.iter_errors(document)), "names twice")


# ---------------------------------------------------------------------------------- fuzzed edits
json_values = st.recursive(
    st.none()
    | st.booleans()
    | st.integers(-(10**20), 10**20)
    | st.floats(allow_nan=False)
    | st.text(max_size=8),
    lambda children: (
        st.lists(children, max_size=4) | st.dictionaries(st.text(max_size=6), children, max_size=4)
    ),
    max_leaves=12,
)


def _paths(data, prefix=()):
    """Every (path to a value) in a JSON document, as tuples of keys and indices."""
    yield prefix
    if isinstance(data, dict):
        for key, value in data.items():
            yield from _paths(value, (*prefix, key))
    elif isinstance(data, list):
        for k, value in enumerate(data[:3]):
            yield from _paths(value, (*prefix, k))


def mutated(document, data):
    """``document`` with 1 to 3 fields taken out or replaced by any JSON value (drawn by ``data``)."""
    document = copy.deepcopy(document)
    paths = list(_paths(document))[1:]
    for _ in range(data.draw(st.integers(1, 3))):
        path = data.draw(st.sampled_from(paths))
        target = document
        for key in path[:-1]:
            target = target[key]
        if data.draw(st.booleans()) and isinstance(target, dict):
            target.pop(path[-1], None)  # a field taken out
        else:
            target[path[-1]] = data.draw(json_values)  # a field replaced by anything
        paths = list(_paths(document))[1:]
        if not paths:
            break
    return document


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=st.data())
def test_a_hand_edited_result_reads_or_names_its_bad_field(document, tmp_path, data):
    file = tmp_path / "r.json"
    file.write_text(json.dumps(mutated(document, data)))  # Infinity too: refused as not JSON
    try:
        back = read_result(file)
    except InputError as error:
        message = str(error)
        assert message.startswith(f"{file}: ") and "\n" not in message
        return
    # What the reader accepts, everything downstream takes: the table, and the file again.
    joint_table_csv(back)
    again = tmp_path / "again.json"
    write_result_json(back, again)
    assert_same_result(back, read_result(again))


@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=st.data())
def test_a_result_the_reader_accepts_makes_a_report(document, tmp_path, data):
    from hardpoints.report import report_html

    document = copy.deepcopy(document)
    joint = document["joints"][data.draw(st.integers(0, len(document["joints"]) - 1))]
    kept = (
        "name",
        "type",
        "parts",
        "location",
        "notes",
        "singular_values",
        "well_determined",
        "n_load_cases",
        "estimator",
    )
    nullable = [key for key in joint if key not in (*kept, "residuals_mm", "trajectory_mm", "extra")]
    for key in data.draw(st.lists(st.sampled_from(nullable), min_size=1, max_size=4)):
        joint[key] = None
    joint["location"] = data.draw(st.none() | st.just([None, 1.0, 2.0]))
    joint["trajectory_mm"] = [None] * len(joint["trajectory_mm"])
    file = tmp_path / "r.json"
    file.write_text(json.dumps(document))
    back = read_result(file)
    assert "<html" in report_html(back).lower()


# ---------------------------------------------------------------------------------- joint table
def test_joint_table_has_one_row_per_joint(result):
    lines = joint_table_csv(result).splitlines()
    assert lines[0].split(",") == list(TABLE_COLUMNS)
    assert len(lines) == 1 + len(result.joints)
    ball = next(line for line in lines if line.startswith("ball_front,"))
    assert float(ball.split(",")[4]) == result.joint("ball_front").location[0]


def test_joint_table_carries_the_95_percent_figures(result):
    rows = list(csv.DictReader(io.StringIO(joint_table_csv(result))))
    strut = next(r for r in rows if r["joint"] == "strut")
    cov = result.joint("strut").uncertainty.covariance_mm2
    largest = np.sqrt(np.linalg.eigvalsh(cov).max())
    assert float(strut["weakest_sigma_mm"]) == pytest.approx(largest, rel=1e-12)
    assert float(strut["ellipsoid_95_a_mm"]) == pytest.approx(np.sqrt(7.814727903251178) * largest, rel=1e-12)
    assert float(strut["axis_cone_95_deg"]) == result.joint("strut").uncertainty.axis_cone_95_deg
    ball = next(r for r in rows if r["joint"] == "ball_front")
    assert ball["axis_sigma_deg"] == ball["axis_cone_95_deg"] == ball["axis_x"] == ""


def test_joint_table_of_a_result_without_uncertainty_has_empty_uncertainty_cells():
    result = examples.identified(uncertainty="none")
    for row in csv.DictReader(io.StringIO(joint_table_csv(result))):
        assert [row[c] for c in TABLE_COLUMNS[15:21]] == [""] * 6, row
        assert row["error_95_mm"] == row["axis_error_95_deg"] == "", row
        assert row["x_mm"] != ""
    out = io.StringIO()
    print_joint_table(result, out)
    assert "95% error, axis 95% error: the uncertainty was not computed." in out.getvalue()


def test_joint_rows_and_the_terminal_table_read_every_oddity():
    rows = {row["joint"]: row for row in joint_rows(examples.every_oddity())}
    assert rows["slider"]["x_mm"] is None and rows["slider"]["axis_sigma_deg"] == 0.3
    assert rows["hinge"]["axis_sigma_deg"] is None and rows["hinge"]["ellipsoid_95_a_mm"] is None
    out = io.StringIO()
    print_joint_table(examples.every_oddity(), out)
    assert not re.search(r"\bnan\b", out.getvalue(), flags=re.IGNORECASE), out.getvalue()
    assert "mark noise not known (given by the user)" in out.getvalue()


def test_the_iges_result_writer_takes_the_new_objects(result):
    from hardpoints.io.iges import result_iges_text

    text = result_iges_text(result)
    assert all(joint.name in text for joint in result.joints) and "strut.axis" in text
    text = result_iges_text(examples.every_oddity())
    assert "not drawn: ball: location not finite" in text and "not drawn: slider.axis: no location" in text


# ------------------------------------------------------------------------- error bounds of joints
def test_the_95_error_of_an_elastic_joint_adds_its_model_error_to_the_noise_in_quadrature(result):
    strut, ball = result.joint("strut"), result.joint("ball_front")
    noise = np.sqrt(CHI2_95[3] * np.linalg.eigvalsh(strut.uncertainty.covariance_mm2).max())
    assert strut.error_95_mm == pytest.approx(np.sqrt(noise**2 + 6.5**2), rel=1e-12)
    cone = strut.uncertainty.axis_cone_95_deg
    assert strut.axis_error_95_deg == pytest.approx(np.sqrt(cone**2 + 0.41**2), rel=1e-12)
    assert ball.systematic_mm is None and ball.error_95_mm == max(ball.ellipsoid_95["semi_axes_mm"])
    assert ball.axis_error_95_deg is None
    row = next(r for r in joint_rows(result) if r["joint"] == "strut")
    assert (row["systematic_mm"], row["error_95_mm"]) == (6.5, strut.error_95_mm)


def test_a_file_without_error_bounds_reads_as_one_without_them_and_a_lost_bound_as_nan(result, tmp_path):
    data = result_to_dict(result)
    for joint in data["joints"]:
        for key in ("systematic_mm", "axis_systematic_deg", "error_95_mm", "axis_error_95_deg"):
            del joint[key]
    path = tmp_path / "old.json"
    path.write_text(json.dumps(data))
    strut = read_result(path).joint("strut")
    assert strut.systematic_mm is None and strut.error_95_mm == pytest.approx(
        np.sqrt(CHI2_95[3]) * strut.sigma_mm[0], rel=1e-12
    )
    data = result_to_dict(result)
    data["joints"][6]["systematic_mm"] = None  # an elastic joint's bound that could not be computed
    path.write_text(json.dumps(data))
    strut = read_result(path).joint("strut")
    assert math.isnan(strut.systematic_mm) and math.isnan(strut.error_95_mm)


def test_a_csv_cell_spells_out_the_sign_of_an_infinity():
    # The joint table and the batch summary write their fields alike; -inf was written "inf".
    from hardpoints.io.table import _cell

    assert [_cell(v) for v in (None, float("nan"), float("inf"), -float("inf"), 0.1, True, "x")] == [
        "", "", "inf", "-inf", "0.1", "true", "x",
    ]  # fmt: skip
    assert float(_cell(1 / 3)) == 1 / 3


def test_a_joint_uncertainty_follows_its_covariance_when_it_changes():
    """The principal axes are decomposed once per covariance: a covariance changed in place, or
    replaced, gives its own 1-sigma (diag(1, 9, 4) mm^2: 3, 2, 1 mm along y, z, x), and what a
    caller does to the arrays it got changes nothing."""
    from hardpoints.result import JointUncertainty

    u = JointUncertainty("first_order", 0.01, covariance_mm2=np.diag([1.0, 9.0, 4.0]))
    np.testing.assert_allclose(u.sigma_mm, [3.0, 2.0, 1.0])
    np.testing.assert_allclose(np.abs(u.sigma_directions), np.eye(3)[[1, 2, 0]])
    u.sigma_mm[:] = 0.0  # a caller's copy
    np.testing.assert_allclose(u.sigma_mm, [3.0, 2.0, 1.0])
    u.covariance_mm2[0, 0] = 25.0  # changed in place
    np.testing.assert_allclose(u.sigma_mm, [5.0, 3.0, 2.0])
    u.covariance_mm2 = np.diag([1.0, 1.0, 16.0])  # replaced
    np.testing.assert_allclose(u.sigma_mm, [4.0, 1.0, 1.0])
    np.testing.assert_allclose(np.abs(u.sigma_directions[0]), [0.0, 0.0, 1.0])
    u.covariance_mm2 = None
    assert np.isnan(u.sigma_mm).all()
