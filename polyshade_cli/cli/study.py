"""``polyshade study``: every method's speed against its accuracy on analytic scenes
(``polyshade_cli.study``), written as CSV tables and pictures."""

from __future__ import annotations

from pathlib import Path

import click

from polyshade_cli.errors import InputError


@click.command(short_help="Measure every method's speed against its accuracy (docs/study).")
@click.option("-o", "--output", "out_dir", type=click.Path(file_okay=False, path_type=Path),
              default=None, help="Folder for the results [the docs/study folder of the "
                                 "source checkout polyshade runs from; required when it "
                                 "runs from no checkout].")
@click.option("--quick", is_flag=True,
              help="A small sweep (seconds: the test suite runs it), for CI.")
@click.option("--quiet", is_flag=True, help="No progress lines on stderr.")
def study(out_dir: Path | None, quick: bool, quiet: bool) -> None:
    """Measure every method's speed against its accuracy on analytic scenes: results.csv,
    failures.csv, speed-vs-accuracy.png/.svg, failures.png and contact-sheet.png in
    OUTPUT (by default the docs/study folder of the source checkout polyshade runs from,
    wherever the command is run)."""
    if out_dir is None:
        out_dir = checkout_study_folder(Path(__file__))
    if out_dir is None:
        raise click.UsageError("-o/--output: required, polyshade runs from no source "
                               "checkout (whose docs/study is the default)")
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


def checkout_study_folder(module: Path) -> Path | None:
    """The ``docs/study`` folder of the source checkout holding ``module`` (a module of
    ``polyshade_cli/cli/``: a checkout, or an editable install of one), or None when the
    package lies elsewhere (installed in site-packages): results are written into the
    repository's docs, never into whatever folder the command is run from."""
    root = module.resolve().parents[2]
    pyproject = root / "pyproject.toml"
    if not (pyproject.is_file() and 'name = "polyshade"' in pyproject.read_text()):
        return None
    return root / "docs" / "study"
