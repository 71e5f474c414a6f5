"""An ``asyncio.Event`` that any thread may set: the wake-up of viser's message buffers.

viser 1.1.1's ``AsyncMessageBuffer.push`` calls ``message_event.set()`` directly from whichever thread queues
a message (the demo's render thread), and ``asyncio.Event.set`` walks the event's waiters, a deque that
viser's event loop changes as producers wait and wake: under join load that raised ``RuntimeError: deque
mutated during iteration`` in the render thread, and a future completed from the wrong thread. This event
hands every ``set()`` from another thread to its loop (``call_soon_threadsafe``); on the loop it sets at
once.

The render thread queues dozens of messages per frame, each one a ``set()``: only the first of them schedules
a wake-up (a write to the loop's self-pipe and a turn of the loop); the others find it still pending and
leave it at that, since the one wake-up will find their messages too. That saves a syscall and a turn of the
loop per message (in a profile, the wake-ups were about a third of drawing a frame) and leaves the interpreter
to the simulation (issue 22, item 11: drag latency).
"""

from __future__ import annotations

import asyncio
import functools


class LoopBoundEvent(asyncio.Event):
    """An event whose waiters are only ever woken on ``loop``'s thread.

    Args:
        loop: The event loop that waits on the event.
    """

    def __init__(self, loop: asyncio.AbstractEventLoop) -> None:
        super().__init__()
        self._owner = loop
        self._set_here = functools.partial(asyncio.Event.set, self)
        self._scheduled = False
        """A wake-up is scheduled on the loop and has not run yet."""

    def set(self) -> None:
        """Set the event: now on the loop's thread, else scheduled on the loop (no-op once the loop closed)."""
        try:
            running = asyncio.get_running_loop()
        except RuntimeError:
            running = None
        if running is self._owner:
            self._set_here()
            return
        if self._scheduled:  # the pending wake-up runs after this call: its waiter sees what was queued before
            return
        self._scheduled = True
        try:
            self._owner.call_soon_threadsafe(self._set_on_loop)
        except RuntimeError:  # the loop is closed (a write after the server stopped): nobody waits
            self._scheduled = False

    def _set_on_loop(self) -> None:
        # Cleared before the set: a set() from another thread from now on schedules a wake-up of its own.
        self._scheduled = False
        self._set_here()
