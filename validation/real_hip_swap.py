"""hardpoints on public real data: the whole hip trial, where two thigh markers swap labels.

    python validation/real_hip_swap.py extract ORIGINAL.c3d OUT.csv   # make the extract
    python validation/real_hip_swap.py [--data EXTRACT.csv]            # print the figures

The trial of ``validation/real_hip.py`` (pyomeca/biobuddy's ``right_hip.c3d``; source, commit and
licence in ``tests/fixtures/realdata/README.md``), all 1690 frames this time, every 10th used:
biobuddy's own example stops at frame 500 because marker labels swap after it. Issue 18's aim: a
swap named with its true frame range, and the hip centre within 1 mm of the same trial with the
swap undone.

Figures:

- the frames where the thigh's RLFE and RMFE are exchanged, found here in plain numpy
  (:func:`exchanged`: which labelling keeps their distances to the thigh's other markers those of
  the first frame), the independent truth of the range;
- the warning hardpoints gives (its screening names the swap and exchanges the marks back), and
  whether the marks it leaves out besides are those it leaves out of the trial undone by hand;
- the hip centre (the default estimate, the maximum likelihood, and the closed form) against the
  same trial with the two markers exchanged back by hand in the frames :func:`exchanged` finds: in
  the measurement frame and, for the maximum likelihood, in each part's own frame.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
from real_hip import TRIAL
from real_trials import Trial, load, run

import hardpoints as hp

#: The whole trial: the hip's markers over all its frames, every 10th used.
WHOLE: Trial = replace(
    TRIAL, extract="biobuddy_right_hip_whole.csv", frames=slice(0, 1690), every=10, references=("1",)
)

#: The two markers that swap, and the thigh's markers their distances are measured to.
SWAPPING = ("RLFE", "RMFE")
OTHERS = ("RTHI1", "RTHI2", "RTHI3")

__all__ = ["WHOLE", "exchanged", "undone", "figures", "main"]


def exchanged(measurement: hp.Measurement) -> np.ndarray:
    """(L,) bool: the load cases where the thigh's :data:`SWAPPING` markers hold each other's place.

    Each one's distances to the thigh's other markers (:data:`OTHERS`) are compared with the first
    frame's, as labelled and exchanged: a rigid thigh keeps them, so the labelling whose distances
    are nearer the first frame's is the right one. (A swap present in the first frame would read as
    its complement.)
    """
    thigh = measurement.points[:, measurement.part_index("thigh")]
    marks = measurement.marks[measurement.part_index("thigh")]
    a, b = (marks.index(m) for m in SWAPPING)
    others = [marks.index(m) for m in OTHERS]
    d_a = np.linalg.norm(thigh[:, [a]] - thigh[:, others], axis=-1)  # (L, 3)
    d_b = np.linalg.norm(thigh[:, [b]] - thigh[:, others], axis=-1)
    as_labelled = np.abs(d_a - d_a[0]).sum(axis=1) + np.abs(d_b - d_b[0]).sum(axis=1)
    swapped = np.abs(d_a - d_b[0]).sum(axis=1) + np.abs(d_b - d_a[0]).sum(axis=1)
    return swapped < as_labelled


def undone(measurement: hp.Measurement, where: np.ndarray) -> hp.Measurement:
    """``measurement`` with the :data:`SWAPPING` markers exchanged back in the load cases ``where``."""
    p = measurement.part_index("thigh")
    a, b = (measurement.marks[p].index(m) for m in SWAPPING)
    points = measurement.points.copy()
    points[where, p, a] = measurement.points[where, p, b]
    points[where, p, b] = measurement.points[where, p, a]
    return replace(measurement, points=points)


def _range(measurement: hp.Measurement, where: np.ndarray) -> str:
    labels = np.asarray(measurement.load_cases)[where]
    return f"load cases '{labels[0]}' to '{labels[-1]}' ({len(labels)} of {len(measurement.load_cases)})"


def figures(path: Path) -> list[str]:
    """The lines the script prints (``docs/validation.md`` quotes them)."""
    measurement, mechanism = load(WHOLE, path)
    where = exchanged(measurement)
    runs = {  # per estimator: the trial as measured, and undone by hand
        estimator: (
            hp.identify(measurement, mechanism, estimator=estimator),
            hp.identify(undone(measurement, where), mechanism, estimator=estimator),
        )
        for estimator in hp.result.ESTIMATORS
    }
    # the screening's warnings (the same whichever estimator follows it): the default's
    result, by_hand = runs["maximum_likelihood"]
    swaps = [w for w in result.warnings if "are swapped" in w]
    left_out = [[w for w in r.warnings if "left out of" in w] for r in (result, by_hand)]
    ml, ml_by_hand = (r.joints[0] for r in runs["maximum_likelihood"])
    closed, closed_by_hand = (r.joints[0] for r in runs["closed_form"])
    frames = [
        float(np.linalg.norm(a.location - b.location))
        for a, b in zip(ml.in_part_frames, ml_by_hand.in_part_frames, strict=True)
    ]
    return [
        f"{len(measurement.load_cases)} frames (every {WHOLE.every}th of {WHOLE.n_frames}): the thigh's "
        f"{' and '.join(SWAPPING)} exchanged (numpy: distances to {', '.join(OTHERS)}) in "
        f"{_range(measurement, where)}",
        *(f"hardpoints: {w}" for w in swaps),
        f"marks left out of a load case besides: {len(left_out[0])}, the same warnings as with the swap "
        f"undone by hand: {'yes' if left_out[0] == left_out[1] else 'no'} ({len(left_out[1])} there)",
        "the hip centre against the same trial with the swap undone by hand (mm): maximum likelihood "
        f"{np.linalg.norm(ml.location - ml_by_hand.location):.2g} (in the pelvis's frame {frames[0]:.2g}, "
        f"in the thigh's {frames[1]:.2g}; its largest 1-sigma {ml.in_part_frames[0].sigma_mm[0]:.2g}), "
        f"closed form {np.linalg.norm(closed.location - closed_by_hand.location):.2g}",
    ]


def main(argv: list[str] | None = None) -> int:
    """``extract ORIGINAL.c3d OUT.csv``, or print the figures (:func:`real_trials.run`)."""
    return run(WHOLE, figures, __doc__.splitlines()[0], argv)


if __name__ == "__main__":
    raise SystemExit(main())
