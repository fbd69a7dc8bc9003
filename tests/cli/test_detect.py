"""`handeye detect` end to end: sample sessions, a ROS 2 bag written by rosbags, failures kept with reasons."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest

from handeye_cli.core import se3
from handeye_cli.io.artefact import read_artefact
from handeye_cli.io.yaml_codec import dump as dump_yaml
from handeye_cli.model import pose_from_dict
from handeye_cli.stages import simulate as sim_stage
from tests import ros2
from tests.cli.conftest import run_cli
from tests.scenarios import scenario_doc

SAMPLE = Path(__file__).resolve().parents[2] / "sample_data"


def _errors_vs_truth(det: dict, truth: dict) -> dict[str, np.ndarray]:
    """Per camera: (translation mm, rotation deg) of each detected board pose against the truth."""
    true = {
        (f["stamp_ns"], c): pose_from_dict(p, "truth")
        for f in truth["frames"]
        for c, p in f["cam_T_target"].items()
    }
    out: dict[str, list] = {}
    for f in det["frames"]:
        assert f["status"] == "ok", f
        T, E = true[(f["stamp_ns"], f["camera_id"])], pose_from_dict(f["cam_T_target"], "det")
        rot = np.rad2deg(se3.rotation_distance(T[:3, :3], E[:3, :3]))
        out.setdefault(f["camera_id"], []).append((1e3 * se3.translation_distance(T, E), rot))
    return {c: np.array(v) for c, v in out.items()}


@pytest.mark.parametrize(
    ("session", "recording", "truth", "limits"),
    [
        # Kinect-like: colour 1920x1080 at ~0.8 m (squares ~30 px), IR 512x424 (squares ~11 px)
        (
            "e2h_parallel4",
            "session.mcap",
            "session.ground_truth.yaml",
            {"cam0": (0.2, 0.03), "cam1": (2.0, 0.3)},
        ),
        # binocular 1280x960 at 0.5-0.7 m, ChArUco
        ("eih_arm6_stereo", "session", "session/ground_truth.yaml", {"cam0": (0.5, 0.1), "cam1": (0.5, 0.1)}),
    ],
)
def test_sample_sessions_every_frame_detected_within_the_noise(tmp_path, session, recording, truth, limits):
    out = tmp_path / "detections.yaml"
    result = run_cli(["detect", str(SAMPLE / session / recording), "-o", str(out)])
    assert result.exit_code == 0, result.stderr
    det = read_artefact(out, "detections")
    assert len(det["frames"]) == 30 and all(f["status"] == "ok" for f in det["frames"])
    assert all(not f["moving"] and f["robot_dt_ms"] < 10 for f in det["frames"])
    errors = _errors_vs_truth(det, read_artefact(SAMPLE / session / truth, "ground_truth"))
    for cam, (mm, deg) in limits.items():
        assert errors[cam][:, 0].max() < mm and errors[cam][:, 1].max() < deg, (cam, errors[cam].max(axis=0))
    if session == "eih_arm6_stereo":
        # the binocular measurement (triangulated with cam1 through the rig transform); measured
        # 0.17 mm mean, 0.56 mm and 0.21 deg at worst (60 mm baseline at 0.5-0.7 m)
        truth_doc = read_artefact(SAMPLE / session / truth, "ground_truth")
        true = {
            f["stamp_ns"]: pose_from_dict(f["cam_T_target"]["cam0"], "truth") for f in truth_doc["frames"]
        }
        for f in det["frames"]:
            if f["camera_id"] == "cam0":
                S, T = pose_from_dict(f["stereo"]["cam0_T_target"], "stereo"), true[f["stamp_ns"]]
                assert 1e3 * se3.translation_distance(S, T) < 1.0
                assert np.rad2deg(se3.rotation_distance(S[:3, :3], T[:3, :3])) < 0.4
    # the detected board pose comes with its covariance, and the corners for the refinement
    f = det["frames"][0]
    assert len(f["corners_px"]) == len(f["point_ids"]) >= 24 and np.asarray(f["cov_cam_T_target"]).shape == (
        6,
        6,
    )


# --- one small session, three ways: a ROS 2 bag (rosbags), our Foxglove MCAP, our folder ------------


@pytest.fixture(scope="module")
def session(tmp_path_factory):
    """A 4-pose eye-to-hand session rendered once; the bag holds the same pixels as our recordings."""
    root = tmp_path_factory.mktemp("three_ways")
    doc = scenario_doc("eye_to_hand", "parallel4", robot={"n_poses": 4})
    doc["cameras"][1]["image_format"] = "png"
    scen = root / "scenario.yaml"
    scen.write_bytes(dump_yaml(doc))
    for out in (root / "rec.mcap", root / "folder"):
        assert run_cli(["simulate", str(scen), "-o", str(out), "-q"]).exit_code == 0
    sess = sim_stage.run(doc, source="scenario.yaml", seed=0)
    return root, doc, sess


def _bag(path: Path, doc: dict, sess, *, extra_images=()) -> None:
    """The session as a rosbag2 bag: raw Image topics, CameraInfo, /tf base_link -> link1 -> tool0."""
    msgs = []
    link1 = se3.make_T(se3.Rz(0.7), [0.1, -0.2, 0.05])  # a fixed link of the robot, in /tf_static
    static = ros2.tf_message([ros2.transform(0, "base_link", "link1", link1)])
    msgs.append(("/tf_static", static, 0))
    for cam in doc["cameras"]:
        info = ros2.camera_info(cam["width_px"], cam["height_px"], cam["K"], "plumb_bob", cam["dist"])
        msgs.append((f"/{cam['camera_id']}/camera_info", info, 0))
    for t, P in sim_stage.robot_stream(sess):
        link1_T_tool0 = se3.invert_T(link1) @ P
        msgs.append(("/tf", ros2.tf_message([ros2.transform(t, "link1", "tool0", link1_T_tool0)]), t))
    images = list(sim_stage.render_images(sess)) + list(extra_images)
    for t, cid, _, data in images:
        pixels = cv2.imdecode(np.frombuffer(data, np.uint8), cv2.IMREAD_UNCHANGED)
        encoding = "16UC1" if pixels.dtype == np.uint16 else "mono8"
        msgs.append((f"/{cid}/image_raw", ros2.image(t, pixels, encoding, pad=3), t + 7_000_000))
    msgs.sort(key=lambda m: m[2])
    ros2.write_bag(path, msgs)


def _corners_by_frame(det: dict) -> dict:
    return {
        (f["stamp_ns"], f["camera_id"]): np.asarray(f["corners_px"])
        for f in det["frames"]
        if f["status"] == "ok"
    }


def test_bag_mcap_and_folder_give_the_same_detections(tmp_path, session):
    root, doc, sess = session
    bag = tmp_path / "bag"
    _bag(bag, doc, sess)
    outputs = {}
    scenario = str(root / "scenario.yaml")
    inputs = {
        "bag": [str(bag), "--board", scenario, "--configuration", "eye_to_hand"],
        "mcap": [str(root / "rec.mcap")],
        "folder": [str(root / "folder")],
    }
    for kind, args in inputs.items():
        out = tmp_path / f"{kind}.yaml"
        result = run_cli(["detect", *args, "-o", str(out), "-q"])
        assert result.exit_code == 0, (kind, result.stderr)
        outputs[kind] = read_artefact(out, "detections")
    reference = _corners_by_frame(outputs["mcap"])
    assert len(reference) == 8
    for kind in ("bag", "folder"):
        corners = _corners_by_frame(outputs[kind])
        assert corners.keys() == reference.keys()
        for key in reference:
            np.testing.assert_array_equal(corners[key], reference[key])
        # the robot pose at each stamp: through the tf chain for the bag, the pose stream for ours
        for a, b in zip(outputs[kind]["frames"], outputs["mcap"]["frames"], strict=True):
            np.testing.assert_allclose(
                pose_from_dict(a["base_T_flange"], "a"), pose_from_dict(b["base_T_flange"], "b"), atol=1e-9
            )


def test_failures_are_kept_with_their_reason_never_paired_with_a_wrong_pose(tmp_path, session):
    root, doc, sess = session
    stream = sim_stage.robot_stream(sess)
    end = stream[-1][0]
    grey = np.full((480, 640), 128, np.uint8)
    board_image = next(d for t, c, f, d in sim_stage.render_images(sess) if c == "cam0")
    extra = [
        (stream[len(stream) // 2][0] + 1, "cam0", "png", cv2.imencode(".png", grey)[1].tobytes()),  # no board
        (end + 5_000_000_000, "cam0", "jpeg", board_image),  # 5 s after the last robot pose
    ]
    bag = tmp_path / "bag"
    _bag(bag, doc, sess, extra_images=extra)
    out = tmp_path / "det.yaml"
    args = ["detect", str(bag), "--board", str(root / "scenario.yaml"), "--configuration", "eye_to_hand"]
    result = run_cli([*args, "-o", str(out)])
    assert result.exit_code == 0, result.stderr
    det = read_artefact(out, "detections")
    by_stamp = {(f["stamp_ns"], f["camera_id"]): f for f in det["frames"]}
    blank = by_stamp[(extra[0][0], "cam0")]
    late = by_stamp[(extra[1][0], "cam0")]
    assert blank["status"] == "failed" and blank["reason"] == "board_not_found"
    assert late["status"] == "failed" and late["reason"] == "no_robot_pose" and "base_T_flange" not in late
    assert "1 board_not_found" in result.stderr and "1 no_robot_pose" in result.stderr


def test_one_or_two_processes_write_the_same_bytes(tmp_path, session):
    root, _, _ = session
    outs = []
    for jobs in ("1", "2"):
        out = tmp_path / jobs / "det.yaml"
        out.parent.mkdir()
        assert run_cli(["detect", str(root / "rec.mcap"), "-o", str(out), "-j", jobs, "-q"]).exit_code == 0
        # the provenance records the option; all before it is the result
        outs.append(out.read_bytes().split(b"\nprovenance:")[0])
    assert outs[0] == outs[1] and len(outs[0]) > 10_000


def test_unknown_topic_and_missing_board_are_one_line_errors(tmp_path, session):
    root, doc, sess = session
    bag = tmp_path / "bag"
    _bag(bag, doc, sess)
    out = tmp_path / "det.yaml"
    result = run_cli(["detect", str(bag), "--configuration", "eye_to_hand", "-o", str(out)])
    assert result.exit_code == 2 and "pass --board" in result.stderr
    args = ["detect", str(bag), "--board", str(root / "scenario.yaml"), "--configuration", "eye_to_hand"]
    result = run_cli([*args, "--image-topic", "/nope/image_raw", "-o", str(out)])
    assert result.exit_code == 2 and "/cam0/image_raw" in result.stderr
    assert len(result.stderr.strip().splitlines()) == 1 and not out.exists()
