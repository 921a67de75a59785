"""Triangulation of the polygons mesh files store (quads and n-gons).

A fan from the first corner is right only for convex polygons: on a concave one its
triangles overlap and stick out. Quads choose the diagonal that keeps both triangles facing
the polygon's way; bigger polygons are cut by ear clipping in their own plane (the plane of
the Newell normal, which is defined for non-planar polygons too). Every triangle keeps the
polygon's winding. Convex polygons (most of them) are fanned, all of one size at once.
"""

from __future__ import annotations

import numpy as np


def triangulate_polygons(vertices: np.ndarray, corners: np.ndarray, sizes: np.ndarray
                         ) -> np.ndarray:
    """Triangles (T, 3) int64 covering polygons of ``vertices`` (V, 3): polygon k has
    ``sizes[k]`` >= 3 corners, the next ones of ``corners`` (C,) int64 in winding order, and
    gives ``sizes[k] - 2`` triangles, in the polygons' order."""
    with np.errstate(all="ignore"):  # non-finite corners give nonsense, refused later
        return _triangulate(vertices, corners, np.asarray(sizes, dtype=np.int64))


def _triangulate(vertices: np.ndarray, corners: np.ndarray, sizes: np.ndarray
                 ) -> np.ndarray:
    """``triangulate_polygons`` without the floating-point warnings: (T, 3) int64 triangles
    of the polygons ``sizes`` (P,) of ``corners`` (C,) into ``vertices`` (V, 3)."""
    counts = sizes - 2
    first_corner = np.cumsum(sizes) - sizes
    first_tri = np.cumsum(counts) - counts
    out = np.empty((int(counts.sum()), 3), dtype=np.int64)
    for size in np.unique(sizes):
        members = np.flatnonzero(sizes == size)
        polys = corners[first_corner[members, None] + np.arange(size)]  # (n, size)
        if size == 3:
            out[first_tri[members]] = polys
        elif size == 4:
            pairs = triangulate_quads(vertices, polys).reshape(-1, 2, 3)
            out[first_tri[members]], out[first_tri[members] + 1] = pairs[:, 0], pairs[:, 1]
        else:
            convex = convex_polygons(vertices[polys])
            fans = np.stack([np.repeat(polys[convex, :1], size - 2, axis=1), polys[convex, 1:-1],
                             polys[convex, 2:]], axis=2)  # (n, size - 2, 3)
            rows = first_tri[members[convex], None] + np.arange(size - 2)
            out[rows.reshape(-1)] = fans.reshape(-1, 3)
            for k, poly in zip(members[~convex], polys[~convex], strict=True):
                out[first_tri[k]:first_tri[k] + size - 2] = ear_clip(vertices, poly)
    return out


def polygon_of_triangles(sizes: np.ndarray) -> np.ndarray | None:
    """The polygon (T,) int64 each triangle of ``triangulate_polygons`` comes from, for
    polygons of ``sizes`` (P,) corners; None if all are triangles."""
    sizes = np.asarray(sizes, dtype=np.int64)
    if (sizes == 3).all():
        return None
    return np.repeat(np.arange(len(sizes)), sizes - 2)


def convex_polygons(points: np.ndarray) -> np.ndarray:
    """Mask (N,) of the polygons with corners ``points`` (N, n, 3) that turn the same way
    as their Newell normal at every corner: a fan from corner 0 triangulates them."""
    normal = newell_normals(points)
    before = points - np.roll(points, 1, axis=1)
    after = np.roll(points, -1, axis=1) - points
    turn = np.einsum("nkc,nc->nk", np.cross(before, after), normal)
    return (turn > 0).all(axis=1)


def newell_normals(points: np.ndarray) -> np.ndarray:
    """Newell normals (N, 3) of polygons with corners ``points`` (N, n, 3): twice the vector
    area, defined for non-planar polygons too."""
    following = np.roll(points, -1, axis=1)
    return np.cross(points, following).sum(axis=1)


def triangulate_quads(vertices: np.ndarray, quads: np.ndarray) -> np.ndarray:
    """Two triangles per quad (Q, 4) -> (2 Q, 3) (rows 2k and 2k + 1 from quad k): split along
    the diagonal 0-2 unless a triangle on that side turns against the quad's normal (vertex 1
    or 3 is reflex), then along 1-3."""
    p = vertices[quads]  # (Q, 4, 3)
    normal = newell_normals(p)

    def faces_with(a: int, b: int, c: int) -> np.ndarray:
        return np.einsum("qc,qc->q", np.cross(p[:, b] - p[:, a], p[:, c] - p[:, a]), normal) > 0

    first = faces_with(0, 1, 2) & faces_with(0, 2, 3)
    second = faces_with(1, 2, 3) & faces_with(1, 3, 0)
    swap = ~first & second
    out = np.stack([quads[:, [0, 1, 2]], quads[:, [0, 2, 3]]], axis=1)
    out[swap] = np.stack([quads[swap][:, [1, 2, 3]], quads[swap][:, [1, 3, 0]]], axis=1)
    return out.reshape(-1, 3)


EPS = 1e-12  # in the polygon's plane coordinates, scaled to [-1, 1]
BLOCK = 256  # corners whose ear test is evaluated at once


def ear_clip(vertices: np.ndarray, polygon: np.ndarray) -> np.ndarray:
    """Triangles (n - 2, 3) of one polygon (n,) by ear clipping in the plane of its Newell
    normal.

    Corners where the outline does not turn (collinear or doubled back, turn within ``EPS``)
    are cut first: their triangles have no area. Then the convex corner with the largest
    triangle that holds no other corner, on its edges included (corners at the same
    position as one of its own, as where a polygon touches itself, do not count); if rounding
    or a self-intersecting outline leaves no such ear, the largest convex one is cut. Only
    the two neighbours of a cut corner are tested again, so n corners cost O(n^2)."""
    points = vertices[polygon]
    normal = newell_normals(points[None])[0]
    length = np.linalg.norm(normal)
    if not length > 0:  # no area (all corners on a line): any triangles will do
        return np.stack([np.full(len(polygon) - 2, polygon[0]), polygon[1:-1], polygon[2:]],
                        axis=1)
    normal = normal / length
    u = np.cross(normal, [1.0, 0.0, 0.0] if abs(normal[0]) < 0.9 else [0.0, 1.0, 0.0])
    u /= np.linalg.norm(u)
    v = np.cross(normal, u)
    xy = np.stack([points @ u, points @ v], axis=1)  # counter-clockwise about the normal
    xy -= xy.mean(axis=0)
    scale = np.abs(xy).max()
    xy /= scale if scale > 0 else 1.0
    m = len(polygon)
    prev, after = np.roll(np.arange(m), 1), np.roll(np.arange(m), -1)
    alive = np.ones(m, dtype=bool)
    turn, ear = np.empty(m), np.empty(m, dtype=bool)
    for start in range(0, m, BLOCK):
        k = np.arange(start, min(start + BLOCK, m))
        turn[k], ear[k] = _ear_tests(xy, k, prev, after, alive)
    triangles = []
    for _ in range(m - 3):
        k = _next_cut(turn, ear, alive)
        p, n = prev[k], after[k]
        triangles.append((p, k, n))
        alive[k] = False
        after[p], prev[n] = n, p
        both = np.array([p, n])
        turn[both], ear[both] = _ear_tests(xy, both, prev, after, alive)
    last = np.flatnonzero(alive)[0]
    triangles.append((prev[last], last, after[last]))
    return polygon[np.array(triangles)]


def _ear_tests(xy: np.ndarray, k: np.ndarray, prev: np.ndarray, after: np.ndarray,
               alive: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Turn (q,) (twice the signed area of its triangle) and ear flag (q,) of the corners
    ``k`` (q,) of the outline linked by ``prev`` and ``after`` through the ``alive`` corners
    (see ``ear_clip``)."""
    corners = np.stack([xy[prev[k]], xy[k], xy[after[k]]], axis=1)  # (q, 3, 2)
    turn = _cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0])
    others = xy[alive]  # (m, 2)
    inside = np.ones((len(k), len(others)), dtype=bool)
    for e in range(3):
        p0, p1 = corners[:, e, None], corners[:, (e + 1) % 3, None]  # (q, 1, 2)
        inside &= _cross(p1 - p0, others[None] - p0) >= -EPS
    q, j = np.nonzero(inside)  # the few candidates: drop those at a corner's own position
    inside[q, j] = ~(others[j, None] == corners[q]).all(axis=2).any(axis=1)
    return turn, (turn > EPS) & ~inside.any(axis=1)


def _next_cut(turn: np.ndarray, ear: np.ndarray, alive: np.ndarray) -> int:
    """The corner to cut next: a flat one, else the ear with the largest triangle, else the
    largest convex corner, else the largest turn."""
    flat = np.flatnonzero(alive & (np.abs(turn) <= EPS))
    if len(flat):
        return int(flat[0])
    for allowed in (alive & ear, alive & (turn > EPS), alive):
        if allowed.any():
            return int(np.argmax(np.where(allowed, turn, -np.inf)))
    raise AssertionError("no corner left")  # unreachable: three corners remain


def _cross(p: np.ndarray, q: np.ndarray) -> np.ndarray:
    """z of the 2-D cross product of (..., 2) arrays."""
    return p[..., 0] * q[..., 1] - p[..., 1] * q[..., 0]
