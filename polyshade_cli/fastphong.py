"""Fast Phong shading (Bishop & Weimer 1986): the mathematics, as array functions.

Over a triangle the Phong-interpolated normal is affine in screen space,
``N(x, y) = A x + B y + C`` with (x, y) in pixels from the triangle's centroid (so C is the mean
of the vertex normals). For a constant unit vector U (the light direction L, or the halfway
vector H) the cosine ``U.N / |N|`` is

    (a x + b y + c) / sqrt(d x^2 + e x y + f y^2 + g x + h y + i)

with a = U.A, b = U.B, c = U.C, d = A.A, e = 2 A.B, f = B.B, g = 2 A.C, h = 2 B.C, i = C.C,
and its second-order Taylor expansion about the centroid is the quadratic

    T5 x^2 + T4 x y + T3 y^2 + T2 x + T1 y + T0

(``taylor_coefficients``; T5 with the corrected numerator 3 c g^2, not the widely copied
3 i g^2). The expansion diverges where the vertex normals spread widely (|N| shrinks, i -> 0),
so every triangle's error is estimated at set-up (``taylor_error``) and the kernel falls back
to exact Phong where it exceeds the tolerance.

Arrays of coefficients are (N, 6) in the order T0..T5, one row per triangle; offsets at which
they are evaluated are (..., N), the triangle axis last (so sample points can be stacked in
front); coordinates are pixels, y down.
"""

from __future__ import annotations

import numpy as np

MIN_NORMAL_LENGTH2 = 1e-6  # i = |C|^2 below this: the expansion point has no direction
MIN_AREA_PX2 = 1e-9  # |twice the screen area| below this: A and B are undefined

# Sample points of the error estimate, as barycentric coordinates: the corners, the edge
# midpoints, the centroid and the midpoints between the centroid and the corners.
SAMPLE_BARYCENTRICS = np.array([
    [1, 0, 0], [0, 1, 0], [0, 0, 1],
    [0.5, 0.5, 0], [0, 0.5, 0.5], [0.5, 0, 0.5],
    [1 / 3, 1 / 3, 1 / 3],
    [2 / 3, 1 / 6, 1 / 6], [1 / 6, 2 / 3, 1 / 6], [1 / 6, 1 / 6, 2 / 3],
])


def affine_normals(xy: np.ndarray, normals: np.ndarray
                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Solve ``N_k = A x_k + B y_k + C`` for each triangle, (x, y) from its centroid.

    Parameters
    ----------
    xy : (N, 3, 2) float64 screen positions of the corners (pixels).
    normals : (N, 3, 3) float64 corner normals.

    Returns
    -------
    A, B, C : (N, 3) float64 (zero A, B where the triangle has no area).
    origin : (N, 2) float64 centroid in screen space.
    area2 : (N,) float64 twice the signed screen area D.
    """
    origin = xy.mean(axis=1)
    (x1, y1), (x2, y2), (x3, y3) = (xy[:, k].T for k in range(3))
    n1, n2, n3 = normals[:, 0], normals[:, 1], normals[:, 2]
    area2 = (x2 - x1) * (y3 - y1) - (x3 - x1) * (y2 - y1)
    usable = np.abs(area2) > MIN_AREA_PX2
    inv = np.where(usable, 1.0 / np.where(usable, area2, 1.0), 0.0)
    a = ((y2 - y3)[:, None] * n1 + (y3 - y1)[:, None] * n2 + (y1 - y2)[:, None] * n3)
    b = ((x3 - x2)[:, None] * n1 + (x1 - x3)[:, None] * n2 + (x2 - x1)[:, None] * n3)
    return a * inv[:, None], b * inv[:, None], normals.mean(axis=1), origin, area2


def radicand(a: np.ndarray, b: np.ndarray, c: np.ndarray) -> np.ndarray:
    """(N, 6) float64 coefficients d, e, f, g, h, i of |A x + B y + C|^2 for (N, 3) A, B, C."""
    dot = np.einsum
    return np.stack([dot("nk,nk->n", a, a), 2 * dot("nk,nk->n", a, b), dot("nk,nk->n", b, b),
                     2 * dot("nk,nk->n", a, c), 2 * dot("nk,nk->n", b, c),
                     dot("nk,nk->n", c, c)], axis=1)


def taylor_coefficients(numerator: np.ndarray, radicand_coeffs: np.ndarray) -> np.ndarray:
    """T0..T5 (N, 6) float64 of ``(a x + b y + c) / sqrt(d x^2 + e x y + f y^2 + g x + h y + i)``
    expanded to second degree about (0, 0).

    Parameters
    ----------
    numerator : (N, 3) a, b, c.
    radicand_coeffs : (N, 6) d, e, f, g, h, i (from ``radicand``); i must be > 0.
    """
    a, b, c = numerator.T
    d, e, f, g, h, i = radicand_coeffs.T
    s = np.sqrt(i)
    return np.stack([
        c / s,
        (2 * b * i - c * h) / (2 * i * s),
        (2 * a * i - c * g) / (2 * i * s),
        (3 * c * h * h - 4 * c * f * i - 4 * b * h * i) / (8 * i * i * s),
        (3 * c * g * h - 2 * c * e * i - 2 * b * g * i - 2 * a * h * i) / (4 * i * i * s),
        (3 * c * g * g - 4 * c * d * i - 4 * a * g * i) / (8 * i * i * s),
    ], axis=1)


def evaluate(t: np.ndarray, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """The quadratics ``t`` (N, 6) at offsets ``x``, ``y`` (..., N) from their origins."""
    t0, t1, t2, t3, t4, t5 = (t[:, k] for k in range(6))
    return t0 + x * (t2 + t5 * x + t4 * y) + y * (t1 + t3 * y)


def exact_cosine(numerator: np.ndarray, radicand_coeffs: np.ndarray, x: np.ndarray,
                 y: np.ndarray) -> np.ndarray:
    """The exact ``U.N / |N|`` (..., N) at offsets ``x``, ``y`` (..., N)."""
    a, b, c = (numerator[:, k] for k in range(3))
    d, e, f, g, h, i = (radicand_coeffs[:, k] for k in range(6))
    q = d * x * x + e * x * y + f * y * y + g * x + h * y + i
    return (a * x + b * y + c) / np.sqrt(np.maximum(q, 1e-300))


def sample_offsets(xy: np.ndarray, origin: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Offsets (S, N) from the centroid of the ``SAMPLE_BARYCENTRICS`` points of triangles
    ``xy`` (N, 3, 2)."""
    rel = xy - origin[:, None, :]  # corners relative to the centroid, (N, 3, 2)
    w = SAMPLE_BARYCENTRICS[:, :, None]  # (S, 3, 1); written out, not a thin BLAS product
    return tuple(sum(w[:, k] * rel[:, k, axis] for k in range(3)) for axis in (0, 1))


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
