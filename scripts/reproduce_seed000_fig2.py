#!/usr/bin/env python3
"""Seed 000, Fig. 2 and Table I: the chirp FRF of both axes and the four-mode fit beside Table I.

Usage: ``scripts/reproduce_seed000_fig2.py [--out DIR]`` (about 20 s).

Sec. III: a sinusoidal chirp from 10 Hz to 1800 Hz, 0.2 V, into the amplifier of each axis, the
sensor recorded at a 50 us sample time, the FRF from the Fourier transform of the records, and
Table I's parameters fitted to it. Here the rig (``SampleLoop``, in process, open loop) runs the
Table I X and Y presets at 20 kHz with its default converters (16 bit, +-10 V) and 0.1 mV RMS
sensor noise. The chirp repeats every 2 s; the first period is dropped (mode 4 of the X axis
rings with a 0.7 s time constant) and H1 is averaged over the next three whole periods with a
rectangular window (``identify.frf_h1``), so that every 0.5 Hz bin is a steady-state sample of
the response. ``identify.identify`` then fits four modes over 10-1800 Hz, zero-order hold
included. For the X axis the script also fits a single sweep (2 s, then 0.5 s at rest) through
the report's Welch estimate (``nanopos_plant.frf.frf_welch``: Hann segments of half the
record), as ``nanopos report`` would see it.

Prints Table I beside the fits (``paper | ours | why``) and writes ``fig2_frf.png`` to
``--out`` (default ``runs/reproduce_seed000_fig2``). Exits 1 if a fitted frequency of modes 1-3
is more than 0.1 % off, a damping or gain more than 2 % off.
"""
from __future__ import annotations

import argparse
import math
import pathlib
import sys
import time

from bootstrap import ROOT  # noqa: E402,F401  (puts src/ packages on sys.path)

# isort: split

import matplotlib  # noqa: E402

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from scipy import signal  # noqa: E402

from nanopos_plant.daq import DaqChain  # noqa: E402
from nanopos_plant.frf import FrequencyResponse, frf_h1  # noqa: E402
from nanopos_plant.identify import fit_modes, identify  # noqa: E402
from nanopos_plant.presets import load_plant  # noqa: E402
from nanopos_plant.reference import Chirp, Sum  # noqa: E402
from nanopos_rig.sample_loop import SampleLoop  # noqa: E402

SAMPLE_TIME_S = 50e-6                   # Sec. III
AMPLITUDE_V, START_HZ, STOP_HZ = 0.2, 10.0, 1800.0
PERIOD_S, PERIODS = 2.0, 4
NOISE_V = 1e-4                          # the rig's default sensor noise
BLOCK = 2000
AXES = (("X", "seed000_x"), ("Y", "seed000_y"))
TOLERANCE = {"f": 0.1, "zeta": 2.0, "sigma": 2.0}   # %, modes 1-3


def run_rig(plant, reference, n_samples, seed=0):
    loop = SampleLoop(plant, DaqChain(sensor_noise_std_v=NOISE_V), SAMPLE_TIME_S, reference,
                      seed=seed)
    blocks = [loop.run_block(min(BLOCK, n_samples - k)) for k in range(0, n_samples, BLOCK)]
    return (np.concatenate([b.actuator_v for b in blocks]),
            np.concatenate([b.sensor_v for b in blocks]))


def periodic_chirp():
    # Each sweep ends half a sample before the next starts, so no sample holds two.
    return Sum(tuple(Chirp(AMPLITUDE_V, START_HZ, STOP_HZ, PERIOD_S - 0.5 * SAMPLE_TIME_S,
                           start_s=k * PERIOD_S) for k in range(PERIODS)))


def single_sweep_fit(plant):
    """One sweep and 0.5 s at rest, the report's Welch H1, the same fit."""
    from nanopos_plant.frf import frf_welch
    n = int(round((PERIOD_S + 0.5) / SAMPLE_TIME_S))
    u, y = run_rig(plant, Chirp(AMPLITUDE_V, START_HZ, STOP_HZ, PERIOD_S), n)
    f, response, coherence = frf_welch(u, y, SAMPLE_TIME_S)
    nperseg = min(u.size, max(256, 2 ** round(math.log2(max(u.size, 2) / 2))))
    _, p_uu = signal.welch(u, fs=1.0 / SAMPLE_TIME_S, nperseg=nperseg)
    frf = FrequencyResponse(f, response, coherence, p_uu, 3)
    return fit_modes(frf, 4, band_hz=(START_HZ, STOP_HZ), hold_s=SAMPLE_TIME_S), frf


def errors(fitted, truth):
    return [((m.omega_n_rad_s / t.omega_n_rad_s - 1) * 100, (m.zeta / t.zeta - 1) * 100,
             (m.sigma / t.sigma - 1) * 100) for m, t in zip(fitted.modes, truth.modes)]


def phase_deg(response):
    """Phase in (-360, 0] degrees (no unwrapping: the bins above the sweep are noise)."""
    phase = np.degrees(np.angle(response))
    return np.where(phase > 0.0, phase - 360.0, phase)


def plot(path, results):
    fig, axes = plt.subplots(3, 2, figsize=(13, 9.5), sharex=True, layout="constrained",
                             gridspec_kw={"height_ratios": [3, 2, 1]})
    for col, (name, truth, fit, frf) in enumerate(results):
        f = frf.frequency_hz
        inside = (f >= START_HZ) & (f <= 2500.0)
        dense = np.linspace(START_HZ, 2500.0, 20000)
        model = fit.response(dense)
        table = truth.frequency_response(dense) * np.exp(-1j * np.pi * dense * SAMPLE_TIME_S) \
            * np.sinc(dense * SAMPLE_TIME_S)
        ax = axes[0, col]
        ax.plot(f[inside], 20 * np.log10(np.abs(frf.response[inside])), color="0.55", lw=2.2,
                    label="measured H1 (rig, 3 periods)")
        ax.plot(dense, 20 * np.log10(np.abs(table)), color="k", lw=0.9, ls="--",
                    label="Table I model (with the hold)")
        ax.plot(dense, 20 * np.log10(np.abs(model)), color="tab:red", lw=0.9,
                    label="four-mode fit over 10-1800 Hz")
        for mode in truth.modes:
            ax.axvline(mode.omega_n_rad_s / (2 * math.pi), color="tab:blue", lw=0.5, ls=":")
        ax.axvspan(STOP_HZ, 2500.0, color="0.93", zorder=0)
        ax.text(2150.0, 0.97, "above the sweep", transform=ax.get_xaxis_transform(),
                ha="center", va="top", fontsize=8)
        ax.set_ylim(-60.0, 40.0)
        ax.set_ylabel("|y/u| (dB, V/V)")
        ax.set_title(f"{name} axis (Table I modes dotted)", fontsize=10)
        ax.legend(loc="lower left", fontsize=8)
        ax = axes[1, col]
        ax.plot(f[inside], phase_deg(frf.response[inside]), color="0.55", lw=2.2)
        ax.plot(dense, phase_deg(model), color="tab:red", lw=0.9)
        ax.set_ylim(-370.0, 10.0)
        ax.set_yticks([-360, -270, -180, -90, 0])
        ax.axvspan(STOP_HZ, 2500.0, color="0.93", zorder=0)
        ax.set_ylabel("phase (deg)")
        ax = axes[2, col]
        ax.plot(f[inside], frf.coherence[inside], color="tab:green", lw=0.9)
        ax.axvspan(STOP_HZ, 2500.0, color="0.93", zorder=0)
        ax.set_ylim(0.0, 1.05)
        ax.set_ylabel("coherence")
        ax.set_xlabel("frequency (Hz)")
        ax.set_xlim(0.0, 2500.0)
    for ax in axes.flat:
        ax.grid(alpha=0.3, which="both")
    fig.suptitle("Seed 000, Fig. 2: FRF of the rig's X and Y axes from a 10-1800 Hz, 0.2 V "
                 "chirp at 50 us, with the four-mode fit", fontsize=11)
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=pathlib.Path,
                        default=ROOT / "runs" / "reproduce_seed000_fig2")
    args = parser.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    started = time.perf_counter()
    n_period = int(round(PERIOD_S / SAMPLE_TIME_S))
    results, failures = [], []
    print(f"Seed 000, Fig. 2 / Table I: periodic {START_HZ:g}-{STOP_HZ:g} Hz chirp, "
          f"{AMPLITUDE_V} V, {PERIOD_S:g} s period, {SAMPLE_TIME_S * 1e6:g} us, 16-bit "
          f"converters, {NOISE_V * 1e3:g} mV sensor noise; H1 over {PERIODS - 1} periods")
    for name, preset in AXES:
        truth = load_plant(preset)
        u, y = run_rig(truth, periodic_chirp(), PERIODS * n_period)
        fit = identify(u[n_period:], y[n_period:], SAMPLE_TIME_S, n_modes=4,
                       band_hz=(START_HZ, STOP_HZ), segment_samples=n_period, window="boxcar",
                       overlap=0.0)
        # The whole response for the figure (the fit saw only the band's coherent bins).
        full = frf_h1(u[n_period:], y[n_period:], SAMPLE_TIME_S, segment_samples=n_period,
                      window="boxcar", overlap=0.0)
        results.append((name, truth, fit, full))
        errs = errors(fit.plant, truth)
        print(f"\n{name} AXIS: {fit.peaks_found} peaks in the band, relative RMS misfit "
              f"{fit.relative_rms:.2e}, {fit.frf.frequency_hz.size} bins, coherence >= "
              f"{fit.frf.coherence.min():.4f}")
        print("  mode | Table I: f Hz    zeta      sigma | fitted: f Hz      zeta       sigma "
              "| error %: f       zeta    sigma")
        for i, (m, t, e) in enumerate(zip(fit.plant.modes, truth.modes, errs), start=1):
            print(f"  {i:4d} | {t.omega_n_rad_s / (2 * math.pi):15.1f} {t.zeta:8.4f} "
                  f"{t.sigma:10.0f} | {m.omega_n_rad_s / (2 * math.pi):13.3f} {m.zeta:9.6f} "
                  f"{m.sigma:11.2f} | {e[0]:+10.4f} {e[1]:+8.2f} {e[2]:+8.3f}")
            if i <= 3:
                for key, value in zip(("f", "zeta", "sigma"), e):
                    if abs(value) > TOLERANCE[key]:
                        failures.append(f"{name} mode {i} {key} {value:+.3f} %")
        m4, t4 = fit.plant.modes[3], truth.modes[3]
        print(f"  mode 4 static gain sigma^2/omega^2: Table I {t4.static_gain:.4g}, fitted "
              f"{m4.static_gain:.4g}")

    x_truth = load_plant("seed000_x")
    sweep_fit, sweep_frf = single_sweep_fit(x_truth)
    sweep_errs = errors(sweep_fit.plant, x_truth)
    print("\nX AXIS, ONE SWEEP THROUGH THE REPORT'S WELCH H1 (Hann, 2 segments of half the "
          f"record, {sweep_frf.frequency_hz[1]:.2f} Hz bins)")
    for i, e in enumerate(sweep_errs, start=1):
        print(f"  mode {i}: error f {e[0]:+.3f} %, zeta {e[1]:+.1f} %, sigma {e[2]:+.2f} %")

    x = results[0][2]
    ex = errors(x.plant, x_truth)
    print("\nPAPER | OURS | WHY")
    rows = [
        ("Fig. 2: dominant resonance at 716.2 Hz (X), 505 Hz (Y), three smaller modes",
         f"peaks found in 10-1800 Hz: X {results[0][2].peaks_found}, Y "
         f"{results[1][2].peaks_found}; fit f1 {x.plant.modes[0].omega_n_rad_s / 2 / math.pi:.2f}"
         f" / {results[1][2].plant.modes[0].omega_n_rad_s / 2 / math.pi:.2f} Hz",
         "the rig is Table I's model, so the figure's shape is Table I's (no curve printed)"),
        ("Table I modes 1-3 (X)", "max |error| f {:.4f} %, zeta {:.2f} %, sigma {:.3f} %".format(
            max(abs(e[0]) for e in ex[:3]), max(abs(e[1]) for e in ex[:3]),
            max(abs(e[2]) for e in ex[:3])),
         "H1 over steady-state periods with the hold in the model: noise is all that is left"),
        ("Table I mode 4 (2325 Hz, zeta 0.0001)", f"f {ex[3][0]:+.2f} %, sigma {ex[3][2]:+.2f} "
         f"%, zeta {x.plant.modes[3].zeta:.2g} ({ex[3][1]:+.0f} %)",
         "above the 1800 Hz sweep: only its tail is measured, which fixes f and sigma but not "
         "the damping; the paper's 0.0001 cannot come from this chirp alone"),
        ("FRF by Fourier transform of one record", "one sweep, report's Welch H1: zeta "
         + ", ".join(f"{e[1]:+.1f}" for e in sweep_errs[:3]) + " % (modes 1-3), sigma "
         + ", ".join(f"{e[2]:+.2f}" for e in sweep_errs[:3]) + " %",
         f"one sweep is no steady state: the ringing of the lightly damped modes (time constant "
         f"{1 / (x_truth.modes[1].zeta * x_truth.modes[1].omega_n_rad_s):.2f} s for mode 2) "
         f"spills across the Hann segments and distorts the narrow peaks"),
    ]
    for row in rows:
        print("  " + " | ".join(row))

    plot(args.out / "fig2_frf.png", results)
    print(f"\nplot in {args.out / 'fig2_frf.png'} ({time.perf_counter() - started:.0f} s)")
    if failures:
        print("FAIL: " + "; ".join(failures))
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
