"""polyshade's performance report: ``make bench`` prints it and writes docs/performance.md.

Sections (each a markdown table, medians of ``--repeats`` runs):

- renders: in-process stage timings (load, prepare, raster = projection + clipping +
  rasterization, shade = shading + resolve), triangles/s and pixels/s of the render, and the
  peak memory of a fresh process doing that render (each row runs in its own subprocess);
- methods: every shading kernel alone on one visibility buffer, against Gouraud's;
- auto: ``--shading auto``'s shade stage against Phong's, the pixels each method took and
  what an oracle could have given to flat or Gouraud;
- auto constants: the cost constants of ``shading/auto/kernel.py`` beside today's
  measurements of what they stand for, flagged when off by more than a quarter;
- fast-phong against Phong by pixels per triangle;
- batches: shadings x turntable views in one process against one process per image;
- library: ``ps.render`` of a mesh in memory against the in-process stages, the
  ``Renderer`` loop of the issue against the command line's batch, and the package's
  import against the package before the library;
- distributed: ``polyshade batch`` in one process against 1 and 2 local Dask workers
  (wall, user, sys, page faults, stage sums), tasks of 1, 2 and 4 views, Dask's cost per
  task and a batch of 1,000 images;
- planning: ``polyshade batch`` planning 360,000 images, and 5,000 one-image jobs;
- rerun: ``polyshade batch`` of 1,000 images with nothing changed, beyond start-up, and
  its decision per image;
- whole process: ``polyshade render MESH -o out.png`` from a cold shell, with start-up
  (imports), load and write separately;
- threads: the raster stage at 1 and 2 threads;
- scaling: raster time over triangles x image sizes, and a sliver-heavy mesh against a
  regular one of the same triangle count.

Meshes: icospheres generated here and, when ../shared/meshes is present, bunny.ply,
armadillo.obj and igea_1m.ply.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import resource
import statistics
import struct
import subprocess
import sys
import tempfile
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from polyshade_cli import shapes
from polyshade_cli.pipeline.camera import build_camera
from polyshade_cli.pipeline.raster.coverage import TILE
from polyshade_cli.scene.model import RenderSettings, Scene, SceneObject
from polyshade_cli.shading import METHODS

try:
    from polyshade_cli.library.compose import (
        load_meshes,
        prepare_objects,
        rasterize_objects,
        rasterize_view,
        render_sampled_view,
        render_scene,
        scene_lighting,
        shade_view,
    )
except ImportError:  # ``--one`` in an older tree (the A/B section), whose composer it was
    from polyshade_cli.pipeline.render import (
        load_meshes,
        prepare_objects,
        rasterize_objects,
        rasterize_view,
        render_sampled_view,
        render_scene,
        scene_lighting,
        shade_view,
    )

ROOT = Path(__file__).resolve().parents[1]
SHARED = ROOT.parent / "shared" / "meshes"
STAGES = ("load", "prepare", "raster", "shade")


def write_ply(path: Path, vertices: np.ndarray, faces: np.ndarray) -> Path:
    """A minimal binary PLY (float32 positions, int32 triangles)."""
    header = (f"ply\nformat binary_little_endian 1.0\nelement vertex {len(vertices)}\n"
              "property float x\nproperty float y\nproperty float z\n"
              f"element face {len(faces)}\nproperty list uchar int vertex_indices\n"
              "end_header\n").encode()
    rows = np.empty(len(faces), dtype=[("n", "u1"), ("v", "<i4", (3,))])
    rows["n"], rows["v"] = 3, faces
    path.write_bytes(header + vertices.astype("<f4").tobytes() + rows.tobytes())
    return path


def icosphere_file(tmp: Path, level: int) -> tuple[str, Path]:
    v, f, _ = shapes.icosphere(level)
    return f"icosphere {len(f)}", write_ply(tmp / f"icosphere{level}.ply", v, f)


def sliver_file(tmp: Path, count: int) -> tuple[str, Path]:
    """``count`` slivers covering the view once: strips between a row of points along the top
    and the same row shifted by half the width along the bottom, so every triangle is about a
    pixel wide at 1024x1024 while its box is half the image wide and all of it high."""
    n = count // 2
    x = np.linspace(-0.9, 0.9, n + 1)
    top = np.stack([x, np.full(n + 1, 0.9), np.zeros(n + 1)], axis=1)
    bottom = np.stack([x - 0.9, np.full(n + 1, -0.9), np.zeros(n + 1)], axis=1)
    i = np.arange(n)
    faces = np.concatenate([np.stack([i, n + 1 + i, i + 1], axis=1),
                            np.stack([i + 1, n + 1 + i, n + 2 + i], axis=1)])
    return f"slivers {2 * n}", write_ply(tmp / "slivers.ply", np.vstack([top, bottom]), faces)


def evaluated_pixels(mesh: Path, size: tuple[int, int]) -> tuple[int, int, int, int]:
    """How much of its boxes the rasterizer evaluates for a mesh: pixels drawn, (triangle,
    row) pairs of the row spans, pixel centres tested in tiles, and the pixel centres in all
    the triangles' boxes."""
    from polyshade_cli.pipeline.clip import clip_triangles
    from polyshade_cli.pipeline.raster.coverage import SpanChunk, cover_chunks
    from polyshade_cli.pipeline.raster.fragments import rasterize
    from polyshade_cli.pipeline.raster.setup import setup_triangles

    scene = scene_for(mesh, size)
    objects = prepare_objects(scene, load_meshes(scene))
    camera = build_camera(scene.camera, objects[0].vertices, size[0], size[1])
    tris = clip_triangles(camera.project(objects[0].vertices), objects[0].faces, size[0],
                          size[1], camera.near)
    setup = setup_triangles(tris, cull_back=False, perspective=True, width=size[0],
                            height=size[1])
    x0, y0, x1, y1 = setup.boxes_of(setup.drawn)
    box_area = (x1 - x0 + 1) * (y1 - y0 + 1)
    chunks = cover_chunks(setup, size[0], size[1])
    rows = sum(int((c.boxes[:, 3] - c.boxes[:, 1] + 1).sum()) for c in chunks
               if isinstance(c, SpanChunk))
    tested = sum(c.cost for c in chunks if not isinstance(c, SpanChunk))
    frags, _ = rasterize(tris, size[0], size[1], perspective=True)
    return len(frags.pixel), rows, tested, int(box_area.sum())


def shared_files() -> list[tuple[str, Path]]:
    return [(name, SHARED / name) for name in ("bunny.ply", "armadillo.obj", "igea_1m.ply")
            if (SHARED / name).is_file()]


def scene_for(mesh: Path, size: tuple[int, int], shading: str = "phong",
              threads: int = 1) -> Scene:
    return Scene(objects=(SceneObject(mesh=mesh),),
                 render=RenderSettings(width=size[0], height=size[1], shading=shading,
                                       threads=threads))


def one_render(mesh: Path, size: tuple[int, int], shading: str, repeats: int,
               threads: int) -> dict:
    """Median stage timings of ``repeats`` in-process renders, and this process's peak RSS
    (run it in a fresh process: see ``--one``)."""
    scene = scene_for(mesh, size, shading, threads)
    t = time.perf_counter()
    meshes = load_meshes(scene)
    load = time.perf_counter() - t
    runs = [render_scene(scene, meshes) for _ in range(repeats)]
    out = {s: statistics.median(r.timings_s[s] for r in runs) for s in STAGES[1:]}
    out["load"] = load
    out["render"] = statistics.median(r.timings_s["raster"] + r.timings_s["shade"] for r in runs)
    out["triangles"] = runs[0].triangles["input"]
    out["pixels"] = int(np.isfinite(runs[0].depth).sum())
    out["peak_mb"] = peak_rss_mb()
    return out


def peak_rss_mb() -> float:
    """This process's peak RSS (MB) since it started its program: Linux's VmHWM, which,
    unlike ``ru_maxrss``, does not count the memory of the parent it was forked from (after
    the bench's own in-process sections that is most of it)."""
    try:
        for line in Path("/proc/self/status").read_text().splitlines():
            if line.startswith("VmHWM:"):
                return int(line.split()[1]) / 1024
    except OSError:
        pass
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def render_in_subprocess(mesh: Path, size: tuple[int, int], shading: str, repeats: int,
                         threads: int = 1, package: Path | None = None) -> dict:
    """``one_render`` in a fresh interpreter, so its peak memory is this render's alone;
    with the ``polyshade_cli`` of the checkout ``package`` if given."""
    env = dict(os.environ, PYTHONPATH=str(package)) if package else None
    proc = subprocess.run([sys.executable, __file__, "--one", str(mesh), f"{size[0]},{size[1]}",
                           shading, str(repeats), str(threads)],
                          capture_output=True, text=True, check=True, env=env)
    return json.loads(proc.stdout)


def table(header: list[str], rows: list[list]) -> str:
    """A markdown table; floats with 3 decimals."""
    def cell(v):
        return f"{v:.3f}" if isinstance(v, float) else str(v)

    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(cell(v) for v in row) + " |" for row in rows]
    return "\n".join(lines)


def composite(view, colors: np.ndarray, scene: Scene) -> None:
    """The colour and depth images ``render_scene`` composes from a view's colours."""
    from polyshade_cli.pipeline.composite import color_image, depth_image

    color_image(view.fragments, colors, scene.render.background, scene.render.transparent)
    depth_image(view.fragments)


def stage_times(mesh: Path, size: tuple[int, int], repeats: int) -> dict[str, float]:
    """Median seconds of each step of prepare, raster and shade (Phong, 1 thread) for one
    mesh, in this process, after one warm-up render: the steps ``render_scene`` runs, called
    one by one."""
    from polyshade_cli.library.compose import shade_view
    from polyshade_cli.pipeline.camera import build_camera
    from polyshade_cli.pipeline.clip import clip_triangles
    from polyshade_cli.pipeline.normals import face_normals, welded_crease_normals
    from polyshade_cli.pipeline.raster import visibility
    from polyshade_cli.pipeline.raster.fragments import pixel_barycentrics
    from polyshade_cli.pipeline.raster.setup import setup_triangles
    from polyshade_cli.pipeline.transform import transform_mesh

    scene = scene_for(mesh, size)
    meshes = load_meshes(scene)
    data = meshes[scene.objects[0].mesh]
    render_scene(scene, meshes)
    runs: dict[str, list[float]] = {}

    def timed_step(name: str, step, *args, **kwargs):
        t = time.perf_counter()
        out = step(*args, **kwargs)
        runs.setdefault(name, []).append(time.perf_counter() - t)
        return out

    for _ in range(repeats):
        positions, faces, _ = timed_step("prepare: transform", transform_mesh, data.vertices,
                                         data.faces, None, np.eye(4))
        geometric = timed_step("prepare: face normals", face_normals, positions, faces)
        timed_step("prepare: vertex normals (welded, crease-split)", welded_crease_normals,
                   positions, faces, geometric, scene.render.crease_angle)
        objects = prepare_objects(scene, meshes)
        o = objects[0]
        camera = timed_step("raster: camera", build_camera, scene.camera, o.vertices, *size)
        hom = timed_step("raster: projection", camera.project, o.vertices)
        tris = timed_step("raster: clip", clip_triangles, hom, o.faces, *size, camera.near)
        setup = timed_step("raster: set-up", setup_triangles, tris, False, True, *size)
        drawn = setup.drawn
        front, back = drawn[setup.front[drawn]], drawn[~setup.front[drawn]]
        keys = timed_step("raster: coverage and visibility, front faces",
                          visibility._resolve, setup, front, *size, 1)
        hidden = timed_step("raster: occlusion test of back faces", visibility.hidden_behind,
                            setup, back, keys, *size)
        keys_back = timed_step("raster: coverage and visibility, back faces left",
                               visibility._resolve, setup, back[~hidden], *size, 1)
        np.minimum(keys, keys_back, out=keys)
        pixel = np.flatnonzero(keys != visibility.EMPTY_KEY)
        r = (keys[pixel] & np.uint64(0xFFFF_FFFF)).astype(np.int64)
        timed_step("raster: barycentrics of the visible pixels", pixel_barycentrics, setup, r,
                   pixel, size[0], False)
        view = rasterize_view(scene, objects)
        colors, _ = timed_step("shade: Phong kernel", shade_view, view, objects, scene)
        timed_step("shade: colour and depth images", composite, view, colors, scene)
    return {k: statistics.median(v) for k, v in runs.items()}


def stages_section(tmp: Path, repeats: int) -> str:
    """Where the time goes: every step of prepare, raster and shade, for a mesh of large
    triangles (the 80k icosphere) and the shared meshes bunny.ply and igea_1m.ply."""
    meshes = [(*icosphere_file(tmp, 6), (1024, 1024))]
    meshes += [(name, path, (1024, 1024)) for name, path in shared_files()
               if name != "armadillo.obj"]
    meshes += [(f"{name} 3840x2160", path, (3840, 2160)) for name, path in shared_files()
               if name == "bunny.ply"]
    columns = {name: stage_times(path, size, max(repeats, 3)) for name, path, size in meshes}
    steps = list(next(iter(columns.values())))
    rows = [[step, *(columns[name][step] for name, _, _ in meshes)] for step in steps]
    rows.append(["total", *(sum(columns[name].values()) for name, _, _ in meshes)])
    counts = [evaluated_pixels(path, size) for _, path, size in meshes]
    rows.append(["pixels drawn", *(f"{c[0]:,}" for c in counts)])
    rows.append(["pixel centres tested, every triangle that can draw",
                 *(f"{c[2]:,}" for c in counts)])
    return ("## Where the time goes (Phong, 1 thread)\n\nAt 1024x1024 unless the column "
            "says otherwise. Each step of prepare, "
            "raster and shade called on its own, in one process after a warm-up render; "
            "medians, seconds. Rasterization is set-up (fixed point, boxes, which triangles "
            "can draw), coverage and visibility of the front faces, the occlusion test that "
            "skips the back faces they hide, the back faces left, and the barycentrics of the "
            "visible pixels.\n\n"
            + table(["step", *(name for name, _, _ in meshes)], rows))


def renders_section(tmp: Path, repeats: int) -> str:
    cases = [(*icosphere_file(tmp, 6), (1024, 1024)), (*icosphere_file(tmp, 8), (1024, 1024))]
    for name, path in shared_files():
        cases.append((name, path, (1024, 1024)))
        if name == "bunny.ply":
            cases.append((name, path, (3840, 2160)))
        if name == "igea_1m.ply":
            cases.append((name, path, (3840, 2160)))
    rows = []
    for name, path, size in cases:
        t = render_in_subprocess(path, size, "phong", repeats)
        rows.append([name, t["triangles"], f"{size[0]}x{size[1]}", t["pixels"], t["load"],
                     t["prepare"], t["raster"], t["shade"], t["render"],
                     f"{t['triangles'] / t['render'] / 1e6:.2f}M",
                     f"{t['pixels'] / t['render'] / 1e6:.2f}M", f"{t['peak_mb']:.0f}"])
        print(f"  {name} {size}: render {t['render']:.3f} s", file=sys.stderr)
    return ("## In-process renders (Phong, 1 thread)\n\n"
            "`render` = raster + shade: projection, clipping, rasterization, shading and "
            "resolve, not loading or writing. Peak memory: the whole process (Python, NumPy, "
            "the mesh and every intermediate array).\n\n"
            + table(["mesh", "triangles", "size", "pixels drawn", "load (s)", "prepare (s)",
                     "raster (s)", "shade (s)", "render (s)", "triangles/s", "pixels/s",
                     "peak RSS (MB)"], rows))


def time_kernels(mesh: Path, size: tuple[int, int], repeats: int,
                 methods: tuple[str, ...] = tuple(METHODS)) -> dict:
    """Median time of each shading kernel alone on one visibility buffer of ``mesh``, and
    under "report" the fast-phong report with the pixel count."""
    scene = scene_for(mesh, size)
    objects = prepare_objects(scene, load_meshes(scene))
    camera = build_camera(scene.camera, objects[0].vertices, size[0], size[1])
    frags, _, _ = rasterize_objects(objects, camera, scene)
    lighting = scene_lighting(scene, camera)
    material = scene.objects[0].material
    times = {}
    for name in methods:
        samples = []
        method = METHODS[name]
        options = method.options_of(scene.render)
        for _ in range(repeats):
            start = time.perf_counter()
            _, report = method.kernel(frags, objects[0], camera, lighting, material, options)
            samples.append(time.perf_counter() - start)
        times[name] = statistics.median(samples)
        if name == "fast-phong":
            times["report"] = {"pixels": len(frags.face), "triangles": report["triangles"],
                               "error_sampled": report["error_sampled"],
                               "fallback": sum(v for k, v in report.items()
                                               if k.startswith("fallback_"))}
    return times


def methods_section(tmp: Path, repeats: int) -> str:
    rows = []
    for name, path in [icosphere_file(tmp, 6), *shared_files()[:1]]:
        kernels = time_kernels(path, (1024, 1024), repeats)
        fallback = kernels.pop("report")["fallback"]
        for method, seconds in kernels.items():
            rows.append([name, method, seconds, f"{seconds / kernels['gouraud']:.2f}",
                         fallback if method == "fast-phong" else ""])
    return ("## Shading kernels alone (1024x1024)\n\nEach kernel on one visibility buffer. "
            "The text claims Fast Phong about 2x Gouraud and Phong 6-7x Gouraud (1980s "
            "scalar code).\n\n"
            + table(["mesh", "method", "kernel (s)", "x Gouraud", "fast-phong fallbacks"],
                    rows))


def fast_phong_section(tmp: Path, repeats: int) -> str:
    cases = [(*icosphere_file(tmp, level), (1024, 1024)) for level in (3, 4, 5, 6, 7)]
    if (SHARED / "bunny.ply").is_file():
        cases += [("bunny.ply", SHARED / "bunny.ply", size)
                  for size in ((1024, 1024), (3840, 2160))]
    rows = []
    for name, mesh, size in cases:
        times = time_kernels(mesh, size, repeats, ("phong", "fast-phong"))
        report = times.pop("report")
        rows.append([name, f"{size[0]}x{size[1]}",
                     f"{report['pixels'] / report['triangles']:.1f}", times["phong"],
                     times["fast-phong"], f"{times['phong'] / times['fast-phong']:.2f}",
                     report["error_sampled"], report["fallback"]])
    return ("## fast-phong against Phong by pixels per triangle\n\nKernels alone; fast-phong "
            "trades Phong's per-pixel normalisation for a per-triangle set-up.\n\n"
            + table(["mesh", "size", "pixels/triangle", "Phong (s)", "fast-phong (s)",
                     "Phong / fast-phong", "sampled", "fallback"], rows))


def whole_process_section(tmp: Path, repeats: int) -> str:
    exe = str(Path(sys.executable).with_name("polyshade"))
    startup = statistics.median(
        timed([sys.executable, "-c", "import polyshade_cli.cli"]) for _ in range(repeats))
    rows = []
    for name, path in [icosphere_file(tmp, 6), *shared_files()]:
        runs = []
        for _ in range(repeats):
            out = tmp / "whole.png"
            t = time.perf_counter()
            proc = subprocess.run([exe, "render", str(path), "-o", str(out), "--resolution",
                                   "1024,1024", "--json", "--quiet"], capture_output=True,
                                  text=True, check=True)
            wall = time.perf_counter() - t
            runs.append((wall, json.loads(proc.stdout)["timings_s"]))
        wall = statistics.median(w for w, _ in runs)
        stage = {k: statistics.median(r[k] for _, r in runs)
                 for k in ("load", "raster", "shade", "write")}
        rows.append([name, wall, startup, stage["load"], stage["raster"] + stage["shade"],
                     stage["write"]])
    return ("## Whole process (`polyshade render MESH -o out.png --resolution 1024,1024`)\n\n"
            f"Start-up: `python -c 'import polyshade_cli.cli'`, {startup:.3f} s (trimesh and "
            "OpenImageIO are imported where they are used, inside load and write).\n\n"
            + table(["mesh", "wall (s)", "start-up (s)", "load (s)", "render (s)",
                     "write (s)"], rows))


def write_png(path: Path, pixels: np.ndarray, camera, level: int | None) -> None:
    """Write encoded PNG pixels (H, W, 3) uint8 as polyshade does at zlib ``level``, or, if
    None, at level 6 after libpng's default filter choice (what polyshade wrote before)."""
    import OpenImageIO as oiio

    from polyshade_cli.io.image import write_image

    if level is not None:
        write_image(path, pixels, None, camera, compression=level)
        return
    spec = oiio.ImageSpec(pixels.shape[1], pixels.shape[0], 3, oiio.UINT8)
    spec.attribute("png:compressionLevel", 6)
    out = oiio.ImageOutput.create(str(path))
    out.open(str(path), spec)
    out.write_image(pixels)
    out.close()


def png_section(tmp: Path, repeats: int) -> str:
    """Write time and file size of PNG outputs at every zlib level of ``--png-compression``,
    after the Up filter polyshade uses, and at level 6 after libpng's default filter choice
    (each of the five filters tried per row)."""
    from polyshade_cli.io.image import png_pixels
    from polyshade_cli.scene.sections import load_scene

    scenes = [("still-life.toml 640x480", load_scene(ROOT / "scenes" / "still-life.toml",
                                                     METHODS))]
    scenes += [(f"{name} 1024x1024", scene_for(path, (1024, 1024)))
               for name, path in shared_files()[:1]]
    rows = []
    for name, scene in scenes:
        result = render_scene(scene)
        pixels = png_pixels(result.image, 8, False)
        for level in [*range(10), None]:
            label = ("6, libpng's filter choice (before)" if level is None
                     else f"{level}{' (default)' if level == 6 else ''}, Up filter")
            path = tmp / "level.png"
            times = []
            for _ in range(repeats):
                t = time.perf_counter()
                write_png(path, pixels, result.camera, level)
                times.append(time.perf_counter() - t)
            rows.append([name, label, statistics.median(times), path.stat().st_size])
    return ("## PNG compression (`--png-compression LEVEL`)\n\nWriting a rendered image's "
            "encoded pixels (OpenImageIO, libpng and zlib), median of the runs, and the file's "
            "size.\n\n" + table(["image", "zlib level", "write (s)", "bytes"], rows))


def adversarial_section(tmp: Path, repeats: int) -> str:
    """Whole-process time of one triangle repeated 10^6 times, as an OBJ (3 vertices) and as
    a binary STL (3 10^6 coincident corners to weld): every stage must stay near-linear."""
    exe = str(Path(sys.executable).with_name("polyshade"))
    n = 10**6
    obj = tmp / "repeated.obj"
    obj.write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\n" + "f 1 2 3\n" * n)
    stl = tmp / "repeated.stl"
    facet = struct.pack("<12f", 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1, 0) + b"\0\0"
    stl.write_bytes(b"polyshade bench".ljust(80) + struct.pack("<I", n) + facet * n)
    rows = []
    for name, path in (("triangle x 10^6 (OBJ)", obj), ("triangle x 10^6 (STL)", stl)):
        wall = timed([exe, "render", str(path), "-o", str(tmp / "repeated.png"),
                      "--resolution", "1024,1024", "--quiet"])
        rows.append([name, f"{n:,}", wall])
    return ("## Adversarial inputs (`polyshade render MESH -o out.png --resolution 1024,1024`,"
            " one run)\n\n" + table(["mesh", "triangles", "wall (s)"], rows))


PEAK_OF_CHILD = ("import resource, subprocess, sys; subprocess.run(sys.argv[1:], check=True, "
                 "capture_output=True); print(resource.getrusage(resource.RUSAGE_CHILDREN)"
                 ".ru_maxrss)")
"""A Python that runs a command and prints its peak RSS (kB): each measurement in a process
of its own, whose children's peak is that one command's."""


def render_peak_bytes(mesh: Path, output: Path, size: tuple[int, int]) -> float:
    """Peak RSS (bytes) of ``polyshade render MESH -o OUTPUT --resolution W,H``."""
    exe = str(Path(sys.executable).with_name("polyshade"))
    proc = subprocess.run([sys.executable, "-c", PEAK_OF_CHILD, exe, "render", str(mesh), "-o",
                           str(output), "--resolution", f"{size[0]},{size[1]}", "--quiet"],
                          capture_output=True, text=True, check=True)
    return int(proc.stdout) * 1024.0


def large_image_section(tmp: Path, repeats: int) -> str:
    """Peak memory per pixel of large images of a 20-triangle icosahedron (the image's own
    arrays, not the mesh's), PNG and EXR, beyond that of a 64 x 64 render of it."""
    v, f = shapes.icosahedron()
    mesh = write_ply(tmp / "icosahedron.ply", v, f)
    rows = []
    for size, suffix in (((16384, 4096), ".png"), ((16384, 4096), ".exr")):
        small = render_peak_bytes(mesh, tmp / f"small{suffix}", (64, 64))
        large = render_peak_bytes(mesh, tmp / f"large{suffix}", size)
        pixels = size[0] * size[1]
        rows.append([f"{size[0]}x{size[1]}{suffix}", f"{pixels:,}", large / 2**20,
                     small / 2**20, (large - small) / pixels])
    return ("## Large images (`polyshade render icosahedron.ply -o out.png --resolution W,H`)"
            "\n\nPeak RSS of the whole process, and per pixel beyond that of a 64 x 64 render "
            "of the same 20-triangle mesh (the interpreter, NumPy and OpenImageIO).\n\n"
            + table(["image", "pixels", "peak RSS (MB)", "64 x 64 (MB)", "bytes per pixel"],
                    rows))


TIMED_PEAK_OF_CHILD = ("import resource, subprocess, sys, time; t = time.perf_counter(); "
                       "p = subprocess.run(sys.argv[1:], check=True, capture_output=True, "
                       "text=True); w = time.perf_counter() - t; print(w, resource.getrusage("
                       "resource.RUSAGE_CHILDREN).ru_maxrss); print(p.stdout)")
"""Runs a command, prints its wall time (s) and peak RSS (kB), then its stdout."""


def measured(command: list[str]) -> tuple[float, float, str]:
    """Wall seconds, peak RSS (bytes) and stdout of ``command``, in a process of its own."""
    proc = subprocess.run([sys.executable, "-c", TIMED_PEAK_OF_CHILD, *command],
                          capture_output=True, text=True, check=True)
    head, _, out = proc.stdout.partition("\n")
    wall, peak = head.split()
    return float(wall), int(peak) * 1024.0, out


def batch_runs(exe: str, mesh: Path, out: Path, shadings: list[str], views: int,
               singles: int) -> tuple[float, float, dict, list[float], float]:
    """One run of ``render MESH --shading S,... --turntable V`` in one process, then the
    first ``singles`` of its images as one process each: the batch's wall seconds, peak RSS
    and summed stage seconds, the single processes' wall seconds, and the peak RSS of the
    first of them."""
    common = ["--resolution", "1024,1024", "--quiet"]
    wall, peak, report = measured([exe, "render", str(mesh), "-o",
                                   str(out / "{shading}-{view}.png"), "--shading",
                                   ",".join(shadings), "--turntable", str(views), "--json",
                                   *common])
    stages = json.loads(report)["timings_s"]
    single_walls, single_peak = [], 0.0
    images = [(s, k) for k in range(views) for s in shadings][:singles]
    for shading, k in images:
        w, p, _ = measured([exe, "render", str(mesh), "-o", str(out / "single.png"),
                            "--shading", shading, "--camera-azimuth-angle",
                            repr(360.0 * k / views), *common])
        single_walls.append(w)
        single_peak = single_peak or p
    return wall, peak, stages, single_walls, single_peak


def batch_section(tmp: Path, repeats: int) -> str:
    """A batch of shadings x turntable views in one process against one process per image,
    interleaved run by run (bunny: 4 x 8, igea_1m: 2 x 4, both at 1024 x 1024)."""
    exe = str(Path(sys.executable).with_name("polyshade"))
    methods = ["flat", "gouraud", "phong", "fast-phong"]
    cases = [("bunny.ply", methods, 1, 4), ("bunny.ply", methods, 8, 8),
             ("igea_1m.ply", ["flat", "phong"], 4, 2)]
    oiio = (measured([sys.executable, "-c", "import numpy, OpenImageIO"])[1]
            - measured([sys.executable, "-c", "import numpy"])[1]) / 2**20
    rows, splits = [], []
    for name, shadings, views, singles in cases:
        mesh = SHARED / name
        if not mesh.exists():
            continue
        runs = [batch_runs(exe, mesh, tmp / "batch", shadings, views, singles)
                for _ in range(repeats)]
        images = len(shadings) * views
        batch = statistics.median(r[0] for r in runs) / images
        single = statistics.median(w for r in runs for w in r[3])
        peak, single_peak = (statistics.median(r[i] for r in runs) for i in (1, 4))
        rows.append([name, f"{len(shadings)} x {views}", single, batch, f"{batch / single:.2f}",
                     f"{1 / single:.2f}", f"{1 / batch:.2f}", peak / 2**20, single_peak / 2**20,
                     f"{peak / single_peak:.2f}"])
        stages = {k: statistics.median(r[2][k] for r in runs)
                  for k in ("load", "prepare", "raster", "shade", "write")}
        splits.append([f"{name}, {len(shadings)} x {views}", *stages.values()])
    if not rows:
        return "## Batches\n\nNeeds ../shared/meshes (bunny.ply, igea_1m.ply)."
    return ("## Batches (`polyshade render MESH -o 'out/{shading}-{view}.png' --shading ... "
            "--turntable N --resolution 1024,1024`)\n\n"
            "The same images made by one process (each view rasterized once for its "
            "shadings, each image compressed by the background writer while the next one "
            "renders) and by one `polyshade render` process per image (the first images of "
            "the batch, each alone), interleaved run by run; wall time of whole processes, "
            f"start-up included. A single image's process loads OpenImageIO ({oiio:.0f} MB "
            "of peak RSS beside NumPy's) only to write, after its peak; a batch has it "
            "loaded while it renders its second image on.\n\n"
            + table(["mesh", "shadings x views", "per image, one process each (s)",
                     "per image, batch (s)", "batch / one each", "images/s one each",
                     "images/s batch", "peak RSS batch (MB)", "peak RSS one image (MB)",
                     "RSS ratio"], rows)
            + "\n\nStage seconds of the batch, summed over its images (write runs on its own "
            "thread, beside the others):\n\n"
            + table(["mesh", "load", "prepare", "raster", "shade", "write"], splits))


def library_mesh(tmp: Path) -> tuple[str, Path]:
    """The library section's mesh: bunny.ply from ../shared/meshes, else a trimesh icosphere
    (20,480 triangles) written as a PLY."""
    if (SHARED / "bunny.ply").is_file():
        return "bunny.ply", SHARED / "bunny.ply"
    import trimesh

    sphere = trimesh.creation.icosphere(subdivisions=5)
    return (f"trimesh icosphere {len(sphere.faces)}",
            write_ply(tmp / "trimesh-icosphere.ply", sphere.vertices, sphere.faces))


def in_memory_runs(mesh: Path, size: tuple[int, int], repeats: int) -> dict[str, list[float]]:
    """Seconds of ``ps.render`` of the mesh in memory, as ``(vertices, faces)`` and as a
    ``trimesh.Trimesh``, and of ``render_scene`` with the file's meshes loaded (prepare,
    raster and shade, no load), interleaved run by run after a warm-up round (Phong, 1
    thread); the images checked equal."""
    import trimesh

    import polyshade_cli as ps

    scene = scene_for(mesh, size)
    meshes = load_meshes(scene)
    data = meshes[mesh]
    arrays = (data.vertices, data.faces)
    tri = trimesh.load(mesh, process=False)
    cases = {"ps.render((vertices, faces))": lambda: ps.render(arrays, resolution=size).color,
             "ps.render(trimesh.Trimesh)": lambda: ps.render(tri, resolution=size).color,
             "render_scene, mesh loaded": lambda: render_scene(scene, meshes).color.rgba}
    runs: dict[str, list[float]] = {name: [] for name in cases}
    images = {name: make() for name, make in cases.items()}  # the warm-up round
    first = next(iter(images.values()))
    for name, image in images.items():
        assert np.array_equal(image, first), f"{name}: another image"
    for k in range(repeats):
        for name, make in rounds(cases, k):
            start = time.perf_counter()
            make()
            runs[name].append(time.perf_counter() - start)
    return runs


def rounds(cases: dict, k: int) -> list:
    """Round ``k``'s order of the cases' items: forward in even rounds, backward in odd ones
    (ABC CBA ...), so that no case always runs first or after the same one."""
    items = list(cases.items())
    return items if k % 2 == 0 else items[::-1]


LIBRARY_LOOP = """
import contextlib, json, sys, time
from pathlib import Path
import polyshade_cli as ps
mesh, out, threaded = sys.argv[1], Path(sys.argv[2]), sys.argv[3] == "1"
sums = {}
r = ps.Renderer(mesh, resolution=(1024, 1024))
with ps.ImageWriter() if threaded else contextlib.nullcontext() as save:
    for k, view in enumerate(r.turntable(8)):
        for shading in ("flat", "gouraud", "phong", "fast-phong"):
            img = r.render(view, shading=shading)
            for key, v in img.timings_s.items():
                sums[key] = sums.get(key, 0.0) + v
            path = out / f"{k}-{shading}.png"
            if save is None:
                start = time.perf_counter()
                img.save(path)
                sums["write"] = sums.get("write", 0.0) + time.perf_counter() - start
            else:
                save(img, path)
print(json.dumps(sums))
"""
"""``python -c LIBRARY_LOOP MESH OUT THREADED``: the issue's ``Renderer`` loop, bunny's 8
views x 4 shadings at 1024 x 1024 saved as PNGs, by ``Image.save`` in the loop or
(THREADED 1) by an ``ImageWriter``; prints the stage seconds summed over the images."""

LOOP_SHADINGS = ("flat", "gouraud", "phong", "fast-phong")

TIMED_CPU_OF_CHILD = ("import resource, subprocess, sys, time; t = time.perf_counter(); "
                      "p = subprocess.run(sys.argv[1:], check=True, capture_output=True, "
                      "text=True); w = time.perf_counter() - t; "
                      "u = resource.getrusage(resource.RUSAGE_CHILDREN); "
                      "print(w, u.ru_maxrss, u.ru_utime + u.ru_stime); print(p.stdout)")
"""Runs a command, prints its wall time (s), peak RSS (kB) and CPU time (s, user + system,
every thread), then its stdout."""


def measured_cpu(command: list[str]) -> tuple[float, float, float, str]:
    """Wall seconds, peak RSS (bytes), CPU seconds and stdout of ``command``, in a process
    of its own."""
    proc = subprocess.run([sys.executable, "-c", TIMED_CPU_OF_CHILD, *command],
                          capture_output=True, text=True, check=True)
    head, _, out = proc.stdout.partition("\n")
    wall, peak, cpu = head.split()
    return float(wall), int(peak) * 1024.0, float(cpu), out


def loop_runs(mesh: Path, tmp: Path, repeats: int
              ) -> dict[str, list[tuple[float, float, float, dict]]]:
    """Whole processes making the 32 images, interleaved run by run: the library loop
    saving synchronously, the command line (``--turntable 8 --shading ...``), and the
    library loop saving through an ``ImageWriter``; wall seconds, peak RSS, CPU seconds and
    summed stage seconds of each run. The outputs of the first round are checked byte-identical."""
    exe = str(Path(sys.executable).with_name("polyshade"))
    outs = {name: tmp / "loop" / name for name in ("library", "cli", "threaded")}
    commands = {
        "library": [sys.executable, "-c", LIBRARY_LOOP, str(mesh), str(outs["library"]), "0"],
        "cli": [exe, "render", str(mesh), "--turntable", "8", "--shading",
                ",".join(LOOP_SHADINGS), "-o", str(outs["cli"] / "{view}-{shading}.png"),
                "--resolution", "1024,1024", "--json", "--quiet"],
        "threaded": [sys.executable, "-c", LIBRARY_LOOP, str(mesh), str(outs["threaded"]),
                     "1"]}
    runs: dict[str, list[tuple[float, float, float, dict]]] = {name: [] for name in commands}
    for k in range(repeats):
        for name, command in rounds(commands, k):
            outs[name].mkdir(parents=True, exist_ok=True)
            wall, peak, cpu, out = measured_cpu(command)
            stages = json.loads(out)
            runs[name].append((wall, peak, cpu, stages.get("timings_s", stages)))
        print(f"  loop round {k}: " + ", ".join(f"{name} {r[-1][0]:.2f} s"
                                                for name, r in runs.items()), file=sys.stderr)
        if k == 0:
            for path in sorted(outs["cli"].iterdir()):
                for name in ("library", "threaded"):
                    assert (outs[name] / path.name).read_bytes() == path.read_bytes(), path
    return runs


def library_base() -> str:
    """The commit before the library: the parent of the one that added
    ``polyshade_cli/library``."""
    added = subprocess.run(["git", "-C", str(ROOT), "log", "--diff-filter=A", "--format=%H",
                            "--", "polyshade_cli/library/__init__.py"],
                           capture_output=True, text=True, check=True).stdout.split()
    return f"{added[-1][:12]}^"


def import_runs(roots: dict[str, Path], repeats: int) -> tuple[dict[str, list[float]],
                                                               dict[str, bool]]:
    """Wall seconds of fresh ``python -P -c "import polyshade_cli"`` processes with the
    package of each root (None: ``-c pass``, the interpreter alone), interleaved; and
    whether each import imports NumPy."""
    def command(root: Path | None, code: str) -> tuple[list[str], dict | None]:
        env = dict(os.environ, PYTHONPATH=str(root)) if root else None
        return [sys.executable, "-P", "-c", code if root else "pass"], env

    runs: dict[str, list[float]] = {name: [] for name in roots}
    for k in range(repeats):
        for name, root in rounds(roots, k):
            args, env = command(root, "import polyshade_cli")
            start = time.perf_counter()
            subprocess.run(args, env=env, check=True, capture_output=True)
            runs[name].append(time.perf_counter() - start)
    code = ("import sys, polyshade_cli; assert polyshade_cli.__file__.startswith(sys.argv[1]);"
            " print('numpy' in sys.modules)")
    numpy = {}
    for name, root in roots.items():
        if root:
            args, env = command(root, code)
            numpy[name] = subprocess.run([*args, str(root)], env=env, check=True,
                                         capture_output=True, text=True).stdout.strip() == "True"
    return runs, numpy


def paired_ratio(a: list[float], b: list[float]) -> float:
    """The median of the run-by-run ratios a / b of interleaved runs."""
    return statistics.median(x / y for x, y in zip(a, b, strict=True))


def library_section(tmp: Path, repeats: int) -> str:
    """Issue 25's targets for the library: ``ps.render`` of a mesh in memory against the
    in-process stages of its file (at most 1.05x), the ``Renderer`` loop of 8 views x 4
    shadings saved as PNGs against ``polyshade render --turntable 8 --shading ...`` (at most
    1.1x a image), and ``import polyshade_cli`` against the package before the library (at
    most 1.2x); every measurement interleaved run by run, medians of at least 7."""
    from ab import ROOT as NEW
    from ab import checkout

    repeats = max(repeats, 7)
    name, mesh = library_mesh(tmp)
    size = (1024, 1024)
    memory = in_memory_runs(mesh, size, 3 * repeats)  # 0.2 s renders: more rounds
    base_s = memory["render_scene, mesh loaded"]
    rows = [[case, statistics.median(s), f"{paired_ratio(s, base_s):.3f}"]
            for case, s in memory.items()]
    text = (f"## The library (`import polyshade_cli as ps`, {name})\n\n"
            f"In this process at {size[0]}x{size[1]} (Phong, 1 thread): `ps.render` of the "
            "mesh already in memory (its checks, prepare, raster and shade) against "
            "`library.compose.render_scene` of the file with its mesh loaded (prepare, raster "
            f"and shade), after a warm-up round; {3 * repeats} interleaved rounds (in turn "
            "forward and backward, as all the rounds here), the images "
            "equal. Ratio: the median of the rounds' ratios (target at most 1.05).\n\n"
            + table(["render", "median (s)", "/ render_scene"], rows))
    loops = loop_runs(mesh, tmp, max(repeats, 7))
    images = 8 * len(LOOP_SHADINGS)
    walls = {k: [r[0] / images for r in v] for k, v in loops.items()}
    cpus = {k: [r[2] / images for r in v] for k, v in loops.items()}
    labels = {"library": "`Renderer` loop, `save` in the loop",
              "cli": "`polyshade render --turntable 8 --shading flat,gouraud,phong,fast-phong`",
              "threaded": "`Renderer` loop, saved by `ImageWriter`"}
    stages = ("load", "prepare", "raster", "shade", "write")
    rows = [[labels[k], statistics.median(walls[k]), f"{paired_ratio(walls[k], walls['cli']):.2f}",
             statistics.median(cpus[k]), f"{paired_ratio(cpus[k], cpus['cli']):.2f}",
             f"{statistics.median(r[1] for r in v) / 2**20:.0f}",
             *(statistics.median(r[3][stage] for r in v) if stage in v[0][3] else ""
               for stage in stages)]
            for k, v in loops.items()]
    text += (f"\n\nThe issue's loop (`r = ps.Renderer(MESH, resolution=(1024, 1024))`, "
             "`r.render(view, shading=s).save(...)` for the 8 views of `r.turntable(8)` x 4 "
             "shadings) against the command line making the same 32 PNGs (byte-identical, "
             "checked), each run a fresh process: wall time a image with everything in it "
             "(start-up, imports, load, render, write), nothing subtracted; "
             f"{max(repeats, 7)} interleaved rounds, medians; ratio: the median of the "
             "rounds' ratios to the command line (target at most 1.1). CPU: user and system "
             "seconds of every thread of the process (the work, whatever overlaps and "
             "whatever else runs on the machine). Stage seconds are "
             "summed over the images; `r.render` keeps a view's rasterization for the next "
             "shading of it, as the command line rasterizes a view once for its 4; the "
             "command line's and `ImageWriter`'s writes run beside the rendering (no write "
             "column where they are not measured in the loop).\n\n"
             + table(["run", "wall a image (s)", "/ command line", "CPU a image (s)",
                      "CPU / command line", "peak RSS (MB)",
                      *(f"{s} (s)" for s in stages)], rows))
    base = library_base()
    with checkout(base) as old:
        runs, numpy = import_runs({"python": None, "old": old, "new": NEW},
                                  max(repeats, 7) * 3)
    rows = [["`python -P -c pass` (the interpreter alone)", statistics.median(runs["python"]),
             "", ""],
            [f"`import polyshade_cli` at {base} (before the library)",
             statistics.median(runs["old"]), "1.00", numpy["old"]],
            ["`import polyshade_cli`, this tree", statistics.median(runs["new"]),
             f"{paired_ratio(runs['new'], runs['old']):.2f}", numpy["new"]]]
    text += (f"\n\nImporting the package: fresh `python -P -c \"import polyshade_cli\"` "
             f"processes with each tree's package first on `PYTHONPATH`, {len(runs['new'])} "
             "interleaved rounds, medians; ratio: the median of the rounds' ratios to the "
             "package before the library (target at most 1.2).\n\n"
             + table(["process", "wall (s)", "/ before the library", "imports NumPy"], rows))
    return text


def samples_section(tmp: Path, repeats: int) -> str:
    """Anti-aliasing's cost: bunny at 1024 x 1024 in this process with ``samples`` N = 1 to
    4 (median raster and shade seconds of ``repeats`` renders), and the peak RSS of whole
    ``polyshade render`` processes at 1920 x 1080 (the 80k icosphere without
    ../shared)."""
    mesh = SHARED / "bunny.ply"
    name = "bunny.ply"
    if not mesh.exists():
        name, mesh = icosphere_file(tmp, 6)
    exe = str(Path(sys.executable).with_name("polyshade"))
    rows = []
    base_render = base_peak = None
    for n in (1, 2, 3, 4):
        scene = scene_for(mesh, (1024, 1024))
        scene = Scene(objects=scene.objects,
                      render=RenderSettings(width=1024, height=1024, samples=n))
        meshes = load_meshes(scene)
        render_scene(scene, meshes)  # warm-up
        runs = [render_scene(scene, meshes).timings_s for _ in range(repeats)]
        raster, shade = (statistics.median(r[k] for r in runs) for k in ("raster", "shade"))
        peaks = [measured([exe, "render", str(mesh), "-o", str(tmp / "samples.png"),
                           "--resolution", "1920,1080", "--samples", str(n), "--quiet"])[1]
                 for _ in range(max(1, repeats // 2))]
        peak = statistics.median(peaks) / 2**20
        base_render = base_render or raster + shade
        base_peak = base_peak or peak
        rows.append([n, n * n, raster, shade, raster + shade,
                     f"{(raster + shade) / base_render:.1f}", peak, f"{peak / base_peak:.2f}"])
    return (f"## Anti-aliasing (`--samples N`, {name})\n\n"
            "In this process at 1024 x 1024 (median of the renders after a warm-up), and the "
            "peak RSS of a whole `polyshade render MESH -o x.png --resolution 1920,1080 "
            "--samples N` process. The samples are rasterized, shaded and box-filtered in "
            "bands of rows (`composite.SAMPLE_BAND` samples at a time).\n\n"
            + table(["N", "samples a pixel", "raster (s)", "shade (s)", "render (s)",
                     "render / N = 1", "peak RSS 1920x1080 (MB)", "RSS / N = 1"], rows))


def many_materials_obj(tmp: Path, materials: int, distinct_ns: bool) -> Path:
    """A 200 x 200 grid of quads, face k with ``usemtl m(k mod materials)``; the MTL gives
    every material its own Kd and, if ``distinct_ns``, its own Ns (else one Ks and Ns)."""
    n = 200
    lines = ["mtllib m.mtl"]
    lines += [f"v {i} {j} 0" for j in range(n + 1) for i in range(n + 1)]
    for k in range(n * n):
        a = (k // n) * (n + 1) + k % n + 1
        lines += [f"usemtl m{k % materials}", f"f {a} {a + 1} {a + n + 2} {a + n + 1}"]
    (tmp / "m.mtl").write_text("".join(
        f"newmtl m{m}\nKd {m % 7 / 7:.3f} 0.5 0.5\nKs 0.2 0.2 0.2\n"
        + (f"Ns {10 + m}\n" if distinct_ns else "Ns 40\n") for m in range(materials)))
    path = tmp / f"materials-{materials}-{distinct_ns}.obj"
    path.write_text("\n".join(lines) + "\n")
    return path


def checks_section(tmp: Path, repeats: int) -> str:
    """What files of many materials cost to shade (the shade stage of ``polyshade render``,
    256 x 256), and the winding check on igea_1m (``topology.winding_is_consistent``) in a
    fresh process."""
    exe = str(Path(sys.executable).with_name("polyshade"))
    rows = []
    for materials, distinct in ((1, False), (20000, False), (1000, True), (20000, True)):
        what = "distinct Ns" if distinct else "Kd alone differs" if materials > 1 else "one"
        path = many_materials_obj(tmp, materials, distinct)
        for shading in ("phong", "fast-phong"):
            shade = statistics.median(
                json.loads(measured([exe, "render", str(path), "-o", str(tmp / "m.png"),
                                     "--resolution", "256,256", "--shading", shading,
                                     "--json", "--quiet"])[2])["timings_s"]["shade"]
                for _ in range(max(1, repeats // 2)))
            noun = "materials" if materials > 1 else "material"
            rows.append([f"{materials:,} {noun} ({what})", shading, shade])
    text = ("## Checks and materials\n\nShade stage (s) of `polyshade render GRID.obj -o x.png "
            "--resolution 256,256` for a 200 x 200 grid of quads cycling through N "
            "materials (`many_materials_obj`): materials that end up equal are shaded "
            "together, distinct ones part by part on the faces they show.\n\n"
            + table(["file", "method", "shade (s)"], rows))
    if (SHARED / "igea_1m.ply").is_file():
        code = ("import sys, time; from pathlib import Path; "
                "from polyshade_cli.io.mesh import load_mesh; "
                "from polyshade_cli.pipeline.topology import winding_is_consistent; "
                "m = load_mesh(Path(sys.argv[1])); t = time.perf_counter(); "
                "winding_is_consistent(m.vertices, m.faces); print(time.perf_counter() - t)")
        times = [float(subprocess.run([sys.executable, "-c", code, str(SHARED / "igea_1m.ply")],
                                      capture_output=True, text=True, check=True).stdout)
                 for _ in range(3)]
        text += ("\n\nThe winding check of igea_1m (10^6 faces) in a fresh process, 3 runs: "
                 + ", ".join(f"{t:.3f}" for t in times) + " s.")
    return text


def auto_scenes(tmp: Path) -> list[tuple[str, Scene]]:
    """The scenes of the auto section at 1024 x 1024: bunny.ply and fandisk.obj (with
    ../shared), the 80k icosphere, and the still-life scene with every object's shading
    left to ``--shading``."""
    from polyshade_cli.cli.plan import read_input  # not at the top: the A/B section
    # runs this file against older trees (``--one``), which must import what it imports
    meshes = [icosphere_file(tmp, 6)]
    meshes += [(name, SHARED / name) for name in ("bunny.ply", "fandisk.obj")
               if (SHARED / name).is_file()]
    scenes = [(name, scene_for(path, (1024, 1024))) for name, path in meshes]
    still = read_input(ROOT / "scenes" / "still-life.toml")
    still = replace(still, render=replace(still.render, width=1024, height=1024, samples=1),
                    objects=tuple(replace(o, shading=None) for o in still.objects))
    return [*scenes, ("still-life.toml", still)]


def with_shading(scene: Scene, shading: str, samples: int) -> Scene:
    """``scene`` shaded by ``shading`` with ``samples`` x ``samples`` samples a pixel."""
    return replace(scene, render=replace(scene.render, shading=shading, samples=samples))


def shade_runs(scene: Scene, repeats: int
               ) -> dict[str, tuple[list[float], np.ndarray, dict[str, dict[str, int]]]]:
    """For Phong and auto, by name: the shade-stage seconds of one view, interleaved
    ``repeats`` times (with samples: shading and box-filtering every band), the last run's
    image (the fragments' colours (3, P), or the filtered image (H, W, 4)) and its
    reports."""
    objects = prepare_objects(scene, load_meshes(scene))
    view = rasterize_view(scene, objects) if scene.render.samples == 1 else None
    out: dict[str, list] = {"phong": [], "auto": []}
    last = {}
    for _ in range(repeats + 1):  # the first pair warms up
        for shading in out:
            shaded = with_shading(scene, shading, scene.render.samples)
            if view is not None:
                start = time.perf_counter()
                colors, reports = shade_view(view, objects, shaded)
                seconds = time.perf_counter() - start
            else:
                image = render_sampled_view([shaded], objects, data_channels=False).images[0]
                colors, reports, seconds = image.image, image.shading_reports, image.shade_s
            out[shading].append(seconds)
            last[shading] = (colors, reports)
    return {k: (v[1:], *last[k]) for k, v in out.items()}


def oracle_share(scene: Scene, tolerance: float) -> float:
    """The share of the pixels (one sample each) whose triangle an oracle could give to flat
    or Gouraud shading: its largest actual difference from Phong over its pixels, the
    better of the two, within ``tolerance`` levels. No bound can do better."""
    objects = prepare_objects(scene, load_meshes(scene))
    view = rasterize_view(scene, objects)
    colors = {s: shade_view(view, objects, with_shading(scene, s, 1))[0]
              for s in ("flat", "gouraud", "phong")}
    faces = view.fragments.face
    best = np.full(int(faces.max()) + 1, np.inf)
    for s in ("flat", "gouraud"):
        worst = np.zeros_like(best)
        np.maximum.at(worst, faces, np.abs(colors[s] - colors["phong"]).max(axis=0) * 255)
        best = np.minimum(best, worst)
    return float((best[faces] <= tolerance).mean())


def auto_section(tmp: Path, repeats: int) -> str:
    """``--shading auto`` (tolerance 1 level) against Phong: the shade stage of one view,
    interleaved run by run, at 1024 x 1024 with one sample and 4 x 4 samples a pixel; the
    pixels each method took, the largest difference from Phong's image, and what share an
    oracle could have given to flat or Gouraud."""
    from polyshade_cli.shading.auto import kernel as auto_kernel

    rows = []
    for name, scene in auto_scenes(tmp):
        oracle = oracle_share(scene, 1.0)
        for samples in (1, 4):
            runs = shade_runs(with_shading(scene, "phong", samples), max(repeats, 5))
            phong_s, auto_s = (statistics.median(runs[k][0]) for k in ("phong", "auto"))
            ratio = statistics.median(a / p for a, p in zip(runs["auto"][0], runs["phong"][0],
                                                            strict=True))
            report = runs["auto"][2]["auto"]
            pixels = [report[f"pixels.{m}"] for m in ("flat", "gouraud", "phong")]
            share = [f"{100 * p / max(sum(pixels), 1):.0f}" for p in pixels]
            diff = float(np.abs(runs["auto"][1][:3] - runs["phong"][1][:3]).max() * 255
                         if samples == 1 else
                         np.abs(runs["auto"][1][..., :3] - runs["phong"][1][..., :3]).max()
                         * 255)
            rows.append([name, samples * samples, phong_s, auto_s, f"{ratio:.2f}", *share,
                         f"{diff:.2f}", f"{100 * oracle:.0f}" if samples == 1 else ""])
    return ("## Automatic method (`--shading auto`, tolerance 1 level)\n\n"
            "The shade stage of one view at 1024 x 1024 (all objects auto, against all "
            "Phong), the two interleaved run by run after a warm-up pair; auto / Phong is the "
            "median of the runs' ratios. The shares are of the pixels (samples) each method "
            "shaded; the oracle column is the share of pixels whose triangle's actual error "
            "(flat's or Gouraud's, the better, over its pixels at one sample) is within the "
            "level, which no bound can exceed. Triangles of fewer than "
            f"{auto_kernel.MIN_PIXELS} samples take Phong without a bound.\n\n"
            + table(["scene", "samples a pixel", "Phong shade (s)", "auto shade (s)",
                     "auto / Phong", "flat %", "Gouraud %", "Phong %",
                     "max diff from Phong (levels)", "oracle flat or Gouraud %"], rows))


def auto_band(mesh: Path) -> tuple:
    """The fullest band of rows ``render_sampled_view`` shades at a time (4 x 4 samples a
    pixel of 1024 x 1024: the case the constants were measured on) of ``mesh`` under the
    default key light: its fragments, the prepared mesh, the sampled camera, the lighting
    and the material."""
    from polyshade_cli.library.compose import set_up_objects
    from polyshade_cli.pipeline.composite import band_rows  # not at the top: see auto_scenes
    from polyshade_cli.pipeline.raster.fragments import visible_fragments

    scene = replace(scene_for(mesh, (1024, 1024)), lights=())
    objects = prepare_objects(scene, load_meshes(scene))
    camera = build_camera(scene.camera, objects[0].vertices, 1024, 1024)
    sampled = replace(camera, width=4096, height=4096)
    setup, _, _ = set_up_objects(objects, sampled, scene)
    bands = [visible_fragments(setup, 4096, 4096, rows=(4 * first, 4 * rows))
             for first, rows in band_rows(1024, 1024, 4)]
    frags = max(bands, key=lambda f: len(f.face))
    return frags, objects[0], sampled, scene_lighting(scene, sampled), scene.objects[0].material


def with_light(lighting, light_type: str, vector: tuple[float, float, float]):
    """``lighting`` (a ``shading.illumination.Lighting``) with a dim second light."""
    from polyshade_cli.scene.model import Light

    return replace(lighting, lights=(*lighting.lights,
                                     Light(type=light_type, vector=vector, color=(0.3,) * 3)))


def auto_cost_runs(mesh: Path, repeats: int) -> dict[str, list[float]]:
    """The steps ``shade_auto`` pays for, timed interleaved ``repeats`` times after a
    warm-up round on one band of ``mesh`` (``auto_band``), in seconds: Phong with one light
    and with a second (directional or point), Gouraud; for the fragments of every other
    face (a split) their gather (``Fragments.select``), Phong on them and their colours
    scattered back; each fragment's method and flat colour gathered (the fill); the bounds
    of the faces ``choose_methods`` bounds, and of 64 of them. Beside them (one value
    each): the counts, the share of the bounded fragments the hopeful guess gives a method
    at least as cheap as the bounds', and ``split_pays`` of each."""
    from polyshade_cli.shading.auto import kernel as auto  # not at the top: see auto_scenes
    from polyshade_cli.shading.basic import shade_gouraud, shade_phong

    frags, mesh_, camera, lighting, material = auto_band(mesh)
    directional = with_light(lighting, "directional", (0.0, 0.0, 1.0))
    point = with_light(lighting, "point", tuple(float(c) for c in camera.position))
    pixels = np.bincount(frags.face, minlength=len(mesh_.faces))
    tried = np.flatnonzero(pixels >= auto.MIN_PIXELS)
    back = np.zeros(len(pixels), dtype=bool)
    back[frags.face[~frags.front]] = True
    sides = np.where(back[tried], -1.0, 1.0)
    mine = np.flatnonzero(frags.face % 2 == 0)
    subset = frags.select(mine)
    method = np.zeros(len(pixels), dtype=np.int8)
    flat = np.zeros((3, len(pixels)), dtype=np.float32)
    out = np.empty((3, len(frags.face)), dtype=np.float32)
    colors = shade_phong(subset, mesh_, camera, lighting, material, {})[0]
    tolerance = 1.0 / 255.0

    def scatter() -> None:
        for row, values in zip(out, colors, strict=True):
            row[mine] = values

    def bound(faces: np.ndarray, side: np.ndarray) -> None:
        auto.bounded_methods(faces, side, mesh_, camera, frags.perspective_correct,
                             lighting, material, tolerance)

    steps = {
        "phong": lambda: shade_phong(frags, mesh_, camera, lighting, material, {}),
        "+ directional": lambda: shade_phong(frags, mesh_, camera, directional, material,
                                             {}),
        "+ point": lambda: shade_phong(frags, mesh_, camera, point, material, {}),
        "gouraud": lambda: shade_gouraud(frags, mesh_, camera, lighting, material, {}),
        "select": lambda: frags.select(mine),
        "phong subset": lambda: shade_phong(subset, mesh_, camera, lighting, material, {}),
        "scatter": scatter,
        "fill": lambda: (np.take(method, frags.face), np.take(flat, frags.face, axis=1)),
        "bounds": lambda: bound(tried, sides),
        "bounds 64": lambda: bound(tried[:64], sides[:64]),
    }
    runs: dict[str, list[float]] = {name: [] for name in steps}
    for _ in range(repeats + 1):
        for name, step in steps.items():
            start = time.perf_counter()
            step()
            runs[name].append(time.perf_counter() - start)
    runs = {name: seconds[1:] for name, seconds in runs.items()}
    guess = auto.hopeful_methods(tried, sides, mesh_, camera, lighting, material, tolerance)
    bounded = auto.bounded_methods(tried, sides, mesh_, camera, frags.perspective_correct,
                                   lighting, material, tolerance)[0]
    verdicts = [auto.split_pays(np.bincount(m, weights=pixels[tried], minlength=3),
                                len(frags.face), 1) for m in (guess, bounded)]
    counts = {"pixels": len(frags.face), "mine": len(mine), "tried": len(tried),
              "hopeful share": float(pixels[tried][guess <= bounded].sum()
                                     / pixels[tried].sum()),
              "guess pays": float(verdicts[0]), "bounds pay": float(verdicts[1])}
    return {**runs, **{k: [v] for k, v in counts.items()}}


def auto_ratios(runs: dict[str, list[float]]) -> dict[str, float]:
    """The measured counterpart of each constant of ``auto_constants_section``, from
    ``auto_cost_runs``: per-run ratios to Phong's seconds a fragment, medians."""
    pixels, mine, tried = (runs[k][0] for k in ("pixels", "mine", "tried"))

    def per_phong_pixel(name: str, count: float) -> float:
        return statistics.median(s / count / (p / pixels)
                                 for s, p in zip(runs[name], runs["phong"], strict=True))

    select = per_phong_pixel("select", mine)
    scatter = per_phong_pixel("scatter", mine)
    table_ = per_phong_pixel("phong subset", mine) - 1.0  # Phong's per-call table
    per_face = statistics.median((b - b64) / (tried - 64)
                                 for b, b64 in zip(runs["bounds"], runs["bounds 64"],
                                                   strict=True))
    fixed = statistics.median(runs["bounds 64"]) - 64 * per_face
    ratio = [b / g for b, g in zip(runs["phong"], runs["gouraud"], strict=True)]
    return {
        "GOURAUD_COST": per_phong_pixel("gouraud", pixels),
        "phong_pixel_cost: a directional light": per_phong_pixel("+ directional", pixels)
        - 1.0,
        "phong_pixel_cost: a point light": per_phong_pixel("+ point", pixels) - 1.0,
        "SPLIT_COST": select + scatter + table_,
        "SPLIT_COST: select": select,
        "SPLIT_COST: scatter": scatter,
        "FILL_COST": per_phong_pixel("fill", pixels),
        "MIN_PIXELS": per_phong_pixel("bounds", tried),
        "PREVIEW_SAMPLE": fixed / per_face,
        "PAY_MARGIN": float(np.subtract(*np.percentile(ratio, [75, 25]))
                            / statistics.median(ratio)),
        "hopeful guess": runs["hopeful share"][0],
    }


def auto_constants_section(tmp: Path, repeats: int) -> str:
    """auto's cost constants (``shading/auto/kernel.py``) beside today's measurements of
    them, on one band of a 4 x 4-sampled 1024 x 1024 view of the 80k icosphere and, with
    ../shared, bunny.ply; a constant off by more than a quarter is flagged."""
    from polyshade_cli.shading.auto import kernel as auto  # not at the top: see auto_scenes

    in_code = {"GOURAUD_COST": auto.GOURAUD_COST,
               "phong_pixel_cost: a directional light": auto.phong_pixel_cost(2) - 1.0,
               "phong_pixel_cost: a point light": auto.phong_pixel_cost(2) - 1.0,
               "SPLIT_COST": auto.SPLIT_COST, "SPLIT_COST: select": 0.27,
               "SPLIT_COST: scatter": 0.1, "FILL_COST": auto.FILL_COST,
               "MIN_PIXELS": auto.MIN_PIXELS, "PREVIEW_SAMPLE": auto.PREVIEW_SAMPLE,
               "PAY_MARGIN": auto.PAY_MARGIN, "hopeful guess": 1.0}
    rows, verdicts = [], []
    meshes = [icosphere_file(tmp, 6)] + [(n, p) for n, p in shared_files() if n == "bunny.ply"]
    for name, path in meshes:
        runs = auto_cost_runs(path, max(repeats, 7))
        measured_ = auto_ratios(runs)
        verdicts.append(f"{name}: the guess says the split {pays(runs['guess pays'][0])}, "
                        f"the bounds say it {pays(runs['bounds pay'][0])}")
        for constant, value in in_code.items():
            off = measured_[constant] / value - 1.0
            rows.append([constant, value, name, f"{measured_[constant]:.3g}",
                         f"{100 * off:+.0f}%", "off by more than a quarter"
                         if abs(off) > 0.25 else ""])
    return ("## auto's constants measured again (`python benchmarks/bench.py --only "
            "auto_constants`)\n\n"
            "The cost constants of `shading/auto/kernel.py` beside what they stand for, "
            "measured on the fullest band of a 4 x 4-sampled 1024 x 1024 view (the fragments "
            "`shade_auto` gets at once), every step interleaved run by run after a warm-up "
            "round; medians of the runs' ratios, in units of a fragment of Phong's kernel "
            "with one light.\n\n"
            "- GOURAUD_COST: Gouraud's kernel, a fragment;\n"
            "- phong_pixel_cost: Phong with a second light (dim directional, or a point "
            "light at the camera) less Phong with one (the code's 0.45 + 0.55 a light);\n"
            "- SPLIT_COST: a fragment of a subset (those of every other face) gathered "
            "(`Fragments.select`, the docstring's 0.27), its colours scattered back (0.1), "
            "and Phong's cost a fragment on the subset beyond its cost on all;\n"
            "- FILL_COST: each fragment's method and flat colour gathered, a fragment of all;"
            "\n"
            "- MIN_PIXELS: the bounds of a face (those of MIN_PIXELS fragments or more) in "
            "Phong fragments: the break-even if a bound saved a whole Phong fragment a "
            "fragment;\n"
            "- PREVIEW_SAMPLE: the faces whose bounds cost as much as the bounds' fixed cost "
            "a call (from the bounds of all the faces and of 64);\n"
            "- PAY_MARGIN: the spread of Phong / Gouraud from run to run (its interquartile "
            "range over its median);\n"
            "- hopeful guess: the share of the bounded faces' fragments the guess gives a "
            "method at least as cheap as the bounds' (meant to be all).\n\n"
            + table(["constant", "value in code", "mesh", "measured", "off by", "flag"], rows)
            + "\n\nsplit_pays of the band with all its bounded faces: " + "; ".join(verdicts)
            + ".")


def pays(verdict: float) -> str:
    return "pays" if verdict else "does not pay"


DASK_OVERHEAD = """
import sys, time
from distributed import Client, LocalCluster
if __name__ == "__main__":
    n = int(sys.argv[1])
    with LocalCluster(n_workers=2, threads_per_worker=1, dashboard_address=None) as cluster:
        with Client(cluster) as client:
            client.gather(client.map(int, range(100), pure=False))  # warm-up
            start = time.perf_counter()
            client.gather(client.map(int, range(n), pure=False))
            print((time.perf_counter() - start) / n)
"""
"""Dask's cost per task: ``n`` trivial tasks on a local cluster of two workers."""


def manifest_file(folder: Path, inputs: list[Path], shadings: list[str], views: int,
                  size: tuple[int, int]) -> Path:
    """A one-job manifest rendering ``inputs`` x ``shadings`` x ``views`` into
    ``folder/out`` (absolute inputs: run it with ``--allow-outside``)."""
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / "m.toml"
    path.write_text(f"[[job]]\ninput = {json.dumps([str(p) for p in inputs])}\n"
                    'output = "out/{model}-{shading}-{view}.png"\n'
                    f"shading = {json.dumps(shadings)}\nturntable = {views}\n"
                    f"resolution = [{size[0]}, {size[1]}]\n")
    return path


MEASURED_CHILD = ("import json, resource, subprocess, sys, time; t = time.perf_counter(); "
                  "p = subprocess.run(sys.argv[1:], check=True, capture_output=True, "
                  "text=True); w = time.perf_counter() - t; r = resource.getrusage("
                  "resource.RUSAGE_CHILDREN); print(json.dumps([w, r.ru_utime, r.ru_stime, "
                  "r.ru_minflt])); print(p.stdout)")
"""Runs a command; prints its wall, user and sys seconds and minor page faults (its
descendants' too: a local cluster's scheduler and workers), then its stdout."""

VIEWS_PER_TASK_RUN = ("import sys; from polyshade_cli.cli import distributed; "
                      "distributed.VIEWS_PER_TASK = int(sys.argv[1]); "
                      "from polyshade_cli.cli import main; main(sys.argv[2:])")
"""``polyshade ARGS...`` with tasks of ``argv[1]`` views."""


def measured_run(command: list[str]) -> tuple[list[float], dict]:
    """Wall, user and sys seconds and minor page faults of ``command`` in a process of its
    own, and its JSON report."""
    proc = subprocess.run([sys.executable, "-c", MEASURED_CHILD, *command],
                          capture_output=True, text=True, check=True)
    head, _, out = proc.stdout.partition("\n")
    return json.loads(head), json.loads(out) if out.strip() else {}


def stage_sums(report: dict) -> float:
    """The seconds of prepare, raster and shade summed over a batch report's images."""
    return sum(r["timings_s"].get(k, 0.0) for r in report["renders"]
               for k in ("prepare", "raster", "shade"))


def distributed_section(tmp: Path, repeats: int) -> str:
    """``polyshade batch`` in one process against a local Dask cluster of 1 and 2 workers,
    interleaved, on 96 images (the 80k icosphere, bunny.ply and armadillo.obj x 4 shadings
    x 8 views at 1024 x 1024); tasks of 1, 2 and 4 views; the cluster's start-up; Dask's
    cost per task; a batch of 1,000 small images with the client's peak memory."""
    exe = str(Path(sys.executable).with_name("polyshade"))
    inputs = [icosphere_file(tmp, 6)[1], *(SHARED / n for n in ("bunny.ply", "armadillo.obj")
                                            if (SHARED / n).is_file())]
    shadings = ["flat", "gouraud", "phong", "fast-phong"]
    manifest = manifest_file(tmp / "dist", inputs, shadings, 8, (1024, 1024))
    images = len(inputs) * len(shadings) * 8
    batch = [exe, "batch", str(manifest), "--force", "--allow-outside", "--quiet", "--json"]
    per_task = [sys.executable, "-c", VIEWS_PER_TASK_RUN]
    cases = {"plain `polyshade batch`": batch,
             "`--workers 1`": [*batch, "--workers", "1"],
             "`--workers 2`": [*batch, "--workers", "2"],
             "`--workers 2`, tasks of 1 view": [*per_task, "1", *batch[1:], "--workers", "2"],
             "`--workers 2`, tasks of 4 views": [*per_task, "4", *batch[1:], "--workers", "2"]}
    runs: dict[str, list[tuple[list[float], float]]] = {name: [] for name in cases}
    for _ in range(max(3, repeats)):
        for name, command in cases.items():
            usage, report = measured_run(command)
            runs[name].append((usage, stage_sums(report)))
    start_up = [measured_run([exe, "batch", str(manifest), "--allow-outside", "--quiet",
                              "--workers", n])[0] for n in ("1", "2")]
    med = {name: [statistics.median(r[0][k] for r in rs) for k in range(4)]
           + [statistics.median(r[1] for r in rs)] for name, rs in runs.items()}
    plain = med["plain `polyshade batch`"]
    rows = [[name, m[0], f"{plain[0] / m[0]:.2f}", m[1], m[2], f"{m[3] / 1e3:.0f}k",
             m[4] / images, f"{m[4] / plain[4]:.2f}"] for name, m in med.items()]
    dask_task = float(subprocess.run([sys.executable, "-c", DASK_OVERHEAD, "1000"],
                                     capture_output=True, text=True, check=True).stdout)
    one = med["`--workers 1`"]
    worker_image = (one[1] + one[2] - start_up[0][1] - start_up[0][2]) / images
    task_s = worker_image * images / (len(inputs) * 8 / 2)
    small = [write_ply(tmp / f"small{k}.ply", *shapes.icosphere(1 + k % 2)[:2])
             for k in range(10)]
    large = manifest_file(tmp / "large", small, shadings, 25, (64, 64))
    (wall, *_), report = measured_run([exe, "batch", str(large), "--workers", "2", "--force",
                                       "--allow-outside", "--json", "--quiet"])
    return (f"## Batch manifests on Dask (`polyshade batch MANIFEST --workers N`)\n\n"
            f"{images} images: {', '.join(p.name for p in inputs)} x {len(shadings)} "
            "shadings x 8 views at 1024 x 1024, tasks of 2 views of one input (their "
            "shadings share a rasterization) unless said; whole processes, start-up and the "
            "cluster's included; user, sys and minor page faults of the process and all its "
            "descendants (the cluster's scheduler, nannies and workers); medians of "
            f"{len(runs[next(iter(runs))])} interleaved runs. Stage sum: prepare + raster + "
            "shade seconds summed over the images (on the workers), per image.\n\n"
            + table(["run", "wall (s)", "speed-up over plain batch", "user (s)", "sys (s)",
                     "minor faults", "stage sum per image (s)", "against plain batch"],
                    rows)
            + f"\n\nThe cluster's start-up and shutdown (a rerun with nothing to render): "
            f"{start_up[0][0]:.2f} s wall with 1 worker, {start_up[1][0]:.2f} s with 2. "
            f"A worker's CPU per image: {worker_image:.3f} s (the `--workers 1` run's user + "
            f"sys less its start-up's, over the images), so {task_s:.2f} s a task of 2 views "
            f"x 4 shadings. Dask's own cost per task (1,000 trivial tasks on a local cluster "
            f"of 2 workers): {dask_task * 1e3:.2f} ms: the scheduler keeps up with about "
            f"{task_s / dask_task:.0f} busy workers of such tasks. A batch of "
            f"{report['images']} images (10 small icospheres x 4 shadings x 25 views at 64 x "
            f"64, `--workers 2`): {wall:.1f} s wall, client peak RSS "
            f"{report['client_peak_rss_mb']:.0f} MB.")


def ab_section(tmp: Path, repeats: int, base: str) -> str:
    """Issue 14's targets, this working tree against commit ``base``, interleaved run by
    run (base, then new, ``repeats`` times): in-process prepare and render (raster + shade,
    Phong, 1 thread), whole ``polyshade render`` processes, and a peak RSS."""
    from ab import ROOT as NEW
    from ab import checkout, run_once

    inprocess = [(*icosphere_file(tmp, 6), (1024, 1024)), (*icosphere_file(tmp, 8), (1024, 1024))]
    whole = []
    if (SHARED / "bunny.ply").is_file():
        inprocess.append(("bunny.ply", SHARED / "bunny.ply", (3840, 2160)))
        whole.append(("bunny.ply", SHARED / "bunny.ply", (1024, 1024)))
    if (SHARED / "igea_1m.ply").is_file():
        inprocess.insert(0, ("igea_1m.ply", SHARED / "igea_1m.ply", (1024, 1024)))
        whole.append(("igea_1m.ply", SHARED / "igea_1m.ply", (1024, 1024)))
    rows = []
    with checkout(base) as old:
        for name, path, size in inprocess:
            runs = {side: [] for side in ("old", "new")}
            for _ in range(repeats):
                for side, root in (("old", old), ("new", NEW)):
                    runs[side].append(render_in_subprocess(path, size, "phong", 3, 1, root))
            for stage in ("prepare", "render"):
                o, n = (statistics.median(r[stage] for r in runs[k]) for k in ("old", "new"))
                rows.append([f"{stage}, in-process", name, f"{size[0]}x{size[1]}", o, n,
                             f"{o / n:.2f}x"])
        for name, path, size in whole:
            args = ["render", str(path), "-o", str(tmp / "ab.png"), "--resolution",
                    f"{size[0]},{size[1]}", "--quiet"]
            runs = {side: [] for side in ("old", "new")}
            for _ in range(repeats):
                for side, root in (("old", old), ("new", NEW)):
                    runs[side].append(run_once(root, args))
            o, n = (statistics.median(w for w, _ in runs[k]) for k in ("old", "new"))
            rows.append(["whole process", name, f"{size[0]}x{size[1]}", o, n, f"{o / n:.2f}x"])
        if (SHARED / "igea_1m.ply").is_file():
            args = ["render", str(SHARED / "igea_1m.ply"), "-o", str(tmp / "ab.png"),
                    "--resolution", "3840,2160", "--quiet"]
            peaks = {side: statistics.median(run_once(root, args)[1] for _ in range(2))
                     for side, root in (("old", old), ("new", NEW))}
            rows.append(["peak RSS (MB), whole process", "igea_1m.ply", "3840x2160",
                         peaks["old"], peaks["new"], f"{peaks['new'] / peaks['old']:.2f}"])
    return (f"## Against {base} (A/B)\n\n`make bench BASE={base}`: each measurement made "
            f"alternately at {base} and in this tree, fresh processes each time, "
            f"{repeats} times (in-process: the median of 3 renders in each); medians. "
            "Seconds, except the last row; the last column is old / new (a speed-up), for "
            "the peak RSS new / old.\n\n"
            + table(["measure", "mesh", "size", f"{base} (s)", "this tree (s)", "ratio"],
                    rows))


def timed(command: list[str]) -> float:
    t = time.perf_counter()
    subprocess.run(command, check=True, capture_output=True)
    return time.perf_counter() - t


def raster_time(mesh: Path, size: tuple[int, int], repeats: int, threads: int = 1) -> float:
    """Median time of projection + clipping + rasterization alone."""
    scene = scene_for(mesh, size, threads=threads)
    objects = prepare_objects(scene, load_meshes(scene))
    camera = build_camera(scene.camera, objects[0].vertices, size[0], size[1])
    samples = []
    for _ in range(repeats):
        t = time.perf_counter()
        rasterize_objects(objects, camera, scene)
        samples.append(time.perf_counter() - t)
    return statistics.median(samples)


def threads_section(tmp: Path, repeats: int) -> str:
    """The raster stage at 1 and 2 threads, alternately, each run a fresh process (the
    median of 3 renders in it) whose peak RSS is that render's."""
    rows = []
    meshes = [icosphere_file(tmp, 6), icosphere_file(tmp, 8),
              *[m for m in shared_files() if m[0] != "armadillo.obj"]]
    for name, path in meshes:
        runs = {1: [], 2: []}
        for _ in range(max(repeats, 3)):
            for n in (1, 2):
                runs[n].append(render_in_subprocess(path, (1024, 1024), "phong", 3, n))
        one, two = (statistics.median(r["raster"] for r in runs[n]) for n in (1, 2))
        peak = [statistics.median(r["peak_mb"] for r in runs[n]) for n in (1, 2)]
        rows.append([name, one, two, f"{one / two:.2f}", *peak])
    return ("## Threads (raster stage, 1024x1024)\n\n`--threads N` shares the coverage "
            "chunks; the output is byte-identical for every N (tested). The default is 1: "
            "with the coverage of tiny triangles this cheap, the work it shares is too "
            "small a part of most renders for a second thread (its own key buffer, the "
            "merge) to pay.\n\n"
            + table(["mesh", "1 thread (s)", "2 threads (s)", "speed-up",
                     "peak RSS 1 thread (MB)", "peak RSS 2 threads (MB)"], rows))


def scaling_section(tmp: Path, repeats: int) -> str:
    sizes = ((256, 256), (1024, 1024), (3840, 2160))
    rows = []
    for level in (4, 6, 7, 8):
        name, path = icosphere_file(tmp, level)
        rows.append([name] + [raster_time(path, s, repeats) for s in sizes])
    sliver_name, sliver = sliver_file(tmp, 2048)
    rows.append([sliver_name] + [raster_time(sliver, s, repeats) for s in sizes])
    drawn, spans, tested, boxes = evaluated_pixels(sliver, (1024, 1024))
    return ("## Scaling of the raster stage\n\nSeconds for projection, clipping and "
            "rasterization over triangles and image sizes. The slivers are 2,048 sheared "
            "strips covering the view once, each about a pixel wide at 1024x1024 and with a "
            f"box half the image wide: at 1024x1024 their boxes hold {boxes:,} pixel centres; "
            f"the rasterizer solves {spans:,} row spans exactly, generating only the "
            f"{drawn:,} pixels they draw, and tests {tested:,} pixel centres in "
            f"{TILE}-pixel tiles (for the triangles that are not slivers).\n\n"
            + table(["mesh"] + [f"{w}x{h} (s)" for w, h in sizes], rows))


def planning_manifests(folder: Path) -> list[tuple[str, int, Path]]:
    """Two manifests that end in a collision (refused once planned, nothing rendered): one
    job of 25 inputs x 4 shadings x 3,600 views, and 5,000 one-image jobs; each with its
    name and its images."""
    folder.mkdir(parents=True, exist_ok=True)
    for k in range(25):
        (folder / f"t{k:02d}.obj").write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
    views = folder / "views.toml"
    views.write_text('[[job]]\ninput = "t*.obj"\noutput = "out/{model}-{shading}-{view}.png"\n'
                     'shading = ["flat", "gouraud", "phong", "fast-phong"]\n'
                     'turntable = 3600\n[[job]]\ninput = "t00.obj"\n'
                     'output = "out/t24-fast-phong-3599.png"\n')
    jobs = folder / "jobs.toml"
    jobs.write_text("".join(f'[[job]]\ninput = "t{k % 25:02d}.obj"\noutput = "out/{k}.png"\n'
                            for k in [*range(5000), 4999]))
    return [("1 job: 25 inputs x 4 shadings x 3,600 views", 360_000, views),
            ("5,000 one-image jobs", 5000, jobs)]


def planning_section(tmp: Path, repeats: int) -> str:
    """``polyshade batch`` planning large manifests up to a collision at their end: wall
    time of whole processes (start-up included) and per image."""
    exe = str(Path(sys.executable).with_name("polyshade"))
    rows = []
    for name, images, manifest in planning_manifests(tmp / "planning"):
        walls = []
        for _ in range(repeats):
            start = time.perf_counter()
            proc = subprocess.run([exe, "batch", str(manifest)], capture_output=True,
                                  text=True)
            walls.append(time.perf_counter() - start)
            assert proc.returncode == 2 and "would both write" in proc.stderr, proc.stderr
        wall = statistics.median(walls)
        rows.append([name, f"{images:,}", wall, f"{wall / images * 1e6:.1f}"])
    return ("## Planning a batch (`polyshade batch MANIFEST`)\n\n"
            "Manifests that end in a collision, refused once every image is planned and "
            "checked (exit 2, nothing rendered); wall time of whole processes, start-up "
            "included.\n\n"
            + table(["manifest", "images", "wall (s)", "µs an image"], rows))


def rerun_manifests(folder: Path) -> list[tuple[str, int, Path]]:
    """Two manifests rendered once (tiny images): 10 OBJs with their MTLs x 4 shadings x
    25 views, 1,000 images, and one image of the same kind; each with its images."""
    folder.mkdir(parents=True, exist_ok=True)
    vertices, faces = shapes.icosphere(1)[:2]
    for k in range(10):
        obj = folder / f"s{k}.obj"
        lines = [f"mtllib s{k}.mtl", "usemtl m"]
        lines += [f"v {x:.6f} {y:.6f} {z:.6f}" for x, y, z in vertices]
        lines += [f"f {a + 1} {b + 1} {c + 1}" for a, b, c in faces]
        obj.write_text("\n".join(lines) + "\n")
        (folder / f"s{k}.mtl").write_text("newmtl m\nKd 0.7 0.3 0.2\n")
    many = folder / "many.toml"
    many.write_text('[[job]]\ninput = "s*.obj"\noutput = "out/{model}-{shading}-{view}.png"\n'
                    'shading = ["flat", "gouraud", "phong", "fast-phong"]\nturntable = 25\n'
                    "resolution = [16, 16]\n")
    one = folder / "one.toml"
    one.write_text('[[job]]\ninput = "s0.obj"\noutput = "one/s0.png"\n'
                   "resolution = [16, 16]\n")
    past = time.time_ns() - 10**10  # not "modified during the run" (record.RACY_S)
    for path in folder.iterdir():
        os.utime(path, ns=(past, past))
    return [("1,000 images (10 OBJs + MTLs x 4 shadings x 25 views)", 1000, many),
            ("1 image", 1, one)]


def rerun_section(tmp: Path, repeats: int) -> str:
    """``polyshade batch`` rerun with nothing changed: whole processes, interleaved, and
    the decision's own seconds (``decide_s``) per image."""
    exe = str(Path(sys.executable).with_name("polyshade"))
    cases = rerun_manifests(tmp / "rerun")
    for _, _, manifest in cases:
        subprocess.run([exe, "batch", str(manifest), "--quiet"], check=True)
    walls: dict[Path, list[float]] = {m: [] for _, _, m in cases}
    decide: dict[Path, list[float]] = {m: [] for _, _, m in cases}
    for _ in range(max(repeats, 3)):
        for _, images, manifest in cases:
            start = time.perf_counter()
            proc = subprocess.run([exe, "batch", str(manifest), "--json", "--quiet"],
                                  capture_output=True, text=True, check=True)
            walls[manifest].append(time.perf_counter() - start)
            report = json.loads(proc.stdout)
            assert (report["images"], report["skipped"]) == (0, images), report
            decide[manifest].append(report["decide_s"])
    base = statistics.median(walls[cases[-1][2]])
    rows = [[name, f"{images:,}", statistics.median(walls[m]),
             statistics.median(walls[m]) - base,
             f"{statistics.median(decide[m]) / images * 1e6:.1f}"]
            for name, images, m in cases]
    return ("## Rerunning a batch with nothing changed\n\n"
            "`polyshade batch MANIFEST` once every image is up to date (its record beside "
            "the manifest: docs/batch.md, \"Reruns\"): whole processes, interleaved, "
            f"median of {max(repeats, 3)}; beyond start-up is the wall time over the "
            "one-image manifest's; the decision is `--json`'s `decide_s` (the record "
            "compared, the outputs and the files read looked at), per image.\n\n"
            + table(["manifest", "images", "wall (s)", "beyond start-up (s)",
                     "decision µs an image"], rows))


def machine() -> str:
    model = "unknown CPU"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                model = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    return (f"{model}, {cores} cores available, {platform.system()} {platform.machine()}, "
            f"Python {platform.python_version()}, NumPy {np.__version__}")


def main() -> None:
    global SHARED
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--output", type=Path, default=ROOT / "docs" / "performance.md")
    parser.add_argument("--only", metavar="SECTION", help="run one section (e.g. batch, or "
                        "ab with --base) and print it, without writing the report")
    parser.add_argument("--base", metavar="REV", help="add the A/B section: this tree "
                        "against commit REV, interleaved")
    parser.add_argument("--meshes", type=Path, default=SHARED, help="the shared meshes' "
                        "folder (bunny.ply, ...; default ../shared/meshes)")
    parser.add_argument("--one", nargs=5, metavar=("MESH", "W,H", "SHADING", "REPEATS",
                                                   "THREADS"),
                        help=argparse.SUPPRESS)
    args = parser.parse_args()
    SHARED = args.meshes.resolve()
    if args.one:
        mesh, size, shading, repeats, threads = args.one
        w, h = (int(v) for v in size.split(","))
        print(json.dumps(one_render(Path(mesh), (w, h), shading, int(repeats), int(threads))))
        return
    if args.only == "ab":
        with tempfile.TemporaryDirectory() as tmp:
            print(ab_section(Path(tmp), args.repeats, args.base))
        return
    if args.only:
        with tempfile.TemporaryDirectory() as tmp:
            print(globals()[f"{args.only}_section"](Path(tmp), args.repeats))
        return
    sections = [f"# Performance\n\nMade by `make bench` (`benchmarks/bench.py`) on "
                f"{machine()}; medians of {args.repeats} runs. Rerun it to get this machine's "
                "numbers."]
    with tempfile.TemporaryDirectory() as tmp:
        if args.base:
            print("# ab_section", file=sys.stderr)
            sections.append(ab_section(Path(tmp), max(args.repeats, 7), args.base))
            print(sections[-1] + "\n", flush=True)
        for make in (batch_section, library_section, distributed_section, planning_section,
                     rerun_section,
                     renders_section, whole_process_section, png_section, samples_section,
                     auto_section, auto_constants_section, checks_section, large_image_section,
                     adversarial_section, methods_section, fast_phong_section, threads_section,
                     scaling_section, stages_section):
            print(f"# {make.__name__}", file=sys.stderr)
            sections.append(make(Path(tmp), args.repeats))
            print(sections[-1] + "\n", flush=True)
    args.output.write_text("\n\n".join(sections) + "\n")
    print(f"wrote {args.output}", file=sys.stderr)


if __name__ == "__main__":
    main()
