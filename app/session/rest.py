"""When the simulation may stop stepping: nothing on the page would move (the cost of a page left open).

A page that shows a converged arm on a still target costs the server as much as a moving one: 1 kHz of
steps of every arm, and a frame to draw each batch. :func:`at_rest` says when stepping would change nothing
a viewer can see; the runner then rests (``Session.rest``): no steps, no frames, the session clock waits
with it, until any command arrives (a drag, a slider, a connection). Knows no viser.
"""

from __future__ import annotations

import numpy as np

REST_SPEED = 1e-6
"""Largest commanded ‖q̇‖ of an arm at rest, rad/s (about a micrometre per second at the tool)."""
REST_SECONDS = 1.0
"""Simulated seconds every running arm must have stayed below ``REST_SPEED`` before the session rests."""
REST_CHECK = 0.25
"""Wall seconds between two checks of the runner (``at_rest`` reads a second of history)."""


def at_rest(session) -> bool:
    """True when the target is still (dragged: no trajectory, no paper case), no background job reports
    progress, the filter view is closed (its estimate Θ still relaxes while the arm stands), and every
    running arm asked for less than ``REST_SPEED`` over the last ``REST_SECONDS`` of recorded history.

    An arm creeping slower than that (an estimate that inverts a weak direction over minutes) is stopped
    with the rest, until anything changes.
    """
    s = session
    if not s.playing or s.idle or s.error is not None or s.case.setup is not None or s.target.name != "drag":
        return False
    if s.pending or s.teaching.sweeps.running or s.teaching.filter.open:
        return False
    history = s.recorder.history
    rows = round(REST_SECONDS / s.recorder.record_period)
    for name in s.arms.running:
        buffer = history.buffers[name]
        speeds = buffer.last(rows)[:, buffer.column("speed_commanded")]
        if len(speeds) < rows or not np.all(speeds < REST_SPEED):
            return False
    return True
