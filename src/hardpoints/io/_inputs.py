"""The inputs of an identification, read by one function: ``hardpoints identify`` and ``hardpoints
batch`` (and :func:`hardpoints.batch.run_batch`'s workers) call :func:`read_inputs`."""

from __future__ import annotations

import os
from collections.abc import Sequence
from typing import TYPE_CHECKING, BinaryIO, TextIO, cast

if TYPE_CHECKING:
    from ..measurement import Measurement
    from ..mechanism import Mechanism
    from ..options import ReadOptions

__all__ = ["STDIN_NAME", "read_inputs"]

#: How messages and :attr:`Measurement.source` name a measurement read from standard input.
STDIN_NAME = "<stdin>"


def read_inputs(
    measurement: str | os.PathLike[str] | Sequence[str | os.PathLike[str]] | BinaryIO | TextIO,
    mechanism: str | os.PathLike[str] | Mechanism,
    options: ReadOptions | None = None,
    *,
    reference: str | None = None,
    name: str | None = None,
) -> tuple[Measurement, Mechanism]:
    """Read a measurement and the mechanism it is identified with, as ``hardpoints identify`` does.

    The mechanism is read first (unless given already read: a batch reads a shared one once); it
    tells the reader how to name the marks: an IGES file's short labels ``S3M1`` by its
    ``[parts]`` numbers, a C3D file's marker labels by its ``[marker_sets]`` (else labels
    ``part.mark``). Then the measurement, by its format (:func:`read_measurement`): one ``.csv``
    file, one ``.c3d`` file, IGES files, or a stream in ``options.format``.

    Parameters
    ----------
    measurement : path, sequence of paths, directory, glob pattern, or readable stream
        As for :func:`hardpoints.io.read_measurement`.
    mechanism : path or Mechanism
        The mechanism file (TOML), or a mechanism already read.
    options : ReadOptions, optional
        The label map (IGES), the format of a stream, the C3D frames, thinning and unknown labels.
    reference : str, optional
        Reference load case label (C3D: a frame number); default: the first load case.
    name : str, optional
        How messages and :attr:`Measurement.source` name a stream (:data:`STDIN_NAME` for
        standard input).

    Returns
    -------
    (Measurement, Mechanism)
        The marks, mm, ``points`` of shape (L, P, M, 3), and the mechanism.

    Raises
    ------
    OptionError
        A C3D option (``frames``, ``every``, ``unknown_labels``) for a measurement that is not C3D.
    InputError, MeasurementError, MechanismError
        What the readers refuse, naming the file (or the stream) and the line.
    """
    from ..mechanism import Mechanism
    from ..options import ReadOptions
    from . import measurement_format, read_measurement, read_mechanism

    options = ReadOptions() if options is None else options
    stream = hasattr(measurement, "read")
    kind = (
        options.format
        if stream
        else measurement_format(
            cast("str | os.PathLike[str] | Sequence[str | os.PathLike[str]]", measurement)
        )
    )
    if kind != "c3d":
        _refuse_c3d_options(options, kind, measurement, name if stream else None)
    mech = mechanism if isinstance(mechanism, Mechanism) else read_mechanism(mechanism)
    labels = None
    if options.label_map is not None:
        from .iges import read_label_map_csv

        labels = read_label_map_csv(options.label_map)
    marks = read_measurement(
        measurement,
        reference=reference,
        part_numbers=mech.part_numbers,
        label_map=labels,
        marker_sets=(mech.marker_sets or None) if kind == "c3d" else None,  # markers go to parts by the sets
        unknown_labels=options.unknown_labels,
        frames=options.frames,
        every=options.every,
        format=options.format if stream else None,
        name=name if stream else None,
    )
    return marks, mech


def _refuse_c3d_options(
    options: ReadOptions, kind: str | None, measurement: object, name: str | None
) -> None:
    """An :class:`OptionError` naming the first C3D option given for a measurement of another kind."""
    from ..errors import OptionError
    from . import _items

    given = next(iter(options.c3d), None)
    if given is None or kind is None:  # a stream without a format: the reader says so
        return
    if hasattr(measurement, "read"):
        shown = "standard input" if name == STDIN_NAME else (name or "the stream")
        what = f"{shown} is read as {kind.upper()}"
    else:
        what = f"{_items(measurement)[0]} is not a C3D file"
    raise OptionError(f"{given} applies to C3D input (.c3d); {what}", option=given)
