"""The simulator's ideal joint types: what each needs, the constraint rows it makes, and the
identification type it is measured as.

The simulator's joints are not the identification's (:data:`hardpoints.joints.JOINT_TYPES`): it
has a ``fixed`` joint the identification has no use for, and no sphere-on-line or elastic joint
(a tie rod on its rack, a strut's top mount and a bushing are several elements of a model).
This table is the one place that relates the two: a joint between two measured bodies of a
model without a ``[[mechanism]]`` table is identified as its type's ``measured_as``, a bushing as
:data:`BUSHING_MEASURED_AS`; ``tests/joints/test_registry.py`` checks that each is a registered
identification type with the same axes.

Constraint rows (``sim/_solver.py``), with ``a`` and ``b`` the joint's two bodies, ``axis`` fixed in
``a``, ``axis2`` fixed in ``b``, and ``e1``, ``e2`` two unit vectors completing ``axis`` to a
right-handed basis (the global axes for a joint without an axis), carried by both bodies:

- ``shares_centre``: 3 rows, the centre carried by ``b`` stays at the centre carried by ``a``;
- ``perpendicular``: one row per pair ``(u, v)``, direction ``u`` of ``a`` stays perpendicular to
  direction ``v`` of ``b`` (as in the design position);
- ``on_axis``: 2 rows, the centre carried by ``b`` stays on the axis line of ``a`` (in the planes
  normal to ``e1`` and ``e2`` through the centre carried by ``a``);
- ``drivable``: with a ``drive``, one row more, the travel of ``b`` along the axis is the input.
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["BUSHING_MEASURED_AS", "SIM_JOINT_TYPES", "SimJointType"]


@dataclass(frozen=True)
class SimJointType:
    """One ideal joint type of the simulator (see the module docstring for the rows).

    Attributes
    ----------
    name : str
        As written in a model file (``[[joints]] type``).
    axis : bool
        It needs an ``axis`` (fixed in its first body).
    axis2 : bool
        It needs an ``axis2`` (fixed in its second body, perpendicular to ``axis``).
    drivable : bool
        An input may prescribe its travel along the axis (``drive``).
    shares_centre : bool
        The two bodies keep their centres together (3 rows).
    perpendicular : tuple of (str, str)
        Pairs of a direction of the first body and one of the second that stay perpendicular, each
        among ``"axis"``, ``"axis2"``, ``"e1"``, ``"e2"`` (1 row each).
    on_axis : bool
        The second body's centre stays on the first body's axis line (2 rows).
    measured_as : str or None
        The identification type (:data:`hardpoints.joints.JOINT_TYPES`) that finds it between two
        measured bodies; None for a joint that is not identified (``fixed``).
    """

    name: str
    axis: bool
    axis2: bool
    drivable: bool
    shares_centre: bool
    perpendicular: tuple[tuple[str, str], ...]
    on_axis: bool
    measured_as: str | None

    @property
    def n_rows(self) -> int:
        """Scalar constraint rows (the degrees of freedom it removes), without a drive."""
        return 3 * self.shares_centre + len(self.perpendicular) + 2 * self.on_axis


_KEEPS_AXIS = (("axis", "e1"), ("axis", "e2"))  # b's copy of the axis stays parallel to a's
_NO_TWIST = (("e1", "e2"),)  # and b does not turn about it

#: The simulator's joint types by name. Columns: axis, axis2, drivable, shares the centre,
#: perpendicular pairs, on the axis line, identified as.
SIM_JOINT_TYPES: dict[str, SimJointType] = {
    t.name: t
    for t in (
        SimJointType("spherical", False, False, False, True, (), False, "spherical"),
        SimJointType("revolute", True, False, False, True, _KEEPS_AXIS, False, "revolute"),
        SimJointType("universal", True, True, False, True, (("axis", "axis2"),), False, "universal"),
        SimJointType("cylindrical", True, False, False, False, _KEEPS_AXIS, True, "cylindrical"),
        SimJointType("prismatic", True, False, True, False, _KEEPS_AXIS + _NO_TWIST, True, "prismatic"),
        SimJointType("fixed", False, False, False, True, _KEEPS_AXIS + _NO_TWIST, False, None),
    )
}

#: The identification type of a bushing between two measured bodies (without ``[[mechanism]]``).
BUSHING_MEASURED_AS = "elastic"
