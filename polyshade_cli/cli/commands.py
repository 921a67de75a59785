"""The commands: ``polyshade render INPUT... -o OUTPUT [options]`` and ``polyshade study``,
and ``main``, which turns errors into exit statuses.

Exit status: 0 on success, 2 for bad input or usage (one line on stderr naming the file or
option and the problem; nothing written), 1 for an internal error (one line; the traceback
too with ``--debug``), 130/143 when interrupted.
"""

from __future__ import annotations

import json
import signal
import sys
import time
import traceback
from dataclasses import replace
from pathlib import Path

import click
from click.core import ParameterSource

from polyshade_cli import __version__
from polyshade_cli.cli.guards import (
    available_cores,
    check_memory,
    check_pixels,
    ignored_method_options,
    memory_available,
    plan_outputs,
)
from polyshade_cli.cli.params import schema_options
from polyshade_cli.cli.reports import merge_reports, render_one
from polyshade_cli.errors import InputError, Terminated, raise_terminated
from polyshade_cli.io.image import check_output_path
from polyshade_cli.io.meshdata import MeshData
from polyshade_cli.pipeline.render import check_camera, load_meshes, validate_scene
from polyshade_cli.scene import schema
from polyshade_cli.scene.model import Scene, SceneObject
from polyshade_cli.scene.reader import load_scene
from polyshade_cli.scene.schema import apply_overrides
from polyshade_cli.shading import METHODS

EXAMPLES = """
\b
Examples:
  polyshade render bunny.ply -o bunny.png
  polyshade render bunny.ply -o bunny.exr --shading gouraud --resolution 1920,1080
  polyshade render scenes/still-life.toml -o still-life.png --json
  polyshade render a.obj b.ply -o 'out/{model}.png' --shading flat
  polyshade render teapot.obj -o t.png --camera-azimuth-angle 30 \\
      --light directional:1,1,1 --light point:0,3,0:1,0.8,0.6 --material ks=0.6,ns=80
"""


@click.group(context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(__version__, prog_name="polyshade")
def cli() -> None:
    """polyshade: render polygon meshes from the command line with flat, Gouraud, Phong and
    Fast Phong shading."""


@cli.command(epilog=EXAMPLES, short_help="Render meshes or scene files into PNG or EXR images.")
@click.argument("inputs", metavar="INPUT...", nargs=-1, required=True)
@click.option("-o", "--output", required=True,
              help="Output image (.png or .exr). With several inputs it must contain {model}, "
                   "replaced by each input's file name without extension.")
@schema_options(METHODS)
@click.pass_context
def render(ctx: click.Context, inputs: tuple[str, ...], output: str, **opts) -> None:
    """Render INPUT (a mesh: .obj, .ply, .stl, .off; or a scene: .toml) into OUTPUT.
    Options given here override the scene file."""
    given = {name: value for name, value in opts.items()
             if ctx.get_parameter_source(name) == ParameterSource.COMMANDLINE}
    schema.check_combinations(given)
    jobs = plan_outputs(inputs, output)
    for _, out in jobs:
        check_output_path(out)
        schema.check_output(given, out.suffix)
    threads = opts["threads"] or available_cores()
    scenes = [apply_overrides(read_input(Path(src)), given) for src, _ in jobs]
    scenes = [replace(s, render=replace(s.render, threads=threads)) for s in scenes]
    for scene in scenes:
        validate_scene(scene)
        check_pixels(scene, opts["max_pixels"])
        check_memory(scene, memory_available())
    ignored = ignored_method_options(given, scenes, METHODS)
    # Every input is read before any output is written: a bad input writes nothing.
    meshes: dict[Path, MeshData] = {}
    load_s = [load_new_meshes(scene, meshes) for scene in scenes]
    for scene in scenes:
        check_memory(scene, memory_available(), meshes)
        check_camera(scene, meshes)
    if not opts["quiet"]:
        for warning in [*ignored, *(w for mesh in meshes.values() for w in mesh.warnings)]:
            click.echo(f"polyshade: warning: {warning}", err=True)
    reports = [render_one(scene, meshes, seconds, out, int(opts["bit_depth"]), ignored)
               for scene, seconds, (_, out) in zip(scenes, load_s, jobs, strict=True)]
    if not opts["quiet"]:
        for r in reports:
            click.echo(f"wrote {r['outputs'][0]} ({r['width']}x{r['height']}, {r['shading']}, "
                       f"{r['triangles']['input']} triangles, {r['timings_s']['total']:.2f} s)",
                       err=True)
    if opts["as_json"]:
        click.echo(json.dumps(reports[0] if len(reports) == 1 else merge_reports(reports)))


def read_input(path: Path) -> Scene:
    """A scene file, or a bare mesh as a one-object scene."""
    if path.suffix.lower() == ".toml":
        return load_scene(path, METHODS)
    return Scene(objects=(SceneObject(mesh=path),))


def load_new_meshes(scene: Scene, meshes: dict[Path, MeshData]) -> float:
    """Load the scene's meshes that are not in ``meshes`` yet into it; return the seconds
    it took."""
    start = time.perf_counter()
    load_meshes(scene, meshes)
    return time.perf_counter() - start


@cli.command(short_help="Measure every method's speed against its accuracy (docs/study).")
@click.option("-o", "--output", "out_dir", type=click.Path(file_okay=False, path_type=Path),
              default=Path("docs/study"), show_default=True, help="Folder for the results.")
@click.option("--quick", is_flag=True, help="A small sweep (under two minutes), for CI.")
@click.option("--quiet", is_flag=True, help="No progress lines on stderr.")
def study(out_dir: Path, quick: bool, quiet: bool) -> None:
    """Measure every method's speed against its accuracy on analytic scenes: results.csv,
    failures.csv, speed-vs-accuracy.png/.svg, failures.png and contact-sheet.png in
    OUTPUT."""
    try:
        import matplotlib  # noqa: F401 - checked before the sweep, used by plots
    except ImportError:
        raise InputError("polyshade study needs matplotlib: pip install 'polyshade[study]'"
                         ) from None
    from polyshade_cli.study import plots
    from polyshade_cli.study.sweep import (
        FAILURE_COLUMNS,
        StudySettings,
        failure_map,
        run_study,
        write_csv,
    )

    if out_dir.exists() and not out_dir.is_dir():
        raise InputError(f"{out_dir}: not a directory")
    settings = StudySettings.quick() if quick else StudySettings()
    rows = run_study(settings, progress=(lambda _: None) if quiet
                     else (lambda line: click.echo(line, err=True)))
    failure_rows = failure_map(quick)
    out_dir.mkdir(parents=True, exist_ok=True)
    write_csv(rows, out_dir / "results.csv")
    write_csv(failure_rows, out_dir / "failures.csv", FAILURE_COLUMNS)
    plots.speed_vs_accuracy(rows, out_dir)
    plots.failures(rows, failure_rows, out_dir)
    plots.contact_sheet(out_dir, settings)
    if not quiet:
        click.echo(f"polyshade: wrote {out_dir}/results.csv and its pictures", err=True)


def main(argv: list[str] | None = None) -> None:
    """Entry point: run the command line and turn errors into exit statuses."""
    args = sys.argv[1:] if argv is None else argv
    signal.signal(signal.SIGTERM, raise_terminated)
    try:
        code = cli.main(args=args, prog_name="polyshade", standalone_mode=False)
    except click.UsageError as exc:
        path = exc.ctx.command_path if exc.ctx else "polyshade"
        message = ("missing command" if isinstance(exc, click.exceptions.NoArgsIsHelpError)
                   else exc.format_message())
        click.echo(f"polyshade: error: {message} (try '{path} --help')", err=True)
        sys.exit(2)
    except InputError as exc:
        click.echo(f"polyshade: error: {exc}", err=True)
        sys.exit(2)
    except (KeyboardInterrupt, click.Abort):
        click.echo("polyshade: interrupted", err=True)
        sys.exit(130)
    except Terminated:
        click.echo("polyshade: terminated", err=True)
        sys.exit(143)
    except Exception as exc:  # noqa: BLE001 - the last line of defence: one line, exit 1
        click.echo(f"polyshade: internal error: {type(exc).__name__}: {exc}", err=True)
        if "--debug" in args:
            traceback.print_exc()
        sys.exit(1)
    sys.exit(code if isinstance(code, int) else 0)
