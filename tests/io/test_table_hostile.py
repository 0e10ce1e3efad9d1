"""The joint table and summary.csv: no name starts a spreadsheet formula or breaks a row.

Read back with the csv module (RFC 4180), an independent parser.
"""

from __future__ import annotations

import copy
import csv
import io

import numpy as np
import pytest

import hardpoints as hp
from hardpoints import sim
from hardpoints.io.model import read_model
from hardpoints.io.summary import summary_csv_text, summary_rows
from hardpoints.io.table import joint_table_csv


@pytest.fixture(scope="module")
def mcpherson():
    simulation = sim.simulate(
        read_model("mcpherson"), fz=[1000.0, 4000.0, 7000.0], rack=[-40.0, 0.0, 40.0], noise_mm=0.02, seed=3
    )
    return simulation, hp.identify(simulation.measurement, simulation.mechanism)


FORMULAS = ['=HYPERLINK("http://x","y")', "+1+1", "-2+3", "@SUM(A1)", "\t=1", "\r=1"]


def test_the_joint_table_starts_no_formula_and_forges_no_row(mcpherson):
    _, result = mcpherson
    result = copy.deepcopy(result)
    odd = [*FORMULAS, 'a\nb,c"d']
    for joint, name in zip(result.joints, odd):
        joint.name = name
    rows = list(csv.reader(io.StringIO(joint_table_csv(result))))
    assert len(rows) == 1 + len(result.joints)
    read = [row[0] for row in rows[1:]]
    # OWASP: a cell that starts a formula is prefixed with a single quote, shown as text
    assert read == ["'" + name for name in FORMULAS] + ['a\nb,c"d']
    x = rows[0].index("x_mm")
    np.testing.assert_array_equal([float(row[x]) for row in rows[1:]], [j.location[0] for j in result.joints])


def test_the_batch_summary_starts_no_formula(mcpherson):
    _, result = mcpherson
    result = copy.deepcopy(result)
    result.joints[0].name = "=cmd|' /C calc'!A0"
    rows = summary_rows(result, input="-input.csv", status="done", result_path="@r.json")
    read = list(csv.DictReader(io.StringIO(summary_csv_text(rows))))
    assert len(read) == len(result.joints)
    assert (read[0]["joint"], read[0]["input"], read[0]["result"]) == (
        "'=cmd|' /C calc'!A0",
        "'-input.csv",
        "'@r.json",
    )
    assert float(read[0]["x_mm"]) == result.joints[0].location[0]
