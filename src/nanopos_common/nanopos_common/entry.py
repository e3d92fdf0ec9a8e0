"""The ``main`` every nanopos node shares: init, build, run, exit quietly on Ctrl-C/SIGTERM."""
from __future__ import annotations

import gc
import signal
import sys
from typing import Callable

import rclpy
from rclpy._rclpy_pybind11 import RCLError
from rclpy.executors import ExternalShutdownException
from rclpy.experimental.events_executor import EventsExecutor
from rclpy.signals import SignalHandlerOptions

__all__ = ["run_node", "spin_with_timeout", "make_executor", "stop_requested", "StartupError",
           "skip_final_collection"]

SPIN_TIMEOUT_S = 0.1
_stop = {"requested": False}


class StartupError(RuntimeError):
    """A node cannot start its run (a reader it must wait for never came): one line, exit 1."""


def stop_requested() -> bool:
    """True once SIGINT or SIGTERM has arrived: every node's loop ends at its next check and
    ``close()`` runs. The first signal only sets this flag, so that it never lands between a
    publish and its count (or inside a callback, dropping the message being handled); a
    second signal stops at once."""
    return _stop["requested"]


def make_executor():
    """The executor every node spins: rclpy's EventsExecutor, which dispatches callbacks from
    C++ (the SingleThreadedExecutor rebuilds its wait set in Python on every wait: about twice
    the CPU per message here, docs/performance.md).

    Constructing it installs its own SIGINT/SIGTERM handlers (asio), which shut the context
    down, so that ``close()`` could no longer spin (the recorder's drain) and
    ``spin_with_timeout`` never saw the signal. The Python handlers in force before
    (``run_node``'s) are put back. Its ``spin()`` and a ``spin_once()`` without a timeout never
    return to Python; ``spin_once(timeout_sec=...)`` returns after its first callback or its
    timeout, so the loops see ``stop_requested()`` within it."""
    signals = (signal.SIGINT, signal.SIGTERM)
    handlers = {signum: signal.getsignal(signum) for signum in signals}
    executor = EventsExecutor()
    for signum, handler in handlers.items():
        if handler is not None:
            signal.signal(signum, handler)
    return executor


def spin_with_timeout(node) -> None:
    """Spin until Ctrl-C / SIGTERM in short waits: with rclpy's signal handler off, a wait
    without a timeout would never return to Python to see the signal."""
    executor = make_executor()
    executor.add_node(node)
    while not stop_requested():
        executor.spin_once(timeout_sec=SPIN_TIMEOUT_S)


def skip_final_collection() -> None:
    """Let the interpreter end without its final garbage collections: over the object graphs
    of numba, scipy and rclpy they took 1.4-2 s of every node's exit here (docs/reliability.md).
    Called once everything is closed; the process then ends in about 0.1-0.3 s."""
    gc.disable()
    gc.freeze()


def _interrupt(signum, frame):
    if _stop["requested"]:
        raise KeyboardInterrupt   # a second signal: stop at once
    _stop["requested"] = True


def run_node(build: Callable[[], object], args=None) -> int:
    """Run a node: ``build()`` returns a node; its ``spin()`` runs it (``spin_with_timeout`` if it
    has none) and ``close()`` is called if present.

    A ``ValueError`` while building (invalid parameters) is printed as one line and exits 2,
    a ``StartupError`` while running as one line with exit 1; another error while running
    propagates with its traceback.
    SIGTERM is handled like Ctrl-C so that nodes finish their work (a recorder its file).
    """
    # rclpy's own handler would shut the context down at once; ours lets close() still spin
    try:
        rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    except RCLError as err:   # a missing or malformed --params-file, a bad remap
        print(f"error: invalid ROS arguments: {str(err).split(', at ')[0]}", file=sys.stderr)
        return 2
    signal.signal(signal.SIGINT, _interrupt)
    signal.signal(signal.SIGTERM, _interrupt)
    node = None
    try:
        try:
            node = build()
        except ValueError as err:
            print(f"error: {err}", file=sys.stderr)
            return 2
        getattr(node, "spin", lambda: spin_with_timeout(node))()
        return 0
    except StartupError as err:
        print(f"error: {err}", file=sys.stderr)
        return 1
    except (KeyboardInterrupt, ExternalShutdownException):
        return 0
    finally:
        if node is not None:
            close = getattr(node, "close", None)
            if close is not None:
                close()
            node.destroy_node()
        rclpy.try_shutdown()
        skip_final_collection()
