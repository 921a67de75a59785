"""PLY specifics: a fast reader for the common ASCII layout, and the completion of what
trimesh reads of the others.

``read_simple_ascii_ply`` reads triangle-only ASCII PLY files with a few array operations
(trimesh parses them line by line, 0.5 s for bunny.ply). For the files trimesh reads,
``check_ply_elements`` refuses truncated data that trimesh accepts silently, and
``ply_faces`` triangulates the polygons again from trimesh's raw lists with
``polygons.triangulate_polygons`` (trimesh fans them, which is wrong for concave ones) or
decodes a ``tristrips`` element (trimesh ignores it). trimesh's raw PLY structure is
``{name: {"length": n, "data": ...}}``, where ``data`` is a structured array (binary) or a
dict of per-property arrays (ASCII). Vertex colours are 8-bit sRGB, decoded to linear RGB.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path
from typing import NamedTuple

import numpy as np

from polyshade_cli.errors import InputError
from polyshade_cli.io.color import srgb_to_linear
from polyshade_cli.io.meshdata import MeshData
from polyshade_cli.io.polygons import triangulate_polygons
from polyshade_cli.io.text import read_rows

PLY_DTYPES = {"char": np.int8, "uchar": np.uint8, "short": np.int16, "ushort": np.uint16,
              "int": np.int32, "uint": np.uint32, "float": np.float32, "double": np.float64,
              "int8": np.int8, "uint8": np.uint8, "int16": np.int16, "uint16": np.uint16,
              "int32": np.int32, "uint32": np.uint32, "float32": np.float32,
              "float64": np.float64}


PLY_TEXTURE_NAMES = {"s", "t", "u", "v", "texture_u", "texture_v"}
PLY_COLOR_NAMES = {"red", "green", "blue", "alpha"}
PLY_INDEX_NAMES = ("vertex_indices", "vertex_index")


# --- the simple ASCII layout ---------------------------------------------------------------


class _Layout(NamedTuple):
    """The header of a PLY file in the layout ``read_simple_ascii_ply`` reads.

    Attributes
    ----------
    body : int
        Offset of the data, after the ``end_header`` line.
    vertices, faces : int
        The declared element counts (both > 0).
    properties : list of [type, name]
        The vertex element's scalar properties, in order.
    index_type : str
        The PLY type of the face element's vertex indices.
    """

    body: int
    vertices: int
    faces: int
    properties: list[list[str]]
    index_type: str


def read_simple_ascii_ply(path: Path) -> MeshData | None:
    """Read the common ASCII PLY layout with a few array operations.

    That layout is a ``vertex`` element of scalar properties (x, y, z; optionally nx, ny, nz
    and uchar red, green, blue, alpha; others are ignored, as trimesh ignores them) and a
    ``face`` element of one list property, every face a triangle, nothing else.

    Parameters
    ----------
    path : Path
        A PLY file.

    Returns
    -------
    MeshData or None
        None for any other file (texture coordinates, incomplete colours, other elements or
        face properties, irregular, truncated or unusual data): trimesh then reads it and
        its errors are reported.

    Raises
    ------
    InputError
        A value is not of its declared integer type.
    """
    try:
        raw = path.read_bytes()
    except OSError:
        return None
    layout = _simple_layout(raw)
    table = None if layout is None else _simple_table(raw[layout.body:], layout)
    if table is None:
        return None
    return _simple_mesh(path, layout, *table)


def _simple_layout(raw: bytes) -> _Layout | None:
    """The layout of the PLY file ``raw`` if ``read_simple_ascii_ply`` can read it (judged
    from the header alone), else None."""
    end = raw.find(b"end_header")
    if not raw.startswith(b"ply") or end < 0:
        return None
    start = raw.find(b"\n", end)
    header = _header_elements(raw[:end].decode("ascii", errors="replace").split("\n")[1:])
    if header is None:
        return None
    ascii_format, elements = header
    if not ascii_format or start < 0 or [e[0] for e in elements] != ["vertex", "face"]:
        return None
    (_, n_vertices, vertex_props), (_, n_faces, face_props) = elements
    if not (_simple_vertex_properties(vertex_props) and _simple_face_properties(face_props)):
        return None
    if not n_vertices or not n_faces:
        return None  # empty elements: trimesh's business
    return _Layout(start + 1, n_vertices, n_faces, vertex_props, face_props[0][2])


def _header_elements(lines: list[str]) -> tuple[bool, list[tuple[str, int, list[list[str]]]]
                                                 ] | None:
    """Whether the header ``lines`` (after ``ply``, up to ``end_header``) declare ASCII 1.0,
    and their elements (name, count, properties as lists of words after ``property``); None
    if a line is not a comment, format, element or property statement."""
    elements: list[tuple[str, int, list[list[str]]]] = []
    ascii_format = False
    for line in lines:
        words = line.split()
        if not words or words[0] in ("comment", "obj_info"):
            continue
        if words[0] == "format":
            ascii_format = words[1:] == ["ascii", "1.0"]
        elif (words[0] == "element" and len(words) == 3 and words[2].isascii()
              and words[2].isdigit() and len(words[2]) <= 18):
            elements.append((words[1], int(words[2]), []))
        elif words[0] == "property" and elements:
            elements[-1][2].append(words[1:])
        else:
            return None
    return ascii_format, elements


def _simple_vertex_properties(props: list[list[str]]) -> bool:
    """Whether the vertex properties are distinct scalars with x, y, z, no texture
    coordinates, and either no colour or uchar red, green, blue (and alpha)."""
    if not all(len(p) == 2 and p[0] in PLY_DTYPES for p in props):
        return False
    names = [p[1] for p in props]
    colored = PLY_COLOR_NAMES & set(names)
    return not (not {"x", "y", "z"} <= set(names) or PLY_TEXTURE_NAMES & set(names)
                or len(set(names)) != len(names)
                or (colored and (not {"red", "green", "blue"} <= colored or any(
                    props[names.index(k)][0] not in ("uchar", "uint8") for k in colored))))


def _simple_face_properties(props: list[list[str]]) -> bool:
    """Whether the face properties are one list of vertex indices."""
    return (len(props) == 1 and len(props[0]) == 4 and props[0][0] == "list"
            and props[0][1] in PLY_DTYPES and props[0][2] in PLY_DTYPES
            and props[0][3] in PLY_INDEX_NAMES)


def _simple_table(body: bytes, layout: _Layout) -> tuple[np.ndarray, np.ndarray] | None:
    """The vertex values (V, P) float64 and the face rows (F, 4) int64 (the count 3, then the
    indices) of the data ``body``, or None unless it holds exactly these rows."""
    if b"_" in body or b"#" in body:
        return None  # 1_0 and comments: trimesh's business
    try:
        lines = body.decode("ascii").split("\n")
    except UnicodeDecodeError:
        return None
    rows = layout.vertices + layout.faces
    if len(lines) < rows or any(line.strip() for line in lines[rows:]):
        return None
    values = read_rows(lines[:layout.vertices], np.float64)
    corners = read_rows(lines[layout.vertices:rows], np.int64)
    if values is None or corners is None:
        return None
    if (values.shape != (layout.vertices, len(layout.properties))
            or corners.shape != (layout.faces, 4) or (corners[:, 0] != 3).any()):
        return None
    return values, corners


def _simple_mesh(path: Path, layout: _Layout, values: np.ndarray, corners: np.ndarray
                 ) -> MeshData:
    """The mesh of the vertex ``values`` (V, P) and face rows ``corners`` (F, 4), each
    checked against its declared type."""
    faces = _as_declared(path, corners[:, 1:], layout.index_type, "face index"
                         ).astype(np.int64)
    names = [p[1] for p in layout.properties]

    def columns(*keys: str) -> np.ndarray | None:
        if not set(keys) <= set(names):
            return None
        return np.stack([_as_declared(path, values[:, names.index(k)],
                                      layout.properties[names.index(k)][0], f"vertex {k}"
                                      ).astype(np.float64) for k in keys], axis=1)

    colors = columns("red", "green", "blue")
    if colors is not None:
        colors = srgb_to_linear(colors.astype(np.uint8))
    return MeshData(path=path, vertices=columns("x", "y", "z"), faces=faces,
                    normals=columns("nx", "ny", "nz"), colors=colors)


def _as_declared(path: Path, values: np.ndarray, declared: str, what: str) -> np.ndarray:
    """``values`` (any shape) cast to their declared PLY type, as a binary file would hold
    them: floats rounded to float32 (overflowing to inf, refused later) and integers that
    must be whole and within the type's range (else an InputError counting them)."""
    dtype = np.dtype(PLY_DTYPES[declared])
    if dtype.kind == "f":
        with np.errstate(over="ignore"):
            return values.astype(dtype)
    info = np.iinfo(dtype)
    bad = ~np.isfinite(values) | (values != np.round(values)) | (values < info.min) | (
        values > info.max)
    if bad.any():
        raise InputError(f"{path}: {int(bad.sum())} values of {what} are not {declared} "
                         f"integers (e.g. {values[bad].flat[0].item():g})")
    return values.astype(dtype)


# --- trimesh's raw elements --------------------------------------------------------------


def check_ply_elements(path: Path, elements: dict) -> None:
    """Compare the element counts in a PLY header with the rows trimesh read.

    trimesh stops silently at the end of a truncated ASCII PLY (binary ones it rejects).

    Parameters
    ----------
    path : Path
        The file, for the message.
    elements : dict
        trimesh's raw PLY structure.

    Raises
    ------
    InputError
        An element has fewer complete rows than its header declares.
    """
    for name, element in elements.items():
        declared = element.get("length", 0)
        read = _complete_rows(element.get("data"))
        if read < declared:
            noun = {"vertex": "vertices", "face": "faces"}.get(name, f"'{name}' elements")
            raise InputError(f"{path}: header declares {declared} {noun}, file has {read}")


def _complete_rows(data: np.ndarray | dict | None) -> int:
    """Rows of one PLY element that were read in full (a cut-off last line has empty lists)."""
    if isinstance(data, np.ndarray):
        return len(data)
    if not data:
        return 0
    columns = list(data.values())
    complete = np.ones(len(columns[0]), dtype=bool)
    for column in columns:
        if column.dtype == object:
            complete &= np.array([len(row) > 0 for row in column], dtype=bool)
    return int(complete.sum())


def ply_faces(data: MeshData, elements: dict) -> MeshData:
    """The mesh trimesh read with its faces taken from the PLY's own lists.

    Parameters
    ----------
    data : MeshData
        The mesh as trimesh read it (polygons fanned, triangle strips ignored).
    elements : dict
        trimesh's raw PLY structure of the same file.

    Returns
    -------
    MeshData
        ``data`` with its polygons triangulated by ``polygons.triangulate_polygons``, or, for
        a PLY without a ``face`` element, its ``tristrips`` decoded; ``data`` itself when
        there is nothing to redo (all triangles, or lists ``load_mesh`` refuses anyway).
    """
    if "face" not in elements:
        return _strip_mesh(data, elements)
    lists = _ply_lists(elements["face"].get("data"))
    if lists is None or (lists[1] == 3).all():
        return data
    corners, sizes = lists
    if len(corners) and not 0 <= corners.min() <= corners.max() < len(data.vertices):
        return data  # load_mesh reports the bad indices
    if (sizes < 3).any():
        return data
    return replace(data, faces=triangulate_polygons(data.vertices, corners, sizes))


def _strip_mesh(data: MeshData, elements: dict) -> MeshData:
    """The mesh of a PLY's ``tristrips`` and ``vertex`` elements, or ``data`` if it lacks
    either."""
    strips = _ply_lists(elements.get("tristrips", {}).get("data"))
    if strips is None or "vertex" not in elements:
        return data
    corners, sizes = strips
    rows = np.split(corners, np.cumsum(sizes)[:-1])  # rows are strips: restart between
    joined = np.concatenate([np.append(r, -1) for r in rows]) if rows else corners
    vertex = elements["vertex"]["data"]
    return replace(data, vertices=_ply_columns(vertex, "x", "y", "z"),
                   faces=strip_triangles(joined),
                   normals=_ply_columns(vertex, "nx", "ny", "nz"),
                   colors=_ply_colors(vertex))


def _ply_columns(vertex: np.ndarray | dict, *names: str) -> np.ndarray | None:
    """(V, len(names)) float64 of PLY vertex properties as trimesh read them, or None if one
    is missing."""
    fields = vertex.dtype.names if isinstance(vertex, np.ndarray) else tuple(vertex)
    if not fields or not set(names) <= set(fields):
        return None
    return np.stack([np.asarray(vertex[k], dtype=np.float64).reshape(-1) for k in names],
                    axis=1)


def _ply_colors(vertex: np.ndarray | dict) -> np.ndarray | None:
    """Linear RGB (V, 3) float32 from uchar PLY vertex colours, or None."""
    rgb = _ply_columns(vertex, "red", "green", "blue")
    if rgb is None or not ((rgb >= 0) & (rgb <= 255)).all():
        return None
    return srgb_to_linear(rgb.astype(np.uint8))


def _ply_lists(data: np.ndarray | dict | None) -> tuple[np.ndarray, np.ndarray] | None:
    """The vertex-index lists of a PLY ``face`` or ``tristrips`` element as trimesh read it
    (a structured array of fixed-length lists, or a dict of per-property arrays): all
    indices (C,) int64 and each list's length (F,), or None."""
    if isinstance(data, dict):
        column = next((data[n] for n in PLY_INDEX_NAMES if n in data), None)
        if column is None:
            return None
        if column.dtype != object:  # lists of one length: a 2-D array
            return _equal_lists(np.asarray(column).reshape(len(column), -1))
        rows = [np.asarray(row).reshape(-1) for row in column]
    elif isinstance(data, np.ndarray) and data.dtype.names:
        name = next((n for n in PLY_INDEX_NAMES if n in data.dtype.names), data.dtype.names[0])
        field = data[name]
        if not (field.dtype.names and "f1" in field.dtype.names):
            return None
        return _equal_lists(field["f1"].reshape(len(field), -1))
    else:
        return None
    sizes = np.array([len(r) for r in rows], dtype=np.int64)
    corners = _indices(np.concatenate(rows)) if rows else np.zeros(0, dtype=np.int64)
    return corners, sizes


def _equal_lists(rows: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """All indices (F k,) int64 and the lengths (F,) of the lists ``rows`` (F, k)."""
    return (_indices(rows.reshape(-1)), np.full(len(rows), rows.shape[1], dtype=np.int64))


def _indices(values: np.ndarray) -> np.ndarray:
    """Vertex indices (N,) int64 from PLY list values (N,) of any numeric type; -1 (out of
    range, refused by ``load_mesh``) where a float is not finite or beyond int64, instead
    of NumPy's platform-dependent cast of those, with its RuntimeWarning."""
    if values.dtype.kind != "f":
        return values.astype(np.int64)
    ok = np.isfinite(values) & (np.abs(values) < 2.0**63)
    return np.where(ok, values, -1).astype(np.int64)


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

