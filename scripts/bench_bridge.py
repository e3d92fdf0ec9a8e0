#!/usr/bin/env python3
"""What the Foxglove bridge costs the graph: its real-time factor with and without a bridge.

    source scripts/env.sh
    python scripts/bench_bridge.py [--duration 5] [--pairs 3] [--cases idle layout waited]
                                   [--processes]

Each round runs the default scenario (no recording, lockstep, 1 ms blocks) four times back to
back: ``none`` without a bridge; ``idle`` with a bridge nobody watches; ``layout`` with a
WebSocket client in this process watching the topics ``config/foxglove/nanopos.json`` reads
(scalars, estimate, truth, tuning, mode, diagnostics: what the app subscribes to with the
shipped layout), subscribed on demand; ``waited`` the same client, with the rig waiting for
the bridge before block 0 (``wait_for: [/bridge]``, where the graph has named readers), which
has the bridge subscribe to every topic of the run (``/x/sensor`` too) for the whole run.
The machine is shared, so the figure that counts is the ratio of each bridge run's real-time
factor to the no-bridge run of the same round; the median over rounds is printed with every
ratio. Since other work changes the RTF
more than the bridge does, CPU is printed too, which load changes less: the bridge's over the
launch (psutil, start-up included) and the graph's nodes' (their rusage once reaped, start-up
included), with what the client received.
RTF comes from the rig's final ``progress:`` line in its log (as ``bench_graph.py`` reads it
without a recording). Every run gets its own ROS_DOMAIN_ID (from 170 + pid % 40, or
``NANOPOS_BENCH_DOMAIN``). Nothing here asserts a time.
"""
from __future__ import annotations

import argparse
import inspect
import json
import os
import pathlib
import re
import resource
import signal
import statistics
import subprocess
import sys
import tempfile
import threading
import time

import psutil

_PROGRESS = re.compile(r"progress: block \d+\S*.*?, ([\d.]+) s simulated, real-time factor "
                       r"([\d.]+)")
CASES = ("none", "idle", "layout", "waited")
LAYOUT = pathlib.Path(__file__).resolve().parent.parent / "config" / "foxglove" / "nanopos.json"


def load() -> str:
    return "load average " + " ".join(f"{v:.2f}" for v in os.getloadavg())


def rig_rtf(logs: pathlib.Path) -> float:
    """The real-time factor of the rig's final progress line (a rig or a container log)."""
    rtf = float("nan")
    for log in sorted(logs.glob("*.log")):
        text = log.read_text(errors="replace")
        if "rig finished" not in text:
            continue
        for match in _PROGRESS.finditer(text):
            rtf = float(match.group(2))
    return rtf


class Watcher(threading.Thread):
    """A Foxglove WebSocket client that subscribes to the channels of ``topics`` (None: every
    channel) and counts what comes."""

    def __init__(self, port: int, topics=None):
        super().__init__(daemon=True)
        from websockets.sync.client import connect

        self.connection = connect(f"ws://127.0.0.1:{port}", subprotocols=["foxglove.sdk.v1"],
                                  max_size=None, open_timeout=10)
        self.ws = self.connection.__enter__()
        self.topics = topics
        self.messages = 0
        self.bytes = 0
        self.next_id = 1
        self.start()

    def run(self):
        try:
            for frame in self.ws:
                if isinstance(frame, str):
                    message = json.loads(frame)
                    if message["op"] == "advertise":
                        subs = []
                        for channel in message["channels"]:
                            if self.topics is not None and channel["topic"] not in self.topics:
                                continue
                            subs.append({"id": self.next_id, "channelId": channel["id"]})
                            self.next_id += 1
                        if subs:
                            self.ws.send(json.dumps({"op": "subscribe",
                                                     "subscriptions": subs}))
                elif frame[0] == 1:
                    self.messages += 1
                    self.bytes += len(frame)
        except Exception:
            pass

    def close(self):
        self.connection.__exit__(None, None, None)
        self.join(5)


def layout_topics() -> set:
    from nanopos_bringup.bridge import layout_paths, path_topic

    return {path_topic(p) for p in layout_paths(json.loads(LAYOUT.read_text()))}


def start_bridge(domain: int):
    from nanopos_bringup.environment import executable_path, node_environment

    env = node_environment(domain)
    proc = subprocess.Popen([str(executable_path("nanopos_bringup", "bridge")), "--ros-args",
                             "-p", "port:=0"], env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True, start_new_session=True)
    deadline = time.monotonic() + 60
    for line in proc.stdout:
        match = re.search(r"serving ws://127\.0\.0\.1:(\d+)", line)
        if match:
            threading.Thread(target=lambda: [None for _ in proc.stdout], daemon=True).start()
            return proc, int(match.group(1))
        if time.monotonic() > deadline:
            break
    proc.kill()
    raise RuntimeError("the bridge did not start")


def stop(proc) -> None:
    if proc.poll() is None:
        os.killpg(proc.pid, signal.SIGINT)
        try:
            proc.wait(10)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()


def one_run(case: str, domain: int, duration_s: float, compose: bool | None) -> dict:
    from nanopos_bringup.launch import launch
    from nanopos_bringup.scenario import load_scenario

    scenario = load_scenario("default").with_duration(duration_s).without_recording()
    options = {}
    bridge = watcher = None
    if case != "none":
        bridge, port = start_bridge(domain)
        if case in ("layout", "waited"):
            watcher = Watcher(port, layout_topics())
        if case == "waited" and "wait_for" in inspect.signature(launch).parameters:
            options["wait_for"] = ["/bridge"]
    folder = pathlib.Path(tempfile.mkdtemp(prefix=f"nanopos-bench-bridge-{case}-"))
    before = load()
    cpu0 = psutil.Process(bridge.pid).cpu_times() if bridge else None
    graph0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    try:
        summary = launch(scenario, run_dir=folder, domain_id=domain, out=None,
                         compose=compose, **options)
        graph1 = resource.getrusage(resource.RUSAGE_CHILDREN)   # the run's nodes, reaped
        graph_cpu_s = (graph1.ru_utime + graph1.ru_stime) - (graph0.ru_utime + graph0.ru_stime)
        cpu_s = float("nan")
        if bridge is not None:
            cpu1 = psutil.Process(bridge.pid).cpu_times()
            cpu_s = (cpu1.user + cpu1.system) - (cpu0.user + cpu0.system)
        time.sleep(0.5)
        received = (watcher.messages, watcher.bytes) if watcher else (0, 0)
    finally:
        if watcher is not None:
            watcher.close()
        if bridge is not None:
            stop(bridge)
    rtf = rig_rtf(folder / "logs")
    return {"case": case, "rtf": rtf, "bridge_cpu_s": cpu_s, "graph_cpu_s": graph_cpu_s,
            "received": received,
            "load": before, "problems": list(summary.problems)}


def _median(values) -> float:
    values = [v for v in values if v == v]
    return statistics.median(values) if values else float("nan")


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--duration", type=float, default=5.0, help="simulated s per run")
    parser.add_argument("--pairs", type=int, default=3, help="rounds of the three cases")
    parser.add_argument("--cases", nargs="+", choices=CASES, default=list(CASES),
                        help="the cases of a round (none is always run first)")
    parser.add_argument("--processes", action="store_true",
                        help="a process per node (default: the launcher's default)")
    args = parser.parse_args()
    cases = ["none"] + [c for c in CASES if c in args.cases and c != "none"]
    compose = False if args.processes else None
    domain = int(os.environ.get("NANOPOS_BENCH_DOMAIN", 170 + os.getpid() % 40))
    print(f"machine: {os.cpu_count()} cores; {load()}")
    print(f"default scenario, {args.duration:g} s simulated, no recording, "
          f"{'a process per node' if args.processes else 'the launcher default layout'}; "
          f"cases in rotation: {', '.join(cases)}")
    rounds = []
    for k in range(args.pairs):
        row = {}
        for case in cases:
            result = one_run(case, domain, args.duration, compose)
            domain += 1
            row[case] = result
            extra = f", graph CPU {result['graph_cpu_s']:.1f} s"
            if case != "none":
                extra += f", bridge CPU {result['bridge_cpu_s']:.2f} s " \
                        f"({result['bridge_cpu_s'] / args.duration:.3f} s per simulated s)"
            if case in ("layout", "waited"):
                messages, size = result["received"]
                extra += f", client got {messages} messages, {size / 1e6:.2f} MB"
            print(f"round {k + 1} {case:<8} RTF {result['rtf']:.3f}{extra}  ({result['load']})"
                  + (f"  problems: {result['problems']}" if result["problems"] else ""),
                  flush=True)
        rounds.append(row)
    print()
    print(f"{'case':<10}{'RTF median':>12}{'RTF each':>30}{'ratio to none (median, each)':>36}")
    for case in cases:   # a failed run (no RTF) is left out of its median
        rtfs = [r[case]["rtf"] for r in rounds]
        ratios = [r[case]["rtf"] / r["none"]["rtf"] for r in rounds]
        print(f"{case:<10}{_median(rtfs):>12.3f}"
              f"{', '.join(f'{v:.3f}' for v in rtfs):>30}"
              f"{_median(ratios):>12.3f}  ({', '.join(f'{v:.3f}' for v in ratios)})")
    print(f"after: {load()}")


if __name__ == "__main__":
    sys.exit(main())
