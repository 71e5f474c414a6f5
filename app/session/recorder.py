"""Recording the run: one history row per arm every few steps, on a clock that never runs backwards.

The simulations restart at their own t = 0 whenever the session rebuilds them (leaving a case study, a
case looping); the recorder's clock keeps running across those restarts (``offset``), so the plots and the
CSV always see time increase. Only Reset, a new robot and loading a case restart it at 0, and they clear
the history with it.
"""

from __future__ import annotations

import numpy as np

import fi_core as fc
from app.session import diagnostics
from app.session.diagnostics import Diagnostics
from app.session.history import History, HistoryView
from app.session.units import Units


class Recorder:
    """Bounded history of every arm, and the session clock.

    Args:
        arms: Names of the arms recorded.
        n_dof: Joints of the robot.
        capacity: Rows kept per arm.
        record_period: Simulated seconds between two rows.
    """

    def __init__(self, arms: tuple[str, ...], n_dof: int, capacity: int, record_period: float) -> None:
        self.history = History(arms, n_dof, capacity)
        self.record_period = float(record_period)
        self.offset = 0.0
        """Session time at which the simulations' own t was 0, s."""
        self.latest: dict[str, Diagnostics | None] = dict.fromkeys(arms)
        """Per arm, the diagnostics of its last recorded step."""
        self._next = 0.0

    def time(self, t_sim: float) -> float:
        """Session time of the main arm's own time t_sim, s."""
        return self.offset + t_sim

    def due(self, t_sim: float) -> bool:
        """True when a row is due at the main arm's time t_sim (every ``record_period``)."""
        return self.time(t_sim) >= self._next - 1e-12

    def force(self) -> None:
        """Record at the next step (the effect of a command shows at once)."""
        self._next = 0.0

    def record(
        self, name: str, snap: fc.Snapshot, params: fc.SimulationParams, units: Units, time_offset: float
    ) -> None:
        """Append one row for an arm; ``time_offset`` is main time minus this arm's time."""
        diag = diagnostics.compute(snap, params, units)
        self.latest[name] = diag
        t = self.time(snap.t + time_offset)
        if name == "main":
            self._next = t + self.record_period
        s = units.s
        row = np.concatenate(
            (
                [t],
                snap.q,
                snap.q_dot,
                snap.position_ref * s,
                snap.quat_ref,
                snap.position * s,
                diag,
            )
        )
        self.history.buffers[name].append(np.where(np.isfinite(row), row, np.finfo(float).max))

    def rebase(self, t_sim: float) -> None:
        """The simulations restart at t = 0 from main time t_sim: the clock goes on from there."""
        self.offset += t_sim
        self._next = 0.0

    def restart(self) -> None:
        """Clock back to 0, history cleared."""
        self.offset = 0.0
        self._next = 0.0
        self.history.clear()
        self.latest = dict.fromkeys(self.latest)

    def clear(self) -> None:
        """History cleared, the clock goes on (a teleport: the trails would jump)."""
        self.history.clear()
        self.latest = dict.fromkeys(self.latest)

    def forget(self, name: str) -> None:
        """Drop an arm's rows and latest diagnostics (a ghost re-enabled starts afresh)."""
        self.history.buffers[name].clear()
        self.latest[name] = None

    def view(self) -> HistoryView:
        return self.history.view(self.record_period)
