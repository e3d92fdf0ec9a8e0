#!/usr/bin/env python3
"""Seed 001, Tables 2 and 3 and Figs. 11-12, with Algorithm 1 deciding: PI with PPF, PI with a
fixed notch (NF) and PI with POEDM (the adaptive notch), the paper beside ours.

Usage: ``scripts/reproduce_seed001_table2.py [--seeds 3] [--search]``.

Every run goes through ``nanopos_bringup.pipeline.run_pipeline``: the graph of one axis in one
process with the nodes' lockstep semantics (the rig's ``SampleLoop``, the estimator node's
``BlockEstimator``, the controller node's ``Retuner``, the supervisor node's ``Poedm``).
``tests/graph/test_poedm_graph.py`` shows that the lockstep graph of ``poedm.yaml`` records the
same samples, modes and tunings as this pipeline, so the modes and notch centres below are the
graph's own decisions: the POEDM supervisor leaves closed loop when its observer ``L_c`` says
so, ends the identification when ``L_o`` says so (and ``t_o0`` has passed), and the controller
re-centres the notch from the identification's estimates only.

Set-up (Sec. 5.2, Fig. 7b): the unit-gain stage of eq. 1 (``config/plants/seed001_stage``,
``zeta = 0.01``), 56 Hz changing to 40 Hz at 6 s (a ``set_mode`` event: ``omega_n`` and
``sigma`` move together, the gain stays 1), 10 kHz, 20 s, white sensor noise of variance 1e-6 V**2
(``sigma_n**2`` of Sec. 5.2), ideal +-10 V converters, blocks of 10 ms. References: triangles of
1 V amplitude (2 V peak to peak) at 1, 2, 5, 10, 30 Hz (and 3 Hz, Table 3), starting at 0 and
rising. The laws are the ``ppf``, ``notch`` and ``anf`` kernels, tuned with ``tune_for:
seed001_stage`` (``ppf.SEED001_DESIGN``, ``notch.SEED001_NF_DESIGN``,
``notch.SEED001_ANF_DESIGN``, chosen by ``--search``, below).

* PI + PPF and PI + NF: filter at 56 Hz all run (Sec. 5.2: "the frequency of PPF and NF is
  defined as 56 Hz").
* PI + POEDM: the ANF at 56 Hz; estimator ``delta_rls`` (``docs/rls.md``: the paper's VFF-RLS
  on eq. 12 cannot identify at this noise, ``scripts/reproduce_seed001_poedm_causes.py``
  measures it here too); controller ``anf`` with ``retune_from_mode: identification`` and a
  10 Hz floor; supervisor ``error_growth`` (limit 3, ``docs/poedm.md``), min_estimates 3 within
  2 %. Three supervisor settings:

  - ``paper``: Table 3's ``t_c0`` and ``t_o0`` per frequency (2 s / 50 ms; 3 s at 10 and 30 Hz;
    100 ms at 30 Hz), ``r2`` of 1 V (Sec. 5.1's level; Table 2's is not printed);
  - ``default``: the supervisor's defaults ``t_c0`` 0.5 s, ``t_o0`` 1 s, ``r2`` 1 V;
  - ``ours``: the paper's ``t_c0``/``t_o0`` with ``r2`` of 0.1 V, 100 times the sensor noise
    (a 40 dB identification SNR, where ``delta_rls`` settles within 21 ms: ``docs/rls.md``),
    Sec. 4 item 3's "according to the degree of disturbance" read as a rule. It is the best
    the method allows here without tuning to the table
    (``scripts/reproduce_seed001_poedm_causes.py``).

  The observer's EWMA weight is per block; every variant uses the weight that gives poedm.yaml's
  memory (0.05 per 1 ms block, 19.5 ms) at 10 ms blocks (``poedm.observer_weight_for``: 0.40).
* ANF moved at the change: the notch set to the true 40 Hz in the block of the change, no
  identification (``pipeline.run_truth_tuned``): what POEDM could reach with a perfect,
  instantaneous identification and no mode switch.

Metrics, eqs. 14-16 (readings):
* ``k*`` (eq. 16) minimises the largest ``|y(t) - r(t - k T_s)|`` over the whole record, for
  ``k`` in ``[0, period / T_s]``; ``r`` is 0 before the start. It is searched on a grid of
  1/400 of the period, then sample by sample around the best grid point.
* ``e_m`` (eq. 14) and ``e_rms`` (eq. 15) use that ``k*`` over the whole 20 s record (the
  ``[0, T]`` of eqs. 14-15 read as the record, as in eq. 16), divided by the peak-to-peak
  reference, in %.
* ``e_m-cl``: eqs. 14 and 16 over the samples run in closed loop only (Sec. 5.2: "e_m is
  replaced by e_m-cl"), with its own ``k*``: the whole record's is set by the open-loop phase.
  It includes the ringing before the supervisor leaves closed loop and after it returns.
* ``e_m settled``: eqs. 14 and 16 from 2 s after the last switch back; a run has *diverged*
  when ``y`` spans more than 1.5 times the reference over the last 5 s.
Cells are medians over ``--seeds`` noise seeds (sensor noise and ``r2``).

Table 3: ``actual t_c`` is the time (from the start) at which the supervisor left closed loop
(the paper's 6.08-6.68 s are 0.08-0.68 s after the change), ``actual t_o`` how long the
identification lasted, as decided by the supervisor.

Figures (``runs/reproduce_seed001_table2/``, seed 0): ``fig11_1hz.png`` (r and y of each law at
1 Hz), ``fig12_tracking_error.png`` (eq. 17 per frequency with the POEDM mode trace) and
``fig12_switch.png`` (the same around the switch).

PI gains (``--search``): for each law, the gains and the filter's own design values that
minimise the geometric mean of ``e_rms`` over the five Table 2 frequencies on this experiment
(seed 0), among the candidates of a grid whose predicted loop passes the rig's stability check
(``stability.check_plant_loop``, modulus margin >= 0.1) on every stage the law must run on: the
56 Hz and the 40 Hz stage for PPF and NF, which are not retuned (PPF also on the 40 Hz stage
with its gain 10 % high: the ``ppf`` rule sets ``gamma`` from the estimated gain); for the ANF,
which is, each stage with the notch on it and 5 % below and above it (the estimate's error). The
ANF design is scored with the notch moved at the change, without identification. ``--search``
reruns that search (about 7 minutes); the modules keep its result. The paper only says that the
PI "is adjusted to achieve the optimal parameters".

About 95 s of CPU with 3 seeds (plus a one-off compile); longer on a loaded machine.
"""
from __future__ import annotations

import argparse
import dataclasses
import itertools
import math
import pathlib
import statistics
import time

from bootstrap import ROOT  # noqa: E402,F401  (puts src/ packages on sys.path)

# isort: split

import numpy as np  # noqa: E402

from nanopos_bringup.pipeline import (  # noqa: E402
    PipelineRun,
    run_pipeline,
    run_stale,
    run_truth_tuned,
)
from nanopos_bringup.scenario import Scenario, scenario_from_mapping  # noqa: E402
from nanopos_common.jit import jit  # noqa: E402
from nanopos_controller import notch, ppf  # noqa: E402
from nanopos_controller.poedm import PoedmSettings, observer_weight_for  # noqa: E402
from nanopos_controller.stability import check_plant_loop  # noqa: E402
from nanopos_plant.daq import Converter, DaqChain  # noqa: E402
from nanopos_plant.modal import ModalPlant  # noqa: E402
from nanopos_plant.payload import SetModeEvent  # noqa: E402
from nanopos_plant.reference import Triangle  # noqa: E402
from nanopos_rig.sample_loop import SampleLoop  # noqa: E402

SAMPLE_RATE_HZ = 10000.0
SAMPLE_TIME_S = 1.0 / SAMPLE_RATE_HZ
ZETA = 0.01
BEFORE_HZ, AFTER_HZ = 56.0, 40.0
CHANGE_S = 6.0
DURATION_S = 20.0
NOISE_STD_V = 1e-3            # sigma_n**2 = 1e-6, Sec. 5.2
AMPLITUDE_V = 1.0
BLOCK_SIZE = 100              # 10 ms
OBSERVER_MEMORY_S = 0.0195    # poedm.yaml's L_c memory: weight 0.05 per 1 ms block
CENTRE_TOLERANCE = 0.05       # the ANF design must keep its margin with the notch 5 % off
GAIN_TOLERANCE = 0.1          # and PPF (gamma from the estimated gain) with the gain 10 % high
LAST_S = 5.0                  # divergence is judged on the last 5 s
SETTLED_S = 2.0               # e_m "settled": from 2 s after the switch back
TABLE2_HZ = (1.0, 2.0, 5.0, 10.0, 30.0)
TABLE3_HZ = (1.0, 2.0, 3.0, 5.0, 10.0, 30.0)
SHIFT_GRID = 400
OUT_DIR = ROOT / "runs" / "reproduce_seed001_table2"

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

DAQ = DaqChain(dac=Converter(0, -10.0, 10.0), adc=Converter(0, -10.0, 10.0),
               sensor_noise_std_v=NOISE_STD_V)


# --- the scenario -------------------------------------------------------------------------
@dataclasses.dataclass(frozen=True)
class PoedmVariant:
    """Supervisor and estimator settings of one POEDM column. ``None`` for ``t_c0``/``t_o0``:
    the paper's Table 3 value at the reference frequency."""

    label: str
    min_closed_loop_s: float | None
    min_identification_s: float | None
    identification_std_v: float
    estimator: str = "delta_rls"
    estimator_settings: tuple = ()
    error_growth_limit: float = 3.0
    observer_memory_s: float = OBSERVER_MEMORY_S
    block_size: int = BLOCK_SIZE

    def supervisor(self, frequency_hz: float) -> dict:
        paper = PAPER_TABLE3.get(frequency_hz, PAPER_TABLE3[1.0])
        t_c0 = paper[0] if self.min_closed_loop_s is None else self.min_closed_loop_s
        t_o0 = paper[2] if self.min_identification_s is None else self.min_identification_s
        weight = observer_weight_for(self.block_size * SAMPLE_TIME_S, self.observer_memory_s)
        return {"closed_loop_observer": "error_growth",
                "error_growth_limit": self.error_growth_limit,
                "observer_weight": weight, "min_closed_loop_s": float(t_c0),
                "min_identification_s": float(t_o0),
                "identification_std_v": self.identification_std_v,
                "min_estimates": 3, "estimate_tolerance": 0.02}


_DEFAULTS = PoedmSettings()
VARIANTS = {
    "paper": PoedmVariant("paper's t_c0/t_o0, r2 1 V", None, None, 1.0),
    "default": PoedmVariant(f"defaults t_c0 {_DEFAULTS.min_closed_loop_s:g} s, t_o0 "
                            f"{_DEFAULTS.min_identification_s:g} s, r2 1 V",
                            _DEFAULTS.min_closed_loop_s, _DEFAULTS.min_identification_s, 1.0),
    "ours": PoedmVariant("paper's t_c0/t_o0, r2 0.1 V (40 dB)", None, None, 0.1),
}


def table2_mapping(law: str, frequency_hz: float, seed: int,
                   variant: PoedmVariant = VARIANTS["paper"]) -> dict:
    """The scenario of one Table 2 run as a mapping (``config/scenarios`` form)."""
    omega = 2.0 * math.pi * AFTER_HZ
    axis = {"rig": {"plant": "seed001_stage", "sample_rate_hz": SAMPLE_RATE_HZ,
                    "block_size": variant.block_size,
                    "daq": {"dac_bits": 0, "adc_bits": 0, "dac_min_v": -10.0, "dac_max_v": 10.0,
                            "adc_min_v": -10.0, "adc_max_v": 10.0,
                            "sensor_noise_std_v": NOISE_STD_V},
                    "reference": {"kind": "triangle", "amplitude_v": AMPLITUDE_V,
                                  "frequency_hz": frequency_hz},
                    "events": [{"time_s": CHANGE_S, "kind": "set_mode", "mode": 1,
                                "omega_n_rad_s": omega, "sigma": omega}],
                    "scheme": law, "tuning": {"tune_for": "seed001_stage"}}}
    if law == "anf":
        axis["estimator"] = {"method": variant.estimator,
                             "settings": dict(variant.estimator_settings)}
        axis["controller"] = {"scheme": "anf", "retune_from_mode": "identification",
                              "min_frequency_hz": 10.0}
        axis["supervisor"] = variant.supervisor(frequency_hz)
    return {"description": f"seed 001 Table 2: {law} at {frequency_hz:g} Hz",
            "duration_s": DURATION_S, "seed": seed, "pacing": "lockstep", "record": False,
            "axes": {"x": axis}}


def table2_scenario(law: str, frequency_hz: float, seed: int,
                    variant: PoedmVariant = VARIANTS["paper"]) -> Scenario:
    return scenario_from_mapping(table2_mapping(law, frequency_hz, seed, variant),
                                 f"seed001_table2_{law}")


# --- runs ---------------------------------------------------------------------------------
@dataclasses.dataclass(frozen=True)
class Record:
    reference_v: np.ndarray
    sensor_v: np.ndarray
    closed_loop: np.ndarray       # per sample: run in closed loop


@dataclasses.dataclass(frozen=True)
class Switch:
    time_s: float                 # simulation time from which the new mode runs
    mode: int
    reason: str


@dataclasses.dataclass(frozen=True)
class Table2Run:
    record: Record
    actuator_v: np.ndarray
    switches: tuple[Switch, ...]
    notch_hz: tuple[tuple[float, float], ...]    # (time_s, centre) of each accepted tuning
    block_size: int

    @property
    def identifications(self) -> list[tuple[float, float]]:
        """``(start_s, stop_s)`` of each identification (``stop_s`` NaN if never closed)."""
        spans, start = [], None
        for s in self.switches:
            if s.mode == 1 and start is None:
                start = s.time_s
            elif s.mode == 0 and start is not None:
                spans.append((start, s.time_s))
                start = None
        if start is not None:
            spans.append((start, math.nan))
        return spans


def _record(run: PipelineRun, block_size: int) -> Record:
    n = run.sensor_v.size
    if run.answers:
        modes = np.repeat([a.mode for a in run.answers], block_size)[:n]
    else:
        modes = np.zeros(n, int)
    return Record(run.reference, run.sensor_v, modes == 0)


def run_table2(law: str, frequency_hz: float, seed: int,
               variant: PoedmVariant = VARIANTS["paper"]) -> Table2Run:
    """One Table 2 run through the pipeline (``law``: ppf, notch, anf = POEDM, or truth = the
    ANF moved at the change)."""
    if law == "truth":
        run = run_truth_tuned(table2_scenario("anf", frequency_hz, seed, variant), "/x", "anf")
    elif law == "anf":
        run = run_pipeline(table2_scenario("anf", frequency_hz, seed, variant), "/x")
    else:
        run = run_stale(table2_scenario(law, frequency_hz, seed, variant), "/x")
    block_s = variant.block_size * SAMPLE_TIME_S
    switches = tuple(Switch((block + 1) * block_s, d.mode, d.reason) for block, d in run.modes
                     if d.reason)
    notch_hz = tuple(((block + 1) * block_s, d.values[2] / (2.0 * math.pi))
                     for block, d in run.tunings if d.accepted)
    return Table2Run(_record(run, variant.block_size), run.actuator_v, switches, notch_hz,
                     variant.block_size)


# --- eqs. 14-16 ---------------------------------------------------------------------------
@dataclasses.dataclass(frozen=True)
class TrackingErrors:
    shift: int          # k* of eq. 16, samples
    e_m: float          # eq. 14, %
    e_m_cl: float       # eqs. 14 and 16 over the closed-loop samples, %
    e_rms: float        # eq. 15, %
    e_m_settled: float  # eqs. 14 and 16 from SETTLED_S after the last switch back, %
    diverged: bool      # y spans more than 1.5 times the reference over the last LAST_S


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


def eq14(record: Record, period_samples: int, where: np.ndarray) -> tuple[int, float]:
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


def shifted_reference(record: Record, shift: int) -> np.ndarray:
    """``r(t - k* T_s)``, 0 before the start."""
    return np.concatenate([np.zeros(shift), record.reference_v[:record.reference_v.size - shift]])


def _settled(record: Record) -> np.ndarray:
    """The samples from ``SETTLED_S`` after the start of the last closed-loop run (after the
    start for a law never switched)."""
    n = record.sensor_v.size
    back = 0 if record.closed_loop.all() else n - int(np.argmin(record.closed_loop[::-1]))
    return np.arange(n) >= back + int(round(SETTLED_S / SAMPLE_TIME_S))


def settled_shift(record: Record, frequency_hz: float) -> int:
    """``k*`` (eq. 16) over the settled closed loop: the shift Fig. 12 plots eq. 17 with."""
    period = int(round(1.0 / (frequency_hz * SAMPLE_TIME_S)))
    return eq14(record, period, _settled(record))[0]


def tracking_errors(record: Record, frequency_hz: float) -> TrackingErrors:
    """Eqs. 14-16 of one record (readings in the module docstring)."""
    period = int(round(1.0 / (frequency_hz * SAMPLE_TIME_S)))
    n = record.sensor_v.size
    span = float(np.ptp(record.reference_v))
    shift, largest = eq14(record, period, np.ones(n, bool))
    rms = float(np.sqrt(np.mean((record.sensor_v - shifted_reference(record, shift)) ** 2)))
    _, largest_cl = eq14(record, period, record.closed_loop)
    settled = _settled(record)
    largest_settled = eq14(record, period, settled)[1] if settled.any() else math.nan
    late = slice(n - int(round(LAST_S / SAMPLE_TIME_S)), n)
    return TrackingErrors(shift, 100.0 * largest / span, 100.0 * largest_cl / span,
                          100.0 * rms / span, 100.0 * largest_settled / span,
                          float(np.ptp(record.sensor_v[late])) > 1.5 * span)


# --- the design search (--search) -----------------------------------------------------------
def seed001_plant(frequency_hz: float = BEFORE_HZ, static_gain: float = 1.0) -> ModalPlant:
    """Eq. 1: ``omega**2 / (s**2 + 2 zeta omega s + omega**2)`` (``sigma = omega``), or with
    another static gain ``sigma**2 / omega**2``."""
    omega = 2.0 * math.pi * frequency_hz
    return ModalPlant.from_arrays([omega], [ZETA], [math.sqrt(static_gain) * omega])


def ppf_tuning(design: ppf.PpfDesign = ppf.SEED001_DESIGN) -> np.ndarray:
    omega = 2.0 * math.pi * BEFORE_HZ
    return design.params(omega, omega, sample_time_s=SAMPLE_TIME_S)


def notch_tuning(design: notch.NotchDesign, centre_hz: float = BEFORE_HZ) -> np.ndarray:
    return design.params(centre_hz, sample_time_s=SAMPLE_TIME_S)


def _search_record(scheme: str, params: np.ndarray, frequency_hz: float,
                   moved: np.ndarray | None = None) -> Record:
    """A candidate design kept as tuned (or, ``moved``, retuned at the change), seed 0: the
    rig's sample loop alone, nothing to decide."""
    omega = 2.0 * math.pi * AFTER_HZ
    loop = SampleLoop(seed001_plant(), DAQ, SAMPLE_TIME_S, Triangle(AMPLITUDE_V, frequency_hz),
                      events=[SetModeEvent(CHANGE_S, 1, omega_n_rad_s=omega, sigma=omega)],
                      seed=0, scheme=scheme, tuning=params)
    blocks = []
    for index in range(int(round(DURATION_S / (BLOCK_SIZE * SAMPLE_TIME_S)))):
        if moved is not None and index == int(round(CHANGE_S / (BLOCK_SIZE * SAMPLE_TIME_S))):
            loop.request_tuning(scheme, moved)
        blocks.append(loop.run_block(BLOCK_SIZE))
    sensor = np.concatenate([b.sensor_v for b in blocks])
    return Record(np.concatenate([b.reference for b in blocks]), sensor,
                  np.ones(sensor.size, bool))


def _passes(scheme: str, params: np.ndarray, stage_hz: float,
            static_gain: float = 1.0) -> tuple[bool, float]:
    verdict = check_plant_loop(scheme, params, seed001_plant(stage_hz, static_gain), DaqChain(),
                               sample_time_s=SAMPLE_TIME_S)
    return verdict.stable, verdict.modulus_margin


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
                lambda d: lambda f: _search_record("anf", notch_tuning(d), f,
                                                   notch_tuning(d, AFTER_HZ))),
        "NF": (notch_grid, notch.SEED001_NF_DESIGN,
               lambda d: [("notch", notch_tuning(d), BEFORE_HZ),
                          ("notch", notch_tuning(d), AFTER_HZ)],
               lambda d: lambda f: _search_record("notch", notch_tuning(d), f)),
        "PPF": (ppf_grid, ppf.SEED001_DESIGN,
                lambda d: [("ppf", ppf_tuning(d), BEFORE_HZ), ("ppf", ppf_tuning(d), AFTER_HZ),
                           ("ppf", ppf_tuning(d), AFTER_HZ, 1.0 + GAIN_TOLERANCE)],
                lambda d: lambda f: _search_record("ppf", ppf_tuning(d), f)),
    }
    for name, (grid, kept, checks, runs) in cases.items():
        started = time.time()
        scored = []
        for design in grid:
            margins = [_passes(*check) for check in checks(design)]
            if all(stable and margin >= 0.1 for stable, margin in margins):
                run = runs(design)
                values = [tracking_errors(run(f), f).e_rms for f in TABLE2_HZ]
                score = math.exp(statistics.fmean(math.log(v) for v in values))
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
def median(values) -> float:
    values = [v for v in values if not math.isnan(v)]
    return float(statistics.median(values)) if values else math.nan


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


def run_all(seeds, frequencies=TABLE3_HZ, variants=tuple(VARIANTS), progress=True):
    """``{(law or variant, f): [Table2Run per seed]}``: PPF, NF, the ANF moved at the change
    and each POEDM variant at Table 3's frequencies (``default`` at Table 2's only)."""
    runs = {}
    jobs = [(law, None) for law in ("ppf", "notch", "truth")] + [("anf", v) for v in variants]
    for law, variant in jobs:
        started = time.time()
        for f in frequencies:
            if f not in TABLE2_HZ and variant == "default":
                continue
            key = (variant or law, f)
            runs[key] = [run_table2(law, f, s, VARIANTS[variant or "paper"]) for s in seeds]
        if progress:
            print(f"  ran {variant or law} ({time.time() - started:.0f} s)", flush=True)
    return runs


WHY = {
    ("ppf", "e_m"): "ours 2-10x lower: tuned for this experiment (--search); gamma G(0) 0.9 "
                    "lifts the loop's static gain tenfold and damps the mode (zeta 0.76-0.84, "
                    "reproduce_seed001_fig9.py); the paper's PPF is within 5-10 % of its NF, "
                    "as slow as a notch loop (PPF with NF's PI: 4.0 / 19.6 / 82.6 % at "
                    "1 / 5 / 10 Hz, reproduce_seed001_poedm_causes.py)",
    ("notch", "e_m"): "reproduced: the only fixed notch stable after the change is a slow "
                      "integral (k_i 20)",
    ("paper", "e_m"): "the ANF at 56 Hz is unstable on the 40 Hz stage (zeta -0.07) until the "
                      "supervisor switches, r2 rings the mode in open loop, and the notch "
                      "leaves it at zeta 0.014 (reproduce_seed001_fig9.py): e_m = e_m-cl = "
                      "that ringing; the switch back is bumpless (notch.resume)",
    ("paper", "e_m_cl"): "our reading keeps the closed-loop samples around the switch; the "
                         "paper's values sit near our e_m settled",
    ("paper", "e_rms"): "0.7-2.5x the paper's at 1-10 Hz",
    ("default", "e_m"): "1 s of r2 at 1 V rings the mode up",
    ("ours", "e_m"): "r2 0.1 V: less ringing",
    ("ours", "e_rms"): "0.6-1.0x the paper's at 1-10 Hz",
    ("truth", "e_m"): "POEDM's ceiling: perfect identification, no switch; already above "
                      "our PPF at 1-10 Hz",
}


def print_tables(runs, seeds) -> dict:
    errors = {key: [tracking_errors(r.record, key[1]) for r in rs] for key, rs in runs.items()}

    def cell(key, attribute):
        return median(getattr(e, attribute) for e in errors[key])

    print("\nTable 2 (%): paper | ours | why   (ours: median of "
          f"{len(seeds)} seeds; POEDM decided by Algorithm 1; why: on the first row of each)")
    print(f"{'Hz':>4} {'law':28s} {'quantity':11s} {'paper':>7} {'ours':>7}   why")
    for f in TABLE2_HZ:
        paper = PAPER_TABLE2[f]
        rows = [("PPF", "ppf", "e_m", paper[0]), ("PPF", "ppf", "e_rms", paper[1]),
                ("NF", "notch", "e_m", paper[2]), ("NF", "notch", "e_rms", paper[3])]
        for name in VARIANTS:
            rows += [(f"POEDM {name}", name, "e_m", paper[4]),
                     (f"POEDM {name}", name, "e_m_cl", paper[5]),
                     (f"POEDM {name}", name, "e_rms", paper[6]),
                     (f"POEDM {name}", name, "e_m_settled", math.nan)]
        rows += [("ANF moved at the change", "truth", "e_m", math.nan)]
        rows = [(*row, WHY.get(row[1:3], "") if f == TABLE2_HZ[0] else "") for row in rows]
        for label, key, attribute, paper_value, why in rows:
            quantity = attribute.replace("e_m_cl", "e_m-cl").replace("_settled", " settled")
            paper_text = "-" if math.isnan(paper_value) else f"{paper_value:7.1f}"
            print(f"{f:4g} {label:28s} {quantity:11s} {paper_text:>7} "
                  f"{cell((key, f), attribute):7.1f}   {why}")
        print()
    print("POEDM variants: " + "; ".join(f"{k} = {v.label}" for k, v in VARIANTS.items()))

    print("\nWho wins (ours, medians): e_m of each law, POEDM's e_m-cl and settled e_m")
    print(f"{'Hz':>4} | {'PPF':>6} {'NF':>6} {'ANF@truth':>9} | " +
          " | ".join(f"{name:>7} cl/settled" for name in VARIANTS))
    for f in TABLE2_HZ:
        print(f"{f:4g} | {cell(('ppf', f), 'e_m'):6.1f} {cell(('notch', f), 'e_m'):6.1f} "
              f"{cell(('truth', f), 'e_m'):9.1f} | " +
              " | ".join(f"{cell((name, f), 'e_m_cl'):7.1f} / {cell((name, f), 'e_m_settled'):5.1f}"
                         for name in VARIANTS))

    print("\nTable 3 (s): paper | ours | why   (POEDM as decided by the supervisor; ours: median, "
          "and the range over the seeds)")
    print(f"{'Hz':>4} {'variant':8s} | {'t_c0':>9} | {'actual t_c':>20} | {'t_o0':>11} | "
          f"{'actual t_o':>20} | {'notch (Hz)':>10} | identifications")
    for f in TABLE3_HZ:
        paper = PAPER_TABLE3[f]
        for name, variant in VARIANTS.items():
            if (name, f) not in runs:
                continue
            rs = runs[name, f]
            spans = [r.identifications for r in rs]
            t_c = [s[0][0] if s else math.nan for s in spans]
            t_o = [s[0][1] - s[0][0] if s else math.nan for s in spans]
            centre = [r.notch_hz[-1][1] if r.notch_hz else math.nan for r in rs]
            settings = variant.supervisor(f)
            count = sorted({len(s) for s in spans})
            print(f"{f:4g} {name:8s} | {paper[0]:3g} /{settings['min_closed_loop_s']:4g} | "
                  f"{paper[1]:5.2f} /{median(t_c):5.2f} ({min(t_c):.2f}-{max(t_c):.2f}) | "
                  f"{paper[2]:4.2f} /{settings['min_identification_s']:4.2f} | "
                  f"{paper[3]:5.2f} /{median(t_o):5.2f} ({min(t_o):.2f}-{max(t_o):.2f}) | "
                  f"{median(centre):10.2f} | {'/'.join(map(str, count))}")
    after = [span[0][0] - CHANGE_S for rs in runs.values() for r in rs
             for span in [r.identifications] if span]
    print(f"why: t_c: the supervisor leaves closed loop once EWMA|e| has grown 3-fold, "
          f"{min(after):.2f}-{max(after):.2f} s after the change (the paper's 0.08-0.68 s); t_o: "
          "delta_rls gives 3 agreeing estimates within about 30 ms, so t_o0 plus the block that "
          "ends it sets it (the paper: t_o0 itself below 30 Hz)")
    diverged = {key: sum(e.diverged for e in es) for key, es in errors.items()}
    bad = {key: n for key, n in diverged.items() if n}
    print(f"\nruns diverged (y spans > 1.5 x the reference over the last {LAST_S:g} s): "
          f"{bad or 'none'}")
    return errors


# --- Figs. 11-12 --------------------------------------------------------------------------
def plot_figures(runs, errors) -> list[pathlib.Path]:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    OUT_DIR.mkdir(parents=True, exist_ok=True)
    laws = (("ppf", "PI + PPF", "tab:blue"), ("notch", "PI + NF", "tab:orange"),
            ("paper", "PI + POEDM (paper's t_o0, r2 1 V)", "tab:green"),
            ("ours", "PI + POEDM (r2 0.1 V)", "tab:red"))
    paths = []
    # Fig. 11: 1 Hz, r and y of each law
    fig, axes = plt.subplots(len(laws), 1, figsize=(10, 8.5), sharex=True)
    for ax, (key, label, color) in zip(axes, laws):
        run = runs[key, 1.0][0]
        t = np.arange(run.record.sensor_v.size) * SAMPLE_TIME_S
        ax.plot(t, run.record.reference_v, color="0.6", lw=0.8, label="r")
        ax.plot(t, run.record.sensor_v, color=color, lw=0.6, label="y")
        ax.axvline(CHANGE_S, color="tab:purple", ls="--", lw=0.8)
        ax.set_ylabel("V")
        ax.set_ylim(-3.0, 3.0)
        ax.set_title(f"{label}: e_m {errors[key, 1.0][0].e_m:.1f} %", fontsize=9)
        ax.grid(alpha=0.3)
    axes[0].legend(loc="upper right", fontsize=8)
    axes[-1].set_xlabel("time (s); dashed: the resonance moves 56 -> 40 Hz")
    fig.suptitle("Seed 001 Fig. 11 (ours): 1 Hz triangle, seed 0", fontsize=10)
    fig.tight_layout()
    paths.append(OUT_DIR / "fig11_1hz.png")
    fig.savefig(paths[-1], dpi=100)
    plt.close(fig)
    # Fig. 12: tracking error (eq. 17) per frequency, and the POEDM mode
    for name, window in (("fig12_tracking_error.png", (0.0, DURATION_S)),
                         ("fig12_switch.png", (CHANGE_S - 0.2, CHANGE_S + 2.0))):
        fig, axes = plt.subplots(len(TABLE3_HZ), 1, figsize=(10, 12), sharex=True)
        for ax, f in zip(axes, TABLE3_HZ):
            for key, label, color in laws:
                if (key, f) not in runs:
                    continue
                run = runs[key, f][0]
                shift = settled_shift(run.record, f)
                t = np.arange(run.record.sensor_v.size) * SAMPLE_TIME_S
                error = run.record.sensor_v - shifted_reference(run.record, shift)
                ax.plot(t, error, color=color, lw=0.5, label=label)
            twin = ax.twinx()
            for key, color in (("paper", "tab:green"), ("ours", "tab:red")):
                if (key, f) in runs:
                    run = runs[key, f][0]
                    t = np.arange(run.record.sensor_v.size) * SAMPLE_TIME_S
                    twin.plot(t, ~run.record.closed_loop, color=color, ls=":", lw=1.0)
            twin.set_ylim(-0.1, 4.0)
            twin.set_yticks([0, 1], ["closed", "open"], fontsize=7)
            ax.set_ylim(-1.2, 1.2)
            ax.set_ylabel("V")
            ax.set_title(f"{f:g} Hz", fontsize=9, loc="left")
            ax.grid(alpha=0.3)
            ax.set_xlim(*window)
        axes[-1].set_xlabel("time (s)")
        handles, labels = axes[0].get_legend_handles_labels()
        fig.legend(handles, labels, loc="lower center", ncol=4, fontsize=8)
        fig.suptitle("Seed 001 Fig. 12 (ours): tracking error y(t) - r(t - k* T_s) (eq. 17, k* "
                     "of the settled closed loop); dotted: POEDM mode (right axis), seed 0",
                     fontsize=10)
        fig.tight_layout(rect=(0, 0.04, 1, 0.97))
        paths.append(OUT_DIR / name)
        fig.savefig(paths[-1], dpi=90)
        plt.close(fig)
    return paths


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--seeds", type=int, default=3, help="noise seeds per cell (default 3)")
    parser.add_argument("--search", action="store_true",
                        help="rerun the design search (about 7 minutes) instead of the tables")
    parser.add_argument("--no-plots", action="store_true", help="skip the PNGs")
    args = parser.parse_args()
    if args.search:
        search_designs()
        return 0
    started = time.time()
    seeds = range(args.seeds)
    print("Seed 001, Tables 2-3 with Algorithm 1 deciding: unit-gain stage, zeta 0.01, "
          f"56 -> 40 Hz at {CHANGE_S:g} s, 10 kHz, {DURATION_S:g} s, sensor noise "
          f"{NOISE_STD_V:g} V, 1 V triangles, 10 ms blocks; runs through "
          "nanopos_bringup.pipeline (the graph's lockstep semantics)")
    print("PI gains (chosen by --search, see the module docstring):")
    print("\n".join(_design_lines()))
    runs = run_all(seeds)
    errors = print_tables(runs, seeds)
    if not args.no_plots:
        for path in plot_figures(runs, errors):
            print(f"wrote {path.relative_to(ROOT)}")
    print(f"\n{time.time() - started:.0f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
