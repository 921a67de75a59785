"""Bring a loaded mesh into world space with one normal per vertex (the ``prepare`` stage):
``transform`` (object to world) and ``normals`` (face normals, crease-split vertex normals;
the rules are in its docstring). Normals stored in the file are used instead, unless asked to
recompute; vertices whose file normal is zero or not finite fall back to computed normals.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from polyshade_cli.io.meshdata import FileMaterial, MeshData
from polyshade_cli.pipeline.normals import face_normals, welded_crease_normals
from polyshade_cli.pipeline.transform import transform_mesh


@dataclass(frozen=True)
class PreparedMesh:
    """A mesh ready to render: world space, vertices split at creases so each carries one
    normal.

    Attributes
    ----------
    vertices : (V', 3) float64
        World positions.
    faces : (F, 3) int64
        Indices into ``vertices``; same face order and count as the input. Counter-clockwise
        seen from the side ``face_normals`` points to (mirroring transforms swap two corners).
    vertex_normals : (V', 3) float64
        Unit world normals, crease-split.
    face_normals : (F, 3) float64
        Unit geometric world normals from the winding (right-hand rule); zero rows for
        zero-area faces.
    colors : (V', 3) float32 or None
        Linear vertex colours, or None.
    polygons : (F,) int64 or None
        The file's polygon each face was triangulated from (``MeshData.polygons``), or
        None.
    face_materials : (F,) int64 or None
        Each face's material of the file (``MeshData.face_materials``), or None.
    materials : tuple of FileMaterial
        The file's materials (``MeshData.materials``).
    """

    vertices: np.ndarray
    faces: np.ndarray
    vertex_normals: np.ndarray
    face_normals: np.ndarray
    colors: np.ndarray | None
    polygons: np.ndarray | None = None
    face_materials: np.ndarray | None = None
    materials: tuple[FileMaterial, ...] = ()


def mesh_of_faces(mesh: PreparedMesh, faces: np.ndarray) -> tuple[PreparedMesh, np.ndarray]:
    """The part of ``mesh`` made of the faces ``faces`` (n,) (ascending, distinct) and, for
    a mesh with ``polygons``, the other triangles of their polygons (flat shading takes a
    polygon's whole plane), with only the vertices they use; and the (n,) index of each of
    ``faces`` in it. Its cost is that of the faces, not of the whole mesh: a mesh of many
    materials is shaded part by part."""
    kept = faces
    if mesh.polygons is not None:  # a polygon's triangles are consecutive
        polygons = np.unique(mesh.polygons[faces])
        first = np.searchsorted(mesh.polygons, polygons, side="left")
        count = np.searchsorted(mesh.polygons, polygons, side="right") - first
        kept = np.repeat(first - np.cumsum(count) + count, count) + np.arange(int(count.sum()))
    corners = mesh.faces[kept]
    used, local = np.unique(corners, return_inverse=True)
    part = PreparedMesh(
        vertices=mesh.vertices[used], faces=local.reshape(corners.shape),
        vertex_normals=mesh.vertex_normals[used], face_normals=mesh.face_normals[kept],
        colors=None if mesh.colors is None else mesh.colors[used],
        polygons=None if mesh.polygons is None else mesh.polygons[kept],
        face_materials=None if mesh.face_materials is None else mesh.face_materials[kept],
        materials=mesh.materials)
    return part, np.searchsorted(kept, faces)


def prepare_mesh(
    mesh: MeshData, transform: np.ndarray, crease_angle: float, recompute_normals: bool
) -> PreparedMesh:
    """Transform a mesh to world space and give every vertex one normal.

    Parameters
    ----------
    mesh : MeshData
        Object-space mesh.
    transform : (4, 4) float64
        Affine object-to-world matrix (``object_transform``); a mirroring one flips the
        winding (see ``transform_mesh``).
    crease_angle : float
        Degrees in [0, 180], for computed normals.
    recompute_normals : bool
        Ignore the normals stored in the file.

    Returns
    -------
    PreparedMesh
    """
    file_normals = None if recompute_normals else mesh.normals
    positions, faces, world_normals = transform_mesh(
        mesh.vertices, mesh.faces, file_normals, transform
    )
    geometric = face_normals(positions, faces)
    index, faces, normals = _choose_normals(
        positions, faces, geometric, world_normals, crease_angle
    )
    if len(index) == len(positions) and (index == np.arange(len(index))).all():
        # no vertex was split nor reordered: no copies needed
        return PreparedMesh(vertices=positions, faces=faces, vertex_normals=normals,
                            face_normals=geometric, colors=mesh.colors,
                            polygons=mesh.polygons, face_materials=mesh.face_materials,
                            materials=mesh.materials)
    return PreparedMesh(  # np.take of rows: several times faster than indexing
        vertices=np.take(positions, index, axis=0),
        faces=faces,
        vertex_normals=normals,
        face_normals=geometric,
        colors=None if mesh.colors is None else np.take(mesh.colors, index, axis=0),
        polygons=mesh.polygons,
        face_materials=mesh.face_materials,
        materials=mesh.materials,
    )


def _choose_normals(
    positions: np.ndarray,
    faces: np.ndarray,
    geometric: np.ndarray,
    file_normals: np.ndarray | None,
    crease_angle: float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """File normals where usable (nonzero), crease-split computed normals elsewhere.

    Arrays are in world space: positions (V, 3), faces (F, 3), geometric face normals (F, 3),
    unit file normals (V, 3) with zero rows where unusable, or None. Returns
    ``crease_normals``'s triple: (V',) original vertex index, (F, 3) faces, (V', 3) normals.
    """
    if file_normals is None:
        return welded_crease_normals(positions, faces, geometric, crease_angle)
    usable = file_normals.any(axis=1)
    if usable.all():
        return np.arange(len(positions)), faces, file_normals

    split_index, split_faces, split_normals = welded_crease_normals(
        positions, faces, geometric, crease_angle
    )
    kept = np.flatnonzero(usable)
    taken = ~usable[split_index]
    kept_id = np.full(len(positions), -1)
    kept_id[kept] = np.arange(len(kept))
    taken_id = np.full(len(split_index), -1)
    taken_id[taken] = len(kept) + np.arange(np.count_nonzero(taken))

    new_faces = np.where(usable[faces], kept_id[faces], taken_id[split_faces])
    index = np.concatenate([kept, split_index[taken]])
    normals = np.concatenate([file_normals[kept], split_normals[taken]])
    return index, new_faces, normals
