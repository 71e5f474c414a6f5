"""What value each kind of viser widget may receive from a browser.

A browser sends a widget's new value as ``GuiUpdateMessage(uuid, {"value": v})``. viser 1.1.1 casts ``v``
to the type of the current value (``bool("false")`` is True, ``float("nan")`` passes) and never checks it
against the widget's options or bounds; these rules do, per widget type, from the widget's own props.
"""

from __future__ import annotations

from typing import Any

import viser

from app.guard.errors import GuardError
from app.guard.schema import is_real

MAX_TEXT_LENGTH = 1000
"""Characters a text field accepts from a browser."""


class RejectedValueError(GuardError, ValueError):
    """A browser's value for a widget is not one the widget offers (internal: becomes a log line and an echo)."""


def check_widget_value(handle: Any, value: Any, max_text_length: int = MAX_TEXT_LENGTH) -> Any:
    """Return ``value`` if a browser may set it on ``handle``; the caller forwards it unchanged.

    Args:
        handle: A viser GUI input handle (slider, dropdown, checkbox, ...).
        value: The decoded ``value`` of the update.
        max_text_length: Longest string a text field accepts.

    Raises:
        RejectedValueError: naming the widget, the value and what it accepts.
    """
    label = getattr(handle, "label", "?")
    if handle.disabled or not handle.visible:
        raise RejectedValueError(f"widget {label!r} is disabled or hidden")
    if isinstance(handle, viser.GuiButtonHandle):
        _require(value is True, label, value, "true (a click)")
    elif isinstance(handle, viser.GuiCheckboxHandle):
        _require(isinstance(value, bool), label, value, "true or false")
    elif isinstance(handle, (viser.GuiDropdownHandle, viser.GuiButtonGroupHandle)):
        options = tuple(handle.options)
        _require(isinstance(value, str) and value in options, label, value, f"one of {options}")
    elif isinstance(handle, (viser.GuiSliderHandle, viser.GuiNumberHandle)):
        _check_number(handle, value, label)
    elif isinstance(handle, viser.GuiMultiSliderHandle):
        _check_multi_slider(handle, value, label)
    elif isinstance(handle, (viser.GuiVector2Handle, viser.GuiVector3Handle)):
        _check_vector(handle, value, label)
    elif isinstance(handle, (viser.GuiRgbHandle, viser.GuiRgbaHandle)):
        n = len(handle.value)
        ok = isinstance(value, list) and len(value) == n and all(_is_int(v) and 0 <= v <= 255 for v in value)
        _require(ok, label, value, f"{n} integers in [0, 255]")
    elif isinstance(handle, viser.GuiTextHandle):
        ok = isinstance(value, str) and len(value) <= max_text_length and "\x00" not in value
        _require(ok, label, value, f"a string of at most {max_text_length} characters")
    else:  # upload buttons (values arrive by file transfer), progress bars, anything newer: output only
        raise RejectedValueError(f"widget {label!r} ({type(handle).__name__}) takes no value from a browser")
    return value


def _require(ok: bool, label: str, value: Any, expected: str) -> None:
    if not ok:
        raise RejectedValueError(f"widget {label!r}: {_short(value)} is not {expected}")


def _short(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def _is_int(value: Any) -> bool:
    return isinstance(value, int) and not isinstance(value, bool)


def _in_range(value: float, low: float | None, high: float | None) -> bool:
    return (low is None or value >= low) and (high is None or value <= high)


def _check_number(handle: Any, value: Any, label: str) -> None:
    low, high = handle.min, handle.max
    bounds = f"[{'-inf' if low is None else low}, {'inf' if high is None else high}]"
    _require(is_real(value) and _in_range(value, low, high), label, value, f"a finite number in {bounds}")
    if _is_int(handle.value):  # an integer slider: viser would truncate 2.5 to 2
        _require(float(value).is_integer(), label, value, f"an integer in {bounds}")


def _check_multi_slider(handle: Any, value: Any, label: str) -> None:
    n = len(handle.value)
    expected = f"{n} increasing finite numbers in [{handle.min}, {handle.max}]"
    ok = isinstance(value, list) and len(value) == n and all(is_real(v) for v in value)
    ok = ok and all(_in_range(v, handle.min, handle.max) for v in value)
    ok = ok and all(a <= b for a, b in zip(value[:-1], value[1:], strict=True))
    _require(ok, label, value, expected)


def _check_vector(handle: Any, value: Any, label: str) -> None:
    n = len(handle.value)
    low = handle.min if handle.min is not None else (None,) * n
    high = handle.max if handle.max is not None else (None,) * n
    ok = isinstance(value, list) and len(value) == n and all(is_real(v) for v in value)
    ok = ok and all(_in_range(v, lo, hi) for v, lo, hi in zip(value, low, high, strict=True))
    _require(ok, label, value, f"{n} finite numbers within {handle.min} .. {handle.max}")


__all__ = ["MAX_TEXT_LENGTH", "RejectedValueError", "check_widget_value"]
