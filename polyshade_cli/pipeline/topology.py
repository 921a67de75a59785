"""Mesh topology: which vertices are one (welding), the edges of a surface, its winding and
its connected components (part of the ``prepare`` stage).

Welding: vertices at one position exactly are one vertex of the surface
(``coincident_vertices``), so that seams (a vertex copied per face corner, at UV or normal
seams) neither split the vertex normals (``normals.welded_crease_normals``) nor count as
edges. An edge is an unordered pair of distinct vertices; a boundary edge has one triangle, a
non-manifold one more than two; an edge of two triangles is inconsistently wound when both
run it the same way (a consistently oriented surface runs it both ways), so that one of them
faces inwards (``winding_is_consistent``, ``edge_counts``). ``polyshade info`` reports them
all; ``render`` warns of inconsistent winding.
"""

from __future__ import annotations

import numpy as np


def row_hash(rows: np.ndarray) -> np.ndarray:
    """A 64-bit hash (N,) uint64 of the exact bits of float rows (N, 3) (-0.0 as 0.0)."""
    bits = (np.ascontiguousarray(rows, dtype=np.float64) + 0.0).view(np.uint64)
    return _mix(_mix(_mix(bits[:, 0]) ^ bits[:, 1]) ^ bits[:, 2])


def _mix(x: np.ndarray) -> np.ndarray:
    """The splitmix64 finaliser: a bijection of uint64 that scatters every input bit."""
    x = (x ^ (x >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
    x = (x ^ (x >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
    return x ^ (x >> np.uint64(31))


def coincident_vertices(vertices: np.ndarray) -> tuple[np.ndarray, int]:
    """Label vertices (V, 3) that share a position exactly: (V,) int64 labels in
    ``range(count)`` and ``count``.

    Files often repeat a position (patch seams, vertices split by trimesh at UV or normal
    seams); normals must be averaged across such seams. One sort of a 64-bit hash of the
    coordinates' bits, then an exact comparison of neighbours: a hash collision can at worst
    leave two copies unmerged, never merge different positions.
    """
    digest = row_hash(vertices)
    if distinct_hashes(digest):  # no two positions can be equal
        return np.arange(len(vertices)), len(vertices)
    bits = (np.ascontiguousarray(vertices, dtype=np.float64) + 0.0).view(np.uint64)
    order = np.argsort(digest)
    ordered = np.take(bits, order, axis=0)
    new = np.ones(len(order), dtype=bool)
    new[1:] = (ordered[1:] != ordered[:-1]).any(axis=1)
    labels = np.empty(len(order), dtype=np.int64)
    labels[order] = np.cumsum(new) - 1
    return labels, int(new.sum())


def distinct_hashes(digest: np.ndarray) -> bool:
    """Whether the 64-bit hashes (N,) uint64 are all different. Only the hashes sharing a
    slot of a table of at least 2 N slots (their low bits) are sorted and compared: a sort of
    them all costs about twice as much."""
    slots = 1 << max(2 * len(digest), 1).bit_length()
    slot = (digest & np.uint64(slots - 1)).astype(np.intp)
    rows = np.arange(len(digest))
    owner = np.empty(slots, dtype=np.intp)
    owner[slot] = rows  # one writer per slot wins: the others share it with the winner
    crowded_slot = np.zeros(slots, dtype=bool)
    crowded_slot[slot[owner[slot] != rows]] = True
    shared = np.sort(digest[crowded_slot[slot]])
    return not (shared[1:] == shared[:-1]).any()


def winding_is_consistent(vertices: np.ndarray, faces: np.ndarray) -> bool:
    """Whether no two faces (F, 3) run an edge the same way, vertices (V, 3) at one
    position counting as one (as for the normals): on a consistently wound surface the two
    faces of an edge run it in opposite directions. False also where more than two faces
    share an edge (some two of them then run it alike). One in-place sort of the directed
    edges' exact keys: 0.3 s for igea_1m's 10^6 faces in a fresh process (a hash table,
    ``distinct_hashes``, is as fast warm but pays up to twice that in page faults)."""
    labels, count = coincident_vertices(vertices)
    welded = np.take(labels, faces) if count < len(labels) else faces
    keys = (welded.ravel().astype(np.uint64) * np.uint64(count)
            + np.roll(welded, -1, axis=1).ravel().astype(np.uint64))
    keys.sort()
    return not (keys[1:] == keys[:-1]).any()


def edge_counts(faces: np.ndarray, vertex_count: int) -> tuple[int, int, int]:
    """Boundary, non-manifold and inconsistently wound edges of triangles ``faces`` (F, 3).

    An edge is an unordered pair of distinct vertices; a boundary edge has one triangle, a
    non-manifold one more than two; an edge of two triangles is inconsistently wound when
    both run it in the same direction (a consistently oriented surface runs it both ways)."""
    start = faces.reshape(-1)
    end = faces[:, [1, 2, 0]].reshape(-1)
    proper = start != end
    start, end = start[proper], end[proper]
    undirected = np.minimum(start, end) * vertex_count + np.maximum(start, end)
    order = np.argsort(undirected)  # one sort: the edges' runs, and their directed keys
    keys = undirected[order]
    offsets = np.flatnonzero(np.concatenate([[True], keys[1:] != keys[:-1]]))
    counts = np.diff(np.append(offsets, len(keys)))
    ranked = (start * vertex_count + end)[order]
    # the two directed edges of each edge of two triangles, next to each other once sorted
    pairs = offsets[counts == 2]
    same_way = ranked[pairs] == ranked[pairs + 1]
    return int((counts == 1).sum()), int((counts > 2).sum()), int(same_way.sum())


def inconsistent_edges(vertices: np.ndarray, faces: np.ndarray) -> int:
    """The inconsistently wound edges (``edge_counts``) of faces (F, 3) of ``vertices``
    (V, 3), vertices at one position welded."""
    labels, positions = coincident_vertices(vertices)
    return edge_counts(labels[faces], positions)[2]


def connected_components(faces: np.ndarray, vertex_count: int) -> int:
    """How many sets of triangles ``faces`` (F, 3) are connected through shared vertices.

    A vectorized union-find on the triangles' edges: each round hooks the larger root of
    every edge whose two ends have different roots to the smaller one (of several writes to
    one root, one wins: the others are retried), then pointer jumping makes every vertex
    point at its root, and only the edges still joining two trees are kept. Parents only
    ever point at smaller vertices, so no cycle forms; no ``ufunc.at`` (0.7 s on igea_1m)."""
    if not len(faces):
        return 0
    parent = np.arange(vertex_count)
    start = faces[:, :2].ravel()
    end = faces[:, 1:].ravel()
    while len(start):
        root_start, root_end = parent[start], parent[end]
        apart = root_start != root_end
        start, end = start[apart], end[apart]
        root_start, root_end = root_start[apart], root_end[apart]
        parent[np.maximum(root_start, root_end)] = np.minimum(root_start, root_end)
        parent = roots(parent)
    used = np.zeros(vertex_count, dtype=bool)
    used[faces] = True
    return int(np.count_nonzero(used & (parent == np.arange(vertex_count))))


def roots(parent: np.ndarray) -> np.ndarray:
    """Pointer jumping: each vertex's root in the forest ``parent`` (V,) (a root is its own
    parent), each vertex jumping to its parent's parent until none moves."""
    while True:
        grand = parent[parent]
        if np.array_equal(grand, parent):
            return parent
        parent = grand
