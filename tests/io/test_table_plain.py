"""The joint table in a file or a pipe, laid out without rich: as rich lays out the same cells.

rich prints the table on a terminal; in a file or a pipe :func:`hardpoints.io.table.print_joint_table`
lays it out itself, so that a command's start does not import rich (issue 20). rich is the second
method here: its ``SIMPLE_HEAD`` table of the same cells, without edges, in a console as wide as
the table needs, is the plain layout line for line.
"""

import io
from pathlib import Path

import pytest
from rich import box
from rich.console import Console
from rich.table import Table
from rich.text import Text

import hardpoints as hp
from hardpoints.io.table import _TERMINAL_COLUMNS, _terminal_cells, joint_rows, print_joint_table

import result_examples as examples

EXAMPLE = Path(__file__).resolve().parents[2] / "examples" / "pseudo_mcpherson"


def _by_rich(result) -> list[str]:
    """The table's lines (under its title) as rich lays them out in a console 10 000 columns wide."""
    buffer = io.StringIO()
    console = Console(file=buffer, width=10_000, highlight=False)
    table = Table(box=box.SIMPLE_HEAD, show_edge=False, pad_edge=False)
    for column, right in _TERMINAL_COLUMNS:
        table.add_column(column, justify="right" if right else "left", no_wrap=True)
    for cells, determined in (_terminal_cells(row) for row in joint_rows(result)):
        table.add_row(*(Text(cell) for cell in cells), Text("yes" if determined else "NO"))
    console.print(table)
    return [line.rstrip() for line in buffer.getvalue().splitlines()]


def _identified(**options):
    return hp.identify(
        hp.read_measurement(EXAMPLE / "marks.csv"), hp.read_mechanism(EXAMPLE / "mechanism.toml"), **options
    )


def _renamed(names: dict[int, str]):
    result = _identified(estimator="closed_form")
    for k, name in names.items():
        result.joints[k].name = name
    return result


@pytest.mark.parametrize(
    "make",
    [
        lambda: _identified(),
        lambda: _identified(uncertainty="none"),  # the uncertainty columns empty
        examples.every_oddity,  # no location, no axis, values not finite
        # markup, wide and combining characters
        lambda: _renamed({0: "[bold]ball[/bold]", 1: "前輪ボール", 2: "cafe\u0301"}),
        # what a mechanism file's joint name may hold (TOML escapes): characters rich drops (carriage
        # return, bell), an escape sequence, a zero-width space, a line break in a cell
        lambda: _renamed({1: "ball\r\x07rear", 2: "\x1b[31mtie", 3: "a\u200bb", 4: "two\nlines"}),
    ],
)
def test_the_table_in_a_file_is_laid_out_as_rich_lays_it_out(make):
    result = make()
    stream = io.StringIO()
    print_joint_table(result, stream)
    lines = stream.getvalue().splitlines()
    expected = _by_rich(result)
    assert (
        lines[0]
        == f"{result.mechanism}: joints in the reference load case {result.reference_load_case!r} (mm)"
    )
    assert lines[1 : 1 + len(expected)] == expected
    # titles, rule, a line per joint (two for a name on two lines)
    assert len(expected) == 2 + len(result.joints) + sum("\n" in j.name for j in result.joints)
    assert all(line == line.rstrip() for line in lines)


def test_a_title_wider_than_the_table_is_printed_whole():
    result = _identified(estimator="closed_form")
    result.mechanism = "a mechanism named at length " * 20  # rich would wrap it to the table's width
    stream = io.StringIO()
    print_joint_table(result, stream)
    assert (
        stream.getvalue().splitlines()[0] == f"{result.mechanism}: joints in the reference load case '0' (mm)"
    )


def test_a_name_with_a_tab_is_printed_whole_its_tab_expanded():
    # rich measures a tab as no column and then cuts the expanded name short ("ball    fro…")
    result = _renamed({0: "ball\tfront"})
    stream = io.StringIO()
    print_joint_table(result, stream)
    header, rule, first = stream.getvalue().splitlines()[1:4]
    assert first.startswith("ball    front   spherical ")
    assert header.index("type") == first.index("spherical") and len(rule) >= len(first)
