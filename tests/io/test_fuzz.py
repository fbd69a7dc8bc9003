"""Readers under arbitrary input (issue 12): bytes and YAML structures give InputError (exit 2), nothing else.

Also the YAML codec's bounds (alias bombs, huge integers, deep nesting) and its
libyaml emitter, which must write exactly the bytes of the pure-Python one.
"""

from __future__ import annotations

import time

import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from handeye_cli.errors import InputError
from handeye_cli.io import yaml_codec
from handeye_cli.io.artefact import decode_artefact
from handeye_cli.model import KINDS
from tests.examples import example_documents

FUZZ = settings(max_examples=40, deadline=None, suppress_health_check=list(HealthCheck))

_scalars = st.none() | st.booleans() | st.integers() | st.floats() | st.text(max_size=20)
_keys = st.sampled_from(
    ["schema", "configuration", "frames", "index", "base_T_flange", "translation_m", "quat_xyzw",
     "observations", "camera_id", "cam_T_target", "provenance", "dof", "pairs", "robot", "x"]
)  # fmt: skip
_trees = st.recursive(
    _scalars,
    lambda inner: st.lists(inner, max_size=5) | st.dictionaries(_keys, inner, max_size=5),
    max_leaves=30,
)
_schemas = st.sampled_from([f"handeye/{kind}/1" for kind in sorted(KINDS)] + ["handeye/poseset/9", "x"])


def _only_input_errors(call) -> None:
    try:
        call()
    except InputError as err:
        assert str(err).startswith(("fuzz.", "-:")) or "fuzz." in str(err), str(err)


@FUZZ
@given(st.binary(max_size=400))
def test_arbitrary_bytes_give_input_error(data):
    for fmt in ("yaml", "mcap", None):
        _only_input_errors(lambda fmt=fmt: decode_artefact(data, "fuzz.yaml", fmt=fmt))


@FUZZ
@given(_schemas, st.dictionaries(_keys, _trees, max_size=6))
def test_arbitrary_yaml_structures_give_input_error(schema, body):
    data = yaml_codec.dump({"schema": schema, **body})
    for kind in (None, "poseset", "calibration"):
        _only_input_errors(lambda kind=kind: decode_artefact(data, "fuzz.yaml", kind))


@FUZZ
@given(st.sampled_from(sorted(KINDS)), st.data())
def test_one_field_of_a_valid_artefact_broken_gives_input_error(kind, data):
    doc = example_documents_cached()[kind]
    keys = sorted(doc)
    key = data.draw(st.sampled_from(keys))
    broken = {**doc, key: data.draw(_trees)}
    _only_input_errors(lambda: decode_artefact(yaml_codec.dump(broken), "fuzz.yaml", kind))


@FUZZ
@given(st.binary(max_size=300) | st.dictionaries(_keys, _trees, max_size=6).map(yaml_codec.dump))
def test_pose_pair_table_reader_gives_input_error(tmp_path_factory, data):
    from handeye_cli.io.posepairs import read_poses

    folder = tmp_path_factory.mktemp("fuzz")
    for name in ("fuzz.yaml", "fuzz.csv"):
        path = folder / name
        path.write_bytes(data)
        _only_input_errors(lambda path=path: read_poses(path, provenance={}, configuration=None))


@FUZZ
@given(st.lists(st.lists(st.floats(allow_nan=True) | st.text(max_size=6), max_size=9), max_size=8))
def test_csv_tables_give_input_error(tmp_path_factory, rows):
    from handeye_cli.io.posepairs import read_poses

    path = tmp_path_factory.mktemp("fuzz") / "fuzz.csv"
    path.write_text("\n".join(",".join(str(v) for v in row) for row in rows))
    _only_input_errors(lambda: read_poses(path, provenance={}, configuration=None))


_CACHE: dict = {}


def example_documents_cached() -> dict:
    if not _CACHE:
        _CACHE.update(example_documents())
    return _CACHE


# --- the codec's bounds ----------------------------------------------------------------------------


def _bomb(levels: int, width: int = 10) -> bytes:
    lines = ["a0: &a0 [" + ", ".join(["lol"] * width) + "]"]
    lines += [f"a{i}: &a{i} [" + ", ".join([f"*a{i - 1}"] * width) + "]" for i in range(1, levels)]
    return ("\n".join(lines) + "\n").encode()


def test_alias_bomb_is_refused_fast():
    start = time.perf_counter()
    with pytest.raises(InputError, match=r"bomb\.yaml: line 1: aliases expand the document by \d+ nodes"):
        yaml_codec.load(_bomb(10), "bomb.yaml")
    assert time.perf_counter() - start < 1.0


def test_a_few_aliases_are_still_read():
    data = b"cam: &c {fx: 1.0, fy: 2.0}\nleft: *c\nright: *c\nlist: &l [1, 2]\nagain: *l\n"
    doc = yaml_codec.load(data, "ok.yaml")
    assert doc["left"] == doc["right"] == {"fx": 1.0, "fy": 2.0} and doc["again"] == [1, 2]
    # the limit counts nodes added: a bomb just under it is read, one just over is not
    assert len(yaml_codec.load(_bomb(4), "small.yaml")["a3"]) == 10
    with pytest.raises(InputError, match="alias bomb"):
        yaml_codec.load(_bomb(6), "big.yaml")


def test_recursive_alias_is_refused():
    with pytest.raises(InputError, match=r"r\.yaml: line 1: recursive alias"):
        yaml_codec.load(b"a: &a [1, *a]\n", "r.yaml")


@pytest.mark.parametrize("text", ["x: " + "9" * 400, "x: -" + "1" * 25, "x: 0x" + "f" * 30])
def test_huge_integers_are_refused(text):
    with pytest.raises(InputError, match=r"i\.yaml: line 1: integer .* is too large \(beyond 64 bits\)"):
        yaml_codec.load(text.encode(), "i.yaml")


def test_64_bit_integers_are_read():
    assert yaml_codec.load(f"x: {2**64}\ny: {-(2**63)}\n".encode(), "i.yaml") == {"x": 2**64, "y": -(2**63)}


def test_deep_nesting_is_input_error():
    with pytest.raises(InputError, match="d.yaml"):
        yaml_codec.load(b"x: " + b"[" * 20_000 + b"]" * 20_000, "d.yaml")
    block = b"".join(b"  " * k + b"- \n" for k in range(3000))
    with pytest.raises(InputError, match="d.yaml"):
        yaml_codec.load(b"x:\n" + block, "d.yaml")


def test_load_any_reads_lists():
    assert yaml_codec.load_any(b"- a\n- b\n", "l.yaml") == ["a", "b"]
    assert yaml_codec.load_any(b"", "l.yaml") is None


# --- libyaml emitter: the same bytes ---------------------------------------------------------------

needs_libyaml = pytest.mark.skipif(yaml_codec._CDumper is None, reason="PyYAML built without libyaml")


def _pure(doc) -> bytes:
    return yaml.dump(
        doc, Dumper=yaml_codec._Dumper, sort_keys=False, default_flow_style=False, allow_unicode=True,
        width=yaml_codec.WIDTH, indent=2, line_break="\n", encoding="utf-8",
    )  # fmt: skip


@needs_libyaml
@pytest.mark.parametrize("kind", sorted(KINDS))
def test_libyaml_emitter_writes_every_kind_as_the_pure_one(kind):
    doc = example_documents_cached()[kind]
    assert yaml_codec._libyaml_safe(doc), "our artefacts should take the fast path"
    assert yaml_codec.dump(doc) == _pure(doc)


_ascii = st.text(st.characters(min_codepoint=32, max_codepoint=126), max_size=120)
_plain_keys = st.from_regex(r"\A[a-z_][a-z0-9_]{0,15}\Z")
_ascii_trees = st.recursive(
    st.none() | st.booleans() | st.integers() | st.floats() | _ascii,
    lambda inner: st.lists(inner, max_size=25) | st.dictionaries(_plain_keys | _ascii, inner, max_size=5),
    max_leaves=40,
)


@needs_libyaml
@settings(max_examples=100, deadline=None, suppress_health_check=list(HealthCheck))
@given(st.dictionaries(_plain_keys, _ascii_trees, max_size=5))
def test_dump_is_the_pure_emitters_bytes(doc):
    assert yaml_codec.dump(doc) == _pure(doc)


def test_documents_libyaml_would_write_apart_take_the_pure_path():
    for doc in ({"": None}, {"k" * 130: 1}, {"u": "Ø übung"}, {"x": ["a\x85b"]}):
        assert not yaml_codec._libyaml_safe(doc)
        assert yaml_codec.dump(doc) == _pure(doc)
