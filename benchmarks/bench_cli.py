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

``--against SRC`` times the command line of another tree beside this one's, in the same rounds
(``PYTHONPATH=SRC``: ``--against /work/main/src``, the tree before a change, for a ratio that the
load cannot bias): its rows are named with SRC, and the package each row ran is printed above.
"""

from __future__ import annotations

import argparse
import os
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from common import EXAMPLE, Line, print_table

FLOOR = "python -c 'import numpy'"
#: Issue 20's aim: CPU seconds over the floor.
AIM_CPU_S = 0.1

#: The imports, one layer more each time: what each layer adds is the difference to the one above
#: (the two scipy layers are what the package does not import on these paths: the chi-square
#: quantile is written in closed form, ``hardpoints._stats``, to keep them off; ``import hardpoints``
#: alone loads its errors, its other names loading on first use, so the next layer is what
#: ``identify`` imports, and the command line's layers come on top of that).
IMPORT_LAYERS = {
    FLOOR: "import numpy",
    "  + numpy, scipy": "import numpy, scipy",
    "  + scipy.special (not imported)": "import numpy, scipy.special",
    "  + scipy.stats (not imported)": "import numpy, scipy.stats",
    "  import hardpoints (names on first use)": "import hardpoints",
    "  + pipeline, io (what identify loads)": "import hardpoints.pipeline, hardpoints.io",
    "  + hardpoints.cli (click)": "import hardpoints.pipeline, hardpoints.io, hardpoints.cli",
    "  + rich (a terminal's table)": (
        "import hardpoints.pipeline, hardpoints.io, hardpoints.cli, rich.console, rich.table"
    ),
}
#: The identification of the example through the library alone: what ``hardpoints identify`` does
#: less its command-line layer (click, the table; in a pipe, without rich).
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


def _environment(pythonpath: str | None = None) -> dict[str, str]:
    """This process's environment for a timed one, bytecode written; ``PYTHONPATH`` replaced if given."""
    env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
    if pythonpath is not None:
        env["PYTHONPATH"] = pythonpath
    return env


def cold_times(
    commands: dict[str, list[str]], runs: int, pythonpaths: dict[str, str] | None = None
) -> dict[str, tuple[float, float]]:
    """Median wall and CPU times of fresh processes running each command, seconds, after one
    warm-up round; a command named in ``pythonpaths`` runs with that ``PYTHONPATH``."""
    envs = {name: _environment((pythonpaths or {}).get(name)) for name in commands}
    times: dict[str, list[tuple[float, float]]] = {name: [] for name in commands}
    for k in range(runs + 1):
        for name, command in commands.items():
            cpu, start = _cpu_children(), time.perf_counter()
            done = subprocess.run(
                command, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, env=envs[name]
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


def _package(pythonpath: str | None = None) -> str:
    """The folder of the ``hardpoints.cli`` a timed process imports (with ``PYTHONPATH`` if given)."""
    code = "import hardpoints.cli, pathlib; print(pathlib.Path(hardpoints.cli.__file__).parent)"
    done = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True, env=_environment(pythonpath)
    )
    return done.stdout.strip()


#: The rows timed for the tree given by ``--against`` too, named ``(against) ...`` there.
AGAINST = {
    "  + hardpoints.cli (click)": "+ hardpoints.cli (click)",
    "hardpoints --help": "hardpoints --help",
    "hardpoints identify (example)": "hardpoints identify (example)",
}


def run(repeat: int, quick: bool, against: str | None = None) -> list[Line]:
    runs = max(1, min(repeat, 2)) if quick else max(3, min(repeat, 10))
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
        pythonpaths = {}
        if against is not None:
            for name, shown in AGAINST.items():
                commands[f"  (against) {shown}"] = commands[name]
                pythonpaths[f"  (against) {shown}"] = against
        seconds = cold_times(commands, runs, pythonpaths)
    wall_floor, cpu_floor = seconds[FLOOR]
    print(f"cold start, median of {runs} fresh processes after one warm-up ({' '.join(hardpoints)}):")
    print(f"  hardpoints from {_package()}" + (f"; (against): from {_package(against)}" if against else ""))
    width = max(34, *(len(name) for name in seconds))
    print(f"  {'':<{width}} {'wall s':>7} {'over floor':>11} {'CPU s':>7} {'over floor':>11}")
    for name, (wall, cpu) in seconds.items():
        print(f"  {name:<{width}} {wall:7.3f} {wall - wall_floor:+11.3f} {cpu:7.3f} {cpu - cpu_floor:+11.3f}")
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
        if name.startswith("hardpoints") and name not in pythonpaths
    ]


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--against", metavar="SRC", help="time another tree's command line too (its PYTHONPATH)"
    )
    parser.add_argument("--repeat", type=int, default=5, help="fresh processes per command (3 to 10)")
    arguments = parser.parse_args()
    print_table(run(arguments.repeat, quick=False, against=arguments.against))  # its rows of run.py's table
