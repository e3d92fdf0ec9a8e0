"""The one-axis graph in process (seed 000 Sec. IV-B): after a payload event the retuned IRC
tracks the truth-tuned loop better than the stale tuning, in 5 of 5 noise seeds at 60 dB, and
every accepted tuning is stable on the true plant."""
import dataclasses

import numpy as np
import pytest

from nanopos_bringup.pipeline import run_pipeline, run_stale, run_truth_tuned
from nanopos_bringup.scenario import load_scenario
from nanopos_controller import pi2_law as cpi2
from nanopos_controller.metrics import ise
from nanopos_controller.stability import check_plant_loop
from nanopos_rig.rig_settings import rig_settings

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


def _with_rig(scenario, namespace, **values):
    """``scenario`` with rig parameters of axis ``namespace`` replaced (tuning by name)."""
    rig = scenario.rigs[namespace]
    tuning = dict(zip(rig.tuning_names, rig.tuning_values))
    tuning.update({k: values.pop(k) for k in list(values) if k in tuning})
    changed = rig_settings({**rig.values, **values, "tuning_values": list(tuning.values())})
    return dataclasses.replace(scenario, rigs={namespace: changed})


def test_pi2_windup_scenario_recovers_from_every_saturation():
    """Seed 003, Fig. 7 in the graph: at 0.8 of the peak voltage the DAC saturates at each tip;
    with the conditional integrators the error after each saturation stays below 25 nm and
    settles to 10 nm within 4 ms (the reproduction: 19 nm, 2.7 ms), while the plain PI² winds
    up to several hundred nm. Retunes from the estimates are stable on the true stage."""
    scenario = load_scenario("pi2_windup")
    rig = scenario.rigs["/x"]
    t_s, limit_v = rig.sample_time_s, rig.daq.dac.max_v
    unlimited = run_stale(_with_rig(scenario, "/x", dac_min_v=-15.0, dac_max_v=15.0,
                                    u_min_v=-15.0, u_max_v=15.0), "/x")
    saturating = np.abs(unlimited.actuator_v) > limit_v
    cutoff_rad_s = 2 * np.pi * rig.daq.anti_aliasing_cutoff_hz

    def recovery(run):
        rho = cpi2.filtered_reference(run.reference, cutoff_rad_s, t_s)
        return cpi2.saturation_recovery(rho - run.sensor_v, saturating, t_s, 0.01)

    retuned = run_pipeline(scenario, "/x")
    assert np.max(np.abs(retuned.actuator_v)) == pytest.approx(limit_v, abs=1e-3)
    peaks, settling = recovery(retuned)
    print(f"conditional: peaks {1e3 * peaks} nm, settling {1e3 * settling} ms")
    assert peaks.size >= 2
    assert np.all(peaks < 0.025) and np.all(settling < 0.004)
    plain_peaks, _ = recovery(run_stale(_with_rig(scenario, "/x", conditional=0.0), "/x"))
    print(f"plain PI²: peaks {1e3 * plain_peaks} nm")
    assert np.max(plain_peaks) > 0.4
    accepted = [d for _, d in retuned.tunings if d.accepted]
    assert accepted
    for decision in accepted:
        verdict = check_plant_loop("pi2", np.array(decision.values), rig.plant, rig.daq,
                                   sample_time_s=t_s)
        assert verdict.stable, verdict.reason


@pytest.mark.parametrize("seed", range(5))
def test_poedm_recentres_the_notch_after_the_resonance_moves(seed):
    """Seed 001 Sec. 5 (poedm.yaml, 56 -> 40 Hz at 6 s): the supervisor leaves closed loop
    after the change, the notch is re-centred within 2 Hz of 40 Hz from the identification's
    estimates, and the loop is closed again."""
    import math

    scenario = _with_seed(load_scenario("poedm"), "/x", seed)
    run = run_pipeline(scenario, "/x")
    switches = [(block, d.mode) for block, d in run.modes if d.reason]
    change_block = 6000
    assert switches and switches[0][0] > change_block and switches[0][1] == 1
    assert switches[-1][1] == 0
    accepted = [d for block, d in run.tunings if d.accepted and block > change_block]
    centre_hz = accepted[-1].values[2] / (2 * math.pi)
    assert abs(centre_hz - 40.0) <= 2.0
    error = run.sensor_v - run.reference
    assert np.sqrt(np.mean(error[-5000:] ** 2)) < 0.2       # tracking again, not diverging
