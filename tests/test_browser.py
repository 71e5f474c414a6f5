"""End to end in a real browser: Debian's Chromium, headless, driven by Playwright.

The page loads, the robot is drawn in the 3D view, moving the Γ slider in the page changes Γ in the
simulation, and screenshots are saved under the test's output folder (and ``test-output/``).
Chromium is required (CI installs it): a missing browser fails the test, it is never skipped.

Nothing here waits a fixed time: every condition (meshes drawn, a value applied, a client gone) is polled
with a deadline, so a slow or busy machine only makes the test slower.
"""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np
import pytest
from browser_flags import CHROMIUM, CHROMIUM_ARGS
from conftest import wait_for

from app import server

OUTPUT = Path(__file__).resolve().parent.parent / "test-output"

pytestmark = pytest.mark.browser


def wait_until(predicate, timeout):
    return wait_for(predicate, timeout, every=0.1)


def middle(png: bytes) -> np.ndarray:
    """The 3D view's middle (between the plots docked left and the controls docked right), grey levels."""
    a = image(png)
    return a[:, int(0.3 * a.shape[1]) : int(0.7 * a.shape[1])]


def changed_fraction(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.mean(np.abs(a - b) > 25))


def settled_screenshot(page, timeout=60.0) -> bytes:
    """A screenshot once two in a row show the same 3D view (drawing has caught up)."""
    shots = [page.screenshot()]

    def stable():
        shots.append(page.screenshot())
        return changed_fraction(middle(shots[-2]), middle(shots[-1])) < 0.001

    assert wait_until(stable, timeout), "the 3D view never settled"
    return shots[-1]


def image(png: bytes) -> np.ndarray:
    from PIL import Image

    return np.asarray(Image.open(io.BytesIO(png)).convert("L"), dtype=float)


@pytest.fixture
def running_demo():
    args = server.build_parser().parse_args(["--port", "0"])
    srv, demo = server.start(args)
    yield f"http://127.0.0.1:{srv.get_port()}", demo
    demo.stop()
    srv.stop()


def test_page_shows_the_robot_and_the_gamma_slider_drives_the_simulation(running_demo, tmp_path):
    if not CHROMIUM.exists():
        pytest.fail(f"{CHROMIUM} is missing: install Debian's chromium (apt-get install chromium) to run this test")
    from playwright.sync_api import sync_playwright

    url, demo = running_demo
    OUTPUT.mkdir(exist_ok=True)
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=str(CHROMIUM), args=CHROMIUM_ARGS)
        try:
            page = browser.new_page(viewport={"width": 1100, "height": 700})
            page.goto(url)
            page.get_by_text("Filtered Inverse kinematics").first.wait_for(timeout=60_000)
            assert wait_until(lambda: len(demo.server.get_clients()) == 1, 20)
            page.get_by_text("FI composite (eq. 18)").first.wait_for(timeout=30_000)

            # The robot is in the scene: with its meshes (and the ghosts') hidden the 3D view settles to one
            # image; shown again, the view differs from it once the meshes are decoded and drawn.
            views = list(demo.scene.robots.values())
            for view in views:
                view.root.visible = False
            without_robot = settled_screenshot(page)
            for view in views:
                view.root.visible = True
            shots: list[bytes] = []

            def robot_drawn():
                shots.append(page.screenshot())
                return changed_fraction(middle(without_robot), middle(shots[-1])) > 0.005

            assert wait_until(robot_drawn, 90), (
                f"only {changed_fraction(middle(without_robot), middle(shots[-1])):.4%} of the 3D view changed"
            )
            with_robot = shots[-1]
            (tmp_path / "demo.png").write_bytes(with_robot)
            (OUTPUT / "browser_demo.png").write_bytes(with_robot)

            # Move the Γ slider (log10 Γ) with the keyboard, as a user would: End = its maximum, 10^10.
            assert demo.runner.frame.params.gamma == pytest.approx(1e4)
            gamma = page.locator('[role="slider"][aria-valuemax="10"]')
            assert gamma.count() == 1 and gamma.get_attribute("aria-valuenow") == "4"
            gamma.focus()
            page.keyboard.press("End")
            assert wait_until(lambda: demo.runner.frame.params.gamma == pytest.approx(1e10), 20), (
                demo.runner.frame.params.gamma
            )
            page.get_by_text("Γ = 1e+10").first.wait_for(timeout=20_000)
            with demo.runner.lock:  # the simulation thread is running: read its arms under its lock
                for arm in ("main", "dls", "pinv"):
                    assert demo.runner.session.arms.sims[arm].params.gamma == pytest.approx(1e10)
            after = page.screenshot()
            (tmp_path / "after_gamma.png").write_bytes(after)
            (OUTPUT / "browser_after_gamma.png").write_bytes(after)

            # A second browser joins and leaves: same shared state, nothing changes for the simulation.
            t_before = demo.runner.frame.t
            second = browser.new_page(viewport={"width": 640, "height": 480})
            second.goto(url)
            assert wait_until(lambda: len(demo.server.get_clients()) == 2, 30)
            second.close()
            assert wait_until(lambda: len(demo.server.get_clients()) == 1, 20)
            assert demo.runner.frame.t > t_before and demo.runner.frame.playing
            assert demo.runner.frame.params.gamma == pytest.approx(1e10)
        finally:
            browser.close()
    assert demo.runner.frame.error is None
