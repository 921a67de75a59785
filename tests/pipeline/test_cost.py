"""Adversarial cost: the work of every stage stays near-linear in the mesh, even when all of
its faces coincide (one triangle repeated 10^5 times, over 3 shared vertices or over 3N
coincident ones as an STL file gives them before welding).

The bounds are on the work done (pairs of corners compared in the crease split, pixels
covered in the rasterizer), never on seconds; each test also checks the result: the image
of the repeated triangle is that of a single one.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import polyshade_cli.pipeline.normals as normals_module
import polyshade_cli.pipeline.raster.visibility as visibility
from polyshade_cli.io.meshdata import MeshData
from polyshade_cli.library.compose import render_scene
from polyshade_cli.pipeline.normals import crease_normals, face_normals, welded_crease_normals
from polyshade_cli.scene.model import RenderSettings, Scene, SceneObject
from polyshade_cli.shapes import icosphere

COPIES = 100_000
TRIANGLE = np.array([[0.0, 0.0, 0.0], [1.0, 0.2, 0.1], [0.3, 1.0, -0.2]])
BOTH_SIDES = np.array([[0, 1, 2], [0, 2, 1]])  # one triangle and its reverse


def repeated(faces: np.ndarray, copies: int, weld: bool) -> MeshData:
    """``faces`` (k, 3) of ``TRIANGLE`` repeated ``copies`` times: over its 3 vertices
    (``weld``), or each face over 3 vertices of its own at the same positions."""
    tiled = np.tile(faces, (copies, 1))
    if weld:
        vertices = TRIANGLE
    else:
        vertices, tiled = TRIANGLE[tiled.reshape(-1)], np.arange(tiled.size).reshape(-1, 3)
    return MeshData(path=Path("repeated.stl"), vertices=vertices, faces=tiled.astype(np.int64),
                    normals=None, colors=None)


@pytest.fixture
def pair_count(monkeypatch: pytest.MonkeyPatch) -> list[int]:
    """The corner (class) pairs the crease split compares, summed over its calls."""
    counted = [0]
    pair_sums = normals_module._pair_sums

    def counting(class_vertex, class_normal, weight, cos_angle):
        counted[0] += int((np.bincount(class_vertex) ** 2).sum())
        return pair_sums(class_vertex, class_normal, weight, cos_angle)

    monkeypatch.setattr(normals_module, "_pair_sums", counting)
    return counted


@pytest.mark.parametrize("weld", [True, False])
@pytest.mark.parametrize("angle", [0.0, 60.0, 180.0])
def test_crease_split_of_coincident_faces_compares_distinct_normals(
        pair_count: list[int], weld: bool, angle: float) -> None:
    # a face and its reverse cancel out: every corner of every vertex must be split
    mesh = repeated(BOTH_SIDES, COPIES // 2, weld)
    geometric = face_normals(mesh.vertices, mesh.faces)
    index, faces, normals = welded_crease_normals(mesh.vertices, mesh.faces, geometric, angle)
    assert pair_count[0] <= 12  # 3 vertices x 2 distinct normals, squared; not (10^5)^2

    one = repeated(BOTH_SIDES, 1, weld)
    want_index, want_faces, want_normals = welded_crease_normals(
        one.vertices, one.faces, face_normals(one.vertices, one.faces), angle)
    if weld:  # the same output vertices, faces repeated
        np.testing.assert_array_equal(index, want_index)
        np.testing.assert_array_equal(faces, np.tile(want_faces, (COPIES // 2, 1)))
    np.testing.assert_array_equal(normals[faces], np.tile(want_normals[want_faces],
                                                          (COPIES // 2, 1, 1)))


def test_classes_give_the_normals_of_direct_pairing(monkeypatch: pytest.MonkeyPatch) -> None:
    """At vertices of high degree with repeated normals, comparing classes gives the normals
    and the vertex sharing of comparing every corner, up to rounding."""
    vertices, faces, _ = icosphere(levels=1)
    # every face 40 times, a third of them reversed: degrees of 200 and more, all split
    faces = np.concatenate([faces[:, ::-1] if k % 3 == 0 else faces for k in range(40)])
    geometric = face_normals(vertices, faces)
    grouped = crease_normals(vertices, faces, geometric, 30.0)
    monkeypatch.setattr(normals_module, "DIRECT_DEGREE", 10**9)
    direct = crease_normals(vertices, faces, geometric, 30.0)

    def sharing(result):  # corners numbered by the first corner of their output vertex
        return np.unique(result[1].reshape(-1), return_index=True, return_inverse=True)[1:]

    assert len(grouped[0]) == len(direct[0]) > 2 * len(vertices)
    first_g, inverse_g = sharing(grouped)
    first_d, inverse_d = sharing(direct)
    np.testing.assert_array_equal(first_g[inverse_g], first_d[inverse_d])
    np.testing.assert_allclose(grouped[2][grouped[1]], direct[2][direct[1]], rtol=0, atol=1e-14)


@pytest.fixture
def covered_pixels(monkeypatch: pytest.MonkeyPatch) -> list[int]:
    """The pixels the rasterizer's coverage chunks evaluate, summed over its calls."""
    counted = [0]
    cover_chunks = visibility.cover_chunks

    def counting(*args, **kwargs):
        chunks = cover_chunks(*args, **kwargs)
        counted[0] += sum(c.cost for c in chunks)
        return chunks

    monkeypatch.setattr(visibility, "cover_chunks", counting)
    return counted


def render(mesh: MeshData) -> np.ndarray:
    scene = Scene(objects=(SceneObject(mesh=mesh.path),),
                  render=RenderSettings(width=160, height=120, shading="phong"))
    return render_scene(scene, {mesh.path: mesh}).image


@pytest.mark.parametrize("weld", [True, False])
def test_repeated_triangles_are_covered_once(covered_pixels: list[int], weld: bool) -> None:
    want = render(repeated(BOTH_SIDES, 1, weld))
    single = covered_pixels[0]
    assert single > 0
    got = render(repeated(BOTH_SIDES, COPIES // 2, weld))
    assert covered_pixels[0] - single <= single  # the distinct triangles' work, not 10^5 times
    np.testing.assert_array_equal(got, want)
