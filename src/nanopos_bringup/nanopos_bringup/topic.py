"""``nanopos topic list | info | echo | hz``: the ROS 2 topic tools, on rclpy.

They behave like ``ros2 topic``: ``echo`` adapts its QoS to the publishers it finds (transient
local when they all offer it, so that latched topics print their last value) and prints YAML
documents separated by ``---``; ``hz`` prints the receive rate over a sliding window and, for
stamped messages, the rate in simulation time. ``list`` answers once the graph has stopped
changing (``graph.wait_for_graph``), not after a fixed wait. Message handling (``messages``,
numpy) is imported only by the commands that receive messages.
"""
from __future__ import annotations

import csv
import sys
import time

import rclpy
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from nanopos_common.stamps import seconds

from .graph import DISCOVERY_CAP_S, tool_node, wait_for_graph

__all__ = ["list_topics", "topic_info", "topic_types", "echo", "hz"]


def _discover(node: Node, cap_s: float = DISCOVERY_CAP_S) -> dict[str, list[str]]:
    """Every topic and its types, once the graph has settled (at most ``cap_s``)."""
    wait_for_graph(node, cap_s=cap_s)
    return dict(node.get_topic_names_and_types())


def topic_types(node: Node, topics, cap_s: float = DISCOVERY_CAP_S) -> dict[str, str]:
    """The type of each of ``topics``, waiting up to ``cap_s`` for them all to appear.

    Raises
    ------
    ValueError
        Naming the first topic that did not appear.
    """
    deadline = time.monotonic() + cap_s
    while True:
        found = dict(node.get_topic_names_and_types())
        missing = [t for t in topics if not found.get(t)]
        if not missing:
            return {t: found[t][0] for t in topics}
        if time.monotonic() > deadline:
            raise ValueError(f"topic {missing[0]} is not published (yet)")
        rclpy.spin_once(node, timeout_sec=0.05)


def _topic_type(node: Node, topic: str, wait_s: float) -> str:
    deadline = time.monotonic() + wait_s
    while True:
        types = dict(node.get_topic_names_and_types()).get(topic)
        if types:
            return types[0]
        if time.monotonic() > deadline:
            raise ValueError(f"topic {topic} does not appear to be published yet")
        rclpy.spin_once(node, timeout_sec=0.05)


def _matching_qos(node: Node, topic: str) -> QoSProfile:
    infos = node.get_publishers_info_by_topic(topic)
    reliable = all(i.qos_profile.reliability == ReliabilityPolicy.RELIABLE for i in infos)
    latched = bool(infos) and all(
        i.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL for i in infos)
    # deep enough that bursts (a realtime rig catching up) are counted, not dropped
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000,
                      reliability=ReliabilityPolicy.RELIABLE if reliable
                      else ReliabilityPolicy.BEST_EFFORT,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL if latched
                      else DurabilityPolicy.VOLATILE)


def list_topics(show_types: bool = False, out=sys.stdout) -> int:
    node = tool_node("nanopos_topic_list")
    try:
        for topic, types in sorted(_discover(node).items()):
            print(f"{topic} [{', '.join(types)}]" if show_types else topic, file=out)
    finally:
        node.destroy_node()
    return 0


def topic_info(topic: str, verbose: bool = False, out=sys.stdout) -> int:
    node = tool_node("nanopos_topic_info")
    try:
        try:
            types = [_topic_type(node, topic, wait_s=5.0)]
        except ValueError:
            print(f"Unknown topic '{topic}'", file=sys.stderr)
            return 1
        wait_for_graph(node)   # let every endpoint of the topic show up
        publishers = node.get_publishers_info_by_topic(topic)
        subscribers = node.get_subscriptions_info_by_topic(topic)
        print(f"Type: {', '.join(types)}", file=out)
        print(f"Publisher count: {len(publishers)}", file=out)
        print(f"Subscription count: {len(subscribers)}", file=out)
        if verbose:
            for label, infos in (("Publisher", publishers), ("Subscription", subscribers)):
                for info in infos:
                    q = info.qos_profile
                    print(f"  {label}: {info.node_namespace.rstrip('/')}/{info.node_name}  "
                          f"reliability {q.reliability.name}, durability {q.durability.name}, "
                          f"depth {q.depth}", file=out)
    finally:
        node.destroy_node()
    return 0


def echo(topic: str, *, once: bool = False, field: str | None = None, no_arr: bool = False,
         as_csv: bool = False, count: int = 0, wait_s: float = 5.0, out=sys.stdout) -> int:
    from .message_types import message_class
    from .message_views import flatten, select_field, summarise_arrays, to_plain, to_yaml

    node = tool_node("nanopos_topic_echo")
    received = 0
    writer = csv.writer(out) if as_csv else None
    header_written = False

    def on_message(msg):
        nonlocal received, header_written
        plain = to_plain(msg)
        if field:
            plain = select_field(plain, field)
        if no_arr:
            plain = summarise_arrays(plain)
        if writer is not None:
            row = flatten(plain) if isinstance(plain, (dict, list)) else {field or "value": plain}
            if not header_written:
                writer.writerow(list(row))
                header_written = True
            writer.writerow(list(row.values()))
        else:
            print(to_yaml(plain), file=out)
            print("---", file=out)
        out.flush()
        received += 1

    try:
        type_name = _topic_type(node, topic, wait_s)
        node.create_subscription(message_class(type_name), topic, on_message,
                                 _matching_qos(node, topic))
        limit = 1 if once else count
        while rclpy.ok() and (limit == 0 or received < limit):
            rclpy.spin_once(node, timeout_sec=0.1)
    except ValueError as err:
        print(f"error: {err}", file=sys.stderr)
        return 1
    finally:
        node.destroy_node()
    return 0


def hz(topic: str, *, window: int = 1000, duration_s: float = 0.0, wait_s: float = 5.0,
       out=sys.stdout) -> int:
    """Print the average rate every second (and at the end when ``duration_s`` is given)."""
    from .message_types import message_class

    node = tool_node("nanopos_topic_hz")
    wall, sim = [], []

    def on_message(msg):
        wall.append(time.monotonic())
        stamp = getattr(getattr(msg, "header", None), "stamp", None) or getattr(msg, "clock", None)
        if stamp is not None:
            sim.append(seconds(stamp))
        del wall[:-window], sim[:-window]

    def report():
        if len(wall) < 2:
            print("no new messages", file=out)
            return
        span = wall[-1] - wall[0]
        rate = (len(wall) - 1) / span if span > 0 else float("inf")
        line = f"average rate: {rate:.3f} Hz (wall)"
        if len(sim) >= 2 and sim[-1] > sim[0]:
            line += f", {(len(sim) - 1) / (sim[-1] - sim[0]):.3f} Hz (sim time)"
        print(f"{line}\n\twindow: {len(wall)}", file=out)
        out.flush()

    try:
        type_name = _topic_type(node, topic, wait_s)
        node.create_subscription(message_class(type_name), topic, on_message,
                                 _matching_qos(node, topic))
        start = last = time.monotonic()
        while rclpy.ok() and (duration_s == 0 or time.monotonic() - start < duration_s):
            rclpy.spin_once(node, timeout_sec=0.05)
            if time.monotonic() - last >= 1.0:
                report()
                last = time.monotonic()
        report()
    except ValueError as err:
        print(f"error: {err}", file=sys.stderr)
        return 1
    finally:
        node.destroy_node()
    return 0
