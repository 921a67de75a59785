"""Image output: exact round trips through OpenImageIO, atomic replacement, sRGB encoding."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import OpenImageIO as oiio
import pytest
from conftest import examples
from hypothesis import given, settings
from hypothesis import strategies as st

from polyshade_cli.errors import InputError
from polyshade_cli.io.color import srgb_encode
from polyshade_cli.io.image import png_pixels, write_image
from polyshade_cli.pipeline.camera import build_camera
from polyshade_cli.pipeline.composite import color_image, png_image
from polyshade_cli.scene.model import CameraSettings


@pytest.fixture
def camera():
    return build_camera(CameraSettings(), np.array([[-1.0, -1, -1], [1, 1, 1]]), 5, 4)


def random_image(seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    image = rng.random((4, 5, 4), dtype=np.float32)
    image[..., 3] = rng.integers(0, 2, (4, 5))
    depth = np.where(image[..., 3] == 1, rng.random((4, 5)) + 2, np.inf).astype(np.float32)
    return image, depth


def read(path):
    config = oiio.ImageSpec()
    config.attribute("oiio:UnassociatedAlpha", 1)  # the PNG bytes as stored
    inp = oiio.ImageInput.open(str(path), config)
    spec = inp.spec()
    pixels = inp.read_image(format=spec.format)
    inp.close()
    return pixels, spec


def test_exr_round_trip_is_exact(tmp_path, camera):
    image, depth = random_image()
    write_image(tmp_path / "a.exr", image, depth, camera)
    pixels, spec = read(tmp_path / "a.exr")
    np.testing.assert_array_equal(pixels[..., :4], image)
    np.testing.assert_array_equal(pixels[..., 4], depth)
    w2c = np.array(spec.getattribute("worldToCamera")).reshape(4, 4).T
    np.testing.assert_allclose(w2c, camera.exr_world_to_camera, rtol=1e-6, atol=1e-6)


@pytest.mark.parametrize("bits, alpha", [(8, False), (8, True), (16, False), (16, True)])
def test_png_round_trip_equals_the_quantized_srgb_image(tmp_path, camera, bits, alpha):
    image, depth = random_image(1)
    write_image(tmp_path / "a.png", image, depth, camera, bit_depth=bits, alpha=alpha)
    pixels, spec = read(tmp_path / "a.png")
    assert spec.nchannels == (4 if alpha else 3)
    np.testing.assert_array_equal(pixels, png_pixels(image, bits, alpha))


@pytest.mark.parametrize("suffix", [".tif", ".tiff"])
@pytest.mark.parametrize("bits, alpha", [(8, False), (8, True), (16, False), (16, True)])
def test_tiff_round_trip_equals_the_quantized_srgb_image(tmp_path, camera, suffix, bits,
                                                         alpha):
    image, depth = random_image(2)
    write_image(tmp_path / f"a{suffix}", image, depth, camera, bit_depth=bits, alpha=alpha)
    pixels, spec = read(tmp_path / f"a{suffix}")
    assert spec.nchannels == (4 if alpha else 3)
    np.testing.assert_array_equal(pixels, png_pixels(image, bits, alpha))


def test_jpeg_is_within_a_few_levels_of_the_srgb_image_and_quality_orders_sizes(tmp_path,
                                                                                camera):
    """A smooth image survives JPEG within a few levels at the default quality; a lower
    quality makes a smaller file."""
    y, x = np.mgrid[0:64, 0:96].astype(np.float32)
    image = np.ones((64, 96, 4), dtype=np.float32)
    image[..., 0], image[..., 1], image[..., 2] = x / 95, y / 63, (x + y) / 158
    sizes = {}
    for quality in (30, 90):
        out = tmp_path / f"q{quality}.jpg"
        write_image(out, image ** 2.2, None, camera, quality=quality)
        sizes[quality] = out.stat().st_size
        if quality == 90:
            pixels, spec = read(out)
            assert spec.nchannels == 3
            diff = np.abs(pixels.astype(int) - png_pixels(image ** 2.2, 8, False).astype(int))
            assert diff.max() <= 6
    assert sizes[30] < sizes[90]


def test_png_compression_levels_keep_the_pixels_and_order_the_sizes(tmp_path, camera):
    """Every zlib level stores the same pixels; level 0 stores them uncompressed (the file
    holds every byte), and the sizes fall from level 1 to 9 on a smooth render-like image
    (a gradient on a flat background)."""
    y, x = np.mgrid[0:96, 0:128].astype(np.float32)
    image = np.zeros((96, 128, 4), dtype=np.float32)
    disc = (x - 64) ** 2 + (y - 48) ** 2 < 40 ** 2
    image[disc, :3] = (np.stack([x, y, x + y], axis=-1)[disc] / 230.0) ** 2
    image[..., 3] = 1.0
    sizes = {}
    for level in (0, 1, 6, 9):
        out = tmp_path / f"{level}.png"
        write_image(out, image, None, camera, compression=level)
        pixels, _ = read(out)
        np.testing.assert_array_equal(pixels, png_pixels(image, 8, False))
        sizes[level] = out.stat().st_size
    assert sizes[0] > 96 * 128 * 3 > 4 * sizes[1]
    assert sizes[1] > sizes[6] >= sizes[9]


def test_srgb_transfer_function_matches_its_definition():
    x = np.array([0.0, 0.001, 0.0031308, 0.2, 0.5, 1.0, 2.0, -1.0])
    expected = [0.0, 0.01292, 0.04045, 0.484529, 0.735357, 1.0, 1.0, 0.0]
    np.testing.assert_allclose(srgb_encode(x), expected, atol=2e-6)


def test_existing_file_is_replaced_atomically_and_no_temporary_remains(tmp_path, camera):
    out = tmp_path / "a.png"
    out.write_bytes(b"old")
    write_image(out, *random_image(), camera)
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert [p.name for p in tmp_path.iterdir()] == ["a.png"]


def test_unsupported_extension_is_refused_before_writing(tmp_path, camera):
    with pytest.raises(InputError, match=r"unsupported output format .\.bmp..*\.png, \.exr"):
        write_image(tmp_path / "a.bmp", *random_image(), camera)
    assert list(tmp_path.iterdir()) == []


def test_srgb8_table_equals_the_definition_everywhere():
    """The 8-bit table against rint(encode(x) * 255): at every level boundary and one float32
    step either side, on a dense grid, below 0 and above 1."""
    from polyshade_cli.io.color import _srgb8_table, srgb8, srgb8_exact

    _, inside = _srgb8_table()
    bounds = inside[np.isfinite(inside)]
    assert len(bounds) == 255
    x = np.concatenate([bounds, np.nextafter(bounds, np.float32(0)),
                        np.nextafter(bounds, np.float32(2)),
                        np.linspace(-0.5, 1.5, 2_000_001, dtype=np.float32),
                        np.array([0.0, 1.0, 0.0031308, np.inf], dtype=np.float32)])
    np.testing.assert_array_equal(srgb8(x), srgb8_exact(x))


def test_srgb8_of_nan_is_zero():
    from polyshade_cli.io.color import srgb8

    assert srgb8(np.array([np.nan, 0.5], dtype=np.float32)).tolist() == [0, 188]


@settings(max_examples=examples(60), deadline=None)
@given(seed=st.integers(0, 2**32 - 1), bits=st.sampled_from([8, 16]),
       transparent=st.booleans(),
       background=st.tuples(*[st.floats(0.0, 1.0, width=32)] * 3))
def test_png_image_encodes_the_covered_pixels_as_png_pixels_encodes_the_whole(
        seed, bits, transparent, background):
    """The batch's PNG path (``composite.png_image``: the covered pixels' colours and the
    background encoded apart) gives, value for value, the pixels of the float image that
    ``color_image`` composes, encoded whole by ``png_pixels``."""
    rng = np.random.default_rng(seed)
    height, width = rng.integers(1, 12, 2)
    pixel = np.flatnonzero(rng.random(height * width) < rng.random())
    colors = rng.uniform(-0.5, 1.5, (3, len(pixel))).astype(np.float32)
    colors[:, rng.random(len(pixel)) < 0.1] = 0.0031308  # the sRGB segments' junction
    frags = SimpleNamespace(pixel=pixel, height=int(height), width=int(width))
    whole = png_pixels(color_image(frags, colors, background, transparent), bits, transparent)
    covered = png_image(pixel, (int(height), int(width)), colors, background, transparent,
                        bits)
    assert covered.dtype == whole.dtype and np.array_equal(covered, whole)
