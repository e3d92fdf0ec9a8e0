#!/usr/bin/env python3
"""Seed 000, Table III: IRC retuned online from the algebraic estimator against the
incorrectly tuned (stale) IRC, both measured against the IRC tuned with the true parameters.

Usage: ``scripts/reproduce_seed000_table3.py [--seeds 5]``

Reading of Sec. IV-B (Cases 2 and 3):

* Case 2, "payload up": eq. 16 from the X axis of Table I (716.2 Hz) runs the **Y axis**
  (505 Hz). The Y axis's lower f1 stands for an added payload. The estimator then estimates the
  Y axis in closed loop and the controller retunes the IRC.
* Case 3, "payload down": eq. 16 from the Y axis runs the **X axis**, and is retuned the same
  way.
* Case 1, "without previous knowledge": the X axis in open loop (``u = r``) under the same
  triangle. Its first estimate tunes the IRC. Table III gives only its estimator errors.

All cases track the 35 Hz, 0.2 V triangle of Sec. IV-B at 30 kHz, with 16-bit converters and
1.15e-4 V RMS sensor noise, which is 60 dB below the RMS of the tracked triangle. This is the
DAQ of ``config/scenarios/payload_up.yaml``. The estimator and controller run with their
defaults and ``min_retune_interval_s = 0.01``. The code is ``nanopos_bringup.pipeline``:

* ``run_pipeline`` runs the estimator and controller in the loop ("IRC estimator-based tuned").
* ``run_stale`` keeps the initial tuning ("IRC incorrectly tuned").
* ``run_truth_tuned`` tunes from the true mode 1 of the plant in force. This is the reference
  output that the paper's error indexes are taken against ("the difference with the signal
  produced by the IRC optimally tuned").

The three runs of a case share one noise seed.

Indexes: ``e = y - y_truth`` in sensor volts. ISE, IAE and ITAE come from
``nanopos_controller.metrics``, with ITAE's ``t`` counted from the window start. The main
window is one period of the triangle (28.6 ms) from the mismatch. From the printed numbers
the paper's window is one period long: for a roughly uniform ``|e|``, ``ITAE / IAE = T_w / 2``,
and its Table III gives 13.8, 14.7, 13.3 and 8.3 ms. The whole record after the mismatch is
printed too.

The estimator rows give the |relative error| of the estimate the controller first retuned
from, against mode 1 of the true plant. The same cases are also run as single-axis payload
events (``config/scenarios/payload_up.yaml`` and ``payload_down.yaml``: mode 1 of one axis moved
by ``payload_scaled`` at 0.1 s). Each row is mean ± std over ``--seeds`` noise seeds.
Runs in about 5 s.
"""
from __future__ import annotations

import argparse
import dataclasses
import math
import sys

import bootstrap  # noqa: F401  (puts src/ packages on sys.path)

# isort: split

import numpy as np  # noqa: E402

from nanopos_bringup.pipeline import run_pipeline, run_stale, run_truth_tuned  # noqa: E402
from nanopos_bringup.scenario import load_scenario, scenario_from_mapping  # noqa: E402
from nanopos_controller.metrics import iae, ise, itae  # noqa: E402
from nanopos_rig.rig_settings import rig_settings  # noqa: E402

TRIANGLE = {"kind": "triangle", "amplitude_v": 0.2, "frequency_hz": 35.0}
TRIANGLE_PERIOD_S = 1.0 / TRIANGLE["frequency_hz"]
DAQ = {"dac_bits": 16, "adc_bits": 16, "sensor_noise_std_v": 1.15e-4}
DURATION_S = 0.3
INDEXES = ("ISE", "IAE", "ITAE")
SENSOR_UM_PER_V = 5.0  # Sec. III: +-50 um for +-10 V (Microsense 4810 / 2805 probe)

# Table III of the paper: estimator |errors| in % (omega_n, sigma, zeta) and the controller
# indexes (units and window not stated).
PAPER_ESTIMATOR = {"none": (4.63, 7.8, 174.0), "up": (1.45, 5.22, 180.0),
                   "down": (30.51, 33.36, 150.0)}
PAPER_INDEXES = {("retuned", "up"): (0.00009, 0.0015, 0.00002),
                 ("retuned", "down"): (0.00006, 0.0012, 0.00001),
                 ("stale", "up"): (0.0016, 0.0058, 0.00008),
                 ("stale", "down"): (0.00046, 0.0034, 0.00005)}
CASE_LABELS = {"none": "Without previous knowledge", "up": "Increased payload",
               "down": "Decreased payload"}


def cross_tuned_scenario(case: str, seed: int, duration_s: float = DURATION_S):
    """The paper's Case 2 (``up``: Y axis, X tuning) or 3 (``down``: X axis, Y tuning), or
    Case 1 (``none``: X axis in open loop) as a one-axis scenario; namespace ``/x``."""
    plant, rig_extra = {"up": ("seed000_y", {"scheme": "irc",
                                             "tuning": {"tune_for": "seed000_x"}}),
                        "down": ("seed000_x", {"scheme": "irc",
                                               "tuning": {"tune_for": "seed000_y"}}),
                        "none": ("seed000_x", {"scheme": "open_loop"})}[case]
    return scenario_from_mapping({
        "description": f"seed 000 Table III, case {case}", "duration_s": duration_s,
        "seed": seed, "record": False,
        "axes": {"x": {"rig": {"plant": plant, "sample_rate_hz": 30000, "block_size": 30,
                               "daq": DAQ, "reference": TRIANGLE, **rig_extra},
                       "estimator": {"method": "algebraic"},
                       "controller": {"scheme": "irc", "min_retune_interval_s": 0.01}}}},
        name=f"table3_{case}")


def payload_scenario(case: str, seed: int):
    """``config/scenarios/payload_up.yaml`` (``/x``) or ``payload_down.yaml`` (``/y``) with the
    noise seed replaced."""
    name, namespace = {"up": ("payload_up", "/x"), "down": ("payload_down", "/y")}[case]
    scenario = load_scenario(name)
    rig = rig_settings({**scenario.rigs[namespace].values, "seed": seed})
    return dataclasses.replace(scenario, rigs={namespace: rig}), namespace


@dataclasses.dataclass(frozen=True)
class CaseRun:
    """One case and one noise seed."""

    case: str
    seed: int
    mismatch_s: float            # when the tuning stops matching the plant
    sample_time_s: float
    indexes: dict                # (loop, window) -> (ise, iae, itae); window "period" / "record"
    estimate_errors: tuple       # |relative error| of omega_n, sigma, zeta of the first retune
    first_retune_s: float        # time of that estimate's block end after the mismatch
    retunes: int                 # accepted tunings after the mismatch


def _plant_at(run, sample: int):
    return [c.plant for c in run.plant_changes if c.first_sample <= sample][-1]


def _first_retune(run, block_size: int, mismatch_sample: int):
    """``(answer, plant in force, n accepted)`` for the first accepted tuning whose block ends
    after the mismatch."""
    accepted = [(block, d) for block, d in run.tunings
                if d.accepted and (block + 1) * block_size > mismatch_sample]
    if not accepted:
        return None, None, 0
    block = accepted[0][0]
    return run.answers[block], _plant_at(run, (block + 1) * block_size - 1), len(accepted)


def _errors(answer, plant):
    mode = plant.modes[0]
    return (abs(answer.omega_n_rad_s / mode.omega_n_rad_s - 1.0),
            abs(answer.sigma / mode.sigma - 1.0), abs(answer.zeta / mode.zeta - 1.0))


def _indexes(error, sample_time_s):
    return (ise(error, sample_time_s), iae(error, sample_time_s), itae(error, sample_time_s))


def run_case(case: str, seed: int, reading: str = "cross") -> CaseRun:
    """Case ``up``/``down``/``none`` under the paper's reading (``cross``: the other axis's
    tuning) or as a payload event (``payload``; not for ``none``)."""
    if reading == "cross":
        scenario, namespace = cross_tuned_scenario(case, seed), "/x"
    elif reading == "payload" and case in ("up", "down"):
        scenario, namespace = payload_scenario(case, seed)
    else:
        raise ValueError(f"no {reading!r} reading of case {case!r}")
    rig = scenario.rigs[namespace]
    t_s = rig.sample_time_s
    mismatch_s = rig.events[0].time_s if rig.events else 0.0
    mismatch = int(round(mismatch_s / t_s))
    retuned = run_pipeline(scenario, namespace)
    answer, plant, n_retunes = _first_retune(retuned, rig.block_size, mismatch)
    errors = _errors(answer, plant) if answer is not None else (math.nan,) * 3
    first_s = answer.end_time_s - mismatch_s if answer is not None else math.nan
    indexes = {}
    if case != "none":
        truth = run_truth_tuned(scenario, namespace).sensor_v
        stale = run_stale(scenario, namespace).sensor_v
        period = int(round(TRIANGLE_PERIOD_S / t_s))
        for loop, y in (("retuned", retuned.sensor_v), ("stale", stale)):
            error = y - truth
            indexes[(loop, "period")] = _indexes(error[mismatch:mismatch + period], t_s)
            indexes[(loop, "record")] = _indexes(error[mismatch:], t_s)
    return CaseRun(case, seed, mismatch_s, t_s, indexes, errors, first_s, n_retunes)


def run_all(n_seeds: int, reading: str = "cross", cases=("none", "up", "down")):
    return {case: [run_case(case, seed, reading) for seed in range(n_seeds)] for case in cases
            if not (reading == "payload" and case == "none")}


def mean_std(values) -> tuple[float, float]:
    values = np.asarray(values, float)
    return float(np.mean(values)), float(np.std(values))


def _pm(values, fmt=".2e") -> str:
    mean, std = mean_std(values)
    return f"{mean:{fmt}} ± {std:{fmt}}"


def print_estimator_table(runs, title) -> None:
    print(f"\n{title}")
    print("  |relative error| of the estimate the controller first retuned from, against mode 1 "
          "of the true plant, %")
    print(f"  {'case':28s}| {'paper: omega_n  sigma    zeta':30s}| "
          f"{'ours: omega_n':>15s} {'sigma':>15s} {'zeta':>15s} | {'first retune ms':>16s}"
          f" | retunes")
    for case, case_runs in runs.items():
        paper = PAPER_ESTIMATOR[case]
        errors = np.array([r.estimate_errors for r in case_runs]) * 100.0
        times = [1e3 * r.first_retune_s for r in case_runs]
        ours = " ".join(f"{_pm(errors[:, j], '.2f' if j < 2 else '.0f'):>15s}" for j in range(3))
        print(f"  {CASE_LABELS[case]:28s}| {paper[0]:12.2f} {paper[1]:6.2f} {paper[2]:7.0f}   | "
              f"{ours} | {_pm(times, '.1f'):>16s} | "
              f"{_pm([r.retunes for r in case_runs], '.1f')}")


def print_index_table(runs, window: str, title: str, um_row: bool = False) -> None:
    print(f"\n{title}")
    columns = [("retuned", "up"), ("retuned", "down"), ("stale", "up"), ("stale", "down")]
    names = {"retuned": "estimator-tuned", "stale": "incorrectly tuned"}
    print(f"  {'index':6s}|" + "|".join(f" {names[loop] + (' ↑' if c == 'up' else ' ↓'):^27s}"
                                        for loop, c in columns))

    def row(cells):
        return "|".join(f" {cell:27s}" for cell in cells)

    for i, index in enumerate(INDEXES):
        values = [[r.indexes[(loop, window)][i] for r in runs[case]] for loop, case in columns]
        print(f"  {index:6s}|" + row(f"paper {PAPER_INDEXES[col][i]:g}" for col in columns))
        print(f"  {'':6s}|" + row(f"ours {_pm(v)}" for v in values))
        if um_row:
            scale = SENSOR_UM_PER_V ** (2 if index == "ISE" else 1)
            print(f"  {'':6s}|" + row(f"ours in um {scale * mean_std(v)[0]:.2e}" for v in values))
    print(f"  {'stale / estimator-tuned':24s}  {'payload ↑':^30s}  {'payload ↓':^30s}")
    for i, index in enumerate(INDEXES):
        cells = []
        for case in ("up", "down"):
            paper = PAPER_INDEXES[("stale", case)][i] / PAPER_INDEXES[("retuned", case)][i]
            ratio = [r.indexes[("stale", window)][i] / r.indexes[("retuned", window)][i]
                     for r in runs[case]]
            cells.append(f"paper {paper:4.1f}, ours {_pm(ratio, '.1f')}")
        print(f"  {index:24s}  {cells[0]:30s}  {cells[1]:30s}")


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=5, help="noise seeds (0..N-1)")
    args = parser.parse_args(argv)
    cross = run_all(args.seeds, "cross")
    payload = run_all(args.seeds, "payload")
    n = args.seeds
    print(f"TABLE III, seed 000 Sec. IV-B: 35 Hz 0.2 V triangle, 30 kHz, 60 dB sensor noise, "
          f"{n} noise seeds, mean ± std")
    print("Reading: payload ↑ (Case 2) = Y axis run with the X-axis tuning; payload ↓ (Case 3) "
          "= X axis with the Y-axis tuning;\n  retuned online by the algebraic estimator and "
          "the controller (run_pipeline); reference = the axis tuned from its true mode 1.")
    print_estimator_table(cross, "QUANTIFYING ALGEBRAIC ESTIMATOR PERFORMANCE")
    print_index_table(cross, "period",
                      "QUANTIFYING CONTROLLER PERFORMANCE: e = y - y_truth in V, first triangle "
                      f"period ({1e3 * TRIANGLE_PERIOD_S:.1f} ms) from t = 0", um_row=True)
    print_index_table(cross, "record",
                      f"  same, whole record (0-{DURATION_S:g} s)")
    print("\nSAME CASES AS ONE-AXIS PAYLOAD EVENTS at 0.1 s (payload_up.yaml: X axis 716.2 -> "
          "505 Hz; payload_down.yaml: Y axis 505 -> 716.2 Hz; windows from the event)")
    print_estimator_table(payload, "  estimator")
    print_index_table(payload, "period", "  controller, first triangle period after the event")
    print(f"\nUnits: ours are in sensor volts (ISE in V^2 s, IAE in V s, ITAE in V s^2). At "
          f"the sensor's {SENSOR_UM_PER_V:g} um/V, ISE in um\n  is x{SENSOR_UM_PER_V**2:g} "
          f"and IAE and ITAE are x{SENSOR_UM_PER_V:g} (the 'in um' rows). The paper gives no "
          f"units and no window.")
    return 0


if __name__ == "__main__":
    sys.exit(main())
