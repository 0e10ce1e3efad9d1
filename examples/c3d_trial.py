"""A simulated optical-tracking trial as a C3D file: the input of ``hardpoints identify trial.c3d``.

    python examples/c3d_trial.py [--output trial.c3d] [--noise 0.05] [--seed 1]

The built-in ``mcpherson`` corner (``hardpoints.sim``) is loaded with a vertical tyre force of
1 to 7 kN in 7 steps times a rack travel of -40, 0 and +40 mm (21 load cases), its marks measured
with Gaussian noise; ``hardpoints.io.c3d.measurement_c3d_content`` writes them as one frame per load
case (the reference load case, 4 kN and rack 0, is frame 1), markers labelled ``part.mark``, in
mm. Beside it, ``trial.mechanism.toml`` lists the joints to identify. Needs ezc3d
(``pip install "hardpoints[c3d]"``).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from hardpoints import sim
from hardpoints.io import check_outputs, write_outputs
from hardpoints.io.c3d import measurement_c3d_content
from hardpoints.io.model import read_model


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--output", default="trial.c3d", help="the C3D file (its mechanism file beside it)")
    parser.add_argument("--noise", type=float, default=0.05, help="mark noise, mm (1-sigma)")
    parser.add_argument("--seed", type=int, default=1)
    args = parser.parse_args(argv)
    output = Path(args.output)
    mechanism = output.with_suffix(".mechanism.toml")
    checked = check_outputs({"the C3D file": output, "the mechanism file": mechanism})  # before the work
    simulation = sim.simulate(
        read_model("mcpherson"),
        fz=np.linspace(1000.0, 7000.0, 7),
        rack=[-40.0, 0.0, 40.0],
        noise_mm=args.noise,
        seed=args.seed,
    )
    c3d = measurement_c3d_content(simulation.measurement, checked["the C3D file"])
    text = f"# mechanism of {simulation.model.name}, for {output.name}\n" + simulation.mechanism.to_toml()
    write_outputs([(checked["the C3D file"], c3d), (checked["the mechanism file"], text)])  # all or nothing
    cases = len(simulation.load_cases)
    print(f"wrote {output} ({cases} frames, frame 1 = load case {simulation.reference}) and {mechanism}")


if __name__ == "__main__":
    main()
