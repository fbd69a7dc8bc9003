"""Large pose-pair tables read and artefacts written in one go, exactly as the row-by-row code does (issue 12)."""

from __future__ import annotations

import math

import numpy as np
import pytest
import yaml

from handeye_cli.core import se3
from handeye_cli.errors import InputError
from handeye_cli.io import posepairs
from handeye_cli.io import yaml_codec as yc
from handeye_cli.model import pose_from_dict, pose_to_dict


def _poses(n: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    T = se3.make_T(se3.random_rotation(rng, n), rng.uniform(-0.5, 0.5, (n, 3)))
    T[0, :3, :3] = np.diag([1.0, -1.0, -1.0])  # Shepperd branches other than w
    T[1, :3, :3] = np.diag([-1.0, 1.0, -1.0])
    T[2, :3, :3] = np.diag([-1.0, -1.0, 1.0])
    return T


def _csv(P: np.ndarray, C: np.ndarray, quat: bool) -> bytes:
    cols = posepairs.CSV_QUAT_COLUMNS if quat else posepairs.CSV_MATRIX_COLUMNS
    lines = [",".join(cols)]
    for k, (p, c) in enumerate(zip(P, C, strict=True)):
        if quat:
            vals = [
                *p[:3, 3],
                *se3.quat_xyzw_from_matrix(p[:3, :3]),
                *c[:3, 3],
                *se3.quat_xyzw_from_matrix(c[:3, :3]),
            ]
        else:
            vals = [*p[:3].ravel(), *c[:3].ravel()]
        lines.append(",".join([repr(0.1 * k)] + [repr(float(v)) for v in vals]))
    return ("\n".join(lines) + "\n").encode()


@pytest.mark.parametrize("quat", [True, False])
def test_csv_read_in_one_go_equals_row_by_row(quat):
    P, C = _poses(300, 1), _poses(300, 2)
    data = _csv(P, C, quat)
    raw = posepairs.raw_from_csv(data, "t.csv")
    # the row-by-row reading, as pose_from_dict decodes each pose
    rows = data.decode().splitlines()[1:]
    for k, row in enumerate(rows):
        v = np.array([float(x) for x in row.split(",")[1:]])
        for half, got in ((v[: v.size // 2], raw.robot[k]), (v[v.size // 2 :], raw.camera[k])):
            if quat:
                want = pose_from_dict(
                    {"translation_m": half[:3].tolist(), "quat_xyzw": half[3:].tolist()}, "x"
                )
            else:
                want = pose_from_dict(np.vstack([half.reshape(3, 4), [0, 0, 0, 1]]), "x")
            np.testing.assert_array_equal(got, want)
    assert raw.stamps_s == [0.1 * k for k in range(300)]
    np.testing.assert_allclose(raw.robot, P, atol=1e-12)


@pytest.mark.parametrize(
    ("bad", "fragment"),
    [("nan", "line 5 (flange): pose has non-finite values"), ("x", "line 5: not a number"), ("", "line 5")],
)
def test_csv_bad_row_still_named(bad, fragment):
    data = _csv(_poses(10, 1), _poses(10, 2), True).decode().splitlines()
    row = data[4].split(",")
    row[1] = bad
    data[4] = ",".join(row)
    with pytest.raises(InputError, match=fragment.replace("(", r"\(").replace(")", r"\)")):
        posepairs.raw_from_csv(("\n".join(data) + "\n").encode(), "t.csv")


def test_csv_not_a_rotation_still_named():
    data = _csv(_poses(10, 1), _poses(10, 2), False).decode().splitlines()
    row = data[6].split(",")
    row[13 + 1] = "2.0"  # target_m00: not orthonormal
    data[6] = ",".join(row)
    with pytest.raises(InputError, match=r"line 7 \(target\).*not orthonormal"):
        posepairs.raw_from_csv(("\n".join(data) + "\n").encode(), "t.csv")


def test_poseset_frames_as_pose_to_dict_writes_them():
    P, C = _poses(50, 3), _poses(50, 4)
    raw = posepairs.raw_from_csv(_csv(P, C, True), "t.csv")
    doc = posepairs.poseset_from_raw(raw, source="t.csv", provenance={}, configuration="eye_in_hand")
    for k, f in enumerate(doc["frames"]):
        assert f["base_T_flange"] == pose_to_dict(raw.robot[k])
        assert f["observations"][0]["cam_T_target"] == pose_to_dict(raw.camera[k])


def test_one_pose_quaternion_paths_equal_the_stacked():
    R = _poses(500, 5)[:, :3, :3]
    q = se3.quat_xyzw_from_matrix(R)
    np.testing.assert_array_equal(np.stack([se3.quat_xyzw_from_matrix(r) for r in R]), q)
    np.testing.assert_array_equal(
        np.stack([se3.matrix_from_quat_xyzw(v) for v in q]), se3.matrix_from_quat_xyzw(q)
    )
    for bad in ([0.0, 0.0, 0.0, 0.0], [math.nan, 0.0, 0.0, 1.0], [math.inf, 0.0, 0.0, 1.0]):
        with pytest.raises(InputError, match="zero or not finite"):
            se3.matrix_from_quat_xyzw(np.array(bad))


def _pyyaml_dump(doc: dict) -> bytes:
    return yaml.dump(doc, Dumper=yc._CDumper, sort_keys=False, default_flow_style=False, allow_unicode=True,
                     width=yc.WIDTH, indent=2, line_break="\n", encoding="utf-8")  # fmt: skip


def test_dump_nodes_built_directly_equal_the_representers():
    doc = {
        "floats": [1e17, math.nan, math.inf, -math.inf, -0.0, 0.1, 1e-300, 5e-324, 2.5],
        "ints": [2**62, -3, 0],
        "flags": [True, False, None],
        "strings": [
            "true",
            "123",
            "",
            "a: b",
            "- x",
            "null",
            "~",
            "0x1F",
            "1e3",
            "yes",
            " lead",
            "x\ny",
            "#c",
        ],
        "nested": {"k": [{"a": 1}, [1, 2], []], "e": {}, "1": 2},
        7: "int key",
        "frames": [{"index": i, "rot_deg": i * 1e-3, "matrix": [[1.0, 0.0], [0.0, 1.0]]} for i in range(50)],
    }
    assert yc.dump(doc) == _pyyaml_dump(doc)
    assert yc.load(yc.dump(doc), "x")["strings"] == doc["strings"]
