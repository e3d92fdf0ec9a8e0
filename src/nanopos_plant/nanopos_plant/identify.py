"""Identification of a modal stage from actuator and sensor records (seed 000, Sec. III).

Seed 000 measures each axis's frequency response with a 10-1800 Hz, 0.2 V chirp (Fig. 2) and
fits it with the sum of lightly damped modes of Table I,
``G(s) = sum_i sigma_i**2 / (s**2 + 2 zeta_i omega_i s + omega_i**2)`` (eq. 1 per mode). This
module does both steps on plain arrays, so that a script, a test and a command run the same
code:

1. ``frf.frf_h1``: the H1 estimate ``H = P_uy / P_uu`` from Welch-averaged (cross) spectra of
   the actuator ``u`` and sensor ``y``, with the magnitude-squared coherence
   ``gamma**2 = |P_uy|**2 / (P_uu P_yy)`` (``nanopos_plant.frf``, which ``nanopos report``'s
   FRF uses too).
2. :func:`pick_peaks`: starting values by peak picking (peak frequency, half-power width for
   ``zeta``) and, for the poles so found, the residues ``sigma_i**2`` by linear least squares.
   Modes the band does not show as peaks (seed 000's mode 4 at 2325 Hz lies above the
   1800 Hz sweep) start above the band.
3. :func:`fit_modes`: nonlinear least squares over all ``omega_i, zeta_i, sigma_i**2`` (log
   parameters, so all stay positive), on the relative error ``(G Z - H) / |H|`` (``Z``: hold
   and delay of the measurement, below)
   weighted by ``sqrt(gamma**2 / (1 - gamma**2))``, the inverse of the relative standard
   deviation of an H1 estimate (Bendat and Piersol), so that bins swamped by noise weigh
   little and a noiseless record weighs all bins equally.

:func:`identify` chains them: ``identify(u, y, sample_time_s, n_modes=4) -> ModalFit``.

Readings settled here
---------------------
* The paper computes the FRF "by taking the Fourier transform of the recorded data"; the
  averaging, window and fit are not printed. H1 with coherence is the usual lab estimate; the
  fit's norm and weights are ours.
* The hold. A sampled actuator holds each value for a sample ``T``, so from the samples of
  ``u`` to those of ``y`` the stage is seen through a zero-order hold: to first order in the
  aliasing, ``H(j w) = G(j w) sinc(w T / 2) e^{-j w T/2}`` (the sample loop's FRF test
  measures the delay; the sinc takes 0.2 % off the magnitude at 716 Hz and 1.3 % at 1800 Hz
  for ``T`` = 50 us, which a fit without it puts into the modes). ``hold_s`` is that ``T``
  (0: no hold), ``delay_s`` any further pure delay, fitted with ``fit_delay=True``.
  :func:`identify` takes the hold of the record's own sample time.
* Mode order: by frequency, mode 1 first (the dominant mode of Table I is the lowest).
* Residues are positive (``sigma_i**2``), as every mode of Table I. A stage whose FRF needs a
  negative residue (a mode seen in anti-phase) is outside this model.
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np
from scipy import optimize, signal

from nanopos_common.checks import positive

from .frf import FrequencyResponse, frf_h1
from .modal import ModalPlant

__all__ = ["ModalFit", "pick_peaks", "fit_modes", "identify"]

_ZETA_BOUNDS = (1e-6, 0.5)
_SPAN = 4.0
_MAX_WEIGHT_COHERENCE = 1.0 - 1e-9


@dataclasses.dataclass(frozen=True)
class ModalFit:
    """The fitted modes and what they were fitted to.

    Attributes
    ----------
    plant : ModalPlant
        The fitted modes, by frequency.
    initial : ModalPlant
        The starting values (peak picking and linear residues).
    hold_s : float
        The zero-order hold in the fitted model (0: none).
    delay_s : float
        The further delay in the fitted model ``G(s) Z(s) e^{-s delay_s}``.
    frf : FrequencyResponse
        The bins fitted (inside the band, coherent enough).
    relative_rms : float
        RMS of ``|model / H - 1|`` over those bins.
    peaks_found : int
        How many of the modes started from a peak in the band (the others from above it).
    """

    plant: ModalPlant
    initial: ModalPlant
    hold_s: float
    delay_s: float
    frf: FrequencyResponse
    relative_rms: float
    peaks_found: int

    def response(self, frequency_hz) -> np.ndarray:
        """The fitted model's response as measured: hold and delay included."""
        f = np.asarray(frequency_hz, float)
        return self.plant.frequency_response(f) * _measurement(f, self.hold_s, self.delay_s)


def _band(band_hz):
    if band_hz is None:
        return None
    try:
        low, high = (float(v) for v in band_hz)
    except (TypeError, ValueError):
        raise ValueError(f"band_hz must be a pair (low, high) in Hz, got {band_hz!r}") from None
    if not (math.isfinite(low) and math.isfinite(high) and 0.0 <= low < high):
        raise ValueError(f"band_hz must satisfy 0 <= low < high, got {band_hz!r}")
    return low, high


def _measurement(frequency_hz, hold_s, delay_s):
    """``sinc(w T / 2) e^{-j w (T / 2 + delay)}``: a zero-order hold of ``T = hold_s`` and a
    pure delay."""
    f = np.asarray(frequency_hz, float)
    return np.sinc(f * hold_s) * np.exp(-2j * np.pi * f * (0.5 * hold_s + delay_s))


def _mode_basis(frequency_hz, omega_rad_s, zeta, hold_s, delay_s):
    """Columns ``Z(s) e^{-s tau} / (s**2 + 2 zeta omega s + omega**2)``, one per mode."""
    f = np.asarray(frequency_hz, float)[:, None]
    s = 2j * np.pi * f
    return _measurement(f, hold_s, delay_s) / (s * s + 2.0 * zeta * omega_rad_s * s
                                               + omega_rad_s ** 2)


def _weights(frf: FrequencyResponse) -> np.ndarray:
    gamma2 = np.minimum(frf.coherence, _MAX_WEIGHT_COHERENCE)
    return np.sqrt(gamma2 / (1.0 - gamma2)) / np.abs(frf.response)


def _linear_residues(frf, omega_rad_s, zeta, hold_s, delay_s):
    """Residues ``sigma_i**2`` that fit ``frf`` best for the given poles (weighted linear least
    squares on the stacked real and imaginary parts), floored at a small positive value."""
    basis = _mode_basis(frf.frequency_hz, omega_rad_s, zeta, hold_s, delay_s)
    w = _weights(frf)[:, None]
    a = np.vstack([(w * basis).real, (w * basis).imag])
    b = np.concatenate([(w[:, 0] * frf.response).real, (w[:, 0] * frf.response).imag])
    residues, *_ = np.linalg.lstsq(a, b, rcond=None)
    floor = 1e-6 * np.max(np.abs(residues)) if np.any(residues) else 1.0
    return np.maximum(residues, floor)


def _half_power_zeta(frequency_hz, magnitude, peak):
    """``zeta`` from the half-power width around bin ``peak`` (linear interpolation), or None if
    the width spans fewer than two bins or the curve does not fall that far."""
    level = magnitude[peak] / math.sqrt(2.0)
    edges = []
    for step in (-1, 1):
        k = peak
        while 0 <= k + step < magnitude.size and magnitude[k + step] > level:
            k += step
        j = k + step
        if not 0 <= j < magnitude.size:
            return None
        frac = (magnitude[k] - level) / (magnitude[k] - magnitude[j])
        edges.append(frequency_hz[k] + frac * (frequency_hz[j] - frequency_hz[k]))
    width = edges[1] - edges[0]
    spacing = frequency_hz[1] - frequency_hz[0] if frequency_hz.size > 1 else width
    if width < 2.0 * abs(spacing):
        return None
    return width / (2.0 * frequency_hz[peak])


def _fit_bins(frf: FrequencyResponse, band_hz, min_coherence):
    f = frf.frequency_hz
    mask = (f > 0.0) & np.isfinite(frf.response) & (np.abs(frf.response) > 0.0) \
        & (frf.coherence >= min_coherence)
    if band_hz is None:
        mask &= frf.input_power >= 1e-2 * np.max(frf.input_power)
    else:
        mask &= (f >= band_hz[0]) & (f <= band_hz[1])
    if np.count_nonzero(mask) < 8:
        raise ValueError(f"only {np.count_nonzero(mask)} bins inside the band with coherence >= "
                         f"{min_coherence:g}: too few to fit")
    return frf.select(mask)


def pick_peaks(frf: FrequencyResponse, n_modes: int, *, band_hz=None, min_coherence=0.9,
               hold_s: float = 0.0, delay_s: float = 0.0, min_prominence_db: float = 3.0):
    """Starting values for :func:`fit_modes`: ``(ModalPlant, peaks_found)``.

    The ``n_modes`` most prominent peaks of ``|H|`` (dB) inside the band give the frequencies
    and, by their half-power width, the damping (0.01 where the width is not resolved). Modes
    not seen as peaks start above the band, at 1.25, 1.5, ... times its top, with damping 0.01.
    The residues then come from weighted linear least squares for these poles.
    """
    n_modes = _count(n_modes)
    band_hz = _band(band_hz)
    data = _fit_bins(frf, band_hz, min_coherence)
    f = data.frequency_hz
    magnitude = np.abs(data.response)
    peaks, props = signal.find_peaks(20.0 * np.log10(magnitude), prominence=min_prominence_db)
    chosen = sorted(peaks[np.argsort(props["prominences"])[::-1][:n_modes]])
    frequencies, zetas = [], []
    for k in chosen:
        frequencies.append(f[k])
        zeta = _half_power_zeta(f, magnitude, k)
        zetas.append(0.01 if zeta is None else min(max(zeta, _ZETA_BOUNDS[0]), 0.3))
    top = f[-1]
    for j in range(n_modes - len(chosen)):
        frequencies.append(top * (1.25 + 0.25 * j))
        zetas.append(0.01)
    omega = 2.0 * np.pi * np.array(frequencies)
    zeta = np.array(zetas)
    residues = _linear_residues(data, omega, zeta, hold_s, delay_s)
    return ModalPlant.from_arrays(omega, zeta, np.sqrt(residues)), len(chosen)


def _count(n_modes):
    if isinstance(n_modes, bool) or not isinstance(n_modes, (int, np.integer)) or not \
            1 <= n_modes <= 20:
        raise ValueError(f"n_modes must be an integer in 1..20, got {n_modes!r}")
    return int(n_modes)


def fit_modes(frf: FrequencyResponse, n_modes: int, *, band_hz=None, min_coherence: float = 0.9,
              hold_s: float = 0.0, delay_s: float = 0.0, fit_delay: bool = False,
              initial: ModalPlant | None = None) -> ModalFit:
    """Fit ``n_modes`` modes to a measured response by nonlinear least squares.

    Parameters
    ----------
    frf : FrequencyResponse
    n_modes : int
    band_hz : (float, float), optional
        Bins fitted; default those where the input power is at least 1 % of its largest.
        Either way only bins with ``coherence >= min_coherence`` count.
    min_coherence : float
    hold_s : float
        The zero-order hold of the actuator (its sample time), 0 for none.
    delay_s : float
        Further known delay of the measurement (start value if ``fit_delay``).
    fit_delay : bool
        Fit the delay too.
    initial : ModalPlant, optional
        Starting modes; default :func:`pick_peaks`.

    Returns
    -------
    ModalFit

    Raises
    ------
    ValueError
        On a bad argument or too few usable bins.
    """
    n_modes = _count(n_modes)
    band_hz = _band(band_hz)
    if not isinstance(fit_delay, bool):
        raise ValueError(f"fit_delay must be a bool, got {fit_delay!r}")
    for name, value in (("hold_s", hold_s), ("delay_s", delay_s)):
        positive(name, value, allow_zero=True)
    data = _fit_bins(frf, band_hz, min_coherence)
    peaks_found = n_modes
    if initial is None:
        initial, peaks_found = pick_peaks(frf, n_modes, band_hz=band_hz,
                                          min_coherence=min_coherence, hold_s=hold_s,
                                          delay_s=delay_s)
    elif initial.n_modes != n_modes:
        raise ValueError(f"initial has {initial.n_modes} modes, n_modes is {n_modes}")
    omega0, zeta0, sigma0 = initial.arrays()
    x0 = np.concatenate([np.log(omega0), np.log(zeta0), np.log(sigma0 ** 2)])
    # Frequencies stay within a factor _SPAN of the fitted bins, damping within _ZETA_BOUNDS,
    # residues within 1e-10..1e6 of the largest starting one (a mode the data do not need
    # would otherwise run off to 0 or infinity).
    f_low, f_high = data.frequency_hz[0], data.frequency_hz[-1]
    r_log = math.log(float(np.max(sigma0 ** 2)))
    lower = np.concatenate([np.full(n_modes, math.log(2 * math.pi * f_low / _SPAN)),
                            np.full(n_modes, math.log(_ZETA_BOUNDS[0])),
                            np.full(n_modes, r_log - 10 * math.log(10))])
    upper = np.concatenate([np.full(n_modes, math.log(2 * math.pi * f_high * _SPAN)),
                            np.full(n_modes, math.log(_ZETA_BOUNDS[1])),
                            np.full(n_modes, r_log + 6 * math.log(10))])
    if fit_delay:
        period = 1.0 / data.frequency_hz[-1]
        x0 = np.append(x0, delay_s)
        lower, upper = np.append(lower, -period), np.append(upper, period)
    x0 = np.clip(x0, lower + 1e-12, upper - 1e-12)
    f = data.frequency_hz
    w = _weights(data)

    def residual(x):
        omega, zeta, residue = (np.exp(x[i * n_modes:(i + 1) * n_modes]) for i in range(3))
        tau = x[-1] if fit_delay else delay_s
        model = _mode_basis(f, omega, zeta, hold_s, tau) @ residue
        e = w * (model - data.response)
        return np.concatenate([e.real, e.imag])

    solution = optimize.least_squares(residual, x0, bounds=(lower, upper), x_scale="jac",
                                      xtol=1e-12, ftol=1e-12, gtol=1e-12, max_nfev=2000)
    x = solution.x
    omega, zeta, residue = (np.exp(x[i * n_modes:(i + 1) * n_modes]) for i in range(3))
    tau = float(x[-1]) if fit_delay else float(delay_s)
    order = np.argsort(omega)
    plant = ModalPlant.from_arrays(omega[order], zeta[order], np.sqrt(residue[order]))
    model = _mode_basis(f, omega, zeta, hold_s, tau) @ residue
    relative_rms = float(np.sqrt(np.mean(np.abs(model / data.response - 1.0) ** 2)))
    return ModalFit(plant, initial, float(hold_s), tau, data, relative_rms, peaks_found)


def identify(actuator_v, sensor_v, sample_time_s: float, *, n_modes: int = 4, band_hz=None,
             segment_samples: int | None = None, window: str = "hann", overlap: float = 0.5,
             min_coherence: float = 0.9, zero_order_hold: bool = True, delay_s: float = 0.0,
             fit_delay: bool = False) -> ModalFit:
    """The modes of a stage from its actuator and sensor records: ``frf.frf_h1``, then
    :func:`fit_modes` (seed 000, Sec. III and Table I).

    ``zero_order_hold``: the actuator holds each sample (``hold_s = sample_time_s`` in
    :func:`fit_modes`). The other keywords are those of ``frf.frf_h1`` and :func:`fit_modes`.
    """
    if not isinstance(zero_order_hold, bool):
        raise ValueError(f"zero_order_hold must be a bool, got {zero_order_hold!r}")
    sample_time_s = positive("sample_time_s", sample_time_s)
    frf = frf_h1(actuator_v, sensor_v, sample_time_s, segment_samples=segment_samples,
                 window=window, overlap=overlap)
    return fit_modes(frf, n_modes, band_hz=band_hz, min_coherence=min_coherence,
                     hold_s=sample_time_s if zero_order_hold else 0.0, delay_s=delay_s,
                     fit_delay=fit_delay)
