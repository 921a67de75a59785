"""Write docs/cli.md, the command-line reference, from the settings schema
(``polyshade_cli.scene.schema``) and the click commands themselves (run by ``make docs``;
``tests/cli/test_cli_reference.py`` fails when the file is stale).

Every option of every command is listed, ``render``'s grouped by topic (``TOPICS``: a new
setting without a topic stops the generator), each with its value, default, scene-file key
and meaning; then the combinations (the schema's conflicts, ``schema.OUTPUT_ONLY``, the
shading methods' own options), the exit statuses and the JSON report.
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

import click

from polyshade_cli.cli.entry import cli
from polyshade_cli.cli.params import KindType
from polyshade_cli.library import METHODS, REFUSED_UNLESS_USED
from polyshade_cli.scene import schema

ROOT = Path(__file__).resolve().parents[1]
OUTPUT = ROOT / "docs" / "cli.md"

TOPICS: dict[str, tuple[str, ...]] = {
    "Output and image": ("output", "resolution", "background", "no_background", "bit_depth",
                         "png_compression", "quality"),
    "Camera": ("camera_position", "camera_direction", "camera_focal_point", "camera_view_up",
               "camera_view_angle", "camera_orthographic", "camera_azimuth_angle",
               "camera_elevation_angle", "camera_zoom_factor", "up"),
    "Lights and material": ("lights", "ambient", "color", "material", "specular_color",
                            "specular_model"),
    "Shading methods and their options": ("shading", "tolerance", "fast_phong_tolerance",
                                          "fast_phong_eval", "crease_angle",
                                          "recompute_normals", "perspective_correct",
                                          "backface_culling"),
    "Anti-aliasing and data channels": ("samples", "aov", "debug_methods"),
    "Batches and templates": ("turntable", "view", "depfile", "contact_sheet"),
    "Checks and limits": ("drop_invalid", "max_pixels", "max_samples", "threads"),
    "Reports": ("as_json", "quiet", "debug"),
}
"""``polyshade render``'s options (click parameter names) by topic, in the tables' order."""

NO_DEFAULT = {
    "camera_position": "framed",
    "camera_direction": "-Z, framed",
    "camera_focal_point": "the bounds' centre",
    "camera_view_up": "the up axis",
    "turntable": "one view",
    "lights": "a key light",
}
"""What applies where a setting has no default value (the scene frames the camera, ...)."""

EXIT_STATUSES = (
    ("0", "success"),
    ("1", "an internal error (one line on stderr, the traceback too with `--debug`); "
          "`compare`: some pixel differs by more than `--threshold`; `batch`: a job failed, "
          "once the others are done"),
    ("2", "bad input or usage: one line on stderr naming the file or option and the problem, "
          "and nothing written (with several inputs, every input is read before the first "
          "image is written)"),
    ("130", "interrupted (Ctrl-C): one line on stderr; the images finished so far are kept, "
            "no partial file"),
    ("143", "terminated (SIGTERM): as 130"),
)

JSON_REPORT = """\
`--json` prints one object on stdout. For one image: `output` (and `outputs`), `width`,
`height`, `shading` (and `shading_by_object`), `view`, `input`, `camera`, `threads`,
`triangles` (`input`, `rasterized`, `skipped_degenerate`, `skipped_subpixel`,
`skipped_no_pixel`, `clipped`, `outside`, `culled`), `warnings` (what did not stop the
render, such as a missing MTL file or an option that changes nothing), each shading method's
report under its name (fast-phong's `fast_phong`: `triangles`, `error_sampled` and the
fallbacks by reason; auto's `auto`: `triangles` and `pixels`, each a mapping from method to
count, and `reasons`, triangles by why they took their method: `flat_within_tolerance`,
`gouraud_within_tolerance`, `phong_no_bound_held`, `phong_vanishing_normal`,
`phong_small_triangle` (too few samples for a bound to pay) and `phong_split_would_not_pay`),
`timings_s` (`load`, `prepare`, `raster`, `shade`, `write`, `total`)
and `wall_s` (the whole run). For several images, that record for each one under `renders`,
and the totals at the top level: `images`, `outputs`, the summed `triangles` and `timings_s`,
`wall_s`, `warnings`. A run that fails prints `{"error": LINE, "exit": STATUS}` instead, LINE
being the line printed on stderr.

`batch --json` adds `skipped` and `reasons` (the images rendered, by why) and `decide_s`;
with `--dry-run`, `{"dry_run": true, "images", "skipped", "reasons", "would_render"}`
([batch.md](batch.md)). `info --json` prints one object per mesh (a list of them for
several meshes), `compare --json` one of the comparison."""
"""The JSON report, as docs/usage.md describes it."""


def number_text(kind: schema.Number) -> str:
    """The numbers a ``schema.Number`` accepts on the command line."""
    return kind.text + (", or inf" if kind.cli_inf else "")


def value_syntax(kind: schema.Kind) -> str:
    """What the command line accepts for a kind of value, in a few words."""
    match kind:
        case schema.Number():
            return number_text(kind)
        case schema.Integer():
            return kind.text
        case schema.Vector(component=component, nonzero=nonzero, what=what):
            bounds = component.text.removeprefix("a number ").removeprefix("a ")
            return f"{what}, each {bounds}" + (", not all zero" if nonzero else "")
        case schema.Resolution(largest=largest):
            return f"W,H, integers in [1, {largest}]"
        case schema.Choice(options=options):
            return ", ".join(f"`{o}`" for o in options) + " (any case)"
        case schema.Method():
            return _names(METHODS)
        case schema.ChannelList(options=options):
            return _names(options)
        case schema.ViewName():
            return "the name of a `[[view]]`"
        case schema.OutputFile():
            return "a file"
        case schema.Flag():
            return "flag"
        case schema.LightSpec():
            return "`directional` or `point`, then X,Y,Z and optionally R,G,B"
        case schema.MaterialTerms():
            return "; ".join(f"{s.name}: {number_text(s.kind)}" for s in schema.MATERIAL_TERMS)
    raise TypeError(f"no value syntax for {kind}")


def _names(names: Any) -> str:
    """Comma-separated names of ``names`` or ``all``."""
    return "comma-separated " + ", ".join(f"`{n}`" for n in (*names, "all"))


def shown(value: Any) -> str:
    """A default as the command line writes it: ``1024,768``, ``0.1,0.1,0.1``, ``30``."""
    if isinstance(value, tuple):
        return ",".join(shown(v) for v in value)
    return f"{value:g}" if isinstance(value, float) else str(value)


def split_default(help_text: str) -> tuple[str, str | None]:
    """A help text without its trailing ``[default]`` (words, not a range such as
    ``[0, 1]``), and that default."""
    found = re.fullmatch(r"(.*?)\s*\[([^\]]*[a-z][^\]]*)\]\.?", help_text, re.DOTALL)
    if found is None:
        return help_text, None
    return found.group(1).rstrip(".;,") + ".", found.group(2)


def setting_default(setting: schema.Setting) -> str:
    """A schema setting's default as the reference shows it."""
    if setting.shown_default is not None:
        return setting.shown_default
    if isinstance(setting.kind, schema.Flag):
        return "off"
    if isinstance(setting.kind, schema.MaterialTerms):
        return ",".join(f"{s.name}={shown(schema.model_default(s))}"
                        for s in schema.MATERIAL_TERMS)
    value = schema.model_default(setting)
    if value == ():
        return "none"
    if value is None:
        return NO_DEFAULT.get(setting.name, "none")
    return shown(value)


def scene_key(setting: schema.Setting) -> str:
    """Where a scene file holds a setting: ``[camera] position``, ``[[light]]``, or ``-``."""
    if setting.name == "lights":
        return "`[[light]]`"
    if setting.name == "view":
        return "`[[view]]`"
    if setting.toml is None:
        return "-"
    if setting.section == "material":
        return f"`[object.material] {setting.toml}`"
    return f"`[{setting.section}] {setting.toml}`"


def metavar(option: click.Option, ctx: click.Context) -> str:
    """The option's value placeholder (``N`` and ``X`` for click's ranges)."""
    if option.is_flag:
        return ""
    if isinstance(option.type, click.IntRange):
        return "N"
    if isinstance(option.type, click.FloatRange) and option.metavar is None:
        return "X"
    shown_name = option.make_metavar(ctx)
    return option.name.upper() if shown_name == "TEXT" and option.name else shown_name


def click_value(option: click.Option) -> str:
    """The values an option outside the schema accepts."""
    if option.is_flag:
        return "flag"
    if isinstance(option.type, KindType):
        return value_syntax(option.type.kind)
    if isinstance(option.type, click.IntRange):
        return schema.Integer(option.type.min, option.type.max).text
    if isinstance(option.type, click.Path):
        return "a folder" if not option.type.file_okay else "a path"
    return "text"


def option_cell(option: click.Option, ctx: click.Context) -> str:
    """``-o, --output TEXT``: every name of the option, then its placeholder."""
    names = ", ".join(f"`{name}`" for name in sorted(option.opts, key=len))
    placeholder = metavar(option, ctx)
    return names + (f" `{placeholder}`" if placeholder else "")


def from_schema(option: click.Option) -> schema.Setting | None:
    """The schema setting an option was made from (``cli.params.schema_options``; ``info``'s
    ``--drop-invalid`` takes its help), or None for a command's own option (``study``'s
    ``--quiet`` is not ``render``'s)."""
    setting = schema.BY_NAME.get(option.name or "")
    if setting is None or setting.flag not in option.opts:
        return None
    return setting if option.help in (setting.help, schema.help_text(setting)) else None


def row(option: click.Option, ctx: click.Context, with_key: bool) -> str:
    """One table row: option, value, default (, scene file), meaning."""
    setting = from_schema(option)
    if setting is not None:
        meaning, bracket = split_default(setting.help)
        default = bracket or setting_default(setting)
        value = value_syntax(setting.kind)
        key = scene_key(setting)
    else:
        meaning, bracket = split_default(option.help or "")
        default = bracket or ("off" if option.is_flag else
                              shown(option.default) if option.show_default else "-")
        value, key = click_value(option), "-"
    cells = [option_cell(option, ctx), value, default, *([key] if with_key else []), meaning]
    return "| " + " | ".join(c.replace("|", "\\|") for c in cells) + " |"


def table(options: list[click.Option], ctx: click.Context, with_key: bool) -> list[str]:
    """A markdown table of ``options``."""
    head = ["option", "value", "default", *(["scene file"] if with_key else []), "meaning"]
    return ["| " + " | ".join(head) + " |", "|" + "---|" * len(head),
            *(row(o, ctx, with_key) for o in options), ""]


def options_of(command: click.Command) -> dict[str, click.Option]:
    """A command's options by parameter name, in its ``--help`` order."""
    return {p.name: p for p in command.params if isinstance(p, click.Option)}


def usage(command: click.Command, ctx: click.Context) -> str:
    """``polyshade render INPUT... [OPTIONS]``."""
    return f"polyshade {command.name} " + " ".join(command.collect_usage_pieces(ctx))


def command_section(command: click.Command) -> list[str]:
    """The heading, description and option tables of one command."""
    ctx = click.Context(command, info_name=command.name)
    text = (command.help or "").split("\n\n")[0]
    lines = [f"## `{usage(command, ctx)}`", "", " ".join(text.split()), ""]
    options = options_of(command)
    if command.name != "render":
        return lines + table(list(options.values()), ctx, with_key=False)
    placed = [name for names in TOPICS.values() for name in names]
    missing = sorted(set(options) - set(placed))
    if missing:
        raise SystemExit(f"make_cli_reference.py: render options without a topic: {missing}")
    for topic, names in TOPICS.items():
        lines += [f"### {topic}", "", *table([options[n] for n in names], ctx, with_key=True)]
    return lines


def combinations() -> list[str]:
    """The combinations table: conflicts, output-only settings, methods' own options."""
    lines = ["## Combinations", "",
             "Options that cannot work together are refused (exit 2), decided once per "
             "setting in the schema (`polyshade_cli/scene/schema.py`). A scene file may hold "
             "both of a conflicting pair: its settings are defaults that the command line "
             "overrides.", "", "| combination | outcome |", "|---|---|"]
    pairs = sorted({tuple(sorted((s.name, o))) for s in schema.SETTINGS for o in s.conflicts})
    for a, b in pairs:
        lines.append(f"| `{schema.spell(a)}` with `{schema.spell(b)}` | error (exit 2) |")
    for name, (suffixes, _) in schema.OUTPUT_ONLY.items():
        default = schema.BY_NAME[name].default
        accepted = f" (its default, {default}, is accepted anywhere)" if default else ""
        lines.append(f"| `{schema.spell(name)}` with an output other than "
                     f"{', '.join(suffixes)} | error (exit 2){accepted} |")
    for setting in schema.SETTINGS:
        owners = [key for key, m in METHODS.items() if setting.field in m.options]
        if not owners or setting.flag is None:
            continue
        used = " or ".join(f"`{key}`" for key in owners)
        outcome = ("error (exit 2)" if setting.name in REFUSED_UNLESS_USED
                   else "warning (stderr and the JSON `warnings`): it changes nothing")
        lines.append(f"| `{setting.flag}` while no object is shaded with {used} | {outcome} |")
    return [*lines, ""]


def reference() -> str:
    """The text of docs/cli.md."""
    lines = ["# Command-line reference", "",
             "Every command and option of `polyshade`, generated by `make docs` "
             "(`docs/make_cli_reference.py`) from the settings schema "
             "(`polyshade_cli/scene/schema.py`) and the commands; a test fails when it is "
             "stale. `polyshade COMMAND --help` prints the same help texts; `-h` is "
             "`--help`, and `polyshade --version` prints the version.", "",
             "| command | what it does |", "|---|---|"]
    commands = list(cli.commands.values())
    lines += [f"| [`{c.name}`](#{anchor(c)}) | {c.short_help} |" for c in commands]
    lines += ["", "Choices are case-insensitive (`--shading Phong`, `--up y`). Colours are "
              "linear RGB in [0, 1] (`0.2,0.2,0.2`, stored in a PNG as level 124), or the "
              "sRGB colour one sees as `#rrggbb` (`--background '#333333'`, stored as level "
              "0x33; in scene files `\"#333333\"` too). Options given to `render` override "
              "the scene file's settings ([scene-format.md](scene-format.md)).", ""]
    for command in commands:
        lines += command_section(command)
    lines += combinations()
    lines += ["## Exit statuses", "", "| status | meaning |", "|---|---|",
              *(f"| {code} | {meaning} |" for code, meaning in EXIT_STATUSES), "",
              "## The JSON report", "", JSON_REPORT, ""]
    return "\n".join(lines)


def anchor(command: click.Command) -> str:
    """The GitHub anchor of a command's heading."""
    ctx = click.Context(command, info_name=command.name)
    return re.sub(r"[^a-z0-9 _-]", "", usage(command, ctx).lower()).replace(" ", "-")


def main() -> None:
    OUTPUT.write_text(reference())


if __name__ == "__main__":
    main()
