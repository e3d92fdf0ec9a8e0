"""Scripted launch of a scenario from the installed executables.

By default (the scenario's ``compose`` key: true, but false in realtime pacing) each rig's
nodes (the rig and the peers of the axes it carries) run in one process, a ``container``
(``nanopos_bringup.container``), as composable nodes in a ROS 2 component container; with one
rig the recorder joins its container, with more it stays a process of its own (it must outlive
every rig's container).
``compose=False`` (``nanopos launch --processes``) runs every node as its own process, for
isolation.

``launch(scenario)`` writes each node's parameters to a ROS parameters file, starts the
recorder and the peers, then the rigs (which wait until their peers and named readers have
matched the run), waits for the rigs to finish their duration, stops the others with SIGINT
(SIGKILL after a grace period), and returns a ``RunSummary`` read back from the recording.
Ctrl-C stops the run the same way and keeps the recording. DDS discovery stays on this machine
unless the caller's environment says otherwise (``ROS_AUTOMATIC_DISCOVERY_RANGE``).
"""
from __future__ import annotations

import ctypes
import ctypes.util
import dataclasses
import datetime
import os
import pathlib
import signal
import subprocess
import sys
import time
from typing import Mapping, Sequence, TextIO

import yaml

from nanopos_common.paths import config_dir

from .container import container_command
from .environment import executable_path, node_environment
from .scenario import NodeLaunch, Scenario, load_scenario
from .summary import RunSummary, summarize

__all__ = ["launch", "node_command", "container_commands", "recorder_is_composed", "Process",
           "RECORDER", "BRIDGE", "STOP_GRACE_S"]

STOP_GRACE_S = 10.0
RECORDER = "/recorder"    # the run's own recorder, a reader every rig waits for by name
BRIDGE = "/bridge"        # the Foxglove bridge of ``launch(..., bridge_port=...)``
_PR_SET_PDEATHSIG = 1


def _params_file(node: NodeLaunch, folder: pathlib.Path) -> pathlib.Path:
    """The node's ROS parameters file; integers given for float parameters become floats."""
    schema_types = {}
    for item in node.schema:
        default = item.default[0] if isinstance(item.default, list) else item.default
        schema_types[item.name] = type(default)
    values = {}
    for key, value in node.parameters.items():
        if (schema_types.get(key) is float and isinstance(value, int)
                and not isinstance(value, bool)):
            value = float(value)
        if isinstance(value, list) and schema_types.get(key) is float:
            value = [float(v) for v in value]
        values[key] = value
    fqn = f"{node.namespace.rstrip('/')}/{node.name}"
    path = folder / f"{fqn.strip('/').replace('/', '.')}.yaml"
    path.write_text(yaml.dump({fqn: {"ros__parameters": values}}, Dumper=_ParametersDumper,
                              sort_keys=False))
    return path


class _ParametersDumper(yaml.SafeDumper):
    """YAML for rcl's parameters-file parser, which reads ``y``, ``n``, ``on``, ``off`` (any
    case) as booleans where PyYAML writes them bare: such strings are quoted (an axis named
    ``y`` stays a string)."""


_RCL_BOOLEAN_WORDS = {"y", "n", "yes", "no", "on", "off", "true", "false"}
_ParametersDumper.add_representer(
    str, lambda dumper, text: dumper.represent_scalar(
        "tag:yaml.org,2002:str", text,
        style='"' if text.lower() in _RCL_BOOLEAN_WORDS else None))


def node_command(node: NodeLaunch, params_dir: pathlib.Path) -> list[str]:
    """The command that runs ``node`` as the launcher does: its executable, namespace, name and
    a parameters file written to ``params_dir``.

    No node is given ``use_sim_time``: the estimator, controller and supervisor stamp what they
    publish from the data they answer (sample indices, the estimate's stamp), never from their
    clock, and a node with simulation time takes every ``/clock`` message (one per block) in a
    Python callback: a fifth to a quarter of their CPU at 1 ms blocks (docs/performance.md).
    The rig still publishes ``/clock`` for recordings, replays and tools."""
    params = _params_file(node, params_dir)
    return [str(executable_path(node.package, node.executable)), "--ros-args",
            "-r", f"__ns:={node.namespace}", "-r", f"__node:={node.name}",
            "--params-file", str(params)]


def recorder_is_composed(scenario: Scenario) -> bool:
    """Whether a composed run's recorder joins the rig's container: with one rig only. A
    container ends with its rig, and with several rigs the recorder must outlive all of them
    (it would lose the other rigs' last messages), so it stays a process of its own."""
    return scenario.record and len(scenario.groups) == 1


def container_commands(scenario: Scenario, params_dir: pathlib.Path,
                       recorder_params: pathlib.Path | None = None) -> dict[str, list[str]]:
    """One ``container`` command per rig, by label ``<namespace>/container``: the rig and the
    peers of the axes it carries, each with its parameters file written to ``params_dir``; the
    recorder, when given its parameters file, joins the container (one rig only:
    ``recorder_is_composed``)."""
    by_rig: dict[str, list] = {}
    if recorder_params is not None:
        if not recorder_is_composed(scenario):
            raise ValueError("the recorder is composed only with a single rig")
        by_rig[scenario.groups[0]] = [
            ("nanopos_bringup/recorder", RECORDER, recorder_params)]
    for node in scenario.nodes:
        fqn = f"{node.namespace.rstrip('/')}/{node.name}"
        by_rig.setdefault(scenario.group_of(node.namespace), []).append(
            (f"{node.package}/{node.executable}", fqn, _params_file(node, params_dir)))
    executable = str(executable_path("nanopos_bringup", "container"))
    return {f"{namespace}/container": [executable] + container_command(nodes)
            for namespace, nodes in by_rig.items()}


def _carries_rig(label: str) -> bool:
    return label.endswith("/rig") or label.endswith("/container")


@dataclasses.dataclass
class Process:
    """A started node (or container): its command, its log file and its ``Popen``."""

    label: str
    command: list[str]
    log_path: pathlib.Path
    popen: subprocess.Popen


def _die_with_launcher() -> None:
    """In the child: receive SIGTERM when the launcher dies, however it dies (Linux
    ``PR_SET_PDEATHSIG``), so that no node outlives a killed launch."""
    libc = ctypes.CDLL(ctypes.util.find_library("c"), use_errno=True)
    libc.prctl(_PR_SET_PDEATHSIG, signal.SIGTERM)


def _start(label: str, command: list[str], logs: pathlib.Path, env) -> Process:
    log_path = logs / f"{label.strip('/').replace('/', '.')}.log"
    log = open(log_path, "w")
    # own session: a terminal's Ctrl-C reaches the launcher only, which stops the nodes in order
    popen = subprocess.Popen(command, stdout=log, stderr=subprocess.STDOUT, env=env,
                             stdin=subprocess.DEVNULL, start_new_session=True,
                             preexec_fn=_die_with_launcher)
    log.close()
    return Process(label, command, log_path, popen)


def _default_run_dir(scenario: Scenario) -> pathlib.Path:
    stamp = datetime.datetime.now().strftime("%Y%m%d-%H%M%S-%f")
    return config_dir().parent / "runs" / f"{scenario.name}-{stamp}"


def launch(scenario: Scenario | str | os.PathLike, *, duration_s: float | None = None,
           run_dir: str | os.PathLike | None = None, domain_id: int | None = None,
           out: TextIO | None = sys.stdout, env: Mapping[str, str] | None = None,
           compose: bool | None = None, wait_for: Sequence[str] = (),
           bridge_port: int | None = None) -> RunSummary:
    """Run ``scenario`` to its end (or ``duration_s`` simulated seconds); the run's summary.

    ``run_dir`` receives ``params/``, ``logs/`` and, when the scenario records, the recording
    ``bag/`` (default ``runs/<scenario>-<time>``). ``out`` gets progress lines (None: silent).
    ``compose`` overrides the scenario's ``compose`` (False: a process per node).
    ``wait_for``: fully qualified names of outside readers (a live ``nanopos record --name``,
    a bridge) that every rig waits for, as it waits for the run's own recorder, before block 0.
    ``bridge_port``: also serve the run to Foxglove on this port of 127.0.0.1 (the ``bridge``
    node, a process of its own so that its work never runs in a rig's thread); the rigs wait
    for it by name, so that it has the run from block 0.
    """
    if not isinstance(scenario, Scenario):
        scenario = load_scenario(scenario)
    if duration_s is not None:
        scenario = scenario.with_duration(duration_s)
    readers = ([RECORDER] if scenario.record else []) + list(wait_for)
    scenario = scenario.with_readers(readers + ([BRIDGE] if bridge_port is not None else []))
    folder = pathlib.Path(run_dir) if run_dir else _default_run_dir(scenario)
    bag_dir = folder / "bag"
    if scenario.record and bag_dir.is_dir() and any(bag_dir.iterdir()):
        raise ValueError(f"run folder {folder} holds a recording already ({bag_dir}): give "
                         "another folder, or remove that one")
    params_dir, logs = folder / "params", folder / "logs"
    params_dir.mkdir(parents=True, exist_ok=True)
    logs.mkdir(exist_ok=True)
    node_env = node_environment(domain_id, env)
    say = (lambda text: print(text, file=out, flush=True)) if out else (lambda text: None)
    processes: list[Process] = []
    started = time.monotonic()
    interrupted = False
    try:
        recorder_params = None
        if scenario.record:
            topics = scenario.record_topics()
            recorder_params = folder / "params" / "recorder.yaml"
            recorder_params.write_text(yaml.safe_dump({RECORDER: {"ros__parameters": {
                "output_dir": str(bag_dir), "topics": list(topics),
                "types": list(topics.values())}}}))
        composed = scenario.compose if compose is None else compose
        if bridge_port is not None:
            processes.append(_start("bridge", [
                str(executable_path("nanopos_bringup", "bridge")), "--ros-args",
                "-p", f"port:={int(bridge_port)}"], logs, node_env))
        if recorder_params is not None and not (composed and recorder_is_composed(scenario)):
            processes.append(_start("recorder", [
                str(executable_path("nanopos_bringup", "recorder")), "--ros-args",
                "--params-file", str(recorder_params)], logs, node_env))
            recorder_params = None
        if composed:
            for label, command in container_commands(scenario, params_dir,
                                                     recorder_params).items():
                processes.append(_start(label, command, logs, node_env))
        else:
            for node in scenario.nodes:
                processes.append(_start(f"{node.namespace}/{node.name}",
                                        node_command(node, params_dir), logs, node_env))
        say(f"launched {scenario.name}: {len(processes)} processes, logs in {logs}")
        rigs = [p for p in processes if _carries_rig(p.label)]
        _wait_for_rigs(rigs, processes, say)
    except KeyboardInterrupt:
        interrupted = True
        say("interrupted: stopping the run and keeping the recording")
    finally:
        exit_codes = _stop_all(processes)
    wall_s = time.monotonic() - started
    failed = {p.label: code for p, code in zip(processes, exit_codes) if code not in (0, None)}
    summary = summarize(folder, bag_dir if scenario.record else None, scenario, wall_s,
                        exit_codes=dict(zip((p.label for p in processes), exit_codes)),
                        interrupted=interrupted)
    if failed and not interrupted:
        logs_tail = "; ".join(f"{label} exited {code} (see {logs})"
                              for label, code in failed.items())
        summary = dataclasses.replace(summary, problems=summary.problems + [logs_tail])
    return summary


def _wait_for_rigs(rigs: list[Process], processes: list[Process], say) -> None:
    """Wait until every rig has exited, echoing their progress. A node that dies before the
    rigs have started (a bad parameter, say) stops the run; one that dies later is reported
    and the run goes on, as a lab rig keeps running when a host program crashes."""
    offsets = {p.label: 0 for p in rigs}
    started = False
    reported: set[str] = set()
    while any(p.popen.poll() is None for p in rigs):
        time.sleep(0.2)
        for p in rigs:
            with open(p.log_path) as log:
                log.seek(offsets[p.label])
                for line in log.read().splitlines():
                    if "progress:" in line:
                        started = True
                        say(f"  {p.label} {line.split('progress:', 1)[1].strip()}")
                offsets[p.label] = log.tell()
        for p in processes:
            if p in rigs or p.label in reported or p.popen.poll() in (None, 0):
                continue
            reported.add(p.label)
            say(f"  {p.label} exited with {p.popen.returncode}; see {p.log_path}")
            if not started:
                return


def _stop_all(processes: list[Process], grace_s: float = STOP_GRACE_S) -> list[int]:
    """Rigs (and containers) first, then the peers together, the recorder last (so that it
    records everything): SIGINT to each group at once, SIGKILL to what is left after
    ``grace_s``."""
    def group(p: Process) -> int:
        return 0 if _carries_rig(p.label) else 2 if p.label == "recorder" else 1

    for rank in (0, 1, 2):
        members = [p for p in processes if group(p) == rank and p.popen.poll() is None]
        for p in members:
            p.popen.send_signal(signal.SIGINT)
        deadline = time.monotonic() + grace_s
        for p in members:
            try:
                p.popen.wait(max(0.0, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                p.popen.kill()
                p.popen.wait()
    return [p.popen.returncode for p in processes]
