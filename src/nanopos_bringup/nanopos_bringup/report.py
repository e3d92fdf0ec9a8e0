"""``nanopos report RUN``: a markdown summary and PNG plots of one recording, from the
recording alone (pure Python over the MCAP file, no ROS graph): :func:`make_report`, and
:func:`run_report` for the command.

The recording is read once (``recording.read_recording``); per axis with sensor blocks the
metrics are ``report_metrics``, the figures ``report_figures`` (drawn by ``plots``), the text
``report_markdown``; the run's node parameters and the scenario they match are
``run_parameters``. It writes into ``out_dir`` (default ``RUN/report``) ``report.md`` and, per
axis, ``<axis>_traces.png``, ``<axis>_estimates.png``, ``<axis>_gains.png``,
``<axis>_tracking.png`` and ``<axis>_frf.png`` (``_frf_2.png``... for further chirps), and per
stage that scanned a grating ``<stage>_raster.png`` (``report_raster``; with several,
``raster_comparison.png``), each only when the recording holds what it shows. What it states
and how: docs/report.md.
"""
from __future__ import annotations

import dataclasses
import pathlib
import sys
from typing import Callable

from .bag import MCAP_MAGIC, mcap_path, resolve_recording
from .recording import read_recording
from .report_figures import axis_figures
from .report_markdown import report_markdown
from .report_metrics import axis_metrics, truth_changes
from .report_raster import raster_figures_of, stage_scans
from .run_parameters import read_run_parameters

__all__ = ["Report", "make_report", "run_report"]


@dataclasses.dataclass
class Report:
    """What ``make_report`` wrote and the metrics it stated."""

    markdown_path: pathlib.Path
    figures: dict             # name -> PNG path
    axes: dict                # namespace -> report_metrics.AxisMetrics
    complete: bool
    problem: str
    messages: int
    last_time_s: float


def _locate(recording) -> tuple[pathlib.Path, pathlib.Path]:
    """The ``.mcap`` file of a run folder (``RUN/bag``), a recording folder or the file, and
    the run folder it belongs to."""
    mcap = mcap_path(resolve_recording(recording))
    with open(mcap, "rb") as stream:
        head = stream.read(len(MCAP_MAGIC))
    if head != MCAP_MAGIC:
        raise ValueError(f"recording {mcap}: not an MCAP file"
                         f"{' (empty file)' if not head else ''}")
    run_dir = mcap.parent.parent if mcap.parent.name == "bag" else mcap.parent
    return mcap, run_dir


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
    recorded = read_recording(mcap)
    if not recorded.messages:
        raise ValueError(f"recording {mcap}: no messages"
                         + (f" ({recorded.problem})" if recorded.problem else ""))
    truth = {namespace: truth_changes(axis) for namespace, axis in recorded.axes.items()}
    with_blocks = {namespace: axis for namespace, axis in recorded.axes.items() if axis.blocks}
    if not with_blocks:
        raise ValueError(f"recording {mcap}: no sensor blocks (no /<axis>/sensor messages) "
                         f"in {recorded.messages} messages")
    out = pathlib.Path(out_dir) if out_dir is not None else run_dir / "report"
    out.mkdir(parents=True, exist_ok=True)
    texts, params = read_run_parameters(run_dir)
    axes, figures = {}, {}
    for namespace, axis in with_blocks.items():
        say(f"report: {namespace}: metrics")
        axes[namespace] = axis_metrics(axis, truth[namespace])
        figures.update(axis_figures(axes[namespace], axis, params, out, say))
    scans = stage_scans(recorded, params)
    figures.update(raster_figures_of(scans, out, say))
    markdown = out / "report.md"
    markdown.write_text(report_markdown(run_dir, recorded, axes, figures, texts, params, scans))
    say(f"report: wrote {markdown}")
    return Report(markdown, figures, axes, recorded.complete, recorded.problem,
                  recorded.messages, recorded.last_time_s)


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
