"""The Joint limits folder (mode, clamp, gain alpha_l) and the chart of each arm's smallest joint-limit margin.

Kept apart from :mod:`app.view.panel` so that the panel needs two lines for it: build a
:class:`JointLimitControls` once, call :meth:`JointLimitControls.refresh` with every frame.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from app.session.frame import Frame
from app.session.joint_limits import GAIN_RANGE, min_margin
from app.view import handlers as h
from app.view.plots import POINTS, WINDOW_SECONDS, tick_label
from app.view.scene import COLORS
from app.view.uplot_chart import add_chart

GAIN_EXPONENT_RANGE = (math.log10(GAIN_RANGE[0]), math.log10(GAIN_RANGE[1]))
TITLE = "smallest joint-limit margin [rad] (< 0: past a limit)"


def _gain_exponent(frame: Frame) -> float:
    return math.log10(frame.joint_limits.gain)


def signed_ticks(low: float, high: float) -> tuple[tuple[float, float], tuple[float, ...], tuple[str, ...]]:
    """(range, splits, labels) of a chart spanning [low, high] that always shows 0 (the limit) as a split."""
    low, high = min(low, 0.0), max(high, 0.0)
    span = max(high - low, 0.1)
    step = next(m * 10.0**k for k in range(-3, 4) for m in (1.0, 2.0, 2.5, 5.0) if m * 10.0**k * 5 >= span)
    lo, hi = step * math.floor(low / step - 1e-9), step * math.ceil(high / step + 1e-9)
    splits = tuple(step * i for i in range(round(lo / step), round(hi / step) + 1))
    return (lo, hi), splits, tuple(tick_label(0.0 if abs(s) < 1e-12 else s) for s in splits)


class JointLimitControls:
    """The folder's widgets (bound to handlers like every other control) and the margin chart.

    Args:
        p: The :class:`app.view.panel.Panel` (its server, bindings and plots tab).
        frame: The first frame.
    """

    def __init__(self, p: Any, frame: Frame) -> None:
        gui, bind = p.server.gui, p.bindings
        lim = frame.joint_limits
        self._gui, self._tab = gui, p.tab_plots
        with gui.add_folder("Joint limits", expand_by_default=False):
            self.gui_enabled = bind.bind(
                gui.add_checkbox(
                    "Respect joint limits", lim.enabled, hint="one more row of K₊ (eqs. 23-25), every arm"
                ),
                h.joint_limits_enabled,
                lambda f: f.joint_limits.enabled,
            )
            self.gui_clamp = bind.bind(
                gui.add_checkbox("+ hard clamp at the limits", lim.clamp, disabled=not lim.enabled,
                                 hint="also clip joint speeds that would cross a limit within a step"),
                h.joint_limits_clamp,
                lambda f: f.joint_limits.clamp,
            )  # fmt: skip
            self.gui_gain = gui.add_slider(
                "αl", *GAIN_EXPONENT_RANGE, 0.1, _gain_exponent(frame),
                hint="gain α_l of the limit objective f_l, log scale (the slider shows log10 α_l)",
            )  # fmt: skip
            bind.bind(self.gui_gain, h.joint_limits_gain_exponent, _gain_exponent)
        self._series: tuple[dict, ...] = ()
        self.gui_plot: Any = None
        self._key: tuple | None = None
        self._ticks: tuple | None = None
        self._label = ""

    def refresh(self, frame: Frame) -> None:
        """Enable the clamp only with the mode on, label the gain, and draw the margin chart."""
        lim = frame.joint_limits
        self.gui_clamp.disabled = not lim.enabled
        label = f"αl = {lim.gain:.3g}"
        if label != self._label:
            self.gui_gain.label = self._label = label
        self._draw(frame)

    def _draw(self, frame: Frame) -> None:
        lim = frame.joint_limits
        arms = tuple((name, arm.label) for name, arm in frame.arms.items())
        key = (arms, frame.robot.version)
        if key != self._key:
            series = [{"label": "t [s]"}, {"label": "limit", "stroke": "#888888", "width": 1, "dash": [4, 4]}]
            series += [
                {"label": lab if a == "main" else f"{lab} ghost", "stroke": "#{:02x}{:02x}{:02x}".format(*COLORS[a]),
                 "width": 1.5}
                for a, lab in arms
            ]  # fmt: skip
            self._series = tuple(series)
            self.gui_plot = add_chart(
                self._gui, self._tab, self.gui_plot, data=tuple(np.zeros(2) for _ in series), series=self._series,
                title=TITLE, y_scale={"auto": True},
            )  # fmt: skip
            self._key, self._ticks = key, None
        finite = bool(np.any(np.isfinite(lim.lower)) or np.any(np.isfinite(lim.upper)))
        self.gui_plot.visible = finite  # a robot without finite limits has nothing to show
        history = frame.history
        rows = int(WINDOW_SECONDS / history.record_period)
        tables = {a: history.buffers[a].last(rows) for a, _ in arms}
        n = min(len(t) for t in tables.values())
        if n < 2 or not finite:
            return
        every = max(1, n // POINTS)
        q_cols = [history.column(f"q{i + 1}") for i in range(len(lim.lower))]
        tables = {a: t[-n:][::-1][::every][::-1] for a, t in tables.items()}
        x = tables["main"][:, history.column("t")]
        ys = [np.clip(min_margin(lim.lower, lim.upper, tables[a][:, q_cols]), -1e3, 1e3) for a, _ in arms]
        values = np.concatenate(ys)
        ticks = signed_ticks(float(values.min()), float(values.max()))
        data = (x, np.zeros_like(x), *ys)
        if ticks == self._ticks:
            self.gui_plot.data = data
            return
        # New y ticks: a new chart in this one's place (viser's client would freeze its x window otherwise).
        self._ticks = ticks
        (lo, hi), splits, labels = ticks
        self.gui_plot = add_chart(
            self._gui, self._tab, self.gui_plot, data=data, series=self._series, title=TITLE,
            y_scale={"auto": False, "range": [lo, hi]},
            axes=({}, {"splits": list(splits), "values": list(labels), "size": 56}),
        )  # fmt: skip
