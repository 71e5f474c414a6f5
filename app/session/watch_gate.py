"""A watch (the filter view, the per-method ellipsoids): on or off, computed once a period at most, for a new step.

Both analyse the arm's latest step, which costs an SVD or more: at the simulation's 1 kHz that would take the
runner's thread, and a person reads the result a few times a second at most.
"""

from __future__ import annotations

import math


class WatchGate:
    """Lets a computation through at most once every ``period`` seconds of the runner's clock, and only for a
    step (snapshot object) it has not seen.

    Args:
        period: Seconds of the runner's clock between two computations.
    """

    def __init__(self, period: float) -> None:
        self.period = float(period)
        self._last = -math.inf
        self._snapshot: object | None = None

    def reset(self) -> None:
        """Let the next step through at once (the watch was opened or its settings changed)."""
        self._last, self._snapshot = -math.inf, None

    def due(self, snapshot: object | None, now: float) -> bool:
        """True if ``snapshot`` is a new step and a period has passed since the last one let through."""
        return snapshot is not None and snapshot is not self._snapshot and now - self._last >= self.period

    def passed(self, snapshot: object, now: float) -> None:
        """Record that ``snapshot`` was computed at ``now`` (s)."""
        self._snapshot, self._last = snapshot, now


class Watch:
    """What every watch has: on or off, its gate, its latest frame (None while off) and a count.

    Args:
        period: Seconds of the runner's clock between two computations.
    """

    def __init__(self, period: float) -> None:
        self.gate = WatchGate(period)
        self.open = False
        self.frame: object | None = None
        self.computed = 0
        """Computations run so far (none while off)."""

    def set_open(self, open_: bool) -> None:
        """Open (computes at the next update) or close (forgets the frame, computes nothing)."""
        self.open = bool(open_)
        self.gate.reset()
        if not self.open:
            self.frame = None
