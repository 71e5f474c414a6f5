"""Heat maps of a sweep (matplotlib, Agg backend; import this module only to draw).

One panel per map: max position error, max joint speed (the law's command, before the joint speed limit)
and, with an obstacle, the closest approach to its centre. Both axes are log scales in the gains' units;
a white "+" marks the current gains, a white circle the best cell (``SweepResult.best``); diverged cells are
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


def plot_sweep(result: SweepResult, path: str | Path) -> Path:
    """Draw the heat maps into ``path`` (PNG) and return it."""
    fig = _draw(result, column=False)
    path = Path(path)
    fig.savefig(path, dpi=DPI, format="png")
    plt.close(fig)
    return path


def render_sweep(result: SweepResult, column: bool = True) -> np.ndarray:
    """The heat maps as an (H, W, 3) uint8 RGB image (for the browser's panel): stacked in a column, or in a row.

    The column of panels fits a narrow side panel; at ``DPI`` it is 368 px wide.
    """
    fig = _draw(result, column=column)
    fig.set_dpi(DPI)
    fig.canvas.draw()
    image = np.asarray(fig.canvas.buffer_rgba())[..., :3].copy()
    plt.close(fig)
    return image


def _draw(result: SweepResult, column: bool):
    grid = result.grid
    panels = [p for p in PANELS if p[0] in result.metrics]
    shape, size = (
        ((len(panels), 1), (4.6, 3.6 * len(panels))) if column else ((1, len(panels)), (4.6 * len(panels), 4.0))
    )
    fig, axes = plt.subplots(*shape, figsize=size, squeeze=False, layout="constrained")
    axes = axes.reshape(1, -1)
    xe, ye = _edges(grid.x), _edges(grid.y)
    best = result.best
    for ax, (name, title, log) in zip(axes[0], panels, strict=True):
        values = np.where(result.diverged, np.nan, result.metrics[name])
        if log:
            values = np.where(values > 0, values, np.nan)
        cmap = plt.get_cmap("viridis").with_extremes(bad="0.75")
        mesh = ax.pcolormesh(xe, ye, np.ma.masked_invalid(values), cmap=cmap, norm=_norm(values, log))
        fig.colorbar(mesh, ax=ax, label=f"{title} [{result.units[name]}]")
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel(grid.x.label)
        ax.set_ylabel(grid.y.label)
        ax.set_title(title, fontsize=10)
        iy, ix = np.nonzero(result.diverged)
        if len(ix):
            ax.plot(grid.x.values[ix], grid.y.values[iy], "x", color="black", markersize=5, label="diverged")
        ax.plot([grid.x.current], [grid.y.current], "+", color="white", markersize=12, mew=2, label="current")
        if best is not None:
            bx, by = grid.x.values[best[1]], grid.y.values[best[0]]
            ax.plot([bx], [by], "o", mfc="none", mec="white", markersize=11, mew=2, label="best")
    axes[0][0].legend(loc="lower left", fontsize=7, framealpha=0.6)
    fig.suptitle(f"{result.label}: {result.duration:g} s, {grid.size} cells", fontsize=11)
    return fig
