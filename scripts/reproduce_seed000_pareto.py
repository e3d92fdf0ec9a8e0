#!/usr/bin/env python3
"""Seed 000, speed against accuracy: the algebraic estimator's settings swept on the 60 dB step.

Usage: ``scripts/reproduce_seed000_pareto.py [--seeds 5] [--out DIR]`` (about 30 s).

The paper (Sec. I, Sec. IV-A, Table II) claims an estimate within one period of the 716 Hz mode
(1.40 ms), 1.06 ms on average. Set-up as ``reproduce_seed000_table2.py``: the 4-mode X axis of
Table I, 30 kHz, open loop, a 0.2 V step, ideal converters, white sensor noise at 60 dB SNR,
``--seeds`` noise seeds, estimates accepted in the first 50 ms. For every setting of a grid over
the criterion (EWMA/EWMSTD of eqs. 12-14 or the moving window of ref. [17]), its constants
(lambda_1, lambda_2, delta, W), the zeta tolerance, the integration order (``s**-nu`` of eq. 4)
and the misfit bound, the script measures the mean operation time (``n_hat T_s``) and the mean
|error| of omega_n and sigma, and draws the Pareto front of error against time.

A setting counts only if it is usable: at least 6 estimates per step on average, none more than
3 % off in omega_n, none accepted 50-500 ms after the step (no excitation) with or without
noise, and on the 35 Hz triangle (60 dB, 3 seeds) no worse in omega_n than the paper's method
as printed, on average and at worst (that method itself fails the no-excitation check). The
``fast`` variant of ``algebraic.py`` is the usable setting with the smallest mean
omega_n error whose mean operation time is within one period; the script checks that the
shipped variant is that pick. Writes ``pareto.png`` to ``--out`` (default
``runs/reproduce_seed000_pareto``); exits 1 if the shipped ``fast`` variant is not usable, not
within one period, or not the pick.
"""
from __future__ import annotations

import argparse
import itertools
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
import reproduce_seed000_table2 as table2  # noqa: E402

from nanopos_estimator.algebraic import VARIANTS, estimate_parameters  # noqa: E402
from nanopos_plant.presets import load_plant  # noqa: E402

SAMPLE_TIME_S = table2.SAMPLE_TIME_S
WINDOW_S = 0.05
MODE = load_plant("seed000_x").modes[0]
PERIOD_S = 2.0 * math.pi / MODE.omega_n_rad_s          # one period of the 716.2 Hz mode
PAPER = {"time_ms": 1.06, "omega": 0.11, "sigma": 0.23}  # Table II, step
MIN_PER_STEP = 6
MAX_OMEGA_PCT = 3.0

# The misfit bound goes with the integration order: at order 2 beta holds t**2 y unfiltered
# and good windows leave about ten times the misfit of order 3, at order 4 about a quarter
# (median misfit of the accepted step windows: 1.2e-2, 2.4e-3, 5.9e-4).
MISFITS = {2: (3e-2, 5e-2), 3: (3e-3, 6e-3), 4: (8e-4, 1.5e-3)}
FIXED = dict(integration="adams_moulton", input_hold="zero_order", min_excitation=3e-4)


def grid():
    """The swept settings (keyword overrides of ``variant="refined"``)."""
    orders = [(order, misfit) for order, bounds in MISFITS.items() for misfit in bounds]
    for order_misfit, l1, l2, delta, zeta_tol in itertools.product(
            orders, (0.1, 0.2, 0.3, 0.5), (0.2, 0.35, 0.5, 0.7), (1e-3, 2e-3, 4e-3, 8e-3),
            (None, 0.2, 0.4)):
        yield dict(FIXED, integration_order=order_misfit[0], max_misfit=order_misfit[1],
                   convergence="ewma", ewma_weight=l1, ewmstd_weight=l2, tolerance=delta,
                   zeta_tolerance=zeta_tol)
    for order_misfit, width, delta, zeta_tol in itertools.product(
            orders, (4, 6, 8, 10, 11, 12, 14, 16, 24, 32),
            (5e-4, 1e-3, 2e-3, 3e-3, 3.5e-3, 4e-3, 5e-3, 8e-3), (None, 0.2, 0.4)):
        yield dict(FIXED, integration_order=order_misfit[0], max_misfit=order_misfit[1],
                   convergence="moving_window", window_samples=width, tolerance=delta,
                   zeta_tolerance=zeta_tol)


def errors(estimates, t0_s=0.0, t1_s=math.inf):
    """Rows ``[|e_omega| %, |e_sigma| %, |e_zeta| %, operation time ms, time s]``."""
    return np.array([(abs(e.omega_n_rad_s / MODE.omega_n_rad_s - 1.0) * 100.0,
                      abs(e.sigma / MODE.sigma - 1.0) * 100.0,
                      abs(e.zeta / MODE.zeta - 1.0) * 100.0, e.operation_time_s * 1e3, e.time_s)
                     for e in estimates if t0_s <= e.time_s < t1_s]).reshape(-1, 5)


class Records:
    """The step (first 50 ms, and 50-500 ms), noiseless step and triangle records."""

    def __init__(self, n_seeds):
        n = int(round(WINDOW_S / SAMPLE_TIME_S))
        self.seeds = tuple(range(n_seeds))
        self.step = [table2.record("step", 60.0, s) for s in self.seeds]
        self.step_head = [(u[:n], y[:n]) for u, y in self.step]
        self.step_clean = table2.record("step", None, 0)
        self.triangle = [table2.record("triangle", 60.0, s) for s in range(3)]


def step_statistics(records, settings):
    """Mean |error| of omega_n, sigma, zeta, mean operation time, worst omega_n, count and mean
    time of the first estimate, over the first 50 ms of the noisy steps."""
    rows, first = [], []
    for u, y in records.step_head:
        r = errors(estimate_parameters(u, y, SAMPLE_TIME_S, **settings))
        rows.append(r)
        if len(r):
            first.append(r[0, 4] * 1e3)
    r = np.vstack(rows)
    if not len(r):
        return None
    return dict(omega=r[:, 0].mean(), sigma=r[:, 1].mean(), zeta=r[:, 2].mean(),
                time_ms=r[:, 3].mean(), omega_max=r[:, 0].max(), n=len(r),
                first_ms=float(np.mean(first)))


def triangle_errors(records, settings):
    """``(mean, max)`` |omega_n error| % over the 60 dB triangles."""
    tri = np.vstack([errors(estimate_parameters(u, y, SAMPLE_TIME_S, **settings))
                     for u, y in records.triangle])
    return (tri[:, 0].mean(), tri[:, 0].max()) if len(tri) else (math.nan, math.nan)


def usable(records, settings, stats, triangle_bound):
    """``(ok, reason)``: enough estimates, none far off, none without excitation, and on the
    triangle within ``triangle_bound = (mean, max)`` % in omega_n."""
    if stats is None or stats["n"] < MIN_PER_STEP * len(records.seeds):
        return False, "too few estimates"
    if stats["omega_max"] > MAX_OMEGA_PCT:
        return False, f"an estimate {stats['omega_max']:.1f} % off"
    late = sum(len(errors(estimate_parameters(u, y, SAMPLE_TIME_S, **settings), WINDOW_S))
               for u, y in records.step + [records.step_clean])
    if late:
        return False, f"{late} estimates without excitation"
    mean, worst = triangle_errors(records, settings)
    if not (mean <= triangle_bound[0] and worst <= triangle_bound[1]):
        return False, f"triangle: mean {mean:.2f} %, max {worst:.1f} %"
    return True, f"triangle mean {mean:.3f} %, max {worst:.2f} %"


def pareto(points):
    """Indices of the points not dominated in (time, omega error), by increasing time."""
    order = sorted(range(len(points)), key=lambda i: (points[i]["time_ms"], points[i]["omega"]))
    front, best = [], math.inf
    for i in order:
        if points[i]["omega"] < best:
            front.append(i)
            best = points[i]["omega"]
    return front


def describe(settings):
    s = settings
    crit = (f"EWMA l1={s['ewma_weight']:g} l2={s['ewmstd_weight']:g}"
            if s["convergence"] == "ewma" else f"window W={s['window_samples']}")
    return (f"order {s['integration_order']}, {crit}, delta={s['tolerance']:g}, "
            f"zeta_tol={s['zeta_tolerance']}, misfit<={s['max_misfit']:g}")


def plot(path, points, front, usable_front, default, paper_method, fast):
    fig, axes = plt.subplots(1, 2, figsize=(13, 6.4), layout="constrained")
    families = {("ewma", 2): "tab:blue", ("ewma", 3): "tab:green", ("ewma", 4): "tab:olive",
                ("moving_window", 2): "tab:purple", ("moving_window", 3): "tab:red",
                ("moving_window", 4): "tab:pink"}
    for ax, key, label, paper_value in ((axes[0], "omega", "mean |omega_n error| (%)",
                                         PAPER["omega"]),
                                        (axes[1], "sigma", "mean |sigma error| (%)",
                                         PAPER["sigma"])):
        for (crit, order), colour in families.items():
            sel = [p for p in points if p["settings"]["convergence"] == crit
                   and p["settings"]["integration_order"] == order]
            name = "EWMA (eqs. 12-14)" if crit == "ewma" else "moving window [17]"
            ax.scatter([p["time_ms"] for p in sel], [p[key] for p in sel], s=6, alpha=0.35,
                       color=colour, label=f"{name}, order {order}")
        if key == "omega":
            ax.plot([points[i]["time_ms"] for i in front], [points[i][key] for i in front],
                    "-", color="0.45", lw=1.0, label="front of all settings (most unusable)")
        ax.plot([points[i]["time_ms"] for i in usable_front],
                [points[i][key] for i in usable_front], "o-", color="k", ms=4, lw=1.6,
                label="front of the usable settings (left: its points; right: the same "
                      "settings)")
        ax.plot(PAPER["time_ms"], paper_value, "*", color="gold", mec="k", ms=17,
                label=f"paper, Table II: {PAPER['time_ms']} ms, omega_n {PAPER['omega']} %, "
                      f"sigma {PAPER['sigma']} %")
        for stats, marker, colour, size, name in (
                (paper_method, "D", "tab:orange", 8, "paper's method as printed"),
                (default, "s", "tab:cyan", 11, "default (refined)"),
                (fast, "P", "tab:red", 12, "fast preset")):
            ax.plot(stats["time_ms"], stats[key], marker, color=colour, mec="k", ms=size,
                    label=f"{name}: {stats['time_ms']:.2f} ms, omega_n {stats['omega']:.3f} %, "
                          f"sigma {stats['sigma']:.3f} %")
        ax.axvline(PERIOD_S * 1e3, color="k", ls="--", lw=1.0)
        ax.text(PERIOD_S * 1e3, 0.98, " one period\n (716.2 Hz)",
                transform=ax.get_xaxis_transform(), va="top", fontsize=8)
        ax.set_yscale("log")
        ax.set_xlim(0.7, 3.6)
        ax.set_xlabel("mean operation time n_hat T_s (ms)")
        ax.set_ylabel(label)
        ax.grid(alpha=0.3, which="both")
    axes[0].set_ylim(0.008, 3.0)
    axes[1].set_ylim(0.15, 3.0)
    axes[0].set_title("omega_n: 60 dB step, 5 noise seeds, estimates in the first 50 ms",
                      fontsize=10)
    axes[1].set_title("sigma, same settings (floor ~0.46 %: modes 2-4 add to the static gain)",
                      fontsize=10)
    handles, labels = axes[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside lower center", ncol=3, fontsize=8,
               markerscale=1.0)
    fig.suptitle(f"Seed 000: speed against accuracy of the algebraic estimator "
                 f"({len(points)} settings of the grid)", fontsize=11)
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=5, help="noise seeds of the 60 dB step")
    parser.add_argument("--out", type=pathlib.Path,
                        default=ROOT / "runs" / "reproduce_seed000_pareto")
    args = parser.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    started = time.perf_counter()
    records = Records(args.seeds)
    triangle_bound = triangle_errors(records, {"variant": "paper"})

    points = []
    for settings in grid():
        stats = step_statistics(records, settings)
        if stats is not None and stats["n"] >= MIN_PER_STEP * len(records.seeds):
            points.append(dict(stats, settings=settings))
    front = pareto(points)

    # Usability is checked along the fronts of ever smaller sets: drop the unusable points of
    # the front and recompute until the whole front is usable.
    verdicts = {}
    candidates = list(range(len(points)))
    while True:
        sub = pareto([points[i] for i in candidates])
        sub = [candidates[i] for i in sub]
        bad = []
        for i in sub:
            if i not in verdicts:
                verdicts[i] = usable(records, points[i]["settings"], points[i],
                                     triangle_bound)
            if not verdicts[i][0]:
                bad.append(i)
        if not bad:
            usable_front = sub
            break
        candidates = [i for i in candidates if i not in bad]

    within = [i for i in usable_front if points[i]["time_ms"] <= PERIOD_S * 1e3]
    pick = min(within, key=lambda i: points[i]["omega"]) if within else None
    # The best EWMA setting within one period, for comparison (checked in order of accuracy).
    best_ewma = None
    for i in sorted((i for i, p in enumerate(points) if p["settings"]["convergence"] == "ewma"
                     and p["time_ms"] <= PERIOD_S * 1e3), key=lambda i: points[i]["omega"]):
        if i not in verdicts:
            verdicts[i] = usable(records, points[i]["settings"], points[i], triangle_bound)
        if verdicts[i][0]:
            best_ewma = i
            break

    default = step_statistics(records, {})
    paper_method = step_statistics(records, {"variant": "paper"})
    fast = step_statistics(records, {"variant": "fast"})
    fast_ok, fast_note = usable(records, {"variant": "fast"}, fast, triangle_bound)
    default_triangle = triangle_errors(records, {})

    print(f"Seed 000, speed against accuracy: {len(points)} usable-count settings of the "
          f"grid, 60 dB step, {args.seeds} seeds, first 50 ms; one period = "
          f"{PERIOD_S * 1e3:.3f} ms")
    print("\nFRONT OF THE USABLE SETTINGS (mean |error| %, mean operation time, first estimate)")
    print(f"  {'time ms':>7s} {'first':>6s} {'omega':>6s} {'max':>5s} {'sigma':>6s} "
          f"{'zeta':>5s} {'n':>4s}  settings")
    for i in usable_front:
        p = points[i]
        print(f"  {p['time_ms']:7.3f} {p['first_ms']:6.2f} {p['omega']:6.3f} "
              f"{p['omega_max']:5.2f} {p['sigma']:6.3f} {p['zeta']:5.1f} {p['n']:4d}  "
              f"{describe(p['settings'])}")
    refused = [(points[i], verdicts[i][1]) for i in verdicts if not verdicts[i][0]]
    print(f"\n{len(refused)} faster or more accurate settings refused as unusable, e.g.:")
    for p, why in sorted(refused, key=lambda pr: pr[0]["time_ms"])[:6]:
        print(f"  {p['time_ms']:6.3f} ms {p['omega']:6.3f} %: {why} ({describe(p['settings'])})")

    print("\nPAPER | OURS | WHY")
    rows = [
        ("Table II step: operation time", f"{PAPER['time_ms']} ms mean (1.05 min)",
         f"default {default['time_ms']:.2f} ms, paper's method {paper_method['time_ms']:.2f} ms",
         "criterion floor and higher modes (reproduce_seed000_table2.py)"),
        ("Table II step: omega_n / sigma error", f"{PAPER['omega']} % / {PAPER['sigma']} %",
         f"default {default['omega']:.3f} % / {default['sigma']:.3f} %", ""),
        ("estimate within one period", f"yes ({PERIOD_S * 1e3:.2f} ms)",
         f"fast preset {fast['time_ms']:.2f} ms mean, first estimate {fast['first_ms']:.2f} ms",
         "see the front above"),
        ("... at what accuracy", "0.11 % / 0.23 %",
         f"fast {fast['omega']:.3f} % (max {fast['omega_max']:.2f} %) / {fast['sigma']:.3f} %, "
         f"zeta {fast['zeta']:.1f} %, {fast['n']} estimates",
         f"usable: {fast_ok} ({fast_note})"),
    ]
    fast_triangle = triangle_errors(records, {"variant": "fast"})
    rows.append(("35 Hz triangle, 60 dB: omega_n mean / max", "0.62 % / 2.30 %",
                 f"default {default_triangle[0]:.2f} / {default_triangle[1]:.2f} %, fast "
                 f"{fast_triangle[0]:.2f} / {fast_triangle[1]:.2f} %, paper's method "
                 f"{triangle_bound[0]:.2f} / {triangle_bound[1]:.2f} % (the bound)",
                 "the fast preset's price: windows closed within a period of a weakly excited "
                 "mode"))
    fastest = min((points[i] for i in usable_front), key=lambda p: p["time_ms"])
    rows.append(("fastest usable mean time", "1.06 ms",
                 f"{fastest['time_ms']:.2f} ms at {fastest['omega']:.3f} % omega_n",
                 "faster settings refuse too little (late or far-off estimates)"))
    if best_ewma is not None:
        p = points[best_ewma]
        rows.append(("best EWMA criterion within one period", "-",
                     f"{p['time_ms']:.2f} ms, {p['omega']:.3f} % omega_n, {p['sigma']:.3f} % "
                     f"sigma ({describe(p['settings'])})",
                     "the moving window closes sooner at equal omega_n accuracy"))
    for row in rows:
        print("  " + " | ".join(row))

    failures = []
    if not fast_ok:
        failures.append(f"fast variant not usable: {fast_note}")
    if fast["time_ms"] > PERIOD_S * 1e3:
        failures.append(f"fast variant takes {fast['time_ms']:.3f} ms > one period")
    if pick is not None:
        picked = points[pick]["settings"]
        shipped = {k: VARIANTS["fast"][k] for k in picked}
        same = all(shipped[k] == picked[k] for k in picked)
        print(f"\npick (smallest omega_n error within one period): {describe(picked)}: "
              f"{points[pick]['time_ms']:.3f} ms, {points[pick]['omega']:.3f} %")
        print(f"shipped variant 'fast' {'is' if same else 'IS NOT'} that pick")
        if not same:
            failures.append("fast variant is not the pick")
        if default["omega"] < fast["omega"]:
            print(f"default kept: {default['time_ms'] - fast['time_ms']:.2f} ms slower, "
                  f"{fast['omega'] / default['omega']:.2f}x more accurate in omega_n, zeta "
                  f"{default['zeta']:.1f} % against {fast['zeta']:.1f} %, triangle worst "
                  f"{default_triangle[1]:.2f} % against {fast_triangle[1]:.2f} %")
        else:
            print("fast is also more accurate in omega_n: the default should move")
    else:
        failures.append("no usable setting within one period")

    print("\nFAST AND DEFAULT ON MORE CASES (step, first 50 ms; mean |error| %; late = 50-500 ms)")
    for name, settings in (("fast", {"variant": "fast"}), ("default", {})):
        for label, snr_db, seeds in (("60 dB, 10 seeds", 60.0, range(10)),
                                     ("40 dB, 5 seeds", 40.0, range(5)),
                                     ("noiseless", None, (0,))):
            rows = table2.estimates_for("step", snr_db, tuple(seeds), settings)
            late = table2.estimates_for("step", snr_db, tuple(seeds), settings, WINDOW_S, 0.5)
            if not len(rows):
                print(f"  {name:8s} {label:16s} no estimate")
                continue
            print(f"  {name:8s} {label:16s} n {len(rows):3d}  omega_n {rows[:, 0].mean():.3f} "
                  f"(max {rows[:, 0].max():.2f})  sigma {rows[:, 1].mean():.3f}  zeta "
                  f"{rows[:, 2].mean():5.1f}  time {rows[:, 3].mean():.3f} ms  late {len(late)}")

    plot(args.out / "pareto.png", points, front, usable_front, default, paper_method, fast)
    print(f"\nplot in {args.out / 'pareto.png'} ({time.perf_counter() - started:.0f} s)")
    if failures:
        print("FAIL: " + "; ".join(failures))
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
