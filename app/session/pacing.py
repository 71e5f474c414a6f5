"""Pacing the simulation to a clock: how many steps are due, and the real-time factor achieved.

The clock is injected (any ``() -> seconds`` callable, ``time.perf_counter`` by default), so that real
time, catch-up after a late wake-up and the debt cap are tested with a fake clock, without sleeping.

* :class:`Pacer`: simulated time owed = wall time elapsed x time scale, capped at ``max_lag``. A late
  wake-up is caught up by running several steps; beyond the cap the debt is dropped, so a machine too slow
  for real time runs slower (RTF < 1) instead of spiralling.
* :class:`RateMeter`: the real-time factor and the step rate over a sliding window.
"""

from __future__ import annotations

from collections.abc import Callable

import fi_core as fc

Clock = Callable[[], float]
"""Seconds, monotonic (``time.perf_counter``)."""


class Pacer:
    """Steps due against a clock.

    Args:
        dt: Simulation step, s.
        max_lag: Largest simulated debt kept, s.
        now: The clock's reading at start, s.
    """

    def __init__(self, dt: float, max_lag: float, now: float) -> None:
        if not (max_lag >= dt > 0.0):
            raise fc.InvalidParameterError("max_lag", max_lag, f"at least one step ({dt} s)")
        self.dt = float(dt)
        self.max_lag = float(max_lag)
        self.owed = 0.0
        """Simulated seconds due and not yet run."""
        self._last = float(now)

    def due(self, now: float, time_scale: float, playing: bool) -> int:
        """Steps due at clock reading ``now`` (0 while paused: a pause owes nothing)."""
        elapsed = max(0.0, now - self._last)
        self._last = now
        if not playing:
            self.owed = 0.0
            return 0
        self.owed = min(self.owed + elapsed * time_scale, self.max_lag)
        return int(self.owed / self.dt + 1e-9)

    def paid(self, steps: int) -> None:
        """``steps`` of the due ones were run."""
        self.owed = max(0.0, self.owed - steps * self.dt)

    @property
    def behind(self) -> bool:
        """True while at least one step is owed (the runner then yields instead of sleeping)."""
        return self.owed >= self.dt - 1e-12


class RateMeter:
    """Real-time factor and step rate over a window of about ``window`` seconds of the clock."""

    def __init__(self, now: float, window: float = 1.0) -> None:
        self.window = float(window)
        self.rtf = 0.0
        self.step_rate = 0.0
        self._wall0, self._sim0, self._steps0 = float(now), 0.0, 0

    def update(self, now: float, sim_time: float, steps: int, playing: bool) -> None:
        """Account for the clock reading, simulated time and step count now."""
        elapsed = now - self._wall0
        if not playing or sim_time < self._sim0:  # paused, or the clock restarted (Reset)
            if not playing:
                self.rtf, self.step_rate = 0.0, 0.0
            self._wall0, self._sim0, self._steps0 = now, sim_time, steps
        elif elapsed >= self.window:
            self.rtf = (sim_time - self._sim0) / elapsed
            self.step_rate = (steps - self._steps0) / elapsed
            self._wall0, self._sim0, self._steps0 = now, sim_time, steps
