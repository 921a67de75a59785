"""Write images with OpenImageIO: 8/16-bit sRGB PNG or 32-bit float linear EXR.

Files are written atomically: into a temporary file in the destination folder, renamed over
the destination only once complete, so an interrupted or failed run never leaves a partial
file that Make would take as up to date. Outputs carry no time stamps, so the same inputs give
byte-identical files.
"""

from __future__ import annotations

import json
import os
import secrets
from functools import lru_cache
from pathlib import Path

import numpy as np

from polyshade_cli import __version__
from polyshade_cli.errors import InputError
from polyshade_cli.pipeline.camera import Camera

SUPPORTED_OUTPUT_SUFFIXES = (".png", ".exr")


def check_output_path(path: Path) -> None:
    """Raise InputError unless ``path`` can be written as an image: a supported extension, an
    existing folder, and not itself a folder."""
    suffix = path.suffix.lower()
    if suffix not in SUPPORTED_OUTPUT_SUFFIXES:
        raise InputError(f"{path}: unsupported output format '{path.suffix}' "
                         f"(supported: {', '.join(SUPPORTED_OUTPUT_SUFFIXES)})")
    if path.is_dir():
        raise InputError(f"{path}: output path is a directory")
    if not path.parent.is_dir():
        raise InputError(f"{path}: output folder {path.parent} does not exist")


def srgb_encode(linear: np.ndarray) -> np.ndarray:
    """The sRGB transfer function applied to linear values (any shape), clamped to [0, 1]."""
    x = np.clip(linear, 0.0, 1.0).astype(np.float64)
    return np.where(x <= 0.0031308, 12.92 * x, 1.055 * np.power(x, 1.0 / 2.4) - 0.055)


def srgb8_exact(linear: np.ndarray) -> np.ndarray:
    """``rint(srgb_encode(linear) * 255)`` as uint8, the definition, for float32 values."""
    return np.rint(srgb_encode(np.asarray(linear, dtype=np.float32)) * 255).astype(np.uint8)


SRGB8_CELLS = 65536  # cells of [0, 1] in the 8-bit table: narrower than any 8-bit step


def _cell(linear: np.ndarray) -> np.ndarray:
    """The table cell (int32, same shape) of float32 linear values, clamped to [0, 1] (NaN:
    cell 0, which encodes to 0)."""
    x = np.fmin(np.fmax(linear, np.float32(0.0)), np.float32(1.0))  # NaN -> 0
    return (x * np.float32(SRGB8_CELLS - 1)).astype(np.int32)


@lru_cache(maxsize=1)
def _srgb8_table() -> tuple[np.ndarray, np.ndarray]:
    """The 8-bit sRGB encoding as a table: for each cell, how many of the 255 level
    boundaries lie in earlier cells (uint8), and the boundary inside the cell (float32; NaN,
    which no value reaches, if none). A boundary is the smallest float32 whose
    ``srgb8_exact`` reaches a level, found by bisection over the ordered float32 bit
    patterns, so the table is exact."""
    low = np.zeros(255, dtype=np.uint32)  # bits of 0.0
    high = np.full(255, np.float32(1.0).view(np.uint32))
    levels = np.arange(1, 256)
    while (high - low > 1).any():
        mid = low + (high - low) // 2
        reached = srgb8_exact(mid.view(np.float32)) >= levels
        high, low = np.where(reached, mid, high), np.where(reached, low, mid)
    boundaries = high.view(np.float32)
    cells = _cell(boundaries)
    assert (np.diff(cells) > 0).all()  # at most one boundary per cell
    before = np.searchsorted(cells, np.arange(SRGB8_CELLS), side="left").astype(np.uint8)
    inside = np.full(SRGB8_CELLS, np.nan, dtype=np.float32)
    inside[cells] = boundaries
    return before, inside


def srgb8(linear: np.ndarray) -> np.ndarray:
    """``srgb8_exact`` by table: two gathers and a comparison per value instead of a power
    in float64 (a 1024 x 1024 image: ~10x faster), with identical results."""
    before, inside = _srgb8_table()
    cell = _cell(linear)
    return np.take(before, cell) + (linear >= np.take(inside, cell)).astype(np.uint8)


def png_pixels(image: np.ndarray, bit_depth: int, alpha: bool) -> np.ndarray:
    """Quantize a linear RGBA image (H, W, 4) to sRGB-encoded uint8 or uint16 (H, W, 3 or 4)."""
    image = np.asarray(image, dtype=np.float32)
    if bit_depth == 8:
        rgb = srgb8(image[..., :3])
        if not alpha:
            return rgb
        a = np.rint(np.clip(image[..., 3:4], 0.0, 1.0) * 255).astype(np.uint8)
        return np.concatenate([rgb, a], axis=2)
    rgb = np.rint(srgb_encode(image[..., :3]) * 65535)
    parts = [rgb, np.rint(np.clip(image[..., 3:4], 0.0, 1.0) * 65535)] if alpha else [rgb]
    return np.concatenate(parts, axis=2).astype(np.uint16)


def imath_matrix(m: np.ndarray) -> tuple[float, ...]:
    """A (4, 4) matrix for column vectors as the 16 floats of an Imath matrix (row vectors)."""
    return tuple(float(v) for v in np.asarray(m).T.ravel())


def write_image(path: Path, image: np.ndarray, depth: np.ndarray, camera: Camera,
                bit_depth: int = 8, alpha: bool = False) -> None:
    """Write a render to ``path`` (.png or .exr) atomically.

    Parameters
    ----------
    image : (H, W, 4) float32 linear RGBA.
    depth : (H, W) float32 view depth (EXR channel Z; +inf where nothing is drawn).
    camera : the camera, stored as metadata (EXR: the standard worldToCamera and worldToNDC
        matrices, in OpenEXR's conventions).
    bit_depth : 8 or 16, PNG only.
    alpha : PNG only: write RGBA instead of RGB.
    """
    import OpenImageIO as oiio

    check_output_path(path)
    height, width = depth.shape
    if path.suffix.lower() == ".exr":
        pixels = np.concatenate([image, depth[..., None]], axis=2).astype(np.float32)
        spec = oiio.ImageSpec(width, height, 5, oiio.FLOAT)
        spec.channelnames = ("R", "G", "B", "A", "Z")
        spec.alpha_channel, spec.z_channel = 3, 4
        spec.attribute("compression", "zip")
        spec.attribute("worldtocamera", oiio.TypeDesc("matrix"),
                       imath_matrix(camera.exr_world_to_camera))
        spec.attribute("worldToNDC", oiio.TypeDesc("matrix"), imath_matrix(camera.exr_world_to_ndc))
    else:
        pixels = png_pixels(image, bit_depth, alpha)
        spec = oiio.ImageSpec(width, height, pixels.shape[2],
                              oiio.UINT8 if bit_depth == 8 else oiio.UINT16)
        if alpha:
            spec.alpha_channel = 3
    spec.attribute("DateTime", "")  # no time stamp: identical inputs give identical bytes
    spec.attribute("Software", f"polyshade {__version__}")
    spec.attribute("ImageDescription", json.dumps({"camera": camera.describe()}))
    tmp = path.parent / f".{path.name}.{os.getpid()}.{secrets.token_hex(4)}.tmp{path.suffix}"
    try:
        out = oiio.ImageOutput.create(str(tmp))
        if out is None or not out.open(str(tmp), spec):
            raise OSError(oiio.geterror() or "cannot create file")
        ok = out.write_image(np.ascontiguousarray(pixels))
        error = out.geterror()
        out.close()
        if not ok:
            raise OSError(error or "write failed")
        os.replace(tmp, path)
    except OSError as exc:
        raise InputError(f"{path}: cannot write image: {exc}") from exc
    finally:
        tmp.unlink(missing_ok=True)
