"""The ``nanopos`` command: run, launch, record and inspect the graph without ros2cli.

    nanopos run PACKAGE EXECUTABLE [--ros-args ...]   as ``ros2 run``
    nanopos launch SCENARIO [--duration S] [--record DIR | --no-record] [--domain-id N]
                   [--compose]
    nanopos record [-o DIR] [--all | TOPIC ...]
    nanopos replay RUN [--rate R] [--clock] [--loop] [--topics T ...] [--remap a:=b]
                       [--start-offset S] [--lockstep PEER]
    nanopos topic list [-t] | info TOPIC [-v] | echo TOPIC [...] | hz TOPIC [...]
    nanopos report RUN [--out DIR]
    nanopos node list
    nanopos param get NODE NAME | set NODE NAME VALUE
"""
from __future__ import annotations

import argparse
import os
import signal
import sys

from .report import add_report_command

__all__ = ["main", "build_parser"]


def _interrupt(signum, frame):
    raise KeyboardInterrupt


def _cmd_run(args) -> int:
    from .launch import executable_path, node_environment

    path = executable_path(args.package, args.executable)
    os.execve(str(path), [str(path), *args.rest], node_environment())
    return 0  # not reached


def _cmd_launch(args) -> int:
    from .launch import launch
    from .scenario import load_scenario

    signal.signal(signal.SIGTERM, _interrupt)   # stop cleanly, as on Ctrl-C
    scenario = load_scenario(args.scenario)
    if args.no_record:
        scenario = scenario.without_recording()
    summary = launch(scenario, duration_s=args.duration, run_dir=args.record,
                     domain_id=args.domain_id, compose=args.compose or None)
    print(summary.format())
    return 0 if summary.ok or summary.interrupted else 1


def _cmd_record(args) -> int:
    import datetime

    from nanopos_plant.presets import config_dir

    from .launch import executable_path, node_environment

    folder = args.output or str(config_dir().parent / "runs" / (
        "record-" + datetime.datetime.now().strftime("%Y%m%d-%H%M%S")))
    path = executable_path("nanopos_bringup", "recorder")
    command = [str(path), "--ros-args", "-p", f"output_dir:={folder}"]
    if args.all or not args.topics:
        command += ["-p", "discover:=true"]
    else:
        import rclpy

        from .topic import _discover

        rclpy.init()
        node = rclpy.create_node("nanopos_record_lookup")
        found = _discover(node)
        node.destroy_node()
        rclpy.try_shutdown()
        missing = [t for t in args.topics if t not in found]
        if missing:
            print(f"error: topic {missing[0]} is not published (yet)", file=sys.stderr)
            return 1
        command += ["-p", f"topics:={list(args.topics)}",
                    "-p", f"types:={[found[t][0] for t in args.topics]}"]
    print(f"recording to {folder} (Ctrl-C to stop)")
    os.execve(str(path), command, node_environment())
    return 0  # not reached


def _cmd_replay(args) -> int:
    import rclpy

    from .replay import ReplayOptions, parse_remap, replay

    options = ReplayOptions(rate=args.rate, clock=args.clock, loop=args.loop,
                            topics=tuple(args.topics or ()),
                            remap=tuple(parse_remap(r) for r in args.remap or ()),
                            start_offset_s=args.start_offset,
                            lockstep=tuple(args.lockstep or ()))
    from .launch import node_environment

    os.environ.update({k: v for k, v in node_environment().items()
                       if k.startswith("ROS_") or k == "RMW_IMPLEMENTATION"})
    rclpy.init()
    try:
        replay(args.recording, options)
        return 0
    except KeyboardInterrupt:
        return 0
    finally:
        rclpy.try_shutdown()


def _cmd_node(args) -> int:
    import rclpy

    from . import graph

    rclpy.init()
    try:
        return graph.list_nodes()
    finally:
        rclpy.try_shutdown()


def _cmd_param(args) -> int:
    import rclpy

    from . import graph

    rclpy.init()
    try:
        if args.param_command == "get":
            return graph.get_parameter(args.node, args.name)
        return graph.set_parameter(args.node, args.name, args.value)
    finally:
        rclpy.try_shutdown()


def _cmd_topic(args) -> int:
    import rclpy

    from . import topic

    rclpy.init()
    try:
        if args.topic_command == "list":
            return topic.list_topics(args.show_types)
        if args.topic_command == "info":
            return topic.topic_info(args.topic, args.verbose)
        if args.topic_command == "echo":
            return topic.echo(args.topic, once=args.once, field=args.field, no_arr=args.no_arr,
                              as_csv=args.csv, count=args.count)
        return topic.hz(args.topic, window=args.window, duration_s=args.duration)
    except KeyboardInterrupt:
        return 0
    finally:
        rclpy.try_shutdown()


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="nanopos", description=__doc__.split("\n")[0])
    commands = parser.add_subparsers(dest="command", required=True)

    run = commands.add_parser("run", help="run an installed node, as ros2 run")
    run.add_argument("package")
    run.add_argument("executable")
    run.add_argument("rest", nargs=argparse.REMAINDER, help="arguments, e.g. --ros-args -p k:=v")
    run.set_defaults(func=_cmd_run)

    lau = commands.add_parser("launch", help="run a scenario end to end")
    lau.add_argument("scenario", help="a file, or a name in config/scenarios")
    lau.add_argument("--duration", type=float, help="simulated seconds (default: the scenario's)")
    lau.add_argument("--record", metavar="DIR", help="run folder (default runs/<scenario>-<time>)")
    lau.add_argument("--no-record", action="store_true", help="do not record")
    lau.add_argument("--domain-id", type=int, help="ROS_DOMAIN_ID for the run's nodes")
    lau.add_argument("--compose", action="store_true",
                     help="each axis's nodes in one process (a container): no inter-process hops "
                          "in the lockstep round trip (default: the scenario's compose key)")
    lau.set_defaults(func=_cmd_launch)

    rec = commands.add_parser("record", help="record live topics to a rosbag2-style MCAP folder")
    rec.add_argument("-o", "--output", help="recording folder to create")
    rec.add_argument("--all", action="store_true", help="every topic, also those that appear later")
    rec.add_argument("topics", nargs="*")
    rec.set_defaults(func=_cmd_record)

    rep = commands.add_parser("replay", help="re-publish a recording with its timing")
    rep.add_argument("recording", help="a recording folder or its .mcap file")
    rep.add_argument("--rate", type=float, default=1.0, help="speed factor on recorded time")
    rep.add_argument("--clock", action="store_true", help="publish /clock from the recording")
    rep.add_argument("--loop", action="store_true", help="start over at the end")
    rep.add_argument("--topics", nargs="+", help="replay only these topics")
    rep.add_argument("--remap", action="append", metavar="OLD:=NEW", help="publish OLD as NEW")
    rep.add_argument("--start-offset", type=float, default=0.0, metavar="S",
                     help="skip the first S seconds")
    rep.add_argument("--lockstep", action="append", metavar="PEER",
                     help="after each sensor block wait for PEER's answer (estimator, supervisor)")
    rep.set_defaults(func=_cmd_replay)

    add_report_command(commands)

    nod = commands.add_parser("node", help="inspect live nodes")
    nod_sub = nod.add_subparsers(dest="node_command", required=True)
    nod_sub.add_parser("list")
    nod.set_defaults(func=_cmd_node)

    par = commands.add_parser("param", help="get or set a live node's parameter")
    par_sub = par.add_subparsers(dest="param_command", required=True)
    get = par_sub.add_parser("get")
    get.add_argument("node")
    get.add_argument("name")
    put = par_sub.add_parser("set")
    put.add_argument("node")
    put.add_argument("name")
    put.add_argument("value", help="YAML value, as ros2 param set takes it")
    par.set_defaults(func=_cmd_param)

    top = commands.add_parser("topic", help="inspect live topics")
    sub = top.add_subparsers(dest="topic_command", required=True)
    lst = sub.add_parser("list")
    lst.add_argument("-t", "--show-types", action="store_true")
    inf = sub.add_parser("info")
    inf.add_argument("topic")
    inf.add_argument("-v", "--verbose", action="store_true")
    ech = sub.add_parser("echo")
    ech.add_argument("topic")
    ech.add_argument("--once", action="store_true", help="print one message and exit")
    ech.add_argument("--field", help="print only this field (a.b.c)")
    ech.add_argument("--no-arr", action="store_true", help="summarise numeric arrays")
    ech.add_argument("--csv", action="store_true", help="print CSV rows")
    ech.add_argument("--count", type=int, default=0, help="exit after N messages")
    hzp = sub.add_parser("hz")
    hzp.add_argument("topic")
    hzp.add_argument("--window", type=int, default=1000)
    hzp.add_argument("--duration", type=float, default=0.0, help="exit after S wall seconds")
    top.set_defaults(func=_cmd_topic)
    return parser


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return args.func(args)
    except ValueError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    raise SystemExit(main())
