"""Binding widgets to commands, and showing the values in force without echoing them back.

viser runs a widget's ``on_update`` callbacks whenever its value is set, from a browser *or* from Python.
The panel must show the values the session uses (after a case study set its gains, after a typed value
was rejected or clamped, after a robot switch), and those values must never come back as commands: a
:class:`Bindings` sets them "quietly" (its own callback ignores the update it is making, on that thread
only, so a browser's concurrent change still goes through).

Each binding remembers the ticket of the last command its widget sent; a widget is re-synchronised from a
frame only once that frame has applied the command (``frame.applied >= ticket``), so a value the user just
moved is never reset by a frame that predates the move.

A text box that takes a number (:meth:`Bindings.bind_text`) sends a command for each keystroke that makes a
number (browsers send every keystroke), nothing for partial input ("1e"), and a refusal for text that no
more typing can make a number ("abc": the status line names the box); a frame rewrites it only ``grace``
seconds after the last keystroke (``PARTIAL_INPUT_GRACE`` for partial input), and only when what it holds
is not the value in force.
"""

from __future__ import annotations

import functools
import logging
import math
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from app.session.frame import Frame

PARTIAL_INPUT_GRACE = 8.0
"""Seconds after the last keystroke before a box holding no number yet ("", "1e") shows the value in force
again (a slow or loaded browser may take seconds between keystrokes)."""

PENDING_GRACE = 10.0
"""Seconds a frame leaves alone a widget whose browser change has not reached its callback yet. viser drops
the callback when the client left in between (a tab closed right after a drag): past this, the widget shows
the value in force again rather than a value nobody applied."""

logger = logging.getLogger(__name__)


@dataclass
class Binding:
    """One widget: how its value becomes a command, and which value a frame says is in force."""

    handle: Any
    to_command: Callable[..., Any]
    """value -> command (buttons: () -> command)."""
    shown: Callable[[Frame], Any] | None
    """frame -> the value the widget should show (None: nothing to re-sync, e.g. a button)."""
    ticket: int = 0
    """Ticket of the last command this widget sent."""
    parse: Callable[[Any], Any] | None = None
    """Text boxes: text -> value, or None for partial input (nothing is sent)."""
    format: Callable[[Any], str] | None = None
    """Text boxes: value in force -> text."""
    partial: Callable[[Any], bool] | None = None
    """Text boxes: text that does not parse -> whether more typing can still make it a value ("1e")."""
    refuse: Callable[[Any], Any] | None = None
    """Text boxes: text that never will -> the command that says so on the status line."""
    grace: float = 0.0
    """Text boxes: seconds after a keystroke during which frames leave the box alone."""
    edited: float = -math.inf
    """Clock reading of the last keystroke."""
    seen: float = 0.0
    """The widget's ``update_timestamp`` when its value was last sent or shown: another one is a browser
    change whose callback has not run yet, which a frame must not overwrite (for ``PENDING_GRACE`` s)."""
    pending: tuple[float, float] | None = None
    """(that other timestamp, clock reading when a frame first saw it), while it waits for its callback."""


def same(a: Any, b: Any) -> bool:
    """Widget values equal (floats to 1e-9 relative, tuples element-wise)."""
    if isinstance(a, (tuple, list)) and isinstance(b, (tuple, list)):
        return len(a) == len(b) and all(same(x, y) for x, y in zip(a, b, strict=True))
    if isinstance(a, float) or isinstance(b, float):
        try:
            return math.isclose(float(a), float(b), rel_tol=1e-9, abs_tol=1e-12)
        except (TypeError, ValueError):
            return False
    return a == b


class Bindings:
    """The panel's widget bindings.

    Args:
        submit: Queues a command, returns its ticket (``Runner.submit``).
        clock: Seconds, monotonic (text boxes' grace after a keystroke; tests inject one).
    """

    def __init__(self, submit: Callable[[Any], int], clock: Callable[[], float] = time.monotonic) -> None:
        self.submit = submit
        self.clock = clock
        self.items: list[Binding] = []
        self._quiet = threading.local()
        # Browser callbacks run concurrently (see on_update). Not reentrant: a command or submit must never set
        # a bound widget non-quietly (viser would run its callback on this thread, inside the lock).
        self._lock = threading.Lock()

    def bind(self, handle: Any, to_command: Callable[..., Any], shown: Callable[[Frame], Any] | None = None) -> Any:
        """Send ``to_command(value)`` when the user changes ``handle``; show ``shown(frame)`` otherwise."""
        binding = Binding(handle, to_command, shown, seen=handle.update_timestamp)
        self.items.append(binding)
        handle.on_update(functools.partial(self.on_update, binding))
        return handle

    def bind_button(self, handle: Any, to_command: Callable[[], Any]) -> Any:
        binding = Binding(handle, to_command, None, seen=handle.update_timestamp)
        self.items.append(binding)
        handle.on_click(functools.partial(self.on_click, binding))
        return handle

    def bind_text(
        self,
        handle: Any,
        parse: Callable[[Any], Any],
        to_command: Callable[[Any], Any],
        shown: Callable[[Frame], Any],
        format: Callable[[Any], str],
        grace: float,
        partial: Callable[[Any], bool] = lambda _: True,
        refuse: Callable[[Any], Any] | None = None,
    ) -> Any:
        """A text box holding a number: ``to_command(parse(text))`` when it parses, ``refuse(text)`` when it
        does not and ``partial(text)`` says no more typing can make it, ``format(shown(frame))`` when a frame
        says another value is in force (``grace`` s after the last keystroke; longer for partial input)."""
        binding = Binding(
            handle, to_command, shown, parse=parse, format=format, grace=float(grace), seen=handle.update_timestamp,
            partial=partial, refuse=refuse,
        )  # fmt: skip
        self.items.append(binding)
        handle.on_update(functools.partial(self.on_update, binding))
        return handle

    def unbind(self, handle: Any) -> None:
        self.items = [b for b in self.items if b.handle is not handle]

    def on_update(self, binding: Binding, event: Any) -> None:
        """A widget changed: a command, unless the panel itself is setting it.

        viser sets the widget's value on its event loop, then runs the callbacks on a thread pool, so the
        callbacks of a fast drag run concurrently and may finish out of order. Under one lock each reads the
        widget's value as it is now (not as it was when its message came), so the last command sent always
        carries the last value the browser sent: a late callback of an earlier move repeats the newest value.
        """
        if getattr(self._quiet, "handle", None) is binding.handle:
            return
        with self._lock:
            handle = binding.handle
            binding.seen = handle.update_timestamp
            value = handle.value
            if binding.parse is not None:
                binding.edited = self.clock()
                text, value = value, binding.parse(value)
                if value is None:
                    if binding.refuse is not None and not binding.partial(text):  # "abc": never a value
                        binding.ticket = self.submit(binding.refuse(text))
                    return  # partial input ("1e"): nothing to send yet
            binding.ticket = self.submit(binding.to_command(value))

    def on_click(self, binding: Binding, _: Any) -> None:
        binding.ticket = self.submit(binding.to_command())

    def set_quietly(self, handle: Any, value: Any) -> None:
        """Show a value without it becoming a command."""
        self._quiet.handle = handle
        try:
            handle.value = value
        finally:
            self._quiet.handle = None

    def sync(self, frame: Frame) -> None:
        """Every widget whose last command the frame has applied shows the value in force."""
        for binding in self.items:
            if binding.shown is None or frame.applied < binding.ticket:
                continue
            if self._pending(binding):
                continue  # the browser sent a value whose callback has not run yet: that command comes first
            wanted = binding.shown(frame)
            if wanted is None:
                continue
            if binding.parse is not None and binding.format is not None:
                text = binding.handle.value
                typed = binding.parse(text)
                # A box that holds no number yet ("", "1e") is mid-edit: rewriting it would splice the value
                # in force into the user's keystrokes ("1e4" + "e5"), so it waits longer than a typed number
                # or a refused text ("abc": its notice is shown, and others must not keep seeing it).
                mid_edit = typed is None and binding.partial(text)
                grace = max(binding.grace, PARTIAL_INPUT_GRACE) if mid_edit else binding.grace
                if self.clock() - binding.edited < grace:
                    continue  # being typed in
                if typed is None or not same(float(typed), float(wanted)):
                    self._show(binding, binding.format(wanted))
            elif not same(binding.handle.value, wanted):
                self._show(binding, wanted)

    def _pending(self, binding: Binding) -> bool:
        stamp = binding.handle.update_timestamp
        if stamp == binding.seen:
            return False
        if binding.pending is None or binding.pending[0] != stamp:
            binding.pending = (stamp, self.clock())
        if self.clock() - binding.pending[1] < PENDING_GRACE:
            return True
        binding.seen, binding.pending = stamp, None  # its callback never came: show the value in force
        return False

    def _show(self, binding: Binding, value: Any) -> None:
        self.set_quietly(binding.handle, value)
        binding.seen = binding.handle.update_timestamp  # our own change, not one still to be sent
