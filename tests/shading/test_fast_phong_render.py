"""Fast Phong shading against exact Phong with the same screen-space normals.

An orthographic camera and directional lights make L, V and H constant, so the only
difference between the two kernels is the method's Taylor expansion (and, with forward
differences, float32 drift).
"""

from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import pytest
from conftest import shared, write_obj
from inprocess import run_cli

from polyshade_cli import shapes
from polyshade_cli.library.compose import render_scene
from polyshade_cli.scene.model import (
    CameraSettings,
    Light,
    Material,
    RenderSettings,
    Scene,
    SceneObject,
)

LEVEL = 1.0 / 255.0


def render_pair(mesh, material, lights, size=(160, 160), camera=None, **render):
    """The same scene with fast-phong and with Phong: images (H, W, 4), report."""
    camera = camera or CameraSettings(orthographic=True, azimuth=20.0, elevation=15.0)
    results = {}
    for shading in ("fast-phong", "phong"):
        scene = Scene(objects=(SceneObject(mesh=mesh, material=material),),
                      render=RenderSettings(width=size[0], height=size[1], shading=shading,
                                            **render),
                      camera=camera, lights=tuple(lights), ambient=(0.05, 0.05, 0.05))
        results[shading] = render_scene(scene)
    return (results["fast-phong"].image, results["phong"].image,
            results["fast-phong"].shading_reports.get("fast-phong", {}))


def max_difference(a, b):
    return float(np.abs(a[..., :3] - b[..., :3]).max())


@pytest.mark.parametrize("level", [3, 4, 5, pytest.param(6, marks=pytest.mark.slow)])
@pytest.mark.parametrize("ns", [1.0, 20.0, 200.0])
def test_icospheres_within_one_level_of_phong_with_the_default_tolerance(tmp_path, level, ns):
    """... and forward differences agree with direct evaluation on every one of them."""
    v, f, n = shapes.icosphere(level)
    mesh = write_obj(tmp_path / "sphere.obj", v, f, n)
    material = Material(color=(0.8, 0.7, 0.6), ka=1.0, kd=0.6, ks=0.5, ns=ns)
    lights = [Light("directional", (-0.5, 0.6, 0.62)), Light("directional", (0.8, -0.2, 0.5),
                                                             color=(0.3, 0.3, 0.4))]
    fast, exact, report = render_pair(mesh, material, lights)
    assert report["triangles"] > 0
    assert max_difference(fast, exact) <= LEVEL
    stepped, _, _ = render_pair(mesh, material, lights, fast_phong_eval="forward-difference")
    assert max_difference(stepped, fast) <= 0.1 * LEVEL


@pytest.mark.parametrize("name", ["bunny.ply", "teapot.obj"])
@pytest.mark.parametrize("ns", [1.0, 10.0, 50.0, 200.0])
def test_shared_meshes_within_one_level_of_phong(name, ns):
    material = Material(ks=0.5, ns=ns)
    lights = [Light("directional", (-0.4, 0.7, 0.6)), Light("directional", (0.0, 0.0, 1.0),
                                                            color=(0.4, 0.4, 0.4))]
    fast, exact, report = render_pair(shared(name), material, lights, size=(256, 256))
    assert report["triangles"] > 1000
    assert max_difference(fast, exact) <= LEVEL


def test_errors_of_several_lights_add_up(tmp_path):
    """Four identical lights of a quarter intensity make the same Phong image as one; the
    fallback must see their errors summed, not the largest of them."""
    v, f, n = shapes.icosphere(2)
    mesh = write_obj(tmp_path / "sphere.obj", v, f, n)
    material = Material(ks=0.6, ns=60.0)
    quarter = [Light("directional", (-0.4, 0.7, 0.6), color=(0.25, 0.25, 0.25))] * 4
    fast, exact, _ = render_pair(mesh, material, quarter)
    assert max_difference(fast, exact) <= LEVEL


def test_perspective_camera_and_point_light_stay_within_tolerance(tmp_path):
    """The centroid approximations (L, attenuation and V) are part of the error estimate:
    with a perspective camera close to the object and a point light, the fallback still
    keeps the image within one level of exact Phong."""
    v, f, n = shapes.icosphere(3)
    mesh = write_obj(tmp_path / "sphere.obj", v, f, n)
    material = Material(ks=0.5, ns=40.0)
    camera = CameraSettings(position=(0.0, 0.0, 2.2), focal_point=(0.0, 0.0, 0.0),
                            view_angle=90.0)
    lights = [Light("point", (0.8, 0.8, 1.6), attenuation=(0.2, 0.3, 0.1))]
    fast, exact, report = render_pair(mesh, material, lights, camera=camera, size=(200, 200))
    assert max_difference(fast, exact) <= LEVEL
    assert report["fallback_taylor_error"] > 0


def spread_triangle(tmp_path, tilt_deg: float):
    """An equilateral triangle facing +Z whose unit vertex normals are each tilted
    ``tilt_deg`` from +Z towards directions 120 degrees apart (normal spread: the pairwise
    angle, 17.3 degrees for a tilt of 10)."""
    t = np.radians(tilt_deg)
    phi = np.radians([90.0, 210.0, 330.0])
    corners = np.stack([np.cos(phi), np.sin(phi), np.zeros(3)], axis=1)
    normals = np.stack([np.sin(t) * np.cos(phi), np.sin(t) * np.sin(phi),
                        np.full(3, np.cos(t))], axis=1)
    return write_obj(tmp_path / "tri.obj", corners, [[0, 1, 2]], normals), normals


@pytest.mark.parametrize("tilt, ns, ks, below, above", [
    (10.0, 1.0, 0.0, LEVEL, None),         # spread 17.3: diffuse error below one level
    (5.0, 50.0, 1.0, LEVEL, None),         # spread 8.7: specular too
    (30.0, 50.0, 1.0, None, 10 * LEVEL),   # spread 51.3, ns 50: far off
])
def test_raw_method_follows_the_known_error_curve(tmp_path, tilt, ns, ks, below, above):
    """With the fallback off (--fps-tolerance inf), the error against Phong is small for
    narrow normal spreads and large at 50 degrees; with the default tolerance the wide
    triangle falls back and matches Phong."""
    mesh, normals = spread_triangle(tmp_path, tilt)
    material = Material(color=(1.0, 1.0, 1.0), ka=0.0, kd=1.0 - ks / 2, ks=ks, ns=ns)
    camera = CameraSettings(orthographic=True)
    light = [Light("directional", tuple(normals[1]))]  # the highlight at a vertex
    fast, exact, _ = render_pair(mesh, material, light, camera=camera,
                                 fast_phong_tolerance=float("inf"))
    error = max_difference(fast, exact)
    if below is not None:
        assert error < below
    if above is not None:
        assert error > above
        fast, exact, report = render_pair(mesh, material, light, camera=camera)
        assert report["fallback_taylor_error"] == 1
        assert max_difference(fast, exact) <= 1e-6


def test_forward_differences_agree_with_direct_evaluation(tmp_path):
    """float32 forward differences along spans of up to ~600 pixels stay within 0.1 of an
    8-bit level of the direct evaluation."""
    v, f, n = shapes.icosphere(2)
    mesh = write_obj(tmp_path / "sphere.obj", v, f, n)
    material = Material(ks=0.6, ns=40.0)
    images = []
    for evaluation in ("direct", "forward-difference"):
        scene = Scene(objects=(SceneObject(mesh=mesh, material=material),),
                      render=RenderSettings(width=640, height=640, shading="fast-phong",
                                            fast_phong_eval=evaluation,
                                            fast_phong_tolerance=float("inf")),
                      camera=CameraSettings(orthographic=True),
                      lights=(Light("directional", (-0.3, 0.5, 0.8)),))
        images.append(render_scene(scene).image)
    difference = max_difference(*images)
    assert difference < 0.1 * LEVEL
    assert difference > 0.0  # the drift is real, not a copy of the direct path


def test_a_face_cut_by_the_near_plane_falls_back_and_stays_finite(tmp_path):
    """A floor reaching behind a perspective camera, lit by a point light: the cut face is
    shaded exactly (its screen corners behind the eye are meaningless), nothing non-finite."""
    vertices = np.array([[-3.0, -1.0, -6.0], [3.0, -1.0, -6.0], [0.0, -1.0, 4.0]])
    normals = np.array([[0.2, 1.0, 0.0], [-0.2, 1.0, 0.1], [0.0, 1.0, -0.2]])
    mesh = write_obj(tmp_path / "floor.obj", vertices, [[0, 1, 2]], normals)
    camera = CameraSettings(position=(0.0, 0.0, 0.0), focal_point=(0.0, -0.4, -1.0),
                            view_angle=70.0)
    lights = [Light("point", (0.5, 0.5, -2.0), attenuation=(1.0, 0.2, 0.0))]
    fast, exact, report = render_pair(mesh, Material(ks=0.4, ns=30.0), lights,
                                      camera=camera, size=(64, 48))
    assert np.isfinite(fast).all()
    assert report["fallback_clipped"] == 1
    assert max_difference(fast, exact) <= 1e-6


def test_json_reports_fallbacks_and_blinn_is_required(tmp_path):
    v, f, _ = shapes.icosphere(1)
    mesh = write_obj(tmp_path / "ico.obj", v, f)
    base = ["render", str(mesh), "--resolution", "64,48", "--shading", "fast-phong", "--quiet"]
    proc = run_cli(*base, "-o", str(tmp_path / "a.png"), "--json", "--crease-angle", "180")
    assert proc.returncode == 0, proc.stderr
    report = json.loads(proc.stdout)["fast_phong"]
    assert report["triangles"] > 0 and report["fallback_taylor_error"] > 0
    proc = run_cli(*base, "-o", str(tmp_path / "b.png"), "--specular-model", "phong")
    assert proc.returncode == 2 and "blinn" in proc.stderr
    assert not (tmp_path / "b.png").exists()


def test_back_faces_are_lit_from_their_inner_side(tmp_path):
    """Inside a box, fast-phong turns the normals of back faces around like Phong does."""
    v, quads = shapes.cube(2.0)
    mesh = write_obj(tmp_path / "box.obj", v, quads)
    camera = CameraSettings(position=(0.0, 0.0, 0.0), focal_point=(0.0, 0.0, -1.0),
                            orthographic=True)
    material = replace(Material(), ks=0.0)
    fast, exact, _ = render_pair(mesh, material, [Light("directional", (0.0, 0.0, 1.0))],
                                 camera=camera, size=(40, 40))
    assert max_difference(fast, exact) <= 1e-6
    assert fast[..., :3].max() > 0.5
