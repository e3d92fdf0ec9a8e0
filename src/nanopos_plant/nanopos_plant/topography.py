"""The sample under the probe: a calibration grating, and the image a raster scan makes of it.

The grating is a square array of square pillars (as the TGQ/TGZ calibration gratings):
height ``step_height`` where both ``x`` and ``y`` lie in the first half of a pitch,
``0`` elsewhere, with positions in the stage's displacement units. The rig samples it at the
stage's true position each sample; the instrument, which believes the commanded position,
puts each sample in the pixel of the reference's ``(x, y)``: ``scan_image`` builds that image,
``true_image`` the grating at the same pixels, so that their difference is what hysteresis,
creep and tracking error do to the picture.
"""
from __future__ import annotations

import dataclasses

import numpy as np

from nanopos_common.checks import finite, positive
from nanopos_common.jit import jit

__all__ = ["Grating", "grating_height", "scan_image", "true_image"]


@dataclasses.dataclass(frozen=True)
class Grating:
    """``pitch``: the grating's period, and ``step_height`` its pillars' height (the image's
    unit); ``origin`` shifts the pattern (displacement units)."""

    pitch: float = 1.0
    step_height: float = 1.0
    origin_x: float = 0.0
    origin_y: float = 0.0

    def __post_init__(self):
        positive("grating pitch", self.pitch)
        positive("grating step_height", self.step_height)
        finite("grating origin_x", self.origin_x)
        finite("grating origin_y", self.origin_y)

    def packed(self) -> np.ndarray:
        return np.array([self.pitch, self.step_height, self.origin_x, self.origin_y])

    def height(self, x, y) -> np.ndarray:
        """The grating's height at positions ``x``, ``y`` (vectorised)."""
        fx = np.mod((np.asarray(x, float) - self.origin_x) / self.pitch, 1.0)
        fy = np.mod((np.asarray(y, float) - self.origin_y) / self.pitch, 1.0)
        return np.where((fx < 0.5) & (fy < 0.5), self.step_height, 0.0)


@jit
def grating_height(packed, x, y):
    """The height at one position, in the compiled loop (``Grating.packed``)."""
    fx = ((x - packed[2]) / packed[0]) % 1.0
    fy = ((y - packed[3]) / packed[0]) % 1.0
    return packed[1] if fx < 0.5 and fy < 0.5 else 0.0


def _pixel_index(values: np.ndarray, low: float, high: float, pixels: int) -> np.ndarray:
    index = np.floor((values - low) / (high - low) * pixels).astype(np.int64)
    return np.where((index >= 0) & (index < pixels), index, -1)


def scan_image(x_commanded, y_commanded, height, extent, pixels: tuple[int, int],
               mask=None) -> np.ndarray:
    """The image as the instrument reconstructs it: the mean ``height`` of the samples whose
    commanded position falls in each pixel (NaN where none does). ``extent`` is
    ``(x_min, x_max, y_min, y_max)``, ``pixels`` ``(n_x, n_y)``; ``mask`` keeps some samples
    only (e.g. the trace lines of the fast axis). Rows are ``y``, columns ``x``."""
    x = np.asarray(x_commanded, float)
    y = np.asarray(y_commanded, float)
    h = np.asarray(height, float)
    keep = np.ones(x.shape, bool) if mask is None else np.asarray(mask, bool)
    n_x, n_y = pixels
    ix = _pixel_index(x, extent[0], extent[1], n_x)
    iy = _pixel_index(y, extent[2], extent[3], n_y)
    keep &= (ix >= 0) & (iy >= 0)
    flat = iy[keep] * n_x + ix[keep]
    sums = np.bincount(flat, weights=h[keep], minlength=n_x * n_y)
    counts = np.bincount(flat, minlength=n_x * n_y)
    with np.errstate(invalid="ignore", divide="ignore"):
        image = sums / counts
    return image.reshape(n_y, n_x)


def true_image(grating: Grating, extent, pixels: tuple[int, int], oversample: int = 4):
    """The grating averaged over each pixel (``oversample`` points a side), on the same grid."""
    n_x, n_y = pixels
    fx = (np.arange(n_x * oversample) + 0.5) / (n_x * oversample)
    fy = (np.arange(n_y * oversample) + 0.5) / (n_y * oversample)
    x = extent[0] + fx * (extent[1] - extent[0])
    y = extent[2] + fy * (extent[3] - extent[2])
    fine = grating.height(x[None, :], y[:, None])
    return fine.reshape(n_y, oversample, n_x, oversample).mean(axis=(1, 3))
