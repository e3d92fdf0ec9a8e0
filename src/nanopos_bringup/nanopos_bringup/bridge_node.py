"""The ``bridge`` node: the live graph in Foxglove, over the Foxglove WebSocket protocol.

    nanopos run nanopos_bringup bridge --ros-args -p port:=8765

A WebSocket server on 127.0.0.1 (the Foxglove SDK's, subprotocol ``foxglove.sdk.v1``) offers
one channel per topic of the graph, found as it appears (every 0.5 s, as the recorder's
``discover``): schema ``ros2msg`` with the full definition text, messages ``cdr``, the bytes
exactly as DDS delivered them (``raw=True``). A message goes out at its header stamp
(simulation time), an unstamped one at the simulation time reached so far; the server's time
follows ``/clock`` (the protocol's ``time`` capability), so the app's timeline is simulation
time in lockstep and in realtime pacing alike.

Subscriptions are made on demand: a topic is subscribed (reliable, with the graph's QoS from
``qos_for_topic``) while at least one client watches its channel, ``/clock`` while a client
watches anything. With nobody watching, the bridge costs the graph nothing per message. A rig
that waits for the bridge by name (``wait_for_readers``) has it subscribe to the run's topics
before block 0 and keep what comes until a first client watches (``_pin``). A message
callback only hands the bytes to the SDK's non-blocking ``log``, which queues them per client
(``client_backlog`` messages); a slow client loses the oldest of its own queue, never anything
of the graph's or another client's.

The protocol's parameters are the nodes' ROS parameters, named ``<node>.<parameter>``; a set
goes to the node's ``set_parameters`` service, so its validation decides, and a refusal comes
back as a warning status carrying the node's reason. Every service of the graph (``~/reset``,
``~/retune``, ...) but the nodes' parameter services is offered as a protocol service (CDR).
Requests from the server's threads reach ROS only through jobs that this node's executor runs
(``_run_jobs``, every 50 ms), so rclpy is used from one thread. docs/bridge.md has the whole
design and its cost.
"""
from __future__ import annotations

import collections
import concurrent.futures
import dataclasses
import importlib
import queue
import threading
import time

import foxglove
from foxglove.websocket import Capability, ServerListener
from rcl_interfaces.msg import ParameterEvent
from rcl_interfaces.srv import DescribeParameters, GetParameters, ListParameters, SetParameters
from rclpy.node import Node
from rclpy.parameter import Parameter as RosParameter
from rclpy.parameter import parameter_value_to_python
from rclpy.qos import DurabilityPolicy, qos_profile_parameter_events
from rclpy.serialization import deserialize_message, serialize_message
from rclpy.task import Future

from nanopos_common.entry import SPIN_TIMEOUT_S, make_executor, run_node, stop_requested
from nanopos_common.matching import node_fqn, serve_endpoints_matched
from nanopos_common.params import declare_schema
from nanopos_common.qos import qos_for_topic

from .bag import header_stamp_ns
from .bridge import (
    BRIDGE_PARAMETERS,
    SimClock,
    from_protocol_value,
    log_time_ns,
    parameter_name,
    serves_service,
    serves_topic,
    service_definitions,
    split_parameter_name,
    to_protocol_value,
    validate_bridge,
)
from .message_definitions import full_definition, starts_with_stamp
from .message_types import message_class

__all__ = ["Bridge", "main"]

HOST = "127.0.0.1"          # never any other interface: the bridge serves this machine only
DISCOVER_PERIOD_S = 0.5     # topics, nodes and services of the graph (wall time)
JOBS_PERIOD_S = 0.05        # requests from the server's threads, and the time message
LATCHED_KEEP = 100          # messages of a transient-local topic kept for a later client
RUN_KEEP = 10000            # messages of a pinned topic kept until a client watches it
PARAMETER_FETCH_TRIES = 20  # discovery rounds a node's parameter services are waited for
PARAMETERS_WAIT_S = 2.0     # a get waits this long for the nodes' parameters to be fetched
SET_TIMEOUT_S = 3.0
SERVICE_TIMEOUT_S = 5.0
_HINTS = {"float64": foxglove.ParameterType.Float64,
          "float64_array": foxglove.ParameterType.Float64Array,
          "byte_array": foxglove.ParameterType.ByteArray}


@dataclasses.dataclass
class _Served:
    """A topic the bridge offers: its channel and, while watched, its subscription."""

    topic: str
    type_name: str
    channel: foxglove.Channel
    stamped: bool
    latched: bool
    clients: set = dataclasses.field(default_factory=set)
    subscription: object = None
    kept: collections.deque = dataclasses.field(
        default_factory=lambda: collections.deque(maxlen=LATCHED_KEEP))
    pinned: bool = False           # a rig waits for the bridge: subscribed for its whole run
    had_publishers: bool = False
    backlog: collections.deque | None = None   # a pinned topic's messages, for a first client
    replay: collections.deque = dataclasses.field(default_factory=collections.deque)
    count: int = 0


@dataclasses.dataclass
class _NodeParameters:
    """A node's parameters as last fetched or heard on ``/parameter_events``."""

    declared: dict = dataclasses.field(default_factory=dict)   # name -> (type id, read only)
    values: dict = dataclasses.field(default_factory=dict)     # name -> (type id, value)
    state: str = "new"    # new -> fetching -> done
    tries: int = 0


class _Listener(ServerListener):
    """The SDK's callbacks, called in the server's threads: they queue work for the node."""

    def __init__(self, bridge: "Bridge"):
        self.bridge = bridge

    def on_subscribe(self, client, channel) -> None:
        self.bridge._submit(lambda done: self.bridge._watch(channel.id, client.id, done))

    def on_unsubscribe(self, client, channel) -> None:
        self.bridge._submit(lambda done: self.bridge._unwatch(channel.id, client.id, done))

    def on_get_parameters(self, client, param_names, request_id=None):
        return self.bridge._get_parameters(param_names)

    def on_set_parameters(self, client, parameters, request_id=None):
        return self.bridge._set_parameters(parameters)


class Bridge(Node):
    def __init__(self, **node_options):
        """``node_options``: rclpy ``Node`` keyword arguments (a container's node-local ROS
        arguments)."""
        super().__init__("bridge", **node_options)
        values = declare_schema(self, BRIDGE_PARAMETERS, validate_bridge,
                                read_only=[p.name for p in BRIDGE_PARAMETERS])
        self.wanted = [t for t in values["topics"] if t]
        self.clock = SimClock(values["time_period_s"])
        self.served: dict[str, _Served] = {}
        self.by_channel: dict[int, _Served] = {}
        self.offered_services: dict[str, tuple] = {}   # name -> (type, client, service)
        self.nodes: dict[str, _NodeParameters] = {}
        self.parameters_lock = threading.Lock()
        self.parameters_fetched = threading.Event()
        self.jobs: queue.SimpleQueue = queue.SimpleQueue()
        # a backlog goes to its client a sixteenth of the client's queue a jobs tick (1 280
        # messages a second by default), so that handing it over does not overflow that
        # queue on top of the live messages
        self.replay_step = max(1, values["client_backlog"] // 16)
        self.closed = False
        self.fox_context = foxglove.Context()
        try:
            self.server = foxglove.start_server(
                name="nanopos", host=HOST, port=values["port"], context=self.fox_context,
                capabilities=[Capability.Time, Capability.Parameters, Capability.Services],
                supported_encodings=["cdr"], server_listener=_Listener(self),
                message_backlog_size=values["client_backlog"])
        except Exception as err:   # the SDK's error: a port in use, say
            raise ValueError(f"bridge: cannot serve on {HOST}:{values['port']}: {err}") from None
        self.port = self.server.port
        self.create_subscription(ParameterEvent, "/parameter_events", self._on_parameter_event,
                                 qos_profile_parameter_events)
        self.create_timer(DISCOVER_PERIOD_S, self._discover)
        self.create_timer(JOBS_PERIOD_S, self._run_jobs)
        serve_endpoints_matched(self, self._pin)
        self._discover()
        self.get_logger().info(f"serving ws://{HOST}:{self.port} (Foxglove WebSocket, "
                               "subprotocol foxglove.sdk.v1)"
                               + (f", topics {', '.join(self.wanted)}" if self.wanted else ""))

    # --- jobs: work the server's threads ask of the node ------------------------------------
    def _submit(self, job) -> concurrent.futures.Future:
        """Queue ``job(done)`` for the node's thread; ``done`` is the returned future, which
        the job completes (perhaps later, from a ROS response)."""
        done = concurrent.futures.Future()
        if self.closed:
            done.set_exception(RuntimeError("the bridge is shutting down"))
        else:
            self.jobs.put((job, done))
        return done

    def _run_jobs(self):
        while True:
            try:
                job, done = self.jobs.get_nowait()
            except queue.Empty:
                break
            try:
                job(done)
            except Exception as err:   # a job's failure is its requester's, not the node's
                if not done.done():
                    done.set_exception(err)
        self._replay()
        self._tell_time()

    def _replay(self):
        budget = self.replay_step
        for served in self.served.values():
            while budget and served is not None and served.replay:
                data, log_ns = served.replay.popleft()
                served.channel.log(data, log_time=log_ns)
                budget -= 1

    def _tell_time(self):
        now_s = time.monotonic()
        if self.clock.due(now_s):
            self.server.broadcast_time(self.clock.latest_ns)
            self.clock.sent(now_s)

    # --- topics -----------------------------------------------------------------------------
    def _discover(self):
        for topic, types in self.get_topic_names_and_types():
            if topic in self.served:
                continue
            if serves_topic(topic, types, self.wanted):
                self._offer(topic, types[0])
            elif topic == "/clock" and serves_topic(topic, types):
                self._offer(topic, types[0], announce=False)   # time, without a channel
        self._unpin_finished()
        self._discover_services()
        self._discover_nodes()

    def _offer(self, topic: str, type_name: str, announce: bool = True):
        try:
            message_class(type_name)
            definition = full_definition(type_name)
        except ValueError as err:
            self.get_logger().warning(f"not serving {topic}: {err}")
            self.served[topic] = None
            return
        channel = None
        if announce:
            channel = foxglove.Channel(
                topic, message_encoding="cdr", context=self.fox_context,
                schema=foxglove.Schema(name=type_name, encoding="ros2msg",
                                       data=definition.encode()))
        served = _Served(topic, type_name, channel, starts_with_stamp(type_name),
                         qos_for_topic(topic).durability == DurabilityPolicy.TRANSIENT_LOCAL)
        self.served[topic] = served
        if channel is not None:
            self.by_channel[channel.id()] = served
        if topic == "/clock":
            self._update_clock()

    def _pin(self, topics):
        """A rig asks whether the bridge has matched its run (``~/endpoints_matched``, before
        block 0): subscribe now to the run's topics that the bridge serves and keep them until
        their publishers are gone; what arrives while nobody watches is kept (``RUN_KEEP``
        messages a topic) for the first client, so that it sees the run from block 0."""
        types = None
        for topic in topics:
            if topic not in self.served:
                types = dict(self.get_topic_names_and_types()) if types is None else types
                if topic in types and serves_topic(topic, types[topic], self.wanted):
                    self._offer(topic, types[topic][0])
            served = self.served.get(topic)
            if served is None or served.channel is None or served.pinned:
                continue
            served.pinned = True
            if not served.clients:
                served.backlog = collections.deque(maxlen=RUN_KEEP)
            if served.subscription is None:
                self._subscribe(served)

    def _unpin_finished(self):
        for served in self.served.values():
            if served is None or not served.pinned:
                continue
            if self.count_publishers(served.topic):
                served.had_publishers = True
            elif served.had_publishers:   # the run is over
                served.pinned, served.had_publishers, served.backlog = False, False, None
                if not served.clients and served.topic != "/clock":
                    self._unsubscribe(served)
        self._update_clock()

    def _watch(self, channel_id: int, client_id: int, done):
        served = self.by_channel.get(channel_id)
        if served is not None:
            served.clients.add(client_id)
            if served.backlog is not None:   # a pinned topic: what came before this client
                served.replay.extend((data, log_ns) for data, log_ns, delivered in served.backlog
                                     if not delivered)   # (what was logged while the client
                served.backlog = None                    # was subscribed already reached it)
            elif served.subscription is None:
                self._subscribe(served)    # a transient-local topic's history comes with it
            elif served.latched:           # the last values for the newcomer (and again for
                for data, log_ns in list(served.kept):   # the others: a repeat, not a gap)
                    served.channel.log(data, log_time=log_ns)
            self._update_clock()
        done.set_result(None)

    def _unwatch(self, channel_id: int, client_id: int, done):
        served = self.by_channel.get(channel_id)
        if served is not None:
            served.clients.discard(client_id)
            if served.clients or served.subscription is None:
                pass
            elif served.pinned:
                served.backlog = collections.deque(maxlen=RUN_KEEP)
            elif not (served.topic == "/clock" and self._watched()):
                self._unsubscribe(served)
            self._update_clock()
        done.set_result(None)

    def _watched(self) -> bool:
        return any(s is not None and s.clients for s in self.served.values())

    def _update_clock(self):
        """``/clock`` is subscribed while any channel is watched (it drives the server time)
        or while a rig's run holds it (pinned)."""
        served = self.served.get("/clock")
        if served is None:
            return
        wanted = self._watched() or served.pinned
        if wanted and served.subscription is None:
            self._subscribe(served)
        elif not wanted and served.subscription is not None:
            self._unsubscribe(served)

    def _subscribe(self, served: _Served):
        channel, stamped, clock = served.channel, served.stamped, self.clock
        is_clock, latched, kept = served.topic == "/clock", served.latched, served.kept
        # the SDK's channel itself: foxglove.Channel.log checks the encoding (a string made
        # per call) before handing bytes over unchanged, which is all this does
        log = channel.base.log if channel is not None else None

        def on_message(data: bytes):
            # the whole cost per message: a stamp read, a non-blocking hand-over to the SDK
            if is_clock and len(data) >= 12:
                log_ns = header_stamp_ns(data)
                clock.observe(log_ns, from_clock=True)
            else:
                log_ns = log_time_ns(data, stamped, clock)
            if log is not None:
                log(data, log_ns)
                backlog = served.backlog
                if backlog is not None:
                    backlog.append((data, log_ns, channel.has_sinks()))
            if latched:
                kept.append((data, log_ns))
            served.count += 1
            if is_clock:
                self._tell_time()

        served.subscription = self.create_subscription(
            message_class(served.type_name), served.topic, on_message,
            qos_for_topic(served.topic), raw=True)

    def _unsubscribe(self, served: _Served):
        self.destroy_subscription(served.subscription)
        served.subscription = None

    # --- services ---------------------------------------------------------------------------
    def _discover_services(self):
        present = {}
        for name, types in self.get_service_names_and_types():
            if serves_service(name, types):
                present[name] = types[0]
        for name in [n for n in self.offered_services if n not in present]:
            _type, client, _service = self.offered_services.pop(name)
            self.server.remove_services([name])
            self.destroy_client(client)
        for name, service_type in present.items():
            if name in self.offered_services:
                continue
            try:
                self._offer_service(name, service_type)
            except ValueError as err:
                self.get_logger().warning(f"not offering service {name}: {err}")
                self.offered_services[name] = (service_type, None, None)

    def _offer_service(self, name: str, service_type: str):
        package, _, type_ = service_type.split("/")
        try:
            srv = getattr(importlib.import_module(f"{package}.srv"), type_)
        except (ImportError, AttributeError):
            raise ValueError(f"service type {service_type} cannot be imported") from None
        texts = service_definitions(service_type)
        client = self.create_client(srv, name)

        def schema(encoding, type_name, text):
            return foxglove.MessageSchema(encoding=encoding, schema=foxglove.Schema(
                name=type_name, encoding="ros2msg", data=text.encode()))

        service = foxglove.Service(
            name, schema=foxglove.ServiceSchema(
                name=service_type,
                request=schema("cdr", texts.request_name, texts.request),
                response=schema("cdr", texts.response_name, texts.response)),
            handler=lambda request: self._call_service(srv, client, request))
        self.server.add_services([service])
        self.offered_services[name] = (service_type, client, service)

    def _call_service(self, srv, client, request) -> bytes:
        """A protocol service call (in an SDK thread): decode the CDR request, call through the
        node's thread, encode the answer; an exception becomes the call's failure message."""
        if request.encoding != "cdr":
            raise ValueError(f"unsupported encoding {request.encoding!r} (cdr only)")
        ros_request = deserialize_message(request.payload, srv.Request)

        def call(done):
            if not client.service_is_ready():
                raise ValueError(f"service {client.srv_name} is not available")
            future = client.call_async(ros_request)
            future.add_done_callback(lambda f: done.set_result(f.result()))

        try:
            response = self._submit(call).result(timeout=SERVICE_TIMEOUT_S)
        except concurrent.futures.TimeoutError:
            raise TimeoutError(f"{client.srv_name} did not answer in "
                               f"{SERVICE_TIMEOUT_S:g} s") from None
        return serialize_message(response)

    # --- parameters -------------------------------------------------------------------------
    def _discover_nodes(self):
        me = self.get_fully_qualified_name()
        present = {node_fqn(namespace, name)
                   for name, namespace in self.get_node_names_and_namespaces()
                   if not name.startswith("_")} - {me}
        with self.parameters_lock:
            for fqn in present:
                self.nodes.setdefault(fqn, _NodeParameters())
            for fqn in [f for f in self.nodes if f not in present]:
                del self.nodes[fqn]   # a node that has gone: its parameters (and a fetch that
                #                       will not be answered) with it
        for fqn, node in list(self.nodes.items()):
            if node.state == "new":
                node.tries += 1
                self._fetch_parameters(fqn, node)
        self._update_fetched()

    def _update_fetched(self):
        with self.parameters_lock:
            pending = any(n.state != "done" for n in self.nodes.values())
        (self.parameters_fetched.clear if pending else self.parameters_fetched.set)()

    def _fetch_parameters(self, fqn: str, node: _NodeParameters):
        """List -> describe + get, all asynchronous (the node's thread never waits)."""
        lister = self.create_client(ListParameters, f"{fqn}/list_parameters")
        if not lister.service_is_ready():
            self.destroy_client(lister)
            if node.tries >= PARAMETER_FETCH_TRIES:   # no parameter services: nothing to show
                node.state = "done"
            return
        node.state = "fetching"
        describer = self.create_client(DescribeParameters, f"{fqn}/describe_parameters")
        getter = self.create_client(GetParameters, f"{fqn}/get_parameters")
        clients = (lister, describer, getter)

        def finish():
            for client in clients:
                self.destroy_client(client)
            node.state = "done"
            self._update_fetched()
            self._publish_parameters([parameter_name(fqn, n) for n in node.values])

        def listed(future):
            names = list(future.result().result.names) if future.result() else []
            if not names:
                finish()
                return
            answers = {}

            def answered(kind, f):
                answers[kind] = f.result()
                if len(answers) < 2:
                    return
                with self.parameters_lock:
                    for name, described in zip(names, answers["describe"].descriptors
                                               if answers["describe"] else []):
                        node.declared[name] = (described.type, described.read_only)
                    for name, value in zip(names, answers["get"].values
                                           if answers["get"] else []):
                        node.values[name] = (value.type, parameter_value_to_python(value))
                finish()

            describer.call_async(DescribeParameters.Request(names=names)).add_done_callback(
                lambda f: answered("describe", f))
            getter.call_async(GetParameters.Request(names=names)).add_done_callback(
                lambda f: answered("get", f))

        lister.call_async(ListParameters.Request()).add_done_callback(listed)

    def _on_parameter_event(self, event: ParameterEvent):
        fqn = event.node
        if fqn == self.get_fully_qualified_name():
            return
        changed = []
        with self.parameters_lock:
            node = self.nodes.setdefault(fqn, _NodeParameters())
            for parameter in list(event.new_parameters) + list(event.changed_parameters):
                value = parameter.value
                node.values[parameter.name] = (value.type, parameter_value_to_python(value))
                node.declared.setdefault(parameter.name, (value.type, False))
                changed.append(parameter_name(fqn, parameter.name))
            for parameter in event.deleted_parameters:
                node.values.pop(parameter.name, None)
                node.declared.pop(parameter.name, None)
        self._publish_parameters(changed)

    def _publish_parameters(self, names):
        parameters = [p for p in (self._protocol_parameter(n) for n in names) if p is not None]
        if parameters and not self.closed:
            self.server.publish_parameter_values(parameters)

    def _lookup(self, full_name: str):
        """``(node, name, declared type, read only, value)`` of a parameter, or None."""
        try:
            fqn, name = split_parameter_name(full_name)
        except ValueError:
            return None
        with self.parameters_lock:
            node = self.nodes.get(fqn)
            if node is None or name not in node.values and name not in node.declared:
                return None
            value_type, value = node.values.get(name, (0, None))
            declared, read_only = node.declared.get(name, (value_type, False))
        return fqn, name, declared or value_type, read_only, value

    def _protocol_parameter(self, full_name: str):
        found = self._lookup(full_name)
        if found is None:
            return None
        _fqn, _name, type_id, _read_only, value = found
        if value is None:
            return foxglove.Parameter(full_name)
        value, hint = to_protocol_value(type_id, value)
        return foxglove.Parameter(full_name, value=value, type=_HINTS.get(hint))

    def _get_parameters(self, names):
        """In an SDK thread: the cached values (``/parameter_events`` keeps them current),
        after the first fetch from every node has finished (at most ``PARAMETERS_WAIT_S``)."""
        self.parameters_fetched.wait(PARAMETERS_WAIT_S)
        if not names:
            with self.parameters_lock:
                names = [parameter_name(fqn, n) for fqn, node in self.nodes.items()
                         for n in node.values]
        return [p for p in (self._protocol_parameter(n) for n in names) if p is not None]

    def _set_parameters(self, parameters):
        """In an SDK thread: each parameter goes to its node's ``set_parameters``; a refusal
        (ours or the node's validation) goes to the clients as a warning status with the
        reason, and the answer carries the value the node keeps."""
        refusals, pending = [], []
        for parameter in parameters:
            found = self._lookup(parameter.name)
            try:
                if found is None:
                    raise ValueError(f"{parameter.name}: no such parameter in the graph")
                fqn, name, type_id, read_only, _value = found
                if read_only:
                    raise ValueError(f"{parameter.name}: read-only")
                value = from_protocol_value(parameter.name, type_id, parameter.get_value())
                message = RosParameter(name, RosParameter.Type(type_id),
                                       value).to_parameter_msg()
            except (ValueError, TypeError) as err:
                refusals.append(str(err))
                continue
            pending.append((parameter.name, fqn, name, type_id, value,
                            self._submit(lambda done, fqn=fqn, m=message:
                                         self._start_set(fqn, m, done))))
        for full_name, fqn, name, type_id, value, done in pending:
            try:
                successful, reason = done.result(timeout=SET_TIMEOUT_S)
            except concurrent.futures.TimeoutError:
                successful, reason = False, f"{fqn} did not answer in {SET_TIMEOUT_S:g} s"
            except Exception as err:
                successful, reason = False, str(err)
            if successful:
                with self.parameters_lock:
                    node = self.nodes.get(fqn)
                    if node is not None:
                        node.values[name] = (type_id, value)
            else:
                refusals.append(f"{full_name}: {reason}")
        for reason in refusals:
            self.get_logger().info(f"parameter not set: {reason}")
            self.server.publish_status(f"parameter not set: {reason}",
                                       foxglove.StatusLevel.Warning)
        answer = [self._protocol_parameter(p.name) for p in parameters]
        return [p if p is not None else foxglove.Parameter(q.name)
                for p, q in zip(answer, parameters)]

    def _start_set(self, fqn: str, message, done):
        client = self.create_client(SetParameters, f"{fqn}/set_parameters")
        if not client.service_is_ready():
            self.destroy_client(client)
            raise ValueError(f"{fqn} offers no set_parameters service")

        def answered(future):
            self.destroy_client(client)
            result = future.result()
            if result is None or not result.results:
                done.set_result((False, f"{fqn} gave no answer"))
            else:
                done.set_result((result.results[0].successful, result.results[0].reason))

        client.call_async(SetParameters.Request(parameters=[message])).add_done_callback(
            answered)

    # --- run and end ------------------------------------------------------------------------
    def spin(self):
        """Run on its own (``run_node``): the EventsExecutor dispatches every callback within
        one call until a never-completed future times out, instead of one Python round trip
        per message (``spin_once``); it returns every ``SPIN_TIMEOUT_S`` to see a stop
        request. Composed in a container, the container's loop runs the callbacks instead."""
        executor = make_executor()
        executor.add_node(self)
        never = Future()
        while not stop_requested():
            executor.spin_until_future_complete(never, timeout_sec=SPIN_TIMEOUT_S)

    def close(self):
        """Stop the server (clients see the connection close), then report the counts."""
        self.closed = True
        counts = {t: s.count for t, s in self.served.items() if s is not None and s.count}
        self.server.stop()
        while True:   # requests still queued fail instead of waiting for their time-out
            try:
                _job, done = self.jobs.get_nowait()
            except queue.Empty:
                break
            if not done.done():
                done.set_exception(RuntimeError("the bridge is shutting down"))
        self.get_logger().info(f"bridge closed: {sum(counts.values())} messages forwarded"
                               + "".join(f", {t} {n}" for t, n in sorted(counts.items())))


def main(args=None):
    raise SystemExit(run_node(Bridge, args))


if __name__ == "__main__":
    main()
