"""A small fleet for ``hardpoints batch``: the example corner measured on a few cars.

    python examples/make_fleet.py FOLDER [--cars 4]

Writes ``FOLDER/car01/marks.csv``, ``FOLDER/car02/marks.csv``, ... : the pseudo-McPherson corner
of ``hardpoints.testing`` (the construction of ``examples/pseudo_mcpherson``: 9 load cases, the
scene moved per load case), each car with 0.02 mm of noise of its own seed (the car's number),
and ``FOLDER/mechanism.toml``, the mechanism of them all. Every car has the same true joints: the
spread of the fleet page (``fleet.html``) is the measurement noise alone. The files are written
all or nothing; ``FOLDER`` and its subfolders are created.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from hardpoints.io import check_outputs, write_outputs
from hardpoints.io.csv import measurement_csv_text
from hardpoints.testing import pseudo_mcpherson

NOISE_MM = 0.02


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("folder", type=Path, help="where the cars go")
    parser.add_argument("--cars", type=int, default=4, help="how many cars (default 4)")
    args = parser.parse_args(argv)
    files = {}
    for car in range(1, args.cars + 1):
        scene = pseudo_mcpherson(np.random.default_rng(car), noise_mm=NOISE_MM, body_motion=True)
        files[args.folder / f"car{car:02d}" / "marks.csv"] = measurement_csv_text(scene.measurement)
    files[args.folder / "mechanism.toml"] = scene.mechanism.to_toml()
    for path in files:
        path.parent.mkdir(parents=True, exist_ok=True)
    outputs = check_outputs({str(path): path for path in files})
    write_outputs((outputs[str(path)], text) for path, text in files.items())
    print(f"{args.cars} cars in {args.folder}/ (car01/marks.csv ...) and {args.folder}/mechanism.toml")


if __name__ == "__main__":
    main()
