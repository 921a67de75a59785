"""The ``polyshade`` command (``python -m polyshade_cli``, and the installed script).

Its first statements install the signal handling, before click, NumPy or anything heavy is
imported, so that Ctrl-C and SIGTERM end with one line and 130 / 143 from the start of the
process, not only once the command line is loaded.
"""

import sys

from polyshade_cli.errors import (
    Interrupted,
    Terminated,
    handle_signals,
    ignore_signals,
    raise_received,
)


def main() -> None:
    """Run the command line (``cli.entry.main``) with the signals handled from here on."""
    try:  # the handlers inside: a signal just after they are in place is one of theirs
        try:
            handle_signals()
            from polyshade_cli.cli.entry import main as run
        finally:
            raise_received()  # in place of an error an import made of the signal
        run()  # which handles the signals itself once it runs
    except (KeyboardInterrupt, Interrupted):
        ignore_signals()
        sys.stderr.write("polyshade: interrupted\n")
        sys.exit(130)
    except Terminated:
        ignore_signals()
        sys.stderr.write("polyshade: terminated\n")
        sys.exit(143)


if __name__ == "__main__":
    main()
