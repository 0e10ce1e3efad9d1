"""The command line's cold start, against ``python -c "import numpy"`` as the floor.

Each command runs in fresh processes, interleaved with the others so that a change of load on the
machine falls on all of them alike, after one warm-up round (the file cache, and the bytecode that
``pip install`` would have compiled: ``PYTHONDONTWRITEBYTECODE`` is cleared for these processes).
The imports are timed one layer at a time to show where the time goes.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from common import EXAMPLE, Line

FLOOR = "python -c 'import numpy'"
AIM_S = 0.15  # seconds over the floor

#: The imports, one layer more each time: what each layer adds is the difference to the one above
#: (the two scipy layers are what the package does not import on these paths: the chi-square
#: quantile is written in closed form, ``hardpoints._stats``, to keep them off).
IMPORT_LAYERS = {
    FLOOR: "import numpy",
    "  + numpy, scipy": "import numpy, scipy",
    "  + scipy.special (not imported)": "import numpy, scipy.special",
    "  + scipy.stats (not imported)": "import numpy, scipy.stats",
    "  import hardpoints": "import hardpoints",
    "  + hardpoints.cli (typer)": "import hardpoints.cli",
    "  + pydantic (typer's checks)": "import hardpoints.cli, typer._adapters",
    "  + rich's table": "import hardpoints.cli, typer._adapters, rich.console, rich.table",
}


def hardpoints_command() -> list[str]:
    """The ``hardpoints`` script of this Python's environment, else ``python -m hardpoints``."""
    script = Path(sys.executable).with_name("hardpoints")
    if script.exists():
        return [str(script)]
    found = shutil.which("hardpoints")
    return [found] if found else [sys.executable, "-m", "hardpoints"]


def wall_times(commands: dict[str, list[str]], runs: int) -> dict[str, float]:
    """Median wall time of fresh processes running each command, seconds, after one warm-up round."""
    env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
    times: dict[str, list[float]] = {name: [] for name in commands}
    for k in range(runs + 1):
        for name, command in commands.items():
            start = time.perf_counter()
            done = subprocess.run(
                command, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, env=env
            )
            if done.returncode != 0:
                last = (done.stderr.strip().splitlines() or ["no message"])[-1]
                raise RuntimeError(f"{name} exited {done.returncode}: {last}")
            if k:
                times[name].append(time.perf_counter() - start)
    return {name: float(np.median(t)) for name, t in times.items()}


def run(repeat: int, quick: bool) -> list[Line]:
    runs = 2 if quick else max(3, min(repeat, 10))
    hardpoints = hardpoints_command()
    with tempfile.TemporaryDirectory() as tmp:
        commands = {name: [sys.executable, "-c", code] for name, code in IMPORT_LAYERS.items()}
        commands["hardpoints --help"] = [*hardpoints, "--help"]
        commands["hardpoints identify (example)"] = [
            *hardpoints,
            "identify",
            str(EXAMPLE / "marks.csv"),
            "-m",
            str(EXAMPLE / "mechanism.toml"),
            "-o",
            str(Path(tmp) / "result.json"),
            "--estimator",
            "closed-form",  # (common.CLOSED)
        ]
        seconds = wall_times(commands, runs)
    floor = seconds[FLOOR]
    print(f"cold start, median of {runs} fresh processes after one warm-up ({' '.join(hardpoints)}):")
    for name, value in seconds.items():
        print(f"  {name:<34} {value:7.3f} s   {value - floor:+.3f} s over the floor")
    print()
    return [
        Line(
            f"cold start: {name}",
            f"{value:.3f} s",
            f"import floor {floor:.3f} s",
            f"+{value - floor:.3f} s",
            f"<= floor + {AIM_S} s",
            value - floor <= AIM_S,
        )
        for name, value in seconds.items()
        if name.startswith("hardpoints")
    ]


if __name__ == "__main__":
    run(5, quick=False)
