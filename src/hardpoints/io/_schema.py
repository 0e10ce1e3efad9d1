"""Checking a JSON document against its JSON Schema: the subset of draft 2020-12 hardpoints uses.

A result file is checked by walking its JSON Schema (``src/hardpoints/schema/result-2.json``),
the one description of what such a file may contain; ``jsonschema`` is a test dependency only.
:class:`Validator` compiles a schema (lazily, once) into checks that return the first problem of
a document as ``(JSON path, what is wrong)``::

    ("$.joints[2].location[1]", "expected a number or null, found the text 'x'")

**Keywords.** ``type``, ``const``, ``enum``, ``minimum``, ``maximum``, ``pattern``, ``minItems``,
``maxItems``, ``maxProperties``, ``properties``, ``required``, ``additionalProperties``,
``items``, ``prefixItems``, ``uniqueItems``, ``allOf``, ``anyOf``, ``not``, ``if``/``then``/
``else`` and ``$ref`` (in the same schema, or in another one given to the validator, by its
``$id``); ``title``, ``description``, ``$comment``, ``$schema``, ``$id`` and ``$defs`` are
annotations. A schema with any other keyword is refused when it is compiled: the schema must
never say more than its reader checks. A value is a JSON value as ``json.loads`` makes it (exact
``dict``, ``list``, ``str``, ``int``, ``float``, ``bool``, ``None``); a boolean is not a number,
and ``minimum``/``maximum`` refuse NaN (which JSON does not have).

**Messages.**

- A value of the wrong kind, out of its range or off its pattern: ``expected <what the schema
  allows>, found <what it is>``. What a schema allows is its ``title``, else it is said from its
  type: ``a number or null``, ``text``, ``a list of 3 numbers or null``, ``a table``.
- ``<path>.<key>: missing``; ``<path>.<key>: unknown field; <title> has the fields ...``.
- ``<path>[k]: '0' is given twice (first at <path>[j])`` (``uniqueItems``).
- ``anyOf``: the problem found by the one alternative that takes a value of that kind (a table:
  that has one of its keys), else ``expected <one> or <the other>``.
- A ``then`` that fails adds the ``description`` of its ``if``/``then`` in parentheses.

**Speed.** A long list of numbers (a sweep of 10^5 load cases) is checked in a few calls over the
whole list (``set(map(type, ...))``, one ``numpy`` conversion), never number by number; only
when that finds something wrong is the list walked, for the message.
"""

from __future__ import annotations

import itertools
import json
import math
import re
import sys
from collections.abc import Callable, Mapping, Sequence
from functools import cache
from importlib import resources
from typing import Any, Generic, TypeVar

import numpy as np

from ._json import bracket, key_path

__all__ = ["FLOAT_MAX", "SCHEMAS", "Problem", "Validator", "finite_number", "kind_of", "shipped_schema"]

#: The JSON Schemas shipped with the package (``result-2.json``, ``result-1.json``).
SCHEMAS = resources.files("hardpoints") / "schema"

#: ``(JSON path, what is wrong)``.
Problem = tuple[str, str]
Check = Callable[[Any, str], "Problem | None"]
#: Checks a whole list at once: True when every element is valid, False when it cannot say.
FastList = Callable[[list[Any]], bool]
FLOAT_MAX = sys.float_info.max  # a Python float: comparing a huge int with it is exact
#: Lists longer than this are checked at once (shorter ones are walked: faster for a vector).
FAST_FROM = 16

ANNOTATIONS = frozenset({"$schema", "$id", "$defs", "title", "description", "$comment"})
VALUE_KEYWORDS = frozenset(
    {"type", "const", "enum", "minimum", "maximum", "pattern", "minItems", "maxItems", "maxProperties"}
)
KEYWORDS = VALUE_KEYWORDS | {
    "properties",
    "required",
    "additionalProperties",
    "items",
    "prefixItems",
    "uniqueItems",
    "allOf",
    "anyOf",
    "not",
    "if",
    "then",
    "else",
    "$ref",
}
#: The Python types of the JSON types (``integer`` also takes an integral float).
PYTHON_TYPES: dict[str, tuple[type, ...]] = {
    "null": (type(None),),
    "boolean": (bool,),
    "string": (str,),
    "number": (int, float),
    "integer": (int,),
    "array": (list,),
    "object": (dict,),
}
#: What a value of each JSON type is called in "expected ..." (an array and an integer: see _noun).
NOUNS = {
    "null": "null",
    "boolean": "true or false",
    "string": "text",
    "number": "a number",
    "object": "a table",
}
PLURALS = {"boolean": "booleans", "string": "texts", "number": "numbers", "integer": "integers"}


@cache
def shipped_schema(name: str) -> dict[str, Any]:
    """A schema of :data:`SCHEMAS` (``"result-2.json"``), read once; never change it."""
    schema: dict[str, Any] = json.loads((SCHEMAS / name).read_text(encoding="utf-8"))
    return schema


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
        return f"the text {_shown(value)}"
    if isinstance(value, list):
        return f"a list of {len(value)}"
    return "a table"


def finite_number(value: Any) -> bool:
    """A JSON number that is a float64 (no boolean, no infinity or NaN, no integer beyond the range)."""
    if isinstance(value, float):
        return math.isfinite(value)
    if isinstance(value, int) and not isinstance(value, bool):
        return abs(value) <= FLOAT_MAX
    return False


def _shown(value: Any) -> str:
    """A value in a message: a text quoted and cut to 40 characters."""
    if isinstance(value, str):
        return repr(value[:40]) + ("..." if len(value) > 40 else "")
    return json.dumps(value)[:40]


T = TypeVar("T")


class _lazy(Generic[T]):  # noqa: N801 - used as a decorator, like functools.cached_property
    """``functools.cached_property`` without its lock (which costs a node's first check dearly)."""

    def __init__(self, function: Callable[[Any], T]) -> None:
        self.function = function
        self.name = function.__name__

    def __get__(self, instance: Any, owner: Any = None) -> T:
        value = instance.__dict__[self.name] = self.function(instance)
        return value


def _either(nouns: list[str]) -> str:
    """``a or b``; ``a, or b`` when one of them has an "or" of its own."""
    return (", or " if any(" or " in n for n in nouns) else " or ").join(nouns)


class Validator:
    """A JSON Schema, compiled into checks (lazily, as documents need them).

    Parameters
    ----------
    schemas : sequence of dict
        The schema to check against, first, then the schemas its ``$ref`` may name by ``$id``.
    noun : str
        What a document is called in messages (``"a result"``): the root's title is prose.

    Raises
    ------
    ValueError
        (when a document first needs it) a keyword outside the subset above, a ``$ref`` to no schema.
    """

    def __init__(self, schemas: Sequence[Mapping[str, Any]], noun: str) -> None:
        self._by_id = {schema["$id"]: schema for schema in schemas}
        self._nodes: dict[int, _Node] = {}
        self._root = _Node(self, schemas[0], schemas[0], noun)

    def check(self, document: Any, at: str = "$") -> Problem | None:
        """The first problem of ``document`` (``at`` is its JSON path), or None when it is valid."""
        return self._root.check(document, at)

    def node(self, schema: Any, document: Mapping[str, Any]) -> _Node:
        """The node of a subschema of ``document`` (one per subschema)."""
        node = self._nodes.get(id(schema))
        if node is None:
            node = self._nodes[id(schema)] = _Node(self, schema, document)
        return node

    def resolve(self, ref: str, document: Mapping[str, Any]) -> _Node:
        """The node a ``$ref`` names: ``#/$defs/x`` in ``document``, or ``<$id>#/$defs/x``."""
        base, _, pointer = ref.partition("#")
        if base and base not in self._by_id:
            raise ValueError(f"$ref {ref!r}: no schema has the $id {base!r}")
        target: Any = self._by_id[base] if base else document
        for part in pointer.split("/")[1:]:
            target = target[part.replace("~1", "/").replace("~0", "~")]
        return self.node(target, self._by_id[base] if base else document)


class _Node:
    """One subschema: its check, what it allows (for messages), and what it admits (for anyOf)."""

    def __init__(
        self, validator: Validator, schema: Any, document: Mapping[str, Any], noun: str = ""
    ) -> None:
        self.validator = validator
        self.schema = schema
        self.document = document
        self.given_noun = noun
        #: ``check(value, at)``: the first problem of ``value`` at the JSON path ``at``, or None.
        self.check: Check = self._first_check

    # ------------------------------------------------------------------ what it allows
    @_lazy
    def noun(self) -> str:
        """What the schema allows, for ``expected ...``."""
        s = self.schema
        if self.given_noun:
            return self.given_noun
        if not isinstance(s, dict):
            return "nothing" if s is False else "anything"
        if "title" in s:
            return str(s["title"])
        if "$ref" in s:
            return self._ref.noun
        if "const" in s:
            return _shown(s["const"])
        if "enum" in s:
            return " or ".join(_shown(v) for v in s["enum"])
        if "anyOf" in s:
            return _either([self._child(a).noun for a in s["anyOf"]])
        if s.get("allOf"):
            return self._child(s["allOf"][0]).noun
        if "type" in s:
            types = _types(s)
            nouns = [self._type_noun(t) for t in types if t != "null"]
            return " or ".join(nouns + ["null"] * ("null" in types))
        return "a valid value"

    def _type_noun(self, type_: str) -> str:
        s = self.schema
        if type_ == "integer":
            return "an integer" + (f" >= {s['minimum']}" if "minimum" in s else "")
        if type_ != "array":
            return NOUNS[type_]
        length = s.get("minItems") if s.get("minItems") == s.get("maxItems") else None
        plural = self._child(s["items"]).plural if "items" in s else None
        return (
            "a list"
            + (f" of {length}" if length is not None else "")
            + ((" " if length is not None else " of ") + plural if plural else "")
        )

    @_lazy
    def plural(self) -> str | None:
        """What a list of values of this schema holds (``numbers``), or None to say nothing."""
        s = self.schema
        if not isinstance(s, dict) or "title" in s:
            return None
        if "$ref" in s:
            return self._ref.plural
        types = [t for t in _types(s) if t != "null"]
        if len(types) != 1:
            return None
        if types[0] == "array":
            return "lists" + self._type_noun("array")[len("a list") :]
        return PLURALS.get(types[0])

    # ------------------------------------------------------------------ what it admits
    @_lazy
    def types(self) -> frozenset[type] | None:
        """The Python types of the values it may take (None: any), to choose an anyOf alternative."""
        s = self.schema
        if not isinstance(s, dict):
            return None
        found: frozenset[type] | None = None
        if "type" in s:
            found = frozenset(t for name in _types(s) for t in PYTHON_TYPES[name])
        elif "const" in s or "enum" in s:
            found = frozenset(type(v) for v in ([s["const"]] if "const" in s else s["enum"]))
        elif "anyOf" in s:
            alternatives = [self._child(a).types for a in s["anyOf"]]
            found = None if None in alternatives else frozenset().union(*alternatives)  # type: ignore[arg-type]
        others = [self._child(a).types for a in s.get("allOf", [])]
        others += [self._ref.types] if "$ref" in s else []
        for other in others:
            if other is not None:
                found = other if found is None else found & other
        return found

    @_lazy
    def keys(self) -> frozenset[str]:
        """The keys of a table it describes (empty: it names none)."""
        s = self.schema
        if not isinstance(s, dict):
            return frozenset()
        keys = frozenset(s.get("properties", ()))
        for sub in [*(self._child(a) for a in s.get("allOf", [])), *([self._ref] if "$ref" in s else [])]:
            keys |= sub.keys
        return keys

    def admits(self, value: Any, by_keys: bool = True) -> bool:
        """Whether ``value`` is of a kind this schema takes (a table: with one of its keys, if any,
        unless ``by_keys`` is False)."""
        types = self.types
        if types is not None and type(value) not in types:
            if not (type(value) is float and int in types and value.is_integer()):
                return False
        if by_keys and type(value) is dict and self.keys:
            return any(key in self.keys for key in value)
        return True

    # ------------------------------------------------------------------ the check
    def _first_check(self, value: Any, at: str) -> Problem | None:
        """:attr:`check` before its first use: compiles it, then checks."""
        self.check = self._compiled()
        return self.check(value, at)

    @_lazy
    def _ref(self) -> _Node:
        return self.validator.resolve(self.schema["$ref"], self.document)

    def _child(self, schema: Any) -> _Node:
        return self.validator.node(schema, self.document)

    def _compiled(self) -> Check:
        s = self.schema
        if s is True or s == {}:
            return _accept
        if s is False:
            return lambda value, at: (at, f"nothing is allowed here, found {kind_of(value)}")
        unknown = set(s) - ANNOTATIONS - KEYWORDS
        if unknown:
            raise ValueError(f"JSON Schema keyword(s) {sorted(unknown)} not supported by this validator")
        if set(s) - ANNOTATIONS == {"$ref"}:
            return self._ref_check()
        steps: list[Check] = []
        own = _value_test(s)
        if own is not None:
            steps.append(self._own_check(own))
        if "$ref" in s:
            steps.append(_delegate(self._ref))
        if {"properties", "required", "additionalProperties"} & set(s):
            steps.append(self._table_check())
        if {"items", "prefixItems", "uniqueItems"} & set(s):
            steps.append(self._list_check())
        steps += [_delegate(self._child(sub)) for sub in s.get("allOf", [])]
        if "anyOf" in s:
            steps.append(self._any_of_check())
        if "not" in s:
            steps.append(self._not_check())
        if "if" in s:
            steps.append(self._if_check())
        return _in_turn(steps)

    def _ref_check(self) -> Check:
        """A bare ``$ref``: the target's check, called straight once it is compiled."""
        target = self._ref

        def check(value: Any, at: str) -> Problem | None:
            problem = target.check(value, at)
            self.check = target.check
            return problem

        return check

    def _own_check(self, test: Callable[[Any], bool]) -> Check:
        def check(value: Any, at: str) -> Problem | None:
            return None if test(value) else (at, f"expected {self.noun}, found {kind_of(value)}")

        return check

    def _table_check(self) -> Check:
        s = self.schema
        properties = {key: self._child(sub) for key, sub in s.get("properties", {}).items()}
        required = set(s.get("required", ()))
        fields_in_turn = [(key, key_path(key), node, key in required) for key, node in properties.items()]
        required_only = [key for key in s.get("required", ()) if key not in properties]
        additional = s.get("additionalProperties", True)
        others = None if isinstance(additional, bool) else self._child(additional)
        fields = ", ".join(properties)

        def check(value: Any, at: str) -> Problem | None:
            if type(value) is not dict:
                return None
            for key, suffix, node, needed in fields_in_turn:
                if key in value:
                    problem = node.check(value[key], at + suffix)
                    if problem is not None:
                        return problem
                elif needed:
                    return at + suffix, "missing"
            for key in required_only:
                if key not in value:
                    return at + key_path(key), "missing"
            if additional is True:
                return None
            for key, item in value.items():
                if key in properties:
                    continue
                if others is None:
                    return at + key_path(key), f"unknown field; {self.noun} has the fields {fields}"
                problem = others.check(item, at + bracket(key))
                if problem is not None:
                    return problem
            return None

        return check

    def _list_check(self) -> Check:
        s = self.schema
        prefix = [self._child(sub) for sub in s.get("prefixItems", [])]
        items = self._child(s["items"]) if "items" in s else None
        unique = bool(s.get("uniqueItems", False))

        def check(value: Any, at: str) -> Problem | None:
            if type(value) is not list:
                return None
            for k, (node, item) in enumerate(zip(prefix, value)):
                problem = node.check(item, f"{at}[{k}]")
                if problem is not None:
                    return problem
            rest = value[len(prefix) :] if prefix else value
            if items is not None and rest and not (len(rest) > FAST_FROM and items.fast and items.fast(rest)):
                test = items.test
                if test is not None and all(map(test, rest)):
                    pass  # valid: no path made for each element
                else:
                    for k, item in enumerate(rest, start=len(prefix)):
                        problem = items.check(item, f"{at}[{k}]")
                        if problem is not None:
                            return problem
            return _given_twice(value, at) if unique else None

        return check

    def _any_of_check(self) -> Check:
        alternatives = [self._child(sub) for sub in self.schema["anyOf"]]
        by_type: dict[type, list[_Node]] = {}  # the alternatives that may take a value of a type

        def check(value: Any, at: str) -> Problem | None:
            kind = type(value)
            if kind is dict or kind not in by_type:
                candidates = [node for node in alternatives if node.admits(value)]
                if not candidates and kind is dict:
                    # a table with none of the keys any alternative names: valid if one takes it (no
                    # key required), else the message says what is expected, not a missing key
                    tables = [node for node in alternatives if node.admits(value, by_keys=False)]
                    if any(node.check(value, at) is None for node in tables):
                        return None
                if kind is not dict:
                    by_type[kind] = candidates
            else:
                candidates = by_type[kind]
            if len(candidates) == 1:
                return candidates[0].check(value, at)
            if any(node.check(value, at) is None for node in candidates):
                return None
            return at, f"expected {self.noun}, found {kind_of(value)}"

        return check

    def _not_check(self) -> Check:
        node = self._child(self.schema["not"])

        def check(value: Any, at: str) -> Problem | None:
            if node.check(value, at) is not None:
                return None
            return at, f"expected anything but {node.noun}, found {kind_of(value)}"

        return check

    def _if_check(self) -> Check:
        s = self.schema
        condition = self._child(s["if"])
        then = self._child(s["then"]) if "then" in s else None
        otherwise = self._child(s["else"]) if "else" in s else None
        context = f" ({s['description']})" if "description" in s else ""

        def check(value: Any, at: str) -> Problem | None:
            branch = then if condition.check(value, at) is None else otherwise
            problem = None if branch is None else branch.check(value, at)
            return None if problem is None else (problem[0], problem[1] + context)

        return check

    # ------------------------------------------------------------------ the fast paths
    @_lazy
    def test(self) -> Callable[[Any], bool] | None:
        """Whether a value is valid, without a message, where the schema is simple enough (a
        value test, or a list of such values), else None: a list of them is tested in one ``map``."""
        s = self.schema
        if not isinstance(s, dict):
            return None
        keywords = set(s) - ANNOTATIONS
        if keywords == {"$ref"}:
            return self._ref.test
        if not keywords <= VALUE_KEYWORDS | {"items"}:
            return None
        own = _value_test(s)
        if "items" not in s:
            return own
        items = self._child(s["items"]).test
        if items is None:
            return None

        def test(value: Any) -> bool:
            return (own is None or own(value)) and (type(value) is not list or all(map(items, value)))

        return test

    @_lazy
    def fast(self) -> FastList | None:
        """A check of a whole list of values of this schema at once, where it has one (see the module)."""
        s = self.schema
        if not isinstance(s, dict):
            return None
        keywords = set(s) - ANNOTATIONS
        if keywords == {"$ref"}:
            return self._ref.fast
        if keywords == {"anyOf"}:
            fasts = [f for f in (self._child(sub).fast for sub in s["anyOf"]) if f is not None]
            return (lambda values: any(f(values) for f in fasts)) if fasts else None
        types = set(_types(s)) if "type" in s else set()
        if not types or not keywords <= {"type", "minimum", "maximum", "items", "minItems", "maxItems"}:
            return None
        scalars = types <= {"null", "boolean", "string", "number"}
        if scalars and not {"items", "minItems", "maxItems"} & keywords:
            return _fast_scalars(types, s.get("minimum", -math.inf), s.get("maximum", math.inf))
        if types <= {"null", "array"} and "array" in types and "items" in s:
            inner = self._child(s["items"]).fast
            if inner is not None and not {"minimum", "maximum"} & keywords:
                return _fast_lists("null" in types, s.get("minItems", 0), s.get("maxItems", math.inf), inner)
        return None


def _accept(value: Any, at: str) -> None:
    return None


def _delegate(node: _Node) -> Check:
    """``node.check``, looked up at each call (it is replaced when it is compiled)."""
    return lambda value, at: node.check(value, at)


def _in_turn(steps: list[Check]) -> Check:
    """The first problem found by ``steps`` in turn (a problem is a tuple: true)."""
    if not steps:
        return _accept
    if len(steps) == 1:
        return steps[0]
    if len(steps) == 2:
        first, second = steps
        return lambda value, at: first(value, at) or second(value, at)

    def check(value: Any, at: str) -> Problem | None:
        for step in steps:
            problem = step(value, at)
            if problem is not None:
                return problem
        return None

    return check


def _types(schema: Mapping[str, Any]) -> list[str]:
    type_ = schema["type"]
    return [type_] if isinstance(type_, str) else list(type_)


def _value_test(s: Mapping[str, Any]) -> Callable[[Any], bool] | None:
    """What a value itself must be (type, const, enum, range, pattern, size), as one test, or None."""
    numeric = "type" in s and set(_types(s)) <= {"number", "null"}
    if numeric and set(s) & VALUE_KEYWORDS <= {"type", "minimum", "maximum"}:
        return _number_test("null" in _types(s), s.get("minimum", -math.inf), s.get("maximum", math.inf))
    tests: list[Callable[[Any], bool]] = []
    if "type" in s:
        tests.append(_type_test(_types(s)))
    if "const" in s:
        const = s["const"]
        tests.append(lambda v: _json_equal(v, const))
    if "enum" in s:
        enum = list(s["enum"])
        tests.append(lambda v: any(_json_equal(v, e) for e in enum))
    if "minimum" in s or "maximum" in s:
        low, high = s.get("minimum", -math.inf), s.get("maximum", math.inf)
        tests.append(lambda v: type(v) not in (int, float) or low <= v <= high)
    if "pattern" in s:
        pattern = re.compile(s["pattern"])
        tests.append(lambda v: type(v) is not str or pattern.search(v) is not None)
    if "minItems" in s or "maxItems" in s:
        shortest, longest = s.get("minItems", 0), s.get("maxItems", math.inf)
        tests.append(lambda v: type(v) is not list or shortest <= len(v) <= longest)
    if "maxProperties" in s:
        most = s["maxProperties"]
        tests.append(lambda v: type(v) is not dict or len(v) <= most)
    return _both(tests)


def _both(tests: list[Callable[[Any], bool]]) -> Callable[[Any], bool] | None:
    """A test passed when every one of ``tests`` is (None for none)."""
    if not tests:
        return None
    if len(tests) == 1:
        return tests[0]
    if len(tests) == 2:
        first, second = tests
        return lambda v: first(v) and second(v)
    return lambda v: all(test(v) for test in tests)


def _number_test(null: bool, low: float, high: float) -> Callable[[Any], bool]:
    """A number in [low, high] (NaN is not), or null if ``null``."""
    numbers = (int, float)

    def test(value: Any) -> bool:
        if type(value) in numbers:
            return bool(low <= value <= high)
        return null and value is None

    return test


def _type_test(types: list[str]) -> Callable[[Any], bool]:
    python = frozenset(t for name in types for t in PYTHON_TYPES[name])
    integral_floats = "integer" in types and "number" not in types

    def test(value: Any) -> bool:
        if type(value) in python:
            return True
        return integral_floats and type(value) is float and value.is_integer()

    return test


def _json_equal(a: Any, b: Any) -> bool:
    """Equality of JSON values: ``true`` is not ``1``; ``1`` is ``1.0``."""
    if isinstance(a, bool) or isinstance(b, bool):
        return type(a) is type(b) and a == b
    if isinstance(a, int | float) and isinstance(b, int | float):
        return a == b
    if type(a) is not type(b):
        return False
    if isinstance(a, list):
        return len(a) == len(b) and all(_json_equal(x, y) for x, y in zip(a, b))
    if isinstance(a, dict):
        return a.keys() == b.keys() and all(_json_equal(a[k], b[k]) for k in a)
    return bool(a == b)


def _given_twice(values: list[Any], at: str) -> Problem | None:
    """``uniqueItems``: the second of two equal elements, or None."""
    if all(type(v) is str for v in values) and len(set(values)) == len(values):
        return None
    first: dict[Any, int] = {}
    for k, value in enumerate(values):
        key = _unique_key(value)
        if key in first:
            return f"{at}[{k}]", f"{_shown(value)} is given twice (first at {at}[{first[key]}])"
        first[key] = k
    return None


def _unique_key(value: Any) -> Any:
    if isinstance(value, bool):
        return ("boolean", value)
    if isinstance(value, int | float):
        return ("number", value)
    if isinstance(value, list | dict):
        return ("json", json.dumps(value, sort_keys=True))
    return (type(value).__name__, value)


def _fast_scalars(types: set[str], low: float, high: float) -> FastList:
    """A list of scalars: their types in one pass, their numbers in one numpy conversion."""
    python = frozenset(t for name in types for t in PYTHON_TYPES[name])
    numbers = {int, float}
    none = type(None)

    def fast(values: list[Any]) -> bool:
        found = set(map(type, values))
        if not found <= python:
            return False
        if not found & numbers:
            return True
        if found - numbers - {none}:
            return False  # numbers among texts or booleans: walked
        try:
            array = np.array(values, dtype=float)  # null -> NaN
        except (OverflowError, TypeError, ValueError):
            return False  # an integer beyond the float range: walked, for its message
        inside = int(np.count_nonzero((array >= low) & (array <= high)))
        if inside != len(values) - (values.count(None) if none in found else 0):
            return False
        # an integer just beyond the range rounds to the bound itself: walked, compared exactly
        return int not in found or not bool(np.any((array == low) | (array == high)))

    return fast


def _fast_lists(nullable: bool, shortest: int, longest: float, inner: FastList) -> FastList:
    """A list of lists (or null): their types and lengths in one pass each, their elements together."""
    allowed = frozenset({list, type(None)} if nullable else {list})

    def fast(values: list[Any]) -> bool:
        found = set(map(type, values))
        if not found <= allowed:
            return False
        rows = values
        if type(None) in found:
            rows = list(filter(None, values))  # drops null and empty lists
            if len(rows) != len(values) - values.count(None):
                return False  # an empty list: walked
        if rows and (shortest > 0 or longest < math.inf):
            lengths = set(map(len, rows))
            if min(lengths) < shortest or max(lengths) > longest:
                return False
        return inner(list(itertools.chain.from_iterable(rows)))

    return fast
