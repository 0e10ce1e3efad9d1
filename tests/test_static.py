"""The tree is clean for the linter, the formatter and the type checker, as CI runs them.

They run here, in the README's test command, so that CI (``.ci/run``) and a developer's
``python -m pytest`` check the same things. Their versions are pinned to one minor release in the
``test`` extra: a newer release may add rules, and a verdict must not change with the machine.
"""

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _run(*command: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(command, cwd=ROOT, capture_output=True, text=True, timeout=600)


def test_ruff_finds_nothing():
    out = _run(sys.executable, "-m", "ruff", "check", "--no-cache", ".")
    assert out.returncode == 0, out.stdout + out.stderr


def test_the_code_is_formatted_as_ruff_formats_it():
    out = _run(sys.executable, "-m", "ruff", "format", "--check", "--no-cache", ".")
    assert out.returncode == 0, out.stdout + out.stderr


def test_mypy_finds_no_error_in_the_package():
    # the files and settings are pyproject.toml's [tool.mypy]; no cache, so that a stale one cannot
    # hide an error
    out = _run(sys.executable, "-m", "mypy", "--no-incremental", "--cache-dir", "/dev/null")
    assert out.returncode == 0, out.stdout + out.stderr
    assert "Success: no issues found" in out.stdout
