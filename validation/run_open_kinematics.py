"""Load hardpoints' open-kinematics exports through open-kinematics' own reader and compare.

open-kinematics (github.com/nickmccleery/open-kinematics) needs Python >= 3.12 and numpy, scipy,
pydantic, pyyaml; hardpoints runs on an older Python, so the reader runs in a Python of its own::

    python validation/run_open_kinematics.py --checkout /path/to/open-kinematics --python /path/to/python3.13

For each of two simulated corners (the built-in ``mcpherson``, the paper's pseudo-McPherson with
two lower links, and the built-in ``double-wishbone`` with a ``[suspension]`` table added), this
identifies the joints from the simulated marks (0.02 mm noise), exports the corner with
``hardpoints export --format open-kinematics`` (no vehicle file: the placeholders), then, in the
other Python, loads the file with ``kinematics.cli.io.loaders.load_geometry``, solves it at the
reference (wheel travel and rack travel 0, with a +-1 mm wheel-travel step either side for the
bump steer) and prints its kingpin inclination, caster, scrub radius, mechanical trail and bump
steer beside hardpoints' identified values.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

import hardpoints as hp
from hardpoints import sim
from hardpoints.io import export_text
from hardpoints.io.model import read_model
from hardpoints.suspension_spec import SuspensionSpec

#: The double-wishbone model has no [suspension] table: this one (its wheel centre outboard of
#: its upright, ground 300 mm below).
DOUBLE_WISHBONE_WHEEL = SuspensionSpec(
    upright="upright",
    wheel_centre=np.array([0.0, 780.0, 300.0]),
    spin_axis=np.array([0.0, 1.0, 0.0]),
    contact_patch=np.array([0.0, 780.0, 0.0]),
    side="left",
    axle="front",
    chassis="chassis",
)

#: Run in open-kinematics' Python: load, solve at the reference, print the metrics as JSON.
_READER = r"""
import json, sys
from pathlib import Path
from kinematics.cli.io.loaders import load_geometry
from kinematics.core.input import build_sweep
from kinematics.core.sweep import solve_sweep, compute_sweep_metrics
suspension = load_geometry(Path(sys.argv[1]))
targets = [
    {"point": "wheel_center", "direction": {"axis": "z"}, "mode": "relative", "start": -1.0, "stop": 1.0},
    {"point": "trackrod_inboard", "direction": {"axis": "y"}, "mode": "relative", "start": 0.0, "stop": 0.0},
]
config = build_sweep({"version": 1, "steps": 3, "targets": targets}, suspension)
states, _ = solve_sweep(suspension, config)
row = compute_sweep_metrics(suspension, config, states).rows[1]
print(json.dumps({k: row[k] for k in ("kpi", "caster", "scrub_radius", "mechanical_trail",
                                      "deriv_roadwheel_angle_wrt_hub_z")}))
"""

_ROWS = (
    ("kingpin inclination (deg)", "kingpin_inclination_deg", "kpi"),
    ("caster (deg)", "caster_deg", "caster"),
    ("scrub radius (mm)", "scrub_radius_mm", "scrub_radius"),
    ("mechanical trail (mm)", "mechanical_trail_mm", "mechanical_trail"),
)


def corners() -> dict[str, object]:
    """name -> an identified result with [suspension] characteristics."""
    out = {}
    for model, wheel in (("mcpherson", None), ("double-wishbone", DOUBLE_WISHBONE_WHEEL)):
        simulation = sim.simulate(
            read_model(model), fz=[1000.0, 4000.0, 7000.0], rack=[-40.0, 0.0, 40.0], noise_mm=0.02, seed=3
        )
        mechanism = simulation.mechanism
        if wheel is not None:
            mechanism = dataclasses.replace(mechanism, suspension=wheel)
        out[model] = hp.identify(simulation.measurement, mechanism)
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--checkout", required=True, type=Path, help="an open-kinematics checkout")
    parser.add_argument("--python", required=True, help="a Python that can import its dependencies")
    args = parser.parse_args(argv)
    env = dict(os.environ, PYTHONPATH=str(args.checkout.resolve() / "src"))
    commit = subprocess.run(
        ["git", "-C", str(args.checkout), "rev-parse", "HEAD"], capture_output=True, text=True
    ).stdout.strip()
    print(f"open-kinematics at {commit or 'an unknown commit'} ({args.checkout})")
    worst = {"deg": 0.0, "mm": 0.0}
    with tempfile.TemporaryDirectory() as folder:
        for name, result in corners().items():
            text, _ = export_text(result, "open-kinematics")
            path = Path(folder) / f"{name}.yaml"
            path.write_text(text)
            run = subprocess.run(
                [args.python, "-c", _READER, str(path)], capture_output=True, text=True, env=env
            )
            if run.returncode != 0:
                print(f"{name}: open-kinematics refused the file:\n{run.stderr}")
                return 1
            theirs = json.loads(run.stdout)
            ours = result.suspension.reference
            sigma = result.suspension.reference_sigma
            print(f"\n{name}: loaded by load_geometry, solved at the reference")
            print(f"  {'':28} {'hardpoints (1 sigma)':>24} {'open-kinematics':>16} {'difference':>11}")
            for label, key, their_key in _ROWS:
                diff = theirs[their_key] - ours[key]
                unit = "deg" if "deg" in key else "mm"
                worst[unit] = max(worst[unit], abs(diff))
                shown = f"{ours[key]:.3f} ({sigma[key]:.3f})"
                print(f"  {label:28} {shown:>24} {theirs[their_key]:16.3f} {diff:+11.3f}")
            bump = result.suspension.curves.get("bump_steer_deg_per_m")
            ours_bump = "n/a" if bump is None else f"{bump.slope:.2f} ({bump.sigma:.2f})"
            their_bump = 1000.0 * theirs["deriv_roadwheel_angle_wrt_hub_z"]
            line = f"  {'bump steer (deg/m)':28} {ours_bump:>24} {their_bump:16.2f}"
            print(f"{line}   (sign conventions may differ)")
    print(f"\nlargest difference: {worst['deg']:.3f} deg (aim 0.2), {worst['mm']:.3f} mm (aim 1)")
    return 0 if worst["deg"] <= 0.2 and worst["mm"] <= 1.0 else 1


if __name__ == "__main__":
    sys.exit(main())
