"""Faults survived, shown from the recording: a lockstep peer killed with SIGKILL and
restarted, the launch stopped with SIGINT or SIGTERM, composed and as processes (every node
exits 0 within the grace period, the recording is finished, and what each publisher says it
published was recorded), the recorder killed with SIGKILL (the file is readable up to its
last complete chunk). Killing one node needs a process per node: ``--processes``."""
import os
import re
import signal
import time

import pytest
import yaml

from nanopos_bringup.bag import BagReader
from nanopos_bringup.launch import STOP_GRACE_S  # SIGINT to every node exited

pytestmark = [pytest.mark.graph, pytest.mark.timeout(240)]



def _wait_for(path, text, proc=None, timeout_s=180.0):   # a cold start compiles for a minute
    deadline = time.monotonic() + timeout_s
    while text not in (path.read_text() if path.exists() else ""):
        assert time.monotonic() < deadline, f"{text!r} not in {path}"
        assert proc is None or proc.poll() is None, path.read_text()
        time.sleep(0.1)


def _wait_for_block(path, block, proc, timeout_s=300.0):
    """Until the rig's progress line reports ``block`` blocks or more (however fast the
    machine runs)."""
    deadline = time.monotonic() + timeout_s
    while True:
        text = path.read_text() if path.exists() else ""
        done = [int(m) for m in re.findall(r"progress: block (\d+)", text)]
        if done and max(done) >= block:
            return
        assert time.monotonic() < deadline and proc.poll() is None, text[-2000:]
        time.sleep(0.2)


def _final_counts(bag_dir):
    """The last diagnostics of each publisher: name -> {key: value}."""
    last = {}
    for _, _, _, msg in BagReader(bag_dir).messages():
        if hasattr(msg, "status") and msg.status:
            status = msg.status[0]
            last[status.name] = {kv.key: kv.value for kv in status.values}
    return last


def _long_scenario(tmp_path, pacing="lockstep"):
    path = tmp_path / "long.yaml"
    path.write_text(yaml.safe_dump({
        "duration_s": 600.0, "pacing": pacing, "record": True,
        "axes": {"x": {"rig": {"plant": "seed000_x", "scheme": "irc",
                               "tuning": {"tune_for": "seed000_x"},
                               "daq": {"sensor_noise_std_v": 1.15e-4},
                               "reference": {"kind": "triangle", "amplitude_v": 0.2,
                                             "frequency_hz": 35}},
                       "estimator": {}, "controller": {"min_retune_interval_s": 0.01}}}}))
    return path


@pytest.mark.parametrize("graph", ["composed", "processes"])
@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM])
def test_stopping_the_launch_finishes_the_recording(processes, tmp_path, signum, graph):
    run_dir = tmp_path / "run"
    proc = processes.nanopos("launch", str(_long_scenario(tmp_path)), "--record", str(run_dir),
                             *(["--processes"] if graph == "processes" else []))
    rig_log = "x.rig.log" if graph == "processes" else "x.container.log"
    _wait_for(run_dir / "logs" / rig_log, "progress: block", proc)
    time.sleep(3.0)
    start = time.monotonic()
    proc.send_signal(signum)
    out, _ = proc.communicate(timeout=60)
    stop_s = time.monotonic() - start
    assert proc.returncode == 0, out
    assert stop_s < STOP_GRACE_S, f"stopping took {stop_s:.1f} s"
    for log in (run_dir / "logs").glob("*.log"):
        assert "Traceback" not in log.read_text(), log
    assert "exited" not in out      # the summary lists a node only when it exited non-zero
    bag = run_dir / "bag"
    metadata = yaml.safe_load((bag / "metadata.yaml").read_text())
    recorded = {t["topic_metadata"]["name"]: t["message_count"]
                for t in metadata["rosbag2_bagfile_information"]["topics_with_message_count"]}
    reader = BagReader(bag)
    assert sum(1 for _ in reader.messages(decode=False)) == sum(recorded.values())
    assert reader.complete
    final = _final_counts(bag)
    assert final["/x/rig"]["finished"] == "true"
    assert int(final["/x/rig"]["blocks_published"]) == recorded["/x/sensor"] > 100
    assert int(final["/x/rig"]["scalars_published"]) == recorded["/x/scalars"]
    assert int(final["/x/estimator"]["estimates_published"]) == recorded["/x/estimate"]
    assert int(final["/x/controller"]["tunings_published"]) == recorded["/x/tuning"]


def test_killed_estimator_is_timed_out_and_resumes_when_restarted(processes, tmp_path):
    """Lockstep: the rig stops waiting for the dead estimator after lockstep_timeout_s, keeps
    the last accepted tuning, and waits for it again once a new estimator answers."""
    scenario_path = _long_scenario(tmp_path)
    data = yaml.safe_load(scenario_path.read_text())
    data["axes"]["x"]["rig"]["lockstep_timeout_s"] = 1.0
    scenario_path.write_text(yaml.safe_dump(data))
    run_dir = tmp_path / "run"
    launch = processes.nanopos("launch", str(scenario_path), "--record", str(run_dir),
                               "--processes")
    rig_log = run_dir / "logs" / "x.rig.log"
    _wait_for(rig_log, "progress: block", launch)
    _wait_for(run_dir / "logs" / "x.estimator.log", "", launch)
    time.sleep(2.0)
    estimator_pid = _pid_of(run_dir, "x.estimator")
    os.kill(estimator_pid, signal.SIGKILL)
    _wait_for(rig_log, "lockstep peer estimator silent for 1 s", launch)
    restarted_log = tmp_path / "restarted.log"
    restarted = processes.node("nanopos_estimator", "estimator", "-r", "__ns:=/x",
                               "--params-file",
                               str(run_dir / "params" / "x.estimator.yaml"),
                               stdout=open(restarted_log, "w"))
    _wait_for(rig_log, "lockstep peer estimator is back", launch)
    time.sleep(3.0)
    launch.send_signal(signal.SIGINT)
    out, _ = launch.communicate(timeout=60)
    restarted.send_signal(signal.SIGINT)
    restarted.wait(20)
    bag = run_dir / "bag"
    answered, converged, tunings, first = [], [], [], []
    for topic, _, _, msg in BagReader(bag).messages(["/x/estimate", "/x/tuning", "/x/sensor"]):
        if topic == "/x/sensor":
            first.append(msg.first_sample)
        elif topic == "/x/estimate":
            answered.append(msg.block)
            if msg.converged:
                converged.append(msg.block)
        elif msg.accepted:
            tunings.append(msg.block)
    assert first == [30 * k for k in range(len(first))]       # the rig never stopped
    gap = [b for a, b in zip(answered, answered[1:]) if b - a > 1]
    assert gap, "no blocks went unanswered while the estimator was dead"
    resumed = gap[0]
    assert any(b > resumed for b in converged), "no estimate after the restart"
    assert any(b > resumed for b in tunings), "no retune after the restart"
    final = _final_counts(bag)["/x/rig"]
    assert int(final["peer_timeouts"]) >= 1


def _pid_of(run_dir, label):
    """The pid of a node the launcher started, from /proc (its params file names it)."""
    needle = str(run_dir / "params" / f"{label}.yaml").encode()
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            try:
                with open(f"/proc/{entry}/cmdline", "rb") as f:
                    if needle in f.read():
                        return int(entry)
            except OSError:
                continue
    raise AssertionError(f"no process for {label}")



def test_recorder_killed_leaves_a_readable_file(processes, tmp_path):
    run_dir = tmp_path / "run"
    launch = processes.nanopos("launch", str(_long_scenario(tmp_path, "realtime")),
                               "--record", str(run_dir), "--processes")
    _wait_for_block(run_dir / "logs" / "x.rig.log", 1000, launch)
    os.kill(_pid_of(run_dir, "recorder"), signal.SIGKILL)
    time.sleep(0.5)
    launch.send_signal(signal.SIGINT)
    launch.communicate(timeout=60)
    reader = BagReader(run_dir / "bag")
    blocks = [m.first_sample for _, _, _, m in reader.messages(["/x/sensor"])]
    assert not reader.complete and "ends early" in reader.problem
    assert len(blocks) > 500 and blocks == [30 * k for k in range(len(blocks))]
    assert not (run_dir / "bag" / "metadata.yaml").exists()
