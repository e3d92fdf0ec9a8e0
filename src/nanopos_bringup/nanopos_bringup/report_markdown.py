"""The text of ``nanopos report``'s ``report.md``: :func:`report_markdown`, from the metrics
of each axis (``report_metrics``), the figures written (``report_figures``) and the run's
node parameters (``run_parameters``).

Sections: the recording (messages per topic, complete or where it ends), the scenario the
run's parameters match, per axis its timing, truth, estimates against the truth, tunings, mode
switches, tracking error and chirp FRFs, then the node parameters verbatim (docs/report.md,
"What the report holds").
"""
from __future__ import annotations

import math
import pathlib

import numpy as np

from . import plots
from .recording import Recording
from .report_figures import axis_file_name
from .report_metrics import COHERENCE_THRESHOLD, AxisMetrics, gain_series
from .run_parameters import initial_tuning, matching_scenario, rig_parameters

__all__ = ["report_markdown"]


def _cell(text) -> str:
    return str(text).replace("|", "\\|").replace("\n", " ")


def _table(header: list[str], rows: list[list]) -> list[str]:
    lines = ["| " + " | ".join(header) + " |", "|" + " --- |" * len(header)]
    lines += ["| " + " | ".join(_cell(c) for c in row) + " |" for row in rows]
    return lines + [""]


def _figure_link(figures: dict, name: str, caption: str) -> list[str]:
    return [f"![{caption}]({figures[name].name})", ""] if name in figures else []


def _md_recording(recording: Recording) -> list[str]:
    counts = recording.counts
    total = sum(counts.values())
    lines = ["## Recording", "", f"`{recording.path}`: {total} messages on {len(counts)} "
             "topics."]
    if recording.complete:
        lines.append("The file is complete (summary and footer present).")
    else:
        lines.append(f"**Incomplete recording**: recovered {total} messages up to "
                     f"t = {recording.last_time_s:.4f} s; {recording.problem}.")
    return lines + [""] + _table(["topic", "messages"], [[f"`{t}`", n]
                                                         for t, n in sorted(counts.items())])


def _md_scenario(run_dir, params, axes: dict) -> list[str]:
    lines = ["## Scenario", ""]
    scenario = matching_scenario(params) if params else None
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
        rig = rig_parameters(params, namespace)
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
    varying, constant, _ = gain_series(m.tunings, initial_tuning(params, m.namespace))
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
            f">= {COHERENCE_THRESHOLD}: {frf.magnitude_error_db:.2f} dB, "
            f"{frf.phase_error_deg:.2f} deg"
            + ("; the plant changed inside the window" if frf.plant_changed else ""))
        lines.append("")
        lines += _figure_link(figures, f"{axis}_frf" if i == 0 else f"{axis}_frf_{i + 1}",
                              "frequency response")
    return lines


def _md_axis(m: AxisMetrics, params, figures) -> list[str]:
    axis = axis_file_name(m.namespace)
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


def _md_raster(scans, figures: dict) -> list[str]:
    """The raster scans: each stage's image error and position errors, and its figures."""
    if not scans:
        return []
    lines = ["## Raster scans", "",
             "The image the instrument reconstructs at the commanded positions against the true "
             "grating (trace lines of the fast axis; docs/raster.md).", "",
             "| stage | image RMS error (grating heights) | x RMS error | y RMS error | pixels |",
             "| --- | --- | --- | --- | --- |"]
    for item in scans:
        lines.append(f"| {item.namespace} | {item.image_rms_error:.3f} | {item.x_rms_error:.4g} | "
                     f"{item.y_rms_error:.4g} | {item.scan.pixels[0]} x {item.scan.pixels[1]} |")
        for phase in item.phases:
            lines.append(f"| {item.namespace}, {phase.label} | {phase.image_rms_error:.3f} | "
                         f"{phase.x_rms_error:.4g} | {phase.y_rms_error:.4g} | |")
    lines.append("")
    for name in [f"{s.namespace.strip('/')}_raster" for s in scans] + ["raster_comparison"]:
        if name in figures:
            lines += [f"![{name}]({figures[name].name})", ""]
    return lines


def report_markdown(run_dir: pathlib.Path, recording: Recording, axes: dict, figures: dict,
                    texts: dict, params: dict, scans: list = ()) -> str:
    """``report.md`` of a run: ``axes`` the ``AxisMetrics`` by namespace, ``figures`` the PNG
    paths by name, ``texts`` and ``params`` the run's parameters files and node parameters
    (``run_parameters.read_run_parameters``)."""
    lines = [f"# Run report: {run_dir.name}", ""]
    lines += _md_recording(recording)
    lines += _md_scenario(run_dir, params, axes)
    for metrics in axes.values():
        lines += _md_axis(metrics, params, figures)
    lines += _md_raster(scans, figures)
    lines += _md_params(texts, run_dir)
    return "\n".join(lines)
