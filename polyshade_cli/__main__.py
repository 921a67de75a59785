"""The ``polyshade`` command (``python -m polyshade_cli``, and the installed script).

Its first statements install the signal handling, before click, NumPy or anything heavy is
imported, so that Ctrl-C and SIGTERM end with one line and 130 / 143 from the start of the
process, not only once the command line is loaded.
"""

import signal
import sys

from polyshade_cli.errors import Terminated, raise_terminated


def main() -> None:
    """Run the command line (``cli.commands.main``) with the signals handled from here on."""
    signal.signal(signal.SIGTERM, raise_terminated)
    try:
        from polyshade_cli.cli.commands import main as run

        run()  # which handles the signals itself once it runs
    except KeyboardInterrupt:
        sys.stderr.write("polyshade: interrupted\n")
        sys.exit(130)
    except Terminated:
        sys.stderr.write("polyshade: terminated\n")
        sys.exit(143)


if __name__ == "__main__":
    main()
