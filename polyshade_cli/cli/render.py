"""``polyshade render INPUT... -o OUTPUT [options]``: meshes or scene files into images,
each input's shadings and views planned (``plan``), checked before any mesh is loaded
(``guards``), rendered (``rendering``) and reported (``reports``)."""

from __future__ import annotations

import json
import sys
import time
from dataclasses import replace
from pathlib import Path

import click
from click.core import ParameterSource

from polyshade_cli.cli.contact_sheet import (
    cell_of,
    check_contact_sheet,
    write_contact_sheet,
)
from polyshade_cli.cli.depfile import check_depfile_paths, files_found, write_depfile
from polyshade_cli.cli.guards import (
    Limits,
    check_nothing_read_is_written,
    check_plan,
    load_plan,
    memory_available,
)
from polyshade_cli.cli.params import schema_options
from polyshade_cli.cli.plan import distinct_settings, parse_template, plan_images, read_input
from polyshade_cli.cli.progress import Progress
from polyshade_cli.cli.rendering import WrittenImage, make_folders, render_planned
from polyshade_cli.cli.reports import (
    image_report,
    one_line,
    run_report,
    warning_lines,
    wrote_line,
)
from polyshade_cli.io.image import ImageEncoding
from polyshade_cli.library import METHODS, ignored_method_options
from polyshade_cli.scene import schema

EXAMPLES = """
\b
Examples:
  polyshade render bunny.ply -o bunny.png
  polyshade render bunny.ply -o bunny.exr --shading gouraud --resolution 1920,1080
  polyshade render scenes/still-life.toml -o still-life.png --json
  polyshade render a.obj b.ply -o 'out/{model}.png' --shading flat
  polyshade render bunny.ply -o 'out/{model}-{shading}-{view:02d}.png' \\
      --shading all --turntable 8 --depfile out/bunny.d --contact-sheet out/sheet.png
  polyshade render teapot.obj -o t.png --camera-azimuth-angle 30 \\
      --light directional:1,1,1 --light point:0,3,0:1,0.8,0.6 --material ks=0.6,ns=80
"""


@click.command(epilog=EXAMPLES, short_help="Render meshes or scene files into PNG or EXR images.")
@click.argument("inputs", metavar="INPUT...", nargs=-1, required=True)
@click.option("-o", "--output", required=True, multiple=True,
              help="Output image (.png, .tif, .jpg or .exr), a template with the fields "
                   "{model} (each input's file name without extension), {shading}, {view}, "
                   "{width} and {height}; Python format specs allowed ({view:03d}). Missing "
                   "folders are made.")
@schema_options(METHODS)
@click.pass_context
def render(ctx: click.Context, inputs: tuple[str, ...], output: tuple[str, ...], **opts
           ) -> None:
    """Render INPUT (a mesh: .obj, .ply, .stl, .off; or a scene: .toml) into OUTPUT: one
    image per input, shading and view, each view rasterized once for all its shadings.
    Options given here override the scene file."""
    start = time.perf_counter()
    given = {name: value for name, value in opts.items()
             if ctx.get_parameter_source(name) == ParameterSource.COMMANDLINE}
    schema.check_combinations(given)
    if len(output) > 1:
        raise click.UsageError(f"-o/--output given {len(output)} times: one output name (a "
                               "template makes several images)", ctx)
    template = parse_template(output[0])
    shadings = list(dict.fromkeys(name for names in given.pop("shading", ()) for name in names))
    if "aov" in given:  # repeated lists add up, as --shading's
        given["aov"] = tuple(dict.fromkeys(name for names in given["aov"] for name in names))
    scenes = [read_input(Path(src)) for src in inputs]
    scenes = [replace(s, render=replace(s.render, threads=opts["threads"])) for s in scenes]
    plan = plan_images(inputs, scenes, given, shadings, template, opts["debug_methods"])
    depfile = opts["depfile"]
    check_plan(plan, given, Limits(opts["max_pixels"], opts["max_samples"],
                                   memory_available()), depfile)
    ignored = ignored_method_options(given, distinct_settings(plan), METHODS)
    if given.get("turntable"):
        ignored += [f"--turntable: {src}: its [[view]] tables are not used (the turntable "
                    "turns its [camera])" for src, scene in zip(inputs, scenes, strict=True)
                    if scene.views]
    # Every input is read before any output is written: a bad input writes nothing.
    meshes, load_s = load_plan(plan, len(inputs))
    found = [f for src, scene in zip(inputs, scenes, strict=True)
             for f in files_found(src, scene, meshes)]
    check_nothing_read_is_written(plan, depfile, found)
    written = [f for image in plan for f in image.files]
    if depfile is not None:
        check_depfile_paths(depfile, written, inputs, found)
    sheet = opts["contact_sheet"]
    if sheet is not None:
        check_contact_sheet(sheet, [*written, *([str(depfile)] if depfile else [])],
                            [*inputs, *found])
    make_folders(plan, depfile)
    quiet = opts["quiet"]
    if not quiet:
        for line in warning_lines([*ignored, *(w for mesh in meshes.values()
                                               for w in mesh.warnings)]):
            click.echo(line, err=True)
    records, cells = [], []
    show_view = any(image.view != 0 for image in plan)
    with Progress(len(plan), sys.stderr, enabled=not quiet) as progress:
        def on_written(written: WrittenImage) -> None:
            records.append(image_report(written, meshes, ignored))
            cells.append(cell_of(written.planned))
            progress.advance(None if quiet else one_line(wrote_line(records[-1], show_view)))
        encoding = ImageEncoding(int(opts["bit_depth"]), opts["png_compression"],
                                 opts["quality"])
        render_planned(plan, meshes, load_s, encoding, on_written)
    if sheet is not None:
        write_contact_sheet(sheet, cells, encoding.compression)
    if depfile is not None:
        write_depfile(depfile, written, inputs, found)
    if opts["as_json"]:
        click.echo(json.dumps(run_report(records, time.perf_counter() - start)))
