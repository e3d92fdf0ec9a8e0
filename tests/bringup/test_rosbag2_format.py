"""rosbag2's format as the recorder writes it (``nanopos_bringup.rosbag2_format``): the offered
QoS text of a profile, ``metadata.yaml`` written on close and read back, the schema and channel
metadata of a recording. That ``ros2 bag``-compatible readers open the result is
``tests/graph/test_launch_recording.py`` (rosbags)."""
import pytest

pytest.importorskip("rclpy")

import yaml  # noqa: E402  (after the skip above)
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy  # noqa: E402

from nanopos_bringup.bag import BagReader, BagWriter  # noqa: E402
from nanopos_bringup.message_definitions import full_definition  # noqa: E402
from nanopos_bringup.rosbag2_format import (  # noqa: E402
    offered_qos_yaml,
    read_metadata,
)

INFINITE = "    sec: 2147483647\n    nsec: 4294967295\n"


def test_offered_qos_text_is_rosbag2s():
    qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=7,
                     reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)
    text = offered_qos_yaml(qos)
    assert text == ("- history: 1\n  depth: 7\n  reliability: 1\n  durability: 1\n"
                    f"  deadline:\n{INFINITE}  lifespan:\n{INFINITE}  liveliness: 1\n"
                    f"  liveliness_lease_duration:\n{INFINITE}"
                    "  avoid_ros_namespace_conventions: false\n")
    (profile,) = yaml.safe_load(text)
    assert profile["depth"] == 7 and profile["deadline"]["sec"] == 2147483647


def test_metadata_written_on_close_reads_back(tmp_path):
    writer = BagWriter(tmp_path / "bag")
    writer.add_topic("/a", "std_msgs/msg/String", offered_qos_yaml(QoSProfile(depth=3)))
    writer.add_topic("/b", "std_msgs/msg/String")
    from rclpy.serialization import serialize_message
    from std_msgs.msg import String
    for k in range(5):
        writer.write("/a" if k % 2 else "/b", serialize_message(String(data=str(k))),
                     1_000 + 10 * k)
    with pytest.raises(ValueError, match="no metadata.yaml"):
        read_metadata(tmp_path / "bag")
    writer.close()
    metadata = read_metadata(tmp_path / "bag")
    assert (metadata.starting_time_ns, metadata.duration_ns, metadata.message_count) == (
        1_000, 40, 5)
    assert metadata.topic_counts == {"/a": 2, "/b": 3}
    assert metadata.topic_types == {"/a": "std_msgs/msg/String", "/b": "std_msgs/msg/String"}
    assert metadata.files == ("bag.mcap",)
    reader = BagReader(tmp_path / "bag")
    assert [t for t, *_ in reader.messages(decode=False)] == ["/b", "/a", "/b", "/a", "/b"]
    channels = {c.topic: c for c in reader.channels.values()}
    assert channels["/a"].metadata["offered_qos_profiles"].startswith("- history: 1\n  depth: 3")
    assert channels["/b"].schema.encoding == "ros2msg"
    assert channels["/b"].schema.data.decode() == full_definition("std_msgs/msg/String")


def test_metadata_that_is_not_rosbag2s_is_refused(tmp_path):
    (tmp_path / "metadata.yaml").write_text("just: text\n")
    with pytest.raises(ValueError, match="not rosbag2 metadata"):
        read_metadata(tmp_path)
