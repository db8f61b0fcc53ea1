"""The run log's own MCAP writer (recording/_mcapformat.py) read back by the mcap library, record by record:
messages, statistics, chunk indexes, message indexes, CRCs, and the same records as mcap's own writer."""

from __future__ import annotations

import io
import struct
import zlib
from collections import Counter
from pathlib import Path
from typing import Any

import lz4.frame
import pytest
import zstandard
from mcap.data_stream import ReadDataStream
from mcap.reader import NonSeekingReader, make_reader
from mcap.records import Channel, Chunk, DataEnd, Message, MessageIndex, Metadata, Schema
from mcap.stream_reader import CRCValidationError, StreamReader, breakup_chunk
from mcap.writer import CompressionType, Writer

from rpsdt_cosim.recording import RunRecorder

COMPRESSIONS = ["zstd", "lz4", "none"]
Kept = tuple[str, int, int, bytes]  # topic, log time, sequence, data
EVERY_N = {"/decimated": 3}


def _record_run(path: Path, compression: Any) -> list[Kept]:
    """Six channels (one declared mid-run), interleaved sim and lab clocks, decimation, raw bytes.

    Returns every message kept, in the order written, with the sequence the file must carry.
    """
    kept: list[Kept] = []
    offered: Counter[str] = Counter()

    def tee(channel: Any, log_time: int, data: bytes) -> None:
        kept.append((channel.topic, log_time, offered[channel.topic] * EVERY_N.get(channel.topic, 1), data))
        offered[channel.topic] += 1

    rec = RunRecorder(path, {"scenario": "format"}, chunk_bytes=1500, compression=compression)
    rec.tee = tee
    with rec:
        rec.add_channel("/plate", json_schema={"type": "object", "properties": {"z": {"type": "number"}}})
        rec.add_channel("/decimated", every_n=3)
        rec.add_channel("/lab", clock="lab")
        rec.add_encoded_channel("/scene", "foxglove.SceneUpdate", "protobuf", b"\x0a\x03abc", "protobuf")
        for i in range(1200):
            rec.write("/plate", i * 10_000, {"t": i * 1e-5, "z": 0.205 - 1e-6 * i})
            rec.write("/decimated", i * 10_000, {"i": i})
            if i % 7 == 0:  # the lab clock runs ahead of the simulation's: times not in order within a chunk
                rec.write("/lab", 5_000_000 + 3_000 * i, {"cycle": i})
            if i % 50 == 0:
                rec.write_encoded("/scene", i * 10_000, bytes(range(i % 200)))
            if i == 600:
                rec.write("/late", i * 10_000 - 1, {"late": True})
    return kept


def _decompress(chunk: Chunk) -> bytes:
    if chunk.compression == "zstd":
        return bytes(zstandard.decompress(chunk.data, chunk.uncompressed_size))
    if chunk.compression == "lz4":
        return bytes(lz4.frame.decompress(chunk.data))
    assert chunk.compression == ""
    return chunk.data


def _record_at(data: bytes, offset: int, opcode: int) -> tuple[bytes, int]:
    """The content of the record at ``offset`` (checked to be ``opcode``) and the record's length."""
    assert data[offset] == opcode
    (length,) = struct.unpack_from("<Q", data, offset + 1)
    return data[offset + 9 : offset + 9 + length], 9 + length


def _stream(content: bytes) -> ReadDataStream:
    return ReadDataStream(io.BytesIO(content))


def _messages(path: Path) -> list[Kept]:
    with open(path, "rb") as f:
        reader = make_reader(f)
        return [(c.topic, m.log_time, m.sequence, m.data) for _, c, m in reader.iter_messages(log_time_order=False)]


@pytest.mark.parametrize("compression", COMPRESSIONS)
def test_file_reads_back_record_by_record(tmp_path: Path, compression: str) -> None:
    path = tmp_path / "run.mcap"
    kept = _record_run(path, compression)
    data = path.read_bytes()
    got = _messages(path)
    assert got[:-1] == kept and got[-1][0] == "/run/status" and len(kept) > 1700
    with open(path, "rb") as f:  # the linear reader, checking each chunk's CRC and the data section's
        linear = [(c.topic, m.log_time, m.sequence, m.data)
                  for _, c, m in NonSeekingReader(f, validate_crcs=True).iter_messages(log_time_order=False)]
    assert linear == got
    with open(path, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        assert summary is not None and summary.statistics is not None
        assert all(m.publish_time == m.log_time for _, _, m in reader.iter_messages())
    stats = summary.statistics
    ids = {c.topic: c.id for c in summary.channels.values()}
    times = [t for _, t, _, _ in got]
    assert (stats.message_count, stats.message_start_time, stats.message_end_time) == (len(got), min(times), max(times))
    assert stats.channel_message_counts == Counter(ids[topic] for topic, *_ in got)
    assert (stats.schema_count, stats.channel_count, stats.metadata_count, stats.attachment_count) == (6, 6, 2, 0)
    assert stats.chunk_count == len(summary.chunk_indexes) > 20

    # The summary's schemas and channels are those the chunks carry, each written once.
    with open(path, "rb") as f:
        records = list(StreamReader(f).records)
    records = records[: next(i for i, r in enumerate(records) if isinstance(r, DataEnd))]  # the data section
    assert {r.id: r for r in records if isinstance(r, Schema)} == summary.schemas
    assert {r.id: r for r in records if isinstance(r, Channel)} == summary.channels
    assert sum(isinstance(r, Channel) for r in records) == 6
    assert [m.name for m in records if isinstance(m, Metadata)] == ["rpsdt.run", "rpsdt.status"]
    for index in summary.metadata_indexes:
        content, length = _record_at(data, index.offset, 0x0C)
        assert length == index.length and Metadata.read(_stream(content)).name == index.name

    # Each chunk index points at its chunk, and each message index entry at its message.
    in_chunks: list[tuple[int, int, int, bytes]] = []
    end_of_previous = 0
    for ci in summary.chunk_indexes:
        assert ci.chunk_start_offset >= end_of_previous
        content, length = _record_at(data, ci.chunk_start_offset, 0x06)
        chunk = Chunk.read(_stream(content))
        assert length == ci.chunk_length and ci.compression == chunk.compression
        assert ci.compression == {"none": ""}.get(compression, compression)
        assert (ci.compressed_size, ci.uncompressed_size) == (len(chunk.data), chunk.uncompressed_size)
        raw = _decompress(chunk)
        assert len(raw) == chunk.uncompressed_size and zlib.crc32(raw) == chunk.uncompressed_crc
        messages = [r for r in breakup_chunk(chunk, validate_crc=True) if isinstance(r, Message)]
        chunk_times = [m.log_time for m in messages]
        assert (ci.message_start_time, ci.message_end_time) == (min(chunk_times), max(chunk_times))
        assert (chunk.message_start_time, chunk.message_end_time) == (min(chunk_times), max(chunk_times))
        in_chunks += [(m.channel_id, m.log_time, m.sequence, m.data) for m in messages]
        at = ci.chunk_start_offset + ci.chunk_length  # the message indexes follow the chunk, back to back
        indexed = Counter[int]()
        for channel_id, offset in ci.message_index_offsets.items():
            assert offset == at
            content, length = _record_at(data, offset, 0x07)
            index = MessageIndex.read(_stream(content))
            assert index.channel_id == channel_id
            for log_time, message_offset in index.records:
                body, _ = _record_at(raw, message_offset, 0x05)
                message_channel, _, message_time = struct.unpack_from("<HIQ", body)
                assert (message_channel, message_time) == (channel_id, log_time)
            indexed[channel_id] += len(index.records)
            at += length
        assert at == ci.chunk_start_offset + ci.chunk_length + ci.message_index_length
        assert indexed == Counter(m.channel_id for m in messages)
        end_of_previous = at
    topic = {c.id: c.topic for c in summary.channels.values()}
    assert [(topic[c], t, s, d) for c, t, s, d in in_chunks] == got

    # Reads by topic and time window, which go through the chunk and message indexes.
    for name, start, end in (("/lab", 6_000_000, 7_000_000), ("/scene", 0, 4_000_000), ("/late", 0, 2**63)):
        with open(path, "rb") as f:
            window = make_reader(f).iter_messages(topics=[name], starting_at=start, ending_before=end)
            found = sorted((c.topic, m.log_time, m.sequence, m.data) for _, c, m in window)
        expected = sorted(k for k in got if k[0] == name and start <= k[1] < end)
        assert found == expected and expected


@pytest.mark.parametrize("compression", COMPRESSIONS)
def test_same_records_as_mcaps_own_writer(tmp_path: Path, compression: str) -> None:
    """mcap's writer, given the same calls (same chunks, registrations, metadata), writes the same records."""
    path = tmp_path / "run.mcap"
    _record_run(path, compression)
    reference = io.BytesIO()
    kind = {"zstd": CompressionType.ZSTD, "lz4": CompressionType.LZ4, "none": CompressionType.NONE}[compression]
    writer = Writer(reference, chunk_size=2**62, compression=kind, enable_data_crcs=True)
    with open(path, "rb") as f:
        ours = list(StreamReader(f, emit_chunks=True).records)
    header = ours[0]
    writer.start(profile=header.profile, library=header.library)  # type: ignore[attr-defined]
    for r in ours[1:]:
        if isinstance(r, Metadata):
            writer.add_metadata(r.name, r.metadata)
        elif isinstance(r, Chunk):
            for inner in breakup_chunk(r):
                if isinstance(inner, Schema):
                    assert writer.register_schema(inner.name, inner.encoding, inner.data) == inner.id
                elif isinstance(inner, Channel):
                    assert writer.register_channel(inner.topic, inner.message_encoding, inner.schema_id,
                                                   inner.metadata) == inner.id
                elif isinstance(inner, Message):
                    writer.add_message(inner.channel_id, inner.log_time, inner.data, inner.publish_time,
                                       inner.sequence)
            writer.flush()
        elif isinstance(r, DataEnd):
            break
    writer.finish()
    theirs = list(StreamReader(io.BytesIO(reference.getvalue()), emit_chunks=True).records)
    data_end = next(i for i, r in enumerate(ours) if isinstance(r, DataEnd))
    assert ours[: data_end + 1] == theirs[: data_end + 1]  # the data section, chunk bytes and data CRC included
    with open(path, "rb") as f:
        mine = make_reader(f).get_summary()
    other = make_reader(io.BytesIO(reference.getvalue())).get_summary()
    assert mine is not None and other is not None
    assert mine.statistics == other.statistics and mine.chunk_indexes == other.chunk_indexes
    assert (mine.schemas, mine.channels, mine.metadata_indexes) == (other.schemas, other.channels,
                                                                   other.metadata_indexes)


def test_crcs_verify_and_catch_a_changed_byte(tmp_path: Path) -> None:
    path = tmp_path / "run.mcap"
    _record_run(path, "none")
    data = path.read_bytes()
    footer, length = _record_at(data, len(data) - 8 - 29, 0x02)
    summary_start, summary_offset_start, summary_crc = struct.unpack("<QQI", footer)
    assert length == 29 and summary_start < summary_offset_start < len(data) - 37
    # The summary CRC: from the summary's start through the footer's summary_offset_start field.
    assert summary_crc == zlib.crc32(data[summary_start : len(data) - 8 - 4]) != 0
    data_end, _ = _record_at(data, summary_start - 13, 0x0F)  # Data End ends the data section
    assert struct.unpack("<I", data_end)[0] == zlib.crc32(data[: summary_start - 13]) != 0

    def read(blob: bytes) -> int:
        return sum(1 for _ in NonSeekingReader(io.BytesIO(blob), validate_crcs=True).iter_messages())

    assert read(data) == len(_messages(path))
    in_chunk = data.index(b'"z":0.2049')  # a message's data in an uncompressed chunk: the chunk CRC fails
    with pytest.raises(CRCValidationError, match="Chunk"):
        read(data[:in_chunk] + b"Z" + data[in_chunk + 1 :])
    in_metadata = data.index(b"format")  # outside any chunk: only the data-section CRC sees it
    with pytest.raises(CRCValidationError, match="DataEnd"):
        read(data[:in_metadata] + b"F" + data[in_metadata + 1 :])


def test_salvaged_file_keeps_valid_chunks(tmp_path: Path) -> None:
    """The salvage path's chunk (built by the same code) passes mcap's CRC checks."""
    path = tmp_path / "run.mcap"
    rec = RunRecorder(path, {}, chunk_bytes=1024, compression="lz4")
    for i in range(500):
        rec.write("/substructure/plate", i * 10_000, {"t": i * 1e-5, "i": i})
    rec._dirty = True  # as after an interrupted commit: close() ends the file by hand
    rec.close("interrupted")
    with open(path, "rb") as f:
        assert make_reader(f).get_summary() is None  # salvage writes no summary, as before
    with open(path, "rb") as f:
        reader = NonSeekingReader(f, validate_crcs=True)
        got = [(c.topic, m.sequence) for _, c, m in reader.iter_messages(log_time_order=False)]
    assert got == [("/substructure/plate", i) for i in range(500)] + [("/run/status", 0)]
