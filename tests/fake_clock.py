"""A clock that moves only when a test moves it (the runner's and the recorder's clocks are injected).

Importable without pytest: ``from fake_clock import FakeClock`` inside ``tests/``.
"""

from __future__ import annotations


class FakeClock:
    """``clock()`` returns ``now``, s; a test advances ``now`` itself."""

    def __init__(self, start: float = 0.0) -> None:
        self.now = float(start)

    def __call__(self) -> float:
        return self.now
