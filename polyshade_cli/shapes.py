"""Tessellations of simple shapes, as (vertices, faces) arrays.

Used by the bundled scenes (``scenes/generate_meshes.py``), the tests and the benchmarks.
Triangles are wound counter-clockwise seen from outside (the right-hand rule gives the outward
normal); +Y is up.
"""

from __future__ import annotations

import numpy as np

GOLDEN = (1.0 + 5.0**0.5) / 2.0


def normalize(v: np.ndarray) -> np.ndarray:
    """Scale the rows of ``v`` (N, 3) to unit length; returns (N, 3)."""
    return v / np.linalg.norm(v, axis=1, keepdims=True)


def grid_triangles(idx: np.ndarray) -> np.ndarray:
    """Triangulate a grid of vertex indices.

    ``idx`` (R, C) int holds the vertex index of each grid node (repeat the first row/column
    at the end to close a periodic direction). Each cell (i, j) becomes the two triangles
    (idx[i, j], idx[i, j+1], idx[i+1, j]) and (idx[i, j+1], idx[i+1, j+1], idx[i+1, j]), so
    the front side is the one on which the column direction turns counter-clockwise into
    the row direction. Returns (2 (R-1) (C-1), 3) int64.
    """
    a = idx[:-1, :-1].ravel()
    b = idx[:-1, 1:].ravel()
    c = idx[1:, 1:].ravel()
    d = idx[1:, :-1].ravel()
    tri = np.stack([np.stack([a, b, d], axis=1), np.stack([b, c, d], axis=1)], axis=1)
    return tri.reshape(-1, 3).astype(np.int64)


def icosahedron() -> tuple[np.ndarray, np.ndarray]:
    """Regular icosahedron with circumradius 1.

    Returns ``vertices`` (12, 3) float64 and ``faces`` (20, 3) int64, wound outward.
    """
    t = GOLDEN
    v = np.array(
        [
            [-1, t, 0], [1, t, 0], [-1, -t, 0], [1, -t, 0],
            [0, -1, t], [0, 1, t], [0, -1, -t], [0, 1, -t],
            [t, 0, -1], [t, 0, 1], [-t, 0, -1], [-t, 0, 1],
        ],
        dtype=np.float64,
    )  # fmt: skip
    f = np.array(
        [
            [0, 11, 5], [0, 5, 1], [0, 1, 7], [0, 7, 10], [0, 10, 11],
            [1, 5, 9], [5, 11, 4], [11, 10, 2], [10, 7, 6], [7, 1, 8],
            [3, 9, 4], [3, 4, 2], [3, 2, 6], [3, 6, 8], [3, 8, 9],
            [4, 9, 5], [2, 4, 11], [6, 2, 10], [8, 6, 7], [9, 8, 1],
        ],
        dtype=np.int64,
    )  # fmt: skip
    return normalize(v), f


def subdivide_to_sphere(
    vertices: np.ndarray, faces: np.ndarray, levels: int
) -> tuple[np.ndarray, np.ndarray]:
    """Loop-style 1-to-4 subdivision with new vertices projected onto the unit sphere.

    ``vertices`` (V, 3) on the unit sphere, ``faces`` (F, 3). Each edge gets exactly one
    midpoint vertex shared by its two faces (no seams to weld). After ``levels`` steps
    returns (V', 3) and (F 4**levels, 3), winding preserved.
    """
    for _ in range(levels):
        edges = np.sort(faces[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2), axis=1)
        unique, inverse = np.unique(edges, axis=0, return_inverse=True)
        mids = normalize(vertices[unique[:, 0]] + vertices[unique[:, 1]])
        m = (len(vertices) + inverse.reshape(-1, 3)).astype(np.int64)  # (F, 3): m01 m12 m20
        a, b, c = faces[:, 0], faces[:, 1], faces[:, 2]
        m01, m12, m20 = m[:, 0], m[:, 1], m[:, 2]
        faces = np.stack(
            [
                np.stack([a, m01, m20], axis=1),
                np.stack([m01, b, m12], axis=1),
                np.stack([m20, m12, c], axis=1),
                np.stack([m01, m12, m20], axis=1),
            ],
            axis=1,
        ).reshape(-1, 3)
        vertices = np.concatenate([vertices, mids])
    return vertices, faces


def icosphere(levels: int = 4) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Unit sphere from a subdivided icosahedron (``levels=4``: 2562 vertices, 5120 faces).

    Returns ``vertices`` (V, 3), ``faces`` (F, 3) wound outward and the exact smooth
    ``normals`` (V, 3) (equal to the vertices).
    """
    v, f = subdivide_to_sphere(*icosahedron(), levels)
    return v, f, v.copy()


def torus(
    major: float = 1.0, minor: float = 0.35, n_major: int = 48, n_minor: int = 24
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Torus around the Y axis: ring radius ``major``, tube radius ``minor``.

    Point (u, v) = ((R + r cos v) cos u, r sin v, (R + r cos v) sin u) with ``n_major``
    steps in u and ``n_minor`` in v; both directions wrap, so every vertex is unique.
    Returns ``vertices`` (n_major n_minor, 3), ``faces`` (2 n_major n_minor, 3) wound outward
    and exact ``normals`` (n_major n_minor, 3).
    """
    u = 2.0 * np.pi * np.arange(n_major) / n_major
    v = 2.0 * np.pi * np.arange(n_minor) / n_minor
    uu, vv = np.meshgrid(u, v, indexing="ij")  # (n_major, n_minor)
    normals = np.stack(
        [np.cos(vv) * np.cos(uu), np.sin(vv), np.cos(vv) * np.sin(uu)], axis=-1
    ).reshape(-1, 3)
    centre = np.stack([np.cos(uu), np.zeros_like(uu), np.sin(uu)], axis=-1).reshape(-1, 3)
    vertices = major * centre + minor * normals
    idx = np.arange(n_major * n_minor).reshape(n_major, n_minor)
    idx = np.concatenate([idx, idx[:, :1]], axis=1)
    idx = np.concatenate([idx, idx[:1, :]], axis=0)
    # rows run along u, columns along v: (d/dv x d/du) points out of the tube
    return vertices, grid_triangles(idx), normals


def cylinder(
    radius: float = 1.0, height: float = 2.0, sides: int = 12, segments: int = 4
) -> tuple[np.ndarray, np.ndarray]:
    """Capped cylinder around the Y axis, from y = -height/2 to +height/2.

    ``segments + 1`` rings of ``sides`` vertices each, plus one centre vertex per cap; the
    caps share the ring vertices of the side (welded, so the cap edge is a 90-degree crease
    for the renderer's crease-angle test). Returns ``vertices``
    (sides (segments + 1) + 2, 3) and ``faces`` (2 sides segments + 2 sides, 3), wound
    outward.
    """
    theta = 2.0 * np.pi * np.arange(sides) / sides
    y = np.linspace(-height / 2.0, height / 2.0, segments + 1)
    yy, tt = np.meshgrid(y, theta, indexing="ij")  # (segments + 1, sides)
    ring = np.stack([radius * np.cos(tt), yy, -radius * np.sin(tt)], axis=-1).reshape(-1, 3)
    bottom, top = len(ring), len(ring) + 1
    vertices = np.concatenate([ring, [[0.0, y[0], 0.0], [0.0, y[-1], 0.0]]])
    idx = np.arange(len(ring)).reshape(segments + 1, sides)
    side = grid_triangles(np.concatenate([idx, idx[:, :1]], axis=1))
    j = np.arange(sides)
    jn = (j + 1) % sides
    top_ring, bottom_ring = idx[-1], idx[0]
    top_cap = np.stack([np.full(sides, top), top_ring[j], top_ring[jn]], axis=1)
    bottom_cap = np.stack([np.full(sides, bottom), bottom_ring[jn], bottom_ring[j]], axis=1)
    return vertices, np.concatenate([side, top_cap, bottom_cap]).astype(np.int64)


def cube(size: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
    """Axis-aligned cube of edge ``size`` centred on the origin.

    Returns ``vertices`` (8, 3) and quad ``faces`` (6, 4), counter-clockwise seen from
    outside.
    """
    h = size / 2.0
    v = np.array(
        [
            [-h, -h, -h], [h, -h, -h], [h, h, -h], [-h, h, -h],
            [-h, -h, h], [h, -h, h], [h, h, h], [-h, h, h],
        ]
    )  # fmt: skip
    f = np.array(
        [[4, 5, 6, 7], [0, 3, 2, 1], [1, 2, 6, 5], [0, 4, 7, 3], [3, 7, 6, 2], [0, 1, 5, 4]],
        dtype=np.int64,
    )
    return v, f


def ground(size: float = 24.0, cells: int = 12) -> tuple[np.ndarray, np.ndarray]:
    """Square grid in the plane y = 0, ``size`` wide, centred on the origin, normal +Y.

    Returns ``vertices`` ((cells + 1)**2, 3) and ``faces`` (2 cells**2, 3), counter-clockwise
    seen from above.
    """
    s = np.linspace(-size / 2.0, size / 2.0, cells + 1)
    xx, zz = np.meshgrid(s, s, indexing="ij")  # rows along x, columns along z
    vertices = np.stack([xx, np.zeros_like(xx), zz], axis=-1).reshape(-1, 3)
    idx = np.arange(len(vertices)).reshape(cells + 1, cells + 1)
    # (d/dz x d/dx) = +Y
    return vertices, grid_triangles(idx)
