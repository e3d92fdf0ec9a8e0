"""PI + positive position feedback (seed 001, Fig. 1a): the discrete filter, the inner loop's
stability limit, damping, anti-windup, the rig's loop and the ``ppf`` retuning decision. The law
contract (kernel = linear model, default tuning, sample time, bumpless) is ``test_laws.py``."""
import math

import numpy as np
import pytest
from seed001_loop import SAMPLE_TIME_S, W40, W56, stage, steady_amplitude

from nanopos_controller import ppf
from nanopos_controller.retune import EstimateBounds, RigContext, decide
from nanopos_controller.stability import check_plant_loop
from nanopos_plant.daq import DaqChain
from nanopos_plant.reference import Triangle
from nanopos_rig.sample_loop import SampleLoop

DESIGN = ppf.SEED001_DESIGN
RIG = RigContext(sample_time_s=SAMPLE_TIME_S)
BOUNDS = EstimateBounds(min_frequency_hz=10.0)


def _params(design=DESIGN, omega_rad_s=W56, **kwargs):
    return design.params(omega_rad_s, omega_rad_s, sample_time_s=SAMPLE_TIME_S, **kwargs)


def test_discrete_filter_is_the_continuous_one_at_dc_and_at_its_frequency():
    zeta = 0.3
    b0, b1, b2, a1, a2 = ppf.ppf_coefficients(W56, zeta, SAMPLE_TIME_S)

    def response(omega):
        z = np.exp(-1j * omega * SAMPLE_TIME_S)
        return (b0 + b1 * z + b2 * z * z) / (1.0 + a1 * z + a2 * z * z)

    assert response(0.0) == pytest.approx(1.0, abs=1e-12)
    # prewarped: F(j omega_f) = 1 / (2 j zeta) exactly
    assert response(W56) == pytest.approx(1.0 / (2j * zeta), abs=1e-12)


@pytest.mark.parametrize("gain", [1.0, 4.0])
def test_the_inner_loop_is_stable_below_the_inverse_static_gain(gain):
    """Positive feedback through F around eq. 1: stable iff gamma G(0) < 1, whatever omega_f
    and zeta_f (here 40 Hz against the 56 Hz mode)."""
    for ratio, stable in ((0.97, True), (1.03, False)):
        params = ppf.ppf_params(40.0, ppf_zeta=0.5, ppf_gain=ratio / gain, k_p=0.0, k_i=0.0,
                                sample_time_s=SAMPLE_TIME_S)
        verdict = check_plant_loop("ppf", params, stage(W56, gain), DaqChain(),
                                   sample_time_s=SAMPLE_TIME_S, min_modulus_margin=0.0)
        assert verdict.stable is stable, verdict.reason


@pytest.mark.parametrize("kwargs, name", [
    (dict(filter_hz=6000.0), "ppf_omega_rad_s"), (dict(ppf_zeta=-0.1), "ppf_zeta"),
    (dict(ppf_gain=-1.0), "ppf_gain"), (dict(k_i=math.inf), "k_i"),
    (dict(u_min_v=2.0, u_max_v=1.0), "u_min_v"),
])
def test_ppf_params_refuse_invalid_values(kwargs, name):
    values = dict(filter_hz=56.0, ppf_zeta=0.5, ppf_gain=0.5, k_p=0.1, k_i=20.0,
                  sample_time_s=SAMPLE_TIME_S)
    values.update(kwargs)
    with pytest.raises(ValueError, match=name):
        ppf.ppf_params(values.pop("filter_hz"), **values)


def test_design_rule_scales_gamma_with_the_inverse_static_gain():
    values = dict(zip(ppf.PARAM_NAMES, DESIGN.params(W40, 2.0 * W40,
                                                     sample_time_s=SAMPLE_TIME_S)))
    assert values["ppf_gain"] == pytest.approx(DESIGN.gain_ratio / 4.0)
    assert values["ppf_omega_rad_s"] == pytest.approx(DESIGN.frequency_ratio * W40)


def test_rig_tracks_a_triangle_on_the_seed001stage():
    loop = SampleLoop(stage(W56), DaqChain(), SAMPLE_TIME_S, Triangle(1.0, 1.0), scheme="ppf",
                      tuning=_params())
    block = loop.run_block(30000)  # 3 s
    late = slice(10000, None)
    sensor, reference = block.sensor_v[late], block.reference[late]
    error = min(np.max(np.abs(sensor[400:] - reference[400 - k:reference.size - k]))
                for k in range(401))
    print(f"largest error after the best delay {error:.4f} V of 2 V")
    assert error < 0.04  # 2 % of the range (the paper's PPF: 5.5 % at 1 Hz)


def test_ppf_damps_the_resonance():
    """The same slow PI with and without the positive position feedback: the closed loop's
    response near f1 peaks without it and is flattened with it."""
    gains = dict(k_p=0.0, k_i=5.0, sample_time_s=SAMPLE_TIME_S)
    damped = ppf.ppf_params(56.0, ppf_zeta=DESIGN.ppf_zeta, ppf_gain=DESIGN.gain_ratio, **gains)
    undamped = ppf.ppf_params(56.0, ppf_zeta=DESIGN.ppf_zeta, ppf_gain=0.0, **gains)
    for frequency_hz in (53.0, 56.0, 59.0):
        peaked = steady_amplitude("ppf", undamped, frequency_hz) / 0.1
        flat = steady_amplitude("ppf", damped, frequency_hz) / 0.1
        print(f"{frequency_hz} Hz: |y/r| {peaked:.3f} without PPF, {flat:.3f} with it")
        assert flat < 0.3 * peaked
    assert steady_amplitude("ppf", undamped, 56.0) / 0.1 > 1.0


def test_anti_windup_holds_the_integral_and_leaves_saturation_soon():
    params = _params(u_min_v=-0.3, u_max_v=0.3)
    state = np.zeros(ppf.STATE_SIZE)
    for _ in range(5000):  # the stage stuck at 0 while 0.2 V is asked for
        u = ppf.step(params, state, 0.2, 0.0)
    # the integral stops within one increment of the limit (unchecked: k_i times 0.1 V s)
    assert 0.3 - DESIGN.k_i * SAMPLE_TIME_S * 0.2 - 1e-12 <= u <= 0.3
    assert DESIGN.k_p * 0.2 + DESIGN.k_i * state[0] <= 0.3
    outputs = np.array([ppf.step(params, state, 0.0, 0.1) for _ in range(1000)])
    assert np.argmax(outputs < u - 0.01) < 300  # within 30 ms of the error reversing


def test_the_fixed_ppf_survives_the_change_to_40_hz():
    verdict = check_plant_loop("ppf", _params(), stage(W40), DaqChain(),
                               sample_time_s=SAMPLE_TIME_S)
    assert verdict.stable, verdict.reason


def test_ppf_decide_tunes_the_filter_to_the_estimate():
    decision = decide("ppf", W40, 0.01, W40, rig=RIG, bounds=BOUNDS)
    assert decision.accepted and decision.modulus_margin >= 0.1
    values = dict(zip(decision.names, decision.values))
    assert values["ppf_omega_rad_s"] == pytest.approx(W40)
    assert values["ppf_gain"] == pytest.approx(DESIGN.gain_ratio)
    refused = decide("ppf", math.nan, 0.01, W40, rig=RIG, bounds=BOUNDS)
    assert not refused.accepted and "not finite" in refused.reason
