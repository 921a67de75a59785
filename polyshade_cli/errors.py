"""Error types that the command line turns into exit statuses, and the signal handlers
that raise them."""

import signal


class InputError(Exception):
    """Bad input or usage: the message names the file or option and the problem (exit 2)."""


class Terminated(Exception):
    """SIGTERM arrived: unwind (removing any temporary output) and exit 143."""


class Interrupted(BaseException):
    """SIGINT arrived (Ctrl-C): unwind and exit 130. Not a ``KeyboardInterrupt``, which
    click would answer with a blank line of its own on stderr."""


def raise_terminated(signum, frame) -> None:
    """The SIGTERM handler: turn the signal into ``Terminated`` wherever the process is."""
    raise Terminated


def raise_interrupted(signum, frame) -> None:
    """The SIGINT handler: turn the signal into ``Interrupted`` wherever the process is."""
    raise Interrupted


def handle_signals() -> None:
    """Install the handlers: SIGTERM raises ``Terminated``, SIGINT ``Interrupted`` (unless
    SIGINT is ignored, as in a background job of a non-interactive shell: that stays)."""
    signal.signal(signal.SIGTERM, raise_terminated)
    if signal.getsignal(signal.SIGINT) is signal.default_int_handler:
        signal.signal(signal.SIGINT, raise_interrupted)


def ignore_signals() -> None:
    """Ignore SIGINT and SIGTERM from here on: the process is reporting its outcome and
    exiting, which a second Ctrl-C must not cut short."""
    signal.signal(signal.SIGTERM, signal.SIG_IGN)
    signal.signal(signal.SIGINT, signal.SIG_IGN)
