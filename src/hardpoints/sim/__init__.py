"""Elastokinematic simulation of a suspension: the virtual test bench of the paper.

A quasi-static solver for rigid bodies held by ideal joints, linear 6-DOF rubber bushings
and coil springs, loaded by point forces and driven joints; model files in TOML (see
``docs/simulator.md``); simulated CMM measurements with their truth.

Frames: every body's frame coincides with the global frame in the design position.
``R_a_b``, ``t_a_b`` map coordinates in frame b to frame a: ``x_a = R_a_b @ x_b + t_a_b``; a
body pose ``R_g_b``, ``t_g_b`` maps its design coordinates to the global frame. Units: mm,
N, N*mm, N/mm, N*mm/rad; arrays carry the batch (load case) dimension first.

Examples
--------
>>> from hardpoints import sim
>>> simulation = sim.simulate("mcpherson", fz=[1000, 4000, 7000], rack=[-40, 0, 40])
>>> from hardpoints.io import write_simulation
>>> paths = write_simulation(simulation, "out/marks")   # doctest: +SKIP

The simulator computes and writes nothing: the files of a simulation are
:mod:`hardpoints.io.simulation`'s (``simulation_paths``, ``simulation_files``, ``write_simulation``).
``hardpoints.sim.write_simulation`` remains for compatibility, loaded on first use.
"""

from ._model import (
    Body,
    Bushing,
    IdealJoint,
    IdentifiedJoint,
    Load,
    Model,
    Spring,
    builtin_models,
    load_model,
    parse_model,
)
from ._simulate import Simulation, simulate
from ._solver import (
    Equilibrium,
    SimulationError,
    SimulationWarning,
    check_mobility,
    residual_wrenches,
    solve,
)

__all__ = [
    "Body",
    "Bushing",
    "Equilibrium",
    "IdealJoint",
    "IdentifiedJoint",
    "Load",
    "Model",
    "Simulation",
    "SimulationError",
    "SimulationWarning",
    "Spring",
    "builtin_models",
    "check_mobility",
    "load_model",
    "parse_model",
    "residual_wrenches",
    "simulate",
    "solve",
    "write_simulation",
]


def __getattr__(name: str):
    # Compatibility (PEP 562): the writer lives in hardpoints.io, imported on first use only.
    if name == "write_simulation":
        from ..io.simulation import write_simulation

        return write_simulation
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
