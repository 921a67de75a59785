"""Visibility: the nearest fragment of every pixel, in one pass per facing.

Per fragment a 64-bit key (depth bits << 32 | triangle) is reduced with ``np.minimum.at``; the
nearest fragment wins and equal depths go to the lower triangle index, deterministically.
Front faces go first; back faces lying wholly behind what they drew (checked per 32-pixel
block) are then skipped."""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor

import numpy as np

from polyshade_cli.pipeline.raster.coverage import (
    SpanChunk,
    TileChunk,
    cover_chunks,
    depth_measure_keys,
)
from polyshade_cli.pipeline.raster.setup import RasterSetup

OCCLUSION_BLOCK = 32  # pixel blocks of the occlusion test of back faces


THREAD_BUFFER_BYTES = 1 << 29  # the threads' key buffers together (512 MB): fewer threads


EMPTY_KEY = np.uint64(0xFFFF_FFFF_FFFF_FFFF)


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
