"""Compositing (the resolve stage): from shaded visible pixels to full images (colour with
alpha, depth)."""

from __future__ import annotations

import numpy as np

from polyshade_cli.io.image import alpha_levels, png_levels
from polyshade_cli.pipeline.raster.fragments import Fragments


def color_image(frags: Fragments, colors: np.ndarray, background: tuple[float, float, float],
                transparent: bool) -> np.ndarray:
    """The (H, W, 4) float32 linear RGBA image: ``colors`` (3, P) at the covered pixels with
    alpha 1, and elsewhere the background colour with alpha 1, or alpha 0 (and black) if
    ``transparent``. Built channel by channel (1-D scatters are fast) and returned as a
    view."""
    fill = (0.0, 0.0, 0.0, 0.0) if transparent else (*background, 1.0)
    planes = np.empty((4, frags.height * frags.width), dtype=np.float32)
    for c, value in enumerate(fill):
        planes[c].fill(value)
        np.put(planes[c], frags.pixel, colors[c] if c < 3 else np.float32(1.0))
    return planes.T.reshape(frags.height, frags.width, 4)


def depth_image(frags: Fragments) -> np.ndarray:
    """The (H, W) float32 view-depth image; +inf where nothing is drawn."""
    depth = np.full(frags.height * frags.width, np.inf, dtype=np.float32)
    depth[frags.pixel] = frags.depth
    return depth.reshape(frags.height, frags.width)


def png_image(pixel: np.ndarray, shape: tuple[int, int], colors: np.ndarray,
              background: tuple[float, float, float], transparent: bool, bit_depth: int
              ) -> np.ndarray:
    """The PNG pixels (H, W, 3, or 4 if ``transparent``) uint8 or uint16 of the image that
    ``color_image`` makes, encoded as ``io.image.png_pixels`` encodes it, value for value:
    only the covered pixels' colours (3, P) float32 (at the flat indices ``pixel`` (P,),
    ``Fragments.pixel``, of an image of ``shape`` (H, W)) and the background are
    encoded."""
    fill = np.array((0.0, 0.0, 0.0, 0.0) if transparent else (*background, 1.0), np.float32)
    channels = 4 if transparent else 3
    levels = np.concatenate([png_levels(fill[:3], bit_depth),
                             alpha_levels(fill[3:], bit_depth)])[:channels]
    # the background pixel repeated as bytes: a copy at memory speed, unlike a broadcast
    out = np.frombuffer(bytearray(levels.tobytes() * (shape[0] * shape[1])),
                        dtype=levels.dtype).reshape(-1, channels)
    covered = png_levels(colors, bit_depth)
    for c in range(3):  # a column at a time: far faster than scattering rows
        out[:, c][pixel] = covered[c]
    if transparent:
        out[:, 3][pixel] = alpha_levels(np.float32(1.0), bit_depth)
    return out.reshape(*shape, channels)
