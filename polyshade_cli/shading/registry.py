"""The shading methods: each one a registered ``ShadingMethod``, all sharing one kernel
signature.

A kernel is a pure function ``kernel(frags, mesh, camera, lighting, material, options)``
returning the linear RGB colours (3, P) float32 (component-major) of the P visible pixels in
``frags`` (which refer to faces of ``mesh`` only) and its report, a mapping from name to
count (empty for most methods). ``options`` holds the method's own settings, by name
(``ShadingMethod.options``; their types, ranges and flags are declared in
``scene.schema``).

Adding a method is writing its kernel in a module and registering it::

    register(ShadingMethod(name="toon", kernel=shade_toon, color="tab:orange",
                           summary="two tones"))

The command line's choices, the scene files' ``shading`` values, the study and its plots
and the tests all enumerate ``METHODS``.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from polyshade_cli.errors import InputError
from polyshade_cli.scene.model import Material, RenderSettings

if TYPE_CHECKING:
    from polyshade_cli.pipeline.camera import Camera
    from polyshade_cli.pipeline.prepare import PreparedMesh
    from polyshade_cli.pipeline.raster.fragments import Fragments
    from polyshade_cli.shading.illumination import Lighting

Options = Mapping[str, Any]
"""A method's own settings by name (``ShadingMethod.options``)."""

Shaded = tuple[np.ndarray, dict[str, int]]
"""What a kernel returns: colours (3, P) float32 and its report."""

Kernel = Callable[["Fragments", "PreparedMesh", "Camera", "Lighting", Material, Options],
                  Shaded]


def _always_valid(settings: RenderSettings, material: Material) -> str | None:
    return None


@dataclass(frozen=True)
class ShadingMethod:
    """One shading method.

    Attributes
    ----------
    name : the name users give (``--shading NAME``, ``shading = "NAME"``).
    kernel : the kernel (see the module docstring).
    color : its colour in the study's plots (a matplotlib colour).
    summary : one line for help texts and the docs.
    options : the render settings (``RenderSettings`` field names, declared in
        ``scene.schema``) the kernel reads; settings listed by no method in use are
        reported as ignored.
    problem : ``problem(settings, material)`` says why the method cannot render an object
        with ``material`` under ``settings`` (a one-line message naming the options), or
        returns None; ``validate`` runs it before anything is rendered or written.
    """

    name: str
    kernel: Kernel
    color: str
    summary: str
    options: tuple[str, ...] = ()
    problem: Callable[[RenderSettings, Material], str | None] = _always_valid

    def options_of(self, settings: RenderSettings) -> dict[str, Any]:
        """This method's options, read off the scene's render settings."""
        return {name: getattr(settings, name) for name in self.options}

    def validate(self, settings: RenderSettings, material: Material) -> None:
        """Raise ``InputError`` if the method cannot render ``material`` under
        ``settings``."""
        problem = self.problem(settings, material)
        if problem is not None:
            raise InputError(problem)


METHODS: dict[str, ShadingMethod] = {}
"""Every registered method by name, in registration order."""


def register(method: ShadingMethod) -> ShadingMethod:
    """Add ``method`` to ``METHODS`` (replacing one of the same name) and return it."""
    METHODS[method.name] = method
    return method
