#!/usr/bin/env python3
"""Seed 000, Fig. 4: the convergence criterion over time, against the moving window of ref. [17].

Usage: ``scripts/reproduce_seed000_fig4.py [--seeds 5] [--out DIR]`` (about 10 s).

Set-up (Sec. IV-A 1): the 4-mode X axis of Table I, 30 kHz, open loop, a 0.2 V step at t = 0,
ideal converters, white sensor noise at 60 dB SNR (noise seed 0 for the traces). One estimation
window opens at the step and is kept open (a tolerance nothing meets), so that the whole
evolution of eq. 11's omega_n and of the ratio ``S_omega_n / |Z_omega_n|`` of eq. 14 can be
drawn, for two criteria on the same estimate sequence:

* EWMA/EWMSTD, eqs. 12-13 (the paper's), and
* the moving window of ref. [17]: mean and standard deviation of the last W estimates,

with the paper's method as printed (order 2, trapezoidal rule, lambda_1 = lambda_2 = 0.5) and
with our refined filters (order 3, Adams-Moulton, lambda_1 = 0.2, lambda_2 = 0.35). The time at
which each criterion, run normally, first accepts is marked. Then, over the first 50 ms with
re-initiation and ``--seeds`` noise seeds, mean operation time and error for each criterion.

Prints ``paper | ours | why`` and writes ``fig4_convergence.png`` to ``--out`` (default
``runs/reproduce_seed000_fig4``).
"""
from __future__ import annotations

import argparse
import math
import pathlib
import sys

from bootstrap import ROOT  # noqa: E402,F401  (puts src/ packages on sys.path)

# isort: split

import matplotlib  # noqa: E402

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import reproduce_seed000_table2 as table2  # noqa: E402

from nanopos_estimator.algebraic import (  # noqa: E402
    VARIANTS,
    convergence_trace,
    estimate_parameters,
)
from nanopos_plant.presets import load_plant  # noqa: E402

SAMPLE_TIME_S = table2.SAMPLE_TIME_S
MODE = load_plant("seed000_x").modes[0]
F1_HZ = MODE.omega_n_rad_s / (2 * math.pi)
PERIOD_MS = 1e3 / F1_HZ
SHOWN_S = 0.008
WINDOW = VARIANTS["refined"]["window_samples"]
OPEN = dict(tolerance=1e-12, reset_time_s=0.03)     # a window that never closes

# (label, settings, colour, line style)
CRITERIA = {
    "paper": (("EWMA, lambda 0.5/0.5 (paper's method)", {"variant": "paper"}, "tab:orange", "-"),
              (f"moving window W = {WINDOW} [17] (paper's filters)",
               {"variant": "paper", "convergence": "moving_window"}, "tab:purple", "--")),
    "ours": (("EWMA, lambda 0.2/0.35 (our default)", {}, "tab:blue", "-"),
             (f"moving window W = {WINDOW} [17] (our filters)",
              {"convergence": "moving_window"}, "tab:red", "--"),
             ("fast preset: moving window W = 11, delta 3.5e-3", {"variant": "fast"},
              "tab:green", ":")),
}


def approach(ratio, delta):
    """How the ratio comes down to ``delta``: from its largest value in the first period to
    its first value at or below ``delta``, the share of samples at which it rose and its
    largest single rise (relative)."""
    period = int(round(PERIOD_MS * 1e-3 / SAMPLE_TIME_S))
    head = np.where(np.isfinite(ratio[:period]), ratio[:period], -np.inf)
    start = int(np.argmax(head))
    below = np.nonzero(ratio[start:] <= delta)[0]
    stop = start + (int(below[0]) + 1 if len(below) else len(ratio) - start)
    r = ratio[start:stop]
    d = np.diff(r)
    return (float(np.mean(d > 0.0)) if len(d) else math.nan,
            max(0.0, float(np.max(d / r[:-1]))) if len(d) else math.nan)


def level(trace, t0_s, t1_s):
    """Median ratio over ``[t0_s, t1_s)`` of the open window."""
    sel = (trace.time_s >= t0_s) & (trace.time_s < t1_s)
    return float(np.nanmedian(trace.ratio[sel]))


def first_acceptance(u, y, settings):
    estimates = estimate_parameters(u, y, SAMPLE_TIME_S, **settings)
    return estimates[0] if estimates else None


def pooled(settings, seeds):
    rows = table2.estimates_for("step", 60.0, seeds, settings)
    return rows


def plot(path, u, y, traces, accepted):
    t_ms = np.arange(len(y)) * SAMPLE_TIME_S * 1e3
    shown = t_ms <= SHOWN_S * 1e3
    fig, axes = plt.subplots(4, 1, figsize=(10, 12.5), sharex=True, layout="constrained")
    ax = axes[0]
    ax.plot(t_ms[shown], y[shown], color="k", lw=1.0, label="sensor y (60 dB noise)")
    ax.plot(t_ms[shown], u[shown], color="0.5", lw=1.0, ls="--", label="input u (0.2 V step)")
    ax.set_ylabel("V")
    ax.set_title("Displacement of the 4-mode X axis (Table I) after a 0.2 V step, 30 kHz",
                 fontsize=10)
    ax.legend(loc="lower right", fontsize=8)
    ax = axes[1]
    for group, style in (("paper", "tab:orange"), ("ours", "tab:blue")):
        trace = traces[group][0]
        ax.plot(t_ms[shown], trace.omega_n_rad_s[shown] / (2 * math.pi), color=style, lw=0.9,
                label=f"eq. 11 omega_n, {'paper' if group == 'paper' else 'our'} filters")
    ax.axhline(F1_HZ, color="k", lw=0.8, label=f"true f1 = {F1_HZ} Hz")
    ax.axhspan(F1_HZ * 0.99, F1_HZ * 1.01, color="0.85", label="±1 %")
    ax.set_ylim(F1_HZ * 0.9, F1_HZ * 1.1)
    ax.set_ylabel("omega_n / 2 pi (Hz)")
    ax.set_title("Evolution of the estimate in one window opened at the step (never closed)",
                 fontsize=10)
    ax.legend(loc="upper right", fontsize=8, ncol=2)
    for ax, group, title in ((axes[2], "paper", "the paper's method as printed"),
                             (axes[3], "ours", "our refined filters")):
        for (label, settings, colour, ls), trace in zip(CRITERIA[group], traces[group]):
            ax.semilogy(t_ms[shown], trace.ratio[shown], color=colour, ls=ls, lw=1.2,
                        label=label)
            hit = accepted[group, label]
            if hit is not None:
                ax.axvline(hit.operation_time_s * 1e3, color=colour, ls=ls, lw=0.8)
                ax.plot(hit.operation_time_s * 1e3, hit.convergence_ratio, "o", color=colour,
                        mec="k", ms=6)
        deltas = sorted({s.get("tolerance", VARIANTS[s.get("variant", "refined")]["tolerance"])
                         for _, s, _, _ in CRITERIA[group]})
        for d in deltas:
            ax.axhline(d, color="0.4", lw=0.7, ls="-.")
            ax.text(SHOWN_S * 1e3, d, f" delta {d:g}", va="center", fontsize=7)
        ax.set_ylim(1e-5, 2.0)
        ax.set_ylabel("S_omega / |Z_omega|")
        ax.set_title(f"Convergence criterion, {title} (dots and verticals: first acceptance "
                     f"when run normally)", fontsize=10)
        ax.legend(loc="upper right", fontsize=8)
    for ax in axes:
        ax.axvline(PERIOD_MS, color="k", lw=0.6, ls=":")
        ax.grid(alpha=0.3, which="both")
    axes[0].text(PERIOD_MS, 0.5, " one period", transform=axes[0].get_xaxis_transform(),
                 va="center", fontsize=8)
    axes[-1].set_xlabel("time since the step (ms)")
    axes[-1].set_xlim(0.0, SHOWN_S * 1e3 * 1.08)
    fig.suptitle("Seed 000, Fig. 4: estimate of omega_n and the convergence criterion, EWMA "
                 "(eqs. 12-14) against the moving window of ref. [17]", fontsize=11)
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=5, help="noise seeds of the pooled rows")
    parser.add_argument("--out", type=pathlib.Path,
                        default=ROOT / "runs" / "reproduce_seed000_fig4")
    args = parser.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    u, y = table2.record("step", 60.0, 0)
    n = int(round(0.05 / SAMPLE_TIME_S))
    u, y = u[:n], y[:n]

    traces, accepted = {}, {}
    for group, criteria in CRITERIA.items():
        traces[group] = [convergence_trace(u, y, SAMPLE_TIME_S, **dict(s, **OPEN))
                         for _, s, _, _ in criteria]
        for label, settings, _, _ in criteria:
            accepted[group, label] = first_acceptance(u, y, settings)

    print(f"Seed 000, Fig. 4: X axis of Table I, 30 kHz, 0.2 V step, 60 dB (seed 0); one window "
          f"from the step, kept open; one period = {PERIOD_MS:.3f} ms")
    print(f"\n{'criterion':52s} | first accept ms | omega_n err % | approach to delta: "
          f"rising samples, largest rise | median ratio 4-8 ms, 20-29 ms")
    summary = {}
    for group, criteria in CRITERIA.items():
        for (label, settings, _, _), trace in zip(criteria, traces[group]):
            delta = settings.get("tolerance",
                                 VARIANTS[settings.get("variant", "refined")]["tolerance"])
            share, largest = approach(trace.ratio, delta)
            hit = accepted[group, label]
            levels = (level(trace, 0.004, 0.008), level(trace, 0.020, 0.029))
            err = abs(hit.omega_n_rad_s / MODE.omega_n_rad_s - 1) * 100 if hit else math.nan
            summary[group, label] = (share, largest, hit, levels)
            print(f"{label:52s} | {hit.operation_time_s * 1e3 if hit else math.nan:15.3f} | "
                  f"{err:13.3f} | {100 * share:14.0f} %, {100 * largest:8.0f} % | "
                  f"{levels[0]:.1e}, {levels[1]:.1e}")

    for group in ("paper", "ours"):
        trace = traces[group][0]
        at = [trace.omega_n_rad_s[int(round(t / SAMPLE_TIME_S))] / (2 * math.pi)
              for t in (0.005, 0.012, 0.020, 0.025, 0.029)]
        print(f"raw omega_n of the open window, {group + ' filters':14s} at 5 / 12 / 20 / 25 / "
              f"29 ms: " + " / ".join(f"{v:.1f}" for v in at) + " Hz")

    seeds = tuple(range(args.seeds))
    print(f"\nWith re-initiation, estimates in the first 50 ms, {args.seeds} seeds "
          f"(mean |error| %, operation time ms)")
    pooled_rows = {}
    for group, criteria in CRITERIA.items():
        for label, settings, _, _ in criteria:
            rows = pooled(settings, seeds)
            pooled_rows[group, label] = rows
            print(f"  {label:52s} n {len(rows):3d}  omega_n {rows[:, 0].mean():.3f} (max "
                  f"{rows[:, 0].max():.2f})  sigma {rows[:, 1].mean():.3f}  zeta "
                  f"{rows[:, 2].mean():5.1f}  time {rows[:, 3].mean():.3f} (min "
                  f"{rows[:, 3].min():.2f})")

    ewma = summary["ours", CRITERIA["ours"][0][0]]
    window = summary["ours", CRITERIA["ours"][1][0]]
    p_ewma = summary["paper", CRITERIA["paper"][0][0]]
    p_window = summary["paper", CRITERIA["paper"][1][0]]
    r_ewma = pooled_rows["ours", CRITERIA["ours"][0][0]]
    r_window = pooled_rows["ours", CRITERIA["ours"][1][0]]
    r_fast = pooled_rows["ours", CRITERIA["ours"][2][0]]
    print("\nPAPER | OURS | WHY")
    rows = [
        ("omega_n estimate converges very quickly to its actual value",
         f"stays within 1 % of f1 from {first_within(traces['ours'][0], 0.01):.2f} ms (our "
         f"filters), {first_within(traces['paper'][0], 0.01):.2f} ms (paper's), up to 15 ms",
         "the first estimates of a window are wild; the higher modes make them swing"),
        ("criterion (14) decreases monotonically",
         f"EWMA on its way to delta rises at {100 * ewma[0]:.0f} % of samples, at most "
         f"{100 * ewma[1]:.0f} % (paper's method {100 * p_ewma[0]:.0f} %, "
         f"{100 * p_ewma[1]:.0f} %)",
         "S(1) = X(1): the EWMSTD starts at |Z| and decays like (1 - lambda_2)^(i/2) while that "
         "term dominates; with the paper's lambda_2 = 0.5 the estimate's swing shows through "
         "sooner"),
        ("[17]'s criterion does not", f"moving window: {100 * window[0]:.0f} % of samples, at "
         f"most {100 * window[1]:.0f} % (paper's filters {100 * p_window[0]:.0f} %, "
         f"{100 * p_window[1]:.0f} %)",
         "a window of raw estimates forgets: each new value enters with weight 1/W and leaves "
         "W samples later"),
        ("... and tends to zero", f"median ratio 4-8 / 20-29 ms: EWMA {p_ewma[3][0]:.1e} / "
         f"{p_ewma[3][1]:.1e} (paper's method), {ewma[3][0]:.1e} / {ewma[3][1]:.1e} (ours); "
         f"moving window {p_window[3][0]:.1e} / {p_window[3][1]:.1e}, {window[3][0]:.1e} / "
         f"{window[3][1]:.1e}",
         "after a few periods both criteria sit at the level the noise and modes 2-4 leave; "
         "with order 3 and 60 dB noise the estimate drifts once the ringing has decayed "
         "(refused by the misfit check)"),
        ("estimate in less than one cycle (1.06 ms mean)",
         f"EWMA {r_ewma[:, 3].mean():.2f} ms, moving window {r_window[:, 3].mean():.2f} ms "
         f"mean; one period {PERIOD_MS:.2f} ms",
         f"criterion floor and higher modes; the fast preset takes "
         f"{r_fast[:, 3].mean():.2f} ms (reproduce_seed000_pareto.py)"),
        ("EWMA needs less memory than [17]", f"2 numbers per parameter (Z, S) against a buffer "
         f"of W = {WINDOW}", "by construction"),
    ]
    for row in rows:
        print("  " + " | ".join(row))
    plot(args.out / "fig4_convergence.png", u, y, traces, accepted)
    print(f"\nplot in {args.out / 'fig4_convergence.png'}")
    return 0


def first_within(trace, tolerance, until_s=0.015):
    """Time (ms) from which the raw omega_n estimate stays within ``tolerance`` of f1, up to
    ``until_s``."""
    stop = int(round(until_s / SAMPLE_TIME_S))
    err = np.abs(trace.omega_n_rad_s[:stop] / MODE.omega_n_rad_s - 1.0)
    bad = np.nonzero(~(err <= tolerance))[0]
    last = bad[-1] + 1 if len(bad) else 0
    return last * SAMPLE_TIME_S * 1e3


if __name__ == "__main__":
    sys.exit(main())
