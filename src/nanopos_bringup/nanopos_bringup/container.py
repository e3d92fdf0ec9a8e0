"""``container``: several nanopos nodes in one process, as a ROS 2 component container holds
composable nodes.

    container --node nanopos_rig/rig /x/rig params/x.rig.yaml \\
              --node nanopos_estimator/estimator /x/estimator params/x.estimator.yaml ...

Each node keeps its own name, namespace, parameters file, topics, services and parameters (it
is built with node-local ROS arguments only); what changes is the transport. The nodes share
one DDS participant and one executor, so a message between two of them is handed over inside
the publish call (Fast DDS intra-process delivery) and its callback runs in the same thread,
instead of waking a DDS thread and an executor thread in another process. In lockstep that
takes the per-block round trip rig -> estimator -> rig (and -> controller -> rig) off the
process scheduler: on 2 cores it is what separates 1x from 2x real time at 1 ms blocks
(docs/performance.md). The price is isolation: one crash takes the axis down.

A container holds at most one rig: the rig's loop is the container's loop (its lockstep waits
spin the shared executor, which runs every node's callbacks), and the container ends when the
rig has run its duration, as a rig process does; without a rig it spins until Ctrl-C / SIGTERM.
A recorder composed with a rig writes in the rig's thread, between blocks.
"""
from __future__ import annotations

import argparse
import importlib
import os
import sys
import time

from rclpy._rclpy_pybind11 import RCLError

from nanopos_common.entry import SPIN_TIMEOUT_S, make_executor, run_node, stop_requested

__all__ = ["COMPOSABLE", "Composition", "NodeSpec", "container_command", "main"]

# package/executable -> module:class of the node it runs
COMPOSABLE = {
    "nanopos_rig/rig": "nanopos_rig.rig_node:Rig",
    "nanopos_estimator/estimator": "nanopos_estimator.estimator_node:Estimator",
    "nanopos_controller/controller": "nanopos_controller.controller_node:Controller",
    "nanopos_controller/supervisor": "nanopos_controller.supervisor_node:Supervisor",
    "nanopos_bringup/recorder": "nanopos_bringup.recorder_node:Recorder",
    "nanopos_bringup/bridge": "nanopos_bringup.bridge_node:Bridge",
}
_RIG = "nanopos_rig/rig"
_RECORDER = "nanopos_bringup/recorder"
_TAKE_EXECUTOR = {_RIG, _RECORDER}   # they spin the executor themselves


class NodeSpec:
    """One node to compose: ``package/executable``, its fully qualified name, its parameters."""

    def __init__(self, executable: str, fqn: str, params_file: str):
        if executable not in COMPOSABLE:
            raise ValueError(f"--node {executable!r}: not composable; one of "
                             + ", ".join(sorted(COMPOSABLE)))
        if not fqn.startswith("/") or fqn.endswith("/"):
            raise ValueError(f"--node {executable} {fqn!r}: the name must be fully qualified, "
                             "e.g. /x/rig")
        if not os.path.isfile(params_file):
            raise ValueError(f"--node {executable} {fqn}: no parameters file {params_file}")
        self.executable, self.fqn, self.params_file = executable, fqn, params_file
        self.namespace, self.name = fqn.rsplit("/", 1)
        self.namespace = self.namespace or "/"

    def node_options(self) -> dict:
        """Rclpy ``Node`` keyword arguments: node-local ROS arguments, none of the process's."""
        return {"cli_args": ["--ros-args", "-r", f"__ns:={self.namespace}",
                             "-r", f"__node:={self.name}", "--params-file", self.params_file],
                "use_global_arguments": False}

    def build(self, executor):
        module_name, class_name = COMPOSABLE[self.executable].split(":")
        node_class = getattr(importlib.import_module(module_name), class_name)
        try:
            if self.executable in _TAKE_EXECUTOR:
                return node_class(executor=executor, **self.node_options())
            node = node_class(**self.node_options())
        except RCLError as err:    # a malformed parameters file
            raise ValueError(f"--node {self.executable} {self.fqn}: invalid ROS arguments: "
                             f"{str(err).split(', at ')[0]}") from None
        executor.add_node(node)
        return node


class Composition:
    """The nodes of one container, built in the order given, on one executor. It has the
    ``spin``/``close``/``destroy_node`` of a node, so that ``run_node`` runs it like one."""

    def __init__(self, specs: list[NodeSpec]):
        rigs = [spec for spec in specs if spec.executable == _RIG]
        if len(rigs) > 1:
            raise ValueError(f"--node: a container holds at most one rig, got {len(rigs)} "
                             "(run one container per axis)")
        names = [spec.fqn for spec in specs]
        duplicated = sorted({name for name in names if names.count(name) > 1})
        if duplicated:
            raise ValueError(f"--node: {', '.join(duplicated)} given twice")
        self.executor = make_executor()
        self.nodes = {}     # package/executable of each node, built in the order given
        self.rig = None
        for spec in specs:
            node = spec.build(self.executor)
            self.nodes[node] = spec.executable
            if spec.executable == _RIG:
                self.rig = node

    def spin(self):
        """The rig's run (the container then ends, as a rig process does, and its peers with
        it: they answer nobody else); without a rig, until Ctrl-C / SIGTERM."""
        if self.rig is not None:
            self.rig.spin()
            return
        while not stop_requested():
            self.executor.spin_once(timeout_sec=SPIN_TIMEOUT_S)

    def close(self):
        """Each node's ``close()`` (final counts, reliable hand-over): the rig first; then
        the peers, once they have answered what is queued for them (else the recorder's
        drain would run their callbacks after their final counts went out: one estimate more
        recorded than the estimator reported) and no longer take anything; the recorder
        last, so that it records the others' final counts."""
        ordered = sorted(self.nodes, key=self._close_order)
        if any(self._close_order(node) == 1 for node in ordered):
            self._drain()
        for node in ordered:
            close = getattr(node, "close", None)
            if close is not None:
                close()
            if self._close_order(node) == 1:
                self.executor.remove_node(node)

    def _drain(self, quiet_s: float = 0.1):
        """Run the callbacks already queued, until ``quiet_s`` passes with none."""
        while True:
            before = time.monotonic()
            self.executor.spin_once(timeout_sec=quiet_s)
            if time.monotonic() - before >= quiet_s:
                return

    def _close_order(self, node) -> int:
        return {_RIG: 0, _RECORDER: 2}.get(self.nodes[node], 1)

    def destroy_node(self):
        for node in self.nodes:
            node.destroy_node()


def container_command(nodes) -> list[str]:
    """The ``container`` arguments for ``nodes``: ``(package/executable, fqn, params_file)``."""
    command = []
    for executable, fqn, params_file in nodes:
        command += ["--node", executable, fqn, str(params_file)]
    return command


def main(args=None):
    argv = sys.argv[1:] if args is None else list(args)
    ros_args = []
    if "--ros-args" in argv:
        at = argv.index("--ros-args")
        argv, ros_args = argv[:at], argv[at:]
    parser = argparse.ArgumentParser(
        prog="container", description="Run several nanopos nodes in one process (composed).")
    parser.add_argument("--node", nargs=3, action="append", required=True,
                        metavar=("PACKAGE/EXECUTABLE", "FQN", "PARAMS_FILE"),
                        help="a node to compose, e.g. nanopos_rig/rig /x/rig x.rig.yaml; "
                             "one of: " + ", ".join(sorted(COMPOSABLE)))
    options = parser.parse_args(argv)

    def build():
        return Composition([NodeSpec(*node) for node in options.node])

    raise SystemExit(run_node(build, [sys.argv[0]] + ros_args))


if __name__ == "__main__":
    main()
