"""payload_up end to end in lockstep: rig, estimator, controller and recorder as processes. The
recording equals the in-process pipeline sample for sample, and the summary shows the retuned
loop closer to the truth-tuned one than before the retune."""
import os

import numpy as np
import pytest

from nanopos_bringup.bag import BagReader
from nanopos_bringup.launch import launch
from nanopos_bringup.pipeline import run_pipeline
from nanopos_bringup.scenario import load_scenario

pytestmark = [pytest.mark.graph, pytest.mark.timeout(240)]


def test_payload_up_lockstep_recording_equals_the_pipeline(tmp_path):
    scenario = load_scenario("payload_up").with_duration(0.2)
    summary = launch(scenario, run_dir=tmp_path / "run", domain_id=60 + os.getpid() % 20,
                     out=None)
    assert summary.ok, summary.format()
    axis = summary.axes["/x"]
    expected = run_pipeline(scenario, "/x")
    np.testing.assert_array_equal(axis.sensor_v, expected.sensor_v)
    recorded = [(m.block, m.accepted, tuple(m.values)) for _, _, _, m in
                BagReader(summary.bag_dir).messages(["/x/tuning"])]
    pipeline = [(b, d.accepted, tuple(d.values)) for b, d in expected.tunings]
    assert recorded == pipeline
    converged = [m.block for _, _, _, m in BagReader(summary.bag_dir).messages(["/x/estimate"])
                 if m.converged]
    assert converged == [a.block for a in expected.answers if a.converged]
    windows = {w: r for w, _, _, r in axis.versus_truth}
    assert windows["after the retune"] < windows["after it, before the retune"]
    assert "y against the truth-tuned loop" in summary.format()
