"""Fast Phong mathematics (polyshade_cli.shading.fast_phong.taylor) against independent
references.

Reference numbers are from ../shared/notes/fast-phong-and-illumination.md, sections 1.2, 2.1 and 4.
"""

from __future__ import annotations

from decimal import Decimal, localcontext

import numpy as np
from conftest import examples
from hypothesis import given, settings
from hypothesis import strategies as st

from polyshade_cli.shading.fast_phong import taylor as fp

EIGHT_BIT = 1 / 255


def unit(v: np.ndarray) -> np.ndarray:
    """``v`` (..., 3) scaled to unit length along the last axis."""
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def cosine_coefficients(a, b, c, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Numerator (3, N) ``U.A, U.B, U.C`` and radicand (6, N) of ``U.N / |N|`` for A, B, C
    (3, N) and unit U (3, N)."""
    numerator = np.stack([np.einsum("kn,kn->n", m, u) for m in (a, b, c)])
    return numerator, fp.radicand(a, b, c)


def decimal_taylor(numerator: np.ndarray, radicand: np.ndarray, digits: int = 50) -> np.ndarray:
    """T0..T5 of ``(ax + by + c) / sqrt(dx^2 + exy + fy^2 + gx + hy + i)`` at (0, 0), by central
    finite differences carried out in ``decimal`` at ``digits`` significant digits.

    Parameters
    ----------
    numerator : (3,) a, b, c; converted to ``Decimal`` exactly.
    radicand : (6,) d, e, f, g, h, i.

    Returns
    -------
    (6,) float64 F, dF/dy, dF/dx, d2F/dy2 / 2, d2F/dxdy, d2F/dx2 / 2. Step 1e-15 leaves a
    truncation error ~1e-30 and a rounding error ~1e-20, far below float64 resolution.
    """
    with localcontext() as ctx:
        ctx.prec = digits
        a, b, c = (Decimal(float(v)) for v in numerator)
        d, e, f, g, h, i = (Decimal(float(v)) for v in radicand)

        def big_f(x, y):
            return (a * x + b * y + c) / (d * x * x + e * x * y + f * y * y + g * x + h * y + i
                                          ).sqrt()

        s, z = Decimal("1e-15"), Decimal(0)
        f0 = big_f(z, z)
        fxp, fxm, fyp, fym = big_f(s, z), big_f(-s, z), big_f(z, s), big_f(z, -s)
        fxy = big_f(s, s) - big_f(s, -s) - big_f(-s, s) + big_f(-s, -s)
        t = (f0, (fyp - fym) / (2 * s), (fxp - fxm) / (2 * s), (fyp - 2 * f0 + fym) / (2 * s * s),
             fxy / (4 * s * s), (fxp - 2 * f0 + fxm) / (2 * s * s))
    return np.array([float(v) for v in t])


def random_cosines(rng: np.random.Generator, n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Random A, B (rates 1e-3..1 relative to |C|), C (|C| in [0.5, 2]) and unit U.

    Returns
    -------
    numerator (3, N), radicand (6, N), rate (N,) ``(|A| + |B|) / |C|``.
    """
    c = unit(rng.normal(size=(n, 3))) * rng.uniform(0.5, 2.0, (n, 1))
    a, b = (rng.normal(size=(n, 3)) * 10.0 ** rng.uniform(-3, 0, (n, 1)) for _ in range(2))
    numerator, radicand = cosine_coefficients(a.T, b.T, c.T, unit(rng.normal(size=(n, 3))).T)
    rate = (np.linalg.norm(a, axis=1) + np.linalg.norm(b, axis=1)) / np.linalg.norm(c, axis=1)
    return numerator, radicand, rate


def taylor_matches(t: np.ndarray, reference: np.ndarray, rate: np.ndarray) -> np.ndarray:
    """(6, N) bool: ``t`` within 1e-12 relative, or 1e-12 rate^degree absolute (|F| <= 1, so a
    degree-p coefficient is of order rate^p), of ``reference``."""
    degree = np.array([0, 1, 1, 2, 2, 2])[:, None]
    return np.abs(t - reference) <= 1e-12 * (np.abs(reference) + rate ** degree)


def test_taylor_coefficients_match_a_high_precision_numerical_expansion():
    numerator, radicand, rate = random_cosines(np.random.default_rng(1986), 300)
    reference = np.array([decimal_taylor(p, q) for p, q in zip(numerator.T, radicand.T,
                                                                strict=True)]).T
    t = fp.taylor_coefficients(numerator, radicand)
    assert taylor_matches(t, reference, rate).all()
    # measured: worst |t - reference| / max(|reference|, rate^p) = 1.1e-14

    # The widely copied SWAG T5 (3 i g^2 instead of 3 c g^2) fails the same check.
    a, b, c = numerator
    d, e, f, g, h, i = radicand
    swag = t.copy()
    swag[5] = (3 * i * g * g - 4 * c * d * i - 4 * a * g * i) / (8 * i * i * np.sqrt(i))
    wrong = ~taylor_matches(swag, reference, rate)[5]
    assert wrong.mean() > 0.95  # measured: all 300 wrong, median relative error 1.7


def random_normals(rng: np.random.Generator, n: int, spread: float = 0.2) -> np.ndarray:
    """Unit corner normals (3, 3, N) (corner, component, triangle) scattered about +z by
    ``spread`` (roughly radians)."""
    return unit(np.array([0.0, 0.0, 1.0]) + rng.normal(scale=spread, size=(n, 3, 3))
                ).transpose(1, 2, 0)


def test_barycentric_normals_reproduce_corners_and_centroid():
    normals = random_normals(np.random.default_rng(7), 500)
    a, b, c = fp.barycentric_normals(normals)
    for k, (x, y) in enumerate([(-1, -1), (2, -1), (-1, 2)]):  # corners in 1/3 units
        np.testing.assert_allclose(a * x / 3 + b * y / 3 + c, normals[k], atol=1e-15)
    np.testing.assert_allclose(c, normals.mean(axis=0), atol=1e-15)


def test_pixel_form_is_the_same_quadratic_in_pixel_offsets():
    rng = np.random.default_rng(8)
    x, y = rng.uniform(0, 100, (2, 3, 400))  # screen corners, (3, N)
    t = rng.normal(size=(6, 400))
    p = fp.pixel_form(t, x, y)
    bary = rng.dirichlet(np.ones(3), size=(16, 400)).transpose(0, 2, 1)  # (S, 3, N)
    px, py = (np.einsum("skn,kn->sn", bary, v) for v in (x, y))
    np.testing.assert_allclose(fp.evaluate(p, px - x.mean(axis=0), py - y.mean(axis=0)),
                               fp.evaluate(t, bary[:, 1] - 1 / 3, bary[:, 2] - 1 / 3),
                               rtol=1e-9, atol=1e-9)


def test_taylor_error_is_third_order_about_the_centroid():
    a, b, c = fp.barycentric_normals(random_normals(np.random.default_rng(11), 200))
    u = unit(np.random.default_rng(12).normal(size=(200, 3))).T
    numerator, radicand = cosine_coefficients(a, b, c, u)
    t = fp.taylor_coefficients(numerator, radicand)
    angle = np.linspace(0, 2 * np.pi, 32, endpoint=False)[:, None]
    # radius |A x + B y| ~ 0.05 / 64 against / 128; error = max over a circle (the cubic
    # term is homogeneous, so it cannot vanish on the whole circle)
    base = 0.05 / (np.linalg.norm(a, axis=0) + np.linalg.norm(b, axis=0))
    x, y = (r := base * 2.0 ** -7) * np.cos(angle), r * np.sin(angle)  # (samples, triangles)
    errors = [np.abs(fp.evaluate(t, x * h, y * h) - fp.exact_cosine(numerator, radicand, x * h,
                                                                   y * h)).max(axis=0)
              for h in (2.0, 1.0)]
    ratio = errors[-2] / errors[-1]  # measured 8.000..8.151, median 8.001
    assert ((ratio > 7.5) & (ratio < 8.5)).all()
    assert abs(np.median(ratio) - 8) < 0.05


def table_2_1_error(theta_deg: float, size: float = 10.0, m: int = 60) -> tuple[float, float]:
    """The note's section 2.1 set-up: unit normals tilted theta/2 from +z towards directions 120
    degrees apart, L = N2, expansion about the centroid, both clamped to [0, 1].

    Returns
    -------
    spread (degrees, the largest pairwise angle) and the max abs diffuse error over the
    (m + 1)(m + 2)/2 barycentric grid points (1891 for m = 60), evaluated in pixel offsets
    (``pixel_form``) of a triangle ``size`` pixels across.
    """
    half, phi = np.radians(theta_deg) / 2, np.radians([90.0, 210.0, 330.0])
    normals = np.stack([np.sin(half) * np.cos(phi), np.sin(half) * np.sin(phi),
                        np.full(3, np.cos(half))], axis=1)
    a, b, c = fp.barycentric_normals(normals[:, :, None])
    numerator, radicand = cosine_coefficients(a, b, c, normals[1][:, None])
    t = fp.taylor_coefficients(numerator, radicand)
    bary = np.array([(p, q, m - p - q) for p in range(m + 1) for q in range(m + 1 - p)]) / m
    exact = fp.exact_cosine(numerator, radicand, bary[:, 1:2] - 1 / 3, bary[:, 2:3] - 1 / 3)
    xy = size * np.array([[0.0, 0.0], [1.0, 0.2], [0.3, 1.1]])
    points = bary @ xy - xy.mean(axis=0)
    pixel = fp.pixel_form(t, xy[:, :1], xy[:, 1:])
    approx = fp.evaluate(pixel, points[:, :1], points[:, 1:])  # (samples, 1 triangle)
    error = np.abs(np.clip(approx, 0, 1) - np.clip(exact, 0, 1)).max()
    return float(np.degrees(np.arccos(normals[0] @ normals[1]))), float(error)


def test_taylor_error_grows_with_normal_spread_as_in_the_note():
    # measured: 8.7 deg 3.6e-5, 17.3 deg 5.8e-4, 25.9 deg 2.9e-3, 51.3 deg 0.0476
    # (note: 0.0000, 0.0006, 0.0029, 0.048)
    results = {theta: table_2_1_error(theta) for theta in (10, 20, 30, 60)}
    np.testing.assert_allclose([s for s, _ in results.values()], [8.66, 17.30, 25.91, 51.32],
                               atol=0.01)
    errors = [e for _, e in results.values()]
    assert errors[0] < EIGHT_BIT and errors[1] < EIGHT_BIT and errors[3] > 0.03
    assert errors == sorted(errors)
    np.testing.assert_allclose(errors, [0.0000, 0.0006, 0.0029, 0.048], atol=6e-5, rtol=0.02)
    for theta in (20, 60):  # independent of the triangle's screen size
        assert abs(table_2_1_error(theta, 10.0)[1] - table_2_1_error(theta, 1000.0)[1]) < 1e-9


def span_quadratics(rng: np.random.Generator, count: int, length: int):
    """Random quadratics I_k = s + p k + q k^2 normalised to [0, 1] over k = 0..length-1.

    Returns
    -------
    start, step, second (count,) float64: I_0, I_1 - I_0 and 2 q.
    """
    r = rng.normal(size=(3, count, 1))
    k = np.arange(length) / (length - 1)
    v = r[0] + r[1] * k + r[2] * k * k
    low, span = v.min(axis=1), np.ptp(v, axis=1)
    s, p, q = (r[0, :, 0] - low) / span, r[1, :, 0] / span, r[2, :, 0] / span
    p, q = p / (length - 1), q / (length - 1) ** 2
    return s, p + q, 2 * q


def closed_form(start, step, second, length):
    """``start + k step + second k (k - 1) / 2`` (S, length) in float64."""
    k = np.arange(length, dtype=np.float64)
    start, step, second = (np.asarray(v, dtype=np.float64)[:, None] for v in (start, step, second))
    return start + k * step + second * k * (k - 1) / 2


def test_forward_difference_float64_equals_the_closed_form():
    rng = np.random.default_rng(4)
    for length in (1, 2, 3, 64, 1024, 4096):
        start, step, second = span_quadratics(rng, 50, max(length, 2))
        got = fp.forward_difference(start, step, second, length, dtype=np.float64)
        assert got.dtype == np.float64 and got.shape == (50, length)
        np.testing.assert_allclose(got, closed_form(start, step, second, length),
                                   rtol=1e-9, atol=1e-12)


def test_forward_difference_float32_drift_is_real_and_bounded():
    # worst of 50, measured (note section 4): 64 px 1.7e-6 (1.0e-6), 1024 px 2.7e-5 (1.6e-5),
    # 4096 px 6.2e-5 (7.0e-5); drift_bound is 11..23x (median 54..87x) the measured drift
    rng, worst = np.random.default_rng(5), []
    for length in (64, 1024, 4096):
        start, step, second = (v.astype(np.float32) for v in span_quadratics(rng, 50, length))
        got = fp.forward_difference(start, step, second, length, dtype=np.float32)
        assert got.dtype == np.float32
        drift = np.abs(got - closed_form(start, step, second, length)).max(axis=1)
        assert (drift <= fp.drift_bound(start, step, second, length)).all()
        worst.append(drift.max())
    assert 0 < worst[0] < worst[1] < worst[2]
    assert worst[1] > 1e-6 and worst[2] < EIGHT_BIT
    # the drift is that of two float32 additions per pixel: bit-identical to the scalar loop
    i_k, d_k, expected = start.copy(), step.copy(), np.empty_like(got)
    for k in range(length):
        expected[:, k] = i_k
        i_k, d_k = i_k + d_k, d_k + second
    np.testing.assert_array_equal(got, expected)


finite = st.floats(-1e4, 1e4, allow_nan=False, allow_infinity=False)


@settings(max_examples=examples(300), deadline=None)
@given(corners=st.lists(st.tuples(finite, finite), min_size=3, max_size=3),
       kind=st.sampled_from(["any", "repeat", "collinear"]), t=st.floats(-2, 2))
def test_pixel_form_is_finite_for_any_finite_triangle(corners, kind, t):
    """Forward-difference coefficients stay finite for any finite screen triangle, also
    with repeated or collinear corners."""
    xy = np.array(corners, dtype=float)
    if kind == "repeat":
        xy[2] = xy[0]
    elif kind == "collinear":
        xy[2] = xy[0] + t * (xy[1] - xy[0])
    p = fp.pixel_form(np.ones((6, 1)), xy[:, :1], xy[:, 1:])
    assert np.isfinite(p).all()
    if kind == "repeat":
        assert (p[1:] == 0).all()


def test_taylor_error_bound_holds_and_is_not_vacuous():
    """The Legendre bound 2 s^3 / (1 - s) against the worst error over a dense barycentric
    grid, for random normals and unit vectors, spreads from 0.01 to 0.6."""
    rng = np.random.default_rng(9)
    m = 40
    bary = np.array([(p, q, m - p - q) for p in range(m + 1) for q in range(m + 1 - p)]) / m
    x, y = bary[:, 1:2] - 1 / 3, bary[:, 2:3] - 1 / 3
    for scale in (0.005, 0.02, 0.08, 0.3):
        normals = random_normals(rng, 300, spread=scale)
        a, b, c = fp.barycentric_normals(normals)
        numerator, radicand = cosine_coefficients(a, b, c, unit(rng.normal(size=(300, 3))).T)
        t = fp.taylor_coefficients(numerator, radicand)
        error = np.abs(fp.evaluate(t, x, y) - fp.exact_cosine(numerator, radicand, x, y)
                       ).max(axis=0)
        bound = fp.taylor_error_bound(fp.normal_spread(normals, c))
        assert (error <= bound).all()
        assert (error / bound).max() > 0.05  # measured 0.16-0.27: the order of the truth
    assert np.isinf(fp.taylor_error_bound(np.array([1.0, 2.0]))).all()


def test_turn_bound_is_the_largest_angle():
    rng = np.random.default_rng(10)
    d = unit(rng.normal(size=(2000, 3))) * rng.uniform(0, 1, (2000, 1))  # offsets within 1
    turn = np.arccos(np.clip(unit(np.array([0, 0, 3.0]) - d) @ [0, 0, 1.0], -1, 1))
    assert turn.max() <= fp.turn_bound(np.array(1.0), np.array(3.0)) < turn.max() * 1.05
    assert fp.turn_bound(np.array(3.0), np.array(2.0)) == np.pi
