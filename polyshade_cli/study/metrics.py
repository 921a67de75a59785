"""Error and artefact measures of rendered images against references, in 8-bit levels.

Images are (H, W, 3) linear RGB in [0, 1]; masks (H, W) bool select the pixels compared.
One level is 1/255 of full intensity.
"""

from __future__ import annotations

import numpy as np

LEVELS = 255.0


def error_levels(image: np.ndarray, reference: np.ndarray, mask: np.ndarray
                 ) -> tuple[float, float]:
    """The largest and the root-mean-square per-channel difference over ``mask``, in
    levels (0, 0 for an empty mask)."""
    diff = np.abs(image[mask] - reference[mask]) * LEVELS
    if diff.size == 0:
        return 0.0, 0.0
    return float(diff.max()), float(np.sqrt((diff * diff).mean()))


def mach_band(image: np.ndarray, reference: np.ndarray, mask: np.ndarray) -> float:
    """Mach-band strength: the 99th percentile of the second differences of the error along
    rows and columns, in levels, over pixels whose two neighbours are in ``mask``.

    The eye amplifies kinks of the intensity (jumps of its slope), not slow errors: an error
    that is linear across a region contributes 0, one whose slope changes by s levels per
    pixel at an edge contributes s there. Gouraud's piecewise-linear intensity makes kinks at
    every edge; Phong's error is smooth.
    """
    error = (image - reference).mean(axis=2) * LEVELS  # luminance-like, (H, W)
    values = []
    for axis in (0, 1):
        inner = mask & np.roll(mask, 1, axis) & np.roll(mask, -1, axis)
        edge = [slice(None)] * 2
        edge[axis] = [0, -1]
        inner[tuple(edge)] = False  # np.roll wraps around
        second = np.roll(error, 1, axis) - 2 * error + np.roll(error, -1, axis)
        values.append(np.abs(second[inner]))
    values = np.concatenate(values)
    return float(np.percentile(values, 99)) if values.size else 0.0


def highlight_error(image: np.ndarray, reference: np.ndarray, mask: np.ndarray) -> float:
    """How far the brightest compared pixel falls short of (or exceeds) the reference's,
    in levels: a highlight missed inside a large triangle shows here first."""
    if not mask.any():
        return 0.0
    return float(abs(image[mask].max(axis=1).max() - reference[mask].max(axis=1).max())
                 * LEVELS)
