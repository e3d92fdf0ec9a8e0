#!/usr/bin/env python3
"""Seed 001, Fig. 9: gain margin of the notch (NF) against PPF with a unit proportional
controller, with the resonance at 56 Hz and at 40 Hz; and how much each loop damps the mode.

Usage: ``scripts/reproduce_seed001_fig9.py``.

Sec. 5.2: "For ease of analysis, unit gain proportional controller is employed ... the gain
margin improvement of NF is better than PPF, before the resonant frequency varies. However, the
gain margin of NF drops to be negative after the frequency varies, while the decrease in PPF is
acceptable." The figure is a Bode diagram; only that sentence survives in the text.

Ours: the loop of the rig as the stability check predicts it (``stability``'s reading): the
law's exact per-sample arithmetic (``notch.linear_model``, ``ppf.linear_model``) around the
stage of eq. 1 discretised exactly for the zero-order-held DAC at 10 kHz
(``nanopos_plant.chain.discretise_chain``), broken at the actuator: ``L(z) = -K_y(z) P(z)``. With
``k_p = 1, k_i = 0``:

* P alone (no filter), for reference;
* NF: eq. 2 at 56 Hz, ``xi_n`` of our fixed notch (``notch.SEED001_NF_DESIGN``, 1.0) and of
  the ANF (0.7);
* PPF: ``u = k_p (r - y) + gamma F(s) y`` at 56 Hz, ``zeta_f`` 0.7 and ``gamma G(0)`` 0.9
  (``ppf.SEED001_DESIGN``'s filter).

Gain margin: ``-20 log10 |L|`` at every phase crossover (``arg L = -180 deg``) between 1 Hz and
the Nyquist frequency; the smallest is printed (negative: the loop with ``k_p = 1`` is
unstable, checked by the closed loop's spectral radius). Also printed, for the PI designs of
Table 2: the damping ratio of the closed loop's poles near the resonance, which decides how fast
the ringing left by a disturbance (or by POEDM's identification) decays. PNG:
``runs/reproduce_seed001_table2/fig9_bode.png``. A few seconds.
"""
from __future__ import annotations

import math

from bootstrap import ROOT  # noqa: E402,F401  (puts src/ packages on sys.path)

# isort: split

import numpy as np  # noqa: E402

from nanopos_controller import notch, ppf  # noqa: E402
from nanopos_plant.chain import discretise_chain  # noqa: E402
from nanopos_plant.daq import DaqChain  # noqa: E402
from nanopos_plant.modal import ModalPlant  # noqa: E402

SAMPLE_TIME_S = 1e-4
ZETA = 0.01
FILTER_HZ = 56.0
STAGES_HZ = (56.0, 40.0)
OUT_DIR = ROOT / "runs" / "reproduce_seed001_table2"
FREQUENCY_HZ = np.geomspace(1.0, 0.5 / SAMPLE_TIME_S * 0.999, 6000)


def stage(frequency_hz: float) -> ModalPlant:
    """Eq. 1, unit static gain (``sigma = omega``)."""
    omega = 2.0 * math.pi * frequency_hz
    return ModalPlant.from_arrays([omega], [ZETA], [omega])


def _model(scheme: str, params):
    return (ppf if scheme == "ppf" else notch).linear_model(params, SAMPLE_TIME_S)


def loop_response(scheme: str, params, stage_hz: float, frequency_hz=FREQUENCY_HZ):
    """``L(e^{j omega T}) = -K_y P`` of the law around the stage (loop broken at ``u``)."""
    chain = discretise_chain(stage(stage_hz), DaqChain(), SAMPLE_TIME_S)
    a_c, b_c, c_c, d_c = _model(scheme, params)
    z = np.exp(1j * 2.0 * math.pi * np.asarray(frequency_hz) * SAMPLE_TIME_S)
    n_p, n_c = chain.a.shape[0], a_c.shape[0]
    out = np.empty(z.size, complex)
    for i, zi in enumerate(z):
        plant = chain.c @ np.linalg.solve(zi * np.eye(n_p) - chain.a, chain.b_u)
        law = c_c @ np.linalg.solve(zi * np.eye(n_c) - a_c, b_c[:, 1]) + d_c[1]
        out[i] = -law * plant
    return out


def closed_loop_poles(scheme: str, params, stage_hz: float):
    """Spectral radius of the closed loop and ``(f_hz, zeta)`` of its poles 20-80 Hz."""
    chain = discretise_chain(stage(stage_hz), DaqChain(), SAMPLE_TIME_S)
    a_c, b_c, c_c, d_c = _model(scheme, params)
    b_u = chain.b_u.reshape(-1, 1)
    c = chain.c.reshape(1, -1)
    a = np.block([[chain.a + d_c[1] * b_u @ c, b_u @ c_c.reshape(1, -1)],
                  [b_c[:, 1:2] @ c, a_c]])
    z = np.linalg.eigvals(a)
    z = z[np.abs(z) > 1e-12]                 # the law's pure delays
    s = np.log(z.astype(complex)) / SAMPLE_TIME_S
    poles = sorted((abs(p) / (2 * math.pi), -p.real / abs(p)) for p in s
                   if p.imag > 0 and 20.0 < abs(p) / (2 * math.pi) < 80.0)
    return float(np.max(np.abs(z))), poles


def gain_margins(response) -> list[tuple[float, float]]:
    """``(f_hz, gain margin dB)`` at each phase crossover (``arg L`` through -180 deg)."""
    phase = np.unwrap(np.angle(response))
    k = np.round((phase + math.pi) / (2 * math.pi))     # nearest -180 + 360 k
    offset = phase + math.pi - 2 * math.pi * k
    crossings = np.flatnonzero(np.sign(offset[:-1]) * np.sign(offset[1:]) < 0)
    crossings = [i for i in crossings if k[i] == k[i + 1]]
    return [(float(FREQUENCY_HZ[i]), float(-20.0 * math.log10(abs(response[i]))))
            for i in crossings]


def unit_p_laws():
    design = ppf.SEED001_DESIGN
    return {
        "P alone": ("notch", notch.notch_params(FILTER_HZ, k_p=1.0, k_i=0.0, notch_zeta=0.7,
                                                notch_depth=1.0, sample_time_s=SAMPLE_TIME_S)),
        "P + NF (xi_n 1.0)": ("notch", notch.notch_params(
            FILTER_HZ, k_p=1.0, k_i=0.0, notch_zeta=notch.SEED001_NF_DESIGN.notch_zeta,
            sample_time_s=SAMPLE_TIME_S)),
        "P + NF (xi_n 0.7)": ("notch", notch.notch_params(
            FILTER_HZ, k_p=1.0, k_i=0.0, notch_zeta=notch.SEED001_ANF_DESIGN.notch_zeta,
            sample_time_s=SAMPLE_TIME_S)),
        "P + PPF": ("ppf", ppf.ppf_params(FILTER_HZ, ppf_zeta=design.ppf_zeta,
                                          ppf_gain=design.gain_ratio,   # unit static gain
                                          k_p=1.0, k_i=0.0, sample_time_s=SAMPLE_TIME_S)),
    }


PAPER = {"P + NF": "better than PPF at 56 Hz; negative at 40 Hz",
         "P + PPF": "below NF at 56 Hz; an acceptable decrease at 40 Hz"}


def main() -> int:
    laws = unit_p_laws()
    print("Seed 001, Fig. 9: loops with a unit P controller and the filter at 56 Hz, on the "
          "stage at 56 and at 40 Hz (10 kHz, exact ZOH)")
    print(f"{'loop':18s} {'stage':>6} | {'GM (dB) at f (Hz)':>24} | {'radius':>7} | paper "
          "(radius: spectral radius of the closed loop, >= 1 unstable)")
    results = {}
    for name, (scheme, params) in laws.items():
        for stage_hz in STAGES_HZ:
            response = loop_response(scheme, params, stage_hz)
            margins = gain_margins(response)
            radius, _ = closed_loop_poles(scheme, params, stage_hz)
            results[name, stage_hz] = (response, margins, radius)
            worst = min(margins, key=lambda m: m[1]) if margins else (math.nan, math.inf)
            paper = next((text for key, text in PAPER.items() if name.startswith(key)), "-")
            print(f"{name:18s} {stage_hz:4g} Hz | {worst[1]:8.1f} dB at {worst[0]:7.1f} Hz | "
                  f"{radius:7.5f} | {paper}")
    print("why: a unit P on eq. 1 sees the resonance peak 1/(2 zeta) = 34 dB; the notch on the "
          "mode removes it (large margin), 16 Hz off it passes the 40 Hz peak less the notch's "
          "skirt, so the margin goes negative; PPF's inner loop damps the mode wherever the "
          "filter sits, at the cost of less margin when it matches. PPF's margin rises at 40 Hz "
          "where the paper says it decreases: its phase crossover is near 165 Hz, above both "
          "resonances, and the 40 Hz stage has rolled off more there")

    print("\nDamping of the loops of Table 2 (PI designs), closed-loop poles 20-80 Hz "
          "(f Hz / zeta); the stage alone has zeta 0.01:")
    designs = {
        "PI + ANF on the mode": lambda f: ("anf", notch.SEED001_ANF_DESIGN.params(
            f, sample_time_s=SAMPLE_TIME_S)),
        "PI + ANF at 56 Hz": lambda f: ("anf", notch.SEED001_ANF_DESIGN.params(
            FILTER_HZ, sample_time_s=SAMPLE_TIME_S)),
        "PI + NF at 56 Hz": lambda f: ("notch", notch.SEED001_NF_DESIGN.params(
            FILTER_HZ, sample_time_s=SAMPLE_TIME_S)),
        "PI + PPF at 56 Hz": lambda f: ("ppf", ppf.SEED001_DESIGN.params(
            2 * math.pi * FILTER_HZ, 2 * math.pi * FILTER_HZ, sample_time_s=SAMPLE_TIME_S)),
    }
    for name, make in designs.items():
        cells = []
        for stage_hz in STAGES_HZ:
            scheme, params = make(stage_hz)
            radius, poles = closed_loop_poles(scheme, params, stage_hz)
            text = ", ".join(f"{f:.1f}/{z:.3f}" for f, z in poles)
            cells.append(f"{stage_hz:g} Hz stage: {text}" + (" UNSTABLE" if radius >= 1 else ""))
        print(f"  {name:22s} " + " | ".join(cells))
    print("why: eq. 2's zeros sit on the mode, so the loop leaves it at about its own damping "
          "(a ringing decays in 1/(zeta omega) ~ 0.3 s); PPF moves it to zeta 0.1-0.8")
    _plot(results)
    return 0


def _plot(results) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    OUT_DIR.mkdir(parents=True, exist_ok=True)
    fig, axes = plt.subplots(2, 2, figsize=(11, 7), sharex=True)
    colors = {"P alone": "0.6", "P + NF (xi_n 1.0)": "tab:orange",
              "P + NF (xi_n 0.7)": "tab:brown", "P + PPF": "tab:blue"}
    for column, stage_hz in enumerate(STAGES_HZ):
        for name, color in colors.items():
            response, margins, radius = results[name, stage_hz]
            worst = min(margins, key=lambda m: m[1]) if margins else (math.nan, math.inf)
            label = f"{name}: GM {worst[1]:.1f} dB" + (" (unstable)" if radius >= 1 else "")
            axes[0, column].semilogx(FREQUENCY_HZ, 20 * np.log10(np.abs(response)), color=color,
                                     lw=1.0, label=label)
            axes[1, column].semilogx(FREQUENCY_HZ, np.degrees(np.unwrap(np.angle(response))),
                                     color=color, lw=1.0)
        axes[0, column].axhline(0.0, color="k", lw=0.6)
        axes[1, column].axhline(-180.0, color="k", lw=0.6)
        axes[0, column].set_title(f"stage at {stage_hz:g} Hz, filters at {FILTER_HZ:g} Hz",
                                  fontsize=10)
        axes[0, column].set_ylim(-60, 45)
        axes[1, column].set_ylim(-300, 90)
        axes[1, column].set_xlabel("frequency (Hz)")
        axes[0, column].legend(fontsize=7, loc="lower left")
        for ax in axes[:, column]:
            ax.grid(alpha=0.3, which="both")
            ax.set_xlim(1.0, 5000.0)
    axes[0, 0].set_ylabel("|L| (dB)")
    axes[1, 0].set_ylabel("arg L (deg)")
    fig.suptitle("Seed 001 Fig. 9 (ours): loop gain L = -K_y P with a unit P controller "
                 "(10 kHz, exact ZOH)", fontsize=10)
    fig.tight_layout()
    path = OUT_DIR / "fig9_bode.png"
    fig.savefig(path, dpi=100)
    plt.close(fig)
    print(f"wrote {path.relative_to(ROOT)}")


if __name__ == "__main__":
    raise SystemExit(main())
