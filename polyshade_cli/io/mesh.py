"""Read a mesh file into plain arrays (the ``load`` stage).

OBJ (and MTL) is read by ``objfile``; PLY, STL and OFF by trimesh, except the common
triangle-only ASCII PLY layout, which its line-by-line parser reads slowly
(``_read_simple_ascii_ply`` reads those values with a few array operations). PLY polygons
are triangulated again from trimesh's raw lists by ``polygons`` (trimesh fans them; OFF
polygons stay fanned) and PLY triangle strips are decoded. The result is a ``MeshData``:
triangles, the file's own vertex normals and its vertex colours in linear RGB. Every
problem with the file is reported as an ``InputError`` with one line naming the file.

Only attributes the file stores are kept: trimesh is never asked to compute normals (its
normal code needs scipy, which polyshade does not depend on).
"""

from __future__ import annotations

import stat
import warnings
from dataclasses import dataclass, replace
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from polyshade_cli.errors import InputError
from polyshade_cli.scene.model import MAX_COORDINATE

if TYPE_CHECKING:
    import trimesh

SUPPORTED_MESH_SUFFIXES = (".obj", ".ply", ".stl", ".off")


@dataclass(frozen=True)
class MeshData:
    """A triangle mesh as read from a file, in object space.

    Attributes
    ----------
    path : Path
        The file it was read from.
    vertices : (V, 3) float64
        Positions.
    faces : (F, 3) int64
        Indices into ``vertices``, counter-clockwise (right-hand rule) when seen from outside.
    normals : (V, 3) float64 or None
        Per-vertex normals stored in the file (OBJ ``vn``, PLY ``nx ny nz``), as stored (not
        renormalised; rows of vertices the file gave no normal are zero). None if the file
        has none.
    colors : (V, 3) float32 or None
        Linear RGB in [0, 1], decoded from the file's 8-bit sRGB vertex colours (PLY
        ``red green blue``; alpha is ignored) or an OBJ's material colours (MTL ``Kd``).
        None if absent.
    warnings : tuple of str
        Problems that did not stop the reading (a missing material library, dropped faces),
        one line each naming the file.
    """

    path: Path
    vertices: np.ndarray
    faces: np.ndarray
    normals: np.ndarray | None
    colors: np.ndarray | None
    warnings: tuple[str, ...] = ()


def load_mesh(path: Path, drop_invalid: bool = False) -> MeshData:
    """Read a mesh file.

    Parameters
    ----------
    path : Path
        A regular file with one of ``SUPPORTED_MESH_SUFFIXES`` (case-insensitive).
    drop_invalid : bool
        Drop the faces that use vertices with non-finite or huge coordinates, or out-of-range
        indices, with a warning (``MeshData.warnings``), instead of refusing the file.

    Returns
    -------
    MeshData

    Raises
    ------
    InputError
        The file is missing or not a regular file, the format is unsupported or unreadable,
        the PLY data is shorter than its header, or the mesh has no faces, non-finite
        coordinates or out-of-range face indices.
    """
    _check_regular_file(path)
    suffix = path.suffix.lower()
    if suffix not in SUPPORTED_MESH_SUFFIXES:
        raise InputError(
            f"{path}: unsupported mesh format '{path.suffix}' "
            f"(supported: {', '.join(SUPPORTED_MESH_SUFFIXES)})"
        )
    data = _read_simple_ascii_ply(path) if suffix == ".ply" else None
    if suffix == ".obj":
        data = _read_obj(path)
    elif data is None:
        meshes, ply_elements = _read_trimeshes(path, suffix[1:])
        if ply_elements is not None:
            _check_ply_elements(path, ply_elements)
        data = _concatenate(path, meshes)
        if ply_elements is not None:
            data = _ply_faces(data, ply_elements)
    if suffix == ".stl":
        data = _weld_stl(data)
    if drop_invalid:
        data = _drop_invalid(data)
    _validate(data)
    return data


def _check_regular_file(path: Path) -> None:
    """Refuse anything but an existing regular file (a FIFO would block ``open``)."""
    try:
        info = path.stat()
    except FileNotFoundError:
        raise InputError(f"{path}: no such file") from None
    except OSError as exc:
        raise InputError(f"{path}: cannot access: {exc.strerror}") from None
    if stat.S_ISDIR(info.st_mode):
        raise InputError(f"{path}: is a directory")
    if not stat.S_ISREG(info.st_mode):
        raise InputError(f"{path}: not a regular file")
    if info.st_size == 0:
        raise InputError(f"{path}: empty file")


def _read_obj(path: Path) -> MeshData:
    """An OBJ file through ``objfile.read_obj``."""
    from polyshade_cli.io.obj import read_obj

    try:
        raw = path.read_bytes()
    except OSError as exc:
        raise InputError(f"{path}: cannot open: {exc.strerror}") from None
    arrays, warnings = read_obj(path, raw)
    return MeshData(path=path, **arrays, warnings=tuple(warnings))


def _read_trimeshes(path: Path, file_type: str) -> tuple[list[trimesh.Trimesh], dict | None]:
    """Parse the file with trimesh.

    Returns
    -------
    meshes : list of trimesh.Trimesh
        One per part; empty if the file has no faces.
    ply_elements : dict or None
        trimesh's raw PLY structure ``{name: {"length": n, "data": ...}}`` (None for other
        formats), where ``data`` is a structured array (binary) or a dict of per-property
        arrays (ASCII).
    """
    import trimesh  # imported here so that importing this module stays cheap

    # An open file rather than the path: then trimesh has no resolver and does not go
    # looking for MTL files and textures.
    try:
        with path.open("rb") as file:
            scene = trimesh.load_scene(file, file_type=file_type, process=False)
    except OSError as exc:
        raise InputError(f"{path}: cannot open: {exc.strerror}") from None
    except Exception as exc:  # trimesh's parsers raise anything from ValueError to IndexError
        raise InputError(f"{path}: cannot read mesh: {_one_line(exc)}") from None

    # The parts of a scene loaded from these formats all sit at the identity transform.
    geometries = list(scene.geometry.values())
    meshes = [g for g in geometries if isinstance(g, trimesh.Trimesh)]
    ply_elements = next(
        (g.metadata["_ply_raw"] for g in geometries if "_ply_raw" in g.metadata),
        scene.metadata.get("_ply_raw"),  # where trimesh puts it when the PLY is empty
    )
    return meshes, ply_elements


PLY_DTYPES = {"char": np.int8, "uchar": np.uint8, "short": np.int16, "ushort": np.uint16,
              "int": np.int32, "uint": np.uint32, "float": np.float32, "double": np.float64,
              "int8": np.int8, "uint8": np.uint8, "int16": np.int16, "uint16": np.uint16,
              "int32": np.int32, "uint32": np.uint32, "float32": np.float32,
              "float64": np.float64}


PLY_TEXTURE_NAMES = {"s", "t", "u", "v", "texture_u", "texture_v"}
PLY_COLOR_NAMES = {"red", "green", "blue", "alpha"}


def _read_simple_ascii_ply(path: Path) -> MeshData | None:
    """The common ASCII PLY layout, read with a few array operations: a ``vertex`` element of
    scalar properties (x, y, z; optionally nx, ny, nz and uchar red, green, blue, alpha;
    others are ignored, as trimesh ignores them) and a ``face`` element of one list property,
    every face a triangle, nothing else.

    trimesh parses ASCII PLY line by line (0.5 s for bunny.ply); this reads the same values in
    a fraction of that. Returns None for any other file (texture coordinates, incomplete
    colours, other elements or face properties, irregular, truncated or unusual data): trimesh
    then reads it and its errors are reported.
    """
    try:
        raw = path.read_bytes()
    except OSError:
        return None
    end = raw.find(b"end_header")
    if not raw.startswith(b"ply") or end < 0:
        return None
    start = raw.find(b"\n", end)
    header = raw[:end].decode("ascii", errors="replace").split("\n")
    elements: list[tuple[str, int, list[list[str]]]] = []
    ascii_format = False
    for line in header[1:]:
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
    if not ascii_format or start < 0 or [e[0] for e in elements] != ["vertex", "face"]:
        return None
    (_, n_vertices, vertex_props), (_, n_faces, face_props) = elements
    if (not all(len(p) == 2 and p[0] in PLY_DTYPES for p in vertex_props)
            or len(face_props) != 1 or len(face_props[0]) != 4 or face_props[0][0] != "list"
            or face_props[0][1] not in PLY_DTYPES or face_props[0][2] not in PLY_DTYPES
            or face_props[0][3] not in ("vertex_indices", "vertex_index")):
        return None
    names = [p[1] for p in vertex_props]
    colored = PLY_COLOR_NAMES & set(names)
    if (not {"x", "y", "z"} <= set(names) or PLY_TEXTURE_NAMES & set(names)
            or len(set(names)) != len(names)
            or (colored and (not {"red", "green", "blue"} <= colored or any(
                vertex_props[names.index(k)][0] not in ("uchar", "uint8") for k in colored)))):
        return None
    body = raw[start + 1:]
    if b"_" in body or b"#" in body or not n_vertices or not n_faces:
        return None  # 1_0, comments and empty elements: trimesh's business
    try:
        lines = body.decode("ascii").split("\n")
        rows = n_vertices + n_faces
        if len(lines) < rows or any(line.strip() for line in lines[rows:]):
            return None
        values = read_rows(lines[:n_vertices], np.float64)
        corners = read_rows(lines[n_vertices:rows], np.int64)
    except UnicodeDecodeError:
        return None
    if values is None or corners is None:
        return None
    if (values.shape != (n_vertices, len(names)) or corners.shape != (n_faces, 4)
            or (corners[:, 0] != 3).any()):
        return None
    faces = _as_declared(path, corners[:, 1:], face_props[0][2], "face index").astype(np.int64)

    def columns(*keys: str) -> np.ndarray | None:
        if not set(keys) <= set(names):
            return None
        return np.stack([_as_declared(path, values[:, names.index(k)],
                                      vertex_props[names.index(k)][0], f"vertex {k}"
                                      ).astype(np.float64) for k in keys], axis=1)

    colors = columns("red", "green", "blue")
    if colors is not None:
        colors = _srgb_to_linear(colors.astype(np.uint8))
    return MeshData(path=path, vertices=columns("x", "y", "z"), faces=faces,
                    normals=columns("nx", "ny", "nz"), colors=colors)


def read_rows(lines: list[str], dtype: type, **options) -> np.ndarray | None:
    """Rows of numbers (N, k) from text ``lines`` (N,) by NumPy's C parser (``np.loadtxt``
    with ``options``), or None if they are not numbers, not all of one length or empty."""
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # "input contained no data" is a UserWarning
        try:
            return np.loadtxt(lines, dtype=dtype, ndmin=2, **options)
        except (ValueError, OverflowError, UserWarning):
            return None


def _as_declared(path: Path, values: np.ndarray, declared: str, what: str) -> np.ndarray:
    """``values`` cast to their declared PLY type, as a binary file would hold them: floats
    rounded to float32 (overflowing to inf, refused later) and integers that must be whole
    and within the type's range."""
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


def _one_line(exc: Exception) -> str:
    """A one-line description of an exception raised by a parser."""
    if isinstance(exc, ImportError):  # trimesh guessing the text encoding of binary data
        return "neither valid binary data nor text"
    text = " ".join(str(exc).split())
    return text or type(exc).__name__


def _check_ply_elements(path: Path, elements: dict) -> None:
    """Compare the element counts in a PLY header with the rows read, and refuse face
    layouts trimesh ignores.

    trimesh stops silently at the end of a truncated ASCII PLY (binary ones it rejects).
    """
    for name, element in elements.items():
        declared = element.get("length", 0)
        read = _complete_rows(element.get("data"))
        if read < declared:
            noun = {"vertex": "vertices", "face": "faces"}.get(name, f"'{name}' elements")
            raise InputError(f"{path}: header declares {declared} {noun}, file has {read}")


def _ply_faces(data: MeshData, elements: dict) -> MeshData:
    """The mesh with its PLY polygons triangulated by ``polygons.triangulate_polygons``
    (trimesh fans them, which is wrong for concave ones), or, for a PLY without a ``face``
    element, its ``tristrips`` decoded (trimesh ignores them)."""
    from polyshade_cli.io.polygons import triangulate_polygons

    if "face" not in elements:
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
    lists = _ply_lists(elements["face"].get("data"))
    if lists is None or (lists[1] == 3).all():
        return data
    corners, sizes = lists
    if len(corners) and not 0 <= corners.min() <= corners.max() < len(data.vertices):
        return data  # _validate reports the bad indices
    if (sizes < 3).any():
        return data
    return replace(data, faces=triangulate_polygons(data.vertices, corners, sizes))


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
    return _srgb_to_linear(rgb.astype(np.uint8))


def _ply_lists(data: np.ndarray | dict | None) -> tuple[np.ndarray, np.ndarray] | None:
    """The vertex-index lists of a PLY ``face`` or ``tristrips`` element as trimesh read it
    (a structured array of fixed-length lists, or a dict of per-property arrays): all
    indices (C,) int64 and each list's length (F,), or None."""
    names = ("vertex_indices", "vertex_index")
    if isinstance(data, dict):
        column = next((data[n] for n in names if n in data), None)
        if column is None:
            return None
        if column.dtype != object:  # lists of one length: a 2-D array
            column = np.asarray(column).reshape(len(column), -1)
            return (column.reshape(-1).astype(np.int64),
                    np.full(len(column), column.shape[1], dtype=np.int64))
        rows = [np.asarray(row).reshape(-1) for row in column]
    elif isinstance(data, np.ndarray) and data.dtype.names:
        name = next((n for n in names if n in data.dtype.names), data.dtype.names[0])
        field = data[name]
        if not (field.dtype.names and "f1" in field.dtype.names):
            return None
        rows = field["f1"].reshape(len(field), -1)
        return (rows.reshape(-1).astype(np.int64),
                np.full(len(rows), rows.shape[1], dtype=np.int64))
    else:
        return None
    sizes = np.array([len(r) for r in rows], dtype=np.int64)
    corners = np.concatenate(rows).astype(np.int64) if rows else np.zeros(0, dtype=np.int64)
    return corners, sizes


def strip_triangles(strips: np.ndarray) -> np.ndarray:
    """Triangles (T, 3) int64 of triangle strips: vertex indices (N,) with -1 between strips.
    Triangle i of a strip is (s[i], s[i+1], s[i+2]), its first two corners swapped when i is
    odd to keep the winding; triangles repeating an index (the strips' stitches) are
    dropped."""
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


def _concatenate(path: Path, meshes: list[trimesh.Trimesh]) -> MeshData:
    """Join the parts into one ``MeshData``, keeping only attributes every part has
    (normals: any part, zero rows for the others)."""
    vertices = [np.asarray(m.vertices, dtype=np.float64) for m in meshes]
    offsets = np.cumsum([0] + [len(v) for v in vertices])[:-1]
    faces = [np.asarray(m.faces, dtype=np.int64).reshape(-1, 3) + o
             for m, o in zip(meshes, offsets, strict=True)]
    normals = [_file_normals(m) for m in meshes]
    colors = [_vertex_colors(m) for m in meshes]

    def stack(parts: list[np.ndarray], width: int, dtype: type) -> np.ndarray:
        return np.concatenate(parts) if parts else np.zeros((0, width), dtype=dtype)

    has_normals = any(n is not None for n in normals)
    has_colors = bool(meshes) and all(c is not None for c in colors)
    return MeshData(
        path=path,
        vertices=stack(vertices, 3, np.float64),
        faces=stack(faces, 3, np.int64),
        normals=stack(
            [np.zeros_like(v) if n is None else n for v, n in zip(vertices, normals, strict=True)],
            3,
            np.float64,
        )
        if has_normals
        else None,
        colors=_srgb_to_linear(np.concatenate(colors)) if has_colors else None,
    )


def _file_normals(mesh: trimesh.Trimesh) -> np.ndarray | None:
    """The normals the loader stored, or None.

    trimesh keeps loaded normals in its cache; ``mesh.vertex_normals`` would compute them
    when absent (with scipy), so the cache is read directly.
    """
    normals = mesh._cache["vertex_normals"]
    if normals is None or np.shape(normals) != np.shape(mesh.vertices):
        return None
    return np.asarray(normals, dtype=np.float64)


def _vertex_colors(mesh: trimesh.Trimesh) -> np.ndarray | None:
    """(V, 3) uint8 sRGB vertex colours stored in the file, or None."""
    if getattr(mesh.visual, "kind", None) != "vertex":
        return None
    colors = np.asarray(mesh.visual.vertex_colors)
    if colors.ndim != 2 or len(colors) != len(mesh.vertices) or colors.shape[1] < 3:
        return None
    return colors[:, :3].astype(np.uint8)


def _srgb_to_linear(srgb8: np.ndarray) -> np.ndarray:
    """Decode (..., 3) uint8 sRGB to float32 linear RGB with the sRGB transfer function."""
    c = np.arange(256, dtype=np.float64) / 255.0
    table = np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4).astype(np.float32)
    return table[srgb8]


def _weld_stl(data: MeshData) -> MeshData:
    """Merge the exactly coincident corners of an STL triangle soup into shared vertices.

    STL stores three positions per triangle and no connectivity; without welding every
    triangle would be a separate patch and smooth shading would look flat.
    """
    # + 0.0 turns -0.0 into 0.0 so that the two compare equal
    unique, inverse = np.unique(data.vertices + 0.0, axis=0, return_inverse=True)
    return MeshData(
        path=data.path,
        vertices=unique,
        faces=inverse.reshape(-1)[data.faces],
        normals=None,
        colors=None,
    )


def _drop_invalid(data: MeshData) -> MeshData:
    """The mesh without the faces that use vertices with non-finite or huge coordinates or
    that have out-of-range indices, and without the vertices no face uses any more; a warning
    says how many were dropped."""
    faces, vertex_count = data.faces, len(data.vertices)
    bad_vertex = ~np.isfinite(data.vertices).all(axis=1)
    bad_vertex |= (np.abs(np.nan_to_num(data.vertices)) > MAX_COORDINATE).any(axis=1)
    out_of_range = ((faces < 0) | (faces >= vertex_count)).any(axis=1)
    uses_bad = bad_vertex[np.clip(faces, 0, max(vertex_count - 1, 0))].any(axis=1) & ~out_of_range
    if not (out_of_range.any() or bad_vertex.any()):
        return data
    kept = faces[~(out_of_range | uses_bad)]
    if len(faces) and not len(kept):
        raise InputError(f"{data.path}: every face uses invalid vertices or indices: nothing "
                         "is left after --drop-invalid")
    used = np.unique(kept)
    lookup = np.zeros(vertex_count, dtype=np.int64)
    lookup[used] = np.arange(len(used))
    parts = []
    if uses_bad.any():
        parts.append(f"{int(uses_bad.sum())} faces using {int(bad_vertex.sum())} vertices with "
                     "non-finite or huge coordinates")
    if out_of_range.any():
        parts.append(f"{int(out_of_range.sum())} faces with out-of-range vertex indices")
    if not parts:  # only unused vertices were invalid
        parts.append(f"{int(bad_vertex.sum())} unused vertices with non-finite or huge "
                     "coordinates")
    warning = f"{data.path}: dropped {' and '.join(parts)} (--drop-invalid)"
    return replace(
        data, vertices=data.vertices[used], faces=lookup[kept],
        normals=None if data.normals is None else data.normals[used],
        colors=None if data.colors is None else data.colors[used],
        warnings=(*data.warnings, warning))


def _validate(data: MeshData) -> None:
    """Reject meshes that cannot be rendered: no faces, bad indices, non-finite or huge
    positions."""
    path, faces = data.path, data.faces
    if len(faces) == 0:
        raise InputError(f"{path}: mesh has no faces")
    vertex_count = len(data.vertices)
    bad_faces = int(np.count_nonzero(((faces < 0) | (faces >= vertex_count)).any(axis=1)))
    if bad_faces:
        raise InputError(
            f"{path}: {_count(bad_faces, 'face', 'faces')} vertex indices out of range "
            f"(the mesh has {vertex_count} vertices; --drop-invalid drops such faces)"
        )
    bad_vertices = int(np.count_nonzero(~np.isfinite(data.vertices).all(axis=1)))
    if bad_vertices:
        raise InputError(
            f"{path}: {_count(bad_vertices, 'vertex', 'vertices')} non-finite coordinates "
            "(NaN or Inf; --drop-invalid drops the faces that use them)"
        )
    huge = int(np.count_nonzero((np.abs(data.vertices) > MAX_COORDINATE).any(axis=1)))
    if huge:
        raise InputError(
            f"{path}: {_count(huge, 'vertex', 'vertices')} coordinates beyond "
            f"+-{MAX_COORDINATE:g} (--drop-invalid drops the faces that use them)"
        )


def _count(n: int, singular: str, plural: str) -> str:
    """'1 face has' or '3 faces have'."""
    return f"1 {singular} has" if n == 1 else f"{n} {plural} have"
