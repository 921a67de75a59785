"""Batches: every input x shading x view in one run, each image byte-identical to the same
image rendered alone; output templates refused before anything is loaded; depfiles that a
real ``make`` uses; the background writer; the progress bar."""

from __future__ import annotations

import json
import os
import pty
import shutil
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import OpenImageIO as oiio
import pytest
import trimesh
from conftest import REPO, write_obj
from inprocess import run_cli

from polyshade_cli import shapes
from polyshade_cli.cli.depfile import depfile_text, make_escaped
from polyshade_cli.cli.plan import parse_template
from polyshade_cli.cli.progress import bar_line
from polyshade_cli.errors import InputError
from polyshade_cli.io.writer import BackgroundWriter
from polyshade_cli.shading import METHODS

SMALL = ("--resolution", "40,30")


@pytest.fixture(scope="module")
def meshes(tmp_path_factory) -> tuple[Path, Path]:
    folder = tmp_path_factory.mktemp("meshes")
    v, f, _ = shapes.icosphere(2)
    cv, cf = shapes.cube()
    return write_obj(folder / "ball.obj", v, f), write_obj(folder / "box.obj", cv, cf)


def single(mesh: Path, out: Path, *args: str) -> bytes:
    """The bytes of one image rendered alone."""
    proc = run_cli("render", str(mesh), "-o", str(out), *SMALL, "--quiet", *args)
    assert proc.returncode == 0, proc.stderr
    return out.read_bytes()


def nothing_written(folder: Path, before: set[str]) -> bool:
    return {p.name for p in folder.iterdir()} == before


# --- the batch and its images ------------------------------------------------------------------


def test_a_batch_is_byte_identical_to_single_renders_and_its_json_matches(tmp_path, meshes):
    """2 meshes x every shading x 3 turntable views: one file each, the bytes of its single
    render at the view's azimuth; one JSON record per image, with the totals."""
    proc = run_cli("render", *map(str, meshes), "-o",
                   str(tmp_path / "out" / "{model}-{shading}-{view}.png"), "--shading", "all",
                   "--turntable", "3", "--camera-azimuth-angle", "10", *SMALL, "--json",
                   "--quiet")
    assert (proc.returncode, proc.stderr) == (0, "")
    report = json.loads(proc.stdout)
    records = report["renders"]
    images = 2 * len(METHODS) * 3
    assert report["images"] == len(records) == images
    assert len(list((tmp_path / "out").iterdir())) == images
    methods = list(METHODS)
    expected = [(m.stem, s, k) for m in meshes for k in range(3) for s in methods]
    assert [(Path(r["input"]).stem, r["shading"], r["view"]) for r in records] == expected
    for stage in ("load", "prepare", "raster", "shade", "write"):
        assert report["timings_s"][stage] == pytest.approx(
            sum(r["timings_s"][stage] for r in records), abs=1e-5)
    assert report["wall_s"] > 0
    singles = tmp_path / "single"
    singles.mkdir()
    for r in records:
        out = Path(r["output"])
        assert out.name == f"{Path(r['input']).stem}-{r['shading']}-{r['view']}.png"
        azimuth = 10 + 360.0 * r["view"] / 3
        alone = single(Path(r["input"]), singles / out.name, "--shading", r["shading"],
                       "--camera-azimuth-angle", repr(azimuth))
        assert out.read_bytes() == alone, out.name
        assert r["triangles"]["input"] > 0 and r["width"] == 40


def test_every_view_of_a_floors_turntable_sees_it_from_above(tmp_path):
    """A flat scene that the default camera would see edge-on is seen from 45 degrees
    above it; a turntable (an azimuth) turns that view, so no view is edge-on."""
    v, f = shapes.ground(4.0, 4)
    floor = write_obj(tmp_path / "floor.obj", v, f)
    proc = run_cli("render", str(floor), "-o", str(tmp_path / "{view}.png"), "--turntable",
                   "4", *SMALL, "--json", "--quiet")
    records = json.loads(proc.stdout)["renders"]
    for r in records:
        camera = r["camera"]
        sight = np.subtract(camera["focal_point"], camera["position"])
        assert sight[1] / np.linalg.norm(sight) == pytest.approx(-np.sqrt(0.5))
        assert r["triangles"]["rasterized"] == r["triangles"]["input"]


def test_views_of_one_rasterization_share_it_and_their_shading_differs(tmp_path, meshes):
    proc = run_cli("render", str(meshes[0]), "-o", str(tmp_path / "{shading}.exr"),
                   "--shading", "flat,phong", *SMALL, "--json", "--quiet")
    records = json.loads(proc.stdout)["renders"]
    assert records[0]["timings_s"]["raster"] > 0 and records[1]["timings_s"]["raster"] == 0
    assert records[1]["timings_s"]["load"] == records[1]["timings_s"]["prepare"] == 0
    images = [oiio.ImageBuf(str(tmp_path / f"{s}.exr")).get_pixels(oiio.FLOAT)
              for s in ("flat", "phong")]
    assert np.array_equal(images[0][..., 4], images[1][..., 4])  # one depth buffer
    assert not np.array_equal(images[0][..., :3], images[1][..., :3])


def test_shading_lists_add_up_without_repeats_and_all_is_every_method(tmp_path, meshes):
    proc = run_cli("render", str(meshes[1]), "-o", str(tmp_path / "{shading}.png"),
                   "--shading", "Phong,flat", "--shading", "flat", "--shading", "gouraud",
                   *SMALL, "--json", "--quiet")
    assert proc.returncode == 0, proc.stderr
    assert [r["shading"] for r in json.loads(proc.stdout)["renders"]] == [
        "phong", "flat", "gouraud"]
    proc = run_cli("render", str(meshes[1]), "-o", str(tmp_path / "x.png"), "--shading",
                   "flat,nope", *SMALL)
    assert proc.returncode == 2 and "'nope' is not one of" in proc.stderr


def test_named_views_from_the_scene_file_render_as_their_cameras_alone(tmp_path, meshes):
    scene = tmp_path / "s.toml"
    scene.write_text(f"""
[render]
resolution = [40, 30]
[camera]
elevation = 15
[[view]]
name = "front"
[[view]]
name = "side"
azimuth = 90
[[view]]
name = "top_1"
elevation = 80
[[object]]
mesh = "{meshes[1]}"
""")
    out = tmp_path / "out"
    proc = run_cli("render", str(scene), "-o", str(out / "{view}.png"), "--quiet")
    assert proc.returncode == 0, proc.stderr
    assert sorted(p.name for p in out.iterdir()) == ["front.png", "side.png", "top_1.png"]
    assert (out / "side.png").read_bytes() == single(
        meshes[1], tmp_path / "a.png", "--camera-azimuth-angle", "90",
        "--camera-elevation-angle", "15")
    assert (out / "top_1.png").read_bytes() == single(
        meshes[1], tmp_path / "b.png", "--camera-elevation-angle", "80")
    picked = tmp_path / "picked"
    proc = run_cli("render", str(scene), "-o", str(picked / "{view}-{shading}.png"),
                   "--view", "side", "--view", "front", "--shading", "flat", "--json",
                   "--quiet")
    assert [r["view"] for r in json.loads(proc.stdout)["renders"]] == ["side", "front"]
    # the command line's camera options apply to every view, over the view's own keys
    proc = run_cli("render", str(scene), "-o", str(tmp_path / "e.png"), "--view", "side",
                   "--camera-elevation-angle", "30", "--quiet")
    assert (tmp_path / "e.png").read_bytes() == single(
        meshes[1], tmp_path / "c.png", "--camera-azimuth-angle", "90",
        "--camera-elevation-angle", "30")


@pytest.mark.parametrize(("view", "message"), [
    ("[[view]]\nazimuth = 1\n", "view[1].name: missing, every [[view]] needs a name"),
    ("[[view]]\nname = 'a/b'\n", "view[1].name: expected a name of letters"),
    ("[[view]]\nname = 'a'\n[[view]]\nname = 'a'\n",
     'view[2].name: "a" is already the name of view[1]'),
    ("[[view]]\nname = 'a'\nzoom = 2\n", "unknown key view[1].zoom"),
    ("[[view]]\nname = 'a'\nposition = [0, 0, 0]\nfocal_point = [0, 0, 0]\n",
     "view[1].position: must differ from focal_point"),
])
def test_bad_views_are_one_line_errors_naming_the_key(tmp_path, meshes, view, message):
    scene = tmp_path / "s.toml"
    scene.write_text(view + f"[[object]]\nmesh = '{meshes[0]}'\n")
    proc = run_cli("render", str(scene), "-o", str(tmp_path / "{view}.png"))
    assert proc.returncode == 2
    assert proc.stderr.splitlines() == [f"polyshade: error: {scene}: " + proc.stderr.split(
        f"{scene}: ", 1)[1].strip()]
    assert message in proc.stderr
    assert not list(tmp_path.glob("*.png"))


# --- templates and plans refused before anything is loaded -------------------------------------


@pytest.mark.parametrize(("args", "message"), [
    (["-o", "{model}-{shade}.png"], "unknown field {shade} in the output template"),
    (["-o", "{}.png"], "unknown field {} in the output template"),
    (["-o", "{model.x}.png"], "unknown field {model.x}"),
    (["-o", "{model!r}.png"], "conversions are not supported"),
    (["-o", "{model.png"], "bad output template"),
    (["-o", "{view:{width}}.png"], "nested fields are not supported"),
    (["-o", "x.png", "--shading", "flat,phong"],
     "x.png: shadings flat and phong would both write x.png (put {shading} in the output "
     "name)"),
    (["-o", "{shading}.png", "--turntable", "2"],
     "views 0 and 1 would both write phong.png (put {view} in the output name)"),
    (["-o", "{view:x>3}-{shading:.1}.png", "--shading", "flat,fast-phong"],
     "shadings flat and fast-phong would both write xx0-f.png (their {shading} is the same)"),
    (["-o", "{view:03d}.png", "--view", "front"], "--view front: a mesh has no views"),
    (["-o", "{model:d}.png"], "{model:d} cannot format model"),
    (["-o", "{view:c}.png"], "the output name '\\x00.png' holds a NUL character"),
    (["-o", "a.png", "-o", "b.png"], "-o/--output given 2 times"),
    (["-o", "x.png", "--depfile", ""], "--depfile: expected a file name"),
    (["-o", "x.png", "--turntable", "0"], "--turntable"),
    (["-o", "x.png", "--turntable", "2", "--view", "a"], "cannot be combined with"),
    (["-o", "x.png", "--view", "a b"], "expected a view name"),
])
def test_bad_templates_and_plans_exit_2_before_any_mesh_is_loaded(tmp_path, args, message):
    broken = tmp_path / "broken.obj"  # loading it would be an error of its own
    broken.write_text("v 0 0 0\nf 1 2 3\n")
    before = {p.name for p in tmp_path.iterdir()}
    proc = run_cli("render", str(broken), *args, "--json", cwd=tmp_path)
    assert proc.returncode == 2
    assert len(proc.stderr.splitlines()) == 1 and message in proc.stderr, proc.stderr
    assert json.loads(proc.stdout) == {"error": proc.stderr.strip(), "exit": 2}
    assert nothing_written(tmp_path, before)


@pytest.mark.parametrize("args", [["-o", "out.png/{shading}.png", "--shading", "flat",
                                   "--depfile", "out.png"],
                                  ["-o", "o/{view}/a.png", "--depfile", "o/0"]])
def test_a_file_that_another_outputs_folder_would_be_is_refused(tmp_path, meshes, args):
    proc = run_cli("render", str(meshes[0]), *args, *SMALL, cwd=tmp_path)
    assert proc.returncode == 2 and "would be both a file and the folder of" in proc.stderr
    assert list(tmp_path.iterdir()) == []


def test_a_folder_that_cannot_be_made_is_an_input_error_before_any_image(tmp_path, meshes):
    (tmp_path / "ro").mkdir()
    (tmp_path / "ro" / "file").write_text("")
    proc = run_cli("render", str(meshes[0]), str(meshes[1]), "-o",
                   str(tmp_path / "{model}" / "x.png"), "--depfile",
                   str(tmp_path / "ro" / "file" / "x.d"), *SMALL)
    assert proc.returncode == 2 and len(proc.stderr.splitlines()) == 1
    assert "x.d" in proc.stderr and sorted(p.name for p in tmp_path.iterdir()) == ["ro"]
    if Path("/proc/self").is_dir():  # a folder that passes the checks but cannot be made
        proc = run_cli("render", str(meshes[0]), "-o", "/proc/polyshade-test/{model}.png",
                       *SMALL)
        assert proc.returncode == 2 and len(proc.stderr.splitlines()) == 1, proc.stderr


def test_two_inputs_with_one_name_are_refused(tmp_path, meshes):
    (tmp_path / "a").mkdir()
    other = tmp_path / "a" / meshes[0].name
    shutil.copy(meshes[0], other)
    proc = run_cli("render", str(meshes[0]), str(other), "-o", str(tmp_path / "{model}.png"))
    assert proc.returncode == 2
    assert f"would both write {tmp_path / 'ball.png'} (their {{model}} is the same)" in (
        proc.stderr)


def test_template_fields_and_format_specs():
    template = parse_template("out/{model}_{view:03d}_{width}x{height}{{}}.png")
    assert template.fields == {"model", "view", "width", "height"}
    assert template.expand({"model": "a", "view": 7, "width": 64, "height": 48}) == (
        "out/a_007_64x48{}.png")
    with pytest.raises(InputError, match="cannot format view 'front'"):
        template.expand({"model": "a", "view": "front", "width": 1, "height": 1})


# --- depfiles and make -------------------------------------------------------------------------


def test_make_escaping_of_special_characters():
    assert make_escaped("a b#c$d:e%f", target=True) == "a\\ b\\#c$$d\\:e\\%f"
    assert make_escaped("a b%f", target=False) == "a\\ b%f"
    text = depfile_text(["o 1.png", "o%2.png"], ["s.toml"], ["m.obj", "m%.mtl"])
    assert text == ("o\\ 1.png o\\%2.png: \\\n  s.toml \\\n  m.obj \\\n  m%.mtl\n"
                    "\nm.obj:\n\nm\\%.mtl:\n")


def textured_scene(folder: Path) -> Path:
    """scene.toml with an OBJ, its MTL and the texture the MTL names, in ``folder``."""
    (folder / "meshes").mkdir(parents=True)
    v, f = shapes.cube()
    obj = write_obj(folder / "meshes" / "box.obj", v, f)
    obj.write_text("mtllib box.mtl\nusemtl red\n" + obj.read_text())
    (folder / "meshes" / "box.mtl").write_text("newmtl red\nKd 0.8 0.1 0.1\n"
                                                "map_Kd -s 1 1 1 tex.png\n")
    (folder / "meshes" / "tex.png").write_bytes(b"not read")
    (folder / "scene.toml").write_text("[render]\nresolution = [24, 18]\n"
                                       "[[object]]\nmesh = 'meshes/box.obj'\n")
    return folder / "scene.toml"


def test_the_depfile_lists_the_outputs_and_every_file_read(tmp_path):
    textured_scene(tmp_path)
    proc = run_cli("render", "scene.toml", "-o", "out dir/{model}-{shading}.png", "--shading",
                   "flat,phong", "--depfile", "out dir/scene.d", "--quiet", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert (tmp_path / "out dir" / "scene.d").read_text() == (
        "out\\ dir/scene-flat.png out\\ dir/scene-phong.png: \\\n"
        "  scene.toml \\\n  meshes/box.obj \\\n  meshes/box.mtl \\\n  meshes/tex.png\n\n"
        "meshes/box.obj:\n\nmeshes/box.mtl:\n\nmeshes/tex.png:\n")
    assert sorted(p.name for p in (tmp_path / "out dir").iterdir()) == [
        "scene-flat.png", "scene-phong.png", "scene.d"]


@pytest.mark.parametrize("args", [["-o", "{model}.png", "--depfile", "meshes/box.mtl"],
                                  ["-o", "{model}.png", "--depfile", "meshes/box.obj"],
                                  ["-o", "meshes/tex.png"]])
def test_nothing_the_run_reads_is_overwritten(tmp_path, args):
    """A depfile or an image that would replace a file found through the input (the
    scene's mesh, its MTL, the texture the MTL names) is refused, and that file kept."""
    textured_scene(tmp_path)
    before = {p: p.read_bytes() for p in (tmp_path / "meshes").iterdir()}
    proc = run_cli("render", "scene.toml", *args, cwd=tmp_path)
    assert proc.returncode == 2 and "is also a file the run reads" in proc.stderr
    assert {p: p.read_bytes() for p in (tmp_path / "meshes").iterdir()} == before
    assert not list(tmp_path.glob("*.png"))


READ = "is also a file the run reads"


@pytest.mark.parametrize(("args", "needle"), [
    (["--depfile", "../real/m.obj"], READ), (["--depfile", "../real/m.mtl"], READ),
    (["--depfile", "{work}/link/../m.mtl"], READ), (["--depfile", "hard.mtl"], READ),
    (["-o", "../real/t.png"], READ), (["-o", "../real/sub/../t.png"], READ),
    (["-o", "linked.png"], READ), (["--depfile", "../real/sub/scene.toml"], "is also an input"),
    (["-o", "../real/o.png", "--depfile", "link/../o.png"], "is also an output image")])
@pytest.mark.parametrize("scene", ["link/scene.toml", "{work}/link/scene.toml"])
def test_nothing_read_through_a_symlinked_folder_and_dotdot_is_overwritten(tmp_path, args,
                                                                           needle, scene):
    """A scene given through ``link`` (a symlink to ``real/sub``) naming ``../m.obj``:
    a depfile or an image that is that mesh, its MTL, the texture the MTL names, the
    scene itself or (for the depfile) the image, by another spelling (through ``..`` of
    the symlink's target, a hard link, a symlink to it), is refused, and the file kept."""
    real, work = tmp_path / "real", tmp_path / "w"
    (real / "sub").mkdir(parents=True)
    work.mkdir()
    (work / "link").symlink_to(real / "sub")
    (real / "m.obj").write_text("mtllib m.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nusemtl red\n"
                                "f 1 2 3\n")
    (real / "m.mtl").write_text("newmtl red\nKd 1 0 0\nmap_Kd t.png\n")
    (real / "t.png").write_bytes(b"not read")
    (real / "sub" / "scene.toml").write_text('[[object]]\nmesh = "../m.obj"\n')
    os.link(real / "m.mtl", work / "hard.mtl")
    (work / "linked.png").symlink_to(real / "t.png")
    before = {p: p.read_bytes() for p in real.rglob("*") if p.is_file()}
    args = [arg.format(work=work) for arg in args]
    proc = run_cli("render", scene.format(work=work), *(["-o", "o.png"] if "-o" not in args
                                                        else []), *args, *SMALL, cwd=work)
    assert proc.returncode == 2 and needle in proc.stderr, proc.stderr
    assert {p: p.read_bytes() for p in real.rglob("*") if p.is_file()} == before
    assert not (work / "o.png").exists()


def test_a_depfile_folder_that_takes_no_files_is_refused_before_any_image(tmp_path, meshes):
    if not Path("/proc/self").is_dir():
        pytest.skip("needs /proc")
    proc = run_cli("render", str(meshes[0]), "-o", str(tmp_path / "x.png"), "--depfile",
                   "/proc/polyshade.d", *SMALL)
    assert proc.returncode == 2 and "/proc/polyshade.d" in proc.stderr
    assert list(tmp_path.iterdir()) == []


def test_line_breaks_in_file_names_stay_on_one_line(tmp_path, meshes):
    proc = run_cli("render", str(tmp_path / "no\nsuch.obj"), "-o", str(tmp_path / "x.png"),
                   "--json")
    assert proc.returncode == 2 and proc.stderr.count("\n") == 1 and "no\\nsuch" in (
        proc.stderr)
    assert json.loads(proc.stdout)["error"] == proc.stderr.strip()
    proc = run_cli("render", str(meshes[0]), "-o", str(tmp_path / "a\nb.png"), *SMALL)
    assert proc.returncode == 0 and proc.stderr.count("\n") == 1  # the wrote line
    assert (tmp_path / "a\nb.png").is_file()


def test_a_turntable_of_a_scene_with_views_warns_that_they_are_not_used(tmp_path, meshes):
    scene = tmp_path / "s.toml"
    scene.write_text(f"[[view]]\nname = 'a'\n[[object]]\nmesh = '{meshes[0]}'\n")
    proc = run_cli("render", str(scene), "-o", str(tmp_path / "{view}.png"), "--turntable",
                   "2", *SMALL)
    assert proc.returncode == 0
    assert (f"polyshade: warning: --turntable: {scene}: its [[view]] tables are not used"
            in proc.stderr)


def test_no_depfile_is_written_when_the_render_fails(tmp_path, meshes):
    depfile = tmp_path / "x.d"
    depfile.write_text("old\n")
    broken = tmp_path / "broken.obj"
    broken.write_text("v 0 0 0\nf 1 2 3\n")
    proc = run_cli("render", str(meshes[0]), str(broken), "-o", str(tmp_path / "{model}.png"),
                   "--depfile", str(depfile))
    assert proc.returncode == 2 and depfile.read_text() == "old\n"
    proc = run_cli("render", str(meshes[0]), "-o", str(tmp_path / "y.png"), "--depfile",
                   str(tmp_path / "y.png"))
    assert proc.returncode == 2 and "--depfile" in proc.stderr and "is also an output" in (
        proc.stderr)


def usage_makefile(index: int = 0) -> str:
    """docs/usage.md's Makefile example: its ``make`` block ``index`` (from 0)."""
    usage = (REPO / "docs" / "usage.md").read_text()
    return usage.split("```make\n")[1 + index].split("```", 1)[0]


@pytest.mark.slow
@pytest.mark.skipif(shutil.which("make") is None, reason="needs make")
def test_the_usage_makefile_rerenders_what_a_changed_material_touches_only(tmp_path):
    """docs/usage.md's Makefile, run by make -j2 in a folder of an OBJ with its MTL and
    texture, and a PLY: everything is made once, nothing the second time, and touching the
    MTL re-renders the OBJ's image alone."""
    textured_scene(tmp_path)
    v, f, _ = shapes.icosphere(2)
    ball = tmp_path / "meshes" / "ball.ply"
    trimesh.Trimesh(v, f, process=False).export(ball)
    polyshade = f"{sys.executable} -m polyshade_cli render"
    (tmp_path / "Makefile").write_text(usage_makefile().replace("polyshade render",
                                                                 polyshade))

    def make() -> dict[str, int]:
        subprocess.run(["make", "-s", "-j2"], cwd=tmp_path, check=True, capture_output=True,
                       timeout=120)
        return {p.name: p.stat().st_mtime_ns for p in (tmp_path / "out").glob("*.png")}

    first = make()
    assert sorted(first) == ["ball.png", "box.png"]
    assert (tmp_path / "out" / "box.d").read_text().startswith(
        "out/box.png: \\\n  meshes/box.obj \\\n  meshes/box.mtl \\\n  meshes/tex.png\n")
    assert make() == first  # up to date: nothing done
    time.sleep(0.05)
    (tmp_path / "meshes" / "box.mtl").touch()
    second = make()
    assert second["ball.png"] == first["ball.png"] and second["box.png"] > first["box.png"]
    assert make() == second


@pytest.mark.slow
@pytest.mark.skipif(shutil.which("make") is None, reason="needs make")
def test_the_usage_one_process_makefile_notices_a_deleted_image(tmp_path):
    """docs/usage.md's one-process Makefile (its second ``make`` block), on a small sphere
    as meshes/bunny.ply at 64 x 48: one run makes all 40 images (every method, 8 views),
    a second nothing, and a deleted image, any of the 40, is made again."""
    text = usage_makefile(1)
    assert "SHADINGS := " + " ".join(METHODS) + "\n" in text  # every method, as --shading all
    (tmp_path / "meshes").mkdir()
    v, f, _ = shapes.icosphere(1)
    trimesh.Trimesh(v, f, process=False).export(tmp_path / "meshes" / "bunny.ply")
    (tmp_path / "Makefile").write_text(text.replace(
        "polyshade render", f"{sys.executable} -m polyshade_cli render").replace(
        "--quiet", "--quiet --resolution 64,48"))

    def make() -> dict[str, int]:
        subprocess.run(["make", "-s", "-j2"], cwd=tmp_path, check=True, capture_output=True,
                       timeout=120)
        return {p.name: p.stat().st_mtime_ns for p in (tmp_path / "out").glob("*.png")}

    first = make()
    assert len(first) == 40 and "bunny-fast-phong-07.png" in first
    assert make() == first  # up to date: nothing done
    (tmp_path / "out" / "bunny-gouraud-05.png").unlink()
    second = make()
    assert sorted(second) == sorted(first)
    assert all(second[name] > first[name] for name in first)  # one run made them all again
    assert make() == second


# --- the background writer ---------------------------------------------------------------------


def test_the_writer_runs_jobs_in_order_and_raises_their_errors_in_the_caller():
    with BackgroundWriter(pending=1) as writer:
        for k in range(5):
            writer.submit(k, lambda cancelled, k=k: k * k)
        assert [r for _, r in writer.close()] == [0, 1, 4, 9, 16]

    def fail(cancelled):
        raise InputError("disk full")

    with pytest.raises(InputError, match="disk full"):
        with BackgroundWriter() as writer:
            writer.submit(0, fail)
            time.sleep(0.05)
            writer.submit(1, lambda cancelled: 1)


def test_an_unthreaded_writer_runs_each_job_in_submit():
    seen = []
    with BackgroundWriter(threaded=False) as writer:
        writer.submit("a", lambda cancelled: seen.append(threading.current_thread()) or 7)
        assert seen == [threading.main_thread()] and writer.finished() == [("a", 7)]
        assert writer.close() == []


def test_leaving_the_writer_by_an_error_cancels_the_job_under_way():
    started, seen = threading.Event(), []

    def slow(cancelled):
        started.set()
        time.sleep(0.2)
        seen.append(cancelled.is_set())
        return "written"

    with pytest.raises(KeyboardInterrupt):
        with BackgroundWriter(pending=2) as writer:
            writer.submit(0, slow)
            writer.submit(1, lambda cancelled: seen.append("queued job ran"))
            started.wait(5)
            raise KeyboardInterrupt
    assert seen == [True]  # the job under way saw the cancel; the queued one never ran


class Alarm(Exception):
    """Raised by the SIGALRM handler: a signal arriving while the main thread waits."""


@pytest.fixture
def alarm():
    """``alarm(seconds)`` raises ``Alarm`` in the main thread after ``seconds``."""
    def handler(signum, frame):
        raise Alarm

    previous = signal.signal(signal.SIGALRM, handler)
    yield lambda seconds: signal.setitimer(signal.ITIMER_REAL, seconds)
    signal.setitimer(signal.ITIMER_REAL, 0)
    signal.signal(signal.SIGALRM, previous)


def slow_job(log: list, seconds: float):
    def job(cancelled):
        time.sleep(seconds)
        log.append("cancelled" if cancelled.is_set() else "done")
    return job


@pytest.mark.parametrize("jobs", [1, 2])
def test_a_signal_while_the_writer_finishes_waits_for_the_job_under_way(alarm, jobs):
    """A signal while ``close`` waits (the end of every run): for the last job, or, with a
    job still queued, for room in the queue to ask the thread to stop. The exception comes
    once the job under way, cancelled, has ended (it removes its temporary file), not while
    it still runs in a thread that the process would kill; the queued job never runs; and
    the run does not hang."""
    log: list[str] = []
    writer = BackgroundWriter(pending=1)
    start = time.monotonic()
    with pytest.raises(Alarm):
        with writer:
            for key in range(jobs):
                writer.submit(key, slow_job(log, 0.6))
            alarm(0.2)
            writer.close()
    assert log == ["cancelled"] and 0.55 <= time.monotonic() - start < 5
    assert writer._stopped.is_set()


@pytest.mark.slow
def test_sigterm_in_a_turntable_batch_leaves_only_complete_images(tmp_path, meshes):
    out = tmp_path / "out"
    proc = subprocess.Popen([sys.executable, "-m", "polyshade_cli", "render", str(meshes[0]),
                             "-o", str(out / "{view:03d}.png"), "--turntable", "200",
                             "--resolution", "1024,1024", "--quiet"],
                            stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 60
    while len(list(out.glob("*.png"))) < 3 and time.monotonic() < deadline:
        time.sleep(0.01)
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=60)
    assert (proc.returncode, err) == (143, "polyshade: terminated\n")
    names = sorted(p.name for p in out.iterdir())
    assert names and all(not n.startswith(".") for n in names) and len(names) < 200
    assert names == [f"{k:03d}.png" for k in range(len(names))]  # in order, none skipped
    for name in names:
        image = oiio.ImageBuf(str(out / name))
        assert not image.has_error and image.get_pixels().shape == (1024, 1024, 3)


# --- the progress bar --------------------------------------------------------------------------


def test_bar_line():
    assert bar_line(3, 12, 2.0) == ("polyshade [######..................] 3/12 images  2.0 s"
                                    "  ~6.0 s left")
    assert bar_line(12, 12, 8.0).endswith("12/12 images  8.0 s")


def stderr_on_a_terminal(args: list[str]) -> str:
    """What ``polyshade ARGS`` writes to stderr when stderr is a terminal."""
    leader, follower = pty.openpty()
    proc = subprocess.Popen([sys.executable, "-m", "polyshade_cli", *args],
                            stdout=subprocess.DEVNULL, stderr=follower)
    os.close(follower)
    chunks = []
    while True:
        try:
            chunk = os.read(leader, 4096)
        except OSError:  # the terminal closed
            break
        if not chunk:
            break
        chunks.append(chunk)
    proc.wait(timeout=120)
    os.close(leader)
    assert proc.returncode == 0
    return b"".join(chunks).decode()


@pytest.mark.slow
def test_the_progress_bar_is_drawn_on_a_terminal_only_and_not_with_quiet(tmp_path, meshes):
    args = ["render", str(meshes[0]), "-o", str(tmp_path / "{view}.png"), "--turntable", "3",
            *SMALL]
    shown = stderr_on_a_terminal(args)
    assert "polyshade [" in shown and "3/3 images" in shown and "\r\x1b[K" in shown
    assert shown.count("wrote ") == 3
    assert stderr_on_a_terminal([*args, "--quiet"]) == ""
    piped = subprocess.run([sys.executable, "-m", "polyshade_cli", *args],
                           capture_output=True, text=True, timeout=120)
    assert "polyshade [" not in piped.stderr and "\r" not in piped.stderr
    assert piped.stderr.count("wrote ") == 3


def test_repeated_warnings_of_one_kind_are_counted_in_one_line(tmp_path, meshes):
    """An OBJ naming 50 missing material libraries: the first three warnings in full and one
    line counting the other 47; --json keeps all 50."""
    names = [f"m{k}.mtl" for k in range(50)]
    obj = tmp_path / "many.obj"
    obj.write_text("".join(f"mtllib {name}\n" for name in names) + meshes[1].read_text())
    proc = run_cli("render", str(obj), "-o", str(tmp_path / "a.png"), *SMALL, "--json")
    assert proc.returncode == 0
    lines = [line for line in proc.stderr.splitlines() if line.startswith("polyshade: ")]
    assert lines == [*(f"polyshade: warning: {obj}: material library {name} not found; "
                       "using the scene's material" for name in names[:3]),
                     "polyshade: warning: ... and 47 more: missing material library"]
    assert len(json.loads(proc.stdout)["warnings"]) == 50


def test_warning_lines_count_only_what_one_more_line_would_save():
    """Four warnings of a kind are printed in full; five give three and a count; kinds are
    counted apart, each in the order it first appears."""
    from polyshade_cli.cli.reports import warning_lines

    def missing(k):
        return f"a{k}.obj: material library m{k}.mtl not found; using the scene's material"

    def wound(k):
        return f"b{k}.obj: {k + 10:,} edges are wound inconsistently (...)"

    assert len(warning_lines([missing(k) for k in range(4)])) == 4
    lines = warning_lines([missing(0), wound(0), *(missing(k) for k in range(1, 5)),
                           *(wound(k) for k in range(1, 1002))])
    assert lines == [*(f"polyshade: warning: {missing(k)}" for k in range(3)),
                     "polyshade: warning: ... and 2 more: missing material library",
                     *(f"polyshade: warning: {wound(k)}" for k in range(3)),
                     "polyshade: warning: ... and 999 more: inconsistently wound edges"]
