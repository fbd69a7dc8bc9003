"""JSON Schemas compiled once into Python predicates: the fast yes/no behind ``schema.validate``.

``jsonschema`` walks the schema anew for every value it checks and builds an
error object on every branch it tries, which made validating a 200-image
detections document cost seconds (issue 13). ``compile_schema`` turns a schema
into nested closures, once per process, that only answer "valid or not";
``schema.validate`` still asks ``jsonschema`` for the message when the answer
is no, so the errors a user reads are unchanged.

Only the keywords our schemas use are compiled (``KEYWORDS``, annotations in
``IGNORED``); a schema with any other keyword raises :class:`Unsupported`, and
the caller then uses ``jsonschema`` alone. Semantics follow Draft 2020-12 as
``jsonschema`` implements them: booleans are not numbers, ``1.0`` is an
integer, ``enum``/``const`` tell ``True`` from ``1``, ``pattern`` searches, and
every keyword applies only to instances of its type.
"""

from __future__ import annotations

import re
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import referencing
from referencing.jsonschema import DRAFT202012

if TYPE_CHECKING:
    from referencing._core import Resolver as _Resolver  # `referencing` does not export the class

    Resolver = _Resolver[Any]

Predicate = Callable[[object], bool]

#: Keywords compiled; anything else (besides IGNORED) makes the schema Unsupported.
KEYWORDS = frozenset(
    {
        "type",
        "properties",
        "required",
        "additionalProperties",
        "items",
        "minItems",
        "maxItems",
        "enum",
        "const",
        "minimum",
        "maximum",
        "exclusiveMinimum",
        "exclusiveMaximum",
        "pattern",
        "$ref",
        "allOf",
        "anyOf",
        "oneOf",
        "not",
        "if",
        "then",
        "else",
    }
)
#: Annotations and containers that assert nothing by themselves (``$defs`` is reached through ``$ref``).
IGNORED = frozenset(
    {"$schema", "$id", "$defs", "$comment", "title", "description", "default", "examples", "format"}
)


class Unsupported(Exception):
    """The schema uses a keyword this compiler does not implement."""


def _is_number(value: object) -> bool:
    return type(value) in (int, float)


_TYPES: dict[str, Predicate] = {
    "object": lambda v: isinstance(v, dict),
    "array": lambda v: isinstance(v, list),
    "string": lambda v: isinstance(v, str),
    "number": _is_number,
    "integer": lambda v: type(v) is int or (type(v) is float and v.is_integer()),
    "boolean": lambda v: isinstance(v, bool),
    "null": lambda v: v is None,
}


def _equal(a: object, b: object) -> bool:
    """JSON equality as jsonschema has it: ``True`` is not ``1``, ``1`` is ``1.0``."""
    if isinstance(a, bool) or isinstance(b, bool):
        return type(a) is type(b) and a == b
    if isinstance(a, list) and isinstance(b, list):
        return len(a) == len(b) and all(_equal(x, y) for x, y in zip(a, b, strict=True))
    if isinstance(a, dict) and isinstance(b, dict):
        return a.keys() == b.keys() and all(_equal(a[k], b[k]) for k in a)
    if isinstance(a, (list, dict)) or isinstance(b, (list, dict)):
        return False
    return a == b


def _any_of(tests: tuple[Predicate, ...]) -> Predicate:
    return lambda v: any(f(v) for f in tests)


def _bounded(bound: Any, ok: Callable[[Any, Any], bool]) -> Predicate:
    """Numbers within the bound; other types pass (the keyword applies to numbers only)."""
    return lambda v: not _is_number(v) or ok(v, bound)


class _Compiler:
    def __init__(self) -> None:
        self._refs: dict[int, Predicate] = {}  # resolved URI -> predicate (recursion-safe, see _ref)

    def compile(self, schema: object, resolver: Resolver) -> Predicate:
        if schema is True or schema == {}:
            return lambda v: True
        if schema is False:
            return lambda v: False
        if not isinstance(schema, dict):
            raise Unsupported(f"schema {schema!r}")
        unknown = set(schema) - KEYWORDS - IGNORED
        if unknown:
            raise Unsupported(", ".join(sorted(unknown)))
        if "$id" in schema:
            resolver = resolver.in_subresource(DRAFT202012.create_resource(schema))
        checks: list[Predicate] = []
        if "type" in schema:
            names = schema["type"] if isinstance(schema["type"], list) else [schema["type"]]
            if not all(isinstance(n, str) and n in _TYPES for n in names):
                raise Unsupported(f"type {schema['type']!r}")
            tests = [_TYPES[n] for n in names]
            checks.append(tests[0] if len(tests) == 1 else _any_of(tuple(tests)))
        checks += self._object(schema, resolver)
        checks += self._array(schema, resolver)
        checks += self._scalar(schema)
        checks += self._logic(schema, resolver)
        if not checks:
            return lambda v: True
        if len(checks) == 1:
            return checks[0]
        all_checks = tuple(checks)
        return lambda v: all(f(v) for f in all_checks)

    def _object(self, schema: dict, resolver: Resolver) -> list[Predicate]:
        out: list[Predicate] = []
        props = {k: self.compile(s, resolver) for k, s in schema.get("properties", {}).items()}
        required = tuple(schema.get("required", ()))
        extra = schema.get("additionalProperties", True)
        extra_check = None if extra is True else self.compile(extra, resolver)
        if not props and not required and extra_check is None:
            return out

        def check(v: object) -> bool:
            if not isinstance(v, dict):
                return True
            for key in required:
                if key not in v:
                    return False
            for key, item in v.items():
                test = props.get(key)
                if test is None:
                    if extra_check is not None and not extra_check(item):
                        return False
                elif not test(item):
                    return False
            return True

        out.append(check)
        return out

    def _array(self, schema: dict, resolver: Resolver) -> list[Predicate]:
        out: list[Predicate] = []
        lo, hi = schema.get("minItems"), schema.get("maxItems")
        if lo is not None or hi is not None:
            lo, hi = lo or 0, float("inf") if hi is None else hi
            out.append(lambda v: not isinstance(v, list) or lo <= len(v) <= hi)
        if "items" in schema:
            if isinstance(schema["items"], list):
                raise Unsupported("items as a list (draft 2019 and older)")
            if schema["items"] == {"type": "number"}:  # rows of numbers, the bulk of an artefact
                out.append(lambda v: not isinstance(v, list) or all(map(_is_number, v)))
                return out
            item = self.compile(schema["items"], resolver)
            out.append(lambda v: not isinstance(v, list) or all(map(item, v)))
        return out

    def _scalar(self, schema: dict) -> list[Predicate]:
        out: list[Predicate] = []
        bounds = [
            (schema.get("minimum"), lambda v, b: v >= b),
            (schema.get("maximum"), lambda v, b: v <= b),
            (schema.get("exclusiveMinimum"), lambda v, b: v > b),
            (schema.get("exclusiveMaximum"), lambda v, b: v < b),
        ]
        for bound, ok in bounds:
            if bound is not None:
                out.append(_bounded(bound, ok))
        if "pattern" in schema:
            search = re.compile(schema["pattern"]).search
            out.append(lambda v: not isinstance(v, str) or search(v) is not None)
        if "enum" in schema:
            options = tuple(schema["enum"])
            out.append(lambda v: any(_equal(v, o) for o in options))
        if "const" in schema:
            const = schema["const"]
            out.append(lambda v: _equal(v, const))
        return out

    def _logic(self, schema: dict, resolver: Resolver) -> list[Predicate]:
        out: list[Predicate] = []
        if "$ref" in schema:
            out.append(self._ref(schema["$ref"], resolver))
        if "allOf" in schema:
            parts = tuple(self.compile(s, resolver) for s in schema["allOf"])
            out.append(lambda v: all(f(v) for f in parts))
        if "anyOf" in schema:
            parts = tuple(self.compile(s, resolver) for s in schema["anyOf"])
            out.append(lambda v: any(f(v) for f in parts))
        if "oneOf" in schema:
            parts = tuple(self.compile(s, resolver) for s in schema["oneOf"])
            out.append(lambda v: sum(1 for f in parts if f(v)) == 1)
        if "not" in schema:
            negated = self.compile(schema["not"], resolver)
            out.append(lambda v: not negated(v))
        if "if" in schema:
            test = self.compile(schema["if"], resolver)
            then = self.compile(schema.get("then", True), resolver)
            other = self.compile(schema.get("else", True), resolver)
            out.append(lambda v: then(v) if test(v) else other(v))
        return out

    def _ref(self, ref: str, resolver: Resolver) -> Predicate:
        resolved = resolver.lookup(ref)
        key = id(resolved.contents)  # the registry holds each resource once: same target, same object
        found = self._refs.get(key)
        if found is not None:
            return found
        cell: list[Predicate] = []
        # a recursive $ref meets itself through the cell before its predicate exists
        self._refs[key] = lambda v: cell[0](v)
        cell.append(self.compile(resolved.contents, resolved.resolver))
        self._refs[key] = cell[0]
        return cell[0]


def compile_schema(schema: dict, registry: referencing.Registry) -> Predicate:
    """``instance -> bool``: whether ``schema`` (Draft 2020-12, ``$ref`` through ``registry``) accepts it.

    Raises
    ------
    Unsupported
        If the schema (or one it references) uses a keyword outside ``KEYWORDS`` and ``IGNORED``.
    """
    resolver = registry.resolver()
    return _Compiler().compile(schema, resolver)
