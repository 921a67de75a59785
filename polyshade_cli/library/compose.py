"""The renderer's core: composes the pipeline stages and the shading methods for a whole
scene.

load -> prepare -> camera and projection -> clip -> rasterize -> interpolate and shade ->
composite, each object shaded by its registered method (``shading.METHODS``). It sits in the
library, above ``shading/``, so that every module of ``pipeline/`` stays below the methods.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from polyshade_cli.conventions import unit_vector
from polyshade_cli.io.mesh import load_mesh
from polyshade_cli.io.meshdata import MeshData
from polyshade_cli.pipeline.camera import Camera, build_camera
from polyshade_cli.pipeline.clip import clip_triangles
from polyshade_cli.pipeline.composite import (
    CHANNEL_MEANINGS,
    ColorImage,
    band_rows,
    box_filtered,
    data_channels,
    depth_image,
    representative_fragments,
)
from polyshade_cli.pipeline.prepare import PreparedMesh, mesh_of_faces, prepare_mesh
from polyshade_cli.pipeline.raster.fragments import (
    Fragments,
    concatenate_fragments,
    visible_fragments,
)
from polyshade_cli.pipeline.raster.setup import RasterSetup, setup_triangles
from polyshade_cli.pipeline.transform import object_transform, transform_mesh
from polyshade_cli.scene.model import DEFAULT_AMBIENT, Light, Material, Scene, SceneObject
from polyshade_cli.shading import METHODS, ShadingMethod
from polyshade_cli.shading.illumination import Lighting


@dataclass(frozen=True)
class RenderResult:
    """A rendered image with what was measured on the way.

    Attributes
    ----------
    color : the colour, linear RGBA (``composite.ColorImage``: ``rgba`` the (H, W, 4)
        float32 image, ``levels`` a PNG's encoded pixels).
    depth : (H, W) float32 view depth, +inf where nothing is drawn (None where it was not
        asked for: ``render_view``'s ``depth``).
    camera : the camera used.
    triangles : counts of input faces: ``input``; ``rasterized`` (reached the rasterizer with
        a pixel centre in their box);
        ``skipped_degenerate`` (zero area); ``clipped`` (cut by the near plane or the guard
        band); ``outside`` (wholly behind the camera or beyond the guard band); and of the
        triangles after clipping: ``skipped_subpixel`` (snapped to zero area: smaller than the
        1/256-pixel grid or edge-on), ``skipped_no_pixel`` (no pixel centre in their box) and
        ``culled`` (back faces, with back-face culling).
    timings_s : seconds per stage: ``load``, ``prepare``, ``raster`` (projection, clipping
        and rasterization), ``shade`` (shading and compositing); a stage shared by several
        images (``render_view``) counts in the first of them.
    shading_reports : the counts each method's kernel reported, by method name, summed over
        the objects it shaded (fast-phong: triangles and fallbacks); methods that reported
        nothing are absent.
    channels : the data channels asked for (``[render] aov``): (EXR channel name, (H, W)
        float32 plane) pairs, ``composite.data_channels``.
    method_map : (H, W, 3) uint8 sRGB, each pixel in its method's colour
        (``method_map``), or None where it was not asked for.
    """

    color: ColorImage
    depth: np.ndarray | None
    camera: Camera
    triangles: dict[str, int]
    timings_s: dict[str, float]
    shading_reports: dict[str, dict[str, int]]
    channels: list[tuple[str, np.ndarray]] = field(default_factory=list)
    method_map: np.ndarray | None = None

    @property
    def image(self) -> np.ndarray:
        """(H, W, 4) float32 linear RGBA (``color.rgba``)."""
        return self.color.rgba


def load_meshes(scene: Scene, meshes: dict[Path | MeshData, MeshData] | None = None
                ) -> dict[Path | MeshData, MeshData]:
    """Each distinct mesh of the scene, a file loaded once (an object's mesh given in memory
    as it is): added to ``meshes`` (a cache shared by several scenes, by path or by the
    ``MeshData`` itself) unless already there; returns the cache."""
    meshes = {} if meshes is None else meshes
    for obj in scene.objects:
        if obj.mesh not in meshes:
            meshes[obj.mesh] = (obj.mesh if isinstance(obj.mesh, MeshData) else
                                load_mesh(obj.mesh, drop_invalid=scene.render.drop_invalid))
    return meshes


def prepare_objects(scene: Scene, meshes: dict[Path, MeshData]) -> list[PreparedMesh]:
    """The scene's objects in world space, with their crease-split vertex normals."""
    prepared = []
    for obj in scene.objects:
        crease = obj.crease_angle if obj.crease_angle is not None else scene.render.crease_angle
        transform = object_transform(obj.translate, obj.rotate, obj.scale)
        prepared.append(prepare_mesh(meshes[obj.mesh], transform, crease,
                                     scene.render.recompute_normals))
    return prepared


def check_camera(scene: Scene, meshes: dict[Path, MeshData]) -> None:
    """Raise the ``InputError`` the scene's camera would raise (a position at the focal
    point, a view-up along the view direction), from the objects' world positions alone:
    run for every input before any image is written."""
    points = []
    for obj in scene.objects:
        mesh = meshes[obj.mesh]
        transform = object_transform(obj.translate, obj.rotate, obj.scale)
        points.append(transform_mesh(mesh.vertices, mesh.faces, None, transform)[0])
    build_camera(scene.camera, np.concatenate(points), scene.render.width, scene.render.height)


def scene_lighting(scene: Scene, camera: Camera) -> Lighting:
    """The scene's lights with unit directions; the default key light if there are none."""
    lights = []
    for light in scene.lights:
        if light.type == "directional":  # tiny vectors neither underflow nor overflow
            light = replace(light, vector=tuple(float(c) for c in unit_vector(light.vector)))
        lights.append(light)
    if not lights:
        key = tuple(float(c) for c in camera.key_light_direction())
        lights.append(Light(type="directional", vector=key))
    ambient = scene.ambient if scene.ambient is not None else DEFAULT_AMBIENT
    return Lighting(lights=tuple(lights), ambient=np.asarray(ambient, dtype=np.float32),
                    specular_model=scene.render.specular_model)


def rasterize_objects(objects: list[PreparedMesh], camera: Camera, scene: Scene
                      ) -> tuple[Fragments, np.ndarray, dict[str, int]]:
    """Project, clip and rasterize all objects into one visibility buffer.

    Returns the fragments (faces numbered across all objects), the (n_objects + 1,) offsets
    of each object's faces in that numbering, and the triangle counts.
    """
    setup, face_offsets, counts = set_up_objects(objects, camera, scene)
    frags = visible_fragments(setup, camera.width, camera.height,
                              scene.render.perspective_correct, scene.render.threads)
    return frags, face_offsets, counts


def set_up_objects(objects: list[PreparedMesh], camera: Camera, scene: Scene
                   ) -> tuple[RasterSetup, np.ndarray, dict[str, int]]:
    """Project, clip and set up all objects' triangles for rasterization: the set-up (faces
    numbered across all objects), the (n_objects + 1,) offsets of each object's faces in
    that numbering, and the triangle counts (``RenderResult.triangles``)."""
    hom = np.concatenate([camera.project(o.vertices) for o in objects])
    vertex_offsets = np.cumsum([0] + [len(o.vertices) for o in objects])
    face_offsets = np.cumsum([0] + [len(o.faces) for o in objects])
    faces = np.concatenate([o.faces + off
                            for o, off in zip(objects, vertex_offsets[:-1], strict=True)])
    # zero-area faces (no face normal) are dropped here, before any work is spent on them
    drawable = np.flatnonzero(np.concatenate([o.face_normals.any(axis=1) for o in objects]))
    tris = clip_triangles(hom, faces[drawable], camera.width, camera.height, camera.near)
    tris = replace(tris, face=drawable[tris.face])
    setup = setup_triangles(tris, scene.render.backface_culling, not camera.orthographic,
                            camera.width, camera.height)
    rasterized = np.zeros(len(faces), dtype=bool)
    rasterized[tris.face[setup.drawn]] = True
    counts = {
        "input": int(len(faces)),
        "rasterized": int(rasterized.sum()),
        "skipped_degenerate": int(len(faces) - len(drawable)),
        "skipped_subpixel": setup.n_degenerate,
        "skipped_no_pixel": setup.n_empty,
        "clipped": tris.n_clipped,
        "outside": tris.n_outside,
        "culled": setup.n_culled,
    }
    return setup, face_offsets, counts


def object_materials(obj: SceneObject, mesh: PreparedMesh
                     ) -> tuple[list[Material], np.ndarray]:
    """The distinct materials of the object ``obj`` with ``mesh``'s file materials, and a
    (M + 1,) int64 table from ``face_materials`` + 1 (0: the faces without one) to them.
    A face takes ``obj``'s own material with its file material's terms (MTL Ka, Ks, Ns)
    for the fields the scene file and the command line did not give
    (``SceneObject.material_given``). Files with thousands of materials usually differ in
    ``Kd`` alone (a vertex colour): they make one material."""
    distinct: dict[Material, int] = {obj.material: 0}
    table = [0]
    for file_material in mesh.materials:
        terms = {f: v for f, v in file_material.terms.items() if f not in obj.material_given}
        table.append(distinct.setdefault(replace(obj.material, **terms), len(distinct)))
    return list(distinct), np.array(table, dtype=np.int64)


def object_method(scene: Scene, k: int) -> ShadingMethod:
    """The registered method that shades object ``k`` of the scene."""
    return METHODS[scene.objects[k].shading or scene.render.shading]


def validate_scene(scene: Scene) -> None:
    """Raise ``InputError`` if a method cannot render its object (``ShadingMethod.validate``):
    run before anything is rendered."""
    for k, obj in enumerate(scene.objects):
        object_method(scene, k).validate(scene.render, obj.material)


def shade_objects(frags: Fragments, face_offsets: np.ndarray, objects: list[PreparedMesh],
                  scene: Scene, camera: Camera, lighting: Lighting
                  ) -> tuple[np.ndarray, dict[str, dict[str, int]]]:
    """Colours (3, P) float32 of the visible pixels, each object shaded by its own method and
    material, and the methods' reports (``RenderResult.shading_reports``)."""
    reports: dict[str, dict[str, int]] = {}

    def shade(k: int, sub: Fragments, mesh: PreparedMesh, material: Material) -> np.ndarray:
        method = object_method(scene, k)
        colors, report = method.kernel(sub, mesh, camera, lighting, material,
                                       method.options_of(scene.render))
        if report:
            add_reports(reports, {method.name: report})
        return colors

    return by_object_and_material(frags, face_offsets, objects, scene, shade, 3,
                                  np.float32), reports


def by_object_and_material(frags: Fragments, face_offsets: np.ndarray,
                           objects: list[PreparedMesh], scene: Scene,
                           compute: Callable[[int, Fragments, PreparedMesh, Material],
                                             np.ndarray],
                           rows: int, dtype: type) -> np.ndarray:
    """``compute(k, fragments, mesh, material)`` (rows, n) for the fragments of each object
    ``k`` and each of its materials (``object_materials``), gathered into one (rows, P)
    array of ``dtype``: ``mesh`` is the object's prepared mesh, or for an object of several
    materials the part of it those fragments show (``prepare.mesh_of_faces``), the
    fragments' faces numbered in it. The usual case, one object of one material, makes no
    selection and no scatter."""
    def per_material(k: int, sub: Fragments) -> np.ndarray:
        if objects[k].face_materials is None:
            return compute(k, sub, objects[k], scene.objects[k].material)
        materials, table = object_materials(scene.objects[k], objects[k])
        group = np.take(table, np.take(objects[k].face_materials, sub.face) + 1)
        if (group == group[0]).all():
            return compute(k, sub, objects[k], materials[int(group[0])])
        # one sort, then each material's fragments as one run, shaded on the part of the
        # mesh they show: no pass over all fragments or all faces per material
        order = np.argsort(group, kind="stable")
        starts = np.flatnonzero(np.diff(group[order], prepend=-1))
        out = np.empty((rows, len(sub.face)), dtype=dtype)
        for run in np.split(order, starts[1:]):
            faces, local = np.unique(sub.face[run], return_inverse=True)
            part, index = mesh_of_faces(objects[k], faces)
            frags = replace(sub.select(run), face=index[local])
            out[:, run] = compute(k, frags, part, materials[int(group[run[0]])])
        return out

    if not len(frags.face):  # nothing drawn: nothing to compute
        return np.zeros((rows, 0), dtype=dtype)
    if len(objects) == 1:
        return per_material(0, frags)
    out = np.zeros((rows, len(frags.face)), dtype=dtype)
    owner = np.searchsorted(face_offsets, frags.face, side="right") - 1
    for k in range(len(objects)):
        mask = owner == k
        if not mask.any():
            continue
        sub = frags if mask.all() else frags.select(mask)
        out[:, mask] = per_material(k, replace(sub, face=sub.face - face_offsets[k]))
    return out


def add_reports(total: dict[str, dict[str, int]], more: dict[str, dict[str, int]]) -> None:
    """Add the methods' counts ``more`` into ``total`` (``RenderResult.shading_reports``)."""
    for name, report in more.items():
        counts = total.setdefault(name, dict.fromkeys(report, 0))
        for key, count in report.items():
            counts[key] = counts.get(key, 0) + count


@dataclass(frozen=True)
class RasterizedView:
    """One camera's visibility buffer over the prepared objects: what every shading of that
    view shares.

    Attributes
    ----------
    camera : the camera.
    fragments : the visible pixels, faces numbered across all objects.
    face_offsets : (n_objects + 1,) int64 offsets of each object's faces in that numbering.
    triangles : the counts of ``RenderResult.triangles``.
    """

    camera: Camera
    fragments: Fragments
    face_offsets: np.ndarray
    triangles: dict[str, int]


def rasterize_view(scene: Scene, objects: list[PreparedMesh]) -> RasterizedView:
    """Build the scene's camera for its prepared ``objects`` and rasterize them: the stages
    that do not depend on the shading methods."""
    settings = scene.render
    camera = build_camera(scene.camera, np.concatenate([o.vertices for o in objects]),
                          settings.width, settings.height)
    frags, face_offsets, counts = rasterize_objects(objects, camera, scene)
    return RasterizedView(camera=camera, fragments=frags, face_offsets=face_offsets,
                          triangles=counts)


def shade_view(view: RasterizedView, objects: list[PreparedMesh], scene: Scene
               ) -> tuple[np.ndarray, dict[str, dict[str, int]]]:
    """Shade a rasterized view with the scene's methods, materials and lights: the linear
    colours (3, P) float32 of its visible pixels (``view.fragments.pixel``) and the
    methods' reports (``RenderResult.shading_reports``). ``scene`` is the one ``view`` was
    rasterized for, or one that differs from it in shading methods, materials and lights
    only."""
    lighting = scene_lighting(scene, view.camera)
    colors, reports = shade_objects(view.fragments, view.face_offsets, objects, scene,
                                    view.camera, lighting)
    check_finite(colors)
    return colors, reports


@dataclass(frozen=True)
class SampledImage:
    """One shading of a view rendered with several samples a pixel
    (``render_sampled_view``).

    Attributes
    ----------
    image : (H, W, 4) float32 linear RGBA, premultiplied by alpha: each pixel the mean of
        its samples.
    shading_reports : the methods' counts (``RenderResult.shading_reports``), summed over
        the bands of rows shaded one at a time (a triangle in several bands counts in each).
    shade_s : seconds spent shading and filtering its samples.
    method_codes : (P,) the code (``METHOD_CODES``) of the method that shaded each of the
        view's representative samples, taken as the bands were shaded (a method's choice
        may depend on the band's fragments); None with no representatives.
    """

    image: np.ndarray
    shading_reports: dict[str, dict[str, int]]
    shade_s: float
    method_codes: np.ndarray | None = None


@dataclass(frozen=True)
class SampledView:
    """One view rendered with several samples a pixel (``render_sampled_view``).

    Attributes
    ----------
    camera : the image's camera.
    triangles : the counts of ``RenderResult.triangles`` (of the sampled rasterization).
    representative : each covered pixel's representative sample
        (``composite.representative_fragments``), pixels numbered in the image, which the
        data channels are taken from; None where they were not asked for.
    sample_pixel : (P,) int64 where each representative was sampled, in the pixels of
        ``sampled_camera`` (None with ``representative``).
    sampled_camera : the camera of the sampled image (``samples`` times the resolution).
    face_offsets : (n_objects + 1,) offsets of each object's faces in the fragments'
        numbering.
    images : each shading's image.
    """

    camera: Camera
    triangles: dict[str, int]
    representative: Fragments | None
    sample_pixel: np.ndarray | None
    sampled_camera: Camera
    face_offsets: np.ndarray
    images: list[SampledImage]


def render_sampled_view(scenes: list[Scene], objects: list[PreparedMesh],
                        data_channels: bool = True, method_codes: bool = False
                        ) -> SampledView:
    """Render one view with ``samples`` x ``samples`` samples a pixel (``[render]
    samples`` > 1 of the scenes), in each of ``scenes``: the first is the one the view is
    rasterized for, the others differ from it in shading methods, materials and lights only
    (as for ``shade_view``). ``data_channels``: keep each pixel's representative sample;
    and its method's code (``SampledImage.method_codes``) for the scenes whose ``aov`` has
    ``method``, or for all with ``method_codes`` (a ``--debug-methods`` map).

    The scene is rasterized at ``samples`` times the resolution, with the same camera (its
    framing depends on the image's aspect alone), and every shading of a band of rows is
    shaded and box-filtered (``composite.box_filtered``) before the next band is
    rasterized: memory holds the samples of one band (``composite.SAMPLE_BAND``), never
    the whole sampled image's.
    """
    settings = scenes[0].render
    n, width, height = settings.samples, settings.width, settings.height
    camera = build_camera(scenes[0].camera, np.concatenate([o.vertices for o in objects]),
                          width, height)
    sampled = replace(camera, width=n * width, height=n * height)
    setup, face_offsets, counts = set_up_objects(objects, sampled, scenes[0])
    lightings = [scene_lighting(scene, sampled) for scene in scenes]
    planes = [np.empty((4, width * height), dtype=np.float32) for _ in scenes]
    reports: list[dict[str, dict[str, int]]] = [{} for _ in scenes]
    shade_s = [0.0] * len(scenes)
    representatives, sample_pixels = [], []
    codes: list[list[np.ndarray]] = [[] for _ in scenes]
    for first, rows in band_rows(width, height, n):
        frags = visible_fragments(setup, sampled.width, sampled.height,
                                  settings.perspective_correct, settings.threads,
                                  rows=(first * n, rows * n))
        if data_channels:
            picked, at, chosen = representative_fragments(frags, n, first, rows)
            representatives.append(picked)
            sample_pixels.append(at)
            for k, scene in enumerate(scenes):
                if method_codes or "method" in scene.render.aov:
                    codes[k].append(pixel_method_codes(scene, objects, frags, face_offsets,
                                                       sampled)[chosen])
        for k, scene in enumerate(scenes):
            start = time.perf_counter()
            colors, band_reports = shade_objects(frags, face_offsets, objects, scene, sampled,
                                                 lightings[k])
            check_finite(colors)
            add_reports(reports[k], band_reports)
            fill = ((0.0, 0.0, 0.0, 0.0) if scene.render.transparent
                    else (*scene.render.background, 1.0))
            planes[k][:, first * width:(first + rows) * width] = box_filtered(
                frags, colors, n, first, rows, fill)
            shade_s[k] += time.perf_counter() - start
        del frags
    images = [SampledImage(image=p.T.reshape(height, width, 4), shading_reports=r, shade_s=t,
                           method_codes=np.concatenate(c) if c else None)
              for p, r, t, c in zip(planes, reports, shade_s, codes, strict=True)]
    representative = sample_pixel = None
    if data_channels:
        representative = concatenate_fragments(representatives, width, height)
        sample_pixel = np.concatenate(sample_pixels)
    return SampledView(camera=camera, triangles=counts, representative=representative,
                       sample_pixel=sample_pixel, sampled_camera=sampled, face_offsets=face_offsets,
                       images=images)


METHOD_CODES = {name: code for code, name in enumerate(METHODS)}
"""The code of each shading method in the ``method`` data channel (the registry's order)."""


def channel_header() -> dict[str, str]:
    """The EXR header attributes that say what the data channels hold: ``polyshade:channels``
    (``composite.CHANNEL_MEANINGS``, JSON) and ``polyshade:methods`` (the method of each
    code of the ``method`` channel, JSON)."""
    import json

    return {"polyshade:channels": json.dumps(CHANNEL_MEANINGS),
            "polyshade:methods": json.dumps({str(c): n for n, c in METHOD_CODES.items()})}


def view_channels(scene: Scene, objects: list[PreparedMesh], frags: Fragments,
                  face_offsets: np.ndarray, camera: Camera, sample_pixel: np.ndarray,
                  codes: np.ndarray | None = None) -> list[tuple[str, np.ndarray]]:
    """The data channels ``scene.render.aov`` of a view (``composite.data_channels``):
    ``frags`` one fragment per covered pixel, sampled at ``sample_pixel`` of ``camera``
    (the camera the view was shaded with); ``codes`` their methods' codes if known
    (``SampledImage.method_codes``), else ``pixel_method_codes`` of ``frags``."""
    if not set(scene.render.aov) - {"depth"}:
        return []
    methods = [object_method(scene, k).name for k in range(len(objects))]
    if "method" in scene.render.aov and codes is None:
        codes = pixel_method_codes(scene, objects, frags, face_offsets, camera)
    return data_channels(scene.render.aov, frags, sample_pixel, camera, objects,
                         face_offsets, methods, codes)


def pixel_method_codes(scene: Scene, objects: list[PreparedMesh], frags: Fragments,
                       face_offsets: np.ndarray, camera: Camera) -> np.ndarray:
    """The code (``METHOD_CODES``) of the method whose formula shaded each of ``frags``:
    its object's method, or the one it fell back to there (``ShadingMethod.pixel_methods``)
    with the same lights, material and options as the shading."""
    lighting = scene_lighting(scene, camera)

    def codes(k: int, sub: Fragments, mesh: PreparedMesh, material: Material) -> np.ndarray:
        method = object_method(scene, k)
        if method.pixel_methods is None:
            return np.full((1, len(sub.face)), METHOD_CODES[method.name], dtype=np.int64)
        names, index = method.pixel_methods(sub, mesh, camera, lighting, material,
                                            method.options_of(scene.render))
        return np.array([METHOD_CODES[n] for n in names], dtype=np.int64)[index][None]

    return by_object_and_material(frags, face_offsets, objects, scene, codes, 1, np.int64)[0]


TABLEAU = {"tab:blue": (31, 119, 180), "tab:orange": (255, 127, 14), "tab:green": (44, 160, 44),
           "tab:red": (214, 39, 40), "tab:purple": (148, 103, 189), "tab:brown": (140, 86, 75),
           "tab:pink": (227, 119, 194), "tab:gray": (127, 127, 127),
           "tab:olive": (188, 189, 34), "tab:cyan": (23, 190, 207)}
"""matplotlib's tab10 colours as 8-bit sRGB: the methods' plot colours
(``ShadingMethod.color``) in the ``--debug-methods`` maps, without importing matplotlib."""


def method_map(scene: Scene, objects: list[PreparedMesh], frags: Fragments,
               face_offsets: np.ndarray, camera: Camera, codes: np.ndarray | None = None
               ) -> np.ndarray:
    """(H, W, 3) uint8 sRGB image of ``frags`` (one fragment per covered pixel, shaded with
    ``camera``): each pixel in the colour of the method whose formula shaded it (``codes``,
    else ``pixel_method_codes`` of ``frags``; ``TABLEAU``, white for another colour),
    black where nothing is drawn."""
    if codes is None:
        codes = pixel_method_codes(scene, objects, frags, face_offsets, camera)
    palette = np.array([TABLEAU.get(METHODS[name].color, (255, 255, 255))
                        for name in METHOD_CODES], dtype=np.uint8)
    out = np.zeros((frags.height * frags.width, 3), dtype=np.uint8)
    out[frags.pixel] = palette[codes]
    return out.reshape(frags.height, frags.width, 3)


def check_finite(colors: np.ndarray) -> None:
    """Raise ``RuntimeError`` if a shaded colour (3, P) is not finite (a kernel's bug)."""
    if not np.isfinite(colors).all():
        raise RuntimeError(f"{int((~np.isfinite(colors)).any(axis=0).sum())} pixels have "
                           "non-finite colours")


def render_view(scenes: Sequence[Scene], objects: list[PreparedMesh], depth: bool = True,
                method_maps: Sequence[bool] = (), view: RasterizedView | None = None
                ) -> Iterator[RenderResult]:
    """Render one view of the prepared ``objects`` in each of ``scenes``, yielding each
    image as soon as it is done: the one composer of the library, the command line and the
    study.

    Parameters
    ----------
    scenes : the images' scenes: the first is the one the view is rasterized for, the others
        differ from it in shading methods, materials and lights only (the shadings of one
        view), so that the view is rasterized once (with several samples a pixel, the
        images are shaded together band by band: ``render_sampled_view``).
    objects : the scene's objects, prepared (``prepare_objects``).
    depth : compute each image's depth (``RenderResult.depth``; else None).
    method_maps : for each scene, whether its image gets a ``--debug-methods`` map
        (``method_map``); none where shorter.
    view : the view rasterized already for ``scenes[0]`` (``rasterize_view``; one sample a
        pixel), or None to rasterize it here.

    Yields
    ------
    RenderResult
        Each image, in the order of ``scenes``; ``timings_s`` holds ``raster`` (in the
        first image only: the others share it) and ``shade``.
    """
    maps = [k < len(method_maps) and method_maps[k] for k in range(len(scenes))]
    if scenes[0].render.samples > 1:
        yield from _render_sampled(scenes, objects, depth, maps)
        return
    start = time.perf_counter()
    view = view or rasterize_view(scenes[0], objects)
    frags = view.fragments
    raster_s = time.perf_counter() - start
    depth_plane = depth_image(frags) if depth else None
    for scene, wants_map in zip(scenes, maps, strict=True):
        start = time.perf_counter()
        colors, reports = shade_view(view, objects, scene)
        settings = scene.render
        codes = (pixel_method_codes(scene, objects, frags, view.face_offsets, view.camera)
                 if wants_map else None)
        channels = view_channels(scene, objects, frags, view.face_offsets, view.camera,
                                 frags.pixel, codes)
        color = ColorImage(frags.width, frags.height, settings.background,
                           settings.transparent, covered=(frags.pixel, colors))
        timings = {"raster": raster_s, "shade": time.perf_counter() - start}
        raster_s = 0.0
        methods = (method_map(scene, objects, frags, view.face_offsets, view.camera, codes)
                   if wants_map else None)
        yield RenderResult(color=color, depth=depth_plane, camera=view.camera,
                           triangles=view.triangles, timings_s=timings,
                           shading_reports=reports, channels=channels, method_map=methods)


def _render_sampled(scenes: Sequence[Scene], objects: list[PreparedMesh], depth: bool,
                    maps: list[bool]) -> Iterator[RenderResult]:
    """``render_view`` with several samples a pixel: the images are shaded together, band
    by band (``render_sampled_view``), then yielded one by one."""
    start = time.perf_counter()
    channels_asked = any(set(scene.render.aov) - {"depth"} for scene in scenes)
    view = render_sampled_view(list(scenes), objects,
                               data_channels=depth or channels_asked or any(maps),
                               method_codes=any(maps))
    depth_plane = depth_image(view.representative) if depth else None
    raster_s = time.perf_counter() - start - sum(image.shade_s for image in view.images)
    for scene, image, wants_map in zip(scenes, view.images, maps, strict=True):
        settings = scene.render
        channels = view_channels(scene, objects, view.representative, view.face_offsets,
                                 view.sampled_camera, view.sample_pixel, image.method_codes
                                 ) if view.representative is not None else []
        methods = None if not wants_map else method_map(
            scene, objects, view.representative, view.face_offsets, view.sampled_camera,
            image.method_codes)
        color = ColorImage(settings.width, settings.height, settings.background,
                           settings.transparent, whole=image.image)
        yield RenderResult(color=color, depth=depth_plane, camera=view.camera,
                           triangles=view.triangles,
                           timings_s={"raster": raster_s, "shade": image.shade_s},
                           shading_reports=image.shading_reports, channels=channels,
                           method_map=methods)
        raster_s = 0.0


def render_scene(scene: Scene, meshes: dict[Path, MeshData] | None = None) -> RenderResult:
    """Render a scene into linear RGBA and depth images; ``meshes`` holds its meshes already
    loaded (by path), or None to load them here."""
    validate_scene(scene)
    start = time.perf_counter()
    meshes = load_meshes(scene) if meshes is None else meshes
    loaded = time.perf_counter()
    objects = prepare_objects(scene, meshes)
    prepared = time.perf_counter()
    (result,) = render_view([scene], objects)
    return replace(result, timings_s={"load": loaded - start, "prepare": prepared - loaded,
                                      **result.timings_s})
