"""Where each method holds and where it breaks, on small scenes (issue: the failure map).

Fast Phong's regions (Taylor divergence, fallback, forward-difference drift) are in
shading/test_fast_phong_render.py, shading/test_fast_phong_bound.py and
shading/test_fast_phong_taylor.py; perspective-correct interpolation in
library/test_compose.py. These are flat shading's, Gouraud's and Mach bands'.
"""

from __future__ import annotations

import numpy as np
from conftest import write_obj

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
from polyshade_cli.study import sweep as study
from polyshade_cli.study.sweep import SCENES, measure

ORTHO = CameraSettings(orthographic=True, azimuth=25.0, elevation=20.0)


def render(mesh, shading, lights, material, camera=ORTHO, size=(96, 96), crease=None):
    scene = Scene(objects=(SceneObject(mesh=mesh, material=material, crease_angle=crease),),
                  render=RenderSettings(width=size[0], height=size[1], shading=shading),
                  camera=camera, lights=tuple(lights), ambient=(0.05, 0.05, 0.05))
    return render_scene(scene).image[..., :3]


def test_flat_equals_phong_on_a_polyhedron_under_a_distant_light_not_a_near_one(tmp_path):
    """With face normals (every edge a crease), a directional light and an orthographic
    viewer nothing varies over a face: flat shading is exact. A point light close by makes
    N.L vary over each face, and flat shading's one value per face is off."""
    v, f = shapes.icosahedron()
    mesh = write_obj(tmp_path / "ico.obj", v, f)
    material = Material(ks=0.4, ns=20.0)
    far = [Light("directional", (0.3, 0.8, 1.0))]
    diff = np.abs(render(mesh, "flat", far, material, crease=0.0)
                  - render(mesh, "phong", far, material, crease=0.0)).max()
    assert diff < 1e-6
    near = [Light("point", (0.4, 1.2, 1.5))]
    diff = np.abs(render(mesh, "flat", near, material, crease=0.0)
                  - render(mesh, "phong", near, material, crease=0.0)).max()
    assert diff > 10 / 255


def test_gouraud_misses_a_highlight_inside_a_large_triangle(tmp_path):
    """Corner normals tilted 30 degrees outwards, light and viewer straight above: the
    highlight peaks at the centroid, where Phong shows ks (the normal is the light's
    direction) and Gouraud only interpolates the corners' dim values."""
    phi = np.radians([90.0, 210.0, 330.0])
    corners = np.stack([np.cos(phi), np.sin(phi), np.zeros(3)], axis=1)
    t = np.radians(30.0)
    normals = np.stack([np.sin(t) * np.cos(phi), np.sin(t) * np.sin(phi),
                        np.full(3, np.cos(t))], axis=1)
    mesh = write_obj(tmp_path / "tri.obj", corners, [[0, 1, 2]], normals)
    camera = CameraSettings(position=(0.0, 0.0, 5.0), focal_point=(0.0, 0.0, 0.0),
                            view_up=(0.0, 1.0, 0.0), orthographic=True)
    material = Material(color=(1.0, 1.0, 1.0), ka=0.0, kd=0.0, ks=1.0, ns=50.0)
    light = [Light("directional", (0.0, 0.0, 1.0))]
    centre = (48, 48)
    phong = render(mesh, "phong", light, material, camera)[centre]
    gouraud = render(mesh, "gouraud", light, material, camera)[centre]
    np.testing.assert_allclose(phong, 1.0, atol=0.02)  # N = H at the centroid
    # at the corners N.H = cos 30 deg, so Gouraud's whole triangle is cos(30)^50 = 7.5e-4
    np.testing.assert_allclose(gouraud, np.cos(t) ** 50, atol=1e-4)


def test_gouraud_mach_bands_fall_with_tessellation_and_stay_above_phong():
    scene = SCENES[0]
    gouraud, phong = [], []
    for level in (3, 4, 5):
        gouraud.append(measure(scene, level, "gouraud", (160, 160), 1)[0]["mach_band"])
        phong.append(measure(scene, level, "phong", (160, 160), 1)[0]["mach_band"])
    assert gouraud == sorted(gouraud, reverse=True)
    assert all(g > p for g, p in zip(gouraud, phong, strict=True))
    assert gouraud[-1] > 3 * phong[-1]  # measured 0.45 against 0.075 at 20k triangles


def test_the_failure_map_measurements():
    """The small scenes behind failures.png measure what they claim."""
    assert study.interpolation_error(4.0, True) < 0.1 < 10 < study.interpolation_error(4.0, False)
    assert study.flat_polyhedron_error(np.inf) < 1e-3 < 10 < study.flat_polyhedron_error(3.0)
    assert study.fast_phong_spread_error(50.0, 50.0, np.inf) > 5
    assert study.fast_phong_spread_error(50.0, 50.0, 1 / 255) <= 1.0
    assert study.fast_phong_spread_error(5.0, 50.0, np.inf) < 0.1
