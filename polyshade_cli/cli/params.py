"""The command line's parameters, made from the settings schema (``scene.schema``): a click
parameter type for each kind of value, each refusing what it cannot convert with a one-line
message naming the option, and ``schema_options``, which adds every setting's option to a
command."""

from __future__ import annotations

import math
import re
from collections.abc import Callable, Collection, Mapping
from pathlib import Path

import click

from polyshade_cli.scene import schema
from polyshade_cli.scene.model import LIGHT_TYPES, VIEW_NAME, Light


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


class NumberList(click.ParamType):
    """Comma-separated finite numbers, e.g. ``1,0.5,0``, with a count and a range."""

    def __init__(self, count: int, lo: float = -math.inf, hi: float = math.inf,
                 what: str = "X,Y,Z") -> None:
        self.count, self.lo, self.hi, self.name = count, lo, hi, what

    def convert(self, value, param, ctx):
        if isinstance(value, tuple):
            return value
        try:
            numbers = tuple(ascii_float(v) for v in str(value).split(","))
        except ValueError:
            self.fail(f"expected {self.name}, got {value!r}", param, ctx)
        if len(numbers) != self.count or not all(math.isfinite(v) for v in numbers):
            self.fail(f"expected {self.count} finite numbers {self.name}, got {value!r}",
                      param, ctx)
        if not all(self.lo <= v <= self.hi for v in numbers):
            self.fail(f"values must lie in [{self.lo:g}, {self.hi:g}], got {value!r}", param, ctx)
        return numbers


class Number(click.ParamType):
    """One number, not NaN: finite, or >= 0 with ``inf`` allowed (``tolerance``)."""

    name = "X"

    def __init__(self, tolerance: bool = False) -> None:
        self.tolerance = tolerance

    def convert(self, value, param, ctx):
        try:
            number = ascii_float(value)
        except (TypeError, ValueError):
            number = math.nan
        if self.tolerance and not number >= 0.0:  # also refuses NaN
            self.fail(f"expected a number >= 0 or inf, got {value!r}", param, ctx)
        if not self.tolerance and not math.isfinite(number):
            self.fail(f"expected a finite number, got {value!r}", param, ctx)
        return number


class Resolution(click.ParamType):
    """``W,H``: two positive integers, each at most ``largest``."""

    name = "W,H"

    def __init__(self, largest: int) -> None:
        self.largest = largest

    def convert(self, value, param, ctx):
        if isinstance(value, tuple):
            return value
        parts = str(value).split(",")
        if len(parts) != 2 or not all(p.strip().isascii() and p.strip().isdigit()
                                      for p in parts):
            self.fail(f"expected W,H (two positive integers), got {value!r}", param, ctx)
        if any(len(p.strip().lstrip("0")) > len(str(self.largest)) for p in parts):
            self.fail(f"width and height must be between 1 and {self.largest}, got "
                      f"{value[:40] + '...' if len(value) > 40 else value!r}", param, ctx)
        w, h = int(parts[0]), int(parts[1])
        if not (0 < w <= self.largest and 0 < h <= self.largest):
            self.fail(f"width and height must be between 1 and {self.largest}, got {value!r}",
                      param, ctx)
        return w, h


class FloatRange(click.FloatRange):
    """click's ``FloatRange`` for ASCII numbers, refusing NaN (which compares as in any
    range) with the range's own message."""

    def convert(self, value, param, ctx):
        if isinstance(value, str):
            try:
                value = ascii_float(value)
            except ValueError:
                self.fail(f"{value!r} is not a valid float.", param, ctx)
        number = super().convert(value, param, ctx)
        if math.isnan(number):
            self.fail(f"{number} is not in the range {self._describe_range()}.", param, ctx)
        return number


class IntRange(click.IntRange):
    """click's ``IntRange`` for ASCII integers of at most 18 digits."""

    def convert(self, value, param, ctx):
        if isinstance(value, str):
            try:
                value = ascii_int(value)
            except ValueError:
                self.fail(f"{value[:40] + '...' if len(value) > 40 else value!r} is not a "
                          "valid integer.", param, ctx)
        return super().convert(value, param, ctx)


class Choice(click.Choice):
    """One of a kind's choices, compared case-insensitively, after the kind's own
    normalization (an axis may leave out its sign)."""

    def __init__(self, kind: schema.Choice) -> None:
        super().__init__(kind.options, case_sensitive=False)
        self.kind = kind

    def convert(self, value, param, ctx):
        normalized = self.kind.normalize(value) if isinstance(value, str) else value
        for choice in self.choices:
            if str(normalized).casefold() == choice.casefold():
                return choice
        self.fail(f"{value!r} is not one of {', '.join(map(repr, self.choices))}.", param, ctx)

    def get_metavar(self, param, ctx) -> str:
        return "[" + "|".join(self.choices) + "]"  # as declared, not case-folded


class MethodList(click.ParamType):
    """Comma-separated names of registered shading methods (case-insensitive), ``all`` for
    every one, in the registry's order; converted to a tuple of names without repeats. The
    names are looked up when a value is converted, so methods registered after the command
    was built are accepted too."""

    name = "METHOD[,METHOD...]"

    def __init__(self, methods: Mapping[str, object]) -> None:
        self.methods = methods

    def convert(self, value, param, ctx):
        if isinstance(value, tuple):
            return value
        names: list[str] = []
        for item in str(value).split(","):
            key = item.strip().casefold()
            if key == "all":
                names.extend(self.methods)
                continue
            match = [name for name in self.methods if name.casefold() == key]
            if not match:
                choices = ", ".join(repr(name) for name in (*self.methods, "all"))
                self.fail(f"{item.strip()!r} is not one of {choices}.", param, ctx)
            names.append(match[0])
        return tuple(dict.fromkeys(names))

    def shell_complete(self, ctx, param, incomplete):
        """The method names (and ``all``) completing the last item of a list being typed."""
        from click.shell_completion import CompletionItem

        done, _, last = incomplete.rpartition(",")
        prefix = f"{done}," if done else ""
        return [CompletionItem(prefix + name) for name in (*self.methods, "all")
                if name.casefold().startswith(last.casefold())]


class ChannelList(MethodList):
    """Comma-separated names of data channels (``schema.ChannelList``), ``all`` for every
    one; a tuple of names without repeats."""

    name = "CHANNEL[,CHANNEL...]"


class ViewName(click.ParamType):
    """The name of a scene file's view: ``model.VIEW_NAME``."""

    name = "NAME"

    def convert(self, value, param, ctx):
        if not re.fullmatch(VIEW_NAME, str(value)):
            self.fail(f"expected a view name (letters, digits, '_', '.', '-'), got {value!r}",
                      param, ctx)
        return str(value)


class LightSpec(click.ParamType):
    """``directional:X,Y,Z[:R,G,B]`` or ``point:X,Y,Z[:R,G,B]``."""

    name = "TYPE:X,Y,Z[:R,G,B]"

    def convert(self, value, param, ctx):
        if isinstance(value, Light):
            return value
        parts = str(value).split(":")
        parts[0] = parts[0].strip().lower()
        if len(parts) not in (2, 3) or parts[0] not in LIGHT_TYPES:
            self.fail(f"expected directional:X,Y,Z[:R,G,B] or point:X,Y,Z[:R,G,B], "
                      f"got {value!r}", param, ctx)
        vector = click_type(schema.POSITION).convert(parts[1], param, ctx)
        color = (click_type(schema.INTENSITY_COLOR).convert(parts[2], param, ctx)
                 if len(parts) == 3 else (1.0,) * 3)
        if parts[0] == "directional" and not any(vector):
            self.fail(f"a light direction must not be zero, got {value!r}", param, ctx)
        return Light(type=parts[0], vector=vector, color=color)


class MaterialSpec(click.ParamType):
    """``ka=..,kd=..,ks=..,ns=..`` (any subset), each a number in its range
    (``schema.MATERIAL_TERMS``)."""

    name = "ka=..,kd=..,ks=..,ns=.."

    def __init__(self) -> None:
        self.ranges = {s.name: s.kind for s in schema.MATERIAL_TERMS}

    def convert(self, value, param, ctx):
        if isinstance(value, dict):
            return value
        out: dict[str, float] = {}
        for item in str(value).split(","):
            key, sep, number = item.partition("=")
            key = key.strip().lower()
            if not sep or key not in self.ranges:
                self.fail(f"expected keys {', '.join(self.ranges)} as key=value, got {item!r}",
                          param, ctx)
            try:
                out[key] = ascii_float(number)
            except ValueError:
                self.fail(f"{key}: expected a number, got {number!r}", param, ctx)
            rng = self.ranges[key]
            if not (math.isfinite(out[key]) and rng.accepts(out[key])):
                self.fail(f"{key}: expected a finite number in [{rng.lo:g}, {rng.hi:g}], got "
                          f"{number!r}", param, ctx)
        return out


def click_type(kind: schema.Kind, methods: Mapping[str, object] | None = None
               ) -> click.ParamType:
    """The click parameter type of a kind of value (``methods``: the registry the
    ``schema.Method`` kind chooses from)."""
    match kind:
        case schema.Number(cli_inf=True):
            return Number(tolerance=True)
        case schema.Number(lo=lo, hi=hi) if math.isinf(lo) and math.isinf(hi):
            return Number()
        case schema.Number(lo=lo, hi=hi):
            return FloatRange(lo, hi)
        case schema.Integer(lo=lo, hi=hi):
            return IntRange(lo, hi)
        case schema.Vector(component=c, what=what):
            # a zero view-up is refused by the camera, naming the option and the scene key
            return NumberList(3, c.lo, c.hi, what=what)
        case schema.Resolution(largest=largest):
            return Resolution(largest)
        case schema.Choice():
            return Choice(kind)
        case schema.Method():
            return MethodList(methods if methods is not None else {})
        case schema.ChannelList(options=options):
            return ChannelList(dict.fromkeys(options))
        case schema.ViewName():
            return ViewName()
        case schema.OutputFile():
            return click.Path(dir_okay=False, path_type=Path)
        case schema.LightSpec():
            return LightSpec()
        case schema.MaterialTerms():
            return MaterialSpec()
    raise TypeError(f"no command-line type for {kind}")


def schema_options(methods: Mapping[str, object], only: Collection[str] | None = None
                   ) -> Callable:
    """A decorator adding every schema setting that has a flag (or those named in ``only``)
    to a click command, in the schema's order (flags become ``is_flag`` options; defaults
    are shown)."""
    def decorate(command: Callable) -> Callable:
        for setting in reversed([s for s in schema.SETTINGS if s.flag is not None
                                 and (only is None or s.name in only)]):
            names = [setting.flag, setting.name]
            if setting.short_flag:
                names.insert(1, setting.short_flag)
            if isinstance(setting.kind, schema.Flag):
                extra = {"is_flag": True}
            else:
                extra = {"type": click_type(setting.kind, methods),
                         "multiple": setting.multiple}
                if setting.default is not None:
                    extra.update(default=setting.default, show_default=True)
            command = click.option(*names, help=schema.help_text(setting), **extra)(command)
        return command
    return decorate
