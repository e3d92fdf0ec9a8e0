"""The raster scans of a recording as the lab looks at them: for each stage that scanned a
grating (``/<stage>/scan``), the image the instrument reconstructs at the commanded positions
against the true grating, the position-error map and a line profile (``raster_figures``), and
the image's RMS error in grating heights; several scanning stages also side by side.

The commanded positions are the stage's first two axes' references (the fast axis x, the slow
axis y) over their sensor gains, so in the stage's displacement units as the grating is; the
image keeps the fast axis's trace lines and spans the references' range, one row per level of
the slow axis's staircase (docs/raster.md).
"""
from __future__ import annotations

import dataclasses
import json
import pathlib

import numpy as np

from nanopos_plant.topography import Grating

from .plots import save_figure
from .raster_figures import (
    RasterImages,
    RasterRun,
    RasterScan,
    image_row,
    plot_raster_comparison,
    plot_raster_run,
    raster_images,
    raster_metrics,
    trace_mask,
)
from .recording import Recording

__all__ = ["ScanPhase", "StageScan", "stage_scans", "scan_phases", "raster_figures_of"]

PIXELS_PER_LINE = 64


@dataclasses.dataclass(frozen=True)
class ScanPhase:
    """The image rows scanned wholly in one part of a run whose stage changed: before its
    first plant change, or after the last retune (or mode switch) that followed it."""

    label: str
    rows: slice
    image_rms_error: float
    x_rms_error: float
    y_rms_error: float


@dataclasses.dataclass(frozen=True)
class StageScan:
    """One stage's scan, ready to image: its geometry, its samples, its images and metrics,
    and the metrics before and after a plant change (``scan_phases``)."""

    namespace: str
    scan: RasterScan
    run: RasterRun
    image_rms_error: float
    x_rms_error: float
    y_rms_error: float
    images: RasterImages
    phases: tuple[ScanPhase, ...] = ()


def _settled_s(axes, change_s: float) -> tuple[float, str]:
    """When the stage's axes last changed their loop after ``change_s``: the last accepted
    tuning or the end of the last identification, with what it was; the change itself if
    neither followed it."""
    last, what = change_s, "the change, not retuned"
    for axis in axes:
        for tuning in axis.tunings:
            if tuning.accepted and tuning.time_s >= change_s and tuning.time_s >= last:
                last, what = tuning.time_s, "the retune"
        identifying = [m.time_s for m in axis.modes if m.mode != 0 and m.time_s >= change_s]
        if identifying and identifying[-1] >= last:
            last, what = identifying[-1] + axis.sample_time_s * axis.block_samples[-1], \
                "the identification"
    return last, what


def scan_phases(run: RasterRun, scan: RasterScan, axes, first_sample: int,
                images: RasterImages | None = None) -> tuple:
    """The image's metrics over the rows scanned wholly before the stage's first plant change
    (a payload: a ``truth`` message after the start) and wholly after the loop settled again
    (``_settled_s``); none when the plant never changed. Rows follow the slow axis's
    commanded position. ``images``: the run's ``raster_images``, if made already."""
    changes = [t.time_s for axis in axes for t in axis.truth if t.first_sample > 0]
    if not changes:
        return ()
    change_s = min(changes)
    settled_s, what = _settled_s(axes, change_s)
    sample_time_s = axes[0].sample_time_s
    n_rows = scan.pixels[1]

    def row_at(time_s: float) -> int:
        at = min(max(int(round(time_s / sample_time_s)) - first_sample, 0),
                 run.y_commanded.size - 1)
        return int(image_row(run.y_commanded[at], scan))

    phases = []
    for label, rows in ((f"before the change at {change_s:g} s", slice(0, row_at(change_s))),
                        (f"after {what} at {settled_s:.4g} s",
                         slice(row_at(settled_s) + 1, n_rows))):
        start, stop, _ = rows.indices(n_rows)
        if stop > start:
            images = raster_images(run, scan) if images is None else images
            metrics = raster_metrics(run, scan, rows, images)
            phases.append(ScanPhase(f"{label} (rows {start}-{stop - 1})", rows,
                                    metrics.image_rms_error, metrics.x_rms_error,
                                    metrics.y_rms_error))
    return tuple(phases)


def _on_scan_grid(axis, first_sample: int, n: int) -> np.ndarray:
    """The axis's reference at the scan's samples (NaN where no sensor block was recorded)."""
    out = np.full(n, np.nan)
    at = axis.sample_index - first_sample
    keep = (at >= 0) & (at < n)
    out[at[keep]] = axis.reference[keep]
    return out


def _grid(y_commanded: np.ndarray, x_commanded: np.ndarray) -> tuple[tuple, tuple[int, int]]:
    levels = np.unique(np.round(y_commanded, 12))
    step = float(np.min(np.diff(levels))) if levels.size > 1 else 1.0
    extent = (float(x_commanded.min()), float(x_commanded.max()),
              float(levels[0] - step / 2), float(levels[-1] + step / 2))
    return extent, (PIXELS_PER_LINE, int(levels.size))


def stage_scans(recording: Recording, params: dict) -> list[StageScan]:
    """Every stage of the recording that scanned a grating, in the order of the recording."""
    out = []
    for namespace, scanned in recording.scans.items():
        rig = params.get(f"{namespace}/rig", {})   # the stage's own rig
        spec = rig.get("grating")
        if not spec or len(scanned.axes) < 2:
            continue
        grating = Grating(**(json.loads(spec) if isinstance(spec, str) else spec))
        x_axis, y_axis = (recording.axes.get(a) for a in scanned.axes[:2])
        if x_axis is None or y_axis is None or not x_axis.blocks or not y_axis.blocks:
            continue
        gains = [float(rig.get(f"{a.strip('/')}.sensor_gain_v_per_unit", 1.0))
                 for a in scanned.axes[:2]]
        n = scanned.height.size
        x_cmd, y_cmd = (_on_scan_grid(axis, scanned.first_sample, n) / gain
                        for axis, gain in zip((x_axis, y_axis), gains))
        # a block the recording lost (of the scan or of an axis) is left out of the image
        recorded = np.isfinite(scanned.height) & np.isfinite(x_cmd) & np.isfinite(y_cmd)
        if not recorded.any():
            continue
        extent, pixels = _grid(y_cmd[recorded], x_cmd[recorded])
        scan = RasterScan(grating, extent, pixels, length_unit="stage unit")
        x_cmd, y_cmd = np.nan_to_num(x_cmd), np.nan_to_num(y_cmd)
        run = RasterRun(namespace.strip("/"), x_cmd, y_cmd, np.nan_to_num(scanned.position[0]),
                        np.nan_to_num(scanned.position[1]), np.nan_to_num(scanned.height),
                        trace_mask(x_cmd) & recorded)
        images = raster_images(run, scan)
        metrics = raster_metrics(run, scan, images=images)
        out.append(StageScan(namespace, scan, run, metrics.image_rms_error,
                             metrics.x_rms_error, metrics.y_rms_error, images,
                             scan_phases(run, scan, [recording.axes[a] for a in scanned.axes
                                                     if a in recording.axes],
                                         scanned.first_sample, images)))
    return out


def raster_figures_of(scans: list[StageScan], out: pathlib.Path, say) -> dict:
    """Each stage's figure, ``<stage>_raster.png``, and with several stages scanning the same
    grating over the same extent their comparison, ``raster_comparison.png``; the paths by
    name."""
    figures = {}
    for item in scans:
        name = f"{item.namespace.strip('/')}_raster"
        path = out / f"{name}.png"
        save_figure(plot_raster_run(item.run, item.scan, f"{item.namespace}: raster scan",
                                    item.images), path)
        figures[name] = path
        say(f"report: wrote {path}")
    groups: dict = {}
    for item in scans:
        groups.setdefault((item.scan.grating, item.scan.extent), []).append(item)
    same = max(groups.values(), key=len, default=[])
    if len(same) > 1:
        path = out / "raster_comparison.png"
        save_figure(plot_raster_comparison([s.run for s in same], same[0].scan,
                                           "the same grating, stage by stage"), path)
        figures["raster_comparison"] = path
        say(f"report: wrote {path}")
    return figures
