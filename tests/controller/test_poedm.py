"""POEDM mode logic (seed 001 Algorithm 1): minimum times, the error-band observer, completion
of the identification by agreeing estimates or by the VFF forgetting factor."""
import math

import numpy as np
import pytest

from nanopos_controller.poedm import (CLOSED_LOOP, OPEN_LOOP_IDENTIFICATION, Poedm,
                                      PoedmSettings)
from nanopos_controller.supervisor_settings import supervisor_settings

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


def test_vff_forgetting_factor_completes_identification():
    poedm = _error_band(min_closed_loop_s=0.0, min_identification_s=0.0, lambda_min=0.98)
    _run_closed(poedm, 0.1, 1)
    poedm.observe_estimate(False, math.nan, forgetting_factor=0.985, has_forgetting=True)
    assert poedm.decide(0.01).mode == OPEN_LOOP_IDENTIFICATION    # 0.985 < (1 + 0.98)/2
    poedm.observe_estimate(False, math.nan, forgetting_factor=0.995, has_forgetting=True)
    assert poedm.decide(0.02).mode == CLOSED_LOOP


@pytest.mark.parametrize("values, key", [
    ({"error_range_index": 0.9}, "error_range_index"), ({"observer_weight": 0.0}, "observer_weight"),
    ({"min_closed_loop_s": -1.0}, "min_closed_loop_s"), ({"lambda_min": 1.0}, "lambda_min"),
    ({"min_estimates": 0}, "min_estimates"), ({"closed_loop_observer": "psychic"},
                                              "closed_loop_observer"),
    ({"wait_for_estimate": "yes"}, "wait_for_estimate"), ({"gain": 1.0}, "gain"),
    ({"identification_std_v": float("nan")}, "identification_std_v"),
    ({"error_growth_limit": 0.5}, "error_growth_limit"),
])
def test_bad_supervisor_parameters(values, key):
    with pytest.raises(ValueError) as err:
        supervisor_settings(values)
    assert key in str(err.value) and "\n" not in str(err.value)
