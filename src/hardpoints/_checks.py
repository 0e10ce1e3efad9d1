"""Checks of the arguments of the public functions: numbers, counts, seeds.

Each check converts a value (accepting NumPy scalars), refuses the wrong type with a
``TypeError`` and a value out of range with ``error`` (a :class:`~hardpoints.errors.HardpointsError`),
both naming the argument as the caller calls it (``noise_mm`` in Python, ``--noise-mm`` on the
command line).
"""

from __future__ import annotations

import math
import numbers
import operator
from typing import SupportsIndex

from .errors import HardpointsError, IdentificationError

__all__ = ["check_count", "check_real", "check_seed"]


def check_real(
    value: object,
    name: str,
    *,
    minimum: float | None = None,
    maximum: float | None = None,
    positive: bool = False,
    allow_inf: bool = False,
    unit: str = "",
    error: type[HardpointsError] = IdentificationError,
) -> float:
    """``value`` as a float, checked: finite (unless ``allow_inf``), in ``[minimum, maximum]``.

    Parameters
    ----------
    positive : bool
        Refuse zero as well as negative values.
    unit : str
        For the message: ``"mm"``.
    """
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise TypeError(
            f"{name} must be a number{' of ' + unit if unit else ''}, got {type(value).__name__} {value!r}"
        )
    number = float(value)
    what = f"{name} = {value!r}"
    if math.isnan(number) or (math.isinf(number) and not allow_inf):
        raise error(f"{what}: must be a finite number{' of ' + unit if unit else ''}")
    if positive and number <= 0:
        raise error(f"{what}: must be greater than 0")
    if minimum is not None and number < minimum:
        raise error(f"{what}: must be at least {minimum:g}{' ' + unit if unit else ''}")
    if maximum is not None and number > maximum:
        raise error(f"{what}: must be at most {maximum:g}{' ' + unit if unit else ''}")
    return number


def check_count(
    value: object, name: str, *, minimum: int = 0, error: type[HardpointsError] = IdentificationError
) -> int:
    """``value`` as an int (a Python or NumPy integer, not a bool or a float), at least ``minimum``."""
    if isinstance(value, bool):
        raise TypeError(f"{name} must be an integer, got bool {value!r}")
    try:
        if not isinstance(value, SupportsIndex):
            raise TypeError
        count = operator.index(value)
    except TypeError:
        raise TypeError(f"{name} must be an integer, got {type(value).__name__} {value!r}") from None
    if count < minimum:
        raise error(f"{name} = {count}: must be at least {minimum}")
    return count


def check_seed(value: object, name: str, *, error: type[HardpointsError] = IdentificationError) -> int | None:
    """A random seed: None, or an integer from 0 to 2**128 - 1 (what NumPy's generators take)."""
    if value is None:
        return None
    seed = check_count(value, name, error=error)
    if seed >= 2**128:
        raise error(f"{name} = {seed}: must be below 2**128")
    return seed
