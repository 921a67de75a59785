"""Rendering a planned run: each input prepared once, each view rasterized once, every
shading of a view shaded from that one visibility buffer, and the images written by a
background writer while the next ones render.

Every image is byte-identical to the same image rendered alone: the stages shared between
the images of a view (prepare, camera, rasterization) do not depend on the shading.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from itertools import groupby
from pathlib import Path

from polyshade_cli.cli.plan import PlannedImage
from polyshade_cli.io.image import write_image
from polyshade_cli.io.meshdata import MeshData
from polyshade_cli.io.writer import BackgroundWriter
from polyshade_cli.pipeline.composite import depth_image
from polyshade_cli.pipeline.render import (
    RenderResult,
    prepare_objects,
    rasterize_view,
    shade_view,
)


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
    result: RenderResult
    write_s: float


def render_planned(plan: Sequence[PlannedImage], meshes: dict[Path, MeshData],
                   load_s: Sequence[float], bit_depth: int,
                   on_written: Callable[[WrittenImage], None]) -> None:
    """Render and write every image of ``plan``, calling ``on_written`` (in this thread) for
    each one once its file is complete, in the plan's order.

    Parameters
    ----------
    plan : the images, grouped by input and by view as ``plan_images`` makes them.
    meshes : every mesh of the plan, loaded.
    load_s : seconds it took to load each input's meshes, by input index.
    bit_depth : PNG bits per channel.
    on_written : called with each image written.
    """
    clock = time.perf_counter
    with BackgroundWriter(pending=1) as writer:
        for _, by_input in groupby(plan, key=lambda image: image.input_index):
            by_input = list(by_input)
            t0 = clock()
            objects = prepare_objects(by_input[0].scene, meshes)
            shared = {"load": load_s[by_input[0].input_index], "prepare": clock() - t0}
            for _, by_view in groupby(by_input, key=lambda image: image.view_index):
                by_view = list(by_view)
                t0 = clock()
                view = rasterize_view(by_view[0].scene, objects)
                shared["raster"] = clock() - t0
                depth = None
                for image in by_view:
                    t0 = clock()
                    rgba, reports = shade_view(view, objects, image.scene)
                    if depth is None and Path(image.output).suffix.lower() == ".exr":
                        depth = depth_image(view.fragments)
                    timings = {"load": 0.0, "prepare": 0.0, "raster": 0.0, **shared,
                               "shade": clock() - t0}
                    shared = {}
                    result = RenderResult(image=rgba, depth=depth, camera=view.camera,
                                          triangles=view.triangles, timings_s=timings,
                                          shading_reports=reports)
                    writer.submit(WrittenImage(image, result, 0.0), _write_job(result, image,
                                                                               bit_depth))
                    for done, write_s in writer.finished():
                        on_written(WrittenImage(done.planned, done.result, write_s))
        for done, write_s in writer.close():
            on_written(WrittenImage(done.planned, done.result, write_s))


def _write_job(result: RenderResult, image: PlannedImage, bit_depth: int):
    """The writer's job for one image: write it, return the seconds it took (None if it
    was cancelled)."""
    def job(cancelled) -> float | None:
        start = time.perf_counter()
        written = write_image(Path(image.output), result.image, result.depth, result.camera,
                              bit_depth=bit_depth, alpha=image.scene.render.transparent,
                              cancelled=cancelled)
        return time.perf_counter() - start if written else None
    return job
