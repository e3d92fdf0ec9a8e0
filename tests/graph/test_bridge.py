"""The Foxglove bridge against a live graph, through a WebSocket client of our own that speaks
the Foxglove protocol (``foxglove.sdk.v1``, the SDK server's subprotocol).

One run of the default scenario with the bridge as a named reader of its rig (the rig waits
until the bridge has matched its publishers, ``wait_for_readers``): the client subscribes to
``/x/sensor``, ``/x/estimate`` and ``/x/tuning``, and every message it gets, decoded with our
message classes, is the recording's of the same run, block for block, with the same CDR bytes
(but for DDS's trailing padding) at the same simulation time; the rig's time messages follow
``/clock``. Where the graph has no named readers yet, the rig waits for one sensor subscriber
more instead (the bridge, once the client watches ``/x/sensor``). Before the run: bad
requests get the protocol's error status and the bridge keeps serving; a controller of its
own (``/t``) has its ROS parameters read and set through the protocol (a refusal carries the
node's reason) and its ``~/retune`` called as a protocol service. The pure parts (topics,
time, parameter values) and the shipped layout are checked without a graph.
"""
from __future__ import annotations

import json
import pathlib
import queue
import re
import struct
import threading
import time

import pytest
from rclpy.serialization import deserialize_message, serialize_message
from std_srvs.srv import Trigger

from nanopos_bringup.bag import BagReader
from nanopos_bringup.bridge import (
    SimClock,
    from_protocol_value,
    layout_paths,
    log_time_ns,
    path_topic,
    serves_service,
    serves_topic,
    split_parameter_name,
    to_protocol_value,
)
from nanopos_bringup.launch import launch
from nanopos_bringup.message_definitions import full_definition
from nanopos_bringup.message_types import message_class
from nanopos_bringup.message_views import to_plain
from nanopos_bringup.scenario import load_scenario
from nanopos_interfaces.msg import ControllerTuning, ParameterEstimate, SensorBlock

websockets_sync = pytest.importorskip("websockets.sync.client")

pytestmark = pytest.mark.timeout(300)

SUBPROTOCOL = "foxglove.sdk.v1"
LAYOUT = pathlib.Path(__file__).resolve().parents[2] / "config" / "foxglove" / "nanopos.json"
GRAPH_TYPES = {"/x/sensor": "nanopos_interfaces/msg/SensorBlock",
               "/x/scalars": "nanopos_interfaces/msg/BlockScalars",
               "/x/estimate": "nanopos_interfaces/msg/ParameterEstimate",
               "/x/truth": "nanopos_interfaces/msg/ModalParameters",
               "/x/tuning": "nanopos_interfaces/msg/ControllerTuning",
               "/x/mode": "nanopos_interfaces/msg/SupervisorMode",
               "/x/diagnostics": "diagnostic_msgs/msg/DiagnosticArray"}
WATCHED = {"/x/sensor": SensorBlock, "/x/estimate": ParameterEstimate,
           "/x/tuning": ControllerTuning}
WAIT_S = 60.0


class FoxgloveClient:
    """A minimal Foxglove WebSocket client: a reader thread records what the server sends and
    subscribes to the ``watch`` topics as soon as their channels are advertised."""

    def __init__(self, ws, watch=()):
        self.ws = ws
        self.watch = set(watch)
        self.server_info = None
        self.channels = {}          # channel id -> advertisement
        self.subscriptions = {}     # subscription id -> topic
        self.services = {}          # name -> advertisement
        self.data = []              # (topic, log time ns, payload)
        self.times = []
        self.statuses = []
        self.parameter_values = queue.Queue()
        self.service_responses = queue.Queue()
        self.last_message_at = time.monotonic()
        self.lock = threading.Lock()
        self.reader = threading.Thread(target=self._read, daemon=True)
        self.reader.start()

    def send(self, message):
        self.ws.send(message if isinstance(message, (str, bytes)) else json.dumps(message))

    def _read(self):
        try:
            for frame in self.ws:
                self.last_message_at = time.monotonic()
                if isinstance(frame, str):
                    self._on_json(json.loads(frame))
                else:
                    self._on_binary(frame)
        except Exception:   # the server went away: the test sees what came before
            pass

    def _on_json(self, message):
        op = message["op"]
        if op == "serverInfo":
            self.server_info = message
        elif op == "advertise":
            wanted = []
            with self.lock:
                for channel in message["channels"]:
                    self.channels[channel["id"]] = channel
                    if channel["topic"] in self.watch:
                        sub_id = len(self.subscriptions) + 1
                        self.subscriptions[sub_id] = channel["topic"]
                        wanted.append({"id": sub_id, "channelId": channel["id"]})
            if wanted:
                self.send({"op": "subscribe", "subscriptions": wanted})
        elif op == "advertiseServices":
            for service in message["services"]:
                self.services[service["name"]] = service
        elif op == "status":
            self.statuses.append(message)
        elif op == "parameterValues":
            self.parameter_values.put(message)

    def _on_binary(self, frame: bytes):
        op = frame[0]
        if op == 0x01:     # message data: subscription id, log time, payload
            sub_id, log_ns = struct.unpack_from("<IQ", frame, 1)
            with self.lock:
                topic = self.subscriptions.get(sub_id)
            self.data.append((topic, log_ns, bytes(frame[13:])))
        elif op == 0x02:   # time
            self.times.append(struct.unpack_from("<Q", frame, 1)[0])
        elif op == 0x03:   # service call response
            service_id, call_id, length = struct.unpack_from("<III", frame, 1)
            encoding = frame[13:13 + length].decode()
            self.service_responses.put((service_id, call_id, encoding,
                                        bytes(frame[13 + length:])))

    def parameters(self, names, request_id, timeout_s=10.0):
        self.send({"op": "getParameters", "parameterNames": names, "id": request_id})
        return self.answer(request_id, timeout_s)

    def answer(self, request_id, timeout_s=10.0):
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            try:
                message = self.parameter_values.get(timeout=0.2)
            except queue.Empty:
                continue
            if message.get("id") == request_id:
                return {p["name"]: p.get("value") for p in message["parameters"]}
        raise AssertionError(f"no parameterValues answer to {request_id!r}")

    def wait_quiet(self, quiet_s=1.5, timeout_s=30.0):
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline and time.monotonic() - self.last_message_at < quiet_s:
            time.sleep(0.1)

    def close(self):
        self.ws.close()
        self.reader.join(5)


def _connect(port: int):
    return websockets_sync.connect(f"ws://127.0.0.1:{port}", subprotocols=[SUBPROTOCOL],
                                   max_size=None, open_timeout=10)


def _wait_for(condition, what, timeout_s=WAIT_S):
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        value = condition()
        if value:
            return value
        time.sleep(0.1)
    raise AssertionError(f"timed out waiting for {what}")


def _start_bridge(processes):
    proc = processes.node("nanopos_bringup", "bridge", "-p", "port:=0")
    lines = queue.Queue()
    threading.Thread(target=lambda: [lines.put(line) for line in proc.stdout],
                     daemon=True).start()
    log = []
    deadline = time.monotonic() + WAIT_S
    while time.monotonic() < deadline:
        try:
            line = lines.get(timeout=0.5)
        except queue.Empty:
            assert proc.poll() is None, "bridge exited:\n" + "".join(log)
            continue
        log.append(line)
        match = re.search(r"serving ws://127\.0\.0\.1:(\d+)", line)
        if match:
            return proc, int(match.group(1)), lines, log
    raise AssertionError("the bridge did not start:\n" + "".join(log))


def _scenario_waiting_for_the_bridge():
    """The default scenario, 1 s simulated, whose rig waits for the bridge by name before
    block 0 (``launch(wait_for=...)``)."""
    return load_scenario("default").with_duration(1.0), {"wait_for": ["/bridge"]}


def _same_cdr(a: bytes, b: bytes) -> bool:
    """The same CDR bytes, but for the zero padding to 4 bytes that Fast DDS leaves at the end
    of a payload that crossed processes (a recorder composed with the rig gets it in-process,
    unpadded; the bridge's came over shared memory)."""
    short, long = sorted((a, b), key=len)
    return long[:len(short)] == short and len(long) - len(short) < 4 and \
        not any(long[len(short):])


def _differences(a, b) -> dict:
    """The fields in which two messages differ, with both values."""
    plain_a, plain_b = to_plain(a), to_plain(b)
    return {k: (plain_a[k], plain_b[k]) for k in plain_a if plain_a[k] != plain_b[k]}


def _by_block(messages, message_class):
    """{block: (log time, payload, decoded)}; a block seen twice is an error."""
    out = {}
    for log_ns, payload in messages:
        decoded = deserialize_message(payload, message_class)
        assert decoded.block not in out, f"block {decoded.block} delivered twice"
        out[decoded.block] = (log_ns, payload, decoded)
    return out


# --- the pure parts (no graph) ---------------------------------------------------------------
def test_served_topics_and_services():
    assert serves_topic("/x/sensor", ["nanopos_interfaces/msg/SensorBlock"])
    assert not serves_topic("/rosout", ["rcl_interfaces/msg/Log"])
    assert not serves_topic("/x/_hidden", ["std_msgs/msg/String"])
    assert not serves_topic("/two", ["a/msg/A", "b/msg/B"])
    assert not serves_topic("/x/scalars", ["nanopos_interfaces/msg/BlockScalars"], ["/x/sensor"])
    assert serves_service("/x/estimator/reset", ["std_srvs/srv/Trigger"])
    assert not serves_service("/x/estimator/set_parameters", ["rcl_interfaces/srv/SetParameters"])
    assert not serves_service("/x/estimator/endpoints_matched",
                              ["nanopos_interfaces/srv/EndpointsMatched"])


def test_messages_are_placed_at_their_stamp_or_the_time_reached():
    clock = SimClock(period_s=0.02)
    block = SensorBlock()
    block.header.stamp.sec, block.header.stamp.nanosec = 1, 5
    stamped = serialize_message(block)
    assert log_time_ns(stamped, True, clock) == 1_000_000_005
    assert log_time_ns(b"\x00\x01\x00\x00", False, clock) == 1_000_000_005   # unstamped
    assert clock.due(now_s=10.0)
    clock.sent(10.0)
    clock.observe(2_000_000_000)
    assert not clock.due(now_s=10.01) and clock.due(now_s=10.03)   # at most every period
    clock.observe(500, from_clock=True)     # /clock may go back (a replay starting over)
    assert clock.latest_ns == 500
    clock.observe(400)                      # a stamp only moves it forward
    assert clock.latest_ns == 500


def test_parameter_names_and_values():
    assert split_parameter_name("/x/controller.scheme") == ("/x/controller", "scheme")
    assert split_parameter_name("/a/b.qos_overrides./clock.depth") == (
        "/a/b", "qos_overrides./clock.depth")
    with pytest.raises(ValueError):
        split_parameter_name("scheme")
    assert to_protocol_value(3, 2.0) == (2.0, "float64")            # a whole double stays one
    assert to_protocol_value(8, [1.0, 2.5]) == ([1.0, 2.5], "float64_array")
    assert to_protocol_value(5, b"AB") == ("QUI=", "byte_array")
    assert from_protocol_value("p", 3, 2) == 2.0 and isinstance(from_protocol_value("p", 3, 2),
                                                                   float)
    assert from_protocol_value("p", 2, 3.0) == 3
    assert from_protocol_value("p", 9, ["a", "b"]) == ["a", "b"]
    for type_id, value in ((2, 2.5), (1, 1), (4, 3), (3, True), (8, [1.0, "x"])):
        with pytest.raises(ValueError, match="expects a"):
            from_protocol_value("p", type_id, value)


def _check_path(path: str):
    """The topic and fields of a message path exist in our message definitions."""
    topic = path_topic(path)
    assert topic in GRAPH_TYPES, f"{path}: {topic} is not a topic of the graph"
    rest = path[len(topic):]
    message = message_class(GRAPH_TYPES[topic])()
    for condition in re.findall(r"\{([^}]*)\}", rest):
        field = re.split(r"==|!=|<=|>=|<|>", condition)[0]
        assert field in message.get_fields_and_field_types(), f"{path}: no field {field}"
    rest = re.sub(r"\{[^}]*\}", "", rest)
    value = message
    for part in [p for p in rest.split(".") if p]:
        name, _, index = part.partition("[")
        fields = value.get_fields_and_field_types()
        assert name in fields, f"{path}: no field {name} in {type(value).__name__}"
        value = getattr(value, name)
        if index:
            assert fields[name].startswith("sequence") or "[" in fields[name], path
            value = None
            break
    return topic


def test_the_layout_is_a_foxglove_layout_of_our_topics():
    layout = json.loads(LAYOUT.read_text())
    assert {"configById", "layout", "globalVariables", "userNodes"} <= set(layout)
    panels = layout["configById"]

    def leaves(node):
        if isinstance(node, str):
            assert node in panels, f"layout names {node}, which has no config"
            yield node
            for tab in panels[node].get("tabs", []):
                yield from leaves(tab["layout"])
        else:
            assert node["direction"] in ("row", "column")
            yield from leaves(node["first"])
            yield from leaves(node["second"])

    placed = list(leaves(layout["layout"]))
    assert sorted(placed) == sorted(panels), "every panel placed once"
    kinds = {name.split("!")[0] for name in panels}
    assert {"Plot", "StateTransitions", "Table", "DiagnosticSummary", "DiagnosticStatusPanel",
            "Parameters", "Tab"} <= kinds
    topics = {_check_path(path) for path in layout_paths(layout)}
    assert topics == {"/x/scalars", "/x/estimate", "/x/truth", "/x/tuning", "/x/mode",
                      "/x/diagnostics"}
    plotted = {p["value"] for c in panels.values() for p in c.get("paths", [])}
    for field in ("reference_v", "sensor_v", "actuator_v", "tracking_error_v"):
        assert f"/x/scalars.{field}" in plotted
    for field in ("omega_n_rad_s", "zeta", "sigma"):
        assert any(p.startswith("/x/estimate") and p.endswith(field) for p in plotted)
        assert any(p.startswith("/x/truth") and field in p for p in plotted)


# --- the bridge in a live graph --------------------------------------------------------------
@pytest.mark.graph
def test_bridge_serves_the_run_as_recorded(processes, ros_env, tmp_path):
    bridge, port, bridge_lines, bridge_log = _start_bridge(processes)
    with _connect(port) as ws:
        client = FoxgloveClient(ws, watch=WATCHED)
        # --- the server ------------------------------------------------------------------
        assert client.ws.subprotocol == SUBPROTOCOL
        info = _wait_for(lambda: client.server_info, "serverInfo")
        assert {"time", "parameters", "services"} <= set(info["capabilities"])
        assert info["supportedEncodings"] == ["cdr"]

        # --- bad requests: the protocol's error status, and the bridge keeps serving --------
        client.send({"op": "subscribe", "subscriptions": [{"id": 999, "channelId": 987654}]})
        client.send("{this is not json")

        def errors():
            found = [s for s in client.statuses if s["level"] == 2]
            return found if len(found) >= 2 else None

        found = _wait_for(errors, "two error statuses", 10)
        assert any("987654" in s["message"] for s in found), found
        assert client.parameters([], "still-serving") is not None

        # --- parameters and services of a controller of our own --------------------------
        controller = processes.node("nanopos_controller", "controller", "-r", "__ns:=/t")
        scheme = _wait_for(lambda: client.parameters(["/t/controller.scheme"], "t").get(
            "/t/controller.scheme"), "/t/controller's parameters")
        assert scheme == "irc"
        client.send({"op": "setParameters", "id": "bad", "parameters": [
            {"name": "/t/controller.scheme", "value": "bogus"}]})
        assert client.answer("bad") == {"/t/controller.scheme": "irc"}   # the node kept it
        refusal = _wait_for(lambda: [s for s in client.statuses
                                     if s["level"] == 1 and "/t/controller.scheme" in
                                     s["message"]], "the refusal status")
        assert "must be one of" in refusal[0]["message"], refusal   # the node's own reason
        client.send({"op": "setParameters", "id": "good", "parameters": [
            {"name": "/t/controller.min_retune_interval_s", "value": 0.02, "type": "float64"}]})
        assert client.answer("good") == {"/t/controller.min_retune_interval_s": 0.02}
        got = processes.nanopos("param", "get", "/t/controller", "min_retune_interval_s")
        assert "0.02" in got.communicate(timeout=WAIT_S)[0]

        retune = _wait_for(lambda: client.services.get("/t/controller/retune"),
                           "/t/controller/retune advertised")
        assert retune["type"] == "std_srvs/srv/Trigger"
        assert retune["request"]["encoding"] == "cdr"
        assert retune["response"]["schemaEncoding"] == "ros2msg"
        assert "bool success" in retune["response"]["schema"]
        for name in client.services:
            assert not name.endswith(("/get_parameters", "/set_parameters")), name
        request = serialize_message(Trigger.Request())
        client.send(bytes([0x02]) + struct.pack("<III", retune["id"], 41, 3) + b"cdr" + request)
        service_id, call_id, encoding, payload = client.service_responses.get(timeout=WAIT_S)
        assert (service_id, call_id, encoding) == (retune["id"], 41, "cdr")
        answer = deserialize_message(payload, Trigger.Response)
        assert answer.message, "a Trigger response carries a message"
        controller.send_signal(2)
        controller.wait(WAIT_S)

        # --- a run, watched from its block 0 ---------------------------------------------
        scenario, options = _scenario_waiting_for_the_bridge()
        run_dir = tmp_path / "run"
        summary = launch(scenario, run_dir=run_dir, domain_id=int(ros_env["ROS_DOMAIN_ID"]),
                         out=None, **options)
        assert summary.ok, summary.format()
        client.wait_quiet()
        assert client.parameters([], "after the run") is not None   # still serving

        topics = {c["topic"] for c in client.channels.values()}
        assert {"/x/sensor", "/x/scalars", "/x/estimate", "/x/truth", "/x/tuning", "/x/mode",
                "/x/diagnostics", "/clock"} <= topics, topics
        sensor = client.channels[next(i for i, c in client.channels.items()
                                      if c["topic"] == "/x/sensor")]
        assert (sensor["encoding"], sensor["schemaEncoding"]) == ("cdr", "ros2msg")
        assert sensor["schemaName"] == "nanopos_interfaces/msg/SensorBlock"
        assert sensor["schema"] == full_definition("nanopos_interfaces/msg/SensorBlock")

        recorded = {topic: [] for topic in WATCHED}
        reader = BagReader(run_dir / "bag")
        for topic, _type, log_ns, payload in reader.messages(list(WATCHED), decode=False):
            recorded[topic].append((log_ns, bytes(payload)))
        assert reader.complete, reader.problem
        served = {topic: [(log_ns, payload) for t, log_ns, payload in client.data if t == topic]
                  for topic in WATCHED}

        blocks = summary.axes["/x"].blocks
        for topic in ("/x/sensor", "/x/estimate"):
            ours = _by_block(served[topic], WATCHED[topic])
            theirs = _by_block(recorded[topic], WATCHED[topic])
            assert sorted(ours) == sorted(theirs) == list(range(blocks)), topic
            for block, (log_ns, payload, decoded) in theirs.items():
                assert ours[block][0] == log_ns, (topic, block)
                assert _same_cdr(ours[block][1], payload), (
                    topic, block, _differences(ours[block][2], decoded))
        sensor_ours = _by_block(served["/x/sensor"], SensorBlock)
        sensor_theirs = _by_block(recorded["/x/sensor"], SensorBlock)
        for block in (0, blocks // 2, blocks - 1):
            a, b = sensor_ours[block][2], sensor_theirs[block][2]
            assert (a.first_sample, list(a.sensor_v), list(a.actuator_v)) == \
                (b.first_sample, list(b.sensor_v), list(b.actuator_v))

        def in_order(messages):
            return sorted(messages, key=lambda m: (m[0], m[1].rstrip(b"\0")))

        tunings_ours = in_order(served["/x/tuning"])
        tunings_theirs = in_order(recorded["/x/tuning"])
        assert len(tunings_theirs) >= 2, "the default run retunes after its payload event"
        assert len(tunings_ours) == len(tunings_theirs)
        for (ours_ns, ours_cdr), (theirs_ns, theirs_cdr) in zip(tunings_ours, tunings_theirs):
            assert ours_ns == theirs_ns and _same_cdr(ours_cdr, theirs_cdr)
        decoded = [deserialize_message(p, ControllerTuning) for _, p in tunings_ours]
        assert any(t.accepted for t in decoded)

        # what the layout reads is served and recorded; its diagnostics panel names the rig
        layout = json.loads(LAYOUT.read_text())
        layout_topics = {path_topic(p) for p in layout_paths(layout)}
        assert layout_topics <= topics
        recorded_topics = set()
        names = set()
        for topic, _type, _log_ns, message in BagReader(run_dir / "bag").messages():
            recorded_topics.add(topic)
            if topic == "/x/diagnostics":
                names.update(status.name for status in message.status)
        assert layout_topics - {"/x/mode"} <= recorded_topics   # no supervisor in this run
        assert layout["configById"]["DiagnosticStatusPanel!rig"]["selectedName"] in names

        # the server's time followed /clock to the run's end
        assert client.times, "no time messages"
        last_stamp = max(log_ns for log_ns, _ in served["/x/sensor"])
        assert last_stamp <= max(client.times) <= int(1.0e9)
        client.close()
    bridge.send_signal(2)
    assert bridge.wait(WAIT_S) == 0
    time.sleep(0.2)
    while not bridge_lines.empty():
        bridge_log.append(bridge_lines.get())
    assert any("bridge closed" in line for line in bridge_log), "".join(bridge_log)
