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
    add_light,
    attenuation,
    illuminate,
    light_directions,
    needs_points,
    power,
    start_total,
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


def interpolate_over_faces(values: np.ndarray, faces: np.ndarray, face: np.ndarray,
                           bary: np.ndarray) -> np.ndarray:
    """Per-vertex ``values`` (C, V), component-major, interpolated over pixels: (C, P)
    float32, from the pixels' faces ``face`` (P,) (rows of ``faces`` (F, 3)) and barycentrics
    (3, P), through a (3 C, F) table of each face's corner values: one gather per row by the
    pixels' faces, instead of gathering the corners' vertex indices first."""
    table = np.take(np.ascontiguousarray(values, dtype=np.float32), faces.T, axis=1)
    table = table.transpose(1, 0, 2).reshape(-1, len(faces))  # row k C + c: corner k
    c = len(values)
    out = np.take(table[:c], face, axis=1) * bary[0]
    for k in (1, 2):
        out += np.take(table[k * c:(k + 1) * c], face, axis=1) * bary[k]
    return out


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
    faces, face_lookup = present(frags.face, len(mesh.faces))
    corners = mesh.faces[faces]  # (n, 3), only the faces drawn
    used, lookup = present(corners, len(mesh.vertices))
    points = mesh.vertices[used].T
    to_viewer = camera.to_viewer(points)
    normals = mesh.vertex_normals[used].T
    od = diffuse_colors(mesh, material)
    od = od if od.ndim == 1 else od[used].T
    local_faces = np.take(lookup, corners)
    face = np.take(face_lookup, frags.face)
    front = illuminate(points, normals, to_viewer, od, material, lighting)
    if frags.front.all():  # the usual case: no back face visible
        return interpolate_over_faces(front, local_faces, face, frags.bary)
    back = illuminate(points, -normals, to_viewer, od, material, lighting)
    out = np.empty((3, len(frags.face)), dtype=np.float32)
    for side, intensity in ((frags.front, front), (~frags.front, back)):
        out[:, side] = interpolate_over_faces(intensity, local_faces, face[side],
                                              frags.bary[:, side])
    return out


def shade_phong(frags: Fragments, mesh: PreparedMesh, camera: Camera, lighting: Lighting,
                material: Material, options: ShadingOptions) -> np.ndarray:
    """Normal-vector interpolation: vertex normals interpolated and renormalized per pixel,
    the illumination model at the pixel's surface point (the point under the pixel centre at
    its depth, so V and L are exact there). Where the interpolated normal vanishes (opposed
    vertex normals) the face normal is used."""
    normals = interpolate_over_faces(mesh.vertex_normals.T, mesh.faces, frags.face, frags.bary)
    length = np.sqrt((normals * normals).sum(axis=0))
    degenerate = length < 1e-6
    normals[:, degenerate] = mesh.face_normals[frags.face[degenerate]].T
    length[degenerate] = 1.0
    normals *= np.where(frags.front, 1.0, -1.0).astype(np.float32) / length
    points, to_viewer = camera.unproject(frags.pixel, frags.depth, needs_points(lighting))
    od = diffuse_colors(mesh, material)
    od = od if od.ndim == 1 else interpolate_over_faces(od.T, mesh.faces, frags.face,
                                                        frags.bary)
    return illuminate(points, normals, to_viewer, od, material, lighting)


def shade_fast_phong(frags: Fragments, mesh: PreparedMesh, camera: Camera,
                     lighting: Lighting, material: Material,
                     options: ShadingOptions) -> np.ndarray:
    """Fast Phong shading (Bishop & Weimer): per triangle, the diffuse cosine N.L/|N| and the
    specular cosine N.H/|N| of the screen-space affine normal expanded to second degree about
    the centroid (``fastphong``), evaluated per pixel as two quadratics per light, in the
    pixel's screen-space barycentrics (the same quadratic as in pixel offsets, see
    ``fastphong``).

    Local effects the method does not model are evaluated at the triangle's centroid: L and
    the attenuation of point lights, and V (so H) of a perspective viewer. Normals are
    interpolated in screen space whatever ``frags.perspective_correct`` says (the method is
    affine in screen space). Each triangle's error is bounded rigorously; where the bound
    exceeds ``options.fps_tolerance`` it is estimated at sample points instead (which can
    miss a very narrow highlight between them), and triangles whose estimate exceeds the
    tolerance, ones whose normal at the centroid vanishes and ones cut by the near plane are
    shaded with exact Phong from the same screen-space normals; ``options.report`` counts
    them by reason.
    """
    if lighting.specular_model != "blinn" and material.ks > 0.0:
        raise InputError("--shading fast-phong needs --specular-model blinn (its specular "
                         "term is a quadratic in N.H)")
    frags = replace(frags, perspective_correct=False)
    setup = _fast_phong_setup(frags, mesh, camera, lighting, material, options)
    # every pixel through the quadratics (finite placeholders for fallback triangles), then
    # the few fallback pixels overwritten: cheaper than splitting the fragments in two
    local = np.take(setup.lookup, frags.face)
    out = _evaluate_fast_phong(frags, local, setup, mesh, material, lighting, options)
    exact = np.take(setup.fallback, local)
    if exact.any():
        out[:, exact] = shade_phong(frags.select(exact), mesh, camera, lighting, material,
                                    options)
    return out


@dataclass(frozen=True)
class _FastPhongSetup:
    """Per-triangle set-up of fast-phong for the faces present in the fragments.

    lookup : (F,) position of each mesh face among the present ones (-1 if absent).
    origin : (2, n) float32 screen centroids (forward differences only, else zeros);
    diffuse, specular : (L, 6, n) float32 quadratics per light, T0..T5 by rows, in the
    barycentric offsets for direct evaluation, in pixel offsets (``fastphong.pixel_form``)
    for forward differences; weight : (L, n) float32 attenuation at the centroid;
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
    """Normals in barycentric offsets, Taylor quadratics and the error of every present
    face: first a cheap rigorous bound (``_error_bound``), then, for the faces it does not
    clear, the sampled estimate (``_light_error``). Arrays are component-major, the face axis
    last."""
    faces, lookup = present(frags.face, len(mesh.faces))
    n = len(faces)
    corners = np.take(np.ascontiguousarray(mesh.faces.T), faces, axis=1)  # (3, n)
    world = np.take(np.ascontiguousarray(mesh.vertices.T), corners, axis=1).swapaxes(0, 1)
    screen = camera.world_to_screen  # rows X, Y, Z (view depth), W
    clipped = np.logical_or.reduce([screen[2, :3] @ p + screen[2, 3] < camera.near
                                    for p in world])
    normals = (np.take(np.ascontiguousarray(mesh.vertex_normals.T, dtype=np.float64),
                       corners, axis=1).swapaxes(0, 1)
               * face_sides(frags, lookup, n))  # (corner, component, n)
    a, b, c = fastphong.barycentric_normals(normals)
    radicand = fastphong.radicand(a, b, c)
    vanishing = radicand[5] <= fastphong.MIN_NORMAL_LENGTH2
    usable = ~(clipped | vanishing)
    radicand[5, ~usable] = 1.0  # placeholders, never used for a pixel
    centroid = (world[0] + world[1] + world[2]) / 3.0  # (3, n)
    reach = np.sqrt(np.maximum.reduce([fastphong.dot3(p - centroid, p - centroid)
                                       for p in world]))
    geometry = _Geometry(spread=fastphong.normal_spread(normals, c), reach=reach,
                         view_turn=_view_turn(camera, centroid, reach))
    to_viewer = camera.to_viewer(centroid).reshape(3, -1)
    scale_d = material.kd * float(np.max(diffuse_colors(mesh, material)))
    scale_s = material.ks * float(np.max(material.specular_color))
    bound = np.zeros(n)
    per_light = []
    for light in lighting.lights:
        to_light, f = light_directions(light, centroid)  # (3, n) or (3, 1), (n,)
        sum_lv = to_light + to_viewer
        half = _unit_columns(sum_lv)
        t_d, t_s = (fastphong.taylor_coefficients(_cosine_numerator(u, a, b, c), radicand)
                    for u in (to_light, half))
        bound += _error_bound(light, t_d[0], t_s[0], f, centroid, sum_lv, geometry,
                              material, scale_d, scale_s)
        per_light.append((light, t_d, t_s, f, half))
    # the bound clears nearly every triangle of a fine, smooth mesh; the rest get the estimate
    sampled = usable & (bound > options.fps_tolerance)
    error, jump = np.zeros(n), np.zeros(n)
    if sampled.any():
        samples = _Samples.of(world[..., sampled], a[:, sampled], b[:, sampled],
                              c[:, sampled])
        for light, t_d, t_s, f, half in per_light:
            half = half if half.shape[1] == 1 else half[:, sampled]
            light_error, light_jump = _light_error(light, t_d[:, sampled], t_s[:, sampled],
                                                   f[sampled], half, samples, camera,
                                                   material, scale_d, scale_s)
            error[sampled] += light_error  # errors of several lights add up
            jump[sampled] += light_jump
    too_large = sampled & (error + jump > options.fps_tolerance)
    terminator = too_large & (jump > 0.0)
    options.report.update(triangles=n, error_sampled=int(sampled.sum()),
                          fallback_clipped=int(clipped.sum()),
                          fallback_vanishing_normal=int((vanishing & ~clipped).sum()),
                          fallback_taylor_error=int((too_large & ~terminator).sum()),
                          fallback_terminator=int(terminator.sum()))
    origin = np.zeros((2, n))
    if options.fps_eval == "forward-difference":  # scan lines step in pixels
        x, y = _snapped_corners(screen, world, clipped)
        origin = np.stack([x.mean(axis=0), y.mean(axis=0)])

    def tables(k: int) -> np.ndarray:  # (L, 6, n) float32, in the evaluation's variables
        quadratics = [p[k] if options.fps_eval == "direct" else fastphong.pixel_form(p[k], x, y)
                      for p in per_light]
        return np.array(quadratics, dtype=np.float32).reshape(-1, 6, n)

    return _FastPhongSetup(lookup=lookup, origin=origin.astype(np.float32),
                           diffuse=tables(1), specular=tables(2),
                           weight=np.array([p[3] for p in per_light],
                                           dtype=np.float32).reshape(-1, n),
                           fallback=~usable | too_large)


def _snapped_corners(screen: np.ndarray, world: np.ndarray, clipped: np.ndarray
                     ) -> tuple[np.ndarray, np.ndarray]:
    """Screen corners x, y (3, n) of triangles with world corners ``world`` (3, 3, n), as the
    rasterizer snapped them (zeros for ``clipped`` ones), from the ``world_to_screen``
    matrix."""
    hom = [screen @ np.vstack([p, np.ones(p.shape[1])]) for p in world]  # X, Y, Z, W
    with np.errstate(divide="ignore", invalid="ignore"):
        x, y = (np.stack([np.where(clipped, 0.0, h[axis] / h[3]) for h in hom])
                for axis in (0, 1))
    return np.rint(x * SUBPIXEL) / SUBPIXEL, np.rint(y * SUBPIXEL) / SUBPIXEL


@dataclass(frozen=True)
class _Geometry:
    """What the error bound needs of each triangle (n,): the normal ``spread``
    (``fastphong.normal_spread``), the world ``reach`` of its corners from its centroid, and
    ``view_turn``, how far V turns over it (radians; 0 for an orthographic viewer)."""

    spread: np.ndarray
    reach: np.ndarray
    view_turn: np.ndarray


def _view_turn(camera: Camera, centroid: np.ndarray, reach: np.ndarray) -> np.ndarray:
    """How far (radians, (n,)) the view vector V turns over each triangle."""
    if camera.orthographic:
        return np.zeros(len(reach))
    distance = np.sqrt(((camera.position[:, None] - centroid) ** 2).sum(axis=0))
    return fastphong.turn_bound(reach, distance)


def _error_bound(light, cos_d: np.ndarray, cos_s: np.ndarray, f: np.ndarray,
                 centroid: np.ndarray, sum_lv: np.ndarray, geometry: _Geometry,
                 material: Material, scale_d: float, scale_s: float) -> np.ndarray:
    """An upper bound (n,) on one light's fast-phong error (units of full intensity) over
    each triangle, from the quadratics' values at the centroid ``cos_d`` = N.L / |N| and
    ``cos_s`` = N.H / |N| (T0), the attenuation ``f`` there, L + V there ``sum_lv`` (3, n)
    or (3, 1), and ``geometry``. Infinite where the normals spread too widely for the
    expansion to converge.

    Three effects: the Taylor remainder (``fastphong.taylor_error_bound``, for any unit
    vector), L, V and f_att varying over the triangle while the quadratics use the
    centroid's, and, for the specular term, the power's slope ns x^(ns-1) over the range of
    the cosines, or that range itself where the terminator may cross the triangle (the
    N.L > 0 gates of the two may then differ).
    """
    spread = geometry.spread
    taylor = fastphong.taylor_error_bound(spread)
    normal_turn = np.arcsin(np.minimum(spread, 1.0))
    intensity = float(np.max(light.color))
    if light.type == "directional":
        light_turn, f_range = np.zeros(len(f)), np.zeros(len(f))
    else:
        position = np.asarray(light.vector, dtype=np.float64)[:, None]
        distance = np.sqrt(fastphong.dot3(position - centroid, position - centroid))
        light_turn = fastphong.turn_bound(geometry.reach, distance)
        near = attenuation(light, np.maximum(distance - geometry.reach, 0.0))
        far = attenuation(light, distance + geometry.reach)
        f_range = np.maximum(near - f, f - far)  # f_att falls with distance
    if scale_d * intensity > 0.0:
        bound = scale_d * intensity * (f * _cosine_gap(cos_d, taylor, normal_turn, light_turn)
                                       + f_range)
    else:  # no diffuse term (and no 0 x inf where the expansion diverges)
        bound = np.zeros(len(f))
    if material.ks == 0.0:
        return bound
    length = np.sqrt(fastphong.dot3(sum_lv, sum_lv))
    half_turn = fastphong.turn_bound(light_turn + geometry.view_turn, length)
    angle = np.arccos(np.clip(cos_s, -1.0, 1.0))  # between C and H at the centroid
    gap = _cosine_gap(cos_s, taylor, normal_turn, half_turn)
    top = np.clip(np.cos(np.maximum(angle - normal_turn - half_turn, 0.0)) + gap, 0.0, 1.0)
    ns = material.ns
    if ns >= 1.0:
        below_peak = top ** (ns - 1.0)
        slope, peak = ns * below_peak * gap, below_peak * top
    else:  # x^ns is not Lipschitz at 0, but |x^ns - y^ns| <= |x - y|^ns
        slope = gap ** ns if ns > 0.0 else np.zeros(len(f))
        peak = top ** ns
    # both specular terms lie in [0, f top^ns], whatever their N.L > 0 gates say; where
    # the gates agree over the whole triangle (both cosines of N.L stay within ``margin`` of
    # the centroid's value) the slope bound applies too
    peak = (f + f_range) * peak
    with np.errstate(divide="ignore"):
        margin = np.where(spread < 1.0, spread + 2.0 * spread ** 2
                          / np.maximum(1.0 - spread, 0.0), np.inf) + light_turn
    lit, dark = cos_d > margin, cos_d < -margin
    specular = np.where(lit, np.minimum(f * slope + f_range, peak), np.where(dark, 0.0, peak))
    # where the expansion diverges its quadratic is not bounded by the peak either
    return np.where(np.isfinite(taylor), bound + scale_s * intensity * specular, np.inf)


def _cosine_gap(cosine: np.ndarray, taylor: np.ndarray, normal_turn: np.ndarray,
                turn: np.ndarray) -> np.ndarray:
    """A bound (n,) on |quadratic - exact U'.N / |N|| over a triangle, where the quadratic
    expands the cosine with the centroid's unit vector U (``cosine`` = its value at the
    centroid) and U' is within ``turn`` radians of U at every point: the Taylor remainder
    plus the turn. As U and U' are unit vectors, turning U by t changes N.U by at most
    ``t^2 / 2 + sin(angle(N, U)) t``, so near a highlight's peak (or for light falling
    straight on) the centroid's vector costs little; the angle between the normal and U
    is within ``normal_turn`` of the centroid's."""
    angle = np.arccos(np.clip(cosine, -1.0, 1.0))
    sine = np.sin(np.minimum(angle + normal_turn, np.pi / 2))
    return taylor + turn * turn / 2 + sine * turn


@dataclass(frozen=True)
class _Samples:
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
    def of(cls, world, a, b, c) -> _Samples:
        n = world.shape[2]
        x = np.repeat(fastphong.SAMPLE_X[:, None], n, axis=1)
        y = np.repeat(fastphong.SAMPLE_Y[:, None], n, axis=1)
        w = fastphong.SAMPLE_BARYCENTRICS[:, :, None]
        points = sum(w[:, k] * world[k][:, None] for k in range(3))  # (3, S, n)
        normal = a[:, None] * x + b[:, None] * y + c[:, None]
        return cls(x=x, y=y, world=points, normal=normal, world_corners=world, a=a, b=b, c=c)

    def with_highlight(self, half: np.ndarray) -> _Samples:
        """These samples and one more per triangle: the point where the affine normal is
        parallel to ``half`` (3, n) or (3, 1), the peak of a narrow highlight, if it lies
        inside the triangle (else the centroid again)."""
        dot = fastphong.dot3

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


def _unit_columns(v: np.ndarray) -> np.ndarray:
    """Columns of ``v`` (3, ...) scaled to unit length."""
    return v / np.maximum(np.sqrt(fastphong.dot3(v, v)), 1e-30)


def _cosine_numerator(u: np.ndarray, a: np.ndarray, b: np.ndarray, c: np.ndarray
                      ) -> np.ndarray:
    """(3, n) coefficients (U.A, U.B, U.C) of the cosine's numerator for unit vectors U
    (3, n) or (3, 1) and the affine normals' A, B, C (3, n)."""
    return np.stack([fastphong.dot3(u, m) for m in (a, b, c)])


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
    length = np.maximum(np.sqrt(fastphong.dot3(samples.normal, samples.normal)), 1e-30)
    exact_d = fastphong.dot3(to_light, samples.normal) / length
    exact_s = fastphong.dot3(_unit_columns(to_light + view), samples.normal) / length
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
    (``local`` (P,): each pixel's triangle among the set-up's): two quadratics, a power and
    a few multiply-adds per channel and light."""
    at_pixels = _quadratics_at_pixels(frags, local, setup, options)
    od = diffuse_colors(mesh, material)
    if od.ndim == 2:
        od = interpolate_over_faces(od.T, mesh.faces, frags.face, frags.bary)
    total = start_total(od, material, lighting, len(frags.face))
    for k, light in enumerate(lighting.lights):
        f = np.take(setup.weight[k], local) if light.type == "point" else None
        cos_d = at_pixels(setup.diffuse[k])
        specular = None
        if material.ks > 0.0:
            cos_s = at_pixels(setup.specular[k])
            specular = power(np.clip(cos_s, 0.0, 1.0, out=cos_s), material.ns)
            specular *= cos_d > 0.0  # no highlight on the unlit side
            if f is not None:
                specular *= f
        add_light(total, od, cos_d if f is None else cos_d * f, specular, light, material)
    return np.minimum(total, np.float32(1.0), out=total)  # every term is >= 0


def _quadratics_at_pixels(frags: Fragments, local: np.ndarray, setup: _FastPhongSetup,
                          options: ShadingOptions) -> Callable[[np.ndarray], np.ndarray]:
    """A function from quadratics (6, n), one per set-up triangle, to their values (P,)
    float32 at the pixels: directly from the pixels' barycentrics, or by forward differences
    along each triangle's scan-line span."""
    if options.fps_eval == "direct":
        third = np.float32(1.0 / 3.0)
        x, y = frags.bary_screen[1] - third, frags.bary_screen[2] - third
        return lambda table: fastphong.evaluate_in_place(np.take(table, local, axis=1), x, y)
    origin = np.take(setup.origin, local, axis=1)  # (2, P)
    x = (frags.pixel % frags.width).astype(np.float32) + np.float32(0.5) - origin[0]
    y = (frags.pixel // frags.width).astype(np.float32) + np.float32(0.5) - origin[1]
    return lambda table: _forward_difference_at_pixels(np.take(table, local, axis=1), x, y,
                                                       frags, local)


def _forward_difference_at_pixels(t: np.ndarray, x: np.ndarray, y: np.ndarray,
                                  frags: Fragments, local: np.ndarray) -> np.ndarray:
    """The quadratics ``t`` (6, P), one per pixel, in pixel offsets ``x``, ``y`` (P,) from
    their triangle's centroid: each pixel's value reached by stepping along its span with
    two float32 additions per pixel (I += dI; dI += 2 T5), the span being the triangle's
    visible pixels in that row, initialised directly at its leftmost one (re-anchored at
    every scan line)."""
    row = frags.pixel // frags.width
    order = np.argsort(local.astype(np.int64) * (frags.height + 1) + row, kind="stable")
    key = (local.astype(np.int64) * (frags.height + 1) + row)[order]
    first = np.ones(len(order), dtype=bool)
    first[1:] = key[1:] != key[:-1]
    span = np.cumsum(first) - 1
    start_at = np.flatnonzero(first)
    xo, yo, to = x[order], y[order], t[:, order]
    steps = np.rint(xo - xo[start_at][span]).astype(np.int64)  # pixels are sorted by x
    last_at = np.append(start_at[1:], len(order)) - 1
    extent = steps[last_at] + 1
    xs, ys, ts = xo[start_at], yo[start_at], to[:, start_at]
    start = fastphong.evaluate(ts, xs, ys)
    step = ts[5] * (2 * xs + 1) + ts[4] * ys + ts[2]
    values = np.empty(len(order), dtype=np.float32)
    for lo, hi in _length_buckets(int(extent.max(initial=1))):
        in_bucket = (extent >= lo) & (extent < hi)
        if not in_bucket.any():
            continue
        sel = np.flatnonzero(in_bucket)
        walked = fastphong.forward_difference(start[sel], step[sel], 2 * ts[5, sel], hi)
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
