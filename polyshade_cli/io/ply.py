"""PLY specifics: a fast reader for the common ASCII layout, and the completion of what
trimesh reads of the others.

``read_ply`` is the first reader of every PLY file. ``read_simple_ascii_ply`` reads
triangle-only ASCII PLY files with a few array operations (trimesh parses them line by line,
0.5 s for bunny.ply); ``read_mixed_binary_ply`` reads binary files whose face or tristrips
lists are not all of one length (trimesh assumes one). Before trimesh reads the other ASCII
files, ``check_ascii_rows`` refuses rows that contradict the header (trimesh reads the values
as one stream, so a wrong list count shifts every later value) and values not of their
declared type; element counts and values must be ASCII numbers (Python's ``int`` and
``float`` also take ``١`` and ``1_0``). For the files trimesh reads,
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
from polyshade_cli.io.polygons import polygon_of_triangles, triangulate_polygons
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


def read_ply(path: Path) -> MeshData | None:
    """Read what this module reads of a PLY file itself, and refuse what trimesh would
    misread.

    Parameters
    ----------
    path : Path
        A PLY file.

    Returns
    -------
    MeshData or None
        The mesh of a file in the simple ASCII layout (``read_simple_ascii_ply``) or of a
        binary file whose face or tristrips lists are of mixed lengths
        (``read_mixed_binary_ply``); None for the others, which trimesh then reads.

    Raises
    ------
    InputError
        An element count or value that is not an ASCII number, an ASCII row whose values
        contradict the header (``check_ascii_rows``), a value not of its declared type, or
        fractional indices in a float index list.
    """
    try:
        raw = path.read_bytes()
    except OSError:
        return None
    header = _checked_header(path, raw)
    if header is None:
        return None
    if header.format != "ascii":
        return read_mixed_binary_ply(path, raw, header)
    mesh = _read_simple(path, raw)
    if mesh is None:
        check_ascii_rows(path, raw[header.body:], header)
    return mesh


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
    return _read_simple(path, raw)


def _read_simple(path: Path, raw: bytes) -> MeshData | None:
    """``read_simple_ascii_ply`` of the file ``path`` holding ``raw``."""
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
    for column, (declared, name) in zip(values.T, layout.properties, strict=True):
        _as_declared(path, column, declared, f"vertex {name}")  # the ignored ones too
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


# --- every PLY: the header's counts, ASCII rows and binary lists ---------------------------


class _Element(NamedTuple):
    """One element of a PLY header.

    Attributes
    ----------
    name : str
    count : int
    properties : list of list of str
        The words after ``property``: ``[type, name]`` or ``["list", count_type,
        index_type, name]``.
    """

    name: str
    count: int
    properties: list[list[str]]


class _Header(NamedTuple):
    """A PLY header: its format (``ascii``, ``binary_little_endian``...), the offset of the
    data, the line number of the first data line and the elements."""

    format: str
    body: int
    first_line: int
    elements: list[_Element]


def _checked_header(path: Path, raw: bytes) -> _Header | None:
    """The header of the PLY file ``raw``, or None if it is not one this module reads
    (trimesh then reports it).

    Raises
    ------
    InputError
        An element count is written with other than ASCII digits (``١``, ``1_0``).
    """
    end = raw.find(b"end_header")
    start = raw.find(b"\n", end)
    if not raw.startswith(b"ply") or end < 0 or start < 0:
        return None
    text = raw[:end].decode("utf-8", errors="replace")
    elements: list[_Element] = []
    fmt = ""
    for line in text.split("\n")[1:]:
        words = line.split()
        if words[:1] == ["format"] and len(words) == 3:
            fmt = words[1]
        elif words[:1] == ["element"] and len(words) == 3:
            elements.append(_Element(words[1], _element_count(path, words), []))
        elif words[:1] == ["property"] and elements:
            elements[-1].properties.append(words[1:])
    if any(e.count < 0 for e in elements):
        return None
    return _Header(fmt, start + 1, text.count("\n") + 2, elements)


def _element_count(path: Path, words: list[str]) -> int:
    """The count of an ``element`` line's ``words`` (-1 if not a number at all)."""
    if not words[2].isascii() or "_" in words[2]:
        raise InputError(f"{path}: header: element '{words[1]}' count '{words[2]}' is not "
                         "an ASCII number")
    return int(words[2]) if words[2].isdigit() and len(words[2]) <= 18 else -1


def _property_kinds(props: list[list[str]]) -> list[tuple[str, ...]] | None:
    """``props`` as ``(type, name)`` scalars and ``(count_type, index_type, name)`` lists,
    or None if a type is unknown."""
    kinds: list[tuple[str, ...]] = []
    for p in props:
        if len(p) == 2 and p[0] in PLY_DTYPES:
            kinds.append((p[0], p[1]))
        elif len(p) == 4 and p[0] == "list" and p[1] in PLY_DTYPES and p[2] in PLY_DTYPES:
            kinds.append((p[1], p[2], p[3]))
        else:
            return None
    return kinds


def _value_name(element: str, name: str) -> str:
    """How messages name the values of property ``name`` of ``element``."""
    return "face index" if element == "face" and name in PLY_INDEX_NAMES else f"{element} {name}"


# --- ASCII rows, as the spec has them: one element per line -------------------------------


def check_ascii_rows(path: Path, body: bytes, header: _Header) -> None:
    """Refuse ASCII PLY data whose rows contradict the header (a list count that is not the
    number of values after it, extra or missing values on a row), numbers that are not ASCII,
    or values that are not of their declared type (as ``_as_declared`` refuses them).

    Parameters
    ----------
    path : Path
        The file, for the messages.
    body : bytes
        The data after ``end_header``.
    header : _Header
        Its header.

    Raises
    ------
    InputError
        One of these problems, naming the line, or fewer rows than the header declares (a
        cut-off last row not counted), as ``check_ply_elements`` words it.
    """
    lines = body.rstrip().split(b"\n")
    checks = _fast_columns(lines, header)
    if checks is None:
        checks = _walked_columns(path, lines, header)
    if checks is None:
        return
    checks.sort(key=lambda check: check[0] != "face")  # as _simple_mesh checks them
    for name, kinds, columns in checks:
        for kind, column in zip(kinds, columns, strict=True):
            _check_column(path, name, kind, column)


_Columns = list[tuple[str, list[tuple[str, ...]], list]]  # (element, kinds, values by property)


def _walked_columns(path: Path, lines: list[bytes], header: _Header) -> _Columns | None:
    """The values of every property of every element of the data ``lines``, read row by
    row (None if a type is unknown: trimesh's business); an InputError naming the first
    row that contradicts the header, or for fewer rows than it declares."""
    row = 0
    checks = []
    for element in header.elements:
        kinds = _property_kinds(element.properties)
        if kinds is None:
            return None
        columns: list[list[str]] = [[] for _ in kinds]
        taken = 0
        while taken < element.count and row < len(lines):
            tokens = lines[row].split()
            row += 1
            if not tokens:
                continue
            line = header.first_line + row - 1
            wanted = _split_row(path, line, element.name, taken, tokens, kinds, columns)
            if wanted > len(tokens) and row == len(lines):
                break  # the file ends in this row
            if wanted != len(tokens):
                raise InputError(f"{path}: line {line}: {element.name} {taken} has "
                                 f"{len(tokens)} values, its properties and list counts "
                                 f"make {wanted}")
            taken += 1
        if taken < element.count:
            raise InputError(_truncated(path, element.name, element.count, taken))
        checks.append((element.name, kinds, columns))
    return checks


def _fast_columns(lines: list[bytes], header: _Header) -> _Columns | None:
    """``_walked_columns`` with array operations, for data with nothing to report: None
    at the first sign of a problem (or for an element of several lists), for the walk to
    find and word it."""
    row = 0
    checks = []
    for element in header.elements:
        kinds = _property_kinds(element.properties)
        rows = lines[row:row + element.count]
        row += element.count
        if kinds is None or len(rows) < element.count or sum(len(k) == 3 for k in kinds) > 1:
            return None
        columns = _element_columns(rows, kinds) if rows else [np.zeros(0)] * len(kinds)
        if columns is None:
            return None
        checks.append((element.name, kinds, columns))
    return checks


def _element_columns(rows: list[bytes], kinds: list[tuple[str, ...]]
                     ) -> list[np.ndarray] | None:
    """The values of each property (as ``kinds``, at most one list) of the element ``rows``
    (N,), or None unless every row holds exactly its values, as ASCII numbers."""
    text = b"\n".join(rows) + b"\n"
    if not text.isascii() or b"_" in text:
        return None
    try:
        values = np.array(text.split(), dtype=np.float64)
    except ValueError:
        return None
    per_row = _tokens_per_row(text, len(rows))
    first = np.cumsum(per_row) - per_row
    at = next((i for i, k in enumerate(kinds) if len(k) == 3), None)
    if (per_row == 0).any() or (at is not None and (per_row <= at).any()):
        return None
    counts = np.zeros(len(rows)) if at is None else values[first + at]
    info = np.iinfo(PLY_DTYPES[kinds[at][0]]) if at is not None else None
    if (at is not None and not ((counts >= 0) & (counts <= info.max)
                                & (counts == np.floor(counts))).all()):
        return None
    counts = counts.astype(np.int64)
    if (per_row != len(kinds) + counts).any():
        return None
    columns = []
    for k in range(len(kinds)):
        if k == at:
            columns.append(values[np.repeat(first + at + 1 - np.cumsum(counts) + counts,
                                            counts) + np.arange(counts.sum())])
        else:
            columns.append(values[first + k + (counts if at is not None and k > at else 0)])
    return columns


def _tokens_per_row(text: bytes, n: int) -> np.ndarray:
    """The number of words (n,) on each of the ``n`` lines of ``text`` (ending in a
    newline)."""
    data = np.frombuffer(text, dtype=np.uint8)
    space = np.isin(data, np.frombuffer(b" \t\r\n\v\f", dtype=np.uint8))
    starts = np.flatnonzero(~space & np.concatenate([[True], space[:-1]]))
    newlines = np.flatnonzero(data == ord("\n"))
    return np.bincount(np.searchsorted(newlines, starts), minlength=n)[:n]


def _split_row(path: Path, line: int, element: str, index: int, tokens: list[bytes],
               kinds: list[tuple[str, ...]], columns: list[list[str]]) -> int:
    """Append the values of one row ``tokens`` to the property ``columns``: the number of
    values the properties ``kinds`` and the row's list counts make (an InputError for a word
    that is not ASCII or a list count that is not a count)."""
    for word in tokens:
        if not word.isascii() or b"_" in word:
            raise InputError(f"{path}: line {line}: '{word.decode(errors='replace')}' is not "
                             "an ASCII number")
    at = 0
    for kind, column in zip(kinds, columns, strict=True):
        if len(kind) == 2:
            column.extend(t.decode() for t in tokens[at:at + 1])
            at += 1
            continue
        if at >= len(tokens):
            return at + 1
        count = _list_count(path, line, element, index, tokens[at], kind)
        column.extend(t.decode() for t in tokens[at + 1:at + 1 + count])
        at += 1 + count
    return at


def _list_count(path: Path, line: int, element: str, index: int, token: bytes,
                kind: tuple[str, ...]) -> int:
    """The list count ``token`` of a row, which must be a whole number of the list's count
    type ``kind[0]``."""
    try:
        value = float(token)
    except ValueError:
        value = np.nan
    info = np.iinfo(PLY_DTYPES[kind[0]]) if np.dtype(PLY_DTYPES[kind[0]]).kind in "iu" else None
    if not (np.isfinite(value) and value == int(value) and value >= 0
            and (info is None or value <= info.max)):
        raise InputError(f"{path}: line {line}: {element} {index}: list count "
                         f"{token.decode()} is not a {kind[0]} count")
    return int(value)


def _check_column(path: Path, element: str, kind: tuple[str, ...], column: list[str]) -> None:
    """``_as_declared`` on the values ``column`` of one property (numbers trimesh does not
    read are left to trimesh's message)."""
    try:
        values = np.array(column, dtype=np.float64)
    except ValueError:
        return
    _as_declared(path, values, kind[-2], _value_name(element, kind[-1]))


# --- binary lists of mixed lengths (trimesh reads only lists of one length) ----------------


class _Lists(NamedTuple):
    """A binary element of scalars and at most one list, its rows located.

    Attributes
    ----------
    scalars : np.ndarray or None
        (N,) structured array of the scalar properties before the list (all of them if
        there is no list), or None when there is a list.
    blocks : list of np.ndarray
        The lists' values, row after row, in blocks (views into the file's bytes, of its
        index type; ``corners`` joins them).
    sizes : (N,) int64
        Each row's list length.
    end : int
        Offset after the element.
    """

    scalars: np.ndarray | None
    blocks: list[np.ndarray]
    sizes: np.ndarray
    end: int

    def corners(self, dtype: type) -> np.ndarray:
        """All the lists' values (C,) as ``dtype``."""
        if not self.blocks:
            return np.zeros(0, dtype)
        return np.concatenate([b.reshape(-1) for b in self.blocks]).astype(dtype)


def read_mixed_binary_ply(path: Path, raw: bytes, header: _Header) -> MeshData | None:
    """Read a binary PLY whose ``face`` or ``tristrips`` lists are not all of one length.

    Parameters
    ----------
    path : Path
        The file.
    raw : bytes
        Its contents.
    header : _Header
        Its header (binary).

    Returns
    -------
    MeshData or None
        None for files trimesh reads (lists of one length) or that this function does not
        (truncated data, several lists in an element, no x, y, z): trimesh then reads them
        or reports why not.

    Raises
    ------
    InputError
        A float index list holds values that are not whole numbers.
    """
    order = {"binary_little_endian": "<", "binary_big_endian": ">"}.get(header.format)
    if order is None:
        return None
    found: dict[str, _Lists] = {}
    at = header.body
    for element in header.elements:
        lists = _binary_element(raw, at, element, order)
        if lists is None:
            return None
        found[element.name], at = lists, lists.end
        if {"vertex", "face"} <= set(found) or {"vertex", "tristrips"} <= set(found):
            break
    name = "face" if "face" in found else "tristrips"
    if "vertex" not in found or name not in found or found["vertex"].scalars is None:
        return None
    faces = found[name]
    if any(b.dtype.kind == "f" for b in faces.blocks):
        _as_declared(path, faces.corners(np.float64), "int",
                     _value_name(name, "vertex_indices"))
    if len(faces.sizes) == 0 or (faces.sizes == faces.sizes[0]).all():
        return None
    return _mixed_mesh(path, found["vertex"].scalars, name, faces)


def _mixed_mesh(path: Path, vertex: np.ndarray, name: str, lists: _Lists) -> MeshData | None:
    """The mesh of the ``vertex`` rows (V,) structured and the ``face`` or ``tristrips``
    lists (polygons triangulated by ``polygons.triangulate_polygons``, strips decoded)."""
    vertices = _ply_columns(vertex, "x", "y", "z")
    if vertices is None:
        return None
    corners, sizes = lists.corners(np.int64), lists.sizes
    polygons = None
    if name == "tristrips":
        rows = np.split(corners, np.cumsum(sizes)[:-1])
        faces = strip_triangles(np.concatenate([np.append(r, -1) for r in rows]))
    elif (sizes < 3).any():
        return None  # trimesh refuses them
    elif len(corners) and not 0 <= corners.min() <= corners.max() < len(vertices):
        faces = _fans(corners, sizes)  # load_mesh reports the bad indices
    else:
        faces = triangulate_polygons(vertices, corners, sizes)
        polygons = polygon_of_triangles(sizes)
    return MeshData(path=path, vertices=vertices, faces=faces,
                    normals=_ply_columns(vertex, "nx", "ny", "nz"), colors=_ply_colors(vertex),
                    polygons=polygons)


def _fans(corners: np.ndarray, sizes: np.ndarray) -> np.ndarray:
    """Fan triangles (T, 3) int64 of the polygons ``sizes`` (P,) >= 3 of ``corners`` (C,)."""
    first = np.repeat(np.cumsum(sizes) - sizes, sizes - 2)
    step = np.arange(len(first)) - np.repeat(np.cumsum(sizes - 2) - (sizes - 2), sizes - 2)
    return np.stack([corners[first], corners[first + step + 1], corners[first + step + 2]],
                    axis=1)


def _binary_element(raw: bytes, at: int, element: _Element, order: str) -> _Lists | None:
    """The rows of the binary ``element`` starting at offset ``at`` (byte ``order`` ``<``
    or ``>``), or None if truncated or not of scalars and at most one list with an integer
    count."""
    kinds = _property_kinds(element.properties)
    if (kinds is None or sum(len(k) == 3 for k in kinds) > 1
            or len({k[-1] for k in kinds}) < len(kinds)
            or any(len(k) == 3 and np.dtype(PLY_DTYPES[k[0]]).kind not in "iu" for k in kinds)):
        return None  # several lists, names twice or counts not integers: trimesh's business
    split = next((i for i, k in enumerate(kinds) if len(k) == 3), len(kinds))
    before = np.dtype([(k[1], order + np.dtype(PLY_DTYPES[k[0]]).str[1:]) for k in kinds[:split]])
    if split == len(kinds):
        if at + before.itemsize * element.count > len(raw):
            return None
        scalars = np.frombuffer(raw, before, element.count, at)
        return _Lists(scalars, [], np.zeros(element.count, np.int64),
                      at + before.itemsize * element.count)
    after = sum(np.dtype(PLY_DTYPES[k[0]]).itemsize for k in kinds[split + 1:])
    count = np.dtype(PLY_DTYPES[kinds[split][0]]).newbyteorder(order)
    index = np.dtype(PLY_DTYPES[kinds[split][1]]).newbyteorder(order)
    rows = _list_rows(raw, at, element.count, (before.itemsize, count, index, after))
    if rows is None:
        return None
    return _Lists(None, *rows)


def _list_rows(raw: bytes, at: int, n: int, layout: tuple[int, np.dtype, np.dtype, int]
               ) -> tuple[list[np.ndarray], np.ndarray, int] | None:
    """The lists of ``n`` rows from offset ``at``, each ``layout`` = (bytes before the count,
    count type, index type, bytes after the list): their values in blocks (views of the
    index type: (R, k) runs and (k,) single rows), the lengths (N,) and the end offset; None
    if the data is shorter.

    Runs of rows of one length are read as strided views (all their counts compared at
    once); after a short run, the next rows are walked one by one.
    """
    runs: list[np.ndarray] = []
    sizes: list[np.ndarray] = []
    done, window = 0, n  # a file of one list length: one comparison
    while done < n:
        run = _uniform_run(raw, at, min(n - done, window), layout)
        if run is None:
            return None
        values, stride = run
        if len(values) < 16:
            walked = _walk_rows(raw, at, min(n - done, 16), layout)
            if walked is None:
                return None
            values_list, at = walked
            runs.extend(values_list)
            sizes.append(np.array([len(v) for v in values_list], dtype=np.int64))
            done += len(values_list)
            continue
        window = window * 2 if len(values) == window else 4096
        runs.append(values)
        sizes.append(np.full(len(values), values.shape[1], dtype=np.int64))
        at += stride * len(values)
        done += len(values)
    return runs, (np.concatenate(sizes) if sizes else np.zeros(0, np.int64)), at


def _uniform_run(raw: bytes, at: int, n: int, layout: tuple[int, np.dtype, np.dtype, int]
                 ) -> tuple[np.ndarray, int] | None:
    """The leading rows (R, k) from offset ``at`` (at most ``n``) whose list length is the
    first row's, k, and their stride; None if not even that row fits."""
    pre, count, index, post = layout
    if at + pre + count.itemsize > len(raw):
        return None
    k = int(np.frombuffer(raw, count, 1, at + pre)[0])
    stride = pre + count.itemsize + k * index.itemsize + post
    fit = min(n, (len(raw) - at) // stride)
    if k < 0 or fit < 1:
        return None
    counts = np.ndarray((fit,), count, raw, at + pre, (stride,))
    differ = np.flatnonzero(counts != k)
    rows = int(differ[0]) if len(differ) else fit
    values = np.ndarray((rows, k), index, raw, at + pre + count.itemsize,
                        (stride, index.itemsize))
    return values, stride


def _walk_rows(raw: bytes, at: int, n: int, layout: tuple[int, np.dtype, np.dtype, int]
               ) -> tuple[list[np.ndarray], int] | None:
    """``n`` rows from offset ``at`` one by one: their lists and the offset after them."""
    pre, count, index, post = layout
    values = []
    for _ in range(n):
        if at + pre + count.itemsize > len(raw):
            return None
        k = int(np.frombuffer(raw, count, 1, at + pre)[0])
        start = at + pre + count.itemsize
        at = start + k * index.itemsize + post
        if k < 0 or at > len(raw):
            return None
        values.append(np.frombuffer(raw, index, k, start))
    return values, at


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
            raise InputError(_truncated(path, name, declared, read))


def _truncated(path: Path, name: str, declared: int, read: int) -> str:
    """The message for a PLY element ``name`` with ``read`` of its ``declared`` rows."""
    noun = {"vertex": "vertices", "face": "faces"}.get(name, f"'{name}' elements")
    return f"{path}: header declares {declared} {noun}, file has {read}"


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
    return replace(data, faces=triangulate_polygons(data.vertices, corners, sizes),
                   polygons=polygon_of_triangles(sizes))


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

