"""A gain on a log scale: a slider of log10(value) and, beside it, a box that shows and takes the value itself.

viser's slider has a number box tied to the slider's own value; on a slider of log10(Γ) that box shows the
exponent (4 for Γ = 10⁴) and takes one (typing 5 gives Γ = 10⁵; α_f = 1 shows "0"). So a
:class:`LogControl` is a slider without a box (a one-handle ``add_multi_slider``: mouse only, no keyboard)
and a text box of the value, which takes any positive number as typed: ``1e4``, ``100000``, ``0.5``,
``2.5e5``. Both send the same command (value in SI) through :class:`app.view.bindings.Bindings`, and
both show the value in force without echo; the box keeps the user's own spelling while it equals the
value in force (``100000`` is not rewritten as ``1e5``) and is never rewritten while being typed in. Text
that no more typing can make a positive number ("abc", "nan", "-1") is refused at once on the status line,
naming the box, and the box shows the value in force again after the typing grace.
"""

from __future__ import annotations

import math
import re
from collections.abc import Callable
from typing import Any

from app.session.commands import RefuseTyped
from app.session.frame import Frame
from app.view.bindings import Bindings
from app.view.handlers import pow10

TYPING_GRACE = 1.5
"""Seconds after the last keystroke during which a frame does not rewrite the box (a partial "1e" stays)."""


def format_value(value: float) -> str:
    """A gain as the box shows it: "1e4", "2.5e5", "0.5", "100", "1e-3"."""
    if value == 0.0 or not math.isfinite(value):
        return f"{value:g}"
    if 1e-2 <= abs(value) < 1e4:
        return f"{value:.4g}"
    mantissa, exp = f"{value:.3e}".split("e")
    mantissa = mantissa.rstrip("0").rstrip(".")
    return f"{mantissa}e{int(exp)}"


def parse_value(text: Any) -> float | None:
    """The positive finite number typed, or None (partial input like "1e", "-", "", or garbage; 0 or less,
    which a log scale cannot show). Commas are taken as decimal points ("0,5")."""
    try:
        value = float(str(text).strip().replace(",", ".").replace("_", ""))
    except ValueError:
        return None
    return value if math.isfinite(value) and value > 0.0 else None


_PREFIX = re.compile(r"\+?(\d*\.?\d*)([eE][+-]?\d*)?")
"""Text that more typing can still make a positive number: digits, one point, an exponent being typed."""
EXPECTED = "a positive number such as 1e4, 100000 or 0.5"
"""What a value box takes (the status line says it when a box holds anything else)."""


def is_partial(text: Any) -> bool:
    """True for text on its way to a positive number ("", "1e", "0.", "1e-"); False for text that no more
    typing can make one ("abc", "nan", "-1", "1..2"): the box then says so at once."""
    return _PREFIX.fullmatch(str(text).strip().replace(",", ".").replace("_", "")) is not None


def exponent(value: float) -> float:
    """log10 of a positive gain (what the slider shows)."""
    return float(math.log10(max(float(value), 1e-300)))


class LogControl:
    """A log slider and a value box for one positive gain.

    Args:
        gui: ``server.gui`` (the widgets go into the current container).
        bindings: The panel's bindings.
        label: The label (units included), e.g. "Γ [1/(s·m²)]".
        exponent_range: (low, high) of log10(value) on the slider.
        value: The value at start.
        to_command: value (SI) -> command.
        shown: frame -> the value in force (None: nothing to show, e.g. a matrix Γ).
        hint: The tooltip of both widgets.
    """

    def __init__(
        self,
        gui: Any,
        bindings: Bindings,
        label: str,
        exponent_range: tuple[float, float],
        value: float,
        to_command: Callable[[float], Any],
        shown: Callable[[Frame], float | None],
        hint: str,
    ) -> None:
        low, high = exponent_range
        self.exponent_range = (float(low), float(high))
        self.hint = hint
        marks = tuple((float(e), f"1e{e}") for e in range(int(low), int(high) + 1, 2 if high - low > 6 else 1))
        start = min(max(exponent(value), low), high)
        self.gui_slider = gui.add_multi_slider(label, low, high, 0.05, (start,), marks=marks, hint=hint)
        name = label.split(" [")[0].removeprefix("DLS ")  # "DLS w0 [m³]" -> "w0"
        self.gui_box = gui.add_text(f"{name} =", format_value(value), hint=hint + " (type 1e4, 0.5 ...)")

        def slider_shown(frame: Frame) -> tuple[float] | None:
            v = shown(frame)
            return None if v is None else (min(max(exponent(v), low), high),)

        bindings.bind(self.gui_slider, lambda v: to_command(pow10(_first(v))), slider_shown)
        bindings.bind_text(
            self.gui_box, parse_value, to_command, shown, format_value, TYPING_GRACE,
            partial=is_partial, refuse=lambda text: RefuseTyped(name, str(text)[:40], EXPECTED),
        )  # fmt: skip

    @property
    def disabled(self) -> bool:
        return bool(self.gui_slider.disabled)

    def set_disabled(self, disabled: bool, why: str | None) -> None:
        """Grey both widgets out (``why`` becomes their tooltip) or make them live again."""
        hint = self.hint if not disabled or why is None else why
        for handle in (self.gui_slider, self.gui_box):
            if handle.disabled != disabled:
                handle.disabled = disabled
            if handle.hint != hint:
                handle.hint = hint

    def set_label(self, label: str) -> None:
        if self.gui_slider.label != label:
            self.gui_slider.label = label


def _first(value: Any) -> Any:
    """A one-handle multi-slider's value is a 1-tuple."""
    return value[0] if isinstance(value, (tuple, list)) and value else value
