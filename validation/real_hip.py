"""hardpoints on public real data: a hip functional calibration trial (skin markers).

    python validation/real_hip.py extract ORIGINAL.c3d OUT.csv   # make the extract
    python validation/real_hip.py [--data EXTRACT.csv]            # print the figures

The trial is ``examples/data/functional_trials/right_hip.c3d`` of pyomeca/biobuddy (MIT licence;
see ``tests/fixtures/realdata/README.md`` for the source, commit and attribution): a subject moves
the right thigh about the hip, filmed at 100 Hz. The extract keeps the first 499 frames (biobuddy's
own SCoRE example takes frames 1 to 499 counted from 0, one frame later: it says marker labels swap
after frame 500) and the markers of the two segments it uses: the pelvis (RASIS, LASIS, LPSIS,
RPSIS) and the right thigh (RLFE, RMFE, RTHI1, RTHI2, RTHI3), as a hardpoints CSV
(``load_case,part,mark,x,y,z``, mm). What the two trials' scripts share (the extract, where it is
found, the rigid poses, the moves with the reference frame) is in ``validation/real_trials.py``.

Figures (every :attr:`~real_trials.Trial.every`-th frame, to keep it fast):

- the hip centre in the pelvis's and in the thigh's own frame (:func:`hardpoints.likelihood.part_frame`)
  by the closed form and by the maximum likelihood, with the reference frame set to each of
  ``TRIAL.references``: the largest move of each, in mm and in the maximum likelihood's 1-sigma;
- SCoRE (Ehrig et al. 2006), written here in plain numpy: the point fixed in both segments, from
  the segments' poses fitted to their marks in every frame; its distance from the ML centre;
- the model test and the noise estimate of the maximum likelihood.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from real_trials import (
    Trial,
    halves,
    in_part_sigma,
    largest_move,
    load,
    model_test_line,
    part_of,
    reference_moves,
    rigid_poses,
    run,
    segment_points,
)

import hardpoints as hp

#: The trial: its markers as biobuddy's SCoRE example groups them; the first 499 frames.
TRIAL = Trial(
    name="right hip",
    original="examples/data/functional_trials/right_hip.c3d",
    extract="biobuddy_right_hip.csv",
    segments={
        "pelvis": ("RASIS", "LASIS", "LPSIS", "RPSIS"),
        "thigh": ("RLFE", "RMFE", "RTHI1", "RTHI2", "RTHI3"),
    },
    frames=slice(0, 499),
    every=5,
    references=("1", "101", "201", "301", "401", "496"),
    joint="hip",
    joint_type="spherical",
)

__all__ = ["TRIAL", "score", "score_gap", "split_half", "figures", "main"]


# ------------------------------------------------------------------------------ SCoRE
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
    pelvis = segment_points(TRIAL, measurement, "pelvis")
    thigh = segment_points(TRIAL, measurement, "thigh")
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
    pelvis = segment_points(TRIAL, measurement, "pelvis")
    thigh = segment_points(TRIAL, measurement, "thigh")
    r1, t1 = rigid_poses(pelvis)  # every frame against the first frame's pelvis
    score_centres, ml_centres = [], []
    for half in halves(len(measurement.load_cases)):
        _, c1, _ = score(pelvis[half], thigh[half])  # in the shape frame of the half's first frame
        first = half[0]
        score_centres.append(r1[0] @ (r1[first].T @ c1) + t1[0])  # c1 + t1[first] in that frame
        result = hp.identify(part_of(measurement, half), mechanism, estimator="maximum_likelihood")
        location = result.joints[0].location
        # the half's reference is its first frame: carried by the pelvis's fit from there to frame 0
        ml_centres.append(r1[0] @ (r1[first].T @ (location - t1[first])) + t1[0])
    return {
        "score": float(np.linalg.norm(score_centres[0] - score_centres[1])),
        "maximum_likelihood": float(np.linalg.norm(ml_centres[0] - ml_centres[1])),
    }


# ------------------------------------------------------------------------------ the figures
def main(argv: list[str] | None = None) -> int:
    """``extract ORIGINAL.c3d OUT.csv``, or print the figures (:func:`real_trials.run`)."""
    return run(TRIAL, figures, __doc__.splitlines()[0], argv)


def figures(path: Path) -> list[str]:
    """The lines the script prints (the section of ``docs/validation.md`` quotes them)."""
    measurement, mechanism = load(TRIAL, path)
    ml = hp.identify(measurement, mechanism, estimator="maximum_likelihood")
    joint = next(j for j in ml.joints if j.name == TRIAL.joint)
    sigma = in_part_sigma(joint)
    moves = reference_moves(TRIAL, measurement, mechanism)
    lines = [
        f"{len(measurement.load_cases)} frames (every {TRIAL.every}th of {TRIAL.n_frames}), "
        f"{len(TRIAL.references)} reference frames: the largest move of the hip centre in each part's frame",
    ]
    for estimator, runs in moves.items():
        move = largest_move(runs.locations)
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
    split = split_half(measurement, mechanism)
    margin = float(np.hypot(split["score"], split["maximum_likelihood"]) / 2)
    lines.append(
        f"split halves: SCoRE {split['score']:.3g} mm, ML {split['maximum_likelihood']:.3g} mm apart; "
        f"the methods' combined error about {margin:.3g} mm"
    )
    lines.append(model_test_line(ml, joint))
    return lines


if __name__ == "__main__":
    raise SystemExit(main())
