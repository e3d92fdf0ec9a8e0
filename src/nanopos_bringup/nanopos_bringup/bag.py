"""Recordings: rosbag2-style MCAP folders, written and walked without rosbag2.

A recording is a folder holding ``<name>.mcap`` and ``metadata.yaml`` (what makes it rosbag2's
is ``rosbag2_format``). :class:`BagWriter` writes uncompressed chunks with message indexes and
a summary, flushed as they fill, so that a recording whose writer was killed is readable up to
its last complete message; ``metadata.yaml`` is written when the recording is closed.

:class:`BagReader` is the one walk over an MCAP file: every other reader (``recording``, the
summary, the report, replay, identify) goes through it. It parses the records with ``struct``
(uncompressed chunks in place; zstd and lz4 chunks decompressed; its cost: docs/performance.md)
and stops at the first torn record, saying so.
"""
from __future__ import annotations

import dataclasses
import io
import pathlib
import struct
import time
from typing import NamedTuple

from mcap.data_stream import ReadDataStream
from mcap.exceptions import McapError
from mcap.opcode import Opcode
from mcap.records import Channel, Schema
from mcap_ros2.decoder import DecoderFactory

from .mcap_writer import MCAP_MAGIC, McapWriter
from .message_definitions import starts_with_stamp
from .rosbag2_format import (
    MESSAGE_ENCODING,
    PROFILE,
    SCHEMA_ENCODING,
    channel_metadata,
    schema_data,
    write_metadata,
)

__all__ = ["BagWriter", "TopicInfo", "header_stamp_ns", "mcap_path", "resolve_recording",
           "MCAP_MAGIC", "RecordedChannel", "BagReader"]

_CHUNK_BYTES = 64 * 1024


@dataclasses.dataclass
class TopicInfo:
    name: str
    type: str          # pkg/msg/Type
    offered_qos: str   # rosbag2's YAML list of QoS profiles
    channel_id: int
    stamped: bool
    count: int = 0


def header_stamp_ns(data: bytes) -> int:
    """The time stamp at CDR bytes 4..12 (after the encapsulation header), in nanoseconds."""
    sec, nanosec = struct.unpack_from("<iI", data, 4)
    return sec * 1_000_000_000 + nanosec


class BagWriter:
    """Writes serialized (CDR) messages to ``folder/<folder name>.mcap``.

    ``log_time`` of a message is its header stamp when its type starts with one (the simulation
    time the message refers to), else the time the caller passes (the receive time).
    """

    def __init__(self, folder: pathlib.Path | str):
        self.folder = pathlib.Path(folder)
        if self.folder.exists() and any(self.folder.iterdir()):
            raise ValueError(f"recording folder {self.folder} exists and is not empty")
        self.folder.mkdir(parents=True, exist_ok=True)
        self.path = self.folder / f"{self.folder.name}.mcap"
        self._file = open(self.path, "wb")
        self._writer = McapWriter(self._file, chunk_bytes=_CHUNK_BYTES)
        self._writer.start(profile=PROFILE, library="nanopos")
        self._schemas: dict[str, int] = {}
        self.topics: dict[str, TopicInfo] = {}
        self._first_ns: int | None = None
        self._last_ns = 0
        self._last_flush = time.monotonic()
        self.closed = False

    def add_topic(self, name: str, type_name: str, offered_qos: str = "") -> TopicInfo:
        if name in self.topics:
            return self.topics[name]
        if type_name not in self._schemas:
            self._schemas[type_name] = self._writer.register_schema(
                name=type_name, encoding=SCHEMA_ENCODING, data=schema_data(type_name))
        channel_id = self._writer.register_channel(
            topic=name, message_encoding=MESSAGE_ENCODING, schema_id=self._schemas[type_name],
            metadata=channel_metadata(offered_qos))
        info = TopicInfo(name, type_name, offered_qos, channel_id, starts_with_stamp(type_name))
        self.topics[name] = info
        return info

    def write(self, topic: str, data: bytes, receive_time_ns: int) -> None:
        info = self.topics[topic]
        log_ns = header_stamp_ns(data) if info.stamped and len(data) >= 12 else receive_time_ns
        self._writer.add_message(info.channel_id, log_ns, data, log_ns, info.count)
        info.count += 1
        self._first_ns = log_ns if self._first_ns is None else min(self._first_ns, log_ns)
        self._last_ns = max(self._last_ns, log_ns)
        now = time.monotonic()
        if now - self._last_flush > 0.5:
            self._file.flush()
            self._last_flush = now

    @property
    def last_log_time_ns(self) -> int:
        """The latest ``log_time`` written so far (0 before the first message): the simulation
        time the recording has reached."""
        return self._last_ns

    @property
    def message_count(self) -> int:
        return sum(t.count for t in self.topics.values())

    def close(self) -> None:
        """Finish the MCAP file (summary, footer) and write ``metadata.yaml``."""
        if self.closed:
            return
        self._writer.finish()
        self._file.close()
        self.closed = True
        write_metadata(self.folder, self.path.name, list(self.topics.values()),
                       self._first_ns or 0, self._last_ns)


def mcap_path(recording: pathlib.Path | str) -> pathlib.Path:
    """The ``.mcap`` file of a recording given as its folder or as the file itself."""
    path = pathlib.Path(recording)
    if path.is_dir():
        files = sorted(path.glob("*.mcap"))
        if not files:
            raise ValueError(f"recording {path}: no .mcap file in the folder")
        return files[0]
    if not path.is_file():
        raise ValueError(f"recording {path}: no such file or folder")
    return path


def resolve_recording(path: pathlib.Path | str) -> pathlib.Path:
    """The recording that ``path`` names, in any of the forms the commands take: a run folder
    (``launch --record DIR``: its recording is ``DIR/bag``), a recording folder (a ``.mcap``
    file, with its ``metadata.yaml`` once closed: ``record -o DIR``) or a ``.mcap`` file.

    Returns
    -------
    pathlib.Path
        The recording folder, or the ``.mcap`` file when that is what ``path`` is.

    Raises
    ------
    ValueError
        With a one-line reason naming ``path``: no such path, or a folder with neither a
        ``.mcap`` file nor a ``bag/`` folder holding one.
    """
    path = pathlib.Path(path)
    if path.is_file():
        return path
    if not path.is_dir():
        raise ValueError(f"recording {path}: no such file or folder")
    if any(path.glob("*.mcap")):
        return path
    bag = path / "bag"
    if bag.is_dir():
        if not any(bag.glob("*.mcap")):
            raise ValueError(f"recording {bag}: no .mcap file in the folder")
        return bag
    raise ValueError(f"recording {path}: no .mcap file in the folder, nor a bag/ folder "
                     "holding one")


_RECORD_HEAD = struct.Struct("<BQ")           # opcode, content length
_MESSAGE_HEAD = struct.Struct("<HIQQ")        # channel id, sequence, log time, publish time
_CHUNK_HEAD = struct.Struct("<QQQII")         # start/end time, size, crc, compression length
_MESSAGE, _CHUNK = int(Opcode.MESSAGE), int(Opcode.CHUNK)
_SCHEMA, _CHANNEL, _FOOTER = int(Opcode.SCHEMA), int(Opcode.CHANNEL), int(Opcode.FOOTER)


class RecordedChannel(NamedTuple):
    """A channel of a recording: its topic, type (the schema's name) and schema record."""

    id: int
    topic: str
    type: str
    message_encoding: str
    schema: Schema | None
    metadata: dict


class _Torn(Exception):
    """The file ends inside a record, or a record does not parse."""


def _decompress(compression: str, data, size: int) -> bytes:
    if compression == "zstd":
        import zstandard
        return zstandard.decompress(bytes(data), size)
    if compression == "lz4":
        import lz4.frame
        return lz4.frame.decompress(bytes(data))
    raise _Torn(f"unsupported chunk compression {compression!r}")


class BagReader:
    """Walks a recording in file order; a file cut short (no summary, a torn last chunk) is
    read up to its last complete message and ``complete`` is then False, with ``problem``
    saying what ended the read.

    ``raw()`` gives each message's :class:`RecordedChannel`, log time and CDR bytes (a
    ``memoryview`` into its chunk); ``messages()`` the topic, type, log time and the message
    decoded by ``mcap_ros2`` (or its bytes). ``count`` is the number of messages given so far.
    """

    def __init__(self, recording: pathlib.Path | str):
        self.path = mcap_path(recording)
        self.complete = True
        self.problem = ""
        self.count = 0
        self.channels: dict[int, RecordedChannel] = {}
        self._schemas: dict[int, Schema] = {}

    def raw(self, topics=None):
        """``(channel, log_time_ns, data)`` for each message in file order, ``data`` its CDR
        bytes as a ``memoryview``; only the messages of ``topics`` when given."""
        wanted = None if topics is None else set(topics)
        self.complete, self.problem = True, ""
        try:
            with open(self.path, "rb") as stream:
                if stream.read(len(MCAP_MAGIC)) != MCAP_MAGIC:
                    raise _Torn("no MCAP magic")
                while True:
                    head = stream.read(_RECORD_HEAD.size)
                    if len(head) < _RECORD_HEAD.size:
                        raise _Torn("no footer" if not head else "torn record")
                    opcode, length = _RECORD_HEAD.unpack(head)
                    content = memoryview(stream.read(length))
                    torn = len(content) < length
                    if opcode == _CHUNK:
                        yield from self._chunk(content, wanted, torn)
                    elif torn:
                        raise _Torn("torn record")
                    elif opcode == _MESSAGE:
                        yield from self._records(memoryview(head + content), wanted)
                    elif opcode in (_SCHEMA, _CHANNEL):
                        self._definition(opcode, content)
                    elif opcode == _FOOTER:
                        if stream.read(len(MCAP_MAGIC)) != MCAP_MAGIC:
                            raise _Torn("no closing magic")
                        return
        except (_Torn, McapError, EOFError, struct.error, KeyError, ValueError) as err:
            reason = str(err) if isinstance(err, _Torn) else type(err).__name__
            self.complete = False
            self.problem = (f"recording ends early after {self.count} messages ({reason}: a torn "
                            "last chunk or no summary)")

    def messages(self, topics=None, *, decode: bool = True):
        """``(topic, type, log_time_ns, message)`` for each message in file order, the message
        decoded by ``mcap_ros2`` (its CDR bytes when ``decode`` is False)."""
        decoders, factory = {}, DecoderFactory()
        records = self.raw(topics)
        for channel, log_ns, data in records:
            payload = bytes(data)
            if decode:
                if channel.id not in decoders:
                    decoders[channel.id] = factory.decoder_for(channel.message_encoding,
                                                               channel.schema)
                try:
                    payload = decoders[channel.id](payload)
                except (struct.error, ValueError, IndexError, UnicodeDecodeError) as err:
                    self.count -= 1
                    self.complete = False
                    self.problem = (f"recording ends early after {self.count} messages "
                                    f"({type(err).__name__}: a message that does not decode)")
                    records.close()
                    return
            yield channel.topic, channel.type, log_ns, payload

    def _chunk(self, content: memoryview, wanted, torn: bool):
        """The messages of a chunk record; of a torn one, those it holds whole."""
        if len(content) < _CHUNK_HEAD.size:
            raise _Torn("torn chunk")
        *_, size, _, compression_length = _CHUNK_HEAD.unpack_from(content)
        at = _CHUNK_HEAD.size
        compression = str(content[at:at + compression_length], "utf-8")
        at += compression_length
        if len(content) < at + 8:
            raise _Torn("torn chunk")
        (records_length,) = struct.unpack_from("<Q", content, at)
        records = content[at + 8:at + 8 + records_length]
        if compression:
            if torn:
                raise _Torn("torn compressed chunk")
            records = memoryview(_decompress(compression, records, size))
        yield from self._records(records, wanted)
        if torn:
            raise _Torn("torn chunk")

    def _records(self, buffer: memoryview, wanted):
        """The messages among the whole records in ``buffer`` (a chunk's records); schemas
        and channels taken in."""
        pos, end = 0, len(buffer)
        channels, head, message = self.channels, _RECORD_HEAD.size, _MESSAGE_HEAD
        while pos + head <= end:
            opcode, length = _RECORD_HEAD.unpack_from(buffer, pos)
            start, pos = pos + head, pos + head + length
            if pos > end:
                return
            if opcode == _MESSAGE:
                channel_id, _, log_ns, _ = message.unpack_from(buffer, start)
                channel = channels[channel_id]
                if wanted is None or channel.topic in wanted:
                    self.count += 1
                    yield channel, log_ns, buffer[start + message.size:pos]
            elif opcode in (_SCHEMA, _CHANNEL):
                self._definition(opcode, buffer[start:pos])

    def _definition(self, opcode: int, content: memoryview) -> None:
        stream = ReadDataStream(io.BytesIO(bytes(content)))
        if opcode == _SCHEMA:
            schema = Schema.read(stream)
            self._schemas[schema.id] = schema
            return
        channel = Channel.read(stream)
        schema = self._schemas.get(channel.schema_id)
        self.channels[channel.id] = RecordedChannel(
            channel.id, channel.topic, schema.name if schema else "", channel.message_encoding,
            schema, dict(channel.metadata))
