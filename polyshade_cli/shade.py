"""Shading kernels: one per method, one shared signature.

Every kernel is a pure function ``kernel(frags, mesh, camera, lighting, material)`` that
returns the linear RGB colour (3, P) float32 (component-major) of the P visible pixels in
``frags``; ``frags`` refers to faces of ``mesh`` only. Adding a method means adding its
function to ``KERNELS``.

Two-sided lighting: a pixel of a back-facing face (``frags.front`` False) is shaded with its
normals negated, so open and inconsistently wound meshes show their inner side lit correctly.

Gathers use ``np.take``, several times faster than fancy indexing for these shapes.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from polyshade_cli.camera import Camera
from polyshade_cli.illumination import Lighting, illuminate, needs_points
from polyshade_cli.prepare import PreparedMesh
from polyshade_cli.raster import Fragments, present
from polyshade_cli.scene import Material

Kernel = Callable[[Fragments, PreparedMesh, Camera, Lighting, Material], np.ndarray]


def diffuse_colors(mesh: PreparedMesh, material: Material) -> np.ndarray:
    """Diffuse colour Od: (3,) float32 for a mesh without vertex colours, else (V, 3) float32
    per vertex, the material colour times the vertex colours."""
    base = np.asarray(material.color, dtype=np.float32)
    return base if mesh.colors is None else mesh.colors * base


def interpolate(values: np.ndarray, corners: np.ndarray, bary: np.ndarray) -> np.ndarray:
    """Interpolate per-vertex ``values`` (C, V), component-major, over the pixels: (C, P)
    float32, from the vertex indices ``corners`` (3, P) of each pixel's face and its
    barycentrics (3, P)."""
    by_component = np.ascontiguousarray(values, dtype=np.float32)
    out = np.take(by_component, corners[0], axis=1) * bary[0]
    for k in (1, 2):
        out += np.take(by_component, corners[k], axis=1) * bary[k]
    return out


def face_corners(mesh: PreparedMesh, frags: Fragments) -> np.ndarray:
    """The vertex indices (3, P) of each pixel's face."""
    return np.take(np.ascontiguousarray(mesh.faces.T), frags.face, axis=1)


def shade_flat(frags: Fragments, mesh: PreparedMesh, camera: Camera, lighting: Lighting,
               material: Material) -> np.ndarray:
    """Constant-intensity shading: one intensity per face, evaluated at its centroid with the
    geometric face normal (turned towards the viewer), L and V at the centroid, and the mean
    of its corners' diffuse colours."""
    faces, lookup = present(frags.face, len(mesh.faces))
    corners = mesh.faces[faces]
    centroid = mesh.vertices[corners].mean(axis=1).T  # (3, n)
    to_viewer = camera.to_viewer(centroid)
    normal = mesh.face_normals[faces].T.astype(np.float32)
    normal *= np.where((normal * to_viewer.reshape(3, -1)).sum(axis=0) < 0.0, -1.0, 1.0)
    od = diffuse_colors(mesh, material)
    od = od if od.ndim == 1 else od[corners].mean(axis=1).T
    intensity = illuminate(centroid, normal, to_viewer, od, material, lighting)
    return np.take(intensity, lookup[frags.face], axis=1)


def shade_gouraud(frags: Fragments, mesh: PreparedMesh, camera: Camera, lighting: Lighting,
                  material: Material) -> np.ndarray:
    """Intensity interpolation: the illumination model at the vertices (vertex normal, L and
    V at the vertex), intensities interpolated over the face."""
    corners = face_corners(mesh, frags)
    used, lookup = present(corners, len(mesh.vertices))
    points = mesh.vertices[used].T
    to_viewer = camera.to_viewer(points)
    normals = mesh.vertex_normals[used].T
    od = diffuse_colors(mesh, material)
    od = od if od.ndim == 1 else od[used].T
    local = lookup[corners]
    front = illuminate(points, normals, to_viewer, od, material, lighting)
    if frags.front.all():  # the usual case: no back face visible
        return interpolate(front, local, frags.bary)
    back = illuminate(points, -normals, to_viewer, od, material, lighting)
    out = np.empty((3, len(frags.face)), dtype=np.float32)
    for side, intensity in ((frags.front, front), (~frags.front, back)):
        out[:, side] = interpolate(intensity, local[:, side], frags.bary[:, side])
    return out


def shade_phong(frags: Fragments, mesh: PreparedMesh, camera: Camera, lighting: Lighting,
                material: Material) -> np.ndarray:
    """Normal-vector interpolation: vertex normals interpolated and renormalized per pixel,
    the illumination model at the pixel's surface point (the point under the pixel centre at
    its depth, so V and L are exact there). Where the interpolated normal vanishes (opposed
    vertex normals) the face normal is used."""
    corners = face_corners(mesh, frags)
    normals = interpolate(mesh.vertex_normals.T, corners, frags.bary)
    length = np.sqrt((normals * normals).sum(axis=0))
    degenerate = length < 1e-6
    normals[:, degenerate] = mesh.face_normals[frags.face[degenerate]].T
    length[degenerate] = 1.0
    normals *= np.where(frags.front, 1.0, -1.0).astype(np.float32) / length
    points, to_viewer = camera.unproject(frags.pixel, frags.depth, needs_points(lighting))
    od = diffuse_colors(mesh, material)
    od = od if od.ndim == 1 else interpolate(od.T, corners, frags.bary)
    return illuminate(points, normals, to_viewer, od, material, lighting)


KERNELS: dict[str, Kernel] = {
    "flat": shade_flat,
    "gouraud": shade_gouraud,
    "phong": shade_phong,
}
