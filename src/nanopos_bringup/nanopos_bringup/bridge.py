"""The Foxglove bridge's pure parts: which topics it serves, the time it places messages at,
parameter names and values between ROS 2 and the Foxglove WebSocket protocol, and service
schemas. No rclpy node and no server here: ``bridge_node.py`` moves data through these.

The protocol (``foxglove.sdk.v1``, served by the Foxglove SDK) carries a ROS 2 message as its
CDR bytes on a channel whose schema is the ``ros2msg`` full definition text, the same schema a
recording holds (``message_definitions.full_definition``). Parameters are named
``<node>.<parameter>`` (``/x/controller.scheme``), as foxglove_bridge names them, so that one
Parameters panel shows every node of the graph.
"""
from __future__ import annotations

import base64
import dataclasses
import functools
import math
import re
from typing import Any, Iterable

from nanopos_common.schema import Parameter

from .bag import header_stamp_ns
from .message_definitions import definition_file, definition_with_dependencies

__all__ = ["BRIDGE_PARAMETERS", "validate_bridge", "IGNORED_TOPICS", "serves_topic",
           "SimClock", "log_time_ns", "parameter_name", "split_parameter_name",
           "PARAMETER_TYPES", "to_protocol_value", "from_protocol_value", "NODE_SERVICES",
           "serves_service", "service_definitions", "layout_paths", "path_topic"]

BRIDGE_PARAMETERS = (
    Parameter("port", 8765, "TCP port of the WebSocket server on 127.0.0.1 (0: any free port)"),
    Parameter("topics", [""], "fully qualified topics to serve (empty: every topic)"),
    Parameter("client_backlog", 1024, "messages queued per client; a slow client loses the "
              "oldest of its own queue"),
    Parameter("time_period_s", 0.02, "least wall time between two server time messages, s"),
)

IGNORED_TOPICS = frozenset({"/rosout", "/parameter_events"})


def validate_bridge(values) -> None:
    """Raise ``ValueError`` with a one-line reason for invalid bridge parameters."""
    port = values["port"]
    if isinstance(port, bool) or not isinstance(port, int) or not 0 <= port <= 65535:
        raise ValueError(f"bridge parameter port: must be 0..65535, got {port!r}")
    for topic in values["topics"]:
        if not topic.startswith("/") or topic.endswith("/"):
            raise ValueError(f"bridge parameter topics: {topic!r} is not a fully qualified "
                             "topic name (/x/sensor)")
    backlog = values["client_backlog"]
    if isinstance(backlog, bool) or not isinstance(backlog, int) or backlog < 1:
        raise ValueError(f"bridge parameter client_backlog: must be >= 1, got {backlog!r}")
    period = values["time_period_s"]
    if not isinstance(period, float) or not math.isfinite(period) or not 0.0 <= period <= 10.0:
        raise ValueError(f"bridge parameter time_period_s: must be 0..10 s, got {period!r}")


def serves_topic(topic: str, types: Iterable[str], wanted: Iterable[str] = ()) -> bool:
    """Whether the bridge offers ``topic``: one message type, not a ROS internal or hidden
    topic, and among ``wanted`` unless that is empty."""
    types = list(types)
    wanted = [t for t in wanted if t]
    if len(types) != 1 or topic in IGNORED_TOPICS or "/_" in topic:
        return False
    if len(types[0].split("/")) != 3 or types[0].split("/")[1] != "msg":
        return False
    return not wanted or topic in wanted


class SimClock:
    """The simulation time the bridge has reached, and when to tell the clients.

    ``/clock`` sets it (also backwards: a replay that starts over); a header stamp only moves
    it forward (the blocks' scalars are stamped at their last sample, ahead of ``/clock``).
    ``due(now_s)`` says whether a time message should go out: the time changed and
    ``period_s`` of wall time passed since the last one (the app draws at display rate, so a
    time message per 1 ms block would cost without showing anything more)."""

    def __init__(self, period_s: float = 0.02):
        self.period_s = period_s
        self.latest_ns = 0
        self.seen = False
        self._sent_ns: int | None = None
        self._sent_at_s = -math.inf

    def observe(self, time_ns: int, *, from_clock: bool = False) -> None:
        if from_clock:
            self.latest_ns = time_ns
        elif time_ns > self.latest_ns:
            self.latest_ns = time_ns
        self.seen = True

    def due(self, now_s: float) -> bool:
        return (self.seen and self.latest_ns != self._sent_ns
                and now_s - self._sent_at_s >= self.period_s)

    def sent(self, now_s: float) -> None:
        self._sent_ns, self._sent_at_s = self.latest_ns, now_s


def log_time_ns(data: bytes, stamped: bool, clock: SimClock) -> int:
    """Where a message goes on the timeline: its header stamp when its type starts with one
    (observed by ``clock``), else the simulation time reached so far, as the recorder does."""
    if stamped and len(data) >= 12:
        time_ns = header_stamp_ns(data)
        clock.observe(time_ns)
        return time_ns
    return clock.latest_ns


# --- parameters ----------------------------------------------------------------------------
def parameter_name(node: str, name: str) -> str:
    """``/x/controller`` + ``scheme`` -> ``/x/controller.scheme``."""
    return f"{node}.{name}"


def split_parameter_name(full_name: str) -> tuple[str, str]:
    """``/x/controller.scheme`` -> (``/x/controller``, ``scheme``); a parameter name may hold
    dots itself (``qos_overrides./clock.depth``), a node name may not."""
    node, dot, name = full_name.partition(".")
    if not dot or not node.startswith("/") or not name:
        raise ValueError(f"{full_name!r} is not <node>.<parameter> (e.g. /x/controller.scheme)")
    return node, name


# rcl_interfaces/msg/ParameterType values, by name
PARAMETER_TYPES = {0: "not set", 1: "bool", 2: "integer", 3: "double", 4: "string",
                   5: "byte array", 6: "bool array", 7: "integer array", 8: "double array",
                   9: "string array"}


def to_protocol_value(type_id: int, value: Any) -> tuple[Any, str | None]:
    """A ROS parameter value as the protocol carries it: ``(value, type hint)``, the hint being
    ``float64`` / ``float64_array`` (a whole-valued double stays a double) or ``byte_array``
    (base64 text), else None."""
    if type_id == 3:
        return float(value), "float64"
    if type_id == 8:
        return [float(v) for v in value], "float64_array"
    if type_id == 5:
        return base64.b64encode(bytes(value)).decode("ascii"), "byte_array"
    if type_id in (6, 7, 9):
        return list(value), None
    if type_id == 0:
        return None, None
    return value, None


def _number(value) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def _convert(type_id: int, value: Any):
    if type_id == 1:
        if isinstance(value, bool):
            return value
    elif type_id == 2:
        if _number(value) and float(value).is_integer():
            return int(value)
    elif type_id == 3:
        if _number(value):   # inf and nan too: the node's validation has the say
            return float(value)
    elif type_id == 4:
        if isinstance(value, str):
            return value
    raise ValueError


def from_protocol_value(name: str, type_id: int, value: Any) -> Any:
    """A value a client sent for a parameter declared as ``type_id``, as rclpy takes it; a
    ``ValueError`` names what was expected. Numbers convert where nothing is lost (3 for a
    double, 2.0 for an integer); the node's own validation then has the last word."""
    kind = PARAMETER_TYPES.get(type_id, f"type {type_id}")
    if value is None:
        raise ValueError(f"{name}: a value is required (parameters cannot be unset here)")
    try:
        if type_id in (1, 2, 3, 4):
            return _convert(type_id, value)
        if type_id == 5:
            if isinstance(value, (bytes, bytearray)):
                return bytes(value)
            if isinstance(value, str):
                return base64.b64decode(value, validate=True)
            raise ValueError
        if type_id in (6, 7, 8, 9):
            if not isinstance(value, (list, tuple)):
                raise ValueError
            return [_convert(type_id - 5, v) for v in value]
    except (ValueError, TypeError):
        raise ValueError(f"{name}: expects a {kind}, got {value!r}") from None
    raise ValueError(f"{name}: a {kind} parameter cannot be set here")


# --- services ------------------------------------------------------------------------------
# The services every rclpy node offers for its parameters and type descriptions (reached through
# the protocol's parameters), and the rig's start-up check: not offered as protocol services.
NODE_SERVICES = ("/describe_parameters", "/get_parameter_types", "/get_parameters",
                 "/list_parameters", "/set_parameters", "/set_parameters_atomically",
                 "/get_type_description", "/endpoints_matched")


def serves_service(name: str, types: Iterable[str]) -> bool:
    types = list(types)
    if len(types) != 1 or "/_" in name or name.endswith(NODE_SERVICES):
        return False
    parts = types[0].split("/")
    return len(parts) == 3 and parts[1] == "srv"


@dataclasses.dataclass(frozen=True)
class ServiceDefinitions:
    request_name: str    # std_srvs/srv/Trigger_Request
    request: str         # full ros2msg definition text
    response_name: str
    response: str


@functools.lru_cache(maxsize=None)
def service_definitions(service_type: str) -> ServiceDefinitions:
    """The request and response definitions of ``pkg/srv/Type`` from its ``.srv`` file."""
    package, kind, name = service_type.split("/")
    if kind != "srv":
        raise ValueError(f"not a service type: {service_type!r}")
    path = definition_file(package, "srv", name)
    lines = path.read_text().splitlines()
    separators = [i for i, line in enumerate(lines) if line.strip() == "---"]
    if not separators:
        raise ValueError(f"{path}: no '---' between request and response")
    at = separators[0]
    request, response = "\n".join(lines[:at]), "\n".join(lines[at + 1:])
    return ServiceDefinitions(
        f"{service_type}_Request", definition_with_dependencies(request.strip("\n"), package),
        f"{service_type}_Response", definition_with_dependencies(response.strip("\n"), package))


# --- layouts -------------------------------------------------------------------------------
_TOPIC = re.compile(r"^/[A-Za-z0-9_/]*[A-Za-z0-9_]")
_PATH_KEYS = ("value", "topicPath", "topicToRender")


def path_topic(path: str) -> str:
    """The topic of a Foxglove message path (``/x/estimate{converged==true}.zeta`` ->
    ``/x/estimate``): ROS topic names hold no ``.`` or ``{``."""
    match = _TOPIC.match(path)
    if match is None:
        raise ValueError(f"{path!r} does not start with a topic name")
    return match.group(0)


def layout_paths(layout: dict) -> list[str]:
    """Every message path or topic a Foxglove layout's panels read (``configById``: plot and
    state-transition series, table, raw-message and diagnostics topics)."""
    found = []

    def walk(value):
        if isinstance(value, dict):
            for key, item in value.items():
                if key in _PATH_KEYS and isinstance(item, str) and item.startswith("/"):
                    found.append(item)
                else:
                    walk(item)
        elif isinstance(value, list):
            for item in value:
                walk(item)

    walk(layout.get("configById", {}))
    return found
