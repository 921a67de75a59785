"""Fast Phong's per-triangle error bound against the exact model, densely sampled.

The bound (polyshade_cli.shading.fast_phong.bound.error_bound) decides, without sampling,
which triangles the quadratics may shade: it must hold for every point of the triangle, with
point lights (L and f_att vary), a perspective viewer (V varies), specular exponents from 0.5
to 200 and triangles near the terminator. Each example builds one triangle, evaluates the exact
model and the quadratics (with the centroid's L, H and f_att, as the kernel does) on a dense
barycentric grid, and compares the worst difference with the bound.
"""

from __future__ import annotations

import numpy as np
from conftest import examples
from hypothesis import given, settings
from hypothesis import strategies as st

from polyshade_cli.conventions import dot3
from polyshade_cli.scene.model import Light, Material
from polyshade_cli.shading.fast_phong import taylor as fp
from polyshade_cli.shading.fast_phong.bound import Geometry, error_bound
from polyshade_cli.shading.illumination import attenuation

M = 24  # grid divisions: 325 points per triangle
GRID = np.array([(p, q, M - p - q) for p in range(M + 1) for q in range(M + 1 - p)]) / M


def unit(v: np.ndarray) -> np.ndarray:
    """Columns of ``v`` (3, ...) at unit length (zero columns stay zero, as H = 0 when L = -V
    in the kernels)."""
    return v / np.maximum(np.linalg.norm(v, axis=0, keepdims=True), 1e-30)


def worst_error(world, normals, light: Light, eye, material: Material) -> tuple[float, float]:
    """(worst |quadratic - exact| over the grid, bound) for one triangle: world corners
    (3, 3) and unit corner normals (3, 3) (rows are corners), ``eye`` (3,) or None for an
    orthographic viewer looking down -z."""
    world, normals = world[:, :, None], normals[:, :, None]  # (corner, component, 1)
    a, b, c = fp.barycentric_normals(normals)
    radicand = fp.radicand(a, b, c)
    centroid = world.mean(axis=0)  # (3, 1)
    points = np.einsum("sk,kcn->cs", GRID, world)  # (3, S)
    x, y = GRID[:, 1:2] - 1 / 3, GRID[:, 2:3] - 1 / 3  # (S, 1)

    def toward(p):  # L and f_att at points (3, S)
        if light.type == "directional":
            return np.asarray(light.vector, float)[:, None] * np.ones(p.shape[1]), 1.0
        v = np.asarray(light.vector, float)[:, None] - p
        d = np.linalg.norm(v, axis=0)
        return v / d, attenuation(light, d)

    def view(p):
        if eye is None:
            return np.array([0.0, 0.0, 1.0])[:, None] * np.ones(p.shape[1])
        return unit(eye[:, None] - p)

    l_c, f_c = toward(centroid)
    v_c = view(centroid)
    sum_lv = l_c + v_c
    h_c = unit(sum_lv)
    t_d, t_s = (fp.taylor_coefficients(np.stack([dot3(u, m) for m in (a, b, c)]), radicand)
                for u in (l_c, h_c))
    quad_d, quad_s = fp.evaluate(t_d, x, y)[:, 0], fp.evaluate(t_s, x, y)[:, 0]
    n_hat = unit(np.einsum("sk,kcn->cs", GRID, normals))
    l_p, f_p = toward(points)
    n_l = dot3(n_hat, l_p)
    n_h = dot3(n_hat, unit(l_p + view(points)))
    ns = material.ns

    def model(f, cos_d, cos_s):
        return (material.kd * f * cos_d  # unclamped: the bound covers the raw cosine
                + material.ks * f * (cos_d > 0) * np.clip(cos_s, 0, 1) ** ns)

    error = np.abs(model(f_c, quad_d, quad_s) - model(f_p, n_l, n_h)).max()
    reach = np.linalg.norm(world[:, :, 0] - centroid[:, 0], axis=1).max()
    view_turn = 0.0 if eye is None else fp.turn_bound(reach, np.linalg.norm(eye - centroid[:, 0]))
    geometry = Geometry(spread=fp.normal_spread(normals, c), reach=np.array([reach]),
                         view_turn=np.atleast_1d(view_turn))
    bound = error_bound(light, t_d[0], t_s[0], np.atleast_1d(f_c), centroid, sum_lv,
                         geometry, material, material.kd, material.ks)
    return float(error), float(bound[0])


vectors = st.tuples(*[st.floats(-1, 1)] * 3).map(np.array).filter(
    lambda v: np.linalg.norm(v) > 0.1)


@settings(max_examples=examples(300), deadline=None)
@given(size=st.floats(0.001, 0.3), spread=st.floats(0.0, 0.4), tilt=vectors,
       jitter=st.lists(vectors, min_size=3, max_size=3), light_dir=vectors,
       point=st.booleans(), light_distance=st.floats(0.3, 5.0),
       perspective=st.booleans(), eye_distance=st.floats(0.5, 5.0),
       ns=st.sampled_from([0.5, 1.0, 7.0, 40.0, 200.0]), ks=st.floats(0.0, 1.0))
def test_the_bound_holds_everywhere_on_the_triangle(size, spread, tilt, jitter, light_dir,
                                                    point, light_distance, perspective,
                                                    eye_distance, ns, ks):
    """Random triangles, normal spreads, point or directional lights, perspective or not,
    ns 0.5-200: the rigorous per-triangle bound holds on a 325-point grid."""
    world = size * np.array([[0.0, 0, 0], [1, 0.1, 0], [0.3, 0.9, 0.1]])
    world = world - world.mean(axis=0)
    mean = unit(np.array([0.0, 0.0, 1.0]) + 0.5 * tilt)
    normals = unit(mean[:, None] + spread * np.stack(jitter, axis=1))
    direction = unit(light_dir[:, None])[:, 0]
    light = (Light("point", tuple(direction * light_distance), attenuation=(0.5, 0.3, 0.2))
             if point else Light("directional", tuple(direction)))
    eye = unit(np.array([0.2, -0.1, 1.0])[:, None])[:, 0] * eye_distance if perspective else None
    material = Material(kd=1.0 - ks / 2, ks=ks, ns=ns)
    error, bound = worst_error(world, normals.T, light, eye, material)
    assert error <= bound * (1 + 1e-9) + 1e-12


def test_the_bound_is_close_to_the_truth_on_a_fine_sphere():
    """A triangle of an 80k-face sphere near the highlight: the bound is within 2.5x of the
    sampled worst error wherever that error matters (> 1e-4), so the sampled estimate is
    rarely needed. Measured (error, bound) for ns 1 / 40 / 200, perspective viewer 2
    radii away and a point light: (5.6e-4, 5.7e-4), (5.4e-3, 6.3e-3), (9.4e-3, 1.9e-2) -- the
    centroid's L and H really cost more than 1/255 here; directional light, orthographic:
    (9.4e-8, 3.8e-6), (5.7e-7, 4.0e-5), (1.9e-6, 1.7e-4)."""
    world = 0.02 * np.array([[0.0, 0, 0], [1, 0, 0], [0.5, 0.87, 0]]) + [0, 0, 1.0]
    normals = unit(world.T).T
    direction = tuple(unit(np.array([[0.3], [0.2], [3.0]]))[:, 0])
    for light in (Light("point", (0.3, 0.2, 4.0)), Light("directional", direction)):
        for eye in (np.array([0.2, 0.1, 3.0]), None):
            for ns in (1.0, 40.0, 200.0):
                error, bound = worst_error(world, normals, light, eye,
                                           Material(kd=0.9, ks=0.3, ns=ns))
                assert error <= bound
                assert bound < 2.5 * error or bound < 2e-4
