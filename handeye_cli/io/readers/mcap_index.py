"""Messages of chosen channels from an indexed MCAP file, through its chunk index, without mcap's queue.

The ``mcap`` package's ``iter_messages`` orders messages in a Python heap of
wrapper objects and parses every record of every chunk it opens into a record
object; on a recording with 50 Hz poses that was 8 s of the 20 s `handeye
detect` spent on 200 images (issue 13). Here the chunks the summary's chunk
index names for the wanted channels are read one at a time, decompressed, and
their records walked with ``struct``: only the wanted messages become bytes.
The order is mcap's: log time, then the chunk's offset in the file, then the
record's place in its chunk (its byte offset, given by the chunk's message
indexes when it has them, else found by walking its records), and chunks that overlap in time are merged
through a heap holding at most the messages of the chunks opened so far that
may still be overtaken (memory stays bounded by a few chunks).
"""

from __future__ import annotations

import heapq
import struct
from collections.abc import Iterator
from typing import BinaryIO

_CHUNK, _MESSAGE, _MESSAGE_INDEX = 0x06, 0x05, 0x07
_RECORD_HEAD = struct.Struct("<BQ")  # opcode, length
_MESSAGE_HEAD = struct.Struct("<HIQQ")  # channel id, sequence, log time, publish time
_CHUNK_HEAD = struct.Struct("<QQQI")  # message start, end, uncompressed size, uncompressed crc


class DamagedChunk(ValueError):
    """A chunk whose bytes do not hold the records its index promises."""


def _decompress(compression: str, data: bytes, size: int) -> bytes:
    if compression == "":
        return data
    if compression == "zstd":
        import zstandard

        return zstandard.ZstdDecompressor().decompress(data, max_output_size=size)
    if compression == "lz4":
        import lz4.frame

        return lz4.frame.decompress(data)
    raise DamagedChunk(f"unknown chunk compression {compression!r}")


def read_chunk(handle: BinaryIO, start: int, length: int) -> bytes:
    """The uncompressed records of the chunk record at file offset ``start`` (``length`` bytes with its head)."""
    handle.seek(start)
    raw = handle.read(length)
    if len(raw) != length:
        raise DamagedChunk(f"chunk at byte {start} is cut short ({len(raw)} of {length} bytes)")
    opcode, body = _RECORD_HEAD.unpack_from(raw, 0)
    if opcode != _CHUNK or body + _RECORD_HEAD.size > length:
        raise DamagedChunk(f"no chunk record at byte {start}")
    _, _, size, _ = _CHUNK_HEAD.unpack_from(raw, 9)
    pos = 9 + _CHUNK_HEAD.size
    (name_len,) = struct.unpack_from("<I", raw, pos)
    compression = bytes(raw[pos + 4 : pos + 4 + name_len]).decode()
    pos += 4 + name_len
    (records_len,) = struct.unpack_from("<Q", raw, pos)
    pos += 8
    if pos + records_len > length:
        raise DamagedChunk(f"chunk at byte {start}: its records run past its end")
    records = _decompress(compression, raw[pos : pos + records_len], size)
    if len(records) != size:
        raise DamagedChunk(f"chunk at byte {start}: {len(records)} bytes uncompressed, its head says {size}")
    return records


def chunk_messages(records: bytes, channel_ids: frozenset[int]) -> Iterator[tuple[int, int, bytes]]:
    """``(log_time, byte offset in the chunk, data)`` of every message on ``channel_ids``, in record order."""
    view = memoryview(records)
    pos, end = 0, len(records)
    unpack_record, unpack_message = _RECORD_HEAD.unpack_from, _MESSAGE_HEAD.unpack_from
    while pos < end:
        opcode, length = unpack_record(view, pos)
        body = pos + 9
        if body + length > end:
            raise DamagedChunk(f"record at byte {pos} of a chunk runs past the chunk's end")
        if opcode == _MESSAGE:
            channel, _, log_time, _ = unpack_message(view, body)
            if channel in channel_ids:
                yield log_time, pos, bytes(view[body + _MESSAGE_HEAD.size : body + length])
        pos = body + length


def _indexed_places(handle: BinaryIO, chunk: object, channel_ids: frozenset[int]) -> list[int] | None:
    """Byte offsets in the chunk's records of the messages on ``channel_ids``, from its message indexes.

    None when the chunk has no message indexes (then its records are walked instead).
    """
    offsets = chunk.message_index_offsets  # type: ignore[attr-defined]
    if not offsets:
        return None
    places: list[int] = []
    for channel in channel_ids & offsets.keys():
        handle.seek(offsets[channel])
        head = handle.read(15)
        if len(head) != 15:
            raise DamagedChunk(f"message index at byte {offsets[channel]} is cut short")
        opcode, _, indexed_channel, size = struct.unpack("<BQHI", head)
        if opcode != _MESSAGE_INDEX or indexed_channel != channel or size % 16:
            raise DamagedChunk(f"no message index of channel {channel} at byte {offsets[channel]}")
        entries = handle.read(size)
        if len(entries) != size:
            raise DamagedChunk(f"message index at byte {offsets[channel]} is cut short")
        places.extend(struct.unpack(f"<{size // 8}Q", entries)[1::2])  # (log time, offset) pairs
    return sorted(places)


def _messages_at(
    records: bytes, places: list[int], channel_ids: frozenset[int]
) -> Iterator[tuple[int, int, bytes]]:
    """``(log_time, byte offset, data)`` of the message records at ``places`` of a chunk's records."""
    view, end = memoryview(records), len(records)
    for pos in places:
        if pos + 9 + _MESSAGE_HEAD.size > end:
            raise DamagedChunk(f"message index points past the chunk's end (byte {pos})")
        opcode, length = _RECORD_HEAD.unpack_from(view, pos)
        body = pos + 9
        if opcode != _MESSAGE or body + length > end:
            raise DamagedChunk(f"message index points at no message (byte {pos} of a chunk)")
        channel, _, log_time, _ = _MESSAGE_HEAD.unpack_from(view, body)
        if channel not in channel_ids:
            raise DamagedChunk(f"message index of another channel at byte {pos} of a chunk")
        yield log_time, pos, bytes(view[body + _MESSAGE_HEAD.size : body + length])


def indexed_messages(
    handle: BinaryIO, chunk_indexes: list, channel_ids: frozenset[int]
) -> Iterator[tuple[int, bytes]]:
    """``(log_time, data)`` on ``channel_ids`` in mcap's order, chunk by chunk (see the module's notes).

    Parameters
    ----------
    handle : binary file
        The MCAP file, seekable.
    chunk_indexes : list of mcap ChunkIndex
        The summary's chunk index records.
    channel_ids : frozenset of int
        Channels to read.

    Raises
    ------
    DamagedChunk, struct.error, and the decompressors' errors
        On bytes that are not what the index says; the caller names the file.
    """
    chunks = sorted(
        # a chunk without message indexes may hold anything: it is read (as mcap does)
        (
            c
            for c in chunk_indexes
            if not c.message_index_offsets or channel_ids & c.message_index_offsets.keys()
        ),
        key=lambda c: (c.message_start_time, c.chunk_start_offset),
    )
    pending: list[tuple[int, int, int, bytes]] = []  # (log_time, chunk offset, byte offset in it, data)
    for chunk in chunks:
        # what sorts before this chunk's first possible message can go now
        while pending and pending[0][:2] < (chunk.message_start_time, chunk.chunk_start_offset):
            log_time, _, _, data = heapq.heappop(pending)
            yield log_time, data
        places = _indexed_places(handle, chunk, channel_ids)
        records = read_chunk(handle, chunk.chunk_start_offset, chunk.chunk_length)
        offset = chunk.chunk_start_offset
        # the message indexes give each wanted record's byte offset: no walk over the others
        found = (
            chunk_messages(records, channel_ids)
            if places is None
            else _messages_at(records, places, channel_ids)
        )
        for log_time, place, data in found:
            heapq.heappush(pending, (log_time, offset, place, data))
    while pending:
        log_time, _, _, data = heapq.heappop(pending)
        yield log_time, data
