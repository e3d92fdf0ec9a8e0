"""Recordings: rosbag2-style MCAP folders, written and read without rosbag2.

A recording is a folder holding ``<name>.mcap`` and ``metadata.yaml``. The MCAP file has one
``ros2msg`` schema per type (the full definition text, ``msgdefs.full_definition``), one ``cdr``
channel per topic with its QoS in the channel metadata (``offered_qos_profiles``, as rosbag2
writes it), and uncompressed chunks with message indexes and a summary. Chunks are written and
flushed as they fill, so a recording whose writer was killed is readable up to its last complete
chunk; ``metadata.yaml`` is written when the recording is closed.
"""
from __future__ import annotations

import dataclasses
import pathlib
import struct
import time

import yaml
from mcap.exceptions import McapError
from mcap.records import Channel, Message, Schema
from mcap.stream_reader import StreamReader
from mcap.writer import CompressionType, Writer
from mcap_ros2.decoder import DecoderFactory

from .msgdefs import full_definition, starts_with_stamp

__all__ = ["BagWriter", "TopicInfo", "header_stamp_ns", "write_metadata", "mcap_path",
           "resolve_recording", "BagReader"]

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
        self._writer = Writer(self._file, chunk_size=_CHUNK_BYTES,
                              compression=CompressionType.NONE)
        self._writer.start(profile="ros2", library="nanopos")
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
                name=type_name, encoding="ros2msg",
                data=full_definition(type_name).encode())
        channel_id = self._writer.register_channel(
            topic=name, message_encoding="cdr", schema_id=self._schemas[type_name],
            metadata={"offered_qos_profiles": offered_qos})
        info = TopicInfo(name, type_name, offered_qos, channel_id, starts_with_stamp(type_name))
        self.topics[name] = info
        return info

    def write(self, topic: str, data: bytes, receive_time_ns: int) -> None:
        info = self.topics[topic]
        log_ns = header_stamp_ns(data) if info.stamped and len(data) >= 12 else receive_time_ns
        self._writer.add_message(info.channel_id, log_time=log_ns, data=data,
                                 publish_time=log_ns, sequence=info.count)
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


def write_metadata(folder: pathlib.Path, file_name: str, topics, first_ns: int,
                   last_ns: int) -> None:
    """rosbag2's ``metadata.yaml`` (bag format version 8, storage ``mcap``)."""
    duration_ns = max(0, last_ns - first_ns)
    count = sum(t.count for t in topics)
    info = {
        "version": 8,
        "storage_identifier": "mcap",
        "duration": {"nanoseconds": duration_ns},
        "starting_time": {"nanoseconds_since_epoch": first_ns},
        "message_count": count,
        "topics_with_message_count": [
            {"topic_metadata": {"name": t.name, "type": t.type, "serialization_format": "cdr",
                                "offered_qos_profiles": t.offered_qos,
                                "type_description_hash": ""},
             "message_count": t.count} for t in topics],
        "compression_format": "",
        "compression_mode": "",
        "relative_file_paths": [file_name],
        "files": [{"path": file_name, "starting_time": {"nanoseconds_since_epoch": first_ns},
                   "duration": {"nanoseconds": duration_ns}, "message_count": count}],
        "custom_data": {},
        "ros_distro": "jazzy",
    }
    text = yaml.safe_dump({"rosbag2_bagfile_information": info}, sort_keys=False)
    (pathlib.Path(folder) / "metadata.yaml").write_text(text)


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


class BagReader:
    """Reads a recording in file order, decoding with ``mcap_ros2``; a file cut short (no
    summary, a torn last chunk) is read up to its last complete record and ``complete`` is
    then False, with ``problem`` saying what ended the read."""

    def __init__(self, recording: pathlib.Path | str):
        self.path = mcap_path(recording)
        self.complete = True
        self.problem = ""
        self.count = 0

    def messages(self, topics=None, *, decode: bool = True):
        """``(topic, type, log_time_ns, message)`` for each message in file order (raw CDR
        bytes when ``decode`` is False)."""
        wanted = None if topics is None else set(topics)
        schemas, channels, decoders = {}, {}, {}
        factory = DecoderFactory()
        with open(self.path, "rb") as stream:
            try:
                for record in StreamReader(stream, skip_magic=False).records:
                    if isinstance(record, Schema):
                        schemas[record.id] = record
                    elif isinstance(record, Channel):
                        channels[record.id] = record
                    elif isinstance(record, Message):
                        channel = channels[record.channel_id]
                        if wanted is not None and channel.topic not in wanted:
                            continue
                        schema = schemas[channel.schema_id]
                        payload = record.data
                        if decode:
                            if channel.id not in decoders:
                                decoders[channel.id] = factory.decoder_for(
                                    channel.message_encoding, schema)
                            payload = decoders[channel.id](record.data)
                        self.count += 1
                        yield channel.topic, schema.name, record.log_time, payload
            except (McapError, EOFError, struct.error, KeyError) as err:
                self.complete = False
                self.problem = (f"recording ends early after {self.count} messages "
                                f"({type(err).__name__}: a torn last chunk or no summary)")
