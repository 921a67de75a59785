"""Flat shading gives each polygon of the file one intensity, not each of its triangles."""

from __future__ import annotations

import numpy as np
import pytest

from polyshade_cli.io.mesh import load_mesh
from polyshade_cli.library.compose import render_scene
from polyshade_cli.scene.model import (
    CameraSettings,
    Light,
    Material,
    RenderSettings,
    Scene,
    SceneObject,
)

MATERIAL = Material(color=(0.8, 0.7, 0.6), ka=0.2, kd=0.7, ks=0.5, ns=10.0)
LIGHT = (0.6, 0.4, 1.5)  # a point light near the quad: L turns across it
QUAD = np.array([[-1.0, -0.7, 0.0], [1.2, -0.9, 0.0], [0.9, 1.0, 0.0], [-1.1, 0.8, 0.0]])


def point_lit(mesh, shading: str = "flat") -> np.ndarray:
    scene = Scene(objects=(SceneObject(mesh=mesh, material=MATERIAL),),
                  render=RenderSettings(width=80, height=60, shading=shading,
                                        transparent=True),
                  camera=CameraSettings(orthographic=True, elevation=10.0),
                  lights=(Light("point", LIGHT),), ambient=(0.1, 0.1, 0.1))
    return render_scene(scene)


def model(point: np.ndarray, normal: np.ndarray, to_viewer: np.ndarray) -> np.ndarray:
    """Blinn-Phong of a white point light without attenuation, written out: (3,)."""
    n = normal / np.linalg.norm(normal)
    to_light = np.asarray(LIGHT) - point
    to_light /= np.linalg.norm(to_light)
    h = (to_light + to_viewer) / np.linalg.norm(to_light + to_viewer)
    od = np.asarray(MATERIAL.color)
    spec = max(n @ h, 0.0) ** MATERIAL.ns if n @ to_light > 0 else 0.0
    return np.clip(MATERIAL.ka * 0.1 * od + MATERIAL.kd * od * max(n @ to_light, 0.0)
                   + MATERIAL.ks * spec, 0.0, 1.0)


@pytest.mark.parametrize("suffix", [".obj", ".ply"])
def test_a_flat_quad_under_a_point_light_has_one_value(tmp_path, suffix):
    """Both triangles of a quad show one colour, the model's at the quad's centroid with
    its normal (an OBJ and an ASCII PLY quad); triangles given as two faces of the file
    are shaded each at its own centroid, and differ."""
    if suffix == ".obj":
        text = "".join(f"v {x} {y} {z}\n" for x, y, z in QUAD) + "f 1 2 3 4\n"
    else:
        text = ("ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\n"
                "property float z\nelement face 1\nproperty list uchar int vertex_indices\n"
                "end_header\n" + "".join(f"{x} {y} {z}\n" for x, y, z in QUAD) + "4 0 1 2 3\n")
    quad = tmp_path / f"quad{suffix}"
    quad.write_text(text)
    result = point_lit(quad)
    drawn = result.image[..., 3] == 1
    colours = np.unique(result.image[drawn][:, :3], axis=0)
    assert drawn.sum() > 1000 and len(colours) == 1
    mesh = load_mesh(quad)
    assert mesh.polygons.tolist() == [0, 0]
    area = [np.cross(QUAD[b] - QUAD[0], QUAD[c] - QUAD[0])[2] for b, c in ((1, 2), (2, 3))]
    centroid = (area[0] * QUAD[[0, 1, 2]].mean(axis=0)
                + area[1] * QUAD[[0, 2, 3]].mean(axis=0)) / sum(area)
    expected = model(centroid, np.array([0.0, 0.0, 1.0]), -result.camera.forward)
    np.testing.assert_allclose(colours[0], expected, atol=2e-6)

    triangles = tmp_path / "two.obj"
    triangles.write_text("".join(f"v {x} {y} {z}\n" for x, y, z in QUAD) + "f 1 2 3\nf 1 3 4\n")
    two = point_lit(triangles)
    assert load_mesh(triangles).polygons is None
    assert len(np.unique(two.image[two.image[..., 3] == 1][:, :3], axis=0)) == 2


def test_a_concave_nonplanar_polygon_has_one_value_and_gouraud_is_unchanged(tmp_path):
    """A concave, slightly non-planar hexagon (ear-clipped): one flat value over its four
    triangles (its Newell normal); Gouraud and Phong still shade the triangles."""
    hexagon = np.array([[-1, -1, 0], [1, -1, 0.1], [1, 1, 0], [0, 0.1, 0.05], [-1, 1, 0],
                        [-1.2, 0, -0.1]], dtype=float)
    path = tmp_path / "hex.obj"
    path.write_text("".join(f"v {x} {y} {z}\n" for x, y, z in hexagon) + "f 1 2 3 4 5 6\n")
    assert load_mesh(path).polygons.tolist() == [0, 0, 0, 0]
    flat = point_lit(path)
    assert len(np.unique(flat.image[flat.image[..., 3] == 1][:, :3], axis=0)) == 1
    gouraud = point_lit(path, "gouraud")
    assert len(np.unique(gouraud.image[gouraud.image[..., 3] == 1][:, :3], axis=0)) > 50


def test_dropped_faces_keep_their_polygons(tmp_path):
    """``--drop-invalid`` drops a NaN vertex's polygon and keeps the others' indices with
    their triangles."""
    path = tmp_path / "mixed.obj"
    path.write_text("v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv nan 0 0\nv 2 0 0\nv 2 1 0\n"
                    "f 1 5 3\nf 2 6 7 3\nf 1 2 3 4\n")
    mesh = load_mesh(path, drop_invalid=True)
    assert mesh.polygons.tolist() == [1, 1, 2, 2]
    assert len(mesh.faces) == 4


@pytest.mark.parametrize("suffix", [".obj", ".ply"])
def test_drop_invalid_drops_a_polygon_whole_and_counts_polygons(tmp_path, suffix):
    """A quad with one NaN corner goes whole, both triangles (not the half whose corners are
    finite), and the warning counts it as the file's one face."""
    rows = ["0 0 0", "1 0 0", "1 1 0", "nan 1 0", "2 0 0", "2 1 0"]
    if suffix == ".obj":
        text = "".join(f"v {r}\n" for r in rows) + "f 1 2 3 4\nf 2 5 6 3\n"
    else:
        text = ("ply\nformat ascii 1.0\nelement vertex 6\nproperty float x\nproperty float y\n"
                "property float z\nelement face 2\nproperty list uchar int vertex_indices\n"
                "end_header\n" + "".join(f"{r}\n" for r in rows) + "4 0 1 2 3\n4 1 4 5 2\n")
    path = tmp_path / f"q{suffix}"
    path.write_text(text)
    mesh = load_mesh(path, drop_invalid=True)
    assert len(mesh.faces) == 2 and mesh.polygons.tolist() == [1, 1]
    assert mesh.warnings[-1] == (f"{path}: dropped 1 face using 1 vertex with non-finite or "
                                 "huge coordinates (--drop-invalid)")
    assert mesh.vertices[:, 0].min() == 1.0  # the first quad's other corners went with it
