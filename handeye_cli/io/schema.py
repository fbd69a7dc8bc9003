"""Artefact schemas: find, load and apply ``<kind>.v<N>.json`` (docs/pipeline.md#artefacts-and-schemas).

Every artefact is a plain JSON-compatible dict whose ``schema`` key reads
``handeye/<kind>/<version>``. :func:`validate` is the single gate every
artefact passes on read and on write; it checks, in this order:

1. the ``schema`` key: present, well formed, of the requested kind, and a
   version this handeye has a schema file for;
2. that the dict holds only JSON values (string keys, no NaN or inf, no
   dates or binary blobs that YAML can smuggle in);
3. the kind's JSON Schema (Draft 2020-12);
4. every pose under an ``a_T_b`` key (``{translation_m, quat_xyzw}`` or a 4x4
   list), through :func:`handeye_cli.model.pose_from_dict`, which refuses
   bad quaternions and non-orthonormal rotations that no JSON Schema can see.

Each failure is one :class:`~handeye_cli.errors.InputError` line shaped
``<file>: <json path>: <what is wrong>`` (docs/pipeline.md#exit-codes-and-errors).
"""

from __future__ import annotations

import functools
import json
import math
import re
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import TypeGuard, cast

import jsonschema
import jsonschema.exceptions
import referencing
from referencing.jsonschema import DRAFT202012

from handeye_cli import model
from handeye_cli.errors import InputError

#: Schemas shipped with the package (``handeye_cli/schemas`` links to the repository's ``schemas/``).
SCHEMA_DIR = Path(__file__).resolve().parent.parent / "schemas"

#: Key naming one rigid transform, ``a_T_b`` maps points in frame b into frame a (docs/frames.md).
POSE_KEY = re.compile(r"^(?P<parent>[A-Za-z0-9]+)_T_(?P<child>[A-Za-z0-9]+)$")

_SCHEMA_ID = re.compile(r"^handeye/(?P<kind>[a-z][a-z0-9_]*)/(?P<version>[1-9][0-9]*)$")
_SCHEMA_FILE = re.compile(r"^(?P<kind>[a-z][a-z0-9_]*)\.v(?P<version>[1-9][0-9]*)\.json$")
_IDENTIFIER = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")
# jsonschema messages quote the offending instance, which can be a whole frame list.
_MAX_MESSAGE_CHARS = 200


def _resolve_dir(schema_dir: str | Path | None) -> Path:
    return SCHEMA_DIR if schema_dir is None else Path(schema_dir)


@dataclass(frozen=True)
class _Catalog:
    """Everything in one schema directory, read once."""

    raw: dict[tuple[str, int], bytes]  # (kind, version) -> file content, artefact schemas only
    registry: referencing.Registry  # every schema by $id, for cross-file $ref

    @property
    def kinds(self) -> dict[str, tuple[int, ...]]:
        versions: dict[str, list[int]] = {}
        for kind, version in self.raw:
            versions.setdefault(kind, []).append(version)
        return {kind: tuple(sorted(v)) for kind, v in sorted(versions.items())}


@functools.cache
def _catalog(schema_dir: Path) -> _Catalog:
    raw: dict[tuple[str, int], bytes] = {}
    resources = []
    entries = sorted(schema_dir.iterdir()) if schema_dir.is_dir() else []
    for entry in entries:
        match = _SCHEMA_FILE.match(entry.name)
        if not match:
            continue
        data = entry.read_bytes()
        contents = json.loads(data)
        # The schemas themselves are checked once, by the tests (tests/io/test_schema.py), not on
        # every run: check_schema over all of them cost 0.6 s of each CLI call.
        resource = referencing.Resource.from_contents(contents, default_specification=DRAFT202012)
        resources.append((contents.get("$id", entry.resolve().as_uri()), resource))
        # Only a schema that constrains the `schema` key describes an artefact; the others
        # (common.v1.json) hold shared definitions and are reached through $ref alone.
        if "schema" in contents.get("properties", {}):
            raw[match["kind"], int(match["version"])] = data
    return _Catalog(raw, referencing.Registry().with_resources(resources))


def available_schemas(schema_dir: str | Path | None = None) -> dict[str, tuple[int, ...]]:
    """List the artefact kinds and versions this handeye can read.

    Parameters
    ----------
    schema_dir : str or Path, optional
        Directory of ``<kind>.v<N>.json`` files; the package's schemas by default.

    Returns
    -------
    dict
        Kind -> sorted versions, kinds sorted by name.
    """
    return _catalog(_resolve_dir(schema_dir)).kinds


@functools.cache
def _validator(schema_dir: Path, kind: str, version: int) -> jsonschema.Draft202012Validator:
    catalog = _catalog(schema_dir)
    return jsonschema.Draft202012Validator(json.loads(catalog.raw[kind, version]), registry=catalog.registry)


@functools.cache
def _compiled(schema_dir: Path, kind: str, version: int) -> Callable[[object], bool] | None:
    """The kind's schema compiled once per process (``schema_compile.py``), None if it cannot be.

    Measured on a 200-image detections document: jsonschema 4.4 s, the compiled predicate
    a few hundredths of that (bench/bench_detect.py's recording, issue 13).
    """
    from handeye_cli.io.schema_compile import Unsupported, compile_schema

    catalog = _catalog(schema_dir)
    try:
        return compile_schema(json.loads(catalog.raw[kind, version]), catalog.registry)
    except Unsupported:
        return None


def load_schema(kind: str, version: int, schema_dir: str | Path | None = None) -> dict:
    """Return the JSON Schema of ``handeye/<kind>/<version>`` as a fresh dict.

    Parameters
    ----------
    kind : str
        Artefact kind, e.g. ``"calibration"``.
    version : int
        Schema version.
    schema_dir : str or Path, optional
        Directory of ``<kind>.v<N>.json`` files; the package's schemas by default.

    Raises
    ------
    InputError
        If there is no schema for that kind and version.
    """
    directory = _resolve_dir(schema_dir)
    raw = _catalog(directory).raw.get((kind, version))
    if raw is None:
        raise InputError(f"no schema for handeye/{kind}/{version} in {directory}")
    return json.loads(raw)


def parse_schema_id(value: object, source: str) -> tuple[str, int]:
    """Split a ``schema:`` value ``handeye/<kind>/<version>`` into kind and version.

    Raises
    ------
    InputError
        Naming ``source`` if the value is not of that form.
    """
    match = _SCHEMA_ID.match(value) if isinstance(value, str) else None
    if match is None:
        raise InputError(f"{source}: schema: expected 'handeye/<kind>/<version>', got {value!r}")
    return match["kind"], int(match["version"])


def format_path(parts: tuple[str | int, ...] | list[str | int]) -> str:
    """Render a JSON path the way a person reads it: ``frames[3].cam_T_target``."""
    out = ""
    for part in parts:
        if isinstance(part, int):
            out += f"[{part}]"
        elif _IDENTIFIER.match(part):
            out += f".{part}" if out else part
        else:
            out += f"[{part!r}]"
    return out


def _where(source: str, parts: tuple[str | int, ...]) -> str:
    return f"{source}: {format_path(parts)}" if parts else source


def _one_line(message: str) -> str:
    line = " ".join(message.split())
    return line if len(line) <= _MAX_MESSAGE_CHARS else line[: _MAX_MESSAGE_CHARS - 3] + "..."


def _article(kind: str) -> str:
    return "an" if kind[:1] in "aeiou" else "a"


def _type_name(value: object) -> str:
    kind = type(value)
    return kind.__qualname__ if kind.__module__ == "builtins" else f"{kind.__module__}.{kind.__qualname__}"


def _check_json_values(value: object, source: str, parts: tuple[str | int, ...] = ()) -> None:
    # Exact types: numpy scalars subclass float, OrderedDict subclasses dict, and the YAML
    # dumper refuses both; what must go is anything JSON and YAML cannot carry unchanged.
    kind = type(value)
    if kind is dict:
        for key, item in cast(dict, value).items():
            if type(key) is not str:
                raise InputError(f"{_where(source, parts)}: key {key!r} is not a string; quote it")
            _check_json_values(item, source, (*parts, key))
    elif kind is list:
        for i, item in enumerate(cast(list, value)):
            # plain finite numbers, the bulk of an artefact, without a call each
            if type(item) is float and math.isfinite(item) or type(item) is int:
                continue
            _check_json_values(item, source, (*parts, i))
    elif kind is float:
        if not math.isfinite(cast(float, value)):
            raise InputError(f"{_where(source, parts)}: non-finite number ({value}) is not allowed")
    elif value is not None and kind not in (str, int, bool):
        raise InputError(
            f"{_where(source, parts)}: {_type_name(value)} is not a JSON value "
            "(artefacts hold mappings, lists, strings, numbers, booleans and null)"
        )


@dataclass(frozen=True)
class PoseRef:
    """One pose found in an artefact, for validation and for MCAP ``/tf``.

    Attributes
    ----------
    path : tuple of str or int
        JSON path of the pose value, e.g. ``("frames", 3, "cam_T_target")``.
    parent, child : str
        Frames of the key ``parent_T_child``: the pose maps points in ``child`` into ``parent``.
    value : dict or list
        ``{translation_m, quat_xyzw}`` (metres, unit quaternion x, y, z, w) or a 4x4 nested list.
    stamp_ns : int
        ``stamp_ns`` of the nearest enclosing object that has an integer one, else 0.
    object_id : str or None
        ``object_id`` of the nearest enclosing object that has one (grasp targets, objects).
    """

    path: tuple[str | int, ...]
    parent: str
    child: str
    value: dict | list
    stamp_ns: int
    object_id: str | None = None


def _is_pose_dict(value: object) -> TypeGuard[dict]:
    return isinstance(value, dict) and ("translation_m" in value or "quat_xyzw" in value)


def _is_matrix(value: object) -> TypeGuard[list]:
    # A 4x4 pose is a list of rows of numbers; a stack of poses is a list of such lists or dicts.
    return (
        isinstance(value, list)
        and bool(value)
        and all(isinstance(row, list) and all(not isinstance(v, (list, dict)) for v in row) for row in value)
    )


def _stamp_of(value: dict, enclosing: int) -> int:
    stamp = value.get("stamp_ns")
    return stamp if isinstance(stamp, int) and not isinstance(stamp, bool) else enclosing


def find_poses(doc: dict) -> list[PoseRef]:
    """Every pose under an ``a_T_b`` key, in document order.

    A value under such a key is a pose if it is a dict with ``translation_m`` or
    ``quat_xyzw``, or a list of rows (a 4x4 matrix); a list of those is a stack,
    one :class:`PoseRef` per element. Other values (``null`` for an absent
    transform, or a dict wrapping a pose with its sigma) are searched further.

    Parameters
    ----------
    doc : dict
        A JSON-compatible artefact.

    Returns
    -------
    list of PoseRef
    """
    found: list[PoseRef] = []

    def visit(value: object, parts: tuple[str | int, ...], stamp: int, oid: str | None) -> None:
        if isinstance(value, dict):
            stamp = _stamp_of(value, stamp)
            oid = value["object_id"] if isinstance(value.get("object_id"), str) else oid
            for key, item in value.items():
                match = POSE_KEY.match(key) if isinstance(key, str) else None
                if match and _pose_or_stack(item, (*parts, key), match, stamp, oid):
                    continue
                visit(item, (*parts, key), stamp, oid)
        elif isinstance(value, list):
            for i, item in enumerate(value):
                if isinstance(item, (dict, list)):  # scalars hold no pose: no call for each number
                    visit(item, (*parts, i), stamp, oid)

    def _pose_or_stack(
        item: object, parts: tuple[str | int, ...], match: re.Match, stamp: int, oid: str | None
    ) -> bool:
        if _is_pose_dict(item) or _is_matrix(item):
            found.append(_ref(item, parts, match, stamp, oid))
            return True
        if isinstance(item, list) and item and all(_is_pose_dict(p) or _is_matrix(p) for p in item):
            for i, pose in enumerate(item):
                found.append(_ref(pose, (*parts, i), match, stamp, oid))
            return True
        return False

    def _ref(
        item: dict | list, parts: tuple[str | int, ...], match: re.Match, stamp: int, oid: str | None
    ) -> PoseRef:
        if isinstance(item, dict):
            stamp = _stamp_of(item, stamp)
        return PoseRef(parts, match["parent"], match["child"], item, stamp, oid)

    visit(doc, (), 0, None)
    return found


def validate(
    doc: object, *, source: str, kind: str | None = None, schema_dir: str | Path | None = None
) -> dict:
    """Check an artefact dict against its schema and the rules no schema can state.

    Parameters
    ----------
    doc : object
        The decoded artefact.
    source : str
        File name to put at the start of every message (``"-"`` reads as stdin).
    kind : str, optional
        Artefact kind the caller needs (``"calibration"``); any kind if omitted.
    schema_dir : str or Path, optional
        Directory of ``<kind>.v<N>.json`` files; the package's schemas by default.

    Returns
    -------
    dict
        ``doc`` itself, unchanged, so a file read and written again keeps its bytes.

    Raises
    ------
    InputError
        One line ``<source>: <json path>: <what is wrong>`` for the first problem found.
    """
    if not isinstance(doc, dict):
        raise InputError(f"{source}: expected a mapping at the top level, got {type(doc).__name__}")
    if "schema" not in doc:
        hint = f" (e.g. 'schema: {model.schema_id(kind)}')" if kind in model.KINDS else ""
        raise InputError(f"{source}: no 'schema' key{hint}; is this a handeye artefact?")
    doc_kind, version = parse_schema_id(doc["schema"], source)
    if kind is not None and doc_kind != kind:
        raise InputError(f"{source}: expected {_article(kind)} {kind} artefact, got {doc_kind}")

    directory = _resolve_dir(schema_dir)
    known = _catalog(directory).kinds
    if version not in known.get(doc_kind, ()):
        # name the versions of the same kind when there are some, else everything we read
        shown = {doc_kind: known[doc_kind]} if doc_kind in known else known
        reads = ", ".join(f"handeye/{k}/{v}" for k, versions in shown.items() for v in versions)
        reads = reads or f"nothing: no schemas in {directory}"
        raise InputError(f"{source}: unknown schema {doc['schema']!r} (this handeye reads {reads})")

    _check_json_values(doc, source)
    accepts = _compiled(directory, doc_kind, version)
    # the compiled predicate answers fast; jsonschema, only when it says no, words the message
    if accepts is None or not accepts(doc):
        error = jsonschema.exceptions.best_match(_validator(directory, doc_kind, version).iter_errors(doc))
        if error is not None:
            raise InputError(f"{_where(source, tuple(error.absolute_path))}: {_one_line(error.message)}")
    for pose in find_poses(doc):
        model.pose_from_dict(pose.value, _where(source, pose.path))
    return doc
