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
gathers them into runs of consecutive load cases per mark, and names a swap where each mark lies
where its partner should be (two parts), or where exchanging two marks of one part makes it rigid
again. A swapped mark is left out where it is wrong, like any other bad mark.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field

import numpy as np

from ._stats import chdtri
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
        Where it is. A mark wrong in the reference load case shows in every load case; it is
        reported once, with the reference load case.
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
    """

    part: str
    mark: str
    first: str
    last: str
    count: int
    max_offset_mm: float
    swapped_with: tuple[str, str] | None = None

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

    @property
    def unchanged(self) -> bool:
        """True when every valid mark is used: :attr:`reference_fit` is then the identification's fit."""
        return self.valid is not None and np.array_equal(self.used, self.valid)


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
        Report outliers but keep them in the fits.
    whitening : ndarray, shape (L, P, M, 3, 3), optional
        A noise that is not the same on every coordinate (:meth:`hardpoints.noise.NoiseShape.whitening`):
        each mark's residual 3-vector is multiplied by it before the chi-square tests of the fits and
        of the fits with one mark left out, so ``noise_mm`` is the scale of that shape. The test of a
        swap and of two marks exchanged keep the isotropic ``noise_mm``. None: isotropic.

    Returns
    -------
    Screening
    """
    valid = np.isfinite(points).all(axis=-1) & np.isfinite(points[reference]).all(axis=-1)[None]
    n_cases, n_parts, n_slots = valid.shape
    shape, reference_fit = _median_shape(points, reference, valid)

    full = fit_poses(shape[None], points, used=valid)
    ssr_full = _ssr(full, shape[None], points, valid, whitening)
    n = valid.sum(axis=-1)
    dof_full = 3 * n - 6
    # Residual variance per coordinate: the case's noise and a little of the median shape's.
    inflation = 1.0 + np.pi / (2.0 * max(n_cases, 1))
    estimated = float(np.sqrt(_robust_variance(ssr_full, dof_full, full.fitted) / inflation))
    sigma = max(float(estimated if noise_mm is None else noise_mm), noise_floor_mm)
    var = inflation * sigma**2

    testable = full.fitted & (dof_full > 0)
    with np.errstate(invalid="ignore"):
        suspicious = testable & (ssr_full / var > chdtri(np.maximum(dof_full, 1), FALSE_ALARM))

    # Leave each mark out in turn, in the suspicious fits only: a batch (M, S) of fits.
    l_s, p_s = np.nonzero(suspicious)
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

    used = valid.copy()
    screening = Screening(
        used=used,
        noise_mm=sigma,
        estimated_noise_mm=estimated,
        fits=int(testable.sum()),
        reference_fit=reference_fit,
        valid=valid,
    )
    bad = np.zeros_like(valid)  # (L, P, M): the mark is wrong in that load case
    good = valid & (testable & ~suspicious)[..., None]  # found right: a run of bad ones ends there
    expected = np.full(points.shape, np.nan)  # where the part's other marks put a bad mark
    offsets = np.full(valid.shape, np.nan)
    swaps: dict[tuple[int, int, int], int] = {}  # (l, p, a) -> b: swapped within part p
    unexplained = ~rest_ok
    if unexplained.any():
        swaps = _swaps_within_parts(points, shape, valid, l_s[unexplained], p_s[unexplained], var)
    swapped: dict[tuple[int, int], list[int]] = {}
    for l, p, k in swaps:
        swapped.setdefault((l, p), []).append(k)
    for l, p, a, ok, off, where in zip(l_s, p_s, best, rest_ok, offset, own):
        if ok:  # one bad mark, the one whose removal fits
            screening.outliers.append(Outlier(parts[p], marks[p][a], load_cases[l], float(off)))
            bad[l, p, a], expected[l, p, a], offsets[l, p, a] = True, where, off
            good[l, p] = valid[l, p] & (np.arange(n_slots) != a)
            if not keep_outliers:
                # A mark wrong in the reference load case has no true local coordinates: drop it everywhere.
                used[:, p, a] = used[:, p, a] & (l != reference)
                used[l, p, a] = False
        elif (l, p) in swapped:  # two marks of the part exchanged: both are left out there
            good[l, p] = valid[l, p]
            good[l, p, swapped[l, p]] = False
            for k in swapped[l, p]:
                bad[l, p, k] = True
                if not keep_outliers:
                    used[:, p, k] = used[:, p, k] & (l != reference)
                    used[l, p, k] = False
        else:  # no single mark explains it, nor an exchange of two
            screening.inconsistent.append((parts[p], load_cases[l]))
            if not keep_outliers:
                used[l, p] = False
    screening.runs = _runs(points, bad, expected, offsets, swaps, good, var, parts, marks, load_cases)
    return screening


def _ssr(
    fit: PoseFit, local: np.ndarray, world: np.ndarray, used: np.ndarray, whitening: np.ndarray | None
) -> np.ndarray:
    """The sum of squared residuals of each fit over its used marks, (...): of the residual 3-vectors
    multiplied by ``whitening`` (..., M, 3, 3) when given (``local``, ``world`` (..., M, 3))."""
    if whitening is None:
        return np.nansum(np.where(used, fit.residuals, 0.0) ** 2, axis=-1)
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
    """The fits that no single mark explains but exchanging two marks does: ``{(l, p, a): b}``.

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
    expected: np.ndarray,
    offsets: np.ndarray,
    swaps: dict[tuple[int, int, int], int],
    good: np.ndarray,
    var: float,
    parts: tuple[str, ...],
    marks: tuple[tuple[str, ...], ...],
    load_cases: tuple[str, ...],
) -> list[OutlierRun]:
    """The bad marks as runs of consecutive load cases per mark, with their swap partners.

    A run ends at a load case where the mark was found good (``good``, (L, P, M)); load cases
    where it was not measured, or where its part could not tell which mark was wrong, do not end
    it. Two marks of two parts are a swap in a run when, in most of
    its load cases, each lies where the other's part puts the other (the chi-square test of one
    point, 3 degrees of freedom).
    """
    limit = float(chdtri(3, FALSE_ALARM)) * 2.0 * var  # two noisy points apart
    runs: list[OutlierRun] = []
    for p, a in sorted({(int(p), int(a)) for _, p, a in np.argwhere(bad)}):
        breaks = good[:, p, a]
        for run in _consecutive(np.flatnonzero(bad[:, p, a]), breaks, len(load_cases)):
            partner = _partner(points, bad, expected, swaps, run, p, a, limit)
            runs.append(
                OutlierRun(
                    parts[p],
                    marks[p][a],
                    load_cases[run[0]],
                    load_cases[run[-1]],
                    len(run),
                    float(np.nanmax(offsets[run, p, a])) if np.isfinite(offsets[run, p, a]).any() else np.nan,
                    None if partner is None else (parts[partner[0]], marks[partner[0]][partner[1]]),
                )
            )
    return runs


def _partner(
    points: np.ndarray,
    bad: np.ndarray,
    expected: np.ndarray,
    swaps: dict[tuple[int, int, int], int],
    run: np.ndarray,
    p: int,
    a: int,
    limit: float,
) -> tuple[int, int] | None:
    """The (part, mark) the mark swapped with over most of ``run``, or None."""
    votes: dict[tuple[int, int], int] = {}
    for l in run:
        l = int(l)
        if (l, p, a) in swaps:
            key = (p, swaps[l, p, a])
            votes[key] = votes.get(key, 0) + 1
            continue
        if not np.isfinite(expected[l, p, a]).all():
            continue
        # Another part's bad mark that sits where this one should, and the other way round.
        others = np.argwhere(bad[l])
        for q, b in others:
            if q == p or not np.isfinite(expected[l, q, b]).all():
                continue
            there = np.sum((points[l, p, a] - expected[l, q, b]) ** 2) <= limit
            back = np.sum((points[l, q, b] - expected[l, p, a]) ** 2) <= limit
            if there and back:
                votes[int(q), int(b)] = votes.get((int(q), int(b)), 0) + 1
    if not votes:
        return None
    partner, count = max(votes.items(), key=lambda item: item[1])
    return partner if count * 2 > len(run) else None


def _median_shape(points: np.ndarray, reference: int, valid: np.ndarray) -> tuple[np.ndarray, PoseFit]:
    """Each part's marks, (P, M, 3) mm, as the median over load cases in the reference frame, and
    the poses fitted to the reference marks on the way.

    Every load case is first brought onto the reference marks by its pose fit; the median of a
    mark over the cases is robust to one bad measurement of it.
    """
    fit = fit_poses(points[reference][None], points, used=valid)
    local = np.einsum("lpji,lpmj->lpmi", fit.R_world_part, points - fit.t_world_part[:, :, None, :])
    local = np.where((valid & fit.fitted[..., None])[..., None], local, np.nan)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # all-NaN slices: marks never measured
        return np.nanmedian(local, axis=0), fit


def _robust_variance(ssr: np.ndarray, dof: np.ndarray, fitted: np.ndarray) -> float:
    """Residual variance per coordinate from the median fit: ``median(SSR / median(chi2_dof))``.

    The median ignores the few fits that hold a bad mark, which a pooled estimate would not.
    """
    ok = fitted & (dof > 0)
    if not ok.any():
        return 0.0
    return float(np.median(ssr[ok] / chdtri(dof[ok], 0.5)))
