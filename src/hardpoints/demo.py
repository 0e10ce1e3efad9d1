"""The paper's numerical validation in one call: ``hardpoints demo``.

Simulate the built-in ``mcpherson`` model in the paper's 9 positions (vertical tyre force
1, 4 and 7 kN times rack travel -40, 0 and +40 mm; reference 4 kN, 0 mm), identify every
joint from the simulated measurement, fit the model to it with the loads (``hardpoints.fit``,
started from the model with its ``[fit] free`` parameters put off: hardpoints 3-8 mm,
stiffnesses 0.6-1.5x), and compare both with the truth, beside the paper's Table 1
(Meissonnier et al. 2007), all in memory. The function returns the comparison; it prints and
writes nothing (``hardpoints demo`` writes the measurement, its truth, its mechanism file, the
result, the fit and the comparison, all or nothing: :func:`hardpoints.io.demo_files`).
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from .joints import JOINT_TYPES
from .result import Result

__all__ = ["PAPER_TABLE_1", "DemoResult", "DemoRow", "compare", "run_demo"]

#: The paper's Table 1: location error (mm) of each joint, keyed by (S1, S2, joint type) as the
#: built-in mcpherson model names them.
PAPER_TABLE_1: dict[tuple[str, str, str], float] = {
    ("spindle", "front_arm", "spherical"): 0.0,
    ("spindle", "rear_arm", "spherical"): 0.0,
    ("spindle", "steering_rod", "spherical"): 0.0,
    ("chassis", "steering_rod", "spherical_translational"): 0.0,
    ("chassis", "front_arm", "elastic"): 3.2,
    ("chassis", "rear_arm", "elastic"): 1.0,
    ("spindle", "chassis", "strut"): 6.9,
}


@dataclass(frozen=True)
class DemoRow:
    """One joint of the comparison.

    Attributes
    ----------
    name, s1, s2, type : str
    location_error_mm : float or None
        Distance from the true location to the identified one (for a revolute or
        cylindrical joint: to the identified axis line). None if the joint has no location.
    axis_error_deg : float or None
        Angle between the true and the identified axis (sign ignored); None without an axis.
    paper_error_mm : float or None
        The paper's Table 1 value for the same parts and joint type, if it has one.
    well_determined : bool
        The identification's own verdict.
    error_95_mm, axis_error_95_deg : float or None
        The identification's own bounds (``JointResult.error_95_mm``, ``axis_error_95_deg``): the
        location error should be below the first, the axis error below the second.
    fit_error_mm, fit_axis_error_deg : float or None
        The same errors of the joint located by the fit (None without a fit).
    fit_error_95_mm, fit_axis_error_95_deg : float or None
        The fit's own 95% bounds of them (from the fit's covariance).
    """

    name: str
    s1: str
    s2: str
    type: str
    location_error_mm: float | None
    axis_error_deg: float | None
    paper_error_mm: float | None
    well_determined: bool
    error_95_mm: float | None = None
    axis_error_95_deg: float | None = None
    fit_error_mm: float | None = None
    fit_axis_error_deg: float | None = None
    fit_error_95_mm: float | None = None
    fit_axis_error_95_deg: float | None = None


@dataclass(frozen=True, eq=False)
class DemoResult:
    """What :func:`run_demo` did and found.

    Attributes
    ----------
    simulation : hardpoints.sim.Simulation
        The simulated measurement and its truth.
    result : Result
        The identification of the simulated measurement.
    fit : hardpoints.fit.FitResult or None
        The fit of the model to the simulated measurement and its loads.
    rows : tuple of DemoRow
    load_cases : tuple of str
    reference : str
    simulate_seconds, identify_seconds, fit_seconds : float
    residuals : dict of str to float
        Largest equilibrium and constraint residuals of the simulation.
    """

    simulation: Any
    result: Result
    fit: Any
    rows: tuple[DemoRow, ...]
    load_cases: tuple[str, ...]
    reference: str
    simulate_seconds: float
    identify_seconds: float
    fit_seconds: float
    residuals: dict[str, float]

    def table(self) -> list[list[str]]:
        """The comparison as rows of text: a header, then one row per joint."""
        from .io.table import comparison_rows

        return comparison_rows(self.rows)

    def to_text(self) -> str:
        """The comparison as an aligned plain-text table."""
        from .io.table import comparison_table

        return comparison_table(self.rows)

    def to_dict(self) -> dict[str, Any]:
        """The comparison as plain data (JSON-ready)."""
        return {
            "load_cases": list(self.load_cases),
            "reference_load_case": self.reference,
            "simulate_seconds": self.simulate_seconds,
            "identify_seconds": self.identify_seconds,
            "fit_seconds": self.fit_seconds,
            "residuals": self.residuals,
            "units": "mm",
            "rows": [asdict(row) for row in self.rows],
        }


def compare(result: Result, truth: Result, fit: Any = None) -> tuple[DemoRow, ...]:
    """Compare identified joints with the true ones (a simulation's truth, ``<stem>.truth.json``).

    Parameters
    ----------
    result : Result
        From ``hardpoints.identify``.
    truth : Result
        Of kind ``"truth"`` (``Simulation.truth``, or ``hardpoints.read_result`` of a truth file);
        joints are matched by name, in the truth's order.
    fit : hardpoints.fit.FitResult, optional
        A fit of the same measurement: its located joints are compared too.

    Returns
    -------
    tuple of DemoRow
        Location errors in mm (point to point; for a revolute or cylindrical joint, from the true
        point to the identified axis line), axis errors in degrees (the sign of an axis ignored).

    Raises
    ------
    KeyError
        A true joint the result does not have.
    """
    rows = []
    for true in truth.joints:
        found = result.joint(true.name)
        location_error, axis_error = _errors(found, true)
        fitted = {}
        if fit is not None:
            joint = fit.joint(true.name)
            error, angle = _errors(joint, true)
            fitted = dict(
                fit_error_mm=error,
                fit_axis_error_deg=angle,
                fit_error_95_mm=joint.error_95_mm,
                fit_axis_error_95_deg=joint.axis_error_95_deg if angle is not None else None,
            )
        parts = (true.parts[0], true.parts[1])
        rows.append(
            DemoRow(
                name=true.name,
                s1=parts[0],
                s2=parts[1],
                type=true.type,
                location_error_mm=location_error,
                axis_error_deg=axis_error,
                paper_error_mm=PAPER_TABLE_1.get((*parts, true.type)),
                well_determined=bool(found.well_determined),
                error_95_mm=found.error_95_mm,
                axis_error_95_deg=found.axis_error_95_deg if axis_error is not None else None,
                **fitted,
            )
        )
    return tuple(rows)


def _errors(found: Any, true: Any) -> tuple[float | None, float | None]:
    """Location error (mm; for a revolute or cylindrical joint, from the true point to the found
    axis line) and axis error (degrees, the sign of an axis ignored) of a found joint."""
    location_error = None
    if true.location is not None and found.location is not None:
        gap = np.asarray(found.location, dtype=float) - np.asarray(true.location, dtype=float)
        if JOINT_TYPES[true.type].location_on_axis and found.axis is not None:
            axis = np.asarray(found.axis, dtype=float)
            gap = gap - (gap @ axis) * axis
        location_error = float(np.linalg.norm(gap))
    axis_error = None
    if true.axis is not None and found.axis is not None:
        cosine = abs(float(np.dot(true.axis, found.axis)))
        axis_error = float(np.degrees(np.arccos(min(cosine, 1.0))))
    return location_error, axis_error


def run_demo(
    *,
    model: str = "mcpherson",
    fz: Sequence[float] = (1000.0, 4000.0, 7000.0),
    rack: Sequence[float] = (-40.0, 0.0, 40.0),
    noise_mm: float = 0.0,
    seed: int | None = None,
    fit: bool = True,
    fit_start_seed: int = 0,
    progress: Any = None,
) -> DemoResult:
    """Simulate, identify, fit and compare, in memory (``hardpoints demo`` then writes the files).

    Parameters
    ----------
    model : str
        A built-in model name or a model file.
    fz : sequence of float, N
    rack : sequence of float, mm
    noise_mm : float, mm
        Gaussian noise on every coordinate (the paper's data were noise-free).
    seed : int, optional
        Of the noise.
    fit : bool
        Also fit the model to the measurement with its loads (``hardpoints.fit``); the model needs a
        ``[fit]`` table (the built-in ``mcpherson`` has one).
    fit_start_seed : int
        Seed of the fit's start: the model with its free hardpoints moved 3-8 mm and its free
        stiffnesses multiplied by 0.6-1.5 (``hardpoints.fit.perturbed_model``).
    progress : callable, optional
        ``progress(done, total)`` after every iteration of the fit.

    Returns
    -------
    DemoResult
    """
    from . import sim
    from .io.model import read_model
    from .pipeline import identify

    start = time.perf_counter()
    simulation = sim.simulate(read_model(model), fz=fz, rack=rack, noise_mm=noise_mm, seed=seed)
    simulate_seconds = time.perf_counter() - start
    start = time.perf_counter()
    result = identify(simulation.measurement, simulation.mechanism, reference=simulation.reference)
    identify_seconds = time.perf_counter() - start
    fitted, fit_seconds = None, 0.0
    if fit:
        from .fit import Loads, perturbed_model
        from .fit import fit as fit_model

        start = time.perf_counter()
        begin = perturbed_model(simulation.model, fit_start_seed)
        loads = Loads.from_simulation(simulation)
        fitted = fit_model(simulation.measurement, begin, loads, progress=progress)
        fit_seconds = time.perf_counter() - start
    return DemoResult(
        simulation=simulation,
        result=result,
        fit=fitted,
        rows=compare(result, simulation.truth, fitted),
        load_cases=simulation.load_cases,
        reference=simulation.reference,
        simulate_seconds=simulate_seconds,
        identify_seconds=identify_seconds,
        fit_seconds=fit_seconds,
        residuals=simulation.residuals,
    )
