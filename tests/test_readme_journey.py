"""The README's "Try first" step 2, headless: the line through the UR5's shoulder singularity, with both ghosts,
shows pinv's commanded joint speed exploding while the FI's stays bounded, within the first crossing."""

from __future__ import annotations

import numpy as np

from app.session.commands import SetTargetSource
from app.session.runner import Runner


def _peak(frame, arm: str, column: str) -> float:
    rows = frame.history.buffers[arm]
    return float(np.max(rows.last()[:, rows.column(column)]))


def test_the_line_through_the_singularity_shows_pinv_exploding_and_the_fi_bounded(ur5):
    runner = Runner(ur5)  # the demo's defaults: FI main arm, DLS and pinv ghosts
    try:
        runner.submit(SetTargetSource("line through singularity"))
        frame = runner.process_pending()
        assert frame.params.method == "fi" and {"dls", "pinv"} <= set(frame.ghosts)
        frame = runner.advance(4000)  # 4 s of the 8 s period: the target has crossed the singular axis
        fi, pinv = _peak(frame, "main", "speed_commanded"), _peak(frame, "pinv", "speed_commanded")
        assert pinv > 1000.0 and fi < 100.0 and pinv > 10.0 * fi, (fi, pinv)  # "thousands against tens"
        for arm in frame.arms.values():
            assert np.all(np.isfinite(arm.q))
    finally:
        runner.stop()
