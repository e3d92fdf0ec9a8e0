"""The calibration grating and the images of a raster scan."""
import numpy as np
import pytest

from nanopos_plant.topography import Grating, grating_height, scan_image, true_image


def test_the_grating_is_a_square_array_of_pillars():
    grating = Grating(pitch=2.0, step_height=5.0)
    assert grating.height(0.5, 0.5) == 5.0 and grating.height(1.5, 0.5) == 0.0
    assert grating.height(0.5, 1.5) == 0.0 and grating.height(-1.5, -1.5) == 5.0
    packed = grating.packed()
    points = np.random.default_rng(1).uniform(-5, 5, (200, 2))
    compiled = [grating_height(packed, x, y) for x, y in points]
    assert np.array_equal(compiled, grating.height(points[:, 0], points[:, 1]))


def test_a_perfect_scan_images_the_grating():
    grating = Grating(pitch=1.0, step_height=1.0)
    extent, pixels = (0.0, 4.0, 0.0, 4.0), (32, 32)
    x, y = np.meshgrid(np.linspace(0, 4, 641)[:-1] + 1 / 320, np.linspace(0, 4, 641)[:-1] + 1 / 320)
    image = scan_image(x.ravel(), y.ravel(), grating.height(x, y).ravel(), extent, pixels)
    assert np.max(np.abs(image - true_image(grating, extent, pixels))) < 1e-12


def test_a_lagging_stage_shifts_the_edges():
    grating = Grating(pitch=1.0, step_height=1.0)
    extent, pixels = (0.0, 4.0, 0.0, 4.0), (32, 32)
    x, y = np.meshgrid(np.linspace(0, 4, 641)[:-1], np.linspace(0, 4, 641)[:-1])
    heights = grating.height(x - 0.1, y)      # the stage is 0.1 behind where it is told to be
    image = scan_image(x.ravel(), y.ravel(), heights.ravel(), extent, pixels)
    error = image - true_image(grating, extent, pixels)
    assert np.sqrt(np.mean(error**2)) == pytest.approx(np.sqrt(2 * 0.1 * 0.5), rel=0.15)


def test_pixels_without_samples_are_nan_and_masked_samples_are_left_out():
    image = scan_image([0.1, 0.1], [0.1, 0.1], [1.0, 3.0], (0, 1, 0, 1), (2, 2),
                       mask=[True, False])
    assert image[0, 0] == 1.0 and np.isnan(image[1, 1])
