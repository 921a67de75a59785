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
from functools import lru_cache
from pathlib import Path

import numpy as np

from polyshade_cli import shapes
from polyshade_cli.io.meshdata import MeshData
from polyshade_cli.library.compose import render_scene, scene_lighting
from polyshade_cli.scene.model import (
    CameraSettings,
    Light,
    Material,
    RenderSettings,
    Scene,
    SceneObject,
)
from polyshade_cli.shading import METHODS
from polyshade_cli.shading.fast_phong import taylor
from polyshade_cli.study import metrics
from polyshade_cli.study.analytic import Ellipsoid, reference_image

COLUMNS = ("scene", "triangles", "method", "width", "height", "time_s", "kernel_s",
           "max_error_levels", "rms_error_levels", "mach_band", "highlight_error",
           "fallback_triangles", "max_diff_phong_levels")
AMBIENT = (0.05, 0.05, 0.05)


@dataclass(frozen=True)
class StudyMethod:
    """One method of the sweep: ``label`` (the ``method`` column), the registered
    ``method`` and its ``--tolerance`` (None: the method's default)."""

    label: str
    method: str
    tolerance: float | None = None

    @property
    def color(self) -> str:
        """Its colour in the plots: its method's."""
        return METHODS[self.method].color


AUTO_TOLERANCES = (1.0, 0.25)
"""The tolerances (levels) ``auto`` is swept at: its rows are ``auto@1`` and ``auto@0.25``."""


def study_methods() -> dict[str, StudyMethod]:
    """The sweep's methods by label: every registered method (``METHODS``, as it is when
    called), ``auto`` at each of ``AUTO_TOLERANCES`` (``auto@1``, ``auto@0.25``)."""
    methods = [StudyMethod(name, name) for name in METHODS if name != "auto"]
    if "auto" in METHODS:
        methods += [StudyMethod(f"auto@{t:g}", "auto", t) for t in AUTO_TOLERANCES]
    return {m.label: m for m in methods}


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
    """The sweep: every scene at icosphere subdivision ``levels`` in images of ``size``, and
    at ``resolution_levels`` also in images of ``other_sizes``; ``repeats`` renders per row
    (the median time is kept). The pictures use ``size``."""

    levels: tuple[int, ...] = (1, 2, 3, 4, 5, 6, 7, 8)
    size: tuple[int, int] = (512, 512)
    resolution_levels: tuple[int, ...] = (3, 5, 7)
    other_sizes: tuple[tuple[int, int], ...] = ((256, 256), (1024, 1024))
    repeats: int = 3
    scenes: tuple[StudyScene, ...] = SCENES

    @classmethod
    def quick(cls) -> StudySettings:
        """A small sweep for CI: seconds on a 2-core machine."""
        return cls(levels=(1, 3, 5), size=(160, 160), resolution_levels=(3,),
                   other_sizes=((96, 96),), repeats=1, scenes=SCENES[:2])

    def runs(self) -> list[tuple[tuple[int, int], int]]:
        """The (size, level) pairs of each scene, those at ``size`` first."""
        return ([(self.size, level) for level in self.levels]
                + [(size, level) for size in self.other_sizes
                   for level in self.resolution_levels])


@lru_cache(maxsize=2)
def tessellation(surface: Ellipsoid, level: int) -> MeshData:
    """The surface's icosphere tessellation at ``level``, as a mesh in memory (the last two
    kept: every method renders the same one)."""
    v, f, vn = surface.tessellate(level)
    return MeshData(f"{surface}-{level}", v, f, vn, None)


def scene_for(study: StudyScene, mesh: MeshData, method: StudyMethod,
              size: tuple[int, int]) -> Scene:
    """The renderer's scene for one tessellation, method and size."""
    return Scene(objects=(SceneObject(mesh=mesh, material=study.material),),
                 render=RenderSettings(width=size[0], height=size[1], shading=method.method,
                                       tolerance=method.tolerance),
                 camera=study.camera, lights=study.lights, ambient=AMBIENT)


def measure(study: StudyScene, level: int, method: StudyMethod | str, size: tuple[int, int],
            repeats: int, exact: tuple[np.ndarray, np.ndarray] | None = None,
            phong: np.ndarray | None = None
            ) -> tuple[dict, np.ndarray, tuple[np.ndarray, np.ndarray]]:
    """One row of ``results.csv``, with the rendered image (H, W, 3) and the exact image and
    its coverage (``analytic.reference_image``; pass them back in ``exact`` for the same scene
    and size, the camera being fixed). ``phong`` is Phong's image (H, W, 3) of the same
    tessellation and size, for ``max_diff_phong_levels`` (NaN without it); ``method`` a
    ``StudyMethod`` or a label of ``study_methods``."""
    method = study_methods()[method] if isinstance(method, str) else method
    mesh = tessellation(study.surface, level)
    scene = scene_for(study, mesh, method, size)
    runs = [render_scene(scene) for _ in range(repeats)]
    result = runs[0]
    if exact is None:
        lighting = scene_lighting(scene, result.camera)  # the renderer's own unit vectors
        exact = reference_image(study.surface, result.camera, lighting, study.material)
    reference, covered = exact
    image = result.image[..., :3]
    both = covered & np.isfinite(result.depth)
    worst, rms = metrics.error_levels(image, reference, both)
    row = {
        "scene": study.name, "triangles": len(mesh.faces), "method": method.label,
        "width": size[0], "height": size[1],
        "time_s": statistics.median(r.timings_s["raster"] + r.timings_s["shade"] for r in runs),
        "kernel_s": statistics.median(r.timings_s["shade"] for r in runs),
        "max_error_levels": worst, "rms_error_levels": rms,
        "mach_band": metrics.mach_band(image, reference, interior(both, 2)),
        "highlight_error": metrics.highlight_error(image, reference, both),
        "fallback_triangles": sum(n for report in result.shading_reports.values()
                                  for k, n in report.items()
                                  if k.startswith("fallback_")),
        "max_diff_phong_levels": (float("nan") if phong is None
                                  else float(np.abs(image - phong).max() * metrics.LEVELS)),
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
        exact, exact_size = None, None
        for size, level in settings.runs():
            if size != exact_size:
                exact, exact_size = None, size
            _, phong, exact = measure(study, level, "phong", size, 1, exact)
            for method in study_methods().values():
                row, _, exact = measure(study, level, method, size, settings.repeats, exact,
                                        phong)
                rows.append(row)
                progress(f"{study.name} {row['triangles']} {row['method']} {size[0]}x{size[1]}: "
                         f"rms {row['rms_error_levels']:.2f} levels, {row['time_s']:.3f} s")
    return rows


def write_csv(rows: list[dict], path: Path, columns: tuple[str, ...] = COLUMNS) -> None:
    """``results.csv`` (one row per scene, tessellation, method and size), or with
    ``FAILURE_COLUMNS`` ``failures.csv``."""
    with path.open("w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=columns)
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


# Failure-map measurements: one small scene each, against an exact reference.

FAILURE_COLUMNS = ("panel", "series", "x", "y")


def failure_map(quick: bool = False) -> list[dict]:
    """The series of ``failures.png`` that do not come from the sweep, as rows ``panel``,
    ``series``, ``x``, ``y`` (levels on y): fast-phong against normal spread (raw and with
    the fallback), forward-difference drift against span length, interpolation against depth
    ratio, flat shading against light distance (``inf``: directional)."""
    rows = []

    def add(panel, series, xs, ys):
        rows.extend({"panel": panel, "series": series, "x": float(x), "y": float(y)}
                    for x, y in zip(xs, ys, strict=True))

    spreads = [5.0, 20.0, 50.0] if quick else [2.0, 5, 10, 15, 20, 25, 30, 40, 50, 60]
    for ns in (1.0, 50.0) if quick else (1.0, 10.0, 50.0, 200.0):
        for tolerance, name in ((np.inf, "raw"), (1 / 255, "fallback")):
            add("fast-phong-spread", f"ns={ns:g} {name}", spreads,
                [fast_phong_spread_error(d, ns, tolerance) for d in spreads])
    lengths = [16, 256, 4096] if quick else [16, 64, 256, 1024, 4096]
    for dtype in (np.float32, np.float64):
        add("forward-difference-drift", np.dtype(dtype).name, lengths,
            [forward_difference_drift(n, dtype) for n in lengths])
    ratios = [1.5, 4.0] if quick else [1.25, 1.5, 2, 3, 4, 6, 8]
    for correct, name in ((False, "screen space"), (True, "perspective-correct")):
        add("interpolation-depth-ratio", name, ratios,
            [interpolation_error(r, correct) for r in ratios])
    distances = [2.0, 20.0, np.inf] if quick else [1.5, 2, 3, 5, 10, 20, 50, 100, np.inf]
    add("flat-light-distance", "icosahedron", distances,
        [flat_polyhedron_error(d) for d in distances])
    return rows


def forward_difference_drift(length: int, dtype: type) -> float:
    """The worst drift (levels) of forward differences in ``dtype`` along spans of
    ``length`` pixels, over 64 random quadratics of values near 0.5 and a 0.1 range."""
    rng = np.random.default_rng(length)
    k = np.arange(length, dtype=np.float64)
    r = rng.normal(size=(3, 64))
    start, p = r[0] * 0.1 + 0.5, r[1] * 0.1 / (length - 1)
    q = r[2] * 0.1 / (length - 1) ** 2
    walked = taylor.forward_difference(start.astype(dtype), (p + q).astype(dtype),
                                          (2 * q).astype(dtype), length, dtype=dtype)
    exact = start[:, None] + p[:, None] * k + q[:, None] * k * k
    return float(np.abs(walked - exact).max() * metrics.LEVELS)

def _render(mesh: MeshData, scene: Scene) -> np.ndarray:
    """The scene's RGB image (H, W, 3), NaN where nothing is drawn, for an in-memory mesh."""
    result = render_scene(scene, {mesh.path: mesh})
    return np.where(np.isfinite(result.depth)[..., None], result.image[..., :3], np.nan)


def _max_levels(a: np.ndarray, b: np.ndarray) -> float:
    """The largest difference in levels over the pixels drawn in both (H, W, 3)."""
    both = np.isfinite(a).all(axis=2) & np.isfinite(b).all(axis=2)
    return metrics.error_levels(np.nan_to_num(a), np.nan_to_num(b), both)[0]


def spread_triangle(spread_deg: float) -> tuple[np.ndarray, np.ndarray]:
    """An equilateral triangle (3, 3) in z = 0 with unit corner normals (3, 3) tilted
    outwards symmetrically so that any two are ``spread_deg`` apart."""
    phi = np.radians([90.0, 210.0, 330.0])
    tilt = np.arcsin(min(np.sin(np.radians(spread_deg) / 2) / np.sin(np.radians(60)), 1.0))
    corners = np.stack([np.cos(phi), np.sin(phi), np.zeros(3)], axis=1)
    normals = np.stack([np.sin(tilt) * np.cos(phi), np.sin(tilt) * np.sin(phi),
                        np.full(3, np.cos(tilt))], axis=1)
    return corners, normals


def fast_phong_spread_error(spread_deg: float, ns: float, tolerance: float) -> float:
    """fast-phong against Phong (levels) on a ``spread_triangle`` seen from above, lit along a
    corner's normal (the highlight at that corner), kd = 0.5, ks = 0.5, with the fallback at
    ``tolerance`` (``inf``: the raw method)."""
    corners, normals = spread_triangle(spread_deg)
    mesh = MeshData(Path(f"spread-{spread_deg}"), corners, np.array([[0, 1, 2]]), normals,
                    None)
    images = []
    for method in ("fast-phong", "phong"):
        scene = Scene(objects=(SceneObject(mesh=mesh.path, material=Material(
                          color=(1.0, 1.0, 1.0), ka=0.0, kd=0.5, ks=0.5, ns=ns)),),
                      render=RenderSettings(width=96, height=96, shading=method,
                                            fast_phong_tolerance=tolerance),
                      camera=CameraSettings(position=(0.0, 0.0, 5.0), focal_point=(0, 0, 0),
                                            view_up=(0.0, 1.0, 0.0), orthographic=True),
                      lights=(Light("directional", tuple(normals[1])),), ambient=(0, 0, 0))
        images.append(_render(mesh, scene))
    return _max_levels(*images)


def interpolation_error(depth_ratio: float, perspective_correct: bool) -> float:
    """The largest colour error (levels) of a colour ramp along a floor quad whose far edge is
    ``depth_ratio`` times as deep as its near edge, interpolated in screen space or
    perspective-correctly, against the colour of the surface point under each pixel."""
    near, far = 1.0, float(depth_ratio)
    vertices = np.array([[-0.4, -0.5, -near], [0.4, -0.5, -near], [0.4, -0.5, -far],
                         [-0.4, -0.5, -far]])
    colors = np.array([[1.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 1.0, 0.0]],
                      dtype=np.float32)
    mesh = MeshData(Path(f"floor-{depth_ratio}"), vertices, np.array([[0, 1, 2], [0, 2, 3]]),
                    None, colors)
    scene = Scene(objects=(SceneObject(mesh=mesh.path, material=Material(
                      color=(1.0, 1.0, 1.0), ka=1.0, kd=0.0, ks=0.0)),),
                  render=RenderSettings(width=128, height=128, shading="phong",
                                        perspective_correct=perspective_correct),
                  camera=CameraSettings(position=(0.0, 0.0, 0.0), focal_point=(0.0, -0.3, -1.0),
                                        view_up=(0.0, 1.0, 0.0), view_angle=60.0),
                  lights=(Light("directional", (0.0, 1.0, 0.0)),), ambient=(1.0, 1.0, 1.0))
    result = render_scene(scene, {mesh.path: mesh})
    drawn = np.isfinite(result.depth).ravel()
    origins, directions = result.camera.rays(np.flatnonzero(drawn))
    z = origins[2] + (-0.5 - origins[1]) / directions[1] * directions[2]
    w = np.clip((-z - near) / (far - near), 0.0, 1.0)
    exact = np.stack([1.0 - w, w, np.zeros_like(w)], axis=1)
    got = result.image[..., :3].reshape(-1, 3)[drawn]
    return float(np.abs(got - exact).max() * metrics.LEVELS)


def flat_polyhedron_error(light_distance: float) -> float:
    """Flat shading against exact shading (levels) of an icosahedron with face normals seen
    orthographically, under a point light ``light_distance`` from its centre (``inf``: a
    directional light, where flat shading is exact)."""
    v, f = shapes.icosahedron()
    mesh = MeshData(Path("icosahedron"), v, f, None, None)
    direction = np.array([0.3, 0.8, 1.0]) / np.linalg.norm([0.3, 0.8, 1.0])
    light = (Light("directional", tuple(direction)) if np.isinf(light_distance)
             else Light("point", tuple(direction * light_distance)))
    images = []
    for method in ("flat", "phong"):  # Phong with face normals: exact per pixel
        scene = Scene(objects=(SceneObject(mesh=mesh.path, crease_angle=0.0,
                                           material=Material(ks=0.4, ns=20.0)),),
                      render=RenderSettings(width=96, height=96, shading=method),
                      camera=CameraSettings(orthographic=True, azimuth=25.0, elevation=20.0),
                      lights=(light,), ambient=(0.05, 0.05, 0.05))
        images.append(_render(mesh, scene))
    return _max_levels(*images)
