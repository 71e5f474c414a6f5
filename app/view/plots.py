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

The y axes scale themselves in the browser (``app.view.uplot_chart``: a chart's options never change while
its series stay the same), each spanning at least [0, ``Chart.idle_max``] so that an idle chart (errors of 0)
spans a small range, with tick steps of at least 0.001 that uPlot's 3-decimal labels can show. The log chart
is fixed at ``LOG_RANGE`` with its own labels (1e-3 .. 1e6 rad/s: what a converged arm asks, up to pinv's
explosions; higher values are drawn at the top edge).
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np
import viser

from app.session.frame import Frame
from app.view.scene import COLORS
from app.view.uplot_chart import AUTO_AXES, ChartSlot, auto_y

WINDOW_SECONDS = 10.0
POINTS = 400
"""Samples per series sent to the browser (decimated from the history)."""
LOG_RANGE = (1e-3, 1e6)
"""The log chart's y range, rad/s: values outside are drawn at its edges (log(0) is undefined)."""
LOG_SPLITS = (1e-3, 1e-1, 1e1, 1e3, 1e5)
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
        Chart("error_position", "‖e_p‖ position error [m]", False, False, 0.01),
        Chart("error_orientation", "‖e_o‖ orientation error (sin of half the angle)", False, False, 0.01),
        Chart("manipulability", f"manipulability w [{frame.w_unit}]", False, False, 0.01, "DLS w0"),
        Chart("sigma_min", "σ_min of the task Jacobian", False, False, 0.01, "w0 mapped to σ_min"),
        Chart("speed_commanded", "commanded ‖q̇‖ before the limit [rad/s] (log)", True, False, 1.0, "speed limit"),
        Chart("residual", "‖K Θ − I‖ of the FI estimate", False, True, 0.01),
    )


COLUMNS = ("error_position", "error_orientation", "manipulability", "sigma_min", "speed_commanded", "residual")
"""The charts' history columns, top to bottom (those of :func:`charts`)."""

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


def _hex(rgb: tuple[int, int, int]) -> str:
    return "#{:02x}{:02x}{:02x}".format(*rgb)


class Plots:
    """The charts of the plots panel; :meth:`update` draws a frame's history.

    Args:
        gui: ``server.gui``.
        folder: The container (a folder or a panel tab) to put them in.
    """

    def __init__(self, gui: viser.GuiApi, folder: Any) -> None:
        with folder:  # the charts' place, held before they have data (other widgets are added after them)
            place = gui.add_markdown("", visible=False).order
        self.slots = {column: ChartSlot(gui, folder, place + (k + 1) / 100) for k, column in enumerate(COLUMNS)}
        self._series: dict[str, tuple[str, ...]] = {}
        self._specs: dict[str, tuple[tuple[dict, ...], str]] = {}
        """column -> (series, title) of its chart."""
        self._key: tuple | None = None
        self._sent: tuple[int, float] | None = None
        """(rows, newest t) of the data last sent."""

    @property
    def handles(self) -> dict[str, Any]:
        """column -> the component its chart shows now (absent before its first data)."""
        return {column: slot.handle for column, slot in self.slots.items() if slot.handle is not None}

    def visible(self, column: str) -> bool:
        """Whether the chart of this history column is on the page."""
        handle = self.slots[column].handle
        return handle is not None and bool(handle.visible)

    def _series_of(self, frame: Frame, arms: tuple[tuple[str, str], ...]) -> None:
        """The series and titles of every chart for these (arm, label) series."""
        for chart in charts(frame):
            series_arms = [(a, lab) for a, lab in arms if not chart.fi_only or lab.startswith("FI")] or [arms[0]]
            series = [{"label": "t [s]"}] + [
                {"label": lab if a == "main" else f"{lab} ghost", "stroke": _hex(COLORS[a]), "width": 1.5}
                for a, lab in series_arms
            ]
            if chart.line is not None:
                series.append({"label": chart.line, "stroke": "#495057", "width": 1.0, "dash": [6, 4]})
            self._specs[chart.column] = (tuple(series), chart.title)
            self._series[chart.column] = tuple(a for a, _ in series_arms)
        self._sent = None

    def update(self, frame: Frame) -> None:
        """Refresh every chart with the last ``WINDOW_SECONDS`` of the frame's history."""
        arms = tuple((name, arm.label) for name, arm in frame.arms.items())
        key = (arms, frame.w_unit)
        if key != self._key:
            self._series_of(frame, arms)
            self._key = key
        for chart in charts(frame):
            if not shown(chart, frame):
                self.slots[chart.column].hide()
        history = frame.history
        rows = int(WINDOW_SECONDS / history.record_period)
        tables = {a: history.buffers[a].last(rows) for a, _ in arms}
        n = min(len(t) for t in tables.values())
        if n < 2:
            return
        sent = (n, float(tables["main"][-1, 0]), frame.plots, frame.position_only)
        if sent == self._sent:  # paused: nothing new, send nothing
            return
        self._sent = sent
        every = max(1, n // POINTS)
        tables = {a: t[-n:][::-1][::every][::-1] for a, t in tables.items()}
        x = tables["main"][:, history.column("t")]
        for chart in charts(frame):
            if not shown(chart, frame):
                continue
            col = history.column(chart.column)
            ys = [np.clip(tables[a][:, col], -DISPLAY_MAX, DISPLAY_MAX) for a in self._series[chart.column]]
            if chart.line is not None:
                line = threshold(chart, frame, tables["main"], history.column)
                ys.append(np.clip(np.zeros(len(x)) if line is None else line, -DISPLAY_MAX, DISPLAY_MAX))
            if chart.log:
                ys = [np.clip(y, *LOG_RANGE) for y in ys]
            series, title = self._specs[chart.column]
            if chart.log:
                y_scale: dict[str, Any] = {"auto": False, "range": list(LOG_RANGE), "distr": 3}
                axes = ({}, {"splits": list(LOG_SPLITS), "values": [tick_label(v) for v in LOG_SPLITS], "size": 56})
            else:
                y_scale, axes = auto_y(chart.idle_max), AUTO_AXES
            self.slots[chart.column].show(data=(x, *ys), series=series, title=title, y_scale=y_scale, axes=axes)
