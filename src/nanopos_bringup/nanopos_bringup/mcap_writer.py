"""An MCAP writer whose cost per message is one ``struct`` pack and two appends.

The recorder writes every message of a run, two to three a block, in the graph's lockstep
wait. ``mcap.writer.Writer`` took about 6 us a message (a record object, its statistics and
its chunk's message index updated field by field); this writer packs the Message record's
head in one call into the open chunk and appends ``(log_time, offset)`` to the channel's
index (``scripts/bench_mcap_writer.py``, docs/performance.md). The file it writes has the layout
``mcap.writer.Writer`` gives with ``CompressionType.NONE`` and its default indexes:

- magic, Header;
- the data section: uncompressed Chunks, each followed by one MessageIndex per channel that
  has messages in it; Schema and Channel records go into the chunk open when they are
  registered, so that a reader of a file cut short knows every channel it meets;
- DataEnd, then the summary: every Schema and Channel again, Statistics, one ChunkIndex per
  chunk, and the SummaryOffsets of those groups and of the (empty) attachment and metadata
  index groups; Footer (with the summary's CRC), magic.

Byte for byte it is the file ``mcap.writer.Writer`` writes for the same calls
(``tests/bringup/test_mcap_writer.py``).

A chunk is written when it passes ``chunk_bytes``, and on ``finish``. The cold records are
encoded by ``mcap.records``; the Message record is packed here (MCAP specification: opcode
0x05, then channel id u16, sequence u32, log time u64, publish time u64, data).
"""
from __future__ import annotations

import struct
import zlib
from collections import defaultdict
from typing import BinaryIO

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
    Schema,
    Statistics,
    SummaryOffset,
)

__all__ = ["McapWriter", "MCAP_MAGIC"]

MCAP_MAGIC = b"\x89MCAP0\r\n"
_MESSAGE = int(Opcode.MESSAGE)
_MESSAGE_RECORD_HEAD = struct.Struct("<BQHIQQ")   # opcode, length, channel, sequence, times
_MESSAGE_FIXED_BYTES = _MESSAGE_RECORD_HEAD.size - 9   # the content before the data
_FOOTER_HEAD = struct.Struct("<BQQQ")     # opcode, length, summary start, summary offset start
_FOOTER_CONTENT_BYTES = 8 + 8 + 4


def _encoded(*records) -> bytes:
    """The records' bytes, encoded by ``mcap.records``."""
    builder = RecordBuilder()
    for record in records:
        record.write(builder)
    return builder.end()


class McapWriter:
    """Writes an uncompressed, chunked, indexed MCAP file to ``stream`` (which it does not
    close). Call ``start`` first and ``finish`` last."""

    def __init__(self, stream: BinaryIO, chunk_bytes: int):
        self._stream = stream
        self._chunk_bytes = chunk_bytes
        self._schemas: dict[int, Schema] = {}
        self._channels: dict[int, Channel] = {}
        self._chunk_indexes: list[ChunkIndex] = []
        self._channel_counts: dict[int, int] = defaultdict(int)
        self._message_count = 0
        self._start_ns = self._end_ns = 0
        self._open_chunk()

    def _open_chunk(self) -> None:
        self._chunk = bytearray()
        self._chunk_messages = 0
        self._chunk_start_ns = self._chunk_end_ns = 0
        self._index: dict[int, list[tuple[int, int]]] = {}

    def _write_records(self, *records) -> None:
        self._stream.write(_encoded(*records))

    def start(self, profile: str, library: str) -> None:
        self._stream.write(MCAP_MAGIC)
        self._write_records(Header(profile=profile, library=library))

    def register_schema(self, name: str, encoding: str, data: bytes) -> int:
        schema = Schema(id=len(self._schemas) + 1, name=name, encoding=encoding, data=data)
        self._schemas[schema.id] = schema
        self._add_to_chunk(schema)
        return schema.id

    def register_channel(self, topic: str, message_encoding: str, schema_id: int,
                         metadata: dict[str, str]) -> int:
        channel = Channel(id=len(self._channels) + 1, topic=topic,
                          message_encoding=message_encoding, schema_id=schema_id,
                          metadata=metadata)
        self._channels[channel.id] = channel
        self._add_to_chunk(channel)
        return channel.id

    def _add_to_chunk(self, record) -> None:
        self._chunk += _encoded(record)

    def add_message(self, channel_id: int, log_time_ns: int, data: bytes, publish_time_ns: int,
                    sequence: int) -> None:
        chunk = self._chunk
        offset = len(chunk)
        chunk += _MESSAGE_RECORD_HEAD.pack(_MESSAGE, _MESSAGE_FIXED_BYTES + len(data),
                                           channel_id, sequence, log_time_ns, publish_time_ns)
        chunk += data
        index = self._index.get(channel_id)
        if index is None:
            index = self._index[channel_id] = []
        index.append((log_time_ns, offset))
        if self._chunk_messages == 0:
            self._chunk_start_ns = self._chunk_end_ns = log_time_ns
        elif log_time_ns < self._chunk_start_ns:
            self._chunk_start_ns = log_time_ns
        elif log_time_ns > self._chunk_end_ns:
            self._chunk_end_ns = log_time_ns
        self._chunk_messages += 1
        if len(chunk) > self._chunk_bytes:
            self._write_chunk()

    def _write_chunk(self) -> None:
        """The open chunk and its message indexes, if it holds a message (a chunk of schemas
        and channels alone stays open: they are in the summary either way)."""
        if self._chunk_messages == 0:
            return
        data = bytes(self._chunk)
        chunk = Chunk(message_start_time=self._chunk_start_ns,
                      message_end_time=self._chunk_end_ns, uncompressed_size=len(data),
                      uncompressed_crc=zlib.crc32(data), compression="", data=data)
        chunk_record = _encoded(chunk)
        chunk_offset = self._stream.tell()
        builder = RecordBuilder()
        index_offsets = {}
        for channel_id, records in self._index.items():
            index_offsets[channel_id] = chunk_offset + len(chunk_record) + builder.count
            self._channel_counts[channel_id] += len(records)
            MessageIndex(channel_id=channel_id, records=records).write(builder)
        indexes = builder.end()
        self._stream.write(chunk_record)
        self._stream.write(indexes)
        self._chunk_indexes.append(ChunkIndex(
            message_start_time=chunk.message_start_time,
            message_end_time=chunk.message_end_time, chunk_start_offset=chunk_offset,
            chunk_length=len(chunk_record), message_index_offsets=index_offsets,
            message_index_length=len(indexes), compression="", compressed_size=len(data),
            uncompressed_size=len(data)))
        if self._message_count == 0:
            self._start_ns, self._end_ns = chunk.message_start_time, chunk.message_end_time
        else:
            self._start_ns = min(self._start_ns, chunk.message_start_time)
            self._end_ns = max(self._end_ns, chunk.message_end_time)
        self._message_count += self._chunk_messages
        self._open_chunk()

    def finish(self) -> None:
        """The last chunk, DataEnd, the summary and the footer."""
        self._write_chunk()
        self._write_records(DataEnd(data_section_crc=0))
        summary_start = self._stream.tell()
        groups = (
            (Opcode.SCHEMA, list(self._schemas.values())),
            (Opcode.CHANNEL, list(self._channels.values())),
            (Opcode.STATISTICS, [Statistics(
                message_count=self._message_count, schema_count=len(self._schemas),
                channel_count=len(self._channels), attachment_count=0, metadata_count=0,
                chunk_count=len(self._chunk_indexes), message_start_time=self._start_ns,
                message_end_time=self._end_ns,
                channel_message_counts=dict(self._channel_counts))]),
            (Opcode.CHUNK_INDEX, self._chunk_indexes),
            (Opcode.ATTACHMENT_INDEX, []),
            (Opcode.METADATA_INDEX, []),
        )
        builder = RecordBuilder()
        offsets = []
        for opcode, records in groups:
            group_start = builder.count
            for record in records:
                record.write(builder)
            offsets.append(SummaryOffset(group_opcode=opcode,
                                         group_start=summary_start + group_start,
                                         group_length=builder.count - group_start))
        summary_offset_start = summary_start + builder.count
        for offset in offsets:
            offset.write(builder)
        summary = builder.end()
        crc = zlib.crc32(_FOOTER_HEAD.pack(Opcode.FOOTER, _FOOTER_CONTENT_BYTES, summary_start,
                                           summary_offset_start), zlib.crc32(summary))
        self._stream.write(summary)
        self._write_records(Footer(summary_start=summary_start,
                                   summary_offset_start=summary_offset_start,
                                   summary_crc=crc))
        self._stream.write(MCAP_MAGIC)
