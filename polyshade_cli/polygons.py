"""Triangulation of the polygons mesh files store (quads and n-gons).

A fan from the first corner is right only for convex polygons: on a concave one its
triangles overlap and stick out. Quads choose the diagonal that keeps both triangles facing
the polygon's way; bigger polygons are cut by ear clipping in their own plane (the plane of
the Newell normal, which is defined for non-planar polygons too). Every triangle keeps the
polygon's winding.
"""

from __future__ import annotations

import numpy as np


def triangulate_polygons(vertices: np.ndarray, corners: np.ndarray, sizes: np.ndarray
                         ) -> np.ndarray:
    """Triangles (T, 3) int64 covering polygons of ``vertices`` (V, 3): polygon k has
    ``sizes[k]`` >= 3 corners, the next ones of ``corners`` (C,) int64 in winding order, and
    gives ``sizes[k] - 2`` triangles, in the polygons' order."""
    sizes = np.asarray(sizes, dtype=np.int64)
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
            for k, poly in zip(members, polys, strict=True):
                out[first_tri[k]:first_tri[k] + size - 2] = ear_clip(vertices, poly)
    return out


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


def ear_clip(vertices: np.ndarray, polygon: np.ndarray) -> np.ndarray:
    """Triangles (n - 2, 3) of one polygon (n,) by ear clipping in the plane of its Newell
    normal. An ear is a convex corner whose triangle holds no other corner (corners at the
    same position as one of its own, as where a polygon touches itself, do not count); if
    rounding or a self-intersecting outline leaves no ear, the most convex corner is cut."""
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
    left = list(range(len(polygon)))
    triangles = []
    while len(left) > 3:
        k = _find_ear(xy, left)
        triangles.append((left[k - 1], left[k], left[(k + 1) % len(left)]))
        left.pop(k)
    triangles.append(tuple(left))
    return polygon[np.array(triangles)]


def _find_ear(xy: np.ndarray, left: list[int]) -> int:
    """Position in ``left`` of the corner to cut next (see ``ear_clip``)."""
    ring = np.asarray(left)
    a, b, c = xy[np.roll(ring, 1)], xy[ring], xy[np.roll(ring, -1)]
    turn = _cross(b - a, c - a)
    for k in np.argsort(-turn, kind="stable"):
        if turn[k] <= 1e-12:
            break
        others = xy[ring]
        corners = np.stack([a[k], b[k], c[k]])
        same = (others[:, None, :] == corners[None]).all(axis=2).any(axis=1)
        inside = ((_cross(b[k] - a[k], others - a[k]) >= 0)
                  & (_cross(c[k] - b[k], others - b[k]) >= 0)
                  & (_cross(a[k] - c[k], others - c[k]) >= 0) & ~same)
        if not inside.any():
            return int(k)
    return int(np.argmax(turn))


def _cross(p: np.ndarray, q: np.ndarray) -> np.ndarray:
    """z of the 2-D cross product of (..., 2) arrays."""
    return p[..., 0] * q[..., 1] - p[..., 1] * q[..., 0]
