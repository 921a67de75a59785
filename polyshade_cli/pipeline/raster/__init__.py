"""Rasterization into a visibility buffer: whole-triangle edge functions evaluated over each
triangle's pixel box, vectorized with NumPy.

``setup`` (fixed point, edge functions, top-left rule) -> ``coverage`` (the fragments of tiles
and spans) -> ``visibility`` (the nearest fragment per pixel) -> ``fragments`` (barycentrics
of the visible pixels: the ``Fragments`` record the shading kernels read).
"""

from polyshade_cli.pipeline.raster.fragments import Fragments, rasterize

__all__ = ["Fragments", "rasterize"]
