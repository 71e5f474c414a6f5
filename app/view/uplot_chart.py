"""Adding a live uPlot chart, and replacing it when its y scale or ticks change.

Why a chart's y range is never changed in place: viser 1.1.1's client (``client/src/components/
UplotComponent.tsx``, the ``useEffect`` on ``[xMin, xMax, plotObj]``) keeps the x window as a fraction of
the x data's extent (``xScaleState.relMin/relMax``), saved when the data changes. A ``scales`` or ``axes``
update makes uplot-react destroy and re-create the chart, and the fraction saved across that is computed
from the destroyed chart's window against another data extent (e.g. 0 .. 0.25 of it): from then on every
data push keeps that wrong fraction, so the window slides at the wrong width and the newest samples are
drawn off its right edge; the chart looks frozen. Sending an x ``range`` does not help: the client then
pins the window once at creation and ``setData`` never moves it. A new chart (new uuid) starts from a fresh
window state (the whole data extent), so a y change adds a new chart at the old one's place instead.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import viser

X_SCALE = {"time": False, "auto": True}
"""The x (time) scale: follows the data (the client keeps the window over the whole extent)."""


def add_chart(
    gui: viser.GuiApi,
    container: Any,
    old: Any | None,
    *,
    data: tuple[np.ndarray, ...],
    series: tuple[dict, ...],
    title: str,
    y_scale: dict[str, Any],
    axes: tuple[dict, ...] | None = None,
    visible: bool = True,
) -> Any:
    """A new chart in ``container`` with its data, y scale and axes; it takes ``old``'s place (``old`` removed).

    Args:
        gui: ``server.gui``.
        container: The folder or tab the chart lives in.
        old: The chart it replaces (its handle), or None for a first chart.
        data: x (s, shape (n,)) then one array of shape (n,) per y series.
        series: uPlot series, x first; same length as ``data``.
        title: Shown above the chart.
        y_scale: uPlot scale of y (e.g. ``{"auto": False, "range": [lo, hi]}``).
        axes: uPlot axes (x, y), or None for uPlot's.
        visible: Whether the chart is shown.

    Returns:
        The new chart's handle.
    """
    with container:
        handle = gui.add_uplot(
            data=data,
            series=series,
            title=title,
            scales={"x": dict(X_SCALE), "y": y_scale},
            axes=axes,
            legend={"show": True, "live": False},
            aspect=2.0,
            order=None if old is None else old.order,
            visible=visible,
        )
    if old is not None:  # removed after the new one is in: the panel's layout does not jump
        old.remove()
    return handle
