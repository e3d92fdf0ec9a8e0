#!/usr/bin/env python3
"""Seed 000, Fig. 6c: closed-loop bandwidth against the first-mode frequency, IRC pre-tuned
for the nominal X axis and IRC retuned from the algebraic estimator.

Usage: ``scripts/reproduce_seed000_fig6c.py [--seed 0] [--out runs/reproduce_seed000_fig6c]``

Set-up (Sec. IV-A 2). The 4-mode X axis of Table I at 30 kHz; a payload
(``PayloadEvent`` on mode 1, ``modal.payload_scaled``: ``omega_1**2`` and ``sigma_1**2`` scale
by ``m / (m + dm)``, ``zeta_1`` by its square root, the static gain stays) moves ``f1`` from
716.2 Hz down to 150 Hz; modes 2-4 stay.

* Pre-tuned: eq. 16 from the nominal mode 1 of Table I, kept whatever the payload.
* Retuned: a 0.2 V open-loop step on the loaded axis, white sensor noise at 60 dB SNR (RMS of
  the noiseless sensor signal over the first 50 ms over the noise's standard deviation; ideal
  converters so that the SNR is exactly that), the algebraic estimator (default settings) over
  it; the median of each parameter over the estimates accepted in the first 50 ms goes into
  ``irc.tune_irc``; ``stability.check_closed_loop`` (the controller's own check, from the
  estimate, default margin 0.1) must accept it.

Bandwidth. From the closed-loop frequency response ``r -> y`` of the rig's discrete loop: the
exact ZOH discretisation of the 4-mode loaded stage (``nanopos_plant.chain.discretise_chain``, ideal
DAQ) closed with the kernel's per-sample arithmetic (``irc.linear_model``):
``stability.closed_loop``, the loop ``stability.check_plant_loop`` checks. ``-3 dB`` is the first
frequency at which ``|T|`` falls below ``1/sqrt(2)``; ``+-3 dB`` (the paper's wording, "the +-3
dB criterion") the first at which it leaves ``[1/sqrt(2), sqrt(2)]``, so that a resonant peak
above +3 dB ends it too.
Stability of each loop on the true loaded axis is ``check_plant_loop`` with margin 0 (spectral
radius < 1). A swept-sine cross-check runs sines at the measured bandwidth through
``SampleLoop`` (the rig's compiled loop) and reports their gain (0.7071 expected).

Prints a table per ``f1`` and writes ``fig6c_bandwidth.png``. Exits 1 if a retuned point is
refused or unstable or has a bandwidth below 0.54 ``f1``. Runs in about 20 s.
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

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import scipy.optimize  # noqa: E402

from nanopos_controller import irc, stability  # noqa: E402
from nanopos_estimator.algebraic import estimate_parameters  # noqa: E402
from nanopos_plant.daq import Converter, DaqChain  # noqa: E402
from nanopos_plant.modal import ModalPlant  # noqa: E402
from nanopos_plant.payload import PayloadEvent  # noqa: E402
from nanopos_plant.presets import load_plant  # noqa: E402
from nanopos_plant.reference import Sine, Step  # noqa: E402
from nanopos_rig.sample_loop import SampleLoop  # noqa: E402

SAMPLE_TIME_S = 1.0 / 30e3           # Sec. II, "about 30 kS/s"
NOMINAL = load_plant("seed000_x")     # Table I, X axis, 4 modes
NOMINAL_F1_HZ = NOMINAL.modes[0].omega_n_rad_s / (2.0 * math.pi)
IDEAL_DAQ = DaqChain(dac=Converter(bits=0), adc=Converter(bits=0))
STEP_V = 0.2                          # Sec. IV-A 1: step of 0.2 V
SNR_DB = 60.0
ESTIMATE_WINDOW_S = 0.05              # estimates accepted in the first 50 ms of the step
MIN_RETUNED_RATIO = 0.54              # required: retuned bandwidth >= 0.54 f1
HALF_POWER = 2.0 ** -0.5
F1_GRID_HZ = (NOMINAL_F1_HZ, *np.arange(700.0, 499.0, -25.0), 490.0, 480.0, 470.0, 465.0,
              460.0, 450.0, *np.arange(425.0, 149.0, -25.0))
NOMINAL_TUNING = irc.tune_irc(NOMINAL.modes[0].omega_n_rad_s, NOMINAL.modes[0].zeta,
                              NOMINAL.modes[0].sigma)
PRE_TUNED = NOMINAL_TUNING.params(SAMPLE_TIME_S)
# The paper gives Fig. 6c as a plot only; the text's statements about it (Sec. IV-A 2):
PAPER_TEXT = ("pre-tuned: bandwidth 'varies substantially and degrades rapidly as the resonant "
              "frequency moves away from the nominal unloaded case';\n  retuned: 'the loss of "
              "bandwidth is more graceful and gradual'. No numbers are printed.")


def loaded_plant(f1_hz: float, plant: ModalPlant = NOMINAL) -> ModalPlant:
    """``plant`` with a payload on mode 1 that moves it to ``f1_hz`` (modes 2-4 unchanged)."""
    f_hz = plant.modes[0].omega_n_rad_s / (2.0 * math.pi)
    return PayloadEvent(0.0, (f_hz / f1_hz) ** 2 - 1.0).apply(plant)


def closed_loop_response(plant: ModalPlant, params, frequency_hz,
                         sample_time_s: float = SAMPLE_TIME_S) -> np.ndarray:
    """Complex ``T(e^{j 2 pi f T})`` from ``r`` to ``y`` at each frequency."""
    loop = stability.closed_loop("irc", params, plant, IDEAL_DAQ, sample_time_s=sample_time_s)
    a, b, c = loop.a, loop.b, loop.c
    f = np.atleast_1d(np.asarray(frequency_hz, float))
    z = np.exp(2j * np.pi * f * sample_time_s)
    n = a.shape[0]
    x = np.linalg.solve(z[:, None, None] * np.eye(n) - a,
                        np.broadcast_to(b.astype(complex), (f.size, n))[..., None])
    return x[..., 0] @ c


def spectral_radius(plant: ModalPlant, params) -> float:
    a = stability.closed_loop("irc", params, plant, IDEAL_DAQ, sample_time_s=SAMPLE_TIME_S).a
    return float(np.max(np.abs(np.linalg.eigvals(a))))


def bandwidth_hz(plant: ModalPlant, params, criterion: str = "-3dB",
                 sample_time_s: float = SAMPLE_TIME_S) -> float:
    """First frequency at which ``|T|`` drops below -3 dB (``"-3dB"``) or leaves +-3 dB
    (``"+-3dB"``); a 1 Hz grid, refined to 1e-6 Hz. NaN if it never does below Nyquist."""
    if criterion not in ("-3dB", "+-3dB"):
        raise ValueError(f"criterion must be '-3dB' or '+-3dB', got {criterion!r}")
    nyquist_hz = 0.5 / sample_time_s
    f = np.arange(1.0, nyquist_hz, 1.0)
    magnitude = np.abs(closed_loop_response(plant, params, f, sample_time_s))
    if criterion == "-3dB":
        outside = magnitude < HALF_POWER
    else:
        outside = (magnitude < HALF_POWER) | (magnitude > 1.0 / HALF_POWER)
    if not outside.any():
        return math.nan
    i = int(np.argmax(outside))
    if i == 0:
        return float(f[0])
    level = HALF_POWER if magnitude[i] < HALF_POWER else 1.0 / HALF_POWER

    def excess(freq_hz):
        return abs(closed_loop_response(plant, params, freq_hz, sample_time_s)[0]) - level

    return float(scipy.optimize.brentq(excess, f[i - 1], f[i], xtol=1e-6))


def pre_tuned_stability_boundary_hz(lo_hz: float = 400.0, hi_hz: float = 600.0) -> float:
    """``f1`` at which the pre-tuned loop's spectral radius reaches 1 (bisection, 0.01 Hz)."""
    return float(scipy.optimize.brentq(
        lambda f1: spectral_radius(loaded_plant(f1), PRE_TUNED) - 1.0, lo_hz, hi_hz, xtol=0.01))


def step_record(plant: ModalPlant, seed: int, snr_db: float = SNR_DB):
    """``(u, y)`` of the open-loop 0.2 V step over the estimation window, noise at ``snr_db``."""
    n = int(round(ESTIMATE_WINDOW_S / SAMPLE_TIME_S))
    clean = SampleLoop(plant, IDEAL_DAQ, SAMPLE_TIME_S, Step(STEP_V)).run_block(n).sensor_v
    noise_std_v = float(np.sqrt(np.mean(clean**2))) / 10.0 ** (snr_db / 20.0)
    daq = dataclasses.replace(IDEAL_DAQ, sensor_noise_std_v=noise_std_v)
    block = SampleLoop(plant, daq, SAMPLE_TIME_S, Step(STEP_V), seed=seed).run_block(n)
    return block.actuator_v, block.sensor_v


@dataclasses.dataclass(frozen=True)
class Identified:
    """Median of the estimates accepted in the first 50 ms of the step."""

    omega_n_rad_s: float
    zeta: float
    sigma: float
    n_estimates: int


def identify(plant: ModalPlant, seed: int) -> Identified:
    u, y = step_record(plant, seed)
    accepted = [e for e in estimate_parameters(u, y, SAMPLE_TIME_S)
                if e.time_s < ESTIMATE_WINDOW_S]
    if not accepted:
        return Identified(math.nan, math.nan, math.nan, 0)
    return Identified(float(np.median([e.omega_n_rad_s for e in accepted])),
                      float(np.median([e.zeta for e in accepted])),
                      float(np.median([e.sigma for e in accepted])), len(accepted))


@dataclasses.dataclass(frozen=True)
class Point:
    f1_hz: float
    pre_stable: bool
    pre_margin: float            # modulus margin on the true loaded axis (0 if unstable)
    pre_bandwidth_hz: float      # -3 dB, NaN if unstable
    pre_bandwidth_pm3_hz: float  # +-3 dB, NaN if unstable
    pre_peak_db: float           # largest |T| in dB, NaN if unstable
    estimate: Identified
    f1_error: float              # relative error of the estimate's f1
    zeta_error: float
    sigma_error: float
    check_accepted: bool         # stability.check_closed_loop from the estimate (margin 0.1)
    check_margin: float
    retuned_stable: bool         # on the true loaded axis (margin 0)
    retuned_margin: float
    retuned_bandwidth_hz: float  # -3 dB (= +-3 dB: no peak above 0 dB)
    retuned_params: tuple

    @property
    def retuned_ratio(self) -> float:
        return self.retuned_bandwidth_hz / self.f1_hz

    @property
    def meets_requirement(self) -> bool:
        return (self.check_accepted and self.retuned_stable
                and self.retuned_ratio >= MIN_RETUNED_RATIO)


def _peak_db(plant, params) -> float:
    f = np.arange(1.0, 0.5 / SAMPLE_TIME_S, 1.0)
    return float(20.0 * np.log10(np.max(np.abs(closed_loop_response(plant, params, f)))))


def fig6c_point(f1_hz: float, seed: int = 0) -> Point:
    """Both loops on the axis loaded to ``f1_hz``; ``seed`` is the step record's noise seed."""
    plant = loaded_plant(f1_hz)
    true = plant.modes[0]
    pre = stability.check_plant_loop("irc", PRE_TUNED, plant, IDEAL_DAQ,
                                     sample_time_s=SAMPLE_TIME_S, min_modulus_margin=0.0)
    if pre.stable:
        pre_bw, pre_pm3 = bandwidth_hz(plant, PRE_TUNED), bandwidth_hz(plant, PRE_TUNED, "+-3dB")
        pre_peak = _peak_db(plant, PRE_TUNED)
    else:
        pre_bw = pre_pm3 = pre_peak = math.nan
    est = identify(plant, seed)
    nan = math.nan
    if est.n_estimates == 0:
        return Point(f1_hz, pre.stable, pre.modulus_margin, pre_bw, pre_pm3, pre_peak, est,
                     nan, nan, nan, False, nan, False, nan, nan, ())
    params = irc.tune_irc(est.omega_n_rad_s, est.zeta, est.sigma).params(SAMPLE_TIME_S)
    check = stability.check_closed_loop("irc", params, est.omega_n_rad_s, est.zeta, est.sigma,
                                        sample_time_s=SAMPLE_TIME_S)
    on_axis = stability.check_plant_loop("irc", params, plant, IDEAL_DAQ,
                                         sample_time_s=SAMPLE_TIME_S, min_modulus_margin=0.0)
    retuned_bw = bandwidth_hz(plant, params) if on_axis.stable else nan
    return Point(f1_hz, pre.stable, pre.modulus_margin, pre_bw, pre_pm3, pre_peak, est,
                 est.omega_n_rad_s / true.omega_n_rad_s - 1.0, est.zeta / true.zeta - 1.0,
                 est.sigma / true.sigma - 1.0, check.stable, check.modulus_margin,
                 on_axis.stable, on_axis.modulus_margin, retuned_bw,
                 tuple(float(v) for v in params))


def sine_gain(plant: ModalPlant, params, frequency_hz: float, periods: int = 40,
              settle_s: float = 0.05) -> float:
    """``|y / r|`` of a sine through the rig's compiled loop (ideal DAQ, no noise), by
    correlation over ``periods`` whole periods after ``settle_s``."""
    amplitude_v = 0.01
    loop = SampleLoop(plant, IDEAL_DAQ, SAMPLE_TIME_S, Sine(amplitude_v, frequency_hz),
                      scheme="irc", tuning=np.asarray(params, float))
    n_settle = int(round(settle_s / SAMPLE_TIME_S))
    period_samples = 1.0 / (frequency_hz * SAMPLE_TIME_S)
    n_window = int(round(periods * period_samples))
    y = loop.run_block(n_settle + n_window).sensor_v[n_settle:]
    t = (n_settle + np.arange(n_window)) * SAMPLE_TIME_S
    phasor = np.exp(-2j * np.pi * frequency_hz * t)
    # least squares on [cos, sin] over the (nearly) whole periods
    basis = np.column_stack([phasor.real, phasor.imag])
    coefficients, *_ = np.linalg.lstsq(basis, y, rcond=None)
    return float(np.hypot(*coefficients) / amplitude_v)


def _cell(value, fmt, width):
    return f"{'-':>{width}s}" if not math.isfinite(value) else f"{value:{fmt}}".rjust(width)


def print_table(points) -> None:
    print("\nFig. 6c: closed-loop bandwidth of the rig's discrete loop (30 kHz, 4-mode X axis, "
          "payload on mode 1)")
    print("  pre-tuned: eq. 16 from Table I (716.2 Hz) kept; retuned: eq. 16 from the median "
          "estimate of a 60 dB step record")
    print("  s_m = modulus margin on the true loaded axis; check = stability.check_closed_loop "
          "from the estimate (margin >= 0.1)")
    header = (f"{'f1 Hz':>7s} | {'pre-tuned -3dB':>14s} {'+-3dB':>6s} {'peak dB':>7s} "
              f"{'s_m':>5s} | {'retuned -3dB':>12s} {'bw/f1':>6s} {'s_m':>5s} {'check':>6s} | "
              f"{'f1 err %':>8s} {'zeta err %':>10s} {'sigma err %':>11s} {'n':>3s}")
    print(header)
    print("-" * len(header))
    for p in points:
        pre = (f"{_cell(p.pre_bandwidth_hz, '.1f', 14)} {_cell(p.pre_bandwidth_pm3_hz, '.1f', 6)}"
               f" {_cell(p.pre_peak_db, '.1f', 7)} {p.pre_margin:5.3f}" if p.pre_stable
               else f"{'UNSTABLE':>14s} {'-':>6s} {'-':>7s} {'-':>5s}")
        ret_bw = (_cell(p.retuned_bandwidth_hz, ".1f", 12) if p.retuned_stable
                  else f"{'UNSTABLE':>12s}")
        check = ("ok" if p.check_accepted else "REFUSE").rjust(6)
        print(f"{p.f1_hz:7.1f} | {pre} | {ret_bw} {_cell(p.retuned_ratio, '.4f', 6)} "
              f"{_cell(p.retuned_margin, '.3f', 5)} {check} | "
              f"{_cell(100 * p.f1_error, '+.3f', 8)} {_cell(100 * p.zeta_error, '+.1f', 10)} "
              f"{_cell(100 * p.sigma_error, '+.2f', 11)} {p.estimate.n_estimates:3d}")


def plot(path: pathlib.Path, points, boundary_hz: float) -> None:
    f = np.geomspace(10.0, 3000.0, 1500)
    fig, axes = plt.subplots(1, 3, figsize=(16, 5.2), layout="constrained")
    by_f1 = {round(p.f1_hz, 1): p for p in points}
    for ax, title, kind in ((axes[0], "(a) pre-tuned IRC (nominal X tuning)", "pre"),
                            (axes[1], "(b) IRC retuned from the estimates", "retuned")):
        wanted = (716.2, 600.0, 500.0, 470.0) if kind == "pre" else (716.2, 500.0, 300.0, 150.0)
        colours = plt.cm.viridis(np.linspace(0.0, 0.85, len(wanted)))
        for f1, colour in zip(wanted, colours):
            p = by_f1[f1]
            plant = loaded_plant(p.f1_hz)
            params = PRE_TUNED if kind == "pre" else p.retuned_params
            gain_db = 20 * np.log10(np.abs(closed_loop_response(plant, params, f)))
            ax.semilogx(f, gain_db, color=colour, label=f"closed loop, $f_1$ = {f1:g} Hz")
            open_db = 20 * np.log10(np.abs(plant.frequency_response(f)) / plant.static_gain)
            ax.semilogx(f, open_db, color=colour, lw=0.7, ls=":")
        ax.axhline(-3.0, color="grey", lw=0.8, ls="--")
        ax.axhline(3.0, color="grey", lw=0.8, ls="--")
        ax.plot([], [], color="k", lw=0.7, ls=":", label="open loop (normalised to DC)")
        ax.set_ylim(-40.0, 45.0)
        ax.set_xlim(f[0], f[-1])
        ax.set_xlabel("frequency (Hz)")
        ax.set_ylabel("|y / r| (dB)")
        ax.set_title(title)
        ax.grid(True, which="both", lw=0.3)
        ax.legend(fontsize=8, loc="lower left")
    ax = axes[2]
    f1 = np.array([p.f1_hz for p in points])
    pre = np.array([p.pre_bandwidth_hz for p in points])
    pre_pm3 = np.array([p.pre_bandwidth_pm3_hz for p in points])
    ret = np.array([p.retuned_bandwidth_hz for p in points])
    ax.axvspan(140.0, boundary_hz, color="#f2c4c4", alpha=0.6,
               label=f"pre-tuned unstable, $f_1$ < {boundary_hz:.1f} Hz")
    ax.plot(f1, ret, "o-", color="tab:blue", ms=4, label="retuned, -3 dB")
    ax.plot(f1, pre, "s-", color="tab:red", ms=4, label="pre-tuned, -3 dB")
    ax.plot(f1, pre_pm3, "s--", color="tab:red", mfc="none", ms=4,
            label="pre-tuned, ±3 dB")
    unstable = np.array([not p.pre_stable for p in points])
    ax.plot(f1[unstable], np.full(unstable.sum(), 15.0), "x", color="tab:red", ms=6,
            label="pre-tuned UNSTABLE")
    ax.plot(f1, MIN_RETUNED_RATIO * f1, ":", color="k", lw=1.0,
            label=f"{MIN_RETUNED_RATIO} $f_1$ (required)")
    ax.set_xlim(140.0, 730.0)
    ax.set_ylim(0.0, 480.0)
    ax.set_xlabel("first-mode frequency $f_1$ (Hz)")
    ax.set_ylabel("closed-loop bandwidth (Hz)")
    ax.set_title("(c) bandwidth against resonance frequency")
    ax.grid(True, lw=0.3)
    ax.legend(fontsize=8, loc="upper left", framealpha=0.9)
    fig.suptitle("Seed 000 Fig. 6: IRC with integral tracking on the 4-mode X axis, "
                 "rig's discrete loop at 30 kHz", fontsize=11)
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seed", type=int, default=0, help="noise seed of the step records")
    parser.add_argument("--out", type=pathlib.Path,
                        default=ROOT / "runs" / "reproduce_seed000_fig6c")
    args = parser.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)

    points = [fig6c_point(float(f1), args.seed) for f1 in F1_GRID_HZ]
    boundary_hz = pre_tuned_stability_boundary_hz()
    print_table(points)

    nominal = points[0]
    stable_pre = [p.f1_hz for p in points if p.pre_stable]
    unstable_pre = [p.f1_hz for p in points if not p.pre_stable]
    ratios = np.array([p.retuned_ratio for p in points])
    print(f"\nnominal bandwidth (pre-tuned = design on the nominal axis): "
          f"{nominal.pre_bandwidth_hz:.1f} Hz = {nominal.pre_bandwidth_hz / nominal.f1_hz:.3f} "
          f"f1 (eq. 16 omega_d = {NOMINAL_TUNING.omega_d_rad_s / (2 * math.pi):.1f} Hz)")
    print(f"pre-tuned loop: stable down to {min(stable_pre):.1f} Hz, unstable from "
          f"{max(unstable_pre):.1f} Hz on; spectral radius 1 at f1 = {boundary_hz:.1f} Hz")
    print(f"retuned loop: stable at all {len(points)} points, bandwidth/f1 "
          f"{ratios.min():.4f}..{ratios.max():.4f} (mean {ratios.mean():.4f})"
          if all(p.retuned_stable for p in points) else "retuned loop: UNSTABLE at some point")
    print("\nswept-sine cross-check through SampleLoop (sine at the measured -3 dB bandwidth, "
          "gain 0.7071 expected):")
    for p, kind in ((points[0], "pre"), (points[0], "retuned"),
                    (next(q for q in points if q.f1_hz == 300.0), "retuned")):
        params = PRE_TUNED if kind == "pre" else p.retuned_params
        bw = p.pre_bandwidth_hz if kind == "pre" else p.retuned_bandwidth_hz
        gain = sine_gain(loaded_plant(p.f1_hz), params, bw)
        print(f"  f1 {p.f1_hz:6.1f} Hz, {kind:8s}: sine at {bw:6.1f} Hz -> gain {gain:.4f}")
    print(f"\npaper, Fig. 6c (text only): {PAPER_TEXT}")

    path = args.out / "fig6c_bandwidth.png"
    plot(path, points, boundary_hz)
    print(f"\nplot: {path}")
    failures = [p.f1_hz for p in points if not p.meets_requirement]
    if failures:
        print(f"FAIL: retuned loop refused, unstable or below {MIN_RETUNED_RATIO} f1 at "
              f"{failures} Hz")
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
