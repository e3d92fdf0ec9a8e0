"""The PI² law, conditional-integrator PI² of seed 003 (eqs. 2-10): kernel arithmetic,
feed-forward, K_d least squares and anti-windup on the seed 003 stage in the rig's loop. The law
contract (kernel = linear model, default tuning, sample time, bumpless) is ``test_laws.py``."""
import dataclasses
import math

import numpy as np
import pytest
import scipy.linalg
import scipy.signal

from nanopos_controller import pi2_analysis, pi2_law
from nanopos_plant.daq import Converter, DaqChain
from nanopos_plant.presets import load_plant
from nanopos_plant.reference import Triangle
from nanopos_rig.sample_loop import SampleLoop

SAMPLE_TIME_S = 20e-6  # seed 003, Sec. 2.2
STAGE = load_plant("seed003_stage")  # sensor 1 V/µm and K_a = 1: ADC volts are µm
MODE = STAGE.modes[0]
K_D = MODE.sigma**2 / MODE.omega_n_rad_s**2  # β0/ω0², Sec. 2.3
WIDE_V = 15.0  # a DAC range the 1 µm references never reach
BAND_V = 0.01  # settled: within 10 nm (1 % of the amplitude)
P = {name: i for i, name in enumerate(pi2_law.PARAM_NAMES)}
S = {name: i for i, name in enumerate(pi2_law.STATE_NAMES)}


@pytest.fixture(scope="module")
def analysis():
    return pi2_analysis.analyze(MODE.zeta, MODE.omega_n_rad_s, MODE.sigma**2)


def _params(loop, limit_v=WIDE_V, **kwargs):
    kwargs.setdefault("beta_k_v", 2.0)
    return pi2_law.params_from_loop(loop, sample_time_s=SAMPLE_TIME_S, u_min_v=-limit_v,
                                 u_max_v=limit_v, **kwargs)


def _loop(loop, params, reference, *, limit_v=WIDE_V):
    daq = DaqChain(dac=Converter(bits=16, min_v=-limit_v, max_v=limit_v),
                   reconstruction_cutoff_hz=loop.cutoff_hz, anti_aliasing_cutoff_hz=loop.cutoff_hz)
    return SampleLoop(STAGE, daq, SAMPLE_TIME_S, reference, scheme="pi2", tuning=params)


def _run(loop, params, reference, duration_s, *, limit_v=WIDE_V):
    """The block, the error ``ρ - y`` the controller acts on (ADC volts = µm) and the loop."""
    rig = _loop(loop, params, reference, limit_v=limit_v)
    block = rig.run_block(int(round(duration_s / SAMPLE_TIME_S)))
    rho = pi2_law.filtered_reference(block.reference, params[P["anti_aliasing_cutoff_rad_s"]],
                                  SAMPLE_TIME_S)
    return block, rho - block.sensor_v, rig


# --- tuning vector ---------------------------------------------------------------------------

def test_params_from_loop_maps_the_analysis(analysis):
    loop = analysis.pi2_loop
    params = _params(loop, sensor_gain_v_per_um=2.0, amplifier_gain=20.0)
    assert params.shape == (len(pi2_law.PARAM_NAMES),)
    assert params[P["k_p"]] == pytest.approx(loop.k_p / 2.0)
    assert params[P["k_i"]] == pytest.approx(loop.k_i / 2.0)
    assert params[P["k_ii"]] == pytest.approx(loop.k_ii / 2.0)
    assert params[P["reconstruction_cutoff_rad_s"]] == pytest.approx(2 * math.pi * loop.cutoff_hz)
    assert params[P["anti_aliasing_cutoff_rad_s"]] == pytest.approx(2 * math.pi * loop.cutoff_hz)
    assert params[P["k_d_initial"]] == pytest.approx(2.0 * K_D)
    assert params[P["k_d_min"]] == pytest.approx(K_D)
    assert params[P["k_d_max"]] == pytest.approx(4 * K_D)
    assert params[P["amplifier_gain"]] == 20.0
    assert params[P["conditional"]] == params[P["feedforward"]] == params[P["estimate_k_d"]] == 1.0
    # the paper's k1 tau_s of the saturated mode (Sec. 3): forward Euler's 1 - k1 tau = -1.34
    k1 = loop.k_i / loop.k_p
    assert 1.0 - k1 * SAMPLE_TIME_S == pytest.approx(-1.34, abs=0.01)


@pytest.mark.parametrize("change, name", [
    (dict(loop=dict(cutoff_hz=None)), "cutoff_hz"),
    (dict(loop=dict(k_p=0.0)), "k_p"),
    (dict(loop=dict(cutoff_hz=30e3)), "Nyquist"),
    (dict(u_min_v=20.0), "u_min_v < u_max_v"),
    (dict(beta_k_v=0.0), "beta_k_v"),
    (dict(ls_forgetting_factor=1.5), "ls_forgetting_factor"),
    (dict(ls_covariance_max=-1.0), "ls_covariance_max"),
    (dict(k_d_range=0.5), "k_d_range"),
    (dict(conditional=1), "conditional"),
    (dict(sample_time_s=math.nan), "sample_time_s"),
])
def test_params_from_loop_refuses_invalid_input(analysis, change, name):
    loop = dataclasses.replace(analysis.pi2_loop, **change.pop("loop", {}))
    kwargs = dict(sample_time_s=SAMPLE_TIME_S, u_min_v=-10.0, u_max_v=10.0, beta_k_v=1.0)
    kwargs.update(change)
    with pytest.raises(ValueError, match=name):
        pi2_law.params_from_loop(loop, **kwargs)


def test_params_from_loop_refuses_unknown_keywords(analysis):
    with pytest.raises(TypeError):
        _params(analysis.pi2_loop, mu=1.0)


# --- kernel arithmetic -----------------------------------------------------------------------

def test_filtered_reference_is_w_aa_of_the_linearly_interpolated_reference():
    cutoff_rad_s = 2 * math.pi * 850.0
    rng = np.random.default_rng(3)
    reference = np.cumsum(rng.normal(0.0, 0.01, 2000))
    reference[0] = 0.0
    time_s = np.arange(reference.size) * SAMPLE_TIME_S
    butterworth = scipy.signal.lti([cutoff_rad_s**2], [1.0, math.sqrt(2) * cutoff_rad_s,
                                                       cutoff_rad_s**2])
    _, expected, _ = scipy.signal.lsim(butterworth, reference, time_s, interp=True)
    ours = pi2_law.filtered_reference(reference, cutoff_rad_s, SAMPLE_TIME_S)
    assert np.max(np.abs(ours - expected)) < 1e-9 * np.max(np.abs(expected))


def test_feedforward_inverts_the_reconstruction_filter_without_the_hold_delay(analysis):
    """Eq. (2) on a ramp: W_rc of the held u_F is r / (K_d K_a), with no half-sample lag."""
    loop = dataclasses.replace(analysis.pi2_loop, k_p=0.0, k_i=0.0, k_ii=0.0)
    params = _params(loop, limit_v=100.0, estimate_k_d=False, amplifier_gain=2.0)
    slope_v_s = 200.0  # the 50 Hz, 1 µm triangle's flank
    reference = slope_v_s * np.arange(2000) * SAMPLE_TIME_S
    state = np.zeros(pi2_law.STATE_SIZE)
    u = np.array([pi2_law.step(params, state, r, 0.0) for r in reference])
    w = params[P["reconstruction_cutoff_rad_s"]]
    a_d, b_d, c_d, _, _ = scipy.signal.cont2discrete(
        (np.array([[0.0, 1.0], [-w * w, -math.sqrt(2) * w]]), np.array([[0.0], [w * w]]),
         np.array([[1.0, 0.0]]), np.zeros((1, 1))), SAMPLE_TIME_S, method="zoh")
    x = np.zeros(2)
    filtered = np.empty(u.size)
    for k, u_k in enumerate(u):
        filtered[k] = (c_d @ x)[0]
        x = a_d @ x + b_d[:, 0] * u_k
    target = reference / (K_D * 2.0)
    hold_lag_v = slope_v_s * SAMPLE_TIME_S / 2.0 / (K_D * 2.0)  # what a plain ZOH would lag
    settled = slice(500, None)  # 10 ms: W_rc's start-up transient has died out
    assert np.max(np.abs(filtered[settled] - target[settled])) < 1e-3 * hold_lag_v


def test_unsaturated_mode_is_the_pi2_law_of_eq_8(analysis):
    """Within the limits u = -(k_p ε + k_i ∫ε + k_ii ∫∫ε) with ε held over each sample."""
    params = _params(analysis.pi2_loop, feedforward=False, estimate_k_d=False, beta_k_v=100.0)
    k_p, k_i, k_ii = params[P["k_p"]], params[P["k_i"]], params[P["k_ii"]]
    error = np.random.default_rng(7).normal(0.0, 1e-3, 400)
    state = np.zeros(pi2_law.STATE_SIZE)
    u = np.array([pi2_law.step(params, state, 0.0, e) for e in error])
    k = np.arange(error.size)
    integral = SAMPLE_TIME_S * np.concatenate([[0.0], np.cumsum(error)[:-1]])
    double = np.array([SAMPLE_TIME_S**2 * np.sum((n - np.arange(n) - 0.5) * error[:n]) for n in k])
    expected = -(k_p * error + k_i * integral + k_ii * double)
    assert np.max(np.abs(expected)) < 100.0  # never near beta_K: the test stays unsaturated
    assert np.max(np.abs(u - expected)) < 1e-12 * np.max(np.abs(expected)) + 1e-15


def test_saturated_mode_is_the_exact_flow_of_eq_9_where_forward_euler_diverges(analysis):
    params = _params(analysis.pi2_loop, feedforward=False, estimate_k_d=False, beta_k_v=1.0)
    k_p, k_i, k_ii = params[P["k_p"]], params[P["k_i"]], params[P["k_ii"]]
    k0, k1 = k_ii / k_p, k_i / k_p
    a = np.array([[0.0, 1.0], [-k0, -k1]])  # (∫∫ε, ∫ε) in the saturated mode
    euler = np.eye(2) + SAMPLE_TIME_S * a
    assert np.max(np.abs(np.linalg.eigvals(euler))) > 1.3  # forward Euler would diverge
    state = np.zeros(pi2_law.STATE_SIZE)
    error_v = 0.5  # the output 0.5 µm above the reference: u_K pinned at -beta_K
    u = [pi2_law.step(params, state, 0.0, error_v) for _ in range(10)]
    assert u[-1] == -1.0
    # exact flow of x' = A x + [0, -u_K / k_p] over one sample, from the kernel's own state
    augmented = np.zeros((3, 3))
    augmented[:2, :2] = a
    augmented[1, 2] = 1.0
    flow = scipy.linalg.expm(augmented * SAMPLE_TIME_S)
    for _ in range(50):
        x = np.array([state[S["int2_error_v_s2"]], state[S["int_error_v_s"]], 1.0 / k_p])
        assert pi2_law.step(params, state, 0.0, error_v) == -1.0
        expected = flow @ x
        ours = np.array([state[S["int2_error_v_s2"]], state[S["int_error_v_s"]]])
        assert np.allclose(ours, expected[:2], rtol=1e-9, atol=1e-18)
    # and it settles on the fixed point of Sec. 3: k_ii ∫∫ε = -u_K = beta_K, ∫ε = 0
    for _ in range(5000):
        pi2_law.step(params, state, 0.0, error_v)
    assert k_ii * state[S["int2_error_v_s2"]] == pytest.approx(1.0, rel=1e-9)
    assert abs(k_i * state[S["int_error_v_s"]]) < 1e-9


@pytest.mark.parametrize("conditional", [True, False], ids=["conditional", "plain"])
def test_output_stays_in_the_dac_range(analysis, conditional):
    params = _params(analysis.pi2_loop, limit_v=3.0, conditional=conditional, beta_k_v=5.0)
    rng = np.random.default_rng(11)
    state = np.zeros(pi2_law.STATE_SIZE)
    u = np.array([pi2_law.step(params, state, r, y) for r, y in
                  zip(np.cumsum(rng.normal(0, 0.01, 3000)), rng.normal(0, 0.3, 3000))])
    assert np.all((u >= -3.0) & (u <= 3.0))
    assert np.any(u == 3.0) and np.any(u == -3.0)


def test_saturation_recovery_reads_peaks_and_settling():
    saturating = np.zeros(120, bool)
    saturating[10:20] = saturating[60:70] = saturating[100:110] = True
    error = np.zeros(120)
    error[20:25] = [0.5, 0.3, 0.2, 0.05, 0.02]
    error[70:100] = 0.5 * np.cos(np.arange(30))  # still ringing when saturation returns
    error[110:] = 1.0  # the tail after the last stretch is no window
    peaks, settling = pi2_law.saturation_recovery(error, saturating, 1e-3, 0.03)
    assert peaks == pytest.approx([0.5, 0.5])
    assert settling[0] == pytest.approx(4e-3)
    assert math.isnan(settling[1])


# --- the rig: seed 003 stage, 50 kHz, Butterworth filters at the optimal cut-off -------------

@pytest.fixture(scope="module")
def triangle_5hz(analysis):
    """The Fig. 7 reference (5 Hz, 1 µm) tracked with a DAC range it never reaches."""
    loop = analysis.pi2_loop
    params = _params(loop)
    block, error, rig = _run(loop, params, Triangle(1.0, 5.0), 0.3)
    return block, error, rig


def test_tracks_the_triangle(triangle_5hz):
    block, error, rig = triangle_5hz
    settled = slice(int(0.1 / SAMPLE_TIME_S), None)
    print(f"max {1e3 * np.max(np.abs(error[settled])):.2f} nm, "
          f"rms {1e3 * np.sqrt(np.mean(error[settled] ** 2)):.2f} nm")
    assert np.max(np.abs(error[settled])) < 0.015  # 8.6 nm at the corners
    assert np.sqrt(np.mean(error[settled] ** 2)) < 0.002  # 0.7 nm
    assert np.max(np.abs(block.actuator_v)) == pytest.approx(1.0 / K_D, rel=0.02)
    assert rig.controller_state[S["k_d_estimate"]] == pytest.approx(K_D, rel=1e-3)


@pytest.mark.parametrize("start, frequency_hz", [(0.7, 5.0), (1.5, 5.0), (0.7, 50.0)])
def test_k_d_estimate_converges_to_beta0_over_omega0_squared(analysis, start, frequency_hz):
    """Within 0.1 % of ``β0/ω0²`` times the static model's bias on a triangle of fundamental f:
    ``Re G / K_d = 1 + (n f/f0)²`` weighted by the harmonics' power ``n⁻⁴`` (odd n) gives
    ``1 + (12/π²)(f/f0)²``, 5e-5 at 5 Hz, 5.0e-3 at 50 Hz."""
    loop = analysis.pi2_loop
    params = _params(loop, k_d_initial=start * K_D)
    rig = _loop(loop, params, Triangle(1.0, frequency_hz))
    history = []
    for _ in range(6):  # 50 ms blocks
        rig.run_block(2500)
        history.append(rig.controller_state[S["k_d_estimate"]] / K_D)
    print(" ".join(f"{h:.4f}" for h in history))
    bias = 1.0 + 12.0 / math.pi**2 * (2 * math.pi * frequency_hz / MODE.omega_n_rad_s) ** 2
    assert history[-1] == pytest.approx(bias, abs=1e-3)
    assert abs(history[0] - 1.0) < 0.1 * abs(start - 1.0)  # most of the way in 50 ms
    assert rig.controller_state[S["ls_covariance"]] <= params[P["ls_covariance_max"]]


@pytest.mark.parametrize("fraction, plain_peak_v, plain_settling_s", [
    (0.9, 0.4, 0.010), (0.8, 1.0, 0.030)])
def test_conditional_integrators_remove_the_windup(analysis, triangle_5hz, fraction,
                                                   plain_peak_v, plain_settling_s):
    """Fig. 7: DAC limited to a fraction of the peak voltage; plain PI² winds up (measured:
    741 nm / 19 ms at 0.9, 1856 nm / 46 ms at 0.8), the conditional one does not (17-19 nm,
    2.6-2.7 ms)."""
    loop = analysis.pi2_loop
    reference_block = triangle_5hz[0]
    limit_v = fraction * np.max(np.abs(reference_block.actuator_v))
    saturating = np.abs(reference_block.actuator_v) > limit_v
    results = {}
    for conditional in (False, True):
        params = _params(loop, limit_v=limit_v, conditional=conditional)
        block, error, _ = _run(loop, params, Triangle(1.0, 5.0), 0.3, limit_v=limit_v)
        assert np.max(np.abs(block.actuator_v)) <= limit_v
        results[conditional] = pi2_law.saturation_recovery(error, saturating, SAMPLE_TIME_S, BAND_V)
        print(fraction, "conditional" if conditional else "plain", results[conditional])
    plain_peaks, plain_settling = results[False]
    peaks, settling = results[True]
    assert len(peaks) == 2  # between the tips at 50, 150 and 250 ms
    assert np.all(plain_peaks > plain_peak_v)
    assert np.all(np.nan_to_num(plain_settling, nan=np.inf) > plain_settling_s)
    assert np.all(peaks < 0.04)
    assert np.all(settling < 0.004)


def test_the_dac_range_in_the_tuning_is_what_prevents_the_windup(analysis, triangle_5hz):
    """Eq. (5) alone (the kernel told a range the DAC never reaches) lets the integrators wind
    up while u_F alone saturates the DAC: 99 nm / 6.7 ms against 19 nm / 2.7 ms at 0.8 of the
    peak voltage, and the least squares, fed voltages never applied, drifts (0.71 K_d at 0.3 s)."""
    loop = analysis.pi2_loop
    limit_v = 0.8 * np.max(np.abs(triangle_5hz[0].actuator_v))
    saturating = np.abs(triangle_5hz[0].actuator_v) > limit_v
    found = {}
    for estimate in (False, True):
        params = _params(loop, limit_v=1e3, estimate_k_d=estimate)
        _, error, rig = _run(loop, params, Triangle(1.0, 5.0), 0.3, limit_v=limit_v)
        found[estimate] = (pi2_law.saturation_recovery(error, saturating, SAMPLE_TIME_S, BAND_V),
                           rig.controller_state[S["k_d_estimate"]] / K_D)
    (peaks, settling), _ = found[False]
    print(peaks, settling, found[True][1])
    assert np.all(peaks > 0.07) and np.all(settling > 0.005)
    assert found[True][1] < 0.9


def test_optimal_tuning_beats_nominal_at_50_hz_with_a_feedforward_error(analysis):
    """Sec. 5 / Fig. 5 with the feed-forward gain 10 % short (K_d estimate frozen 11 % high):
    measured 65.6 nm nominal, 20.5 nm optimal (rig triangle, error ρ - y)."""
    rms = {}
    for name, loop in (("nominal", analysis.nominal_loop), ("optimal", analysis.pi2_loop)):
        params = _params(loop, k_d_initial=K_D / 0.9, estimate_k_d=False, beta_k_v=5.0)
        _, error, _ = _run(loop, params, Triangle(1.0, 50.0), 0.3)
        rms[name] = np.sqrt(np.mean(error[int(0.1 / SAMPLE_TIME_S):] ** 2))
    print({k: f"{1e3 * v:.1f} nm" for k, v in rms.items()})
    assert 0.05 < rms["nominal"] < 0.08
    assert rms["optimal"] < 0.03
    assert rms["optimal"] < rms["nominal"] / 2.5
