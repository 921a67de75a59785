"""``Image``: a render as NumPy arrays, and its files.

Everything a render makes is here: the colour (linear RGBA), the depth, the data channels
asked for (``aov``), the camera, the counts and timings. ``save`` writes any format the
command line writes, with the same bytes, since the command line saves through it.
"""

from __future__ import annotations

import tempfile
import threading
from pathlib import Path
from types import TracebackType

import numpy as np

from polyshade_cli.errors import InputError
from polyshade_cli.io.image import JPEG_SUFFIXES, check_output_path, write_image
from polyshade_cli.io.writer import BackgroundWriter
from polyshade_cli.library.compose import RenderResult, channel_header
from polyshade_cli.library.keywords import in_keywords
from polyshade_cli.limits import JPEG_QUALITY, PNG_COMPRESSION
from polyshade_cli.pipeline.camera import Camera


class Image:
    """A rendered image (``render``, ``Renderer.render``).

    Attributes
    ----------
    color : (H, W, 4) float32
        Linear RGBA, row 0 at the top; premultiplied by alpha where anti-aliased edges
        make it partial (as OpenEXR's).
    depth : (H, W) float32
        View depth (distance along the view axis, world units), +inf where nothing is
        drawn: the EXR's Z.
    normal, position : (H, W, 3) float32 or None
        World-space shading normal (facing the camera) and surface point of each pixel,
        0 where nothing is drawn: the EXR's N and P (``aov`` has ``normal``, ``position``).
    object_id, triangle_id : (H, W) int32 or None
        The object (0, 1, ... in the scene's order) and its triangle seen at each pixel,
        -1 where nothing is drawn (``aov`` has ``id``).
    method : (H, W) int32 or None
        The code of the method whose formula shaded each pixel (``methods``), -1 where
        nothing is drawn (``aov`` has ``method``).
    camera : Camera
        The camera: ``exr_world_to_camera`` and ``exr_world_to_ndc`` are the
        matrices the EXR header holds.
    triangles, timings_s, shading_reports : dict
        What ``polyshade render --json`` reports: the triangle counts, the seconds of each
        stage, each method's counts.
    """

    def __init__(self, result: RenderResult, transparent: bool, timings_s: dict[str, float]
                 ) -> None:
        self._result = result
        self._transparent = transparent
        self.timings_s = timings_s
        self.triangles = result.triangles
        self.shading_reports = result.shading_reports
        self.camera: Camera = result.camera

    @property
    def color(self) -> np.ndarray:
        return self._result.color.rgba

    @property
    def depth(self) -> np.ndarray:
        return self._result.depth

    @property
    def normal(self) -> np.ndarray | None:
        return self._stacked(("N.X", "N.Y", "N.Z"))

    @property
    def position(self) -> np.ndarray | None:
        return self._stacked(("P.X", "P.Y", "P.Z"))

    @property
    def object_id(self) -> np.ndarray | None:
        return self._integers("id.object")

    @property
    def triangle_id(self) -> np.ndarray | None:
        return self._integers("id.triangle")

    @property
    def method(self) -> np.ndarray | None:
        return self._integers("method")

    @property
    def method_map(self) -> np.ndarray | None:
        """(H, W, 3) uint8 sRGB ``--debug-methods`` map, where it was asked for."""
        return self._result.method_map

    def srgb8(self) -> np.ndarray:
        """(H, W, 4) uint8: the sRGB levels a PNG of this image stores (alpha 255 where the
        background is opaque)."""
        return self._result.color.levels(8, alpha=True)

    def srgb16(self) -> np.ndarray:
        """(H, W, 4) uint16: the levels a 16-bit PNG stores."""
        return self._result.color.levels(16, alpha=True)

    @in_keywords
    def save(self, path: str | Path, bit_depth: int = 8,
             png_compression: int = PNG_COMPRESSION, quality: int = JPEG_QUALITY,
             cancelled: threading.Event | None = None) -> bool:
        """Write the image to ``path`` (.png, .tif, .jpg or .exr), atomically, as
        ``polyshade render -o PATH`` writes it (the same bytes): a PNG, TIFF or JPEG of the
        sRGB levels (``bit_depth`` 8 or 16, not for JPEG), an EXR of linear RGBA, Z, the
        data channels and the camera. ``cancelled``: set by another thread to discard the
        file before it is renamed into place. Returns whether it was written.

        Raises
        ------
        InputError
            A path or an option that does not apply (the command line's messages).
        """
        path = Path(path)
        check_output_path(path)
        suffix = path.suffix.lower()
        if bit_depth not in (8, 16):
            raise InputError(f"bit_depth: expected 8 or 16, got {bit_depth!r}")
        if suffix in JPEG_SUFFIXES and self._transparent:
            raise InputError(f"{path}: a JPEG has no alpha channel for a transparent "
                             "background (write a PNG, or give a background)")
        result = self._result
        exr = suffix == ".exr"
        pixels = result.color.rgba if exr else result.color.levels(bit_depth)
        channels = result.channels if exr else []
        return write_image(path, pixels, result.depth if exr else None, result.camera,
                           channels=channels, header=channel_header() if channels else None,
                           bit_depth=bit_depth, alpha=self._transparent, cancelled=cancelled,
                           compression=png_compression, quality=quality)

    def save_method_map(self, path: str | Path, png_compression: int = PNG_COMPRESSION,
                        cancelled: threading.Event | None = None) -> bool:
        """Write the ``--debug-methods`` map (``method_map``) as a PNG; returns whether it
        was written."""
        if self.method_map is None:
            raise InputError(f"{path}: this image has no method map (render it with "
                             "method_map=True)")
        return write_image(Path(path), self.method_map, None, None, cancelled=cancelled,
                           compression=png_compression)

    def _repr_png_(self) -> bytes:
        """The PNG bytes ``save`` writes, which Jupyter shows."""
        with tempfile.TemporaryDirectory() as folder:
            path = Path(folder) / "image.png"
            self.save(path)
            return path.read_bytes()

    def _channel(self, name: str) -> np.ndarray | None:
        return next((plane for key, plane in self._result.channels if key == name), None)

    def _stacked(self, names: tuple[str, str, str]) -> np.ndarray | None:
        planes = [self._channel(name) for name in names]
        return None if planes[0] is None else np.stack(planes, axis=-1)

    def _integers(self, name: str) -> np.ndarray | None:
        plane = self._channel(name)
        return None if plane is None else plane.astype(np.int32)

    def __repr__(self) -> str:
        height, width = self.depth.shape if self.depth is not None else self.color.shape[:2]
        return f"<polyshade Image {width}x{height}>"


class ImageWriter:
    """Saves images on a background thread while the caller renders the next ones, as the
    command line writes its batches: every file is complete once the block ends.

    ::

        with ps.ImageWriter() as save:
            for view in renderer.turntable(8):
                save(renderer.render(view), f"out/{view.name}.png")

    A write that fails raises its ``InputError`` from the next ``save`` or the end of the
    block; leaving the block by an exception discards what is still queued (and the image
    being written, left without a partial file). ``pending``: images that may wait besides
    the one being written (the memory of that many images).
    """

    def __init__(self, pending: int = 1) -> None:
        self._writer = BackgroundWriter(pending=pending)

    def __call__(self, image: Image, path: str | Path, bit_depth: int = 8,
                 png_compression: int = PNG_COMPRESSION, quality: int = JPEG_QUALITY
                 ) -> None:
        """Queue ``image.save(path, ...)``; waits while ``pending`` images wait."""
        check_output_path(Path(path))
        self._writer.submit(path, lambda cancelled: image.save(
            path, bit_depth, png_compression, quality, cancelled))
        self._writer.finished()

    def __enter__(self) -> ImageWriter:
        return self

    def __exit__(self, kind: type[BaseException] | None, error: BaseException | None,
                 trace: TracebackType | None) -> None:
        self._writer.__exit__(kind, error, trace)
