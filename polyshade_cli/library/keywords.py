"""The library's keyword arguments: the command line's render options, named by their flags
with underscores (``--camera-position`` is ``camera_position``, ``--light`` ``light``,
``--fps-tolerance`` ``fps_tolerance``), with the schema's defaults, ranges, choices and
combination rules (``scene.schema``).

A value may be the text the command line takes (``"512,512"``, ``"point:0,3,0"``,
``"ks=0.6,ns=80"``, ``"Phong"``): it is read by the command line's own readers
(``scene.values``), with their messages. Or a Python value: numbers, sequences of numbers
(tuples, lists, NumPy arrays), ``Light`` objects, a ``Material`` (all its fields), booleans
for flags; these are written as that text first, so that every check and message is the
command line's. A repeatable option takes one value or a sequence of them.
"""

from __future__ import annotations

import difflib
import functools
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import asdict, replace
from typing import Any, ParamSpec, TypeVar

import numpy as np

from polyshade_cli.errors import InputError
from polyshade_cli.scene import schema
from polyshade_cli.scene.model import Light, Material
from polyshade_cli.scene.schema import spelling
from polyshade_cli.scene.values import ValueProblem, parse_text
from polyshade_cli.shading import METHODS

SECTIONS = ("render", "camera", "material", "ambient", "lights")
"""The schema sections whose settings are keywords (the others choose images and files:
``Renderer.turntable`` and ``Image.save`` take those)."""

RUN_KEYWORDS = ("threads",)

P = ParamSpec("P")
R = TypeVar("R")
"""The command line's own settings that a render takes too."""


def keyword_of(setting: schema.Setting) -> str:
    """A setting's keyword: its flag without dashes, ``-`` as ``_``."""
    return setting.flag.removeprefix("--").replace("-", "_")


KEYWORDS: dict[str, schema.Setting] = {
    keyword_of(s): s for s in schema.SETTINGS
    if s.flag is not None and (s.section in SECTIONS or s.name in RUN_KEYWORDS)}
"""Every keyword, by name."""

_BY_SETTING = {setting.name: key for key, setting in KEYWORDS.items()}


def spell(name: str) -> str:
    """How the library names a setting (by schema name) in messages: its keyword."""
    return _BY_SETTING.get(name, name)



def keyword_spelling(name: str, both: bool) -> str:
    """The library's spelling of settings in messages (``errors.spelling``): keywords."""
    return spell(name)


def in_keywords(function: Callable[P, R]) -> Callable[P, R]:
    """``function`` with the messages made while it runs naming settings by their keywords
    (a public function of the library: the stages below name them as the caller spells
    them, the command line by its flags)."""
    @functools.wraps(function)
    def wrapper(*args: P.args, **kwargs: P.kwargs) -> R:
        with spelling(keyword_spelling):
            return function(*args, **kwargs)
    return wrapper


def settings_given(keywords: Mapping[str, Any]) -> dict[str, Any]:
    """The schema settings of ``keywords`` (keyword to value; None leaves a setting at its
    default), by schema name, converted and checked as the command line converts its
    options; ``shading`` one method, ``aov`` a tuple of channels, ``lights`` of ``Light``.

    Raises
    ------
    InputError
        An unknown keyword (naming the nearest ones), a value the command line would
        refuse (its message, after the keyword), settings that contradict each other.
    """
    given: dict[str, Any] = {}
    for key, value in keywords.items():
        setting = KEYWORDS.get(key)
        if setting is None:
            near = difflib.get_close_matches(key, KEYWORDS, n=3)
            hint = f"did you mean {', '.join(near)}?" if near else (
                f"the keywords: {', '.join(KEYWORDS)}")
            raise InputError(f"{key}: no such setting ({hint})")
        if value is not None:
            given.update(_converted(setting, key, value))
    schema.check_combinations(given, spell)
    if "shading" in given:
        methods = given["shading"]
        if len(methods) != 1:
            raise InputError(f"shading: an image has one method, got {', '.join(methods)} "
                             "(render each in turn: a Renderer rasterizes a view once for "
                             "them all)")
        given["shading"] = methods[0]
    return given


def _converted(setting: schema.Setting, key: str, value: Any) -> dict[str, Any]:
    """The settings (by name) one keyword's value sets."""
    if isinstance(setting.kind, schema.Flag):
        if not isinstance(value, (bool, np.bool_)):
            raise InputError(f"{key}: expected True or False, got {value!r}")
        return {setting.name: bool(value)}
    if isinstance(setting.kind, schema.MaterialTerms) and isinstance(value, Material):
        terms = asdict(value)
        return {"material": {t: terms[t] for t in ("ka", "kd", "ks", "ns")},
                "color": tuple(terms["color"]),
                "specular_color": tuple(terms["specular_color"])}
    items = ([value] if isinstance(value, (str, Light)) or not _is_sequence(value)
             or not setting.multiple else list(value))
    if not setting.multiple and len(items) != 1:
        raise InputError(f"{key}: expected one value, got {len(items)}")
    parsed = [_parsed(setting, key, item) for item in items]
    if not setting.multiple:
        return {setting.name: parsed[0]}
    if isinstance(setting.kind, schema.LightSpec):
        return {setting.name: tuple(parsed)}
    return {setting.name: tuple(dict.fromkeys(n for names in parsed for n in names))}


def _parsed(setting: schema.Setting, key: str, value: Any) -> Any:
    """One value read as the command line reads its text (``_text``)."""
    try:
        if isinstance(setting.kind, schema.LightSpec) and isinstance(value, Light):
            return _light(value)
        return parse_text(setting.kind, _text(value), METHODS)
    except ValueProblem as problem:
        raise InputError(f"{key}: {problem}") from None


def _light(light: Light) -> Light:
    """A ``Light`` checked as the command line checks its text (and its attenuation as a
    scene file's), so that a bad one is refused before any work."""
    parsed = parse_text(schema.LightSpec(),
                        f"{_text(light.type)}:{_text(light.vector)}:{_text(light.color)}")
    attenuation = parse_text(schema.Vector(schema.INTENSITY), _text(light.attenuation))
    if not any(attenuation):
        raise ValueProblem(f"attenuation: expected a vector that is not all zeros, got "
                           f"{light.attenuation!r}")
    return replace(parsed, attenuation=attenuation)


def _text(value: Any) -> str:
    """A Python value as the command line's text: numbers exactly (``repr``), sequences
    comma-separated, a mapping of material terms as ``ka=..,ks=..``; text as it is."""
    if isinstance(value, str):
        return value
    if isinstance(value, Mapping):
        return ",".join(f"{k}={_text(v)}" for k, v in value.items())
    if _is_sequence(value):
        return ",".join(_text(v) for v in value)
    if isinstance(value, (bool, np.bool_)):
        return repr(value)  # no number: refused with the reader's message
    if isinstance(value, (int, np.integer)):
        return str(int(value))
    if isinstance(value, (float, np.floating)):
        number = float(value)
        return repr(number) if math.isfinite(number) else str(number)
    return repr(value)


def _is_sequence(value: Any) -> bool:
    """A list, tuple or array (not text)."""
    return isinstance(value, (Sequence, np.ndarray)) and not isinstance(value, str)
