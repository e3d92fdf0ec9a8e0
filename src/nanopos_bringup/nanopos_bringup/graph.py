"""``nanopos node list`` and ``nanopos param get | set``: the ROS 2 graph tools, on rclpy.

A tool's node joins the graph as a new DDS participant and learns of the others through
discovery, which has no "done" signal. :func:`wait_for_graph` waits until what the node sees
has stopped changing for a quiet time (:data:`QUIET_S`), or for a cap when it sees nothing
else at all (:data:`DISCOVERY_CAP_S`), so that a live graph answers as soon as it has been
seen rather than after a fixed sleep.

Discovery of a peer can take up to one of the peer's announcement periods (3 s by default):
Fast DDS 2.14 sends a participant's first announcement before it listens, so a peer's
immediate reply can be lost, and the new participant then hears of that peer only at the
peer's next periodic announcement. The cap covers that period; a list made while one peer of
several is still unheard of comes back without it.
"""
from __future__ import annotations

import sys
import time

import rclpy
import yaml
from rcl_interfaces.msg import ParameterType
from rcl_interfaces.srv import GetParameters, SetParameters
from rclpy.node import Node
from rclpy.parameter import Parameter, parameter_value_to_python

__all__ = ["list_nodes", "get_parameter", "set_parameter", "tool_node", "graph_snapshot",
           "wait_for_graph", "QUIET_S", "DISCOVERY_CAP_S"]

QUIET_S = 0.3            # the graph counts as seen once unchanged for this long
DISCOVERY_CAP_S = 4.0    # longest wait for a first peer: a Fast DDS announcement period + 1 s
SETTLE_CAP_S = 2.0       # after that, longest wait for a graph that keeps changing to settle
POLL_S = 0.02
SERVICE_WAIT_S = 5.0
_OWN_TOPICS = ("/parameter_events", "/rosout")


def tool_node(name: str) -> Node:
    """A node for a command-line tool: no parameter services, no ``/rosout`` publisher and no
    type description service (that one imports numpy and rosidl's parser: ~0.3 s)."""
    return rclpy.create_node(
        name, start_parameter_services=False, enable_rosout=False,
        parameter_overrides=[Parameter("start_type_description_service", value=False)])


def graph_snapshot(node: Node) -> tuple:
    """What ``node`` sees of the graph: every topic with its types and every node's name."""
    topics = tuple(sorted((name, tuple(types))
                          for name, types in node.get_topic_names_and_types()))
    return topics, tuple(sorted(node.get_node_names_and_namespaces()))


def _sees_others(node: Node, snapshot: tuple, need_nodes: bool) -> bool:
    """True when the snapshot holds another node (or, unless ``need_nodes``, a topic that is
    not ``node``'s own)."""
    topics, nodes = snapshot
    own = (node.get_name(), node.get_namespace())
    if any(n != own for n in nodes):
        return True
    return not need_nodes and any(t not in _OWN_TOPICS for t, _ in topics)


def wait_for_graph(node: Node, *, need_nodes: bool = False, quiet_s: float = QUIET_S,
                   cap_s: float = DISCOVERY_CAP_S) -> float:
    """Spin ``node`` until the graph it sees holds something besides itself and has not changed
    for ``quiet_s``; the seconds waited. ``need_nodes``: only another node's name counts (a
    peer's topics are discovered before its node names). It gives up after ``cap_s`` when it
    has seen nothing else, and after ``cap_s`` + :data:`SETTLE_CAP_S` when the graph keeps
    changing."""
    start = time.monotonic()
    last = graph_snapshot(node)
    changed = start
    while True:
        now = time.monotonic()
        waited = now - start
        if _sees_others(node, last, need_nodes):
            if now - changed >= quiet_s or waited >= cap_s + SETTLE_CAP_S:
                return waited
        elif waited >= cap_s:
            return waited
        rclpy.spin_once(node, timeout_sec=POLL_S)
        snapshot = graph_snapshot(node)
        if snapshot != last:
            last, changed = snapshot, time.monotonic()


def _node_names(node: Node) -> list[str]:
    """Every node's full name, ``node``'s own left out, sorted."""
    own = (node.get_name(), node.get_namespace())
    return sorted(f"{ns.rstrip('/')}/{name}" for name, ns in node.get_node_names_and_namespaces()
                  if (name, ns) != own)


def list_nodes(out=sys.stdout, cap_s: float = DISCOVERY_CAP_S) -> int:
    """Print every node's full name, once the graph has settled (at most ``cap_s``)."""
    node = tool_node("nanopos_node_list")
    try:
        wait_for_graph(node, need_nodes=True, cap_s=cap_s)
        for name in _node_names(node):
            print(name, file=out)
    finally:
        node.destroy_node()
    return 0


def _call(node, service_type, service: str, request):
    client = node.create_client(service_type, service)
    if not client.wait_for_service(timeout_sec=SERVICE_WAIT_S):
        raise ValueError(f"node not found (no service {service})")
    future = client.call_async(request)
    rclpy.spin_until_future_complete(node, future, timeout_sec=SERVICE_WAIT_S)
    if future.result() is None:
        raise ValueError(f"{service} did not answer")
    return future.result()


def get_parameter(node_name: str, name: str, out=sys.stdout) -> int:
    node = tool_node("nanopos_param_get")
    try:
        result = _call(node, GetParameters, f"{node_name}/get_parameters",
                       GetParameters.Request(names=[name]))
        value = result.values[0]
        if value.type == ParameterType.PARAMETER_NOT_SET:
            print(f"Parameter not set: {name}", file=sys.stderr)
            return 1
        print(f"Parameter value is: {parameter_value_to_python(value)}", file=out)
        return 0
    except ValueError as err:
        print(f"error: {err}", file=sys.stderr)
        return 1
    finally:
        node.destroy_node()


def set_parameter(node_name: str, name: str, text: str, out=sys.stdout) -> int:
    node = tool_node("nanopos_param_set")
    try:
        value = yaml.safe_load(text)
        result = _call(node, SetParameters, f"{node_name}/set_parameters", SetParameters.Request(
            parameters=[Parameter(name, value=value).to_parameter_msg()]))
        outcome = result.results[0]
        if outcome.successful:
            print("Set parameter successful", file=out)
            return 0
        print(f"Setting parameter failed: {outcome.reason}", file=sys.stderr)
        return 1
    except ValueError as err:
        print(f"error: {err}", file=sys.stderr)
        return 1
    finally:
        node.destroy_node()
