"""Read a mesh file into a ``MeshData`` (``load_mesh``, the first step of every render).

OBJ (and MTL) is read by ``obj``, PLY by ``ply`` (our own parser: ASCII and both binary byte
orders, polygons triangulated in their plane, triangle strips decoded), STL and OFF by
trimesh (OFF files checked against their counts line first, ``off.check_off``; OFF polygons
stay fanned). STL triangle soups are welded into shared vertices. The result holds
triangles, the file's own vertex normals (zero rows, with a warning, where they are not
finite) and its vertex colours in linear RGB. Every problem with the file is reported as an
``InputError`` with one line naming the file, or as one of ``MeshData.warnings``: the
warnings and log records of NumPy and trimesh raised while reading are dropped, so that
nothing else reaches stderr.

trimesh is only asked for what its public loader returns (vertices and faces: its STL and
OFF readers store no normals or vertex colours), never to compute anything, and is imported
only when a file needs it, so that importing this module stays cheap.
"""

from __future__ import annotations

import contextlib
import logging
import warnings
from collections.abc import Iterator
from dataclasses import replace
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from polyshade_cli.errors import InputError
from polyshade_cli.files import check_regular_file
from polyshade_cli.io.meshdata import MeshData
from polyshade_cli.io.obj import read_obj
from polyshade_cli.io.off import check_off
from polyshade_cli.io.ply import read_ply
from polyshade_cli.limits import MAX_COORDINATE
from polyshade_cli.scene.schema import setting_name

if TYPE_CHECKING:
    import trimesh

SUPPORTED_MESH_SUFFIXES = (".obj", ".ply", ".stl", ".off")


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
        the PLY data contradicts its header or is shorter than it declares, the OFF rows
        contradict its counts line, trimesh met NaN, infinite or out-of-range values where
        integers belong, or the mesh has no faces, non-finite coordinates or out-of-range
        face indices.
    """
    check_regular_file(path)
    suffix = path.suffix.lower()
    if suffix not in SUPPORTED_MESH_SUFFIXES:
        raise InputError(
            f"{path}: unsupported mesh format '{path.suffix}' "
            f"(supported: {', '.join(SUPPORTED_MESH_SUFFIXES)})"
        )
    with _quiet_libraries():
        data = _read(path, suffix)
        if suffix == ".stl":
            data = _weld_stl(data)
        if drop_invalid:
            data = drop_invalid_faces(data)
        check_mesh(data)
    return _finite_normals(data)


@contextlib.contextmanager
def _quiet_libraries() -> Iterator[None]:
    """Drop the warnings (NumPy's casts of NaN, trimesh's) and trimesh's log records raised
    while a file is read: the file's problems are this module's ``InputError`` or
    ``MeshData.warnings``, one line each, and nothing else reaches stderr."""
    logger = logging.getLogger("trimesh")
    level = logger.level
    logger.setLevel(logging.CRITICAL + 1)  # its child loggers inherit it
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            yield
    finally:
        logger.setLevel(level)


def _finite_normals(data: MeshData) -> MeshData:
    """``data`` with the rows of its stored normals (V, 3) that are not finite (any NaN or
    Inf component) set to zero, which ``prepare`` replaces by computed normals, and a
    warning that counts them."""
    if data.normals is None:
        return data
    bad = ~np.isfinite(data.normals).all(axis=1)
    count = int(np.count_nonzero(bad))
    if not count:
        return data
    normals = np.where(bad[:, None], 0.0, data.normals)
    noun = "normal is" if count == 1 else "normals are"
    warning = f"{data.path}: {count} stored vertex {noun} not finite; computed instead"
    return replace(data, normals=normals, warnings=(*data.warnings, warning))


def _read(path: Path, suffix: str) -> MeshData:
    """The mesh of the file ``path`` with the (lower-case) ``suffix``, as its reader gives
    it."""
    if suffix == ".obj":
        return read_obj(path, _read_bytes(path))
    if suffix == ".ply":
        return read_ply(path, _read_bytes(path))
    if suffix == ".off":
        check_off(path, _read_bytes(path))
    return _concatenate(path, _read_trimeshes(path, suffix[1:]))


def _read_bytes(path: Path) -> bytes:
    """The contents of the file ``path`` (an OBJ, or an OFF for ``off.check_off``)."""
    try:
        return path.read_bytes()
    except OSError as exc:
        raise InputError(f"{path}: cannot open: {exc.strerror}") from None


def _read_trimeshes(path: Path, file_type: str) -> list[trimesh.Trimesh]:
    """Parse the file with trimesh.

    Parameters
    ----------
    path : Path
        A regular file.
    file_type : str
        trimesh's name of its format: ``stl`` or ``off``.

    Returns
    -------
    list of trimesh.Trimesh
        One per part; empty if the file has no faces.
    """
    import trimesh  # imported here so that importing this module stays cheap

    # An open file rather than the path: then trimesh has no resolver and does not go
    # looking for other files.
    try:
        with path.open("rb") as file, warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            scene = trimesh.load_scene(file, file_type=file_type, process=False)
    except OSError as exc:
        raise InputError(f"{path}: cannot open: {exc.strerror}") from None
    except Exception as exc:  # trimesh's parsers raise anything from ValueError to IndexError
        raise InputError(f"{path}: cannot read mesh: {_one_line(exc)}") from None
    if any(BAD_CAST in str(w.message) for w in caught):
        raise InputError(f"{path}: {BAD_CAST_PROBLEM}")
    # The parts of a scene loaded from these formats all sit at the identity transform.
    return [g for g in scene.geometry.values() if isinstance(g, trimesh.Trimesh)]


# NumPy's warning when trimesh casts a NaN, an infinity or a value beyond the type's range
# to an integer type (PLY face indices, colours): the result depends on the platform
BAD_CAST = "invalid value encountered in cast"
BAD_CAST_PROBLEM = "NaN, infinite or out-of-range values where integers are expected"


def _one_line(exc: Exception) -> str:
    """A one-line description of an exception raised by a parser."""
    if isinstance(exc, ImportError):  # trimesh guessing the text encoding of binary data
        return "neither valid binary data nor text"
    text = " ".join(str(exc).split())
    return text or type(exc).__name__


def _concatenate(path: Path, meshes: list[trimesh.Trimesh]) -> MeshData:
    """Join the parts into one ``MeshData`` of their vertices and faces (trimesh's STL and
    OFF readers store neither vertex normals nor vertex colours)."""
    vertices = [np.asarray(m.vertices, dtype=np.float64) for m in meshes]
    offsets = np.cumsum([0] + [len(v) for v in vertices])[:-1]
    faces = [np.asarray(m.faces, dtype=np.int64).reshape(-1, 3) + o
             for m, o in zip(meshes, offsets, strict=True)]
    return MeshData(
        path=path,
        vertices=np.concatenate(vertices) if vertices else np.zeros((0, 3)),
        faces=np.concatenate(faces) if faces else np.zeros((0, 3), dtype=np.int64),
        normals=None,
        colors=None,
    )


def _weld_stl(data: MeshData) -> MeshData:
    """Merge the exactly coincident corners of an STL triangle soup into shared vertices.

    STL stores three positions per triangle and no connectivity; without welding every
    triangle would be a separate patch and smooth shading would look flat.
    """
    # + 0.0 turns -0.0 into 0.0 so that the two compare equal
    unique, inverse = unique_rows(data.vertices + 0.0)
    return MeshData(
        path=data.path,
        vertices=unique,
        faces=inverse.reshape(-1)[data.faces],
        normals=None,
        colors=None,
    )


def unique_rows(rows: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``np.unique(rows, axis=0, return_inverse=True)`` for float64 rows (N, 3): the same
    distinct rows (U, 3) in the same order and each row's position among them (N,), by one
    stable sort of the three columns, which stays N log N when most rows are equal (NumPy's
    row sort took 11 s for a triangle repeated 10^6 times)."""
    rows = np.asarray(rows, dtype=np.float64)
    order = np.lexsort((rows[:, 2], rows[:, 1], rows[:, 0]))
    ordered = rows[order]
    new = np.ones(len(order), dtype=bool)
    new[1:] = (ordered[1:] != ordered[:-1]).any(axis=1)
    inverse = np.empty(len(order), dtype=np.int64)
    inverse[order] = np.cumsum(new) - 1
    return ordered[new], inverse


def drop_invalid_faces(data: MeshData) -> MeshData:
    """The mesh without the faces that use vertices with non-finite or huge coordinates or
    that have out-of-range indices, and without the vertices no face uses any more; a warning
    says how many were dropped."""
    option = setting_name("drop_invalid")
    faces, vertex_count = data.faces, len(data.vertices)
    bad_vertex = ~np.isfinite(data.vertices).all(axis=1)
    bad_vertex |= (np.abs(np.nan_to_num(data.vertices)) > MAX_COORDINATE).any(axis=1)
    out_of_range = ((faces < 0) | (faces >= vertex_count)).any(axis=1)
    uses_bad = bad_vertex[np.clip(faces, 0, max(vertex_count - 1, 0))].any(axis=1) & ~out_of_range
    if not (out_of_range.any() or bad_vertex.any()):
        return data
    keep = ~(out_of_range | uses_bad)
    if data.polygons is not None:  # a polygon of the file goes whole, not triangle by triangle
        keep &= ~np.isin(data.polygons, data.polygons[~keep])
        uses_bad = _whole_polygons(data.polygons, uses_bad)
        out_of_range = _whole_polygons(data.polygons, out_of_range)
    kept = faces[keep]
    if len(faces) and not len(kept):
        raise InputError(f"{data.path}: every face uses invalid vertices or indices: nothing "
                         f"is left after {option}")
    used = np.unique(kept)
    lookup = np.zeros(vertex_count, dtype=np.int64)
    lookup[used] = np.arange(len(used))
    dropped = _dropped(uses_bad, bad_vertex, out_of_range)
    warning = f"{data.path}: dropped {dropped} ({option})"
    return replace(
        data, vertices=data.vertices[used], faces=lookup[kept],
        normals=None if data.normals is None else data.normals[used],
        colors=None if data.colors is None else data.colors[used],
        polygons=None if data.polygons is None else data.polygons[keep],
        face_materials=None if data.face_materials is None else data.face_materials[keep],
        warnings=(*data.warnings, warning))


def _whole_polygons(polygons: np.ndarray, triangles: np.ndarray) -> np.ndarray:
    """Mask (P',) of the polygons (numbered as in ``polygons`` (F,), each triangle's) of
    which one triangle or more is in the mask ``triangles`` (F,): files count faces as
    polygons."""
    mask = np.zeros(int(polygons.max()) + 1 if len(polygons) else 0, dtype=bool)
    mask[polygons[triangles]] = True
    return mask


def _dropped(uses_bad: np.ndarray, bad_vertex: np.ndarray, out_of_range: np.ndarray) -> str:
    """What ``drop_invalid_faces`` dropped, from its masks of the faces (of the file: triangles or
    polygons) using bad vertices, of the bad vertices (V,) and of the faces with
    out-of-range indices."""
    parts = []
    if uses_bad.any():
        parts.append(f"{_counted(uses_bad.sum(), 'face')} using "
                     f"{_counted(bad_vertex.sum(), 'vertex', 'vertices')} with non-finite or huge "
                     "coordinates")
    if out_of_range.any():
        parts.append(f"{_counted(out_of_range.sum(), 'face')} with out-of-range vertex indices")
    if not parts:  # only unused vertices were invalid
        parts.append(f"{_counted(bad_vertex.sum(), 'unused vertex', 'unused vertices')} with "
                     "non-finite or huge coordinates")
    return " and ".join(parts)


def _counted(n: int, one: str, many: str | None = None) -> str:
    """``1 face``, ``2 faces``: a count with its noun."""
    n = int(n)
    return f"{n:,} {one if n == 1 else many or one + 's'}"


def check_mesh(data: MeshData) -> None:
    """Reject meshes that cannot be rendered: no faces, bad indices, non-finite or huge
    positions."""
    option = setting_name("drop_invalid")
    path, faces = data.path, data.faces
    if len(faces) == 0:
        raise InputError(f"{path}: mesh has no faces")
    vertex_count = len(data.vertices)
    bad_faces = int(np.count_nonzero(((faces < 0) | (faces >= vertex_count)).any(axis=1)))
    if bad_faces:
        raise InputError(
            f"{path}: {_count(bad_faces, 'face', 'faces')} vertex indices out of range "
            f"(the mesh has {vertex_count} vertices; {option} drops such faces)"
        )
    bad_vertices = int(np.count_nonzero(~np.isfinite(data.vertices).all(axis=1)))
    if bad_vertices:
        raise InputError(
            f"{path}: {_count(bad_vertices, 'vertex', 'vertices')} non-finite coordinates "
            f"(NaN or Inf; {option} drops the faces that use them)"
        )
    huge = int(np.count_nonzero((np.abs(data.vertices) > MAX_COORDINATE).any(axis=1)))
    if huge:
        raise InputError(
            f"{path}: {_count(huge, 'vertex', 'vertices')} coordinates beyond "
            f"+-{MAX_COORDINATE:g} ({option} drops the faces that use them)"
        )


def _count(n: int, singular: str, plural: str) -> str:
    """'1 face has' or '3 faces have'."""
    return f"1 {singular} has" if n == 1 else f"{n} {plural} have"
