"""Rendering a planned run: each input prepared once, each view rasterized once, every
shading of a view shaded from that one visibility buffer, and the images written by a
background writer while the next ones render.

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
from polyshade_cli.io.image import ImageEncoding, write_image
from polyshade_cli.io.meshdata import MeshData
from polyshade_cli.io.writer import BackgroundWriter
from polyshade_cli.pipeline.composite import color_image, depth_image, png_image
from polyshade_cli.pipeline.prepare import PreparedMesh
from polyshade_cli.pipeline.render import (
    RenderResult,
    channel_header,
    method_map,
    pixel_method_codes,
    prepare_objects,
    rasterize_view,
    render_sampled_view,
    shade_view,
    view_channels,
)


@dataclass(frozen=True)
class WrittenImage:
    """One image of the run, rendered and written.

    Attributes
    ----------
    planned : what was planned.
    result : its render (``image``: a PNG's encoded pixels, an EXR's linear RGBA;
        ``timings_s``: the seconds of the stages it ran; a stage shared by several images
        counts in the first of them: ``load`` and ``prepare`` in an input's first image,
        ``raster`` in a view's first).
    write_s : seconds to encode and write it (on the writer's thread).
    """

    planned: PlannedImage
    result: RenderResult
    write_s: float


def render_planned(plan: Sequence[PlannedImage], meshes: dict[Path, MeshData],
                   load_s: Sequence[float], encoding: ImageEncoding,
                   on_written: Callable[[WrittenImage], None]) -> None:
    """Render and write every image of ``plan``, calling ``on_written`` (in this thread) for
    each one once its file is complete, in the plan's order.

    Parameters
    ----------
    plan : the images, grouped by input and by view as ``plan_images`` makes them.
    meshes : every mesh of the plan, loaded.
    load_s : seconds it took to load each input's meshes, by input index.
    encoding : how the outputs of sRGB levels (PNG, TIFF, JPEG) are encoded.
    on_written : called with each image written.
    """
    def submit(image: PlannedImage, result: RenderResult) -> None:
        writer.submit((image, result), _write_job(result, image, encoding))
        report(writer.finished())

    def report(done: list[tuple[tuple[PlannedImage, RenderResult], float]]) -> None:
        for (image, result), write_s in done:
            on_written(WrittenImage(image, result, write_s))

    with BackgroundWriter(pending=1, threaded=len(plan) > 1) as writer:
        for _, by_input in groupby(plan, key=lambda image: image.input_index):
            _render_input(list(by_input), meshes, load_s, encoding, submit)
        report(writer.close())


def _render_input(images: list[PlannedImage], meshes: dict[Path, MeshData],
                  load_s: Sequence[float], encoding: ImageEncoding,
                  submit: Callable[[PlannedImage, RenderResult], None]) -> None:
    """Prepare one input's objects once and render its views, handing each image to
    ``submit``."""
    start = time.perf_counter()
    objects = prepare_objects(images[0].scene, meshes)
    shared = {"load": load_s[images[0].input_index], "prepare": time.perf_counter() - start}
    for _, by_view in groupby(images, key=lambda image: image.view_index):
        _render_view(list(by_view), objects, shared, encoding, submit)
        shared = {}


def _render_view(images: list[PlannedImage], objects: list[PreparedMesh],
                 shared: dict[str, float], encoding: ImageEncoding,
                 submit: Callable[[PlannedImage, RenderResult], None]) -> None:
    """Rasterize one view once and shade each of its images from that visibility buffer;
    ``shared`` holds the seconds of the stages shared with earlier images, which the first
    image counts. The view's buffers are freed on return, before the next view."""
    if images[0].scene.render.samples > 1:
        _render_sampled_view(images, objects, shared, submit)
        return
    start = time.perf_counter()
    view = rasterize_view(images[0].scene, objects)
    frags = view.fragments
    shared = {**shared, "raster": time.perf_counter() - start}
    depth = None
    for image in images:
        start = time.perf_counter()
        colors, reports = shade_view(view, objects, image.scene)
        settings = image.scene.render
        channels = []
        codes = None  # the method codes, once for the channel and the map
        if image.method_map is not None:
            codes = pixel_method_codes(image.scene, objects, frags, view.face_offsets,
                                       view.camera)
        if Path(image.output).suffix.lower() == ".exr":
            pixels = color_image(frags, colors, settings.background, settings.transparent)
            depth = depth_image(frags) if depth is None else depth
            channels = view_channels(image.scene, objects, frags, view.face_offsets,
                                     view.camera, frags.pixel, codes)
        else:  # only the covered pixels are encoded; the writer compresses
            pixels = png_image(frags.pixel, (frags.height, frags.width), colors,
                               settings.background, settings.transparent,
                               encoding.bit_depth)
        del colors
        timings = {"load": 0.0, "prepare": 0.0, "raster": 0.0, **shared,
                   "shade": time.perf_counter() - start}
        shared = {}
        methods = None if image.method_map is None else method_map(
            image.scene, objects, frags, view.face_offsets, view.camera, codes)
        submit(image, RenderResult(image=pixels, depth=depth, camera=view.camera,
                                   triangles=view.triangles, timings_s=timings,
                                   shading_reports=reports, channels=channels,
                                   method_map=methods))


def _render_sampled_view(images: list[PlannedImage], objects: list[PreparedMesh],
                         shared: dict[str, float],
                         submit: Callable[[PlannedImage, RenderResult], None]) -> None:
    """``_render_view`` with several samples a pixel: the view's images are rendered
    together, band by band (``render_sampled_view``), then handed over."""
    start = time.perf_counter()
    exr = any(Path(image.output).suffix.lower() == ".exr" for image in images)
    maps = any(image.method_map is not None for image in images)
    view = render_sampled_view([image.scene for image in images], objects,
                               data_channels=exr or maps, method_codes=maps)
    depth = depth_image(view.representative) if exr else None
    raster_s = time.perf_counter() - start - sum(s.shade_s for s in view.images)
    shared = {**shared, "raster": raster_s}
    for image, result in zip(images, view.images, strict=True):
        timings = {"load": 0.0, "prepare": 0.0, "raster": 0.0, **shared,
                   "shade": result.shade_s}
        shared = {}
        channels = [] if not exr else view_channels(
            image.scene, objects, view.representative, view.face_offsets, view.sampled_camera,
            view.sample_pixel, result.method_codes)
        methods = None if image.method_map is None else method_map(
            image.scene, objects, view.representative, view.face_offsets, view.sampled_camera,
            result.method_codes)
        submit(image, RenderResult(image=result.image, depth=depth, camera=view.camera,
                                   triangles=view.triangles, timings_s=timings,
                                   shading_reports=result.shading_reports, channels=channels,
                                   method_map=methods))


def _write_job(result: RenderResult, image: PlannedImage, encoding: ImageEncoding
               ) -> Callable[[threading.Event], float | None]:
    """The writer's job for one image: write its method map (if any), then the image, the
    map removed again if the image is not written (cancelled, or failed): the two exist
    together or not at all. Returns the seconds it took (None if it was cancelled)."""
    def job(cancelled: threading.Event) -> float | None:
        start = time.perf_counter()
        maps = [] if image.method_map is None else [Path(image.method_map)]
        if maps and not write_image(maps[0], result.method_map, None, None,
                                    cancelled=cancelled, compression=encoding.compression):
            return None
        written = False
        try:
            written = write_image(Path(image.output), result.image, result.depth,
                                  result.camera, channels=result.channels,
                                  header=channel_header() if result.channels else None,
                                  bit_depth=encoding.bit_depth,
                                  alpha=image.scene.render.transparent, cancelled=cancelled,
                                  compression=encoding.compression, quality=encoding.quality)
        finally:
            if not written:
                for path in maps:
                    path.unlink(missing_ok=True)
        return time.perf_counter() - start if written else None
    return job
