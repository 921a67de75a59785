"""The settings' values as the command line spells them (``--resolution 512,512``, ``--light
point:0,3,0:1,0.8,0.6``, ``--shading Phong``), kind by kind (``schema``'s kinds), for the
command line and for callers that take the same text in Python.

``parse_text`` converts a text (or a value already converted, where the command line's types
pass one through) and refuses what it cannot convert with a ``ValueProblem``: its message is
the command line's without the option's name, which ``cli.params`` adds. Where the command
line's numeric ranges are click's, the messages are click's words (``181.0 is not in the
range 0<=x<=180.``), written out here so that this module needs no click.
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping
from typing import Any

from polyshade_cli.scene import schema
from polyshade_cli.scene.model import LIGHT_TYPES, VIEW_NAME, Light

_BOOLEAN_STATES = {"1": True, "0": False, "yes": True, "no": False, "true": True,
                   "false": False, "on": True, "off": False, "t": True, "f": False, "y": True,
                   "n": False, "": False}
"""The texts of a flag's value and what they mean (click's, for its boolean options),
compared after stripping and lower-casing."""


class ValueProblem(ValueError):
    """A value that does not convert; its message is the command line's (without click's
    ``Invalid value for '--x':`` prefix, which click adds)."""


def ascii_float(text: str) -> float:
    """``float(text)`` for numbers written in ASCII (Python would also take ``1_0`` and
    other scripts' digits, such as Arabic-Indic ones); ``ValueError`` otherwise. ``nan`` and
    ``inf`` pass: the callers refuse them with their own messages."""
    text = str(text).strip()
    if not text.isascii() or "_" in text:
        raise ValueError(f"not an ASCII number: {text!r}")
    return float(text)


def ascii_int(text: str) -> int:
    """``int(text)`` for at most 18 ASCII digits with an optional sign; ``ValueError``
    otherwise (also for numbers Python's digit limit would refuse from inside)."""
    text = str(text).strip()
    digits = text.removeprefix("-").removeprefix("+")
    if not (digits.isascii() and digits.isdigit() and len(digits) <= 18):
        raise ValueError(f"not an ASCII integer: {text!r}")
    return int(text)


def parse_text(kind: schema.Kind, text: str, methods: Mapping[str, object] | None = None
               ) -> Any:
    """The value of ``text`` as the command line reads it for ``kind``.

    Parameters
    ----------
    kind : the kind of value (``schema.Setting.kind``); not ``schema.OutputFile``, a path
        the command line checks against the file system.
    text : the text; a value already converted passes where the command line's types let
        it: a tuple (vectors, resolutions, method and channel lists), a ``Light``, a dict of
        material terms, a bool (flags), and numbers (``int()`` or ``float()`` of them, in
        range) for the ranges.
    methods : the registry the ``schema.Method`` kind chooses from (none: no method).

    Raises
    ------
    ValueProblem
        ``text`` is not a value of ``kind``; the message says why.
    """
    match kind:
        case schema.Number(cli_inf=True):
            return _tolerance(text)
        case schema.Number(lo=lo, hi=hi) if math.isinf(lo) and math.isinf(hi):
            return _finite_number(text)
        case schema.Number(lo=lo, hi=hi):
            return _float_in_range(text, lo, hi)
        case schema.Integer(lo=lo, hi=hi):
            return _int_in_range(text, lo, hi)
        case schema.Vector():
            return _vector(kind, text)
        case schema.Resolution(largest=largest):
            return _resolution(text, largest)
        case schema.Choice():
            return _choice(kind, text)
        case schema.Method():
            return _names(text, methods if methods is not None else {})
        case schema.ChannelList(options=options):
            return _names(text, dict.fromkeys(options))
        case schema.ViewName():
            return _view_name(text)
        case schema.LightSpec():
            return _light(text)
        case schema.MaterialTerms():
            return _material_terms(text)
        case schema.Flag():
            return _flag(text)
    raise TypeError(f"no text form for {kind}")


def _tolerance(text: str) -> float:
    """A number >= 0, ``inf`` included (``--fps-tolerance``)."""
    try:
        number = ascii_float(text)
    except (TypeError, ValueError):
        number = math.nan
    if not number >= 0.0:  # also refuses NaN
        raise ValueProblem(f"expected a number >= 0 or inf, got {text!r}")
    return number


def _finite_number(text: str) -> float:
    """Any finite number."""
    try:
        number = ascii_float(text)
    except (TypeError, ValueError):
        number = math.nan
    if not math.isfinite(number):
        raise ValueProblem(f"expected a finite number, got {text!r}")
    return number


def _float_in_range(text: str, lo: float, hi: float) -> float:
    """A number in [``lo``, ``hi``], not NaN (an infinite bound is no bound), refused with
    click's ``FloatRange`` messages; a value that is not a text is ``float()``-ed."""
    if isinstance(text, str):
        try:
            number = ascii_float(text)
        except ValueError:
            raise ValueProblem(f"{text!r} is not a valid float.") from None
    else:
        try:
            number = float(text)
        except ValueError:
            # click names its type here: a "float range"
            raise ValueProblem(f"{text!r} is not a valid float range.") from None
    if not lo <= number <= hi:  # also refuses NaN
        raise ValueProblem(f"{number} is not in the range {_described_range(lo, hi)}.")
    return number


def _int_in_range(text: str, lo: int, hi: int | None) -> int:
    """An integer in [``lo``, ``hi``] (``hi`` None: no upper bound) of at most 18 digits,
    refused with click's ``IntRange`` messages; a value that is not a text is ``int()``-ed
    (as click does: ``3.7`` gives 3)."""
    if isinstance(text, str):
        try:
            number = ascii_int(text)
        except ValueError:
            raise ValueProblem(f"{text[:40] + '...' if len(text) > 40 else text!r} is not a "
                               "valid integer.") from None
    else:
        try:
            number = int(text)
        except ValueError:
            # click names its type here: an "integer range"
            raise ValueProblem(f"{text!r} is not a valid integer range.") from None
    if number < lo or (hi is not None and number > hi):
        raise ValueProblem(f"{number} is not in the range "
                           f"{_described_range(lo, math.inf if hi is None else hi)}.")
    return number


def _described_range(lo: float, hi: float) -> str:
    """A closed range as click writes it: ``0<=x<=180``, ``x>=1`` (no upper bound), ``x<=5``
    (no lower bound); the bounds as given (``0`` or ``0.0``)."""
    if math.isinf(lo):
        return f"x<={hi}"
    if math.isinf(hi):
        return f"x>={lo}"
    return f"{lo}<=x<={hi}"


HEX_COLOR = re.compile(r"#([0-9a-fA-F]{6})")
"""An sRGB colour as colour pickers and web pages write it: ``#rrggbb``."""


def hex_color(text: str) -> tuple[float, float, float] | None:
    """The linear RGB of the sRGB colour ``#rrggbb`` (the colour one sees: ``#333333`` is
    a dark grey, 0.033 linear), or None if ``text`` is not one."""
    match = HEX_COLOR.fullmatch(text.strip())
    if match is None:
        return None
    levels = (int(match[1][k:k + 2], 16) / 255.0 for k in (0, 2, 4))
    r, g, b = (c / 12.92 if c <= 0.04045 else ((c + 0.055) / 1.055) ** 2.4 for c in levels)
    return r, g, b


def _vector(kind: schema.Vector, text: str) -> tuple[float, float, float]:
    """Three comma-separated finite numbers, each in the component's range; for a colour
    (``R,G,B``), also an sRGB hex colour (``hex_color``)."""
    if isinstance(text, tuple):
        return text
    lo, hi, what = kind.component.lo, kind.component.hi, kind.what
    color = hex_color(str(text)) if what == "R,G,B" else None
    try:
        numbers = color or tuple(ascii_float(v) for v in str(text).split(","))
    except ValueError:
        raise ValueProblem(f"expected {what}, got {text!r}") from None
    if len(numbers) != 3 or not all(math.isfinite(v) for v in numbers):
        raise ValueProblem(f"expected 3 finite numbers {what}, got {text!r}")
    if not all(lo <= v <= hi for v in numbers):
        raise ValueProblem(f"values must lie in [{lo:g}, {hi:g}], got {text!r}")
    return numbers


def _resolution(text: str, largest: int) -> tuple[int, int]:
    """``W,H``: two positive integers, each at most ``largest``."""
    if isinstance(text, tuple):
        return text
    parts = str(text).split(",")
    if len(parts) != 2 or not all(p.strip().isascii() and p.strip().isdigit() for p in parts):
        raise ValueProblem(f"expected W,H (two positive integers), got {text!r}")
    if any(len(p.strip().lstrip("0")) > len(str(largest)) for p in parts):
        raise ValueProblem(f"width and height must be between 1 and {largest}, got "
                           f"{text[:40] + '...' if len(text) > 40 else text!r}")
    w, h = int(parts[0]), int(parts[1])
    if not (0 < w <= largest and 0 < h <= largest):
        raise ValueProblem(f"width and height must be between 1 and {largest}, got {text!r}")
    return w, h


def _choice(kind: schema.Choice, text: str) -> str:
    """One of the kind's options as declared, compared case-insensitively after the kind's
    own normalization (an axis may leave out its sign)."""
    normalized = kind.normalize(text) if isinstance(text, str) else text
    for option in kind.options:
        if str(normalized).casefold() == option.casefold():
            return option
    raise ValueProblem(f"{text!r} is not one of {', '.join(map(repr, kind.options))}.")


def _names(text: str, registry: Mapping[str, object]) -> tuple[str, ...]:
    """Comma-separated names of ``registry`` (case-insensitive), ``all`` for every one, in
    the registry's order: a tuple of names as the registry spells them, without repeats."""
    if isinstance(text, tuple):
        return text
    found: list[str] = []
    for item in str(text).split(","):
        key = item.strip().casefold()
        if key == "all":
            found.extend(registry)
            continue
        match = [name for name in registry if name.casefold() == key]
        if not match:
            options = ", ".join(repr(name) for name in (*registry, "all"))
            raise ValueProblem(f"{item.strip()!r} is not one of {options}.")
        found.append(match[0])
    return tuple(dict.fromkeys(found))


def _view_name(text: str) -> str:
    """The name of a scene file's view: ``model.VIEW_NAME``."""
    if not re.fullmatch(VIEW_NAME, str(text)):
        raise ValueProblem(f"expected a view name (letters, digits, '_', '.', '-'), got "
                           f"{text!r}")
    return str(text)


def _light(text: str) -> Light:
    """``directional:X,Y,Z[:R,G,B]`` (a direction, not zero) or ``point:X,Y,Z[:R,G,B]``;
    the colour is white unless given."""
    if isinstance(text, Light):
        return text
    parts = str(text).split(":")
    parts[0] = parts[0].strip().lower()
    if len(parts) not in (2, 3) or parts[0] not in LIGHT_TYPES:
        raise ValueProblem(f"expected directional:X,Y,Z[:R,G,B] or point:X,Y,Z[:R,G,B], "
                           f"got {text!r}")
    position = _vector(schema.POSITION, parts[1])
    color = _vector(schema.INTENSITY_COLOR, parts[2]) if len(parts) == 3 else (1.0,) * 3
    if parts[0] == "directional" and not any(position):
        raise ValueProblem(f"a light direction must not be zero, got {text!r}")
    return Light(type=parts[0], vector=position, color=color)


def _material_terms(text: str) -> dict[str, float]:
    """``ka=..,kd=..,ks=..,ns=..`` (any subset, keys in either case), each a finite number
    in its range (``schema.MATERIAL_TERMS``)."""
    if isinstance(text, dict):
        return text
    ranges = {s.name: s.kind for s in schema.MATERIAL_TERMS}
    out: dict[str, float] = {}
    for item in str(text).split(","):
        key, sep, number = item.partition("=")
        key = key.strip().lower()
        if not sep or key not in ranges:
            raise ValueProblem(f"expected keys {', '.join(ranges)} as key=value, got {item!r}")
        try:
            out[key] = ascii_float(number)
        except ValueError:
            raise ValueProblem(f"{key}: expected a number, got {number!r}") from None
        rng = ranges[key]
        if not (math.isfinite(out[key]) and rng.accepts(out[key])):
            raise ValueProblem(f"{key}: expected a finite number in [{rng.lo:g}, {rng.hi:g}], "
                               f"got {number!r}")
    return out


def _flag(text: str) -> bool:
    """A bool, or one of ``_BOOLEAN_STATES``'s texts (in any case, spaces around), as click
    reads a boolean option's value."""
    if isinstance(text, bool):
        return text
    state = _BOOLEAN_STATES.get(text.strip().lower()) if isinstance(text, str) else None
    if state is None:
        raise ValueProblem(f"{text!r} is not a valid boolean. Recognized values: "
                           f"{', '.join(sorted(_BOOLEAN_STATES))}")
    return state
