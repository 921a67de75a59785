"""The Fast Phong kernel (Bishop & Weimer): per-triangle set-up, then two quadratics per
light and pixel, evaluated directly or by forward differences along scan lines.

Per triangle the set-up builds the affine normal in barycentric offsets (``taylor``), the
Taylor quadratics of the diffuse and specular cosines of each light, and decides which
triangles fall back to exact Phong: first the rigorous bound (``bound``), then, for the
triangles it does not clear, the sampled estimate (``estimate``). Arrays are component-major
with the triangle axis last (``polyshade_cli.conventions``).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np

from polyshade_cli.conventions import dot3, unit_columns
from polyshade_cli.pipeline.camera import Camera
from polyshade_cli.pipeline.interpolate import interpolate_over_faces
from polyshade_cli.pipeline.prepare import PreparedMesh
from polyshade_cli.pipeline.raster.fragments import Fragments, compact_indices
from polyshade_cli.pipeline.raster.setup import SUBPIXEL
from polyshade_cli.scene.model import Light, Material, RenderSettings
from polyshade_cli.scene.schema import setting_name
from polyshade_cli.shading.basic import (
    diffuse_colors,
    face_sides,
    shade_phong,
)
from polyshade_cli.shading.fast_phong import taylor
from polyshade_cli.shading.fast_phong.bound import Geometry, error_bound, view_turn
from polyshade_cli.shading.fast_phong.estimate import Samples, light_error
from polyshade_cli.shading.illumination import (
    Lighting,
    add_light,
    light_directions,
    power,
    start_total,
)
from polyshade_cli.shading.registry import Options, Shaded, ShadingMethod, register

REPORT_KEYS = ("triangles", "error_sampled", "fallback_clipped", "fallback_vanishing_normal",
               "fallback_taylor_error", "fallback_terminator")
"""The counts the kernel reports: triangles set up, those whose error was sampled, and the
fallbacks to exact Phong by reason."""


def shade_fast_phong(frags: Fragments, mesh: PreparedMesh, camera: Camera,
                     lighting: Lighting, material: Material,
                     options: Options) -> Shaded:
    """Fast Phong shading (Bishop & Weimer): per triangle, the diffuse cosine N.L/|N| and the
    specular cosine N.H/|N| of the screen-space affine normal expanded to second degree about
    the centroid (``taylor``), evaluated per pixel as two quadratics per light, in the
    pixel's screen-space barycentrics (the same quadratic as in pixel offsets, see
    ``taylor``).

    Local effects the method does not model are evaluated at the triangle's centroid: L and
    the attenuation of point lights, and V (so H) of a perspective viewer. Normals are
    interpolated in screen space whatever ``frags.perspective_correct`` says (the method is
    affine in screen space). Each triangle's error is bounded rigorously; where the bound
    exceeds the tolerance (``fallback_tolerance``) it is estimated at sample points instead
    (which can miss a very narrow highlight between them), and triangles whose estimate
    exceeds the tolerance, ones whose normal at the centroid vanishes and ones cut by the
    near plane are shaded with exact Phong from the same screen-space normals. The report
    counts them by reason (``REPORT_KEYS``). ``options["fast_phong_eval"]`` chooses direct
    evaluation or forward differences.
    """
    frags = replace(frags, perspective_correct=False)
    setup, report = fast_phong_setup(frags, mesh, camera, lighting, material,
                                     fallback_tolerance(options), options["fast_phong_eval"])
    # every pixel through the quadratics (finite placeholders for fallback triangles), then
    # the few fallback pixels overwritten: cheaper than splitting the fragments in two
    local = np.take(setup.lookup, frags.face)
    out = evaluate_fast_phong(frags, local, setup, mesh, material, lighting,
                              options["fast_phong_eval"])
    exact = np.take(setup.fallback, local)
    if exact.any():
        out[:, exact], _ = shade_phong(frags.select(exact), mesh, camera, lighting, material,
                                       {})
    return out, report


def fast_phong_pixel_methods(frags: Fragments, mesh: PreparedMesh, camera: Camera,
                             lighting: Lighting, material: Material, options: Options
                             ) -> tuple[tuple[str, ...], np.ndarray]:
    """Which pixels of ``frags`` ``shade_fast_phong`` shades by its quadratics (index 0,
    fast-phong) and which by its exact-Phong fallback (1, phong): the same set-up, so the
    same triangles fall back."""
    frags = replace(frags, perspective_correct=False)
    setup, _ = fast_phong_setup(frags, mesh, camera, lighting, material,
                                fallback_tolerance(options), options["fast_phong_eval"])
    exact = np.take(setup.fallback, np.take(setup.lookup, frags.face))
    return ("fast-phong", "phong"), exact.astype(np.int64)


def fallback_tolerance(options: Options) -> float:
    """The error (full intensity 1) above which a triangle falls back to exact Phong:
    ``--tolerance`` (8-bit levels) divided by 255, else ``--fps-tolerance``."""
    levels = options["tolerance"]
    return options["fast_phong_tolerance"] if levels is None else levels / 255.0


def specular_model_problem(settings: RenderSettings, material: Material) -> str | None:
    """Why fast-phong cannot shade ``material`` under ``settings``, or None: its specular
    term is Blinn's."""
    if settings.specular_model != "blinn" and material.ks > 0.0:
        return (f"{setting_name('shading')} fast-phong needs "
                f"{setting_name('specular_model')} blinn (its specular term is a quadratic "
                "in N.H)")
    return None


@dataclass(frozen=True)
class FastPhongSetup:
    """Per-triangle set-up of fast-phong for the faces present in the fragments.

    lookup : (F,) position of each mesh face among the present ones (-1 if absent).
    origin : (2, n) float32 screen centroids (forward differences only, else zeros);
    diffuse, specular : (L, 6, n) float32 quadratics per light, T0..T5 by rows, in the
    barycentric offsets for direct evaluation, in pixel offsets (``taylor.pixel_form``)
    for forward differences; weight : (L, n) float32 attenuation at the centroid;
    fallback : (n,) exact Phong instead.
    """

    lookup: np.ndarray
    origin: np.ndarray
    diffuse: np.ndarray
    specular: np.ndarray
    weight: np.ndarray
    fallback: np.ndarray


@dataclass(frozen=True)
class TriangleFrames:
    """What every light's quadratics need of the n faces present in the fragments.

    faces : (n,) the present faces; lookup : (F,) their positions (-1 if absent);
    world : (3, 3, n) (corner, component) world corners; centroid : (3, n);
    normals : (3, 3, n) corner normals, turned for back faces; a, b, c : (3, n) the affine
    normal ``A x + B y + C`` in barycentric offsets; radicand : (6, n) |N|^2's coefficients
    (``i`` set to 1 where unusable); clipped : (n,) cut by the near plane; vanishing : (n,)
    no normal at the centroid; geometry : what the bound needs.
    """

    faces: np.ndarray
    lookup: np.ndarray
    world: np.ndarray
    centroid: np.ndarray
    normals: np.ndarray
    a: np.ndarray
    b: np.ndarray
    c: np.ndarray
    radicand: np.ndarray
    clipped: np.ndarray
    vanishing: np.ndarray
    geometry: Geometry

    @property
    def usable(self) -> np.ndarray:
        """(n,) the quadratics may shade the face."""
        return ~(self.clipped | self.vanishing)


@dataclass(frozen=True)
class LightQuadratics:
    """One light's Taylor quadratics over the n faces: ``diffuse`` and ``specular`` (6, n)
    T0..T5 in barycentric offsets, the attenuation ``f`` (n,) and halfway vector ``half``
    (3, n) or (3, 1) at the centroid, and the rigorous ``bound`` (n,) on its error."""

    light: Light
    diffuse: np.ndarray
    specular: np.ndarray
    f: np.ndarray
    half: np.ndarray
    bound: np.ndarray


def fast_phong_setup(frags: Fragments, mesh: PreparedMesh, camera: Camera,
                     lighting: Lighting, material: Material, tolerance: float,
                     evaluation: str) -> tuple[FastPhongSetup, dict[str, int]]:
    """The set-up of every present face and the kernel's report: frames, each light's
    quadratics and bound, the sampled estimate where the bounds do not clear the
    ``tolerance``, the fallbacks, and the tables in ``evaluation``'s variables."""
    frames = triangle_frames(frags, mesh, camera)
    scales = term_scales(mesh, material)
    quadratics = light_quadratics(frames, camera, lighting, material, scales)
    bound = np.zeros(len(frames.faces))
    for q in quadratics:
        bound += q.bound
    # the bound clears nearly every triangle of a fine, smooth mesh; the rest get the estimate
    sampled = frames.usable & (bound > tolerance)
    error, jump = estimated_errors(frames, quadratics, sampled, camera, material, scales)
    too_large = sampled & (error + jump > tolerance)
    terminator = too_large & (jump > 0.0)
    report = dict(zip(REPORT_KEYS, (
        len(frames.faces), int(sampled.sum()), int(frames.clipped.sum()),
        int((frames.vanishing & ~frames.clipped).sum()),
        int((too_large & ~terminator).sum()), int(terminator.sum())), strict=True))
    origin, diffuse, specular = evaluation_tables(frames, quadratics, camera, evaluation)
    n = len(frames.faces)
    return FastPhongSetup(lookup=frames.lookup, origin=origin, diffuse=diffuse,
                          specular=specular,
                          weight=np.array([q.f for q in quadratics],
                                          dtype=np.float32).reshape(-1, n),
                          fallback=~frames.usable | too_large), report


def triangle_frames(frags: Fragments, mesh: PreparedMesh, camera: Camera) -> TriangleFrames:
    """Corners, normals and the affine normal's expansion of the faces present in
    ``frags``."""
    faces, lookup = compact_indices(frags.face, len(mesh.faces))
    n = len(faces)
    corners = np.take(np.ascontiguousarray(mesh.faces.T), faces, axis=1)  # (3, n)
    world = np.take(np.ascontiguousarray(mesh.vertices.T), corners, axis=1).swapaxes(0, 1)
    screen = camera.world_to_screen  # rows X, Y, Z (view depth), W
    clipped = np.logical_or.reduce([screen[2, :3] @ p + screen[2, 3] < camera.near
                                    for p in world])
    normals = (np.take(np.ascontiguousarray(mesh.vertex_normals.T, dtype=np.float64),
                       corners, axis=1).swapaxes(0, 1)
               * face_sides(frags, lookup, n))  # (corner, component, n)
    a, b, c = taylor.barycentric_normals(normals)
    radicand = taylor.radicand(a, b, c)
    vanishing = radicand[5] <= taylor.MIN_NORMAL_LENGTH2
    radicand[5, clipped | vanishing] = 1.0  # placeholders, never used for a pixel
    centroid = (world[0] + world[1] + world[2]) / 3.0  # (3, n)
    reach = np.sqrt(np.maximum.reduce([dot3(p - centroid, p - centroid) for p in world]))
    geometry = Geometry(spread=taylor.normal_spread(normals, c), reach=reach,
                        view_turn=view_turn(camera, centroid, reach))
    return TriangleFrames(faces=faces, lookup=lookup, world=world, centroid=centroid,
                          normals=normals, a=a, b=b, c=c, radicand=radicand, clipped=clipped,
                          vanishing=vanishing, geometry=geometry)


def term_scales(mesh: PreparedMesh, material: Material) -> tuple[float, float]:
    """The largest weights of the diffuse (kd Od) and specular (ks Os) terms: errors of the
    cosines times these are errors of the colour."""
    return (material.kd * float(np.max(diffuse_colors(mesh, material))),
            material.ks * float(np.max(material.specular_color)))


def light_quadratics(frames: TriangleFrames, camera: Camera, lighting: Lighting,
                     material: Material, scales: tuple[float, float]
                     ) -> list[LightQuadratics]:
    """Each light's quadratics and error bound over the faces, with L, H and f_att of the
    centroid."""
    to_viewer = camera.to_viewer(frames.centroid).reshape(3, -1)
    out = []
    for light in lighting.lights:
        to_light, f = light_directions(light, frames.centroid)  # (3, n) or (3, 1), (n,)
        sum_lv = to_light + to_viewer
        half = unit_columns(sum_lv)
        t_d, t_s = (taylor.taylor_coefficients(cosine_numerator(u, frames.a, frames.b,
                                                                 frames.c), frames.radicand)
                    for u in (to_light, half))
        bound = error_bound(light, t_d[0], t_s[0], f, frames.centroid, sum_lv,
                            frames.geometry, material, *scales)
        out.append(LightQuadratics(light=light, diffuse=t_d, specular=t_s, f=f, half=half,
                                   bound=bound))
    return out


def cosine_numerator(u: np.ndarray, a: np.ndarray, b: np.ndarray, c: np.ndarray
                     ) -> np.ndarray:
    """(3, n) coefficients (U.A, U.B, U.C) of the cosine's numerator for unit vectors U
    (3, n) or (3, 1) and the affine normals' A, B, C (3, n)."""
    return np.stack([dot3(u, m) for m in (a, b, c)])


def estimated_errors(frames: TriangleFrames, quadratics: list[LightQuadratics],
                     sampled: np.ndarray, camera: Camera, material: Material,
                     scales: tuple[float, float]) -> tuple[np.ndarray, np.ndarray]:
    """The sampled error estimate (n,) and specular jump (n,) of the faces ``sampled`` (n,)
    bool, summed over the lights (zero elsewhere)."""
    n = len(frames.faces)
    error, jump = np.zeros(n), np.zeros(n)
    if not sampled.any():
        return error, jump
    samples = Samples.of(frames.world[..., sampled], frames.a[:, sampled],
                         frames.b[:, sampled], frames.c[:, sampled])
    for q in quadratics:
        half = q.half if q.half.shape[1] == 1 else q.half[:, sampled]
        light_err, light_jump = light_error(q.light, q.diffuse[:, sampled],
                                            q.specular[:, sampled], q.f[sampled], half,
                                            samples, camera, material, *scales)
        error[sampled] += light_err  # errors of several lights add up
        jump[sampled] += light_jump
    return error, jump


def evaluation_tables(frames: TriangleFrames, quadratics: list[LightQuadratics],
                      camera: Camera, evaluation: str
                      ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The quadratics in the variables ``evaluation`` steps in: the (2, n) float32 screen
    centroids (zeros for direct evaluation) and the diffuse and specular tables (L, 6, n)
    float32 (barycentric offsets, or pixel offsets for forward differences)."""
    n = len(frames.faces)
    origin = np.zeros((2, n))
    x = y = None
    if evaluation == "forward-difference":  # scan lines step in pixels
        x, y = snapped_corners(camera.world_to_screen, frames.world, frames.clipped)
        origin = np.stack([x.mean(axis=0), y.mean(axis=0)])

    def tables(kind: str) -> np.ndarray:
        quads = [getattr(q, kind) if evaluation == "direct"
                 else taylor.pixel_form(getattr(q, kind), x, y) for q in quadratics]
        return np.array(quads, dtype=np.float32).reshape(-1, 6, n)

    return origin.astype(np.float32), tables("diffuse"), tables("specular")


def snapped_corners(screen: np.ndarray, world: np.ndarray, clipped: np.ndarray
                    ) -> tuple[np.ndarray, np.ndarray]:
    """Screen corners x, y (3, n) of triangles with world corners ``world`` (3, 3, n), as the
    rasterizer snapped them (zeros for ``clipped`` ones), from the ``world_to_screen``
    matrix."""
    hom = [screen @ np.vstack([p, np.ones(p.shape[1])]) for p in world]  # X, Y, Z, W
    with np.errstate(divide="ignore", invalid="ignore"):
        x, y = (np.stack([np.where(clipped, 0.0, h[axis] / h[3]) for h in hom])
                for axis in (0, 1))
    return np.rint(x * SUBPIXEL) / SUBPIXEL, np.rint(y * SUBPIXEL) / SUBPIXEL


def evaluate_fast_phong(frags: Fragments, local: np.ndarray, setup: FastPhongSetup,
                        mesh: PreparedMesh, material: Material, lighting: Lighting,
                        evaluation: str) -> np.ndarray:
    """Colours (3, P) of the pixels, from the per-light quadratics of their triangles
    (``local`` (P,): each pixel's triangle among the set-up's): two quadratics, a power and
    a few multiply-adds per channel and light."""
    at_pixels = quadratics_at_pixels(frags, local, setup, evaluation)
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


def quadratics_at_pixels(frags: Fragments, local: np.ndarray, setup: FastPhongSetup,
                         evaluation: str) -> Callable[[np.ndarray], np.ndarray]:
    """A function from quadratics (6, n), one per set-up triangle, to their values (P,)
    float32 at the pixels: directly from the pixels' barycentrics, or by forward differences
    along each triangle's scan-line span."""
    if evaluation == "direct":
        third = np.float32(1.0 / 3.0)
        x, y = frags.bary_screen[1] - third, frags.bary_screen[2] - third
        return lambda table: taylor.evaluate_in_place(np.take(table, local, axis=1), x, y)
    origin = np.take(setup.origin, local, axis=1)  # (2, P)
    x = (frags.pixel % frags.width).astype(np.float32) + np.float32(0.5) - origin[0]
    y = (frags.pixel // frags.width).astype(np.float32) + np.float32(0.5) - origin[1]
    return lambda table: forward_difference_at_pixels(np.take(table, local, axis=1), x, y,
                                                      frags, local)


def forward_difference_at_pixels(t: np.ndarray, x: np.ndarray, y: np.ndarray,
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
    start = taylor.evaluate(ts, xs, ys)
    step = ts[5] * (2 * xs + 1) + ts[4] * ys + ts[2]
    values = np.empty(len(order), dtype=np.float32)
    for lo, hi in length_buckets(int(extent.max(initial=1))):
        in_bucket = (extent >= lo) & (extent < hi)
        if not in_bucket.any():
            continue
        sel = np.flatnonzero(in_bucket)
        walked = taylor.forward_difference(start[sel], step[sel], 2 * ts[5, sel], hi)
        rank = np.cumsum(in_bucket) - 1
        mine = in_bucket[span]
        values[mine] = walked[rank[span[mine]], steps[mine]]
    out = np.empty_like(values)
    out[order] = values
    return out


def length_buckets(longest: int) -> list[tuple[int, int]]:
    """Half-open span-length ranges [lo, hi) doubling up to ``longest``: spans are walked in
    (n, hi) arrays, so padding stays below 2x."""
    buckets, lo = [], 1
    while lo <= longest:
        buckets.append((lo, 2 * lo))
        lo *= 2
    return buckets


register(ShadingMethod(name="fast-phong", kernel=shade_fast_phong, color="tab:red",
                      options=("fast_phong_tolerance", "fast_phong_eval", "tolerance"),
                      problem=specular_model_problem, pixel_methods=fast_phong_pixel_methods))
