"""Shading kernels: one per method, one shared signature.

Every kernel is a function ``kernel(frags, mesh, camera, lighting, material, options)`` that
returns the linear RGB colour (3, P) float32 (component-major) of the P visible pixels in
``frags``; ``frags`` refers to faces of ``mesh`` only. Kernels are pure but for the counts a
method may add to ``options.report``. Adding a method means adding its function to
``KERNELS``.

Two-sided lighting: a pixel of a back-facing face (``frags.front`` False) is shaded with its
normals negated, so open and inconsistently wound meshes show their inner side lit correctly.

Gathers use ``np.take``, several times faster than fancy indexing for these shapes.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass, field, replace

import numpy as np

from polyshade_cli import fastphong
from polyshade_cli.camera import Camera
from polyshade_cli.errors import InputError
from polyshade_cli.illumination import (
    Lighting,
    illuminate,
    light_directions,
    needs_points,
    power,
)
from polyshade_cli.prepare import PreparedMesh
from polyshade_cli.raster import SUBPIXEL, Fragments, present
from polyshade_cli.scene import Material


@dataclass(frozen=True)
class ShadingOptions:
    """Method options and the kernels' report.

    Attributes
    ----------
    fps_tolerance : fast-phong: largest estimated error (of full intensity) a triangle may
        have before it is shaded with exact Phong instead; ``inf`` turns the fallback off.
    fps_eval : fast-phong: "direct" evaluation of the quadratics, or "forward-difference"
        (the text's incremental scan-line evaluation, in float32).
    report : counts the kernels add (fast-phong: triangles and fallbacks by reason).
    """

    fps_tolerance: float = 1.0 / 255.0
    fps_eval: str = "direct"
    report: Counter = field(default_factory=Counter)


Kernel = Callable[[Fragments, PreparedMesh, Camera, Lighting, Material, ShadingOptions],
                  np.ndarray]


def diffuse_colors(mesh: PreparedMesh, material: Material) -> np.ndarray:
    """Diffuse colour Od: (3,) float32 for a mesh without vertex colours, else (V, 3) float32
    per vertex, the material colour times the vertex colours."""
    base = np.asarray(material.color, dtype=np.float32)
    return base if mesh.colors is None else mesh.colors * base


def interpolate(values: np.ndarray, corners: np.ndarray, bary: np.ndarray) -> np.ndarray:
    """Interpolate per-vertex ``values`` (C, V), component-major, over the pixels: (C, P)
    float32, from the vertex indices ``corners`` (3, P) of each pixel's face and its
    barycentrics (3, P)."""
    by_component = np.ascontiguousarray(values, dtype=np.float32)
    out = np.take(by_component, corners[0], axis=1) * bary[0]
    for k in (1, 2):
        out += np.take(by_component, corners[k], axis=1) * bary[k]
    return out


def face_corners(mesh: PreparedMesh, frags: Fragments) -> np.ndarray:
    """The vertex indices (3, P) of each pixel's face."""
    return np.take(np.ascontiguousarray(mesh.faces.T), frags.face, axis=1)


def face_sides(frags: Fragments, lookup: np.ndarray, count: int) -> np.ndarray:
    """(count,) +1 for the present faces seen from their front, -1 for those seen from the
    back (two-sided lighting turns their normals); ``lookup`` maps mesh faces to their
    position among the ``count`` present ones."""
    side = np.ones(count)
    side[lookup[frags.face[~frags.front]]] = -1.0
    return side


def shade_flat(frags: Fragments, mesh: PreparedMesh, camera: Camera, lighting: Lighting,
               material: Material, options: ShadingOptions) -> np.ndarray:
    """Constant-intensity shading: one intensity per face, evaluated at its centroid with the
    geometric face normal (turned towards the viewer), L and V at the centroid, and the mean
    of its corners' diffuse colours."""
    faces, lookup = present(frags.face, len(mesh.faces))
    corners = mesh.faces[faces]
    centroid = mesh.vertices[corners].mean(axis=1).T  # (3, n)
    to_viewer = camera.to_viewer(centroid)
    normal = (mesh.face_normals[faces] * face_sides(frags, lookup, len(faces))[:, None]
              ).T.astype(np.float32)
    od = diffuse_colors(mesh, material)
    od = od if od.ndim == 1 else od[corners].mean(axis=1).T
    intensity = illuminate(centroid, normal, to_viewer, od, material, lighting)
    return np.take(intensity, lookup[frags.face], axis=1)


def shade_gouraud(frags: Fragments, mesh: PreparedMesh, camera: Camera, lighting: Lighting,
                  material: Material, options: ShadingOptions) -> np.ndarray:
    """Intensity interpolation: the illumination model at the vertices (vertex normal, L and
    V at the vertex), intensities interpolated over the face."""
    corners = face_corners(mesh, frags)
    used, lookup = present(corners, len(mesh.vertices))
    points = mesh.vertices[used].T
    to_viewer = camera.to_viewer(points)
    normals = mesh.vertex_normals[used].T
    od = diffuse_colors(mesh, material)
    od = od if od.ndim == 1 else od[used].T
    local = lookup[corners]
    front = illuminate(points, normals, to_viewer, od, material, lighting)
    if frags.front.all():  # the usual case: no back face visible
        return interpolate(front, local, frags.bary)
    back = illuminate(points, -normals, to_viewer, od, material, lighting)
    out = np.empty((3, len(frags.face)), dtype=np.float32)
    for side, intensity in ((frags.front, front), (~frags.front, back)):
        out[:, side] = interpolate(intensity, local[:, side], frags.bary[:, side])
    return out


def shade_phong(frags: Fragments, mesh: PreparedMesh, camera: Camera, lighting: Lighting,
                material: Material, options: ShadingOptions) -> np.ndarray:
    """Normal-vector interpolation: vertex normals interpolated and renormalized per pixel,
    the illumination model at the pixel's surface point (the point under the pixel centre at
    its depth, so V and L are exact there). Where the interpolated normal vanishes (opposed
    vertex normals) the face normal is used."""
    corners = face_corners(mesh, frags)
    normals = interpolate(mesh.vertex_normals.T, corners, frags.bary)
    length = np.sqrt((normals * normals).sum(axis=0))
    degenerate = length < 1e-6
    normals[:, degenerate] = mesh.face_normals[frags.face[degenerate]].T
    length[degenerate] = 1.0
    normals *= np.where(frags.front, 1.0, -1.0).astype(np.float32) / length
    points, to_viewer = camera.unproject(frags.pixel, frags.depth, needs_points(lighting))
    od = diffuse_colors(mesh, material)
    od = od if od.ndim == 1 else interpolate(od.T, corners, frags.bary)
    return illuminate(points, normals, to_viewer, od, material, lighting)


def shade_fast_phong(frags: Fragments, mesh: PreparedMesh, camera: Camera,
                     lighting: Lighting, material: Material,
                     options: ShadingOptions) -> np.ndarray:
    """Fast Phong shading (Bishop & Weimer): per triangle, the diffuse cosine N.L/|N| and the
    specular cosine N.H/|N| of the screen-space affine normal expanded to second degree about
    the centroid (``fastphong``), evaluated per pixel as two quadratics per light.

    Local effects the method does not model are evaluated at the triangle's centroid: L and
    the attenuation of point lights, and V (so H) of a perspective viewer. Normals are
    interpolated in screen space whatever ``frags.perspective_correct`` says (the method is
    affine in screen space). Triangles whose estimated Taylor error exceeds
    ``options.fps_tolerance``, degenerate ones, ones whose normal at the centroid vanishes and
    ones cut by the near plane are shaded with exact Phong from the same screen-space
    normals; ``options.report`` counts them by reason.
    """
    if lighting.specular_model != "blinn" and material.ks > 0.0:
        raise InputError("--shading fast-phong needs --specular-model blinn (its specular "
                         "term is a quadratic in N.H)")
    frags = replace(frags, perspective_correct=False)
    setup = _fast_phong_setup(frags, mesh, camera, lighting, material, options)
    # every pixel through the quadratics (finite placeholders for fallback triangles), then
    # the few fallback pixels overwritten: cheaper than splitting the fragments in two
    local = setup.lookup[frags.face]
    out = _evaluate_fast_phong(frags, local, setup, mesh, material, lighting, options)
    exact = setup.fallback[local]
    if exact.any():
        out[:, exact] = shade_phong(frags.select(exact), mesh, camera, lighting, material,
                                    options)
    return out


@dataclass(frozen=True)
class _FastPhongSetup:
    """Per-triangle set-up of fast-phong for the faces present in the fragments.

    lookup : (F,) position of each mesh face among the present ones (-1 if absent).
    origin : (2, n) float32 screen centroids; diffuse, specular : (L, 6, n) float32 quadratics per
    light, T0..T5 by rows; weight : (L, n) float32 attenuation at the centroid;
    fallback : (n,) exact Phong instead.
    """

    lookup: np.ndarray
    origin: np.ndarray
    diffuse: np.ndarray
    specular: np.ndarray
    weight: np.ndarray
    fallback: np.ndarray


def _fast_phong_setup(frags: Fragments, mesh: PreparedMesh, camera: Camera,
                      lighting: Lighting, material: Material,
                      options: ShadingOptions) -> _FastPhongSetup:
    """Affine normals, Taylor quadratics and the error estimate of every present face."""
    faces, lookup = present(frags.face, len(mesh.faces))
    corners = mesh.faces[faces]
    world = mesh.vertices[corners]  # (n, 3, 3)
    hom = camera.project(world.reshape(-1, 3)).reshape(-1, 3, 4)
    clipped = (hom[..., 3] < camera.near).any(axis=1)
    with np.errstate(divide="ignore", invalid="ignore"):
        xy = np.where(clipped[:, None, None], 0.0, hom[..., :2] / hom[..., 2:3])
    # the corners as the rasterizer snapped them, so the normals equal Phong's barycentric ones
    xy = np.rint(xy * SUBPIXEL) / SUBPIXEL
    normals = mesh.vertex_normals[corners] * face_sides(frags, lookup, len(faces))[:, None, None]
    a, b, c, origin, area2 = fastphong.affine_normals(xy, normals)
    radicand = fastphong.radicand(a, b, c)
    degenerate = np.abs(area2) <= fastphong.MIN_AREA_PX2
    vanishing = radicand[:, 5] <= fastphong.MIN_NORMAL_LENGTH2
    usable = ~(clipped | degenerate | vanishing)
    radicand[~usable, 5] = 1.0  # placeholders, never used for a pixel
    centroid = world.mean(axis=1).T  # (3, n)
    to_viewer = camera.to_viewer(centroid).reshape(3, -1)
    samples = _Samples.of(xy, origin, world, a, b, c)
    scale_d = material.kd * float(np.max(diffuse_colors(mesh, material)))
    scale_s = material.ks * float(np.max(material.specular_color))
    diffuse, specular, weight = [], [], []
    error = np.zeros(len(faces))
    jump = np.zeros(len(faces))
    for light in lighting.lights:
        to_light, f = light_directions(light, centroid)  # (3, n), (n,)
        half = _unit_columns(to_light + to_viewer)
        num_d, num_s = (_cosine_numerator(u, a, b, c) for u in (to_light, half))
        t_d = fastphong.taylor_coefficients(num_d, radicand)
        t_s = fastphong.taylor_coefficients(num_s, radicand)
        light_error, light_jump = _light_error(light, t_d, t_s, f, half, samples, camera,
                                               material, scale_d, scale_s)
        error += light_error  # errors of several lights add up
        jump += light_jump
        diffuse.append(t_d)
        specular.append(t_s)
        weight.append(f)
    too_large = usable & (error + jump > options.fps_tolerance)
    terminator = too_large & (jump > 0.0)
    taylor = too_large & ~terminator
    fallback = ~usable | too_large
    options.report.update(triangles=len(faces), fallback_clipped=int(clipped.sum()),
                          fallback_degenerate=int((degenerate & ~clipped).sum()),
                          fallback_vanishing_normal=int((vanishing & ~degenerate
                                                         & ~clipped).sum()),
                          fallback_taylor_error=int(taylor.sum()),
                          fallback_terminator=int(terminator.sum()))

    def by_rows(quadratics):
        return (np.ascontiguousarray(np.transpose(quadratics, (0, 2, 1)), dtype=np.float32)
                if quadratics else np.zeros((0, 6, len(faces)), dtype=np.float32))

    return _FastPhongSetup(lookup=lookup, origin=np.ascontiguousarray(origin.T, np.float32),
                           diffuse=by_rows(diffuse), specular=by_rows(specular),
                           weight=np.array(weight, dtype=np.float32).reshape(-1, len(faces)),
                           fallback=fallback)


@dataclass(frozen=True)
class _Samples:
    """The points of each triangle where fast-phong's error is estimated.

    x, y : (S, n) offsets from the centroid (pixels); world : (3, S, n) the surface points;
    normal : (3, S, n) the affine normal there (not normalised); corners : (n, 3, 2) screen
    corners relative to the centroid and world_corners : (n, 3, 3), with the affine
    normals' a, b, c (n, 3), for placing the extra highlight sample.
    """

    x: np.ndarray
    y: np.ndarray
    world: np.ndarray
    normal: np.ndarray
    corners: np.ndarray
    world_corners: np.ndarray
    a: np.ndarray
    b: np.ndarray
    c: np.ndarray

    @classmethod
    def of(cls, xy, origin, world, a, b, c) -> _Samples:
        x, y = fastphong.sample_offsets(xy, origin)
        w = fastphong.SAMPLE_BARYCENTRICS[:, :, None]
        points = np.stack([sum(w[:, k] * world[:, k, axis] for k in range(3))
                           for axis in range(3)])
        normal = a.T[:, None, :] * x + b.T[:, None, :] * y + c.T[:, None, :]
        return cls(x=x, y=y, world=points, normal=normal, corners=xy - origin[:, None, :],
                   world_corners=world, a=a, b=b, c=c)

    def with_highlight(self, half: np.ndarray) -> _Samples:
        """These samples and one more per triangle: the point where the affine normal is
        parallel to ``half`` (3, n), the peak of a narrow highlight, if it lies inside the
        triangle (else the centroid again)."""
        half = np.broadcast_to(half, (3, len(self.a)))

        def project(m):  # remove the component along H, (n, 3)
            return m - np.einsum("nk,kn->n", m, half)[:, None] * half.T

        pa, pb, pc = project(self.a), project(self.b), project(self.c)
        dot = lambda u, v: np.einsum("nk,nk->n", u, v)  # noqa: E731
        aa, ab, bb = dot(pa, pa), dot(pa, pb), dot(pb, pb)
        det = aa * bb - ab * ab
        ok = np.abs(det) > 1e-30
        det = np.where(ok, det, 1.0)
        px = np.where(ok, (-dot(pa, pc) * bb + dot(pb, pc) * ab) / det, 0.0)
        py = np.where(ok, (-dot(pb, pc) * aa + dot(pa, pc) * ab) / det, 0.0)
        bary = _barycentrics_2d(self.corners, px, py)  # (n, 3)
        inside = ok & (bary >= 0.0).all(axis=1)
        px, py = np.where(inside, px, 0.0), np.where(inside, py, 0.0)
        bary = np.where(inside[:, None], bary, 1.0 / 3.0)
        world = np.einsum("nk,nkc->cn", bary, self.world_corners)
        normal = self.a.T * px + self.b.T * py + self.c.T
        return replace(self, x=np.vstack([self.x, px]), y=np.vstack([self.y, py]),
                       world=np.concatenate([self.world, world[:, None]], axis=1),
                       normal=np.concatenate([self.normal, normal[:, None]], axis=1))


def _barycentrics_2d(corners: np.ndarray, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Barycentric coordinates (n, 3) of points (x, y) (n,) in triangles ``corners``
    (n, 3, 2); rows of zero-area triangles are set to -1 (outside)."""
    (x1, y1), (x2, y2), (x3, y3) = (corners[:, k].T for k in range(3))
    det = (y2 - y3) * (x1 - x3) + (x3 - x2) * (y1 - y3)
    ok = np.abs(det) > 1e-30
    det = np.where(ok, det, 1.0)
    b1 = ((y2 - y3) * (x - x3) + (x3 - x2) * (y - y3)) / det
    b2 = ((y3 - y1) * (x - x3) + (x1 - x3) * (y - y3)) / det
    bary = np.stack([b1, b2, 1.0 - b1 - b2], axis=1)
    return np.where(ok[:, None], bary, -1.0)


def _unit_columns(v: np.ndarray) -> np.ndarray:
    """Columns of ``v`` (3, ...) scaled to unit length."""
    return v / np.maximum(np.sqrt((v * v).sum(axis=0)), 1e-30)


def _cosine_numerator(u: np.ndarray, a: np.ndarray, b: np.ndarray, c: np.ndarray
                      ) -> np.ndarray:
    """(n, 3) coefficients (U.A, U.B, U.C) of the cosine's numerator for unit vectors U
    (3, n) or (3, 1) and the affine normals' A, B, C (n, 3)."""
    u = np.broadcast_to(u, (3, len(a)))
    return np.stack([np.einsum("kn,nk->n", u, m) for m in (a, b, c)], axis=1)


def _light_error(light, t_d, t_s, f, half, samples: _Samples, camera: Camera,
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
    length = np.maximum(np.sqrt((samples.normal ** 2).sum(axis=0)), 1e-30)
    exact_d = (to_light * samples.normal).sum(axis=0) / length
    exact_s = (_unit_columns(to_light + view) * samples.normal).sum(axis=0) / length
    quad_d = fastphong.evaluate(t_d, samples.x, samples.y)
    quad_s = fastphong.evaluate(t_s, samples.x, samples.y)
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


def _evaluate_fast_phong(frags: Fragments, local: np.ndarray, setup: _FastPhongSetup,
                         mesh: PreparedMesh, material: Material, lighting: Lighting,
                         options: ShadingOptions) -> np.ndarray:
    """Colours (3, P) of the pixels, from the per-light quadratics of their triangles
    (``local`` (P,): each pixel's triangle among the set-up's)."""
    origin = np.take(setup.origin, local, axis=1)  # (2, P)
    x = (frags.pixel % frags.width).astype(np.float32) + np.float32(0.5) - origin[0]
    y = (frags.pixel // frags.width).astype(np.float32) + np.float32(0.5) - origin[1]
    n = len(frags.face)
    diffuse = np.zeros((3, n), dtype=np.float32)
    specular = np.zeros((3, n), dtype=np.float32)
    for k, light in enumerate(lighting.lights):
        color = np.asarray(light.color, dtype=np.float32)
        t_d = np.take(setup.diffuse[k], local, axis=1).T  # (P, 6) view of contiguous rows
        cos_d = _quadratic_at_pixels(t_d, x, y, frags, setup, local, options)
        f = np.take(setup.weight[k], local)
        lit = cos_d > 0.0
        w = np.maximum(cos_d, 0.0) * f
        for ch in range(3):
            diffuse[ch] += w * color[ch]
        if material.ks > 0.0:
            t_s = np.take(setup.specular[k], local, axis=1).T
            cos_s = _quadratic_at_pixels(t_s, x, y, frags, setup, local, options)
            s = power(np.clip(cos_s, 0.0, 1.0), material.ns) * lit * f
            for ch in range(3):
                specular[ch] += s * color[ch]
    od = diffuse_colors(mesh, material)
    od = (od if od.ndim == 1 else interpolate(od.T, face_corners(mesh, frags), frags.bary))
    od = np.asarray(od, dtype=np.float32).reshape(3, -1)
    ambient = (material.ka * lighting.ambient).astype(np.float32)
    os_ = material.ks * np.asarray(material.specular_color, dtype=np.float32)
    total = np.empty((3, n), dtype=np.float32)
    for ch in range(3):
        total[ch] = od[ch] * (material.kd * diffuse[ch] + ambient[ch]) + os_[ch] * specular[ch]
    return np.clip(total, 0.0, 1.0, out=total)


def _quadratic_at_pixels(t: np.ndarray, x: np.ndarray, y: np.ndarray, frags: Fragments,
                         setup: _FastPhongSetup, local: np.ndarray,
                         options: ShadingOptions) -> np.ndarray:
    """The quadratics ``t`` (P, 6) float32 at the pixels' offsets ``x``, ``y`` (P,): directly,
    or by forward differences along each triangle's scan-line span."""
    if options.fps_eval == "direct":
        return fastphong.evaluate(t, x, y)
    return _forward_difference_at_pixels(t, x, y, frags, local)


def _forward_difference_at_pixels(t: np.ndarray, x: np.ndarray, y: np.ndarray,
                                  frags: Fragments, local: np.ndarray) -> np.ndarray:
    """Each pixel's value reached by stepping along its span with two float32 additions per
    pixel (I += dI; dI += 2 T5), the span being the triangle's visible pixels in that row,
    initialised directly at its leftmost one (re-anchored at every scan line)."""
    row = frags.pixel // frags.width
    order = np.argsort(local.astype(np.int64) * (frags.height + 1) + row, kind="stable")
    key = (local.astype(np.int64) * (frags.height + 1) + row)[order]
    first = np.ones(len(order), dtype=bool)
    first[1:] = key[1:] != key[:-1]
    span = np.cumsum(first) - 1
    start_at = np.flatnonzero(first)
    xo, yo, to = x[order], y[order], t[order]
    steps = np.rint(xo - xo[start_at][span]).astype(np.int64)  # pixels are sorted by x
    last_at = np.append(start_at[1:], len(order)) - 1
    extent = steps[last_at] + 1
    xs, ys, ts = xo[start_at], yo[start_at], to[start_at]
    start = fastphong.evaluate(ts, xs, ys)
    step = ts[:, 5] * (2 * xs + 1) + ts[:, 4] * ys + ts[:, 2]
    values = np.empty(len(order), dtype=np.float32)
    for lo, hi in _length_buckets(int(extent.max(initial=1))):
        in_bucket = (extent >= lo) & (extent < hi)
        if not in_bucket.any():
            continue
        sel = np.flatnonzero(in_bucket)
        walked = fastphong.forward_difference(start[sel], step[sel], 2 * ts[sel, 5], hi)
        rank = np.cumsum(in_bucket) - 1
        mine = in_bucket[span]
        values[mine] = walked[rank[span[mine]], steps[mine]]
    out = np.empty_like(values)
    out[order] = values
    return out


def _length_buckets(longest: int) -> list[tuple[int, int]]:
    """Half-open span-length ranges [lo, hi) doubling up to ``longest``: spans are walked in
    (n, hi) arrays, so padding stays below 2x."""
    buckets, lo = [], 1
    while lo <= longest:
        buckets.append((lo, 2 * lo))
        lo *= 2
    return buckets


KERNELS: dict[str, Kernel] = {
    "flat": shade_flat,
    "gouraud": shade_gouraud,
    "phong": shade_phong,
    "fast-phong": shade_fast_phong,
}
