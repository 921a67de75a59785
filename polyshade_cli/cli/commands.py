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
    DEFAULT_MAX_PIXELS,
    available_cores,
    check_memory,
    check_pixels,
    memory_available,
    plan_outputs,
)
from polyshade_cli.cli.params import (
    RGB,
    RGB_INTENSITY,
    XYZ,
    LightSpec,
    MaterialSpec,
    Number,
    Resolution,
)
from polyshade_cli.cli.reports import merge_reports, render_one
from polyshade_cli.errors import InputError
from polyshade_cli.io.meshdata import MeshData
from polyshade_cli.scene.model import (
    FAST_PHONG_EVALUATIONS,
    MAX_THREADS,
    SPECULAR_MODELS,
    UP_AXES,
    VIEW_ANGLE_RANGE,
    CameraSettings,
    RenderSettings,
    Scene,
    SceneObject,
)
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


@cli.command(epilog=EXAMPLES)
@click.argument("inputs", metavar="INPUT...", nargs=-1, required=True)
@click.option("-o", "--output", required=True,
              help="Output image (.png or .exr). With several inputs it must contain {model}, "
                   "replaced by each input's file name without extension.")
@click.option("--shading", type=click.Choice(list(METHODS)), help="Shading method [phong].")
@click.option("--resolution", type=Resolution(), help="Image size in pixels [1024,768].")
@click.option("--background", type=RGB, help="Background colour, linear RGB in [0, 1] [0,0,0].")
@click.option("--no-background", is_flag=True, help="Transparent background (alpha 0).")
@click.option("--camera-position", type=XYZ, help="Camera position (world).")
@click.option("--camera-focal-point", type=XYZ, help="Point the camera looks at.")
@click.option("--camera-view-up", type=XYZ, help="Camera view-up direction.")
@click.option("--camera-view-angle", type=click.FloatRange(*VIEW_ANGLE_RANGE),
              help="Vertical field of view in degrees [30].")
@click.option("--camera-orthographic", is_flag=True, help="Parallel projection.")
@click.option("--camera-azimuth-angle", type=Number(),
              help="Turn the camera about the view-up axis through the focal point (degrees).")
@click.option("--camera-elevation-angle", type=Number(),
              help="Turn the camera up about its right axis through the focal point (degrees).")
@click.option("--up", type=click.Choice(UP_AXES), help="World up axis [+Y].")
@click.option("--light", "lights", type=LightSpec(), multiple=True,
              help="directional:X,Y,Z[:R,G,B] (direction towards the light) or "
                   "point:X,Y,Z[:R,G,B] (position). Repeatable. Replaces the scene's lights.")
@click.option("--ambient", type=RGB_INTENSITY, help="Ambient intensity Ia [0.1,0.1,0.1].")
@click.option("--color", type=RGB, help="Diffuse colour Od of every object.")
@click.option("--material", type=MaterialSpec(), help="ka=..,kd=..,ks=..,ns=.. of every object.")
@click.option("--specular-color", type=RGB, help="Specular colour Os of every object.")
@click.option("--specular-model", type=click.Choice(SPECULAR_MODELS),
              help="blinn: (N.H)^ns; phong: (R.V)^ns [blinn].")
@click.option("--crease-angle", type=click.FloatRange(0, 180),
              help="Split vertex normals where faces meet at more than this angle [60].")
@click.option("--recompute-normals", is_flag=True, help="Ignore the normals stored in the file.")
@click.option("--perspective-correct", is_flag=True,
              help="Interpolate attributes perspective-correctly (default: in screen space).")
@click.option("--backface-culling", is_flag=True, help="Do not draw back faces.")
@click.option("--fps-tolerance", type=Number(tolerance=True),
              help="fast-phong: shade a triangle with exact Phong where its estimated error "
                   "exceeds this fraction of full intensity; inf shows the raw method "
                   "[1/255].")
@click.option("--fps-eval", type=click.Choice(FAST_PHONG_EVALUATIONS),
              help="fast-phong: evaluate the quadratics directly, or by forward differences "
                   "along scan lines (two float32 additions per pixel) [direct].")
@click.option("--drop-invalid", is_flag=True,
              help="Drop the faces that use vertices with NaN, infinite or huge coordinates "
                   "(or out-of-range indices), with a warning, instead of refusing the mesh.")
@click.option("--max-pixels", type=click.IntRange(1), default=DEFAULT_MAX_PIXELS,
              show_default=True,
              help="Refuse images with more pixels than this (a guard against typos such as "
                   "--resolution 10000,10000).")
@click.option("--threads", type=click.IntRange(1, MAX_THREADS),
              help="Threads sharing the rasterization; the image does not depend on it "
                   "[the available cores].")
@click.option("--bit-depth", type=click.Choice(["8", "16"]), default="8", show_default=True,
              help="PNG bits per channel.")
@click.option("--json", "as_json", is_flag=True, help="Print a JSON report on stdout.")
@click.option("--quiet", "-q", is_flag=True, help="Print nothing but errors.")
@click.option("--debug", is_flag=True, help="Show tracebacks of internal errors.")
@click.pass_context
def render(ctx: click.Context, inputs: tuple[str, ...], output: str, **opts) -> None:
    """Render INPUT (a mesh: .obj, .ply, .stl, .off; or a scene: .toml) into OUTPUT.
    Options given here override the scene file."""
    from polyshade_cli.io.image import check_output_path

    given = {name: value for name, value in opts.items()
             if ctx.get_parameter_source(name) == ParameterSource.COMMANDLINE}
    jobs = plan_outputs(inputs, output)
    for _, out in jobs:
        check_output_path(out)
    threads = opts["threads"] or available_cores()
    scenes = [apply_overrides(read_input(Path(src)), given) for src, _ in jobs]
    scenes = [replace(s, render=replace(s.render, threads=threads)) for s in scenes]
    for scene in scenes:
        check_pixels(scene, opts["max_pixels"])
        check_memory(scene, memory_available())
    # Every input is read before any output is written: a bad input writes nothing.
    meshes: dict[Path, MeshData] = {}
    load_s = [load_new_meshes(scene, meshes) for scene in scenes]
    for scene in scenes:
        check_memory(scene, memory_available(), meshes)
    if not opts["quiet"]:
        for mesh in meshes.values():
            for warning in mesh.warnings:
                click.echo(f"polyshade: warning: {warning}", err=True)
    reports = [render_one(scene, meshes, seconds, out, int(opts["bit_depth"]))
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
        from polyshade_cli.scene.reader import load_scene

        return load_scene(path, METHODS)
    return Scene(objects=(SceneObject(mesh=path),))


def apply_overrides(scene: Scene, given: dict) -> Scene:
    """The scene with the command-line options in ``given`` (only those actually given)
    replacing its values."""
    render_map = {"shading": "shading", "background": "background",
                  "no_background": "transparent", "specular_model": "specular_model",
                  "crease_angle": "crease_angle", "recompute_normals": "recompute_normals",
                  "perspective_correct": "perspective_correct",
                  "backface_culling": "backface_culling", "fps_tolerance": "fast_phong_tolerance",
                  "fps_eval": "fast_phong_eval", "drop_invalid": "drop_invalid"}
    camera_map = {"camera_position": "position", "camera_focal_point": "focal_point",
                  "camera_view_up": "view_up", "camera_view_angle": "view_angle",
                  "camera_orthographic": "orthographic", "camera_azimuth_angle": "azimuth",
                  "camera_elevation_angle": "elevation", "up": "up"}
    render_settings: RenderSettings = replace(
        scene.render, **{render_map[k]: v for k, v in given.items() if k in render_map})
    if "resolution" in given:
        render_settings = replace(render_settings, width=given["resolution"][0],
                                  height=given["resolution"][1])
    camera: CameraSettings = replace(
        scene.camera, **{camera_map[k]: v for k, v in given.items() if k in camera_map})
    objects = tuple(override_object(obj, given) for obj in scene.objects)
    return replace(scene, render=render_settings, camera=camera, objects=objects,
                   lights=tuple(given["lights"]) if given.get("lights") else scene.lights,
                   ambient=given.get("ambient", scene.ambient))


def override_object(obj: SceneObject, given: dict) -> SceneObject:
    """One object with the command-line material, shading and crease options applied."""
    material = obj.material
    if "color" in given:
        material = replace(material, color=given["color"])
    if "specular_color" in given:
        material = replace(material, specular_color=given["specular_color"])
    material = replace(material, **given.get("material", {}))
    return replace(obj, material=material,
                   shading=None if "shading" in given else obj.shading,
                   crease_angle=None if "crease_angle" in given else obj.crease_angle)


def load_new_meshes(scene: Scene, meshes: dict[Path, MeshData]) -> float:
    """Load the scene's meshes that are not in ``meshes`` yet into it; return the seconds
    it took."""
    from polyshade_cli.pipeline.render import load_meshes

    start = time.perf_counter()
    load_meshes(scene, meshes)
    return time.perf_counter() - start


class Terminated(Exception):
    """SIGTERM arrived: unwind (removing any temporary output) and exit 143."""


def _on_sigterm(signum, frame) -> None:
    raise Terminated


@cli.command()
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
    signal.signal(signal.SIGTERM, _on_sigterm)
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
