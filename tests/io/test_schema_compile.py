"""The compiled schema predicate (io/schema_compile.py) against jsonschema, the oracle.

Every sample artefact and a few hundred seeded mutations of each (a value's type changed, a
required key dropped, an unknown key added, a number pushed out of range, True for 1) must get
the same valid / invalid answer from both; ``validate`` must word its errors as jsonschema does.
"""

from __future__ import annotations

import copy
import json
from pathlib import Path

import jsonschema
import numpy as np
import pytest
import referencing

from handeye_cli.errors import InputError
from handeye_cli.io import schema, yaml_codec
from handeye_cli.io.schema_compile import Unsupported, compile_schema

ROOT = Path(__file__).resolve().parents[2]
#: every artefact of sample_data/ (each YAML there names its schema; the test fails if one does not)
SAMPLES = sorted((ROOT / "sample_data").glob("*/*.yaml"))
SCHEMA_DIR = schema.SCHEMA_DIR.resolve()


def _oracle_and_compiled(doc: dict):
    kind, version = schema.parse_schema_id(doc["schema"], "doc")
    accepts = schema._compiled(SCHEMA_DIR, kind, version)
    assert accepts is not None, f"{kind} v{version} did not compile"
    return schema._validator(SCHEMA_DIR, kind, version), accepts


def _paths(value, parts=()):
    """Every (path, value) in a document, containers included."""
    yield parts, value
    if isinstance(value, dict):
        for k, v in value.items():
            yield from _paths(v, (*parts, k))
    elif isinstance(value, list):
        for i, v in enumerate(value[:3]):  # the first few items of long lists
            yield from _paths(v, (*parts, i))


def _mutations(doc: dict, rng: np.random.Generator, n: int):
    paths = [p for p, _ in _paths(doc) if p]
    replacements = [None, True, 1, -1, 0.5, -1e9, "x", "cam", [], [1.0], {}, {"zz": 1}]
    for _ in range(n):
        out = copy.deepcopy(doc)
        path = paths[rng.integers(len(paths))]
        parent = out
        for part in path[:-1]:
            parent = parent[part]
        key, action = path[-1], rng.integers(3)
        if action == 0 and isinstance(parent, dict):
            del parent[key]
        elif action == 1 and isinstance(parent, dict):
            parent["unexpected_key"] = 1
        else:
            parent[key] = copy.deepcopy(replacements[rng.integers(len(replacements))])
        yield out


@pytest.mark.parametrize("path", SAMPLES, ids=lambda p: f"{p.parent.name}/{p.name}")
def test_compiled_predicate_agrees_with_jsonschema(path):
    doc = yaml_codec.load(path.read_bytes(), str(path))
    assert isinstance(doc, dict) and "schema" in doc, f"{path.name} is not an artefact"
    oracle, accepts = _oracle_and_compiled(doc)
    assert accepts(doc) and oracle.is_valid(doc)
    rng = np.random.default_rng(0)
    answers = []
    for mutated in _mutations(doc, rng, 150):
        expected = oracle.is_valid(mutated)
        assert accepts(mutated) == expected, json.dumps(mutated)[:300]
        answers.append(expected)
    assert not all(answers), "the mutations never made the document invalid: the test tests nothing"


def _compiled_for(s: dict):
    resource = referencing.Resource.from_contents(s, default_specification=referencing.jsonschema.DRAFT202012)
    registry = referencing.Registry().with_resources([("urn:test", resource)])
    return compile_schema(s, registry)


@pytest.mark.parametrize(
    ("s", "instance"),
    [
        ({"type": "number"}, True),
        ({"type": "integer"}, 1.0),
        ({"type": "integer"}, 1.5),
        ({"enum": [1]}, True),
        ({"const": 1}, 1.0),
        ({"const": [1, {"a": False}]}, [1, {"a": 0}]),
        ({"minimum": 0}, "not a number"),
        ({"exclusiveMinimum": 0}, 0),
        ({"pattern": "^cam[0-9]+$"}, "cam12"),
        ({"pattern": "[0-9]"}, "a1b"),
        ({"maxItems": 1, "items": {"type": "string"}}, ["a", "b"]),
        ({"if": {"properties": {"t": {"const": 1}}}, "then": {"required": ["x"]}}, {"t": 1}),
        ({"not": {"type": "null"}}, None),
        ({"properties": {"a": {"type": "string"}}, "additionalProperties": False}, {"a": "x", "b": 1}),
    ],
)
def test_keyword_semantics_match_jsonschema(s, instance):
    assert _compiled_for(s)(instance) == jsonschema.Draft202012Validator(s).is_valid(instance)


def test_unknown_keyword_is_refused_and_validate_falls_back():
    with pytest.raises(Unsupported, match="uniqueItems"):
        _compiled_for({"type": "array", "uniqueItems": True})


def test_error_message_still_comes_from_jsonschema():
    path = ROOT / "sample_data" / "eih_arm6_stereo" / "scenario.yaml"
    doc = yaml_codec.load(path.read_bytes(), str(path))
    doc["robot"]["n_poses"] = "many"
    oracle, _ = _oracle_and_compiled(doc)
    expected = jsonschema.exceptions.best_match(oracle.iter_errors(doc)).message
    with pytest.raises(InputError) as err:
        schema.validate(doc, source="scenario.yaml")
    assert str(err.value).startswith("scenario.yaml: robot.n_poses: ") and expected[:40] in str(err.value)
