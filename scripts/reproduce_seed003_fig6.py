#!/usr/bin/env python3
"""Seed 003, Fig. 6 and Sec. 6: the error spectrum at the 781 Hz resonance under nominal and
optimal tuning, and the optimally tuned PI² beside IRC on the same stage.

Usage: ``python scripts/reproduce_seed003_fig6.py [--out DIR]`` (about 20 s).

Set-up (Sec. 5): the seed 003 stage (Table 1) in the rig's loop at 50 kHz, 16-bit DAC over
+-15 V (no saturation), the rig's default 0.1 nm sensor noise (1 V/µm), a 50 Hz, 1 µm triangle
for 1.2 s; errors are the stage error ``r - y`` (``y`` re-simulated from the recorded DAC
voltage, as ``reproduce_seed003_windup.py`` does), their PSD by Welch (Hann, 2**15 samples,
1.5 Hz bins) over 0.2-1.2 s, in dB re 1 µm²/Hz. The conditional PI² (``pi2_law``, law
``pi2``) with the nominal (filters at 25 kHz, 0.60 k_i*, 1e5) and optimal (filters at
849.8 Hz, 8.4 k_i*, 5.7e6) tunings of ``pi2.analyze``, feed-forward eq. (2) with K_d estimated
online from a start 10 % short (the hardware's situation) or exact. The paper's "781 Hz
component" is read as the largest PSD value within ±10 % of 781 Hz; the band's power is given
too.

Sec. 6 says the optimally tuned filters give "very similar results as when applying integral
resonance control". IRC with integral tracking (``irc``, eq. 16 of seed 000 from Table 1's
``omega_0, zeta, sigma = sqrt(beta_0)``) runs on the same stage, with no filters (as eq. 16 is
designed) and with the nominal 25 kHz filters; both laws are compared by their complementary
sensitivity ``M = y/r`` (continuous models: ``pi2.complementary_sensitivity`` and the IRC loop
below), the 50 Hz tracking error and the 781 Hz PSD. PI² is also run without its feed-forward,
for a feedback-only comparison with IRC, which has none.

Prints ``quantity | paper | ours | why`` and writes ``fig6_error_psd.png`` to ``--out`` (default
``runs/reproduce_seed003_fig6``). Exits 1 if the optimal tuning does not lower the 781 Hz PSD
of the realistic case (LS feed-forward, C² triangle) by at least 6 dB, or an IRC loop run is
refused by the stability check.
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
import scipy.signal  # noqa: E402
from reproduce_seed003_windup import RoundedTriangle, Table  # noqa: E402

from nanopos_controller import irc, stability  # noqa: E402
from nanopos_controller import pi2_analysis as pi2  # noqa: E402
from nanopos_controller import pi2_law as cpi2  # noqa: E402
from nanopos_plant.chain import discretise_chain  # noqa: E402
from nanopos_plant.daq import Converter, DaqChain  # noqa: E402
from nanopos_plant.presets import load_plant  # noqa: E402
from nanopos_plant.reference import Triangle  # noqa: E402
from nanopos_rig.sample_loop import SampleLoop  # noqa: E402

SAMPLE_TIME_S = 20e-6
AMPLITUDE_UM, FREQUENCY_HZ = 1.0, 50.0
DURATION_S, FROM_S = 1.2, 0.2
WIDE_V = 15.0
BETA_K_V = 2.0
NOISE_V = 1e-4
CORNER_S = 1e-3
FEEDFORWARD_ERROR = 0.9
NPERSEG = 2 ** 15
RESONANCE_HZ = 781.0
BAND = (0.9 * RESONANCE_HZ, 1.1 * RESONANCE_HZ)
PAPER_DB = {"nominal": -63.0, "optimal": -75.0}
PAPER_RMS_NM = {"nominal": 67.0, "optimal": 14.0}


def run(stage, cutoff_hz, scheme, params, reference):
    """The law in the rig's loop; returns ``(time_s, r, u, y)`` with ``y`` the stage output."""
    daq = DaqChain(dac=Converter(bits=16, min_v=-WIDE_V, max_v=WIDE_V),
                   sensor_noise_std_v=NOISE_V, reconstruction_cutoff_hz=cutoff_hz,
                   anti_aliasing_cutoff_hz=cutoff_hz)
    rig = SampleLoop(stage, daq, SAMPLE_TIME_S, reference, scheme=scheme, tuning=params, seed=0)
    n = int(round(DURATION_S / SAMPLE_TIME_S))
    blocks = [rig.run_block(min(5000, n - k)) for k in range(0, n, 5000)]
    r = np.concatenate([b.reference for b in blocks])
    u = np.concatenate([b.actuator_v for b in blocks])
    chain = discretise_chain(stage, DaqChain(reconstruction_cutoff_hz=cutoff_hz), SAMPLE_TIME_S)
    num, den = scipy.signal.ss2tf(chain.a, chain.b_u[:, None], chain.c[None, :],
                                  np.zeros((1, 1)))
    return np.arange(n) * SAMPLE_TIME_S, r, u, scipy.signal.lfilter(num[0], den, u)


def spectrum(error_um):
    """Welch PSD of the settled error, µm²/Hz."""
    settled = error_um[int(round(FROM_S / SAMPLE_TIME_S)):]
    return scipy.signal.welch(settled, fs=1.0 / SAMPLE_TIME_S, nperseg=NPERSEG)


def resonance_figures(error_um):
    """``(rms nm, PSD at the resonance dB re 1 µm²/Hz, largest harmonic line in the band dB,
    its frequency)``. The resonance value is the mean PSD within ±5 Hz of 781 Hz: between the
    triangle's 750 and 850 Hz harmonics, what the broadband excitation (DAC quantisation,
    sensor noise) makes of the resonance in the loop."""
    f, p = spectrum(error_um)
    band = (f >= BAND[0]) & (f <= BAND[1])
    k = np.argmax(p[band])
    at = np.abs(f - RESONANCE_HZ) <= 5.0
    settled = error_um[int(round(FROM_S / SAMPLE_TIME_S)):]
    return (1e3 * float(np.sqrt(np.mean(settled ** 2))), 10 * math.log10(np.mean(p[at])),
            10 * math.log10(p[band][k]), float(f[band][k]))


def irc_complementary_sensitivity(tuning, stage_mode, cutoff_hz, frequency_hz):
    """``y/r`` of the IRC loop ``u = K_d/s (y_m + d u + w)``, ``w = K_t/s (r - y_m)``,
    ``y = W_rc G u``, ``y_m = W_aa y`` (seed 000, Fig. 7; ``irc.py``), continuous time:
    ``y/r = P C K_t/s / (1 - C (1 - K_t/s) W_aa P)`` with ``C = K_d / (s - K_d d)``,
    ``P = W_rc G``."""
    s = 2j * np.pi * np.asarray(frequency_hz, float)
    w0, z, b0 = stage_mode.omega_n_rad_s, stage_mode.zeta, stage_mode.sigma ** 2
    g = b0 / (s * s + 2 * z * w0 * s + w0 * w0)
    if cutoff_hz:
        wc = 2 * math.pi * cutoff_hz
        filt = wc * wc / (s * s + math.sqrt(2.0) * wc * s + wc * wc)
    else:
        filt = np.ones_like(s)
    p = filt * g
    c = tuning.k_d / (s - tuning.k_d * tuning.d)
    return p * c * tuning.k_t / s / (1.0 - c * (1.0 - tuning.k_t / s) * filt * p)


def bandwidth(frequency_hz, response):
    below = np.nonzero(np.abs(response) < 1.0 / math.sqrt(2.0))[0]
    return float(frequency_hz[below[0]]) if len(below) else math.nan


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=pathlib.Path,
                        default=ROOT / "runs" / "reproduce_seed003_fig6")
    args = parser.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    stage = load_plant("seed003_stage")
    mode = stage.modes[0]
    analysis = pi2.analyze(mode.zeta, mode.omega_n_rad_s, mode.sigma ** 2,
                           sample_time_s=SAMPLE_TIME_S)
    k_d = mode.sigma ** 2 / mode.omega_n_rad_s ** 2
    tunings = {"nominal": analysis.nominal_loop, "optimal": analysis.pi2_loop}
    references = {"C² triangle": RoundedTriangle(AMPLITUDE_UM, FREQUENCY_HZ, CORNER_S),
                  "rig triangle": Triangle(AMPLITUDE_UM, FREQUENCY_HZ)}
    feedforwards = {"10 % short (K_d fixed)": dict(estimate_k_d=False,
                                                   k_d_initial=k_d / FEEDFORWARD_ERROR),
                    "LS from 10 % short": dict(k_d_initial=k_d / FEEDFORWARD_ERROR),
                    "exact K_d": dict(estimate_k_d=False)}

    def pi2_params(loop, **flags):
        return cpi2.params_from_loop(loop, sample_time_s=SAMPLE_TIME_S, u_min_v=-WIDE_V,
                                     u_max_v=WIDE_V, beta_k_v=BETA_K_V, **flags)

    runs, figures = {}, {}
    for ref_label, reference in references.items():
        for ff_label, flags in feedforwards.items():
            for tuning_label, loop in tunings.items():
                key = (ref_label, ff_label, tuning_label)
                runs[key] = run(stage, loop.cutoff_hz, "pi2", pi2_params(loop, **flags),
                                reference)
                figures[key] = resonance_figures(runs[key][1] - runs[key][3])

    fig6 = Table(f"Fig. 6: PSD of the error r - y, {FREQUENCY_HZ:g} Hz 1 µm triangle, nominal vs "
                 f"optimal tuning, dB re 1 µm²/Hz: at 781 Hz (mean over ±5 Hz) and the largest "
                 f"harmonic line within {BAND[0]:.0f}-{BAND[1]:.0f} Hz; RMS over "
                 f"{FROM_S:g}-{DURATION_S:g} s")
    failures = []
    for ref_label in references:
        for ff_label in feedforwards:
            nom = figures[ref_label, ff_label, "nominal"]
            opt = figures[ref_label, ff_label, "optimal"]
            drop = nom[1] - opt[1]
            realistic = ref_label.startswith("C²") and ff_label.startswith("10")
            ok = (drop >= 6.0 and nom[2] - opt[2] >= 3.0) if realistic else None
            if ok is False:
                failures.append(f"781 Hz drop {drop:.1f} dB, line {nom[2] - opt[2]:.1f} dB")
            fig6.add(f"{ref_label}, feed-forward {ff_label}: PSD at 781 Hz", "-63 -> -75 dB/Hz",
                     f"{nom[1]:.1f} -> {opt[1]:.1f} dB/Hz ({-drop:+.1f} dB)",
                     "the hardware's case" if realistic else "", ok=ok)
            fig6.add(f"{ref_label}, feed-forward {ff_label}: largest line near 781 Hz", "-",
                     f"{nom[2]:.1f} ({nom[3]:.0f} Hz) -> {opt[2]:.1f} dB/Hz ({opt[3]:.0f} Hz), "
                     f"{opt[2] - nom[2]:+.1f} dB")
            fig6.add(f"{ref_label}, feed-forward {ff_label}: RMS error", "67 -> 14 nm",
                     f"{nom[0]:.1f} -> {opt[0]:.1f} nm")
    # What the loops predict: a harmonic line is scaled by |S| at its frequency, a broadband
    # excitation of the stage by |G S| at the resonance.
    def sensitivity(loop, f_hz):
        return 1.0 / (1.0 + pi2.loop_gain(loop, f_hz))

    stage_g = mode.sigma ** 2 / ((2j * math.pi * RESONANCE_HZ) ** 2 + 2 * mode.zeta
                                 * mode.omega_n_rad_s * 2j * math.pi * RESONANCE_HZ
                                 + mode.omega_n_rad_s ** 2)
    s_750 = [20 * math.log10(abs(sensitivity(tunings[t], 750.0))) for t in tunings]
    gs_781 = [20 * math.log10(abs(stage_g * sensitivity(tunings[t], RESONANCE_HZ)))
              for t in tunings]
    fig6.add("loop model: |S| at 750 Hz (the line), nominal -> optimal", "-",
             f"{s_750[0]:+.1f} -> {s_750[1]:+.1f} dB ({s_750[1] - s_750[0]:+.1f} dB)")
    fig6.add("loop model: |G S| at 781 Hz (broadband excitation of the stage)", "-",
             f"{gs_781[0]:+.1f} -> {gs_781[1]:+.1f} dB ({gs_781[1] - gs_781[0]:+.1f} dB)")
    fig6.print()

    # --- Sec. 6: PI² with optimal filters beside IRC ------------------------------------
    irc_tuning = irc.tune_irc(mode.omega_n_rad_s, mode.zeta, mode.sigma)
    irc_params = irc_tuning.params(SAMPLE_TIME_S, -WIDE_V, WIDE_V)
    irc_cases = {"IRC, no filters": 0.0, f"IRC, filters at {analysis.nyquist_hz / 1e3:g} kHz":
                 analysis.nyquist_hz}
    f_dense = np.geomspace(1.0, 5000.0, 40000)
    m_opt = pi2.complementary_sensitivity(analysis.pi2_loop, f_dense)
    m_nom = pi2.complementary_sensitivity(analysis.nominal_loop, f_dense)
    m_irc = {label: irc_complementary_sensitivity(irc_tuning, mode, cutoff, f_dense)
             for label, cutoff in irc_cases.items()}
    # Check of the IRC loop formula: without filters y/r is eq. 16's Butterworth pattern.
    s = 2j * np.pi * f_dense
    wd = irc_tuning.omega_d_rad_s
    butterworth = wd ** 4 / (s ** 4 + irc.ALPHA * wd * s ** 3 + irc.BETA * wd ** 2 * s ** 2
                             + irc.ALPHA * wd ** 3 * s + wd ** 4)
    formula_error = float(np.max(np.abs(m_irc["IRC, no filters"] - butterworth)))

    verdicts = {}
    for label, cutoff in irc_cases.items():
        daq = DaqChain(reconstruction_cutoff_hz=cutoff, anti_aliasing_cutoff_hz=cutoff)
        verdicts[label] = stability.check_plant_loop("irc", irc_params, stage, daq,
                                                     sample_time_s=SAMPLE_TIME_S)
        if not verdicts[label].stable:
            failures.append(f"{label} unstable")
    pi2_verdict = stability.check_plant_loop(
        "pi2", pi2_params(analysis.pi2_loop, estimate_k_d=False), stage,
        DaqChain(reconstruction_cutoff_hz=analysis.pi2_loop.cutoff_hz,
                 anti_aliasing_cutoff_hz=analysis.pi2_loop.cutoff_hz),
        sample_time_s=SAMPLE_TIME_S)

    c2 = references["C² triangle"]
    comparison_runs = {
        "PI² optimal, feed-forward (LS)": runs["C² triangle", "LS from 10 % short", "optimal"],
        "PI² optimal, no feed-forward": run(stage, analysis.pi2_loop.cutoff_hz, "pi2",
                                            pi2_params(analysis.pi2_loop, feedforward=False),
                                            c2),
        "PI² nominal, feed-forward (LS)": runs["C² triangle", "LS from 10 % short", "nominal"],
    }
    for label, cutoff in irc_cases.items():
        comparison_runs[label] = run(stage, cutoff, "irc", irc_params, c2)
    comparison = {label: resonance_figures(r[1] - r[3]) for label, r in comparison_runs.items()}

    def resonance_gain_db(m):
        return 20 * math.log10(float(np.abs(m[np.argmin(np.abs(f_dense - RESONANCE_HZ))])))

    def peak_db(m):
        return 20 * math.log10(float(np.max(np.abs(m))))

    sec6 = Table(f"Sec. 6: PI² with optimal filter tuning beside IRC (eq. 16 of seed 000 from "
                 f"Table 1: K_d = {irc_tuning.k_d:.0f}, d = {irc_tuning.d:.3g}, K_t = "
                 f"{irc_tuning.k_t:.0f}, omega_d = 2 pi "
                 f"{irc_tuning.omega_d_rad_s / 2 / math.pi:.0f}"
                 f" Hz); C² triangle for the tracking rows")
    sec6.add("IRC loop formula without filters = Butterworth of eq. 16", "-",
             f"max |difference| {formula_error:.1e}", "check of the M used below")
    rows_m = (("PI² optimal (849.8 Hz filters)", m_opt, analysis.bandwidth_optimal_hz),
              ("PI² nominal (25 kHz filters)", m_nom, analysis.bandwidth_nominal_hz)) + tuple(
        (label, m, bandwidth(f_dense, m)) for label, m in m_irc.items())
    for label, m, bw in rows_m:
        sec6.add(f"{label}: -3 dB bandwidth, peak of |M|, |M| at 781 Hz", "PI² and IRC alike",
                 f"{bw:.0f} Hz, {peak_db(m):+.2f} dB, {resonance_gain_db(m):+.1f} dB")
    for label, verdict in verdicts.items():
        sec6.add(f"{label}: stability check on the rig", "-",
                 f"{'stable' if verdict.stable else 'UNSTABLE'}, modulus margin "
                 f"{verdict.modulus_margin:.3f}", "", ok=verdict.stable)
    sec6.add("PI² optimal: stability check on the rig", "-",
             f"{'stable' if pi2_verdict.stable else 'UNSTABLE'}, modulus margin "
             f"{pi2_verdict.modulus_margin:.3f}")
    for label, (rms_nm, at_db, line_db, line_f) in comparison.items():
        sec6.add(f"{label}: RMS error, PSD at 781 Hz, largest line near it", "-",
                 f"{rms_nm:.1f} nm, {at_db:.1f} dB/Hz, {line_db:.1f} dB/Hz ({line_f:.0f} Hz)")
    sec6.print()

    hardware = figures["C² triangle", "10 % short (K_d fixed)", "nominal"], \
        figures["C² triangle", "10 % short (K_d fixed)", "optimal"]
    print("\nWHY THE NUMBERS DIFFER")
    print(f"* A 50 Hz triangle has odd harmonics only: near the resonance the error holds "
          f"lines at\n"
          f"  750 and 850 Hz. Each is scaled by the loop's |S| there, which the optimal filters\n"
          f"  lower by {s_750[0] - s_750[1]:.1f} dB at 750 Hz: the measured line drops "
          f"{hardware[0][2] - hardware[1][2]:.1f} dB. Between the lines, at 781 Hz itself,\n"
          f"  the error is the resonance excited by the broadband parts of the loop (16-bit DAC,\n"
          f"  sensor noise, the LS's moving K_d); |G S| there falls by "
          f"{gs_781[0] - gs_781[1]:.1f} dB and the PSD by "
          f"{hardware[0][1] - hardware[1][1]:.1f} dB.\n"
          f"  The paper's 12 dB lies between the two: its error holds both, plus what the rig\n"
          f"  lacks (hysteresis, drift, amplifier noise), at a resolution it does not print (a\n"
          f"  line's dB/Hz depends on the bin width; ours are 1.5 Hz).")
    grid = np.linspace(10.0, 1000.0, 991)
    s_opt = 20 * np.log10(np.abs(sensitivity(analysis.pi2_loop, grid)))
    first = int(np.argmax(s_opt > 0.0))               # the first stretch with |S| > 1
    last = first + int(np.argmax(s_opt[first:] <= 0.0)) - 1
    above = grid[first:last + 1]
    print("* The paper's RMS contrast (67 -> 14 nm) needs a feed-forward error the nominal loop's\n"
          f"  {analysis.bandwidth_nominal_hz:.0f} Hz bandwidth cannot remove: with K_d 10 % short "
          f"and fixed, {hardware[0][0]:.0f} -> {hardware[1][0]:.0f} nm. With K_d\n"
          "  exact, or learnt by the LS within 50 ms, the nominal loop is as good or better: the\n"
          f"  optimal loop's |S| exceeds 1 from {above[0]:.0f} to {above[-1]:.0f} Hz (up to "
          f"{s_opt[first:last + 1].max():+.1f} dB) and amplifies there the\n"
          "  stage dynamics eq. (2) ignores (docs/conditional_pi2.md). On hardware, hysteresis\n"
          "  keeps a feed-forward error.")
    bare = m_irc["IRC, no filters"]
    print(f"* IRC (eq. 16) puts the loop on a 4th-order Butterworth at "
          f"{irc_tuning.omega_d_rad_s / mode.omega_n_rad_s:.2f} omega_0: it damps the resonance\n"
          f"  more than the optimal filters (|M| at 781 Hz {resonance_gain_db(bare):+.1f} dB "
          f"against {resonance_gain_db(m_opt):+.1f} dB, peak of |M|\n"
          f"  {peak_db(bare):+.1f} dB against {peak_db(m_opt):+.1f} dB) at "
          f"{bandwidth(f_dense, bare) / analysis.bandwidth_optimal_hz:.2f} of their bandwidth, "
          f"with a smaller modulus margin\n"
          f"  ({verdicts['IRC, no filters'].modulus_margin:.2f} against "
          f"{pi2_verdict.modulus_margin:.2f}). Without a feed-forward it tracks the 50 Hz "
          f"triangle by its\n"
          f"  integral alone; the like-for-like comparison is with PI² without feed-forward.")

    plot(args.out / "fig6_error_psd.png", runs, comparison_runs, f_dense, m_opt, m_nom, m_irc)
    print(f"\nplot in {args.out / 'fig6_error_psd.png'}")
    if failures or fig6.failures or sec6.failures:
        print("FAIL: " + "; ".join(failures + fig6.failures + sec6.failures))
        return 1
    return 0


def plot(path, runs, comparison_runs, f_dense, m_opt, m_nom, m_irc):
    fig, axes = plt.subplots(3, 2, figsize=(13, 13), layout="constrained")
    tuning_colours = {"nominal": "tab:red", "optimal": "tab:blue"}
    case = ("C² triangle", "10 % short (K_d fixed)")
    ax = axes[0, 0]
    for tuning, colour in tuning_colours.items():
        _, r, _, y = runs[case + (tuning,)]
        f, p = spectrum(r - y)
        ax.semilogx(f[1:], 10 * np.log10(p[1:]), color=colour, lw=0.8, label=f"{tuning} tuning")
    ax.axvspan(*BAND, color="0.85", zorder=0, label="781 Hz ±10 %")
    ax.set_xlim(10.0, 10000.0)
    ax.set_ylim(-190.0, -20.0)
    ax.set_title("Fig. 6: error PSD, C² triangle, feed-forward 10 % short", fontsize=10)
    ax.legend(loc="lower left", fontsize=8)
    ax = axes[0, 1]
    for (ff, style) in (("10 % short (K_d fixed)", "-"), ("LS from 10 % short", ":")):
        for tuning, colour in tuning_colours.items():
            _, r, _, y = runs[("C² triangle", ff, tuning)]
            f, p = spectrum(r - y)
            sel = (f >= 650.0) & (f <= 950.0)
            ax.plot(f[sel], 10 * np.log10(p[sel]), color=colour, ls=style, lw=0.9,
                    label=f"{tuning}, feed-forward {ff}")
    for tuning, colour in tuning_colours.items():
        ax.plot(RESONANCE_HZ, PAPER_DB[tuning], "*", color=colour, mec="k", ms=14,
                label=f"paper, {tuning}: {PAPER_DB[tuning]:g} dB/Hz at 781 Hz")
    ax.axvline(RESONANCE_HZ, color="0.5", lw=0.7, ls="-.")
    ax.set_xlim(650.0, 950.0)
    ax.set_ylim(-150.0, -40.0)
    ax.set_title("Near the resonance: the 750 / 850 Hz lines and the level between them",
                 fontsize=10)
    ax.legend(loc="lower right", fontsize=7, ncol=2)
    colours = {"PI² optimal, feed-forward (LS)": "tab:blue", "PI² optimal, no feed-forward":
               "tab:cyan", "PI² nominal, feed-forward (LS)": "tab:red"}
    styles = ("-", "-", "-", "--", ":")

    def colour_of(label):
        return colours.get(label, "tab:green" if "no filters" in label else "tab:olive")

    ax = axes[1, 0]
    for (label, (_, r, _, y)), style in zip(comparison_runs.items(), styles):
        f, p = spectrum(r - y)
        ax.semilogx(f[1:], 10 * np.log10(p[1:]), lw=0.8, ls=style, color=colour_of(label),
                    label=label)
    ax.axvspan(*BAND, color="0.85", zorder=0)
    ax.set_xlim(10.0, 10000.0)
    ax.set_ylim(-190.0, -20.0)
    ax.set_title("Sec. 6: PI² beside IRC, error PSD (C² triangle)", fontsize=10)
    ax.legend(loc="lower left", fontsize=8)
    for ax in (axes[0, 0], axes[0, 1], axes[1, 0]):
        ax.set_xlabel("frequency (Hz)")
        ax.set_ylabel("PSD of r - y (dB re 1 µm²/Hz)")
    ax = axes[1, 1]
    ax.semilogx(f_dense, 20 * np.log10(np.abs(m_nom)), color="tab:red", lw=1.0,
                label="PI², nominal (25 kHz filters)")
    ax.semilogx(f_dense, 20 * np.log10(np.abs(m_opt)), color="tab:blue", lw=1.0,
                label="PI², optimal (849.8 Hz filters)")
    for (label, m), style, colour in zip(m_irc.items(), ("--", ":"), ("tab:green", "tab:olive")):
        ax.semilogx(f_dense, 20 * np.log10(np.abs(m)), color=colour, ls=style, lw=1.4,
                    label=label)
    ax.axhline(-3.0, color="0.5", lw=0.7, ls="-.")
    ax.axvline(RESONANCE_HZ, color="0.5", lw=0.7, ls=":")
    ax.set_ylim(-40.0, 10.0)
    ax.set_xlim(1.0, 5000.0)
    ax.set_xlabel("frequency (Hz)")
    ax.set_ylabel("|M| = |y/r| (dB)")
    ax.set_title("Complementary sensitivity (continuous models)", fontsize=10)
    ax.legend(loc="lower left", fontsize=8)
    ax = axes[2, 0]
    for tuning, colour in tuning_colours.items():
        t, r, _, y = runs[case + (tuning,)]
        sel = (t >= 1.0) & (t < 1.04)
        ax.plot(1e3 * (t[sel] - 1.0), 1e3 * (r[sel] - y[sel]), color=colour, lw=0.9,
                label=f"{tuning} tuning")
    ax.set_title("Error over two periods, C² triangle, feed-forward 10 % short", fontsize=10)
    ax.legend(loc="upper right", fontsize=8)
    ax = axes[2, 1]
    for (label, (t, r, _, y)), style in zip(comparison_runs.items(), styles):
        sel = (t >= 1.0) & (t < 1.04)
        ax.plot(1e3 * (t[sel] - 1.0), 1e3 * (r[sel] - y[sel]), lw=0.9, ls=style,
                color=colour_of(label), label=label)
    ax.set_title("Error over two periods, PI² beside IRC (C² triangle)", fontsize=10)
    ax.legend(loc="upper right", fontsize=8)
    for ax in axes[2]:
        ax.set_xlabel("time from 1.0 s (ms)")
        ax.set_ylabel("error r - y (nm)")
    for ax in axes.flat:
        ax.grid(alpha=0.3, which="both")
    fig.suptitle("Seed 003, Fig. 6 and Sec. 6: the 781 Hz resonance in the tracking error "
                 "(rig loop, 50 kHz, 50 Hz 1 µm triangle)", fontsize=11)
    fig.savefig(path, dpi=110)
    plt.close(fig)


if __name__ == "__main__":
    sys.exit(main())
