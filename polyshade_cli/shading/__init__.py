"""Shading: the illumination model and the registered methods' kernels.

Importing this package registers the built-in methods in ``registry.METHODS``: ``basic``
(flat, Gouraud, Phong) and ``fast_phong``.
"""

from polyshade_cli.shading import basic  # noqa: F401 - registers its methods
from polyshade_cli.shading.fast_phong import kernel  # noqa: F401 - registers fast-phong
from polyshade_cli.shading.registry import METHODS, ShadingMethod, register

__all__ = ["METHODS", "ShadingMethod", "register"]
