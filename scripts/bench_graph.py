#!/usr/bin/env python3
"""Benchmark of the whole node graph: rig + estimator + controller + recorder, one process each
(or composed: one process per axis), lockstep pacing, as ``nanopos launch`` runs it.

For each case it prints the real-time factor (simulated s per wall s, from the rig's final
diagnostics in the recording, else from its log), the wall time per block, the share of it the
rig spent waiting for its lockstep peers, and per node the CPU time spent during the run
(per block and in total) and the peak resident memory. Cases: blocks of 30 and 300 samples
(1 ms and 10 ms at 30 kHz) by default; ``--rates``, ``--block-ms`` and ``--axes`` add the
sample-rate and axis-count points of docs/performance.md (``--matrix``: all of them). Each run
gets its own ``ROS_DOMAIN_ID`` (from 150, or ``NANOPOS_BENCH_DOMAIN``).

    source scripts/env.sh
    python scripts/bench_graph.py [--duration 3] [--blocks 30 300] [--repeats 1]
    python scripts/bench_graph.py --matrix            # 30/50 kHz x 1/10 ms x 1/2 axes
    python scripts/bench_graph.py --rates 30000 50000 --block-ms 1 10 --axes 1 2
    python scripts/bench_graph.py --no-record --drop controller   # what limits the graph
    python scripts/bench_graph.py --ab DIR --blocks 30 --repeats 3  # current vs patched copy
    python scripts/bench_graph.py --compose           # each axis's nodes in one container
    python scripts/bench_graph.py --ab-compose --repeats 3   # processes vs composed, alternately

A proposed change is measured without editing the repo: copy the Python packages, patch the
copy, and pass its folder as ``--overlay DIR`` (first on the nodes' and the launcher's
PYTHONPATH) or ``--ab DIR`` (current code and the copy alternately, each run in a fresh
process, with their ratio). docs/performance.md has the recipe.

CPU per node: psutil on the node processes, found through ``/proc/<pid>/cmdline`` holding the
run folder (every node gets a parameters file there), sampled every 0.1 s; "run" CPU is the
part between the rig's first block and its last (the window the rig's own wall clock measures,
placed by the time stamp of its "rig finished" log line), "total" includes start-up (imports,
numba cache loads, discovery) and shutdown. Peak memory is ``VmHWM`` of each process. With two
axes, "per block" counts the blocks of both. Composed, a process is a container (``x.container``:
the axis's rig, estimator, controller and, with one axis, the recorder).

No scenario in config/scenarios has a supervisor, so it is left out unless ``--supervisor``
adds one (with ``wait_for_estimate``, as the launcher sets it). Benchmarks are not tests:
nothing here asserts on wall-clock time; the 2x target is reported as met or not. Other work
on the machine changes the figures: every run prints the load average before and after.
"""
from __future__ import annotations

import argparse
import copy
import dataclasses
import itertools
import os
import pathlib
import re
import shutil
import sys
import tempfile
import threading
import time

import psutil
import yaml

ROOT = pathlib.Path(__file__).resolve().parent.parent
TARGET_RTF = 2.0
POLL_S = 0.1
_DOMAIN = itertools.count(int(os.environ.get("NANOPOS_BENCH_DOMAIN", "150")))

_LOG_LINE = re.compile(r"^\[(\w+)\] \[(\d+\.\d+)\] \[([^\]]+)\]: (.*)$")


# --- the machine ---------------------------------------------------------------------------
def machine() -> str:
    model = "?"
    with open("/proc/cpuinfo") as info:
        for line in info:
            if line.startswith("model name"):
                model = line.split(":", 1)[1].strip()
                break
    mem_gib = psutil.virtual_memory().total / 2**30
    return f"{os.cpu_count()} cores ({model}), {mem_gib:.1f} GiB RAM"


def load() -> str:
    one, five, fifteen = os.getloadavg()
    return f"load average {one:.2f} {five:.2f} {fifteen:.2f}"


# --- scenarios -----------------------------------------------------------------------------
def _read(name: str) -> dict:
    return yaml.safe_load((ROOT / "config" / "scenarios" / f"{name}.yaml").read_text())


def graph_mapping(*, block_size: int = 30, sample_rate_hz: float = 30000.0, axes: int = 1,
                  record: bool = True, pacing: str = "lockstep", duration_s: float = 3.0,
                  supervisor: bool = False, drop=(), compose: bool = False) -> dict:
    """The default scenario (X axis, IRC retuned online after a payload at 0.1 s) at the given
    block size, rate and pacing; a second axis is payload_down's Y axis (its own estimator and
    controller)."""
    data = copy.deepcopy(_read("default"))
    axis_x = data["axes"]["x"]
    data["axes"] = {"x": axis_x}
    if axes >= 2:
        data["axes"]["y"] = copy.deepcopy(_read("payload_down")["axes"]["y"])
    if axes > 2:
        raise ValueError("at most 2 axes (x, y)")
    for sections in data["axes"].values():
        sections["rig"]["block_size"] = int(block_size)
        sections["rig"]["sample_rate_hz"] = float(sample_rate_hz)
        if supervisor:
            sections["supervisor"] = {}
        for section in drop:
            sections.pop(section, None)
    data.update(record=record, pacing=pacing, duration_s=float(duration_s), compose=compose)
    return data


# --- one run -------------------------------------------------------------------------------
@dataclasses.dataclass
class NodeUsage:
    label: str
    pid: int
    samples: list = dataclasses.field(default_factory=list)   # (epoch s, cpu s)
    peak_rss: int = 0

    def cpu_at(self, when: float) -> float:
        """CPU seconds at epoch ``when`` (linear between samples)."""
        s = self.samples
        if not s:
            return 0.0
        if when <= s[0][0]:
            return s[0][1]
        for (t0, c0), (t1, c1) in zip(s, s[1:]):
            if t0 <= when <= t1:
                return c0 + (c1 - c0) * (when - t0) / max(t1 - t0, 1e-9)
        return s[-1][1]

    @property
    def cpu_total(self) -> float:
        return self.samples[-1][1] if self.samples else 0.0


@dataclasses.dataclass
class AxisResult:
    namespace: str
    blocks: int
    sim_s: float
    wall_s: float
    rtf: float
    rtf_source: str
    lockstep_wait_s: float
    deadline_misses: int
    finished_epoch: float


@dataclasses.dataclass
class GraphRun:
    label: str
    run_dir: pathlib.Path
    domain_id: int
    load_before: str
    load_after: str
    axes: dict
    nodes: dict            # label -> NodeUsage
    summary: object        # RunSummary from launch()
    launch_wall_s: float
    bag_bytes: int
    window: tuple          # (start epoch, end epoch) of the rigs' run
    recorder_closed: float = float("nan")   # epoch of the recorder's "recording closed"

    @property
    def rtf(self) -> float:
        return min(a.rtf for a in self.axes.values())

    @property
    def blocks(self) -> int:
        return sum(a.blocks for a in self.axes.values())

    def run_cpu(self, label: str) -> float:
        usage = self.nodes[label]
        return usage.cpu_at(self.window[1]) - usage.cpu_at(self.window[0])


def _label(cmdline: list[str], run_dir: str) -> str | None:
    files = [pathlib.Path(arg).stem for arg in cmdline
             if arg.startswith(run_dir) and arg.endswith(".yaml")]
    if not files:
        return None
    if any(arg.endswith("/container") for arg in cmdline):   # x.container: the axis's nodes
        return next(f for f in files if f.endswith(".rig")).replace(".rig", ".container")
    return files[0]                                           # x.rig, x.estimator, recorder


def _poll(run_dir: str, nodes: dict, done: threading.Event, extra_pids=()) -> None:
    known: dict[int, psutil.Process] = {}
    while not done.is_set():
        for proc in psutil.process_iter(["pid", "cmdline"]):
            if proc.pid in known:
                continue
            label = _label(proc.info["cmdline"] or [], run_dir)
            if label is not None and label not in nodes:
                nodes[label] = NodeUsage(label, proc.pid)
                known[proc.pid] = proc
        for pid in extra_pids:
            if pid not in known:
                known[pid] = psutil.Process(pid)
                nodes.setdefault("bench(probe)", NodeUsage("bench(probe)", pid))
        now = time.time()
        for usage in list(nodes.values()):
            proc = known.get(usage.pid)
            if proc is None:
                continue
            try:
                with proc.oneshot():
                    cpu = proc.cpu_times()
                    usage.samples.append((now, cpu.user + cpu.system))
                with open(f"/proc/{usage.pid}/status") as status:
                    for line in status:
                        if line.startswith("VmHWM:"):
                            usage.peak_rss = max(usage.peak_rss, int(line.split()[1]) * 1024)
                            break
            except (psutil.NoSuchProcess, psutil.ZombieProcess, FileNotFoundError,
                    ProcessLookupError):
                known.pop(usage.pid, None)
        done.wait(POLL_S)


def _log_lines(path: pathlib.Path):
    if not path.exists():
        return
    for line in path.read_text(errors="replace").splitlines():
        match = _LOG_LINE.match(line)
        if match:
            yield match.group(1), float(match.group(2)), match.group(3), match.group(4)


def _rig_from_log(path: pathlib.Path):
    """(blocks, sim s, rtf, epoch of "rig finished") from the rig's log."""
    blocks, sim_s, rtf, finished = 0, 0.0, float("nan"), float("nan")
    for _level, epoch, _name, text in _log_lines(path):
        match = re.search(r"progress: block (\d+)\S*.*?, ([\d.]+) s simulated, "
                          r"real-time factor ([\d.]+)", text)
        if match:
            blocks, sim_s, rtf = int(match.group(1)), float(match.group(2)), float(match.group(3))
        if text.startswith("rig finished"):
            finished = epoch
    return blocks, sim_s, rtf, finished


def _rig_diagnostics(bag_dir: pathlib.Path, namespaces) -> dict:
    """The last diagnostics each rig published, from the recording."""
    from nanopos_bringup.bag import BagReader
    found = {}
    reader = BagReader(bag_dir)
    for topic, _type, _log_ns, msg in reader.messages([f"{ns}/diagnostics" for ns in namespaces]):
        for status in msg.status:
            if status.name.endswith("/rig"):
                found[topic.rsplit("/", 1)[0]] = {kv.key: kv.value for kv in status.values}
    return found


def run_graph(mapping: dict, *, label: str, domain_id: int | None = None, keep: bool = False,
              run_dir: pathlib.Path | None = None, env=None, before=None, after=None,
              extra_pids=(), wait_for=()) -> GraphRun:
    """Launch the scenario ``mapping`` (full graph, each node its own process), measure it and
    return the figures. ``before(run_dir, domain_id)`` / ``after()`` run around the launch (a
    probe node, say); ``wait_for`` names readers besides the graph's recorder (a probe that
    answers ``~/endpoints_matched``), which the rigs then wait for by name."""
    from nanopos_bringup.launch import launch
    from nanopos_bringup.scenario import scenario_from_mapping

    domain_id = next(_DOMAIN) if domain_id is None else domain_id
    scenario = scenario_from_mapping(mapping, label.replace(" ", "_"))
    folder = pathlib.Path(run_dir or tempfile.mkdtemp(prefix="nanopos-bench-"))
    nodes: dict[str, NodeUsage] = {}
    done = threading.Event()
    load_before = load()
    if before is not None:
        before(folder, domain_id)
    poller = threading.Thread(target=_poll, args=(str(folder), nodes, done, extra_pids),
                              daemon=True)
    poller.start()
    started = time.monotonic()
    try:
        summary = launch(scenario, run_dir=folder, domain_id=domain_id, out=None, env=env,
                         wait_for=wait_for)
    finally:
        done.set()
        poller.join()
        if after is not None:
            after()
    launch_wall_s = time.monotonic() - started
    axes = {}
    bag = folder / "bag"
    diagnostics = _rig_diagnostics(bag, scenario.rigs) if scenario.record and bag.exists() else {}
    process = "container" if scenario.compose else "rig"
    for namespace in scenario.rigs:
        log = folder / "logs" / f"{namespace.strip('/')}.{process}.log"
        blocks, sim_s, rtf, finished = _rig_from_log(log)
        values = diagnostics.get(namespace)
        if values:
            axes[namespace] = AxisResult(
                namespace, int(values["blocks_published"]), float(values["sim_time_s"]),
                float(values["wall_time_s"]), float(values["real_time_factor"]), "recording",
                float(values["lockstep_wait_s"]), int(values["deadline_misses"]), finished)
        else:
            wall_s = sim_s / rtf if rtf > 0 else float("nan")
            axes[namespace] = AxisResult(namespace, blocks, sim_s, wall_s, rtf, "log",
                                         float("nan"), -1, finished)
    start = min(a.finished_epoch - a.wall_s for a in axes.values())
    end = max(a.finished_epoch for a in axes.values())
    bag_bytes = sum(p.stat().st_size for p in bag.glob("*.mcap")) if bag.exists() else 0
    from nanopos_bringup.launch import recorder_is_composed
    recorder_log = (f"{next(iter(scenario.rigs)).strip('/')}.container.log"
                    if scenario.compose and recorder_is_composed(scenario) else "recorder.log")
    closed = [epoch for _level, epoch, _name, text in _log_lines(folder / "logs" / recorder_log)
              if text.startswith("recording closed")]
    result = GraphRun(label, folder, domain_id, load_before, load(), axes, nodes, summary,
                      launch_wall_s, bag_bytes, (start, end),
                      closed[-1] if closed else float("nan"))
    if not keep and run_dir is None:
        shutil.rmtree(folder, ignore_errors=True)
    return result


def node_env(pairs=(), overlay: str | None = None) -> dict | None:
    """The nodes' environment: this one plus ``KEY=VALUE`` pairs and a PYTHONPATH overlay."""
    if not pairs and not overlay:
        return None
    env = dict(os.environ)
    for pair in pairs:
        key, _, value = pair.partition("=")
        env[key] = value
    if overlay:
        env.setdefault("NANOPOS_CONFIG", str(ROOT / "config"))
        env["PYTHONPATH"] = os.pathsep.join(
            [str(pathlib.Path(overlay).resolve())] + [p for p in env.get("PYTHONPATH", "").split(
                os.pathsep) if p])
    return env


def use_overlay(overlay: str) -> None:
    """Import this process's nanopos packages (the launcher) from ``overlay`` too; the copies
    find config/ through NANOPOS_CONFIG."""
    sys.path.insert(0, str(pathlib.Path(overlay).resolve()))
    os.environ.setdefault("NANOPOS_CONFIG", str(ROOT / "config"))


def _node_order(label: str) -> tuple:
    kind = label.split(".")[-1]
    order = {"container": 0, "rig": 0, "estimator": 1, "controller": 2, "supervisor": 3,
             "recorder": 4}
    return (order.get(kind, 5), label)


def print_run(run: GraphRun, out=sys.stdout) -> None:
    def say(text=""):
        print(text, file=out, flush=True)
    say(f"{run.label}  (domain {run.domain_id}; {run.load_before} before, {run.load_after} after)")
    for axis in run.axes.values():
        per_block_ms = 1e3 * axis.wall_s / max(axis.blocks, 1)
        wait = (f", lockstep wait {100 * axis.lockstep_wait_s / axis.wall_s:.0f} % of wall"
                if axis.lockstep_wait_s == axis.lockstep_wait_s else "")
        say(f"  {axis.namespace}: {axis.blocks} blocks, {axis.sim_s:.3f} s simulated in "
            f"{axis.wall_s:.2f} s wall: real-time factor {axis.rtf:.3f} ({axis.rtf_source}), "
            f"{per_block_ms:.3f} ms wall per block{wait}"
            + (f", {axis.deadline_misses} deadline misses" if axis.deadline_misses > 0 else ""))
    blocks = max(run.blocks, 1)
    window_s = run.window[1] - run.window[0]
    say(f"  {'node':<16}{'run CPU s':>10}{'us/block':>10}{'% of 1 core':>12}"
        f"{'total CPU s':>12}{'peak RSS MiB':>14}")
    total = 0.0
    for label in sorted(run.nodes, key=_node_order):
        usage = run.nodes[label]
        cpu = run.run_cpu(label)
        total += cpu
        say(f"  {label:<16}{cpu:>10.2f}{1e6 * cpu / blocks:>10.0f}"
            f"{100 * cpu / max(window_s, 1e-9):>12.0f}{usage.cpu_total:>12.2f}"
            f"{usage.peak_rss / 2**20:>14.0f}")
    say(f"  {'all nodes':<16}{total:>10.2f}{1e6 * total / blocks:>10.0f}"
        f"{100 * total / max(window_s, 1e-9):>12.0f}   (2 cores = 200 %)")
    if run.summary is not None and run.summary.problems:
        say(f"  problems: {'; '.join(run.summary.problems)}")


def figures(run: GraphRun) -> dict:
    """The run's figures as plain data (what an ``--ab`` child hands to its parent)."""
    window_s = run.window[1] - run.window[0]
    sim_s = min(a.sim_s for a in run.axes.values())
    return {"label": run.label, "rtf": run.rtf, "blocks": run.blocks, "sim_s": sim_s,
            "window_s": window_s, "load": run.load_before,
            "cpu": {label: run.run_cpu(label) for label in run.nodes},
            "rss": {label: u.peak_rss for label, u in run.nodes.items()},
            "problems": list(run.summary.problems) if run.summary is not None else []}


def _case_label(rate: float, block: int, n_axes: int) -> str:
    return (f"{rate / 1e3:g} kHz, block {block} ({1e3 * block / rate:g} ms), "
            f"{n_axes} ax{'is' if n_axes == 1 else 'es'}")


def _summary_line(f: dict) -> str:
    cpu = sum(f["cpu"].values())
    return (f"{f['label']:<34}{f['rtf']:>8.3f}{1e3 * f['window_s'] / max(f['blocks'], 1):>10.3f}"
            f"{1e6 * cpu / max(f['blocks'], 1):>12.0f}{cpu / f['sim_s']:>12.2f}   {f['load']}")


_SUMMARY_HEAD = (f"{'case':<34}{'RTF':>8}{'ms/block':>10}{'CPU us/blk':>12}{'CPU s/sim s':>12}"
                 "   load before")


def _cases(args, repeats: int | None = None):
    """(rate, block size, axes, repeat) of every run asked for."""
    out = []
    for rate in args.rates:
        sizes = ([max(1, round(rate * ms / 1e3)) for ms in args.block_ms] if args.block_ms
                 else args.blocks)
        for block, n_axes, k in itertools.product(sizes, args.axes,
                                                  range(args.repeats if repeats is None
                                                        else repeats)):
            out.append((rate, block, n_axes, k))
    return out


def _run_child(args, overlay: str | None, rate: float, block: int, n_axes: int,
               compose: bool = False, tag: str | None = None) -> dict:
    """One case in a fresh process (so that the launcher, too, comes from ``overlay``)."""
    import json
    import subprocess
    command = [sys.executable, __file__, "--child", "--duration", str(args.duration),
               "--blocks", str(block), "--rates", str(rate), "--axes", str(n_axes)]
    command += ["--no-record"] * args.no_record + ["--supervisor"] * args.supervisor
    command += ["--pacing", args.pacing] + (["--drop", *args.drop] if args.drop else [])
    command += ["--compose"] * compose
    if overlay:
        command += ["--overlay", overlay] + [f"--env={e}" for e in args.env]
    env = dict(os.environ, NANOPOS_BENCH_DOMAIN=str(next(_DOMAIN)))   # a domain per run
    result = subprocess.run(command, capture_output=True, text=True, env=env)
    lines = result.stdout.splitlines()
    for line in lines:
        if not line.startswith("@@"):
            print(f"  [{tag or ('patched' if overlay else 'current')}] " + line, flush=True)
    data = [line[2:] for line in lines if line.startswith("@@")]
    if result.returncode or not data:
        raise RuntimeError(f"case failed ({result.returncode}): {result.stderr[-2000:]}")
    return json.loads(data[-1])


def _ab(args) -> None:
    """Two variants alternately, ``--repeats`` times per case: the current code and
    ``--ab OVERLAY`` ("current", "patched"), or ``--ab-compose``: a process per node and a
    container per axis ("processes", "composed")."""
    import statistics
    if args.ab_compose:
        a, b = "processes", "composed"
        print(f"A/B: a process per node vs a container per axis, alternating, "
              f"{args.repeats} run(s) each")
    else:
        a, b = "current", "patched"
        print(f"A/B: current repo vs overlay {args.ab} (env {' '.join(args.env) or '-'}), "
              f"alternating, {args.repeats} run(s) each")
    rows = []
    for rate, block, n_axes, _ in _cases(args, repeats=1):
        runs = {a: [], b: []}
        for _ in range(args.repeats):
            if args.ab_compose:
                runs[a].append(_run_child(args, None, rate, block, n_axes, tag=a))
                runs[b].append(_run_child(args, None, rate, block, n_axes, compose=True, tag=b))
            else:
                runs[a].append(_run_child(args, None, rate, block, n_axes))
                runs[b].append(_run_child(args, args.ab, rate, block, n_axes))
        rows.append((_case_label(rate, block, n_axes), runs))
    print()
    print(f"{'case':<34}{'':<9}{'RTF runs':>20}{'median':>8}{'CPU us/blk':>12}  per node")
    for label, runs in rows:
        for which in (a, b):
            rtf = [f["rtf"] for f in runs[which]]
            nodes = sorted(runs[which][0]["cpu"], key=_node_order)
            per_node = {n: statistics.median(1e6 * f["cpu"].get(n, 0) / max(f["blocks"], 1)
                                             for f in runs[which]) for n in nodes}
            total = statistics.median(1e6 * sum(f["cpu"].values()) / max(f["blocks"], 1)
                                      for f in runs[which])
            print(f"{label:<34}{which:<9}{', '.join(f'{v:.3f}' for v in rtf):>20}"
                  f"{statistics.median(rtf):>8.3f}{total:>12.0f}  "
                  + " ".join(f"{n} {v:.0f}" for n, v in per_node.items()))
        ratio = (statistics.median(f["rtf"] for f in runs[b])
                 / statistics.median(f["rtf"] for f in runs[a]))
        print(f"{label:<34}{'ratio':<9}{'':>20}{ratio:>8.2f}  ({b} / {a}, same session)")


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--duration", type=float, default=3.0, help="simulated s per run")
    parser.add_argument("--blocks", type=int, nargs="+", default=[30, 300],
                        help="block sizes in samples")
    parser.add_argument("--block-ms", type=float, nargs="+",
                        help="block lengths in ms instead (the size follows each rate)")
    parser.add_argument("--rates", type=float, nargs="+", default=[30000.0])
    parser.add_argument("--axes", type=int, nargs="+", default=[1])
    parser.add_argument("--no-record", action="store_true", help="leave the recorder out")
    parser.add_argument("--supervisor", action="store_true", help="add a POEDM supervisor")
    parser.add_argument("--drop", nargs="+", default=[], choices=["estimator", "controller"],
                        help="leave these nodes out (to find what limits the graph)")
    parser.add_argument("--pacing", default="lockstep", choices=["lockstep", "fast"])
    parser.add_argument("--repeats", type=int, default=1)
    parser.add_argument("--keep", action="store_true", help="keep the run folders")
    parser.add_argument("--env", action="append", default=[], metavar="KEY=VALUE",
                        help="extra environment of the nodes (e.g. OPENBLAS_NUM_THREADS=1)")
    parser.add_argument("--overlay", metavar="DIR",
                        help="put DIR first on the nodes' PYTHONPATH (patched package copies, "
                             "to measure a proposed change without editing the repo)")
    parser.add_argument("--ab", metavar="DIR",
                        help="run every case with the current code and with overlay DIR "
                             "alternately and print both with their ratio")
    parser.add_argument("--compose", action="store_true",
                        help="each axis's nodes in one container process (with one axis, the "
                             "recorder too)")
    parser.add_argument("--ab-compose", action="store_true",
                        help="run every case as a process per node and composed, alternately, "
                             "and print both with their ratio")
    parser.add_argument("--matrix", action="store_true",
                        help="30 and 50 kHz, 1 and 10 ms blocks, 1 and 2 axes")
    parser.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.matrix:
        args.rates, args.block_ms, args.axes = [30000.0, 50000.0], [1.0, 10.0], [1, 2]
    if args.ab or args.ab_compose:
        print(f"machine: {machine()}; {load()}")
        _ab(args)
        print(f"after: {load()}")
        return
    env = node_env(args.env, args.overlay)
    if args.overlay:   # the launcher runs in this process: it takes the overlay too
        use_overlay(args.overlay)
    if not args.child:
        print(f"machine: {machine()}; {load()}")
        if env is not None:
            print(f"node environment: {' '.join(args.env)}"
                  + (f" PYTHONPATH overlay {args.overlay}" if args.overlay else ""))
        nodes = ["rig"] + [n for n in ("estimator (algebraic)", "controller (IRC)")
                           if n.split()[0] not in args.drop]
        nodes += ["supervisor"] * args.supervisor + ["recorder"] * (not args.no_record)
        print(f"graph: {' + '.join(nodes)}, "
              + ("composed (a container per axis), " if args.compose else "a process each, ")
              + f"{args.pacing}, {args.duration:g} s simulated per run, default scenario "
              "(payload at 0.1 s)")
    results = []
    for rate, block, n_axes, _ in _cases(args):
        mapping = graph_mapping(block_size=block, sample_rate_hz=rate, axes=n_axes,
                                record=not args.no_record, duration_s=args.duration,
                                supervisor=args.supervisor, drop=args.drop, pacing=args.pacing,
                                compose=args.compose)
        run = run_graph(mapping, label=_case_label(rate, block, n_axes), keep=args.keep,
                        env=env)
        print_run(run)
        results.append((rate, block, n_axes, figures(run)))
    if args.child:
        import json
        print("@@" + json.dumps(results[-1][3]), flush=True)
        return
    print()
    print(_SUMMARY_HEAD)
    for *_case, f in results:
        print(_summary_line(f))
    one_ms = [f for rate, block, n_axes, f in results
              if abs(block / rate - 1e-3) < 1e-9 and n_axes == 1]
    if one_ms:
        best = max(f["rtf"] for f in one_ms)
        print(f"target >= {TARGET_RTF:g}x real time with 1 ms blocks: "
              f"{'MET' if best >= TARGET_RTF else 'NOT MET'} (best {best:.3f}x)")
    _ratios(results)
    print(f"after: {load()}")


def _ratios(results) -> None:
    """Cost growth between the measured points, each pair from this session."""
    def cpu_per_sim_s(f):
        return sum(f["cpu"].values()) / f["sim_s"]

    def first(rate, block, n_axes):
        found = [f for r, b, n, f in results if (r, b, n) == (rate, block, n_axes)]
        return found[0] if found else None

    cases = {(r, b, n) for r, b, n, _ in results}
    for rate, block, n_axes in sorted(cases):
        base = first(rate, block, n_axes)
        for other, what in (((rate, block * 10, n_axes), "block x10"),
                            ((rate * 5 / 3, round(block * 5 / 3), n_axes),
                             "rate x5/3, same ms"),
                            ((rate, block, n_axes + 1), "one more axis")):
            f = first(*other)
            if f is None:
                continue
            print(f"{what:<20} from {base['label']}: RTF x{f['rtf'] / base['rtf']:.2f}, "
                  f"CPU per simulated s x{cpu_per_sim_s(f) / cpu_per_sim_s(base):.2f}")


if __name__ == "__main__":
    main()
