"""Recordings: Foxglove channels with schemas, decodable images, determinism, safe folder rewrites."""

from __future__ import annotations

import base64
import io
import json
from pathlib import Path

import cv2
import numpy as np
import pytest
from mcap.reader import make_reader

from handeye_cli.core import se3
from handeye_cli.errors import InputError
from handeye_cli.io import mcap_codec, recording, schema, yaml_codec

SCHEMAS = Path(__file__).parent / "fixtures" / "schemas"
STAMPS = [1_000_000_000, 1_500_000_000, 2_000_000_000]
K0 = [[80.0, 0.0, 32.0], [0.0, 80.0, 24.0], [0.0, 0.0, 1.0]]
K1 = [[40.0, 0.0, 16.0], [0.0, 40.0, 12.0], [0.0, 0.0, 1.0]]


def frame_images(rng: np.random.Generator) -> list[tuple[int, str, str, bytes]]:
    """A colour JPEG (64x48) and a 16-bit IR PNG (32x24) per stamp, seeded."""
    out = []
    for stamp in STAMPS:
        colour = rng.integers(0, 256, size=(48, 64, 3), dtype=np.uint8)
        ir = rng.integers(0, 65536, size=(24, 32), dtype=np.uint16)
        out.append(
            (stamp, "cam0", "jpeg", cv2.imencode(".jpg", colour, [cv2.IMWRITE_JPEG_QUALITY, 95])[1].tobytes())
        )
        out.append((stamp, "cam1", "png", cv2.imencode(".png", ir)[1].tobytes()))
    return out


@pytest.fixture
def session() -> dict:
    rng = np.random.default_rng(7)
    cameras = [
        {
            "camera_id": "cam0",
            "width_px": 64,
            "height_px": 48,
            "K": K0,
            "distortion_model": "plumb_bob",
            "dist": [0.1, -0.05, 0.001, 0.0, 0.0],
            "role": "colour",
        },
        {
            "camera_id": "cam1",
            "width_px": 32,
            "height_px": 24,
            "K": K1,
            "distortion_model": "equidistant",
            "dist": [0.01, 0.0, 0.0, 0.0],
            "bit_depth": 16,
        },
    ]
    robot_poses = [
        (stamp, se3.make_T(se3.Rz(0.3 * i) @ se3.Rx(0.1 * i), [0.4 + 0.01 * i, -0.2, 0.5]))
        for i, stamp in enumerate(STAMPS)
    ]
    return {"cameras": cameras, "images": frame_images(rng), "robot_poses": robot_poses}


def manifest(session: dict, folder: bool) -> dict:
    names = {"cam0": "jpg", "cam1": "png"}
    frames = [
        {
            "index": i,
            "stamp_ns": stamp,
            "images": {
                cid: f"images/{cid}_{i:04d}.{ext}" if folder else f"/{cid}/image/compressed"
                for cid, ext in names.items()
            },
        }
        for i, stamp in enumerate(STAMPS)
    ]
    doc = {"schema": "handeye/recording/1", "cameras": session["cameras"], "frames": frames}
    if folder:
        doc["robot_poses"] = "poses.yaml"
    doc["provenance"] = {
        "tool": "handeye 0.1.0",
        "command": "handeye simulate s.yaml -o rec",
        "parameters": {"seed": 7},
        "inputs": {},
    }
    return doc


def write_mcap(path: Path, session: dict) -> None:
    recording.write_recording_mcap(
        path,
        manifest=manifest(session, folder=False),
        manifest_schema=schema.load_schema("recording", 1, SCHEMAS),
        **session,
    )


def write_folder(path: Path, session: dict) -> None:
    recording.write_recording_folder(path, manifest=manifest(session, folder=True), **session)


def messages(path: Path) -> dict[str, list[tuple[int, dict]]]:
    out: dict[str, list[tuple[int, dict]]] = {}
    with path.open("rb") as stream:
        for _, channel, message in make_reader(stream).iter_messages():
            out.setdefault(channel.topic, []).append((message.log_time, json.loads(message.data)))
    return out


def test_mcap_lists_every_channel_with_its_schema(tmp_path, session):
    path = tmp_path / "session.mcap"
    write_mcap(path, session)
    with path.open("rb") as stream:
        summary = make_reader(stream).get_summary()
    channels = {c.topic: c for c in summary.channels.values()}
    expected = {
        "/handeye/recording": "handeye.recording.v1",
        "/cam0/calibration": "foxglove.CameraCalibration",
        "/cam1/calibration": "foxglove.CameraCalibration",
        "/cam0/image/compressed": "foxglove.CompressedImage",
        "/cam1/image/compressed": "foxglove.CompressedImage",
        "/robot/pose": "foxglove.PoseInFrame",
        "/tf": "foxglove.FrameTransform",
    }
    assert {topic: summary.schemas[c.schema_id].name for topic, c in channels.items()} == expected
    assert {summary.schemas[c.schema_id].encoding for c in channels.values()} == {"jsonschema"}
    assert {c.message_encoding for c in channels.values()} == {"json"}
    image_schema = json.loads(summary.schemas[channels["/cam0/image/compressed"].schema_id].data)
    assert image_schema["properties"]["data"]["contentEncoding"] == "base64"
    assert {index.compression for index in summary.chunk_indexes} == {"zstd"}


def test_mcap_images_decode_and_carry_their_stamp_and_frame(tmp_path, session):
    path = tmp_path / "session.mcap"
    write_mcap(path, session)
    topics = messages(path)
    originals = {(stamp, cid): data for stamp, cid, _, data in session["images"]}
    for cid, fmt, shape in (("cam0", "jpeg", (48, 64, 3)), ("cam1", "png", (24, 32))):
        received = topics[f"/{cid}/image/compressed"]
        assert [t for t, _ in received] == STAMPS
        for log_time, message in received:
            assert message["timestamp"]["sec"] * 10**9 + message["timestamp"]["nsec"] == log_time
            assert (message["frame_id"], message["format"]) == (f"{cid}_optical", fmt)
            data = base64.b64decode(message["data"])
            assert data == originals[log_time, cid]
            image = cv2.imdecode(np.frombuffer(data, np.uint8), cv2.IMREAD_UNCHANGED)
            assert image.shape == shape
    ir = cv2.imdecode(np.frombuffer(originals[STAMPS[0], "cam1"], np.uint8), cv2.IMREAD_UNCHANGED)
    assert ir.dtype == np.uint16


def test_mcap_calibration_pose_and_tf_messages(tmp_path, session):
    path = tmp_path / "session.mcap"
    write_mcap(path, session)
    topics = messages(path)
    [(t0, cam0)] = topics["/cam0/calibration"]
    assert t0 == STAMPS[0]
    assert cam0 == {
        "timestamp": {"sec": 1, "nsec": 0},
        "frame_id": "cam0_optical",
        "width": 64,
        "height": 48,
        "distortion_model": "plumb_bob",
        "D": [0.1, -0.05, 0.001, 0.0, 0.0],
        "K": [80.0, 0.0, 32.0, 0.0, 80.0, 24.0, 0.0, 0.0, 1.0],
        "R": [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0],
        "P": [80.0, 0.0, 32.0, 0.0, 0.0, 80.0, 24.0, 0.0, 0.0, 0.0, 1.0, 0.0],
    }
    assert topics["/cam1/calibration"][0][1]["distortion_model"] == "kannala_brandt"
    for (stamp, T), (_, pose), (_, tf) in zip(
        session["robot_poses"], topics["/robot/pose"], topics["/tf"], strict=True
    ):
        q = se3.quat_xyzw_from_matrix(T[:3, :3])
        assert pose["frame_id"] == "base"
        assert [pose["pose"]["position"][k] for k in "xyz"] == pytest.approx(T[:3, 3].tolist(), abs=1e-15)
        assert [pose["pose"]["orientation"][k] for k in "xyzw"] == pytest.approx(q.tolist(), abs=1e-15)
        assert (tf["parent_frame_id"], tf["child_frame_id"]) == ("base", "flange")
        assert tf["translation"] == pose["pose"]["position"]
        assert tf["rotation"] == pose["pose"]["orientation"]
        assert tf["timestamp"] == pose["timestamp"] == {"sec": stamp // 10**9, "nsec": stamp % 10**9}
    assert topics["/handeye/recording"] == [(STAMPS[0], manifest(session, folder=False))]


def test_mcap_bytes_are_deterministic(tmp_path, session):
    write_mcap(tmp_path / "a.mcap", session)
    write_mcap(tmp_path / "b.mcap", session)
    assert (tmp_path / "a.mcap").read_bytes() == (tmp_path / "b.mcap").read_bytes()


def test_open_recording_gives_back_what_was_written(tmp_path, session):
    # our MCAP is read by the readers every other recording goes through (no reader of its own)
    from handeye_cli.io.readers import open_recording

    path = tmp_path / "session.mcap"
    write_mcap(path, session)
    rec = open_recording(path)
    assert (rec.warnings, list(rec.cameras)) == ([], ["cam0", "cam1"])
    for camera in session["cameras"]:
        model = rec.cameras[camera["camera_id"]]
        assert (model.width_px, model.height_px) == (camera["width_px"], camera["height_px"])
        assert model.distortion_model == camera["distortion_model"]
        np.testing.assert_array_equal(model.K, camera["K"])
        np.testing.assert_array_equal(model.dist, camera["dist"])
    frames = [(f.stamp_ns, f.camera_id, f.encoding, bytes(f.data)) for f in rec.image_frames()]
    assert frames == sorted(session["images"])
    stamps, T = rec.robot_poses()
    assert list(stamps) == STAMPS
    np.testing.assert_allclose(T, [pose for _, pose in session["robot_poses"]], atol=1e-12)


def test_camera_without_distortion_is_plumb_bob_with_zero_coefficients(tmp_path, session):
    session["cameras"][0] |= {"distortion_model": "none", "dist": []}
    path = tmp_path / "session.mcap"
    write_mcap(path, session)
    [(_, cam0)] = messages(path)["/cam0/calibration"]
    assert (cam0["distortion_model"], cam0["D"]) == ("plumb_bob", [0.0] * 5)


def test_open_recording_reports_damage(tmp_path, session):
    from handeye_cli.io.readers import open_recording

    path = tmp_path / "session.mcap"
    write_mcap(path, session)
    path.write_bytes(path.read_bytes()[: path.stat().st_size // 2])
    for read in (open_recording, recording.read_manifest):
        with pytest.raises(InputError, match="session.mcap: MCAP file is truncated or corrupt"):
            read(path)


def test_an_artefact_mcap_is_not_a_recording(tmp_path):
    from handeye_cli.io.readers import open_recording

    path = tmp_path / "x.mcap"
    doc = {"schema": "handeye/example/2", "units": "SI"}
    path.write_bytes(mcap_codec.dump(doc, {}))
    assert recording.read_manifest(path) is None  # no /handeye/recording channel
    rec = open_recording(path)
    assert rec.cameras == {} and list(rec.image_frames()) == []


@pytest.mark.parametrize(
    ("change", "message"),
    [
        (
            lambda s: s["images"].append((3, "cam9", "png", b"\x89PNG\r\n\x1a\n")),
            r"images\[6\]: camera 'cam9'",
        ),
        (lambda s: s["images"].append((3, "cam0", "gif", b"GIF89a")), r"images\[6\]: format 'gif'"),
        (
            lambda s: s["images"].append((3, "cam0", "png", b"\xff\xd8\xff")),
            r"images\[6\]: data does not look like",
        ),
        (lambda s: s["images"].append((-1, "cam0", "jpeg", b"\xff\xd8\xff")), "must not be negative"),
        (
            lambda s: s["robot_poses"].append((9, np.diag([1.0, 1.0, 2.0, 1.0]))),
            r"robot_poses\[3\]: rotation",
        ),
        (lambda s: s["cameras"][1].update(distortion_model="kb4"), r"cameras\[1\]\.distortion_model: 'kb4'"),
        (lambda s: s["cameras"][1].update(camera_id="cam0"), "camera ids must be unique"),
    ],
)
def test_bad_input_writes_nothing(tmp_path, session, change, message):
    change(session)
    with pytest.raises(InputError, match=message):
        write_mcap(tmp_path / "session.mcap", session)
    with pytest.raises(InputError, match=message):
        write_folder(tmp_path / "rec", session)
    assert list(tmp_path.iterdir()) == []


def test_manifest_naming_an_image_that_is_not_written(tmp_path, session):
    doc = manifest(session, folder=True)
    doc["frames"][2]["images"]["cam1"] = "images/cam1_0007.png"
    with pytest.raises(InputError, match=r"manifest: frames\[2\]\.images\.cam1: 'images/cam1_0007.png'"):
        recording.write_recording_folder(tmp_path / "rec", manifest=doc, **session)
    assert list(tmp_path.iterdir()) == []


def test_folder_layout(tmp_path, session):
    root = tmp_path / "rec"
    write_folder(root, session)
    assert sorted(p.relative_to(root).as_posix() for p in root.rglob("*")) == [
        "cameras.yaml",
        "images",
        "images/cam0_0000.jpg",
        "images/cam0_0001.jpg",
        "images/cam0_0002.jpg",
        "images/cam1_0000.png",
        "images/cam1_0001.png",
        "images/cam1_0002.png",
        "poses.yaml",
        "recording.yaml",
    ]
    assert (root / "images" / "cam1_0001.png").read_bytes() == session["images"][3][3]
    doc = yaml_codec.load((root / "recording.yaml").read_bytes(), "recording.yaml")
    assert doc == manifest(session, folder=True)
    for frame in doc["frames"]:
        for name in frame["images"].values():
            assert (root / name).is_file()
    cameras = yaml_codec.load((root / "cameras.yaml").read_bytes(), "cameras.yaml")
    assert cameras == {"cameras": session["cameras"]}
    poses = yaml_codec.load((root / "poses.yaml").read_bytes(), "poses.yaml")
    assert (poses["base_frame"], poses["flange_frame"]) == ("base", "flange")
    assert [p["stamp_ns"] for p in poses["poses"]] == STAMPS
    for entry, (_, T) in zip(poses["poses"], session["robot_poses"], strict=True):
        q = entry["base_T_flange"]["quat_xyzw"]
        np.testing.assert_allclose(
            se3.make_T(se3.matrix_from_quat_xyzw(q), entry["base_T_flange"]["translation_m"]), T, atol=1e-12
        )


def test_folder_rewrite_replaces_a_previous_recording_whole(tmp_path, session):
    root = tmp_path / "rec"
    write_folder(root, session)
    first = {p.relative_to(root): p.read_bytes() for p in root.rglob("*") if p.is_file()}
    (root / "images" / "cam0_0099.jpg").write_bytes(b"stale")
    write_folder(root, session)
    again = {p.relative_to(root): p.read_bytes() for p in root.rglob("*") if p.is_file()}
    assert again == first
    assert sorted(p.name for p in tmp_path.iterdir()) == ["rec"]


def test_folder_into_an_empty_directory(tmp_path, session):
    (tmp_path / "rec").mkdir()
    write_folder(tmp_path / "rec", session)
    assert (tmp_path / "rec" / "recording.yaml").is_file()


def test_folder_refuses_a_directory_that_is_not_a_recording(tmp_path, session):
    root = tmp_path / "photos"
    root.mkdir()
    (root / "holiday.jpg").write_bytes(b"mine")
    with pytest.raises(InputError, match="photos: directory is not empty and holds no handeye recording"):
        write_folder(root, session)
    assert [p.name for p in root.iterdir()] == ["holiday.jpg"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["photos"]


def test_folder_refuses_a_recording_holding_other_files(tmp_path, session):
    root = tmp_path / "rec"
    write_folder(root, session)
    (root / "notes.txt").write_text("keep me")
    with pytest.raises(
        InputError, match=r"rec: holds files that are not part of a handeye recording \(notes.txt\)"
    ):
        write_folder(root, session)
    assert (root / "notes.txt").read_text() == "keep me"


def test_folder_failure_mid_write_keeps_the_old_recording(tmp_path, session, monkeypatch):
    root = tmp_path / "rec"
    write_folder(root, session)
    before = {p.relative_to(root): p.read_bytes() for p in root.rglob("*") if p.is_file()}
    real_dump = yaml_codec.dump
    calls = []

    def failing_dump(doc):
        calls.append(doc)
        if len(calls) == 3:
            raise OSError(28, "No space left on device")
        return real_dump(doc)

    monkeypatch.setattr(yaml_codec, "dump", failing_dump)
    with pytest.raises(InputError, match="rec: cannot write \\(No space left on device\\)"):
        write_folder(root, session)
    assert {p.relative_to(root): p.read_bytes() for p in root.rglob("*") if p.is_file()} == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["rec"]


def test_mcap_write_is_atomic(tmp_path, session, monkeypatch):
    path = tmp_path / "session.mcap"
    write_mcap(path, session)
    before = path.read_bytes()
    session["images"].append((5, "cam0", "png", b"\xff\xd8\xff"))
    with pytest.raises(InputError):
        write_mcap(path, session)
    assert path.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["session.mcap"]


def test_images_can_be_a_generator(tmp_path, session):
    images = list(session["images"])
    session["images"] = (image for image in images)
    write_mcap(tmp_path / "a.mcap", session)
    session["images"] = images
    write_mcap(tmp_path / "b.mcap", session)
    assert (tmp_path / "a.mcap").read_bytes() == (tmp_path / "b.mcap").read_bytes()
    with (tmp_path / "a.mcap").open("rb") as stream:
        assert make_reader(io.BufferedReader(stream)).get_header().library == "handeye"
