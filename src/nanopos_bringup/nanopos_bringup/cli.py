"""The ``nanopos`` command: run, launch, record and inspect the graph without ros2cli.

    nanopos run PACKAGE EXECUTABLE [--ros-args ...]   as ``ros2 run``
    nanopos launch SCENARIO [--duration S] [--record DIR | --no-record] [--domain-id N]
                   [--processes] [--wait-for /NODE ...] [--bridge [--bridge-port P]]
    nanopos record [-o DIR] [--name NAME] [--all | TOPIC ...]
    nanopos replay RUN [--rate R] [--clock] [--loop] [--topics T ...] [--remap a:=b]
                       [--start-offset S] [--lockstep PEER] [--bridge [--bridge-port P]]
    nanopos bridge [--port P] [--topics T ...]
    nanopos identify RUN [--axis A] [--modes N] [--band LO HI] [--segment S]
    nanopos topic list [-t] | info TOPIC [-v] | echo TOPIC [...] | hz TOPIC [...]
    nanopos report RUN [--out DIR]
    nanopos node list
    nanopos param get NODE NAME | set NODE NAME VALUE

RUN, for replay, report and identify, is a run folder (``launch --record DIR``), a recording folder
(``record -o DIR``) or a ``.mcap`` file. This module imports nothing beyond the standard
library: each command imports what it needs when it runs (rclpy, the launcher, the report's
numpy, scipy and matplotlib), so that ``--help`` answers at once.
"""
from __future__ import annotations

import argparse
import os
import re
import signal
import sys

__all__ = ["main", "build_parser", "RECORDER_NAME"]

RECORDER_NAME = "nanopos_record"
_NODE_NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")


def _interrupt(signum, frame):
    raise KeyboardInterrupt


def _graph_defaults() -> None:
    """This process's own node joins the graph as the nodes do (``node_environment``:
    discovery on this machine, Fast DDS and its profile) unless the environment says
    otherwise."""
    from .environment import node_environment

    os.environ.update({k: v for k, v in node_environment().items()
                       if k.startswith(("ROS_", "RMW_", "FASTRTPS_"))})


def _cmd_run(args) -> int:
    from .environment import executable_path, node_environment

    path = executable_path(args.package, args.executable)
    os.execve(str(path), [str(path), *args.rest], node_environment())
    return 0  # not reached


def _cmd_launch(args) -> int:
    from nanopos_common.entry import skip_final_collection

    from .launch import launch
    from .scenario import load_scenario

    signal.signal(signal.SIGTERM, _interrupt)   # stop cleanly, as on Ctrl-C
    readers = [_node_fqn(name, "--wait-for") for name in args.wait_for or ()]
    scenario = load_scenario(args.scenario)
    if args.no_record:
        scenario = scenario.without_recording()
    summary = launch(scenario, duration_s=args.duration, run_dir=args.record,
                     domain_id=args.domain_id, compose=False if args.processes else None,
                     wait_for=readers, bridge_port=args.bridge_port if args.bridge else None)
    print(summary.format(), flush=True)
    skip_final_collection()
    return 0 if summary.ok or summary.interrupted else 1


def _node_fqn(text: str, option: str) -> str:
    """A fully qualified node name given to ``option`` (``/NAME`` or ``/ns/NAME``)."""
    parts = text.split("/")
    if not text.startswith("/") or not all(_NODE_NAME.fullmatch(p) for p in parts[1:]):
        raise ValueError(f"{option} takes a fully qualified node name such as "
                         f"/{RECORDER_NAME}, got {text!r}")
    return text


def _recorder_node_name(text: str) -> str:
    """The recorder's node name from ``--name`` (``NAME`` or ``/NAME``)."""
    name = text[1:] if text.startswith("/") else text
    if not _NODE_NAME.fullmatch(name):
        raise ValueError(f"--name takes a node name (letters, digits and _, not starting with "
                         f"a digit), got {text!r}")
    return name


def _recorded_topic_types(topics) -> dict[str, str]:
    """The type of each topic to record, looked up on the live graph."""
    import rclpy

    from .graph import tool_node
    from .topic import topic_types

    _graph_defaults()
    rclpy.init()
    node = tool_node("nanopos_record_lookup")
    try:
        return topic_types(node, topics)
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


def _cmd_record(args) -> int:
    import datetime

    name = _recorder_node_name(args.name)   # refused before the launcher's imports
    from nanopos_common.paths import config_dir

    from .environment import executable_path, node_environment

    folder = args.output or str(config_dir().parent / "runs" / (
        "record-" + datetime.datetime.now().strftime("%Y%m%d-%H%M%S")))
    path = executable_path("nanopos_bringup", "recorder")
    command = [str(path), "--ros-args", "-r", f"__node:={name}", "-p", f"output_dir:={folder}"]
    if args.all or not args.topics:
        command += ["-p", "discover:=true"]
    else:
        try:
            types = _recorded_topic_types(args.topics)
        except ValueError as err:
            print(f"error: {err}", file=sys.stderr)
            return 1
        command += ["-p", f"topics:={list(types)}", "-p", f"types:={list(types.values())}"]
    print(f"recording to {folder} as node /{name} (Ctrl-C to stop)", flush=True)
    os.execve(str(path), command, node_environment())
    return 0  # not reached


def _bridge_command(port: int, topics=()) -> list[str]:
    from .environment import executable_path

    command = [str(executable_path("nanopos_bringup", "bridge")), "--ros-args",
               "-p", f"port:={int(port)}"]
    return command + (["-p", f"topics:={list(topics)}"] if topics else [])


def _cmd_replay(args) -> int:
    import subprocess

    import rclpy

    from .bag import resolve_recording
    from .environment import node_environment
    from .replay import ReplayOptions, parse_remap, replay

    options = ReplayOptions(rate=args.rate, clock=args.clock, loop=args.loop,
                            topics=tuple(args.topics or ()),
                            remap=tuple(parse_remap(r) for r in args.remap or ()),
                            start_offset_s=args.start_offset,
                            lockstep=tuple(args.lockstep or ()))
    resolve_recording(args.recording)     # a bad path is refused before the bridge starts
    _graph_defaults()
    bridge = None
    if args.bridge:    # its own process, started first, so that it sees the whole replay
        bridge = subprocess.Popen(_bridge_command(args.bridge_port), env=node_environment(),
                                  stdin=subprocess.DEVNULL)
    rclpy.init()
    try:
        replay(args.recording, options)
        return 0
    except KeyboardInterrupt:
        return 0
    finally:
        rclpy.try_shutdown()
        if bridge is not None:
            bridge.send_signal(signal.SIGINT)
            bridge.wait()


def _cmd_bridge(args) -> int:
    from .environment import node_environment

    command = _bridge_command(args.port, args.topics or ())
    os.execve(command[0], command, node_environment())
    return 0  # not reached


def _cmd_identify(args) -> int:
    from .stage_identification import identify_recording

    return identify_recording(args.run, namespace=f"/{args.axis}", n_modes=args.modes,
                              band_hz=tuple(args.band), segment_s=args.segment)


def _cmd_report(args) -> int:
    from .report import run_report

    return run_report(args.run, args.out)


def _cmd_node(args) -> int:
    import rclpy

    from . import graph

    _graph_defaults()
    rclpy.init()
    try:
        return graph.list_nodes()
    finally:
        rclpy.try_shutdown()


def _cmd_param(args) -> int:
    import rclpy

    from . import graph

    _graph_defaults()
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

    _graph_defaults()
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
    lau.add_argument("--processes", action="store_true",
                     help="one process per node, for isolation (default: each axis's nodes "
                          "composed in one process, unless the scenario says compose: false)")
    lau.add_argument("--wait-for", action="append", metavar="/NODE",
                     help="an outside reader (e.g. a live nanopos record --name NODE, a bridge) "
                          "that must have matched the run before block 0; repeatable")
    lau.add_argument("--bridge", action="store_true",
                     help="serve the run to Foxglove (WebSocket on 127.0.0.1); the rigs wait "
                          "for /bridge before block 0")
    lau.add_argument("--bridge-port", type=int, default=8765, metavar="P",
                     help="the bridge's TCP port (default 8765)")
    lau.set_defaults(func=_cmd_launch)

    rec = commands.add_parser("record", help="record live topics to a rosbag2-style MCAP folder")
    rec.add_argument("-o", "--output", help="recording folder to create")
    rec.add_argument("--name", default=RECORDER_NAME,
                     help=f"the recorder's node name (default {RECORDER_NAME}), e.g. for "
                          "launch --wait-for /NAME")
    rec.add_argument("--all", action="store_true", help="every topic, also those that appear later")
    rec.add_argument("topics", nargs="*")
    rec.set_defaults(func=_cmd_record)

    rep = commands.add_parser("replay", help="re-publish a recording with its timing")
    rep.add_argument("recording", help="run folder (with bag/), recording folder or .mcap file")
    rep.add_argument("--rate", type=float, default=1.0, help="speed factor on recorded time")
    rep.add_argument("--clock", action="store_true", help="publish /clock from the recording")
    rep.add_argument("--loop", action="store_true", help="start over at the end")
    rep.add_argument("--topics", nargs="+", help="replay only these topics")
    rep.add_argument("--remap", action="append", metavar="OLD:=NEW", help="publish OLD as NEW")
    rep.add_argument("--start-offset", type=float, default=0.0, metavar="S",
                     help="skip the first S seconds")
    rep.add_argument("--lockstep", action="append", metavar="PEER",
                     help="after each sensor block wait for PEER's answer (estimator, supervisor)")
    rep.add_argument("--bridge", action="store_true",
                     help="also serve the replay to Foxglove (WebSocket on 127.0.0.1)")
    rep.add_argument("--bridge-port", type=int, default=8765, metavar="P",
                     help="the bridge's TCP port (default 8765)")
    rep.set_defaults(func=_cmd_replay)

    bri = commands.add_parser("bridge", help="serve the live graph to Foxglove (WebSocket on "
                                             "127.0.0.1)")
    bri.add_argument("--port", type=int, default=8765, help="TCP port on 127.0.0.1 (0: any free)")
    bri.add_argument("--topics", nargs="+", metavar="TOPIC",
                     help="serve only these (default: every topic)")
    bri.set_defaults(func=_cmd_bridge)

    ide = commands.add_parser("identify", help="fit the modal stage to a recording with a chirp",
                              description="Fit the stage's modes to one axis of a recording "
                                          "(H1 with coherence, then least squares; seed 000 "
                                          "Sec. III), printed beside the recorded truth.")
    ide.add_argument("run", help="run folder (with bag/), recording folder or .mcap file")
    ide.add_argument("--axis", default="x", help="the axis (namespace without /), default x")
    ide.add_argument("--modes", type=int, default=4, help="modes to fit (default 4)")
    ide.add_argument("--band", type=float, nargs=2, default=[10.0, 1800.0],
                     metavar=("LO_HZ", "HI_HZ"), help="fitted band (default 10 1800)")
    ide.add_argument("--segment", type=float, default=0.5, metavar="S",
                     help="Hann segment length of the H1 estimate, s (default 0.5)")
    ide.set_defaults(func=_cmd_identify)

    rpt = commands.add_parser("report", help="markdown summary and PNG plots of a recording",
                              description="Metrics and plots of a recording, from the "
                                          "recording alone.")
    rpt.add_argument("run", help="run folder (with bag/), recording folder or .mcap file")
    rpt.add_argument("--out", metavar="DIR", help="output folder (default RUN/report)")
    rpt.set_defaults(func=_cmd_report)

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


def _without_message_generator() -> None:
    """Keep rosidl's message generator out of this process. rclpy loads type support through
    ``rosidl_generator_py``, whose package also imports the generator (it compiles a lark
    grammar at import: ~0.15 s, more on a loaded machine) and does without it when that
    import fails; no command generates messages."""
    sys.modules.setdefault("rosidl_generator_py.generate_py_impl", None)


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    _without_message_generator()
    try:
        return args.func(args)
    except ValueError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    raise SystemExit(main())
