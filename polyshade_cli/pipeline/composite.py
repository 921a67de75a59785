"""Compositing: the shaded visible fragments made full images (colour with alpha over the
background, depth, data channels), the samples of a pixel box-filtered into it
(``--samples``); the depth resolve that picks the visible fragments is
``raster.visibility``'s."""

from __future__ import annotations

from dataclasses import dataclass, replace
from functools import cached_property

import numpy as np

from polyshade_cli.errors import InputError
from polyshade_cli.io.image import alpha_levels, png_levels, png_pixels
from polyshade_cli.pipeline.camera import Camera
from polyshade_cli.pipeline.interpolate import interpolate_over_faces, polygon_planes
from polyshade_cli.pipeline.prepare import PreparedMesh
from polyshade_cli.pipeline.raster.fragments import Fragments, compact_indices
from polyshade_cli.scene.schema import setting_name


@dataclass(frozen=True, eq=False)
class ColorImage:
    """The colour of a render, linear RGBA, held as it was made: the covered pixels'
    colours over the background (one sample a pixel: ``covered``), or a whole image
    (several samples a pixel, box-filtered: ``whole``). ``rgba`` builds the image once;
    ``levels`` encodes the PNG's pixels from the form held, value for value the same.

    Attributes
    ----------
    width, height : the size in pixels.
    background : linear RGB where nothing is drawn; ``transparent``: alpha 0 (and black)
        there instead.
    covered : (pixel (P,) int64 flat indices, colours (3, P) float32), or None.
    whole : (H, W, 4) float32 linear RGBA premultiplied by alpha, or None.
    """

    width: int
    height: int
    background: tuple[float, float, float]
    transparent: bool
    covered: tuple[np.ndarray, np.ndarray] | None = None
    whole: np.ndarray | None = None

    @cached_property
    def rgba(self) -> np.ndarray:
        """(H, W, 4) float32 linear RGBA, row 0 at the top (``color_image``)."""
        if self.whole is not None:
            return self.whole
        pixel, colors = self.covered
        fill = (0.0, 0.0, 0.0, 0.0) if self.transparent else (*self.background, 1.0)
        return _scattered(pixel, colors, self.width, self.height, fill)

    def levels(self, bit_depth: int, alpha: bool | None = None) -> np.ndarray:
        """The sRGB-encoded levels (H, W, 3, or 4 with ``alpha``: default ``transparent``)
        uint8 (``bit_depth`` 8) or uint16 (16) that a PNG of this image stores."""
        alpha = self.transparent if alpha is None else alpha
        if self.whole is not None or alpha != self.transparent:
            return png_pixels(self.rgba, bit_depth, alpha)
        pixel, colors = self.covered
        return png_image(pixel, (self.height, self.width), colors, self.background,
                         self.transparent, bit_depth)


def color_image(frags: Fragments, colors: np.ndarray, background: tuple[float, float, float],
                transparent: bool) -> np.ndarray:
    """The (H, W, 4) float32 linear RGBA image: ``colors`` (3, P) at the covered pixels with
    alpha 1, and elsewhere the background colour with alpha 1, or alpha 0 (and black) if
    ``transparent``. Built channel by channel (1-D scatters are fast) and returned as a
    view."""
    fill = (0.0, 0.0, 0.0, 0.0) if transparent else (*background, 1.0)
    return _scattered(frags.pixel, colors, frags.width, frags.height, fill)


def _scattered(pixel: np.ndarray, colors: np.ndarray, width: int, height: int,
               fill: tuple[float, float, float, float]) -> np.ndarray:
    """``color_image`` of the colours (3, P) at the flat indices ``pixel`` (P,)."""
    planes = np.empty((4, height * width), dtype=np.float32)
    for c, value in enumerate(fill):
        planes[c].fill(value)
        np.put(planes[c], pixel, colors[c] if c < 3 else np.float32(1.0))
    return planes.T.reshape(height, width, 4)


def depth_image(frags: Fragments) -> np.ndarray:
    """The (H, W) float32 view-depth image; +inf where nothing is drawn."""
    depth = np.full(frags.height * frags.width, np.inf, dtype=np.float32)
    depth[frags.pixel] = frags.depth
    return depth.reshape(frags.height, frags.width)


def png_image(pixel: np.ndarray, shape: tuple[int, int], colors: np.ndarray,
              background: tuple[float, float, float], transparent: bool, bit_depth: int
              ) -> np.ndarray:
    """The PNG pixels (H, W, 3, or 4 if ``transparent``) uint8 or uint16 of the image that
    ``color_image`` makes, encoded as ``io.image.png_pixels`` encodes it, value for value:
    only the covered pixels' colours (3, P) float32 (at the flat indices ``pixel`` (P,),
    ``Fragments.pixel``, of an image of ``shape`` (H, W)) and the background are
    encoded."""
    fill = np.array((0.0, 0.0, 0.0, 0.0) if transparent else (*background, 1.0), np.float32)
    channels = 4 if transparent else 3
    levels = np.concatenate([png_levels(fill[:3], bit_depth),
                             alpha_levels(fill[3:], bit_depth)])[:channels]
    # the background pixel repeated as bytes: a copy at memory speed, unlike a broadcast
    out = np.frombuffer(bytearray(levels.tobytes() * (shape[0] * shape[1])),
                        dtype=levels.dtype).reshape(-1, channels)
    covered = png_levels(colors, bit_depth)
    for c in range(3):  # a column at a time: far faster than scattering rows
        out[:, c][pixel] = covered[c]
    if transparent:
        out[:, 3][pixel] = alpha_levels(np.float32(1.0), bit_depth)
    return out.reshape(*shape, channels)


SAMPLE_BAND = 1 << 20
"""Samples resolved at a time with ``--samples`` above 1: the visibility buffer, fragments
and colours of a band of rows this large exist at once, never those of the whole sampled
image (``samples``**2 times the image)."""


def band_rows(width: int, height: int, samples: int) -> list[tuple[int, int]]:
    """The bands ``(first row, rows)`` of a ``width`` x ``height`` image whose samples
    (``samples`` x ``samples`` a pixel) are resolved together: whole rows of pixels, about
    ``SAMPLE_BAND`` samples each."""
    rows = max(1, SAMPLE_BAND // (width * samples * samples))
    return [(top, min(rows, height - top)) for top in range(0, height, rows)]


def sample_ranks(samples: int) -> np.ndarray:
    """(samples**2,) int64: the rank of each sample of a pixel (index ``b * samples + a``
    for the sample at ((a + 0.5) / samples, (b + 0.5) / samples)) by its distance to the
    pixel centre, nearest first, ties by index."""
    offset = 2 * np.arange(samples) + 1 - samples  # twice the offset, in 1 / samples
    squared = (offset[:, None] ** 2 + offset[None, :] ** 2).ravel()  # exact integers
    order = np.lexsort((np.arange(samples * samples), squared))
    ranks = np.empty(samples * samples, dtype=np.int64)
    ranks[order] = np.arange(samples * samples)
    return ranks


def _pixels_of_samples(frags: Fragments, samples: int, first_row: int
                       ) -> tuple[np.ndarray, np.ndarray]:
    """For the fragments of a sampled image (``samples`` x ``samples`` per pixel), the
    pixel (P,) int64 of each, flat in a band of pixel rows from ``first_row``, and its
    sample index (P,) (``sample_ranks``)."""
    column, row = frags.pixel % frags.width, frags.pixel // frags.width
    pixel = (row // samples - first_row) * (frags.width // samples) + column // samples
    return pixel, (row % samples) * samples + column % samples


def box_filtered(frags: Fragments, colors: np.ndarray, samples: int, first_row: int,
                 rows: int, fill: tuple[float, float, float, float]) -> np.ndarray:
    """The mean of each pixel's samples, for a band of ``rows`` pixel rows from
    ``first_row``: (4, rows * W) float32 linear RGBA (premultiplied), W the image's width
    in pixels. ``frags`` are the band's fragments in the sampled image (``samples`` x
    ``samples`` per pixel), ``colors`` (3, P) their colours (alpha 1); a sample nothing
    covers counts as ``fill``. Sums are taken in float64."""
    pixel, _ = _pixels_of_samples(frags, samples, first_row)
    size = rows * (frags.width // samples)
    per_pixel = samples * samples
    covered = np.bincount(pixel, minlength=size).astype(np.float64)
    empty = per_pixel - covered
    planes = np.empty((4, size), dtype=np.float32)
    for c in range(4):
        sums = covered if c == 3 else np.bincount(pixel, weights=colors[c], minlength=size)
        planes[c] = (sums + empty * fill[c]) / per_pixel
    return planes


def representative_fragments(frags: Fragments, samples: int, first_row: int, rows: int
                             ) -> tuple[Fragments, np.ndarray, np.ndarray]:
    """One fragment per covered pixel of a band of ``rows`` pixel rows from ``first_row``,
    numbered in the image of pixels (``frags`` are the band's fragments in the sampled
    image): the covered sample nearest the pixel centre, ties in index order
    (``sample_ranks``), where each was sampled (P,), in the sampled image's pixels, and
    its index (P,) among ``frags``. Data channels (depth, normals, ids) are taken from it,
    never averaged."""
    width = frags.width // samples
    pixel, sample = _pixels_of_samples(frags, samples, first_row)
    rank = sample_ranks(samples)[sample]
    best = np.full(rows * width, samples * samples, dtype=np.int64)
    np.minimum.at(best, pixel, rank)
    chosen = np.flatnonzero(rank == best[pixel])
    chosen = chosen[np.argsort(pixel[chosen], kind="stable")]
    picked = frags.select(chosen)
    return (replace(picked, width=width, height=frags.height // samples,
                    pixel=pixel[chosen] + first_row * width), picked.pixel, chosen)


CHANNEL_NAMES = {
    "normal": ("N.X", "N.Y", "N.Z"),
    "position": ("P.X", "P.Y", "P.Z"),
    "id": ("id.object", "id.triangle"),
    "method": ("method",),
}
"""The EXR channels of each data channel of ``--aov`` beside R, G, B, A and Z (``depth`` is
Z, always written)."""


CHANNEL_MEANINGS = {
    "N": "the shading normal (unit, world space): the interpolated vertex normal, or the "
         "face's (its polygon's) for flat shading, turned towards the viewer on back faces; "
         "0 where nothing is drawn",
    "P": "the world-space surface point seen at the pixel's sample; 0 where nothing is drawn",
    "id": "object (in the scene's order, from 0) and triangle (of the object's mesh as read: "
          "after triangulation and --drop-invalid, from 0), exact integers in float32; -1 "
          "where nothing is drawn",
    "method": "the code of the method whose formula shaded the pixel (polyshade:methods): its "
              "object's, or phong where fast-phong fell back to exact Phong; -1 where nothing "
              "is drawn",
}
"""What each group of data channels holds, recorded in the EXR's header."""


EXACT_FLOAT32 = 1 << 24  # integers below it are exact in float32


def data_channels(names: tuple[str, ...], frags: Fragments, sample_pixel: np.ndarray,
                  camera: Camera, objects: list[PreparedMesh], face_offsets: np.ndarray,
                  object_methods: list[str], method_codes: np.ndarray | None
                  ) -> list[tuple[str, np.ndarray]]:
    """The EXR data channels ``names`` (of ``CHANNEL_NAMES``; ``depth`` is Z and adds none)
    of an image, each an (H, W) float32 plane, with its channel name.

    ``frags`` hold one fragment per covered pixel, numbered in the image (a pixel's
    representative sample with several samples a pixel, ``representative_fragments``);
    ``sample_pixel`` (P,) is where each was sampled, in ``camera``'s pixels (the sampled
    image's camera, or the image's own, with ``frags.pixel``); faces are numbered across
    ``objects`` by ``face_offsets`` (n + 1,); ``object_methods`` names each object's
    shading method, ``method_codes`` (P,) gives the code of the method that shaded each
    fragment (for ``method``).
    """
    size = frags.width * frags.height
    shape = (frags.height, frags.width)
    owner = np.searchsorted(face_offsets, frags.face, side="right") - 1
    local = frags.face - face_offsets[owner]
    out: list[tuple[str, np.ndarray]] = []

    def planes(values: np.ndarray, fill: float, channels: tuple[str, ...]) -> None:
        for name, row in zip(channels, values, strict=True):
            plane = np.full(size, fill, dtype=np.float32)
            plane[frags.pixel] = row
            out.append((name, plane.reshape(shape)))

    if "normal" in names:
        normals = np.zeros((3, len(frags.face)), dtype=np.float32)
        for k, mesh in enumerate(objects):
            mine = np.flatnonzero(owner == k)
            if len(mine):
                normals[:, mine] = shading_normals(mesh, local[mine], frags.select(mine),
                                                   object_methods[k])
        normals *= np.where(frags.front, 1.0, -1.0).astype(np.float32)
        planes(normals, 0.0, CHANNEL_NAMES["normal"])
    if "position" in names:
        points, _ = camera.unproject(sample_pixel, frags.depth)
        planes(points, 0.0, CHANNEL_NAMES["position"])
    if "id" in names:
        if len(frags.face) and max(int(local.max()), len(objects)) >= EXACT_FLOAT32:
            raise InputError(f"{setting_name('aov')} id: a triangle index of "
                             f"{int(local.max()):,} is not exact in float32 (at most 2^24 "
                             "triangles an object)")
        planes(np.stack([owner, local]).astype(np.float32), -1.0, CHANNEL_NAMES["id"])
    if "method" in names:
        planes(method_codes.astype(np.float32)[None], -1.0, CHANNEL_NAMES["method"])
    return out


def shading_normals(mesh: PreparedMesh, face: np.ndarray, frags: Fragments, method: str
                    ) -> np.ndarray:
    """Unit shading normals (3, P) float32 of ``frags`` on faces ``face`` (P,) of ``mesh``,
    as seen from the front, as the shading ``method`` takes them: the face's (its
    polygon's) normal for flat shading, else the vertex normals interpolated and
    renormalized (the face normal where they cancel), in screen space for fast-phong (its
    quadratics are), with the fragments' barycentrics for the others."""
    if method == "flat":
        used, lookup = compact_indices(face, len(mesh.faces))
        if mesh.polygons is None:
            normal = mesh.face_normals[used]
        else:
            _, normal, _ = polygon_planes(mesh, used, np.zeros(3, dtype=np.float32))
        return normal[lookup[face]].T.astype(np.float32)
    bary = frags.bary_screen if method == "fast-phong" else frags.bary
    normals = interpolate_over_faces(mesh.vertex_normals.T, mesh.faces, face, bary)
    length = np.sqrt((normals * normals).sum(axis=0))
    cancel = length < 1e-6
    normals[:, cancel] = mesh.face_normals[face[cancel]].T
    length[cancel] = 1.0
    return normals / length
