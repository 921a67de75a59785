"""The command line run in the test's own process, as a fresh interpreter would run it.

Starting ``python -m polyshade_cli`` costs about 0.8 s (numpy, trimesh, OpenImageIO); most
tests check what ``main`` does, not the process boundary, and call ``run_cli`` instead. It
gives what the interpreter would: the exit status, stdout, and stderr with the warnings and
log records a fresh interpreter would print there (Python's default warning filters; log
records of level WARNING and above, as logging's last-resort handler prints them), so a
warning still counts as a second line on stderr. It leaves no state behind: the SIGTERM
and SIGINT handlers ``main`` installs, the warning filters and the working folder are restored.

The tests that keep a real subprocess test the boundary itself: the entry point, a fresh
interpreter's determinism, signals, concurrent writers, and an import blocked by PYTHONPATH.
"""

from __future__ import annotations

import contextlib
import io
import logging
import signal
import sys
import warnings
from dataclasses import dataclass
from pathlib import Path

# a fresh interpreter's warning filters (python -W default shows these too; pytest's own,
# such as error::RuntimeWarning, do not apply to what the command line would print)
IGNORED_BY_DEFAULT = (DeprecationWarning, PendingDeprecationWarning, ImportWarning,
                      ResourceWarning)


class CliTimeout(BaseException):
    """The command line ran past its time limit (not an ``Exception``: ``main`` turns those
    into exit 1)."""


@dataclass(frozen=True)
class CliRun:
    """What one run gave: the attributes of ``subprocess.CompletedProcess`` the tests use."""

    returncode: int
    stdout: str
    stderr: str


def _print_warning(message, category, filename, lineno, file=None, line=None) -> None:
    """Python's own ``showwarning`` (pytest's recorder replaces it while a test runs)."""
    (file or sys.stderr).write(warnings.formatwarning(message, category, filename, lineno,
                                                      line))


def run_cli(*args: str, cwd: Path | None = None, timeout: float = 120.0) -> CliRun:
    """Run ``polyshade ARGS`` in this process (in ``cwd`` if given); raises ``CliTimeout``
    after ``timeout`` seconds, as ``subprocess.run(timeout=...)`` would raise. Only in the
    main thread (it sets signal handlers, as ``main`` does)."""
    from polyshade_cli.cli import main

    out, err = io.StringIO(), io.StringIO()
    code: int | str | None = 0
    log_handler = logging.StreamHandler(err)  # formats "%(message)s", like logging.lastResort
    log_handler.setLevel(logging.WARNING)
    root = logging.getLogger()

    def on_alarm(signum, frame):
        raise CliTimeout(f"polyshade {' '.join(args)}: no exit within {timeout} s")

    previous_term = signal.getsignal(signal.SIGTERM)
    previous_int = signal.getsignal(signal.SIGINT)
    previous_alarm = signal.signal(signal.SIGALRM, on_alarm)
    root.addHandler(log_handler)
    try:
        with (warnings.catch_warnings(),
              contextlib.chdir(cwd or Path.cwd()),
              contextlib.redirect_stdout(out), contextlib.redirect_stderr(err)):
            warnings.resetwarnings()
            warnings.simplefilter("default")
            for category in IGNORED_BY_DEFAULT:
                warnings.filterwarnings("ignore", category=category)
            warnings.showwarning = _print_warning  # when it happens, as the interpreter does
            signal.setitimer(signal.ITIMER_REAL, timeout)
            try:
                main(list(args))
            except SystemExit as exit_info:
                code = exit_info.code
            finally:
                signal.setitimer(signal.ITIMER_REAL, 0)
    finally:
        root.removeHandler(log_handler)
        signal.signal(signal.SIGALRM, previous_alarm)
        for signum, previous in ((signal.SIGTERM, previous_term),
                                 (signal.SIGINT, previous_int)):
            if previous is not None:  # None: not set from Python, nothing to restore
                signal.signal(signum, previous)
    # sys.exit's conventions: None is 0, an int is the status, anything else is printed and 1
    if code is None:
        code = 0
    elif not isinstance(code, int):
        err.write(f"{code}\n")
        code = 1
    return CliRun(code, out.getvalue(), err.getvalue())
