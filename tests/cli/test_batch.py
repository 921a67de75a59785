"""``polyshade batch MANIFEST`` without a cluster: the manifest's jobs rendered as
``polyshade render`` renders them, up-to-date images skipped, manifest errors and paths
leading out of the manifest's folder refused before anything renders, a failing job
reported while the others go on."""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import OpenImageIO as oiio
import pytest
from conftest import REPO, write_obj
from inprocess import run_cli

from polyshade_cli import shapes
from polyshade_cli.cli.record import record_path

MANIFEST = """
[defaults]
resolution = [48, 36]

[[job]]
input = ["ball.obj", "box.obj"]
output = "out/{model}-{shading}-{view}.png"
shading = ["flat", "phong"]
turntable = 2

[[job]]
input = "box.obj"
output = "out/box.exr"
camera = { azimuth = 30, elevation = 20 }
light = [{ type = "directional", direction = [0.3, 0.8, 0.5] }]
"""


@pytest.fixture
def folder(tmp_path):
    """A folder with two meshes and the manifest ``m.toml``."""
    v, f, n = shapes.icosphere(2)
    write_obj(tmp_path / "ball.obj", v, f, n)
    v, f = shapes.cube()
    write_obj(tmp_path / "box.obj", v, f)
    (tmp_path / "m.toml").write_text(MANIFEST)
    past = time.time_ns() - 10**10  # not "modified during the run" (record.RACY_S)
    for path in tmp_path.iterdir():
        os.utime(path, ns=(past, past))
    return tmp_path


def batch(folder: Path, *args: str, manifest: str = "m.toml"):
    return run_cli("batch", str(folder / manifest), *args)


def test_the_images_are_the_bytes_of_polyshade_render(folder):
    """9 images: job 1's inputs x shadings x views, job 2's EXR; each file equals
    ``polyshade render`` of the same settings byte for byte."""
    proc = batch(folder, "--json", "--quiet")
    assert (proc.returncode, proc.stderr) == (0, "")
    report = json.loads(proc.stdout)
    assert report["images"] == 9 and report["skipped"] == 0 and report["failed"] == []
    assert len(report["renders"]) == 9
    for model in ("ball", "box"):
        out = folder / "ref" / "{shading}-{view}.png"
        proc = run_cli("render", str(folder / f"{model}.obj"), "-o", str(out), "--shading",
                       "flat,phong", "--turntable", "2", "--resolution", "48,36", "--quiet")
        assert proc.returncode == 0
        for shading in ("flat", "phong"):
            for view in (0, 1):
                made = (folder / "out" / f"{model}-{shading}-{view}.png").read_bytes()
                assert made == (folder / "ref" / f"{shading}-{view}.png").read_bytes()
    proc = run_cli("render", str(folder / "box.obj"), "-o", str(folder / "ref" / "box.exr"),
                   "--resolution", "48,36", "--camera-azimuth-angle", "30",
                   "--camera-elevation-angle", "20", "--light", "directional:0.3,0.8,0.5",
                   "--quiet")
    assert proc.returncode == 0
    assert (folder / "out" / "box.exr").read_bytes() == (folder / "ref" / "box.exr").read_bytes()


def test_a_second_run_renders_nothing_and_a_touched_mesh_only_its_images(folder):
    """A rerun renders nothing, a mesh touched (dated later) only its images; ``--force``
    renders all (tests/cli/test_record.py has every reason)."""
    assert batch(folder, "--quiet").returncode == 0
    second = json.loads(batch(folder, "--json", "--quiet").stdout)
    assert (second["images"], second["skipped"]) == (0, 9)
    ball = folder / "ball.obj"
    later = max(os.stat(p).st_mtime_ns for p in (folder / "out").iterdir()) + 10**9
    os.utime(ball, ns=(later, later))
    third = json.loads(batch(folder, "--json", "--quiet").stdout)
    assert sorted(Path(o).name for o in third["outputs"]) == [
        "ball-flat-0.png", "ball-flat-1.png", "ball-phong-0.png", "ball-phong-1.png"]
    assert third["skipped"] == 5
    forced = json.loads(batch(folder, "--json", "--quiet", "--force").stdout)
    assert (forced["images"], forced["skipped"]) == (9, 0)


@pytest.mark.parametrize("text, message", [
    ('[[job]]\ninput = "ball.obj"\noutput = "o/a.png"\nresolutoin = [8, 8]\n',
     "unknown key job[1].resolutoin (did you mean resolution?)"),
    ('[[job]]\ninput = "ball.obj"\noutput = "o/a.png"\nsamples = 99\n',
     "job[1].samples: expected an integer in [1, 16], got 99"),
    ('[[job]]\ninput = "nope.obj"\noutput = "o/a.png"\n', "job[1].input: 'nope.obj': no such"),
    ('[[job]]\ninput = "*.stl"\noutput = "o/a.png"\n', "job[1].input: '*.stl' matches no"),
    ('[[job]]\ninput = "ball.obj"\noutput = "o/a.png"\n[[job]]\ninput = "box.obj"\n'
     'output = "o/a.png"\n', "job[1] and job[2] would both write"),
    ('[[job]]\ninput = "ball.obj"\noutput = "o/{model}.png"\nshading = ["phong", "toon"]\n',
     'job[1].shading[2]: expected one of'),
    ('[[job]]\ninput = "ball.obj"\noutput = "o/a.png"\ncamera = { azimut = 3 }\n',
     "unknown key job[1].camera.azimut (did you mean azimuth?)"),
    ('[defaults]\ninput = "ball.obj"\n[[job]]\ninput = "ball.obj"\noutput = "o/a.png"\n',
     "unknown key [defaults] input"),
    ('[[job]]\ninput = "ball.obj"\n', "job[1].output: missing"),
    ('[defaults]\nresolution = [8, 8]\n', "no [[job]]"),
    ('[job]\ninput = "ball.obj"\noutput = "o/a.png"\n',
     "[job]: a job is an array table, written [[job]] (one for each job), not [job]"),
])
def test_manifest_errors_are_refused_before_anything_renders(folder, text, message):
    """Exit 2, one line naming the manifest, the job and the key; nothing written."""
    (folder / "e.toml").write_text(text)
    proc = batch(folder, manifest="e.toml")
    assert proc.returncode == 2 and proc.stderr.count("\n") == 1
    assert f"e.toml: {message}" in proc.stderr
    assert not (folder / "o").exists()


@pytest.mark.parametrize("key, path, message", [
    ("input", "ABSOLUTE", "is an absolute path"),
    ("input", "../elsewhere/ball.obj", "goes up out of"),
    ("input", "link.obj", "leads outside"),
    ("output", "../o/a.png", "goes up out of"),
])
def test_paths_leading_out_of_the_manifests_folder_are_refused(tmp_path, key, path, message):
    """An absolute path, a '..' or a symlink leading out of the manifest's folder is
    refused (exit 2, one line, nothing written) unless --allow-outside."""
    outside, inside = tmp_path / "elsewhere", tmp_path / "jobs"
    outside.mkdir()
    inside.mkdir()
    v, f = shapes.cube()
    write_obj(outside / "ball.obj", v, f)
    write_obj(inside / "ball.obj", v, f)
    (inside / "link.obj").symlink_to(outside / "ball.obj")
    path = str(outside / "ball.obj") if path == "ABSOLUTE" else path
    paths = {"input": "ball.obj", "output": "o/a.png", key: path}
    (inside / "m.toml").write_text(f'[[job]]\ninput = {json.dumps(paths["input"])}\n'
                                   f'output = {json.dumps(paths["output"])}\n'
                                   'resolution = [8, 8]\n')
    proc = batch(inside)
    assert proc.returncode == 2 and proc.stderr.count("\n") == 1
    assert f"job[1].{key}" in proc.stderr and message in proc.stderr
    assert not (inside / "o").exists() and not (tmp_path / "o").exists()
    assert batch(inside, "--allow-outside", "--quiet").returncode == 0


def test_a_root_lets_paths_go_up_inside_it(folder):
    """With --root the folder above, '../' paths inside the root are accepted."""
    jobs = folder / "jobs"
    jobs.mkdir()
    (jobs / "m.toml").write_text('[[job]]\ninput = "../ball.obj"\noutput = "../o/a.png"\n'
                                 'resolution = [8, 8]\n')
    assert batch(jobs, "--quiet").returncode == 2
    assert batch(jobs, "--quiet", "--root", str(folder)).returncode == 0
    assert (folder / "o" / "a.png").exists()


def test_a_failing_job_is_reported_and_the_others_go_on(folder):
    """A mesh found broken when its job loads it: one error line naming the manifest and the
    job, the other jobs' images written, exit 1."""
    (folder / "broken.obj").write_text("v 0 0 0\nv 1 0 0\nf 1 2 9\n")
    (folder / "f.toml").write_text('[defaults]\nresolution = [8, 8]\n'
                                   '[[job]]\ninput = "broken.obj"\noutput = "o/b.png"\n'
                                   '[[job]]\ninput = "ball.obj"\noutput = "o/a.png"\n')
    proc = batch(folder, "--json", manifest="f.toml")
    assert proc.returncode == 1
    errors = [line for line in proc.stderr.splitlines() if "error" in line]
    assert len(errors) == 1 and "f.toml: job[1]: " in errors[0]
    report = json.loads(proc.stdout)
    assert len(report["failed"]) == 1 and [Path(o).name for o in report["outputs"]] == ["a.png"]
    assert (folder / "o" / "a.png").exists() and not (folder / "o" / "b.png").exists()
    assert proc.stderr.splitlines()[-1] == "polyshade: 1 failed, 1 image written"


def test_outputs_are_shown_as_the_manifest_was_given(folder):
    """Given ``sub/m.toml`` from the folder above, the wrote lines name ``sub/o/...``, as
    ``render`` names its outputs as given; given absolute, they are absolute."""
    sub = folder / "sub"
    sub.mkdir()
    shutil.copy(folder / "box.obj", sub / "box.obj")
    (sub / "m.toml").write_text('[[job]]\ninput = "box.obj"\noutput = "o/b.png"\n'
                                'resolution = [8, 8]\n')
    for path in sub.iterdir():  # not "modified during the run" (record.RACY_S)
        os.utime(path, ns=(time.time_ns() - 10**10,) * 2)
    relative = run_cli("batch", "sub/m.toml", cwd=folder)
    assert relative.stderr.startswith("wrote sub/o/b.png (8x8, ")
    absolute = run_cli("batch", str(sub / "m.toml"), "--force", cwd=folder)
    assert absolute.stderr.startswith(f"wrote {sub / 'o' / 'b.png'} (8x8, ")
    again = run_cli("batch", "sub/m.toml", cwd=folder)
    assert again.stderr == "polyshade: 1 image up to date\n"


def test_the_bundled_example_manifest_renders(tmp_path):
    """scenes/batch.toml, in a copy of scenes/ without what a user's runs made there (its
    images, the record): every image, then nothing left to do; the repository unchanged."""
    before = sorted(p.relative_to(REPO) for p in (REPO / "scenes").rglob("*"))
    scenes = shutil.copytree(REPO / "scenes", tmp_path / "scenes",
                             ignore=shutil.ignore_patterns("out", ".*.polyshade-record.*"))
    for path in scenes.rglob("*"):  # a checkout's fresh mtimes would be recorded unknown
        os.utime(path, ns=(time.time_ns() - 10**10,) * 2)
    report = json.loads(run_cli("batch", str(scenes / "batch.toml"), "--json",
                                "--quiet").stdout)
    assert report["images"] == 13 and report["failed"] == []
    views = [oiio.ImageBuf(str(scenes / "out" / "batch" / f"still-life-phong-{k}.png"))
             .get_pixels(oiio.UINT8).astype(int) for k in range(3)]
    for a, b in ((0, 1), (1, 2), (0, 2)):  # the turntable's views differ
        assert (np.abs(views[a] - views[b]).max(axis=2) > 16).mean() > 0.05
    again = json.loads(run_cli("batch", str(scenes / "batch.toml"), "--json",
                               "--quiet").stdout)
    assert (again["images"], again["skipped"]) == (0, 13)
    assert sorted(p.relative_to(REPO) for p in (REPO / "scenes").rglob("*")) == before


@pytest.mark.slow
def test_a_local_cluster_of_two_workers_writes_the_same_bytes(folder):
    """--workers 2: a LocalCluster of two worker processes renders the manifest; every file
    equals the cluster-free run's byte for byte; each record names its worker."""
    proc = batch(folder, "--workers", "2", "--json", "--quiet")
    assert (proc.returncode, proc.stderr) == (0, "")
    report = json.loads(proc.stdout)
    assert report["images"] == 9 and all(r["worker"].startswith("tcp://")
                                          for r in report["renders"])
    made = {p.name: p.read_bytes() for p in (folder / "out").iterdir()}
    shutil.rmtree(folder / "out")
    assert batch(folder, "--quiet").returncode == 0
    assert {p.name: p.read_bytes() for p in (folder / "out").iterdir()} == made


def test_a_failing_task_on_a_worker_is_one_line_and_exit_1(folder):
    """A mesh found broken on a worker: one error line naming the manifest, the job and the
    view (no worker log), the other images written."""
    (folder / "broken.obj").write_text("v 0 0 0\nv 1 0 0\nf 1 2 9\n")
    (folder / "f.toml").write_text('[defaults]\nresolution = [8, 8]\n'
                                   '[[job]]\ninput = "broken.obj"\noutput = "o/b.png"\n'
                                   '[[job]]\ninput = "ball.obj"\noutput = "o/a.png"\n')
    proc = batch(folder, "--workers", "2", manifest="f.toml")
    assert proc.returncode == 1
    errors = [line for line in proc.stderr.splitlines() if "error" in line.lower()]
    assert len(errors) == 1 and "f.toml: job[1], view 0: " in errors[0]
    assert (folder / "o" / "a.png").exists() and not (folder / "o" / "b.png").exists()


def test_cluster_options_exclude_each_other(folder):
    proc = batch(folder, "--workers", "2", "--scheduler", "tcp://127.0.0.1:1")
    assert proc.returncode == 2 and proc.stderr.count("\n") == 1
    assert "--workers: cannot be combined with --scheduler" in proc.stderr
    assert not (folder / "out").exists()


def start_two_worker_batch(folder: Path) -> subprocess.Popen:
    """A CLI process batch-rendering ``folder/k.toml`` (8 images at 640 x 640 with 4 x 4
    samples, slow enough to be caught in the middle) on 2 local workers."""
    (folder / "k.toml").write_text('[defaults]\nresolution = [640, 640]\nsamples = 4\n'
                                   '[[job]]\ninput = ["ball.obj", "box.obj"]\n'
                                   'output = "k/{model}-{view}.png"\nturntable = 4\n')
    return subprocess.Popen([sys.executable, "-m", "polyshade_cli", "batch",
                             str(folder / "k.toml"), "--workers", "2", "--quiet"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


@pytest.mark.slow
def test_a_worker_killed_in_a_task_loses_nothing(folder):
    """A worker process killed (SIGKILL) while the batch runs: Dask runs its task again,
    every image is written, none partial, and the files equal a cluster-free run's."""
    batch_process = start_two_worker_batch(folder)
    deadline = time.monotonic() + 60
    killed = None
    while killed is None and time.monotonic() < deadline and batch_process.poll() is None:
        listing = subprocess.run(["ps", "-ww", "-o", "pid=,args=", "--ppid",
                                  str(batch_process.pid)],
                                 capture_output=True, text=True).stdout.splitlines()
        workers = [int(line.split()[0]) for line in listing if "spawn_main" in line]
        # once the first image is written, the other tasks are in flight
        if len(workers) >= 2 and (folder / "k").is_dir() and any((folder / "k").iterdir()):
            killed = workers[0]  # a worker process (not multiprocessing's resource tracker)
            os.kill(killed, signal.SIGKILL)
        time.sleep(0.05)
    out, err = batch_process.communicate(timeout=120)
    assert killed is not None, "the batch ended before a worker could be killed"
    assert batch_process.returncode == 0, err
    made = {p.name: p.read_bytes() for p in (folder / "k").iterdir()}
    expected = sorted(f"{model}-{view}.png" for model in ("ball", "box") for view in range(4))
    assert sorted(made) == expected  # and no hidden temporary of the killed worker
    shutil.rmtree(folder / "k")
    assert batch(folder, "--quiet", manifest="k.toml").returncode == 0
    assert {p.name: p.read_bytes() for p in (folder / "k").iterdir()} == made


@pytest.mark.slow
def test_a_terminated_batch_keeps_its_finished_images_and_a_rerun_finishes(folder):
    """SIGTERM to the client while the workers render: exit 143 with one line, the finished
    images kept, no partial or hidden file, no worker left, the record of those reported
    to the client whole; the same command again renders the rest (an image whose report
    had not reached the client too: the record knows only what it was told)."""
    process = start_two_worker_batch(folder)
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and process.poll() is None:
        if (folder / "k").is_dir() and any((folder / "k").iterdir()):
            process.send_signal(signal.SIGTERM)
            break
        time.sleep(0.05)
    _, err = process.communicate(timeout=120)
    assert process.returncode == 143 and err.splitlines() == ["polyshade: terminated"]
    kept = sorted(p.name for p in (folder / "k").iterdir())
    assert kept and all(not name.startswith(".") for name in kept) and len(kept) < 8
    path = record_path(folder / "k.toml")
    recorded = ({Path(o).name for o in json.loads(path.read_text())["outputs"]}
                if path.exists() else set())
    assert recorded <= set(kept)
    again = json.loads(batch(folder, "--workers", "2", "--json", "--quiet",
                             manifest="k.toml").stdout)
    assert again["skipped"] == len(recorded) and again["images"] == 8 - len(recorded)
    assert len(list((folder / "k").iterdir())) == 8


def test_a_scene_files_meshes_and_aliased_outputs_are_checked_too(folder):
    """A scene-file input whose mesh lies outside the manifest's folder is refused; two jobs
    writing one file through a symlinked folder are refused; planning problems name the
    manifest and the job."""
    outside = folder.parent / f"{folder.name}-outside"
    outside.mkdir()
    (outside / "ball.obj").write_bytes((folder / "ball.obj").read_bytes())
    (folder / "s.toml").write_text(f'[[object]]\nmesh = "{(outside / "ball.obj").as_posix()}"\n')
    (folder / "e.toml").write_text('[[job]]\ninput = "s.toml"\noutput = "o/a.png"\n')
    proc = batch(folder, manifest="e.toml")
    assert proc.returncode == 2 and proc.stderr.count("\n") == 1
    assert "e.toml: job[1]: " in proc.stderr and "lies outside" in proc.stderr
    (folder / "o").mkdir()
    (folder / "alias").symlink_to(folder / "o")
    (folder / "e.toml").write_text('[[job]]\ninput = "ball.obj"\noutput = "o/a.png"\n'
                                   '[[job]]\ninput = "box.obj"\noutput = "alias/a.png"\n')
    proc = batch(folder, manifest="e.toml")
    assert proc.returncode == 2 and "job[1] and job[2] would both write" in proc.stderr
    (folder / "e.toml").write_text('[[job]]\ninput = "ball.obj"\noutput = "o/{nope}.png"\n')
    proc = batch(folder, manifest="e.toml")
    assert proc.returncode == 2 and "e.toml: job[1]: " in proc.stderr
    assert list((folder / "o").iterdir()) == []


def test_a_scene_of_many_meshes_renders_on_a_worker(folder):
    """A scene of five objects (more than a worker caches) renders on a cluster as in one
    process."""
    objects = "".join(f'[[object]]\nmesh = "{"ball" if k % 2 else "box"}.obj"\n'
                      f"translate = [{2 * k}, 0, 0]\n" for k in range(5))
    (folder / "five.toml").write_text(objects)
    (folder / "f.toml").write_text('[[job]]\ninput = "five.toml"\noutput = "o/five.png"\n'
                                   'resolution = [32, 24]\n')
    assert batch(folder, "--workers", "1", "--quiet", manifest="f.toml").returncode == 0
    made = (folder / "o" / "five.png").read_bytes()
    assert batch(folder, "--force", "--quiet", manifest="f.toml").returncode == 0
    assert (folder / "o" / "five.png").read_bytes() == made


@pytest.mark.parametrize("option", [["--scheduler-file", "missing.json"],
                                    ["--scheduler", "notaurl"]])
def test_an_unreachable_cluster_is_one_line_and_writes_nothing(folder, option):
    proc = batch(folder, *option)
    assert proc.returncode == 2 and proc.stderr.count("\n") == 1
    assert not (folder / "out").exists()


def test_the_batch_progress_bar_counts_failures_skips_and_rate():
    from polyshade_cli.cli.progress import bar_line

    line = bar_line(6, 12, 3.0, (1, 4))
    assert line == ("polyshade [############............] 6/12 images  1 failed  4 skipped  "
                    "2.0/s  3.0 s  ~3.0 s left")


@pytest.mark.parametrize("workers", [[], pytest.param(["--workers", "1"],
                                                       marks=pytest.mark.slow)])
def test_an_mtl_library_outside_the_root_fails_its_input(folder, workers):
    """An OBJ whose ``mtllib`` leads out of the manifest's folder: its input fails with one
    line when it is loaded (exit 1), nothing of it written; --allow-outside allows it."""
    outside = folder.parent / f"{folder.name}-mtl"
    outside.mkdir()
    (outside / "m.mtl").write_text("newmtl red\nKd 1 0 0\n")
    (folder / "red.obj").write_text(f"mtllib {(outside / 'm.mtl').as_posix()}\nusemtl red\n"
                                    + (folder / "box.obj").read_text())
    (folder / "r.toml").write_text('[[job]]\ninput = ["red.obj", "ball.obj"]\n'
                                   'output = "o/{model}.png"\nresolution = [16, 16]\n')
    proc = batch(folder, *workers, manifest="r.toml")
    assert proc.returncode == 1 and "outside" in proc.stderr
    assert sorted(p.name for p in (folder / "o").iterdir()) == ["ball.png"]
    assert batch(folder, *workers, "--allow-outside", "--quiet",
                 manifest="r.toml").returncode == 0
    assert (folder / "o" / "red.png").exists()


@pytest.mark.parametrize("job, label, shown", [
    ('input = "ball.obj"\noutput = "o\\u0000.png"', "job[1].output", r"'o\x00.png'"),
    ('input = "ball\\u0000.obj"\noutput = "o.png"', "job[1].input", r"'ball\x00.obj'"),
    ('input = ["box.obj", "b\\u0000.obj"]\noutput = "o/{model}.png"', "job[1].input[2]",
     r"'b\x00.obj'"),
    ('input = "*\\u0000.obj"\noutput = "o.png"', "job[1].input", r"'*\x00.obj'"),
    ('input = "ball.obj"\noutput = "o/\\u001b[31m.png"', "job[1].output", r"'o/\x1b[31m.png'"),
    ('input = "ball.obj"\noutput = "o/a\\u0085.png"', "job[1].output", r"'o/a\x85.png'"),
    ('input = "ball.obj"\noutput = "o/{view}.png"\nview = "a\\u0000b"', "job[1].view",
     r"'a\x00b'"),
    ('input = "ball.obj"\noutput = "o/{view}.png"\nview = ["front", "a b"]',
     "job[1].view[2]", "'a b'"),
    ('input = "ball.obj"\noutput = "o/{view}.png"\nview = ".hidden"', "job[1].view",
     "'.hidden'"),
])
def test_control_characters_and_bad_view_names_are_one_line(folder, job, label, shown):
    """A NUL (which no system call takes) or another control character in a path, a list
    item or a glob, and a view name ``--view`` would refuse: one line naming the key, the
    string shown escaped, exit 2, nothing written."""
    (folder / "n.toml").write_text(f"[[job]]\n{job}\n")
    proc = batch(folder, manifest="n.toml")
    assert proc.returncode == 2 and proc.stdout == ""
    assert proc.stderr.splitlines() == [proc.stderr.rstrip("\n")]
    assert f"n.toml: {label}: " in proc.stderr and shown in proc.stderr
    assert proc.stderr.rstrip("\n").isprintable()
    assert not (folder / "o").exists()


@pytest.mark.parametrize("name", ["a\nb", "a\x7fb", "a\x1b[31mb", "a\x85b"])
def test_a_glob_matching_a_control_character_is_refused_before_anything_renders(folder,
                                                                                name):
    """A glob whose match holds a control character (which the ``{model}`` of an output
    would carry): one line naming the job, the match shown escaped, exit 2, nothing
    written; the other matches are not rendered either."""
    (folder / "g").mkdir()
    shutil.copy(folder / "box.obj", folder / "g" / f"{name}.obj")
    shutil.copy(folder / "box.obj", folder / "g" / "plain.obj")
    (folder / "n.toml").write_text('[[job]]\ninput = "g/*.obj"\noutput = "o/{model}.png"\n'
                                   'resolution = [16, 16]\n')
    proc = batch(folder, manifest="n.toml")
    assert proc.returncode == 2 and proc.stdout == ""
    assert proc.stderr.splitlines() == [proc.stderr.rstrip("\n")]
    assert "n.toml: job[1].input: 'g/*.obj' matches " in proc.stderr
    assert repr(str(folder / "g" / f"{name}.obj")) in proc.stderr
    assert proc.stderr.rstrip("\n").isprintable() and not (folder / "o").exists()


def test_a_scene_s_mesh_holding_a_control_character_is_refused_in_a_batch(folder):
    """A job's scene file naming ``m\\u0001.obj`` (which exists): one line naming the
    manifest, the job, the scene and the mesh shown escaped, exit 2, nothing written."""
    shutil.copy(folder / "box.obj", folder / "m\x01.obj")
    (folder / "s.toml").write_text('[[object]]\nmesh = "m\\u0001.obj"\n')
    (folder / "n.toml").write_text('[[job]]\ninput = "s.toml"\noutput = "o/s.png"\n'
                                   'resolution = [16, 16]\n')
    proc = batch(folder, manifest="n.toml")
    mesh = str(folder / "m\x01.obj")
    assert proc.returncode == 2 and proc.stdout == ""
    assert proc.stderr.splitlines() == [
        f"polyshade: error: {folder / 'n.toml'}: job[1]: {folder / 's.toml'}: its mesh "
        f"{mesh!r}: a control character (U+0001) in a path"]
    assert not (folder / "o").exists()


def test_a_manifest_given_through_a_symlinked_folder_and_dotdot_reads_its_own_folder(
        folder):
    """``polyshade batch link/../m.toml``, ``link`` a symlink to a folder below the
    manifest's: its inputs and outputs lie beside the file the kernel opened (``..`` of
    the symlink's target), not beside the text ``link/..`` leads to."""
    (folder / "deep" / "sub").mkdir(parents=True)
    (folder / "deep" / "m.toml").write_text('[[job]]\ninput = "box.obj"\n'
                                            'output = "o/box.png"\nresolution = [8, 8]\n')
    shutil.copy(folder / "box.obj", folder / "deep" / "box.obj")
    (folder / "link").symlink_to(folder / "deep" / "sub")
    proc = run_cli("batch", "link/../m.toml", "--quiet", cwd=folder)
    assert proc.returncode == 0, proc.stderr
    assert (folder / "deep" / "o" / "box.png").is_file() and not (folder / "o").exists()


def test_a_glob_leaves_folders_out_and_refuses_a_pattern_of_folders_only(folder):
    """``sub/**`` renders the meshes below ``sub`` (the folders it also matches are not
    inputs); a pattern that matches folders only is refused before anything renders."""
    (folder / "sub" / "deeper" / "empty").mkdir(parents=True)
    shutil.copy(folder / "ball.obj", folder / "sub" / "deeper" / "b.obj")
    shutil.copy(folder / "box.obj", folder / "sub" / "c.obj")
    (folder / "g.toml").write_text('[[job]]\ninput = "sub/**"\noutput = "o/{model}.png"\n'
                                   'resolution = [16, 16]\n')
    proc = batch(folder, "--json", "--quiet", manifest="g.toml")
    assert proc.returncode == 0, proc.stderr
    assert sorted(p.name for p in (folder / "o").iterdir()) == ["b.png", "c.png"]
    (folder / "g.toml").write_text('[[job]]\ninput = "sub/*/"\noutput = "p/{model}.png"\n')
    proc = batch(folder, manifest="g.toml")
    assert proc.returncode == 2 and proc.stderr.count("\n") == 1
    assert "job[1].input: 'sub/*/' matches no file, only 1 folder" in proc.stderr
    assert not (folder / "p").exists()


def test_a_texture_outside_the_root_is_not_a_file_the_render_reads(folder):
    """An MTL inside the root whose ``map_Kd`` names a file outside it: textures are never
    read (only found to exist), so the job renders; the library itself outside still
    fails (``test_an_mtl_library_outside_the_root_fails_its_input``)."""
    outside = folder.parent / f"{folder.name}-texture"
    outside.mkdir()
    (outside / "t.png").write_bytes(b"not read")
    (folder / "m.mtl").write_text(f"newmtl red\nKd 1 0 0\nmap_Kd {outside / 't.png'}\n")
    (folder / "red.obj").write_text("mtllib m.mtl\nusemtl red\n"
                                    + (folder / "box.obj").read_text())
    (folder / "t.toml").write_text('[[job]]\ninput = "red.obj"\noutput = "o/red.png"\n'
                                   'resolution = [16, 16]\n')
    proc = batch(folder, "--quiet", manifest="t.toml")
    assert proc.returncode == 0, proc.stderr
    assert (folder / "o" / "red.png").is_file()


@pytest.mark.parametrize("where", ["job", "defaults"])
def test_a_tolerance_that_no_method_of_the_job_takes_is_refused(folder, where):
    """``tolerance`` (a job's own, or from [defaults] with no job of a method that takes
    it) on a job of Phong alone is refused at planning as ``render --tolerance`` is: one
    line naming the manifest, the job or [defaults] and the key, nothing written; with auto
    it renders. Other such settings are warnings."""
    table = {"job": "[[job]]\n", "defaults": "[defaults]\ntolerance = 2\n[[job]]\n"}[where]
    own = "tolerance = 2\n" if where == "job" else ""
    (folder / "t.toml").write_text(f'{table}input = "ball.obj"\noutput = "o/a.png"\n'
                                   f'resolution = [8, 8]\nshading = "phong"\n{own}')
    proc = batch(folder, manifest="t.toml")
    assert proc.returncode == 2 and proc.stderr.count("\n") == 1
    named = {"job": "job[1]:", "defaults": "[defaults]"}[where]
    assert f"t.toml: {named} tolerance: applies to " in proc.stderr
    assert not (folder / "o").exists()
    (folder / "t.toml").write_text((folder / "t.toml").read_text().replace('"phong"', '"auto"'))
    assert batch(folder, "--quiet", manifest="t.toml").returncode == 0
    (folder / "w.toml").write_text('[[job]]\ninput = "ball.obj"\noutput = "o/b.png"\n'
                                   'resolution = [8, 8]\nfps_eval = "direct"\n')
    proc = batch(folder, "--json", manifest="w.toml")
    warning = (f"{folder / 'w.toml'}: job[1]: fps_eval: ignored, it applies to shading "
               "fast-phong only")
    assert proc.returncode == 0 and f"polyshade: warning: {warning}" in proc.stderr
    assert json.loads(proc.stdout)["warnings"] == [warning]


def test_a_default_tolerance_applies_to_the_jobs_whose_methods_take_it(folder):
    """``[defaults] tolerance`` with one auto job and one Phong job: both render, the
    Phong job without a word (defaults apply where they apply); a job's own tolerance with
    Phong is still refused."""
    jobs = ('[defaults]\ntolerance = 2\nresolution = [8, 8]\n'
            '[[job]]\ninput = "ball.obj"\noutput = "o/auto.png"\nshading = "auto"\n'
            '[[job]]\ninput = "ball.obj"\noutput = "o/phong.png"\nshading = "phong"\n')
    (folder / "d.toml").write_text(jobs)
    proc = batch(folder, "--json", manifest="d.toml")
    assert proc.returncode == 0 and "warning" not in proc.stderr, proc.stderr
    assert json.loads(proc.stdout)["warnings"] == []
    assert sorted(p.name for p in (folder / "o").iterdir()) == ["auto.png", "phong.png"]
    (folder / "d.toml").write_text(jobs + "tolerance = 2\n")
    proc = batch(folder, manifest="d.toml")
    assert proc.returncode == 2 and "d.toml: job[2]: tolerance: applies to " in proc.stderr


@pytest.mark.parametrize("order", [("a.png", "a.png/b.png"), ("a.png/b.png", "a.png")])
def test_a_file_that_another_job_needs_as_a_folder_is_refused_at_planning(folder, order):
    """``new/a.png`` of one job and ``new/a.png/b.png`` of another: one line at planning
    (exit 2) naming both files and both jobs, nothing made."""
    (folder / "c.toml").write_text("".join(f'[[job]]\ninput = "ball.obj"\noutput = "new/{o}"\n'
                                           'resolution = [8, 8]\n' for o in order))
    proc = batch(folder, manifest="c.toml")
    assert proc.returncode == 2 and proc.stderr.count("\n") == 1
    upper, lower = (1, 2) if order[0] == "a.png" else (2, 1)
    assert (f"{folder / 'new' / 'a.png'} of job[{upper}] would be both a file and the "
            f"folder of {folder / 'new' / 'a.png' / 'b.png'} of job[{lower}]") in proc.stderr
    assert not (folder / "new").exists()


def test_max_pixels_and_max_samples_bound_a_batch_and_lift_it(folder):
    """A job over the default --max-samples is refused at planning, naming the option
    that lifts it, which batch takes as render does."""
    (folder / "s.toml").write_text('[[job]]\ninput = "ball.obj"\noutput = "o/a.png"\n'
                                   'resolution = [64, 64]\nsamples = 4\n')
    proc = batch(folder, "--max-samples", "65535", manifest="s.toml")
    assert proc.returncode == 2 and "s.toml: job[1]: " in proc.stderr
    assert "more than --max-samples 65,535" in proc.stderr and not (folder / "o").exists()
    proc = batch(folder, "--max-pixels", "4095", manifest="s.toml")
    assert proc.returncode == 2 and "more than --max-pixels 4,095" in proc.stderr
    assert batch(folder, "--max-samples", "65536", "--quiet", manifest="s.toml"
                 ).returncode == 0


def planning_seconds(folder: Path, name: str, manifest: str) -> float:
    """The least wall time of three ``batch`` runs of ``manifest`` (which ends in a
    collision: refused once planned, nothing rendered)."""
    (folder / name).write_text(manifest)
    times = []
    for _ in range(3):
        start = time.perf_counter()
        proc = batch(folder, manifest=name)
        times.append(time.perf_counter() - start)
        assert proc.returncode == 2 and "would both write" in proc.stderr
    return min(times)


@pytest.mark.parametrize("shape", ["views", "jobs"])
def test_planning_time_grows_linearly_with_the_images(folder, shape):
    """Ten times the images (4 inputs x 4 shadings x views, or one-image jobs) take about
    ten times as long to plan, not a hundred (a realpath or a scan of the plan per image):
    the ratio is checked against 30, far from both. A collision at the end stops each run
    once it is planned."""
    for k in range(4):
        shutil.copy(folder / "ball.obj", folder / f"m{k}.obj")

    def manifest(n: int) -> str:
        if shape == "views":
            return ('[[job]]\ninput = "m*.obj"\noutput = "o/{model}-{shading}-{view}.png"\n'
                    'shading = ["flat", "gouraud", "phong", "fast-phong"]\n'
                    f'turntable = {n // 16}\n[[job]]\ninput = "m0.obj"\n'
                    f'output = "o/m3-fast-phong-{n // 16 - 1}.png"\n')
        return "".join(f'[[job]]\ninput = "m{k % 4}.obj"\noutput = "o/{k}.png"\n'
                       for k in [*range(n // 10), n // 10 - 1])

    small = planning_seconds(folder, "small.toml", manifest(2000))
    large = planning_seconds(folder, "large.toml", manifest(20000))
    assert large < 30 * small, (small, large)


def test_planning_resolves_and_stats_each_folder_not_each_image(folder, monkeypatch):
    """Planning 4 inputs x 4 shadings x 125 views (2,000 images in one folder, refused by a
    collision at the end) calls realpath and stat a few times per input and folder: not
    per image (a realpath costs 0.3 ms, which made 360,000 images take 109 s)."""
    for k in range(4):
        shutil.copy(folder / "ball.obj", folder / f"m{k}.obj")
    (folder / "v.toml").write_text(
        '[[job]]\ninput = "m*.obj"\noutput = "o/{model}-{shading}-{view}.png"\n'
        'shading = ["flat", "gouraud", "phong", "fast-phong"]\nturntable = 125\n'
        '[[job]]\ninput = "m0.obj"\noutput = "o/m3-fast-phong-124.png"\n')
    calls = {"realpath": 0, "stat": 0}

    def counted(name, function):
        def call(*args, **kwargs):
            calls[name] += 1
            return function(*args, **kwargs)
        return call

    monkeypatch.setattr(os.path, "realpath", counted("realpath", os.path.realpath))
    monkeypatch.setattr(os, "stat", counted("stat", os.stat))
    proc = batch(folder, manifest="v.toml")
    assert proc.returncode == 2 and "would both write" in proc.stderr
    assert calls["realpath"] < 100 and calls["stat"] < 100, calls
