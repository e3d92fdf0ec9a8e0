#!/usr/bin/env python3
"""Seed 001, Fig. 10: the resonance estimated in closed loop, in open loop and by POEDM, with a
Gaussian-noise input at 40 dB SNR, the resonance moving 56 -> 40 Hz at 6 s.

Usage: ``scripts/reproduce_seed001_fig10.py [--seeds 3]``.

Sec. 5.2: "The closed-loop fails to identify, while the tracking performance of POEDM is
similar to open-loop system identification." The figure is lost; only that sentence is left.

Set-up (ours): the unit-gain stage of eq. 1 (``zeta = 0.01``), 10 kHz, 12 s, 10 ms blocks, ideal
converters. The input is Gaussian noise of 1 V RMS: the rig's identification noise on a zero
reference (``identification_std_v``), so in closed loop it is the reference and in open loop
``u`` itself. SNR 40 dB: the sensor noise is 1 % of the RMS of the noiseless open-loop ``y``
(``awgn(y, 40, 'measured')``, as in ``reproduce_seed001_table1.py``), measured here. Every run
goes through ``nanopos_bringup.pipeline`` (the graph's lockstep semantics: the estimator node
re-initiates on each mode change; ``tests/graph/test_poedm_graph.py``).

* **open loop**: ``u = r2``, the estimator on ``(u, y)``;
* **closed loop**: PI + the fixed notch at 56 Hz (``notch.SEED001_NF_DESIGN``, the one loop of
  Table 2 that stays stable after the change) driven by the noise as reference, the estimator
  on the loop's ``(u, y)``; nothing is retuned, so the loop is the same before and after;
* **POEDM**: PI + ANF at 56 Hz driven by the noise, the supervisor of
  ``reproduce_seed001_table2.py``'s ``paper`` variant (``t_o0`` 50 ms, ``r2`` 1 V), the
  controller re-centring the notch from identification estimates only. Its estimate is the
  notch centre it runs (what POEDM does with the identification).

Each with ``delta_rls`` (ours) and ``vff_rls`` (the paper's VFF-RLS on eq. 12; ``lambda_min``
0.99 in the tracker and the supervisor). Printed: the median estimate over 4-6 s and 10-12 s,
and the settle time after the change (the estimate stays within 5 % of 40 Hz from then to the
end; Table 1's ST), median over ``--seeds``. PNG: ``runs/reproduce_seed001_table2/
fig10_identification.png`` (seed 0). About 30 s.
"""
from __future__ import annotations

import argparse
import math
import time

import bootstrap  # noqa: E402,F401  (puts src/ packages on sys.path)

# isort: split

import numpy as np  # noqa: E402
import reproduce_seed001_table2 as t2  # noqa: E402

from nanopos_bringup.pipeline import run_pipeline  # noqa: E402
from nanopos_bringup.scenario import scenario_from_mapping  # noqa: E402

DURATION_S = 12.0
CHANGE_S = t2.CHANGE_S
DRIVE_STD_V = 1.0
SNR_DB = 40.0
BAND = 0.05
METHODS = ("delta_rls", "vff_rls")
CASES = ("open loop", "closed loop", "POEDM")


def _mapping(case: str, method: str, seed: int, noise_std_v: float) -> dict:
    omega = 2.0 * math.pi * t2.AFTER_HZ
    scheme = {"open loop": "open_loop", "closed loop": "notch", "POEDM": "anf"}[case]
    rig = {"plant": "seed001_stage", "sample_rate_hz": t2.SAMPLE_RATE_HZ,
           "block_size": t2.BLOCK_SIZE, "identification_std_v": DRIVE_STD_V,
           "daq": {"dac_bits": 0, "adc_bits": 0, "dac_min_v": -10.0, "dac_max_v": 10.0,
                   "adc_min_v": -10.0, "adc_max_v": 10.0, "sensor_noise_std_v": noise_std_v},
           "reference": {"kind": "constant", "value_v": 0.0},
           "events": [{"time_s": CHANGE_S, "kind": "set_mode", "mode": 1,
                       "omega_n_rad_s": omega, "sigma": omega}],
           "scheme": scheme}
    if scheme != "open_loop":
        rig["tuning"] = {"tune_for": "seed001_stage"}
    axis = {"rig": rig, "estimator": {"method": method}}
    if case == "POEDM":
        axis["controller"] = {"scheme": "anf", "retune_from_mode": "identification",
                              "min_frequency_hz": 10.0}
        axis["supervisor"] = t2.VARIANTS["paper"].supervisor(1.0)
    return {"duration_s": DURATION_S, "seed": seed, "pacing": "lockstep", "record": False,
            "axes": {"x": axis}}


def measured_noise_std_v(seed: int = 0) -> float:
    """1 % of the RMS of the noiseless open-loop ``y`` (40 dB)."""
    run = run_pipeline(scenario_from_mapping(_mapping("open loop", "delta_rls", seed, 0.0)),
                       "/x")
    return float(np.sqrt(np.mean(run.sensor_v ** 2))) * 10.0 ** (-SNR_DB / 20.0)


def estimate_track(case: str, method: str, seed: int, noise_std_v: float):
    """``(block_end_s, estimate_hz, modes)``: the estimator's answer per block (open and
    closed loop) or the notch centre POEDM runs (NaN before any)."""
    run = run_pipeline(scenario_from_mapping(_mapping(case, method, seed, noise_std_v)), "/x")
    block_s = t2.BLOCK_SIZE * t2.SAMPLE_TIME_S
    ends = (np.arange(len(run.answers)) + 1) * block_s
    modes = np.array([a.mode for a in run.answers])
    if case != "POEDM":
        return ends, np.array([a.omega_n_rad_s / (2 * math.pi) for a in run.answers]), modes
    centre = np.full(ends.size, t2.BEFORE_HZ)
    for block, decision in run.tunings:
        if decision.accepted:
            centre[block + 1:] = decision.values[2] / (2 * math.pi)
    return ends, centre, modes


def settle_after_change_s(ends, estimate_hz) -> float:
    """From when (s after the change) the estimate stays within 5 % of 40 Hz to the end."""
    inside = np.abs(estimate_hz / t2.AFTER_HZ - 1.0) <= BAND
    after = ends > CHANGE_S
    if not inside[-1]:
        return math.nan
    outside = np.flatnonzero(after & ~inside)
    first = ends[outside[-1] + 1] if outside.size else ends[np.flatnonzero(after)[0]]
    return float(first - CHANGE_S)


def window_stats(ends, estimate_hz, start_s, stop_s) -> tuple[float, float]:
    """Median and standard deviation of the estimate over ``(start_s, stop_s]``."""
    values = estimate_hz[(ends > start_s) & (ends <= stop_s)]
    values = values[np.isfinite(values)]
    return (float(np.median(values)), float(np.std(values))) if values.size else (math.nan,
                                                                                   math.nan)


def identification_spans(ends, modes) -> list[tuple[float, float]]:
    """``(start_s, stop_s)`` of each run of identification blocks."""
    block_s = t2.BLOCK_SIZE * t2.SAMPLE_TIME_S
    edges = np.diff(np.concatenate([[0], (modes == 1).astype(int), [0]]))
    return [(ends[a] - block_s, ends[b - 1]) for a, b in
            zip(np.flatnonzero(edges == 1), np.flatnonzero(edges == -1))]


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--seeds", type=int, default=3)
    args = parser.parse_args()
    started = time.time()
    noise = measured_noise_std_v()
    print(f"Seed 001, Fig. 10: 1 V RMS Gaussian input, sensor noise {noise * 1e3:.2f} mV "
          f"(40 dB below the open-loop y), 56 -> 40 Hz at {CHANGE_S:g} s; median of "
          f"{args.seeds} seeds")
    tracks = {}
    for case in CASES:
        for method in METHODS:
            tracks[case, method] = [estimate_track(case, method, s, noise)
                                    for s in range(args.seeds)]
    paper = {"open loop": "tracks 56 -> 40 Hz", "closed loop": "fails to identify",
             "POEDM": "similar to open loop"}
    why = {("closed loop", "delta_rls"): "direction only: the feedback correlates u with the "
                                         "sensor noise, so the fit is biased and many times "
                                         "noisier than in open loop (the std columns), but not "
                                         "lost: the slow PI (k_i 20) leaves u mostly the "
                                         "reference",
           ("closed loop", "vff_rls"): "eq. 12 drowns in the noise at 40 dB in any loop "
                                       "(docs/rls.md)",
           ("open loop", "vff_rls"): "as Table 1: VFF-RLS on eq. 12 does not settle at 40 dB",
           ("POEDM", "vff_rls"): "no accepted estimate, the notch stays at 56 Hz"}
    print(f"{'case':12s} {'estimator':10s} | {'f 4-6 s (std)':>15} {'f 10-12 s (std)':>15} "
          f"{'ST after change':>16} {'ident. before/after':>19} | paper | why")
    for (case, method), rows in tracks.items():
        before = [window_stats(e, f, 4.0, CHANGE_S) for e, f, _ in rows]
        after = [window_stats(e, f, DURATION_S - 2.0, DURATION_S) for e, f, _ in rows]
        settle = [settle_after_change_s(e, f) for e, f, _ in rows]
        settled = [s for s in settle if not math.isnan(s)]
        st = (f"{t2.median(settled):6.3f} s ({len(settled)}/{len(rows)})" if settled
              else f"N/A (0/{len(rows)})")
        spans = [identification_spans(e, m) for e, _, m in rows]
        count = (f"{t2.median(sum(a < CHANGE_S for a, _ in sp) for sp in spans):g}/"
                 f"{t2.median(sum(a >= CHANGE_S for a, _ in sp) for sp in spans):g}"
                 if case == "POEDM" else "-")
        print(f"{case:12s} {method:10s} | {t2.median(m for m, _ in before):7.1f} "
              f"({t2.median(d for _, d in before):5.2f}) {t2.median(m for m, _ in after):7.1f} "
              f"({t2.median(d for _, d in after):5.2f}) {st:>16} {count:>19} | "
              f"{paper[case]} | {why.get((case, method), '')}")
    print("ident. before/after: POEDM's identifications before and after the change (median); "
          "with a noise reference the error_growth observer, made for a triangle's steady lag, "
          "also leaves closed loop once t_c0 has passed (Sec. 4 item 1 asks for log10|e| with "
          "such inputs)")
    _plot(tracks)
    print(f"\n{time.time() - started:.0f} s")
    return 0


def _plot(tracks) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t2.OUT_DIR.mkdir(parents=True, exist_ok=True)
    fig, axes = plt.subplots(len(METHODS), 1, figsize=(10, 7), sharex=True)
    colors = {"open loop": "tab:blue", "closed loop": "tab:orange", "POEDM": "tab:green"}
    for ax, method in zip(axes, METHODS):
        for case in CASES:
            ends, estimate, modes = tracks[case, method][0]
            label = case if case != "POEDM" else "POEDM (notch centre it runs)"
            width = {"open loop": 2.5, "closed loop": 0.8, "POEDM": 1.2}[case]
            ax.plot(ends, estimate, color=colors[case], lw=width, label=label,
                    zorder={"open loop": 1, "closed loop": 2, "POEDM": 3}[case])
            if case == "POEDM":
                for k, (start, stop) in enumerate(identification_spans(ends, modes)):
                    ax.axvspan(start, stop, color="tab:green", alpha=0.25,
                               label="POEDM in identification" if k == 0 else None)
        ax.axhline(t2.AFTER_HZ, color="k", lw=0.6, ls=":")
        ax.axhline(t2.BEFORE_HZ, color="k", lw=0.6, ls=":")
        ax.axvline(CHANGE_S, color="tab:purple", ls="--", lw=0.8)
        ax.set_ylim(0.0, 100.0)
        ax.set_ylabel("f1 estimate (Hz)")
        ax.set_title(f"estimator {method}", fontsize=9, loc="left")
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8, loc="upper right")
    axes[-1].set_xlabel("time (s); dashed: 56 -> 40 Hz")
    fig.suptitle("Seed 001 Fig. 10 (ours): frequency estimate, Gaussian input, 40 dB SNR, "
                 "seed 0", fontsize=10)
    fig.tight_layout()
    path = t2.OUT_DIR / "fig10_identification.png"
    fig.savefig(path, dpi=100)
    plt.close(fig)
    print(f"wrote {path.relative_to(t2.ROOT)}")


if __name__ == "__main__":
    raise SystemExit(main())
