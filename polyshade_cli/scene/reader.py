"""Scene files: read a TOML scene description into a validated ``scene.Scene``.

The format is documented in ``docs/scene-format.md``. Loading never executes anything and
reads no file but the scene file itself: mesh files are only checked with ``stat``.

Every problem raises ``InputError`` with one line naming the file and the key, e.g.
``scenes/a.toml: object[2].material.ns: expected a number >= 0, got -1``. Arrays are numbered
from 1 in messages.
"""

from __future__ import annotations

import difflib
import json
import math
import re
from collections.abc import Callable, Collection, Mapping, Sequence
from dataclasses import dataclass, replace
from functools import partial
from pathlib import Path
from typing import Any, NoReturn

from polyshade_cli.conventions import unit_vector
from polyshade_cli.errors import InputError
from polyshade_cli.files import FileKind, file_status
from polyshade_cli.limits import SCALE_RANGE
from polyshade_cli.scene import schema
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

_TOP_LEVEL_KEYS = ("render", "camera", "view", "ambient", "light", "object")
_LIGHT_KEYS_BY_TYPE = {
    "directional": ("type", "color", "direction"),
    "point": ("type", "color", "position", "attenuation"),
}
_LIGHT_VECTOR_KEY = {"directional": "direction", "point": "position"}
_PARALLEL_TOLERANCE = 1e-9  # |sin| of the angle below which two directions count as parallel
_BARE_KEY = re.compile(r"[A-Za-z0-9_-]+")
_MAX_SHOWN_CHARS = 60

Reader = Callable[[object, str], Any]
"""A field reader: takes the raw TOML value and its label, returns the converted value or
raises ``Invalid``."""


class Invalid(Exception):
    """A problem in the scene's contents; the message lacks only the file name."""


@dataclass(frozen=True)
class _Magnitude:
    """Finite numbers whose magnitude lies in [``lo``, ``hi``] (an object's scale, whose sign
    mirrors)."""

    lo: float
    hi: float

    @property
    def text(self) -> str:
        return f"a number whose magnitude is in [{self.lo:g}, {self.hi:g}]"

    def accepts(self, x: float) -> bool:
        return self.lo <= abs(x) <= self.hi


ANY = schema.Number()
SCALE = _Magnitude(*SCALE_RANGE)


# --- message helpers ---------------------------------------------------------------------------


def _quote(text: str) -> str:
    """Quote a string for a one-line message, escaping anything that is not printable.

    Parameters
    ----------
    text : str
        Any string from the scene file.

    Returns
    -------
    str
        ``text`` in double quotes, shortened if long.
    """
    if len(text) > _MAX_SHOWN_CHARS:
        text = text[: _MAX_SHOWN_CHARS - 3] + "..."
    return json.dumps(text, ensure_ascii=not text.isprintable())


def _show_key(key: str) -> str:
    """Spell a key as TOML would: bare if it can be, quoted otherwise."""
    return key if _BARE_KEY.fullmatch(key) else _quote(key)


def _show_path(path: Path) -> str:
    """Spell a path for a one-line message."""
    text = str(path)
    return text if text.isprintable() else _quote(text)


def _describe(value: object) -> str:
    """Describe a TOML value briefly, as it would be written in the file.

    Parameters
    ----------
    value : object
        A value produced by ``tomllib``.

    Returns
    -------
    str
        E.g. ``200``, ``"phong"``, ``true``, ``[0, 0, 0]``, ``an array of 5 items``,
        ``a table``.
    """
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return _quote(value)
    if isinstance(value, int | float):
        text = repr(value)
        return text if len(text) <= _MAX_SHOWN_CHARS else text[: _MAX_SHOWN_CHARS - 3] + "..."
    if isinstance(value, dict):
        return "a table"
    if isinstance(value, list):
        if len(value) <= 4 and not any(isinstance(item, list | dict) for item in value):
            return "[" + ", ".join(_describe(item) for item in value) + "]"
        return f"an array of {len(value)} items"
    return f"a date/time {value}"


def child_label(where: str, key: str) -> str:
    """The label of ``key`` inside the table labelled ``where``.

    ``"[render]"`` and ``"resolution"`` give ``"[render] resolution"``; ``"object[2]"`` and
    ``"mesh"`` give ``"object[2].mesh"``; ``""`` (the top level) and ``"light"`` give
    ``"light"``.
    """
    shown = _show_key(key)
    if not where:
        return shown
    if where.startswith("["):
        return f"{where} {shown}"
    return f"{where}.{shown}"


def _fail(label: str, expected: str, value: object) -> NoReturn:
    """Raise the standard "expected ..., got ..." problem for ``label``."""
    raise Invalid(f"{label}: expected {expected}, got {_describe(value)}")


# --- field readers -----------------------------------------------------------------------------


def _is_number(value: object) -> bool:
    """Whether ``value`` is a TOML integer or float (booleans are not numbers)."""
    return isinstance(value, int | float) and not isinstance(value, bool)


def read_number(value: object, label: str, rng: schema.Number | _Magnitude = ANY) -> float:
    """Read a finite number (TOML integer or float) within ``rng``.

    Parameters
    ----------
    value : object
        The raw TOML value.
    label : str
        The key's label for messages.
    rng : schema.Number or _Magnitude
        The accepted numbers.

    Returns
    -------
    float
        The number.
    """
    if not _is_number(value):
        _fail(label, rng.text, value)
    try:
        number = float(value)
    except OverflowError:
        _fail(label, rng.text, value)
    if not math.isfinite(number) or not rng.accepts(number):
        _fail(label, rng.text, value)
    return number


def read_vec3(value: object, label: str, rng: schema.Number | _Magnitude = ANY) -> Vec3:
    """Read an array of exactly three numbers, each within ``rng``.

    Parameters
    ----------
    value : object
        The raw TOML value.
    label : str
        The key's label for messages; elements are labelled ``label[1]`` to ``label[3]``.
    rng : schema.Number or _Magnitude
        The accepted numbers.

    Returns
    -------
    Vec3
        The three numbers as floats.
    """
    if not isinstance(value, list) or len(value) != 3:
        _fail(label, f"an array of 3 items, each {rng.text}", value)
    x, y, z = (read_number(item, f"{label}[{i}]", rng) for i, item in enumerate(value, 1))
    return (x, y, z)


def read_integer(value: object, label: str, rng: schema.Integer) -> int:
    """Read an integer within ``rng``."""
    if (not isinstance(value, int) or isinstance(value, bool) or value < rng.lo
            or (rng.hi is not None and value > rng.hi)):
        _fail(label, rng.text, value)
    return value


def read_nonzero_vec3(value: object, label: str, rng: schema.Number = ANY) -> Vec3:
    """Read three numbers within ``rng`` that are not all zero (see ``read_vec3``)."""
    vector = read_vec3(value, label, rng)
    if not any(vector):
        _fail(label, "a vector that is not all zeros", value)
    return vector


def read_bool(value: object, label: str) -> bool:
    """Read a TOML boolean (``true`` or ``false``)."""
    if not isinstance(value, bool):
        _fail(label, "true or false", value)
    return value


def read_choice(value: object, label: str, options: Sequence[str],
                normalize: Callable[[str], str] = str) -> str:
    """Read a string that is exactly one of ``options`` (case-sensitive) once normalized."""
    if isinstance(value, str) and normalize(value) in options:
        return normalize(value)
    _fail(label, "one of " + ", ".join(_quote(option) for option in options), value)


def reader_of(kind: schema.Kind, methods: Collection[str]) -> Reader:
    """The reader of a scene-file value of ``kind`` (``methods``: the shading methods'
    names, the choices of ``schema.Method``)."""
    match kind:
        case schema.Number():
            return partial(read_number, rng=kind)
        case schema.Vector(nonzero=True):
            return partial(read_nonzero_vec3, rng=kind.component)
        case schema.Vector():
            return partial(read_vec3, rng=kind.component)
        case schema.Integer():
            return partial(read_integer, rng=kind)
        case schema.Resolution():
            return partial(read_resolution, largest=kind.largest)
        case schema.Choice():
            return partial(read_choice, options=kind.options, normalize=kind.normalize)
        case schema.Method():
            return partial(read_choice, options=tuple(methods))
        case schema.Flag():
            return read_bool
    raise TypeError(f"no scene-file reader for {kind}")


def section_fields(section: str, methods: Collection[str]) -> dict[str, Reader]:
    """Readers of the schema's settings that live in the scene file's ``section``, by key."""
    return {key: reader_of(s.kind, methods) for key, s in schema.in_file(section).items()}


def read_string(value: object, label: str) -> str:
    """Read a non-empty string."""
    if not isinstance(value, str) or not value:
        _fail(label, "a non-empty string", value)
    return value


def read_table(value: object, label: str) -> dict[str, object]:
    """Check that ``value`` is a TOML table and return it."""
    if not isinstance(value, dict):
        _fail(label, "a table", value)
    return value


def read_resolution(value: object, label: str, largest: int) -> tuple[int, int]:
    """Read ``[width, height]``: two integers in [1, ``largest``]."""
    expected = f"an integer in [1, {largest}]"
    if not isinstance(value, list) or len(value) != 2:
        _fail(label, f"an array of 2 items, each {expected}", value)
    for i, size in enumerate(value, 1):
        if not isinstance(size, int) or isinstance(size, bool) or not 1 <= size <= largest:
            _fail(f"{label}[{i}]", expected, size)
    width, height = value
    return width, height


def read_scale(value: object, label: str) -> Vec3:
    """Read a scale: one number (uniform) or an array of three, each ``SCALE``."""
    if isinstance(value, list):
        return read_vec3(value, label, SCALE)
    if not _is_number(value):
        _fail(label, "a number or an array of 3 numbers", value)
    factor = read_number(value, label, SCALE)
    return (factor, factor, factor)


def reject_unknown(table: Mapping[str, object], where: str, known: Sequence[str]) -> None:
    """Raise for the first key of ``table`` that is not in ``known``, suggesting a close one."""
    for key in table:
        if key not in known:
            close = difflib.get_close_matches(key, known, n=1)
            hint = f" (did you mean {close[0]}?)" if close else ""
            raise Invalid(f"unknown key {child_label(where, key)}{hint}")


def read_fields(value: object, where: str, fields: Mapping[str, Reader]) -> dict[str, Any]:
    """Read a table whose keys are all optional, each with its own reader.

    Parameters
    ----------
    value : object
        The raw TOML value, which must be a table.
    where : str
        The table's label, e.g. ``"[render]"`` or ``"object[2].material"``.
    fields : Mapping[str, Reader]
        The accepted keys and their readers.

    Returns
    -------
    dict[str, Any]
        The converted values of the keys present, by key.
    """
    table = read_table(value, where)
    reject_unknown(table, where, tuple(fields))
    return {key: fields[key](item, child_label(where, key)) for key, item in table.items()}


def _read_array(value: object, label: str, read_item: Reader) -> tuple[Any, ...]:
    """Read an array of tables (``[[label]]``); a missing array is empty."""
    if value is None:
        return ()
    if not isinstance(value, list):
        _fail(label, f"an array of tables [[{label}]]", value)
    return tuple(read_item(item, f"{label}[{i}]") for i, item in enumerate(value, 1))


# --- sections ----------------------------------------------------------------------------------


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
        _fail(child_label(where, "name"), "a name of letters, digits, '_', '.' and '-' (at most "
              "64, not starting with '.' or '-')", name)
    return View(name=name, camera=read_camera(table, where, methods, base=camera))


def _read_views(value: object, camera: CameraSettings, methods: Collection[str]
                ) -> tuple[View, ...]:
    """Read the ``[[view]]`` array; names must be distinct."""
    views = _read_array(value, "view", partial(_read_view, camera=camera, methods=methods))
    seen: dict[str, int] = {}
    for i, view in enumerate(views, 1):
        if view.name in seen:
            raise Invalid(f"view[{i}].name: {_quote(view.name)} is already the name of "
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
        types = " or ".join(_quote(kind) for kind in LIGHT_TYPES)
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
        raise Invalid(f"{label}: mesh file not found: {_show_path(path)}")
    if status.kind is FileKind.INACCESSIBLE:
        raise Invalid(f"{label}: cannot access mesh file {_show_path(path)}: {status.reason}")
    if status.kind is FileKind.INVALID:
        raise Invalid(f"{label}: invalid mesh path {_quote(mesh)}: {status.reason}")
    if not status.regular:
        raise Invalid(f"{label}: mesh is not a regular file: {_show_path(path)}")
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
    reject_unknown(data, "", _TOP_LEVEL_KEYS)
    render = _read_render(data.get("render", {}), "[render]", methods)
    camera = read_camera(data.get("camera", {}), "[camera]", methods)
    views = _read_views(data.get("view"), camera, methods)
    ambient = read_ambient(data.get("ambient", {}), "[ambient]", methods)
    lights = _read_array(data.get("light"), "light", read_light)
    read_object = partial(_read_object, folder=source.parent, methods=methods)
    objects = _read_array(data.get("object"), "object", read_object)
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


# --- file --------------------------------------------------------------------------------------


def read_text_file(path: Path, what: str = "scene file") -> str:
    """Read the TOML file ``what`` as UTF-8 text, refusing anything but a regular file."""
    status = file_status(path)
    problem = {FileKind.MISSING: "no such file"}.get(status.kind, status.reason)
    if not status.regular:
        raise InputError(f"{path}: cannot read {what}: {problem or 'not a regular file'}")
    try:
        with open(path, "rb") as stream:
            data = stream.read(MAX_SCENE_BYTES + 1)  # no more, even if the file grows
    except OSError as error:  # removed or made unreadable since
        reason = error.strerror or type(error).__name__
        raise InputError(f"{path}: cannot read {what}: {reason}") from None
    if len(data) > MAX_SCENE_BYTES:
        raise InputError(f"{path}: invalid TOML: larger than {MAX_SCENE_BYTES >> 20} MiB")
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as error:
        raise InputError(
            f"{path}: invalid TOML: not UTF-8 text (bad byte at offset {error.start})"
        ) from None


MAX_SCENE_BYTES = 1 << 20
"""Scene files larger than this (1 MiB) are refused unread: scenes are a few hundred bytes."""


MAX_SCENE_DEPTH = 32
"""Scene files nested deeper than this many levels are refused before parsing (``tomllib``
takes time superlinear in the depth of a dotted key: 6 s for 50,000 levels, 35 s for
100,000). The bundled scenes and the documented example use at most 5."""


_TOML_TOKEN = re.compile(
    r'"""(?:[^\\]|\\[\s\S])*?""""{0,2}|\'\'\'[\s\S]*?\'\'\'\'{0,2}'
    r'|"(?:[^"\\\n]|\\.)*"|\'[^\'\n]*\'|#[^\n]*|[\[\]{}=,.\n]'
)
"""The tokens ``toml_depth`` follows: strings and comments (skipped whole, so that their dots
and brackets do not count), brackets, ``=``, ``,``, ``.`` and line ends."""


def toml_depth(text: str, limit: int) -> int:
    """An upper bound on the nesting depth of a TOML document, counted on its text, or
    ``limit + 1`` as soon as it exceeds ``limit``.

    A level is a table or an array: a key ``a.b.c`` is 3 levels below the table of its
    header (a header ``[x.y]`` is 2 levels, ``[[x.y]]`` 3), an inline table or an array one
    level below what holds it. Dots count only where a key is expected (not in numbers,
    strings or comments). On a document that is not valid TOML the count may be anything;
    ``tomllib`` refuses such a document anyway. Linear in the text.
    """
    deepest = 0
    base = 0  # levels of the table whose keys are being read
    header_levels = 0  # levels of the current [header]'s table
    value_level = 0  # levels of the value being read
    dots = 0  # dots of the key being read
    in_key = True  # a key is expected: a line's start, after "{" or "," in an inline table
    header = 0  # 1 inside a [header] (2: [[header]]), 3 after it until the line ends
    stack: list[tuple[str, int, int]] = []  # open "[" / "{": (kind, base, value_level)
    for match in _TOML_TOKEN.finditer(text):
        token = match.group()
        level = 0
        if token == "\n":
            if not stack:
                in_key, dots, header, base = True, 0, 0, header_levels
        elif token == ".":
            if in_key or header in (1, 2):
                dots += 1
                level = base + dots + 1
        elif token == "=":
            if in_key and not header:
                in_key, value_level = False, base + dots + 1
                level = value_level
        elif header in (1, 2):
            if token == "[" and dots == 0:
                header = 2
            elif token == "]":
                header_levels = base = level = dots + header
                header = 3
        elif token == "[":
            if in_key and not stack and not header:
                header, dots = 1, 0
                base = 0
            elif not header:
                stack.append(("[", base, value_level))
                value_level += 1
                level = value_level
        elif token == "{":
            if not header:
                stack.append(("{", base, value_level))
                base, in_key, dots = value_level, True, 0
                level = base + 1
        elif token in "]}":
            if stack and not header:
                _, base, value_level = stack.pop()
                in_key = False
        elif token == ",":
            if stack and stack[-1][0] == "{":
                in_key, dots = True, 0
        if level > deepest:
            deepest = level
            if deepest > limit:
                return limit + 1
    return deepest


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


def parse_toml(path: Path, what: str = "scene file") -> dict[str, object]:
    """The TOML document of the file ``what`` at ``path``, or ``InputError`` naming it and
    the problem (not a regular file, too large or deep, not UTF-8, invalid TOML)."""
    import tomllib  # only here: most runs read no TOML file

    text = read_text_file(path, what)
    if toml_depth(text, MAX_SCENE_DEPTH) > MAX_SCENE_DEPTH:
        raise InputError(f"{path}: invalid TOML: nested deeper than {MAX_SCENE_DEPTH} levels")
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as error:
        raise InputError(f"{path}: invalid TOML: {error}") from None
    except ValueError:  # int() refusing a literal over sys.get_int_max_str_digits()
        raise InputError(f"{path}: invalid TOML: an integer has too many digits") from None
    except RecursionError:
        raise InputError(f"{path}: invalid TOML: arrays or tables nested too deeply") from None
    return data
