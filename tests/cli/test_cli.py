"""The command line: success paths, JSON report, outputs, and every error path.

Most tests run the command line in this process (``run``: ``inprocess.run_cli``, which
reports the exit status and stderr a fresh interpreter would); the tests of the process
boundary itself start ``python -m polyshade_cli`` (``run_interpreter``): the entry point's
success and error exits, byte-identical outputs across fresh interpreters, concurrent
writers and signals.
"""

from __future__ import annotations

import json
import os
import re
import signal
import struct
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import OpenImageIO as oiio
import pytest
from conftest import REPO, write_obj
from inprocess import CliRun, run_cli

from polyshade_cli import shapes
from polyshade_cli.io.image import png_pixels

SCENES = REPO / "scenes"


def run(*args: str, cwd: Path | None = None) -> CliRun:
    """``polyshade ARGS`` in this process."""
    return run_cli(*args, cwd=cwd)


def run_interpreter(*args: str, cwd: Path | None = None) -> subprocess.CompletedProcess:
    """``polyshade ARGS`` in a fresh interpreter, ``python -m polyshade_cli``."""
    return subprocess.run([sys.executable, "-m", "polyshade_cli", *args], capture_output=True,
                          text=True, cwd=cwd, timeout=120)


@pytest.fixture(scope="module")
def sphere(tmp_path_factory) -> Path:
    v, f, _ = shapes.icosphere(3)
    return write_obj(tmp_path_factory.mktemp("mesh") / "sphere.obj", v, f)


def read(path: Path) -> tuple[np.ndarray, oiio.ImageSpec]:
    inp = oiio.ImageInput.open(str(path))
    spec = inp.spec()
    pixels = inp.read_image(format=spec.format)
    inp.close()
    return pixels, spec


def test_render_png_with_json_report(tmp_path, sphere):
    """Through the entry point, ``python -m polyshade_cli``: exit 0, nothing on stderr (not
    even a warning while importing), the JSON report on stdout."""
    out = tmp_path / "s.png"
    proc = run_interpreter("render", str(sphere), "-o", str(out), "--resolution", "120,90",
                           "--json", "--quiet")
    assert proc.returncode == 0, proc.stderr
    assert proc.stderr == ""
    report = json.loads(proc.stdout)
    assert report["outputs"] == [str(out)]
    assert (report["width"], report["height"], report["shading"]) == (120, 90, "phong")
    assert report["triangles"]["input"] == 1280
    assert report["triangles"]["rasterized"] <= 1280
    assert set(report["timings_s"]) >= {"load", "prepare", "raster", "shade", "write", "total"}
    pixels, spec = read(out)
    assert pixels.shape == (90, 120, 3) and spec.format == oiio.UINT8


@pytest.mark.slow
def test_outputs_are_byte_identical_across_runs(tmp_path, sphere):
    """Each run a fresh interpreter (its own hash seed, nothing cached from a previous run)."""
    for name in ("a.png", "b.png", "a.exr", "b.exr"):
        assert run_interpreter("render", str(sphere), "-o", str(tmp_path / name),
                               "--resolution", "64,48", "--quiet").returncode == 0
    assert (tmp_path / "a.png").read_bytes() == (tmp_path / "b.png").read_bytes()
    assert (tmp_path / "a.exr").read_bytes() == (tmp_path / "b.exr").read_bytes()
    assert not list(tmp_path.glob(".*"))  # no temporary files left behind


def test_exr_channels_and_camera_matrices(tmp_path, sphere):
    out = tmp_path / "s.exr"
    assert run("render", str(sphere), "-o", str(out), "--resolution", "64,48",
               "--no-background", "--quiet").returncode == 0
    pixels, spec = read(out)
    assert spec.channelnames == ("R", "G", "B", "A", "Z")
    assert spec.format == oiio.FLOAT
    alpha, z = pixels[..., 3], pixels[..., 4]
    assert set(np.unique(alpha)) == {0.0, 1.0}
    assert np.isinf(z[alpha == 0]).all() and (z[alpha == 1] > 0).all()
    # OpenEXR conventions: camera space has +z along the view direction, so the sphere's
    # centre sits at z = d in front of the camera, and its depth is at least d - 1
    w2c = np.array(spec.getattribute("worldToCamera")).reshape(4, 4).T
    d = (w2c @ [0.0, 0.0, 0.0, 1.0])[2]
    assert d > 1.0 and z[alpha == 1].min() >= d - 1.0 - 1e-3
    # NDC: (0, 0) top-left, (1, 1) bottom-right; the sphere's centre is the image centre
    w2ndc = np.array(spec.getattribute("worldToNDC")).reshape(4, 4).T
    centre = w2ndc @ np.array([0.0, 0.0, 0.0, 1.0])
    np.testing.assert_allclose(centre[:2] / centre[3], [0.5, 0.5], atol=1e-6)


def test_png_is_srgb_encoded_and_16_bit_on_request(tmp_path, sphere):
    out8, out16 = tmp_path / "a.png", tmp_path / "b.png"
    base = ("render", str(sphere), "--resolution", "64,48", "--quiet", "--background",
            "0.5,0.5,0.5")
    assert run(*base, "-o", str(out8)).returncode == 0
    assert run(*base, "-o", str(out16), "--bit-depth", "16").returncode == 0
    p8, _ = read(out8)
    p16, spec16 = read(out16)
    assert spec16.format == oiio.UINT16
    # linear 0.5 background -> sRGB 0.7354 -> 188 of 255
    assert tuple(p8[0, 0]) == (188, 188, 188)
    np.testing.assert_allclose(p16[0, 0] / 65535.0, 0.735357, atol=2e-5)
    q = png_pixels(np.array([[[0.0, 0.0031308, 0.5, 1.0]]], np.float32), 8, alpha=True)
    assert q.tolist() == [[[0, 10, 188, 255]]]


def test_scene_file_and_command_line_overrides(tmp_path):
    out = tmp_path / "s.png"
    proc = run("render", str(SCENES / "icosahedron-flat.toml"), "-o", str(out),
               "--resolution", "80,60", "--shading", "gouraud", "--json", "--quiet")
    assert proc.returncode == 0, proc.stderr
    report = json.loads(proc.stdout)
    assert (report["width"], report["shading"]) == (80, "gouraud")


def test_several_inputs_expand_the_model_template(tmp_path, sphere):
    cube = write_obj(tmp_path / "cube.obj", *shapes.cube())
    proc = run("render", str(sphere), str(cube), "-o", str(tmp_path / "{model}.png"),
               "--resolution", "32,24", "--json", "--quiet")
    assert proc.returncode == 0, proc.stderr
    assert json.loads(proc.stdout)["outputs"] == [str(tmp_path / "sphere.png"),
                                                  str(tmp_path / "cube.png")]
    assert (tmp_path / "sphere.png").is_file() and (tmp_path / "cube.png").is_file()


def test_command_line_options_override_every_object(tmp_path):
    """--shading replaces per-object methods, --color every object's colour, and
    --crease-angle every per-object crease angle."""
    from polyshade_cli.scene.model import Scene, SceneObject
    from polyshade_cli.scene.schema import apply_overrides

    scene = Scene(objects=(SceneObject(mesh=Path("a.ply"), shading="flat", crease_angle=10.0),
                           SceneObject(mesh=Path("b.ply"))))
    out = apply_overrides(scene, {"shading": "gouraud", "color": (0.1, 0.2, 0.3),
                                  "crease_angle": 90.0, "material": {"ks": 0.0}})
    assert out.render.shading == "gouraud" and out.render.crease_angle == 90.0
    assert [o.shading for o in out.objects] == [None, None]
    assert [o.crease_angle for o in out.objects] == [None, None]
    assert {o.material.color for o in out.objects} == {(0.1, 0.2, 0.3)}
    assert {o.material.ks for o in out.objects} == {0.0}
    untouched = apply_overrides(scene, {})
    assert untouched == scene


def test_version_and_help():
    assert run("--version").stdout.strip().startswith("polyshade")
    help_text = run("render", "--help").stdout
    assert "Examples:" in help_text and "--shading" in help_text


BAD_CALLS = [
    (["missing.ply"], "missing.ply"),
    (["{dir}"], "directory"),
    (["{sphere}", "--resolution", "0,10"], "--resolution"),
    (["{sphere}", "--resolution", "abc"], "--resolution"),
    (["{sphere}", "--background", "2,0,0"], "--background"),
    (["{sphere}", "--light", "spot:1,1,1"], "--light"),
    (["{sphere}", "--light", "directional:0,0,0"], "--light"),
    (["{sphere}", "--material", "ka=-1"], "--material"),
    (["{sphere}", "--material", "shiny=3"], "--material"),
    (["{sphere}", "--shading", "toon"], "--shading"),
    (["{sphere}", "--camera-view-angle", "180"], "--camera-view-angle"),
    (["{sphere}", "--camera-position", "0,0,0", "--camera-focal-point", "0,0,0"], "focal"),
    (["{sphere}", "--camera-view-up", "0,0,1"], "view-up"),
    (["{sphere}", "--crease-angle", "200"], "--crease-angle"),
    (["{bad_scene}"], "resolutoin"),
    (["{garbage}"], "garbage.ply"),
    (["{sphere}", "{sphere}"], "{model}"),
    (["{sphere}", "--resolution", "\u00b2,72"], "--resolution"),
    (["{sphere}", "--light", "point:1e39,0,0"], "--light"),
    (["{sphere}", "--ambient", "1e39,1e39,1e39"], "--ambient"),
    (["{sphere}", "--material", "kd=1e39"], "--material"),
    (["{sphere}", "--camera-position", "1e300,0,0"], "--camera-position"),
    (["{sphere}", "--camera-view-angle", "1e-6"], "--camera-view-angle"),
    (["{sphere}", "--shading", "fast-phong", "--fps-tolerance", "nan"], "--fps-tolerance"),
    (["{sphere}", "--fps-tolerance", "-1"], "--fps-tolerance"),
    (["{sphere}", "--fps-eval", "backwards"], "--fps-eval"),
    (["{sphere}", "{garbage}", "-o", "{model}.png"], "garbage.ply"),
    (["{sphere}", "--resolution", "16000,16000"], "--max-pixels 67,108,864"),
    (["{sphere}", "--resolution", "100,100", "--max-pixels", "9999"], "10,000 pixels"),
    (["{sphere}", "--max-pixels", "0"], "--max-pixels"),
    (["{sphere}", "--samples", "0"], "--samples"),
    (["{sphere}", "--samples", "17"], "--samples"),
    (["{sphere}", "--samples", "2.5"], "--samples"),
    (["{sphere}", "--aov", "albedo"], "--aov"),
    (["{sphere}", "--camera-azimuth-angle", "inf"], "--camera-azimuth-angle"),
    (["{sphere}", "--material", "ns=3.4028235677973366e+38"], "--material"),
    (["{sphere}", "--camera-elevation-angle", "nan"], "--camera-elevation-angle"),
    (["{nan_mesh}"], "1 vertex has non-finite coordinates (NaN or Inf; --drop-invalid"),
]


def bad_call(tmp_path: Path, sphere: Path, args: list[str], suffix: str
             ) -> tuple[list[str], Path]:
    """The files of the BAD_CALLS in ``tmp_path``, the arguments after ``polyshade`` of one
    call, and the output that exists before it (and must stay as it is)."""
    (tmp_path / "d").mkdir()
    bad_scene = tmp_path / "bad.toml"
    bad_scene.write_text(f'[render]\nresolutoin = [4, 4]\n[[object]]\nmesh = "{sphere}"\n')
    garbage = tmp_path / "garbage.ply"
    garbage.write_bytes(b"ply\nformat binary_little_endian 1.0\n\x00\xff\x13garbage")
    nan_mesh = tmp_path / "nan.obj"
    nan_mesh.write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nv nan 0 1\nf 1 2 3\nf 1 2 4\n")
    names = {"dir": str(tmp_path / "d"), "sphere": str(sphere), "bad_scene": str(bad_scene),
             "garbage": str(garbage), "nan_mesh": str(nan_mesh)}
    out = tmp_path / f"out{suffix}"
    out.write_bytes(b"previous")
    argv = [a.format(**names) if a.startswith("{") and "model" not in a else a for a in args]
    if "-o" in argv:  # a batch: its outputs go next to the inputs' names
        argv[argv.index("-o") + 1] = str(tmp_path / argv[argv.index("-o") + 1])
    return ["render", *argv, *([] if "-o" in argv else ["-o", str(out)])], out


def check_bad_call(proc: CliRun | subprocess.CompletedProcess, tmp_path: Path, out: Path,
                   needle: str) -> None:
    """Exit 2, one line naming the problem, no traceback, nothing written."""
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and needle in lines[0], proc.stderr
    assert "Traceback" not in proc.stderr
    assert out.read_bytes() == b"previous"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bad.toml", "d", "garbage.ply",
                                                          "nan.obj", out.name]


@pytest.mark.parametrize("args, needle", BAD_CALLS)
@pytest.mark.parametrize("suffix", [".png", ".exr"])
def test_bad_input_exits_2_with_one_line_and_writes_nothing(tmp_path, sphere, args, needle,
                                                            suffix):
    argv, out = bad_call(tmp_path, sphere, args, suffix)
    check_bad_call(run(*argv), tmp_path, out, needle)


@pytest.mark.parametrize("args, needle", [
    (["{sphere}", "--resolution", "abc"], "--resolution"),
    (["{garbage}"], "garbage.ply"),
], ids=["usage-error", "input-error"])
def test_the_interpreter_exits_2_with_one_line_and_writes_nothing(tmp_path, sphere, args,
                                                                  needle):
    """The same through ``python -m polyshade_cli``: a bad option value (click's usage
    error) and a broken mesh file (an ``InputError`` of the loader): the process's status is
    2, and no traceback or warning reaches stderr."""
    argv, out = bad_call(tmp_path, sphere, args, ".png")
    check_bad_call(run_interpreter(*argv), tmp_path, out, needle)


@pytest.mark.parametrize("output", ["x.bmp", "d", "f/x.png", "f/new/x.png"])
def test_bad_output_path_exits_2(tmp_path, sphere, output):
    (tmp_path / "d").mkdir()
    (tmp_path / "f").write_text("a file, not a folder")
    proc = run("render", str(sphere), "-o", output, cwd=tmp_path)
    assert proc.returncode == 2
    assert len(proc.stderr.strip().splitlines()) == 1
    assert output in proc.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["d", "f"]


def test_missing_output_folders_are_made(tmp_path, sphere):
    proc = run("render", str(sphere), "-o", "out/a/{model}.png", "--resolution", "16,12",
               "--quiet", cwd=tmp_path)
    assert (proc.returncode, proc.stderr) == (0, "")
    assert read(tmp_path / "out" / "a" / f"{sphere.stem}.png")[0].shape == (12, 16, 3)


def test_tiny_light_direction_is_normalised_without_underflow(tmp_path, sphere):
    out = tmp_path / "s.exr"
    assert run("render", str(sphere), "-o", str(out), "--resolution", "48,36",
               "--light", "directional:1e-200,0,1e-200", "--quiet").returncode == 0
    pixels, _ = read(out)
    assert np.isfinite(pixels[..., :4]).all() and pixels[..., 0].max() > 0.1


def test_no_command_is_a_one_line_usage_error():
    proc = run()
    assert proc.returncode == 2
    assert proc.stderr.strip() == "polyshade: error: missing command (try 'polyshade --help')"


def test_missing_arguments_are_usage_errors(tmp_path):
    proc = run("render", "-o", str(tmp_path / "x.png"))
    assert proc.returncode == 2 and len(proc.stderr.strip().splitlines()) == 1
    proc = run("render", "x.ply")
    assert proc.returncode == 2 and "--output" in proc.stderr


def test_drop_invalid_renders_the_valid_faces_with_a_warning(tmp_path):
    mesh = tmp_path / "nan.obj"
    mesh.write_text("v -1 -1 0\nv 1 -1 0\nv 0 1 0\nv nan 0 1\nv 1e400 0 0\n"
                    "f 1 2 3\nf 1 2 4\nf 2 3 5\n")
    out = tmp_path / "x.png"
    proc = run("render", str(mesh), "-o", str(out), "--drop-invalid", "--json",
               "--resolution", "64,48")
    assert proc.returncode == 0, proc.stderr
    warning = (f"{mesh}: dropped 2 faces using 2 vertices with non-finite or huge coordinates "
               "(--drop-invalid)")
    assert proc.stderr.splitlines()[0] == f"polyshade: warning: {warning}"
    report = json.loads(proc.stdout)
    assert report["warnings"] == [warning] and report["triangles"]["input"] == 1
    assert read(out)[0].any()


def test_memory_estimate_refuses_what_cannot_fit(tmp_path, sphere):
    from polyshade_cli.cli.guards import check_memory
    from polyshade_cli.errors import InputError
    from polyshade_cli.io.mesh import load_mesh
    from polyshade_cli.scene.model import RenderSettings, Scene, SceneObject

    scene = Scene(objects=(SceneObject(mesh=sphere),),
                  render=RenderSettings(width=1000, height=1000))
    meshes = {sphere: load_mesh(sphere)}
    check_memory(scene, 10**9, meshes)  # 1,280 triangles and 1M pixels fit in 1 GB
    check_memory(scene, None, meshes)  # unknown: not checked
    with pytest.raises(InputError) as caught:
        check_memory(scene, 50 * 10**6, meshes)
    assert str(caught.value) == (f"{sphere}: 1000x1000 pixels and 1,280 triangles need about "
                                 "0.1 GiB of memory, 0.0 GiB available")
    with pytest.raises(InputError, match="MB of mesh files need about"):
        check_memory(scene, 50 * 10**6)


@pytest.mark.slow
def test_two_processes_writing_one_output_leave_one_complete_file(tmp_path, sphere):
    out = tmp_path / "same.png"
    procs = [subprocess.Popen([sys.executable, "-m", "polyshade_cli", "render", str(sphere),
                               "-o", str(out), "--resolution", "800,600", "--quiet",
                               "--shading", shading], stderr=subprocess.PIPE)
             for shading in ("phong", "flat", "phong", "flat")]
    assert all(p.wait(timeout=120) == 0 for p in procs)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["same.png"]
    pixels, spec = read(out)
    assert (spec.width, spec.height) == (800, 600) and pixels.any()
    singles = []
    for shading in ("phong", "flat"):  # a single writer's file, made in this process
        one = tmp_path / f"{shading}.png"
        assert run("render", str(sphere), "-o", str(one), "--resolution", "800,600",
                   "--shading", shading).returncode == 0
        singles.append(one.read_bytes())
    assert out.read_bytes() in singles  # one writer's whole file, not a mixture


@pytest.mark.slow
@pytest.mark.parametrize("signame, code, message", [("SIGTERM", 143, "terminated"),
                                                    ("SIGINT", 130, "interrupted")])
def test_signals_leave_only_complete_outputs(tmp_path, sphere, signame, code, message):
    """A signal in the middle of a batch: exit 143 or 130, no temporary file, and every output
    that exists is a complete image. The signal is sent once the batch's first image is
    written (every input is read before the first output)."""
    inputs = []
    for k in range(40):
        link = tmp_path / f"m{k:02d}.obj"
        link.symlink_to(sphere)
        inputs.append(str(link))
    # SIGINT as the default: a background job of a non-interactive shell inherits SIGINT
    # ignored, and Python keeps it ignored (no KeyboardInterrupt); the command line rightly
    # respects that, but here the signal must arrive
    proc = subprocess.Popen([sys.executable, "-m", "polyshade_cli", "render", *inputs, "-o",
                             str(tmp_path / "{model}.png"), "--resolution", "1024,1024",
                             "--quiet"], stderr=subprocess.PIPE, text=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    first = tmp_path / "m00.png"
    deadline = time.monotonic() + 60
    while not first.exists() and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.01)
    if not first.exists():
        proc.kill()
        pytest.fail(f"no first image within 60 s (exit {proc.wait()}): {proc.stderr.read()}")
    proc.send_signal(getattr(signal, signame))
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == code, err
    assert err == f"polyshade: {message}\n"  # one line (click's own blank line is not shown)
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]
    for png in tmp_path.glob("*.png"):
        assert read(png)[0].shape == (1024, 1024, 3)


def catches(pid: int, signum: int) -> bool:
    """Whether process ``pid`` has a handler for ``signum`` (its /proc status' SigCgt)."""
    try:
        with open(f"/proc/{pid}/status") as status:
            for line in status:
                if line.startswith("SigCgt:"):
                    return bool(int(line.split()[1], 16) >> (signum - 1) & 1)
    except OSError:
        pass
    return False


@pytest.mark.skipif(not Path("/proc/self/status").exists(), reason="needs Linux's /proc")
@pytest.mark.parametrize("command", ["script", "module"])
@pytest.mark.parametrize("signame, code, message", [("SIGTERM", 143, "terminated"),
                                                    ("SIGINT", 130, "interrupted")])
def test_signals_during_start_up_end_with_one_line(tmp_path, sphere, command, signame, code,
                                                   message):
    """The handlers are the command's first statements: a signal sent as soon as the
    process handles SIGTERM (while click and NumPy are still being imported) ends as one at
    any later time does, with one line and 130 / 143, not a traceback."""
    entry = ([str(Path(sys.executable).parent / "polyshade")] if command == "script"
             else [sys.executable, "-m", "polyshade_cli"])
    if not Path(entry[0]).exists():
        pytest.skip("the polyshade script is not installed beside this interpreter")
    start = time.monotonic()
    proc = subprocess.Popen([*entry, "render", str(sphere), "-o", str(tmp_path / "x.png")],
                            stderr=subprocess.PIPE, text=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    while not catches(proc.pid, signal.SIGTERM) and proc.poll() is None:
        assert time.monotonic() - start < 30
        time.sleep(0.001)
    maps = Path(f"/proc/{proc.pid}/maps").read_text()
    assert "_multiarray_umath" not in maps  # the handler came before NumPy
    proc.send_signal(getattr(signal, signame))
    _, err = proc.communicate(timeout=60)
    assert (proc.returncode, err) == (code, f"polyshade: {message}\n")
    assert sorted(p.name for p in tmp_path.iterdir()) == []


@pytest.mark.parametrize("debug", [False, True])
def test_internal_errors_exit_1_with_one_line_and_a_traceback_only_with_debug(
        tmp_path, sphere, monkeypatch, debug):
    import polyshade_cli.library.compose as render_module

    def broken(*args, **kwargs):
        raise ZeroDivisionError("simulated bug")

    monkeypatch.setattr(render_module, "shade_view", broken)
    out = tmp_path / "x.png"
    proc = run("render", str(sphere), "-o", str(out), *(["--debug"] if debug else []))
    err = proc.stderr
    assert proc.returncode == 1
    assert err.splitlines()[0] == "polyshade: internal error: ZeroDivisionError: simulated bug"
    assert ("Traceback" in err) == debug
    assert len(err.splitlines()) == 1 or debug
    assert not out.exists()


def test_output_bytes_do_not_depend_on_threads(tmp_path, sphere):
    outputs = []
    for threads in ("1", "2", "3"):
        out = tmp_path / f"t{threads}.png"
        proc = run("render", str(sphere), "-o", str(out), "--resolution", "160,120",
                       "--threads", threads, "--json")
        assert proc.returncode == 0, proc.stderr
        assert json.loads(proc.stdout)["threads"] == int(threads)
        outputs.append(out.read_bytes())
    assert outputs[0] == outputs[1] == outputs[2]
    proc = run("render", str(sphere), "-o", str(tmp_path / "x.png"), "--threads", "0")
    assert proc.returncode == 2 and "--threads" in proc.stderr
    assert not (tmp_path / "x.png").exists()


def test_cgroup_memory_limits_are_read_in_both_versions(tmp_path):
    from polyshade_cli.cli.guards import cgroup_memory_left

    v2 = tmp_path / "v2"
    (v2 / "a" / "b").mkdir(parents=True)
    for folder, cap, used in ((v2 / "a", "3000", "1000"), (v2 / "a" / "b", "max", "900")):
        (folder / "memory.max").write_text(cap + "\n")
        (folder / "memory.current").write_text(used + "\n")
    assert cgroup_memory_left(v2, "0::/a/b\n") == 2000  # the parent's limit holds
    v1 = tmp_path / "v1" / "memory" / "job"
    v1.mkdir(parents=True)
    (v1 / "memory.limit_in_bytes").write_text("5000\n")
    (v1 / "memory.usage_in_bytes").write_text("4000\n")
    (v1.parent / "memory.limit_in_bytes").write_text(f"{2**63 - 4096}\n")  # no limit
    (v1.parent / "memory.usage_in_bytes").write_text("4000\n")
    assert cgroup_memory_left(tmp_path / "v1", "4:memory:/job\n3:cpu:/\n") == 1000
    assert cgroup_memory_left(tmp_path / "v1", "3:cpu:/\n") is None


def test_the_address_space_limit_refuses_up_front(tmp_path, sphere):
    """Under ``ulimit -v`` (RLIMIT_AS) an image that cannot fit is refused before anything
    is allocated, not ended by a MemoryError."""
    import resource

    def limit() -> None:
        resource.setrlimit(resource.RLIMIT_AS, (4 * 10**9, 4 * 10**9))

    out = tmp_path / "big.png"
    proc = subprocess.run([sys.executable, "-m", "polyshade_cli", "render", str(sphere), "-o",
                           str(out), "--resolution", "16384,4096"], capture_output=True,
                          text=True, timeout=120, preexec_fn=limit)
    assert proc.returncode == 2, proc.stderr
    assert len(proc.stderr.splitlines()) == 1 and "GiB available" in proc.stderr
    assert not out.exists()

# --- library warnings and log records while loading (issue 12) ------------------------------

PLY_TRIANGLE_HEADER = ("ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\n"
                       "property float y\nproperty float z\n{extra}element face {faces}\n"
                       "property list uchar {index} vertex_indices\nend_header\n")
XYZ_ROWS = "0 0 0\n1 0 0\n0 1 0\n"


def binary_ply_double_indices(index: float) -> bytes:
    """A binary PLY triangle whose ``list uchar double`` indices are 0, 1 and ``index``."""
    head = PLY_TRIANGLE_HEADER.format(extra="", faces=1, index="double").replace(
        "ascii", "binary_little_endian")
    body = b"".join(struct.pack("<3f", *v) for v in [(0, 0, 0), (1, 0, 0), (0, 1, 0)])
    return head.encode() + body + struct.pack("<B3d", 3, 0.0, 1.0, index)


@pytest.mark.parametrize("name, data", [
    ("nan.ply", PLY_TRIANGLE_HEADER.format(extra="", faces=1, index="int").encode()
     + (XYZ_ROWS + "3 0 1 nan\n").encode()),
    ("big.ply", PLY_TRIANGLE_HEADER.format(extra="", faces=1, index="int").encode()
     + (XYZ_ROWS + "3 0 1 1e30\n").encode()),
    ("inf.ply", PLY_TRIANGLE_HEADER.format(extra="", faces=1, index="uint").encode()
     + (XYZ_ROWS + "3 0 -inf 2\n").encode()),
    ("nan_double.ply", binary_ply_double_indices(float("nan"))),
    ("inf_double.ply", binary_ply_double_indices(float("inf"))),
    ("huge_double.ply", binary_ply_double_indices(-1e300)),
])
def test_non_finite_ply_face_indices_are_one_error_line(tmp_path, name, data):
    """Face indices that are NaN, infinite or beyond their type's range are refused with one
    error line (the PLY check's, before trimesh casts them), not NumPy's RuntimeWarning
    about the cast (whose result depends on the platform) before another one."""
    path = tmp_path / name
    path.write_bytes(data)
    proc = run("render", str(path), "-o", str(tmp_path / "o.png"))
    assert proc.returncode == 2
    lines = proc.stderr.splitlines()
    assert len(lines) == 1
    assert re.fullmatch(rf"polyshade: error: {re.escape(str(path))}: 1 values of face index "
                        r"are not u?int integers \(e\.g\. \S+\)", lines[0]), lines
    assert not (tmp_path / "o.png").exists()


@pytest.mark.parametrize("value", ["inf", "-inf", "nan", "1e400"])
def test_stl_with_a_non_finite_vertex_is_one_error_line(tmp_path, value):
    path = tmp_path / "inf.stl"
    path.write_text(f"solid x\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\n"
                    f"vertex 0 1 {value}\nendloop\nendfacet\nendsolid x\n")
    proc = run("render", str(path), "-o", str(tmp_path / "o.png"))
    assert proc.returncode == 2
    assert proc.stderr.splitlines() == [
        f"polyshade: error: {path}: 1 vertex has non-finite coordinates (NaN or Inf; "
        "--drop-invalid drops the faces that use them)"]


@pytest.mark.parametrize("last_row", ["1 1 1 0 0", "1 1 1", "1 1 1 0"])
def test_truncated_colour_ply_has_no_trimesh_log_line(tmp_path, last_row):
    """trimesh logs 'unable to convert colors!' on these; only the error line is printed."""
    path = tmp_path / "c.ply"
    header = PLY_TRIANGLE_HEADER.format(
        extra="property uchar red\nproperty uchar green\nproperty uchar blue\n", faces=1,
        index="int").replace("vertex 3", "vertex 4")
    path.write_text(header + "0 0 0 255 0 0\n1 0 0 0 255 0\n0 1 0 0 0 255\n" + last_row + "\n")
    proc = run("render", str(path), "-o", str(tmp_path / "o.png"))
    assert proc.returncode == 2
    assert proc.stderr.splitlines() == [
        f"polyshade: error: {path}: header declares 4 vertices, file has 3"]


NORMAL_PLY = PLY_TRIANGLE_HEADER.format(
    extra="property float nx\nproperty float ny\nproperty float nz\n", faces=1, index="int")


@pytest.mark.parametrize("name, text, count", [
    ("n.ply", NORMAL_PLY + "0 0 0 0 0 inf\n1 0 0 0 0 1\n0 1 0 0 0 1\n3 0 1 2\n", 1),
    ("n2.ply", NORMAL_PLY + "0 0 0 nan 0 1\n1 0 0 0 -inf 1\n0 1 0 0 0 1\n3 0 1 2\n", 2),
    ("n.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nvn 0 0 inf\nf 1//1 2//1 3//1\n", 3),
    ("n2.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nvn 0 0 1\nvn nan 0 1\nf 1//1 2//2 3//1\n", 1),
])
def test_non_finite_stored_normals_are_computed_with_one_warning(tmp_path, name, text, count):
    """Stored normals with NaN or Inf are replaced by computed ones: one warning that counts
    them (also in the JSON report), no RuntimeWarning, and the image of the file without
    those normals."""
    path = tmp_path / name
    path.write_text(text)
    proc = run("render", str(path), "-o", str(tmp_path / "o.png"), "--json",
               "--resolution", "32,24")
    noun = "normal is" if count == 1 else "normals are"
    warning = f"{path}: {count} stored vertex {noun} not finite; computed instead"
    assert proc.returncode == 0, proc.stderr
    assert proc.stderr.splitlines()[:-1] == [f"polyshade: warning: {warning}"]
    assert proc.stderr.splitlines()[-1].startswith("wrote ")
    assert json.loads(proc.stdout)["warnings"] == [warning]
    recomputed = run("render", str(path), "-o", str(tmp_path / "r.png"), "--resolution",
                     "32,24", "--recompute-normals")
    assert recomputed.returncode == 0
    if count == 3:  # every stored normal is unusable: the same image as computed normals
        assert (tmp_path / "o.png").read_bytes() == (tmp_path / "r.png").read_bytes()


def test_camera_direction_and_zoom_from_a_scene_file_or_the_command_line(tmp_path, sphere):
    """The scene file's [camera] direction and zoom_factor give the image the options give,
    and --camera-direction replaces a file's position (its implied reset)."""
    scene = tmp_path / "s.toml"
    scene.write_text(f'[[object]]\nmesh = "{sphere}"\n[camera]\ndirection = [-1, -1, -1]\n'
                     'zoom_factor = 1.5\n[render]\nresolution = [48, 36]\n')
    from_file, from_options = tmp_path / "file.exr", tmp_path / "options.exr"
    assert run("render", str(scene), "-o", str(from_file), "--quiet").returncode == 0
    assert run("render", str(sphere), "-o", str(from_options), "--resolution", "48,36",
               "--camera-direction", "-1,-1,-1", "--camera-zoom-factor", "1.5",
               "--quiet").returncode == 0
    assert from_file.read_bytes() == from_options.read_bytes()
    placed = tmp_path / "placed.toml"
    placed.write_text(f'[[object]]\nmesh = "{sphere}"\n[camera]\nposition = [0, 0, 9]\n'
                      '[render]\nresolution = [48, 36]\n')
    replaced = tmp_path / "replaced.exr"
    assert run("render", str(placed), "-o", str(replaced), "--camera-direction", "-1,-1,-1",
               "--camera-zoom-factor", "1.5", "--quiet").returncode == 0
    assert replaced.read_bytes() == from_options.read_bytes()


@pytest.mark.parametrize("words, cword, expected", [
    ("polyshade com", 1, "plain,compare"),
    ("polyshade render --sh", 2, "plain,--shading"),
    ("polyshade render x.ply --fps-eval d", 4, "plain,direct"),
    ("polyshade render x.ply --shading flat,go", 4, "plain,flat,gouraud"),
])
def test_shell_completion_offers_commands_options_and_choices(words, cword, expected):
    """docs/usage.md's shell completion (click's, through polyshade's own entry point): the
    script it prints, and the completions of a command, an option and a choice."""
    env = dict(os.environ, _POLYSHADE_COMPLETE="bash_source")
    script = subprocess.run([sys.executable, "-m", "polyshade_cli"], env=env,
                            capture_output=True, text=True, timeout=60)
    assert script.returncode == 0 and "_polyshade_completion()" in script.stdout
    env.update(_POLYSHADE_COMPLETE="bash_complete", COMP_WORDS=words, COMP_CWORD=str(cword))
    proc = subprocess.run([sys.executable, "-m", "polyshade_cli"], env=env,
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0 and proc.stdout.splitlines() == [expected]


def test_study_writes_into_the_checkouts_docs_or_asks_for_a_folder(tmp_path, monkeypatch):
    """``polyshade study`` defaults to the docs/study of the checkout it runs from, whatever
    the working folder; run from no checkout (an installed package) it needs -o."""
    import polyshade_cli.cli.study as study

    root = REPO
    assert study.checkout_study_folder(Path(study.__file__)) == root / "docs" / "study"
    installed = tmp_path / "site-packages" / "polyshade_cli" / "cli" / "study.py"
    assert study.checkout_study_folder(installed) is None
    monkeypatch.setattr(study, "checkout_study_folder", lambda module: None)
    proc = run_cli("study", "--quick", cwd=tmp_path)
    assert proc.returncode == 2 and proc.stderr.splitlines() == [
        "polyshade: error: -o/--output: required, polyshade runs from no source checkout "
        "(whose docs/study is the default) (try 'polyshade study --help')"]
    assert not (tmp_path / "docs").exists()
