"""Elastokinematic identification: fit a suspension model's free parameters to CMM marks.

``hardpoints.identify`` locates joints from the marks alone, with no model; ``hardpoints.fit``
starts from a model in the simulator's format (:mod:`hardpoints.sim`, read by
:func:`hardpoints.io.read_model`) and finds the free
hardpoints, stiffnesses and preloads (its ``[fit] free`` list) for which the model's static
equilibria, under the loads of every measured load case, reproduce the measured marks. The marks'
design coordinates and one rigid motion of the scene per load case (the car body moves, the CMM
is placed again) are unknowns too. See ``docs/fit.md``.

Example
-------
>>> from hardpoints import io, sim
>>> from hardpoints.fit import Loads, fit
>>> truth = io.read_model("mcpherson")
>>> simulation = sim.simulate(truth, fz=[1000, 4000, 7000], rack=[-40, 0, 40])   # doctest: +SKIP
>>> start = io.read_model("corner.toml")   # the start model, with a [fit] table  # doctest: +SKIP
>>> result = fit(simulation.measurement, start, Loads.from_simulation(simulation))  # doctest: +SKIP

Units: mm, N, N/mm, N*mm/rad. Frames: ``R_a_b`` maps frame b to frame a, as everywhere; the
fitted scene motion ``R_cmm_chassis`` maps the model's chassis (design) frame to the CMM frame
of a load case.
"""

from ._fit import fit
from ._information import FitInformation, Marginal, load_case_information
from ._loads import Loads, load_inputs
from ._parameters import Parameter, Parameters, free_parameters, perturbed_model
from ._result import FIT_SCHEMA, FitParameter, FitResult, FitWeakDirection

__all__ = [
    "FIT_SCHEMA",
    "FitInformation",
    "FitParameter",
    "FitResult",
    "FitWeakDirection",
    "Loads",
    "Marginal",
    "Parameter",
    "Parameters",
    "fit",
    "free_parameters",
    "load_case_information",
    "load_inputs",
    "perturbed_model",
]
