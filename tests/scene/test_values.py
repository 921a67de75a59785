"""The settings' values as text (``scene.values.parse_text``): each kind's good values and
each class of bad ones with its message; the command line's click types agree with it, and
where click's own types word the message, the words are click's."""

from __future__ import annotations

import math
from pathlib import Path

import click
import OpenImageIO as oiio
import pytest
from hypothesis import given
from hypothesis import strategies as st
from inprocess import run_cli

from polyshade_cli.cli.params import FloatRange, click_type
from polyshade_cli.limits import MAX_RESOLUTION
from polyshade_cli.scene import schema
from polyshade_cli.scene.model import UP_AXES, Light
from polyshade_cli.scene.values import ValueProblem, ascii_float, ascii_int, parse_text
from polyshade_cli.shading import METHODS

KINDS = {s.name: s.kind for s in schema.SETTINGS
         if s.flag is not None and not isinstance(s.kind, schema.OutputFile)}
"""Every kind the command line reads from text, by the name of a setting of that kind."""


def parse(name: str, text: object) -> object:
    """``text`` read as the command line reads the setting ``name``."""
    return parse_text(KINDS[name], text, METHODS)


def problem(name: str, text: object) -> str:
    """The message of the refusal of ``text`` for the setting ``name``."""
    with pytest.raises(ValueProblem) as refusal:
        parse(name, text)
    return str(refusal.value)


def click_of(kind: schema.Kind) -> click.ParamType:
    """The click type the command line reads ``kind`` with (a flag's: click's boolean)."""
    return click.BOOL if isinstance(kind, schema.Flag) else click_type(kind, METHODS)


def listed(names) -> str:
    """Names as a refusal lists them: ``'a', 'b', 'all'``."""
    return ", ".join(repr(name) for name in (*names, "all"))


# --- good values -------------------------------------------------------------------------------


GOOD = [
    ("camera_azimuth_angle", " -12.5 ", -12.5),
    ("fast_phong_tolerance", "inf", math.inf),
    ("fast_phong_tolerance", "0", 0.0),
    ("crease_angle", "180", 180.0),
    ("camera_zoom_factor", "1e-3", 1e-3),
    ("samples", "+4", 4),
    ("max_pixels", "1" + "0" * 17, 10**17),
    ("camera_position", "1,-2.5,3e2", (1.0, -2.5, 300.0)),
    ("background", "0,0.5,1", (0.0, 0.5, 1.0)),
    ("resolution", "512,512", (512, 512)),
    ("resolution", " 4 , 05 ", (4, 5)),
    ("resolution", f"{MAX_RESOLUTION},1", (MAX_RESOLUTION, 1)),
    ("up", "z", "+Z"),
    ("up", "-y", "-Y"),
    ("specular_model", "PHONG", "phong"),
    ("bit_depth", "16", "16"),
    ("aov", "Normal,id,normal", ("normal", "id")),
    ("view", "front.2-b_", "front.2-b_"),
    ("lights", "point:0,3,0:1,0.8,0.6", Light("point", (0.0, 3.0, 0.0), (1.0, 0.8, 0.6))),
    ("lights", " Directional:1,1,1", Light("directional", (1.0, 1.0, 1.0), (1.0, 1.0, 1.0))),
    ("material", "ks=0.6,NS=80", {"ks": 0.6, "ns": 80.0}),
    ("recompute_normals", " Yes", True),
    ("recompute_normals", "off", False),
]
"""Good texts of each kind (setting name, text, value)."""


@pytest.mark.parametrize(("name", "text", "value"), GOOD)
def test_a_good_text_gives_its_value(name, text, value):
    assert parse(name, text) == value


def test_method_lists_are_case_insensitive_with_all_in_the_registrys_order():
    assert parse("shading", "Phong") == ("phong",)
    assert parse("shading", "phong,all") == ("phong", *(m for m in METHODS if m != "phong"))
    assert parse_text(schema.Method(), "flat", {"Flat": None}) == ("Flat",)
    assert problem("aov", "all,foo") == f"'foo' is not one of {listed(schema.DATA_CHANNELS)}."


@pytest.mark.parametrize(("name", "value", "converted"), [
    ("resolution", (3, 4), (3, 4)),
    ("camera_position", (1.0, 2.0, 3.0), (1.0, 2.0, 3.0)),
    ("shading", ("flat",), ("flat",)),
    ("lights", Light("point", (0.0, 1.0, 0.0)), Light("point", (0.0, 1.0, 0.0))),
    ("material", {"ks": 1.0}, {"ks": 1.0}),
    ("crease_angle", 30, 30.0),
    ("samples", 4, 4),
    ("threads", 3.7, 3),  # click's int(): not refused
    ("camera_azimuth_angle", 2, 2.0),
    ("up", "+Z", "+Z"),
    ("debug", True, True),
])
def test_values_already_converted_pass_as_through_the_click_types(name, value, converted):
    assert parse(name, value) == converted
    assert click_of(KINDS[name]).convert(value, None, None) == converted


def test_a_file_path_has_no_text_form():
    with pytest.raises(TypeError, match="no text form"):
        parse_text(schema.OutputFile(), "deps.d")


def test_ascii_numbers_only():
    assert ascii_float(" 2.5e1 ") == 25.0 and math.isnan(ascii_float("nan"))
    assert ascii_int("-" + "9" * 18) == -int("9" * 18)
    for text in ("1_0", "٣", "１"):
        with pytest.raises(ValueError, match="not an ASCII number"):
            ascii_float(text)
    for text in ("1_0", "٣", "9" * 19, "1.0", "", "--1"):
        with pytest.raises(ValueError, match="not an ASCII integer"):
            ascii_int(text)


# --- bad values and their messages -------------------------------------------------------------

LONG = "9" * 45


@pytest.mark.parametrize(("name", "text", "message"), [
    # numbers without a range: finite, or >= 0 with inf
    ("camera_azimuth_angle", "inf", "expected a finite number, got 'inf'"),
    ("camera_azimuth_angle", "1_0", "expected a finite number, got '1_0'"),
    ("fast_phong_tolerance", "nan", "expected a number >= 0 or inf, got 'nan'"),
    ("fast_phong_tolerance", "-inf", "expected a number >= 0 or inf, got '-inf'"),
    # numbers in a range: click's words, the bounds as declared
    ("crease_angle", "x", "'x' is not a valid float."),
    ("crease_angle", "٣", "'٣' is not a valid float."),
    ("crease_angle", "nan", "nan is not in the range 0<=x<=180."),
    ("crease_angle", "181", "181.0 is not in the range 0<=x<=180."),
    ("camera_zoom_factor", "0", "0.0 is not in the range 0.001<=x<=1000.0."),
    ("tolerance", "inf", "inf is not in the range 0.0<=x<=255.0."),
    # integers in a range
    ("samples", "1.5", "'1.5' is not a valid integer."),
    ("threads", LONG, f"{LONG[:40] + '...'!r} is not a valid integer."),
    ("samples", "99", "99 is not in the range 1<=x<=16."),
    ("max_pixels", "0", "0 is not in the range x>=1."),
    # vectors
    ("camera_position", "a", "expected X,Y,Z, got 'a'"),
    ("camera_position", "0,0", "expected 3 finite numbers X,Y,Z, got '0,0'"),
    ("background", "nan,0,0", "expected 3 finite numbers R,G,B, got 'nan,0,0'"),
    ("background", "2,0,0", "values must lie in [0, 1], got '2,0,0'"),
    ("camera_focal_point", "1e10,0,0", "values must lie in [-1e+09, 1e+09], got '1e10,0,0'"),
    # resolutions
    ("resolution", "5", "expected W,H (two positive integers), got '5'"),
    ("resolution", "-1,5", "expected W,H (two positive integers), got '-1,5'"),
    ("resolution", "0,5", f"width and height must be between 1 and {MAX_RESOLUTION}, got '0,5'"),
    ("resolution", f"{LONG},1", f"width and height must be between 1 and {MAX_RESOLUTION}, got "
                                f"{LONG[:40] + '...'!r}"),
    # choices
    ("up", "w", f"'w' is not one of {', '.join(map(repr, UP_AXES))}."),
    ("up", "ｚ", f"'ｚ' is not one of {', '.join(map(repr, UP_AXES))}."),
    ("bit_depth", "12", "'12' is not one of '8', '16'."),
    # lists of names
    ("shading", "phongg", f"'phongg' is not one of {listed(METHODS)}."),
    ("shading", "phong,", f"'' is not one of {listed(METHODS)}."),
    # view names
    ("view", "bad name", "expected a view name (letters, digits, '_', '.', '-'), got 'bad name'"),
    ("view", "a" * 65, f"expected a view name (letters, digits, '_', '.', '-'), got {'a' * 65!r}"),
    # lights: the form, the vectors' own messages, a zero direction
    ("lights", "foo", "expected directional:X,Y,Z[:R,G,B] or point:X,Y,Z[:R,G,B], got 'foo'"),
    ("lights", "spot:1,2,3", "expected directional:X,Y,Z[:R,G,B] or point:X,Y,Z[:R,G,B], got "
                             "'spot:1,2,3'"),
    ("lights", "point:1,2,x", "expected X,Y,Z, got '1,2,x'"),
    ("lights", "point:1,2,3:-1,0,0", "values must lie in [0, 1e+06], got '-1,0,0'"),
    ("lights", "directional:0,0,0", "a light direction must not be zero, got 'directional:0,0,0'"),
    # material terms
    ("material", "ks", "expected keys ka, kd, ks, ns as key=value, got 'ks'"),
    ("material", "ks=1,shine=2", "expected keys ka, kd, ks, ns as key=value, got 'shine=2'"),
    ("material", "ks=x", "ks: expected a number, got 'x'"),
    ("material", "ks=nan", "ks: expected a finite number in [0, 1e+06], got 'nan'"),
    ("material", "ns=1e7", "ns: expected a finite number in [0, 1e+06], got '1e7'"),
    # flags
    ("debug", "maybe", "'maybe' is not a valid boolean. Recognized values: , 0, 1, f, false, n, "
                       "no, off, on, t, true, y, yes"),
])
def test_a_bad_text_is_refused_with_its_message(name, text, message):
    assert problem(name, text) == message


@pytest.mark.parametrize(("flag", "text"), [("--resolution", "0,5"), ("--crease-angle", "nan"),
                                            ("--light", "foo"), ("--material", "ks=x"),
                                            ("--shading", "phongg"), ("--up", "w"),
                                            ("--samples", "99"), ("--threads", LONG)])
def test_the_command_line_says_the_refusal_naming_the_option(tmp_path: Path, flag, text):
    name = next(s.name for s in schema.SETTINGS if s.flag == flag)
    (tmp_path / "m.obj").write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
    run = run_cli("render", str(tmp_path / "m.obj"), "-o", str(tmp_path / "m.png"), flag, text)
    assert run.returncode == 2
    assert run.stderr == (f"polyshade: error: Invalid value for '{flag}': {problem(name, text)} "
                          "(try 'polyshade render --help')\n")


# --- the click types agree ---------------------------------------------------------------------

SMALL = st.one_of(st.integers(-2, 20).map(str),
                  st.sampled_from(["0", "0.25", "1", "+3", " 1e-3 ", "07", "-0"]))
NUMBER = st.one_of(SMALL, st.floats().map(repr), st.integers(-10**20, 10**20).map(str),
                   st.sampled_from(["", " ", "1e400", "nan", "inf", "1_0", "0x10", "٣"]))
TRIPLE = st.lists(st.one_of(SMALL, NUMBER), min_size=2, max_size=4).map(",".join)
WORDS = st.text(st.characters(codec="utf-8", exclude_categories=["Cs"]), max_size=16)


def spellings(names) -> st.SearchStrategy[str]:
    """One of ``names`` (or ``all``, or nothing) in some case, maybe with spaces around; or
    a word."""
    name = st.sampled_from([*names, "all", ""])
    return st.one_of(st.tuples(name, st.sampled_from([str, str.upper, str.title, " {} ".format])
                               ).map(lambda p: p[1](p[0])), WORDS)


def texts(kind: schema.Kind) -> st.SearchStrategy[str]:
    """Texts that are often values of ``kind``, and often near misses."""
    match kind:
        case schema.Vector():
            return TRIPLE
        case schema.Resolution():
            return st.lists(st.one_of(st.integers(-2, 20000).map(str), NUMBER), min_size=1,
                            max_size=3).map(",".join)
        case schema.Choice(options=options):
            return spellings(options)
        case schema.Method():
            return st.lists(spellings(METHODS), min_size=1, max_size=3).map(",".join)
        case schema.ChannelList(options=options):
            return st.lists(spellings(options), min_size=1, max_size=3).map(",".join)
        case schema.ViewName():
            return st.one_of(WORDS, st.from_regex(r"[A-Za-z0-9_.\- ]{0,70}", fullmatch=True))
        case schema.LightSpec():
            return st.tuples(spellings(["directional", "point", "spot"]), TRIPLE,
                             st.one_of(st.just(""), TRIPLE)).map(
                lambda p: ":".join(filter(None, p)))
        case schema.MaterialTerms():
            return st.lists(st.tuples(spellings(["ka", "kd", "ks", "ns"]), NUMBER).map(
                "=".join), min_size=1, max_size=3).map(",".join)
        case schema.Flag():
            return spellings(["1", "0", "yes", "no", "true", "false", "on", "off", "t", "f"])
    return NUMBER


CASES = st.sampled_from(sorted(KINDS)).flatmap(lambda name: st.tuples(
    st.just(name), st.one_of(texts(KINDS[name]), st.sampled_from([t for _, t, _ in GOOD]))))


def outcome(convert, text: str) -> tuple[str, object]:
    """``("value", v)`` or ``("refused", message)``, as ``convert(text)`` ends."""
    try:
        return "value", convert(text)
    except ValueProblem as refusal:
        return "refused", str(refusal)
    except click.BadParameter as refusal:
        return "refused", refusal.message


@given(case=CASES)
def test_the_click_type_of_a_kind_converts_as_parse_text_does(case):
    """Both accept with the same value, or both refuse with the same message (a flag's
    click type: click's boolean, which reads its value)."""
    name, text = case
    kind = KINDS[name]
    expected = outcome(lambda t: click_of(kind).convert(t, None, None), text)
    actual = outcome(lambda t: parse_text(kind, t, METHODS), text)
    assert actual == expected


ASCII_NUMBER = st.one_of(st.floats(allow_nan=False).map(repr),
                         st.integers(-10**17, 10**17).map(lambda n: f" {n} "))
RANGES = [(s.kind.lo, s.kind.hi) for s in schema.SETTINGS if isinstance(s.kind, schema.Number)
          and not s.kind.cli_inf and math.isfinite(s.kind.lo)]


@given(bounds=st.sampled_from(RANGES), text=ASCII_NUMBER)
def test_ranges_of_numbers_say_what_clicks_float_range_says(bounds, text):
    """For the ASCII numbers but NaN click's ``FloatRange`` reads as ``float`` does, the same
    outcome as click's own type, message for message (``FloatRange(min=0.0)``: half open)."""
    ours = outcome(lambda t: parse_text(schema.Number(*bounds), t), text)
    assert ours == outcome(lambda t: click.FloatRange(*bounds).convert(t, None, None), text)
    assert (outcome(lambda t: FloatRange(min=0.0).convert(t, None, None), text)
            == outcome(lambda t: click.FloatRange(min=0.0).convert(t, None, None), text))


@given(kind=st.sampled_from([s.kind for s in schema.SETTINGS
                             if isinstance(s.kind, schema.Integer)]),
       text=st.integers(-10**18 + 1, 10**18 - 1).map(str))
def test_ranges_of_integers_say_what_clicks_int_range_says(kind, text):
    """For integers of at most 18 digits, the outcome of click's own ``IntRange``."""
    assert (outcome(lambda t: parse_text(kind, t), text)
            == outcome(lambda t: click.IntRange(kind.lo, kind.hi).convert(t, None, None), text))


def test_a_colour_may_be_an_srgb_hex_colour_on_the_command_line_and_in_scene_files(tmp_path):
    """``--background '#333333'`` and ``background = "#333333"``: the colour one sees,
    decoded to linear RGB, so the PNG stores level 0x33 where nothing is drawn; a malformed
    one is refused with the kind's message."""
    from polyshade_cli.scene.values import hex_color

    assert hex_color("#000000") == (0.0, 0.0, 0.0) and hex_color("#FFFFFF") == (1.0, 1.0, 1.0)
    assert hex_color("#333333")[0] == pytest.approx(0.0331048, abs=1e-6)
    assert hex_color("#33333") is None and hex_color("333333") is None
    mesh = tmp_path / "t.obj"
    mesh.write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
    (tmp_path / "s.toml").write_text(f'[render]\nbackground = "#336699"\n[[object]]\n'
                                     f'mesh = "{mesh}"\n')
    for args, expected in ((["--background", "#333333"], (0x33, 0x33, 0x33)),
                           ([], (0x33, 0x66, 0x99))):
        source = str(tmp_path / ("s.toml" if not args else "t.obj"))
        out = tmp_path / f"bg{len(args)}.png"
        proc = run_cli("render", source, "-o", str(out), "--resolution", "4,4", *args)
        assert proc.returncode == 0, proc.stderr
        corner = oiio.ImageBuf(str(out)).getpixel(0, 0)
        assert tuple(round(c * 255) for c in corner[:3]) == expected
    proc = run_cli("render", str(mesh), "-o", str(tmp_path / "x.png"), "--background", "#33")
    assert proc.returncode == 2 and "--background" in proc.stderr
    (tmp_path / "s.toml").write_text(f'[render]\nbackground = "#3366"\n[[object]]\n'
                                     f'mesh = "{mesh}"\n')
    proc = run_cli("render", str(tmp_path / "s.toml"), "-o", str(tmp_path / "y.png"))
    assert proc.returncode == 2 and 'or an sRGB colour "#rrggbb"' in proc.stderr
