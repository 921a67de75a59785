"""Triangle set-up: corners snapped to fixed point, edge functions, the top-left rule and
pixel boxes.

Corners are snapped to a grid with ``SUBPIXEL_BITS`` fractional bits and the edge functions
are evaluated exactly in integers, so two triangles sharing an edge see exactly opposite values
along it; the top-left rule assigns a pixel centre lying exactly on an edge to one triangle
only, so on a closed mesh every pixel is covered exactly once."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from polyshade_cli.pipeline.clip import ScreenTriangles

SUBPIXEL_BITS = 8


SUBPIXEL = 1 << SUBPIXEL_BITS


HALF = SUBPIXEL // 2  # a pixel centre's offset in fixed point


SMALL_SPAN = 32  # triangles at most this many pixels wide and high are evaluated in int32


@dataclass(frozen=True)
class RasterSetup:
    """Per-triangle fixed-point set-up of the triangles that can produce pixels.

    Attributes
    ----------
    source : (R,) int64 index into the ``ScreenTriangles``.
    xy : (R, 3, 2) int64 snapped corners, in the source order.
    area : (R,) int64 twice the unsigned area in fixed-point units (> 0).
    front : (R,) bool the corners run clockwise in y-down pixels (counter-clockwise in a
        y-up view): the geometric normal faces the viewer.
    ax, ay, dx, dy : (R, 3) int64 edge functions (see ``edge_coefficients``).
    bias : (R, 3) int64 top-left rule bias (see ``top_left_bias``).
    depth, inv_w : (R, 3) float64 corner depth and perspective weight 1 / W.
    perspective : a perspective camera (1 / depth is affine in screen space) or orthographic
        (depth is).
    boxes : (R, 4) int64 inclusive pixel boxes ``(x0, y0, x1, y1)`` of the pixel centres the
        triangles may cover, clamped to the image (never empty).
    small : (R,) bool the triangle spans at most ``SMALL_SPAN`` pixels each way.
    n_degenerate : triangles dropped because their snapped area is zero.
    n_culled : back-facing triangles dropped by back-face culling.
    n_empty : triangles dropped because their box holds no pixel centre of the image.
    """

    source: np.ndarray
    xy: np.ndarray
    area: np.ndarray
    front: np.ndarray
    ax: np.ndarray
    ay: np.ndarray
    dx: np.ndarray
    dy: np.ndarray
    bias: np.ndarray
    depth: np.ndarray
    inv_w: np.ndarray
    perspective: bool
    boxes: np.ndarray
    small: np.ndarray
    n_degenerate: int
    n_culled: int
    n_empty: int

    def edges_at(self, r: np.ndarray, px: np.ndarray, py: np.ndarray) -> np.ndarray:
        """Edge function values (N, 3) int64 of triangles ``r`` (N,) at the centres of pixels
        ``(px, py)`` (N,), without the bias: the barycentrics times ``area``."""
        cx = (px * SUBPIXEL + HALF)[:, None]
        cy = (py * SUBPIXEL + HALF)[:, None]
        return self.dx[r] * (cy - self.ay[r]) - self.dy[r] * (cx - self.ax[r])


def setup_triangles(tris: ScreenTriangles, cull_back: bool, perspective: bool, width: int,
                    height: int) -> RasterSetup:
    """Snap triangles to fixed point and set up their edge functions for a ``width`` x
    ``height`` image; drop degenerate ones, those whose box holds no pixel centre and, if
    ``cull_back``, back-facing ones. ``perspective`` tells whether ``tris`` come from a
    perspective camera (it decides the depth measure, see ``depth_measure_keys``)."""
    # Each vertex snapped once, the whole faces' corners gathered from them; int32 until the
    # triangles that cannot draw are dropped (every coordinate lies within the guard band).
    xy = snapped32(tris.vertex_xy)[tris.whole]
    if len(tris.piece_xy):
        xy = np.concatenate([xy, snapped32(tris.piece_xy)])
    e1, e2 = (np.subtract(xy[:, k], xy[:, 0], dtype=np.int64) for k in (1, 2))
    signed = e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0]
    # Front faces (counter-clockwise in a y-up view) have negative area in y-down pixels.
    front = signed < 0
    degenerate = signed == 0
    culled = (signed > 0) & cull_back
    lo, hi = corner_bounds(xy)
    boxes = pixel_boxes(lo, hi, width, height)
    empty = (boxes[:, 2] < boxes[:, 0]) | (boxes[:, 3] < boxes[:, 1])
    src = np.flatnonzero(~degenerate & ~culled & ~empty)
    xy, signed, extent = xy[src].astype(np.int64), signed[src], hi[src] - lo[src]
    ax, ay, dx, dy = edge_coefficients(xy, np.sign(signed))
    depth, inv_w = tris.corner_depths(src)
    return RasterSetup(
        source=src, xy=xy, area=np.abs(signed), front=front[src], ax=ax, ay=ay, dx=dx, dy=dy,
        bias=top_left_bias(dx, dy), depth=depth, inv_w=inv_w,
        perspective=perspective, boxes=boxes[src].astype(np.int64),
        small=(extent <= SMALL_SPAN * SUBPIXEL).all(axis=1),
        n_degenerate=int(degenerate.sum()), n_culled=int(culled.sum()),
        n_empty=int((empty & ~degenerate & ~culled).sum()),
    )


SNAP_LIMIT = float(1 << 22)
"""Pixels beyond which no corner of a triangle to draw lies (the guard band keeps them within
about 2^15): positions are clamped to it before snapping, so that the fixed-point values
(at most 2^30) fit int32 even for vertices that no whole face uses (behind the eye)."""


def snapped32(xy: np.ndarray) -> np.ndarray:
    """Screen positions (..., 2) float64 in pixels rounded to the fixed-point grid (int32,
    ``SUBPIXEL`` units); not finite ones (vertices behind the eye) become 0, and all are
    clamped to +-``SNAP_LIMIT`` pixels."""
    xy = np.clip(np.where(np.isfinite(xy), xy, 0.0), -SNAP_LIMIT, SNAP_LIMIT)
    return np.rint(xy * SUBPIXEL).astype(np.int32)


def edge_coefficients(xy: np.ndarray, orientation: np.ndarray
                      ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Edge functions of triangles with corners ``xy`` (R, 3, 2) int64 whose signed areas
    have the signs ``orientation`` (R,) (+1 or -1).

    Edge k is the edge opposite corner k, through corners k+1 and k+2, directed so that its
    function ``E_k(P) = dx (Py - ay) - dy (Px - ax)`` is positive inside: it then equals the
    unsigned area at corner k, and ``E_k / area`` is the barycentric coordinate of corner k.

    Returns ``(ax, ay, dx, dy)``, each (R, 3) int64.
    """
    x, y = xy[..., 0], xy[..., 1]
    ax, ay = np.roll(x, -1, axis=1), np.roll(y, -1, axis=1)  # corner k + 1
    sign = orientation[:, None]
    return ax, ay, (np.roll(x, -2, axis=1) - ax) * sign, (np.roll(y, -2, axis=1) - ay) * sign


def top_left_bias(dx: np.ndarray, dy: np.ndarray) -> np.ndarray:
    """(R, 3) int64: 0 for top and left edges, -1 for the others, from the edge functions'
    ``dx``, ``dy`` (R, 3): a pixel centre exactly on an edge is inside only if the edge is top
    or left (``E + bias >= 0``)."""
    return np.where((dy < 0) | ((dy == 0) & (dx > 0)), 0, -1).astype(np.int64)


def corner_bounds(xy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Lowest and highest corner coordinates (R, 2) of triangles (R, 3, 2)."""
    a, b, c = xy[:, 0], xy[:, 1], xy[:, 2]
    return np.minimum(np.minimum(a, b), c), np.maximum(np.maximum(a, b), c)


def pixel_boxes(lo: np.ndarray, hi: np.ndarray, width: int, height: int) -> np.ndarray:
    """(R, 4) inclusive boxes ``(x0, y0, x1, y1)``, of ``lo``'s integer type, of the pixels
    whose centres may be covered by triangles with fixed-point corner bounds ``lo``, ``hi``
    (R, 2), clamped to the image; empty when x0 > x1 or y0 > y1."""
    x0 = np.maximum(-((HALF - lo[:, 0]) // SUBPIXEL), 0)
    y0 = np.maximum(-((HALF - lo[:, 1]) // SUBPIXEL), 0)
    x1 = np.minimum((hi[:, 0] - HALF) // SUBPIXEL, width - 1)
    y1 = np.minimum((hi[:, 1] - HALF) // SUBPIXEL, height - 1)
    return np.stack([x0, y0, x1, y1], axis=1)
