"""A background writer: images are encoded and written on one thread while the caller
renders the next ones.

The queue is bounded (``pending`` images wait at most, besides the one being written), so
memory stays that of a few images whatever the batch. Each image is written atomically by
``io.image.write_image``; when the caller stops early (an error, Ctrl-C, SIGTERM) the images
still queued are dropped and the one being written is discarded before its rename, so only
complete images that were finished before the stop are left.
"""

from __future__ import annotations

import queue
import threading
from collections.abc import Callable
from types import TracebackType
from typing import Any

Job = Callable[[threading.Event], Any]
"""Writes one image: takes the event that cancels it (see ``write_image``), returns what
``BackgroundWriter.finished`` hands back."""

_STOP = object()


class BackgroundWriter:
    """Run write jobs in submission order on one background thread.

    Use it as a context manager: leaving the block normally waits for every job; leaving it
    by an exception cancels what is left and waits only for the job under way (which
    discards its image). An exception raised by a job is raised again in the caller's
    thread, by the next ``submit``, ``finished`` or the end of the block.

    Parameters
    ----------
    pending : int
        Jobs that may wait besides the one running; ``submit`` blocks beyond that.
    threaded : bool
        False: run each job in ``submit`` itself, in the caller's thread (for a single
        image there is nothing to overlap, and its buffers then reuse the memory the render
        freed, which another thread's allocator arena would not).
    """

    def __init__(self, pending: int = 1, threaded: bool = True) -> None:
        self._jobs: queue.Queue = queue.Queue(maxsize=pending)
        self._done: queue.SimpleQueue = queue.SimpleQueue()
        self._cancelled = threading.Event()
        self._stopped = threading.Event()  # set as the thread ends
        self._error: BaseException | None = None
        self._threaded = threaded
        if threaded:
            threading.Thread(target=self._run, name="polyshade-writer", daemon=True).start()
        else:
            self._stopped.set()

    def _run(self) -> None:
        try:
            while (item := self._jobs.get()) is not _STOP:
                key, job = item
                if self._cancelled.is_set() or self._error is not None:
                    continue
                try:
                    self._done.put((key, job(self._cancelled)))
                except BaseException as error:  # noqa: BLE001 - handed to the caller's thread
                    self._error = error
        finally:
            self._stopped.set()

    def _raise_error(self) -> None:
        if self._error is not None:
            raise self._error

    def submit(self, key: Any, job: Job) -> None:
        """Queue ``job`` (``key`` names it in ``finished``), waiting while the queue is
        full."""
        self._raise_error()
        if self._threaded:
            self._jobs.put((key, job))
        else:
            self._done.put((key, job(self._cancelled)))

    def finished(self) -> list[tuple[Any, Any]]:
        """The ``(key, result)`` of the jobs finished since the last call, in order."""
        self._raise_error()
        done = []
        while not self._done.empty():
            done.append(self._done.get())
        return done

    def close(self) -> list[tuple[Any, Any]]:
        """Wait for every job; return ``finished()``."""
        if not self._stopped.is_set():
            self._jobs.put(_STOP)  # waits while the queue is full
            self._wait()
        return self.finished()

    def cancel(self) -> None:
        """Drop the queued jobs, discard the one under way and wait for it."""
        self._cancelled.set()
        if not self._threaded:
            return
        while True:
            try:
                self._jobs.get_nowait()
            except queue.Empty:
                break
        self._jobs.put_nowait(_STOP)  # this thread alone adds to the queue, just emptied
        self._wait()

    def _wait(self) -> None:
        """Wait until the thread has ended. A signal meanwhile (a second Ctrl-C) cancels
        what is left and is raised once the thread is done, so that the temporary file of
        the image under way is gone before the process ends. (An event rather than
        ``Thread.join``, which an exception from a signal handler leaves unable to tell
        whether the thread still runs.)"""
        interrupted: BaseException | None = None
        while not self._stopped.is_set():
            try:
                self._stopped.wait()
            except BaseException as error:  # noqa: BLE001 - KeyboardInterrupt, Terminated
                self._cancelled.set()
                interrupted = interrupted or error
        if interrupted is not None:
            raise interrupted

    def __enter__(self) -> BackgroundWriter:
        return self

    def __exit__(self, kind: type[BaseException] | None, error: BaseException | None,
                 trace: TracebackType | None) -> None:
        if kind is None:
            self.close()
        else:
            self.cancel()
