"""In a real browser: after a chart's y range changes, its time window keeps following the data.

viser's client keeps the x window as a fraction of the data's extent and a ``scales`` change re-creates the
chart with that fraction computed wrong (see ``app/view/uplot_chart.py``): the window then slid at the wrong
width, the newest samples off its right edge, and the ‖e_p‖ / ‖e_o‖ charts looked frozen. The drawn window
is read from uPlot itself through viser's E2E hook ``window.__viserTestpoints.uplots`` (axis labels are
drawn on the canvas, not in the DOM). Everything is polled with a deadline, nothing sleeps a fixed time.
"""

from __future__ import annotations

import numpy as np
import pytest
from browser_flags import ACTION_TIMEOUT_MS, CHROMIUM, CHROMIUM_ARGS
from conftest import wait_for

pytestmark = pytest.mark.browser

TITLE = "‖e_p‖ position error [m]"
CHART = """(title) => {
  for (const {chart} of Object.values(window.__viserTestpoints?.uplots ?? {})) {
    if (chart.root.querySelector('.u-title')?.textContent !== title) continue;
    const xs = chart.data[0];
    return {min: chart.scales.x.min, max: chart.scales.x.max, first: xs[0], last: xs[xs.length - 1],
            ymax: chart.scales.y.max};
  }
  return null;
}"""
"""The chart's drawn x window (min, max), its x data's extent (first, last) and its y top, or null."""


@pytest.fixture
def circling_demo(start_demo):
    return start_demo("--scenario", "circle")


class GizmoDrag:
    """What viser hands ``on_target_gizmo`` when the browser drags the target gizmo to ``position``."""

    def __init__(self, position):
        self.target = type("Target", (), {"position": np.asarray(position), "wxyz": np.array([1.0, 0, 0, 0])})()


def test_error_chart_window_keeps_advancing_after_its_y_range_changes(circling_demo, tmp_path):
    from playwright.sync_api import sync_playwright

    url, demo = circling_demo
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=str(CHROMIUM), args=CHROMIUM_ARGS)
        try:
            page = browser.new_page(viewport={"width": 1280, "height": 720})
            page.set_default_timeout(ACTION_TIMEOUT_MS)
            page.goto(url)

            def chart():
                return page.evaluate(CHART, TITLE)

            assert wait_for(lambda: (c := chart()) is not None and c["last"] > 1.0, 60, every=0.1), chart()
            before = chart()
            # Drag the target 2 m away (out of reach): the error grows to metres, the y range with it.
            demo.scene.on_target_gizmo(GizmoDrag(demo.runner.frame.ee_position + np.array([2.0, 0.0, 0.0])))
            assert wait_for(lambda: chart()["ymax"] > before["ymax"], 60, every=0.1), (before, chart())
            changed = chart()
            page.screenshot(path=tmp_path / "plots_y_changed.png", timeout=ACTION_TIMEOUT_MS)
            states = []

            def following():
                # The drawn window spans the data (newest sample at its right edge) and has moved on 3 s.
                c = chart()
                states.append(c)
                return (
                    c["max"] is not None
                    and abs(c["max"] - c["last"]) < 0.5
                    and abs(c["min"] - c["first"]) < 0.5
                    and c["max"] > changed["last"] + 3.0
                )

            assert wait_for(following, 60, every=0.2), (changed, states[-3:])
            page.screenshot(path=tmp_path / "plots_later.png", timeout=ACTION_TIMEOUT_MS)
            assert demo.runner.frame.playing and demo.runner.frame.error is None
        finally:
            browser.close()
