"""Hostile names in the exports: nothing in a name, ``source`` or a load-case label forges content.

Each format is read back by a parser that is not the writer's: pyyaml ``safe_load`` for the YAML,
``json.loads`` for Chrono, :func:`teimorbit_strict` (written here from the TeimOrbit rules: ``[NAME]``
blocks, ``$`` comment lines, ``KEY = value``, ``{columns}``, rows of quoted strings and numbers),
The set of hardpoints, blocks and keys must be exactly the expected
one, and each name must read back as written (the escapes undone by Python's own string-literal
rules, ``unicode_escape``).
"""

from __future__ import annotations

import copy
import json
import re
from types import SimpleNamespace

import numpy as np
import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import hardpoints as hp
from hardpoints import sim
from hardpoints.errors import InputError, MechanismError
from hardpoints.io import export_text
from hardpoints.io.export._escape import escape_ascii
from hardpoints.io.iges import read_iges, result_iges_text, write_result_iges
from hardpoints.io.model import read_model
from hardpoints.mechanism import JointSpec, Mechanism

#: Characters that end a line, a comment, a string or a block in one of the formats, or look binary.
HOSTILE = "\n\r\x00'\"$[]#:{},\\=+-@\t\x0b\x0c\x1c\x1d\x1e\x85\u2028\u2029\ufeff é"
names = st.text(
    alphabet=st.one_of(st.sampled_from(HOSTILE), st.characters(codec="utf-8")), min_size=0, max_size=16
)
SETTINGS = settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])

# The built-in mcpherson's joints and their default export names (hardpoints.io.export.DEFAULT_NAMES).
EXPORT_NAMES = {
    "front_ball": "hpl_lca_front_outer",
    "rear_ball": "hpl_lca_rear_outer",
    "bushing_B": "hpl_lca_front",
    "bushing_A": "hpl_extra_point",  # not an open-kinematics point: listed in a YAML comment
    "strut": "hpl_top_mount",
    "tie_rod_outer": "hpl_tierod_outer",  # written without a location: named in an Adams comment
    "tie_rod_inner": "hpl_tierod_inner",
}
OK_MACPHERSON = {
    "lower_wishbone_inboard_front", "lower_wishbone_inboard_rear", "lower_wishbone_outboard",
    "strut_top", "strut_bottom", "trackrod_inboard", "trackrod_outboard", "axle_inboard", "axle_outboard",
}  # fmt: skip
CHRONO_MACPHERSON = {
    "Name", "Type", "Template", "Spindle", "Upright",
    "Control Arm", "Strut", "Tierod", "Spring", "Shock", "Axle", "_hardpoints_notes",
    "_hardpoints_placeholders",
}  # fmt: skip


class Identified(tuple):
    """(simulation, result), shown short in hypothesis' falsifying examples."""

    def __repr__(self):
        return "<the mcpherson, simulated and identified>"


@pytest.fixture(scope="module")
def mcpherson():
    simulation = sim.simulate(
        read_model("mcpherson"), fz=[1000.0, 4000.0, 7000.0], rack=[-40.0, 0.0, 40.0], noise_mm=0.02, seed=3
    )
    return Identified((simulation, hp.identify(simulation.measurement, simulation.mechanism)))


def hostile(mcpherson, joint_names, mechanism_name, source, label, complete=False):
    """The result with its joints renamed ``j<k><name>``, its mechanism, source and reference load
    case renamed, tie_rod_outer without a location; and a mechanism giving the export names.
    ``complete``: every point Chrono and open-kinematics require (they refuse a missing one), so
    tie_rod_outer keeps its location and bushing_A is exported as hpl_lca_rear."""
    simulation, result = mcpherson
    result = copy.deepcopy(result)
    renamed = {}
    for k, joint in enumerate(result.joints):
        renamed[joint.name] = f"j{k}{joint_names[k % len(joint_names)]}"
        joint.name = renamed[joint.name]
    if not complete:
        result.joint(renamed["tie_rod_outer"]).location = None
    names = dict(EXPORT_NAMES, bushing_A="hpl_lca_rear") if complete else EXPORT_NAMES
    result.mechanism, result.source = mechanism_name, source
    result.load_cases = [label if case == result.reference_load_case else case for case in result.load_cases]
    result.reference_load_case = label
    joints = tuple(
        JointSpec(renamed[j.name], j.type, j.parts, export_name=names[j.name])
        for j in simulation.mechanism.joints
    )
    return result, Mechanism(name="corner", joints=joints), renamed


def unescaped(text):
    """Undo :func:`escape_ascii` by Python's string-literal rules (an independent decoder)."""
    return text.encode("ascii").decode("unicode_escape", errors="surrogatepass")


def assert_lines_are_printable_ascii(text):
    assert text.endswith("\n")
    for line in text[:-1].split("\n"):
        assert line.isascii() and line.isprintable(), repr(line)


# ------------------------------------------------------------------------------ the escape
@given(text=names, quote=st.sampled_from(["", "'", '"']))
def test_an_escaped_text_is_printable_ascii_and_reads_back(text, quote):
    escaped = escape_ascii(text, quote)
    assert escaped.isascii() and escaped.isprintable()
    assert not any(q in escaped for q in quote)
    assert unescaped(escaped) == text


def test_an_escaped_line_break_is_shown():
    assert escape_ascii("a\nb\u2028c'd\\", "'") == "a\\nb\\u2028c\\x27d\\\\"


# ------------------------------------------------------------------------------ TeimOrbit
_TOKEN = re.compile(r"'([^']*)'|([^\s']+)")
_ROW = re.compile(r"(?:\s*(?:'[^']*'|[^\s']+))*\s*")


def teimorbit_strict(text):
    """Blocks in order, their rows of tokens and the comment texts, by the TeimOrbit rules.

    A line is a ``$`` comment, a ``[BLOCK]`` header, a ``(SUBBLOCK)`` header, ``KEY = value``, a
    ``{column names}`` line or a row of tokens (a string in single quotes, which ends at the next
    quote, or a bare word); anything else is an error.
    """
    blocks, comments = [], []
    for line in text.splitlines():
        if line.startswith("$"):
            comments.append(line[1:].strip())
            continue
        header = re.fullmatch(r"\[(\w+)\]", line)
        if header:
            blocks.append((header.group(1), []))
            continue
        if re.fullmatch(r"\(\w+\)|\{[\w ]+\}|\w+ = \S+", line):
            continue
        assert _ROW.fullmatch(line), repr(line)
        blocks[-1][1].append([s if w == "" else w for s, w in _TOKEN.findall(line)])
    return blocks, comments


@SETTINGS
@given(joint_names=st.lists(names, min_size=1, max_size=7), mechanism_name=names, source=names, label=names)
def test_adams_names_forge_no_row_and_no_block(mcpherson, joint_names, mechanism_name, source, label):
    result, mechanism, renamed = hostile(mcpherson, joint_names, mechanism_name, source, label)
    text, _ = export_text(result, "adams", mechanism)
    assert_lines_are_printable_ascii(text)
    blocks, comments = teimorbit_strict(text)
    assert [name for name, _ in blocks] == ["MDI_HEADER", "UNITS", "HARDPOINT"]
    header, hardpoints = blocks[0][1], blocks[2][1]
    rows = {row[0]: row for row in hardpoints}
    assert set(rows) == {
        "lca_front_outer",
        "lca_rear_outer",
        "lca_front",
        "extra_point",
        "top_mount",
        "tierod_inner",
    }
    assert all(len(row) == 5 and row[1] == "left" for row in rows.values())
    assert blocks[1][1] == []  # [UNITS] holds KEY = value lines only
    strings = [unescaped(row[0]) for row in header]
    assert all(len(row) == 1 for row in header)
    assert strings[0] == f"hardpoints of {mechanism_name}" + (f", identified from {source}" if source else "")
    assert strings[1].endswith(f"; reference load case {label}")
    missing = [unescaped(c) for c in comments if "not written" in c]
    assert len(missing) == 1 and missing[0].startswith(
        f"hpl_tierod_outer (joint {renamed['tie_rod_outer']}): "
    )


def test_the_forged_row_of_issue_22_is_a_comment(mcpherson):
    evil = "x\n'evil_point' 'left' 1 2 3\n[INJECTED]"
    result, mechanism, renamed = hostile(mcpherson, [evil], evil, evil, evil)
    text, _ = export_text(result, "adams", mechanism)
    blocks, _ = teimorbit_strict(text)
    assert [name for name, _ in blocks] == ["MDI_HEADER", "UNITS", "HARDPOINT"]
    assert "evil_point" not in {row[0] for row in blocks[2][1]}
    shown = "x\\n'evil_point' 'left' 1 2 3\\n[INJECTED]"  # on the comment line, as a reader sees it
    assert f"$ hpl_tierod_outer (joint {renamed['tie_rod_outer'][:2]}{shown}): not written: " in text


# ------------------------------------------------------------------------------ YAML
@SETTINGS
@given(joint_names=st.lists(names, min_size=1, max_size=7), mechanism_name=names, source=names, label=names)
def test_open_kinematics_names_forge_no_key(mcpherson, joint_names, mechanism_name, source, label):
    result, mechanism, renamed = hostile(mcpherson, joint_names, mechanism_name, source, label, complete=True)
    text, _ = export_text(result, "open-kinematics", mechanism)
    assert_lines_are_printable_ascii(text)
    data = yaml.safe_load(text)
    assert set(data) == {"type", "name", "version", "units", "side", "hardpoints", "config"}
    assert set(data["hardpoints"]) == OK_MACPHERSON
    assert data["name"] == mechanism_name and data["type"] == "macpherson"
    comments = [unescaped(line[2:]) for line in text.splitlines() if line.startswith("# ")]
    assert (
        comments[0]
        == f"open-kinematics corner geometry, written by hardpoints export from {source or 'a result'}"
    )
    assert comments[1].endswith(f"; reference load case {label}")


# ------------------------------------------------------------------------------ Chrono JSON
@SETTINGS
@given(joint_names=st.lists(names, min_size=1, max_size=7), mechanism_name=names, source=names, label=names)
def test_chrono_names_forge_no_member(mcpherson, joint_names, mechanism_name, source, label):
    result, mechanism, _ = hostile(mcpherson, joint_names, mechanism_name, source, label, complete=True)
    text, _ = export_text(result, "chrono", mechanism)
    assert_lines_are_printable_ascii(text)
    data = json.loads(text)
    assert set(data) == CHRONO_MACPHERSON
    assert data["Name"] == f"{mechanism_name} (hardpoints export)"
    assert data["_hardpoints_notes"][1].endswith(f"; reference load case {label}")


# ------------------------------------------------------------------------------ names refused
@pytest.mark.parametrize(
    ("export_name", "shown"),
    [
        ("hpl_a\nb", r"'\\n' \(U\+000A\)"),
        ("hpl_a'b", r"\"'\" \(U\+0027\)"),
        ("hpl_\u2028", r"U\+2028"),
        ("", "is not a name"),
    ],
)
def test_an_export_name_outside_the_hardpoint_names_is_refused(mcpherson, export_name, shown):
    _, result = mcpherson
    # a mechanism that is not a hardpoints.Mechanism (JointSpec already refuses such a name)
    mechanism = SimpleNamespace(
        source="corner.toml", joints=[SimpleNamespace(name="front_ball", export_name=export_name)]
    )
    with pytest.raises(InputError, match=rf"^corner\.toml: joint 'front_ball': export_name .*{shown}"):
        export_text(result, "adams", mechanism)


# ------------------------------------------------------------------------------ IGES names
def _iges_name(name):
    """IGES refuses a control character in a Name (tested below); the reader strips a Name's outer
    blanks (Python's whitespace, U+0085 and U+2028 among them)."""
    return not re.search(r"[\x00-\x1f\x7f]", name) and name == name.rstrip()


@SETTINGS
@given(joint_names=st.lists(names.filter(_iges_name), min_size=7, max_size=7))
def test_iges_names_stay_in_their_hollerith_strings(mcpherson, joint_names, tmp_path_factory):
    _, result = mcpherson
    result = copy.deepcopy(result)
    for k, joint in enumerate(result.joints):
        joint.name = f"j{k}{joint_names[k]}"
    path = tmp_path_factory.mktemp("iges") / "result.igs"
    write_result_iges(result, path)
    data = path.read_bytes()
    # IGES fixed records: every line 80 bytes, so no name carried a byte of its own line break
    assert data.endswith(b"\n") and all(len(line) == 80 for line in data[:-1].split(b"\n"))
    read = {point.name: point.position for point in read_iges(path).points}
    assert set(read) == {joint.name for joint in result.joints}
    for joint in result.joints:
        np.testing.assert_array_equal(read[joint.name], joint.location)


def test_iges_refuses_a_line_break_in_a_joint_name(mcpherson):
    _, result = mcpherson
    result = copy.deepcopy(result)
    result.joints[0].name = "a\nb"
    with pytest.raises(MechanismError, match=r"joint 'a\\nb': a control character .* cannot be written"):
        result_iges_text(result)
