"""Rules for checking a JSON document field by field, each naming the JSON path of what is wrong.

A rule is ``rule(value, at) -> None`` when the value is acceptable, else ``(at, what is wrong)``
with ``at`` the JSON path (``$.joints[2].location``); every rule says what it expects. Used by
the readers of result files (:mod:`hardpoints.io.result`, :mod:`hardpoints.io._result_1`).
Numbers are float64: no boolean, no NaN or infinity, no integer beyond the float range.
"""

from __future__ import annotations

import json
import math
import re
import sys
from collections.abc import Callable
from typing import Any

import numpy as np

#: Free-form tables (``extra``, ``simulation``) nest at most this deep.
MAX_DEPTH = 32
#: A key written ``.key`` in a JSON path (others are written ``["key"]``); also a sidecar key part.
PLAIN_KEY = re.compile(r"[A-Za-z_][A-Za-z0-9_]{0,63}")
#: ``rule(value, at) -> None | (at, what is wrong)``.
Rule = Callable[[Any, str], "tuple[str, str] | None"]
FLOAT_MAX = sys.float_info.max  # a Python float: comparing a huge int with it is exact


def kind_of(value: Any) -> str:
    """What ``value`` is, for a message: ``null``, ``the number 3``, ``a list of 2``, ``a table``..."""
    if value is None:
        return "null"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int) and abs(value) >= 10**20:
        return f"an integer of {len(str(abs(value)))} digits"
    if isinstance(value, int | float):
        return f"the number {value!r}"
    if isinstance(value, str):
        return f"the text {value[:40]!r}" + ("..." if len(value) > 40 else "")
    if isinstance(value, list):
        return f"a list of {len(value)}"
    return "a table"


def finite_number(value: Any) -> bool:
    """A JSON number that is a float64 (no boolean, no infinity, no integer beyond the range)."""
    if isinstance(value, float):
        return math.isfinite(value)
    if isinstance(value, int) and not isinstance(value, bool):
        return abs(value) <= FLOAT_MAX
    return False


def number_rule(null: bool) -> Rule:
    wanted = "expected a number or null" if null else "expected a number"

    def rule(value: Any, at: str) -> tuple[str, str] | None:
        if (value is None and null) or finite_number(value):
            return None
        return at, f"{wanted}, found {kind_of(value)}"

    return rule


NUMBER = number_rule(null=True)


def TEXT(value: Any, at: str) -> tuple[str, str] | None:
    return None if isinstance(value, str) else (at, f"expected text, found {kind_of(value)}")


def TEXT_OR_NULL(value: Any, at: str) -> tuple[str, str] | None:
    return (
        None
        if value is None or isinstance(value, str)
        else (at, f"expected text or null, found {kind_of(value)}")
    )


def FLAG(value: Any, at: str) -> tuple[str, str] | None:
    return None if isinstance(value, bool) else (at, f"expected true or false, found {kind_of(value)}")


def is_count(value: Any) -> bool:
    if isinstance(value, bool):
        return False
    if isinstance(value, int):
        return value >= 0
    return isinstance(value, float) and math.isfinite(value) and value.is_integer() and value >= 0


def COUNT(value: Any, at: str) -> tuple[str, str] | None:
    return None if is_count(value) else (at, f"expected a count (an integer >= 0), found {kind_of(value)}")


def COUNT_OR_NULL(value: Any, at: str) -> tuple[str, str] | None:
    return None if value is None else COUNT(value, at)


def one_of(*values: str) -> Rule:
    shown = " or ".join(repr(v) for v in values)

    def rule(value: Any, at: str) -> tuple[str, str] | None:
        return (
            None
            if isinstance(value, str) and value in values
            else (at, f"expected {shown}, found {kind_of(value)}")
        )

    return rule


FILE_NAME = re.compile(r"(?!\.{1,2}$)[^/\\\x00]+")


def FILE_NAME_OR_NULL(value: Any, at: str) -> tuple[str, str] | None:
    if value is None or (isinstance(value, str) and FILE_NAME.fullmatch(value)):
        return None
    return at, f"expected null or a file name beside the JSON file (no folder), found {kind_of(value)}"


def list_of(
    item: Rule, length: int | None = None, *, null: bool = False, what: str = "", unique: str = ""
) -> Rule:
    wanted = f"a list of {length}" if length is not None else "a list"
    wanted += f" {what}" if what else ""
    wanted += " or null" if null else ""

    def rule(value: Any, at: str) -> tuple[str, str] | None:
        if value is None and null:
            return None
        if not isinstance(value, list) or (length is not None and len(value) != length):
            return at, f"expected {wanted}, found {kind_of(value)}"
        if item is NUMBER and all_numbers(value):
            return None
        for k, element in enumerate(value):
            problem = item(element, f"{at}[{k}]")
            if problem is not None:
                return problem
        if unique:
            seen: set[str] = set()
            for k, element in enumerate(value):
                if element in seen:
                    return f"{at}[{k}]", f"the {unique} {element[:40]!r} is given twice"
                seen.add(element)
        return None

    return rule


def all_numbers(values: list[Any]) -> bool:
    """Fast path of a long list of numbers or null: True when every one is acceptable."""
    types = set(map(type, values))
    if not types <= {float, int, type(None)}:
        return False
    if int in types and not all(abs(v) <= FLOAT_MAX for v in values if type(v) is int):
        return False
    if float in types:
        floats = np.fromiter((v for v in values if type(v) is float), dtype=float)
        return bool(np.isfinite(floats).all())
    return True


def table(fields: dict[str, Rule], what: str, *, optional: tuple[str, ...] = (), null: bool = False) -> Rule:
    """A table with exactly these fields (all required but ``optional``; no other field)."""
    names = ", ".join(fields)

    def rule(value: Any, at: str) -> tuple[str, str] | None:
        if value is None and null:
            return None
        if not isinstance(value, dict):
            return at, f"expected {what}{' or null' if null else ''}, found {kind_of(value)}"
        for key, check in fields.items():
            if key not in value:
                if key in optional:
                    continue
                return f"{at}.{key}", "missing"
            problem = check(value[key], f"{at}.{key}")
            if problem is not None:
                return problem
        for key in value:
            if key not in fields:
                return f"{at}{key_path(key)}", f"unknown field; {what} has the fields {names}"
        return None

    return rule


def key_path(key: str) -> str:
    """A key in a JSON path: ``.name``, or ``["odd key"]``."""
    return f".{key}" if PLAIN_KEY.fullmatch(key) else bracket(key)


def bracket(key: str) -> str:
    """A key in a JSON path, always in brackets: ``["key"]`` (cut to 60 characters)."""
    return f"[{json.dumps(key)[:60]}]"


def free(depth: int = 0) -> Rule:
    """Any JSON value nested at most :data:`MAX_DEPTH` deep (``extra``, ``simulation``)."""

    def rule(value: Any, at: str) -> tuple[str, str] | None:
        if depth > MAX_DEPTH:
            return at, f"nested more than {MAX_DEPTH} deep"
        if isinstance(value, list):
            inner = free(depth + 1)
            for k, element in enumerate(value):
                problem = inner(element, f"{at}[{k}]")
                if problem is not None:
                    return problem
            return None
        if isinstance(value, dict):
            return free_table(depth + 1)(value, at)
        if value is None or isinstance(value, str | bool) or finite_number(value):
            return None
        return NUMBER(value, at)

    return rule


def map_of(item: Rule, null: bool = False) -> Rule:
    """A table of any keys, each value checked by ``item`` (or null, if ``null``)."""

    def rule(value: Any, at: str) -> tuple[str, str] | None:
        if value is None and null:
            return None
        if not isinstance(value, dict):
            return at, f"expected a table{' or null' if null else ''}, found {kind_of(value)}"
        for key, element in value.items():
            problem = item(element, f"{at}{bracket(key)}")
            if problem is not None:
                return problem
        return None

    return rule


def free_table(depth: int = 0, null: bool = False) -> Rule:
    """A table of any keys and free values (:func:`free`)."""
    return map_of(free(depth), null)


VECTOR = list_of(NUMBER, 3, what="numbers")
VECTOR_OR_NULL = list_of(NUMBER, 3, null=True, what="numbers")
MATRIX_OR_NULL = list_of(VECTOR, 3, null=True, what="rows of 3 numbers")
ELLIPSOID = table(
    {"semi_axes_mm": VECTOR, "directions": list_of(VECTOR, 3, what="rows of 3 numbers")},
    "an ellipsoid table",
    null=True,
)


def as_float(x: Any) -> float:
    """A checked number, null as NaN."""
    return math.nan if x is None else float(x)


def as_array(v: Any) -> np.ndarray | None:
    """A checked list of numbers as floats (null as NaN), or None for null."""
    return None if v is None else np.array(v, dtype=float)


def free_value(value: Any) -> Any:
    """A checked free-form value: plain Python, null read as NaN."""
    if value is None:
        return math.nan
    if isinstance(value, list):
        return [free_value(v) for v in value]
    if isinstance(value, dict):
        return {k: free_value(v) for k, v in value.items()}
    return value


def extra_value(value: Any, n_load_cases: int) -> Any:
    """A checked ``extra`` entry: one number (or null) per load case as a float array (null as
    NaN), anything else as a free value."""
    if (
        isinstance(value, list)
        and len(value) == n_load_cases
        and all(v is None or finite_number(v) for v in value)
    ):
        return np.array(value, dtype=float)
    return free_value(value)


def floats(values: Any) -> np.ndarray:
    """A checked list of numbers as a 1-D float array (null as NaN); empty for None."""
    return np.zeros(0) if values is None else np.array([as_float(v) for v in values], dtype=float)
