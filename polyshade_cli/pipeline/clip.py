"""Clipping in homogeneous screen space, before the perspective divide.

Triangles are clipped against the near plane (both projections) and a guard band around the
image that keeps every screen coordinate within the rasterizer's fixed-point range. A triangle
crossing a plane is cut into a convex polygon (Sutherland-Hodgman, vectorized over all
crossing triangles) and fanned back into triangles. Each piece remembers its source face and
the barycentric coordinates of its corners in that face, so shading interpolates the source
face's attributes exactly.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

GUARD_BAND_PX = 8192.0  # how far outside the image a screen coordinate may lie


@dataclass(frozen=True)
class ScreenTriangles:
    """Triangles ready to rasterize: the whole source faces (the common case, most often
    every face) by their vertices, indexing per-vertex screen data, and the pieces of the
    faces that were cut with per-corner data. Triangle ``t`` is ``whole[:, t]`` for
    ``t < n_whole``, piece ``t - n_whole`` otherwise.

    Attributes
    ----------
    vertex_xy : (V, 2) float64 screen positions of the vertices (pixels, y down); finite at
        every vertex of a whole face (others, behind the eye, may not be).
    vertex_depth : (V,) float64 view depth of the vertices.
    vertex_inv_w : (V,) float64 perspective weights 1 / W (all 1 for orthographic).
    whole : (3, n_whole) int64 vertex indices of the whole faces (row k: corner k), in the
        faces' order.
    piece_xy : (P, 3, 2) float64 screen positions of the pieces' corners.
    piece_depth, piece_inv_w : (P, 3) float64 their depth and perspective weight.
    face : (T,) int64 source face of each triangle (T = n_whole + P).
    piece_bary : (P, 3, 3) float64; row k holds the barycentric coordinates of corner k of
        a piece with respect to its source face's corners.
    n_outside : source faces dropped entirely (behind the camera or outside the guard band).
    n_clipped : source faces that were cut.
    """

    vertex_xy: np.ndarray
    vertex_depth: np.ndarray
    vertex_inv_w: np.ndarray
    whole: np.ndarray
    piece_xy: np.ndarray
    piece_depth: np.ndarray
    piece_inv_w: np.ndarray
    face: np.ndarray
    piece_bary: np.ndarray
    n_outside: int
    n_clipped: int

    @property
    def n_whole(self) -> int:
        """How many triangles are whole faces (they come first)."""
        return self.whole.shape[1]

    def corner_values(self, index: np.ndarray, perspective_weight: bool) -> np.ndarray:
        """The corners' perspective weights 1 / W (``perspective_weight``) or depths, (3, R)
        float64, of the triangles ``index`` (R,)."""
        vertex, piece = ((self.vertex_inv_w, self.piece_inv_w) if perspective_weight
                         else (self.vertex_depth, self.piece_depth))
        if not len(piece) or index.max(initial=-1) < self.n_whole:
            return vertex[np.take(self.whole, index, axis=1)]
        out = np.empty((3, len(index)))
        cut = index >= self.n_whole
        out[:, ~cut] = vertex[np.take(self.whole, index[~cut], axis=1)]
        out[:, cut] = piece[index[cut] - self.n_whole].T
        return out


def clip_planes(width: int, height: int, near: float) -> np.ndarray:
    """(K, 5) planes p, a point ``(X, Y, W, Z)`` being inside where
    ``p . (X, Y, W, Z, 1) >= 0``: the near plane Z >= near (Z is the view depth, so this holds
    for both projections), then the guard band around a ``width`` x ``height`` image."""
    g = GUARD_BAND_PX
    return np.array([
        (0.0, 0.0, 0.0, 1.0, -near),
        (1.0, 0.0, g, 0.0, 0.0), (-1.0, 0.0, width + g, 0.0, 0.0),
        (0.0, 1.0, g, 0.0, 0.0), (0.0, -1.0, height + g, 0.0, 0.0),
    ])


def plane_distances(hom: np.ndarray, planes: np.ndarray) -> np.ndarray:
    """Signed distances (..., K) of homogeneous points (..., 4) to the planes (K, 5).
    Written out: a matrix product this thin is several times slower in BLAS."""
    return np.stack([sum(hom[..., c] * p[c] for c in range(4) if p[c]) + p[4] for p in planes],
                    axis=-1)


def clip_triangles(hom: np.ndarray, faces: np.ndarray, width: int, height: int,
                   near: float) -> ScreenTriangles:
    """Clip triangles and project them to the screen.

    Parameters
    ----------
    hom : (V, 4) float64 homogeneous screen coordinates of the vertices, in
        the order of ``conventions`` (X, Y, W, Z) (``Camera.project``).
    faces : (F, 3) int64 vertex indices.
    width, height : image size in pixels.
    near : near-plane depth: geometry closer to the camera (or behind it) is cut away.
    """
    planes = clip_planes(width, height, near)
    # Each vertex's side of each plane as bits; a face is whole if all its corners are inside
    # every plane, and outside if its corners share an outside plane.
    corner_bits = outcodes(hom, planes)[faces.T]  # (3, F)
    any_out = corner_bits[0] | corner_bits[1] | corner_bits[2]
    all_out = corner_bits[0] & corner_bits[1] & corner_bits[2]
    whole_idx = np.flatnonzero(any_out == 0)
    cross_idx = np.flatnonzero((any_out != 0) & (all_out == 0))
    whole = faces.T if len(whole_idx) == len(faces) else faces[whole_idx].T

    poly, count = _clip_polygons(hom[faces[cross_idx]], planes)
    piece_attr, piece_src = _fan(poly, count)
    w = piece_attr[..., 2]
    with np.errstate(divide="ignore", invalid="ignore"):  # vertices behind the eye are unused
        vertex_xy, vertex_inv_w = hom[:, :2] / hom[:, 2:3], 1.0 / hom[:, 2]
    face = np.concatenate([whole_idx, cross_idx[piece_src]]) if len(piece_src) else whole_idx
    return ScreenTriangles(
        vertex_xy=vertex_xy, vertex_depth=hom[:, 3], vertex_inv_w=vertex_inv_w,
        whole=np.ascontiguousarray(whole), piece_xy=piece_attr[..., :2] / w[..., None],
        piece_depth=piece_attr[..., 3], piece_inv_w=1.0 / w,
        face=face.astype(np.int64, copy=False), piece_bary=piece_attr[..., 4:7],
        n_outside=int((all_out != 0).sum()), n_clipped=len(cross_idx),
    )


def outcodes(hom: np.ndarray, planes: np.ndarray) -> np.ndarray:
    """(V,) uint8: bit k set where the homogeneous point (V, 4) lies outside plane k of
    ``planes`` (K, 5), K <= 8 (``plane_distances`` < 0), from contiguous columns."""
    columns = [np.ascontiguousarray(hom[:, c]) for c in range(4)]
    bits = np.zeros(len(hom), dtype=np.uint8)
    for k, p in enumerate(planes):
        distance = sum(columns[c] * p[c] for c in range(4) if p[c]) + p[4]
        bits |= (distance < 0.0).view(np.uint8) << np.uint8(k)
    return bits


def _clip_polygons(corners: np.ndarray, planes: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Sutherland-Hodgman on many triangles at once.

    Parameters
    ----------
    corners : (N, 3, 4) homogeneous corners of the triangles to clip.

    Returns
    -------
    poly : (N, M, 7) polygon vertices: (X, Y, W, Z) and barycentrics in the source triangle.
    count : (N,) number of valid vertices of each polygon (0 when clipped away).
    """
    n = len(corners)
    poly = np.concatenate([corners, np.broadcast_to(np.eye(3), (n, 3, 3))], axis=2)
    count = np.full(n, 3)
    for k in range(len(planes)):
        m = poly.shape[1]
        slot = np.arange(m)
        valid = slot[None, :] < count[:, None]
        nxt = np.where(slot[None, :] + 1 < count[:, None], slot[None, :] + 1, 0)
        d = plane_distances(poly[..., :4], planes[k:k + 1])[..., 0]
        d_next = np.take_along_axis(d, nxt, axis=1)
        p_next = np.take_along_axis(poly, nxt[..., None], axis=1)
        keep = valid & (d >= 0.0)
        cut = valid & ((d >= 0.0) != (d_next >= 0.0))
        with np.errstate(divide="ignore", invalid="ignore"):
            t = np.where(cut, d / (d - d_next), 0.0)
        cut_point = poly + t[..., None] * (p_next - poly)
        emitted = np.stack([poly, cut_point], axis=2).reshape(n, 2 * m, 7)
        mask = np.stack([keep, cut], axis=2).reshape(n, 2 * m)
        order = np.argsort(~mask, axis=1, kind="stable")
        poly = np.take_along_axis(emitted, order[..., None], axis=1)
        count = mask.sum(axis=1)
        poly = poly[:, :max(int(count.max(initial=0)), 3)]
    return poly, count


def _fan(poly: np.ndarray, count: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Fan convex polygons (N, M, 7) with ``count`` (N,) vertices into triangles.

    Returns the triangles' corner attributes (P, 3, 7) and the polygon index (P,) of each.
    """
    tris, src = [], []
    for j in range(1, poly.shape[1] - 1):
        rows = np.flatnonzero(count > j + 1)
        tris.append(poly[rows][:, [0, j, j + 1]])
        src.append(rows)
    if not tris:
        return np.zeros((0, 3, 7)), np.zeros(0, dtype=np.int64)
    return np.concatenate(tris), np.concatenate(src)
