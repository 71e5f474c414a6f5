"""Tiles: the grid cut into pieces, each ONE batched fi_core simulation, and what one tile computes.

A tile is a run of flat cell indices (C-order over ``Grid.shape``) that share the value of every swept gain
fi_core does not take per robot (:func:`app.sweep.grid.is_per_element`): those gains are one scalar over the
batch, the others (B,) arrays. The plan depends only on the grid and the tile size, never on who runs the
tiles, so the numbers are the same on one core or a hundred workers (a batch's exact-step squaring count is
shared by its robots: element i of a batch agrees with a single-robot run to ~1e-11, identically for the
same batch).

Divergence. fi_core refuses a step that would produce NaN/inf anywhere in a batch (``NumericalError``, state
unchanged) or a stiffness beyond its integrator's range (``InvalidParameterError`` from ``step``), for the
whole batch at once. :func:`run_tile` then reruns that batch from t = 0 as two halves, recursively, until the
failing robots run alone: each is marked diverged (at the time of its failure, its statistics up to then
kept) and every other cell still gets its full run.

:func:`run_tile` is a plain function of picklable arguments returning plain arrays: a Dask worker runs it
as it is (``app.sweep.cluster``).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

import fi_core as fc
from app.sweep import grid as grid_mod
from app.sweep.grid import Grid
from app.sweep.metrics import RunMetrics
from app.sweep.scenario import Scenario

DEFAULT_TILE_CELLS = 144
"""Cells per tile unless told (a 12 x 12 map is one batch; see benchmarks/sweep_scale.py for the effect)."""
MAX_TILE_CELLS = 4096
"""Largest tile (memory: a batch of B robots holds a few (B, 6, n) stacks)."""
TILE_PROGRESS_STEPS = 200
"""A tile reports (and checks its cancel) about this many times over its run."""

TileProgress = Callable[[int], None]
"""``progress(robot-steps done so far in this tile)``; it may raise to cancel."""


class SweepCancelledError(fc.FiError):
    """The sweep was cancelled before it finished (nothing is returned)."""


def plan_tiles(grid: Grid, tile_cells: int = DEFAULT_TILE_CELLS) -> list[np.ndarray]:
    """(B,) flat cell indices of every tile, in order: cells grouped by the values of the gains that are not
    per-element, each group cut into runs of at most ``tile_cells``.

    Raises:
        fi_core.InvalidParameterError: ``tile_cells`` not an integer in [1, MAX_TILE_CELLS].
    """
    tile_cells = check_tile_cells(tile_cells)
    cells = np.arange(grid.size)
    scalar = [k for k, a in enumerate(grid.axes) if not grid_mod.is_per_element(a.name)]
    if scalar:
        indices = grid.axis_indices(cells)
        key = np.ravel_multi_index([indices[k] for k in scalar], [len(grid.axes[k].values) for k in scalar])
        groups = [cells[key == g] for g in np.unique(key)]
    else:
        groups = [cells]
    return [group[i : i + tile_cells] for group in groups for i in range(0, len(group), tile_cells)]


def check_tile_cells(value) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or not 1 <= value <= MAX_TILE_CELLS:
        raise fc.InvalidParameterError("tile cells", value, f"an integer in [1, {MAX_TILE_CELLS}]")
    return int(value)


def cell_params(scenario: Scenario, grid: Grid, cell: tuple[int, ...]) -> fc.SimulationParams:
    """The scalar parameters of one cell (an index tuple in ``grid.shape`` order, (iy, ix) in 2-D): what a
    single-robot simulation of it runs."""
    params = scenario.params
    for name, value in grid.gains_at(cell).items():
        params = grid_mod.with_gain(params, name, value)
    return params


@dataclass(frozen=True, eq=False)  # array fields: compare by identity
class TileResult:
    """What one tile computed: plain arrays over its B cells (they cross process boundaries)."""

    cells: np.ndarray
    """(B,) flat cell indices."""
    metrics: dict[str, np.ndarray]
    """Metric name -> (B,) values (NaN where a cell failed at t = 0)."""
    diverged: np.ndarray
    """(B,) True where fi_core refused a step of that cell."""
    diverged_at: np.ndarray
    """(B,) time of the refused step, s (NaN for the others)."""
    final_q: np.ndarray
    """(B, n) configuration at the end (where it stopped if diverged)."""
    runs: int
    """Batched simulations run (1, plus the reruns after a divergence)."""
    robot_steps: int
    """Robot-steps simulated (reruns included): the tile's work."""
    cpu_s: float = 0.0
    """CPU time the tile took in its thread, s (what it costs wherever it ran, whatever the machine's load)."""


def _batch_params(scenario: Scenario, grid: Grid, cells: np.ndarray) -> tuple[fc.SimulationParams, int | None]:
    # Per-element gains as (B,) arrays; a gain that is not per-element has one value over the tile.
    params, batched = scenario.params, False
    for axis, idx in zip(grid.axes, grid.axis_indices(cells), strict=True):
        values = axis.values[idx]
        if grid_mod.is_per_element(axis.name):
            params, batched = grid_mod.with_gain(params, axis.name, values.copy()), True
        else:
            params = grid_mod.with_gain(params, axis.name, float(values[0]))
    return params, (len(cells) if batched else None)


def run_tile(scenario: Scenario, grid: Grid, cells: np.ndarray, progress: TileProgress | None = None) -> TileResult:
    """Run one tile (one batched simulation, reruns of its halves after a divergence).

    Raises:
        SweepCancelledError: from ``progress`` (a cancel).
    """
    cpu_start = time.thread_time()
    cells = np.asarray(cells, dtype=np.int64)
    size, n = len(cells), scenario.chain.n_dof
    has_obstacle = scenario.params.obstacle is not None
    out_metrics: dict[str, np.ndarray] = {}
    diverged = np.zeros(size, dtype=bool)
    diverged_at = np.full(size, np.nan)
    final_q = np.zeros((size, n))
    counters = {"runs": 0, "steps": 0}
    pending = [np.arange(size)]  # positions within the tile
    while pending:
        part = pending.pop()
        acc, failed_at, sim = _run_batch(scenario, grid, cells[part], counters, progress)
        if failed_at is not None and len(part) > 1:
            half = len(part) // 2
            pending.extend([part[half:], part[:half]])  # the first half next
            continue
        acc.finish(sim.q)
        for name, values in acc.as_dict(has_obstacle).items():
            out_metrics.setdefault(name, np.full(size, np.nan))[part] = values
        final_q[part] = acc.final_q
        if failed_at is not None:
            diverged[part] = True
            diverged_at[part] = failed_at
    cpu = time.thread_time() - cpu_start
    return TileResult(cells, out_metrics, diverged, diverged_at, final_q, counters["runs"], counters["steps"], cpu)


def _run_batch(scenario: Scenario, grid: Grid, cells: np.ndarray, counters: dict, progress: TileProgress | None):
    params, batch = _batch_params(scenario, grid, cells)
    sim = scenario.simulation(params, batch)
    acc = RunMetrics(len(cells), params, scenario.chain, scenario.control_points)
    every = max(1, scenario.n_steps // TILE_PROGRESS_STEPS)
    counters["runs"] += 1
    failed_at = None
    with np.errstate(all="ignore"):  # fi_core refuses non-finite steps itself
        for k in range(scenario.n_steps):
            if progress is not None and k % every == 0:
                progress(counters["steps"] + len(cells) * k)
            try:
                snap = sim.step(scenario.dt)
            except fc.FiError:
                failed_at = k * scenario.dt
                break
            acc.update(snap)
    counters["steps"] += len(cells) * (scenario.n_steps if failed_at is None else acc.steps)
    return acc, failed_at, sim
