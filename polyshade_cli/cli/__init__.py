"""The command line, a client of the library: ``entry`` (the ``polyshade`` group and
``main``, which turns errors into exit statuses), a module for each command (``render``,
``batch``, ``info``, ``compare``, ``study``), and what they share: ``params`` (the options, made
from the schema), ``plan`` (a run's images and their outputs), ``guards`` (refusals
before a render starts, and the loading of its meshes), ``rendering`` (a plan rendered and
written), ``reports`` (lines and JSON reports), ``compare_report`` (the HTML report of two
folders compared), ``progress`` (the progress bar), ``depfile``
(make's dependency files), ``record`` (what a batch keeps to decide a rerun) and
``distributed`` (a batch on a Dask cluster)."""

from polyshade_cli.cli.entry import main

__all__ = ["main"]
