"""``--shading auto``: every pixel within the tolerance of the Phong image, for any mesh,
camera, lights and material; the methods it must choose where the answer is known; its
options, report, data channel and method maps.

The property tests lower ``MIN_PIXELS`` and ``MIN_SHARE`` to nothing and let every split
pay, so that the bounds decide every triangle of their small images (with the defaults,
small triangles take Phong without a bound, which is exact).
"""

from __future__ import annotations

import json
from contextlib import contextmanager
from dataclasses import replace
from pathlib import Path

import numpy as np
import OpenImageIO as oiio
import pytest
from conftest import REPO, examples, shared, write_obj
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from inprocess import run_cli

from polyshade_cli import shapes
from polyshade_cli.library.compose import METHOD_CODES, TABLEAU, render_scene
from polyshade_cli.scene.model import (
    CameraSettings,
    Light,
    Material,
    RenderSettings,
    Scene,
    SceneObject,
)
from polyshade_cli.shading import METHODS
from polyshade_cli.shading.auto import kernel as auto

LEVEL = 1.0 / 255.0


@contextmanager
def every_triangle_bounded():
    """Let the bounds decide every triangle, however few its pixels, whatever the split
    costs."""
    saved = auto.MIN_PIXELS, auto.MIN_SHARE, auto.split_pays
    auto.MIN_PIXELS, auto.MIN_SHARE, auto.split_pays = 1, 0.0, lambda *_: True
    try:
        yield
    finally:
        auto.MIN_PIXELS, auto.MIN_SHARE, auto.split_pays = saved


@contextmanager
def splits_always_pay():
    """Keep every cheaper method the bounds allow, whether or not splitting the fragments
    would pay (``split_pays``): the choice itself under test."""
    saved = auto.split_pays
    auto.split_pays = lambda *_: True
    try:
        yield
    finally:
        auto.split_pays = saved


def render(mesh: Path, shading: str, material: Material, lights, camera: CameraSettings,
           size: int = 96, **settings):
    """The render of one mesh with ``shading``."""
    scene = Scene(objects=(SceneObject(mesh=mesh, material=material),),
                  render=RenderSettings(width=size, height=size, shading=shading, **settings),
                  camera=camera, lights=tuple(lights))
    return render_scene(scene)


def largest_difference_levels(a, b) -> float:
    """The largest difference of two renders' colour channels, in 8-bit levels."""
    return float(np.abs(a.image[..., :3] - b.image[..., :3]).max()) / LEVEL


def write_mesh(folder: Path, kind: str, detail: int, noise: float, colors: bool,
               seed: int) -> Path:
    """A test mesh: a coarse or fine sphere, a torus, a cube, or a near-planar (``noise``)
    height field, with random vertex colours if ``colors``."""
    rng = np.random.default_rng(seed)
    if kind == "sphere":
        v, f, _ = shapes.icosphere(detail)
    elif kind == "torus":
        v, f, _ = shapes.torus(n_major=6 + 6 * detail, n_minor=4 + 4 * detail)
    elif kind == "cube":
        v, f = shapes.cube()
    else:
        n = 2 + 2 * detail
        x, y = np.meshgrid(np.linspace(-1, 1, n), np.linspace(-1, 1, n))
        v = np.stack([x.ravel(), y.ravel(), rng.normal(0.0, noise, x.size)], axis=1)
        f = shapes.grid_triangles(np.arange(n * n).reshape(n, n))
    path = folder / f"{kind}-{detail}-{seed}.obj"
    lines = [f"v {p[0]!r} {p[1]!r} {p[2]!r}" + (" {!r} {!r} {!r}".format(*rng.random(3))
                                                 if colors else "")
             for p in np.asarray(v, dtype=float).tolist()]
    lines += ["f " + " ".join(str(int(i) + 1) for i in face) for face in f]
    path.write_text("\n".join(lines) + "\n")
    return path


# light colours mostly ordinary, sometimes bright (float32 rounding noise then shows)
color_st = st.one_of(st.tuples(*[st.floats(0.2, 1.2)] * 3),
                     st.tuples(*[st.floats(0.2, 1.2)] * 2, st.floats(10, 1e4)))
lights_st = st.lists(st.one_of(
    st.builds(lambda d, c: Light("directional", d, c),
              st.tuples(*[st.floats(-1, 1)] * 3).filter(lambda d: np.linalg.norm(d) > 0.1),
              color_st),
    st.builds(lambda p, c, a: Light("point", p, c, a),
              st.tuples(*[st.floats(-6, 6)] * 3), color_st,
              st.sampled_from([(1.0, 0.0, 0.0), (0.6, 0.05, 0.01), (0.2, 0.5, 0.3)]))),
    min_size=1, max_size=2)


@settings(max_examples=examples(150), deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(kind=st.sampled_from(["sphere", "torus", "cube", "field"]),
       detail=st.integers(0, 2), noise=st.sampled_from([0.0, 1e-3, 0.05, 0.3]),
       colors=st.booleans(), seed=st.integers(0, 2**16), lights=lights_st,
       ka=st.floats(0, 1), kd=st.floats(0, 1), ks=st.sampled_from([0.0, 0.3, 1.0]),
       ns=st.one_of(st.floats(1, 500), st.floats(0.05, 1), st.floats(500, 1e5)),
       tolerance=st.floats(0.1, 8),
       orthographic=st.booleans(), azimuth=st.floats(0, 360), elevation=st.floats(-70, 70),
       zoom=st.sampled_from([1.0, 2.5]), perspective_correct=st.booleans(),
       specular_model=st.sampled_from(["blinn", "phong"]),
       crease=st.sampled_from([30.0, 60.0, 180.0]))
def test_auto_is_within_its_tolerance_of_phong_at_every_pixel(
        tmp_path, kind, detail, noise, colors, seed, lights, ka, kd, ks, ns, tolerance,
        orthographic, azimuth, elevation, zoom, perspective_correct, specular_model, crease):
    """Coarse and fine, curved and near-planar meshes, vertex colours, orthographic and
    perspective cameras, directional and attenuated point lights (some bright), ns from
    0.05 to 10^5, both specular models and interpolations: auto within L levels of Phong
    at every pixel."""
    mesh = write_mesh(tmp_path, kind, detail, noise, colors, seed)
    material = Material(color=(0.9, 0.7, 0.5), ka=ka, kd=kd, ks=ks, ns=ns)
    camera = CameraSettings(orthographic=orthographic, azimuth=azimuth, elevation=elevation,
                            zoom=zoom)
    options = dict(tolerance=tolerance, perspective_correct=perspective_correct,
                   specular_model=specular_model, crease_angle=crease)
    with every_triangle_bounded():
        chosen = render(mesh, "auto", material, lights, camera, **options)
    exact = render(mesh, "phong", material, lights, camera, **options)
    assert largest_difference_levels(chosen, exact) <= tolerance


@pytest.fixture
def sphere_meshes(tmp_path):
    """A coarse (80 triangles) and a fine (5120) icosphere with their normals."""
    out = {}
    for name, level in (("coarse", 1), ("fine", 4)):
        v, f, n = shapes.icosphere(level)
        out[name] = write_obj(tmp_path / f"{name}.obj", v, f, n)
    return out


def test_a_cube_under_a_directional_light_seen_orthographically_is_all_flat(tmp_path):
    """Its faces are planes of constant illumination: flat shading is exact, and chosen for
    every triangle (the image equals Phong's)."""
    v, f = shapes.cube()
    mesh = write_obj(tmp_path / "cube.obj", v, f)
    camera = CameraSettings(orthographic=True, azimuth=30.0, elevation=25.0)
    lights = [Light("directional", (0.3, 0.8, 0.5))]
    chosen = render(mesh, "auto", Material(), lights, camera, size=128)
    report = chosen.shading_reports["auto"]
    assert report["triangles.flat"] > 0
    assert report["triangles.gouraud"] == report["triangles.phong"] == 0
    assert largest_difference_levels(
        chosen, render(mesh, "phong", Material(), lights, camera, size=128)) < 0.01


def test_a_coarse_sphere_keeps_phong_around_a_tight_highlight(tmp_path, sphere_meshes):
    """ns = 300 under a near point light on an 80-triangle sphere: the brightest pixels are
    Phong's (the highlight falls between vertices, where Gouraud would miss it)."""
    material = Material(ks=0.8, ns=300.0)
    lights = [Light("point", (1.2, 1.2, 2.0))]
    out = tmp_path / "coarse.exr"
    proc = run_cli("render", str(sphere_meshes["coarse"]), "-o", str(out), "--shading",
                   "auto", "--resolution", "128,128", "--material", "ks=0.8,ns=300",
                   "--light", "point:1.2,1.2,2.0", "--aov", "method", "--quiet")
    assert (proc.returncode, proc.stderr) == (0, "")
    image = oiio.ImageBuf(str(out))
    spec = image.spec()
    pixels = image.get_pixels(oiio.FLOAT)
    method = pixels[..., spec.channelnames.index("method")]
    luminance = pixels[..., :3].sum(axis=2)
    brightest = luminance >= np.quantile(luminance[method >= 0], 0.995)
    assert (method[brightest] == METHOD_CODES["phong"]).all()
    exact = render(sphere_meshes["coarse"], "phong", material, lights, CameraSettings(),
                   size=128)
    assert exact.image[..., :3].max() > 0.9  # there is a highlight to keep


def test_a_fine_diffuse_sphere_takes_gouraud_almost_everywhere(sphere_meshes):
    """5120 triangles, no specular term, 512x512: the bounds give the lit side to Gouraud,
    the unlit side (ambient only, constant) to flat; Phong keeps the silhouette's small
    triangles. (With Phong at a tenth of the pixels the split would not pay in NumPy, and
    ``split_pays`` gives them all to Phong.)"""
    with splits_always_pay():
        report = render(sphere_meshes["fine"], "auto", Material(ks=0.0),
                        [Light("directional", (0.3, 0.8, 0.5))], CameraSettings(),
                        size=512).shading_reports["auto"]
    pixels = {name: report[f"pixels.{name}"] for name in auto.LADDER}
    assert pixels["gouraud"] > 0.7 * sum(pixels.values())
    assert pixels["gouraud"] + pixels["flat"] > 0.85 * sum(pixels.values())


def test_each_pixel_is_the_method_its_channel_names_bit_for_bit(sphere_meshes):
    """The ``method`` data channel names, at each pixel, the method whose own image auto's
    equals there: flat, Gouraud and Phong run on their pixels only, unchanged."""
    def shaded(shading: str):
        return render(sphere_meshes["fine"], shading, Material(), [], CameraSettings(),
                      size=256, tolerance=2.0, aov=("method",))

    with splits_always_pay():
        chosen = shaded("auto")
    method = dict(chosen.channels)["method"]
    used = set()
    for name in ("flat", "gouraud", "phong"):
        mine = method == METHOD_CODES[name]
        if mine.any():
            used.add(name)
        assert (chosen.image[mine][:, :3] == shaded(name).image[mine][:, :3]).all(), name
    assert used == {"flat", "gouraud", "phong"}


def test_the_json_report_counts_triangles_pixels_and_reasons(tmp_path, sphere_meshes):
    """``auto`` in each image's record: pixels summing to the pixels drawn, triangles to the
    triangles drawn, and the reasons to the triangles."""
    proc = run_cli("render", str(sphere_meshes["fine"]), "-o", str(tmp_path / "{view}.exr"),
                   "--shading", "auto", "--resolution", "256,256", "--turntable", "2",
                   "--no-background", "--json", "--quiet")
    assert (proc.returncode, proc.stderr) == (0, "")
    for record in json.loads(proc.stdout)["renders"]:
        report = record["auto"]
        assert set(report) == {"triangles", "pixels", "reasons"}
        assert set(report["pixels"]) == set(report["triangles"]) == set(auto.LADDER)
        assert set(report["reasons"]) == set(auto.REASONS)
        buf = oiio.ImageBuf(record["output"])
        alpha = buf.get_pixels(oiio.FLOAT)[..., 3]
        assert sum(report["pixels"].values()) == int((alpha > 0).sum())
        assert sum(report["reasons"].values()) == sum(report["triangles"].values()) > 0


def test_debug_methods_writes_a_map_beside_each_image(tmp_path):
    """``--debug-methods``: NAME.methods.png beside NAME.png, the cube's pixels all in
    flat's grey for auto, in Phong's green for phong, the background black; listed in the
    report's outputs. With samples it follows the shading's choice too."""
    v, f = shapes.cube()
    mesh = write_obj(tmp_path / "cube.obj", v, f)
    proc = run_cli("render", str(mesh), "-o", str(tmp_path / "out" / "{shading}.png"),
                   "--shading", "auto,phong", "--camera-orthographic", "--light",
                   "directional:0.3,0.8,0.5", "--resolution", "128,128", "--samples", "2",
                   "--debug-methods", "--json", "--quiet")
    assert (proc.returncode, proc.stderr) == (0, "")
    outputs = json.loads(proc.stdout)["outputs"]
    assert [Path(o).name for o in outputs] == ["auto.png", "auto.methods.png", "phong.png",
                                               "phong.methods.png"]
    for name, colour in (("auto", TABLEAU[METHODS["flat"].color]),
                         ("phong", TABLEAU[METHODS["phong"].color])):
        pixels = oiio.ImageBuf(str(tmp_path / "out" / f"{name}.methods.png")).get_pixels(
            oiio.UINT8)
        drawn = pixels.any(axis=2)
        assert 0 < drawn.sum() < drawn.size
        assert (pixels[drawn] == colour).all(), name


@pytest.mark.parametrize("args, message", [
    (["--shading", "phong", "--tolerance", "1"],
     "--tolerance: applies to --shading fast-phong or --shading auto only"),
    (["--shading", "flat,gouraud", "-o", "{shading}.png", "--tolerance", "2"],
     "--tolerance: applies to"),
    (["--shading", "auto", "--tolerance", "1", "--fps-tolerance", "0.01"],
     "--tolerance: cannot be combined with --fps-tolerance"),
    (["--shading", "auto", "--tolerance", "-1"], "--tolerance"),
    (["--shading", "auto", "--tolerance", "nan"], "--tolerance"),
])
def test_bad_tolerances_are_refused_with_one_line(tmp_path, sphere_meshes, args, message):
    """Exit 2, one line naming the option, nothing written."""
    out = tmp_path / "out.png"
    args = [a if a != "{shading}.png" else str(tmp_path / a) for a in args]
    if "-o" not in args:
        args = ["-o", str(out), *args]
    proc = run_cli("render", str(sphere_meshes["coarse"]), *args, "--resolution", "32,32")
    assert proc.returncode == 2
    assert proc.stderr.count("\n") == 1 and message in proc.stderr
    assert list(tmp_path.glob("*.png")) == []


def test_a_scene_file_with_tolerance_and_fps_tolerance_is_refused(tmp_path, sphere_meshes):
    """One of the two: tolerance is fast-phong's fallback tolerance in levels."""
    scene = tmp_path / "scene.toml"
    scene.write_text(f'[render]\nshading = "fast-phong"\ntolerance = 1\nfps_tolerance = 0.01\n'
                     f'[[object]]\nmesh = "{sphere_meshes["coarse"].as_posix()}"\n')
    proc = run_cli("render", str(scene), "-o", str(tmp_path / "out.png"))
    assert proc.returncode == 2 and proc.stderr.count("\n") == 1
    assert "tolerance" in proc.stderr and "fps_tolerance" in proc.stderr
    assert not (tmp_path / "out.png").exists()


def test_tolerance_is_fast_phongs_fallback_tolerance_in_levels(tmp_path, sphere_meshes):
    """``--shading fast-phong --tolerance L`` writes the bytes of ``--fps-tolerance
    L/255``; the report's fallbacks differ from the default's where L does."""
    outputs = {}
    for name, option in (("levels", ["--tolerance", "0.25"]),
                         ("fraction", ["--fps-tolerance", repr(0.25 / 255.0)])):
        outputs[name] = tmp_path / f"{name}.exr"
        proc = run_cli("render", str(sphere_meshes["fine"]), "-o", str(outputs[name]),
                       "--shading", "fast-phong", *option, "--resolution", "128,128",
                       "--quiet")
        assert (proc.returncode, proc.stderr) == (0, "")
    assert outputs["levels"].read_bytes() == outputs["fraction"].read_bytes()


def test_auto_pays_on_a_cad_mesh(tmp_path):
    """fandisk.obj at 1024x1024: flat shading takes nearly every pixel (mostly planar
    faces), within a level of Phong."""
    mesh = shared("fandisk.obj")
    chosen = render(mesh, "auto", Material(), [], CameraSettings(), size=1024)
    report = chosen.shading_reports["auto"]
    assert report["pixels.flat"] > 0.9 * sum(report[f"pixels.{m}"] for m in auto.LADDER)
    exact = render(mesh, "phong", Material(), [], CameraSettings(), size=1024)
    assert largest_difference_levels(chosen, exact) <= 1.0


def test_auto_with_several_objects_and_materials_stays_within_tolerance(tmp_path):
    """The still-life scene (four objects, a point light with attenuation, a directional
    fill) with every object auto, 2 x 2 samples a pixel: within a level of every object
    Phong, as it is, and with the sphere partly Gouraud's where the split is made to
    pay."""
    scene_file = REPO / "scenes" / "still-life.toml"
    from polyshade_cli.cli.plan import read_input

    scene = read_input(scene_file)
    scene = replace(scene, render=replace(scene.render, samples=2),
                    objects=tuple(replace(o, shading=None) for o in scene.objects))

    def shaded(shading: str):
        return render_scene(replace(scene, render=replace(scene.render, shading=shading)))

    exact = shaded("phong")
    assert largest_difference_levels(shaded("auto"), exact) <= 1.0
    with splits_always_pay():
        chosen = shaded("auto")
    assert largest_difference_levels(chosen, exact) <= 1.0
    assert chosen.shading_reports["auto"]["pixels.gouraud"] > 0


def test_the_split_pays_where_cheaper_methods_take_enough_pixels():
    """Flat everywhere, or flat with a little Phong, pays; Gouraud everywhere pays (no
    fragment to gather); with one light no mix of Gouraud and Phong repays gathering and
    scattering the fragments (as measured in NumPy); with four lights Phong costs more, and
    a Gouraud majority pays, from one threshold on."""
    assert auto.split_pays(np.array([1000, 0, 0]), 1000, 1)
    assert auto.split_pays(np.array([800, 0, 0]), 1000, 1)
    assert auto.split_pays(np.array([0, 1000, 0]), 1000, 1)
    assert not auto.split_pays(np.array([0, 0, 1000]), 1000, 1)
    shares = [round(1000 * c) for c in np.linspace(0.0, 0.99, 100)]
    assert not any(auto.split_pays(np.array([0, g, 1000 - g]), 1000, 1) for g in shares)
    pays = [auto.split_pays(np.array([0, g, 1000 - g]), 1000, 4) for g in shares]
    first = pays.index(True)
    assert 0 < first < 60 and all(pays[first:])


def exactly_grazing_cases(folder: Path):
    """Faces lit exactly at the terminator or at a zero specular cosine in float64, where
    the kernels' float32 cosines are noise of either sign (from an adversarial battery):
    a rotated cube lit along its rotated +Y normal (the side faces' N.L = 0; Blinn, ns 5),
    and a rotated plane whose R.V = 0 under the Phong model with ns = 0.1 ((1e-7)^0.1 is
    0.2)."""
    from polyshade_cli.pipeline.transform import object_transform

    turn = object_transform((0, 0, 0), (10, 20, 30), (1, 1, 1))[:3, :3]
    v, f = shapes.cube()
    cube = write_obj(folder / "cube.obj", v, f)
    yield (SceneObject(mesh=cube, rotate=(10, 20, 30), material=Material(ks=0.5, ns=5)),
           CameraSettings(orthographic=True, azimuth=30, elevation=20),
           Light("directional", tuple(turn @ [0.0, 1.0, 0.0])), "blinn")
    a = np.radians(30)
    view, light = turn @ [np.sin(a), 0, np.cos(a)], turn @ [np.cos(a), 0, np.sin(a)]
    square = np.array([[-1, -1, 0], [1, -1, 0], [1, 1, 0], [-1, 1, 0.0]]) @ turn.T
    plane = write_obj(folder / "plane.obj", square, [[0, 1, 2], [0, 2, 3]])
    yield (SceneObject(mesh=plane, material=Material(kd=0.5, ks=1.0, ns=0.1)),
           CameraSettings(orthographic=True, position=tuple(5 * view), focal_point=(0, 0, 0),
                          view_up=tuple(turn @ [0.0, 1.0, 0.0])),
           Light("directional", tuple(light)), "phong")


def test_faces_lit_exactly_at_grazing_are_not_taken_for_one_side(tmp_path):
    """The cosines' ranges are widened by the kernels' float32 noise before the gate, the
    ramp and the power's kink decide: auto stays within a level of Phong there (it was 9.8
    and 55 levels off when the bounds decided them in float64)."""
    for obj, camera, light, model in exactly_grazing_cases(tmp_path):
        images = {s: render_scene(Scene(objects=(obj,), camera=camera, lights=(light,),
                                        render=RenderSettings(width=128, height=128,
                                                              shading=s,
                                                              specular_model=model)))
                  for s in ("auto", "phong")}
        assert largest_difference_levels(images["auto"], images["phong"]) <= 1.0


def test_a_scene_files_tolerance_yields_to_the_command_lines_and_warns_where_unused(
        tmp_path, sphere_meshes):
    """``--fps-tolerance`` on the command line overrides a scene file's ``tolerance`` (the
    command line overrides the file, whichever name it uses); a file's ``tolerance`` with
    Phong only is one warning line, and the render goes on."""
    mesh = sphere_meshes["fine"].as_posix()
    loose = tmp_path / "loose.toml"
    loose.write_text(f'[render]\nshading = "fast-phong"\ntolerance = 200\n'
                     f'resolution = [128, 128]\n[[object]]\nmesh = "{mesh}"\n')
    reports = {}
    for name, extra in (("file", []), ("command line", ["--fps-tolerance", "1e-6"])):
        proc = run_cli("render", str(loose), "-o", str(tmp_path / "f.png"), "--json",
                       "--quiet", *extra)
        assert (proc.returncode, proc.stderr) == (0, "")
        reports[name] = json.loads(proc.stdout)["fast_phong"]["error_sampled"]
    assert reports["file"] == 0 < reports["command line"]
    unused = tmp_path / "unused.toml"
    unused.write_text(f'[render]\nshading = "phong"\ntolerance = 0.5\n'
                      f'resolution = [32, 32]\n[[object]]\nmesh = "{mesh}"\n')
    proc = run_cli("render", str(unused), "-o", str(tmp_path / "u.png"))
    assert proc.returncode == 0 and (tmp_path / "u.png").exists()
    warnings = [line for line in proc.stderr.splitlines() if "warning" in line]
    assert len(warnings) == 1 and "[render] tolerance: ignored" in warnings[0]


def test_a_method_map_that_would_overwrite_another_image_is_refused(tmp_path):
    """x.obj's map out/x.methods.png is x.methods.obj's image: exit 2, one line saying so,
    nothing written."""
    v, f = shapes.cube()
    for name in ("x", "x.methods"):
        write_obj(tmp_path / f"{name}.obj", v, f)
    proc = run_cli("render", str(tmp_path / "x.obj"), str(tmp_path / "x.methods.obj"), "-o",
                   str(tmp_path / "out" / "{model}.png"), "--debug-methods")
    assert proc.returncode == 2 and proc.stderr.count("\n") == 1
    assert "--debug-methods map" in proc.stderr
    assert not (tmp_path / "out").exists()
