"""The rig in real processes: lockstep hand-over at block boundaries, peer time-outs, bad
parameters at start-up and at run time, and the topic tools against a live graph."""
import json
import pathlib
import subprocess
import time

import pytest

pytestmark = [pytest.mark.graph, pytest.mark.timeout(120)]
HERE = pathlib.Path(__file__).resolve().parent


def _rig(processes, *params):
    args = ["-r", "__ns:=/x"]
    for p in params:
        args += ["-p", p]
    return processes.node("nanopos_rig", "rig", *args)


def _blocks(path):
    return [json.loads(line) for line in pathlib.Path(path).read_text().splitlines()]


def test_lockstep_applies_a_tuning_at_the_next_block_boundary(processes, python, tmp_path):
    log = tmp_path / "peer.jsonl"
    processes.start([python, str(HERE / "standin_peer.py"), "--converge-at", "10", "--k-ff",
                     "0.5", "--delay-s", "0.002", "--log", str(log)])
    rig = _rig(processes, "pacing:=lockstep", "duration_s:=0.04", "block_size:=30",
               "lockstep_peers:=[estimator, controller]",
               "lockstep_timeout_s:=60.0",
               'reference:=\'{"kind": "sine", "amplitude_v": 0.2, "frequency_hz": 100}\'',
               "dac_bits:=0")
    out, _ = rig.communicate(timeout=90)
    assert rig.returncode == 0, out
    assert "silent" not in out, out
    blocks = _blocks(log)
    assert [b["block"] for b in blocks] == list(range(40))
    assert [b["first_sample"] for b in blocks] == [30 * k for k in range(40)]
    for b in blocks:
        gain = 0.5 if b["block"] >= 11 else 1.0
        for u, r in zip(b["u"], b["r"]):
            assert u == pytest.approx(gain * r, abs=1e-12), (b["block"], out)


def test_lockstep_waits_for_a_slow_peer(processes, python, tmp_path):
    processes.start([python, str(HERE / "standin_peer.py"), "--delay-s", "0.02",
                     "--log", str(tmp_path / "peer.jsonl")])
    start = time.monotonic()
    rig = _rig(processes, "pacing:=lockstep", "duration_s:=0.03", "lockstep_peers:=[estimator]",
               )
    out, _ = rig.communicate(timeout=60)
    assert rig.returncode == 0, out
    assert time.monotonic() - start > 30 * 0.02   # 30 blocks, each waited for


def test_a_silent_peer_is_timed_out_and_the_run_goes_on(processes, python, tmp_path):
    processes.start([python, str(HERE / "standin_peer.py"), "--stop-after", "5",
                     "--log", str(tmp_path / "peer.jsonl")])
    rig = _rig(processes, "pacing:=lockstep", "duration_s:=0.02", "lockstep_peers:=[estimator]",
               "lockstep_timeout_s:=0.3")
    out, _ = rig.communicate(timeout=60)
    assert rig.returncode == 0, out
    assert "lockstep peer estimator silent for 0.3 s at block 6" in out
    assert "rig finished: 20 blocks" in out


@pytest.mark.parametrize("param, key", [("block_size:=-3", "block_size"),
                                        ("sample_rate_hz:=0.0", "sample_rate_hz"),
                                        ("pacing:=warp", "pacing"),
                                        ('reference:=\'{"kind": "boom"}\'', "reference")])
def test_bad_start_up_parameter_is_one_line_and_exit_2(processes, param, key):
    rig = _rig(processes, param)
    out, _ = rig.communicate(timeout=60)
    assert rig.returncode == 2
    errors = [line for line in out.splitlines() if line.startswith("error:")]
    assert len(errors) == 1 and key in errors[0] and "Traceback" not in out


SET_PARAMETER = """
import sys, rclpy
from rcl_interfaces.srv import SetParameters
from rclpy.parameter import Parameter
rclpy.init()
node = rclpy.create_node("setter")
client = node.create_client(SetParameters, "/x/rig/set_parameters")
assert client.wait_for_service(timeout_sec=20)
name, value = sys.argv[1], sys.argv[2]
value = float(value) if name.endswith("_s") else value
request = SetParameters.Request(parameters=[Parameter(name, value=value).to_parameter_msg()])
future = client.call_async(request)
rclpy.spin_until_future_complete(node, future, timeout_sec=20)
result = future.result().results[0]
print(result.successful, result.reason)
"""


def test_live_graph_tools_and_runtime_parameter_refusals(processes, python):
    _rig(processes, "pacing:=realtime", "duration_s:=60.0")
    cli = [python, "-m", "nanopos_bringup.cli"]
    env = processes.env

    def run(*args, script=None):
        command = [python, "-c", script, *args] if script else cli + list(args)
        done = subprocess.run(command, env=env, capture_output=True, text=True, timeout=60)
        return done.stdout + done.stderr

    deadline = time.monotonic() + 30
    while "/x/sensor" not in (listing := run("topic", "list", "-t")):
        assert time.monotonic() < deadline, listing
    assert "/x/sensor [nanopos_interfaces/msg/SensorBlock]" in listing
    assert "/clock [rosgraph_msgs/msg/Clock]" in listing
    info = run("topic", "info", "/x/sensor", "-v")
    assert "Publisher count: 1" in info and "RELIABLE" in info
    truth = run("topic", "echo", "/x/truth", "--once", "--no-arr")
    assert "reason: initial" in truth and "length: 4" in truth
    field = run("topic", "echo", "/x/sensor", "--once", "--field", "sample_time_s")
    assert float(field.split()[0]) == pytest.approx(1 / 30000)
    scalars = run("topic", "echo", "/x/scalars", "--count", "3", "--csv")
    rows = scalars.strip().splitlines()
    assert rows[0].startswith("header.stamp.sec,") and "tracking_error_v" in rows[0]
    assert len(rows) == 4
    assert "/x/rig" in run("node", "list")
    assert "seed000_x" in run("param", "get", "/x/rig", "plant_preset")
    assert "read-only" in run("param", "set", "/x/rig", "seed", "3")
    rate = run("topic", "hz", "/x/sensor", "--duration", "3")
    last = rate.strip().splitlines()[-2].split()
    sim_hz = float(last[5])
    assert sim_hz == pytest.approx(1000.0, rel=0.02)   # 1 ms blocks of simulated time
    refused = run("pacing", "warp", script=SET_PARAMETER)
    assert refused.startswith("False") and "pacing" in refused
    frozen = run("plant_preset", "seed000_y", script=SET_PARAMETER)
    assert frozen.startswith("False") and "read-only" in frozen
    accepted = run("lockstep_timeout_s", "2.0", script=SET_PARAMETER)
    assert accepted.startswith("True")
