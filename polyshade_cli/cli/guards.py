"""Guards that refuse a render before it starts: a plan whose outputs cannot be written or
would collide (with each other, a folder another needs, a file the run reads, the depfile,
another job's), whose options do not apply, or whose images are too large for
``--max-pixels``, ``--max-samples`` or the memory available (``check_plan``, then
``check_memory`` on the loaded meshes); a batch's outputs and the files its meshes read
outside its root. And the loading of a run's meshes with the warnings they call for
(``load_new_meshes``: a client's and a Dask worker's alike), checked against the memory and
each view's camera (``load_plan``)."""

from __future__ import annotations

import os
import time
from collections.abc import Collection, Mapping
from dataclasses import replace
from pathlib import Path
from typing import Any, NamedTuple

from polyshade_cli.cli.depfile import file_identity
from polyshade_cli.cli.plan import PlannedImage, distinct_settings, resolved
from polyshade_cli.errors import InputError
from polyshade_cli.io.image import JPEG_SUFFIXES, check_output_paths, check_writable_file
from polyshade_cli.io.meshdata import MeshData
from polyshade_cli.library import (
    SAMPLE_BAND,
    check_camera,
    inconsistent_edges,
    load_meshes,
    validate_scene,
    winding_is_consistent,
)
from polyshade_cli.scene import schema
from polyshade_cli.scene.manifest import Job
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


def check_plan(plan: list[PlannedImage], given: dict, limits: Limits,
               depfile: Path | None) -> None:
    """Refuse, before any mesh is loaded, a plan whose outputs cannot be written, whose
    options do not apply to them, whose methods cannot render their objects, or whose
    images are too large for the ``limits`` (``--max-pixels``, ``--max-samples``, the
    memory available). What a folder, an output format or a scene's settings decide is
    checked once for all the images that share it: planning stays linear and cheap."""
    check_output_paths(path for image in plan for path in image.files)
    formats: set[tuple[str, bool]] = set()
    for image in plan:
        # the text after the last dot gives the suffix of an output checked above
        key = (image.output.rpartition(".")[2], image.scene.render.transparent)
        if key in formats:
            continue
        formats.add(key)
        suffix = Path(image.output).suffix
        schema.check_output(given, suffix)
        if suffix.lower() in JPEG_SUFFIXES and image.scene.render.transparent:
            raise InputError(f"{image.output}: a JPEG has no alpha channel for a transparent "
                             "background (write a PNG, or give a background)")
    if depfile is not None:
        check_depfile(depfile, plan)
    check_no_file_is_a_folder(plan, depfile)
    for scene in distinct_settings(plan):
        validate_scene(scene)
        check_pixels(scene, limits)
        check_memory(scene, limits.memory)


def check_nothing_read_is_written(plan: list[PlannedImage], depfile: Path | None,
                                  found: list[str]) -> None:
    """Refuse an output or a depfile that is one of the files the run reads through its
    inputs (a texture an MTL names, a scene's mesh), however either is spelt: the files
    are compared by identity (``file_identity``), not by their paths' text."""
    read = {file_identity(p) for p in found}
    for path, what in ([(path, path) for image in plan for path in image.files]
                       + ([(str(depfile), f"--depfile {depfile}")] if depfile else [])):
        if file_identity(path) in read:
            raise InputError(f"{what}: is also a file the run reads")


def check_no_file_is_a_folder(plan: list[PlannedImage], depfile: Path | None) -> None:
    """Refuse a plan in which an output (or the depfile) is a folder that another output's
    missing folders would make."""
    files = {os.path.abspath(p): p for p in (*(f for i in plan for f in i.files),
                                              *([str(depfile)] if depfile else []))}
    clash = file_above_a_file(files)
    if clash is not None:
        above, below = clash
        raise InputError(f"{files[above]}: would be both a file and the folder of "
                         f"{files[below]}")


def check_outputs_inside(plan: list[PlannedImage], root: Path) -> None:
    """Refuse an output whose folder, symlinks followed, lies outside ``root``."""
    top = os.path.normcase(str(root))
    folders: dict[str, str] = {}
    for image in plan:
        real = resolved(image.output, folders, os.path.realpath)
        if real != top and not real.startswith(top.rstrip(os.sep) + os.sep):
            raise InputError(f"output {image.output!r} leads outside {str(root)!r} "
                             "(--allow-outside allows it)")


def check_jobs_distinct(manifest: Path, jobs: list[Job], plans: list[list[PlannedImage]]
                        ) -> None:
    """Refuse two jobs of the manifest that would write one file (through a symlinked
    folder too), or of which one would write a file where the other's images need a
    folder."""
    writers: dict[str, tuple[str, str]] = {}  # real path: (job, output)
    folders: dict[str, str] = {}
    for job, plan in zip(jobs, plans, strict=True):
        for image in plan:
            key = resolved(image.output, folders, os.path.realpath)
            other, _ = writers.setdefault(key, (job.label, image.output))
            if other != job.label:
                raise InputError(f"{manifest}: {other} and {job.label} would both write "
                                 f"{image.output}")
    clash = file_above_a_file(writers)
    if clash is not None:
        (above, file), (below, other_file) = writers[clash[0]], writers[clash[1]]
        raise InputError(f"{manifest}: {file} of {above} would be both a file and the "
                         f"folder of {other_file} of {below}")


def file_above_a_file(files: Collection[str]) -> tuple[str, str] | None:
    """Two of ``files`` (absolute, normalized paths) of which the first is a folder above
    the second, or None: each file's folders are looked up in a set, each folder once."""
    known, seen = set(files), set()
    for path in files:
        folder = os.path.dirname(path)
        while folder not in seen:
            seen.add(folder)
            if folder in known:
                return folder, path
            folder = os.path.dirname(folder)
    return None


def check_depfile(depfile: Path, plan: list[PlannedImage]) -> None:
    """Refuse a ``--depfile`` that is not writable or is one of the images or inputs
    (compared by identity: ``file_identity``)."""
    if str(depfile) in ("", "."):
        raise InputError("--depfile: expected a file name, got ''")
    check_writable_file(depfile, "dependency file")
    same = file_identity(depfile)
    for image in plan:
        for path, what in ((image.source, "an input"),
                           *((f, "an output image") for f in image.files)):
            if file_identity(path) == same:
                raise InputError(f"--depfile {depfile}: is also {what}")


def check_read_inside(meshes: Mapping[Path, Any], root: Path | None) -> None:
    """Refuse meshes (loaded, by path) that read a file outside ``root`` (an OBJ's MTL
    library: ``MeshData.libraries``; the texture files an MTL names are never read), unless
    ``root`` is None (outside paths allowed): an ``InputError``."""
    if root is None:
        return
    for path, mesh in meshes.items():
        for source in mesh.libraries:
            if not Path(os.path.realpath(source)).is_relative_to(root):
                raise InputError(f"{path}: it reads {str(source)!r}, outside {str(root)!r} "
                                 "(--allow-outside allows it)")


def load_plan(plan: list[PlannedImage], n_inputs: int
              ) -> tuple[dict[Path, MeshData], list[float]]:
    """Load every mesh of the plan once, then check each image's memory and each view's
    camera on them; return the meshes by path and the seconds each input's loading
    took."""
    meshes: dict[Path, MeshData] = {}
    firsts = {image.input_index: image.scene for image in reversed(plan)}
    smooth = {obj.mesh for image in plan for obj in image.scene.objects
              if (obj.shading or image.scene.render.shading) != "flat"}
    load_s = [load_new_meshes(firsts[i], meshes, smooth) for i in range(n_inputs)]
    available = memory_available()
    for scene in distinct_settings(plan):
        check_memory(scene, available, meshes)
    views = {}
    for image in plan:
        views.setdefault((image.input_index, image.view_index), image.scene)
    for scene in views.values():  # the shadings of a view share its camera
        check_camera(scene, meshes)
    return meshes, load_s
