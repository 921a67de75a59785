"""``--shading auto``: each triangle shaded by the cheapest method whose error against exact
Phong shading (the same illumination model, the same interpolation) is provably within the
tolerance.

The ladder is flat, then Gouraud, then Phong, cheapest first: a triangle takes flat
shading where ``bounds.flat_bound`` is within the tolerance, else Gouraud where
``bounds.gouraud_bound`` is, else Phong. Fast Phong is not on it: in this NumPy
implementation its kernel, set-up included, is at best a little cheaper than Phong's
(docs/performance.md, "Shading kernels alone"), less than a split of the fragments costs
(``SPLIT_COST``). Each kernel then runs once, on the pixels of the triangles chosen for
it, where the split pays (``split_pays``); Phong shades all of them where it does not.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from polyshade_cli.conventions import dot3
from polyshade_cli.pipeline.camera import Camera
from polyshade_cli.pipeline.prepare import PreparedMesh
from polyshade_cli.pipeline.raster.fragments import Fragments
from polyshade_cli.scene.model import Material
from polyshade_cli.shading.auto.bounds import (
    Patches,
    Spread,
    gouraud_bound,
    phong_variation,
    point_shift,
    rounding_margin,
    term_jets,
)
from polyshade_cli.shading.basic import (
    diffuse_colors,
    flat_colors,
    shade_gouraud,
    shade_phong,
)
from polyshade_cli.shading.illumination import Lighting, illuminate
from polyshade_cli.shading.registry import Options, Shaded, ShadingMethod, register

LADDER = ("flat", "gouraud", "phong")
"""The methods ``auto`` chooses from, cheapest first."""

REASONS = ("flat_within_tolerance", "gouraud_within_tolerance", "phong_no_bound_held",
           "phong_vanishing_normal", "phong_small_triangle", "phong_split_would_not_pay")
"""Why a triangle took its method (the report's ``reasons``): flat's or Gouraud's bound is
within the tolerance; neither is; the interpolated normal may vanish over the triangle;
the triangle covers too few pixels for a bound to pay (``MIN_PIXELS``, ``MIN_SHARE``);
splitting the fragments between the methods would cost more than it saves
(``split_pays``: judged from a hopeful guess, a sample's bounds or every bound). The
vanishing normal and the small triangle have no bound computed."""

REASON_OF_METHOD = np.array([REASONS.index(r) for r in (
    "flat_within_tolerance", "gouraud_within_tolerance", "phong_no_bound_held")])
"""The reason of a bounded face by its method (an index in ``LADDER``)."""

GOURAUD_COST = 0.55
"""The cost of a pixel of Gouraud's kernel, in units of a pixel of Phong's with one light
(``phong_pixel_cost``): measured 0.46-0.53 on bunny.ply and the 80k icosphere with 4 x 4
samples (shade_gouraud's seconds per sample against Phong's, ``python
benchmarks/bench.py --only auto`` and a profile of it)."""

FILL_COST = 0.1
"""The cost of a pixel of a split: each fragment's method gathered, and the flat colours
of its face (all fragments at once: flat shading costs nothing more), in the same units."""

SPLIT_COST = 0.4
"""The cost of a pixel of a method that shades part of the fragments: its fragments
gathered (``Fragments.select``, 0.27 measured), its colours scattered back (0.1), in the
same units; Phong on a subset also pays its per-call table of every face."""

PAY_MARGIN = 0.1
"""The least share of Phong's cost a split must save: the bounds have cost something
already, and the costs vary by more than a tenth from run to run."""

PREVIEW_FACES = 4096
"""Above this many faces to bound, a strided sample of ``PREVIEW_SAMPLE`` of them is
bounded first, and the split given up if that sample says it would not pay
(``choose_methods``); below it the bounds' cost is mostly their fixed cost per call, which
a sample would pay again."""

PREVIEW_SAMPLE = 512
"""The faces of the preview's sample: about the fewest whose bounds cost their fixed cost
only."""

MIN_PIXELS = 32
"""The fewest pixels (samples) of a triangle for its bounds to be computed: below it they
cost more than a cheaper method could save (0.4-2.5 us a triangle, measured on bunny.ply
and the 80k icosphere, against at most one Phong pixel, about 0.06 us, a pixel saved)."""

MIN_SHARE = 0.25
"""The least share of the fragments in faces of ``MIN_PIXELS`` or more for any bound to be
tried: below it, selecting the fragments of the other methods costs more than they save,
and Phong shades them all at once."""

DEFAULT_TOLERANCE = 1.0
"""``--tolerance`` of ``auto`` when none is given, in 8-bit levels."""

MIN_NORMAL_LENGTH = 1e-3
"""The least length of the raw interpolated normal over a triangle for the bounds to be
tried (Phong falls back to the face normal below 1e-6)."""


@dataclass(frozen=True)
class Choice:
    """The method of each face of a mesh, for some fragments.

    method : (F,) int8 index in ``LADDER`` (Phong for the faces not drawn); reason : (F,)
    int8 index in ``REASONS``; flat : (3, F) float32 flat shading's colours of the faces
    that take it (zeros elsewhere), None if none does; pixels : (F,) each face's
    fragments.
    """

    method: np.ndarray
    reason: np.ndarray
    flat: np.ndarray | None
    pixels: np.ndarray

    def only_phong(self) -> bool:
        """Whether every face takes Phong (no fragment needs selecting)."""
        return self.flat is None and not (self.method == LADDER.index("gouraud")).any()

    def report(self) -> dict[str, int]:
        """The counts of ``shade_auto``'s report: triangles (drawn) and pixels by method
        under ``triangles.NAME`` and ``pixels.NAME``, triangles by reason under
        ``reasons.REASON``."""
        drawn = np.flatnonzero(self.pixels > 0)  # the drawn faces only: F may be >> P
        methods, counts = np.take(self.method, drawn), np.take(self.pixels, drawn)
        triangles = np.bincount(methods, minlength=len(LADDER))
        pixels = [counts[methods == k].sum() for k in range(len(LADDER))]
        reasons = np.bincount(np.take(self.reason, drawn), minlength=len(REASONS))
        return {
            **{f"triangles.{n}": int(c) for n, c in zip(LADDER, triangles, strict=True)},
            **{f"pixels.{n}": int(c) for n, c in zip(LADDER, pixels, strict=True)},
            **{f"reasons.{n}": int(c) for n, c in zip(REASONS, reasons, strict=True)}}


def tolerance_levels(options: Options) -> float:
    """The tolerance in 8-bit levels: ``--tolerance``, else ``DEFAULT_TOLERANCE``."""
    given = options["tolerance"]
    return DEFAULT_TOLERANCE if given is None else float(given)


def shade_auto(frags: Fragments, mesh: PreparedMesh, camera: Camera, lighting: Lighting,
               material: Material, options: Options) -> Shaded:
    """Each face's pixels shaded by its method (``choose_methods``): flat's colours of the
    faces taken as they are, Gouraud's and Phong's kernels run once each on their pixels.
    The report is ``Choice.report``'s."""
    choice = choose_methods(frags, mesh, camera, lighting, material,
                            tolerance_levels(options) / 255.0)
    if choice.only_phong():
        return shade_phong(frags, mesh, camera, lighting, material, {})[0], choice.report()
    method = np.take(choice.method, frags.face)
    if choice.flat is None:
        out = np.empty((3, len(frags.face)), dtype=np.float32)
    else:  # every pixel from its face's flat colour, then the others overwritten
        out = np.take(choice.flat, frags.face, axis=1)
    for k, kernel in ((LADDER.index("gouraud"), shade_gouraud),
                      (LADDER.index("phong"), shade_phong)):
        mine = np.flatnonzero(method == k)
        if len(mine) == len(method):
            out = kernel(frags, mesh, camera, lighting, material, {})[0]
        elif len(mine):
            colors = kernel(frags.select(mine), mesh, camera, lighting, material, {})[0]
            for row, values in zip(out, colors, strict=True):  # row by row: 3x faster
                row[mine] = values
    return out, choice.report()


def auto_pixel_methods(frags: Fragments, mesh: PreparedMesh, camera: Camera,
                       lighting: Lighting, material: Material, options: Options
                       ) -> tuple[tuple[str, ...], np.ndarray]:
    """The method ``shade_auto`` shades each pixel of ``frags`` with (the same choice)."""
    choice = choose_methods(frags, mesh, camera, lighting, material,
                            tolerance_levels(options) / 255.0)
    return LADDER, np.take(choice.method, frags.face).astype(np.int64)


def choose_methods(frags: Fragments, mesh: PreparedMesh, camera: Camera, lighting: Lighting,
                   material: Material, tolerance: float) -> Choice:
    """The cheapest method of ``LADDER`` for each face drawn in ``frags`` whose bound on
    the error against Phong is within ``tolerance`` (full intensity 1); Phong where none
    is, and where no bound is tried: faces with fewer than ``MIN_PIXELS`` fragments, and
    all faces when those with more hold under ``MIN_SHARE`` of the fragments. Phong shades
    every fragment where the cheaper methods' share would not repay the split
    (``split_pays``), judged first from a hopeful guess (``hopeful_methods``), then from the
    bounds of a strided sample of the faces when there are more than ``PREVIEW_FACES``."""
    pixels = np.bincount(frags.face, minlength=len(mesh.faces))
    method = np.full(len(pixels), LADDER.index("phong"), dtype=np.int8)
    reason = np.full(len(pixels), REASONS.index("phong_small_triangle"), dtype=np.int8)
    tried = np.flatnonzero(pixels >= MIN_PIXELS)
    if pixels[tried].sum() < MIN_SHARE * len(frags.face):
        return Choice(method=method, reason=reason, flat=None, pixels=pixels)
    back = np.zeros(len(pixels), dtype=bool)
    back[frags.face[~frags.front]] = True

    def bounded(faces: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        return bounded_methods(faces, np.where(back[faces], -1.0, 1.0), mesh, camera,
                               frags.perspective_correct, lighting, material, tolerance)

    def pays(faces: np.ndarray, methods: np.ndarray) -> bool:
        shares = np.bincount(methods, weights=pixels[faces], minlength=len(LADDER))
        scale = pixels[tried].sum() / max(pixels[faces].sum(), 1)
        return split_pays(shares * scale, len(frags.face), len(lighting.lights))

    sides = np.where(back[tried], -1.0, 1.0)
    if not pays(tried, hopeful_methods(tried, sides, mesh, camera, lighting, material,
                                       tolerance)):
        reason[tried] = REASONS.index("phong_split_would_not_pay")
        return Choice(method=method, reason=reason, flat=None, pixels=pixels)
    if len(tried) > PREVIEW_FACES:  # a strided sample first: is the split worth bounding?
        sample = tried[::len(tried) // PREVIEW_SAMPLE]
        if not pays(sample, bounded(sample)[0]):
            reason[tried] = REASONS.index("phong_split_would_not_pay")
            return Choice(method=method, reason=reason, flat=None, pixels=pixels)
    tried_method, reason[tried], colors = bounded(tried)
    method[tried] = tried_method
    if not pays(tried, tried_method):
        cheaper = tried[tried_method != LADDER.index("phong")]
        method[cheaper] = LADDER.index("phong")
        reason[cheaper] = REASONS.index("phong_split_would_not_pay")
        return Choice(method=method, reason=reason, flat=None, pixels=pixels)
    flat = None
    is_flat = tried_method == LADDER.index("flat")
    if is_flat.any():
        flat = np.zeros((3, len(pixels)), dtype=np.float32)
        flat[:, tried[is_flat]] = colors[:, is_flat]
    return Choice(method=method, reason=reason, flat=flat, pixels=pixels)


def hopeful_methods(faces: np.ndarray, sides: np.ndarray, mesh: PreparedMesh,
                    camera: Camera, lighting: Lighting, material: Material, tolerance: float
                    ) -> np.ndarray:
    """A hopeful guess (n,) at the methods of the faces ``faces`` (n,) seen from ``sides``,
    a few operations a face, to skip the bounds where even it says the split would not
    pay. Each light's terms turn with the normals' spread plus the angle the triangle
    subtends from a point light (and, for the highlight, from the eye): flat where that
    angle times the terms' weights is within the tolerance (planar faces under directional
    light; the unlit side, ambient only), Gouraud where half its square is, Phong elsewhere.
    It only ever costs savings, never accuracy: the methods come from the bounds."""
    corners = np.take(mesh.faces, faces, axis=0).T  # (3, n)
    normals = np.take(mesh.vertex_normals, corners, axis=0).transpose(0, 2, 1) * sides
    world = np.take(mesh.vertices, corners, axis=0).transpose(0, 2, 1)
    mean, centroid = normals.mean(axis=0), world.mean(axis=0)
    spread = np.sqrt(np.max([dot3(m - mean, m - mean) for m in normals], axis=0))
    reach = np.sqrt(np.max([dot3(p - centroid, p - centroid) for p in world], axis=0))

    def subtended(point: np.ndarray) -> np.ndarray:
        offset = np.asarray(point, dtype=np.float64)[:, None] - centroid
        return reach / np.maximum(np.sqrt(dot3(offset, offset)), 1e-300)

    view = 0.0 if camera.orthographic else subtended(camera.position)
    to_viewer = np.asarray(camera.to_viewer(centroid), dtype=np.float64).reshape(3, -1)
    unit = mean / np.maximum(np.sqrt(dot3(mean, mean)), 1e-300)
    color = float(np.max(diffuse_colors(mesh, material)))
    specular = material.ks * float(np.max(material.specular_color))
    ns = material.ns
    first = second = 0.0
    for light in lighting.lights:
        strength = float(np.max(light.color))
        if light.type == "directional":
            to_light = np.asarray(light.vector, dtype=np.float64)[:, None]
            turn = spread
        else:
            offset = np.asarray(light.vector, dtype=np.float64)[:, None] - centroid
            to_light = offset / np.maximum(np.sqrt(dot3(offset, offset)), 1e-300)
            turn = spread + subtended(light.vector)
        lit = dot3(unit, to_light) + 2.0 * turn > 0
        half = to_light + to_viewer
        cosine = np.clip(dot3(unit, half) / np.maximum(np.sqrt(dot3(half, half)), 1e-300),
                         1e-6, 1.0)  # the power's slope and bend at the centroid
        slope = ns * cosine ** (ns - 1.0) if ns >= 1.0 else 1.0 + ns
        bend = slope + ns * abs(ns - 1.0) * cosine ** (ns - 2.0) if ns >= 2.0 else slope
        diffuse = np.where(lit, strength * material.kd * color, 0.0)
        highlight = np.where(lit, strength * specular, 0.0)
        first = first + diffuse * turn + highlight * slope * (turn + view)
        second = second + 0.5 * (diffuse * turn ** 2 + highlight * bend * (turn + view) ** 2)
    guess = np.full(len(faces), LADDER.index("phong"), dtype=np.int8)
    guess[second <= tolerance] = LADDER.index("gouraud")
    guess[first <= tolerance] = LADDER.index("flat")
    return guess


def phong_pixel_cost(lights: int) -> float:
    """The cost of a pixel of Phong's kernel with ``lights`` lights, 1 for one light: the
    normal's interpolation and the unprojection once, the illumination per light."""
    return 0.45 + 0.55 * lights


def split_pays(tried_pixels: np.ndarray, total: int, lights: int) -> bool:
    """Whether shading the fragments by their methods, ``tried_pixels`` (3,) of ``total``
    taking flat, Gouraud and Phong by their bounds (the others Phong), costs less than
    Phong on all of them by ``PAY_MARGIN`` at least (``GOURAUD_COST``, ``FILL_COST``,
    ``SPLIT_COST``)."""
    phong = phong_pixel_cost(lights)
    counts = dict(zip(LADDER, tried_pixels, strict=True))
    counts["phong"] += total - tried_pixels.sum()
    if counts["phong"] >= total:
        return False
    cost = FILL_COST * total
    for name, per_pixel in (("gouraud", GOURAUD_COST), ("phong", phong)):
        if counts[name]:
            cost += (per_pixel + (SPLIT_COST if counts[name] < total else 0.0)) * counts[name]
    return cost < (1.0 - PAY_MARGIN) * phong * total


def bounded_methods(faces: np.ndarray, sides: np.ndarray, mesh: PreparedMesh, camera: Camera,
                    perspective_correct: bool, lighting: Lighting, material: Material,
                    tolerance: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """For the faces ``faces`` (n,) seen from ``sides`` (n,): each one's method and reason
    (n,) from the bounds, and flat shading's colours (3, n) float32 where it takes flat
    (zeros elsewhere: flat colours are only computed where the bound may hold)."""
    patches, depths = triangle_patches(faces, sides, mesh, camera, material)
    to_viewer = camera.to_viewer(patches.centroid)
    centre = illuminate(patches.centroid, patches.normal.astype(np.float32), to_viewer,
                        patches.colors, material, lighting)
    margin = rounding_margin(lighting, material, float(np.max(patches.color_top)))
    usable = patches.shortest_normal > 0.0
    flat = np.zeros((3, len(faces)), dtype=np.float32)
    # the bounds are infinite where they do not hold, and 0 x inf (NaN) is read as inf
    with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
        terms = term_jets(patches, to_viewer,
                          None if camera.orthographic else camera.position, lighting,
                          material)
        # flat's bound is its colour's distance from Phong's at the centroid plus Phong's
        # variation: the colours are only computed where the variation leaves room
        variation = phong_variation(terms, patches.spread) + margin
        flat_ok = usable & (variation <= tolerance)
        if flat_ok.any():
            some = np.flatnonzero(flat_ok)
            flat[:, some] = flat_colors(faces[some], sides[some], mesh, camera, lighting,
                                        material)
            flat_ok[some] = (np.abs(flat[:, some] - centre[:, some]).max(axis=0)
                             + variation[some] <= tolerance)
            flat[:, some[~flat_ok[some]]] = 0.0
        shift = 0.0
        if not camera.orthographic and not perspective_correct:
            shift = point_shift(depths, patches.spread.point)
        gouraud_ok = (usable & ~flat_ok
                      & (gouraud_bound(terms, patches.spread, centre, shift) + margin
                         <= tolerance))
    method = np.full(len(faces), LADDER.index("phong"), dtype=np.int8)
    method[gouraud_ok] = LADDER.index("gouraud")
    method[flat_ok] = LADDER.index("flat")
    reason = np.where(usable, REASON_OF_METHOD[method],
                      REASONS.index("phong_vanishing_normal"))
    return method, reason, flat


def triangle_patches(faces: np.ndarray, sides: np.ndarray, mesh: PreparedMesh,
                     camera: Camera, material: Material) -> tuple[Patches, np.ndarray]:
    """What the bounds need of the faces ``faces`` (n,) seen from ``sides`` (n,)
    (``bounds.Patches``), and their corners' view depths (3, n)."""
    # rows gathered first: no pass over the whole mesh (this runs once per band of samples)
    corners = np.take(mesh.faces, faces, axis=0).T  # (3, n)
    world = np.take(mesh.vertices, corners, axis=0).transpose(0, 2, 1)  # (corner, comp, n)
    normals = np.take(mesh.vertex_normals, corners, axis=0).transpose(0, 2, 1) * sides
    mean = normals.mean(axis=0)
    length = np.sqrt(dot3(mean, mean))
    normal_spread = np.sqrt(np.max([dot3(m - mean, m - mean) for m in normals], axis=0))
    with np.errstate(invalid="ignore", divide="ignore"):
        unit = np.nan_to_num(mean / length)
    # |N| >= N . u for the unit mean u, and N . u is smallest at a corner
    shortest = np.min([dot3(m, unit) for m in normals], axis=0)
    centroid = world.mean(axis=0)
    reach = np.sqrt(np.max([dot3(p - centroid, p - centroid) for p in world], axis=0))
    od = diffuse_colors(mesh, material).astype(np.float64)
    if od.ndim == 1:
        colors, color_spread, color_top = od, 0.0, float(od.max())
    else:
        corner_od = np.take(od, corners, axis=0).transpose(0, 2, 1)
        colors = corner_od.mean(axis=0)
        color_spread = np.sqrt(np.max([dot3(c - colors, c - colors) for c in corner_od],
                                      axis=0))
        color_top = corner_od.max(axis=(0, 1))
    patches = Patches(corners=world, centroid=centroid,
                      plane=np.ascontiguousarray(mesh.face_normals[faces].T),
                      normal=unit,
                      shortest_normal=np.where(shortest > MIN_NORMAL_LENGTH, shortest, 0.0),
                      spread=Spread(normal=normal_spread, point=reach, color=color_spread),
                      color_top=color_top, colors=colors.astype(np.float32))
    screen = camera.world_to_screen  # row 2: the view depth
    return patches, np.stack([screen[2, :3] @ p + screen[2, 3] for p in world])


register(ShadingMethod(name="auto", kernel=shade_auto, color="tab:purple",
                       options=("tolerance",), pixel_methods=auto_pixel_methods))
