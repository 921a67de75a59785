"""A Dask worker renders as one process does, whatever its environment: Dask's nanny sets
``MALLOC_TRIM_THRESHOLD_``, which turns glibc's dynamic mmap threshold off, and the worker
sets the malloc it needs itself (``distributed.tune_malloc``), on a local cluster and on
one started with ``dask scheduler`` / ``dask worker``. Checked inside tasks: the settings
applied, the page faults of NumPy temporaries, and those of a render of igea_1m against a
plain ``polyshade batch`` of it."""

from __future__ import annotations

import json
import os
import resource
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import pytest
from conftest import REPO, SHARED_MESHES, write_obj

from polyshade_cli import shapes
from polyshade_cli.cli import distributed
from polyshade_cli.cli.batch import METHODS, plan_job
from polyshade_cli.cli.guards import Limits
from polyshade_cli.scene.manifest import read_manifest

pytestmark = pytest.mark.slow

TEMPORARY = 16 << 20
"""A NumPy temporary of a 1024 x 1024 render's size (16 MiB: 4,096 pages)."""


def probe(images: list, temporaries: int = 20) -> dict:
    """Run in a task: render ``images`` as a batch task does, then allocate and free
    ``temporaries`` arrays of ``TEMPORARY`` bytes; the page faults of each, Dask's
    environment and the malloc settings the worker applied."""
    import numpy as np

    before = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
    distributed.render_task(images, None)
    rendered = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
    for _ in range(temporaries):
        np.ones(TEMPORARY // 8).sum()
    after = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
    return {"render_faults": rendered - before, "temporary_faults": after - rendered,
            "environ": os.environ.get("MALLOC_TRIM_THRESHOLD_"),
            "malloc": distributed.tune_malloc()}


def planned(folder: Path, mesh: Path, size: int = 64, views: int = 1) -> list:
    """The images of a manifest of ``mesh`` in ``views`` views in ``folder``, planned as
    ``batch`` plans them."""
    manifest = folder / "m.toml"
    manifest.write_text(f'[[job]]\ninput = "{mesh}"\noutput = "out/{{model}}-{{view}}.png"\n'
                        f'resolution = [{size}, {size}]\nturntable = {views}\n')
    (job,) = read_manifest(manifest, METHODS, None, True)
    plan, _ = plan_job(manifest, job, folder, True, Limits(10**9, 10**9, 1 << 34))
    (folder / "out").mkdir(exist_ok=True)
    return plan


def check_tuned(result: dict) -> None:
    """The worker had Dask's environment, applied the settings, and a temporary reuses the
    heap (unmapped, each would fault in its 4,096 pages again)."""
    assert result["environ"] == "65536"
    if glibc():
        assert result["malloc"] == {"M_MMAP_THRESHOLD": distributed.MMAP_THRESHOLD,
                                    "M_TRIM_THRESHOLD": distributed.TRIM_THRESHOLD}
        assert result["temporary_faults"] < TEMPORARY // 4096 * 2


def glibc() -> bool:
    """Whether this process runs on glibc (whose malloc the workers tune)."""
    try:
        return bool(os.confstr("CS_GNU_LIBC_VERSION"))
    except (AttributeError, ValueError, OSError):
        return False


@pytest.fixture(scope="module")
def cluster() -> Iterator:
    """A client of polyshade's local cluster of two workers (``--workers 2``)."""
    with distributed.connected(2, None, None) as client:
        yield client


@pytest.fixture
def ball(tmp_path) -> Path:
    v, f, n = shapes.icosphere(3)
    return write_obj(tmp_path / "ball.obj", v, f, n)


def test_a_local_cluster_worker_sets_the_malloc_the_renderer_needs(cluster, tmp_path, ball):
    check_tuned(cluster.submit(probe, planned(tmp_path, ball), pure=False).result())


def test_an_external_dask_worker_sets_the_malloc_the_renderer_needs(tmp_path, ball):
    """``dask scheduler`` and ``dask worker`` as docs/batch.md starts them (the nanny's
    environment: Dask's defaults)."""
    dask = str(Path(sys.executable).with_name("dask"))
    file = tmp_path / "scheduler.json"
    # the worker imports ``probe`` from this file, as a local cluster's spawned ones do
    quiet = {"stdout": subprocess.DEVNULL, "stderr": subprocess.DEVNULL,
             "env": dict(os.environ, PYTHONPATH=os.pathsep.join(
                 [str(Path(__file__).parent), str(REPO / "tests")]))}
    processes = [subprocess.Popen([dask, "scheduler", "--scheduler-file", str(file),
                                   "--host", "127.0.0.1", "--port", "0", "--no-dashboard"],
                                  **quiet)]
    try:
        processes.append(subprocess.Popen([dask, "worker", "--scheduler-file", str(file),
                                           "--nthreads", "1", "--no-dashboard"], **quiet))
        deadline = time.monotonic() + 60
        while not (file.is_file() and file.stat().st_size) and time.monotonic() < deadline:
            time.sleep(0.1)
        with distributed.connected(None, None, file) as client:
            client.wait_for_workers(1, timeout=60)
            check_tuned(client.submit(probe, planned(tmp_path, ball), pure=False).result())
    finally:
        for process in reversed(processes):
            process.terminate()
            process.wait(30)


def test_a_workers_render_of_igea_faults_as_one_process_does(cluster, tmp_path):
    """The page faults of a worker's render of igea_1m (load included) are within 1.5x of
    a plain ``polyshade batch``'s (its start-up, measured by a rerun that renders nothing,
    taken off)."""
    igea = SHARED_MESHES / "igea_1m.ply"
    if not igea.is_file():
        pytest.skip("../shared/meshes/igea_1m.ply not found")
    images = planned(tmp_path, igea, 1024, 4)
    worker = cluster.submit(probe, images, 0, pure=False).result()["render_faults"]
    command = [sys.executable, "-m", "polyshade_cli", "batch", str(tmp_path / "m.toml"),
               "--allow-outside", "--quiet"]
    alone = faults_of([*command, "--force"]) - faults_of(command)
    assert (tmp_path / "out" / "igea_1m-3.png").is_file()
    assert worker <= 1.5 * alone, (worker, alone)


def faults_of(command: list[str]) -> int:
    """The minor page faults of ``command``, run in a process of its own."""
    code = ("import resource, subprocess, sys; subprocess.run(sys.argv[1:], check=True); "
            "print(resource.getrusage(resource.RUSAGE_CHILDREN).ru_minflt)")
    return int(json.loads(subprocess.run([sys.executable, "-c", code, *command],
                                         capture_output=True, text=True,
                                         check=True).stdout))
