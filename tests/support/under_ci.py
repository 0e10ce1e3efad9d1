"""What CI requires: a check that skips on a developer's machine fails under CI instead.

CI (``.ci/run``) sets the environment variable ``CI``; there the independent engine (Exudyn) and
the browser must be installed, so a test that needs them fails rather than skips.
"""

from __future__ import annotations

import importlib.util
import os

import pytest


def in_ci() -> bool:
    """True when the environment variable CI is set (to anything but "", "0" or "false")."""
    return os.environ.get("CI", "").strip().lower() not in ("", "0", "false")


def require_exudyn(unchecked: str) -> None:
    """Skip without Exudyn, saying that ``unchecked`` (e.g. "the steer axis") was not checked against
    an independent engine; fail instead under CI, where it must be installed."""
    if importlib.util.find_spec("exudyn") is None:
        reason = "Exudyn is not installed (pip install exudyn)"
        if in_ci():
            pytest.fail(f"{reason}; CI is set, so hardpoints must be checked against it", pytrace=False)
        pytest.skip(f"{reason}; {unchecked} was not checked against an independent engine")
