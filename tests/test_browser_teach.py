"""The teaching and tuning tools in a real browser: Debian's headless Chromium, driven by Playwright.

The filter view opens from its checkbox and its numbers appear in the page; a small gain map (3 x 3 cells over
0.5 s) runs from the Gain map folder and its heat maps appear as an image. Every condition is polled with a
deadline (no fixed sleeps); Chromium is required, never skipped.
"""

from __future__ import annotations

import pytest
from browser_flags import ACTION_TIMEOUT_MS, CHROMIUM, CHROMIUM_ARGS
from conftest import wait_for

pytestmark = pytest.mark.browser


@pytest.fixture
def running_demo(start_demo):
    return start_demo("--ghosts", "none", "--scenario", "drag")


def test_the_filter_view_and_a_small_gain_map_in_the_page(running_demo, tmp_path):
    if not CHROMIUM.exists():
        pytest.fail(f"{CHROMIUM} is missing: install Debian's chromium (apt-get install chromium) to run this test")
    from playwright.sync_api import sync_playwright

    url, demo = running_demo
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=str(CHROMIUM), args=CHROMIUM_ARGS)
        try:
            page = browser.new_page(viewport={"width": 1280, "height": 720})
            page.set_default_timeout(ACTION_TIMEOUT_MS)
            page.goto(url)
            page.get_by_text("Filtered Inverse kinematics").first.wait_for(timeout=ACTION_TIMEOUT_MS)
            assert wait_for(lambda: len(demo.server.get_clients()) == 1, 60)

            # The filter view: tick its box in the page; the session computes, the table reaches the page.
            page.get_by_label("Show the filter view").click(timeout=ACTION_TIMEOUT_MS)  # viser echoes the state back
            assert wait_for(lambda: demo.runner.frame.filter is not None, 60), "the session never analysed"
            page.get_by_text("FI τ").first.wait_for(timeout=ACTION_TIMEOUT_MS)
            page.get_by_text("weakest direction: σ =").first.wait_for(timeout=ACTION_TIMEOUT_MS)
            sigma = demo.runner.frame.filter.sigma
            assert wait_for(lambda: f"{demo.runner.frame.filter.sigma[0]:.3g}" in page.inner_text("body"), 60), sigma
            assert demo.scene.filter_arrow.handle.visible
            page.screenshot(path=str(tmp_path / "filter_view.png"), timeout=ACTION_TIMEOUT_MS)

            # The gain map: 3 x 3 cells over 0.5 s, typed into the folder's boxes, then "Sweep".
            page.get_by_text("Gain map", exact=True).first.click()
            for label, value in (("cells along x", "3"), ("cells along y", "3"), ("Duration [s]", "0.5")):
                box = page.get_by_label(label)
                box.fill(value)
                box.press("Tab")
            panel = demo.gui.teach.sweep
            assert wait_for(
                lambda: (panel.gui_nx.value, panel.gui_ny.value, panel.gui_duration.value) == (3, 3, 0.5), 60
            )
            page.get_by_role("button", name="Sweep", exact=True).click()
            assert wait_for(lambda: demo.runner.frame.sweep.state != "idle", 60), demo.runner.frame.notice
            page.get_by_text("Done:").first.wait_for(timeout=300_000)  # a sweep process on a loaded machine
            sweep = demo.runner.frame.sweep
            assert sweep.state == "done" and sweep.result.grid.shape == (3, 3) and sweep.result.duration == 0.5
            image = page.locator("img[src^='blob:']")  # viser shows a GUI image from a blob URL
            assert wait_for(lambda: image.count() >= 1 and image.first.is_visible(), 60)
            box = image.first.bounding_box()
            assert box is not None and box["width"] > 100 and box["height"] > 100
            page.get_by_role("button", name="Apply best", exact=True).click()
            gains = sweep.result.gains_at(sweep.result.best)
            assert wait_for(lambda: demo.runner.frame.params.gamma == pytest.approx(gains["gamma"]), 60)
            page.screenshot(path=str(tmp_path / "gain_map.png"), timeout=ACTION_TIMEOUT_MS)
        finally:
            browser.close()
    assert demo.runner.frame.error is None
