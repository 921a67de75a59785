"""Rigorous per-triangle bounds on the error of flat and Gouraud shading against Phong
shading of the same illumination model and the same interpolation.

Phong's intensity over a triangle is a function ``F(N, P, Od)`` of the interpolated normal
``N`` (renormalized), the surface point ``P`` and the diffuse colour ``Od``, each moving in a
convex set: the hull of the corner normals, the triangle and the hull of the corner colours.
A ``Jet`` bounds a term of ``F`` along any straight path through those sets by *displacement
variables* ``z = (a, b, o)``: how far the raw normal, the point (world units) and the colour
move, ``|N' |``, ``|P'|`` and ``|Od'|``.

- First order: ``|g(x) - g(c)| <= d1 . z + jump`` from the centroid ``c`` with z at most
  the triangle's ``spread`` (``Spread``: the corners' largest distance from their mean in
  each variable), which bounds flat shading: its value against Phong's at the centroid,
  plus that deviation.
- Second order: ``|g''| <= z^T d2 z``. Gouraud's value at a point ``x`` with weights
  ``lambda`` is ``sum lambda_i F(v_i)``, and ``F(v_i) = F(x) + F'(x)(v_i - x) + R_i`` with
  the first-order terms summing to zero, so its error is at most
  ``1/2 sum lambda_i z_i^T d2 z_i <= 1/2 spread^T d2 spread`` (Cauchy-Schwarz over the
  weights, and ``sum lambda_i |v_i - x|^2 <= max |v_i - c|^2``). Where a term has a kink or a
  jump (the terminator's ``max(N.L, 0)`` and its gate on the highlight, the attenuation's
  ``min(1, ...)``) its second-order bound is infinite and the first-order one, twice the
  deviation, holds instead; the terms are bounded one by one, as Gouraud's interpolation is
  linear.

Arrays are (n,) over the triangles (scalars where a bound is the same for all, such as
zero for a directional light's point derivatives); inf marks a bound that does not hold.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from polyshade_cli.conventions import dot3
from polyshade_cli.scene.model import Light, Material
from polyshade_cli.shading.illumination import Lighting, attenuation

Array = np.ndarray | float

UNIT_CURVE = 2.0 / np.sqrt(3.0)
"""``|u''| <= UNIT_CURVE |w'|^2 / |w|^2`` for ``u = w / |w|`` with ``w`` affine: the
normalized normal and the directions to a light or the eye along a straight path."""

COSINE_SLACK = 8e-6
"""How far a cosine the kernels compute in float32 (an interpolated, renormalised normal
dotted with L, H or R) may lie from its exact value: the ranges that decide the
terminator's gate, the diffuse ramp and the power's kink are widened by it, so that a face
lit exactly at grazing (N.L = 0 in float64, noise of either sign at the pixels) is not
taken for one side of it."""

PAIRS = ((0, 0), (1, 1), (2, 2), (0, 1), (0, 2), (1, 2))
"""The index pairs of ``Jet.d2``'s coefficients: ``z_j z_k`` for each (j, k)."""

ZERO2 = (0.0,) * 6


@dataclass(frozen=True)
class Jet:
    """Bounds on a function ``g`` over a triangle (see the module docstring).

    top : sup |g|; d1 : coefficients of ``a, b, o`` bounding |g'|; d2 : coefficients of
    the products ``PAIRS`` bounding |g''|; jump : a discontinuity's largest step (the
    second-order bound is void where it is positive).
    """

    top: Array
    d1: tuple[Array, Array, Array] = (0.0, 0.0, 0.0)
    d2: tuple[Array, ...] = ZERO2
    jump: Array = 0.0


@dataclass(frozen=True)
class Spread:
    """Each triangle's largest corner distance (n,) from the corners' mean: of the raw
    normals (``normal``), of the world corners (``point``) and of the diffuse colours
    (``color``, 0 without vertex colours)."""

    normal: np.ndarray
    point: np.ndarray
    color: Array

    @property
    def z(self) -> tuple[Array, Array, Array]:
        """The displacement variables' bounds ``(a, b, o)``."""
        return self.normal, self.point, self.color


def scaled(g: Jet, w: Array) -> Jet:
    """The bounds of ``w g`` (``w`` a weight, any sign)."""
    w = np.abs(w)
    return Jet(top=g.top * w, d1=tuple(c * w for c in g.d1), d2=tuple(c * w for c in g.d2),
               jump=g.jump * w)


def added(f: Jet, g: Jet) -> Jet:
    """The bounds of ``f + g``."""
    return Jet(top=f.top + g.top, d1=tuple(x + y for x, y in zip(f.d1, g.d1, strict=True)),
               d2=tuple(x + y for x, y in zip(f.d2, g.d2, strict=True)), jump=f.jump + g.jump)


def square(d1: tuple[Array, Array, Array]) -> tuple[Array, ...]:
    """The coefficients of ``(d1 . z)^2`` over ``PAIRS``."""
    return tuple(d1[j] * d1[k] * (1.0 if j == k else 2.0) for j, k in PAIRS)


def product(f: Jet, g: Jet) -> Jet:
    """The bounds of ``f g``, and of ``u . v`` for unit vectors (tops 1):
    ``(fg)'' = f''g + 2f'g' + fg''``."""
    cross = tuple(2.0 * f.d1[j] * g.d1[j] if j == k
                  else 2.0 * (f.d1[j] * g.d1[k] + f.d1[k] * g.d1[j]) for j, k in PAIRS)
    return Jet(top=f.top * g.top,
               d1=tuple(x * g.top + f.top * y for x, y in zip(f.d1, g.d1, strict=True)),
               d2=tuple(x * g.top + c + f.top * y
                        for x, c, y in zip(f.d2, cross, g.d2, strict=True)),
               jump=f.jump * g.top + f.top * g.jump)


def deviation(g: Jet, spread: Spread) -> Array:
    """A bound on ``|g(x) - g(c)|`` over the triangle, ``c`` its centroid."""
    return sum(c * z for c, z in zip(g.d1, spread.z, strict=True)) + g.jump


def curvature(g: Jet, spread: Spread) -> Array:
    """Half the second-order form at the spread: the bound on Gouraud's error of ``g``
    (inf where ``g`` jumps)."""
    z = spread.z
    half = 0.5 * sum(c * z[j] * z[k] for c, (j, k) in zip(g.d2, PAIRS, strict=True))
    # NaN: an infinite coefficient (a kink) times a zero spread, void as the kink is
    return np.where((np.asarray(g.jump) > 0.0) | np.isnan(half), np.inf, half)


def unit_direction(first: Array, variable: int) -> Jet:
    """The bounds of ``w / |w|`` for ``w`` affine along the path, moving by one unit of the
    displacement ``variable`` (0: the raw normal, 1: the point) per unit of path, ``first``
    being ``1 / min |w|`` (a direction to a light or the eye: ``1 / distance``)."""
    d1 = [0.0, 0.0, 0.0]
    d1[variable] = first
    d2 = list(ZERO2)
    d2[variable] = UNIT_CURVE * first * first
    return Jet(top=1.0, d1=tuple(d1), d2=tuple(d2))


def halfway(to_light: Jet, to_viewer: Jet, shortest: Array) -> Jet:
    """The bounds of ``H = S / |S|``, ``S = L + V``, with ``|S| >= shortest``:
    ``|H'| <= |S'| / |S|`` and ``|H''| <= |S''| / |S| + UNIT_CURVE |S'|^2 / |S|^2`` (of
    ``H'' = (S'' - H (H.S''))/|S| - 2 H' (H.S')/|S| - H (H'.S')/|S|``, the last term
    along H and the others across it)."""
    d1 = tuple(x + y for x, y in zip(to_light.d1, to_viewer.d1, strict=True))
    d2 = tuple(x + y for x, y in zip(to_light.d2, to_viewer.d2, strict=True))
    scale = 1.0 / shortest
    return Jet(top=1.0, d1=tuple(c * scale for c in d1),
               d2=tuple(c * scale + UNIT_CURVE * s * scale * scale
                        for c, s in zip(d2, square(d1), strict=True)))


def value_range(cosine: Jet, value: np.ndarray, spread: Spread
                ) -> tuple[np.ndarray, np.ndarray]:
    """The range (lo, hi) a cosine may take over the triangle, from its ``value`` at the
    centroid, widened by ``COSINE_SLACK``."""
    reach = deviation(cosine, spread) + COSINE_SLACK
    return value - reach, value + reach


def where(mask: np.ndarray, f: Jet, g: Jet) -> Jet:
    """``f``'s bounds where ``mask`` (n,), ``g``'s elsewhere."""
    def pick(x: Array, y: Array) -> Array:
        if x is y or (isinstance(x, float) and isinstance(y, float) and x == y):
            return x  # the same bound either way: no (n,) array
        return np.where(mask, x, y)

    return Jet(top=pick(f.top, g.top), d1=tuple(map(pick, f.d1, g.d1)),
               d2=tuple(map(pick, f.d2, g.d2)), jump=pick(f.jump, g.jump))


def kinked(g: Jet) -> Jet:
    """``g``'s first-order bounds, with no second-order one (a kink)."""
    return Jet(top=g.top, d1=g.d1, d2=(np.inf,) * 6, jump=g.jump)


def ramp(cosine: Jet, lo: np.ndarray, hi: np.ndarray) -> Jet:
    """The bounds of ``max(c, 0)`` for a cosine ``c`` in [lo, hi]: zero, ``c`` itself, or
    kinked where the range holds 0 (the terminator crosses the triangle)."""
    zero = Jet(top=0.0)
    lit = Jet(top=np.clip(hi, 0.0, 1.0), d1=cosine.d1, d2=cosine.d2)
    return where(hi <= 0.0, zero, where(lo > 0.0, lit, kinked(lit)))


def powered(cosine: Jet, lo: np.ndarray, hi: np.ndarray, ns: float, spread: Spread) -> Jet:
    """The bounds of ``max(c, 0)^ns`` for a cosine ``c`` in [lo, hi] (clipped to [-1, 1]),
    by the chain rule with the power's first and second derivatives over the range;
    kinked where 0 is in range and ns < 2, by Hoelder (``|x^ns - y^ns| <= |x - y|^ns``)
    where ns < 1 and the slope is unbounded."""
    if ns == 0.0:  # x^0 = 1 everywhere (``illumination.power``)
        return Jet(top=1.0)
    lo, hi = np.clip(lo, -1.0, 1.0), np.clip(hi, -1.0, 1.0)
    base, peak = np.maximum(lo, 0.0), np.maximum(hi, 0.0)
    with np.errstate(divide="ignore", invalid="ignore"):
        slope = ns * np.maximum(base ** (ns - 1.0), peak ** (ns - 1.0))
        bend = abs(ns * (ns - 1.0)) * np.maximum(base ** (ns - 2.0), peak ** (ns - 2.0))
    top = peak ** ns
    smooth = Jet(top=top, d1=tuple(slope * c for c in cosine.d1),
                 d2=tuple(slope * c + bend * s
                          for c, s in zip(cosine.d2, square(cosine.d1), strict=True)))
    out = where((lo <= 0.0) & (ns < 2.0), kinked(smooth), smooth)
    if ns < 1.0:
        # both ends computed in float32: each may be off by the slack
        hoelder = Jet(top=top, d2=(np.inf,) * 6,
                      jump=np.minimum((deviation(cosine, spread) + 2.0 * COSINE_SLACK) ** ns,
                                      top))
        out = where(base <= 0.0, hoelder, out)
    return where(hi <= 0.0, Jet(top=0.0), out)


def gated(specular: Jet, lo_diffuse: np.ndarray, hi_diffuse: np.ndarray) -> Jet:
    """The specular term's bounds under its gate ``N.L > 0``: itself where the diffuse
    cosine's range is positive, zero where it is not, a jump of its top where the gate may
    switch over the triangle."""
    switch = Jet(top=specular.top, d2=(np.inf,) * 6, jump=specular.top)
    return where(lo_diffuse > 0.0, specular,
                 where(hi_diffuse <= 0.0, Jet(top=0.0), switch))


def attenuation_jet(light: Light, near: np.ndarray, far: np.ndarray) -> Jet:
    """The bounds of a point light's ``f_att = min(1, 1 / p(d))``, ``p(d) = a0 + a1 d +
    a2 d^2``, over points at distances in [near, far] from the light: ``|d'| <= b`` and
    ``|d''| <= b^2 / d`` along the path, ``(1/p)' = -p'/p^2``,
    ``(1/p)'' = (2 p'^2 - p p'') / p^3``; kinked where p crosses 1."""
    a0, a1, a2 = light.attenuation
    if a1 == 0.0 and a2 == 0.0:
        return Jet(top=float(np.minimum(1.0, 1.0 / a0)) if a0 > 0.0 else 1.0)
    p_near, p_far = a0 + a1 * near + a2 * near * near, a0 + a1 * far + a2 * far * far
    slope_p = a1 + 2.0 * a2 * far
    low = np.maximum(p_near, 1.0)  # where f_att < 1, p > 1
    with np.errstate(divide="ignore"):
        first = slope_p / (low * low)
        second = ((2.0 * slope_p * slope_p + 2.0 * a2 * p_far) / (low * low * low)
                  + first / near)
    smooth = Jet(top=np.minimum(1.0, attenuation(light, near)), d1=(0.0, first, 0.0),
                 d2=(0.0, second, 0.0, 0.0, 0.0, 0.0))
    constant = Jet(top=1.0)
    return where(p_far <= 1.0, constant, where(p_near >= 1.0, smooth, kinked(smooth)))


@dataclass(frozen=True)
class Patches:
    """What the bounds need of each of n triangles.

    corners : (corner, component, n) world corners; centroid : (3, n) their means;
    plane : (3, n) unit geometric normals (zero for zero-area faces); normal : (3, n) the
    unit mean of the corner normals (turned for back faces); shortest_normal : (n,) a lower
    bound on the raw interpolated normal's length over the triangle (0 where it may
    vanish); spread : the displacements' bounds; color_top : the largest diffuse colour
    component (scalar or (n,)); colors : (3, n) the diffuse colour at the centroid, or
    (3,).
    """

    corners: np.ndarray
    centroid: np.ndarray
    plane: np.ndarray
    normal: np.ndarray
    shortest_normal: np.ndarray
    spread: Spread
    color_top: Array
    colors: np.ndarray


def distances(point: np.ndarray, patches: Patches) -> tuple[np.ndarray, np.ndarray,
                                                             np.ndarray]:
    """The distances (n,) from a world ``point`` (3,) to each triangle's centroid, and
    bounds on the nearest and farthest of its points: the larger of the distance to its
    plane and the centroid's less the reach, and the farthest corner."""
    offset = np.asarray(point, dtype=np.float64)[:, None] - patches.centroid  # (3, n)
    distance = np.sqrt(dot3(offset, offset))
    nearest = np.maximum(np.abs(dot3(patches.plane, offset)),
                         distance - patches.spread.point)
    column = np.asarray(point, dtype=np.float64)[:, None]
    farthest = np.sqrt(np.max([dot3(column - p, column - p) for p in patches.corners],
                              axis=0))
    return distance, nearest, farthest


def inverse(x: np.ndarray) -> np.ndarray:
    """``1 / x`` for x > 0, inf elsewhere."""
    with np.errstate(divide="ignore"):
        return np.where(x > 0.0, 1.0 / x, np.inf)


def sharpened(cosine: Jet, value: np.ndarray, spread: Spread
              ) -> tuple[Jet, np.ndarray, np.ndarray]:
    """A cosine ``n . U`` of unit vectors with its slope bound scaled by the largest sine
    between them over the triangle, and its range (lo, hi) from that: ``n'`` is normal to
    ``n`` and ``U'`` to ``U``, so ``|c'| <= sin(n, U) (|n'| + |U'|)``."""
    lo, hi = value_range(cosine, value, spread)
    least = np.where(lo > 0.0, lo, np.where(hi < 0.0, -hi, 0.0))
    sine = np.sqrt(1.0 - np.minimum(least, 1.0) ** 2)
    out = Jet(top=cosine.top, d1=tuple(c * sine for c in cosine.d1), d2=cosine.d2,
              jump=cosine.jump)
    return (out, *value_range(out, value, spread))


def term_jets(patches: Patches, to_viewer: np.ndarray, eye: np.ndarray | None,
              lighting: Lighting, material: Material) -> list[Jet]:
    """The bounds of each term of the illumination model over each triangle: the ambient
    term, then each light's diffuse and specular terms, in intensity (the largest of the
    RGB channels' weights). ``to_viewer`` (3, n) or (3,) is V at the centroids, ``eye``
    the camera's position (None for an orthographic viewer)."""
    spread = patches.spread
    color = Jet(top=patches.color_top, d1=(0.0, 0.0, 1.0))
    normal = unit_direction(inverse(patches.shortest_normal), 0)
    viewer = Jet(top=1.0) if eye is None else unit_direction(
        inverse(distances(eye, patches)[1]), 1)
    terms = [scaled(color, material.ka * float(np.max(lighting.ambient)))]
    centroid, n = patches.centroid, patches.normal
    v = np.asarray(to_viewer, dtype=np.float64).reshape(3, -1)
    for light in lighting.lights:
        intensity = np.asarray(light.color, dtype=np.float64)
        if light.type == "directional":
            to_light = np.asarray(light.vector, dtype=np.float64)[:, None]
            light_jet, fall_off = Jet(top=1.0), Jet(top=1.0)
        else:
            position = np.asarray(light.vector, dtype=np.float64)
            distance, nearest, farthest = distances(position, patches)
            to_light = (position[:, None] - centroid) / np.maximum(distance, 1e-300)
            light_jet = unit_direction(inverse(nearest), 1)
            fall_off = attenuation_jet(light, nearest, farthest)
        diffuse_cosine, lo_d, hi_d = sharpened(product(normal, light_jet), dot3(n, to_light),
                                               spread)
        diffuse = product(color, product(fall_off, ramp(diffuse_cosine, lo_d, hi_d)))
        terms.append(scaled(diffuse, material.kd * float(intensity.max())))
        if material.ks == 0.0:
            continue
        if lighting.specular_model == "phong":  # R.V = 2 (N.L)(N.V) - L.V
            view_cosine = product(normal, viewer)
            cosine = added(scaled(product(diffuse_cosine, view_cosine), 2.0),
                           product(light_jet, viewer))
            value = 2.0 * dot3(n, to_light) * dot3(n, v) - dot3(to_light, v)
        else:
            sum_lv = to_light + v
            length = np.sqrt(dot3(sum_lv, sum_lv))
            shortest = length - deviation(added(light_jet, viewer), spread)
            with np.errstate(divide="ignore", invalid="ignore"):
                half = halfway(light_jet, viewer, np.where(shortest > 0.0, shortest, 0.0))
                value = dot3(n, sum_lv) / length
            cosine = product(normal, half)
        if lighting.specular_model == "phong":
            lo_s, hi_s = value_range(cosine, value, spread)
        else:
            cosine, lo_s, hi_s = sharpened(cosine, value, spread)
        specular = gated(powered(cosine, lo_s, hi_s, material.ns, spread), lo_d, hi_d)
        weight = material.ks * float((np.asarray(material.specular_color) * intensity).max())
        terms.append(scaled(product(fall_off, specular), weight))
    return terms


FLOAT32_UNIT = 2.0 ** -24
"""float32's unit roundoff."""


def rounding_margin(lighting: Lighting, material: Material, color_top: float) -> float:
    """What float32 arithmetic may add to the difference between two methods' colours (full
    intensity 1): each term's rounding relative to its largest value, 32 units for the
    ambient and diffuse terms (the cosine's dot products, the normalisations, the products
    by the weights) and ``8 (1 + ns)`` for the specular term, whose power multiplies its
    base's relative error by ``ns`` (measured: about ``5 ns`` units at ns = 1000), over the
    sum of the terms' largest values: a bright light makes rounding noise visible.
    ``color_top`` is the largest diffuse colour component."""
    ambient = material.ka * float(np.max(lighting.ambient)) * color_top
    diffuse = sum(material.kd * float(np.max(light.color)) * color_top
                  for light in lighting.lights)
    specular = sum(material.ks * float(np.max(np.asarray(material.specular_color)
                                              * np.asarray(light.color)))
                   for light in lighting.lights)
    return FLOAT32_UNIT * (32.0 * (ambient + diffuse) + 8.0 * (1.0 + material.ns) * specular
                           + 16.0)


def phong_variation(terms: list[Jet], spread: Spread) -> Array:
    """A bound (n,) on how far Phong's colour over each triangle may lie from its value at
    the centroid (clamping at 1 can only shrink it). Flat shading's error is at most its
    colour's distance from Phong's at the centroid plus this."""
    return not_a_number_as_inf(sum(deviation(t, spread) for t in terms))


def not_a_number_as_inf(bound: Array) -> np.ndarray:
    """``bound`` with NaN (a zero times an infinite coefficient) read as inf."""
    bound = np.asarray(bound, dtype=np.float64)
    return np.where(np.isnan(bound), np.inf, bound)


def gouraud_bound(terms: list[Jet], spread: Spread, centre: np.ndarray,
                  shift: Array) -> np.ndarray:
    """The largest error (n,) of Gouraud shading against Phong's over each triangle, from
    Phong's colours at the centroid ``centre`` (3, n): each term's second-order bound or
    twice its deviation, whichever is smaller, where no channel can reach the clamp at 1;
    twice the whole deviation elsewhere (``min(x, 1)`` is 1-Lipschitz).

    ``shift`` bounds how far Phong's surface point may lie from the point the interpolation
    weights give (world units: screen-space weights under a perspective camera, see
    ``point_shift``): the second-order bound pays each term's point slope times it.
    """
    deviations = [deviation(t, spread) for t in terms]
    reach = sum(deviations)
    with np.errstate(invalid="ignore"):
        second = sum(np.minimum(2.0 * d, curvature(t, spread) + t.d1[1] * shift)
                     for t, d in zip(terms, deviations, strict=True))
    unclamped = centre.max(axis=0) + reach < 1.0
    return not_a_number_as_inf(np.where(unclamped, second, 2.0 * reach))


def point_shift(depths: np.ndarray, reach: np.ndarray) -> np.ndarray:
    """A bound (n,) on the distance between the point the screen-space weights give and the
    true surface point under a pixel, for triangles with corner view depths ``depths``
    (3, n) and corners within ``reach`` (n,) of their centroid: perspective-correct weights
    ``mu_i = (lambda_i / w_i) / sum(lambda_j / w_j)`` differ from ``lambda`` by at most
    ``2 (r - 1) / (1 + sqrt r)^2`` in sum, r = max w / min w (the sum is twice the weight
    moved between two groups of corners, whose depths are within that ratio; over one
    edge, ``t (1 - t) (r - 1) / (1 + (r - 1) t)`` at most), each weight difference moving
    the point by at most the reach. Infinite for triangles reaching behind the eye."""
    near, far = depths.min(axis=0), depths.max(axis=0)
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = far / near
        return np.where(near > 0.0, reach * 2.0 * (ratio - 1.0) / (1.0 + np.sqrt(ratio)) ** 2,
                        np.inf)
