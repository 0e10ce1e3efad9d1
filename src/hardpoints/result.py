"""The result of an identification (or a simulator's truth), in memory.

All lengths are millimetres; locations and axes are in the global frame of the reference
load case (which is also the frame of S1 of every joint). Per-load-case arrays are aligned
with :attr:`Result.load_cases` (NaN where a joint or a mark has no value in a load case). The
JSON form, schema ``hardpoints.result/2``, is read and written by :mod:`hardpoints.io.result`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from ._stats import CHI2_95

if TYPE_CHECKING:  # the suspension module reads results: imported for the annotation only
    from .suspension import SuspensionCharacteristics

__all__ = [
    "SCHEMA",
    "CHI2_95",
    "ESTIMATORS",
    "UNCERTAINTY_METHODS",
    "JointUncertainty",
    "PartFit",
    "JointInPart",
    "JointModelTest",
    "TypeCandidate",
    "TypeSelection",
    "JointResult",
    "Result",
]

SCHEMA = "hardpoints.result/2"

#: How a joint may be estimated (``identify(estimator=...)``): the paper's closed form on relative
#: motions fitted to the reference marks, or the joint-constrained maximum likelihood over every
#: load case (:mod:`hardpoints.likelihood`; the six ideal joint types).
ESTIMATORS = ("closed_form", "maximum_likelihood")

#: The values of :attr:`Result.uncertainty_method`: propagated to first order, or not computed.
UNCERTAINTY_METHODS = ("first_order", "none")


@dataclass(eq=False)
class JointUncertainty:
    """How precise one joint is: propagated to first order from the mark noise, or sampled.

    Attributes
    ----------
    method : {"first_order", "monte_carlo"}
    noise_mm : float
        The mark noise (1-sigma per coordinate) it was computed for.
    covariance_mm2 : ndarray, shape (3, 3), mm^2, or None
        Covariance of ``location``; None for a joint without a location (prismatic). NaN
        entries where it could not be computed (the result then carries a warning).
    axis_sigma_deg, axis_cone_95_deg : float or None
        Angular standard deviation of the axis (the root of the sum of the variances of its
        two tilts) and the half-angle of its 95% cone; None without an axis.
    axis2_sigma_deg, axis2_cone_95_deg : float or None
        The same for a universal joint's second axis.
    draws : int or None
        Monte Carlo: the number of draws.
    """

    method: str
    noise_mm: float
    covariance_mm2: np.ndarray | None = None
    axis_sigma_deg: float | None = None
    axis_cone_95_deg: float | None = None
    axis2_sigma_deg: float | None = None
    axis2_cone_95_deg: float | None = None
    draws: int | None = None

    @property
    def sigma_mm(self) -> np.ndarray:
        """(3,) mm: 1-sigma of the location along :attr:`sigma_directions`, largest first (NaN: none)."""
        return self._principal()[0]

    @property
    def sigma_directions(self) -> np.ndarray:
        """(3, 3): rows are the principal directions of the covariance, largest first."""
        return self._principal()[1]

    @property
    def ellipsoid_95(self) -> dict[str, list] | None:
        """The 95% confidence ellipsoid: ``{"semi_axes_mm": [3], "directions": [[3] x 3]}``, or None."""
        if self.covariance_mm2 is None or not np.isfinite(self.covariance_mm2).all():
            return None
        sigma, directions = self._principal()
        return {"semi_axes_mm": (np.sqrt(CHI2_95[3]) * sigma).tolist(), "directions": directions.tolist()}

    def _principal(self) -> tuple[np.ndarray, np.ndarray]:
        """``(sigma (3,), directions (3, 3))`` of the covariance, decomposed once per covariance (its
        bytes the key: one replaced or changed in place is decomposed again); copies returned."""
        cov = self.covariance_mm2
        key = None if cov is None else np.asarray(cov).tobytes()
        cached = self.__dict__.get("_principal_of")
        if cached is None or cached[0] != key:
            cached = (key, _principal_axes(cov))
            self.__dict__["_principal_of"] = cached
        sigma, directions = cached[1]
        return sigma.copy(), directions.copy()


def _principal_axes(cov: np.ndarray | None) -> tuple[np.ndarray, np.ndarray]:
    """1-sigma (3,) mm along the principal directions (rows of (3, 3)) of a covariance (3, 3) mm^2,
    largest first; NaN and the axes where there is none or it is not finite."""
    if cov is None or not np.isfinite(cov).all():
        return np.full(3, np.nan), np.eye(3)
    values, vectors = np.linalg.eigh(0.5 * (cov + cov.T))
    order = np.argsort(-values)
    return np.sqrt(np.clip(values[order], 0, None)), vectors[:, order].T


@dataclass(eq=False)
class PartFit:
    """Quality of the pose fits of one part.

    Attributes
    ----------
    name : str
    marks : tuple of str
        Labels of the part's marks.
    n_load_cases : int
        Number of load cases in which the part got a pose.
    rms_fit_residual_mm, max_fit_residual_mm : float
        Over every mark and load case, distance of a measured mark from its fitted position.
    mark_residuals_mm : ndarray, shape (L, M), mm
        Per load case of the result and mark, the residual (NaN where not measured, not used,
        or in the reference load case).
    reference_marks_mm : ndarray, shape (M, 3), mm
        The marks in the reference load case (NaN where not measured).
    """

    name: str
    marks: tuple[str, ...]
    n_load_cases: int
    rms_fit_residual_mm: float
    max_fit_residual_mm: float
    mark_residuals_mm: np.ndarray
    reference_marks_mm: np.ndarray

    @property
    def n_marks(self) -> int:
        """Number of marks of the part."""
        return len(self.marks)


@dataclass(frozen=True, eq=False)
class JointInPart:
    """A joint in one of its parts' own frame (maximum likelihood; see :mod:`hardpoints.likelihood`).

    The part frame is defined by the part's estimated mark shape alone: origin at its centroid,
    axes along its principal axes of inertia (:func:`hardpoints.likelihood.part_frame`), so two runs
    compare without a hand transform whatever their reference load case.

    Attributes
    ----------
    part : str
    location : ndarray, shape (3,), mm, or None
    axis, axis2 : ndarray, shape (3,), or None
    sigma_mm : ndarray, shape (3,), mm, or None
        1-sigma of the location along its principal directions, largest first.
    """

    part: str
    location: np.ndarray | None
    axis: np.ndarray | None = None
    axis2: np.ndarray | None = None
    sigma_mm: np.ndarray | None = None


@dataclass(frozen=True, eq=False)
class JointModelTest:
    """Does the joint type explain the data? The joint's maximum-likelihood fit against the free
    rigid fits of its two parts (see :class:`hardpoints.likelihood.ModelTest`).

    Attributes
    ----------
    distribution : {"chi2", "F"}
        Chi-square with the noise given, F with the noise estimated.
    statistic, p_value, false_alarm : float
    dof, dof_free : int
    rejected : bool
        ``p_value < false_alarm``: the motion is not that of this joint type.
    """

    distribution: str
    statistic: float
    dof: int
    dof_free: int
    p_value: float
    false_alarm: float
    rejected: bool


@dataclass(frozen=True, eq=False)
class TypeCandidate:
    """One candidate of a joint type chosen from the data (:mod:`hardpoints.selection`).

    Attributes
    ----------
    type : str
    cost : float
        ``sum ((predicted - measured) / sigma)^2`` of its maximum-likelihood fit.
    log_likelihood : float
        The Gaussian log-likelihood of the marks at that fit, at the mark noise used.
    rms_residual_mm : float
        RMS distance of the used marks from their fitted positions, mm.
    dof : int
        Used coordinates minus free unknowns.
    p_value : float
        The smallest p-value of the tests that could reject it (its model test against the free
        rigid fits, and the nested tests against each more general candidate).
    rejected : bool
        ``p_value < false_alarm`` of the selection.
    decision : str
        In plain words: chosen, rejected (by which test), or not rejected but a simpler one chosen.
    """

    type: str
    cost: float
    log_likelihood: float
    rms_residual_mm: float
    dof: int
    p_value: float
    rejected: bool
    decision: str


@dataclass(frozen=True, eq=False)
class TypeSelection:
    """How a joint's type was chosen from the data (``type = "auto"`` or a list of candidates).

    Attributes
    ----------
    chosen : str
        The type reported (:attr:`JointResult.type`).
    candidates : tuple of TypeCandidate
        Simplest first.
    false_alarm : float
        The false-alarm rate of each test (a type rejected although it is right).
    rotation_directions : int
        How many independent directions the relative rotations of S2 seen from S1 span beyond the
        noise.
    cannot_tell : str or None
        When the motion cannot tell the simplest type the data accept from a more general one: what
        it cannot tell, and which load cases would.
    """

    chosen: str
    candidates: tuple[TypeCandidate, ...]
    false_alarm: float
    rotation_directions: int
    cannot_tell: str | None = None


@dataclass(eq=False)
class JointResult:
    """One identified joint (or one true joint of a simulation).

    Attributes
    ----------
    name, type : str
    parts : tuple of str
        ``(S1, S2)``.
    location : ndarray, shape (3,), mm, or None
        Joint centre or reported point of the axis; None for a prismatic joint.
    axis : ndarray, shape (3,), or None
        Unit axis (revolute, cylindrical, prismatic, universal S1 axis, sphere-on-line line).
    axis2 : ndarray, shape (3,), or None
        Universal joint: the axis fixed in S2, in the reference load case.
    rms_residual_mm, max_residual_mm : float
        Residual of the joint's defining equations over the load cases.
    singular_values : ndarray
        Singular values of the estimator's equations, largest first.
    well_determined : bool
    notes : list of str
    residuals_mm : ndarray, shape (L,), mm
        Residual in each load case of the result (NaN where the joint has no equation).
    trajectory_mm : ndarray, shape (L, 3), mm
        Where S1 sees the joint point (``location``, carried by S2) in each load case (NaN
        where S1 or S2 has no pose): still for a ball joint, along the line for a sphere-on-line.
    extra : dict
        Type-specific figures (solver, travel per load case as an (L,) array, bushing deflection...).
    uncertainty : JointUncertainty or None
        First order; None when not computed (``uncertainty="none"``; the result says so).
    monte_carlo : JointUncertainty or None
        The Monte Carlo check, when asked for.
    systematic_mm : float or None
        Elastic joints (``elastic``, ``strut``): a bound on the model error of ``location``, mm,
        from the joint's residual motion and how well the relative rotations separate a deflection
        from a shift of the centre (:func:`hardpoints.uncertainty.systematic_bound`); None for an
        ideal joint.
    axis_systematic_deg : float or None
        The same for the axis of a strut, degrees.
    estimator : {"closed_form", "maximum_likelihood"} or None
        How it was estimated (``identify(estimator=...)``); None for a truth (a simulation's true
        joints are not estimated).
    in_part_frames : tuple of JointInPart or None
        Maximum likelihood: the joint in S1's and in S2's own frame.
    model_test : JointModelTest or None
        Maximum likelihood: the joint type against the free rigid fits of its parts.
    type_selection : TypeSelection or None
        The joint type chosen from the data (``type = "auto"`` or a list of candidates in the
        mechanism file): every candidate's fit and the decision; None for a type given.
    """

    name: str
    type: str
    parts: tuple[str, str]
    location: np.ndarray | None
    axis: np.ndarray | None = None
    axis2: np.ndarray | None = None
    rms_residual_mm: float = float("nan")
    max_residual_mm: float = float("nan")
    singular_values: np.ndarray = field(default_factory=lambda: np.zeros(0))
    well_determined: bool = True
    notes: list[str] = field(default_factory=list)
    residuals_mm: np.ndarray = field(default_factory=lambda: np.zeros(0))
    trajectory_mm: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    extra: dict[str, Any] = field(default_factory=dict)
    uncertainty: JointUncertainty | None = None
    monte_carlo: JointUncertainty | None = None
    systematic_mm: float | None = None
    axis_systematic_deg: float | None = None
    estimator: str | None = "closed_form"
    in_part_frames: tuple[JointInPart, JointInPart] | None = None
    model_test: JointModelTest | None = None
    type_selection: TypeSelection | None = None

    @property
    def error_95_mm(self) -> float | None:
        """Radius (mm) of a sphere about ``location`` holding the true centre with 95% confidence.

        The largest semi-axis of the first-order 95% ellipsoid (mark noise), combined in quadrature
        with :attr:`systematic_mm` for an elastic joint (independent errors, as in the GUM); None
        without a location or without a first-order uncertainty; NaN when it cannot be computed.
        """
        if self.location is None or self.uncertainty is None or self.uncertainty.covariance_mm2 is None:
            return None
        noise = float(np.sqrt(CHI2_95[3]) * self.uncertainty.sigma_mm[0])
        return _combined(noise, self.systematic_mm)

    @property
    def axis_error_95_deg(self) -> float | None:
        """Half-angle (degrees) of a cone about ``axis`` holding the true axis with 95% confidence.

        The first-order 95% cone, combined in quadrature with :attr:`axis_systematic_deg` for a
        strut; None without an axis or a first-order uncertainty.
        """
        if self.axis is None or self.uncertainty is None or self.uncertainty.axis_cone_95_deg is None:
            return None
        return _combined(float(self.uncertainty.axis_cone_95_deg), self.axis_systematic_deg)

    @property
    def n_load_cases(self) -> int:
        """Number of load cases in which the joint was seen (S1 and S2 both have a pose)."""
        return int(np.isfinite(self.trajectory_mm).all(axis=-1).sum()) if len(self.trajectory_mm) else 0

    @property
    def covariance_mm2(self) -> np.ndarray | None:
        """Covariance (3, 3) of the location (first order), mm^2, or None."""
        return None if self.uncertainty is None else self.uncertainty.covariance_mm2

    @property
    def sigma_mm(self) -> np.ndarray:
        """(3,) mm: first-order 1-sigma along the principal directions, largest first (NaN: none)."""
        return np.full(3, np.nan) if self.uncertainty is None else self.uncertainty.sigma_mm

    @property
    def sigma_directions(self) -> np.ndarray:
        """(3, 3): principal directions of the first-order covariance (rows)."""
        return np.eye(3) if self.uncertainty is None else self.uncertainty.sigma_directions

    @property
    def ellipsoid_95(self) -> dict[str, list] | None:
        """The first-order 95% confidence ellipsoid (see :class:`JointUncertainty`), or None."""
        return None if self.uncertainty is None else self.uncertainty.ellipsoid_95

    @property
    def axis_sigma_deg(self) -> float | None:
        """First-order angular standard deviation of the axis, degrees, or None."""
        return None if self.uncertainty is None else self.uncertainty.axis_sigma_deg


def _combined(noise: float, systematic: float | None) -> float:
    return noise if systematic is None else float(np.hypot(noise, systematic))


@dataclass(eq=False)
class Result:
    """Every identified joint of a mechanism, with the quality of the data behind it.

    Attributes
    ----------
    mechanism : str
        Name of the mechanism.
    source : str or None
        The measurement file.
    reference_load_case : str
    load_cases : tuple of str, length L
    noise_mm : float
        Mark noise (1-sigma per coordinate, mm) used by the determination checks.
    noise_source : str
        How ``noise_mm`` was obtained.
    noise_model : dict or None
        The noise model used (:meth:`hardpoints.noise.NoiseModel.to_dict`: ``form``, ``scale`` and the
        form's numbers) with ``rms_mm``, the RMS 1-sigma per coordinate used (``noise_mm``); None in a
        result written before it was recorded.
    parts : list of PartFit
    joints : list of JointResult
    warnings : list of str
    outliers : list of dict
        Marks that did not move rigidly with their part: ``{"part", "mark", "load_case",
        "offset_mm"}`` (see :mod:`hardpoints.screening`).
    outlier_runs : list of dict
        The same gathered per mark into runs of consecutive load cases (a sweep's jump or swap):
        ``{"part", "mark", "first_load_case", "last_load_case", "load_cases", "max_offset_mm",
        "swapped_with"}``, ``swapped_with`` the ``[part, mark]`` of the partner of a swap or None
        (:class:`hardpoints.screening.OutlierRun`).
    uncertainty_method : {"first_order", "none"}
        How the joints' :attr:`JointResult.uncertainty` was obtained.
    kind : {"identification", "truth"}
        ``"truth"``: the true joints of a simulation (locations and axes only).
    simulation : dict or None
        A truth's simulation details (inputs per load case, bushing deflections, residuals).
    suspension : SuspensionCharacteristics or None
        The wheel corner's characteristics when the mechanism has a ``[suspension]`` table
        (:class:`hardpoints.suspension.SuspensionCharacteristics`: units in the names, per-load-case
        arrays aligned with ``load_cases``).
    """

    mechanism: str
    source: str | None
    reference_load_case: str
    load_cases: tuple[str, ...]
    noise_mm: float
    noise_source: str
    parts: list[PartFit]
    joints: list[JointResult]
    warnings: list[str] = field(default_factory=list)
    outliers: list[dict[str, Any]] = field(default_factory=list)
    outlier_runs: list[dict[str, Any]] = field(default_factory=list)
    uncertainty_method: str = "first_order"
    kind: str = "identification"
    simulation: dict[str, Any] | None = None
    suspension: SuspensionCharacteristics | None = None
    noise_model: dict[str, Any] | None = None

    @property
    def n_load_cases(self) -> int:
        """Number of load cases, L."""
        return len(self.load_cases)

    def joint(self, name: str) -> JointResult:
        """The joint called ``name``."""
        for joint in self.joints:
            if joint.name == name:
                return joint
        raise KeyError(f"no joint {name!r}; the joints are {[j.name for j in self.joints]}")

    @property
    def all_determined(self) -> bool:
        """True when every joint is well determined by the data."""
        return all(j.well_determined for j in self.joints)
