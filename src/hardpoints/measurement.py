"""The measurement: 3D coordinates of the marks of every part in every load case.

A :class:`Measurement` is the one type that every reader produces and that the
simulator writes; the identification pipeline starts from it. Coordinates are in
millimetres, in the global frame of the CMM in each load case.
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field

import numpy as np

from .errors import MeasurementError

__all__ = ["Measurement", "MAX_COORDINATE_MM", "MAX_NOISE_MM"]

#: The largest coordinate accepted (mm): 1 km from the origin of the CMM frame. Anything beyond is
#: a unit or typing error (and would overflow the fits), refused where it is read.
MAX_COORDINATE_MM = 1e6

#: The largest mark noise accepted (mm, 1-sigma per coordinate): beyond it a number is a unit or
#: typing error.
MAX_NOISE_MM = 100.0


class OwnedPoints:
    """Points handed to :class:`Measurement` by a reader that keeps no other reference to them:
    taken as they are instead of copied (a file's points can be most of a process's memory).

    ``array``: float64, shape (L, P, M, 3), mm; the measurement makes it read-only.
    """

    __slots__ = ("array",)

    def __init__(self, array: np.ndarray) -> None:
        if array.dtype != np.float64:
            raise TypeError(f"OwnedPoints: float64 points expected, got {array.dtype}")
        self.array = array


@dataclass(frozen=True, eq=False)
class Measurement:
    """Marks of every part, measured in several load cases.

    Parameters
    ----------
    points : array_like, shape (L, P, M, 3), mm
        Coordinates of mark ``m`` of part ``p`` in load case ``l``, in the global frame of
        that load case. NaN where a mark was not measured; slots beyond the number of
        marks of a part are NaN too.
    load_cases : sequence of str, length L
        Load-case labels, in file order.
    parts : sequence of str, length P
        Part names.
    marks : sequence of sequence of str, length P
        Mark labels of each part (at most M per part).
    reference : str, optional
        Label of the reference load case; the first load case if omitted.
    source : str, optional
        Where the data came from (a file name), used in error messages.
    notes : sequence of str, optional
        What the reader noticed and did without failing (labels it ignored, a unit it assumed);
        :func:`hardpoints.identify` passes them on as warnings of the result.

    Notes
    -----
    The batch dimension comes first: ``points[l, p, m]`` is one mark. The local frame of
    every part coincides with the global frame in the reference load case, so the
    reference coordinates of a part's marks are also their local coordinates.
    """

    points: np.ndarray
    load_cases: tuple[str, ...]
    parts: tuple[str, ...]
    marks: tuple[tuple[str, ...], ...]
    reference: str = ""
    source: str | None = field(default=None)
    notes: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        if isinstance(self.points, OwnedPoints):
            points = self.points.array
        else:
            points = np.array(self.points, dtype=np.float64)
        load_cases = tuple(str(c) for c in self.load_cases)
        parts = tuple(str(p) for p in self.parts)
        marks = tuple(tuple(str(m) for m in part_marks) for part_marks in self.marks)
        where = f" in {self.source}" if self.source else ""
        if points.ndim != 4 or points.shape[-1] != 3:
            raise MeasurementError(
                f"points{where} must have shape (load cases, parts, marks, 3), got {points.shape}"
            )
        n_cases, n_parts, n_slots, _ = points.shape
        if len(load_cases) != n_cases or len(parts) != n_parts or len(marks) != n_parts:
            raise MeasurementError(
                f"labels{where} do not match points of shape {points.shape}: "
                f"{len(load_cases)} load cases, {len(parts)} parts, {len(marks)} mark lists"
            )
        _check_unique(load_cases, f"load case{where}")
        _check_unique(parts, f"part{where}")
        for part, part_marks in zip(parts, marks):
            _check_unique(part_marks, f"mark of part {part!r}{where}")
            if len(part_marks) > n_slots:
                raise MeasurementError(
                    f"part {part!r}{where} has {len(part_marks)} marks but points hold {n_slots}"
                )
            points[:, parts.index(part), len(part_marks) :] = np.nan
        if n_cases == 0:
            raise MeasurementError(f"the measurement{where} holds no load case")
        _check_range(points, load_cases, parts, marks, where)
        reference = str(self.reference) if self.reference != "" else load_cases[0]
        if reference not in load_cases:
            raise MeasurementError(
                f"reference load case {reference!r} does not exist{where}; "
                f"the load cases are {_listing(load_cases)}"
            )
        points.setflags(write=False)
        object.__setattr__(self, "points", points)
        object.__setattr__(self, "load_cases", load_cases)
        object.__setattr__(self, "parts", parts)
        object.__setattr__(self, "marks", marks)
        object.__setattr__(self, "reference", reference)
        object.__setattr__(self, "notes", tuple(str(n) for n in self.notes))

    # ------------------------------------------------------------------ construction
    @classmethod
    def from_records(
        cls,
        records: Iterable[tuple[str, str, str, float, float, float]],
        *,
        reference: str | None = None,
        source: str | None = None,
    ) -> Measurement:
        """Build a measurement from rows ``(load_case, part, mark, x, y, z)``.

        Load cases, parts and marks keep the order in which they first appear. A
        (load case, part, mark) that appears twice is an error; one that never appears is
        missing (NaN).
        """
        cases: dict[str, int] = {}
        parts: dict[str, int] = {}
        marks: dict[str, dict[str, int]] = {}
        rows: dict[tuple[int, int, int], tuple[float, float, float]] = {}
        where = f" in {source}" if source else ""
        for case, part, mark, x, y, z in records:
            case, part, mark = str(case), str(part), str(mark)
            l = cases.setdefault(case, len(cases))
            p = parts.setdefault(part, len(parts))
            part_marks = marks.setdefault(part, {})
            m = part_marks.setdefault(mark, len(part_marks))
            if (l, p, m) in rows:
                raise MeasurementError(
                    f"mark {mark!r} of part {part!r} appears twice in load case {case!r}{where}: "
                    "keep one row per (load_case, part, mark)"
                )
            rows[l, p, m] = (x, y, z)
        n_slots = max((len(v) for v in marks.values()), default=0)
        points = np.full((len(cases), len(parts), n_slots, 3), np.nan)
        if rows:
            index = np.array(list(rows.keys()))
            points[index[:, 0], index[:, 1], index[:, 2]] = np.array(list(rows.values()), dtype=float)
        return cls(
            points=points,
            load_cases=tuple(cases),
            parts=tuple(parts),
            marks=tuple(tuple(marks[p]) for p in parts),
            reference=reference or "",
            source=source,
        )

    def records(self) -> Iterator[tuple[str, str, str, float, float, float]]:
        """Rows ``(load_case, part, mark, x, y, z)`` of every measured mark (NaN rows skipped)."""
        for l, case in enumerate(self.load_cases):
            for p, part in enumerate(self.parts):
                for m, mark in enumerate(self.marks[p]):
                    x, y, z = self.points[l, p, m]
                    if np.isfinite(x) and np.isfinite(y) and np.isfinite(z):
                        yield case, part, mark, float(x), float(y), float(z)

    # ------------------------------------------------------------------ views
    @property
    def reference_index(self) -> int:
        """Index of the reference load case in :attr:`load_cases`."""
        return self.load_cases.index(self.reference)

    def part_index(self, part: str) -> int:
        """Index of ``part`` in :attr:`parts`; a clear error if it was not measured."""
        try:
            return self.parts.index(part)
        except ValueError:
            where = f" {self.source}" if self.source else " the measurement"
            raise MeasurementError(
                f"part {part!r} is not in{where}; the measured parts are {_listing(self.parts)}"
            ) from None

    def with_reference(self, reference: str) -> Measurement:
        """The same measurement with another reference load case."""
        return Measurement(
            self.points, self.load_cases, self.parts, self.marks, reference, self.source, self.notes
        )

    def __repr__(self) -> str:
        return (
            f"Measurement({len(self.load_cases)} load cases, {len(self.parts)} parts, "
            f"reference={self.reference!r}, source={self.source!r})"
        )


def _check_range(
    points: np.ndarray,
    load_cases: tuple[str, ...],
    parts: tuple[str, ...],
    marks: tuple[tuple[str, ...], ...],
    where: str,
) -> None:
    """Refuse an infinite coordinate or one beyond :data:`MAX_COORDINATE_MM`, naming the mark."""
    if not points.size or (
        np.fmax.reduce(points, axis=None) <= MAX_COORDINATE_MM
        and np.fmin.reduce(points, axis=None) >= -MAX_COORDINATE_MM
    ):
        return  # NaN ignored; no temporary the size of points
    with np.errstate(invalid="ignore"):
        bad = np.isinf(points) | (np.abs(points) > MAX_COORDINATE_MM)
    if bad.any():
        l, p, m, axis = (int(k) for k in np.argwhere(bad)[0])
        value = float(points[l, p, m, axis])
        raise MeasurementError(
            f"mark {marks[p][m]!r} of part {parts[p]!r} in load case {load_cases[l]!r}{where}: coordinate "
            f"{'xyz'[axis]} = {value!r} mm is beyond {MAX_COORDINATE_MM:.0e} mm (1 km) from the origin; "
            "coordinates are read in mm: check the unit and the value"
        )


def _check_unique(labels: tuple[str, ...], what: str) -> None:
    if len(set(labels)) == len(labels):
        return  # (the common case, in C: a long sweep's load cases)
    seen: set[str] = set()
    for label in labels:
        if label in seen:
            raise MeasurementError(f"{what} {label!r} is given twice; labels must be unique")
        seen.add(label)


def _listing(labels: Iterable[str]) -> str:
    labels = list(labels)
    shown = ", ".join(repr(x) for x in labels[:12])
    return shown + (f", ... ({len(labels)} in all)" if len(labels) > 12 else "")
