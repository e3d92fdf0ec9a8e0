#!/usr/bin/env python3
"""How fast the ``nanopos`` command answers: ``--help`` of every command, and ``topic list`` /
``node list`` against a live graph.

    source scripts/env.sh
    python scripts/bench_cli.py [--repeats 5] [--domain-id 140] [--no-graph]
    python scripts/bench_cli.py --overlay DIR     # a copy of nanopos_bringup, e.g. before a change

Each figure is the median wall time of ``--repeats`` runs of the command as a user types it
(the ``nanopos`` wrapper on PATH, else ``python -m nanopos_bringup.cli``), with the fastest and
slowest run beside it. ``python -m nanopos_bringup.cli --help`` is timed too: the difference is
what the wrapper costs (it sources ``scripts/env.sh``). ``--overlay DIR`` times
``python -m nanopos_bringup.cli`` with ``DIR`` first on ``PYTHONPATH`` instead (DIR holding a
copy of the ``nanopos_bringup`` package), so that a change can be measured against the code
before it on the same machine.

The live graph is ``nanopos launch default --no-record --domain-id N`` (rig, estimator and
controller in lockstep, logs in a temporary folder), started in its own session after the
``--help`` runs and stopped by its pid at the end (SIGTERM, which the launcher takes as
Ctrl-C; SIGKILL after a grace period), with ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``. The
lists are timed once ``node list`` shows its three nodes; each list line says how many entries
the runs printed (fewest-most), so an answer that came back fast but short shows. Targets
(issue 13): 0.5 s for a help, 1.5 s for a list; reported as met or not. Other work on the
machine changes the figures (the load average is printed before and after). Benchmarks are
not tests: nothing here asserts a time.
"""
from __future__ import annotations

import argparse
import os
import shutil
import signal
import statistics
import subprocess
import sys
import tempfile
import time

import bench_graph as bg

HELP_TARGET_S = 0.5
LIST_TARGET_S = 1.5
GRAPH_NODES = ("/x/rig", "/x/estimator", "/x/controller")
HELP_COMMANDS = ([], ["run"], ["launch"], ["record"], ["replay"], ["report"], ["topic"],
                 ["topic", "list"], ["topic", "info"], ["topic", "echo"], ["topic", "hz"],
                 ["node"], ["node", "list"], ["param"], ["param", "get"], ["param", "set"])
LIST_COMMANDS = (["topic", "list"], ["node", "list"])


_OVERLAY: list[str] = []     # set by --overlay: the module, with a package copy first


def nanopos_command() -> list[str]:
    """The ``nanopos`` a user runs: the wrapper on PATH, else the module."""
    if _OVERLAY:
        return module_command()
    found = shutil.which("nanopos")
    return [found] if found else module_command()


def module_command() -> list[str]:
    return [sys.executable, "-m", "nanopos_bringup.cli"]


def timed_runs(command: list[str], repeats: int, env: dict) -> tuple[list[float], list[str]]:
    """Wall seconds and standard output of ``repeats`` runs of ``command``."""
    times, outputs = [], []
    for _ in range(repeats):
        start = time.perf_counter()
        done = subprocess.run(command, env=env, capture_output=True, text=True, timeout=120)
        times.append(time.perf_counter() - start)
        if done.returncode != 0:
            raise RuntimeError(f"{' '.join(command)} exited with {done.returncode}: "
                               f"{done.stderr.strip().splitlines()[-1:]}")
        outputs.append(done.stdout)
    return times, outputs


def figure_line(label: str, times: list[float], target_s: float, extra: str = "") -> str:
    median = statistics.median(times)
    verdict = "met" if median <= target_s else "NOT met"
    return (f"  {label:<34}{median:>8.3f}{min(times):>8.3f}{max(times):>8.3f}   "
            f"target {target_s:g} s {verdict}{extra}")


def bench_help(repeats: int, env: dict) -> None:
    print(f"  {'command':<34}{'median':>8}{'min':>8}{'max':>8}   (s, {repeats} runs each)")
    base = nanopos_command()
    for words in HELP_COMMANDS:
        times, _ = timed_runs(base + words + ["--help"], repeats, env)
        print(figure_line(" ".join(["nanopos", *words, "--help"]), times, HELP_TARGET_S))
    if base != module_command():
        times, _ = timed_runs(module_command() + ["--help"], repeats, env)
        print(figure_line("python -m nanopos_bringup.cli --help", times, HELP_TARGET_S))


def start_graph(domain_id: int, logs_dir: str, env: dict) -> subprocess.Popen:
    """The default scenario in lockstep, in a session of its own (stopped by its pid)."""
    command = nanopos_command() + ["launch", "default", "--duration", "600", "--no-record",
                                   "--record", logs_dir, "--domain-id", str(domain_id)]
    return subprocess.Popen(command, env=env, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL, stdin=subprocess.DEVNULL,
                            start_new_session=True)


def wait_for_graph_nodes(graph: subprocess.Popen, env: dict, timeout_s: float = 120.0) -> float:
    """Seconds until ``node list`` shows every node of the graph."""
    start = time.monotonic()
    while True:
        if graph.poll() is not None:
            raise RuntimeError(f"the graph exited with {graph.returncode} before it was up")
        done = subprocess.run(nanopos_command() + ["node", "list"], env=env,
                              capture_output=True, text=True, timeout=120)
        if all(name in done.stdout.split() for name in GRAPH_NODES):
            return time.monotonic() - start
        if time.monotonic() - start > timeout_s:
            raise RuntimeError(f"the graph's nodes did not all show within {timeout_s:g} s: "
                               f"{done.stdout.split()}")
        time.sleep(0.5)


def stop_graph(graph: subprocess.Popen, grace_s: float = 30.0) -> None:
    if graph.poll() is None:
        os.killpg(graph.pid, signal.SIGTERM)   # a shell's background job ignores SIGINT
        try:
            graph.wait(grace_s)
        except subprocess.TimeoutExpired:
            os.killpg(graph.pid, signal.SIGKILL)
            graph.wait()


def bench_lists(repeats: int, env: dict) -> None:
    print(f"  {'command':<34}{'median':>8}{'min':>8}{'max':>8}   (s, {repeats} runs each)")
    for words in LIST_COMMANDS:
        times, outputs = timed_runs(nanopos_command() + words, repeats, env)
        counts = [len(out.split()) for out in outputs]
        print(figure_line(" ".join(["nanopos", *words]), times, LIST_TARGET_S,
                          f", {min(counts)}-{max(counts)} entries"))


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--domain-id", type=int, default=140, help="ROS_DOMAIN_ID of the graph")
    parser.add_argument("--no-graph", action="store_true", help="only the --help figures")
    parser.add_argument("--overlay", metavar="DIR",
                        help="time python -m nanopos_bringup.cli with DIR first on PYTHONPATH")
    args = parser.parse_args()
    env = dict(os.environ, ROS_DOMAIN_ID=str(args.domain_id),
               ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    if args.overlay:
        _OVERLAY.append(args.overlay)
        env["PYTHONPATH"] = os.pathsep.join([args.overlay, env.get("PYTHONPATH", "")])
    print(f"machine: {bg.machine()}; {bg.load()}")
    print(f"command: {' '.join(nanopos_command())}"
          + (f" (PYTHONPATH first: {args.overlay})" if args.overlay else ""))
    print("--help of every command:")
    bench_help(args.repeats, env)
    if args.no_graph:
        return
    with tempfile.TemporaryDirectory(prefix="bench_cli_") as logs_dir:
        graph = start_graph(args.domain_id, logs_dir, env)
        try:
            up_s = wait_for_graph_nodes(graph, env)
            print(f"live graph (default scenario, domain {args.domain_id}) up after "
                  f"{up_s:.1f} s; {bg.load()}")
            bench_lists(args.repeats, env)
        finally:
            stop_graph(graph)
    print(f"after: {bg.load()}")


if __name__ == "__main__":
    main()
