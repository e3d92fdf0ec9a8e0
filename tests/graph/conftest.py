"""Graph tests start real nodes in real processes. Each test gets its own ROS_DOMAIN_ID, DDS
discovery stays on localhost, and every process a test starts is killed by pid afterwards."""
import itertools
import os
import shutil
import signal
import subprocess
import sys

import pytest

_domains = itertools.count((os.getpid() * 7) % 60)


def _workspace_built() -> bool:
    return "nanopos" in os.environ.get("AMENT_PREFIX_PATH", "") or \
        "nanopos" in os.environ.get("COLCON_PREFIX_PATH", "")


def pytest_collection_modifyitems(config, items):
    if _workspace_built():
        return
    skip = pytest.mark.skip(reason="the colcon workspace is not sourced (run scripts/test.sh)")
    for item in items:
        if "graph" in item.keywords:
            item.add_marker(skip)


@pytest.fixture
def ros_env():
    """An environment of this test's own: a fresh domain id, localhost discovery."""
    env = dict(os.environ)
    env["ROS_DOMAIN_ID"] = str(20 + next(_domains) % 80)
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    env["PYTHONUNBUFFERED"] = "1"
    return env


class Processes:
    """Starts processes in their own sessions and kills every one of them by pid at the end."""

    def __init__(self, env):
        self.env = env
        self.started: list[subprocess.Popen] = []

    def start(self, command, **kwargs) -> subprocess.Popen:
        kwargs.setdefault("stdout", subprocess.PIPE)
        kwargs.setdefault("stderr", subprocess.STDOUT)
        proc = subprocess.Popen(command, env=kwargs.pop("env", self.env), text=True,
                                start_new_session=True, stdin=subprocess.DEVNULL, **kwargs)
        self.started.append(proc)
        return proc

    def node(self, package: str, executable: str, *ros_args: str, **kwargs):
        from nanopos_bringup.environment import executable_path

        return self.start([str(executable_path(package, executable)), "--ros-args", *ros_args],
                          **kwargs)

    def nanopos(self, *args: str, **kwargs):
        return self.start([sys.executable, "-m", "nanopos_bringup.cli", *args], **kwargs)

    def kill_all(self):
        for proc in self.started:
            if proc.poll() is None:
                try:
                    os.killpg(proc.pid, signal.SIGINT)
                    proc.wait(5)
                except (subprocess.TimeoutExpired, ProcessLookupError):
                    pass
            if proc.poll() is None:
                try:
                    os.killpg(proc.pid, signal.SIGKILL)
                except ProcessLookupError:
                    pass
                proc.wait()


@pytest.fixture
def processes(ros_env):
    procs = Processes(ros_env)
    yield procs
    procs.kill_all()


@pytest.fixture
def python():
    return shutil.which("python") or sys.executable
