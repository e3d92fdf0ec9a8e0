#!/usr/bin/env python3
"""The piezo stage as the linear estimators, the retuning rules and the stability check see it.

Usage: ``scripts/reproduce_piezo_estimators.py [--seeds 5] [--out DIR] [--no-plot]``.

Set-up. The 4-mode seed 000 X axis (Table I) at 30 kHz in open loop, ideal converters, white
sensor noise, without and with the piezo front end (a 12 % Prandtl-Ishlinskii loop over a
10 V stroke, 2 % creep per decade; docs/stage_nonlinear.md). Errors are relative to Table I's
first mode, which the front end keeps at full stroke: what an estimator should find there.

* ``algebraic``: seed 000's Table II step experiment (``reproduce_seed000_table2.py``): a step
  from rest at 60 dB SNR (RMS of the noiseless sensor over the first 50 ms over the noise's
  standard deviation), default settings, the estimates accepted in the first 50 ms; the
  paper's 0.2 V and a 5 V step.
* ``delta_rls``: the delta-RLS tracker on a Gaussian noise drive (``identification_std_v``) at
  40 dB (RMS of the noiseless sensor over the record), prefilter 1 kHz (the seed 000 X axis
  setting of docs/rls.md), 1 s; errors over the estimates accepted from 0.5 s on.

Cells: mean (and standard deviation) of the signed error in % over the seeds' estimates;
``first`` the median time to the first accepted estimate, ``op`` the mean operation time
(the algebraic window; the tracker's check window). ``g`` is the hysteresis's best linear
gain for the drive around the first mode (``front_gain``: ``H(A)/A`` for a step of ``A``),
``lag`` its phase lag in degrees, and ``pred`` the sigma error it predicts,
``sqrt(|g|) (1 + linear row's error) - 1``.

Then each row's median estimate goes through ``retune.decide`` (IRC with integral tracking;
PI² behind filters at the Sec. 4.4 optimum for Table I, 771.7 Hz), and each tuning it gives
through ``stability.check_plant_loop`` on the true 4-mode stage at the hysteresis's local
slopes: ``w_0`` right after a reversal (every play stuck), 1 (Table I: the linear stage) and
``W_n`` at the end of a full-stroke branch (every play moving). Last, the rig runs the
tunings in closed loop on the linear stage, the piezo stage and the piezo stage with the
hysteresis compensator on (``hysteresis_feedforward``; 1 Hz, 2.5 V triangle, 16-bit
converters): largest ``|r - y|`` from 0.2 s on, the RMS of its part above 100 Hz (the loop's
own ringing) and the share of samples with the DAC at its limit. Prints the tables and
writes ``piezo_estimators.png`` (under ``runs/reproduce_piezo_estimators/`` unless ``--out``).
About 20 s.
"""
from __future__ import annotations

import argparse
import dataclasses
import math
import pathlib
import sys

from bootstrap import runs_dir  # noqa: E402  (puts src/ packages on sys.path)

# isort: split

import matplotlib  # noqa: E402

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import scipy.signal  # noqa: E402

from nanopos_controller.pi2_law import pi2_loop_for  # noqa: E402
from nanopos_controller.retune import Decision, RigContext, decide  # noqa: E402
from nanopos_controller.stability import check_plant_loop  # noqa: E402
from nanopos_estimator.methods import make_estimator  # noqa: E402
from nanopos_estimator.rls import track_resonance  # noqa: E402
from nanopos_plant.creep import Creep  # noqa: E402
from nanopos_plant.daq import Converter, DaqChain  # noqa: E402
from nanopos_plant.hysteresis import Hysteresis, run_play_operator  # noqa: E402
from nanopos_plant.modal import ModalPlant  # noqa: E402
from nanopos_plant.presets import load_plant  # noqa: E402
from nanopos_plant.reference import Constant, Reference, Step, Triangle  # noqa: E402
from nanopos_rig.sample_loop import SampleLoop  # noqa: E402

SAMPLE_TIME_S = 1.0 / 30e3
STAGE = load_plant("seed000_x")
MODE = STAGE.modes[0]
HYSTERESIS = Hysteresis(loop_width=0.12)
OPERATOR = HYSTERESIS.operator()
CREEP = Creep(per_decade=0.02)
FRONTS = {"linear": {}, "piezo": {"hysteresis": HYSTERESIS, "creep": CREEP}}
RIG_FRONTS = FRONTS | {"piezo + H^-1": FRONTS["piezo"] | {"hysteresis_feedforward": True}}
_W_0, _W_N = OPERATOR.slope_range()
SLOPES = {"w_0": _W_0, "1": 1.0, "W_n": _W_N}
STEP_WINDOW_S = 0.05          # Table II: the estimates accepted in the step's first 50 ms
NOISE_RECORD_S = 1.0
NOISE_FROM_S = 0.5            # the tracker's estimates from here on count
RLS_SETTINGS = {"prefilter_cutoff_hz": 1000.0}
RIG_REFERENCE = Triangle(2.5, 1.0)
RIG_RECORD_S, RIG_FROM_S = 1.0, 0.2
RINGING_FROM_HZ = 100.0
ENVELOPE_S = 0.005            # the error's envelope in the figure
PI2_CUTOFF_HZ = pi2_loop_for(MODE.omega_n_rad_s, MODE.zeta, MODE.sigma, cutoff_hz=None,
                             sample_time_s=SAMPLE_TIME_S).cutoff_hz
RIGS = {"irc": RigContext(sample_time_s=SAMPLE_TIME_S),
        "pi2": RigContext(sample_time_s=SAMPLE_TIME_S, reconstruction_cutoff_hz=PI2_CUTOFF_HZ,
                          anti_aliasing_cutoff_hz=PI2_CUTOFF_HZ)}
FILTERS = {scheme: {"reconstruction_cutoff_hz": rig.reconstruction_cutoff_hz,
                    "anti_aliasing_cutoff_hz": rig.anti_aliasing_cutoff_hz}
           for scheme, rig in RIGS.items()}
SCHEMES = tuple(RIGS)


@dataclasses.dataclass(frozen=True)
class Experiment:
    method: str
    label: str
    reference: Reference
    drive_std_v: float        # Gaussian drive (identification noise), 0 for none
    snr_db: float
    record_s: float
    snr_window_s: float | None    # the SNR's RMS over the first this many seconds; None: all

    def counted(self, time_s: float) -> bool:
        """Whether an estimate accepted at ``time_s`` enters the row."""
        if self.method == "algebraic":
            return time_s < STEP_WINDOW_S
        return time_s >= NOISE_FROM_S


EXPERIMENTS = (
    Experiment("algebraic", "0.2 V step, 60 dB", Step(0.2), 0.0, 60.0, 0.06, STEP_WINDOW_S),
    Experiment("algebraic", "5 V step, 60 dB", Step(5.0), 0.0, 60.0, 0.06, STEP_WINDOW_S),
    Experiment("delta_rls", "0.2 V rms noise, 40 dB", Constant(0.0), 0.2, 40.0, NOISE_RECORD_S,
               None),
    Experiment("delta_rls", "2 V rms noise, 40 dB", Constant(0.0), 2.0, 40.0, NOISE_RECORD_S,
               None),
)


# --- records and estimates -------------------------------------------------------------------

def _simulate(experiment, front, noise_std_v, seed, plant=STAGE):
    daq = DaqChain(dac=Converter(0), adc=Converter(0), sensor_noise_std_v=noise_std_v)
    loop = SampleLoop(plant, daq, SAMPLE_TIME_S, experiment.reference, seed=seed,
                      identification_std_v=experiment.drive_std_v, **FRONTS[front])
    block = loop.run_block(int(round(experiment.record_s / SAMPLE_TIME_S)))
    return block.actuator_v, block.sensor_v


def record(experiment: Experiment, front: str, seed: int):
    """``(u, y)`` with the sensor noise at the experiment's SNR."""
    _, clean = _simulate(experiment, front, 0.0, seed)
    if experiment.snr_window_s is not None:
        clean = clean[:int(round(experiment.snr_window_s / SAMPLE_TIME_S))]
    noise_std_v = float(np.sqrt(np.mean(clean**2))) / 10.0 ** (experiment.snr_db / 20.0)
    return _simulate(experiment, front, noise_std_v, seed)


def front_gain(u: np.ndarray, front: str) -> complex:
    """The hysteresis's best linear gain for the drive ``u`` around the first mode: ``sum V
    conj(U) / sum |U|**2`` over the FFT bins from 0.5 to 1.5 ``f1`` of the drive from rest
    (``u`` after one sample at 0 V) and ``v = H`` of it; ``H(A)/A`` exactly for a step of ``A``,
    whose ``v`` is ``u`` scaled."""
    if front == "linear":
        return 1.0 + 0.0j
    u = np.concatenate([[0.0], u])
    spectrum_u = np.fft.rfft(u)
    spectrum_v = np.fft.rfft(run_play_operator(OPERATOR, u))
    f_hz = np.fft.rfftfreq(u.size, SAMPLE_TIME_S)
    f1_hz = MODE.omega_n_rad_s / (2 * math.pi)
    band = (f_hz >= 0.5 * f1_hz) & (f_hz <= 1.5 * f1_hz)
    return complex(np.sum(spectrum_v[band] * np.conj(spectrum_u[band]))
                   / np.sum(np.abs(spectrum_u[band]) ** 2))


def estimates_of(experiment: Experiment, u, y):
    """The estimates accepted over the record, and the tracker's running track (or None)."""
    if experiment.method == "algebraic":
        return make_estimator("algebraic", {}, SAMPLE_TIME_S).update(u, y), None
    track = track_resonance(u, y, SAMPLE_TIME_S, experiment.method, **RLS_SETTINGS)
    return list(track.estimates), track


def relative_errors(omega_n_rad_s, zeta, sigma) -> np.ndarray:
    """Signed errors in % against Table I's first mode (omega_n, zeta, sigma)."""
    return 100.0 * (np.array([omega_n_rad_s / MODE.omega_n_rad_s, zeta / MODE.zeta,
                              sigma / MODE.sigma]) - 1.0)


@dataclasses.dataclass
class Row:
    experiment: Experiment
    front: str
    errors: np.ndarray            # (n, 3) signed % errors of omega_n, zeta, sigma
    first_s: float
    operation_s: float
    gain: complex                 # front_gain, mean over the seeds
    estimate: tuple[float, float, float]   # median omega_n, zeta, sigma
    track: object = None          # seed 0's running track (tracker only)
    predicted_sigma: float = math.nan


def run_row(experiment: Experiment, front: str, seeds) -> Row:
    values, firsts, operations, gains, track = [], [], [], [], None
    for seed in seeds:
        u, y = record(experiment, front, seed)
        gains.append(front_gain(u, front))
        found, seed_track = estimates_of(experiment, u, y)
        if seed == seeds[0]:
            track = seed_track
        if found:
            firsts.append(found[0].time_s)
        for e in found:
            if experiment.counted(e.time_s):
                values.append((e.omega_n_rad_s, e.zeta, e.sigma))
                operations.append(e.operation_time_s)
    values = np.array(values).reshape(-1, 3)
    errors = np.array([relative_errors(*v) for v in values]).reshape(-1, 3)
    median = tuple(float(v) for v in np.median(values, axis=0)) if len(values) else \
        (math.nan,) * 3
    return Row(experiment, front, errors, float(np.median(firsts)) if firsts else math.nan,
               float(np.mean(operations)) if operations else math.nan, complex(np.mean(gains)),
               median, track)


def _cell(column: np.ndarray) -> str:
    if column.size == 0:
        return f"{'-':>15s}"
    return f"{column.mean():+7.2f} ({column.std():5.2f})"


def _lag_deg(gain: complex) -> float:
    """The phase lag of ``gain`` in degrees, rounded to 0.1 (no ``-0.0``)."""
    return round(-math.degrees(np.angle(gain)), 1) + 0.0


def print_estimates(rows) -> None:
    print("\nESTIMATES: signed error % against Table I mode 1, mean (std) over the seeds' "
          "estimates")
    print(f"| {'method, excitation':33s} | {'stage':6s} | {'n':>4s} | {'omega_n %':>15s} | "
          f"{'zeta %':>15s} | {'sigma %':>15s} | {'|g|':>5s} | {'lag':>5s} | {'pred %':>6s} | "
          f"{'first ms':>8s} | {'op ms':>5s} |")
    print("|" + "|".join("-" * w for w in (35, 8, 6, 17, 17, 17, 7, 7, 8, 10, 7)) + "|")
    for row in rows:
        e = row.errors
        label = f"{row.experiment.method}, {row.experiment.label}"
        pred = "" if row.front == "linear" else f"{row.predicted_sigma:+6.1f}"
        print(f"| {label:33s} | {row.front:6s} | {len(e):4d} | {_cell(e[:, 0])} | "
              f"{_cell(e[:, 1])} | {_cell(e[:, 2])} | {abs(row.gain):5.3f} | "
              f"{_lag_deg(row.gain):4.1f}d | {pred:>6s} | "
              f"{1e3 * row.first_s:8.2f} | {1e3 * row.operation_s:5.2f} |")


# --- what the controller and the stability check make of them --------------------------------

def scaled_stage(gain: float) -> ModalPlant:
    """The 4-mode stage with its input gain times ``gain`` (the hysteresis's local slope)."""
    return ModalPlant(tuple(dataclasses.replace(m, sigma=m.sigma * math.sqrt(gain))
                            for m in STAGE.modes))


STAGES = {name: scaled_stage(g) for name, g in SLOPES.items()}


def true_verdicts(scheme: str, decision: Decision) -> dict[str, object]:
    """``check_plant_loop`` of the decision's tuning on the stage at each local slope."""
    if not decision.values:
        return {}
    daq = DaqChain(**FILTERS[scheme])
    return {name: check_plant_loop(scheme, np.array(decision.values), stage, daq,
                                   sample_time_s=SAMPLE_TIME_S)
            for name, stage in STAGES.items()}


def _verdict_cell(verdict) -> str:
    if verdict is None:
        return f"{'-':>9s}"
    if verdict.modulus_margin == 0.0:
        return f"{'unstable':>9s}"
    return f"{verdict.modulus_margin:5.3f} {'ok' if verdict.stable else 'no':>3s}"


def print_decisions(rows, table_one) -> list:
    print("\nDECISIONS: retune.decide on each row's median estimate (predicted margin, the "
          "check's own), and that tuning\nchecked on the true 4-mode stage at the "
          f"hysteresis's local slope g (w_0 = {SLOPES['w_0']:.3f}, 1 = Table I = the linear "
          f"stage, W_n = {SLOPES['W_n']:.3f});\nmodulus margin, 'ok'/'no' against the "
          "required 0.1")
    print(f"| {'estimate from':42s} | {'law':4s} | {'decide':>14s} | {'g = w_0':>9s} | "
          f"{'g = 1':>9s} | {'g = W_n':>9s} |")
    print("|" + "|".join("-" * w for w in (44, 6, 16, 11, 11, 11)) + "|")
    flagged = []
    sources = [("Table I (the truth)", "", table_one)] + [
        (f"{r.experiment.method}, {r.experiment.label}", r.front, r.estimate) for r in rows]
    decisions = {}
    for label, front, estimate in sources:
        for scheme in SCHEMES:
            decision = decide(scheme, *estimate, rig=RIGS[scheme])
            verdicts = true_verdicts(scheme, decision)
            decisions[(label, front, scheme)] = decision
            told = (f"{decision.modulus_margin:5.3f} accepted" if decision.accepted
                    else "refused")
            name = f"{label}{', ' + front if front else ''}"
            print(f"| {name:42s} | {scheme:4s} | {told:>14s} | "
                  + " | ".join(_verdict_cell(verdicts.get(k)) for k in SLOPES) + " |")
            if decision.accepted and not verdicts["1"].stable:
                flagged.append((name, scheme, decision, verdicts["1"]))
    print("\nAccepted by decide, refused on the linear stage (Table I):"
          + ("" if flagged else " none"))
    for name, scheme, decision, verdict in flagged:
        print(f"  {scheme} from {name}: decide '{decision.reason}'; on Table I: "
              f"{verdict.reason}")
    return decisions


def rig_run(scheme: str, params, front: str):
    daq = DaqChain(**FILTERS[scheme])
    loop = SampleLoop(STAGE, daq, SAMPLE_TIME_S, RIG_REFERENCE, scheme=scheme,
                      tuning=np.asarray(params), **RIG_FRONTS[front])
    block = loop.run_block(int(round(RIG_RECORD_S / SAMPLE_TIME_S)))
    return block


RINGING_SOS = scipy.signal.butter(4, RINGING_FROM_HZ, "highpass", fs=1.0 / SAMPLE_TIME_S,
                                  output="sos")


def rig_metrics(block) -> tuple[float, float, float]:
    """Largest ``|r - y|``, RMS of its part above RINGING_FROM_HZ (the loop's own ringing; the
    tracking lag and the hysteresis are slower) and the share of samples with the DAC at its
    limit, from RIG_FROM_S on."""
    error = block.reference - block.sensor_v
    ringing = scipy.signal.sosfiltfilt(RINGING_SOS, error)
    late = slice(int(round(RIG_FROM_S / SAMPLE_TIME_S)), None)
    saturated = np.mean(np.abs(block.actuator_v[late]) >= 10.0 - 1e-3)
    return (float(np.max(np.abs(error[late]))), float(np.sqrt(np.mean(ringing[late] ** 2))),
            float(saturated))


def print_rig(rows, decisions) -> dict:
    print(f"\nRIG: the accepted tunings in closed loop ({RIG_REFERENCE.frequency_hz:g} Hz, "
          f"{RIG_REFERENCE.amplitude_v:g} V triangle, 16-bit converters), from {RIG_FROM_S:g} "
          f"s on: max |r - y| (mV), RMS of r - y above {RINGING_FROM_HZ:g} Hz (mV), DAC at "
          f"its limit (% of samples)")
    print(f"| {'tuning from':42s} | {'law':4s} | "
          + " | ".join(f"{name + ': max ring DAC':>27s}" for name in RIG_FRONTS) + " |")
    print("|" + "|".join("-" * w for w in (44, 6, 29, 29, 29)) + "|")
    runs = {}
    sources = [("Table I (the truth)", "")] + [
        (f"{r.experiment.method}, {r.experiment.label}", "piezo") for r in rows
        if r.front == "piezo"]
    for label, front in sources:
        for scheme in SCHEMES:
            decision = decisions[(label, front, scheme)]
            if not decision.accepted:
                continue
            cells = []
            for stage in RIG_FRONTS:
                block = rig_run(scheme, decision.values, stage)
                runs[(label, scheme, stage)] = block
                worst, ringing, saturated = rig_metrics(block)
                cells.append(f"{1e3 * worst:8.1f} {1e3 * ringing:8.2f} {100 * saturated:5.1f} %")
            name = f"{label}{', ' + front if front else ''}"
            print(f"| {name:42s} | {scheme:4s} | " + " | ".join(f"{c:>27s}" for c in cells)
                  + " |")
    return runs


# --- the figure --------------------------------------------------------------------------------

def sigma_against_drive(seed: int):
    """Median sigma error % against the drive's size: steps (algebraic) and noise (tracker)."""
    out = {}
    sizes = {"algebraic": (0.1, 0.2, 0.5, 1.0, 2.0, 3.0, 5.0, 7.0, 10.0),
             "delta_rls": (0.1, 0.2, 0.5, 1.0, 2.0, 3.0)}
    for method, values in sizes.items():
        for front in FRONTS:
            points = []
            for size in values:
                if method == "algebraic":
                    experiment = dataclasses.replace(EXPERIMENTS[0], reference=Step(size))
                else:
                    experiment = dataclasses.replace(EXPERIMENTS[2], drive_std_v=size)
                u, y = record(experiment, front, seed)
                found = [e for e in estimates_of(experiment, u, y)[0]
                         if experiment.counted(e.time_s)]
                sigma = np.median([e.sigma for e in found]) if found else math.nan
                points.append((size, 100.0 * (sigma / MODE.sigma - 1.0),
                               abs(front_gain(u, "piezo"))))
            out[(method, front)] = np.array(points)
    return out


def margins_against_sigma(errors_pct):
    """Per scheme: decide's predicted margin and the true stage's at each slope, against the
    sigma estimate's error (omega_n and zeta exact)."""
    out = {}
    for scheme in SCHEMES:
        curves = {"decide": []} | {name: [] for name in SLOPES}
        for pct in errors_pct:
            decision = decide(scheme, MODE.omega_n_rad_s, MODE.zeta,
                              MODE.sigma * (1.0 + pct / 100.0), rig=RIGS[scheme])
            curves["decide"].append(decision.modulus_margin if decision.accepted else 0.0)
            for name, verdict in true_verdicts(scheme, decision).items():
                curves[name].append(verdict.modulus_margin)
        out[scheme] = {k: np.array(v) for k, v in curves.items()}
    return out


def plot(rows, runs, path: pathlib.Path, seed: int) -> None:
    fig, axes = plt.subplots(2, 2, figsize=(13, 9.5))
    colours = {"linear": "tab:blue", "piezo": "tab:red"}

    ax = axes[0, 0]
    sweep = sigma_against_drive(seed)
    for (method, front), points in sweep.items():
        marker = "o" if method == "algebraic" else "s"
        what = "step size" if method == "algebraic" else "noise rms"
        ax.plot(points[:, 0], points[:, 1], marker=marker, color=colours[front],
                ls="-" if method == "algebraic" else "--",
                label=f"{method} ({what}), {front} stage")
    for method in ("algebraic", "delta_rls"):
        linear = sweep[(method, "linear")]
        predicted = 100.0 * (np.sqrt(linear[:, 2]) * (1.0 + linear[:, 1] / 100.0) - 1.0)
        ax.plot(linear[:, 0], predicted, color="k", lw=0.8, ls=":",
                label="predicted: sqrt(|g|), H's gain for that drive"
                if method == "algebraic" else None)
    ax.axhline(100.0 * (math.sqrt(SLOPES["w_0"]) - 1.0), color="grey", lw=0.6)
    ax.text(1.2, 100.0 * (math.sqrt(SLOPES["w_0"]) - 1.0) - 1.0, "sqrt(w_0) - 1: no play "
            "moves", fontsize=8, color="grey")
    ax.set_ylim(-17.0, 3.5)
    ax.set_xscale("log")
    ax.set_xlabel("drive size: step (V) or noise rms (V)")
    ax.set_ylabel("sigma estimate error vs Table I (%)")
    ax.set_title("(a) sigma follows the hysteresis's gain for the drive; omega_n does not move")
    ax.grid(True, lw=0.3)
    ax.legend(fontsize=8, loc="center left")

    ax = axes[0, 1]
    for row in rows:
        if row.track is None:
            continue
        t = row.track.time_s
        ax.plot(t, 100.0 * (row.track.sigma / MODE.sigma - 1.0), color=colours[row.front],
                lw=0.8, ls="-" if row.experiment.drive_std_v < 1.0 else "--",
                label=f"{row.front}, {row.experiment.label.split(',')[0]}")
        accepted = np.array([(e.time_s, e.sigma) for e in row.track.estimates]).reshape(-1, 2)
        ax.plot(accepted[:, 0], 100.0 * (accepted[:, 1] / MODE.sigma - 1.0), ".",
                color=colours[row.front], ms=2)
    ax.set_ylim(-20.0, 5.0)
    ax.set_xlabel("time (s)")
    ax.set_ylabel("running sigma error (%), dots: accepted")
    ax.set_title("(b) delta-RLS on a noise drive (seed 0, 40 dB, prefilter 1 kHz)")
    ax.grid(True, lw=0.3)
    ax.legend(fontsize=8, loc="lower right")

    ax = axes[1, 0]
    errors_pct = np.linspace(-30.0, 30.0, 25)
    margins = margins_against_sigma(errors_pct)
    slope_colours = {"decide": "k", "w_0": "tab:green", "1": "tab:blue", "W_n": "tab:red"}
    styles = {"irc": "-", "pi2": "--"}
    for scheme, style in styles.items():
        for name, values in margins[scheme].items():
            ax.plot(errors_pct, values, ls=style, color=slope_colours[name])
    colour_legend = ax.legend(
        [plt.Line2D([], [], color=c) for c in slope_colours.values()],
        ["decide (predicted from the estimate)"] + [f"true stage, slope g = {name}"
                                                     for name in SLOPES],
        fontsize=8, loc="lower right")
    ax.add_artist(colour_legend)
    ax.axhline(0.1, color="grey", lw=0.8)
    ax.text(-29.0, 0.105, "required 0.1", fontsize=8, color="grey")
    for row in rows:
        if row.front == "piezo":
            ax.axvline(np.median(row.errors[:, 2]), color="tab:orange", lw=0.6, ls=":")
    ax.set_xlabel("sigma estimate error (%) (omega_n, zeta exact); dotted: the piezo rows")
    ax.set_ylabel("modulus margin (0: unstable)")
    ax.set_title("(c) the check sees no gain error; the stage does")
    ax.grid(True, lw=0.3)
    ax.legend([plt.Line2D([], [], color="k", ls=style) for style in styles.values()],
              ["IRC", "PI²"], fontsize=8, loc="center right")

    ax = axes[1, 1]
    picks = [("Table I (the truth)", "irc", "piezo", "IRC from Table I, piezo stage"),
             ("algebraic, 0.2 V step, 60 dB", "irc", "piezo",
              "IRC from the piezo 0.2 V step, piezo stage"),
             ("algebraic, 0.2 V step, 60 dB", "irc", "linear",
              "IRC from the piezo 0.2 V step, linear stage")]
    picks.append(("algebraic, 0.2 V step, 60 dB", "pi2", "piezo",
                  "PI² from the piezo 0.2 V step, piezo stage"))
    width = int(round(ENVELOPE_S / SAMPLE_TIME_S))
    for (label, scheme, stage, text), colour in zip(
            picks, ("tab:blue", "tab:red", "k", "tab:green")):
        block = runs.get((label, scheme, stage))
        if block is None:
            continue
        error = np.abs(scipy.signal.sosfiltfilt(RINGING_SOS, block.reference - block.sensor_v))
        n = error.size // width
        envelope = error[:n * width].reshape(n, width).max(axis=1)
        ax.semilogy((np.arange(n) + 0.5) * ENVELOPE_S, 1e3 * envelope, color=colour, lw=0.9,
                    label=text)
    ax.set_xlabel("time (s)")
    ax.set_ylabel(f"r - y above {RINGING_FROM_HZ:g} Hz: max over {1e3 * ENVELOPE_S:g} ms "
                  "(mV)")
    ax.set_title(f"(d) the loop's ringing in the rig: {RIG_REFERENCE.frequency_hz:g} Hz, "
                 f"{RIG_REFERENCE.amplitude_v:g} V triangle")
    ax.grid(True, lw=0.3)
    ax.legend(fontsize=8, loc="upper right", bbox_to_anchor=(1.0, 0.8))

    fig.suptitle("Seed 000 X axis with a 12 % hysteresis loop and 2 %/decade creep: linear "
                 "estimators, retuning and the stability check", fontsize=11)
    fig.tight_layout(rect=(0, 0, 1, 0.97))
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=5, help="noise seeds per row")
    parser.add_argument("--out", type=pathlib.Path, default=runs_dir("reproduce_piezo_estimators"),
                        help="folder of the PNG")
    parser.add_argument("--no-plot", action="store_true", help="print the tables only")
    parser.add_argument("--sigma-tolerance", type=float, default=HYSTERESIS.sigma_tolerance(),
                        help="the controller's sigma_tolerance for decide (default: the "
                             f"piezo stage's, {HYSTERESIS.sigma_tolerance():.3f}, as a scenario "
                             "derives it; 0: the estimate as it is, the linear stage's default)")
    args = parser.parse_args(argv)
    for scheme, rig in RIGS.items():   # the controller's check, as its parameter sets it
        RIGS[scheme] = dataclasses.replace(rig, sigma_tolerance=args.sigma_tolerance)
    seeds = tuple(range(args.seeds))
    print(f"Seed 000 X axis (Table I, 4 modes), 30 kHz, open loop; piezo stage: "
          f"{HYSTERESIS.loop_width:.0%} loop over +-{HYSTERESIS.stroke_v:g} V (w_0 = "
          f"{SLOPES['w_0']:.3f}, W_n = {SLOPES['W_n']:.3f}), {CREEP.per_decade:.0%} creep per "
          f"decade; {args.seeds} seeds per row; the controller's sigma_tolerance "
          f"{args.sigma_tolerance:.3f}.")
    rows = []
    for experiment in EXPERIMENTS:
        pair = {front: run_row(experiment, front, seeds) for front in FRONTS}
        linear_sigma = pair["linear"].errors[:, 2].mean() / 100.0
        pair["piezo"].predicted_sigma = 100.0 * (math.sqrt(abs(pair["piezo"].gain))
                                                 * (1.0 + linear_sigma) - 1.0)
        rows += [pair["linear"], pair["piezo"]]
    print_estimates(rows)
    table_one = (MODE.omega_n_rad_s, MODE.zeta, MODE.sigma)
    decisions = print_decisions(rows, table_one)
    runs = print_rig(rows, decisions)
    if not args.no_plot:
        args.out.mkdir(parents=True, exist_ok=True)
        path = args.out / "piezo_estimators.png"
        plot(rows, runs, path, seeds[0])
        print(f"\nwrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
