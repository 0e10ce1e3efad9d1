"""The joint-constrained maximum likelihood (``fit_joint``) against the closed-form ``identify``.

    python benchmarks/bench_likelihood.py [--repeat 20] [--profile]

Measured in one run, on the same data:

- the pseudo-McPherson example (7 joints x 9 load cases): ``hp.identify`` with
  ``estimator="maximum_likelihood"`` (one ``fit_joint`` per ideal joint) against the closed form;
- one joint of two parts (``hardpoints.testing.two_part_scene``) of two types, at 9 load cases
  (0.02 mm) and at 2000 load cases of small motions (up to 3 degrees, 0.2 mm): ``fit_joint`` (with
  its covariances and its model test) against ``hp.identify`` (the closed form, with its
  first-order uncertainty).

Times are medians of ``repeat`` calls (fewer at 2000 load cases). With ``--profile``, the
functions of the likelihood that take the most cumulative time under ``cProfile``, for the
example and for one 2000-case fit (the profiler slows Python-heavy code more than numpy).
"""

from __future__ import annotations

import argparse
import cProfile
import pstats

import numpy as np
from common import EXAMPLE, Line, machine, median_time, print_table

import hardpoints as hp
from hardpoints.likelihood import fit_joint
from hardpoints.testing import two_part_scene

KINDS = ("spherical", "revolute")

#: (load cases, noise mm, largest motion in degrees or None for two_part_scene's own).
SIZES = ((9, 0.02, None), (2000, 0.2, 3.0))


def _scene(kind: str, n_cases: int, noise: float, max_angle: float | None):
    rng = np.random.default_rng(0)
    if max_angle is None:
        return two_part_scene(kind, rng, n_cases=n_cases, noise_mm=noise)
    return two_part_scene(kind, rng, n_cases=n_cases, noise_mm=noise, max_angle_deg=max_angle)


def run(repeat: int, quick: bool) -> list[Line]:
    lines = [_example(repeat)]
    print(f"fit_joint against hp.identify on one joint of two parts, median of {repeat} (2000 cases: fewer):")
    for n_cases, noise, max_angle in SIZES:
        calls = repeat if n_cases < 100 else max(1, min(repeat, 2 if quick else 5))
        for kind in KINDS:
            measurement, mechanism, _ = _scene(kind, n_cases, noise, max_angle)
            ml, cf = _times(kind, measurement, mechanism, noise, calls)
            name = f"fit_joint {kind}, {n_cases} cases"
            print(f"  {name:<34} {ml * 1e3:9.2f} ms   identify {cf * 1e3:8.2f} ms   ratio {ml / cf:5.1f}")
            lines.append(Line(name, f"{ml * 1e3:.2f} ms", f"identify {cf * 1e3:.2f} ms", f"{ml / cf:.1f}x"))
    print()
    return lines


def _times(kind: str, measurement: hp.Measurement, mechanism: hp.Mechanism, noise: float, calls: int):
    """Median seconds of ``fit_joint`` and of the closed-form ``hp.identify`` on the same marks."""
    ml = median_time(lambda: fit_joint(kind, measurement.points, sigma_mm=noise), calls)
    cf = median_time(lambda: hp.identify(measurement, mechanism, noise_mm=noise), calls)
    return ml, cf


def _example(repeat: int) -> Line:
    measurement = hp.read_measurement(EXAMPLE / "marks.csv")
    mechanism = hp.read_mechanism(EXAMPLE / "mechanism.toml")
    ml = median_time(lambda: hp.identify(measurement, mechanism, estimator="maximum_likelihood"), repeat)
    cf = median_time(lambda: hp.identify(measurement, mechanism), repeat)
    n_joints, n_cases = len(mechanism.joints), len(measurement.load_cases)
    print(
        f"identify, {n_joints} joints x {n_cases} load cases (examples/pseudo_mcpherson), median of {repeat}:"
    )
    print(f"  estimator='maximum_likelihood'   {ml * 1e3:8.2f} ms")
    print(f"  the closed form (default)        {cf * 1e3:8.2f} ms   (ratio {ml / cf:.1f})")
    print()
    return Line(
        f"identify ML, {n_joints} joints x {n_cases} cases",
        f"{ml * 1e3:.2f} ms",
        f"closed form {cf * 1e3:.2f} ms",
        f"{ml / cf:.1f}x",
    )


def profile(top: int = 15) -> None:
    """The likelihood's functions by cumulative time under cProfile: the example, then 2000 cases."""
    measurement = hp.read_measurement(EXAMPLE / "marks.csv")
    mechanism = hp.read_mechanism(EXAMPLE / "mechanism.toml")
    big, _, _ = _scene("revolute", 2000, 0.2, 3.0)
    jobs = (
        ("the example, 10 x identify(estimator='maximum_likelihood')", 10,
         lambda: hp.identify(measurement, mechanism, estimator="maximum_likelihood")),
        ("revolute, 2000 load cases, 2 x fit_joint", 2,
         lambda: fit_joint("revolute", big.points, sigma_mm=0.2)),
    )  # fmt: skip
    for title, calls, function in jobs:
        function()  # warm-up
        profiler = cProfile.Profile()
        profiler.enable()
        for _ in range(calls):
            function()
        profiler.disable()
        stats = pstats.Stats(profiler).stats  # type: ignore[attr-defined]
        total = max(entry[3] for entry in stats.values())  # (calls, primitive, own, cumulative, callers)
        rows = sorted(
            ((cumulative, f"{path.rsplit('/', 2)[-1]}:{name}", calls_)
             for (path, _, name), (calls_, _, _, cumulative, _) in stats.items() if "hardpoints" in path),
            reverse=True,
        )  # fmt: skip
        print(f"{title}: {total:.3f} s under cProfile")
        for cumulative, where, n in rows[:top]:
            print(f"  {cumulative:8.3f} s {cumulative / total:6.1%}  {n:>6} calls  {where}")
        print()


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=20, help="timed calls per figure (median)")
    parser.add_argument("--quick", action="store_true", help="fewer calls at 2000 load cases")
    parser.add_argument("--profile", action="store_true", help="also where the time goes (cProfile)")
    args = parser.parse_args(argv)
    print(f"machine: {machine()}\n")
    if args.profile:
        profile()
    print_table(run(args.repeat, args.quick))


if __name__ == "__main__":
    main()
