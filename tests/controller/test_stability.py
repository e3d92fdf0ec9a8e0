"""Stability check of a tuning against the predicted discrete closed loop."""
import math

import numpy as np
import pytest

from nanopos_controller import irc, stability
from nanopos_plant.chain import discretise_chain
from nanopos_plant.daq import Converter, DaqChain
from nanopos_plant.modal import payload_scaled
from nanopos_plant.presets import load_plant
from nanopos_plant.reference import Step
from nanopos_rig.sample_loop import SampleLoop

SAMPLE_TIME_S = 1.0 / 30e3
X_AXIS = load_plant("seed000_x")
X_MODE = X_AXIS.modes[0]


def _params(mode, sample_time_s=SAMPLE_TIME_S):
    return irc.tune_irc(mode.omega_n_rad_s, mode.zeta, mode.sigma).params(sample_time_s)


def _check(params, mode, **kwargs):
    return stability.check_closed_loop("irc", params, mode.omega_n_rad_s, mode.zeta, mode.sigma,
                                       sample_time_s=SAMPLE_TIME_S, **kwargs)


def _loaded(frequency_hz):
    """Mode 1 of the X axis with a payload that lowers it to ``frequency_hz``."""
    return payload_scaled(X_MODE, (2 * math.pi * frequency_hz / X_MODE.omega_n_rad_s) ** 2)


def test_nominal_tuning_on_nominal_plant_passes():
    verdict = _check(_params(X_MODE), X_MODE)
    assert verdict.stable, verdict.reason
    assert verdict.spectral_radius < 0.98
    assert verdict.modulus_margin == pytest.approx(0.187, abs=0.002)
    assert 250.0 < verdict.modulus_margin_hz < 400.0
    assert "stable" in verdict.reason


def test_nominal_tuning_passes_on_the_four_mode_axis():
    verdict = stability.check_plant_loop("irc", _params(X_MODE), X_AXIS, DaqChain(),
                                         sample_time_s=SAMPLE_TIME_S)
    assert verdict.stable, verdict.reason
    assert verdict.modulus_margin > 0.17


def test_x_tuning_on_a_loaded_stage_is_refused_and_retuning_passes():
    mode = _loaded(450.0)
    verdict = _check(_params(X_MODE), mode)
    assert not verdict.stable
    assert "unstable" in verdict.reason
    assert verdict.spectral_radius > 1.0 and verdict.modulus_margin == 0.0
    assert 200.0 < verdict.modulus_margin_hz < 300.0  # the growing oscillation, ~250 Hz
    retuned = _check(_params(mode), mode)
    assert retuned.stable, retuned.reason


@pytest.mark.parametrize("frequency_hz, stable", [(480.0, True), (460.0, False)])
def test_four_mode_loop_loses_stability_between_480_and_460_hz(frequency_hz, stable):
    plant = X_AXIS.with_mode(0, _loaded(frequency_hz))
    verdict = stability.check_plant_loop("irc", _params(X_MODE), plant, DaqChain(),
                                         sample_time_s=SAMPLE_TIME_S, min_modulus_margin=0.0)
    assert verdict.stable is stable
    assert (verdict.spectral_radius < 1.0) is stable


def test_margin_refuses_before_instability():
    """The default margin refuses the X tuning from about 570 Hz down, while still stable."""
    assert _check(_params(X_MODE), _loaded(600.0)).stable
    verdict = _check(_params(X_MODE), _loaded(560.0))
    assert not verdict.stable
    assert verdict.spectral_radius < 1.0
    assert "modulus margin" in verdict.reason
    assert _check(_params(X_MODE), _loaded(560.0), min_modulus_margin=0.05).stable


@pytest.mark.parametrize("factor", [0.97, 1.03])
@pytest.mark.parametrize("argument", ["omega_n_rad_s", "sigma"])
def test_tuning_from_an_estimate_3_percent_off_passes_on_the_true_axis(factor, argument):
    estimate = {"omega_n_rad_s": X_MODE.omega_n_rad_s, "zeta": X_MODE.zeta,
                "sigma": X_MODE.sigma}
    estimate[argument] *= factor
    params = irc.tune_irc(**estimate).params(SAMPLE_TIME_S)
    verdict = stability.check_plant_loop("irc", params, X_AXIS, DaqChain(),
                                         sample_time_s=SAMPLE_TIME_S)
    assert verdict.stable, verdict.reason
    assert verdict.modulus_margin > 0.125


def test_nan_tuning_is_refused():
    params = _params(X_MODE)
    params[0] = math.nan
    verdict = _check(params, X_MODE)
    assert not verdict.stable
    assert "k_d=nan" in verdict.reason
    assert math.isnan(verdict.modulus_margin)


@pytest.mark.parametrize("params, words", [
    ([1.0, 2.0], "needs 6 values"),
    ("fast", "not a vector"),
])
def test_malformed_tuning_is_refused(params, words):
    verdict = _check(params, X_MODE)
    assert not verdict.stable and words in verdict.reason


def test_tuning_for_another_sample_time_is_refused():
    verdict = _check(_params(X_MODE, 1.0 / 20e3), X_MODE)
    assert not verdict.stable
    assert "sample_time_s" in verdict.reason


def test_invalid_estimate_is_refused():
    verdict = stability.check_closed_loop("irc", _params(X_MODE), X_MODE.omega_n_rad_s, 0.0,
                                          X_MODE.sigma, sample_time_s=SAMPLE_TIME_S)
    assert not verdict.stable
    assert "zeta" in verdict.reason


def test_unknown_scheme_is_refused():
    verdict = stability.check_closed_loop("lqg", [1.0], X_MODE.omega_n_rad_s, X_MODE.zeta,
                                          X_MODE.sigma, sample_time_s=SAMPLE_TIME_S)
    assert not verdict.stable
    assert "lqg" in verdict.reason


def test_open_loop_has_no_feedback_to_destabilise():
    verdict = stability.check_closed_loop("open_loop", [1.0], X_MODE.omega_n_rad_s,
                                          X_MODE.zeta, X_MODE.sigma,
                                          sample_time_s=SAMPLE_TIME_S)
    assert verdict.stable
    assert verdict.modulus_margin == 1.0
    assert verdict.spectral_radius == pytest.approx(
        math.exp(-X_MODE.zeta * X_MODE.omega_n_rad_s * SAMPLE_TIME_S), rel=1e-9)


def test_daq_filters_enter_the_prediction():
    params = _params(X_MODE)
    without = _check(params, X_MODE)
    fast_filters = _check(params, X_MODE, reconstruction_cutoff_hz=10e3,
                          anti_aliasing_cutoff_hz=10e3)
    assert fast_filters.stable, fast_filters.reason
    assert fast_filters.spectral_radius != pytest.approx(without.spectral_radius, abs=1e-4)
    slow_filters = _check(params, X_MODE, reconstruction_cutoff_hz=1e3,
                          anti_aliasing_cutoff_hz=1e3)
    assert not slow_filters.stable
    assert "unstable" in slow_filters.reason


@pytest.mark.parametrize("kwargs, words", [
    ({"sample_time_s": 0.0}, "sample_time_s"),
    ({"sample_time_s": SAMPLE_TIME_S, "min_modulus_margin": 2.0}, "min_modulus_margin"),
    ({"sample_time_s": SAMPLE_TIME_S, "anti_aliasing_cutoff_hz": -1.0}, "anti_aliasing"),
    ({"sample_time_s": SAMPLE_TIME_S, "anti_aliasing_cutoff_hz": 20e3}, "Nyquist"),
])
def test_invalid_settings_raise(kwargs, words):
    with pytest.raises(ValueError, match=words):
        stability.check_closed_loop("irc", _params(X_MODE), X_MODE.omega_n_rad_s,
                                    X_MODE.zeta, X_MODE.sigma, **kwargs)


def test_prediction_is_the_rig_loop():
    """With ideal, unsaturated converters the rig runs exactly the predicted linear loop."""
    daq = DaqChain(dac=Converter(0, -1e3, 1e3), adc=Converter(0, -1e3, 1e3),
                   reconstruction_cutoff_hz=8e3, anti_aliasing_cutoff_hz=8e3)
    params = _params(X_MODE)
    n = 600
    rig = SampleLoop(X_AXIS, daq, SAMPLE_TIME_S, Step(0.2), scheme="irc", tuning=params)
    block = rig.run_block(n)
    chain = discretise_chain(X_AXIS, daq, SAMPLE_TIME_S)
    a_c, b_c, c_c, d_c = irc.linear_model(params, SAMPLE_TIME_S)
    x, xc = np.zeros(chain.a.shape[0]), np.zeros(a_c.shape[0])
    predicted = np.empty(n)
    for k in range(n):
        y = chain.c @ x
        inputs = np.array([0.2, y])
        u = c_c @ xc + d_c @ inputs
        x, xc = chain.a @ x + chain.b_u * u, a_c @ xc + b_c @ inputs
        predicted[k] = u
    np.testing.assert_allclose(block.actuator_v, predicted, rtol=1e-9, atol=1e-12)



def _reference_grid(poles):
    """The frequency grid as first written: every piece concatenated, ``np.unique``."""
    pieces = [stability._BASE_GRID]
    for pole in poles:
        angle = abs(np.angle(pole))
        if 0.0 < angle < np.pi and abs(pole) > 0.0:
            pieces.append(angle + max(-math.log(abs(pole)), 1e-9) * stability._POLE_GRID_OFFSETS)
    theta = np.concatenate(pieces)
    return np.unique(theta[(theta > 0.0) & (theta <= np.pi)])


@pytest.mark.parametrize("poles", [
    np.array([0.99 * np.exp(1j * a) for a in np.linspace(0.05, 2.5, 8)] + [0.9, -0.5, 0.0]),
    np.array([np.exp(0.3j), np.exp(0.3j), 1.0 + 0j]),        # repeated, on the unit circle
    np.array([0.98 * np.exp(0.7j), 0.98 * np.exp(-0.7j), 0.95 * np.exp(-0.2j)]),  # conjugates
    np.zeros(0, dtype=complex),
])
def test_compiled_grid_is_the_unique_of_its_pieces(poles):
    """And its unit points, the base grid's cached, are those computed anew, bit for bit."""
    theta, unit_points = stability._frequency_grid(poles)
    np.testing.assert_array_equal(theta, _reference_grid(poles))
    np.testing.assert_array_equal(unit_points, stability._unit_points(theta))
    np.testing.assert_allclose(unit_points, np.exp(1j * theta), rtol=0, atol=1e-15)


def test_return_difference_over_the_grid_is_the_per_point_one():
    """The grid's vectorised loop gives, bit for bit, what the golden search computes at one
    point, and both are ``|1 - K_y P|`` of the modal sums to rounding."""
    rng = np.random.default_rng(3)
    forms = []
    for n in (3, 6):
        poles = 0.999 * np.exp(1j * rng.uniform(-np.pi, np.pi, n)) * rng.uniform(0.5, 1.0, n)
        residues = rng.normal(size=n) + 1j * rng.normal(size=n)
        forms.append((poles, residues, complex(rng.normal())))
    theta = np.sort(rng.uniform(1e-5, np.pi, 3001))
    points = stability._unit_points(theta)
    grid = stability._modal_return_difference(points, *forms[0], *forms[1])
    one_by_one = np.array([stability._modal_difference(z, *forms[0], *forms[1])
                           for z in points])
    np.testing.assert_array_equal(grid, one_by_one)
    law, plant = ((np.sum(r / (points[:, None] - p), axis=1) + d) for p, r, d in forms)
    np.testing.assert_allclose(grid, np.abs(1.0 - law * plant), rtol=1e-11)


def test_a_return_difference_that_is_not_finite_is_refused(monkeypatch):
    """A law or stage pole that falls on a grid point makes the return difference NaN there
    (0 / 0 in the written-out division); the check refuses rather than take NaN as a margin."""
    real = stability._modal_return_difference

    def with_a_nan(*args):
        out = real(*args)
        out[len(out) // 2] = math.nan
        return out

    monkeypatch.setattr(stability, "_modal_return_difference", with_a_nan)
    verdict = _check(_params(X_MODE), X_MODE)
    assert not verdict.stable and "not computable" in verdict.reason


@pytest.mark.parametrize("scheme", ["ppf", "anf"])
def test_response_without_a_modal_form_is_the_solved_one(scheme):
    """PPF's and the adaptive notch's laws have delay states (no modal form): their response
    is solved per frequency, and equals a direct solve of ``(zI - A) x = b``."""
    from nanopos_controller.retune import RigContext, tuning_for
    params = tuning_for(scheme, X_MODE.omega_n_rad_s, X_MODE.zeta, X_MODE.sigma,
                        RigContext(sample_time_s=SAMPLE_TIME_S))
    a_c, b_c, c_c, d_c = stability.CONTROLLER_MODELS[scheme](params, SAMPLE_TIME_S)
    assert stability._modal_form(a_c, b_c[:, 1], c_c, d_c[1])[1] is None
    theta = np.pi * np.logspace(-4, 0, 200)
    direct = np.array([c_c @ np.linalg.solve(np.exp(1j * t) * np.eye(a_c.shape[0]) - a_c,
                                             b_c[:, 1].astype(complex)) + d_c[1]
                       for t in theta])
    np.testing.assert_allclose(stability._frequency_response(a_c, b_c[:, 1], c_c, d_c[1],
                                                             stability._unit_points(theta)),
                               direct, rtol=1e-9)
