"""Reading a C3D file of optical tracking: 10 000 frames of 20 markers, against ezc3d alone.

The file (written by ezc3d, labels ``part.mark``, a gap in 1% of the samples) is read by
``hardpoints.io.read_measurement`` (ezc3d, the checks, the unit, the gaps, the points array and
the :class:`~hardpoints.measurement.Measurement`) and by ``ezc3d.c3d`` alone; median of several
calls. The aim: well under a second.

    python benchmarks/bench_c3d.py [--repeat N] [--frames N]
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

import numpy as np
from common import Line, timed

from hardpoints.io import read_measurement

MARKERS = 20
FRAMES = 10_000


def write_trial(path: Path, n_frames: int, n_markers: int = MARKERS) -> None:
    """A C3D file of ``n_frames`` frames: 5 parts of 4 markers, coordinates in mm, 1% gaps."""
    import ezc3d

    rng = np.random.default_rng(0)
    c3d = ezc3d.c3d()
    c3d["parameters"]["POINT"]["RATE"]["value"] = [100.0]
    c3d["parameters"]["POINT"]["LABELS"]["value"] = [f"part{k // 4}.{k % 4 + 1}" for k in range(n_markers)]
    c3d["parameters"]["POINT"]["UNITS"]["value"] = ["mm"]
    points = np.ones((4, n_markers, n_frames))
    points[:3] = rng.uniform(-1000.0, 1000.0, (3, n_markers, n_frames))
    c3d["data"]["points"] = points
    c3d["data"]["meta_points"]["residuals"] = np.where(rng.random((1, n_markers, n_frames)) < 0.01, -1.0, 0.5)
    c3d.write(str(path))


def run(repeat: int, n_frames: int = FRAMES) -> list[Line]:
    import ezc3d

    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "trial.c3d"
        write_trial(path, n_frames)
        ours, m = timed(lambda: read_measurement(path), repeat)
        alone, _ = timed(lambda: ezc3d.c3d(str(path)), repeat)
    assert m.points.shape == (n_frames, 5, 4, 3)
    print(f"C3D: read {n_frames:,} frames of {MARKERS} markers (read_measurement, median of {repeat})")
    print(f"  read_measurement {ours * 1e3:8.1f} ms")
    print(f"  ezc3d.c3d alone  {alone * 1e3:8.1f} ms")
    return [
        Line(
            f"C3D of {n_frames:,} frames x {MARKERS} markers (read)",
            f"{ours * 1e3:.0f} ms",
            f"ezc3d alone: {alone * 1e3:.0f} ms",
            f"{ours / alone:.2f}x",
            "< 1 s",
            ours < 1.0,
        )
    ]


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=10, help="timed calls (median)")
    parser.add_argument("--frames", type=int, default=FRAMES, help="frames in the file")
    args = parser.parse_args(argv)
    (line,) = run(args.repeat, args.frames)
    print(f"{line.name}: {line.figure}; {line.against}; {line.ratio}; aim {line.aim}: {line.met}")


if __name__ == "__main__":
    main()
