"""The ``rig`` node: the lab's real-time target, publishing the sample loop block by block.

It owns the sample loop of one stage (``sample_loop.StageLoop``: one axis, or several coupled
axes) and never waits on ROS inside a block. Each axis publishes under its own namespace: the
rig's own for a rig of one unnamed axis, ``/AXIS/`` for a stage's axes (``axes``). Between
blocks it publishes per axis ``sensor`` (every block), ``truth`` (on change), ``scalars`` (the
last samples and the tracking error since the previous ``scalars``, for live plotters) and
``diagnostics``, a stage's ``scan`` (the grating's height at the probe, when it scans one),
and ``/clock``, the periodic ones at most every ``clock_period_s`` / ``scalars_period_s`` of
simulated time; it applies the tunings and modes that arrived, and paces itself (DESIGN.md,
Pacing):

- ``lockstep``: after block k it waits until each peer in each axis's ``lockstep_peers`` has
  answered block k (the controller only when estimate k converged; ``lockstep.py``). A peer
  silent for ``lockstep_timeout_s`` is reported and no longer waited for until it answers
  again.
- ``realtime``: block k goes out at ``t0 + (k + 1) * block length``; a block finished after its
  deadline is a deadline miss, counted and published in diagnostics.
- ``fast``: free running.

Before block 0 it waits until every lockstep peer and every node named in
``wait_for_readers`` has matched the run's publishers (``nanopos_common.matching``); a named
reader still missing after ``startup_timeout_s`` stops the rig with an error, since the run
it asked to hear would be incomplete. At the end it waits for its readers' acknowledgements
(``nanopos_common.acks``).
"""
from __future__ import annotations

import array
import math
import time

import numpy as np
import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from rclpy._rclpy_pybind11 import RCLError
from rclpy.node import Node
from rclpy.task import Future
from rosgraph_msgs.msg import Clock

from nanopos_common.acks import wait_for_acks
from nanopos_common.cdr import estimate_block_converged, read_mode, write_sensor_block
from nanopos_common.diagnostics import diagnostic_array
from nanopos_common.entry import StartupError, make_executor, run_node, stop_requested
from nanopos_common.matching import SERVICE, node_fqn, publishers_unmatched, subscriptions_unmatched
from nanopos_common.params import declare_schema
from nanopos_common.qos import BLOCKS, DEFAULT, EVENTS, LATCHED
from nanopos_common.stamps import stamp
from nanopos_controller.laws import get_law
from nanopos_interfaces.msg import (
    BlockScalars,
    ControllerTuning,
    ModalParameters,
    ParameterEstimate,
    ScanBlock,
    SensorBlock,
    SupervisorMode,
)
from nanopos_interfaces.srv import EndpointsMatched

from .lockstep import LockstepBarrier, Pacer
from .rig_settings import (
    RUNTIME_PARAMETERS,
    STAGE_PARAMETERS,
    build_stage_loop,
    rig_schema,
    stage_settings,
)

__all__ = ["Rig", "main"]

STOP_CHECK_S = 0.1   # the lockstep wait looks for a stop request and its time-out this often
MATCH_POLL_S = 0.02  # before block 0, how often the peers and readers are asked again
# what each lockstep peer publishes, relative to the axis namespace
PEER_TOPICS = {"estimator": ("estimate", "diagnostics"), "controller": ("tuning", "diagnostics"),
               "supervisor": ("mode",)}
ANSWER_TOPICS = {"estimator": "estimate", "supervisor": "mode", "controller": "tuning"}
# what each lockstep peer reads of the rig's topics, whatever the graph shows of it yet
PEER_READS = {"estimator": ("sensor",), "supervisor": ("sensor",), "controller": ()}
AXIS_TOPICS = ("sensor", "scalars", "truth", "diagnostics")   # each axis's, under its prefix


def _every_blocks(period_s: float, block_s: float) -> int:
    """Publish every this many blocks to stay at most ``period_s`` apart (0: every block)."""
    return max(1, math.floor(period_s / block_s + 1e-9))


def _doubles(values: np.ndarray) -> array.array:
    out = array.array("d")
    out.frombytes(np.ascontiguousarray(values, dtype=np.float64).tobytes())
    return out


class _Axis:
    """One axis of the rig's stage on the graph: its topics, its lockstep barrier, its counts."""

    def __init__(self, rig: "Rig", index: int, name: str, prefix: str, settings):
        self.index, self.name, self.prefix, self.settings = index, name, prefix, settings
        self.namespace = rig.get_namespace() if name == "" else f"/{name}"
        self.sensor_pub = rig.create_publisher(SensorBlock, prefix + "sensor", BLOCKS)
        self.truth_pub = rig.create_publisher(ModalParameters, prefix + "truth", LATCHED)
        self.scalars_pub = rig.create_publisher(BlockScalars, prefix + "scalars", BLOCKS)
        self.diagnostics_pub = rig.create_publisher(DiagnosticArray, prefix + "diagnostics",
                                                    DEFAULT)
        self.barrier = LockstepBarrier()
        self.counts = {"blocks_published": 0, "clock_published": 0, "scalars_published": 0,
                       "tunings_applied": 0, "tunings_refused": 0, "mode_changes": 0,
                       "deadline_misses": 0, "peer_timeouts": 0}
        self.error_square_sum_v2, self.error_count = 0.0, 0
        rig.create_subscription(ParameterEstimate, prefix + "estimate",
                                lambda data: rig._on_estimate(self, data), EVENTS, raw=True)
        rig.create_subscription(SupervisorMode, prefix + "mode",
                                lambda data: rig._on_mode(self, data), LATCHED, raw=True)
        rig.create_subscription(ControllerTuning, prefix + "tuning",
                                lambda msg: rig._on_tuning(self, msg), LATCHED)

    @property
    def publishers(self):
        return (self.sensor_pub, self.truth_pub, self.scalars_pub, self.diagnostics_pub)

    def topic(self, rig: "Rig", name: str) -> str:
        return rig.resolve_topic_name(self.prefix + name)


class Rig(Node):
    def __init__(self, executor=None, **node_options):
        """``executor``: the one to spin in the loop (a container's, shared with the nodes
        composed with the rig; by default its own). ``node_options``: rclpy ``Node`` keyword
        arguments (a container's node-local ROS arguments)."""
        super().__init__("rig", **node_options)
        axes_parameter = next(p for p in STAGE_PARAMETERS if p.name == "axes")
        axes = declare_schema(self, (axes_parameter,),
                              lambda v: stage_settings({"axes": v["axes"]}))["axes"]
        schema = tuple(p for p in rig_schema(axes) if p.name != "axes")
        values = declare_schema(self, schema, lambda v: stage_settings({**v, "axes": axes}),
                                read_only=[p.name for p in schema
                                           if p.name.rpartition(".")[2] not in RUNTIME_PARAMETERS])
        self.settings = stage_settings({**values, "axes": axes})
        first = self.settings.first
        self.loop = build_stage_loop(self.settings)
        self.loop.warm_up()
        self.axes = [_Axis(self, i, name, self.settings.topic_prefix(name), axis)
                     for i, (name, axis) in enumerate(self.settings.axes.items())]
        self.clock_pub = self.create_publisher(Clock, "/clock", BLOCKS)
        self.scan_pub = (self.create_publisher(ScanBlock, "scan", BLOCKS)
                         if self.settings.grating is not None else None)
        self.runtime = {name: values[name] for name in values
                        if name.rpartition(".")[2] in RUNTIME_PARAMETERS}
        self._wait_for_runtime_peers()
        self.add_post_set_parameters_callback(self._on_parameters_set)
        self.executor_ = make_executor() if executor is None else executor
        self.executor_.add_node(self)
        self.lockstep_wait_s = 0.0
        self.answers = None     # (block, Future) while the lockstep wait is on
        self.finished = False
        self.callbacks_run = 0
        self.last_diagnostics_wall_s = 0.0
        block_s = first.block_size * first.sample_time_s
        self.pacer = Pacer(block_s)
        self.clock_every = _every_blocks(first.clock_period_s, block_s)
        self.scalars_every = _every_blocks(first.scalars_period_s, block_s)
        described = ", ".join(f"{a.namespace} {a.settings.plant.n_modes}-mode "
                              f"{self.loop.axes[a.index].law.name}" for a in self.axes)
        self.get_logger().info(
            f"rig: {described}; {1 / first.sample_time_s:g} Hz, blocks of {first.block_size}, "
            f"{first.pacing} pacing")

    def _axis_key(self, axis: _Axis, name: str) -> str:
        return f"{axis.name}.{name}" if axis.name else name

    def _wait_for_runtime_peers(self):
        for axis in self.axes:
            axis.barrier.wait_for(self.runtime[self._axis_key(axis, "lockstep_peers")])

    def _on_parameters_set(self, parameters):
        for parameter in parameters:
            if parameter.name in self.runtime:
                value = parameter.value
                self.runtime[parameter.name] = list(value) if isinstance(value, (list, tuple)) \
                    else value
        self._wait_for_runtime_peers()

    # --- answers from the peers -------------------------------------------------------------
    def _on_estimate(self, axis: _Axis, data: bytes):
        """An estimate's CDR bytes (``nanopos_common.cdr``): only its block and flag count."""
        self.callbacks_run += 1
        block, converged = estimate_block_converged(data)
        self._came_back(axis, "estimator", axis.barrier.estimate(block, converged), block)
        self._wake_if_answered()

    def _on_mode(self, axis: _Axis, data: bytes):
        """A mode's CDR bytes (``nanopos_common.cdr``)."""
        self.callbacks_run += 1
        msg = read_mode(data)
        self._came_back(axis, "supervisor", axis.barrier.answered("supervisor", msg.block),
                        msg.block)
        self._wake_if_answered()
        # against the mode of the next block: open then closed within one block stays closed
        if msg.mode != self.loop.axes[axis.index].next_mode:
            try:
                self.loop.request_mode(axis.index, msg.mode, msg.identification_std_v)
            except ValueError as err:
                self.get_logger().warning(f"{axis.namespace}: mode refused: {err}")
                return
            axis.counts["mode_changes"] += 1

    def _on_tuning(self, axis: _Axis, msg: ControllerTuning):
        self.callbacks_run += 1
        self._came_back(axis, "controller", axis.barrier.answered("controller", msg.block),
                        msg.block)
        self._wake_if_answered()
        if not msg.accepted:
            return
        try:
            law = get_law(msg.scheme)
            self.loop.request_tuning(axis.index, msg.scheme,
                                     law.params_from(msg.names, msg.values))
        except ValueError as err:
            axis.counts["tunings_refused"] += 1
            self.get_logger().warning(f"{axis.namespace}: tuning refused by the rig: {err}")
            return
        axis.counts["tunings_applied"] += 1

    def _came_back(self, axis: _Axis, peer_name: str, came_back: bool, block: int):
        if came_back:
            self.get_logger().info(f"{axis.namespace}: lockstep peer {peer_name} is back "
                                   f"(block {block})")

    # --- the run ----------------------------------------------------------------------------
    def _pending(self, block: int):
        return [(axis, peer) for axis in self.axes for peer in axis.barrier.pending(block)]

    def _wait_for_peers(self, block: int):
        """Spin until every present peer of every axis has answered ``block``: the executor
        runs callbacks until the answer callbacks complete a future (``_wake_if_answered``),
        so the whole wait is one call into the executor rather than one ``spin_once`` per
        callback (docs/performance.md); it returns every ``STOP_CHECK_S`` to see a stop
        request and the time-out. What arrived before the last answer has been handled on the
        way; when nothing was waited for, the queue is drained instead."""
        timeout_s = self.runtime["lockstep_timeout_s"]
        start = time.perf_counter()
        # the controller's need depends on the estimate: both are checked after each answer
        pending = self._pending(block)
        if not pending:
            self._drain()
        else:
            self.answers = (block, Future())
            while pending and not stop_requested():
                left_s = timeout_s - (time.perf_counter() - start)
                if left_s <= 0.0:
                    self._time_out(pending, block, timeout_s)
                    break
                self.executor_.spin_until_future_complete(
                    self.answers[1], timeout_sec=min(left_s, STOP_CHECK_S))
                pending = self._pending(block)
            self.answers = None
        self.lockstep_wait_s += time.perf_counter() - start
        for axis in self.axes:
            axis.barrier.block_done(block)

    def _wake_if_answered(self):
        """Complete the lockstep wait's future once the block waited for is fully answered."""
        if self.answers is not None:
            block, future = self.answers
            if not future.done() and not self._pending(block):
                future.set_result(block)

    def _time_out(self, pending, block: int, timeout_s: float):
        for axis, peer in pending:
            axis.barrier.time_out([peer])
            axis.counts["peer_timeouts"] += 1
            self.get_logger().warning(
                f"{axis.namespace}: lockstep peer {peer.name} silent for {timeout_s:g} s at "
                f"block {block}; running on without it until it answers again")

    def _drain(self, limit: int = 64):
        """Run the callbacks already waiting (answers, tunings, modes), without blocking: also
        when no peer is waited for, so that absent peers are heard when they come back."""
        for _ in range(limit):
            before = self.callbacks_run
            self.executor_.spin_once(timeout_sec=0.0)
            if self.callbacks_run == before:
                return

    def _peer_nodes(self) -> dict[tuple[str, str], list[str]]:
        """Each axis's lockstep peers' nodes, by ``(axis, peer)``: those publishing its answer
        topic (any name: a user's own estimator is a peer as much as ours)."""
        me = self.get_fully_qualified_name()
        return {(axis.name, name): sorted({node_fqn(i.node_namespace, i.node_name) for i in
                                           self.get_publishers_info_by_topic(
                                               axis.topic(self, ANSWER_TOPICS[name]))
                                           if i.node_namespace.startswith("/")} - {me})
                for axis in self.axes for name in axis.barrier.waited_for}

    def _node_endpoints(self, fqn: str, kind: str) -> list[str]:
        """The names of ``fqn``'s services or subscriptions in the graph (none while it is not
        in it: the graph may list an endpoint before its node)."""
        namespace, name = fqn.rsplit("/", 1)
        lookup = {"services": self.get_service_names_and_types_by_node,
                  "subscriptions": self.get_subscriber_names_and_types_by_node}[kind]
        try:
            return [topic for topic, _ in lookup(name, namespace or "/")]
        except RCLError:
            return []

    def _offers_matching(self, fqn: str) -> bool:
        return f"{fqn}/{SERVICE}" in self._node_endpoints(fqn, "services")

    def _own_topics(self) -> list[str]:
        topics = [a.topic(self, t) for a in self.axes for t in AXIS_TOPICS] + ["/clock"]
        if self.scan_pub is not None:
            topics.append(self.resolve_topic_name("scan"))
        return topics

    def _wait_for_start(self):
        """Wait until every lockstep peer has answered-topic publishers, the named readers and
        the peers have matched every publisher of the run (they answer
        ``~/endpoints_matched``; a peer that does not offer it is checked from the rig's side
        only), and the rig's own publishers and subscriptions have matched theirs."""
        timeout_s = self.get_parameter("startup_timeout_s").value
        me = self.get_fully_qualified_name()
        named = list(self.settings.first.wait_for_readers)
        axes = {axis.name: axis for axis in self.axes}
        clients, answers, pending = {}, {}, {}
        start = time.perf_counter()
        while not stop_requested():
            missing = {}
            peers = self._peer_nodes()
            for (axis_name, peer), nodes in peers.items():
                if not nodes:
                    missing[f"{axes[axis_name].namespace}/{peer}"] = (
                        f"no publisher of {axes[axis_name].topic(self, ANSWER_TOPICS[peer])}")
            mine = self._own_topics()
            pairs = [(topic, me) for topic in mine]
            pairs += [(axes[axis_name].topic(self, t), node)
                      for (axis_name, peer), nodes in peers.items()
                      for node in nodes for t in PEER_TOPICS[peer]]
            request = EndpointsMatched.Request(topics=[t for t, _ in pairs],
                                               publishers=[p for _, p in pairs])
            peer_nodes = list(dict.fromkeys(n for nodes in peers.values() for n in nodes))
            asked = named + [n for n in peer_nodes if n not in named and self._offers_matching(n)]
            reads: dict[str, list[str]] = {}
            for reader in asked:
                if reader not in clients:
                    clients[reader] = self.create_client(EndpointsMatched, f"{reader}/{SERVICE}")
                future = pending.get(reader)
                if future is not None and future.done():
                    answers[reader] = future.result()
                    del pending[reader]
                answer = answers.get(reader)
                if answer is not None and answer.ready:
                    reads[reader] = list(answer.reads)
                    continue
                if reader not in pending and clients[reader].service_is_ready():
                    pending[reader] = clients[reader].call_async(request)
                missing[reader] = answer.missing if answer is not None else "not seen"
            for (axis_name, peer), nodes in peers.items():
                for node in nodes:    # what the role reads, and what the graph shows it reads
                    seen = reads.get(node) if node in asked else [
                        t for t in self._node_endpoints(node, "subscriptions") if t in mine]
                    reads[node] = sorted(set(seen or []) | set(reads.get(node, []))
                                         | {axes[axis_name].topic(self, t)
                                            for t in PEER_READS[peer]})
            own, _ = subscriptions_unmatched(self, [
                (axes[axis_name].topic(self, ANSWER_TOPICS[peer]), node)
                for (axis_name, peer), nodes in peers.items() for node in nodes])
            own += publishers_unmatched(self, [(topic, reader) for reader, topics in
                                               reads.items() for topic in topics])
            if own:
                missing[me] = "; ".join(own)
            if not missing:
                break
            if time.perf_counter() - start > timeout_s:
                text = "; ".join(f"{name}: {why}" for name, why in missing.items())
                absent = [r for r in named if r in missing]
                if absent:
                    raise StartupError(f"not starting: after {timeout_s:g} s, readers "
                                       f"{', '.join(absent)} have not matched the run ({text})")
                self.get_logger().warning(f"starting without all peers matched after "
                                          f"{timeout_s:g} s: {text}")
                break
            self.executor_.spin_once(timeout_sec=MATCH_POLL_S)
        for client in clients.values():
            self.destroy_client(client)

    def _publish_truth(self, axis: _Axis, change):
        omega, zeta, sigma = change.plant.arrays()
        msg = ModalParameters(first_sample=change.first_sample, omega_n_rad_s=_doubles(omega),
                              zeta=_doubles(zeta), sigma=_doubles(sigma),
                              static_gain=change.plant.static_gain, reason=change.reason)
        msg.header.stamp = stamp(change.first_sample * self.loop.sample_time_s)
        msg.header.frame_id = axis.namespace
        axis.truth_pub.publish(msg)

    def _publish_block(self, axis: _Axis, block):
        """Truth changes, then the block (what the peers answer), written as its CDR bytes
        (``nanopos_common.cdr``)."""
        for change in block.plant_changes:
            self._publish_truth(axis, change)
        sample_time_s = self.loop.sample_time_s
        axis.sensor_pub.publish(write_sensor_block(
            "", block.first_sample * sample_time_s, block.index, block.first_sample,
            sample_time_s, block.mode, block.scheme, block.reference, block.actuator_v,
            block.sensor_v))
        axis.counts["blocks_published"] += 1

    def _publish_scalars(self, axis: _Axis, block, last: bool):
        """``scalars`` when their period is up (and after the last block)."""
        t_first_s = block.first_sample * self.loop.sample_time_s
        error = block.sensor_v - block.reference
        axis.error_square_sum_v2 += float(np.dot(error, error))
        axis.error_count += len(error)
        if last or (block.index + 1) % self.scalars_every == 0:
            scalars = BlockScalars(
                block=block.index, reference_v=float(block.reference[-1]),
                actuator_v=float(block.actuator_v[-1]), sensor_v=float(block.sensor_v[-1]),
                tracking_error_v=float(error[-1]),
                tracking_error_rms_v=math.sqrt(axis.error_square_sum_v2 / axis.error_count))
            scalars.header.stamp = stamp(t_first_s + (len(error) - 1) * self.loop.sample_time_s)
            axis.scalars_pub.publish(scalars)
            axis.counts["scalars_published"] += 1
            axis.error_square_sum_v2, axis.error_count = 0.0, 0

    def _publish_stage_block(self, stage_block, last: bool):
        """Every axis's block first (what the peers answer), the scan, then ``/clock`` and each
        axis's ``scalars`` when their period is up (and after the last block)."""
        for axis, block in zip(self.axes, stage_block.axes):
            self._publish_block(axis, block)
        if self.scan_pub is not None:
            msg = ScanBlock(block=stage_block.index, first_sample=stage_block.first_sample,
                            sample_time_s=self.loop.sample_time_s,
                            axes=[a.name for a in self.axes],
                            height=_doubles(stage_block.height),
                            position=_doubles(np.concatenate([b.position
                                                              for b in stage_block.axes])))
            msg.header.stamp = stamp(stage_block.first_sample * self.loop.sample_time_s)
            self.scan_pub.publish(msg)
        if last or (stage_block.index + 1) % self.clock_every == 0:
            self.clock_pub.publish(Clock(clock=stamp(stage_block.first_sample
                                                     * self.loop.sample_time_s)))
            for axis in self.axes:
                axis.counts["clock_published"] += 1
        for axis, block in zip(self.axes, stage_block.axes):
            self._publish_scalars(axis, block, last)

    def _publish_diagnostics(self, final: bool = False):
        now = time.perf_counter()
        if not final and now - self.last_diagnostics_wall_s < 1.0:
            return
        self.last_diagnostics_wall_s = now
        first = self.settings.first
        sim_s = self.loop.sample_index * self.loop.sample_time_s
        wall_s = max(now - self.pacer.start_s, 1e-9)
        published = self.axes[0].counts["blocks_published"]
        total = first.total_blocks
        self.get_logger().info(
            f"progress: block {published}"
            + (f"/{total} ({100 * published / total:.0f} %)" if total else "")
            + f", {sim_s:.3f} s simulated, real-time factor {sim_s / wall_s:.2f}")
        for axis in self.axes:
            values = dict(axis.counts, clock_period_s=f"{first.clock_period_s:g}",
                          scalars_period_s=f"{first.scalars_period_s:g}",
                          sim_time_s=f"{sim_s:.6f}", wall_time_s=f"{wall_s:.3f}",
                          real_time_factor=f"{sim_s / wall_s:.3f}",
                          lockstep_wait_s=f"{self.lockstep_wait_s:.3f}",
                          absent_peers=",".join(axis.barrier.absent()),
                          finished=str(final).lower())
            level = (DiagnosticStatus.WARN if axis.counts["deadline_misses"]
                     else DiagnosticStatus.OK)
            axis.diagnostics_pub.publish(diagnostic_array(
                stamp(sim_s), f"{axis.namespace.rstrip('/')}/rig", values, level=level,
                message="finished" if final else "running"))

    def spin(self):
        first = self.settings.first
        total = first.total_blocks
        self._wait_for_start()
        for axis in self.axes:
            self._publish_truth(axis, self.loop.axes[axis.index].plant_changes[0])
        self.pacer.start(time.perf_counter())
        k = 0
        while rclpy.ok() and not stop_requested() and (total == 0 or k < total):
            stage_block = self.loop.run_stage_block(first.block_size)
            pacing = self.runtime["pacing"]
            if pacing == "realtime":
                if self.pacer.late(k, time.perf_counter()):
                    for axis in self.axes:
                        axis.counts["deadline_misses"] += 1
                due_s = self.pacer.due_s(k)
                while time.perf_counter() < due_s and not stop_requested():
                    self.executor_.spin_once(timeout_sec=max(0.0, due_s - time.perf_counter()))
            self._publish_stage_block(stage_block, last=total > 0 and k == total - 1)
            if pacing == "lockstep":
                self._wait_for_peers(stage_block.index)
            else:
                self._drain()
            self._publish_diagnostics()
            k += 1
        if stop_requested():
            return    # stopped early: close() reports the counts
        self.clock_pub.publish(Clock(clock=stamp(self.loop.sample_index
                                                  * self.loop.sample_time_s)))
        for axis in self.axes:
            axis.counts["clock_published"] += 1
        self._publish_diagnostics(final=True)
        self.finished = True
        self.get_logger().info(
            f"rig finished: {self.axes[0].counts['blocks_published']} blocks, "
            f"{self.loop.sample_index * self.loop.sample_time_s:.3f} s simulated")

    def close(self):
        """Report the final counts (also when stopped early), then wait until the reliable
        readers have acknowledged everything."""
        if not self.finished:
            self._publish_diagnostics(final=True)
        publishers = [p for axis in self.axes for p in axis.publishers] + [self.clock_pub]
        if self.scan_pub is not None:
            publishers.append(self.scan_pub)
        wait_for_acks(self, publishers)


def main(args=None):
    raise SystemExit(run_node(Rig, args))


if __name__ == "__main__":
    main()
