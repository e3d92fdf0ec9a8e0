#!/usr/bin/env python3
"""The measured notes of ``docs/rls.md`` that Table 1 does not print: why the ARX fit fails,
how the delta tracker's defaults were chosen, and where they hold.

Usage: ``scripts/reproduce_seed001_rls_notes.py [--no-grid]``.

The records are ``reproduce_seed001_table1.py``'s (eq. 1 at 10 kHz, 56 -> 40 Hz at 2 s, 6 s,
``u = r1 + r2`` with ``r2`` unit-variance noise, SNR against the noiseless output's RMS).
Printed:

1. ARX conditioning: ``1 + a1 + a2`` of eq. 12 at 56 and 40 Hz; the mean ``1 - lambda`` of
   VFF-RLS over 5 ms after the change against the 1 s before it (does its forgetting see the
   change?) at 40, 60, 90 dB; plain RLS's estimate over 1-2 s at 40 dB and over 5.5-6 s at
   60-90 dB; the median and standard deviation of FF-RLS's estimate over 3-6 s at 40 and
   60 dB (3 signals x 3 seeds).
2. Delta tracker: the fraction of the 50 ms after the change spent in fast forgetting against
   the second before it (40 and 60 dB).
3. The settings grid (``--no-grid`` skips it): 3 signals x 5 seeds at 40 dB; constant memory
   (no change detection) and change-detecting settings; per setting the worst settle time
   after the change (stays within 5 % of 40 Hz to the end; N/A if any run does not) and the
   median standard deviation over 4-6 s.
4. The defaults at other SNRs (noiseless, 90, 60, 40, 30, 20 dB; 3 signals x 3 seeds): settle
   times and the bias over 4-6 s.
5. A second change 40 -> 56 Hz 0.1-0.8 s after the first (3 seeds, 40 dB, step signal).
6. Sample rates 2 kHz and 30 kHz (3 seeds, 40 dB, step signal).
7. The prefilter on the seed 000 X axis (four modes, f1 716 Hz, 30 kHz, noise drive only,
   40 dB): the estimate over the last 0.2 s for cut-offs 100, 300, 1000, 2000 Hz.

About 40-60 s (the grid two thirds of it).
"""
from __future__ import annotations

import argparse
import itertools
import math
import time

import bootstrap  # noqa: E402,F401  (puts src/ packages on sys.path)

# isort: split

import numpy as np  # noqa: E402
import reproduce_seed001_table1 as t1  # noqa: E402

from nanopos_estimator.rls import track_resonance  # noqa: E402
from nanopos_plant.daq import Converter, DaqChain  # noqa: E402
from nanopos_plant.payload import SetModeEvent  # noqa: E402
from nanopos_plant.presets import load_plant  # noqa: E402
from nanopos_plant.reference import Constant, Step  # noqa: E402
from nanopos_rig.sample_loop import SampleLoop  # noqa: E402

SIGNALS = tuple(t1.SIGNALS)
CHANGE_S = t1.CHANGE_S


def settle_ms(track, change_s=CHANGE_S, target_hz=t1.AFTER_HZ) -> float:
    """Ms after ``change_s`` from which the estimate stays within 5 % of ``target_hz``."""
    f_hz = track.omega_n_rad_s / (2 * math.pi)
    after = track.time_s >= change_s
    outside = np.flatnonzero(after & ~(np.abs(f_hz - target_hz) <= t1.BAND * target_hz))
    if outside.size and outside[-1] == f_hz.size - 1:
        return math.nan
    start = track.time_s[outside[-1] + 1] if outside.size else change_s
    return 1e3 * float(start - change_s)


def window(track, start_s, stop_s):
    keep = (track.time_s >= start_s) & (track.time_s < stop_s)
    f_hz = track.omega_n_rad_s[keep] / (2 * math.pi)
    return f_hz[np.isfinite(f_hz)]


def fmt(values, digits=1) -> str:
    values = np.asarray(values, float)
    ok = values[np.isfinite(values)]
    if not ok.size:
        return f"N/A (0/{values.size})"
    return f"{ok.min():.{digits}f}-{ok.max():.{digits}f} ({ok.size}/{values.size})"


def arx_notes() -> None:
    print("1. ARX (eq. 12) conditioning and what FF/VFF/RLS make of it")
    for f_hz in (t1.BEFORE_HZ, t1.AFTER_HZ):
        w, ta = 2 * math.pi * f_hz, 2.0 / t1.SAMPLE_TIME_S
        d = ta**2 + 2 * t1.ZETA * w * ta + w**2
        a1, a2 = (2 * w**2 - 2 * ta**2) / d, (ta**2 - 2 * t1.ZETA * w * ta + w**2) / d
        print(f"   1 + a1 + a2 at {f_hz:g} Hz: {1 + a1 + a2:.2e}")
    for snr in (40.0, 60.0, 90.0):
        ratios = []
        for signal, seed in itertools.product(SIGNALS, range(3)):
            u, y = t1.record(signal, snr, seed)
            lam = track_resonance(u, y, t1.SAMPLE_TIME_S, "vff_rls").forgetting_factor
            k = int(round(CHANGE_S / t1.SAMPLE_TIME_S))
            ratios.append(np.mean(1 - lam[k:k + 50]) / np.mean(1 - lam[k - 10000:k]))
        print(f"   VFF-RLS at {snr:g} dB: mean (1 - lambda) over 5 ms after the change / over "
              f"the 1 s before: {fmt(ratios, 2)}")
    rls_before = []
    for signal, seed in itertools.product(SIGNALS, range(3)):
        u, y = t1.record(signal, 40.0, seed)
        rls_before.append(np.median(window(track_resonance(u, y, t1.SAMPLE_TIME_S, "rls"),
                                           1.0, 2.0)))
    print(f"   RLS at 40 dB, median estimate over 1-2 s (true 56 Hz): {fmt(rls_before)} Hz")
    rls_end = []
    for snr, signal, seed in itertools.product((60.0, 90.0), SIGNALS, range(3)):
        u, y = t1.record(signal, snr, seed)
        rls_end.append(np.median(window(track_resonance(u, y, t1.SAMPLE_TIME_S, "rls"),
                                        5.5, 6.0)))
    print(f"   RLS at 60 and 90 dB, median estimate over 5.5-6 s (4 s after the change to "
          f"40 Hz): {fmt(rls_end)} Hz")
    for snr in (40.0, 60.0):
        spread, centre = [], []
        for signal, seed in itertools.product(SIGNALS, range(3)):
            u, y = t1.record(signal, snr, seed)
            f_hz = window(track_resonance(u, y, t1.SAMPLE_TIME_S, "ff_rls"), 3.0, 6.0)
            spread.append(np.std(f_hz))
            centre.append(np.median(f_hz))
        print(f"   FF-RLS at {snr:g} dB over 3-6 s: median {fmt(centre)} Hz, standard "
              f"deviation {fmt(spread)} Hz")


def delta_detection_notes() -> None:
    print("2. Delta tracker: share of samples in fast forgetting (change detected)")
    for snr in (40.0, 60.0):
        after, before = [], []
        for signal, seed in itertools.product(SIGNALS, range(3)):
            u, y = t1.record(signal, snr, seed)
            lam = track_resonance(u, y, t1.SAMPLE_TIME_S, "delta_rls").forgetting_factor
            fast = lam < 0.95        # 1 - T_s / 1 ms = 0.9 detecting, 1 - T_s / 50 ms = 0.998
            k = int(round(CHANGE_S / t1.SAMPLE_TIME_S))
            after.append(np.mean(fast[k:k + 500]))
            before.append(np.mean(fast[k - 10000:k]))
        print(f"   {snr:g} dB: 50 ms after the change {fmt(after, 2)}, the second before "
              f"{fmt(before, 3)}")


GRID_CONSTANT = [dict(memory_time_s=m, fast_memory_time_s=m, prefilter_cutoff_hz=c,
                      prefilter_order=o)
                 for m, c, o in itertools.product((0.006, 0.010), (60.0, 100.0, 200.0), (2, 4))]
GRID_DETECTING = [dict(memory_time_s=m, fast_memory_time_s=fm, detection_ratio=r,
                       prefilter_cutoff_hz=c)
                  for m, fm, r, c in itertools.product((0.03, 0.05), (0.001, 0.002),
                                                       (10.0, 100.0), (60.0, 100.0))]


def grid_notes() -> None:
    print("3. Settings grid, 3 signals x 5 seeds at 40 dB: worst settle time after the change "
          "(ms; N/A: some run is outside the band at the end) / median std over 4-6 s (Hz)")
    records = [t1.record(signal, 40.0, seed) for signal, seed in
               itertools.product(SIGNALS, range(5))]
    for name, grid in (("constant memory", GRID_CONSTANT),
                       ("change detection", GRID_DETECTING)):
        print(f"   {name}:")
        for settings in grid:
            settles, spreads = [], []
            for u, y in records:
                track = track_resonance(u, y, t1.SAMPLE_TIME_S, "delta_rls", **settings)
                settles.append(settle_ms(track))
                spreads.append(np.std(window(track, 4.0, 6.0)))
            worst = (f"{max(settles):5.1f}" if all(np.isfinite(settles))
                     else f"N/A ({sum(np.isfinite(settles))}/{len(settles)})")
            text = ", ".join(f"{k.replace('_time_s', '').replace('prefilter_', '')} {v:g}"
                             for k, v in settings.items())
            print(f"     {text:70s} {worst:>10} / {np.median(spreads):.3f}")


def snr_notes() -> None:
    print("4. Delta defaults at other SNRs (3 signals x 3 seeds): settle ms after the change / "
          "bias over 4-6 s (Hz)")
    for snr in (math.inf, 90.0, 60.0, 40.0, 30.0, 20.0):
        settles, bias = [], []
        for signal, seed in itertools.product(SIGNALS, range(3)):
            u, y = (t1._simulate(signal, 0.0, seed) if snr == math.inf
                    else t1.record(signal, snr, seed))
            track = track_resonance(u, y, t1.SAMPLE_TIME_S, "delta_rls")
            settles.append(settle_ms(track))
            bias.append(np.median(window(track, 4.0, 6.0)) - t1.AFTER_HZ)
        within = sum(s <= 25.0 for s in settles if np.isfinite(s))
        print(f"   {'noiseless' if snr == math.inf else f'{snr:g} dB':>9}: settle "
              f"{fmt(settles)} ms, within 25 ms {within}/{len(settles)}; bias "
              f"{fmt(bias, 3)} Hz")


def _record(plant, sample_time_s, events, noise_snr_db, seed, duration_s, reference):
    def run(noise):
        daq = DaqChain(dac=Converter(0), adc=Converter(0), sensor_noise_std_v=noise)
        loop = SampleLoop(plant, daq, sample_time_s, reference, seed=seed, events=events,
                          identification_std_v=1.0)
        block = loop.run_block(int(round(duration_s / sample_time_s)))
        return block.actuator_v, block.sensor_v
    clean = run(0.0)[1]
    return run(float(np.sqrt(np.mean(clean**2))) / 10.0 ** (noise_snr_db / 20.0))


def second_change_notes() -> None:
    print("5. A second change 40 -> 56 Hz after the first (step signal, 40 dB, 3 seeds): "
          "settle ms after the second")
    w40, w56 = 2 * math.pi * t1.AFTER_HZ, 2 * math.pi * t1.BEFORE_HZ
    for gap_s in (0.1, 0.3, 0.8):
        events = [SetModeEvent(CHANGE_S, 1, omega_n_rad_s=w40, sigma=w40),
                  SetModeEvent(CHANGE_S + gap_s, 1, omega_n_rad_s=w56, sigma=w56)]
        settles = []
        for seed in range(3):
            u, y = _record(t1.seed001_plant(), t1.SAMPLE_TIME_S, events, 40.0, seed,
                           CHANGE_S + gap_s + 1.0, Step(1.0, 1.0))
            track = track_resonance(u, y, t1.SAMPLE_TIME_S, "delta_rls")
            settles.append(settle_ms(track, CHANGE_S + gap_s, t1.BEFORE_HZ))
        print(f"   {gap_s:g} s after the first: {fmt(settles)} ms")


def sample_rate_notes() -> None:
    print("6. Other sample rates (step signal, 40 dB, 3 seeds): settle ms after the change")
    w40 = 2 * math.pi * t1.AFTER_HZ
    for rate_hz in (2000.0, 30000.0):
        settles = []
        for seed in range(3):
            u, y = _record(t1.seed001_plant(), 1.0 / rate_hz,
                           [SetModeEvent(CHANGE_S, 1, omega_n_rad_s=w40, sigma=w40)], 40.0,
                           seed, 4.0, Step(1.0, 1.0))
            settles.append(settle_ms(track_resonance(u, y, 1.0 / rate_hz, "delta_rls")))
        print(f"   {rate_hz / 1e3:g} kHz: {fmt(settles)} ms")


def prefilter_notes() -> None:
    print("7. Prefilter cut-off on the seed 000 X axis (30 kHz, noise drive, 40 dB, 3 seeds): "
          "median +- std over the last 0.2 s of 1 s")
    plant = load_plant("seed000_x")
    true_hz = plant.modes[0].omega_n_rad_s / (2 * math.pi)
    records = [_record(plant, 1.0 / 30000.0, [], 40.0, seed, 1.0, Constant(0.0))
               for seed in range(3)]
    for cutoff in (100.0, 300.0, 1000.0, 2000.0):
        cells = []
        for u, y in records:
            track = track_resonance(u, y, 1.0 / 30000.0, "delta_rls", prefilter_cutoff_hz=cutoff)
            f_hz = window(track, 0.8, 1.0)
            cells.append(f"{np.median(f_hz):.1f} +- {np.std(f_hz):.2f}")
        print(f"   {cutoff:6g} Hz (f1 {true_hz:.1f} Hz): " + "; ".join(cells))


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--no-grid", action="store_true", help="skip the settings grid")
    args = parser.parse_args()
    started = time.time()
    arx_notes()
    delta_detection_notes()
    if not args.no_grid:
        grid_notes()
    snr_notes()
    second_change_notes()
    sample_rate_notes()
    prefilter_notes()
    print(f"\n{time.time() - started:.0f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
