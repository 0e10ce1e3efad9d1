"""Readers and writers: files in, :class:`~hardpoints.measurement.Measurement` out, results out.

The inputs of an identification (a measurement and its mechanism) are read by one function,
:func:`read_inputs`, for ``hardpoints identify`` and ``hardpoints batch`` alike.

Results: :mod:`hardpoints.io.result` (schema ``hardpoints.result/2``, its JSON Schema and the
``.npz`` sidecar of long sweeps); simulations: :mod:`hardpoints.io.simulation`; the simulator's
model files: :mod:`hardpoints.io.model`; the joint table: :mod:`hardpoints.io.table`.

Nothing here computes: adding a file format touches this package alone.
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import BinaryIO, TextIO, cast

from ..errors import InputError
from ..measurement import Measurement
from ._inputs import STDIN_NAME, read_inputs
from ._outputs import REMOVE, STDOUT, OutputPath, check_outputs, write_outputs
from .csv import read_measurement_csv, write_measurement_csv
from .mechanism import read_mechanism
from .result import read_result, result_contents, result_json, sidecar_path, write_result_json
from .simulation import (
    demo_files,
    demo_paths,
    prepare_folder,
    simulation_files,
    simulation_paths,
    write_simulation,
)

__all__ = [
    "REMOVE",
    "STDOUT",
    "OutputPath",
    "check_outputs",
    "write_outputs",
    "measurement_files",
    "measurement_format",
    "read_measurement",
    "read_inputs",
    "STREAM_FORMATS",
    "STDIN_NAME",
    "read_measurement_c3d",
    "write_measurement_c3d",
    "read_mechanism",
    "read_model",
    "parse_model",
    "builtin_models",
    "read_measurement_iges",
    "read_label_map_csv",
    "write_measurement_csv",
    "write_measurement_iges",
    "read_result",
    "write_result_json",
    "result_json",
    "result_contents",
    "sidecar_path",
    "simulation_files",
    "simulation_paths",
    "demo_files",
    "demo_paths",
    "prepare_folder",
    "write_simulation",
    "write_result_iges",
    "write_joint_table_csv",
    "read_loads",
    "loads_csv_text",
    "fit_json",
    "read_fit",
    "model_toml",
    "print_fit_table",
    "export_text",
]


IGES_SUFFIXES = (".igs", ".iges")
#: The suffix of C3D files (optical tracking), read by :mod:`hardpoints.io.c3d`.
C3D_SUFFIX = ".c3d"


def read_measurement(
    paths: str | os.PathLike[str] | Sequence[str | os.PathLike[str]] | BinaryIO | TextIO,
    *,
    reference: str | None = None,
    part_numbers: Mapping[int, str] | None = None,
    label_map: Mapping[str, tuple[str, str]] | None = None,
    marker_sets: Mapping[str, Sequence[str]] | None = None,
    unknown_labels: str | None = None,
    frames: tuple[int | None, int | None] | None = None,
    every: int | None = None,
    format: str | None = None,
    name: str | None = None,
) -> Measurement:
    """Read a measurement, choosing the reader by the files' suffix (or ``format``, for a stream).

    Parameters
    ----------
    paths : path, sequence of paths, directory, glob pattern, or readable stream
        One ``.csv`` file; one ``.c3d`` file (optical tracking, ``docs/c3d.md``); or IGES
        (``.igs``, ``.iges``): one file holding every load case, one file per load case, a
        directory of them or a pattern (see ``docs/iges.md``). Or an open stream such as
        ``sys.stdin.buffer`` (binary, read as a file is; or text), given with ``format``: CSV,
        or IGES holding every load case in one file. It is read to its end and not closed.
    reference : str, optional
        Reference load case label (C3D: a frame number); default: the first load case.
    part_numbers : dict of int to str, optional
        IGES short labels ``S3M1``: part number -> part name (``Mechanism.part_numbers``).
    label_map : dict of str to (str, str), optional
        IGES point name or label -> (part, mark).
    marker_sets, unknown_labels, frames, every
        C3D only (:func:`~hardpoints.io.c3d.read_measurement_c3d`): part -> marker labels
        (``Mechanism.marker_sets``), ``"error"`` or ``"ignore"`` for labels of no part, the
        frames ``(first, last)`` to read and every how many to keep. Given with another format,
        an error.
    format : {"csv", "iges"}, optional
        The format of a stream (required then; a file's format comes from its suffix).
    name : str, optional
        How messages and :attr:`Measurement.source` name a stream, e.g. ``"<stdin>"``.

    Raises
    ------
    InputError
        An unknown format, a stream without ``format`` (or C3D from a stream), and whatever the
        reader refuses, naming the file (or the stream) and the line.
    """
    c3d_options = {
        "marker_sets": marker_sets,
        "unknown_labels": unknown_labels,
        "frames": frames,
        "every": every,
    }
    if hasattr(paths, "read"):
        return _read_stream(
            cast("BinaryIO | TextIO", paths),
            format=format,
            name=name,
            reference=reference,
            part_numbers=part_numbers,
            label_map=label_map,
            c3d_options=c3d_options,
        )
    if format is not None or name is not None:
        raise InputError(
            f"{_items(paths)[0]}: format and name are for a stream; a file's format comes from its suffix"
        )
    items = _items(paths)
    kind = _kind(items)
    if kind == "c3d":
        from .c3d import read_measurement_c3d

        return read_measurement_c3d(
            items[0],
            reference=reference,
            marker_sets=marker_sets,
            unknown_labels="error" if unknown_labels is None else unknown_labels,
            frames=frames,
            every=1 if every is None else every,
        )
    odd = next((name for name, value in c3d_options.items() if value is not None), None)
    if odd is not None:
        raise InputError(
            f"{items[0]}: {odd} is an option of C3D input (.c3d files); this measurement is {kind.upper()}"
        )
    if kind == "csv":
        return read_measurement_csv(items[0], reference=reference)
    from .iges import read_measurement_iges

    return read_measurement_iges(items, part_numbers=part_numbers, label_map=label_map, reference=reference)


#: The formats a measurement can be read in from a stream (standard input).
STREAM_FORMATS = ("csv", "iges")


def _read_stream(
    stream: BinaryIO | TextIO,
    *,
    format: str | None,
    name: str | None,
    reference: str | None,
    part_numbers: Mapping[int, str] | None,
    label_map: Mapping[str, tuple[str, str]] | None,
    c3d_options: Mapping[str, object],
) -> Measurement:
    """A measurement read from a stream: CSV (the file reader, fed the stream) or one-file IGES."""
    shown = name if name is not None else "the stream"
    if format not in STREAM_FORMATS:
        why = (
            "C3D is read from its .c3d file, not from a stream"
            if format == "c3d"
            else f"unknown format {format!r}"
            if format is not None
            else "a stream has no suffix to tell its format"
        )
        raise InputError(f"{shown}: {why}; give format 'csv' or 'iges'")
    odd = next((option for option, value in c3d_options.items() if value is not None), None)
    if odd is not None:
        raise InputError(f"{shown}: {odd} is an option of C3D input (.c3d files); this stream is {format}")
    if format == "csv":
        return read_measurement_csv(stream, reference=reference, name=name)
    from .iges._read import read_measurement_iges_text

    data = stream.read()
    try:
        text = data if isinstance(data, str) else data.decode("latin-1")
    except UnicodeDecodeError as error:  # pragma: no cover - latin-1 decodes any byte
        raise InputError(f"{shown}: {error}") from None
    label = name if name is not None else _stream_label(stream)
    return read_measurement_iges_text(
        text, source=label, part_numbers=part_numbers, label_map=label_map, reference=reference
    )


def _stream_label(stream: BinaryIO | TextIO) -> str:
    label = getattr(stream, "name", None)
    return label if isinstance(label, str) and label else "<stream>"


def measurement_files(
    paths: str | os.PathLike[str] | Sequence[str | os.PathLike[str]],
) -> list[Path]:
    """The files a measurement argument names: the .csv file, or every IGES file (directories and
    patterns expanded). Commands check their outputs against these before any work.

    Raises
    ------
    InputError
        No file, a format that is not CSV or IGES, a .csv file given with others, a file or
        pattern that does not exist.
    """
    items = _items(paths)
    if _kind(items) in ("csv", "c3d"):
        return [Path(items[0])]
    from .iges import expand_paths

    return expand_paths(items)


def measurement_format(
    paths: str | os.PathLike[str] | Sequence[str | os.PathLike[str]],
) -> str:
    """``"csv"``, ``"c3d"`` or ``"iges"``: the format of a measurement argument, by its suffix.

    Raises
    ------
    InputError
        No file, a format that is none of them, a .csv or .c3d file given with others.
    """
    return _kind(_items(paths))


def _items(paths) -> list[str | os.PathLike[str]]:
    items = [paths] if isinstance(paths, str | os.PathLike) else list(paths)
    if not items:
        raise InputError("no measurement file given")
    return items


def _kind(items: list[str | os.PathLike[str]]) -> str:
    """``"csv"``, ``"c3d"`` or ``"iges"``, or a clear error naming the argument that is none."""
    for suffix, kind in ((".csv", "csv"), (C3D_SUFFIX, "c3d")):
        alone = [item for item in items if Path(item).suffix.lower() == suffix]
        if alone and len(items) == 1:
            return kind
        if alone:
            others = ", ".join(str(item) for item in items if item is not alone[0])
            raise InputError(
                f"{alone[0]}: a {suffix} measurement holds every load case in one file and is given alone, "
                f"but {len(items) - 1} more measurement argument(s) follow ({others[:200]}); an option "
                "switch such as --quiet takes no value"
            )
    odd = next((item for item in items if not _is_iges(item)), None)
    if odd is not None:
        path = Path(odd)
        suffix = path.suffix.lower() or "(no suffix)"
        missing = "" if path.exists() else " (no such file)"
        raise InputError(
            f"{odd}: unknown measurement format {suffix!r}{missing}; expected one .csv or .c3d file, or "
            ".igs/.iges files (several files, a directory or a pattern)"
        )
    return "iges"


def _is_iges(item: str | os.PathLike[str]) -> bool:
    path = Path(item)
    return path.suffix.lower() in IGES_SUFFIXES or path.is_dir() or any(c in str(item) for c in "*?[")


_IGES_NAMES = ("read_measurement_iges", "write_measurement_iges", "write_result_iges", "read_label_map_csv")


#: The files of a fit (``hardpoints fit``), loaded on first use like IGES.
_FIT_NAMES = {
    "read_loads": "loads",
    "loads_csv_text": "loads",
    "fit_json": "fit",
    "read_fit": "fit",
    "model_toml": "fit",
    "print_fit_table": "fit",
}


def __getattr__(name: str):
    # The IGES module loads on first use (PEP 562), so importing hardpoints stays fast.
    if name in _IGES_NAMES:
        from . import iges

        return getattr(iges, name)
    if name in ("read_measurement_c3d", "write_measurement_c3d"):  # C3D (ezc3d), loaded on first use
        from . import c3d

        return getattr(c3d, name)
    if name == "export_text":  # the exporters (hardpoints export), loaded on first use like IGES
        from .export import export_text

        return export_text
    if name in ("read_model", "parse_model", "builtin_models"):  # the simulator's model files
        from . import model

        return getattr(model, name)
    if name in _FIT_NAMES:
        import importlib

        return getattr(importlib.import_module(f".{_FIT_NAMES[name]}", __name__), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def write_joint_table_csv(result, path: str | os.PathLike[str]) -> None:
    """Write the joint table of a result as CSV (one row per joint, mm), completely or not at all."""
    from .table import joint_table_csv

    output = check_outputs({"the joint table": path})["the joint table"]
    write_outputs([(output, joint_table_csv(result))])
