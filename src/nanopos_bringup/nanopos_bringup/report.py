"""``nanopos report RUN``: a markdown summary and PNG plots of one recording, from the
recording alone (pure Python over the MCAP file, no ROS graph).

What it reads: the rig's sensor blocks, the truth, the estimator's answers, the controller's
tunings, the supervisor's modes and the rig's diagnostics of every axis in the recording
(``/<axis>/<topic>``). What it writes into ``out_dir`` (default ``RUN/report``): ``report.md``
and, per axis, ``<axis>_traces.png``, ``<axis>_estimates.png``, ``<axis>_gains.png``,
``<axis>_tracking.png`` and ``<axis>_frf.png`` (``_frf_2.png``... for further chirps), each
only when the recording holds what it shows. ``summary.read_axes`` supplies the per-topic
counts, the block count and continuity, the real-time factor and the deadline misses; this
module adds the series, the tracking metrics per window (``nanopos_controller.metrics``), the
estimate errors and the FRF.

A chirp is found in the reference alone (:func:`detect_chirps`); its FRF ``y/u`` is the
Welch H1 estimate (:func:`frf_welch`) over the sweep and the quiet tail after it, drawn
against the truth model ``G(j 2 pi f) exp(-j pi f T)`` (the zero-order hold's half-sample
delay, as the sample loop's FRF test measures it).
"""
from __future__ import annotations

import dataclasses
import json
import math
import pathlib
import sys
from typing import Callable, NamedTuple

import numpy as np
import yaml
from scipy import signal

from nanopos_common.paths import config_dir
from nanopos_common.stamps import seconds
from nanopos_controller.metrics import iae, ise, itae, max_abs, rms
from nanopos_plant.modal import ModalPlant

from . import plots
from .bag import BagReader, mcap_path, resolve_recording
from .scenario import GRAPH_TOPICS, Scenario, load_scenario
from .summary import AxisSummary, read_axes

__all__ = ["TruthChange", "EstimateError", "Tuning", "ModeSwitch", "TrackingWindow",
           "ChirpSegment", "Frf", "AxisMetrics", "Report", "detect_chirps", "frf_welch",
           "make_report", "run_report"]

_MCAP_MAGIC = b"\x89MCAP0\r\n"
_MODE_NAMES = {0: "closed loop", 1: "open-loop identification"}
_SWEEP_BACKSTEP = math.log(1.05)    # jitter against a sweep's direction, relative
_COHERENT = 0.9                     # coherence above which FRF bins count in the errors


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
class ChirpSegment:
    """A frequency sweep of the reference: array indices ``[start, stop)`` of the recorded
    samples, and the local frequency at its first and last period."""

    start: int
    stop: int
    start_hz: float
    stop_hz: float

    @property
    def band_hz(self) -> tuple[float, float]:
        return min(self.start_hz, self.stop_hz), max(self.start_hz, self.stop_hz)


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
        return self.coherence >= _COHERENT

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


@dataclasses.dataclass
class Report:
    """What ``make_report`` wrote and the metrics it stated."""

    markdown_path: pathlib.Path
    figures: dict             # name -> PNG path
    axes: dict                # namespace -> AxisMetrics
    complete: bool
    problem: str
    messages: int
    last_time_s: float


# --- reading -----------------------------------------------------------------------------


def _stamp_s(msg) -> float:
    return seconds(msg.header.stamp)


class _Estimate(NamedTuple):
    time_s: float
    block: int
    converged: bool
    omega_n_rad_s: float
    zeta: float
    sigma: float
    convergence_ratio: float
    operation_time_s: float
    restarts: int
    method: str


class _AxisRecord:
    """The messages of one axis namespace, gathered in recording order."""

    def __init__(self, namespace: str):
        self.namespace = namespace
        self.sample_time_s = math.nan
        self.block_first: list[int] = []
        self.block_index: list[int] = []
        self.block_mode: list[int] = []
        self.block_scheme: list[str] = []
        self.chunks: dict[str, list] = {"reference": [], "actuator_v": [], "sensor_v": []}
        self.truth: list[TruthChange] = []
        self.estimates: list[_Estimate] = []
        self.tunings: list[Tuning] = []
        self.supervisor: list[tuple] = []
        self.rig_status: dict[str, str] = {}

    def add(self, leaf: str, msg) -> None:
        """Take ``msg`` of the axis topic ``leaf`` (one of :data:`_READ`)."""
        getattr(self, _READ[leaf])(msg)

    def _add_sensor(self, msg) -> None:
        self.sample_time_s = msg.sample_time_s
        self.block_first.append(msg.first_sample)
        self.block_index.append(msg.block)
        self.block_mode.append(msg.mode)
        self.block_scheme.append(msg.scheme)
        for name, chunks in self.chunks.items():
            chunks.append(np.asarray(getattr(msg, name), float))

    def _add_truth(self, msg) -> None:
        try:
            plant = ModalPlant.from_arrays(msg.omega_n_rad_s, msg.zeta, msg.sigma)
        except ValueError as err:
            raise ValueError(f"{self.namespace}/truth at {_stamp_s(msg):.4f} s: {err}") from None
        self.truth.append(TruthChange(_stamp_s(msg), msg.first_sample, plant, msg.reason))

    def _add_estimate(self, msg) -> None:
        self.estimates.append(_Estimate(_stamp_s(msg), msg.block, msg.converged,
                                        msg.omega_n_rad_s, msg.zeta, msg.sigma,
                                        msg.convergence_ratio, msg.operation_time_s,
                                        msg.restarts, msg.method))

    def _add_tuning(self, msg) -> None:
        self.tunings.append(Tuning(_stamp_s(msg), msg.block, msg.scheme, msg.accepted,
                                   msg.reason, dict(zip(msg.names, msg.values)),
                                   msg.estimate.omega_n_rad_s / (2 * math.pi)))

    def _add_mode(self, msg) -> None:
        self.supervisor.append((_stamp_s(msg), msg.block, msg.mode, msg.closed_loop_observer,
                                msg.open_loop_observer, msg.reason))

    def _add_diagnostics(self, msg) -> None:
        for status in msg.status:
            if status.name.endswith("/rig"):
                self.rig_status = {kv.key: kv.value for kv in status.values}

    def samples(self) -> dict[str, np.ndarray]:
        """The concatenated sample arrays, and each sample's index since the run's start."""
        out = {name: np.concatenate(chunks) for name, chunks in self.chunks.items()}
        sizes = [c.size for c in self.chunks["sensor_v"]]
        out["sample_index"] = np.concatenate(
            [first + np.arange(size) for first, size in zip(self.block_first, sizes)])
        return out


# The axis topics the report reads, and the method taking each; others (``scalars``, the
# per-block reduction for live plotters) say nothing the sensor blocks do not.
_READ = {"sensor": "_add_sensor", "truth": "_add_truth", "estimate": "_add_estimate",
         "tuning": "_add_tuning", "mode": "_add_mode", "diagnostics": "_add_diagnostics"}


def _read_records(mcap: pathlib.Path):
    """Per-axis records of the graph's topics (``/<axis>/<topic>`` with the graph's type),
    the reader (completeness) and the last log time in seconds."""
    reader = BagReader(mcap)
    records: dict[str, _AxisRecord] = {}
    last_ns = 0
    for topic, type_name, log_ns, msg in reader.messages():
        last_ns = max(last_ns, log_ns)
        namespace, _, leaf = topic.rpartition("/")
        if namespace and leaf in _READ and GRAPH_TOPICS[leaf] == type_name:
            records.setdefault(namespace, _AxisRecord(namespace)).add(leaf, msg)
    return records, reader, last_ns * 1e-9


def _locate(recording) -> tuple[pathlib.Path, pathlib.Path]:
    """The ``.mcap`` file of a run folder (``RUN/bag``), a recording folder or the file, and
    the run folder it belongs to."""
    mcap = mcap_path(resolve_recording(recording))
    with open(mcap, "rb") as stream:
        head = stream.read(len(_MCAP_MAGIC))
    if head != _MCAP_MAGIC:
        raise ValueError(f"recording {mcap}: not an MCAP file"
                         f"{' (empty file)' if not head else ''}")
    run_dir = mcap.parent.parent if mcap.parent.name == "bag" else mcap.parent
    return mcap, run_dir


# --- chirp and FRF -----------------------------------------------------------------------


def _level_crossings(values: np.ndarray) -> np.ndarray:
    """Fractional sample positions where ``values`` crosses its mid-range level; values within
    rounding of the level count as below it, so that a sweep rising from a quiet stretch at
    that level crosses where it leaves it."""
    span = values.max() - values.min() if values.size else 0.0
    if values.size < 2 or span == 0.0:
        return np.empty(0)
    x = values - 0.5 * (values.max() + values.min())
    x[np.abs(x) <= 1e-3 * span] = 0.0
    above = x > 0
    i = np.nonzero(above[1:] != above[:-1])[0]
    return i + x[i] / (x[i] - x[i + 1])


def _monotone_runs(values: np.ndarray) -> list[tuple[int, int]]:
    """``(first, last)`` index ranges over which ``values`` rises: no step back below the
    run's maximum by more than the jitter allowance."""
    runs, first, peak = [], 0, values[0]
    for i in range(1, values.size):
        if values[i] < peak - _SWEEP_BACKSTEP:
            runs.append((first, i - 1))
            first, peak = i, values[i]
        else:
            peak = max(peak, values[i])
    runs.append((first, values.size - 1))
    return runs


def detect_chirps(reference_v, sample_time_s: float, *, min_ratio: float = 2.0,
                  min_periods: int = 10) -> list[ChirpSegment]:
    """The frequency sweeps of a reference.

    The local frequency is read from the crossings of the reference's mid-range level
    (linearly interpolated between samples), one value per full period,
    ``f_i = 1 / (t_{i+2} - t_i)``. A sweep is a run of periods in which ``f`` moves one way
    (steps back of up to 5 % allowed for interpolation jitter) over at least ``min_periods``
    periods and a frequency ratio of at least ``min_ratio``, no single period making half of
    that ratio (a switch between two fixed frequencies is no sweep).

    Parameters
    ----------
    reference_v : array_like
        The reference, one value per sample.
    sample_time_s : float
        Sampling period.
    min_ratio, min_periods : float, int
        The smallest sweep reported.

    Returns
    -------
    list of ChirpSegment
        In order of their start; empty when the reference does not sweep.
    """
    crossings = _level_crossings(np.asarray(reference_v, float))
    if crossings.size < min_periods + 2:
        return []
    period = crossings[2:] - crossings[:-2]
    log_f = -np.log(period)
    segments = []
    for direction in (1.0, -1.0):
        for first, last in _monotone_runs(direction * log_f):
            ratio = direction * (log_f[last] - log_f[first])
            largest = np.max(direction * np.diff(log_f[first:last + 1]), initial=0.0)
            if last - first + 1 >= min_periods and ratio >= math.log(min_ratio) \
                    and largest <= 0.5 * ratio:
                segments.append(ChirpSegment(
                    int(math.floor(crossings[first])), int(math.ceil(crossings[last + 2])) + 1,
                    1.0 / (period[first] * sample_time_s), 1.0 / (period[last] * sample_time_s)))
    return sorted(segments, key=lambda s: s.start)


def frf_welch(actuator_v, sensor_v, sample_time_s: float, *, nperseg: int | None = None):
    """The H1 estimate ``y/u = P_uy / P_uu`` of Welch's averaged (cross) spectra.

    Parameters
    ----------
    actuator_v, sensor_v : array_like
        Input ``u`` and output ``y`` over the same samples.
    sample_time_s : float
        Sampling period.
    nperseg : int, optional
        Samples per Hann-windowed segment (50 % overlap); default the power of two nearest
        to half the record (at least 256, at most the record): two or three segments, fine
        enough to resolve a lightly damped mode of a sweep some 0.1 s long.

    Returns
    -------
    frequency_hz, response, coherence : numpy.ndarray
        Bin frequencies, complex ``y/u`` and the magnitude-squared coherence.
    """
    u, y = np.asarray(actuator_v, float), np.asarray(sensor_v, float)
    if nperseg is None:
        nperseg = min(u.size, max(256, 2 ** round(math.log2(max(u.size, 2) / 2))))
    fs_hz = 1.0 / sample_time_s
    frequency_hz, p_uy = signal.csd(u, y, fs=fs_hz, nperseg=nperseg)
    _, p_uu = signal.welch(u, fs=fs_hz, nperseg=nperseg)
    _, coherence = signal.coherence(u, y, fs=fs_hz, nperseg=nperseg)
    with np.errstate(divide="ignore", invalid="ignore"):
        return frequency_hz, p_uy / p_uu, coherence


def _truth_at_sample(truth: list[TruthChange], sample: int) -> TruthChange | None:
    held = [t for t in truth if t.first_sample <= sample]
    return held[-1] if held else (truth[0] if truth else None)


def _truth_at_time(truth: list[TruthChange], time_s: float) -> TruthChange | None:
    held = [t for t in truth if t.time_s <= time_s + 1e-12]
    return held[-1] if held else None


def _chirp_frf(samples, segment: ChirpSegment, sample_time_s: float,
               truth: list[TruthChange]) -> Frf | None:
    """The FRF over the sweep and the quiet after it (until the reference's next level
    crossing, at most a quarter of the sweep's length), against the truth at its start."""
    reference = samples["reference"]
    later = _level_crossings(reference)
    later = later[later > segment.stop]
    limit = segment.stop + (segment.stop - segment.start) // 4
    stop = int(min(limit, reference.size, later[0] if later.size else reference.size))
    first = int(samples["sample_index"][segment.start])
    held = _truth_at_sample(truth, first)
    if held is None:
        return None
    window = slice(segment.start, stop)
    frequency_hz, response, coherence = frf_welch(samples["actuator_v"][window],
                                                  samples["sensor_v"][window], sample_time_s)
    low_hz, high_hz = segment.band_hz
    band = (frequency_hz >= low_hz) & (frequency_hz <= high_hz) & np.isfinite(response)
    if not band.any():
        return None
    f_hz = frequency_hz[band]
    model = held.plant.frequency_response(f_hz) * np.exp(-1j * math.pi * f_hz * sample_time_s)
    last = int(samples["sample_index"][stop - 1])
    changed = any(first < t.first_sample <= last for t in truth)
    return Frf(segment, stop, f_hz, response[band], coherence[band], model, held, changed)


# --- metrics -----------------------------------------------------------------------------


def _estimate_errors(record: _AxisRecord) -> list[EstimateError]:
    out = []
    for e in record.estimates:
        if not e.converged:
            continue
        held = _truth_at_time(record.truth, e.time_s)
        mode = held.plant.modes[0] if held else None
        out.append(EstimateError(
            e.time_s, e.block, e.omega_n_rad_s / (2 * math.pi),
            mode.omega_n_rad_s / (2 * math.pi) if mode else math.nan, e.zeta,
            mode.zeta if mode else math.nan, e.sigma, mode.sigma if mode else math.nan,
            e.operation_time_s, e.convergence_ratio, e.restarts))
    return out


def _mode_name(mode: int) -> str:
    return _MODE_NAMES.get(mode, f"mode {mode}")


def _mode_switches(record: _AxisRecord) -> list[ModeSwitch]:
    """The supervisor's mode changes and the rig's mode and law changes, by time."""
    t_s = record.sample_time_s
    out = []
    previous = record.block_mode[0]
    for time_s, block, mode, l_c, l_o, reason in record.supervisor:
        if mode != previous:
            out.append(ModeSwitch(time_s, block, "supervisor",
                                  f"{_mode_name(previous)} -> {_mode_name(mode)} "
                                  f"(L_c {l_c:.3g}, L_o {l_o:.3g})", reason))
            previous = mode
    for k in range(1, len(record.block_first)):
        time_s = record.block_first[k] * t_s
        for kind, values, name in (("mode", record.block_mode, _mode_name),
                                   ("law", record.block_scheme, str)):
            if values[k] != values[k - 1]:
                out.append(ModeSwitch(time_s, record.block_index[k], "rig",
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


def _tracking_windows(samples, sample_time_s: float,
                      truth: list[TruthChange]) -> list[TrackingWindow]:
    """The whole run, then each stretch with one plant."""
    error = samples["sensor_v"] - samples["reference"]
    index = samples["sample_index"]
    windows = [_window("whole run", error, 0, error.size, sample_time_s, index)]
    starts = [int(np.searchsorted(index, t.first_sample)) for t in truth]
    if len(truth) > 1:
        for i, held in enumerate(truth):
            stop = starts[i + 1] if i + 1 < len(truth) else error.size
            if stop > starts[i]:
                windows.append(_window(f"plant {i + 1}: f1 {held.f1_hz:.1f} Hz", error,
                                       starts[i], stop, sample_time_s, index))
    return windows


def _unique(values) -> list:
    return list(dict.fromkeys(values))


def _axis_metrics(record: _AxisRecord, samples, whole: AxisSummary) -> AxisMetrics:
    t_s = record.sample_time_s
    frfs = [_chirp_frf(samples, segment, t_s, record.truth)
            for segment in detect_chirps(samples["reference"], t_s)]
    return AxisMetrics(
        namespace=record.namespace, blocks=whole.blocks,
        block_size=record.chunks["sensor_v"][0].size,
        sample_time_s=t_s, duration_s=whole.duration_s, continuous=whole.continuous,
        gaps=whole.gaps, real_time_factor=whole.real_time_factor,
        deadline_misses=whole.deadline_misses, rig_status=record.rig_status,
        schemes=_unique(record.block_scheme), truth=record.truth,
        estimates_total=len(record.estimates),
        estimate_methods=_unique(e.method for e in record.estimates),
        restarts=record.estimates[-1].restarts if record.estimates else 0,
        estimates=_estimate_errors(record), tunings=record.tunings,
        mode_switches=_mode_switches(record),
        tracking=_tracking_windows(samples, t_s, record.truth),
        frfs=[f for f in frfs if f is not None])


# --- figures -----------------------------------------------------------------------------


def _events(metrics: AxisMetrics, sample_index: np.ndarray) -> plots.PlotEvents:
    t_s = metrics.sample_time_s
    return plots.PlotEvents(
        payload_s=[t.time_s for t in metrics.truth if t.first_sample > sample_index[0]],
        mode_s=_unique(m.time_s for m in metrics.mode_switches if m.source == "rig"),
        tuning_s=[t.time_s for t in metrics.tunings if t.accepted],
        chirp_spans_s=[(sample_index[f.segment.start] * t_s,
                        (sample_index[f.window_stop - 1] + 1) * t_s) for f in metrics.frfs])


def _gain_series(tunings: list[Tuning], initial: dict):
    """Varying gains at accepted and refused tunings; the constant ones by name."""
    names = _unique(n for t in tunings for n in t.gains)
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


def _initial_tuning(params: dict, namespace: str) -> dict:
    rig = params.get(f"{namespace}/rig", {})
    names, values = rig.get("tuning_names") or [], rig.get("tuning_values") or []
    return {n: float(v) for n, v in zip(names, values) if isinstance(v, (int, float))}


def _block_rms(error_v: np.ndarray, record: _AxisRecord) -> np.ndarray:
    sizes = np.array([c.size for c in record.chunks["sensor_v"]])
    offsets = np.concatenate([[0], np.cumsum(sizes)[:-1]])
    return np.sqrt(np.add.reduceat(error_v**2, offsets) / sizes)


def _figures(metrics: AxisMetrics, record: _AxisRecord, samples, params: dict,
             out_dir: pathlib.Path, say) -> dict[str, pathlib.Path]:
    """Draw and save every figure the axis's data supports."""
    axis = metrics.namespace.strip("/").replace("/", "_") or "root"
    t_s = metrics.sample_time_s
    time_s = samples["sample_index"] * t_s
    end_s = time_s[-1] + t_s
    events = _events(metrics, samples["sample_index"])
    drawn: dict[str, object] = {}
    drawn["traces"] = lambda: plots.plot_traces(
        time_s, samples["reference"], samples["sensor_v"], samples["actuator_v"], events,
        f"{metrics.namespace}: reference, sensor and actuator")
    if record.estimates and record.truth:
        drawn["estimates"] = lambda: _estimate_figure(metrics, record, events, end_s)
    initial = _initial_tuning(params, metrics.namespace)
    varying, _, (acc, ref, acc_t, ref_t) = _gain_series(metrics.tunings, initial)
    if varying:
        drawn["gains"] = lambda: plots.plot_gains(
            acc_t, acc, ref_t, ref, initial, events, end_s,
            f"{metrics.namespace}: controller gains ({', '.join(metrics.schemes)})")
    error = samples["sensor_v"] - samples["reference"]
    drawn["tracking"] = lambda: plots.plot_tracking_error(
        time_s, error, np.array(record.block_first) * t_s, _block_rms(error, record), events,
        f"{metrics.namespace}: tracking error")
    for i, frf in enumerate(metrics.frfs):
        drawn["frf" if i == 0 else f"frf_{i + 1}"] = lambda frf=frf: _frf_figure(metrics, frf)
    paths = {}
    for kind, draw in drawn.items():
        name = f"{axis}_{kind}"
        say(f"report: {metrics.namespace}: plotting {kind}")
        paths[name] = out_dir / f"{name}.png"
        plots.save_figure(draw(), paths[name])
    return paths


def _estimate_figure(metrics: AxisMetrics, record: _AxisRecord, events, end_s: float):
    column = {name: np.array([getattr(e, name) for e in record.estimates], float)
              for name in ("time_s", "omega_n_rad_s", "zeta", "sigma", "convergence_ratio")}
    converged = np.array([e.converged for e in record.estimates], bool)
    estimated = {"f1_hz": column["omega_n_rad_s"][converged] / (2 * math.pi),
                 "zeta": column["zeta"][converged], "sigma_rad_s": column["sigma"][converged]}
    modes = [t.plant.modes[0] for t in metrics.truth]
    truth = {"f1_hz": np.array([m.omega_n_rad_s / (2 * math.pi) for m in modes]),
             "zeta": np.array([m.zeta for m in modes]),
             "sigma_rad_s": np.array([m.sigma for m in modes])}
    return plots.plot_estimates(
        column["time_s"], column["convergence_ratio"], converged, estimated,
        np.array([t.time_s for t in metrics.truth]), truth, events, end_s,
        f"{metrics.namespace}: mode-1 estimates ({', '.join(metrics.estimate_methods)}) "
        "against the truth")


def _frf_figure(metrics: AxisMetrics, frf: Frf):
    seg = frf.segment
    return plots.plot_frf(
        frf.frequency_hz, frf.response, frf.coherence, frf.model_response,
        f"truth G(j2πf)·e^(-jπfT), f1 {frf.truth.f1_hz:.1f} Hz",
        f"{metrics.namespace}: FRF y/u over the chirp {seg.start_hz:.0f} -> "
        f"{seg.stop_hz:.0f} Hz")


# --- parameters and scenario -------------------------------------------------------------


def _read_params(run_dir: pathlib.Path) -> tuple[dict, dict]:
    """``RUN/params/*.yaml``: the texts by file name and the parameters by node name."""
    texts, params = {}, {}
    folder = run_dir / "params"
    for path in sorted(folder.glob("*.yaml")) if folder.is_dir() else []:
        texts[path.name] = path.read_text()
        try:
            data = yaml.safe_load(texts[path.name])
        except yaml.YAMLError:
            continue
        for node, body in (data.items() if isinstance(data, dict) else []):
            if isinstance(body, dict) and isinstance(body.get("ros__parameters"), dict):
                params[node] = body["ros__parameters"]
    return texts, params


def _normalised(value):
    """Numbers as floats, JSON text (the rig's reference and events) parsed."""
    if isinstance(value, str) and value[:1] in ("{", "["):
        try:
            return _normalised(json.loads(value))
        except json.JSONDecodeError:
            return value
    if isinstance(value, dict):
        return {k: _normalised(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_normalised(v) for v in value]
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        return float(value)
    return value


def _same_parameters(expected: dict, found: dict) -> bool:
    """Equal apart from ``duration_s`` (``--duration`` overrides it)."""
    keys = (set(expected) | set(found)) - {"duration_s"}
    return all(_normalised(expected.get(k)) == _normalised(found.get(k)) for k in keys)


def _matching_scenario(params: dict) -> Scenario | None:
    """The scenario of ``config/scenarios`` whose node parameters are the run's."""
    nodes = {k: v for k, v in params.items() if k != "/recorder"}
    try:
        files = sorted((config_dir() / "scenarios").glob("*.yaml"))
    except FileNotFoundError:
        return None
    for path in files:
        try:
            scenario = load_scenario(path)
        except ValueError:
            continue
        expected = {f"{n.namespace}/{n.name}": n.parameters for n in scenario.nodes}
        if expected.keys() == nodes.keys() and all(
                _same_parameters(expected[k], nodes[k]) for k in nodes):
            return scenario
    return None


# --- markdown ----------------------------------------------------------------------------


def _cell(text) -> str:
    return str(text).replace("|", "\\|").replace("\n", " ")


def _table(header: list[str], rows: list[list]) -> list[str]:
    lines = ["| " + " | ".join(header) + " |", "|" + " --- |" * len(header)]
    lines += ["| " + " | ".join(_cell(c) for c in row) + " |" for row in rows]
    return lines + [""]


def _figure_link(figures: dict, name: str, caption: str) -> list[str]:
    return [f"![{caption}]({figures[name].name})", ""] if name in figures else []


def _md_recording(mcap, counts, reader, last_time_s) -> list[str]:
    total = sum(counts.values())
    lines = ["## Recording", "", f"`{mcap}`: {total} messages on {len(counts)} topics."]
    if reader.complete:
        lines.append("The file is complete (summary and footer present).")
    else:
        lines.append(f"**Incomplete recording**: recovered {total} messages up to "
                     f"t = {last_time_s:.4f} s; {reader.problem}.")
    return lines + [""] + _table(["topic", "messages"], [[f"`{t}`", n]
                                                         for t, n in sorted(counts.items())])


def _md_scenario(run_dir, params, axes: dict) -> list[str]:
    lines = ["## Scenario", ""]
    scenario = _matching_scenario(params) if params else None
    if scenario is not None:
        lines.append(f"- scenario `{scenario.name}` (its parameters match "
                     f"config/scenarios/{scenario.name}.yaml): {scenario.description}")
    elif params:
        lines.append("- scenario: the run's parameters match no file in config/scenarios "
                     "(a custom or changed scenario)")
    else:
        lines.append("- scenario: not identified (the recording carries no scenario name "
                     "and the run folder has no params/)")
    lines.append(f"- run folder `{run_dir}`")
    for namespace, m in axes.items():
        rig = params.get(f"{namespace}/rig", {})
        lines.append(
            f"- {namespace}: {m.duration_s:.4f} s simulated, sample rate "
            f"{1 / m.sample_time_s:.0f} Hz, {m.block_size} samples a block, "
            f"law(s) run: {', '.join(m.schemes)}, estimator: "
            f"{', '.join(m.estimate_methods) or 'none recorded'}"
            + "".join(f", {key} {rig[key]}" for key in
                      ("plant_preset", "pacing", "seed", "reference", "events") if key in rig))
    return lines + [""]


def _md_timing(m: AxisMetrics) -> list[str]:
    status = m.rig_status
    wall = f", {float(status['wall_time_s']):.2f} s wall" if "wall_time_s" in status else ""
    return [f"- {m.blocks} blocks of {m.block_size} samples, {m.duration_s:.4f} s simulated"
            f"{wall}; real-time factor {m.real_time_factor:.3g} (the rig's last diagnostics)"
            f"; {m.deadline_misses} deadline misses; lockstep wait "
            f"{status.get('lockstep_wait_s', 'n/a')} s; peer time-outs "
            f"{status.get('peer_timeouts', 'n/a')}",
            f"- sample continuity: {'ok' if m.continuous else f'BROKEN, {m.gaps} gaps'}", ""]


def _md_truth(m: AxisMetrics) -> list[str]:
    rows = [[f"{t.time_s:.4f}", t.first_sample,
             ", ".join(f"{mode.omega_n_rad_s / (2 * math.pi):.1f}" for mode in t.plant.modes),
             f"{t.plant.modes[0].zeta:.4g}", f"{t.plant.modes[0].sigma:.4g}",
             f"{t.plant.static_gain:.4g}", t.reason] for t in m.truth]
    if not rows:
        return ["No truth messages recorded.", ""]
    return _table(["t (s)", "first sample", "mode frequencies (Hz)", "ζ1", "σ1 (rad/s)",
                   "static gain (V/V)", "reason"], rows)


def _md_estimate_windows(m: AxisMetrics) -> list[str]:
    """Per plant: how soon and how well the estimator found it, and the first retune."""
    lines = []
    for i, held in enumerate(m.truth):
        until = m.truth[i + 1].time_s if i + 1 < len(m.truth) else math.inf
        inside = [e for e in m.estimates if held.time_s <= e.time_s < until]
        retunes = [t for t in m.tunings if t.accepted and held.time_s <= t.time_s < until]
        text = (f"- plant {i + 1} (f1 {held.f1_hz:.1f} Hz from {held.time_s:.4f} s): "
                f"{len(inside)} converged estimates")
        if inside:
            errors = np.abs([e.f1_error_pct for e in inside])
            text += (f", first after {(inside[0].time_s - held.time_s) * 1e3:.1f} ms "
                     f"({inside[0].f1_error_pct:+.2f} % in f1), median |f1 error| "
                     f"{np.median(errors):.2f} %, last {inside[-1].f1_error_pct:+.2f} %")
        if retunes:
            delay_ms = (retunes[0].time_s - held.time_s) * 1e3
            text += f"; first accepted tuning after {delay_ms:.1f} ms"
        lines.append(text)
    return lines


def _md_estimates(m: AxisMetrics, figures, axis: str) -> list[str]:
    lines = ["### Estimates against the truth", ""]
    if not m.estimates_total:
        return lines + ["No estimates recorded.", ""]
    lines.append(f"- {len(m.estimates)} converged of {m.estimates_total} answers "
                 f"({', '.join(m.estimate_methods)}), {m.restarts} re-initiations")
    if m.estimates:
        op_ms = np.array([e.operation_time_s for e in m.estimates]) * 1e3
        lines.append(f"- operation time: min {op_ms.min():.2f} ms, median "
                     f"{np.median(op_ms):.2f} ms, max {op_ms.max():.2f} ms")
    lines += _md_estimate_windows(m) + [""]
    rows = [[f"{e.time_s:.4f}", e.block, f"{e.f1_hz:.2f}", f"{e.true_f1_hz:.2f}",
             f"{e.f1_error_pct:+.2f}", f"{e.zeta:.4g}", f"{e.true_zeta:.4g}",
             f"{e.zeta_error_pct:+.1f}", f"{e.sigma_rad_s:.5g}", f"{e.true_sigma_rad_s:.5g}",
             f"{e.sigma_error_pct:+.2f}", f"{e.operation_time_s * 1e3:.2f}",
             f"{e.convergence_ratio:.3g}", e.restarts] for e in m.estimates]
    if rows:
        lines += _table(["t (s)", "block", "f1 (Hz)", "true f1 (Hz)", "f1 error (%)", "ζ1",
                         "true ζ1", "ζ1 error (%)", "σ1 (rad/s)", "true σ1 (rad/s)",
                         "σ1 error (%)", "operation time (ms)", "convergence ratio",
                         "restarts"], rows)
    return lines + _figure_link(figures, f"{axis}_estimates", "estimates against the truth")


def _md_tunings(m: AxisMetrics, params, figures, axis: str) -> list[str]:
    lines = ["### Tunings", ""]
    if not m.tunings:
        return lines + ["No tunings recorded.", ""]
    varying, constant, _ = _gain_series(m.tunings, _initial_tuning(params, m.namespace))
    accepted = sum(t.accepted for t in m.tunings)
    lines.append(f"- {accepted} accepted, {len(m.tunings) - accepted} refused")
    if constant:
        lines.append("- the same in every tuning: " + ", ".join(
            f"{n} = {v:.4g} {plots.gain_unit(n)}" for n, v in constant.items()))
    rows = [[f"{t.time_s:.4f}", t.block, t.scheme, "accepted" if t.accepted else "REFUSED",
             f"{t.from_f1_hz:.1f}",
             ", ".join(f"{n} {t.gains[n]:.5g}" for n in varying if n in t.gains) or "-",
             t.reason] for t in m.tunings]
    header = ["t (s)", "block", "scheme", "result", "from f1 (Hz)",
              "gains (" + ", ".join(f"{n}: {plots.gain_unit(n)}" for n in varying) + ")",
              "reason"]
    return lines + [""] + _table(header, rows) + _figure_link(figures, f"{axis}_gains",
                                                              "controller gains")


def _md_modes(m: AxisMetrics) -> list[str]:
    lines = ["### Mode switches", ""]
    if not m.mode_switches:
        return lines + [f"None: the rig ran in one mode and one law all run "
                        f"({', '.join(m.schemes)}).", ""]
    rows = [[f"{s.time_s:.4f}", s.block, s.source, s.change, s.reason or "-"]
            for s in m.mode_switches]
    return lines + _table(["t (s)", "block", "source", "change", "reason"], rows)


def _md_tracking(m: AxisMetrics, figures, axis: str) -> list[str]:
    rows = [[w.label, f"{w.start_s:.4f}-{w.stop_s:.4f}", f"{w.ise_v2_s:.4g}",
             f"{w.iae_v_s:.4g}", f"{w.itae_v_s2:.4g}", f"{w.rms_v * 1e3:.4g}",
             f"{w.max_abs_v * 1e3:.4g}"] for w in m.tracking]
    return (["### Tracking error e = y - r", "",
             "ITAE weights |e| by the time since the window's start.", ""]
            + _table(["window", "time (s)", "ISE (V²·s)", "IAE (V·s)", "ITAE (V·s²)",
                      "e_rms (mV)", "e_m (mV)"], rows)
            + _figure_link(figures, f"{axis}_tracking", "tracking error"))


def _md_frf(m: AxisMetrics, figures, axis: str) -> list[str]:
    lines = ["### Frequency response from chirps", ""]
    if not m.frfs:
        return lines + ["No chirp (frequency sweep) in the reference.", ""]
    for i, frf in enumerate(m.frfs):
        seg, t_s = frf.segment, m.sample_time_s
        lines.append(
            f"- chirp {seg.start_hz:.1f} -> {seg.stop_hz:.1f} Hz over "
            f"{seg.start * t_s:.4f}-{seg.stop * t_s:.4f} s (record samples {seg.start}-"
            f"{seg.stop}); FRF window to {frf.window_stop * t_s:.4f} s; |y/u| peak at "
            f"{frf.peak_hz:.1f} Hz (model {frf.model_peak_hz:.1f} Hz on the same bins, truth "
            f"f1 {frf.truth.f1_hz:.1f} Hz); median error against the model where coherence "
            f">= {_COHERENT}: {frf.magnitude_error_db:.2f} dB, {frf.phase_error_deg:.2f} deg"
            + ("; the plant changed inside the window" if frf.plant_changed else ""))
        lines.append("")
        lines += _figure_link(figures, f"{axis}_frf" if i == 0 else f"{axis}_frf_{i + 1}",
                              "frequency response")
    return lines


def _md_axis(m: AxisMetrics, params, figures) -> list[str]:
    axis = m.namespace.strip("/").replace("/", "_") or "root"
    return ([f"## Axis {m.namespace}", ""] + _md_timing(m)
            + _figure_link(figures, f"{axis}_traces", "traces")
            + ["### Plant (truth)", ""] + _md_truth(m)
            + _md_estimates(m, figures, axis) + _md_tunings(m, params, figures, axis)
            + _md_modes(m) + _md_tracking(m, figures, axis) + _md_frf(m, figures, axis))


def _md_params(texts: dict, run_dir: pathlib.Path) -> list[str]:
    if not texts:
        return []
    lines = ["## Node parameters", "", f"From `{run_dir / 'params'}`.", ""]
    for name, text in texts.items():
        lines += [f"`{name}`:", "", "```yaml", text.rstrip(), "```", ""]
    return lines


# --- entry points ------------------------------------------------------------------------


def make_report(recording, out_dir=None, *,
                progress: Callable[[str], None] | None = None) -> Report:
    """Write ``report.md`` and the PNG figures of a recording.

    Parameters
    ----------
    recording : path
        A run folder (holding ``bag/``), a recording folder or its ``.mcap`` file.
    out_dir : path, optional
        Where to write; default ``report/`` in the run folder.
    progress : callable, optional
        Called with one line of text at each stage.

    Returns
    -------
    Report
        The paths written and the metrics stated.

    Raises
    ------
    ValueError
        With a one-line reason: no such path, not an MCAP file, no messages or no sensor
        blocks.
    """
    say = progress or (lambda text: None)
    mcap, run_dir = _locate(recording)
    say(f"report: reading {mcap}")
    summaries, counts, _ = read_axes(mcap)
    records, reader, last_time_s = _read_records(mcap)
    if not reader.count:
        raise ValueError(f"recording {mcap}: no messages"
                         + (f" ({reader.problem})" if reader.problem else ""))
    records = {ns: r for ns, r in records.items() if r.block_first}
    if not records:
        raise ValueError(f"recording {mcap}: no sensor blocks (no /<axis>/sensor messages) "
                         f"in {reader.count} messages")
    out = pathlib.Path(out_dir) if out_dir is not None else run_dir / "report"
    out.mkdir(parents=True, exist_ok=True)
    texts, params = _read_params(run_dir)
    axes, figures = {}, {}
    for namespace, record in records.items():
        say(f"report: {namespace}: metrics")
        samples = record.samples()
        axes[namespace] = _axis_metrics(record, samples, summaries[namespace])
        figures.update(_figures(axes[namespace], record, samples, params, out, say))
    lines = [f"# Run report: {run_dir.name}", ""]
    lines += _md_recording(mcap, counts, reader, last_time_s)
    lines += _md_scenario(run_dir, params, axes)
    for metrics in axes.values():
        lines += _md_axis(metrics, params, figures)
    lines += _md_params(texts, run_dir)
    markdown = out / "report.md"
    markdown.write_text("\n".join(lines))
    say(f"report: wrote {markdown}")
    return Report(markdown, figures, axes, reader.complete, reader.problem, reader.count,
                  last_time_s)


def run_report(recording, out_dir=None) -> int:
    """``nanopos report RUN [--out DIR]``: :func:`make_report` with its progress on stdout and
    a one-line error on stderr; the exit code (2 on an error)."""
    try:
        report = make_report(recording, out_dir, progress=lambda text: print(text, flush=True))
    except (ValueError, OSError) as err:
        print(f"error: report: {err}", file=sys.stderr)
        return 2
    if not report.complete:
        print(f"warning: {report.problem}", file=sys.stderr)
    print(f"{report.markdown_path} ({len(report.figures)} figures)")
    return 0
