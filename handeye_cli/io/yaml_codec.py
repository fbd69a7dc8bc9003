"""YAML codec for artefacts: deterministic bytes out, one-line errors in (style.md section 3).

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

Dumping always uses the pure-Python emitter so the bytes do not depend on
whether libyaml is installed; loading uses libyaml when present (same
result, faster on large detection files).
"""

from __future__ import annotations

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


def _represent_list(dumper: yaml.SafeDumper, data: list) -> yaml.Node:
    flow = all(not isinstance(item, (list, dict)) for item in data)
    return dumper.represent_sequence("tag:yaml.org,2002:seq", data, flow_style=flow)


def _represent_str(dumper: yaml.SafeDumper, data: str) -> yaml.Node:
    # With allow_unicode PyYAML writes NEL and the Unicode line and paragraph separators raw
    # in plain scalars, and reads them back as line breaks (folded to a space); the
    # double-quoted style escapes them.
    style = '"' if any(ch in _YAML_BREAKS for ch in data) else None
    return dumper.represent_scalar("tag:yaml.org,2002:str", data, style=style)


_Dumper.add_representer(list, _represent_list)
_Dumper.add_representer(str, _represent_str)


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
    return yaml.dump(
        doc,
        Dumper=_Dumper,
        sort_keys=False,
        default_flow_style=False,
        allow_unicode=True,
        width=WIDTH,
        indent=2,
        line_break="\n",
        encoding="utf-8",
    )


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
    try:
        doc = yaml.load(data, Loader=_Loader)  # a SafeLoader: no Python objects from tags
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
    if not isinstance(doc, dict):
        got = "an empty document" if doc is None else f"a {type(doc).__name__}"
        raise InputError(f"{source}: expected a mapping (key: value) at the top level, got {got}")
    return doc
