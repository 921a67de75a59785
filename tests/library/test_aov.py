"""EXR data channels (``--aov``): normals, positions, ids and methods, checked against the
geometry, the written camera matrices and the visibility buffer."""

from __future__ import annotations

import json

import numpy as np
import OpenImageIO as oiio
import pytest
from conftest import write_obj
from inprocess import run_cli

from polyshade_cli import shapes
from polyshade_cli.library.compose import (
    METHOD_CODES,
    load_meshes,
    prepare_objects,
    rasterize_view,
)
from polyshade_cli.scene.sections import load_scene
from polyshade_cli.shading import METHODS


@pytest.fixture(scope="module")
def scene_file(tmp_path_factory):
    """A unit sphere at the origin (Phong) and a cube beside it (flat), in one scene."""
    folder = tmp_path_factory.mktemp("aov")
    v, f, _ = shapes.icosphere(4)
    cube_v, cube_f = shapes.cube(0.8)
    sphere = write_obj(folder / "sphere.obj", v, f)
    cube = write_obj(folder / "cube.obj", cube_v + [1.3, 0.2, -0.5], cube_f)
    path = folder / "scene.toml"
    path.write_text("[render]\nresolution = [96, 72]\n[camera]\nazimuth = 20\nelevation = 10\n"
                    f'[[object]]\nmesh = "{sphere}"\n[[object]]\nmesh = "{cube}"\n'
                    'shading = "flat"\n')
    return path


def render_exr(scene_file, tmp_path, *options: str) -> tuple[dict[str, np.ndarray], dict]:
    out = tmp_path / "out.exr"
    proc = run_cli("render", str(scene_file), "-o", str(out), "--aov", "all", *options)
    assert proc.returncode == 0, proc.stderr
    image = oiio.ImageBuf(str(out))
    spec = image.spec()
    pixels = image.get_pixels(oiio.FLOAT)
    channels = {name: pixels[..., k] for k, name in enumerate(spec.channelnames)}
    header = {a.name: a.value for a in spec.extra_attribs}
    return channels, header


def test_normals_are_unit_and_the_spheres_within_the_tessellation(scene_file, tmp_path):
    """On the sphere, N is unit length and within the tessellation's error (level 4: under
    1.5 degrees) of the analytic normal P / |P| at the written position; the flat cube's are
    its face normals, axis-aligned."""
    ch, _ = render_exr(scene_file, tmp_path)
    normal = np.stack([ch["N.X"], ch["N.Y"], ch["N.Z"]], axis=-1)
    position = np.stack([ch["P.X"], ch["P.Y"], ch["P.Z"]], axis=-1)
    on_sphere = ch["id.object"] == 0
    on_cube = ch["id.object"] == 1
    assert on_sphere.sum() > 1000 and on_cube.sum() > 200
    np.testing.assert_allclose(np.linalg.norm(normal[on_sphere | on_cube], axis=1), 1.0,
                               atol=1e-6)
    analytic = position[on_sphere] / np.linalg.norm(position[on_sphere], axis=1,
                                                       keepdims=True)
    assert (np.sum(normal[on_sphere] * analytic, axis=1) > np.cos(np.radians(1.5))).all()
    assert np.allclose(np.abs(normal[on_cube]).max(axis=1), 1.0, atol=1e-6)
    empty = ch["A"] == 0
    assert (ch["id.object"][empty] == -1).all() and (normal[empty] == 0).all()


@pytest.mark.parametrize("samples", ["1", "3"])
def test_positions_reproject_through_world_to_ndc_to_their_pixel(scene_file, tmp_path,
                                                                 samples):
    """Every written position, through the header's worldToNDC matrix, lands at its pixel's
    centre (one sample a pixel) or within the pixel, at its representative sample (3 x 3:
    the centre sample when covered)."""
    ch, header = render_exr(scene_file, tmp_path, "--samples", samples)
    m = np.asarray(header["worldToNDC"], dtype=np.float64).reshape(4, 4)  # row vectors
    covered = np.flatnonzero((ch["id.object"] >= 0).ravel())
    p = np.stack([ch[f"P.{c}"].ravel()[covered] for c in "XYZ"] + [np.ones(len(covered))],
                 axis=1)
    ndc = p @ m
    h, w = ch["R"].shape
    x, y = ndc[:, 0] / ndc[:, 3] * w, ndc[:, 1] / ndc[:, 3] * h
    cx, cy = covered % w + 0.5, covered // w + 0.5
    if samples == "1":
        assert np.abs(x - cx).max() < 2e-3 and np.abs(y - cy).max() < 2e-3
    else:
        assert np.abs(x - cx).max() <= 1 / 3 + 2e-3 and np.abs(y - cy).max() <= 1 / 3 + 2e-3
        centred = (np.abs(x - cx) < 2e-3) & (np.abs(y - cy) < 2e-3)
        assert centred.mean() > 0.9


def test_ids_and_methods_match_the_visibility_buffer(scene_file, tmp_path):
    """id.object and id.triangle are the visibility buffer's object and face, exactly; the
    method channel holds each object's method code, named in the header."""
    ch, header = render_exr(scene_file, tmp_path)
    scene = load_scene(scene_file, METHODS)
    objects = prepare_objects(scene, load_meshes(scene))
    frags = rasterize_view(scene, objects).fragments
    offsets = np.cumsum([0] + [len(o.faces) for o in objects])
    owner = np.searchsorted(offsets, frags.face, side="right") - 1
    np.testing.assert_array_equal(ch["id.object"].ravel()[frags.pixel], owner)
    np.testing.assert_array_equal(ch["id.triangle"].ravel()[frags.pixel],
                                  frags.face - offsets[owner])
    assert (ch["id.object"] >= 0).sum() == len(frags.pixel)
    methods = json.loads(header["polyshade:methods"])
    codes = ch["method"].ravel()[frags.pixel].astype(int)
    assert {methods[str(c)] for c in codes[owner == 0]} == {"phong"}
    assert {methods[str(c)] for c in codes[owner == 1]} == {"flat"}
    assert METHOD_CODES["flat"] == 0 and "N" in json.loads(header["polyshade:channels"])


def test_channels_do_not_change_the_colour(scene_file, tmp_path):
    """R, G, B, A and Z are the same with and without ``--aov``."""
    ch, _ = render_exr(scene_file, tmp_path)
    plain = tmp_path / "plain.exr"
    assert run_cli("render", str(scene_file), "-o", str(plain)).returncode == 0
    pixels = oiio.ImageBuf(str(plain)).get_pixels(oiio.FLOAT)
    for k, name in enumerate("RGBAZ"):
        np.testing.assert_array_equal(pixels[..., k], ch[name])


def test_method_channel_marks_fast_phongs_fallback_pixels(tmp_path):
    """On a coarse sphere with a tight highlight, fast-phong falls back to exact Phong on
    some triangles: the method channel gives those pixels phong's code, and there the image
    equals ``--shading phong``'s bit for bit (the fallback is exact Phong from the same
    normals); the others keep fast-phong's code."""
    v, f, _ = shapes.icosphere(2)
    mesh = write_obj(tmp_path / "coarse.obj", v, f)
    common = ["--resolution", "120,90", "--material", "ks=0.8,ns=200", "--aov", "method"]
    images = {}
    for shading in ("fast-phong", "phong"):
        out = tmp_path / f"{shading}.exr"
        proc = run_cli("render", str(mesh), "-o", str(out), "--shading", shading, *common)
        assert proc.returncode == 0, proc.stderr
        buf = oiio.ImageBuf(str(out))
        images[shading] = (buf.get_pixels(oiio.FLOAT),
                           list(buf.spec().channelnames).index("method"))
    pixels, at = images["fast-phong"]
    method = pixels[..., at]
    fallback = method == METHOD_CODES["phong"]
    quadratic = method == METHOD_CODES["fast-phong"]
    assert fallback.sum() > 20 and quadratic.sum() > 1000  # 10 of 122 triangles fall back
    assert ((method == -1) == np.isinf(pixels[..., 4])).all()  # Z: +inf where empty
    phong = images["phong"][0]
    np.testing.assert_array_equal(pixels[fallback][:, :3], phong[fallback][:, :3])
    assert (pixels[quadratic][:, :3] != phong[quadratic][:, :3]).any()


@pytest.mark.parametrize("suffix", [".png", ".tif", ".jpg"])
def test_data_channels_need_an_exr(scene_file, tmp_path, suffix):
    """``--aov`` with an output of sRGB levels: exit 2, one line naming the option and the
    format, nothing written; ``--aov depth`` alone is no exception (Z is an EXR channel)."""
    for channels in ("normal", "depth"):
        out = tmp_path / f"x{suffix}"
        proc = run_cli("render", str(scene_file), "-o", str(out), "--aov", channels)
        assert proc.returncode == 2 and not out.exists()
        assert proc.stderr.splitlines() == [
            f"polyshade: error: --aov: applies to .exr outputs only, not {suffix}"]


def test_repeated_aov_lists_add_up(scene_file, tmp_path):
    """``--aov normal --aov id,normal`` is ``--aov normal,id``, as --shading lists add up."""
    out = tmp_path / "x.exr"
    proc = run_cli("render", str(scene_file), "-o", str(out), "--aov", "normal", "--aov",
                   "id,normal")
    assert proc.returncode == 0, proc.stderr
    names = oiio.ImageBuf(str(out)).spec().channelnames
    assert set(names) == {"R", "G", "B", "A", "Z", "N.X", "N.Y", "N.Z", "id.object",
                          "id.triangle"}
