"""The ``rig`` node: the lab's real-time target, publishing the sample loop block by block.

It owns the sample loop (``sample_loop.SampleLoop``) and never waits on ROS inside a block.
Between blocks it publishes ``sensor`` (every block), ``truth`` (on change), and ``/clock``
and ``scalars`` (the last samples and the tracking error since the previous ``scalars``, for
live plotters) at most every ``clock_period_s`` / ``scalars_period_s`` of simulated time; it
applies the tunings and modes that arrived, and paces itself (DESIGN.md, Pacing):

- ``lockstep``: after block k it waits until each peer in ``lockstep_peers`` has answered block
  k (the controller only when estimate k converged). A peer silent for ``lockstep_timeout_s`` is
  reported and no longer waited for until it answers again.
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
    SensorBlock,
    SupervisorMode,
)
from nanopos_interfaces.srv import EndpointsMatched

from .lockstep import LockstepBarrier, Pacer
from .rig_settings import RIG_PARAMETERS, RUNTIME_PARAMETERS, build_loop, rig_settings

__all__ = ["Rig", "main"]

STOP_CHECK_S = 0.1   # the lockstep wait looks for a stop request and its time-out this often
MATCH_POLL_S = 0.02  # before block 0, how often the peers and readers are asked again
# what each lockstep peer publishes, relative to the axis namespace
PEER_TOPICS = {"estimator": ("estimate", "diagnostics"), "controller": ("tuning", "diagnostics"),
               "supervisor": ("mode",)}
ANSWER_TOPICS = {"estimator": "estimate", "supervisor": "mode", "controller": "tuning"}
# what each lockstep peer reads of the rig's topics, whatever the graph shows of it yet
PEER_READS = {"estimator": ("sensor",), "supervisor": ("sensor",), "controller": ()}
RIG_TOPICS = ("sensor", "scalars", "truth", "/clock", "diagnostics")


def _every_blocks(period_s: float, block_s: float) -> int:
    """Publish every this many blocks to stay at most ``period_s`` apart (0: every block)."""
    return max(1, math.floor(period_s / block_s + 1e-9))


def _doubles(values: np.ndarray) -> array.array:
    out = array.array("d")
    out.frombytes(np.ascontiguousarray(values, dtype=np.float64).tobytes())
    return out


class Rig(Node):
    def __init__(self, executor=None, **node_options):
        """``executor``: the one to spin in the loop (a container's, shared with the nodes
        composed with the rig; by default its own). ``node_options``: rclpy ``Node`` keyword
        arguments (a container's node-local ROS arguments)."""
        super().__init__("rig", **node_options)
        values = declare_schema(self, RIG_PARAMETERS, rig_settings,
                                read_only=[p.name for p in RIG_PARAMETERS
                                           if p.name not in RUNTIME_PARAMETERS])
        self.settings = rig_settings(values)
        self.loop = build_loop(self.settings)
        self.loop.warm_up()
        self.sensor_pub = self.create_publisher(SensorBlock, "sensor", BLOCKS)
        self.truth_pub = self.create_publisher(ModalParameters, "truth", LATCHED)
        self.scalars_pub = self.create_publisher(BlockScalars, "scalars", BLOCKS)
        self.clock_pub = self.create_publisher(Clock, "/clock", BLOCKS)
        self.diagnostics_pub = self.create_publisher(DiagnosticArray, "diagnostics", DEFAULT)
        self.barrier = LockstepBarrier()
        self.create_subscription(ParameterEstimate, "estimate", self._on_estimate, EVENTS)
        self.create_subscription(SupervisorMode, "mode", self._on_mode, LATCHED)
        self.create_subscription(ControllerTuning, "tuning", self._on_tuning, LATCHED)
        self.runtime = {name: values[name] for name in RUNTIME_PARAMETERS}
        self.barrier.wait_for(self.runtime["lockstep_peers"])
        self.add_post_set_parameters_callback(self._on_parameters_set)
        self.executor_ = make_executor() if executor is None else executor
        self.executor_.add_node(self)
        self.counts = {"blocks_published": 0, "clock_published": 0, "scalars_published": 0,
                       "tunings_applied": 0, "tunings_refused": 0, "mode_changes": 0,
                       "deadline_misses": 0, "peer_timeouts": 0}
        self.lockstep_wait_s = 0.0
        self.answers = None     # (block, Future) while the lockstep wait is on
        self.finished = False
        self.callbacks_run = 0
        self.last_diagnostics_wall_s = 0.0
        block_s = self.settings.block_size * self.settings.sample_time_s
        self.pacer = Pacer(block_s)
        self.clock_every = _every_blocks(self.settings.clock_period_s, block_s)
        self.scalars_every = _every_blocks(self.settings.scalars_period_s, block_s)
        self.error_square_sum_v2, self.error_count = 0.0, 0
        self.get_logger().info(
            f"rig: {self.settings.plant.n_modes}-mode plant, "
            f"{1 / self.settings.sample_time_s:g} Hz, blocks of {self.settings.block_size}, "
            f"{self.settings.pacing} pacing, scheme {self.loop.scheme}")

    def _on_parameters_set(self, parameters):
        for parameter in parameters:
            if parameter.name in self.runtime:
                value = parameter.value
                self.runtime[parameter.name] = list(value) if isinstance(value, (list, tuple)) \
                    else value
        self.barrier.wait_for(self.runtime["lockstep_peers"])

    # --- answers from the peers -------------------------------------------------------------
    def _on_estimate(self, msg: ParameterEstimate):
        self.callbacks_run += 1
        self._came_back("estimator", self.barrier.estimate(msg.block, msg.converged), msg.block)
        self._wake_if_answered()

    def _on_mode(self, msg: SupervisorMode):
        self.callbacks_run += 1
        self._came_back("supervisor", self.barrier.answered("supervisor", msg.block), msg.block)
        self._wake_if_answered()
        if msg.mode != self.loop.mode:
            try:
                self.loop.request_mode(msg.mode, msg.identification_std_v)
            except ValueError as err:
                self.get_logger().warning(f"mode refused: {err}")
                return
            self.counts["mode_changes"] += 1

    def _on_tuning(self, msg: ControllerTuning):
        self.callbacks_run += 1
        self._came_back("controller", self.barrier.answered("controller", msg.block), msg.block)
        self._wake_if_answered()
        if not msg.accepted:
            return
        try:
            law = get_law(msg.scheme)
            self.loop.request_tuning(msg.scheme, law.params_from(msg.names, msg.values))
        except ValueError as err:
            self.counts["tunings_refused"] += 1
            self.get_logger().warning(f"tuning refused by the rig: {err}")
            return
        self.counts["tunings_applied"] += 1

    def _came_back(self, peer_name: str, came_back: bool, block: int):
        if came_back:
            self.get_logger().info(f"lockstep peer {peer_name} is back (block {block})")

    # --- the run ----------------------------------------------------------------------------

    def _wait_for_peers(self, block: int):
        """Spin until every present peer has answered ``block``: the executor runs callbacks
        until the answer callbacks complete a future (``_wake_if_answered``), so the whole
        wait is one call into the executor rather than one ``spin_once`` per callback
        (docs/performance.md); it returns every ``STOP_CHECK_S`` to see a stop request and
        the time-out. What arrived before the last answer has been handled on the way; when
        nothing was waited for, the queue is drained instead."""
        timeout_s = self.runtime["lockstep_timeout_s"]
        start = time.perf_counter()
        # the controller's need depends on the estimate: both are checked after each answer
        pending = self.barrier.pending(block)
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
                pending = self.barrier.pending(block)
            self.answers = None
        self.lockstep_wait_s += time.perf_counter() - start
        self.barrier.block_done(block)

    def _wake_if_answered(self):
        """Complete the lockstep wait's future once the block waited for is fully answered."""
        if self.answers is not None:
            block, future = self.answers
            if not future.done() and not self.barrier.pending(block):
                future.set_result(block)

    def _time_out(self, pending, block: int, timeout_s: float):
        self.barrier.time_out(pending)
        for peer in pending:
            self.counts["peer_timeouts"] += 1
            self.get_logger().warning(
                f"lockstep peer {peer.name} silent for {timeout_s:g} s at block {block}; "
                "running on without it until it answers again")

    def _drain(self, limit: int = 64):
        """Run the callbacks already waiting (answers, tunings, modes), without blocking: also
        when no peer is waited for, so that absent peers are heard when they come back."""
        for _ in range(limit):
            before = self.callbacks_run
            self.executor_.spin_once(timeout_sec=0.0)
            if self.callbacks_run == before:
                return

    def _peer_nodes(self) -> dict[str, list[str]]:
        """Each lockstep peer's nodes: those publishing its answer topic (any name: a user's
        own estimator is a peer as much as ours)."""
        me = self.get_fully_qualified_name()
        return {name: sorted({node_fqn(i.node_namespace, i.node_name) for i in
                              self.get_publishers_info_by_topic(
                                  self.resolve_topic_name(ANSWER_TOPICS[name]))
                              if i.node_namespace.startswith("/")} - {me})
                for name in self.barrier.waited_for}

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

    def _wait_for_start(self):
        """Wait until every lockstep peer has answered-topic publishers, the named readers and
        the peers have matched every publisher of the run (they answer
        ``~/endpoints_matched``; a peer that does not offer it is checked from the rig's side
        only), and the rig's own publishers and subscriptions have matched theirs."""
        timeout_s = self.get_parameter("startup_timeout_s").value
        me = self.get_fully_qualified_name()
        named = list(self.settings.wait_for_readers)
        clients, answers, pending = {}, {}, {}
        start = time.perf_counter()
        while not stop_requested():
            missing = {}
            peers = self._peer_nodes()
            for peer, nodes in peers.items():
                if not nodes:
                    missing[peer] = f"no publisher of {ANSWER_TOPICS[peer]}"
            pairs = [(self.resolve_topic_name(t), me) for t in RIG_TOPICS]
            pairs += [(self.resolve_topic_name(t), node) for peer, nodes in peers.items()
                      for node in nodes for t in PEER_TOPICS[peer]]
            request = EndpointsMatched.Request(topics=[t for t, _ in pairs],
                                               publishers=[p for _, p in pairs])
            asked = named + [n for nodes in peers.values() for n in nodes
                             if n not in named and self._offers_matching(n)]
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
            mine = {self.resolve_topic_name(t) for t in RIG_TOPICS}
            for peer, nodes in peers.items():
                for node in nodes:    # what the role reads, and what the graph shows it reads
                    seen = reads.get(node) if node in asked else [
                        t for t in self._node_endpoints(node, "subscriptions") if t in mine]
                    reads[node] = sorted(set(seen or []) | {self.resolve_topic_name(t) for t
                                                            in PEER_READS[peer]})
            own, _ = subscriptions_unmatched(self, [
                (self.resolve_topic_name(ANSWER_TOPICS[peer]), node)
                for peer, nodes in peers.items() for node in nodes])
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

    def _publish_truth(self, change):
        omega, zeta, sigma = change.plant.arrays()
        msg = ModalParameters(first_sample=change.first_sample, omega_n_rad_s=_doubles(omega),
                              zeta=_doubles(zeta), sigma=_doubles(sigma),
                              static_gain=change.plant.static_gain, reason=change.reason)
        msg.header.stamp = stamp(change.first_sample * self.loop.sample_time_s)
        msg.header.frame_id = self.get_namespace()
        self.truth_pub.publish(msg)

    def _publish_block(self, block, last: bool):
        """Truth changes, then the block (what the peers answer, so first), then ``/clock``
        and ``scalars`` when their period is up (and after the last block)."""
        t_first_s = block.first_sample * self.loop.sample_time_s
        for change in block.plant_changes:
            self._publish_truth(change)
        msg = SensorBlock(block=block.index, first_sample=block.first_sample,
                          sample_time_s=self.loop.sample_time_s, mode=block.mode,
                          scheme=block.scheme, reference=_doubles(block.reference),
                          actuator_v=_doubles(block.actuator_v), sensor_v=_doubles(block.sensor_v))
        msg.header.stamp = stamp(t_first_s)
        self.sensor_pub.publish(msg)
        self.counts["blocks_published"] += 1
        if last or (block.index + 1) % self.clock_every == 0:
            self.clock_pub.publish(Clock(clock=msg.header.stamp))
            self.counts["clock_published"] += 1
        error = block.sensor_v - block.reference
        self.error_square_sum_v2 += float(np.dot(error, error))
        self.error_count += len(error)
        if last or (block.index + 1) % self.scalars_every == 0:
            scalars = BlockScalars(
                block=block.index, reference_v=float(block.reference[-1]),
                actuator_v=float(block.actuator_v[-1]), sensor_v=float(block.sensor_v[-1]),
                tracking_error_v=float(error[-1]),
                tracking_error_rms_v=math.sqrt(self.error_square_sum_v2 / self.error_count))
            scalars.header.stamp = stamp(t_first_s + (len(error) - 1) * self.loop.sample_time_s)
            self.scalars_pub.publish(scalars)
            self.counts["scalars_published"] += 1
            self.error_square_sum_v2, self.error_count = 0.0, 0

    def _publish_diagnostics(self, final: bool = False):
        now = time.perf_counter()
        if not final and now - self.last_diagnostics_wall_s < 1.0:
            return
        self.last_diagnostics_wall_s = now
        sim_s = self.loop.sample_index * self.loop.sample_time_s
        wall_s = max(now - self.pacer.start_s, 1e-9)
        values = dict(self.counts, clock_period_s=f"{self.settings.clock_period_s:g}",
                      scalars_period_s=f"{self.settings.scalars_period_s:g}",
                      sim_time_s=f"{sim_s:.6f}", wall_time_s=f"{wall_s:.3f}",
                      real_time_factor=f"{sim_s / wall_s:.3f}",
                      lockstep_wait_s=f"{self.lockstep_wait_s:.3f}",
                      absent_peers=",".join(self.barrier.absent()),
                      finished=str(final).lower())
        total = self.settings.total_blocks
        self.get_logger().info(
            f"progress: block {self.counts['blocks_published']}"
            + (f"/{total} ({100 * self.counts['blocks_published'] / total:.0f} %)" if total else "")
            + f", {sim_s:.3f} s simulated, real-time factor {sim_s / wall_s:.2f}")
        level = DiagnosticStatus.WARN if self.counts["deadline_misses"] else DiagnosticStatus.OK
        self.diagnostics_pub.publish(diagnostic_array(
            stamp(sim_s), f"{self.get_namespace().rstrip('/')}/rig",
            values, level=level, message="finished" if final else "running"))

    def spin(self):
        total = self.settings.total_blocks
        self._wait_for_start()
        self._publish_truth(self.loop.plant_changes[0])
        self.pacer.start(time.perf_counter())
        k = 0
        while rclpy.ok() and not stop_requested() and (total == 0 or k < total):
            block = self.loop.run_block(self.settings.block_size)
            pacing = self.runtime["pacing"]
            if pacing == "realtime":
                if self.pacer.late(k, time.perf_counter()):
                    self.counts["deadline_misses"] += 1
                due_s = self.pacer.due_s(k)
                while time.perf_counter() < due_s and not stop_requested():
                    self.executor_.spin_once(timeout_sec=max(0.0, due_s - time.perf_counter()))
            self._publish_block(block, last=total > 0 and k == total - 1)
            if pacing == "lockstep":
                self._wait_for_peers(block.index)
            else:
                self._drain()
            self._publish_diagnostics()
            k += 1
        if stop_requested():
            return    # stopped early: close() reports the counts
        self.clock_pub.publish(Clock(clock=stamp(self.loop.sample_index
                                                  * self.loop.sample_time_s)))
        self.counts["clock_published"] += 1
        self._publish_diagnostics(final=True)
        self.finished = True
        self.get_logger().info(
            f"rig finished: {self.counts['blocks_published']} blocks, "
            f"{self.loop.sample_index * self.loop.sample_time_s:.3f} s simulated")

    def close(self):
        """Report the final counts (also when stopped early), then wait until the reliable
        readers have acknowledged everything."""
        if not self.finished:
            self._publish_diagnostics(final=True)
        wait_for_acks(self, (self.sensor_pub, self.truth_pub, self.scalars_pub, self.clock_pub,
                             self.diagnostics_pub))


def main(args=None):
    raise SystemExit(run_node(Rig, args))


if __name__ == "__main__":
    main()
