"""A small progress bar for long steps, drawn on a terminal and nowhere else.

A :class:`Progress` writes one self-overwriting line (``label [#####.....] 3/8 note``)
to a stream, by default standard error, only when that stream is a terminal
(``isatty()``) and output is not silenced; piped or redirected output gets no bar
and no control characters. Redraws are throttled to ten per second; the line is
cleared when the bar closes, so the lines printed after it start clean.
"""

from __future__ import annotations

import sys
import time

__all__ = ["Progress", "bar", "enabled", "callback"]

_WIDTH = 24  # characters of the bar itself
_MIN_INTERVAL = 0.1  # [s] between redraws


def enabled(stream=None, *, quiet: bool = False) -> bool:
    """Whether a bar would be drawn on ``stream`` (default ``sys.stderr``).

    Parameters
    ----------
    stream : file-like, optional
    quiet : bool
        True silences the bar whatever the stream.
    """
    if quiet:
        return False
    stream = sys.stderr if stream is None else stream
    isatty = getattr(stream, "isatty", None)
    try:
        return bool(isatty and isatty())
    except (ValueError, OSError):  # a closed stream
        return False


class Progress:
    """A progress bar over ``total`` steps.

    Parameters
    ----------
    total : int
        Number of steps (at least 1).
    label : str
        What is running, shown before the bar.
    stream : file-like, optional
        Where to draw (default ``sys.stderr``).
    quiet : bool
        Draw nothing.

    Examples
    --------
    >>> import io
    >>> with Progress(3, "work", stream=io.StringIO()) as p:   # not a terminal: draws nothing
    ...     p.advance(note="one")
    >>> p.done
    1
    """

    def __init__(self, total: int, label: str, *, stream=None, quiet: bool = False):
        self.total = max(1, int(total))
        self.label = str(label)
        self.stream = sys.stderr if stream is None else stream
        self.active = enabled(self.stream, quiet=quiet)
        self.done = 0
        self.note = ""
        self._last = 0.0
        self._drawn = False

    def __enter__(self) -> "Progress":
        self._draw(force=True)
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def advance(self, n: int = 1, *, note: str = "") -> None:
        """Count ``n`` more steps done; ``note`` says which."""
        self.done = min(self.total, self.done + int(n))
        self.note = note
        self._draw(force=self.done >= self.total)

    def set(self, done: int, total: int | None = None, *, note: str = "") -> None:
        """Set the count to ``done`` of ``total`` (total unchanged when None)."""
        if total is not None:
            self.total = max(1, int(total))
        self.done = max(0, min(self.total, int(done)))
        self.note = note
        self._draw(force=self.done >= self.total)

    def line(self) -> str:
        """The text of the bar as it would be drawn."""
        filled = round(_WIDTH * self.done / self.total)
        text = f"{self.label} [{'#' * filled}{'.' * (_WIDTH - filled)}] {self.done}/{self.total}"
        return f"{text} {self.note}".rstrip()

    def _draw(self, *, force: bool = False) -> None:
        if not self.active:
            return
        now = time.monotonic()
        if not force and now - self._last < _MIN_INTERVAL:
            return
        self._last = now
        cols = 100
        self.stream.write("\r\x1b[2K" + self.line()[: cols - 1])
        self.stream.flush()
        self._drawn = True

    def close(self) -> None:
        """Clear the bar's line (nothing to do when none was drawn)."""
        if self.active and self._drawn:
            self.stream.write("\r\x1b[2K")
            self.stream.flush()
        self._drawn = False


def bar(total: int, label: str, *, quiet: bool = False, stream=None) -> Progress:
    """A :class:`Progress` over ``total`` steps (use it as a context manager)."""
    return Progress(total, label, stream=stream, quiet=quiet)


def callback(progress: Progress | None):
    """A ``progress(done, total, note)`` function driving ``progress``; None for None.

    :func:`synth.synthesize` and :func:`synth.seed.reproduce.reproduce` call such a
    function after each step they finish.
    """
    if progress is None:
        return None

    def report(done: int, total: int, note: str = "") -> None:
        progress.set(done, total, note=note)

    return report
