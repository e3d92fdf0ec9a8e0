"""What ``nanopos report`` states of one axis, computed from its recording
(``recording.AxisRecording``): :func:`axis_metrics`.

The truth in force at each change (a ``ModalPlant``), every converged estimate beside the truth
in force when it was published (errors in %), every tuning, the mode switches (what the
supervisor asked and what the rig ran), the tracking error ``e = y - r`` over the whole run and
over each stretch with one plant (seed 000 Table III's ISE, IAE and ITAE, seed 001's e_rms and
e_m, from ``nanopos_controller.metrics``), and the FRF ``y/u`` of each chirp of the reference
(``nanopos_plant.frf``) against the truth model ``G(j 2 pi f) exp(-j pi f T)`` (the zero-order
hold's half-sample delay, as the sample loop's FRF test measures it). How each is read:
docs/report.md.
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np

from nanopos_controller.metrics import iae, ise, itae, max_abs, rms
from nanopos_plant.frf import ChirpSegment, detect_chirps, frf_welch, sweep_window_stop
from nanopos_plant.modal import ModalPlant

from .recording import AxisRecording

__all__ = ["TruthChange", "EstimateError", "Tuning", "ModeSwitch", "TrackingWindow", "Frf",
           "AxisMetrics", "COHERENCE_THRESHOLD", "truth_changes", "axis_metrics",
           "gain_series", "unique"]

_MODE_NAMES = {0: "closed loop", 1: "open-loop identification"}
COHERENCE_THRESHOLD = 0.9           # coherence above which FRF bins count in the errors


@dataclasses.dataclass(frozen=True)
class TruthChange:
    """The plant's true modes from ``first_sample`` (``time_s``) on, and why they changed."""

    time_s: float
    first_sample: int
    plant: ModalPlant
    reason: str

    @property
    def f1_hz(self) -> float:
        return self.plant.modes[0].omega_n_rad_s / (2 * math.pi)


def _error_pct(value: float, truth: float) -> float:
    return 100.0 * (value / truth - 1.0) if truth else math.nan


@dataclasses.dataclass(frozen=True)
class EstimateError:
    """One converged estimate of mode 1 beside the truth in force when it was published."""

    time_s: float
    block: int
    f1_hz: float
    true_f1_hz: float
    zeta: float
    true_zeta: float
    sigma_rad_s: float
    true_sigma_rad_s: float
    operation_time_s: float
    convergence_ratio: float
    restarts: int

    @property
    def f1_error_pct(self) -> float:
        return _error_pct(self.f1_hz, self.true_f1_hz)

    @property
    def zeta_error_pct(self) -> float:
        return _error_pct(self.zeta, self.true_zeta)

    @property
    def sigma_error_pct(self) -> float:
        return _error_pct(self.sigma_rad_s, self.true_sigma_rad_s)


@dataclasses.dataclass(frozen=True)
class Tuning:
    """A controller answer: gains by name, accepted or refused with its reason."""

    time_s: float
    block: int
    scheme: str
    accepted: bool
    reason: str
    gains: dict
    from_f1_hz: float        # mode-1 frequency of the estimate it came from


@dataclasses.dataclass(frozen=True)
class ModeSwitch:
    """A change of operating mode or control law: asked by the supervisor, or run by the rig
    (read from its sensor blocks)."""

    time_s: float
    block: int
    source: str              # "supervisor" or "rig"
    change: str
    reason: str


@dataclasses.dataclass(frozen=True)
class TrackingWindow:
    """Tracking error ``e = y - r`` over ``[start_s, stop_s)``: seed 000 Table III's ISE, IAE
    and ITAE (time from the window start) and seed 001's e_rms (eq. 16) and e_m (eq. 14)."""

    label: str
    start_s: float
    stop_s: float
    ise_v2_s: float
    iae_v_s: float
    itae_v_s2: float
    rms_v: float
    max_abs_v: float


@dataclasses.dataclass(frozen=True)
class Frf:
    """The measured ``y/u`` over a chirp's window beside the truth model."""

    segment: ChirpSegment
    window_stop: int         # array index: the sweep plus the quiet tail after it
    frequency_hz: np.ndarray
    response: np.ndarray
    coherence: np.ndarray
    model_response: np.ndarray
    truth: TruthChange
    plant_changed: bool      # the truth changed inside the window

    @property
    def peak_hz(self) -> float:
        return float(self.frequency_hz[np.argmax(np.abs(self.response))])

    @property
    def model_peak_hz(self) -> float:
        return float(self.frequency_hz[np.argmax(np.abs(self.model_response))])

    def _coherent(self):
        return self.coherence >= COHERENCE_THRESHOLD

    @property
    def magnitude_error_db(self) -> float:
        """Median ``|20 log10 |H / G||`` over the coherent bins."""
        ratio = self.response[self._coherent()] / self.model_response[self._coherent()]
        return float(np.median(np.abs(20 * np.log10(np.abs(ratio))))) if ratio.size \
            else math.nan

    @property
    def phase_error_deg(self) -> float:
        """Median ``|angle(H / G)|`` over the coherent bins."""
        ratio = self.response[self._coherent()] / self.model_response[self._coherent()]
        return float(np.median(np.abs(np.degrees(np.angle(ratio))))) if ratio.size \
            else math.nan


@dataclasses.dataclass
class AxisMetrics:
    """Everything the report states about one axis."""

    namespace: str
    blocks: int
    block_size: int
    sample_time_s: float
    duration_s: float
    continuous: bool
    gaps: int
    real_time_factor: float
    deadline_misses: int
    rig_status: dict          # the rig's last diagnostics key/values
    schemes: list             # control laws the rig ran, in order of first use
    truth: list               # TruthChange
    estimates_total: int
    estimate_methods: list
    restarts: int
    estimates: list           # EstimateError, converged answers only
    tunings: list             # Tuning, every answer
    mode_switches: list       # ModeSwitch
    tracking: list            # TrackingWindow, the whole run first
    frfs: list                # Frf


# --- computing ---------------------------------------------------------------------------


def _truth_at_sample(truth: list[TruthChange], sample: int) -> TruthChange | None:
    held = [t for t in truth if t.first_sample <= sample]
    return held[-1] if held else (truth[0] if truth else None)


def _truth_at_time(truth: list[TruthChange], time_s: float) -> TruthChange | None:
    held = [t for t in truth if t.time_s <= time_s + 1e-12]
    return held[-1] if held else None


def truth_changes(axis: AxisRecording) -> list[TruthChange]:
    """The axis's truth messages as plants.

    Raises
    ------
    ValueError
        A truth message whose modes are no plant (named with its topic and time).
    """
    changes = []
    for t in axis.truth:
        try:
            plant = ModalPlant.from_arrays(t.omega_n_rad_s, t.zeta, t.sigma)
        except ValueError as err:
            raise ValueError(f"{axis.namespace}/truth at {t.time_s:.4f} s: {err}") from None
        changes.append(TruthChange(t.time_s, t.first_sample, plant, t.reason))
    return changes


def _chirp_frf(axis: AxisRecording, sample_index: np.ndarray, segment: ChirpSegment,
               truth: list[TruthChange]) -> Frf | None:
    """The FRF over the sweep and the quiet after it (``frf.sweep_window_stop``), against the
    truth at its start."""
    stop = sweep_window_stop(axis.reference, segment)
    first = int(sample_index[segment.start])
    held = _truth_at_sample(truth, first)
    if held is None:
        return None
    window = slice(segment.start, stop)
    try:
        frequency_hz, response, coherence = frf_welch(axis.actuator_v[window],
                                                      axis.sensor_v[window], axis.sample_time_s)
    except ValueError:        # samples not finite: no bin would be
        return None
    low_hz, high_hz = segment.band_hz
    band = (frequency_hz >= low_hz) & (frequency_hz <= high_hz) & np.isfinite(response)
    if not band.any():
        return None
    f_hz = frequency_hz[band]
    model = held.plant.frequency_response(f_hz) * np.exp(
        -1j * math.pi * f_hz * axis.sample_time_s)
    last = int(sample_index[stop - 1])
    changed = any(first < t.first_sample <= last for t in truth)
    return Frf(segment, stop, f_hz, response[band], coherence[band], model, held, changed)


def _estimate_errors(axis: AxisRecording, truth: list[TruthChange]) -> list[EstimateError]:
    out = []
    for e in axis.estimates:
        if not e.converged:
            continue
        held = _truth_at_time(truth, e.time_s)
        mode = held.plant.modes[0] if held else None
        out.append(EstimateError(
            e.time_s, e.block, e.omega_n_rad_s / (2 * math.pi),
            mode.omega_n_rad_s / (2 * math.pi) if mode else math.nan, e.zeta,
            mode.zeta if mode else math.nan, e.sigma, mode.sigma if mode else math.nan,
            e.operation_time_s, e.convergence_ratio, e.restarts))
    return out


def _mode_name(mode: int) -> str:
    return _MODE_NAMES.get(mode, f"mode {mode}")


def _mode_switches(axis: AxisRecording) -> list[ModeSwitch]:
    """The supervisor's mode changes and the rig's mode and law changes, by time."""
    t_s = axis.sample_time_s
    out = []
    block_mode = axis.block_mode.tolist()
    previous = block_mode[0]
    for m in axis.modes:
        if m.mode != previous:
            out.append(ModeSwitch(m.time_s, m.block, "supervisor",
                                  f"{_mode_name(previous)} -> {_mode_name(m.mode)} "
                                  f"(L_c {m.closed_loop_observer:.3g}, "
                                  f"L_o {m.open_loop_observer:.3g})", m.reason))
            previous = m.mode
    first, index = axis.block_first_sample.tolist(), axis.block_index.tolist()
    for k in range(1, len(first)):
        time_s = first[k] * t_s
        for kind, values, name in (("mode", block_mode, _mode_name),
                                   ("law", axis.block_scheme, str)):
            if values[k] != values[k - 1]:
                out.append(ModeSwitch(time_s, index[k], "rig",
                                      f"{kind} {name(values[k - 1])} -> {name(values[k])}",
                                      ""))
    return sorted(out, key=lambda m: m.time_s)


def _window(label: str, error_v: np.ndarray, start: int, stop: int,
            sample_time_s: float, sample_index: np.ndarray) -> TrackingWindow:
    e = error_v[start:stop]
    return TrackingWindow(label, sample_index[start] * sample_time_s,
                          (sample_index[stop - 1] + 1) * sample_time_s,
                          ise(e, sample_time_s), iae(e, sample_time_s), itae(e, sample_time_s),
                          rms(e), max_abs(e))


def _tracking_windows(axis: AxisRecording, sample_index: np.ndarray,
                      truth: list[TruthChange]) -> list[TrackingWindow]:
    """The whole run, then each stretch with one plant."""
    error = axis.sensor_v - axis.reference
    t_s = axis.sample_time_s
    windows = [_window("whole run", error, 0, error.size, t_s, sample_index)]
    starts = [int(np.searchsorted(sample_index, t.first_sample)) for t in truth]
    if len(truth) > 1:
        for i, held in enumerate(truth):
            stop = starts[i + 1] if i + 1 < len(truth) else error.size
            if stop > starts[i]:
                windows.append(_window(f"plant {i + 1}: f1 {held.f1_hz:.1f} Hz", error,
                                       starts[i], stop, t_s, sample_index))
    return windows


def unique(values) -> list:
    """``values`` without repeats, in order of first appearance."""
    return list(dict.fromkeys(values))


def _tunings(axis: AxisRecording) -> list[Tuning]:
    return [Tuning(t.time_s, t.block, t.scheme, t.accepted, t.reason,
                   dict(zip(t.names, t.values)), t.estimate.omega_n_rad_s / (2 * math.pi))
            for t in axis.tunings]


def axis_metrics(axis: AxisRecording, truth: list[TruthChange] | None = None) -> AxisMetrics:
    """Everything the report states about an axis with sensor blocks (``truth``: its
    :func:`truth_changes`, when already made)."""
    truth = truth_changes(axis) if truth is None else truth
    t_s = axis.sample_time_s
    sample_index = axis.sample_index
    frfs = [_chirp_frf(axis, sample_index, segment, truth)
            for segment in detect_chirps(axis.reference, t_s)]
    timing = axis.last_status("rig", "real_time_factor") or {}
    return AxisMetrics(
        namespace=axis.namespace, blocks=axis.blocks, block_size=int(axis.block_samples[0]),
        sample_time_s=t_s, duration_s=axis.end_sample * t_s, continuous=axis.gaps == 0,
        gaps=axis.gaps, real_time_factor=float(timing.get("real_time_factor", math.nan)),
        deadline_misses=int(timing.get("deadline_misses", 0)),
        rig_status=axis.last_status("rig") or {},
        schemes=unique(axis.block_scheme), truth=truth,
        estimates_total=len(axis.estimates),
        estimate_methods=unique(e.method for e in axis.estimates),
        restarts=axis.estimates[-1].restarts if axis.estimates else 0,
        estimates=_estimate_errors(axis, truth), tunings=_tunings(axis),
        mode_switches=_mode_switches(axis),
        tracking=_tracking_windows(axis, sample_index, truth),
        frfs=[f for f in frfs if f is not None])


def gain_series(tunings: list[Tuning], initial: dict):
    """The gains that vary among the tunings (and the initial tuning), those that do not with
    their value, and the varying ones at the accepted and at the refused tunings:
    ``varying, constant, (accepted, refused, accepted_time_s, refused_time_s)``."""
    names = unique(n for t in tunings for n in t.gains)
    accepted = [t for t in tunings if t.accepted]
    refused = [t for t in tunings if not t.accepted and t.gains]
    table = {n: np.array([t.gains.get(n, math.nan) for t in tunings if t.gains] +
                         ([initial[n]] if n in initial else []), float) for n in names}
    varying = [n for n in names if np.nanmax(table[n]) > np.nanmin(table[n])]
    constant = {n: float(np.nanmin(table[n])) for n in names if n not in varying}
    series = ({n: [t.gains.get(n, math.nan) for t in accepted] for n in varying},
              {n: [t.gains.get(n, math.nan) for t in refused] for n in varying},
              [t.time_s for t in accepted], [t.time_s for t in refused])
    return varying, constant, series


