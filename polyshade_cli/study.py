"""``polyshade study``: every method's speed against its accuracy on analytic scenes.

Each scene is an analytic surface (``analytic.Ellipsoid``) with a fixed camera, lights and a
material. Its tessellations (icospheres of 80 to 330k triangles mapped onto the surface,
with the exact vertex normals) are rendered by every method; each render is compared with
the exact image over the pixels both cover (``metrics``; the Mach-band measure away from the
outline, which a coarse tessellation gets wrong by geometry). The sweep writes ``results.csv``;
``plots`` turns it into the pictures (matplotlib, the optional extra ``polyshade[study]``).
"""

from __future__ import annotations

import csv
import statistics
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from polyshade_cli import metrics
from polyshade_cli.analytic import Ellipsoid, reference_image
from polyshade_cli.load import MeshData
from polyshade_cli.render import render_scene, scene_lighting
from polyshade_cli.scene import (
    CameraSettings,
    Light,
    Material,
    RenderSettings,
    Scene,
    SceneObject,
)
from polyshade_cli.shade import KERNELS

COLUMNS = ("scene", "triangles", "method", "width", "height", "time_s", "kernel_s",
           "max_error_levels", "rms_error_levels", "mach_band", "highlight_error",
           "fallback_triangles")
AMBIENT = (0.05, 0.05, 0.05)


@dataclass(frozen=True)
class StudyScene:
    """One analytic scene of the sweep."""

    name: str
    surface: Ellipsoid
    camera: CameraSettings
    lights: tuple[Light, ...]
    material: Material


SCENES = (
    StudyScene("sphere-directional-perspective", Ellipsoid(),
               CameraSettings(position=(0.0, 0.6, 4.0), focal_point=(0.0, 0.0, 0.0),
                              view_up=(0.0, 1.0, 0.0), view_angle=35.0),
               (Light("directional", (0.4, 0.6, 1.0)),),
               Material(color=(0.9, 0.75, 0.6), ka=1.0, kd=0.7, ks=0.3, ns=40.0)),
    StudyScene("ellipsoid-point-orthographic", Ellipsoid(radii=(1.3, 0.8, 1.0)),
               CameraSettings(position=(1.0, 1.2, 4.0), focal_point=(0.0, 0.0, 0.0),
                              view_up=(0.0, 1.0, 0.0), orthographic=True),
               (Light("point", (1.5, 2.0, 2.5)),),
               Material(color=(0.6, 0.8, 0.9), ka=1.0, kd=0.6, ks=0.4, ns=100.0)),
    StudyScene("sphere-two-lights-ns200", Ellipsoid(),
               CameraSettings(position=(0.0, 0.0, 3.2), focal_point=(0.0, 0.0, 0.0),
                              view_up=(0.0, 1.0, 0.0), view_angle=45.0),
               (Light("point", (2.0, 1.0, 3.0)), Light("directional", (-0.5, 0.3, 1.0),
                                                       color=(0.5, 0.5, 0.6))),
               Material(color=(0.8, 0.8, 0.8), ka=1.0, kd=0.5, ks=0.5, ns=200.0)),
)


@dataclass(frozen=True)
class StudySettings:
    """The sweep: icosphere subdivision ``levels``, image ``sizes``, ``repeats`` per
    render (the median time is kept) and the ``scenes``."""

    levels: tuple[int, ...] = (1, 2, 3, 4, 5, 6, 7)
    sizes: tuple[tuple[int, int], ...] = ((512, 512),)
    repeats: int = 3
    scenes: tuple[StudyScene, ...] = SCENES

    @classmethod
    def quick(cls) -> StudySettings:
        """A small sweep for CI: under a minute on a 2-core machine."""
        return cls(levels=(1, 3, 5), sizes=((160, 160),), repeats=1, scenes=SCENES[:2])


def scene_for(study: StudyScene, mesh: Path, method: str, size: tuple[int, int]) -> Scene:
    """The renderer's scene for one tessellation, method and size."""
    return Scene(objects=(SceneObject(mesh=mesh, material=study.material),),
                 render=RenderSettings(width=size[0], height=size[1], shading=method),
                 camera=study.camera, lights=study.lights, ambient=AMBIENT)


def measure(study: StudyScene, level: int, method: str, size: tuple[int, int],
            repeats: int, exact: tuple[np.ndarray, np.ndarray] | None = None
            ) -> tuple[dict, np.ndarray, tuple[np.ndarray, np.ndarray]]:
    """One row of ``results.csv``, with the rendered image (H, W, 3) and the exact image and
    its coverage (``analytic.reference_image``; pass them back in ``exact`` for the same scene
    and size, the camera being fixed)."""
    v, f, vn = study.surface.tessellate(level)
    path = Path(f"{study.name}-{level}")
    meshes = {path: MeshData(path, v, f, vn, None)}
    scene = scene_for(study, path, method, size)
    runs = [render_scene(scene, meshes) for _ in range(repeats)]
    result = runs[0]
    if exact is None:
        lighting = scene_lighting(scene, result.camera)  # the renderer's own unit vectors
        exact = reference_image(study.surface, result.camera, lighting, study.material)
    reference, covered = exact
    image = result.image[..., :3]
    both = covered & np.isfinite(result.depth)
    worst, rms = metrics.error_levels(image, reference, both)
    row = {
        "scene": study.name, "triangles": len(f), "method": method,
        "width": size[0], "height": size[1],
        "time_s": statistics.median(r.timings_s["raster"] + r.timings_s["shade"] for r in runs),
        "kernel_s": statistics.median(r.timings_s["shade"] for r in runs),
        "max_error_levels": worst, "rms_error_levels": rms,
        "mach_band": metrics.mach_band(image, reference, interior(both, 2)),
        "highlight_error": metrics.highlight_error(image, reference, both),
        "fallback_triangles": sum(n for k, n in result.shading_report.items()
                                  if k.startswith("fallback_")),
    }
    return row, image, exact


def interior(mask: np.ndarray, margin: int) -> np.ndarray:
    """``mask`` (H, W) without the pixels within ``margin`` of its outside: the outline of
    a coarse tessellation differs from the surface's, an error of geometry, not shading."""
    inner = mask.copy()
    for axis in (0, 1):
        for shift in range(1, margin + 1):
            for sign in (1, -1):
                moved = np.roll(mask, sign * shift, axis)
                edge = [slice(None)] * 2
                edge[axis] = slice(0, shift) if sign > 0 else slice(-shift, None)
                moved[tuple(edge)] = False
                inner &= moved
    return inner


def run_study(settings: StudySettings, progress: Callable[[str], None] = lambda _: None
              ) -> list[dict]:
    """All rows of the sweep, scene by scene, tessellation by tessellation."""
    rows = []
    for study in settings.scenes:
        for size in settings.sizes:
            exact = None
            for level in settings.levels:
                for method in KERNELS:
                    row, _, exact = measure(study, level, method, size, settings.repeats, exact)
                    rows.append(row)
                    progress(f"{study.name} {row['triangles']} {method}: "
                             f"rms {row['rms_error_levels']:.2f} levels, "
                             f"{row['time_s']:.3f} s")
    return rows


def write_csv(rows: list[dict], path: Path) -> None:
    """``results.csv``: one row per (scene, tessellation, method, size)."""
    with path.open("w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=COLUMNS)
        writer.writeheader()
        for row in rows:
            writer.writerow({k: (f"{v:.6g}" if isinstance(v, float) else v)
                             for k, v in row.items()})


def read_csv(path: Path) -> list[dict]:
    """Rows of a ``results.csv`` with numbers as numbers."""
    with path.open(newline="") as f:
        rows = list(csv.DictReader(f))
    for row in rows:
        for key in COLUMNS[1:]:
            if key != "method":
                row[key] = float(row[key])
    return rows
