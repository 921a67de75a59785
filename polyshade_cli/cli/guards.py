"""Guards that refuse a render before it starts (outputs that would collide, images too
large for ``--max-pixels``, ``--max-samples`` or the memory available) and warn of options
that change nothing, and the loading of a run's meshes with the warnings they call for
(``load_new_meshes``: a client's and a Dask worker's alike)."""

from __future__ import annotations

import time
from dataclasses import replace
from pathlib import Path
from typing import NamedTuple

from polyshade_cli.errors import InputError
from polyshade_cli.io.meshdata import MeshData
from polyshade_cli.library import (
    SAMPLE_BAND,
    inconsistent_edges,
    load_meshes,
    winding_is_consistent,
)
from polyshade_cli.scene.model import Scene

# Peak memory of a render, measured by make bench (docs/performance.md) with a margin: per
# pixel of the image (visibility keys, fragments, shading temporaries, RGBA and depth) and per
# triangle (the mesh, its prepared copy and the raster set-up); per byte of a mesh file before
# it is read (binary PLY: about 20 bytes per triangle, ASCII formats more).
BYTES_PER_PIXEL = 100
BYTES_PER_TRIANGLE = 1000
BYTES_PER_FILE_BYTE = 20


class Limits(NamedTuple):
    """What a render may take: ``--max-pixels``, ``--max-samples``, and the bytes of memory
    available (``memory_available``; None if unknown)."""

    max_pixels: int
    max_samples: int
    memory: int | None


def check_pixels(scene: Scene, limits: Limits) -> None:
    """Refuse an image of more than ``--max-pixels`` pixels, or of more than
    ``--max-samples`` samples in all (``--samples N``: N x N a pixel), the bound on its
    work: a guard against typos such as ``--samples 16`` at 4096 x 4096."""
    settings = scene.render
    pixels = settings.width * settings.height
    size = f"{scene.source or scene.objects[0].mesh}: {settings.width}x{settings.height}"
    if pixels > limits.max_pixels:
        raise InputError(f"{size} is {pixels:,} pixels, more than --max-pixels "
                         f"{limits.max_pixels:,} (raise it to render anyway)")
    samples = pixels * settings.samples ** 2
    if samples > limits.max_samples:
        n = settings.samples
        raise InputError(f"{size} pixels of {n}x{n} samples is {samples:,} samples, more "
                         f"than --max-samples {limits.max_samples:,} (raise it to render "
                         "anyway)")


CGROUP_ROOT = Path("/sys/fs/cgroup")


def memory_available() -> int | None:
    """Bytes this process may still take, or None if unknown: the least of the machine's
    ``MemAvailable``, what the address-space limit (``RLIMIT_AS``, ``ulimit -v``) leaves
    beyond the process's present size, and what its cgroup's memory limit leaves beyond the
    cgroup's present use (``memory.max`` in cgroup v2, ``memory.limit_in_bytes`` in v1)."""
    known = [b for b in (meminfo("MemAvailable"), address_space_left(), cgroup_memory_left())
             if b is not None]
    return min(known) if known else None


def meminfo(key: str, path: str = "/proc/meminfo") -> int | None:
    """Bytes of a ``/proc/meminfo``-style ``key: N kB`` line (also ``/proc/self/status``)."""
    try:
        with open(path) as file:
            for line in file:
                if line.startswith(key + ":"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    return None


def address_space_left() -> int | None:
    """Bytes of address space the soft ``RLIMIT_AS`` leaves beyond the process's size
    (``VmSize``), or None without a limit."""
    try:
        import resource
    except ImportError:  # not on Unix
        return None
    soft, _ = resource.getrlimit(resource.RLIMIT_AS)
    size = meminfo("VmSize", "/proc/self/status")
    if soft == resource.RLIM_INFINITY or size is None:
        return None
    return max(soft - size, 0)


def cgroup_memory_left(root: Path = CGROUP_ROOT, membership: str | None = None
                       ) -> int | None:
    """Bytes the process's memory cgroups (the one it is in and those above it) leave beyond
    their present use, or None where none sets a limit. ``membership`` is the text of
    ``/proc/self/cgroup`` (read if None); ``root`` where the cgroup file systems are."""
    if membership is None:
        try:
            membership = Path("/proc/self/cgroup").read_text()
        except OSError:
            return None
    left = []
    for line in membership.splitlines():
        _, controllers, path = line.split(":", 2)
        if controllers == "":  # v2: one hierarchy
            limit, usage, base = "memory.max", "memory.current", root
        elif "memory" in controllers.split(","):
            limit, usage, base = "memory.limit_in_bytes", "memory.usage_in_bytes", root / "memory"
        else:
            continue
        folder = base / path.lstrip("/")
        while True:
            cap, used = _read_int(folder / limit), _read_int(folder / usage)
            if cap is not None and used is not None and cap < 2**60:  # "max" or v1's 2^63
                left.append(max(cap - used, 0))
            if folder == base or base not in folder.parents:
                break
            folder = folder.parent
    return min(left) if left else None


def _read_int(path: Path) -> int | None:
    """The integer a cgroup file holds, or None (absent, unreadable, or ``max``)."""
    try:
        return int(path.read_text().split()[0])
    except (OSError, ValueError, IndexError):
        return None


def estimated_memory(scene: Scene, meshes: dict[Path, MeshData] | None = None
                     ) -> tuple[int, str]:
    """Bytes a render of ``scene`` needs at its peak, and what the estimate rests on: the
    meshes' triangle counts once ``meshes`` holds them, else the mesh files' sizes."""
    settings = scene.render
    pixels = settings.width * settings.height
    if settings.samples > 1:  # the image, and the samples of one band (render_sampled_view)
        pixels += min(pixels * settings.samples ** 2,
                      max(SAMPLE_BAND, settings.width * settings.samples ** 2))
    paths = dict.fromkeys(o.mesh for o in scene.objects)
    size = f"{settings.width}x{settings.height} pixels"
    if settings.samples > 1:
        size += f" of {settings.samples}x{settings.samples} samples"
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
    check_fits(str(scene.source or scene.objects[0].mesh), need, basis, available)


def check_fits(what: str, need: int, basis: str, available: int | None) -> None:
    """Refuse work on ``what`` (for the message) that needs ``need`` bytes, for the reason
    ``basis``, beyond ``available`` (nothing is checked when that is unknown)."""
    if available is not None and need > available:
        raise InputError(f"{what}: {basis} need about {need / 2**30:.1f} GiB of memory, "
                         f"{available / 2**30:.1f} GiB available")


def winding_warning(mesh: MeshData) -> str | None:
    """A warning (one line) if ``mesh`` has inconsistently wound edges: two-sided lighting
    shades the faces wound the other way as seen from behind, with their normals turned,
    which shows as dark patches under smooth shading. The quick test
    (``topology.winding_is_consistent``) clears ordinary meshes; the edges are counted
    (``topology.inconsistent_edges``) only for those it does not."""
    if not len(mesh.faces) or winding_is_consistent(mesh.vertices, mesh.faces):
        return None
    count = inconsistent_edges(mesh.vertices, mesh.faces)
    if not count:
        return None
    return (f"{mesh.path}: {count:,} edges are wound inconsistently (their two faces run "
            "them the same way): smooth shading shows dark patches there")


def load_new_meshes(scene: Scene, meshes: dict[Path, MeshData], smooth: set[Path]) -> float:
    """Load the scene's meshes that are not in ``meshes`` yet into it, those in ``smooth``
    (shaded by a method that interpolates, whose images inconsistent winding spoils; flat
    shading is not harmed) with the warning of ``winding_warning`` if it applies; return the
    seconds it took, the check included."""
    start = time.perf_counter()
    new = [path for path in dict.fromkeys(o.mesh for o in scene.objects) if path not in meshes]
    load_meshes(scene, meshes)
    for path in new:
        warning = winding_warning(meshes[path]) if path in smooth else None
        if warning is not None:
            meshes[path] = replace(meshes[path], warnings=(*meshes[path].warnings, warning))
    return time.perf_counter() - start
