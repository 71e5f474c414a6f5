"""Live uPlot charts of the last ~10 s, one series per running arm (main method, DLS ghost, pinv ghost).

* ||e_p|| (m) and ||e_o||: tracking errors (the orientation chart is hidden for a position-only task,
  where e_o means nothing);
* manipulability w of the task rows (m³ for a 3-D position or pose task, m² for the planar arm), with DLS's
  threshold w0 as a dashed line: DLS damps (and the status line warns) below it;
* σ_min, the smallest singular value of the task Jacobian (what goes to 0 at a singularity). DLS's schedule
  is on w, not on σ_min; the dashed line is w0 mapped onto σ_min with the other singular values as they are
  (σ_min · w0 / w): the main arm's σ_min crosses it exactly when its w crosses w0;
* ||u|| *commanded* by each law before the joint speed limit (log scale): pinv's explodes near a
  singularity, FI's and DLS's stay bounded; the dashed line is the joint speed limit (each joint's speed is
  capped there, so an arm whose commanded speed is far above it moves slower than its law asks);
* ||K Theta - I||_F of the FI estimate: how far Theta is from a right inverse (large while K is singular).

The y range and ticks are computed here (:func:`linear_ticks`, :func:`log_ticks`) and sent with their
labels, because uPlot's default formatter prints anything below 0.0005 as "0": the ticks show the
magnitude (0.002, 1e-4, ...), and an idle chart (errors of 0) spans a small range, not 0 .. 100.
"""

from __future__ import annotations

import math
from typing import Any, NamedTuple

import numpy as np
import viser

from app.session.frame import Frame
from app.view.scene import COLORS
from app.view.uplot_chart import add_chart

WINDOW_SECONDS = 10.0
POINTS = 400
"""Samples per series sent to the browser (decimated from the history)."""
LOG_FLOOR = 1e-6
"""Values below this are shown at this level on the log-scale chart (log(0) is undefined)."""
DISPLAY_MAX = 1e12


class Chart(NamedTuple):
    column: str
    """History column."""
    title: str
    log: bool
    fi_only: bool
    idle_max: float
    """Top of the y range while every value is (near) 0."""
    line: str | None = None
    """Legend of a dashed threshold line (see :func:`threshold`), or None."""


def charts(frame: Frame) -> tuple[Chart, ...]:
    """The charts for the frame's task, titles with their units."""
    return (
        Chart("error_position", "‖e_p‖ position error [m]", False, False, 1e-3),
        Chart("error_orientation", "‖e_o‖ orientation error (sin of half the angle)", False, False, 1e-3),
        Chart("manipulability", f"manipulability w [{frame.w_unit}]", False, False, 1e-3, "DLS w0"),
        Chart("sigma_min", "σ_min of the task Jacobian", False, False, 1e-3, "w0 mapped to σ_min"),
        Chart("speed_commanded", "commanded ‖q̇‖ before the limit [rad/s] (log)", True, False, 1.0, "speed limit"),
        Chart("residual", "‖K Θ − I‖ of the FI estimate", False, True, 1e-3),
    )


CHOSEN = {
    "error": "error_position",
    "orientation": "error_orientation",
    "speed": "speed_commanded",
    "manipulability": "manipulability",
    "sigma": "sigma_min",
}
"""A lesson's plot name (``app.lessons.lesson.PLOTS``) -> its chart's column."""


def shown(chart: Chart, frame: Frame) -> bool:
    """Whether a chart is shown: the ones the frame chooses (all when it chooses none); e_o not for a position task."""
    if chart.column == "error_orientation" and frame.position_only:
        return False
    return not frame.plots or chart.column in {CHOSEN[name] for name in frame.plots}


def threshold(chart: Chart, frame: Frame, main: np.ndarray, column: Any) -> np.ndarray | None:
    """The dashed line of a chart over the main arm's rows ``main`` (``column``: name -> index), or None.

    w: w0; σ_min: w0 mapped onto σ_min with the other singular values as they are, σ_min · w0 / w (so that
    σ_min crosses it when w crosses w0; where w is exactly 0, interpolated from the neighbouring rows, and 0
    if there are none); speed: the joint speed limit.
    """
    n = len(main)
    if chart.column == "manipulability":
        return np.full(n, float(frame.params.dls_w0))
    if chart.column == "sigma_min":
        w, sigma = main[:, column("manipulability")], main[:, column("sigma_min")]
        with np.errstate(divide="ignore", invalid="ignore"):
            line = sigma * float(frame.params.dls_w0) / w
        ok = np.isfinite(line) & (w > 0.0) & (sigma > 0.0)
        if not np.any(ok):
            return np.zeros(n)
        # Where w is exactly 0 the ratio is undefined: the line is taken from the neighbouring rows.
        return np.interp(np.arange(n), np.flatnonzero(ok), line[ok])
    if chart.column == "speed_commanded" and frame.params.joint_speed_limit is not None:
        return np.full(n, float(frame.params.joint_speed_limit))
    return None


def tick_label(value: float) -> str:
    """A tick's text that shows its magnitude: "0", "0.002", "0.25", "40", "2.5e-4", "2.5e5"."""
    if value == 0.0:
        return "0"
    if 1e-3 <= abs(value) < 1e4:
        return f"{value:.4g}"
    mantissa, exp = f"{value:.1e}".split("e")
    return f"{mantissa.rstrip('0').rstrip('.')}e{int(exp)}"


def _nice_ceil(x: float) -> float:
    """The smallest of 1, 2, 2.5, 5 x 10^k that is >= x."""
    k = math.floor(math.log10(x))
    for m in (1.0, 2.0, 2.5, 5.0, 10.0):
        if m * 10.0**k >= x * (1 - 1e-12):
            return m * 10.0**k
    return 10.0 ** (k + 1)


def linear_ticks(top: float, idle_max: float) -> tuple[tuple[float, float], tuple[float, ...], tuple[str, ...]]:
    """(range, splits, labels) of a non-negative chart whose largest value is ``top``."""
    hi = _nice_ceil(max(top, idle_max))
    splits = tuple(hi * i / 4 for i in range(5))
    return (0.0, hi), splits, tuple(tick_label(s) for s in splits)


def log_ticks(low: float, high: float) -> tuple[tuple[float, float], tuple[float, ...], tuple[str, ...]]:
    """(range, splits, labels) of a log chart spanning [low, high] (decades, at most 7 labels)."""
    lo = math.floor(math.log10(max(low, LOG_FLOOR)))
    hi = max(math.ceil(math.log10(max(high, LOG_FLOOR))), lo + 1)
    every = max(1, math.ceil((hi - lo) / 6))
    splits = tuple(10.0**k for k in range(lo, hi + 1, every))
    return (10.0**lo, 10.0**hi), splits, tuple(tick_label(s) for s in splits)


def _hex(rgb: tuple[int, int, int]) -> str:
    return "#{:02x}{:02x}{:02x}".format(*rgb)


class Plots:
    """The charts of the plots panel; :meth:`update` draws a frame's history.

    Args:
        gui: ``server.gui``.
        folder: The container (a folder or a panel tab) to put them in.
    """

    def __init__(self, gui: viser.GuiApi, folder: Any) -> None:
        self._gui = gui
        self._folder = folder
        self.handles: dict[str, Any] = {}
        self._series: dict[str, tuple[str, ...]] = {}
        self._key: tuple | None = None
        self._ticks: dict[str, tuple] = {}
        self._specs: dict[str, tuple[tuple[dict, ...], str]] = {}
        """column -> (series, title) of its chart, to add it again with new y ticks."""
        self._sent: tuple[int, float] | None = None
        """(rows, newest t) of the data last sent."""

    def _build(self, frame: Frame, arms: tuple[tuple[str, str], ...]) -> None:
        """(Re)create the charts for these (arm, label) series and titles; uPlot's series are fixed at creation."""
        for handle in self.handles.values():
            handle.remove()
        self.handles, self._ticks, self._specs = {}, {}, {}
        for chart in charts(frame):
            series_arms = [(a, lab) for a, lab in arms if not chart.fi_only or lab.startswith("FI")] or [arms[0]]
            series = [{"label": "t [s]"}] + [
                {"label": lab if a == "main" else f"{lab} ghost", "stroke": _hex(COLORS[a]), "width": 1.5}
                for a, lab in series_arms
            ]
            if chart.line is not None:
                series.append({"label": chart.line, "stroke": "#495057", "width": 1.0, "dash": [6, 4]})
            self._specs[chart.column] = (tuple(series), chart.title)
            self.handles[chart.column] = add_chart(
                self._gui, self._folder, None, data=tuple(np.zeros(2) for _ in series), series=tuple(series),
                title=chart.title, y_scale={"auto": True},
            )  # fmt: skip
            self._series[chart.column] = tuple(a for a, _ in series_arms)
        self._sent = None

    def update(self, frame: Frame) -> None:
        """Refresh every chart with the last ``WINDOW_SECONDS`` of the frame's history."""
        arms = tuple((name, arm.label) for name, arm in frame.arms.items())
        key = (arms, frame.w_unit, frame.robot.version)
        if key != self._key:
            self._build(frame, arms)
            self._key = key
        for chart in charts(frame):
            self.handles[chart.column].visible = shown(chart, frame)
        history = frame.history
        rows = int(WINDOW_SECONDS / history.record_period)
        tables = {a: history.buffers[a].last(rows) for a, _ in arms}
        n = min(len(t) for t in tables.values())
        if n < 2:
            return
        sent = (n, float(tables["main"][-1, 0]))
        if sent == self._sent:  # paused: nothing new, send nothing
            return
        self._sent = sent
        every = max(1, n // POINTS)
        tables = {a: t[-n:][::-1][::every][::-1] for a, t in tables.items()}
        x = tables["main"][:, history.column("t")]
        for chart in charts(frame):
            col = history.column(chart.column)
            ys = [np.clip(tables[a][:, col], -DISPLAY_MAX, DISPLAY_MAX) for a in self._series[chart.column]]
            if chart.line is not None:
                line = threshold(chart, frame, tables["main"], history.column)
                ys.append(np.clip(np.zeros(len(x)) if line is None else line, -DISPLAY_MAX, DISPLAY_MAX))
            if chart.log:
                ys = [np.maximum(y, LOG_FLOOR) for y in ys]
            self._draw(chart, frame, (x, *ys))

    def _draw(self, chart: Chart, frame: Frame, data: tuple[np.ndarray, ...]) -> None:
        """Send a chart's data; with new y ticks, a new chart in its place (see :mod:`app.view.uplot_chart`)."""
        values = np.concatenate(data[1:])
        if chart.log:
            ticks = log_ticks(float(values.min()), float(values.max()))
        else:
            ticks = linear_ticks(float(np.max(np.abs(values))), chart.idle_max)
        if ticks == self._ticks.get(chart.column):
            self.handles[chart.column].data = data
            return
        self._ticks[chart.column] = ticks
        (lo, hi), splits, labels = ticks
        y: dict[str, Any] = {"auto": False, "range": [lo, hi]}
        if chart.log:
            y["distr"] = 3
        series, title = self._specs[chart.column]
        self.handles[chart.column] = add_chart(
            self._gui, self._folder, self.handles[chart.column], data=data, series=series, title=title, y_scale=y,
            axes=({}, {"splits": list(splits), "values": list(labels), "size": 56}), visible=shown(chart, frame),
        )  # fmt: skip
