"""Error types that the command line turns into exit statuses."""


class InputError(Exception):
    """Bad input or usage: the message names the file or option and the problem (exit 2)."""
