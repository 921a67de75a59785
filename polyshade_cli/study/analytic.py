"""Exact reference images of analytic surfaces, the ground truth of ``polyshade study``.

Each surface has a closed-form ray intersection and normal; the image is the illumination
model (``illumination.illuminate``, the renderer's own) evaluated per pixel at the exact
surface point with the exact normal, V along the viewing ray. Comparing a tessellation's
render with it, over the pixels both cover, measures the method's error alone.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from polyshade_cli import shapes
from polyshade_cli.pipeline.camera import Camera
from polyshade_cli.scene.model import Material
from polyshade_cli.shading.illumination import Lighting, illuminate


@dataclass(frozen=True)
class Ellipsoid:
    """The ellipsoid ``sum(((p - center) / radii)^2) = 1``; equal radii make a sphere."""

    center: tuple[float, float, float] = (0.0, 0.0, 0.0)
    radii: tuple[float, float, float] = (1.0, 1.0, 1.0)

    def intersect(self, origins: np.ndarray, directions: np.ndarray
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The nearest hits in front of rays (3, P): hit (P,) bool, points (3, P) and unit
        outward normals (3, P) (NaN where there is no hit)."""
        radii = np.asarray(self.radii, dtype=np.float64)[:, None]
        o = (origins - np.asarray(self.center, dtype=np.float64)[:, None]) / radii
        d = directions / radii
        a, b, c = (d * d).sum(axis=0), (o * d).sum(axis=0), (o * o).sum(axis=0) - 1.0
        disc = b * b - a * c
        hit = disc >= 0.0
        root = np.sqrt(np.where(hit, disc, 0.0))
        near, far = (-b - root) / a, (-b + root) / a
        t = np.where(near > 0.0, near, far)  # a camera inside sees the far side
        hit &= t > 0.0
        t = np.where(hit, t, np.nan)
        points = origins + directions * t
        normals = (points - np.asarray(self.center, dtype=np.float64)[:, None]) / radii ** 2
        return hit, points, normals / np.sqrt((normals * normals).sum(axis=0))

    def tessellate(self, level: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """An icosphere of ``level`` subdivisions (20 4^level triangles) mapped onto the
        surface: vertices (V, 3), faces (F, 3) and the exact unit normals (V, 3) there."""
        v, f, _ = shapes.icosphere(level)
        radii = np.asarray(self.radii, dtype=np.float64)
        normals = v / radii
        return (v * radii + np.asarray(self.center, dtype=np.float64), f,
                normals / np.linalg.norm(normals, axis=1, keepdims=True))


def reference_image(surface: Ellipsoid, camera: Camera, lighting: Lighting,
                    material: Material) -> tuple[np.ndarray, np.ndarray]:
    """The exact image of ``surface``: linear RGB (H, W, 3) float32 (0 off the surface) and
    the coverage mask (H, W) bool."""
    pixel = np.arange(camera.width * camera.height)
    origins, directions = camera.rays(pixel)
    hit, points, normals = surface.intersect(origins, directions)
    color = np.asarray(material.color, dtype=np.float32)
    rgb = illuminate(points[:, hit], normals[:, hit], -directions[:, hit], color, material,
                     lighting)
    image = np.zeros((3, pixel.size), dtype=np.float32)
    image[:, hit] = rgb
    shape = (camera.height, camera.width)
    return image.reshape(3, *shape).transpose(1, 2, 0), hit.reshape(shape)
