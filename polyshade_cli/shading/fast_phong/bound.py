"""Fast Phong's rigorous per-triangle error bound: without sampling, which triangles the
quadratics shade within the tolerance.

Arrays are component-major with the triangle axis last (``polyshade_cli.conventions``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from polyshade_cli.conventions import dot3
from polyshade_cli.pipeline.camera import Camera
from polyshade_cli.scene.model import Material
from polyshade_cli.shading.fast_phong import taylor
from polyshade_cli.shading.illumination import attenuation


@dataclass(frozen=True)
class Geometry:
    """What the error bound needs of each triangle (n,): the normal ``spread``
    (``taylor.normal_spread``), the world ``reach`` of its corners from its centroid, and
    ``view_turn``, how far V turns over it (radians; 0 for an orthographic viewer)."""

    spread: np.ndarray
    reach: np.ndarray
    view_turn: np.ndarray


def view_turn(camera: Camera, centroid: np.ndarray, reach: np.ndarray) -> np.ndarray:
    """How far (radians, (n,)) the view vector V turns over each triangle."""
    if camera.orthographic:
        return np.zeros(len(reach))
    distance = np.sqrt(((camera.position[:, None] - centroid) ** 2).sum(axis=0))
    return taylor.turn_bound(reach, distance)


def error_bound(light, cos_d: np.ndarray, cos_s: np.ndarray, f: np.ndarray,
                 centroid: np.ndarray, sum_lv: np.ndarray, geometry: Geometry,
                 material: Material, scale_d: float, scale_s: float) -> np.ndarray:
    """An upper bound (n,) on one light's fast-phong error (units of full intensity) over
    each triangle, from the quadratics' values at the centroid ``cos_d`` = N.L / |N| and
    ``cos_s`` = N.H / |N| (T0), the attenuation ``f`` there, L + V there ``sum_lv`` (3, n)
    or (3, 1), and ``geometry``. Infinite where the normals spread too widely for the
    expansion to converge.

    Three effects: the Taylor remainder (``taylor.taylor_error_bound``, for any unit
    vector), L, V and f_att varying over the triangle while the quadratics use the
    centroid's, and, for the specular term, the power's slope ns x^(ns-1) over the range of
    the cosines, or that range itself where the terminator may cross the triangle (the
    N.L > 0 gates of the two may then differ).
    """
    spread = geometry.spread
    remainder = taylor.taylor_error_bound(spread)
    normal_turn = np.arcsin(np.minimum(spread, 1.0))
    intensity = float(np.max(light.color))
    if light.type == "directional":
        light_turn, f_range = np.zeros(len(f)), np.zeros(len(f))
    else:
        position = np.asarray(light.vector, dtype=np.float64)[:, None]
        distance = np.sqrt(dot3(position - centroid, position - centroid))
        light_turn = taylor.turn_bound(geometry.reach, distance)
        near = attenuation(light, np.maximum(distance - geometry.reach, 0.0))
        far = attenuation(light, distance + geometry.reach)
        f_range = np.maximum(near - f, f - far)  # f_att falls with distance
    if scale_d * intensity > 0.0:
        bound = scale_d * intensity * (f * cosine_gap(cos_d, remainder, normal_turn, light_turn)
                                       + f_range)
    else:  # no diffuse term (and no 0 x inf where the expansion diverges)
        bound = np.zeros(len(f))
    if material.ks == 0.0:
        return bound
    length = np.sqrt(dot3(sum_lv, sum_lv))
    half_turn = taylor.turn_bound(light_turn + geometry.view_turn, length)
    angle = np.arccos(np.clip(cos_s, -1.0, 1.0))  # between C and H at the centroid
    gap = cosine_gap(cos_s, remainder, normal_turn, half_turn)
    top = np.clip(np.cos(np.maximum(angle - normal_turn - half_turn, 0.0)) + gap, 0.0, 1.0)
    ns = material.ns
    if ns >= 1.0:
        below_peak = top ** (ns - 1.0)
        slope, peak = ns * below_peak * gap, below_peak * top
    else:  # x^ns is not Lipschitz at 0, but |x^ns - y^ns| <= |x - y|^ns
        slope = gap ** ns if ns > 0.0 else np.zeros(len(f))
        peak = top ** ns
    # both specular terms lie in [0, f top^ns], whatever their N.L > 0 gates say; where
    # the gates agree over the whole triangle (both cosines of N.L stay within ``margin`` of
    # the centroid's value) the slope bound applies too
    peak = (f + f_range) * peak
    with np.errstate(divide="ignore"):
        margin = np.where(spread < 1.0, spread + 2.0 * spread ** 2
                          / np.maximum(1.0 - spread, 0.0), np.inf) + light_turn
    lit, dark = cos_d > margin, cos_d < -margin
    specular = np.where(lit, np.minimum(f * slope + f_range, peak), np.where(dark, 0.0, peak))
    # where the expansion diverges its quadratic is not bounded by the peak either
    return np.where(np.isfinite(remainder), bound + scale_s * intensity * specular, np.inf)


def cosine_gap(cosine: np.ndarray, remainder: np.ndarray, normal_turn: np.ndarray,
                turn: np.ndarray) -> np.ndarray:
    """A bound (n,) on |quadratic - exact U'.N / |N|| over a triangle, where the quadratic
    expands the cosine with the centroid's unit vector U (``cosine`` = its value at the
    centroid) and U' is within ``turn`` radians of U at every point: the Taylor remainder
    plus the turn. As U and U' are unit vectors, turning U by t changes N.U by at most
    ``t^2 / 2 + sin(angle(N, U)) t``, so near a highlight's peak (or for light falling
    straight on) the centroid's vector costs little; the angle between the normal and U
    is within ``normal_turn`` of the centroid's."""
    angle = np.arccos(np.clip(cosine, -1.0, 1.0))
    sine = np.sin(np.minimum(angle + normal_turn, np.pi / 2))
    return remainder + turn * turn / 2 + sine * turn
