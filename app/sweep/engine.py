"""One study: every cell of one or more (scenario, grid) families run tile by tile, and the results.

The grid of each family is cut into tiles (:mod:`app.sweep.tiles`), each ONE batched fi_core simulation.
An executor runs them: :class:`app.sweep.executor.LocalExecutor` here, one after another (the default),
or ``app.sweep.cluster.DaskExecutor`` on a Dask cluster. The tile plan does not depend on the executor, so
the per-cell numbers are identical whoever ran the tiles. A tile that raises is retried once, then reported:
its cells are marked failed (NaN metrics, score +inf) and every other tile still finishes. With a
:class:`app.sweep.store.TileStore`, each finished tile is written at once, and a resumed study loads the
tiles already there instead of running them.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from app.sweep import grid as grid_mod
from app.sweep.executor import LocalExecutor, TileJob
from app.sweep.grid import Grid
from app.sweep.metrics import SCORE_TEXT, compute_score, metric_units
from app.sweep.scenario import Scenario
from app.sweep.tiles import DEFAULT_TILE_CELLS, SweepCancelledError, TileResult, cell_params, plan_tiles

__all__ = [
    "ProgressCallback",
    "SweepCancelledError",
    "SweepResult",
    "cell_params",
    "plan_batches",
    "run_study",
    "run_sweep",
]

ProgressCallback = Callable[[float, str], None]
"""``progress(fraction done in [0, 1], message)``."""


@dataclass(frozen=True, eq=False)  # array fields: compare by identity
class SweepResult:
    """What a sweep of one family found, ready to draw: per-cell arrays of shape ``grid.shape``
    ((ny, nx) in 2-D: cell (iy, ix) has gains ``grid.x.values[ix]``, ``grid.y.values[iy]``). Plain data."""

    grid: Grid
    label: str
    """The scenario's label."""
    duration: float
    """Simulated time of every cell, s."""
    dt: float
    """Integration step, s."""
    speed_limit: float
    """Joint speed limit the score compares with, rad/s."""
    metrics: dict[str, np.ndarray]
    """Metric name (``app.sweep.metrics.METRICS``) -> values; NaN where a cell failed or failed at t = 0."""
    units: dict[str, str]
    """Metric name -> SI unit."""
    diverged: np.ndarray
    """True where fi_core refused a step of that cell (its metrics stop there)."""
    diverged_at: np.ndarray
    """Time of the refused step, s (NaN for the others)."""
    score: np.ndarray
    """The best-cell score (``score_rule``), +inf for a diverged or failed cell."""
    score_rule: str
    """How the score is computed."""
    final_q: np.ndarray
    """(*shape, n) configuration at the end of each cell's run (where it stopped if diverged)."""
    runs: int
    """Batched fi_core simulations run (reruns after a divergence included; resumed tiles' too)."""
    elapsed: float
    """Wall-clock time of the sweep, s."""
    failed: np.ndarray | None = None
    """True where the cell's tile raised twice (no numbers: NaN metrics, score +inf)."""
    errors: tuple[str, ...] = ()
    """One line per failed tile: which cells, and the exception."""
    tiles: int = 1
    """Tiles of the plan."""
    tiles_resumed: int = 0
    """Tiles loaded from a previous, interrupted run instead of run."""
    cpu_s: float = 0.0
    """CPU time of the tiles run now (not the resumed ones), summed over wherever they ran, s."""

    @property
    def best(self) -> tuple[int, ...] | None:
        """Index tuple ((iy, ix) in 2-D) of the lowest score, or None when no cell has a finite one."""
        if not np.any(np.isfinite(self.score)):
            return None
        return tuple(int(i) for i in np.unravel_index(int(np.argmin(self.score)), self.score.shape))

    def gains_at(self, cell: tuple[int, ...]) -> dict[str, float]:
        """``{gain: value}`` of a cell ((iy, ix) in 2-D), e.g. to apply it."""
        return self.grid.gains_at(cell)


def plan_batches(grid: Grid, tile_cells: int = DEFAULT_TILE_CELLS) -> list[np.ndarray]:
    """Flat cell indices of each batched run of :func:`run_sweep` (its tiles, before any divergence rerun)."""
    return plan_tiles(grid, tile_cells)


def run_sweep(
    scenario: Scenario,
    grid: Grid,
    progress: ProgressCallback | None = None,
    cancel=None,
    *,
    executor=None,
    tile_cells: int = DEFAULT_TILE_CELLS,
    store=None,
) -> SweepResult:
    """Run the scenario for every cell of the grid (:func:`run_study` of one family)."""
    return run_study([(scenario, grid)], progress, cancel, executor=executor, tile_cells=tile_cells, store=store)[0]


def run_study(
    families: Sequence[tuple[Scenario, Grid]],
    progress: ProgressCallback | None = None,
    cancel=None,
    *,
    executor=None,
    tile_cells: int = DEFAULT_TILE_CELLS,
    store=None,
) -> list[SweepResult]:
    """Run every cell of every (scenario, grid) family.

    Args:
        families: What to sweep; each its own tiles (its own batch family).
        progress: Called with (fraction done, message) from this thread, as tiles advance or finish.
        cancel: Anything with ``is_set()`` (``threading.Event``, ``multiprocessing.Event``), checked as often
            as progress is reported and between finished tiles.
        executor: Who runs the tiles (default: :class:`LocalExecutor`, in this process).
        tile_cells: Most cells per tile.
        store: A :class:`app.sweep.store.TileStore`: finished tiles are written there as they come, and tiles
            already there are loaded, not run.

    Raises:
        SweepCancelledError: ``cancel`` was set (or Ctrl-C); the tiles finished so far are in ``store``.
        fi_core.InvalidParameterError: a swept gain a scenario does not use, a bad tile size.
    """
    for scenario, grid in families:
        for axis in grid.axes:
            grid_mod.check_relevant(axis.name, scenario.params)
    start = time.perf_counter()
    executor = executor or LocalExecutor()
    plans = [plan_tiles(grid, tile_cells) for _, grid in families]
    books = [_Book(sc, g, len(p)) for (sc, g), p in zip(families, plans, strict=True)]
    jobs: list[TileJob] = []
    slots: list[tuple[int, int]] = []
    for f, ((sc, g), plan) in enumerate(zip(families, plans, strict=True)):
        for t, cells in enumerate(plan):
            done = store.load(f, t, cells) if store is not None else None
            if done is not None:
                books[f].add(done, resumed=True)
            else:
                jobs.append(TileJob(sc, g, cells))
                slots.append((f, t))
    meter = _Meter(books, progress, cancel)
    meter.report()
    for index, result, error in executor.run(jobs, cancel, meter.running):
        f, t = slots[index]
        if result is not None:
            if store is not None:
                store.save(f, t, result)
            books[f].add(result)
        else:
            books[f].fail(jobs[index].cells, t, error)
        meter.finished(index, jobs[index])
    meter.check_cancel()
    elapsed = time.perf_counter() - start
    results = [book.result(elapsed) for book in books]
    meter.report(final=True)
    return results


class _Book:
    """The per-cell outputs of one family, filled tile by tile."""

    def __init__(self, scenario: Scenario, grid: Grid, tiles: int) -> None:
        self.scenario, self.grid, self.tiles = scenario, grid, tiles
        size = grid.size
        self.metrics: dict[str, np.ndarray] = {}
        self.diverged = np.zeros(size, dtype=bool)
        self.diverged_at = np.full(size, np.nan)
        self.failed = np.zeros(size, dtype=bool)
        self.final_q = np.full((size, scenario.chain.n_dof), np.nan)
        self.errors: list[str] = []
        self.runs = 0
        self.resumed = 0
        self.cpu_s = 0.0
        self.cells_done = 0

    def add(self, tile: TileResult, resumed: bool = False) -> None:
        cells = tile.cells
        for name, values in tile.metrics.items():
            self.metrics.setdefault(name, np.full(self.grid.size, np.nan))[cells] = values
        self.diverged[cells] = tile.diverged
        self.diverged_at[cells] = tile.diverged_at
        self.final_q[cells] = tile.final_q
        self.runs += tile.runs
        self.resumed += int(resumed)
        self.cpu_s += 0.0 if resumed else tile.cpu_s
        self.cells_done += len(cells)

    def fail(self, cells: np.ndarray, tile: int, error: str) -> None:
        self.failed[cells] = True
        self.cells_done += len(cells)
        self.errors.append(f"tile {tile} (cells {int(cells[0])}-{int(cells[-1])}) failed twice: {error}")

    def result(self, elapsed: float) -> SweepResult:
        sc, shape = self.scenario, self.grid.shape
        names = [n for n in metric_units(sc.params) if n != "min_obstacle_distance" or sc.params.obstacle is not None]
        metrics = {n: self.metrics.get(n, np.full(self.grid.size, np.nan)).reshape(shape) for n in names}
        diverged, failed = self.diverged.reshape(shape), self.failed.reshape(shape)
        limit = sc.speed_limit
        score = compute_score(metrics["max_position_error"], metrics["max_joint_speed"], diverged | failed, limit)
        return SweepResult(
            grid=self.grid,
            label=sc.label,
            duration=sc.n_steps * sc.dt,
            dt=sc.dt,
            speed_limit=limit,
            metrics=metrics,
            units={k: v for k, v in metric_units(sc.params).items() if k in metrics},
            diverged=diverged,
            diverged_at=self.diverged_at.reshape(shape),
            score=score,
            score_rule=SCORE_TEXT.replace("speed_limit", f"speed_limit ({limit:.4g} rad/s)"),
            final_q=self.final_q.reshape(shape + (-1,)),
            runs=self.runs,
            elapsed=elapsed,
            failed=failed,
            errors=tuple(self.errors),
            tiles=self.tiles,
            tiles_resumed=self.resumed,
            cpu_s=self.cpu_s,
        )


class _Meter:
    """Progress in robot-steps (reruns after a divergence add to the plan), and the cancel check."""

    def __init__(self, books: list[_Book], progress: ProgressCallback | None, cancel) -> None:
        self.books, self.progress, self.cancel = books, progress, cancel
        self.cells = sum(b.grid.size for b in books)
        self.planned = sum(b.grid.size * b.scenario.n_steps for b in books)
        self.done = sum(b.cells_done * b.scenario.n_steps for b in books)  # resumed tiles
        self.running_steps: dict[int, int] = {}
        self.reported = 0.0

    def cells_done(self) -> int:
        return sum(b.cells_done for b in self.books)

    def check_cancel(self) -> None:
        if self.cancel is not None and self.cancel.is_set():
            raise SweepCancelledError("sweep cancelled")

    def running(self, index: int, steps: int) -> None:
        """A tile in progress has done ``steps`` robot-steps (the local executor reports this)."""
        self.check_cancel()
        self.running_steps[index] = steps
        self.report()

    def finished(self, index: int, job: TileJob) -> None:
        self.running_steps.pop(index, None)
        self.done += len(job.cells) * job.scenario.n_steps
        self.check_cancel()
        self.report()

    def report(self, final: bool = False) -> None:
        if self.progress is None:
            return
        fraction = 1.0 if final else min(1.0, (self.done + sum(self.running_steps.values())) / self.planned)
        self.reported = max(self.reported, fraction)
        cells = self.cells_done()
        message = f"{cells}/{self.cells} cells"
        if final:
            diverged = sum(int(b.diverged.sum()) for b in self.books)
            failed = sum(int(b.failed.sum()) for b in self.books)
            message += f", {diverged} diverged" + (f", {failed} failed" if failed else "")
        self.progress(self.reported, message)
