"""``nanopos replay RUN``: re-publish a recording with its timing, as ``ros2 bag play`` does.

Messages go out in file order at their recorded ``log_time`` spacing divided by ``rate``
(recordings are stamped in simulation time, so ``--rate 1`` replays the experiment at the
speed it would have run on hardware). ``--clock`` publishes ``/clock`` from the recording's
times (the recorded ``/clock`` is then not replayed), so nodes with ``use_sim_time`` follow it.
``--lockstep PEER`` paces by a live peer instead of the clock: after each ``sensor`` block it
waits until that peer has answered the block, as the rig does, so a fresh estimator fed a
recorded run reproduces the recorded estimates exactly. A recording cut short is replayed as
far as it goes, and the replay says so.

The recording is walked by ``bag.BagReader`` (raw CDR bytes, published unchanged); a sensor
block's number comes from ``recording.sensor_block_number``, without decoding the message.
"""
from __future__ import annotations

import dataclasses
import sys
import time

import rclpy
from rclpy.duration import Duration
from rclpy.node import Node
from rosgraph_msgs.msg import Clock

from nanopos_common.qos import DEFAULT, qos_for_topic
from nanopos_common.stamps import stamp_from_ns

from .bag import BagReader, resolve_recording
from .message_types import message_class
from .recording import sensor_block_number

__all__ = ["ReplayOptions", "replay", "parse_remap", "LOCKSTEP_ANSWERS"]

# A lockstep peer and the topic (relative to the axis namespace) and type of its answers.
LOCKSTEP_ANSWERS = {"estimator": ("estimate", "nanopos_interfaces/msg/ParameterEstimate"),
                    "supervisor": ("mode", "nanopos_interfaces/msg/SupervisorMode")}


@dataclasses.dataclass(frozen=True)
class ReplayOptions:
    rate: float = 1.0
    clock: bool = False
    loop: bool = False
    topics: tuple[str, ...] = ()          # empty: all
    remap: tuple[tuple[str, str], ...] = ()
    start_offset_s: float = 0.0
    lockstep: tuple[str, ...] = ()
    lockstep_timeout_s: float = 10.0
    wait_for_subscribers_s: float = 5.0

    def __post_init__(self):
        if not self.rate > 0:
            raise ValueError(f"--rate must be > 0, got {self.rate!r}")
        if self.start_offset_s < 0:
            raise ValueError(f"--start-offset must be >= 0, got {self.start_offset_s!r}")
        for peer in self.lockstep:
            if peer not in LOCKSTEP_ANSWERS:
                raise ValueError(f"--lockstep takes peers among {', '.join(LOCKSTEP_ANSWERS)}, "
                                 f"got {peer!r}")


def parse_remap(text: str) -> tuple[str, str]:
    old, sep, new = text.partition(":=")
    if not sep or not old or not new:
        raise ValueError(f"--remap takes old:=new, got {text!r}")
    return old, new


class _Replayer(Node):
    def __init__(self, options: ReplayOptions):
        super().__init__("replayer", start_parameter_services=False)
        self.options = options
        self.publishers_: dict[str, object] = {}
        self.clock_pub = self.create_publisher(Clock, "/clock", DEFAULT) if options.clock else None
        self.answered: dict[str, int] = {}

    def publisher(self, topic: str, type_name: str):
        if topic not in self.publishers_:
            self.publishers_[topic] = self.create_publisher(message_class(type_name), topic,
                                                            qos_for_topic(topic))
        return self.publishers_[topic]

    def watch(self, namespace: str, peer: str):
        leaf, type_name = LOCKSTEP_ANSWERS[peer]
        topic = f"{namespace}/{leaf}"
        key = f"{namespace}/{peer}"
        self.answered[key] = -1

        def on_answer(msg, key=key):
            self.answered[key] = max(self.answered[key], msg.block)

        self.create_subscription(message_class(type_name), topic, on_answer, qos_for_topic(topic))

    def wait_answer(self, namespace: str, block: int) -> bool:
        deadline = time.monotonic() + self.options.lockstep_timeout_s
        keys = [f"{namespace}/{peer}" for peer in self.options.lockstep]
        while any(self.answered[k] < block for k in keys):
            if time.monotonic() > deadline:
                return False
            rclpy.spin_once(self, timeout_sec=0.001)
        return True


def replay(recording, options: ReplayOptions = ReplayOptions(), out=sys.stdout) -> int:
    """Replay ``recording`` (a run folder, a recording folder or a .mcap file); the number of
    messages published."""
    reader = BagReader(resolve_recording(recording))   # a bad path fails before any node
    remap = dict(options.remap)
    wanted = set(options.topics) if options.topics else None
    node = _Replayer(options)
    published = 0
    try:
        namespaces = set()
        first_pass = list(reader.messages(decode=False))
        if not first_pass:
            raise ValueError(f"recording {reader.path}: no messages")
        if not reader.complete:
            print(f"replay: {reader.problem}; replaying what was recovered", file=out)
        t0 = first_pass[0][2] + int(options.start_offset_s * 1e9)
        items = [m for m in first_pass if m[2] >= t0 and (wanted is None or m[0] in wanted)
                 and not (options.clock and m[0] == "/clock")]
        for topic, type_name, _, _ in items:
            node.publisher(remap.get(topic, topic), type_name)
            if topic.endswith("/sensor"):
                namespaces.add(topic.rsplit("/", 1)[0])
        for namespace in namespaces:
            for peer in options.lockstep:
                node.watch(namespace, peer)
        _wait_for_subscribers(node, options.wait_for_subscribers_s)
        print(f"replaying {len(items)} messages from {reader.path}", file=out, flush=True)
        while True:
            start_wall = time.monotonic()
            last_report = start_wall
            for topic, type_name, log_ns, raw in items:
                if not options.lockstep:
                    due = start_wall + (log_ns - t0) / 1e9 / options.rate
                    while (delay := due - time.monotonic()) > 0:
                        rclpy.spin_once(node, timeout_sec=min(delay, 0.05))
                if node.clock_pub is not None:
                    node.clock_pub.publish(Clock(clock=stamp_from_ns(log_ns)))
                node.publishers_[remap.get(topic, topic)].publish(raw)
                published += 1
                if options.lockstep and topic.endswith("/sensor"):
                    if not node.wait_answer(topic.rsplit("/", 1)[0], sensor_block_number(raw)):
                        print(f"replay: no answer from {', '.join(options.lockstep)} within "
                              f"{options.lockstep_timeout_s:g} s; going on", file=out)
                if time.monotonic() - last_report > 2.0:
                    print(f"  replayed {published} messages, t = {(log_ns - t0) / 1e9:.3f} s",
                          file=out, flush=True)
                    last_report = time.monotonic()
            if not options.loop:
                break
        _flush(node)
    finally:
        node.destroy_node()
    print(f"replay finished: {published} messages", file=out)
    return published


def _wait_for_subscribers(node: _Replayer, timeout_s: float) -> None:
    """Give the readers of the sensor blocks that are already starting a chance to match before
    the first message (no wait when no sensor block is replayed)."""
    deadline = time.monotonic() + timeout_s
    sensor = [p for t, p in node.publishers_.items() if t.endswith("/sensor")]
    while sensor and time.monotonic() < deadline:
        if all(p.get_subscription_count() > 0 for p in sensor):
            return
        rclpy.spin_once(node, timeout_sec=0.05)


def _flush(node: _Replayer) -> None:
    for publisher in node.publishers_.values():
        publisher.wait_for_all_acked(Duration(seconds=5.0))
