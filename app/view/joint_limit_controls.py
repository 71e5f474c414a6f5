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
from app.view.plots import POINTS, WINDOW_SECONDS
from app.view.scene import COLORS
from app.view.uplot_chart import ChartSlot, auto_y

GAIN_EXPONENT_RANGE = (math.log10(GAIN_RANGE[0]), math.log10(GAIN_RANGE[1]))
TITLE = "smallest joint-limit margin [rad] (< 0: past a limit)"


def _gain_exponent(frame: Frame) -> float:
    return math.log10(frame.joint_limits.gain)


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
        self.slot = ChartSlot(gui, self._tab)
        self._key: tuple | None = None
        self._label = ""

    def refresh(self, frame: Frame) -> None:
        """Enable the clamp only with the mode on, label the gain, and draw the margin chart."""
        lim = frame.joint_limits
        self.gui_clamp.disabled = not lim.enabled
        label = f"αl = {lim.gain:.3g}"
        if label != self._label:
            self.gui_gain.label = self._label = label
        self._draw(frame)

    @property
    def gui_plot(self) -> Any:
        """The chart's component shown now (None before its first data)."""
        return self.slot.handle

    def _draw(self, frame: Frame) -> None:
        lim = frame.joint_limits
        arms = tuple((name, arm.label) for name, arm in frame.arms.items())
        if arms != self._key:
            series = [{"label": "t [s]"}, {"label": "limit", "stroke": "#888888", "width": 1, "dash": [4, 4]}]
            series += [
                {"label": lab if a == "main" else f"{lab} ghost", "stroke": "#{:02x}{:02x}{:02x}".format(*COLORS[a]),
                 "width": 1.5}
                for a, lab in arms
            ]  # fmt: skip
            self._series, self._key = tuple(series), arms
        finite = bool(np.any(np.isfinite(lim.lower)) or np.any(np.isfinite(lim.upper)))
        if not finite:  # a robot without finite limits has nothing to show
            self.slot.hide()
            return
        history = frame.history
        rows = int(WINDOW_SECONDS / history.record_period)
        tables = {a: history.buffers[a].last(rows) for a, _ in arms}
        n = min(len(t) for t in tables.values())
        if n < 2:
            return
        every = max(1, n // POINTS)
        q_cols = [history.column(f"q{i + 1}") for i in range(len(lim.lower))]
        tables = {a: t[-n:][::-1][::every][::-1] for a, t in tables.items()}
        x = tables["main"][:, history.column("t")]
        ys = [np.clip(min_margin(lim.lower, lim.upper, tables[a][:, q_cols]), -1e3, 1e3) for a, _ in arms]
        # The y axis always shows the limit (0): it spans at least [0, 0.1] rad and grows below 0 past a limit.
        self.slot.show(data=(x, np.zeros_like(x), *ys), series=self._series, title=TITLE, y_scale=auto_y(0.1))
