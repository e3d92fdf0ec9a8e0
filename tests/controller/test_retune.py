"""Retuning decisions: bounds, non-finite estimates, unstable loops, rate limit, auto_retune."""
import dataclasses
import math

import pytest

from nanopos_controller.controller_settings import controller_settings
from nanopos_controller.retune import EstimateBounds, Retuner, RigContext, decide

W_X = 2 * math.pi * 716.2


def test_nominal_estimate_is_accepted_with_the_irc_gains():
    decision = decide("irc", W_X, 0.011, 3200.0)
    assert decision.accepted and decision.modulus_margin > 0.1
    assert decision.names[:3] == ("k_d", "d", "k_t")
    assert all(math.isfinite(v) for v in decision.values)


@pytest.mark.parametrize("omega, zeta, sigma, why", [
    (float("nan"), 0.011, 3200.0, "not finite"),
    (W_X, float("inf"), 3200.0, "not finite"),
    (2 * math.pi * 20.0, 0.011, 3200.0, "f1"),
    (W_X, 0.6, 3200.0, "zeta"),
    (W_X, 0.011, -3.0, "sigma"),
])
def test_out_of_bounds_estimates_are_refused(omega, zeta, sigma, why):
    decision = decide("irc", omega, zeta, sigma)
    assert not decision.accepted and why in decision.reason and not decision.values


def test_a_loop_without_margin_is_refused():
    """Slow DAQ filters leave eq. 16's loop unstable: refused with the check's reason."""
    rig = RigContext(reconstruction_cutoff_hz=1000.0, anti_aliasing_cutoff_hz=1000.0)
    decision = decide("irc", W_X, 0.011, 3200.0, rig=rig)
    assert not decision.accepted and decision.reason


def test_retuner_rate_limit_and_switch():
    retuner = Retuner("irc", min_retune_interval_s=0.01)
    assert retuner.answer(W_X, 0.011, 3200.0, 0.100).accepted
    limited = retuner.answer(W_X, 0.011, 3200.0, 0.105)
    assert not limited.accepted and "rate limit" in limited.reason
    assert retuner.answer(W_X, 0.011, 3200.0, 0.111).accepted
    off = Retuner("irc", auto_retune=False).answer(W_X, 0.011, 3200.0, 0.0)
    assert not off.accepted and "auto_retune" in off.reason


def test_settings_configure_bounds_and_context():
    settings = controller_settings({"max_frequency_hz": 600.0, "sample_rate_hz": 50000.0})
    retuner = settings.configure()
    assert retuner.rig.sample_time_s == pytest.approx(2e-5)
    assert not retuner.answer(W_X, 0.011, 3200.0, 0.0).accepted


@pytest.mark.parametrize("values, key", [
    ({"scheme": "pid"}, "scheme"), ({"auto_retune": "yes"}, "auto_retune"),
    ({"sample_rate_hz": 0.0}, "sample_rate_hz"), ({"min_zeta": float("nan")}, "min_zeta"),
    ({"min_frequency_hz": 900.0, "max_frequency_hz": 800.0}, "min_frequency_hz"),
    ({"max_zeta": 1.5}, "max_zeta"), ({"min_retune_interval_s": -1.0}, "min_retune_interval_s"),
    ({"anti_aliasing_cutoff_hz": 20000.0}, "anti_aliasing_cutoff_hz"),
    ({"dac_min_v": 5.0, "dac_max_v": -5.0}, "dac_min_v"), ({"gain": 1.0}, "gain"),
])
def test_bad_controller_parameters(values, key):
    with pytest.raises(ValueError) as err:
        controller_settings(values)
    assert key in str(err.value) and "\n" not in str(err.value)


@pytest.mark.parametrize("values, message", [
    ({"max_zeta": 1.0}, "controller parameter max_zeta: must be > 0 and < 1, got 1.0"),
    ({"min_frequency_hz": 900.0, "max_frequency_hz": 800.0},
     "controller parameter min_frequency_hz/max_frequency_hz: must have low < high, "
     "got [900.0, 800.0]"),
    ({"anti_aliasing_cutoff_hz": 20000.0}, "controller parameter anti_aliasing_cutoff_hz: must "
                                           "be below the Nyquist frequency 15000 Hz, got 20000.0"),
])
def test_controller_messages_name_the_key_and_the_value(values, message):
    with pytest.raises(ValueError) as err:
        controller_settings(values)
    assert str(err.value) == message


def test_rig_context_from_rig_parameters():
    assert RigContext.from_rig({}) == RigContext()
    rig = RigContext.from_rig({"sample_rate_hz": 50000, "dac_min_v": -5.0, "dac_max_v": 5.0,
                               "reconstruction_cutoff_hz": 800.0, "block_size": 30})
    assert rig == RigContext(sample_time_s=2e-5, dac_min_v=-5.0, dac_max_v=5.0,
                             reconstruction_cutoff_hz=800.0)
    # the controller's parameters carry the rig's and its own margin and beta_K
    settings = controller_settings({"min_modulus_margin": 0.2, "beta_k_v": 1.5,
                                    "dac_max_v": 8.0})
    assert settings.rig == RigContext(dac_max_v=8.0, min_modulus_margin=0.2, beta_k_v=1.5)


@pytest.mark.parametrize("estimate, reason", [
    ((W_X, 0.011, 3200.0), ""),
    ((float("nan"), 0.011, 3200.0), "estimate refused: omega_n_rad_s = nan is not finite"),
    ((W_X, float("inf"), 3200.0), "estimate refused: zeta = inf is not finite"),
    ((W_X, 0.011, float("-inf")), "estimate refused: sigma = -inf is not finite"),
    ((2 * math.pi * 20.0, 0.011, 3200.0), "estimate refused: f1 = 20.0 Hz outside [50, 5000] Hz"),
    ((2 * math.pi * 6000.0, 0.011, 3200.0),
     "estimate refused: f1 = 6000.0 Hz outside [50, 5000] Hz"),
    ((W_X, 5e-5, 3200.0), "estimate refused: zeta = 5e-05 outside [0.0001, 0.3]"),
    ((W_X, 0.6, 3200.0), "estimate refused: zeta = 0.6 outside [0.0001, 0.3]"),
    ((W_X, 0.011, 0.5), "estimate refused: sigma = 0.5 outside [1, 100000]"),
    ((W_X, 0.011, 2e5), "estimate refused: sigma = 2e+05 outside [1, 100000]"),
])
def test_bounds_object_reports_reason(estimate, reason):
    """Empty for an acceptable estimate, else the reason, naming the value and the bounds."""
    assert EstimateBounds().check(*estimate) == reason


def test_bounds_are_inclusive_and_configurable():
    bounds = EstimateBounds(min_frequency_hz=10.0, max_frequency_hz=100.0, min_zeta=0.01,
                            max_zeta=0.02, min_sigma=10.0, max_sigma=20.0)
    assert bounds.check(2 * math.pi * 10.0, 0.01, 20.0) == ""
    assert "f1 = 5.0 Hz outside [10, 100] Hz" in bounds.check(2 * math.pi * 5.0, 0.01, 20.0)
    assert "zeta = 0.03 outside [0.01, 0.02]" in bounds.check(2 * math.pi * 50.0, 0.03, 20.0)
    assert "sigma = 25 outside [10, 20]" in bounds.check(2 * math.pi * 50.0, 0.015, 25.0)


def test_tuning_for_designs_for_the_top_of_the_sigma_interval():
    from nanopos_controller.retune import tuning_for, tuning_rule

    rig = RigContext()
    omega, zeta, sigma = 2 * math.pi * 716.2, 0.0155, 2600.0
    exact = tuning_rule("irc")(omega, zeta, sigma, rig)
    assert (tuning_for("irc", omega, zeta, sigma, rig) == exact).all()
    tolerant = dataclasses.replace(rig, sigma_tolerance=0.25)
    assert (tuning_for("irc", omega, zeta, sigma, tolerant)
            == tuning_rule("irc")(omega, zeta, sigma * 1.25, rig)).all()


@pytest.mark.parametrize("scheme", ["irc", "pi2"])
def test_no_tuning_the_linear_stage_refuses_is_accepted_from_a_hysteretic_stages_estimate(scheme):
    """The small-drive estimate of the piezo stage reads sigma sqrt(w_0) of Table I's
    (docs/stage_nonlinear.md: -14.9 %). With the stage's own tolerance every tuning decide
    accepts from it keeps the margin on the linear stage (Table I's four modes); without one,
    IRC's is accepted and unstable there."""
    import numpy as np

    from nanopos_controller.pi2_law import pi2_loop_for
    from nanopos_controller.stability import check_plant_loop
    from nanopos_plant.daq import DaqChain
    from nanopos_plant.hysteresis import Hysteresis
    from nanopos_plant.presets import load_plant

    stage = load_plant("seed000_x")
    mode, hysteresis = stage.modes[0], Hysteresis(loop_width=0.12)
    w_0, _ = hysteresis.operator().slope_range()
    estimate = (mode.omega_n_rad_s, mode.zeta, mode.sigma * math.sqrt(w_0))
    t_s = 1 / 30e3
    cutoff_hz = (pi2_loop_for(mode.omega_n_rad_s, mode.zeta, mode.sigma, cutoff_hz=None,
                              sample_time_s=t_s).cutoff_hz if scheme == "pi2" else 0.0)
    rig = RigContext(sample_time_s=t_s, reconstruction_cutoff_hz=cutoff_hz,
                     anti_aliasing_cutoff_hz=cutoff_hz)
    daq = DaqChain(reconstruction_cutoff_hz=cutoff_hz, anti_aliasing_cutoff_hz=cutoff_hz)

    def on_linear_stage(tolerance):
        decision = decide(scheme, *estimate,
                          rig=dataclasses.replace(rig, sigma_tolerance=tolerance))
        assert decision.accepted, decision.reason
        return check_plant_loop(scheme, np.array(decision.values), stage, daq,
                                sample_time_s=t_s)

    assert hysteresis.sigma_tolerance() == pytest.approx(1 / math.sqrt(w_0) - 1)
    assert on_linear_stage(hysteresis.sigma_tolerance()).stable
    if scheme == "irc":
        assert not on_linear_stage(0.0).stable
