"""Replay: a recorded run's sensor blocks replayed in lockstep into a fresh estimator give the
recorded estimates field by field; timed replay follows the recording's clock; a recording
cut short replays as far as it goes; the run folder, the recording folder and the .mcap file
all name the same recording."""
import math
import os
import subprocess
import time

import pytest

from nanopos_bringup.bag import BagReader
from nanopos_bringup.launch import launch
from nanopos_bringup.message_views import to_plain
from nanopos_bringup.scenario import load_scenario

pytestmark = [pytest.mark.graph, pytest.mark.timeout(240)]


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    run_dir = tmp_path_factory.mktemp("replay") / "run"
    summary = launch(load_scenario("payload_up").with_duration(0.15), run_dir=run_dir,
                     domain_id=40 + os.getpid() % 20, out=None)
    assert summary.ok, summary.format()
    return run_dir


def _comparable(message):
    """Every field, with NaN (the running values before a window has any) made comparable."""
    return {k: ("nan" if isinstance(v, float) and math.isnan(v) else v)
            for k, v in to_plain(message).items()}


def _wait_for(path, text, proc, timeout_s=60):
    deadline = time.monotonic() + timeout_s
    while text not in (path.read_text() if path.exists() else ""):
        assert time.monotonic() < deadline and proc.poll() is None, text
        time.sleep(0.1)


# Asks a reader's ~/endpoints_matched whether it has matched a publisher, until it has.
_UNTIL_MATCHED = """
import sys, time
import rclpy
from nanopos_interfaces.srv import EndpointsMatched
reader, topic, publisher = sys.argv[1:]
rclpy.init()
node = rclpy.create_node("replay_test_match_probe")
client = node.create_client(EndpointsMatched, reader + "/endpoints_matched")
deadline = time.monotonic() + 60
while client.wait_for_service(timeout_sec=5) and time.monotonic() < deadline:
    future = client.call_async(EndpointsMatched.Request(topics=[topic], publishers=[publisher]))
    rclpy.spin_until_future_complete(node, future, timeout_sec=5)
    if future.result() is not None and future.result().ready:
        sys.exit(0)
    time.sleep(0.1)
sys.exit(f"{reader} did not match {publisher} on {topic}")
"""


def _wait_until_matched(processes, python, reader: str, topic: str, publisher: str):
    done = subprocess.run([python, "-c", _UNTIL_MATCHED, reader, topic, publisher],
                          env=processes.env, capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr


def test_lockstep_replay_into_a_fresh_estimator_reproduces_the_estimates(
        recorded, processes, python, tmp_path):
    out_bag = tmp_path / "again"
    recorder_log = tmp_path / "recorder.log"
    recorder = processes.node(
        "nanopos_bringup", "recorder", "-p", f"output_dir:={out_bag}",
        "-p", "topics:=[/x/estimate]", "-p", "types:=[nanopos_interfaces/msg/ParameterEstimate]",
        stdout=open(recorder_log, "w"))
    _wait_for(recorder_log, "recording 1 topics", recorder)
    estimator = processes.node("nanopos_estimator", "estimator", "-r", "__ns:=/x",
                               "--params-file", str(recorded / "params" / "x.estimator.yaml"))
    # the estimate of block 0 goes out as soon as the replay starts: the recorder must hear it
    _wait_until_matched(processes, python, "/recorder", "/x/estimate", "/x/estimator")
    replay = processes.nanopos("replay", str(recorded / "bag"), "--topics", "/x/sensor",
                               "--lockstep", "estimator")
    out, _ = replay.communicate(timeout=120)
    assert replay.returncode == 0, out
    assert "replay finished: 150 messages" in out
    estimator.send_signal(2)
    estimator.wait(20)
    recorder.send_signal(2)
    recorder.wait(20)
    original = [_comparable(m) for _, _, _, m in
                BagReader(recorded / "bag").messages(["/x/estimate"])]
    again = [_comparable(m) for _, _, _, m in BagReader(out_bag).messages(["/x/estimate"])]
    assert len(original) == 150 and any(m["converged"] for m in original)
    assert again == original


def test_timed_replay_with_clock_at_rate(recorded, processes, python, tmp_path):
    replay = processes.nanopos("replay", str(recorded / "bag"), "--rate", "0.5", "--clock",
                               "--loop", "--topics", "/x/sensor", "/x/truth")
    echo = subprocess.run([python, "-m", "nanopos_bringup.cli", "topic", "hz", "/x/sensor",
                           "--duration", "4"], env=processes.env, capture_output=True,
                          text=True, timeout=60)
    clock = subprocess.run([python, "-m", "nanopos_bringup.cli", "topic", "echo", "/clock",
                            "--once"], env=processes.env, capture_output=True, text=True,
                           timeout=60)
    assert replay.poll() is None      # --loop keeps going until stopped
    assert "clock:" in clock.stdout and "sec: 0" in clock.stdout
    lines = [line for line in echo.stdout.splitlines() if "average rate" in line]
    wall_hz = float(lines[-1].split()[2])
    assert 350 < wall_hz < 650        # 1000 blocks per simulated second at half speed


def test_replay_of_a_truncated_recording_says_so(recorded, processes, tmp_path):
    cut = tmp_path / "cut.mcap"
    source = next((recorded / "bag").glob("*.mcap"))
    data = source.read_bytes()
    cut.write_bytes(data[: len(data) * 2 // 3])
    replay = processes.nanopos("replay", str(cut), "--rate", "20")
    out, _ = replay.communicate(timeout=120)
    assert replay.returncode == 0, out
    assert "recording ends early" in out and "replay finished" in out


def test_replay_rejects_bad_options(processes, recorded, tmp_path):
    proc = processes.nanopos("replay", str(recorded / "bag"), "--rate", "0")
    out, _ = proc.communicate(timeout=60)
    assert proc.returncode == 2 and "--rate must be > 0" in out
    proc = processes.nanopos("replay", "/no/such/recording")
    out, _ = proc.communicate(timeout=60)
    assert proc.returncode == 2 and "no such file" in out
    proc = processes.nanopos("replay", str(tmp_path))
    out, _ = proc.communicate(timeout=60)
    assert proc.returncode == 2
    assert out.strip() == (f"error: recording {tmp_path}: no .mcap file in the folder, nor a "
                           "bag/ folder holding one")


@pytest.mark.parametrize("form", ["run folder", "recording folder", "mcap file"])
def test_replay_takes_the_run_folder_the_recording_folder_or_the_file(recorded, processes,
                                                                      form):
    mcap = next((recorded / "bag").glob("*.mcap"))
    path = {"run folder": recorded, "recording folder": recorded / "bag", "mcap file": mcap}
    replay = processes.nanopos("replay", str(path[form]), "--topics", "/x/truth",
                               "--rate", "20")
    out, _ = replay.communicate(timeout=120)
    assert replay.returncode == 0, out
    truths = sum(1 for _ in BagReader(mcap).messages(["/x/truth"]))
    assert f"replaying {truths} messages from {mcap}" in out
    assert f"replay finished: {truths} messages" in out


def test_remap_and_start_offset(recorded, processes, python):
    """--remap publishes a topic under another name; --start-offset skips the first seconds."""
    replay = processes.nanopos("replay", str(recorded / "bag"), "--topics", "/x/sensor",
                               "--remap", "/x/sensor:=/z/sensor", "--start-offset", "0.1",
                               "--loop", "--rate", "0.2")
    echo = subprocess.run([python, "-m", "nanopos_bringup.cli", "topic", "echo", "/z/sensor",
                           "--count", "3", "--field", "first_sample"], env=processes.env,
                          capture_output=True, text=True, timeout=60)
    assert replay.poll() is None, replay.communicate()[0]
    first = [int(line) for line in echo.stdout.split() if line.isdigit()]
    assert len(first) == 3 and all(f >= 3000 for f in first), echo.stdout   # from 0.1 s on
