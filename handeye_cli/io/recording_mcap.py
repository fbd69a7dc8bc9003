"""The MCAP side of our recordings (layout: ``handeye_cli.io.recording``): topics, schemas, encoding.

Reading goes through ``handeye_cli.io.readers.open_recording``, like any other MCAP.
"""

from __future__ import annotations

import base64
import io
from typing import TYPE_CHECKING

from mcap.writer import CompressionType

from handeye_cli.io import mcap_codec
from handeye_cli.io import schema as schema_mod

if TYPE_CHECKING:
    from handeye_cli.io.recording import _Recording

#: Chunk size of recording files, bytes: a few images per chunk keeps seeking in Foxglove quick.
CHUNK_SIZE = 1024 * 1024
#: Compression of recording files (why zstd: the docstring of handeye_cli.io.recording).
COMPRESSION = CompressionType.ZSTD

MANIFEST_TOPIC = "/handeye/recording"
ROBOT_POSE_TOPIC = "/robot/pose"

#: Our distortion model -> Foxglove's name for it (a zero-coefficient plumb_bob is no distortion).
FOXGLOVE_DISTORTION = {
    "none": "plumb_bob",
    "plumb_bob": "plumb_bob",
    "rational_polynomial": "rational_polynomial",
    "equidistant": "kannala_brandt",
}
_NUMBERS = {"type": "array", "items": {"type": "number"}}

#: JSON Schema of ``foxglove.CompressedImage`` (fields of Foxglove's published schema).
COMPRESSED_IMAGE_SCHEMA = {
    "title": "foxglove.CompressedImage",
    "description": "A compressed image",
    "type": "object",
    "properties": {
        "timestamp": mcap_codec.FOXGLOVE_TIME_SCHEMA,
        "frame_id": {"type": "string"},
        # contentEncoding tells Foxglove to decode the JSON string into the image bytes
        "data": {"type": "string", "contentEncoding": "base64"},
        "format": {"type": "string"},
    },
    "required": ["timestamp", "frame_id", "data", "format"],
}

#: JSON Schema of ``foxglove.CameraCalibration``.
CAMERA_CALIBRATION_SCHEMA = {
    "title": "foxglove.CameraCalibration",
    "description": "Camera calibration parameters",
    "type": "object",
    "properties": {
        "timestamp": mcap_codec.FOXGLOVE_TIME_SCHEMA,
        "frame_id": {"type": "string"},
        "width": {"type": "integer", "minimum": 0},
        "height": {"type": "integer", "minimum": 0},
        "distortion_model": {"type": "string"},
        "D": _NUMBERS,
        "K": {**_NUMBERS, "minItems": 9, "maxItems": 9},
        "R": {**_NUMBERS, "minItems": 9, "maxItems": 9},
        "P": {**_NUMBERS, "minItems": 12, "maxItems": 12},
    },
}

#: JSON Schema of ``foxglove.PoseInFrame``.
POSE_IN_FRAME_SCHEMA = {
    "title": "foxglove.PoseInFrame",
    "description": "A timestamped pose for an object or reference frame in 3D space",
    "type": "object",
    "properties": {
        "timestamp": mcap_codec.FOXGLOVE_TIME_SCHEMA,
        "frame_id": {"type": "string"},
        "pose": {
            "title": "foxglove.Pose",
            "type": "object",
            "properties": {
                "position": mcap_codec.vector_schema("foxglove.Vector3", "xyz"),
                "orientation": mcap_codec.vector_schema("foxglove.Quaternion", "xyzw"),
            },
            "required": ["position", "orientation"],
        },
    },
    "required": ["timestamp", "frame_id", "pose"],
}


def image_topic(camera_id: str) -> str:
    """Topic of a camera's compressed images."""
    return f"/{camera_id}/image/compressed"


def calibration_topic(camera_id: str) -> str:
    """Topic of a camera's intrinsics."""
    return f"/{camera_id}/calibration"


def optical_frame(camera_id: str) -> str:
    """Frame id of a camera's images (x right, y down, z forward)."""
    return f"{camera_id}_optical"


def _calibration_message(camera_id: str, calibration: dict, stamp_ns: int) -> dict:
    frame_id = optical_frame(camera_id)
    return {"timestamp": mcap_codec.foxglove_time(stamp_ns), "frame_id": frame_id, **calibration}


def _pose_message(stamp_ns: int, frame_id: str, pose: dict) -> dict:
    t = pose["translation_m"]
    q = pose["quat_xyzw"]
    return {
        "timestamp": mcap_codec.foxglove_time(stamp_ns),
        "frame_id": frame_id,
        "pose": {
            "position": {"x": t[0], "y": t[1], "z": t[2]},
            "orientation": {"x": q[0], "y": q[1], "z": q[2], "w": q[3]},
        },
    }


def _image_message(stamp_ns: int, camera_id: str, fmt: str, data: bytes) -> dict:
    return {
        "timestamp": mcap_codec.foxglove_time(stamp_ns),
        "frame_id": optical_frame(camera_id),
        "data": base64.b64encode(data).decode("ascii"),
        "format": fmt,
    }


def encode_mcap(rec: _Recording, manifest_schema: dict | None) -> bytes:
    """The MCAP bytes of a checked recording (``recording._prepare``): deterministic, log-time order."""
    buffer = io.BytesIO()
    writer = mcap_codec.new_writer(buffer, compression=COMPRESSION, chunk_size=CHUNK_SIZE)
    schema_ids: dict[str, int] = {}

    def channel(topic: str, name: str, schema: dict) -> int:
        if name not in schema_ids:
            schema_ids[name] = writer.register_schema(
                name=name, encoding="jsonschema", data=mcap_codec.encode_json(schema)
            )
        return writer.register_channel(
            topic=topic, message_encoding="json", schema_id=schema_ids[name], metadata={}
        )

    _, version = schema_mod.parse_schema_id(rec.manifest["schema"], "manifest")
    if manifest_schema is None:
        manifest_schema = schema_mod.load_schema("recording", version)
    manifest_channel = channel(MANIFEST_TOPIC, f"handeye.recording.v{version}", manifest_schema)
    calibration_channels = [
        channel(calibration_topic(c["camera_id"]), "foxglove.CameraCalibration", CAMERA_CALIBRATION_SCHEMA)
        for c in rec.cameras
    ]
    image_channels = {
        c["camera_id"]: channel(
            image_topic(c["camera_id"]), "foxglove.CompressedImage", COMPRESSED_IMAGE_SCHEMA
        )
        for c in rec.cameras
    }
    pose_channel = channel(ROBOT_POSE_TOPIC, "foxglove.PoseInFrame", POSE_IN_FRAME_SCHEMA)
    tf_channel = channel(mcap_codec.TF_TOPIC, "foxglove.FrameTransform", mcap_codec.FRAME_TRANSFORM_SCHEMA)

    stamps = [s for s, *_ in rec.images] + [s for s, _ in rec.poses]
    start_ns = min(stamps, default=0)
    # (log time, rank, index): equal stamps go manifest, calibrations, tf, robot pose, images,
    # each in input order, so the file is in log-time order and its bytes depend on the inputs only.
    events = [(start_ns, 0, 0)]
    events += [(start_ns, 1, i) for i in range(len(rec.cameras))]
    events += [(stamp, rank, i) for i, (stamp, _) in enumerate(rec.poses) for rank in (2, 3)]
    events += [(stamp, 4, i) for i, (stamp, *_) in enumerate(rec.images)]
    sequences: dict[int, int] = {}
    for stamp, rank, i in sorted(events):
        if rank == 0:
            channel_id, message = manifest_channel, rec.manifest
        elif rank == 1:
            camera_id = rec.cameras[i]["camera_id"]
            channel_id = calibration_channels[i]
            message = _calibration_message(camera_id, rec.calibrations[i], stamp)
        elif rank == 2:
            channel_id = tf_channel
            message = mcap_codec.frame_transform(stamp, rec.base_frame, rec.flange_frame, rec.poses[i][1])
        elif rank == 3:
            channel_id, message = pose_channel, _pose_message(stamp, rec.base_frame, rec.poses[i][1])
        else:
            _, camera_id, fmt, data = rec.images[i]
            channel_id, message = image_channels[camera_id], _image_message(stamp, camera_id, fmt, data)
        sequence = sequences.get(channel_id, 0)
        sequences[channel_id] = sequence + 1
        data = mcap_codec.encode_json(message)
        writer.add_message(channel_id, log_time=stamp, data=data, publish_time=stamp, sequence=sequence)
    writer.finish()
    return buffer.getvalue()
