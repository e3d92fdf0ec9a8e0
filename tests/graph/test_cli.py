"""The ``nanopos`` command as a user runs it: ``run`` as ros2 run, ``launch`` stopped with
Ctrl-C keeps a finished recording, ``--help`` on every command lists that command's options
and imports none of the heavy modules, ``record --name`` names the recorder node."""
import argparse
import signal
import subprocess
import sys
import time

import pytest
import yaml

from nanopos_bringup.bag import BagReader
from nanopos_bringup.cli import build_parser

pytestmark = [pytest.mark.graph, pytest.mark.timeout(180)]


def test_run_passes_ros_args_and_reports_bad_parameters(processes):
    proc = processes.nanopos("run", "nanopos_rig", "rig", "--ros-args", "-p", "block_size:=0")
    out, _ = proc.communicate(timeout=60)
    assert proc.returncode == 2
    assert "error: rig parameter block_size: must be an integer in 1..100000, got 0" in out


def test_run_unknown_executable(processes):
    proc = processes.nanopos("run", "nanopos_rig", "no_such_node")
    out, _ = proc.communicate(timeout=60)
    assert proc.returncode == 2 and "no executable 'no_such_node'" in out


# What each command's --help must list: its subcommands, arguments and options.
HELP_LISTS = {
    (): ["run", "launch", "record", "replay", "report", "node", "param", "topic", "bridge",
         "identify"],
    ("run",): ["package", "executable", "rest"],
    ("launch",): ["scenario", "--duration", "--record", "--no-record", "--domain-id",
                  "--processes", "--wait-for", "--bridge", "--bridge-port"],
    ("record",): ["--output", "--name", "--all", "topics"],
    ("replay",): ["recording", "--rate", "--clock", "--loop", "--topics", "--remap",
                  "--start-offset", "--lockstep", "--bridge", "--bridge-port"],
    ("bridge",): ["--port", "--topics"],
    ("identify",): ["run", "--axis", "--modes", "--band", "--segment"],
    ("report",): ["run", "--out"],
    ("topic",): ["list", "info", "echo", "hz"],
    ("topic", "list"): ["--show-types"],
    ("topic", "info"): ["topic", "--verbose"],
    ("topic", "echo"): ["topic", "--once", "--field", "--no-arr", "--csv", "--count"],
    ("topic", "hz"): ["topic", "--window", "--duration"],
    ("node",): ["list"],
    ("node", "list"): [],
    ("param",): ["get", "set"],
    ("param", "get"): ["node", "name"],
    ("param", "set"): ["node", "name", "value"],
}
HEAVY_MODULES = ("matplotlib", "scipy", "numpy", "rclpy")


def _commands(parser: argparse.ArgumentParser, words=()):
    """Every command path of the parser: (), ("run",), ("topic", "list"), ..."""
    yield tuple(words)
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for name, sub in action.choices.items():
                yield from _commands(sub, (*words, name))


def test_every_command_has_its_help_checked():
    assert sorted(_commands(build_parser())) == sorted(HELP_LISTS)


@pytest.mark.parametrize("command", sorted(HELP_LISTS), ids=lambda c: " ".join(c) or "nanopos")
def test_help_lists_the_options_of_the_command(processes, command):
    proc = processes.nanopos(*command, "--help")
    out, _ = proc.communicate(timeout=60)
    assert proc.returncode == 0, out
    assert out.startswith(f"usage: {' '.join(('nanopos', *command))} "), out
    words = set(out.replace(",", " ").replace("{", " ").replace("}", " ").split())
    missing = [item for item in HELP_LISTS[command] if item not in words]
    assert not missing, f"{missing} not in:\n{out}"


def test_help_imports_none_of_the_heavy_modules(ros_env):
    """Importing the CLI and parsing --help of every command pulls in no numpy, scipy,
    matplotlib or rclpy (the commands import them when they run)."""
    script = (
        "import contextlib, io, sys\n"
        "from nanopos_bringup.cli import main\n"
        f"for command in {sorted(HELP_LISTS)!r}:\n"
        "    with contextlib.redirect_stdout(io.StringIO()):\n"
        "        try:\n"
        "            main([*command, '--help'])\n"
        "        except SystemExit:\n"
        "            pass\n"
        f"print(sorted(m for m in sys.modules if m.split('.')[0] in {HEAVY_MODULES!r}))\n")
    done = subprocess.run([sys.executable, "-c", script], env=ros_env, capture_output=True,
                          text=True, timeout=60)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == "[]"


def _node_list(processes) -> list[str]:
    proc = processes.nanopos("node", "list")
    out, _ = proc.communicate(timeout=60)
    assert proc.returncode == 0, out
    return out.split()


def test_record_name_is_the_recorder_node_name(processes, tmp_path):
    folder = tmp_path / "rec"
    recorder = processes.nanopos("record", "-o", str(folder), "--name", "cli_test_recorder")
    first = recorder.stdout.readline()
    assert first.strip() == f"recording to {folder} as node /cli_test_recorder (Ctrl-C to stop)"
    deadline = time.monotonic() + 60
    while "/cli_test_recorder" not in (names := _node_list(processes)):
        assert time.monotonic() < deadline and recorder.poll() is None, names
    assert "/nanopos_record" not in names
    recorder.send_signal(signal.SIGINT)
    recorder.communicate(timeout=30)
    assert (folder / "metadata.yaml").exists()


def test_record_refuses_a_name_that_is_not_a_node_name(processes, tmp_path):
    proc = processes.nanopos("record", "-o", str(tmp_path / "rec"), "--name", "9lives")
    out, _ = proc.communicate(timeout=60)
    assert proc.returncode == 2
    assert out.strip() == ("error: --name takes a node name (letters, digits and _, not "
                           "starting with a digit), got '9lives'")
    assert not (tmp_path / "rec").exists()


def test_ctrl_c_stops_the_launch_and_keeps_the_recording(processes, tmp_path):
    run_dir = tmp_path / "run"
    scenario = tmp_path / "long.yaml"
    scenario.write_text(yaml.safe_dump({
        "duration_s": 600.0, "pacing": "realtime", "record": True,
        "axes": {"x": {"rig": {"plant": "seed000_x",
                               "reference": {"kind": "triangle", "amplitude_v": 0.2,
                                             "frequency_hz": 35}}}}}))
    proc = processes.nanopos("launch", str(scenario), "--record", str(run_dir))
    deadline = time.monotonic() + 60
    logs = run_dir / "logs"     # the rig's own log, or its axis container's when composed
    while not any("[x.rig]: progress: block" in log.read_text() for log in logs.glob("x.*.log")):
        assert time.monotonic() < deadline and proc.poll() is None
        time.sleep(0.2)
    time.sleep(2.0)
    proc.send_signal(signal.SIGINT)
    out, _ = proc.communicate(timeout=60)
    assert proc.returncode == 0, out
    assert "interrupted" in out
    metadata = yaml.safe_load((run_dir / "bag" / "metadata.yaml").read_text())
    counts = {t["topic_metadata"]["name"]: t["message_count"]
              for t in metadata["rosbag2_bagfile_information"]["topics_with_message_count"]}
    reader = BagReader(run_dir / "bag")
    first = [m.first_sample for _, _, _, m in reader.messages(["/x/sensor"])]
    assert reader.complete
    assert counts["/x/sensor"] == len(first) > 1000
    assert first == [30 * k for k in range(len(first))]
