#!/usr/bin/env python3
"""What recording costs: MB/s the recorder writes, and what it takes from the graph.

    source scripts/env.sh
    python scripts/bench_recorder.py [--duration 3] [--block 30] [--repeats 2]

1. The same lockstep graph (rig + estimator + controller, 1 ms blocks at 30 kHz) with and
   without ``record``, run alternately ``--repeats`` times: real-time factor of each and their
   ratio, CPU per block of every node. Without a recording the rig's real-time factor comes
   from its log (its final "progress" line, the same figure as its final diagnostics).
2. The recording of the recorded runs: bytes, messages, MB per simulated second (= MB/s in
   real time) and MB/s of wall time while the rig ran.
3. The recorder's capacity: a rig alone in ``fast`` pacing (no peers, no waits) feeding the
   recorder; MB/s and messages/s it took in, whether it got every block, and how long after
   the rig's last block it closed the file (a backlog drains then).
"""
from __future__ import annotations

import argparse
import statistics
import sys

import bench_graph as bg


def _recording_line(run: bg.GraphRun) -> str:
    axis = run.axes["/x"]
    messages = sum(run.summary.messages.values()) if run.summary is not None else 0
    mb = run.bag_bytes / 1e6
    window_s = run.window[1] - run.window[0]
    return (f"{mb:.2f} MB, {messages} messages ({run.bag_bytes / max(messages, 1):.0f} B each): "
            f"{mb / axis.sim_s:.3f} MB per simulated s, {mb / window_s:.3f} MB/s of wall, "
            f"{messages / window_s:.0f} messages/s of wall")


def _recorder_close_s(run: bg.GraphRun) -> float:
    """Seconds from the rig's last block to the recorder's "recording closed" line."""
    return run.recorder_closed - run.window[1]


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--duration", type=float, default=3.0, help="simulated s per run")
    parser.add_argument("--block", type=int, default=30)
    parser.add_argument("--repeats", type=int, default=2)
    parser.add_argument("--fast-duration", type=float, default=10.0,
                        help="simulated s of the capacity run (rig in fast pacing)")
    parser.add_argument("--env", action="append", default=[], metavar="KEY=VALUE")
    parser.add_argument("--overlay", metavar="DIR")
    args = parser.parse_args()
    env = bg.node_env(args.env, args.overlay)
    if args.overlay:
        bg.use_overlay(args.overlay)
    print(f"machine: {bg.machine()}; {bg.load()}")
    if env is not None:
        print(f"node environment: {' '.join(args.env)}"
              + (f" PYTHONPATH overlay {args.overlay}" if args.overlay else ""))
    print(f"lockstep, 30 kHz, blocks of {args.block}, {args.duration:g} s simulated per run, "
          f"rig + estimator + controller, with and without the recorder")
    runs = {True: [], False: []}
    for _ in range(args.repeats):
        for record in (True, False):
            mapping = bg.graph_mapping(block_size=args.block, record=record,
                                       duration_s=args.duration)
            run = bg.run_graph(mapping, label="with recorder" if record else "without recorder",
                               env=env)
            bg.print_run(run)
            if record:
                print(f"  recording: {_recording_line(run)}")
            runs[record].append(run)
    with_rtf = [r.rtf for r in runs[True]]
    without_rtf = [r.rtf for r in runs[False]]

    def cpu_per_block(run, kinds=None):
        labels = [name for name in run.nodes if kinds is None or name.split(".")[-1] in kinds]
        return 1e6 * sum(run.run_cpu(name) for name in labels) / max(run.blocks, 1)

    print()
    print(f"{'':<22}{'RTF (each run)':>28}{'median':>9}{'CPU us/block, all':>20}"
          f"{'of which rig+est+ctl':>22}")
    for record in (True, False):
        rtfs = [r.rtf for r in runs[record]]
        cpu = statistics.median(cpu_per_block(r) for r in runs[record])
        peers = statistics.median(cpu_per_block(r, {"rig", "estimator", "controller"})
                                  for r in runs[record])
        print(f"{'with recorder' if record else 'without recorder':<22}"
              f"{', '.join(f'{v:.3f}' for v in rtfs):>28}{statistics.median(rtfs):>9.3f}"
              f"{cpu:>20.0f}{peers:>22.0f}")
    ratio = statistics.median(with_rtf) / statistics.median(without_rtf)
    print(f"RTF ratio with / without recorder: {ratio:.3f} (the recorder costs "
          f"{100 * (1 - ratio):.0f} % of the graph's speed)")
    recorder_cpu = statistics.median(1e6 * r.run_cpu("recorder") / max(r.blocks, 1)
                                     for r in runs[True])
    print(f"recorder CPU: {recorder_cpu:.0f} us per block (~4 messages a block: /clock, sensor, "
          f"scalars, estimate)")

    print()
    mapping = bg.graph_mapping(block_size=args.block, record=True, pacing="fast",
                               duration_s=args.fast_duration)
    del mapping["axes"]["x"]["estimator"], mapping["axes"]["x"]["controller"]
    run = bg.run_graph(mapping, label="capacity: rig (fast pacing) + recorder only", env=env)
    bg.print_run(run)
    axis = run.axes["/x"]
    recorded = run.summary.axes["/x"].blocks if "/x" in run.summary.axes else 0
    print(f"  recording: {_recording_line(run)}")
    print(f"  rig ran at {axis.rtf:.2f}x real time; recorded {recorded} of {axis.blocks} blocks; "
          f"recorder closed the file {_recorder_close_s(run):.2f} s after the rig's last block "
          "(includes its 0.3 s quiet wait and the launcher's stop order)")
    print(f"after: {bg.load()}")


if __name__ == "__main__":
    sys.exit(main())
