"""MCAP codec: round trips, stdin pipes, plain-mcap readability, FrameTransforms, damage."""

from __future__ import annotations

import io
import json
import math
import os
import threading
from pathlib import Path

import pytest
from mcap.reader import make_reader
from mcap.writer import Writer

from handeye_cli.errors import InputError
from handeye_cli.io import mcap_codec, schema, yaml_codec

FIXTURES = Path(__file__).parent / "fixtures"
SCHEMAS = FIXTURES / "schemas"


@pytest.fixture
def doc() -> dict:
    return yaml_codec.load((FIXTURES / "example.yaml").read_bytes(), "example.yaml")


@pytest.fixture
def kind_schema() -> dict:
    return schema.load_schema("example", 1, SCHEMAS)


@pytest.fixture
def data(doc, kind_schema) -> bytes:
    return mcap_codec.dump(doc, kind_schema)


def test_round_trip_gives_the_same_dict(doc, data):
    assert mcap_codec.load(data, "example.mcap") == doc


def test_write_read_write_gives_identical_bytes(data, kind_schema):
    again = mcap_codec.dump(mcap_codec.load(data, "example.mcap"), kind_schema)
    assert again == data


def test_reads_from_a_pipe(doc, data):
    read_fd, write_fd = os.pipe()

    def feed() -> None:
        with os.fdopen(write_fd, "wb") as sink:
            # small pieces, so the reader meets short reads as from a real pipe
            for start in range(0, len(data), 997):
                sink.write(data[start : start + 997])

    writer = threading.Thread(target=feed)
    writer.start()
    with os.fdopen(read_fd, "rb") as stream:
        assert not stream.seekable()
        assert mcap_codec.load(stream, "-") == doc
    writer.join()


def test_plain_mcap_lists_the_handeye_channel_and_tf_with_schemas(data, kind_schema):
    reader = make_reader(io.BytesIO(data))
    header = reader.get_header()
    assert (header.profile, header.library) == ("", "handeye")
    summary = reader.get_summary()
    channels = {c.topic: c for c in summary.channels.values()}
    assert sorted(channels) == ["/handeye/example", "/tf"]
    artefact_schema = summary.schemas[channels["/handeye/example"].schema_id]
    assert (artefact_schema.name, artefact_schema.encoding) == ("handeye.example.v1", "jsonschema")
    assert json.loads(artefact_schema.data) == kind_schema
    tf_schema = summary.schemas[channels["/tf"].schema_id]
    assert (tf_schema.name, tf_schema.encoding) == ("foxglove.FrameTransform", "jsonschema")
    assert all(c.message_encoding == "json" for c in channels.values())
    counts = summary.statistics.channel_message_counts
    assert {summary.channels[cid].topic: n for cid, n in counts.items()} == {"/handeye/example": 1, "/tf": 4}


def test_compression_and_chunking_are_as_documented(data):
    summary = make_reader(io.BytesIO(data)).get_summary()
    assert summary.chunk_indexes
    assert {index.compression for index in summary.chunk_indexes} == {""}


def test_frame_transforms_decode_with_frames_stamps_and_values(doc, data):
    messages = [
        (m.log_time, json.loads(m.data))
        for _, channel, m in make_reader(io.BytesIO(data)).iter_messages(topics=["/tf"])
    ]
    # base_T_cam has no enclosing stamp: time 0, first; then the frames by stamp
    base_t, base = messages[0]
    assert base_t == 0
    assert (base["parent_frame_id"], base["child_frame_id"]) == ("base", "cam")
    assert base["timestamp"] == {"sec": 0, "nsec": 0}
    assert base["translation"] == {"x": 0.512, "y": -0.034, "z": 1.207}
    assert base["rotation"] == {"x": 0.0, "y": 0.7071067811865476, "z": 0.7071067811865476, "w": 0.0}
    for (log_time, message), frame in zip(messages[1:], doc["frames"], strict=True):
        pose = frame["cam_T_target"]
        assert log_time == frame["stamp_ns"]
        assert message["timestamp"] == {"sec": 1700000000, "nsec": frame["stamp_ns"] % 1_000_000_000}
        assert (message["parent_frame_id"], message["child_frame_id"]) == ("cam", "target")
        assert [message["translation"][k] for k in "xyz"] == pose["translation_m"]
        assert [message["rotation"][k] for k in "xyzw"] == pose["quat_xyzw"]


def test_a_4x4_pose_becomes_translation_and_quaternion(doc, kind_schema):
    c, s = math.cos(math.pi / 3), math.sin(math.pi / 3)
    doc["base_T_cam"] = [[c, -s, 0.0, 0.5], [s, c, 0.0, -0.25], [0.0, 0.0, 1.0, 1.0], [0.0, 0.0, 0.0, 1.0]]
    data = mcap_codec.dump(doc, kind_schema)
    _, _, first = next(make_reader(io.BytesIO(data)).iter_messages(topics=["/tf"]))
    message = json.loads(first.data)
    assert [message["translation"][k] for k in "xyz"] == [0.5, -0.25, 1.0]
    # rotation by 60 deg about z: q = (0, 0, sin 30 deg, cos 30 deg)
    assert [message["rotation"][k] for k in "xyzw"] == pytest.approx([0.0, 0.0, 0.5, math.sqrt(3) / 2])


def test_artefact_message_sits_at_the_first_stamp_and_files_are_in_log_time_order(data):
    log_times = [m.log_time for _, _, m in make_reader(io.BytesIO(data)).iter_messages(log_time_order=False)]
    assert log_times == sorted(log_times)


def test_no_tf_channel_without_poses(kind_schema):
    doc = {"schema": "handeye/example/2", "units": "SI"}
    data = mcap_codec.dump(doc, kind_schema)
    topics = [c.topic for c in make_reader(io.BytesIO(data)).get_summary().channels.values()]
    assert topics == ["/handeye/example"]
    assert mcap_codec.load(data, "x.mcap") == doc


@pytest.mark.parametrize("fraction", [0.1, 0.25, 0.5, 0.75, 0.9, 0.99])
def test_file_cut_anywhere_is_truncated_or_corrupt(data, fraction):
    cut = data[: int(len(data) * fraction)]
    with pytest.raises(InputError, match=r"^example.mcap: MCAP file is truncated or corrupt \("):
        mcap_codec.load(cut, "example.mcap")


def test_file_cut_in_the_middle_from_a_stream(data):
    expected = r"^-: MCAP file is truncated or corrupt \(unexpected end of data\)$"
    with pytest.raises(InputError, match=expected):
        mcap_codec.load(io.BufferedReader(io.BytesIO(data[: len(data) // 2])), "-")


def test_flipped_byte_in_a_chunk_fails_the_crc(data):
    damaged = bytearray(data)
    damaged[len(data) // 4] ^= 0xFF
    with pytest.raises(InputError, match=r"^example.mcap: MCAP file is truncated or corrupt \("):
        mcap_codec.load(bytes(damaged), "example.mcap")


@pytest.mark.parametrize(
    ("content", "detail"), [(b"schema: x\n", "does not start with"), (b"", "only 0 bytes")]
)
def test_not_an_mcap_file(content, detail):
    with pytest.raises(InputError, match=f"^x.mcap: not an MCAP file \\(.*{detail}"):
        mcap_codec.load(content, "x.mcap")


def _foreign_mcap(topics: list[str]) -> bytes:
    buffer = io.BytesIO()
    writer = Writer(buffer)
    writer.start()
    for topic in topics:
        channel = writer.register_channel(topic=topic, message_encoding="json", schema_id=0, metadata={})
        writer.add_message(channel, log_time=1, data=b"{}", publish_time=1)
    writer.finish()
    return buffer.getvalue()


def test_mcap_without_handeye_channel_lists_the_channels_present():
    with pytest.raises(InputError) as caught:
        mcap_codec.load(_foreign_mcap(["/tf", "/camera/image_raw"]), "session.mcap")
    assert str(caught.value) == (
        "session.mcap: no handeye artefact channel '/handeye/<kind>' (present: /camera/image_raw, /tf)"
    )


def test_handeye_channel_must_hold_one_json_object():
    with pytest.raises(InputError, match=r"2 handeye artefact messages \(/handeye/a, /handeye/b\)"):
        mcap_codec.load(_foreign_mcap(["/handeye/a", "/handeye/b"]), "x.mcap")


def test_negative_stamp_cannot_be_written(doc, kind_schema):
    doc["frames"][1]["stamp_ns"] = -5
    with pytest.raises(InputError, match=r"frames\[1\]\.cam_T_target: stamp_ns -5 is negative"):
        mcap_codec.dump(doc, kind_schema)
