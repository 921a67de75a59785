"""The basic kernels: constant intensity (flat), intensity interpolation (Gouraud) and
normal-vector interpolation (Phong), with the helpers every kernel shares.

Two-sided lighting: a pixel of a back-facing face (``frags.front`` False) is shaded with its
normals negated, so open and inconsistently wound meshes show their inner side lit correctly.
The attributes are interpolated by ``pipeline.interpolate``.
"""

from __future__ import annotations

import numpy as np

from polyshade_cli.pipeline.camera import Camera
from polyshade_cli.pipeline.interpolate import (
    corner_table,
    interpolate_over_faces,
    interpolate_table,
    polygon_planes,
)
from polyshade_cli.pipeline.prepare import PreparedMesh
from polyshade_cli.pipeline.raster.fragments import Fragments, compact_indices
from polyshade_cli.scene.model import Material
from polyshade_cli.shading.illumination import Lighting, illuminate, needs_points
from polyshade_cli.shading.registry import Options, Shaded, ShadingMethod, register


def diffuse_colors(mesh: PreparedMesh, material: Material) -> np.ndarray:
    """Diffuse colour Od: (3,) float32 for a mesh without vertex colours, else (V, 3) float32
    per vertex, the material colour times the vertex colours."""
    base = np.asarray(material.color, dtype=np.float32)
    return base if mesh.colors is None else mesh.colors * base


def face_sides(frags: Fragments, lookup: np.ndarray, count: int) -> np.ndarray:
    """(count,) +1 for the present faces seen from their front, -1 for those seen from the
    back (two-sided lighting turns their normals); ``lookup`` maps mesh faces to their
    position among the ``count`` present ones."""
    side = np.ones(count)
    side[lookup[frags.face[~frags.front]]] = -1.0
    return side


def shade_flat(frags: Fragments, mesh: PreparedMesh, camera: Camera, lighting: Lighting,
               material: Material, options: Options) -> Shaded:
    """Constant-intensity shading: one intensity per polygon, evaluated at its centroid with
    its plane's normal (turned towards the viewer), L and V at the centroid, and the mean of
    its corners' diffuse colours. A polygon is a face, or, for the triangles of a quad or an
    n-gon of the file (``mesh.polygons``), that polygon (``polygon_planes``): its triangles
    show one value, as the text's constant-intensity shading gives each polygon."""
    faces, lookup = compact_indices(frags.face, len(mesh.faces))
    intensity = flat_colors(faces, face_sides(frags, lookup, len(faces)), mesh, camera,
                            lighting, material)
    return np.take(intensity, lookup[frags.face], axis=1), {}


def flat_colors(faces: np.ndarray, sides: np.ndarray, mesh: PreparedMesh, camera: Camera,
                lighting: Lighting, material: Material) -> np.ndarray:
    """``shade_flat``'s colours (3, n) float32 of the faces ``faces`` (n,) seen from the
    sides ``sides`` (n,) (+1 front, -1 back: ``face_sides``)."""
    od = diffuse_colors(mesh, material)
    if mesh.polygons is None:
        corners = mesh.faces[faces]
        centroid = mesh.vertices[corners].mean(axis=1).T  # (3, n)
        normal = mesh.face_normals[faces]
        od = od if od.ndim == 1 else od[corners].mean(axis=1).T
    else:
        centroid, normal, od = polygon_planes(mesh, faces, od)
    to_viewer = camera.to_viewer(centroid)
    normal = (normal * sides[:, None]).T.astype(np.float32)
    return illuminate(centroid, normal, to_viewer, od, material, lighting)


def shade_gouraud(frags: Fragments, mesh: PreparedMesh, camera: Camera, lighting: Lighting,
                  material: Material, options: Options) -> Shaded:
    """Intensity interpolation: the illumination model at the vertices (vertex normal, L and
    V at the vertex), intensities interpolated over the face."""
    faces, face_lookup = compact_indices(frags.face, len(mesh.faces))
    corners = mesh.faces[faces]  # (n, 3), only the faces drawn
    used, lookup = compact_indices(corners, len(mesh.vertices))
    points = mesh.vertices[used].T
    to_viewer = camera.to_viewer(points)
    normals = mesh.vertex_normals[used].T
    od = diffuse_colors(mesh, material)
    od = od if od.ndim == 1 else od[used].T
    local_faces = np.take(lookup, corners)
    face = np.take(face_lookup, frags.face)
    table = corner_table(illuminate(points, normals, to_viewer, od, material, lighting),
                         local_faces)
    if not frags.front.all():  # back faces take the intensities of the turned normals
        back = face_sides(frags, face_lookup, len(faces)) < 0
        back_table = corner_table(illuminate(points, -normals, to_viewer, od, material,
                                             lighting), local_faces)
        table[:, back] = back_table[:, back]
    return interpolate_table(table, face, frags.bary), {}


def shade_phong(frags: Fragments, mesh: PreparedMesh, camera: Camera, lighting: Lighting,
                material: Material, options: Options) -> Shaded:
    """Normal-vector interpolation: vertex normals interpolated and renormalized per pixel,
    the illumination model at the pixel's surface point (the point under the pixel centre at
    its depth, so V and L are exact there). Where the interpolated normal vanishes (opposed
    vertex normals) the face normal is used."""
    normals = interpolate_over_faces(mesh.vertex_normals.T, mesh.faces, frags.face, frags.bary)
    length = np.sqrt((normals * normals).sum(axis=0))
    degenerate = length < 1e-6
    normals[:, degenerate] = mesh.face_normals[frags.face[degenerate]].T
    length[degenerate] = 1.0
    normals *= np.where(frags.front, 1.0, -1.0).astype(np.float32) / length
    points, to_viewer = camera.unproject(frags.pixel, frags.depth, needs_points(lighting))
    od = diffuse_colors(mesh, material)
    od = od if od.ndim == 1 else interpolate_over_faces(od.T, mesh.faces, frags.face,
                                                        frags.bary)
    return illuminate(points, normals, to_viewer, od, material, lighting), {}


register(ShadingMethod(name="flat", kernel=shade_flat, color="tab:gray"))
register(ShadingMethod(name="gouraud", kernel=shade_gouraud, color="tab:blue"))
register(ShadingMethod(name="phong", kernel=shade_phong, color="tab:green"))
