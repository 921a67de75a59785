"""Coverage: the (pixel, triangle, depth key) fragments of set-up triangles.

A box of at most ``TINY`` x ``TINY`` pixel centres (most triangles of a dense mesh) has each
centre tested on its own. Boxes larger than ``TILE`` pixels are cut into tiles; a tile lying
wholly outside one edge is dropped before any pixel is tested. Tiles are grouped by their
padded size and each group is evaluated as (row, column, tile) arrays, in chunks of at most
``CHUNK_ELEMENTS`` pixels, so memory stays bounded whatever the triangle count. Triangles
spanning at most ``SMALL_SPAN`` pixels are evaluated in int32, which halves the memory
traffic; slivers are walked as row spans."""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np

from polyshade_cli.pipeline.raster.setup import HALF, SUBPIXEL, Edges, RasterSetup

TILE = 32


PADDED_SIZES = np.array([1, 2, 3, 4, 6, 8, 12, 16, 24, 32])  # tile sizes are rounded up to these


SLIVER_RATIO = 8  # bigger triangles covering less than 1/8 of their box: row spans


CHUNK_ELEMENTS = 1 << 20


TINY = 2  # boxes of at most TINY x TINY pixel centres: each centre tested alone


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
    edges = setup.edges(tri)
    best = np.maximum.reduce([edges.at(px, py)
                              for px, py in ((x0, y0), (x1, y0), (x0, y1), (x1, y1))])
    return (best + edges.bias >= 0).all(axis=0)


def _depth_planes(setup: RasterSetup, tri: np.ndarray, edges: Edges, e0: np.ndarray,
                  dtype: type = np.float32) -> np.ndarray:
    """The depth measure ``q`` of ``depth_measure_keys`` as an affine function of the pixel
    offset (i, j) from the pixel where the edge values ``edges`` of triangles ``tri`` (N,)
    are ``e0`` (3, N): (3, N) rows in
    ``dtype`` (q there, step in i, step in j). ``q = sum(E_k w_k) / area`` with w_k = 1 / W_k
    (perspective: q = 1 / depth) or the corner depths (orthographic: q = depth). Relative to
    a tile's origin float32 is ample; across a sliver's whole box float64 is used."""
    weight = setup.corner_weights(tri) / setup.area[tri]
    e0 = e0.astype(np.float64)
    step_i = (-edges.dy * SUBPIXEL).astype(np.float64)
    step_j = (edges.dx * SUBPIXEL).astype(np.float64)
    return np.stack([e[0] * weight[0] + e[1] * weight[1] + e[2] * weight[2]
                     for e in (e0, step_i, step_j)]).astype(dtype)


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


@dataclass(frozen=True)
class TinyChunk:
    """A batch of tiny triangles, whose boxes hold at most ``TINY`` x ``TINY`` pixel
    centres: ``tri`` (n,). Each centre of a box is tested on its own."""

    tri: np.ndarray

    @property
    def cost(self) -> int:
        return len(self.tri) * 4

    def fragments(self, setup: RasterSetup, width: int
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        return _cover_tiny(setup, self.tri, width)


Chunk = TileChunk | SpanChunk | TinyChunk


def cover_chunks(setup: RasterSetup, width: int, height: int,
                 subset: np.ndarray | None = None) -> list[Chunk]:
    """The coverage work of the triangles ``subset`` (ascending indices of drawn triangles
    of ``setup``; all of ``setup.drawn`` if None),
    in chunks whose arrays stay near ``CHUNK_ELEMENTS`` elements.

    Tiny triangles (a box of at most ``TINY`` x ``TINY`` pixel centres: most of a dense
    mesh's) have each centre tested alone (``_cover_tiny``). Slivers (big triangles covering
    less than ``1 / SLIVER_RATIO`` of their box) are rasterized as row spans
    (``_cover_spans``): they cost their rows and pixels, not their box. Other triangles are
    cut into tiles of at most ``TILE`` pixels, those of big ones lying wholly outside an edge
    dropped, and grouped by padded size; triangles spanning at most ``SMALL_SPAN`` pixels
    are evaluated in int32.
    """
    chosen = setup.drawn if subset is None else subset
    boxes = setup.boxes_of(chosen).T  # (n, 4)
    cols, rows = boxes[:, 2] - boxes[:, 0] + 1, boxes[:, 3] - boxes[:, 1] + 1
    is_tiny = (cols <= TINY) & (rows <= TINY)
    tiny = chosen[is_tiny]
    step = CHUNK_ELEMENTS // 16
    chunks: list[Chunk] = [TinyChunk(tiny[s:s + step]) for s in range(0, len(tiny), step)]
    keep = ~is_tiny
    chosen, boxes, cols, rows = chosen[keep], boxes[keep], cols[keep], rows[keep]
    small = setup.small[chosen]
    box_area = rows * cols
    sliver = ~small & (setup.area[chosen] * SLIVER_RATIO < box_area * 2 * SUBPIXEL * SUBPIXEL)
    if sliver.any():
        spans = chosen[sliver]
        # chunked by rows (the span arrays) and by box area (at most the fragments)
        budget = np.maximum(np.cumsum(rows[sliver] * 8) // CHUNK_ELEMENTS,
                            np.cumsum(box_area[sliver]) // (4 * CHUNK_ELEMENTS))
        for part in np.split(np.arange(len(spans)), np.flatnonzero(np.diff(budget)) + 1):
            chunks.append(SpanChunk(spans[part], boxes[sliver][part]))
    rest, boxes, small = chosen[~sliver], boxes[~sliver], small[~sliver]
    local, tiles = split_tiles(boxes)
    tri, small = rest[local], small[local]
    big = np.flatnonzero(~small)
    live = np.ones(len(tri), dtype=bool)
    live[big] = _live_tiles(setup, tri[big], tiles[big])
    tri, tiles, small = tri[live], tiles[live], small[live]
    pw = PADDED_SIZES[np.searchsorted(PADDED_SIZES, tiles[:, 2])]
    ph = PADDED_SIZES[np.searchsorted(PADDED_SIZES, tiles[:, 3])]
    group_key = (pw * (TILE + 1) + ph) * 2 + small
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
    edges = setup.edges(tri)
    e_origin = edges.at(x0, y0)  # (3, n) int64
    e0 = (e_origin + edges.bias).astype(dtype)
    step_i = (edges.dy * -SUBPIXEL).astype(dtype)
    step_j = (edges.dx * SUBPIXEL).astype(dtype)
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
    # one flat search and a decode by scalar division (np.nonzero of a 3-D mask and
    # np.divmod each cost about three times more)
    flat = np.flatnonzero(inside)
    ji = flat // len(tri)
    t = flat - ji * len(tri)
    j = ji // gw
    i = ji - j * gw
    q0, qi, qj = _depth_planes(setup, tri, edges, e_origin)
    q = q0[t] + qi[t] * i.astype(np.float32) + qj[t] * j.astype(np.float32)
    pixel = (y0 * width + x0)[t] + j * width + i
    return pixel, tri[t], depth_measure_keys(q, setup.perspective)


def _cover_tiny(setup: RasterSetup, tri: np.ndarray, width: int
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Covered pixels of tiny triangles ``tri`` (n,) (``TinyChunk``); see ``iter_fragments``.

    Each of the at most ``TINY`` x ``TINY`` pixel centres of a box is tested with the same
    integer edge functions, top-left rule and depth planes as a tile of that box, so the
    fragments are the same, without the padding and the search of a tile's mask."""
    edges = setup.edges(tri)
    x0, y0, x1, y1 = setup.boxes_of(tri)
    e_origin = edges.at(x0, y0)
    e_row = e_origin + edges.bias  # at (x0, y0 + j), in the loop
    step_i, step_j = edges.dy * -SUBPIXEL, edges.dx * SUBPIXEL
    q0, qi, qj = _depth_planes(setup, tri, edges, e_origin)
    pixel, index, q = [], [], []
    for j in range(TINY):
        e = e_row
        for i in range(TINY):
            inside = (e[0] >= 0) & (e[1] >= 0) & (e[2] >= 0)
            if i or j:
                inside &= (x1 >= x0 + i) & (y1 >= y0 + j)
            t = np.flatnonzero(inside)
            pixel.append((y0[t] + j) * width + x0[t] + i)
            index.append(t)
            q.append(q0[t] + qi[t] * np.float32(i) + qj[t] * np.float32(j))
            e = e + step_i
        e_row = e_row + step_j
    t = np.concatenate(index)
    return np.concatenate(pixel), tri[t], depth_measure_keys(np.concatenate(q),
                                                             setup.perspective)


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
    edges = setup.edges(tri)
    q0, qi, qj = _depth_planes(setup, tri, edges, edges.at(boxes[:, 0], boxes[:, 1]),
                               np.float64)
    pair = np.repeat(np.arange(len(tri)), rows)  # one entry per (triangle, row)
    row = boxes[pair, 1] + (np.arange(len(pair)) - np.repeat(np.cumsum(rows) - rows, rows))
    t = tri[pair]
    dx, dy = edges.dx[:, pair], edges.dy[:, pair]  # (3, m)
    a = (dx * ((row * SUBPIXEL + HALF) - edges.ay[:, pair]) + dy * edges.ax[:, pair]
         + edges.bias[:, pair])
    num = a - dy * HALF
    den = np.where(dy == 0, 1, dy * SUBPIXEL)
    never = np.iinfo(np.int64).max // 4
    upper = np.where(dy > 0, num // den, never).min(axis=0)
    lower = np.where(dy < 0, -((-num) // den), -never).max(axis=0)
    blocked = ((dy == 0) & (a < 0)).any(axis=0)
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
