"""The figures of ``nanopos report``: one function per figure, each returning a matplotlib
``Figure`` drawn on the Agg canvas (no pyplot, no global backend switch).

Every axis carries a unit; legends sit outside the axes (below them, in the figure margin), so
that they never cover data. Times are simulation seconds; voltages are sensor or amplifier-input
volts as recorded, tracking errors millivolts.
"""
from __future__ import annotations

import dataclasses
from typing import Mapping, Sequence

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Patch
from matplotlib.ticker import FuncFormatter

from nanopos_controller.laws import gain_units

__all__ = ["PlotEvents", "gain_unit", "plot_traces", "plot_estimates", "plot_gains",
           "plot_tracking_error", "plot_frf", "save_figure"]

_WIDTH_IN = 10.0
_ROW_IN = 2.3
_DPI = 110
_EVENT_STYLES = {
    "payload": {"color": "tab:red", "linestyle": "--", "linewidth": 1.2},
    "mode": {"color": "tab:purple", "linestyle": "-.", "linewidth": 1.2},
}
# Tunings can come every few blocks: a caret hanging from the top spine each, inside the
# axes' 5 % margin, instead of a line across the data.
_TUNING_STYLE = {"color": "tab:green", "linestyle": "", "marker": 7, "markersize": 7}
_EVENT_LABELS = {"payload": "plant change (truth)", "mode": "mode switch",
                 "tuning": "accepted tuning"}
_CHIRP_STYLE = {"color": "gold", "alpha": 0.25}
_GAIN_UNITS = gain_units()   # every law's parameter units, from its record
_SUFFIX_UNITS = (("_rad_s", "rad/s"), ("_hz", "Hz"), ("_s", "s"), ("_v", "V"))


@dataclasses.dataclass(frozen=True)
class PlotEvents:
    """Times (simulation seconds) marked on the time plots, and the chirps' FRF windows as
    ``(start_s, stop_s)`` spans."""

    payload_s: Sequence[float] = ()
    mode_s: Sequence[float] = ()
    tuning_s: Sequence[float] = ()
    chirp_spans_s: Sequence[tuple[float, float]] = ()

    def items(self):
        return (("payload", self.payload_s), ("mode", self.mode_s), ("tuning", self.tuning_s))


def gain_unit(name: str) -> str:
    """The unit of a tuning value by its name (IRC and open-loop gains, or a unit suffix)."""
    if name in _GAIN_UNITS:
        return _GAIN_UNITS[name]
    for suffix, unit in _SUFFIX_UNITS:
        if name.endswith(suffix):
            return unit
    return "unit not recorded"


def _figure(rows: int, title: str):
    """A figure of ``rows`` axes stacked over one shared x axis, on the Agg canvas."""
    fig = Figure(figsize=(_WIDTH_IN, 1.2 + _ROW_IN * rows), dpi=_DPI, layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(rows, 1, sharex=True, squeeze=False)[:, 0]
    fig.suptitle(title)
    for ax in axes:
        ax.grid(True, alpha=0.3)
    return fig, axes


def _mark_events(axes, events: PlotEvents) -> list[Line2D]:
    """Vertical lines at plant changes and mode switches, carets at the top for accepted
    tunings and shaded chirp windows on every axes; legend handles for the kinds present."""
    handles = []
    for ax in axes:
        for start_s, stop_s in events.chirp_spans_s:
            ax.axvspan(start_s, stop_s, zorder=0, linewidth=0, **_CHIRP_STYLE)
    if len(events.chirp_spans_s):
        handles.append(Patch(label="chirp (FRF window)", **_CHIRP_STYLE))
    for kind, times in events.items():
        if not len(times):
            continue
        for ax in axes:
            if kind == "tuning":
                ax.plot(times, np.ones(len(times)), transform=ax.get_xaxis_transform(),
                        clip_on=False, zorder=3, **_TUNING_STYLE)
            else:
                for t in times:
                    ax.axvline(t, alpha=0.8, zorder=1, **_EVENT_STYLES[kind])
        style = _TUNING_STYLE if kind == "tuning" else _EVENT_STYLES[kind]
        handles.append(Line2D([], [], label=_EVENT_LABELS[kind], **style))
    return handles


def _outside_legend(fig, handles) -> None:
    if handles:
        fig.legend(handles=handles, loc="outside lower center", ncol=min(len(handles), 5),
                   frameon=False)


def plot_traces(time_s, reference_v, sensor_v, actuator_v, events: PlotEvents,
                title: str) -> Figure:
    """Reference and sensor reading over the actuator voltage, events marked."""
    fig, (top, bottom) = _figure(2, title)
    handles = [top.plot(time_s, reference_v, color="tab:gray", linewidth=1.0,
                        label="reference r")[0],
               top.plot(time_s, sensor_v, color="tab:blue", linewidth=0.8,
                        label="sensor y")[0],
               bottom.plot(time_s, actuator_v, color="tab:orange", linewidth=0.8,
                           label="actuator u")[0]]
    handles += _mark_events((top, bottom), events)
    top.set_ylabel("r, y (V)")
    bottom.set_ylabel("u (V)")
    bottom.set_xlabel("time (s)")
    bottom.set_xlim(time_s[0], time_s[-1])
    _outside_legend(fig, handles)
    return fig


def plot_estimates(estimate_time_s, convergence_ratio, converged, estimated: Mapping,
                   truth_time_s, truth: Mapping, events: PlotEvents, end_s: float,
                   title: str) -> Figure:
    """Mode-1 estimates against the truth, and the convergence ratio of every answer.

    ``estimated`` and ``truth`` map ``f1_hz``, ``zeta`` and ``sigma_rad_s`` to arrays: the
    converged estimates at ``estimate_time_s[converged]``, the truth at each of its changes.
    """
    fig, axes = _figure(4, title)
    rows = (("f1_hz", "f₁ (Hz)"), ("zeta", "ζ₁ (dimensionless)"),
            ("sigma_rad_s", "σ₁ (rad/s)"))
    t_conv = np.asarray(estimate_time_s)[np.asarray(converged, bool)]
    truth_t = np.append(truth_time_s, end_s)
    for ax, (key, label) in zip(axes, rows):
        if len(truth_time_s):
            ax.stairs(truth[key], truth_t, baseline=None, color="black", linewidth=1.5)
        ax.plot(t_conv, estimated[key], "o", color="tab:blue", markersize=4)
        ax.set_ylabel(label)
    ratio_ax = axes[-1]
    ratio = np.asarray(convergence_ratio, float)
    positive = ratio > 0
    ratio_ax.semilogy(np.asarray(estimate_time_s)[positive], ratio[positive], color="tab:gray",
                      linewidth=0.8)
    ratio_ax.semilogy(t_conv, ratio[np.asarray(converged, bool)], "o", color="tab:blue",
                      markersize=4)
    ratio_ax.set_ylabel("convergence ratio (dimensionless)")
    ratio_ax.set_xlabel("time (s)")
    ratio_ax.set_xlim(0.0, end_s * 1.01)
    handles = [Line2D([], [], color="black", linewidth=1.5, label="truth"),
               Line2D([], [], marker="o", linestyle="", color="tab:blue",
                      label="converged estimate"),
               Line2D([], [], color="tab:gray", label="convergence ratio, every answer")]
    handles += _mark_events(axes, dataclasses.replace(events, tuning_s=(), chirp_spans_s=()))
    _outside_legend(fig, handles)
    return fig


def plot_gains(accepted_time_s, accepted: Mapping, refused_time_s, refused: Mapping,
               initial: Mapping, events: PlotEvents, end_s: float, title: str) -> Figure:
    """Each varying gain over time: held from each accepted tuning (and from the initial
    tuning at 0 s when known), refused proposals as crosses."""
    names = list(accepted)
    fig, axes = _figure(len(names), title)
    for ax, name in zip(axes, names):
        times = np.asarray(accepted_time_s, float)
        values = np.asarray(accepted[name], float)
        if name in initial:
            times, values = np.insert(times, 0, 0.0), np.insert(values, 0, initial[name])
        if times.size:
            ax.stairs(values, np.append(times, end_s), baseline=None, color="tab:blue",
                      linewidth=1.5)
            ax.plot(times, values, ".", color="tab:blue")
        if name in refused and len(refused_time_s):
            ax.plot(refused_time_s, refused[name], "x", color="tab:red", markersize=7)
        ax.set_ylabel(f"{name} ({gain_unit(name)})")
    axes[-1].set_xlabel("time (s)")
    axes[-1].set_xlim(0.0, end_s * 1.01)
    handles = [Line2D([], [], color="tab:blue", marker=".", label="gain in force")]
    if len(refused_time_s):
        handles.append(Line2D([], [], color="tab:red", marker="x", linestyle="",
                              label="refused proposal"))
    handles += _mark_events(axes, dataclasses.replace(events, tuning_s=(), chirp_spans_s=()))
    _outside_legend(fig, handles)
    return fig


def plot_tracking_error(time_s, error_v, block_time_s, block_rms_v, events: PlotEvents,
                        title: str) -> Figure:
    """Tracking error ``y - r`` per sample over its RMS per block, in millivolts."""
    fig, (top, bottom) = _figure(2, title)
    handles = [top.plot(time_s, np.asarray(error_v) * 1e3, color="tab:blue", linewidth=0.6,
                        label="e = y - r")[0],
               bottom.step(block_time_s, np.asarray(block_rms_v) * 1e3, where="post",
                           color="tab:orange", linewidth=1.2, label="RMS of e per block")[0]]
    handles += _mark_events((top, bottom), events)
    top.set_ylabel("e (mV)")
    bottom.set_ylabel("RMS per block (mV)")
    bottom.set_xlabel("time (s)")
    bottom.set_xlim(time_s[0], time_s[-1])
    _outside_legend(fig, handles)
    return fig


def _minor_frequency_label(value: float, _) -> str:
    """Labels at 2 and 5 times a power of ten only, so that log-axis labels do not crowd."""
    leading = value / 10 ** np.floor(np.log10(value) + 1e-9)
    return f"{value:g}" if round(leading) in (2, 5) else ""


def _aligned_phase_deg(measured, model):
    """Unwrapped phases in degrees, the measured one shifted by whole turns onto the model's."""
    model_deg = np.degrees(np.unwrap(np.angle(model)))
    measured_deg = np.degrees(np.unwrap(np.angle(measured)))
    turns = np.round((np.median(measured_deg - model_deg)) / 360.0)
    return measured_deg - 360.0 * turns, model_deg


def plot_frf(frequency_hz, measured, coherence, model, model_label: str,
             title: str) -> Figure:
    """Bode plot of the measured ``y/u`` against the model, and the coherence."""
    fig, (mag, phase, coh) = _figure(3, title)
    measured_deg, model_deg = _aligned_phase_deg(measured, model)
    mag.semilogx(frequency_hz, 20 * np.log10(np.abs(model)), color="black", linewidth=1.5)
    mag.semilogx(frequency_hz, 20 * np.log10(np.abs(measured)), color="tab:blue",
                 linewidth=1.0)
    phase.semilogx(frequency_hz, model_deg, color="black", linewidth=1.5)
    phase.semilogx(frequency_hz, measured_deg, color="tab:blue", linewidth=1.0)
    coh.semilogx(frequency_hz, coherence, color="tab:blue", linewidth=1.0)
    coh.set_ylim(0.0, 1.05)
    mag.set_ylabel("|y/u| (dB)")
    phase.set_ylabel("phase (deg)")
    coh.set_ylabel("coherence γ² (dimensionless)")
    coh.set_xlabel("frequency (Hz)")
    coh.set_xlim(frequency_hz[0], frequency_hz[-1])
    coh.xaxis.set_major_formatter(FuncFormatter(lambda value, _: f"{value:g}"))
    coh.xaxis.set_minor_formatter(FuncFormatter(_minor_frequency_label))
    handles = [Line2D([], [], color="tab:blue", label="measured y/u (Welch, H1)"),
               Line2D([], [], color="black", linewidth=1.5, label=model_label)]
    _outside_legend(fig, handles)
    return fig


def save_figure(fig: Figure, path) -> None:
    """Write ``fig`` as PNG to ``path``."""
    fig.savefig(path, format="png")
