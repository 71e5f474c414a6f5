"""The filter view: what each method inverts along each singular direction of the main arm's task Jacobian.

A checkbox opens it (the session then analyses the main arm at most 10 times a second, see
:mod:`app.session.filter_watch`); a table then shows, per direction i (largest σ first): σ_i, the FI's
fraction ρ_i, DLS's fraction at the current damping, pinv's gain 1/σ_i and the FI's time constant τ_i,
with the weakest task direction in bold and its one-line reading below. The arrow in the 3D view is
:class:`FilterArrow`. Both read nothing but frames.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import viser

from app.session.filter_watch import FilterFrame
from app.session.frame import Frame
from app.view import teach_handlers as th
from app.view.bindings import Bindings
from fi_core.filter_analysis import format_duration

ARROW_COLOR = (0xD9, 0x48, 0x0F)
"""The weakest direction's arrow (dark orange: apart from the arms' and the target's colours)."""
CLOSED_TEXT = "Open it to see, per singular direction of K, what FI, DLS and pinv invert."


def _fraction(x: float) -> str:
    return f"{x:.2f}"


def _gain(x: float) -> str:
    return "dropped" if x == 0.0 else f"{x:.3g}"


def table(f: FilterFrame) -> str:
    """The filter view's markdown: one row per singular direction, the weakest in bold, and its reading."""
    fi = f.fi_fraction is not None
    head = "| i | σ | FI ρ | DLS | pinv 1/σ | FI τ |" if fi else "| i | σ | DLS | pinv 1/σ |"
    rows = [head, "|---" * (6 if fi else 4) + "|"]
    for i, sigma in enumerate(f.sigma):
        cells = [str(i + 1), f"{sigma:.3g}"]
        if fi:
            cells.append(_fraction(float(f.fi_fraction[i])))
        cells += [_fraction(float(f.dls_fraction[i])), _gain(float(f.pinv_gain[i]))]
        if fi:
            cells.append(format_duration(float(f.tau[i])))
        if i == f.weakest:
            cells = [f"**{c}**" for c in cells]
        rows.append("| " + " | ".join(cells) + " |")
    damping = f"DLS damping λ² = {f.dls_damping:.2g} m²" if f.dls_damping > 0 else "DLS undamped (w ≥ w0)"
    arrow = " The orange arrow points along it." if np.any(f.arrow_vector) else ""
    legend = (
        "ρ: 1 = inverted like pinv, 0 = filtered out; above 1 while σ grows faster than the estimate follows "
        "(Θ still inverts the smaller σ of a moment ago: it over-inverts, then settles back to 1); "
        "τ: the FI's time constant along the direction."
    )
    return "\n".join(rows) + f"\n\n{f.text}.{arrow}  \n{damping}. _{legend}_"


class FilterPanel:
    """The filter view's checkbox and table, in ``container`` (the plots panel's tab).

    Args:
        gui: ``server.gui``.
        container: Where to put it (a folder or a tab).
        bindings: The panel's bindings (the checkbox sends ``SetFilterView``).
        frame: The first frame.
    """

    def __init__(self, gui: viser.GuiApi, container: Any, bindings: Bindings, frame: Frame) -> None:
        with container, gui.add_folder("Filter view", expand_by_default=True):
            self.gui_open = bindings.bind(
                gui.add_checkbox("Show the filter view", frame.filter_open, hint="σ, ρ, DLS, 1/σ and τ per direction"),
                th.filter_view,
                lambda f: f.filter_open,
            )
            self.gui_table = gui.add_markdown(CLOSED_TEXT)
        self._text = CLOSED_TEXT

    def refresh(self, frame: Frame) -> None:
        """Show the frame's analysis (the panel refreshes a few times a second: at most 10 Hz)."""
        if frame.filter is not None:
            text = table(frame.filter)
        elif frame.filter_open:
            text = "Waiting for the next step (the simulation is paused?)."
        else:
            text = CLOSED_TEXT
        if text != self._text:
            self.gui_table.content = text
            self._text = text


class FilterArrow:
    """The arrow at the controlled point along the linear part of the weakest direction (hidden when closed).

    Args:
        server: The viser server.
        size: Marker size, m (the scene's, 0.12 x reach).
    """

    def __init__(self, server: viser.ViserServer, size: float) -> None:
        self.handle = server.scene.add_arrows(
            "/filter_arrow",
            np.array([[[0.0, 0.0, 0.0], [0.0, 0.0, 1.0]]]),
            ARROW_COLOR,
            shaft_radius=size / 20,
            head_radius=size / 8,
            head_length=size / 4,
            visible=False,
        )
        self.shown: tuple[np.ndarray, np.ndarray] | None = None
        """(start, end) of the arrow drawn, m, or None while hidden."""

    def remove(self) -> None:
        self.handle.remove()

    def render(self, f: FilterFrame | None) -> None:
        """Point the arrow along the frame's weakest direction, or hide it (view closed, no linear part)."""
        if f is None or not np.any(f.arrow_vector):
            if self.shown is not None or self.handle.visible:
                self.handle.visible = False
                self.shown = None
            return
        start, end = f.arrow_start, f.arrow_start + f.arrow_vector
        if not (np.all(np.isfinite(start)) and np.all(np.isfinite(end))):  # never send NaN (cannot happen)
            self.handle.visible = False
            self.shown = None
            return
        if self.shown is None or not (np.allclose(self.shown[0], start) and np.allclose(self.shown[1], end)):
            self.handle.points = np.array([[start, end]], dtype=np.float32)
            self.shown = (start, end)
        self.handle.visible = True
