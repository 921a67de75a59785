"""``polyshade batch MANIFEST``: the jobs of a TOML manifest (``scene.manifest``), each
planned and checked as ``render`` plans and checks its inputs, the images whose result would
not change skipped (``record``), the others rendered in this process (``rendering``) or on a
Dask cluster (``distributed``)."""

from __future__ import annotations

import json
import os
import sys
import time
from collections.abc import Callable
from dataclasses import replace
from itertools import groupby
from pathlib import Path

import click

from polyshade_cli.cli.contact_sheet import (
    Cell,
    cell_of,
    check_contact_sheet,
    write_contact_sheet,
)
from polyshade_cli.cli.guards import (
    Limits,
    check_jobs_distinct,
    check_outputs_inside,
    check_plan,
    check_read_inside,
    load_plan,
    memory_available,
)
from polyshade_cli.cli.params import schema_options
from polyshade_cli.cli.plan import (
    PlannedImage,
    distinct_settings,
    parse_template,
    plan_images,
    read_input,
)
from polyshade_cli.cli.progress import Progress
from polyshade_cli.cli.record import Decision, Record, record_path, shown
from polyshade_cli.cli.rendering import WrittenImage, make_folders, render_planned
from polyshade_cli.cli.reports import (
    image_report,
    one_line,
    plural,
    warning_lines,
    wrote_line,
)
from polyshade_cli.errors import InputError
from polyshade_cli.io.image import ImageEncoding
from polyshade_cli.io.temporaries import remove_dead_temporaries
from polyshade_cli.library import (
    METHODS,
    REFUSED_UNLESS_USED,
    ignored_method_options,
    unused_method_options,
)
from polyshade_cli.scene import schema
from polyshade_cli.scene.manifest import Job, control_character, read_manifest


@click.command(short_help="Render the jobs of a TOML manifest, skipping up-to-date images.")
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
@click.option("--contact-sheet", type=click.Path(dir_okay=False, path_type=Path),
              default=None, metavar="FILE.png",
              help="Also write FILE.png after the images: one grid of the thumbnails of every "
                   "image of the manifest, those rendered in this run and those skipped as up "
                   "to date (not those of failed jobs), each captioned with its model, "
                   "shading and view.")
@click.option("--json", "as_json", is_flag=True, help="Print a JSON report on stdout.")
@click.option("--quiet", "-q", is_flag=True, help="Print nothing but errors.")
def batch(manifest: Path, force: bool, dry_run: bool, root: Path | None, allow_outside: bool,
          workers: int | None, scheduler: str | None, scheduler_file: Path | None,
          max_pixels: int, max_samples: int, contact_sheet: Path | None, as_json: bool,
          quiet: bool) -> None:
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
    if contact_sheet is not None:
        check_sheet(contact_sheet, manifest, plans)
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

    def wrote(record: dict) -> None:
        records.append(record)
        progress.advance(None if quiet else one_line(
            wrote_line(record, True, as_given(record["output"], manifest))))

    with Progress(sum(len(p) for p in todo), sys.stderr, enabled=not quiet,
                  skipped=skipped) as progress, book.saving(records):
        if clusters:
            run_on_cluster(jobs, todo, (workers, scheduler, scheduler_file),
                           None if allow_outside else base, wrote, fail)
        else:  # input by input: a broken mesh fails its own images only, as on a cluster
            for job, plan in zip(jobs, todo, strict=True):
                for _, images in groupby(plan, key=lambda i: i.input_index):
                    try:
                        run_job(list(images), None if allow_outside else base, wrote)
                    except InputError as error:
                        fail(job.label, error)
    if contact_sheet is not None:
        write_contact_sheet(contact_sheet, sheet_cells(plans, decision, records),
                            ImageEncoding().compression)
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
        click.echo(f"polyshade: {plural(skipped, 'image')} up to date", err=True)
    if failed:
        click.echo(f"polyshade: {len(failed)} failed, {plural(len(records), 'image')} "
                   "written", err=True)
        raise click.exceptions.Exit(1)


def check_sheet(sheet: Path, manifest: Path, plans: list[list[PlannedImage]]) -> None:
    """Refuse a ``--contact-sheet`` that is not a PNG or is a file the run writes (an
    image, the record) or reads (the manifest, an input, a scene file's mesh), before
    anything renders (``check_contact_sheet``)."""
    images = [image for plan in plans for image in plan]
    written = [*(f for image in images for f in image.files),
               str(record_path(manifest)),
               str(record_path(manifest).with_suffix(".lock"))]
    read = [str(manifest), *(image.source for image in images),
            *(str(obj.mesh) for image in images for obj in image.scene.objects)]
    check_contact_sheet(sheet, written, list(dict.fromkeys(read)))


def sheet_cells(plans: list[list[PlannedImage]], decision: Decision, records: list[dict]
                ) -> list[Cell]:
    """The contact sheet's cells: every image of the manifest rendered in this run (a
    report in ``records``) or skipped as up to date (not in ``decision.todo``), in the
    manifest's order (whatever order a cluster finished them in)."""
    rendered = {record["output"] for record in records}
    todo = {image.output for plan in decision.todo for image in plan}
    return [cell_of(image) for plan in plans for image in plan
            if image.output in rendered or image.output not in todo]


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
        click.echo(f"polyshade: {plural(decision.skipped, 'image')} up to date", err=True)


def run_on_cluster(jobs: list[Job], todo: list[list[PlannedImage]],
                   where: tuple[int | None, str | None, Path | None], root: Path | None,
                   wrote: Callable[[dict], None],
                   fail: Callable[[str, BaseException], None]) -> None:
    """Render the images ``todo`` of each job on a Dask cluster (``where``: workers,
    scheduler, scheduler file), one task for each input and view with its shadings, two
    in flight for each worker thread, calling ``wrote`` with each image's report and
    ``fail`` with each job's error; ``root``: where the files its meshes read must lie
    (None: anywhere). The hidden temporaries of writers killed in a task are removed
    afterwards, those of this host's processes that are gone (``remove_dead_temporaries``:
    a worker still writing, here or on another machine, keeps its own)."""
    from polyshade_cli.cli.distributed import cluster_tasks, connected, run_tasks

    tasks = cluster_tasks(jobs, todo, root)

    def on_records(done: list[dict]) -> None:
        for record in done:
            wrote(record)

    try:
        with connected(*where) as client:
            for plan in todo:
                if plan:
                    make_folders(plan, None)
            in_flight = 2 * max(sum(client.nthreads().values()), 1)
            run_tasks(client, tasks, in_flight, on_records, fail)
    finally:
        remove_dead_temporaries(Path(f) for plan in todo for image in plan for f in image.files)


def as_given(path: str, manifest: Path) -> str:
    """An output ``path`` of a job (absolute, as the plan and the record name it) spelt as
    ``render`` would show it given the manifest's path: relative to the working folder as
    the manifest's is (``scenes/out/a.png`` for ``scenes/batch.toml``); as it is if the
    manifest's path is absolute or ``path`` lies outside its folder."""
    if manifest.is_absolute():
        return path
    relative = os.path.relpath(path, manifest.absolute().parent)
    if relative.startswith(os.pardir):
        return path
    return relative if manifest.parent == Path() else os.path.join(manifest.parent, relative)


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


def run_job(plan: list[PlannedImage], root: Path | None, wrote: Callable[[dict], None]
            ) -> None:
    """Load, render and write the images ``plan`` of one job (inputs renumbered to those
    left), calling ``wrote`` with each image's report; the files the meshes read must lie
    inside ``root`` (None: anywhere)."""
    if not plan:
        return
    used = {index: k for k, index in enumerate(sorted({i.input_index for i in plan}))}
    plan = [replace(image, input_index=used[image.input_index]) for image in plan]
    meshes, load_s = load_plan(plan, len(used))
    check_read_inside(meshes, root)
    make_folders(plan, None)

    def on_written(written: WrittenImage) -> None:
        wrote({**image_report(written, meshes), "worker": "local"})

    render_planned(plan, meshes, load_s, ImageEncoding(), on_written)
