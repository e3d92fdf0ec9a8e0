#!/usr/bin/env python3
"""The default scenario's speed from outside, against the floor rclpy itself sets.

    source scripts/env.sh
    python scripts/bench_default.py [--repeats 3] [--long 10] [--short 1] [--supervisor]
                                    [--processes] [--floor-blocks 5000]

Real-time factor from outside: ``nanopos launch default --duration LONG`` and ``--duration
SHORT`` are timed as whole commands (start-up, shutdown and summary cancel in the difference):
``RTF = (LONG - SHORT) / (wall_LONG - wall_SHORT)``. CPU per block: the CPU time of the
graph's processes (what the launcher started, sampled with psutil until each ends), differenced
the same way, over the extra blocks.

The floor: one process, rclpy's EventsExecutor, the graph's nodes as bare rclpy nodes that do
no work but move the same messages with the same QoS: per block a ``SensorBlock`` of the run's
size to two readers (the estimator and the recorder), a
``ParameterEstimate`` answer to the rig, the controller and the recorder, and ``/clock``,
``scalars`` and ``ControllerTuning`` (to the rig and the recorder) as often per block as the
long run recorded them, each block waited for in lockstep as the rig does. Its CPU per block is
what any rclpy graph with this traffic costs; the ratio of the graph's to it says how much the
nanopos code adds. The target's floor moves the per-block messages (sensor, estimate, mode)
as the graph's nodes do, as CDR bytes published and taken raw (``nanopos_common.cdr``); a
second floor moves them as typed messages (refilled, one per topic), as the graph did before,
for comparison. Both are measured between each pair's two launches (the least of three runs
each) and the ratios are taken pair by pair, since the machine's speed drifts between pairs.
``--supervisor`` adds a POEDM supervisor to the scenario, and to the floor a supervisor that
reads the sensor and the estimate and answers each block with a ``SupervisorMode``.

The work alone: each pair also runs the scenario through ``nanopos_bringup.pipeline`` in this
process (the sample loop, the estimator, the controller's decisions and the supervisor as the
nodes run them, with no ROS, no messages and no recording), long minus short. Its CPU per block
over the bytes floor is what the ratio target would have to leave room for (0.3 of the floor
for all of the nanopos code, its glue to rclpy included). Its parts (``WORK_PARTS``) are timed
in two more runs by wrapping the functions that do them: the decisions and the estimator's
answers, and within them the code that is compiled already and the decisions' LAPACK calls,
the part of the work that no rewrite of the Python around it would take out. The machine and
its load are printed; tests never assert these figures (docs/performance.md).
"""
from __future__ import annotations

import argparse
import array
import os
import pathlib
import statistics
import subprocess
import sys
import tempfile
import time

import bootstrap  # noqa: E402,F401  (puts src/ packages on sys.path)
import psutil
import yaml

# isort: split
from bench_graph import load, machine  # noqa: E402

ROOT = pathlib.Path(__file__).resolve().parent.parent
TARGET_RTF = 2.0
TARGET_RTF_SUPERVISOR = 1.5
TARGET_FLOOR_RATIO = 1.3
POLL_S = 0.05
FLOOR_RUNS = 3


def scenario_file(folder: pathlib.Path, supervisor: bool) -> pathlib.Path:
    """config/scenarios/default.yaml, with a supervisor section if asked."""
    data = yaml.safe_load((ROOT / "config" / "scenarios" / "default.yaml").read_text())
    if supervisor:
        data["axes"]["x"]["supervisor"] = {}
    path = folder / ("default_supervisor.yaml" if supervisor else "default.yaml")
    path.write_text(yaml.safe_dump(data))
    return path


def timed_launch(scenario: pathlib.Path, duration_s: float, run_dir: pathlib.Path,
                 processes: bool, domain_id: int) -> tuple[float, float]:
    """Wall seconds of one ``nanopos launch`` as a whole command, and CPU seconds of the
    graph's processes (the launcher's children: its own CPU, reading the recording for the
    summary, is not the graph's), polled every ``POLL_S`` until each ends."""
    command = [sys.executable, "-m", "nanopos_bringup.cli", "launch", str(scenario),
               "--duration", str(duration_s), "--record", str(run_dir),
               "--domain-id", str(domain_id)] + (["--processes"] if processes else [])
    start = time.perf_counter()
    launcher = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                                text=True)
    cpu_by_pid: dict[int, float] = {}
    parent = psutil.Process(launcher.pid)
    while launcher.poll() is None:
        try:
            children = parent.children(recursive=True)
        except psutil.NoSuchProcess:
            break
        for child in children:
            try:
                times = child.cpu_times()
                cpu_by_pid[child.pid] = times.user + times.system
            except psutil.NoSuchProcess:
                pass
        time.sleep(POLL_S)
    out = launcher.communicate()[0]
    wall_s = time.perf_counter() - start
    if launcher.returncode != 0:
        raise SystemExit(f"launch failed ({launcher.returncode}):\n{out[-2000:]}")
    return wall_s, sum(cpu_by_pid.values())


def traffic(run_dir: pathlib.Path) -> dict:
    """Messages per block of each topic in a recording (from its metadata.yaml)."""
    info = yaml.safe_load((run_dir / "bag" / "metadata.yaml").read_text())
    counts = {t["topic_metadata"]["name"]: t["message_count"]
              for t in info["rosbag2_bagfile_information"]["topics_with_message_count"]}
    blocks = counts["/x/sensor"]
    return {topic: count / blocks for topic, count in counts.items()} | {"blocks": blocks}


def rclpy_floor(n_blocks: int, per_block: dict, block_size: int, supervisor: bool,
                as_bytes: bool) -> float:
    """CPU seconds per block of bare rclpy nodes moving one block's messages in lockstep;
    ``as_bytes``: the per-block messages as the graph moves them, published as CDR bytes and
    taken raw (``nanopos_common.cdr``), else as typed messages."""
    import numpy as np
    import rclpy
    from rclpy.node import Node
    from rclpy.serialization import deserialize_message
    from rclpy.task import Future
    from rosgraph_msgs.msg import Clock

    from nanopos_common import cdr
    from nanopos_common.entry import make_executor
    from nanopos_common.qos import BLOCKS, EVENTS, LATCHED
    from nanopos_common.stamps import stamp
    from nanopos_interfaces.msg import (
        BlockScalars,
        ControllerTuning,
        ParameterEstimate,
        SensorBlock,
        SupervisorMode,
    )

    rclpy.init(args=["floor"])
    executor = make_executor()
    nodes = {name: Node(name, namespace="/x")
             for name in ("rig", "estimator", "controller", "supervisor")}
    nodes["recorder"] = Node("recorder")
    for node in nodes.values():
        executor.add_node(node)
    rig, estimator, controller = nodes["rig"], nodes["estimator"], nodes["controller"]
    recorder, supervisor_node = nodes["recorder"], nodes["supervisor"]
    sensor_pub = rig.create_publisher(SensorBlock, "sensor", BLOCKS)
    scalars_pub = rig.create_publisher(BlockScalars, "scalars", BLOCKS)
    clock_pub = rig.create_publisher(Clock, "/clock", BLOCKS)
    estimate_pub = estimator.create_publisher(ParameterEstimate, "estimate", EVENTS)
    tuning_pub = controller.create_publisher(ControllerTuning, "tuning", LATCHED)
    mode_pub = supervisor_node.create_publisher(SupervisorMode, "mode", LATCHED)
    tuning_every = 1.0 / per_block["/x/tuning"] if per_block.get("/x/tuning") else 0.0
    state = {"future": None, "waiting": set(), "tunings": 0.0}

    def answered(who):
        state["waiting"].discard(who)
        if not state["waiting"] and not state["future"].done():
            state["future"].set_result(True)

    answer = ParameterEstimate(method="algebraic", converged=False)
    mode = SupervisorMode()

    if as_bytes:
        def on_sensor(data):
            block = cdr.read_sensor_block(data)
            estimate_pub.publish(cdr.write_estimate(
                "/x", block.block * 1e-3, block.block, 0, "algebraic", False, 0.0, 0.0, 0.0,
                0.0, 0.0, 0, 1.0, ""))

        def on_supervisor_block(data):
            block = cdr.read_sensor_block(data)
            mode_pub.publish(cdr.write_mode("/x", block.stamp_sec, block.stamp_nanosec,
                                            block.block, 0, 0.0, 0.0, 0.0, ""))
    else:
        def on_sensor(msg):
            answer.block = msg.block
            answer.header.stamp = msg.header.stamp
            estimate_pub.publish(answer)

        def on_supervisor_block(msg):
            mode.block = msg.block
            mode_pub.publish(mode)

    def on_estimate(msg):
        state["tunings"] += 1.0
        if tuning_every and state["tunings"] >= tuning_every:
            state["tunings"] -= tuning_every
            estimate = deserialize_message(msg, ParameterEstimate) if as_bytes else msg
            tuning = ControllerTuning(block=estimate.block, scheme="irc", accepted=True,
                                      names=["k_d", "k_i"], values=[1.0, 2.0], estimate=estimate)
            tuning.header.stamp = estimate.header.stamp
            state["waiting"].add("controller")
            tuning_pub.publish(tuning)

    def ignore(_msg):
        pass

    estimator.create_subscription(SensorBlock, "sensor", on_sensor, BLOCKS, raw=as_bytes)
    controller.create_subscription(ParameterEstimate, "estimate", on_estimate, EVENTS,
                                   raw=as_bytes)
    rig.create_subscription(ParameterEstimate, "estimate", lambda m: answered("estimator"),
                            EVENTS, raw=as_bytes)
    rig.create_subscription(ControllerTuning, "tuning", lambda m: answered("controller"),
                            LATCHED)
    if supervisor:
        supervisor_node.create_subscription(SensorBlock, "sensor", on_supervisor_block, BLOCKS,
                                            raw=as_bytes)
        supervisor_node.create_subscription(ParameterEstimate, "estimate", ignore, EVENTS,
                                            raw=as_bytes)
        rig.create_subscription(SupervisorMode, "mode", lambda m: answered("supervisor"),
                                LATCHED, raw=as_bytes)
    for topic, kind in (("/x/sensor", SensorBlock), ("/x/scalars", BlockScalars),
                        ("/clock", Clock), ("/x/estimate", ParameterEstimate),
                        ("/x/tuning", ControllerTuning), ("/x/mode", SupervisorMode)):
        qos = {"/x/estimate": EVENTS, "/x/tuning": LATCHED, "/x/mode": LATCHED}.get(topic, BLOCKS)
        recorder.create_subscription(kind, topic, ignore, qos, raw=True)
    samples = np.zeros(block_size)
    block = SensorBlock(sample_time_s=1 / 30000, scheme="irc",
                        reference=array.array("d", samples.tobytes()),
                        actuator_v=array.array("d", samples.tobytes()),
                        sensor_v=array.array("d", samples.tobytes()))
    clock_every = 1.0 / per_block.get("/clock", 1.0)
    scalars_every = 1.0 / per_block.get("/x/scalars", 1.0)
    time.sleep(0.5)
    for _ in range(50):
        executor.spin_once(timeout_sec=0.01)
    start_cpu = time.process_time()
    for k in range(n_blocks):
        state["future"] = Future()
        state["waiting"] = {"estimator"} | ({"supervisor"} if supervisor else set())
        if as_bytes:
            sensor_pub.publish(cdr.write_sensor_block("", k * 1e-3, k, k * block_size,
                                                      1 / 30000, 0, "irc", samples, samples,
                                                      samples))
        else:
            block.block, block.first_sample = k, k * block_size
            sensor_pub.publish(block)
        if (k + 1) % max(1, round(clock_every)) == 0:
            clock_pub.publish(Clock(clock=stamp(k * 1e-3)))
        if (k + 1) % max(1, round(scalars_every)) == 0:
            scalars_pub.publish(BlockScalars(block=k))
        executor.spin_until_future_complete(state["future"], timeout_sec=5.0)
    cpu_s = time.process_time() - start_cpu
    for node in nodes.values():
        node.destroy_node()
    rclpy.shutdown()
    return cpu_s / n_blocks


# What ``pipeline_work_us`` times by wrapping, as (part, module, attributes). The decisions and
# the estimator's answers are the work's two largest parts; "compiled" is the code that is numba
# already (the sample loop's segment, the algebraic estimator's block, the stability check's
# grid, return difference and search, POEDM's block observations) and "linear algebra" the
# LAPACK calls the decisions make through numpy and scipy. Those two are within the first two
# (and the sample loop): what would remain of the work if every line of Python around them
# were gone.
WORK_PARTS = (
    ("decisions", "nanopos_controller.retune", ("decide",)),
    ("estimator", "nanopos_estimator.block_answers", ("BlockEstimator.answer",)),
    ("compiled", "nanopos_rig.sample_loop", ("_run_segment",)),
    ("compiled", "nanopos_estimator.algebraic", ("_estimate_block",)),
    ("compiled", "nanopos_controller.stability",
     ("_grid_around", "_modal_return_difference", "_golden_minimum")),
    ("compiled", "nanopos_controller.poedm", ("block_observations",)),
    ("linear algebra", "numpy.linalg", ("eig", "eigvals", "svd", "solve")),
    ("linear algebra", "scipy.linalg", ("expm",)),
)


def pipeline_work_us(scenario: pathlib.Path, long_s: float,
                     short_s: float) -> dict[str, float]:
    """CPU per block of the run's own work with no ROS at all: the same scenario through
    ``nanopos_bringup.pipeline`` (the sample loop, the estimator, the controller's decisions,
    the supervisor; no messages, no recording), long minus short over the extra blocks.
    ``total`` is timed as the nodes run it; the parts of ``WORK_PARTS`` in two more runs with
    those functions wrapped (the wrappers' own cost stays out of ``total``)."""
    import functools
    import importlib

    from nanopos_bringup.pipeline import run_pipeline
    from nanopos_bringup.scenario import load_scenario
    loaded = load_scenario(scenario)
    spent = dict.fromkeys((part for part, _, _ in WORK_PARTS), 0.0)

    def timed(part, function):
        def call(*args, **kwargs):
            start = time.process_time()
            try:
                return function(*args, **kwargs)
            finally:
                spent[part] += time.process_time() - start
        return call

    def run(duration_s):
        spent.update(dict.fromkeys(spent, 0.0))
        start = time.process_time()
        blocks = len(run_pipeline(loaded.with_duration(duration_s)).answers)
        return time.process_time() - start, blocks, dict(spent)

    run(short_s)    # loads the compiled code
    (long_cpu, long_blocks, _), (short_cpu, short_blocks, _) = run(long_s), run(short_s)
    extra = long_blocks - short_blocks
    out = {"total": 1e6 * (long_cpu - short_cpu) / extra}
    wrapped = []
    for part, module_name, attributes in WORK_PARTS:
        module = importlib.import_module(module_name)
        for attribute in attributes:
            *path, name = attribute.split(".")
            owner = functools.reduce(getattr, path, module)
            wrapped.append((owner, name, getattr(owner, name)))
            setattr(owner, name, timed(part, wrapped[-1][2]))
    try:
        (_, _, long_parts), (_, _, short_parts) = run(long_s), run(short_s)
    finally:
        for owner, name, function in reversed(wrapped):
            setattr(owner, name, function)
    for part in spent:
        out[part] = 1e6 * (long_parts[part] - short_parts[part]) / extra
    return out


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--repeats", type=int, default=3, help="pairs of launches")
    parser.add_argument("--long", type=float, default=10.0, help="simulated s of the long run")
    parser.add_argument("--short", type=float, default=1.0, help="simulated s of the short run")
    parser.add_argument("--supervisor", action="store_true", help="add a POEDM supervisor")
    parser.add_argument("--processes", action="store_true", help="a process per node")
    parser.add_argument("--floor-blocks", type=int, default=3000)
    parser.add_argument("--domain-id", type=int, default=171)
    args = parser.parse_args()
    print(f"machine: {machine()}; {load()}")
    rtfs, cpus = [], []
    floors = {"bytes": [], "typed": []}
    ratios = {"bytes": [], "typed": []}
    work_ratios, kernel_ratios = [], []
    with tempfile.TemporaryDirectory(prefix="nanopos-bench-") as tmp:
        folder = pathlib.Path(tmp)
        scenario = scenario_file(folder, args.supervisor)
        per_block = None
        for i in range(args.repeats):
            long_wall, long_cpu = timed_launch(scenario, args.long, folder / f"long{i}",
                                               args.processes, args.domain_id)
            per_block = traffic(folder / f"long{i}")
            # the floors between the pair's two launches: the machine's speed drifts between
            # pairs (2x here), so each pair has its own, the least of FLOOR_RUNS (a floor)
            floor_us = {kind: 1e6 * min(rclpy_floor(args.floor_blocks, per_block, 30,
                                                    args.supervisor, kind == "bytes")
                                        for _ in range(FLOOR_RUNS))
                        for kind in ("bytes", "typed")}
            short_wall, short_cpu = timed_launch(scenario, args.short, folder / f"short{i}",
                                                 args.processes, args.domain_id)
            blocks = per_block["blocks"] - traffic(folder / f"short{i}")["blocks"]
            rtf = (args.long - args.short) / (long_wall - short_wall)
            cpu_us = 1e6 * (long_cpu - short_cpu) / blocks
            work = pipeline_work_us(scenario, args.long, args.short)
            work_us = work["total"]
            rtfs.append(rtf)
            cpus.append(cpu_us)
            for kind, us in floor_us.items():
                floors[kind].append(us)
                ratios[kind].append(cpu_us / us)
            work_ratios.append(work_us / floor_us["bytes"])
            kernel_ratios.append((work["compiled"] + work["linear algebra"])
                                 / floor_us["bytes"])
            print(f"  pair {i + 1}: {args.long:g} s in {long_wall:.2f} s wall, {args.short:g} s "
                  f"in {short_wall:.2f} s: RTF {rtf:.2f}, {cpu_us:.0f} us CPU a block; floor "
                  f"{floor_us['bytes']:.0f} us as bytes (ratio {cpu_us / floor_us['bytes']:.2f}),"
                  f" {floor_us['typed']:.0f} us typed ({cpu_us / floor_us['typed']:.2f}); the "
                  f"work alone, no ROS, {work_us:.0f} us ({work_us / floor_us['bytes']:.2f} x "
                  f"the bytes floor: decisions {work['decisions']:.0f}, estimator "
                  f"{work['estimator']:.0f}, the rest "
                  f"{work_us - work['decisions'] - work['estimator']:.0f}; within it, "
                  f"compiled code {work['compiled']:.0f} and linear algebra "
                  f"{work['linear algebra']:.0f})")
    graph = "processes" if args.processes else "composed"
    target = TARGET_RTF_SUPERVISOR if args.supervisor else TARGET_RTF
    rtf = statistics.median(rtfs)
    print("traffic per block: " + ", ".join(f"{t} {n:.3f}" for t, n in per_block.items()
                                              if t != "blocks"))
    print(f"default{' + supervisor' if args.supervisor else ''}, {graph}, recorded, 1 ms blocks:")
    print(f"  real-time factor from outside: median {rtf:.2f} (min {min(rtfs):.2f}, max "
          f"{max(rtfs):.2f}); target >= {target:g}: {'met' if rtf >= target else 'NOT met'}")
    print(f"  CPU a block: graph {statistics.median(cpus):.0f} us (median)")
    for kind, how in (("bytes", "the per-block messages as the graph moves them (CDR bytes, "
                                "taken raw): the target's floor"),
                      ("typed", "the same as typed messages (how the graph moved them before)")):
        ratio = statistics.median(ratios[kind])
        print(f"  rclpy floor, {how}: {statistics.median(floors[kind]):.0f} us; ratio pair by "
              f"pair, median {ratio:.2f} (min {min(ratios[kind]):.2f}, max "
              f"{max(ratios[kind]):.2f})"
              + (f"; target <= {TARGET_FLOOR_RATIO:g}: "
                 f"{'met' if ratio <= TARGET_FLOOR_RATIO else 'NOT met'}" if kind == "bytes"
                 else ""))
    work = statistics.median(work_ratios)
    print(f"  the run's own work with no ROS (nanopos_bringup.pipeline: sample loop, estimator, "
          f"decisions{', supervisor' if args.supervisor else ''}): median {work:.2f} x the bytes "
          f"floor (min {min(work_ratios):.2f}, max {max(work_ratios):.2f}), where the ratio "
          f"target leaves {TARGET_FLOOR_RATIO - 1:.2f} x it for all of the nanopos code")
    kernels = statistics.median(kernel_ratios)
    print(f"  of that work, the compiled code and the decisions' linear algebra alone (no line of "
          f"Python around them): median {kernels:.2f} x the bytes floor (min "
          f"{min(kernel_ratios):.2f}, max {max(kernel_ratios):.2f})")
    print(f"  {load()}")
    return 0


if __name__ == "__main__":
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    raise SystemExit(main())
