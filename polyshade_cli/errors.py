"""Error types that the command line turns into exit statuses, and the signal handlers
that raise them.

The first SIGINT or SIGTERM raises ``Interrupted`` or ``Terminated`` in the main thread;
later ones are ignored, so that nothing cuts the unwinding short (removing temporaries,
shutting a cluster down) or prints a second traceback. Inside ``signals_held`` the first one
waits until the block ends. Whatever error follows a signal, the outcome is the signal's
(``raise_received``). One raised where Python ignores exceptions (a finalizer or a
weakref callback, such as those of the import system: "Exception ignored in ...") is sent
again a moment later, from a thread, rather than lost.
"""

from __future__ import annotations

import signal
import sys


class InputError(ValueError):
    """Bad input or usage: the message names the file, option or argument and the problem
    (the command line's exit 2)."""


class Terminated(BaseException):
    """SIGTERM arrived: unwind (removing any temporary output) and exit 143. Not an
    ``Exception``, which the ``except Exception`` of a parser or a library would take for
    one of its own failures."""


class Interrupted(BaseException):
    """SIGINT arrived (Ctrl-C): unwind and exit 130. Not a ``KeyboardInterrupt``, which
    click would answer with a blank line of its own on stderr."""


class _Signals:
    """What the handlers know: the exception of the signal that came first (``received``)
    and whether it was dropped (``lost``), the one held back by ``signals_held`` blocks
    (``held``), and how deep those blocks are (``holding``)."""

    received: type[BaseException] | None = None
    lost = False  # the exception of the one received was dropped: it is being sent again
    held: type[BaseException] | None = None
    holding = 0
    unraisable_hook = sys.unraisablehook  # the one ``_resend_lost_signal`` hands the rest


def _on_signal(error: type[BaseException]) -> None:
    """Raise ``error`` for the first signal (or hold it back); ignore the later ones."""
    if _Signals.received is not None and not _Signals.lost:
        return
    _Signals.received, _Signals.lost = error, False
    if _Signals.holding:
        _Signals.held = error
        return
    raise error


def raise_terminated(signum, frame) -> None:
    """The SIGTERM handler: turn the signal into ``Terminated`` wherever the process is."""
    _on_signal(Terminated)


def raise_interrupted(signum, frame) -> None:
    """The SIGINT handler: turn the signal into ``Interrupted`` wherever the process is."""
    _on_signal(Interrupted)


def _resend_lost_signal(unraisable) -> None:
    """The ``sys.unraisablehook``: a signal's exception raised in a finalizer, which
    Python would print and drop, is sent again 1 ms later (by then the main thread is most
    likely out of the finalizer; if not, this comes again)."""
    if not isinstance(unraisable.exc_value, (Interrupted, Terminated)):
        _Signals.unraisable_hook(unraisable)
        return
    import _thread
    import threading

    signum = signal.SIGINT if isinstance(unraisable.exc_value, Interrupted) else signal.SIGTERM
    _Signals.lost = True
    threading.Timer(0.001, _thread.interrupt_main, (signum,)).start()


def handle_signals() -> None:
    """Install the handlers: SIGTERM raises ``Terminated``, SIGINT ``Interrupted`` (unless
    SIGINT is ignored, as in a background job of a non-interactive shell: that stays)."""
    _Signals.received, _Signals.lost, _Signals.held, _Signals.holding = None, False, None, 0
    if sys.unraisablehook is not _resend_lost_signal:
        _Signals.unraisable_hook = sys.unraisablehook
        sys.unraisablehook = _resend_lost_signal
    signal.signal(signal.SIGTERM, raise_terminated)
    if signal.getsignal(signal.SIGINT) is signal.default_int_handler:
        signal.signal(signal.SIGINT, raise_interrupted)


def raise_received() -> None:
    """Raise the exception of the signal that came, if one did: at the end of a run, and
    in place of an error that followed it (Python 3.11 turns an exception raised in a
    ``__set_name__`` into a RuntimeError, and some C code raises one of its own)."""
    if _Signals.received is not None:
        raise _Signals.received


class signals_held:  # lower case: used as a function, ``with signals_held():``
    """Hold back a signal until the block ends, then raise it: for what a signal must not
    cut in two (closing a file, starting or stopping a cluster). (A class rather than
    ``contextlib``, which this module, imported first, does not load.)"""

    def __enter__(self) -> None:
        _Signals.holding += 1

    def __exit__(self, *exc_info: object) -> None:
        _Signals.holding -= 1
        error = _Signals.held if not _Signals.holding else None
        if error is not None:
            _Signals.held = None
            raise error


def ignore_signals() -> None:
    """Ignore SIGINT and SIGTERM from here on: the process is reporting its outcome and
    exiting, which a second Ctrl-C must not cut short."""
    signal.signal(signal.SIGTERM, signal.SIG_IGN)
    signal.signal(signal.SIGINT, signal.SIG_IGN)
