"""Guards that refuse a render before it starts (outputs that would collide, images too
large for ``--max-pixels`` or for the memory available) and warn of options that change
nothing."""

from __future__ import annotations

import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from polyshade_cli.errors import InputError
from polyshade_cli.io.meshdata import MeshData
from polyshade_cli.scene import schema
from polyshade_cli.scene.model import Scene

# Peak memory of a render, measured by make bench (docs/performance.md) with a margin: per
# pixel of the image (visibility keys, fragments, shading temporaries, RGBA and depth) and per
# triangle (the mesh, its prepared copy and the raster set-up); per byte of a mesh file before
# it is read (binary PLY: about 20 bytes per triangle, ASCII formats more).
BYTES_PER_PIXEL = 100
BYTES_PER_TRIANGLE = 1000
BYTES_PER_FILE_BYTE = 20


def check_pixels(scene: Scene, max_pixels: int) -> None:
    """Refuse an image of more than ``max_pixels`` pixels."""
    pixels = scene.render.width * scene.render.height
    if pixels > max_pixels:
        raise InputError(f"{scene.source or scene.objects[0].mesh}: {scene.render.width}x"
                         f"{scene.render.height} is {pixels:,} pixels, more than --max-pixels "
                         f"{max_pixels:,} (raise it to render anyway)")


def memory_available() -> int | None:
    """Bytes of memory available to a new process (Linux ``MemAvailable``), or None if
    unknown."""
    try:
        with open("/proc/meminfo") as file:
            for line in file:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    return None


def estimated_memory(scene: Scene, meshes: dict[Path, MeshData] | None = None
                     ) -> tuple[int, str]:
    """Bytes a render of ``scene`` needs at its peak, and what the estimate rests on: the
    meshes' triangle counts once ``meshes`` holds them, else the mesh files' sizes."""
    pixels = scene.render.width * scene.render.height
    paths = dict.fromkeys(o.mesh for o in scene.objects)
    size = f"{scene.render.width}x{scene.render.height} pixels"
    if meshes is None:
        file_bytes = sum(p.stat().st_size for p in paths if p.is_file())
        return (pixels * BYTES_PER_PIXEL + file_bytes * BYTES_PER_FILE_BYTE,
                f"{size} and {file_bytes / 1e6:,.1f} MB of mesh files")
    triangles = sum(len(meshes[o.mesh].faces) for o in scene.objects)
    return (pixels * BYTES_PER_PIXEL + triangles * BYTES_PER_TRIANGLE,
            f"{size} and {triangles:,} triangles")


def check_memory(scene: Scene, available: int | None,
                 meshes: dict[Path, MeshData] | None = None) -> None:
    """Refuse, before the OS would kill it, a render that cannot fit in ``available`` bytes
    (nothing is checked when that is unknown)."""
    need, basis = estimated_memory(scene, meshes)
    if available is not None and need > available:
        raise InputError(f"{scene.source or scene.objects[0].mesh}: {basis} need about "
                         f"{need / 2**30:.1f} GiB of memory, {available / 2**30:.1f} GiB "
                         "available")


def available_cores() -> int:
    """The cores this process may run on."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        return os.cpu_count() or 1


def plan_outputs(inputs: tuple[str, ...], output: str) -> list[tuple[str, Path]]:
    """Pair each input with its output path, expanding ``{model}`` in the output."""
    if len(inputs) > 1 and "{model}" not in output:
        raise InputError(f"{output}: several inputs need an output name containing {{model}}")
    jobs = [(src, Path(output.replace("{model}", Path(src).stem))) for src in inputs]
    outs = [out for _, out in jobs]
    if len(set(outs)) != len(outs):
        raise InputError(f"{output}: two inputs would write the same output file")
    return jobs


def ignored_method_options(given: Mapping[str, Any], scenes: list[Scene],
                           methods: Mapping[str, Any]) -> list[str]:
    """Warnings (one line each) for the options given that are some shading method's own
    (``ShadingMethod.options``) while no object of ``scenes`` is shaded by such a method,
    e.g. ``--fps-eval`` without fast-phong: they change nothing."""
    used = {obj.shading or scene.render.shading for scene in scenes for obj in scene.objects}
    warnings = []
    for name in given:
        field = schema.BY_NAME[name].field
        owners = [key for key, m in methods.items() if field in m.options]
        if owners and not used & set(owners):
            shown = " or ".join(f"--shading {key}" for key in owners)
            warnings.append(f"{schema.spell(name)}: ignored, it applies to {shown} only")
    return warnings
