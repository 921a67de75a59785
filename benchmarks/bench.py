"""Per-stage timings of whole in-process renders, and of each shading kernel alone.

Run with ``make bench``. Meshes: an 80k-triangle icosphere generated here and, when
../shared/meshes is present, bunny.ply and igea_1m.ply. Each configuration is rendered
``--repeats`` times; the table gives the median of each stage in seconds.
"""

from __future__ import annotations

import argparse
import platform
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np

from polyshade_cli import shapes
from polyshade_cli.camera import build_camera
from polyshade_cli.render import (
    load_meshes,
    prepare_objects,
    rasterize_objects,
    render_scene,
    scene_lighting,
)
from polyshade_cli.scene import RenderSettings, Scene, SceneObject
from polyshade_cli.shade import KERNELS, ShadingOptions

SHARED = Path(__file__).resolve().parents[2] / "shared" / "meshes"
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


def bench_meshes(tmp: Path) -> list[tuple[str, Path]]:
    v, f, _ = shapes.icosphere(6)
    meshes = [(f"icosphere ({len(f) // 1000}k)", write_ply(tmp / "icosphere.ply", v, f))]
    for name in ("bunny.ply", "igea_1m.ply"):
        if (SHARED / name).is_file():
            meshes.append((name, SHARED / name))
    return meshes


def time_render(mesh: Path, shading: str, size: tuple[int, int], repeats: int) -> dict:
    """Median stage timings of whole in-process renders of ``mesh``."""
    scene = Scene(objects=(SceneObject(mesh=mesh),),
                  render=RenderSettings(width=size[0], height=size[1], shading=shading))
    runs = [render_scene(scene) for _ in range(repeats)]
    out = {s: statistics.median(r.timings_s[s] for r in runs) for s in STAGES}
    out["render"] = statistics.median(r.timings_s["raster"] + r.timings_s["shade"] for r in runs)
    out["triangles"] = runs[0].triangles["input"]
    out["pixels"] = int(np.isfinite(runs[0].depth).sum())
    report = runs[0].shading_report
    out["fallback"] = sum(v for k, v in report.items() if k.startswith("fallback_"))
    return out


def time_kernels(mesh: Path, size: tuple[int, int], repeats: int,
                 methods: tuple[str, ...] = tuple(KERNELS)) -> dict:
    """Median time of each shading kernel alone on one visibility buffer of ``mesh``, and
    under "report" the fast-phong report with the pixel count."""
    scene = Scene(objects=(SceneObject(mesh=mesh),),
                  render=RenderSettings(width=size[0], height=size[1]))
    objects = prepare_objects(scene, load_meshes(scene))
    camera = build_camera(scene.camera, objects[0].vertices, size[0], size[1])
    frags, _, _ = rasterize_objects(objects, camera, scene)
    lighting = scene_lighting(scene, camera)
    material = scene.objects[0].material
    times = {}
    for name in methods:
        samples = []
        for _ in range(repeats):
            options = ShadingOptions()
            start = time.perf_counter()
            KERNELS[name](frags, objects[0], camera, lighting, material, options)
            samples.append(time.perf_counter() - start)
        times[name] = statistics.median(samples)
        if name == "fast-phong":
            report = options.report
            times["report"] = {"pixels": len(frags.face), "triangles": report["triangles"],
                               "error_sampled": report["error_sampled"],
                               "fallback": sum(v for k, v in report.items()
                                               if k.startswith("fallback_"))}
    return times


def fast_phong_crossover(tmp: Path, repeats: int) -> None:
    """Phong and fast-phong kernels against pixels per triangle: fast-phong trades Phong's
    per-pixel normalisation for a per-triangle set-up, so the ratio depends on how many
    pixels each triangle covers."""
    cases = []
    for level in (3, 4, 5, 6, 7):
        v, f, _ = shapes.icosphere(level)
        cases.append((f"icosphere {len(f)}", write_ply(tmp / f"ico{level}.ply", v, f),
                      (1024, 1024)))
    if (SHARED / "bunny.ply").is_file():
        cases += [("bunny.ply", SHARED / "bunny.ply", size)
                  for size in ((1024, 1024), (3840, 2160))]
    print(f"\n# fast-phong against Phong, kernels alone, median of {repeats}\n"
          f"{'mesh':<18} {'size':>10} {'px/tri':>8} {'phong':>8} {'fast':>8} "
          f"{'phong/fast':>10} {'sampled':>8} {'fallback':>8}")
    for name, mesh, size in cases:
        times = time_kernels(mesh, size, repeats, ("phong", "fast-phong"))
        report = times.pop("report")
        print(f"{name:<18} {size[0]:>5}x{size[1]:<4} {report['pixels'] / report['triangles']:>8.1f}"
              f" {times['phong']:>8.3f} {times['fast-phong']:>8.3f}"
              f" {times['phong'] / times['fast-phong']:>10.2f} {report['error_sampled']:>8}"
              f" {report['fallback']:>8}", flush=True)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--resolution", default="1024,1024")
    args = parser.parse_args()
    size = tuple(int(v) for v in args.resolution.split(","))
    print(f"# polyshade benchmark: {platform.machine()}, {platform.python_version()}, "
          f"numpy {np.__version__}, {size[0]}x{size[1]}, median of {args.repeats}")
    print(f"{'mesh':<18} {'method':<10} {'tris':>8} {'pixels':>8} "
          + " ".join(f"{s:>8}" for s in STAGES) + f" {'render':>8} {'kernel':>8} "
          f"{'xGouraud':>8} {'fallback':>8}")
    with tempfile.TemporaryDirectory() as tmp:
        for name, mesh in bench_meshes(Path(tmp)):
            kernels = time_kernels(mesh, size, args.repeats)
            kernels.pop("report")
            for shading in KERNELS:
                t = time_render(mesh, shading, size, args.repeats)
                ratio = kernels[shading] / kernels["gouraud"]
                print(f"{name:<18} {shading:<10} {t['triangles']:>8} {t['pixels']:>8} "
                      + " ".join(f"{t[s]:>8.3f}" for s in STAGES)
                      + f" {t['render']:>8.3f} {kernels[shading]:>8.3f} {ratio:>8.2f}"
                      f" {t['fallback'] if shading == 'fast-phong' else '':>8}", flush=True)
    print("# kernel: shading alone on one visibility buffer; xGouraud: kernel time over "
          "Gouraud's.\n# The text claims Fast Phong about 2x Gouraud and Phong 6-7x Gouraud "
          "(1980s scalar code).")
    with tempfile.TemporaryDirectory() as tmp:
        fast_phong_crossover(Path(tmp), args.repeats)


if __name__ == "__main__":
    main()
