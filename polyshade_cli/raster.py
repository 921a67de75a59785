"""Rasterization into a visibility buffer.

Whole-triangle edge functions evaluated over each triangle's pixel box, vectorized with NumPy:

- Corners are snapped to a fixed-point grid with ``SUBPIXEL_BITS`` fractional bits and the edge
  functions are evaluated exactly in integers, so two triangles sharing an edge see exactly
  opposite values along it. The top-left rule assigns a pixel centre lying exactly on an edge
  to one triangle only: on a closed mesh every pixel is covered exactly once.
- Boxes larger than ``TILE`` pixels are cut into tiles; a tile lying wholly outside one edge is
  dropped before any pixel is tested. Tiles are grouped by their padded size and each group is
  evaluated as (row, column, tile) arrays, in chunks of at most ``CHUNK_ELEMENTS`` pixels, so
  memory stays bounded whatever the triangle count. Triangles spanning at most ``SMALL_SPAN`` pixels
  (most of them, in a large mesh) are evaluated in int32, which halves the memory traffic.
- Visibility is resolved in one pass per facing: per fragment a 64-bit key (depth bits << 32
  | triangle) is reduced with ``np.minimum.at``; the nearest fragment wins and equal depths go
  to the lower triangle index, deterministically. Front faces go first; back faces lying
  wholly behind what they drew (checked per 32-pixel block) are then skipped.

Barycentrics are recomputed afterwards for the visible pixels only (deferred shading).
"""

from __future__ import annotations

from collections.abc import Iterator
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, replace

import numpy as np

from polyshade_cli.clip import ScreenTriangles

SUBPIXEL_BITS = 8
SUBPIXEL = 1 << SUBPIXEL_BITS
HALF = SUBPIXEL // 2  # a pixel centre's offset in fixed point
TILE = 32
PADDED_SIZES = np.array([1, 2, 3, 4, 6, 8, 12, 16, 24, 32])  # tile sizes are rounded up to these
SMALL_SPAN = 32  # triangles at most this many pixels wide and high are evaluated in int32
SLIVER_RATIO = 8  # bigger triangles covering less than 1/8 of their box: row spans
CHUNK_ELEMENTS = 1 << 20
OCCLUSION_BLOCK = 32  # pixel blocks of the occlusion test of back faces
THREAD_BUFFER_BYTES = 1 << 29  # the threads' key buffers together (512 MB): fewer threads
EMPTY_KEY = np.uint64(0xFFFF_FFFF_FFFF_FFFF)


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
        """The fragments where ``mask`` (P,) bool is True."""
        persp = None if self.bary_persp is None else self.bary_persp[:, mask]
        return replace(self, pixel=self.pixel[mask], face=self.face[mask],
                       bary_screen=self.bary_screen[:, mask], bary_persp=persp,
                       depth=self.depth[mask], front=self.front[mask])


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
    xy = np.rint(tris.xy * SUBPIXEL).astype(np.int64)
    e1, e2 = xy[:, 1] - xy[:, 0], xy[:, 2] - xy[:, 0]
    signed = e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0]
    # Front faces (counter-clockwise in a y-up view) have negative area in y-down pixels.
    front = signed < 0
    degenerate = signed == 0
    culled = (signed > 0) & cull_back
    lo, hi = corner_bounds(xy)
    boxes = pixel_boxes(lo, hi, width, height)
    empty = (boxes[:, 2] < boxes[:, 0]) | (boxes[:, 3] < boxes[:, 1])
    src = np.flatnonzero(~degenerate & ~culled & ~empty)
    xy, signed, extent = xy[src], signed[src], hi[src] - lo[src]
    ax, ay, dx, dy = edge_coefficients(xy, np.sign(signed))
    return RasterSetup(
        source=src, xy=xy, area=np.abs(signed), front=front[src], ax=ax, ay=ay, dx=dx, dy=dy,
        bias=top_left_bias(dx, dy), depth=tris.depth[src], inv_w=tris.inv_w[src],
        perspective=perspective, boxes=boxes[src],
        small=(extent <= SMALL_SPAN * SUBPIXEL).all(axis=1),
        n_degenerate=int(degenerate.sum()), n_culled=int(culled.sum()),
        n_empty=int((empty & ~degenerate & ~culled).sum()),
    )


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
    """0 for top and left edges, -1 for the others: a pixel centre exactly on an edge is
    inside only if the edge is top or left (``E + bias >= 0``)."""
    return np.where((dy < 0) | ((dy == 0) & (dx > 0)), 0, -1).astype(np.int64)


def corner_bounds(xy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Lowest and highest corner coordinates (R, 2) of triangles (R, 3, 2)."""
    a, b, c = xy[:, 0], xy[:, 1], xy[:, 2]
    return np.minimum(np.minimum(a, b), c), np.maximum(np.maximum(a, b), c)


def pixel_boxes(lo: np.ndarray, hi: np.ndarray, width: int, height: int) -> np.ndarray:
    """(R, 4) int64 inclusive boxes ``(x0, y0, x1, y1)`` of the pixels whose centres may be
    covered by triangles with fixed-point corner bounds ``lo``, ``hi`` (R, 2), clamped to the
    image; empty when x0 > x1 or y0 > y1."""
    x0 = np.maximum(-((HALF - lo[:, 0]) // SUBPIXEL), 0)
    y0 = np.maximum(-((HALF - lo[:, 1]) // SUBPIXEL), 0)
    x1 = np.minimum((hi[:, 0] - HALF) // SUBPIXEL, width - 1)
    y1 = np.minimum((hi[:, 1] - HALF) // SUBPIXEL, height - 1)
    return np.stack([x0, y0, x1, y1], axis=1)


def split_tiles(boxes: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Cut boxes (R, 4) into tiles of at most ``TILE`` x ``TILE`` pixels.

    Returns the triangle of each tile (N,) int64 and the tiles (N, 4) ``(x0, y0, w, h)``.
    """
    bw = boxes[:, 2] - boxes[:, 0] + 1
    bh = boxes[:, 3] - boxes[:, 1] + 1
    if (bw <= TILE).all() and (bh <= TILE).all() and (bw > 0).all() and (bh > 0).all():
        return np.arange(len(boxes)), np.stack([boxes[:, 0], boxes[:, 1], bw, bh], axis=1)
    live = np.flatnonzero((bw > 0) & (bh > 0))
    bw, bh, boxes = bw[live], bh[live], boxes[live]
    nx, ny = -(-bw // TILE), -(-bh // TILE)
    per = nx * ny
    tri = np.repeat(live, per)
    first = np.repeat(np.cumsum(per) - per, per)
    k = np.arange(len(tri)) - first
    nx_r = np.repeat(nx, per)
    tx = np.repeat(boxes[:, 0], per) + TILE * (k % nx_r)
    ty = np.repeat(boxes[:, 1], per) + TILE * (k // nx_r)
    tw = np.minimum(TILE, np.repeat(boxes[:, 2], per) - tx + 1)
    th = np.minimum(TILE, np.repeat(boxes[:, 3], per) - ty + 1)
    return tri, np.stack([tx, ty, tw, th], axis=1)


def _live_tiles(setup: RasterSetup, tri: np.ndarray, tiles: np.ndarray) -> np.ndarray:
    """Mask (N,) of tiles not lying wholly outside one of their triangle's edges (an edge
    function is affine, so its maximum over a tile is at one of the tile's corner pixels)."""
    x0, y0 = tiles[:, 0], tiles[:, 1]
    x1, y1 = x0 + tiles[:, 2] - 1, y0 + tiles[:, 3] - 1
    best = np.maximum.reduce([setup.edges_at(tri, px, py)
                              for px, py in ((x0, y0), (x1, y0), (x0, y1), (x1, y1))])
    return (best + setup.bias[tri] >= 0).all(axis=1)


def _depth_planes(setup: RasterSetup, tri: np.ndarray, e0: np.ndarray,
                  dtype: type = np.float32) -> np.ndarray:
    """The depth measure ``q`` of ``depth_measure_keys`` as an affine function of the pixel
    offset (i, j) from the pixel where the edge values are ``e0`` (N, 3): (3, N) rows in
    ``dtype`` (q there, step in i, step in j). ``q = sum(E_k w_k) / area`` with w_k = 1 / W_k
    (perspective: q = 1 / depth) or the corner depths (orthographic: q = depth). Relative to
    a tile's origin float32 is ample; across a sliver's whole box float64 is used."""
    weight = (setup.inv_w if setup.perspective else setup.depth)[tri]
    weight = weight / setup.area[tri, None]
    e0 = e0.astype(np.float64)
    step_i = (-setup.dy[tri] * SUBPIXEL).astype(np.float64)
    step_j = (setup.dx[tri] * SUBPIXEL).astype(np.float64)
    return np.stack([np.einsum("nk,nk->n", e, weight) for e in (e0, step_i, step_j)]
                    ).astype(dtype)


@dataclass(frozen=True)
class TileChunk:
    """A batch of tiles padded to one size: triangles ``tri`` (n,), tiles ``tiles`` (n, 4)
    ``(x0, y0, w, h)``, padded to ``gw`` x ``gh``, evaluated in ``dtype``."""

    tri: np.ndarray
    tiles: np.ndarray
    gw: int
    gh: int
    dtype: type

    @property
    def cost(self) -> int:
        return len(self.tri) * self.gw * self.gh

    def fragments(self, setup: RasterSetup, width: int
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        return _cover_chunk(setup, self.tri, self.tiles, self.gw, self.gh, self.dtype, width)


@dataclass(frozen=True)
class SpanChunk:
    """A batch of big triangles, rasterized row by row: ``tri`` (n,) and their pixel boxes
    ``boxes`` (n, 4) ``(x0, y0, x1, y1)``."""

    tri: np.ndarray
    boxes: np.ndarray

    @property
    def cost(self) -> int:
        rows = self.boxes[:, 3] - self.boxes[:, 1] + 1
        return int((rows * (1 + (self.boxes[:, 2] - self.boxes[:, 0] + 1) // 4)).sum())

    def fragments(self, setup: RasterSetup, width: int
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        return _cover_spans(setup, self.tri, self.boxes, width)


def cover_chunks(setup: RasterSetup, width: int, height: int,
                 subset: np.ndarray | None = None) -> list[TileChunk | SpanChunk]:
    """The coverage work of the triangles ``subset`` (indices into ``setup``; all if None),
    in chunks whose arrays stay near ``CHUNK_ELEMENTS`` elements.

    Slivers (big triangles covering less than ``1 / SLIVER_RATIO`` of their box) are
    rasterized as row spans (``_cover_spans``): they cost their rows and pixels, not their
    box. Other triangles are cut into tiles of at most ``TILE`` pixels, those of big ones
    lying wholly outside an edge dropped, and grouped by padded size; triangles spanning at
    most ``SMALL_SPAN`` pixels are evaluated in int32.
    """
    boxes, small = setup.boxes, setup.small
    rows = boxes[:, 3] - boxes[:, 1] + 1
    box_area = rows * (boxes[:, 2] - boxes[:, 0] + 1)
    sliver = ~small & (setup.area * SLIVER_RATIO < box_area * 2 * SUBPIXEL * SUBPIXEL)
    chosen = np.ones(len(small), dtype=bool)
    if subset is not None:
        chosen[:] = False
        chosen[subset] = True
    chunks: list[TileChunk | SpanChunk] = []
    spans = np.flatnonzero(sliver & chosen)
    if len(spans):
        # chunked by rows (the span arrays) and by box area (at most the fragments)
        budget = np.maximum(np.cumsum(rows[spans] * 8) // CHUNK_ELEMENTS,
                            np.cumsum(box_area[spans]) // (4 * CHUNK_ELEMENTS))
        for part in np.split(spans, np.flatnonzero(np.diff(budget)) + 1):
            chunks.append(SpanChunk(part, boxes[part]))
    rest = np.flatnonzero(~sliver & chosen)
    tri, tiles = split_tiles(boxes[rest])
    tri = rest[tri]
    big = np.flatnonzero(~small[tri])
    live = np.ones(len(tri), dtype=bool)
    live[big] = _live_tiles(setup, tri[big], tiles[big])
    tri, tiles = tri[live], tiles[live]
    pw = PADDED_SIZES[np.searchsorted(PADDED_SIZES, tiles[:, 2])]
    ph = PADDED_SIZES[np.searchsorted(PADDED_SIZES, tiles[:, 3])]
    group_key = (pw * (TILE + 1) + ph) * 2 + small[tri]
    order = np.argsort(group_key, kind="stable")
    keys, starts = np.unique(group_key[order], return_index=True)
    ends = np.append(starts[1:], len(order))[:len(starts)]
    for key, start, end in zip(keys, starts, ends, strict=True):
        size, is_small = divmod(int(key), 2)
        gw, gh = divmod(size, TILE + 1)
        step = max(1, CHUNK_ELEMENTS // (gw * gh))
        for s in range(start, end, step):
            sel = order[s:min(s + step, end)]
            chunks.append(TileChunk(tri[sel], tiles[sel], gw, gh,
                                    np.int32 if is_small else np.int64))
    return chunks


def iter_fragments(setup: RasterSetup, width: int,
                   height: int) -> Iterator[tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """Yield every covered (pixel, triangle) pair, chunk by chunk.

    Yields
    ------
    pixel : (n,) int64 flat pixel index.
    tri : (n,) int64 index into ``setup``.
    key : (n,) uint64 depth key of the fragment in the high 32 bits (``depth_measure_keys``).
    """
    for chunk in cover_chunks(setup, width, height):
        yield chunk.fragments(setup, width)


def resolve_visibility(setup: RasterSetup, width: int, height: int, threads: int = 1,
                       occlusion: bool = True) -> np.ndarray:
    """The nearest fragment of every pixel: (width * height,) uint64 keys, depth key in the
    high 32 bits and the triangle in the low ones (``EMPTY_KEY`` where nothing is drawn).

    With ``occlusion`` the front faces are resolved first and the back faces lying wholly
    behind them are then skipped (``hidden_behind``): on a closed mesh seen from outside
    that is nearly all of them. The result is the same as without.
    """
    if not occlusion:
        return _resolve(setup, None, width, height, threads)
    front, back = np.flatnonzero(setup.front), np.flatnonzero(~setup.front)
    keys = _resolve(setup, front, width, height, threads)
    back = back[~hidden_behind(setup, back, keys, width, height)]
    if len(back):
        np.minimum(keys, _resolve(setup, back, width, height, threads), out=keys)
    return keys


def hidden_behind(setup: RasterSetup, tri: np.ndarray, keys: np.ndarray, width: int,
                  height: int) -> np.ndarray:
    """Mask (n,) of the triangles ``tri`` (n,) that cannot show in front of ``keys``
    (width * height,): even their nearest corner (with a margin for the rounding of the
    interpolated depth) is farther than every fragment already in the ``OCCLUSION_BLOCK``
    pixel blocks their box overlaps (a box over at most 2 x 2 blocks; bigger ones are kept).
    A block with an empty pixel hides nothing."""
    b = OCCLUSION_BLOCK
    bw, bh = -(-width // b), -(-height // b)
    grid = np.full((bh * b, bw * b), EMPTY_KEY, dtype=np.uint64)
    grid[:height, :width] = keys.reshape(height, width)
    farthest = grid.reshape(bh, b, bw, b).max(axis=(1, 3)) >> np.uint64(32)
    if setup.perspective:  # q = 1 / depth: the largest corner q is the nearest
        nearest = setup.inv_w[tri].max(axis=1) * (1.0 + 1e-5)
    else:
        nearest = setup.depth[tri].min(axis=1) * (1.0 - 1e-5)
    near = depth_measure_keys(nearest, setup.perspective) >> np.uint64(32)
    boxes = setup.boxes[tri] // b
    fits = (boxes[:, 2] - boxes[:, 0] <= 1) & (boxes[:, 3] - boxes[:, 1] <= 1)
    behind = np.maximum.reduce([farthest[boxes[:, y], boxes[:, x]]
                                for x in (0, 2) for y in (1, 3)])
    return fits & (near > behind)


def _resolve(setup: RasterSetup, subset: np.ndarray | None, width: int, height: int,
             threads: int) -> np.ndarray:
    """``resolve_visibility`` of the triangles ``subset`` (all if None), without occlusion.

    With ``threads`` > 1 the chunks are shared out by cost among threads, each resolving into
    its own buffer (NumPy releases the GIL in its loops), as many threads as
    ``THREAD_BUFFER_BYTES`` affords for the image; the buffers are combined with
    ``np.minimum``, which the packed key makes order-free: the result is identical for any
    number of threads.
    """
    chunks = cover_chunks(setup, width, height, subset)

    def resolve(part: list[TileChunk | SpanChunk]) -> np.ndarray:
        keys = np.full(width * height, EMPTY_KEY, dtype=np.uint64)
        for c in part:
            pixel, tri, key = c.fragments(setup, width)
            np.minimum.at(keys, pixel, key | tri.astype(np.uint64))
        return keys

    # each thread has its own buffer: keep them within THREAD_BUFFER_BYTES together
    affordable = THREAD_BUFFER_BYTES // (width * height * 8)
    threads = max(1, min(threads, len(chunks), affordable))
    if threads == 1:
        return resolve(chunks)
    parts: list[list[TileChunk | SpanChunk]] = [[] for _ in range(threads)]
    load = [0] * threads
    for c in sorted(chunks, key=lambda c: -c.cost):  # largest first, to the least loaded
        k = load.index(min(load))
        parts[k].append(c)
        load[k] += c.cost
    with ThreadPoolExecutor(threads) as pool:
        buffers = list(pool.map(resolve, parts))
    for other in buffers[1:]:
        np.minimum(buffers[0], other, out=buffers[0])
    return buffers[0]


def _cover_chunk(setup: RasterSetup, tri: np.ndarray, tiles: np.ndarray, gw: int, gh: int,
                 dtype: type, width: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Covered pixels of ``n`` tiles padded to ``gh`` x ``gw``; see ``iter_fragments``.

    An edge function is a row part plus a column part, ``E = (e0 + step_j j) + step_i i``, so
    ``E >= 0`` is one broadcast comparison of a (gh, 1, n) against a (1, gw, n) array, the
    triangle axis innermost for NumPy's loops; padding beyond a tile gets a row or column
    part that fails edge 0. ``dtype`` int32 is exact for triangles spanning at most
    ``SMALL_SPAN`` pixels: their edge values over the padded tile stay below 2^29.
    """
    x0, y0 = tiles[:, 0], tiles[:, 1]
    e_origin = setup.edges_at(tri, x0, y0)  # (n, 3) int64
    e0 = (e_origin + setup.bias[tri]).T.astype(dtype)  # (3, n)
    step_i = (setup.dy[tri] * -SUBPIXEL).T.astype(dtype)
    step_j = (setup.dx[tri] * SUBPIXEL).T.astype(dtype)
    jj = np.arange(gh, dtype=dtype)[:, None]  # (gh, 1)
    ii = np.arange(gw, dtype=dtype)[:, None]  # (gw, 1)
    limit = np.iinfo(dtype).max
    inside = None
    for k in range(3):
        rows = e0[k] + step_j[k] * jj  # (gh, n)
        cols = -(step_i[k] * ii)  # (gw, n): E >= 0  <=>  rows >= cols
        if k == 0:
            rows[jj[:, 0, None] >= tiles[:, 3]] = -limit
            cols[ii[:, 0, None] >= tiles[:, 2]] = limit
        test = rows[:, None, :] >= cols[None, :, :]  # (gh, gw, n)
        inside = test if inside is None else np.logical_and(inside, test, out=inside)
    j, i, t = np.nonzero(inside)
    q0, qi, qj = _depth_planes(setup, tri, e_origin)
    q = q0[t] + qi[t] * i.astype(np.float32) + qj[t] * j.astype(np.float32)
    pixel = (y0 * width + x0)[t] + j * width + i
    return pixel, tri[t], depth_measure_keys(q, setup.perspective)


def _cover_spans(setup: RasterSetup, tri: np.ndarray, boxes: np.ndarray, width: int
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Covered pixels of big triangles ``tri`` (n,) with pixel boxes ``boxes`` (n, 4), row by
    row; see ``iter_fragments``.

    On the row of pixel centres ``cy`` an edge function is ``E = A - dy cx`` with ``A = dx (cy -
    ay) + dy ax + bias``, so ``E >= 0`` bounds the column of the centre ``cx = i SUBPIXEL +
    HALF`` from one side: ``i <= floor((A - dy HALF) / (dy SUBPIXEL))`` for ``dy > 0``, ``i >=
    ceil(...)`` for ``dy < 0``, the whole row or nothing for ``dy = 0``. These are the same
    integer inequalities the tiles test, so the spans are exact, and only the pixels inside
    them are generated.
    """
    rows = boxes[:, 3] - boxes[:, 1] + 1
    # the depth measure as a plane over each box, from its first pixel, in float64
    q0, qi, qj = _depth_planes(setup, tri, setup.edges_at(tri, boxes[:, 0], boxes[:, 1]),
                               np.float64)
    pair = np.repeat(np.arange(len(tri)), rows)  # one entry per (triangle, row)
    row = boxes[pair, 1] + (np.arange(len(pair)) - np.repeat(np.cumsum(rows) - rows, rows))
    t = tri[pair]
    dx, dy = setup.dx[t], setup.dy[t]  # (m, 3)
    a = dx * ((row * SUBPIXEL + HALF)[:, None] - setup.ay[t]) + dy * setup.ax[t] + setup.bias[t]
    num = a - dy * HALF
    den = np.where(dy == 0, 1, dy * SUBPIXEL)
    never = np.iinfo(np.int64).max // 4
    upper = np.where(dy > 0, num // den, never).min(axis=1)
    lower = np.where(dy < 0, -((-num) // den), -never).max(axis=1)
    blocked = ((dy == 0) & (a < 0)).any(axis=1)
    first = np.maximum(lower, boxes[pair, 0])
    count = np.where(blocked, 0, np.maximum(np.minimum(upper, boxes[pair, 2]) - first + 1, 0))
    q_first = (q0[pair] + qi[pair] * (first - boxes[pair, 0])
               + qj[pair] * (row - boxes[pair, 1])).astype(np.float32)
    step_i = qi.astype(np.float32)[pair]
    frag = np.repeat(np.arange(len(pair)), count)
    step = np.arange(len(frag)) - np.repeat(np.cumsum(count) - count, count)
    q = q_first[frag] + step_i[frag] * step.astype(np.float32)
    pixel = row[frag] * width + first[frag] + step
    return pixel, t[frag], depth_measure_keys(q, setup.perspective)


def depth_measure_keys(q: np.ndarray, perspective: bool) -> np.ndarray:
    """uint64 keys (N,) whose high 32 bits order fragments from near to far, from the depth
    measure ``q`` (N,) > 0: 1 / depth (perspective, affine in screen space) or the depth
    (orthographic). Positive float32 bits keep their order as unsigned integers; 1 / depth is
    inverted bitwise so that nearer (larger) comes first."""
    bits = q.astype(np.float32).view(np.uint32)
    if perspective:
        bits = ~bits
    return bits.astype(np.uint64) << np.uint64(32)


def key_depths(keys: np.ndarray, perspective: bool) -> np.ndarray:
    """The float32 view depths (N,) held in keys (N,) made by ``depth_measure_keys``."""
    bits = (keys >> np.uint64(32)).astype(np.uint32)
    if perspective:
        return np.float32(1.0) / (~bits).view(np.float32)
    return bits.view(np.float32)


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
    keys = resolve_visibility(setup, width, height, threads)
    pixel = np.flatnonzero(keys != EMPTY_KEY)
    key = keys[pixel]
    r = (key & np.uint64(0xFFFF_FFFF)).astype(np.int64)
    bary_screen, bary_persp = pixel_barycentrics(setup, r, pixel, width, perspective_correct)
    src = setup.source[r]
    piece = src >= tris.n_whole
    if piece.any():
        basis = tris.piece_bary[src[piece] - tris.n_whole].astype(np.float32)  # (n, 3, 3)
        for bary in (bary_screen, bary_persp) if perspective_correct else (bary_screen,):
            bary[:, piece] = np.einsum("kn,nkc->cn", bary[:, piece], basis)
    frags = Fragments(
        width=width, height=height, pixel=pixel, face=tris.face[src],
        bary_screen=bary_screen, bary_persp=bary_persp, depth=key_depths(key, setup.perspective),
        front=setup.front[r], perspective_correct=perspective_correct,
    )
    return frags, setup


def present(indices: np.ndarray, size: int) -> tuple[np.ndarray, np.ndarray]:
    """The distinct values of ``indices`` (any shape) in ``range(size)``, ascending, and a
    (size,) int64 lookup from value to its position among them (-1 where absent)."""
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
    area = setup.area[r, None].astype(np.float64)
    inv_w = setup.inv_w[r]
    inv_w = inv_w / inv_w.max(axis=1, keepdims=True)  # only ratios matter
    x0, y0 = setup.boxes[r, 0], setup.boxes[r, 1]
    at_origin = setup.edges_at(r, x0, y0) / area
    return np.ascontiguousarray(np.concatenate([
        -setup.dy[r] * (SUBPIXEL / area), setup.dx[r] * (SUBPIXEL / area),
        np.stack([x0, y0], axis=1), inv_w, at_origin,
    ], axis=1).T, dtype=np.float32)


def pixel_barycentrics(setup: RasterSetup, r: np.ndarray, pixel: np.ndarray, width: int,
                       perspective_correct: bool = True
                       ) -> tuple[np.ndarray, np.ndarray | None]:
    """Screen-space and (if ``perspective_correct``, else None) perspective-correct
    barycentrics (3, P) float32 at the centres of the pixels ``pixel`` (P,) in their
    triangles ``r`` (P,)."""
    used, lookup = present(r, len(setup.area))
    planes = barycentric_planes(setup, used)
    local = np.take(lookup, r)
    plane = np.take(planes[:8], local, axis=1)
    u = (pixel % width).astype(np.float32) - plane[6]
    v = (pixel // width).astype(np.float32) - plane[7]
    b = plane[0:3] * u + plane[3:6] * v
    b += np.take(planes[11:14], local, axis=1)
    if not perspective_correct:
        return b, None
    bw = b * np.take(planes[8:11], local, axis=1)
    return b, bw / (bw[0] + bw[1] + bw[2])
