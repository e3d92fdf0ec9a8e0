"""What a run did, read back from its recording: blocks, timing, truth, estimates, tunings,
tracking errors, and the recorded counts against those the nodes report published. The
launcher prints it (:func:`summarize`).

The recording is read once by ``recording.read_recording`` (its cost: docs/performance.md,
"long-run summary"). The comparison with the truth-tuned loop re-simulates only up to
``TRUTH_WINDOW_S`` past the first retune after the first plant change, each window capped at
that length (the summary prints the windows used).
"""
from __future__ import annotations

import dataclasses
import math
import pathlib
from typing import Mapping

import numpy as np

from nanopos_controller.metrics import rms

from .pipeline import run_truth_tuned
from .recording import AxisRecording, Recording, read_recording

__all__ = ["AxisSummary", "RunSummary", "summarize", "axis_summaries", "compare_with_truth",
           "TRUTH_WINDOW_S"]

TRUTH_WINDOW_S = 1.0     # longest window compared with the truth-tuned loop, simulated s
_COUNTED_ONLY = ("clock", "scalars", "scan")   # leaves the summary counts only (no axis)
# what each node reports it published (diagnostics key), checked against its recorded topic
_PUBLISHED = {"rig": ("blocks_published", "sensor", "blocks"),
              "estimator": ("estimates_published", "estimate", "estimates"),
              "controller": ("tunings_published", "tuning", "tunings")}


@dataclasses.dataclass
class AxisSummary:
    namespace: str
    blocks: int = 0
    samples: int = 0
    sample_time_s: float = 0.0
    continuous: bool = True          # first_sample of each block follows the previous block
    gaps: int = 0
    truth: list = dataclasses.field(default_factory=list)        # (time_s, f1_hz, reason)
    estimates_converged: list = dataclasses.field(default_factory=list)  # (time_s, f, zeta, sigma)
    estimates_total: int = 0
    tunings_accepted: int = 0
    tunings_refused: list = dataclasses.field(default_factory=list)      # (time_s, reason)
    tracking_rms_v: float = math.nan
    tracking_max_v: float = math.nan
    real_time_factor: float = math.nan
    deadline_misses: int = 0
    sensor_v: np.ndarray | None = None
    tuning_blocks: list = dataclasses.field(default_factory=list)   # blocks of accepted tunings
    published: dict = dataclasses.field(default_factory=dict)  # node -> its last reported count
    versus_truth: list = dataclasses.field(default_factory=list)    # (window, t0, t1, rms_v)

    @property
    def duration_s(self) -> float:
        return self.samples * self.sample_time_s


@dataclasses.dataclass
class RunSummary:
    scenario: str
    run_dir: pathlib.Path
    bag_dir: pathlib.Path | None
    wall_s: float
    axes: dict
    messages: dict               # topic -> count in the recording
    recording_complete: bool
    exit_codes: dict
    interrupted: bool = False
    problems: list = dataclasses.field(default_factory=list)

    @property
    def ok(self) -> bool:
        return not self.problems and all(a.continuous for a in self.axes.values())

    def format(self) -> str:
        lines = [f"scenario {self.scenario}: {'interrupted' if self.interrupted else 'finished'}"
                 f" in {self.wall_s:.1f} s wall"]
        for axis in self.axes.values():
            lines.append(
                f"  {axis.namespace}: {axis.blocks} blocks, {axis.duration_s:.3f} s simulated, "
                f"real-time factor {axis.real_time_factor:.2f}, sample continuity "
                f"{'ok' if axis.continuous else f'BROKEN ({axis.gaps} gaps)'}"
                + (f", {axis.deadline_misses} deadline misses" if axis.deadline_misses else ""))
            for time_s, f1_hz, reason in axis.truth:
                lines.append(f"    truth  t={time_s:.4f} s  f1 {f1_hz:.1f} Hz  ({reason})")
            lines.append(f"    estimates: {len(axis.estimates_converged)} converged of "
                         f"{axis.estimates_total} published")
            for time_s, f_hz, zeta, sigma, err in axis.estimates_converged[:3] + (
                    axis.estimates_converged[-2:] if len(axis.estimates_converged) > 3 else []):
                lines.append(f"      t={time_s:.4f} s  f1 {f_hz:.1f} Hz ({err:+.2f} % vs truth)"
                             f"  zeta {zeta:.4f}  sigma {sigma:.0f}")
            lines.append(f"    tunings: {axis.tunings_accepted} accepted, "
                         f"{len(axis.tunings_refused)} refused")
            for time_s, reason in axis.tunings_refused[:3]:
                lines.append(f"      refused t={time_s:.4f} s: {reason}")
            lines.append(f"    tracking error y - r: RMS {axis.tracking_rms_v * 1e3:.3f} mV, "
                         f"max |e| {axis.tracking_max_v * 1e3:.3f} mV")
            for window, t0, t1, rms_v in axis.versus_truth:
                lines.append(f"    y against the truth-tuned loop, {window} "
                             f"({t0:.3f}-{t1:.3f} s): RMS {rms_v * 1e6:.2f} uV")
        if self.bag_dir is not None:
            lines.append(f"  recording: {self.bag_dir} ({sum(self.messages.values())} messages"
                         f"{'' if self.recording_complete else ', INCOMPLETE'})")
        for problem in self.problems:
            lines.append(f"  problem: {problem}")
        return "\n".join(lines)


def axis_summaries(recording: Recording) -> dict[str, AxisSummary]:
    """Per-axis summaries of a recording: one for each namespace with a topic other than
    ``/clock`` and ``scalars``, in the order of their first message."""
    axes: dict[str, AxisSummary] = {}
    for topic in recording.counts:
        namespace, _, leaf = topic.rpartition("/")
        namespace = namespace or "/"
        if leaf not in _COUNTED_ONLY and namespace not in axes:
            axes[namespace] = _axis_summary(namespace, recording.axes.get(namespace))
    return axes


def _axis_summary(namespace: str, recorded: AxisRecording | None) -> AxisSummary:
    axis = AxisSummary(namespace)
    if recorded is None:
        return axis
    if recorded.blocks:
        axis.blocks, axis.samples = recorded.blocks, recorded.end_sample
        axis.sample_time_s = recorded.sample_time_s
        axis.gaps = recorded.gaps
        axis.continuous = axis.gaps == 0
        e = recorded.sensor_v - recorded.reference
        axis.tracking_rms_v = float(np.sqrt(np.mean(e**2)))
        axis.tracking_max_v = float(np.max(np.abs(e)))
        axis.sensor_v = recorded.sensor_v
    axis.truth = [(t.time_s, t.omega_n_rad_s[0] / (2 * math.pi), t.reason)
                  for t in recorded.truth]
    known, pending = [], list(zip(recorded.truth, axis.truth))
    for estimate in recorded.estimates:
        while pending and pending[0][0].index < estimate.index:   # truths read before it
            known.append(pending.pop(0)[1])
        if estimate.converged:
            f_hz = estimate.omega_n_rad_s / (2 * math.pi)
            true_hz = [f for t, f, _ in known if t <= estimate.time_s]
            err = 100 * (f_hz / true_hz[-1] - 1) if true_hz else math.nan
            axis.estimates_converged.append((estimate.time_s, f_hz, estimate.zeta,
                                             estimate.sigma, err))
    axis.estimates_total = len(recorded.estimates)
    for tuning in recorded.tunings:
        if tuning.accepted:
            axis.tunings_accepted += 1
            axis.tuning_blocks.append(tuning.block)
        else:
            axis.tunings_refused.append((tuning.time_s, tuning.reason))
    for status in recorded.diagnostics:
        values = status.values
        if status.name.endswith("/rig") and "real_time_factor" in values:
            axis.real_time_factor = float(values["real_time_factor"])
            axis.deadline_misses = int(values.get("deadline_misses", 0))
        for node, (key, _, _) in _PUBLISHED.items():
            if status.name.endswith(f"/{node}") and key in values:
                axis.published[node] = int(values[key])
    return axis


def compare_with_truth(axis: AxisSummary, scenario, namespace: str) -> None:
    """RMS of the recorded y against the truth-tuned loop (same reference, plant, noise) before
    the first plant change, after it until the first retune applied after it, and after that
    (seed 000, Table III's reference loop); each window at most ``TRUTH_WINDOW_S`` long, next
    to the change and the retune, so that the truth-tuned loop is re-simulated only up to
    ``TRUTH_WINDOW_S`` past the retune."""
    rig = scenario.rigs[namespace]
    if axis.sensor_v is None or not rig.events or rig.values["scheme"] == "open_loop":
        return
    if scenario.group_of(namespace) != namespace:
        return    # an axis of a coupled stage: the one-axis truth-tuned loop is not its twin
    t_s = rig.sample_time_s
    n = axis.sensor_v.size
    window = int(round(TRUTH_WINDOW_S / t_s))
    event = int(math.ceil(rig.events[0].time_s / t_s - 1e-9))
    applied = [(b + 1) * rig.block_size for b in axis.tuning_blocks
               if (b + 1) * rig.block_size > event]
    retune = min(applied[0], n) if applied else n
    end = min(n, retune + window)
    truth = run_truth_tuned(scenario, namespace, until_s=end * t_s).sensor_v
    end = min(end, truth.size)
    e = axis.sensor_v[:end] - truth[:end]
    for name, start, stop in (("before the change", max(0, event - window), min(event, end)),
                              ("after it, before the retune", event, min(retune, event + window,
                                                                         end)),
                              ("after the retune", retune, end)):
        if stop > start:
            axis.versus_truth.append((name, start * t_s, stop * t_s, rms(e[start:stop])))


def summarize(run_dir: pathlib.Path, bag_dir: pathlib.Path | None, scenario, wall_s: float, *,
              exit_codes: Mapping[str, int], interrupted: bool = False) -> RunSummary:
    problems = []
    axes, counts, complete = {}, {}, True
    if bag_dir is not None:
        try:
            recording = read_recording(bag_dir)
            axes, counts = axis_summaries(recording), recording.counts
            complete = recording.complete
            if not complete:
                problems.append(recording.problem)
        except ValueError as err:
            problems.append(str(err))
            complete = False
        for namespace, rig in scenario.rigs.items():
            if namespace in axes:
                compare_with_truth(axes[namespace], scenario, namespace)
            axis = axes.get(namespace, AxisSummary(namespace))
            expected = rig.total_blocks
            if expected and axis.blocks != expected and not interrupted:
                problems.append(f"{namespace}: recorded {axis.blocks} of {expected} blocks")
            for stage in [s for s in scenario.scans if namespace == scenario.stages[s][0]]:
                got = counts.get(f"{stage}/scan", 0)
                if expected and got != expected and not interrupted:
                    problems.append(f"{stage}: recorded {got} of {expected} scan blocks")
            for node, published in axis.published.items():
                _, leaf, what = _PUBLISHED[node]
                got = counts.get(f"{namespace.rstrip('/')}/{leaf}", 0)
                if got != published:
                    problems.append(f"{namespace}: recorded {got} of the {published} {what} "
                                    f"the {node} published")
    return RunSummary(scenario.name, pathlib.Path(run_dir), bag_dir, wall_s, axes, counts,
                      complete, dict(exit_codes), interrupted, problems)
