"""Meshes given to the library: paths, scene files, ``trimesh`` objects, ``(vertices,
faces)`` arrays and ``SceneObject`` lists, turned into a ``Scene`` and its meshes, each
checked as the command line checks a file before any work.

An in-memory mesh becomes a ``MeshData`` whose ``path`` is the label messages name it by
(``mesh``, ``objects[2]``); scene objects then name their mesh by that ``MeshData`` itself
(compared by identity). The arrays given are read, never written: the mesh holds them as
given where their type and layout already fit (``np.ascontiguousarray``).
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from polyshade_cli.errors import InputError
from polyshade_cli.io.color import srgb_to_linear
from polyshade_cli.io.mesh import check_mesh, drop_invalid_faces, load_mesh
from polyshade_cli.io.meshdata import MeshData
from polyshade_cli.io.polygons import polygon_of_triangles, triangulate_polygons
from polyshade_cli.library.keywords import in_keywords
from polyshade_cli.pipeline.transform import transform_mesh
from polyshade_cli.scene.model import Scene, SceneObject
from polyshade_cli.scene.schema import setting_name
from polyshade_cli.scene.sections import load_scene
from polyshade_cli.shading import METHODS

MeshKey = Path | MeshData
"""What a scene object names its mesh by: a file, or the in-memory mesh itself."""


def scene_of(source: Any, normals: Any = None, colors: Any = None) -> Scene:
    """The scene of a ``render`` or ``Renderer`` source.

    Parameters
    ----------
    source : str, os.PathLike, Scene, MeshData, trimesh.Trimesh, trimesh.Scene, tuple or
            sequence of SceneObject
        A mesh or scene file (read as ``polyshade render`` reads it); a scene; a mesh; a
        ``trimesh.Trimesh`` (its vertex or face colours; its normals only through
        ``normals``); a ``trimesh.Scene`` (each geometry with its transform, one object
        each); ``(vertices, faces)`` arrays (``mesh_data``); or scene objects whose
        ``mesh`` is any of the mesh forms here.
    normals, colors : per-vertex normals (V, 3) and colours (V, 3 or 4) of a single mesh
        given as arrays or as a ``trimesh.Trimesh`` (``mesh_data``).

    Raises
    ------
    InputError
        A source of another type, or a mesh ``mesh_data`` refuses.
    """
    if isinstance(source, (str, os.PathLike)):
        if normals is not None or colors is not None:
            raise InputError("normals and colors apply to a mesh given as arrays or as a "
                             "trimesh.Trimesh, not to a file")
        path = Path(source)
        if path.suffix.lower() == ".toml":
            return load_scene(path, METHODS)
        return Scene(objects=(SceneObject(mesh=path),))
    if isinstance(source, Scene):
        return replace(source, objects=tuple(_placed(obj, f"objects[{k}]")
                                             for k, obj in enumerate(source.objects, 1)))
    if _is_trimesh_scene(source):
        return Scene(objects=tuple(SceneObject(mesh=mesh) for mesh in _scene_meshes(source)))
    if isinstance(source, Sequence) and source and all(isinstance(o, SceneObject)
                                                       for o in source):
        return Scene(objects=tuple(_placed(obj, f"objects[{k}]")
                                   for k, obj in enumerate(source, 1)))
    return Scene(objects=(SceneObject(mesh=as_mesh(source, "mesh", normals, colors)),))


def _placed(obj: SceneObject, label: str) -> SceneObject:
    """``obj`` with its mesh as a path or a ``MeshData`` (``as_mesh``)."""
    if isinstance(obj.mesh, (Path, MeshData)):
        return obj
    if isinstance(obj.mesh, (str, os.PathLike)):
        return replace(obj, mesh=Path(obj.mesh))
    return replace(obj, mesh=as_mesh(obj.mesh, label))


def as_mesh(value: Any, label: str, normals: Any = None, colors: Any = None) -> MeshData:
    """A ``MeshData`` of a mesh given in memory: a ``MeshData`` as it is, a
    ``trimesh.Trimesh``, or ``(vertices, faces)`` (``mesh_data``); ``label`` names it in
    messages."""
    if isinstance(value, MeshData):
        return value
    if _is_trimesh(value):
        return _trimesh_data(value, label, normals, colors)
    if isinstance(value, (tuple, list)) and len(value) == 2:
        return _arrays_mesh(value[0], value[1], normals, colors, label)
    raise InputError(f"{label}: expected a mesh or scene file path, a trimesh.Trimesh or "
                     "trimesh.Scene, (vertices, faces) arrays or a list of SceneObject, got "
                     f"{type(value).__name__}")


@in_keywords
def mesh_data(vertices: Any, faces: Any, normals: Any = None, colors: Any = None,
              label: str = "mesh") -> MeshData:
    """A mesh of arrays, checked as a mesh file is.

    Parameters
    ----------
    vertices : (V, 3) numbers
        Positions, object space.
    faces : (F, 3) integers, (F, K) for polygons of K >= 3 corners, or a sequence of
            polygons of 3 or more corners each
        Vertex indices, counter-clockwise seen from outside; polygons are triangulated as
        a file's are (``io.polygons``) and flat shading shades each as one.
    normals : (V, 3) numbers, optional
        Per-vertex normals (used unless ``recompute_normals``).
    colors : (V, 3) or (V, 4) floats in [0, 1] (linear RGB) or uint8 (sRGB, as files
            store them), optional
        Per-vertex colours; alpha is ignored.
    label : how messages name the mesh.

    Raises
    ------
    InputError
        Wrong shapes or types (named with the shape received), out-of-range or negative
        indices, coordinates that are not finite or beyond the coordinate limit, colours
        out of range.
    """
    data = _arrays_mesh(vertices, faces, normals, colors, label)
    check_mesh(data)
    return data


def _arrays_mesh(vertices: Any, faces: Any, normals: Any, colors: Any, label: str
                 ) -> MeshData:
    """``mesh_data`` without the checks of indices and coordinates, which a renderer
    makes once it knows whether ``drop_invalid`` drops the faces they refuse."""
    points = _numbers(vertices, f"{label} vertices", (None, 3))
    triangles, polygons = _faces(faces, f"{label} faces", points)
    return MeshData(path=label, vertices=points, faces=triangles,
                    normals=None if normals is None else _normals(normals, label, len(points)),
                    colors=None if colors is None else _colors(colors, label, len(points)),
                    polygons=polygons)


def checked_meshes(scene: Scene, drop_invalid: bool) -> dict[MeshKey, MeshData]:
    """Every distinct mesh of ``scene``: files loaded (``io.mesh.load_mesh``), in-memory
    ones as they are, with the faces ``drop_invalid`` drops dropped, each checked as a
    file is (``io.mesh.check_mesh``)."""
    meshes: dict[MeshKey, MeshData] = {}
    for obj in scene.objects:
        if obj.mesh in meshes:
            continue
        if isinstance(obj.mesh, MeshData):
            mesh = drop_invalid_faces(obj.mesh) if drop_invalid else obj.mesh
            check_mesh(mesh)
            meshes[obj.mesh] = mesh
        else:
            meshes[obj.mesh] = load_mesh(obj.mesh, drop_invalid=drop_invalid)
    return meshes


def _numbers(value: Any, what: str, shape: tuple[int | None, int]) -> np.ndarray:
    """``value`` as a C-contiguous float64 array of ``shape`` (None: any length)."""
    array = np.asarray(value)
    if array.dtype.kind not in "iuf" or array.ndim != 2 or array.shape[1] != shape[1] or (
            shape[0] is not None and len(array) != shape[0]):
        wanted = f"({'N' if shape[0] is None else shape[0]}, {shape[1]})"
        raise InputError(f"{what}: expected a {wanted} array of numbers, got shape "
                         f"{array.shape} of {array.dtype}")
    return np.ascontiguousarray(array, dtype=np.float64)


def _faces(value: Any, what: str, vertices: np.ndarray
           ) -> tuple[np.ndarray, np.ndarray | None]:
    """Triangles (T, 3) int64 and the polygon of each (None if all are triangles) of
    ``faces`` (``mesh_data``)."""
    rows = _rows(value, what)
    if rows is None:
        array = np.asarray(value) if not isinstance(value, np.ndarray) else value
        if array.dtype.kind not in "iu" or array.ndim != 2 or array.shape[1] < 3:
            raise InputError(f"{what}: expected an (F, 3) array of integer vertex indices "
                             "(or polygons of 3 or more), got shape "
                             f"{np.shape(array)} of {array.dtype}")
        if array.shape[1] == 3:
            return np.ascontiguousarray(array, dtype=np.int64), None
        rows = list(array)
    sizes = np.array([len(row) for row in rows], dtype=np.int64)
    corners = np.concatenate(rows).astype(np.int64) if rows else np.zeros(0, np.int64)
    if (sizes < 3).any():
        k = int(np.flatnonzero(sizes < 3)[0])
        raise InputError(f"{what}: polygon {k} has {sizes[k]} corners (at least 3)")
    if len(corners) and (corners.min() < 0 or corners.max() >= len(vertices)):
        bad = int(np.count_nonzero([(np.asarray(r) < 0).any() or
                                    (np.asarray(r) >= len(vertices)).any() for r in rows]))
        raise InputError(f"{what}: {bad} polygon{'s' if bad != 1 else ''} with vertex "
                         f"indices out of range (the mesh has {len(vertices)} vertices; "
                         f"{setting_name('drop_invalid')} does not drop a polygon given "
                         "as arrays)")
    return triangulate_polygons(vertices, corners, sizes), polygon_of_triangles(sizes)


def _rows(value: Any, what: str) -> list[np.ndarray] | None:
    """The polygons of a sequence of index sequences of varying lengths, each as an int64
    array; None if ``value`` is an array (or a sequence of equal lengths)."""
    if isinstance(value, np.ndarray) or not isinstance(value, Sequence):
        return None
    rows = [np.asarray(row) for row in value]
    if len({row.shape for row in rows}) <= 1:
        return None
    for k, row in enumerate(rows):
        if row.ndim != 1 or row.dtype.kind not in "iu":
            raise InputError(f"{what}: polygon {k} is not a sequence of integer vertex "
                             f"indices (shape {row.shape} of {row.dtype})")
    return rows


def _normals(value: Any, label: str, count: int) -> np.ndarray:
    """(V, 3) float64 finite normals, one per vertex."""
    normals = _numbers(value, f"{label} normals", (count, 3))
    if not np.isfinite(normals).all():
        raise InputError(f"{label} normals: {int((~np.isfinite(normals)).any(axis=1).sum())} "
                         "are not finite")
    return normals


def _colors(value: Any, label: str, count: int) -> np.ndarray:
    """(V, 3) float32 linear RGB of per-vertex colours: uint8 sRGB decoded, floats in
    [0, 1] as they are (alpha dropped)."""
    array = np.asarray(value)
    if array.ndim != 2 or len(array) != count or array.shape[1] not in (3, 4) or (
            array.dtype.kind not in "uf"):
        raise InputError(f"{label} colors: expected a ({count}, 3) or ({count}, 4) array of "
                         f"floats in [0, 1] or of uint8, got shape {array.shape} of "
                         f"{array.dtype}")
    if array.dtype == np.uint8:
        return srgb_to_linear(array[:, :3])
    if array.dtype.kind == "u" or not ((array >= 0) & (array <= 1)).all():
        raise InputError(f"{label} colors: linear values must lie in [0, 1] (or be uint8 "
                         "sRGB levels)")
    return np.ascontiguousarray(array[:, :3], dtype=np.float32)


def _is_trimesh(value: Any) -> bool:
    """Whether ``value`` is a ``trimesh.Trimesh`` (without importing trimesh for others)."""
    return type(value).__module__.startswith("trimesh") and hasattr(value, "faces") and (
        hasattr(value, "vertices"))


def _is_trimesh_scene(value: Any) -> bool:
    """Whether ``value`` is a ``trimesh.Scene``."""
    return type(value).__module__.startswith("trimesh") and hasattr(value, "graph")


def _trimesh_data(mesh: Any, label: str, normals: Any, colors: Any) -> MeshData:
    """``mesh_data`` of a ``trimesh.Trimesh``: its vertex colours, or its face colours
    (each face's corners then get their own vertices), unless ``colors`` is given."""
    vertices, faces = np.asarray(mesh.vertices), np.asarray(mesh.faces)
    kind = getattr(mesh.visual, "kind", None)
    if colors is None and kind == "vertex":
        colors = np.asarray(mesh.visual.vertex_colors)
    elif colors is None and kind == "face":
        if normals is not None:
            raise InputError(f"{label}: normals cannot be given with face colours (each "
                             "face's corners get vertices of their own)")
        face_colors = np.asarray(mesh.visual.face_colors)
        vertices, faces = vertices[faces.reshape(-1)], np.arange(3 * len(faces)).reshape(-1, 3)
        colors = np.repeat(face_colors, 3, axis=0)
    return _arrays_mesh(vertices, faces, normals, colors, label)


def _scene_meshes(scene: Any) -> list[MeshData]:
    """The meshes of a ``trimesh.Scene``, each geometry instance with its node's transform
    applied (world space), labelled by its node's name."""
    meshes = []
    for node in scene.graph.nodes_geometry:
        transform, name = scene.graph[node]
        geometry = scene.geometry[name]
        if not _is_trimesh(geometry):
            continue  # points and paths have no faces to render
        mesh = _trimesh_data(geometry, f"scene geometry {name!r}", None, None)
        # the scene file's arithmetic (a mirror swaps the last two corners), so that the
        # node's transform renders as an object's translate, rotate and scale do
        vertices, faces, _ = transform_mesh(mesh.vertices, mesh.faces, None,
                                            np.asarray(transform, dtype=np.float64))
        meshes.append(replace(mesh, vertices=vertices, faces=np.ascontiguousarray(faces)))
    if not meshes:
        raise InputError("trimesh.Scene: no geometry with faces to render")
    return meshes
