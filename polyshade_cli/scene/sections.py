"""Scene files: the sections of a TOML scene description (``[render]``, ``[camera]``,
``[[view]]``, ``[ambient]``, ``[[light]]``, ``[[object]]``) read into a validated
``model.Scene`` by the value readers of ``fields``; ``load_scene`` reads the file
(``tomlfile.parse_toml``) and them.

The format is documented in ``docs/scene-format.md``. Loading never executes anything and
reads no file but the scene file itself: mesh files are only checked with ``stat``.

Every problem raises ``InputError`` with one line naming the file and the key, e.g.
``scenes/a.toml: object[2].material.ns: expected a number >= 0, got -1``.
"""

from __future__ import annotations

import math
import re
from collections.abc import Collection
from dataclasses import replace
from functools import partial
from pathlib import Path

from polyshade_cli.conventions import unit_vector
from polyshade_cli.errors import InputError
from polyshade_cli.files import FileKind, file_status
from polyshade_cli.scene import schema
from polyshade_cli.scene.fields import (
    Invalid,
    Reader,
    child_label,
    fail,
    quote,
    read_array,
    read_choice,
    read_fields,
    read_scale,
    read_string,
    read_table,
    read_vec3,
    reader_of,
    reject_unknown,
    section_fields,
    show_path,
)
from polyshade_cli.scene.model import (
    LIGHT_TYPES,
    VIEW_NAME,
    CameraSettings,
    Light,
    Material,
    RenderSettings,
    Scene,
    SceneObject,
    Vec3,
    View,
)
from polyshade_cli.scene.tomlfile import parse_toml

_TOP_LEVEL_KEYS = ("render", "camera", "view", "ambient", "light", "object")
_LIGHT_KEYS_BY_TYPE = {
    "directional": ("type", "color", "direction"),
    "point": ("type", "color", "position", "attenuation"),
}
_LIGHT_VECTOR_KEY = {"directional": "direction", "point": "position"}
_PARALLEL_TOLERANCE = 1e-9  # |sin| of the angle below which two directions count as parallel

def _read_render(value: object, where: str, methods: Collection[str]) -> RenderSettings:
    """Read ``[render]`` into ``RenderSettings`` (the schema's ``render`` settings)."""
    settings = schema.in_file("render")
    got = read_fields(value, where, section_fields("render", methods))
    if "tolerance" in got and "fps_tolerance" in got:
        raise Invalid(f"{child_label(where, 'tolerance')}: cannot be combined with fps_tolerance "
                       "(tolerance is fast-phong's fallback tolerance in levels)")
    fields = {settings[key].field: v for key, v in got.items()}
    if "resolution" in fields:
        fields["width"], fields["height"] = fields.pop("resolution")
    return RenderSettings(**fields)


def read_camera(value: object, where: str, methods: Collection[str],
                 base: CameraSettings | None = None) -> CameraSettings:
    """Read ``[camera]`` into ``CameraSettings`` (the keys given replacing those of ``base``,
    if given), checking position, focal point and view up against each other."""
    settings = schema.in_file("camera")
    got = read_fields(value, where, section_fields("camera", methods))
    camera = replace(base or CameraSettings(), **{settings[key].field: v
                                                  for key, v in got.items()})
    if camera.position is None or camera.focal_point is None:
        return camera
    # Halving first keeps the difference finite for any finite inputs.
    sight = unit_vector([f / 2 - p / 2 for f, p in zip(camera.focal_point, camera.position,
                                                       strict=True)])
    if sight is None:
        raise Invalid(f"{child_label(where, 'position')}: must differ from focal_point")
    up = None if camera.view_up is None else unit_vector(camera.view_up)
    if up is not None:
        sx, sy, sz = sight
        ux, uy, uz = up
        sine = math.hypot(sy * uz - sz * uy, sz * ux - sx * uz, sx * uy - sy * ux)
        if sine <= _PARALLEL_TOLERANCE:
            raise Invalid(
                f"{child_label(where, 'view_up')}: must not be parallel to focal_point - position"
            )
    return camera


def _read_view(value: object, where: str, camera: CameraSettings, methods: Collection[str]
               ) -> View:
    """Read one ``[[view]]``: a ``name`` and camera keys, which replace those of the scene's
    ``camera``."""
    table = dict(read_table(value, where))
    if "name" not in table:
        raise Invalid(f"{child_label(where, 'name')}: missing, every [[view]] needs a name")
    name = table.pop("name")
    if not isinstance(name, str) or not re.fullmatch(VIEW_NAME, name):
        fail(child_label(where, "name"), "a name of letters, digits, '_', '.' and '-' (at most "
              "64, not starting with '.' or '-')", name)
    return View(name=name, camera=read_camera(table, where, methods, base=camera))


def _read_views(value: object, camera: CameraSettings, methods: Collection[str]
                ) -> tuple[View, ...]:
    """Read the ``[[view]]`` array; names must be distinct."""
    views = read_array(value, "view", partial(_read_view, camera=camera, methods=methods))
    seen: dict[str, int] = {}
    for i, view in enumerate(views, 1):
        if view.name in seen:
            raise Invalid(f"view[{i}].name: {quote(view.name)} is already the name of "
                           f"view[{seen[view.name]}]")
        seen[view.name] = i
    return views


def read_ambient(value: object, where: str, methods: Collection[str]) -> Vec3 | None:
    """Read ``[ambient]``: its colour, or None (the default) if it gives none."""
    return read_fields(value, where, section_fields("ambient", methods)).get("color")


_LIGHT_FIELDS: dict[str, Reader] = {
    "type": partial(read_choice, options=LIGHT_TYPES),
    "color": reader_of(schema.INTENSITY_COLOR, ()),
    "direction": reader_of(schema.DIRECTION, ()),
    "position": reader_of(schema.POSITION, ()),
    "attenuation": reader_of(schema.Vector(schema.INTENSITY, nonzero=True), ()),
}


def read_light(value: object, where: str) -> Light:
    """Read one ``[[light]]`` into a ``Light``."""
    table = read_table(value, where)
    reject_unknown(table, where, tuple(_LIGHT_FIELDS))
    if "type" not in table:
        types = " or ".join(quote(kind) for kind in LIGHT_TYPES)
        raise Invalid(f"{child_label(where, 'type')}: missing, expected {types}")
    kind = read_choice(table["type"], child_label(where, "type"), LIGHT_TYPES)
    allowed = _LIGHT_KEYS_BY_TYPE[kind]
    for key in table:
        if key not in allowed:
            raise Invalid(f"{child_label(where, key)}: not allowed for a {kind} light")
    got = read_fields(table, where, _LIGHT_FIELDS)
    vector_key = _LIGHT_VECTOR_KEY[kind]
    if vector_key not in got:
        raise Invalid(f"{child_label(where, vector_key)}: missing, required for a {kind} light")
    got["vector"] = got.pop(vector_key)
    return Light(**got)


def _read_material(value: object, where: str) -> Material:
    """Read an object's ``material`` table into a ``Material`` (the schema's ``material``
    settings)."""
    settings = schema.in_file("material")
    got = read_fields(value, where, section_fields("material", ()))
    return Material(**{settings[key].field: v for key, v in got.items()})


def _object_fields(methods: Collection[str]) -> dict[str, Reader]:
    """Readers of ``[[object]]``: its mesh and transform, and its own ``shading`` and
    ``crease_angle`` (read as the ``[render]`` settings of those names)."""
    render = schema.in_file("render")
    return {
        "mesh": read_string,
        "translate": reader_of(schema.POSITION, methods),
        "rotate": read_vec3,
        "scale": read_scale,
        "shading": reader_of(render["shading"].kind, methods),
        "crease_angle": reader_of(render["crease_angle"].kind, methods),
        "material": _read_material,
    }


def resolve_mesh(mesh: str, folder: Path, label: str) -> Path:
    """Resolve a mesh path against the scene's folder and check it is a regular file.

    Parameters
    ----------
    mesh : str
        The path as written in the scene file, relative to ``folder`` or absolute.
    folder : Path
        The folder holding the scene file.
    label : str
        The key's label for messages.

    Returns
    -------
    Path
        The absolute path (symbolic links are kept, so the file name and its extension are
        the ones the user wrote).
    """
    path = (folder / mesh).absolute()
    status = file_status(path)
    if status.kind is FileKind.MISSING:
        raise Invalid(f"{label}: mesh file not found: {show_path(path)}")
    if status.kind is FileKind.INACCESSIBLE:
        raise Invalid(f"{label}: cannot access mesh file {show_path(path)}: {status.reason}")
    if status.kind is FileKind.INVALID:
        raise Invalid(f"{label}: invalid mesh path {quote(mesh)}: {status.reason}")
    if not status.regular:
        raise Invalid(f"{label}: mesh is not a regular file: {show_path(path)}")
    return path


def _read_object(value: object, where: str, folder: Path, methods: Collection[str]
                 ) -> SceneObject:
    """Read one ``[[object]]`` into a ``SceneObject``, resolving its mesh against ``folder``."""
    got = read_fields(value, where, _object_fields(methods))
    if "mesh" not in got:
        raise Invalid(f"{child_label(where, 'mesh')}: missing, every [[object]] needs a mesh file")
    got["mesh"] = resolve_mesh(got["mesh"], folder, child_label(where, "mesh"))
    if "material" in got:  # read_fields checked it is a table of known keys
        keys = schema.in_file("material")
        got["material_given"] = frozenset(keys[key].field for key in value["material"])
    return SceneObject(**got)


def _read_scene(data: dict[str, object], source: Path, methods: Collection[str]) -> Scene:
    """Turn the parsed TOML document of ``source`` into a ``Scene``."""
    if "object" not in data and data.keys() & {"job", "defaults"}:
        raise Invalid(f"a batch manifest ([defaults], [[job]]), not a scene file: render it "
                      f"with polyshade batch {show_path(source)}")
    reject_unknown(data, "", _TOP_LEVEL_KEYS)
    render = _read_render(data.get("render", {}), "[render]", methods)
    camera = read_camera(data.get("camera", {}), "[camera]", methods)
    views = _read_views(data.get("view"), camera, methods)
    ambient = read_ambient(data.get("ambient", {}), "[ambient]", methods)
    lights = read_array(data.get("light"), "light", read_light)
    read_object = partial(_read_object, folder=source.parent, methods=methods)
    objects = read_array(data.get("object"), "object", read_object)
    if not objects:
        raise Invalid("no [[object]]: a scene needs at least one [[object]] with a mesh")
    return Scene(
        objects=objects,
        render=render,
        camera=camera,
        lights=lights,
        ambient=ambient,
        source=source,
        views=views,
    )


def load_scene(path: Path, methods: Collection[str]) -> Scene:
    """Read and validate a TOML scene file.

    Parameters
    ----------
    path : Path
        The scene file. Mesh paths in it are relative to its folder (or absolute).
    methods : Collection[str]
        The shading methods' names (``shading.METHODS``): the values ``shading`` may take.

    Returns
    -------
    Scene
        The scene, with absolute mesh paths and ``source=path``.

    Raises
    ------
    InputError
        For any problem with the file or its contents, with a one-line message that names
        the file (``str(path)``) and the key.
    """
    data = parse_toml(path)
    try:
        return _read_scene(data, Path(path), methods)
    except Invalid as problem:
        raise InputError(f"{path}: {problem}") from None
