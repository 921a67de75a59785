"""The sRGB transfer function, both ways: decoding 8-bit file colours to linear RGB and
encoding linear renders for PNG (8-bit exactly and fast, by table) and for the study's plots.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np


def srgb_to_linear(srgb8: np.ndarray) -> np.ndarray:
    """Decode 8-bit sRGB colours with the sRGB transfer function.

    Parameters
    ----------
    srgb8 : (..., 3) uint8
        Encoded colours, as files store them.

    Returns
    -------
    (..., 3) float32
        Linear RGB in [0, 1].
    """
    return srgb_decode(np.arange(256, dtype=np.float64) / 255.0)[srgb8]


def srgb_decode(encoded: np.ndarray) -> np.ndarray:
    """Decode sRGB-encoded values in [0, 1] (any shape) to linear float32."""
    c = np.asarray(encoded, dtype=np.float64)
    return np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4).astype(np.float32)


def srgb_encode(linear: np.ndarray) -> np.ndarray:
    """The sRGB transfer function applied to linear values (any shape), clamped to [0, 1].

    Parameters
    ----------
    linear : (...) float
        Linear values.

    Returns
    -------
    (...) float64
        Encoded values in [0, 1].
    """
    x = np.clip(linear, 0.0, 1.0).astype(np.float64)
    return np.where(x <= 0.0031308, 12.92 * x, 1.055 * np.power(x, 1.0 / 2.4) - 0.055)


def srgb8_exact(linear: np.ndarray) -> np.ndarray:
    """``rint(srgb_encode(linear) * 255)`` as uint8 (same shape), the definition, for float32
    values."""
    return np.rint(srgb_encode(np.asarray(linear, dtype=np.float32)) * 255).astype(np.uint8)


SRGB8_CELLS = 65536  # cells of [0, 1] in the 8-bit table: narrower than any 8-bit step


def _cell(linear: np.ndarray) -> np.ndarray:
    """The table cell (int32, same shape) of float32 linear values, clamped to [0, 1] (NaN:
    cell 0, which encodes to 0)."""
    x = np.fmin(np.fmax(linear, np.float32(0.0)), np.float32(1.0))  # NaN -> 0
    return (x * np.float32(SRGB8_CELLS - 1)).astype(np.int32)


@lru_cache(maxsize=1)
def _srgb8_table() -> tuple[np.ndarray, np.ndarray]:
    """The 8-bit sRGB encoding as a table of ``SRGB8_CELLS`` cells.

    A boundary is the smallest float32 whose ``srgb8_exact`` reaches a level, found by
    bisection over the ordered float32 bit patterns, so the table is exact.

    Returns
    -------
    before : (SRGB8_CELLS,) uint8
        For each cell, how many of the 255 level boundaries lie in earlier cells.
    inside : (SRGB8_CELLS,) float32
        The boundary inside the cell (NaN, which no value reaches, if none).
    """
    low = np.zeros(255, dtype=np.uint32)  # bits of 0.0
    high = np.full(255, np.float32(1.0).view(np.uint32))
    levels = np.arange(1, 256)
    while (high - low > 1).any():
        mid = low + (high - low) // 2
        reached = srgb8_exact(mid.view(np.float32)) >= levels
        high, low = np.where(reached, mid, high), np.where(reached, low, mid)
    boundaries = high.view(np.float32)
    cells = _cell(boundaries)
    assert (np.diff(cells) > 0).all()  # at most one boundary per cell
    before = np.searchsorted(cells, np.arange(SRGB8_CELLS), side="left").astype(np.uint8)
    inside = np.full(SRGB8_CELLS, np.nan, dtype=np.float32)
    inside[cells] = boundaries
    return before, inside


def srgb8(linear: np.ndarray) -> np.ndarray:
    """``srgb8_exact`` by table: two gathers and a comparison per value instead of a power
    in float64 (a 1024 x 1024 image: ~10x faster), with identical results.

    Parameters
    ----------
    linear : (...) float32
        Linear values (clamped to [0, 1]; NaN encodes to 0).

    Returns
    -------
    (...) uint8
        The 8-bit sRGB levels.
    """
    before, inside = _srgb8_table()
    cell = _cell(linear)
    return np.take(before, cell) + (linear >= np.take(inside, cell)).astype(np.uint8)
