"""Rig (open loop, steps and a payload event) + estimator + recorder as processes: the
recording holds converged estimates within the required errors of the recorded truth, before
and after the payload event, and every block got exactly one answer."""
import math
import os

import numpy as np
import pytest

from nanopos_bringup.bag import BagReader
from nanopos_bringup.launch import launch
from nanopos_bringup.scenario import load_scenario
from nanopos_common.stamps import seconds

pytestmark = [pytest.mark.graph, pytest.mark.timeout(180)]


def test_estimates_track_the_recorded_truth(tmp_path):
    summary = launch(load_scenario("estimator_step"), run_dir=tmp_path / "run",
                     domain_id=30 + os.getpid() % 10, out=None)
    assert summary.ok, summary.format()
    reader = BagReader(summary.bag_dir)
    truth, estimates, blocks = [], [], []
    for topic, _, _, msg in reader.messages(["/x/truth", "/x/estimate"]):
        if topic == "/x/truth":
            truth.append((msg.first_sample * 1 / 30000, msg.omega_n_rad_s[0], msg.sigma[0]))
        else:
            blocks.append(msg.block)
            if msg.converged:
                estimates.append((seconds(msg.header.stamp), msg))
    assert blocks == list(range(120))
    assert len(truth) == 2 and truth[1][0] == pytest.approx(0.05)
    for window, (start_s, omega, sigma) in ((0, truth[0]), (1, truth[1])):
        stop_s = truth[1][0] if window == 0 else math.inf
        inside = [m for t, m in estimates if start_s < t <= stop_s]
        assert inside, f"no estimate in window {window}"
        omega_err = np.array([abs(m.omega_n_rad_s / omega - 1) for m in inside])
        sigma_err = np.array([abs(m.sigma / sigma - 1) for m in inside])
        assert omega_err.mean() <= 0.003 and omega_err.max() <= 0.03, omega_err
        assert sigma_err.mean() <= 0.01, sigma_err
        assert all(m.zeta > 0 and math.isfinite(m.zeta) for m in inside)
