"""Rasterizer: exact watertight coverage, the top-left rule, depth test, barycentrics."""

import numpy as np
import pytest
from conftest import examples
from hypothesis import given, settings
from hypothesis import strategies as st

from polyshade_cli.pipeline.clip import clip_triangles
from polyshade_cli.pipeline.raster.coverage import iter_fragments
from polyshade_cli.pipeline.raster.fragments import rasterize
from polyshade_cli.pipeline.raster.setup import setup_triangles


def screen_triangles(points: np.ndarray, faces: np.ndarray, width: int, height: int,
                     depth: np.ndarray | None = None):
    """Triangles given directly in screen space (orthographic: W = 1)."""
    z = np.ones(len(points)) if depth is None else depth
    hom = np.column_stack([points[:, 0], points[:, 1], np.ones(len(points)), z])
    return clip_triangles(hom, np.asarray(faces), width, height, near=0.0)


def write_counts(points, faces, width, height) -> np.ndarray:
    """How many fragments each pixel receives, (H * W,)."""
    setup = setup_triangles(screen_triangles(points, faces, width, height), cull_back=False,
                            perspective=False, width=width, height=height)
    pix = [p for p, _, _ in iter_fragments(setup, width, height)]
    pix = np.concatenate(pix) if pix else np.zeros(0, dtype=np.int64)
    return np.bincount(pix, minlength=width * height)


def grid_mesh(nx: int, ny: int, x0: float, y0: float, x1: float, y1: float,
              jitter: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """A (nx+1) x (ny+1) vertex grid over [x0, x1] x [y0, y1], interior vertices moved by
    ``jitter`` (same shape as the interior), each cell split along a random-ish diagonal."""
    gx, gy = np.meshgrid(np.linspace(x0, x1, nx + 1), np.linspace(y0, y1, ny + 1))
    pts = np.stack([gx, gy], axis=-1)
    pts[1:-1, 1:-1] += jitter
    faces = []
    for j in range(ny):
        for i in range(nx):
            a = j * (nx + 1) + i
            b, c, d = a + 1, a + nx + 1, a + nx + 2
            faces += [[a, c, b], [b, c, d]] if (i + j) % 2 else [[a, c, d], [a, d, b]]
    return pts.reshape(-1, 2), np.array(faces)


@settings(max_examples=examples(60), deadline=None)
@given(nx=st.integers(1, 7), ny=st.integers(1, 7), seed=st.integers(0, 2**31 - 1),
       snap=st.booleans())
def test_grid_covers_every_pixel_exactly_once(nx, ny, seed, snap):
    """A grid that covers the whole image writes every pixel once: none missed, none twice,
    also with vertices exactly on pixel centres and edges through pixel centres."""
    rng = np.random.default_rng(seed)
    w, h = 23, 17
    jitter = rng.uniform(-0.3, 0.3, (ny - 1, nx - 1, 2)) * [w / nx, h / ny]
    pts, faces = grid_mesh(nx, ny, -3.0, -2.0, w + 3.0, h + 2.0, jitter)
    if snap:  # vertices on half-pixels: many pixel centres lie exactly on edges
        pts = np.round(pts * 2.0) / 2.0
    counts = write_counts(pts, faces, w, h)
    assert counts.min() == 1 and counts.max() == 1


@settings(max_examples=examples(60), deadline=None)
@given(n=st.integers(3, 40), seed=st.integers(0, 2**31 - 1), on_centre=st.booleans())
def test_triangle_fan_inside_image_has_no_overdraw(n, seed, on_centre):
    """A closed fan around a centre vertex writes each pixel inside its outline exactly once
    and nothing outside it; the centre may sit exactly on a pixel centre."""
    rng = np.random.default_rng(seed)
    centre = np.array([20.5, 15.5]) if on_centre else rng.uniform(12, 28, 2)
    angles = np.sort(rng.uniform(0, 2 * np.pi, n))
    angles = np.unique(np.round(angles, 3))
    if len(angles) < 3 or np.diff(np.append(angles, angles[0] + 2 * np.pi)).max() >= np.pi:
        return  # not a star-shaped closed fan
    radius = rng.uniform(3, 12, len(angles))
    rim = centre + np.stack([np.cos(angles), np.sin(angles)], axis=1) * radius[:, None]
    # on the fixed-point grid already, so the geometry tested below is exactly what is drawn
    pts = np.round(np.vstack([centre, rim]) * 256) / 256
    rim = pts[1:]
    m = len(angles)
    faces = np.array([[0, 1 + k, 1 + (k + 1) % m] for k in range(m)])
    counts = write_counts(pts, faces, 41, 31)
    assert counts.max() == 1
    # every pixel centre strictly inside the fan polygon is written
    ys, xs = np.mgrid[0:31, 0:41] + 0.5
    p = np.stack([xs.ravel(), ys.ravel()], axis=1)
    inside = np.ones(len(p), dtype=bool)
    for k in range(m):
        a, b = rim[k], rim[(k + 1) % m]
        cross = (b[0] - a[0]) * (p[:, 1] - a[1]) - (b[1] - a[1]) * (p[:, 0] - a[0])
        inside &= cross > 0
    assert counts[inside].min(initial=1) == 1


def test_top_left_rule_on_shared_axis_aligned_edges():
    """Two triangles forming a square with its edges through pixel centres: the square's top
    and left rows of pixel centres are drawn, bottom and right are not."""
    pts = np.array([[2.5, 2.5], [6.5, 2.5], [6.5, 5.5], [2.5, 5.5]])
    faces = np.array([[0, 3, 1], [1, 3, 2]])
    counts = write_counts(pts, faces, 10, 8).reshape(8, 10)
    expected = np.zeros((8, 10), dtype=int)
    expected[2:5, 2:6] = 1  # rows y = 2.5..4.5, columns x = 2.5..5.5
    np.testing.assert_array_equal(counts, expected)


def test_nearest_fragment_wins_and_ties_go_to_the_lower_index():
    pts = np.array([[0.0, 0.0], [8.0, 0.0], [0.0, 8.0]] * 3)
    faces = np.array([[0, 2, 1], [3, 5, 4], [6, 8, 7]])
    depth = np.array([5.0] * 3 + [2.0] * 3 + [2.0] * 3)
    tris = screen_triangles(pts, faces, 8, 8, depth)
    frags, _ = rasterize(tris, 8, 8, perspective=False, cull_back=False)
    # centres (i + 0.5, j + 0.5) with i + j <= 6; those on the hypotenuse (a bottom-right
    # edge) are not drawn
    assert len(frags.pixel) == 28
    assert set(frags.face.tolist()) == {1}
    np.testing.assert_allclose(frags.depth, 2.0)


def test_perspective_depth_test_prefers_the_nearer_surface():
    """Under a perspective camera the depth key is 1 / depth: nearer still wins, and the
    visible depth is recovered exactly from the key."""
    pts = np.array([[0.0, 0.0], [8.0, 0.0], [0.0, 8.0]] * 2)
    faces = np.array([[0, 2, 1], [3, 5, 4]])
    w = np.array([7.0] * 3 + [3.0] * 3)  # screen-space points of depth 7, then 3
    hom = np.column_stack([pts[:, 0] * w, pts[:, 1] * w, w, w])
    tris = clip_triangles(hom, faces, 8, 8, near=0.1)
    frags, _ = rasterize(tris, 8, 8, perspective=True)
    assert set(frags.face.tolist()) == {1}
    np.testing.assert_allclose(frags.depth, 3.0, rtol=1e-6)
    far_first = clip_triangles(hom, faces[::-1], 8, 8, near=0.1)
    frags, _ = rasterize(far_first, 8, 8, perspective=True)
    assert set(frags.face.tolist()) == {0}  # face 0 of this list is the near one


def test_barycentrics_reproduce_the_pixel_centre():
    pts = np.array([[1.2, 0.7], [30.4, 5.1], [9.9, 22.6]])
    tris = screen_triangles(pts, [[0, 1, 2]], 32, 24)
    frags, _ = rasterize(tris, 32, 24, perspective=False, cull_back=False)
    centre = np.stack([frags.pixel % 32 + 0.5, frags.pixel // 32 + 0.5], axis=1)
    snapped = np.round(pts * 256) / 256
    np.testing.assert_allclose(frags.bary_screen.T @ snapped, centre, atol=1e-4)
    np.testing.assert_allclose(frags.bary_screen.sum(axis=0), 1.0, atol=1e-6)
    assert (frags.bary_screen >= -1e-6).all()


def test_winding_sets_front_and_culling_drops_back_faces():
    """Counter-clockwise in a y-up view (clockwise in y-down pixels) is front-facing."""
    pts = np.array([[1.0, 1.0], [1.0, 9.0], [9.0, 1.0]])  # y-down: down, then right
    front = screen_triangles(pts, [[0, 1, 2]], 10, 10)
    back = screen_triangles(pts, [[0, 2, 1]], 10, 10)
    f, _ = rasterize(front, 10, 10, perspective=False, cull_back=True)
    b, setup = rasterize(back, 10, 10, perspective=False, cull_back=True)
    assert len(f.pixel) > 0 and f.front.all()
    assert len(b.pixel) == 0 and setup.n_culled == 1
    b2, _ = rasterize(back, 10, 10, perspective=False, cull_back=False)
    assert len(b2.pixel) == len(f.pixel) and not b2.front.any()


def test_degenerate_triangles_are_counted_and_draw_nothing():
    pts = np.array([[1.0, 1.0], [5.0, 5.0], [9.0, 9.0], [3.0, 3.0]])
    tris = screen_triangles(pts, [[0, 1, 2], [0, 3, 3]], 10, 10)
    frags, setup = rasterize(tris, 10, 10, perspective=False, cull_back=False)
    assert setup.n_degenerate == 2 and len(frags.pixel) == 0


def test_large_triangle_is_tiled_without_gaps():
    """A triangle much larger than a tile covers exactly the pixel centres inside it."""
    pts = np.array([[-40.0, -30.0], [-40.0, 700.0], [500.0, -30.0]])
    counts = write_counts(pts, [[0, 1, 2]], 300, 200).reshape(200, 300)
    ys, xs = np.mgrid[0:200, 0:300] + 0.5
    inside = (xs + 40) / 540 + (ys + 30) / 730 < 1.0
    np.testing.assert_array_equal(counts, inside.astype(int))


@settings(max_examples=examples(25), deadline=None)
@given(seed=st.integers(0, 2**31 - 1), threads=st.integers(2, 5))
def test_threads_do_not_change_the_visibility_buffer(seed, threads):
    """Random overlapping triangles of every size, resolved by one thread and by several:
    the same keys, so the same image, whatever the scheduling."""
    from polyshade_cli.pipeline.raster.visibility import resolve_visibility

    rng = np.random.default_rng(seed)
    n = 300
    centres = rng.uniform(-20, 220, (n, 1, 2))
    sizes = 10.0 ** rng.uniform(-0.5, 2.3, (n, 1, 1))
    points = (centres + sizes * rng.normal(size=(n, 3, 2))).reshape(-1, 2)
    faces = np.arange(n * 3).reshape(n, 3)
    tris = screen_triangles(points, faces, 200, 150, depth=rng.uniform(1, 10, n * 3))
    setup = setup_triangles(tris, cull_back=False, perspective=False, width=200, height=150)
    one = resolve_visibility(setup, 200, 150, threads=1)
    assert (one != np.iinfo(np.uint64).max).sum() > 1000
    np.testing.assert_array_equal(one, resolve_visibility(setup, 200, 150, threads=threads))


@settings(max_examples=examples(40), deadline=None)
@given(seed=st.integers(0, 2**31 - 1))
def test_row_spans_of_big_triangles_equal_the_edge_function_test(seed):
    """Big triangles (fat ones, slivers, corners far off screen) are rasterized by row spans;
    their fragments must be exactly the pixel centres a brute-force integer edge test with the
    top-left rule accepts."""
    from polyshade_cli.pipeline.raster.setup import HALF, SUBPIXEL

    rng = np.random.default_rng(seed)
    n, width, height = 12, 120, 90
    a = rng.uniform(-60, 180, (n, 2))
    b = a + rng.normal(scale=80, size=(n, 2))
    c = a + (b - a) * rng.uniform(0, 1, (n, 1)) + rng.normal(scale=rng.choice([0.3, 40]),
                                                             size=(n, 2))
    points = np.stack([a, b, c], axis=1).reshape(-1, 2)
    points = np.where(rng.random((3 * n, 1)) < 0.2, np.round(points) + 0.5, points)
    setup = setup_triangles(screen_triangles(points, np.arange(3 * n).reshape(n, 3), width,
                                             height), cull_back=False, perspective=False,
                            width=width, height=height)
    got = set()
    for pixel, tri, _ in iter_fragments(setup, width, height):
        got |= set(zip(pixel.tolist(), tri.tolist(), strict=True))
    expected = set()
    ys, xs = np.mgrid[0:height, 0:width]
    cx, cy = xs.ravel() * SUBPIXEL + HALF, ys.ravel() * SUBPIXEL + HALF
    edges = setup.edges(setup.drawn)
    for k, r in enumerate(setup.drawn.tolist()):
        e = (edges.dx[:, k] * (cy[:, None] - edges.ay[:, k])
             - edges.dy[:, k] * (cx[:, None] - edges.ax[:, k]))
        inside = np.flatnonzero((e + edges.bias[:, k] >= 0).all(axis=1))
        expected |= {(int(p), r) for p in inside}
    assert got == expected


@settings(max_examples=examples(25), deadline=None)
@given(seed=st.integers(0, 2**31 - 1), perspective=st.booleans())
def test_occlusion_culling_of_back_faces_changes_nothing(seed, perspective):
    """Back faces are skipped where the front faces already resolved hide them; the visibility
    buffer must be exactly the one without that shortcut: random overlapping soups of both
    windings (orthographic), and spheres seen from outside and from inside (perspective)."""
    from polyshade_cli import shapes
    from polyshade_cli.pipeline.camera import build_camera
    from polyshade_cli.pipeline.raster.visibility import resolve_visibility
    from polyshade_cli.scene.model import CameraSettings

    rng = np.random.default_rng(seed)
    if perspective:
        v, f, _ = shapes.icosphere(3)
        v = v * rng.uniform(0.5, 2.0, 3)
        inside = rng.random() < 0.5
        eye = rng.normal(size=3) * (0.1 if inside else 1.0)
        if not inside:
            eye *= 4.0 / np.linalg.norm(eye)
        camera = build_camera(CameraSettings(position=tuple(eye), focal_point=(0.0, 0.0, 0.0),
                                             view_angle=rng.uniform(30, 100)), v, 160, 120)
        tris = clip_triangles(camera.project(v), f, 160, 120, camera.near)
        width, height = 160, 120
    else:
        n, width, height = 300, 200, 150
        centres = rng.uniform(-20, 220, (n, 1, 2))
        points = (centres + 10.0 ** rng.uniform(-0.5, 1.8, (n, 1, 1))
                  * rng.normal(size=(n, 3, 2))).reshape(-1, 2)
        tris = screen_triangles(points, np.arange(3 * n).reshape(n, 3), width, height,
                                depth=rng.uniform(1, 10, 3 * n))
    setup = setup_triangles(tris, cull_back=False, perspective=perspective, width=width,
                            height=height)
    np.testing.assert_array_equal(resolve_visibility(setup, width, height, occlusion=True),
                                  resolve_visibility(setup, width, height, occlusion=False))


@settings(max_examples=examples(40), deadline=None)
@given(seed=st.integers(0, 2**31 - 1), perspective=st.booleans(),
       on_centres=st.booleans())
def test_tiny_triangle_path_equals_the_tiles(seed, perspective, on_centres):
    """Triangles whose box holds at most 2 x 2 pixel centres test those centres alone
    (``_cover_tiny``); the visibility buffer, depth keys and winning triangles included,
    must be exactly the one of the tile path: dense meshes (a finely tessellated sphere, in
    perspective, seen from outside and from inside) and soups of sub-pixel to 3-pixel
    triangles of both windings (orthographic), with corners on pixel centres and edges
    through them."""
    from polyshade_cli import shapes
    from polyshade_cli.pipeline.camera import build_camera
    from polyshade_cli.pipeline.raster import coverage
    from polyshade_cli.pipeline.raster.visibility import EMPTY_KEY, resolve_visibility
    from polyshade_cli.scene.model import CameraSettings

    rng = np.random.default_rng(seed)
    if perspective:
        v, f, _ = shapes.icosphere(6)
        eye = rng.normal(size=3)
        eye *= rng.choice([0.5, 3.0]) / np.linalg.norm(eye)
        width, height = int(rng.integers(40, 120)), int(rng.integers(40, 120))
        camera = build_camera(CameraSettings(position=tuple(eye), focal_point=(0.0, 0.0, 0.0)),
                              v, width, height)
        tris = clip_triangles(camera.project(v), f, width, height, camera.near)
    else:
        n, width, height = 2000, 60, 40
        centres = rng.uniform(-2, 62, (n, 1, 2))
        points = (centres + rng.uniform(0.2, 1.5, (n, 1, 1))
                  * rng.normal(size=(n, 3, 2))).reshape(-1, 2)
        if on_centres:
            points = np.round(points * 2.0) / 2.0
        tris = screen_triangles(points, np.arange(3 * n).reshape(n, 3), width, height,
                                depth=rng.uniform(1, 10, 3 * n))
    setup = setup_triangles(tris, cull_back=False, perspective=perspective, width=width,
                            height=height)
    x0, y0, x1, y1 = setup.boxes_of(setup.drawn)
    assert ((x1 - x0 < 2) & (y1 - y0 < 2)).sum() > 50  # the tiny path is taken
    tiny = resolve_visibility(setup, width, height)
    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(coverage, "TINY", 0)
        tiles = resolve_visibility(setup, width, height)
    assert (tiles != EMPTY_KEY).sum() > 100
    np.testing.assert_array_equal(tiny, tiles)
