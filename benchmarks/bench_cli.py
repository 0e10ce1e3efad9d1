"""The command line's cold start, against ``python -c "import numpy"`` as the floor.

Each command runs in fresh processes, interleaved with the others so that a change of load on the
machine falls on all of them alike, after one warm-up round (the file cache, and the bytecode that
``pip install`` would have compiled: ``PYTHONDONTWRITEBYTECODE`` is cleared for these processes).
Each is measured twice: its wall time, and its CPU time (user + system, of the child alone, from
``resource.getrusage(RUSAGE_CHILDREN)``), which the other processes of a loaded machine disturb
less; the aim of issue 20 is on the CPU time, that of issue 10 was on the wall time.
The imports are timed one layer at a time to show where the time goes, and the identification of
the example through the library, without the command line (read, identify, write the JSON), is
the floor of any command-line layer.
"""

from __future__ import annotations

import os
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from common import EXAMPLE, Line

FLOOR = "python -c 'import numpy'"
#: Issue 20's aim: CPU seconds over the floor.
AIM_CPU_S = 0.1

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
#: The identification of the example through the library alone: what ``hardpoints identify`` does
#: less its command-line layer (typer, its pydantic checks, the table).
LIBRARY = "  library: read, identify, write"
LIBRARY_CODE = """
import sys
import hardpoints as hp
m = hp.read_measurement(sys.argv[1])
result = hp.identify(m, hp.read_mechanism(sys.argv[2]), estimator="closed_form")
hp.write_result_json(result, sys.argv[3])
"""


def hardpoints_command() -> list[str]:
    """The ``hardpoints`` script of this Python's environment, else ``python -m hardpoints``."""
    script = Path(sys.executable).with_name("hardpoints")
    if script.exists():
        return [str(script)]
    found = shutil.which("hardpoints")
    return [found] if found else [sys.executable, "-m", "hardpoints"]


def _cpu_children() -> float:
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def cold_times(commands: dict[str, list[str]], runs: int) -> dict[str, tuple[float, float]]:
    """Median wall and CPU times of fresh processes running each command, seconds, after one
    warm-up round."""
    env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
    times: dict[str, list[tuple[float, float]]] = {name: [] for name in commands}
    for k in range(runs + 1):
        for name, command in commands.items():
            cpu, start = _cpu_children(), time.perf_counter()
            done = subprocess.run(
                command, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, env=env
            )
            wall, cpu = time.perf_counter() - start, _cpu_children() - cpu
            if done.returncode != 0:
                last = (done.stderr.strip().splitlines() or ["no message"])[-1]
                raise RuntimeError(f"{name} exited {done.returncode}: {last}")
            if k:
                times[name].append((wall, cpu))
    return {
        name: (float(np.median([w for w, _ in t])), float(np.median([c for _, c in t])))
        for name, t in times.items()
    }


def run(repeat: int, quick: bool) -> list[Line]:
    runs = 2 if quick else max(3, min(repeat, 10))
    hardpoints = hardpoints_command()
    with tempfile.TemporaryDirectory() as tmp:
        files = [str(EXAMPLE / "marks.csv"), str(EXAMPLE / "mechanism.toml"), str(Path(tmp) / "result.json")]
        commands = {name: [sys.executable, "-c", code] for name, code in IMPORT_LAYERS.items()}
        commands[LIBRARY] = [sys.executable, "-c", LIBRARY_CODE, *files]
        commands["hardpoints --help"] = [*hardpoints, "--help"]
        commands["hardpoints identify (example)"] = [
            *hardpoints,
            "identify",
            files[0],
            "-m",
            files[1],
            "-o",
            files[2],
            "--estimator",
            "closed-form",  # (common.CLOSED)
        ]
        seconds = cold_times(commands, runs)
    wall_floor, cpu_floor = seconds[FLOOR]
    print(f"cold start, median of {runs} fresh processes after one warm-up ({' '.join(hardpoints)}):")
    print(f"  {'':<34} {'wall s':>7} {'over floor':>11} {'CPU s':>7} {'over floor':>11}")
    for name, (wall, cpu) in seconds.items():
        print(f"  {name:<34} {wall:7.3f} {wall - wall_floor:+11.3f} {cpu:7.3f} {cpu - cpu_floor:+11.3f}")
    print()
    return [
        Line(
            f"cold start: {name}, CPU",
            f"{cpu:.3f} s",
            f"import numpy {cpu_floor:.3f} s",
            f"{cpu - cpu_floor:+.3f} s",
            f"<= floor + {AIM_CPU_S} s",
            cpu - cpu_floor <= AIM_CPU_S,
        )
        for name, (_, cpu) in seconds.items()
        if name.startswith("hardpoints")
    ]


if __name__ == "__main__":
    run(5, quick=False)
