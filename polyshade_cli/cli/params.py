"""The command line's parameters, made from the settings schema (``scene.schema``): a click
parameter type for each kind of value, converting with ``scene.values.parse_text`` and
refusing what it cannot convert with its message (click names the option), and
``schema_options``, which adds every setting's option to a command."""

from __future__ import annotations

import math
from collections.abc import Callable, Collection, Mapping
from pathlib import Path

import click

from polyshade_cli.scene import schema
from polyshade_cli.scene.values import ValueProblem, parse_text


class KindType(click.ParamType):
    """A click type converting the values of one kind (``kind``; ``methods``: the registry
    a ``schema.Method`` chooses from) with ``parse_text``; a value it refuses fails the
    parameter with the refusal's message."""

    def __init__(self, kind: schema.Kind, methods: Mapping[str, object] | None = None
                 ) -> None:
        self.kind, self.methods = kind, methods

    def convert(self, value, param, ctx):
        try:
            return parse_text(self.kind, value, self.methods)
        except ValueProblem as problem:
            self.fail(str(problem), param, ctx)


class NumberList(KindType):
    """Comma-separated finite numbers, e.g. ``1,0.5,0``, with a count and a range
    (``schema.Vector``)."""

    def __init__(self, kind: schema.Vector) -> None:
        super().__init__(kind)
        self.name = kind.what


class Number(KindType):
    """One number, not NaN: finite, or >= 0 with ``inf`` allowed (``cli_inf``)."""

    name = "X"


class Resolution(KindType):
    """``W,H``: two positive integers, each at most the kind's ``largest``."""

    name = "W,H"


class FloatRange(KindType, click.FloatRange):
    """click's ``FloatRange`` (closed: the help shows its range) for ASCII numbers, refusing
    NaN (which compares as in any range) with the range's own message."""

    def __init__(self, min: float | None = None, max: float | None = None) -> None:
        click.FloatRange.__init__(self, min, max)
        KindType.__init__(self, schema.Number(-math.inf if min is None else min,
                                              math.inf if max is None else max))


class IntRange(KindType, click.IntRange):
    """click's ``IntRange`` (closed: the help shows its range) for ASCII integers of at
    most 18 digits."""

    def __init__(self, min: int, max: int | None = None) -> None:
        click.IntRange.__init__(self, min, max)
        KindType.__init__(self, schema.Integer(min, max))


class Choice(KindType, click.Choice):
    """One of a kind's choices, compared case-insensitively, after the kind's own
    normalization (an axis may leave out its sign)."""

    def __init__(self, kind: schema.Choice) -> None:
        click.Choice.__init__(self, kind.options, case_sensitive=False)
        KindType.__init__(self, kind)

    def get_metavar(self, param, ctx) -> str:
        return "[" + "|".join(self.choices) + "]"  # as declared, not case-folded


class MethodList(KindType):
    """Comma-separated names of registered shading methods (case-insensitive), ``all`` for
    every one, in the registry's order; converted to a tuple of names without repeats. The
    names are looked up when a value is converted, so methods registered after the command
    was built are accepted too."""

    name = "METHOD[,METHOD...]"

    def __init__(self, methods: Mapping[str, object]) -> None:
        super().__init__(schema.Method(), methods)

    def shell_complete(self, ctx, param, incomplete):
        """The names (and ``all``) completing the last item of a list being typed."""
        from click.shell_completion import CompletionItem

        done, _, last = incomplete.rpartition(",")
        prefix = f"{done}," if done else ""
        return [CompletionItem(prefix + name) for name in (*self.names(), "all")
                if name.casefold().startswith(last.casefold())]

    def names(self) -> Collection[str]:
        """The names a value chooses from."""
        return self.methods


class ChannelList(MethodList):
    """Comma-separated names of data channels (``schema.ChannelList``), ``all`` for every
    one; a tuple of names without repeats."""

    name = "CHANNEL[,CHANNEL...]"

    def __init__(self, kind: schema.ChannelList) -> None:
        KindType.__init__(self, kind)

    def names(self) -> Collection[str]:
        return self.kind.options


class ViewName(KindType):
    """The name of a scene file's view: ``model.VIEW_NAME``."""

    name = "NAME"


class LightSpec(KindType):
    """``directional:X,Y,Z[:R,G,B]`` or ``point:X,Y,Z[:R,G,B]``."""

    name = "TYPE:X,Y,Z[:R,G,B]"


class MaterialSpec(KindType):
    """``ka=..,kd=..,ks=..,ns=..`` (any subset), each a number in its range
    (``schema.MATERIAL_TERMS``)."""

    name = "ka=..,kd=..,ks=..,ns=.."


def click_type(kind: schema.Kind, methods: Mapping[str, object] | None = None
               ) -> click.ParamType:
    """The click parameter type of a kind of value (``methods``: the registry the
    ``schema.Method`` kind chooses from)."""
    match kind:
        case schema.Number(cli_inf=True):
            return Number(kind)
        case schema.Number(lo=lo, hi=hi) if math.isinf(lo) and math.isinf(hi):
            return Number(kind)
        case schema.Number(lo=lo, hi=hi):
            return FloatRange(lo, hi)
        case schema.Integer(lo=lo, hi=hi):
            return IntRange(lo, hi)
        case schema.Vector():
            # a zero view-up is refused by the camera, naming the option and the scene key
            return NumberList(kind)
        case schema.Resolution():
            return Resolution(kind)
        case schema.Choice():
            return Choice(kind)
        case schema.Method():
            return MethodList(methods if methods is not None else {})
        case schema.ChannelList():
            return ChannelList(kind)
        case schema.ViewName():
            return ViewName(kind)
        case schema.OutputFile():
            return click.Path(dir_okay=False, path_type=Path)
        case schema.LightSpec():
            return LightSpec(kind)
        case schema.MaterialTerms():
            return MaterialSpec(kind)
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
