"""Fragments: the visibility buffer compacted to the covered pixels, with barycentrics.

Barycentrics are recomputed after the visibility resolve for the visible pixels only
(deferred shading); ``rasterize`` runs set-up, coverage and visibility and returns them."""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from polyshade_cli.pipeline.clip import ScreenTriangles
from polyshade_cli.pipeline.raster.coverage import key_depths
from polyshade_cli.pipeline.raster.setup import SUBPIXEL, RasterSetup, setup_triangles
from polyshade_cli.pipeline.raster.visibility import EMPTY_KEY, resolve_visibility


@dataclass(frozen=True)
class Fragments:
    """The visibility buffer, compacted to the covered pixels.

    Attributes
    ----------
    width, height : image size in pixels.
    pixel : (P,) int64 flat pixel index ``row * width + column``, ascending.
    face : (P,) int64 visible source face.
    bary_screen : (3, P) float32 barycentric coordinates of the pixel centre in the source
        face (row k for corner k), interpolated linearly in screen space (classic
        Gouraud/Phong interpolation).
    bary_persp : (3, P) float32 perspective-correct barycentric coordinates: the true
        position of the surface point on the face; None unless ``perspective_correct`` (only
        that interpolation uses them).
    depth : (P,) float32 view depth of the surface point.
    front : (P,) bool whether the face's winding is counter-clockwise on screen (its geometric
        normal faces the viewer).
    perspective_correct : whether attributes are interpolated with ``bary_persp``.
    """

    width: int
    height: int
    pixel: np.ndarray
    face: np.ndarray
    bary_screen: np.ndarray
    bary_persp: np.ndarray | None
    depth: np.ndarray
    front: np.ndarray
    perspective_correct: bool = False

    @property
    def bary(self) -> np.ndarray:
        """(3, P) float32 weights for interpolating vertex attributes."""
        return self.bary_persp if self.perspective_correct else self.bary_screen

    def select(self, mask: np.ndarray) -> Fragments:
        """The fragments where ``mask`` (P,) bool is True (or at the indices ``mask``).
        Gathered with ``np.take`` at indices: several times faster than boolean or
        fancy indexing of the (3, P) barycentrics."""
        index = np.flatnonzero(mask) if mask.dtype == bool else mask
        persp = None if self.bary_persp is None else np.take(self.bary_persp, index, axis=1)
        return replace(self, pixel=np.take(self.pixel, index), face=np.take(self.face, index),
                       bary_screen=np.take(self.bary_screen, index, axis=1), bary_persp=persp,
                       depth=np.take(self.depth, index), front=np.take(self.front, index))


def rasterize(tris: ScreenTriangles, width: int, height: int, *, perspective: bool,
              cull_back: bool = False, perspective_correct: bool = False, threads: int = 1
              ) -> tuple[Fragments, RasterSetup]:
    """Rasterize triangles into the visibility buffer.

    ``perspective`` tells whether ``tris`` come from a perspective camera; ``cull_back`` drops
    back faces; ``perspective_correct`` selects the barycentrics kernels interpolate with;
    ``threads`` share the coverage work (``resolve_visibility``; the result does not depend
    on it). Returns the fragments of the visible pixels and the raster set-up (for its
    counts).
    """
    setup = setup_triangles(tris, cull_back, perspective, width, height)
    return visible_fragments(setup, width, height, perspective_correct, threads), setup


def visible_fragments(setup: RasterSetup, width: int, height: int,
                      perspective_correct: bool = False, threads: int = 1,
                      rows: tuple[int, int] | None = None) -> Fragments:
    """The fragments of the visible pixels of set-up triangles (``rasterize``), of the whole
    ``width`` x ``height`` image or, with ``rows = (first, count)``, of that band of rows
    only: the visibility buffer then holds the band alone, and the fragments keep their
    pixel indices in the whole image."""
    first, count = (0, height) if rows is None else rows
    band = setup if rows is None else setup.band(first, count)
    keys = resolve_visibility(band, width, count, threads)
    pixel = np.flatnonzero(keys != EMPTY_KEY)
    key = keys[pixel]
    del keys  # the whole image's buffer, no longer needed: large images peak here
    r = (key & np.uint64(0xFFFF_FFFF)).astype(np.int64)
    bary_screen, bary_persp = pixel_barycentrics(band, r, pixel, width, perspective_correct)
    tris = setup.screen
    piece = r >= tris.n_whole
    if piece.any():
        basis = tris.piece_bary[r[piece] - tris.n_whole].astype(np.float32)  # (n, 3, 3)
        for bary in (bary_screen, bary_persp) if perspective_correct else (bary_screen,):
            bary[:, piece] = np.einsum("kn,nkc->cn", bary[:, piece], basis)
    if first:
        pixel += first * width
    return Fragments(
        width=width, height=height, pixel=pixel, face=tris.face[r],
        bary_screen=bary_screen, bary_persp=bary_persp, depth=key_depths(key, setup.perspective),
        front=setup.front[r], perspective_correct=perspective_correct,
    )


def compact_indices(indices: np.ndarray, size: int) -> tuple[np.ndarray, np.ndarray]:
    """``indices`` (any shape, values in ``range(size)``) compacted: their distinct values,
    ascending, and a (size,) int64 lookup from a value to its position among them (-1
    where absent), so that ``lookup[indices]`` numbers them from 0 (a mask, no sort)."""
    mask = np.zeros(size, dtype=bool)
    mask[indices.ravel()] = True
    used = np.flatnonzero(mask)
    lookup = np.full(size, -1, dtype=np.int64)
    lookup[used] = np.arange(len(used))
    return used, lookup


def barycentric_planes(setup: RasterSetup, r: np.ndarray) -> np.ndarray:
    """For triangles ``r`` (U,), (14, U) float32: the screen-space barycentrics as affine
    functions of the pixel centre's offset from the centre of the first pixel of the
    triangle's box (rows 0-2: d b_k / dx, 3-5: d b_k / dy, in pixels; 11-13: b_k there,
    exact from the integer edge functions), that pixel (6-7) and the corners' 1 / W scaled
    to a maximum of 1 (8-10). The box lies in the image, so the offsets stay small and
    float32 keeps its precision even on a sliver whose corners lie far off screen."""
    area = setup.area[r].astype(np.float64)
    inv_w = setup.corner_inv_w(r)
    inv_w = inv_w / inv_w.max(axis=0)  # only ratios matter
    x0, y0 = setup.boxes_of(r)[:2]
    edges = setup.edges(r)
    at_origin = edges.at(x0, y0) / area
    return np.concatenate([-edges.dy * (SUBPIXEL / area), edges.dx * (SUBPIXEL / area),
                           np.stack([x0, y0]), inv_w, at_origin], dtype=np.float32)


def pixel_barycentrics(setup: RasterSetup, r: np.ndarray, pixel: np.ndarray, width: int,
                       perspective_correct: bool = True
                       ) -> tuple[np.ndarray, np.ndarray | None]:
    """Screen-space and (if ``perspective_correct``, else None) perspective-correct
    barycentrics (3, P) float32 at the centres of the pixels ``pixel`` (P,) in their
    triangles ``r`` (P,)."""
    used, lookup = compact_indices(r, len(setup.area))
    planes = barycentric_planes(setup, used)
    local = np.take(lookup, r)

    def gathered(row: int) -> np.ndarray:  # one row at a time: (P,) temporaries only
        return np.take(planes[row], local)

    u = (pixel % width).astype(np.float32) - gathered(6)
    v = (pixel // width).astype(np.float32) - gathered(7)
    b = np.empty((3, len(pixel)), dtype=np.float32)
    for k in range(3):
        np.multiply(gathered(k), u, out=b[k])
        b[k] += gathered(3 + k) * v
        b[k] += gathered(11 + k)
    del u, v
    if not perspective_correct:
        return b, None
    bw = b * np.take(planes[8:11], local, axis=1)
    return b, bw / (bw[0] + bw[1] + bw[2])


def concatenate_fragments(parts: list[Fragments], width: int, height: int) -> Fragments:
    """The fragments of several disjoint sets of pixels of one ``width`` x ``height`` image
    (``parts``: at least one, in ascending order of their pixels) as one."""
    first = parts[0]
    persp = (None if first.bary_persp is None
             else np.concatenate([p.bary_persp for p in parts], axis=1))
    return Fragments(
        width=width, height=height, pixel=np.concatenate([p.pixel for p in parts]),
        face=np.concatenate([p.face for p in parts]),
        bary_screen=np.concatenate([p.bary_screen for p in parts], axis=1), bary_persp=persp,
        depth=np.concatenate([p.depth for p in parts]),
        front=np.concatenate([p.front for p in parts]),
        perspective_correct=first.perspective_correct,
    )
