#!/usr/bin/env python3
"""Realtime pacing with the full graph (rig + estimator + controller + recorder) at 30 kHz in
1 ms blocks: missed deadlines and the latency from a block to the tuning derived from it.

    source scripts/env.sh
    python scripts/bench_realtime.py [--duration 60] [--block 30] [--rate 30000] [--no-record]
                                     [--compose] [--supervisor]

Missed blocks are the rig's own count (``deadline_misses`` in its final diagnostics, read from
the recording; its log when not recording): a block computed after its deadline
``t0 + (k + 1) * block length``. Target 0.

Latency. The rig publishes block k at its deadline ``P_k = t0 + (k + 1) T`` (T the block
length); the estimator answers it, the controller answers a converged estimate with a tuning
for block k, and the rig applies that tuning at the start of the first block it computes after
the tuning arrived. In realtime pacing block j + 1 is computed right after ``P_j``, so the
tuning arriving at ``R_k`` is applied from block ``a_k = j + 1`` with ``j`` the first block
published after ``R_k``. Neither the recording (its log times are simulation stamps) nor the
logs hold those wall times per block, so a probe node in this process subscribes (raw CDR, no
deserialisation, rclpy's EventsExecutor in a thread) to ``sensor``, ``estimate`` and
``tuning`` and notes the wall time each arrives. The probe receives what the rig receives, by
the same transport at the same moment to within the delivery jitter, so:

- round trip ``R_k - P_k`` ~ probe(tuning k) - probe(sensor k): publication of block k to its
  tuning being at the rig;
- estimator hop ~ probe(estimate k) - probe(sensor k);
- applied ``a_k``: ``1 + min{j : probe(sensor j) > probe(tuning k)}``; the latency from the
  first sample of block k to the first sample the tuning acts on is ``(a_k - k) T`` of sample
  time (= wall time, in realtime pacing), at best ``2 T``: block k + 1 is already computed
  when block k goes out;
- slack ``P_(a_k - 1) - R_k``: how long before the hand-over boundary the tuning was in.

The probe costs a little CPU of its own (printed); it is one more reader of ``sensor``.
"""
from __future__ import annotations

import argparse
import os
import signal
import struct
import sys
import threading
import time

import numpy as np

import bench_graph as bg


def _block_of(data: bytes) -> int:
    """The ``uint64 block`` right after the ``std_msgs/Header`` of a CDR message."""
    (length,) = struct.unpack_from("<I", data, 12)
    pos = 16 + length
    pos += (-(pos - 4)) % 8
    (block,) = struct.unpack_from("<Q", data, pos)
    return block


class Probe:
    """Notes the wall arrival time of each block's sensor message, estimate and tuning."""

    def __init__(self, namespace: str = "/x"):
        self.namespace = namespace
        self.sensor: dict[int, float] = {}
        self.estimate: dict[int, float] = {}
        self.tuning: dict[int, tuple[float, bool]] = {}
        self._thread = None
        self._stop = threading.Event()

    def start(self, _run_dir, domain_id: int) -> None:
        import rclpy
        from rclpy.context import Context
        from rclpy.experimental.events_executor import EventsExecutor
        from rclpy.serialization import deserialize_message
        from rclpy.signals import SignalHandlerOptions

        from nanopos_common.qos import BLOCKS, EVENTS, LATCHED
        from nanopos_interfaces.msg import ControllerTuning, ParameterEstimate, SensorBlock

        self.context = Context()
        rclpy.init(context=self.context, domain_id=domain_id,
                   signal_handler_options=SignalHandlerOptions.NO)
        node = rclpy.create_node("bench_probe", context=self.context)
        ns = self.namespace
        node.create_subscription(SensorBlock, f"{ns}/sensor",
                                 lambda d: self.sensor.setdefault(_block_of(d), time.time()),
                                 BLOCKS, raw=True)
        node.create_subscription(ParameterEstimate, f"{ns}/estimate",
                                 lambda d: self.estimate.setdefault(_block_of(d), time.time()),
                                 EVENTS, raw=True)

        def on_tuning(data):
            now = time.time()
            msg = deserialize_message(data, ControllerTuning)
            self.tuning.setdefault(msg.block, (now, msg.accepted))

        node.create_subscription(ControllerTuning, f"{ns}/tuning", on_tuning, LATCHED, raw=True)
        # the EventsExecutor installs its own SIGINT/SIGTERM handlers: keep Python's
        handlers = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM)}
        executor = EventsExecutor(context=self.context)
        for signum, handler in handlers.items():
            signal.signal(signum, handler)
        executor.add_node(node)
        self.node, self.executor = node, executor

        def spin():
            while not self._stop.is_set():
                executor.spin_once(timeout_sec=0.1)

        self._thread = threading.Thread(target=spin, daemon=True)
        self._thread.start()

    def stop(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(5.0)
        self.node.destroy_node()
        self.context.try_shutdown()


def _stats_ms(values) -> str:
    v = np.asarray(values, dtype=float) * 1e3
    if v.size == 0:
        return "no samples"
    return (f"median {np.median(v):.3f}, p95 {np.percentile(v, 95):.3f}, "
            f"p99 {np.percentile(v, 99):.3f}, max {v.max():.3f} ms (n={v.size})")


def latency_figures(probe: Probe, block_s: float) -> dict:
    sensor = probe.sensor
    blocks = np.array(sorted(sensor))
    times = np.array([sensor[b] for b in blocks])
    order = np.argsort(times)
    blocks, times = blocks[order], times[order]
    estimator_hop = [probe.estimate[b] - sensor[b] for b in blocks if b in probe.estimate]
    round_trip, applied_after, slack = [], [], []
    for k, (t_tuning, accepted) in sorted(probe.tuning.items()):
        if k not in sensor or not accepted:
            continue
        round_trip.append(t_tuning - sensor[k])
        i = int(np.searchsorted(times, t_tuning, side="right"))
        if i >= len(blocks):
            continue        # arrived after the last block
        j = int(blocks[i])
        applied_after.append(j + 1 - k)
        slack.append(times[i] - t_tuning)
    applied = np.asarray(applied_after)
    return {"estimator_hop": estimator_hop, "round_trip": round_trip, "applied": applied,
            "slack": slack, "sensor_seen": len(sensor), "estimates_seen": len(probe.estimate),
            "tunings_seen": len(probe.tuning),
            "tunings_accepted": sum(1 for _, a in probe.tuning.values() if a)}


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--duration", type=float, default=60.0, help="simulated (= wall) s")
    parser.add_argument("--block", type=int, default=30)
    parser.add_argument("--rate", type=float, default=30000.0)
    parser.add_argument("--no-record", action="store_true")
    parser.add_argument("--no-probe", action="store_true",
                        help="misses only (no latency figures, no extra reader)")
    parser.add_argument("--env", action="append", default=[], metavar="KEY=VALUE")
    parser.add_argument("--overlay", metavar="DIR")
    parser.add_argument("--keep", action="store_true")
    parser.add_argument("--compose", action="store_true",
                        help="the axis's nodes and the recorder in one container process")
    parser.add_argument("--supervisor", action="store_true", help="add a POEDM supervisor")
    args = parser.parse_args()
    env = bg.node_env(args.env, args.overlay)
    if args.overlay:
        bg.use_overlay(args.overlay)
    block_s = args.block / args.rate
    print(f"machine: {bg.machine()}; {bg.load()}")
    if env is not None:
        print(f"node environment: {' '.join(args.env)}"
              + (f" PYTHONPATH overlay {args.overlay}" if args.overlay else ""))
    print(f"realtime pacing, {args.rate / 1e3:g} kHz, blocks of {args.block} "
          f"({1e3 * block_s:g} ms), {args.duration:g} s; rig + estimator + controller"
          f"{' + supervisor' if args.supervisor else ''}"
          f"{'' if args.no_record else ' + recorder'}"
          f"{' (composed)' if args.compose else ''}{'' if args.no_probe else ' + probe'}")
    mapping = bg.graph_mapping(block_size=args.block, sample_rate_hz=args.rate,
                               record=not args.no_record, pacing="realtime",
                               duration_s=args.duration, compose=args.compose,
                               supervisor=args.supervisor)
    probe = None if args.no_probe else Probe("/x")
    run = bg.run_graph(mapping, label=f"realtime {args.duration:g} s", keep=args.keep, env=env,
                       before=probe.start if probe else None,
                       after=probe.stop if probe else None,
                       extra_pids=() if probe is None else (os.getpid(),),
                       extra_sensor_readers=0 if probe is None else 1)
    bg.print_run(run)
    axis = run.axes["/x"]
    misses = axis.deadline_misses
    print(f"missed blocks (deadline misses): {misses} of {axis.blocks}"
          + ("" if misses >= 0 else " (unknown: no recording; see the rig log)")
          + f" - target 0: {'MET' if misses == 0 else 'NOT MET'}")
    if probe is not None:
        f = latency_figures(probe, block_s)
        print(f"probe saw {f['sensor_seen']} blocks, {f['estimates_seen']} estimates, "
              f"{f['tunings_seen']} tunings ({f['tunings_accepted']} accepted)")
        print(f"  estimator hop (sensor k out -> estimate k in):   {_stats_ms(f['estimator_hop'])}")
        print(f"  round trip (sensor k out -> tuning k at the rig): {_stats_ms(f['round_trip'])}")
        print(f"  slack before the hand-over boundary:              {_stats_ms(f['slack'])}")
        applied = f["applied"]
        if applied.size:
            values, counts = np.unique(applied, return_counts=True)
            if len(values) <= 8:
                spread = ", ".join(f"n = {v}: {c}" for v, c in zip(values, counts))
            else:
                spread = (f"n = {values[0]} for {counts[0]}, median {np.median(applied):.0f}, "
                          f"p95 {np.percentile(applied, 95):.0f}, max {applied.max()}")
            print(f"  tuning for block k applied from block k + n: {spread} "
                  f"(of {applied.size} accepted)")
            print(f"  latency first sample of block k -> first sample tuned: median "
                  f"{np.median(applied) * block_s * 1e3:.3f} ms, max "
                  f"{applied.max() * block_s * 1e3:.3f} ms (best possible {2 * block_s * 1e3:g}"
                  f" ms = 2 blocks)")
    print(f"after: {bg.load()}")


if __name__ == "__main__":
    sys.exit(main())
