"""The default sphere-on-line solver against the paper's Nelder-Mead: time and error, same data."""

from __future__ import annotations

import numpy as np
from common import Line, timed

import hardpoints as hp
from hardpoints.testing import pseudo_mcpherson

START_OFF_MM = (10.0, -10.0, 10.0)  # 17 mm from the joint


def run(repeat: int, quick: bool) -> list[Line]:
    print("sphere-on-line solvers alone, on the same relative motion (error against the exact construction)")
    header = f"{'data':<11} {'joint':<14} {'solver':<24} {'time ms':>9} {'error mm':>10} {'axis deg':>9}"
    print(header)
    print("-" * len(header))
    ratios = []
    repeats = 1 if quick else max(3, repeat // 10)
    for label, noise in (("noise-free", 0.0), ("0.02 mm", 0.02)):
        scene = pseudo_mcpherson(np.random.default_rng(0), noise_mm=noise, body_motion=True)
        for name in ("tie_rod_inner", "strut"):
            truth = scene.truth[name]
            times = {}
            for solver, guess in (
                ("default", None),
                ("paper, fixed-point start", None),
                ("paper, start 17 mm off", truth["location"] + START_OFF_MM),
            ):
                estimate, motion, context = _prepare(scene, name, solver.split(",")[0], guess)
                seconds, result = timed(
                    lambda e=estimate, m=motion, c=context: e(m, c), repeats, warm_up=not quick
                )
                error = np.linalg.norm(result.location - truth["location"])
                angle = np.degrees(np.arccos(min(1.0, abs(result.axis @ truth["axis"]))))
                times[solver] = seconds
                print(f"{label:<11} {name:<14} {solver:<24} {seconds * 1e3:9.2f} {error:10.2e} {angle:9.2e}")
            ratios.append(times["paper, start 17 mm off"] / times["default"])
            print(f"{'':<11} {name:<14} {'time paper/default':<24} {ratios[-1]:9.1f}")
    print()
    return [
        Line(
            "sphere-on-line: paper (17 mm off) / default time",
            f"median {np.median(ratios):.0f}x",
            "Nelder-Mead, same data",
            f"min {min(ratios):.0f}x",
            ">= 20x",
            float(np.median(ratios)) >= 20,
        ),
    ]


def _prepare(scene, name, solver, guess):
    """The estimator, relative motion and context of one joint, as identify builds them."""
    from hardpoints.pipeline import estimate_noise, fit_part_poses, joint_problem

    m, parts = scene.measurement, scene.mechanism.parts
    spec = next(j for j in scene.mechanism.joints if j.name == name)
    spec = hp.JointSpec(spec.name, spec.type, spec.parts, guess)
    fit = fit_part_poses(m, parts, [])
    points = m.points[:, [m.part_index(p) for p in parts]]
    noise, _ = estimate_noise(fit, points, np.isfinite(points).all(axis=-1))
    motion, context = joint_problem(spec, m, fit, parts, noise, solver=solver)
    return _estimator(spec.type), motion, context


def _estimator(joint_type: str):
    """The estimator of a joint type, from the registry."""
    from hardpoints.joints import JOINT_TYPES

    return JOINT_TYPES[joint_type].estimate
