"""``polyshade batch`` on a Dask cluster: a local one of ``--workers N`` processes, or one
started with Dask's own ``dask scheduler`` / ``dask worker`` commands (``--scheduler``,
``--scheduler-file``). Dask (``pip install 'polyshade[distributed]'``) is imported here
only, and only for those options.

Work goes out in tasks of a few views of one input with all their shadings
(``render_task``), the client keeping a bounded number of tasks in flight. A worker keeps
the inputs it prepared for its next tasks (``cached_input``) and sets its own malloc
(``tune_malloc``), whatever Dask's nanny put in its environment.

Workers read the inputs and write the outputs themselves, on a filesystem
they share with the client; every output is written atomically, so a worker killed in a
task leaves no partial file, and Dask runs the task again elsewhere.
"""

from __future__ import annotations

import ctypes
import logging
import os
from collections import OrderedDict
from collections.abc import Callable, Iterable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass, replace
from itertools import groupby
from pathlib import Path
from typing import Any

from polyshade_cli.cli.guards import check_read_inside, load_new_meshes
from polyshade_cli.cli.plan import PlannedImage
from polyshade_cli.cli.rendering import WrittenImage, render_planned
from polyshade_cli.cli.reports import image_report
from polyshade_cli.errors import InputError, Interrupted, Terminated, signals_held
from polyshade_cli.files import FILE_PROBLEMS, FileKind, file_status
from polyshade_cli.io.image import ImageEncoding
from polyshade_cli.io.meshdata import MeshData
from polyshade_cli.library import Renderer, check_camera
from polyshade_cli.scene.manifest import Job
from polyshade_cli.scene.model import Scene

CACHED_INPUTS = 4
"""How many inputs a worker keeps prepared for its next tasks (most recently used)."""

CACHED_BYTES = 1 << 30
"""The arrays a worker's prepared inputs may hold together: the least recently used go
first, beyond the one in use."""

MMAP_THRESHOLD = 32 << 20
"""The size from which a worker's allocations are mapped (glibc's ``M_MMAP_THRESHOLD``):
the most glibc's own dynamic threshold rises to on 64-bit, which Dask's nanny turns off by
setting ``MALLOC_TRIM_THRESHOLD_``. Below it a render's NumPy temporaries reuse the heap
instead of being mapped, faulted in page by page and unmapped again."""

TRIM_THRESHOLD = 2 * MMAP_THRESHOLD
"""The free memory a worker's heap keeps at its top (``M_TRIM_THRESHOLD``): twice the
mmap threshold, as glibc's dynamic rule sets it."""

VIEWS_PER_TASK = 2
"""How many views of one input a task renders (all their shadings): a task's last image is
written after its renders, not beside the next one's, so larger tasks keep one worker
busier; smaller ones balance the workers (docs/batch.md, "Measured")."""

VIEWS_PER_TASK = 2
"""How many views of one input a task renders (all their shadings): a task's last image is
written after its renders, not beside the next one's, so larger tasks keep one worker
busier; smaller ones balance the workers (docs/batch.md, "Measured")."""

_M_TRIM_THRESHOLD, _M_MMAP_THRESHOLD = -1, -3  # glibc's malloc.h

_malloc_set: dict[str, int] | None = None
"""The malloc settings this process applied (``tune_malloc``), once."""


@dataclass
class _Prepared:
    """An input a worker keeps: its meshes as loaded, the files they were read from with
    their identities, its ``Renderer`` (objects prepared once) and its size in bytes."""

    meshes: dict[Path, MeshData]
    files: dict[Path, tuple[int, int, int]]
    renderer: Renderer
    nbytes: int


_inputs: OrderedDict[tuple, _Prepared] = OrderedDict()
"""The worker process's prepared inputs (``cached_input``)."""


def render_task(images: list[PlannedImage], root: Path | None) -> list[dict]:
    """Render and write the images of one input and some of its views (run on a worker):
    their JSON records (``image_report``) with the worker's address under ``worker``. The
    files the meshes read must lie inside ``root`` (None: anywhere)."""
    tune_malloc()
    entry, load_s = cached_input(images)
    check_read_inside(entry.meshes, root)
    views = {image.view_index: k for k, image in
             enumerate({i.view_index: i for i in images}.values())}
    for image in {i.view_index: i for i in images}.values():
        check_camera(image.scene, entry.meshes)
    images = [replace(i, input_index=0, view_index=views[i.view_index]) for i in images]
    records: list[dict] = []

    def on_written(written: WrittenImage) -> None:
        records.append(image_report(written, entry.meshes))

    render_planned(images, entry.meshes, [load_s], ImageEncoding(), on_written,
                   renderer=lambda _: entry.renderer)
    evict(entry)
    worker = worker_address()
    return [{**record, "worker": worker} for record in records]


def tune_malloc() -> dict[str, int]:
    """Set this process's glibc malloc for rendering, once (``MMAP_THRESHOLD``,
    ``TRIM_THRESHOLD``), whatever the environment set: the settings applied by name, none
    where the C library is not glibc."""
    global _malloc_set
    if _malloc_set is None:
        _malloc_set = {}
        try:
            os.confstr("CS_GNU_LIBC_VERSION")
            mallopt = ctypes.CDLL(None).mallopt
        except (ValueError, OSError, AttributeError):  # not glibc
            return _malloc_set
        for name, option, value in (("M_MMAP_THRESHOLD", _M_MMAP_THRESHOLD, MMAP_THRESHOLD),
                                    ("M_TRIM_THRESHOLD", _M_TRIM_THRESHOLD, TRIM_THRESHOLD)):
            if mallopt(option, value) == 1:
                _malloc_set[name] = value
    return _malloc_set


def cached_input(images: list[PlannedImage]) -> tuple[_Prepared, float]:
    """The input of ``images`` (one input's) loaded and ready to render, from this worker's
    cache if none of the files it read (meshes, MTL libraries) has changed since, and the
    seconds its loading took here (0 from the cache)."""
    scene = images[0].scene
    smooth = frozenset(obj.mesh for image in images for obj in image.scene.objects
                       if (obj.shading or image.scene.render.shading) != "flat")
    key = (images[0].source, scene.objects, scene.render.drop_invalid, smooth)
    entry = _inputs.get(key)
    if entry is not None and any(identity(path) != known
                                 for path, known in entry.files.items()):
        del _inputs[key]
        entry = None
    load_s = 0.0
    if entry is None:
        entry, load_s = load_input(scene, smooth)
        _inputs[key] = entry
    _inputs.move_to_end(key)
    return entry, load_s


def load_input(scene: Scene, smooth: frozenset[Path]) -> tuple[_Prepared, float]:
    """Load the meshes of ``scene`` (one input's) as ``batch`` loads them in one process
    (``load_new_meshes``; ``smooth``: the meshes an interpolating method shades), with the
    identities of the files read, and the seconds it took."""

    files = {obj.mesh: identity(obj.mesh) for obj in scene.objects}
    meshes: dict[Path, MeshData] = {}
    load_s = load_new_meshes(scene, meshes, set(smooth))
    for mesh in meshes.values():
        files.update((path, identity(path)) for path in mesh.libraries if path not in files)
    renderer = Renderer(scene, meshes=meshes)
    return _Prepared(meshes, files, renderer, 0), load_s


def identity(path: Path) -> tuple[int, int, int]:
    """What tells a file's versions apart: its size, modification time (ns) and inode."""
    status = os.stat(path)
    return status.st_size, status.st_mtime_ns, status.st_ino


def evict(entry: _Prepared) -> None:
    """Count the arrays ``entry`` holds now (its objects are prepared by its first render),
    then drop the least recently used inputs beyond ``CACHED_INPUTS`` or ``CACHED_BYTES``;
    the newest is kept."""
    entry.nbytes = entry.renderer.nbytes
    while len(_inputs) > 1 and (len(_inputs) > CACHED_INPUTS or sum(
            e.nbytes for e in _inputs.values()) > CACHED_BYTES):
        _inputs.popitem(last=False)


def worker_address() -> str:
    """The address of the Dask worker running this, or ``local``."""
    try:
        from distributed import get_worker

        return get_worker().address
    except (ImportError, ValueError):
        return "local"


@contextmanager
def connected(workers: int | None, scheduler: str | None, scheduler_file: Path | None
              ) -> Iterator[Any]:
    """A Dask client, closed (with its cluster) on leaving: of a local cluster of
    ``workers`` processes (one thread each), or of the scheduler at ``scheduler`` or named
    in ``scheduler_file``. Raises ``InputError`` where Dask is missing, the scheduler file
    is not one or the cluster cannot be started or reached; a signal meanwhile is raised
    once the client is made (and closed)."""
    try:
        from distributed import Client
    except ImportError:
        raise InputError("--workers and --scheduler need Dask: pip install "
                         "'polyshade[distributed]'") from None
    if scheduler_file is not None:
        check_scheduler_file(scheduler_file)
    if workers is not None:
        with local_cluster(workers) as client:
            yield client
        return
    client = None
    try:
        with signals_held():
            try:
                client = (Client(scheduler, timeout="10s") if scheduler_file is None
                          else Client(scheduler_file=str(scheduler_file), timeout="10s"))
            except Exception as error:  # noqa: BLE001 - Dask's many ways of not connecting
                raise InputError(f"cannot reach the Dask scheduler "
                                 f"{scheduler_file or scheduler}: "
                                 f"{type(error).__name__}: {error}") from None
        yield client
    finally:
        if client is not None:
            with signals_held():
                client.close()


def check_scheduler_file(path: Path) -> None:
    """Raise ``InputError`` unless ``path`` is a regular file with data (Dask would wait
    on a FIFO and take a folder for a missing file)."""
    status = file_status(path)
    if status.kind is FileKind.MISSING:
        raise InputError(f"--scheduler-file {path}: no such file (a scheduler writes it: "
                         "dask scheduler --scheduler-file FILE)")
    if status.kind in (FileKind.INACCESSIBLE, FileKind.INVALID):
        raise InputError(f"--scheduler-file {path}: cannot access: {status.reason}")
    if status.kind is not FileKind.REGULAR:
        raise InputError(f"--scheduler-file {path}: {FILE_PROBLEMS[status.kind]}")


@contextmanager
def local_cluster(workers: int) -> Iterator[Any]:
    """A client of a new local cluster of ``workers`` processes, shut down on leaving.

    Its processes do not take the terminal's Ctrl-C (SIGINT to the process group), which
    would have each print its own traceback: the client alone answers it, by shutting them
    down. They inherit SIGINT blocked from the thread that starts them, which inherits it
    from the one that makes the cluster (here) -- once multiprocessing's resource tracker
    runs, whose start unblocks it in the thread that starts it. A signal while the cluster
    starts or stops is raised once it has. The scheduler's HTTP server (Dask makes one
    even without a dashboard) takes any free port of 127.0.0.1, not 8787, so that another
    cluster's does not make Dask warn."""
    import signal
    from multiprocessing import resource_tracker

    from distributed import Client, LocalCluster

    resource_tracker.ensure_running()
    cluster = client = None
    try:
        with signals_held():
            signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
            try:
                # silent: a task's failure is reported by the client, on one line
                cluster = LocalCluster(n_workers=workers, threads_per_worker=1,
                                       processes=True, dashboard_address=None,
                                       scheduler_kwargs={"dashboard_address": "127.0.0.1:0"},
                                       silence_logs=logging.CRITICAL)
                client = Client(cluster)
            except Exception as error:  # noqa: BLE001 - Dask's many ways of failing to start
                raise InputError(f"--workers {workers}: cannot start a local Dask cluster: "
                                 f"{type(error).__name__}: {error}") from None
            finally:
                signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT})
        yield client
    finally:
        with signals_held():
            if client is not None:
                client.close()
            if cluster is not None:
                cluster.close()


def cluster_tasks(jobs: list[Job], todo: list[list[PlannedImage]], root: Path | None
                  ) -> list[tuple[str, list[PlannedImage], Path | None]]:
    """The tasks of the images ``todo`` of each job (``run_tasks``'s label, images and
    root): ``VIEWS_PER_TASK`` views of one input each, with all their shadings."""
    tasks = []
    per_task = VIEWS_PER_TASK
    for job, plan in zip(jobs, todo, strict=True):
        for _, by_input in groupby(plan, key=lambda image: image.input_index):
            views = [list(v) for _, v in groupby(by_input, key=lambda i: i.view_index)]
            for k in range(0, len(views), per_task):
                images = [image for view in views[k:k + per_task] for image in view]
                names = ", ".join(str(view[0].view) for view in views[k:k + per_task])
                label = "view" if len(views[k:k + per_task]) == 1 else "views"
                tasks.append((f"{job.label}, {label} {names}", images, root))
    return tasks


def run_tasks(client: Any, tasks: Iterable[tuple[str, list[PlannedImage], Path | None]],
              in_flight: int,
              on_records: Callable[[list[dict]], None],
              on_failure: Callable[[str, BaseException], None]) -> None:
    """Submit ``tasks`` (label, then ``render_task``'s images and root) to ``client``, at
    most ``in_flight`` at a time, handing each finished task's records to ``on_records``
    and each failed task's label and error to ``on_failure``; on an interruption, cancel
    the tasks in flight."""
    from distributed import as_completed

    pending = iter(tasks)
    labels = {}
    done = as_completed()

    def submit_next() -> None:
        for label, images, root in pending:
            future = client.submit(render_task, images, root, pure=False)
            labels[future] = label
            done.add(future)
            return

    for _ in range(in_flight):
        submit_next()
    try:
        for future in done:
            label = labels.pop(future)
            try:
                on_records(future.result())
            except (Interrupted, Terminated):  # a signal to this process, not the task's
                raise
            except Exception as error:  # noqa: BLE001 - a task's failure, reported
                on_failure(label, error)
            submit_next()
    except BaseException:
        client.cancel(list(labels))
        raise
