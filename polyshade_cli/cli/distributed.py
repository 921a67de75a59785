"""``polyshade batch`` on a Dask cluster: a local one of ``--workers N`` processes, or one
started with Dask's own ``dask scheduler`` / ``dask worker`` commands (``--scheduler``,
``--scheduler-file``). Dask (``pip install 'polyshade[distributed]'``) is imported here
only, and only for those options.

Work goes out in tasks of one input and view with all its shadings (``render_task``), so
a worker's memory is bounded by one render, and the client keeps a bounded number of
tasks in flight. Workers read the inputs and write the outputs themselves, on a filesystem
they share with the client; every output is written atomically, so a worker killed in a
task leaves no partial file, and Dask runs the task again elsewhere.
"""

from __future__ import annotations

import logging
from collections import OrderedDict
from collections.abc import Callable, Iterable, Iterator
from contextlib import contextmanager
from dataclasses import replace
from pathlib import Path
from typing import Any

from polyshade_cli.cli.batch import WrittenImage, render_planned
from polyshade_cli.cli.manifest import check_read_inside
from polyshade_cli.cli.plan import PlannedImage
from polyshade_cli.cli.reports import image_report
from polyshade_cli.errors import InputError, Interrupted, Terminated, signals_held
from polyshade_cli.files import FILE_PROBLEMS, FileKind, file_status
from polyshade_cli.io.image import ImageEncoding
from polyshade_cli.io.meshdata import MeshData
from polyshade_cli.library import check_camera, load_meshes

CACHED_MESHES = 4
"""How many meshes a worker keeps loaded for its next tasks (most recently used)."""

_meshes: OrderedDict[tuple[Path, int, int], MeshData] = OrderedDict()
"""The worker process's loaded meshes by (path, size, mtime): each mesh is loaded once per
worker that needs it, and again if the file changes."""


def render_task(images: list[PlannedImage], root: Path | None) -> list[dict]:
    """Render and write the images of one input and view (run on a worker): their JSON
    records (``image_report``) with the worker's address under ``worker``. The files the
    meshes read must lie inside ``root`` (None: anywhere)."""
    scene = images[0].scene
    meshes = {obj.mesh: cached_mesh(obj.mesh, scene) for obj in scene.objects}
    check_read_inside(meshes, root)
    check_camera(scene, meshes)
    images = [PlannedImage(source=i.source, input_index=0, view_index=0, scene=i.scene,
                           shading=i.shading, view=i.view, output=i.output,
                           method_map=i.method_map) for i in images]
    records: list[dict] = []

    def on_written(written: WrittenImage) -> None:
        records.append(image_report(written, meshes))

    render_planned(images, meshes, [0.0], ImageEncoding(), on_written)
    worker = worker_address()
    return [{**record, "worker": worker} for record in records]


def cached_mesh(path: Path, scene: Any) -> MeshData:
    """The mesh at ``path`` (of ``scene``), from this worker's cache if the file has not
    changed since it was loaded."""
    status = path.stat()
    key = (path, status.st_size, status.st_mtime_ns)
    mesh = _meshes.get(key)
    if mesh is None:
        loaded: dict[Path, MeshData] = {}
        load_meshes(replace(scene, objects=tuple(o for o in scene.objects
                                                 if o.mesh == path)), loaded)
        mesh = _meshes[key] = loaded[path]
    _meshes.move_to_end(key)
    while len(_meshes) > CACHED_MESHES:
        _meshes.popitem(last=False)
    return mesh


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
