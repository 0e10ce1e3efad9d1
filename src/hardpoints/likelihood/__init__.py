"""Joints from all load cases at once: the pairwise joint-constrained maximum-likelihood estimate.

The closed-form estimators (:mod:`hardpoints.joints`) take the marks of the reference load case
as exact: each part's frame is its reference marks, each relative motion a pose fitted against
them, and each joint a least-squares fit to those noisy motions (errors in variables). Here
every measured coordinate of every used mark in every load case is an observation with
Gaussian noise, and the unknowns are each part's mark geometry (its shape), S1's pose and the
joint's coordinates in every load case, and the joint's parameters in both parts' frames
(:mod:`._model`, :mod:`hardpoints.joints._motions`). No load case is exact; the reference load case only names
the frame in which the results are reported, so the joint in its parts' own frames (each
defined by the part's estimated shape alone: :func:`part_frame`) does not depend on it.

- :func:`fit_joint`: the estimate, from the closed-form start, by Levenberg-Marquardt with the
  load cases eliminated (Schur complement, :mod:`._solver`: linear in the number of load
  cases); its covariance (the inverse information at the estimate: the Cramer-Rao bound
  there), the noise the residuals show, and a model test against the free rigid fits.
  :func:`solve_joint` and :func:`finish_joint`: the same in two steps, the estimate
  (:class:`SolvedJoint`, its :class:`JointStart`), then, where they are read, its results (to the
  bit ``fit_joint``'s): ``identify``'s pairwise fits that the joints solved together may replace.
- :func:`fit_mechanism`: a mechanism's ideal joints solved together (a tree of :class:`IdealJoint`:
  every part's shape and, per load case, one root's pose and every joint's coordinates, so a part
  carried by several joints has one shape and one pose), from the pairwise fits as its start;
  each joint's :class:`JointLikelihood` from the mechanism's information (:mod:`._mechanism`).
- :func:`free_fits`: each part's free rigid fit (shape and poses, no joint), batched over the
  parts: the alternative of the model test, fitted once for every joint a part carries.
- :func:`cramer_rao_bound`: the same information at given (true) parameters, for tests and for
  planning a measurement.
- :func:`mechanism_cramer_rao_bound`: the bound of a tree of ideal joints solved together
  (``fit_mechanism``'s information at given true joints; of one joint, the pairwise bound);
  :class:`MechanismInformation`: that information per load case, so that the bound of any set of
  load cases is a sum (``hardpoints plan``, :mod:`._together_bound`).

Types: :data:`ML_TYPES` (spherical, revolute, cylindrical, prismatic, universal,
spherical_translational). Elastic joints and struts are not here: their error is model error.

Why a room of its own and not a module of :mod:`hardpoints.joints`: an estimator there takes the
relative motions ``R_1_2, t_1_2`` and returns a joint; this one takes the marks themselves, and sits
above both :mod:`hardpoints.kinematics` (the pose fits of its start) and :mod:`hardpoints.joints`
(the closed-form start, :class:`~hardpoints.joints.Params` for its output). What each joint type
lets S2 do, in two joint frames, is joint-type knowledge and lives with the types
(:mod:`hardpoints.joints._motions`). Rooms here: :mod:`._model` (unknowns, gauge and part
frames, residuals and Jacobians), :mod:`._solver` (the Schur-eliminated Levenberg-Marquardt and the
information), :mod:`._estimate` (the estimate, its covariances, the model test, the bound),
:mod:`._mechanism` (the tree of ideal joints: its model, its iterations on the solver's step, its
covariances), :mod:`._together_bound` (that tree's bound at the truth, per load case).
"""

from ..joints._motions import ML_TYPES
from ._estimate import (
    FALSE_ALARM,
    NOISE_SHARE,
    CramerRao,
    JointLikelihood,
    JointStart,
    ModelTest,
    ParamsCovariance,
    SolvedJoint,
    cramer_rao_bound,
    finish_joint,
    fit_joint,
    solve_joint,
)
from ._free import FreeFits, free_fits
from ._mechanism import IdealJoint, MechanismLikelihood, fit_mechanism
from ._model import part_frame
from ._together_bound import MechanismInformation, mechanism_cramer_rao_bound
from ._verdict import PROFILE_FLOOR, PROFILE_GROWTH, PROFILE_STEPS, Verdict

__all__ = [
    "FALSE_ALARM",
    "ML_TYPES",
    "NOISE_SHARE",
    "PROFILE_FLOOR",
    "PROFILE_GROWTH",
    "PROFILE_STEPS",
    "CramerRao",
    "FreeFits",
    "IdealJoint",
    "JointLikelihood",
    "JointStart",
    "MechanismInformation",
    "MechanismLikelihood",
    "ModelTest",
    "ParamsCovariance",
    "SolvedJoint",
    "Verdict",
    "cramer_rao_bound",
    "finish_joint",
    "fit_joint",
    "fit_mechanism",
    "free_fits",
    "mechanism_cramer_rao_bound",
    "part_frame",
    "solve_joint",
]
