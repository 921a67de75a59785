"""Object-to-world transforms of positions and normals (part of the ``prepare`` stage).

Arrays are rows: positions and normals (N, 3), matrices (4, 4) acting on column vectors.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np


def object_transform(
    translate: Sequence[float], rotate_deg: Sequence[float], scale: Sequence[float]
) -> np.ndarray:
    """The object-to-world matrix of a ``SceneObject``.

    Scale, then rotate about X, then Y, then Z (fixed axes, degrees, right-handed: +90 about
    Z takes +X to +Y), then translate.

    Parameters
    ----------
    translate, rotate_deg, scale : (3,) float

    Returns
    -------
    (4, 4) float64
        Acts on column vectors: ``world = M @ (x, y, z, 1)``.
    """
    rx, ry, rz = np.radians(np.asarray(rotate_deg, dtype=np.float64))
    rotation = _axis_rotation(2, rz) @ _axis_rotation(1, ry) @ _axis_rotation(0, rx)
    matrix = np.eye(4)
    matrix[:3, :3] = rotation @ np.diag(np.asarray(scale, dtype=np.float64))
    matrix[:3, 3] = translate
    return matrix


def _axis_rotation(axis: int, angle: float) -> np.ndarray:
    """(3, 3) right-handed rotation by ``angle`` radians about coordinate axis 0, 1 or 2."""
    i, j = (axis + 1) % 3, (axis + 2) % 3
    c, s = np.cos(angle), np.sin(angle)
    rotation = np.eye(3)
    rotation[i, i] = rotation[j, j] = c
    rotation[j, i] = s
    rotation[i, j] = -s
    return rotation


def transform_mesh(
    vertices: np.ndarray,
    faces: np.ndarray,
    normals: np.ndarray | None,
    transform: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    """Apply an affine object-to-world transform.

    Parameters
    ----------
    vertices : (V, 3) float64
        Object-space positions.
    faces : (F, 3) int64
    normals : (V, 3) float64 or None
        Object-space vertex normals, of any length.
    transform : (4, 4) float64
        Affine, acting on column vectors (``object_transform``).

    Returns
    -------
    positions : (V, 3) float64
        World positions.
    faces : (F, 3) int64
        The input faces, or, if the transform mirrors (negative determinant), the faces with
        their last two corners swapped, so that the winding still gives outward normals.
    normals : (V, 3) float64 or None
        World normals (the inverse transpose of the 3x3 part applied), unit length; zero rows
        where the input row was zero or not finite or the transform collapses it.
    """
    linear = transform[:3, :3]
    if (transform == np.eye(4)).all():  # the same values as the product, -0.0 made 0.0
        positions = vertices + 0.0
    else:
        positions = vertices @ linear.T + transform[:3, 3]
    determinant = np.linalg.det(linear)
    if determinant < 0:
        faces = faces[:, [0, 2, 1]]
    if normals is not None:
        with np.errstate(invalid="ignore", over="ignore"):  # non-finite rows become zero
            normals = unit_rows(normals @ _normal_matrix(linear, determinant).T, min_norm=0.0)
    return positions, faces, normals


def _normal_matrix(linear: np.ndarray, determinant: float) -> np.ndarray:
    """(3, 3): the inverse transpose of ``linear`` (3, 3) up to a positive factor, its
    cofactor matrix with the sign of the determinant. Unlike the inverse it exists for
    singular matrices too."""
    a0, a1, a2 = linear.T
    cofactor = np.column_stack([np.cross(a1, a2), np.cross(a2, a0), np.cross(a0, a1)])
    return -cofactor if determinant < 0 else cofactor


def _norms(rows: np.ndarray) -> np.ndarray:
    """(n,) Euclidean lengths of (n, 3) rows."""
    return np.sqrt(_row_dot(rows, rows))


def _row_dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(n,) dot products of matching rows of two (n, 3) arrays."""
    return np.einsum("ij,ij->i", a, b)


def unit_rows(rows: np.ndarray, min_norm: float) -> np.ndarray:
    """(n, 3) rows scaled to unit length; zero rows where the length is <= ``min_norm`` or
    not finite."""
    length = _norms(rows)
    ok = np.isfinite(length) & (length > min_norm)
    unit = np.zeros_like(rows, dtype=np.float64)
    unit[ok] = rows[ok] / length[ok, None]
    return unit
