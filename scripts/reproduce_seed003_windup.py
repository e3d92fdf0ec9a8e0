#!/usr/bin/env python3
"""Reproduce the experiments of seed 003, Sec. 5, in the rig's loop: anti-windup (Fig. 7) and
50 Hz tracking with nominal vs optimal tuning (Figs. 5-6).

The conditional-integrator PI² kernel (``nanopos_controller.pi2_law``, law ``pi2``)
runs in ``nanopos_rig.sample_loop.SampleLoop`` on the seed 003 stage at 50 kHz with the
Butterworth filters of the analysis (``pi2.analyze``) and a 16-bit DAC. Errors are the stage
displacement error ``r - y`` in nm, ``y`` re-simulated before the anti-aliasing filter from
the DAC voltage the rig recorded (the controller itself sees ``ρ - v``, its ``W_aa`` image).

Prints two tables (``quantity | paper | ours``) and writes ``fig7_anti_windup.png`` to
``runs/reproduce_seed003_windup/``. Exits 1 if a result falls outside its stated bound
(conditional: peak error after saturation < 40 nm and settled to 10 nm within 4 ms; plain:
peak > 400 nm; 50 Hz with a 10 % feed-forward error: optimal RMS < nominal / 2.5).

Usage: ``python scripts/reproduce_seed003_windup.py [--out DIR]`` (about 10 s).
"""
from __future__ import annotations

import argparse
import dataclasses
import pathlib
import sys

from bootstrap import ROOT  # noqa: E402,F401  (puts src/ packages on sys.path)

# isort: split

import matplotlib  # noqa: E402

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import scipy.signal  # noqa: E402

from nanopos_controller import pi2_analysis as pi2  # noqa: E402
from nanopos_controller import pi2_law as cpi2  # noqa: E402
from nanopos_plant.chain import discretise_chain  # noqa: E402
from nanopos_plant.daq import Converter, DaqChain  # noqa: E402
from nanopos_plant.presets import load_plant  # noqa: E402
from nanopos_plant.reference import Reference, Triangle  # noqa: E402
from nanopos_rig.sample_loop import SampleLoop  # noqa: E402

SAMPLE_TIME_S = 20e-6  # Sec. 2.2
AMPLITUDE_UM = 1.0  # Sec. 5: 1 µm (the stage preset's sensor gives 1 V/µm)
WIDE_V = 15.0  # a DAC range the references never reach
BETA_K_V = 2.0  # β_K: a fifth of the ≈ 10 V the feed-forward needs
BAND_UM = 0.01  # settled: within 10 nm
UNAWARE_V = 1e3  # a range in the tuning that the DAC's never reaches: the paper's law as printed
WINDUP_FREQUENCY_HZ, WINDUP_DURATION_S = 5.0, 1.0
TRACKING_FREQUENCY_HZ, TRACKING_DURATION_S, TRACKING_FROM_S = 50.0, 0.5, 0.2
CORNER_S = 1e-3  # half-width of the C² rounding of the 50 Hz triangle's corners
FEEDFORWARD_ERROR = 0.9  # the feed-forward delivers 90 % of the voltage it should


@dataclasses.dataclass(frozen=True)
class RoundedTriangle(Reference):
    """The rig's triangle with each corner rounded to C² (Sec. 5 asks ``r ∈ C²``).

    The triangle convolved with a triangular kernel of half-width ``corner_s`` (two boxes of
    width ``corner_s``): unchanged more than ``corner_s`` from a corner, a cubic within it, so
    ``r''`` is continuous (a triangular pulse of area ``Δr'``). The tips drop by
    ``4 f corner_s / 3`` of the amplitude.
    """

    amplitude_v: float
    frequency_hz: float
    corner_s: float

    def __post_init__(self):
        if not 0.0 < self.corner_s <= 0.25 / self.frequency_hz:
            raise ValueError(f"corner_s must be in (0, quarter period], got {self.corner_s!r}")

    def evaluate(self, time_s):
        t = np.asarray(time_s, float)
        sharp = Triangle(self.amplitude_v, self.frequency_hz).evaluate(t)
        cycles = t * self.frequency_hz - 0.25  # corners at whole (tops) and half (bottoms)
        nearest = np.round(2.0 * cycles) / 2.0
        x = (cycles - nearest) / self.frequency_hz
        turn = np.where(nearest % 1.0 == 0.0, -1.0, 1.0)  # slope falls at a top
        w, ax = self.corner_s, np.abs(x)
        smooth = np.where(ax < w, w / 3.0 + x * x / w - ax**3 / (3.0 * w * w), ax)
        slope = 4.0 * self.amplitude_v * self.frequency_hz
        return sharp + turn * slope * (smooth - ax)


class Table:
    """Rows of ``quantity | paper | ours | note``; remembers failed checks."""

    def __init__(self, title):
        self.title, self.rows, self.failures = title, [], []

    def add(self, quantity, paper, ours, note="", ok=None):
        if ok is False:
            self.failures.append(quantity)
            note = f"FAIL {note}".strip()
        self.rows.append((quantity, paper, ours, note))

    def print(self):
        header = ("quantity", "paper", "ours", "note")
        widths = [max(len(str(r[i])) for r in self.rows + [header]) for i in range(3)]
        print(f"\n{self.title}")
        for row in [header, tuple("-" * w for w in widths) + ("-" * 4,)] + self.rows:
            print(" | ".join(str(c).ljust(w) for c, w in zip(row[:3], widths)) + " | " + row[3])


@dataclasses.dataclass(frozen=True)
class Run:
    time_s: np.ndarray
    reference_um: np.ndarray
    actuator_v: np.ndarray
    displacement_um: np.ndarray
    k_d_estimate: float

    @property
    def error_um(self) -> np.ndarray:
        return self.reference_um - self.displacement_um


def run(stage, loop, params, reference, duration_s, limit_v) -> Run:
    """The kernel in the rig's loop; the stage displacement re-simulated from the DAC voltage."""
    daq = DaqChain(dac=Converter(bits=16, min_v=-limit_v, max_v=limit_v),
                   reconstruction_cutoff_hz=loop.cutoff_hz, anti_aliasing_cutoff_hz=loop.cutoff_hz)
    rig = SampleLoop(stage, daq, SAMPLE_TIME_S, reference, scheme="pi2", tuning=params)
    block = rig.run_block(int(round(duration_s / SAMPLE_TIME_S)))
    chain = discretise_chain(stage, DaqChain(reconstruction_cutoff_hz=loop.cutoff_hz),
                             SAMPLE_TIME_S)
    _, displacement, _ = scipy.signal.dlsim(
        (chain.a, chain.b_u[:, None], chain.c[None, :], np.zeros((1, 1)), SAMPLE_TIME_S),
        block.actuator_v)
    time_s = np.arange(block.reference.size) * SAMPLE_TIME_S
    k_d = rig.controller_state[cpi2.STATE_NAMES.index("k_d_estimate")]
    return Run(time_s, block.reference, block.actuator_v, displacement[:, 0], k_d)


def params(loop, limit_v, **kwargs):
    kwargs.setdefault("beta_k_v", BETA_K_V)
    return cpi2.params_from_loop(loop, sample_time_s=SAMPLE_TIME_S, u_min_v=-limit_v,
                                 u_max_v=limit_v, **kwargs)


def windup_experiment(stage, loop):
    """Fig. 7: the 5 Hz triangle with the DAC limited to 0.9 and 0.8 of the peak voltage."""
    reference = Triangle(AMPLITUDE_UM, WINDUP_FREQUENCY_HZ)
    free = run(stage, loop, params(loop, WIDE_V), reference, WINDUP_DURATION_S, WIDE_V)
    peak_v = float(np.max(np.abs(free.actuator_v)))
    beta_only = dict(conditional=True, estimate_k_d=False)
    laws = (("plain PI² (integrators always on)", dict(conditional=False), None),
            ("conditional, DAC range in the tuning", dict(conditional=True), None),
            (f"β_K = {BETA_K_V:g} V limit only (eq. 5), K_d fixed", beta_only, UNAWARE_V),
            ("β_K = 0.5 V limit only (eq. 5), K_d fixed", dict(beta_only, beta_k_v=0.5),
             UNAWARE_V),
            (f"β_K = {BETA_K_V:g} V limit only (eq. 5), K_d by LS", dict(conditional=True),
             UNAWARE_V))
    results = {}
    for fraction in (0.9, 0.8):
        limit_v = fraction * peak_v
        saturating = np.abs(free.actuator_v) > limit_v
        for label, flags, kernel_limit_v in laws:
            tuning = params(loop, kernel_limit_v or limit_v, **flags)
            result = run(stage, loop, tuning, reference, WINDUP_DURATION_S, limit_v)
            peaks, settling = cpi2.saturation_recovery(result.error_um, saturating,
                                                       SAMPLE_TIME_S, BAND_UM)
            results[fraction, label] = (result, peaks, settling, limit_v)
    return free, peak_v, laws, results


def tracking_experiment(stage, analysis, k_d):
    """Sec. 5 / Fig. 5: RMS error at 50 Hz, nominal vs optimal tuning, three feed-forwards."""
    references = (("C² triangle", RoundedTriangle(AMPLITUDE_UM, TRACKING_FREQUENCY_HZ,
                                                  CORNER_S)),
                  ("rig triangle", Triangle(AMPLITUDE_UM, TRACKING_FREQUENCY_HZ)))
    feedforwards = (("perfect K_d", dict(estimate_k_d=False)),
                    ("10 % short", dict(estimate_k_d=False, k_d_initial=k_d / FEEDFORWARD_ERROR)),
                    ("LS from 10 % short", dict(k_d_initial=k_d / FEEDFORWARD_ERROR)))
    tunings = (("nominal", analysis.nominal_loop), ("optimal", analysis.pi2_loop))
    settled = slice(int(TRACKING_FROM_S / SAMPLE_TIME_S), None)
    rms, estimates = {}, {}
    for ref_label, reference in references:
        for ff_label, flags in feedforwards:
            for tuning_label, loop in tunings:
                result = run(stage, loop, params(loop, WIDE_V, **flags), reference,
                             TRACKING_DURATION_S, WIDE_V)
                rms[ref_label, ff_label, tuning_label] = float(
                    np.sqrt(np.mean(result.error_um[settled] ** 2)))
                estimates[ref_label, ff_label, tuning_label] = result.k_d_estimate / k_d
    return references, feedforwards, rms, estimates


def _nm(value_um):
    return f"{1e3 * value_um:.0f} nm"


def _settling(settling_s):
    if np.any(np.isnan(settling_s)):
        return f"not settled ({np.sum(np.isnan(settling_s))} of {settling_s.size})"
    return f"{1e3 * np.max(settling_s):.1f} ms"


def plot_fig7(path, free, peak_v, laws, results):
    plain, conditional = laws[0][0], laws[1][0]
    fig, axes = plt.subplots(4, 1, figsize=(10, 11), layout="constrained")
    ax = axes[0]
    run_plain, _, _, limit_v = results[0.8, plain]
    run_cond = results[0.8, conditional][0]
    ax.plot(free.time_s, free.reference_um, "k:", lw=1.2, label="reference r")
    ax.plot(run_plain.time_s, run_plain.displacement_um, color="tab:red", lw=0.8,
            label="y, plain PI²")
    ax.plot(run_cond.time_s, run_cond.displacement_um, color="tab:blue", lw=1.0,
            label="y, conditional integrators")
    for sign in (1.0, -1.0):
        ax.axhline(sign * limit_v / peak_v * AMPLITUDE_UM, color="0.5", lw=0.7, ls="--")
    ax.set_ylim(-2.8, 2.0)
    ax.set_ylabel("displacement (µm)")
    ax.set_title(f"5 Hz, 1 µm triangle, DAC limited to 0.8 of the peak voltage "
                 f"(±{limit_v:.2f} V of {peak_v:.2f} V; dashed: the displacement it holds)",
                 fontsize=10)
    ax.legend(loc="lower left", fontsize=8, ncol=3)
    for ax, fraction in zip(axes[1:3], (0.9, 0.8)):
        for label, colour, lw in ((plain, "tab:red", 0.8), (conditional, "tab:blue", 1.0)):
            result = results[fraction, label][0]
            ax.plot(result.time_s, 1e3 * result.error_um, color=colour, lw=lw,
                    label=f"{'without' if label == plain else 'with'} anti-windup ({label})")
        ax.set_ylabel("error r − y (nm)")
        ax.set_title("DAC limit 0.9 × peak voltage" if fraction == 0.9 else
                     "DAC limit 0.8 × peak voltage", fontsize=10)
        ax.legend(loc="upper right", fontsize=8)
    ax = axes[3]
    for fraction, label, colour, style in ((0.9, conditional, "tab:green", "-"),
                                           (0.8, conditional, "tab:blue", "-"),
                                           (0.8, laws[2][0], "tab:purple", "--")):
        result, _, settling, limit_v = results[fraction, label]
        saturating = np.abs(free.actuator_v) > limit_v
        end = np.nonzero(saturating[:-1] & ~saturating[1:])[0][0] + 1
        window = slice(end - int(0.012 / SAMPLE_TIME_S), end + int(0.010 / SAMPLE_TIME_S))
        shown = 1e3 * (result.time_s[window] - result.time_s[end])
        ax.plot(shown, 1e3 * result.error_um[window], color=colour, ls=style,
                label=f"{fraction} × peak, {label}: settles in {1e3 * settling[0]:.1f} ms")
        ax.axvline(1e3 * settling[0], color=colour, lw=0.8, ls=":")
    ax.axhspan(-1e3 * BAND_UM, 1e3 * BAND_UM, color="0.85", label="±10 nm band")
    ax.set_ylim(-90.0, 340.0)
    ax.axvline(0.0, color="k", lw=0.8)
    ax.set_xlabel("time from the end of the first saturation (ms)")
    ax.set_ylabel("error r − y (nm)")
    ax.set_title("conditional integrators leaving the first saturation (its end: when the "
                 "unlimited run's DAC voltage falls back inside the limit)", fontsize=10)
    ax.legend(loc="upper right", fontsize=8)
    for ax in axes[:3]:
        ax.set_xlim(0.0, 0.6)
        ax.set_xlabel("time (s)")
    for ax in axes:
        ax.grid(alpha=0.3)
    fig.suptitle("Seed 003, Fig. 7: anti-windup with conditional integrators (rig loop, "
                 "50 kHz, filters at f_o)", fontsize=11)
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=pathlib.Path,
                        default=ROOT / "runs" / "reproduce_seed003_windup")
    args = parser.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)

    stage = load_plant("seed003_stage")
    mode = stage.modes[0]
    analysis = pi2.analyze(mode.zeta, mode.omega_n_rad_s, mode.sigma**2,
                           sample_time_s=SAMPLE_TIME_S)
    k_d = mode.sigma**2 / mode.omega_n_rad_s**2
    optimal, nominal = analysis.pi2_loop, analysis.nominal_loop
    print(f"seed 003 stage, 50 kHz, 16-bit DAC; optimal: f_c = {optimal.cutoff_hz:.1f} Hz, "
          f"k_i = {optimal.k_i:.0f}, k_ii = {optimal.k_ii:.3g}; nominal: f_c = "
          f"{nominal.cutoff_hz:.0f} Hz, k_i = {nominal.k_i:.0f}, k_ii = {nominal.k_ii:.3g}; "
          f"k_p = {optimal.k_p} V/µm, β_K = {BETA_K_V} V, K_d = {k_d:.5f} µm/V")

    free, peak_v, laws, results = windup_experiment(stage, optimal)
    windup = Table(f"Anti-windup (Fig. 7): {WINDUP_FREQUENCY_HZ:g} Hz, 1 µm triangle, "
                   f"{WINDUP_DURATION_S:g} s, optimal tuning; peak voltage {peak_v:.2f} V; "
                   f"worst of the {len(results[0.9, laws[0][0]][1])} recoveries; "
                   f"K_d estimate as a fraction of β0/ω0²")
    paper = {laws[0][0]: "large transients, long settling",
             laws[1][0]: "practically eliminated"}
    for (fraction, label), (result, peaks, settling, limit_v) in results.items():
        if label == laws[0][0]:
            ok = bool(np.all(peaks > 0.4))
        elif label == laws[1][0]:
            ok = bool(np.all(peaks < 0.04) and np.all(settling < 0.004))
        else:
            ok = None
        windup.add(f"{fraction} × peak ({limit_v:.2f} V), {label}", paper.get(label, "-"),
                   f"peak after saturation {_nm(np.max(peaks))}, settling "
                   f"{_settling(settling)}", f"K_d estimate {result.k_d_estimate / k_d:.3f}",
                   ok=ok)
    windup.print()

    references, feedforwards, rms, estimates = tracking_experiment(stage, analysis, k_d)
    tracking = Table(f"Tracking (Sec. 5, Fig. 5): {TRACKING_FREQUENCY_HZ:g} Hz, 1 µm, RMS of "
                     f"r − y over {TRACKING_FROM_S:g}-{TRACKING_DURATION_S:g} s, nominal vs "
                     f"optimal tuning")
    for ref_label, _ in references:
        for ff_label, _ in feedforwards:
            nominal_rms = rms[ref_label, ff_label, "nominal"]
            optimal_rms = rms[ref_label, ff_label, "optimal"]
            note = ""
            if ff_label.startswith("LS"):
                note = (f"K_d estimate {estimates[ref_label, ff_label, 'nominal']:.4f} / "
                        f"{estimates[ref_label, ff_label, 'optimal']:.4f} of β0/ω0²")
            ok = optimal_rms < nominal_rms / 2.5 if ff_label == "10 % short" else None
            tracking.add(f"{ref_label}, feed-forward {ff_label}", "67 nm vs 14 nm (hardware)",
                         f"{1e3 * nominal_rms:.1f} nm vs {1e3 * optimal_rms:.1f} nm", note, ok=ok)
    tracking.print()

    plot_fig7(args.out / "fig7_anti_windup.png", free, peak_v, laws, results)
    print(f"\nplot in {args.out}")
    failures = windup.failures + tracking.failures
    if failures:
        print(f"outside tolerance: {', '.join(failures)}")
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
