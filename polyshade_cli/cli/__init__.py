"""The command line: ``commands`` (render, study and ``main``), ``params`` (parameter
types), ``guards`` (refusals before a render starts) and ``reports`` (JSON reports)."""

from polyshade_cli.cli.commands import main

__all__ = ["main"]
