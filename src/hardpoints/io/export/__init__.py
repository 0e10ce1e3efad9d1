"""Export a result's hardpoints to vehicle-dynamics tools (``hardpoints export``, ``docs/export.md``).

One module per format, each loaded on first use (:data:`FORMATS` names the module and the
function): ``adams`` (an Adams/Car hardpoint table, TeimOrbit text, mm), ``chrono`` (a
Chrono::Vehicle suspension JSON file, SI units) and ``open-kinematics`` (its corner geometry YAML, mm).
:mod:`._points` names and places the hardpoints for all of them. Nothing here writes a file:
:func:`export_text` returns the text, for the caller to write with the run's other outputs.
"""

from __future__ import annotations

import importlib
from collections.abc import Mapping
from dataclasses import dataclass

from ...errors import InputError
from ._points import (
    DEFAULT_NAMES,
    FRAME,
    PIVOT_HALF_SPACING_MM,
    CornerPoints,
    Hardpoint,
    corner_points,
    fitted_bushings,
)
from .vehicle import VehicleData, read_vehicle, vehicle_template

__all__ = [
    "DEFAULT_NAMES",
    "FORMATS",
    "FRAME",
    "PIVOT_HALF_SPACING_MM",
    "CornerPoints",
    "ExportFormat",
    "Hardpoint",
    "VehicleData",
    "corner_points",
    "export_text",
    "read_vehicle",
    "vehicle_template",
]


@dataclass(frozen=True)
class ExportFormat:
    """One export format: where its writer lives and what it writes.

    Attributes
    ----------
    module, function : str
        The module in this package and its function ``f(CornerPoints) -> (text, warnings)``, or
        ``f(CornerPoints, VehicleData)`` when ``vehicle``.
    suffix : str
        The usual file suffix.
    description : str
    vehicle : bool
        Whether the format needs vehicle data (masses, a tyre...: :mod:`.vehicle`).
    """

    module: str
    function: str
    suffix: str
    description: str
    vehicle: bool = False


#: The export formats, by the name ``--format`` takes.
FORMATS: Mapping[str, ExportFormat] = {
    "adams": ExportFormat("adams", "adams_text", ".hpt", "Adams/Car hardpoint table (TeimOrbit, mm)"),
    "chrono": ExportFormat(
        "chrono", "chrono_text", ".json", "Chrono::Vehicle suspension JSON (SI: m, kg, N, s)", True
    ),
    "open-kinematics": ExportFormat(
        "open_kinematics", "open_kinematics_text", ".yaml", "open-kinematics corner geometry YAML (mm)", True
    ),
}


def export_text(
    result,
    format: str,
    mechanism=None,
    *,
    side: str | None = None,
    fit: dict | None = None,
    vehicle: VehicleData | None = None,
) -> tuple[str, list[str]]:
    """The hardpoints of ``result`` in an export format.

    Parameters
    ----------
    result : Result
        An identification (or a simulation's truth); locations in mm.
    format : str
        A key of :data:`FORMATS`.
    mechanism : Mechanism, optional
        Its joints' ``export_name`` name the hardpoints; without it, :data:`DEFAULT_NAMES` and the
        joints' names.
    side : {"left", "right"}, optional
        The side of the car the measured corner is on (default: from the sign of y).
    fit : dict, optional
        A fit of the same mechanism (``hardpoints.io.read_fit`` of a ``fit.json``): the bushings'
        fitted stiffnesses, where the format has a place for them (Chrono's ``"Bushing Data"``).
    vehicle : VehicleData, optional
        What the marks cannot give (``read_vehicle`` of a ``--vehicle`` file); default: every value
        a placeholder, named in the warnings.

    Returns
    -------
    text : str
        The file's content.
    warnings : list of str
        Every hardpoint the export could not fill, and why; every approximation made.

    Raises
    ------
    InputError
        An unknown format or side, two joints exported under one name, a result no template fits.
    """
    spec = FORMATS.get(format)
    if spec is None:
        raise InputError(f"unknown export format {format!r}; known formats are {', '.join(FORMATS)}")
    corner = corner_points(result, mechanism, side)
    if fit is not None:
        corner.bushings.update(fitted_bushings(corner, fit))
    writer = getattr(importlib.import_module(f".{spec.module}", __name__), spec.function)
    if spec.vehicle:
        text, warnings = writer(corner, vehicle if vehicle is not None else VehicleData())
    else:
        text, warnings = writer(corner)
    return text, [*corner.warnings, *warnings]
