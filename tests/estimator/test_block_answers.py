"""Block-level rules of the estimator node: re-initiation on gaps, mode changes, malformed
blocks and non-finite samples; nothing non-finite is ever reported as converged."""
import numpy as np
import pytest

from nanopos_estimator.block_answers import BlockEstimator
from nanopos_plant.daq import Converter, DaqChain
from nanopos_plant.presets import load_plant
from nanopos_plant.reference import Step
from nanopos_rig.sample_loop import SampleLoop

T_S = 1 / 30000


def _blocks(n_blocks=60, size=30, seed=0):
    loop = SampleLoop(load_plant("seed000_x"), DaqChain(dac=Converter(0), adc=Converter(0),
                                                       sensor_noise_std_v=1e-4),
                      T_S, Step(0.2, start_s=0.001), seed=seed)
    return [loop.run_block(size) for _ in range(n_blocks)]


def _feed(estimator, block, **changes):
    values = dict(block=block.index, first_sample=block.first_sample, sample_time_s=T_S,
                  mode=block.mode, actuator_v=block.actuator_v, sensor_v=block.sensor_v)
    values.update(changes)
    return estimator.answer(**values)


def test_one_answer_per_block_and_estimates_on_a_step():
    estimator = BlockEstimator("algebraic", {})
    answers = [_feed(estimator, b) for b in _blocks()]
    assert [a.block for a in answers] == list(range(60))
    converged = [a for a in answers if a.converged]
    assert converged
    true_omega = load_plant("seed000_x").modes[0].omega_n_rad_s
    assert all(abs(a.omega_n_rad_s / true_omega - 1) < 0.03 for a in converged)


def test_gap_in_first_sample_reinitiates_and_says_why():
    estimator = BlockEstimator("algebraic", {})
    blocks = _blocks(10)
    for b in blocks[:5]:
        _feed(estimator, b)
    answer = _feed(estimator, blocks[6])          # block 5 lost
    assert answer.gap and "gap in first_sample: expected 150, got 180" in answer.reason
    assert estimator.counts["gaps"] == 1


def test_mode_change_reinitiates():
    estimator = BlockEstimator("algebraic", {})
    blocks = _blocks(4)
    _feed(estimator, blocks[0])
    answer = _feed(estimator, blocks[1], mode=1)
    assert "mode changed from 0 to 1" in answer.reason and not answer.converged


@pytest.mark.parametrize("actuator_v, sensor_v", [(np.zeros(30), np.zeros(29)),
                                                  (np.zeros(0), np.zeros(0))])
def test_malformed_block_reinitiates(actuator_v, sensor_v):
    estimator = BlockEstimator("algebraic", {})
    answer = _feed(estimator, _blocks(1)[0], actuator_v=actuator_v, sensor_v=sensor_v)
    assert not answer.converged and "actuator and" in answer.reason
    assert estimator.counts["bad_blocks"] == 1


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_non_finite_samples_never_converge(bad):
    estimator = BlockEstimator("algebraic", {})
    answers = []
    for b in _blocks(40):
        y = b.sensor_v.copy()
        y[::7] = bad
        answers.append(_feed(estimator, b, sensor_v=y))
    assert not any(a.converged for a in answers)
    assert any(a.reason for a in answers)


def test_reset_is_reported_once():
    estimator = BlockEstimator("algebraic", {})
    blocks = _blocks(3)
    _feed(estimator, blocks[0])
    estimator.reset("reset requested")
    first = _feed(estimator, blocks[1])
    second = _feed(estimator, blocks[2])
    assert first.reason == "reset requested" and second.reason == ""
    assert first.restarts >= 1


def test_saturated_adc_gives_no_wrong_estimate():
    """A step that drives the ADC into its range limit: the clipped response is not a linear
    system's, and no estimate more than 3 % off may be accepted from it."""
    loop = SampleLoop(load_plant("seed000_x"), DaqChain(dac=Converter(0),
                                                       adc=Converter(0, -0.12, 0.12),
                                                       sensor_noise_std_v=1e-4),
                      T_S, Step(0.2, start_s=0.001), seed=2)
    estimator = BlockEstimator("algebraic", {})
    answers = [_feed(estimator, loop.run_block(30)) for _ in range(100)]
    true_omega = load_plant("seed000_x").modes[0].omega_n_rad_s
    accepted = [a for a in answers if a.converged]
    assert all(abs(a.omega_n_rad_s / true_omega - 1) <= 0.03 for a in accepted), accepted
