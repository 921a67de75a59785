"""Parameter types of the command line: comma-separated numbers, resolutions, lights and
materials, each refusing what it cannot convert with a one-line message naming the option."""

from __future__ import annotations

import math

import click

from polyshade_cli.scene.model import (
    LIGHT_TYPES,
    MAX_COORDINATE,
    MAX_EXPONENT,
    MAX_INTENSITY,
    MAX_RESOLUTION,
    Light,
)


class NumberList(click.ParamType):
    """Comma-separated finite numbers, e.g. ``1,0.5,0``, with a count and a range."""

    def __init__(self, count: int, lo: float = -math.inf, hi: float = math.inf,
                 what: str = "X,Y,Z") -> None:
        self.count, self.lo, self.hi, self.name = count, lo, hi, what

    def convert(self, value, param, ctx):
        if isinstance(value, tuple):
            return value
        try:
            numbers = tuple(float(v) for v in str(value).split(","))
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
            number = float(value)
        except (TypeError, ValueError):
            number = math.nan
        if self.tolerance and not number >= 0.0:  # also refuses NaN
            self.fail(f"expected a number >= 0 or inf, got {value!r}", param, ctx)
        if not self.tolerance and not math.isfinite(number):
            self.fail(f"expected a finite number, got {value!r}", param, ctx)
        return number


class Resolution(click.ParamType):
    """``W,H``: two positive integers."""

    name = "W,H"

    def convert(self, value, param, ctx):
        if isinstance(value, tuple):
            return value
        parts = str(value).split(",")
        if len(parts) != 2 or not all(p.strip().isascii() and p.strip().isdigit()
                                      for p in parts):
            self.fail(f"expected W,H (two positive integers), got {value!r}", param, ctx)
        w, h = int(parts[0]), int(parts[1])
        if not (0 < w <= MAX_RESOLUTION and 0 < h <= MAX_RESOLUTION):
            self.fail(f"width and height must be between 1 and {MAX_RESOLUTION}, got {value!r}",
                      param, ctx)
        return w, h


class LightSpec(click.ParamType):
    """``directional:X,Y,Z[:R,G,B]`` or ``point:X,Y,Z[:R,G,B]``."""

    name = "TYPE:X,Y,Z[:R,G,B]"

    def convert(self, value, param, ctx):
        if isinstance(value, Light):
            return value
        parts = str(value).split(":")
        if len(parts) not in (2, 3) or parts[0] not in LIGHT_TYPES:
            self.fail(f"expected directional:X,Y,Z[:R,G,B] or point:X,Y,Z[:R,G,B], "
                      f"got {value!r}", param, ctx)
        vector = XYZ.convert(parts[1], param, ctx)
        color = RGB_INTENSITY.convert(parts[2], param, ctx) if len(parts) == 3 else (1.0,) * 3
        if parts[0] == "directional" and not any(vector):
            self.fail(f"a light direction must not be zero, got {value!r}", param, ctx)
        return Light(type=parts[0], vector=vector, color=color)


class MaterialSpec(click.ParamType):
    """``ka=..,kd=..,ks=..,ns=..`` (any subset), each a number >= 0 (ka, kd, ks at most
    ``MAX_INTENSITY``, ns at most ``MAX_EXPONENT``)."""

    name = "ka=..,kd=..,ks=..,ns=.."
    keys = ("ka", "kd", "ks", "ns")

    def convert(self, value, param, ctx):
        if isinstance(value, dict):
            return value
        out: dict[str, float] = {}
        for item in str(value).split(","):
            key, sep, number = item.partition("=")
            key = key.strip()
            if not sep or key not in self.keys:
                self.fail(f"expected keys {', '.join(self.keys)} as key=value, got {item!r}",
                          param, ctx)
            try:
                out[key] = float(number)
            except ValueError:
                self.fail(f"{key}: expected a number, got {number!r}", param, ctx)
            top = MAX_EXPONENT if key == "ns" else MAX_INTENSITY
            if not (math.isfinite(out[key]) and 0.0 <= out[key] <= top):
                self.fail(f"{key}: expected a finite number in [0, {top:g}], got {number!r}",
                          param, ctx)
        return out


XYZ = NumberList(3, -MAX_COORDINATE, MAX_COORDINATE)


RGB = NumberList(3, 0.0, 1.0, what="R,G,B")


RGB_INTENSITY = NumberList(3, 0.0, MAX_INTENSITY, what="R,G,B")
