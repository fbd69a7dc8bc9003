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

import contextlib
import heapq
import os
import shutil
import tempfile
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import TYPE_CHECKING

from handeye_cli.errors import InputError
from handeye_cli.io.readers.bag_fields import (  # noqa: F401  (the schema sets are bag.py's names)
    _DECODE_ERRORS,
    _RELEVANT,
    CALIBRATION_SCHEMAS,
    IMAGE_SCHEMAS,
    POSE_SCHEMAS,
    TF_SCHEMAS,
    _damage_errors,
    _Decoders,
    _frame_id,
    _json_loads,
    _json_pose_row,
    _message_stamp,
    _payload,
    _Topic,
    _xyz,
    _xyzw,
    transforms_of,
)
from handeye_cli.io.readers.base import Recording
from handeye_cli.io.readers.cameras import camera_from_message, field
from handeye_cli.io.readers.frames import ImageFrame, format_stamp
from handeye_cli.io.readers.tf import TfBuilder

if TYPE_CHECKING:
    from mcap.reader import McapReader
    from mcap.summary import Summary
    from rosbags.typesys.store import Typestore

#: Frames held per image topic to restore stamp order (a driver's reordering spans a few frames).
REORDER_WINDOW = 16

_MAGIC = b"\x89MCAP0\r\n"


class McapRecording(_Decoders, Recording):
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
        static_tf: dict | list | None = None,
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
        self._summaries: dict[Path, Summary] = {}  # file -> its mcap Summary, when it has a chunk index
        for path in self._files:
            self._scan(path)
        self._decoders: dict[str, Callable[[bytes], object]] = {}
        self._typestore: Typestore | None = None  # rosbags' ROS 2 Humble types, built on first need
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
    def _reader(self, path: Path) -> Iterator[McapReader]:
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
                    if summary.chunk_indexes:
                        self._summaries[path] = summary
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

    def _messages(self, topic: str | frozenset[str]) -> Iterator[tuple[int, bytes]]:
        """``(log_time, data)`` of every message on ``topic`` (or topics), file after file, in log-time order.

        Indexed files go through their chunk index (``mcap_index.py``: 30x faster than mcap's
        ``iter_messages`` on 36,000 pose and tf messages); others through mcap's reader.
        """
        topics = frozenset([topic]) if isinstance(topic, str) else topic
        for path in self._files:
            summary = self._summaries.get(path)
            if summary is not None:
                yield from self._indexed(path, summary, topics)
                continue
            with self._reader(path) as reader:
                messages = reader.iter_messages(topics=sorted(topics))
                while True:
                    # damage surfaces while reading; errors of whoever consumes us must pass untouched
                    try:
                        _, _, message = next(messages)
                    except StopIteration:
                        break
                    except self._damage as err:
                        raise self._corrupt(path, err) from err
                    yield message.log_time, message.data

    def _indexed(self, path: Path, summary: Summary, topics: frozenset[str]) -> Iterator[tuple[int, bytes]]:
        from handeye_cli.io.readers.mcap_index import DamagedChunk, indexed_messages

        damage: tuple[type[BaseException], ...] = (DamagedChunk, *self._damage)
        ids = frozenset(cid for cid, ch in summary.channels.items() if ch.topic in topics)
        if not ids:
            return
        try:
            handle = path.open("rb")
        except OSError as err:
            raise InputError(f"{path}: cannot read ({err.strerror or err})") from err
        with handle:
            messages = indexed_messages(handle, summary.chunk_indexes, ids)
            while True:
                try:
                    log_time, data = next(messages)
                except StopIteration:
                    break
                except damage as err:
                    raise self._corrupt(path, err) from err
                yield log_time, data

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
            if type(message) is dict and "header" not in message:
                row = _json_pose_row(message)  # Foxglove JSON, read directly (a tenth of the time)
                if row is not None:
                    yield row
                    continue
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
                    for stamp, parent, child, t, q in transforms_of(message, schema):
                        builder.add(stamp, parent, child, t, q, static=static)
                except _DECODE_ERRORS as err:
                    raise InputError(
                        f"{self.source}: topic '{topic}' at log time {format_stamp(log_time)}: not a "
                        f"transform ({err!r})"
                    ) from err
