"""Rendering one scene to its output, and the JSON reports of renders."""

from __future__ import annotations

import time
from pathlib import Path

from polyshade_cli.io.image import write_image
from polyshade_cli.io.meshdata import MeshData
from polyshade_cli.pipeline.render import render_scene
from polyshade_cli.scene.model import Scene
from polyshade_cli.shading import METHODS


def render_one(scene: Scene, meshes: dict[Path, MeshData], load_s: float, output: Path,
               bit_depth: int, warnings: tuple[str, ...] | list[str] = ()) -> dict:
    """Render one scene, whose meshes are in ``meshes`` (loaded in ``load_s`` seconds), to
    ``output``; return its JSON report, whose ``warnings`` are the run's ``warnings`` and
    those of the scene's meshes."""
    start = time.perf_counter()
    result = render_scene(scene, meshes)
    t = time.perf_counter()
    write_image(output, result.image, result.depth, result.camera, bit_depth=bit_depth,
                alpha=scene.render.transparent)
    timings = dict(result.timings_s, load=load_s, write=time.perf_counter() - t)
    timings["total"] = time.perf_counter() - start + load_s
    return {
        "outputs": [str(output)],
        "width": scene.render.width,
        "height": scene.render.height,
        "shading": scene.render.shading,
        "shading_by_object": [obj.shading or scene.render.shading for obj in scene.objects],
        "input": str(scene.source or scene.objects[0].mesh),
        "triangles": result.triangles,
        **{METHODS[name].report_key: report for name, report in result.shading_reports.items()},
        "camera": result.camera.describe(),
        "threads": scene.render.threads,
        "warnings": [*warnings, *(w for path in dict.fromkeys(o.mesh for o in scene.objects)
                                  for w in meshes[path].warnings)],
        "timings_s": {k: round(v, 6) for k, v in timings.items()},
    }


def merge_reports(reports: list[dict]) -> dict:
    """One report for several renders: the outputs and summed counts and timings, with each
    render's own report under ``renders``."""
    first = reports[0]
    return {
        "outputs": [o for r in reports for o in r["outputs"]],
        "width": first["width"],
        "height": first["height"],
        "shading": first["shading"],
        "triangles": {k: sum(r["triangles"][k] for r in reports) for k in first["triangles"]},
        "timings_s": {k: round(sum(r["timings_s"][k] for r in reports), 6)
                      for k in first["timings_s"]},
        "warnings": list(dict.fromkeys(w for r in reports for w in r["warnings"])),
        "renders": reports,
    }
