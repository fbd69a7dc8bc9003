"""Field access for the messages of MCAP recordings (``bag.py``): stamps, frame ids, poses, transforms.

Per-topic decoders (``_Decoders``, a mixin of ``McapRecording``) and one message at a time
through ``cameras.field`` (JSON dicts, ROS 2 and protobuf objects alike), with a direct path for
Foxglove JSON poses, the bulk of a simulated recording's messages.
"""

from __future__ import annotations

import base64
import contextlib
import io
import json
import struct
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from handeye_cli.errors import InputError
from handeye_cli.io.readers.cameras import field

if TYPE_CHECKING:
    from rosbags.typesys.store import Typestore

#: Schema name -> kind of image: raw pixel rows, or a compressed file.
IMAGE_SCHEMAS = {
    "sensor_msgs/msg/Image": "raw",
    "foxglove.RawImage": "raw",
    "sensor_msgs/msg/CompressedImage": "compressed",
    "foxglove.CompressedImage": "compressed",
}
CALIBRATION_SCHEMAS = frozenset({"sensor_msgs/msg/CameraInfo", "foxglove.CameraCalibration"})
POSE_SCHEMAS = frozenset({"geometry_msgs/msg/PoseStamped", "foxglove.PoseInFrame"})
TF_SCHEMAS = frozenset({"tf2_msgs/msg/TFMessage", "foxglove.FrameTransform", "foxglove.FrameTransforms"})
_RELEVANT = frozenset(IMAGE_SCHEMAS) | CALIBRATION_SCHEMAS | POSE_SCHEMAS | TF_SCHEMAS

# What decoders raise on bytes that do not fit their schema.
_DECODE_ERRORS = (ValueError, TypeError, KeyError, IndexError, AttributeError, struct.error)


def _damage_errors() -> tuple[type[BaseException], ...]:
    import zstandard
    from mcap.exceptions import McapError

    # short reads surface as struct.error or EndOfFile (an McapError), bad CRCs and UTF-8 as
    # ValueError, broken zstd frames as ZstdError and broken lz4 frames as RuntimeError
    return (McapError, struct.error, ValueError, zstandard.ZstdError, RuntimeError, EOFError)


def _stamp_ns(stamp: object) -> int:
    """Integer ns of a ROS ``Time`` (sec, nanosec), Foxglove JSON time (sec, nsec) or protobuf Timestamp."""
    return int(field(stamp, "sec", "seconds")) * 1_000_000_000 + int(field(stamp, "nanosec", "nsec", "nanos"))


def _message_stamp(message: object) -> int:
    try:
        return _stamp_ns(field(field(message, "header"), "stamp"))
    except KeyError:
        return _stamp_ns(field(message, "timestamp"))


def _frame_id(message: object) -> str:
    try:
        return str(field(field(message, "header"), "frame_id"))
    except KeyError:
        return str(field(message, "frame_id"))


def _xyz(v: object) -> list[float]:
    return [float(field(v, "x")), float(field(v, "y")), float(field(v, "z"))]


def _xyzw(q: object) -> list[float]:
    return [*_xyz(q), float(field(q, "w"))]


def _payload(value: object) -> Any:
    # JSON carries Foxglove bytes fields in base64; CDR and protobuf decoders give bytes or arrays
    return base64.b64decode(value) if isinstance(value, str) else value


_JSON = json.JSONDecoder()


def _json_loads(data: bytes) -> object:
    """``json.loads`` without its encoding sniffing where the sniffing would say UTF-8 (an object or array)."""
    if data[:1] in (b"{", b"[") and len(data) > 1 and data[1] != 0:
        return _JSON.decode(data.decode("utf-8", "surrogatepass"))
    return json.loads(data)


def _json_pose_row(message: dict) -> tuple[int, str, list, list] | None:
    """A Foxglove JSON ``PoseInFrame`` as ``_pose_messages`` reads it, or None for the general path.

    Exactly what ``field`` would pick (``timestamp.sec`` / ``nsec``, ``frame_id``, ``pose``), without
    its per-name search, whenever the message has those keys and none that ``field`` would prefer.
    """
    try:
        stamp, pose = message["timestamp"], message["pose"]
        if type(stamp) is not dict or "nanosec" in stamp:
            return None
        t, q = pose["position"], pose["orientation"]
        return (
            int(stamp["sec"]) * 1_000_000_000 + int(stamp["nsec"]),
            str(message["frame_id"]),
            [float(t["x"]), float(t["y"]), float(t["z"])],
            [float(q["x"]), float(q["y"]), float(q["z"]), float(q["w"])],
        )
    except (KeyError, TypeError, ValueError):
        return None  # the general path says what is wrong


def transforms_of(message: object, schema: str) -> Iterator[tuple[int, str, str, list, list]]:
    """``(stamp_ns, parent, child, translation_m, quat_xyzw)`` of each transform in a tf message."""
    transforms = [message] if schema == "foxglove.FrameTransform" else field(message, "transforms")
    for tr in transforms:
        if schema == "tf2_msgs/msg/TFMessage":
            transform = field(tr, "transform")
            stamp, parent = _message_stamp(tr), _frame_id(tr)
            t, q = field(transform, "translation"), field(transform, "rotation")
        else:
            stamp, parent = _stamp_ns(field(tr, "timestamp")), str(field(tr, "parent_frame_id"))
            t, q = field(tr, "translation"), field(tr, "rotation")
        yield stamp, parent, str(field(tr, "child_frame_id")), _xyz(t), _xyzw(q)


@dataclass(frozen=True)
class _Topic:
    schema_name: str  # "" when the channel has no schema
    schema_encoding: str
    message_encoding: str


class _Decoders:
    """Per-topic decoders of an MCAP recording (a mixin of ``bag.McapRecording``)."""

    _topics: dict[str, _Topic]
    _schemas: dict[str, object]
    _decoders: dict[str, Callable[[bytes], object]]
    _typestore: Typestore | None
    source: str
    warnings: list[str]

    # --- decoding ----------------------------------------------------------------------------

    def _make_decoders(self) -> None:
        from mcap_ros2.decoder import DecoderFactory

        ros2 = DecoderFactory()
        protobuf = None
        for topic, info in sorted(self._topics.items()):
            where = f"{self.source}: channel '{topic}' ({info.schema_name or 'no schema'})"
            if info.message_encoding == "json":
                self._decoders[topic] = _json_loads
            elif info.message_encoding == "cdr":
                decoder = self._cdr_decoder(ros2, topic, info, where)
                if decoder is not None:
                    self._decoders[topic] = decoder
            elif info.message_encoding == "protobuf" and info.schema_name in _RELEVANT:
                if protobuf is None:
                    try:
                        from mcap_protobuf.decoder import DecoderFactory as ProtobufFactory
                    except ImportError as err:
                        raise InputError(
                            f"{where}: protobuf-encoded Foxglove data needs the package "
                            "mcap-protobuf-support (pip install mcap-protobuf-support)"
                        ) from err
                    protobuf = ProtobufFactory()
                decoder = protobuf.decoder_for("protobuf", self._schemas.get(topic))
                if decoder is None:
                    self.warnings.append(f"{where}: no protobuf schema to decode it with; skipped")
                else:
                    self._decoders[topic] = decoder
            elif info.schema_name in _RELEVANT:
                self.warnings.append(
                    f"{where}: message encoding {info.message_encoding!r} is not read; skipped"
                )

    def _cdr_decoder(self, ros2: object, topic: str, info: _Topic, where: str) -> Callable | None:
        schema = self._schemas.get(topic)
        if schema is not None and info.schema_encoding == "ros2msg":
            try:
                # the vendored rosidl parser prints its complaints before raising: keep them off stdout
                with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(io.StringIO()):
                    return ros2.decoder_for("cdr", schema)  # type: ignore[attr-defined]
            except Exception as err:  # the vendored rosidl parser raises plain Exception subclasses
                detail = " ".join(str(err).split()) or type(err).__name__
                self.warnings.append(f"{where}: schema does not parse ({detail}); skipped")
                return None
        if info.schema_name not in _RELEVANT:
            return None  # never read, so an IDL or missing schema does not matter
        # ros2idl or no schema: the rosbags type store reads the same CDR for the types it knows
        try:
            from rosbags.typesys import Stores, get_typestore
        except ImportError:
            self.warnings.append(
                f"{where}: schema encoding {info.schema_encoding or 'none'!r} needs the rosbags package; "
                "skipped"
            )
            return None
        if self._typestore is None:
            self._typestore = get_typestore(Stores.ROS2_HUMBLE)
        store = self._typestore
        if info.schema_name not in store.types:
            self.warnings.append(
                f"{where}: schema encoding {info.schema_encoding or 'none'!r} and a type rosbags does not "
                "know; skipped"
            )
            return None
        name = info.schema_name
        return lambda data: store.deserialize_cdr(data, name)
