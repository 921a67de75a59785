"""Triangle set-up: corners snapped to fixed point, edge functions, the top-left rule and
pixel boxes.

Corners are snapped to a grid with ``SUBPIXEL_BITS`` fractional bits and the edge functions
are evaluated exactly in integers, so two triangles sharing an edge see exactly opposite values
along it; the top-left rule assigns a pixel centre lying exactly on an edge to one triangle
only, so on a closed mesh every pixel is covered exactly once.

The set-up of every triangle is what the cheapest tests need (snapped corners in int32,
twice the area, facing, pixel box); the edge functions are derived from the corners, chunk
by chunk, only for the triangles that are drawn, so the back faces the occlusion test skips
and the triangles without a pixel centre never get them."""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from polyshade_cli.pipeline.clip import ScreenTriangles

SUBPIXEL_BITS = 8


SUBPIXEL = 1 << SUBPIXEL_BITS


HALF = SUBPIXEL // 2  # a pixel centre's offset in fixed point


SMALL_SPAN = 32  # triangles at most this many pixels wide and high are evaluated in int32


@dataclass(frozen=True)
class Edges:
    """The edge functions of some triangles (see ``edge_coefficients``): ``ax``, ``ay``,
    ``dx``, ``dy`` and the top-left bias ``bias`` (see ``top_left_bias``), each (3, n) int64,
    row k for edge k."""

    ax: np.ndarray
    ay: np.ndarray
    dx: np.ndarray
    dy: np.ndarray
    bias: np.ndarray

    def at(self, px: np.ndarray, py: np.ndarray) -> np.ndarray:
        """Edge function values (3, n) int64 at the centres of pixels ``(px, py)`` (n,), one
        per triangle, without the bias: the barycentrics times the area."""
        cx, cy = px * SUBPIXEL + HALF, py * SUBPIXEL + HALF
        return self.dx * (cy - self.ay) - self.dy * (cx - self.ax)


@dataclass(frozen=True)
class RasterSetup:
    """The clipped triangles snapped to fixed point, and which of them can produce pixels.
    Arrays cover every triangle of ``screen`` (N of them) and are indexed by its numbering;
    the edge functions (``edges``) and corner depths (``corner_weights``) are derived only
    for the triangles being drawn.

    Attributes
    ----------
    screen : the clipped triangles.
    drawn : (R,) int64 ascending: the triangles that can produce pixels (not degenerate,
        not culled, a pixel centre in their box); only these are meaningful below.
    x, y : (3, N) int32 snapped corners (row k: corner k, in the source order).
    area : (N,) int64 twice the unsigned area in fixed-point units (> 0 where drawn).
    front : (N,) bool the corners run clockwise in y-down pixels (counter-clockwise in a
        y-up view): the geometric normal faces the viewer.
    perspective : a perspective camera (1 / depth is affine in screen space) or orthographic
        (depth is).
    boxes : (4, N) int32 rows ``x0, y0, x1, y1``: the inclusive pixel boxes of the pixel
        centres the triangles may cover, clamped to the image (empty where not drawn).
    small : (N,) bool the triangle spans at most ``SMALL_SPAN`` pixels each way.
    n_degenerate : triangles dropped because their snapped area is zero.
    n_culled : back-facing triangles dropped by back-face culling.
    n_empty : triangles dropped because their box holds no pixel centre of the image.
    """

    screen: ScreenTriangles
    drawn: np.ndarray
    x: np.ndarray
    y: np.ndarray
    area: np.ndarray
    front: np.ndarray
    perspective: bool
    boxes: np.ndarray
    small: np.ndarray
    n_degenerate: int
    n_culled: int
    n_empty: int

    def edges(self, r: np.ndarray) -> Edges:
        """The edge functions of triangles ``r`` (n,)."""
        ax, ay, dx, dy = edge_coefficients(np.take(self.x, r, axis=1),
                                           np.take(self.y, r, axis=1),
                                           np.where(self.front[r], -1, 1))
        return Edges(ax=ax, ay=ay, dx=dx, dy=dy, bias=top_left_bias(dx, dy))

    def boxes_of(self, r: np.ndarray) -> np.ndarray:
        """The pixel boxes (4, n) int64 (rows ``x0, y0, x1, y1``) of triangles ``r`` (n,)."""
        return np.take(self.boxes, r, axis=1).astype(np.int64)

    def corner_weights(self, r: np.ndarray) -> np.ndarray:
        """The corners' depth weights (3, n) float64 of triangles ``r`` (n,): 1 / W with a
        perspective camera, the depth otherwise (``depth_measure_keys``)."""
        return self.screen.corner_values(r, self.perspective)

    def corner_inv_w(self, r: np.ndarray) -> np.ndarray:
        """The corners' perspective weights 1 / W (3, n) float64 of triangles ``r`` (n,)."""
        return self.screen.corner_values(r, True)

    def band(self, first_row: int, rows: int) -> RasterSetup:
        """The set-up of the band of pixel rows ``first_row`` to ``first_row + rows - 1``
        as an image of its own, ``rows`` high: the corners moved up by ``first_row`` pixels
        (exactly, in fixed point: the edge functions relative to the corners and the
        top-left rule do not change), the boxes clipped to the band and the drawn triangles
        those with a pixel row in it."""
        y0 = np.maximum(self.boxes[1] - first_row, 0)
        y1 = np.minimum(self.boxes[3] - first_row, rows - 1)
        drawn = self.drawn[y0[self.drawn] <= y1[self.drawn]]
        return replace(self, drawn=drawn, y=self.y - np.int32(first_row * SUBPIXEL),
                       boxes=np.stack([self.boxes[0], y0, self.boxes[2], y1]))


def setup_triangles(tris: ScreenTriangles, cull_back: bool, perspective: bool, width: int,
                    height: int) -> RasterSetup:
    """Snap triangles to fixed point for a ``width`` x ``height`` image and find those that
    can draw: not degenerate, with a pixel centre in their box and, if ``cull_back``, not
    back-facing. ``perspective`` tells whether ``tris`` come from a perspective camera (it
    decides the depth measure, see ``depth_measure_keys``)."""
    # Each vertex snapped once and the whole faces' corners gathered from its coordinates,
    # row by corner: int32 (every coordinate lies within the guard band), areas in int64.
    snapped = snapped32(tris.vertex_xy)
    x, y = (np.take(np.ascontiguousarray(snapped[:, c]), tris.whole) for c in (0, 1))
    if len(tris.piece_xy):
        pieces = snapped32(tris.piece_xy)
        x, y = (np.concatenate([v, pieces[..., c].T], axis=1) for c, v in enumerate((x, y)))
    e1x, e1y, e2x, e2y = (v[k] - v[0] for v, k in ((x, 1), (y, 1), (x, 2), (y, 2)))
    signed = e1x.astype(np.int64) * e2y - e1y.astype(np.int64) * e2x
    # Front faces (counter-clockwise in a y-up view) have negative area in y-down pixels.
    front = signed < 0
    degenerate = signed == 0
    culled = (signed > 0) & cull_back
    (x_lo, x_hi), (y_lo, y_hi) = corner_bounds(x), corner_bounds(y)
    (x0, x1), (y0, y1) = pixel_boxes(x_lo, x_hi, width), pixel_boxes(y_lo, y_hi, height)
    empty = (x1 < x0) | (y1 < y0)
    limit = SMALL_SPAN * SUBPIXEL
    return RasterSetup(
        screen=tris, drawn=np.flatnonzero(~(degenerate | culled | empty)), x=x, y=y,
        area=np.abs(signed), front=front, perspective=perspective,
        boxes=np.stack([x0, y0, x1, y1]),
        small=(x_hi - x_lo <= limit) & (y_hi - y_lo <= limit),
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


def edge_coefficients(x: np.ndarray, y: np.ndarray, orientation: np.ndarray
                      ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Edge functions of triangles with corners ``(x, y)`` (3, n) (row k: corner k) whose
    signed areas have the signs ``orientation`` (n,) (+1 or -1).

    Edge k is the edge opposite corner k, through corners k+1 and k+2, directed so that its
    function ``E_k(P) = dx (Py - ay) - dy (Px - ax)`` is positive inside: it then equals the
    unsigned area at corner k, and ``E_k / area`` is the barycentric coordinate of corner k.

    Returns ``(ax, ay, dx, dy)``, each (3, n) int64.
    """
    x, y = x.astype(np.int64), y.astype(np.int64)
    ax, ay = x[[1, 2, 0]], y[[1, 2, 0]]  # corner k + 1
    return ax, ay, (x[[2, 0, 1]] - ax) * orientation, (y[[2, 0, 1]] - ay) * orientation


def top_left_bias(dx: np.ndarray, dy: np.ndarray) -> np.ndarray:
    """0 for top and left edges, -1 for the others (int64, the shape of ``dx`` and ``dy``):
    a pixel centre exactly on an edge is inside only if the edge is top or left
    (``E + bias >= 0``)."""
    return ((dy < 0) | ((dy == 0) & (dx > 0))).astype(np.int64) - 1


def corner_bounds(v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Lowest and highest (n,) of one coordinate of the corners (3, n) of triangles."""
    return np.minimum(np.minimum(v[0], v[1]), v[2]), np.maximum(np.maximum(v[0], v[1]), v[2])


def pixel_boxes(lo: np.ndarray, hi: np.ndarray, size: int) -> tuple[np.ndarray, np.ndarray]:
    """The first and last (n,) pixel, along one axis of ``size`` pixels, whose centre may be
    covered by triangles with fixed-point corner bounds ``lo``, ``hi`` (n,) on that axis,
    clamped to the image; none when first > last. (Arithmetic shifts: floor division.)"""
    first = np.maximum((lo + (SUBPIXEL - HALF - 1)) >> SUBPIXEL_BITS, 0)
    last = np.minimum((hi - HALF) >> SUBPIXEL_BITS, size - 1)
    return first, last
