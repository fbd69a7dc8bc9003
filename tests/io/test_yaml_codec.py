"""YAML codec: a fixed layout, exact float round trips, one-line errors with the line number."""

from __future__ import annotations

from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from handeye_cli.errors import InputError
from handeye_cli.io import yaml_codec

FIXTURES = Path(__file__).parent / "fixtures"


def test_layout_is_fixed():
    doc = {
        "schema": "handeye/example/1",
        "zeta": 1,
        "alpha": [0.1, 1e-05, 1e17, -0.0],
        "pose": {"translation_m": [1.0, 2.0, 3.0], "quat_xyzw": [0.0, 0.0, 0.0, 1.0]},
        "T": [[1.0, 0.0], [0.0, 1.0]],
        "frames": [{"stamp_ns": 12, "ok": True, "note": None}],
        "empty_list": [],
        "empty_map": {},
        "looks_like_other_types": ["yes", "1.5", "null", "2024-05-01"],
        "unicode": "Ø übung",
    }
    expected = """\
schema: handeye/example/1
zeta: 1
alpha: [0.1, 1.0e-05, 1.0e+17, -0.0]
pose:
  translation_m: [1.0, 2.0, 3.0]
  quat_xyzw: [0.0, 0.0, 0.0, 1.0]
T:
- [1.0, 0.0]
- [0.0, 1.0]
frames:
- stamp_ns: 12
  ok: true
  note: null
empty_list: []
empty_map: {}
looks_like_other_types: ['yes', '1.5', 'null', '2024-05-01']
unicode: Ø übung
"""
    assert yaml_codec.dump(doc) == expected.encode("utf-8")
    assert yaml_codec.load(yaml_codec.dump(doc), "x.yaml") == doc


def test_write_read_write_gives_identical_bytes():
    data = (FIXTURES / "example.yaml").read_bytes()
    first = yaml_codec.dump(yaml_codec.load(data, "example.yaml"))
    second = yaml_codec.dump(yaml_codec.load(first, "example.yaml"))
    assert first == second


def test_shared_objects_are_written_out_not_aliased():
    row = [1.0, 2.0]
    shared = {"a": row, "b": row, "c": [row, row]}
    separate = {"a": [1.0, 2.0], "b": [1.0, 2.0], "c": [[1.0, 2.0], [1.0, 2.0]]}
    assert b"&" not in yaml_codec.dump(shared)
    assert yaml_codec.dump(shared) == yaml_codec.dump(separate)


def test_long_flow_lists_wrap_at_the_fixed_width():
    data = yaml_codec.dump({"residuals_px": [0.123456789012345] * 30})
    assert max(len(line) for line in data.decode().splitlines()) <= yaml_codec.WIDTH + 25
    assert yaml_codec.load(data, "x.yaml") == {"residuals_px": [0.123456789012345] * 30}


@settings(derandomize=True, max_examples=300, deadline=None)
@given(st.lists(st.floats(allow_nan=False, allow_infinity=False), max_size=8))
def test_floats_round_trip_exactly(values):
    back = yaml_codec.load(yaml_codec.dump({"v": values}), "x.yaml")["v"]
    assert [v.hex() for v in back] == [float(v).hex() for v in values]


@settings(derandomize=True, max_examples=300, deadline=None)
@given(st.text(alphabet=st.characters(blacklist_categories=("Cs",)), max_size=40))
def test_strings_round_trip(text):
    # found by this test: NEL (U+0085) used to come back as a space
    assert yaml_codec.load(yaml_codec.dump({"s": text, text: 1}), "x.yaml") == {"s": text, text: 1}


def test_malformed_yaml_names_the_line():
    with pytest.raises(InputError) as caught:
        yaml_codec.load(b"schema: handeye/example/1\nframes: [1, 2\nname: x\n", "calib.yaml")
    assert str(caught.value).startswith("calib.yaml: line 3: did not find expected ',' or ']'")
    assert "started at line 2" in str(caught.value)


def test_bad_indentation_names_the_line():
    with pytest.raises(InputError, match=r"^calib.yaml: line 3: "):
        yaml_codec.load(b"a:\n  b: 1\n c: 2\n", "calib.yaml")


def test_duplicate_key_names_the_line():
    with pytest.raises(InputError) as caught:
        yaml_codec.load(b"schema: handeye/example/1\nname: a\nname: b\n", "calib.yaml")
    assert str(caught.value) == "calib.yaml: line 3: duplicate key 'name'"


def test_duplicate_key_in_nested_mapping():
    with pytest.raises(InputError, match=r"line 4: duplicate key 'x'"):
        yaml_codec.load(b"a:\n  x: 1\n  y: 2\n  x: 3\n", "calib.yaml")


@pytest.mark.parametrize(
    ("data", "got"),
    [(b"- 1\n- 2\n", "a list"), (b"text\n", "a str"), (b"", "an empty document"), (b"# c\n", "an empty")],
)
def test_top_level_must_be_a_mapping(data, got):
    expected = f"calib.yaml: expected a mapping \\(key: value\\) at the top level, got {got}"
    with pytest.raises(InputError, match=expected):
        yaml_codec.load(data, "calib.yaml")


def test_two_documents_are_refused():
    with pytest.raises(InputError, match=r"calib.yaml: line 2: found another document"):
        yaml_codec.load(b"a: 1\n---\nb: 2\n", "calib.yaml")


def test_bytes_that_are_not_text():
    with pytest.raises(InputError, match=r"^calib.yaml: not readable as YAML"):
        yaml_codec.load(b"a: \xff\xfe\x00\n", "calib.yaml")


def test_dates_stay_strings_as_in_json():
    assert yaml_codec.load(b"day: 2024-05-01\n", "x.yaml") == {"day": "2024-05-01"}


def test_yaml_11_exponent_without_dot_is_a_string():
    # PyYAML reads 1e-17 as a string (YAML 1.1); the dumper writes 1.0e-17, and the schema catches
    # hand-written ones: this pins the reason the float layout above is what it is.
    assert yaml_codec.load(b"v: 1e-17\nw: 1.0e-17\n", "x.yaml") == {"v": "1e-17", "w": 1e-17}
