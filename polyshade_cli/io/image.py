"""Write images with OpenImageIO: 8/16-bit sRGB PNG or TIFF, 8-bit sRGB JPEG, or 32-bit
float linear EXR.

Files are written atomically: into a temporary file in the destination folder, renamed over
the destination only once complete, so an interrupted or failed run never leaves a partial
file that Make would take as up to date (``io.temporaries``: the temporary a killed writer
leaves is removed by the output's next writer on its host). Outputs carry no time stamps, so
the same inputs give byte-identical files.
"""

from __future__ import annotations

import contextlib
import json
import os
import sys
import tempfile
import threading
from collections.abc import Callable, Iterable, Iterator, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, NamedTuple, Protocol

import numpy as np

from polyshade_cli import __version__
from polyshade_cli.errors import InputError, signals_held
from polyshade_cli.files import check_regular_file
from polyshade_cli.io.color import srgb8, srgb_encode
from polyshade_cli.io.temporaries import remove_dead_temporaries, temporary_path
from polyshade_cli.limits import JPEG_QUALITY, PNG_COMPRESSION

if TYPE_CHECKING:
    import OpenImageIO as oiio

SUPPORTED_OUTPUT_SUFFIXES = (".png", ".exr", ".tif", ".tiff", ".jpg", ".jpeg")


JPEG_SUFFIXES = (".jpg", ".jpeg")  # 8-bit RGB only: no alpha, no 16-bit levels


PNG_FILTER_NONE, PNG_FILTER_UP = 0x08, 0x20  # libpng's filter flags (png:filter)


class ImageEncoding(NamedTuple):
    """How the outputs of sRGB levels (PNG, TIFF, JPEG) are encoded: ``bit_depth`` 8 or 16
    bits per channel (PNG and TIFF), ``compression`` the PNG's zlib level 0-9, ``quality``
    the JPEG's, 1-100."""

    bit_depth: int = 8
    compression: int = PNG_COMPRESSION
    quality: int = JPEG_QUALITY


class ImageCamera(Protocol):
    """What ``write_image`` stores of the camera (``pipeline.camera.Camera`` has it)."""

    @property
    def exr_world_to_camera(self) -> np.ndarray:
        """(4, 4) float64 world-to-camera matrix for column vectors, in OpenEXR's
        conventions (the EXR ``worldToCamera`` attribute)."""
        ...

    @property
    def exr_world_to_ndc(self) -> np.ndarray:
        """(4, 4) float64 world-to-NDC matrix for column vectors, in OpenEXR's conventions
        (the EXR ``worldToNDC`` attribute)."""
        ...

    def describe(self) -> dict:
        """The camera as JSON-ready values (the images' ``ImageDescription``)."""
        ...


class FolderFacts(NamedTuple):
    """What ``check_writable_file`` learns of a file's folder, which holds for the other
    files of that folder: the longest file name it takes (bytes), and whether it exists
    (else none of its files can be a folder already)."""

    name_max: int
    exists: bool


def check_output_path(path: Path) -> FolderFacts:
    """Raise InputError unless ``path`` can be written as an image: a supported extension,
    not itself a folder, in a folder that exists or can be made (``write_image`` makes the
    missing ones); return what was learnt of its folder."""
    suffix = path.suffix.lower()
    if suffix not in SUPPORTED_OUTPUT_SUFFIXES:
        raise InputError(f"{path}: unsupported output format '{path.suffix}' "
                         f"(supported: {', '.join(SUPPORTED_OUTPUT_SUFFIXES)})")
    if not _is_utf8(str(path.parent)):  # its temporary's own name is UTF-8 (temporaries)
        raise InputError(f"{os.fsencode(path)!r}: cannot write image: OpenImageIO takes "
                         "folder names in UTF-8 only")
    return check_writable_file(path, "image")


def _is_utf8(text: str) -> bool:
    """Whether ``text`` (a path, bytes the file system gave decoded with surrogate escapes)
    is valid UTF-8."""
    try:
        text.encode("utf-8")
    except UnicodeEncodeError:
        return False
    return True


def check_output_paths(paths: Iterable[str]) -> None:
    """``check_output_path`` of many files (a plan's), each folder checked once: the first
    file of a folder is checked in full, the others by their names (``_plainly_writable``),
    so that 360,000 images in a few folders cost a few system calls, not a million."""
    folders: dict[str, FolderFacts] = {}
    for path in paths:
        folder, _, name = path.rpartition(os.sep)
        facts = folders.get(folder)
        if facts is None or not _plainly_writable(path, name, facts):
            folders[folder] = check_output_path(Path(path))  # raises what is wrong


def _plainly_writable(path: str, name: str, facts: FolderFacts) -> bool:
    """Whether the file ``name`` (at ``path``) of a folder already checked (``facts``) passes
    ``check_output_path``'s checks of a file's own: a name with a supported extension and
    within the folder's limit, not a folder (a stat only where the folder exists)."""
    dot = name.rfind(".")
    return (0 < dot < len(name) - 1 and name[dot:].lower() in SUPPORTED_OUTPUT_SUFFIXES
            and (os.altsep is None or os.altsep not in name)
            and len(os.fsencode(name)) <= facts.name_max
            and not (facts.exists and os.path.isdir(path)))


def check_writable_file(path: Path, what: str) -> FolderFacts:
    """Raise InputError unless the file ``path`` (``what`` it is, for messages) can be
    written: not a folder, its name within the file system's limit, and its folder an
    existing one or one that can be made in the nearest existing folder above it; return
    what was learnt of its folder."""
    try:
        if path.is_dir():
            raise InputError(f"{path}: cannot write {what}: is a directory")
        folder = next(f for f in (path.parent, *path.parent.parents) if f.exists() or f == f.parent)
        if not folder.is_dir():
            raise InputError(f"{path}: cannot make output folder {path.parent}: {folder} is "
                             "not a folder")
        if not os.access(folder, os.W_OK | os.X_OK):
            raise InputError(f"{_shown(path)}: cannot write {what}: no permission to write in "
                             f"{folder}")
        name_max = os.pathconf(folder, "PC_NAME_MAX")
    except OSError as error:  # e.g. a name longer than the file system takes
        raise InputError(f"{_shown(path)}: cannot write {what}: {error.strerror}") from None
    if len(os.fsencode(path.name)) > name_max:
        raise InputError(f"{_shown(path)}: cannot write {what}: the file name is longer than "
                         f"{name_max} bytes")
    return FolderFacts(name_max, folder == path.parent)


def make_folder(path: Path, what: str) -> None:
    """Make the missing folders of the file ``path`` (``what`` it is, for messages); a
    failure is an ``InputError``."""
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
    except OSError as error:
        raise InputError(f"{_shown(path)}: cannot write {what}: cannot make folder "
                         f"{path.parent}: {error.strerror}") from None


def check_folder_takes_files(path: Path, what: str) -> None:
    """Create and remove a temporary file beside ``path`` (``what`` it is, for messages):
    an ``InputError`` if its folder, which exists, does not take new files (a read-only or
    a pseudo file system, which permissions alone do not tell)."""
    tmp = temporary_path(path)
    try:
        with open(tmp, "xb"):
            pass
    except OSError as error:
        raise InputError(f"{_shown(path)}: cannot write {what}: {error.strerror}") from None
    finally:
        tmp.unlink(missing_ok=True)


def _shown(path: Path) -> str:
    """A path for a one-line message, the middle of its file name left out when that is
    long."""
    name = path.name
    return str(path if len(name) <= 80 else path.parent / f"{name[:40]}...{name[-20:]}")


BAND_PIXELS = 1 << 20
"""Pixels converted (quantized, or stacked with the depth) and handed to OpenImageIO at a
time, in bands of whole rows (of 16 rows, an EXR's zip block, when writing): the file's
pixels and the float temporaries never exist for the whole image."""


QUANTIZE_PIXELS = 1 << 18
"""Pixels of a linear image quantized at a time by ``png_pixels`` (its float temporaries
take about 40 bytes a pixel): the peak of an anti-aliased PNG's write without it."""


def png_pixels(image: np.ndarray, bit_depth: int, alpha: bool) -> np.ndarray:
    """Quantize a linear image to sRGB-encoded PNG pixels.

    Parameters
    ----------
    image : (H, W, 4) float
        Linear RGBA.
    bit_depth : int
        8 or 16.
    alpha : bool
        Keep the alpha channel (not sRGB-encoded).

    Returns
    -------
    (H, W, 3 or 4) uint8 or uint16
        RGB, or RGBA with ``alpha``.
    """
    image = np.asarray(image, dtype=np.float32)
    height, width = image.shape[:2]
    out = np.empty((height, width, 4 if alpha else 3),
                   dtype=np.uint8 if bit_depth == 8 else np.uint16)
    rows = max(1, QUANTIZE_PIXELS // max(width, 1))
    for top in range(0, height, rows):  # in bands: the temporaries stay small
        out[top:top + rows] = _quantized(image[top:top + rows], bit_depth, alpha)
    return out


def _quantized(image: np.ndarray, bit_depth: int, alpha: bool) -> np.ndarray:
    """``png_pixels`` of one band of rows (h, W, 4) float32: (h, W, 3 or 4). With
    ``alpha`` the colours, premultiplied in ``image`` (as OpenEXR's), are divided by the
    alpha where it is partial (anti-aliased edges): PNG, TIFF and JPEG hold straight
    colour."""
    if not alpha:
        return png_levels(image[..., :3], bit_depth)
    a = image[..., 3:4]
    rgb = image[..., :3]
    partial = (a > 0) & (a < 1)
    if partial.any():
        rgb = np.where(partial, rgb / np.where(partial, a, 1), rgb)
    return np.concatenate([png_levels(rgb, bit_depth), alpha_levels(a, bit_depth)], axis=2)


def png_levels(linear: np.ndarray, bit_depth: int) -> np.ndarray:
    """The sRGB-encoded PNG levels (same shape; uint8 or uint16) of float32 linear colour
    values, clamped to [0, 1]."""
    if bit_depth == 8:
        return srgb8(linear)
    return np.rint(srgb_encode(linear) * 65535).astype(np.uint16)


def alpha_levels(alpha: np.ndarray, bit_depth: int) -> np.ndarray:
    """The PNG levels (same shape; uint8 or uint16) of alpha values, clamped to [0, 1]
    (alpha is not sRGB-encoded)."""
    top = 255 if bit_depth == 8 else 65535
    return np.rint(np.clip(alpha, 0.0, 1.0) * top).astype(np.uint8 if bit_depth == 8
                                                          else np.uint16)


COMPARED_CHANNELS = ("R", "G", "B", "A")


class LevelsImage:
    """An image open for reading its colour channels in bands of rows, in 8-bit level
    units (``open_levels``): only the header is read until ``levels`` is called.

    Attributes
    ----------
    path : the file.
    width, height : its size in pixels (its data window's).
    channels : the names of the channels read: those of R, G, B and A the file holds.
    decoder_bytes : what the decoder may hold beyond a band: an interlaced PNG's whole
        image, a JPEG's coefficients (a progressive one's, 2 bytes a sample, are held
        whole), a tiled image's row of tiles.
    """

    def __init__(self, path: Path, inp: oiio.ImageInput) -> None:
        import OpenImageIO as oiio

        spec = inp.spec()
        names = tuple(spec.channelnames)
        self._keep = [names.index(c) for c in COMPARED_CHANNELS if c in names]
        if not self._keep:
            raise InputError(f"{path}: no R, G, B or A channel")
        self.path, self._inp, self._spec = path, inp, spec
        self.width, self.height = spec.width, spec.height
        self.channels = tuple(names[k] for k in self._keep)
        self._format = {oiio.UINT8: oiio.UINT8, oiio.UINT16: oiio.UINT16}.get(
            spec.format.basetype, oiio.FLOAT)
        self._rows: tuple[int, np.ndarray] | None = None  # a tiled image's last tile rows
        sample = {oiio.UINT8: 1, oiio.UINT16: 2}.get(self._format, 4)
        row = spec.width * spec.nchannels * sample
        suffix = path.suffix.lower()
        self.decoder_bytes = (row * spec.height if suffix == ".png" and _interlaced_png(path)
                              else 2 * spec.width * spec.height * spec.nchannels
                              if suffix in JPEG_SUFFIXES else row * spec.tile_height)

    def levels(self, top: int, bottom: int) -> np.ndarray:
        """Rows ``top`` to ``bottom`` (h, W, C) float64: a PNG's, TIFF's or JPEG's stored
        levels scaled to 0-255 (16-bit ones divided by 257); an EXR's linear values times
        255 (as the shading tolerance counts levels). Read in order from the top, as the
        decoders read. An ``InputError`` if the file cannot be read."""
        pixels = self._stored(top, bottom)
        first = self._keep[0]
        levels = pixels[..., [k - first for k in self._keep]].astype(np.float64)
        if pixels.dtype == np.uint16:
            levels /= 257.0
        elif pixels.dtype != np.uint8:
            levels *= 255.0
        return levels

    def _stored(self, top: int, bottom: int) -> np.ndarray:
        """Rows ``top`` to ``bottom`` of the channels from the first to the last kept, as
        stored (uint8, uint16) or float32. A tiled image's are cut from whole rows of
        tiles, the last of which are kept for the next band (each tile is read once)."""
        spec = self._spec
        if not spec.tile_height:
            return self._read_rows(self._inp.read_scanlines, top, bottom)
        step = spec.tile_height
        start, end = top // step * step, min(-(-bottom // step) * step, spec.height)
        held_top, held = self._rows or (0, np.empty(0))
        if not held_top <= start < held_top + len(held):
            held_top, held = start, held[:0]
        if held_top + len(held) < end:
            more = self._read_rows(self._read_tiles, held_top + len(held), end)
            held = np.concatenate([held[start - held_top:], more]) if len(held) else more
            held_top = start
        self._rows = (held_top, held)
        return held[top - held_top:bottom - held_top]

    def _read_tiles(self, subimage: int, miplevel: int, ybegin: int, yend: int, z: int,
                    chbegin: int, chend: int, fmt: oiio.TypeDesc) -> np.ndarray | None:
        """``read_scanlines`` for a tiled image: the whole rows of tiles ``ybegin`` to
        ``yend`` (on tile boundaries, or the image's end)."""
        spec = self._spec
        return self._inp.read_tiles(subimage, miplevel, spec.x, spec.x + spec.width, ybegin,
                                    yend, z, z + 1, chbegin, chend, fmt)

    def _read_rows(self, read: Callable[..., np.ndarray | None], top: int, bottom: int
                   ) -> np.ndarray:
        """Rows ``top`` to ``bottom`` (h, W, C) of the channels from the first to the last
        kept, read by ``read`` (``read_scanlines``' arguments), or an ``InputError`` saying
        why they could not be (without libpng's own line on stderr)."""
        spec, first, last = self._spec, self._keep[0], self._keep[-1] + 1
        with captured_stderr() as said:
            pixels = read(0, 0, spec.y + top, spec.y + bottom, spec.z, first, last,
                          self._format)
        if pixels is None or pixels.ndim != 3:
            raise InputError(f"{self.path}: cannot read image: "
                             f"{_read_error(self._inp.geterror(), said) or 'no pixels'}")
        return pixels


def _interlaced_png(path: Path) -> bool:
    """Whether the PNG at ``path`` is interlaced (Adam7), which its decoder reads whole:
    the interlace byte of its IHDR chunk, which a PNG starts with (False if it can no
    longer be read: its pixels will not be either)."""
    try:
        with open(path, "rb") as file:
            head = file.read(29)
    except OSError:
        return False
    return len(head) == 29 and head[12:16] == b"IHDR" and head[28] == 1


@contextlib.contextmanager
def open_levels(path: Path) -> Iterator[LevelsImage]:
    """The image at ``path`` open for reading in 8-bit level units (``LevelsImage``),
    closed on leaving.

    Raises
    ------
    InputError
        An unsupported suffix, not a regular file, or a file OpenImageIO cannot open.
    """
    import OpenImageIO as oiio

    if path.suffix.lower() not in SUPPORTED_OUTPUT_SUFFIXES:
        raise InputError(f"{path}: unsupported image format '{path.suffix}' "
                         f"(supported: {', '.join(SUPPORTED_OUTPUT_SUFFIXES)})")
    check_regular_file(path)
    config = oiio.ImageSpec()
    config.attribute("oiio:UnassociatedAlpha", 1)  # a PNG's bytes as stored
    with captured_stderr() as said:
        inp = oiio.ImageInput.open(str(path), config)
    if inp is None:
        raise InputError(f"{path}: cannot read image: {_read_error(oiio.geterror(), said)}")
    try:
        yield LevelsImage(path, inp)
    finally:
        inp.close()


def read_levels(path: Path) -> tuple[np.ndarray, tuple[str, ...]]:
    """The whole image at ``path`` in 8-bit level units (``LevelsImage.levels``), (H, W, C)
    float64, and its channels' names."""
    with open_levels(path) as image:
        return image.levels(0, image.height), image.channels


@contextlib.contextmanager
def captured_stderr() -> Iterator[list[str]]:
    """Collect, into the list given, the lines C libraries write on file descriptor 2 while
    the block runs (libpng prints its errors there, besides reporting them to OpenImageIO),
    so that polyshade's one line is the only one. The descriptor is the process's: only
    for a single thread's reads (``polyshade compare``). Nothing is collected where
    descriptor 2 is closed."""
    said: list[str] = []
    try:
        saved = os.dup(2)
    except OSError:
        yield said
        return
    sys.stderr.flush()
    with tempfile.TemporaryFile() as capture:
        os.dup2(capture.fileno(), 2)
        try:
            yield said
        finally:
            os.dup2(saved, 2)
            os.close(saved)
            capture.seek(0)
            said.extend(capture.read().decode(errors="replace").splitlines())


def _read_error(error: str, said: list[str]) -> str:
    """One line of what OpenImageIO reported, or else of what the C library printed."""
    return _one_line(error) or _one_line(" ".join(said))


def _one_line(message: str) -> str:
    return " ".join(message.split())


def imath_matrix(m: np.ndarray) -> tuple[float, ...]:
    """A (4, 4) matrix for column vectors as the 16 floats of an Imath matrix (row vectors)."""
    return tuple(float(v) for v in np.asarray(m).T.ravel())


def write_image(path: Path, image: np.ndarray, depth: np.ndarray | None,
                camera: ImageCamera | None,
                bit_depth: int = 8, alpha: bool = False,
                cancelled: threading.Event | None = None,
                compression: int = PNG_COMPRESSION, quality: int = JPEG_QUALITY,
                channels: Sequence[tuple[str, np.ndarray]] = (),
                header: dict[str, str] | None = None) -> bool:
    """Write a render to ``path`` (.png, .tif, .jpg or .exr) atomically.

    Parameters
    ----------
    path : Path
        The destination (see ``check_output_path``).
    image : (H, W, 4) float32, or (H, W, 3 or 4) uint8 or uint16 for a PNG
        Linear RGBA; or a PNG's pixels, already encoded (``png_pixels``), whose type and
        channels then give the bit depth and alpha.
    depth : (H, W) float32, or None for a PNG
        View depth (EXR channel Z; +inf where nothing is drawn).
    camera : ImageCamera or None
        The camera, stored as metadata (None: no camera, a PNG only, such as ``polyshade
        compare``'s heat map) (EXR: the standard worldToCamera and worldToNDC
        matrices, in OpenEXR's conventions).
    bit_depth : int
        8 or 16, PNG only.
    alpha : bool
        PNG only: write RGBA instead of RGB.
    cancelled : threading.Event, optional
        Set by another thread to discard the image: checked before the temporary file is
        renamed over ``path``.
    compression : int
        PNG only: the zlib level, 0-9.
    quality : int
        JPEG only: 1-100.
    channels : sequence of (str, (H, W) float32)
        EXR only: data channels written after Z, by name.
    header : dict of str to str, optional
        EXR only: more string attributes of the header (what the data channels mean).

    Returns
    -------
    bool
        Whether the image was written (False: cancelled, nothing left behind).

    Raises
    ------
    InputError
        The path cannot be written as an image, or writing failed.
    """
    check_output_path(path)
    make_folder(path, "image")
    if path.suffix.lower() == ".exr":
        spec = _exr_spec(depth.shape, camera, [name for name, _ in channels])
        for key, value in (header or {}).items():
            spec.attribute(key, value)

        def band(top: int, bottom: int) -> np.ndarray:  # RGBA, Z and the data, float32
            return np.concatenate([image[top:bottom], depth[top:bottom, :, None],
                                   *(plane[top:bottom, :, None] for _, plane in channels)],
                                  axis=2).astype(np.float32)
    elif image.dtype.kind == "u":
        spec = _levels_spec(path, image.shape[:2], 8 * image.dtype.itemsize,
                            image.shape[2] == 4, compression, quality)

        def band(top: int, bottom: int) -> np.ndarray:
            return image[top:bottom]
    else:
        spec = _levels_spec(path, image.shape[:2], bit_depth, alpha, compression, quality)

        def band(top: int, bottom: int) -> np.ndarray:
            return png_pixels(image[top:bottom], bit_depth, alpha)
    spec.attribute("DateTime", "")  # no time stamp: identical inputs give identical bytes
    spec.attribute("Software", f"polyshade {__version__}")
    if camera is not None:
        spec.attribute("ImageDescription", json.dumps({"camera": camera.describe()}))
    return _write_atomically(path, spec, band, cancelled)


def _exr_spec(shape: tuple[int, int], camera: ImageCamera, extra: list[str]
              ) -> oiio.ImageSpec:
    """The ImageSpec of an EXR of ``shape`` (H, W): float32 R, G, B, A, Z and the ``extra``
    channels, zip-compressed, with the camera's matrices."""
    import OpenImageIO as oiio

    height, width = shape
    spec = oiio.ImageSpec(width, height, 5 + len(extra), oiio.FLOAT)
    spec.channelnames = ("R", "G", "B", "A", "Z", *extra)
    spec.alpha_channel, spec.z_channel = 3, 4
    spec.attribute("compression", "zip")
    spec.attribute("worldtocamera", oiio.TypeDesc("matrix"),
                   imath_matrix(camera.exr_world_to_camera))
    spec.attribute("worldToNDC", oiio.TypeDesc("matrix"), imath_matrix(camera.exr_world_to_ndc))
    return spec


def _levels_spec(path: Path, shape: tuple[int, int], bit_depth: int, alpha: bool,
                 compression: int, quality: int) -> oiio.ImageSpec:
    """The ImageSpec of an image of sRGB levels of ``shape`` (H, W), 8 or 16-bit RGB, or
    RGBA with ``alpha``, for the format of ``path``'s suffix:

    - a PNG is compressed at zlib level ``compression`` after libpng's Up filter (each row
      less the one above; none at level 0). Renders are smooth shading on a flat
      background: measured on them, Up makes files as small as libpng's default choice among
      all five filters per row, or smaller, in half the time or less (bench.py, PNG
      compression);
    - a TIFF is zip-compressed (lossless);
    - a JPEG (8-bit RGB: ``check_plan`` refuses the rest) has the ``quality``."""
    import OpenImageIO as oiio

    height, width = shape
    spec = oiio.ImageSpec(width, height, 4 if alpha else 3,
                          oiio.UINT8 if bit_depth == 8 else oiio.UINT16)
    if alpha:  # straight colour (``png_pixels``), which OpenImageIO must not divide again
        spec.alpha_channel = 3
        spec.attribute("oiio:UnassociatedAlpha", 1)
    suffix = path.suffix.lower()
    if suffix == ".png":
        spec.attribute("png:compressionLevel", compression)
        spec.attribute("png:filter", PNG_FILTER_UP if compression else PNG_FILTER_NONE)
    elif suffix in JPEG_SUFFIXES:
        spec.attribute("CompressionQuality", quality)
    else:
        spec.attribute("compression", "zip")
    return spec


def _write_atomically(path: Path, spec: oiio.ImageSpec,
                      band: Callable[[int, int], np.ndarray],
                      cancelled: threading.Event | None = None) -> bool:
    """Write the image ``spec`` describes, ``band(top, bottom)`` giving its rows (h, W, C),
    into a temporary file next to ``path``, then rename it over ``path`` unless
    ``cancelled`` is set by then (checked before the file is made and between bands;
    returns whether it was renamed); the temporary file never outlives the call, nor
    does a signal cut its closing in two. The temporaries of ``path`` that writers now
    gone left are removed first."""
    import OpenImageIO as oiio

    if cancelled is not None and cancelled.is_set():
        return False
    remove_dead_temporaries([path])
    tmp = temporary_path(path)
    rows = max(16, BAND_PIXELS // max(spec.width, 1) // 16 * 16)
    out = None
    written = 0
    try:
        out = oiio.ImageOutput.create(str(tmp))
        if out is None or not out.open(str(tmp), spec):
            raise OSError(oiio.geterror() or "cannot create file")
        while written < spec.height and not (cancelled is not None and cancelled.is_set()):
            bottom = min(written + rows, spec.height)
            if not out.write_scanlines(written, bottom, 0,
                                       np.ascontiguousarray(band(written, bottom))):
                raise OSError(out.geterror() or "write failed")
            written = bottom
        with signals_held():
            _close(out, spec, written, rows, path)
            out = None
            if written < spec.height:  # cancelled
                return False
            os.replace(tmp, path)
        return True
    except OSError as exc:
        raise InputError(f"{path}: cannot write image: {exc}") from exc
    finally:
        with signals_held():
            if out is not None:  # left by an error or a signal
                _close(out, spec, written, rows, path)
            tmp.unlink(missing_ok=True)


def _close(out: oiio.ImageOutput, spec: oiio.ImageSpec, written: int, rows: int,
           path: Path) -> None:
    """Close ``out``, of which the first ``written`` rows were written. An incomplete PNG
    is completed with blank rows first: libpng prints "No IDATs written into file" on
    stderr when a PNG is closed before any of its compressed rows were flushed (a few
    thousand bytes' worth, which blank or flat rows may never reach)."""
    if path.suffix.lower() == ".png":
        for top in range(written, spec.height, rows):
            bottom = min(top + rows, spec.height)
            out.write_scanlines(top, bottom, 0,
                                np.zeros((bottom - top, spec.width, spec.nchannels), np.uint8))
    out.close()
    out.geterror()  # read, so that OpenImageIO does not print it when ``out`` is freed
