"""The files of a simulation: the measurement, its truth (a result document) and its mechanism file.

The simulator (:mod:`hardpoints.sim`) computes and never writes; this module turns a
:class:`~hardpoints.sim.Simulation` into the content of its three files and writes them, all or
nothing, as every command does (:func:`~hardpoints.io.check_outputs`,
:func:`~hardpoints.io.write_outputs`); and the files of ``hardpoints demo`` (the simulation's,
the result and the comparison).
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import TYPE_CHECKING, Any

from ..errors import InputError, OutputError
from ..measurement import Measurement
from ._outputs import Content, check_outputs, write_outputs

if TYPE_CHECKING:
    from ..sim import Simulation

__all__ = [
    "demo_files",
    "demo_paths",
    "prepare_folder",
    "simulation_files",
    "simulation_paths",
    "write_simulation",
]


def simulation_paths(stem: str | os.PathLike[str]) -> dict[str, Path]:
    """Where :func:`write_simulation` writes: ``measurement``, ``truth`` and ``mechanism``.

    ``marks.csv`` (or ``marks``) -> ``marks.csv``, ``marks.truth.json``, ``marks.mechanism.toml``;
    ``marks.igs`` -> the measurement as IGES.

    Raises
    ------
    InputError
        ``stem`` has no file name, or a suffix other than ``.csv``, ``.igs`` and ``.iges``.
    """
    stem = Path(stem)
    if not stem.name:
        raise InputError(f"{os.fspath(stem)!r}: give the measurement a file name, e.g. marks.csv")
    suffix = stem.suffix.lower()
    if suffix in (".csv", ".igs", ".iges"):
        stem = stem.with_suffix("")
    elif suffix:
        raise InputError(
            f"cannot write {stem}: the simulated measurement is written as .csv or .igs/.iges (its suffix "
            f"chooses the format), not {stem.suffix}; name it e.g. {stem.with_suffix('.csv')}"
        )
    else:
        suffix = ".csv"
    return {
        "measurement": stem.with_name(stem.name + suffix),
        "truth": stem.with_name(stem.name + ".truth.json"),
        "mechanism": stem.with_name(stem.name + ".mechanism.toml"),
    }


def simulation_files(simulation: Simulation, paths: dict[str, Path]) -> dict[str, Content]:
    """The content of each file of :func:`simulation_paths`, for :func:`~hardpoints.io.write_outputs`.

    ``measurement``: CSV text, or IGES bytes (one byte per character); ``truth``: the truth
    (a :class:`~hardpoints.result.Result` of kind ``"truth"``) as a ``hardpoints.result/2``
    document, every array inline, streamed; ``mechanism``: TOML text.
    """
    from .csv import measurement_csv_text
    from .result import result_json

    if paths["measurement"].suffix.lower() == ".csv":
        measurement: str | bytes = measurement_csv_text(simulation.measurement)
    else:
        from .iges import measurement_iges_text

        marks = _reference_first(simulation.measurement)
        # Short labels S<part>M<mark> need numeric mark labels; Names part.mark always work.
        numeric = all(mark.isdigit() for marks_of in marks.marks for mark in marks_of)
        text = measurement_iges_text(marks, labels=numeric, file_name=paths["measurement"].name)
        measurement = text.encode("latin-1")
    header = f"# mechanism of {simulation.model.name}, written by hardpoints.sim\n"
    return {
        "measurement": measurement,
        "truth": result_json(simulation.truth),
        "mechanism": header + simulation.mechanism.to_toml(),
    }


def write_simulation(simulation: Simulation, stem: str | os.PathLike[str]) -> dict[str, Path]:
    """Write the measurement, ``<stem>.truth.json`` and ``<stem>.mechanism.toml``, all or nothing.

    Parameters
    ----------
    simulation : Simulation
    stem : str or path-like
        ``marks.csv`` (or ``marks``): the measurement as ``marks.csv``. ``marks.igs``: as one
        IGES file holding every load case, the entity subscript numbering the load cases
        1, 2, ... with the reference load case first (the Start section lists the labels).

    Returns
    -------
    dict
        ``{"measurement": path, "truth": path, "mechanism": path}``.

    Raises
    ------
    OutputError
        A path cannot be written (see :func:`hardpoints.io.check_outputs`); nothing is written then.
    """
    paths = simulation_paths(stem)
    outputs = check_outputs({f"the {kind} file": path for kind, path in paths.items()})
    files = simulation_files(simulation, paths)
    write_outputs((outputs[f"the {kind} file"], files[kind]) for kind in paths)
    return paths


def _reference_first(measurement: Measurement) -> Measurement:
    """The same marks with the reference load case moved to the front (it reads back as the first)."""
    ref = measurement.reference_index
    order = [ref] + [k for k in range(len(measurement.load_cases)) if k != ref]
    return Measurement(
        measurement.points[order],
        tuple(measurement.load_cases[k] for k in order),
        measurement.parts,
        measurement.marks,
        measurement.reference,
        measurement.source,
    )


def demo_paths(folder: str | os.PathLike[str], model: str = "mcpherson") -> dict[str, Path]:
    """Where ``hardpoints demo`` writes: ``measurement``, ``truth``, ``mechanism`` (as
    :func:`simulation_paths`), ``result``, ``fit`` (the elastokinematic fit, ``hardpoints.fit/1``)
    and ``comparison``, in ``folder``."""
    stem = Path(folder) / Path(str(model)).stem
    paths = simulation_paths(stem.with_suffix(".csv"))
    paths["result"] = stem.with_name(stem.name + ".result.json")
    paths["fit"] = stem.with_name(stem.name + ".fit.json")
    paths["comparison"] = stem.with_name(stem.name + ".comparison.json")
    return paths


def demo_files(demo, paths: dict[str, Path]) -> dict[str, Any]:
    """The content of each file of :func:`demo_paths` for a :class:`~hardpoints.demo.DemoResult`
    (``fit`` only if the demo made a fit)."""
    from .result import result_json

    files: dict[str, Any] = simulation_files(demo.simulation, paths)
    files["result"] = result_json(demo.result)
    if demo.fit is not None:
        from .fit import fit_json

        files["fit"] = fit_json(demo.fit)
    files["comparison"] = json.dumps(demo.to_dict(), indent=2) + "\n"
    return files


def prepare_folder(folder: str | os.PathLike[str], option: str = "--folder") -> bool:
    """Create ``folder`` if it does not exist (its parent must); True if it was created.

    Raises
    ------
    OutputError
        ``folder`` exists and is not a folder, its parent does not exist, or it cannot be made.
    """
    folder = Path(folder)
    if folder.is_dir():
        return False
    if folder.exists() or folder.is_symlink():
        raise OutputError(f"{option} {folder}: exists and is not a folder; give a folder for the files")
    if not folder.parent.is_dir():
        raise OutputError(f"{option} {folder}: no such folder '{folder.parent}'; create it first")
    try:
        folder.mkdir()
    except OSError as error:
        raise OutputError(f"{option} {folder}: cannot create it ({error.strerror or error})") from None
    return True
