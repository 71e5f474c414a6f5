"""The "Gain map" folder: sweep the current scenario over a grid of two gains, watch it run, apply a cell.

The gains, the grid and the duration are local choices read when *Sweep* is pressed (they are not
simulation state, so they send nothing on their own). While a sweep runs, a progress bar and *Cancel*; once
it is done, the heat maps the worker drew (max position error, max commanded joint speed, closest approach
to the obstacle when there is one; the white "+" is the gains in force when it started, the white circle
the best cell), the best cell by its score, *Apply best* and *Apply cell*. It reads nothing but frames.
"""

from __future__ import annotations

import functools
from typing import Any

import numpy as np
import viser

from app.session.frame import Frame
from app.session.sweep_runner import SweepFrame
from app.sweep.grid import DEFAULT_SHAPE, MAX_POINTS
from app.view import teach_handlers as th
from app.view.bindings import Bindings

SCORE_TEXT = (
    "Score (lowest is best): max position error x (1 + how far the commanded joint speed goes beyond the "
    "limit, relative). Axes: log-spaced from current / 100 to current x 100."
)


def _label(name: str) -> str:
    return next(label for label, n in th.GAIN_CHOICES.items() if n == name)


class SweepPanel:
    """The Gain map folder.

    Args:
        gui: ``server.gui``.
        bindings: The panel's bindings (buttons send commands through them).
        frame: The first frame.
    """

    def __init__(self, gui: viser.GuiApi, bindings: Bindings, frame: Frame) -> None:
        labels = tuple(th.GAIN_CHOICES)
        with gui.add_folder("Gain map", expand_by_default=False):
            gui.add_markdown("Run the current scenario for a grid of two gains, in a background process.")
            self.gui_x = gui.add_dropdown("x gain", labels, initial_value=_label("gamma"))
            self.gui_y = gui.add_dropdown("y gain", labels, initial_value=_label("lambda_p"))
            # Float-valued on purpose: viser casts a browser's value to the widget's initial type, so an int box
            # would truncate 2.5 to 2 before anyone sees it; as a float, the session refuses a non-integer count.
            self.gui_nx = gui.add_number("cells along x", float(DEFAULT_SHAPE[0]), min=1, max=MAX_POINTS, step=1)
            self.gui_ny = gui.add_number("cells along y", float(DEFAULT_SHAPE[1]), min=1, max=MAX_POINTS, step=1)
            self.gui_duration = gui.add_number(
                "Duration [s]", 0.0, min=0.0, max=20.0, step=0.1, hint="0: one period of the trajectory (at most 20 s)"
            )
            self.gui_sweep = bindings.bind_button(gui.add_button("Sweep", icon=viser.Icon.GRID_DOTS), self._start)
            self.gui_progress = gui.add_progress_bar(0.0, animated=True, visible=False)
            self.gui_cancel = bindings.bind_button(
                gui.add_button("Cancel sweep", icon=viser.Icon.X, visible=False), th.cancel_sweep
            )
            self.gui_message = gui.add_markdown("")
            self.gui_image = gui.add_image(np.zeros((2, 2, 3), dtype=np.uint8), format="png", visible=False)
            self.gui_best = bindings.bind_button(gui.add_button("Apply best", visible=False), th.apply_best)
            self.gui_ix = gui.add_number("cell ix (x)", 0, min=0, max=MAX_POINTS - 1, step=1, visible=False)
            self.gui_iy = gui.add_number("cell iy (y)", 0, min=0, max=MAX_POINTS - 1, step=1, visible=False)
            self.gui_apply = bindings.bind_button(
                gui.add_button("Apply cell", visible=False),
                functools.partial(lambda p: th.apply_cell(p.gui_ix.value, p.gui_iy.value), self),
            )
            self.gui_score = gui.add_markdown(f"_{SCORE_TEXT}_", visible=False)
        self._version = -1
        self._state: str | None = None
        self._message = ""

    def _start(self) -> Any:
        return th.start_sweep(
            self.gui_x.value, self.gui_y.value, self.gui_nx.value, self.gui_ny.value, self.gui_duration.value
        )

    def refresh(self, frame: Frame) -> None:
        """Show the sweep's progress or result."""
        sweep = frame.sweep
        if sweep is None:
            return
        running = sweep.state == "running"
        if sweep.state != self._state:
            self.gui_progress.visible = running
            self.gui_cancel.visible = running
            self.gui_sweep.disabled = running
            self._state = sweep.state
        if running:
            self.gui_progress.value = float(np.clip(100.0 * sweep.fraction, 0.0, 100.0))
        message = _message(sweep)
        if message != self._message:
            self.gui_message.content = message
            self._message = message
        if sweep.version != self._version:
            self._show_result(sweep)
            self._version = sweep.version

    def _show_result(self, sweep: SweepFrame) -> None:
        result = sweep.result
        shown = result is not None
        for handle in (self.gui_best, self.gui_ix, self.gui_iy, self.gui_apply, self.gui_score):
            handle.visible = shown
        if not shown:
            return
        if sweep.image is not None:
            self.gui_image.image = sweep.image
            self.gui_image.visible = True
        ny, nx = result.grid.shape
        self.gui_ix.max, self.gui_iy.max = nx - 1, ny - 1
        self.gui_ix.label = f"cell ix: {result.grid.x.name} index, 0-{nx - 1}"
        self.gui_iy.label = f"cell iy: {result.grid.y.name} index, 0-{ny - 1}"
        self.gui_best.disabled = result.best is None


def _message(sweep: SweepFrame) -> str:
    if sweep.state == "running":
        return f"Sweeping: {sweep.message} ({100 * sweep.fraction:.0f} %)"
    if sweep.state == "idle":
        return ""
    text = {"done": "**Done:** ", "cancelled": "", "failed": "**Failed:** "}[sweep.state] + sweep.message
    best = sweep.result.best if sweep.state == "done" and sweep.result is not None else None
    hint = None if best is None else sweep.result.grid.edge_hint(best)
    return text if hint is None else f"{text}  \n{hint[0].upper()}{hint[1:]}."
