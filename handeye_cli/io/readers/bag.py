"""MCAP recordings: ROS 2 bags (CDR, one or more files) and Foxglove files (JSON or protobuf).

Channels are decoded by their own encoding, so one reader serves both kinds
and files that mix them:

* ``cdr`` with a ``ros2msg`` schema: mcap-ros2-support; with a ``ros2idl`` or
  empty schema, the ``rosbags`` type store when it is installed and knows the
  type (docs/recordings.md#ros-2-bags-and-mcap);
* ``json``: Foxglove's JSON layout (``bytes`` fields in base64), as our
  simulator writes it (``io/recording.py``);
* ``protobuf``: mcap-protobuf-support, when installed.

A channel that cannot be decoded (a service-event channel whose schema is the
raw ``.srv`` text, an unknown type in IDL) is named in ``Recording.warnings``
and left out; a relevant channel in protobuf without mcap-protobuf-support is
an error naming the package.

Frames stream per image topic through the MCAP index, one chunk at a time, and
the topics are merged by header stamp; a small window per topic puts back in
order the few frames a driver may publish out of order.
"""

from __future__ import annotations

import base64
import contextlib
import heapq
import io
import json
import os
import shutil
import struct
import tempfile
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path

from handeye_cli.errors import InputError
from handeye_cli.io.readers.base import Recording
from handeye_cli.io.readers.cameras import camera_from_message, field
from handeye_cli.io.readers.frames import ImageFrame, format_stamp
from handeye_cli.io.readers.tf import TfBuilder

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

#: Frames held per image topic to restore stamp order (a driver's reordering spans a few frames).
REORDER_WINDOW = 16

_MAGIC = b"\x89MCAP0\r\n"
# What decoders raise on bytes that do not fit their schema.
_DECODE_ERRORS = (ValueError, TypeError, KeyError, IndexError, AttributeError, struct.error)


@dataclass(frozen=True)
class _Topic:
    schema_name: str  # "" when the channel has no schema
    schema_encoding: str
    message_encoding: str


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


def _payload(value: object) -> bytes | object:
    # JSON carries Foxglove bytes fields in base64; CDR and protobuf decoders give bytes or arrays
    return base64.b64decode(value) if isinstance(value, str) else value


class McapRecording(Recording):
    """A recording in one or more MCAP files (a split bag's files in order).

    Parameters
    ----------
    source : str
        The path as given (a bag directory or an ``.mcap`` file), for messages.
    files : list of Path
        The MCAP files, in recording order; ``.zstd`` / ``.lz4`` files
        (rosbag2's file compression) are decompressed to a temporary folder.
    image_topics : list of str, optional
        Image topics, ``cam0`` first; found automatically when omitted.
    base_frame, flange_frame, pose_topic, static_tf
        See ``open_recording``.

    Raises
    ------
    InputError
        On a damaged file, unknown or ambiguous topics, or a camera without intrinsics.
    """

    def __init__(
        self,
        source: str,
        files: list[Path],
        *,
        image_topics: list[str] | None = None,
        base_frame: str | None = None,
        flange_frame: str | None = None,
        pose_topic: str | None = None,
        static_tf: dict | None = None,
    ) -> None:
        super().__init__(
            source,
            base_frame=base_frame,
            flange_frame=flange_frame,
            pose_topic=pose_topic,
            static_tf=static_tf,
        )
        self._damage = _damage_errors()
        self._scratch: tempfile.TemporaryDirectory | None = None
        self._files = [self._plain(path) for path in files]
        self._topics: dict[str, _Topic] = {}
        self._schemas: dict[str, object] = {}  # topic -> mcap Schema record
        for path in self._files:
            self._scan(path)
        self._decoders: dict[str, Callable[[bytes], object]] = {}
        self._typestore = None  # rosbags' ROS 2 Humble types, built on first need
        self._make_decoders()
        self._image_topics = self._choose_image_topics(image_topics)
        self._load_cameras()

    # --- files -------------------------------------------------------------------------------

    def _plain(self, path: Path) -> Path:
        """``path``, or its decompressed copy for rosbag2's per-file compression."""
        suffix = path.suffix.lower()
        if suffix not in (".zstd", ".zst", ".lz4"):
            return path
        if self._scratch is None:
            # cleaned up with the recording: TemporaryDirectory removes itself when collected
            self._scratch = tempfile.TemporaryDirectory(prefix="handeye-bag-")
        target = Path(self._scratch.name) / path.stem
        try:
            with path.open("rb") as raw, target.open("wb") as out:
                if suffix == ".lz4":
                    import lz4.frame

                    shutil.copyfileobj(lz4.frame.LZ4FrameFile(raw), out)
                else:
                    import zstandard

                    zstandard.ZstdDecompressor().copy_stream(raw, out)
        except OSError as err:
            raise InputError(f"{path}: cannot read ({err.strerror or err})") from err
        except self._damage as err:
            raise InputError(f"{path}: compressed bag file is truncated or corrupt ({err})") from err
        return target

    @contextlib.contextmanager
    def _reader(self, path: Path) -> Iterator[object]:
        from mcap.reader import make_reader

        try:
            handle = path.open("rb")
        except FileNotFoundError as err:
            raise InputError(f"{path}: no such file (listed in the bag's metadata.yaml?)") from err
        except OSError as err:
            raise InputError(f"{path}: cannot read ({err.strerror or err})") from err
        with handle:
            yield make_reader(handle)

    def _corrupt(self, path: Path, err: BaseException | None = None) -> InputError:
        detail = " ".join(str(err).split()) if err is not None else ""
        hint = f" ({detail})" if detail else ""
        return InputError(f"{path}: MCAP file is truncated or corrupt{hint}; `mcap recover` may rescue it")

    def _scan(self, path: Path) -> None:
        """Check both magics, then take channels and schemas from the summary (or a full pass)."""
        try:
            with path.open("rb") as handle:
                head = handle.read(len(_MAGIC))
                handle.seek(0, os.SEEK_END)
                size = handle.tell()
                handle.seek(max(size - len(_MAGIC), 0))
                tail = handle.read()
        except OSError as err:
            raise InputError(f"{path}: cannot read ({err.strerror or err})") from err
        if head != _MAGIC:
            raise InputError(f"{path}: not an MCAP file (it does not start with the MCAP magic)")
        if tail != _MAGIC or size < 2 * len(_MAGIC):
            raise self._corrupt(path)
        with self._reader(path) as reader:
            try:
                summary = reader.get_summary()
                if summary is not None:
                    channels, schemas = summary.channels, summary.schemas
                else:  # a valid file may omit its summary: read the records once
                    channels, schemas = self._scan_records(path)
            except self._damage as err:
                raise self._corrupt(path, err) from err
        for channel in channels.values():
            schema = schemas.get(channel.schema_id)
            info = _Topic(
                schema.name if schema else "", schema.encoding if schema else "", channel.message_encoding
            )
            self._topics.setdefault(channel.topic, info)
            if schema is not None:
                self._schemas.setdefault(channel.topic, schema)

    @staticmethod
    def _scan_records(path: Path) -> tuple[dict, dict]:
        from mcap.records import Channel, Schema
        from mcap.stream_reader import StreamReader

        channels, schemas = {}, {}
        with path.open("rb") as handle:
            for record in StreamReader(handle).records:
                if isinstance(record, Channel):
                    channels[record.id] = record
                elif isinstance(record, Schema):
                    schemas[record.id] = record
        return channels, schemas

    def _messages(self, topic: str) -> Iterator[tuple[int, bytes]]:
        """``(log_time, data)`` of every message on ``topic``, file after file, in log-time order."""
        for path in self._files:
            with self._reader(path) as reader:
                messages = reader.iter_messages(topics=[topic])
                while True:
                    # damage surfaces while reading; errors of whoever consumes us must pass untouched
                    try:
                        _, _, message = next(messages)
                    except StopIteration:
                        break
                    except self._damage as err:
                        raise self._corrupt(path, err) from err
                    yield message.log_time, message.data

    def _decoded(self, topic: str) -> Iterator[tuple[int, object]]:
        """``(log_time, message)`` on ``topic``, decoded; InputError naming the topic if a message is not."""
        decode = self._decoders[topic]
        for log_time, data in self._messages(topic):
            try:
                yield log_time, decode(data)
            except _DECODE_ERRORS as err:
                raise InputError(
                    f"{self.source}: topic '{topic}' at log time {format_stamp(log_time)}: message does not "
                    f"decode as {self._topics[topic].schema_name} ({err})"
                ) from err

    # --- decoding ----------------------------------------------------------------------------

    def _make_decoders(self) -> None:
        from mcap_ros2.decoder import DecoderFactory

        ros2 = DecoderFactory()
        protobuf = None
        for topic, info in sorted(self._topics.items()):
            where = f"{self.source}: channel '{topic}' ({info.schema_name or 'no schema'})"
            if info.message_encoding == "json":
                self._decoders[topic] = json.loads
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

    # --- topics and cameras ------------------------------------------------------------------

    def topics(self) -> dict[str, str]:
        return {topic: info.schema_name for topic, info in sorted(self._topics.items())}

    def _usable(self, schemas: frozenset[str] | dict) -> list[str]:
        return sorted(
            t for t, info in self._topics.items() if info.schema_name in schemas and t in self._decoders
        )

    def _calibration_for(self, image_topic: str) -> str | None:
        """The calibration topic nearest the image topic in the topic tree, if one is unique there."""
        calibrations = self._usable(CALIBRATION_SCHEMAS)
        parts = image_topic.strip("/").split("/")
        for depth in range(len(parts) - 1, -1, -1):
            prefix = "/" + "/".join(parts[:depth]) if depth else ""
            below = [c for c in calibrations if c.startswith(prefix + "/")]
            if below:
                return below[0] if len(below) == 1 else None
        return None

    def _choose_image_topics(self, given: list[str] | None) -> list[tuple[str, str | None]]:
        images = self._usable(IMAGE_SCHEMAS)
        if given is not None:
            for topic in given:
                if topic not in self._topics:
                    raise InputError(f"{self.source}: no topic '{topic}' (present: {self._present()})")
                if topic not in images:
                    kind = self._topics[topic].schema_name or "untyped"
                    reason = (
                        "cannot be decoded (see the warnings)" if kind in IMAGE_SCHEMAS else f"holds {kind}"
                    )
                    raise InputError(f"{self.source}: topic '{topic}' {reason}, not images")
            return [(topic, self._calibration_for(topic)) for topic in given]
        if not images:
            # a pose-only file still reads; detect reports that nothing can be detected in it
            self.warnings.append(f"{self.source}: no image topics (present: {self._present()})")
            return []
        by_camera: dict[str | None, list[str]] = {}
        for topic in images:
            by_camera.setdefault(self._calibration_for(topic), []).append(topic)
        for calibration, topics in sorted(by_camera.items(), key=lambda item: item[0] or ""):
            if calibration is not None and len(topics) > 1:
                raise InputError(
                    f"{self.source}: {len(topics)} image topics for one camera (calibration "
                    f"'{calibration}'), pass --image-topic (present: {', '.join(topics)})"
                )
        uncalibrated = by_camera.pop(None, [])
        if not by_camera:
            return [(topic, None) for topic in uncalibrated]  # _load_cameras names what is missing
        for topic in uncalibrated:
            self.warnings.append(
                f"{self.source}: image topic '{topic}' has no camera info beside it; skipped"
            )
        return sorted((topics[0], calibration) for calibration, topics in by_camera.items())

    def _load_cameras(self) -> None:
        calibrations = self._usable(CALIBRATION_SCHEMAS)
        for index, (topic, calibration) in enumerate(self._image_topics):
            camera_id = f"cam{index}"
            if calibration is None:
                raise InputError(
                    f"{self.source}: no camera info for image topic '{topic}' (no CameraInfo or "
                    f"CameraCalibration topic beside it; calibration topics present: "
                    f"{', '.join(calibrations) or 'none'})"
                )
            first = next(self._decoded(calibration), None)
            if first is None:
                raise InputError(
                    f"{self.source}: no messages on topic '{calibration}' (camera info of '{topic}')"
                )
            # image_rect* topics are rectified: their intrinsics are P, without distortion (docs/recordings.md)
            rectified = any(part.startswith("image_rect") for part in topic.split("/"))
            where = f"{self.source}: topic '{calibration}'"
            self.cameras[camera_id] = camera_from_message(
                camera_id, first[1], rectified=rectified, where=where
            )

    # --- frames ------------------------------------------------------------------------------

    def _frame(self, topic: str, camera_id: str, log_time: int, data: bytes) -> ImageFrame:
        info = self._topics[topic]
        try:
            message = self._decoders[topic](data)
            stamp = _message_stamp(message)
            payload = _payload(field(message, "data"))
            if IMAGE_SCHEMAS[info.schema_name] == "compressed":
                return ImageFrame(
                    stamp_ns=stamp,
                    camera_id=camera_id,
                    topic=topic,
                    data=payload,
                    encoding=str(field(message, "format")),
                    source=self.source,
                )
            try:
                bigendian = bool(field(message, "is_bigendian"))
            except KeyError:  # foxglove.RawImage has no byte-order field: little-endian
                bigendian = False
            return ImageFrame(
                stamp_ns=stamp,
                camera_id=camera_id,
                topic=topic,
                data=payload,
                encoding=str(field(message, "encoding")),
                width_px=int(field(message, "width")),
                height_px=int(field(message, "height")),
                step=int(field(message, "step")),
                is_bigendian=bigendian,
                source=self.source,
            )
        except _DECODE_ERRORS as err:
            # the frame still takes its place in the stream, at its log time, and fails when decoded
            return ImageFrame(
                stamp_ns=log_time,
                camera_id=camera_id,
                topic=topic,
                data=b"",
                encoding="",
                source=self.source,
                fault=f"message does not decode as {info.schema_name} ({err!r})",
            )

    def _topic_frames(self, topic: str, camera_id: str) -> Iterator[ImageFrame]:
        """One topic's frames by header stamp, through a window of ``REORDER_WINDOW`` frames."""
        window: list[tuple[int, int, ImageFrame]] = []
        last, warned = -1, False

        def emit() -> ImageFrame:
            nonlocal last, warned
            stamp, _, frame = heapq.heappop(window)
            if stamp < last and not warned:
                warned = True
                self.warnings.append(
                    f"{self.source}: topic '{topic}': header stamps go back by more than "
                    f"{REORDER_WINDOW} frames at {format_stamp(stamp)}; from there frames are not in stamp "
                    "order"
                )
            last = max(last, stamp)
            return frame

        for n, (log_time, data) in enumerate(self._messages(topic)):
            frame = self._frame(topic, camera_id, log_time, data)
            heapq.heappush(window, (frame.stamp_ns, n, frame))
            if len(window) > REORDER_WINDOW:
                yield emit()
        while window:
            yield emit()

    def image_frames(self) -> Iterator[ImageFrame]:
        order = {f"cam{i}": i for i in range(len(self._image_topics))}
        streams = [self._topic_frames(topic, f"cam{i}") for i, (topic, _) in enumerate(self._image_topics)]
        return heapq.merge(*streams, key=lambda frame: (frame.stamp_ns, order[frame.camera_id]))

    # --- poses and tf ------------------------------------------------------------------------

    def _pose_topics(self) -> list[str]:
        return self._usable(POSE_SCHEMAS)

    def _pose_messages(self, topic: str) -> Iterator[tuple[int, str, list, list]]:
        for log_time, message in self._decoded(topic):
            try:
                pose = field(message, "pose")
                yield (
                    _message_stamp(message),
                    _frame_id(message),
                    _xyz(field(pose, "position")),
                    _xyzw(field(pose, "orientation")),
                )
            except _DECODE_ERRORS as err:
                raise InputError(
                    f"{self.source}: topic '{topic}' at log time {format_stamp(log_time)}: not a pose "
                    f"({err!r})"
                ) from err

    def _collect_tf(self, builder: TfBuilder) -> None:
        for topic in self._usable(TF_SCHEMAS):
            static = topic.rstrip("/").endswith("tf_static")
            schema = self._topics[topic].schema_name
            for log_time, message in self._decoded(topic):
                try:
                    transforms = (
                        [message] if schema == "foxglove.FrameTransform" else field(message, "transforms")
                    )
                    for tr in transforms:
                        if schema == "tf2_msgs/msg/TFMessage":
                            transform = field(tr, "transform")
                            stamp, parent = _message_stamp(tr), _frame_id(tr)
                            t, q = field(transform, "translation"), field(transform, "rotation")
                        else:
                            stamp, parent = (
                                _stamp_ns(field(tr, "timestamp")),
                                str(field(tr, "parent_frame_id")),
                            )
                            t, q = field(tr, "translation"), field(tr, "rotation")
                        child = str(field(tr, "child_frame_id"))
                        builder.add(stamp, parent, child, _xyz(t), _xyzw(q), static=static)
                except _DECODE_ERRORS as err:
                    raise InputError(
                        f"{self.source}: topic '{topic}' at log time {format_stamp(log_time)}: not a "
                        f"transform ({err!r})"
                    ) from err
