"""Retuning the conditional-integrator PI² of seed 003 from an estimate: the ``pi2`` rule
(k_p*, k_i* and the eq. 14 optimum for the rig's filters), its refusals, and the linear model
of the kernel that the stability check closes around the predicted stage (that the kernel is
its linear model is ``test_laws.py``)."""
import dataclasses
import math

import numpy as np
import pytest

from nanopos_controller import pi2_analysis, pi2_law, stability
from nanopos_controller.controller_settings import controller_settings
from nanopos_controller.pi2_law import pi2_loop_for
from nanopos_controller.retune import RULES, RigContext, decide
from nanopos_plant.chain import discretise_chain
from nanopos_plant.daq import Converter, DaqChain
from nanopos_plant.presets import load_plant
from nanopos_plant.reference import Triangle
from nanopos_rig.sample_loop import SampleLoop

SAMPLE_TIME_S = 20e-6  # seed 003, Sec. 2.2
CUTOFF_HZ = 849.8  # the Sec. 4.4 optimum (docs/pi2.md)
STAGE = load_plant("seed003_stage")  # Table 1 with a 1 V/µm sensor: sigma**2 = beta0
MODE = STAGE.modes[0]
ESTIMATE = (MODE.omega_n_rad_s, MODE.zeta, MODE.sigma)
K_I_STAR = pi2_analysis.integral_gain_limit(MODE.zeta, MODE.omega_n_rad_s, MODE.sigma**2)  # eq. 13
RIG = RigContext(sample_time_s=SAMPLE_TIME_S, dac_min_v=-8.2086, dac_max_v=8.2086,
                 reconstruction_cutoff_hz=CUTOFF_HZ, anti_aliasing_cutoff_hz=CUTOFF_HZ)
P = {name: i for i, name in enumerate(pi2_law.PARAM_NAMES)}


def _with_filters(cutoff_hz):
    return dataclasses.replace(RIG, reconstruction_cutoff_hz=cutoff_hz,
                               anti_aliasing_cutoff_hz=cutoff_hz)


# --- the rule --------------------------------------------------------------------------------

def test_true_parameters_give_the_papers_tuning_and_are_accepted():
    decision = decide("pi2", *ESTIMATE, rig=RIG)
    assert decision.accepted, decision.reason
    assert decision.names == pi2_law.PARAM_NAMES
    values = np.array(decision.values)
    assert np.all(np.isfinite(values))
    assert values[P["k_p"]] == pytest.approx(0.1, rel=1e-9)  # Sec. 4.4
    assert values[P["k_ii"]] == pytest.approx(5.7e6, rel=1e-3)  # Sec. 4.4, Fig. 3
    assert values[P["k_i"]] / K_I_STAR == pytest.approx(7.57, abs=0.01)  # eq. 14 argmin
    assert values[P["reconstruction_cutoff_rad_s"]] == pytest.approx(2 * math.pi * CUTOFF_HZ)
    assert values[P["anti_aliasing_cutoff_rad_s"]] == pytest.approx(2 * math.pi * CUTOFF_HZ)
    assert (values[P["u_min_v"]], values[P["u_max_v"]]) == (RIG.dac_min_v, RIG.dac_max_v)
    assert values[P["sample_time_s"]] == SAMPLE_TIME_S
    assert values[P["beta_k_v"]] == RIG.beta_k_v
    assert values[P["conditional"]] == values[P["feedforward"]] == 1.0
    assert values[P["k_d_initial"]] == pytest.approx(MODE.sigma**2 / MODE.omega_n_rad_s**2)
    assert decision.modulus_margin == pytest.approx(0.384, abs=0.005)


@pytest.mark.parametrize("cutoff_hz, margin_ratio", [(200.0, 5.04), (CUTOFF_HZ, 14.80),
                                                    (1200.0, 11.71)])
def test_k_i_is_the_eq_14_argmin_over_the_integral_margin(cutoff_hz, margin_ratio):
    """The rule's coarse margin scan finds the margin ``pi2_analysis.integral_gain_margin``
    finds, so its ``k_i`` is the Sec. 4.4 argmin of eq. (14) over ``(0, margin]``."""
    loop = pi2_loop_for(*ESTIMATE, cutoff_hz=cutoff_hz, sample_time_s=SAMPLE_TIME_S)
    margin = pi2_analysis.integral_gain_margin(dataclasses.replace(loop, k_i=K_I_STAR, k_ii=0.0))
    assert margin / K_I_STAR == pytest.approx(margin_ratio, abs=0.01)
    expected = pi2_analysis.optimal_integral_gain(
        loop, k_i_max=margin, frequency_hz=pi2_analysis.objective_frequencies_hz(25e3))
    assert loop.k_i == pytest.approx(expected, rel=1e-6)


@pytest.mark.parametrize("zeta", [0.007, 0.0139, 0.028])
@pytest.mark.parametrize("frequency_hz", [600.0, 781.0, 1000.0])
def test_estimates_around_the_stage_keep_their_margin(frequency_hz, zeta):
    """Retuned for the estimate, the loop keeps a margin like the nominal one (0.384) when
    f1 moves under fixed filters or zeta is off by a factor of two: k_ii follows the filters."""
    omega = 2 * math.pi * frequency_hz
    sigma = MODE.sigma * omega / MODE.omega_n_rad_s  # the same static gain
    decision = decide("pi2", omega, zeta, sigma, rig=RIG)
    assert decision.accepted and decision.modulus_margin > 0.3, decision.reason


def test_a_rig_without_filters_gets_the_sec_4_4_cutoff():
    params = RULES["pi2"](*ESTIMATE, RigContext(sample_time_s=SAMPLE_TIME_S))
    assert params[P["reconstruction_cutoff_rad_s"]] / (2 * math.pi) == pytest.approx(849.8,
                                                                                      abs=0.1)
    assert params[P["anti_aliasing_cutoff_rad_s"]] == params[P["reconstruction_cutoff_rad_s"]]


def test_settings_carry_beta_k_to_the_tuning():
    settings = controller_settings({"scheme": "pi2", "beta_k_v": 0.5, "sample_rate_hz": 50e3,
                                    "reconstruction_cutoff_hz": CUTOFF_HZ,
                                    "anti_aliasing_cutoff_hz": CUTOFF_HZ})
    decision = settings.configure().answer(*ESTIMATE, 0.0)
    assert decision.accepted and decision.values[P["beta_k_v"]] == 0.5
    with pytest.raises(ValueError, match="beta_k_v"):
        controller_settings({"beta_k_v": 0.0})


# --- refusals --------------------------------------------------------------------------------

@pytest.mark.parametrize("omega, zeta, sigma, why", [
    (math.nan, MODE.zeta, MODE.sigma, "not finite"),
    (MODE.omega_n_rad_s, math.inf, MODE.sigma, "not finite"),
    (MODE.omega_n_rad_s, MODE.zeta, math.nan, "not finite"),
    (2 * math.pi * 20.0, MODE.zeta, MODE.sigma, "f1"),
    (MODE.omega_n_rad_s, 0.6, MODE.sigma, "zeta"),
    (MODE.omega_n_rad_s, MODE.zeta, -MODE.sigma, "sigma"),
])
def test_invalid_estimates_are_refused(omega, zeta, sigma, why):
    decision = decide("pi2", omega, zeta, sigma, rig=RIG)
    assert not decision.accepted and why in decision.reason and not decision.values


def test_unequal_filters_are_refused_with_a_reason():
    rig = dataclasses.replace(RIG, anti_aliasing_cutoff_hz=2 * CUTOFF_HZ)
    decision = decide("pi2", *ESTIMATE, rig=rig)
    assert not decision.accepted and "equal" in decision.reason


def test_the_tuning_on_a_rig_without_filters_is_refused_as_unstable():
    """Without the filters' damping, k_i = 7.57 k_i* is far past the I-loop limit k_i*."""
    decision = decide("pi2", *ESTIMATE, rig=RigContext(sample_time_s=SAMPLE_TIME_S))
    assert not decision.accepted and "unstable" in decision.reason
    assert decision.values  # the refused tuning is reported


@pytest.mark.parametrize("cutoff_hz", [400.0, 200.0, 100.0])
def test_filters_far_too_slow_for_the_tuning_are_refused_as_unstable(cutoff_hz):
    params = RULES["pi2"](*ESTIMATE, RIG)
    verdict = stability.check_closed_loop("pi2", params, *ESTIMATE, sample_time_s=SAMPLE_TIME_S,
                                          reconstruction_cutoff_hz=cutoff_hz,
                                          anti_aliasing_cutoff_hz=cutoff_hz)
    assert not verdict.stable and "unstable" in verdict.reason


def test_filters_far_above_the_mode_are_refused():
    """At 1.5 kHz the filters no longer damp the mode; k_ii, tied to them, leaves too little
    margin (0.05); at 2 kHz no k_i is stable at all."""
    short = decide("pi2", *ESTIMATE, rig=_with_filters(1500.0))
    assert not short.accepted and "modulus margin" in short.reason
    none = decide("pi2", *ESTIMATE, rig=_with_filters(2000.0))
    assert not none.accepted and "no tuning" in none.reason


# --- the linear model ------------------------------------------------------------------------

def _exact(**changes):
    """The Table 1 tuning with limits it never reaches and ``K_d`` held."""
    loop = dataclasses.replace(pi2_loop_for(*ESTIMATE, cutoff_hz=CUTOFF_HZ,
                                            sample_time_s=SAMPLE_TIME_S), **changes)
    return pi2_law.params_from_loop(loop, sample_time_s=SAMPLE_TIME_S, u_min_v=-1e6, u_max_v=1e6,
                                 beta_k_v=1e6, estimate_k_d=False)


def test_prediction_is_the_rig_loop():
    """With ideal, unsaturated converters the rig runs the loop the check predicts."""
    daq = DaqChain(dac=Converter(0, -1e3, 1e3), adc=Converter(0, -1e3, 1e3),
                   reconstruction_cutoff_hz=CUTOFF_HZ, anti_aliasing_cutoff_hz=CUTOFF_HZ)
    params = _exact()
    n = 5000  # 0.1 s: half a 5 Hz triangle's flank and its tip
    reference = Triangle(1.0, 5.0)
    block = SampleLoop(STAGE, daq, SAMPLE_TIME_S, reference, scheme="pi2",
                       tuning=params).run_block(n)
    chain = discretise_chain(STAGE, daq, SAMPLE_TIME_S)
    a_c, b_c, c_c, d_c = pi2_law.linear_model(params, SAMPLE_TIME_S)
    x, xc = np.zeros(chain.a.shape[0]), np.zeros(a_c.shape[0])
    predicted = np.empty(n)
    for k, r in enumerate(reference.evaluate(np.arange(n) * SAMPLE_TIME_S)):
        inputs = np.array([r, chain.c @ x])
        predicted[k] = c_c @ xc + d_c @ inputs
        x, xc = chain.a @ x + chain.b_u * predicted[k], a_c @ xc + b_c @ inputs
    np.testing.assert_allclose(block.actuator_v, predicted, rtol=0.0, atol=1e-9)


@pytest.mark.parametrize("change, words", [
    ({"u_min_v": 2e6}, "u_min_v < u_max_v"),
    ({"anti_aliasing_cutoff_rad_s": 0.0}, "anti_aliasing_cutoff_rad_s"),
    ({"amplifier_gain": 0.0}, "amplifier_gain"),
])
def test_linear_model_refuses_a_tuning_it_cannot_model(change, words):
    params = _exact()
    for name, value in change.items():
        params[P[name]] = value
    with pytest.raises(ValueError, match=words):
        pi2_law.linear_model(params, SAMPLE_TIME_S)
    verdict = stability.check_closed_loop("pi2", params, *ESTIMATE, sample_time_s=SAMPLE_TIME_S,
                                          reconstruction_cutoff_hz=CUTOFF_HZ,
                                          anti_aliasing_cutoff_hz=CUTOFF_HZ)
    assert not verdict.stable and words in verdict.reason
