"""Feature functions: the gradient-orientation pyramid and colour histograms, on synthetic data."""

from __future__ import annotations

import numpy as np
import pytest

from semrob.errors import DatasetError
from semrob.perception.features import (
    colour_histogram, gradient_orientation_pyramid, histogram_change, pyramid_length,
)


def _stripes(vertical: bool, size: int = 64, period: int = 8) -> np.ndarray:
    """Sinusoidal stripes; vertical ones change along x."""
    t = np.arange(size)
    wave = 100 + 80 * np.sin(2 * np.pi * t / period)
    img = np.tile(wave, (size, 1)) if vertical else np.tile(wave[:, None], (1, size))
    return np.round(img).astype(np.uint8)


def _levels(vector: np.ndarray, bins: int, levels: int) -> list[np.ndarray]:
    """Split a pyramid vector into its levels' (cells, bins) histograms."""
    out, start = [], 0
    for level in range(1, levels + 1):
        cells = 4 ** (levels - level)
        out.append(vector[start:start + cells * bins].reshape(cells, bins))
        start += cells * bins
    assert start == vector.size
    return out


def test_length_340_for_four_bins_four_levels():
    v = gradient_orientation_pyramid(np.random.default_rng(0).integers(0, 255, (64, 64)))
    assert v.shape == (340,) and pyramid_length(4, 4) == 340


@pytest.mark.parametrize("bins, levels", [(4, 1), (9, 3), (6, 2), (3, 5), (8, 4)])
def test_length_for_other_bins_and_levels(bins, levels):
    v = gradient_orientation_pyramid(np.random.default_rng(1).integers(0, 255, (48, 40)),
                                     bins=bins, levels=levels)
    expected = bins * sum(2 ** (2 * (levels - l)) for l in range(1, levels + 1))
    assert v.shape == (expected,) == (pyramid_length(bins, levels),)


@pytest.mark.parametrize("bins", [4, 6, 8])
def test_vertical_stripes_weigh_in_orientation_zero(bins):
    v = gradient_orientation_pyramid(_stripes(vertical=True), bins=bins)
    for hist in _levels(v, bins, 4):
        np.testing.assert_allclose(hist[:, 0], 1.0)
        np.testing.assert_allclose(hist[:, 1:], 0.0, atol=1e-12)


@pytest.mark.parametrize("bins", [4, 6, 8])
def test_horizontal_stripes_weigh_in_orientation_half_pi(bins):
    v = gradient_orientation_pyramid(_stripes(vertical=False), bins=bins)
    half_pi = bins // 2  # bin k is centred on k·π/B
    for hist in _levels(v, bins, 4):
        np.testing.assert_allclose(hist[:, half_pi], 1.0)
        np.testing.assert_allclose(np.delete(hist, half_pi, axis=1), 0.0, atol=1e-12)


def test_diagonal_stripes_weigh_in_orientation_quarter_pi():
    y, x = np.mgrid[0:64, 0:64]
    img = 100 + 80 * np.sin(2 * np.pi * (x + y) / 12)  # gradient along (1, 1): Φ = π/4
    hist = _levels(gradient_orientation_pyramid(img, bins=4), 4, 4)[-1][0]
    assert hist[1] > 0.9  # the rest is the border, where mirroring bends diagonal stripes


def test_cells_follow_the_window_layout():
    img = np.zeros((64, 64))
    img[:, :32] = _stripes(True)[:, :32]  # left half vertical stripes, right half horizontal
    img[:, 32:] = _stripes(False)[:, 32:]
    finest = _levels(gradient_orientation_pyramid(img, bins=4, levels=2), 4, 2)[0]  # 2x2 cells
    assert finest[0].argmax() == 0 and finest[2].argmax() == 0  # left column
    assert finest[1].argmax() == 2 and finest[3].argmax() == 2  # right column


def test_brightness_scaling_invariance_and_bgr_input():
    img = np.random.default_rng(2).integers(0, 120, (64, 64)).astype(np.uint8)
    a = gradient_orientation_pyramid(img)
    np.testing.assert_allclose(gradient_orientation_pyramid(img * 2), a, atol=1e-6)
    np.testing.assert_allclose(gradient_orientation_pyramid(img.astype(float) * 0.37), a, atol=1e-6)
    bgr = np.repeat(img[:, :, None], 3, axis=2)
    np.testing.assert_allclose(gradient_orientation_pyramid(bgr), a, atol=1e-5)


def test_cells_are_l1_normalised_and_flat_cells_are_zero():
    img = np.zeros((32, 32))
    img[:16, :16] = np.random.default_rng(3).integers(0, 255, (16, 16))
    levels = _levels(gradient_orientation_pyramid(img, bins=4, levels=3), 4, 3)
    for hist in levels:
        sums = hist.sum(axis=1)
        assert np.all(np.isclose(sums, 1.0) | np.isclose(sums, 0.0))
    assert levels[0][-1].sum() == 0.0  # the bottom-right finest cell has no gradient at all
    assert levels[-1].sum() == pytest.approx(1.0)


def test_pyramid_rejects_bad_input():
    with pytest.raises(DatasetError, match="smaller"):
        gradient_orientation_pyramid(np.zeros((4, 64)), levels=4)
    with pytest.raises(DatasetError, match="bins"):
        gradient_orientation_pyramid(np.zeros((64, 64)), bins=0)
    with pytest.raises(DatasetError, match="shape"):
        gradient_orientation_pyramid(np.zeros((8, 8, 8, 2)))


def _solid(bgr, size=(40, 50)):
    return np.full((*size, 3), bgr, np.uint8)


@pytest.mark.parametrize("space", ["hsv", "bgr"])
def test_colour_histogram_sums_to_one_and_separates_red_from_blue(space):
    red = colour_histogram(_solid((30, 30, 220)), space=space)
    blue = colour_histogram(_solid((220, 40, 30)), space=space)
    assert red.shape == (512,)
    assert red.sum() == pytest.approx(1.0) and blue.sum() == pytest.approx(1.0)
    assert histogram_change(red, blue) == pytest.approx(1.0)
    assert histogram_change(red, red) == pytest.approx(0.0)
    assert red.argmax() != blue.argmax()


def test_colour_histogram_mask_and_bins():
    img = _solid((30, 30, 220))
    img[:, 25:] = (220, 40, 30)
    left = np.zeros(img.shape[:2], bool)
    left[:, :25] = True
    masked = colour_histogram(img, mask=left, bins=(4, 2, 2))
    assert masked.shape == (16,) and masked.max() == pytest.approx(1.0)
    whole = colour_histogram(img, bins=(4, 2, 2))
    assert histogram_change(masked, whole) == pytest.approx(0.5)  # half the pixels changed bin
    with pytest.raises(DatasetError, match="no pixel"):
        colour_histogram(img, mask=np.zeros(img.shape[:2], bool))
    with pytest.raises(DatasetError, match="space"):
        colour_histogram(img, space="lab")


def test_histogram_change_is_bounded_and_symmetric():
    rng = np.random.default_rng(4)
    p, q = rng.random(64), rng.random(64)
    d = histogram_change(p, q)
    assert 0.0 < d < 1.0 and d == pytest.approx(histogram_change(q, p))
    assert d == pytest.approx(0.5 * np.abs(p / p.sum() - q / q.sum()).sum())
    with pytest.raises(DatasetError, match="size"):
        histogram_change(p, q[:10])
