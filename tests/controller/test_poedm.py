"""POEDM mode logic (seed 001 Algorithm 1): minimum times, the error-band observer, completion
of the identification by agreeing estimates or by the VFF forgetting factor, and the tie
between the supervisor's ``lambda_min`` and its tracker's (driven by the real VFF-RLS
tracker on the simulated stage)."""
import math

import numpy as np
import pytest
from seed001_loop import SAMPLE_TIME_S, W40, stage

from nanopos_controller.poedm import (
    CLOSED_LOOP,
    OPEN_LOOP_IDENTIFICATION,
    VFF_LAMBDA_MIN,
    Poedm,
    PoedmSettings,
    block_observations,
    check_identification_threshold,
    identification_threshold,
    observer_weight_for,
)
from nanopos_controller.supervisor_settings import supervisor_settings
from nanopos_estimator.block_answers import BlockEstimator
from nanopos_estimator.rls import VffRlsTracker, make_settings
from nanopos_plant.daq import DaqChain
from nanopos_plant.reference import Triangle
from nanopos_rig.sample_loop import SampleLoop

W = 2 * math.pi * 40.0
R = np.full(10, 0.5)


def _error_band(**settings) -> Poedm:
    """A supervisor watching the closed loop with eq. 11's error band."""
    return Poedm(PoedmSettings(closed_loop_observer="error_band", **settings))


def _run_closed(poedm, error_v, blocks, t0=0.0):
    decisions = []
    for k in range(blocks):
        poedm.observe_block(R, R + error_v)
        decisions.append(poedm.decide(t0 + (k + 1) * 1e-3))
    return decisions


def test_stays_closed_while_tracking_within_the_band():
    poedm = _error_band(min_closed_loop_s=0.01)
    decisions = _run_closed(poedm, 0.01, 200)       # 2 % error < a - 1 = 5 %
    assert all(d.mode == CLOSED_LOOP for d in decisions)


def test_leaves_closed_loop_when_the_error_leaves_the_band_after_t_c0():
    poedm = _error_band(min_closed_loop_s=0.05, identification_std_v=0.3)
    decisions = _run_closed(poedm, 0.1, 100)        # 20 % error
    switch = next(k for k, d in enumerate(decisions) if d.mode == OPEN_LOOP_IDENTIFICATION)
    assert switch == 49                              # at t_c0 = 50 ms, not before
    assert decisions[switch].identification_std_v == 0.3 and "L_c" in decisions[switch].reason


def test_error_growth_ignores_a_steady_lag_and_catches_ringing():
    poedm = Poedm(PoedmSettings(min_closed_loop_s=0.05, error_growth_limit=3.0))
    steady = _run_closed(poedm, 0.04, 200)            # 8 % lag of |r|: the loop's own level
    assert all(d.mode == CLOSED_LOOP for d in steady)
    growing = []
    for k in range(200):
        poedm.observe_block(R, R + 0.04 * 1.05**k)
        growing.append(poedm.decide(0.2 + (k + 1) * 1e-3))
    assert growing[-1].mode == OPEN_LOOP_IDENTIFICATION
    assert "L_c" in next(d.reason for d in growing if d.reason)


def test_an_identification_scheduled_or_requested_leaves_a_loop_that_tracks_well():
    poedm = Poedm(PoedmSettings(min_closed_loop_s=10.0, identification_std_v=0.5,
                                identify_at_s=(0.0405, 0.02)))
    decisions = _run_closed(poedm, 0.01, 60)     # a steady loop, and t_c0 far away
    switches = [k for k, d in enumerate(decisions) if d.reason]
    assert switches == [19]                      # the end of block 19 is t = 20 ms
    assert decisions[19].mode == OPEN_LOOP_IDENTIFICATION
    assert decisions[19].identification_std_v == 0.5
    assert "scheduled at 0.02 s" in decisions[19].reason
    assert not poedm.request_identification()    # identifying already: refused
    poedm._switch(CLOSED_LOOP, 0.06)             # back in closed loop at 60 ms
    # 40.5 ms fell during the identification: it is used up, not deferred
    assert all(d.mode == CLOSED_LOOP for d in _run_closed(poedm, 0.01, 5, t0=0.06))
    assert poedm.request_identification()
    decision = poedm.decide(0.066)
    assert decision.mode == OPEN_LOOP_IDENTIFICATION and "requested" in decision.reason


def test_identify_at_s_reaches_the_supervisor_from_its_parameter():
    settings, _ = supervisor_settings({"identify_at_s": [3.3, 1.0]})
    assert settings.identify_at_s == (3.3, 1.0)
    assert supervisor_settings({})[0].identify_at_s == ()


def test_identification_completes_on_agreeing_estimates_after_t_o0():
    poedm = _error_band(min_closed_loop_s=0.0, min_identification_s=0.05, min_estimates=3,
                        estimate_tolerance=0.02)
    _run_closed(poedm, 0.1, 1)
    assert poedm.mode == OPEN_LOOP_IDENTIFICATION
    t = 1e-3
    for k, omega in enumerate([W * 1.3, W, W * 1.01, W * 0.995]):   # the first is an outlier
        poedm.observe_estimate(True, omega)
        t += 5e-3
        decision = poedm.decide(t)
    assert decision.mode == OPEN_LOOP_IDENTIFICATION   # t_o0 not reached yet
    decision = poedm.decide(0.06)
    assert decision.mode == CLOSED_LOOP and "identification complete" in decision.reason


BLOCK = 100   # 10 ms blocks


def _identification_blocks(seed: int, blocks: int = 20):
    """Block-end ``lambda(k)`` of the real VFF-RLS tracker, as the estimator node runs it
    (``BlockEstimator``, method ``vff_rls``, default settings), in open-loop identification of
    the 40 Hz stage: ``u = r1 + r2`` (1 V, 1 Hz triangle; r2 of 1 V), sensor noise 1 mV."""
    loop = SampleLoop(stage(W40), DaqChain(sensor_noise_std_v=1e-3), SAMPLE_TIME_S,
                      Triangle(1.0, 1.0), seed=seed)
    loop.request_mode(OPEN_LOOP_IDENTIFICATION, 1.0)
    estimator = BlockEstimator("vff_rls", {})
    answers = []
    for _ in range(blocks):
        block = loop.run_block(BLOCK)
        answers.append(estimator.answer(block.index, block.first_sample, SAMPLE_TIME_S,
                                        block.mode, block.actuator_v, block.sensor_v))
    return answers


def _closing_block(poedm: Poedm, answers) -> int | None:
    """Feed the answers to a supervisor in identification; the block after which it closes."""
    poedm.mode, poedm.mode_since_s = OPEN_LOOP_IDENTIFICATION, 0.0
    for k, answer in enumerate(answers):
        poedm.observe_estimate(answer.converged, answer.omega_n_rad_s,
                               answer.forgetting_factor, has_forgetting=True)
        if poedm.decide((k + 1) * BLOCK * SAMPLE_TIME_S).mode == CLOSED_LOOP:
            return k
    return None


def test_default_lambda_min_is_the_trackers():
    tracker = make_settings("vff_rls", SAMPLE_TIME_S).min_forgetting_factor
    assert PoedmSettings().lambda_min == VFF_LAMBDA_MIN == tracker
    assert check_identification_threshold(PoedmSettings().lambda_min, tracker) == \
        pytest.approx(0.995)


@pytest.mark.parametrize("supervisor", [0.98, 0.985, 0.995])
def test_a_pair_that_differs_is_refused_in_one_line(supervisor):
    with pytest.raises(ValueError) as err:
        check_identification_threshold(supervisor, 0.99)
    assert "lambda_min" in str(err.value) and "\n" not in str(err.value)
    if supervisor == 0.98:
        assert "every lambda(k) passes" in str(err.value)
    with pytest.raises(ValueError):
        Poedm(PoedmSettings(lambda_min=supervisor), estimator_lambda_min=0.99)


def test_the_old_default_pair_ended_identification_at_t_o0_whatever_the_fit():
    """The defect, measured with the real tracker: with the supervisor's old 0.98 against the
    tracker's 0.99, L_o0 = 0.99 is the floor of lambda(k), so every block passes and the
    identification ends at t_o0 (50 ms here) in every seed, while the fit has no estimate."""
    old = PoedmSettings(closed_loop_observer="error_band", min_identification_s=0.05,
                        lambda_min=0.98)
    tracker_floor = VffRlsTracker(SAMPLE_TIME_S).settings.min_forgetting_factor
    assert identification_threshold(old.lambda_min) <= tracker_floor
    for seed in range(5):
        answers = _identification_blocks(seed)
        assert all(a.forgetting_factor > identification_threshold(old.lambda_min)
                   for a in answers)
        assert _closing_block(Poedm(old), answers) == 4          # the block that ends at t_o0
        assert not any(a.converged for a in answers[:5])


def test_the_tied_threshold_follows_the_real_forgetting_factor():
    """With the pair tied, the supervisor closes at the first block after t_o0 whose
    lambda(k) is above (1 + lambda_min)/2, and in some seeds that is later than t_o0: the
    test now decides (lambda(k) sits near lambda_min whenever |e(k)| is above its mean)."""
    floor = VffRlsTracker(SAMPLE_TIME_S).settings.min_forgetting_factor
    settings = PoedmSettings(closed_loop_observer="error_band", min_identification_s=0.05)
    threshold = check_identification_threshold(settings.lambda_min, floor)
    closing = []
    for seed in range(5):
        answers = _identification_blocks(seed)
        lambdas = [a.forgetting_factor for a in answers]
        assert all(floor < lam <= 1.0 for lam in lambdas)
        expected = next(k for k in range(4, len(lambdas)) if lambdas[k] > threshold)
        closing.append(_closing_block(Poedm(settings, estimator_lambda_min=floor), answers))
        assert closing[-1] == expected
    assert max(closing) > 4


def test_vff_forgetting_factor_completes_identification():
    poedm = _error_band(min_closed_loop_s=0.0, min_identification_s=0.0)
    _run_closed(poedm, 0.1, 1)
    poedm.observe_estimate(False, math.nan, forgetting_factor=0.993, has_forgetting=True)
    assert poedm.decide(0.01).mode == OPEN_LOOP_IDENTIFICATION    # 0.993 < (1 + 0.99)/2
    poedm.observe_estimate(False, math.nan, forgetting_factor=0.997, has_forgetting=True)
    assert poedm.decide(0.02).mode == CLOSED_LOOP


def test_observer_weight_for_a_memory():
    assert observer_weight_for(1e-3, 0.0195) == pytest.approx(0.05, rel=0.01)
    assert observer_weight_for(1e-2, 0.0195) == pytest.approx(0.40, rel=0.01)
    with pytest.raises(ValueError):
        observer_weight_for(0.0, 0.02)


@pytest.mark.parametrize("values, key", [
    ({"error_range_index": 0.9}, "error_range_index"),
    ({"observer_weight": 0.0}, "observer_weight"),
    ({"min_closed_loop_s": -1.0}, "min_closed_loop_s"), ({"lambda_min": 1.0}, "lambda_min"),
    ({"min_estimates": 0}, "min_estimates"), ({"closed_loop_observer": "psychic"},
                                              "closed_loop_observer"),
    ({"wait_for_estimate": "yes"}, "wait_for_estimate"), ({"gain": 1.0}, "gain"),
    ({"identification_std_v": float("nan")}, "identification_std_v"),
    ({"error_growth_limit": 0.5}, "error_growth_limit"),
    ({"identify_at_s": [1.0, -0.5]}, "identify_at_s"),
])
def test_bad_supervisor_parameters(values, key):
    with pytest.raises(ValueError) as err:
        supervisor_settings(values)
    assert key in str(err.value) and "\n" not in str(err.value)


@pytest.mark.parametrize("n", [1, 7, 8, 9, 15, 16, 30, 31, 127, 128, 129, 300, 1000, 5001])
def test_block_observations_equal_numpy_means_bit_for_bit(n):
    """The compiled observations are numpy's ``mean`` (its pairwise summation) exactly, so the
    observers, the mode switches and the recordings are the same as with numpy."""
    rng = np.random.default_rng(n)
    for _ in range(30):
        reference = rng.standard_normal(n) * 10.0 ** rng.uniform(-4, 2, n)
        sensor_v = reference + rng.standard_normal(n) * 10.0 ** rng.uniform(-6, 0, n)
        error = sensor_v - reference
        assert block_observations(reference, sensor_v) == (
            np.mean(np.abs(error)), np.mean(np.abs(reference)), np.sqrt(np.mean(error * error)))


def test_block_observations_of_an_empty_block_are_nan():
    assert all(math.isnan(v) for v in block_observations(np.zeros(0), np.zeros(0)))
