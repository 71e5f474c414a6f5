"""A live uPlot chart whose components are never removed, and whose options change only with its series.

Two facts of viser 1.1.1's client shape this module:

* **A batch's GUI updates are applied after its additions and removals** (``client/src/MessageHandler.tsx``,
  ``guiUpdates``): the client handles the messages that arrived since its last animation frame together, so
  a data or ``visible`` update sent shortly before a chart's removal reached a component that no longer
  existed ("Tried to update non-existent component", hundreds per lesson step when charts were replaced at
  every change of their y ticks), and a chart mounted in that churn could keep a plot area of width 0. So a
  :class:`ChartSlot` never removes a component it has shown: another series or title switches to another
  component of its pool, hiding the one before (a hidden component gets no updates).
* **Any option but the size re-creates the uPlot instance** (uplot-react), and viser's client then keeps the
  x window as a fraction of the x extent computed against the old data: the window slid at the wrong width
  and the chart looked frozen. So the options of a component never change: the y axis scales itself in the
  browser (:func:`auto_y`, a soft top so an idle chart spans a small range) with tick steps a 3-decimal
  label can show (:data:`INCRS`), or is fixed for good (the log chart).
"""

from __future__ import annotations

import json
from typing import Any

import numpy as np
import viser

X_SCALE = {"time": False, "auto": True}
"""The x (time) scale: follows the data (the client keeps the window over the whole extent)."""
INCRS = [m * 10.0**k for k in range(-3, 13) for m in (1.0, 2.0, 5.0)]
"""Tick steps of an auto y axis: uPlot labels ticks with at most 3 decimals (0.0002 would print "0")."""
PADDING = (12, 24, 0, 0)
"""Chart padding (top, right, bottom, left), px: room above the top tick, whose label is centred on it."""
POOL = 8
"""Components a slot keeps; past that, the one hidden longest is removed (long after its last update)."""


def auto_y(soft_max: float, soft_min: float = 0.0) -> dict[str, Any]:
    """A y scale the browser fits to the data, spanning at least [soft_min, soft_max] (both grow with it)."""
    return {
        "auto": True,
        "range": {"min": {"soft": soft_min, "mode": 1, "pad": 0.0}, "max": {"soft": soft_max, "mode": 1, "pad": 0.1}},
    }


AUTO_AXES = ({}, {"incrs": INCRS, "size": 56})
"""Axes of an auto y scale (x: uPlot's)."""


class ChartSlot:
    """One chart's place in a container, and the components it switches between.

    Args:
        gui: ``server.gui``.
        container: The folder or tab the chart lives in.
        order: Its place among the container's widgets (None: after those added before it).
    """

    def __init__(self, gui: viser.GuiApi, container: Any, order: float | None = None) -> None:
        self._gui, self._container, self._order = gui, container, order
        self._pool: dict[str, Any] = {}
        """Options (JSON) -> component; the order of insertion is the order of last use."""
        self.handle: Any | None = None
        """The component in use (None before the first :meth:`show`)."""

    def show(
        self,
        *,
        data: tuple[np.ndarray, ...],
        series: tuple[dict, ...],
        title: str,
        y_scale: dict[str, Any],
        axes: tuple[dict, ...] | None = AUTO_AXES,
        visible: bool = True,
    ) -> None:
        """Draw ``data`` with these options (a component per distinct options, kept).

        Args:
            data: x (s, shape (n,)) then one array of shape (n,) per y series.
            series: uPlot series, x first; as many as ``data``.
            title: Shown above the chart.
            y_scale: uPlot scale of y (:func:`auto_y`, or a fixed ``{"auto": False, "range": [lo, hi]}``).
            axes: uPlot axes (x, y).
            visible: Whether the chart is shown (a hidden chart is sent no data).
        """
        key = json.dumps([series, title, y_scale, axes], sort_keys=True)
        handle = self._pool.pop(key, None)
        if handle is None:
            handle = self._add(data, series, title, y_scale, axes, visible)
        elif visible:
            handle.data = data  # before it shows: a hidden component mounts with the newest data
        self._pool[key] = handle
        if self.handle is not None and self.handle is not handle:
            self.handle.visible = False
        self.handle = handle
        handle.visible = visible
        while len(self._pool) > POOL:
            oldest = next(iter(self._pool))
            self._pool.pop(oldest).remove()

    def hide(self) -> None:
        if self.handle is not None:
            self.handle.visible = False

    def _add(self, data, series, title, y_scale, axes, visible) -> Any:
        with self._container:
            handle = self._gui.add_uplot(
                data=data,
                series=series,
                title=title,
                scales={"x": dict(X_SCALE), "y": y_scale},
                axes=axes,
                legend={"show": True, "live": False},
                aspect=2.0,
                padding=PADDING,
                order=self._order,
                visible=visible,
            )
        if self._order is None:
            self._order = handle.order  # every component of the slot takes the slot's place
        return handle
