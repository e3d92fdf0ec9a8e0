"""The ``recorder`` node: subscribes to serialized messages and writes a rosbag2-style MCAP.

Messages are placed in the recording at their header stamp (simulation time); an unstamped
one, and the recorder's own diagnostics, at the simulation time reached so far, so the recorder
needs no ``/clock`` subscription of its own (``use_sim_time``).

Parameters: ``output_dir`` (the recording folder, created), ``topics`` and ``types`` (the
topics to record with their types, subscribed at start-up), ``discover`` (also record topics
that appear later, looked for every 0.5 s). Messages are taken as raw CDR bytes and written
unchanged, so what is received is what is written. On Ctrl-C/SIGTERM it takes what is still
queued, then closes the file (summary, footer, ``metadata.yaml``) and says how many blocks of
each axis it holds against the number its rig reported published.

It answers ``~/endpoints_matched`` (``nanopos_common.matching``), so that a rig told to wait
for it by name (``wait_for_readers``, ``nanopos launch --wait-for``) starts only once it has
matched every publisher of the run; with ``discover`` it first subscribes to the topics asked
about.
"""
from __future__ import annotations

import time

from diagnostic_msgs.msg import DiagnosticArray
from rclpy.node import Node
from rclpy.serialization import deserialize_message

from nanopos_common.diagnostics import diagnostic_array
from nanopos_common.entry import make_executor, run_node, stop_requested
from nanopos_common.matching import serve_endpoints_matched
from nanopos_common.params import declare_schema
from nanopos_common.qos import DEFAULT, qos_for_topic
from nanopos_common.schema import Parameter
from nanopos_common.stamps import stamp_from_ns

from .bag import BagWriter
from .message_types import message_class
from .rosbag2_format import offered_qos_yaml

__all__ = ["Recorder", "main", "RECORDER_PARAMETERS"]


RECORDER_PARAMETERS = (   # all fixed at start-up: the recording is opened once
    Parameter("output_dir", "", "recording folder to create (must not exist or be empty)",
              read_only=True),
    Parameter("topics", [""], "fully qualified topics to record", read_only=True),
    Parameter("types", [""], "their types, pkg/msg/Type, same order as topics",
              read_only=True),
    Parameter("discover", False, "also record topics that appear later", read_only=True),
)
_IGNORED = {"/rosout", "/parameter_events"}
DISCOVER_PERIOD_S = 0.5      # how often ``discover`` looks for new topics (wall time)
DIAGNOSTICS_PERIOD_S = 1.0   # how often the counts go out on /diagnostics (wall time)


def _validate(values):
    """The recorder's parameters checked against ``RECORDER_PARAMETERS``, then its rules."""
    from nanopos_common.checks import check_values, fail

    v = check_values(RECORDER_PARAMETERS, values, "recorder")
    if not v["output_dir"]:
        fail("recorder", "output_dir", v["output_dir"], "must name a folder")
    if len(v["topics"]) != len(v["types"]):
        fail("recorder", "types", v["types"],
             f"needs one type per topic ({len(v['topics'])} topics)")
    for index, type_name in enumerate(v["types"], start=1):
        if len(type_name.split("/")) != 3 or type_name.split("/")[1] != "msg":
            fail("recorder", "types", type_name, "must be pkg/msg/Type", index=index)
        try:
            message_class(type_name)
        except ValueError as err:
            fail("recorder", "types", type_name, str(err), index=index)
    return v


class Recorder(Node):
    def __init__(self, executor=None, **node_options):
        """``executor``: the one ``close()`` spins to take what is still queued (a container's,
        shared with the nodes composed with the recorder; by default its own).
        ``node_options``: rclpy ``Node`` keyword arguments (a container's node-local ROS
        arguments)."""
        super().__init__("recorder", **node_options)
        values = declare_schema(self, RECORDER_PARAMETERS, _validate,
                                read_only=[p.name for p in RECORDER_PARAMETERS])
        self.bag = BagWriter(values["output_dir"])
        self.discover = values["discover"]
        self.diagnostics_pub = self.create_publisher(DiagnosticArray, "/diagnostics", DEFAULT)
        self._recorded = {}
        self.rig_blocks: dict[str, int] = {}    # namespace -> blocks its rig reported published
        for topic, type_name in zip(values["topics"], values["types"]):
            self._record(topic, type_name)
        if self.discover:
            self.create_timer(DISCOVER_PERIOD_S, self._discover)
        serve_endpoints_matched(self, self._discover if self.discover else None)
        self.create_timer(DIAGNOSTICS_PERIOD_S, self._publish_diagnostics)
        self.executor_ = make_executor() if executor is None else executor
        self.executor_.add_node(self)
        self.get_logger().info(f"recording {len(self._recorded)} topics to {self.bag.path}")

    def _record(self, topic: str, type_name: str):
        if topic in self._recorded or topic in _IGNORED:
            return
        qos = qos_for_topic(topic)
        self.bag.add_topic(topic, type_name, offered_qos_yaml(qos))

        def on_message(data: bytes, topic=topic):
            # an unstamped message is placed at the simulation time reached so far
            self.bag.write(topic, data, self.bag.last_log_time_ns)

        if topic.endswith("/diagnostics") and topic != "/diagnostics":
            def on_message(data: bytes, topic=topic, write=on_message):
                write(data)
                self._note_rig_counts(data)

        self._recorded[topic] = self.create_subscription(
            message_class(type_name), topic, on_message, qos, raw=True)

    def _note_rig_counts(self, data: bytes):
        """The blocks a rig reports published, from its diagnostics (an axis's estimator and
        controller share the topic: theirs are not decoded)."""
        if b"/rig\x00" not in data:
            return
        for status in deserialize_message(data, DiagnosticArray).status:
            if status.name.endswith("/rig"):
                values = {kv.key: kv.value for kv in status.values}
                if "blocks_published" in values:
                    self.rig_blocks[status.name[:-len("/rig")] or "/"] = \
                        int(values["blocks_published"])

    def _discover(self, wanted=None):
        """Record the topics that appeared (``wanted``: only these, asked for by a rig)."""
        for topic, types in self.get_topic_names_and_types():
            if wanted is not None and topic not in wanted:
                continue
            if topic not in self._recorded and topic not in _IGNORED and len(types) == 1:
                self._record(topic, types[0])

    def held_blocks(self) -> list[str]:
        """Per axis: the blocks recorded against those its rig reported published."""
        lines = []
        for namespace, published in sorted(self.rig_blocks.items()):
            info = self.bag.topics.get(f"{namespace.rstrip('/')}/sensor")
            held = info.count if info is not None else 0
            lines.append(f"{namespace}: {held} of the {published} blocks the rig published"
                         + ("" if held == published else " (INCOMPLETE)"))
        return lines

    def _publish_diagnostics(self):
        counts = {t.name: t.count for t in self.bag.topics.values()}
        self.diagnostics_pub.publish(diagnostic_array(
            stamp_from_ns(self.bag.last_log_time_ns), "recorder",
            {"messages_written": self.bag.message_count, **counts}, message=str(self.bag.path)))

    def spin(self):
        while not stop_requested():
            self.executor_.spin_once(timeout_sec=0.1)

    def close(self):
        """Take what is still queued (until 0.3 s pass with nothing new), then finish the file."""
        quiet_since = time.monotonic()
        written = self.bag.message_count
        while time.monotonic() - quiet_since < 0.3:
            self.executor_.spin_once(timeout_sec=0.05)
            if self.bag.message_count != written:
                written = self.bag.message_count
                quiet_since = time.monotonic()
        self.bag.close()
        held = self.held_blocks()
        self.get_logger().info(f"recording closed: {written} messages in {self.bag.path}"
                               + ("; " + "; ".join(held) if held else ""))


def main(args=None):
    raise SystemExit(run_node(Recorder, args))


if __name__ == "__main__":
    main()
