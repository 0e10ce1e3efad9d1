"""hardpoints on public real data: a knee functional calibration trial (skin markers).

    python validation/real_knee.py extract ORIGINAL.c3d OUT.csv   # make the extract
    python validation/real_knee.py [--data EXTRACT.csv]            # print the figures

The trial is ``examples/data/functional_trials/right_knee.c3d`` of pyomeca/biobuddy (MIT licence;
see ``tests/fixtures/realdata/README.md`` for the source, commit and attribution): a subject flexes
and extends the right knee, filmed at 100 Hz (922 frames). The extract keeps the frames biobuddy's
own SARA example uses (``first_frame=300, last_frame=922 - 101``, counted from 0 and inclusive: 522
frames, load cases 301 to 822) and the markers of the two segments it uses: the thigh (RGT, RTHI1,
RTHI2, RTHI3) and the shank (RATT, RLM, RSPH, RLEG1, RLEG2, RLEG3), as a hardpoints CSV
(``load_case,part,mark,x,y,z``, mm). The epicondyle markers (RLFE, RMFE), which biobuddy uses only
to place the axis's origin, are left out. What the two trials' scripts share (the extract, where
it is found, the rigid poses, the moves with the reference frame) is in ``validation/real_trials.py``.

Figures (every :attr:`~real_trials.Trial.every`-th frame, to keep it fast), a revolute knee between
the thigh and the shank:

- the knee axis in the thigh's and in the shank's own frame by the closed form and by the maximum
  likelihood, with the reference frame set to each of ``TRIAL.references``: how far it turns (deg)
  and how far its point nearest the thigh's centroid moves (mm), beside each run's own 95% cone and
  95% radius and the maximum likelihood's 1-sigma;
- SARA (Ehrig et al. 2007), written here in plain numpy: the axis fixed in both segments, from the
  segments' poses fitted to their marks in every frame (the least-squares null space); its angle to
  and its offset from the ML axis, and both methods' split-half reproducibility;
- the model test and the noise estimate of the maximum likelihood, and whether the result marks the
  revolute's 95% region a lower bound;
- the joint type the data choose among revolute, cylindrical, universal and spherical
  (:mod:`hardpoints.selection`), each candidate's p-value, and the chosen type's own model test.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
from real_trials import (
    Trial,
    halves,
    in_part_sigma,
    landmarks,
    largest_move,
    largest_turn,
    line_angle_deg,
    load,
    mechanism_of,
    model_test_line,
    nearest_on_line,
    part_of,
    quote_p,
    reference_moves,
    rigid_poses,
    run,
    segment_points,
)

import hardpoints as hp
from hardpoints.likelihood import part_frame

#: The trial: its markers and frames as biobuddy's SARA example (``Sara(...)``) takes them.
TRIAL = Trial(
    name="right knee",
    original="examples/data/functional_trials/right_knee.c3d",
    extract="biobuddy_right_knee.csv",
    segments={
        "thigh": ("RGT", "RTHI1", "RTHI2", "RTHI3"),
        "shank": ("RATT", "RLM", "RSPH", "RLEG1", "RLEG2", "RLEG3"),
    },
    frames=slice(300, 822),
    every=5,
    references=("301", "401", "501", "601", "701", "821"),
    joint="knee",
    joint_type="revolute",
    landmarks=("RLFE", "RMFE"),
)

#: The candidates of the joint type chosen from the data (the brief of issue 21).
CANDIDATES = ["revolute", "universal", "spherical", "cylindrical"]

#: The words of the note by which a result marks its 95% region a lower bound (a rejected type).
LOWER_BOUND = "its 95% region is a lower bound"

__all__ = [
    "TRIAL",
    "CANDIDATES",
    "Sara",
    "sara",
    "Lines",
    "lines_of",
    "apart",
    "Comparison",
    "compare",
    "type_choice",
    "rotation_spread",
    "largest_turns",
    "figures",
    "main",
]


# ------------------------------------------------------------------------------ SARA
@dataclass(frozen=True)
class Sara:
    """SARA's axis: in the first segment's shape frame, and how well the two segments agree on it.

    Attributes
    ----------
    axis_1 : ndarray, shape (3,)
        Unit axis in segment 1's shape frame (:func:`real_trials.rigid_poses`: its markers in the
        first frame, about their centroid).
    point_1 : ndarray, shape (3,), mm
        A point of the axis there (the least-squares solution of least norm).
    rms_deg : float
        RMS over the frames of the angle between the axis's two images (segment 1's and 2's).
    """

    axis_1: np.ndarray
    point_1: np.ndarray
    rms_deg: float


def sara(points_1: np.ndarray, points_2: np.ndarray) -> Sara:
    """SARA (Ehrig et al. 2007): the axis fixed in both segments, by linear least squares.

    Every point ``c1`` (segment 1's shape frame) and ``c2`` (segment 2's) of a hinge's axis is the
    same point in every frame: ``R1[l] c1 + t1[l] = R2[l] c2 + t2[l]``, i.e. ``A x = b`` with
    ``A`` (3L, 6) the stacked ``[R1[l], -R2[l]]``, ``x = (c1, c2)`` and ``b`` the stacked
    ``t2[l] - t1[l]``. The solutions form a line: the direction ``(a1, a2)`` with ``R1 a1 = R2 a2``
    in every frame (the axis in both segments) is the right singular vector of ``A``'s smallest
    singular value (its least-squares null space); the point is the least-norm solution on the
    other five.

    Parameters
    ----------
    points_1, points_2 : ndarray, shape (L, M1, 3) and (L, M2, 3), mm
        The two segments' markers in every frame (no NaN).
    """
    r1, t1 = rigid_poses(points_1)
    r2, t2 = rigid_poses(points_2)
    a = np.concatenate([r1, -r2], axis=2).reshape(-1, 6)
    b = (t2 - t1).reshape(-1)
    u, s, vt = np.linalg.svd(a, full_matrices=False)
    null = vt[-1]
    axis_1, axis_2 = null[:3] / np.linalg.norm(null[:3]), null[3:] / np.linalg.norm(null[3:])
    solution = vt[:5].T @ ((u[:, :5].T @ b) / s[:5])
    image_1 = np.einsum("lij,j->li", r1, axis_1)
    image_2 = np.einsum("lij,j->li", r2, axis_2)
    rms = float(np.sqrt(np.mean(line_angle_deg(image_1, image_2) ** 2)))
    return Sara(axis_1, solution[:3], rms)


def _thigh_and_shank(measurement: hp.Measurement) -> tuple[np.ndarray, np.ndarray]:
    return segment_points(TRIAL, measurement, "thigh"), segment_points(TRIAL, measurement, "shank")


@dataclass(frozen=True)
class Lines:
    """SARA's and the maximum likelihood's knee axis from one set of frames, in the thigh's frame.

    The thigh's frame is the part frame (:func:`hardpoints.likelihood.part_frame`: centroid and
    principal axes) of its mean shape: for SARA the mean of its markers brought back by their rigid
    fits (:func:`real_trials.rigid_poses`), for the maximum likelihood its estimated shape
    (:attr:`hardpoints.JointResult.in_part_frames`). Both are shapes of the same markers over the
    same frames, so the frames agree to within the skin's motion, whatever frame is the reference.

    Attributes
    ----------
    sara_axis, ml_axis : ndarray, shape (3,)
        Unit axes.
    sara_point, ml_point : ndarray, shape (3,), mm
        A point of each axis (the maximum likelihood's: the point nearest the thigh's centroid).
    sara_rms_deg : float
        SARA's own misfit (:attr:`Sara.rms_deg`).
    centre : ndarray, shape (3,), mm
        The knee centre: the midpoint of the epicondyle markers (RLFE, RMFE), brought back by the
        thigh's rigid fits and averaged over the frames (where biobuddy's SARA example places the
        axis's origin).
    """

    sara_axis: np.ndarray
    sara_point: np.ndarray
    sara_rms_deg: float
    ml_axis: np.ndarray
    ml_point: np.ndarray
    centre: np.ndarray


def lines_of(
    measurement: hp.Measurement, mechanism: hp.Mechanism, epicondyles: np.ndarray, indices: list[int]
) -> Lines:
    """:class:`Lines` from the load cases ``indices`` of ``measurement`` (``epicondyles`` (L, 2, 3)
    mm: the landmarks RLFE and RMFE in every load case)."""
    thigh, shank = (points[indices] for points in _thigh_and_shank(measurement))
    rotations, translations = rigid_poses(thigh)
    back = np.einsum("lji,lmj->lmi", rotations, thigh - translations[:, None])  # shape-frame marks
    centroid, axes = part_frame(back.mean(axis=0))
    found = sara(thigh, shank)
    middle = epicondyles[indices].mean(axis=1)  # (L, 3), global
    centre = np.einsum("lji,lj->li", rotations, middle - translations).mean(axis=0)
    joint = hp.identify(part_of(measurement, indices), mechanism, estimator="maximum_likelihood").joints[0]
    assert joint.in_part_frames is not None
    in_thigh = joint.in_part_frames[0]
    assert in_thigh.axis is not None and in_thigh.location is not None
    return Lines(
        sara_axis=axes.T @ found.axis_1,
        sara_point=axes.T @ (found.point_1 - centroid),
        sara_rms_deg=found.rms_deg,
        ml_axis=in_thigh.axis,
        ml_point=in_thigh.location,
        centre=axes.T @ (centre - centroid),
    )


def apart(
    line_a: tuple[np.ndarray, np.ndarray], line_b: tuple[np.ndarray, np.ndarray], at: np.ndarray
) -> tuple[float, float]:
    """How far two lines (each ``(unit axis, point)``, mm) are apart: the angle between them (deg),
    and the distance (mm) from line b of line a's point nearest ``at`` (3,)."""
    (axis_a, point_a), (axis_b, point_b) = line_a, line_b
    near_a = nearest_on_line(point_a, axis_a, at)
    return float(line_angle_deg(axis_a, axis_b)), float(
        np.linalg.norm(nearest_on_line(point_b, axis_b, near_a) - near_a)
    )


@dataclass(frozen=True)
class Comparison:
    """SARA against the maximum likelihood, and each one's split-half reproducibility.

    Each figure is ``(deg, mm at the knee centre, mm at the ML's point)`` (:func:`apart`).

    Attributes
    ----------
    lines : Lines
        From all the frames.
    gap : tuple of float
        SARA's axis against the ML's, from all the frames.
    halves : dict of str to tuple of float
        Per method (``"sara"``, ``"maximum_likelihood"``), its axis from the first half of the
        frames against its axis from the second (each half in its own thigh frame).
    within : tuple of tuple of float
        SARA against the ML within the first and within the second half.
    """

    lines: Lines
    gap: tuple[float, float, float]
    halves: dict[str, tuple[float, float, float]]
    within: tuple[tuple[float, float, float], tuple[float, float, float]]

    def margin(self) -> tuple[float, float, float]:
        """The methods' combined error, from their halves: ``hypot(sara, ml) / 2`` per figure.

        Under the skin's motion the error is mostly model error, which no noise model gives; the
        two halves of the trial hold different motions, so their difference measures it. For an
        estimate from all the frames, about half that difference is its error (the halves' errors
        add)."""
        sara_, ml_ = self.halves["sara"], self.halves["maximum_likelihood"]
        return (
            float(np.hypot(sara_[0], ml_[0]) / 2),
            float(np.hypot(sara_[1], ml_[1]) / 2),
            float(np.hypot(sara_[2], ml_[2]) / 2),
        )


def _figures_apart(
    a: tuple[np.ndarray, np.ndarray], b: tuple[np.ndarray, np.ndarray], lines: Lines
) -> tuple[float, float, float]:
    """:func:`apart` of lines a and b at ``lines``' knee centre, and its distance at the ML's point."""
    return (*apart(a, b, lines.centre), apart(a, b, lines.ml_point)[1])


def compare(measurement: hp.Measurement, mechanism: hp.Mechanism, epicondyles: np.ndarray) -> Comparison:
    """SARA and the maximum likelihood on all the frames and on each half (:class:`Comparison`)."""
    every = lines_of(measurement, mechanism, epicondyles, list(range(len(measurement.load_cases))))
    first, second = (
        lines_of(measurement, mechanism, epicondyles, h) for h in halves(len(measurement.load_cases))
    )

    def sara_line(lines: Lines) -> tuple[np.ndarray, np.ndarray]:
        return lines.sara_axis, lines.sara_point

    def ml_line(lines: Lines) -> tuple[np.ndarray, np.ndarray]:
        return lines.ml_axis, lines.ml_point

    return Comparison(
        lines=every,
        gap=_figures_apart(ml_line(every), sara_line(every), every),
        halves={
            "sara": _figures_apart(sara_line(first), sara_line(second), first),
            "maximum_likelihood": _figures_apart(ml_line(first), ml_line(second), first),
        },
        within=(
            _figures_apart(ml_line(first), sara_line(first), first),
            _figures_apart(ml_line(second), sara_line(second), second),
        ),
    )


# ------------------------------------------------------------------------------ the joint type
def type_choice(measurement: hp.Measurement) -> hp.JointResult:
    """The knee with its type chosen from the data among :data:`CANDIDATES` (maximum likelihood)."""
    result = hp.identify(measurement, mechanism_of(TRIAL, CANDIDATES), estimator="maximum_likelihood")
    return next(j for j in result.joints if j.name == TRIAL.joint)


def rotation_spread(measurement: hp.Measurement) -> np.ndarray:
    """(3,) deg: the RMS turn of the shank seen from the thigh along the three principal directions
    of its rotation vectors (plain numpy: the segments' rigid fits), largest first.

    A hinge turns about one direction: its second and third are the rigid fits' noise.
    """
    from scipy.spatial.transform import Rotation

    r_thigh, _ = rigid_poses(segment_points(TRIAL, measurement, "thigh"))
    r_shank, _ = rigid_poses(segment_points(TRIAL, measurement, "shank"))
    relative = Rotation.from_matrix(np.einsum("lji,ljk->lik", r_thigh, r_shank)).as_rotvec()
    return np.degrees(np.linalg.svd(relative, compute_uv=False) / np.sqrt(len(relative)))


def largest_turns(measurement: hp.Measurement) -> list[float]:
    """Per half of the frames, the largest turn (deg) of the shank seen from the thigh away from its
    pose in the trial's first frame (plain numpy: the segments' rigid fits): how far each half
    flexes the knee."""
    r_thigh, _ = rigid_poses(segment_points(TRIAL, measurement, "thigh"))
    r_shank, _ = rigid_poses(segment_points(TRIAL, measurement, "shank"))
    relative = np.einsum("lji,ljk->lik", r_thigh, r_shank)
    cosine = np.clip((np.trace(relative, axis1=1, axis2=2) - 1.0) / 2.0, -1.0, 1.0)
    turns = np.degrees(np.arccos(cosine))
    return [float(turns[half].max()) for half in halves(len(measurement.load_cases))]


def _says_lower_bound(joint: hp.JointResult) -> str:
    return "yes" if any(LOWER_BOUND in note for note in joint.notes) else "no"


# ------------------------------------------------------------------------------ the figures
def main(argv: list[str] | None = None) -> int:
    """``extract ORIGINAL.c3d OUT.csv``, or print the figures (:func:`real_trials.run`)."""
    return run(TRIAL, figures, __doc__.splitlines()[0], argv)


def figures(path: Path) -> list[str]:
    """The lines the script prints (the section of ``docs/validation.md`` quotes them)."""
    measurement, mechanism = load(TRIAL, path)
    ml = hp.identify(measurement, mechanism, estimator="maximum_likelihood")
    joint = next(j for j in ml.joints if j.name == TRIAL.joint)
    lines = _reference_lines(measurement, mechanism, joint)
    lines += _sara_lines(compare(measurement, mechanism, landmarks(TRIAL, path)), largest_turns(measurement))
    lines.append(model_test_line(ml, joint))
    lines.append(f'  the revolute\'s notes say "{LOWER_BOUND}": {_says_lower_bound(joint)}')
    lines += _screening_lines(ml)
    lines += _type_lines(type_choice(measurement), rotation_spread(measurement))
    return lines


def _reference_lines(
    measurement: hp.Measurement, mechanism: hp.Mechanism, joint: hp.JointResult
) -> list[str]:
    """How far the axis turns and its point moves in each part's frame with the reference frame,
    beside each run's own 95% claims and the maximum likelihood's 1-sigma (``joint``)."""
    assert joint.axis_sigma_deg is not None
    sigma_mm = in_part_sigma(joint)
    sigma_deg = joint.axis_sigma_deg
    lines = [
        f"{len(measurement.load_cases)} frames (every {TRIAL.every}th of {TRIAL.n_frames}), "
        f"{len(TRIAL.references)} reference frames: the largest turn of the knee axis and move of its "
        "point in each part's frame",
    ]
    for estimator, runs in reference_moves(TRIAL, measurement, mechanism).items():
        assert runs.axes is not None and runs.cone_95_deg is not None
        turn, move = largest_turn(runs.axes), largest_move(runs.locations)
        in_sigma = f"{turn.max() / sigma_deg:5.2g} and {move.max() / sigma_mm.max():5.2g} sigma"
        lines.append(
            f"  {estimator:<20} thigh {turn[0]:6.3g} deg {move[0]:6.3g} mm, shank {turn[1]:6.3g} deg "
            f"{move[1]:6.3g} mm ({in_sigma}); its 95% cone {runs.cone_95_deg.min():.2g} to "
            f"{runs.cone_95_deg.max():.2g} deg, radius {runs.region_95_mm.min():.2g} to "
            f"{runs.region_95_mm.max():.2g} mm"
        )
    lines.append(
        f"  maximum likelihood 1-sigma: axis {sigma_deg:.3g} deg; point (largest): "
        f"thigh {sigma_mm[0]:.3g} mm, shank {sigma_mm[1]:.3g} mm"
    )
    return lines


def _screening_lines(result: hp.Result) -> list[str]:
    """The marks the screening left out of the fits (:attr:`hardpoints.Result.outliers`), per mark."""
    marks = sorted({(o["part"], o["mark"]) for o in result.outliers})
    lines = []
    for part, mark in marks:
        offsets = [o["offset_mm"] for o in result.outliers if (o["part"], o["mark"]) == (part, mark)]
        lines.append(
            f"screening: {part} {mark} left out of {len(offsets)} load cases ({min(offsets):.3g} to "
            f"{max(offsets):.3g} mm off where the part's other marks put it); "
            "SARA uses every marker as measured"
        )
    return lines


def _apart_text(figures: tuple[float, float, float]) -> str:
    """``(deg, mm at the knee centre, mm at the ML's point)`` as printed."""
    return f"{figures[0]:.3g} deg {figures[1]:.3g} mm ({figures[2]:.3g} mm)"


def _sara_lines(c: Comparison, turns_deg: list[float]) -> list[str]:
    """SARA against the maximum likelihood, and both methods' split halves (``turns_deg``: each
    half's :func:`largest_turns`)."""
    along = float(np.dot(c.lines.ml_point - c.lines.centre, c.lines.ml_axis))
    margin = c.margin()
    return [
        f"SARA (numpy): the two images of its axis {c.lines.sara_rms_deg:.3g} deg RMS apart; in the "
        f"thigh's frame its axis {c.gap[0]:.3g} deg from the ML axis, {c.gap[1]:.3g} mm from it at the "
        f"knee centre ({c.gap[2]:.3g} mm at the ML's point, {abs(along):.3g} mm along the axis from the "
        "centre)",
        "split halves, apart at the knee centre (at the ML's point): "
        f"SARA {_apart_text(c.halves['sara'])}, ML {_apart_text(c.halves['maximum_likelihood'])}; "
        f"the methods' combined error about {margin[0]:.3g} deg, {margin[1]:.3g} mm ({margin[2]:.3g} mm)",
        "  SARA against the ML within each half: " + ", ".join(_apart_text(w) for w in c.within),
        f"  the halves flex the knee up to {turns_deg[0]:.3g} and {turns_deg[1]:.3g} deg (numpy)",
    ]


def _type_lines(joint: hp.JointResult, spread_deg: np.ndarray) -> list[str]:
    """The joint type chosen from the data: each candidate's verdict, the chosen one's model test;
    beside it the relative rotations' own spread (:func:`rotation_spread`)."""
    selection, test = joint.type_selection, joint.model_test
    assert selection is not None and test is not None
    lines = [
        f"type from the data (each test at {selection.false_alarm:g}): {selection.chosen}; the rotations "
        f"of the shank seen from the thigh span {selection.rotation_directions} directions beyond the noise "
        f"(numpy: RMS turns {spread_deg[0]:.3g}, {spread_deg[1]:.3g} and {spread_deg[2]:.3g} deg along "
        "their principal directions)"
    ]
    for candidate in selection.candidates:
        verdict = "rejected" if candidate.rejected else "not rejected"
        if candidate.type == selection.chosen:
            verdict = "chosen"
        lines.append(
            f"  {candidate.type:<12} {verdict:<12} p {quote_p(candidate.p_value)}, "
            f"rms residual {candidate.rms_residual_mm:.3g} mm"
        )
    verdict = "rejected" if test.rejected else "not rejected"
    lines.append(
        f"  {selection.chosen}'s model test ({test.distribution}, {test.dof} dof): "
        f"p {quote_p(test.p_value)}, {verdict} at {test.false_alarm:g}; "
        f'its notes say "{LOWER_BOUND}": {_says_lower_bound(joint)}'
    )
    return lines


if __name__ == "__main__":
    raise SystemExit(main())
