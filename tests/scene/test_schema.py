"""The settings schema and the method registry: one declaration feeds the command line, the
scene files and the overrides; a method registered at run time renders through the CLI."""

from __future__ import annotations

import io
import json
from contextlib import redirect_stderr, redirect_stdout
from fractions import Fraction
from pathlib import Path

import numpy as np
import OpenImageIO as oiio
import pytest
from conftest import write_obj

from polyshade_cli import shapes
from polyshade_cli.cli import main
from polyshade_cli.cli.render import render as render_command
from polyshade_cli.errors import InputError
from polyshade_cli.io.image import srgb8
from polyshade_cli.scene import schema, sections
from polyshade_cli.scene.model import (
    CameraSettings,
    Material,
    RenderSettings,
    Scene,
    SceneObject,
)
from polyshade_cli.shading import METHODS, ShadingMethod, register
from polyshade_cli.study import plots


def run_main(argv: list[str]) -> tuple[int, str, str]:
    """Exit status, stderr and stdout of one in-process command."""
    err, out = io.StringIO(), io.StringIO()
    with redirect_stderr(err), redirect_stdout(out), pytest.raises(SystemExit) as exit_info:
        main(argv)
    return exit_info.value.code, err.getvalue(), out.getvalue()


@pytest.fixture(scope="module")
def sphere(tmp_path_factory) -> Path:
    v, f, _ = shapes.icosphere(2)
    return write_obj(tmp_path_factory.mktemp("mesh") / "sphere.obj", v, f)


def read_pixels(path: Path) -> np.ndarray:
    image = oiio.ImageInput.open(str(path))
    pixels = image.read_image(format=image.spec().format)
    image.close()
    return pixels


# --- one declaration ---------------------------------------------------------------------------


def test_every_flag_of_the_schema_is_an_option_of_render_and_nothing_else_is():
    options = {p.name: p for p in render_command.params}
    declared = {s.name: s for s in schema.SETTINGS if s.flag is not None}
    assert set(options) - {"inputs", "output"} == set(declared)
    for name, setting in declared.items():
        assert setting.flag in options[name].opts
        assert options[name].help == schema.help_text(setting)


def test_help_shows_the_models_defaults():
    """The defaults in the help are the scene model's (declared once, in the dataclasses)."""
    helps = {s.name: schema.help_text(s) for s in schema.SETTINGS}
    defaults = RenderSettings()
    assert helps["resolution"].endswith(f"[{defaults.width},{defaults.height}].")
    assert helps["crease_angle"].endswith("[60].") and defaults.crease_angle == 60.0
    assert helps["shading"].endswith("the lists add up [phong].")
    assert helps["ambient"].endswith("[0.1,0.1,0.1].")
    assert helps["camera_view_angle"].endswith(f"[{CameraSettings().view_angle:g}].")
    shown = schema.BY_NAME["fast_phong_tolerance"].shown_default
    assert float(Fraction(shown)) == defaults.fast_phong_tolerance
    assert helps["no_background"] == schema.BY_NAME["no_background"].help  # flags: none


def test_every_scene_file_key_of_the_schema_is_read(tmp_path):
    """Each [render], [camera] and material key of the schema is accepted with a good value
    and refused with a bad one, naming the key."""
    (tmp_path / "m.obj").write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
    good = {schema.Number: "1", schema.Vector: "[0.5, 0.25, 1]", schema.Flag: "true",
            schema.Resolution: "[8, 6]", schema.Integer: "2"}
    for section in ("render", "camera", "material"):
        for key, setting in schema.in_file(section).items():
            kind = setting.kind
            if isinstance(kind, schema.Choice):
                value = f'"{kind.options[-1]}"'
            elif isinstance(kind, schema.Method):
                value = '"flat"'
            else:
                value = good[type(kind)]
            table = f"[{section}]\n{key} = {value}\n" if section != "material" else ""
            obj = '[[object]]\nmesh = "m.obj"\n'
            obj += f"material = {{ {key} = {value} }}\n" if section == "material" else ""
            path = tmp_path / f"{section}-{key}.toml"
            path.write_text(table + obj)
            scene = sections.load_scene(path, METHODS)
            where = {"render": scene.render, "camera": scene.camera,
                     "material": scene.objects[0].material}[section]
            field = setting.field if setting.field != "resolution" else "width"
            expected = {schema.Number: 1.0, schema.Vector: (0.5, 0.25, 1.0), schema.Flag: True,
                        schema.Resolution: 8, schema.Integer: 2}.get(type(kind), value.strip('"'))
            assert getattr(where, field) == expected, key
            path.write_text(table.replace(value, '"bad value"') + obj.replace(value, '"bad"'))
            with pytest.raises(InputError, match=key):
                sections.load_scene(path, METHODS)


def test_overrides_come_from_the_schema():
    scene = Scene(objects=(SceneObject(mesh=Path("a.ply"), shading="flat"),))
    out = schema.apply_overrides(scene, {"resolution": (10, 20), "no_background": True,
                                         "fast_phong_eval": "forward-difference",
                                         "camera_view_angle": 12.0, "up": "+Z",
                                         "ambient": (0.2, 0.2, 0.2), "threads": 3})
    assert (out.render.width, out.render.height, out.render.transparent) == (10, 20, True)
    assert out.render.fast_phong_eval == "forward-difference"
    assert (out.camera.view_angle, out.camera.up, out.ambient) == (12.0, "+Z", (0.2,) * 3)
    assert out.objects[0].shading == "flat"  # --shading not given: the object keeps its own
    assert out.render.threads == RenderSettings().threads  # a run setting changes no scene


# --- combinations ------------------------------------------------------------------------------


@pytest.mark.parametrize("options, suffix, needle", [
    (["--bit-depth", "16"], ".exr",
     "--bit-depth: applies to .png, .tif, .tiff outputs only, not .exr"),
    (["--png-compression", "9"], ".exr",
     "--png-compression: applies to .png outputs only, not .exr"),
    (["--quality", "50"], ".png", "--quality: applies to .jpg, .jpeg outputs only, not .png"),
    (["--bit-depth", "16"], ".jpg",
     "--bit-depth: applies to .png, .tif, .tiff outputs only, not .jpg"),
    (["--no-background"], ".jpeg",
     "{out}: a JPEG has no alpha channel for a transparent background (write a PNG, or "
     "give a background)"),
    (["--background", "1,0,0", "--no-background"], ".png",
     "--background: cannot be combined with --no-background"),
    (["--camera-direction", "1,0,0", "--camera-position", "1,1,1"], ".png",
     "--camera-position: cannot be combined with --camera-direction"),
])
def test_contradicting_options_exit_2_with_one_line(tmp_path, sphere, options, suffix, needle):
    out = tmp_path / f"x{suffix}"
    code, err, _ = run_main(["render", str(sphere), "-o", str(out), *options])
    assert code == 2
    assert err.splitlines() == [f"polyshade: error: {needle.replace('{out}', str(out))}"]
    assert not out.exists()


def test_bit_depth_8_with_exr_changes_nothing_and_is_accepted(tmp_path, sphere):
    out = tmp_path / "x.exr"
    code, err, _ = run_main(["render", str(sphere), "-o", str(out), "--bit-depth", "8",
                             "--resolution", "16,12", "--quiet"])
    assert (code, err) == (0, "") and out.is_file()


def test_a_method_option_without_its_method_is_a_warning(tmp_path, sphere):
    out = tmp_path / "x.png"
    code, err, stdout = run_main(["render", str(sphere), "-o", str(out), "--fps-eval",
                                  "forward-difference", "--resolution", "16,12", "--json"])
    assert code == 0
    warning = "--fps-eval: ignored, it applies to --shading fast-phong only"
    assert err.splitlines()[0] == f"polyshade: warning: {warning}"
    assert json.loads(stdout)["warnings"] == [warning]
    code, err, _ = run_main(["render", str(sphere), "-o", str(out), "--fps-eval",
                             "forward-difference", "--shading", "fast-phong",
                             "--resolution", "16,12", "--quiet"])
    assert (code, err) == (0, "")


def test_choices_are_case_insensitive_on_the_command_line(tmp_path, sphere):
    a, b = tmp_path / "a.png", tmp_path / "b.png"
    base = ["render", str(sphere), "--resolution", "24,18", "--quiet"]
    assert run_main([*base, "-o", str(a), "--shading", "Phong", "--up", "y"])[0] == 0
    assert run_main([*base, "-o", str(b), "--shading", "phong", "--up", "+Y"])[0] == 0
    assert a.read_bytes() == b.read_bytes()


def test_help_shows_each_command_summary_whole():
    code, _, out = run_main(["--help"])
    assert code == 0
    assert "Render meshes or scene files into PNG or EXR images." in out
    assert "Measure every method's speed against its accuracy (docs/study)." in out
    assert "..." not in out.split("Commands:")[1]


# --- the method registry -----------------------------------------------------------------------

TOON = (0.5, 0.25, 0.0)


def shade_toon(frags, mesh, camera, lighting, material, options):
    """A throw-away method: one colour everywhere, and a report of its pixels."""
    colors = np.empty((3, len(frags.face)), dtype=np.float32)
    colors[:] = np.array(TOON, dtype=np.float32)[:, None]
    return colors, {"pixels": len(frags.face)}


def toon_problem(settings, material):
    return "--shading toon needs ka = 1" if material.ka != 1.0 else None


@pytest.fixture
def toon():
    method = register(ShadingMethod(name="toon", kernel=shade_toon, color="tab:orange",
                                    problem=toon_problem))
    yield method
    del METHODS["toon"]


def test_register_refuses_taken_names_and_unknown_options():
    with pytest.raises(ValueError, match="taken"):
        register(ShadingMethod(name="phong", kernel=shade_toon, color="k"))
    with pytest.raises(ValueError, match="taken"):  # the JSON report's own key
        register(ShadingMethod(name="camera", kernel=shade_toon, color="k"))
    with pytest.raises(ValueError, match="RenderSettings"):
        register(ShadingMethod(name="typo", kernel=shade_toon, color="k",
                               options=("fast_phong_tolerence",)))
    assert "typo" not in METHODS and "camera" not in METHODS


def test_a_registered_method_renders_through_the_cli(tmp_path, sphere, toon):
    out = tmp_path / "toon.png"
    code, err, stdout = run_main(["render", str(sphere), "-o", str(out), "--shading", "toon",
                                  "--resolution", "32,24", "--json", "--quiet"])
    assert (code, err) == (0, "")
    report = json.loads(stdout)
    assert report["shading"] == "toon"
    pixels = read_pixels(out).reshape(-1, 3)
    drawn = pixels.any(axis=1)
    assert report["toon"] == {"pixels": int(drawn.sum())} and drawn.sum() > 100
    expected = srgb8(np.array(TOON, dtype=np.float32))
    assert (pixels[drawn] == expected).all()
    scene = tmp_path / "toon.toml"
    scene.write_text(f'[render]\nshading = "toon"\nresolution = [32, 24]\n'
                     f'[[object]]\nmesh = "{sphere}"\n')
    assert run_main(["render", str(scene), "-o", str(tmp_path / "s.png"), "--quiet"])[0] == 0
    assert (tmp_path / "s.png").read_bytes() == out.read_bytes()
    row = {"scene": "s", "width": 32, "height": 24, "method": "toon", "triangles": 320}
    assert plots.by_method([row], "s")["toon"] == [row]  # the study's plots list it too


def test_a_method_refuses_before_anything_is_written(tmp_path, sphere, toon):
    """Its ``validate`` runs for every input before the first image is written."""
    scene = tmp_path / "second.toml"
    scene.write_text(f'[render]\nshading = "toon"\n[[object]]\nmesh = "{sphere}"\n'
                     "material = { ka = 0.5 }\n")
    code, err, _ = run_main(["render", str(sphere), str(scene), "-o",
                             str(tmp_path / "{model}.png"), "--resolution", "16,12"])
    assert code == 2
    assert err.splitlines() == ["polyshade: error: --shading toon needs ka = 1"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["second.toml"]


def test_fast_phong_refuses_the_phong_specular_model_before_rendering(tmp_path, sphere):
    first = tmp_path / "first.obj"
    first.write_bytes(sphere.read_bytes())
    scene = tmp_path / "second.toml"
    scene.write_text(f'[render]\nshading = "fast-phong"\nspecular_model = "phong"\n'
                     f'[[object]]\nmesh = "{sphere}"\n')
    code, err, _ = run_main(["render", str(first), str(scene), "-o",
                             str(tmp_path / "{model}.png")])
    assert code == 2 and "--specular-model blinn" in err and len(err.splitlines()) == 1
    assert not list(tmp_path.glob("*.png"))
    assert METHODS["fast-phong"].problem(RenderSettings(specular_model="phong"),
                                         Material(ks=0.0)) is None  # no specular term


def test_camera_errors_come_before_any_image_is_written(tmp_path, sphere):
    """A camera that cannot be built for the second input refuses the whole run: looking
    straight down the world's up axis leaves no view-up."""
    first = tmp_path / "a.obj"
    first.write_bytes(sphere.read_bytes())
    second = tmp_path / "b.toml"
    second.write_text(f'[camera]\nposition = [0, 5, 0]\nfocal_point = [0, 0, 0]\n'
                      f'[[object]]\nmesh = "{sphere}"\n')
    code, err, _ = run_main(["render", str(first), str(second), "-o",
                             str(tmp_path / "{model}.png"), "--resolution", "16,12"])
    assert code == 2
    assert err.splitlines() == ["polyshade: error: --camera-view-up / [camera] view_up: is "
                                "parallel to the view direction"]
    assert not list(tmp_path.glob("*.png"))


def test_background_on_the_command_line_overrides_a_transparent_scene(tmp_path, sphere):
    scene = tmp_path / "clear.toml"
    scene.write_text(f'[render]\nno_background = true\nresolution = [16, 12]\n'
                     f'[[object]]\nmesh = "{sphere}"\nscale = 0.01\n')
    out = tmp_path / "x.png"
    assert run_main(["render", str(scene), "-o", str(out), "--background", "1,0,0",
                     "--quiet"])[0] == 0
    pixels = read_pixels(out)
    assert pixels.shape == (12, 16, 3) and tuple(pixels[0, 0]) == (255, 0, 0)


@pytest.mark.parametrize("source", ["flags", "scene"])
def test_max_samples_bounds_a_renders_work_from_the_flags_or_a_scene_file(tmp_path, sphere,
                                                                          source):
    """Pixels x N x N samples over --max-samples is refused up front (exit 2, one line naming
    the option, nothing written), whether --samples and --resolution come from the command
    line or a scene file; the bound is inclusive, and raising it renders."""
    if source == "flags":
        args = [str(sphere), "--samples", "4", "--resolution", "64,64"]
    else:
        scene = tmp_path / "s.toml"
        scene.write_text(f'[render]\nsamples = 4\nresolution = [64, 64]\n'
                         f'[[object]]\nmesh = "{sphere.as_posix()}"\n')
        args = [str(scene)]
    out = tmp_path / "a.png"
    samples = 64 * 64 * 4 * 4
    code, err, _ = run_main(["render", *args, "-o", str(out), "--max-samples",
                             str(samples - 1)])
    assert code == 2 and err.count("\n") == 1 and not out.exists()
    assert f"64x64 pixels of 4x4 samples is {samples:,} samples, more than --max-samples" in err
    code, err, _ = run_main(["render", *args, "-o", str(out), "--max-samples", str(samples),
                             "--quiet"])
    assert code == 0 and out.exists()


def test_the_default_max_samples_refuses_16x16_samples_at_4096x4096(tmp_path, sphere):
    """The fuzz campaign's render (4.3 G samples, minutes of work) is refused at once by
    default; the largest image --max-pixels allows at 2 x 2 samples is not."""
    bound = schema.BY_NAME["max_samples"].default
    assert bound == schema.BY_NAME["max_pixels"].default * 2 * 2
    code, err, _ = run_main(["render", str(sphere), "-o", str(tmp_path / "a.png"),
                             "--samples", "16", "--resolution", "4096,4096"])
    assert code == 2 and f"--max-samples {bound:,}" in err
    assert not (tmp_path / "a.png").exists()
