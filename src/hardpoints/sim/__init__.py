"""Elastokinematic simulation of a suspension: the virtual test bench of the paper.

A quasi-static solver for rigid bodies held by ideal joints, linear 6-DOF rubber bushings
and coil springs, loaded by point forces and driven joints; simulated CMM measurements with
their truth. The simulator takes a :class:`Model` and reads and writes no file: model files
(TOML, ``docs/simulator.md``; the built-in ones are ``models/*.toml`` here) are read by
:func:`hardpoints.io.read_model`, a simulation's files written by
:func:`hardpoints.io.write_simulation`.

Frames: every body's frame coincides with the global frame in the design position.
``R_a_b``, ``t_a_b`` map coordinates in frame b to frame a: ``x_a = R_a_b @ x_b + t_a_b``; a
body pose ``R_g_b``, ``t_g_b`` maps its design coordinates to the global frame. Units: mm,
N, N*mm, N/mm, N*mm/rad; arrays carry the batch (load case) dimension first.

Examples
--------
>>> from hardpoints import io, sim
>>> model = io.read_model("mcpherson")
>>> simulation = sim.simulate(model, fz=[1000, 4000, 7000], rack=[-40, 0, 40])
>>> paths = io.write_simulation(simulation, "out/marks")   # doctest: +SKIP
"""

from ._joints import BUSHING_MEASURED_AS, SIM_JOINT_TYPES, SimJointType
from ._model import (
    BUSHING_LAWS,
    Body,
    Bushing,
    IdealJoint,
    IdentifiedJoint,
    Load,
    Model,
    Spring,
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
    "BUSHING_LAWS",
    "BUSHING_MEASURED_AS",
    "SIM_JOINT_TYPES",
    "SimJointType",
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
    "check_mobility",
    "residual_wrenches",
    "simulate",
    "solve",
]
