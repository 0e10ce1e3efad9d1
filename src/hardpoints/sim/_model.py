"""The model: bodies, hardpoints, marks, joints, bushings, springs, loads.

Objects only: a model file (TOML, documented in ``docs/simulator.md``) is read and checked into
these by :mod:`hardpoints.io.model`. Every coordinate is in the design position, in the global
frame (mm); every body frame coincides with the global frame in the design position, so a body's
design coordinates are also its local coordinates.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

__all__ = [
    "BUSHING_LAWS",
    "Body",
    "Bushing",
    "IdealJoint",
    "IdentifiedJoint",
    "Load",
    "MAX_MODEL_NUMBER",
    "Model",
    "Spring",
]

#: The largest stiffness, rate, preload, input or force a model may give (N, N/mm, N*mm/rad...):
#: beyond it a number is a unit or typing error, and the solver's arithmetic would overflow.
MAX_MODEL_NUMBER = 1e15

#: The bushing laws a model may choose (``[[bushings]] law``; ``docs/simulator.md``, "The bushing
#: formulation"): ``"rotation_vector"``, the stiffness acting in the outer sleeve's axes, the force
#: at the inner sleeve's centre (the default); ``"intrinsic"``, the stiffness acting on the SE(3)
#: logarithm of the relative pose in the mid-frame, the force at the mid-point (the intrinsic
#: formulation of Exudyn's ``RigidBodySpringDamper``).
BUSHING_LAWS = ("rotation_vector", "intrinsic")


@dataclass(frozen=True, eq=False)
class Body:
    """A rigid body.

    Parameters
    ----------
    name : str
    mark_names : tuple of str
        Labels of the marks made on the body (empty for a hidden body).
    marks : ndarray, shape (M, 3), mm
        Design coordinates of the marks.
    """

    name: str
    mark_names: tuple[str, ...]
    marks: np.ndarray

    @property
    def measured(self) -> bool:
        """True if the body carries marks (it appears in the measurement)."""
        return bool(self.mark_names)


@dataclass(frozen=True, eq=False)
class IdealJoint:
    """An ideal joint between two bodies.

    Parameters
    ----------
    name : str
    type : str
        One of :data:`~hardpoints.sim.SIM_JOINT_TYPES`.
    bodies : tuple of str, length 2
        ``(a, b)``; the axis is fixed in ``a``, ``axis2`` (universal) in ``b``.
    centre : ndarray, shape (3,), mm
        Joint centre in the design position (for an axis joint: a point of the axis).
    axis : ndarray, shape (3,), optional
        Unit axis fixed in body ``a`` (revolute, universal, cylindrical, prismatic).
    axis2 : ndarray, shape (3,), optional
        Universal joint: unit axis fixed in body ``b``, perpendicular to ``axis``.
    drive : str, optional
        Prismatic joint only: the input whose value (mm) is the prescribed displacement of
        ``b`` relative to ``a`` along ``axis``, from the design position.
    """

    name: str
    type: str
    bodies: tuple[str, str]
    centre: np.ndarray
    axis: np.ndarray | None = None
    axis2: np.ndarray | None = None
    drive: str | None = None


@dataclass(frozen=True, eq=False)
class Bushing:
    """A linear 6-DOF rubber bushing, force-free in the design position.

    Parameters
    ----------
    name : str
    bodies : tuple of str, length 2
        ``(a, b)``: outer sleeve on ``a`` (usually the chassis), inner sleeve on ``b``.
    centre : ndarray, shape (3,), mm
    R_design_bushing : ndarray, shape (3, 3)
        Bushing axes in the design position: columns axial, radial 1, radial 2.
    stiffness : ndarray, shape (6,)
        Diagonal stiffness in the bushing axes: translations (axial, radial, radial) in N/mm,
        rotations (torsional, conical, conical) in N*mm/rad.
    law : str
        One of :data:`BUSHING_LAWS`: how the deflection is measured and the stiffness applied.
    """

    name: str
    bodies: tuple[str, str]
    centre: np.ndarray
    R_design_bushing: np.ndarray
    stiffness: np.ndarray
    law: str = "rotation_vector"


@dataclass(frozen=True, eq=False)
class Spring:
    """A linear coil spring between a point of body ``a`` and a point of body ``b``.

    The compression force is ``preload + rate * (design_length - length)`` (N).

    Parameters
    ----------
    name : str
    bodies : tuple of str, length 2
    points : ndarray, shape (2, 3), mm
        Seat on ``a`` and seat on ``b`` in the design position.
    rate : float, N/mm
    preload : float, N
        Compression force in the design position (``rate * (free_length - design_length)``
        when the file gives a free length).
    """

    name: str
    bodies: tuple[str, str]
    points: np.ndarray
    rate: float
    preload: float

    @property
    def design_length(self) -> float:
        """Distance between the two seats in the design position, mm."""
        return float(np.linalg.norm(self.points[1] - self.points[0]))


@dataclass(frozen=True, eq=False)
class Load:
    """An external force of fixed direction at a point of a body.

    Parameters
    ----------
    name : str
    body : str
    point : ndarray, shape (3,), mm
    vector : ndarray, shape (3,)
        The force in N if ``input`` is None; otherwise the unit direction, scaled by the
        value of the input (N) in each load case.
    input : str, optional
    """

    name: str
    body: str
    point: np.ndarray
    vector: np.ndarray
    input: str | None = None


@dataclass(frozen=True, eq=False)
class IdentifiedJoint:
    """A joint that ``hardpoints.identify`` should find, and where its truth comes from.

    Parameters
    ----------
    name, type : str
        ``type`` is an identification type (``spherical``, ``elastic``, ``strut``...).
    parts : tuple of str, length 2
        ``(S1, S2)``, both measured bodies.
    location : str
        Name of the joint or bushing whose centre, carried by its first body, is the true
        location in the reference configuration.
    axis : str, optional
        Name of the joint whose axis (carried by its first body) is the true axis.
    axis2 : str, optional
        Name of the universal joint whose second axis (carried by its second body) is the
        true ``axis2``.
    guess : ndarray, shape (3,), optional
        Passed to the mechanism file.
    """

    name: str
    type: str
    parts: tuple[str, str]
    location: str
    axis: str | None = None
    axis2: str | None = None
    guess: np.ndarray | None = None


@dataclass(frozen=True, eq=False)
class Model:
    """A suspension model, as read from a model file.

    Parameters
    ----------
    name, description : str
    ground : str
        The body that does not move (the chassis).
    bodies : tuple of Body
        The ground first.
    joints, bushings, springs, loads : tuples of the element types
    mechanism : tuple of IdentifiedJoint
    inputs : dict of str to float
        Every input (load magnitude in N, drive in mm) and its value in the reference load case.
    hardpoints : dict of str to ndarray (3,)
    source : str
    fit_free : tuple of str
        The ``[fit] free`` list: what ``hardpoints.fit`` may change (hardpoint names and
        ``<element>.<key>`` numeric keys, see :data:`hardpoints.io.model.FIT_KEYS`); empty without
        a ``[fit]`` table.
        The simulator ignores it.
    suspension : SuspensionSpec or None
        The ``[suspension]`` table, passed to the simulated mechanism (the simulator ignores it).
    document : dict
        The parsed TOML the model was read from (empty for a model built in memory): the fit
        derives a model with new values from it, so that hardpoints named in directions, spring
        lengths and free lengths follow them as they do in the file.
    """

    name: str
    description: str
    ground: str
    bodies: tuple[Body, ...]
    joints: tuple[IdealJoint, ...]
    bushings: tuple[Bushing, ...]
    springs: tuple[Spring, ...]
    loads: tuple[Load, ...]
    mechanism: tuple[IdentifiedJoint, ...]
    inputs: dict[str, float]
    hardpoints: dict[str, np.ndarray]
    source: str
    fit_free: tuple[str, ...] = ()
    suspension: Any = None
    document: dict[str, Any] = field(default_factory=dict, repr=False)

    @property
    def body_names(self) -> tuple[str, ...]:
        """Body names, the ground first."""
        return tuple(body.name for body in self.bodies)

    def element(self, name: str) -> IdealJoint | Bushing:
        """The joint or bushing called ``name``."""
        for item in self.joints + self.bushings:
            if item.name == name:
                return item
        raise KeyError(name)
