"""Frequency responses measured from records: the H1 estimate with its coherence, and the
chirps (frequency sweeps) of a reference that excite one. Pure numpy/scipy.

* :func:`frf_h1`: ``H = P_uy / P_uu`` from Welch-averaged (cross) spectra of the input ``u``
  and output ``y``, with the magnitude-squared coherence ``gamma**2 = |P_uy|**2 / (P_uu P_yy)``
  (Bendat and Piersol). With segments of one period of a periodic excitation and a
  rectangular window, each bin is an exact sample of the sampled system's response in steady
  state, and the coherence measures the noise alone. ``nanopos identify``
  (``identify.identify``) fits the modes to it.
* :func:`frf_welch`: the same estimate with the segments ``nanopos report`` uses over one
  sweep (Hann, about half the record, 50 % overlap, each segment's mean removed).
* :func:`detect_chirps`: the sweeps of a reference, from its crossings of the mid-range
  level; :func:`sweep_window_stop`: where a sweep's FRF window ends (the quiet after it
  included, so that a resonance's ringing after the sweep passes is in it).

How the report reads a chirp and its FRF: docs/report.md; the fit: docs/identify.md.
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np
from scipy import signal

from nanopos_common.checks import positive

__all__ = ["FrequencyResponse", "frf_h1", "welch_segment_samples", "frf_welch", "ChirpSegment",
           "detect_chirps", "sweep_window_stop"]

_SWEEP_BACKSTEP = math.log(1.05)    # jitter against a sweep's direction, relative


@dataclasses.dataclass(frozen=True)
class FrequencyResponse:
    """A measured frequency response ``y/u`` and its quality, one entry per bin.

    Attributes
    ----------
    frequency_hz : numpy.ndarray
    response : numpy.ndarray
        Complex H1 estimate ``P_uy / P_uu``.
    coherence : numpy.ndarray
        Magnitude-squared coherence in [0, 1].
    input_power : numpy.ndarray
        ``P_uu`` (V**2/Hz), to tell the excited bins from the others.
    segments : int
        Number of averaged segments.
    """

    frequency_hz: np.ndarray
    response: np.ndarray
    coherence: np.ndarray
    input_power: np.ndarray
    segments: int

    def select(self, mask) -> "FrequencyResponse":
        return FrequencyResponse(self.frequency_hz[mask], self.response[mask],
                                 self.coherence[mask], self.input_power[mask], self.segments)


def frf_h1(actuator_v, sensor_v, sample_time_s: float, *, segment_samples: int | None = None,
           window: str = "hann", overlap: float = 0.5,
           detrend: str | bool = False) -> FrequencyResponse:
    """H1 estimate of ``y/u`` with coherence, from Welch-averaged spectra.

    Parameters
    ----------
    actuator_v, sensor_v : array_like
        ``u`` and ``y`` over the same samples (1-D, equal length, finite).
    sample_time_s : float
    segment_samples : int, optional
        Samples per segment; default the whole record (one segment: the coherence is then 1
        everywhere and says nothing).
    window : str
        A ``scipy.signal.get_window`` name; ``"boxcar"`` for whole periods of a periodic
        excitation.
    overlap : float
        Fraction of a segment shared with the next, in [0, 1) (``round(overlap * n)``
        samples).
    detrend : {False, "constant", "linear"}
        What is removed from each segment before its spectrum (scipy's ``detrend``).

    Returns
    -------
    FrequencyResponse
        Bins from 0 to the Nyquist frequency.
    """
    u = np.asarray(actuator_v, float)
    y = np.asarray(sensor_v, float)
    if u.ndim != 1 or u.shape != y.shape or u.size < 4:
        raise ValueError(f"actuator and sensor must be 1-D arrays of equal length >= 4, got "
                         f"shapes {u.shape} and {y.shape}")
    if not (np.all(np.isfinite(u)) and np.all(np.isfinite(y))):
        raise ValueError("actuator and sensor samples must be finite")
    fs_hz = 1.0 / positive("sample_time_s", sample_time_s)
    n = u.size if segment_samples is None else segment_samples
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or not 4 <= n <= u.size:
        raise ValueError(f"segment_samples must be an integer in 4..{u.size}, got "
                         f"{segment_samples!r}")
    if not (isinstance(overlap, (int, float)) and 0.0 <= overlap < 1.0):
        raise ValueError(f"overlap must be in [0, 1), got {overlap!r}")
    if detrend not in (False, "constant", "linear"):
        raise ValueError(f"detrend must be False, 'constant' or 'linear', got {detrend!r}")
    n = int(n)
    n_overlap = int(round(overlap * n))
    kwargs = dict(fs=fs_hz, window=window, nperseg=n, noverlap=n_overlap, detrend=detrend)
    frequency_hz, p_uy = signal.csd(u, y, **kwargs)
    _, p_uu = signal.welch(u, **kwargs)
    _, p_yy = signal.welch(y, **kwargs)
    segments = 1 + (u.size - n) // (n - n_overlap)
    with np.errstate(divide="ignore", invalid="ignore"):
        response = p_uy / p_uu
        coherence = np.clip(np.abs(p_uy) ** 2 / (p_uu * p_yy), 0.0, 1.0)
    coherence = np.where(np.isfinite(coherence), coherence, 0.0)
    return FrequencyResponse(frequency_hz, response, coherence, p_uu, segments)


def welch_segment_samples(record_samples: int) -> int:
    """The report's segment for a sweep of ``record_samples``: the power of two nearest to
    half the record, at least 256, at most the record (two or three segments, fine enough to
    resolve a lightly damped mode of a sweep some 0.1 s long)."""
    n = int(record_samples)
    return min(n, max(256, 2 ** round(math.log2(max(n, 2) / 2))))


def frf_welch(actuator_v, sensor_v, sample_time_s: float, *, nperseg: int | None = None):
    """:func:`frf_h1` over Hann segments of ``nperseg`` samples (default
    :func:`welch_segment_samples`), overlapping by half a segment (rounded down), each
    segment's mean removed: the estimate ``nanopos report`` draws over a chirp.

    Returns
    -------
    frequency_hz, response, coherence : numpy.ndarray
        Bin frequencies, complex ``y/u`` and the magnitude-squared coherence (0 where it is
        undefined).

    Raises
    ------
    ValueError
        As :func:`frf_h1` (unequal or non-finite records, a bad segment).
    """
    u = np.asarray(actuator_v, float)
    n = welch_segment_samples(u.size) if nperseg is None else nperseg
    overlap = (n // 2) / n if isinstance(n, (int, np.integer)) and n > 0 else 0.5
    frf = frf_h1(u, sensor_v, sample_time_s, segment_samples=n, window="hann",
                 overlap=overlap, detrend="constant")
    return frf.frequency_hz, frf.response, frf.coherence


# --- chirps ------------------------------------------------------------------------------


@dataclasses.dataclass(frozen=True)
class ChirpSegment:
    """A frequency sweep of the reference: array indices ``[start, stop)`` of the recorded
    samples, and the local frequency at its first and last period."""

    start: int
    stop: int
    start_hz: float
    stop_hz: float

    @property
    def band_hz(self) -> tuple[float, float]:
        return min(self.start_hz, self.stop_hz), max(self.start_hz, self.stop_hz)


def _level_crossings(values: np.ndarray) -> np.ndarray:
    """Fractional sample positions where ``values`` crosses its mid-range level; values within
    rounding of the level count as below it, so that a sweep rising from a quiet stretch at
    that level crosses where it leaves it."""
    span = values.max() - values.min() if values.size else 0.0
    if values.size < 2 or span == 0.0:
        return np.empty(0)
    x = values - 0.5 * (values.max() + values.min())
    x[np.abs(x) <= 1e-3 * span] = 0.0
    above = x > 0
    i = np.nonzero(above[1:] != above[:-1])[0]
    return i + x[i] / (x[i] - x[i + 1])


def _monotone_runs(values: np.ndarray) -> list[tuple[int, int]]:
    """``(first, last)`` index ranges over which ``values`` rises: no step back below the
    run's maximum by more than the jitter allowance."""
    runs, first, peak = [], 0, values[0]
    for i in range(1, values.size):
        if values[i] < peak - _SWEEP_BACKSTEP:
            runs.append((first, i - 1))
            first, peak = i, values[i]
        else:
            peak = max(peak, values[i])
    runs.append((first, values.size - 1))
    return runs


def detect_chirps(reference_v, sample_time_s: float, *, min_ratio: float = 2.0,
                  min_periods: int = 10) -> list[ChirpSegment]:
    """The frequency sweeps of a reference.

    The local frequency is read from the crossings of the reference's mid-range level
    (linearly interpolated between samples), one value per full period,
    ``f_i = 1 / (t_{i+2} - t_i)``. A sweep is a run of periods in which ``f`` moves one way
    (steps back of up to 5 % allowed for interpolation jitter) over at least ``min_periods``
    periods and a frequency ratio of at least ``min_ratio``, no single period making half of
    that ratio (a switch between two fixed frequencies is no sweep).

    Parameters
    ----------
    reference_v : array_like
        The reference, one value per sample.
    sample_time_s : float
        Sampling period.
    min_ratio, min_periods : float, int
        The smallest sweep reported.

    Returns
    -------
    list of ChirpSegment
        In order of their start; empty when the reference does not sweep.
    """
    crossings = _level_crossings(np.asarray(reference_v, float))
    if crossings.size < min_periods + 2:
        return []
    period = crossings[2:] - crossings[:-2]
    log_f = -np.log(period)
    segments = []
    for direction in (1.0, -1.0):
        for first, last in _monotone_runs(direction * log_f):
            ratio = direction * (log_f[last] - log_f[first])
            largest = np.max(direction * np.diff(log_f[first:last + 1]), initial=0.0)
            if last - first + 1 >= min_periods and ratio >= math.log(min_ratio) \
                    and largest <= 0.5 * ratio:
                segments.append(ChirpSegment(
                    int(math.floor(crossings[first])), int(math.ceil(crossings[last + 2])) + 1,
                    1.0 / (period[first] * sample_time_s), 1.0 / (period[last] * sample_time_s)))
    return sorted(segments, key=lambda s: s.start)


def sweep_window_stop(reference_v, segment: ChirpSegment) -> int:
    """One past the last sample of the FRF window of ``segment``: the sweep and the quiet after
    it, until the reference's next crossing of its mid-range level, at most a quarter of the
    sweep's length past its end (and at most the record)."""
    reference = np.asarray(reference_v, float)
    later = _level_crossings(reference)
    later = later[later > segment.stop]
    limit = segment.stop + (segment.stop - segment.start) // 4
    return int(min(limit, reference.size, later[0] if later.size else reference.size))
