"""The commands: ``polyshade render INPUT... -o OUTPUT [options]`` and ``polyshade study``,
and ``main``, which turns errors into exit statuses.

Exit status: 0 on success, 2 for bad input or usage (one line on stderr naming the file or
option and the problem; nothing written), 1 for an internal error (one line; the traceback
too with ``--debug``), 130/143 when interrupted.
"""

from __future__ import annotations

import json
import os
import sys
import time
import traceback
from collections.abc import Callable, Collection
from dataclasses import replace
from itertools import groupby
from pathlib import Path

import click
from click.core import ParameterSource

from polyshade_cli import __version__
from polyshade_cli.cli.batch import WrittenImage, render_planned
from polyshade_cli.cli.compare import check_heat_map, compare_images, finite_threshold
from polyshade_cli.cli.depfile import (
    check_depfile_paths,
    file_identity,
    files_found,
    write_depfile,
)
from polyshade_cli.cli.guards import (
    Limits,
    check_memory,
    check_pixels,
    load_new_meshes,
    memory_available,
)
from polyshade_cli.cli.info import mesh_report, report_lines
from polyshade_cli.cli.manifest import Job, check_read_inside, control_character, read_manifest
from polyshade_cli.cli.params import FloatRange, schema_options
from polyshade_cli.cli.plan import PlannedImage, parse_template, plan_images, resolved
from polyshade_cli.cli.progress import Progress
from polyshade_cli.cli.record import Decision, Record, shown
from polyshade_cli.cli.reports import image_report, one_line, run_report, warning_lines
from polyshade_cli.errors import (
    InputError,
    Interrupted,
    Terminated,
    handle_signals,
    ignore_signals,
    raise_received,
)
from polyshade_cli.io.image import (
    JPEG_SUFFIXES,
    ImageEncoding,
    check_folder_takes_files,
    check_output_paths,
    check_writable_file,
    make_folder,
    write_image,
)
from polyshade_cli.io.mesh import load_mesh
from polyshade_cli.io.meshdata import MeshData
from polyshade_cli.io.temporaries import remove_dead_temporaries
from polyshade_cli.library import (
    METHODS,
    REFUSED_UNLESS_USED,
    check_camera,
    ignored_method_options,
    unused_method_options,
    validate_scene,
)
from polyshade_cli.scene import schema
from polyshade_cli.scene.model import Scene, SceneObject
from polyshade_cli.scene.reader import load_scene

EXAMPLES = """
\b
Examples:
  polyshade render bunny.ply -o bunny.png
  polyshade render bunny.ply -o bunny.exr --shading gouraud --resolution 1920,1080
  polyshade render scenes/still-life.toml -o still-life.png --json
  polyshade render a.obj b.ply -o 'out/{model}.png' --shading flat
  polyshade render bunny.ply -o 'out/{model}-{shading}-{view:02d}.png' \\
      --shading all --turntable 8 --depfile out/bunny.d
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
    make_folders(plan, depfile)
    quiet = opts["quiet"]
    if not quiet:
        for line in warning_lines([*ignored, *(w for mesh in meshes.values()
                                               for w in mesh.warnings)]):
            click.echo(line, err=True)
    records = []
    show_view = any(image.view != 0 for image in plan)
    with Progress(len(plan), sys.stderr, enabled=not quiet) as progress:
        def on_written(written: WrittenImage) -> None:
            records.append(image_report(written, meshes, ignored))
            progress.advance(None if quiet else one_line(wrote_line(records[-1], show_view)))
        encoding = ImageEncoding(int(opts["bit_depth"]), opts["png_compression"],
                                 opts["quality"])
        render_planned(plan, meshes, load_s, encoding, on_written)
    if depfile is not None:
        write_depfile(depfile, written, inputs, found)
    if opts["as_json"]:
        click.echo(json.dumps(run_report(records, time.perf_counter() - start)))


@cli.command(short_help="Render the jobs of a TOML manifest, skipping up-to-date images.")
@click.argument("manifest", type=click.Path(path_type=Path))
@click.option("--force", is_flag=True, help="Render every image, up to date or not.")
@click.option("--dry-run", is_flag=True,
              help="Render nothing: print each image that would render and why.")
@click.option("--root", type=click.Path(path_type=Path), default=None,
              help="The folder the manifest's inputs and outputs must lie in [its own].")
@click.option("--allow-outside", is_flag=True,
              help="Allow absolute paths, '..' and symlinks leading out of the root.")
@click.option("--workers", type=click.IntRange(1, 256), default=None,
              help="Render on a local Dask cluster of N worker processes [one process, no "
                   "cluster].")
@click.option("--scheduler", metavar="ADDRESS", default=None,
              help="Render on the Dask cluster of this scheduler (tcp://HOST:PORT).")
@click.option("--scheduler-file", type=click.Path(path_type=Path), default=None,
              help="Render on the Dask cluster whose scheduler wrote this file.")
@schema_options(METHODS, ("max_pixels", "max_samples"))
@click.option("--json", "as_json", is_flag=True, help="Print a JSON report on stdout.")
@click.option("--quiet", "-q", is_flag=True, help="Print nothing but errors.")
def batch(manifest: Path, force: bool, dry_run: bool, root: Path | None, allow_outside: bool,
          workers: int | None, scheduler: str | None, scheduler_file: Path | None,
          max_pixels: int, max_samples: int, as_json: bool, quiet: bool) -> None:
    """Render the jobs of MANIFEST (a TOML file: docs/batch.md): each job's inputs x
    shadings x views, as `polyshade render` would, skipping the images whose result would
    not change (a record beside the manifest keeps what made each output; --force renders
    all), in this process or on a Dask cluster. A job that fails is reported on one line
    and the others go on; the exit status is then 1."""
    start = time.perf_counter()
    clusters = [o for o, v in (("--workers", workers), ("--scheduler", scheduler),
                               ("--scheduler-file", scheduler_file)) if v is not None]
    if len(clusters) > 1:
        raise InputError(f"{clusters[0]}: cannot be combined with {clusters[1]}")
    jobs = read_manifest(manifest, METHODS, root, allow_outside)
    base = Path(os.path.realpath(root if root is not None else Path(manifest).parent))
    limits = Limits(max_pixels, max_samples, memory_available())
    planned = [plan_job(manifest, job, base, allow_outside, limits) for job in jobs]
    plans = [plan for plan, _ in planned]
    check_jobs_distinct(manifest, jobs, plans)
    book = Record.of(manifest)
    decision = book.decide(plans, force, ImageEncoding())
    ignored = [*(warning for _, warnings in planned for warning in warnings),
               *unused_defaults(manifest, jobs, plans), *filter(None, [book.warning])]
    if not quiet:
        for line in warning_lines(ignored):
            click.echo(line, err=True)
    if dry_run:
        return report_dry_run(decision, ignored, as_json, quiet)
    todo, skipped = decision.todo, decision.skipped
    records: list[dict] = []
    failed: list[str] = []

    def fail(label: str, error: BaseException) -> None:
        failed.append(one_line(f"{manifest}: {label}: {error}"))
        progress.fail(f"polyshade: error: {failed[-1]}")

    with Progress(sum(len(p) for p in todo), sys.stderr, enabled=not quiet,
                  skipped=skipped) as progress, book.saving(records):
        if clusters:
            run_on_cluster(jobs, todo, (workers, scheduler, scheduler_file),
                           None if allow_outside else base, records, progress, quiet, fail)
        else:  # input by input: a broken mesh fails its own images only, as on a cluster
            for job, plan in zip(jobs, todo, strict=True):
                for _, images in groupby(plan, key=lambda i: i.input_index):
                    try:
                        run_job(list(images), None if allow_outside else base, records,
                                progress, quiet)
                    except InputError as error:
                        fail(job.label, error)
    loaded = list(dict.fromkeys([*(w for r in records for w in r["warnings"]),
                                 *filter(None, [book.unsaved])]))
    if not quiet:
        for line in warning_lines(loaded):
            click.echo(line, err=True)
    if as_json:
        click.echo(json.dumps({"images": len(records),
                               "outputs": [o for r in records for o in r["outputs"]],
                               "skipped": skipped, "reasons": decision.counts(),
                               "decide_s": round(decision.seconds, 6), "failed": failed,
                               "warnings": [*ignored, *loaded],
                               "wall_s": round(time.perf_counter() - start, 6),
                               "client_peak_rss_mb": round(peak_rss_mb(), 1),
                               "renders": records}))
    elif not quiet and skipped:
        click.echo(f"polyshade: {skipped} images up to date", err=True)
    if failed:
        click.echo(f"polyshade: {len(failed)} failed, {len(records)} images written",
                   err=True)
        raise click.exceptions.Exit(1)


def report_dry_run(decision: Decision, warnings: list[str], as_json: bool, quiet: bool
                   ) -> None:
    """``batch --dry-run``: each image that would render and why, one line each on stdout
    (``out/a.png: resolution changed``), or with ``as_json`` the counts by reason and the
    images; the count of those up to date on stderr (not with ``quiet``)."""
    if as_json:
        click.echo(json.dumps({"dry_run": True, "images": len(decision.reasons),
                               "skipped": decision.skipped, "reasons": decision.counts(),
                               "decide_s": round(decision.seconds, 6), "warnings": warnings,
                               "would_render": [{"output": output, "reason": text}
                                                for output, (_, text)
                                                in decision.reasons.items()]}))
        return
    for output, (_, text) in decision.reasons.items():
        click.echo(one_line(f"{shown(output)}: {text}"))
    if not quiet and decision.skipped:
        click.echo(f"polyshade: {decision.skipped} images up to date", err=True)


def run_on_cluster(jobs: list[Job], todo: list[list[PlannedImage]],
                   where: tuple[int | None, str | None, Path | None], root: Path | None,
                   records: list[dict], progress: Progress, quiet: bool,
                   fail: Callable[[str, BaseException], None]) -> None:
    """Render the images ``todo`` of each job on a Dask cluster (``where``: workers,
    scheduler, scheduler file), one task for each input and view with its shadings, two
    in flight for each worker thread; ``root``: where the files its meshes read must lie
    (None: anywhere). The hidden temporaries of writers killed in a task are removed
    afterwards, those of this host's processes that are gone (``remove_dead_temporaries``:
    a worker still writing, here or on another machine, keeps its own)."""
    from polyshade_cli.cli.distributed import cluster_tasks, connected, run_tasks

    tasks = cluster_tasks(jobs, todo, root)

    def on_records(done: list[dict]) -> None:
        for record in done:
            records.append(record)
            progress.advance(None if quiet else one_line(wrote_line(record, True)))

    try:
        with connected(*where) as client:
            for plan in todo:
                if plan:
                    make_folders(plan, None)
            in_flight = 2 * max(sum(client.nthreads().values()), 1)
            run_tasks(client, tasks, in_flight, on_records, fail)
    finally:
        remove_dead_temporaries(Path(f) for plan in todo for image in plan for f in image.files)


def peak_rss_mb() -> float:
    """This process's peak resident memory (MB; Linux's ru_maxrss is in kB)."""
    import resource

    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def plan_job(manifest: Path, job: Job, root: Path, allow_outside: bool, limits: Limits
             ) -> tuple[list[PlannedImage], list[str]]:
    """The images of one manifest job, checked as ``render`` checks its plan (against
    ``limits``), with its scene files' meshes and its outputs inside ``root`` (unless
    ``allow_outside``), and the warnings of its settings that none of its methods takes
    (``tolerance`` so is refused, as ``render --tolerance`` is; those of ``[defaults]``:
    ``unused_defaults``); an ``InputError`` names the manifest and the job. A scene file's
    mesh holding a control character is refused, as the manifest's own paths are
    (``control_character``). (An OBJ's MTL libraries are checked when it is loaded:
    ``check_read_inside``.)"""
    try:
        scenes = [read_input(Path(src)) for src in job.inputs]
        scenes = [replace(s, render=replace(s.render, threads=1)) for s in scenes]
        for src, scene in zip(job.inputs, scenes, strict=True):
            for obj in scene.objects:
                problem = control_character(str(obj.mesh), Path(src).parent)
                if problem is not None:
                    raise InputError(f"{src}: its mesh {problem}")
                if not allow_outside and not Path(os.path.realpath(obj.mesh)).is_relative_to(
                        root):
                    raise InputError(f"{src}: its mesh {str(obj.mesh)!r} lies outside "
                                     f"{str(root)!r} (--allow-outside allows it)")
        plan = plan_images(job.inputs, scenes, dict(job.given), list(job.shadings),
                           parse_template(job.output))
        if not allow_outside:
            check_outputs_inside(plan, root)
        check_plan(plan, dict(job.given), limits, None)
        own = {name: value for name, value in job.given.items() if name in job.own}
        ignored = ignored_method_options(own, distinct_settings(plan), METHODS, manifest_key,
                                         checked_elsewhere=job.given.keys() - job.own)
    except InputError as error:
        raise InputError(f"{manifest}: {job.label}: {error}") from None
    return plan, [f"{manifest}: {job.label}: {warning}" for warning in ignored]


def unused_defaults(manifest: Path, jobs: list[Job], plans: list[list[PlannedImage]]
                    ) -> list[str]:
    """Warnings for the method options of ``[defaults]`` that no job's methods take (a
    ``tolerance`` so is refused); one that some job takes applies to those jobs only."""
    given = {name: value for job in jobs for name, value in job.given.items()
             if name not in job.own}
    scenes = [scene for plan in plans for scene in distinct_settings(plan)]
    warnings = []
    for name, owners in unused_method_options(given, scenes, METHODS):
        shown = " or ".join(f"shading {key}" for key in owners)
        if name in REFUSED_UNLESS_USED:
            raise InputError(f"{manifest}: [defaults] {manifest_key(name)}: applies to "
                             f"{shown} only (no job's methods have a tolerance)")
        warnings.append(f"{manifest}: [defaults] {manifest_key(name)}: ignored, it applies "
                        f"to {shown} only")
    return warnings


def manifest_key(name: str) -> str:
    """How a manifest names a setting: its scene-file key (``tolerance``, ``shading``)."""
    return schema.BY_NAME[name].toml or name


def check_outputs_inside(plan: list[PlannedImage], root: Path) -> None:
    """Refuse an output whose folder, symlinks followed, lies outside ``root``."""
    top = os.path.normcase(str(root))
    folders: dict[str, str] = {}
    for image in plan:
        real = resolved(image.output, folders, os.path.realpath)
        if real != top and not real.startswith(top.rstrip(os.sep) + os.sep):
            raise InputError(f"output {image.output!r} leads outside {str(root)!r} "
                             "(--allow-outside allows it)")


def check_jobs_distinct(manifest: Path, jobs: list[Job], plans: list[list[PlannedImage]]
                        ) -> None:
    """Refuse two jobs of the manifest that would write one file (through a symlinked
    folder too), or of which one would write a file where the other's images need a
    folder."""
    writers: dict[str, tuple[str, str]] = {}  # real path: (job, output)
    folders: dict[str, str] = {}
    for job, plan in zip(jobs, plans, strict=True):
        for image in plan:
            key = resolved(image.output, folders, os.path.realpath)
            other, _ = writers.setdefault(key, (job.label, image.output))
            if other != job.label:
                raise InputError(f"{manifest}: {other} and {job.label} would both write "
                                 f"{image.output}")
    clash = file_above_a_file(writers)
    if clash is not None:
        (above, file), (below, other_file) = writers[clash[0]], writers[clash[1]]
        raise InputError(f"{manifest}: {file} of {above} would be both a file and the "
                         f"folder of {other_file} of {below}")


def run_job(plan: list[PlannedImage], root: Path | None, records: list[dict],
            progress: Progress, quiet: bool) -> None:
    """Load, render and write the images ``plan`` of one job (inputs renumbered to those
    left), adding each image's report to ``records``; the files the meshes read must lie
    inside ``root`` (None: anywhere)."""
    if not plan:
        return
    used = {index: k for k, index in enumerate(sorted({i.input_index for i in plan}))}
    plan = [replace(image, input_index=used[image.input_index]) for image in plan]
    meshes, load_s = load_plan(plan, len(used))
    check_read_inside(meshes, root)
    make_folders(plan, None)

    def on_written(written: WrittenImage) -> None:
        records.append({**image_report(written, meshes), "worker": "local"})
        progress.advance(None if quiet else one_line(wrote_line(records[-1], True)))

    render_planned(plan, meshes, load_s, ImageEncoding(), on_written)


def check_plan(plan: list[PlannedImage], given: dict, limits: Limits,
               depfile: Path | None) -> None:
    """Refuse, before any mesh is loaded, a plan whose outputs cannot be written, whose
    options do not apply to them, whose methods cannot render their objects, or whose
    images are too large for the ``limits`` (``--max-pixels``, ``--max-samples``, the
    memory available). What a folder, an output format or a scene's settings decide is
    checked once for all the images that share it: planning stays linear and cheap."""
    check_output_paths(path for image in plan for path in image.files)
    formats: set[tuple[str, bool]] = set()
    for image in plan:
        # the text after the last dot gives the suffix of an output checked above
        key = (image.output.rpartition(".")[2], image.scene.render.transparent)
        if key in formats:
            continue
        formats.add(key)
        suffix = Path(image.output).suffix
        schema.check_output(given, suffix)
        if suffix.lower() in JPEG_SUFFIXES and image.scene.render.transparent:
            raise InputError(f"{image.output}: a JPEG has no alpha channel for a transparent "
                             "background (write a PNG, or give a background)")
    if depfile is not None:
        check_depfile(depfile, plan)
    check_no_file_is_a_folder(plan, depfile)
    for scene in distinct_settings(plan):
        validate_scene(scene)
        check_pixels(scene, limits)
        check_memory(scene, limits.memory)


def distinct_settings(plan: list[PlannedImage]) -> list[Scene]:
    """The first image's scene of each set of images that share their render settings and
    objects (``plan_images`` shares them across views), in plan order: what the checks that
    ignore the camera need to see. (The plan keeps the scenes alive, so their ids are
    theirs.)"""
    first: dict[tuple[int, int], Scene] = {}
    for image in plan:
        first.setdefault((id(image.scene.render), id(image.scene.objects)), image.scene)
    return list(first.values())


def load_plan(plan: list[PlannedImage], n_inputs: int
              ) -> tuple[dict[Path, MeshData], list[float]]:
    """Load every mesh of the plan once, then check each image's memory and each view's
    camera on them; return the meshes by path and the seconds each input's loading
    took."""
    meshes: dict[Path, MeshData] = {}
    firsts = {image.input_index: image.scene for image in reversed(plan)}
    smooth = {obj.mesh for image in plan for obj in image.scene.objects
              if (obj.shading or image.scene.render.shading) != "flat"}
    load_s = [load_new_meshes(firsts[i], meshes, smooth) for i in range(n_inputs)]
    available = memory_available()
    for scene in distinct_settings(plan):
        check_memory(scene, available, meshes)
    views = {}
    for image in plan:
        views.setdefault((image.input_index, image.view_index), image.scene)
    for scene in views.values():  # the shadings of a view share its camera
        check_camera(scene, meshes)
    return meshes, load_s


def wrote_line(record: dict, show_view: bool) -> str:
    """The line on stderr for one image written (naming its view if ``show_view``)."""
    view = f", view {record['view']}" if show_view else ""
    return (f"wrote {record['output']} ({record['width']}x{record['height']}, "
            f"{record['shading']}{view}, {record['triangles']['input']} triangles, "
            f"{record['timings_s']['total']:.2f} s)")


def check_nothing_read_is_written(plan: list[PlannedImage], depfile: Path | None,
                                  found: list[str]) -> None:
    """Refuse an output or a depfile that is one of the files the run reads through its
    inputs (a texture an MTL names, a scene's mesh), however either is spelt: the files
    are compared by identity (``file_identity``), not by their paths' text."""
    read = {file_identity(p) for p in found}
    for path, what in ([(path, path) for image in plan for path in image.files]
                       + ([(str(depfile), f"--depfile {depfile}")] if depfile else [])):
        if file_identity(path) in read:
            raise InputError(f"{what}: is also a file the run reads")


def make_folders(plan: list[PlannedImage], depfile: Path | None) -> None:
    """Make the missing output folders, once every check has passed, and check that each
    takes new files: a folder that cannot be written is found before the first image."""
    files = [*(Path(f) for image in plan for f in image.files),
             *([depfile] if depfile else [])]
    for path in {f.parent: f for f in files}.values():
        make_folder(path, "image" if path != depfile else "dependency file")
        check_folder_takes_files(path, "image" if path != depfile else "dependency file")


def check_no_file_is_a_folder(plan: list[PlannedImage], depfile: Path | None) -> None:
    """Refuse a plan in which an output (or the depfile) is a folder that another output's
    missing folders would make."""
    files = {os.path.abspath(p): p for p in (*(f for i in plan for f in i.files),
                                              *([str(depfile)] if depfile else []))}
    clash = file_above_a_file(files)
    if clash is not None:
        above, below = clash
        raise InputError(f"{files[above]}: would be both a file and the folder of "
                         f"{files[below]}")


def file_above_a_file(files: Collection[str]) -> tuple[str, str] | None:
    """Two of ``files`` (absolute, normalized paths) of which the first is a folder above
    the second, or None: each file's folders are looked up in a set, each folder once."""
    known, seen = set(files), set()
    for path in files:
        folder = os.path.dirname(path)
        while folder not in seen:
            seen.add(folder)
            if folder in known:
                return folder, path
            folder = os.path.dirname(folder)
    return None


def check_depfile(depfile: Path, plan: list[PlannedImage]) -> None:
    """Refuse a ``--depfile`` that is not writable or is one of the images or inputs
    (compared by identity: ``file_identity``)."""
    if str(depfile) in ("", "."):
        raise InputError("--depfile: expected a file name, got ''")
    check_writable_file(depfile, "dependency file")
    same = file_identity(depfile)
    for image in plan:
        for path, what in ((image.source, "an input"),
                           *((f, "an output image") for f in image.files)):
            if file_identity(path) == same:
                raise InputError(f"--depfile {depfile}: is also {what}")


def read_input(path: Path) -> Scene:
    """A scene file, or a bare mesh as a one-object scene."""
    if path.suffix.lower() == ".toml":
        return load_scene(path, METHODS)
    return Scene(objects=(SceneObject(mesh=path),))


@cli.command(short_help="Describe meshes: counts, bounds, and whether they are well formed.")
@click.argument("inputs", metavar="MESH...", nargs=-1, required=True,
                type=click.Path(path_type=Path, dir_okay=True))
@click.option("--json", "as_json", is_flag=True,
              help="Print a JSON report on stdout (a list of them for several meshes).")
@click.option("--drop-invalid", is_flag=True, help=schema.BY_NAME["drop_invalid"].help)
def info(inputs: tuple[Path, ...], as_json: bool, drop_invalid: bool) -> None:
    """Describe each MESH (.obj, .ply, .stl, .off) as render reads it: vertices, triangles
    and polygons, bounds, stored normals and colours, materials, degenerate triangles,
    boundary, non-manifold and inconsistently wound edges, connected components."""
    reports = [mesh_report(load_mesh(path, drop_invalid=drop_invalid)) for path in inputs]
    if as_json:
        click.echo(json.dumps(reports[0] if len(reports) == 1 else reports))
        return
    for report in reports:
        for line in report_lines(report):
            click.echo(one_line(line))


@cli.command(short_help="Compare two images: the largest and RMS difference in levels.")
@click.argument("first", metavar="A", type=click.Path(path_type=Path, dir_okay=True))
@click.argument("second", metavar="B", type=click.Path(path_type=Path, dir_okay=True))
@click.option("--threshold", type=FloatRange(min=0.0), callback=finite_threshold, default=1.0,
              show_default=True, metavar="LEVELS",
              help="Exit 1 when some channel of some pixel differs by more than this many "
                   "8-bit levels (a finite number >= 0).")
@click.option("-o", "--output", "heat", type=click.Path(path_type=Path, dir_okay=True),
              help="Write a heat map of the difference (.png, not A or B): red up to the "
                   "threshold, yellow beyond.")
@click.option("--json", "as_json", is_flag=True, help="Print a JSON report on stdout.")
def compare(first: Path, second: Path, threshold: float, heat: Path | None,
            as_json: bool) -> int:
    """Compare images A and B of one size (PNG, TIFF or JPEG, or two EXRs): the largest and
    the RMS difference of their colour channels in 8-bit levels (stored sRGB levels, an
    EXR's linear values times 255) and how many pixels differ by more than the threshold.
    Exit 0 when none does, 1 when some do, 2 on an error."""
    if heat is not None:
        check_heat_map(heat, (first, second))
    difference = compare_images(first, second, threshold, heat is not None,
                                memory_available())
    if heat is not None:
        write_image(heat, difference.heat, None, None)
    if as_json:
        click.echo(json.dumps(difference.report()))
    else:
        click.echo(difference.line())
    return 1 if difference.max_levels > threshold else 0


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
    """Entry point: run the command line and turn errors into exit statuses (with
    ``--json``, also into one JSON object on stdout: ``{"error": ..., "exit": ...}``)."""
    args = sys.argv[1:] if argv is None else argv
    handle_signals()

    def fail(message: str, code: int, debug: bool = False) -> None:
        ignore_signals()
        line = one_line(f"polyshade: {message}")
        click.echo(line, err=True)
        if debug:
            traceback.print_exc()
        if any(arg == "--json" or arg.startswith("--json=") for arg in args):
            click.echo(json.dumps({"error": line, "exit": code}))
        sys.exit(code)

    try:
        try:
            code = cli.main(args=args, prog_name="polyshade", standalone_mode=False)
        finally:  # the outcome is decided: a signal is ignored from now on (at exit Python
            ignore_signals()  # would restore the default, ending the process with no line)
            raise_received()  # and one that came is the outcome, whatever error followed it
    except click.UsageError as exc:
        path = exc.ctx.command_path if exc.ctx else "polyshade"
        message = ("missing command" if isinstance(exc, click.exceptions.NoArgsIsHelpError)
                   else exc.format_message())
        fail(f"error: {message} (try '{path} --help')", 2)
    except InputError as exc:
        fail(f"error: {exc}", 2)
    except (KeyboardInterrupt, Interrupted, click.Abort):
        fail("interrupted", 130)
    except Terminated:
        fail("terminated", 143)
    except Exception as exc:  # noqa: BLE001 - the last line of defence: one line, exit 1
        fail(f"internal error: {type(exc).__name__}: {exc}", 1, debug="--debug" in args)
    sys.exit(code if isinstance(code, int) else 0)
