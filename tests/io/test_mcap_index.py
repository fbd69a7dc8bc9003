"""The chunk-index reader (io/readers/mcap_index.py) against mcap's own ``iter_messages``, the oracle."""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap.writer import CompressionType, Writer

from handeye_cli.errors import InputError
from handeye_cli.io.readers.bag import McapRecording
from handeye_cli.io.readers.mcap_index import indexed_messages

ROOT = Path(__file__).resolve().parents[2]
SAMPLE = ROOT / "sample_data" / "e2h_parallel4" / "session.mcap"


def _oracle(data: bytes, topics: list[str]) -> list[tuple[int, bytes]]:
    reader = make_reader(io.BytesIO(data))
    return [(m.log_time, m.data) for _, _, m in reader.iter_messages(topics=topics)]


def _ours(data: bytes, topics: list[str]) -> list[tuple[int, bytes]]:
    summary = make_reader(io.BytesIO(data)).get_summary()
    ids = frozenset(c.id for c in summary.channels.values() if c.topic in topics)
    return list(indexed_messages(io.BytesIO(data), summary.chunk_indexes, ids))


@pytest.mark.parametrize(
    "topics", [["/robot/pose"], ["/tf"], ["/robot/pose", "/tf"], ["/cam0/image/compressed"]]
)
def test_sample_recording_reads_as_mcap_reads_it(topics):
    data = SAMPLE.read_bytes()
    expected = _oracle(data, topics)
    assert expected, f"no messages on {topics} in the sample"
    assert _ours(data, topics) == expected


@pytest.mark.parametrize("compression", [CompressionType.ZSTD, CompressionType.LZ4, CompressionType.NONE])
def test_overlapping_chunks_and_ties_keep_mcap_order(compression):
    # log times out of order across small chunks, with ties: the order must still be mcap's
    rng = np.random.default_rng(3)
    out = io.BytesIO()
    writer = Writer(out, chunk_size=200, compression=compression)
    writer.start()
    schema = writer.register_schema("s", "jsonschema", b"{}")
    a = writer.register_channel("/a", "json", schema)
    b = writer.register_channel("/b", "json", schema)
    times = rng.integers(0, 40, size=300)
    for k, t in enumerate(times):
        writer.add_message(a if k % 3 else b, log_time=int(t), data=b'{"k": %d}' % k, publish_time=int(t))
    writer.finish()
    data = out.getvalue()
    assert len(make_reader(io.BytesIO(data)).get_summary().chunk_indexes) > 10
    for topics in (["/a"], ["/b"], ["/a", "/b"]):
        assert _ours(data, topics) == _oracle(data, topics)


def test_damaged_chunk_is_one_error_naming_the_file(tmp_path):
    data = bytearray(SAMPLE.read_bytes())
    summary = make_reader(io.BytesIO(bytes(data))).get_summary()
    chunk = summary.chunk_indexes[len(summary.chunk_indexes) // 2]
    start = chunk.chunk_start_offset + 40
    data[start : start + 64] = bytes(64)  # zeroes over the compressed records
    path = tmp_path / "damaged.mcap"
    path.write_bytes(bytes(data))
    recording = McapRecording(str(path), [path])
    with pytest.raises(InputError, match=r"damaged\.mcap: MCAP file is truncated or corrupt"):
        recording.robot_poses()
