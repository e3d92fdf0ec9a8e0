"""The ``nanopos`` command as a user runs it: ``run`` as ros2 run, ``launch`` stopped with
Ctrl-C keeps a finished recording, ``--help`` on every command."""
import signal
import time

import pytest
import yaml

from nanopos_bringup.bag import BagReader

pytestmark = [pytest.mark.graph, pytest.mark.timeout(180)]


def test_run_passes_ros_args_and_reports_bad_parameters(processes):
    proc = processes.nanopos("run", "nanopos_plant", "rig", "--ros-args", "-p", "block_size:=0")
    out, _ = proc.communicate(timeout=60)
    assert proc.returncode == 2
    assert "error: rig parameter block_size: must be an integer in 1..100000, got 0" in out


def test_run_unknown_executable(processes):
    proc = processes.nanopos("run", "nanopos_plant", "no_such_node")
    out, _ = proc.communicate(timeout=60)
    assert proc.returncode == 2 and "no executable 'no_such_node'" in out


@pytest.mark.parametrize("command", [[], ["launch"], ["run"], ["record"], ["topic"],
                                     ["topic", "echo"], ["topic", "hz"]])
def test_help(processes, command):
    proc = processes.nanopos(*command, "--help")
    out, _ = proc.communicate(timeout=60)
    assert proc.returncode == 0 and "usage: nanopos" in out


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
    log = run_dir / "logs" / "x.rig.log"
    while not (log.exists() and "progress: block" in log.read_text()):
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
