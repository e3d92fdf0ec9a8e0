#!/usr/bin/env python3
"""Seed 000, Table II: the paper's figures, the paper's method as printed, and ours.

Usage: ``scripts/reproduce_seed000_table2.py [--seeds 5]``.

Set-up (Sec. IV-A): the 4-mode X axis of Table I, open loop (``u = r``), 30 kHz, a 0.2 V step
(estimates accepted in its first 50 ms) or a 0.2 V 35 Hz triangle (0.3 s), ideal converters
and white sensor noise; SNR = RMS of the noiseless sensor signal over the analysis window over
the noise standard deviation; one run noiseless, ``--seeds`` noise seeds at 60 and 40 dB.
For each parameter the table gives min/mean/max/std of the |relative error| in % over all
accepted estimates (Table II's columns), the operation time in ms likewise, and the number of
estimates. Then: estimates accepted without excitation, each departure from the paper on its
own, and the paper's method at a 50 us sample time. Runs in well under a minute.
"""
from __future__ import annotations

import argparse
import functools
import sys

import bootstrap  # noqa: F401  (puts src/ packages on sys.path)

# isort: split

import numpy as np  # noqa: E402

from nanopos_estimator.algebraic import estimate_parameters  # noqa: E402
from nanopos_plant.daq import Converter, DaqChain  # noqa: E402
from nanopos_plant.modal import ModalPlant  # noqa: E402
from nanopos_plant.presets import load_plant  # noqa: E402
from nanopos_plant.reference import Step, Triangle  # noqa: E402
from nanopos_rig.sample_loop import SampleLoop  # noqa: E402

SAMPLE_TIME_S = 1.0 / 30000.0
STEP = Step(amplitude_v=0.2)
TRIANGLE = Triangle(amplitude_v=0.2, frequency_hz=35.0)
STEP_WINDOW_S = 0.05        # Table II statistics of the step: estimates in its first 50 ms
STEP_RECORD_S = 0.5         # 50-500 ms after the step: no excitation
TRIANGLE_RECORD_S = 0.3

# Table II of the paper: (min, mean, max, std); errors in %, operation time in ms.
PAPER = {
    "step": {"omega_n": (0.02, 0.11, 0.24, 0.028), "sigma": (0.067, 0.23, 0.43, 0.052),
             "zeta": (2.01, 14.76, 17.67, 3.28), "time": (1.05, 1.06, 1.65, 0.0824)},
    "triangle": {"omega_n": (0.03, 0.62, 2.30, 0.63), "sigma": (0.02, 0.75, 2.66, 0.74),
                 "zeta": (16.35, 17.79, 18.53, 0.59), "time": (1.05, 1.09, 3.3, 0.31)},
}
METHODS = (("paper method", {"variant": "paper"}), ("ours", {}))
REFERENCES = {"step": (STEP, STEP_RECORD_S, STEP_WINDOW_S), "triangle": (TRIANGLE,
                                                                          TRIANGLE_RECORD_S, None)}


def _run(reference, n_samples, noise_std_v, seed, sample_time_s=SAMPLE_TIME_S, plant=None):
    daq = DaqChain(dac=Converter(bits=0), adc=Converter(bits=0), sensor_noise_std_v=noise_std_v)
    plant = load_plant("seed000_x") if plant is None else plant
    block = SampleLoop(plant, daq, sample_time_s, reference, seed=seed).run_block(n_samples)
    return block.actuator_v, block.sensor_v


@functools.lru_cache(maxsize=None)
def record(kind: str, snr_db: float | None, seed: int, sample_time_s: float = SAMPLE_TIME_S):
    """``(u, y)``; the SNR is set over the analysis window (first 50 ms of the step)."""
    reference, duration_s, window_s = REFERENCES[kind]
    n = int(round(duration_s / sample_time_s))
    if snr_db is None:
        return _run(reference, n, 0.0, seed, sample_time_s)
    _, clean = _run(reference, n, 0.0, seed, sample_time_s)
    if window_s is not None:
        clean = clean[:int(round(window_s / sample_time_s))]
    std = float(np.sqrt(np.mean(clean**2))) / 10.0 ** (snr_db / 20.0)
    return _run(reference, n, std, seed, sample_time_s)


def condition_seeds(snr_db, n_seeds):
    return (0,) if snr_db is None else tuple(range(n_seeds))


def estimates_for(kind, snr_db, seeds, settings, t0_s=0.0, t1_s=None,
                  sample_time_s=SAMPLE_TIME_S):
    """Rows ``[|e_omega| %, |e_sigma| %, |e_zeta| %, operation time ms]`` of the estimates
    accepted in ``[t0_s, t1_s)``."""
    mode = load_plant("seed000_x").modes[0]
    if t1_s is None:
        t1_s = REFERENCES[kind][2] or REFERENCES[kind][1]
    rows = []
    for seed in seeds:
        u, y = record(kind, snr_db, seed, sample_time_s)
        for e in estimate_parameters(u, y, sample_time_s, **settings):
            if t0_s <= e.time_s < t1_s:
                rows.append((abs(e.omega_n_rad_s / mode.omega_n_rad_s - 1.0) * 100.0,
                             abs(e.sigma / mode.sigma - 1.0) * 100.0,
                             abs(e.zeta / mode.zeta - 1.0) * 100.0,
                             e.operation_time_s * 1e3))
    return np.array(rows).reshape(-1, 4)


def number(value: float) -> str:
    """Six characters, three significant digits where they fit."""
    if value >= 99.95:
        return f"{value:6.0f}"
    if value >= 9.995:
        return f"{value:6.1f}"
    if value >= 0.01:
        return f"{value:6.3f}"
    return f"{value:6.0e}"


def cell(values) -> str:
    return " ".join(number(v) for v in values)


def stats(column):
    return (column.min(), column.mean(), column.max(), column.std()) if len(column) else None


def table_two(n_seeds: int) -> None:
    header = (f"{'':28s}|{'omega_n |error| %':^28s}|{'sigma |error| %':^28s}|"
              f"{'zeta |error| %':^28s}|{'operation time ms':^28s}|")
    sub = f"{'':28s}|" + f"{'min   mean    max    std':^28s}|" * 4 + "    n"
    for kind in ("step", "triangle"):
        scope = ("estimates in the first 50 ms" if kind == "step"
                 else f"{TRIANGLE_RECORD_S:g} s")
        print(f"\n{kind.upper()} ({scope})")
        print(header)
        print(sub)
        paper = PAPER[kind]
        print(f"{'paper, Table II':28s}|" + "|".join(
            f" {cell(paper[k])} " for k in ("omega_n", "sigma", "zeta", "time")) + "|")
        for name, settings in METHODS:
            for snr_db in (None, 60.0, 40.0):
                rows = estimates_for(kind, snr_db, condition_seeds(snr_db, n_seeds), settings)
                label = f"{name}, {'noiseless' if snr_db is None else f'{snr_db:g} dB'}"
                if len(rows) == 0:
                    print(f"{label:28s}| no estimate accepted")
                    continue
                print(f"{label:28s}|" + "|".join(
                    f" {cell(stats(rows[:, j]))} " for j in range(4)) + f"| {len(rows):4d}")


def no_excitation(n_seeds: int) -> None:
    print("\nNO EXCITATION: estimates accepted 50-500 ms after the step (mode-1 ringing "
          "below 8 % of its start)")
    for name, settings in METHODS:
        for snr_db in (None, 60.0):
            rows = estimates_for("step", snr_db, condition_seeds(snr_db, n_seeds), settings,
                                 STEP_WINDOW_S, STEP_RECORD_S)
            label = f"{name}, {'noiseless' if snr_db is None else f'{snr_db:g} dB'}"
            detail = ""
            if len(rows):
                detail = (f": omega_n |error| median {np.median(rows[:, 0]):.3g} %, "
                          f"max {rows[:, 0].max():.3g} %")
            print(f"  {label:28s} {len(rows):4d} estimates{detail}")


# Departures added one at a time, from the paper's method to ours.
LADDER = (
    ("paper method as printed", {"variant": "paper"}),
    ("+ Adams-Moulton rule on y", {"variant": "paper", "integration": "adams_moulton"}),
    ("+ exact zero-order-hold u", {"variant": "paper", "integration": "adams_moulton",
                                   "input_hold": "zero_order"}),
    ("+ integration order 3", {"variant": "paper", "integration": "adams_moulton",
                               "input_hold": "zero_order", "integration_order": 3}),
    ("+ lambda 0.2/0.35, delta 2e-3", {"zeta_tolerance": None, "min_excitation": None,
                                       "max_misfit": None}),
    ("+ zeta tolerance 0.2", {"min_excitation": None, "max_misfit": None}),
    ("+ excitation check", {"max_misfit": None}),
    ("+ misfit check (= ours)", {}),
)


def ladder(n_seeds: int) -> None:
    print(f"\nEACH DEPARTURE ON ITS OWN (60 dB, {n_seeds} seeds; mean |error| %, operation time "
          f"ms; 'late' = estimates 50-500 ms after the step)")
    print(f"  {'':30s}| {'step: omega  sigma   zeta   time':32s}| "
          f"{'triangle: omega   max   zeta':29s}| late")
    seeds = tuple(range(n_seeds))
    for name, settings in LADDER:
        step = estimates_for("step", 60.0, seeds, settings)
        tri = estimates_for("triangle", 60.0, seeds, settings)
        late = estimates_for("step", 60.0, seeds, settings, STEP_WINDOW_S, STEP_RECORD_S)
        print(f"  {name:30s}| {step[:, 0].mean():10.3f} {step[:, 1].mean():6.3f} "
              f"{step[:, 2].mean():6.1f} {step[:, 3].mean():6.2f} | {tri[:, 0].mean():14.3f} "
              f"{tri[:, 0].max():5.2f} {tri[:, 2].mean():6.1f} | {len(late):4d}")


def one_mode() -> None:
    print("\nDISCRETISATION ALONE: mode 1 of Table I by itself, noiseless, so that eq. 1 holds "
          "exactly;\n  strict criterion (delta = 2e-4) so that the window runs until the estimate "
          "has settled; mean |error| %")
    mode = load_plant("seed000_x").modes[0]
    plant = ModalPlant((mode,))
    for kind in ("step", "triangle"):
        reference, _, _ = REFERENCES[kind]
        duration_s = 0.03 if kind == "step" else 0.1
        u, y = _run(reference, int(round(duration_s / SAMPLE_TIME_S)), 0.0, 0, plant=plant)
        for name, settings in LADDER[:3] + (("ours", {}),):
            errors = np.array([(abs(e.omega_n_rad_s / mode.omega_n_rad_s - 1.0),
                                abs(e.sigma / mode.sigma - 1.0), abs(e.zeta / mode.zeta - 1.0))
                               for e in estimate_parameters(u, y, SAMPLE_TIME_S, tolerance=2e-4,
                                                            **settings)])
            errors = errors.mean(axis=0) * 100.0
            print(f"  {kind:8s} {name:30s} omega_n {errors[0]:7.4f}  sigma {errors[1]:7.4f}  "
                  f"zeta {errors[2]:6.2f}")


def fifty_microseconds() -> None:
    print("\nTHE PAPER'S METHOD AT A 50 us SAMPLE TIME (noiseless step, first 50 ms)")
    for name, settings in METHODS:
        rows = estimates_for("step", None, (0,), settings, sample_time_s=5e-5)
        times = rows[:, 3]
        print(f"  {name:14s} {len(rows):3d} estimates, omega_n |error| mean "
              f"{rows[:, 0].mean():.3f} %, sigma {rows[:, 1].mean():.3f} %, zeta "
              f"{rows[:, 2].mean():.1f} %, operation time min/mean/max {times.min():.2f}/"
              f"{times.mean():.2f}/{times.max():.2f} ms")


WHY = """
WHY THE NUMBERS DIFFER
* Sample time. The paper's operation times (1.05, 1.65, 3.3 ms) are whole multiples of 50 us,
  so its simulation most likely ran at 20 kHz; this rig runs at 30 kHz. With S(1) = X(1) the
  ratio S/|Z| cannot fall faster than (1 - lambda_2)**((i - 1)/2): the criterion constants (not
  printed in the paper) set a floor on the operation time, and a mean equal to the minimum
  (1.06 vs 1.05 ms) says the paper almost always stopped on that floor.
* Discretisation (one-mode section). The trapezoidal rule on y leaves an error falling with the
  square of the sample time, and the trapezoidal rule on the samples of a zero-order-held u
  delays the input by half a sample; the two partly cancel, so only both fixes together remove
  the bias, which is largest in zeta.
* Unmodelled modes. Modes 2-4 add about 1 % to the static gain, so a one-mode fit that matches
  the step's final value has sigma about 0.5 % high (the floor in every sigma column), and in
  the first 1-2 ms of a window they pull the running omega_n estimate by up to about 1 % as it
  oscillates; a criterion that stops as soon as S/|Z| dips takes whatever value it has then,
  which is where the paper method's maxima come from. A smaller lambda_1 (eq. 14 then admits
  less drift) and the zeta tolerance make the window run until the swing has settled: about
  1.3 periods of the 716 Hz mode, where the paper claims 0.76; integration order 3 weights
  the higher modes less.
* No excitation. With no check on what the window contains, the paper's criterion keeps
  accepting after the ringing has died out, on noise or on mode 4 (2325 Hz, which rings on for
  seconds); the excitation and misfit checks refuse those windows, and at 40 dB they also
  refuse most triangle windows rather than pass estimates off by several per cent.
* Zeta carries about 2 % of eq. 6 (2 zeta omega_n against omega_n**2); the higher modes, not the
  noise, dominate its error, and on the triangle the ramp makes the damping term absorb the
  static-gain mismatch of the higher modes.
"""


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=5, help="noise seeds per noisy case")
    args = parser.parse_args(argv)
    print("Seed 000, Table II on the Table I X axis (4 modes), 30 kHz, open loop, ideal "
          "converters,\nwhite sensor noise (SNR from the RMS of the noiseless sensor signal over "
          f"the analysis\nwindow); noisy rows pool {args.seeds} noise seeds. Cells: min mean max "
          "std.")
    table_two(args.seeds)
    no_excitation(args.seeds)
    ladder(args.seeds)
    one_mode()
    fifty_microseconds()
    print(WHY)
    return 0


if __name__ == "__main__":
    sys.exit(main())
