"""Rendering a planned run (``render``'s, and each job's of ``batch``) once its meshes are
loaded (``guards.load_plan``): its missing folders made (``make_folders``), then its images
rendered through the library's ``Renderer``, each input prepared once, each view rasterized
once, every shading of a view shaded from that one visibility buffer, and the images written
(``Image.save``) by a background writer while the next ones render.

Every image is byte-identical to the same image rendered alone: the stages shared between
the images of a view (prepare, camera, rasterization) do not depend on the shading.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from itertools import groupby
from pathlib import Path

from polyshade_cli.cli.plan import PlannedImage
from polyshade_cli.io.image import (
    ImageEncoding,
    check_folder_takes_files,
    make_folder,
)
from polyshade_cli.io.meshdata import MeshData
from polyshade_cli.io.writer import BackgroundWriter
from polyshade_cli.library import Image, Renderer


@dataclass(frozen=True)
class WrittenImage:
    """One image of the run, rendered and written.

    Attributes
    ----------
    planned : what was planned.
    result : its render (``timings_s``: the seconds of the stages it ran; a stage shared by
        several images counts in the first of them: ``load`` and ``prepare`` in an input's
        first image, ``raster`` in a view's first).
    write_s : seconds to encode and write it (on the writer's thread).
    """

    planned: PlannedImage
    result: Image
    write_s: float


def render_planned(plan: Sequence[PlannedImage], meshes: dict[Path, MeshData],
                   load_s: Sequence[float], encoding: ImageEncoding,
                   on_written: Callable[[WrittenImage], None],
                   renderer: Callable[[PlannedImage], Renderer] | None = None) -> None:
    """Render and write every image of ``plan``, calling ``on_written`` (in this thread) for
    each one once its file is complete, in the plan's order.

    Parameters
    ----------
    plan : the images, grouped by input and by view as ``plan_images`` makes them.
    meshes : every mesh of the plan, loaded.
    load_s : seconds it took to load each input's meshes, by input index.
    encoding : how the outputs of sRGB levels (PNG, TIFF, JPEG) are encoded.
    on_written : called with each image written.
    renderer : the ``Renderer`` of an input, given its first image (a worker keeps its
        inputs' ones); by default a new one for each input.
    """
    def submit(image: PlannedImage, result: Image) -> None:
        writer.submit((image, result), _write_job(result, image, encoding))
        report(writer.finished())

    def report(done: list[tuple[tuple[PlannedImage, Image], float]]) -> None:
        for (image, result), write_s in done:
            on_written(WrittenImage(image, result, write_s))

    with BackgroundWriter(pending=1, threaded=len(plan) > 1) as writer:
        for _, by_input in groupby(plan, key=lambda image: image.input_index):
            images = list(by_input)
            _render_input(images, renderer(images[0]) if renderer is not None
                          else Renderer(images[0].scene, meshes=meshes), load_s, submit)
        report(writer.close())


def _render_input(images: list[PlannedImage], renderer: Renderer, load_s: Sequence[float],
                  submit: Callable[[PlannedImage, Image], None]) -> None:
    """Render one input's images with its ``Renderer`` (its objects prepared once, each view
    rasterized once for all its shadings), handing each to ``submit``; the input's first
    image counts its loading."""
    loaded = False
    for _, by_view in groupby(images, key=lambda image: image.view_index):
        view = list(by_view)
        exr = any(Path(image.output).suffix.lower() == ".exr" for image in view)
        rendered = renderer.images([image.scene for image in view], depth=exr,
                                   method_maps=[image.method_map is not None for image in view])
        for image, result in zip(view, rendered, strict=True):
            if not loaded:
                result.timings_s["load"] = load_s[image.input_index]
                loaded = True
            submit(image, result)


def _write_job(result: Image, image: PlannedImage, encoding: ImageEncoding
               ) -> Callable[[threading.Event], float | None]:
    """The writer's job for one image: write its method map (if any), then the image, the
    map removed again if the image is not written (cancelled, or failed): the two exist
    together or not at all. Returns the seconds it took (None if it was cancelled)."""
    def job(cancelled: threading.Event) -> float | None:
        start = time.perf_counter()
        maps = [] if image.method_map is None else [Path(image.method_map)]
        if maps and not result.save_method_map(maps[0], encoding.compression, cancelled):
            return None
        written = False
        try:
            written = result.save(image.output, encoding.bit_depth, encoding.compression,
                                  encoding.quality, cancelled)
        finally:
            if not written:
                for path in maps:
                    path.unlink(missing_ok=True)
        return time.perf_counter() - start if written else None
    return job


def make_folders(plan: list[PlannedImage], depfile: Path | None) -> None:
    """Make the missing output folders, once every check has passed, and check that each
    takes new files: a folder that cannot be written is found before the first image."""
    files = [*(Path(f) for image in plan for f in image.files),
             *([depfile] if depfile else [])]
    for path in {f.parent: f for f in files}.values():
        make_folder(path, "image" if path != depfile else "dependency file")
        check_folder_takes_files(path, "image" if path != depfile else "dependency file")
