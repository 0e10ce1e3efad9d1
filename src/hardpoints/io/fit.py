"""The files of a fit: the result as JSON (schema ``hardpoints.fit/1``), the fitted model as TOML.

``fit_json(result)`` is the text of the result file; :func:`read_fit` reads one back, checked
field by field (an error names the JSON path, ``$.parameters[2].sigma``). ``model_toml(model)``
writes a model in the simulator's format from its :attr:`~hardpoints.sim.Model.document`, so that
reading it back gives the same model; ``print_fit_table`` prints the parameters on a terminal.
Nothing here computes: the content comes from :func:`hardpoints.fit.fit`.
"""

from __future__ import annotations

import io
import json
import math
import os
import re
from typing import Any

import numpy as np

from ..errors import InputError
from ..fit._result import FIT_SCHEMA, FitResult
from ..sim._model import Model
from ._json import load_json
from ._text import read_text

__all__ = ["FIT_SCHEMA", "fit_json", "fit_dict", "read_fit", "model_toml", "print_fit_table"]

UNITS = {
    "length": "mm",
    "force": "N",
    "stiffness": "N/mm",
    "rotational_stiffness": "N*mm/rad",
    "angle": "deg",
}
RESIDUAL_DEFINITION = (
    "per_part_rms_mm[l][p]: RMS over the marks of part p in load case l of the distance between the "
    "measured mark and the fitted model's mark carried by the fitted scene motion, mm; rms_mm: RMS per "
    "coordinate over every mark and load case"
)


# ---------------------------------------------------------------------------------- JSON
def _end(x: Any) -> bool:
    """An end of an interval as read: a number or null."""
    return x is None or (isinstance(x, int | float) and not isinstance(x, bool))


def _number(x: float | None) -> float | None:
    return None if x is None or not math.isfinite(float(x)) else float(x)


def _array(a: np.ndarray | None) -> Any:
    if a is None:
        return None
    a = np.asarray(a, dtype=float)
    return [_array(row) for row in a] if a.ndim > 1 else [_number(v) for v in a]


def fit_dict(result: FitResult) -> dict[str, Any]:
    """The result as a JSON-ready dict (schema ``hardpoints.fit/1``; NaN and inf become null)."""
    joints = []
    for joint in result.joints:
        u = joint.uncertainty
        joints.append(
            {
                "name": joint.name,
                "type": joint.type,
                "parts": list(joint.parts),
                "location": _array(joint.location),
                "axis": _array(joint.axis),
                "axis2": _array(joint.axis2),
                "covariance_mm2": _array(u.covariance_mm2) if u is not None else None,
                "sigma_mm": _array(joint.sigma_mm),
                "axis_sigma_deg": _number(u.axis_sigma_deg) if u is not None else None,
                "axis_cone_95_deg": _number(u.axis_cone_95_deg) if u is not None else None,
                "axis2_sigma_deg": _number(u.axis2_sigma_deg) if u is not None else None,
                "model_element": joint.extra.get("model_element"),
            }
        )
    return {
        "schema": FIT_SCHEMA,
        "units": dict(UNITS),
        "model": result.model.name,
        "model_source": result.model_source,
        "source": result.source,
        "reference_load_case": result.reference_load_case,
        "load_cases": list(result.load_cases),
        "parts": list(result.parts),
        "converged": bool(result.converged),
        "iterations": int(result.iterations),
        "parameters": [
            {
                "name": p.name,
                "unit": p.unit,
                "start": _number(p.start),
                "initial": _number(p.initial),
                "value": _number(p.value),
                "sigma": _number(p.sigma),
                "determined": bool(p.determined),
                "interval_95": [_number(end) for end in p.interval_95],
            }
            for p in result.parameters
        ],
        "covariance": _array(result.covariance),
        "weak_directions": [
            {
                "combination": w.combination,
                "coefficients": {k: float(v) for k, v in w.coefficients.items()},
                "sigma": _number(w.sigma),
                "held": bool(w.held),
                "remedies": [{"load_case": r["load_case"], "sigma": _number(r["sigma"])} for r in w.remedies],
            }
            for w in result.weak_directions
        ],
        "joints": joints,
        "residuals": {
            "rms_mm": _number(result.rms_mm),
            "max_mm": _number(result.max_mm),
            "per_part_rms_mm": _array(result.residuals_mm),
            "definition": RESIDUAL_DEFINITION,
        },
        "noise": {
            "used_mm": _number(result.noise_mm),
            "source": result.noise_source,
            "fit_mm": _number(result.noise_fit_mm),
            "pose_fits_mm": _number(result.noise_pose_fits_mm),
            "dof": int(result.dof),
            "pose_fits_dof": int(result.dof_pose_fits),
            "f_statistic": _number(result.f_statistic),
            "p_value": _number(result.p_value),
            "test": "F = [(SSR_fit - SSR_pose_fits) / (dof - pose_fits_dof)] / pose_fits_mm^2: about 1 "
            "when the model explains the data; p_value below 1e-3 gives a warning",
        },
        "scene": {
            "definition": "x_cmm = R_cmm_chassis[l] @ x_chassis + t_cmm_chassis_mm[l] in load case l",
            "R_cmm_chassis": _array(result.R_cmm_chassis),
            "t_cmm_chassis_mm": _array(result.t_cmm_chassis),
        },
        "frames": {
            "model": "the model's (chassis design) frame, in which the loads act: fixed by the given "
            "coordinates of frame_marks, whose fitted coordinates keep their centroid and orientation",
            "measurement": "the CMM frame of the reference load case",
            "definition": "x_measurement = R_measurement_model @ x_model + t_measurement_model_mm",
            "frame_marks": list(result.frame_marks),
            "R_measurement_model": _array(result.R_measurement_model),
            "t_measurement_model_mm": _array(result.t_measurement_model),
            "hardpoints_model_mm": {k: _array(v) for k, v in result.hardpoints("model").items()},
            "hardpoints_measurement_mm": {k: _array(v) for k, v in result.hardpoints("measurement").items()},
        },
        "start_corrections": [dict(c) for c in result.start_corrections],
        "warnings": list(result.warnings),
    }


def fit_json(result: FitResult) -> str:
    """The text of the result file (``hardpoints.fit/1``), indented, ending with a line end."""
    return json.dumps(fit_dict(result), indent=1, allow_nan=False) + "\n"


# ---------------------------------------------------------------------------------- reading
class _Checker:
    def __init__(self, path: str) -> None:
        self.path = path

    def fail(self, where: str, message: str) -> InputError:
        return InputError(f"{self.path}: {where}: {message}")

    def get(self, data: dict, key: str, where: str, kinds: tuple, optional: bool = False) -> Any:
        if key not in data:
            raise self.fail(f"{where}.{key}", "missing")
        value = data[key]
        if value is None and optional:
            return None
        if isinstance(value, bool) and bool not in kinds:
            raise self.fail(f"{where}.{key}", f"expected {_kinds(kinds)}, got {value!r}")
        if not isinstance(value, kinds):
            raise self.fail(f"{where}.{key}", f"expected {_kinds(kinds)}, got {type(value).__name__}")
        return value

    def vector(self, data: dict, key: str, where: str, length: int, optional: bool = True) -> None:
        value = self.get(data, key, where, (list,), optional)
        if value is None:
            return
        if len(value) != length or not all(_is_number(v) for v in value):
            raise self.fail(f"{where}.{key}", f"expected {length} numbers")

    def matrix(self, value: Any, where: str, rows: int, cols: int, nullable: bool = False) -> None:
        if not isinstance(value, list) or len(value) != rows:
            raise self.fail(where, f"expected {rows} rows")
        for r, row in enumerate(value):
            if not isinstance(row, list) or len(row) != cols:
                raise self.fail(f"{where}[{r}]", f"expected {cols} values")
            for c, v in enumerate(row):
                if not (_is_number(v) or (nullable and v is None)):
                    raise self.fail(f"{where}[{r}][{c}]", f"expected a number, got {v!r}")


def _is_number(v: Any) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v)


def _kinds(kinds: tuple) -> str:
    names = {
        str: "a string",
        int: "an integer",
        float: "a number",
        bool: "true or false",
        list: "an array",
        dict: "an object",
    }
    return " or ".join(names.get(k, k.__name__) for k in kinds)


def read_fit(path: str | os.PathLike[str]) -> dict[str, Any]:
    """Read a fit result file, checked field by field (schema ``hardpoints.fit/1``).

    Returns
    -------
    dict
        The file's content (the keys of :func:`fit_dict`).

    Raises
    ------
    InputError
        Not JSON, another schema, or a field missing or of the wrong type (the message names the
        JSON path).
    """
    text = read_text(path, "fit result file")
    check = _Checker(str(path))
    data = load_json(text, str(path), "fit result file")
    if not isinstance(data, dict):
        raise check.fail("$", "expected an object")
    schema = data.get("schema")
    if schema != FIT_SCHEMA:
        raise check.fail("$.schema", f"expected {FIT_SCHEMA!r}, got {schema!r}; is this a fit result file?")
    units = check.get(data, "units", "$", (dict,))
    if units.get("length") != "mm":
        raise check.fail("$.units.length", f"expected 'mm', got {units.get('length')!r}")
    cases = check.get(data, "load_cases", "$", (list,))
    parts = check.get(data, "parts", "$", (list,))
    for key, items in (("load_cases", cases), ("parts", parts)):
        if not all(isinstance(item, str) for item in items):
            raise check.fail(f"$.{key}", "expected an array of strings")
    reference = check.get(data, "reference_load_case", "$", (str,))
    if reference not in cases:
        raise check.fail("$.reference_load_case", f"{reference!r} is not one of $.load_cases")
    check.get(data, "converged", "$", (bool,))
    check.get(data, "iterations", "$", (int,))
    parameters = check.get(data, "parameters", "$", (list,))
    for k, p in enumerate(parameters):
        where = f"$.parameters[{k}]"
        if not isinstance(p, dict):
            raise check.fail(where, "expected an object")
        check.get(p, "name", where, (str,))
        check.get(p, "unit", where, (str,))
        for key in ("start", "initial", "value"):
            check.get(p, key, where, (int, float))
        sigma = check.get(p, "sigma", where, (int, float), optional=True)
        if sigma is not None and sigma < 0:
            raise check.fail(f"{where}.sigma", f"must not be negative, got {sigma!r}")
        check.get(p, "determined", where, (bool,))
        interval = p.get("interval_95")  # optional (written since issue 19); null: unbounded or unknown
        if interval is not None and not (
            isinstance(interval, list) and len(interval) == 2 and all(map(_end, interval))
        ):
            raise check.fail(
                f"{where}.interval_95", f"expected [low, high], numbers or null; got {interval!r}"
            )
    check.matrix(data.get("covariance"), "$.covariance", len(parameters), len(parameters))
    for k, w in enumerate(check.get(data, "weak_directions", "$", (list,))):
        where = f"$.weak_directions[{k}]"
        if not isinstance(w, dict):
            raise check.fail(where, "expected an object")
        check.get(w, "combination", where, (str,))
        check.get(w, "coefficients", where, (dict,))
        check.get(w, "sigma", where, (int, float), optional=True)
        check.get(w, "held", where, (bool,))
        # remedies and frames: absent from files written before they were added
        remedies = check.get(w, "remedies", where, (list,), optional=True) if "remedies" in w else None
        for n, remedy in enumerate(remedies or []):
            if not isinstance(remedy, dict):
                raise check.fail(f"{where}.remedies[{n}]", "expected an object")
            check.get(remedy, "load_case", f"{where}.remedies[{n}]", (str,))
            check.get(remedy, "sigma", f"{where}.remedies[{n}]", (int, float), optional=True)
    for k, j in enumerate(check.get(data, "joints", "$", (list,))):
        where = f"$.joints[{k}]"
        if not isinstance(j, dict):
            raise check.fail(where, "expected an object")
        check.get(j, "name", where, (str,))
        check.get(j, "type", where, (str,))
        for key in ("location", "axis", "axis2", "sigma_mm"):
            check.vector(j, key, where, 3)
        if j.get("covariance_mm2") is not None:
            check.matrix(j["covariance_mm2"], f"{where}.covariance_mm2", 3, 3)
    residuals = check.get(data, "residuals", "$", (dict,))
    check.get(residuals, "rms_mm", "$.residuals", (int, float))
    check.matrix(
        residuals.get("per_part_rms_mm"), "$.residuals.per_part_rms_mm", len(cases), len(parts), True
    )
    frames = check.get(data, "frames", "$", (dict,), optional=True) if "frames" in data else None
    if frames is not None:
        check.matrix(frames.get("R_measurement_model"), "$.frames.R_measurement_model", 3, 3)
        check.vector(frames, "t_measurement_model_mm", "$.frames", 3, optional=False)
        for key in ("hardpoints_model_mm", "hardpoints_measurement_mm"):
            for name, xyz in check.get(frames, key, "$.frames", (dict,)).items():
                if not (isinstance(xyz, list) and len(xyz) == 3 and all(map(_is_number, xyz))):
                    raise check.fail(f"$.frames.{key}.{name}", "expected [x, y, z] in mm")
    noise = check.get(data, "noise", "$", (dict,))
    check.get(noise, "used_mm", "$.noise", (int, float))
    check.get(noise, "dof", "$.noise", (int,))
    check.get(data, "warnings", "$", (list,))
    return data


# ---------------------------------------------------------------------------------- model TOML
_BARE_KEY = re.compile(r"[A-Za-z0-9_-]+")


def model_toml(model: Model, comment: str | None = None) -> str:
    """A model file (the simulator's TOML format) for ``model``, from its document.

    Every number is written exactly (``repr``), so ``io.parse_model(model_toml(m))`` gives the
    same model; comments of the original file are not kept.

    Raises
    ------
    InputError
        The model was built in memory (it has no document).
    """
    if not model.document:
        raise InputError(f"{model.source}: a model built in memory has no file form")
    out = io.StringIO()
    if comment:
        for line in comment.splitlines():
            out.write(f"# {line}\n")
    _write_table(out, model.document, [])
    return out.getvalue()


def _key(name: str) -> str:
    return name if _BARE_KEY.fullmatch(name) else json.dumps(name, ensure_ascii=False)


def _value(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if not math.isfinite(value):
            return "nan" if math.isnan(value) else ("inf" if value > 0 else "-inf")
        return repr(value)
    if isinstance(value, str):
        return json.dumps(value, ensure_ascii=False)
    if isinstance(value, list):
        return "[" + ", ".join(_value(v) for v in value) + "]"
    if isinstance(value, dict):
        return "{" + ", ".join(f"{_key(k)} = {_value(v)}" for k, v in value.items()) + "}"
    raise TypeError(f"cannot write {type(value).__name__} to TOML")


def _is_table_array(value: Any) -> bool:
    return isinstance(value, list) and bool(value) and all(isinstance(v, dict) for v in value)


def _write_table(out: io.StringIO, table: dict, path: list[str]) -> None:
    scalars = {k: v for k, v in table.items() if not isinstance(v, dict) and not _is_table_array(v)}
    tables = {k: v for k, v in table.items() if isinstance(v, dict)}
    arrays = {k: v for k, v in table.items() if _is_table_array(v)}
    if path and (scalars or not tables and not arrays):
        out.write(f"\n[{'.'.join(_key(p) for p in path)}]\n")
    for k, v in scalars.items():
        out.write(f"{_key(k)} = {_value(v)}\n")
    for k, v in tables.items():
        _write_table(out, v, [*path, k])
    for k, entries in arrays.items():
        name = ".".join(_key(p) for p in [*path, k])
        for entry in entries:
            out.write(f"\n[[{name}]]\n")
            for key, value in entry.items():
                out.write(f"{_key(key)} = {_value(value)}\n")


# ---------------------------------------------------------------------------------- terminal
def _shown(value: float, unit: str) -> str:
    if not math.isfinite(value):
        return "-"
    return f"{value:.3f}" if unit == "mm" else f"{value:.5g}"


def print_fit_table(result: FitResult, stream) -> None:
    """Print every parameter ``start -> fitted +- sigma unit`` and the fit's quality on ``stream``."""
    from rich import box
    from rich.console import Console
    from rich.table import Table
    from rich.text import Text

    isatty = getattr(stream, "isatty", None)
    terminal = bool(isatty and isatty())
    buffer = None if terminal else io.StringIO()
    console = Console(
        file=stream if terminal else buffer, width=None if terminal else 10_000, highlight=False
    )
    table = Table(
        title=Text(f"{result.model.name}: fitted parameters ({len(result.load_cases)} load cases)"),
        title_justify="left",
        box=box.SIMPLE_HEAD,
        show_edge=False,
        pad_edge=False,
    )
    for column, right in (
        ("parameter", False),
        ("start", True),
        ("", False),
        ("fitted", True),
        ("+- 1-sigma", True),
        ("unit", False),
        ("determined", False),
    ):
        table.add_column(column, justify="right" if right else "left", no_wrap=True)
    for p in result.parameters:
        verdict = Text("yes") if p.determined else Text("NO", style="bold red")
        table.add_row(
            Text(p.name),
            _shown(p.start, p.unit),
            "->",
            _shown(p.value, p.unit),
            _shown(p.sigma, p.unit),
            p.unit,
            verdict,
        )
    console.print(table)
    pose = f"{result.noise_pose_fits_mm:.3g} mm (p = {result.p_value:.2g})"
    console.print(
        Text(
            f"residual {result.rms_mm:.3g} mm RMS per coordinate (largest mark {result.max_mm:.3g} mm); "
            f"noise {result.noise_mm:.3g} mm ({result.noise_source}); rigid pose fits {pose}; "
            f"{result.iterations} iterations, " + ("converged" if result.converged else "NOT converged")
        )
    )
    worst = np.nanmax(result.residuals_mm, axis=0) if result.residuals_mm.size else np.zeros(0)
    console.print(
        Text(
            "largest RMS per part over the load cases (mm): "
            + ", ".join(f"{part} {value:.3g}" for part, value in zip(result.parts, worst))
        )
    )
    if buffer is not None:
        stream.write("\n".join(line.rstrip() for line in buffer.getvalue().splitlines()) + "\n")
