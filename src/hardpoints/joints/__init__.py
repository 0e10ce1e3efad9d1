"""Joint types: what each one is, and its estimator; one family per module.

A :class:`JointType` is the single description of a joint type that the pipeline, the
uncertainty, the fit, the demo, the report, the exports and the test constructions read: what it
reports (a location, an axis, a second axis), how (a point of an axis, a slide per load case,
an approximate location of an elastic element, with the factors of its model-error bound), and
its four functions:

- ``solve(R_1_2 (K, L, 3, 3), t_1_2 (K, L, 3), context, start=None) -> Params``: the estimate for
  a batch of K motions. The nominal estimate is one motion; the Monte Carlo draws are K motions
  started at the nominal; both go through this one function.
- ``linearize(params, context, motion) -> Linearization``: the estimate's optimality
  conditions, which :mod:`hardpoints.uncertainty` differentiates (implicit function theorem).
- ``describe(params, motion, context) -> JointEstimate``: residuals, singular values, notes and
  type-specific figures of the nominal estimate.
- ``assess(motion, context, estimate, uncertainty) -> (well_determined, notes)``: whether the
  data determine the joint, and if not, why, in plain words.

Adding a joint type means writing these in one module and adding one entry to
:data:`JOINT_TYPES`: no module outside ``joints/`` tests a type by its name (the flags say how a
joint moves, which :func:`hardpoints.testing.joint_motion` follows; ``compliance`` what deflects
and how its model error is bounded), and ``tests/joints/test_registry.py`` keeps it so.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np

from ._base import JointContext, JointEstimate, Linearization, Params, RelativeMotion
from ._motions import ML_TYPES
from .axis import (
    assess_axis_joint,
    assess_prismatic,
    describe_cylindrical,
    describe_prismatic,
    describe_revolute,
    linearize_cylindrical,
    linearize_prismatic,
    linearize_revolute,
    solve_cylindrical,
    solve_prismatic,
    solve_revolute,
)
from .line import SOLVERS, assess_line, describe_line, describe_strut, linearize_line, solve_line, solve_lines
from .point import (
    assess_fixed_point,
    describe_elastic,
    describe_spherical,
    linearize_fixed_point,
    solve_fixed_point,
    solve_fixed_points,
)
from .universal import assess_universal, describe_universal, linearize_universal, solve_universal

__all__ = [
    "JOINT_TYPES",
    "SOLVERS",
    "Compliance",
    "JointType",
    "JointContext",
    "AUTO_TYPES",
    "BATCH_ROWS",
    "JointEstimate",
    "Linearization",
    "Params",
    "RelativeMotion",
    "estimate_joints",
    "joint_type",
]


@dataclass(frozen=True)
class Compliance:
    """What deflects in an elastic joint, and the factors of the bound on its model error.

    The bound is ``kappa * rho_d * s_max`` (:func:`hardpoints.uncertainty.systematic_bound`),
    ``rho_d`` the upper confidence bound on the deflection's part of the residual motion; the
    factors ``kappa`` are empirical, the smallest giving 90% coverage at every noise level under
    each of the simulator's bushing laws on the calibration draws of hardpoints' simulator,
    ``python examples/elastic_bounds.py --draws 400 --seed 1 --calibrate``
    (docs/design.md, "Elastic joints"), checked on Exudyn's corner by ``--exudyn``
    (docs/validation.md).

    Attributes
    ----------
    element : str
        What deflects, as the notes name it: ``"a bushing"``, ``"the top mount"``.
    location_factor : float
        ``kappa`` of the location bound.
    axis_factor : float or None
        ``kappa`` of the axis bound; None for a type without an axis.
    """

    element: str
    location_factor: float
    axis_factor: float | None = None


@dataclass(frozen=True)
class JointType:
    """One joint type: what it reports, and the functions that find it (see the module docstring).

    Attributes
    ----------
    name : str
        As written in a mechanism file.
    description : str
        One line: what moves.
    has_location, has_axis, has_axis2 : bool
        What the joint reports: a point (all but prismatic), an axis, a second axis (universal).
    location_on_axis : bool
        The location is a point of the axis (revolute, cylindrical): compare it to a true
        location as a point to a line.
    slides : bool
        The joint slides along its axis: a travel per load case (cylindrical, prismatic,
        sphere-on-line).
    solvers : tuple of str
        The ``solver`` choices it accepts; the first is the default.
    compliance : Compliance or None
        For an elastic type, whose location is that of a compliant element found approximately
        (a bushing, a strut's top mount): what deflects and the factors of its model-error
        bound. None for an ideal joint.
    freedoms : int or None
        How many ways S2 may move relative to S1 (revolute 1, universal 2, spherical 3...); None
        for a type the joint-type choice does not consider (elastic, strut).
    inside : tuple of (str, int)
        The types whose motions include every motion of this one (revolute inside universal,
        inside spherical, inside cylindrical...), each with how many of that type's parameters
        the motions of this one leave undefined (0: a regular nested pair, where a
        likelihood-ratio test applies; a universal's second axis about a hinge and its centre
        along it: 2). Used by :mod:`hardpoints.selection`.
    rotation_span : int or None
        How many independent directions the relative rotations of a generic motion of this type
        span: a revolute's 1 (one fixed axis), a universal's 3 (its two turns do not commute: a
        third direction at second order), a spherical's 3. A motion that spans fewer cannot show
        what tells this type from the more general ones (:mod:`hardpoints.selection`).
    automatic : bool
        Among the candidates of ``type = "auto"``.
    likelihood : str or None
        The motion the maximum likelihood fits the type with (a key of
        :data:`hardpoints.joints._motions.MOTIONS`, one of its ``ML_TYPES``; the type's own name for
        the six ideal types), None for a type it does not fit (elastic, strut: their error is model
        error). A type is fitted by what it is, not by what it is called: a copy under another name
        keeps it.

    Notes
    -----
    The flags say how S2 may move relative to S1, which is how
    :func:`hardpoints.testing.joint_motion` moves it: no location, no turn (prismatic); a second
    axis, turns about both axes through the centre (universal); a location on the axis, turns
    about the axis (revolute, cylindrical); else any turn about the location (spherical,
    sphere-on-line, elastic); and ``slides`` adds a travel along the axis.
    """

    name: str
    description: str
    has_location: bool
    has_axis: bool
    has_axis2: bool
    location_on_axis: bool
    slides: bool
    solve: Callable[..., Params]
    linearize: Callable[[Params, JointContext, RelativeMotion], Linearization]
    describe: Callable[[Params, RelativeMotion, JointContext], JointEstimate]
    assess: Callable[..., tuple[bool, list[str]]]
    solvers: tuple[str, ...] = ("default",)
    compliance: Compliance | None = None
    freedoms: int | None = None
    inside: tuple[tuple[str, int], ...] = ()
    rotation_span: int | None = None
    automatic: bool = False
    likelihood: str | None = None

    def undefined_inside(self, general: str) -> int | None:
        """How many parameters of the type ``general`` this type's motions leave undefined, if
        ``general`` includes every motion of this one; None if it does not."""
        return dict(self.inside).get(general)

    def __post_init__(self) -> None:
        if self.compliance is not None and self.has_axis != (self.compliance.axis_factor is not None):
            raise ValueError(
                f"joint type {self.name!r}: give its Compliance an axis_factor if and only if the type "
                "has an axis"
            )

    @property
    def elastic(self) -> bool:
        """The location is that of a compliant element, found approximately (see ``compliance``)."""
        return self.compliance is not None

    @property
    def pivot(self) -> bool:
        """S2 only turns about an axis of S1 (revolute): the axis is the joint, no point of it is
        singled out, and a model that wants two points (a wishbone's pivot) may take any two."""
        return self.location_on_axis and not self.slides

    def estimate(self, motion: RelativeMotion, context: JointContext) -> JointEstimate:
        """The nominal estimate: :attr:`solve` on the one motion, then :attr:`describe`."""
        params = self.solve(motion.R_1_2[None], motion.t_1_2[None], context)
        return self.describe(params, motion, context)


def _type(
    name, description, flags, solve, linearize, describe, assess, solvers=("default",), compliance=None
) -> JointType:
    has_location, has_axis, has_axis2, location_on_axis, slides = flags
    return JointType(
        name, description, has_location, has_axis, has_axis2, location_on_axis, slides,
        solve, linearize, describe, assess, solvers, compliance,
    )  # fmt: skip


#: Joint type name (as written in a mechanism file) -> its description and estimator.
#: Flags: location, axis, axis2, location on the axis, slides.
JOINT_TYPES: dict[str, JointType] = {
    t.name: t
    for t in (
        _type("spherical", "S2 turns about a point fixed in S1",
              (True, False, False, False, False),
              solve_fixed_point, linearize_fixed_point, describe_spherical, assess_fixed_point),
        _type("revolute", "S2 turns about an axis fixed in S1",
              (True, True, False, True, False),
              solve_revolute, linearize_revolute, describe_revolute, assess_axis_joint),
        _type("cylindrical", "S2 turns about and slides along an axis of S1",
              (True, True, False, True, True),
              solve_cylindrical, linearize_cylindrical, describe_cylindrical, assess_axis_joint),
        _type("prismatic", "S2 slides along a direction of S1",
              (False, True, False, False, True),
              solve_prismatic, linearize_prismatic, describe_prismatic, assess_prismatic),
        _type("universal", "S2 turns about an axis of S1 and an axis of S2 that cross at the centre",
              (True, True, True, False, False),
              solve_universal, linearize_universal, describe_universal, assess_universal),
        _type("spherical_translational", "a ball joint of S2 slides along a line of S1",
              (True, True, False, False, True),
              solve_line, linearize_line, describe_line, assess_line, SOLVERS),
        _type("elastic", "a rubber bushing: the point of S2 that moves least relative to S1",
              (True, False, False, False, False),
              solve_fixed_point, linearize_fixed_point, describe_elastic, assess_fixed_point,
              compliance=Compliance("a bushing", 2.7)),
        _type("strut", "McPherson strut: the chassis top mount (S2) slides along the strut axis of S1",
              (True, True, False, False, True),
              solve_line, linearize_line, describe_strut, assess_line, SOLVERS,
              compliance=Compliance("the top mount", 2.7, 5.2)),
    )
}  # fmt: skip


#: What the choice of a joint type from the data knows of each ideal type: its freedoms, the types
#: that include its motions (with the number of their parameters it leaves undefined), the span of
#: its relative rotations, and whether ``type = "auto"`` tries it (the four a user most often cannot
#: tell apart: a ball joint, a hinge, a sliding hinge, a universal joint). Nesting, with the
#: parameters left undefined: a hinge leaves a universal's second axis (its turn about the hinge)
#: and centre (along the hinge) undefined, a spherical's centre along the hinge, a sphere-on-line's
#: line (2) and centre along the hinge; a ball joint that does not slide leaves a sphere-on-line's
#: line direction undefined; a universal, a sphere-on-line's line direction; a sliding hinge, a
#: sphere-on-line's centre along the axis; a slide without a turn, a sliding hinge's axis position,
#: and a sphere-on-line's centre (3: any point of S2 slides along a line of S1 when S2 does not turn).
_SELECTION: dict[str, tuple[int, tuple[tuple[str, int], ...], int, bool]] = {
    "revolute": (1, (("cylindrical", 0), ("universal", 2), ("spherical", 1),
                     ("spherical_translational", 3)), 1, True),
    "prismatic": (1, (("cylindrical", 2), ("spherical_translational", 3)), 0, False),
    "cylindrical": (2, (("spherical_translational", 1),), 1, True),
    "universal": (2, (("spherical", 0), ("spherical_translational", 2)), 3, True),
    "spherical": (3, (("spherical_translational", 2),), 3, True),
    "spherical_translational": (4, (), 3, False),
}  # fmt: skip
JOINT_TYPES.update(
    {
        name: replace(JOINT_TYPES[name], freedoms=f, inside=inside, rotation_span=span, automatic=auto)
        for name, (f, inside, span, auto) in _SELECTION.items()
    }
)
#: The maximum likelihood fits the ideal types, each with its own motion (joints._motions).
JOINT_TYPES.update({name: replace(JOINT_TYPES[name], likelihood=name) for name in ML_TYPES})

#: The candidates of ``type = "auto"``, simplest first.
AUTO_TYPES: tuple[str, ...] = tuple(
    sorted((t.name for t in JOINT_TYPES.values() if t.automatic), key=lambda n: JOINT_TYPES[n].freedoms or 0)
)


def joint_type(name: str) -> JointType:
    """The joint type called ``name``; a KeyError naming the known types otherwise."""
    try:
        return JOINT_TYPES[name]
    except KeyError:
        raise KeyError(f"unknown joint type {name!r}; known types are {', '.join(JOINT_TYPES)}") from None


#: :func:`estimate_joints` solves joints as one batch where their motions hold at most this many
#: load-case rows together (those of short measurements, whose time is Python calls); longer ones
#: one by one, as their copies in one batch would take memory (and save no time): memory, not result.
BATCH_ROWS = 20_000


def estimate_joints(
    kinds: list[JointType], motions: list[RelativeMotion], contexts: list[JointContext]
) -> list[JointEstimate]:
    """:meth:`JointType.estimate` of each joint (its type, its motion, its context).

    The joints that slide on a line (their type solves with :func:`~.line.solve_line`, by its
    default solver) and whose motions have as many load cases are solved as one batch
    (:func:`~.line.solve_lines`; at most :data:`BATCH_ROWS` load-case rows in one): their starts
    take their steps together, in one loop of Python calls where each joint ran its own; so are
    those that turn about a point (:func:`~.point.solve_fixed_point`,
    :func:`~.point.solve_fixed_points`). Every estimate is the one :meth:`JointType.estimate` gives.
    """
    estimates: list[JointEstimate | None] = [None] * len(kinds)
    groups: dict[tuple[Callable[..., Params], int], list[int]] = {}
    for k, (kind, motion, context) in enumerate(zip(kinds, motions, contexts, strict=True)):
        if kind.solve is solve_fixed_point or (kind.solve is solve_line and context.solver == "default"):
            groups.setdefault((kind.solve, len(motion.R_1_2)), []).append(k)
    for (solve, n_cases), group in groups.items():
        size = BATCH_ROWS // max(n_cases, 1)
        for members in (group[lo : lo + size] for lo in range(0, len(group), max(size, 1))):
            if len(members) < 2:
                continue
            params = (solve_lines if solve is solve_line else solve_fixed_points)(
                np.stack([motions[k].R_1_2 for k in members]),
                np.stack([motions[k].t_1_2 for k in members]),
                np.stack([contexts[k].reference_point for k in members]),
            )
            for i, k in enumerate(members):
                estimates[k] = kinds[k].describe(params.one(i), motions[k], contexts[k])
    return [
        kind.estimate(motion, context) if estimate is None else estimate
        for kind, motion, context, estimate in zip(kinds, motions, contexts, estimates, strict=True)
    ]
