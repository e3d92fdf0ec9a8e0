"""What makes a recording a rosbag2 one: ``metadata.yaml``, the channels' offered-QoS text and
the schemas, so that ``ros2 bag info``/``play`` and rosbags open what the recorder writes.

A rosbag2 MCAP recording is a folder holding ``<name>.mcap`` (profile ``ros2``) and
``metadata.yaml`` (bag format version 8, storage ``mcap``). Each type has one schema, encoding
``ros2msg``, whose data is the type's full definition text
(``message_definitions.full_definition``); each topic one channel, encoding ``cdr``, whose
metadata ``offered_qos_profiles`` is rosbag2's YAML list of the publishers' QoS profiles. How
the file is written and walked is ``bag``.
"""
from __future__ import annotations

import dataclasses
import pathlib

import yaml

from .message_definitions import full_definition

__all__ = ["PROFILE", "SCHEMA_ENCODING", "MESSAGE_ENCODING", "QOS_METADATA_KEY", "METADATA_FILE",
           "schema_data", "channel_metadata", "offered_qos_yaml", "write_metadata",
           "read_metadata", "RecordingMetadata"]

PROFILE = "ros2"
SCHEMA_ENCODING = "ros2msg"
MESSAGE_ENCODING = "cdr"
QOS_METADATA_KEY = "offered_qos_profiles"
METADATA_FILE = "metadata.yaml"
_BAG_VERSION = 8
_INFINITE_DURATION = "    sec: 2147483647\n    nsec: 4294967295\n"   # rmw's "infinite"


def schema_data(type_name: str) -> bytes:
    """The data of the ``ros2msg`` schema of ``pkg/msg/Type``: its full definition text."""
    return full_definition(type_name).encode()


def channel_metadata(offered_qos: str) -> dict[str, str]:
    """A channel's metadata: the offered QoS text (empty when not known)."""
    return {QOS_METADATA_KEY: offered_qos}


def offered_qos_yaml(qos) -> str:
    """rosbag2's ``offered_qos_profiles`` text for one profile (an rclpy ``QoSProfile``)."""
    return (f"- history: {int(qos.history)}\n  depth: {qos.depth}\n"
            f"  reliability: {int(qos.reliability)}\n  durability: {int(qos.durability)}\n"
            f"  deadline:\n{_INFINITE_DURATION}  lifespan:\n{_INFINITE_DURATION}"
            f"  liveliness: 1\n  liveliness_lease_duration:\n{_INFINITE_DURATION}"
            "  avoid_ros_namespace_conventions: false\n")


def write_metadata(folder: pathlib.Path, file_name: str, topics, first_ns: int,
                   last_ns: int) -> None:
    """rosbag2's ``metadata.yaml`` (bag format version 8, storage ``mcap``) of one ``.mcap``
    file; ``topics`` have ``name``, ``type``, ``offered_qos`` and ``count``."""
    duration_ns = max(0, last_ns - first_ns)
    count = sum(t.count for t in topics)
    info = {
        "version": _BAG_VERSION,
        "storage_identifier": "mcap",
        "duration": {"nanoseconds": duration_ns},
        "starting_time": {"nanoseconds_since_epoch": first_ns},
        "message_count": count,
        "topics_with_message_count": [
            {"topic_metadata": {"name": t.name, "type": t.type,
                                "serialization_format": MESSAGE_ENCODING,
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
    (pathlib.Path(folder) / METADATA_FILE).write_text(text)


@dataclasses.dataclass(frozen=True)
class RecordingMetadata:
    """What ``metadata.yaml`` says of a recording."""

    starting_time_ns: int
    duration_ns: int
    message_count: int
    topic_types: dict          # topic -> pkg/msg/Type
    topic_counts: dict         # topic -> messages
    files: tuple               # relative paths of the storage files


def read_metadata(folder: pathlib.Path | str) -> RecordingMetadata:
    """``folder/metadata.yaml``.

    Raises
    ------
    ValueError
        No such file (a recording whose writer did not close it), or not rosbag2 metadata.
    """
    path = pathlib.Path(folder) / METADATA_FILE
    try:
        info = yaml.safe_load(path.read_text())["rosbag2_bagfile_information"]
        topics = [(t["topic_metadata"]["name"], t["topic_metadata"]["type"], t["message_count"])
                  for t in info["topics_with_message_count"]]
        return RecordingMetadata(
            int(info["starting_time"]["nanoseconds_since_epoch"]),
            int(info["duration"]["nanoseconds"]), int(info["message_count"]),
            {name: type_name for name, type_name, _ in topics},
            {name: int(count) for name, _, count in topics},
            tuple(info.get("relative_file_paths", ())))
    except FileNotFoundError:
        raise ValueError(f"recording {folder}: no {METADATA_FILE} (not closed?)") from None
    except (yaml.YAMLError, TypeError, KeyError) as err:
        raise ValueError(f"{path}: not rosbag2 metadata ({type(err).__name__}: {err})") from None
