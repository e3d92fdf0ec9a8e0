"""Composed runs: each axis's nodes in one ``container`` process. The recording equals the
in-process pipeline exactly as a run of separate processes does; the composed nodes keep their
names and parameters on the graph; bad ``--node`` arguments are refused with one line."""
import os
import pathlib
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
import yaml

from nanopos_bringup.bag import BagReader
from nanopos_bringup.environment import executable_path
from nanopos_bringup.launch import launch
from nanopos_bringup.pipeline import run_pipeline
from nanopos_bringup.scenario import load_scenario, scenario_from_mapping
from nanopos_common.paths import config_dir

pytestmark = [pytest.mark.graph, pytest.mark.timeout(240)]
_MALFORMED = str(pathlib.Path(__file__).resolve())     # not a parameters file
_X_AXIS = str(pathlib.Path(__file__).resolve().parents[2] / "config" / "x_axis.yaml")


def test_composed_payload_up_equals_the_pipeline(tmp_path):
    scenario = load_scenario("payload_up").with_duration(0.2)
    summary = launch(scenario, run_dir=tmp_path / "run", domain_id=40 + os.getpid() % 20,
                     out=None, compose=True)
    assert summary.ok, summary.format()
    assert set(summary.exit_codes) == {"/x/container"}     # the recorder composed in it
    assert set(summary.exit_codes.values()) == {0}
    axis = summary.axes["/x"]
    expected = run_pipeline(scenario, "/x")
    np.testing.assert_array_equal(axis.sensor_v, expected.sensor_v)
    reader = BagReader(summary.bag_dir)
    recorded = [(m.block, m.accepted, tuple(m.values))
                for _, _, _, m in reader.messages(["/x/tuning"])]
    assert recorded == [(b, d.accepted, tuple(d.values)) for b, d in expected.tunings]
    assert len(recorded) > 5
    estimates = [(m.block, m.converged, m.omega_n_rad_s)
                 for _, _, _, m in reader.messages(["/x/estimate"])]
    # omega is NaN before the first estimate: compared as arrays, NaN equals NaN
    np.testing.assert_array_equal(
        np.array(estimates, dtype=float),
        np.array([(a.block, a.converged, a.omega_n_rad_s) for a in expected.answers], dtype=float))


def test_composed_two_axes_record_both_to_the_end(tmp_path):
    """Two axes composed: a container per axis and the recorder as its own process, which
    outlives both, so each axis's last block and its rig's final counts are recorded. The Y
    axis runs in blocks of 3 samples, so that it finishes well after the X axis."""
    data = yaml.safe_load((config_dir() / "scenarios" / "two_axes.yaml").read_text())
    data["axes"]["y"]["rig"]["block_size"] = 3
    data["duration_s"] = 0.1
    scenario = scenario_from_mapping(data, "two_axes_uneven")
    assert set(scenario.rigs) == {"/x", "/y"}
    summary = launch(scenario, run_dir=tmp_path / "run", domain_id=40 + os.getpid() % 20 + 1,
                     out=None, compose=True)
    assert summary.ok, summary.format()
    assert set(summary.exit_codes) == {"recorder", "/x/container", "/y/container"}
    assert set(summary.exit_codes.values()) == {0}
    reader = BagReader(summary.bag_dir)
    for namespace in ("/x", "/y"):
        blocks = [m.block for _, _, _, m in reader.messages([f"{namespace}/sensor"])]
        expected = 100 if namespace == "/x" else 1000
        assert blocks == list(range(expected)), namespace
        finals = [status for _, _, _, m in reader.messages([f"{namespace}/diagnostics"])
                  for status in m.status if status.name.endswith("/rig")
                  and status.message == "finished"]
        assert len(finals) == 1, namespace
        counts = {kv.key: kv.value for kv in finals[0].values}
        assert counts["blocks_published"] == str(expected), (namespace, counts)


def _wait_for_text(path: pathlib.Path, text: str, proc, timeout_s: float = 60.0):
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if path.exists() and text in path.read_text():
            return
        assert proc.poll() is None, proc.communicate()[0]
        time.sleep(0.2)
    raise AssertionError(f"{text!r} not in {path} after {timeout_s} s")


def test_composed_nodes_keep_their_names_and_parameters(processes, tmp_path):
    run_dir = tmp_path / "run"
    launch_proc = processes.nanopos("launch", "default", "--duration", "60",
                                    "--record", str(run_dir))
    _wait_for_text(run_dir / "logs" / "x.container.log", "progress: block", launch_proc)
    listed = subprocess.run([sys.executable, "-m", "nanopos_bringup.cli", "node", "list"],
                            env=processes.env, capture_output=True, text=True, timeout=60)
    assert {"/x/rig", "/x/estimator", "/x/controller", "/recorder"} <= \
        set(listed.stdout.split()), listed.stdout + listed.stderr
    got = subprocess.run([sys.executable, "-m", "nanopos_bringup.cli", "param", "get",
                          "/x/estimator", "method"],
                         env=processes.env, capture_output=True, text=True, timeout=60)
    assert got.returncode == 0 and "algebraic" in got.stdout, got.stdout + got.stderr
    launch_proc.send_signal(signal.SIGINT)
    out, _ = launch_proc.communicate(timeout=90)
    assert launch_proc.returncode == 0, out
    assert "interrupted" in out
    published = [line for line in (run_dir / "logs" / "x.container.log").read_text().splitlines()
                 if "progress: block" in line]
    assert published, "the composed rig logged no progress"
    sensor = [m.block for _, _, _, m in BagReader(run_dir / "bag").messages(["/x/sensor"])]
    assert sensor == list(range(len(sensor))) and len(sensor) > 100


@pytest.mark.parametrize("nodes, message", [
    (["--node", "nanopos_bringup/nanopos", "/nanopos", "r.yaml"],
     "'nanopos_bringup/nanopos': not composable"),
    (["--node", "nanopos_rig/rig", "x/rig", "r.yaml"], "must be fully qualified"),
    (["--node", "nanopos_rig/rig", "/x/rig", "/nonexistent/x.rig.yaml"],
     "no parameters file /nonexistent/x.rig.yaml"),
    (["--node", "nanopos_estimator/estimator", "/x/estimator", _MALFORMED],
     "/x/estimator: invalid ROS arguments"),
    (["--node", "nanopos_rig/rig", "/x/rig", _X_AXIS,
      "--node", "nanopos_rig/rig", "/y/rig", _X_AXIS], "at most one rig"),
    (["--node", "nanopos_estimator/estimator", "/x/estimator", _X_AXIS,
      "--node", "nanopos_estimator/estimator", "/x/estimator", _X_AXIS],
     "/x/estimator given twice"),
])
def test_container_refuses_bad_nodes_with_one_line(processes, nodes, message):
    proc = processes.start([str(executable_path("nanopos_bringup", "container")), *nodes])
    out, _ = proc.communicate(timeout=60)
    assert proc.returncode == 2, out
    errors = [line for line in out.splitlines() if line.startswith("error:")]
    assert len(errors) == 1 and message in errors[0], out
