"""Shading: the illumination model and the registered methods' kernels.

Importing this package registers the built-in methods in ``registry.METHODS``: ``basic``
(flat, Gouraud, Phong), ``fast_phong`` and ``auto``.
"""

from polyshade_cli.shading import basic  # noqa: F401 - registers its methods
from polyshade_cli.shading.fast_phong import kernel  # noqa: F401 - registers fast-phong

# isort: split
# auto registers last: the method codes of the data channel follow the registration order
from polyshade_cli.shading.auto import kernel as auto_kernel  # noqa: F401 - registers auto
from polyshade_cli.shading.registry import METHODS, ShadingMethod, register

__all__ = ["METHODS", "ShadingMethod", "register"]
