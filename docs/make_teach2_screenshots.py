"""Regenerate ``docs/figures/app_ellipsoids.png`` and ``docs/figures/app_atlas.png``.

    python3 docs/make_teach2_screenshots.py [--out-dir docs/figures]

Starts the demo in-process on the UR5 (DLS and pinv ghosts), opens it in Debian's headless Chromium at
1280 x 720, and

* sets up the lesson "What each method lets through", step 2 (out of reach and back, the per-method
  ellipsoids on), waits until the arm is stretched at its elbow singularity (σ_min < 0.01 m/rad, pinv still
  producing every direction), pauses, opens the Ellipsoids folder and looks at the tool from the side;
* computes a 64 x 64 atlas of the shoulder lift x elbow, lets the arms run the line through the singularity
  for a few seconds (their paths on the atlas), opens the Singularity atlas folder and frames the board.

The simulation is paused while the script works the panel (an idle page answers at once; one whose scene
changes 60 times a second, with software WebGL on a busy machine, only after minutes). Each PNG is
re-encoded with a 128-colour palette to stay under 200 kB.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))

from docs.make_teach_screenshots import save_small, wait  # noqa: E402  (the first screenshots' helpers)
from tests.browser_flags import CHROMIUM, CHROMIUM_ARGS  # noqa: E402  (one list for every script)

TIMEOUT = 180_000
"""ms, every Playwright action (software WebGL on a shared machine is slow)."""


def look(demo, position, look_at) -> None:
    for client in demo.server.get_clients().values():
        with client.atomic():
            client.camera.position = tuple(float(x) for x in position)
            client.camera.look_at = tuple(float(x) for x in look_at)
            client.camera.up_direction = (0.0, 0.0, 1.0)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out-dir", default=str(REPO / "docs" / "figures"))
    args = parser.parse_args()
    out = Path(args.out_dir)

    import numpy as np
    from playwright.sync_api import TimeoutError as PlaywrightTimeout
    from playwright.sync_api import sync_playwright

    from app import server
    from app.session import commands as cmd
    from app.session import teach_commands as tc

    srv, demo = server.start(server.build_parser().parse_args(["--port", "0", "--ghosts", "dls,pinv"]))
    runner = demo.runner
    try:
        with sync_playwright() as p:
            browser = p.chromium.launch(executable_path=str(CHROMIUM), args=CHROMIUM_ARGS)
            page = browser.new_page(viewport={"width": 1280, "height": 720})
            page.set_default_timeout(TIMEOUT)
            page.goto(f"http://127.0.0.1:{srv.get_port()}", timeout=TIMEOUT)
            page.get_by_text("Filtered Inverse kinematics").first.wait_for(timeout=TIMEOUT)
            try:  # the software-WebGL notice covers the bottom of the controls
                page.get_by_text("Software WebGL rendering detected").first.wait_for(timeout=10_000)
                page.locator(".mantine-Notification-closeButton").first.click(force=True, timeout=10_000)
            except PlaywrightTimeout:
                print("could not close the browser's notice; going on")

            # 1. The ellipsoids at the elbow singularity.
            runner.submit(tc.SelectLesson("ellipsoids", 1))
            runner.submit(tc.SetUpLessonStep())

            def stretched() -> bool:
                f = runner.frame.ellipsoids
                return (
                    f is not None
                    and {"main", "pinv", "dls"} <= set(f.arms)
                    and f.arms["main"].sigma_min < 1e-2
                    and f.arms["pinv"].produced[0] > 0.99
                )

            wait(stretched, 300, "the arm to stretch out at its elbow singularity")
            runner.submit(cmd.SetPlaying(False))
            page.get_by_text("Ellipsoids", exact=True).first.dispatch_event("click", timeout=TIMEOUT)
            page.get_by_text("pinv ghost: pinv").first.wait_for(timeout=TIMEOUT)
            f = runner.frame.ellipsoids
            reach = runner.frame.robot.geometry.reach
            center = f.arms["main"].center
            look(demo, center + reach * np.array([0.25, -0.75, 0.3]), center)
            time.sleep(3.0)  # the paused frame and the camera reach the page
            save_small(page.screenshot(timeout=TIMEOUT), out / "app_ellipsoids.png")
            for name, e in f.arms.items():
                print(f"{name}: σ_min {e.sigma_min:.3g}, produced {e.produced[0]:.3f}-{e.produced[1]:.3f}, "
                      f"joint gain {e.joint_gain:.3g}")  # fmt: skip

            # 2. The atlas, with the arms' paths through the singularity.
            runner.submit(tc.SetEllipsoids(open=False))
            runner.submit(cmd.SetPlaying(True))
            runner.submit(cmd.UpdateParams.of(task="pose"))
            runner.submit(cmd.ApplyPreset("home"))
            runner.submit(cmd.SetTargetSource("line through singularity"))
            runner.submit(tc.ComputeAtlas((1, 2), 64, 64))
            start = runner.process_pending().t
            wait(lambda: runner.frame.atlas is not None and runner.frame.t - start > 4.0, 300, "an atlas, 4 s of paths")
            runner.submit(cmd.SetPlaying(False))  # an idle page answers at once (software WebGL is slow)
            page.get_by_text("Singularity atlas", exact=True).first.dispatch_event("click", timeout=TIMEOUT)
            image = page.locator("img[src^='blob:']").first
            image.wait_for(timeout=TIMEOUT)
            image.scroll_into_view_if_needed(timeout=TIMEOUT)
            panel = demo.gui.teach.atlas
            wait(lambda: panel.board is not None, 60, "the atlas board")
            pose = panel.pose
            g = runner.frame.robot.geometry
            middle = 0.5 * (pose.center + g.shoulder)
            look(demo, middle - 2.4 * reach * pose.R_world_board[:, 2] + np.array([0, 0, 0.4 * reach]), middle)
            time.sleep(3.0)
            save_small(page.screenshot(timeout=TIMEOUT), out / "app_atlas.png")
            print(runner.frame.atlas.text)
            browser.close()
    finally:
        demo.stop()
        srv.stop()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
