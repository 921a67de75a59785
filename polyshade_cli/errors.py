"""Error types that the command line turns into exit statuses, and the signal handler that
raises one."""


class InputError(Exception):
    """Bad input or usage: the message names the file or option and the problem (exit 2)."""


class Terminated(Exception):
    """SIGTERM arrived: unwind (removing any temporary output) and exit 143."""


def raise_terminated(signum, frame) -> None:
    """The SIGTERM handler: turn the signal into ``Terminated`` wherever the process is."""
    raise Terminated
