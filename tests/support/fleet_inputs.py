"""Inputs for the tests of ``hardpoints batch``: noisy copies of the example corner, as CSV files.

``tests/support`` is on pytest's ``pythonpath`` (``pyproject.toml``)::

    import fleet_inputs

:func:`write_fleet` writes ``<folder>/car00/marks.csv``, ``car01/marks.csv``, ... : the
pseudo-McPherson corner of ``hardpoints.testing`` (the example's construction), each with its
own seed of 0.02 mm noise and body motion, and a ``mechanism.toml`` beside each (and one shared
``mechanism.toml`` in ``folder``).
"""

from __future__ import annotations

import functools
from pathlib import Path

import numpy as np

from hardpoints.io.csv import measurement_csv_text
from hardpoints.testing import pseudo_mcpherson

NOISE_MM = 0.02


@functools.cache
def corner_files(seed: int) -> tuple[str, str]:
    """The CSV text and mechanism TOML of the corner with the noise of ``seed`` (cached)."""
    scene = pseudo_mcpherson(np.random.default_rng(seed), noise_mm=NOISE_MM, body_motion=True)
    return measurement_csv_text(scene.measurement), scene.mechanism.to_toml()


def write_fleet(folder: Path, n: int, *, first_seed: int = 0) -> list[Path]:
    """Write ``n`` cars under ``folder`` (see the module docstring); returns their ``marks.csv``."""
    paths = []
    for k in range(n):
        marks, mechanism = corner_files(first_seed + k)
        car = folder / f"car{k:02d}"
        car.mkdir(parents=True, exist_ok=True)
        (car / "marks.csv").write_text(marks, encoding="utf-8")
        (car / "mechanism.toml").write_text(mechanism, encoding="utf-8")
        paths.append(car / "marks.csv")
    (folder / "mechanism.toml").write_text(corner_files(first_seed)[1], encoding="utf-8")
    return paths
