"""Models with a [fit] table, perturbed starts and simulated measurements for the fit's tests.

The truth is always the simulator's own model: a test fits a start model perturbed from it and
compares the fitted values with the values the marks were simulated with.
"""

from __future__ import annotations

import copy
import functools

from hardpoints import sim
from hardpoints.fit import Loads, perturbed_model
from hardpoints.io.model import model_from_document, read_model

#: The paper's 9 load cases.
FZ = [1000.0, 4000.0, 7000.0]
RACK = [-40.0, 0.0, 40.0]


def model_with_free(name: str, free: list[str], **changes) -> sim.Model:
    """The built-in model ``name`` with ``[fit] free = free`` (and top-level document changes)."""
    document = copy.deepcopy(read_model(name).document)
    document["fit"] = {"free": list(free)}
    document.update(changes)
    return model_from_document(document, f"{name} (fit test)")


def perturbed(model: sim.Model, seed: int) -> sim.Model:
    """``model`` with every free hardpoint moved 3 to 8 mm in a random direction and every free
    stiffness or rate multiplied by 0.6 to 1.5 (the marks are left as they are: they are fitted)."""
    return perturbed_model(model, seed, hardpoint_mm=(3.0, 8.0), factor=(0.6, 1.5))


def simulated(model: sim.Model, noise_mm: float = 0.0, seed: int = 0) -> tuple[sim.Simulation, Loads]:
    """The paper's 9 load cases of ``model``, body motion on, and their loads."""
    simulation = sim.simulate(model, fz=FZ, rack=RACK, body_motion=True, noise_mm=noise_mm, seed=seed)
    return simulation, Loads.from_simulation(simulation)


@functools.cache
def small_fit():
    """One cheap noisy fit, shared by the tests of the files: the double wishbone's lower ball joint
    and spring rate, 0.02 mm of noise. Returns (truth model, simulation, loads, result)."""
    from hardpoints.fit import fit

    truth = model_with_free("double-wishbone", ["lower_ball", "coil_over.rate"])
    simulation, loads = simulated(truth, noise_mm=0.02, seed=0)
    return truth, simulation, loads, fit(simulation.measurement, perturbed(truth, 0), loads)
