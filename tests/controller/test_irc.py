"""IRC with integral tracking: eq. 16, the discrete loop, the rig's loop, anti-windup. The law
contract (kernel = linear model, default tuning, sample time, bumpless) is ``test_laws.py``."""
import math

import numpy as np
import pytest

from nanopos_controller import irc, stability
from nanopos_plant.daq import DaqChain
from nanopos_plant.modal import ModalPlant, payload_scaled
from nanopos_plant.presets import load_plant
from nanopos_plant.reference import Step
from nanopos_rig.sample_loop import SampleLoop

SAMPLE_TIME_S = 1.0 / 30e3
X_AXIS = load_plant("seed000_x")
Y_AXIS = load_plant("seed000_y")
X_MODE = X_AXIS.modes[0]


def _tuning(mode, **kwargs):
    return irc.tune_irc(mode.omega_n_rad_s, mode.zeta, mode.sigma, **kwargs)


def _butterworth_poles(omega_d_rad_s):
    """The left-half-plane roots of the 4th-order Butterworth polynomial of radius omega_d."""
    angles = np.pi / 2 + (2 * np.arange(4) + 1) * np.pi / 8
    return omega_d_rad_s * np.exp(1j * angles)


def _continuous_loop(mode, tuning, sign=1.0):
    """``u = sign (K_d/s)(y + d u + w)``, ``w = (K_t/s)(r - y)`` around the one-mode stage."""
    a_g, b_g, c_g = ModalPlant((mode,)).state_space()
    # controller state [u, w]: u' = sign K_d (y + d u + w), w' = K_t (r - y)
    a_k = np.array([[sign * tuning.k_d * tuning.d, sign * tuning.k_d], [0.0, 0.0]])
    b_ky = np.array([[sign * tuning.k_d], [-tuning.k_t]])
    b_kr = np.array([[0.0], [tuning.k_t]])
    a = np.block([[a_g, b_g @ np.array([[1.0, 0.0]])], [b_ky @ c_g, a_k]])
    b = np.vstack([np.zeros((2, 1)), b_kr])
    c = np.hstack([c_g, np.zeros((1, 2))])
    return a, b, c


def _sorted(poles):
    return poles[np.lexsort((poles.imag, poles.real))]


@pytest.mark.parametrize("mode", [X_MODE, Y_AXIS.modes[0], payload_scaled(X_MODE, 0.5)],
                         ids=["x", "y", "x_payload"])
def test_eq16_places_the_poles_in_the_butterworth_pattern(mode):
    tuning = _tuning(mode)
    a, _, _ = _continuous_loop(mode, tuning)
    poles = _sorted(np.linalg.eigvals(a))
    expected = _sorted(_butterworth_poles(tuning.omega_d_rad_s))
    assert np.max(np.abs(poles - expected)) / tuning.omega_d_rad_s < 1e-6


def test_reference_to_output_is_the_butterworth_low_pass():
    tuning = _tuning(X_MODE)
    a, b, c = _continuous_loop(X_MODE, tuning)
    w_d = tuning.omega_d_rad_s
    for omega in (0.0, 0.3 * w_d, w_d, 2.0 * w_d):
        s = 1j * omega
        response = (c @ np.linalg.solve(s * np.eye(4) - a, b))[0, 0]
        butterworth = w_d**4 / (s**4 + irc.ALPHA * w_d * s**3 + irc.BETA * w_d**2 * s**2
                                + irc.ALPHA * w_d**3 * s + w_d**4)
        assert abs(response - butterworth) < 1e-9
    assert abs(abs(w_d**4 / np.polyval([1, irc.ALPHA * w_d, irc.BETA * w_d**2,
                                        irc.ALPHA * w_d**3, w_d**4], 1j * w_d))
               - 2**-0.5) < 1e-12


def test_textbook_sign_is_unstable():
    a, _, _ = _continuous_loop(X_MODE, _tuning(X_MODE), sign=-1.0)
    assert np.max(np.linalg.eigvals(a).real) > 0.0


def test_x_axis_gains():
    tuning = _tuning(X_MODE)
    static_gain = X_MODE.sigma**2 / X_MODE.omega_n_rad_s**2
    assert tuning.k_d > 0 and tuning.k_t > 0
    assert tuning.d / static_gain == pytest.approx(-1.4424, abs=1e-4)
    assert tuning.omega_d_rad_s / (2 * math.pi) == pytest.approx(393.59, abs=0.01)


@pytest.mark.parametrize("args, name", [
    ((math.nan, 0.01, 3200.0), "omega_n_rad_s"), ((0.0, 0.01, 3200.0), "omega_n_rad_s"),
    ((4500.0, -0.01, 3200.0), "zeta"), ((4500.0, math.inf, 3200.0), "zeta"),
    ((4500.0, 0.01, 0.0), "sigma"), ((4500.0, 0.01, "3200"), "sigma"),
    ((4500.0, 0.5, 3200.0), "zeta"), ((4500.0, 0.8, 3200.0), "zeta"),
])
def test_tune_irc_refuses_invalid_input(args, name):
    with pytest.raises(ValueError, match=name):
        irc.tune_irc(*args)


def test_params_refuse_an_empty_range_and_a_bad_sample_time():
    tuning = _tuning(X_MODE)
    with pytest.raises(ValueError, match="sample_time_s"):
        tuning.params(0.0)
    with pytest.raises(ValueError, match="u_min_v < u_max_v"):
        tuning.params(SAMPLE_TIME_S, 1.0, -1.0)


def _closed_loop_matrices(plant, params):
    """The discrete loop (rig chain + kernel's linear model) with input r and output y."""
    loop = stability.closed_loop("irc", params, plant, DaqChain(), sample_time_s=SAMPLE_TIME_S)
    return loop.a, loop.b, loop.c


def test_discrete_loop_keeps_the_butterworth_pattern():
    """The delay-aligned kernel at 30 kHz: poles within 1 % of omega_d of the design."""
    tuning = _tuning(X_MODE)
    a, _, _ = _closed_loop_matrices(ModalPlant((X_MODE,)), tuning.params(SAMPLE_TIME_S))
    z = np.linalg.eigvals(a)
    poles = _sorted(np.log(z[np.abs(z) > 1e-9].astype(complex)) / SAMPLE_TIME_S)
    expected = _sorted(_butterworth_poles(tuning.omega_d_rad_s))
    assert poles.shape == (4,)
    assert np.max(np.abs(poles - expected)) / tuning.omega_d_rad_s < 0.01


@pytest.mark.parametrize("plant, expected_hz", [(ModalPlant((X_MODE,)), 393.2),
                                                (X_AXIS, 395.6)], ids=["1mode", "4mode"])
def test_discrete_loop_bandwidth(plant, expected_hz):
    a, b, c = _closed_loop_matrices(plant, _tuning(X_MODE).params(SAMPLE_TIME_S))
    frequency_hz = np.arange(300.0, 500.0, 0.1)
    z = np.exp(2j * np.pi * frequency_hz * SAMPLE_TIME_S)
    response = np.array([c @ np.linalg.solve(zk * np.eye(a.shape[0]) - a, b) for zk in z])
    bandwidth_hz = frequency_hz[np.argmax(np.abs(response) < 2**-0.5)]
    assert bandwidth_hz == pytest.approx(expected_hz, abs=0.5)


@pytest.mark.parametrize("plant", [ModalPlant((X_MODE,)), X_AXIS], ids=["1mode", "4mode"])
def test_rig_step_tracks_and_damps(plant):
    n = 3000  # 0.1 s
    closed = SampleLoop(plant, DaqChain(), SAMPLE_TIME_S, Step(0.2), scheme="irc",
                        tuning=_tuning(X_MODE).params(SAMPLE_TIME_S)).run_block(n).sensor_v
    opened = SampleLoop(plant, DaqChain(), SAMPLE_TIME_S, Step(0.2)).run_block(n).sensor_v
    assert abs(closed[-300:].mean() - 0.2) < 1e-3
    late = slice(300, n)  # from 10 ms on
    assert np.ptp(closed[late]) < 0.05 * np.ptp(opened[late])
    assert closed.max() < 0.25  # the Butterworth step overshoots 11 %, the open loop ~100 %


def test_anti_windup_freezes_the_tracking_integral():
    params = _tuning(X_MODE).params(SAMPLE_TIME_S, -0.3, 0.3)
    # 0.2 V needs about 0.4 V at the actuator: the output sits at its limit
    loop = SampleLoop(X_AXIS, DaqChain(), SAMPLE_TIME_S, Step(0.2), scheme="irc",
                      tuning=params)
    block = loop.run_block(3000)
    w_held = loop.controller_state[1]
    later = loop.run_block(3000)
    assert loop.controller_state[1] == w_held
    assert np.all(np.abs(later.actuator_v - 0.3) < 1e-3)  # pinned at the limit (1 DAC step)
    assert np.max(block.actuator_v) <= 0.3 + 1e-3


def test_output_leaves_saturation_soon_after_the_error_reverses():
    params = _tuning(X_MODE).params(SAMPLE_TIME_S, -0.3, 0.3)
    state = np.zeros(irc.STATE_SIZE)
    for _ in range(5000):  # stage stuck at 0 V while 1 V is asked for
        u = irc.step(params, state, 1.0, 0.0)
    assert u == 0.3
    # unchecked, w would have grown by 5000 T K_t = 70 and take ~50000 samples to unwind
    assert 0.0 < state[1] < 0.5
    outputs = np.array([irc.step(params, state, 0.0, 0.1) for _ in range(300)])
    assert 0 < np.argmax(outputs < 0.3) < 200  # within ~7 ms
