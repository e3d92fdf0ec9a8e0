"""Tests of the algebraic estimator (seed 000, Sec. II) against the emulated stage.

Every accuracy test compares the estimates with the plant's true mode-1 parameters. Data come
from the rig's sample loop in open loop (``u = r``) with ideal converters and white sensor noise.
SNR: the noise standard deviation is the RMS of the noiseless sensor signal over the analysis
window divided by ``10**(SNR/20)``.
"""
from __future__ import annotations

import functools
import math

import numpy as np
import pytest

from nanopos_estimator.algebraic import (
    MAX_WINDOW_SAMPLES,
    VARIANTS,
    AlgebraicEstimator,
    _window_moments,
    convergence_trace,
    estimate_parameters,
    make_settings,
)
from nanopos_plant.daq import Converter, DaqChain
from nanopos_plant.modal import ModalPlant, payload_scaled
from nanopos_plant.payload import SetModeEvent
from nanopos_plant.presets import load_plant
from nanopos_plant.reference import Step, Triangle
from nanopos_rig.sample_loop import SampleLoop

SAMPLE_TIME_S = 1.0 / 30000.0
STEP = Step(amplitude_v=0.2)
TRIANGLE = Triangle(amplitude_v=0.2, frequency_hz=35.0)
SEEDS = range(5)


def _samples(duration_s: float) -> int:
    return int(round(duration_s / SAMPLE_TIME_S))


def _run(plant, reference, n_samples, noise_std_v, seed, events=()):
    daq = DaqChain(dac=Converter(bits=0), adc=Converter(bits=0), sensor_noise_std_v=noise_std_v)
    block = SampleLoop(plant, daq, SAMPLE_TIME_S, reference, seed=seed,
                       events=list(events)).run_block(n_samples)
    return block.actuator_v, block.sensor_v


@functools.lru_cache(maxsize=None)
def record(preset: str, reference, duration_s: float, snr_db: float | None, seed: int = 0,
           snr_window_s: float | None = None):
    """``(u, y, plant)`` of an open-loop run; the SNR is taken over ``snr_window_s`` (whole run
    if None)."""
    plant = load_plant(preset)
    n = _samples(duration_s)
    std = 0.0
    if snr_db is not None:
        _, clean = _run(plant, reference, n, 0.0, seed)
        window = clean[:_samples(snr_window_s)] if snr_window_s else clean
        std = float(np.sqrt(np.mean(window**2))) / 10.0 ** (snr_db / 20.0)
    u, y = _run(plant, reference, n, std, seed)
    return u, y, plant


def errors_percent(estimates, mode):
    """|relative error| in % of omega_n, sigma, zeta per estimate (rows)."""
    return np.array([[abs(e.omega_n_rad_s / mode.omega_n_rad_s - 1.0) * 100.0,
                      abs(e.sigma / mode.sigma - 1.0) * 100.0,
                      abs(e.zeta / mode.zeta - 1.0) * 100.0] for e in estimates]).reshape(-1, 3)


def accepted(estimates, t0_s, t1_s):
    return [e for e in estimates if t0_s <= e.time_s < t1_s]


# --- API, settings, robustness -----------------------------------------------------------

def test_block_size_does_not_change_the_estimates():
    u, y, _ = record("seed000_x", STEP, 0.1, 60.0, 0, 0.05)
    whole = estimate_parameters(u, y, SAMPLE_TIME_S)
    assert len(whole) >= 5
    for block in (1, 30, 300):
        estimator = AlgebraicEstimator(SAMPLE_TIME_S)
        split = []
        for k in range(0, len(u), block):
            split += estimator.update(u[k:k + block], y[k:k + block])
        assert len(split) == len(whole)
        for a, b in zip(split, whole):
            assert a.sample_index == b.sample_index
            for name in ("omega_n_rad_s", "sigma", "zeta", "operation_time_s",
                         "convergence_ratio", "misfit", "excitation"):
                assert getattr(a, name) == pytest.approx(getattr(b, name), rel=1e-9), name


def test_unknown_setting_is_refused_by_name():
    with pytest.raises(ValueError, match="'tolerence'"):
        AlgebraicEstimator(SAMPLE_TIME_S, tolerence=1e-3)
    with pytest.raises(ValueError, match="'lambda_1'"):
        estimate_parameters(np.zeros(10), np.zeros(10), SAMPLE_TIME_S, lambda_1=0.5)


@pytest.mark.parametrize("key, value", [
    ("ewma_weight", 0.0), ("ewma_weight", 1.5), ("ewmstd_weight", math.nan),
    ("tolerance", -1e-3), ("tolerance", math.inf), ("reset_time_s", 0.0),
    ("max_misfit", 0.0), ("min_excitation", -1.0), ("zeta_tolerance", "0.1"),
    ("integration_order", 5), ("integration_order", 3.0), ("integration", "euler"),
    ("input_hold", "zoh"), ("variant", "best"), ("convergence", "moving"),
    ("window_samples", 1), ("window_samples", MAX_WINDOW_SAMPLES + 1), ("window_samples", 12.0),
    ("window_samples", True),
])
def test_invalid_setting_value_is_refused_with_key_and_value(key, value):
    with pytest.raises(ValueError) as info:
        AlgebraicEstimator(SAMPLE_TIME_S, **{key: value})
    message = str(info.value)
    assert key in message and repr(value) in message and "\n" not in message


def test_invalid_sample_time_and_blocks():
    for bad in (0.0, -1.0, math.nan, math.inf):
        with pytest.raises(ValueError, match="sample_time_s"):
            AlgebraicEstimator(bad)
    with pytest.raises(ValueError, match="reset_time_s"):
        AlgebraicEstimator(SAMPLE_TIME_S, reset_time_s=SAMPLE_TIME_S)
    with pytest.raises(ValueError, match="equal length"):
        AlgebraicEstimator(SAMPLE_TIME_S).update(np.zeros(3), np.zeros(4))


def test_variants_are_selectable_and_overridable():
    paper = make_settings(variant="paper")
    assert (paper.integration, paper.input_hold, paper.integration_order) == (
        "trapezoidal", "linear", 2)
    assert paper.min_excitation is None and paper.max_misfit is None
    assert paper.zeta_tolerance is None
    refined = make_settings()
    assert refined.variant == "refined" and refined.reset_time_s == 0.015
    assert make_settings(variant="paper", integration="adams_moulton").integration == \
        "adams_moulton"
    assert set(VARIANTS) == {"refined", "paper", "fast"}
    assert refined.convergence == paper.convergence == "ewma"
    fast = make_settings(variant="fast")
    assert (fast.convergence, fast.window_samples) == ("moving_window", 11)
    assert make_settings(convergence="moving_window", window_samples=20).window_samples == 20


def test_non_finite_input_reinitiates_and_never_yields_non_finite_estimates():
    u, y, plant = record("seed000_x", STEP, 0.06, 60.0, 1, 0.05)
    y = y.copy()
    y[150:155] = np.nan
    u = u.copy()
    u[450] = np.inf
    estimator = AlgebraicEstimator(SAMPLE_TIME_S)
    estimates = []
    for k in range(0, len(u), 30):
        estimates += estimator.update(u[k:k + 30], y[k:k + 30])
        if k == 450:
            assert "non-finite input at sample 450" in estimator.last_reset_reason
    assert estimator.restart_counts["non_finite"] == 2
    assert all(math.isfinite(v) for e in estimates
               for v in (e.omega_n_rad_s, e.sigma, e.zeta, e.operation_time_s))
    # No window spans a gap, and estimation resumes after it.
    for e in estimates:
        start = e.sample_index - round(e.operation_time_s / SAMPLE_TIME_S)
        assert not (start < 155 and e.sample_index >= 150)
        assert not (start <= 450 <= e.sample_index)
    after = [e for e in estimates if e.sample_index > 450]
    assert len(after) >= 3
    assert errors_percent(after, plant.modes[0])[:, 0].max() < 1.0


@pytest.mark.parametrize("case", ["zeros", "constant", "huge", "tiny", "white_noise"])
def test_degenerate_input_never_yields_non_finite_estimates(case):
    rng = np.random.default_rng(3)
    n = 3000
    u, y = {
        "zeros": (np.zeros(n), np.zeros(n)),
        "constant": (np.full(n, 0.2), np.full(n, 0.1)),
        "huge": (1e150 * rng.standard_normal(n), 1e150 * rng.standard_normal(n)),
        "tiny": (1e-150 * rng.standard_normal(n), 1e-150 * rng.standard_normal(n)),
        "white_noise": (rng.standard_normal(n), rng.standard_normal(n)),
    }[case]
    for variant in ("refined", "paper"):
        estimator = AlgebraicEstimator(SAMPLE_TIME_S, variant=variant)
        for e in estimator.update(u, y):
            assert all(math.isfinite(v) and v > 0 for v in (e.omega_n_rad_s, e.sigma, e.zeta))
        assert estimator.restarts >= 1
    assert estimate_parameters(u, y, SAMPLE_TIME_S) == []


def test_running_values_reset_and_restarts():
    u, y, _ = record("seed000_x", STEP, 0.06, 60.0, 0, 0.05)
    estimator = AlgebraicEstimator(SAMPLE_TIME_S)
    estimator.update(u[:2], y[:2])
    running = estimator.running
    assert math.isnan(running.omega_n_rad_s) and running.window_time_s == pytest.approx(
        SAMPLE_TIME_S)
    estimator.update(u[2:30], y[2:30])
    running = estimator.running
    assert all(math.isfinite(v) for v in (running.omega_n_rad_s, running.sigma, running.zeta,
                                          running.convergence_ratio))
    assert running.window_time_s == pytest.approx(29 * SAMPLE_TIME_S)
    estimator.reset("mode changed")
    assert estimator.last_reset_reason == "mode changed"
    assert estimator.restarts == 1 and math.isnan(estimator.running.omega_n_rad_s)
    estimates = estimator.update(u[30:], y[30:])
    assert estimates and estimator.restarts >= 1 + len(estimates)
    assert estimates[0].time_s == pytest.approx(estimates[0].sample_index * SAMPLE_TIME_S)
    assert estimates[0].sample_index > 30 + 30


# --- the method on exact data ------------------------------------------------------------

def test_one_mode_plant_is_identified_exactly():
    """Eq. 1 holds exactly: with a strict criterion only the discretisation error is left."""
    mode = load_plant("seed000_x").modes[0]
    plant = ModalPlant((mode,))
    for reference, duration_s in ((STEP, 0.03), (TRIANGLE, 0.1)):
        u, y = _run(plant, reference, _samples(duration_s), 0.0, 0)
        err = errors_percent(estimate_parameters(u, y, SAMPLE_TIME_S, tolerance=2e-4), mode)
        assert len(err) >= 10
        assert err[:, 0].mean() < 0.02 and err[:, 1].mean() < 0.02
        assert err[:, 0].max() < 0.1 and err[:, 2].mean() < 2.0


def test_paper_discretisation_biases_the_one_mode_estimate():
    """The trapezoidal rule on y and the linear input of the paper variant leave an error
    falling with the square of the sample time; at 30 kHz it wrecks zeta on a triangle."""
    mode = load_plant("seed000_x").modes[0]
    u, y = _run(ModalPlant((mode,)), TRIANGLE, _samples(0.1), 0.0, 0)
    paper = errors_percent(estimate_parameters(u, y, SAMPLE_TIME_S, variant="paper",
                                               tolerance=2e-4), mode)
    fixed = errors_percent(estimate_parameters(u, y, SAMPLE_TIME_S, variant="paper",
                                               tolerance=2e-4, integration="adams_moulton",
                                               input_hold="zero_order"), mode)
    assert paper[:, 2].mean() > 20.0 and paper[:, 0].mean() > 0.1
    assert fixed[:, 2].mean() < 3.0 and fixed[:, 0].mean() < 0.03


# --- Table I X axis, 30 kHz --------------------------------------------------------------

def test_step_60db_x_axis():
    rows, times = [], []
    for seed in SEEDS:
        u, y, plant = record("seed000_x", STEP, 0.05, 60.0, seed, 0.05)
        estimates = accepted(estimate_parameters(u, y, SAMPLE_TIME_S), 0.0, 0.05)
        assert len(estimates) >= 8, seed
        rows.append(errors_percent(estimates, plant.modes[0]))
        times += [e.operation_time_s for e in estimates]
    err = np.vstack(rows)
    print(f"\nstep 60 dB: {len(err)} estimates, |error| mean omega_n {err[:, 0].mean():.3f} % "
          f"sigma {err[:, 1].mean():.3f} % zeta {err[:, 2].mean():.1f} %, max omega_n "
          f"{err[:, 0].max():.2f} %, operation time {np.mean(times) * 1e3:.2f} ms")
    assert err[:, 0].mean() <= 0.3
    assert err[:, 1].mean() <= 1.0
    assert np.mean(times) <= 2.0e-3
    assert err[:, 0].max() <= 3.0
    assert err[:, 2].mean() <= 20.0   # reported; the paper's figure is 14.8 %


def test_triangle_60db_x_axis_keeps_estimating_at_every_corner():
    duration_s = 0.3
    half_period_s = 0.5 / TRIANGLE.frequency_hz
    first_corner_s = 0.25 / TRIANGLE.frequency_hz
    n_corners = int((duration_s - first_corner_s) / half_period_s) + 1
    rows = []
    for seed in range(3):
        u, y, plant = record("seed000_x", TRIANGLE, duration_s, 60.0, seed)
        estimates = estimate_parameters(u, y, SAMPLE_TIME_S)
        rows.append(errors_percent(estimates, plant.modes[0]))
        # Every corner-to-corner interval, to the end of the run, holds accepted estimates.
        covered = {int((e.time_s - first_corner_s) // half_period_s) for e in estimates
                   if e.time_s >= first_corner_s}
        assert covered == set(range(n_corners)), (seed, sorted(covered))
    err = np.vstack(rows)
    print(f"\ntriangle 60 dB: {len(err)} estimates, |error| mean omega_n {err[:, 0].mean():.3f} % "
          f"sigma {err[:, 1].mean():.3f} % zeta {err[:, 2].mean():.1f} %, max omega_n "
          f"{err[:, 0].max():.2f} %")
    assert err[:, 0].mean() <= 0.5
    assert err[:, 1].mean() <= 1.5
    assert err[:, 0].max() <= 3.0


def test_no_estimate_without_excitation():
    """50-500 ms after a step the ringing has decayed: nothing may be accepted."""
    for seed in SEEDS:
        u, y, _ = record("seed000_x", STEP, 0.5, 60.0, seed, 0.05)
        estimator = AlgebraicEstimator(SAMPLE_TIME_S)
        estimates = estimator.update(u, y)
        assert accepted(estimates, 0.0, 0.05), seed
        assert accepted(estimates, 0.05, 0.5) == [], seed
        counts = estimator.restart_counts
        assert counts["timeout"] + counts["misfit"] + counts["unexcited"] >= 25


def test_no_estimate_without_excitation_noiseless():
    """Without noise the misfit check alone would let mode 4 (2325 Hz), ringing on long after
    mode 1 has died out, pass as a one-mode system; the excitation check refuses it."""
    u, y, _ = record("seed000_x", STEP, 0.5, None)
    assert accepted(estimate_parameters(u, y, SAMPLE_TIME_S), 0.05, 0.5) == []
    paper_like = estimate_parameters(u, y, SAMPLE_TIME_S, min_excitation=None)
    late = accepted(paper_like, 0.05, 0.5)
    assert late and all(e.omega_n_rad_s > 2.0 * load_plant("seed000_x").modes[0].omega_n_rad_s
                        for e in late)


def test_step_60db_y_axis():
    rows = []
    for seed in range(3):
        u, y, plant = record("seed000_y", STEP, 0.05, 60.0, seed, 0.05)
        estimates = accepted(estimate_parameters(u, y, SAMPLE_TIME_S), 0.0, 0.05)
        assert len(estimates) >= 8
        rows.append(errors_percent(estimates, plant.modes[0]))
    err = np.vstack(rows)
    print(f"\nY step 60 dB: {len(err)} estimates, |error| mean omega_n {err[:, 0].mean():.3f} % "
          f"sigma {err[:, 1].mean():.3f} % zeta {err[:, 2].mean():.1f} %")
    assert err[:, 0].mean() <= 0.4 and err[:, 1].mean() <= 1.0 and err[:, 0].max() <= 3.0


def test_estimates_track_a_payload_change():
    """50 % more moving mass on mode 1 at 0.1 s (716 Hz -> 585 Hz) during a 35 Hz triangle."""
    plant = load_plant("seed000_x")
    old = plant.modes[0]
    new = payload_scaled(old, 1.0 / 1.5)
    event = SetModeEvent(time_s=0.1, mode=1, omega_n_rad_s=new.omega_n_rad_s, zeta=new.zeta,
                         sigma=new.sigma)
    _, clean = _run(plant, TRIANGLE, _samples(0.25), 0.0, 0)
    std = float(np.sqrt(np.mean(clean**2))) / 1e3
    u, y = _run(plant, TRIANGLE, _samples(0.25), std, 0, events=[event])
    estimates = estimate_parameters(u, y, SAMPLE_TIME_S)
    before = [e for e in estimates if e.time_s < 0.1]
    after = [e for e in estimates if e.time_s - e.operation_time_s >= 0.1]
    assert len(before) >= 10 and len(after) >= 10
    assert errors_percent(before, old)[:, 0].mean() < 0.5
    err = errors_percent(after, new)
    assert err[:, 0].mean() < 0.5 and err[:, 1].mean() < 1.5 and err[:, 0].max() < 3.0
    assert after[0].time_s < 0.1 + 0.016


# --- the moving-window criterion of ref. [17] and the fast variant -------------------------

def test_window_moments_equal_numpy_on_a_stationary_sequence():
    """The kernel's two-pass window statistics against numpy's mean and std (ddof = 0)."""
    rng = np.random.default_rng(7)
    values = 0.15 * (1.0 + 1e-3 * rng.standard_normal(64))   # omega_n in per-sample units
    for count in (1, 2, 11, 64):
        mean, variance = _window_moments(values, count)
        assert mean == pytest.approx(np.mean(values[:count]), rel=1e-15)
        assert math.sqrt(variance) == pytest.approx(np.std(values[:count]), rel=1e-9, abs=1e-18)


def test_moving_window_criterion_is_the_window_mean_and_std_of_eq_11():
    """Eq. 14 under ``convergence="moving_window"``: at every sample of a window kept open,
    Z and S are numpy's mean and std of the last W raw estimates of eq. 11 (the circular
    buffer wraps many times), and nothing is reported before the buffer is full."""
    width = 12
    u, y, _ = record("seed000_x", STEP, 0.02, 60.0, 0, 0.05)
    trace = convergence_trace(u, y, SAMPLE_TIME_S, convergence="moving_window",
                              window_samples=width, tolerance=1e-12, reset_time_s=0.03)
    solvable = np.nonzero(np.isfinite(trace.omega_n_rad_s))[0]
    assert len(solvable) > 20 * width and np.all(np.diff(solvable) == 1)
    raw = trace.omega_n_rad_s[solvable]
    for j, k in enumerate(solvable):
        if j + 1 < width:
            assert math.isnan(trace.ratio[k]) and math.isnan(trace.centre_omega_n_rad_s[k])
            continue
        last = raw[j + 1 - width:j + 1]
        assert trace.centre_omega_n_rad_s[k] == pytest.approx(last.mean(), rel=1e-12)
        assert trace.ratio[k] == pytest.approx(last.std() / abs(last.mean()), rel=1e-6)


def test_ewma_criterion_trace_follows_eqs_12_and_13():
    """The trace of the default criterion is eqs. 12-13 run on the raw estimates of eq. 11,
    with Z(1) = X(1), S(1) = X(1)."""
    u, y, _ = record("seed000_x", STEP, 0.01, 60.0, 0, 0.05)
    trace = convergence_trace(u, y, SAMPLE_TIME_S, tolerance=1e-12, reset_time_s=0.03)
    lambda_1, lambda_2 = VARIANTS["refined"]["ewma_weight"], VARIANTS["refined"]["ewmstd_weight"]
    solvable = np.nonzero(np.isfinite(trace.omega_n_rad_s))[0]
    z = s2 = None
    for k in solvable:
        x = trace.omega_n_rad_s[k]
        if z is None:
            z, s2 = x, x * x
        else:
            z = lambda_1 * x + (1.0 - lambda_1) * z
            s2 = lambda_2 * (x - z) ** 2 + (1.0 - lambda_2) * s2
        assert trace.centre_omega_n_rad_s[k] == pytest.approx(z, rel=1e-9)
        assert trace.ratio[k] == pytest.approx(math.sqrt(s2) / abs(z), rel=1e-9)


def test_trace_gives_the_estimates_of_update():
    u, y, _ = record("seed000_x", STEP, 0.05, 60.0, 1, 0.05)
    for settings in ({}, {"variant": "fast"}):
        traced = convergence_trace(u, y, SAMPLE_TIME_S, **settings).estimates
        assert traced == estimate_parameters(u, y, SAMPLE_TIME_S, **settings)


def test_moving_window_block_size_does_not_change_the_estimates():
    u, y, _ = record("seed000_x", STEP, 0.1, 60.0, 0, 0.05)
    settings = dict(convergence="moving_window", window_samples=16)
    whole = estimate_parameters(u, y, SAMPLE_TIME_S, **settings)
    assert len(whole) >= 5
    for block in (1, 7, 300):
        estimator = AlgebraicEstimator(SAMPLE_TIME_S, **settings)
        split = []
        for k in range(0, len(u), block):
            split += estimator.update(u[k:k + block], y[k:k + block])
        assert split == whole


def test_moving_window_must_fill_within_the_reset_time():
    with pytest.raises(ValueError, match="window_samples=500") as info:
        AlgebraicEstimator(SAMPLE_TIME_S, convergence="moving_window", window_samples=500,
                           reset_time_s=0.015)
    assert "\n" not in str(info.value)
    AlgebraicEstimator(SAMPLE_TIME_S, window_samples=500)   # unused by the EWMA criterion


def test_moving_window_converges_on_a_step_and_waits_for_a_full_window():
    """Ref. [17]'s criterion with our filters and checks: accurate on the 60 dB step, no window
    accepted before it holds W estimates, nothing accepted without excitation."""
    width = VARIANTS["refined"]["window_samples"]
    rows, times = [], []
    for seed in SEEDS:
        u, y, plant = record("seed000_x", STEP, 0.5, 60.0, seed, 0.05)
        estimates = estimate_parameters(u, y, SAMPLE_TIME_S, convergence="moving_window")
        early = accepted(estimates, 0.0, 0.05)
        assert len(early) >= 8, seed
        assert accepted(estimates, 0.05, 0.5) == [], seed
        rows.append(errors_percent(early, plant.modes[0]))
        times += [e.operation_time_s for e in early]
    err = np.vstack(rows)
    print(f"\nmoving window W={width}, step 60 dB: {len(err)} estimates, |error| mean omega_n "
          f"{err[:, 0].mean():.3f} % sigma {err[:, 1].mean():.3f} % zeta {err[:, 2].mean():.1f} %,"
          f" operation time {np.mean(times) * 1e3:.2f} ms")
    # The first of W estimates comes at the third sample of a window (eq. 10 solvable).
    assert min(times) >= (width + 2) * SAMPLE_TIME_S - 1e-12
    assert err[:, 0].mean() <= 0.3 and err[:, 1].mean() <= 1.0 and err[:, 0].max() <= 3.0


def test_fast_variant_estimates_within_one_period():
    """The ``fast`` variant (scripts/reproduce_seed000_pareto.py): mean operation time on the
    60 dB step within one period of mode 1, omega_n still within 0.2 % on average, and none
    of the safety it trades away: no estimate without excitation, none far off."""
    mode = load_plant("seed000_x").modes[0]
    period_s = 2.0 * math.pi / mode.omega_n_rad_s
    rows, times = [], []
    for seed in SEEDS:
        u, y, plant = record("seed000_x", STEP, 0.5, 60.0, seed, 0.05)
        estimates = estimate_parameters(u, y, SAMPLE_TIME_S, variant="fast")
        early = accepted(estimates, 0.0, 0.05)
        assert len(early) >= 6, seed
        assert accepted(estimates, 0.05, 0.5) == [], seed
        rows.append(errors_percent(early, plant.modes[0]))
        times += [e.operation_time_s for e in early]
    err = np.vstack(rows)
    print(f"\nfast, step 60 dB: {len(err)} estimates, |error| mean omega_n {err[:, 0].mean():.3f}"
          f" % sigma {err[:, 1].mean():.3f} % zeta {err[:, 2].mean():.1f} %, operation time "
          f"{np.mean(times) * 1e3:.3f} ms (one period {period_s * 1e3:.3f} ms)")
    assert np.mean(times) <= period_s
    assert err[:, 0].mean() <= 0.2 and err[:, 1].mean() <= 1.0 and err[:, 0].max() <= 3.0
    u, y, _ = record("seed000_x", STEP, 0.5, None)
    assert accepted(estimate_parameters(u, y, SAMPLE_TIME_S, variant="fast"), 0.05, 0.5) == []
