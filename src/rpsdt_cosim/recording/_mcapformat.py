"""The MCAP records of a run log, encoded here rather than by ``mcap.writer.Writer``.

mcap's writer builds a ``Message`` object, updates its statistics and serialises the record through a
``BytesIO`` for every message: in Python that was most of the recorder's cost. A run log needs only a
few record kinds (the MCAP 0 specification, https://mcap.dev/spec), so :func:`build_chunk` turns a
whole list of pending messages into one Chunk record and its Message Index records in one pass, and
:class:`McapWriter` keeps the summary itself: schemas, channels, statistics, chunk and metadata
indexes, summary offsets and the footer with its CRC. Reading stays with the mcap library.

Integers are little-endian; a record is ``opcode u8, content length u64, content``; a string is
``length u32, UTF-8 bytes``; a map ``byte length u32, (key, value) strings``.
"""

from __future__ import annotations

import struct
import zlib
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Protocol

import lz4.frame
import zstandard

Pending = tuple[int, int, bytes, int]
"""A message not yet in the file: (channel id, log time, data, sequence)."""

MAGIC = b"\x89MCAP0\r\n"
OP_HEADER, OP_FOOTER, OP_SCHEMA, OP_CHANNEL, OP_MESSAGE, OP_CHUNK, OP_MESSAGE_INDEX = 1, 2, 3, 4, 5, 6, 7
OP_CHUNK_INDEX, OP_STATISTICS, OP_METADATA, OP_METADATA_INDEX, OP_SUMMARY_OFFSET = 8, 11, 12, 13, 14
OP_DATA_END = 15
MESSAGE_HEAD = 31
"""Bytes a Message record adds to its data: opcode, length, channel, sequence, log and publish time."""
_message_head = struct.Struct("<BQHIQQ").pack  # opcode, length, channel id, sequence, log, publish time
_head = struct.Struct("<BQ").pack


class Writable(Protocol):
    """Where the writer puts its bytes: each ``write`` must reach the OS whole (see ``LogFile``)."""

    def write(self, data: bytes) -> int: ...


def record(opcode: int, content: bytes) -> bytes:
    """One record: opcode, content length, content."""
    return _head(opcode, len(content)) + content


def string(value: str) -> bytes:
    data = value.encode()
    return struct.pack("<I", len(data)) + data


def string_map(values: Mapping[str, str]) -> bytes:
    content = b"".join(string(k) + string(v) for k, v in values.items())
    return struct.pack("<I", len(content)) + content


def header_record(library: str, profile: str = "") -> bytes:
    return record(OP_HEADER, string(profile) + string(library))


def schema_record(schema_id: int, name: str, encoding: str, data: bytes) -> bytes:
    return record(OP_SCHEMA, struct.pack("<H", schema_id) + string(name) + string(encoding)
                  + struct.pack("<I", len(data)) + data)


def channel_record(channel_id: int, schema_id: int, topic: str, message_encoding: str,
                   metadata: Mapping[str, str]) -> bytes:
    return record(OP_CHANNEL, struct.pack("<HH", channel_id, schema_id) + string(topic)
                  + string(message_encoding) + string_map(metadata))


def metadata_record(name: str, metadata: Mapping[str, str]) -> bytes:
    return record(OP_METADATA, string(name) + string_map(metadata))


def unindexed_end(metadata_name: str, metadata: Mapping[str, str]) -> bytes:
    """A metadata record, a Data End without CRC and a footer without summary, then the magic:
    how a file is ended by hand (salvage, a dead run's log)."""
    return (metadata_record(metadata_name, metadata) + record(OP_DATA_END, struct.pack("<I", 0))
            + record(OP_FOOTER, struct.pack("<QQI", 0, 0, 0)) + MAGIC)


def compressor(compression: str) -> Callable[[bytes], bytes]:
    """The chunk compressor for ``"zstd"`` (level 3, the mcap writer's), ``"lz4"`` (frame) or ``""``.

    A zstd compressor is kept per writer: ``zstandard.compress`` sets up a new context for every chunk.
    """
    if compression == "zstd":
        return zstandard.ZstdCompressor(level=3).compress
    if compression == "lz4":
        return lambda data: bytes(lz4.frame.compress(data))
    if compression == "":
        return bytes
    raise ValueError(f"unknown MCAP chunk compression {compression!r}")


@dataclass(frozen=True)
class BuiltChunk:
    """A Chunk record followed by its Message Index records, and what the summary needs of them."""

    data: bytes
    """The Chunk record and the Message Index records, ready to write."""
    chunk_length: int
    """Bytes of the Chunk record (the Message Index records follow it)."""
    message_start_time: int
    message_end_time: int
    compression: str
    compressed_size: int
    uncompressed_size: int
    index_offsets: dict[int, int]
    """Channel id -> offset of its Message Index record from the start of ``data``."""
    message_counts: dict[int, int]
    """Channel id -> messages in the chunk, in order of each channel's first message."""


def build_chunk(prefix: bytes, pending: Sequence[Pending], compression: str,
                compress: Callable[[bytes], bytes] | None = None) -> BuiltChunk:
    """Encode ``pending`` (not empty) after the records ``prefix`` (schemas, channels) as one chunk,
    compressed by ``compress`` (default: a new :func:`compressor` for ``compression``).

    A Message Index entry is (log time, offset of the Message record in the uncompressed records),
    so the bytes are position independent: the chunk's place in the file enters only its index.
    """
    parts = [prefix]
    entries: dict[int, list[int]] = {}  # channel id -> log time, offset, log time, offset, ...
    offset = len(prefix)
    for channel_id, log_time, data, sequence in pending:
        size = len(data)
        parts.append(_message_head(OP_MESSAGE, size + 22, channel_id, sequence, log_time, log_time))
        parts.append(data)
        flat = entries.get(channel_id)
        if flat is None:
            entries[channel_id] = [log_time, offset]
        else:
            flat.append(log_time)
            flat.append(offset)
        offset += size + MESSAGE_HEAD
    records = b"".join(parts)
    times = [item[1] for item in pending]
    start, end = min(times), max(times)
    compressed = (compress or compressor(compression))(records)
    chunk = record(OP_CHUNK, struct.pack("<QQQI", start, end, len(records), zlib.crc32(records))
                   + string(compression) + struct.pack("<Q", len(compressed)) + compressed)
    indexes = [chunk]
    index_offsets = {}
    at = len(chunk)
    for channel_id, flat in entries.items():
        n = len(flat)  # two u64 per entry
        index_offsets[channel_id] = at
        index = struct.pack(f"<BQHI{n}Q", OP_MESSAGE_INDEX, 6 + 8 * n, channel_id, 8 * n, *flat)
        indexes.append(index)
        at += len(index)
    return BuiltChunk(
        data=b"".join(indexes), chunk_length=len(chunk), message_start_time=start, message_end_time=end,
        compression=compression, compressed_size=len(compressed), uncompressed_size=len(records),
        index_offsets=index_offsets, message_counts={k: len(v) // 2 for k, v in entries.items()},
    )


class McapWriter:
    """A chunked, indexed MCAP file of JSON/protobuf messages, as the run log writes it.

    Everything is written through ``stream.write`` in whole records, one call per chunk (with its
    message indexes), so a file cut after any call ends on a record boundary. The bookkeeping of a
    call is updated only after its write returned: a failed write leaves the writer as before it.
    """

    def __init__(self, stream: Writable, compression: str, library: str) -> None:
        self._stream = stream
        self._compression = compression
        self._compress = compressor(compression)
        self._offset = 0
        self._data_crc = 0  # CRC-32 of the data section so far, for the Data End record
        self._schemas: list[bytes] = []
        self._channels: list[bytes] = []
        self._unwritten = b""  # schema and channel records that go at the head of the next chunk
        self._chunk_indexes: list[bytes] = []
        self._metadata_indexes: list[bytes] = []
        self._counts: dict[int, int] = {}  # channel id -> messages, in order of first message
        self._n_messages = 0
        self._start_time = self._end_time = 0
        self._write(MAGIC + header_record(library))

    def _write(self, data: bytes) -> None:
        self._stream.write(data)
        self._offset += len(data)
        self._data_crc = zlib.crc32(data, self._data_crc)

    def register(self, schema: bytes, channel: bytes) -> None:
        """A Schema record and its Channel record: at the head of the next chunk and in the summary."""
        self._schemas.append(schema)
        self._channels.append(channel)
        self._unwritten += schema + channel

    def add_metadata(self, name: str, metadata: Mapping[str, str]) -> None:
        data = metadata_record(name, metadata)
        offset = self._offset
        self._write(data)
        self._metadata_indexes.append(
            record(OP_METADATA_INDEX, struct.pack("<QQ", offset, len(data)) + string(name)))

    def add_chunk(self, pending: Sequence[Pending]) -> None:
        """Write ``pending`` as one chunk with its message indexes (nothing if it is empty)."""
        if not pending:
            return  # as mcap's writer: registered channels wait for a chunk with messages
        chunk = build_chunk(self._unwritten, pending, self._compression, self._compress)
        start = self._offset
        self._write(chunk.data)
        self._unwritten = b""
        offsets = b"".join(struct.pack("<HQ", k, start + v) for k, v in chunk.index_offsets.items())
        self._chunk_indexes.append(record(
            OP_CHUNK_INDEX,
            struct.pack("<QQQQI", chunk.message_start_time, chunk.message_end_time, start, chunk.chunk_length,
                        len(offsets))
            + offsets + struct.pack("<Q", len(chunk.data) - chunk.chunk_length) + string(chunk.compression)
            + struct.pack("<QQ", chunk.compressed_size, chunk.uncompressed_size),
        ))
        counts = self._counts
        for channel_id, n in chunk.message_counts.items():
            counts[channel_id] = counts.get(channel_id, 0) + n
        if self._n_messages == 0:
            self._start_time = chunk.message_start_time
        self._start_time = min(self._start_time, chunk.message_start_time)
        self._end_time = max(self._end_time, chunk.message_end_time)
        self._n_messages += len(pending)

    def finish(self) -> None:
        """Data End, the summary (schemas, channels, statistics, chunk and metadata indexes, their
        summary offsets) and the footer with the summary's CRC."""
        self._write(record(OP_DATA_END, struct.pack("<I", self._data_crc)))
        summary_start = self._offset
        counts = b"".join(struct.pack("<HQ", k, n) for k, n in self._counts.items())
        statistics = record(OP_STATISTICS, struct.pack(
            "<QHIIIIQQI", self._n_messages, len(self._schemas), len(self._channels), 0,
            len(self._metadata_indexes), len(self._chunk_indexes), self._start_time, self._end_time,
            len(counts)) + counts)
        groups = [(OP_SCHEMA, self._schemas), (OP_CHANNEL, self._channels), (OP_STATISTICS, [statistics]),
                  (OP_CHUNK_INDEX, self._chunk_indexes), (OP_METADATA_INDEX, self._metadata_indexes)]
        summary: list[bytes] = []
        offsets: list[bytes] = []
        at = summary_start
        for opcode, records in groups:
            if records:
                group = b"".join(records)
                summary.append(group)
                offsets.append(record(OP_SUMMARY_OFFSET, struct.pack("<BQQ", opcode, at, len(group))))
                at += len(group)
        # The summary CRC covers the summary, its offsets and the footer up to the CRC field.
        footer_head = _head(OP_FOOTER, 20) + struct.pack("<QQ", summary_start, at)
        body = b"".join(summary) + b"".join(offsets) + footer_head
        end = body + struct.pack("<I", zlib.crc32(body)) + MAGIC
        self._stream.write(end)
        self._offset += len(end)

