"""The JSON files hardpoints reads (a result, a fit result): a key given twice is refused, naming it.

``json.loads`` keeps the last of two equal keys in a table; a file edited by hand (or merged by a
tool) with one field twice would be read as whichever came last, silently.
"""

import json

import pytest

from hardpoints import InputError
from hardpoints.io.fit import read_fit
from hardpoints.io.result import read_result, result_to_dict

import result_examples as examples


@pytest.fixture(scope="module")
def document():
    return json.loads(json.dumps(result_to_dict(examples.identified())))


def _twice(text: str, first: str, again: str, after: str = "") -> str:
    """``text`` with ``again`` written right after the first ``first`` that follows ``after``."""
    at = text.index(first, text.index(after)) + len(first)
    return text[:at] + again + text[at:]


# (where the key is added, the key and value written again, the JSON path of the key)
TWICE = [
    ('"noise_mm":', ' 0.5, "noise_mm":', "$.noise_mm"),
    ('"name":"strut",', '"location":[0,0,0],', "$.joints[6].location"),
    ('"name":"strut",', '"name":"strut",', "$.joints[6].name"),
    ('"covariance_mm2":', ' null, "covariance_mm2":', "$.joints[0].uncertainty.covariance_mm2"),
    ('"extra":{', '"solver":"x",', "$.joints[6].extra.solver"),
]


@pytest.mark.parametrize(("first", "again", "at"), TWICE, ids=[at for *_, at in TWICE])
def test_a_result_with_a_key_given_twice_is_refused_naming_the_file_the_key_and_its_path(
    document, tmp_path, first, again, at
):
    path = tmp_path / "r.json"
    text = json.dumps(document, separators=(",", ":"))
    path.write_text(_twice(text, first, again, after='"name":"strut"' if "extra" in first else ""))
    with pytest.raises(InputError) as error:
        read_result(path)
    key = at.rsplit(".", 1)[1]
    assert str(error.value) == f"{path}: {at}: the key {key!r} is given twice in this table; keep one"


def test_a_key_with_an_odd_name_given_twice_is_named_in_brackets(document, tmp_path):
    path = tmp_path / "r.json"
    text = json.dumps(document, separators=(",", ":"))
    path.write_text(_twice(text, '"extra":{', '"odd key \\u00e9":1,"odd key \\u00e9":2,', '"name":"strut"'))
    with pytest.raises(InputError) as error:
        read_result(path)
    expected = "$.joints[6].extra[\"odd key \\u00e9\"]: the key 'odd key \u00e9' is given twice"
    assert expected in str(error.value)


def test_a_key_given_twice_in_two_tables_apart_is_fine(document, tmp_path):
    path = tmp_path / "r.json"  # every joint has a "name": one per table
    path.write_text(json.dumps(document))
    assert [j.name for j in read_result(path).joints] == [j["name"] for j in document["joints"]]


@pytest.mark.parametrize("command", ["report", "export"])
def test_report_and_export_refuse_a_result_with_a_key_given_twice(cli, document, tmp_path, snapshot, command):
    path = tmp_path / "r.json"
    text = json.dumps(document, separators=(",", ":"))
    path.write_text(_twice(text, '"name":"strut",', '"location":[0,0,0],'))
    before = snapshot(tmp_path)
    args = (
        ["--format", "adams", "-o", tmp_path / "out.txt"]
        if command == "export"
        else ["-o", tmp_path / "r.html"]
    )
    out = cli(command, path, *args)
    assert out.code == 1
    out.one_line_error(f"{path}: $.joints[6].location: the key 'location' is given twice")
    assert snapshot(tmp_path) == before


def test_a_fit_file_with_a_key_given_twice_is_refused(tmp_path):
    path = tmp_path / "fit.json"
    path.write_text('{"schema": "hardpoints.fit/1", "units": {"length": "mm", "length": "m"}}')
    with pytest.raises(InputError) as error:
        read_fit(path)
    assert (
        str(error.value) == f"{path}: $.units.length: the key 'length' is given twice in this table; keep one"
    )


def test_a_fit_file_that_is_not_json_is_one_line(tmp_path):
    path = tmp_path / "fit.json"
    for text, message in (("{", "line 1: not valid JSON"), ('{"a": NaN}', "NaN is not a JSON value")):
        path.write_text(text)
        with pytest.raises(InputError, match=f"^{path}: {message}"):
            read_fit(path)
    path.write_text("[" * 100_000 + "]" * 100_000)
    with pytest.raises(
        InputError, match=f"^{path}: not a fit result file: lists or tables nested too deeply"
    ):
        read_fit(path)
