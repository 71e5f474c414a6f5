"""Who runs a study's tiles: :class:`LocalExecutor` runs them here, one after another.

An executor's :meth:`run` takes the :class:`TileJob` list and yields ``(job index, TileResult, None)`` or
``(job index, None, error line)`` as each tile finishes, in any order. A tile that raises is run once more;
if it raises again, its error is yielded (the study goes on). ``app.sweep.cluster.DaskExecutor`` is the
same contract on a Dask cluster.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Sequence
from typing import NamedTuple

import numpy as np

from app.sweep.grid import Grid
from app.sweep.scenario import Scenario
from app.sweep.tiles import SweepCancelledError, TileResult, run_tile

ATTEMPTS = 2
"""A tile is tried at most this many times (one retry)."""

TileOutcome = tuple[int, TileResult | None, str | None]
RunningCallback = Callable[[int, int], None]
"""``running(job index, robot-steps done in it so far)``; raises to cancel."""


class TileJob(NamedTuple):
    """One tile to run: the scenario and grid of its family, and its (B,) flat cell indices."""

    scenario: Scenario
    grid: Grid
    cells: np.ndarray


def describe(exc: BaseException) -> str:
    """One line for a failed tile: the exception's type and message."""
    text = " ".join(str(exc).split())
    return f"{type(exc).__name__}: {text[:300]}" if text else type(exc).__name__


class LocalExecutor:
    """Runs the tiles in this process, in order, reporting progress inside each tile (the default)."""

    def run(self, jobs: Sequence[TileJob], cancel, running: RunningCallback) -> Iterator[TileOutcome]:
        for index, job in enumerate(jobs):
            error = None
            for _ in range(ATTEMPTS):
                try:
                    result = run_tile(job.scenario, job.grid, job.cells, lambda steps, i=index: running(i, steps))
                except SweepCancelledError:
                    raise
                except Exception as exc:  # a broken tile is reported, never the whole study lost
                    error = describe(exc)
                    continue
                yield index, result, None
                break
            else:
                yield index, None, error
