"""Heat maps of a sweep (matplotlib, Agg backend; import this module only to draw).

One panel per map (a row of them per family, and per value of the axes after the first two: small
multiples): max position error, max joint speed (the law's command, before the joint speed limit)
and, with an obstacle, the closest approach to its centre. Both axes are log scales in the gains' units;
a white "+" marks the current gains, a white circle the best cell of that map; diverged cells are
grey with an "x".
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # headless: never open a window

import matplotlib.pyplot as plt  # after matplotlib.use: the backend must be chosen first
import numpy as np
from matplotlib.colors import LogNorm, Normalize

from app.sweep.engine import SweepResult
from app.sweep.grid import GainAxis

PANELS = (
    ("max_position_error", "max position error", True),
    ("max_joint_speed", "max commanded joint speed", True),
    ("min_obstacle_distance", "closest approach to the obstacle centre", False),
)
"""(metric, title, log colour scale) of every panel drawn when the result has that metric."""
DPI = 80


def _edges(axis: GainAxis) -> np.ndarray:
    """(N + 1,) cell edges, geometric midpoints between the values (a single value gets ×/÷ 2)."""
    v = axis.values
    if len(v) == 1:
        return np.array([v[0] / 2.0, v[0] * 2.0])
    mid = np.sqrt(v[:-1] * v[1:])
    return np.concatenate(([v[0] ** 2 / mid[0]], mid, [v[-1] ** 2 / mid[-1]]))


def _norm(values: np.ndarray, log: bool):
    finite = values[np.isfinite(values)]
    if log:
        finite = finite[finite > 0]
    if finite.size == 0:
        return Normalize(0.0, 1.0)
    lo, hi = float(finite.min()), float(finite.max())
    if log:
        return LogNorm(lo, hi if hi > lo else lo * 10.0)
    return Normalize(lo, hi if hi > lo else lo + 1.0)


MAX_ROWS = 24
"""Most rows of small multiples drawn (the others are named in the title as left out)."""


def plot_sweep(result: SweepResult, path: str | Path) -> Path:
    """Draw the heat maps of one result into ``path`` (PNG) and return it."""
    return plot_study([result], path)


def plot_study(results: list[SweepResult], path: str | Path) -> Path:
    """Draw every family's heat maps into ``path`` (PNG): one row of panels per family and per value of the
    axes after the first two (small multiples), and return it."""
    rows = [(r, idx) for r in results for idx in np.ndindex(r.grid.shape[:-2])]
    fig = _draw(rows[:MAX_ROWS], column=False, left_out=len(rows) - MAX_ROWS)
    path = Path(path)
    fig.savefig(path, dpi=DPI, format="png")
    plt.close(fig)
    return path


def render_sweep(result: SweepResult, column: bool = True) -> np.ndarray:
    """The heat maps of a 2-D result as an (H, W, 3) uint8 RGB image (for the browser's panel): stacked in a
    column, or in a row. The column of panels fits a narrow side panel; at ``DPI`` it is 368 px wide."""
    fig = _draw([(result, ())], column=column)
    fig.set_dpi(DPI)
    fig.canvas.draw()
    image = np.asarray(fig.canvas.buffer_rgba())[..., :3].copy()
    plt.close(fig)
    return image


def _slice_title(result: SweepResult, idx: tuple[int, ...], several: bool) -> str:
    extra = result.grid.axes[2:]
    parts = [result.label] if several else []
    # idx runs over shape[:-2] = (n_last, ..., n_2): reversed axis order
    parts += [f"{a.label.split(' [')[0]} = {a.values[i]:.3g}" for a, i in zip(extra, reversed(idx), strict=True)]
    return ", ".join(parts)


def _draw(rows: list[tuple[SweepResult, tuple[int, ...]]], column: bool, left_out: int = 0):
    first = rows[0][0]
    panels = [p for p in PANELS if p[0] in first.metrics]
    several = len({id(r) for r, _ in rows}) > 1 or left_out > 0
    if column:  # one slice, panels stacked
        shape, size = (len(panels), 1), (4.6, 3.6 * len(panels))
    else:
        shape, size = (len(rows), len(panels)), (4.6 * len(panels), 4.0 * len(rows))
    fig, axes = plt.subplots(*shape, figsize=size, squeeze=False, layout="constrained")
    grid_axes = axes.reshape(1, -1) if column else axes
    for row, (result, idx) in zip(grid_axes, rows, strict=True):
        prefix = _slice_title(result, idx, several)
        for ax, panel in zip(row, panels, strict=True):
            _draw_panel(fig, ax, result, idx, panel, prefix)
    grid_axes[0][0].legend(loc="lower left", fontsize=7, framealpha=0.6)
    cells = sum(r.grid.size for r in {id(r): r for r, _ in rows}.values())
    title = f"{first.label}: {first.duration:g} s, {first.grid.size} cells"
    if several:
        title = f"{len({id(r) for r, _ in rows})} scenarios, {cells} cells"
    if left_out > 0:
        title += f" ({left_out} more slices not drawn: see sweep.csv)"
    fig.suptitle(title, fontsize=11)
    return fig


def _draw_panel(fig, ax, result: SweepResult, idx: tuple[int, ...], panel, prefix: str) -> None:
    name, title, log = panel
    grid = result.grid
    xe, ye = _edges(grid.x), _edges(grid.y)
    failed = result.failed[idx] if result.failed is not None else np.zeros(result.score[idx].shape, dtype=bool)
    diverged = result.diverged[idx]
    values = np.where(diverged | failed, np.nan, result.metrics[name][idx])
    if log:
        values = np.where(values > 0, values, np.nan)
    cmap = plt.get_cmap("viridis").with_extremes(bad="0.75")
    mesh = ax.pcolormesh(xe, ye, np.ma.masked_invalid(values), cmap=cmap, norm=_norm(values, log))
    fig.colorbar(mesh, ax=ax, label=f"{title} [{result.units[name]}]")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel(grid.x.label)
    ax.set_ylabel(grid.y.label)
    ax.set_title(f"{prefix}: {title}" if prefix else title, fontsize=10 if not prefix else 8)
    iy, ix = np.nonzero(diverged)
    if len(ix):
        ax.plot(grid.x.values[ix], grid.y.values[iy], "x", color="black", markersize=5, label="diverged")
    iy, ix = np.nonzero(failed)
    if len(ix):
        ax.plot(grid.x.values[ix], grid.y.values[iy], "s", mfc="none", mec="red", markersize=5, label="failed")
    ax.plot([grid.x.current], [grid.y.current], "+", color="white", markersize=12, mew=2, label="current")
    score = result.score[idx]
    if np.any(np.isfinite(score)):
        by, bx = np.unravel_index(int(np.argmin(score)), score.shape)
        ax.plot(
            [grid.x.values[bx]], [grid.y.values[by]], "o", mfc="none", mec="white", markersize=11, mew=2, label="best"
        )
