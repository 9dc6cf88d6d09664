"""Image features the learners use: the gradient-orientation pyramid and colour histograms.

:func:`gradient_orientation_pyramid` is the HOG-like descriptor of Kjellström et al. (method
§2) on which the sliding-window object detectors are trained; :func:`colour_histogram` and
:func:`histogram_change` give the object reaction of Sun et al. (§3), the change of the colour
histogram around the object acted on.
"""

from __future__ import annotations

from typing import Literal

import cv2
import numpy as np

from semrob.errors import DatasetError

_HIST_RANGES = {"hsv": [0, 180, 0, 256, 0, 256], "bgr": [0, 256, 0, 256, 0, 256]}


def pyramid_length(bins: int = 4, levels: int = 4) -> int:
    """Length of :func:`gradient_orientation_pyramid`'s vector: B·Σ_{l=1..L} 2^(2(L−l))."""
    return bins * sum(4 ** (levels - level) for level in range(1, levels + 1))


def _gray(window: np.ndarray, where: str) -> np.ndarray:
    window = np.asarray(window)
    if window.ndim == 3 and window.shape[2] == 3:
        window = cv2.cvtColor(window.astype(np.float32, copy=False), cv2.COLOR_BGR2GRAY)
    elif window.ndim == 3 and window.shape[2] == 1:
        window = window[:, :, 0]
    elif window.ndim != 2:
        raise DatasetError(f"expected an (H, W) or (H, W, 3) image, got shape {window.shape}",
                           where=where)
    return np.ascontiguousarray(window, dtype=np.float32)


def gradient_orientation_pyramid(window: np.ndarray, *, bins: int = 4,
                                 levels: int = 4) -> np.ndarray:
    """The HOG-like pyramid of method §2: per-cell orientation histograms, levels 1..L.

    The gradient comes from 3×3 Sobel filters (mirrored borders); its orientation
    Φ = arctan(∂W/∂y / ∂W/∂x) is folded into [0, π), so a dark-to-light and a light-to-dark edge
    count alike. Bin k is centred on Φ = kπ/B and covers half a bin width either side (bin 0
    wraps around π), so an edge exactly vertical or horizontal never splits between two bins:
    vertical stripes (intensity changing along x) put all their weight in bin 0, horizontal
    stripes in the bin of π/2. Level l (1..L) cuts the window into 2^(L−l) × 2^(L−l) cells (cell
    of pixel (y, x) at n cells a side: ⌊y·n/H⌋, ⌊x·n/W⌋, so cells nest across levels). Each cell's
    histogram sums the gradient magnitudes of its pixels per bin and is then L1-normalised to sum
    1 (all zeros where the cell has no gradient), which makes the vector invariant to scaling the
    brightness and to the window's size. Order: level 1 (finest) first, cells row by row, bins
    innermost; length B·Σ_{l=1..L} 2^(2(L−l)) (340 for B = L = 4).
    """
    where = "gradient_orientation_pyramid"
    if isinstance(bins, bool) or not isinstance(bins, int) or bins < 1:
        raise DatasetError(f"bins must be a positive integer, got {bins!r}", where=where)
    if isinstance(levels, bool) or not isinstance(levels, int) or levels < 1:
        raise DatasetError(f"levels must be a positive integer, got {levels!r}", where=where)
    gray = _gray(window, where)
    side = 2 ** (levels - 1)  # cells a side at the finest level
    height, width = gray.shape
    if height < side or width < side:
        raise DatasetError(f"a {height}x{width} window is smaller than the {side}x{side} cells "
                           f"of {levels} levels", where=where)
    gx = cv2.Sobel(gray, cv2.CV_32F, 1, 0, ksize=3)
    gy = cv2.Sobel(gray, cv2.CV_32F, 0, 1, ksize=3)
    magnitude = np.hypot(gx, gy, dtype=np.float64)
    phi = np.mod(np.arctan2(gy, gx, dtype=np.float64), np.pi)
    b = np.floor(phi * (bins / np.pi) + 0.5).astype(np.int64) % bins
    row = (np.arange(height) * side) // height
    col = (np.arange(width) * side) // width
    cell = (row[:, None] * side + col[None, :]) * bins + b
    hist = np.bincount(cell.ravel(), weights=magnitude.ravel(), minlength=side * side * bins)
    hist = hist.reshape(side, side, bins)
    parts = []
    for _ in range(levels):
        total = hist.sum(axis=2, keepdims=True)
        parts.append(np.divide(hist, total, out=np.zeros_like(hist), where=total > 0).ravel())
        n = hist.shape[0] // 2
        if n:  # the next level's cell is the sum of 2×2 of this level's (unnormalised) cells
            hist = hist.reshape(n, 2, n, 2, bins).sum(axis=(1, 3))
    return np.concatenate(parts)


def colour_histogram(image_bgr: np.ndarray, *, bins: tuple[int, int, int] = (8, 8, 8),
                     mask: np.ndarray | None = None,
                     space: Literal["hsv", "bgr"] = "hsv") -> np.ndarray:
    """The joint 3-D colour histogram of a BGR uint8 image (under ``mask``), flattened, sum 1."""
    where = "colour_histogram"
    image = np.asarray(image_bgr)
    if image.ndim != 3 or image.shape[2] != 3 or image.dtype != np.uint8:
        raise DatasetError(f"expected an (H, W, 3) uint8 BGR image, got {image.shape} "
                           f"{image.dtype}", where=where)
    if space not in _HIST_RANGES:
        raise DatasetError(f"space must be one of {sorted(_HIST_RANGES)}, got {space!r}",
                           where=where)
    if len(bins) != 3 or any(isinstance(b, bool) or not isinstance(b, int) or b < 1 for b in bins):
        raise DatasetError(f"bins must be three positive integers, got {bins!r}", where=where)
    if mask is not None:
        mask = np.asarray(mask)
        if mask.shape != image.shape[:2]:
            raise DatasetError(f"mask shape {mask.shape} is not the image's {image.shape[:2]}",
                               where=where)
        mask = (mask != 0).astype(np.uint8)
        if not mask.any():
            raise DatasetError("the mask selects no pixel", where=where)
    if space == "hsv":
        image = cv2.cvtColor(image, cv2.COLOR_BGR2HSV)
    hist = cv2.calcHist([image], [0, 1, 2], mask, list(bins), _HIST_RANGES[space]).ravel()
    return (hist / hist.sum()).astype(np.float64)


def histogram_change(before: np.ndarray, after: np.ndarray) -> float:
    """How much a colour histogram changed: 1 − Σ min(p, q), in [0, 1], 0 when identical.

    Both are normalised to sum 1 first; the value is one minus their histogram intersection,
    which for normalised histograms equals half their L1 distance (the total-variation distance:
    the share of pixels that would have to change bin to turn one into the other).
    """
    p = np.asarray(before, dtype=np.float64).ravel()
    q = np.asarray(after, dtype=np.float64).ravel()
    if p.shape != q.shape:
        raise DatasetError(f"histograms differ in size: {p.size} and {q.size}",
                           where="histogram_change")
    sp, sq = p.sum(), q.sum()
    if not (sp > 0 and sq > 0) or (p < 0).any() or (q < 0).any():
        raise DatasetError("histograms must be non-negative and not all zero",
                           where="histogram_change")
    return float(max(0.0, 1.0 - np.minimum(p / sp, q / sq).sum()))
