"""Connected components of triangles (``topology.connected_components``) against a plain
union-find in Python."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from polyshade_cli.pipeline.topology import connected_components


def reference_components(faces: np.ndarray, vertex_count: int) -> int:
    """The components of the vertices of ``faces``, by a union-find a vertex at a time."""
    parent = list(range(vertex_count))

    def find(v: int) -> int:
        while parent[v] != v:
            v = parent[v]
        return v

    for a, b, c in faces.tolist():
        for u, w in ((a, b), (b, c)):
            parent[find(u)] = find(w)
    return len({find(v) for v in faces.ravel().tolist()})


@settings(max_examples=200, deadline=None)
@given(st.integers(1, 40).flatmap(lambda v: st.tuples(
    st.just(v), st.lists(st.tuples(*[st.integers(0, v - 1)] * 3), max_size=40))))
def test_components_match_a_plain_union_find(case: tuple[int, list]) -> None:
    """Random triangle soups over a few vertices (some unused): the vectorized union-find
    counts the components a plain one-edge-at-a-time union-find counts."""
    vertex_count, rows = case
    faces = np.array(rows, dtype=np.int64).reshape(-1, 3)
    assert connected_components(faces, vertex_count) == reference_components(faces,
                                                                              vertex_count)


def test_a_long_shuffled_strip_is_one_component() -> None:
    count = 100_000
    strip = np.stack([np.arange(count - 2), np.arange(1, count - 1), np.arange(2, count)], 1)
    shuffled = np.random.default_rng(0).permutation(count)[strip]
    assert connected_components(shuffled, count) == 1
    halves = np.concatenate([strip[: count // 2 - 2], strip[count // 2:]])
    assert connected_components(halves, count) == 2


def test_unused_vertices_and_no_faces_count_nothing() -> None:
    assert connected_components(np.zeros((0, 3), dtype=np.int64), 5) == 0
    assert connected_components(np.array([[0, 1, 2], [5, 6, 7]]), 10) == 2
