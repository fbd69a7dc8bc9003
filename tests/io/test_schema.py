"""Schema gate: kind and version checks, JSON Schema errors as one line, poses and NaN by path."""

from __future__ import annotations

import datetime
import math
from pathlib import Path

import numpy as np
import pytest

from handeye_cli.errors import InputError
from handeye_cli.io import schema, yaml_codec

FIXTURES = Path(__file__).parent / "fixtures"
SCHEMAS = FIXTURES / "schemas"


@pytest.fixture
def doc() -> dict:
    """A fresh copy of the valid example artefact."""
    return yaml_codec.load((FIXTURES / "example.yaml").read_bytes(), "example.yaml")


def check(doc: object, kind: str | None = "example") -> dict:
    return schema.validate(doc, source="example.yaml", kind=kind, schema_dir=SCHEMAS)


def test_valid_artefact_is_returned_unchanged(doc):
    assert check(doc) is doc
    assert check(doc, kind=None) is doc


def test_schema_files_without_a_schema_key_are_definitions_not_kinds():
    # common.v1.json is only reached through $ref
    assert schema.available_schemas(SCHEMAS) == {"example": (1, 2), "recording": (1,)}


def test_cross_file_ref_is_resolved(doc):
    doc["frames"][0]["cam_T_target"]["extra"] = 1
    with pytest.raises(InputError, match=r"frames\[0\]\.cam_T_target: Additional properties"):
        check(doc)


def test_second_version_validates_with_its_own_schema():
    v2 = {
        "schema": "handeye/example/2",
        "units": "SI",
        "provenance": {"tool": "handeye 0.1.0", "command": "handeye x", "parameters": {}, "inputs": {}},
    }
    assert check(v2) is v2
    with pytest.raises(InputError, match="example.yaml: units: 'SI' was expected"):
        check({**v2, "units": "imperial"})


def test_missing_schema_key(doc):
    del doc["schema"]
    with pytest.raises(InputError, match="example.yaml: no 'schema' key"):
        check(doc)


def test_missing_schema_key_suggests_the_current_id_of_a_known_kind(doc):
    del doc["schema"]
    with pytest.raises(InputError, match=r"e\.g\. 'schema: handeye/calibration/1'"):
        check(doc, kind="calibration")


@pytest.mark.parametrize("value", [42, "handeye/example", "handeye/Example/1", "handeye/example/v1", None])
def test_malformed_schema_id(doc, value):
    doc["schema"] = value
    with pytest.raises(InputError, match="example.yaml: schema: expected 'handeye/<kind>/<version>'"):
        check(doc)


def test_unknown_schema_version_names_file_and_readable_versions(doc):
    doc["schema"] = "handeye/example/9"
    message = (
        "example.yaml: unknown schema 'handeye/example/9' "
        "(this handeye reads handeye/example/1, handeye/example/2)"
    )
    with pytest.raises(InputError) as caught:
        check(doc)
    assert str(caught.value) == message


def test_unknown_kind_lists_everything_readable(doc):
    doc["schema"] = "handeye/mystery/1"
    with pytest.raises(InputError) as caught:
        check(doc, kind=None)
    assert str(caught.value) == (
        "example.yaml: unknown schema 'handeye/mystery/1' "
        "(this handeye reads handeye/example/1, handeye/example/2, handeye/recording/1)"
    )


def test_wrong_kind(doc):
    with pytest.raises(InputError) as caught:
        check(doc, kind="calibration")
    assert str(caught.value) == "example.yaml: expected a calibration artefact, got example"


def test_wrong_kind_takes_an_before_a_vowel(doc):
    with pytest.raises(InputError, match="expected an objects artefact, got example"):
        check(doc, kind="objects")


def test_jsonschema_error_names_the_json_path(doc):
    del doc["frames"][1]["cam_T_target"]
    with pytest.raises(InputError) as caught:
        check(doc)
    assert str(caught.value) == "example.yaml: frames[1]: 'cam_T_target' is a required property"


def test_jsonschema_error_deep_path(doc):
    doc["frames"][2]["cam_T_target"]["translation_m"] = [0.0, "1", 0.0]
    where = r"frames\[2\]\.cam_T_target\.translation_m\[1\]"
    with pytest.raises(InputError, match=rf"^example.yaml: {where}: '1' is not of type 'number'$"):
        check(doc)


def test_jsonschema_message_is_one_short_line(doc):
    doc["frames"] = {"a": "x" * 1000}
    with pytest.raises(InputError) as caught:
        check(doc)
    message = str(caught.value)
    assert "\n" not in message
    assert message.startswith("example.yaml: frames: ")
    assert len(message) < 260


@pytest.mark.parametrize("value", [math.nan, math.inf, -math.inf])
def test_non_finite_number_is_named_by_path(doc, value):
    doc["frames"][0]["cam_T_target"]["translation_m"][1] = value
    with pytest.raises(InputError) as caught:
        check(doc)
    assert str(caught.value) == (
        f"example.yaml: frames[0].cam_T_target.translation_m[1]: non-finite number ({value}) is not allowed"
    )


def test_yaml_nan_is_rejected():
    data = (FIXTURES / "example.yaml").read_bytes().replace(b"[100.25, 200.5]", b"[100.25, .nan]")
    with pytest.raises(InputError, match=r"frames\[0\]\.corners_px\[0\]\[1\]: non-finite number \(nan\)"):
        check(yaml_codec.load(data, "example.yaml"))


def test_non_orthonormal_4x4_rotation_is_named_by_path(doc):
    # a sheared rotation block: 4x4 numbers satisfy the schema, only the model sees the shear
    doc["base_T_cam"] = [
        [1.0, 0.0, 0.0, 0.5],
        [0.0, 0.9, 0.3, 0.0],
        [0.0, 0.0, 1.0, 1.2],
        [0.0, 0.0, 0.0, 1.0],
    ]
    with pytest.raises(InputError, match=r"^example.yaml: base_T_cam: rotation not orthonormal"):
        check(doc)


def test_valid_4x4_pose_passes(doc):
    c, s = math.cos(0.3), math.sin(0.3)
    doc["base_T_cam"] = [[c, -s, 0.0, 0.5], [s, c, 0.0, 0.0], [0.0, 0.0, 1.0, 1.2], [0.0, 0.0, 0.0, 1.0]]
    assert check(doc) is doc


def test_bad_quaternion_is_named_by_path(doc):
    doc["frames"][1]["cam_T_target"]["quat_xyzw"] = [0.0, 0.0, 0.0, 2.0]
    with pytest.raises(InputError, match=r"^example.yaml: frames\[1\]\.cam_T_target: quaternion norm"):
        check(doc)


@pytest.mark.parametrize(
    ("value", "type_name"),
    [(datetime.date(2024, 5, 1), "datetime.date"), (np.float64(1.0), "numpy.float64"), ((1, 2), "tuple")],
)
def test_values_json_cannot_carry_are_rejected(doc, value, type_name):
    doc["extra"] = {"inner": value}
    with pytest.raises(InputError, match=rf"^example.yaml: extra\.inner: {type_name} is not a JSON value"):
        check(doc)


def test_non_string_key_is_rejected(doc):
    doc["extra"] = {1: "one"}
    with pytest.raises(InputError, match=r"example.yaml: extra: key 1 is not a string"):
        check(doc)


def test_top_level_must_be_a_mapping():
    with pytest.raises(InputError, match="example.yaml: expected a mapping at the top level, got list"):
        check([1, 2])


def test_format_path_quotes_keys_that_are_not_identifiers():
    assert schema.format_path(("provenance", "inputs", "poses.yaml")) == "provenance.inputs['poses.yaml']"
    assert schema.format_path(("frames", 3, "cam_T_target")) == "frames[3].cam_T_target"
    assert schema.format_path(()) == ""


def test_find_poses_takes_the_nearest_stamp_and_opens_stacks():
    pose = {"translation_m": [0.0, 0.0, 0.0], "quat_xyzw": [0.0, 0.0, 0.0, 1.0]}
    eye = np.eye(4).tolist()
    doc = {
        "schema": "handeye/example/1",
        "stamp_ns": 5,
        "base_T_cam": pose,
        "frames": [{"stamp_ns": 7, "cam_T_target": eye}, {"cam_T_target": pose}],
        "base_T_flange": [pose, eye],
        "cam0_T_cam1": None,
        "wrapped": {"flange_T_cam": {"pose": pose, "sigma_m": 0.001}},
    }
    found = [(ref.path, ref.parent, ref.child, ref.stamp_ns) for ref in schema.find_poses(doc)]
    assert found == [
        (("base_T_cam",), "base", "cam", 5),
        (("frames", 0, "cam_T_target"), "cam", "target", 7),
        (("frames", 1, "cam_T_target"), "cam", "target", 5),
        (("base_T_flange", 0), "base", "flange", 5),
        (("base_T_flange", 1), "base", "flange", 5),
    ]


def test_load_schema_returns_a_fresh_copy():
    first = schema.load_schema("example", 1, SCHEMAS)
    first["properties"].clear()
    assert "frames" in schema.load_schema("example", 1, SCHEMAS)["properties"]


def test_load_schema_of_unknown_version():
    with pytest.raises(InputError, match="no schema for handeye/example/3"):
        schema.load_schema("example", 3, SCHEMAS)


@pytest.mark.parametrize("path", sorted(schema.SCHEMA_DIR.glob("*.json")), ids=lambda p: p.name)
def test_every_shipped_schema_is_a_valid_draft_2020_12_schema(path):
    """Checked here once, not at run time (each CLI call used to spend 0.6 s on it)."""
    import json

    import jsonschema

    jsonschema.Draft202012Validator.check_schema(json.loads(path.read_bytes()))


def test_a_broken_schema_is_caught_by_the_check():
    import jsonschema

    with pytest.raises(jsonschema.exceptions.SchemaError):
        jsonschema.Draft202012Validator.check_schema({"type": "no-such-type"})
