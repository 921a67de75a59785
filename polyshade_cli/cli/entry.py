"""The entry point: the ``polyshade`` click group of the commands, each in its own module
(``render``, ``batch``, ``info``, ``compare``, ``study``), and ``main``, which turns errors
into exit statuses.

Exit status: 0 on success, 2 for bad input or usage (one line on stderr naming the file or
option and the problem; nothing written), 1 for an internal error (one line; the traceback
too with ``--debug``), 130/143 when interrupted.
"""

from __future__ import annotations

import json
import sys
import traceback

import click

from polyshade_cli import __version__
from polyshade_cli.cli.batch import batch
from polyshade_cli.cli.compare import compare
from polyshade_cli.cli.info import info
from polyshade_cli.cli.render import render
from polyshade_cli.cli.reports import one_line
from polyshade_cli.cli.study import study
from polyshade_cli.errors import (
    InputError,
    Interrupted,
    Terminated,
    handle_signals,
    ignore_signals,
    raise_received,
)


@click.group(context_settings={"help_option_names": ["-h", "--help"]},
             commands=[render, batch, info, compare, study])
@click.version_option(__version__, prog_name="polyshade")
def cli() -> None:
    """polyshade: render polygon meshes from the command line with flat, Gouraud, Phong and
    Fast Phong shading."""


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
