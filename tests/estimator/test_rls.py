"""Tests of the RLS resonance trackers (seed 001, Secs. 3 and 5.1) and of our delta-operator one.

Data come from the rig's sample loop in open loop with the seed 001 stage (eq. 1: unit gain,
``zeta = 0.01``, 56 Hz), ``u = r1 + r2`` with ``r2`` unit-variance Gaussian noise, ideal
converters and white sensor noise at ``RMS(noiseless y) / 10**(SNR / 20)`` over the record. The
change is a set-mode event to 40 Hz (``omega_n`` and ``sigma`` together, the gain stays 1).
Settle time: from when the estimate stays within +-5 % of 40 Hz to the end of the record.
"""
from __future__ import annotations

import functools
import math

import numpy as np
import pytest

from nanopos_estimator import estimator_settings
from nanopos_estimator.block_answers import BlockEstimator
from nanopos_estimator.rls import (
    TRACKER_METHODS,
    DeltaRlsTracker,
    FfRlsTracker,
    RlsTracker,
    VffRlsTracker,
    arx_to_modal,
    delta_to_modal,
    make_settings,
    track_resonance,
)
from nanopos_plant.daq import Converter, DaqChain
from nanopos_plant.modal import ModalPlant
from nanopos_plant.payload import SetModeEvent
from nanopos_plant.reference import Constant, Step
from nanopos_rig.sample_loop import SampleLoop

SAMPLE_TIME_S = 1e-4
OMEGA_BEFORE = 2 * math.pi * 56.0
OMEGA_AFTER = 2 * math.pi * 40.0
ZETA = 0.01
CHANGE_S = 0.5
DURATION_S = 1.5
TRACKERS = {"rls": RlsTracker, "ff_rls": FfRlsTracker, "vff_rls": VffRlsTracker,
            "delta_rls": DeltaRlsTracker}
STEP = Step(amplitude_v=1.0, start_s=0.1)


def _simulate(reference, noise_std_v, seed, change_s, duration_s):
    plant = ModalPlant.from_arrays([OMEGA_BEFORE], [ZETA], [OMEGA_BEFORE])
    events = [] if change_s is None else [
        SetModeEvent(change_s, 1, omega_n_rad_s=OMEGA_AFTER, sigma=OMEGA_AFTER)]
    daq = DaqChain(dac=Converter(0), adc=Converter(0), sensor_noise_std_v=noise_std_v)
    loop = SampleLoop(plant, daq, SAMPLE_TIME_S, reference, seed=seed, events=events,
                      identification_std_v=1.0)
    block = loop.run_block(int(round(duration_s / SAMPLE_TIME_S)))
    return block.actuator_v, block.sensor_v


@functools.lru_cache(maxsize=None)
def record(snr_db, seed=0, change_s=CHANGE_S, duration_s=DURATION_S, reference=STEP):
    """``(u, y)`` of an open-loop identification run; ``snr_db=None`` is noiseless."""
    u, y = _simulate(reference, 0.0, seed, change_s, duration_s)
    if snr_db is None:
        return u, y
    std = float(np.sqrt(np.mean(y**2))) / 10.0 ** (snr_db / 20.0)
    return _simulate(reference, std, seed, change_s, duration_s)


def settle_time_s(track, change_s=CHANGE_S):
    f_hz = track.omega_n_rad_s / (2 * math.pi)
    outside = np.nonzero((track.time_s >= change_s) & ~(np.abs(f_hz - 40.0) <= 2.0))[0]
    if outside.size and outside[-1] == f_hz.size - 1:
        return math.inf
    return float(track.time_s[outside[-1] + 1]) - change_s if outside.size else 0.0


# --- the model and its inversion ---------------------------------------------------------

def test_eq12_coefficients_invert_to_the_mode():
    """Eq. 12 at t_s = 1e-4, xi = 0.01: the denominator gives omega_s back, exactly."""
    t_a, w, xi = 2.0 / SAMPLE_TIME_S, OMEGA_BEFORE, ZETA
    d = t_a**2 + 2 * xi * w * t_a + w**2
    a1, a2 = (2 * w**2 - 2 * t_a**2) / d, (t_a**2 - 2 * xi * w * t_a + w**2) / d
    b_sum = 4 * w**2 / d
    omega, zeta, sigma = arx_to_modal(a1, a2, b_sum, SAMPLE_TIME_S)
    assert omega == pytest.approx(w, rel=1e-9)
    assert zeta == pytest.approx(xi, rel=1e-7)
    assert sigma == pytest.approx(w, rel=1e-9)      # unit gain: sigma**2 = omega**2
    assert all(math.isnan(v) for v in arx_to_modal(-2.5, 1.0, 1.0, SAMPLE_TIME_S))


def test_delta_model_maps_zero_order_hold_poles_exactly():
    w, zeta, h = OMEGA_AFTER, 0.02, SAMPLE_TIME_S
    pole = complex(-zeta * w, w * math.sqrt(1 - zeta**2))
    z = np.exp(pole * h)
    a1, a2 = -2 * z.real, abs(z) ** 2
    alpha_1, alpha_0 = (a1 + 2) / h, (1 + a1 + a2) / h**2
    omega, zeta_back, sigma = delta_to_modal(alpha_1, alpha_0, 2.0 * alpha_0, h)
    assert omega == pytest.approx(w, rel=1e-9)
    assert zeta_back == pytest.approx(zeta, rel=1e-7)
    assert sigma == pytest.approx(w * math.sqrt(2.0), rel=1e-9)


@pytest.mark.parametrize("method", TRACKER_METHODS)
def test_resonance_recovered_on_a_noiseless_plant(method):
    u, y = record(None, change_s=None, duration_s=0.5)
    track = track_resonance(u, y, SAMPLE_TIME_S, method)
    final = track.omega_n_rad_s[-1000:]
    assert np.all(np.abs(final / OMEGA_BEFORE - 1) < 5e-3)
    assert track.estimates
    late = [e for e in track.estimates if e.time_s > 0.2]
    assert late and all(abs(e.omega_n_rad_s / OMEGA_BEFORE - 1) < 5e-3 for e in late)
    assert all(abs(e.zeta / ZETA - 1) < 0.05 for e in late)
    assert all(abs(e.sigma / OMEGA_BEFORE - 1) < 5e-3 for e in late)


# --- tracking the 56 -> 40 Hz change ------------------------------------------------------

@pytest.mark.parametrize("method", ["ff_rls", "vff_rls"])
def test_ff_and_vff_track_the_change_at_high_snr(method):
    u, y = record(90.0)
    track = track_resonance(u, y, SAMPLE_TIME_S, method)
    settle = settle_time_s(track)
    print(f"\n{method} at 90 dB: settles {settle * 1e3:.1f} ms after the change")
    assert settle < 0.07                                # paper: 28-48 ms (FF), 14-28 ms (VFF)
    after = [e for e in track.estimates if e.time_s > CHANGE_S + settle]
    assert after and all(abs(e.omega_n_rad_s / OMEGA_AFTER - 1) < 0.05 for e in after)
    late = [e for e in after if e.time_s > CHANGE_S + 0.2]
    assert late and all(abs(e.omega_n_rad_s / OMEGA_AFTER - 1) < 0.01 for e in late)


def test_vff_settles_no_later_than_ff_at_the_same_lambda_min():
    """Eq. 10 with its sign read as ``f_0 - f_a arctan(g E_m)``: a large error lowers lambda.
    (With the printed ``+`` VFF is the slower of the two.)"""
    for seed in range(5):
        u, y = record(90.0, seed)
        ff, vff = (settle_time_s(track_resonance(u, y, SAMPLE_TIME_S, m))
                   for m in ("ff_rls", "vff_rls"))
        assert vff <= ff, seed


def test_plain_rls_does_not_track_the_change():
    u, y = record(90.0)
    track = track_resonance(u, y, SAMPLE_TIME_S, "rls")
    assert settle_time_s(track) == math.inf
    assert track.omega_n_rad_s[-1] > 1.1 * OMEGA_AFTER


def test_arx_fit_is_lost_in_noise_at_40_db():
    """The reason for the delta tracker: the FF-RLS fit of eq. 12 that settles on 40 Hz at
    90 dB is lost in the noise at 40 dB on the same run (same seed, 316 times the sensor
    noise). It keeps fitting, but its estimate wanders tens of Hz around, never settles and is
    never accepted after the change."""
    u, y = record(90.0)
    clean = track_resonance(u, y, SAMPLE_TIME_S, "ff_rls")
    u, y = record(40.0)
    noisy = track_resonance(u, y, SAMPLE_TIME_S, "ff_rls")
    late = clean.time_s >= CHANGE_S + 0.2            # the same samples in both tracks
    clean_hz = clean.omega_n_rad_s[late] / (2 * math.pi)
    noisy_hz = noisy.omega_n_rad_s[late] / (2 * math.pi)
    # at 90 dB the tracker works: settled within 70 ms, on 40 Hz, steady
    assert settle_time_s(clean) < 0.07
    assert np.all(np.abs(clean_hz / 40.0 - 1) < 0.01) and np.std(clean_hz) < 0.1
    # at 40 dB: the fit runs (a damped mode at most samples), but far off and wandering
    assert np.isfinite(noisy_hz).mean() > 0.5
    finite = noisy_hz[np.isfinite(noisy_hz)]
    assert np.std(finite) > 5.0                      # Hz; 50 times the 90 dB spread
    assert np.mean(np.abs(finite / 40.0 - 1) > 0.05) > 0.5
    assert settle_time_s(noisy) == math.inf
    assert not [e for e in noisy.estimates if e.time_s > CHANGE_S]


@pytest.mark.parametrize("reference", [STEP, Constant(0.0)], ids=["step", "noise_only"])
def test_delta_settles_within_30_ms_at_40_db_in_every_seed(reference):
    settles = []
    for seed in range(5):
        u, y = record(40.0, seed, reference=reference)
        track = track_resonance(u, y, SAMPLE_TIME_S, "delta_rls")
        settles.append(settle_time_s(track))
        accepted = [e for e in track.estimates if e.time_s > CHANGE_S + 0.03]
        assert accepted and all(abs(e.omega_n_rad_s / OMEGA_AFTER - 1) < 0.01
                                for e in accepted)
    print(f"\ndelta at 40 dB: settles {np.round(np.array(settles) * 1e3, 1)} ms after the change")
    assert max(settles) <= 0.030


def test_vff_forgetting_factor_stays_within_its_bounds():
    for snr_db in (40.0, 90.0):
        u, y = record(snr_db)
        lam = track_resonance(u, y, SAMPLE_TIME_S, "vff_rls", min_forgetting_factor=0.97,
                              rate_gain=1e4).forgetting_factor
        assert np.all(lam >= 0.97 - 1e-12) and np.all(lam <= 1.0)
        assert lam.min() < 0.975 and lam.max() > 0.995    # eq. 10 uses the whole range


# --- API, settings, robustness -----------------------------------------------------------

@pytest.mark.parametrize("method", TRACKER_METHODS)
def test_block_size_does_not_change_the_result(method):
    u, y = record(90.0, duration_s=0.8)
    whole = TRACKERS[method](SAMPLE_TIME_S)
    reference = whole.update(u, y)
    assert len(reference) >= 10
    for block in (1, 30, 300):
        tracker = TRACKERS[method](SAMPLE_TIME_S)
        split = []
        for k in range(0, len(u), block):
            split += tracker.update(u[k:k + block], y[k:k + block])
        assert len(split) == len(reference)
        for a, b in zip(split, reference):
            assert a.sample_index == b.sample_index
            for name in ("omega_n_rad_s", "sigma", "zeta", "operation_time_s",
                         "convergence_ratio", "misfit", "excitation", "forgetting_factor"):
                assert getattr(a, name) == pytest.approx(getattr(b, name), rel=1e-9), name
        assert tracker.forgetting_factor == pytest.approx(whole.forgetting_factor, rel=1e-12)
        assert tracker.running.omega_n_rad_s == pytest.approx(whole.running.omega_n_rad_s,
                                                              rel=1e-9)
        assert tracker.restart_counts == whole.restart_counts


def test_unknown_setting_is_refused_by_name():
    with pytest.raises(ValueError, match="'memory_time_s'"):
        FfRlsTracker(SAMPLE_TIME_S, memory_time_s=0.01)     # a delta setting, not FF's
    with pytest.raises(ValueError, match="'lambda_min'"):
        track_resonance(np.zeros(10), np.zeros(10), SAMPLE_TIME_S, "vff_rls", lambda_min=0.9)
    with pytest.raises(ValueError, match="'method'"):
        VffRlsTracker(SAMPLE_TIME_S, method="ff_rls")
    with pytest.raises(ValueError, match="'kalman'"):
        track_resonance(np.zeros(10), np.zeros(10), SAMPLE_TIME_S, "kalman")


@pytest.mark.parametrize("method, key, value", [
    ("ff_rls", "forgetting_factor", 0.0), ("ff_rls", "forgetting_factor", 1.01),
    ("vff_rls", "min_forgetting_factor", 1.0), ("vff_rls", "rate_gain", -1.0),
    ("vff_rls", "rate_gain", math.nan), ("rls", "initial_covariance", math.inf),
    ("rls", "tolerance", "0.01"), ("rls", "check_window_s", 1e-4),
    ("rls", "min_excitation", 0.0), ("rls", "max_frequency_hz", 6000.0),
    ("rls", "min_frequency_hz", True), ("delta_rls", "memory_time_s", 1e-5),
    ("delta_rls", "detection_ratio", 0.5), ("delta_rls", "prefilter_cutoff_hz", 5000.0),
    ("delta_rls", "prefilter_order", 4.0), ("delta_rls", "prefilter_order", 9),
])
def test_invalid_setting_value_is_refused_with_key_and_value(method, key, value):
    with pytest.raises(ValueError) as info:
        TRACKERS[method](SAMPLE_TIME_S, **{key: value})
    message = str(info.value)
    assert key in message and repr(value) in message and "\n" not in message


def test_invalid_sample_time_and_blocks():
    for bad in (0.0, -1.0, math.nan, math.inf):
        with pytest.raises(ValueError, match="sample_time_s"):
            DeltaRlsTracker(bad)
    with pytest.raises(ValueError, match="equal length"):
        RlsTracker(SAMPLE_TIME_S).update(np.zeros(3), np.zeros(4))
    settings = make_settings("ff_rls", SAMPLE_TIME_S)
    assert settings.forgetting_factor == 0.995 and settings.memory_time_s is None
    assert settings.max_frequency_hz == pytest.approx(2500.0)


def test_non_finite_input_is_skipped_and_never_accepted():
    u, y = record(90.0, change_s=None, duration_s=0.6)
    u, y = u.copy(), y.copy()
    y[2000:2005] = np.nan
    u[4000] = np.inf
    for method, cls in TRACKERS.items():
        tracker = cls(SAMPLE_TIME_S)
        estimates = []
        for k in range(0, len(u), 30):
            estimates += tracker.update(u[k:k + 30], y[k:k + 30])
            if k == 3990:
                assert "non-finite input or fit at sample 4000" in tracker.last_reset_reason
        assert tracker.restart_counts["non_finite"] == 2, method
        assert all(math.isfinite(v) and v > 0 for e in estimates
                   for v in (e.omega_n_rad_s, e.sigma, e.zeta))
        assert all(not 2000 <= e.sample_index < 2005 + 5 for e in estimates)
        after = [e for e in estimates if e.sample_index > 4500]
        if method != "rls":
            assert after and all(abs(e.omega_n_rad_s / OMEGA_BEFORE - 1) < 0.01 for e in after)


@pytest.mark.parametrize("case", ["zeros", "constant", "huge", "tiny", "nan", "no_input"])
def test_degenerate_input_never_yields_non_finite_estimates(case):
    rng = np.random.default_rng(3)
    n = 4000
    u, y = {
        "zeros": (np.zeros(n), np.zeros(n)),
        "constant": (np.full(n, 0.2), np.full(n, 0.1)),
        "huge": (1e150 * rng.standard_normal(n), 1e150 * rng.standard_normal(n)),
        "tiny": (1e-150 * rng.standard_normal(n), 1e-150 * rng.standard_normal(n)),
        "nan": (np.full(n, np.nan), rng.standard_normal(n)),
        "no_input": (np.zeros(n), record(40.0, change_s=None, duration_s=0.4)[1]),
    }[case]
    for method, cls in TRACKERS.items():
        tracker = cls(SAMPLE_TIME_S)
        estimates = tracker.update(u, y)
        for e in estimates:
            assert all(math.isfinite(v) and v > 0 for v in (e.omega_n_rad_s, e.sigma, e.zeta))
            assert 2 * math.pi <= e.omega_n_rad_s <= 2 * math.pi * 2500.0
        if case in ("zeros", "nan", "no_input"):
            assert estimates == [], method
        assert tracker.restarts >= 1


def test_running_values_reset_and_restarts():
    u, y = record(60.0, change_s=None, duration_s=0.4)
    tracker = DeltaRlsTracker(SAMPLE_TIME_S)
    assert math.isnan(tracker.running.omega_n_rad_s) and tracker.forgetting_factor == 1.0
    estimates = tracker.update(u[:3000], y[:3000])
    running = tracker.running
    assert abs(running.omega_n_rad_s / OMEGA_BEFORE - 1) < 0.01
    assert running.window_time_s <= tracker.settings.check_window_s
    assert estimates and estimates[0].time_s == pytest.approx(
        estimates[0].sample_index * SAMPLE_TIME_S)
    counts = tracker.restart_counts
    assert counts["accepted"] == len(estimates) and tracker.restarts == sum(counts.values())
    assert all(e.convergence_ratio <= tracker.settings.tolerance for e in estimates)
    tracker.reset("mode changed")
    assert tracker.last_reset_reason == "mode changed"
    assert tracker.restart_counts["requested"] == 1
    assert math.isnan(tracker.running.omega_n_rad_s) and tracker.forgetting_factor == 1.0
    assert tracker.update(u[3000:], y[3000:])


def test_block_estimator_uses_the_tracker_like_the_algebraic_one():
    """The estimator node's block logic takes the tracker as it takes the algebraic one."""
    u, y = record(40.0, change_s=None, duration_s=0.3)
    blocks = BlockEstimator("delta_rls", {"memory_time_s": 0.05})
    answers = [blocks.answer(i, k, SAMPLE_TIME_S, 1, u[k:k + 100], y[k:k + 100])
               for i, k in enumerate(range(0, len(u), 100))]
    converged = [a for a in answers if a.converged]
    assert len(converged) >= 10
    assert all(abs(a.omega_n_rad_s / OMEGA_BEFORE - 1) < 0.01 for a in converged)
    assert estimator_settings.estimator_settings(
        {"method": "delta_rls", "settings": '{"memory_time_s": 0.02}'})[0] == "delta_rls"
    with pytest.raises(ValueError, match="'memory'"):
        estimator_settings.estimator_settings({"method": "delta_rls",
                                               "settings": '{"memory": 0.02}'})
