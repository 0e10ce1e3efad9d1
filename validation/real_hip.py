"""hardpoints on public real data: a hip functional calibration trial (skin markers).

    python validation/real_hip.py extract ORIGINAL.c3d OUT.csv   # make the extract
    python validation/real_hip.py [--data EXTRACT.csv]            # print the figures

The trial is ``examples/data/functional_trials/right_hip.c3d`` of pyomeca/biobuddy (MIT licence;
see ``tests/fixtures/realdata/README.md`` for the source, commit and attribution): a subject moves
the right thigh about the hip, filmed at 100 Hz. The extract keeps the frames biobuddy's own
SCoRE example uses (the first 499: the example says marker labels swap after frame 500) and the
markers of the two segments it uses: the pelvis (RASIS, LASIS, LPSIS, RPSIS) and the right thigh
(RLFE, RMFE, RTHI1, RTHI2, RTHI3), as a hardpoints CSV (``load_case,part,mark,x,y,z``, mm).

The extract is not in this tree: data brought in from another repository may only be kept in the
project's ``shared/`` folder. :func:`find_extract` looks for it at ``$HARDPOINTS_REALDATA``, then
``tests/fixtures/realdata/``, then ``shared/realdata/`` beside the work tree.

Figures (every ``EVERY``-th frame, to keep it fast):

- the hip centre in the pelvis's and in the thigh's own frame (:func:`hardpoints.likelihood.part_frame`)
  by the closed form and by the maximum likelihood, with the reference frame set to each of
  ``REFERENCES``: the largest move of each, in mm and in the maximum likelihood's 1-sigma;
- SCoRE (Ehrig et al. 2006), written here in plain numpy: the point fixed in both segments, from
  the segments' poses fitted to their marks in every frame; its distance from the ML centre;
- the model test and the noise estimate of the maximum likelihood.
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

import numpy as np

import hardpoints as hp

ROOT = Path(__file__).resolve().parents[1]
#: File name of the extract.
EXTRACT = "biobuddy_right_hip.csv"
#: The markers of each segment, as biobuddy's SCoRE example groups them.
SEGMENTS = {
    "pelvis": ("RASIS", "LASIS", "LPSIS", "RPSIS"),
    "thigh": ("RLFE", "RMFE", "RTHI1", "RTHI2", "RTHI3"),
}
#: Frames kept from the original (0-based, end excluded): biobuddy's ``first_frame=1, last_frame=499``.
FRAMES = slice(0, 499)
#: Every how many frames of the extract are used (smooth 100 Hz data: neighbours carry no new motion).
EVERY = 5
#: Reference frames tried (load-case labels of the extract, among those used).
REFERENCES = ("1", "101", "201", "301", "401", "496")
JOINT = "hip"


# ------------------------------------------------------------------------------ the extract
def extract(original: Path, out: Path) -> int:
    """Write the extract of ``original`` (the biobuddy C3D) to ``out``; returns the rows written.

    Load cases are labelled 1, 2, ... in frame order; a marker sample the tracker did not see (a
    negative residual or NaN) is left out, so the row is missing there.
    """
    import ezc3d

    c3d = ezc3d.c3d(str(original))
    labels = list(c3d["parameters"]["POINT"]["LABELS"]["value"])
    unit = c3d["parameters"]["POINT"]["UNITS"]["value"][0].strip().lower()
    scale = {"mm": 1.0, "cm": 10.0, "m": 1000.0}[unit]
    points = c3d["data"]["points"][:3, :, FRAMES] * scale  # (3, markers, frames)
    residual = c3d["data"]["meta_points"]["residuals"][0, :, FRAMES]
    rows = ["load_case,part,mark,x,y,z"]
    for frame in range(points.shape[2]):
        for part, markers in SEGMENTS.items():
            for marker in markers:
                k = labels.index(marker)
                xyz = points[:, k, frame]
                if residual[k, frame] < 0 or not np.isfinite(xyz).all():
                    continue
                rows.append(f"{frame + 1},{part},{marker},{xyz[0]:.4f},{xyz[1]:.4f},{xyz[2]:.4f}")
    out.write_text("\n".join(rows) + "\n")
    return len(rows) - 1


def find_extract() -> Path | None:
    """Where the extract is: ``$HARDPOINTS_REALDATA`` (a file or a folder), then
    ``tests/fixtures/realdata/``, then ``shared/realdata/`` beside the work tree; None if nowhere."""
    candidates = []
    if os.environ.get("HARDPOINTS_REALDATA"):
        given = Path(os.environ["HARDPOINTS_REALDATA"])
        candidates.append(given if given.suffix == ".csv" else given / EXTRACT)
    candidates += [
        ROOT / "tests" / "fixtures" / "realdata" / EXTRACT,
        ROOT.parent / "shared" / "realdata" / EXTRACT,
    ]
    return next((path for path in candidates if path.is_file()), None)


def load(path: Path) -> tuple[hp.Measurement, hp.Mechanism]:
    """The extract, every :data:`EVERY`-th frame, and the one-joint mechanism (a spherical hip)."""
    full = hp.read_measurement(path)
    keep = list(range(0, len(full.load_cases), EVERY))
    measurement = hp.Measurement(
        full.points[keep],
        [full.load_cases[k] for k in keep],
        full.parts,
        full.marks,
        source=str(path),
    )
    mechanism = hp.Mechanism.from_dict(
        {"name": "right hip", "joints": [{"name": JOINT, "type": "spherical", "parts": ["pelvis", "thigh"]}]}
    )
    return measurement, mechanism


# ------------------------------------------------------------------------------ SCoRE
def rigid_poses(points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Least-squares rigid poses of one segment (Kabsch), each frame against the mean shape.

    Parameters
    ----------
    points : ndarray, shape (L, M, 3), mm
        The segment's markers in every frame (no NaN).

    Returns
    -------
    rotations : ndarray, shape (L, 3, 3)
    translations : ndarray, shape (L, 3), mm
        ``points[l] ~ shape @ rotations[l].T + translations[l]``, ``shape`` the markers of the first
        frame about their centroid.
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


def score(points_1: np.ndarray, points_2: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
    """SCoRE (Ehrig et al. 2006): the point fixed in both segments, by linear least squares.

    Solves ``R1[l] c1 + t1[l] = R2[l] c2 + t2[l]`` for every frame ``l`` for ``c1`` (in segment 1's
    shape frame) and ``c2`` (in segment 2's).

    Parameters
    ----------
    points_1, points_2 : ndarray, shape (L, M1, 3) and (L, M2, 3), mm

    Returns
    -------
    centres : ndarray, shape (L, 3), mm
        The centre in the global frame of each frame: the mean of its two images.
    c1 : ndarray, shape (3,), mm
    rms_mm : float
        RMS over the frames of the distance between the two images of the centre.
    """
    r1, t1 = rigid_poses(points_1)
    r2, t2 = rigid_poses(points_2)
    a = np.concatenate([r1, -r2], axis=2).reshape(-1, 6)
    b = (t2 - t1).reshape(-1)
    solution = np.linalg.lstsq(a, b, rcond=None)[0]
    c1, c2 = solution[:3], solution[3:]
    image_1 = np.einsum("lij,j->li", r1, c1) + t1
    image_2 = np.einsum("lij,j->li", r2, c2) + t2
    rms = float(np.sqrt(np.mean(np.sum((image_1 - image_2) ** 2, axis=1))))
    return 0.5 * (image_1 + image_2), c1, rms


def score_gap(measurement: hp.Measurement, joint: hp.JointResult) -> tuple[float, float]:
    """How far SCoRE's centre is from the maximum likelihood's, and SCoRE's own misfit (mm).

    Both in the reference frame's coordinates (``measurement``'s reference must be its first
    frame): SCoRE's centre as the pelvis carries it there (its rigid fit to the pelvis's marks in
    that frame), the maximum likelihood's :attr:`hardpoints.JointResult.location`.
    """
    if measurement.reference_index != 0:
        raise ValueError("score_gap compares in the first frame: make it the reference")
    pelvis = measurement.points[:, measurement.part_index("pelvis"), : len(SEGMENTS["pelvis"])]
    thigh = measurement.points[:, measurement.part_index("thigh"), : len(SEGMENTS["thigh"])]
    _, c1, rms = score(pelvis, thigh)
    r1, t1 = rigid_poses(pelvis)
    in_reference = r1[0] @ c1 + t1[0]
    return float(np.linalg.norm(in_reference - joint.location)), rms


def split_half(measurement: hp.Measurement, mechanism: hp.Mechanism) -> dict[str, float]:
    """Per method, the distance (mm) between its centres from the first and the second half of the
    frames, both carried by the pelvis into the first frame: how well each reproduces itself.

    Under the skin's motion the error is mostly model error, which no noise model gives; the two
    halves of the trial hold different motions, so their difference measures it. For an estimate
    from all the frames, about half that difference is its error (the halves' errors add).
    """
    n = len(measurement.load_cases)
    halves = [list(range(0, n // 2)), list(range(n // 2, n))]
    pelvis = measurement.points[:, measurement.part_index("pelvis"), : len(SEGMENTS["pelvis"])]
    thigh = measurement.points[:, measurement.part_index("thigh"), : len(SEGMENTS["thigh"])]
    r1, t1 = rigid_poses(pelvis)  # every frame against the first frame's pelvis
    score_centres, ml_centres = [], []
    for half in halves:
        _, c1, _ = score(pelvis[half], thigh[half])  # in the shape frame of the half's first frame
        first = half[0]
        score_centres.append(r1[0] @ (r1[first].T @ c1) + t1[0])  # c1 + t1[first] in that frame
        part = hp.Measurement(
            measurement.points[half],
            [measurement.load_cases[k] for k in half],
            measurement.parts,
            measurement.marks,
        )
        location = hp.identify(part, mechanism, estimator="maximum_likelihood").joints[0].location
        # the half's reference is its first frame: carried by the pelvis's fit from there to frame 0
        ml_centres.append(r1[0] @ (r1[first].T @ (location - t1[first])) + t1[0])
    return {
        "score": float(np.linalg.norm(score_centres[0] - score_centres[1])),
        "maximum_likelihood": float(np.linalg.norm(ml_centres[0] - ml_centres[1])),
    }


# ------------------------------------------------------------------------------ the figures
def in_frames(result: hp.Result, measurement: hp.Measurement, common: hp.Measurement) -> np.ndarray:
    """(2, 3) mm: the hip centre in the pelvis's and in the thigh's own frame.

    The maximum likelihood: its :attr:`hardpoints.JointResult.in_part_frames`. The closed form takes
    each part's marks in the reference frame as exact, so its centre is carried into one fixed
    frame per part: the rigid (Kabsch) fit of the part's marks in the reference frame onto its marks
    in the first frame of ``common`` (the same data, whatever the reference). A principal-axes frame
    of the raw reference marks would not do here: the pelvis's four markers are close to
    symmetric, and the sign of an axis (:func:`hardpoints.likelihood.part_frame`) flips with the
    skin's motion from frame to frame.
    """
    joint = next(j for j in result.joints if j.name == JOINT)
    if joint.in_part_frames is not None:
        return np.array([joint.in_part_frames[k].location for k in range(2)])
    out = []
    for part in joint.parts:
        k = measurement.part_index(part)
        n = len(SEGMENTS[part])
        marks = np.stack([common.points[0, k, :n], measurement.points[measurement.reference_index, k, :n]])
        rotations, centroids = rigid_poses(marks)
        # reference = R @ (first - c0) + c_ref: back to the first frame's coordinates.
        out.append(rotations[1].T @ (joint.location - centroids[1]) + centroids[0])
    return np.array(out)


def reference_moves(measurement: hp.Measurement, mechanism: hp.Mechanism) -> dict[str, np.ndarray]:
    """Per estimator, (references, 2, 3) mm: the centre in both parts' frames for each reference."""
    moves = {}
    for estimator in hp.result.ESTIMATORS:
        runs = []
        for reference in REFERENCES:
            m = measurement.with_reference(reference)
            runs.append(in_frames(hp.identify(m, mechanism, estimator=estimator), m, measurement))
        moves[estimator] = np.array(runs)
    return moves


def largest_move(runs: np.ndarray) -> np.ndarray:
    """(2,) mm: per part, the largest distance between two runs' centres."""
    return np.max(np.linalg.norm(runs[:, None] - runs[None], axis=-1), axis=(0, 1))


def _p(p_value: float) -> str:
    """A p-value as quoted: its order only below 1e-10 (its digits there change with the last ulps)."""
    return "< 1e-10" if p_value < 1e-10 else f"= {p_value:.2g}"


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if argv and argv[0] == "extract":
        rows = extract(Path(argv[1]), Path(argv[2]))
        print(f"{rows} rows written to {argv[2]}")
        return 0
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", type=Path, default=None, help="the extract (default: find_extract())")
    args = parser.parse_args(argv)
    path = args.data or find_extract()
    if path is None:
        print("the extract was not found: make it with 'extract' (see tests/fixtures/realdata/README.md)")
        return 1
    for line in figures(path):
        print(line)
    return 0


def figures(path: Path) -> list[str]:
    """The lines the script prints (the section of ``docs/validation.md`` quotes them)."""
    measurement, mechanism = load(path)
    ml = hp.identify(measurement, mechanism, estimator="maximum_likelihood")
    joint = next(j for j in ml.joints if j.name == JOINT)
    sigma = np.array([p.sigma_mm[0] for p in joint.in_part_frames])
    moves = reference_moves(measurement, mechanism)
    lines = [
        f"{len(measurement.load_cases)} frames (every {EVERY}th of 499), {len(REFERENCES)} reference frames:"
        " the largest move of the hip centre in each part's frame",
    ]
    for estimator, runs in moves.items():
        move = largest_move(runs)
        lines.append(
            f"  {estimator:<20} pelvis {move[0]:7.3g} mm ({move[0] / sigma[0]:6.2g} sigma), "
            f"thigh {move[1]:7.3g} mm ({move[1] / sigma[1]:6.2g} sigma)"
        )
    lines.append(f"  maximum likelihood 1-sigma (largest): pelvis {sigma[0]:.3g} mm, thigh {sigma[1]:.3g} mm")
    gap, rms = score_gap(measurement, joint)
    lines.append(
        f"SCoRE (numpy): the two images of its centre {rms:.3g} mm RMS apart; its pelvis image "
        f"{gap:.3g} mm from the ML centre in the reference frame"
    )
    halves = split_half(measurement, mechanism)
    margin = float(np.hypot(halves["score"], halves["maximum_likelihood"]) / 2)
    lines.append(
        f"split halves: SCoRE {halves['score']:.3g} mm, ML {halves['maximum_likelihood']:.3g} mm apart; "
        f"the methods' combined error about {margin:.3g} mm"
    )
    test = joint.model_test
    lines.append(
        f"model test ({test.distribution}, {test.dof} dof): p {_p(test.p_value)}, "
        f"{'rejected' if test.rejected else 'not rejected'} at {test.false_alarm:g}; "
        f"noise estimate {ml.noise_mm:.3g} mm ({ml.noise_source})"
    )
    return lines


if __name__ == "__main__":
    raise SystemExit(main())
