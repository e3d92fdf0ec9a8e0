#!/usr/bin/env python3
"""Seed 001, Tables 2 and 3: PI with PPF, PI with a fixed notch (NF) and PI with POEDM (the
adaptive notch), the paper beside ours.

Usage: ``scripts/reproduce_seed001_table2.py [--seeds 5] [--search]``.

Set-up (Sec. 5.2, Fig. 7b): the unit-gain second-order stage of eq. 1, ``zeta = 0.01``, 56 Hz
changing to 40 Hz at 6 s (a set-mode event: ``omega_n`` and ``sigma`` move together, the gain
stays 1), 10 kHz, 20 s, white sensor noise of variance 1e-6 V**2 (``sigma_n**2`` of Sec. 5.2),
ideal +-10 V converters, blocks of 10 ms. References: triangles of 1 V amplitude (2 V peak to
peak) at 1, 2, 5, 10, 30 Hz (and 3 Hz, Table 3 only), starting at 0 and rising. The laws run
in the rig's sample loop (``nanopos_plant.sample_loop.SampleLoop``) as kernels ``ppf``,
``notch`` and ``anf``:

* PI + PPF and PI + NF: filter at 56 Hz, kept through the change (Sec. 5.2: "the frequency of
  PPF and NF is defined as 56 Hz").
* PI + POEDM: the ANF at 56 Hz until 6 s, then open-loop identification
  (``SampleLoop.request_mode(OPEN_LOOP_IDENTIFICATION, 1 V)``: ``u = r1 + r2``, ``r2`` unit-
  variance Gaussian noise, Sec. 4 item 3 and Sec. 5.1) for a fixed window ``t_o``, the
  estimator run on the window's ``u`` and ``y``, ``retune.decide("anf", ...)`` on its estimate
  (bounds widened to 10-1000 Hz: the default 50 Hz floor is seed 000's), then closed loop
  again with the ANF on the estimate (bumpless). **This is a fixed schedule, not Algorithm 1**:
  the switch to identification happens at the known change time and the switch back after the
  fixed window; no observer ``L_c``/``L_o`` decides (the POEDM supervisor is
  ``nanopos_controller/poedm.py``, written separately). Our ``t_o`` is 1 s; the paper's
  ``t_o0 = 0.05 s`` (Table 3) is run as a variant, and so is ``r2`` of 0.1 V (the paper sets
  ``r2`` "according to the degree of disturbance" and does not print it for Table 2).
* Estimators: the algebraic estimator (seed 000, ``nanopos_estimator.algebraic``; its last
  accepted estimate in the window) for the main table; as variants, if
  ``nanopos_estimator.rls`` is present, the paper's VFF-RLS on eq. 12 (the running estimate at
  the end of the window: Algorithm 1 moves the ANF with ``theta(k)``) and the delta-operator
  RLS of ``rls.py`` (its running estimate likewise).

Metrics, eqs. 14-16 (readings):
* ``k*`` (eq. 16) minimises the largest ``|y(t) - r(t - k T_s)|`` over the whole record, for
  ``k`` in ``[0, period / T_s]``; ``r`` is 0 before the start. It is searched on a grid of
  1/400 of the period, then sample by sample around the best grid point.
* ``e_m`` (eq. 14) and ``e_rms`` (eq. 15) use that ``k*`` over the whole 20 s record (the
  ``[0, T]`` of eqs. 14-15 read as the record, as in eq. 16), divided by the peak-to-peak
  reference, in %.
* ``e_m-cl``: eqs. 14 and 16 over the samples run in closed loop only (Sec. 5.2: "e_m is
  replaced by e_m-cl"), with its own ``k*``: the whole record's is set by the open-loop phase.
* Also printed: ``e_m`` from 2 s after the switch back (eqs. 14, 16 over those samples), when
  the ringing the identification leaves has decayed (``docs/seed001_control.md``); a run has
  *diverged* when ``y`` spans more than 1.5 times the reference over the last 5 s.
Cells are medians over ``--seeds`` noise seeds (sensor noise and ``r2``).

PI gains (how they were chosen): for each law, the gains and the filter's own design values
that minimise the geometric mean of ``e_rms`` over the five Table 2 frequencies on this very
experiment (seed 0), among the candidates of a grid whose predicted loop passes the rig's
stability check (``stability.check_plant_loop``, modulus margin >= 0.1) on every stage the law
must run on: the 56 Hz and the 40 Hz stage for PPF and NF, which are not retuned (PPF also on
the 40 Hz stage with its gain 10 % high: the ``ppf`` rule sets ``gamma`` from the estimated
gain); for the ANF, which is, each stage with the notch on it and 5 % below and above it (the
estimate's error; the check ``decide`` runs always sees the notch on the modelled resonance).
The ANF design is scored with the notch moved at the change, without identification.
``--search`` reruns that search (about 7 minutes); the
modules keep its result (``notch.SEED001_ANF_DESIGN``, ``notch.SEED001_NF_DESIGN``,
``ppf.SEED001_DESIGN``). The paper only says that the PI "is adjusted to achieve the optimal
parameters".

About 40 s (plus a one-off compile of ~20 s).
"""
from __future__ import annotations

import argparse
import collections
import dataclasses
import itertools
import math
import pathlib
import statistics
import sys
import time

ROOT = pathlib.Path(__file__).resolve().parent.parent
for _package in ("nanopos_common", "nanopos_plant", "nanopos_controller", "nanopos_estimator"):
    sys.path.insert(0, str(ROOT / "src" / _package))

import numpy as np  # noqa: E402

from nanopos_controller import notch, ppf  # noqa: E402
from nanopos_controller.jit import jit  # noqa: E402
from nanopos_controller.retune import EstimateBounds, RigContext, decide  # noqa: E402
from nanopos_controller.stability import check_plant_loop  # noqa: E402
from nanopos_estimator.algebraic import AlgebraicEstimator  # noqa: E402
from nanopos_plant.daq import Converter, DaqChain  # noqa: E402
from nanopos_plant.modal import ModalPlant  # noqa: E402
from nanopos_plant.payload import SetModeEvent  # noqa: E402
from nanopos_plant.reference import Triangle  # noqa: E402
from nanopos_plant.sample_loop import (CLOSED_LOOP, OPEN_LOOP_IDENTIFICATION,  # noqa: E402
                                       SampleLoop)

SAMPLE_TIME_S = 1e-4
ZETA = 0.01
BEFORE_HZ, AFTER_HZ = 56.0, 40.0
CHANGE_S = 6.0
DURATION_S = 20.0
NOISE_STD_V = 1e-3            # sigma_n**2 = 1e-6, Sec. 5.2
AMPLITUDE_V = 1.0
BLOCK_SIZE = 100              # 10 ms
IDENTIFICATION_STD_V = 1.0    # r2: unit variance (Sec. 5.1)
SMALL_IDENTIFICATION_STD_V = 0.1  # a variant: r2 "according to the degree of disturbance"
WINDOW_S = 1.0                # our t_o
PAPER_WINDOW_S = 0.05         # the paper's t_o0, Table 3
BAND = 0.05                   # "identified": an estimate within 5 % of 40 Hz (Table 1's ST)
CENTRE_TOLERANCE = 0.05       # the ANF design must keep its margin with the notch 5 % off
GAIN_TOLERANCE = 0.1          # and PPF (gamma from the estimated gain) with the gain 10 % high
LAST_S = 5.0                  # divergence is judged on the last 5 s
SETTLED_S = 2.0               # e_m "settled": from 2 s after the switch back
TABLE2_HZ = (1.0, 2.0, 5.0, 10.0, 30.0)
TABLE3_HZ = (1.0, 2.0, 3.0, 5.0, 10.0, 30.0)
SHIFT_GRID = 400

DAQ = DaqChain(dac=Converter(0, -10.0, 10.0), adc=Converter(0, -10.0, 10.0),
               sensor_noise_std_v=NOISE_STD_V)
RIG = RigContext(sample_time_s=SAMPLE_TIME_S, dac_min_v=-10.0, dac_max_v=10.0)
BOUNDS = EstimateBounds(min_frequency_hz=10.0, max_frequency_hz=1000.0)

# Table 2: PPF (e_m, e_rms), NF (e_m, e_rms), POEDM (e_m, e_m-cl, e_rms), in %.
PAPER_TABLE2 = {1.0: (5.5, 1.5, 5.8, 2.1, 13.3, 1.5, 1.1),
                2.0: (10.1, 3.1, 10.8, 4.6, 28.2, 1.9, 2.5),
                5.0: (22.2, 7.6, 24.1, 9.3, 85.2, 3.6, 4.6),
                10.0: (34.0, 14.2, 35.5, 15.7, 143.5, 23.5, 11.2),
                30.0: (41.5, 19.2, 45.8, 20.5, 225.0, 36.0, 18.2)}
# Table 3: t_c0, actual t_c, t_o0, actual t_o (s).
PAPER_TABLE3 = {1.0: (2, 6.68, 0.05, 0.05), 2.0: (2, 6.08, 0.05, 0.05),
                3.0: (2, 6.1, 0.05, 0.05), 5.0: (2, 6.11, 0.05, 0.05),
                10.0: (3, 6.09, 0.05, 0.05), 30.0: (3, 6.14, 0.1, 0.76)}


def seed001_plant(frequency_hz: float = BEFORE_HZ, static_gain: float = 1.0) -> ModalPlant:
    """Eq. 1: ``omega**2 / (s**2 + 2 zeta omega s + omega**2)`` (``sigma = omega``), or with
    another static gain ``sigma**2 / omega**2``."""
    omega = 2.0 * math.pi * frequency_hz
    return ModalPlant.from_arrays([omega], [ZETA], [math.sqrt(static_gain) * omega])


def _change() -> SetModeEvent:
    omega = 2.0 * math.pi * AFTER_HZ
    return SetModeEvent(CHANGE_S, 1, omega_n_rad_s=omega, sigma=omega)


def _rls_trackers() -> dict:
    """The RLS trackers of ``nanopos_estimator.rls`` if that module is there and has them."""
    try:
        from nanopos_estimator import rls
        return {"vff": rls.VffRlsTracker, "delta": rls.DeltaRlsTracker}
    except (ImportError, AttributeError):
        return {}


# --- the laws -----------------------------------------------------------------------------
def ppf_tuning(design: ppf.PpfDesign = ppf.SEED001_DESIGN) -> np.ndarray:
    omega = 2.0 * math.pi * BEFORE_HZ
    return design.params(omega, omega, sample_time_s=SAMPLE_TIME_S)


def notch_tuning(design: notch.NotchDesign, centre_hz: float = BEFORE_HZ) -> np.ndarray:
    return design.params(centre_hz, sample_time_s=SAMPLE_TIME_S)


# --- runs ---------------------------------------------------------------------------------
@dataclasses.dataclass(frozen=True)
class Record:
    reference_v: np.ndarray
    sensor_v: np.ndarray
    closed_loop: np.ndarray


@dataclasses.dataclass(frozen=True)
class Identification:
    """What one POEDM run's identification window gave."""

    estimate_hz: float         # the estimate the decision was taken on (NaN: none)
    accepted: bool             # the ANF was moved to it
    reason: str
    identified_s: float        # first accepted estimate within BAND of 40 Hz, from the
                               # window's start (NaN: none)


def _loop(scheme: str, params: np.ndarray, frequency_hz: float, seed: int) -> SampleLoop:
    return SampleLoop(seed001_plant(), DAQ, SAMPLE_TIME_S, Triangle(AMPLITUDE_V, frequency_hz),
                      events=[_change()], seed=seed, scheme=scheme, tuning=params)


def _run(loop: SampleLoop, before_block=None) -> Record:
    blocks = []
    for index in range(int(round(DURATION_S / (BLOCK_SIZE * SAMPLE_TIME_S)))):
        if before_block is not None:
            before_block(index, blocks)
        blocks.append(loop.run_block(BLOCK_SIZE))
    return Record(np.concatenate([b.reference for b in blocks]),
                  np.concatenate([b.sensor_v for b in blocks]),
                  np.concatenate([np.full(BLOCK_SIZE, b.mode == CLOSED_LOOP) for b in blocks]))


def run_fixed(scheme: str, params: np.ndarray, frequency_hz: float, seed: int) -> Record:
    """A law kept as tuned all run (PPF, NF)."""
    return _run(_loop(scheme, params, frequency_hz, seed))


def _block_of(time_s: float) -> int:
    return int(round(time_s / (BLOCK_SIZE * SAMPLE_TIME_S)))


def run_anf_on_truth(design: notch.NotchDesign, frequency_hz: float, seed: int) -> Record:
    """The ANF moved to 40 Hz at the change itself, without identification (a reference)."""
    loop = _loop("anf", notch_tuning(design), frequency_hz, seed)

    def move(index, blocks):
        if index == _block_of(CHANGE_S):
            loop.request_tuning("anf", notch_tuning(design, AFTER_HZ))

    return _run(loop, move)


def _identify(estimator: str, actuator_v, sensor_v) -> tuple[float, float, float, float]:
    """``(omega_n_rad_s, zeta, sigma, identified_s)`` from one window (NaNs: no estimate)."""
    if estimator == "algebraic":
        estimates = AlgebraicEstimator(SAMPLE_TIME_S, reset_time_s=0.1).update(actuator_v,
                                                                              sensor_v)
        last = estimates[-1] if estimates else None
        values = (last.omega_n_rad_s, last.zeta, last.sigma) if last else (math.nan,) * 3
    else:
        tracker = _rls_trackers()[estimator](SAMPLE_TIME_S)
        estimates = tracker.update(actuator_v, sensor_v)
        running = tracker.running
        values = (running.omega_n_rad_s, running.zeta, running.sigma)
    target = 2.0 * math.pi * AFTER_HZ
    good = [e.time_s for e in estimates if abs(e.omega_n_rad_s / target - 1.0) <= BAND]
    return (*values, good[0] if good else math.nan)


def run_poedm(frequency_hz: float, seed: int, *, window_s: float = WINDOW_S,
              estimator: str = "algebraic", identification_std_v: float = IDENTIFICATION_STD_V,
              design: notch.NotchDesign = notch.SEED001_ANF_DESIGN):
    """The fixed schedule (module docstring): identification from the change for ``window_s``
    with ``r2`` of ``identification_std_v``, then closed loop with the ANF on the estimate if
    ``decide`` accepts it."""
    loop = _loop("anf", notch_tuning(design), frequency_hz, seed)
    start, stop = _block_of(CHANGE_S), _block_of(CHANGE_S + window_s)
    found = []

    def schedule(index, blocks):
        if index == start:
            loop.request_mode(OPEN_LOOP_IDENTIFICATION, identification_std_v)
        if index == stop:
            window = blocks[start:stop]
            omega, zeta, sigma, identified_s = _identify(
                estimator, np.concatenate([b.actuator_v for b in window]),
                np.concatenate([b.sensor_v for b in window]))
            decision = decide("anf", omega, zeta, sigma, rig=RIG, bounds=BOUNDS)
            if decision.accepted:
                loop.request_tuning("anf", decision.values)
            loop.request_mode(CLOSED_LOOP)
            found.append(Identification(omega / (2.0 * math.pi), decision.accepted,
                                        decision.reason, identified_s))

    record = _run(loop, schedule)
    return record, found[0]


# --- eqs. 14-16 ---------------------------------------------------------------------------
@dataclasses.dataclass(frozen=True)
class TrackingErrors:
    shift: int        # k* of eq. 16, samples
    e_m: float        # eq. 14, %
    e_m_cl: float     # eqs. 14 and 16 over the closed-loop samples, %
    e_rms: float      # eq. 15, %
    e_m_settled: float  # eqs. 14 and 16 from SETTLED_S after the last switch back, %
    diverged: bool    # y spans more than 1.5 times the reference over the last LAST_S


@jit
def _largest_error(sensor_v, reference_v, shift, starts, stops, bound):
    """``max |y_n - r_{n - shift}|`` over the runs ``[starts[j], stops[j])`` (``r`` is 0 before
    the start); returns as soon as it exceeds ``bound``."""
    largest = 0.0
    for j in range(starts.shape[0]):
        for n in range(starts[j], stops[j]):
            error = abs(sensor_v[n] - (reference_v[n - shift] if n >= shift else 0.0))
            if error > largest:
                largest = error
                if largest > bound:
                    return largest
    return largest


def _eq14(record: Record, period_samples: int, where: np.ndarray) -> tuple[int, float]:
    """``(k*, e)`` of eqs. 16 and 14 over the samples ``where``: ``k*`` in
    ``[0, period_samples]`` on a grid of 1/400 period, then sample by sample around the best."""
    edges = np.diff(np.concatenate([[0], where.astype(np.int8), [0]]))
    starts, stops = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)
    best_shift, best = 0, math.inf

    def visit(shifts):
        nonlocal best_shift, best
        for k in shifts:
            error = _largest_error(record.sensor_v, record.reference_v, k, starts, stops, best)
            if error < best:
                best_shift, best = k, error

    step = max(1, period_samples // SHIFT_GRID)
    visit(range(0, period_samples + 1, step))
    visit(range(max(0, best_shift - step), min(period_samples, best_shift + step) + 1))
    return best_shift, best


def tracking_errors(record: Record, frequency_hz: float) -> TrackingErrors:
    """Eqs. 14-16 of one record (readings in the module docstring)."""
    period = int(round(1.0 / (frequency_hz * SAMPLE_TIME_S)))
    n = record.sensor_v.size
    span = float(np.ptp(record.reference_v))
    shift, largest = _eq14(record, period, np.ones(n, bool))
    shifted = np.concatenate([np.zeros(shift), record.reference_v[:n - shift]])
    rms = float(np.sqrt(np.mean((record.sensor_v - shifted) ** 2)))
    _, largest_cl = _eq14(record, period, record.closed_loop)
    # first sample of the last closed-loop run (0 for a law never switched)
    back = 0 if record.closed_loop.all() else n - int(np.argmin(record.closed_loop[::-1]))
    settled = np.arange(n) >= back + int(round(SETTLED_S / SAMPLE_TIME_S))
    _, largest_settled = _eq14(record, period, settled)
    late = slice(n - int(round(LAST_S / SAMPLE_TIME_S)), n)
    return TrackingErrors(shift, 100.0 * largest / span, 100.0 * largest_cl / span,
                          100.0 * rms / span, 100.0 * largest_settled / span,
                          float(np.ptp(record.sensor_v[late])) > 1.5 * span)


# --- the design search (--search) -----------------------------------------------------------
def _passes(scheme: str, params: np.ndarray, stage_hz: float,
            static_gain: float = 1.0) -> tuple[bool, float]:
    verdict = check_plant_loop(scheme, params, seed001_plant(stage_hz, static_gain), DaqChain(),
                               sample_time_s=SAMPLE_TIME_S)
    return verdict.stable, verdict.modulus_margin


def _score(run) -> tuple[float, list[float]]:
    """Geometric mean of e_rms over the Table 2 frequencies (``run(f)`` gives the record of
    seed 0 at ``f``), and the e_rms themselves."""
    values = [tracking_errors(run(f), f).e_rms for f in TABLE2_HZ]
    return math.exp(statistics.fmean(math.log(v) for v in values)), values


def search_designs() -> None:
    """Rerun the grid search the module designs come from (about 7 minutes)."""
    print("design search: minimise the geometric mean of e_rms over "
          f"{', '.join(f'{f:g}' for f in TABLE2_HZ)} Hz (seed 0), among grid points whose loop "
          "passes the stability check (modulus margin >= 0.1) on each stage it must run on")
    k_p_grid, k_i_grid = (0.0, 0.2, 0.4, 0.8, 1.2, 1.6), (10, 20, 40, 70, 100, 150, 200, 300)
    notch_grid = [notch.NotchDesign(k_p, k_i, zeta) for k_p, k_i, zeta in
                  itertools.product(k_p_grid, k_i_grid, (0.3, 0.5, 0.7, 1.0))]
    ppf_grid = [ppf.PpfDesign(k_p, k_i, zeta, ratio) for k_p, k_i, zeta, ratio in
                itertools.product(k_p_grid[:5], k_i_grid[:7], (0.3, 0.5, 0.7, 1.0),
                                  (0.3, 0.5, 0.7, 0.9))]
    cases = {
        "ANF": (notch_grid, notch.SEED001_ANF_DESIGN,
                lambda d: [("anf", notch_tuning(d, stage_hz * (1.0 + error)), stage_hz)
                           for stage_hz in (BEFORE_HZ, AFTER_HZ)
                           for error in (0.0, -CENTRE_TOLERANCE, CENTRE_TOLERANCE)],
                lambda d: lambda f: run_anf_on_truth(d, f, 0)),
        "NF": (notch_grid, notch.SEED001_NF_DESIGN,
               lambda d: [("notch", notch_tuning(d), BEFORE_HZ),
                          ("notch", notch_tuning(d), AFTER_HZ)],
               lambda d: lambda f: run_fixed("notch", notch_tuning(d), f, 0)),
        "PPF": (ppf_grid, ppf.SEED001_DESIGN,
                lambda d: [("ppf", ppf_tuning(d), BEFORE_HZ), ("ppf", ppf_tuning(d), AFTER_HZ),
                           ("ppf", ppf_tuning(d), AFTER_HZ, 1.0 + GAIN_TOLERANCE)],
                lambda d: lambda f: run_fixed("ppf", ppf_tuning(d), f, 0)),
    }
    for name, (grid, kept, checks, runs) in cases.items():
        started = time.time()
        scored = []
        for design in grid:
            margins = [_passes(*check) for check in checks(design)]
            if all(stable and margin >= 0.1 for stable, margin in margins):
                score, values = _score(runs(design))
                scored.append((score, design, [m for _, m in margins], values))
        scored.sort(key=lambda row: row[0])
        print(f"\n{name}: {len(scored)} of {len(grid)} grid points pass the check "
              f"({time.time() - started:.0f} s); best five:")
        for score, design, margins, values in scored[:5]:
            print(f"  {score:6.3f}  {design}  least margin {min(margins):.3f}  "
                  f"e_rms {' '.join(f'{v:.2f}' for v in values)}")
        verdict = "kept in the module" if scored[0][1] == kept else f"the module keeps {kept}"
        print(f"  -> {verdict}")


# --- printing -----------------------------------------------------------------------------
def _median(values) -> float:
    return float(statistics.median(values))


def _reason_kind(reason: str) -> str:
    """A refusal without its numbers: "estimate refused: zeta", "predicted closed loop is
    unstable"."""
    head = reason.split(" = ")[0]
    return head if head != reason else reason.split(":")[0]


def _cell(paper: float, ours: float) -> str:
    return f"{paper:6.1f} /{ours:6.1f}"


def _design_lines() -> list[str]:
    lines = []
    for label, scheme, params in (
            ("PI + PPF (56 Hz)", "ppf", ppf_tuning()),
            ("PI + NF (56 Hz)", "notch", notch_tuning(notch.SEED001_NF_DESIGN)),
            ("PI + ANF (on f1)", "anf", notch_tuning(notch.SEED001_ANF_DESIGN))):
        names = notch.PARAM_NAMES if scheme != "ppf" else ppf.PARAM_NAMES
        values = dict(zip(names, params))
        if scheme == "ppf":
            what = (f"k_p {values['k_p']:g}, k_i {values['k_i']:g} /s, gamma "
                    f"{values['ppf_gain']:g}, zeta_f {values['ppf_zeta']:g}, f_f "
                    f"{values['ppf_omega_rad_s'] / (2 * math.pi):g} Hz")
        else:
            what = (f"k_p {values['k_p']:g}, k_i {values['k_i']:g} /s, xi_n "
                    f"{values['notch_zeta']:g}, depth {values['notch_depth']:g} (eq. 2)")
        stages = []
        for stage_hz in (BEFORE_HZ, AFTER_HZ):
            tuned = (notch_tuning(notch.SEED001_ANF_DESIGN, stage_hz) if scheme == "anf"
                     else params)
            stable, margin = _passes(scheme, tuned, stage_hz)
            stages.append(f"{stage_hz:g} Hz {margin:.3f}" if stable else f"{stage_hz:g} Hz "
                                                                       "unstable")
        lines.append(f"  {label:17s} {what}; modulus margin {', '.join(stages)}")
    return lines


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--seeds", type=int, default=5, help="noise seeds per cell (default 5)")
    parser.add_argument("--search", action="store_true",
                        help="rerun the design search (about 7 minutes) instead of the tables")
    args = parser.parse_args()
    if args.search:
        search_designs()
        return 0
    started = time.time()
    seeds = range(args.seeds)
    trackers = ["algebraic", *_rls_trackers()]

    print("Seed 001, Tables 2-3: unit-gain stage, zeta 0.01, 56 -> 40 Hz at 6 s, 10 kHz, 20 s, "
          f"sensor noise {NOISE_STD_V:g} V, 1 V triangles; median of {args.seeds} seeds")
    print("PI gains (chosen by --search, see the module docstring):")
    print("\n".join(_design_lines()))

    fixed = {"PPF": ("ppf", ppf_tuning()),
             "NF": ("notch", notch_tuning(notch.SEED001_NF_DESIGN))}
    ours = {}
    for name, (scheme, params) in fixed.items():
        for f in TABLE2_HZ:
            ours[name, f] = [tracking_errors(run_fixed(scheme, params, f, s), f) for s in seeds]
    for f in TABLE2_HZ:
        ours["truth", f] = [tracking_errors(run_anf_on_truth(notch.SEED001_ANF_DESIGN, f, s), f)
                            for s in seeds]
    main_key = ("algebraic", WINDOW_S, IDENTIFICATION_STD_V)
    poedm_keys = [(estimator, window_s, IDENTIFICATION_STD_V) for estimator, window_s in
                  itertools.product(trackers, (WINDOW_S, PAPER_WINDOW_S))]
    poedm_keys.insert(2, ("algebraic", WINDOW_S, SMALL_IDENTIFICATION_STD_V))
    identifications = {}
    for key in poedm_keys:
        estimator, window_s, std_v = key
        for f in TABLE3_HZ if key == main_key else TABLE2_HZ:
            rows = [run_poedm(f, s, window_s=window_s, estimator=estimator,
                              identification_std_v=std_v) for s in seeds]
            ours[(*key, f)] = [tracking_errors(r, f) for r, _ in rows]
            identifications[(*key, f)] = [i for _, i in rows]

    print(f"\nTable 2 (%), paper / ours. POEDM: fixed schedule, t_o = {WINDOW_S:g} s, "
          "algebraic estimator")
    print(f"{'Hz':>4} | {'PPF e_m':>13} {'PPF e_rms':>13} | {'NF e_m':>13} {'NF e_rms':>13} | "
          f"{'POEDM e_m':>13} {'e_m-cl':>13} {'e_rms':>13}")
    for f in TABLE2_HZ:
        paper = PAPER_TABLE2[f]
        cells = [(paper[0], _median(e.e_m for e in ours["PPF", f])),
                 (paper[1], _median(e.e_rms for e in ours["PPF", f])),
                 (paper[2], _median(e.e_m for e in ours["NF", f])),
                 (paper[3], _median(e.e_rms for e in ours["NF", f])),
                 (paper[4], _median(e.e_m for e in ours[(*main_key, f)])),
                 (paper[5], _median(e.e_m_cl for e in ours[(*main_key, f)])),
                 (paper[6], _median(e.e_rms for e in ours[(*main_key, f)]))]
        print(f"{f:4g} | {_cell(*cells[0])} {_cell(*cells[1])} | {_cell(*cells[2])} "
              f"{_cell(*cells[3])} | {_cell(*cells[4])} {_cell(*cells[5])} {_cell(*cells[6])}")

    print("\nOurs only, e_m-cl / e_m from 2 s after the switch back / e_rms (%):")
    print(f"{'variant':42s} | " + " | ".join(f"{f:>8g} Hz     " for f in TABLE2_HZ))
    variants = [("ANF moved at the change (no ident.)", "truth")]
    variants += [(f"POEDM {est}, t_o {window_s:g} s, r2 {std_v:g} V", (est, window_s, std_v))
                 for est, window_s, std_v in poedm_keys]
    for label, key in variants:
        keys = [("truth", f) if key == "truth" else (*key, f) for f in TABLE2_HZ]
        print(f"{label:42s} | " + " | ".join(
            f"{_median(e.e_m_cl for e in ours[k]):5.1f}/"
            f"{_median(e.e_m_settled for e in ours[k]):4.1f}/"
            f"{_median(e.e_rms for e in ours[k]):5.1f}" for k in keys))
    print("\nOurs only, over all runs of a variant: the estimate the decision was taken on, "
          "tunings accepted, runs diverged, refusals")
    for label, key in variants:
        keys = [("truth", f) if key == "truth" else (*key, f) for f in TABLE2_HZ]
        runs = len(keys) * args.seeds
        diverged = sum(e.diverged for k in keys for e in ours[k])
        if key == "truth":
            print(f"  {label:42s} f1 40 (true)          diverged {diverged}/{runs}")
            continue
        found = [i for k in keys for i in identifications[k]]
        estimates = [i.estimate_hz for i in found]
        refusals = collections.Counter(_reason_kind(i.reason) for i in found if not i.accepted)
        print(f"  {label:42s} f1 {min(estimates):4.1f}-{max(estimates):4.1f} Hz  accepted "
              f"{sum(i.accepted for i in found)}/{runs}  diverged {diverged}/{runs}  "
              + "; ".join(f"{n} x {why}" for why, n in refusals.items()))

    print(f"\nTable 3 (s), paper / ours (fixed schedule, algebraic estimator, t_o = {WINDOW_S:g}"
          " s). Ours: t_c0 none (the switch is at the change), actual t_c = the closed-loop time "
          "before the switch, t_o0 = actual t_o = the window; 'identified' = first accepted "
          "estimate within 5 % of 40 Hz, from the window's start (median)")
    print(f"{'Hz':>4} | {'t_c0':>9} | {'actual t_c':>12} | {'t_o0':>12} | {'actual t_o':>12} | "
          f"identified | f1 (Hz)")
    for f in TABLE3_HZ:
        paper = PAPER_TABLE3[f]
        found = identifications[(*main_key, f)]
        print(f"{f:4g} | {paper[0]:3g} /   - | {paper[1]:5.2f} /{CHANGE_S:5.2f} | "
              f"{paper[2]:5.2f} /{WINDOW_S:5.2f} | {paper[3]:5.2f} /{WINDOW_S:5.2f} | "
              f"{_median(i.identified_s for i in found):10.3f} | "
              f"{_median(i.estimate_hz for i in found):.2f}")

    print("\nPOEDM (ours) against PPF (ours):")
    for metric in ("e_m", "e_rms"):
        worse = [f for f in TABLE2_HZ
                 if _median(getattr(e, metric) for e in ours[(*main_key, f)])
                 > _median(getattr(e, metric) for e in ours["PPF", f])]
        print(f"  POEDM's {metric} is above PPF's at "
              f"{', '.join(f'{f:g}' for f in worse) or 'no'} Hz")
    for label, attribute in (("e_m-cl", "e_m_cl"), ("e_m from 2 s after the switch back",
                                                     "e_m_settled")):
        worse = [f for f in TABLE2_HZ if _median(getattr(e, attribute)
                                                 for e in ours[(*main_key, f)])
                 > _median(e.e_m for e in ours["PPF", f])]
        print(f"  POEDM's {label} is above PPF's e_m at "
              f"{', '.join(f'{f:g}' for f in worse) or 'no'} Hz")
    print(f"\n{time.time() - started:.0f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
