"""The value readers of the TOML files (scene files and batch manifests): each reads one
raw ``tomllib`` value into a checked Python value, or raises ``Invalid`` with one line naming
the key (its label: ``[render] resolution``, ``object[2].material.ns``) and what was expected,
e.g. ``object[2].material.ns: expected a number >= 0, got -1``. Arrays are numbered from 1 in
the labels."""

from __future__ import annotations

import difflib
import json
import math
import re
from collections.abc import Callable, Collection, Mapping, Sequence
from dataclasses import dataclass
from functools import partial
from pathlib import Path
from typing import Any, NoReturn

from polyshade_cli.limits import SCALE_RANGE
from polyshade_cli.scene import schema
from polyshade_cli.scene.model import Vec3
from polyshade_cli.scene.values import hex_color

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


def quote(text: str) -> str:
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
    return key if _BARE_KEY.fullmatch(key) else quote(key)


def show_path(path: Path) -> str:
    """Spell a path for a one-line message."""
    text = str(path)
    return text if text.isprintable() else quote(text)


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
        return quote(value)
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


def fail(label: str, expected: str, value: object) -> NoReturn:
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
        fail(label, rng.text, value)
    try:
        number = float(value)
    except OverflowError:
        fail(label, rng.text, value)
    if not math.isfinite(number) or not rng.accepts(number):
        fail(label, rng.text, value)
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
        fail(label, f"an array of 3 items, each {rng.text}", value)
    x, y, z = (read_number(item, f"{label}[{i}]", rng) for i, item in enumerate(value, 1))
    return (x, y, z)


def read_color(value: object, label: str, rng: schema.Number) -> Vec3:
    """Read a colour: an array of three numbers within ``rng`` (linear RGB), or an sRGB hex
    colour ``"#rrggbb"`` (the colour one sees, decoded to linear: ``values.hex_color``)."""
    if isinstance(value, str):
        color = hex_color(value)
        if color is None:
            fail(label, f"an array of 3 items, each {rng.text}, or an sRGB colour "
                        "\"#rrggbb\"", value)
        return color
    return read_vec3(value, label, rng)


def read_integer(value: object, label: str, rng: schema.Integer) -> int:
    """Read an integer within ``rng``."""
    if (not isinstance(value, int) or isinstance(value, bool) or value < rng.lo
            or (rng.hi is not None and value > rng.hi)):
        fail(label, rng.text, value)
    return value


def read_nonzero_vec3(value: object, label: str, rng: schema.Number = ANY) -> Vec3:
    """Read three numbers within ``rng`` that are not all zero (see ``read_vec3``)."""
    vector = read_vec3(value, label, rng)
    if not any(vector):
        fail(label, "a vector that is not all zeros", value)
    return vector


def read_bool(value: object, label: str) -> bool:
    """Read a TOML boolean (``true`` or ``false``)."""
    if not isinstance(value, bool):
        fail(label, "true or false", value)
    return value


def read_choice(value: object, label: str, options: Sequence[str],
                normalize: Callable[[str], str] = str) -> str:
    """Read a string that is exactly one of ``options`` (case-sensitive) once normalized."""
    if isinstance(value, str) and normalize(value) in options:
        return normalize(value)
    fail(label, "one of " + ", ".join(quote(option) for option in options), value)


def reader_of(kind: schema.Kind, methods: Collection[str]) -> Reader:
    """The reader of a scene-file value of ``kind`` (``methods``: the shading methods'
    names, the choices of ``schema.Method``)."""
    match kind:
        case schema.Number():
            return partial(read_number, rng=kind)
        case schema.Vector(nonzero=True):
            return partial(read_nonzero_vec3, rng=kind.component)
        case schema.Vector(what="R,G,B"):
            return partial(read_color, rng=kind.component)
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
        fail(label, "a non-empty string", value)
    return value


def read_table(value: object, label: str) -> dict[str, object]:
    """Check that ``value`` is a TOML table and return it."""
    if not isinstance(value, dict):
        fail(label, "a table", value)
    return value


def read_resolution(value: object, label: str, largest: int) -> tuple[int, int]:
    """Read ``[width, height]``: two integers in [1, ``largest``]."""
    expected = f"an integer in [1, {largest}]"
    if not isinstance(value, list) or len(value) != 2:
        fail(label, f"an array of 2 items, each {expected}", value)
    for i, size in enumerate(value, 1):
        if not isinstance(size, int) or isinstance(size, bool) or not 1 <= size <= largest:
            fail(f"{label}[{i}]", expected, size)
    width, height = value
    return width, height


def read_scale(value: object, label: str) -> Vec3:
    """Read a scale: one number (uniform) or an array of three, each ``SCALE``."""
    if isinstance(value, list):
        return read_vec3(value, label, SCALE)
    if not _is_number(value):
        fail(label, "a number or an array of 3 numbers", value)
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


def read_array(value: object, label: str, read_item: Reader) -> tuple[Any, ...]:
    """Read an array of tables (``[[label]]``); a missing array is empty."""
    if value is None:
        return ()
    if not isinstance(value, list):
        fail(label, f"an array of tables [[{label}]]", value)
    return tuple(read_item(item, f"{label}[{i}]") for i, item in enumerate(value, 1))
