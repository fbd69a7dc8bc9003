"""Readers: ROS 2 bags written by rosbags (not by us), our Foxglove MCAP and folders, controller presets."""

from __future__ import annotations

import inspect
import io
import shutil
import tracemalloc
from pathlib import Path

import cv2
import numpy as np
import pytest
import yaml
from mcap.writer import Writer as McapWriter
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.rosbag2.enums import CompressionMode

from handeye_cli.core import se3
from handeye_cli.errors import InputError
from handeye_cli.io import recording
from handeye_cli.io.readers import PRESETS, open_recording, poses_from_controller
from tests.ros2 import (
    TS,
    S,
    camera_info,
    compressed,
    image,
    pose_stamped,
    tf_message,
    transform,
    write_bag,
)

LATENCY_NS = 7_000_000  # log time minus header stamp: the recorder writes after the capture
IMAGE_STAMPS = [S + 50_000_000, S + 250_000_000, S + 450_000_000]
TF_STAMPS = [S + k * 100_000_000 for k in range(6)]  # 1.0 .. 1.5 s, between the image stamps


# --- the session every bag test reads ------------------------------------------------------------

K_COLOUR = [[500.0, 0, 16], [0, 505.0, 12], [0, 0, 1]]
K_MONO = [[300.0, 0, 15.5], [0, 300.0, 11.5], [0, 0, 1]]


def base_T_link1(stamp_ns: int) -> np.ndarray:
    t = (stamp_ns - S) / S
    return se3.make_T(se3.Rz(0.8 * t) @ se3.Rx(0.3 * t), [0.1 + 0.2 * t, -0.05, 0.4])


LINK1_T_LINK2 = se3.make_T(se3.Ry(0.25), [0.0, 0.0, 0.3])  # static, on /tf_static


def link2_T_tool0(stamp_ns: int) -> np.ndarray:
    t = (stamp_ns - S) / S
    return se3.make_T(se3.Ry(-0.6 * t) @ se3.Rz(0.2), [0.02 * t, 0.0, 0.1])


@pytest.fixture(scope="module")
def pixels() -> dict[str, list[np.ndarray]]:
    rng = np.random.default_rng(3)
    return {
        "mono8": [rng.integers(0, 256, (24, 31), dtype=np.uint8) for _ in IMAGE_STAMPS],
        "rgb8": [rng.integers(0, 256, (24, 32, 3), dtype=np.uint8) for _ in IMAGE_STAMPS],
        "mono16": [rng.integers(0, 65536, (20, 16), dtype=np.uint16) for _ in IMAGE_STAMPS],
        "16UC1": [rng.integers(0, 65536, (20, 16), dtype=np.uint16) for _ in IMAGE_STAMPS],
        "jpeg": [
            cv2.imencode(".jpg", rng.integers(0, 256, (24, 32, 3), dtype=np.uint8))[1].tobytes()
            for _ in IMAGE_STAMPS
        ],
    }


def session_messages(pixels: dict, stamps=IMAGE_STAMPS, tf_stamps=TF_STAMPS, static=True) -> list:
    first = stamps[0] - LATENCY_NS
    msgs = [
        (
            "/colour/camera_info",
            camera_info(32, 24, K_COLOUR, "rational_polynomial", [0.1, -0.2, 0, 0, 0.01, 0, 0, 0]),
            first,
        ),
        (
            "/mono/camera_info",
            camera_info(31, 24, K_MONO, "plumb_bob", [0.05, -0.01, 0.001, 0.002, 0.0]),
            first,
        ),
        ("/ir/camera_info", camera_info(16, 20, K_MONO, "equidistant", [0.01, 0.002, 0, 0]), first),
        ("/depth/camera_info", camera_info(16, 20, K_MONO, "plumb_bob", [0.0] * 5), first),
        ("/jpeg/camera_info", camera_info(32, 24, K_COLOUR, "plumb_bob", [0.0] * 5), first),
    ]
    if static:
        msgs.append(("/tf_static", tf_message([transform(0, "link1", "link2", LINK1_T_LINK2)]), first))
    for stamp in tf_stamps:
        links = [
            transform(stamp, "base_link", "link1", base_T_link1(stamp)),
            transform(stamp, "link2", "tool0", link2_T_tool0(stamp)),
        ]
        msgs.append(("/tf", tf_message(links), stamp + 1_000_000))
    for i, stamp in enumerate(stamps):
        k = i % len(IMAGE_STAMPS)
        log = stamp + LATENCY_NS
        msgs += [
            ("/mono/image_raw", image(stamp, pixels["mono8"][k], "mono8", pad=5), log),
            ("/colour/image_raw", image(stamp, pixels["rgb8"][k], "rgb8"), log),
            ("/ir/image_raw", image(stamp, pixels["mono16"][k], "mono16", bigendian=True), log),
            ("/depth/image_raw", image(stamp, pixels["16UC1"][k], "16UC1", pad=2), log),
            ("/jpeg/image_raw/compressed", compressed(stamp, pixels["jpeg"][k]), log),
        ]
    return sorted(msgs, key=lambda m: m[2])


# camera ids follow the sorted image topics
CAMERAS = {
    "cam0": "/colour/image_raw",
    "cam1": "/depth/image_raw",
    "cam2": "/ir/image_raw",
    "cam3": "/jpeg/image_raw/compressed",
    "cam4": "/mono/image_raw",
}


def expected_pixels(pixels: dict, topic: str, k: int) -> np.ndarray:
    if topic == "/colour/image_raw":
        return pixels["rgb8"][k][..., ::-1]  # decoded colour is BGR
    if topic == "/jpeg/image_raw/compressed":
        return cv2.imdecode(np.frombuffer(pixels["jpeg"][k], np.uint8), cv2.IMREAD_UNCHANGED)
    return pixels[
        {"/mono/image_raw": "mono8", "/ir/image_raw": "mono16", "/depth/image_raw": "16UC1"}[topic]
    ][k]


def expected_base_T_tool0(stamp_ns: int) -> np.ndarray:
    """The chain by hand: each dynamic link interpolated between its two tf samples, SLERP."""
    k = int(np.searchsorted(TF_STAMPS, stamp_ns, side="right") - 1)
    t0, t1 = TF_STAMPS[k], TF_STAMPS[k + 1]
    s = (stamp_ns - t0) / (t1 - t0)
    a = se3.interpolate_T(base_T_link1(t0), base_T_link1(t1), s)
    b = se3.interpolate_T(link2_T_tool0(t0), link2_T_tool0(t1), s)
    return a @ LINK1_T_LINK2 @ b


@pytest.fixture(scope="module")
def bag(tmp_path_factory, pixels) -> Path:
    path = tmp_path_factory.mktemp("bags") / "session"
    write_bag(path, session_messages(pixels))
    return path


def check_session(rec, pixels, stamps=IMAGE_STAMPS) -> None:
    assert {cid: m.distortion_model for cid, m in rec.cameras.items()} == {
        "cam0": "rational_polynomial",
        "cam1": "plumb_bob",
        "cam2": "equidistant",
        "cam3": "plumb_bob",
        "cam4": "plumb_bob",
    }
    np.testing.assert_array_equal(rec.cameras["cam0"].K, K_COLOUR)
    np.testing.assert_array_equal(rec.cameras["cam0"].dist, [0.1, -0.2, 0, 0, 0.01, 0, 0, 0])
    np.testing.assert_array_equal(rec.cameras["cam4"].dist, [0.05, -0.01, 0.001, 0.002, 0.0])
    assert (rec.cameras["cam4"].width_px, rec.cameras["cam4"].height_px) == (31, 24)
    frames = list(rec.image_frames())
    assert len(frames) == 5 * len(stamps)
    # stamp order (ties in camera order), header stamps and not log times
    assert [(f.stamp_ns, f.camera_id) for f in frames] == [(s, c) for s in stamps for c in sorted(CAMERAS)]
    for n, frame in enumerate(frames):
        assert frame.topic == CAMERAS[frame.camera_id]
        want = expected_pixels(pixels, frame.topic, (n // 5) % len(IMAGE_STAMPS))
        got = frame.decode()
        assert got.dtype == want.dtype and got.shape == want.shape
        np.testing.assert_array_equal(got, want)


def test_ros2_bag_reads_cameras_images_in_stamp_order_and_pixels(bag, pixels):
    rec = open_recording(bag)
    assert rec.warnings == []
    assert rec.topics()["/tf"] == "tf2_msgs/msg/TFMessage"
    check_session(rec, pixels)


def test_ros2_bag_tf_chain_interpolates_every_link_at_image_stamps(bag):
    rec = open_recording(bag)
    for stamp in IMAGE_STAMPS:
        got = rec.lookup_transform("base_link", "tool0", np.array([stamp]))[0]
        np.testing.assert_allclose(got, expected_base_T_tool0(stamp), atol=1e-9)
    stamps, base_T_flange = rec.robot_poses()  # frames found: base_link -> tool0 is the only chain
    np.testing.assert_array_equal(stamps, TF_STAMPS)
    for stamp, T_ in zip(stamps, base_T_flange, strict=True):
        np.testing.assert_allclose(T_, base_T_link1(stamp) @ LINK1_T_LINK2 @ link2_T_tool0(stamp), atol=1e-12)
    assert rec.tf_tree() == "base_link -> link1 -(static)-> link2 -> tool0"


def test_tf_lookup_outside_the_data_and_missing_static_link(tmp_path, pixels, bag):
    with pytest.raises(InputError, match=r"not at 0\.900000000 s \(tf does not extrapolate\)"):
        open_recording(bag).lookup_transform("base_link", "tool0", np.array([S - 100_000_000]))
    write_bag(tmp_path / "nostatic", session_messages(pixels, static=False))
    with pytest.raises(InputError, match=r"tf tree: base_link -> link1; link2 -> tool0"):
        open_recording(tmp_path / "nostatic").robot_poses()
    static_tf = {
        "transforms": [
            {
                "parent": "link1",
                "child": "link2",
                **dict(zip(("translation_m", "quat_xyzw"), pose(LINK1_T_LINK2), strict=True)),
            }
        ]
    }
    rec = open_recording(tmp_path / "nostatic", static_tf=static_tf)
    got = rec.lookup_transform("base_link", "tool0", np.array(IMAGE_STAMPS[:1]))[0]
    np.testing.assert_allclose(got, expected_base_T_tool0(IMAGE_STAMPS[0]), atol=1e-9)


def pose(T_: np.ndarray) -> tuple[list, list]:
    return T_[:3, 3].tolist(), se3.quat_xyzw_from_matrix(T_[:3, :3]).tolist()


def test_pose_topic_frame_resolved_through_tf(tmp_path):
    base_T_world = se3.make_T(se3.Rz(np.pi), [1.0, 2.0, 0.0])  # UR-style: the base turned half a turn
    world_T_flange = [se3.make_T(se3.Rx(0.1 * i), [0.3, 0.1 * i, 0.5]) for i in range(3)]
    msgs = [("/tf_static", tf_message([transform(0, "base_link", "world", base_T_world)]), S)]
    msgs += [
        ("/robot/pose", pose_stamped(S + i * S, "world", T_), S + i * S)
        for i, T_ in enumerate(world_T_flange)
    ]
    write_bag(tmp_path / "b", msgs)
    rec = open_recording(tmp_path / "b", base_frame="base_link")
    assert rec.cameras == {} and "no image topics" in rec.warnings[0]
    stamps, base_T_flange = rec.robot_poses()
    np.testing.assert_array_equal(stamps, [S, 2 * S, 3 * S])
    np.testing.assert_allclose(base_T_flange, base_T_world @ np.array(world_T_flange), atol=1e-12)
    # without --base-frame the poses stay in their own frame
    np.testing.assert_allclose(open_recording(tmp_path / "b").robot_poses()[1], world_T_flange, atol=1e-12)


# --- split and compressed bags ---------------------------------------------------------------


def test_split_bag_reads_its_files_in_order(tmp_path, pixels):
    stamps = [S + 50_000_000 + k * 100_000_000 for k in range(4)]
    msgs = session_messages(pixels, stamps=stamps)
    cut = next(i for i, m in enumerate(msgs) if m[2] > stamps[1] + LATENCY_NS)
    write_bag(tmp_path / "a", msgs[:cut])
    # the second file repeats the camera infos, as rosbag2 does not; the reader takes the first
    write_bag(tmp_path / "b", [m for m in msgs if m[0].endswith("camera_info")] + msgs[cut:])
    bag = tmp_path / "split"
    bag.mkdir()
    shutil.move(tmp_path / "a" / "a.mcap", bag / "split_0.mcap")
    shutil.move(tmp_path / "b" / "b.mcap", bag / "split_1.mcap")
    meta = yaml.safe_load((tmp_path / "a" / "metadata.yaml").read_text())
    meta["rosbag2_bagfile_information"]["relative_file_paths"] = ["split_0.mcap", "split_1.mcap"]
    (bag / "metadata.yaml").write_text(yaml.safe_dump(meta))
    rec = open_recording(bag)
    check_session(rec, pixels, stamps)
    assert rec.robot_poses()[0].tolist() == TF_STAMPS


@pytest.mark.parametrize("mode", [CompressionMode.STORAGE, CompressionMode.FILE], ids=["chunks", "file"])
def test_zstd_compressed_bag(tmp_path, pixels, mode):
    write_bag(tmp_path / "z", session_messages(pixels), compression=mode)
    suffix = ".mcap.zstd" if mode == CompressionMode.FILE else ".mcap"
    assert (tmp_path / "z" / f"z{suffix}").is_file()
    rec = open_recording(tmp_path / "z")
    check_session(rec, pixels)
    np.testing.assert_allclose(
        rec.lookup_transform("base_link", "tool0", np.array(IMAGE_STAMPS))[1],
        expected_base_T_tool0(IMAGE_STAMPS[1]),
        atol=1e-9,
    )


# --- our own recordings: Foxglove JSON MCAP and folder -----------------------------------------

SIM_STAMPS = [2 * S, 2 * S + 500_000_000, 3 * S]


@pytest.fixture(scope="module")
def sim_session() -> dict:
    rng = np.random.default_rng(11)
    cameras = [
        {
            "camera_id": "cam0",
            "width_px": 64,
            "height_px": 48,
            "K": [[80.0, 0.0, 32.0], [0.0, 80.0, 24.0], [0.0, 0.0, 1.0]],
            "distortion_model": "plumb_bob",
            "dist": [0.1, -0.05, 0.001, 0.0, 0.0],
        },
        {
            "camera_id": "cam1",
            "width_px": 32,
            "height_px": 24,
            "K": [[40.0, 0.0, 16.0], [0.0, 40.0, 12.0], [0.0, 0.0, 1.0]],
            "distortion_model": "equidistant",
            "dist": [0.01, 0.0, 0.0, 0.0],
        },
    ]
    images = []
    for stamp in SIM_STAMPS:
        colour = rng.integers(0, 256, (48, 64, 3), dtype=np.uint8)
        ir = rng.integers(0, 65536, (24, 32), dtype=np.uint16)
        images.append((stamp, "cam0", "jpeg", cv2.imencode(".jpg", colour)[1].tobytes()))
        images.append((stamp, "cam1", "png", cv2.imencode(".png", ir)[1].tobytes()))
    poses = [
        (s, se3.make_T(se3.Rz(0.3 * i) @ se3.Rx(0.1 * i), [0.4, -0.2, 0.5 + 0.01 * i]))
        for i, s in enumerate(SIM_STAMPS)
    ]
    return {"cameras": cameras, "images": images, "robot_poses": poses}


def sim_manifest(session: dict, folder: bool) -> dict:
    frames = [
        {
            "index": i,
            "stamp_ns": stamp,
            "images": {
                cid: f"images/{cid}_{i:04d}.{ext}" if folder else f"/{cid}/image/compressed"
                for cid, ext in (("cam0", "jpg"), ("cam1", "png"))
            },
        }
        for i, stamp in enumerate(SIM_STAMPS)
    ]
    return {"schema": "handeye/recording/1", "cameras": session["cameras"], "frames": frames}


@pytest.mark.parametrize("kind", ["mcap", "folder"])
def test_our_simulated_recordings_read_back(tmp_path, sim_session, kind):
    if kind == "mcap":
        path = tmp_path / "sim.mcap"
        recording.write_recording_mcap(
            path, manifest=sim_manifest(sim_session, False), manifest_schema={}, **sim_session
        )
    else:
        path = tmp_path / "sim"
        recording.write_recording_folder(path, manifest=sim_manifest(sim_session, True), **sim_session)
    rec = open_recording(path)
    assert rec.warnings == []
    for camera in sim_session["cameras"]:
        model = rec.cameras[camera["camera_id"]]
        assert model.distortion_model == camera["distortion_model"]
        np.testing.assert_array_equal(model.K, camera["K"])
        np.testing.assert_array_equal(model.dist, camera["dist"])
        assert (model.width_px, model.height_px) == (camera["width_px"], camera["height_px"])
    frames = list(rec.image_frames())
    assert [(f.stamp_ns, f.camera_id) for f in frames] == [(s, c) for s, c, _, _ in sim_session["images"]]
    for frame, (_, _, _, data) in zip(frames, sim_session["images"], strict=True):
        np.testing.assert_array_equal(
            frame.decode(), cv2.imdecode(np.frombuffer(data, np.uint8), cv2.IMREAD_UNCHANGED)
        )
    stamps, base_T_flange = rec.robot_poses()
    np.testing.assert_array_equal(stamps, SIM_STAMPS)
    np.testing.assert_allclose(base_T_flange, [T_ for _, T_ in sim_session["robot_poses"]], atol=1e-12)


# --- what the file holds decides; when it cannot, the error lists it ------------------------------


def test_ambiguous_image_topics_are_listed_and_settled_by_the_option(tmp_path, pixels):
    msgs = [
        ("/camera/camera_info", camera_info(31, 24, K_MONO, "plumb_bob", [0.0] * 5), S),
        ("/camera/image_raw", image(S, pixels["mono8"][0], "mono8"), S),
        ("/camera/image_raw/compressed", compressed(S, pixels["jpeg"][0]), S),
    ]
    write_bag(tmp_path / "amb", msgs)
    with pytest.raises(
        InputError,
        match=r"amb: 2 image topics for one camera \(calibration '/camera/camera_info'\), pass --image-topic "
        r"\(present: /camera/image_raw, /camera/image_raw/compressed\)",
    ):
        open_recording(tmp_path / "amb")
    rec = open_recording(tmp_path / "amb", image_topics=["/camera/image_raw/compressed"])
    assert [f.topic for f in rec.image_frames()] == ["/camera/image_raw/compressed"]
    with pytest.raises(
        InputError, match=r"no topic '/left/image_raw' \(present: /camera/camera_info, /camera/im"
    ):
        open_recording(tmp_path / "amb", image_topics=["/left/image_raw"])
    with pytest.raises(InputError, match=r"no topic '/robot/pose' \(present: /camera/camera_info"):
        open_recording(
            tmp_path / "amb", image_topics=["/camera/image_raw"], pose_topic="/robot/pose"
        ).robot_poses()


def test_missing_camera_info_is_a_clear_error(tmp_path, pixels):
    write_bag(tmp_path / "noinfo", [("/camera/image_raw", image(S, pixels["mono8"][0], "mono8"), S)])
    with pytest.raises(
        InputError, match=r"no camera info for image topic '/camera/image_raw'.*present: none"
    ):
        open_recording(tmp_path / "noinfo")


def test_rectified_topic_uses_P_without_distortion(tmp_path, pixels):
    info = camera_info(31, 24, K_MONO, "plumb_bob", [0.2, 0.1, 0, 0, 0])
    info.p[:] = [290.0, 0, 14.0, -29.0, 0, 290.0, 11.0, 0, 0, 0, 1, 0]  # Tx = -fx * 0.1 m baseline
    write_bag(
        tmp_path / "rect",
        [("/cam/camera_info", info, S), ("/cam/image_rect", image(S, pixels["mono8"][0], "mono8"), S)],
    )
    camera = open_recording(tmp_path / "rect").cameras["cam0"]
    assert camera.distortion_model == "none"
    np.testing.assert_array_equal(camera.K, [[290.0, 0, 14.0], [0, 290.0, 11.0], [0, 0, 1]])


def test_unknown_distortion_model(tmp_path, pixels):
    msgs = [
        ("/cam/camera_info", camera_info(31, 24, K_MONO, "fov", [0.9]), S),
        ("/cam/image_raw", image(S, pixels["mono8"][0], "mono8"), S),
    ]
    write_bag(tmp_path / "fov", msgs)
    with pytest.raises(
        InputError, match=r"topic '/cam/camera_info': distortion model 'fov' is not supported"
    ):
        open_recording(tmp_path / "fov")


def test_unsupported_encoding_and_corrupt_jpeg_fail_per_frame(tmp_path, pixels):
    jpeg = pixels["jpeg"][0]
    msgs = [
        ("/a/camera_info", camera_info(31, 24, K_MONO, "plumb_bob", [0.0] * 5), S),
        ("/b/camera_info", camera_info(32, 24, K_MONO, "plumb_bob", [0.0] * 5), S),
        ("/a/image_raw", image(S + 500_000_000, pixels["mono8"][0], "yuv422"), S),
        ("/b/image_raw/compressed", compressed(S + 250_000_000, jpeg[: len(jpeg) // 2]), S),
        (
            "/b/image_raw/compressed",
            compressed(S + 750_000_000, b"\xff\xd8\xff" + b"\x00" * 40 + b"\xff\xd9"),
            S,
        ),
        ("/b/image_raw/compressed", compressed(S + 900_000_000, jpeg), S),
    ]
    write_bag(tmp_path / "bad", msgs)
    frames = list(open_recording(tmp_path / "bad").image_frames())
    assert [f.stamp_ns for f in frames] == [
        S + 250_000_000,
        S + 500_000_000,
        S + 750_000_000,
        S + 900_000_000,
    ]
    with pytest.raises(
        InputError, match=r"topic '/b/image_raw/compressed' at stamp 1\.250000000 s: JPEG .*truncated"
    ):
        frames[0].decode()
    with pytest.raises(
        InputError, match=r"topic '/a/image_raw' at stamp 1\.500000000 s: unsupported image encoding 'yuv422'"
    ):
        frames[1].decode()
    with pytest.raises(
        InputError,
        match=r"topic '/b/image_raw/compressed' at stamp 1\.750000000 s: jpeg data does not decode",
    ):
        frames[2].decode()
    assert frames[3].decode().shape == (24, 32, 3)  # the stream goes on after bad frames


def test_unparsable_schema_channel_is_skipped_with_a_warning(tmp_path, pixels):
    path = tmp_path / "srv"
    writer = Writer(path, version=9, storage_plugin=StoragePlugin.MCAP)
    with writer:
        # a service-event channel as rosbag2 records it: the raw .srv text as its ros2msg schema
        srv = writer.add_connection(
            "/add_two_ints/_service_event",
            "example_interfaces/srv/AddTwoInts_Event",
            msgdef="int64 a\nint64 b\n---\nint64 sum\n",
            rihs01="RIHS01_" + "0" * 64,
        )
        writer.write(srv, S, b"\x00\x01\x00\x00" + bytes(24))
        for topic, message, log_time in session_messages(pixels):
            conn = next((c for c in writer.connections if c.topic == topic), None)
            conn = conn or writer.add_connection(topic, message.__msgtype__, typestore=TS)
            writer.write(conn, log_time, TS.serialize_cdr(message, message.__msgtype__))
    rec = open_recording(path)
    assert len(rec.warnings) == 1
    assert (
        "channel '/add_two_ints/_service_event' (example_interfaces/srv/AddTwoInts_Event)" in rec.warnings[0]
    )
    assert "skipped" in rec.warnings[0]
    check_session(rec, pixels)


def test_ros2idl_schema_falls_back_to_rosbags(tmp_path, pixels):
    buffer = io.BytesIO()
    writer = McapWriter(buffer)
    writer.start(profile="ros2", library="test")
    schema = writer.register_schema("sensor_msgs/msg/Image", "ros2idl", b"module sensor_msgs { };")
    info_schema = writer.register_schema("sensor_msgs/msg/CameraInfo", "ros2idl", b"")
    image_channel = writer.register_channel("/cam/image_raw", "cdr", schema)
    info_channel = writer.register_channel("/cam/camera_info", "cdr", info_schema)
    info = camera_info(31, 24, K_MONO, "plumb_bob", [0.0] * 5)
    writer.add_message(info_channel, S, TS.serialize_cdr(info, info.__msgtype__), S)
    msg = image(S + 5, pixels["mono8"][0], "mono8", pad=3)
    writer.add_message(image_channel, S, TS.serialize_cdr(msg, msg.__msgtype__), S)
    writer.finish()
    (tmp_path / "idl.mcap").write_bytes(buffer.getvalue())
    (frame,) = open_recording(tmp_path / "idl.mcap").image_frames()
    assert frame.stamp_ns == S + 5
    np.testing.assert_array_equal(frame.decode(), pixels["mono8"][0])


def test_truncated_mcap(tmp_path, bag):
    data = (bag / "session.mcap").read_bytes()
    for cut in (len(data) // 2, len(data) - 3):
        (tmp_path / "cut.mcap").write_bytes(data[:cut])
        with pytest.raises(InputError, match=r"cut\.mcap: MCAP file is truncated or corrupt"):
            open_recording(tmp_path / "cut.mcap")
    (tmp_path / "text.mcap").write_bytes(b"not an mcap file at all")
    with pytest.raises(InputError, match=r"text\.mcap: not an MCAP file"):
        open_recording(tmp_path / "text.mcap")


def test_protobuf_foxglove_names_the_missing_package(tmp_path):
    try:
        import mcap_protobuf  # noqa: F401

        pytest.skip("mcap-protobuf-support is installed")
    except ImportError:
        pass
    buffer = io.BytesIO()
    writer = McapWriter(buffer)
    writer.start(profile="", library="test")
    schema = writer.register_schema("foxglove.CompressedImage", "protobuf", b"\x0a\x00")
    channel = writer.register_channel("/cam/image", "protobuf", schema)
    writer.add_message(channel, S, b"\x00", S)
    writer.finish()
    (tmp_path / "pb.mcap").write_bytes(buffer.getvalue())
    with pytest.raises(InputError, match=r"channel '/cam/image'.*needs the package mcap-protobuf-support"):
        open_recording(tmp_path / "pb.mcap")


# --- streaming -----------------------------------------------------------------------------


def test_image_frames_stream_with_bounded_memory(tmp_path):
    rng = np.random.default_rng(5)
    frame = rng.integers(0, 256, (256, 256), dtype=np.uint8)  # 64 kB a frame, 16 frames per 1 MiB chunk
    count = 320  # a 21 MB bag
    msgs = [("/cam/camera_info", camera_info(256, 256, K_MONO, "plumb_bob", [0.0] * 5), S)]
    msgs += [
        ("/cam/image_raw", image(S + i * 1_000_000, np.roll(frame, i), "mono8"), S + i * 1_000_000)
        for i in range(count)
    ]
    write_bag(tmp_path / "big", msgs)
    size = (tmp_path / "big" / "big.mcap").stat().st_size
    assert size > 20_000_000
    rec = open_recording(tmp_path / "big")
    frames = rec.image_frames()
    assert inspect.isgenerator(frames)
    tracemalloc.start()
    try:
        first = next(frames)
        first_peak = tracemalloc.get_traced_memory()[1]
        n = 1 + sum(1 for f in frames if f.decode() is not None)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert first.stamp_ns == S and n == count
    # a chunk (1 MiB, held compressed and split into messages) plus the reorder window (16 frames of
    # 64 kB), whatever the bag's size: ~3.4 MB here for 21 MB of bag
    assert first_peak < 5_000_000 and peak < 5_000_000, (first_peak, peak, size)


def test_bayer_is_demosaiced_and_rows_honour_padding():
    from handeye_cli.io.readers import ImageFrame

    bgr = np.array([40, 120, 200], np.uint8)  # B, G, R
    mosaic = np.empty((8, 10), np.uint8)
    mosaic[0::2, 0::2], mosaic[0::2, 1::2] = bgr[2], bgr[1]  # R G
    mosaic[1::2, 0::2], mosaic[1::2, 1::2] = bgr[1], bgr[0]  # G B
    padded = np.full((8, 12), 7, np.uint8)
    padded[:, :10] = mosaic
    frame = ImageFrame(
        stamp_ns=0,
        camera_id="cam0",
        topic="/t",
        data=padded.tobytes(),
        encoding="bayer_rggb8",
        width_px=10,
        height_px=8,
        step=12,
    )
    np.testing.assert_array_equal(frame.decode()[2:-2, 2:-2], np.broadcast_to(bgr, (4, 6, 3)))
    short = ImageFrame(
        stamp_ns=0,
        camera_id="cam0",
        topic="/t",
        data=padded.tobytes()[:50],
        encoding="mono8",
        width_px=10,
        height_px=8,
        step=12,
        source="x.mcap",
    )
    with pytest.raises(InputError, match=r"x\.mcap: topic '/t' at stamp 0\.000000000 s: payload is 50 bytes"):
        short.decode()
    depth = cv2.imencode(".png", np.arange(12, dtype=np.uint16).reshape(3, 4) * 1000)[1].tobytes()
    frame = ImageFrame(
        stamp_ns=0,
        camera_id="cam0",
        topic="/d",
        data=bytes(12) + depth,
        encoding="16UC1; compressedDepth png",
    )
    np.testing.assert_array_equal(frame.decode(), np.arange(12, dtype=np.uint16).reshape(3, 4) * 1000)


# --- controller presets, each pinned by a pose computed by hand --------------------------------

C45 = np.cos(np.pi / 4)
RZ90 = [[0, -1, 0], [1, 0, 0], [0, 0, 1]]
RX90 = [[1, 0, 0], [0, 0, -1], [0, 1, 0]]
RX180 = [[1, 0, 0], [0, -1, 0], [0, 0, -1]]
RZ90_RY90 = [[0, -1, 0], [0, 0, 1], [-1, 0, 0]]  # Rz(90) Ry(90)
RZ90_RX90 = [[0, 0, 1], [1, 0, 0], [0, 1, 0]]  # Rz(90) Rx(90) = Rx(90) Ry(90)
RY90_RX90 = [[0, 1, 0], [0, 0, -1], [-1, 0, 0]]  # Ry(90) Rx(90)


@pytest.mark.parametrize(
    ("preset", "rows", "translations_m", "rotations", "generic"),
    [
        # KUKA A B C: R = Rz(A) Ry(B) Rx(C), mm, deg
        (
            "kuka",
            [[100, -200, 300, 90, 90, 0], [0, 0, 0, 90, 0, 90]],
            [[0.1, -0.2, 0.3], [0, 0, 0]],
            [RZ90_RY90, RZ90_RX90],
            {},
        ),
        # Fanuc W P R: fixed axes X-Y-Z, R = Rz(R) Ry(P) Rx(W)
        (
            "fanuc",
            [[1, 2, 3, 0, 90, 90], [0, 0, 0, 90, 0, 0]],
            [[0.001, 0.002, 0.003], [0, 0, 0]],
            [RZ90_RY90, RX90],
            {},
        ),
        ("yaskawa", [[0, 0, 0, 0, 90, 90]], [[0, 0, 0]], [RZ90_RY90], {}),
        # ABB: mm, quaternion w first
        (
            "abb",
            [[1000, 0, 500, C45, 0, 0, C45], [0, 0, 0, 0, 1, 0, 0]],
            [[1, 0, 0.5], [0, 0, 0]],
            [RZ90, RX180],
            {},
        ),
        # Universal Robots: m, rotation vector in rad
        (
            "ur",
            [[0.1, 0.2, 0.3, 0, 0, np.pi / 2], [0, 0, 0, np.pi, 0, 0]],
            [[0.1, 0.2, 0.3], [0, 0, 0]],
            [RZ90, RX180],
            {},
        ),
        # SCARA x y z u: mm, yaw about z in deg
        ("scara", [[100, 50, -20, 90]], [[0.1, 0.05, -0.02]], [RZ90], {}),
        # ViSP vpPoseVector: m, theta-u in rad
        ("visp", [[0.1, 0, 0, np.pi / 2, 0, 0]], [[0.1, 0, 0]], [RX90], {}),
        # ROS: m, quaternion x y z w
        ("ros", [[1, 2, 3, 0, 0, C45, C45]], [[1, 2, 3]], [RZ90], {}),
        # generic: intrinsic XYZ in deg, cm -> Rx(90) Ry(90); extrinsic xyz in rad, m -> Ry(90) Rx(90)
        (
            "generic",
            [[10, 0, 0, 90, 90, 0]],
            [[0.1, 0, 0]],
            [RZ90_RX90],
            {"euler_seq": "XYZ", "length_unit": "cm"},
        ),
        (
            "generic",
            [[0, 0, 1, np.pi / 2, np.pi / 2, 0]],
            [[0, 0, 1]],
            [RY90_RX90],
            {"euler_seq": "xyz", "angle_unit": "rad", "length_unit": "m"},
        ),
    ],
)
def test_controller_presets(preset, rows, translations_m, rotations, generic):
    base_T_flange = poses_from_controller(np.array(rows, float), preset, **generic)
    assert base_T_flange.shape == (len(rows), 4, 4)
    np.testing.assert_allclose(base_T_flange[:, :3, 3], translations_m, atol=1e-12)
    np.testing.assert_allclose(base_T_flange[:, :3, :3], rotations, atol=1e-12)
    np.testing.assert_array_equal(base_T_flange[:, 3], [[0, 0, 0, 1]] * len(rows))


def test_controller_units_checked_where_angles_arrive():
    radians = [[500, 0, 400, a, 0.1 * a, -0.2] for a in (0.0, 0.5, 1.0, 1.5, -1.2)]
    with pytest.raises(
        InputError, match=r"kuka: all 5 poses have angles within \+-3\.2.*in degrees, these look like radians"
    ):
        poses_from_controller(np.array(radians), "kuka")
    with pytest.raises(InputError, match=r"scara: .*look like radians"):
        poses_from_controller(np.array([[0, 0, 0, u] for u in (0.0, 0.7, 1.4, 2.1)]), "scara")
    with pytest.raises(
        InputError, match=r"ur pose 1: rotation vector length 90 exceeds pi.*look like degrees"
    ):
        poses_from_controller(np.array([[0.1, 0, 0, 0, 0, 1.0], [0.1, 0, 0, 0, 0, 90.0]]), "ur")
    with pytest.raises(InputError, match=r"generic pose 0: angle beyond 2 pi.*degrees given as radians"):
        poses_from_controller(np.array([[0, 0, 0, 90, 0, 0]]), "generic", angle_unit="rad")
    # small real rotations over few rows, and large ones, are degrees as they should be
    poses_from_controller(np.array([[0, 0, 0, 1.0, 0.5, 0], [0, 0, 0, 2.0, 0, 0.3]]), "kuka")
    poses_from_controller(np.array([[0, 0, 0, a, 178.0, -179.5] for a in (0.0, 0.5, 1.0, 1.5)]), "kuka")
    with pytest.raises(InputError, match=r"abb pose 0: quaternion norm is 2, expected 1; order w, x, y, z\?"):
        poses_from_controller(np.array([[0, 0, 0, 2.0, 0, 0, 0]]), "abb")
    with pytest.raises(InputError, match=r"pose format 'staubli' is not one of kuka, fanuc"):
        poses_from_controller(np.zeros((1, 6)), "staubli")
    assert set(PRESETS) == {"kuka", "fanuc", "yaskawa", "abb", "ur", "scara", "visp", "ros"}


# --- folders that are not ours ---------------------------------------------------------------


def write_png(path: Path, pixels: np.ndarray) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_bytes(cv2.imencode(".png", pixels)[1].tobytes())


def test_folder_with_kuka_csv_and_opencv_intrinsics(tmp_path):
    rng = np.random.default_rng(2)
    names = ["img1.png", "img2.png", "img10.png"]  # natural order: 1, 2, 10
    shots = {name: rng.integers(0, 256, (12, 16), dtype=np.uint8) for name in names}
    for name, px in shots.items():
        write_png(tmp_path / "images" / name, px)
    (tmp_path / "poses.csv").write_text(
        "stamp_ns,x,y,z,a,b,c\n1000000000,100,0,500,90,90,0\n2000000000,200,0,500,0,0,0\n3000000000,300,0,500,90,0,90\n"
    )
    storage = cv2.FileStorage(str(tmp_path / "intrinsics.yaml"), cv2.FILE_STORAGE_WRITE)
    storage.write("image_width", 16)
    storage.write("image_height", 12)
    storage.write("camera_matrix", np.array(K_MONO))
    storage.write("distortion_coefficients", np.array([[0.1, -0.01, 0.0, 0.0, 0.002]]))
    storage.release()
    rec = open_recording(tmp_path)
    camera = rec.cameras["cam0"]
    assert camera.distortion_model == "plumb_bob"
    np.testing.assert_array_equal(camera.K, K_MONO)
    np.testing.assert_array_equal(camera.dist, [0.1, -0.01, 0.0, 0.0, 0.002])
    frames = list(rec.image_frames())
    assert [(f.stamp_ns, f.topic) for f in frames] == [
        (S, "images/img1.png"),
        (2 * S, "images/img2.png"),
        (3 * S, "images/img10.png"),
    ]
    np.testing.assert_array_equal(frames[2].decode(), shots["img10.png"])
    stamps, base_T_flange = rec.robot_poses()
    np.testing.assert_array_equal(stamps, [S, 2 * S, 3 * S])
    np.testing.assert_allclose(base_T_flange[0, :3, :3], RZ90_RY90, atol=1e-12)
    np.testing.assert_allclose(base_T_flange[2, :3, :3], RZ90_RX90, atol=1e-12)
    np.testing.assert_allclose(
        base_T_flange[:, :3, 3], [[0.1, 0, 0.5], [0.2, 0, 0.5], [0.3, 0, 0.5]], atol=1e-12
    )
    assert rec.tf_tree() == "base -> flange"


def test_folder_with_two_cameras_ros_camera_info_and_poses_yaml(tmp_path):
    rng = np.random.default_rng(4)
    for cam in ("cam0", "cam1"):
        for i in range(2):
            write_png(tmp_path / f"{cam}_{i}.png", rng.integers(0, 256, (12, 16), dtype=np.uint8))
        info = {
            "image_width": 16,
            "image_height": 12,
            "camera_name": cam,
            "camera_matrix": {"rows": 3, "cols": 3, "data": np.ravel(K_MONO).tolist()},
            "distortion_model": "equidistant" if cam == "cam1" else "plumb_bob",
            "distortion_coefficients": {
                "rows": 1,
                "cols": 4 if cam == "cam1" else 5,
                "data": [0.01, 0, 0, 0] + ([0.0] if cam == "cam0" else []),
            },
        }
        (tmp_path / f"{cam}_camera_info.yaml").write_text(yaml.safe_dump(info))
    poses = [
        {"base_T_flange": {"translation_m": [0.1 * i, 0, 0.5], "quat_xyzw": [0, 0, 0, 1]}} for i in range(2)
    ]
    (tmp_path / "poses.yaml").write_text(
        yaml.safe_dump({"base_frame": "world", "flange_frame": "tool0", "poses": poses})
    )
    rec = open_recording(tmp_path)
    assert {c: m.distortion_model for c, m in rec.cameras.items()} == {
        "cam0": "plumb_bob",
        "cam1": "equidistant",
    }
    # no stamps in the pose file: frame n is at n seconds, every camera's n-th image with the n-th pose
    assert [(f.stamp_ns, f.camera_id) for f in rec.image_frames()] == [
        (0, "cam0"),
        (0, "cam1"),
        (S, "cam0"),
        (S, "cam1"),
    ]
    stamps, base_T_flange = rec.robot_poses()
    np.testing.assert_array_equal(stamps, [0, S])
    np.testing.assert_allclose(base_T_flange[1, :3, 3], [0.1, 0, 0.5])
    (tmp_path / "poses.yaml").write_text(yaml.safe_dump({"poses": poses[:1]}))
    with pytest.raises(InputError, match=r"2 of cam0, 2 of cam1 images but 1 poses in poses\.yaml"):
        open_recording(tmp_path)


def test_folder_csv_format_must_be_known(tmp_path):
    write_png(tmp_path / "a.png", np.zeros((12, 16), np.uint8))
    (tmp_path / "cameras.yaml").write_text(
        yaml.safe_dump({"cameras": [{"camera_id": "cam0", "width_px": 16, "height_px": 12, "K": K_MONO}]})
    )
    (tmp_path / "poses.csv").write_text("0.1,0.2,0.3,0,0,1.5\n")
    with pytest.raises(
        InputError, match=r"poses\.csv: no header row to tell the pose format from; pass --pose-format"
    ):
        open_recording(tmp_path)
    rec = open_recording(tmp_path, pose_format="ur")
    np.testing.assert_allclose(rec.robot_poses()[1][0, :3, 3], [0.1, 0.2, 0.3])
    (tmp_path / "poses.csv").write_text("x,y,z,rx,ry,rz,a,b,c\n0,0,0,0,0,0,0,0,0\n")
    with pytest.raises(InputError, match=r"cannot tell the pose format from the header \(it fits kuka, ur\)"):
        open_recording(tmp_path)
