#!/usr/bin/env python3
"""How late this machine wakes a sleeping process: the floor under realtime pacing's misses.

A realtime rig sleeps until each block's deadline and must be running again within the block
length. This measures, with no ROS and nothing else of the project, how late a sleep of
``--sleep-ms`` ends (the wake-up latency, as ``cyclictest`` does for C): median, p99, p99.9 and
max, and how many wake-ups came more than one block (``--block-ms``) late: each of those would
have been at least one missed block, whatever the graph does.

    python scripts/bench_wakeup.py [--seconds 10] [--sleep-ms 0.1 0.5] [--block-ms 1]
    python scripts/bench_wakeup.py --fifo 10        # the same at real-time priority
    chrt -f 10 python scripts/bench_wakeup.py       # (as this)

``--fifo N`` sets this process to SCHED_FIFO N itself (root or CAP_SYS_NICE; it says so when
refused). A miss counted the rig's way - per block, as ``bench_realtime.py``'s floor does -
is at least one per wake-up later than a block; this counts the wake-ups.

Benchmarks are not tests: nothing here asserts a time.
"""
from __future__ import annotations

import argparse
import os
import time

import numpy as np


def wakeup_lateness_ms(sleep_s: float, seconds: float) -> np.ndarray:
    """Lateness of each ``time.sleep(sleep_s)`` over ``seconds`` of wall time, in ms."""
    lateness = []
    end = time.perf_counter() + seconds
    while time.perf_counter() < end:
        start = time.perf_counter()
        time.sleep(sleep_s)
        lateness.append(time.perf_counter() - start - sleep_s)
    return 1e3 * np.asarray(lateness)


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--seconds", type=float, default=10.0, help="wall s per sleep length")
    parser.add_argument("--sleep-ms", type=float, nargs="+", default=[0.1, 0.5])
    parser.add_argument("--block-ms", type=float, default=1.0,
                        help="a wake-up later than this is a missed block")
    parser.add_argument("--fifo", type=int, metavar="PRIORITY",
                        help="run at SCHED_FIFO PRIORITY (as chrt -f PRIORITY)")
    args = parser.parse_args()
    if args.fifo is not None:
        try:
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(args.fifo))
        except PermissionError as err:
            print(f"SCHED_FIFO not permitted here ({err.strerror}): measuring at the current "
                  "policy")
    policy = {os.SCHED_OTHER: "SCHED_OTHER", os.SCHED_FIFO: "SCHED_FIFO",
              os.SCHED_RR: "SCHED_RR"}.get(os.sched_getscheduler(0), "other")
    print(f"{os.cpu_count()} CPUs, {policy} priority {os.sched_getparam(0).sched_priority}, "
          f"load average {' '.join(f'{v:.2f}' for v in os.getloadavg())}")
    for sleep_ms in args.sleep_ms:
        late = wakeup_lateness_ms(sleep_ms * 1e-3, args.seconds)
        over = int(np.sum(late > args.block_ms))
        print(f"sleep {sleep_ms:g} ms x {late.size}: lateness median {np.median(late):.3f}, "
              f"p99 {np.percentile(late, 99):.3f}, p99.9 {np.percentile(late, 99.9):.3f}, "
              f"max {late.max():.3f} ms; later than {args.block_ms:g} ms: {over} "
              f"({over / args.seconds:.1f} a second)")


if __name__ == "__main__":
    main()
