"""Tests of ``nanopos_plant.frf``: the H1 estimate against known systems (an FIR filter's
exact response, the coherence of a known noise level), the report's Welch variant against
scipy's own spectra, and chirp detection on analytic references."""
from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import signal

from nanopos_plant.frf import (
    ChirpSegment,
    detect_chirps,
    frf_h1,
    frf_welch,
    sweep_window_stop,
    welch_segment_samples,
)
from nanopos_plant.reference import Chirp, Sine, Step, Triangle

TS_S = 1.0 / 30000.0


# --- H1 -------------------------------------------------------------------------------------

def test_h1_of_a_periodic_input_is_the_filter_response_exactly():
    """Whole periods of a periodic input through an FIR filter, rectangular window: every bin is
    the filter's response (circular steady state), and the coherence is 1."""
    rng = np.random.default_rng(1)
    n_period, periods = 256, 6
    b = np.array([0.2, 0.5, -0.3, 0.1])
    period = rng.standard_normal(n_period)
    u = np.tile(period, periods)
    y = signal.lfilter(b, [1.0], u)
    frf = frf_h1(u[n_period:], y[n_period:], 1e-3, segment_samples=n_period, window="boxcar",
                 overlap=0.0)
    _, expected = signal.freqz(b, worN=frf.frequency_hz, fs=1e3)
    assert frf.segments == periods - 1
    np.testing.assert_allclose(frf.response, expected, rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(frf.coherence, 1.0, atol=1e-10)


def test_h1_coherence_falls_with_output_noise_as_predicted():
    """White input, output noise of known level: gamma**2 = S_clean / (S_clean + S_noise)
    (here 0.5 for a unit gain and equal powers), within the averaging spread."""
    rng = np.random.default_rng(2)
    u = rng.standard_normal(2 ** 16)
    y = u + rng.standard_normal(u.size)
    frf = frf_h1(u, y, 1e-3, segment_samples=256)
    inside = frf.frequency_hz > 0
    assert np.mean(frf.coherence[inside]) == pytest.approx(0.5, abs=0.02)
    assert np.mean(np.abs(frf.response[inside])) == pytest.approx(1.0, abs=0.02)


@pytest.mark.parametrize("kwargs, match", [
    (dict(actuator_v=np.zeros(10), sensor_v=np.zeros(9)), "equal length"),
    (dict(actuator_v=np.r_[np.zeros(9), np.nan], sensor_v=np.zeros(10)), "finite"),
    (dict(actuator_v=np.zeros(10), sensor_v=np.zeros(10), segment_samples=11), "segment_samples"),
    (dict(actuator_v=np.zeros(10), sensor_v=np.zeros(10), overlap=1.0), "overlap"),
    (dict(actuator_v=np.zeros(10), sensor_v=np.zeros(10), sample_time_s=0.0), "sample_time_s"),
])
def test_h1_refuses_bad_input_by_name(kwargs, match):
    kwargs.setdefault("sample_time_s", 1e-3)
    with pytest.raises(ValueError, match=match):
        frf_h1(**kwargs)


@pytest.mark.parametrize("size", [40, 255, 1000, 6000, 20001])
def test_welch_variant_is_scipys_h1_with_its_default_segments(size):
    """``frf_welch`` is what the report computed before it used ``frf_h1``: scipy's csd over
    welch (Hann, half a segment of overlap, each segment's mean removed) and scipy's
    coherence, with the segment the power of two nearest half the record (256 .. record)."""
    rng = np.random.default_rng(size)
    u = rng.standard_normal(size) + 0.3
    y = signal.lfilter([0.2, 0.5, -0.3], [1.0, -0.4], u) + 0.05 * rng.standard_normal(size)
    nperseg = min(size, max(256, 2 ** round(math.log2(size / 2))))
    assert welch_segment_samples(size) == nperseg
    f_ref, p_uy = signal.csd(u, y, fs=1 / TS_S, nperseg=nperseg)
    _, p_uu = signal.welch(u, fs=1 / TS_S, nperseg=nperseg)
    _, coherence = signal.coherence(u, y, fs=1 / TS_S, nperseg=nperseg)
    f_hz, response, gamma2 = frf_welch(u, y, TS_S)
    np.testing.assert_array_equal(f_hz, f_ref)
    np.testing.assert_array_equal(response, p_uy / p_uu)
    np.testing.assert_allclose(gamma2, coherence, rtol=1e-12, atol=1e-15)


# --- chirps ---------------------------------------------------------------------------------

@pytest.mark.parametrize("reference", [
    Chirp(0.1, 50.0, 5000.0, 0.5, start_s=0.1),
    Chirp(0.1, 4000.0, 200.0, 0.5, start_s=0.1),
    Chirp(0.1, 10.0, 8000.0, 0.5, method="logarithmic", start_s=0.1),
], ids=["linear up", "linear down", "logarithmic"])
def test_detect_chirps_finds_the_sweep(reference):
    """Start and end within a period (at the frequency there) of the sweep's; the band from
    the frequency of the first and last full period (a fast sweep moves a lot in a period
    at its low end)."""
    t = np.arange(int(0.8 / TS_S)) * TS_S
    (segment,) = detect_chirps(reference.evaluate(t), TS_S)
    assert segment.start * TS_S == pytest.approx(0.1, abs=1 / reference.start_hz)
    assert segment.stop * TS_S == pytest.approx(0.6, abs=1 / reference.stop_hz)
    low, high = sorted((reference.start_hz, reference.stop_hz))
    assert low < segment.band_hz[0] < 3 * low
    assert segment.band_hz[1] == pytest.approx(high, rel=0.02)
    assert (segment.stop_hz > segment.start_hz) == (reference.stop_hz > reference.start_hz)


@pytest.mark.parametrize("reference", [Triangle(0.2, 35.0), Sine(0.1, 700.0), Step(0.2, 0.1)],
                         ids=["triangle", "sine", "step"])
def test_detect_chirps_ignores_references_that_do_not_sweep(reference):
    t = np.arange(int(0.5 / TS_S)) * TS_S
    assert detect_chirps(reference.evaluate(t), TS_S) == []


def test_sweep_window_ends_at_the_next_crossing_or_a_quarter_sweep_later():
    """After a 0.2 s sweep ending at 0.22 s: the quiet tail is taken up to a quarter of the
    sweep (0.05 s); a sine that starts at 0.23 s ends the window at its first crossing; a
    record that ends sooner ends it."""
    t = np.arange(int(0.5 / TS_S)) * TS_S
    chirp = Chirp(0.1, 100.0, 3000.0, 0.2, start_s=0.02).evaluate(t)
    (segment,) = detect_chirps(chirp, TS_S)
    assert sweep_window_stop(chirp, segment) == segment.stop + (segment.stop - segment.start) // 4
    followed = chirp + np.where(t >= 0.23, Sine(0.1, 1000.0).evaluate(t - 0.23), 0.0)
    (segment,) = detect_chirps(followed, TS_S)[:1]
    assert sweep_window_stop(followed, segment) == pytest.approx(0.23 / TS_S, abs=2)
    cut = chirp[:segment.stop + 10]
    assert sweep_window_stop(cut, ChirpSegment(segment.start, segment.stop, 0.0, 0.0)) \
        == segment.stop + 10
