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
from polyshade_cli.errors import InputError, Interrupted, Terminated
from polyshade_cli.io.image import ImageEncoding
from polyshade_cli.io.meshdata import MeshData
from polyshade_cli.pipeline.render import check_camera, load_meshes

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
    in ``scheduler_file``. Raises ``InputError`` where Dask is missing or the scheduler
    cannot be reached."""
    try:
        from distributed import Client, LocalCluster
    except ImportError:
        raise InputError("--workers and --scheduler need Dask: pip install "
                         "'polyshade[distributed]'") from None
    if scheduler_file is not None and not scheduler_file.is_file():
        raise InputError(f"--scheduler-file {scheduler_file}: no such file (a scheduler "
                         "writes it: dask scheduler --scheduler-file FILE)")
    cluster = None
    try:
        if workers is not None:
            # silent: a task's failure is reported by the client, on one line
            cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                                   dashboard_address=None, silence_logs=logging.CRITICAL)
            client = Client(cluster)
        elif scheduler_file is not None:
            client = Client(scheduler_file=str(scheduler_file), timeout="10s")
        else:
            client = Client(scheduler, timeout="10s")
    except Exception as error:  # noqa: BLE001 - Dask's many ways of not connecting
        where = scheduler_file or scheduler
        raise InputError(f"cannot reach the Dask scheduler {where}: "
                         f"{type(error).__name__}: {error}") from None
    try:
        yield client
    finally:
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
