"""The illumination model against hand-computed values."""

from __future__ import annotations

import numpy as np
import pytest

from polyshade_cli.scene.model import Light, Material
from polyshade_cli.shading.illumination import Lighting, illuminate, power

MATERIAL = Material(color=(0.5, 0.4, 0.3), ka=0.2, kd=0.6, ks=0.5, ns=8.0,
                    specular_color=(1.0, 0.5, 0.25))
AMBIENT = np.array([0.1, 0.2, 0.3], dtype=np.float32)
UP = np.array([[0.0], [0.0], [1.0]])  # one normal, component-major (3, 1)


def lit(lights, normals=UP, to_viewer=(0.0, 0.0, 1.0), points=None, model="blinn",
        material=MATERIAL) -> np.ndarray:
    lighting = Lighting(lights=tuple(lights), ambient=AMBIENT, specular_model=model)
    return illuminate(points, normals, np.asarray(to_viewer, dtype=np.float32),
                      np.asarray(material.color, dtype=np.float32), material, lighting)[:, 0]


def test_ambient_only_without_lights():
    np.testing.assert_allclose(lit([]), 0.2 * AMBIENT * [0.5, 0.4, 0.3], rtol=1e-6)


def test_diffuse_and_blinn_specular_for_a_light_at_45_degrees():
    s = np.sqrt(0.5)
    light = Light("directional", (s, 0.0, s), color=(1.0, 0.8, 0.6))
    od, os_ = np.array([0.5, 0.4, 0.3]), np.array([1.0, 0.5, 0.25])
    n_dot_h = np.cos(np.radians(22.5))  # H halfway between L (45 deg) and V (0 deg)
    expected = (0.2 * AMBIENT * od + np.array([1.0, 0.8, 0.6])
                * (0.6 * od * s + 0.5 * os_ * n_dot_h ** 8))
    np.testing.assert_allclose(lit([light]), expected, rtol=1e-5)


def test_phong_specular_model_uses_the_reflected_vector():
    s = np.sqrt(0.5)
    light = Light("directional", (s, 0.0, s))
    v = np.array([-np.sin(np.radians(30)), 0.0, np.cos(np.radians(30))], dtype=np.float32)
    # R = 2 (N.L) N - L = (-s, 0, s); R.V = cos(15 degrees)
    od, os_ = np.array([0.5, 0.4, 0.3]), np.array([1.0, 0.5, 0.25])
    expected = 0.2 * AMBIENT * od + 0.6 * od * s + 0.5 * os_ * np.cos(np.radians(15)) ** 8
    np.testing.assert_allclose(lit([light], to_viewer=v, model="phong"), expected, rtol=1e-5)


def test_no_light_and_no_highlight_where_the_light_is_behind_the_surface():
    """N.L < 0: no diffuse term and no specular term, even where N.H > 0."""
    below = np.array([0.0, 0.99, -np.sqrt(1 - 0.99**2)])  # just below the horizon
    light = Light("directional", tuple(below))
    v = np.array([0.0, -0.6, 0.8], dtype=np.float32)
    assert (below + v)[2] > 0  # the halfway vector is above the surface: N.H > 0
    ambient = 0.2 * AMBIENT * [0.5, 0.4, 0.3]
    np.testing.assert_allclose(lit([light], to_viewer=v), ambient, rtol=1e-6)


def test_point_light_attenuation_and_direction():
    """A point light 2 above the point: L = +Z, d = 2, f = 1 / (1 + 0.5 * 2 + 0.25 * 4)."""
    light = Light("point", (0.0, 0.0, 2.0), attenuation=(1.0, 0.5, 0.25))
    material = Material(color=(1.0, 1.0, 1.0), ka=0.0, kd=1.0, ks=0.0)
    points = np.zeros((3, 1))
    np.testing.assert_allclose(lit([light], points=points, material=material), 1.0 / 3.0,
                               rtol=1e-6)
    close = Light("point", (0.0, 0.0, 0.1), attenuation=(0.0, 0.0, 1.0))
    # f = min(1, 1 / d^2) = 1 close to the light
    np.testing.assert_allclose(lit([close], points=points, material=material), 1.0, rtol=1e-6)


def test_several_lights_add_and_the_sum_is_clamped():
    material = Material(color=(1.0, 1.0, 1.0), ka=0.0, kd=1.0, ks=0.0)
    a = Light("directional", (0.0, 0.0, 1.0), color=(0.3, 0.3, 0.3))
    b = Light("directional", (0.0, 0.0, 1.0), color=(0.4, 0.9, 0.0))
    np.testing.assert_allclose(lit([a, b], material=material), [0.7, 1.0, 0.3], rtol=1e-6)


@pytest.mark.parametrize("exponent", [0, 1, 2, 7, 40, 1024, 2.5, 1e30])
def test_power_matches_numpy(exponent):
    x = np.linspace(0.0, 1.0, 101, dtype=np.float32)
    np.testing.assert_allclose(power(x, exponent), np.power(x.astype(np.float64), exponent),
                               rtol=2e-5, atol=1e-30)
