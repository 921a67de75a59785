"""The progress bar on stderr: images done of the total, time elapsed and an estimate of
the time left, on one line redrawn in place.

Shown only on a terminal (and never with ``--quiet``), once the run makes more than one
image or has taken more than ``SHOW_AFTER_S``; a background thread redraws it so that the
elapsed time moves while a long image renders. Other lines (``wrote ...``) are printed above
it.
"""

from __future__ import annotations

import threading
import time
from typing import TextIO

SHOW_AFTER_S = 1.0
REDRAW_S = 0.25
BAR_CELLS = 24


def bar_line(done: int, total: int, elapsed: float,
             counts: tuple[int, int] | None = None) -> str:
    """The bar's text: ``polyshade [######......] 3/12 images  2.1 s  ~6.3 s left``; with
    ``counts`` (failed, skipped: ``polyshade batch``) also those and the images a second,
    ``3/12 images  1 failed  5 skipped  1.4/s  2.1 s``."""
    filled = BAR_CELLS * done // max(total, 1)
    line = f"polyshade [{'#' * filled}{'.' * (BAR_CELLS - filled)}] {done}/{total} images  "
    if counts is not None:
        line += (f"{counts[0]} failed  {counts[1]} skipped  "
                 f"{done / max(elapsed, 1e-9):.1f}/s  ")
    line += f"{elapsed:.1f} s"
    if 0 < done < total:
        line += f"  ~{elapsed / done * (total - done):.1f} s left"
    return line


class Progress:
    """A progress bar over ``total`` images on ``stream``, drawn if ``enabled`` (and
    ``stream`` is a terminal); use it as a context manager, which erases it at the end."""

    def __init__(self, total: int, stream: TextIO, enabled: bool,
                 skipped: int | None = None) -> None:
        self.total, self.stream, self.done = total, stream, 0
        self.failed, self.skipped = 0, skipped
        self.enabled = enabled and _is_terminal(stream)
        self.start = time.monotonic()
        self.drawn = False
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._ticker = threading.Thread(target=self._tick, name="polyshade-progress",
                                        daemon=True)

    def __enter__(self) -> Progress:
        if self.enabled:
            self._ticker.start()
        return self

    def __exit__(self, *exc_info: object) -> None:
        self._stop.set()
        if self._ticker.is_alive():
            self._ticker.join()
        with self._lock:
            self._erase()

    def advance(self, line: str | None = None) -> None:
        """One more image done; ``line`` (if given) is printed above the bar."""
        with self._lock:
            self.done += 1
            if line is not None:
                self._erase()
                self.stream.write(line + "\n")
            self._draw()

    def fail(self, line: str) -> None:
        """A failure (``polyshade batch``): ``line`` printed above the bar, counted on it."""
        with self._lock:
            self.failed += 1
            self._erase()
            self.stream.write(line + "\n")
            self._draw()

    def _tick(self) -> None:
        while not self._stop.wait(REDRAW_S):
            with self._lock:
                self._draw()

    def _draw(self) -> None:
        elapsed = time.monotonic() - self.start
        if not self.enabled or (self.total <= 1 and elapsed < SHOW_AFTER_S):
            self.stream.flush()
            return
        counts = None if self.skipped is None else (self.failed, self.skipped)
        self.stream.write("\r\x1b[K" + bar_line(self.done, self.total, elapsed, counts))
        self.stream.flush()
        self.drawn = True

    def _erase(self) -> None:
        if self.drawn:
            self.stream.write("\r\x1b[K")
            self.stream.flush()
            self.drawn = False


def _is_terminal(stream: TextIO) -> bool:
    try:
        return stream.isatty()
    except (AttributeError, ValueError):
        return False
