"""The one-axis graph in process (seed 000 Sec. IV-B): after a payload event the retuned IRC
tracks the truth-tuned loop better than the stale tuning, in 5 of 5 noise seeds at 60 dB, and
every accepted tuning is stable on the true plant."""
import dataclasses

import numpy as np
import pytest

from nanopos_bringup.pipeline import run_pipeline, run_stale, run_truth_tuned
from nanopos_bringup.scenario import load_scenario
from nanopos_controller.metrics import ise
from nanopos_controller.stability import check_plant_loop
from nanopos_plant.rig_settings import rig_settings

pytestmark = pytest.mark.slow


def _with_seed(scenario, namespace, seed):
    rig = rig_settings({**scenario.rigs[namespace].values, "seed": seed})
    return dataclasses.replace(scenario, rigs={namespace: rig})


@pytest.mark.parametrize("name, namespace", [("payload_up", "/x"), ("payload_down", "/y")])
@pytest.mark.parametrize("seed", range(5))
def test_retuning_beats_the_stale_tuning(name, namespace, seed):
    scenario = _with_seed(load_scenario(name), namespace, seed)
    rig = scenario.rigs[namespace]
    retuned, truth, stale = (run(scenario, namespace) for run in
                             (run_pipeline, run_truth_tuned, run_stale))
    event = int(round(rig.events[0].time_s / rig.sample_time_s))
    t_s = rig.sample_time_s
    ise_retuned = ise(retuned.sensor_v[event:] - truth.sensor_v[event:], t_s)
    ise_stale = ise(stale.sensor_v[event:] - truth.sensor_v[event:], t_s)
    assert ise_retuned < ise_stale
    assert np.max(np.abs(retuned.sensor_v)) < 0.3          # bounded: no unstable stretch
    accepted = [(block, d) for block, d in retuned.tunings if d.accepted]
    assert any(block * rig.block_size > event for block, _ in accepted)
    for block, decision in accepted:
        plant = [c.plant for c in retuned.plant_changes
                 if c.first_sample <= (block + 1) * rig.block_size][-1]
        verdict = check_plant_loop("irc", np.array(decision.values), plant, rig.daq,
                                   sample_time_s=t_s, min_modulus_margin=1e-6)
        assert verdict.stable, (block, verdict.reason)
