"""Face normals and crease-split vertex normals (part of the ``prepare`` stage).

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
"""

from __future__ import annotations

import numpy as np

from polyshade_cli.pipeline.topology import coincident_vertices, row_hash
from polyshade_cli.pipeline.transform import unit_rows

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


DIRECT_DEGREE = 32
"""Vertices with more corners than this to split compare their distinct face normals (with
their multiplicities) rather than every pair of corners (``corner_classes``): the cost of the
split then stays linear even when 10^6 coincident faces share a vertex. Up to this degree
(every ordinary vertex) the corners are compared directly."""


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
        degenerate, see ``_DEGENERATE_SINE``) and non-finite triangles. The transpose of
        (3, F) component planes (Fortran order), which ``crease_normals`` uses uncopied.
    """
    # Component planes ((3, F) arrays, 1-D gathers) are several times faster than rows here.
    planes = np.ascontiguousarray(vertices.T)
    normals = np.empty((3, len(faces)))
    for start in range(0, len(faces), FACE_CHUNK):
        part = slice(start, start + FACE_CHUNK)
        normals[:, part] = _unit_cross_products(planes, faces[part])
    return normals.T  # component planes underneath: crease_normals takes them as they are


FACE_CHUNK = 1 << 15
"""Faces whose normals are computed at a time: the temporaries of a chunk are reused from the
heap, while those of a whole 1M-face mesh (about 250 MB) each cost their pages' faults."""


def _unit_cross_products(planes: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """``face_normals`` (3, n) of faces (n, 3) over component planes (3, V)."""
    p0, p1, p2 = (np.take(planes, corner, axis=1) for corner in faces.T)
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
    cross /= np.where(valid, length, 1.0)
    if not valid.all():
        cross[:, ~valid] = 0.0
    return cross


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
    pairwise, which costs the sum of their squared degrees, or, at vertices of degree above
    ``DIRECT_DEGREE``, the squared number of their distinct face normals (``_crease_sums``).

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
    has_smooth = smooth_length > _MIN_SUM_NORM  # the others were divided by inf: zero
    vertex_normal[~has_smooth] = FALLBACK_NORMAL

    split = _vertices_to_split(faces_t, normals_t, valid_face, smooth_t, crease_angle_deg)
    split[~has_smooth] = True  # their sum cancels out, so their corners need their own sums
    referenced = np.zeros(vertex_count, dtype=bool)  # by a face with a normal
    referenced[faces_t if valid_face.all() else faces_t[:, valid_face]] = True
    split &= referenced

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
        for start in range(0, faces_t.shape[1], FACE_CHUNK):  # small temporaries
            part = slice(start, start + FACE_CHUNK)
            corners = faces_t[:, part]
            dots = sum(n[part] * np.take(s, corners)
                       for n, s in zip(normals_t, smooth_t, strict=True))  # (3, n)
            split[corners[(dots < cos_half) & valid_face[part]]] = True
    return split


def _crease_sums(
    corner_vertex: np.ndarray, corner_normal: np.ndarray, cos_angle: float
) -> np.ndarray:
    """Per-corner normalised sums of the face normals within the crease angle.

    The corners of a vertex of degree above ``DIRECT_DEGREE`` that have bit-identical face
    normals (coincident or coplanar faces) include the same faces, so they are compared as
    one *class* weighted by its size (``corner_classes``): the pairing costs the squared
    number of distinct normals there, not the squared degree (a triangle repeated 10^6 times
    has one per vertex). Every corner of the other vertices is a class of its own, so their
    sums are those of the plain pairwise comparison, bit for bit.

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
    corner_class, leader, weight = corner_classes(corner_vertex, corner_normal)
    sums = _pair_sums(corner_vertex[leader], corner_normal[leader], weight, cos_angle)
    normals = unit_rows(sums.T, _MIN_SUM_NORM)[corner_class]
    cancelled = ~normals.any(axis=1)
    normals[cancelled] = corner_normal[cancelled]
    return normals


def corner_classes(corner_vertex: np.ndarray, corner_normal: np.ndarray
                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Classes of the corners that ``_crease_sums`` compares as one.

    Corners (n,) sorted by ``corner_vertex`` with face normals ``corner_normal`` (n, 3): the
    corners of a vertex of degree above ``DIRECT_DEGREE`` with bit-identical normals (-0.0
    as 0.0) form one class; every other corner is a class of its own. Returns the class of
    each corner (n,) int64, the first corner (its *leader*) of each class (k,) int64,
    ascending (so the classes of a vertex are contiguous, in the order of their first
    corners), and the class sizes (k,) float64.
    """
    count = len(corner_vertex)
    leader_of = np.arange(count)
    is_start = np.ones(count, dtype=bool)
    is_start[1:] = corner_vertex[1:] != corner_vertex[:-1]
    group_start = np.flatnonzero(is_start)
    degree = np.diff(np.append(group_start, count))
    big = np.repeat(degree > DIRECT_DEGREE, degree)
    if big.any():
        members = np.flatnonzero(big)
        members = members[_cluster_order(corner_vertex[members], corner_normal[members])]
        vertex, normal = corner_vertex[members], corner_normal[members]
        new = np.ones(len(members), dtype=bool)
        new[1:] = (vertex[1:] != vertex[:-1]) | (normal[1:] != normal[:-1]).any(axis=1)
        # a hash collision could split a class (never merge two): its parts then get the
        # same sums, only compared twice
        runs = np.flatnonzero(new)
        first = np.minimum.reduceat(members, runs)
        leader_of[members] = np.repeat(first, np.diff(np.append(runs, len(members))))
    is_leader = leader_of == np.arange(count)
    leader = np.flatnonzero(is_leader)
    class_of = np.cumsum(is_leader) - 1
    corner_class = class_of[leader_of]
    return corner_class, leader, np.bincount(corner_class, minlength=len(leader)).astype(
        np.float64)


def _pair_sums(class_vertex: np.ndarray, class_normal: np.ndarray, weight: np.ndarray,
               cos_angle: float) -> np.ndarray:
    """(3, k) sums, for each class, of ``weight`` times the normal of every class of its
    vertex within the crease angle (itself included): classes (k,) sorted by
    ``class_vertex``, with unit normals ``class_normal`` (k, 3) and sizes ``weight`` (k,).
    Costs the sum of the squared class counts of the vertices."""
    count = len(class_vertex)
    is_start = np.ones(count, dtype=bool)
    is_start[1:] = class_vertex[1:] != class_vertex[:-1]
    group_start = np.flatnonzero(is_start)
    group_size = np.diff(np.append(group_start, count))
    group = np.cumsum(is_start) - 1
    start, degree = group_start[group], group_size[group]  # of each class's group

    # Class i is paired with every class of its group, in chunks of ~_PAIR_CHUNK pairs.
    # Pairs are generated in ascending j for each i, so classes whose sets of included
    # classes are equal get bit-identical sums (and end up sharing one output vertex).
    planes = np.ascontiguousarray(class_normal.T)  # (3, k): 1-D gathers are faster
    weighted = planes * weight if (weight != 1.0).any() else planes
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
        for axis, total in zip(weighted, sums, strict=True):
            total[begin:end] = np.bincount(i, weights=axis[j], minlength=end - begin)
        begin = end
    return sums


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


def _plane_norms(planes: np.ndarray) -> np.ndarray:
    """(n,) Euclidean lengths of (3, n) component planes."""
    return np.sqrt(planes[0] ** 2 + planes[1] ** 2 + planes[2] ** 2)
