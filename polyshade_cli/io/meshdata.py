"""``MeshData``: a triangle mesh as the readers of ``io`` return it."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np


@dataclass(frozen=True)
class FileMaterial:
    """A material of a mesh file (an OBJ's MTL ``newmtl``), as the scene's ``Material``
    fields it gives (``ka``, ``ks``, ``specular_color``, ``ns``) and its ``Kd``, which the
    mesh's vertex colours hold.

    Attributes
    ----------
    name : the material's name.
    terms : the ``Material`` fields it sets, by field name.
    kd : its ``Kd`` colour, or None.
    """

    name: str
    terms: dict[str, object]
    kd: tuple[float, float, float] | None = None


@dataclass(frozen=True, eq=False)
class MeshData:
    """A triangle mesh as read from a file (or given in memory), in object space. Compared
    and hashed by identity: a scene object may name its mesh by the ``MeshData`` itself.

    Attributes
    ----------
    path : Path or str
        The file it was read from; for a mesh given in memory, how messages name it
        (``mesh``, ``objects[2]``).
    vertices : (V, 3) float64
        Positions.
    faces : (F, 3) int64
        Indices into ``vertices``, counter-clockwise (right-hand rule) when seen from outside.
    normals : (V, 3) float64 or None
        Per-vertex normals stored in the file (OBJ ``vn``, PLY ``nx ny nz``), as stored (not
        renormalised; rows of vertices the file gave no normal, or a normal that is not
        finite, are zero). None if the file has none.
    colors : (V, 3) float32 or None
        Linear RGB in [0, 1], decoded from the file's 8-bit sRGB vertex colours (PLY
        ``red green blue``; alpha is ignored) or an OBJ's material colours (MTL ``Kd``).
        None if absent.
    polygons : (F,) int64 or None
        The polygon of the file each triangle comes from (0, 1, ... in the file's order of
        polygons), for the faces triangulated from quads and n-gons of an OBJ or PLY; None
        when every face of the file is a triangle (or, for OFF and STL, not known).
    face_materials : (F,) int64 or None
        The material of each face, an index into ``materials`` (-1: none); None when no
        material of the file sets a term.
    materials : tuple of FileMaterial
        The file's materials that faces use, by index (``face_materials``).
    warnings : tuple of str
        Problems that did not stop the reading (a missing material library, dropped faces,
        stored normals that are not finite), one line each naming the file.
    sources : tuple of Path
        The other files the reading depended on: an OBJ's material libraries that were read
        and the existing texture files their used materials reference (paths beside
        ``path``'s, in the order met), for ``--depfile``.
    libraries : tuple of Path
        The material libraries of ``sources``: the files besides ``path`` whose contents
        the reading used (a texture file is only found to exist; it is never read), which
        a batch keeps inside its root (``cli.guards.check_read_inside``).
    color_sources : tuple of str
        Where ``colors`` come from, when there are any: ``"vertex"`` (the file's or the
        caller's per-vertex colours) and ``"mtl_kd"`` (an OBJ's MTL ``Kd``, per material),
        both when an OBJ has both (their product).
    """

    path: Path | str
    vertices: np.ndarray
    faces: np.ndarray
    normals: np.ndarray | None
    colors: np.ndarray | None
    polygons: np.ndarray | None = None
    face_materials: np.ndarray | None = None
    materials: tuple[FileMaterial, ...] = ()
    warnings: tuple[str, ...] = ()
    sources: tuple[Path, ...] = ()
    libraries: tuple[Path, ...] = ()
    color_sources: tuple[str, ...] = ("vertex",)
