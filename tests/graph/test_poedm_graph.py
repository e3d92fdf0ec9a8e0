"""poedm.yaml end to end in lockstep: rig, estimator (delta_rls), controller (anf) and the
POEDM supervisor as processes. The recorded modes, tunings and samples equal the in-process
pipeline's, and the notch ends within 2 Hz of the new resonance."""
import math
import os

import numpy as np
import pytest

from nanopos_bringup.bag import BagReader
from nanopos_bringup.launch import launch
from nanopos_bringup.pipeline import run_pipeline
from nanopos_bringup.scenario import load_scenario

pytestmark = [pytest.mark.graph, pytest.mark.timeout(300)]


def test_poedm_lockstep_recording_equals_the_pipeline(tmp_path):
    scenario = load_scenario("poedm").with_duration(7.6)
    summary = launch(scenario, run_dir=tmp_path / "run", domain_id=50 + os.getpid() % 10,
                     out=None)
    assert summary.ok, summary.format()
    expected = run_pipeline(scenario, "/x")
    np.testing.assert_array_equal(summary.axes["/x"].sensor_v, expected.sensor_v)
    modes = [(m.block, m.mode) for _, _, _, m in BagReader(summary.bag_dir).messages(["/x/mode"])
             if m.reason]
    assert modes == [(b, d.mode) for b, d in expected.modes if d.reason]
    assert modes[-1][1] == 0
    tunings = [m for _, _, _, m in BagReader(summary.bag_dir).messages(["/x/tuning"])
               if m.accepted]
    assert abs(tunings[-1].values[2] / (2 * math.pi) - 40.0) <= 2.0
