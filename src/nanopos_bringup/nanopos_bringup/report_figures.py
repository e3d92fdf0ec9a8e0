"""The figures of ``nanopos report`` for one axis (:func:`axis_figures`): which of the
``plots`` figures the axis's data supports, drawn from its metrics and samples and saved as
``<axis>_<kind>.png``.

Traces (r, y over u), estimates against the truth, the gains that vary, the tracking error over
its RMS per block, and one Bode plot per chirp; time plots mark plant changes, the rig's mode
switches, accepted tunings and the chirps' FRF windows (docs/report.md, "Figures").
"""
from __future__ import annotations

import math
import pathlib

import numpy as np

from . import plots
from .recording import AxisRecording
from .report_metrics import AxisMetrics, Frf, gain_series, unique
from .run_parameters import initial_tuning

__all__ = ["axis_figures", "axis_file_name"]


def axis_file_name(namespace: str) -> str:
    """The figures' file name prefix of an axis: ``/x`` -> ``x``, ``/a/b`` -> ``a_b``."""
    return namespace.strip("/").replace("/", "_") or "root"


def _events(metrics: AxisMetrics, sample_index: np.ndarray) -> plots.PlotEvents:
    t_s = metrics.sample_time_s
    return plots.PlotEvents(
        payload_s=[t.time_s for t in metrics.truth if t.first_sample > sample_index[0]],
        mode_s=unique(m.time_s for m in metrics.mode_switches if m.source == "rig"),
        tuning_s=[t.time_s for t in metrics.tunings if t.accepted],
        chirp_spans_s=[(sample_index[f.segment.start] * t_s,
                        (sample_index[f.window_stop - 1] + 1) * t_s) for f in metrics.frfs])


def _block_rms(error_v: np.ndarray, sizes: np.ndarray) -> np.ndarray:
    offsets = np.concatenate([[0], np.cumsum(sizes)[:-1]])
    return np.sqrt(np.add.reduceat(error_v**2, offsets) / sizes)


def axis_figures(metrics: AxisMetrics, axis: AxisRecording, params: dict,
                 out_dir: pathlib.Path, say) -> dict[str, pathlib.Path]:
    """Draw and save every figure the axis's data supports; ``{name: path}`` with names
    ``<axis>_<kind>``. ``params``: the run's node parameters (the rig's initial tuning),
    ``say``: called with a line of progress before each figure."""
    prefix = axis_file_name(metrics.namespace)
    t_s = metrics.sample_time_s
    sample_index = axis.sample_index
    time_s = sample_index * t_s
    end_s = time_s[-1] + t_s
    events = _events(metrics, sample_index)
    drawn: dict[str, object] = {}
    drawn["traces"] = lambda: plots.plot_traces(
        time_s, axis.reference, axis.sensor_v, axis.actuator_v, events,
        f"{metrics.namespace}: reference, sensor and actuator")
    if axis.estimates and axis.truth:
        drawn["estimates"] = lambda: _estimate_figure(metrics, axis, events, end_s)
    initial = initial_tuning(params, metrics.namespace)
    varying, _, (acc, ref, acc_t, ref_t) = gain_series(metrics.tunings, initial)
    if varying:
        drawn["gains"] = lambda: plots.plot_gains(
            acc_t, acc, ref_t, ref, initial, events, end_s,
            f"{metrics.namespace}: controller gains ({', '.join(metrics.schemes)})")
    error = axis.sensor_v - axis.reference
    drawn["tracking"] = lambda: plots.plot_tracking_error(
        time_s, error, axis.block_first_sample * t_s, _block_rms(error, axis.block_samples),
        events, f"{metrics.namespace}: tracking error")
    for i, frf in enumerate(metrics.frfs):
        drawn["frf" if i == 0 else f"frf_{i + 1}"] = lambda frf=frf: _frf_figure(metrics, frf)
    paths = {}
    for kind, draw in drawn.items():
        name = f"{prefix}_{kind}"
        say(f"report: {metrics.namespace}: plotting {kind}")
        paths[name] = out_dir / f"{name}.png"
        plots.save_figure(draw(), paths[name])
    return paths


def _estimate_figure(metrics: AxisMetrics, axis: AxisRecording, events, end_s: float):
    column = {name: np.array([getattr(e, name) for e in axis.estimates], float)
              for name in ("time_s", "omega_n_rad_s", "zeta", "sigma", "convergence_ratio")}
    converged = np.array([e.converged for e in axis.estimates], bool)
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


