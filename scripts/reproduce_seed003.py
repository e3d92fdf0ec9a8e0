#!/usr/bin/env python3
"""Reproduce the Sec. 4 analysis of seed 003 (PI² with optimal filter tuning) on its stage preset.

Prints a table ``quantity | paper | ours | note`` and writes Fig. 2-, 3- and 4-style plots to
``runs/reproduce_seed003/``. Exits 1 if a figure falls outside the stated tolerances
(optimal cut-off 1 %, margins 0.05 dB / 0.2°, bandwidth ratio >= 10).

Usage: ``python scripts/reproduce_seed003.py [--out DIR]``
"""
from __future__ import annotations

import argparse
import dataclasses
import math
import pathlib
import sys

from bootstrap import ROOT  # noqa: E402,F401  (puts src/ packages on sys.path)

# isort: split

import matplotlib  # noqa: E402
import matplotlib.patches  # noqa: E402

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from nanopos_controller import pi2_analysis as pi2  # noqa: E402
from nanopos_plant.presets import load_plant  # noqa: E402

SAMPLE_TIME_S = 20e-6  # Sec. 2.2, dSPACE DS1103
CUTOFF_TOL = 0.01
GM_TOL_DB, PM_TOL_DEG = 0.05, 0.2
UNSTABLE_COLOUR = "#e8b4b4"


class Table:
    """Rows of ``quantity | paper | ours | note``; remembers failed checks."""

    def __init__(self):
        self.rows, self.failures = [], []

    def add(self, quantity, paper, ours, note="", ok=None):
        if ok is False:
            self.failures.append(quantity)
            note = f"FAIL {note}".strip()
        self.rows.append((quantity, paper, ours, note))

    def print(self):
        widths = [max(len(str(r[i])) for r in self.rows + [("quantity", "paper", "ours", "")])
                  for i in range(3)]
        header = ("quantity", "paper", "ours", "note")
        for row in [header, tuple("-" * w for w in widths) + ("-" * 4,)] + self.rows:
            print(" | ".join(str(c).ljust(w) for c, w in zip(row[:3], widths)) + " | " + row[3])


def margin_rows(table, label, result, paper_gm_db, paper_pm_deg, *, check=True):
    dgm = result.gain_margin_db - paper_gm_db
    dpm = result.phase_margin_deg - paper_pm_deg
    table.add(f"{label}: gain margin", f"{paper_gm_db:.2f} dB", f"{result.gain_margin_db:.2f} dB",
              f"Δ {dgm:+.3f} dB", ok=abs(dgm) <= GM_TOL_DB if check else None)
    table.add(f"{label}: phase margin", f"{paper_pm_deg:.1f}°", f"{result.phase_margin_deg:.2f}°",
              f"Δ {dpm:+.3f}°", ok=abs(dpm) <= PM_TOL_DEG if check else None)


def plot_eigenvalue_locus(path, analysis):
    """Fig. 2: closed-loop eigenvalues of the PI loop (k_p, k_i*) as the filter cut-off varies."""
    base = dataclasses.replace(analysis.pi_loop, k_i=analysis.k_i_star)

    def eigenvalues(cutoff_hz):
        loop = dataclasses.replace(base, cutoff_hz=float(cutoff_hz))
        lam = np.linalg.eigvals(pi2.closed_loop_state_space(loop).a)
        return lam[lam.imag >= 0.0]  # the loci are symmetric about the real axis

    cutoffs_hz = np.logspace(0.0, 6.0, 1201)
    points = [(lam, math.log10(f)) for f in cutoffs_hz for lam in eigenvalues(f)]
    lam = np.array([p[0] for p in points])
    colour = np.array([p[1] for p in points])
    marks = [(cutoffs_hz[0], "o", f"$f_c$ = {cutoffs_hz[0]:.0f} Hz (≈ 0)"),
             (analysis.optimal_cutoff_hz, "^",
              f"$f_c = f_o$ = {analysis.optimal_cutoff_hz:.1f} Hz"),
             (analysis.nyquist_hz, "D", f"$f_c = f_n$ = {analysis.nyquist_hz / 1e3:.0f} kHz"),
             (cutoffs_hz[-1], "s", f"$f_c$ = {cutoffs_hz[-1] / 1e6:.0f} MHz (≈ ∞)")]
    views = [("all eigenvalues (filter poles run out along ±45°)", 1e3, "krad/s",
              (-60, 5), (0, 60)),
             ("detail: stage resonance pair", 1.0, "rad/s", (-130, 20), (4820, 4950)),
             ("detail: integrator and slow filter poles", 1.0, "rad/s", (-700, 50), (0, 800))]
    fig, axes = plt.subplots(1, 3, figsize=(15, 5.4), layout="constrained")
    for ax, (title, scale, unit, xlim, ylim) in zip(axes, views):
        sc = ax.scatter(lam.real / scale, lam.imag / scale, c=colour, s=3, cmap="viridis",
                        vmin=0.0, vmax=6.0)
        for f, marker, label in marks:
            mark = eigenvalues(f)
            ax.scatter(mark.real / scale, mark.imag / scale, marker=marker, s=60,
                       facecolors="none", edgecolors="crimson", linewidths=1.4, label=label)
        ax.axvline(0.0, color="k", lw=0.8)
        ax.set_xlim(*xlim)
        ax.set_ylim(*ylim)
        ax.set_xlabel(f"Re λ ({unit})")
        ax.set_ylabel(f"Im λ ({unit})")
        ax.set_title(title, fontsize=10)
        ax.grid(alpha=0.3)
    handles, labels = axes[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside lower center", ncol=4, fontsize=9)
    fig.colorbar(sc, ax=axes, label="log10 filter cut-off $f_c$ (Hz)")
    fig.suptitle("Closed-loop eigenvalue loci vs filter cut-off: PI loop, "
                 f"k_p = {base.k_p:g} V/µm, k_i = k_i* = {base.k_i:.0f} V/(µm s)", fontsize=11)
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_objective_map(path, analysis, row_minimisers):
    """Fig. 3: eq. (14) over (k_i, k_ii) at the optimal cut-off, unstable region masked."""
    ratios = np.linspace(0.15, 15.0, 100)
    k_iis = np.linspace(0.0, 2.0e7, 81)
    grid = analysis.objective_frequencies_hz
    j = np.array([[pi2.flatness_objective(dataclasses.replace(
        analysis.pi2_loop, k_i=float(r * analysis.k_i_star), k_ii=float(kii)), grid)
        for r in ratios] for kii in k_iis])
    fig, ax = plt.subplots(figsize=(8, 5.5))
    ax.set_facecolor(UNSTABLE_COLOUR)
    log_j = np.log10(np.where(np.isfinite(j), j, np.nan))
    mesh = ax.pcolormesh(ratios, k_iis / 1e6, log_j, cmap="gray", shading="auto",
                         vmax=np.nanpercentile(log_j, 95))  # the rim near the limit saturates
    ax.add_patch(matplotlib.patches.Rectangle((0, 0), 0, 0, color=UNSTABLE_COLOUR,
                                              label="unstable (max Re λ ≥ 0)"))
    fig.colorbar(mesh, label="log10 J (eq. 14), dimensionless")
    rows = np.array(row_minimisers)
    ax.plot(rows[:, 0], rows[:, 1] / 1e6, "o", color="tab:orange", ms=4,
            label="minimum of J along k_i for each k_ii")
    ax.plot(analysis.pi2_loop.k_i / analysis.k_i_star, analysis.pi2_loop.k_ii / 1e6, "*",
            color="tab:red", ms=13, label="paper's PI² choice (8.4 k_i*, 5.7e6)")
    pi_ratio = analysis.k_i_optimal / analysis.k_i_star
    ax.plot(pi_ratio, 0.0, "D", color="tab:cyan", ms=7, clip_on=False,
            label=f"PI optimum ({pi_ratio:.2f} k_i*)")
    ax.set_xlabel("integral gain k_i / k_i* (1)")
    ax.set_ylabel("double-integral gain k_ii (10⁶ V/(µm s²))")
    ax.set_title(f"Eq. (14) at f_c = {analysis.optimal_cutoff_hz:.1f} Hz, k_p = "
                 f"{analysis.pi2_loop.k_p:g} V/µm; dark = flat |M|", fontsize=10)
    ax.legend(loc="upper left", fontsize=8, framealpha=0.9)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def plot_frequency_response(path, analysis):
    """Fig. 4: |M| and phase of M for the nominal and optimal tunings."""
    f = np.logspace(0.0, math.log10(analysis.nyquist_hz), 3000)
    cases = [(analysis.nominal_loop, "PI², f_c = f_n (nominal)", analysis.bandwidth_nominal_hz),
             (analysis.pi_loop, "PI, f_c = f_o (optimal)", pi2.bandwidth_hz(analysis.pi_loop)),
             (analysis.pi2_loop, "PI², f_c = f_o (optimal)", analysis.bandwidth_optimal_hz)]
    fig, (mag, ph) = plt.subplots(2, 1, figsize=(8, 6.5), sharex=True)
    for loop, label, bw in cases:
        m = pi2.complementary_sensitivity(loop, f)
        line, = mag.semilogx(f, 20 * np.log10(np.abs(m)), label=f"{label}, BW {bw:.0f} Hz")
        mag.plot(bw, -3.0, "o", color=line.get_color())
        ph.semilogx(f, np.degrees(np.unwrap(np.angle(m))), color=line.get_color())
    mag.axhline(-3.0, color="k", lw=0.7, ls="--")
    mag.set_ylim(-40, 20)
    mag.set_ylabel("|M(j2πf)| (dB)")
    mag.legend(loc="lower left", fontsize=8)
    mag.grid(alpha=0.3, which="both")
    mag.set_title("Complementary sensitivity M = y/r (dot: −3 dB bandwidth)", fontsize=10)
    ph.set_ylabel("∠M (deg)")
    ph.set_xlabel("frequency f (Hz)")
    ph.grid(alpha=0.3, which="both")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=pathlib.Path, default=ROOT / "runs" / "reproduce_seed003")
    args = parser.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)

    mode = load_plant("seed003_stage").modes[0]
    zeta, omega0_rad_s, beta0 = mode.zeta, mode.omega_n_rad_s, mode.sigma**2
    a = pi2.analyze(zeta, omega0_rad_s, beta0, sample_time_s=SAMPLE_TIME_S)
    ks = a.k_i_star
    grid = a.objective_frequencies_hz
    print(f"seed 003 stage: zeta = {zeta}, f0 = {omega0_rad_s / 2 / math.pi:.1f} Hz, "
          f"beta0 = {beta0:.4g} um/(V s^2); k_p = {a.pi_loop.k_p} V/um, "
          f"f_n = {a.nyquist_hz:.0f} Hz; eq. 14 on {len(grid)} log-spaced "
          f"points {grid[0]:g} Hz .. {grid[-1]:.0f} Hz\n")

    t = Table()
    t.add("k_p* (eq. 12, sensor 100 kHz)", "≈ 35 V/µm", f"{a.k_p_star:.2f} V/µm",
          "paper rounds down ('k_p ≲ 35')")
    t.add("k_i* (eq. 13)", "-", f"{ks:.1f} V/(µm s)")
    nyquist_pi = dataclasses.replace(a.pi_loop, cutoff_hz=a.nyquist_hz, k_i=ks)
    t.add("max Re λ, PI (k_i*) at f_c = f_n", "> 0 (unstable)",
          f"{pi2.spectral_abscissa_rad_s(nyquist_pi):+.1f} rad/s", "Fig. 2",
          ok=pi2.spectral_abscissa_rad_s(nyquist_pi) > 0)
    rel = a.optimal_cutoff_hz / 850.0 - 1.0
    t.add("optimal cut-off f_o", "≈ 850 Hz", f"{a.optimal_cutoff_hz:.1f} Hz",
          f"Δ {100 * rel:+.2f} %", ok=abs(rel) <= CUTOFF_TOL)
    t.add("max Re λ at f_o (PI, k_i*)", "-", f"{a.optimal_spectral_abscissa_rad_s:.1f} rad/s")
    t.add("k_i margin at f_o", "≈ 14.8 k_i*", f"{a.k_i_margin / ks:.2f} k_i*")
    t.add("eq. 14 argmin k_i, log grid", "≈ 7.5 k_i*", f"{a.k_i_optimal / ks:.2f} k_i*",
          "this module's default grid")
    linear = np.linspace(grid[0], grid[-1], len(grid))
    k_lin = pi2.optimal_integral_gain(a.pi_loop, k_i_max=a.k_i_margin, frequency_hz=linear)
    t.add("eq. 14 argmin k_i, linear grid", "≈ 7.5 k_i*", f"{k_lin / ks:.2f} k_i*",
          "same ends, linear spacing: grid matters")

    paper_pi = dataclasses.replace(a.pi_loop, cutoff_hz=850.0, k_i=7.5 * ks)
    margin_rows(t, "PI at (850 Hz, 7.5 k_i*)", pi2.margins(paper_pi), 5.93, 57.2)
    margin_rows(t, "PI at our (f_o, argmin)", a.pi_margins, 5.93, 57.2, check=False)
    paper_pi2 = dataclasses.replace(a.pi2_loop, cutoff_hz=850.0)
    margin_rows(t, "PI² at (850 Hz, 8.4 k_i*, 5.7e6)", pi2.margins(paper_pi2), 4.36, 29.3)
    row_k_i = pi2.optimal_integral_gain(a.pi2_loop, k_i_max=15 * ks,
                                        frequency_hz=grid)
    t.add("eq. 14 argmin k_i at k_ii = 5.7e6", "8.4 k_i* (chosen)", f"{row_k_i / ks:.2f} k_i*",
          "paper's pair is not an argmin of eq. 14")
    margin_rows(t, "PI² at (f_n, 0.60 k_i*, 1e5)", a.nominal_margins, 4.15, 44.5)
    nyquist_pi_loop = dataclasses.replace(a.nominal_loop, k_ii=0.0)
    margin_n = pi2.integral_gain_margin(nyquist_pi_loop)
    k_n = pi2.optimal_integral_gain(nyquist_pi_loop, k_i_max=margin_n,
                                    frequency_hz=grid)
    t.add("eq. 14 argmin k_i at f_n (PI)", "on the stability limit",
          f"{k_n / ks:.3f} k_i*", f"the margin there is {margin_n / ks:.3f} k_i*")
    ratio = a.bandwidth_optimal_hz / a.bandwidth_nominal_hz
    for label, bandwidth in (("nominal (f_n)", a.bandwidth_nominal_hz),
                             ("optimal (f_o)", a.bandwidth_optimal_hz)):
        t.add(f"bandwidth, PI² {label}", "-", f"{bandwidth:.1f} Hz", "first −3 dB point of M")
    t.add("bandwidth ratio", "> 10x", f"{ratio:.1f}x", "'more than an order of magnitude'",
          ok=ratio >= 10.0)

    alt = pi2.analyze(zeta, omega0_rad_s, beta0, sample_time_s=SAMPLE_TIME_S,
                      k_p=0.1 * a.k_p_star)
    t.add("reading k_p = 0.1 k_p*: f_o, margin", "850 Hz, 14.8 k_i*",
          f"{alt.optimal_cutoff_hz:.0f} Hz, {alt.k_i_margin / ks:.2f} k_i*", "ruled out")
    sensor = pi2.analyze(zeta, omega0_rad_s, beta0, sample_time_s=SAMPLE_TIME_S,
                         sensor_in_loop=True)
    t.add("sensor in loop: f_o, margin", "850 Hz, 14.8 k_i*",
          f"{sensor.optimal_cutoff_hz:.1f} Hz, {sensor.k_i_margin / ks:.2f} k_i*", "small effect")
    sensor_pm = pi2.margins(dataclasses.replace(paper_pi2, sensor_cutoff_hz=100e3))
    t.add("sensor in loop: PI² margins", "4.36 dB, 29.3°",
          f"{sensor_pm.gain_margin_db:.2f} dB, {sensor_pm.phase_margin_deg:.2f}°", "at the edge")
    zoh = pi2.margins(dataclasses.replace(paper_pi, delay_s=SAMPLE_TIME_S / 2))
    t.add("ZOH τ_s/2 in loop: PI margins", "5.93 dB, 57.2°",
          f"{zoh.gain_margin_db:.2f} dB, {zoh.phase_margin_deg:.2f}°", "paper has no delay")
    t.print()

    row_minimisers = []
    for kii in np.linspace(0.0, 1.5e7, 16):
        loop = dataclasses.replace(a.pi2_loop, k_ii=float(kii))
        try:
            k = pi2.optimal_integral_gain(loop, k_i_max=15 * ks,
                                          frequency_hz=grid)
        except ValueError:
            continue
        row_minimisers.append((k / ks, kii))
    plot_eigenvalue_locus(args.out / "fig2_eigenvalue_locus.png", a)
    plot_objective_map(args.out / "fig3_objective_map.png", a, row_minimisers)
    plot_frequency_response(args.out / "fig4_frequency_response.png", a)
    print(f"\nplots in {args.out}")
    if t.failures:
        print("outside tolerance: " + "; ".join(t.failures))
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
