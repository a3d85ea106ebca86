"""A minimal, vectorised MCAP writer for fixed-layout JointState samples.

``mcap.writer.Writer`` serialises message records one Python call at a time (about 5 µs per
message), which caps a 12-joint 1 kHz recording at well under 100 MB/s. Every message of a
sysid topic has a fixed byte layout (:mod:`sysid.dataset.ros2_schemas`), so here one *sample*
(its message record on every topic) is a numpy structured dtype, and a block of samples is
built with a handful of array assignments. The record framing (header, metadata, schema,
channel, message index, chunk index, statistics, summary, footer) uses the ``mcap.records``
classes; only the chunk record is framed by hand, to avoid copying its data. The tests read
the files back with ``mcap``'s indexed reader, its CRC-validating stream reader and
``rosbags``.

Layout choices: schemas and channels are written as top-level records right after the
header, so a truncated file still describes its topics; each chunk holds whole samples and
is followed by its message indexes; the summary repeats schemas and channels and carries
statistics, chunk indexes, the metadata index and summary offsets.
"""

from __future__ import annotations

import struct
import zlib
from collections.abc import Sequence
from dataclasses import dataclass
from typing import IO

import numpy as np
import zstandard
from mcap.data_stream import RecordBuilder
from mcap.opcode import Opcode
from mcap.records import (
    Channel,
    ChunkIndex,
    DataEnd,
    Footer,
    Header,
    McapRecord,
    Metadata,
    MetadataIndex,
    Schema,
    Statistics,
    SummaryOffset,
)

from sysid.dataset.ros2_schemas import JointStateLayout

__all__ = ["MAGIC", "SampleLayout", "sample_layout", "ChunkedMcapWriter"]

MAGIC = b"\x89MCAP0\r\n"
_NS = 1_000_000_000
_MESSAGE_HEAD = struct.Struct("<BQHIQQ")  # opcode, length, channel, sequence, log, publish
_FIELD_SOURCES = ("position", "velocity", "effort")


@dataclass(frozen=True)
class SampleLayout:
    """Byte layout of one sample: one MCAP message record per topic, back to back.

    Attributes:
        channel_ids: MCAP channel id of each topic, in record order.
        sources: per topic, the dataset channel carried in (position, velocity, effort).
        template: the sample's bytes with zero sequence, times and values.
        dtype: structured dtype over ``template``: ``seq``/``log``/``pub`` (<u8 for times,
            <u4 for seq), ``sec``/``nanosec`` and the float64 ``(n,)`` arrays, suffixed by
            the topic index (``log0``, ``position1``, ...).
        record_offsets: offset of each topic's record inside the sample.
    """

    channel_ids: tuple[int, ...]
    sources: tuple[tuple[str | None, ...], ...]
    template: bytes
    dtype: np.dtype
    record_offsets: tuple[int, ...]

    @property
    def size(self) -> int:
        """Bytes per sample."""
        return len(self.template)


def sample_layout(topics: Sequence[tuple[int, JointStateLayout, tuple[str | None, ...]]]) -> SampleLayout:
    """Compose the per-topic JointState layouts into one sample layout.

    Args:
        topics: (channel id, JointState layout, dataset channel per JointState array).

    Returns:
        The sample layout.
    """
    template = bytearray()
    names: list[str] = []
    formats: list[object] = []
    offsets: list[int] = []
    record_offsets = []
    for k, (cid, layout, _) in enumerate(topics):
        base = len(template)
        record_offsets.append(base)
        template += _MESSAGE_HEAD.pack(Opcode.MESSAGE, 22 + layout.size, cid, 0, 0, 0)
        for name, fmt, off in (("seq", "<u4", 11), ("log", "<u8", 15), ("pub", "<u8", 23)):
            names.append(f"{name}{k}")
            formats.append(fmt)
            offsets.append(base + off)
        assert layout.dtype.fields is not None
        for name, (fmt, off) in layout.dtype.fields.items():
            names.append(f"{name}{k}")
            formats.append(fmt)
            offsets.append(base + _MESSAGE_HEAD.size + off)
        template += layout.template
    dtype = np.dtype({"names": names, "formats": formats, "offsets": offsets, "itemsize": len(template)})
    return SampleLayout(
        tuple(t[0] for t in topics), tuple(t[2] for t in topics), bytes(template), dtype, tuple(record_offsets)
    )


def _record(record: McapRecord) -> bytes:
    builder = RecordBuilder()
    record.write(builder)
    return builder.end()


class ChunkedMcapWriter:
    """Write an MCAP file whose chunks hold whole fixed-layout samples.

    Args:
        stream: binary output, positioned at 0; not closed here.
        profile: MCAP profile (``ros2``).
        library: free-form writer identification.
        compression: ``zstd``, ``lz4`` or ``none``.
    """

    def __init__(self, stream: IO[bytes], profile: str, library: str, compression: str) -> None:
        self._stream = stream
        self._offset = 0
        self._compression = "" if compression == "none" else compression
        self._schemas: list[Schema] = []
        self._channels: list[Channel] = []
        self._chunk_indexes: list[ChunkIndex] = []
        self._metadata_indexes: list[MetadataIndex] = []
        self._counts: dict[int, int] = {}
        self._time_range: tuple[int, int] | None = None
        self._blocks: list[bytes] = []
        self._index: dict[int, list[np.ndarray]] = {}
        self._pending = 0
        self._samples = 0
        self._zstd = zstandard.ZstdCompressor(level=1)
        self._write(MAGIC + _record(Header(profile=profile, library=library)))

    @property
    def pending_bytes(self) -> int:
        """Bytes of message records not yet written as a chunk."""
        return self._pending

    def _write(self, data: bytes) -> None:
        self._stream.write(data)
        self._offset += len(data)

    def add_metadata(self, name: str, data: dict[str, str]) -> None:
        """Write a metadata record (string key-value pairs)."""
        raw = _record(Metadata(name=name, metadata=data))
        self._metadata_indexes.append(MetadataIndex(offset=self._offset, length=len(raw), name=name))
        self._write(raw)

    def add_schema(self, name: str, encoding: str, data: bytes) -> int:
        """Write a schema record; return its id."""
        schema = Schema(id=len(self._schemas) + 1, name=name, encoding=encoding, data=data)
        self._schemas.append(schema)
        self._write(_record(schema))
        return schema.id

    def add_channel(self, topic: str, schema_id: int, encoding: str, metadata: dict[str, str]) -> int:
        """Write a channel record; return its id."""
        channel = Channel(
            id=len(self._channels) + 1, topic=topic, message_encoding=encoding, schema_id=schema_id, metadata=metadata
        )
        self._channels.append(channel)
        self._write(_record(channel))
        return channel.id

    def add_samples(self, layout: SampleLayout, stamps: np.ndarray, arrays: dict[str, np.ndarray]) -> None:
        """Queue M samples for the current chunk.

        Args:
            layout: from :func:`sample_layout` over this writer's channels.
            stamps: (M,) int64 increasing times [ns]; header stamp, log and publish time.
            arrays: dataset channel -> (M, n) float64 values named by ``layout.sources``.
        """
        m = len(stamps)
        buf = bytearray(layout.template * m)
        rec = np.frombuffer(buf, dtype=layout.dtype)
        seq = (np.arange(m, dtype=np.int64) + self._samples) % 2**32  # sample index
        self._samples += m
        for k, (cid, sources) in enumerate(zip(layout.channel_ids, layout.sources)):
            rec[f"seq{k}"] = seq
            rec[f"log{k}"] = stamps
            rec[f"pub{k}"] = stamps
            rec[f"sec{k}"] = stamps // _NS
            rec[f"nanosec{k}"] = stamps % _NS
            for field, source in zip(_FIELD_SOURCES, sources):
                if source is not None:
                    rec[f"{field}{k}"] = arrays[source]
            offsets = self._pending + layout.record_offsets[k] + layout.size * np.arange(m, dtype=np.uint64)
            self._index.setdefault(cid, []).append(np.column_stack([stamps.astype(np.uint64), offsets]))
            self._counts[cid] = self._counts.get(cid, 0) + m
        self._queue(buf, stamps)

    def add_messages(self, channel_id: int, stamps: np.ndarray, payloads: np.ndarray) -> None:
        """Queue M messages of one fixed size on a channel for the current chunk.

        Args:
            channel_id: a channel of this writer.
            stamps: (M,) int64 non-decreasing log times [ns].
            payloads: (M, L) uint8 message data.
        """
        m, size = payloads.shape
        if m == 0:
            return
        dtype = np.dtype({"names": ["head", "seq", "log", "pub", "data"],
                          "formats": [("u1", (11,)), "<u4", "<u8", "<u8", ("u1", (size,))],
                          "offsets": [0, 11, 15, 23, 31], "itemsize": 31 + size})
        rec = np.zeros(m, dtype=dtype)
        rec["head"] = np.frombuffer(_MESSAGE_HEAD.pack(Opcode.MESSAGE, 22 + size, channel_id, 0, 0, 0)[:11], np.uint8)
        seen = self._counts.get(channel_id, 0)
        rec["seq"] = (np.arange(m, dtype=np.int64) + seen) % 2**32
        rec["log"] = stamps
        rec["pub"] = stamps
        rec["data"] = payloads
        offsets = self._pending + dtype.itemsize * np.arange(m, dtype=np.uint64)
        self._index.setdefault(channel_id, []).append(np.column_stack([stamps.astype(np.uint64), offsets]))
        self._counts[channel_id] = seen + m
        buf = rec.tobytes()
        self._queue(buf, stamps)

    def _queue(self, buf: bytes, stamps: np.ndarray) -> None:
        """Append encoded messages to the current chunk and widen its time range to their (M,) stamps [ns]."""
        self._blocks.append(buf)
        self._pending += len(buf)
        lo, hi = int(stamps[0]), int(stamps[-1])
        if self._time_range is not None:
            lo, hi = min(lo, self._time_range[0]), max(hi, self._time_range[1])
        self._time_range = (lo, hi)

    def _compress(self, data: bytes) -> bytes:
        if self._compression == "zstd":
            # Level 1: on float64 sensor data it compresses as well as the default level 3
            # (measured ratio 0.53 on noise, 0.19 on smooth signals) at about 5x the speed.
            return self._zstd.compress(data)
        if self._compression == "lz4":
            import lz4.frame  # an mcap dependency; imported only when chosen

            return lz4.frame.compress(data)
        return data

    def flush(self) -> None:
        """Write the queued samples as one chunk plus its message indexes; flush the stream."""
        if self._blocks:
            data = b"".join(self._blocks)
            pairs = {cid: np.concatenate(parts) for cid, parts in self._index.items()}
            start = int(min(p[0, 0] for p in pairs.values()))
            end = int(max(p[-1, 0] for p in pairs.values()))
            compressed = self._compress(data)
            # The Chunk record of mcap.records.Chunk.write, framed here to avoid two copies
            # of the (large) chunk data.
            name = self._compression.encode()
            head = struct.pack("<QQQI", start, end, len(data), zlib.crc32(data))
            head += struct.pack("<I", len(name)) + name + struct.pack("<Q", len(compressed))
            chunk_len = 9 + len(head) + len(compressed)
            chunk_start = self._offset
            index_offsets, index_raw = {}, bytearray()
            for cid, pair in pairs.items():
                index_offsets[cid] = chunk_start + chunk_len + len(index_raw)
                body = pair.astype("<u8").tobytes()
                index_raw += struct.pack("<BQHI", Opcode.MESSAGE_INDEX, 6 + len(body), cid, len(body)) + body
            self._write(struct.pack("<BQ", Opcode.CHUNK, chunk_len - 9) + head)
            self._write(compressed)
            self._write(bytes(index_raw))
            self._chunk_indexes.append(
                ChunkIndex(
                    message_start_time=start,
                    message_end_time=end,
                    chunk_start_offset=chunk_start,
                    chunk_length=chunk_len,
                    message_index_offsets=index_offsets,
                    message_index_length=len(index_raw),
                    compression=self._compression,
                    compressed_size=len(compressed),
                    uncompressed_size=len(data),
                )
            )
            self._blocks, self._index, self._pending = [], {}, 0
        self._stream.flush()

    def finish(self) -> None:
        """Write the last chunk, the data end, the summary and the footer; flush."""
        self.flush()
        self._write(_record(DataEnd(data_section_crc=0)))
        summary_start = self._offset
        summary = bytearray()
        groups: list[SummaryOffset] = []
        lo, hi = self._time_range or (0, 0)
        statistics = Statistics(
            attachment_count=0,
            channel_count=len(self._channels),
            channel_message_counts=dict(self._counts),
            chunk_count=len(self._chunk_indexes),
            message_count=sum(self._counts.values()),
            message_end_time=hi,
            message_start_time=lo,
            metadata_count=len(self._metadata_indexes),
            schema_count=len(self._schemas),
        )
        for opcode, records in (
            (Opcode.SCHEMA, self._schemas),
            (Opcode.CHANNEL, self._channels),
            (Opcode.STATISTICS, [statistics]),
            (Opcode.CHUNK_INDEX, self._chunk_indexes),
            (Opcode.METADATA_INDEX, self._metadata_indexes),
        ):
            if records:
                raw = b"".join(_record(r) for r in records)
                start = summary_start + len(summary)
                groups.append(SummaryOffset(group_opcode=opcode, group_start=start, group_length=len(raw)))
                summary += raw
        offsets_start = summary_start + len(summary)
        summary += b"".join(_record(g) for g in groups)
        crc = zlib.crc32(struct.pack("<BQQQ", Opcode.FOOTER, 20, summary_start, offsets_start), zlib.crc32(summary))
        footer = Footer(summary_start=summary_start, summary_offset_start=offsets_start, summary_crc=crc)
        self._write(bytes(summary) + _record(footer) + MAGIC)
        self._stream.flush()
