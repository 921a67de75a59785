"""Visibility: the nearest fragment of every pixel, in one pass per facing.

Per fragment a 64-bit key (depth bits << 32 | triangle) is reduced with ``np.minimum.at``; the
nearest fragment wins and equal depths go to the lower triangle index, deterministically.
A triangle whose set-up is bit-identical to a lower one's (a repeated face) would only repeat
its fragments and lose every tie, so it is skipped: coverage costs the distinct triangles,
even when 10^6 copies of one triangle cover the whole image. Front faces go first; back faces
lying wholly behind what they drew (checked per 32-pixel block) are then skipped."""

from __future__ import annotations

import numpy as np

from polyshade_cli.pipeline.raster.coverage import (
    Chunk,
    cover_chunks,
    depth_measure_keys,
)
from polyshade_cli.pipeline.raster.setup import RasterSetup

OCCLUSION_BITS = 5


OCCLUSION_BLOCK = 1 << OCCLUSION_BITS  # pixel blocks of the occlusion test of back faces


THREAD_BUFFER_BYTES = 1 << 29  # the threads' key buffers together (512 MB): fewer threads


REPEAT_CHECK_OVERDRAW = 8
"""Repeated triangles are looked for (``repeated_triangles``) only when the triangles' pixel
boxes add up to more than this many images: ordinary meshes stay below 1.5 (a 1M-triangle
mesh filling the image: 1.4), where the search would cost more than it could save."""


EMPTY_KEY = np.uint64(0xFFFF_FFFF_FFFF_FFFF)


def resolve_visibility(setup: RasterSetup, width: int, height: int, threads: int = 1,
                       occlusion: bool = True) -> np.ndarray:
    """The nearest fragment of every pixel: (width * height,) uint64 keys, depth key in the
    high 32 bits and the triangle in the low ones (``EMPTY_KEY`` where nothing is drawn).

    With ``occlusion`` the front faces are resolved first and the back faces lying wholly
    behind them are then skipped (``hidden_behind``): on a closed mesh seen from outside
    that is nearly all of them. The result is the same as without. Triangles that repeat
    a lower one (``repeated_triangles``) are skipped either way when the boxes add up to
    more than ``REPEAT_CHECK_OVERDRAW`` images, which changes nothing either.
    """
    drawn = setup.drawn
    b = setup.boxes_of(drawn)
    box_area = int(((b[2] - b[0] + 1) * (b[3] - b[1] + 1)).sum())
    if box_area > REPEAT_CHECK_OVERDRAW * width * height:
        drawn = drawn[~repeated_triangles(setup)]
    # else coverage costs a few images at most: the search would not pay
    if not occlusion:
        return _resolve(setup, drawn, width, height, threads)
    is_front = setup.front[drawn]
    front, back = drawn[is_front], drawn[~is_front]
    keys = _resolve(setup, front, width, height, threads)
    back = back[~hidden_behind(setup, back, keys, width, height)]
    if len(back):  # into the same buffer: the minimum is order-free
        _resolve(setup, back, width, height, threads, into=keys)
    return keys


def repeated_triangles(setup: RasterSetup) -> np.ndarray:
    """Mask (R,) of the drawn triangles (``setup.drawn``) whose snapped corners and corner
    depth measures (1 / W in perspective, the depth otherwise) are bit-identical to those of
    a lower-numbered one.

    Everything coverage computes for a triangle follows from these, so such a triangle has
    exactly the fragments of the lower one, with the same depth keys, and loses every tie
    to it. Found with one sort of a 64-bit hash of the rows and an exact comparison of
    neighbours: a hash collision can at worst leave a copy unmarked, never mark a triangle
    that differs.
    """
    drawn = setup.drawn
    count = len(drawn)
    corners = np.ascontiguousarray(np.concatenate([np.take(setup.x, drawn, axis=1),
                                                   np.take(setup.y, drawn, axis=1)]).T)
    weights = np.ascontiguousarray(setup.corner_weights(drawn).T)  # (R, 3)
    rows = np.concatenate([corners.view(np.uint64), weights.view(np.uint64)],
                          axis=1)  # (R, 6): the int32 corners in pairs, the weights
    digest = np.zeros(count, dtype=np.uint64)
    for column in rows.T:
        digest = _mix(digest ^ column)
    order = np.argsort(digest, kind="stable")  # copies of a row: ascending, first one first
    ordered = rows[order]
    repeated = np.zeros(count, dtype=bool)
    repeated[order[1:]] = (ordered[1:] == ordered[:-1]).all(axis=1)
    return repeated


def _mix(x: np.ndarray) -> np.ndarray:
    """The splitmix64 finaliser: a bijection of uint64 that scatters every input bit."""
    x = (x ^ (x >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
    x = (x ^ (x >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
    return x ^ (x >> np.uint64(31))


def hidden_behind(setup: RasterSetup, tri: np.ndarray, keys: np.ndarray, width: int,
                  height: int) -> np.ndarray:
    """Mask (n,) of the triangles ``tri`` (n,) that cannot show in front of ``keys``
    (width * height,): even their nearest corner (with a margin for the rounding of the
    interpolated depth) is farther than every fragment already in the ``OCCLUSION_BLOCK``
    pixel blocks their box overlaps (a box over at most 2 x 2 blocks; bigger ones are kept).
    A block with an empty pixel hides nothing."""
    b = OCCLUSION_BLOCK
    bw, bh = -(-width // b), -(-height // b)
    # the whole blocks, as a view of the keys (rows of blocks first: a reduction over the
    # outer axis runs on whole rows); a block reaching beyond the image hides nothing
    whole_w, whole_h = width // b, height // b
    inner = keys.reshape(height, width)[:whole_h * b, :whole_w * b]
    farthest = np.full((bh, bw), EMPTY_KEY >> np.uint64(32), dtype=np.uint64)
    farthest[:whole_h, :whole_w] = (inner.reshape(whole_h, b, whole_w * b).max(axis=1)
                                    .reshape(whole_h, whole_w, b).max(axis=2)
                                    >> np.uint64(32))
    farthest = farthest.ravel()
    weights = setup.corner_weights(tri)
    if setup.perspective:  # q = 1 / depth: the largest corner q is the nearest
        nearest = weights.max(axis=0) * (1.0 + 1e-5)
    else:
        nearest = weights.min(axis=0) * (1.0 - 1e-5)
    near = depth_measure_keys(nearest, setup.perspective) >> np.uint64(32)
    x0, y0, x1, y1 = setup.boxes_of(tri) >> OCCLUSION_BITS
    fits = (x1 - x0 <= 1) & (y1 - y0 <= 1)
    behind = np.maximum.reduce([farthest[y * bw + x] for x in (x0, x1) for y in (y0, y1)])
    return fits & (near > behind)


def _resolve(setup: RasterSetup, subset: np.ndarray | None, width: int, height: int,
             threads: int, into: np.ndarray | None = None) -> np.ndarray:
    """``resolve_visibility`` of the triangles ``subset`` (all if None), without occlusion;
    with ``into`` (width * height,) resolved into those keys (in place) instead of a new
    buffer.

    With ``threads`` > 1 the chunks are shared out by cost among threads, each resolving into
    its own buffer (NumPy releases the GIL in its loops), as many threads as
    ``THREAD_BUFFER_BYTES`` affords for the image; the buffers are combined with
    ``np.minimum``, which the packed key makes order-free: the result is identical for any
    number of threads.
    """
    chunks = cover_chunks(setup, width, height, subset)

    def resolve(part: list[Chunk], keys: np.ndarray | None = None) -> np.ndarray:
        if keys is None:
            keys = np.full(width * height, EMPTY_KEY, dtype=np.uint64)
        for c in part:
            pixel, tri, key = c.fragments(setup, width)
            np.minimum.at(keys, pixel, key | tri.astype(np.uint64))
        return keys

    # each thread has its own buffer: keep them within THREAD_BUFFER_BYTES together
    affordable = THREAD_BUFFER_BYTES // (width * height * 8)
    threads = max(1, min(threads, len(chunks), affordable))
    if threads == 1:
        return resolve(chunks, into)
    parts: list[list[Chunk]] = [[] for _ in range(threads)]
    load = [0] * threads
    for c in sorted(chunks, key=lambda c: -c.cost):  # largest first, to the least loaded
        k = load.index(min(load))
        parts[k].append(c)
        load[k] += c.cost
    from concurrent.futures import ThreadPoolExecutor  # only here: --threads 1 is the default

    with ThreadPoolExecutor(threads) as pool:
        buffers = list(pool.map(resolve, parts, [into] + [None] * (threads - 1)))
    for other in buffers[1:]:
        np.minimum(buffers[0], other, out=buffers[0])
    return buffers[0]
