"""The measurement as C3D, the file of optical motion tracking (Vicon, Qualisys, OptiTrack...).

Read and written with `ezc3d <https://github.com/pyomeca/ezc3d>`_, the optional dependency
``pip install "hardpoints[c3d]"``, imported only when a C3D file is read or written.

What is read (``docs/c3d.md`` says the same for users)
------------------------------------------------------
- **Frames are load cases.** The label of a load case is its frame number as the tracking
  software shows it: 1-based, starting at the file's first frame. The C3D header stores the
  first frame 1-based; ezc3d gives it 0-based (``header["points"]["first_frame"]``, the header's
  word 4 less one), so frame ``k`` of the data (0-based) is labelled
  ``first_frame + 1 + k``. A header that says 0 (non-standard) is read by ezc3d as 0 too:
  its frames are labelled from 1.
- **Units.** ``POINT:UNITS`` (compared stripped and ignoring case) ``mm``, ``cm``, ``m`` or
  ``in`` is converted to mm; another unit is an error; no ``UNITS`` (or an empty one) is taken
  as mm, the C3D default, with a note.
- **Gaps.** A marker whose residual is negative (the C3D mark of an invalid sample, -1) or
  that has a NaN coordinate is a missing mark (NaN) in that frame.
- **Markers to parts.** Without marker sets, a label ``part.mark`` (split at the last dot, as
  in IGES) names its part and mark. With marker sets (``{"pelvis": ["RASIS", ...]}``, the
  ``[marker_sets]`` table of the mechanism file), a label belongs to the set that lists it; a
  label with a subject prefix, ``Subject:RASIS`` (Vicon), matches the entry ``RASIS`` when the
  full label is listed nowhere. The mark is named by the set's entry. Labels that match no
  part are an error, or with ``unknown_labels="ignore"`` left out with a note naming them.
"""

from __future__ import annotations

import contextlib
import math
import os
import shutil
import tempfile
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import BinaryIO, Literal

import numpy as np

from .._checks import check_count, check_real
from ..errors import InputError, MeasurementError
from ..measurement import Measurement
from ..mechanism import check_marker_sets
from ._outputs import OutputPath, check_outputs, write_outputs

__all__ = ["read_measurement_c3d", "write_measurement_c3d", "measurement_c3d_content", "UNITS_MM"]

#: Millimetres per unit of ``POINT:UNITS`` (the unit compared stripped, in lower case).
UNITS_MM = {"mm": 1.0, "cm": 10.0, "m": 1000.0, "in": 25.4}

#: Labels named in a message, at most.
_SHOWN = 12
#: ``unknown_labels`` values.
_UNKNOWN_LABELS = ("error", "ignore")


def read_measurement_c3d(
    path: str | os.PathLike[str],
    *,
    marker_sets: Mapping[str, Sequence[str]] | None = None,
    unknown_labels: str = "error",
    frames: tuple[int | None, int | None] | None = None,
    every: int = 1,
    reference: str | int | None = None,
) -> Measurement:
    """Read a C3D file: every selected frame a load case, every marker a mark of its part.

    Parameters
    ----------
    path : path-like
        The ``.c3d`` file.
    marker_sets : dict of str to sequence of str, optional
        Part -> the labels of its markers (``Mechanism.marker_sets``). A label ``Subject:RASIS``
        matches the entry ``RASIS`` when the full label is in no set. Default: labels
        ``part.mark`` (split at the last dot).
    unknown_labels : {"error", "ignore"}
        What to do with labels that match no part (with sets: in no set; without: no dot):
        an error listing them, or leave them out with a note in ``Measurement.notes``.
    frames : (int or None, int or None), optional
        The first and last frame to read, inclusive, in the file's frame numbers; None: the
        file's first or last frame.
    every : int
        Keep every ``every``-th of the selected frames, starting with the first.
    reference : str or int, optional
        The frame number of the reference load case, among the frames kept; default: the
        first frame kept.

    Returns
    -------
    Measurement
        ``points`` of shape (L, P, M, 3), mm: L frames kept, labelled by their frame number
        (``"1"``, ``"2"``...); parts in the order of the sets (else of first appearance in the
        file), marks in the order of the set's entries (else of the file); NaN where a marker
        is missing (residual < 0 or NaN). ``notes``: the unit assumed, the labels ignored, the
        set entries not in the file.

    Raises
    ------
    InputError
        The file is missing, not a C3D file, truncated, holds no 3D point, has a unit it does
        not know; ezc3d is not installed; a frame selection outside the file or selecting
        nothing; a reference that is not a frame kept.
    MeasurementError
        Labels that match no part (``unknown_labels="error"``), two file labels matching one
        set entry, a part none of whose markers is in the file.
    MechanismError
        Marker sets that are not part -> labels, or a label in two sets.
    """
    path = Path(path)
    if unknown_labels not in _UNKNOWN_LABELS:
        raise MeasurementError(
            f"unknown_labels = {unknown_labels!r}: expected 'error' or 'ignore' (what to do with C3D "
            "labels that match no part)"
        )
    sets = check_marker_sets(marker_sets, where=str(path)) if marker_sets else None
    every = check_count(every, "every", minimum=1, error=InputError)
    c3d = _open(path)
    points = np.asarray(c3d["data"]["points"], dtype=np.float64)  # (4, N, F)
    n_points, n_frames = points.shape[1], points.shape[2]
    if n_points == 0 or n_frames == 0:
        raise InputError(
            f"{path}: the C3D file holds no 3D point ({n_points} markers, {n_frames} frames); "
            "export the trial with its marker trajectories"
        )
    _check_size(path, c3d, n_frames)
    labels = _labels(path, c3d, n_points)
    notes: list[str] = []
    scale = _scale(path, c3d, notes)

    first = int(c3d["header"]["points"]["first_frame"]) + 1
    kept = _frame_indices(path, first, n_frames, frames, every)
    frame_labels = tuple(str(first + k) for k in kept)
    ref = _reference(path, reference, frame_labels, frames, every)

    if sets is None:
        parts, marks, columns, unknown = _by_dots(path, labels)
    else:
        parts, marks, columns, unknown = _by_sets(path, labels, sets, notes)
    if unknown:
        _unknown(path, unknown, unknown_labels, sets is not None, notes)
    if not columns:
        raise MeasurementError(f"{path}: no marker label names a part; {_how_to_name()}")

    # (4, N, F) -> the kept frames of the used markers, (L, K, 3), then scattered into (L, P, M, 3)
    index = np.array([c for c, _, _ in columns], dtype=np.intp)
    part_of = np.array([p for _, p, _ in columns], dtype=np.intp)
    mark_of = np.array([m for _, _, m in columns], dtype=np.intp)
    xyz = points[:3][:, index][:, :, kept].transpose(2, 1, 0)
    residuals = np.asarray(c3d["data"]["meta_points"]["residuals"], dtype=np.float64)
    if residuals.shape == (1, n_points, n_frames):
        gone = residuals[0][index][:, kept].T < 0  # (L, K)
    else:  # no residuals in the file: NaN coordinates alone mark the gaps
        gone = np.zeros(xyz.shape[:2], dtype=bool)
    gone |= np.isnan(xyz).any(axis=-1)
    xyz = np.where(gone[..., None], np.nan, xyz * scale)
    n_slots = max(len(m) for m in marks)
    out = np.full((len(kept), len(parts), n_slots, 3), np.nan)
    out[:, part_of, mark_of] = xyz
    return Measurement(
        points=out,
        load_cases=frame_labels,
        parts=tuple(parts),
        marks=tuple(tuple(m) for m in marks),
        reference=ref,
        source=str(path),
        notes=tuple(notes),
    )


def write_measurement_c3d(
    measurement: Measurement,
    path: str | os.PathLike[str],
    *,
    units: str = "mm",
    frame_rate: float = 100.0,
) -> None:
    """Write ``measurement`` as a C3D file (float32), completely or not at all.

    Parameters
    ----------
    measurement : Measurement
        ``points`` of shape (L, P, M, 3), mm.
    path : path-like
        The ``.c3d`` file to write (through a temporary file beside it, then renamed).
    units : {"mm", "cm", "m", "in"}
        ``POINT:UNITS``: the coordinates are written in this unit.
    frame_rate : float, Hz
        ``POINT:RATE``.

    Notes
    -----
    Frame ``k`` (1-based) is the ``k``-th load case with the reference load case first, so the
    file reads back with the same reference; the load-case labels themselves are not kept
    (frames are numbered). Markers are labelled ``part.mark``; a mark not measured has
    residual -1 and coordinates 0. Coordinates are stored as float32 (7 significant digits).

    Raises
    ------
    MeasurementError
        A label that would not read back as itself (a mark with a dot, surrounding spaces, an
        empty or unprintable label), an unknown unit, a frame rate that is not positive.
    OutputError
        The path cannot be written (see :func:`hardpoints.io.check_outputs`).
    """
    output = check_outputs({"the C3D file": path})["the C3D file"]
    write_outputs(
        [(output, measurement_c3d_content(measurement, output, units=units, frame_rate=frame_rate))]
    )


def measurement_c3d_content(
    measurement: Measurement,
    output: OutputPath,
    *,
    units: str = "mm",
    frame_rate: float = 100.0,
) -> Callable[[BinaryIO], None]:
    """The C3D file of ``measurement`` as a content for :func:`~hardpoints.io.write_outputs`.

    For a run that writes a C3D file among other outputs, all or nothing (one ``write_outputs``
    call); :func:`write_measurement_c3d` says what is written and what is refused.

    Parameters
    ----------
    measurement : Measurement
        ``points`` of shape (L, P, M, 3), mm.
    output : OutputPath
        The checked output (:func:`~hardpoints.io.check_outputs`) that will receive the file:
        ezc3d writes to a path, a temporary file in the output's folder, whose bytes are copied
        into the handle ``write_outputs`` gives.
    units, frame_rate
        As for :func:`write_measurement_c3d`.

    Returns
    -------
    callable
        ``write(handle)``: writes the C3D bytes to a binary file handle.
    """
    key = units.strip().lower() if isinstance(units, str) else units
    if key not in UNITS_MM:
        raise MeasurementError(f"units = {units!r}: expected one of {', '.join(UNITS_MM)}")
    frame_rate = check_real(frame_rate, "frame_rate", positive=True, unit="Hz", error=MeasurementError)
    labels = _marker_labels(measurement)
    c3d = _c3d_document(_ezc3d(output.path, "writing"), measurement, labels, key, frame_rate)
    folder = output.target.parent if output.target is not None else Path(tempfile.gettempdir())

    def write(handle: BinaryIO) -> None:
        fd, temporary = tempfile.mkstemp(prefix=f".{output.path.name}.", suffix=".c3d", dir=folder)
        os.close(fd)
        try:
            c3d.write(temporary)
            with open(temporary, "rb") as written:
                shutil.copyfileobj(written, handle)
        finally:
            with contextlib.suppress(OSError):
                os.unlink(temporary)

    return write


# ---------------------------------------------------------------------------------- reading
def _ezc3d(path: Path, doing: str = "reading"):
    try:
        import ezc3d
    except ImportError:
        raise InputError(f'{doing} {path} needs ezc3d: pip install "hardpoints[c3d]"') from None
    return ezc3d


def _open(path: Path):
    """The file read by ezc3d, or one line saying why it cannot be."""
    if not path.exists():
        raise InputError(f"{path}: measurement file not found")
    if path.is_dir():
        raise InputError(f"{path}: is a directory, not a C3D file")
    try:
        with open(path, "rb") as handle:
            start = handle.read(2)
    except OSError as error:
        raise InputError(f"{path}: cannot read the measurement file ({error.strerror or error})") from None
    if not start:
        raise InputError(f"{path}: the file is empty; expected a C3D file")
    ezc3d = _ezc3d(path)
    try:
        return ezc3d.c3d(os.fspath(path))
    except Exception as error:  # noqa: BLE001 - ezc3d raises OSError, RuntimeError, ValueError... on bad bytes
        reason = " ".join(str(error).removesuffix(": iostream error").split()) or type(error).__name__
        raise InputError(
            f"{path}: not a readable C3D file (ezc3d: {reason[:200]}); is it a C3D file, complete "
            "(not truncated)?"
        ) from None


def _check_size(path: Path, c3d, n_frames: int) -> None:
    """Refuse a truncated file: the frames its header announces must all be in the file.

    ezc3d reads a truncated file without a word: it returns the frames it found and sets its
    header and ``POINT:FRAMES`` to match, or it returns frames of whatever bytes it meets. So the
    frame count is taken from the file's own header (:func:`_header_frames`) and checked against
    the frames read, and the file's size against the end of the data: the data section starts
    at block ``dataStart`` (512-byte blocks, 1-based), and each frame holds 4 values per marker
    and one per analog sample, 2 bytes each (integer format, ``scaleFactor`` > 0) or 4 (float).
    """
    header = c3d.c3d_swig.header()
    announced = max(_header_frames(path), n_frames)
    width = 4 if header.scaleFactor() < 0 else 2
    per_frame = (4 * header.nb3dPoints() + header.nbAnalogsMeasurement()) * width
    end = (header.dataStart() - 1) * 512 + announced * per_frame
    size = path.stat().st_size
    if header.dataStart() < 2 or end > size or n_frames < announced:
        raise InputError(
            f"{path}: the C3D file is truncated: its {announced} frames of {header.nb3dPoints()} markers end "
            f"at byte {end}, the file has {size} bytes; export or copy it again"
        )


def _header_frames(path: Path) -> int:
    """The number of frames the C3D header announces: last - first + 1 (words 4 and 5).

    The header's words are little-endian (Intel, DEC) or big-endian (MIPS: processor type 86,
    byte 4 of the parameter section, whose 512-byte block is byte 1 of the file). The header
    cannot count beyond 65535 frames: a longer file announces at least that many. A file that
    starts with zeros (some Vicon files; ezc3d skips them) is not checked here: 0.
    """
    with open(path, "rb") as handle:
        head = handle.read(512)
        if len(head) < 10 or head[0] == 0:
            return 0
        handle.seek(max(head[0] - 1, 0) * 512 + 3)
        processor = handle.read(1)
    order: Literal["big", "little"] = "big" if processor == b"V" else "little"  # 86 = ord("V"): MIPS
    first = int.from_bytes(head[6:8], order)
    last = int.from_bytes(head[8:10], order)
    return max(last - first + 1, 0)


def _labels(path: Path, c3d, n_points: int) -> list[str]:
    """``POINT:LABELS``, then ``LABELS2``, ``LABELS3``... (more than 255 markers), one per marker."""
    group = c3d["parameters"]["POINT"]
    labels: list[str] = []
    key, k = "LABELS", 1
    while key in group:
        labels += [str(v).strip() for v in group[key]["value"]]
        k += 1
        key = f"LABELS{k}"
    if len(labels) < n_points:
        raise InputError(
            f"{path}: the C3D file has {n_points} markers but {len(labels)} labels (POINT:LABELS); "
            "label every marker in the tracking software"
        )
    return labels[:n_points]


def _scale(path: Path, c3d, notes: list[str]) -> float:
    """Millimetres per unit of the file's coordinates, from ``POINT:UNITS``."""
    raw = c3d["parameters"]["POINT"].get("UNITS", {}).get("value", [])
    unit = " ".join(str(v) for v in raw).strip()
    if not unit:
        notes.append(f"{path}: the C3D file gives no POINT:UNITS; its coordinates are taken as mm")
        return 1.0
    factor = UNITS_MM.get(unit.lower())
    if factor is None:
        raise InputError(
            f"{path}: unknown unit POINT:UNITS = {unit!r}; hardpoints reads {', '.join(UNITS_MM)}"
        )
    return factor


def _frame_number(value: object, what: str) -> int:
    if isinstance(value, str) and value.strip().isdigit() and value.strip().isascii():
        return int(value)
    try:
        return check_count(value, what, error=InputError)
    except TypeError:
        raise InputError(f"{what} = {value!r}: expected a frame number (an integer)") from None


def _frame_indices(
    path: Path, first: int, n_frames: int, frames: tuple[int | None, int | None] | None, every: int
) -> np.ndarray:
    """Indices (0-based) into the file's frames of the frames kept."""
    last = first + n_frames - 1
    span = f"the file's frames are {first} to {last}"
    start, stop = first, last
    if frames is not None:
        if not isinstance(frames, tuple | list) or len(frames) != 2:
            raise InputError(f"frames = {frames!r}: expected (first, last), either may be None")
        a, b = frames
        start = first if a is None else _frame_number(a, "the first frame")
        stop = last if b is None else _frame_number(b, "the last frame")
        if start > stop:
            raise InputError(
                f"{path}: frames {start} to {stop} select nothing (the first is after the last); {span}"
            )
        if start < first or stop > last:
            raise InputError(f"{path}: frames {start} to {stop} are outside the file: {span}")
    return np.arange(start - first, stop - first + 1, every)


def _reference(
    path: Path, reference: object, frame_labels: tuple[str, ...], frames: object, every: int
) -> str:
    if reference is None or reference == "":
        return frame_labels[0]
    number = _frame_number(reference, "the reference frame")
    if str(number) in frame_labels:
        return str(number)
    kept = f"{frame_labels[0]} to {frame_labels[-1]}" + (f", every {every}" if every > 1 else "")
    raise InputError(
        f"{path}: the reference frame {reference} is not among the frames read ({kept}); give one of them"
    )


Columns = list[tuple[int, int, int]]  # (marker index in the file, part index, mark index)


def _by_dots(path: Path, labels: list[str]) -> tuple[list[str], list[list[str]], Columns, list[str]]:
    parts: dict[str, int] = {}
    marks: list[dict[str, int]] = []
    columns: Columns = []
    unknown: list[str] = []
    for k, label in enumerate(labels):
        part, dot, mark = label.rpartition(".")
        if not dot or not part or not mark:
            unknown.append(label)
            continue
        p = parts.setdefault(part, len(parts))
        if p == len(marks):
            marks.append({})
        if mark in marks[p]:
            raise MeasurementError(f"{path}: marker label {label!r} is given twice; labels must be unique")
        marks[p][mark] = len(marks[p])
        columns.append((k, p, marks[p][mark]))
    return list(parts), [list(m) for m in marks], columns, unknown


def _by_sets(
    path: Path, labels: list[str], sets: dict[str, tuple[str, ...]], notes: list[str]
) -> tuple[list[str], list[list[str]], Columns, list[str]]:
    entry_of = {entry: (part, m) for part, entries in sets.items() for m, entry in enumerate(entries)}
    exact = {label for label in labels if label in entry_of}
    found: dict[str, tuple[int, str]] = {}  # set entry -> (marker index, file label)
    unknown: list[str] = []
    for k, label in enumerate(labels):
        entry = label if label in exact else label.rpartition(":")[2] if ":" in label else None
        if entry is None or entry not in entry_of or (entry != label and entry in exact):
            unknown.append(label)
            continue
        if entry in found:
            raise MeasurementError(
                f"{path}: marker labels {found[entry][1]!r} and {label!r} both match the entry {entry!r} of "
                f"the marker set {entry_of[entry][0]!r}; one marker per entry (rename one in the tracking "
                "software, or list the full labels in [marker_sets])"
            )
        found[entry] = (k, label)
    parts: list[str] = []
    marks: list[list[str]] = []
    columns: Columns = []
    for part, entries in sets.items():
        present = [entry for entry in entries if entry in found]
        absent = [entry for entry in entries if entry not in found]
        if not present:
            raise MeasurementError(
                f"{path}: no marker of the set {part!r} is in the file (it lists {_listing(entries)}); "
                "check the labels against the file's (and the subject prefix)"
            )
        if absent:
            notes.append(
                f"{path}: marker set {part!r}: {_listing(absent)} not in the file; the part is read "
                f"from its other {len(present)} marker(s)"
            )
        columns += [(found[entry][0], len(parts), m) for m, entry in enumerate(present)]
        parts.append(part)
        marks.append(present)
    return parts, marks, columns, unknown


def _unknown(path: Path, unknown: list[str], mode: str, with_sets: bool, notes: list[str]) -> None:
    what = "in no marker set" if with_sets else "not of the form part.mark"
    if mode == "ignore":
        notes.append(f"{path}: ignored {len(unknown)} marker label(s) {what}: {_listing(unknown)}")
        return
    raise MeasurementError(
        f"{path}: {len(unknown)} marker label(s) match no part ({what}): {_listing(unknown)}; "
        f"{_how_to_name()}, or leave them out with --unknown-labels ignore (unknown_labels='ignore')"
    )


def _how_to_name() -> str:
    return (
        'name the parts of the markers in the mechanism file, [marker_sets] part = ["label", ...], '
        "or label the markers part.mark"
    )


def _listing(labels: Sequence[str]) -> str:
    shown = ", ".join(repr(x) for x in labels[:_SHOWN])
    return shown + (f", ... ({len(labels)} in all)" if len(labels) > _SHOWN else "")


# ---------------------------------------------------------------------------------- writing
def _marker_labels(measurement: Measurement) -> list[str]:
    labels = []
    for part, marks in zip(measurement.parts, measurement.marks):
        for mark in marks:
            label = f"{part}.{mark}"
            if "." in mark or not label.isprintable() or label != label.strip() or not part.strip():
                raise MeasurementError(
                    f"mark {mark!r} of part {part!r} cannot be written to C3D as {label!r}: it would not "
                    "read back the same (a label part.mark is split at its last dot, and stripped); rename it"
                )
            labels.append(label)
    return labels


def _c3d_document(ezc3d, measurement: Measurement, labels: list[str], units: str, frame_rate: float):
    """The ezc3d document of ``measurement``: reference load case first, float32 coordinates."""
    ref = measurement.reference_index
    order = [ref] + [k for k in range(len(measurement.load_cases)) if k != ref]
    present = [(p, m) for p, marks in enumerate(measurement.marks) for m in range(len(marks))]
    xyz = measurement.points[order][:, [p for p, _ in present], [m for _, m in present]]  # (L, K, 3)
    gone = np.isnan(xyz).any(axis=-1)
    values = np.where(gone[..., None], 0.0, xyz / UNITS_MM[units])
    data = np.ones((4, len(labels), len(order)))
    data[:3] = values.transpose(2, 1, 0)
    residuals = np.where(gone.T, -1.0, 0.0)[None]  # (1, K, L)
    c3d = ezc3d.c3d()
    c3d["parameters"]["POINT"]["RATE"]["value"] = [frame_rate]
    c3d["parameters"]["POINT"]["LABELS"]["value"] = labels
    c3d["parameters"]["POINT"]["UNITS"]["value"] = [units]
    c3d["data"]["points"] = data
    c3d["data"]["meta_points"]["residuals"] = residuals
    if not math.isfinite(float(np.abs(values).max(initial=0.0))):
        raise MeasurementError("the measurement holds an infinite coordinate; it cannot be written to C3D")
    return c3d
