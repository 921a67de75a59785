"""Camera and projection: from the user's camera settings and the scene bounds to screen space.

The spaces (camera, screen, depth) and the homogeneous coordinates are those of
``polyshade_cli.conventions``. Every homogeneous component is affine in the world position, so
clipping may interpolate it linearly.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from polyshade_cli.conventions import unit_vector
from polyshade_cli.errors import InputError
from polyshade_cli.scene.model import CameraSettings
from polyshade_cli.scene.schema import setting_name

# How camera problems are named: the option and the scene-file key.
FRAMING_MARGIN = 1.1  # the bounding sphere fills 1/1.1 of the shorter image side
UP_VECTORS = {
    "+X": (1.0, 0.0, 0.0), "-X": (-1.0, 0.0, 0.0),
    "+Y": (0.0, 1.0, 0.0), "-Y": (0.0, -1.0, 0.0),
    "+Z": (0.0, 0.0, 1.0), "-Z": (0.0, 0.0, -1.0),
}


@dataclass(frozen=True)
class Camera:
    """A concrete camera for one image.

    Attributes
    ----------
    position, focal_point : (3,) float64, world space.
    forward, right, up : (3,) float64 orthonormal world-space basis; the camera looks along
        ``forward``.
    width, height : image size in pixels.
    view_angle : vertical field of view in degrees (perspective).
    orthographic : parallel projection if True.
    ortho_height : world-space height of the view (orthographic).
    near : near-plane depth (both projections); geometry closer than it is clipped away.
    """

    position: np.ndarray
    focal_point: np.ndarray
    forward: np.ndarray
    right: np.ndarray
    up: np.ndarray
    width: int
    height: int
    view_angle: float
    orthographic: bool
    ortho_height: float
    near: float

    @property
    def focal_px(self) -> float:
        """Pixels per unit of ``x / d`` (perspective) at the image plane."""
        return 0.5 * self.height / np.tan(np.radians(self.view_angle) / 2.0)

    @property
    def world_to_camera(self) -> np.ndarray:
        """(4, 4) float64 matrix taking world points (column vectors) to camera space."""
        m = np.eye(4)
        m[0, :3], m[1, :3], m[2, :3] = self.right, self.up, -self.forward
        m[:3, 3] = -m[:3, :3] @ self.position
        return m

    @property
    def world_to_screen(self) -> np.ndarray:
        """(4, 4) float64 matrix taking homogeneous world points (column vectors) to
        ``(X, Y, Z, W)``: pixel position ``(X / W, Y / W)`` (y down) and view depth Z, the
        matrix form of ``project``."""
        m = self.world_to_camera
        e3 = np.array([0.0, 0.0, 0.0, 1.0])
        if self.orthographic:
            s = self.height / self.ortho_height
            rows = (s * m[0] + 0.5 * self.width * e3, -s * m[1] + 0.5 * self.height * e3,
                    -m[2], e3)
        else:
            f = self.focal_px
            rows = (f * m[0] - 0.5 * self.width * m[2], -f * m[1] - 0.5 * self.height * m[2],
                    -m[2], -m[2])
        return np.stack(rows)

    @property
    def exr_world_to_camera(self) -> np.ndarray:
        """(4, 4) world-to-camera matrix in OpenEXR's convention (left-handed camera space,
        +z along the view direction, as RenderMan): ``world_to_camera`` with z negated."""
        return np.diag([1.0, 1.0, -1.0, 1.0]) @ self.world_to_camera

    @property
    def exr_world_to_ndc(self) -> np.ndarray:
        """(4, 4) world-to-NDC matrix in OpenEXR's convention: after the homogeneous divide,
        (0, 0) is the image's upper-left corner and (1, 1) its lower-right (y down); z is the
        view depth divided by W (discarded by readers)."""
        return np.diag([1.0 / self.width, 1.0 / self.height, 1.0, 1.0]) @ self.world_to_screen

    def project(self, points: np.ndarray) -> np.ndarray:
        """World points (N, 3) -> homogeneous screen coordinates (N, 4) float64 in
        the order of ``conventions`` (X, Y, W, Z)."""
        m = self.world_to_screen
        p = np.asarray(points, dtype=np.float64)
        x, y, z, w = (p @ m[k, :3] + m[k, 3] for k in range(4))
        return np.stack([x, y, w, z], axis=-1)

    def to_viewer(self, points: np.ndarray) -> np.ndarray:
        """Unit vectors V from world points (3, N) towards the viewer, component-major: (3, N)
        float32 towards the eye for perspective, the constant (3,) ``-forward`` for
        orthographic."""
        if self.orthographic:
            return (-self.forward).astype(np.float32)
        v = self.position[:, None] - points  # float64: tiny scenes must not underflow
        return (v / np.maximum(np.sqrt((v * v).sum(axis=0)), 1e-300)).astype(np.float32)

    def unproject(self, pixel: np.ndarray, depth: np.ndarray,
                  with_points: bool = True) -> tuple[np.ndarray | None, np.ndarray]:
        """The surface points seen at the centres of flat pixel indices ``pixel`` (P,) at view
        depths ``depth`` (P,), component-major: world points (3, P) float64 (None unless
        ``with_points``), and the unit vectors V towards the viewer, (3, P) float32 for
        perspective or (3,) for orthographic."""
        x = (pixel % self.width).astype(np.float32) + np.float32(0.5 - 0.5 * self.width)
        y = np.float32(0.5 * self.height - 0.5) - (pixel // self.width).astype(np.float32)
        axes = np.stack([self.right, self.up, self.forward], axis=1).astype(np.float32)
        if self.orthographic:
            scale = np.float32(self.ortho_height / self.height)
            offsets = (x * scale, y * scale, depth)
            to_viewer = (-self.forward).astype(np.float32)
        else:
            a, b = x / np.float32(self.focal_px), y / np.float32(self.focal_px)
            inv = np.float32(-1.0) / np.sqrt(1.0 + a * a + b * b)
            to_viewer = np.stack([(axes[c, 0] * a + axes[c, 1] * b + axes[c, 2]) * inv
                                  for c in range(3)])
            offsets = (a * depth, b * depth, depth)
        points = None
        if with_points:
            rel = [sum(np.float64(axes[c, k]) * offsets[k] for k in range(3)) for c in range(3)]
            points = np.stack(rel) + self.position[:, None]
        return points, to_viewer

    def rays(self, pixel: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The viewing rays through the centres of flat pixel indices ``pixel`` (P,), in float64
        for exact references: origins (3, P) (the eye, or points on the image plane for
        orthographic) and unit directions (3, P)."""
        x = (pixel % self.width).astype(np.float64) + 0.5 - 0.5 * self.width
        y = 0.5 * self.height - 0.5 - (pixel // self.width).astype(np.float64)
        right, up, forward = (v[:, None] for v in (self.right, self.up, self.forward))
        if self.orthographic:
            scale = self.ortho_height / self.height
            origins = self.position[:, None] + right * (x * scale) + up * (y * scale)
            return origins, np.broadcast_to(forward, origins.shape).copy()
        d = right * (x / self.focal_px) + up * (y / self.focal_px) + forward
        d /= np.sqrt((d * d).sum(axis=0))
        return np.broadcast_to(self.position[:, None], d.shape).copy(), d

    def key_light_direction(self) -> np.ndarray:
        """(3,) unit world direction towards the default key light: from the camera's upper
        left, somewhat in front of the scene."""
        d = -self.right + self.up - self.forward
        return d / np.linalg.norm(d)

    def describe(self) -> dict:
        """The camera as plain numbers, for JSON reports and image metadata."""
        return {
            "position": [float(v) for v in self.position],
            "focal_point": [float(v) for v in self.focal_point],
            "view_up": [float(v) for v in self.up],
            "view_angle": float(self.view_angle),
            "orthographic": bool(self.orthographic),
        }


def _unit(v: np.ndarray, what: str) -> np.ndarray:
    """``v`` (3,) scaled to unit length (``conventions.unit_vector``), or an InputError naming
    ``what``."""
    unit = unit_vector(v)
    if unit is None:
        raise InputError(f"{what} has zero length")
    return unit


def _rotate(v: np.ndarray, axis: np.ndarray, degrees: float) -> np.ndarray:
    """Rotate vector ``v`` (3,) about unit ``axis`` (3,) by ``degrees`` (Rodrigues)."""
    a = np.radians(degrees)
    return (v * np.cos(a) + np.cross(axis, v) * np.sin(a)
            + axis * np.dot(axis, v) * (1.0 - np.cos(a)))


def default_view_direction(up: np.ndarray) -> np.ndarray:
    """Direction (3,) from the focal point towards the default camera position for a world up
    axis: +Z for +Y up (the camera looks along -Z), -Y for +Z up, and in general
    ``-(up x right)`` with right = +X (+Y when up is along X), as f3d does."""
    right = np.array([0.0, 1.0, 0.0]) if abs(up[0]) > 0.5 else np.array([1.0, 0.0, 0.0])
    return -np.cross(up, right)


def framing_direction(columns: np.ndarray, world_up: np.ndarray, settings: CameraSettings
                      ) -> np.ndarray:
    """Unit direction (3,) from the focal point towards the automatic camera position for
    the scene's points, component-major (3, N): the default one, turned by 45 degrees
    towards the normal of a flat scene it would see edge-on, unless an elevation is given
    (an azimuth then turns that direction: every view of a turntable sees the scene from
    the same height)."""
    direction = default_view_direction(world_up)
    normal = flat_normal(columns)
    if (normal is not None and abs(normal @ direction) < EDGE_ON
            and not settings.elevation):
        # a flat scene seen edge-on would draw nothing: look at it from 45 degrees, from
        # above (or the right) of its plane
        side = normal @ world_up
        side = side if abs(side) > 1e-6 else normal @ np.cross(world_up, direction)
        normal = normal if side > 0 else -normal
        direction = (direction + normal) / np.linalg.norm(direction + normal)
    return direction


def orbit(offset: np.ndarray, view_up: np.ndarray, azimuth: float, elevation: float
          ) -> tuple[np.ndarray, np.ndarray]:
    """The camera's offset (3,) from the focal point turned by ``azimuth`` degrees about
    ``view_up`` (3,), then by ``elevation`` about its right axis (as VTK's ``Azimuth`` and
    ``Elevation``), and the view-up turned with the elevation (the fallback where the kept
    view-up ends parallel to the view direction)."""
    if azimuth:
        offset = _rotate(offset, view_up, azimuth)
    fallback_up = view_up
    if elevation:
        axis = _unit(np.cross(view_up, offset), f"{setting_name('camera_view_up', both=True)} "
                     "(parallel to the view direction)")
        offset = _rotate(offset, axis, -elevation)
        fallback_up = _rotate(view_up, axis, -elevation)
    return offset, fallback_up


def build_camera(settings: CameraSettings, points: np.ndarray, width: int,
                 height: int) -> Camera:
    """Make the concrete camera for a scene.

    Parameters
    ----------
    settings : the user's camera settings.
    points : (N, 3) float64 world-space vertices of the whole scene (for framing and the near
        plane); N >= 1.
    width, height : image size in pixels.

    Without a position the camera looks at the bounding-box centre (or the given focal point)
    along the default direction (turned by 45 degrees towards the normal of a flat scene
    that it would see edge-on, unless an elevation is given), from the distance at
    which the bounding sphere about the focal point fits the view with a small margin.
    Azimuth then turns the camera about the view-up axis through the focal point, and
    elevation about its right axis (as VTK's ``Azimuth`` and ``Elevation``, view-up kept and
    re-orthogonalized).
    """
    columns = np.ascontiguousarray(points.T, dtype=np.float64)  # (3, N): rows reduce fast
    lo, hi = columns.min(axis=1), columns.max(axis=1)
    world_up = np.array(UP_VECTORS[settings.up])
    focal = (np.array(settings.focal_point, dtype=np.float64) if settings.focal_point is not None
             else 0.5 * (lo + hi))
    view_up = (_unit(np.array(settings.view_up, dtype=np.float64),
                     setting_name("camera_view_up", both=True))
               if settings.view_up is not None else world_up)
    radius = float(np.sqrt(sum((c - f) ** 2 for c, f in zip(columns, focal, strict=True)
                               ).max())) * FRAMING_MARGIN
    radius = radius if radius > 0.0 else 1.0
    half_v = np.radians(settings.view_angle) / 2.0
    half_min = min(half_v, np.arctan(np.tan(half_v) * width / height))
    if settings.position is not None:
        position = np.array(settings.position, dtype=np.float64)
    else:
        towards_camera = (-_unit(np.array(settings.direction, dtype=np.float64),
                                  setting_name("camera_direction", both=True))
                          if settings.direction is not None
                          else framing_direction(columns, world_up, settings))
        position = focal + radius / np.sin(half_min) * towards_camera
    offset = position - focal
    if not np.linalg.norm(offset) > 0.0:
        raise InputError(f"{setting_name('camera_position', both=True)}: equals the focal point")
    offset, fallback_up = orbit(offset, view_up, settings.azimuth, settings.elevation)
    position = focal + offset
    forward = -offset / np.linalg.norm(offset)
    # As VTK (f3d): elevation keeps the view-up, which is then made orthogonal to the view
    # direction; only when they end parallel (elevation +-90) is the turned view-up used.
    right = np.cross(forward, view_up)
    if np.linalg.norm(right) < 1e-9:
        right = np.cross(forward, fallback_up)
    if np.linalg.norm(right) < 1e-9:
        raise InputError(f"{setting_name('camera_view_up', both=True)}: is parallel to the "
                         "view direction")
    right /= np.linalg.norm(right)
    up = np.cross(right, forward)
    depth = sum((c - p) * f for c, p, f in zip(columns, position, forward, strict=True))
    aspect_fit = max(1.0, height / width)
    ortho_height = 2.0 * radius * aspect_fit / settings.zoom
    near = _near_plane(depth, float(np.linalg.norm(hi - lo)))
    return Camera(position=position, focal_point=focal, forward=forward, right=right, up=up,
                  width=width, height=height,
                  view_angle=float(settings.view_angle) / settings.zoom,
                  orthographic=settings.orthographic, ortho_height=ortho_height,
                  near=near)


EDGE_ON = np.sin(np.radians(10.0))  # a default view within 10 degrees of a flat scene's plane
FLAT = 1e-3  # thickness relative to extent below which a scene counts as flat


def flat_normal(columns: np.ndarray) -> np.ndarray | None:
    """The unit normal (3,) of the plane that points, component-major (3, N), lie in, within
    ``FLAT`` of their extent, or None if they are not flat (or all on a line or a point)."""
    centred = columns - columns.mean(axis=1, keepdims=True)
    values, vectors = np.linalg.eigh(centred @ centred.T)  # ascending
    if not values[1] > 0.0 or values[0] > FLAT**2 * values[2]:
        return None
    return vectors[:, 0]


def _near_plane(depth: np.ndarray, extent: float) -> float:
    """A near-plane depth valid for vertices at ``depth`` (N,) of a scene ``extent`` across
    (its bounding-box diagonal): in front of every vertex when the whole scene is ahead of
    the camera, and otherwise at a small fraction of the scene's depth ahead (not of the
    distance to the focal point, which may lie far beyond), so that nothing in front of the
    camera is lost."""
    far = float(depth.max())
    far = far if far > 0.0 else max(extent, 1e-300)
    nearest = float(depth.min())
    near = 0.5 * nearest if nearest > 0.0 else 1e-3 * far
    return max(near, 1e-6 * far)
