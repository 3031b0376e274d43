"""An MCAP file written as the `mcap` package's `Writer` writes one, with messages appended in bulk.

The file's layout and every record but the messages' are the `mcap` package's own (`mcap.records`,
`RecordBuilder`, zstd through `zstandard` as it compresses, the same defaults: chunks of 1 MiB, zstd,
message and chunk and metadata indexes, statistics, summary offsets, chunk and summary CRCs, schemas and
channels repeated in the summary). What differs is how messages get into a chunk: the open chunk is a
numpy buffer that `io.wire.append_record` (one message, from Python) and `io.wire.append_frame` (a
log tick's messages, from compiled code) write Message records into, with their index entries; `mcap`'s
writer takes each message through a few Python calls (~6 µs a message on the reference machine).

`mcap`'s reader reads these files (tests/test_log_fast.py validates their CRCs and indexes with it).
"""

from __future__ import annotations

import zlib
from collections import OrderedDict
from typing import IO

import numpy as np
import zstandard
from mcap.data_stream import RecordBuilder
from mcap.opcode import Opcode
from mcap.records import (
    Channel,
    Chunk,
    ChunkIndex,
    DataEnd,
    Footer,
    Header,
    MessageIndex,
    Metadata,
    MetadataIndex,
    Schema,
    Statistics,
    SummaryOffset,
)
from mcap.writer import MCAP0_MAGIC

from uuvtransport.io.wire import ChunkBuffer, append_record

__all__ = ["McapFile"]

CHUNK_SIZE = 1 << 20  # bytes of records after which a chunk is closed (the mcap writer's default)


class McapFile:
    """One MCAP file on a binary stream (not closed by `finish`).

    Args:
        stream: where the file goes.
        profile, library: the Header record's.
        chunk_size: close a chunk once its records pass this many bytes.
    """

    def __init__(self, stream: IO[bytes], profile: str = "", library: str = "", chunk_size: int = CHUNK_SIZE):
        self._stream = stream
        self._chunk_size = chunk_size
        self._rb = RecordBuilder()
        self._schemas: OrderedDict[int, Schema] = OrderedDict()
        self._channels: OrderedDict[int, Channel] = OrderedDict()
        self._chunk_indexes: list[ChunkIndex] = []
        self._metadata_indexes: list[MetadataIndex] = []
        self._metadata_count = 0
        self._chunk_count = 0
        self._message_count_closed = 0
        self._start_time = -1
        self._end_time = 0
        cap = 2 * chunk_size
        self.chunk = ChunkBuffer(
            data=np.zeros(cap, dtype=np.uint8),
            used=np.zeros(1, dtype=np.int64),
            entries=np.zeros((4096, 3), dtype=np.int64),
            n_index=np.zeros(1, dtype=np.int64),
            counts=np.zeros(64, dtype=np.int64),
            times=np.full(2, -1, dtype=np.int64),
        )
        self._finished = False
        stream.write(MCAP0_MAGIC)
        Header(profile, library).write(self._rb)
        self._flush()

    # --------------------------------------------------------------------------- the data section

    def _flush(self) -> None:
        self._stream.write(self._rb.end())

    def _append_raw(self, data: bytes) -> None:
        """Records made by `mcap` (schemas and channels, as its writer puts them) into the open chunk."""
        self.reserve(len(data), 0)
        cb = self.chunk
        at = int(cb.used[0])
        cb.data[at : at + len(data)] = np.frombuffer(data, dtype=np.uint8)
        cb.used[0] = at + len(data)

    def register_schema(self, name: str, encoding: str, data: bytes) -> int:
        sid = len(self._schemas) + 1
        schema = Schema(id=sid, name=name, encoding=encoding, data=data)
        self._schemas[sid] = schema
        rb = RecordBuilder()
        schema.write(rb)
        self._append_raw(rb.end())
        return sid

    def register_channel(self, topic: str, message_encoding: str, schema_id: int) -> int:
        cid = len(self._channels) + 1
        if cid >= len(self.chunk.counts):
            raise ValueError("too many channels")
        channel = Channel(
            id=cid, topic=topic, message_encoding=message_encoding, schema_id=schema_id, metadata={}
        )
        self._channels[cid] = channel
        rb = RecordBuilder()
        channel.write(rb)
        self._append_raw(rb.end())
        return cid

    def add_metadata(self, name: str, data: dict[str, str]) -> None:
        """A Metadata record, straight into the data section (as `mcap`'s writer puts it)."""
        self._flush()
        offset = self._stream.tell()
        self._metadata_count += 1
        Metadata(name=name, metadata=data).write(self._rb)
        self._metadata_indexes.append(MetadataIndex(offset=offset, length=self._rb.count, name=name))
        self._flush()

    def reserve(self, n_bytes: int, n_messages: int) -> None:
        """Room in the open chunk for n_bytes more of records and n_messages more index entries."""
        cb = self.chunk
        used, n = int(cb.used[0]), int(cb.n_index[0])
        if used + n_bytes <= len(cb.data) and n + n_messages <= len(cb.entries):
            return
        data = cb.data
        if used + n_bytes > len(data):
            data = np.zeros(max(2 * len(data), used + n_bytes), dtype=np.uint8)
            data[:used] = cb.data[:used]
        index = cb.entries
        if n + n_messages > len(index):
            index = np.zeros((max(2 * len(index), n + n_messages), 3), dtype=np.int64)
            index[:n] = cb.entries[:n]
        self.chunk = cb._replace(data=data, entries=index)

    def add_message(self, channel: int, log_time: int, data: bytes) -> None:
        """One message (publish time = log time)."""
        self.reserve(31 + len(data), 1)
        payload = np.frombuffer(data, dtype=np.uint8) if data else np.zeros(0, dtype=np.uint8)
        append_record(self.chunk, channel, log_time, payload, 0)
        self.maybe_close_chunk()

    def maybe_close_chunk(self) -> None:
        if int(self.chunk.used[0]) > self._chunk_size:
            self._close_chunk()

    def _close_chunk(self) -> None:
        cb = self.chunk
        used, n = int(cb.used[0]), int(cb.n_index[0])
        if n == 0:
            return  # a chunk with no message is not written (its schemas and channels stay for the next)
        self._chunk_count += 1
        raw = cb.data[:used].tobytes()
        compressed = zstandard.compress(raw)
        t0, t1 = int(cb.times[0]), int(cb.times[1])
        chunk = Chunk(
            compression="zstd",
            data=compressed,
            message_start_time=t0,
            message_end_time=t1,
            uncompressed_crc=zlib.crc32(raw),
            uncompressed_size=used,
        )
        self._flush()
        start = self._stream.tell()
        chunk.write(self._rb)
        index = ChunkIndex(
            message_start_time=t0,
            message_end_time=t1,
            chunk_start_offset=start,
            chunk_length=self._rb.count,
            message_index_offsets={},
            message_index_length=0,
            compression="zstd",
            compressed_size=len(compressed),
            uncompressed_size=used,
        )
        self._flush()
        index_start = self._stream.tell()
        per_channel: OrderedDict[int, list[tuple[int, int]]] = OrderedDict()
        for ch, lt, off in cb.entries[:n].tolist():
            per_channel.setdefault(ch, []).append((lt, off))
        for ch, records in per_channel.items():
            index.message_index_offsets[ch] = index_start + self._rb.count
            MessageIndex(channel_id=ch, records=records).write(self._rb)
        index.message_index_length = self._rb.count
        self._flush()
        self._chunk_indexes.append(index)
        if self._start_time < 0 or t0 < self._start_time:
            self._start_time = t0
        self._end_time = max(self._end_time, t1)
        cb.used[0] = 0
        cb.n_index[0] = 0
        cb.times[:] = -1

    # ------------------------------------------------------------------------------------ finish

    def counts(self) -> dict[int, int]:
        """Messages per channel id so far."""
        return {cid: int(self.chunk.counts[cid]) for cid in self._channels}

    def finish(self) -> None:
        """Close the open chunk, then the data end, the summary section and the footer (once)."""
        if self._finished:
            return
        self._finished = True
        self._close_chunk()
        DataEnd(0).write(self._rb)
        self._flush()
        summary_start = self._stream.tell()
        sb = RecordBuilder()
        offsets: list[SummaryOffset] = []

        def group(opcode: Opcode, records: list) -> None:
            at = sb.count
            for r in records:
                r.write(sb)
            offsets.append(SummaryOffset(group_opcode=opcode, group_start=summary_start + at,
                                         group_length=sb.count - at))  # fmt: skip

        counts = self.counts()
        stats = Statistics(
            message_count=sum(counts.values()),
            schema_count=len(self._schemas),
            channel_count=len(self._channels),
            attachment_count=0,
            metadata_count=self._metadata_count,
            chunk_count=self._chunk_count,
            message_start_time=max(self._start_time, 0),
            message_end_time=self._end_time,
            channel_message_counts={cid: n for cid, n in counts.items() if n},
        )
        group(Opcode.SCHEMA, list(self._schemas.values()))
        group(Opcode.CHANNEL, list(self._channels.values()))
        group(Opcode.STATISTICS, [stats])
        group(Opcode.CHUNK_INDEX, self._chunk_indexes)
        group(Opcode.ATTACHMENT_INDEX, [])
        group(Opcode.METADATA_INDEX, self._metadata_indexes)
        summary_offset_start = summary_start + sb.count
        for o in offsets:
            o.write(sb)
        summary = sb.end()
        crc = zlib.crc32(summary)
        crc = zlib.crc32(
            np.array([int(Opcode.FOOTER)], dtype="<u1").tobytes()
            + np.array([8 + 8 + 4, summary_start, summary_offset_start], dtype="<u8").tobytes(),
            crc,
        )
        self._stream.write(summary)
        Footer(summary_start=summary_start, summary_offset_start=summary_offset_start, summary_crc=crc).write(
            self._rb
        )
        self._flush()
        self._stream.write(MCAP0_MAGIC)
