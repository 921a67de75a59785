"""Adversarial geometry: watertight coverage and finite output whatever the mesh and camera.

Random closed meshes (ellipsoids, star-shaped blobs, tori, boxes up to 1e4 wide, scaled by
1e-6 to 1e3, some faces split into triangles down to ~1e-9 of their size) are looked at by
random cameras: from inside, from up to 1e4 radii away, from a hair's breadth off a face
(triangles crossing the near plane and lying wholly behind the camera; looking square at
the face puts its corners up to ~1e9 pixels off screen), with fields of view from 1 to 170
degrees, orthographic or perspective, images of 1 x 1 to 32 x 24 pixels, and optionally
with the whole scene and the camera moved 1e7 away from the origin.

The coverage test compares the rasterizer's per-pixel counts of front and back fragments
with an independent reference: the crossings of each pixel's viewing ray (beyond the near
plane) with the mesh, by float64 ray-triangle tests in the camera's frame. A pixel is
compared where its centre lies farther from every (near-clipped, projected) triangle
outline than snapping the corners to 1/256 pixel can move them, which is nearly every
pixel; identities that hold for any closed mesh are checked on every pixel.

The tests at the end pin down product bugs these tests found (since fixed).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest
from conftest import examples
from hypothesis import assume, example, given, settings
from hypothesis import strategies as st

from polyshade_cli import shapes
from polyshade_cli.errors import InputError
from polyshade_cli.io.meshdata import MeshData
from polyshade_cli.library.compose import render_scene
from polyshade_cli.pipeline.camera import Camera, build_camera
from polyshade_cli.pipeline.clip import ScreenTriangles, clip_triangles
from polyshade_cli.pipeline.raster.coverage import iter_fragments
from polyshade_cli.pipeline.raster.fragments import Fragments, rasterize
from polyshade_cli.pipeline.raster.setup import setup_triangles
from polyshade_cli.pipeline.raster.visibility import resolve_visibility
from polyshade_cli.scene.model import (
    CameraSettings,
    Light,
    Material,
    RenderSettings,
    Scene,
    SceneObject,
)
from polyshade_cli.shading import METHODS

HUGE_OFFSET = np.array([1e7, -1e7, 1e7])  # the "huge world coordinates" translation


# --------------------------------------------------------------------------- closed meshes


@dataclass(frozen=True)
class ClosedMesh:
    """A closed, consistently wound (outward), embedded triangle mesh.

    ``interior`` is a point well inside it; ``convex`` tells whether it bounds a convex solid
    (a ray then crosses it at most twice)."""

    vertices: np.ndarray  # (V, 3) float64
    faces: np.ndarray  # (F, 3) int64
    convex: bool
    interior: np.ndarray  # (3,)

    @property
    def centre(self) -> np.ndarray:
        return 0.5 * (self.vertices.min(axis=0) + self.vertices.max(axis=0))

    @property
    def radius(self) -> float:
        return float(np.linalg.norm(self.vertices - self.centre, axis=1).max())


def random_rotation(rng: np.random.Generator) -> np.ndarray:
    q, r = np.linalg.qr(rng.normal(size=(3, 3)))
    q = q * np.sign(np.diag(r))
    return q if np.linalg.det(q) > 0 else -q


def in_ball(rng: np.random.Generator, radius: float) -> np.ndarray:
    p = rng.normal(size=3)
    return p / np.linalg.norm(p) * radius * rng.uniform() ** (1 / 3)


def triangulated_box(dims: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    v, quads = shapes.cube(1.0)
    return v * dims, np.concatenate([quads[:, [0, 1, 2]], quads[:, [0, 2, 3]]])


def make_mesh(shape: str, rng: np.random.Generator) -> ClosedMesh:
    if shape == "ellipsoid":
        v, f, _ = shapes.icosphere(int(rng.integers(1, 3)))
        s = rng.uniform(0.3, 3.0, 3)
        v, convex, interior = v * s, True, s * in_ball(rng, 0.5)
    elif shape == "star":  # radially displaced sphere: non-convex, still embedded
        v, f, _ = shapes.icosphere(2)
        v = v * rng.uniform(0.6, 1.4, (len(v), 1))
        convex, interior = False, in_ball(rng, 0.3)
    elif shape == "torus":
        n_major, n_minor = int(rng.integers(8, 17)), int(rng.integers(5, 9))
        minor = rng.uniform(0.2, 0.5)
        v, f, _ = shapes.torus(1.0, minor, n_major, n_minor)
        u = 2 * np.pi * rng.integers(n_major) / n_major  # a ring of vertices: exact there
        radial = np.array([np.cos(u), 0.0, np.sin(u)])
        a, b = rng.uniform(-0.3, 0.3, 2) * minor
        convex, interior = False, radial * (1.0 + a) + np.array([0.0, b, 0.0])
    else:  # a box of any proportions, up to 1e4 wide
        dims = 10.0 ** rng.uniform(-1, 4, 3)
        v, f = triangulated_box(dims)
        convex, interior = True, dims * rng.uniform(-0.4, 0.4, 3)
    rot, shift = random_rotation(rng), rng.normal(size=3)
    return ClosedMesh(vertices=v @ rot.T + shift, faces=np.asarray(f, dtype=np.int64),
                      convex=convex, interior=rot @ interior + shift)


def split_faces(mesh: ClosedMesh, rng: np.random.Generator, count: int,
                smallest: float = 1e-9) -> ClosedMesh:
    """Split random faces into tiny and sliver triangles without changing the surface: a
    face at a point a relative ``smallest``..1e-2 from a corner (1 -> 3), or an edge and its
    two faces at a point that close to an end (2 -> 4). The mesh stays closed and convex if
    it was."""
    v, f = list(mesh.vertices), [list(t) for t in mesh.faces]
    for _ in range(count):
        k = int(rng.integers(len(f)))
        eps = 10.0 ** rng.uniform(np.log10(smallest), -2)
        a, b, c = f[k]
        if rng.random() < 0.5:
            w = np.full(3, eps / 2)
            w[int(rng.integers(3))] = 1.0 - eps
            v.append(w @ np.array([v[a], v[b], v[c]]))
            p = len(v) - 1
            f[k:k + 1] = [[a, b, p], [b, c, p], [c, a, p]]
        else:
            j = int(rng.integers(3))
            a, b, c = f[k][j], f[k][(j + 1) % 3], f[k][(j + 2) % 3]
            other = next(i for i, t in enumerate(f)
                         if any(t[m] == b and t[(m + 1) % 3] == a for m in range(3)))
            m = next(m for m in range(3) if f[other][m] == b)
            d = f[other][(m + 2) % 3]
            v.append(v[a] + eps * (v[b] - v[a]))
            p = len(v) - 1
            f[k] = [a, p, c]
            f.append([p, b, c])
            f[other] = [b, p, d]
            f.append([p, a, d])
    return ClosedMesh(vertices=np.array(v), faces=np.array(f, dtype=np.int64),
                      convex=mesh.convex, interior=mesh.interior)


def point_triangle_distance(p: np.ndarray, tri: np.ndarray) -> np.ndarray:
    """Distances (F,) from point ``p`` (3,) to triangles ``tri`` (F, 3, 3)."""
    a, b, c = tri[:, 0], tri[:, 1], tri[:, 2]
    n = np.cross(b - a, c - a)
    nn = np.maximum((n * n).sum(axis=1), 1e-300)
    plane = ((p - a) * n).sum(axis=1) / np.sqrt(nn)
    q = p - (plane / np.sqrt(nn))[:, None] * n  # projection onto the plane
    inside = np.ones(len(tri), dtype=bool)
    for u, w in ((a, b), (b, c), (c, a)):
        inside &= (np.cross(w - u, q - u) * n).sum(axis=1) >= 0
    best = np.where(inside, np.abs(plane), np.inf)
    for u, w in ((a, b), (b, c), (c, a)):
        e = w - u
        t = np.clip(((p - u) * e).sum(axis=1) / np.maximum((e * e).sum(axis=1), 1e-300), 0, 1)
        best = np.minimum(best, np.linalg.norm(p - (u + t[:, None] * e), axis=1))
    return best


def winding_number(p: np.ndarray, tri: np.ndarray) -> float:
    """The generalized winding number of a closed mesh about point ``p`` (solid angles)."""
    r = tri - p
    length = np.linalg.norm(r, axis=2)
    a, b, c = r[:, 0], r[:, 1], r[:, 2]
    det = (a * np.cross(b, c)).sum(axis=1)
    la, lb, lc = length.T
    den = (la * lb * lc + (a * b).sum(axis=1) * lc + (b * c).sum(axis=1) * la
           + (c * a).sum(axis=1) * lb)
    return float(2.0 * np.arctan2(det, den).sum() / (4.0 * np.pi))


# ------------------------------------------------------------------------------- cameras


def unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v)


def camera_position(mesh: ClosedMesh, mode: str, rng: np.random.Generator,
                    closeness: float) -> tuple[np.ndarray, np.ndarray | None]:
    """Inside the mesh; outside at ``closeness`` (1..1e4) bounding radii from its centre;
    or a relative ``closeness`` (1e-7..1e-1) off a random point of a face (chosen by area),
    on either side. Returns the position and, near a face, a direction facing it."""
    if mode == "inside":
        return mesh.interior, None
    if mode == "outside":
        return mesh.centre + unit(rng.normal(size=3)) * mesh.radius * closeness, None
    tri = mesh.vertices[mesh.faces]
    area = np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1)
    a, b, c = tri[rng.choice(len(tri), p=area / area.sum())]  # not a split's sliver
    w = rng.dirichlet(np.ones(3))
    normal = unit(np.cross(b - a, c - a))
    side = 1.0 if rng.random() < 0.5 else -1.0
    # square at the face, tilted by less than the relative distance: the face's corners stay
    # ahead of the eye, at depths down to 1e-7 radii
    facing = unit(-side * normal + rng.uniform(0.0, 0.9) * closeness * unit(rng.normal(size=3)))
    return w @ np.array([a, b, c]) + side * normal * closeness * mesh.radius, facing


def camera_settings(mesh: ClosedMesh, position: np.ndarray, facing: np.ndarray | None,
                    rng: np.random.Generator, *, aim: str, angle: float, orthographic: bool,
                    focal_distance: float, offset: np.ndarray) -> CameraSettings:
    """A camera at ``position`` aimed at the mesh (roughly), anywhere, or at the face it is
    next to (``facing``): that face's corners are then up to ~1e9 pixels off screen. The
    focal point is ``focal_distance`` radii ahead, the view-up random; everything is moved
    by ``offset``."""
    if aim == "face" and facing is not None:
        direction = facing
    elif aim != "anywhere" and np.linalg.norm(mesh.centre - position) > 1e-3 * mesh.radius:
        direction = unit(mesh.centre + 0.3 * mesh.radius * rng.normal(size=3) - position)
    else:
        direction = unit(rng.normal(size=3))
    up = unit(rng.normal(size=3))
    if np.linalg.norm(np.cross(up, direction)) < 0.1:
        up = unit(np.cross(direction, unit(rng.normal(size=3))))
    return CameraSettings(
        position=tuple(position + offset),
        focal_point=tuple(position + offset + direction * focal_distance * mesh.radius),
        view_up=tuple(up), view_angle=angle, orthographic=orthographic)


SHAPES = ("ellipsoid", "star", "torus", "box")
MODES = ("inside", "outside", "surface")


@dataclass(frozen=True)
class Case:
    """The parameters of one adversarial scene (what hypothesis draws and prints).

    ``closeness`` in [0, 1] places the camera: outside, 1.05 to 1e4 bounding radii from the
    centre; near a face, 1e-7 to 1e-1 radii off it. ``focal`` is log10 of the focal
    point's distance in radii (it sets the framing radius, hence the near plane and the
    orthographic view's size); ``aim`` is "mesh", "anywhere" or "face" (square at the
    face the camera is next to). ``scale`` is log10 of the mesh's scale; ``splits`` faces
    are split into tiny triangles."""

    shape: str
    mode: str
    closeness: float
    angle: float
    orthographic: bool
    offset: bool
    scale: float
    splits: int
    focal: float
    aim: str
    width: int
    height: int
    seed: int

    def build(self) -> tuple[ClosedMesh, CameraSettings, np.ndarray]:
        """The mesh (un-offset), the camera settings and the offset of the world.

        Coordinates near 1e7 carry 2e-9 of rounding: with the offset the mesh is not
        scaled below 1 nor split finer than 1e-6 of a face, so that the rounding cannot
        fold it (the tests need it embedded)."""
        rng = np.random.default_rng(self.seed)
        scale = 10.0 ** (max(self.scale, 0.0) if self.offset else self.scale)
        mesh = make_mesh(self.shape, rng)
        mesh = ClosedMesh(mesh.vertices * scale, mesh.faces, mesh.convex,
                          mesh.interior * scale)
        mesh = split_faces(mesh, rng, self.splits, 1e-6 if self.offset else 1e-9)
        closeness = (10.0 ** (0.02 + 3.98 * self.closeness) if self.mode == "outside"
                     else 10.0 ** (-7 + 6 * self.closeness))
        position, facing = camera_position(mesh, self.mode, rng, closeness)
        offset = HUGE_OFFSET if self.offset else np.zeros(3)
        settings_ = camera_settings(mesh, position, facing, rng, aim=self.aim,
                                    angle=self.angle, orthographic=self.orthographic,
                                    focal_distance=10.0 ** self.focal, offset=offset)
        return mesh, settings_, offset

    def camera(self) -> tuple[ClosedMesh, Camera, np.ndarray]:
        mesh, settings_, offset = self.build()
        try:
            camera = build_camera(settings_, mesh.vertices + offset, self.width, self.height)
        except InputError:  # the view-up ended parallel to the view, or the like
            assume(False)
        return mesh, camera, offset


def case_strategy(modes: tuple[str, ...] = MODES, orthographic: bool | None = None,
                  max_angle: float = 170.0, focal: tuple[float, float] = (-2.0, 1.0),
                  max_size: tuple[int, int] = (32, 24)) -> st.SearchStrategy[Case]:
    return st.builds(
        Case, shape=st.sampled_from(SHAPES), mode=st.sampled_from(modes),
        closeness=st.floats(0.0, 1.0), angle=st.floats(1.0, max_angle),
        orthographic=st.booleans() if orthographic is None else st.just(orthographic),
        offset=st.booleans(), scale=st.floats(-6.0, 3.0), splits=st.integers(0, 12),
        focal=st.floats(*focal), aim=st.sampled_from(["mesh", "anywhere", "face"]),
        width=st.integers(1, max_size[0]), height=st.integers(1, max_size[1]),
        seed=st.integers(0, 2**32 - 1))


# ---------------------------------------------------------------------------- reference


@dataclass(frozen=True)
class View:
    """The mesh in the camera's frame, in float64, from the renderer's inputs: corner
    coordinates (F, 3, 3) along right, up and forward (the view depth) relative to the eye,
    and the pixel scale (pixels per unit of x / depth, or per world unit if orthographic)."""

    camera: Camera
    corners: np.ndarray
    scale: float
    rounding: float  # the projection's rounding error of world coordinates
    tolerance_px: float  # how far the renderer's corners may lie from ``screen`` ones

    @classmethod
    def of(cls, mesh: ClosedMesh, camera: Camera, offset: np.ndarray) -> View:
        tri = (mesh.vertices + offset)[mesh.faces]  # the world the renderer sees
        rel = tri - camera.position  # exact enough: both carry the offset
        basis = np.stack([camera.right, camera.up, camera.forward])
        corners = rel @ basis.T
        ortho = camera.orthographic
        scale = camera.height / camera.ortho_height if ortho else camera.focal_px
        # snapping to 1/256 pixel moves a corner by at most sqrt(2) / 512 pixel; the
        # projection's rounding of world coordinates of magnitude m adds ~8 eps m
        rounding = 8 * np.finfo(float).eps * (np.abs(tri).max() + np.abs(camera.position).max())
        rounding_px = rounding * scale / (1.0 if ortho else camera.near)
        return cls(camera, corners, scale, rounding, 0.004 + 4 * rounding_px)

    def screen(self, p: np.ndarray) -> np.ndarray:
        """Pixel positions (..., 2) (y down) of camera-frame points (..., 3) in front."""
        c = self.camera
        x, y = p[..., 0] * self.scale, p[..., 1] * self.scale
        if not c.orthographic:
            x, y = x / p[..., 2], y / p[..., 2]
        return np.stack([0.5 * c.width + x, 0.5 * c.height - y], axis=-1)

    def outline_segments(self) -> np.ndarray:
        """(M, 2, 2) screen segments of every triangle's outline after cutting away what lies
        nearer than the near plane: wherever a pixel's count of fragments can change."""
        near, v = self.camera.near, self.corners
        d = v[..., 2]
        ahead = d >= near
        nxt = np.roll(v, -1, axis=1)
        ahead_next = np.roll(ahead, -1, axis=1)
        crossing = ahead != ahead_next
        with np.errstate(divide="ignore", invalid="ignore"):
            t = np.where(crossing, (d - near) / (d - nxt[..., 2]), 0.0)
        cut = v + t[..., None] * (nxt - v)
        cut[..., 2] = near
        start = np.where(ahead[..., None], v, cut)
        end = np.where(ahead_next[..., None], nxt, cut)
        keep = ahead | ahead_next
        segments = [np.stack([start[keep], end[keep]], axis=1)]
        mixed = crossing.sum(axis=1) == 2
        pick = np.argsort(~crossing[mixed], axis=1, kind="stable")[:, :2]
        pair = np.take_along_axis(cut[mixed], pick[..., None], axis=1)
        segments.append(pair)
        return self.screen(np.concatenate(segments))

    def clearance(self) -> np.ndarray:
        """(H*W,) distance in pixels from each pixel centre to the nearest outline segment."""
        c = self.camera
        rows, cols = np.divmod(np.arange(c.width * c.height), c.width)
        p = np.stack([cols + 0.5, rows + 0.5], axis=1)
        seg = self.outline_segments()
        best = np.full(len(p), np.inf)
        if not len(seg):
            return best
        a, e = seg[:, 0], seg[:, 1] - seg[:, 0]
        ee = np.maximum((e * e).sum(axis=1), 1e-300)
        step = max(1, 200_000 // len(seg))
        for s in range(0, len(p), step):
            q = p[s:s + step, None] - a  # (n, M, 2)
            t = np.clip((q * e).sum(axis=2) / ee, 0.0, 1.0)
            r = q - t[..., None] * e
            best[s:s + step] = np.sqrt((r * r).sum(axis=2)).min(axis=1)
        return best

    def rays(self) -> tuple[np.ndarray, np.ndarray]:
        """The viewing rays of the pixel centres in the camera frame, origins and directions
        (H*W, 3), the directions scaled so that the ray parameter is the view depth."""
        c = self.camera
        rows, cols = np.divmod(np.arange(c.width * c.height), c.width)
        x = (cols + 0.5 - 0.5 * c.width) / self.scale
        y = (0.5 * c.height - rows - 0.5) / self.scale
        zero, one = np.zeros_like(x), np.ones_like(x)
        if c.orthographic:
            return np.stack([x, y, zero], axis=1), np.stack([zero, zero, one], axis=1)
        return np.stack([zero, zero, zero], axis=1), np.stack([x, y, one], axis=1)


def reference_crossings(origins: np.ndarray, directions: np.ndarray, tri: np.ndarray,
                        near: float) -> tuple[np.ndarray, ...]:
    """Crossings of rays (N, 3) with triangles (F, 3, 3) at a ray parameter (view depth) of
    at least ``near``, by the Moller-Trumbore test without divisions, component by
    component. Returns the numbers of front-facing and of back-facing crossings (N,), the
    nearest crossing's depth (N,) (+inf if none), triangle (N,) and facing (N,) and the
    second nearest depth (N,)."""
    a = tri[:, 0].T  # (3, F)
    e1, e2 = (tri[:, 1] - tri[:, 0]).T, (tri[:, 2] - tri[:, 0]).T
    n = len(origins)
    front, back, nearest_tri = (np.zeros(n, dtype=np.int64) for _ in range(3))
    nearest, second = np.full(n, np.inf), np.full(n, np.inf)
    nearest_front = np.zeros(n, dtype=bool)
    step = max(1, 250_000 // len(tri))
    for s in range(0, n, step):
        o = [origins[s:s + step, k, None] for k in range(3)]
        d = [directions[s:s + step, k, None] for k in range(3)]
        p = [d[1] * e2[2] - d[2] * e2[1], d[2] * e2[0] - d[0] * e2[2],
             d[0] * e2[1] - d[1] * e2[0]]  # d x e2
        det = e1[0] * p[0] + e1[1] * p[1] + e1[2] * p[2]
        sign = np.sign(det)
        tv = [o[k] - a[k] for k in range(3)]
        q = [tv[1] * e1[2] - tv[2] * e1[1], tv[2] * e1[0] - tv[0] * e1[2],
             tv[0] * e1[1] - tv[1] * e1[0]]  # tv x e1
        u = (tv[0] * p[0] + tv[1] * p[1] + tv[2] * p[2]) * sign
        v = (d[0] * q[0] + d[1] * q[1] + d[2] * q[2]) * sign
        t = (e2[0] * q[0] + e2[1] * q[1] + e2[2] * q[2]) * sign
        size = np.abs(det)
        hit = (size > 0) & (u >= 0) & (v >= 0) & (u + v <= size) & (t >= near * size)
        # (right, up, forward) is left-handed: a face wound counter-clockwise seen from the
        # eye (a front face) has det < 0 in it
        front[s:s + step] = (hit & (det < 0)).sum(axis=1)
        back[s:s + step] = (hit & (det > 0)).sum(axis=1)
        depth = np.full(hit.shape, np.inf)
        np.divide(t, size, out=depth, where=hit)
        k = depth.argmin(axis=1)
        rows = np.arange(len(k))
        nearest_tri[s:s + step] = k
        nearest[s:s + step] = depth[rows, k]
        nearest_front[s:s + step] = det[rows, k] < 0
        depth[rows, k] = np.inf
        second[s:s + step] = depth.min(axis=1)
    return front, back, nearest, nearest_tri, nearest_front, second


@dataclass(frozen=True)
class Reference:
    """What an exact renderer counts at each pixel centre (arrays (H*W,))."""

    front: np.ndarray  # front-facing crossings of the ray beyond the near plane
    back: np.ndarray  # back-facing ones
    depth: np.ndarray  # depth of the nearest crossing (+inf if none)
    depth_tolerance: np.ndarray  # how far the renderer's snapped, float32 depth may be off
    nearest_front: np.ndarray  # the nearest crossing is front-facing
    robust: np.ndarray  # bool: the centre is farther than snapping reaches from any outline
    reach_px: float  # how far that is: 1/256-pixel snapping and the projection's rounding


def reference(mesh: ClosedMesh, camera: Camera, offset: np.ndarray) -> Reference:
    view = View.of(mesh, camera, offset)
    origins, directions = view.rays()
    front, back, depth, tri, nearest_front, second = reference_crossings(
        origins, directions, view.corners, camera.near)
    robust = view.clearance() > view.tolerance_px
    # the depth's slope in pixels on the nearest triangle's plane, for the tolerance
    v = view.corners[tri]
    n = np.cross(v[:, 1] - v[:, 0], v[:, 2] - v[:, 0])
    tilt = np.hypot(n[:, 0], n[:, 1])
    with np.errstate(divide="ignore", invalid="ignore"):
        if camera.orthographic:
            slope = tilt / (view.scale * np.abs(n[:, 2]))
        else:  # 1 / depth is affine in the pixel position
            slope = depth ** 2 * tilt / (view.scale * np.abs((n * v[:, 0]).sum(axis=1)))
    tolerance = (np.nan_to_num(slope, nan=np.inf, posinf=np.inf) * (2 * view.tolerance_px
                                                                    + 1e-3)
                 + 2e-4 * depth + 4 * view.rounding)
    with np.errstate(invalid="ignore"):  # inf - inf where nothing is hit
        robust &= ~np.isfinite(depth) | (second - depth > 2 * tolerance)
    return Reference(front, back, depth, tolerance, nearest_front, robust, view.tolerance_px)


def clipped(mesh: ClosedMesh, camera: Camera, offset: np.ndarray) -> ScreenTriangles:
    """The mesh projected and clipped as the renderer does it."""
    return clip_triangles(camera.project(mesh.vertices + offset), mesh.faces, camera.width,
                          camera.height, camera.near)


def fragment_counts(tris: ScreenTriangles, camera: Camera, cull_back: bool = False
                    ) -> tuple[np.ndarray, np.ndarray]:
    """Per-pixel numbers of front and back fragments (H*W,) the rasterizer produces, from
    ``iter_fragments`` (every fragment, before the depth test)."""
    w, h = camera.width, camera.height
    setup = setup_triangles(tris, cull_back=cull_back, perspective=not camera.orthographic,
                            width=w, height=h)
    front = np.zeros(w * h, dtype=np.int64)
    back = np.zeros_like(front)
    for pixel, tri, _ in iter_fragments(setup, w, h):
        is_front = setup.front[tri]
        front += np.bincount(pixel[is_front], minlength=w * h)
        back += np.bincount(pixel[~is_front], minlength=w * h)
    return front, back


def drawn(frags: Fragments) -> np.ndarray:
    """(H*W,) bool: the pixels of the visibility buffer."""
    mask = np.zeros(frags.width * frags.height, dtype=bool)
    mask[frags.pixel] = True
    return mask


# ---------------------------------------------------------------------------------- tests


def _case(shape: str, mode: str, aim: str = "mesh", offset: bool = False, splits: int = 0,
          seed: int = 0) -> Case:
    return Case(shape=shape, mode=mode, closeness=0.5, angle=40.0, orthographic=False,
                offset=offset, scale=0.0, splits=splits, focal=0.0, aim=aim, width=24,
                height=16, seed=seed)


# Cases that reach each adversarial regime for sure (test_the_examples_reach_their_regimes
# checks that they do), run before the random ones.
REGIMES = {
    "corners 1e6 pixels off screen": _case("box", "surface", "face", seed=64),
    "corners 1e6 pixels off screen, near plane crossed": _case("torus", "surface", "face",
                                                               seed=33),
    "the same 1e7 away from the origin": _case("box", "surface", "face", offset=True,
                                               seed=64),
    "triangles of 1e-4 pixels": _case("torus", "surface", splits=12),
    "inside, 1e7 away from the origin": _case("ellipsoid", "inside", offset=True),
}


def with_regimes(test):
    for case in REGIMES.values():
        test = example(case=case)(test)
    return test


def test_the_comparisons_are_not_vacuous():
    """Over 40 random cases of the kind the coverage test draws (images of 64 pixels or
    more), most pixels lie clear of every projected outline, so the exact comparison of
    fragment counts covers them; a single case may not (a 1-degree view of a box's edge is
    all outlines)."""
    rng = np.random.default_rng(5)
    fractions = []
    while len(fractions) < 40:
        case = Case(shape=str(rng.choice(SHAPES)), mode=str(rng.choice(MODES)),
                    closeness=rng.uniform(), angle=rng.uniform(1.0, 170.0),
                    orthographic=bool(rng.integers(2)), offset=False,
                    scale=rng.uniform(-6.0, 3.0), splits=int(rng.integers(13)),
                    focal=rng.uniform(-2.0, 1.0), aim=str(rng.choice(["mesh", "face"])),
                    width=int(rng.integers(8, 33)), height=int(rng.integers(8, 25)),
                    seed=int(rng.integers(2**32)))
        mesh, camera, offset = case.camera()
        fractions.append(reference(mesh, camera, offset).robust.mean())
    assert np.median(fractions) >= 0.9


def test_the_examples_reach_their_regimes():
    """The examples really are adversarial: corners a million pixels off screen, faces
    crossing the near plane and wholly behind the camera, triangles of 1e-4 pixels,
    coordinates of 1e7."""
    reached = {}
    for name, case in REGIMES.items():
        mesh, camera, offset = case.camera()
        hom = camera.project(mesh.vertices + offset)
        tris = clipped(mesh, camera, offset)
        ahead = hom[:, 3] >= camera.near
        xy = hom[ahead, :2] / hom[ahead, 2:3] - [camera.width / 2, camera.height / 2]
        whole = tris.vertex_xy[tris.whole.T]
        e1, e2 = whole[:, 1] - whole[:, 0], whole[:, 2] - whole[:, 0]
        area = np.abs(e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0]) / 2
        on_screen = ((whole >= 0) & (whole <= [camera.width, camera.height])).all(axis=(1, 2))
        reached[name] = {"far_px": np.abs(xy).max(), "crossing": tris.n_clipped,
                         "behind": tris.n_outside,
                         "tiny_px": np.sqrt(area[on_screen].min(initial=np.inf)),
                         "offset": np.abs(camera.position).min()}
    assert reached["corners 1e6 pixels off screen"]["far_px"] > 1e6
    assert reached["corners 1e6 pixels off screen, near plane crossed"]["far_px"] > 1e6
    assert reached["corners 1e6 pixels off screen, near plane crossed"]["crossing"] > 0
    assert reached["the same 1e7 away from the origin"]["far_px"] > 1e6
    assert reached["the same 1e7 away from the origin"]["offset"] > 5e6
    assert reached["triangles of 1e-4 pixels"]["tiny_px"] < 1e-4
    inside = reached["inside, 1e7 away from the origin"]
    assert inside["crossing"] > 0 and inside["behind"] > 0 and inside["offset"] > 5e6


@settings(max_examples=examples(250), deadline=None)
@given(case=case_strategy())
@with_regimes
def test_fragment_counts_equal_the_exact_ray_crossings(case):
    """Every pixel gets as many front and back fragments as its viewing ray crosses front
    and back faces beyond the near plane (checked where snapping cannot change that: nearly
    every pixel), so no holes and no overdraw: a convex mesh seen from outside gets exactly
    one front fragment inside its silhouette and none outside. Everywhere, back - front is
    0 or 1 (the ray leaves the near plane outside or inside the closed mesh). The visibility
    buffer draws exactly the covered pixels, the nearest surface at its depth and facing,
    for any number of threads and with or without the occlusion shortcut; back-face
    culling keeps exactly the front fragments."""
    mesh, camera, offset = case.camera()
    w, h = camera.width, camera.height
    tris = clipped(mesh, camera, offset)
    front, back = fragment_counts(tris, camera)
    ref = reference(mesh, camera, offset)
    r = ref.robust  # (test_the_comparisons_are_not_vacuous checks it is most pixels)
    np.testing.assert_array_equal(front[r], ref.front[r])
    np.testing.assert_array_equal(back[r], ref.back[r])
    # on every pixel, whatever snapping does to faces seen edge-on: a closed mesh's signed
    # count is the winding number of the point where the ray leaves the near plane
    assert np.isin(back - front, [0, 1]).all()
    if mesh.convex:  # a ray crosses a convex surface at most twice
        assert ref.front.max(initial=0) <= 1 and ref.back.max(initial=0) <= 1

    perspective = not camera.orthographic
    frags, setup = rasterize(tris, w, h, perspective=perspective)
    np.testing.assert_array_equal(drawn(frags), front + back > 0)
    assert np.isfinite(frags.depth).all()
    assert (frags.depth >= camera.near * (1 - 1e-3)).all()
    depth = np.full(w * h, np.inf)
    depth[frags.pixel] = frags.depth
    facing = np.zeros(w * h, dtype=bool)
    facing[frags.pixel] = frags.front
    hit = r & np.isfinite(ref.depth)
    assert (np.abs(depth[hit] - ref.depth[hit]) <= ref.depth_tolerance[hit]).all()
    np.testing.assert_array_equal(facing[hit], ref.nearest_front[hit])
    keys = resolve_visibility(setup, w, h, occlusion=True)
    np.testing.assert_array_equal(keys, resolve_visibility(setup, w, h, occlusion=False))
    np.testing.assert_array_equal(keys, resolve_visibility(setup, w, h, threads=3))

    culled_front, culled_back = fragment_counts(tris, camera, cull_back=True)
    np.testing.assert_array_equal(culled_front, front)
    assert not culled_back.any()
    culled, _ = rasterize(tris, w, h, perspective=perspective, cull_back=True)
    np.testing.assert_array_equal(drawn(culled), front > 0)
    assert culled.front.all()


@settings(max_examples=examples(100), deadline=None)
@given(case=case_strategy(modes=("inside",), orthographic=False, max_angle=120.0,
                          focal=(-2.0, 0.0)))
def test_a_closed_mesh_around_the_camera_covers_every_pixel(case):
    """The camera inside a closed mesh (walls beside and behind it crossing the near plane,
    some faces wholly behind it): every pixel, without exception, receives one more back
    fragment than front ones, and the visibility buffer covers the whole image at finite
    depths. (Provided the near plane stays short of the walls, which it does not when the
    room is much longer than it is wide, the near plane being 1e-3 of the farthest
    depth.)"""
    mesh, camera, offset = case.camera()
    tri = (mesh.vertices + offset)[mesh.faces] - offset  # what the renderer sees
    eye = camera.position - offset
    assert round(winding_number(eye, tri)) == 1  # the premise: the eye is inside
    corner = np.hypot(camera.width, camera.height) / (2.0 * camera.focal_px)
    reach = camera.near * np.hypot(1.0, corner)  # the farthest point of the near plane in view
    assume(reach < point_triangle_distance(eye, tri).min())
    w, h = camera.width, camera.height
    tris = clipped(mesh, camera, offset)
    front, back = fragment_counts(tris, camera)
    np.testing.assert_array_equal(back - front, np.ones(w * h, dtype=np.int64))
    frags, _ = rasterize(tris, w, h, perspective=True)
    assert drawn(frags).all()
    assert np.isfinite(frags.depth).all() and (frags.depth >= camera.near * (1 - 1e-3)).all()


@settings(max_examples=examples(150), deadline=None)
@given(width=st.integers(1, 24), height=st.integers(1, 24),
       x=st.tuples(st.integers(-12, 40), st.integers(1, 60)),
       y=st.tuples(st.integers(-12, 40), st.integers(1, 60)),
       depth=st.tuples(st.integers(1, 8), st.integers(1, 8)),
       axes=st.permutations([0, 1, 2]), signs=st.tuples(st.sampled_from([-1.0, 1.0]),
                                                        st.sampled_from([-1.0, 1.0])),
       diagonals=st.integers(0, 63), offset=st.booleans())
def test_a_pixel_aligned_box_follows_the_top_left_rule(width, height, x, y, depth, axes,
                                                       signs, diagonals, offset):
    """An orthographic camera looking straight at a box (along any axis, either way) whose
    corners project exactly onto pixel centres or pixel corners, with every quad split
    along either diagonal: its silhouette edges run through rows and columns of pixel
    centres. The front faces and the back faces each cover exactly the pixel centres inside
    the rectangle or on its top or left edge, once; the four faces seen edge-on snap to
    zero area; the visibility buffer shows the front at its exact depth."""
    x0, x1 = x[0] / 2.0, (x[0] + x[1]) / 2.0  # pixels, on the half-pixel grid
    y0, y1 = y[0] / 2.0, (y[0] + y[1]) / 2.0
    d0, d1 = float(depth[0]), float(depth[0] + depth[1])
    axis = np.eye(3)
    forward, right = signs[0] * axis[axes[0]], signs[1] * axis[axes[1]]
    up = np.cross(right, forward)
    eye = HUGE_OFFSET + 0.5 if offset else np.array([0.25, -3.0, 7.5])
    unit_cube, quads = shapes.cube(1.0)
    sx = np.where(unit_cube[:, 0] < 0, x0, x1)
    sy = np.where(unit_cube[:, 1] > 0, y0, y1)  # y down: local +y is the top
    d = np.where(unit_cube[:, 2] > 0, d0, d1)  # local +z faces the camera
    vertices = (eye + (sx - 0.5 * width)[:, None] * right
                + (0.5 * height - sy)[:, None] * up + d[:, None] * forward)
    split_02 = ((diagonals >> np.arange(6)) & 1 == 1)[:, None]  # else along 1-3
    faces = np.concatenate([np.where(split_02, quads[:, [0, 1, 2]], quads[:, [1, 2, 3]]),
                            np.where(split_02, quads[:, [0, 2, 3]], quads[:, [1, 3, 0]])])
    camera = Camera(position=eye, focal_point=eye + forward, forward=forward, right=right,
                    up=up, width=width, height=height, view_angle=30.0, orthographic=True,
                    ortho_height=float(height), near=0.5)
    tris = clip_triangles(camera.project(vertices), faces, width, height, camera.near)
    front, back = fragment_counts(tris, camera)
    rows, cols = np.divmod(np.arange(width * height), width)
    cx, cy = cols + 0.5, rows + 0.5
    inside = ((x0 <= cx) & (cx < x1) & (y0 <= cy) & (cy < y1)).astype(np.int64)
    np.testing.assert_array_equal(front, inside)
    np.testing.assert_array_equal(back, inside)
    setup = setup_triangles(tris, cull_back=False, perspective=False, width=width,
                            height=height)
    assert setup.n_degenerate == 8
    frags, _ = rasterize(tris, width, height, perspective=False)
    np.testing.assert_array_equal(drawn(frags), inside == 1)
    assert frags.front.all() and (frags.depth == d0).all()


# -------------------------------------------------------------------------------- renders


LIGHT_PLACES = ("directional", "tiny-directional", "at-eye", "on-vertex", "inside", "far")


def place_lights(places: list[str], mesh: ClosedMesh, camera: Camera, offset: np.ndarray,
                 power: float, attenuation: tuple[float, float, float],
                 rng: np.random.Generator) -> tuple[Light, ...]:
    """Lights where they hurt: a directional light, one with a 1e-300 vector, point lights
    at the eye, exactly on a vertex, inside the mesh, and 1e8 away; colours up to 1e6."""
    lights = []
    for place in places:
        color = tuple(float(c) for c in rng.uniform(0.0, 1.0, 3) * 10.0 ** power)
        if place in ("directional", "tiny-directional"):
            vector = unit(rng.normal(size=3)) * (1e-300 if place == "tiny-directional" else 1.0)
            lights.append(Light("directional", tuple(float(c) for c in vector), color))
            continue
        position = {"at-eye": camera.position - offset,
                    "on-vertex": mesh.vertices[rng.integers(len(mesh.vertices))],
                    "inside": mesh.interior,
                    "far": mesh.centre + 1e8 * unit(rng.normal(size=3))}[place]
        lights.append(Light("point", tuple(float(c) for c in position + offset), color,
                            attenuation))
    return tuple(lights)


def render_mesh_data(mesh: ClosedMesh, normals: str, colors: bool,
                     rng: np.random.Generator) -> MeshData:
    """The mesh as a loader could deliver it, with a zero-area face, a collinear one and a
    duplicated one added, and file normals: none, random unit ones, or ones that are zero,
    opposed to the surface, 1e-200 or 1e200 long."""
    v, f = mesh.vertices, mesh.faces
    a, b = f[0, 0], f[0, 1]
    v = np.concatenate([v, [(v[a] + v[b]) / 2]])
    f = np.concatenate([f, [[a, a, b], [a, len(v) - 1, b], f[1]]])
    file_normals = None
    if normals != "none":
        file_normals = rng.normal(size=v.shape)
        if normals == "broken":
            kind = rng.integers(0, 5, len(v))
            outward = v - mesh.interior
            file_normals[kind == 1] = 0.0
            file_normals[kind == 2] = -outward[kind == 2]
            file_normals[kind == 3] *= 1e-200
            file_normals[kind == 4] *= 1e200
    vertex_colors = rng.uniform(0.0, 1.0, v.shape).astype(np.float32) if colors else None
    return MeshData(path=Path("adversarial.obj"), vertices=v, faces=f, normals=file_normals,
                    colors=vertex_colors)


MATERIALS = st.builds(
    Material, color=st.tuples(st.floats(0.0, 1.0), st.floats(0.0, 1.0), st.floats(0.0, 1.0)),
    ka=st.sampled_from([0.0, 1.0, 1e6]), kd=st.sampled_from([0.0, 1e-6, 0.9, 1e6]),
    ks=st.sampled_from([0.0, 0.5, 1e6]), ns=st.sampled_from([0.0, 0.5, 1.0, 40.0, 1024.0, 1e6]))


@settings(max_examples=examples(100), deadline=None)
@given(case=case_strategy(max_size=(24, 18)),
       places=st.lists(st.sampled_from(LIGHT_PLACES), min_size=1, max_size=3),
       power=st.floats(-3.0, 6.0),
       attenuation=st.sampled_from([(1.0, 0.0, 0.0), (0.0, 0.0, 1.0), (0.0, 1e6, 0.0),
                                    (1e-6, 0.0, 1e6)]),
       material=MATERIALS, specular_model=st.sampled_from(["blinn", "phong"]),
       normals=st.sampled_from(["none", "file", "broken"]), colors=st.booleans(),
       culling=st.booleans(), perspective_correct=st.booleans(), transparent=st.booleans(),
       crease=st.floats(0.0, 180.0), recompute=st.booleans(),
       fps=st.tuples(st.sampled_from([0.0, 1.0 / 255.0, np.inf]),
                     st.sampled_from(["direct", "forward-difference"])),
       threads=st.integers(1, 2))
def test_every_method_renders_finite_values_on_adversarial_scenes(
        case, places, power, attenuation, material, specular_model, normals, colors, culling,
        perspective_correct, transparent, crease, recompute, fps, threads):
    """Whole renders of the adversarial scenes by every method, with lights on the surface,
    at the eye and 1e8 away, intensities and material weights up to 1e6, exponents 0 to 1e6,
    broken file normals and degenerate faces: no NaN or overflow on the way (warnings are
    errors here), the image is finite everywhere (and not negative but for fast-phong's
    quadratics), the depth finite and positive where drawn and +inf elsewhere, alpha says
    which, and every method draws exactly the pixels the rasterizer covers."""
    mesh, settings_, offset = case.build()
    rng = np.random.default_rng(case.seed + 1)
    data = render_mesh_data(mesh, normals, colors, rng)
    try:
        camera = build_camera(settings_, data.vertices + offset, case.width, case.height)
    except InputError:
        assume(False)
    lights = place_lights(places, mesh, camera, offset, power, attenuation, rng)
    tris = clipped(mesh, camera, offset)
    frags, _ = rasterize(tris, case.width, case.height, perspective=not camera.orthographic,
                         cull_back=culling)
    expected = drawn(frags).reshape(case.height, case.width)
    for shading in METHODS:
        scene = Scene(
            objects=(SceneObject(mesh=data.path, translate=tuple(float(c) for c in offset),
                                 material=material),),
            render=RenderSettings(
                width=case.width, height=case.height, shading=shading,
                background=(0.2, 0.3, 0.4), transparent=transparent,
                specular_model="blinn" if shading == "fast-phong" else specular_model,
                perspective_correct=perspective_correct, backface_culling=culling,
                crease_angle=crease, recompute_normals=recompute, fast_phong_tolerance=fps[0],
                fast_phong_eval=fps[1], threads=threads),
            camera=settings_, lights=lights, ambient=(0.1, 0.1, 10.0 ** power))
        result = render_scene(scene, {data.path: data})
        image, depth = result.image, result.depth
        assert np.isfinite(image).all(), shading
        if shading != "fast-phong":  # interpolation weights stay in [0, 1] (its don't)
            assert (image[..., :3] >= 0.0).all(), shading
        assert not np.isnan(depth).any() and not (depth == -np.inf).any(), shading
        shown = np.isfinite(depth)
        assert (depth[shown] > 0.0).all(), shading
        np.testing.assert_array_equal(shown, expected, err_msg=shading)
        np.testing.assert_array_equal(image[..., 3], np.where(shown | (not transparent), 1, 0))


# ------------------------------------------- product bugs these tests found (now fixed)


def test_a_distant_focal_point_does_not_push_the_near_plane_past_the_walls():
    """A camera at the centre of a closed box of size 2 looking at a focal point far beyond
    the wall (a target outside the room): the walls are at depths 1..1.7 and must show at
    every pixel, as they do with a focal point 10 units away."""
    v, f = triangulated_box(np.array([2.0, 2.0, 2.0]))
    path = Path("room.obj")
    room = MeshData(path=path, vertices=v, faces=f, normals=None, colors=None)
    for distance in (10.0, 1000.0):
        scene = Scene(objects=(SceneObject(mesh=path),),
                      render=RenderSettings(width=32, height=24, shading="flat",
                                            transparent=True),
                      camera=CameraSettings(position=(0.0, 0.0, 0.0),
                                            focal_point=(0.0, 0.0, -distance)))
        result = render_scene(scene, {path: room})
        assert (result.image[..., 3] == 1.0).all(), f"focal point {distance} away"


def sphere_data() -> MeshData:
    v, f, n = shapes.icosphere(1)
    return MeshData(path=Path("sphere.obj"), vertices=v, faces=f, normals=n, colors=None)


@pytest.mark.parametrize("shading", list(METHODS))
def test_a_view_of_nothing_renders_the_background(shading):
    """A camera looking away from the mesh (or culling every face it sees) draws nothing:
    the image is the background and the depth +inf."""
    data = sphere_data()
    for camera, culling in ((CameraSettings(position=(0.0, 0.0, 5.0),
                                            focal_point=(0.0, 0.0, 10.0)), False),
                            (CameraSettings(position=(0.0, 0.0, 0.0),
                                            focal_point=(0.0, 0.0, -1.0)), True)):
        scene = Scene(objects=(SceneObject(mesh=data.path),),
                      render=RenderSettings(width=8, height=6, shading=shading,
                                            background=(0.2, 0.3, 0.4),
                                            backface_culling=culling),
                      camera=camera)
        result = render_scene(scene, {data.path: data})
        assert np.isinf(result.depth).all()
        np.testing.assert_array_equal(result.image.reshape(-1, 4),
                                      np.tile(np.float32([0.2, 0.3, 0.4, 1.0]), (48, 1)))


def test_fast_phong_falls_back_on_a_purely_specular_material():
    """One triangle with widely spread vertex normals and a purely specular material
    (kd = 0): its Taylor bound is infinite, so fast-phong must fall back to exact Phong and
    stay within its tolerance of Phong, as it does with kd = 0.9."""
    vertices = np.array([[-1.0, -1.0, 0.0], [1.0, -1.0, 0.0], [0.0, 1.0, 0.0]])
    normals = np.array([[-1.0, -0.2, 0.3], [1.0, -0.3, 0.3], [0.1, 1.0, 0.3]])
    data = MeshData(path=Path("tri.obj"), vertices=vertices, faces=np.array([[0, 1, 2]]),
                    normals=normals, colors=None)
    for kd in (0.9, 0.0):
        material = Material(color=(0.8, 0.8, 0.8), ka=0.0, kd=kd, ks=1.0, ns=10.0)
        images = []
        for shading in ("phong", "fast-phong"):
            scene = Scene(objects=(SceneObject(mesh=data.path, material=material),),
                          render=RenderSettings(width=64, height=64, shading=shading),
                          camera=CameraSettings(orthographic=True),
                          lights=(Light("directional", (0.0, 0.0, 1.0)),))
            images.append(render_scene(scene, {data.path: data}).image)
        assert np.abs(images[0] - images[1]).max() <= 2.0 / 255.0, f"kd = {kd}"


def test_barycentrics_of_a_long_sliver_are_accurate():
    """A sliver 13000 pixels long (as clipping a big triangle near the camera makes them)
    crossing an 8 x 8 image, its corners on the 1/256-pixel grid: the barycentrics of the
    pixel centres it covers equal the exact ones to 1e-3 and sum to 1."""
    corners = np.array([[-3813.671875, -6814.08984375], [2677.22265625, 4777.51171875],
                        [768.1328125, 1368.21875]])
    hom = np.column_stack([corners, np.ones(3), np.ones(3)])
    tris = clip_triangles(hom, np.array([[0, 1, 2]]), 8, 8, near=0.0)
    frags, _ = rasterize(tris, 8, 8, perspective=False)
    assert len(frags.pixel) > 0
    centres = np.stack([frags.pixel % 8 + 0.5, frags.pixel // 8 + 0.5])
    edges = np.column_stack([corners[1] - corners[0], corners[2] - corners[0]])
    b12 = np.linalg.solve(edges, centres - corners[0][:, None])
    exact = np.vstack([1.0 - b12.sum(axis=0), b12])
    np.testing.assert_allclose(frags.bary_screen, exact, atol=1e-3)
