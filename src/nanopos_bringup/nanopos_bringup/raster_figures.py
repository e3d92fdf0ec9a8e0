"""The picture of a raster scan: the image the instrument reconstructs, the truth it should
show, where the stage really was, and the figures a lab looks at.

The instrument believes the commanded position: each kept sample's height (the grating at the
stage's *true* position) goes to the pixel of the *commanded* ``(x, y)``
(``nanopos_plant.topography.scan_image``). Against the grating averaged over the same pixels
(``true_image``), the difference is what hysteresis, creep, cross-coupling and tracking error do
to the picture. Per pixel::

    image_k,l    = mean of h(x_true, y_true) over the kept samples with (x_cmd, y_cmd) in it
    x_error_k,l  = mean of x_true - x_cmd over the same samples

Images are in grating heights (``step_height`` = 1); positions in the scan's length unit.
The figures draw on the Agg canvas (no pyplot), every axis with its unit, colour scales shared
across the panels they compare.
"""
from __future__ import annotations

import dataclasses
import math
from typing import Sequence

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.patches import Rectangle

from nanopos_plant.topography import Grating, scan_image, true_image

__all__ = ["RasterScan", "RasterRun", "RasterImages", "RasterMetrics", "trace_mask",
           "raster_images", "image_rms_error", "position_rms_error", "image_row",
           "raster_metrics", "profile_row", "plot_raster_run", "plot_raster_comparison"]

_DPI = 110
_IMAGE_MAP = "afmhot"
_ERROR_MAP = "RdBu_r"
_OUTLINE = {"edgecolor": "tab:cyan", "linewidth": 0.7, "fill": False}
_PROFILE_COLOURS = ("limegreen", "magenta", "deepskyblue", "orange")


@dataclasses.dataclass(frozen=True)
class RasterScan:
    """The scan's geometry: the ``grating`` (pitch in ``length_unit``), the imaged ``extent``
    ``(x_min, x_max, y_min, y_max)`` and ``pixels`` ``(n_x, n_y)`` (rows are ``y``)."""

    grating: Grating
    extent: tuple[float, float, float, float]
    pixels: tuple[int, int]
    length_unit: str = "µm"

    def row_edges(self) -> np.ndarray:
        return np.linspace(self.extent[2], self.extent[3], self.pixels[1] + 1)

    def column_edges(self) -> np.ndarray:
        return np.linspace(self.extent[0], self.extent[1], self.pixels[0] + 1)


@dataclasses.dataclass(frozen=True)
class RasterRun:
    """One run's samples: the commanded positions (the references), the true positions, the
    grating's height at the true position, and ``mask``, the samples the image keeps (the
    fast axis's trace lines, say: ``trace_mask``)."""

    label: str
    x_commanded: np.ndarray
    y_commanded: np.ndarray
    x_true: np.ndarray
    y_true: np.ndarray
    height: np.ndarray
    mask: np.ndarray


@dataclasses.dataclass(frozen=True)
class RasterImages:
    """Per pixel: the reconstructed and the true image (grating heights), and the mean fast-
    and slow-axis position errors ``true - commanded`` (length unit); NaN where no sample."""

    reconstructed: np.ndarray
    true: np.ndarray
    x_error: np.ndarray
    y_error: np.ndarray


@dataclasses.dataclass(frozen=True)
class RasterMetrics:
    """``image_rms_error`` in grating heights; ``x_rms_error``, ``y_rms_error`` the RMS of
    ``true - commanded`` over the kept samples (length unit)."""

    image_rms_error: float
    x_rms_error: float
    y_rms_error: float


def trace_mask(x_commanded) -> np.ndarray:
    """True on the samples where the fast axis's command rises towards the next sample (the
    trace lines of a triangle; the retrace, falling, and the turning points are False)."""
    x = np.asarray(x_commanded, float)
    return np.append(np.diff(x) > 0.0, False)


def raster_images(run: RasterRun, scan: RasterScan) -> RasterImages:
    """The reconstructed image, the true one and the position-error maps of ``run``."""
    def per_pixel(values):
        return scan_image(run.x_commanded, run.y_commanded, values, scan.extent, scan.pixels,
                          mask=run.mask)

    step = scan.grating.step_height
    return RasterImages(
        reconstructed=per_pixel(run.height) / step,
        true=true_image(scan.grating, scan.extent, scan.pixels) / step,
        x_error=per_pixel(np.asarray(run.x_true) - run.x_commanded),
        y_error=per_pixel(np.asarray(run.y_true) - run.y_commanded))


def image_rms_error(reconstructed, true, rows: slice | None = None) -> float:
    """``sqrt(mean((image - true)**2))`` over the pixels that hold a sample (in ``rows``)."""
    error = np.asarray(reconstructed, float) - np.asarray(true, float)
    error = error if rows is None else error[rows]
    error = error[np.isfinite(error)]
    return float(np.sqrt(np.mean(error**2))) if error.size else math.nan


def position_rms_error(true, commanded, mask=None) -> float:
    """``sqrt(mean((true - commanded)**2))`` over the samples ``mask`` keeps."""
    error = np.asarray(true, float) - np.asarray(commanded, float)
    if mask is not None:
        error = error[np.asarray(mask, bool)]
    return float(np.sqrt(np.mean(error**2))) if error.size else math.nan


def image_row(y_commanded, scan: RasterScan) -> np.ndarray:
    """The image row (from 0, as a float: it may fall outside) each commanded ``y`` is in."""
    y = np.asarray(y_commanded, float)
    return np.floor((y - scan.extent[2]) / (scan.extent[3] - scan.extent[2]) * scan.pixels[1])


def _in_rows(y_commanded, scan: RasterScan, rows: slice | None) -> np.ndarray:
    """True on the samples whose commanded ``y`` falls in the image rows ``rows``."""
    if rows is None:
        return np.ones(np.shape(y_commanded), bool)
    index = image_row(y_commanded, scan)
    start, stop, _ = rows.indices(scan.pixels[1])
    return (index >= start) & (index < stop)


def raster_metrics(run: RasterRun, scan: RasterScan, rows: slice | None = None,
                   images: RasterImages | None = None) -> RasterMetrics:
    """The image's RMS error against the true topography (grating heights) and the RMS
    position errors of both axes, over the image rows ``rows`` (all when None)."""
    images = raster_images(run, scan) if images is None else images
    keep = np.asarray(run.mask, bool) & _in_rows(run.y_commanded, scan, rows)
    return RasterMetrics(image_rms_error(images.reconstructed, images.true, rows),
                         position_rms_error(run.x_true, run.x_commanded, keep),
                         position_rms_error(run.y_true, run.y_commanded, keep))


def profile_row(true, near: int | None = None) -> int:
    """The middle row of the band of pillar rows (rows of the highest mean) nearest row
    ``near`` (default: the image's middle row), so that the profile crosses pillars, not
    their edges."""
    means = np.nanmean(np.asarray(true, float), axis=1)
    on = np.concatenate([[False], means >= np.max(means) - 1e-9, [False]])
    starts = np.flatnonzero(on[1:] & ~on[:-1])
    stops = np.flatnonzero(~on[1:] & on[:-1])
    middles = (starts + stops - 1) // 2
    near = len(means) // 2 if near is None else near
    return int(middles[np.argmin(np.abs(middles - near))])


# --- figures ----------------------------------------------------------------------------------

def _figure(rows: int, columns: int, width_in: float, height_in: float, title: str):
    """A figure on the Agg canvas; the "compressed" layout is the constrained one for grids
    of fixed-aspect images (the constrained one pushes their labels off the canvas)."""
    fig = Figure(figsize=(width_in, height_in), dpi=_DPI, layout="compressed")
    FigureCanvasAgg(fig)
    axes = fig.subplots(rows, columns, squeeze=False)
    fig.suptitle(title)
    return fig, axes


def _pillar_outlines(ax, grating: Grating, extent) -> None:
    """The true pillars' edges over an image (the grating's geometry, not its pixels)."""
    pitch, half = grating.pitch, 0.5 * grating.pitch
    columns = range(math.floor((extent[0] - grating.origin_x) / pitch),
                    math.ceil((extent[1] - grating.origin_x) / pitch))
    rows = range(math.floor((extent[2] - grating.origin_y) / pitch),
                 math.ceil((extent[3] - grating.origin_y) / pitch))
    for i in columns:
        for j in rows:
            ax.add_patch(Rectangle((grating.origin_x + i * pitch, grating.origin_y + j * pitch),
                                   half, half, **_OUTLINE))


def _map(ax, image, scan: RasterScan, title: str, *, cmap: str, vmin: float, vmax: float):
    shown = ax.imshow(image, origin="lower", extent=scan.extent, cmap=cmap, vmin=vmin,
                      vmax=vmax, interpolation="nearest", aspect="equal")
    ax.set_xlim(scan.extent[0], scan.extent[1])
    ax.set_ylim(scan.extent[2], scan.extent[3])
    ax.set_xlabel(f"x commanded ({scan.length_unit})")
    ax.set_ylabel(f"y commanded ({scan.length_unit})")
    ax.set_title(title, fontsize="medium")
    return shown


def _mark_rows(ax, scan: RasterScan, rows: Sequence[int]) -> None:
    """A line through the middle of each profiled row, in its profile's colour."""
    centres = 0.5 * (scan.row_edges()[:-1] + scan.row_edges()[1:])
    for colour, row in zip(_PROFILE_COLOURS, rows):
        ax.axhline(centres[row], color=colour, linewidth=1.3, linestyle="--")


def _mark_change(ax, scan: RasterScan, change_row: int | None, label: str) -> None:
    if change_row is None:
        return
    y = scan.row_edges()[change_row]
    ax.axhline(y, color="white", linewidth=1.6, linestyle="--")
    ax.annotate(label, (scan.extent[0], y), xytext=(3, 3), textcoords="offset points",
                color="white", fontsize="small", fontweight="bold")


def _profile(ax, images: RasterImages, scan: RasterScan, rows: Sequence[int],
             change_row: int | None = None) -> None:
    edges = scan.column_edges()
    centres = 0.5 * (scan.row_edges()[:-1] + scan.row_edges()[1:])
    ax.stairs(images.true[rows[0]], edges, color="black", linewidth=2.0, label="true")
    for colour, row in zip(_PROFILE_COLOURS, rows):
        when = "" if change_row is None else (" (before)" if row < change_row else " (after)")
        ax.stairs(images.reconstructed[row], edges, color=colour, linewidth=1.2,
                  label=f"reconstructed, y = {centres[row]:.3g} {scan.length_unit}{when}")
    ax.set_xlim(edges[0], edges[-1])
    ax.set_ylim(-0.15, 1.35)
    ax.set_xlabel(f"x commanded ({scan.length_unit})")
    ax.set_ylabel("height (grating heights)")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="upper right", fontsize="x-small", framealpha=0.8)


def _error_limit(maps) -> float:
    """The symmetric colour limit shared by position-error maps: their largest magnitude."""
    peaks = [np.nanmax(np.abs(m)) for m in maps if np.any(np.isfinite(m))]
    return max(peaks + [1e-12])


def _metrics_line(metrics: RasterMetrics, unit: str) -> str:
    return (f"image RMS error {metrics.image_rms_error:.3f} heights, "
            f"x RMS {metrics.x_rms_error:.3g} {unit}, y RMS {metrics.y_rms_error:.3g} {unit}")


def plot_raster_run(run: RasterRun, scan: RasterScan, title: str | None = None,
                    images: RasterImages | None = None) -> Figure:
    """One run: the reconstructed image (true pillars outlined) against the true one, the
    fast axis's position-error map and the line profile of a pillar row (``images``: the
    run's ``raster_images``, if made already)."""
    images = raster_images(run, scan) if images is None else images
    metrics = raster_metrics(run, scan, images=images)
    row = profile_row(images.true)
    fig, axes = _figure(2, 2, 11.0, 9.5,
                        f"{title or run.label}\n{_metrics_line(metrics, scan.length_unit)}")
    unit = scan.length_unit
    shown = _map(axes[0, 0], images.reconstructed, scan,
                 "reconstructed image (height at the commanded position)\n"
                 "cyan: true pillar edges", cmap=_IMAGE_MAP, vmin=0.0, vmax=1.0)
    _pillar_outlines(axes[0, 0], scan.grating, scan.extent)
    _mark_rows(axes[0, 0], scan, [row])
    _map(axes[0, 1], images.true, scan, "true topography (grating averaged per pixel)",
         cmap=_IMAGE_MAP, vmin=0.0, vmax=1.0)
    fig.colorbar(shown, ax=axes[0, :], label="height (grating heights)", shrink=0.9)
    limit = _error_limit([images.x_error])
    errors = _map(axes[1, 0], images.x_error, scan,
                  "fast-axis position error per pixel, x true - x commanded",
                  cmap=_ERROR_MAP, vmin=-limit, vmax=limit)
    fig.colorbar(errors, ax=axes[1, 0], label=f"x true - x commanded ({unit})", shrink=0.8,
                 location="bottom")
    _profile(axes[1, 1], images, scan, [row])
    axes[1, 1].set_title("line profile of the dashed row", fontsize="medium")
    return fig


def plot_raster_comparison(runs: Sequence[RasterRun], scan: RasterScan, title: str, *,
                           profile_rows: Sequence[int] | None = None,
                           change_row: int | None = None,
                           change_label: str = "change") -> Figure:
    """Several runs side by side, one column each: the reconstructed image (true pillars
    outlined), the fast axis's position-error map (one colour scale for all) and line
    profiles. ``change_row``: the first row after a change of the stage, marked, and the
    metrics given before and after it."""
    images = [raster_images(run, scan) for run in runs]
    rows = list(profile_rows) if profile_rows else [profile_row(images[0].true)]
    n = len(runs)
    fig, axes = _figure(3, n, 1.0 + 4.3 * n, 12.5, title)
    limit = _error_limit([i.x_error for i in images])
    unit = scan.length_unit
    for column, (run, image) in enumerate(zip(runs, images)):
        if change_row is None:
            summary = _metrics_line(raster_metrics(run, scan, images=image), unit)
            summary = summary.replace(", x RMS", "\nx RMS")
        else:
            before = raster_metrics(run, scan, slice(0, change_row), image)
            after = raster_metrics(run, scan, slice(change_row, None), image)
            summary = (f"image RMS error {before.image_rms_error:.3f} before, "
                       f"{after.image_rms_error:.3f} after (heights)\n"
                       f"x RMS {before.x_rms_error:.3g} before, {after.x_rms_error:.3g} "
                       f"after ({unit})")
        top, middle, bottom = axes[:, column]
        shown = _map(top, image.reconstructed, scan, f"{run.label}\n{summary}",
                     cmap=_IMAGE_MAP, vmin=0.0, vmax=1.0)
        _pillar_outlines(top, scan.grating, scan.extent)
        _mark_rows(top, scan, rows)
        _mark_change(top, scan, change_row, change_label)
        errors = _map(middle, image.x_error, scan,
                      "fast-axis error per pixel, x true - x commanded", cmap=_ERROR_MAP,
                      vmin=-limit, vmax=limit)
        _mark_change(middle, scan, change_row, change_label)
        _profile(bottom, image, scan, rows, change_row)
        bottom.set_title("line profiles of the dashed rows", fontsize="medium")
    fig.colorbar(shown, ax=axes[0, :], label="reconstructed height (grating heights)",
                 shrink=0.9)
    fig.colorbar(errors, ax=axes[1, :], label=f"x true - x commanded ({unit}), shared scale",
                 shrink=0.9)
    return fig
