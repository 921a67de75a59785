"""Camera: default framing, f3d-style azimuth/elevation, up axes, projection, near plane."""

from __future__ import annotations

import numpy as np
import pytest

from polyshade_cli.errors import InputError
from polyshade_cli.pipeline.camera import FRAMING_MARGIN, build_camera
from polyshade_cli.scene.model import CameraSettings

CUBE = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], dtype=float)


def test_default_camera_looks_down_minus_z_and_fits_the_bounding_sphere():
    cam = build_camera(CameraSettings(), CUBE + [1.0, 2.0, 3.0], 400, 300)
    np.testing.assert_allclose(cam.focal_point, [1.0, 2.0, 3.0])
    np.testing.assert_allclose(cam.forward, [0, 0, -1], atol=1e-12)
    np.testing.assert_allclose(cam.up, [0, 1, 0], atol=1e-12)
    radius = np.sqrt(3.0) * FRAMING_MARGIN
    distance = np.linalg.norm(cam.position - cam.focal_point)
    np.testing.assert_allclose(distance, radius / np.sin(np.radians(15.0)))
    # the bounding sphere's silhouette fits the shorter (vertical) side
    xy = cam.project(CUBE + [1.0, 2.0, 3.0])
    screen = xy[:, :2] / xy[:, 2:3]
    assert (screen >= 0).all() and (screen[:, 0] <= 400).all() and (screen[:, 1] <= 300).all()


def test_portrait_images_fit_the_horizontal_field_of_view():
    cam = build_camera(CameraSettings(), CUBE, 100, 400)
    xy = cam.project(CUBE)
    screen = xy[:, :2] / xy[:, 2:3]
    assert (screen[:, 0] >= 0).all() and (screen[:, 0] <= 100).all()


@pytest.mark.parametrize("azimuth, elevation, expected_dir", [
    (90.0, 0.0, [1.0, 0.0, 0.0]),    # azimuth turns the camera to the right about view-up
    (0.0, 90.0, [0.0, 1.0, 0.0]),    # elevation raises it over the object
    (180.0, 0.0, [0.0, 0.0, -1.0]),
    (0.0, -45.0, [0.0, -np.sqrt(0.5), np.sqrt(0.5)]),
])
def test_azimuth_and_elevation_turn_about_the_focal_point(azimuth, elevation, expected_dir):
    cam = build_camera(CameraSettings(azimuth=azimuth, elevation=elevation), CUBE, 64, 64)
    offset = cam.position - cam.focal_point
    np.testing.assert_allclose(offset / np.linalg.norm(offset), expected_dir, atol=1e-12)
    assert abs(np.dot(cam.up, cam.forward)) < 1e-12


def test_elevation_past_the_pole_keeps_the_view_up_as_vtk_does():
    cam = build_camera(CameraSettings(elevation=120.0), CUBE, 64, 64)
    offset = cam.position - cam.focal_point
    np.testing.assert_allclose(offset / np.linalg.norm(offset),
                               [0.0, np.sin(np.radians(120)), np.cos(np.radians(120))],
                               atol=1e-12)
    assert cam.up[1] > 0  # still upright: view-up +Y, made orthogonal to the view direction


@pytest.mark.parametrize("up, direction", [("+Y", [0, 0, 1]), ("+Z", [0, -1, 0]),
                                           ("-Y", [0, 0, -1]), ("+X", [0, 0, -1])])
def test_up_axis_sets_the_default_direction_and_view_up(up, direction):
    cam = build_camera(CameraSettings(up=up), CUBE, 64, 64)
    offset = cam.position - cam.focal_point
    np.testing.assert_allclose(offset / np.linalg.norm(offset), direction, atol=1e-12)
    axis = {"+X": [1, 0, 0], "+Y": [0, 1, 0], "-Y": [0, -1, 0], "+Z": [0, 0, 1]}[up]
    np.testing.assert_allclose(cam.up, axis, atol=1e-12)


def test_projection_maps_the_focal_point_to_the_image_centre_and_depth_along_the_axis():
    cam = build_camera(CameraSettings(position=(0, 0, 10), focal_point=(0, 0, 0),
                                      view_angle=90), CUBE, 200, 100)
    hom = cam.project(np.array([[0.0, 0.0, 0.0], [1.0, 0.5, 8.0]]))
    screen = hom[:, :2] / hom[:, 2:3]
    np.testing.assert_allclose(screen[0], [100, 50])
    # focal length: 50 px per unit of x/d at 90 degrees over 100 pixels
    np.testing.assert_allclose(screen[1], [100 + 50 * 1 / 2, 50 - 50 * 0.5 / 2])
    np.testing.assert_allclose(hom[:, 3], [10, 2])


@pytest.mark.parametrize("orthographic", [False, True])
def test_unproject_inverts_project(orthographic):
    """The surface point unprojected from a pixel centre and a depth projects back onto that
    pixel centre at that depth; V is unit and points back along the ray."""
    cam = build_camera(CameraSettings(azimuth=30, elevation=20, orthographic=orthographic),
                       CUBE, 80, 60)
    rng = np.random.default_rng(0)
    pixel = rng.integers(0, 80 * 60, 50)
    depth = rng.uniform(2.0, 9.0, 50).astype(np.float32)
    points, to_viewer = cam.unproject(pixel, depth)
    hom = cam.project(points.T)
    np.testing.assert_allclose(hom[:, 0] / hom[:, 2], pixel % 80 + 0.5, atol=1e-3)
    np.testing.assert_allclose(hom[:, 1] / hom[:, 2], pixel // 80 + 0.5, atol=1e-3)
    np.testing.assert_allclose(hom[:, 3], depth, rtol=1e-5)
    view = to_viewer.reshape(3, -1)
    np.testing.assert_allclose(np.linalg.norm(view, axis=0), 1.0, rtol=1e-6)
    if not orthographic:
        towards_eye = cam.position[:, None] - points
        towards_eye /= np.linalg.norm(towards_eye, axis=0)
        np.testing.assert_allclose(view, towards_eye, atol=1e-5)


def test_default_key_light_comes_from_the_upper_left_in_front():
    cam = build_camera(CameraSettings(azimuth=70, elevation=10), CUBE, 64, 48)
    key = cam.key_light_direction()
    np.testing.assert_allclose(np.linalg.norm(key), 1.0)
    np.testing.assert_allclose([key @ cam.right, key @ cam.up, key @ -cam.forward],
                               np.array([-1.0, 1.0, 1.0]) / np.sqrt(3.0))


def test_near_plane_is_in_front_of_the_scene_or_small_inside_it():
    outside = build_camera(CameraSettings(), CUBE, 64, 64)
    depth = (CUBE - outside.position) @ outside.forward
    assert 0 < outside.near < depth.min()
    inside = build_camera(CameraSettings(position=(0, 0, 0), focal_point=(0, 0, -1)),
                          CUBE, 64, 64)
    assert 0 < inside.near < 0.01


@pytest.mark.parametrize("settings, message", [
    (CameraSettings(position=(1, 2, 3), focal_point=(1, 2, 3)), "equals the focal point"),
    (CameraSettings(view_up=(0, 0, 1)), "parallel"),
    (CameraSettings(view_up=(0, 0, 0)), "zero length"),
])
def test_impossible_cameras_are_input_errors(settings, message):
    with pytest.raises(InputError, match=message):
        build_camera(settings, CUBE, 64, 64)


@pytest.mark.parametrize("orthographic", [False, True])
def test_exr_matrices_follow_openexr_conventions(orthographic):
    """worldToCamera: left-handed, +z forward; worldToNDC: (0, 0) top-left, (1, 1)
    bottom-right, matching the pixel positions of ``project``."""
    cam = build_camera(CameraSettings(azimuth=40, elevation=25, orthographic=orthographic),
                       CUBE, 160, 90)
    points = np.random.default_rng(1).uniform(-1, 1, (20, 3))
    homogeneous = np.column_stack([points, np.ones(20)])
    camera_space = homogeneous @ cam.exr_world_to_camera.T
    depth = (points - cam.position) @ cam.forward
    np.testing.assert_allclose(camera_space[:, 2], depth)
    np.testing.assert_allclose(camera_space[:, 0], (points - cam.position) @ cam.right)
    ndc = homogeneous @ cam.exr_world_to_ndc.T
    hom = cam.project(points)
    np.testing.assert_allclose(ndc[:, 0] / ndc[:, 3], hom[:, 0] / hom[:, 2] / 160)
    np.testing.assert_allclose(ndc[:, 1] / ndc[:, 3], hom[:, 1] / hom[:, 2] / 90)


@pytest.mark.parametrize("normal, expected", [
    ((0, 1, 0), (0, 1, 1)),  # a floor, seen edge-on from +Z: from above instead
    ((1, 0, 0), (1, 0, 1)),  # a wall facing +X: from its side
    ((0, 0, 1), (0, 0, 1)),  # facing the default camera already: unchanged
])
def test_flat_scenes_are_not_seen_edge_on(normal, expected):
    rng = np.random.default_rng(1)
    n = np.array(normal, dtype=float)
    basis = np.linalg.svd(n[None])[2][1:]  # two directions in the plane
    points = rng.uniform(-1, 1, (50, 2)) @ basis + 5.0
    camera = build_camera(CameraSettings(), points, 64, 48)
    direction = (camera.position - camera.focal_point) / np.linalg.norm(
        camera.position - camera.focal_point)
    np.testing.assert_allclose(direction, np.array(expected) / np.linalg.norm(expected),
                               atol=1e-9)
    assert abs(camera.up @ camera.forward) < 1e-12


def test_a_line_or_a_thick_scene_keeps_the_default_direction():
    line = np.array([[0.0, 0, 0], [1, 0, 0], [2, 0, 0]])
    box = np.random.default_rng(2).uniform(-1, 1, (40, 3)) * [1, 0.01, 1]  # 1% thick
    for points in (line, box):
        camera = build_camera(CameraSettings(), points, 64, 48)
        np.testing.assert_allclose(camera.forward, [0, 0, -1], atol=1e-12)


def test_an_explicit_elevation_on_a_flat_scene_is_not_tilted_again():
    floor = np.random.default_rng(3).uniform(-1, 1, (30, 3)) * [1, 0, 1]
    camera = build_camera(CameraSettings(elevation=45.0), floor, 64, 48)
    np.testing.assert_allclose(camera.forward, [0, -np.sqrt(0.5), -np.sqrt(0.5)], atol=1e-9)


@pytest.mark.parametrize("direction", [(1.0, 0.0, 0.0), (-1.0, -1.0, -1.0), (0.0, -3.0, 0.5),
                                       (0.2, 0.1, -7.0)])
def test_a_direction_looks_along_it_from_the_framing_distance(direction):
    """f3d's --camera-direction: the camera looks along the direction at the focal point,
    from the distance at which the bounding sphere fits (the default camera's)."""
    cam = build_camera(CameraSettings(direction=direction), CUBE + [1.0, 2.0, 3.0], 400, 300)
    unit = np.array(direction) / np.linalg.norm(direction)
    np.testing.assert_allclose(cam.forward, unit, atol=1e-12)
    np.testing.assert_allclose(cam.focal_point, [1.0, 2.0, 3.0])
    default = build_camera(CameraSettings(), CUBE + [1.0, 2.0, 3.0], 400, 300)
    np.testing.assert_allclose(np.linalg.norm(cam.position - cam.focal_point),
                               np.linalg.norm(default.position - default.focal_point))


def test_the_default_direction_given_is_the_default_camera():
    given = build_camera(CameraSettings(direction=(0.0, 0.0, -1.0)), CUBE, 64, 48)
    default = build_camera(CameraSettings(), CUBE, 64, 48)
    np.testing.assert_array_equal(given.position, default.position)
    np.testing.assert_array_equal(given.forward, default.forward)


@pytest.mark.parametrize("orthographic", [False, True])
@pytest.mark.parametrize("zoom", [0.5, 2.0, 8.0])
def test_zoom_divides_the_field_of_view_and_keeps_the_camera_in_place(orthographic, zoom):
    """f3d's --camera-zoom-factor (VTK's Zoom): the view angle, or the orthographic height,
    divided by the factor once the scene is framed; the position stays."""
    plain = build_camera(CameraSettings(orthographic=orthographic), CUBE, 64, 48)
    zoomed = build_camera(CameraSettings(orthographic=orthographic, zoom=zoom), CUBE, 64, 48)
    np.testing.assert_array_equal(zoomed.position, plain.position)
    if orthographic:
        np.testing.assert_allclose(zoomed.ortho_height * zoom, plain.ortho_height)
    else:
        np.testing.assert_allclose(zoomed.view_angle * zoom, plain.view_angle)
    # the projected size of the cube grows by the factor (orthographic) or by the ratio of
    # the half-angles' tangents (perspective)
    spread = [np.ptp(c.project(CUBE)[:, 0] / c.project(CUBE)[:, 2]) for c in (plain, zoomed)]
    expected = zoom if orthographic else (np.tan(np.radians(plain.view_angle / 2))
                                          / np.tan(np.radians(zoomed.view_angle / 2)))
    np.testing.assert_allclose(spread[1] / spread[0], expected, rtol=1e-9)
