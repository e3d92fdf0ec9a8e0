#!/usr/bin/env python3
"""Seed 001, Table 1: settle time and MSE of RLS, FF-RLS and VFF-RLS, the paper beside ours,
and our prefiltered delta-operator tracker in the same table.

Usage: ``scripts/reproduce_seed001_table1.py [--seeds 5] [--no-plots]``.

Set-up (Sec. 5.1, Fig. 7a): the unit-gain second-order stage of eq. 1, ``zeta = 0.01``, 56 Hz
changing to 40 Hz at 2 s (a set-mode event: ``omega_n`` and ``sigma`` move together, so the
gain stays 1), 10 kHz, open loop ``u = r1 + r2`` with ``r2`` unit-variance Gaussian noise and
``r1`` a 1 Hz unit sinusoid, a unit step at 1 s or a unit-slope ramp from 1 s; 6 s; ideal
converters; white sensor noise. The rig's sample loop discretises the stage exactly for its
zero-order-held input; the trackers fit eq. 12 (``rls``, ``ff``, ``vff``) or our delta model.

Readings:
* SNR: ``20 log10(RMS(y) / sigma_n)`` with ``RMS(y)`` of the noiseless output over the whole
  run (MATLAB's ``awgn(y, snr, 'measured')``, the likely tool).
* ST: the time (s, from the start, as Table 1 prints it) from which the estimate stays within
  +-5 % of 40 Hz to the end of the run; N/A if it is outside at the end. Our cells give the
  median over the seeds that settle and how many of the seeds settle.
* MSE: eq. 13 names the prediction error ``y - y_hat``, but that is of the order of the noise
  variance (1e-4 V**2 at 40 dB), far below Table 1's 0.2-7.4; the figures fit the mean squared
  error of the frequency estimate in Hz**2. It is taken over 0.5-6 s (the start-up from
  ``theta(0) = 0`` left out), with an undefined estimate (no damped mode fits the
  denominator) replaced by the last defined one; median over the seeds.
* ``lambda_min = 0.99`` and ``g = 1e4 / V`` (not printed); FF-RLS uses
  ``(1 + lambda_min) / 2 = 0.995``.

Also printed: rows at 90 dB (not in the paper), where the ARX fit works; our tracker's settle
time per seed at 40 dB; and the first accepted estimate within 5 % of 40 Hz after the change.
PNGs go to ``runs/reproduce_seed001_table1/``. About 10-20 s (a minute on a loaded machine).
"""
from __future__ import annotations

import argparse
import dataclasses
import functools
import math
import pathlib
import sys
import time

from bootstrap import ROOT  # noqa: E402,F401  (puts src/ packages on sys.path)

# isort: split

import numpy as np  # noqa: E402

from nanopos_estimator.rls import track_resonance  # noqa: E402
from nanopos_plant.daq import Converter, DaqChain  # noqa: E402
from nanopos_plant.modal import ModalPlant  # noqa: E402
from nanopos_plant.payload import SetModeEvent  # noqa: E402
from nanopos_plant.reference import Reference, Sine, Step  # noqa: E402
from nanopos_rig.sample_loop import SampleLoop  # noqa: E402

SAMPLE_TIME_S = 1e-4
ZETA = 0.01
BEFORE_HZ, AFTER_HZ = 56.0, 40.0
CHANGE_S = 2.0
DURATION_S = 6.0
MSE_FROM_S = 0.5
BAND = 0.05
VFF_MEAN_S = 0.002          # running mean of VFF's lambda in the plots
SNRS_DB = (40.0, 50.0, 60.0, 90.0)
METHODS = ("rls", "ff_rls", "vff_rls", "delta_rls")
LABELS = {"rls": "RLS", "ff_rls": "FF-RLS", "vff_rls": "VFF-RLS", "delta_rls": "delta-RLS (ours)"}
OUT_DIR = ROOT / "runs" / "reproduce_seed001_table1"


@dataclasses.dataclass(frozen=True)
class Ramp(Reference):
    """``slope_v_per_s * (t - start_s)`` from ``start_s`` on, 0 before."""

    slope_v_per_s: float = 1.0
    start_s: float = 1.0

    def evaluate(self, time_s):
        return self.slope_v_per_s * np.clip(np.asarray(time_s, float) - self.start_s, 0.0, None)


SIGNALS = {"sinusoid": Sine(amplitude_v=1.0, frequency_hz=1.0),
           "step": Step(amplitude_v=1.0, start_s=1.0),
           "ramp": Ramp()}

# Table 1 of the paper: (ST s or None for N/A, MSE) per method.
PAPER = {
    ("sinusoid", 40.0): {"rls": (None, 7.397), "ff_rls": (2.048, 0.43), "vff_rls": (2.028, 0.368)},
    ("sinusoid", 50.0): {"rls": (None, 7.28), "ff_rls": (2.042, 0.285), "vff_rls": (2.021, 0.226)},
    ("sinusoid", 60.0): {"rls": (None, 7.244), "ff_rls": (2.031, 0.24), "vff_rls": (2.018, 0.181)},
    ("step", 40.0): {"rls": (None, 7.236), "ff_rls": (2.034, 0.465), "vff_rls": (2.015, 0.42)},
    ("step", 50.0): {"rls": (None, 7.156), "ff_rls": (2.032, 0.27), "vff_rls": (2.014, 0.237)},
    ("step", 60.0): {"rls": (None, 7.13), "ff_rls": (2.031, 0.221), "vff_rls": (2.014, 0.189)},
    ("ramp", 40.0): {"rls": (None, 7.28), "ff_rls": (2.045, 0.385), "vff_rls": (2.017, 0.355)},
    ("ramp", 50.0): {"rls": (None, 7.205), "ff_rls": (2.035, 0.26), "vff_rls": (2.016, 0.231)},
    ("ramp", 60.0): {"rls": (None, 7.182), "ff_rls": (2.028, 0.221), "vff_rls": (2.016, 0.192)},
}


def seed001_plant() -> ModalPlant:
    """Eq. 1: ``omega_s**2 / (s**2 + 2 xi omega_s s + omega_s**2)`` at 56 Hz, ``xi = 0.01``."""
    omega = 2 * math.pi * BEFORE_HZ
    return ModalPlant.from_arrays([omega], [ZETA], [omega])


def _simulate(signal: str, noise_std_v: float, seed: int):
    omega_after = 2 * math.pi * AFTER_HZ
    daq = DaqChain(dac=Converter(0), adc=Converter(0), sensor_noise_std_v=noise_std_v)
    loop = SampleLoop(seed001_plant(), daq, SAMPLE_TIME_S, SIGNALS[signal], seed=seed,
                      events=[SetModeEvent(CHANGE_S, 1, omega_n_rad_s=omega_after,
                                           sigma=omega_after)],
                      identification_std_v=1.0)
    block = loop.run_block(int(round(DURATION_S / SAMPLE_TIME_S)))
    return block.actuator_v, block.sensor_v


@functools.lru_cache(maxsize=None)
def _clean_rms_v(signal: str, seed: int) -> float:
    return float(np.sqrt(np.mean(_simulate(signal, 0.0, seed)[1] ** 2)))


def record(signal: str, snr_db: float, seed: int):
    """``(u, y)`` with sensor noise at ``snr_db`` relative to the noiseless output's RMS."""
    return _simulate(signal, _clean_rms_v(signal, seed) / 10.0 ** (snr_db / 20.0), seed)


def true_frequency_hz(time_s):
    return np.where(time_s >= CHANGE_S, AFTER_HZ, BEFORE_HZ)


def settle_time_s(track) -> float:
    """Time from which the estimate stays within +-5 % of 40 Hz to the end; NaN if never."""
    f_hz = track.omega_n_rad_s / (2 * math.pi)
    after = track.time_s >= CHANGE_S
    outside = np.nonzero(after & ~(np.abs(f_hz - AFTER_HZ) <= BAND * AFTER_HZ))[0]
    if outside.size and outside[-1] == f_hz.size - 1:
        return math.nan
    return float(track.time_s[outside[-1] + 1]) if outside.size else CHANGE_S


def held_frequency_hz(track) -> np.ndarray:
    """The estimate in Hz with each undefined sample (no damped mode fits) replaced by the last
    defined one, as a notch filter would keep its last frequency; NaN before the first."""
    f_hz = track.omega_n_rad_s / (2 * math.pi)
    index = np.maximum.accumulate(np.where(np.isfinite(f_hz), np.arange(f_hz.size), 0))
    held = f_hz[index]
    held[:np.argmax(np.isfinite(f_hz))] = math.nan
    return held


def mse_hz2(track) -> float:
    keep = track.time_s >= MSE_FROM_S
    error = held_frequency_hz(track)[keep] - true_frequency_hz(track.time_s[keep])
    return float(np.mean(error**2))


def first_accept_s(track) -> float:
    """Delay from the change to the first accepted estimate within +-5 % of 40 Hz."""
    for e in track.estimates:
        if e.time_s >= CHANGE_S and abs(e.omega_n_rad_s / (2 * math.pi) - AFTER_HZ) <= \
                BAND * AFTER_HZ:
            return e.time_s - CHANGE_S
    return math.nan


@functools.lru_cache(maxsize=None)
def outcome(signal: str, snr_db: float, seed: int, method: str):
    u, y = record(signal, snr_db, seed)
    track = track_resonance(u, y, SAMPLE_TIME_S, method)
    return settle_time_s(track), mse_hz2(track), first_accept_s(track)


def _st_cell(values) -> str:
    values = np.asarray(values)
    ok = values[np.isfinite(values)]
    if ok.size == 0:
        return f"N/A (0/{values.size})"
    return f"{np.median(ok):.3f} ({ok.size}/{values.size})"


def _paper_cell(entry) -> str:
    st, mse = entry
    return f"{'N/A' if st is None else f'{st:.3f}'} / {mse:g}"


def print_table(seeds) -> None:
    print("Table 1: ST (s, stays within +-5 % of 40 Hz to the end; median of the seeds that "
          "settle, settled/seeds) / MSE (Hz^2, 0.5-6 s, median)\n")
    header = ["signal", "SNR dB"]
    for m in METHODS[:3]:
        header += [f"{LABELS[m]} paper", f"{LABELS[m]} ours"]
    header.append(LABELS["delta_rls"])
    print("| " + " | ".join(header) + " |")
    print("|" + " --- |" * len(header))
    for snr in SNRS_DB:
        for signal in SIGNALS:
            row = [signal, f"{snr:g}"]
            for m in METHODS:
                results = [outcome(signal, snr, s, m) for s in seeds]
                ours = (f"{_st_cell([r[0] for r in results])} / "
                        f"{np.median([r[1] for r in results]):.3g}")
                if m != "delta_rls":
                    paper = PAPER.get((signal, snr))
                    row.append(_paper_cell(paper[m]) if paper else "-")
                row.append(ours)
            print("| " + " | ".join(row) + " |")
    print()


def print_ours_per_seed(seeds, snr_db=40.0) -> None:
    print(f"delta-RLS (ours) at {snr_db:g} dB, per seed: settle time after the change (ms) / "
          "first accepted estimate within 5 % (ms after the change)\n")
    print("| signal | " + " | ".join(f"seed {s}" for s in seeds) + " | within 30 ms |")
    print("|" + " --- |" * (len(seeds) + 2))
    for signal in SIGNALS:
        results = [outcome(signal, snr_db, s, "delta_rls") for s in seeds]
        cells = [f"{(st - CHANGE_S) * 1e3:.1f} / {acc * 1e3:.1f}" for st, _, acc in results]
        n_ok = sum(st - CHANGE_S <= 0.030 for st, _, _ in results)
        print(f"| {signal} | " + " | ".join(cells) + f" | {n_ok}/{len(seeds)} |")
    print()


def print_first_accepts(seeds) -> None:
    print("First accepted estimate within 5 % of 40 Hz after the change, ms (median over seeds "
          "and signals; n = accepted/runs)\n")
    print("| SNR dB | " + " | ".join(LABELS[m] for m in METHODS) + " |")
    print("|" + " --- |" * (len(METHODS) + 1))
    for snr in SNRS_DB:
        cells = []
        for m in METHODS:
            delays = np.array([outcome(sig, snr, s, m)[2] for sig in SIGNALS for s in seeds])
            ok = delays[np.isfinite(delays)]
            cells.append(f"{np.median(ok) * 1e3:.1f} (n={ok.size}/{delays.size})" if ok.size
                         else f"none (n=0/{delays.size})")
        print(f"| {snr:g} | " + " | ".join(cells) + " |")
    print()


def plot(snr_db: float, seed: int, path: pathlib.Path) -> None:
    """Fig. 8 of the paper around the change: estimate and forgetting factor per signal."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(len(SIGNALS), 2, figsize=(12, 9), sharex=True)
    window = (CHANGE_S - 0.02, CHANGE_S + 0.12)
    for row, signal in enumerate(SIGNALS):
        u, y = record(signal, snr_db, seed)
        ax_f, ax_l = axes[row]
        for m in METHODS:
            track = track_resonance(u, y, SAMPLE_TIME_S, m)
            keep = (track.time_s >= window[0]) & (track.time_s <= window[1])
            t_ms = (track.time_s[keep] - CHANGE_S) * 1e3
            ax_f.plot(t_ms, track.omega_n_rad_s[keep] / (2 * math.pi), label=LABELS[m], lw=1.2)
            if m == "rls":
                continue                      # lambda = 1: nothing to draw on a log scale
            one_minus = 1.0 - track.forgetting_factor
            label = LABELS[m]
            if m == "vff_rls":                    # eq. 10 flickers from sample to sample
                n_mean = int(round(VFF_MEAN_S / SAMPLE_TIME_S))
                one_minus = np.convolve(one_minus, np.ones(n_mean) / n_mean, mode="same")
                label += f" ({VFF_MEAN_S * 1e3:g} ms mean)"
            ax_l.semilogy(t_ms, one_minus[keep], label=label, lw=1.0,
                          color=ax_f.lines[-1].get_color())
        t_ms = (np.linspace(*window, 500) - CHANGE_S) * 1e3
        truth = true_frequency_hz(t_ms / 1e3 + CHANGE_S)
        ax_f.plot(t_ms, truth, "k--", lw=1.0, label="true")
        ax_f.axhspan(AFTER_HZ * (1 - BAND), AFTER_HZ * (1 + BAND), color="0.85", zorder=0,
                     label="40 Hz +-5 %")
        ax_f.set_ylim(30, 75)
        ax_f.set_ylabel("resonance estimate (Hz)")
        ax_f.set_title(f"{signal}, SNR {snr_db:g} dB, seed {seed}")
        ax_l.set_ylim(1e-4, 0.3)
        ax_l.set_ylabel("1 - lambda = Ts / T0")
        ax_l.set_title(f"{signal}: forgetting, memory T0 (RLS: lambda = 1, not drawn)")
        ax_f.grid(True, alpha=0.3)
        ax_l.grid(True, alpha=0.3)
    # one legend below the panels, where it hides no data
    handles, labels = axes[0, 0].get_legend_handles_labels()
    for handle, label in zip(*axes[0, 1].get_legend_handles_labels()):
        if label not in labels:
            handles.append(handle)
            labels.append(label)
    fig.legend(handles, labels, loc="lower center", ncol=len(labels), fontsize=8)
    for ax in axes[-1]:
        ax.set_xlabel("time after the 56 -> 40 Hz change (ms)")
    fig.suptitle("Seed 001, Fig. 8 reproduced around the change (u = r1 + unit Gaussian r2, "
                 "10 kHz)")
    fig.tight_layout(rect=(0, 0.04, 1, 1))
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    print(f"wrote {path.relative_to(ROOT)}")


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=5, help="noise seeds per condition")
    parser.add_argument("--no-plots", action="store_true", help="skip the PNGs")
    args = parser.parse_args(argv)
    seeds = tuple(range(args.seeds))
    start = time.perf_counter()
    print_table(seeds)
    print_ours_per_seed(seeds)
    print_first_accepts(seeds)
    if not args.no_plots:
        for snr in (60.0, 40.0):
            plot(snr, 0, OUT_DIR / f"fig8_change_{snr:g}db.png")
    print(f"{time.perf_counter() - start:.1f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
