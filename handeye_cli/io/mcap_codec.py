"""MCAP codec for artefacts: the artefact as JSON plus its poses on ``/tf`` for Foxglove.

Layout of a file written by :func:`dump`:

* channel ``/handeye/<kind>``: message encoding ``json``, schema
  ``handeye.<kind>.v<N>`` (encoding ``jsonschema``, data = the kind's JSON
  Schema), one message holding the whole artefact;
* channel ``/tf`` (only if the artefact holds poses): one
  ``foxglove.FrameTransform`` per pose found under an ``a_T_b`` key, parent
  ``a``, child ``b``, stamped with the nearest enclosing ``stamp_ns`` (or 0),
  so a calibration or a pose set can be looked at in Foxglove's 3D panel.

Byte identity of re-runs: the library string is ``handeye`` without a version
(docs/pipeline.md#byte-identity), chunk size and compression are fixed below, messages go
out sorted by log time with ties in document order, and JSON is written with
fixed separators in dict order.

Compression is off for artefacts: they are kilobytes of JSON, so zstd would
save little, while uncompressed chunks keep the bytes independent of the
zstd build (docs/pipeline.md promises byte identity only within one pinned
environment, and this keeps artefacts out of that caveat) and readable by
MCAP readers without a zstd decoder. CRCs are on, for chunks and for the
data section, so a damaged file is reported instead of read wrongly.
"""

from __future__ import annotations

import io
import json
import struct
from collections.abc import Iterator
from typing import IO

import zstandard
from mcap.exceptions import EndOfFile, InvalidMagic, McapError
from mcap.records import Channel, McapRecord, Message
from mcap.stream_reader import StreamReader
from mcap.writer import CompressionType, IndexType, Writer

from handeye_cli import model
from handeye_cli.errors import InputError
from handeye_cli.io import schema as schema_mod

#: The MCAP magic, also used to tell MCAP from YAML on stdin.
MAGIC = b"\x89MCAP0\r\n"
#: Header ``library`` field: no version, so upgrading handeye does not change every artefact's bytes.
LIBRARY = "handeye"
#: Chunk size of artefact files, bytes. One chunk holds a typical artefact whole.
CHUNK_SIZE = 1024 * 1024
#: Compression of artefact files (see the module docstring).
COMPRESSION = CompressionType.NONE

#: Topic prefix of the channel holding the artefact itself.
TOPIC_PREFIX = "/handeye/"
#: Topic of the Foxglove transforms.
TF_TOPIC = "/tf"

#: JSON Schema of Foxglove's ``time``.
FOXGLOVE_TIME_SCHEMA = {
    "type": "object",
    "title": "time",
    "properties": {
        "sec": {"type": "integer", "minimum": 0},
        "nsec": {"type": "integer", "minimum": 0, "maximum": 999_999_999},
    },
}


def vector_schema(title: str, names: str) -> dict:
    """JSON Schema of a Foxglove vector or quaternion with components ``names`` (``"xyz"``)."""
    return {
        "title": title,
        "type": "object",
        "properties": {name: {"type": "number"} for name in names},
        "required": list(names),
    }


#: JSON Schema of ``foxglove.FrameTransform`` (the fields of Foxglove's published schema).
FRAME_TRANSFORM_SCHEMA = {
    "title": "foxglove.FrameTransform",
    "description": "A transform between two reference frames in 3D space",
    "type": "object",
    "properties": {
        "timestamp": FOXGLOVE_TIME_SCHEMA,
        "parent_frame_id": {"type": "string"},
        "child_frame_id": {"type": "string"},
        "translation": vector_schema("foxglove.Vector3", "xyz"),
        "rotation": vector_schema("foxglove.Quaternion", "xyzw"),
    },
    "required": ["timestamp", "parent_frame_id", "child_frame_id", "translation", "rotation"],
}

# What the mcap reader raises on damaged input: short reads surface as EndOfFile or
# struct.error, bad CRCs and bad UTF-8 as ValueError, broken zstd frames as ZstdError
# and broken lz4 frames (foreign files) as RuntimeError.
_DAMAGE = (McapError, struct.error, ValueError, zstandard.ZstdError, RuntimeError)


def encode_json(obj: object) -> bytes:
    """Compact, deterministic JSON: dict order kept, no NaN, UTF-8."""
    return json.dumps(obj, ensure_ascii=False, allow_nan=False, separators=(",", ":")).encode("utf-8")


def foxglove_time(stamp_ns: int) -> dict:
    """``{sec, nsec}`` of a stamp in integer nanoseconds (Foxglove ``time``)."""
    return {"sec": stamp_ns // 1_000_000_000, "nsec": stamp_ns % 1_000_000_000}


def frame_transform(stamp_ns: int, parent: str, child: str, pose: dict) -> dict:
    """A ``foxglove.FrameTransform`` message for ``parent_T_child``.

    Parameters
    ----------
    stamp_ns : int
        Stamp, integer nanoseconds.
    parent, child : str
        Frame ids; the transform maps points in ``child`` into ``parent``.
    pose : dict
        ``{translation_m: [x, y, z], quat_xyzw: [x, y, z, w]}``, metres.
    """
    t = pose["translation_m"]
    q = pose["quat_xyzw"]
    return {
        "timestamp": foxglove_time(stamp_ns),
        "parent_frame_id": parent,
        "child_frame_id": child,
        "translation": {"x": t[0], "y": t[1], "z": t[2]},
        "rotation": {"x": q[0], "y": q[1], "z": q[2], "w": q[3]},
    }


def new_writer(output: IO[bytes], *, compression: CompressionType, chunk_size: int) -> Writer:
    """Start an MCAP writer with every option that affects the bytes set explicitly."""
    writer = Writer(
        output,
        chunk_size=chunk_size,
        compression=compression,
        index_types=IndexType.ALL,
        repeat_channels=True,
        repeat_schemas=True,
        use_chunking=True,
        use_statistics=True,
        use_summary_offsets=True,
        enable_crcs=True,
        enable_data_crcs=True,
    )
    writer.start(profile="", library=LIBRARY)
    return writer


def _pose_dict(ref: schema_mod.PoseRef) -> dict:
    if isinstance(ref.value, dict):
        return ref.value
    # a 4x4 list: go through the model so the quaternion convention is the artefacts' own
    return model.pose_to_dict(model.pose_from_dict(ref.value, schema_mod.format_path(ref.path)))


def dump(doc: dict, kind_schema: dict) -> bytes:
    """Encode a validated artefact as an MCAP file.

    Parameters
    ----------
    doc : dict
        Artefact with a ``schema: handeye/<kind>/<version>`` key, already validated.
    kind_schema : dict
        The kind's JSON Schema, stored as the channel schema so viewers can read the fields.

    Returns
    -------
    bytes
        The whole file.

    Raises
    ------
    InputError
        If a pose's ``stamp_ns`` is negative (MCAP and Foxglove times are unsigned).
    """
    kind, version = schema_mod.parse_schema_id(doc.get("schema"), "artefact")
    poses = schema_mod.find_poses(doc)
    for ref in poses:
        if ref.stamp_ns < 0:
            raise InputError(f"{schema_mod.format_path(ref.path)}: stamp_ns {ref.stamp_ns} is negative")
    # stable sort: equal stamps keep document order
    poses.sort(key=lambda ref: ref.stamp_ns)
    start_ns = poses[0].stamp_ns if poses else 0

    buffer = io.BytesIO()
    writer = new_writer(buffer, compression=COMPRESSION, chunk_size=CHUNK_SIZE)
    artefact_schema = writer.register_schema(
        name=f"handeye.{kind}.v{version}", encoding="jsonschema", data=encode_json(kind_schema)
    )
    artefact_channel = writer.register_channel(
        topic=f"{TOPIC_PREFIX}{kind}", message_encoding="json", schema_id=artefact_schema, metadata={}
    )
    # The artefact at the first stamp, so it is there from the start of Foxglove's timeline.
    writer.add_message(artefact_channel, log_time=start_ns, data=encode_json(doc), publish_time=start_ns)
    if poses:
        tf_schema = writer.register_schema(
            name="foxglove.FrameTransform", encoding="jsonschema", data=encode_json(FRAME_TRANSFORM_SCHEMA)
        )
        tf_channel = writer.register_channel(
            topic=TF_TOPIC, message_encoding="json", schema_id=tf_schema, metadata={}
        )
        for sequence, ref in enumerate(poses):
            # one frame per object (grasp targets, observations), or Foxglove shows only the last
            child = f"{ref.child}_{ref.object_id}" if ref.object_id else ref.child
            message = frame_transform(ref.stamp_ns, ref.parent, child, _pose_dict(ref))
            writer.add_message(
                tf_channel,
                log_time=ref.stamp_ns,
                data=encode_json(message),
                publish_time=ref.stamp_ns,
                sequence=sequence,
            )
    writer.finish()
    return buffer.getvalue()


class _CountingReader:
    """Forward-only reader that counts bytes, to tell a file that is not MCAP from one cut short."""

    def __init__(self, stream: IO[bytes]) -> None:
        self._stream = stream
        self.count = 0

    def read(self, size: int = -1) -> bytes:
        data = self._stream.read(size)
        self.count += len(data)
        return data


def read_records(stream: IO[bytes], source: str) -> Iterator[McapRecord]:
    """Every record of an MCAP stream, chunks opened, with damage reported as one line.

    Reads strictly forward, so a pipe works as well as a file, and runs to the
    footer and the closing magic, so a file cut anywhere is noticed. Chunk and
    data-section CRCs are checked.

    Parameters
    ----------
    stream : binary file object
        Seekable or not.
    source : str
        File name for the messages.

    Raises
    ------
    InputError
        ``<source>: not an MCAP file (...)`` or ``<source>: MCAP file is truncated or corrupt (<detail>)``.
    """
    counted = _CountingReader(stream)
    reader = StreamReader(counted, validate_crcs=True)  # type: ignore[arg-type]
    try:
        yield from reader.records
    except InvalidMagic as err:
        if counted.count <= len(MAGIC):
            raise InputError(f"{source}: not an MCAP file (it does not start with the MCAP magic)") from err
        raise InputError(f"{source}: MCAP file is truncated or corrupt (bad closing magic)") from err
    except (EndOfFile, struct.error) as err:
        if counted.count < len(MAGIC):
            raise InputError(f"{source}: not an MCAP file (only {counted.count} bytes)") from err
        raise InputError(f"{source}: MCAP file is truncated or corrupt (unexpected end of data)") from err
    except _DAMAGE as err:
        detail = " ".join(str(err).split()) or type(err).__name__
        raise InputError(f"{source}: MCAP file is truncated or corrupt ({detail})") from err


def load(data: bytes | IO[bytes], source: str) -> dict:
    """Decode the artefact held on the ``/handeye/<kind>`` channel; ``/tf`` is ignored.

    Parameters
    ----------
    data : bytes or binary file object
        The whole file, or a stream read forward only (stdin, a pipe).
    source : str
        File name for the messages.

    Returns
    -------
    dict
        The artefact, not yet validated (see :func:`handeye_cli.io.schema.validate`).

    Raises
    ------
    InputError
        If the file is damaged, holds no handeye channel (the message lists the
        channels present), or its handeye channel holds anything but one JSON object.
    """
    stream = io.BytesIO(data) if isinstance(data, (bytes, bytearray, memoryview)) else data
    channels: dict[int, Channel] = {}
    payloads: list[tuple[Channel, bytes]] = []
    for record in read_records(stream, source):
        if isinstance(record, Channel):
            channels[record.id] = record
        elif isinstance(record, Message):
            channel = channels.get(record.channel_id)
            if channel is None:
                raise InputError(
                    f"{source}: MCAP file is truncated or corrupt "
                    f"(message on channel {record.channel_id}, which is never defined)"
                )
            if channel.topic.startswith(TOPIC_PREFIX):
                payloads.append((channel, record.data))

    topics = sorted({channel.topic for channel in channels.values()})
    if not payloads:
        present = ", ".join(topics) or "no channels"
        raise InputError(f"{source}: no handeye artefact channel '{TOPIC_PREFIX}<kind>' (present: {present})")
    if len(payloads) > 1:
        found = ", ".join(sorted({channel.topic for channel, _ in payloads}))
        raise InputError(f"{source}: {len(payloads)} handeye artefact messages ({found}); expected one")
    channel, payload = payloads[0]
    if channel.message_encoding != "json":
        raise InputError(
            f"{source}: channel '{channel.topic}' has message encoding "
            f"{channel.message_encoding!r}, expected 'json'"
        )
    try:
        doc = json.loads(payload)
    except ValueError as err:
        raise InputError(f"{source}: channel '{channel.topic}': message is not valid JSON ({err})") from err
    if not isinstance(doc, dict):
        got = type(doc).__name__
        raise InputError(f"{source}: channel '{channel.topic}': expected a JSON object, got {got}")
    return doc
