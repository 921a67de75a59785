"""Bring a loaded mesh into world space with one normal per vertex (the ``prepare`` stage).

Normals
-------
A face normal is the unit normal of the triangle's plane oriented by its winding (right-hand
rule); zero-area triangles get a zero normal and take no part in vertex normals.

The vertex normal of the corner (face f, vertex v) is the normalised sum of the *unit* normals
(unweighted) of the faces around v whose normal is within the crease angle of f's normal
(``dot >= cos(angle)``, with a tolerance of ``COS_TOLERANCE``; f itself is always included).
A crease angle of 180 degrees therefore averages all faces around v. Corners of one vertex that
end with the same normal share an output vertex; the others get copies of the vertex.

Fallbacks: a corner of a zero-area face takes its vertex's smooth normal (all faces averaged);
a corner whose sum cancels to zero takes its face's normal; a vertex with no usable normal at
all (only zero-area faces, unreferenced, or a smooth sum of zero) gets ``FALLBACK_NORMAL``.

Normals stored in the file are used instead, unless asked to recompute; vertices whose file
normal is zero or not finite fall back to computed normals.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from polyshade_cli.io.meshdata import MeshData

FALLBACK_NORMAL = np.array([0.0, 0.0, 1.0])
"""World-space normal of a vertex that has no usable normal."""

COS_TOLERANCE = 1e-10
"""Slack on ``dot >= cos(crease angle)`` so that rounding does not split coplanar faces."""

_DEGENERATE_SINE = 1e-12
"""A triangle is treated as zero-area when |e1 x e2| <= this * |e1| |e2| (its normal would be
rounding noise)."""

_MIN_SUM_NORM = 1e-9
"""A sum of unit normals shorter than this has cancelled out and has no direction."""

_PAIR_CHUNK = 1 << 22
"""Corner pairs compared at a time in the crease split (bounds the temporary memory)."""


@dataclass(frozen=True)
class PreparedMesh:
    """A mesh ready to render: world space, vertices split at creases so each carries one
    normal.

    Attributes
    ----------
    vertices : (V', 3) float64
        World positions.
    faces : (F, 3) int64
        Indices into ``vertices``; same face order and count as the input. Counter-clockwise
        seen from the side ``face_normals`` points to (mirroring transforms swap two corners).
    vertex_normals : (V', 3) float64
        Unit world normals, crease-split.
    face_normals : (F, 3) float64
        Unit geometric world normals from the winding (right-hand rule); zero rows for
        zero-area faces.
    colors : (V', 3) float32 or None
        Linear vertex colours, or None.
    """

    vertices: np.ndarray
    faces: np.ndarray
    vertex_normals: np.ndarray
    face_normals: np.ndarray
    colors: np.ndarray | None


def object_transform(
    translate: Sequence[float], rotate_deg: Sequence[float], scale: Sequence[float]
) -> np.ndarray:
    """The object-to-world matrix of a ``SceneObject``.

    Scale, then rotate about X, then Y, then Z (fixed axes, degrees, right-handed: +90 about
    Z takes +X to +Y), then translate.

    Parameters
    ----------
    translate, rotate_deg, scale : (3,) float

    Returns
    -------
    (4, 4) float64
        Acts on column vectors: ``world = M @ (x, y, z, 1)``.
    """
    rx, ry, rz = np.radians(np.asarray(rotate_deg, dtype=np.float64))
    rotation = _axis_rotation(2, rz) @ _axis_rotation(1, ry) @ _axis_rotation(0, rx)
    matrix = np.eye(4)
    matrix[:3, :3] = rotation @ np.diag(np.asarray(scale, dtype=np.float64))
    matrix[:3, 3] = translate
    return matrix


def _axis_rotation(axis: int, angle: float) -> np.ndarray:
    """(3, 3) right-handed rotation by ``angle`` radians about coordinate axis 0, 1 or 2."""
    i, j = (axis + 1) % 3, (axis + 2) % 3
    c, s = np.cos(angle), np.sin(angle)
    rotation = np.eye(3)
    rotation[i, i] = rotation[j, j] = c
    rotation[j, i] = s
    rotation[i, j] = -s
    return rotation


def transform_mesh(
    vertices: np.ndarray,
    faces: np.ndarray,
    normals: np.ndarray | None,
    transform: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    """Apply an affine object-to-world transform.

    Parameters
    ----------
    vertices : (V, 3) float64
        Object-space positions.
    faces : (F, 3) int64
    normals : (V, 3) float64 or None
        Object-space vertex normals, of any length.
    transform : (4, 4) float64
        Affine, acting on column vectors (``object_transform``).

    Returns
    -------
    positions : (V, 3) float64
        World positions.
    faces : (F, 3) int64
        The input faces, or, if the transform mirrors (negative determinant), the faces with
        their last two corners swapped, so that the winding still gives outward normals.
    normals : (V, 3) float64 or None
        World normals (the inverse transpose of the 3x3 part applied), unit length; zero rows
        where the input row was zero or not finite or the transform collapses it.
    """
    linear = transform[:3, :3]
    positions = vertices @ linear.T + transform[:3, 3]
    determinant = np.linalg.det(linear)
    if determinant < 0:
        faces = faces[:, [0, 2, 1]]
    if normals is not None:
        normals = _unit_rows(normals @ _normal_matrix(linear, determinant).T, min_norm=0.0)
    return positions, faces, normals


def _normal_matrix(linear: np.ndarray, determinant: float) -> np.ndarray:
    """The inverse transpose of ``linear`` up to a positive factor: its cofactor matrix with
    the sign of the determinant. Unlike the inverse it exists for singular matrices too."""
    a0, a1, a2 = linear.T
    cofactor = np.column_stack([np.cross(a1, a2), np.cross(a2, a0), np.cross(a0, a1)])
    return -cofactor if determinant < 0 else cofactor


def face_normals(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Unit geometric normals from the winding (right-hand rule).

    Parameters
    ----------
    vertices : (V, 3) float64
        Positions (any one space; the normals are in the same space).
    faces : (F, 3) int64

    Returns
    -------
    (F, 3) float64
        ``normalize((p1 - p0) x (p2 - p0))``; zero rows for zero-area (or numerically
        degenerate, see ``_DEGENERATE_SINE``) and non-finite triangles.
    """
    # Component planes ((3, F) arrays, 1-D gathers) are several times faster than rows here.
    planes = np.ascontiguousarray(vertices.T)
    index = np.ascontiguousarray(faces.T)
    p0, p1, p2 = (np.take(planes, corner, axis=1) for corner in index)
    edge1, edge2 = p1 - p0, p2 - p0
    cross = np.stack(
        [
            edge1[1] * edge2[2] - edge1[2] * edge2[1],
            edge1[2] * edge2[0] - edge1[0] * edge2[2],
            edge1[0] * edge2[1] - edge1[1] * edge2[0],
        ]
    )
    length = _plane_norms(cross)
    valid = length > _DEGENERATE_SINE * _plane_norms(edge1) * _plane_norms(edge2)
    normals = np.where(valid, cross / np.where(valid, length, np.inf), 0.0)
    return np.ascontiguousarray(normals.T)


def crease_normals(
    vertices: np.ndarray,
    faces: np.ndarray,
    face_normals: np.ndarray,
    crease_angle_deg: float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Vertex normals split at creases (see the module docstring for the exact rule).

    Most vertices need no split: if every face normal around v is within half the crease
    angle of v's smooth normal, all pairs of them are within the crease angle, and every
    corner of v gets the smooth normal. Only the corners of the other vertices are compared
    pairwise, which costs the sum of their squared degrees.

    Parameters
    ----------
    vertices : (V, 3) float64
        Positions (only their count is used).
    faces : (F, 3) int64
    face_normals : (F, 3) float64
        Unit normals, zero rows for zero-area faces (``face_normals``), in any one space.
    crease_angle_deg : float
        In [0, 180].

    Returns
    -------
    new_vertex_index : (V',) int64
        The original vertex of each output vertex, ascending. Every original vertex appears
        at least once (unreferenced ones once, with ``FALLBACK_NORMAL``).
    new_faces : (F, 3) int64
        ``faces`` re-pointed at the output vertices.
    normals : (V', 3) float64
        Unit normals of the output vertices, in the space of ``face_normals``.
    """
    if not 0.0 <= crease_angle_deg <= 180.0:
        raise ValueError(f"crease angle must be in [0, 180] degrees, got {crease_angle_deg}")
    vertex_count = len(vertices)
    corner_vertex = faces.reshape(-1)  # corner c is in face c // 3
    faces_t = np.ascontiguousarray(faces.T)
    normals_t = np.ascontiguousarray(face_normals.T)
    valid_face = (normals_t != 0).any(axis=0)

    smooth_t = np.stack(
        [sum(np.bincount(v, weights=n, minlength=vertex_count) for v in faces_t) for n in normals_t]
    )
    smooth_length = _plane_norms(smooth_t)
    smooth_t /= np.where(smooth_length > _MIN_SUM_NORM, smooth_length, np.inf)
    vertex_normal = smooth_t.T.copy()
    has_smooth = vertex_normal.any(axis=1)
    vertex_normal[~has_smooth] = FALLBACK_NORMAL

    split = _vertices_to_split(faces_t, normals_t, valid_face, smooth_t, crease_angle_deg)
    split[~has_smooth] = True  # their sum cancels out, so their corners need their own sums
    split &= np.bincount(faces_t[:, valid_face].reshape(-1), minlength=vertex_count) > 0

    # Corners of the vertices to split, grouped by vertex.
    corners = np.flatnonzero(split[corner_vertex])
    corners = corners[np.argsort(corner_vertex[corners], kind="stable")]
    normals = vertex_normal[corner_vertex[corners]]
    corner_is_valid = valid_face[corners // 3]
    valid_corners = corners[corner_is_valid]
    normals[corner_is_valid] = _crease_sums(
        corner_vertex[valid_corners],
        face_normals[valid_corners // 3],
        np.cos(np.radians(crease_angle_deg)),
    )
    return _assemble(corner_vertex, corners, normals, vertex_normal, split, faces.shape)


def _vertices_to_split(
    faces_t: np.ndarray,
    normals_t: np.ndarray,
    valid_face: np.ndarray,
    smooth_t: np.ndarray,
    crease_angle_deg: float,
) -> np.ndarray:
    """(V,) bool: vertices with a face normal farther than half the crease angle from their
    smooth normal (none at 180 degrees, where every corner takes the smooth normal).

    ``faces_t`` (3, F), ``normals_t`` (3, F) face normals, ``valid_face`` (F,) nonzero ones,
    ``smooth_t`` (3, V) unit smooth normals (zero where there is none), all transposed.
    """
    split = np.zeros(smooth_t.shape[1], dtype=bool)
    if crease_angle_deg < 180.0:
        cos_half = np.cos(np.radians(crease_angle_deg / 2.0))
        dots = sum(n * np.take(s, faces_t)
                   for n, s in zip(normals_t, smooth_t, strict=True))  # (3, F)
        split[faces_t[(dots < cos_half) & valid_face]] = True
    return split


def _crease_sums(
    corner_vertex: np.ndarray, corner_normal: np.ndarray, cos_angle: float
) -> np.ndarray:
    """Per-corner normalised sums of the face normals within the crease angle.

    Parameters
    ----------
    corner_vertex : (n,) int64
        Vertex of each corner, sorted (the corners of a vertex are contiguous).
    corner_normal : (n, 3) float64
        Unit normal of each corner's face.
    cos_angle : float
        Cosine of the crease angle.

    Returns
    -------
    (n, 3) float64
        Unit normals; the corner's own face normal where the sum cancels out.
    """
    count = len(corner_vertex)
    is_start = np.ones(count, dtype=bool)
    is_start[1:] = corner_vertex[1:] != corner_vertex[:-1]
    group_start = np.flatnonzero(is_start)
    group_size = np.diff(np.append(group_start, count))
    group = np.cumsum(is_start) - 1
    start, degree = group_start[group], group_size[group]  # of each corner's group

    # Corner i is paired with every corner of its group, in chunks of ~_PAIR_CHUNK pairs.
    # Pairs are generated in ascending j for each i, so corners whose sets of included faces
    # are equal get bit-identical sums (and end up sharing one output vertex).
    planes = np.ascontiguousarray(corner_normal.T)  # (3, n): 1-D gathers are faster
    sums = np.zeros((3, count))
    pairs_before = np.concatenate([[0], np.cumsum(degree)])
    begin = 0
    while begin < count:
        end = (
            int(np.searchsorted(pairs_before, pairs_before[begin] + _PAIR_CHUNK, side="right")) - 1
        )
        end = min(max(end, begin + 1), count)
        deg = degree[begin:end]
        pair_offset = pairs_before[begin:end] - pairs_before[begin] - start[begin:end]
        i = np.repeat(np.arange(end - begin), deg)  # relative to begin
        j = np.arange(len(i)) - np.repeat(pair_offset, deg)
        dots = sum(axis[i + begin] * axis[j] for axis in planes)
        keep = dots >= cos_angle - COS_TOLERANCE
        i, j = i[keep], j[keep]
        for axis, total in zip(planes, sums, strict=True):
            total[begin:end] = np.bincount(i, weights=axis[j], minlength=end - begin)
        begin = end

    normals = _unit_rows(sums.T, _MIN_SUM_NORM)
    cancelled = ~normals.any(axis=1)
    normals[cancelled] = corner_normal[cancelled]
    return normals


def _assemble(
    corner_vertex: np.ndarray,
    corners: np.ndarray,
    normals: np.ndarray,
    vertex_normal: np.ndarray,
    split: np.ndarray,
    face_shape: tuple[int, int],
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Give each distinct (vertex, normal) of the split corners its own output vertex.

    Output vertices are ordered by original vertex. ``corners`` (n,) are the split corners,
    sorted by vertex, with ``normals`` (n, 3); every other corner takes its vertex's
    ``vertex_normal`` (V, 3).
    """
    vertex = corner_vertex[corners]
    order = _cluster_order(vertex, normals)
    vertex, normals, corners = vertex[order], normals[order], corners[order]
    is_new = np.ones(len(vertex), dtype=bool)
    is_new[1:] = (vertex[1:] != vertex[:-1]) | (normals[1:] != normals[:-1]).any(axis=1)
    copy = np.cumsum(is_new) - 1  # global copy number of each split corner

    copies = np.ones(len(vertex_normal), dtype=np.int64)
    copies[split] = np.bincount(vertex[is_new], minlength=len(vertex_normal))[split]
    first = np.cumsum(copies) - copies  # first output vertex of each original vertex

    new_vertex_index = np.repeat(np.arange(len(vertex_normal)), copies)
    new_normals = np.take(vertex_normal, new_vertex_index, axis=0)
    # output vertex = first of its original + rank among that original's copies
    output = first[vertex] + copy - copy[np.searchsorted(vertex, vertex)]
    new_normals[output] = normals

    corner_output = np.take(first, corner_vertex)
    corner_output[corners] = output
    return new_vertex_index, corner_output.reshape(face_shape), new_normals


def _cluster_order(vertex: np.ndarray, normals: np.ndarray) -> np.ndarray:
    """(n,) order sorting corners by ``vertex`` (n,) with equal ``normals`` (n, 3) of one
    vertex next to each other.

    One sort of a packed uint64 key (vertex in the high bits, a hash of the normal's bits in
    the rest) is several times faster than a lexsort on four keys. A hash collision could at
    worst separate equal normals, costing a redundant copy of a vertex, never a wrong normal.
    """
    width = max(int(vertex.max()).bit_length(), 1) if len(vertex) else 1
    digest = row_hash(normals)
    key = (vertex.astype(np.uint64) << np.uint64(64 - width)) | (digest >> np.uint64(width))
    return np.argsort(key)


def row_hash(rows: np.ndarray) -> np.ndarray:
    """A 64-bit hash (N,) uint64 of the exact bits of float rows (N, 3) (-0.0 as 0.0)."""
    bits = (np.ascontiguousarray(rows, dtype=np.float64) + 0.0).view(np.uint64)
    return _mix(_mix(_mix(bits[:, 0]) ^ bits[:, 1]) ^ bits[:, 2])


def _mix(x: np.ndarray) -> np.ndarray:
    """The splitmix64 finaliser: a bijection of uint64 that scatters every input bit."""
    x = (x ^ (x >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
    x = (x ^ (x >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
    return x ^ (x >> np.uint64(31))


def prepare_mesh(
    mesh: MeshData, transform: np.ndarray, crease_angle: float, recompute_normals: bool
) -> PreparedMesh:
    """Transform a mesh to world space and give every vertex one normal.

    Parameters
    ----------
    mesh : MeshData
        Object-space mesh.
    transform : (4, 4) float64
        Affine object-to-world matrix (``object_transform``); a mirroring one flips the
        winding (see ``transform_mesh``).
    crease_angle : float
        Degrees in [0, 180], for computed normals.
    recompute_normals : bool
        Ignore the normals stored in the file.

    Returns
    -------
    PreparedMesh
    """
    file_normals = None if recompute_normals else mesh.normals
    positions, faces, world_normals = transform_mesh(
        mesh.vertices, mesh.faces, file_normals, transform
    )
    geometric = face_normals(positions, faces)
    index, faces, normals = _choose_normals(
        positions, faces, geometric, world_normals, crease_angle
    )
    return PreparedMesh(
        vertices=positions[index],
        faces=faces,
        vertex_normals=normals,
        face_normals=geometric,
        colors=None if mesh.colors is None else mesh.colors[index],
    )


def coincident_vertices(vertices: np.ndarray) -> tuple[np.ndarray, int]:
    """Label vertices (V, 3) that share a position exactly: (V,) int64 labels in
    ``range(count)`` and ``count``.

    Files often repeat a position (patch seams, vertices split by trimesh at UV or normal
    seams); normals must be averaged across such seams. One sort of a 64-bit hash of the
    coordinates' bits, then an exact comparison of neighbours: a hash collision can at worst
    leave two copies unmerged, never merge different positions.
    """
    bits = (np.ascontiguousarray(vertices, dtype=np.float64) + 0.0).view(np.uint64)
    order = np.argsort(row_hash(vertices))
    ordered = np.take(bits, order, axis=0)
    new = np.ones(len(order), dtype=bool)
    new[1:] = (ordered[1:] != ordered[:-1]).any(axis=1)
    labels = np.empty(len(order), dtype=np.int64)
    labels[order] = np.cumsum(new) - 1
    return labels, int(new.sum())


def welded_crease_normals(positions: np.ndarray, faces: np.ndarray, geometric: np.ndarray,
                          crease_angle: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``crease_normals`` computed as if vertices at one position were one vertex, so seams
    (copies of a vertex) get the same normals on both sides; the copies stay separate
    vertices (they may differ in colour). Same triple as ``crease_normals``: (V',) original
    vertex of each output vertex, (F, 3) faces, (V', 3) normals."""
    labels, count = coincident_vertices(positions)
    if count == len(positions):
        return crease_normals(positions, faces, geometric, crease_angle)
    _, welded_faces, welded_normals = crease_normals(
        np.empty((count, 3)), labels[faces], geometric, crease_angle)
    # one output vertex per distinct (original vertex, welded normal) of the corners
    key = faces.reshape(-1) * len(welded_normals) + welded_faces.reshape(-1)
    unique, inverse = np.unique(key, return_inverse=True)
    return (unique // len(welded_normals), inverse.reshape(faces.shape),
            welded_normals[unique % len(welded_normals)])


def _choose_normals(
    positions: np.ndarray,
    faces: np.ndarray,
    geometric: np.ndarray,
    file_normals: np.ndarray | None,
    crease_angle: float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """File normals where usable (nonzero), crease-split computed normals elsewhere.

    Arrays are in world space: positions (V, 3), faces (F, 3), geometric face normals (F, 3),
    unit file normals (V, 3) with zero rows where unusable, or None. Returns
    ``crease_normals``'s triple: (V',) original vertex index, (F, 3) faces, (V', 3) normals.
    """
    if file_normals is None:
        return welded_crease_normals(positions, faces, geometric, crease_angle)
    usable = file_normals.any(axis=1)
    if usable.all():
        return np.arange(len(positions)), faces, file_normals

    split_index, split_faces, split_normals = welded_crease_normals(
        positions, faces, geometric, crease_angle
    )
    kept = np.flatnonzero(usable)
    taken = ~usable[split_index]
    kept_id = np.full(len(positions), -1)
    kept_id[kept] = np.arange(len(kept))
    taken_id = np.full(len(split_index), -1)
    taken_id[taken] = len(kept) + np.arange(np.count_nonzero(taken))

    new_faces = np.where(usable[faces], kept_id[faces], taken_id[split_faces])
    index = np.concatenate([kept, split_index[taken]])
    normals = np.concatenate([file_normals[kept], split_normals[taken]])
    return index, new_faces, normals


def _plane_norms(planes: np.ndarray) -> np.ndarray:
    """(n,) Euclidean lengths of (3, n) component planes."""
    return np.sqrt(planes[0] ** 2 + planes[1] ** 2 + planes[2] ** 2)


def _norms(rows: np.ndarray) -> np.ndarray:
    """(n,) Euclidean lengths of (n, 3) rows."""
    return np.sqrt(_row_dot(rows, rows))


def _row_dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(n,) dot products of matching rows of two (n, 3) arrays."""
    return np.einsum("ij,ij->i", a, b)


def _unit_rows(rows: np.ndarray, min_norm: float) -> np.ndarray:
    """(n, 3) rows scaled to unit length; zero rows where the length is <= ``min_norm`` or
    not finite."""
    length = _norms(rows)
    ok = np.isfinite(length) & (length > min_norm)
    unit = np.zeros_like(rows, dtype=np.float64)
    unit[ok] = rows[ok] / length[ok, None]
    return unit
