"""`handeye simulate` end to end: recordings that open, images whose corners sit where the truth says."""

from __future__ import annotations

import base64
import json
import subprocess
import sys

import numpy as np
import pytest
import yaml

from handeye_cli.convert import board_from_dict, camera_from_dict
from handeye_cli.core import se3
from handeye_cli.io.artefact import read_artefact
from handeye_cli.io.yaml_codec import dump as dump_yaml
from handeye_cli.model import pose_from_dict
from tests.cli.conftest import run_cli
from tests.scenarios import scenario_doc


@pytest.fixture
def e2h_scenario(tmp_path):
    path = tmp_path / "scenario.yaml"
    doc = scenario_doc("eye_to_hand", "parallel4", robot={"n_poses": 4}, objects={"count": 2, "z_m": -0.85})
    path.write_bytes(dump_yaml(doc))
    return path


def _detect_chessboard(img: np.ndarray, inner: tuple[int, int]) -> np.ndarray | None:
    import cv2

    if img.dtype == np.uint16:  # IR: percentile stretch to 8 bit (docs/recordings.md#images)
        lo, hi = np.percentile(img, [1, 99])
        img = np.clip((img.astype(float) - lo) * 255.0 / (hi - lo), 0, 255).astype(np.uint8)
    found, corners = cv2.findChessboardCornersSB(img, inner, flags=cv2.CALIB_CB_ACCURACY)
    return corners.reshape(-1, 2) if found else None


def test_mcap_recording_lists_channels_with_schemas_and_corners_land_on_the_truth(tmp_path, e2h_scenario):
    import cv2
    from mcap.reader import make_reader

    out = tmp_path / "session.mcap"
    result = run_cli(["simulate", str(e2h_scenario), "-o", str(out), "--seed", "1"])
    assert result.exit_code == 0, result.stderr
    truth = read_artefact(tmp_path / "session.ground_truth.yaml", "ground_truth")
    assert (tmp_path / "session.objects.yaml").exists()

    with out.open("rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        channels = {c.topic: summary.schemas[c.schema_id] for c in summary.channels.values()}
        for topic in (
            "/cam0/image/compressed",
            "/cam1/image/compressed",
            "/cam0/calibration",
            "/robot/pose",
            "/tf",
        ):
            assert topic in channels, sorted(channels)
            assert channels[topic].encoding == "jsonschema" and channels[topic].data
        images = {}
        for _, channel, message in reader.iter_messages(
            topics=["/cam0/image/compressed", "/cam1/image/compressed"]
        ):
            payload = json.loads(message.data)
            stamp = payload["timestamp"]["sec"] * 10**9 + payload["timestamp"]["nsec"]
            images[(channel.topic.split("/")[1], stamp)] = payload
    assert len(images) == 2 * 4

    board = board_from_dict(truth["board"])
    inner = (board.squares_x - 1, board.squares_y - 1)
    errors = []
    for frame in truth["frames"]:
        for cam_doc in truth["cameras"]:
            cam = camera_from_dict(cam_doc)
            payload = images[(cam.camera_id, frame["stamp_ns"])]
            buf = np.frombuffer(base64.b64decode(payload["data"]), np.uint8)
            img = cv2.imdecode(buf, cv2.IMREAD_UNCHANGED)
            assert img.shape == (cam.height_px, cam.width_px)
            assert img.dtype == (np.uint16 if cam_doc.get("bit_depth") == 16 else np.uint8)
            cam_T_target = pose_from_dict(frame["cam_T_target"][cam.camera_id], "truth")
            expected = cam.project(se3.apply_T(cam_T_target, board.object_points()))
            found = _detect_chessboard(img, inner)
            assert found is not None, f"board not found in frame {frame['index']} of {cam.camera_id}"
            # the detector may start from the opposite corner: compare in the matching order
            d = min((np.linalg.norm(c - expected, axis=1) for c in (found, found[::-1])), key=np.max)
            errors.append(d)
    errors = np.concatenate(errors)
    # Squares of 9-18 px, turned by the robot's yaw, with blur, noise, JPEG and uneven light: measured
    # 0.03-0.18 px RMS per view and 0.57 px at worst; a renderer off by a pixel, or a wrong pose, fails.
    assert np.sqrt(np.mean(errors**2)) < 0.25
    assert errors.max() < 0.8


def test_folder_recording_is_byte_identical_on_a_rerun(tmp_path, e2h_scenario):
    runs = []
    for name in ("a", "b"):  # the same output name: it is part of the provenance's command line
        out = tmp_path / name / "session"
        out.parent.mkdir()
        result = run_cli(["simulate", str(e2h_scenario), "-o", str(out), "--seed", "3", "-q"])
        assert result.exit_code == 0, result.stderr
        runs.append(
            {p.relative_to(out).as_posix(): p.read_bytes() for p in sorted(out.rglob("*")) if p.is_file()}
        )
    assert runs[0].keys() == runs[1].keys()
    assert {"poses.yaml", "recording.yaml", "ground_truth.yaml", "objects.yaml"} <= set(runs[0])
    assert sum(k.startswith("images/") for k in runs[0]) == 2 * 4
    assert all(runs[0][k] == runs[1][k] for k in runs[0])
    manifest = read_artefact(tmp_path / "a" / "session" / "recording.yaml", "recording")
    assert manifest["frames"][0]["images"]["cam1"].endswith(".png")  # 16-bit IR stays lossless


def test_emit_poseset_to_stdout_pipes_into_a_reader(tmp_path, e2h_scenario):
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "handeye_cli",
            "simulate",
            str(e2h_scenario),
            "--emit",
            "poseset",
            "-o",
            "-",
            "--ground-truth",
            str(tmp_path / "gt.yaml"),
            "-q",
        ],
        capture_output=True,
        check=False,
    )
    assert proc.returncode == 0, proc.stderr.decode()
    assert proc.stderr == b""  # -q: nothing on stderr, and the artefact alone on stdout
    doc = yaml.safe_load(proc.stdout)
    assert doc["schema"] == "handeye/poseset/1" and len(doc["frames"]) == 4
    assert doc["dof"] == 4


def test_same_seed_same_poseset_other_seed_differs(tmp_path, e2h_scenario):
    outs = []
    for seed in ("5", "5", "6"):
        out = tmp_path / str(len(outs)) / "poses.yaml"
        out.parent.mkdir()
        args = ["simulate", str(e2h_scenario), "--emit", "poseset", "-o", str(out), "--seed", seed]
        assert run_cli(args).exit_code == 0
        outs.append(out.read_bytes())
    assert outs[0] == outs[1] and outs[0] != outs[2]


BAD_INPUTS = {
    "malformed_yaml": (b"schema: handeye/scenario/1\nrobot: [unclosed\n", "line"),
    "unknown_version": (b"schema: handeye/scenario/9\n", "handeye/scenario/1"),
    "nan_pose": (None, "non-finite"),
    "bad_quaternion": (None, "quaternion norm"),
}


@pytest.mark.parametrize("case", sorted(BAD_INPUTS))
def test_bad_scenario_exits_2_with_one_line_and_leaves_the_output_alone(tmp_path, case):
    data, needle = BAD_INPUTS[case]
    if data is None:
        doc = scenario_doc("eye_in_hand", "arm6")
        value = float("nan") if case == "nan_pose" else 1.5
        doc["truth"]["flange_T_cam"]["quat_xyzw"] = [0.0, 0.0, 0.0, value]
        data = yaml.safe_dump(doc).encode()
    scen = tmp_path / "scenario.yaml"
    scen.write_bytes(data)
    out = tmp_path / "poses.yaml"
    out.write_bytes(b"previous result\n")
    result = run_cli(["simulate", str(scen), "--emit", "poseset", "-o", str(out)])
    assert result.exit_code == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and "scenario.yaml" in lines[0] and needle in lines[0], result.stderr
    assert out.read_bytes() == b"previous result\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["poses.yaml", "scenario.yaml"]


def test_mcap_scenario_cut_in_the_middle_exits_2(tmp_path):
    from handeye_cli.io.artefact import write_artefact

    full = tmp_path / "scenario.mcap"
    write_artefact(full, scenario_doc("eye_in_hand", "arm6"))
    cut = tmp_path / "cut.mcap"
    data = full.read_bytes()
    cut.write_bytes(data[: len(data) // 2])
    result = run_cli(["simulate", str(cut), "--emit", "poseset", "-o", str(tmp_path / "p.yaml")])
    assert result.exit_code == 2
    assert "cut.mcap" in result.stderr and "truncated" in result.stderr
    assert len(result.stderr.strip().splitlines()) == 1
    assert not (tmp_path / "p.yaml").exists()


def test_a_recording_must_be_mcap_or_a_folder(tmp_path, e2h_scenario):
    result = run_cli(["simulate", str(e2h_scenario), "-o", str(tmp_path / "rec.yaml")])
    assert result.exit_code == 2 and "a .mcap file or a folder" in result.stderr


def test_scenario_from_stdin(tmp_path, e2h_scenario):
    out = tmp_path / "poses.yaml"
    args = [
        "simulate",
        "-",
        "--emit",
        "poseset",
        "-o",
        str(out),
        "--ground-truth",
        str(tmp_path / "gt.yaml"),
        "-q",
    ]
    result = run_cli(args, input=e2h_scenario.read_bytes())
    assert result.exit_code == 0, result.stderr
    doc = read_artefact(out, "poseset")
    assert doc["provenance"]["inputs"] == {"stdin": doc["provenance"]["inputs"]["stdin"]}
    assert doc["provenance"]["inputs"]["stdin"].startswith("sha256:")
    assert doc["provenance"]["command"].startswith("handeye simulate - ")
