"""YAML codec for artefacts: deterministic bytes out, one-line errors in (docs/pipeline.md).

The layout is fixed so that re-running a stage gives byte-identical files
and small, readable diffs:

* keys in dict order (the order a stage builds them is the field order);
* lists of scalars on one line in flow style (``[0.1, 0.2, 0.3]``), so a
  pose reads as two lines and a 4x4 matrix as four rows; anything nested in
  block style;
* floats as Python ``repr`` (PyYAML's float representer adds ``.0`` before an
  exponent so ``1e-05`` stays a float), which round-trips every double;
* no anchors or aliases, which PyYAML would otherwise emit whenever a stage
  happens to put the same list object in two places, so the bytes depend on
  content and never on object identity;
* UTF-8, ``\\n`` line ends, width 100 (long flow lists wrap at a fixed column).

Dumping uses libyaml's emitter when it is installed and the document holds
only the strings both emitters write alike (printable ASCII, no empty or
over-long keys), else the pure-Python emitter: the bytes never depend on
whether libyaml is installed (a test compares the two on every artefact
kind). Loading uses libyaml when present (same result, faster on large
detection files).

Loading is bounded: aliases may add at most :data:`MAX_ALIAS_NODES` nodes to
a document ("billion laughs" bombs expand a few lines into billions), a
recursive alias is refused, and integers are limited to 64 bits (:data:`MAX_INT`;
``10**400`` would overflow later).
"""

from __future__ import annotations

import io
import math
import re
from collections.abc import Iterator
from typing import Any, cast

import yaml

from handeye_cli.errors import InputError

#: Column at which long flow lists and long strings wrap.
WIDTH = 100

_TIMESTAMP_TAG = "tag:yaml.org,2002:timestamp"
_MERGE_TAG = "tag:yaml.org,2002:merge"
_YAML_BREAKS = frozenset("\x85\u2028\u2029")


class _Dumper(yaml.SafeDumper):
    def ignore_aliases(self, data: object) -> bool:
        return True


def _represent_list(dumper: yaml.representer.SafeRepresenter, data: list) -> yaml.Node:
    flow = all(not isinstance(item, (list, dict)) for item in data)
    return dumper.represent_sequence("tag:yaml.org,2002:seq", data, flow_style=flow)


def _represent_str(dumper: yaml.representer.SafeRepresenter, data: str) -> yaml.Node:
    # With allow_unicode PyYAML writes NEL and the Unicode line and paragraph separators raw
    # in plain scalars, and reads them back as line breaks (folded to a space); the
    # double-quoted style escapes them.
    style = '"' if any(ch in _YAML_BREAKS for ch in data) else None
    return dumper.represent_scalar("tag:yaml.org,2002:str", data, style=style)


_Dumper.add_representer(list, _represent_list)
_Dumper.add_representer(str, _represent_str)

_CDumper: type[yaml.CSafeDumper] | None = None
if hasattr(yaml, "CSafeDumper"):

    class _LibyamlDumper(yaml.CSafeDumper):
        def ignore_aliases(self, data: object) -> bool:
            return True

    _LibyamlDumper.add_representer(list, _represent_list)
    _LibyamlDumper.add_representer(str, _represent_str)
    _CDumper = _LibyamlDumper

#: Strings both emitters write alike: printable ASCII (the two analyse other code points apart).
_ASCII_PRINTABLE = re.compile(r"[ -~]*")
#: PyYAML writes a key of 128 characters or more as a complex key (``? key``), libyaml does not.
_SIMPLE_KEY_MAX = 127


def _libyaml_safe(doc: object) -> bool:
    """Whether libyaml's emitter writes ``doc`` exactly as the pure-Python one does."""
    stack = [doc]
    match = _ASCII_PRINTABLE.fullmatch
    while stack:
        item = stack.pop()
        if isinstance(item, dict):
            for key, value in item.items():
                if isinstance(key, str):
                    if not key or len(key) > _SIMPLE_KEY_MAX or not match(key):
                        return False
                elif isinstance(key, (dict, list)):
                    return False
                stack.append(value)
        elif isinstance(item, list):
            stack.extend(v for v in item if isinstance(v, (dict, list, str)))
        elif isinstance(item, str) and not match(item):
            return False
    return True


#: Most nodes aliases may add to a document, beyond the nodes written out.
MAX_ALIAS_NODES = 100_000
#: Largest integer magnitude read (no field needs more than 64 bits).
MAX_INT = 2**64
_INT_TEXT_MAX = 80  # characters: 0b and 64 binary digits, with room for underscores


class _Loader(getattr(yaml, "CSafeLoader", yaml.SafeLoader)):  # type: ignore[misc]
    def construct_mapping(self, node: yaml.MappingNode, deep: bool = False) -> dict:
        # PyYAML keeps the last of two equal keys without a word; a hand-edited
        # artefact with a duplicated key almost always means a lost value.
        seen: set[tuple[str, str]] = set()
        for key_node, _ in node.value:
            if isinstance(key_node, yaml.ScalarNode) and key_node.tag != _MERGE_TAG:
                key = (key_node.tag, key_node.value)
                if key in seen:
                    raise yaml.constructor.ConstructorError(
                        None, None, f"duplicate key {key_node.value!r}", key_node.start_mark
                    )
                seen.add(key)
        return super().construct_mapping(node, deep=deep)

    def construct_yaml_int(self, node: yaml.ScalarNode) -> int:
        # a long digit string is refused before Python converts it (slow, and refused past 4300 digits)
        value = None if len(node.value) > _INT_TEXT_MAX else super().construct_yaml_int(node)
        if value is None or abs(value) > MAX_INT:
            shown = (
                node.value
                if len(node.value) <= 24
                else f"{node.value[:20]}... ({len(node.value)} characters)"
            )
            raise yaml.constructor.ConstructorError(
                None, None, f"integer {shown} is too large (beyond 64 bits)", node.start_mark
            )
        return value


_Loader.add_constructor("tag:yaml.org,2002:int", _Loader.construct_yaml_int)


def _children(node: yaml.Node) -> list[yaml.Node]:
    if isinstance(node, yaml.SequenceNode):
        return node.value
    if isinstance(node, yaml.MappingNode):
        return [n for pair in node.value for n in pair]
    return []


def _check_aliases(root: yaml.Node) -> None:
    """Refuse a node graph whose aliases expand it by more than MAX_ALIAS_NODES, or that is cyclic."""
    size: dict[int, int] = {}  # expanded node count of each distinct node done
    open_: set[int] = set()  # distinct nodes whose children are being counted
    stack: list[tuple[yaml.Node, bool]] = [(root, False)]
    while stack:
        node, done = stack.pop()
        key = id(node)
        if done:
            open_.discard(key)
            size[key] = 1 + sum(size[id(child)] for child in _children(node))
            continue
        if key in size:
            continue
        if key in open_:
            raise yaml.composer.ComposerError(
                None, None, "recursive alias (a node inside itself)", node.start_mark
            )
        open_.add(key)
        stack.append((node, True))
        stack.extend((child, False) for child in _children(node) if id(child) not in size)
    added = size[id(root)] - len(size)
    if added > MAX_ALIAS_NODES:
        raise yaml.composer.ComposerError(
            None,
            None,
            f"aliases expand the document by {added} nodes (at most {MAX_ALIAS_NODES}; an alias bomb?)",
            root.start_mark,
        )


# Artefacts are JSON-compatible: an unquoted 2024-05-01 stays the string it is in JSON
# instead of becoming a datetime.date that the schema and the MCAP codec cannot carry.
_Loader.yaml_implicit_resolvers = {
    first: [(tag, regexp) for tag, regexp in resolvers if tag != _TIMESTAMP_TAG]
    for first, resolvers in yaml.SafeLoader.yaml_implicit_resolvers.items()
}


def dump(doc: dict) -> bytes:
    """Encode an artefact dict as deterministic UTF-8 YAML.

    Parameters
    ----------
    doc : dict
        JSON-compatible artefact (plain ``list``/``dict``/``str``/``int``/``float``/
        ``bool``/``None``; convert numpy values with ``.tolist()`` first).

    Returns
    -------
    bytes
        The YAML document, ending in a newline.
    """
    fast = _CDumper is not None and _libyaml_safe(doc)
    style: dict[str, Any] = {
        "allow_unicode": True,
        "width": WIDTH,
        "indent": 2,
        "line_break": "\n",
        "encoding": "utf-8",
    }
    if _CDumper is not None and fast and _plain(doc):
        # the events PyYAML's representer and serializer would make, streamed to libyaml without the
        # node tree (which takes a gigabyte for a calibration of 100,000 poses)
        stream = io.BytesIO()
        dumper = _CDumper(stream, **style)
        try:
            dumper.emit(yaml.StreamStartEvent(encoding="utf-8"))
            dumper.emit(yaml.DocumentStartEvent(explicit=None, version=None, tags=None))
            _emit(doc, dumper.emit, dumper.resolve)
            dumper.emit(yaml.DocumentEndEvent(explicit=None))
            dumper.emit(yaml.StreamEndEvent())
        finally:
            dumper.dispose()
        return stream.getvalue()
    return yaml.dump(
        doc, Dumper=_CDumper if fast else _Dumper, sort_keys=False, default_flow_style=False, **style
    )


_SCALAR_TAGS = {str: "str", int: "int", bool: "bool", type(None): "null", float: "float"}


def _plain(doc: object) -> bool:
    """Only dicts, lists and JSON scalars, by exact type (anything else goes through the representer)."""
    stack = [doc]
    while stack:
        item = stack.pop()
        kind = type(item)
        if kind is dict:
            stack.extend(cast(dict, item).keys())
            stack.extend(cast(dict, item).values())
        elif kind is list:
            stack.extend(cast(list, item))
        elif kind not in _SCALAR_TAGS:
            return False
    return True


def _float_text(value: float) -> str:
    """``SafeRepresenter.represent_float``'s text."""
    if value != value:
        return ".nan"
    if value in (math.inf, -math.inf):
        return ".inf" if value > 0 else "-.inf"
    text = repr(value).lower()
    return text.replace("e", ".0e", 1) if "." not in text and "e" in text else text


def _scalar_text(data: object) -> str:
    """The text the representer gives a scalar that is not a string (float, bool, None, int)."""
    kind = type(data)
    if kind is float:
        return _float_text(cast(float, data))
    if kind is bool:
        return "true" if data else "false"
    if data is None:
        return "null"
    return str(data)


#: Tags of the scalars whose text always resolves to their own tag as a plain scalar and to a
#: string when quoted: ``_float_text``, ``str(int)``, ``true``/``false`` and ``null`` (so their
#: ``implicit`` flags are ``(True, False)`` without asking the resolver; the emitter test holds it).
_SELF_RESOLVING = {
    float: "tag:yaml.org,2002:float",
    int: "tag:yaml.org,2002:int",
    bool: "tag:yaml.org,2002:bool",
    type(None): "tag:yaml.org,2002:null",
}
_PLAIN_ONLY = (True, False)


def _emit(data: object, emit, resolve) -> None:
    """Emit :func:`_events` (the same events) by direct calls: no generator per nesting level.

    Through ``yield from`` every event of a corner coordinate passed six generator frames, and the
    resolver ran for every number; writing 200 detections took 0.6 s, most of it there.
    """
    kind = type(data)
    if kind is dict:
        emit(yaml.MappingStartEvent(None, "tag:yaml.org,2002:map", True, flow_style=False))
        for key, value in data.items():  # type: ignore[attr-defined]
            _emit(key, emit, resolve)
            _emit(value, emit, resolve)
        emit(yaml.MappingEndEvent())
        return
    if kind is list:
        kinds = {type(item) for item in data}  # type: ignore[attr-defined]
        flow = not any(issubclass(k, (list, dict)) for k in kinds)
        emit(yaml.SequenceStartEvent(None, "tag:yaml.org,2002:seq", True, flow_style=flow))
        if kinds == {float}:  # a vector or matrix row: the bulk of detections and calibrations
            event, float_tag, float_text = yaml.ScalarEvent, _SELF_RESOLVING[float], _float_text
            for item in data:  # type: ignore[attr-defined]
                emit(event(None, float_tag, _PLAIN_ONLY, float_text(item)))
        else:
            for item in data:  # type: ignore[attr-defined]
                _emit(item, emit, resolve)
        emit(yaml.SequenceEndEvent())
        return
    tag = _SELF_RESOLVING.get(kind)
    if tag is None:  # strings: the resolver decides whether they need quotes
        for string_event in _events(data, resolve):
            emit(string_event)
        return
    emit(yaml.ScalarEvent(None, tag, _PLAIN_ONLY, _scalar_text(data)))


def _events(data: object, resolve) -> Iterator[yaml.Event]:
    """The events ``_Dumper`` emits for ``data`` (aliases ignored, keys in order): the representer's
    nodes (:func:`_represent_list`, :func:`_represent_str`) as the serializer turns them into events."""
    kind = type(data)
    if kind is dict:
        yield yaml.MappingStartEvent(None, "tag:yaml.org,2002:map", True, flow_style=False)
        for key, value in cast(dict, data).items():
            yield from _events(key, resolve)
            yield from _events(value, resolve)
        yield yaml.MappingEndEvent()
        return
    if kind is list:
        items = cast(list, data)
        flow = all(not isinstance(item, (list, dict)) for item in items)
        yield yaml.SequenceStartEvent(None, "tag:yaml.org,2002:seq", True, flow_style=flow)
        for item in items:
            yield from _events(item, resolve)
        yield yaml.SequenceEndEvent()
        return
    style = None
    if kind is str:
        text = cast(str, data)
        style = '"' if any(ch in _YAML_BREAKS for ch in text) else None
    else:
        text = _scalar_text(data)
    tag = f"tag:yaml.org,2002:{_SCALAR_TAGS[kind]}"
    implicit = (
        tag == resolve(yaml.ScalarNode, text, (True, False)),
        tag == resolve(yaml.ScalarNode, text, (False, True)),
    )
    yield yaml.ScalarEvent(None, tag, implicit, text, style=style)


def load(data: bytes, source: str) -> dict:
    """Decode one YAML document whose top level is a mapping.

    Parameters
    ----------
    data : bytes
        File content (UTF-8, or UTF-16 with a byte-order mark).
    source : str
        File name for the messages.

    Returns
    -------
    dict
        The document, not yet validated (see :func:`handeye_cli.io.schema.validate`).

    Raises
    ------
    InputError
        ``<source>: line L: <problem>`` for malformed YAML or a duplicated key,
        or when the top level is not a mapping.
    """
    doc = load_any(data, source)
    if not isinstance(doc, dict):
        got = "an empty document" if doc is None else f"a {type(doc).__name__}"
        raise InputError(f"{source}: expected a mapping (key: value) at the top level, got {got}")
    return doc


#: Documents of at least this many bytes are remembered, by content, for the process's next read of the
#: same bytes (a batch session's pose set is read by solve and again by evaluate): a pickle round trip
#: gives fresh objects 20 times faster than parsing the YAML again.
CACHE_MIN_BYTES = 16_384
CACHE_ENTRIES = 8
_parsed: dict[bytes, bytes] = {}


def load_any(data: bytes, source: str) -> object:
    """Decode one YAML document, whatever its top level (a list of links, a scalar); see :func:`load`."""
    if len(data) < CACHE_MIN_BYTES:
        return _load_any(data, source)
    import hashlib
    import pickle

    key = hashlib.blake2b(data, digest_size=20).digest()
    hit = _parsed.get(key)
    if hit is not None:
        return pickle.loads(hit)
    doc = _load_any(data, source)  # raises on bad YAML: nothing remembered
    if len(_parsed) >= CACHE_ENTRIES:
        _parsed.pop(next(iter(_parsed)))
    _parsed[key] = pickle.dumps(doc, protocol=pickle.HIGHEST_PROTOCOL)
    return doc


def _load_any(data: bytes, source: str) -> object:
    try:
        loader = _Loader(data)  # a SafeLoader: no Python objects from tags
        try:
            node = loader.get_single_node()
            if node is None:
                return None
            if b"&" in data:  # no anchor, no alias: nothing to expand
                _check_aliases(node)
            return loader.construct_document(node)
        finally:
            loader.dispose()
    except RecursionError as err:
        raise InputError(f"{source}: nested too deeply to read") from err
    except yaml.MarkedYAMLError as err:
        mark = err.problem_mark or err.context_mark
        problem = (err.problem or "malformed YAML").removeprefix("but ")
        if err.context:
            # the context often points at where the broken construct began, a line earlier
            started = f" started at line {err.context_mark.line + 1}" if err.context_mark else ""
            problem += f" ({err.context}{started})"
        where = f"line {mark.line + 1}: " if mark is not None else ""
        raise InputError(f"{source}: {where}{problem}") from err
    except yaml.YAMLError as err:
        # ReaderError (bytes that are not UTF-8) and friends carry no line mark
        raise InputError(f"{source}: not readable as YAML ({' '.join(str(err).split())})") from err
