"""What the public real-data trials share: biobuddy's functional trials (skin markers, MIT licence).

``validation/real_hip.py`` (a spherical hip) and ``validation/real_knee.py`` (a revolute knee) each
declare their :class:`Trial` and compute their own second method; this module holds the rest:

- :func:`extract`, :func:`find_extract`, :func:`load`, :func:`landmarks`: the original C3D to a
  hardpoints CSV (one load case a frame, the markers of the trial's two segments, and landmark
  markers that are no segment's), where that extract is, the measurement and one-joint mechanism
  read from it, and the landmarks;
- :func:`rigid_poses`, :func:`rigid_misfit`: least-squares (Kabsch) poses of one segment from its
  markers, for the methods written in plain numpy and for carrying a closed-form joint into a fixed
  frame, and their residual (a plain estimate of the markers' non-rigidity);
- :func:`in_frames`, :func:`reference_moves`, :func:`largest_move`, :func:`largest_turn`: the joint
  in each part's frame for several reference frames, and how far it moves and turns with them;
- :func:`halves`, :func:`part_of`: the split-half comparison's two halves of the frames;
- :func:`run`: the command line both scripts have (``extract ORIGINAL.c3d OUT.csv``, or print the
  figures).

The extracts are not in this tree: data brought in from another repository may only be kept in the
project's ``shared/`` folder. :func:`find_extract` looks for an extract at ``$HARDPOINTS_REALDATA``
(a folder holding the extracts, or one extract file, by its name), then ``tests/fixtures/realdata/``,
then ``shared/realdata/`` beside the work tree (``tests/fixtures/realdata/README.md`` says how to
make each one).
"""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

import hardpoints as hp

ROOT = Path(__file__).resolve().parents[1]

#: The extract's part that holds a trial's landmarks (:attr:`Trial.landmarks`): no joint's part.
LANDMARKS = "landmarks"

#: Half-angle (in 1-sigma of the larger tilt) of a 95% cone, two tilts: sqrt(chi2_2(0.95)).
CONE_95 = float(np.sqrt(-2.0 * np.log(0.05)))


@dataclass(frozen=True)
class Trial:
    """One functional trial of biobuddy, and how the scripts use it.

    Attributes
    ----------
    name : str
        The mechanism's name (``"right hip"``).
    original : str
        The C3D's path in pyomeca/biobuddy.
    extract : str
        File name of the extract.
    segments : dict of str to tuple of str
        The two parts (S1 first) and their markers, in the order the extract writes them.
    frames : slice
        Frames of the original kept (0-based, end excluded). Load case ``k`` of the extract is the
        original's frame ``k`` counted from 1.
    every : int
        Every how many frames of the extract are used (smooth 100 Hz data: neighbours carry no new
        motion).
    references : tuple of str
        The reference frames tried (load-case labels, among those used).
    joint, joint_type : str
        The joint's name and type.
    landmarks : tuple of str
        Markers written to the extract as the part :data:`LANDMARKS` but not used as marks of a
        part (:func:`load` leaves them out; :func:`landmarks` reads them).
    """

    name: str
    original: str
    extract: str
    segments: dict[str, tuple[str, ...]]
    frames: slice
    every: int
    references: tuple[str, ...]
    joint: str
    joint_type: str
    landmarks: tuple[str, ...] = ()

    @property
    def parts(self) -> tuple[str, str]:
        """``(S1, S2)``."""
        first, second = self.segments
        return first, second

    @property
    def n_frames(self) -> int:
        """Frames in the extract."""
        return self.frames.stop - self.frames.start


# ------------------------------------------------------------------------------ the extract
def extract(trial: Trial, original: Path, out: Path) -> int:
    """Write the extract of ``original`` (the biobuddy C3D) to ``out``; returns the rows written.

    Load cases are labelled by their frame number in the original, counted from 1; a marker sample
    the tracker did not see (a negative residual or NaN) is left out, so the row is missing there.
    """
    import ezc3d

    c3d = ezc3d.c3d(str(original))
    labels = list(c3d["parameters"]["POINT"]["LABELS"]["value"])
    unit = c3d["parameters"]["POINT"]["UNITS"]["value"][0].strip().lower()
    scale = {"mm": 1.0, "cm": 10.0, "m": 1000.0}[unit]
    points = c3d["data"]["points"][:3, :, trial.frames] * scale  # (3, markers, frames)
    residual = c3d["data"]["meta_points"]["residuals"][0, :, trial.frames]
    rows = ["load_case,part,mark,x,y,z"]
    groups = {**trial.segments, **({LANDMARKS: trial.landmarks} if trial.landmarks else {})}
    for frame in range(points.shape[2]):
        label = trial.frames.start + frame + 1
        for part, markers in groups.items():
            for marker in markers:
                k = labels.index(marker)
                xyz = points[:, k, frame]
                if residual[k, frame] < 0 or not np.isfinite(xyz).all():
                    continue
                rows.append(f"{label},{part},{marker},{xyz[0]:.4f},{xyz[1]:.4f},{xyz[2]:.4f}")
    out.write_text("\n".join(rows) + "\n")
    return len(rows) - 1


def find_extract(trial: Trial) -> Path | None:
    """Where ``trial``'s extract is: ``$HARDPOINTS_REALDATA`` (a folder holding it, or the extract
    file itself, by its name), then ``tests/fixtures/realdata/``, then ``shared/realdata/`` beside
    the work tree; None if nowhere."""
    candidates = []
    if os.environ.get("HARDPOINTS_REALDATA"):
        given = Path(os.environ["HARDPOINTS_REALDATA"])
        candidates.append(given.parent / trial.extract if given.suffix == ".csv" else given / trial.extract)
    candidates += [
        ROOT / "tests" / "fixtures" / "realdata" / trial.extract,
        ROOT.parent / "shared" / "realdata" / trial.extract,
    ]
    return next((path for path in candidates if path.is_file()), None)


def _every(trial: Trial, path: Path) -> hp.Measurement:
    """The extract, every :attr:`Trial.every`-th frame, all its parts."""
    full = hp.read_measurement(path)
    keep = list(range(0, len(full.load_cases), trial.every))
    return hp.Measurement(
        full.points[keep],
        tuple(full.load_cases[k] for k in keep),
        full.parts,
        full.marks,
        source=str(path),
    )


def load(trial: Trial, path: Path) -> tuple[hp.Measurement, hp.Mechanism]:
    """The extract, every :attr:`Trial.every`-th frame, its two segments (not its landmarks), and
    the trial's one-joint mechanism."""
    every = _every(trial, path)
    keep = [every.part_index(part) for part in trial.parts]
    if keep != list(range(len(every.parts))):
        every = hp.Measurement(
            every.points[:, keep],
            every.load_cases,
            tuple(every.parts[k] for k in keep),
            tuple(every.marks[k] for k in keep),
            source=every.source,
        )
    return every, mechanism_of(trial, trial.joint_type)


def landmarks(trial: Trial, path: Path) -> np.ndarray:
    """(L, K, 3) mm: the trial's landmarks (:attr:`Trial.landmarks`, in that order) in the frames
    :func:`load` keeps."""
    every = _every(trial, path)
    k = every.part_index(LANDMARKS)
    order = [every.marks[k].index(name) for name in trial.landmarks]
    return every.points[:, k, order]


def mechanism_of(trial: Trial, joint_type: str | list[str]) -> hp.Mechanism:
    """The one-joint mechanism of ``trial`` with the joint of ``joint_type`` (a type, ``"auto"`` or
    a list of candidates)."""
    joint = {"name": trial.joint, "type": joint_type, "parts": list(trial.parts)}
    return hp.Mechanism.from_dict({"name": trial.name, "joints": [joint]})


def segment_points(trial: Trial, measurement: hp.Measurement, part: str) -> np.ndarray:
    """(L, M, 3) mm: the markers of ``part`` in every load case, as measured (the extract has no gap)."""
    return measurement.points[:, measurement.part_index(part), : len(trial.segments[part])]


def part_of(measurement: hp.Measurement, indices: list[int]) -> hp.Measurement:
    """The load cases ``indices`` of ``measurement`` (the first of them its reference)."""
    return hp.Measurement(
        measurement.points[indices],
        tuple(measurement.load_cases[k] for k in indices),
        measurement.parts,
        measurement.marks,
    )


def halves(n: int) -> list[list[int]]:
    """The first and the second half of ``n`` load cases (indices)."""
    return [list(range(0, n // 2)), list(range(n // 2, n))]


# ------------------------------------------------------------------------------ rigid poses
def rigid_poses(points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Least-squares rigid poses of one segment (Kabsch), each frame against the first.

    Parameters
    ----------
    points : ndarray, shape (L, M, 3), mm
        The segment's markers in every frame (no NaN).

    Returns
    -------
    rotations : ndarray, shape (L, 3, 3)
    translations : ndarray, shape (L, 3), mm
        ``points[l] ~ shape @ rotations[l].T + translations[l]``, ``shape`` the markers of the first
        frame about their centroid (``translations`` are the frames' centroids).
    """
    shape = points[0] - points[0].mean(axis=0)
    centroids = points.mean(axis=1)
    h = np.einsum("mi,lmj->lij", shape, points - centroids[:, None])
    u, _, vt = np.linalg.svd(h)
    d = np.sign(np.linalg.det(np.einsum("lij,ljk->lik", u, vt)))
    fix = np.ones((len(points), 3))
    fix[:, 2] = d
    rotations = np.einsum("lji,lj,lkj->lik", vt, fix, u)
    return rotations, centroids


def rigid_misfit(points: np.ndarray) -> tuple[float, int]:
    """Sum of squared residuals (mm^2) and degrees of freedom of one segment's rigid fits.

    Each frame against the mean shape (after one alignment onto the first frame): 6 pose unknowns a
    frame and ``3M - 6`` for the shape.

    Parameters
    ----------
    points : ndarray, shape (L, M, 3), mm
        The segment's markers in every frame (no NaN).
    """
    rotations, translations = rigid_poses(points)
    shape = np.einsum("lji,lmj->lmi", rotations, points - translations[:, None]).mean(axis=0)
    rotations, translations = rigid_poses(np.concatenate([shape[None], points]))
    rotations, translations = rotations[1:], translations[1:]
    fitted = np.einsum("lij,mj->lmi", rotations, shape - shape.mean(axis=0)) + translations[:, None]
    n_frames, n_marks, _ = points.shape
    dof = 3 * n_marks * n_frames - 6 * n_frames - (3 * n_marks - 6)
    return float(np.sum((points - fitted) ** 2)), dof


def nearest_on_line(point: np.ndarray, axis: np.ndarray, target: np.ndarray) -> np.ndarray:
    """(3,) mm: the point of the line through ``point`` along the unit ``axis`` nearest ``target``."""
    return point + np.dot(target - point, axis) * axis


# ------------------------------------------------------------------------------ reference frames
@dataclass(frozen=True)
class Runs:
    """One estimator's joint over the reference frames tried.

    Attributes
    ----------
    locations : ndarray, shape (R, 2, 3), mm
        The joint's point in S1's and in S2's frame, per reference (for an axis: its point nearest
        S1's centroid, see :func:`in_frames`).
    axes : ndarray, shape (R, 2, 3), or None
        The unit axis in both frames; None for a joint without one.
    cone_95_deg : ndarray, shape (R,), or None
        Each run's own 95% cone of the axis (:attr:`hardpoints.JointResult.axis_error_95_deg`).
    region_95_mm : ndarray, shape (R,)
        Each run's own 95% radius of its location (:attr:`hardpoints.JointResult.error_95_mm`).
    """

    locations: np.ndarray
    axes: np.ndarray | None
    cone_95_deg: np.ndarray | None
    region_95_mm: np.ndarray


def in_frames(
    trial: Trial, result: hp.Result, measurement: hp.Measurement, common: hp.Measurement
) -> tuple[np.ndarray, np.ndarray | None]:
    """The joint in S1's and in S2's own frame: (2, 3) mm points, and (2, 3) unit axes or None.

    The maximum likelihood: its :attr:`hardpoints.JointResult.in_part_frames` (for an axis, the
    point of the axis nearest S1's centroid, seen in both frames). The closed form takes each part's
    marks in the reference frame as exact, so its joint is carried into one fixed frame per part:
    the rigid (Kabsch) fit of the part's marks in the reference frame onto its marks in the first
    frame of ``common`` (the same data, whatever the reference); an axis's point is first moved
    along it to the point nearest S1's marks' centroid in the reference frame, as the maximum
    likelihood's is. A principal-axes frame of the raw reference marks would not do here: the
    pelvis's four markers are close to symmetric, and the sign of an axis
    (:func:`hardpoints.likelihood.part_frame`) flips with the skin's motion from frame to frame.
    """
    joint = next(j for j in result.joints if j.name == trial.joint)
    if joint.in_part_frames is not None:
        points = np.array([joint.in_part_frames[k].location for k in range(2)])
        if joint.axis is None:
            return points, None
        return points, np.array([joint.in_part_frames[k].axis for k in range(2)])
    reference = measurement.reference_index
    location = joint.location
    assert location is not None, "a joint with a location (not a prismatic one)"
    if joint.axis is not None:
        centroid_1 = segment_points(trial, measurement, trial.parts[0])[reference].mean(axis=0)
        location = nearest_on_line(location, joint.axis, centroid_1)
    locations: list[np.ndarray] = []
    axes: list[np.ndarray] = []
    for part in joint.parts:
        marks = np.stack(
            [segment_points(trial, common, part)[0], segment_points(trial, measurement, part)[reference]]
        )
        rotations, centroids = rigid_poses(marks)
        # reference = R @ (first - c0) + c_ref: back to the first frame's coordinates.
        locations.append(rotations[1].T @ (location - centroids[1]) + centroids[0])
        if joint.axis is not None:
            axes.append(rotations[1].T @ joint.axis)
    return np.array(locations), (np.array(axes) if axes else None)


def reference_moves(trial: Trial, measurement: hp.Measurement, mechanism: hp.Mechanism) -> dict[str, Runs]:
    """Per estimator, the joint in both parts' frames for each of :attr:`Trial.references`."""
    moves = {}
    for estimator in hp.result.ESTIMATORS:
        locations, axes, cones, regions = [], [], [], []
        for reference in trial.references:
            m = measurement.with_reference(reference)
            result = hp.identify(m, mechanism, estimator=estimator)
            location, axis = in_frames(trial, result, m, measurement)
            joint = next(j for j in result.joints if j.name == trial.joint)
            locations.append(location)
            axes.append(axis)
            cones.append(joint.axis_error_95_deg)
            regions.append(joint.error_95_mm)
        has_axis = axes[0] is not None
        moves[estimator] = Runs(
            np.array(locations),
            np.array(axes) if has_axis else None,
            np.array(cones, dtype=float) if has_axis else None,
            np.array(regions, dtype=float),
        )
    return moves


def in_part_sigma(joint: hp.JointResult) -> np.ndarray:
    """(2,) mm: the maximum likelihood's largest 1-sigma of the joint's point in S1's and in S2's
    frame (:attr:`hardpoints.JointResult.in_part_frames`)."""
    assert joint.in_part_frames is not None, "the parts' frames need the maximum likelihood"
    sigmas = [part.sigma_mm for part in joint.in_part_frames]
    assert all(sigma is not None for sigma in sigmas)
    return np.array([sigma[0] for sigma in sigmas if sigma is not None])


def largest_move(runs: np.ndarray) -> np.ndarray:
    """(2,) mm: per part, the largest distance between two runs' points (``runs`` (R, 2, 3))."""
    return np.max(np.linalg.norm(runs[:, None] - runs[None], axis=-1), axis=(0, 1))


def line_angle_deg(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Angle (deg) between the lines along unit vectors ``a`` and ``b`` (..., 3): 0 to 90."""
    cosine = np.clip(np.abs(np.sum(a * b, axis=-1)), 0.0, 1.0)
    return np.degrees(np.arccos(cosine))


def largest_turn(axes: np.ndarray) -> np.ndarray:
    """(2,) deg: per part, the largest angle between two runs' axes (``axes`` (R, 2, 3), unit)."""
    return np.max(line_angle_deg(axes[:, None], axes[None]), axis=(0, 1))


# ------------------------------------------------------------------------------ printing
def quote_p(p_value: float) -> str:
    """A p-value as quoted: its order only below 1e-10 (its digits there change with the last ulps)."""
    return "< 1e-10" if p_value < 1e-10 else f"= {p_value:.2g}"


def model_test_line(result: hp.Result, joint: hp.JointResult) -> str:
    """The line of the figures about the joint's model test and the noise estimate."""
    test = joint.model_test
    assert test is not None, "the model test needs the maximum likelihood"
    return (
        f"model test ({test.distribution}, {test.dof} dof): p {quote_p(test.p_value)}, "
        f"{'rejected' if test.rejected else 'not rejected'} at {test.false_alarm:g}; "
        f"noise estimate {result.noise_mm:.3g} mm ({result.noise_source})"
    )


def run(
    trial: Trial, figures: Callable[[Path], list[str]], description: str, argv: list[str] | None = None
) -> int:
    """The command line of a trial's script: ``extract ORIGINAL.c3d OUT.csv``, or print the figures
    (``--data EXTRACT.csv``, else :func:`find_extract`)."""
    argv = sys.argv[1:] if argv is None else argv
    if argv and argv[0] == "extract":
        rows = extract(trial, Path(argv[1]), Path(argv[2]))
        print(f"{rows} rows written to {argv[2]}")
        return 0
    parser = argparse.ArgumentParser(description=description)
    parser.add_argument("--data", type=Path, default=None, help="the extract (default: find_extract())")
    args = parser.parse_args(argv)
    path = args.data or find_extract(trial)
    if path is None:
        print("the extract was not found: make it with 'extract' (see tests/fixtures/realdata/README.md)")
        return 1
    for line in figures(path):
        print(line)
    return 0
