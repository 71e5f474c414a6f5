"""The demo and a headless Chromium page on it, for the scripts that take the docs' screenshots.

``with demo_page() as (demo, page):`` starts the demo in-process as ``fi-demo --port 0 --scenario drag`` does
(UR5, a still target; ``argv`` replaces ``--scenario drag``, ``()`` gives the first screen), opens
Debian's Chromium on it, waits for the panel and closes the software-WebGL notice; both are stopped at the
end. Run the scripts from the repository root: ``python docs/make_ux_screenshots.py ...``.
"""

from __future__ import annotations

import contextlib
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import Any

REPO = Path(__file__).resolve().parent.parent
if str(REPO) not in sys.path:
    sys.path.insert(0, str(REPO))

from tests.browser_flags import CHROMIUM, CHROMIUM_ARGS  # noqa: E402  (one list for every script)


@contextlib.contextmanager
def demo_page(
    width: int = 1280, height: int = 720, argv: tuple[str, ...] = ("--scenario", "drag")
) -> Iterator[tuple[Any, Any]]:
    """(demo, page): the running ``app.demo.Demo`` and a Playwright page showing it at width x height px."""
    from playwright.sync_api import TimeoutError as PlaywrightTimeout
    from playwright.sync_api import sync_playwright

    from app import server

    srv, demo = server.start(server.build_parser().parse_args(["--port", "0", *argv]))
    try:
        with sync_playwright() as p:
            browser = p.chromium.launch(executable_path=str(CHROMIUM), args=CHROMIUM_ARGS)
            page = browser.new_page(viewport={"width": width, "height": height})
            page.set_default_timeout(120_000)  # ms, every action and screenshot: a loaded machine renders slowly
            page.goto(f"http://127.0.0.1:{srv.get_port()}", timeout=120_000)
            page.get_by_text("FI composite (eq. 18)").first.wait_for(timeout=120_000)
            try:  # the software-WebGL notice covers the bottom of the controls
                page.get_by_text("Software WebGL rendering detected").first.wait_for(timeout=10_000)
                page.locator(".mantine-Notification-closeButton").first.click(force=True, timeout=10_000)
            except PlaywrightTimeout:
                print("no browser notice to close (or it would not close); going on")
            yield demo, page
            browser.close()
    finally:
        demo.stop()
        srv.stop()
