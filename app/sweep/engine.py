"""One sweep: the scenario run for every cell of the grid as batched fi_core simulations, and its result.

Batching. Every gain fi_core takes per robot (:func:`app.sweep.grid.is_per_element`) is given as a (B,) array
over one batch; a swept gain that is not is split off: one batch per value of it (one run per cell when
neither axis is per-element). Element i of a batch computes exactly what a single-robot
``fi_core.Simulation`` with the scalar gains of cell i computes.

Divergence. fi_core refuses a step that would produce NaN/inf anywhere in a batch (``NumericalError``, state
unchanged) or a stiffness beyond its integrator's range (``InvalidParameterError`` from ``step``), for the
whole batch at once. The engine then reruns that batch from t = 0 as two halves, recursively, until the
failing robots run alone: each is marked diverged (at the time of its failure, its statistics up to then
kept) and every other cell still gets its full run. One diverged cell costs about one extra run of the grid.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

import fi_core as fc
from app.sweep import grid as grid_mod
from app.sweep.grid import Grid
from app.sweep.metrics import SCORE_TEXT, RunMetrics, compute_score, metric_units
from app.sweep.scenario import Scenario

ProgressCallback = Callable[[float, str], None]
"""``progress(fraction done in [0, 1], message)``."""


class SweepCancelledError(fc.FiError):
    """The sweep was cancelled before it finished (nothing is returned)."""


@dataclass(frozen=True, eq=False)  # array fields: compare by identity
class SweepResult:
    """What a sweep found, ready to draw: per-cell arrays of shape (ny, nx) over ``grid`` (cell (iy, ix) has
    gains ``grid.x.values[ix]``, ``grid.y.values[iy]``). Plain data: it crosses process boundaries."""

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
    """Metric name (``app.sweep.metrics.METRICS``) -> (ny, nx) values; NaN where a cell failed at t = 0."""
    units: dict[str, str]
    """Metric name -> SI unit."""
    diverged: np.ndarray
    """(ny, nx) True where fi_core refused a step of that cell (its metrics stop there)."""
    diverged_at: np.ndarray
    """(ny, nx) time of the refused step, s (NaN for the others)."""
    score: np.ndarray
    """(ny, nx) the best-cell score (``score_rule``), +inf for a diverged cell."""
    score_rule: str
    """How the score is computed."""
    final_q: np.ndarray
    """(ny, nx, n) configuration at the end of each cell's run (where it stopped if diverged)."""
    runs: int
    """Batched fi_core simulations run (reruns after a divergence included)."""
    elapsed: float
    """Wall-clock time of the sweep, s."""

    @property
    def best(self) -> tuple[int, int] | None:
        """(iy, ix) of the lowest score, or None when every cell diverged."""
        if not np.any(np.isfinite(self.score)):
            return None
        iy, ix = np.unravel_index(int(np.argmin(self.score)), self.score.shape)
        return int(iy), int(ix)

    def gains_at(self, cell: tuple[int, int]) -> dict[str, float]:
        """``{x name: value, y name: value}`` of cell (iy, ix), e.g. to apply it."""
        iy, ix = cell
        return {self.grid.x.name: float(self.grid.x.values[ix]), self.grid.y.name: float(self.grid.y.values[iy])}


def cell_params(scenario: Scenario, grid: Grid, cell: tuple[int, int]) -> fc.SimulationParams:
    """The scalar parameters of one cell (iy, ix): what a single-robot simulation of it runs."""
    iy, ix = cell
    params = grid_mod.with_gain(scenario.params, grid.x.name, float(grid.x.values[ix]))
    return grid_mod.with_gain(params, grid.y.name, float(grid.y.values[iy]))


def plan_batches(grid: Grid) -> list[np.ndarray]:
    """Flat cell indices (iy * nx + ix) of each batched run: one run if both gains are per-element, one per
    value of a gain that is not (and one per cell when neither is)."""
    ny, nx = grid.shape
    index = np.arange(ny * nx).reshape(ny, nx)
    per_x, per_y = grid_mod.is_per_element(grid.x.name), grid_mod.is_per_element(grid.y.name)
    if per_x and per_y:
        return [index.ravel()]
    if per_x:
        return [index[iy] for iy in range(ny)]
    if per_y:
        return [index[:, ix] for ix in range(nx)]
    return [np.array([i]) for i in index.ravel()]


def run_sweep(
    scenario: Scenario,
    grid: Grid,
    progress: ProgressCallback | None = None,
    cancel=None,
) -> SweepResult:
    """Run the scenario for every cell of the grid.

    Args:
        scenario: What to run.
        grid: The two gains and their values (see :func:`app.sweep.grid.make_grid`).
        progress: Called about 200 times per batch with (fraction done, message), from this thread.
        cancel: Anything with ``is_set()`` (a ``threading.Event`` or ``multiprocessing.Event``); checked as
            often as progress is reported.

    Raises:
        SweepCancelledError: ``cancel`` was set.
        fi_core.InvalidParameterError: a swept gain that the scenario does not use or cannot take.
    """
    for axis in (grid.x, grid.y):
        grid_mod.check_relevant(axis.name, scenario.params)
    start = time.perf_counter()
    run = _Runner(scenario, grid, progress, cancel)
    pending = list(reversed(plan_batches(grid)))
    while pending:
        cells = pending.pop()
        halves = run.run_batch(cells)
        if halves:
            pending.extend(reversed(halves))
            run.planned += len(cells) * scenario.n_steps
    return run.result(time.perf_counter() - start)


class _Runner:
    """The state of one sweep: per-cell outputs filled batch by batch, and the progress bookkeeping."""

    def __init__(self, scenario: Scenario, grid: Grid, progress: ProgressCallback | None, cancel) -> None:
        self.scenario = scenario
        self.grid = grid
        self.progress = progress
        self.cancel = cancel
        size = grid.size
        self.has_obstacle = scenario.params.obstacle is not None
        self.metrics: dict[str, np.ndarray] = {}
        self.diverged = np.zeros(size, dtype=bool)
        self.diverged_at = np.full(size, np.nan)
        self.final_q = np.zeros((size, scenario.chain.n_dof))
        self.done = 0  # robot-steps finished
        self.planned = size * scenario.n_steps  # robot-steps to run (grows with reruns)
        self.reported = 0.0
        self.runs = 0
        self.finished_cells = 0

    def _params(self, cells: np.ndarray) -> tuple[fc.SimulationParams, int | None]:
        # Per-element gains as (B,) arrays; a gain that is not per-element has one value over the batch.
        iy, ix = np.divmod(cells, self.grid.shape[1])
        params, batched = self.scenario.params, False
        for axis, idx in ((self.grid.x, ix), (self.grid.y, iy)):
            values = axis.values[idx]
            if grid_mod.is_per_element(axis.name):
                params, batched = grid_mod.with_gain(params, axis.name, values.copy()), True
            else:
                params = grid_mod.with_gain(params, axis.name, float(values[0]))
        return params, (len(cells) if batched else None)

    def run_batch(self, cells: np.ndarray) -> list[np.ndarray]:
        """Run one batch; returns [] when done, or the two halves to rerun after a divergence."""
        params, batch = self._params(cells)
        sc = self.scenario
        sim = sc.simulation(params, batch)
        acc = RunMetrics(len(cells), params, sc.chain, sc.control_points)
        every = max(1, sc.n_steps // 200)
        self.runs += 1
        failed_at = None
        with np.errstate(all="ignore"):  # fi_core refuses non-finite steps itself
            for k in range(sc.n_steps):
                if k % every == 0:
                    self._tick(len(cells) * k, f"{self.finished_cells}/{self.grid.size} cells, t = {k * sc.dt:.2f} s")
                try:
                    snap = sim.step(sc.dt)
                except fc.FiError:
                    failed_at = k * sc.dt
                    break
                acc.update(snap)
        self.done += len(cells) * (sc.n_steps if failed_at is None else acc.steps)
        if failed_at is not None and len(cells) > 1:
            half = len(cells) // 2
            return [cells[:half], cells[half:]]
        acc.finish(sim.q)
        self._store(cells, acc, failed_at)
        return []

    def _store(self, cells: np.ndarray, acc: RunMetrics, failed_at: float | None) -> None:
        for name, values in acc.as_dict(self.has_obstacle).items():
            self.metrics.setdefault(name, np.full(self.grid.size, np.nan))[cells] = values
        self.final_q[cells] = acc.final_q
        if failed_at is not None:
            self.diverged[cells] = True
            self.diverged_at[cells] = failed_at
        self.finished_cells += len(cells)

    def _tick(self, running: int, message: str) -> None:
        if self.cancel is not None and self.cancel.is_set():
            raise SweepCancelledError("sweep cancelled")
        if self.progress is not None:
            self.reported = max(self.reported, min(1.0, (self.done + running) / self.planned))
            self.progress(self.reported, message)

    def result(self, elapsed: float) -> SweepResult:
        shape = self.grid.shape
        metrics = {name: values.reshape(shape) for name, values in self.metrics.items()}
        diverged = self.diverged.reshape(shape)
        limit = self.scenario.speed_limit
        score = compute_score(metrics["max_position_error"], metrics["max_joint_speed"], diverged, limit)
        if self.progress is not None:
            self.progress(1.0, f"{self.grid.size}/{self.grid.size} cells, {int(diverged.sum())} diverged")
        return SweepResult(
            grid=self.grid,
            label=self.scenario.label,
            duration=self.scenario.n_steps * self.scenario.dt,
            dt=self.scenario.dt,
            speed_limit=limit,
            metrics=metrics,
            units={k: v for k, v in metric_units(self.scenario.params).items() if k in metrics},
            diverged=diverged,
            diverged_at=self.diverged_at.reshape(shape),
            score=score,
            score_rule=SCORE_TEXT.replace("speed_limit", f"speed_limit ({limit:.4g} rad/s)"),
            final_q=self.final_q.reshape(shape + (-1,)),
            runs=self.runs,
            elapsed=elapsed,
        )
