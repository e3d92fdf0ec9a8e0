"""The raster scan's picture (``raster_figures``) on constructed scans whose answers are known:
a perfect scan, a stage shifted by a known amount (its image error in closed form), the trace
mask, the row selection, and the figures rendering. No ROS, no sample loop."""
import io
import math

import numpy as np
import pytest

from nanopos_bringup.raster_figures import (
    RasterRun,
    RasterScan,
    image_rms_error,
    plot_raster_comparison,
    plot_raster_run,
    position_rms_error,
    profile_row,
    raster_images,
    raster_metrics,
    trace_mask,
)
from nanopos_plant.topography import Grating

PITCH = 1.0
PIXELS = (32, 8)           # 8 pixels a pitch along x, 2 along y: edges on pixel boundaries
SCAN = RasterScan(Grating(PITCH, step_height=2.0), (0.0, 4.0, 0.0, 4.0), PIXELS)
SAMPLES_PER_PIXEL = 40     # along x, per trace line
LINE_STEP = 1.0 / PIXELS[1] * (SCAN.extent[3] - SCAN.extent[2])


def _commands():
    """A triangle on x (trace rising over the extent to a turning point on its edge, retrace
    falling) and one staircase step per line, at the centre of each pixel row; samples
    spread evenly over each pixel."""
    n = PIXELS[0] * SAMPLES_PER_PIXEL
    width = SCAN.extent[1] - SCAN.extent[0]
    trace = np.append(SCAN.extent[0] + (np.arange(n) + 0.5) * width / n, SCAN.extent[1])
    retrace = trace[-2::-1]
    xs, ys = [], []
    for line in range(PIXELS[1]):
        y = SCAN.extent[2] + (line + 0.5) * LINE_STEP
        xs += [trace, retrace]
        ys += [np.full(2 * n + 1, y)]
    return np.concatenate(xs), np.concatenate(ys)


def _run(x_shift=0.0, retrace_shift=0.0, label="run"):
    """The stage at ``x_cmd + x_shift`` on the trace (``+ retrace_shift`` on the retrace)."""
    x_cmd, y_cmd = _commands()
    mask = trace_mask(x_cmd)
    x_true = x_cmd + np.where(mask, x_shift, retrace_shift)
    height = SCAN.grating.height(x_true, y_cmd)
    return RasterRun(label, x_cmd, y_cmd, x_true, y_cmd.copy(), height, mask)


def test_the_trace_mask_keeps_the_rising_samples_of_the_fast_axis():
    mask = trace_mask([0.0, 1.0, 2.0, 1.0, 0.0, 1.0])
    assert mask.tolist() == [True, True, False, False, True, False]
    x_cmd, _ = _commands()
    assert np.count_nonzero(trace_mask(x_cmd)) == PIXELS[1] * PIXELS[0] * SAMPLES_PER_PIXEL


def test_a_perfect_scan_has_no_image_or_position_error():
    run = _run()
    images = raster_images(run, SCAN)
    assert np.array_equal(images.reconstructed, images.true)       # exact: edges on boundaries
    assert set(np.unique(images.true)) == {0.0, 1.0}                # in grating heights
    metrics = raster_metrics(run, SCAN)
    assert (metrics.image_rms_error, metrics.x_rms_error, metrics.y_rms_error) == (0, 0, 0)
    assert np.all(images.x_error == 0.0)


@pytest.mark.parametrize("pixels_shifted", [0.25, 0.5, 1.0])
def test_a_known_shift_gives_the_expected_image_error(pixels_shifted):
    """The stage ``d`` ahead of its command (``d`` at most a pixel ``w``): in each pillar row
    (half of the rows) each pitch ``P`` has two edge pixels wrong by ``d / w`` of a step,
    so ``RMS**2 = (1/2) (2 w / P) (d / w)**2 = d**2 / (P w)``."""
    w = (SCAN.extent[1] - SCAN.extent[0]) / PIXELS[0]
    d = pixels_shifted * w
    run = _run(x_shift=d)
    metrics = raster_metrics(run, SCAN)
    assert metrics.image_rms_error == pytest.approx(math.sqrt(d * d / (PITCH * w)), rel=1e-9)
    assert metrics.x_rms_error == pytest.approx(d, rel=1e-12)
    assert metrics.y_rms_error == 0.0
    images = raster_images(run, SCAN)
    assert np.allclose(images.x_error, d)


def test_the_retrace_is_left_out_of_the_image_and_the_metrics():
    run = _run(x_shift=0.0, retrace_shift=0.3)
    metrics = raster_metrics(run, SCAN)
    assert metrics.image_rms_error == 0.0 and metrics.x_rms_error == 0.0
    everything = RasterRun("all", run.x_commanded, run.y_commanded, run.x_true, run.y_true,
                           run.height, np.ones_like(run.mask))
    assert raster_metrics(everything, SCAN).x_rms_error > 0.1


def test_metrics_over_some_rows_see_only_those_rows():
    """A stage shifted from line 4 on: rows 0-3 are perfect, rows 4-7 carry the shift."""
    x_cmd, y_cmd = _commands()
    w = (SCAN.extent[1] - SCAN.extent[0]) / PIXELS[0]
    mask = trace_mask(x_cmd)
    late = y_cmd > SCAN.extent[2] + 4 * LINE_STEP
    x_true = x_cmd + np.where(late, w, 0.0)
    run = RasterRun("late", x_cmd, y_cmd, x_true, y_cmd, SCAN.grating.height(x_true, y_cmd), mask)
    before = raster_metrics(run, SCAN, slice(0, 4))
    after = raster_metrics(run, SCAN, slice(4, None))
    assert before.image_rms_error == 0.0 and before.x_rms_error == 0.0
    assert after.image_rms_error == pytest.approx(math.sqrt(w / PITCH))
    assert after.x_rms_error == pytest.approx(w)


def test_rms_helpers_ignore_empty_pixels_and_masked_samples():
    image = np.array([[1.0, np.nan], [0.0, 1.0]])
    assert image_rms_error(image, np.array([[0.0, 0.0], [0.0, 1.0]])) == pytest.approx(
        math.sqrt(1 / 3))
    assert math.isnan(image_rms_error(np.full((2, 2), np.nan), np.zeros((2, 2))))
    assert position_rms_error([1.0, 5.0], [0.0, 0.0], [True, False]) == 1.0


def test_the_profile_row_is_the_middle_of_a_pillar_band():
    true = np.zeros((12, 4))
    true[2:5, :2] = 1.0
    true[7:10, :2] = 1.0
    assert profile_row(true) == 8 and profile_row(true, near=0) == 3


def _png(fig) -> bytes:
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=40)   # small: the test checks it renders
    return buffer.getvalue()


def _labels_inside(fig) -> bool:
    """Every axis label lies on the canvas (constrained layout with square images can push
    the left column's labels off it)."""
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    width, height = fig.canvas.get_width_height()
    for ax in fig.axes:
        for label in (ax.xaxis.label, ax.yaxis.label):
            box = label.get_window_extent(renderer)
            if label.get_text() and (box.x0 < 0 or box.y0 < 0 or box.x1 > width
                                     or box.y1 > height):
                return False
    return True


def test_the_figures_render():
    run, shifted = _run(label="perfect"), _run(x_shift=0.05, label="shifted")
    fig = plot_raster_run(shifted, SCAN, "one run\nmetrics")
    assert _labels_inside(fig)
    png = _png(fig)
    assert png.startswith(b"\x89PNG") and len(png) > 5_000
    fig = plot_raster_comparison([run, shifted, run], SCAN, "three runs")
    assert _labels_inside(fig)
    png = _png(fig)
    assert png.startswith(b"\x89PNG") and len(png) > 5_000
    fig = plot_raster_comparison([run, shifted], SCAN, "a change", profile_rows=[1, 5],
                                 change_row=4, change_label="payload")
    assert len(fig.axes[0].get_title()) and "before" in fig.axes[0].get_title()
    assert _png(fig).startswith(b"\x89PNG")
