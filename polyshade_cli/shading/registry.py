"""The shading methods: each one a registered ``ShadingMethod``, all sharing one kernel
signature.

A kernel is a pure function ``kernel(frags, mesh, camera, lighting, material, options)``
returning the linear RGB colours (3, P) float32 (component-major) of the P visible pixels in
``frags`` (which refer to faces of ``mesh`` only) and its report, a mapping from name to
count (empty for most methods). ``options`` holds the method's own settings, by name
(``ShadingMethod.options``; their types, ranges and flags are declared in
``scene.schema``).

Adding a method is writing its kernel in a module that registers it::

    register(ShadingMethod(name="toon", kernel=shade_toon, color="tab:orange"))

and importing that module in ``shading/__init__.py`` (so that importing ``shading``
registers every built-in method). The command line's choices, the scene files' ``shading``
values, the renderer, the study and its plots and the tests all enumerate ``METHODS``. A
method with options of its own also declares them: a ``RenderSettings`` field and a
``scene.schema`` setting each.
"""

from __future__ import annotations

from collections.abc import Callable, Collection, Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from polyshade_cli.errors import InputError
from polyshade_cli.scene import schema
from polyshade_cli.scene.model import Material, RenderSettings, Scene
from polyshade_cli.scene.schema import setting_name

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

PixelMethods = Callable[["Fragments", "PreparedMesh", "Camera", "Lighting", Material, Options],
                        tuple[tuple[str, ...], np.ndarray]]
"""Which method's formula a kernel applies at each pixel: the names used, and each pixel's
(P,) index among them (a kernel that falls back to another method at some pixels says so)."""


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
    options : the render settings (``RenderSettings`` field names, declared in
        ``scene.schema``) the kernel reads; settings listed by no method in use are
        reported as ignored.
    problem : ``problem(settings, material)`` says why the method cannot render an object
        with ``material`` under ``settings`` (a one-line message naming the options), or
        returns None; ``validate`` runs it before anything is rendered or written.
    pixel_methods : for a kernel that shades some pixels by another method's formula, which
        one at each pixel (the ``method`` data channel); None: this method everywhere.
    """

    name: str
    kernel: Kernel
    color: str
    options: tuple[str, ...] = ()
    problem: Callable[[RenderSettings, Material], str | None] = _always_valid
    pixel_methods: PixelMethods | None = None

    @property
    def report_key(self) -> str:
        """The key of its report in the JSON report: its name with ``_`` for ``-``."""
        return self.name.replace("-", "_")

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
"""Every registered method by name, in registration order (add to it with ``register``)."""

RESERVED_REPORT_KEYS = frozenset({
    "outputs", "width", "height", "shading", "shading_by_object", "input", "triangles",
    "camera", "threads", "warnings", "libraries", "timings_s", "renders"})
"""The JSON report's own keys, which no method's report may take."""


def register(method: ShadingMethod) -> ShadingMethod:
    """Add ``method`` to ``METHODS`` and return it.

    Raises
    ------
    ValueError
        Its name is taken (or its report key is), or an option is not a ``RenderSettings``
        field.
    """
    taken = {m.report_key for m in METHODS.values()} | RESERVED_REPORT_KEYS
    if method.name in METHODS or method.report_key in taken:
        raise ValueError(f"shading method {method.name!r}: the name is taken")
    unknown = [o for o in method.options if o not in RenderSettings.__dataclass_fields__]
    if unknown:
        raise ValueError(f"shading method {method.name!r}: options {unknown} are not "
                         "RenderSettings fields")
    METHODS[method.name] = method
    return method


REFUSED_UNLESS_USED = frozenset({"tolerance"})
"""Method options refused, not ignored, where no method in use takes them: a user who asks
for an error bound must not silently get a method without one."""


def unused_method_options(given: Mapping[str, Any], scenes: list[Scene],
                          methods: Mapping[str, Any]) -> list[tuple[str, list[str]]]:
    """The options given that are some shading method's own (``ShadingMethod.options``)
    while no object of ``scenes`` is shaded by such a method, each with those methods."""
    used = {obj.shading or scene.render.shading for scene in scenes for obj in scene.objects}
    unused = []
    for name in given:
        field = schema.BY_NAME[name].field
        owners = [key for key, m in methods.items() if field in m.options]
        if owners and not used & set(owners):
            unused.append((name, owners))
    return unused


def ignored_method_options(given: Mapping[str, Any], scenes: list[Scene],
                           methods: Mapping[str, Any],
                           spell: Callable[[str], str] = schema.spell,
                           checked_elsewhere: Collection[str] = ()) -> list[str]:
    """Warnings (one line each) for the options given that no method in use takes, e.g.
    ``--fps-eval`` without fast-phong: they change nothing; so is a scene file's
    ``tolerance`` there. Raises ``InputError`` for the options of ``REFUSED_UNLESS_USED``:
    ``--tolerance`` with flat, Gouraud or Phong alone. ``spell`` names a setting as the
    user gave it (a flag; a manifest's key); ``checked_elsewhere`` names settings given
    that are not checked here (a manifest's ``[defaults]``: ``cli.batch.unused_defaults``)."""
    warnings = []
    used = {obj.shading or scene.render.shading for scene in scenes for obj in scene.objects}
    owners = [key for key, m in methods.items() if "tolerance" in m.options]
    if ("tolerance" not in (*given, *checked_elsewhere) and not used & set(owners)
            and any(scene.render.tolerance is not None for scene in scenes)):
        warnings.append("[render] tolerance: ignored, it applies to "
                        + " or ".join(f"{setting_name('shading')} {key}" for key in owners)
                        + " only")
    for name, owners in unused_method_options(given, scenes, methods):
        shown = " or ".join(f"{spell('shading')} {key}" for key in owners)
        if name in REFUSED_UNLESS_USED:
            raise InputError(f"{spell(name)}: applies to {shown} only (the methods "
                             "in use have no tolerance)")
        warnings.append(f"{spell(name)}: ignored, it applies to {shown} only")
    return warnings
