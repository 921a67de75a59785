"""Fast Phong's sampled error estimate, for the triangles the bound does not clear: the
quadratics against the exact model at fixed points and at the highlight's peak.

Arrays are component-major with the triangle axis last (``polyshade_cli.conventions``).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from polyshade_cli.conventions import dot3, unit_columns
from polyshade_cli.pipeline.camera import Camera
from polyshade_cli.scene.model import Material
from polyshade_cli.shading.fast_phong import taylor
from polyshade_cli.shading.illumination import light_directions, power


@dataclass(frozen=True)
class Samples:
    """The points of each triangle where fast-phong's error is estimated.

    x, y : (S, n) barycentric offsets from the centroid; world : (3, S, n) the surface
    points; normal : (3, S, n) the affine normal there (not normalised); world_corners :
    (3, 3, n) (corner, component) and the affine normals' a, b, c (3, n), for placing the
    extra highlight sample.
    """

    x: np.ndarray
    y: np.ndarray
    world: np.ndarray
    normal: np.ndarray
    world_corners: np.ndarray
    a: np.ndarray
    b: np.ndarray
    c: np.ndarray

    @classmethod
    def of(cls, world, a, b, c) -> Samples:
        n = world.shape[2]
        x = np.repeat(taylor.SAMPLE_X[:, None], n, axis=1)
        y = np.repeat(taylor.SAMPLE_Y[:, None], n, axis=1)
        w = taylor.SAMPLE_BARYCENTRICS[:, :, None]
        points = sum(w[:, k] * world[k][:, None] for k in range(3))  # (3, S, n)
        normal = a[:, None] * x + b[:, None] * y + c[:, None]
        return cls(x=x, y=y, world=points, normal=normal, world_corners=world, a=a, b=b, c=c)

    def with_highlight(self, half: np.ndarray) -> Samples:
        """These samples and one more per triangle: the point where the affine normal is
        parallel to ``half`` (3, n) or (3, 1), the peak of a narrow highlight, if it lies
        inside the triangle (else the centroid again)."""
        dot = dot3

        def project(m):  # remove the component along H, (3, n)
            return m - dot(m, half) * half

        pa, pb, pc = project(self.a), project(self.b), project(self.c)
        aa, ab, bb = dot(pa, pa), dot(pa, pb), dot(pb, pb)
        det = aa * bb - ab * ab
        ok = np.abs(det) > 1e-30
        det = np.where(ok, det, 1.0)
        px = np.where(ok, (-dot(pa, pc) * bb + dot(pb, pc) * ab) / det, 0.0)
        py = np.where(ok, (-dot(pb, pc) * aa + dot(pa, pc) * ab) / det, 0.0)
        bary = np.stack([1.0 / 3.0 - px - py, px + 1.0 / 3.0, py + 1.0 / 3.0])
        inside = ok & (bary >= 0.0).all(axis=0)
        px, py = np.where(inside, px, 0.0), np.where(inside, py, 0.0)
        bary = np.where(inside, bary, 1.0 / 3.0)
        corners = self.world_corners
        world = bary[0] * corners[0] + bary[1] * corners[1] + bary[2] * corners[2]
        normal = self.a * px + self.b * py + self.c
        return replace(self, x=np.vstack([self.x, px]), y=np.vstack([self.y, py]),
                       world=np.concatenate([self.world, world[:, None]], axis=1),
                       normal=np.concatenate([self.normal, normal[:, None]], axis=1))


def light_error(light, t_d, t_s, f, half, samples: Samples, camera: Camera,
                 material: Material, scale_d: float, scale_s: float
                 ) -> tuple[np.ndarray, np.ndarray]:
    """One light's estimated fast-phong error (n,), in units of full intensity, and the
    specular jump (n,) where the terminator crosses the triangle (0 elsewhere).

    At each sample point the quadratics (with L, H and f_att of the centroid) are compared
    with the exact model there (the normalised affine normal, and L, V and f_att of that
    point), the diffuse term before its clamp and the specular one through the clamp and
    the power, weighted by kd Od Il and ks Os Il: the
    estimate covers the Taylor error and the centroid approximations together. The extra
    sample at the highlight's peak catches narrow highlights between the fixed points.
    """
    samples = samples.with_highlight(half)
    intensity = float(np.max(light.color))
    to_light, f_local = light_directions(light, samples.world)  # (3, S, n), (S, n)
    shape = samples.world.shape
    view = camera.to_viewer(samples.world.reshape(3, -1))
    view = view.reshape(shape) if view.ndim == 2 else view.reshape(3, 1, 1)
    length = np.maximum(np.sqrt(dot3(samples.normal, samples.normal)), 1e-30)
    exact_d = dot3(to_light, samples.normal) / length
    exact_s = dot3(unit_columns(to_light + view), samples.normal) / length
    quad_d = taylor.evaluate(t_d, samples.x, samples.y)
    quad_s = taylor.evaluate(t_s, samples.x, samples.y)
    # unclamped: the clamp at 0 is 1-Lipschitz, and a sample just past the terminator would
    # otherwise hide the error of the pixels just before it
    err = scale_d * intensity * np.abs(f * quad_d - f_local * exact_d)
    jump = np.zeros(len(f))
    if material.ks > 0.0:
        def spec(cos, gate, weight):
            return weight * (gate > 0) * power(np.clip(cos, 0.0, 1.0), material.ns)

        err += scale_s * intensity * np.abs(spec(quad_s, quad_d, f)
                                            - spec(exact_s, exact_d, f_local))
        # exact Phong gates the specular term by N.L > 0, a jump the quadratic moves: where
        # the terminator crosses the triangle, the jump is the highlight's size there
        signs = np.concatenate([exact_d, quad_d]) > 0.0
        crossing = signs.any(axis=0) & ~signs.all(axis=0)
        size = scale_s * intensity * f * power(np.clip(quad_s, 0.0, 1.0), material.ns).max(axis=0)
        jump = np.where(crossing, size, 0.0)
    return err.max(axis=0), jump
