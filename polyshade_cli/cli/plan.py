"""Planning a run: every input x view x shading as one image with its output file.

The output is a template (``-o 'out/{model}-{shading}-{view}.png'``) with the fields of
``TEMPLATE_FIELDS``, in Python's format syntax (format specs allowed: ``{view:03d}``). The
whole plan is made, and refused if a field does not exist, a format spec does not apply or
two images would write one file, from the scene files alone: before any mesh is loaded.
"""

from __future__ import annotations

import os
import string
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, replace
from functools import cached_property
from pathlib import Path
from typing import Any

from polyshade_cli.errors import InputError
from polyshade_cli.library import METHODS
from polyshade_cli.scene.model import Scene, SceneObject
from polyshade_cli.scene.schema import apply_overrides
from polyshade_cli.scene.sections import load_scene

TEMPLATE_FIELDS = ("model", "shading", "view", "width", "height")
"""The fields of an output template: the input's file name without its extension, the
shading method, the view (its name, its index in a turntable, 0 without views) and the image
size in pixels."""


@dataclass(frozen=True)
class OutputTemplate:
    """An output name with fields, parsed.

    Attributes
    ----------
    text : the template as given.
    parts : (literal, field, format spec) triples; field None after the last field.
    """

    text: str
    parts: tuple[tuple[str, str | None, str], ...]

    @property
    def fields(self) -> frozenset[str]:
        """The fields it uses."""
        return frozenset(field for _, field, _ in self.parts if field is not None)

    @cached_property
    def pattern(self) -> str:
        """The template as one ``str.format`` pattern (its literal braces doubled again)."""
        return "".join(literal.replace("{", "{{").replace("}", "}}")
                       + ("" if field is None else f"{{{field}:{spec}}}")
                       for literal, field, spec in self.parts)

    def expand(self, values: Mapping[str, Any]) -> str:
        """The output name for ``values`` (every field's value, by name); a format spec that
        does not apply to its value (``{view:03d}`` for a view named ``front``) raises
        ``InputError``."""
        try:
            name = self.pattern.format_map(values)
        except (ValueError, TypeError):
            name = self.expand_field_by_field(values)
        if "\0" in name:  # {view:c} of view 0
            raise InputError(f"{self.text}: the output name {name!r} holds a NUL character")
        return name

    def expand_field_by_field(self, values: Mapping[str, Any]) -> str:
        """``expand``'s name made one field at a time, to name the field that cannot be
        formatted (``InputError``)."""
        pieces = []
        for literal, field, spec in self.parts:
            pieces.append(literal)
            if field is None:
                continue
            try:
                pieces.append(format(values[field], spec))
            except (ValueError, TypeError) as error:
                raise InputError(f"{self.text}: {{{field}:{spec}}} cannot format "
                                 f"{field} {values[field]!r}: {error}") from None
        return "".join(pieces)


def parse_template(text: str) -> OutputTemplate:
    """Parse an output template, refusing unknown fields, positional ``{}``, attribute or
    index lookups (``{model.x}``), conversions (``{model!r}``), nested fields in format
    specs and unmatched braces (``{{`` and ``}}`` stand for ``{`` and ``}``)."""
    known = ", ".join(TEMPLATE_FIELDS)
    try:
        parsed = list(string.Formatter().parse(text))
    except ValueError as error:
        raise InputError(f"{text}: bad output template: {error} (write {{{{ and }}}} for "
                         "literal braces)") from None
    parts = []
    for literal, field, spec, conversion in parsed:
        if field is not None and field not in TEMPLATE_FIELDS:
            raise InputError(f"{text}: unknown field {{{field}}} in the output template "
                             f"(fields: {known})")
        if conversion is not None:
            raise InputError(f"{text}: {{{field}!{conversion}}}: conversions are not "
                             "supported in output templates")
        if spec and "{" in spec:
            raise InputError(f"{text}: {{{field}:{spec}}}: nested fields are not supported "
                             "in output templates")
        parts.append((literal, field, spec or ""))
    return OutputTemplate(text=text, parts=tuple(parts))


@dataclass(frozen=True)
class PlannedImage:
    """One image of a run.

    Attributes
    ----------
    source : the input as given on the command line (a mesh or a scene file).
    input_index, view_index : which input and which of its views (images of one view share
        its rasterization).
    scene : the scene of this image: the input's, with its view's camera, the command
        line's settings and its shading.
    shading : the shading method (the scene's own where ``--shading`` is not given).
    view : the view's name, its index in a turntable, or 0 for the one view of a run
        without views.
    output : the output file, as the template gives it.
    method_map : the ``--debug-methods`` PNG beside it (``method_map_path``), or None.
    """

    source: str
    input_index: int
    view_index: int
    scene: Scene
    shading: str
    view: int | str
    output: str
    method_map: str | None = None

    @property
    def files(self) -> tuple[str, ...]:
        """Every file the image writes: the output, then its method map if any."""
        return (self.output,) if self.method_map is None else (self.output, self.method_map)


def method_map_path(output: str) -> str:
    """The ``--debug-methods`` PNG of an output: ``out/a.png`` gives ``out/a.methods.png``."""
    return str(Path(output).with_suffix(".methods.png"))


def scene_views(source: str, scene: Scene, given: Mapping[str, Any]
                ) -> list[tuple[int | str, Scene]]:
    """The views of one input: (view, scene with the view's camera and the command line's
    ``given`` settings) pairs.

    ``--turntable N`` gives views 0..N-1, turned by the (given or the scene's) azimuth +
    360 k / N degrees; ``--view NAME`` the scene file's views of those names; otherwise
    every view of the scene file, or the one view 0 where it has none.
    """
    if given.get("turntable"):
        n = given["turntable"]
        base = apply_overrides(scene, given)
        return [(k, replace(base, camera=replace(base.camera,
                                                 azimuth=base.camera.azimuth + 360.0 * k / n)))
                for k in range(n)]
    by_name = {view.name: view for view in scene.views}
    names = list(dict.fromkeys(given.get("view") or by_name))
    for name in names:
        if name not in by_name:
            if scene.source is None:
                raise InputError(f"{source}: --view {name}: a mesh has no views (a scene "
                                 "file's [[view]] tables name them)")
            shown = ", ".join(by_name) if by_name else "none"
            raise InputError(f"{source}: --view {name}: no [[view]] of that name (its "
                             f"views: {shown})")
    if not names:
        return [(0, apply_overrides(scene, given))]
    return [(name, apply_overrides(replace(scene, camera=by_name[name].camera), given))
            for name in names]


def plan_images(sources: Sequence[str], scenes: Sequence[Scene], given: Mapping[str, Any],
                shadings: Sequence[str], template: OutputTemplate,
                method_maps: bool = False) -> list[PlannedImage]:
    """Every image of a run, input by input, view by view, shading by shading.

    Parameters
    ----------
    sources : the inputs as given; ``scenes`` their scenes as read.
    given : the command line's settings (without ``shading``), applied to every scene.
    shadings : the methods of ``--shading``, in order; empty for each scene's own.
    template : the output template.
    method_maps : each image also writes its ``--debug-methods`` PNG.

    Raises
    ------
    InputError
        A format spec that does not apply, or two images that would write one file.
    """
    plan = []
    for i, (source, scene) in enumerate(zip(sources, scenes, strict=True)):
        base = apply_overrides(scene, given)
        # a view changes the camera alone, a shading the render settings and objects alone
        variants = ([(name, apply_overrides(base, {"shading": name})) for name in shadings]
                    or [(base.render.shading, base)])
        model = Path(source).stem
        for v, (view, view_scene) in enumerate(scene_views(source, scene, given)):
            for shading, shaded in variants:
                image_scene = replace(shaded, camera=view_scene.camera)
                output = template.expand({"model": model, "shading": shading, "view": view,
                                          "width": shaded.render.width,
                                          "height": shaded.render.height})
                plan.append(PlannedImage(source=source, input_index=i, view_index=v,
                                         scene=image_scene, shading=shading, view=view,
                                         output=output,
                                         method_map=(method_map_path(output) if method_maps
                                                     else None)))
    check_distinct_outputs(plan, template)
    return plan


def resolved(path: str, folders: dict[str, str], resolve: Callable[[str], str]) -> str:
    """``resolve(path)`` (``os.path.abspath`` or ``realpath``) case-normalized, resolving
    each folder once (``folders`` keeps them): the folder resolved, joined with the name. A
    plan of 360,000 images may have one folder (a ``realpath`` per image made planning them
    take a minute). The name itself is not followed: an image is written by renaming a new
    file over it, which replaces a symlink, never writes through it."""
    folder, sep, name = path.rpartition(os.sep)
    if name in ("", ".", "..") or (os.altsep is not None and os.altsep in name):
        return os.path.normcase(resolve(path))  # names that resolving changes
    known = folders.get(folder)
    if known is None:  # with a separator at its end, to add names to
        known = folders[folder] = os.path.join(
            os.path.normcase(resolve(folder or sep or os.curdir)), "")
    return known + os.path.normcase(name)


def check_distinct_outputs(plan: Sequence[PlannedImage], template: OutputTemplate) -> None:
    """Refuse a plan in which two images would write the same file, naming what tells
    them apart and the field the output name needs for it."""
    first: dict[str, tuple[PlannedImage, str]] = {}
    folders: dict[str, str] = {}
    for image, path in ((i, path) for i in plan for path in i.files):
        key = resolved(path, folders, os.path.abspath)
        other, other_path = first.setdefault(key, (image, path))
        if other is image:
            continue
        if other_path == other.method_map or path == image.method_map:
            raise InputError(f"{template.text}: {other.source} and {image.source} would both "
                             f"write {path} (one of them as the --debug-methods map "
                             "NAME.methods.png beside an image NAME)")
        if other.input_index != image.input_index:
            what, field = f"inputs {other.source} and {image.source}", "model"
        elif other.shading != image.shading:
            what, field = f"shadings {other.shading} and {image.shading}", "shading"
        else:
            what, field = f"views {other.view} and {image.view}", "view"
        hint = (f"their {{{field}}} is the same" if field in template.fields
                else f"put {{{field}}} in the output name")
        raise InputError(f"{template.text}: {what} would both write {path} ({hint})")


def distinct_settings(plan: list[PlannedImage]) -> list[Scene]:
    """The first image's scene of each set of images that share their render settings and
    objects (``plan_images`` shares them across views), in plan order: what the checks that
    ignore the camera need to see. (The plan keeps the scenes alive, so their ids are
    theirs.)"""
    first: dict[tuple[int, int], Scene] = {}
    for image in plan:
        first.setdefault((id(image.scene.render), id(image.scene.objects)), image.scene)
    return list(first.values())


def read_input(path: Path) -> Scene:
    """A scene file, or a bare mesh as a one-object scene."""
    if path.suffix.lower() == ".toml":
        return load_scene(path, METHODS)
    return Scene(objects=(SceneObject(mesh=path),))
