#!/usr/bin/env python3
"""Realtime pacing with the full graph (rig + estimator + controller + recorder) at 30 kHz in
1 ms blocks: missed deadlines, as a ratio to the machine's own floor measured in the same run,
and the latency from a block to the tuning derived from it.

    source scripts/env.sh
    python scripts/bench_realtime.py [--duration 60] [--block 30] [--rate 30000] [--no-record]
                                     [--compose] [--supervisor] [--sched other fifo fifo-rig]
                                     [--priority 10] [--floor split|before|after|none]
    python scripts/bench_realtime.py --floor-only --duration 10 --sched other fifo

Missed blocks are the rig's own count (``deadline_misses`` in its final diagnostics, read from
the recording; its log when not recording): a block computed after its deadline
``t0 + (k + 1) * block length``. Target 0.

The floor. A graph's misses say little on their own on a shared machine: a process that is
not running when its deadline passes misses blocks whatever it does (``bench_wakeup.py``).
So each run also paces, in a process of its own with nothing of the graph, a bare loop with no
work: 1 ms blocks (the same block length), the same wait primitive as the rig
(``EventsExecutor.spin_once(timeout)`` until the deadline, on an executor holding one empty
node; ``--floor-wait sleep``: ``time.sleep``), the same count (a block whose deadline has
passed when it is ready is one miss: a 30 ms stall is 30 misses), for as many blocks as the
graph runs: by default half before the graph and half after it (``--floor split``), so that
both see the same load. The figure is graph misses / floor misses: 1 is as good as this
machine allows at that moment; what is above 1 is the graph's.

Scheduling (``--sched``, one phase each, in the order given, each with its own floor):
``other`` (SCHED_OTHER: this process and every node), ``fifo`` (this process, the probe and
every node at SCHED_FIFO ``--priority``, as ``chrt -f N python scripts/bench_realtime.py``
does), ``fifo-rig`` (only the rig's process - the container when composed - set to SCHED_FIFO
by pid as soon as it appears, before its first block; the threads it then starts inherit it),
``fifo-ranked`` (the rig's process at ``--priority``, this process, the probe and every other
node one below: the rig preempts its peers, and they preempt the machine's other work).
The floor runs at the rig's policy. Without ``--sched`` the one phase runs at the policy this
script was started with. SCHED_FIFO needs root or CAP_SYS_NICE (an rtprio limit): when it is
refused the phase says so and is skipped. The kernel's real-time throttling
(``/proc/sys/kernel/sched_rt_runtime_us``) is printed: it keeps 5 % of each core for normal
tasks by default.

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

The probe costs a little CPU of its own (printed); it is one more reader of ``sensor``, which
the rigs wait for by name before block 0 (it answers ``~/endpoints_matched``).
"""
from __future__ import annotations

import argparse
import json
import os
import signal
import struct
import subprocess
import sys
import threading
import time

import bench_graph as bg
import numpy as np

PROBE_NAME = "/bench_probe"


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

        from nanopos_common.matching import serve_endpoints_matched
        from nanopos_common.qos import BLOCKS, EVENTS, LATCHED
        from nanopos_interfaces.msg import ControllerTuning, ParameterEstimate, SensorBlock

        self.context = Context()
        rclpy.init(context=self.context, domain_id=domain_id,
                   signal_handler_options=SignalHandlerOptions.NO)
        node = rclpy.create_node(PROBE_NAME.lstrip("/"), context=self.context)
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
        serve_endpoints_matched(node)   # the rigs wait for it by name (``wait_for``)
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


# --- the floor: a bare paced loop, counted as the rig counts -------------------------------
def paced_floor(seconds: float, block_s: float, wait: str = "executor") -> dict:
    """Pace blocks of ``block_s`` with no work for ``seconds``, as the rig's realtime loop does
    (``nanopos_rig/rig_node.py``, ``spin``): block k is ready at once; if the clock is past its
    deadline ``t0 + (k + 1) block_s`` it is a miss; then wait until the deadline with
    ``spin_once(timeout)`` (``wait="executor"``: an EventsExecutor holding one empty node) or
    ``time.sleep`` (``wait="sleep"``). Also returns the stalls behind the misses: the waits
    that ended more than a block late (each costs at least one miss: a stall of n blocks n
    misses, as the loop catches up), and the latest wake-up."""
    executor = None
    if wait == "executor":
        import rclpy
        from rclpy.experimental.events_executor import EventsExecutor
        from rclpy.signals import SignalHandlerOptions
        rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
        executor = EventsExecutor()
        executor.add_node(rclpy.create_node("bench_floor"))
    total = max(1, round(seconds / block_s))
    misses, stalls, worst_s = 0, 0, 0.0
    clock = time.perf_counter
    cpu_started = time.process_time()
    started = clock()
    for k in range(total):
        deadline = started + (k + 1) * block_s
        now = clock()
        if now > deadline:
            misses += 1
            continue
        while now < deadline:
            if executor is not None:
                executor.spin_once(timeout_sec=max(0.0, deadline - now))
            else:
                time.sleep(deadline - now)
            now = clock()
        late_s = now - deadline     # how late this wait ended
        worst_s = max(worst_s, late_s)
        stalls += late_s > block_s
    wall_s = clock() - started
    cpu_s = time.process_time() - cpu_started
    if executor is not None:
        executor.shutdown()
        import rclpy
        rclpy.try_shutdown()
    return {"blocks": total, "misses": misses, "stalls": stalls, "worst_ms": 1e3 * worst_s,
            "wall_s": wall_s, "cpu_us_per_block": 1e6 * cpu_s / total, "policy": _policy_name()}


def _policy_name(pid: int = 0) -> str:
    policy = os.sched_getscheduler(pid)
    name = {os.SCHED_OTHER: "SCHED_OTHER", os.SCHED_FIFO: "SCHED_FIFO",
            os.SCHED_RR: "SCHED_RR"}.get(policy, f"policy {policy}")
    return name if policy == os.SCHED_OTHER else f"{name} {os.sched_getparam(pid).sched_priority}"


def _set_policy(pid: int, fifo_priority: int | None) -> None:
    """SCHED_FIFO at ``fifo_priority`` (None: SCHED_OTHER) for the thread ``pid`` (0: this
    one; a process's main thread has its pid)."""
    if fifo_priority is None:
        os.sched_setscheduler(pid, os.SCHED_OTHER, os.sched_param(0))
    else:
        os.sched_setscheduler(pid, os.SCHED_FIFO, os.sched_param(fifo_priority))


def fifo_permitted(priority: int) -> str | None:
    """None if this process may take SCHED_FIFO ``priority``, else why not."""
    before = (os.sched_getscheduler(0), os.sched_getparam(0))
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
    except PermissionError as err:
        return f"SCHED_FIFO not permitted here ({err.strerror}: needs root, CAP_SYS_NICE or " \
               "an rtprio limit)"
    except OSError as err:
        return f"SCHED_FIFO refused ({err.strerror})"
    os.sched_setscheduler(0, *before)
    return None


def run_floor(seconds: float, block_s: float, wait: str, fifo_priority: int | None,
              inherit: bool) -> dict:
    """``paced_floor`` in a fresh process (nothing of this one's threads or imports), at
    SCHED_FIFO ``fifo_priority`` or SCHED_OTHER, or at this process's policy (``inherit``)."""
    command = [sys.executable, __file__, "--floor-child", str(seconds), "--block-s",
               repr(block_s), "--floor-wait", wait]
    env = dict(os.environ, ROS_DOMAIN_ID=str(next(bg._DOMAIN)))

    def policy():
        if not inherit:
            _set_policy(0, fifo_priority)

    result = subprocess.run(command, capture_output=True, text=True, env=env,
                            preexec_fn=policy)
    lines = [line for line in result.stdout.splitlines() if line.startswith("@@")]
    if result.returncode or not lines:
        raise RuntimeError(f"floor failed ({result.returncode}): {result.stderr[-2000:]}")
    return json.loads(lines[-1][2:])


class RigPolicy:
    """Sets SCHED_FIFO on the rig's process (or container) of a run as soon as it appears:
    every thread it has (its main thread, which runs the rig's loop, has its pid); the threads
    it starts later inherit it. Started by ``run_graph``'s ``before`` hook, polling every
    10 ms."""

    def __init__(self, priority: int):
        self.priority = priority
        self.applied: list[tuple[int, float]] = []     # (pid, seconds after the run began)
        self._done = threading.Event()
        self._thread = None

    def start(self, run_dir, _domain_id) -> None:
        import psutil
        marker = "x.rig.yaml"
        begun = time.monotonic()

        def watch():
            while not self._done.is_set():
                for proc in psutil.process_iter(["pid", "cmdline"]):
                    cmdline = proc.info["cmdline"] or []
                    if any(str(run_dir) in a and a.endswith(marker) for a in cmdline):
                        try:
                            _set_policy(proc.pid, self.priority)
                        except (ProcessLookupError, PermissionError):
                            continue
                        for task in os.listdir(f"/proc/{proc.pid}/task"):
                            try:
                                _set_policy(int(task), self.priority)
                            except (ProcessLookupError, PermissionError):
                                pass
                        self.applied.append((proc.pid, time.monotonic() - begun))
                        return
                self._done.wait(0.01)

        self._thread = threading.Thread(target=watch, daemon=True)
        self._thread.start()

    def stop(self) -> None:
        self._done.set()
        if self._thread is not None:
            self._thread.join(5.0)


def _floor_line(label: str, f: dict) -> str:
    return (f"{label}: {f['misses']} missed of {f['blocks']} blocks "
            f"({100 * f['misses'] / max(f['blocks'], 1):.2f} %); {f['stalls']} stalls (a wait "
            f"ended more than a block late), latest wake-up {f['worst_ms']:.1f} ms, "
            f"{f['wall_s']:.1f} s wall, CPU {f['cpu_us_per_block']:.0f} us a block "
            f"[{f['policy']}]")


def _ratio(graph: int, floor: int) -> str:
    if graph < 0:
        return "unknown (no recording)"
    if floor == 0:
        return "undefined (floor 0)" if graph else "1 (both 0)"
    return f"{graph / floor:.2f}"


def graph_phase(args, env, block_s: float, rig_policy: RigPolicy | None) -> tuple[int, int]:
    """One realtime run of the graph, printed; (missed blocks, blocks) of its rig."""
    mapping = bg.graph_mapping(block_size=args.block, sample_rate_hz=args.rate,
                               record=not args.no_record, pacing="realtime",
                               duration_s=args.duration, compose=args.compose,
                               supervisor=args.supervisor)
    probe = None if args.no_probe else Probe("/x")
    hooks = [h for h in (rig_policy, probe) if h is not None]

    def before(run_dir, domain_id):
        for hook in hooks:
            hook.start(run_dir, domain_id)

    def after():
        for hook in reversed(hooks):
            hook.stop()

    run = bg.run_graph(mapping, label=f"realtime {args.duration:g} s", keep=args.keep, env=env,
                       before=before, after=after,
                       extra_pids=() if probe is None else (os.getpid(),),
                       wait_for=() if probe is None else (PROBE_NAME,))
    bg.print_run(run)
    if rig_policy is not None:
        print("  rig's process set to SCHED_FIFO "
              + (", ".join(f"{rig_policy.priority} (pid {pid}, {at:.2f} s after the launch)"
                           for pid, at in rig_policy.applied) or "FAILED: not found"))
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
    return misses, axis.blocks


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
    parser.add_argument("--sched", nargs="+", choices=["other", "fifo", "fifo-rig", "fifo-ranked"],
                        help="one phase per policy, in this order, each with its floor "
                             "(default: one phase at the policy this script runs at)")
    parser.add_argument("--priority", type=int, default=10,
                        help="the SCHED_FIFO priority (of the rig, with fifo-ranked; 2 to 99)")
    parser.add_argument("--floor", default="split", choices=["split", "before", "after", "none"],
                        help="when to pace the floor (as many blocks as the graph): half before "
                             "and half after the graph, all before, all after, not at all")
    parser.add_argument("--floor-wait", default="executor", choices=["executor", "sleep"],
                        help="the floor's wait: the rig's (EventsExecutor.spin_once) or "
                             "time.sleep")
    parser.add_argument("--floor-only", action="store_true",
                        help="the floor alone, --duration s per phase, no graph")
    parser.add_argument("--floor-child", type=float, help=argparse.SUPPRESS)
    parser.add_argument("--block-s", type=float, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.floor_child is not None:
        print("@@" + json.dumps(paced_floor(args.floor_child, args.block_s, args.floor_wait)),
              flush=True)
        return 0
    env = bg.node_env(args.env, args.overlay)
    if args.overlay:
        bg.use_overlay(args.overlay)
    block_s = args.block / args.rate
    print(f"machine: {bg.machine()}; {bg.load()}")
    try:
        throttle = open("/proc/sys/kernel/sched_rt_runtime_us").read().strip()
        period = open("/proc/sys/kernel/sched_rt_period_us").read().strip()
        print(f"started at {_policy_name()}; real-time throttling {throttle} of {period} us")
    except OSError:
        print(f"started at {_policy_name()}")
    if env is not None:
        print(f"node environment: {' '.join(args.env)}"
              + (f" PYTHONPATH overlay {args.overlay}" if args.overlay else ""))
    if not args.floor_only:
        print(f"realtime pacing, {args.rate / 1e3:g} kHz, blocks of {args.block} "
              f"({1e3 * block_s:g} ms), {args.duration:g} s; rig + estimator + controller"
              f"{' + supervisor' if args.supervisor else ''}"
              f"{'' if args.no_record else ' + recorder'}"
              f"{' (composed)' if args.compose else ''}{'' if args.no_probe else ' + probe'}")
    floor_s = {"split": (args.duration / 2, args.duration / 2), "before": (args.duration, 0.0),
               "after": (0.0, args.duration), "none": (0.0, 0.0)}[args.floor]
    if args.floor_only:
        floor_s = (args.duration, 0.0)
    started_as = (os.sched_getscheduler(0), os.sched_getparam(0))
    rows = []
    for phase in args.sched or [None]:
        # the policy of this process (inherited by the nodes) and of the floor (the rig's)
        own = {"other": None, "fifo": args.priority, "fifo-rig": None,
               "fifo-ranked": args.priority - 1}.get(phase)
        rig = {"other": None, "fifo": args.priority, "fifo-rig": args.priority,
               "fifo-ranked": args.priority}.get(phase)
        label = phase or _policy_name()
        print(f"\n=== {label}" + (f" (SCHED_FIFO {args.priority})" if rig else "") + " ===")
        if rig is not None:
            refused = fifo_permitted(args.priority)
            if refused:
                print(f"{refused}: phase skipped")
                rows.append((label, None, None, None, refused))
                continue
        if phase is not None:
            _set_policy(0, own)
        try:
            floors = []
            if floor_s[0] > 0:
                floors.append(("floor before", run_floor(floor_s[0], block_s, args.floor_wait,
                                                         rig, inherit=phase is None)))
                print(_floor_line(*floors[-1]), flush=True)
            graph = None
            if not args.floor_only:
                graph = graph_phase(args, env, block_s,
                                    RigPolicy(args.priority)
                                    if phase in ("fifo-rig", "fifo-ranked") else None)
            if floor_s[1] > 0:
                floors.append(("floor after", run_floor(floor_s[1], block_s, args.floor_wait,
                                                        rig, inherit=phase is None)))
                print(_floor_line(*floors[-1]), flush=True)
        finally:
            os.sched_setscheduler(0, *started_as)
        floor_misses = sum(f["misses"] for _, f in floors)
        floor_blocks = sum(f["blocks"] for _, f in floors)
        if floors:
            print(f"floor: {floor_misses} missed of {floor_blocks} blocks"
                  + (f" ({' + '.join(str(f['misses']) for _, f in floors)})"
                     if len(floors) > 1 else ""))
        if graph is not None and floors:
            print(f"graph / floor: {graph[0]} / {floor_misses} = "
                  f"{_ratio(graph[0], floor_misses)}")
        rows.append((label, graph, floor_misses if floors else None, floor_blocks, ""))
    if len(rows) > 1 or args.floor_only:
        print(f"\n{'policy':<12}{'graph missed':>16}{'floor missed':>16}{'graph / floor':>15}")
        for label, graph, floor_misses, floor_blocks, note in rows:
            if note:
                print(f"{label:<12}  {note}")
                continue
            graph_text = f"{graph[0]} / {graph[1]}" if graph else "-"
            floor_text = f"{floor_misses} / {floor_blocks}" if floor_misses is not None else "-"
            ratio = _ratio(graph[0], floor_misses) if graph and floor_misses is not None else "-"
            print(f"{label:<12}{graph_text:>16}{floor_text:>16}{ratio:>15}")
    print(f"after: {bg.load()}")
    return 0

if __name__ == "__main__":
    sys.exit(main())
