"""Resolve: from shaded visible pixels to full images (colour with alpha, depth)."""

from __future__ import annotations

import numpy as np

from polyshade_cli.raster import Fragments


def color_image(frags: Fragments, colors: np.ndarray, background: tuple[float, float, float],
                transparent: bool) -> np.ndarray:
    """The (H, W, 4) float32 linear RGBA image: ``colors`` (3, P) at the covered pixels with
    alpha 1, and elsewhere the background colour with alpha 1, or alpha 0 (and black) if
    ``transparent``."""
    fill = (0.0, 0.0, 0.0, 0.0) if transparent else (*background, 1.0)
    image = np.empty((frags.height * frags.width, 4), dtype=np.float32)
    image[:] = fill
    image[frags.pixel, :3] = colors.T
    image[frags.pixel, 3] = 1.0
    return image.reshape(frags.height, frags.width, 4)


def depth_image(frags: Fragments) -> np.ndarray:
    """The (H, W) float32 view-depth image; +inf where nothing is drawn."""
    depth = np.full(frags.height * frags.width, np.inf, dtype=np.float32)
    depth[frags.pixel] = frags.depth
    return depth.reshape(frags.height, frags.width)
