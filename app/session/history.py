"""Bounded time series of the run: ring buffers for the live plots, the trails and the CSV export.

Memory is bounded: a buffer holds at most ``capacity`` rows and one block more, however long the demo
runs. The simulation thread appends; the view reads through a :class:`HistoryView` that a published frame
carries: it sees exactly the rows recorded up to that frame (never a later one, never one of another robot,
whose history is another object), as copies, and keeps them after a Reset clears the buffers (rows are
written once, in blocks, and never overwritten). A lock per buffer makes each append and each snapshot
atomic. Times in a history always increase (``app.session.recorder`` keeps the clock running).
"""

from __future__ import annotations

import threading
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from fi_core import InvalidParameterError

CHUNK_ROWS = 256
"""Rows per block of a buffer: a block's rows are written once and never again, so a published view of them
(a frame's history) stays as it was whatever the session records or clears afterwards."""


class RingBuffer:
    """The latest ``capacity`` rows of a fixed-width float table, in append-only blocks of ``CHUNK_ROWS``.

    A new block is allocated when the last one is full and the oldest is let go once the rest hold
    ``capacity`` rows; :meth:`clear` starts a new block. Nothing is written twice, so a :class:`BufferView`
    (:meth:`snapshot`) holds the rows it saw, unchanged, for as long as it lives.

    Args:
        columns: Column names (the CSV header).
        capacity: Rows kept; older rows are let go.
    """

    def __init__(self, columns: Sequence[str], capacity: int) -> None:
        if int(capacity) < 1:
            raise InvalidParameterError("capacity", capacity, "a positive number of rows")
        self.columns: tuple[str, ...] = tuple(columns)
        self._index = {name: i for i, name in enumerate(self.columns)}
        self.capacity = int(capacity)
        self._block_rows = min(CHUNK_ROWS, self.capacity)
        self._blocks = [self._new_block()]
        self._fill = 0  # rows written in the last block
        self._total = 0  # rows ever appended
        self._start = 0  # the value of _total at the last clear
        self._lock = threading.Lock()

    def _new_block(self) -> np.ndarray:
        block = np.empty((self._block_rows, len(self.columns)))
        block.fill(0.0)  # its pages resident now, not as rows arrive
        return block

    def __len__(self) -> int:
        return min(self._total - self._start, self.capacity)

    def column(self, name: str) -> int:
        """Index of a column; raises naming the valid columns."""
        try:
            return self._index[name]
        except KeyError:
            raise InvalidParameterError("column", name, "one of " + ", ".join(self.columns)) from None

    def append(self, row: np.ndarray) -> None:
        """Append one row of ``len(columns)`` floats."""
        with self._lock:
            if self._fill == self._block_rows:
                self._blocks.append(self._new_block())
                self._fill = 0
                held = (len(self._blocks) - 1) * self._block_rows
                while held - self._block_rows >= self.capacity:  # the oldest block is not needed any more
                    del self._blocks[0]
                    held -= self._block_rows
            self._blocks[-1][self._fill] = row
            self._fill += 1
            self._total += 1

    def clear(self) -> None:
        """Forget every row (a view taken before keeps its own)."""
        with self._lock:
            self._start = self._total
            self._blocks, self._fill = [self._new_block()], 0

    def snapshot(self) -> BufferView:
        """The rows kept now, as an immutable view (later appends and clears do not change it)."""
        with self._lock:
            return BufferView(self, tuple(self._blocks), self._fill, len(self))

    def last(self, rows: int | None = None, every: int = 1) -> np.ndarray:
        """(k, width) copy of the latest ``rows`` rows (all by default), oldest first, keeping every ``every``-th
        (anchored on the newest row, so that the most recent sample is included)."""
        return self.snapshot().last(rows, every)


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


@dataclass(frozen=True, eq=False)
class BufferView:
    """One arm's rows as they were when the view was taken (:meth:`RingBuffer.snapshot`): immutable in fact."""

    buffer: RingBuffer
    blocks: tuple[np.ndarray, ...]
    """The blocks that held the rows; none of those rows is ever written again."""
    fill: int
    """Rows of the last block that belong to the view."""
    count: int
    """Rows in the view (the latest ``count`` of the blocks' rows)."""

    def __len__(self) -> int:
        return self.count

    def last(self, rows: int | None = None, every: int = 1) -> np.ndarray:
        """Like :meth:`RingBuffer.last`, over this view's rows."""
        need = self.count if rows is None else max(0, min(int(rows), self.count))
        parts, stop = [], self.fill
        for block in reversed(self.blocks):
            if need <= 0:
                break
            take = min(need, stop)
            parts.append(block[stop - take : stop])
            need -= take
            stop = len(block)
        if not parts:
            return np.empty((0, len(self.buffer.columns)))
        out = np.concatenate(parts[::-1]) if len(parts) > 1 else parts[0]
        if every > 1 and len(out):
            out = out[::-1][::every][::-1]
        return out.copy()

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
        return HistoryView(self.columns, {name: buf.snapshot() for name, buf in self.buffers.items()}, record_period)
