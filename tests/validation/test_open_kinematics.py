"""docs/suspension.md's comparison with open-kinematics is what validation/run_open_kinematics.py prints.

open-kinematics needs Python >= 3.12 and its own dependencies; hardpoints' tests run in hardpoints'
Python, which cannot import it. hardpoints' own columns (its figures and sigmas, the identified
linkage's) are computed here always; the whole block, open-kinematics' columns with them, only
when ``HARDPOINTS_OK_CHECKOUT`` (an open-kinematics checkout, at the commit the docs quote) and
``HARDPOINTS_OK_PYTHON`` (a Python that imports numpy, scipy, pydantic and pyyaml) are set:
skipped otherwise, saying so.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest
from figures import figures_agree
from run_open_kinematics import (
    ROWS,
    corners,
    rack_line,
    steer_ratio_steps,
    table,
    true_rack_joint_line,
    unsure_joints,
)

ROOT = Path(__file__).resolve().parents[2]
SCRIPT = ROOT / "validation" / "run_open_kinematics.py"

#: A fixed seed's identification, printed to 3 or 4 decimals: equal to 1e-4 relative on another
#: machine (its BLAS rounds otherwise, and the iterative fits stop a few ulps elsewhere).
RTOL = ATOL = 1e-4


def _block() -> list[str]:
    text = (ROOT / "docs" / "suspension.md").read_text(encoding="utf-8")
    after = text.split("python validation/run_open_kinematics.py --checkout DIR --python PY` (an", 1)[1]
    return after.split("```text\n", 1)[1].split("```", 1)[0].rstrip("\n").splitlines()


def _agree(shown: str, printed: str) -> None:
    assert figures_agree(shown, printed, rtol=RTOL, atol=ATOL), f"\nshown:   {shown}\nprinted: {printed}"


def test_docs_quote_hardpoints_columns_as_computed() -> None:
    """Per corner: the table's header and rows cut to hardpoints' columns (the label, its figure and
    sigma, the linkage's), the rack travel the steer ratio rests on, the noise-free steer ratio, the
    linkage with the rack's joint at the model's point, the joints without a sigma: as the script
    computes them now."""
    shown = _block()
    for name, (result, spec) in corners().items():
        start = shown.index(f"{name}: loaded by load_geometry, solved at the reference") + 1
        ours = table(result, spec)
        assert len(ours) == len(ROWS) + 1
        for k, printed in enumerate(ours):
            _agree(shown[start + k][: len(printed)].rstrip(), printed.rstrip())
        lines = (
            rack_line(result, spec.in_vehicle_frame()),
            steer_ratio_steps(name, spec),
            true_rack_joint_line(name, result, spec.in_vehicle_frame()),
            f"  joints without a sigma, left out of the linkage's: {unsure_joints(result)}",
        )
        for k, printed in enumerate(lines):
            _agree(shown[start + len(ours) + k], printed)


def test_docs_quote_the_whole_comparison_as_printed() -> None:
    """With open-kinematics at hand: the block is the script's whole output."""
    checkout, python = os.environ.get("HARDPOINTS_OK_CHECKOUT"), os.environ.get("HARDPOINTS_OK_PYTHON")
    if not checkout or not python:
        pytest.skip(
            "open-kinematics' columns not checked: set HARDPOINTS_OK_CHECKOUT to an open-kinematics "
            "checkout and HARDPOINTS_OK_PYTHON to a Python >= 3.12 with numpy, scipy, pydantic and pyyaml"
        )
    run = subprocess.run(
        [sys.executable, str(SCRIPT), "--checkout", checkout, "--python", python],
        capture_output=True,
        text=True,
        env=os.environ.copy(),
    )
    assert run.returncode == 0, run.stdout + run.stderr
    shown, printed = _block(), run.stdout.rstrip("\n").splitlines()
    assert len(shown) == len(printed), run.stdout
    for a, b in zip(shown, printed, strict=True):
        _agree(a, b)
