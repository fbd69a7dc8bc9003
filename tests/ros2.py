"""ROS 2 bags for tests, written by rosbags with the real ROS 2 Humble message definitions (not by us)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.rosbag2.enums import CompressionFormat, CompressionMode
from rosbags.typesys import Stores, get_typestore

from handeye_cli.core import se3

TS = get_typestore(Stores.ROS2_HUMBLE)
T = TS.types
S = 1_000_000_000


def header(stamp_ns: int, frame_id: str = "cam"):
    stamp = T["builtin_interfaces/msg/Time"](sec=stamp_ns // S, nanosec=stamp_ns % S)
    return T["std_msgs/msg/Header"](stamp=stamp, frame_id=frame_id)


def image(stamp_ns: int, pixels: np.ndarray, encoding: str, *, pad: int = 0, bigendian: bool = False):
    rows = pixels.astype(pixels.dtype.newbyteorder(">" if bigendian else "<")).reshape(pixels.shape[0], -1)
    raw = rows.view(np.uint8)
    padded = np.zeros((raw.shape[0], raw.shape[1] + pad), np.uint8)
    padded[:, : raw.shape[1]] = raw
    padded[:, raw.shape[1] :] = 0xAB  # padding that must not leak into the pixels
    return T["sensor_msgs/msg/Image"](
        header=header(stamp_ns),
        height=pixels.shape[0],
        width=pixels.shape[1],
        encoding=encoding,
        is_bigendian=int(bigendian),
        step=padded.shape[1],
        data=padded.ravel(),
    )


def compressed(stamp_ns: int, data: bytes, fmt: str = "jpeg"):
    return T["sensor_msgs/msg/CompressedImage"](
        header=header(stamp_ns), format=fmt, data=np.frombuffer(data, np.uint8)
    )


def camera_info(width: int, height: int, K: list, model: str, d: list):
    roi = T["sensor_msgs/msg/RegionOfInterest"](x_offset=0, y_offset=0, height=0, width=0, do_rectify=False)
    P = np.zeros(12)
    P[[0, 1, 2, 4, 5, 6, 8, 9, 10]] = np.ravel(K)
    return T["sensor_msgs/msg/CameraInfo"](
        header=header(S),
        height=height,
        width=width,
        distortion_model=model,
        d=np.array(d, float),
        k=np.ravel(K).astype(float),
        r=np.eye(3).ravel(),
        p=P,
        binning_x=0,
        binning_y=0,
        roi=roi,
    )


def transform(stamp_ns: int, parent: str, child: str, T_: np.ndarray):
    q = se3.quat_xyzw_from_matrix(T_[:3, :3])
    return T["geometry_msgs/msg/TransformStamped"](
        header=header(stamp_ns, parent),
        child_frame_id=child,
        transform=T["geometry_msgs/msg/Transform"](
            translation=T["geometry_msgs/msg/Vector3"](x=T_[0, 3], y=T_[1, 3], z=T_[2, 3]),
            rotation=T["geometry_msgs/msg/Quaternion"](x=q[0], y=q[1], z=q[2], w=q[3]),
        ),
    )


def tf_message(transforms: list):
    return T["tf2_msgs/msg/TFMessage"](transforms=transforms)


def pose_stamped(stamp_ns: int, frame_id: str, T_: np.ndarray):
    q = se3.quat_xyzw_from_matrix(T_[:3, :3])
    return T["geometry_msgs/msg/PoseStamped"](
        header=header(stamp_ns, frame_id),
        pose=T["geometry_msgs/msg/Pose"](
            position=T["geometry_msgs/msg/Point"](x=T_[0, 3], y=T_[1, 3], z=T_[2, 3]),
            orientation=T["geometry_msgs/msg/Quaternion"](x=q[0], y=q[1], z=q[2], w=q[3]),
        ),
    )


def write_bag(
    path: Path, messages: list[tuple[str, object, int]], compression: CompressionMode | None = None
):
    """A rosbag2 MCAP bag of ``(topic, message, log_time_ns)``, written by rosbags."""
    writer = Writer(path, version=9, storage_plugin=StoragePlugin.MCAP)
    if compression is not None:
        writer.set_compression(compression, CompressionFormat.ZSTD)
    with writer:
        connections = {}
        for topic, message, log_time in messages:
            if topic not in connections:
                connections[topic] = writer.add_connection(topic, message.__msgtype__, typestore=TS)
            writer.write(connections[topic], log_time, TS.serialize_cdr(message, message.__msgtype__))
