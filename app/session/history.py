"""Bounded time series of the run: ring buffers for the live plots, the trails and the CSV export.

Everything is preallocated, so memory stays flat however long the demo runs. The simulation thread
appends; the view reads through a :class:`HistoryView` that a published frame carries: it sees exactly the
rows recorded up to that frame (never a later one, never one of another robot, whose history is another
object), as copies. A lock per buffer makes each append and each read atomic (a row is never seen half
written). Times in a history always increase (``app.session.recorder`` keeps the clock running).
"""

from __future__ import annotations

import threading
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from fi_core import InvalidParameterError


class RingBuffer:
    """The latest ``capacity`` rows of a fixed-width float table.

    Args:
        columns: Column names (the CSV header).
        capacity: Rows kept; older rows are overwritten.
    """

    def __init__(self, columns: Sequence[str], capacity: int) -> None:
        if int(capacity) < 1:
            raise InvalidParameterError("capacity", capacity, "a positive number of rows")
        self.columns: tuple[str, ...] = tuple(columns)
        self._index = {name: i for i, name in enumerate(self.columns)}
        # Written once now so that every page is resident from the start: RSS does not creep up while the
        # buffer fills (np.zeros alone maps pages lazily, which looks like a leak for the first minutes).
        self._data = np.empty((int(capacity), len(self.columns)))
        self._data.fill(0.0)
        self._total = 0  # rows ever appended
        self._start = 0  # the value of _total at the last clear
        self._lock = threading.Lock()

    @property
    def capacity(self) -> int:
        return self._data.shape[0]

    def __len__(self) -> int:
        return min(self._total - self._start, self.capacity)

    @property
    def end(self) -> int:
        """Rows ever appended (the index one past the newest row)."""
        return self._total

    def column(self, name: str) -> int:
        """Index of a column; raises naming the valid columns."""
        try:
            return self._index[name]
        except KeyError:
            raise InvalidParameterError("column", name, "one of " + ", ".join(self.columns)) from None

    def append(self, row: np.ndarray) -> None:
        """Append one row of ``len(columns)`` floats."""
        with self._lock:
            self._data[self._total % self.capacity] = row
            self._total += 1

    def clear(self) -> None:
        with self._lock:
            self._start = self._total

    def last(self, rows: int | None = None, every: int = 1, end: int | None = None) -> np.ndarray:
        """(k, width) copy of the latest ``rows`` rows (all by default), oldest first, keeping every ``every``-th.

        Args:
            rows: Rows wanted (at most what is kept).
            every: Decimation, anchored on the newest row so that the most recent sample is included.
            end: Read as if the buffer ended there (a :class:`BufferView`'s end); rows overwritten or
                cleared since are left out.
        """
        with self._lock:
            stop = self._total if end is None else min(int(end), self._total)
            first = max(self._start, self._total - self.capacity)
            n = max(0, stop - first)
            k = n if rows is None else max(0, min(int(rows), n))
            idx = np.arange(stop - k, stop) % self.capacity
            out = self._data[idx]
        if every > 1 and len(out):
            out = out[::-1][::every][::-1]
        return out.copy()


def run_columns(n_dof: int) -> tuple[str, ...]:
    """Columns recorded for one simulated arm (SI units; see the CSV header)."""
    q = [f"q{i + 1}" for i in range(n_dof)]
    qd = [f"qdot{i + 1}" for i in range(n_dof)]
    return (
        "t",
        *q,
        *qd,
        "target_x", "target_y", "target_z",
        "target_qw", "target_qx", "target_qy", "target_qz",
        "ee_x", "ee_y", "ee_z",
        "error_position", "error_orientation",
        "manipulability", "sigma_min",
        "speed_commanded", "speed_applied",
        "residual", "f",
    )  # fmt: skip


@dataclass(frozen=True)
class BufferView:
    """One arm's rows as they were when a frame was published."""

    buffer: RingBuffer
    end: int

    def last(self, rows: int | None = None, every: int = 1) -> np.ndarray:
        """Like :meth:`RingBuffer.last`, up to this view's end."""
        return self.buffer.last(rows, every, end=self.end)

    def column(self, name: str) -> int:
        return self.buffer.column(name)


@dataclass(frozen=True)
class HistoryView:
    """The history of every running arm as it was when a frame was published (what the plots draw)."""

    columns: tuple[str, ...]
    buffers: dict[str, BufferView]
    record_period: float
    """Simulated seconds between two rows."""

    def column(self, name: str) -> int:
        return self.columns.index(name)


class History:
    """Per simulated arm ("main", "dls", "pinv"), a ring buffer of :func:`run_columns` rows.

    Args:
        names: The arms recorded.
        n_dof: Joints of the robot.
        capacity: Rows kept per arm.
    """

    def __init__(self, names: Sequence[str], n_dof: int, capacity: int) -> None:
        self.columns = run_columns(n_dof)
        self.buffers: dict[str, RingBuffer] = {name: RingBuffer(self.columns, capacity) for name in names}

    def clear(self) -> None:
        for buf in self.buffers.values():
            buf.clear()

    def view(self, record_period: float) -> HistoryView:
        """An immutable view of the rows recorded so far."""
        return HistoryView(
            self.columns, {name: BufferView(buf, buf.end) for name, buf in self.buffers.items()}, record_period
        )
