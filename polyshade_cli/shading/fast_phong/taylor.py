"""Fast Phong shading (Bishop & Weimer 1986): the mathematics, as array functions.

Over a triangle the Phong-interpolated normal is affine in screen space. Written in the
screen-space barycentrics of corners 1 and 2, shifted so the centroid is the origin
(x = b1 - 1/3, y = b2 - 1/3, ``barycentric_normals``), it is ``N(x, y) = A x + B y + C`` with
A = N1 - N0, B = N2 - N0 and C the mean of the vertex normals. For a constant unit vector U
(the light direction L, or the halfway vector H) the cosine ``U.N / |N|`` is

    (a x + b y + c) / sqrt(d x^2 + e x y + f y^2 + g x + h y + i)

with a = U.A, b = U.B, c = U.C, d = A.A, e = 2 A.B, f = B.B, g = 2 A.C, h = 2 B.C, i = C.C,
and its second-order Taylor expansion about the centroid is the quadratic

    T5 x^2 + T4 x y + T3 y^2 + T2 x + T1 y + T0

(``taylor_coefficients``; T5 with the corrected numerator 3 c g^2, not the widely copied
3 i g^2). The text expands in pixel offsets; a Taylor polynomial commutes with an affine
change of variables, so the quadratic is the same function of the pixel, and ``pixel_form``
rewrites it in pixel offsets for the scan-line (forward-difference) evaluation. The
barycentric variables need no screen area (no division by a sliver's D) and are already in
the visibility buffer. The expansion diverges where the vertex normals spread widely (|N|
shrinks, i -> 0), so the remainder is bounded from the spread of the normals
(``taylor_error_bound``), and the kernel falls back to exact Phong where the error may exceed
the tolerance.

Arrays are component-major with the triangle axis last: vectors (3, N), coefficients (6, N) in
the order T0..T5, offsets at which they are evaluated (..., N) (so sample points stack in
front).
"""

from __future__ import annotations

import numpy as np

from polyshade_cli.conventions import dot3

MIN_NORMAL_LENGTH2 = 1e-6  # i = |C|^2 below this: the expansion point has no direction
MIN_AREA_PX2 = 1e-9  # |twice the screen area| below this (a drawn triangle has >= 2^-16)

# Sample points of the error estimate, as barycentric coordinates: the corners, the edge
# midpoints, the centroid and the midpoints between the centroid and the corners.
SAMPLE_BARYCENTRICS = np.array([
    [1, 0, 0], [0, 1, 0], [0, 0, 1],
    [0.5, 0.5, 0], [0, 0.5, 0.5], [0.5, 0, 0.5],
    [1 / 3, 1 / 3, 1 / 3],
    [2 / 3, 1 / 6, 1 / 6], [1 / 6, 2 / 3, 1 / 6], [1 / 6, 1 / 6, 2 / 3],
])
# ... and as offsets (x, y) = (b1 - 1/3, b2 - 1/3), (S,) each
SAMPLE_X, SAMPLE_Y = SAMPLE_BARYCENTRICS[:, 1] - 1 / 3, SAMPLE_BARYCENTRICS[:, 2] - 1 / 3


def barycentric_normals(normals: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A, B, C (3, N) of ``N(x, y) = A x + B y + C``, x = b1 - 1/3 and y = b2 - 1/3, for
    corner normals ``normals`` (3, 3, N) (corner, component, triangle)."""
    n0, n1, n2 = normals
    return n1 - n0, n2 - n0, (n0 + n1 + n2) / 3.0


def radicand(a: np.ndarray, b: np.ndarray, c: np.ndarray) -> np.ndarray:
    """(6, N) float64 coefficients d, e, f, g, h, i of |A x + B y + C|^2 for (3, N) A, B, C."""
    return np.stack([dot3(a, a), 2 * dot3(a, b), dot3(b, b), 2 * dot3(a, c), 2 * dot3(b, c),
                     dot3(c, c)])


def taylor_coefficients(numerator: np.ndarray, radicand_coeffs: np.ndarray) -> np.ndarray:
    """T0..T5 (6, N) float64 of ``(a x + b y + c) / sqrt(d x^2 + e x y + f y^2 + g x + h y + i)``
    expanded to second degree about (0, 0).

    Parameters
    ----------
    numerator : (3, N) a, b, c.
    radicand_coeffs : (6, N) d, e, f, g, h, i (from ``radicand``); i must be > 0.
    """
    a, b, c = numerator
    d, e, f, g, h, i = radicand_coeffs
    s = np.sqrt(i)
    r1 = 1.0 / (2 * i * s)
    r2 = r1 / (4 * i)  # 1 / (8 i^2 s)
    return np.stack([
        c / s,
        (2 * b * i - c * h) * r1,
        (2 * a * i - c * g) * r1,
        (3 * c * h * h - 4 * c * f * i - 4 * b * h * i) * r2,
        (3 * c * g * h - 2 * c * e * i - 2 * b * g * i - 2 * a * h * i) * (2 * r2),
        (3 * c * g * g - 4 * c * d * i - 4 * a * g * i) * r2,
    ])


def evaluate(t: np.ndarray, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """The quadratics ``t`` (6, N) at offsets ``x``, ``y`` (..., N) from their origins."""
    t0, t1, t2, t3, t4, t5 = t
    return t0 + x * (t2 + t5 * x + t4 * y) + y * (t1 + t3 * y)


def exact_cosine(numerator: np.ndarray, radicand_coeffs: np.ndarray, x: np.ndarray,
                 y: np.ndarray) -> np.ndarray:
    """The exact ``U.N / |N|`` (..., N) at offsets ``x``, ``y`` (..., N)."""
    a, b, c = numerator
    d, e, f, g, h, i = radicand_coeffs
    q = d * x * x + e * x * y + f * y * y + g * x + h * y + i
    return (a * x + b * y + c) / np.sqrt(np.maximum(q, 1e-300))


def forward_difference(start: np.ndarray, step: np.ndarray, second: np.ndarray, length: int,
                       dtype: type = np.float32) -> np.ndarray:
    """Evaluate quadratics along spans by forward differences, as a scan-line renderer does.

    For each span: ``I_0 = start``, then ``I += dI; dI += second`` per pixel, two additions,
    accumulated in ``dtype`` so that the rounding drift is the real one.

    Parameters
    ----------
    start, step, second : (S,) the value at the span's first pixel, the first forward
        difference there and the (constant) second difference ``2 T5``.
    length : pixels per span.

    Returns
    -------
    (S, length) values along the spans, in ``dtype``.
    """
    increments = np.empty((len(start), length), dtype=dtype)
    if length == 0:
        return increments
    if length > 1:
        increments[:, 1] = step
        increments[:, 2:] = second[:, None]
        # dI_j = step + j second, accumulated; then I_k = start + sum_{j < k} dI_j
        np.cumsum(increments[:, 1:], axis=1, dtype=dtype, out=increments[:, 1:])
    increments[:, 0] = start
    return np.cumsum(increments, axis=1, dtype=dtype)


def drift_bound(start: np.ndarray, step: np.ndarray, second: np.ndarray, length: int,
                dtype: type = np.float32) -> np.ndarray:
    """An upper bound (S,) on ``|forward_difference - exact|`` over spans of ``length``.

    With unit round-off u, the k-th difference carries at most k rounding errors of size
    u |dI|max, and I_k sums k of them plus k roundings of size u |I|max:
    ``err(k) <= u (k^2 |dI|max + 2 k |I|max) + |rounding of the inputs|``, the largest at
    k = length - 1. The inputs' rounding to ``dtype`` adds ``u (|start| + k |step| +
    k^2 |second| / 2)``.
    """
    u = np.finfo(dtype).eps / 2
    k = max(length - 1, 0)
    d_max = np.abs(step) + k * np.abs(second)
    i_max = np.abs(start) + k * np.abs(step) + k * k * np.abs(second) / 2
    return u * (k * k * d_max + 2 * k * i_max + i_max) * 1.01


def taylor_error_bound(spread: np.ndarray) -> np.ndarray:
    """An upper bound (N,) on ``|U.N / |N| - quadratic|`` over a triangle, for any unit U,
    where the affine normal stays within ``spread * |C|`` of C (``spread`` (N,), the
    ``normal_spread``).

    Along the ray from the centroid through a point, N = C + t D with |D| <= spread |C|, and
    ``|C + t D|^-1`` is the generating function of the Legendre polynomials (|P_n| <= 1), so
    the cosine's n-th Taylor term is at most ``2 spread^n``; the terms from the third on sum
    to at most ``2 spread^3 / (1 - spread)``. Infinite where spread >= 1 (no convergence).
    """
    spread = np.asarray(spread, dtype=np.float64)
    with np.errstate(divide="ignore"):
        return np.where(spread < 1.0, 2.0 * spread ** 3 / np.maximum(1.0 - spread, 0.0),
                        np.inf)


def normal_spread(normals: np.ndarray, c: np.ndarray) -> np.ndarray:
    """The largest ``|N_k - C| / |C|`` (N,) over the corner normals ``normals`` (3, 3, N) of
    each triangle and their mean ``c`` (3, N): the affine normal is within this relative
    distance of C everywhere on the triangle (it is affine, so its extremes are corners)."""
    largest = np.maximum.reduce([dot3(n - c, n - c) for n in normals])
    return np.sqrt(largest / np.maximum(dot3(c, c), 1e-300))


def turn_bound(offset: np.ndarray, distance: np.ndarray) -> np.ndarray:
    """The largest angle (radians, shape of the broadcast inputs) between the directions from
    a fixed point at ``distance`` to points within ``offset`` of its foot (both (N,) or
    scalars): ``asin(offset / distance)``, or pi where the points may reach the fixed point.
    Also bounds the chord between the unit vectors."""
    ratio = np.asarray(offset, dtype=np.float64) / np.maximum(distance, 1e-300)
    return np.where(ratio < 1.0, np.arcsin(np.minimum(ratio, 1.0)), np.pi)


def pixel_form(t: np.ndarray, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """The quadratics ``t`` (6, N) of the barycentric offsets rewritten in pixel offsets from
    the screen centroid, (6, N), for triangles with screen corners ``x``, ``y`` (3, N) (pixels;
    all but T0 zero where twice the area is below ``MIN_AREA_PX2``)."""
    t0, t1, t2, t3, t4, t5 = t
    area2 = (x[1] - x[0]) * (y[2] - y[0]) - (x[2] - x[0]) * (y[1] - y[0])
    usable = np.abs(area2) > MIN_AREA_PX2
    inv = np.where(usable, 1.0 / np.where(usable, area2, 1.0), 0.0)
    # the barycentric offsets' rates per pixel: u = ux X + uy Y, v = vx X + vy Y
    ux, uy = (y[2] - y[0]) * inv, (x[0] - x[2]) * inv
    vx, vy = (y[0] - y[1]) * inv, (x[1] - x[0]) * inv
    return np.stack([
        t0,
        t2 * uy + t1 * vy,
        t2 * ux + t1 * vx,
        t5 * uy * uy + t4 * uy * vy + t3 * vy * vy,
        2 * t5 * ux * uy + t4 * (ux * vy + uy * vx) + 2 * t3 * vx * vy,
        t5 * ux * ux + t4 * ux * vx + t3 * vx * vx,
    ])


def evaluate_in_place(t: np.ndarray, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """``evaluate`` for one quadratic per point, ``t`` (6, P) at ``x``, ``y`` (P,), computed in
    ``t``'s own rows (which it overwrites) to spare temporaries on large pixel arrays;
    returns a view of one of them."""
    t3, t4, t5 = t[3], t[4], t[5]
    t5 *= x
    t4 *= y
    t5 += t4
    t5 += t[2]
    t5 *= x  # x (T2 + T5 x + T4 y)
    t3 *= y
    t3 += t[1]
    t3 *= y  # y (T1 + T3 y)
    t5 += t3
    t5 += t[0]
    return t5
