"""How far each joint moves, in its part's own frame, when only the reference load case changes.

    python examples/reference_independence.py [--frames 200] [--noise-mm 0.2] [--references 5]
                                              [--drift-mm 0]

The pseudo-McPherson corner (``hardpoints.testing``, rigid kinematics) swept over ``--frames``
positions with tracking-like noise, identified with each of ``--references`` reference load cases
spread over the sweep, by the closed form and by the maximum likelihood. For every ideal joint,
its location in S1's part frame (origin at the centroid of the part's marks, axes along their
principal axes: :func:`hardpoints.likelihood.part_frame`; for the closed form, of the part's marks
in the reference load case, which is the frame it takes as exact) is compared across the runs:
the largest move, in mm and in units of the maximum likelihood's largest 1-sigma there. The data
are the same in every run; only the reference changes.

``--drift-mm D``: every mark also drifts against its part, slowly, as skin over bone or a creeping
mount moves a mark: by ``D sin(2 pi t + phase)`` along a direction of its own (t from 0 to 1 over
the sweep; each mark's direction and phase drawn once, :func:`drift`), so that no load case's marks
are the parts' shapes (issue 18's aim: the maximum likelihood's joints move by under 0.1 sigma).
"""

from __future__ import annotations

import argparse
from dataclasses import replace

import numpy as np

import hardpoints as hp
from hardpoints.likelihood import part_frame
from hardpoints.testing import pseudo_mcpherson, sweep_positions


def in_s1_frame(result: hp.Result, measurement: hp.Measurement) -> dict[str, np.ndarray]:
    """Each ideal joint's location in S1's part frame (closed form: from the reference marks)."""
    out = {}
    for joint in result.joints:
        if joint.in_part_frames is not None:
            out[joint.name] = joint.in_part_frames[0].location
        elif not hp.joints.JOINT_TYPES[joint.type].elastic and joint.location is not None:
            marks = measurement.points[measurement.reference_index, measurement.part_index(joint.parts[0])]
            centroid, axes = part_frame(marks[np.isfinite(marks).all(axis=-1)])  # columns: the part's axes
            out[joint.name] = axes.T @ (joint.location - centroid)
    return out


def drift(points: np.ndarray, amplitude_mm: float, rng: np.random.Generator) -> np.ndarray:
    """``points`` (L, P, M, 3) with each mark moved by ``amplitude_mm * sin(2 pi t + phase)`` along a
    unit direction of its own, ``t = l / (L - 1)`` over the load cases, phase and direction drawn
    from ``rng``: a slow non-rigid drift of every mark against its part."""
    L, P, M, _ = points.shape
    directions = rng.normal(size=(P, M, 3))
    directions /= np.linalg.norm(directions, axis=-1, keepdims=True)
    phases = rng.uniform(0.0, 2.0 * np.pi, size=(P, M))
    t = np.linspace(0.0, 1.0, L)[:, None, None]
    return points + (amplitude_mm * np.sin(2.0 * np.pi * t + phases))[..., None] * directions


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=200)
    parser.add_argument("--noise-mm", type=float, default=0.2)
    parser.add_argument("--references", type=int, default=5)
    parser.add_argument("--drift-mm", type=float, default=0.0, help="a slow drift of every mark (mm)")
    args = parser.parse_args()
    travel, rack = sweep_positions(args.frames)
    scene = pseudo_mcpherson(
        np.random.default_rng(1), noise_mm=args.noise_mm, travel=travel, rack_travel=rack
    )
    m = scene.measurement
    if args.drift_mm:
        m = replace(m, points=drift(m.points, args.drift_mm, np.random.default_rng(2)))
    references = [m.load_cases[k] for k in np.linspace(0, len(m.load_cases) - 1, args.references).astype(int)]
    found, results = {}, {}
    for est in ("closed_form", "maximum_likelihood"):
        results[est] = {r: hp.identify(m, scene.mechanism, estimator=est, reference=r) for r in references}
        found[est] = [in_s1_frame(results[est][r], m.with_reference(r)) for r in references]
    # the sigmas are the maximum likelihood's at the measurement's own reference: one of the runs
    # above when it is among the references (the same call), else a run of its own
    default = results["maximum_likelihood"].get(m.reference)
    if default is None:
        default = hp.identify(m, scene.mechanism, estimator="maximum_likelihood")
    sigma = {
        j.name: float(j.in_part_frames[0].sigma_mm[0]) for j in default.joints if j.in_part_frames is not None
    }
    drifting = f", a {args.drift_mm} mm drift of every mark" if args.drift_mm else ""
    print(
        f"{args.frames} frames, {args.noise_mm} mm noise{drifting}, {args.references} reference load cases: "
        "the largest move of each joint in S1's part frame (mm; in the maximum likelihood's largest 1-sigma)"
    )
    print(f"{'joint':<16}{'closed form':>22}{'maximum likelihood':>26}")
    for name, s in sigma.items():
        cells = []
        for estimator in ("closed_form", "maximum_likelihood"):
            points = np.array([run[name] for run in found[estimator]])
            move = float(np.max(np.linalg.norm(points[:, None] - points[None], axis=-1)))
            cells.append(f"{move:10.3g} ({move / s:8.2g} sigma)")
        print(f"{name:<16}{cells[0]:>22}{cells[1]:>26}")


if __name__ == "__main__":
    main()
