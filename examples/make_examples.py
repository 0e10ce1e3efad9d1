"""Regenerate the example data sets shipped in this folder.

    python examples/make_examples.py [FOLDER]

(FOLDER: where to write the two data sets, default this folder; ``tests/test_example_data.py``
writes them to a temporary folder and compares them with the shipped ones number by number, since
the last bits of a floating-point result may differ on another CPU.)

``pseudo_mcpherson/``: the exact synthetic pseudo-McPherson-like corner of
``hardpoints.testing.pseudo_mcpherson`` (9 positions: wheel travel -30/0/+30 mm times rack travel
-40/0/+40 mm), its car body moved and the CMM re-placed between load cases, with 0.02 mm
Gaussian noise on every coordinate (seed 2027). ``truth.json`` holds the true joints: a
``hardpoints.result/2`` document of kind ``"truth"`` (``hardpoints.read_result`` reads it). The
three files are written all or nothing.

``mcpherson_fit/``: what a K&C rig gives for ``hardpoints fit``: the built-in ``mcpherson`` model
simulated in the paper's 9 load cases (Fz = 1, 4, 7 kN x rack = -40, 0, +40 mm), the scene moved
per load case, 0.02 mm noise (seed 2027): ``marks.csv``, ``loads.csv`` (the tyre force and the rack
travel of each load case), ``corner.toml`` (the model with its ``[fit] free`` hardpoints moved 3-8 mm
and its free stiffnesses multiplied by 0.6-1.5: the nominal model a user starts from) and
``truth.json`` (the true joints).
"""

import sys
from pathlib import Path

import numpy as np

import hardpoints as hp
from hardpoints import sim
from hardpoints.fit import Loads, perturbed_model
from hardpoints.io import check_outputs, write_outputs
from hardpoints.io.csv import measurement_csv_text
from hardpoints.io.fit import model_toml
from hardpoints.io.loads import loads_csv_text
from hardpoints.io.model import read_model
from hardpoints.io.result import result_contents
from hardpoints.result import JointResult, Result
from hardpoints.testing import pseudo_mcpherson

HERE = Path(__file__).parent
SEED, NOISE_MM = 2027, 0.02


def truth_of(scene) -> Result:
    """The true joints of the scene as a result of kind ``"truth"`` (locations and axes, mm)."""
    measurement = scene.measurement
    n = len(measurement.load_cases)
    joints = []
    for spec in scene.mechanism.joints:
        true = scene.truth[spec.name]
        joints.append(
            JointResult(
                name=spec.name,
                type=spec.type,
                parts=tuple(spec.parts),
                location=np.asarray(true["location"], dtype=float),
                axis=None if true["axis"] is None else np.asarray(true["axis"], dtype=float),
                residuals_mm=np.full(n, np.nan),
                trajectory_mm=np.full((n, 3), np.nan),
                estimator=None,
            )
        )
    return Result(
        mechanism=scene.mechanism.name,
        source="hardpoints.testing.pseudo_mcpherson",
        reference_load_case=measurement.reference,
        load_cases=measurement.load_cases,
        noise_mm=float("nan"),
        noise_source="not applicable: the truth of a synthetic data set",
        parts=[],
        joints=joints,
        uncertainty_method="none",
        kind="truth",
        simulation={
            "generator": "hardpoints.testing.pseudo_mcpherson (rigid kinematics, every joint exact)",
            "seed": SEED,
            "noise_mm": NOISE_MM,
            "body_motion": True,
            "load_cases": "wheel-centre travel 0, -30, +30 mm times rack travel 0, -40, +40 mm "
            "(the rack varying fastest); the reference is the first",
            "written_by": "examples/make_examples.py",
        },
    )


def main(root: Path = HERE) -> None:
    """Write ``pseudo_mcpherson/`` and ``mcpherson_fit/`` under ``root``."""
    folder = root / "pseudo_mcpherson"
    folder.mkdir(parents=True, exist_ok=True)
    scene = pseudo_mcpherson(np.random.default_rng(SEED), noise_mm=NOISE_MM, body_motion=True)
    paths = {name: folder / name for name in ("marks.csv", "mechanism.toml", "truth.json")}
    outputs = check_outputs(paths)
    truth, _ = result_contents(truth_of(scene), paths["truth.json"], sidecar=False, indent=2)
    write_outputs(
        [
            (outputs["marks.csv"], measurement_csv_text(scene.measurement)),
            (outputs["mechanism.toml"], scene.mechanism.to_toml()),
            (outputs["truth.json"], truth),
        ]
    )
    assert hp.read_result(paths["truth.json"]).kind == "truth"
    fit_example(root)


def fit_example(root: Path = HERE) -> None:
    """``mcpherson_fit/``: marks, loads, a nominal model and the truth (see the module docstring)."""
    folder = root / "mcpherson_fit"
    folder.mkdir(parents=True, exist_ok=True)
    simulation = sim.simulate(
        read_model("mcpherson"),
        fz=[1000, 4000, 7000],
        rack=[-40, 0, 40],
        noise_mm=NOISE_MM,
        seed=SEED,
        body_motion=True,
    )
    names = ("marks.csv", "loads.csv", "corner.toml", "truth.json")
    outputs = check_outputs({name: folder / name for name in names})
    start = perturbed_model(simulation.model, SEED)
    comment = "the built-in mcpherson, its [fit] free parameters moved at random (examples/make_examples.py)"
    truth, _ = result_contents(simulation.truth, folder / "truth.json", sidecar=False, indent=2)
    write_outputs(
        [
            (outputs["marks.csv"], measurement_csv_text(simulation.measurement)),
            (outputs["loads.csv"], loads_csv_text(Loads.from_simulation(simulation))),
            (outputs["corner.toml"], model_toml(start, comment)),
            (outputs["truth.json"], truth),
        ]
    )


if __name__ == "__main__":
    main(Path(sys.argv[1]) if len(sys.argv) > 1 else HERE)
