"""Screenshots of issue 22's items 1-4 and 7 (docs/figures/ux2/<item>_<tag>.png), at 1280 x 800 in Chromium.

    python docs/make_ux2_screenshots.py --tag after
    PYTHONPATH=/work/main python docs/make_ux2_screenshots.py --tag before   # another checkout's app

Starts the demo in-process (the ``app`` on ``sys.path`` first: this checkout's unless PYTHONPATH names
another) and drives it through the runner's commands, which both versions have, then saves one small PNG
per item: 1 the plots after Lessons -> Case IV -> Set up; 2 the plots after that step and a robot switch;
3a Task -> Target -> case1, 3b lesson 1 step 2 (the arrow), 3c the preset "shoulder singular"; 4 the first
screen 20 s after opening; 7 the status panel with a warning and a rejected value.
"""

from __future__ import annotations

import argparse
import io
import os
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))
for extra in reversed(os.environ.get("PYTHONPATH", "").split(os.pathsep)):  # another checkout's app first
    if extra:
        sys.path.insert(0, extra)

from tests.browser_flags import CHROMIUM, CHROMIUM_ARGS  # noqa: E402  (one list for every script)

TIMEOUT_MS = 120_000


def _save(page, path: Path) -> None:
    from PIL import Image

    png = page.screenshot(timeout=TIMEOUT_MS)
    Image.open(io.BytesIO(png)).convert("RGB").quantize(colors=160).save(path, optimize=True)
    print(f"wrote {path} ({path.stat().st_size // 1024} kB)")


def _settle(demo, seconds: float, timeout: float = 180.0) -> None:
    """Wait until nothing loads, then ``seconds`` more of wall time (the page draws what changed)."""
    deadline = time.monotonic() + timeout
    while demo.runner.frame.loading is not None and time.monotonic() < deadline:
        time.sleep(0.2)
    time.sleep(seconds)


def _page(p, url):
    browser = p.chromium.launch(executable_path=str(CHROMIUM), args=CHROMIUM_ARGS)
    page = browser.new_page(viewport={"width": 1280, "height": 800})
    page.set_default_timeout(TIMEOUT_MS)
    page.goto(url, timeout=TIMEOUT_MS)
    page.get_by_text("Frame view").first.wait_for(timeout=TIMEOUT_MS)
    try:
        page.get_by_text("Software WebGL rendering detected").first.wait_for(timeout=10_000)
        page.locator(".mantine-Notification-closeButton").first.click(timeout=TIMEOUT_MS)
    except Exception:  # no notice this time
        pass
    return browser, page


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--tag", required=True, help="before or after")
    parser.add_argument("--out", default=str(REPO / "docs" / "figures" / "ux2"))
    args = parser.parse_args()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)

    from playwright.sync_api import sync_playwright

    from app import server
    from app.session import commands as cmd
    from app.session import teach_commands as tc

    print("app from", server.__file__)
    with sync_playwright() as p:
        # 4: the first screen as a newcomer starts it (no option), 20 s after opening.
        srv, demo = server.start(server.build_parser().parse_args(["--port", "0"]))
        try:
            browser, page = _page(p, f"http://127.0.0.1:{srv.get_port()}")
            _settle(demo, 20.0)
            _save(page, out / f"4_{args.tag}.png")
            # 7: the status panel with the warning, both ghosts and a rejected value.
            demo.runner.submit(cmd.SetTargetSource("line through singularity"))
            _settle(demo, 6.0)
            demo.runner.submit(cmd.UpdateParams.of(lambda_p=1e9))
            _settle(demo, 2.0)
            _save(page, out / f"7_{args.tag}.png")
            browser.close()
        finally:
            demo.stop()
            srv.stop()
        srv, demo = server.start(server.build_parser().parse_args(["--port", "0", "--scenario", "drag"]))
        run = demo.runner.submit
        try:
            browser, page = _page(p, f"http://127.0.0.1:{srv.get_port()}")
            _settle(demo, 3.0)
            # 3a: Task -> Target -> case1.
            run(cmd.SetTargetSource("case1"))
            _settle(demo, 6.0)
            _save(page, out / f"3a_{args.tag}.png")
            # 1: Lessons -> the paper's cases -> Case IV -> Set up: the commanded speed chart.
            run(tc.SelectLesson("paper", 3))
            run(tc.SetUpLessonStep())
            _settle(demo, 8.0)
            _save(page, out / f"1_{args.tag}.png")
            # 2: then a robot switch: which charts come back.
            run(cmd.SwitchRobot("ur5"))
            _settle(demo, 8.0)
            _save(page, out / f"2_{args.tag}.png")
            # 3b: lesson 1 step 2, the tool's arrow.
            run(tc.SelectLesson("singularity", 1))
            run(tc.SetUpLessonStep())
            _settle(demo, 6.0)
            _save(page, out / f"3b_{args.tag}.png")
            # 3c: the preset "shoulder singular".
            run(cmd.ApplyPreset("shoulder singular"))
            _settle(demo, 6.0)
            _save(page, out / f"3c_{args.tag}.png")
            browser.close()
        finally:
            demo.stop()
            srv.stop()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
