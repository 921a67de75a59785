"""The illumination model (ambient + diffuse + specular, several lights, RGB).

Per RGB channel::

    I = ka Ia Od + sum over lights of f_att Il [kd Od max(N.L, 0) + ks Os max(N.H, 0)^ns]

with the Blinn halfway vector H = (L + V) / |L + V| by default, or (R.V)^ns with
R = 2 (N.L) N - L for the Phong specular model. A light contributes nothing where N.L <= 0
(no highlight on the unlit side). f_att = min(1, 1 / (a0 + a1 d + a2 d^2)) for point lights and
1 for directional ones. The sum is clamped to [0, 1] per channel.

Both specular cosines are computed from dot products alone, without forming H or R:
N.H = (N.L + N.V) / sqrt(2 + 2 L.V) and R.V = 2 (N.L)(N.V) - L.V.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from polyshade_cli.conventions import dot3
from polyshade_cli.scene.model import Light, Material


@dataclass(frozen=True)
class Lighting:
    """The lights of a scene, ready for shading.

    Attributes
    ----------
    lights : the lights; directional ``vector`` values are unit length.
    ambient : (3,) float32 ambient intensity Ia.
    specular_model : "blinn" or "phong".
    """

    lights: tuple[Light, ...]
    ambient: np.ndarray
    specular_model: str = "blinn"


def power(x: np.ndarray, exponent: float) -> np.ndarray:
    """``x ** exponent`` (any shape, float32) for x >= 0; integer exponents up to 1024 by
    repeated squaring, which is several times faster than ``np.power`` in float32. Returns a
    new array; ``x`` is not modified."""
    if exponent != int(exponent) or not 0 <= exponent <= 1024:
        return np.power(x, np.float32(exponent))
    n, result, base = int(exponent), None, x
    while n:  # in place where the array is our own: these are whole-image arrays
        if n & 1:
            result = base.copy() if result is None else np.multiply(result, base, out=result)
        n >>= 1
        if n:
            base = base * base if base is x else np.multiply(base, base, out=base)
    return np.ones_like(x) if result is None else result


def light_geometry(light: Light, points: np.ndarray | None, normals: np.ndarray,
                   to_viewer: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """N.L (N,), L.V (N,) or scalar, and the attenuation f_att (N,) or scalar, all float32,
    for unit normals (3, N) and unit view vectors (3, N) or (3,) at world points (3, N)
    (only needed for point lights)."""
    if light.type == "directional":
        direction = np.asarray(light.vector, dtype=np.float32)
        return dot3(normals, direction), dot3(to_viewer, direction), np.float32(1.0)
    to_light, f_att = light_directions(light, points)
    to_light = to_light.astype(np.float32)
    return dot3(normals, to_light), dot3(to_light, to_viewer), f_att.astype(np.float32)


def light_directions(light: Light, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Unit vectors towards ``light`` from world points (3, ...) — (3, ...), or (3, 1, ...)
    for a directional light, which broadcasts — and the attenuation (...) there."""
    shape = (3,) + (1,) * (points.ndim - 1)
    vector = np.asarray(light.vector, dtype=np.float64).reshape(shape)
    if light.type == "directional":
        return vector, np.ones(points.shape[1:])
    v = vector - points
    dist = np.sqrt((v * v).sum(axis=0))
    return v / np.maximum(dist, 1e-300), attenuation(light, dist)


def attenuation(light: Light, dist: np.ndarray) -> np.ndarray:
    """f_att = min(1, 1 / (a0 + a1 d + a2 d^2)) of a point light at distances ``dist``."""
    a0, a1, a2 = light.attenuation
    with np.errstate(divide="ignore"):
        return np.minimum(1.0, 1.0 / (a0 + a1 * dist + a2 * dist * dist))


def needs_points(lighting: Lighting) -> bool:
    """Whether the surface points matter (only point lights use them)."""
    return any(light.type == "point" for light in lighting.lights)


def specular_cosine(n_dot_l: np.ndarray, n_dot_v: np.ndarray, l_dot_v: np.ndarray,
                    model: str) -> np.ndarray:
    """The cosine (N,) raised to ns, not clamped: N.H (Blinn) or R.V (Phong)."""
    if model == "phong":
        return 2.0 * n_dot_l * n_dot_v - l_dot_v
    return (n_dot_l + n_dot_v) / np.sqrt(np.maximum(2.0 + 2.0 * l_dot_v, np.float32(1e-30)))


def start_total(diffuse_color: np.ndarray, material: Material, lighting: Lighting,
                n: int) -> np.ndarray:
    """The ambient term ``ka Ia Od`` (3, n) float32 for diffuse colours (3, n) or (3,), the
    array the lights' terms are added to (``add_light``)."""
    od = np.asarray(diffuse_color, dtype=np.float32).reshape(3, -1)
    total = np.empty((3, n), dtype=np.float32)
    total[:] = od * (material.ka * lighting.ambient).astype(np.float32)[:, None]
    return total


def add_light(total: np.ndarray, diffuse_color: np.ndarray, n_dot_l: np.ndarray,
              specular: np.ndarray | None, light: Light, material: Material) -> None:
    """Add one light's ``kd Od Il max(N.L, 0) + ks Os Il spec`` to ``total`` (3, n) in place,
    the light's colour folded into one weight per channel and term.

    ``n_dot_l`` (n,) is N.L times f_att (not clamped); ``specular`` (n,) is f_att times the
    gated, powered specular cosine, or None without a specular term; ``diffuse_color`` is
    (3, n) or (3,).
    """
    color = np.asarray(light.color, dtype=np.float32)
    od = np.asarray(diffuse_color, dtype=np.float32)
    per_pixel = od.ndim == 2 and od.shape[1] != 1  # (3, 0): no pixels
    od = od.reshape(3, -1)
    diffuse = np.maximum(n_dot_l, np.float32(0.0))
    weight_d = material.kd * color * (1.0 if per_pixel else od[:, 0])
    weight_s = material.ks * np.asarray(material.specular_color, dtype=np.float32) * color
    for c in range(3):
        term = np.float32(weight_d[c]) * diffuse
        if per_pixel:
            term *= od[c]
        total[c] += term
        if specular is not None:
            total[c] += np.float32(weight_s[c]) * specular


def illuminate(points: np.ndarray | None, normals: np.ndarray, to_viewer: np.ndarray,
               diffuse_color: np.ndarray, material: Material, lighting: Lighting) -> np.ndarray:
    """Evaluate the illumination model. Arrays are component-major: (3, N).

    Parameters
    ----------
    points : (3, N) world-space surface points; may be None if ``needs_points`` is False.
    normals : (3, N) unit world-space normals, facing the side being shaded.
    to_viewer : (3, N) or (3,) unit vectors V towards the viewer.
    diffuse_color : (3, N) or (3,) diffuse colour Od (linear RGB).
    material : ka, kd, ks, ns and the specular colour Os.
    lighting : lights and ambient term.

    Returns
    -------
    (3, N) float32 linear RGB intensities in [0, 1].
    """
    normals = np.asarray(normals, dtype=np.float32)
    to_viewer = np.asarray(to_viewer, dtype=np.float32)
    total = start_total(diffuse_color, material, lighting, normals.shape[1])
    n_dot_v = dot3(normals, to_viewer)
    for light in lighting.lights:
        n_dot_l, l_dot_v, f_att = light_geometry(light, points, normals, to_viewer)
        specular = None
        if material.ks > 0.0:
            cos = specular_cosine(n_dot_l, n_dot_v, l_dot_v, lighting.specular_model)
            specular = power(np.maximum(cos, np.float32(0.0)), material.ns)
            specular *= n_dot_l > 0.0  # no highlight on the unlit side
            if light.type == "point":
                specular *= f_att
        if light.type == "point":
            n_dot_l = n_dot_l * f_att
        add_light(total, diffuse_color, n_dot_l, specular, light, material)
    return np.minimum(total, np.float32(1.0), out=total)  # every term is >= 0
