"""``render`` and ``Renderer``: the library's renderer, through which the command line, the
batches and the study render too.

A ``Renderer`` loads and checks its meshes once, prepares them (world space, crease-split
normals) once for each set of settings that changes them, and rasterizes a view once for
all the shadings asked of it in a row; ``render`` is one ``Renderer`` rendering one image.
"""

from __future__ import annotations

import time
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import replace
from typing import Any

import numpy as np

from polyshade_cli.errors import InputError
from polyshade_cli.io.meshdata import MeshData
from polyshade_cli.library.compose import (
    RasterizedView,
    check_camera,
    prepare_objects,
    rasterize_view,
    render_view,
    validate_scene,
)
from polyshade_cli.library.image import Image
from polyshade_cli.library.keywords import in_keywords, settings_given, spell
from polyshade_cli.library.meshes import MeshKey, checked_meshes, scene_of
from polyshade_cli.pipeline.prepare import PreparedMesh
from polyshade_cli.scene.model import Scene, View
from polyshade_cli.scene.schema import apply_overrides
from polyshade_cli.shading import METHODS
from polyshade_cli.shading.registry import ignored_method_options


class Renderer:
    """Renders one scene in many views and shadings, loading and preparing it once.

    Parameters
    ----------
    source : a mesh or scene file, a ``trimesh.Trimesh`` or ``trimesh.Scene``,
        ``(vertices, faces)`` arrays, a ``Scene`` or a list of ``SceneObject``
        (``library.meshes.scene_of``).
    normals, colors : per-vertex normals (V, 3) and colours (V, 3 or 4) of a mesh given as
        arrays or a ``trimesh.Trimesh`` (``library.meshes.mesh_data``).
    meshes : the scene's meshes already loaded, by path (the command line loads every
        input before it renders any); the others are loaded here.
    **settings : the command line's render options by keyword (``library.keywords``),
        defaults for every ``render``.

    Raises
    ------
    InputError
        A bad source, mesh or setting (before any work).
    """

    @in_keywords
    def __init__(self, source: Any, *, normals: Any = None, colors: Any = None,
                 meshes: Mapping[MeshKey, MeshData] | None = None, **settings: Any) -> None:
        start = time.perf_counter()
        given = settings_given(settings)
        scene = apply_overrides(scene_of(source, normals, colors), given)
        self.scene: Scene = scene
        self._given = given
        self._meshes = dict(meshes or {})
        missing = replace(scene, objects=tuple(o for o in scene.objects
                                               if o.mesh not in self._meshes))
        self._meshes.update(checked_meshes(missing, scene.render.drop_invalid))
        self._prepared: dict[tuple, list[PreparedMesh]] = {}
        self._view: tuple[tuple, RasterizedView] | None = None
        self._load_s = time.perf_counter() - start

    @in_keywords
    def turntable(self, n: int) -> list[View]:
        """``n`` views around the view-up axis through the focal point: view k turned by the
        azimuth + 360 k / n degrees (``polyshade render --turntable N``'s views)."""
        if not isinstance(n, int) or not 1 <= n <= 3600:
            raise InputError(f"turntable: expected an integer in [1, 3600], got {n!r}")
        camera = self.scene.camera
        return [View(name=str(k), camera=replace(camera, azimuth=camera.azimuth + 360.0 * k / n))
                for k in range(n)]

    @in_keywords
    def scene_for(self, view: View | None = None, **settings: Any) -> Scene:
        """The scene of one image of ``view`` (default: the scene's camera) with
        ``settings`` (by keyword, one shading method) over the renderer's: what ``render``
        renders, and what ``images`` takes.

        Raises
        ------
        InputError
            A bad setting (``render``'s messages).
        """
        given = settings_given(settings)
        scene = apply_overrides(self.scene if view is None
                                else replace(self.scene, camera=view.camera), given)
        check_tolerance(scene, {**self._given, **given})
        return scene

    @in_keywords
    def render(self, view: View | None = None, *, method_map: bool = False,
               **settings: Any) -> Image:
        """One image of ``view`` (default: the scene's camera), with ``settings`` (by
        keyword, one shading method) over the renderer's; ``method_map`` also makes its
        ``--debug-methods`` map (``Image.method_map``). The settings that change the meshes
        as loaded (``drop_invalid``) apply where the renderer is made."""
        (image,) = self._images([self.scene_for(view, **settings)], True, [method_map],
                                keep_view=True)
        return image

    def images(self, scenes: Sequence[Scene], depth: bool = True,
               method_maps: Sequence[bool] = ()) -> Iterator[Image]:
        """The images of one view in each of ``scenes`` (this renderer's scene in one camera,
        differing in shading methods, materials and lights only: the shadings of a view),
        rasterized once, each yielded once shaded (``library.compose.render_view``).

        Parameters
        ----------
        scenes : the scenes (``scene_for``), one view's.
        depth : compute the depth images (a file without a Z channel needs none).
        method_maps : for each scene, whether its image gets a method map.
        """
        return self._images(scenes, depth, method_maps, keep_view=False)

    def _images(self, scenes: Sequence[Scene], depth: bool, method_maps: Sequence[bool],
                keep_view: bool) -> Iterator[Image]:
        """``images``; with ``keep_view``, the view's rasterization (one sample a pixel) is
        kept for the next call that asks for the same view (``render`` in a loop over
        shadings rasterizes each view once, as ``--shading all`` does)."""
        if not scenes:
            return
        view = _rasterized(scenes[0])
        for scene in scenes:
            if _rasterized(scene) != view:
                raise InputError("images: the scenes differ in what is rasterized (the "
                                 "camera, resolution, samples, backface_culling, "
                                 "perspective_correct or the objects' placement and "
                                 "normals): render each view with its own call")
            validate_scene(scene)
        check_camera(scenes[0], self._meshes)  # one camera: the scenes share it
        start = time.perf_counter()
        objects = self._objects(scenes[0])
        prepare_s = time.perf_counter() - start
        view, raster_s = (self._kept_view(scenes[0], objects)
                          if keep_view and scenes[0].render.samples == 1 else (None, 0.0))
        for scene, result in zip(scenes, render_view(scenes, objects, depth, method_maps,
                                                     view), strict=True):
            timings = {"load": self._load_s, "prepare": prepare_s, **result.timings_s}
            timings["raster"] += raster_s
            self._load_s = prepare_s = raster_s = 0.0
            yield Image(result, scene.render.transparent, timings)

    def _kept_view(self, scene: Scene, objects: list[PreparedMesh]
                   ) -> tuple[RasterizedView, float]:
        """The rasterization of ``scene``'s view, the one kept if it is the same view, and
        the seconds it took here (0 if kept); only the last view is kept."""
        key = _rasterized(scene)
        if self._view is None or self._view[0] != key:
            self._view = None  # freed before the next one is made
            start = time.perf_counter()
            self._view = (key, rasterize_view(scene, objects))
            return self._view[1], time.perf_counter() - start
        return self._view[1], 0.0

    @property
    def nbytes(self) -> int:
        """The bytes of the arrays the renderer holds: its meshes, its prepared objects and
        the view it keeps (what a cache of renderers counts)."""
        held = [*self._meshes.values(), *(o for objects in self._prepared.values()
                                          for o in objects)]
        if self._view is not None:
            held.append(self._view[1].fragments)
        return sum(value.nbytes for item in held for value in vars(item).values()
                   if isinstance(value, np.ndarray))

    def _objects(self, scene: Scene) -> list[PreparedMesh]:
        """The scene's objects prepared, once for each set of settings that changes them."""
        key = _prepared_key(scene)
        if key not in self._prepared:
            self._prepared = {key: prepare_objects(scene, self._meshes)}
        return self._prepared[key]


def _prepared_key(scene: Scene) -> tuple:
    """What the prepared objects depend on: normals' settings and the objects' placement."""
    return (scene.render.crease_angle, scene.render.recompute_normals,
            tuple((o.mesh, o.translate, o.rotate, o.scale, o.crease_angle)
                  for o in scene.objects))


def _rasterized(scene: Scene) -> tuple:
    """What a view's rasterization depends on (the prepared objects, the camera and the
    sampling), which the scenes of one ``Renderer.images`` call must share."""
    settings = scene.render
    return (_prepared_key(scene), scene.camera, settings.width, settings.height,
            settings.samples, settings.backface_culling, settings.perspective_correct)


def check_tolerance(scene: Scene, given: Mapping[str, Any]) -> None:
    """Refuse a ``tolerance`` given where no method of ``scene`` takes one, as the command
    line refuses ``--tolerance`` with Phong alone."""
    ignored_method_options({k: v for k, v in given.items() if k == "tolerance"}, [scene],
                           METHODS, spell)


@in_keywords
def render(source: Any, *, normals: Any = None, colors: Any = None, view: View | None = None,
           method_map: bool = False, **settings: Any) -> Image:
    """Render one image of ``source`` (``Renderer``'s sources and settings): the library's
    ``polyshade render SOURCE -o IMAGE``.

    Raises
    ------
    InputError
        A bad source, mesh or setting, before any work.
    """
    return Renderer(source, normals=normals, colors=colors, **settings).render(
        view, method_map=method_map)
