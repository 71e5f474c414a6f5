"""The command line's progress bar: cells done, rate and ETA, redrawn in place on stderr.

Quiet when stderr is not a terminal (a log file or a CI run gets no control characters) or with ``--quiet``.
The clock is injected, so the rate and the ETA are testable without waiting.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable
from typing import TextIO

WIDTH = 24
"""Characters of the bar itself."""
PERIOD = 0.2
"""Seconds between two redraws (the last one is always drawn)."""


def format_duration(seconds: float) -> str:
    """``75.2`` -> ``"1:15"``, ``3725`` -> ``"1:02:05"``; ``"?"`` when unknown."""
    if not seconds == seconds or seconds == float("inf") or seconds < 0:  # NaN, inf
        return "?"
    s = round(seconds)
    h, rest = divmod(s, 3600)
    m, s = divmod(rest, 60)
    return f"{h}:{m:02d}:{s:02d}" if h else f"{m}:{s:02d}"


class ProgressBar:
    """``progress(fraction, message)`` for :func:`app.sweep.engine.run_study`, drawn as one line.

    Args:
        cells: Cells of the whole study (the rate is in cells/s).
        stream: Where to draw (default stderr).
        enabled: Draw at all (default: when ``stream`` is a terminal).
        clock: Seconds (monotonic).
    """

    def __init__(
        self,
        cells: int,
        stream: TextIO | None = None,
        enabled: bool | None = None,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        self.cells = int(cells)
        self.stream = sys.stderr if stream is None else stream
        isatty = getattr(self.stream, "isatty", None)
        self.enabled = bool(isatty and isatty()) if enabled is None else bool(enabled)
        self.clock = clock
        self._start: tuple[float, float] | None = None  # (time, fraction) of the first report
        self._last_draw = -float("inf")
        self._drawn = False
        self.line = ""
        """The last line drawn (or that would have been)."""

    def __call__(self, fraction: float, message: str) -> None:
        now = self.clock()
        if self._start is None:
            self._start = (now, fraction)  # a resumed study starts part done: the rate counts from here
        self.line = self.render(now, fraction, message)
        if self.enabled and (now - self._last_draw >= PERIOD or fraction >= 1.0):
            self._last_draw = now
            self.stream.write("\r" + self.line + "\x1b[K")
            self.stream.flush()
            self._drawn = True

    def render(self, now: float, fraction: float, message: str) -> str:
        t0, f0 = self._start
        elapsed = now - t0
        rate = (fraction - f0) * self.cells / elapsed if elapsed > 0 else float("nan")
        eta = (1.0 - fraction) * self.cells / rate if rate > 0 else float("nan")
        filled = round(WIDTH * max(0.0, min(1.0, fraction)))
        bar = "#" * filled + "-" * (WIDTH - filled)
        speed = f"{rate:.3g} cells/s" if rate == rate and rate > 0 else "- cells/s"
        tail = f"ETA {format_duration(eta)}" if fraction < 1.0 else f"in {format_duration(elapsed)}"
        return f"[{bar}] {100 * fraction:5.1f}%  {message}  {speed}  {tail}"

    def close(self) -> None:
        """End the line (so that what is printed next starts on its own)."""
        if self._drawn:
            self.stream.write("\n")
            self.stream.flush()
            self._drawn = False
