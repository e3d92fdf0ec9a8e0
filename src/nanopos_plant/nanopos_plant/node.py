"""The ``rig`` node: the lab's real-time target, publishing the sample loop block by block.

It owns the sample loop (``sample_loop.SampleLoop``) and never waits on ROS inside a block.
Between blocks it publishes ``sensor``, ``scalars`` (the block's last samples and tracking
error, for live plotters), ``truth`` (on change) and ``/clock``, applies the tunings
and modes that arrived, and paces itself (DESIGN.md, Pacing):

- ``lockstep``: after block k it waits until each peer in ``lockstep_peers`` has answered block
  k (the controller only when estimate k converged). A peer silent for ``lockstep_timeout_s`` is
  reported and no longer waited for until it answers again.
- ``realtime``: block k goes out at ``t0 + (k + 1) * block length``; a block finished after its
  deadline is a deadline miss, counted and published in diagnostics.
- ``fast``: free running.
"""
from __future__ import annotations

import array
import time

import numpy as np
import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.task import Future
from rosgraph_msgs.msg import Clock

from nanopos_common.diagnostics import diagnostic_array
from nanopos_common.entry import make_executor, run_node, stop_requested
from nanopos_common.params import declare_schema
from nanopos_common.qos import BLOCKS, DEFAULT, EVENTS, LATCHED
from nanopos_common.stamps import stamp
from nanopos_controller.kernels import get_law
from nanopos_interfaces.msg import (BlockScalars, ControllerTuning, ModalParameters,
                                    ParameterEstimate, SensorBlock, SupervisorMode)

from .rig_settings import RIG_PARAMETERS, RUNTIME_PARAMETERS, build_loop, rig_settings

__all__ = ["Rig", "main", "ACK_WAIT_S"]

ACK_WAIT_S = 5.0   # at shutdown, how long reliable subscribers may take to acknowledge
STOP_CHECK_S = 0.1   # the lockstep wait looks for a stop request and its time-out this often



def _doubles(values: np.ndarray) -> array.array:
    out = array.array("d")
    out.frombytes(np.ascontiguousarray(values, dtype=np.float64).tobytes())
    return out


class _Peer:
    """What the rig knows of one lockstep peer: the last block it answered and whether it is
    considered present."""

    def __init__(self, name: str):
        self.name = name
        self.last_block = -1
        self.present = True
        self.timeouts = 0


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
        self.peers = {name: _Peer(name) for name in ("estimator", "supervisor", "controller")}
        self.converged_blocks: set[int] = set()
        self.create_subscription(ParameterEstimate, "estimate", self._on_estimate, EVENTS)
        self.create_subscription(SupervisorMode, "mode", self._on_mode, LATCHED)
        self.create_subscription(ControllerTuning, "tuning", self._on_tuning, LATCHED)
        self.runtime = {name: values[name] for name in RUNTIME_PARAMETERS}
        self.add_post_set_parameters_callback(self._on_parameters_set)
        self.executor_ = make_executor() if executor is None else executor
        self.executor_.add_node(self)
        self.counts = {"blocks_published": 0, "tunings_applied": 0, "tunings_refused": 0,
                       "mode_changes": 0, "deadline_misses": 0, "peer_timeouts": 0}
        self.lockstep_wait_s = 0.0
        self.answers = None     # (block, Future) while the lockstep wait is on
        self.finished = False
        self.callbacks_run = 0
        self.started_wall_s = 0.0
        self.last_diagnostics_wall_s = 0.0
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

    # --- answers from the peers -------------------------------------------------------------
    def _on_estimate(self, msg: ParameterEstimate):
        self.callbacks_run += 1
        self._answered("estimator", msg.block)
        if msg.converged:
            self.converged_blocks.add(msg.block)
        self._wake_if_answered()

    def _on_mode(self, msg: SupervisorMode):
        self.callbacks_run += 1
        self._answered("supervisor", msg.block)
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
        self._answered("controller", msg.block)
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

    def _answered(self, peer_name: str, block: int):
        peer = self.peers[peer_name]
        peer.last_block = max(peer.last_block, block)
        if not peer.present:
            peer.present = True
            self.get_logger().info(f"lockstep peer {peer_name} is back (block {block})")

    # --- the run ----------------------------------------------------------------------------
    def _lockstep_peers(self):
        return [self.peers[name] for name in self.runtime["lockstep_peers"] if name]

    def _waiting_for(self, block: int):
        pending = []
        for peer in self._lockstep_peers():
            if not peer.present or peer.last_block >= block:
                continue
            if peer.name == "controller" and block not in self.converged_blocks:
                continue
            pending.append(peer)
        return pending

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
        pending = self._waiting_for(block)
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
                pending = self._waiting_for(block)
            self.answers = None
        self.lockstep_wait_s += time.perf_counter() - start
        self.converged_blocks.discard(block - 1)

    def _wake_if_answered(self):
        """Complete the lockstep wait's future once the block waited for is fully answered."""
        if self.answers is not None:
            block, future = self.answers
            if not future.done() and not self._waiting_for(block):
                future.set_result(block)

    def _time_out(self, pending, block: int, timeout_s: float):
        for peer in pending:
            peer.present = False
            peer.timeouts += 1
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

    def _wait_for_start(self):
        wanted = self.get_parameter("wait_for_subscribers").value
        timeout_s = self.get_parameter("startup_timeout_s").value
        start = time.perf_counter()
        topics = {"estimator": "estimate", "supervisor": "mode", "controller": "tuning"}
        while time.perf_counter() - start < timeout_s and not stop_requested():
            missing_peers = [p.name for p in self._lockstep_peers()
                             if self.count_publishers(self.resolve_topic_name(topics[p.name])) == 0]
            if self.sensor_pub.get_subscription_count() >= wanted and not missing_peers:
                return
            self.executor_.spin_once(timeout_sec=0.01)
        self.get_logger().warning(
            f"started without all subscribers/peers after {timeout_s:g} s: "
            f"{self.sensor_pub.get_subscription_count()}/{wanted} sensor subscribers")

    def _publish_truth(self, change):
        omega, zeta, sigma = change.plant.arrays()
        msg = ModalParameters(first_sample=change.first_sample, omega_n_rad_s=_doubles(omega),
                              zeta=_doubles(zeta), sigma=_doubles(sigma),
                              static_gain=change.plant.static_gain, reason=change.reason)
        msg.header.stamp = stamp(change.first_sample * self.loop.sample_time_s)
        msg.header.frame_id = self.get_namespace()
        self.truth_pub.publish(msg)

    def _publish_block(self, block):
        """Truth changes, then the block (what the peers answer, so first), /clock, scalars."""
        t_first_s = block.first_sample * self.loop.sample_time_s
        for change in block.plant_changes:
            self._publish_truth(change)
        msg = SensorBlock(block=block.index, first_sample=block.first_sample,
                          sample_time_s=self.loop.sample_time_s, mode=block.mode,
                          scheme=block.scheme, reference=_doubles(block.reference),
                          actuator_v=_doubles(block.actuator_v), sensor_v=_doubles(block.sensor_v))
        msg.header.stamp = stamp(t_first_s)
        self.sensor_pub.publish(msg)
        self.clock_pub.publish(Clock(clock=msg.header.stamp))
        error = block.sensor_v - block.reference
        scalars = BlockScalars(block=block.index, reference_v=float(block.reference[-1]),
                               actuator_v=float(block.actuator_v[-1]),
                               sensor_v=float(block.sensor_v[-1]),
                               tracking_error_v=float(error[-1]),
                               tracking_error_rms_v=float(np.sqrt(np.mean(error * error))))
        scalars.header.stamp = stamp(t_first_s + (len(error) - 1) * self.loop.sample_time_s)
        self.scalars_pub.publish(scalars)
        self.counts["blocks_published"] += 1

    def _publish_diagnostics(self, final: bool = False):
        now = time.perf_counter()
        if not final and now - self.last_diagnostics_wall_s < 1.0:
            return
        self.last_diagnostics_wall_s = now
        sim_s = self.loop.sample_index * self.loop.sample_time_s
        wall_s = max(now - self.started_wall_s, 1e-9)
        values = dict(self.counts, scalars_published=self.counts["blocks_published"],
                      sim_time_s=f"{sim_s:.6f}", wall_time_s=f"{wall_s:.3f}",
                      real_time_factor=f"{sim_s / wall_s:.3f}",
                      lockstep_wait_s=f"{self.lockstep_wait_s:.3f}",
                      absent_peers=",".join(p.name for p in self._lockstep_peers()
                                            if not p.present),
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
        block_s = self.settings.block_size * self.loop.sample_time_s
        self._wait_for_start()
        self._publish_truth(self.loop.plant_changes[0])
        self.started_wall_s = time.perf_counter()
        k = 0
        while rclpy.ok() and not stop_requested() and (total == 0 or k < total):
            block = self.loop.run_block(self.settings.block_size)
            pacing = self.runtime["pacing"]
            if pacing == "realtime":
                deadline = self.started_wall_s + (k + 1) * block_s
                lateness = time.perf_counter() - deadline
                if lateness > 0:
                    self.counts["deadline_misses"] += 1
                while time.perf_counter() < deadline and not stop_requested():
                    self.executor_.spin_once(timeout_sec=max(0.0, deadline - time.perf_counter()))
            self._publish_block(block)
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
        self._publish_diagnostics(final=True)
        self.finished = True
        self.get_logger().info(
            f"rig finished: {self.counts['blocks_published']} blocks, "
            f"{self.loop.sample_index * self.loop.sample_time_s:.3f} s simulated")

    def close(self):
        """Report the final counts (also when stopped early), then give reliable subscribers
        the chance to take everything before the process ends."""
        if not self.finished:
            self._publish_diagnostics(final=True)
        deadline = time.monotonic() + ACK_WAIT_S
        for publisher in (self.sensor_pub, self.truth_pub, self.scalars_pub, self.clock_pub,
                          self.diagnostics_pub):
            left_s = max(0.0, deadline - time.monotonic())
            publisher.wait_for_all_acked(Duration(nanoseconds=int(left_s * 1e9)))


def main(args=None):
    raise SystemExit(run_node(Rig, args))


if __name__ == "__main__":
    main()
