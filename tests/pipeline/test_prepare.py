"""Tests of polyshade_cli.pipeline.prepare (transform, normals): transforms, face normals and
crease-split vertex normals."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from conftest import REPO, SHARED_MESHES, examples, shared
from hypothesis import given, settings
from hypothesis import strategies as st

from polyshade_cli.io.meshdata import MeshData
from polyshade_cli.pipeline.normals import (
    COS_TOLERANCE,
    FALLBACK_NORMAL,
    crease_normals,
    face_normals,
)
from polyshade_cli.pipeline.prepare import PreparedMesh, prepare_mesh
from polyshade_cli.pipeline.transform import object_transform, transform_mesh

IDENTITY = np.eye(4)



def mesh_data(vertices, faces, normals=None, colors=None) -> MeshData:
    return MeshData(
        path=Path("test"),
        vertices=np.asarray(vertices, dtype=np.float64),
        faces=np.asarray(faces, dtype=np.int64),
        normals=None if normals is None else np.asarray(normals, dtype=np.float64),
        colors=None if colors is None else np.asarray(colors, dtype=np.float32),
    )


def cube() -> MeshData:
    """The unit cube centred at the origin, outward winding.

    Each square is split along the diagonal through its two vertices of even parity (x+y+z
    over the 0/1 corner coordinates), so every vertex lies in the same number of triangles
    (2 for even, 1 for odd) on each of its three sides: its unweighted average of the
    triangle normals is then exactly along (+-1, +-1, +-1).
    """
    corners = np.array([(x, y, z) for x in (0, 1) for y in (0, 1) for z in (0, 1)])
    faces = []
    for axis in range(3):
        for side in (0, 1):
            quad = [i for i, c in enumerate(corners) if c[axis] == side]
            even = [i for i in quad if corners[i].sum() % 2 == 0]
            odd = [i for i in quad if corners[i].sum() % 2 == 1]
            outward = np.eye(3)[axis] * (1 if side else -1)
            for o in odd:
                tri = [even[0], o, even[1]]
                a, b, c = corners[tri]
                if np.dot(np.cross(b - a, c - a), outward) < 0:
                    tri = tri[::-1]
                faces.append(tri)
    return mesh_data(corners - 0.5, faces)


def assert_valid(prepared: PreparedMesh, source: MeshData) -> None:
    """What every PreparedMesh must satisfy."""
    assert prepared.faces.shape == source.faces.shape
    assert prepared.faces.min() >= 0 and prepared.faces.max() < len(prepared.vertices)
    assert np.isfinite(prepared.vertex_normals).all()
    np.testing.assert_allclose(np.linalg.norm(prepared.vertex_normals, axis=1), 1.0, atol=1e-12)
    lengths = np.linalg.norm(prepared.face_normals, axis=1)
    assert np.all((np.abs(lengths - 1.0) < 1e-12) | (lengths == 0.0))


# --- transforms ----------------------------------------------------------------------------


def apply(matrix: np.ndarray, point) -> np.ndarray:
    return (matrix @ np.append(np.asarray(point, dtype=float), 1.0))[:3]


@pytest.mark.parametrize(
    "rotate, source, target",
    [
        ((0, 0, 90), (1, 0, 0), (0, 1, 0)),  # right-handed about Z: X -> Y
        ((90, 0, 0), (0, 1, 0), (0, 0, 1)),  # about X: Y -> Z
        ((0, 90, 0), (0, 0, 1), (1, 0, 0)),  # about Y: Z -> X
        ((90, 90, 0), (0, 1, 0), (1, 0, 0)),  # X first (Y -> Z), then Y (Z -> X)
        ((90, 0, 90), (1, 0, 0), (0, 1, 0)),  # X leaves X alone, then Z: X -> Y
        ((90, 0, 90), (0, 1, 0), (0, 0, 1)),  # X: Y -> Z, then Z leaves Z alone
    ],
)
def test_rotation_axes_and_order(rotate, source, target) -> None:
    matrix = object_transform((0, 0, 0), rotate, (1, 1, 1))
    np.testing.assert_allclose(apply(matrix, source), target, atol=1e-15)


def test_transform_composition_by_hand() -> None:
    c, s = np.cos(np.radians(30)), np.sin(np.radians(30))
    scale = np.diag([2.0, 3.0, 4.0, 1.0])
    rot_x = np.array([[1, 0, 0, 0], [0, c, -s, 0], [0, s, c, 0], [0, 0, 0, 1]])
    rot_y = np.array([[c, 0, s, 0], [0, 1, 0, 0], [-s, 0, c, 0], [0, 0, 0, 1]])
    rot_z = np.array([[c, -s, 0, 0], [s, c, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]])
    translate = np.eye(4)
    translate[:3, 3] = (5, 6, 7)
    expected = translate @ rot_z @ rot_y @ rot_x @ scale
    np.testing.assert_allclose(
        object_transform((5, 6, 7), (30, 30, 30), (2, 3, 4)), expected, atol=1e-15
    )
    # scale acts before rotation: (1, 0, 0) -> (2, 0, 0) -> rotated 90 about Z -> (0, 2, 0)
    matrix = object_transform((1, 1, 1), (0, 0, 90), (2, 1, 1))
    np.testing.assert_allclose(apply(matrix, (1, 0, 0)), (1, 3, 1), atol=1e-15)


def test_mirror_keeps_normals_outward() -> None:
    mesh = cube()
    matrix = object_transform((0, 0, 0), (0, 0, 0), (-1, 1, 1))
    positions, faces, _ = transform_mesh(mesh.vertices, mesh.faces, None, matrix)
    np.testing.assert_array_equal(faces, mesh.faces[:, [0, 2, 1]])
    normals = face_normals(positions, faces)
    centroids = positions[faces].mean(axis=1)
    assert np.all(np.sum(normals * centroids, axis=1) > 0)  # outward on a centred cube


def test_file_normals_use_the_inverse_transpose() -> None:
    # On a sphere the radial normals are exact; scaled by (a, b, c) it becomes an ellipsoid
    # whose normal at p is p / (a^2, b^2, c^2).
    points = np.random.default_rng(1).normal(size=(50, 3))
    points /= np.linalg.norm(points, axis=1, keepdims=True)
    scale = np.array([1.0, 2.0, 5.0])
    matrix = object_transform((3, 0, 0), (0, 0, 0), scale)
    positions, _, normals = transform_mesh(points, np.zeros((0, 3), np.int64), points, matrix)
    expected = (positions - (3, 0, 0)) / scale**2
    expected /= np.linalg.norm(expected, axis=1, keepdims=True)
    np.testing.assert_allclose(normals, expected, atol=1e-12)
    # a mirror keeps the direction the inverse transpose gives, not its negative
    mirror = object_transform((0, 0, 0), (0, 0, 0), (-1, 1, 1))
    _, _, mirrored = transform_mesh(points, np.zeros((0, 3), np.int64), points, mirror)
    np.testing.assert_allclose(mirrored, points * (-1, 1, 1), atol=1e-15)


# --- face normals --------------------------------------------------------------------------


def test_face_normals_right_hand_rule_and_degenerate() -> None:
    vertices = np.array([[0, 0, 0], [2, 0, 0], [0, 3, 0], [4, 0, 0]], dtype=float)
    faces = np.array([[0, 1, 2], [0, 2, 1], [0, 0, 2], [0, 1, 3]])
    np.testing.assert_array_equal(
        face_normals(vertices, faces), [[0, 0, 1], [0, 0, -1], [0, 0, 0], [0, 0, 0]]
    )


# --- crease normals ------------------------------------------------------------------------


def test_cube_crease_60_splits_into_axis_normals() -> None:
    mesh = cube()
    prepared = prepare_mesh(mesh, IDENTITY, 60.0, recompute_normals=False)
    assert_valid(prepared, mesh)
    assert len(prepared.vertices) == 24
    # every corner carries exactly its face's axis normal
    corner_normals = prepared.vertex_normals[prepared.faces]
    np.testing.assert_array_equal(corner_normals, np.repeat(prepared.face_normals[:, None], 3, 1))
    assert set(map(tuple, prepared.vertex_normals)) == {
        tuple(row) for row in np.vstack([np.eye(3), -np.eye(3)])
    }
    np.testing.assert_array_equal(prepared.vertices[prepared.faces], mesh.vertices[mesh.faces])


def test_cube_crease_180_averages_all_faces() -> None:
    mesh = cube()
    prepared = prepare_mesh(mesh, IDENTITY, 180.0, recompute_normals=False)
    assert_valid(prepared, mesh)
    assert len(prepared.vertices) == 8
    np.testing.assert_array_equal(prepared.vertices, mesh.vertices)
    expected = np.sign(mesh.vertices) / np.sqrt(3)
    np.testing.assert_allclose(prepared.vertex_normals, expected, atol=1e-15)


def icosphere() -> MeshData:
    import trimesh.creation

    sphere = trimesh.creation.icosphere(subdivisions=3)
    return mesh_data(sphere.vertices, sphere.faces)


@pytest.mark.parametrize("angle", [60.0, 180.0])
def test_icosphere_smooth_normals_are_radial(angle: float) -> None:
    mesh = icosphere()
    prepared = prepare_mesh(mesh, IDENTITY, angle, recompute_normals=False)
    assert_valid(prepared, mesh)
    assert len(prepared.vertices) == len(mesh.vertices)  # nothing to split
    radial = prepared.vertices / np.linalg.norm(prepared.vertices, axis=1, keepdims=True)
    assert np.abs(prepared.vertex_normals - radial).max() < 1e-2


def test_normals_are_averaged_across_seams_of_duplicated_vertices() -> None:
    """Copies of a vertex (patch or UV seams) get the normal of the welded mesh, and stay
    separate vertices with their own colours."""
    mesh = icosphere()
    seam = np.flatnonzero(mesh.vertices[:, 0] > 0.3)
    copies = len(mesh.vertices) + np.arange(len(seam))
    remap = np.arange(len(mesh.vertices))
    remap[seam] = copies
    faces = mesh.faces.copy()
    right = (mesh.vertices[faces].mean(axis=1)[:, 2] > 0)  # half of the faces use the copies
    faces[right] = remap[faces[right]]
    colors = np.zeros((len(mesh.vertices) + len(seam), 3), dtype=np.float32)
    colors[copies] = 1.0
    split = mesh_data(np.concatenate([mesh.vertices, mesh.vertices[seam]]), faces,
                      colors=colors)
    welded = prepare_mesh(mesh, IDENTITY, 60.0, recompute_normals=True)
    prepared = prepare_mesh(split, IDENTITY, 60.0, recompute_normals=True)
    assert len(prepared.vertices) == len(np.unique(faces))  # every used copy kept
    by_position = {tuple(v): n for v, n in zip(welded.vertices, welded.vertex_normals,
                                              strict=True)}
    for v, n in zip(prepared.vertices, prepared.vertex_normals, strict=True):
        np.testing.assert_allclose(n, by_position[tuple(v)], atol=1e-12)
    assert {tuple(c) for c in prepared.colors} == {(0.0, 0.0, 0.0), (1.0, 1.0, 1.0)}


def test_icosphere_rotated_and_scaled() -> None:
    mesh = icosphere()
    matrix = object_transform((1, 2, 3), (10, 20, 30), (2, 2, 2))
    prepared = prepare_mesh(mesh, matrix, 60.0, recompute_normals=True)
    radial = prepared.vertices - (1, 2, 3)
    radial /= np.linalg.norm(radial, axis=1, keepdims=True)
    assert np.abs(prepared.vertex_normals - radial).max() < 1e-2
    np.testing.assert_allclose(np.linalg.norm(prepared.vertices - (1, 2, 3), axis=1), 2.0)


def test_zero_area_faces_and_lone_vertices() -> None:
    # a square in z = 0, a zero-area face on vertex 0, and vertex 4 used only by zero-area
    # faces, vertex 5 unused
    vertices = [[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [5, 5, 5], [9, 9, 9]]
    faces = [[0, 1, 2], [0, 2, 3], [0, 0, 1], [4, 4, 4]]
    mesh = mesh_data(vertices, faces)
    prepared = prepare_mesh(mesh, IDENTITY, 30.0, recompute_normals=False)
    assert_valid(prepared, mesh)
    np.testing.assert_array_equal(prepared.face_normals[2:], 0.0)
    np.testing.assert_array_equal(
        prepared.vertex_normals[prepared.faces[:3]], np.tile([0, 0, 1.0], (3, 3, 1))
    )
    np.testing.assert_array_equal(prepared.vertex_normals[prepared.faces[3]], [FALLBACK_NORMAL] * 3)
    assert len(prepared.vertices) == 6  # every vertex kept once, none split


def test_back_to_back_faces_cancel() -> None:
    # two copies of one triangle with opposite windings: the smooth sum is zero
    mesh = mesh_data([[0, 0, 0], [1, 0, 0], [0, 1, 0]], [[0, 1, 2], [0, 2, 1]])
    prepared = prepare_mesh(mesh, IDENTITY, 180.0, recompute_normals=False)
    assert_valid(prepared, mesh)
    np.testing.assert_array_equal(prepared.vertex_normals[prepared.faces[0]], [[0, 0, 1]] * 3)
    np.testing.assert_array_equal(prepared.vertex_normals[prepared.faces[1]], [[0, 0, -1]] * 3)
    assert len(prepared.vertices) == 6


def test_crease_angle_range() -> None:
    mesh = cube()
    with pytest.raises(ValueError, match="crease angle"):
        crease_normals(mesh.vertices, mesh.faces, face_normals(mesh.vertices, mesh.faces), 181)


def test_colours_follow_split_vertices() -> None:
    mesh = cube()
    colors = np.linspace(0, 1, 24, dtype=np.float32).reshape(8, 3)
    mesh = mesh_data(mesh.vertices, mesh.faces, colors=colors)
    prepared = prepare_mesh(mesh, IDENTITY, 60.0, recompute_normals=False)
    assert prepared.colors.dtype == np.float32
    np.testing.assert_array_equal(prepared.colors[prepared.faces], colors[mesh.faces])


def test_fandisk_creases() -> None:
    from polyshade_cli.io.mesh import load_mesh

    mesh = load_mesh(shared("fandisk.obj"))
    smooth = prepare_mesh(mesh, IDENTITY, 180.0, recompute_normals=False)
    creased = prepare_mesh(mesh, IDENTITY, 60.0, recompute_normals=False)
    assert_valid(creased, mesh)
    assert len(smooth.vertices) == len(mesh.vertices)
    assert len(creased.vertices) > len(mesh.vertices) + 100  # its sharp edges are split
    dots = np.sum(creased.vertex_normals[creased.faces] * creased.face_normals[:, None], axis=2)
    assert dots.min() >= np.cos(np.radians(60)) - 1e-9


# --- normals from the file -----------------------------------------------------------------


def test_file_normals_used_unless_recomputed() -> None:
    mesh = cube()
    stored = np.tile([2.0, 0, 0], (8, 1))  # deliberately not the geometric normals
    mesh = mesh_data(mesh.vertices, mesh.faces, normals=stored)
    used = prepare_mesh(mesh, IDENTITY, 60.0, recompute_normals=False)
    assert_valid(used, mesh)
    np.testing.assert_array_equal(used.vertices, mesh.vertices)
    np.testing.assert_array_equal(used.faces, mesh.faces)
    np.testing.assert_array_equal(used.vertex_normals, np.tile([1.0, 0, 0], (8, 1)))

    recomputed = prepare_mesh(mesh, IDENTITY, 60.0, recompute_normals=True)
    assert len(recomputed.vertices) == 24
    rotated = prepare_mesh(mesh, object_transform((0, 0, 0), (0, 0, 90), (1, 1, 1)), 60, False)
    np.testing.assert_allclose(rotated.vertex_normals, np.tile([0, 1.0, 0], (8, 1)), atol=1e-15)


def test_bad_file_normals_fall_back_to_computed() -> None:
    mesh = cube()
    stored = np.tile([0, 0, 1.0], (8, 1))
    stored[0] = 0.0
    stored[1] = np.nan
    mesh = mesh_data(mesh.vertices, mesh.faces, normals=stored)
    prepared = prepare_mesh(mesh, IDENTITY, 180.0, recompute_normals=False)
    assert_valid(prepared, mesh)
    np.testing.assert_array_equal(prepared.vertices[prepared.faces], mesh.vertices[mesh.faces])
    corner_normals = prepared.vertex_normals[prepared.faces]
    corner_vertex = mesh.faces
    fallback = np.isin(corner_vertex, [0, 1])
    expected = np.sign(mesh.vertices[corner_vertex[fallback]]) / np.sqrt(3)
    np.testing.assert_allclose(corner_normals[fallback], expected, atol=1e-15)
    np.testing.assert_array_equal(corner_normals[~fallback], [[0, 0, 1]] * (~fallback).sum())
    assert len(prepared.vertices) == 8


def test_suzanne_file_normals_agree_with_winding() -> None:
    from polyshade_cli.io.mesh import load_mesh

    mesh = load_mesh(shared("suzanne.obj"))
    from_file = prepare_mesh(mesh, IDENTITY, 60.0, recompute_normals=False)
    computed = prepare_mesh(mesh, IDENTITY, 180.0, recompute_normals=True)
    assert_valid(from_file, mesh)
    expected = mesh.normals / np.linalg.norm(mesh.normals, axis=1, keepdims=True)
    np.testing.assert_allclose(from_file.vertex_normals, expected, atol=1e-15)
    agreement = np.sum(
        from_file.vertex_normals[from_file.faces] * computed.vertex_normals[computed.faces], axis=2
    )
    assert np.median(agreement) > 0.95


# --- properties ----------------------------------------------------------------------------


def reference_corner_normals(vertices, faces, angle) -> np.ndarray:
    """(F, 3, 3) corner normals by the definition, with plain loops."""
    normals = face_normals(vertices, faces)
    valid = normals.any(axis=1)
    around = [[] for _ in vertices]
    for f, face in enumerate(faces):
        for v in face:
            if valid[f]:
                around[v].append(f)
    cos_angle = np.cos(np.radians(angle))

    def unit_or_none(vector):
        length = np.linalg.norm(vector)
        return vector / length if length > 1e-9 else None

    result = np.zeros((len(faces), 3, 3))
    for f, face in enumerate(faces):
        for k, v in enumerate(face):
            smooth = unit_or_none(sum((normals[g] for g in around[v]), np.zeros(3)))
            if not valid[f]:
                result[f, k] = FALLBACK_NORMAL if smooth is None else smooth
                continue
            close = [g for g in around[v] if normals[g] @ normals[f] >= cos_angle - COS_TOLERANCE]
            total = unit_or_none(sum((normals[g] for g in close), np.zeros(3)))
            result[f, k] = normals[f] if total is None else total
    return result


@st.composite
def meshes(draw) -> MeshData:
    """Small meshes on an integer grid: coplanar, repeated, flipped and zero-area faces."""
    vertex_count = draw(st.integers(3, 8))
    coordinate = st.integers(-2, 2)
    vertices = draw(
        st.lists(
            st.tuples(coordinate, coordinate, coordinate),
            min_size=vertex_count,
            max_size=vertex_count,
        )
    )
    index = st.integers(0, vertex_count - 1)
    faces = draw(st.lists(st.tuples(index, index, index), min_size=1, max_size=14))
    return mesh_data(vertices, faces)


angles = st.one_of(st.sampled_from([0.0, 45.0, 60.0, 90.0, 180.0]), st.floats(0.0, 180.0))


@settings(max_examples=examples(300), deadline=None)
@given(mesh=meshes(), angle=angles)
def test_crease_normals_properties(mesh: MeshData, angle: float) -> None:
    """Random meshes and crease angles: unit normals equal to the definition corner by
    corner, vertices split only where normals differ."""
    fn = face_normals(mesh.vertices, mesh.faces)
    index, faces, normals = crease_normals(mesh.vertices, mesh.faces, fn, angle)

    assert index.dtype == np.int64 and faces.dtype == np.int64
    assert faces.shape == mesh.faces.shape
    assert faces.min() >= 0 and faces.max() < len(index)
    assert np.isfinite(normals).all()
    np.testing.assert_allclose(np.linalg.norm(normals, axis=1), 1.0, atol=1e-12)
    # split vertices are copies of the corner's original vertex; every vertex is kept
    np.testing.assert_array_equal(index[faces], mesh.faces)
    np.testing.assert_array_equal(np.unique(index), np.arange(len(mesh.vertices)))
    assert np.all(np.diff(index) >= 0)
    # the definition, corner by corner
    corner_normals = normals[faces]
    reference = reference_corner_normals(mesh.vertices, mesh.faces, angle)
    np.testing.assert_allclose(corner_normals, reference, atol=1e-9)
    # copies of one vertex carry different normals (no needless splits)
    pairs = {(int(v), tuple(n)) for v, n in zip(index, normals, strict=True)}
    assert len(pairs) == len(index)
    # Up to 90 degrees the cap of normals within the angle is convex, so their average stays
    # within the angle of the face normal. (Above 90 it need not: two normals at 170 degrees
    # on either side of the face normal average to its opposite.)
    valid = fn.any(axis=1)
    if angle <= 90.0:
        dots = np.sum(corner_normals[valid] * fn[valid, None], axis=2)
        assert np.all(dots >= np.cos(np.radians(angle)) - 1e-9)


@settings(max_examples=examples(100), deadline=None)
@given(mesh=meshes(), angle=angles, rotate=st.tuples(*[st.floats(-180, 180)] * 3))
def test_prepare_keeps_positions(mesh: MeshData, angle: float, rotate) -> None:
    """Random meshes, transforms and crease angles: prepared positions are the transformed
    originals."""
    matrix = object_transform((1, -2, 3), rotate, (1, -2, 0.5))
    prepared = prepare_mesh(mesh, matrix, angle, recompute_normals=False)
    assert_valid(prepared, mesh)
    world = mesh.vertices @ matrix[:3, :3].T + matrix[:3, 3]
    # the mirror swaps the last two corners of every face
    np.testing.assert_allclose(prepared.vertices[prepared.faces], world[mesh.faces][:, [0, 2, 1]])


# --- dependencies ----------------------------------------------------------------------------


def test_no_scipy_after_load_and_prepare() -> None:
    # trimesh tries to import scipy when it is itself imported, and falls back quietly (with
    # a logged warning) where scipy is missing. So scipy is made unimportable, and after
    # trimesh's own import no attempt to import it and no trimesh warning may happen.
    script = f"""
import importlib.abc
import logging
import sys
from pathlib import Path

attempts = []


class BlockScipy(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path=None, target=None):
        if name.split(".")[0] == "scipy":
            attempts.append(name)
            raise ModuleNotFoundError(f"No module named {{name!r}} (blocked)", name=name)


class Collect(logging.Handler):
    def emit(self, record):
        attempts.append(record.getMessage())


sys.meta_path.insert(0, BlockScipy())
import trimesh

attempts.clear()
logging.getLogger("trimesh").addHandler(Collect(logging.WARNING))
from polyshade_cli.io.mesh import load_mesh
from polyshade_cli.pipeline.prepare import prepare_mesh
from polyshade_cli.pipeline.transform import object_transform

matrix = object_transform((1, 2, 3), (10, 20, 30), (1, -1, 2))
for name in ("suzanne.obj", "horse.ply", "vertex_colors_binary.ply", "fandisk.obj", "box.obj"):
    for recompute in (False, True):
        prepare_mesh(load_mesh(Path({str(SHARED_MESHES)!r}) / name), matrix, 60.0, recompute)
assert not attempts, attempts
assert "scipy" not in sys.modules
"""
    shared("suzanne.obj")
    subprocess.run([sys.executable, "-c", script], cwd=REPO, check=True, timeout=120)


@pytest.mark.parametrize("chunk", [1, 7, 100])
def test_pair_chunks_do_not_change_the_result(monkeypatch, chunk: int) -> None:
    import polyshade_cli.pipeline.normals as prepare

    mesh = icosphere()
    fn = face_normals(mesh.vertices, mesh.faces)
    expected = crease_normals(mesh.vertices, mesh.faces, fn, 5.0)  # splits every vertex
    assert len(expected[0]) > 2 * len(mesh.vertices)
    monkeypatch.setattr(prepare, "_PAIR_CHUNK", chunk)
    for got, want in zip(crease_normals(mesh.vertices, mesh.faces, fn, 5.0), expected, strict=True):
        np.testing.assert_array_equal(got, want)


@settings(max_examples=examples(60), deadline=None)
@given(seed=st.integers(0, 2**31 - 1), n=st.integers(0, 3000), repeats=st.integers(0, 3),
       low_bits=st.booleans())
def test_distinct_hashes_equals_counting_the_distinct_values(seed, n, repeats, low_bits):
    """The slot table's answer is exactly whether the hashes are all different: random hashes,
    hashes that differ only above the table's bits (every one in one slot), and copies."""
    from polyshade_cli.pipeline.topology import distinct_hashes

    rng = np.random.default_rng(seed)
    digest = rng.integers(0, 2**63, n, dtype=np.uint64)
    if low_bits:
        digest <<= np.uint64(40)
    if n and repeats:
        digest = np.concatenate([digest, rng.choice(digest, repeats)])
        rng.shuffle(digest)
    assert distinct_hashes(digest) == (len(np.unique(digest)) == len(digest))
