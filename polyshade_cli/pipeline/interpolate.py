"""Attribute interpolation (the stage between ``raster`` and shading, as nvdiffrast's
``interpolate`` beside its ``rasterize``): per-vertex attributes of a mesh over the fragments
of its faces, through their barycentrics, and the per-polygon values of flat shading (a
polygon of the file's triangles: its centroid, Newell normal and mean colour).

Attributes are component-major (C, V) in and (C, P) out (``conventions``). Gathers use
``np.take``, several times faster than fancy indexing for these shapes.
"""

from __future__ import annotations

import numpy as np

from polyshade_cli.pipeline.prepare import PreparedMesh
from polyshade_cli.pipeline.raster.fragments import compact_indices


def interpolate_over_faces(values: np.ndarray, faces: np.ndarray, face: np.ndarray,
                           bary: np.ndarray) -> np.ndarray:
    """Per-vertex ``values`` (C, V), component-major, interpolated over pixels: (C, P)
    float32, from the pixels' faces ``face`` (P,) (rows of ``faces`` (F, 3)) and barycentrics
    (3, P), through a (3 C, F) table of each face's corner values (``corner_table``): one
    gather per row by the pixels' faces, instead of gathering the corners' vertex indices
    first."""
    return interpolate_table(corner_table(values, faces), face, bary)


def corner_table(values: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """(3 C, F) float32 table of per-vertex ``values`` (C, V) at the corners of ``faces``
    (F, 3): row ``k C + c`` holds component c at corner k."""
    table = np.take(np.ascontiguousarray(values, dtype=np.float32), faces.T, axis=1)
    return table.transpose(1, 0, 2).reshape(-1, len(faces))


def interpolate_table(table: np.ndarray, face: np.ndarray, bary: np.ndarray) -> np.ndarray:
    """A ``corner_table`` (3 C, F) interpolated over pixels of faces ``face`` (P,) with
    barycentrics (3, P): (C, P) float32."""
    c = len(table) // 3
    out = np.take(table[:c], face, axis=1)
    out *= bary[0]
    for k in (1, 2):  # in place: one (C, P) temporary at a time on whole-image arrays
        corner = np.take(table[k * c:(k + 1) * c], face, axis=1)
        corner *= bary[k]
        out += corner
    return out


def polygon_planes(mesh: PreparedMesh, faces: np.ndarray, od: np.ndarray
                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """For the faces ``faces`` (n,) of a mesh with ``polygons``, the centroid (3, n), the
    unit normal (n, 3) and the diffuse colour ((3,), or (3, n) from per-vertex ``od``
    (V, 3)) of each one's polygon, from all the polygon's triangles (present or not): the
    area-weighted mean of their centroids and of their corners' mean colours, and the
    polygon's vector area (the sum of their cross products: its Newell normal, for a
    non-planar polygon too). A polygon of zero area keeps each face's own values."""
    polygons = mesh.polygons
    wanted = np.zeros(int(polygons.max()) + 1, dtype=bool)
    wanted[polygons[faces]] = True
    members = np.flatnonzero(wanted[polygons])  # every triangle of those polygons
    _, number = compact_indices(polygons[members], len(wanted))
    owner = number[polygons[members]]
    count = int(owner.max()) + 1
    corners = mesh.faces[members]
    points = mesh.vertices[corners]  # (m, 3, 3)
    cross = np.cross(points[:, 1] - points[:, 0], points[:, 2] - points[:, 0])
    weight = np.sqrt((cross * cross).sum(axis=1))

    def weighted_mean(values: np.ndarray) -> np.ndarray:  # (C, m) -> (C, count)
        sums = np.stack([np.bincount(owner, weights=weight * v, minlength=count)
                         for v in values])
        return sums / np.maximum(np.bincount(owner, weights=weight, minlength=count), 1e-300)

    area = np.stack([np.bincount(owner, weights=c, minlength=count) for c in cross.T], axis=1)
    length = np.sqrt((area * area).sum(axis=1))
    mine = number[polygons[faces]]
    flat = length[mine] > 0
    own = mesh.vertices[mesh.faces[faces]].mean(axis=1).T
    centroid = np.where(flat, weighted_mean(points.mean(axis=1).T)[:, mine], own)
    normal = np.where(flat[:, None], area[mine] / np.where(length > 0, length, 1)[mine, None],
                      mesh.face_normals[faces])
    if od.ndim == 2:
        own_od = od[mesh.faces[faces]].mean(axis=1).T
        od = np.where(flat, weighted_mean(od[corners].mean(axis=1).T)[:, mine],
                      own_od).astype(np.float32)
    return centroid, normal, od
