"""The analytic ground truth (polyshade_cli.analytic) and the error measures (metrics)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from polyshade_cli.io.meshdata import MeshData
from polyshade_cli.library.compose import render_scene
from polyshade_cli.pipeline.camera import build_camera
from polyshade_cli.scene.model import (
    CameraSettings,
    Light,
    Material,
    RenderSettings,
    Scene,
    SceneObject,
)
from polyshade_cli.shading.illumination import Lighting
from polyshade_cli.study import metrics
from polyshade_cli.study.analytic import Ellipsoid, reference_image

TOP = CameraSettings(position=(0.0, 0.0, 5.0), focal_point=(0.0, 0.0, 0.0),
                     view_up=(0.0, 1.0, 0.0), orthographic=True)


def camera_for(settings: CameraSettings, size: int = 128):
    bounds = np.array([[-1.0, -1, -1], [1, 1, 1]])
    return build_camera(settings, bounds, size, size)


def test_sphere_reference_matches_closed_forms():
    camera = camera_for(TOP, 129)
    material = Material(color=(1.0, 0.5, 0.25), ka=0.2, kd=0.5, ks=0.3, ns=10.0)
    lighting = Lighting(lights=(Light("directional", (0.0, 0.0, 1.0)),),
                        ambient=np.full(3, 0.5, dtype=np.float32))
    image, mask = reference_image(Ellipsoid(radii=(1.0, 1.0, 1.0)), camera, lighting, material)
    centre = image[64, 64]  # N = L = V = H there
    np.testing.assert_allclose(centre, 0.2 * 0.5 * np.array([1, 0.5, 0.25]) + 0.5
                               * np.array([1, 0.5, 0.25]) + 0.3, atol=1e-4)
    pixel_size = camera.ortho_height / camera.height
    assert abs(mask.sum() * pixel_size ** 2 - np.pi) < 0.01 * np.pi
    # across the disc the diffuse term is N.L = sqrt(1 - r^2)
    r = (np.arange(129) + 0.5 - 64.5) * pixel_size
    inside = np.abs(r) < 0.9
    spec = 0.3 * np.sqrt(1 - r[inside] ** 2) ** 10
    np.testing.assert_allclose(image[64, inside, 0], 0.1 + 0.5 * np.sqrt(1 - r[inside] ** 2)
                               + spec, atol=1e-4)


def test_ellipsoid_hits_lie_on_it_with_gradient_normals():
    surface = Ellipsoid(center=(0.1, -0.2, 0.3), radii=(1.5, 0.7, 1.0))
    rng = np.random.default_rng(1)
    origins = rng.normal(size=(3, 500)) * 0.2 + np.array([[0.0], [0.0], [6.0]])
    targets = rng.normal(size=(3, 500)) * 0.6
    d = targets - origins
    hit, p, n = surface.intersect(origins, d / np.linalg.norm(d, axis=0))
    assert hit.mean() > 0.5
    q = (p[:, hit] - np.array(surface.center)[:, None]) / np.array(surface.radii)[:, None]
    np.testing.assert_allclose((q * q).sum(axis=0), 1.0, atol=1e-9)
    gradient = q / np.array(surface.radii)[:, None]
    cross = np.cross(gradient.T, n[:, hit].T)
    np.testing.assert_allclose(cross, 0.0, atol=1e-9)
    assert ((n[:, hit] * (p[:, hit] - origins[:, hit])).sum(axis=0) < 0).all()  # outward
    v, f, vn = surface.tessellate(3)
    q = (v - surface.center) / surface.radii
    np.testing.assert_allclose((q * q).sum(axis=1), 1.0, atol=1e-12)
    assert len(f) == 20 * 4 ** 3


def test_a_fine_tessellation_rendered_with_phong_matches_the_reference():
    """The ground truth and the renderer agree where the tessellation is fine: perspective
    camera, point light, specular ellipsoid, 80k triangles."""
    surface = Ellipsoid(radii=(1.2, 0.8, 1.0))
    v, f, vn = surface.tessellate(6)
    path = Path("ellipsoid-6")
    material = Material(color=(0.9, 0.8, 0.7), ka=1.0, kd=0.7, ks=0.3, ns=30.0)
    camera = CameraSettings(position=(1.0, 1.5, 4.0), focal_point=(0.0, 0.0, 0.0),
                            view_up=(0.0, 1.0, 0.0), view_angle=40.0)
    lights = (Light("point", (2.0, 3.0, 3.0)),)
    scene = Scene(objects=(SceneObject(mesh=path, material=material),),
                  render=RenderSettings(width=160, height=160, shading="phong",
                                        perspective_correct=True),
                  camera=camera, lights=lights, ambient=(0.05, 0.05, 0.05))
    result = render_scene(scene, {path: MeshData(path, v, f, vn, None)})
    lighting = Lighting(lights=lights, ambient=np.full(3, 0.05, dtype=np.float32))
    reference, covered = reference_image(surface, result.camera, lighting, material)
    both = covered & np.isfinite(result.depth)
    assert both.sum() > 0.9 * covered.sum()
    worst, rms = metrics.error_levels(result.image[..., :3], reference, both)
    assert worst < 2.0 and rms < 0.1  # measured 1.18 and 0.019


def test_error_levels_and_highlight_error():
    ref = np.zeros((4, 4, 3))
    img = ref.copy()
    img[1, 2] = 2 / 255
    mask = np.ones((4, 4), dtype=bool)
    worst, rms = metrics.error_levels(img, ref, mask)
    assert worst == 2.0 and abs(rms - np.sqrt(3 * 4 / 48)) < 1e-12
    assert metrics.error_levels(img, ref, ~mask) == (0.0, 0.0)
    ref[0, 0] = 1.0
    assert abs(metrics.highlight_error(img, ref, mask) - 253.0) < 1e-9  # 255 against 2


def test_mach_band_sees_kinks_not_slopes():
    y, x = np.mgrid[0:32, 0:32]
    mask = np.ones((32, 32), dtype=bool)
    zero = np.zeros((32, 32, 3))
    ramp = np.repeat((x * 0.5 / 255)[..., None], 3, axis=2)  # linear error: no band
    assert metrics.mach_band(ramp, zero, mask) < 1e-9
    kink = np.repeat((np.abs(x - 15.5) * 2 / 255)[..., None], 3, axis=2)  # slope -2 -> +2
    # the slope change of 4 levels per pixel falls between two columns: second difference
    # 2 at both (3.3% of the values, so the 99th percentile)
    assert abs(metrics.mach_band(kink, zero, mask) - 2.0) < 1e-9
    smooth = np.repeat((((x - 15.5) / 16) ** 2 * 8 / 255)[..., None], 3, axis=2)
    assert metrics.mach_band(smooth, zero, mask) < 0.1
    assert metrics.mach_band(zero, zero, np.zeros((32, 32), dtype=bool)) == 0.0
