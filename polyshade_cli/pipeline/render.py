"""The renderer: composes the pipeline stages for a whole scene.

load -> prepare -> camera and projection -> clip -> rasterize -> shade -> composite, each
object shaded by its registered method (``shading.METHODS``).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from polyshade_cli.conventions import unit_vector
from polyshade_cli.io.mesh import load_mesh
from polyshade_cli.io.meshdata import MeshData
from polyshade_cli.pipeline.camera import Camera, build_camera
from polyshade_cli.pipeline.clip import clip_triangles
from polyshade_cli.pipeline.composite import color_image, depth_image
from polyshade_cli.pipeline.prepare import PreparedMesh, prepare_mesh
from polyshade_cli.pipeline.raster.fragments import Fragments, rasterize
from polyshade_cli.pipeline.transform import object_transform, transform_mesh
from polyshade_cli.scene.model import DEFAULT_AMBIENT, Light, Scene
from polyshade_cli.shading import METHODS, ShadingMethod
from polyshade_cli.shading.illumination import Lighting


@dataclass(frozen=True)
class RenderResult:
    """A rendered image with what was measured on the way.

    Attributes
    ----------
    image : (H, W, 4) float32 linear RGBA (a batch's PNG images: their encoded pixels,
        ``composite.png_image``).
    depth : (H, W) float32 view depth, +inf where nothing is drawn (None in a batch's
        images whose outputs do not store it).
    camera : the camera used.
    triangles : counts of input faces: ``input``; ``rasterized`` (reached the rasterizer with
        a pixel centre in their box);
        ``skipped_degenerate`` (zero area); ``clipped`` (cut by the near plane or the guard
        band); ``outside`` (wholly behind the camera or beyond the guard band); and of the
        triangles after clipping: ``skipped_subpixel`` (snapped to zero area: smaller than the
        1/256-pixel grid or edge-on), ``skipped_no_pixel`` (no pixel centre in their box) and
        ``culled`` (back faces, with back-face culling).
    timings_s : seconds per stage: ``load``, ``prepare``, ``raster`` (projection, clipping
        and rasterization), ``shade`` (shading and compositing).
    shading_reports : the counts each method's kernel reported, by method name, summed over
        the objects it shaded (fast-phong: triangles and fallbacks); methods that reported
        nothing are absent.
    """

    image: np.ndarray
    depth: np.ndarray | None
    camera: Camera
    triangles: dict[str, int]
    timings_s: dict[str, float]
    shading_reports: dict[str, dict[str, int]]


def load_meshes(scene: Scene, meshes: dict[Path, MeshData] | None = None
                ) -> dict[Path, MeshData]:
    """Each distinct mesh file of the scene, loaded once: added to ``meshes`` (a cache shared
    by several scenes, by path) unless already there; returns the cache."""
    meshes = {} if meshes is None else meshes
    for obj in scene.objects:
        if obj.mesh not in meshes:
            meshes[obj.mesh] = load_mesh(obj.mesh, drop_invalid=scene.render.drop_invalid)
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
    hom = np.concatenate([camera.project(o.vertices) for o in objects])
    vertex_offsets = np.cumsum([0] + [len(o.vertices) for o in objects])
    face_offsets = np.cumsum([0] + [len(o.faces) for o in objects])
    faces = np.concatenate([o.faces + off
                            for o, off in zip(objects, vertex_offsets[:-1], strict=True)])
    # zero-area faces (no face normal) are dropped here, before any work is spent on them
    drawable = np.flatnonzero(np.concatenate([o.face_normals.any(axis=1) for o in objects]))
    tris = clip_triangles(hom, faces[drawable], camera.width, camera.height, camera.near)
    tris = replace(tris, face=drawable[tris.face])
    frags, setup = rasterize(tris, camera.width, camera.height,
                             perspective=not camera.orthographic,
                             cull_back=scene.render.backface_culling,
                             perspective_correct=scene.render.perspective_correct,
                             threads=scene.render.threads)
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
    return frags, face_offsets, counts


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

    def shade(k: int, sub: Fragments) -> np.ndarray:
        method = object_method(scene, k)
        colors, report = method.kernel(sub, objects[k], camera, lighting,
                                       scene.objects[k].material,
                                       method.options_of(scene.render))
        if report:
            total = reports.setdefault(method.name, dict.fromkeys(report, 0))
            for key, count in report.items():
                total[key] = total.get(key, 0) + count
        return colors

    if not len(frags.face):  # nothing drawn: no kernel needs to run
        return np.zeros((3, 0), dtype=np.float32), reports
    if len(objects) == 1:  # the usual case: no selection and scatter
        return shade(0, frags), reports
    colors = np.zeros((3, len(frags.face)), dtype=np.float32)
    owner = np.searchsorted(face_offsets, frags.face, side="right") - 1
    for k in range(len(objects)):
        mask = owner == k
        if not mask.any():
            continue
        sub = frags if mask.all() else frags.select(mask)
        colors[:, mask] = shade(k, replace(sub, face=sub.face - face_offsets[k]))
    return colors, reports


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
    if not np.isfinite(colors).all():
        raise RuntimeError(f"{int((~np.isfinite(colors)).any(axis=0).sum())} pixels have "
                           "non-finite colours")
    return colors, reports


def render_scene(scene: Scene, meshes: dict[Path, MeshData] | None = None) -> RenderResult:
    """Render a scene into linear RGBA and depth images; ``meshes`` holds its meshes already
    loaded (by path), or None to load them here."""
    validate_scene(scene)
    clock = time.perf_counter
    t0 = clock()
    meshes = load_meshes(scene) if meshes is None else meshes
    t1 = clock()
    objects = prepare_objects(scene, meshes)
    t2 = clock()
    view = rasterize_view(scene, objects)
    t3 = clock()
    colors, reports = shade_view(view, objects, scene)
    image = color_image(view.fragments, colors, scene.render.background,
                        scene.render.transparent)
    depth = depth_image(view.fragments)
    t4 = clock()
    return RenderResult(image=image, depth=depth, camera=view.camera, triangles=view.triangles,
                        timings_s=dict(load=t1 - t0, prepare=t2 - t1, raster=t3 - t2,
                                       shade=t4 - t3),
                        shading_reports=reports)
