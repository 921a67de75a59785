"""Reruns of ``polyshade batch``: the record beside the manifest (``cli.record``) makes a
rerun render exactly the images whose result would change, each for its reason, and
nothing else; a missing or corrupt record renders everything, never a wrong skip."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest
from conftest import write_obj
from inprocess import run_cli

from polyshade_cli import shapes
from polyshade_cli.cli import record
from polyshade_cli.cli.record import Record, record_path

MANIFEST = """
[defaults]
resolution = [32, 24]

[[job]]
input = ["ball.obj", "box.obj"]
output = "out/{model}-{shading}-{view}.png"
shading = ["flat", "phong"]
turntable = 2

[[job]]
input = "ball.obj"
output = "out/lit.png"
light = [{ type = "directional", direction = [0.3, 0.8, 0.5] }]

[[job]]
input = "box.obj"
output = "out/small.png"
resolution = [16, 12]

[[job]]
input = "scene.toml"
output = "out/scene-{shading}.png"
shading = ["phong", "fast-phong"]
"""

JOB1 = {f"{m}-{s}-{v}.png" for m in ("ball", "box") for s in ("flat", "phong") for v in (0, 1)}
SCENE = {"scene-phong.png", "scene-fast-phong.png"}
EVERY = JOB1 | {"lit.png", "small.png"} | SCENE


def settle(folder: Path) -> None:
    """Date every file of ``folder`` 10 s back: a file modified just before a run is
    recorded as unknown (``record.RACY_S``), and would render again."""
    past = time.time_ns() - 10**10
    for path in folder.rglob("*"):
        os.utime(path, ns=(past, past))


@pytest.fixture
def folder(tmp_path):
    """Two OBJs, each with its own MTL, a scene file of a third mesh, the manifest m.toml;
    every image rendered once."""
    v, f, n = shapes.icosphere(1)
    for name, mesh in (("ball", (v, f, n)), ("box", shapes.cube())):
        obj = write_obj(tmp_path / f"{name}.obj", *mesh)
        obj.write_text(f"mtllib {name}.mtl\nusemtl m\n" + obj.read_text())
        (tmp_path / f"{name}.mtl").write_text("newmtl m\nKd 0.8 0.2 0.1\n")
    write_obj(tmp_path / "cone.obj", *shapes.cube())
    (tmp_path / "scene.toml").write_text("[[object]]\nmesh = 'cone.obj'\n")
    (tmp_path / "m.toml").write_text(MANIFEST)
    settle(tmp_path)
    assert batch(tmp_path)["images"] == len(EVERY)
    return tmp_path


def batch(folder: Path, *args: str) -> dict:
    """``batch m.toml --json --quiet ARGS``'s report (exit 0, nothing on stderr)."""
    proc = run_cli("batch", str(folder / "m.toml"), "--json", "--quiet", *args)
    assert (proc.returncode, proc.stderr) == (0, ""), proc.stderr
    return json.loads(proc.stdout)


def rendered(report: dict) -> set[str]:
    return {Path(o).name for o in report["outputs"]}


def edit(folder: Path, old: str, new: str) -> None:
    text = (folder / "m.toml").read_text()
    assert old in text
    (folder / "m.toml").write_text(text.replace(old, new, 1))


def test_nothing_changed_renders_nothing_and_the_record_is_beside_the_manifest(folder):
    before = record_path(folder / "m.toml").read_bytes()
    again = batch(folder)
    assert (again["images"], again["skipped"], again["reasons"]) == (0, len(EVERY), {})
    assert record_path(folder / "m.toml").read_bytes() == before  # nothing to write
    assert sorted(p.name for p in folder.iterdir() if p.name.startswith(".")) == [
        ".m.toml.polyshade-record.json", ".m.toml.polyshade-record.lock"]


def test_a_changed_default_resolution_rerenders_every_job_that_inherits_it(folder):
    """The job with its own resolution is skipped; the others all render, at the new size
    (no folder of mixed sizes)."""
    edit(folder, "resolution = [32, 24]", "resolution = [40, 30]")
    report = batch(folder)
    assert rendered(report) == EVERY - {"small.png"}
    assert report["reasons"] == {"settings changed": len(EVERY) - 1}
    assert {(r["width"], r["height"]) for r in report["renders"]} == {(40, 30)}
    assert batch(folder)["images"] == 0


def test_one_jobs_light_rerenders_that_jobs_images_only_and_dry_run_names_it(folder):
    edit(folder, "direction = [0.3, 0.8, 0.5]", "direction = [0.5, 0.8, 0.3]")
    proc = run_cli("batch", "m.toml", "--dry-run", cwd=folder)
    assert (proc.returncode, proc.stdout, proc.stderr) == (
        0, "out/lit.png: light changed\n", f"polyshade: {len(EVERY) - 1} images up to date\n")
    assert rendered(batch(folder)) == {"lit.png"}


def test_a_touched_mtl_rerenders_that_objs_images_only(folder):
    """box.mtl changes box.obj's images: job 1's and small.png, nothing of the ball's."""
    mtl = folder / "box.mtl"
    mtl.write_text(mtl.read_text().replace("0.8 0.2", "0.2 0.8"))
    report = batch(folder)
    assert rendered(report) == {n for n in JOB1 if n.startswith("box")} | {"small.png"}
    assert report["reasons"] == {"file read changed": 5}


def test_a_changed_scene_file_mesh_and_input_rerender_their_images(folder):
    past = time.time_ns() - 5 * 10**9
    os.utime(folder / "cone.obj", ns=(past, past))
    report = batch(folder)
    assert rendered(report) == SCENE and report["reasons"] == {"file read changed": 2}
    os.utime(folder / "ball.obj", ns=(past, past))
    report = batch(folder)
    assert rendered(report) == {n for n in JOB1 if n.startswith("ball")} | {"lit.png"}
    assert report["reasons"] == {"input changed": 5}


def test_a_method_option_renders_the_images_of_the_methods_that_take_it(folder):
    """fps_tolerance in [defaults]: the fast-phong image alone changes."""
    edit(folder, "resolution = [32, 24]", "resolution = [32, 24]\nfps_tolerance = 0.01")
    proc = run_cli("batch", "m.toml", "--dry-run", "--quiet", cwd=folder)
    assert proc.stdout == "out/scene-fast-phong.png: fps_tolerance changed\n"


def test_a_missing_or_truncated_output_renders_again(folder):
    (folder / "out" / "lit.png").unlink()
    small = folder / "out" / "small.png"
    small.write_bytes(small.read_bytes()[:40])
    report = batch(folder)
    assert rendered(report) == {"lit.png", "small.png"}
    assert report["reasons"] == {"output missing": 1, "output changed": 1}


def test_another_polyshade_version_renders_everything(folder, monkeypatch):
    monkeypatch.setattr(record, "__version__", "99.0")
    report = batch(folder)
    assert rendered(report) == EVERY and report["reasons"] == {"version changed": len(EVERY)}


@pytest.mark.parametrize("text", [b"{not json", b"", b"\xff\xfe", b"[]",
                                  b'{"format": 1, "outputs": [], "render": {}}',
                                  b"[" * 100000])
def test_a_corrupt_record_renders_everything_with_one_warning_line(folder, text):
    record_path(folder / "m.toml").write_bytes(text)
    proc = run_cli("batch", str(folder / "m.toml"), "--json")
    assert proc.returncode == 0
    warnings = [line for line in proc.stderr.splitlines() if "warning" in line]
    assert len(warnings) == 1 and "record of the last runs is unreadable" in warnings[0]
    report = json.loads(proc.stdout)
    assert rendered(report) == EVERY and report["reasons"] == {"record unreadable": len(EVERY)}
    assert batch(folder)["images"] == 0  # written anew


def test_malformed_entries_render_their_images_again(folder):
    path = record_path(folder / "m.toml")
    data = json.loads(path.read_text())
    entries = data["outputs"]
    entries[str(folder / "out" / "lit.png")] = ["junk"]
    entries[str(folder / "out" / "small.png")]["read"] = 3
    path.write_text(json.dumps(data))
    report = batch(folder)
    assert rendered(report) == {"lit.png", "small.png"}
    assert report["reasons"] == {"record unreadable": 2}


def test_dry_run_renders_and_writes_nothing_and_counts_the_reasons(folder):
    edit(folder, "resolution = [16, 12]", "resolution = [20, 12]")
    (folder / "out" / "lit.png").unlink()
    files = {p: p.stat().st_mtime_ns for p in folder.rglob("*")}
    proc = run_cli("batch", str(folder / "m.toml"), "--dry-run", "--json")
    assert proc.returncode == 0
    report = json.loads(proc.stdout)
    assert report["reasons"] == {"settings changed": 1, "output missing": 1}
    assert {(Path(r["output"]).name, r["reason"]) for r in report["would_render"]} == {
        ("small.png", "resolution changed"), ("lit.png", "output missing")}
    assert {p: p.stat().st_mtime_ns for p in folder.rglob("*")} == files


def test_force_renders_everything(folder):
    report = batch(folder, "--force")
    assert rendered(report) == EVERY and report["reasons"] == {"forced": len(EVERY)}


def test_a_file_modified_during_the_run_is_recorded_unknown(folder):
    """An input touched just before the run renders, and again next time: within the
    file system's timestamp granularity a later write might keep its mtime."""
    os.utime(folder / "box.mtl")
    assert batch(folder)["images"] == 5
    assert batch(folder)["images"] == 5
    past = time.time_ns() - 5 * 10**9
    os.utime(folder / "box.mtl", ns=(past, past))
    assert batch(folder)["reasons"] == {"file read changed": 5}  # the settled mtime
    assert batch(folder)["images"] == 0


def test_saves_of_two_runs_merge_and_lose_nothing(folder):
    """Two batches that began from one record each add their own images to it."""
    manifest = folder / "m.toml"
    path = record_path(manifest)
    data = json.loads(path.read_text())
    data["outputs"] = {}
    path.write_text(json.dumps(data))
    first, second = Record.of(manifest), Record.of(manifest)
    proc = run_cli("batch", str(manifest), "--dry-run", "--json", "--quiet")
    assert json.loads(proc.stdout)["reasons"] == {"new": len(EVERY)}
    plans = plans_of(manifest)
    for book in (first, second):
        book.decide(plans, False, record.ImageEncoding())
    outputs = [image.output for plan in plans for image in plan]
    for output in outputs[:5]:
        first.wrote(output, [])
    for output in outputs[5:]:
        second.wrote(output, [str(folder / "box.mtl")])
    assert first.save() is None and second.save() is None
    assert set(json.loads(path.read_text())["outputs"]) == set(outputs)


def plans_of(manifest: Path) -> list:
    """The jobs' plans of ``manifest``, as ``batch`` makes them."""
    from polyshade_cli.cli.batch import METHODS, plan_job
    from polyshade_cli.cli.guards import Limits
    from polyshade_cli.scene.manifest import read_manifest

    limits = Limits(10**9, 10**12, 10**12)
    root = Path(os.path.realpath(manifest.parent))
    return [plan_job(manifest, job, root, False, limits)[0]
            for job in read_manifest(manifest, METHODS)]


def test_two_batches_of_one_manifest_at_once_keep_the_record_whole(folder):
    """Two processes render the whole manifest at once (each saving under the lock): the
    record reads back whole, and a third run renders only outputs the other run replaced
    after one recorded its own (none, or some 'output changed')."""
    path = record_path(folder / "m.toml")
    path.unlink()
    command = [sys.executable, "-m", "polyshade_cli", "batch", str(folder / "m.toml"),
               "--quiet"]
    runs = [subprocess.Popen(command) for _ in range(2)]
    assert [run.wait(timeout=120) for run in runs] == [0, 0]
    assert set(json.loads(path.read_text())["outputs"]) == {
        str(folder / "out" / name) for name in EVERY}
    assert set(batch(folder)["reasons"]) <= {"output changed"}
    assert batch(folder)["images"] == 0
    assert not [p for p in folder.iterdir() if ".tmp" in p.name]
