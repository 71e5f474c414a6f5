"""In a real page (Debian's Chromium at 1280 x 800), the first minute shows the phenomenon (issue 22, item 4):
opened with the README's command and left alone, the page plays the line through the UR5's shoulder
singularity, and within 60 s of simulated time (60 s at RTF 1) its status panel shows the pinv ghost asking for
more than 10x the FI arm's joint speed, and says why. Polled with deadlines on the simulated clock the page
itself shows (a loaded machine runs slower than real time); every Playwright action has an explicit timeout.
"""

from __future__ import annotations

import re

import pytest
from browser_flags import ACTION_TIMEOUT_MS, CHROMIUM, CHROMIUM_ARGS
from conftest import wait_for

pytestmark = pytest.mark.browser

STATUS = """() => [...document.querySelectorAll('p')].map(e => e.innerText).find(t => t.includes(' · t = ')) ?? ''"""
"""The status panel's text, as the page shows it."""
SIMULATED = 60.0
NUMBER = r"([-+\d.e]+)"


def readings(text: str) -> tuple[float, float, float] | None:
    """(t s, FI's commanded ‖q̇‖, pinv's commanded ‖q̇‖) from the status panel's text, or None."""
    t = re.search(rf"t = {NUMBER} s", text)
    main = re.search(rf"‖e_p‖ = {NUMBER} m · commanded ‖q̇‖ = {NUMBER} rad/s", text)
    pinv = re.search(rf"pinv {NUMBER} m, {NUMBER} rad/s", text)
    if not (t and main and pinv):
        return None
    return float(t.group(1)), float(main.group(2)), float(pinv.group(2))


def test_left_alone_the_first_screen_shows_pinv_over_ten_times_fi_s_speed_within_a_minute(start_demo):
    from playwright.sync_api import sync_playwright

    url, demo = start_demo()  # the README's `fi-demo`: no scenario
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=str(CHROMIUM), args=CHROMIUM_ARGS)
        try:
            page = browser.new_page(viewport={"width": 1280, "height": 800})
            page.set_default_timeout(ACTION_TIMEOUT_MS)
            page.goto(url, timeout=ACTION_TIMEOUT_MS)
            seen: list[tuple[str, tuple[float, float, float]]] = []

            def parted() -> bool:
                text = page.evaluate(STATUS)
                r = readings(text)
                if r is not None:
                    seen.append((text, r))
                return r is not None and (r[0] > SIMULATED or r[2] > 10 * r[1] > 0)

            assert wait_for(parted, 900, every=0.1), seen[-3:]
            text, (t, fi, pinv) = seen[-1]
            assert t <= SIMULATED and pinv > 10 * fi, (t, fi, pinv, text)
            # ... and the page says why, in the caption that stays until the user touches anything
            caption = re.search(r"Watch: at the singularity pinv \(red\) asks ([\d,]+)× FI's joint speed", text)
            if caption is None:  # the caption's ratio is over the last 8 s: it may trail the live numbers a frame
                assert wait_for(lambda: "asks" in page.evaluate(STATUS), 120, every=0.1), page.evaluate(STATUS)
                text = page.evaluate(STATUS)
                caption = re.search(r"asks ([\d,]+)× FI's joint speed", text)
            assert caption is not None and float(caption.group(1).replace(",", "")) >= 10, text
            assert "pinv inverts the lost direction" in text and "Drag the ball to take over" in text
            assert demo.runner.frame.intro  # opening the page touched nothing
        finally:
            browser.close()
