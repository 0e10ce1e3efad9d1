"""The inputs of every measured load case: what the model is loaded with when the marks are measured."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

from ..errors import InputError
from ..measurement import Measurement
from ..sim._model import Model

__all__ = ["Loads", "load_inputs"]


@dataclass(frozen=True, eq=False)
class Loads:
    """The value of every model input in every load case.

    Parameters
    ----------
    load_cases : sequence of str, length L
        Load-case labels, as in the measurement.
    inputs : dict of str to array_like (L,)
        Input name (as in the model's ``[inputs]``) -> its value per load case (N for a load,
        mm for a driven joint).
    source : str, optional
        Where they came from (a file name), for the messages.
    """

    load_cases: tuple[str, ...]
    inputs: Mapping[str, np.ndarray]
    source: str | None = field(default=None)

    def __post_init__(self) -> None:
        cases = tuple(str(c) for c in self.load_cases)
        where = self.source or "the loads"
        if len(set(cases)) != len(cases):
            repeated = next(c for c in cases if cases.count(c) > 1)
            raise InputError(f"{where}: load case {repeated!r} is given twice; give each load case once")
        columns = {}
        for name, values in self.inputs.items():
            array = np.asarray(values, dtype=float).reshape(-1)
            if array.shape != (len(cases),):
                raise InputError(
                    f"{where}: input {name!r} has {array.size} values for {len(cases)} load cases"
                )
            if not np.isfinite(array).all():
                raise InputError(f"{where}: input {name!r} holds a value that is not a finite number")
            columns[str(name)] = array
        object.__setattr__(self, "load_cases", cases)
        object.__setattr__(self, "inputs", columns)

    @classmethod
    def from_simulation(cls, simulation) -> Loads:
        """The loads of a :class:`~hardpoints.sim.Simulation` (its load cases and inputs)."""
        return cls(
            simulation.load_cases, simulation.inputs, source=f"the inputs of {simulation.model.source}"
        )


def load_inputs(loads: Loads, model: Model, measurement: Measurement) -> np.ndarray:
    """The inputs of the measured load cases, in the order of the measurement and of the model.

    Returns
    -------
    ndarray, shape (L, n_inputs)
        ``[l, k]``: input ``k`` of ``model.inputs`` in load case ``measurement.load_cases[l]``.

    Raises
    ------
    InputError
        A column that is not an input of the model, an input of the model without a column, a
        load case of the measurement without loads, or loads of a load case not measured.
    """
    where = loads.source or "the loads"
    expected = list(model.inputs)
    for name in loads.inputs:
        if name not in model.inputs:
            raise InputError(
                f"{where}: column {name!r} is not an input of the model {model.source}; its inputs are "
                f"{expected}: name the columns load_case,{','.join(expected)}"
            )
    for name in expected:
        if name not in loads.inputs:
            raise InputError(
                f"{where}: no column for the input {name!r} of the model {model.source}; name the columns "
                f"load_case,{','.join(expected)}"
            )
    index = {case: k for k, case in enumerate(loads.load_cases)}
    for case in measurement.load_cases:
        if case not in index:
            raise InputError(
                f"{where}: no loads for the measured load case {case!r} "
                f"(in {measurement.source or 'the measurement'}); add a row for it"
            )
    measured = set(measurement.load_cases)
    for case in loads.load_cases:
        if case not in measured:
            raise InputError(
                f"{where}: load case {case!r} is not in the measurement {measurement.source or ''}; "
                "remove its row or measure it".replace("  ", " ")
            )
    rows = [index[case] for case in measurement.load_cases]
    return np.column_stack([loads.inputs[name][rows] for name in expected]).reshape(len(rows), len(expected))
