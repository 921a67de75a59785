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
from pathlib import Path

import numpy as np

from polyshade_cli import __version__
from polyshade_cli.camera import Camera
from polyshade_cli.errors import InputError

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


def png_pixels(image: np.ndarray, bit_depth: int, alpha: bool) -> np.ndarray:
    """Quantize a linear RGBA image (H, W, 4) to sRGB-encoded uint8 or uint16 (H, W, 3 or 4)."""
    top = (1 << bit_depth) - 1
    rgb = np.rint(srgb_encode(image[..., :3]) * top)
    channels = [rgb, np.rint(np.clip(image[..., 3:4], 0.0, 1.0) * top)] if alpha else [rgb]
    return np.concatenate(channels, axis=2).astype(np.uint8 if bit_depth == 8 else np.uint16)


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
