"""Find badly measured marks before the joints are identified.

With 4 marks per part, a mark that does not move rigidly with its part (the probe seated in
the wrong hole, a typo in a point name) shows in the pose fit. Every load case, the reference
one included, is compared with the part's median shape (the coordinate-wise median of its
marks over the load cases, each case brought into the reference frame first), so that one
noisy reference measurement does not make every load case look wrong. Each mark is left out
in turn; if the pose of the remaining marks fits them within the noise while the full fit
does not, the left-out mark is the bad one, and how far it lies from where the others put it
is its offset. The decision is a chi-square test against the residual variance estimated
robustly from all parts and load cases (the median fit), not a fixed threshold in mm.

Optical tracking adds two faults of its own over a sweep of frames: a marker that jumps, and two
markers whose labels swap for a while. Both show frame by frame as above; :attr:`Screening.runs`
gathers them into runs of consecutive load cases per mark.

A swap is decided by rigidity, never by a vote. In a fit that fails, every exchange of two marks
of the part is tried (both labellings tested); an exchange is certain when it makes the part
rigid against its shape with all its marks, and no other exchange does. An exchange wins over a
single wrong mark (three marks left on a rod-like part can fit an exchange by chance, a single
wrong mark cannot make an exchange fit). Two wrong marks of two parts in one load case are a
swap when exchanging them makes both parts rigid, and no other pairing does.

Which labelling is the true one. Across two parts, rigidity alone decides: the wrong labelling
leaves a mark moving with the other part. Within one part both labellings are the same rigid
body, and only the labels tell them apart, so a convention decides: **the labels of the first
load case are right** (a tracker assigns them at the start of the sweep and a swap then persists;
in a CMM file the first load case is the default reference). The part's shape is therefore not
the majority's: it is first estimated robustly (the re-centred median of each mark over the load
cases, each brought into the reference frame), every load case is tested against it, and the
shape is then estimated again from the load cases that agree with the labelling of the first one
(each brought into it, wrong marks left out), and everything tested again. A swap over the last
57% of a sweep is so named over those frames, and one over the first 57% as a swap over the other
43% (the same rigid body; no data can tell which labels a tracker meant).

What is done. A certain swap is undone (the two marks exchanged back in that load case): the
exchanged marks fit their parts within the noise, so an undo is wrong only at the false-alarm
rate, while leaving both out would cost a four-mark part that load case. Where a swap is not
certain (a mark missing, the other part undecided) the marks are left out. A single wrong mark is
left out only in the load cases where it is wrong. In the reference load case, whose marks are the
parts' local coordinates, it is replaced by where the part's shape puts it (the other reference
marks place the shape), so that it is still used in every other load case; :attr:`Screening.points`
holds the marks the fits are to use. With ``keep_outliers`` everything is reported and nothing is
changed.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import lru_cache

import numpy as np

from ._stats import chdtri, median
from .geometry import norms
from .kinematics import PoseFit, fit_poses

__all__ = ["Outlier", "OutlierRun", "Screening", "screen_marks", "case_ranges", "FALSE_ALARM"]

#: Probability that a good fit fails the test (per part and load case).
FALSE_ALARM = 1e-6


@dataclass(frozen=True)
class Outlier:
    """A mark that does not move rigidly with its part.

    Attributes
    ----------
    part, mark, load_case : str
        Where it is. A mark wrong in the reference load case is left out there only: its local
        coordinates come from the part's shape over the other load cases.
    offset_mm : float
        Distance of the measured mark from where the part's other marks place it.
    """

    part: str
    mark: str
    load_case: str
    offset_mm: float

    def to_dict(self) -> dict[str, object]:
        return {
            "part": self.part,
            "mark": self.mark,
            "load_case": self.load_case,
            "offset_mm": self.offset_mm,
        }


@dataclass(frozen=True)
class OutlierRun:
    """A mark wrong over consecutive load cases (the frames of a sweep): a jump or a swap.

    Attributes
    ----------
    part, mark : str
        The mark.
    first, last : str
        Labels of the first and the last load case of the run (frame numbers for C3D).
    count : int
        Load cases in the run in which the mark was found wrong.
    max_offset_mm : float
        The largest distance of the mark from where the part's other marks put it (NaN for a swap
        within one part: the other marks cannot place it).
    swapped_with : (str, str) or None
        ``(part, mark)`` of the mark it swapped with, when the run is a swap.
    exchanged : int
        Load cases of the run in which the swap was certain and undone (the two marks exchanged
        back); 0 with ``keep_outliers``. The swapped marks are left out of the others.
    """

    part: str
    mark: str
    first: str
    last: str
    count: int
    max_offset_mm: float
    swapped_with: tuple[str, str] | None = None
    exchanged: int = 0

    def to_dict(self) -> dict[str, object]:
        return {
            "part": self.part,
            "mark": self.mark,
            "first_load_case": self.first,
            "last_load_case": self.last,
            "load_cases": self.count,
            "max_offset_mm": self.max_offset_mm,
            "swapped_with": None if self.swapped_with is None else list(self.swapped_with),
        }


@dataclass(eq=False)
class Screening:
    """Which marks to use, and why some are not.

    Attributes
    ----------
    used : ndarray of bool, shape (L, P, M)
        Marks to use in the pose fits (measured, and not outliers unless kept).
    outliers : list of Outlier
    inconsistent : list of (str, str)
        ``(part, load_case)`` whose marks disagree beyond repair (more than one bad mark, or
        too few marks to tell which): the part is dropped from that load case.
    noise_mm : float
        The mark noise the tests used: the given one, else the robust estimate.
    estimated_noise_mm : float
        The robust estimate from the fits (median), whether or not a noise was given.
    fits : int
        Number of pose fits (part and load case) the estimate rests on.
    reference_fit : PoseFit or None
        The poses of every part fitted to the reference marks with every valid mark: the
        identification's own fit when the screening leaves no mark out (no second fit then).
    valid : ndarray of bool, shape (L, P, M), or None
        The marks measured in their load case and in the reference one.
    runs : list of OutlierRun
        The outliers and swaps gathered into runs of consecutive load cases per mark (a run may
        hold one load case).
    points : ndarray, shape (L, P, M, 3), mm, or None
        The marks the fits are to use: the measured ones, with every certain swap undone and a
        mark wrong in the reference load case placed where the part's shape puts it (the
        reference marks are the parts' local coordinates): a copy when anything was repaired
        (:attr:`repairs`), else the screened array itself. The measured marks with
        ``keep_outliers``.
    repairs : int
        Swaps undone (a pair of marks in one load case) and reference marks replaced.
    """

    used: np.ndarray
    outliers: list[Outlier] = field(default_factory=list)
    inconsistent: list[tuple[str, str]] = field(default_factory=list)
    noise_mm: float = 0.0
    estimated_noise_mm: float = 0.0
    fits: int = 0
    reference_fit: PoseFit | None = None
    valid: np.ndarray | None = None
    runs: list[OutlierRun] = field(default_factory=list)
    points: np.ndarray | None = None
    repairs: int = 0

    @property
    def unchanged(self) -> bool:
        """True when every valid mark is used as measured: :attr:`reference_fit` is then the
        identification's fit."""
        return self.valid is not None and self.repairs == 0 and np.array_equal(self.used, self.valid)


def screen_marks(
    points: np.ndarray,
    reference: int,
    parts: tuple[str, ...],
    marks: tuple[tuple[str, ...], ...],
    load_cases: tuple[str, ...],
    *,
    noise_mm: float | None = None,
    keep_outliers: bool = False,
    noise_floor_mm: float = 1e-6,
    whitening: np.ndarray | None = None,
) -> Screening:
    """Test every part in every load case for a mark that does not fit.

    Where the tests find a swap (two marks exchanged over a run of load cases) and undo it, the
    marks are screened once more as exchanged back (noise estimate, bad marks), as the same trial
    without the swap would be; the swaps and the first pass's bad reference marks are kept as told.

    Parameters
    ----------
    points : ndarray, shape (L, P, M, 3), mm
        Marks of the parts, NaN where not measured.
    reference : int
        Index of the reference load case.
    parts, marks, load_cases :
        Labels for the report.
    noise_mm : float, optional
        Mark noise, 1-sigma per coordinate; estimated robustly if omitted.
    keep_outliers : bool
        Report outliers and swaps but keep the marks as measured in the fits (no mark left out,
        no swap undone, no reference mark replaced).
    whitening : ndarray, shape (L, P, M, 3, 3), optional
        A noise that is not the same on every coordinate (:meth:`hardpoints.noise.NoiseShape.whitening`):
        each mark's residual 3-vector is multiplied by it before the chi-square tests of the fits and
        of the fits with one mark left out, so ``noise_mm`` is the scale of that shape. The test of a
        swap and of two marks exchanged keep the isotropic ``noise_mm``. None: isotropic.

    Returns
    -------
    Screening
        With :attr:`Screening.points`, the marks the fits are to use.
    """
    args = (reference, parts, marks, load_cases, keep_outliers, noise_mm, noise_floor_mm, whitening)
    screening = _screen_once(points, *args)
    if keep_outliers or not any(run.swapped_with is not None for run in screening.runs):
        return screening
    # Swaps undone: screened once more as undone. The noise was estimated with the swapped fits
    # among those it is the median of (a swap over most of a trial's frames raised it by a quarter),
    # and a mark wrong in a frame a swap explained was not tested: both again from the marks as
    # they are to be used. The first pass's swaps and its marks wrong in the reference load case
    # (placed where the part's shape puts them, in the marks screened again) are kept as told.
    assert screening.points is not None  # (a copy, the swaps exchanged back)
    again = _screen_once(screening.points, *args)
    told = load_cases[reference]
    again.outliers = [o for o in screening.outliers if o.load_case == told] + again.outliers
    kept = [r for r in screening.runs if r.swapped_with is not None or (r.first, r.count) == (told, 1)]
    case = {label: k for k, label in enumerate(load_cases)}
    again.runs = sorted(  # in the order one pass tells them: by part, mark, first load case
        kept + again.runs,
        key=lambda r: (parts.index(r.part), marks[parts.index(r.part)].index(r.mark), case[r.first]),
    )
    again.repairs += screening.repairs
    return again


def _screen_once(
    points: np.ndarray,
    reference: int,
    parts: tuple[str, ...],
    marks: tuple[tuple[str, ...], ...],
    load_cases: tuple[str, ...],
    keep_outliers: bool,
    noise_mm: float | None,
    noise_floor_mm: float,
    whitening: np.ndarray | None,
) -> Screening:
    """:func:`screen_marks` of ``points`` as they are: the tests, then what they decide."""
    valid = np.isfinite(points).all(axis=-1) & np.isfinite(points[reference]).all(axis=-1)[None]
    shape, reference_fit = _median_shape(points, reference, valid)
    tests = _test_cases(points, shape, valid, noise_mm, noise_floor_mm, whitening)
    if tests.suspicious.any():  # the shape may hold the faults, or another labelling: estimate it again
        shape = _agreeing_shape(points, shape, valid, tests)
        tests = _test_cases(points, shape, valid, noise_mm, noise_floor_mm, whitening)
    return _decide(points, reference, valid, tests, reference_fit, keep_outliers, parts, marks, load_cases)


@dataclass(eq=False)
class _Tests:
    """Every part in every load case tested against one ``shape`` (P, M, 3) mm (see :func:`_test_cases`).

    ``l_s, p_s`` (S,) index the suspicious fits; ``best`` (S,) the mark whose removal fits best,
    ``rest_ok`` (S,) whether the others then fit (False where an exchange explains the fit),
    ``offset`` (S,) mm and ``own`` (S, 3) mm how far and where the others put it; ``swaps``
    ``{(l, p, a): b}`` the exchanges within a part that make a suspicious fit rigid.
    """

    shape: np.ndarray
    sigma: float
    estimated: float
    var: float
    testable: np.ndarray
    suspicious: np.ndarray
    l_s: np.ndarray
    p_s: np.ndarray
    best: np.ndarray
    rest_ok: np.ndarray
    offset: np.ndarray
    own: np.ndarray
    swaps: dict[tuple[int, int, int], int]


def _test_cases(
    points: np.ndarray,
    shape: np.ndarray,
    valid: np.ndarray,
    noise_mm: float | None,
    noise_floor_mm: float,
    whitening: np.ndarray | None = None,
) -> _Tests:
    """Fit ``shape`` (P, M, 3) to every part in every load case, test each fit, and explain the
    failures: one mark left out, or two marks of the part exchanged."""
    n_cases, _, n_slots = valid.shape
    full = fit_poses(shape[None], points, used=valid)
    ssr_full = _ssr(full, shape[None], points, valid, whitening)
    n = valid.sum(axis=-1)
    dof_full = 3 * n - 6
    # Residual variance per coordinate: the case's noise and a little of the median shape's.
    inflation = 1.0 + np.pi / (2.0 * max(n_cases, 1))
    estimated = float(np.sqrt(_robust_variance(ssr_full, n, n_slots, full.fitted) / inflation))
    sigma = max(float(estimated if noise_mm is None else noise_mm), noise_floor_mm)
    var = inflation * sigma**2

    testable = full.fitted & (dof_full > 0)
    with np.errstate(invalid="ignore"):
        suspicious = testable & (ssr_full / var > _critical(n_slots, FALSE_ALARM)[n])

    # Leave each mark out in turn, in the suspicious fits only: a batch (M, S) of fits.
    l_s, p_s = np.nonzero(suspicious)
    if not len(l_s):  # nothing to explain (the fits with a mark left out and the exchanges: none)
        return _Tests(
            shape, sigma, estimated, var, testable, suspicious, l_s, p_s,
            np.zeros(0, dtype=np.intp), np.zeros(0, dtype=bool), np.zeros(0), np.zeros((0, 3)), {},
        )  # fmt: skip
    valid_s = valid[l_s, p_s]  # (S, M)
    leave_out = valid_s[None] & (np.arange(n_slots)[:, None, None] != np.arange(n_slots))
    loo = fit_poses(shape[p_s][None], points[l_s, p_s][None], used=leave_out)
    ssr_rest = _ssr(
        loo,
        shape[p_s][None],
        points[l_s, p_s][None],
        leave_out,
        None if whitening is None else whitening[l_s, p_s][None],
    )  # (M, S); fmt: skip
    ssr_rest = np.where(valid_s.T, ssr_rest, np.inf)
    best = np.argmin(ssr_rest, axis=0)  # (S,): the mark whose removal fits best
    s = np.arange(len(l_s))
    own = np.einsum("sij,sj->si", loo.R_world_part[best, s], shape[p_s, best]) + loo.t_world_part[best, s]
    offset = np.linalg.norm(points[l_s, p_s, best] - own, axis=-1)  # where the other marks put it
    dof_rest = 3 * (n[l_s, p_s] - 1) - 6
    rest_ok = (dof_rest > 0) & (ssr_rest[best, s] / var <= chdtri(np.maximum(dof_rest, 1), FALSE_ALARM))
    # An exchange of two marks that makes the part rigid with all its marks wins over a single
    # wrong mark: three marks left (nearly collinear, as on a rod) may fit an exchange by chance,
    # while a single wrong mark cannot make an exchange fit (it would have to sit where another is).
    swaps = _swaps_within_parts(points, shape, valid, l_s, p_s, var)
    exchanged = {(l, p) for l, p, _ in swaps}
    rest_ok &= np.array([(int(l), int(p)) not in exchanged for l, p in zip(l_s, p_s)], dtype=bool)
    return _Tests(
        shape, sigma, estimated, var, testable, suspicious, l_s, p_s, best, rest_ok, offset, own, swaps
    )


def _agreeing_shape(points: np.ndarray, shape: np.ndarray, valid: np.ndarray, tests: _Tests) -> np.ndarray:
    """Each part's shape (P, M, 3) mm again, from the load cases that agree with the labelling of
    the first one.

    ``tests`` (against ``shape``) says, per part and load case, which labelling the marks have (as
    ``shape``, or with two marks exchanged) and which single marks are wrong. The labelling of the
    first load case in which the part could be told is taken as the true one (the labels of a sweep
    are assigned at its start); every load case is brought into it (exchanges undone), and the
    shape is the robust median of the marks that agree (wrong marks and unexplained fits left out).
    A mark that agrees nowhere keeps its place in ``shape``.
    """
    n_cases, n_parts, n_slots = valid.shape
    order = np.broadcast_to(np.arange(n_slots), valid.shape).copy()  # points[l, p, order] is as shape
    agree = valid & tests.testable[..., None]
    for l, p, a, ok in zip(tests.l_s, tests.p_s, tests.best, tests.rest_ok):
        if ok:
            agree[l, p, a] = False
        elif (l, p) in {(k[0], k[1]) for k in tests.swaps}:
            for (ls, ps, x), y in tests.swaps.items():
                if (ls, ps) == (l, p):
                    order[l, p, x] = y
        else:
            agree[l, p] = False
    told = agree.any(axis=-1)
    first = np.argmax(told, axis=0)  # (P,): the first load case with a labelling
    anchor = order[first, np.arange(n_parts)]  # (P, M): its labelling, as shape's
    index = np.take_along_axis(order, np.broadcast_to(anchor, order.shape), axis=-1)
    relabelled = np.take_along_axis(points, index[..., None], axis=2)
    agreeing = np.take_along_axis(agree, index, axis=2)
    target = np.take_along_axis(shape, anchor[..., None], axis=1)
    fit = fit_poses(target[None], relabelled, used=agreeing)
    estimate = _local_centre(relabelled, fit, agreeing & fit.fitted[..., None])
    return np.where(np.isfinite(estimate), estimate, target)


def _decide(
    points: np.ndarray,
    reference: int,
    valid: np.ndarray,
    tests: _Tests,
    reference_fit: PoseFit,
    keep_outliers: bool,
    parts: tuple[str, ...],
    marks: tuple[tuple[str, ...], ...],
    load_cases: tuple[str, ...],
) -> Screening:
    """The screening from the final tests: which marks to use, which swaps to undo, what to say."""
    n_slots = valid.shape[-1]
    used = valid.copy()
    screening = Screening(
        used=used,
        noise_mm=tests.sigma,
        estimated_noise_mm=tests.estimated,
        fits=int(tests.testable.sum()),
        reference_fit=reference_fit,
        valid=valid,
        points=points,  # a copy below if anything is repaired
    )
    if not len(tests.l_s):  # every fit passed: no mark left out, no swap, nothing repaired or told
        return screening
    bad = np.zeros_like(valid)  # (L, P, M): the mark is wrong in that load case
    # Found right: a run of bad ones ends there.
    good = valid & (tests.testable & ~tests.suspicious)[..., None]
    expected: dict[tuple[int, int], np.ndarray] = {}  # (p, a): where the part's other marks put a bad
    # reference mark (3,) mm
    offsets = np.full(valid.shape, np.nan)
    swapped: dict[tuple[int, int], list[int]] = {}
    for l, p, k in tests.swaps:
        swapped.setdefault((l, p), []).append(k)
    for l, p, a, ok, off, where in zip(
        tests.l_s, tests.p_s, tests.best, tests.rest_ok, tests.offset, tests.own
    ):
        if ok:  # one bad mark, the one whose removal fits
            screening.outliers.append(Outlier(parts[p], marks[p][a], load_cases[l], float(off)))
            bad[l, p, a], offsets[l, p, a] = True, off
            if l == reference:
                expected[int(p), int(a)] = where
            good[l, p] = valid[l, p] & (np.arange(n_slots) != a)
        elif (l, p) in swapped:  # two marks of the part exchanged
            good[l, p] = valid[l, p]
            good[l, p, swapped[l, p]] = False
            bad[l, p, swapped[l, p]] = True
        else:  # no single mark explains it, nor an exchange of two
            screening.inconsistent.append((parts[p], load_cases[l]))
            if not keep_outliers:
                used[l, p] = False
    pairs = {(l, p, a): (p, b) for (l, p, a), b in tests.swaps.items()}
    pairs.update(_swaps_across_parts(points, tests.shape, valid, bad, tests.var))
    # A mark of a certain swap is told as the swap (a run), not as a mark out of place.
    named = {(parts[p], marks[p][a], load_cases[l]) for l, p, a in pairs}
    screening.outliers = [o for o in screening.outliers if (o.part, o.mark, o.load_case) not in named]
    if not keep_outliers:
        lone = bad & ~_paired(pairs, bad.shape)
        used &= ~lone  # a wrong mark is left out where it is wrong, and only there
        ref_p, ref_a = np.nonzero(lone[reference])
        repaired = points.copy() if len(ref_p) or pairs else points
        # The reference marks are the parts' local coordinates: a wrong one is replaced by where
        # the part's shape puts it, so that the mark is still used in every other load case.
        for part, mark in zip(ref_p.tolist(), ref_a.tolist()):
            repaired[reference, part, mark] = expected.get((part, mark), np.nan)
        used[reference, ref_p, ref_a] = True
        for (l, p, a), (q, b) in pairs.items():  # a certain swap is undone (each pair twice: once)
            repaired[l, p, a] = points[l, q, b]
        screening.points = repaired
        screening.repairs = len(pairs) // 2 + len(ref_p)
    screening.runs = _runs(
        points, bad, offsets, pairs, good, parts, marks, load_cases, 0 if keep_outliers else 1
    )
    return screening


def _paired(pairs: dict[tuple[int, int, int], tuple[int, int]], shape: tuple[int, ...]) -> np.ndarray:
    """The marks (L, P, M) of bool that a certain swap names."""
    out = np.zeros(shape, dtype=bool)
    for l, p, a in pairs:
        out[l, p, a] = True
    return out


def _swaps_across_parts(
    points: np.ndarray, shape: np.ndarray, valid: np.ndarray, bad: np.ndarray, var: float
) -> dict[tuple[int, int, int], tuple[int, int]]:
    """Pairs of wrong marks of two parts, in one load case, whose exchange makes both parts rigid
    (each part's fit to its shape with all its marks passes the test of a good fit) and no other
    exchange does: ``{(l, p, a): (q, b)}``, both ways.
    """
    candidates = []
    for l in np.flatnonzero(bad.sum(axis=(1, 2)) >= 2):
        where = np.argwhere(bad[l])
        candidates += [
            (int(l), *map(int, x), *map(int, y)) for i, x in enumerate(where) for y in where[i + 1 :]
        ]
    candidates = [c for c in candidates if c[1] != c[3]]
    if not candidates:
        return {}
    l, p, a, q, b = np.array(candidates).T
    found: dict[tuple[int, int, int], tuple[int, int]] = {}
    rigid = np.ones(len(l), dtype=bool)
    for part, mark, other, other_mark in ((p, a, q, b), (q, b, p, a)):
        exchanged = points[l, part].copy()  # (C, M, 3)
        exchanged[np.arange(len(l)), mark] = points[l, other, other_mark]
        use = valid[l, part]
        fit = fit_poses(shape[part], exchanged, used=use)
        ssr = np.nansum(np.where(use, fit.residuals, 0.0) ** 2, axis=-1)
        dof = 3 * use.sum(axis=-1) - 6
        rigid &= fit.fitted & (dof > 0) & (ssr / var <= chdtri(np.maximum(dof, 1), FALSE_ALARM))
    count: dict[tuple[int, int, int], int] = {}
    for k in np.flatnonzero(rigid):
        for key in ((l[k], p[k], a[k]), (l[k], q[k], b[k])):
            count[key] = count.get(key, 0) + 1
    for k in np.flatnonzero(rigid):
        one, two = (int(l[k]), int(p[k]), int(a[k])), (int(l[k]), int(q[k]), int(b[k]))
        if count[one] == 1 and count[two] == 1:
            found[one], found[two] = two[1:], one[1:]
    return found


def _ssr(
    fit: PoseFit, local: np.ndarray, world: np.ndarray, used: np.ndarray, whitening: np.ndarray | None
) -> np.ndarray:
    """The sum of squared residuals of each fit over its used marks, (...): of the residual 3-vectors
    multiplied by ``whitening`` (..., M, 3, 3) when given (``local``, ``world`` (..., M, 3))."""
    if whitening is None:  # (one temporary the size of the residuals, squared in place: memory)
        squares = np.where(used & ~np.isnan(fit.residuals), fit.residuals, 0.0)
        return np.square(squares, out=squares).sum(axis=-1)
    fitted = np.einsum("...ij,...mj->...mi", fit.R_world_part, local) + fit.t_world_part[..., None, :]
    white = np.einsum("...ab,...b->...a", whitening, world - fitted)
    return np.nansum(np.where(used[..., None], white, 0.0) ** 2, axis=(-2, -1))


def case_ranges(indices: np.ndarray, load_cases: tuple[str, ...], breaks: np.ndarray | None = None) -> str:
    """Load cases named as a person reads them: ``load case '5'``, ``load cases '120' to '180' (61
    load cases)``, or a few ranges joined by commas.

    Parameters
    ----------
    indices : ndarray of int
        Indices into ``load_cases``, sorted.
    breaks : ndarray of bool, shape (L,), optional
        Load cases that end a range when they lie between two indices; default: any index not in
        ``indices``.
    """
    runs = _consecutive(np.asarray(indices, dtype=int), breaks, len(load_cases))
    if len(runs) == 1 and len(runs[0]) == 1:
        return f"load case {load_cases[runs[0][0]]!r}"
    shown = [
        repr(load_cases[r[0]]) if len(r) == 1 else f"{load_cases[r[0]]!r} to {load_cases[r[-1]]!r}"
        for r in runs[:6]
    ]
    more = f" and {len(runs) - 6} more ranges" if len(runs) > 6 else ""
    return f"load cases {', '.join(shown)}{more} ({sum(len(r) for r in runs)} load cases)"


def _consecutive(indices: np.ndarray, breaks: np.ndarray | None, n_cases: int) -> list[np.ndarray]:
    """Split sorted ``indices`` where a break lies between two of them (default: any gap)."""
    if len(indices) == 0:
        return []
    if breaks is None:
        breaks = np.ones(n_cases, dtype=bool)
        breaks[indices] = False
    count = np.concatenate([[0], np.cumsum(breaks)])  # count[k]: breaks before index k
    split = count[indices[1:]] - count[indices[:-1] + 1] > 0
    return np.split(indices, np.flatnonzero(split) + 1)


def _swaps_within_parts(
    points: np.ndarray, shape: np.ndarray, valid: np.ndarray, l_s: np.ndarray, p_s: np.ndarray, var: float
) -> dict[tuple[int, int, int], int]:
    """The suspicious fits that exchanging two marks makes rigid: ``{(l, p, a): b}``.

    Every pair of valid marks is exchanged in turn (a batch of fits); a pair is taken when the
    exchanged marks pass the test of a good fit and no other pair does.
    """
    n_slots = points.shape[2]
    pairs = [(a, b) for a in range(n_slots) for b in range(a + 1, n_slots)]
    if not pairs or len(l_s) == 0:
        return {}
    order = np.tile(np.arange(n_slots), (len(pairs), 1))
    for k, (a, b) in enumerate(pairs):
        order[k, [a, b]] = order[k, [b, a]]
    swapped = points[l_s, p_s][:, order].transpose(1, 0, 2, 3)  # (pairs, S, M, 3)
    use = valid[l_s, p_s][:, order].transpose(1, 0, 2) & valid[l_s, p_s][None]
    fit = fit_poses(shape[p_s][None], swapped, used=use)
    ssr = np.nansum(np.where(use, fit.residuals, 0.0) ** 2, axis=-1)  # (pairs, S)
    n = use.sum(axis=-1)
    pair_ok = np.array([use[k, :, a] & use[k, :, b] for k, (a, b) in enumerate(pairs)])
    dof = 3 * n - 6
    good = pair_ok & (dof > 0) & fit.fitted & (ssr / var <= chdtri(np.maximum(dof, 1), FALSE_ALARM))
    found: dict[tuple[int, int, int], int] = {}
    for s in np.flatnonzero(good.sum(axis=0) == 1):
        a, b = pairs[int(np.argmax(good[:, s]))]
        l, p = int(l_s[s]), int(p_s[s])
        found[l, p, a], found[l, p, b] = b, a
    return found


def _runs(
    points: np.ndarray,
    bad: np.ndarray,
    offsets: np.ndarray,
    pairs: dict[tuple[int, int, int], tuple[int, int]],
    good: np.ndarray,
    parts: tuple[str, ...],
    marks: tuple[tuple[str, ...], ...],
    load_cases: tuple[str, ...],
    undone: int,
) -> list[OutlierRun]:
    """The bad marks as runs of consecutive load cases per mark, with their swap partners.

    A run ends at a load case where the mark was found good (``good``, (L, P, M)); load cases
    where it was not measured, or where its part could not tell which mark was wrong, do not end
    it. A run is a swap with the partner named by ``pairs`` (the certain swaps of single load
    cases) in most of its load cases; ``undone`` is 1 when those were exchanged back, else 0.
    """
    runs: list[OutlierRun] = []
    for p, a in sorted({(int(p), int(a)) for _, p, a in np.argwhere(bad)}):
        breaks = good[:, p, a]
        for run in _consecutive(np.flatnonzero(bad[:, p, a]), breaks, len(load_cases)):
            votes: dict[tuple[int, int], int] = {}
            for l in run:
                partner = pairs.get((int(l), p, a))
                if partner is not None:
                    votes[partner] = votes.get(partner, 0) + 1
            partner, count = max(votes.items(), key=lambda item: item[1]) if votes else (None, 0)
            if count * 2 <= len(run):
                partner, count = None, 0
            runs.append(
                OutlierRun(
                    parts[p],
                    marks[p][a],
                    load_cases[run[0]],
                    load_cases[run[-1]],
                    len(run),
                    float(np.nanmax(offsets[run, p, a])) if np.isfinite(offsets[run, p, a]).any() else np.nan,
                    None if partner is None else (parts[partner[0]], marks[partner[0]][partner[1]]),
                    count * undone,
                )
            )
    return runs


def _median_shape(points: np.ndarray, reference: int, valid: np.ndarray) -> tuple[np.ndarray, PoseFit]:
    """Each part's marks, (P, M, 3) mm, as the median over load cases in the reference frame, and
    the poses fitted to the reference marks on the way.

    Every load case is first brought onto the reference marks by its pose fit; the median of a
    mark over the cases is robust to one bad measurement of it.
    """
    fit = fit_poses(points[reference][None], points, used=valid)
    return _local_centre(points, fit, valid & fit.fitted[..., None]), fit


#: :func:`_local_centre` takes the parts' centres a few parts at a time, at most this many load-case
#: rows of parts at once: all the parts of a short measurement in one go (fewer calls), one part at a
#: time of a long one (memory). The medians are per mark: the result is the same.
CENTRE_ROWS = 20_000


def _local_centre(points: np.ndarray, fit: PoseFit, ok: np.ndarray) -> np.ndarray:
    """:func:`_robust_centre` (P, M, 3) of the marks ``points`` (L, P, M, 3) brought into their part's
    frame by ``fit``, where ``ok`` (L, P, M): a few parts at a time (:data:`CENTRE_ROWS`), so that the
    copies of the marks it makes are of one part at a time on a long measurement (memory; the
    medians are per mark, the result the same)."""
    n_cases, n_parts = points.shape[:2]
    centre = np.empty(points.shape[1:])
    step = max(1, CENTRE_ROWS // max(n_cases, 1))
    for lo in range(0, n_parts, step):
        p = slice(lo, min(lo + step, n_parts))
        moved = points[:, p] - fit.t_world_part[:, p, None, :]
        local = np.einsum("lpji,lpmj->lpmi", fit.R_world_part[:, p], moved)
        centre[p] = _robust_centre(local, ok[:, p])
    return centre


def _robust_centre(local: np.ndarray, ok: np.ndarray, steps: int = 2) -> np.ndarray:
    """The median (P, M, 3) mm over load cases of each mark's local coordinates ``local`` (L, P,
    M, 3) where ``ok`` (L, P, M), re-centred on its own cluster.

    The coordinate-wise median of two clusters (a labelling held by 57% of the load cases and
    another by 43%) lies inside the larger one but is pulled towards the smaller one by about a
    noise sigma. Each step takes the median again over the load cases within three times the
    median distance from the last centre, which leaves the far cluster out and changes nothing
    (beyond a tail of 0.1%) on one cluster of Gaussian noise.
    """
    x = np.where(ok[..., None], local, np.nan)
    centre = _nan_median(x)
    for _ in range(steps):
        away = x - centre
        distance = norms(away)  # (L, P, M), NaN where not ok
        near = distance <= 3.0 * _nan_median(distance)
        centre = _nan_median(np.where(near[..., None], x, np.nan))
    return centre


def _nan_median(x: np.ndarray) -> np.ndarray:
    """``np.nanmedian(x, axis=0)`` (NaN where a slice holds no number, without a warning), from one
    sort: the mean of the two middle numbers of each slice (NaNs sort last). The same numbers, and
    vectorised where ``np.nanmedian`` goes through masked arrays (fewer than 600 rows) or a Python
    loop over the slices (more). x (L, ...): returns (...)."""
    if not len(x):
        return np.full(x.shape[1:], np.nan)
    ordered = np.sort(x, axis=0).reshape(len(x), -1)  # (L, slices)
    n = np.count_nonzero(~np.isnan(x), axis=0)
    slices = np.arange(ordered.shape[1])
    low = ordered[np.maximum((n - 1) // 2, 0).reshape(-1), slices].reshape(n.shape)
    high = ordered[(n // 2).reshape(-1), slices].reshape(n.shape)
    return np.where(n > 0, (low + high) / 2, np.nan)


def _robust_variance(ssr: np.ndarray, n: np.ndarray, n_slots: int, fitted: np.ndarray) -> float:
    """Residual variance per coordinate from the median fit: ``median(SSR / median(chi2_dof))``, with
    ``dof = 3 n - 6`` for fits of ``n`` (of at most ``n_slots``) marks.

    The median ignores the few fits that hold a bad mark, which a pooled estimate would not.
    """
    ok = fitted & (n > 2)
    if not ok.any():
        return 0.0
    return median(ssr[ok] / _critical(n_slots, 0.5)[n[ok]])


@lru_cache(maxsize=32)
def _critical(n_slots: int, p: float) -> np.ndarray:
    """``chdtri(max(3 n - 6, 1), p)`` for fits of ``n = 0 .. n_slots`` marks, (n_slots + 1,): a table
    read by index (the same numbers, without chdtri's checks and ``np.unique`` on every call)."""
    table = chdtri(np.maximum(3 * np.arange(n_slots + 1) - 6, 1), p)
    table.flags.writeable = False
    return table
