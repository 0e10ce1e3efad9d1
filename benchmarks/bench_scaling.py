"""How ``identify`` grows with the number of load cases: one spherical and one sphere-on-line joint,
with the first-order uncertainty (the default: linear in the number of load cases, no cap), and the
pseudo-McPherson corner (7 joints) as a 2 000-case sweep.

The data are exact but for 0.02 mm noise (``hardpoints.testing``): one scene of the largest size per
joint kind, of which the first N load cases are taken for each size. Time is the median of several
calls (fewer for the large sizes); peak memory is that of one more call under ``tracemalloc``
(numpy's arrays included), timed apart so that tracing does not slow the timed calls. The growth
exponent (the slope of log time against log N) is fitted from 1 000 load cases on.
"""

from __future__ import annotations

import tracemalloc

import numpy as np
from common import CLOSED, Line, timed

import hardpoints as hp
from hardpoints.testing import two_part_scene

SIZES = (10, 100, 1_000, 10_000, 100_000)
QUICK_SIZES = (10, 100, 1_000, 10_000)
#: The growth exponent is fitted from this size on (below it, fixed costs dominate).
LINEAR_FROM = 1_000
KINDS = (("spherical", "spherical"), ("spherical_translational", "spherical_translational"))


def first_cases(measurement: hp.Measurement, n: int) -> hp.Measurement:
    """The same measurement cut to its first ``n`` load cases (the reference is the first)."""
    return hp.Measurement(
        points=measurement.points[:n],
        load_cases=list(measurement.load_cases[:n]),
        parts=list(measurement.parts),
        marks=[list(m) for m in measurement.marks],
    )


def peak_memory_mb(function) -> float:
    """Peak memory allocated while ``function()`` runs, MB (1e6 bytes)."""
    tracemalloc.start()
    try:
        function()
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    return peak / 1e6


def run(repeat: int, quick: bool) -> list[Line]:
    sizes = QUICK_SIZES if quick else SIZES
    print("scaling: identify one joint between two parts (4 marks each) from N load cases, with uncertainty")
    header = (
        f"{'joint':<24} {'N':>8} {'time ms':>10} {'us/case':>9} {'calls':>6} {'peak MB':>9} {'error mm':>10}"
    )
    print(header)
    print("-" * len(header))
    lines = []
    for kind, joint_type in KINDS:
        full, mechanism, truth = two_part_scene(
            kind, np.random.default_rng(7), n_cases=max(sizes), noise_mm=0.02
        )
        times = []
        for n in sizes:
            m = first_cases(full, n)
            calls = max(1, min(repeat, 100_000 // n // 10))
            seconds, result = timed(
                lambda m=m, j=mechanism: hp.identify(m, j, estimator=CLOSED), calls, warm_up=n <= 10_000
            )
            peak = peak_memory_mb(lambda m=m, j=mechanism: hp.identify(m, j, estimator=CLOSED))
            error = np.linalg.norm(result.joints[0].location - truth["location"])
            assert (
                result.joints[0].uncertainty is not None
                and np.isfinite(result.joints[0].covariance_mm2).all()
            )
            times.append(seconds)
            print(
                f"{joint_type:<24} {n:>8,} {seconds * 1e3:10.2f} {seconds / n * 1e6:9.2f} {calls:>6} "
                f"{peak:9.1f} {error:10.1e}"
            )
        linear = [k for k, n in enumerate(sizes) if n >= LINEAR_FROM]
        slope = np.polyfit(np.log([sizes[k] for k in linear]), np.log([times[k] for k in linear]), 1)[0]
        print(
            f"{'':<24} growth exponent from {LINEAR_FROM:,} to {sizes[-1]:,} cases (1 = linear): {slope:.2f}"
        )
        largest, first = sizes[-1], linear[0]
        aim = "< 2 s" if largest == 100_000 else "(--quick: to 10 000)"
        lines.append(
            Line(
                f"identify {joint_type}, {largest:,} cases",
                f"{times[-1]:.3f} s",
                f"{sizes[first]:,} cases {times[first] * 1e3:.1f} ms",
                f"exponent {slope:.2f}",
                aim,
                times[-1] < 2.0 if largest == 100_000 else None,
            )
        )
    lines.append(_sweep(repeat))
    if not quick:
        lines += _corner_100k()
    print()
    return lines


def _sweep(repeat: int) -> Line:
    """The pseudo-McPherson corner (7 joints, 5 parts) as a 2 000-case sweep, with uncertainty."""
    from hardpoints.testing import pseudo_mcpherson

    scene = pseudo_mcpherson(np.random.default_rng(1), noise_mm=0.02)
    m = scene.measurement
    # 2 000 load cases: the 9 positions again and again, each with fresh noise.
    reps = -(-2000 // len(m.load_cases))
    rng = np.random.default_rng(2)
    points = np.concatenate([m.points + rng.normal(scale=0.02, size=m.points.shape) for _ in range(reps)])[
        :2000
    ]
    sweep = hp.Measurement(points, [str(k) for k in range(len(points))], m.parts, m.marks)
    seconds, result = timed(
        lambda: hp.identify(sweep, scene.mechanism, estimator=CLOSED), max(1, min(repeat, 5))
    )
    assert all(j.uncertainty is not None for j in result.joints)
    print(
        f"sweep: the pseudo-McPherson corner, 7 joints x 2,000 load cases, with uncertainty: {seconds:.3f} s"
    )
    return Line(
        "identify 7 joints x 2,000 cases, with uncertainty",
        f"{seconds:.3f} s",
        "",
        "",
        "<= 0.3 s",
        seconds <= 0.3,
    )


def _corner_100k() -> list[Line]:
    """The example corner (7 joints, 5 parts) at about 100 000 load cases: in-process and the CLI.

    The CSV replicates the example's 9 load cases under new labels (``bench_csv.write_big_csv``);
    the CLI runs in a fresh process (``hardpoints identify big.csv -m ... -o out.json -q``: reading,
    identifying with uncertainty, writing the JSON and its sidecar), its peak memory from VmHWM.
    """
    import subprocess
    import sys
    import tempfile
    import time
    from pathlib import Path

    import bench_csv
    from common import EXAMPLE

    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "big.csv"
        n_cases, _ = bench_csv.write_big_csv(path, 147.0)
        measurement = hp.read_measurement(path)
        mechanism = hp.read_mechanism(EXAMPLE / "mechanism.toml")
        start = time.perf_counter()
        result = hp.identify(measurement, mechanism, estimator=CLOSED)
        seconds = time.perf_counter() - start
        assert all(j.uncertainty is not None for j in result.joints)
        del measurement, result
        child = bench_csv.PEAK + (
            "import sys, time\nfrom hardpoints.cli import main\nstart = time.perf_counter()\n"
            "try:\n    main(sys.argv[1:])\nexcept SystemExit:\n    pass\n"
            "print(time.perf_counter() - start, peak_kb() / 1024, file=sys.stderr)\n"
        )
        done = subprocess.run(
            [sys.executable, "-c", child, "identify", str(path), "-m", str(EXAMPLE / "mechanism.toml"),
             "-o", str(Path(tmp) / "out.json"), "-q", "--estimator", "closed-form"],
            capture_output=True, text=True,
        )  # fmt: skip
        cli_seconds, cli_mb = (float(v) for v in done.stderr.strip().splitlines()[-1].split())
        json_mb = (Path(tmp) / "out.json").stat().st_size / 1e6
    print(
        f"the example corner, 7 joints x {n_cases:,} load cases, with uncertainty: identify {seconds:.2f} s "
        f"in-process; the CLI (read, identify, write) {cli_seconds:.2f} s, peak {cli_mb:.0f} MB, "
        f"result.json {json_mb:.1f} MB"
    )
    return [
        Line(
            f"identify 7 joints x {n_cases:,} cases, in-process",
            f"{seconds:.2f} s",
            "",
            "",
            "<= 2 s",
            seconds <= 2,
        ),
        Line(
            f"CLI identify 7 joints x {n_cases:,} cases",
            f"{cli_seconds:.2f} s, {cli_mb:.0f} MB",
            f"result.json {json_mb:.1f} MB",
            "",
            "<= 5 s, <= 1 GB",
            cli_seconds <= 5 and cli_mb <= 1024,
        ),
    ]
