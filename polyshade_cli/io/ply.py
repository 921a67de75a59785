"""PLY files, read by our own parser: the header (``plyheader``), the rows of every element
for ASCII (``plyascii``) and both binary byte orders (``plybinary``), and here the mesh they
hold (``read_ply``).

The mesh is the ``vertex`` element's x, y and z, its nx, ny and nz if all three are there,
and its red, green and blue as 8-bit sRGB vertex colours, decoded to linear RGB (none when
the vertices also have texture coordinates, as before: those files are textured, and
textures are not applied); and the ``face`` element's lists of vertex indices, polygons
triangulated by ``polygons.triangulate_polygons`` (a fan would be wrong for concave ones),
or, without a ``face`` element, the ``tristrips`` element's strips decoded. Other elements
and properties are read (their values checked in ASCII) and ignored.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from polyshade_cli.errors import InputError
from polyshade_cli.io.color import srgb_to_linear
from polyshade_cli.io.meshdata import MeshData
from polyshade_cli.io.plyascii import INDEX_NAMES, ElementData, as_declared, read_ascii_elements
from polyshade_cli.io.plybinary import read_binary_elements
from polyshade_cli.io.plyheader import read_header
from polyshade_cli.io.polygons import polygon_of_triangles, triangulate_polygons

TEXTURE_PAIRS = (("texture_u", "texture_v"), ("u", "v"), ("s", "t"))


def read_ply(path: Path, raw: bytes) -> MeshData:
    """Read the PLY file ``path`` holding ``raw``.

    Parameters
    ----------
    path : Path
        The file, for the messages.
    raw : bytes
        Its contents.

    Returns
    -------
    MeshData
        Empty (no faces) without vertices or faces.

    Raises
    ------
    InputError
        A header that is not a PLY header (``plyheader.read_header``), data that contradicts
        it or is shorter than it declares, values not of their declared type, fractional
        float indices, no x, y and z, or lists of fewer than 3 vertices.
    """
    header = read_header(path, raw)
    if header.format == "ascii":
        elements = read_ascii_elements(path, raw, header)
    else:
        elements = read_binary_elements(path, raw, header)
    vertex = elements.get("vertex")
    if vertex is None or not _rows(vertex):
        return _empty(path)
    vertices = _stack(vertex, "x", "y", "z")
    if vertices is None:
        raise InputError(f"{path}: cannot read mesh: the vertex element has no x, y and z")
    faces, polygons = _faces(path, elements, vertices)
    return MeshData(path=path, vertices=vertices, faces=faces,
                    normals=_stack(vertex, "nx", "ny", "nz"), colors=_colors(vertex, elements),
                    polygons=polygons)


def _rows(element: ElementData) -> int:
    """The number of rows of ``element``."""
    first = next(iter(element.columns.values()), None)
    if first is not None:
        return len(first)
    return len(next(iter(element.lists.values()))[1]) if element.lists else 0


def _empty(path: Path) -> MeshData:
    """A mesh without vertices or faces (``load_mesh`` refuses it)."""
    return MeshData(path=path, vertices=np.zeros((0, 3)), faces=np.zeros((0, 3), np.int64),
                    normals=None, colors=None)


def _stack(element: ElementData, *names: str) -> np.ndarray | None:
    """(N, len(names)) float64 of the scalar properties ``names``, or None if one is
    missing."""
    if not set(names) <= set(element.columns):
        return None
    return np.stack([element.columns[k].astype(np.float64) for k in names], axis=1)


def _colors(vertex: ElementData, elements: dict[str, ElementData]) -> np.ndarray | None:
    """Linear RGB (V, 3) float32 of the vertices' red, green and blue, or None (also for
    textured vertices)."""
    face = elements.get("face")
    textured = any({u, v} <= set(vertex.columns) for u, v in TEXTURE_PAIRS) or (
        face is not None and "texcoord" in face.lists)
    if textured or not {"red", "green", "blue"} <= set(vertex.columns):
        return None
    return srgb_to_linear(_eight_bit(np.column_stack(
        [vertex.columns[k] for k in ("red", "green", "blue")])))


def _eight_bit(rgb: np.ndarray) -> np.ndarray:
    """(V, 3) uint8 of colour values of any type: floats are fractions of 1 (non-finite
    ones 0), unsigned integers fractions of their type's largest value, uchar as is."""
    if rgb.dtype.kind == "f":
        finite = np.where(np.isfinite(rgb), rgb.astype(np.float64), 0.0)
        return np.clip(finite * 255.0, 0.0, 255.0).round().astype(np.uint8)
    if rgb.dtype.kind == "u" and rgb.dtype.itemsize > 1:
        return (rgb.astype(np.float64) * (255.0 / np.iinfo(rgb.dtype).max)).round().astype(
            np.uint8)
    return rgb.astype(np.uint8)


def _faces(path: Path, elements: dict[str, ElementData], vertices: np.ndarray
           ) -> tuple[np.ndarray, np.ndarray | None]:
    """The triangles (F, 3) int64 of the face lists or triangle strips, and each
    triangle's polygon (F,) (None when the file's faces are all triangles)."""
    name = "face" if "face" in elements else "tristrips"
    element = elements.get(name)
    lists = None if element is None else _index_list(element)
    if element is not None and lists is None and _rows(element):
        raise InputError(f"{path}: cannot read mesh: the {name} element has no vertex "
                         "index list")
    if lists is None:
        return np.zeros((0, 3), np.int64), None
    values, sizes = lists
    if values.dtype.kind == "f":
        as_declared(path, values.astype(np.float64), "int", f"{name} index")
    corners = values.astype(np.int64)
    if name == "tristrips":
        rows = np.split(corners, np.cumsum(sizes)[:-1])  # rows are strips: restart between
        joined = np.concatenate([np.append(r, -1) for r in rows]) if rows else corners
        return strip_triangles(joined), None
    return _polygons(path, corners, sizes, len(vertices), vertices)


def _index_list(element: ElementData) -> tuple[np.ndarray, np.ndarray] | None:
    """The vertex-index list of a face or strips ``element``: ``vertex_indices`` or
    ``vertex_index``, else its only list; None if there is none."""
    for name in INDEX_NAMES:
        if name in element.lists:
            return element.lists[name]
    return next(iter(element.lists.values())) if len(element.lists) == 1 else None


def _polygons(path: Path, corners: np.ndarray, sizes: np.ndarray, count: int,
              vertices: np.ndarray) -> tuple[np.ndarray, np.ndarray | None]:
    """Triangles of the face lists ``corners`` (C,) of ``sizes`` (F,) over ``count``
    vertices, and their polygons."""
    short = int(np.count_nonzero(sizes < 3))
    if short:
        raise InputError(f"{path}: {short} faces have fewer than 3 vertices")
    if (sizes == 3).all():
        return corners.reshape(-1, 3), None
    if len(corners) and not 0 <= corners.min() <= corners.max() < count:
        return _fans(corners, sizes), None  # load_mesh reports the bad indices
    return triangulate_polygons(vertices, corners, sizes), polygon_of_triangles(sizes)


def _fans(corners: np.ndarray, sizes: np.ndarray) -> np.ndarray:
    """Fan triangles (T, 3) int64 of the polygons ``sizes`` (P,) >= 3 of ``corners`` (C,)."""
    first = np.repeat(np.cumsum(sizes) - sizes, sizes - 2)
    step = np.arange(len(first)) - np.repeat(np.cumsum(sizes - 2) - (sizes - 2), sizes - 2)
    return np.stack([corners[first], corners[first + step + 1], corners[first + step + 2]],
                    axis=1)




def strip_triangles(strips: np.ndarray) -> np.ndarray:
    """Decode triangle strips.

    Triangle i of a strip is (s[i], s[i+1], s[i+2]), its first two corners swapped when i is
    odd to keep the winding; triangles repeating an index (the strips' stitches) are
    dropped.

    Parameters
    ----------
    strips : (N,) int
        Vertex indices, -1 between strips.

    Returns
    -------
    (T, 3) int64
        The triangles.
    """
    s = np.asarray(strips, dtype=np.int64)
    if len(s) < 3:
        return np.zeros((0, 3), dtype=np.int64)
    a, b, c = s[:-2], s[1:-1], s[2:]
    strip_start = np.concatenate([[0], np.flatnonzero(s < 0) + 1])
    index = np.arange(len(a))
    start = strip_start[np.searchsorted(strip_start, index, side="right") - 1]
    odd = (index - start) % 2 == 1
    tris = np.stack([np.where(odd, b, a), np.where(odd, a, b), c], axis=1)
    keep = (tris >= 0).all(axis=1) & (a != b) & (b != c) & (a != c)
    return tris[keep]

