"""The conventions every stage shares, stated once.

Array layouts
-------------
- *Rows*: meshes and everything per vertex or per face before shading are (N, 3) arrays,
  one point, normal or colour per row (``io.meshdata.MeshData``, ``pipeline.prepare``,
  ``Camera.project``'s input).
- *Components*: shading works on (3, N) arrays, one component per row and the pixels or
  triangles along the last axis, so that each component is a contiguous 1-D array
  (``shading``, ``Camera.to_viewer``, ``Camera.unproject``). Per-triangle tables put extra axes
  in front of the triangle axis: corner normals (corner, component, N), quadratics (6, N).
  ``dot3`` and ``unit_columns`` take this layout.

Spaces and homogeneous coordinates
----------------------------------
- World space: right-handed; positions, normals and light vectors of the scene.
- Camera space: the camera at the origin looking down -Z, +X right, +Y up (OpenGL).
- Screen space: pixels, x to the right and y down from the top-left corner; pixel (i, j)
  has its centre at (i + 0.5, j + 0.5); flat pixel indices are ``row * width + column``.
- Depth: the positive distance along the view axis, ``d = -z_camera``.
- Homogeneous screen coordinates: ``Camera.world_to_screen`` maps (x, y, z, 1) to
  ``(X, Y, Z, W)`` (the matrix's row order), the screen position being (X / W, Y / W), Z the
  view depth and W = d (perspective) or 1 (orthographic). ``Camera.project`` and the clipper
  store them per vertex as ``(X, Y, W, Z)``, so that the first three are what the
  perspective divide needs.

Colour spaces
-------------
Every colour inside the renderer is linear RGB: surface colours in [0, 1], light intensities
>= 0. sRGB appears only at the edges: 8-bit sRGB vertex colours are decoded on loading and
PNGs are encoded on writing (``io.color``); EXRs hold linear values.
"""

from __future__ import annotations

import numpy as np


def dot3(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Dot products (...) of component-major vectors (3, ...) (either may be (3,) or (3, 1)
    to broadcast)."""
    return u[0] * v[0] + u[1] * v[1] + u[2] * v[2]


def unit_columns(v: np.ndarray) -> np.ndarray:
    """Component-major vectors ``v`` (3, ...) scaled to unit length (zero vectors stay
    zero)."""
    return v / np.maximum(np.sqrt(dot3(v, v)), 1e-30)


def unit_vector(v: np.ndarray) -> np.ndarray | None:
    """One vector (3,) float64 scaled to unit length, divided by its largest component first
    so that tiny and huge vectors neither underflow nor overflow; None if it is zero or not
    finite."""
    v = np.asarray(v, dtype=np.float64)
    largest = float(np.abs(v).max())
    if not np.isfinite(largest) or largest == 0.0:
        return None
    v = v / largest
    return v / np.linalg.norm(v)
