"""Anti-aliasing (``--samples N``): the image is the N x N box filter of the render at N times
the resolution, resolved band by band; data channels come from one sample, never averaged."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from conftest import examples, write_obj
from hypothesis import given, settings
from hypothesis import strategies as st

from polyshade_cli import shapes
from polyshade_cli.io.image import png_levels, png_pixels
from polyshade_cli.library.compose import render_scene
from polyshade_cli.pipeline import composite
from polyshade_cli.pipeline.clip import clip_triangles
from polyshade_cli.pipeline.composite import sample_ranks
from polyshade_cli.pipeline.raster.fragments import visible_fragments
from polyshade_cli.pipeline.raster.setup import setup_triangles
from polyshade_cli.scene.model import (
    CameraSettings,
    Light,
    Material,
    RenderSettings,
    Scene,
    SceneObject,
)

MATERIAL = Material(color=(0.9, 0.6, 0.3), ka=0.5, kd=0.8, ks=0.4, ns=30.0)


@pytest.fixture(scope="module")
def scene_meshes(tmp_path_factory):
    """A coarse sphere and a cube beside it: curved and straight silhouettes, an occlusion."""
    folder = tmp_path_factory.mktemp("meshes")
    v, f, _ = shapes.icosphere(2)
    cube_v, cube_f = shapes.cube(1.2)
    return (write_obj(folder / "sphere.obj", v, f),
            write_obj(folder / "cube.obj", cube_v + [0.9, -0.2, -0.6], cube_f))


def two_object_scene(meshes, shading: str, size: tuple[int, int], samples: int = 1,
                     **render) -> Scene:
    camera = render.pop("camera", CameraSettings(azimuth=25.0, elevation=15.0))
    return Scene(objects=tuple(SceneObject(mesh=m, material=MATERIAL) for m in meshes),
                 render=RenderSettings(width=size[0], height=size[1], shading=shading,
                                       samples=samples, **render),
                 camera=camera,
                 lights=(Light("directional", (0.3, 0.5, 0.8)),
                         Light("point", (2.0, 1.5, 3.0), color=(0.6, 0.6, 0.5))),
                 ambient=(0.1, 0.1, 0.1))


def box_filter(image: np.ndarray, n: int) -> np.ndarray:
    """The mean of each n x n block of an (nH, nW, C) image: (H, W, C), in float64."""
    h, w = image.shape[0] // n, image.shape[1] // n
    return image.reshape(h, n, w, n, -1).astype(np.float64).mean(axis=(1, 3))


@pytest.mark.parametrize("shading", ["flat", "gouraud", "phong", "fast-phong"])
@pytest.mark.parametrize("samples", [2, 3])
@pytest.mark.parametrize("band", [None, 1], ids=["bands", "one-row-bands"])
def test_samples_equal_the_box_filter_of_the_larger_render(scene_meshes, shading, samples,
                                                           band, monkeypatch):
    """``samples`` N at W x H equals the N x N box filter of one sample a pixel at NW x NH,
    colour and alpha, to float32 rounding (a band's tiles start at its first row, so a
    barycentric may differ in its last bit): with the default bands and with bands of one
    row of pixels (every triangle cut by band edges)."""
    if band is not None:
        monkeypatch.setattr(composite, "SAMPLE_BAND", band)
    size = (36, 26)
    sampled = render_scene(two_object_scene(scene_meshes, shading, size, samples,
                                            transparent=True))
    large = render_scene(two_object_scene(scene_meshes, shading,
                                          (size[0] * samples, size[1] * samples),
                                          transparent=True))
    expected = box_filter(large.image, samples)
    assert sampled.image.shape == (size[1], size[0], 4)
    np.testing.assert_allclose(sampled.image, expected, rtol=0, atol=1e-6)
    alpha = sampled.image[..., 3]
    assert ((alpha > 0) & (alpha < 1)).sum() > 20  # the silhouettes are blended
    assert sampled.triangles == large.triangles


@pytest.mark.parametrize("samples", [2, 3, 4])
def test_transparent_samples_are_premultiplied(scene_meshes, samples):
    """With a transparent background a pixel's colour is the mean of its samples with the
    empty ones black (premultiplied alpha, as OpenEXR's), its alpha the covered fraction,
    under a perspective-correct orthographic view."""
    camera = CameraSettings(orthographic=True, azimuth=-40.0, elevation=30.0)
    kw = dict(transparent=True, perspective_correct=True, camera=camera)
    sampled = render_scene(two_object_scene(scene_meshes, "phong", (30, 20), samples, **kw))
    large = render_scene(two_object_scene(scene_meshes, "phong", (30 * samples, 20 * samples),
                                          **kw))
    np.testing.assert_allclose(sampled.image, box_filter(large.image, samples), rtol=0,
                               atol=3e-7)
    covered = (large.image[..., 3] == 1).reshape(20, samples, 30, samples).sum(axis=(1, 3))
    np.testing.assert_array_equal(sampled.image[..., 3] * samples ** 2, covered)


def test_background_fills_the_empty_samples(scene_meshes):
    """An opaque background: alpha 1 everywhere, and a pixel half covered is the mean of
    the background and its covered samples."""
    kw = dict(background=(0.2, 0.7, 0.1))
    sampled = render_scene(two_object_scene(scene_meshes, "gouraud", (30, 20), 4, **kw))
    large = render_scene(two_object_scene(scene_meshes, "gouraud", (120, 80), **kw))
    assert (sampled.image[..., 3] == 1).all()
    np.testing.assert_allclose(sampled.image, box_filter(large.image, 4), rtol=0, atol=3e-7)


def nearest_covered_sample_depth(depth: np.ndarray, n: int) -> np.ndarray:
    """The depth (H, W) of each pixel's covered sample nearest its centre, ties in index
    order, from the larger render's depth (nH, nW), written out sample by sample."""
    h, w = depth.shape[0] // n, depth.shape[1] // n
    blocks = depth.reshape(h, n, w, n).transpose(0, 2, 1, 3).reshape(h, w, n * n)
    out = np.full((h, w), np.inf, dtype=np.float32)
    centre = (n - 1) / 2
    order = sorted(range(n * n), key=lambda s: ((s // n - centre) ** 2 + (s % n - centre) ** 2,
                                                s))
    for s in reversed(order):  # the nearest sample written last wins
        covered = np.isfinite(blocks[..., s])
        out[covered] = blocks[..., s][covered]
    return out


@pytest.mark.parametrize("samples", [2, 3, 4])
def test_depth_comes_from_the_covered_sample_nearest_the_centre(scene_meshes, samples,
                                                                monkeypatch):
    """Depth is not averaged: each pixel's is the depth of its covered sample nearest the
    pixel centre (ties in index order), to float32 rounding (a band's tiles start at its first
    row); +inf where no sample is covered."""
    monkeypatch.setattr(composite, "SAMPLE_BAND", 7 * samples * samples * 31)  # 7-row bands
    sampled = render_scene(two_object_scene(scene_meshes, "phong", (31, 23), samples))
    large = render_scene(two_object_scene(scene_meshes, "phong", (31 * samples, 23 * samples)))
    expected = nearest_covered_sample_depth(large.depth, samples)
    np.testing.assert_array_equal(np.isfinite(sampled.depth), np.isfinite(expected))
    np.testing.assert_allclose(sampled.depth, expected, rtol=1e-6, atol=0)
    assert 100 < np.isfinite(sampled.depth).sum() < sampled.depth.size


def test_sample_ranks():
    """The centre first for odd N; for even N the four nearest, in index order."""
    assert sample_ranks(1).tolist() == [0]
    assert sample_ranks(3)[4] == 0
    ranks = sample_ranks(4)
    assert [int(np.flatnonzero(ranks == k)[0]) for k in range(4)] == [5, 6, 9, 10]
    assert sorted(ranks.tolist()) == list(range(16))


@settings(max_examples=examples(40), deadline=None)
@given(seed=st.integers(0, 2**32 - 1), cuts=st.lists(st.integers(1, 47), max_size=5),
       perspective=st.booleans())
def test_bands_cover_what_the_whole_image_covers(seed, cuts, perspective):
    """Rasterizing an image band by band (``visible_fragments(rows=...)``), cut anywhere,
    gives exactly the whole image's visible triangles, pixel for pixel, and their depths to
    float32 rounding: triangle soups of all sizes, overlapping, some crossing the image
    border."""
    rng = np.random.default_rng(seed)
    n = 60
    centre = rng.uniform(-10, 70, (n, 1, 2))
    xy = centre + rng.normal(0, rng.choice([0.5, 4.0, 30.0], (n, 1, 1)), (n, 3, 2))
    w = rng.uniform(1.0, 4.0, (n, 3, 1))
    z = rng.uniform(0.5, 5.0, (n, 3, 1))
    hom = np.concatenate([xy * w, w, z], axis=2).reshape(-1, 4) if perspective else \
        np.concatenate([xy, np.ones((n, 3, 1)), z], axis=2).reshape(-1, 4)
    faces = np.arange(3 * n).reshape(n, 3)
    tris = clip_triangles(hom, faces, 64, 48, 0.1)
    setup = setup_triangles(tris, False, perspective, 64, 48)
    whole = visible_fragments(setup, 64, 48)
    edges = sorted(set(cuts))
    bands = [visible_fragments(setup, 64, 48, rows=(a, b - a))
             for a, b in zip([0, *edges], [*edges, 48], strict=True)]
    for name in ("pixel", "face", "front"):
        np.testing.assert_array_equal(np.concatenate([getattr(b, name) for b in bands]),
                                      getattr(whole, name))
    np.testing.assert_allclose(np.concatenate([b.depth for b in bands]), whole.depth,
                               rtol=1e-6, atol=0)
    np.testing.assert_allclose(np.concatenate([b.bary_screen for b in bands], axis=1),
                               whole.bary_screen, atol=1e-5)  # float32 steps across a box


def test_png_of_partial_alpha_holds_straight_colour():
    """PNG levels are of straight colour: a premultiplied pixel (c a, a) is written as the
    levels of c with alpha a; opaque and empty pixels are unchanged."""
    color = np.array([0.8, 0.4, 0.1], dtype=np.float32)
    image = np.zeros((1, 3, 4), dtype=np.float32)
    image[0, 0] = (*color, 1.0)
    image[0, 1] = (*(color * 0.25), 0.25)
    levels = png_pixels(image, 8, alpha=True)
    assert levels[0, 0].tolist() == levels[0, 1, :3].tolist() + [255]
    assert levels[0, 1, 3] == 64
    assert levels[0, 2].tolist() == [0, 0, 0, 0]
    assert levels[0, 0, :3].tolist() == png_levels(color, 8).tolist()


def test_samples_one_is_the_unsampled_render(scene_meshes):
    """``samples = 1`` takes the unsampled path: the image of the default settings."""
    scene = two_object_scene(scene_meshes, "phong", (40, 30))
    one = render_scene(replace(scene, render=replace(scene.render, samples=1)))
    assert one.image.tobytes() == render_scene(scene).image.tobytes()


@pytest.mark.parametrize("suffix", [".png", ".exr"])
def test_command_line_samples_equal_the_renderer(tmp_path, scene_meshes, suffix):
    """``polyshade render --samples 3`` with two shadings of one view (rasterized once,
    band by band): each file holds the image ``render_scene`` makes, the PNG's levels of
    straight colour, the EXR's premultiplied RGBA and representative depth bit for bit."""
    from inprocess import run_cli

    from polyshade_cli.io.image import read_levels
    from polyshade_cli.scene.sections import load_scene
    from polyshade_cli.shading import METHODS

    scene_file = tmp_path / "s.toml"
    scene_file.write_text(
        "[render]\nresolution = [40, 30]\nsamples = 3\nno_background = true\n"
        "[camera]\nazimuth = 25\nelevation = 15\n"
        + "".join(f'[[object]]\nmesh = "{m}"\n' for m in scene_meshes))
    out = tmp_path / f"{{shading}}{suffix}"
    proc = run_cli("render", str(scene_file), "-o", str(out), "--shading", "flat,phong")
    assert proc.returncode == 0, proc.stderr
    scene = load_scene(scene_file, METHODS)
    for shading in ("flat", "phong"):
        expected = render_scene(replace(scene, render=replace(scene.render, shading=shading)))
        path = tmp_path / f"{shading}{suffix}"
        if suffix == ".exr":
            import OpenImageIO as oiio

            pixels = oiio.ImageBuf(str(path)).get_pixels(oiio.FLOAT)
            np.testing.assert_array_equal(pixels[..., :4], expected.image)
            np.testing.assert_array_equal(pixels[..., 4], expected.depth)
        else:
            levels, _ = read_levels(path)
            np.testing.assert_array_equal(levels, png_pixels(expected.image, 8, alpha=True))
