"""Tests of the modal fit (``nanopos_plant.identify``, seed 000 Sec. III); the H1 estimate it
fits is tested in ``test_frf.py``.

The rig is measured as a lab would: a periodic 0.2 V chirp through the sample loop at 20 kHz
(the paper's 50 us), 16-bit converters and 0.1 mV sensor noise (the rig's defaults), the first
period dropped as the transient; H1 over whole periods with a rectangular window; then the fit.
"""
from __future__ import annotations

import functools
import math

import numpy as np
import pytest

from nanopos_plant.daq import DaqChain
from nanopos_plant.frf import FrequencyResponse, frf_h1
from nanopos_plant.identify import fit_modes, identify, pick_peaks
from nanopos_plant.modal import ModalPlant, Mode
from nanopos_plant.presets import load_plant
from nanopos_plant.reference import Chirp, Sum
from nanopos_rig.sample_loop import SampleLoop

SAMPLE_TIME_S = 50e-6
PERIOD_S = 1.0
TRUTH = load_plant("seed000_x")


@functools.lru_cache(maxsize=None)
def chirp_record(stop_hz: float, seed: int = 0, periods: int = 4):
    """``(u, y, period_samples)`` of a periodic 10 Hz - ``stop_hz`` chirp, first period dropped."""
    n_period = int(round(PERIOD_S / SAMPLE_TIME_S))
    reference = Sum(tuple(Chirp(0.2, 10.0, stop_hz, PERIOD_S - 0.5 * SAMPLE_TIME_S,
                                start_s=k * PERIOD_S) for k in range(periods)))
    loop = SampleLoop(TRUTH, DaqChain(sensor_noise_std_v=1e-4), SAMPLE_TIME_S, reference,
                      seed=seed)
    blocks = [loop.run_block(n_period) for _ in range(periods)]
    u = np.concatenate([b.actuator_v for b in blocks[1:]])
    y = np.concatenate([b.sensor_v for b in blocks[1:]])
    return u, y, n_period


def _fit(stop_hz, seed=0, **kwargs):
    u, y, n = chirp_record(stop_hz, seed)
    return identify(u, y, SAMPLE_TIME_S, n_modes=4, band_hz=(10.0, stop_hz), segment_samples=n,
                    window="boxcar", overlap=0.0, **kwargs)


def _errors_percent(fitted: ModalPlant, truth: ModalPlant):
    """Rows ``[f, zeta, sigma]`` of signed relative errors in %, one per mode."""
    return np.array([[(m.omega_n_rad_s / t.omega_n_rad_s - 1) * 100, (m.zeta / t.zeta - 1) * 100,
                      (m.sigma / t.sigma - 1) * 100] for m, t in zip(fitted.modes, truth.modes)])


# --- the fit on exact data ------------------------------------------------------------------

def test_fit_recovers_modes_from_their_exact_response():
    """The model's own response on a grid (no noise, no hold), started 2 % off in frequency and
    a factor 2 off in damping and gain: the fit lands on the truth."""
    truth = ModalPlant((Mode(2 * math.pi * 500.0, 0.02, 2000.0),
                        Mode(2 * math.pi * 1300.0, 0.005, 400.0)))
    f = np.linspace(5.0, 2000.0, 4000)
    frf = FrequencyResponse(f, truth.frequency_response(f), np.ones_like(f), np.ones_like(f), 1)
    start = ModalPlant((Mode(2 * math.pi * 510.0, 0.04, 2800.0),
                        Mode(2 * math.pi * 1275.0, 0.0025, 280.0)))
    fit = fit_modes(frf, 2, initial=start)
    assert np.abs(_errors_percent(fit.plant, truth)).max() < 1e-5
    assert fit.relative_rms < 1e-8


def test_fit_refuses_bad_arguments_by_name():
    u, y, n = chirp_record(1800.0)
    frf = frf_h1(u, y, SAMPLE_TIME_S, segment_samples=n, window="boxcar", overlap=0.0)
    for kwargs, match in ((dict(n_modes=0), "n_modes"), (dict(n_modes=2, band_hz=(900, 100)),
                                                         "band_hz"),
                          (dict(n_modes=2, delay_s=-1.0), "delay_s"),
                          (dict(n_modes=2, fit_delay=1), "fit_delay"),
                          (dict(n_modes=2, band_hz=(0.5, 4.5)), "too few")):
        with pytest.raises(ValueError, match=match):
            fit_modes(frf, **kwargs)


# --- the rig, measured ----------------------------------------------------------------------

def test_peak_picking_finds_the_three_modes_of_the_paper_band():
    u, y, n = chirp_record(1800.0)
    frf = frf_h1(u, y, SAMPLE_TIME_S, segment_samples=n, window="boxcar", overlap=0.0)
    start, found = pick_peaks(frf, 4, band_hz=(10.0, 1800.0), hold_s=SAMPLE_TIME_S)
    assert found == 3
    for mode, true in zip(start.modes[:3], TRUTH.modes[:3]):
        assert mode.omega_n_rad_s == pytest.approx(true.omega_n_rad_s, abs=2 * math.pi / PERIOD_S)
    assert start.modes[3].omega_n_rad_s > 2 * math.pi * 1800.0


@pytest.mark.parametrize("seed", [0, 1])
def test_fit_recovers_the_four_modes_from_a_chirp_past_mode_4(seed):
    """10-3000 Hz: all of Table I's X axis within f 0.01 %, zeta 1 % (mode 4, Q = 5000 with
    1 Hz bins: 20 %), sigma 0.5 %."""
    fit = _fit(3000.0, seed)
    err = np.abs(_errors_percent(fit.plant, TRUTH))
    print(f"\n10-3000 Hz, seed {seed}: max |error| f {err[:, 0].max():.4f} %, zeta modes 1-3 "
          f"{err[:3, 1].max():.2f} %, mode 4 {err[3, 1]:.1f} %, sigma {err[:, 2].max():.3f} %")
    assert fit.peaks_found == 4
    assert err[:, 0].max() < 0.01
    assert err[:3, 1].max() < 1.0 and err[3, 1] < 20.0
    assert err[:, 2].max() < 0.5


@pytest.mark.parametrize("seed", [0, 1])
def test_fit_of_the_paper_band_recovers_modes_1_to_3_and_bounds_mode_4(seed):
    """10-1800 Hz (Sec. III): modes 1-3 as above; mode 4 (2325 Hz) lies above the sweep, so
    only its frequency (1 %) and gain (2 %) come back, from the curvature of its tail; its
    damping is not identifiable and is not checked."""
    fit = _fit(1800.0, seed)
    err = np.abs(_errors_percent(fit.plant, TRUTH))
    print(f"\n10-1800 Hz, seed {seed}: modes 1-3 max |error| f {err[:3, 0].max():.4f} %, zeta "
          f"{err[:3, 1].max():.2f} %, sigma {err[:3, 2].max():.3f} %; mode 4 f {err[3, 0]:.2f} %,"
          f" sigma {err[3, 2]:.2f} %")
    assert fit.peaks_found == 3
    assert err[:3, 0].max() < 0.01 and err[:3, 1].max() < 1.0 and err[:3, 2].max() < 0.5
    assert err[3, 0] < 1.0 and err[3, 2] < 2.0
    assert fit.relative_rms < 0.01
    f = fit.frf.frequency_hz
    np.testing.assert_allclose(fit.response(f), fit.frf.response, rtol=0.05)


def test_fit_delay_finds_the_hold_alone():
    """Fitting the delay on top of the zero-order hold finds none left (within 1 us)."""
    fit = _fit(1800.0, 0, fit_delay=True)
    assert abs(fit.delay_s) < 1e-6
    assert fit.hold_s == SAMPLE_TIME_S
