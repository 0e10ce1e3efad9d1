"""Reading the JSON files hardpoints reads (a result, a fit result), naming places in them, and
turning their checked values into Python ones.

:func:`load_json` is ``json.loads`` for a file a person may have edited: a key given twice in one
table (which ``json.loads`` would quietly resolve by keeping the last), ``NaN`` and ``Infinity``
(not JSON), nesting too deep for the parser and integers of thousands of digits are refused, with
one line naming the file and, for a key given twice, its JSON path (``$.joints[2].name``).
"""

from __future__ import annotations

import json
import math
import re
from collections.abc import Iterator
from typing import Any

import numpy as np

from ..errors import InputError

__all__ = ["as_array", "as_float", "bracket", "extra_value", "floats", "free_value", "key_path", "load_json"]

#: A key written ``.key`` in a JSON path (others are written ``["key"]``).
PLAIN_KEY = re.compile(r"[A-Za-z_][A-Za-z0-9_]{0,63}")


def key_path(key: str) -> str:
    """A key in a JSON path: ``.name``, or ``["odd key"]``."""
    return f".{key}" if PLAIN_KEY.fullmatch(key) else bracket(key)


def bracket(key: str) -> str:
    """A key in a JSON path, always in brackets: ``["key"]`` (cut to 60 characters)."""
    return f"[{json.dumps(key)[:60]}]"


def load_json(text: str, where: str, what: str) -> Any:
    """The JSON value of ``text``, the content of ``what`` (``"result file"``) ``where`` (its path).

    Raises
    ------
    InputError
        ``"<where>: line 3: not valid JSON (...)"``, ``"<where>: $.joints[2].name: the key 'name'
        is given twice in this table; keep one"``, ``NaN`` or ``Infinity``, nesting too deep,
        an integer too long to read.
    """
    tables = _Tables()
    try:
        data = json.loads(text, object_pairs_hook=tables.table, parse_constant=_refuse_constant)
    except json.JSONDecodeError as error:
        raise InputError(f"{where}: line {error.lineno}: not valid JSON ({error.msg})") from None
    except _NotJson as error:
        raise InputError(f"{where}: {error}") from None
    except RecursionError:
        raise InputError(f"{where}: not a {what}: lists or tables nested too deeply") from None
    except ValueError as error:  # an integer of thousands of digits
        raise InputError(f"{where}: not a {what}: {error}") from None
    if tables.twice is not None:
        table, key = tables.twice
        at = next(_path_of(data, table, "$"), "$")
        raise InputError(
            f"{where}: {at}{key_path(key)}: the key {key[:60]!r} is given twice in this table; keep one"
        )
    return data


class _Tables:
    """``object_pairs_hook`` of :func:`load_json`: a dict per table, noting the first key given twice."""

    def __init__(self) -> None:
        self.twice: tuple[dict[str, Any], str] | None = None

    def table(self, pairs: list[tuple[str, Any]]) -> dict[str, Any]:
        table = dict(pairs)
        if len(table) != len(pairs) and self.twice is None:
            seen: set[str] = set()
            key = next(k for k, _ in pairs if k in seen or seen.add(k))  # type: ignore[func-returns-value]
            self.twice = table, key
        return table


def _path_of(value: Any, table: dict[str, Any], at: str) -> Iterator[str]:
    """The JSON path of ``table`` (that very object) inside ``value``: a search, only on error."""
    if value is table:
        yield at
    elif isinstance(value, dict):
        for key, item in value.items():
            if isinstance(item, dict | list):
                yield from _path_of(item, table, at + key_path(key))
    elif isinstance(value, list):
        for k, item in enumerate(value):
            if isinstance(item, dict | list):
                yield from _path_of(item, table, f"{at}[{k}]")


class _NotJson(ValueError):
    pass


def _refuse_constant(name: str) -> None:
    raise _NotJson(f"{name} is not a JSON value; a missing number is null")


# ---------------------------------------------------------------------------------- values read back
# For values a schema has checked: numbers are finite float64 or null.
def as_float(x: Any) -> float:
    """A checked number, null as NaN."""
    return math.nan if x is None else float(x)


def as_array(v: Any) -> np.ndarray | None:
    """A checked list of numbers as floats (null as NaN), or None for null."""
    return None if v is None else np.array(v, dtype=float)


def floats(values: Any) -> np.ndarray:
    """A checked list of numbers as a 1-D float array (null as NaN); empty for None."""
    return np.zeros(0) if values is None else np.array(values, dtype=float).reshape(-1)


def free_value(value: Any) -> Any:
    """A checked free-form value: plain Python, null read as NaN."""
    if value is None:
        return math.nan
    if isinstance(value, list):
        return [free_value(v) for v in value]
    if isinstance(value, dict):
        return {k: free_value(v) for k, v in value.items()}
    return value


_NUMBERS = frozenset({int, float, type(None)})


def extra_value(value: Any, n_load_cases: int) -> Any:
    """A checked ``extra`` entry: one number (or null) per load case as a float array (null as
    NaN), anything else as a free value."""
    if type(value) is list and len(value) == n_load_cases and set(map(type, value)) <= _NUMBERS:
        return np.array(value, dtype=float)
    return free_value(value)
