"""The result of an elastokinematic fit, in memory (its JSON form is :mod:`hardpoints.io.fit`'s)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..result import JointResult
from ..sim._model import Model

__all__ = ["FIT_SCHEMA", "FitParameter", "FitResult", "FitWeakDirection"]

FIT_SCHEMA = "hardpoints.fit/1"


@dataclass(frozen=True)
class FitParameter:
    """One fitted scalar parameter.

    Attributes
    ----------
    name : str
        ``front_bushing.x``, ``bushing_B.radial``...
    unit : str
        ``mm``, ``N/mm``, ``N*mm/rad``, ``N``.
    start : float
        Its value in the model file.
    initial : float
        Where the least squares started: ``start``, or the geometric identification's location of
        the ideal joint at that hardpoint.
    value : float
        The fitted value.
    sigma : float
        Marginal 1-sigma (the Gauss-Newton covariance scaled by the noise, every weakly seen
        direction's share included, and the second-order share of the fit's curvature), in
        ``unit``; NaN when a direction the data do not see at all touches the parameter.
    determined : bool
        False when a direction the data do not see touches the parameter, or when its marginal
        1-sigma exceeds 50 mm or 50% (``hardpoints.fit._identifiability``).
    interval_95 : (float, float)
        The 95% interval, in ``unit``: ``value +- 1.96 sigma`` for a coordinate, a preload or a
        force; for a stiffness or a rate the interval of its compliance (its inverse) carried back,
        ``value / (1 + 1.96 r)`` to ``value / (1 - 1.96 r)`` with ``r`` the relative 1-sigma (upper
        end ``inf`` when the data do not exclude an infinitely stiff element). NaN where ``sigma``
        is.
    """

    name: str
    unit: str
    start: float
    initial: float
    value: float
    sigma: float
    determined: bool
    interval_95: tuple[float, float] = (float("nan"), float("nan"))


@dataclass(frozen=True)
class FitWeakDirection:
    """A combination of parameters the data do not determine.

    Attributes
    ----------
    combination : str
        ``"0.71 front_bushing.x - 0.70 rear_bushing.x"``: coefficients of the unit direction in
        scaled parameters (mm for a coordinate, percent of the value for a stiffness, a preload or
        a force), terms that round to 0.00 left out.
    coefficients : dict of str to float
        Every coefficient of the unit direction.
    sigma : float
        Its 1-sigma in scaled units at the noise level (inf: the data do not see it at all).
    held : bool
        True for a direction the data do not see at all (sigma inf): the steps were kept off it
        and it stays at its start. False for a weakly seen one: it was iterated, and its share is
        in every parameter's sigma.
    remedies : list of dict
        ``{"load_case", "sigma"}``: the candidate extra load cases that would shrink its 1-sigma
        most (scaled units), best first (``hardpoints.fit._identifiability.remedies``).
    """

    combination: str
    coefficients: dict[str, float]
    sigma: float
    held: bool
    remedies: list[dict[str, Any]] = field(default_factory=list)


@dataclass(eq=False)
class FitResult:
    """The free parameters that make the model's equilibria reproduce the measured marks.

    Attributes
    ----------
    model : Model
        The fitted model: the start model with the fitted parameters and the fitted design
        coordinates of the marks (``hardpoints.io.model_toml`` writes it).
    parameters : list of FitParameter
    covariance : ndarray, shape (P, P)
        Marginal covariance of the parameter values, in their units (zero along the directions the
        data do not see at all): the Gauss-Newton covariance and the second-order share of the
        fit's curvature (``hardpoints.fit._curvature``). Its diagonal gives honest marginal
        1-sigmas; as a joint region it is not, for a stiffness known to tens of percent (skewed in
        N/mm): test a whole parameter set with :meth:`chi_square`.
    weak_directions : list of FitWeakDirection
    joints : list of JointResult
        The model's ``[[mechanism]]`` entries located as ``hardpoints.identify`` locates them: in
        the CMM frame of the reference load case (the fitted model in the reference configuration,
        carried by the fitted scene motion of that case), ``uncertainty`` from the parameter
        covariance (``method="fit"``).
    load_cases : tuple of str, length L
    reference_load_case : str
    parts : tuple of str, length P_m
        The measured parts.
    residuals_mm : ndarray, shape (L, P_m), mm
        RMS over the part's marks of the distance between measured and fitted mark, per load case
        and part (NaN where the part was not measured).
    rms_mm : float
        RMS residual per coordinate, mm.
    max_mm : float
        Largest distance between a measured and a fitted mark, mm.
    noise_mm : float
        Noise used for the 1-sigmas: given, or ``noise_fit_mm``.
    noise_source : str
    noise_fit_mm : float
        ``sqrt(SSR / dof)``: the residual noise with ``dof`` = coordinates - unknowns.
    noise_pose_fits_mm : float
        The mark noise of rigid-body fits of the parts alone (each part's shape and its pose in
        every load case, no model: :mod:`hardpoints.fit._noise`), independent of the model.
    dof : int
        Degrees of freedom of the fit's residual (coordinates minus determined unknowns).
    dof_pose_fits : int
        Degrees of freedom of the rigid-body fits' residual.
    f_statistic : float
        The model's extra residual over the rigid fits', per degree of freedom, in units of the
        rigid fits' noise variance (NaN when it cannot be formed); about 1 when the model explains
        the data.
    p_value : float
        Probability of an ``f_statistic`` at least this large if the model explained the data
        (Fisher's F); a warning below 1e-3.
    R_cmm_chassis : ndarray, shape (L, 3, 3)
    t_cmm_chassis : ndarray, shape (L, 3), mm
        The fitted scene motions: ``x_cmm = R @ x_chassis + t`` in each load case. The chassis
        (model) frame is the frame of the given coordinates of ``frame_marks``.
    iterations : int
    converged : bool
    warnings : list of str
    start_corrections : list of dict
        ``{"hardpoint", "joint", "moved_mm"}``: the hardpoints whose start was taken from the
        geometric identification.
    source : str or None
        The measurement.
    model_source : str
        The start model.
    frame_marks : tuple of str
        The chassis marks whose given (model file's) coordinates fix the model's frame: the fitted
        marks keep their centroid and orientation (the gauge, ``docs/fit.md``); empty when fewer
        than 3 non-collinear chassis marks are measured (the frame is then fixed only by the
        model's elements that are not free).
    internal_covariance : ndarray, shape (P, P), or None
        The same covariance in the fit's own coordinates: a stiffness or a rate by its natural
        logarithm (dimensionless), every other parameter in its unit. The joint 95% region of
        :meth:`chi_square` is its ellipsoid.
    logarithmic : tuple of bool, length P
        The parameters fitted by their logarithm.
    first_order_covariance : ndarray, shape (P, P), or None
        The Gauss-Newton share of :attr:`covariance` alone (the inverse information of the
        parameters, the marks and the scene eliminated, scaled by the noise): what
        ``hardpoints plan --for fit`` predicts from the load cases' information. ``covariance``
        adds the second-order share of the fit's curvature to it.
    """

    model: Model
    parameters: list[FitParameter]
    covariance: np.ndarray
    weak_directions: list[FitWeakDirection]
    joints: list[JointResult]
    load_cases: tuple[str, ...]
    reference_load_case: str
    parts: tuple[str, ...]
    residuals_mm: np.ndarray
    rms_mm: float
    max_mm: float
    noise_mm: float
    noise_source: str
    noise_fit_mm: float
    noise_pose_fits_mm: float
    dof: int
    dof_pose_fits: int
    f_statistic: float
    p_value: float
    R_cmm_chassis: np.ndarray
    t_cmm_chassis: np.ndarray
    iterations: int
    converged: bool
    warnings: list[str] = field(default_factory=list)
    start_corrections: list[dict[str, Any]] = field(default_factory=list)
    source: str | None = None
    model_source: str = ""
    frame_marks: tuple[str, ...] = ()
    internal_covariance: np.ndarray | None = None
    logarithmic: tuple[bool, ...] = ()
    first_order_covariance: np.ndarray | None = None

    @property
    def R_measurement_model(self) -> np.ndarray:
        """(3, 3) the rotation from the model's frame to the measurement frame (the CMM frame of the
        reference load case): ``x_measurement = R @ x_model + t``."""
        return self.R_cmm_chassis[self.load_cases.index(self.reference_load_case)]

    @property
    def t_measurement_model(self) -> np.ndarray:
        """(3,) mm, the translation of :attr:`R_measurement_model`."""
        return self.t_cmm_chassis[self.load_cases.index(self.reference_load_case)]

    def hardpoints(self, frame: str = "model") -> dict[str, np.ndarray]:
        """The fitted model's hardpoints (design position), mm, in the model's frame (``"model"``) or
        carried into the measurement frame (``"measurement"``) by :attr:`R_measurement_model`."""
        if frame not in ("model", "measurement"):
            raise ValueError(f"frame must be 'model' or 'measurement', got {frame!r}")
        points = {name: np.asarray(xyz, dtype=float) for name, xyz in self.model.hardpoints.items()}
        if frame == "model":
            return points
        R, t = self.R_measurement_model, self.t_measurement_model
        return {name: R @ xyz + t for name, xyz in points.items()}

    def chi_square(self, values: np.ndarray) -> tuple[float, int]:
        """The joint chi-square of parameter values against the fit, over the determined parameters.

        ``(x_hat - x)^T C^-1 (x_hat - x)`` in the fit's own coordinates (:attr:`internal_covariance`:
        a stiffness by its logarithm), where the estimate is close to Gaussian. ``values`` lie in
        the fit's joint 95% region when the statistic is at most the 95% quantile of the
        chi-square with ``dof`` degrees of freedom.

        Parameters
        ----------
        values : ndarray, shape (P,)
            In the parameters' units (mm, N/mm, ...), positive for a stiffness.

        Returns
        -------
        statistic : float
        dof : int
            The number of determined parameters.
        """
        if self.internal_covariance is None:
            raise ValueError("this result has no internal covariance (it was not made by hardpoints.fit.fit)")
        values = np.asarray(values, dtype=float)
        log = np.asarray(self.logarithmic, dtype=bool)
        determined = np.array([p.determined for p in self.parameters], dtype=bool)
        with np.errstate(divide="ignore", invalid="ignore"):
            error = np.where(log, np.log(self.values / values), self.values - values)[determined]
        block = self.internal_covariance[np.ix_(determined, determined)]
        return float(error @ np.linalg.solve(block, error)), int(determined.sum())

    @property
    def all_determined(self) -> bool:
        """True when every parameter is determined by the data."""
        return all(p.determined for p in self.parameters)

    def parameter(self, name: str) -> FitParameter:
        """The parameter called ``name`` (``front_bushing.x``)."""
        for p in self.parameters:
            if p.name == name:
                return p
        raise KeyError(f"no parameter {name!r}; the parameters are {[p.name for p in self.parameters]}")

    def joint(self, name: str) -> JointResult:
        """The located joint called ``name``."""
        for joint in self.joints:
            if joint.name == name:
                return joint
        raise KeyError(f"no joint {name!r}; the joints are {[j.name for j in self.joints]}")

    @property
    def values(self) -> np.ndarray:
        """(P,) the fitted values, in the parameters' units."""
        return np.array([p.value for p in self.parameters])

    @property
    def sigmas(self) -> np.ndarray:
        """(P,) the 1-sigmas, in the parameters' units (NaN where not determined)."""
        return np.array([p.sigma for p in self.parameters])
