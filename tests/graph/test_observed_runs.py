"""The default scenario as a user runs it fifty times a day, with their own tools attached: a
slow reliable subscriber on ``sensor`` and ``tuning``, parameter sets and service calls, and a
CPU hog beside the graph. Every run records every block the rig published and every tuning from
block 0, and equals the unobserved run sample for sample (issue: complete recordings whoever
watches)."""
import json
import pathlib
import signal
import sys

import numpy as np
import pytest

from nanopos_bringup.bag import BagReader
from nanopos_bringup.launch import launch

pytestmark = [pytest.mark.graph, pytest.mark.slow, pytest.mark.timeout(900)]

RUNS = 10
CLIENT = pathlib.Path(__file__).with_name("outside_client.py")


def _recorded(bag_dir):
    """Sample arrays, estimates and tunings of a recording, in order."""
    arrays = {"reference": [], "actuator_v": [], "sensor_v": []}
    estimates, tunings = [], []
    for topic, _, _, msg in BagReader(bag_dir).messages(["/x/sensor", "/x/estimate",
                                                         "/x/tuning"]):
        if topic == "/x/sensor":
            for name in arrays:
                arrays[name].append(np.asarray(getattr(msg, name)))
        elif topic == "/x/estimate":
            estimates.append((msg.block, msg.converged, msg.omega_n_rad_s, msg.zeta, msg.sigma))
        else:
            tunings.append((msg.block, msg.accepted, msg.reason, tuple(msg.values)))
    return {k: np.concatenate(v) for k, v in arrays.items()}, estimates, tunings


def test_observed_runs_record_everything_and_equal_the_unobserved_run(processes, ros_env,
                                                                      tmp_path):
    domain_id = int(ros_env["ROS_DOMAIN_ID"])
    base = launch("default", run_dir=tmp_path / "unobserved", domain_id=domain_id, out=None)
    assert base.ok, base.format()
    arrays, estimates, tunings = _recorded(base.bag_dir)
    assert tunings and estimates
    processes.start([sys.executable, "-c", "while True: pass"])      # the CPU hog
    for run in range(RUNS):
        client = processes.start([sys.executable, str(CLIENT), "--delay-s", "0.001",
                                  "--duration-s", "300"])
        summary = launch("default", run_dir=tmp_path / f"observed{run}", domain_id=domain_id,
                         out=None)
        client.send_signal(signal.SIGINT)
        out, _ = client.communicate(timeout=60)
        assert summary.ok, f"run {run}: {summary.format()}"
        axis = summary.axes["/x"]
        assert axis.blocks == 300 and axis.published["rig"] == 300
        assert axis.published["controller"] == summary.messages["/x/tuning"] == len(tunings)
        got_arrays, got_estimates, got_tunings = _recorded(summary.bag_dir)
        for name, values in arrays.items():
            np.testing.assert_array_equal(got_arrays[name], values, err_msg=f"run {run}: {name}")
        np.testing.assert_equal(got_estimates, estimates, err_msg=f"run {run}")   # NaN == NaN
        assert got_tunings == tunings, f"run {run}"
        assert _same_numbers(summary, base), f"run {run}:\n{summary.format()}"
        report = json.loads(out.strip().splitlines()[-1])
        assert report["seen"]["sensor"] > 0, f"run {run}: the outside client saw nothing"
        refused = report["answers"].get("controller_set_refused")
        assert refused and refused[0][0] is False and "min_retune_interval_s" in refused[0][1]
        assert report["answers"].get("estimator_get") == ["algebraic"]


def _same_numbers(summary, base) -> bool:
    """The summaries agree on everything but wall time and the real-time factor."""
    a, b = summary.axes["/x"], base.axes["/x"]
    return (a.truth == b.truth and repr(a.estimates_converged) == repr(b.estimates_converged)
            and a.tunings_refused == b.tunings_refused and a.versus_truth == b.versus_truth
            and a.tracking_rms_v == b.tracking_rms_v)
