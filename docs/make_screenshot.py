"""Regenerate ``docs/screenshot.png``: the demo on the UR5 while the target crosses a singularity.

    python3 docs/make_screenshot.py [--out docs/screenshot.png] [--seconds 6]

Starts the demo in-process on the default robot with the "line through singularity" target, opens it in
Debian's headless Chromium, dismisses the browser's software-rendering notice, waits until the FI arm is on the
target while the pinv ghost is stuck away from it, pauses, and saves a screenshot.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))

from tests.browser_flags import CHROMIUM, CHROMIUM_ARGS  # noqa: E402  (one list for every script)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default=str(REPO / "docs" / "screenshot.png"))
    parser.add_argument("--seconds", type=float, default=5.0, help="simulated seconds before the shot")
    parser.add_argument("--width", type=int, default=1400)
    parser.add_argument("--height", type=int, default=860)
    args = parser.parse_args()

    import numpy as np
    from playwright.sync_api import sync_playwright

    from app import server
    from app.session.commands import SetPlaying

    srv, demo = server.start(
        server.build_parser().parse_args(["--port", "0", "--scenario", "line through singularity"])
    )
    try:
        with sync_playwright() as p:
            browser = p.chromium.launch(executable_path=str(CHROMIUM), args=CHROMIUM_ARGS)
            page = browser.new_page(viewport={"width": args.width, "height": args.height})
            page.goto(f"http://127.0.0.1:{srv.get_port()}")
            page.get_by_text("FI composite (eq. 18)").first.wait_for(timeout=60_000)
            page.get_by_text("Software WebGL rendering detected").first.wait_for(timeout=10_000)
            page.locator(".mantine-Notification-closeButton").first.click()
            deadline = time.monotonic() + 120
            while time.monotonic() < deadline:
                frame = demo.runner.frame
                main, pinv = frame.arms["main"], frame.arms.get("pinv")
                # The story in one picture: FI on the target, pinv stuck away from it after the singularity.
                telling = (
                    pinv is not None
                    and main.diagnostics is not None
                    and pinv.diagnostics is not None
                    and main.diagnostics.error_position < 1e-3
                    and pinv.diagnostics.error_position > 0.3
                    and np.max(np.abs(pinv.q - main.q)) > 0.3
                )
                if frame.t >= args.seconds and telling:
                    break
                time.sleep(0.05)
            demo.runner.submit(SetPlaying(False))  # freeze the moment
            time.sleep(2.0)  # the last frame and plots reach the page
            page.screenshot(path=args.out)
            browser.close()
    finally:
        demo.stop()
        srv.stop()
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
