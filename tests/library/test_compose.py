"""Whole renders checked against closed-form results."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import OpenImageIO as oiio
import pytest
from conftest import examples, write_obj
from hypothesis import given, settings
from hypothesis import strategies as st

from polyshade_cli import shapes
from polyshade_cli.io.image import write_image
from polyshade_cli.library.compose import render_scene
from polyshade_cli.pipeline.camera import build_camera
from polyshade_cli.pipeline.clip import clip_triangles
from polyshade_cli.pipeline.raster.coverage import iter_fragments
from polyshade_cli.pipeline.raster.setup import setup_triangles
from polyshade_cli.scene.model import (
    CameraSettings,
    Light,
    Material,
    RenderSettings,
    Scene,
    SceneObject,
)
from polyshade_cli.shading import METHODS

LIGHT = (0.3, 0.5, 0.8)  # towards the light, not unit on purpose
MATERIAL = Material(color=(0.9, 0.6, 0.3), ka=0.5, kd=0.8, ks=0.4, ns=20.0,
                    specular_color=(1.0, 0.9, 0.8))
AMBIENT = np.array([0.1, 0.2, 0.3])


def blinn(normal, to_light, to_viewer, material=MATERIAL, ambient=AMBIENT, od=None):
    """The illumination model written out for one directional white light: (..., 3)."""
    n = normal / np.linalg.norm(normal, axis=-1, keepdims=True)
    lv = np.asarray(to_light, float) / np.linalg.norm(to_light)
    h = (lv + to_viewer) / np.linalg.norm(lv + to_viewer, axis=-1, keepdims=True)
    od = np.asarray(material.color) if od is None else od
    ndl = np.sum(n * lv, axis=-1, keepdims=True)
    ndh = np.maximum(np.sum(n * h, axis=-1, keepdims=True), 0.0)
    spec = np.where(ndl > 0, ndh ** material.ns, 0.0)
    i = (material.ka * ambient * od + material.kd * od * np.maximum(ndl, 0.0)
         + material.ks * np.asarray(material.specular_color) * spec)
    return np.clip(i, 0.0, 1.0)


def one_object_scene(mesh: Path, shading: str, camera: CameraSettings, size=(64, 48),
                     **render) -> Scene:
    return Scene(objects=(SceneObject(mesh=mesh, material=MATERIAL),),
                 render=RenderSettings(width=size[0], height=size[1], shading=shading,
                                       transparent=True, **render),
                 camera=camera, lights=(Light("directional", LIGHT),),
                 ambient=tuple(AMBIENT))


def read_image(path: Path) -> np.ndarray:
    inp = oiio.ImageInput.open(str(path))
    pixels = inp.read_image(format="float")
    inp.close()
    return pixels


def test_flat_cube_faces_equal_the_model_exactly(tmp_path):
    """A flat-shaded cube under a directional light and an orthographic camera: every drawn
    pixel (read back from the EXR) equals the model's intensity for its face, and each of
    the three faces turned to the viewer shows."""
    v, quads = shapes.cube(2.0)
    mesh = write_obj(tmp_path / "cube.obj", v, quads)
    camera = CameraSettings(orthographic=True, azimuth=30.0, elevation=25.0)
    result = render_scene(one_object_scene(mesh, "flat", camera))
    out = tmp_path / "cube.exr"
    write_image(out, result.image, result.depth, result.camera)
    pixels = read_image(out)
    drawn = pixels[..., 3] == 1.0
    to_viewer = -result.camera.forward
    axes = np.concatenate([np.eye(3), -np.eye(3)])
    visible = axes[axes @ to_viewer > 0]
    expected = blinn(visible, LIGHT, to_viewer)  # (3, 3)
    rgb = pixels[drawn][:, :3]
    diff = np.abs(rgb[:, None, :] - expected[None].astype(np.float32)).max(axis=2)
    assert diff.min(axis=1).max() <= 2e-7
    assert (np.bincount(diff.argmin(axis=1), minlength=3) > 50).all()
    assert np.isfinite(pixels[drawn][:, 4]).all() and np.isinf(pixels[~drawn][:, 4]).all()


def test_gouraud_triangle_is_the_barycentric_interpolation(tmp_path):
    """One triangle with distinct vertex normals: every pixel equals the barycentric
    interpolation of the three vertex intensities at the pixel centre."""
    vertices = np.array([[-1.0, -0.8, 0.0], [1.2, -0.5, 0.1], [-0.2, 1.0, -0.2]])
    normals = np.array([[0.3, -0.2, 1.0], [0.9, 0.1, 0.5], [-0.5, 0.8, 0.6]])
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    mesh = write_obj(tmp_path / "tri.obj", vertices, [[0, 1, 2]], normals)
    camera = CameraSettings(orthographic=True)
    result = render_scene(one_object_scene(mesh, "gouraud", camera, size=(80, 60)))
    cam = result.camera
    intensities = blinn(normals, LIGHT, -cam.forward)  # (3, 3)
    corners = cam.project(vertices)[:, :2]
    drawn = result.image[..., 3] == 1.0
    rows, cols = np.nonzero(drawn)
    p = np.stack([cols + 0.5, rows + 0.5], axis=1)
    t = np.column_stack([corners[1] - corners[0], corners[2] - corners[0]])
    b12 = np.linalg.solve(t, (p - corners[0]).T).T
    bary = np.column_stack([1.0 - b12.sum(axis=1), b12])
    expected = bary @ intensities
    assert drawn.sum() > 500
    # sub-pixel snapping (1/256 px) and float32 leave a few 1e-6
    np.testing.assert_allclose(result.image[drawn][:, :3], expected, atol=1e-5)


def test_phong_sphere_matches_the_analytic_sphere(tmp_path):
    """Phong on a finely tessellated sphere, orthographic camera: within 1.5/255 of the
    analytic sphere over the pixels both cover (away from the silhouette)."""
    v, f, n = shapes.icosphere(5)
    mesh = write_obj(tmp_path / "sphere.obj", v, f, n)
    size = 200
    camera = CameraSettings(orthographic=True)
    result = render_scene(one_object_scene(mesh, "phong", camera, size=(size, size)))
    cam = result.camera
    rows, cols = np.mgrid[0:size, 0:size] + 0.5
    scale = cam.ortho_height / size
    x = (cols - size / 2) * scale
    y = (size / 2 - rows) * scale
    r2 = x * x + y * y
    inside = (r2 < 0.95**2) & (result.image[..., 3] == 1.0)
    z = np.sqrt(np.maximum(1.0 - r2, 0.0))
    normal = np.stack([x, y, z], axis=-1)  # camera space = world space here
    expected = blinn(normal[inside], LIGHT, np.array([0.0, 0.0, 1.0]))
    error = np.abs(result.image[inside][:, :3] - expected).max()
    assert inside.sum() > 20000
    assert error <= 1.5 / 255


def test_camera_inside_a_box_sees_every_wall_at_its_true_depth(tmp_path):
    """The camera at the centre of a closed box: the walls beside and behind it cross the
    near plane and are clipped; every pixel is drawn, finite, at the analytic depth."""
    v, quads = shapes.cube(2.0)
    mesh = write_obj(tmp_path / "box.obj", v, quads)
    angle = 100.0
    camera = CameraSettings(position=(0.0, 0.0, 0.0), focal_point=(0.0, 0.0, -1.0),
                            view_angle=angle)
    size = 64
    result = render_scene(one_object_scene(mesh, "flat", camera, size=(size, size)))
    assert result.triangles["clipped"] > 0
    assert (result.image[..., 3] == 1.0).all() and np.isfinite(result.image).all()
    t = np.tan(np.radians(angle / 2))
    rows, cols = np.mgrid[0:size, 0:size] + 0.5
    xn, yn = (2 * cols / size - 1) * t, (1 - 2 * rows / size) * t
    expected = 1.0 / np.maximum(np.maximum(np.abs(xn), np.abs(yn)), 1.0)
    np.testing.assert_allclose(result.depth, expected, rtol=1e-4)
    # two-sided lighting: the inner walls face the camera after the normals are turned
    assert (result.image[..., :3] > AMBIENT.min() * MATERIAL.ka * 0.5).all()


def test_orthographic_camera_inside_a_box_draws_nothing_behind_it(tmp_path):
    """An orthographic camera also clips at its near plane: from the box's centre it sees the
    far wall at depth 1 and nothing behind the camera."""
    v, quads = shapes.cube(2.0)
    mesh = write_obj(tmp_path / "box.obj", v, quads)
    camera = CameraSettings(position=(0.0, 0.0, 0.0), focal_point=(0.0, 0.0, -1.0),
                            orthographic=True)
    result = render_scene(one_object_scene(mesh, "flat", camera, size=(40, 40)))
    drawn = np.isfinite(result.depth)
    assert drawn.sum() > 100
    np.testing.assert_allclose(result.depth[drawn], 1.0, rtol=1e-6)


def test_perspective_correct_interpolation_follows_the_surface(tmp_path):
    """A deep quad with a colour ramp along its depth: screen-space interpolation puts the
    midpoint colour at the screen midpoint, perspective-correct interpolation at the true
    midpoint; the perspective-correct result matches the analytic surface point."""
    vertices = np.array([[-1.0, -1.0, 0.0], [1.0, -1.0, 0.0], [1.0, -1.0, -8.0],
                         [-1.0, -1.0, -8.0]])
    normals = np.array([[0.0, 1.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [0.0, 0.0, 1.0]])
    mesh = write_obj(tmp_path / "quad.obj", vertices, [[0, 1, 2], [0, 2, 3]], normals)
    camera = CameraSettings(position=(0.0, 0.2, 2.0), focal_point=(0.0, -0.6, -3.0),
                            view_angle=60.0)
    errors = {}
    for correct in (False, True):
        scene = one_object_scene(mesh, "phong", camera, size=(96, 96),
                                 perspective_correct=correct)
        scene = replace(scene, objects=(replace(scene.objects[0], material=replace(
            MATERIAL, ks=0.0)),))
        result = render_scene(scene)
        cam = result.camera
        drawn = result.image[..., 3] == 1.0
        rows, cols = np.nonzero(drawn)
        # the surface point under each pixel: the ray hits the plane y = -1
        d = (cam.forward[None] + ((cols + 0.5 - 48) / cam.focal_px)[:, None] * cam.right
             - ((rows + 0.5 - 48) / cam.focal_px)[:, None] * cam.up)
        s = (-1.0 - cam.position[1]) / d[:, 1]
        z = cam.position[2] + s * d[:, 2]
        w = np.clip(-z / 8.0, 0, 1)[:, None]
        normal = (1 - w) * normals[0] + w * normals[2]
        expected = blinn(normal, LIGHT, np.array([0.0, 0.0, 1.0]),
                         material=replace(MATERIAL, ks=0.0))
        errors[correct] = np.abs(result.image[drawn][:, :3] - expected).max()
    assert errors[True] < 0.01 < errors[False]


def closed_mesh_write_counts(vertices, faces, camera) -> tuple[np.ndarray, np.ndarray]:
    """Per-pixel counts of front and of back fragments of a mesh under ``camera``."""
    hom = camera.project(vertices)
    tris = clip_triangles(hom, faces, camera.width, camera.height, camera.near)
    setup = setup_triangles(tris, cull_back=False, perspective=not camera.orthographic,
                            width=camera.width, height=camera.height)
    front = np.zeros(camera.width * camera.height, dtype=np.int64)
    back = np.zeros_like(front)
    for pixel, tri, _ in iter_fragments(setup, camera.width, camera.height):
        is_front = setup.front[tri]
        front += np.bincount(pixel[is_front], minlength=len(front))
        back += np.bincount(pixel[~is_front], minlength=len(back))
    return front, back


@settings(max_examples=examples(25), deadline=None)
@given(azimuth=st.floats(-180, 180), elevation=st.floats(-89, 89),
       distance=st.floats(1.5, 20.0), angle=st.floats(10.0, 120.0),
       shape=st.sampled_from(["sphere", "torus"]))
def test_closed_meshes_are_watertight_from_any_camera(azimuth, elevation, distance, angle,
                                                      shape):
    """On a closed mesh seen from outside every ray enters as often as it leaves: each pixel
    receives as many front fragments as back ones, and exactly one front fragment for the
    convex sphere wherever anything is drawn."""
    if shape == "sphere":
        v, f, _ = shapes.icosphere(2)
    else:
        v, f, _ = shapes.torus(1.0, 0.4, 24, 12)
    settings_ = CameraSettings(position=(0.0, 0.0, distance), focal_point=(0.0, 0.0, 0.0),
                               view_angle=angle, azimuth=azimuth, elevation=elevation)
    camera = build_camera(settings_, v, 61, 47)
    front, back = closed_mesh_write_counts(v, f, camera)
    np.testing.assert_array_equal(front, back)
    if shape == "sphere":  # seen from outside, the sphere always shows
        assert front.max() <= 1 and front.sum() > 0


@pytest.mark.parametrize("shading", list(METHODS))
def test_every_method_renders_finite_values_for_awkward_triangles(tmp_path, shading):
    """Degenerate, sliver and opposed-normal triangles give finite pixels for every method."""
    vertices = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [2, 2, 0], [2, 2, 0], [3, 2, 0],
                         [0, -1, 0], [3, -1.001, 0], [3, -1, 0]], dtype=float)
    normals = np.array([[0, 0, 1], [0, 0, -1], [0, 0, 1], [0, 0, 1], [0, 0, 1], [0, 0, 1],
                        [1, 0, 0], [-1, 0, 0], [0, 1, 0]], dtype=float)
    faces = [[0, 1, 2], [3, 4, 5], [6, 7, 8]]
    mesh = write_obj(tmp_path / "awkward.obj", vertices, faces, normals)
    result = render_scene(one_object_scene(mesh, shading, CameraSettings()))
    assert np.isfinite(result.image).all()
    assert result.triangles["skipped_degenerate"] >= 1


@pytest.mark.parametrize("shading", list(METHODS))
def test_two_sided_lighting_lights_the_inside_of_a_box(tmp_path, shading):
    """From inside a box, the far wall's outward normal points away from the light behind
    the camera; two-sided lighting turns it around, so the wall gets the full diffuse term
    (without it, only the ambient term)."""
    v, quads = shapes.cube(2.0)
    mesh = write_obj(tmp_path / "box.obj", v, quads)
    camera = CameraSettings(position=(0.0, 0.0, 0.0), focal_point=(0.0, 0.0, -1.0),
                            view_angle=100.0)
    matte = replace(MATERIAL, ks=0.0)
    scene = one_object_scene(mesh, shading, camera, size=(48, 48))
    scene = replace(scene, objects=(replace(scene.objects[0], material=matte),),
                    lights=(Light("directional", (0.0, 0.0, 1.0)),))
    result = render_scene(scene)
    far_wall = np.abs(result.depth - 1.0) < 1e-5
    assert far_wall.sum() > 300
    od = np.asarray(matte.color)
    expected = matte.ka * AMBIENT * od + matte.kd * od
    np.testing.assert_allclose(result.image[far_wall][:, :3], np.broadcast_to(
        expected, (far_wall.sum(), 3)), atol=1e-6)


def write_colored_ply(path: Path, vertices, faces, colors8) -> Path:
    """An ASCII PLY with 8-bit vertex colours."""
    lines = ["ply", "format ascii 1.0", f"element vertex {len(vertices)}", "property float x",
             "property float y", "property float z", "property uchar red",
             "property uchar green", "property uchar blue", f"element face {len(faces)}",
             "property list uchar int vertex_indices", "end_header"]
    lines += [f"{x} {y} {z} {r} {g} {b}" for (x, y, z), (r, g, b) in zip(vertices, colors8,
                                                                         strict=True)]
    lines += ["3 " + " ".join(str(i) for i in f) for f in faces]
    path.write_text("\n".join(lines) + "\n")
    return path


# fast-phong is left out: the method is affine in screen space and ignores
# --perspective-correct (see docs/methods.md)
@pytest.mark.parametrize("shading", ["flat", "gouraud", "phong"])
def test_a_triangle_cut_by_the_near_plane_keeps_its_attributes(tmp_path, shading):
    """One large floor triangle with red, green and blue corners reaching behind the camera:
    the near plane cuts it into pieces, and every pixel still shows the perspective-correct
    interpolation of the corner colours at the surface point under it (flat: their mean)."""
    vertices = np.array([[-3.0, -1.0, -6.0], [3.0, -1.0, -6.0], [0.0, -1.0, 4.0]])
    mesh = write_colored_ply(tmp_path / "floor.ply", vertices, [[0, 1, 2]],
                             [(255, 0, 0), (0, 255, 0), (0, 0, 255)])
    emissive = Material(color=(1.0, 1.0, 1.0), ka=1.0, kd=0.0, ks=0.0)
    camera = CameraSettings(position=(0.0, 0.0, 0.0), focal_point=(0.0, -0.4, -1.0),
                            view_angle=70.0)
    scene = Scene(objects=(SceneObject(mesh=mesh, material=emissive),),
                  render=RenderSettings(width=64, height=48, shading=shading,
                                        perspective_correct=True, transparent=True),
                  camera=camera, lights=(Light("directional", (0.0, 1.0, 0.0)),),
                  ambient=(1.0, 1.0, 1.0))
    result = render_scene(scene)
    assert result.triangles["clipped"] == 1
    cam = result.camera
    rows, cols = np.nonzero(np.isfinite(result.depth))
    assert len(rows) > 500
    ray = (cam.forward[None] + ((cols + 0.5 - 32) / cam.focal_px)[:, None] * cam.right
           - ((rows + 0.5 - 24) / cam.focal_px)[:, None] * cam.up)
    hit = cam.position + ray * ((-1.0 - cam.position[1]) / ray[:, 1])[:, None]
    # barycentrics of the hit points in the triangle (it lies in the plane y = -1)
    t = np.column_stack([vertices[1, [0, 2]] - vertices[0, [0, 2]],
                         vertices[2, [0, 2]] - vertices[0, [0, 2]]])
    b12 = np.linalg.solve(t, (hit[:, [0, 2]] - vertices[0, [0, 2]]).T).T
    expected = np.column_stack([1.0 - b12.sum(axis=1), b12])  # red, green, blue weights
    if shading == "flat":
        expected = np.full_like(expected, 1.0 / 3.0)
    np.testing.assert_allclose(result.image[rows, cols, :3], expected, atol=2e-3)


def test_objects_keep_their_own_material_shading_and_creases(tmp_path):
    """Two objects side by side: each pixel takes its own object's material and method."""
    v, quads = shapes.cube(1.0)
    cube = write_obj(tmp_path / "cube.obj", v, quads)
    red = replace(MATERIAL, color=(0.9, 0.1, 0.1), ks=0.0)
    blue = replace(MATERIAL, color=(0.1, 0.2, 0.9), ks=0.0)
    scene = Scene(
        objects=(SceneObject(mesh=cube, translate=(-1.0, 0.0, 0.0), material=red,
                             shading="flat"),
                 SceneObject(mesh=cube, translate=(1.0, 0.0, 0.0), material=blue,
                             crease_angle=180.0)),
        render=RenderSettings(width=96, height=48, shading="gouraud", transparent=True),
        camera=CameraSettings(orthographic=True), lights=(Light("directional", LIGHT),),
        ambient=tuple(AMBIENT))
    result = render_scene(scene)
    drawn = np.isfinite(result.depth)
    left, right = drawn.copy(), drawn.copy()
    left[:, 48:] = False
    right[:, :48] = False
    # the left cube, flat-shaded, shows only its front face (+Z) at the formula's value
    flat = blinn(np.array([[0.0, 0.0, 1.0]]), LIGHT, np.array([0.0, 0.0, 1.0]), material=red)
    np.testing.assert_allclose(result.image[left][:, :3], np.broadcast_to(
        flat, (left.sum(), 3)), atol=1e-6)
    # the right cube, Gouraud with averaged normals (crease 180), varies over its face and
    # stays blue
    colors = result.image[right][:, :3]
    assert colors.std(axis=0).max() > 0.01
    assert (colors[:, 2] > colors[:, 0]).all()
