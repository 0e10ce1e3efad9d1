"""The JSON Schema of hardpoints.result/2 (src/hardpoints/schema/result-2.json), the one description
of the format: every file hardpoints writes validates, every key it allows is written, and the
reader (which walks it with hardpoints.io._schema) accepts and refuses what jsonschema does."""

import copy
import functools
import json
import tomllib
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

jsonschema = pytest.importorskip("jsonschema", reason="the schema tests need jsonschema (the test extra)")

import hardpoints as hp  # noqa: E402
from hardpoints import InputError  # noqa: E402
from hardpoints.io._schema import Validator  # noqa: E402
from hardpoints.io.model import read_model  # noqa: E402
from hardpoints.io.result import (  # noqa: E402
    MAX_DEPTH,
    SCHEMA_PATH,
    result_from_dict,
    result_to_dict,
    schema_document,
    write_result_json,
)
from hardpoints.joints import JOINT_TYPES  # noqa: E402
from hardpoints.joints._motions import ML_TYPES  # noqa: E402
from hardpoints.testing import two_part_scene  # noqa: E402

import result_examples as examples  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def validator():
    schema = schema_document()
    jsonschema.Draft202012Validator.check_schema(schema)
    return jsonschema.Draft202012Validator(schema)


def _errors(validator, document):
    return [f"{error.json_path}: {error.message[:200]}" for error in validator.iter_errors(document)]


def _as_read(document):
    """``document`` as a reader gets it from a file (a JSON round trip)."""
    return json.loads(json.dumps(document, allow_nan=False))


# ---------------------------------------------------------------------------------- the file itself
def test_the_schema_is_a_draft_2020_12_schema_with_an_id_and_a_title():
    schema = schema_document()
    assert schema["$schema"] == "https://json-schema.org/draft/2020-12/schema"
    assert schema["$id"] and "hardpoints.result/2" in schema["title"]
    jsonschema.Draft202012Validator.check_schema(schema)
    assert schema["properties"]["schema"] == {"const": "hardpoints.result/2"}
    assert schema["additionalProperties"] is False and "simulation" not in schema["required"]
    # every field is required but a joint's error bounds, which files from before them lack
    optional = {
        "joint": {"systematic_mm", "axis_systematic_deg", "error_95_mm", "axis_error_95_deg"}
        | {"estimator", "in_part_frames", "model_test", "type_selection"}
    }
    tables = ("part", "joint", "outlier", "uncertainty", "ellipsoid", "sidecar_reference")
    for name in (*tables, "joint_in_part", "model_test", "type_selection", "type_candidate"):
        assert schema["$defs"][name]["additionalProperties"] is False, name
        properties = set(schema["$defs"][name]["properties"])
        assert set(schema["$defs"][name]["required"]) == properties - optional.get(name, set()), name


def test_the_schema_ships_with_the_package():
    assert SCHEMA_PATH.is_file() and SCHEMA_PATH.name == "result-2.json"
    pyproject = tomllib.loads((ROOT / "pyproject.toml").read_text())
    data = pyproject["tool"]["setuptools"]["package-data"]["hardpoints"]
    assert "schema/*.json" in data
    assert any(r.startswith("jsonschema") for r in pyproject["project"]["optional-dependencies"]["test"])


def test_the_depth_of_free_form_values_is_the_schema_s():
    chain = [name for name in schema_document()["$defs"] if name.startswith("free_") and name != "free_table"]
    assert chain == [f"free_{k}" for k in range(MAX_DEPTH + 1)]


def test_the_reader_refuses_a_schema_keyword_it_does_not_check():
    # the schema must never say more than the reader checks: "format" is an annotation to jsonschema
    validator = Validator([{"$id": "urn:test", "type": "string", "format": "email"}], "a test")
    with pytest.raises(ValueError, match=r"keyword\(s\) \['format'\] not supported"):
        validator.check("x")


def test_any_of_takes_a_table_without_any_of_the_keys_its_alternatives_name():
    # found by the version-1 fuzz test: a Monte Carlo table of v1 requires no key, so {} and a table
    # of unknown keys are valid (as jsonschema says); a wrong value under a known key is named
    schema = {
        "$id": "urn:test",
        "anyOf": [{"type": "null"}, {"type": "object", "properties": {"draws": {"type": "integer"}}}],
    }
    validator = Validator([schema], "a test")
    for value in (None, {}, {"x": 1}, {"draws": 3}):
        assert validator.check(value) is None, value
        assert jsonschema.Draft202012Validator(schema).is_valid(value)
    assert validator.check({"draws": "3"}) == ("$.draws", "expected an integer, found the text '3'")
    assert validator.check([]) is not None


# ---------------------------------------------------------------------------------- what hardpoints writes
@functools.cache
def identified_by_the_pipeline(kind: str, estimator: str = "closed form"):
    """One joint of ``kind`` identified from an exact two-part scene with 0.02 mm noise (``"ml"``: by
    maximum likelihood, which takes no Monte Carlo check)."""
    measurement, mechanism, _ = two_part_scene(kind, np.random.default_rng(7), noise_mm=0.02)
    if estimator == "ml":
        return hp.identify(measurement, mechanism, estimator="maximum_likelihood")
    return hp.identify(measurement, mechanism, estimator="closed_form", monte_carlo=20, seed=1)


@functools.cache
def simulated_corner():
    """The built-in mcpherson (a [suspension] table) simulated, and identified."""
    from hardpoints import sim

    simulation = sim.simulate(read_model("mcpherson"), fz=[1000.0, 7000.0], rack=[-40.0, 0.0, 40.0])
    return simulation.truth, hp.identify(simulation.measurement, simulation.mechanism)


@functools.cache
def identified_with_a_noise_model(form: str):
    """A spherical joint identified with a noise model of ``form`` (per_axis, per_mark, cmm)."""
    from hardpoints.noise import NoiseModel

    measurement, mechanism, _ = two_part_scene("spherical", np.random.default_rng(7), noise_mm=0.02)
    model = {
        "per_axis": NoiseModel.per_axis([0.01, 0.01, 0.04], depth_axis=[0.0, 0.6, 0.8]),
        "per_mark": NoiseModel.per_mark({("s1", "1"): 0.03}, default_mm=0.02),
        "cmm": NoiseModel.cmm(15.0, 100.0, origin_mm=[-500.0, 0.0, 0.0], scale="estimated"),
    }[form]
    return hp.identify(measurement, mechanism, noise_model=model)


@functools.cache
def identified_with_its_type_from_the_data():
    """A universal joint whose type the data choose among three candidates (one rejected)."""
    from hardpoints.mechanism import JointSpec, Mechanism

    measurement, _, _ = two_part_scene("universal", np.random.default_rng(7), noise_mm=0.02)
    joint = JointSpec("joint", ["revolute", "universal", "spherical"], ("s1", "s2"))
    return hp.identify(measurement, Mechanism("auto", (joint,)), estimator="maximum_likelihood")


WRITTEN = {
    "identification, first order": lambda: examples.identified(),
    "identification with its type from the data": identified_with_its_type_from_the_data,
    "identification, no uncertainty": lambda: examples.identified(uncertainty="none"),
    "identification with Monte Carlo": lambda: examples.identified(monte_carlo=True),
    "every oddity": examples.every_oddity,
    "empty": lambda: examples.long_sweep(0, parts=0, joints=0),
    "truth of the simulator": lambda: simulated_corner()[0],
    "identification with a suspension": lambda: simulated_corner()[1],
    **{f"identified {kind}": functools.partial(identified_by_the_pipeline, kind) for kind in JOINT_TYPES},
    **{
        f"identified {kind}, maximum likelihood": functools.partial(identified_by_the_pipeline, kind, "ml")
        for kind in ML_TYPES
    },
    **{
        f"identified with a {form} noise": functools.partial(identified_with_a_noise_model, form)
        for form in ("per_axis", "per_mark", "cmm")
    },
}


@pytest.mark.parametrize("sidecar", [False, True], ids=["inline", "sidecar"])
@pytest.mark.parametrize("kind", list(WRITTEN))
def test_every_result_written_validates(validator, kind, sidecar, tmp_path):
    path = tmp_path / "result.json"
    write_result_json(WRITTEN[kind](), path, sidecar=sidecar)
    document = json.loads(path.read_text())
    assert _errors(validator, document) == []
    assert (document["sidecar"] is None) == (not sidecar)


def _uncertainties(document):
    return [j[k] for j in document["joints"] for k in ("uncertainty", "monte_carlo") if j[k] is not None]


#: The tables of a document, by the $defs entry (or the root, "$") that describes them.
TABLES = {
    "$": lambda d: [d],
    "part": lambda d: d["parts"],
    "joint": lambda d: d["joints"],
    "outlier": lambda d: d["outliers"],
    "outlier_run": lambda d: d.get("outlier_runs", []),
    "uncertainty": _uncertainties,
    "ellipsoid": lambda d: [u["ellipsoid_95"] for u in _uncertainties(d) if u["ellipsoid_95"] is not None],
    "sidecar_reference": lambda d: [
        j["residuals_mm"] for j in d["joints"] if isinstance(j["residuals_mm"], dict)
    ],
    "joint_in_part": lambda d: [p for j in d["joints"] for p in j.get("in_part_frames") or []],
    "model_test": lambda d: [j["model_test"] for j in d["joints"] if j.get("model_test") is not None],
    "type_selection": lambda d: [j["type_selection"] for j in d["joints"] if j.get("type_selection")],
    "type_candidate": lambda d: [
        c for j in d["joints"] if j.get("type_selection") for c in j["type_selection"]["candidates"]
    ],
    "suspension": lambda d: [d["suspension"]] if d.get("suspension") else [],
    "suspension_figures": lambda d: (
        [d["suspension"]["reference"], d["suspension"]["reference_sigma"]] if d.get("suspension") else []
    ),
    "curve": lambda d: [c for c in (d.get("suspension") or {}).get("curves", {}).values() if c is not None],
    "roll_centre": lambda d: (
        [d["suspension"]["roll_centre"]] if (d.get("suspension") or {}).get("roll_centre") else []
    ),
    "bump_geometry": lambda d: (
        [d["suspension"]["bump_geometry"]] if (d.get("suspension") or {}).get("bump_geometry") else []
    ),
    "bump_figures": lambda d: (
        [d["suspension"]["bump_geometry"][k] for k in ("figures", "sigma", "truncation")]
        if (d.get("suspension") or {}).get("bump_geometry")
        else []
    ),
    "noise_model": lambda d: [d["noise_model"]] if d.get("noise_model") is not None else [],
}


def test_every_key_the_schema_allows_is_written_by_some_example():
    schema = schema_document()
    described = {"$": schema, **{n: d for n, d in schema["$defs"].items() if "properties" in d}}
    assert set(described) == set(TABLES), "a table of the schema without its place in TABLES"
    written = {name: set() for name in TABLES}
    for make in WRITTEN.values():
        for sidecar in (None, "r.cases.npz"):
            document = _as_read(result_to_dict(make(), sidecar_name=sidecar))
            for name, tables in TABLES.items():
                for table in tables(document):
                    written[name] |= set(table)
    for name, definition in described.items():
        assert set(definition["properties"]) == written[name], name


@pytest.mark.parametrize("kind", list(JOINT_TYPES))
def test_every_joint_type_identified_by_the_pipeline_validates(validator, kind):
    document = _as_read(result_to_dict(identified_by_the_pipeline(kind)))
    assert [j["type"] for j in document["joints"]] == [kind]
    assert _errors(validator, document) == []


def test_a_truth_from_the_simulator_validates(validator):
    from hardpoints import sim

    truth = sim.simulate(read_model("mcpherson"), fz=[1000.0, 7000.0], rack=[-40.0, 0.0, 40.0]).truth
    document = _as_read(result_to_dict(truth))
    assert document["kind"] == "truth" and document["simulation"]["model"] == "mcpherson"
    assert _errors(validator, document) == []


def test_the_example_truth_validates_and_reads(validator):
    path = ROOT / "examples" / "pseudo_mcpherson" / "truth.json"
    document = json.loads(path.read_text())
    assert _errors(validator, document) == []
    assert document["kind"] == "truth" and len(document["joints"]) == 7
    assert all(joint["estimator"] is None for joint in document["joints"])  # true joints, not estimated


def test_a_truth_without_the_estimator_field_reads_as_not_estimated(tmp_path):
    document = json.loads((ROOT / "examples" / "pseudo_mcpherson" / "truth.json").read_text())
    for joint in document["joints"]:
        del joint["estimator"]  # as written before the field existed
    path = tmp_path / "truth.json"
    path.write_text(json.dumps(document))
    assert [joint.estimator for joint in hp.read_result(path).joints] == [None] * 7


# ---------------------------------------------------------------------------------- the cross-check
def violates_a_rule_the_schema_cannot_state(document) -> bool:
    """The rules of the reader beyond the JSON Schema (module docstring of hardpoints.io.result),
    written again here from their statement, for a document the schema accepts."""
    n = len(document["load_cases"])
    if document["n_load_cases"] != n:
        return True
    for names in ([p["name"] for p in document["parts"]], [j["name"] for j in document["joints"]]):
        if len(set(names)) != len(names):
            return True
    for part in document["parts"]:
        m = len(part["marks"])
        if part["n_marks"] != m or len(part["reference_marks_mm"]) != m:
            return True
        residuals = part["mark_residuals_mm"]
        if isinstance(residuals, list) and (len(residuals) != m or any(len(row) != n for row in residuals)):
            return True
    for joint in document["joints"]:
        if any(isinstance(joint[k], list) and len(joint[k]) != n for k in ("residuals_mm", "trajectory_mm")):
            return True
    return False


def reader_accepts(document, folder) -> bool:
    try:
        result_from_dict(copy.deepcopy(document), "the document", folder)
    except InputError:
        return False
    return True


def agree(validator, document, folder) -> None:
    """The reader accepts ``document`` exactly when the schema does and no other rule is broken."""
    if isinstance(document, dict) and document.get("schema") == "hardpoints.result/1":
        return  # the older schema: converted by the reader, not this schema's business
    schema = validator.is_valid(document)
    expected = schema and not violates_a_rule_the_schema_cannot_state(document)
    accepted = reader_accepts(document, folder)
    assert accepted == expected, (
        f"reader {'accepts' if accepted else 'refuses'}, schema {'accepts' if schema else 'refuses'}: "
        + "; ".join(_errors(validator, document)[:3])
    )


JSON_VALUES = st.recursive(
    st.none()
    | st.booleans()
    | st.integers(-(10**20), 10**20)
    | st.floats(allow_nan=False, allow_infinity=False)
    | st.sampled_from([0, 1, 2, 3, 9, 3.0, 9.0, -1, 0.5, "", "mm", "none", "truth", "first_order"])
    | st.lists(st.none() | st.floats(-1e3, 1e3), min_size=2, max_size=4)  # near a vector's shape
    | st.text(max_size=8),
    lambda children: (
        st.lists(children, max_size=4) | st.dictionaries(st.text(max_size=6), children, max_size=4)
    ),
    max_leaves=12,
)


def _paths(data, prefix=()):
    yield prefix
    if isinstance(data, dict):
        for key, value in data.items():
            yield from _paths(value, (*prefix, key))
    elif isinstance(data, list):
        for k, value in enumerate(data[:3]):
            yield from _paths(value, (*prefix, k))


@pytest.fixture(scope="module")
def documents():
    """Valid documents to mutate: an identification (with Monte Carlo) and every oddity."""
    return [
        _as_read(result_to_dict(examples.identified(monte_carlo=True))),
        _as_read(result_to_dict(examples.every_oddity())),
        _as_read(result_to_dict(examples.identified(uncertainty="none"))),
    ]


@settings(max_examples=400, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=st.data())
def test_the_reader_and_the_schema_accept_and_refuse_the_same_mutations(validator, documents, tmp_path, data):
    document = copy.deepcopy(data.draw(st.sampled_from(documents)))
    for _ in range(data.draw(st.integers(1, 3))):
        paths = list(_paths(document))[1:]
        if not paths:
            break
        path = data.draw(st.sampled_from(paths))
        target = document
        for key in path[:-1]:
            target = target[key]
        if data.draw(st.booleans()) and isinstance(target, dict):
            target.pop(path[-1], None)
        else:
            target[path[-1]] = data.draw(JSON_VALUES)
    agree(validator, _as_read(document), tmp_path)


# Where the two first disagreed (each fixed on one side or the other), and other edges.
EDGES = [
    (["noise_mm"], 10**400),  # beyond float64: the schema's range, the reader's check of ints
    (["noise_mm"], 10**300),
    (["joints", 0, "n_load_cases"], 9.0),  # an integral float is a JSON Schema integer
    (["joints", 0, "n_load_cases"], 9.5),
    (["parts", 0, "n_marks"], 4.0),
    (["joints", 0, "extra"], {"a": json.loads("[" * 33 + "]" * 33)}),  # 32 deep: allowed
    (["joints", 0, "extra"], {"a": json.loads("[" * 34 + "]" * 34)}),
    (["joints", 0, "extra"], {"a": json.loads("[" * 33 + "1" + "]" * 33)}),
    (["joints", 0, "extra"], {"a": json.loads('{"b":' * 33 + "1" + "}" * 33)}),
    (["joints", 0, "extra", "travel_mm"], {"sidecar": "joint0.extra.travel_mm"}),  # no sidecar named
    (["joints", 0, "residuals_mm"], {"sidecar": 3}),
    (["joints", 0, "residuals_mm"], {"sidecar": "k", "other": 1}),
    (["joints", 0, "uncertainty"], None),
    (["joints", 0, "uncertainty", "method"], "monte_carlo"),
    (["joints", 0, "monte_carlo", "method"], "first_order"),
    (["uncertainty_method"], "none"),
    (["sidecar"], "result.cases.npz"),  # named, but nothing refers to it: fine
    (["sidecar"], "a/b.npz"),
    (["sidecar"], ".."),
    (["sidecar"], "a\\b"),
    (["sidecar"], "nul\x00.npz"),
    (["sidecar"], ""),
    (["load_cases", 1], "0"),
    (["parts", 0, "marks", 1], "1"),
    (["joints", 0, "parts"], ["a"]),
    (["joints", 0, "location"], [1, None, 2]),
    (["joints", 0, "location"], [1, 2, 3, 4]),
    (["joints", 0, "location"], []),
    (["joints", 0, "trajectory_mm", 1], [1, 2, 3, 4]),
    (["joints", 0, "trajectory_mm", 1], None),
    (["parts", 0, "reference_marks_mm", 0], [1, 2]),
    (["joints", 0, "uncertainty", "covariance_mm2"], [[1, 0, 0], [0, 1, 0], [0, 0, 1], [0, 0, 0]]),
    (["joints", 0, "uncertainty", "sigma_directions"], [[1, 0, 0], [0, 1, 0]]),
    (["joints", 0, "singular_values"], []),
    (["joints", 0, "location"], [True, 1, 2]),
    (["joints", 0, "uncertainty", "covariance_mm2", 0], None),
    (["joints", 0, "uncertainty", "ellipsoid_95"], {"semi_axes_mm": [1, 2, 3]}),
    (["outliers"], [{"part": "a", "mark": "b", "load_case": "c", "offset_mm": None}]),
    (["outliers"], [{"part": "a", "mark": "b", "load_case": "c"}]),
    (["simulation"], None),
    (["simulation"], {"a": [1, {"b": None}]}),
    (["simulation"], []),
    (["kind"], "truth"),
    (["joints", 0, "colour"], "red"),
]


EDGE_IDS = [f"{'.'.join(map(str, p))}={v!r}"[:50] for p, v in EDGES]


@pytest.mark.parametrize(("path", "value"), EDGES, ids=EDGE_IDS)
def test_the_reader_and_the_schema_agree_on_the_edges(validator, documents, tmp_path, path, value):
    document = copy.deepcopy(documents[0])
    target = document
    for key in path[:-1]:
        target = target[key]
    target[path[-1]] = value
    agree(validator, document, tmp_path)


def test_a_document_with_a_sidecar_validates_and_its_references_are_its_arrays(validator, tmp_path):
    write_result_json(examples.every_oddity(), tmp_path / "r.json", sidecar=True)
    document = json.loads((tmp_path / "r.json").read_text())
    assert _errors(validator, document) == []
    references = [document["joints"][0][k] for k in ("residuals_mm", "trajectory_mm")]
    assert all(set(r) == {"sidecar"} for r in references)
    with np.load(tmp_path / "r.cases.npz") as npz:
        assert {r["sidecar"] for r in references} <= set(npz.files)
    document["sidecar"] = None  # references without a sidecar: both refuse
    assert not validator.is_valid(document) and not reader_accepts(document, tmp_path)


# ---------------------------------------------------------------------------------- the fast path
NUMBER_LISTS = {
    "numbers or null": {"type": "array", "items": {"$ref": "#/$defs/number_or_null"}},
    "points": {"type": "array", "items": {"$ref": "#/$defs/vector_or_null"}},
    "lists of numbers": {
        "type": "array",
        "items": {"type": "array", "items": {"$ref": "#/$defs/number_or_null"}},
    },
    "free": {"$ref": "#/$defs/free_0"},
}
EDGE_NUMBERS = st.sampled_from(
    [None, True, False, 0, -1, 2.5, "1", 1e308, -1e308, float("inf"), -float("inf")]
)
BIG_INTEGERS = st.sampled_from([int(1.7976931348623157e308), int(1.7976931348623157e308) + 1, -(10**309)])
SCALARS = EDGE_NUMBERS | BIG_INTEGERS | st.floats(allow_nan=False) | st.integers()
ELEMENTS = SCALARS | st.lists(SCALARS, min_size=0, max_size=4) | st.none()


@settings(max_examples=300, deadline=None)
@given(kind=st.sampled_from(list(NUMBER_LISTS)), values=st.lists(ELEMENTS, max_size=12), data=st.data())
def test_a_list_checked_at_once_is_judged_as_jsonschema_judges_it(kind, values, data):
    # lists of numbers are checked in one numpy call (hardpoints.io._schema): never another answer
    if data.draw(st.booleans()):  # a long, valid list around them, as in a sweep
        values = [*([[1.0, None, 3.0]] if kind == "points" else [0.5]) * 50, *values]
    schema = {**schema_document(), **NUMBER_LISTS[kind]}
    schema.pop("properties"), schema.pop("required"), schema.pop("additionalProperties"), schema.pop("allOf")
    ours = Validator([schema], "a list").check(values)
    theirs = jsonschema.Draft202012Validator(schema).is_valid(values)
    assert (ours is None) == theirs, ours
